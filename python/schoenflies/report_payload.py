"""The section of ``report.md`` on pick and place as it happens (issue 23): a part picked at the
start of the out-stroke and placed at its end, every cycle, and five controllers judged in the
periodic steady state on the robot's drive, at 120 cycles/min and at the held max rate.

The rows, all at the tuned gains (``kp``, ``kd`` of the controller ``tune`` found on the drive)
with the rigid model and the robot's friction (``lam = 0``: the plant has no lambda term):

- computed torque with the **nominal** model (the robot file's payload, carried all cycle);
- computed torque **told the schedule** (the gripper's signal, ``controller_payload=``);
- computed torque with an **identified** model: the drive's log of the nominal loop's cycle,
  identified with the nominal robot as the prior (``unexcited="prior"``), fed back;
- **PID** computed torque (nominal model, ``ki`` of the report);
- **adaptive** computed torque (``adapt="payload"``, the gripper's signal, the model assuming
  no part: its estimate starts at 0 kg), at the default ``gamma`` and at :data:`SLOW_GAMMA`.

Each row: steady-state peak position and orientation error, peak and RMS torque, the Floquet
spectral radius (``sf.stability``, the estimate in the state), and for the adaptive law its
estimate at the end and the first cycle from which it stays within 5 % of the part.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .control import AdaptiveComputedTorque, ComputedTorque, PIDComputedTorque
from .errors import SchoenfliesError
from .payload import PayloadSchedule
from .robot import Robot
from .simulation import SimulationResult, simulate

#: The part [kg] picked and placed every cycle (the robot file's payload: the nominal model
#: carries it all cycle).
PART_KG = 1.0
#: Cycles run back to back; the last is the steady state.
CYCLES = 16
#: Cycles of the recorded log the identified model is built from.
LOG_CYCLES = 6
#: A slower adaptation [N m/rad] beside the default: the estimate's spread against tracking.
SLOW_GAMMA = 10.0


def _row(res: SimulationResult, st: Any) -> dict[str, Any]:
    last = res.cycle(-1)
    m = last.metrics
    tau = np.asarray(last.tau)
    row: dict[str, Any] = {
        "peak_position_error_mm": float(np.max(m["peak_position_error_mm"])),
        "peak_orientation_error_deg": float(m["peak_orientation_error_deg"]),
        "peak_torque_Nm": float(np.max(np.abs(tau))),
        "rms_torque_Nm": float(np.max(np.sqrt(np.mean(tau**2, axis=0)))),
        "spectral_radius": None if st is None else float(st.spectral_radius),
    }
    est = res.parameter_estimate
    if est is not None and "payload" in est.names:
        v = np.asarray(est.values[:, list(est.names).index("payload")])
        steps = len(v) // CYCLES
        per_cycle = [v[k * steps : (k + 1) * steps] for k in range(CYCLES)]
        within = [bool(np.all(np.abs(c - PART_KG) <= 0.05 * PART_KG)) for c in per_cycle]
        first = next((k for k in range(CYCLES) if all(within[k:])), None)
        row["estimate_kg"] = float(v[-1])
        row["estimate_range_last_cycle_kg"] = [
            float(per_cycle[-1].min()),
            float(per_cycle[-1].max()),
        ]
        row["estimate_within_5pct_from_cycle"] = None if first is None else first + 1
    return row


def _identified(robot: Robot, cycle: Any, ctrl: Any, part: PayloadSchedule) -> tuple[Robot, Any]:
    from .identify import identify
    from .identify.logs import load_log

    rec = simulate(robot, cycle, ctrl, cycles=LOG_CYCLES, plant_payload=part, seed=7)
    counts = int(rec.options["drive"]["encoder_counts"]) or None
    log = load_log(rec).with_measurement(encoder_counts=counts)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(robot, log, unexcited="prior")
    return res.robot, res


def payload_summary(
    robot: Robot, tuned: Any, held_cpm: float | None, motion_law: str, pid_ki: float
) -> tuple[dict[str, Any], dict[str, SimulationResult]]:
    """The rows at 120 cycles/min and at ``held_cpm`` (skipped if ``None``); the runs at
    120 cycles/min by label (for the figure)."""
    from .stability import stability
    from .trajectory import pick_and_place_cycle

    gains = {"kp": float(tuned.kp), "kd": float(tuned.kd)}
    model = dict(model="rigid", friction="params", lam=0.0, **gains)
    out: dict[str, Any] = {"part_kg": PART_KG, "cycles": CYCLES, "gains": gains, "rates": {}}
    runs: dict[str, SimulationResult] = {}
    rates = [120.0] + ([float(held_cpm)] if held_cpm is not None else [])
    for cpm in rates:
        cycle = pick_and_place_cycle(cpm=cpm, robot=robot, motion_law=motion_law)
        part = PayloadSchedule.pick_and_place(cycle, mass=PART_KG)
        ct = ComputedTorque(**model)
        ident_robot, ident = _identified(robot, cycle, ct, part)
        cases = {
            "computed torque, nominal model": (ct, {}),
            "computed torque, told the schedule": (ct, {"controller_payload": part}),
            "computed torque, identified model": (ct, {"controller_robot": ident_robot}),
            f"PID computed torque, ki = {pid_ki:g}": (PIDComputedTorque(ki=pid_ki, **model), {}),
            "adaptive computed torque (payload, gripper signal)": (
                AdaptiveComputedTorque(gripper=part, **model),
                {"controller_payload": 0.0},
            ),
            f"the same, gamma = {SLOW_GAMMA:g} N m/rad": (
                AdaptiveComputedTorque(gripper=part, gamma=SLOW_GAMMA, **model),
                {"controller_payload": 0.0},
            ),
        }
        rows: dict[str, Any] = {}
        for name, (ctrl, extra) in cases.items():
            res = simulate(robot, cycle, ctrl, cycles=CYCLES, plant_payload=part, **extra)
            try:
                st = stability(robot, cycle, ctrl, plant_payload=part, **extra)
            except SchoenfliesError:  # no periodic orbit (a saturating loop): reported as missing
                st = None
            rows[name] = _row(res, st)
            if cpm == 120.0:
                runs[name] = res
        out["rates"][f"{cpm:g}"] = {
            "cpm": cpm,
            "rows": rows,
            "identified_payload_kg": float(ident_robot.params["inertia.payload"]),
            "not_identified": sorted(getattr(ident, "not_identified", {}) or {}),
        }
    return out, runs


def payload_figure(runs: dict[str, SimulationResult]) -> Any:
    """Per-cycle peak position error of every row, and the adaptive law's estimate."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.8), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    for name, res in runs.items():
        peaks = res.cycle_peaks()
        pos = np.asarray(peaks["peak_position_error_mm"], dtype=float)
        pos = pos if pos.ndim == 1 else pos.max(axis=1)
        ax.semilogy(np.arange(1, len(pos) + 1), pos, marker=".", label=name)
        est = res.parameter_estimate
        if est is not None and "payload" in est.names:
            gamma = getattr(res.options.get("controller"), "gamma", None)
            lab = name if gamma is None else f"gamma = {gamma:g} N m/rad"
            bx.plot(est.t, est.values[:, list(est.names).index("payload")], lw=0.6, label=lab)
    ax.set_xlabel("cycle")
    ax.set_ylabel("peak position error [mm]")
    ax.set_title("Part picked and placed, 120 cycles/min")
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=7)
    bx.axhline(PART_KG, color="k", ls="--", lw=0.8, label=f"part {PART_KG:g} kg")
    bx.set_xlabel("time [s]")
    bx.set_ylabel("payload estimate [kg]")
    bx.set_title("Adaptive computed torque: the estimate")
    bx.legend(fontsize=7, loc="lower right")
    return fig


def payload_lines(s: dict[str, Any] | None) -> list[str]:
    """The section of ``report.md`` (none if absent)."""
    if not s:
        return []
    g = s["gains"]
    lines = [
        "## Pick and place: the part picked and released each cycle",
        "",
        f"The plant picks a {s['part_kg']:g} kg part at the start of the out-stroke and places "
        "it at its end, every cycle (`sf.PayloadSchedule.pick_and_place`, `docs/payload.md`); "
        f"the robot's drive; the tuned gains (kp = {g['kp']:.4g} 1/s^2, kd = {g['kd']:.4g} 1/s), "
        "rigid model with the robot's friction, for every row. The steady state is cycle "
        f"{s['cycles']} of {s['cycles']} back to back; the spectral radius is `sf.stability`'s "
        "(the adaptive law's estimate in the loop's state). The identified model comes from "
        "the drive's log of the nominal loop's cycle (`docs/identification.md`, section 7). "
        "Figure: `payload_steady_state.png`.",
        "",
    ]
    for rate in s["rates"].values():
        lines += [
            f"**{rate['cpm']:.4g} cycles/min** (identified payload "
            f"{rate['identified_payload_kg']:.3f} kg: the cycle's mean load):",
            "",
            "| controller | peak position error [mm] | peak orientation error [deg] | peak "
            "torque [N m] | RMS torque [N m] | spectral radius | estimate [kg] |",
            "|---|---:|---:|---:|---:|---:|---|",
        ]
        for name, r in rate["rows"].items():
            rho = "-" if r["spectral_radius"] is None else f"{r['spectral_radius']:.3g}"
            est = "-"
            if "estimate_kg" in r:
                lo, hi = r["estimate_range_last_cycle_kg"]
                k = r["estimate_within_5pct_from_cycle"]
                est = f"{r['estimate_kg']:.3f} ({lo:.3f}-{hi:.3f} over the last cycle"
                est += f"; within 5 % from cycle {k})" if k else "; not within 5 %)"
            lines.append(
                f"| {name} | {r['peak_position_error_mm']:.4g} | "
                f"{r['peak_orientation_error_deg']:.4g} | {r['peak_torque_Nm']:.3g} | "
                f"{r['rms_torque_Nm']:.3g} | {rho} | {est} |"
            )
        lines.append("")
    return lines
