"""``schoenflies reproduce``: the paper's pipeline in one call.

The default robot, the paper's test cycle (25 x 305 x 25 mm, 120 cycles/min, 1 kg payload),
the paper's situation (computed torque with the lumped model in the controller, the rigid
model with friction as the plant, 4 kHz control): optimise the gains (Eq. 26), simulate with
them and with the paper's gains (Eq. 27), and write the figures (Fig. 5, 7, 8, 9 and a
workspace map, PNG and SVG), the time series (CSV), ``summary.json`` and ``report.md``.

Every number in ``report.md`` is rendered from ``summary.json``, which is built from the
result objects; nothing is typed in twice.
"""

from __future__ import annotations

import hashlib
import json
import math
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _checks
from ._files import OutputDir
from .control import (
    PD,
    AdaptiveComputedTorque,
    ComputedTorque,
    PDFeedforward,
    PDGravity,
    PIDComputedTorque,
    torque_gains,
)
from .errors import SimulationDivergedError
from .optimize import optimize_gains
from .report_payload import payload_figure, payload_lines, payload_summary
from .robot import Robot
from .simulation import SimulationResult, simulate
from .trajectory import pick_and_place_cycle

__all__ = ["PAPER", "PID_KI", "STEADY_MAX_CYCLES", "STEADY_TOL", "ReproduceResult", "reproduce"]

#: Integral gain of the PID computed torque run of the report [1/s^3]: from a scan over
#: 1e3..1e5 at the paper's kp, kd (``docs/simulation.md``); stability with a perfect model
#: needs ki < kp kd = 9.55e5.
PID_KI = 3000.0
#: The drive of every run of the reproduction: ideal (exact sensing, no delay or noise, at the
#: robot's control rate), as the paper's Simscape model has ideal sensors.
PAPER_DRIVE = "ideal"
#: Cycles run back to back for the periodic steady state.
STEADY_MAX_CYCLES = 30
#: The steady state: per-cycle peak errors change by less than this (relative).
STEADY_TOL = 0.01

#: The paper's reported figures (Eq. 27 and the text around Figures 7-9); its gains are the
#: defaults of :class:`ComputedTorque` (955 1/s^2, 1000 1/s, 0.5 N m, from the core's registry).
PAPER: dict[str, Any] = {
    "kp": ComputedTorque().kp,
    "kd": ComputedTorque().kd,
    "lam": ComputedTorque().lam,
    "peak_torque_Nm": 48.0,  # "approximately, for joints 2 and 4"
    "peak_torque_joints": [2, 4],
    "peak_position_error_mm": -0.491,  # at z
    "peak_position_axis": "z",
    "peak_orientation_error_deg": 0.8,
}


@dataclass
class ReproduceResult:
    """What :func:`reproduce` computed and wrote."""

    summary: dict[str, Any]
    paper_gains: SimulationResult
    optimized: SimulationResult
    optimization: Any
    files: list[Path]
    steady: dict[str, SimulationResult] | None = None
    steady_optimization: Any = None
    #: Files of an earlier run that this one replaced (the CLI names them).
    replaced: list[Path] = field(default_factory=list)


def machine_name() -> str:
    """The CPU model (``/proc/cpuinfo``), else the platform's machine type."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _metrics_json(res: SimulationResult) -> dict[str, Any]:
    m = res.metrics
    return {
        "peak_tau_Nm": [float(v) for v in m["peak_tau_Nm"]],
        "rms_tau_Nm": [float(v) for v in m["rms_tau_Nm"]],
        "peak_e_mrad": [1e3 * float(v) for v in m["peak_e_rad"]],
        "peak_e_dot_mrad_s": [1e3 * float(v) for v in m["peak_e_dot_rad_s"]],
        "peak_position_error_mm": [float(v) for v in m["peak_position_error_mm"]],
        "position_error_at_peak_mm": [float(v) for v in m["position_error_at_peak_mm"]],
        "peak_orientation_error_deg": float(m["peak_orientation_error_deg"]),
        "iae_rad_s": float(m["iae_rad_s"]),
        "saturation_counts": [int(v) for v in m["saturation_counts"]],
    }


def _save(fig: Any, out: OutputDir, name: str) -> None:
    for ext in ("png", "svg"):
        out.figure(f"{name}.{ext}", fig, dpi=150)


def _optimizer_figure(opt: Any) -> Any:
    from matplotlib.figure import Figure

    h = np.asarray(opt.history)
    fig = Figure(figsize=(8.0, 3.4), layout="constrained")
    a, b = fig.subplots(1, 2)
    f = h[:, 3]
    ok = f < 1e3  # diverged simulations carry the penalty
    a.semilogy(np.arange(1, len(f) + 1)[ok], f[ok], ".", ms=3, color="0.6", label="simulation")
    a.semilogy(
        np.arange(1, len(f) + 1), np.minimum.accumulate(f), color="C3", lw=1.5, label="best so far"
    )
    a.set_xlabel("simulations")
    a.set_ylabel(r"$\int |e|_2\,dt$ [rad s]")
    a.legend(framealpha=0.9)
    a.grid(True, alpha=0.3)
    sc = b.scatter(h[ok, 0], h[ok, 1], c=np.log10(f[ok]), s=8, cmap="viridis")
    b.plot([opt.kp], [opt.kd], "*", color="C3", ms=14, label="optimum")
    b.plot([PAPER["kp"]], [PAPER["kd"]], "P", color="k", ms=9, label="paper (Eq. 27)")
    b.set_xlabel(r"$k_p$ [1/s$^2$]")
    b.set_ylabel(r"$k_D$ [1/s]")
    b.legend(loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2, frameon=False)
    fig.colorbar(sc, ax=b, label=r"log$_{10}$ objective [rad s]")
    fig.suptitle(
        "Gain optimisation (Eq. 26): differential evolution + L-BFGS-B polish", fontsize=10
    )
    return fig


def _steady_figure(runs: dict[str, SimulationResult]) -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    a, b = fig.subplots(1, 2)
    for i, (name, res) in enumerate(runs.items()):
        p = res.cycle_peaks()
        k = np.arange(1, res.n_cycles + 1)
        a.plot(k, p["peak_position_error_mm"], "o-", ms=3, color=f"C{i}", label=name)
        b.plot(k, p["peak_orientation_error_deg"], "o-", ms=3, color=f"C{i}")
    a.set_ylabel("peak position error [mm]")
    b.set_ylabel("peak orientation error [deg]")
    for ax in (a, b):
        ax.set_xlabel("cycle")
        ax.grid(True, alpha=0.3)
        ax.set_ylim(bottom=0.0)
    fig.legend(loc="outside lower center", ncol=2, frameon=False, fontsize=8)
    fig.suptitle("Per-cycle peak errors, cycles run back to back from rest", fontsize=10)
    return fig


def _steady_json(res: SimulationResult, ctrl: Any) -> dict[str, Any]:
    p = res.cycle_peaks()
    k = res.steady_state_cycle(STEADY_TOL)
    return {
        "controller": type(ctrl).__name__,
        "gains": {key: float(v) for key, v in ctrl.gains().items() if np.isfinite(v)},
        "cycles": res.n_cycles,
        "steady_cycle": None if k is None else k + 1,
        "single_cycle": _metrics_json(res.cycle(0)),
        "sixth_cycle": _metrics_json(res.cycle(5)) if res.n_cycles >= 6 else None,
        "last_cycle": _metrics_json(res.cycle(-1)),
        "per_cycle_peak_position_mm": [float(v) for v in p["peak_position_error_mm"]],
        "per_cycle_peak_orientation_deg": [float(v) for v in p["peak_orientation_error_deg"]],
        "per_cycle_iae_rad_s": [float(v) for v in p["iae_rad_s"]],
    }


def reproduce(
    out: str | Path = "out",
    robot: Robot | None = None,
    *,
    maxiter: int = 25,
    popsize: int = 8,
    seed: int = 0,
    workers: int | None = None,
    progress: Callable[[str, int, float], None] | None = None,
    steady_cycles: int = STEADY_MAX_CYCLES,
    robot_file: str | Path | None = None,
) -> ReproduceResult:
    """Run the paper's pipeline and write everything to ``out``. ``progress(stage, nsim,
    best)`` is called as the optimiser goes (for progress bars). ``steady_cycles``: how many
    cycles are run back to back for the periodic steady state (>= 6). ``robot_file``: the
    file ``robot`` was read from, recorded in the report (with the SHA-256 of the robot's
    TOML, so a report names the exact robot it ran)."""
    import matplotlib

    matplotlib.use("Agg")
    robot = robot or Robot.prototype()
    steady_cycles = _checks.integer("steady_cycles", steady_cycles, 6)
    outdir = OutputDir(out)
    figures = [
        "fig5_trajectory",
        "workspace",
        "optimization",
        "steady_state",
        "drive_steady_state",
        "payload_steady_state",
    ] + [
        f"{fig}_{tag}"
        for tag in ("paper_gains", "optimized")
        for fig in ("fig7_joint_errors_torques", "fig8_rate_errors", "fig9_pose_errors")
    ]
    outdir.preflight(
        [f"{f}.{ext}" for f in figures for ext in ("png", "svg")]
        + ["timeseries_paper_gains.csv", "timeseries_optimized.csv", "summary.json", "report.md"]
    )
    cycle = pick_and_place_cycle(cpm=120.0, robot=robot)
    check = cycle.check(robot)
    t0 = time.perf_counter()

    def cb(nsim: int, best: float) -> None:
        if progress is not None:
            progress("optimize", nsim, best)

    opt = optimize_gains(
        robot,
        cycle,
        seed=seed,
        maxiter=maxiter,
        popsize=popsize,
        workers=workers,
        callback=cb,
        drive=PAPER_DRIVE,
    )
    paper_ctrl = ComputedTorque(kp=PAPER["kp"], kd=PAPER["kd"], lam=PAPER["lam"])

    # Periodic steady state: the cycles run back to back from rest until the per-cycle peak
    # errors settle; the gains are then optimised on the last of that many cycles.
    if progress is not None:
        progress("steady state", 0, float("nan"))
    long_paper = simulate(robot, cycle, paper_ctrl, cycles=steady_cycles, drive=PAPER_DRIVE)
    k_settle = long_paper.steady_state_cycle(STEADY_TOL)
    n_ss = steady_cycles if k_settle is None else k_settle + 1

    def cb_ss(nsim: int, best: float) -> None:
        if progress is not None:
            progress("optimize steady state", nsim, best)

    opt_ss = optimize_gains(
        robot,
        cycle,
        seed=seed,
        maxiter=maxiter,
        popsize=popsize,
        workers=workers,
        callback=cb_ss,
        cycles=n_ss,
        drive=PAPER_DRIVE,
    )
    pid_ctrl = PIDComputedTorque(kp=PAPER["kp"], kd=PAPER["kd"], ki=PID_KI, lam=PAPER["lam"])
    steady_ctrls = {
        "paper's gains": paper_ctrl,
        "optimised on one cycle": opt.controller,
        f"optimised on cycle {n_ss}": opt_ss.controller,
        f"PID computed torque, ki = {PID_KI:g}": pid_ctrl,
    }
    steady_runs: dict[str, SimulationResult] = {"paper's gains": long_paper}
    for name, ctrl in steady_ctrls.items():
        if name not in steady_runs:
            steady_runs[name] = simulate(
                robot, cycle, ctrl, cycles=steady_cycles, drive=PAPER_DRIVE
            )
    steady = {name: _steady_json(steady_runs[name], ctrl) for name, ctrl in steady_ctrls.items()}
    res_paper = simulate(robot, cycle, paper_ctrl, drive=PAPER_DRIVE)
    res_opt = simulate(robot, cycle, opt.controller, drive=PAPER_DRIVE)
    # Baselines at equivalent gains: the PD laws act on torque, so their gains are the paper's
    # times the mean joint inertia of the lumped model at home (same closed-loop bandwidth).
    kp_eq, kd_eq = torque_gains(robot, PAPER["kp"], PAPER["kd"])
    m_bar = kp_eq / PAPER["kp"]
    baseline_ctrls = {
        "computed torque (lumped model, paper's lambda)": paper_ctrl,
        "computed torque (lumped model, lambda = 0)": ComputedTorque(
            kp=PAPER["kp"], kd=PAPER["kd"], lam=0.0
        ),
        "adaptive computed torque (lumped model, payload adapted)": AdaptiveComputedTorque(),
        "PD + feedforward (lumped)": PDFeedforward(kp=kp_eq, kd=kd_eq),
        "PD + gravity (lumped)": PDGravity(kp=kp_eq, kd=kd_eq),
        "PD": PD(kp=kp_eq, kd=kd_eq),
    }
    baselines: dict[str, dict[str, Any]] = {}
    for name, ctrl in baseline_ctrls.items():
        try:
            baselines[name] = _metrics_json(simulate(robot, cycle, ctrl, drive=PAPER_DRIVE))
        except SimulationDivergedError as e:
            baselines[name] = {"diverged_at_s": e.time, "message": str(e)}
    elapsed = time.perf_counter() - t0

    # Figures.
    _save(cycle.plot(), outdir, "fig5_trajectory")
    for tag, res in (("paper_gains", res_paper), ("optimized", res_opt)):
        figs = res.plot()
        _save(figs["joints"], outdir, f"fig7_joint_errors_torques_{tag}")
        _save(figs["rates"], outdir, f"fig8_rate_errors_{tag}")
        _save(figs["pose"], outdir, f"fig9_pose_errors_{tag}")
    _save(robot.workspace().plot(path=cycle.pose), outdir, "workspace")
    _save(_optimizer_figure(opt), outdir, "optimization")
    _save(_steady_figure(steady_runs), outdir, "steady_state")

    # Time series.
    for tag, res in (("paper_gains", res_paper), ("optimized", res_opt)):
        outdir.stream(f"timeseries_{tag}.csv", res.to_csv)

    s = cycle.summary()
    summary: dict[str, Any] = {
        "schoenflies_version": __import__("schoenflies").__version__,
        "machine": {
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
        },
        "elapsed_s": elapsed,
        "robot": {
            "file": str(robot_file) if robot_file is not None else None,
            "toml_sha256": hashlib.sha256(robot.to_toml().encode("utf-8")).hexdigest(),
            "is_prototype": robot == Robot.prototype(),
            "working_mode": robot.working_mode,
            "home_mm": [1e3 * v for v in robot.home[:3]],
            "payload_kg": robot.params["inertia.payload"],
            "platform": _transmission(robot),
            "platform_lead_m_per_rev": robot.params["platform.lead"],
            # Largest |d phi / d theta_i| at home [rad/rad]: how much the transmission
            # amplifies the joint errors into the orientation error.
            "phi_gain_rad_per_rad": float(np.max(np.abs(robot.jacobians(robot.home).j[3]))),
        },
        "cycle": {
            "cpm": 120.0,
            "period_s": float(s["period"]),
            "span_mm": 1e3 * float(s["span"]),
            "rise_mm": 1e3 * float(s["rise"]),
            "path_length_mm": 1e3 * float(s["path_length"]),
            "peak_speed_m_s": float(s["peak_speed"]),
            "peak_acceleration_m_s2": float(s["peak_acceleration"]),
            "min_det_jx_normalized": float(check.min_det_jx_normalized[0]),
            "min_jtheta_normalized": float(check.min_jtheta_normalized[0]),
            "max_j_condition": float(check.max_j_condition[0]),
        },
        "setup": {
            "controller_model": "lumped",
            "plant": "rigid + joint friction",
            "control_rate_Hz": float(res_paper.options["control_rate"]),
            "drive": PAPER_DRIVE,
        },
        "paper": PAPER,
        "optimization": {
            "kp": float(opt.kp),
            "kd": float(opt.kd),
            "lam": float(opt.lam),
            "objective": opt.objective,
            "fun_rad_s": float(opt.fun),
            "nsim": int(opt.nsim),
            "ndiverged": int(opt.ndiverged),
            "wall_time_s": float(opt.wall_time),
            "seed": seed,
            "maxiter": maxiter,
            "popsize": popsize,
            "bounds": {k: [float(v) for v in b] for k, b in opt.bounds.items()},
            "on_bound": opt.on_bound(),
        },
        "paper_gains": _metrics_json(res_paper),
        "optimized_gains": _metrics_json(res_opt),
        "baselines": baselines,
        "steady_state": {
            "tol": STEADY_TOL,
            "max_cycles": steady_cycles,
            "optimized_on_cycles": n_ss,
            "optimization": {
                "kp": float(opt_ss.kp),
                "kd": float(opt_ss.kd),
                "lam": float(opt_ss.lam),
                "fun_rad_s": float(opt_ss.fun),
                "nsim": int(opt_ss.nsim),
                "ndiverged": int(opt_ss.ndiverged),
                "wall_time_s": float(opt_ss.wall_time),
            },
            "pid_ki": PID_KI,
            "runs": steady,
        },
        "baseline_gains": {
            "mean_joint_inertia_kg_m2": m_bar,
            "kp_Nm_per_rad": kp_eq,
            "kd_Nm_s_per_rad": kd_eq,
        },
    }
    summary["max_rate_1kg"] = _max_rate_summary(robot)  # issue 13
    # Issue 22: the controller one would run, on the robot's drive.
    if progress is not None:
        progress("tune on the drive", 0, float("nan"))
    summary["drive"], drive_runs, tuned = _drive_summary(
        robot, cycle, paper_ctrl, opt.controller, seed, min(maxiter, 8), min(popsize, 4)
    )
    _save(_drive_figure(drive_runs, summary["drive"]), outdir, "drive_steady_state")
    if progress is not None:
        progress("max rate held", 0, float("nan"))
    summary["max_rate_1kg"]["held"] = _held_summary(
        robot, tuned, summary["max_rate_1kg"]["standard_law"]
    )
    # Issue 23: the part picked and placed every cycle, at 120 cycles/min and the held rate.
    if progress is not None:
        progress("pick and place", 0, float("nan"))
    held = summary["max_rate_1kg"]["held"]
    summary["pick_and_place"], payload_runs = payload_summary(
        robot, tuned, held.get("cpm"), summary["max_rate_1kg"]["standard_law"], PID_KI
    )
    _save(payload_figure(payload_runs), outdir, "payload_steady_state")
    summary["elapsed_s"] = time.perf_counter() - t0
    outdir.text("summary.json", json.dumps(summary, indent=2))
    outdir.text("report.md", render_report(summary))
    return ReproduceResult(
        summary,
        res_paper,
        res_opt,
        opt,
        outdir.written,
        steady_runs,
        opt_ss,
        replaced=outdir.replaced,
    )


# ---- issue 13: the maximum rate at 1 kg in `reproduce` ---------------------------------------


def _max_rate_summary(robot: Robot) -> dict[str, Any]:
    """The robot's maximum rate at 1 kg: time-optimal and standard laws, both verified in
    closed loop (``summary["max_rate_1kg"]``)."""
    from .maxrate import max_rate

    return max_rate(robot, payload=1.0).summary()


def _max_rate_lines(s: dict[str, Any]) -> list[str]:
    """The section of ``report.md`` on ``s["max_rate_1kg"]`` (none if absent)."""
    m = s.get("max_rate_1kg")
    if not m:
        return []
    vo, vs = m["closed_loop_time_optimal"], m["closed_loop_standard"]
    gain = 100.0 * (m["cpm_time_optimal"] / m["cpm_standard"] - 1.0)
    h = m.get("held")
    held = []
    if h:
        held = [
            f"**{h['cpm']:.1f} cycles/min held in closed loop**: the highest rate at which the "
            f"loop tuned on the robot's drive (section below), in its periodic steady state, has "
            f"no saturated sample and meets {h['accuracy_mm']:g} mm / {h['accuracy_deg']:g} deg "
            f"(measured torque reserve {100 * h['torque_reserve']:.1f} %). The feed-forward "
            "rates that follow are upper bounds of it: they give the feedback a fixed share of "
            "the torque and do not ask whether the loop holds.",
            "",
        ]
    bold = "" if h else "**"  # the held rate is the headline when there is one
    return [
        "## Maximum rate at 1 kg",
        "",
        *held,
        f"Within {100 * m['margin']:.0f} % of the motor torque "
        f"({', '.join(f'{v:g}' for v in m['torque_limits_Nm'])} N m; the rest is the "
        "controller's), the 25/305/25 mm cycle with a 1 kg payload runs at "
        f"{bold}{m['cpm_time_optimal']:.1f} cycles/min{bold} with the time-optimal timing "
        "(TOPP-RA on "
        f"the rigid model with friction) and {m['cpm_standard']:.1f} cycles/min with the best "
        f"standard motion law ({m['standard_law']}, bisection on cpm): +{gain:.1f} %; the "
        "paper runs it at 120 cycles/min. Closed loop (computed torque with the rigid model, "
        "rigid plant, torques clipped at the limits): time-optimal "
        f"{sum(vo['saturated_samples'])} saturated samples, peak position error "
        f"{max(vo['peak_position_error_mm']):.3f} mm; standard "
        f"{sum(vs['saturated_samples'])} saturated samples, "
        f"{max(vs['peak_position_error_mm']):.3f} mm. Limited by joint "
        f"{m['limiting_joint_time_optimal']} (time-optimal) and "
        f"{m['limiting_joint_standard']} (standard); see `schoenflies max-rate` and "
        "`docs/maxrate.md`.",
        "",
    ]


# ---- end of issue 13 ----------------------------------------------------------------------


# ---- issue 22: the controller one would run, on the robot's drive ----------------------------

#: Accuracy the report's held max rate asks for: steady-state peak position error [mm] and
#: orientation error [deg] (about the paper's Fig. 9 figures, 0.491 mm and 0.8 deg).
HELD_ACCURACY = (0.5, 1.0)
#: Cycles run back to back on the drive (cycle 1 and the last are reported).
DRIVE_CYCLES = 20


def _drive_summary(
    robot: Robot,
    cycle: Any,
    paper_ctrl: Any,
    one_cycle: Any,
    seed: int,
    maxiter: int,
    popsize: int,
) -> tuple[dict[str, Any], dict[str, SimulationResult], Any]:
    """The paper's gains, the one-cycle optimum and the tuned controller on the robot's
    drive: cycle 1 and the steady state, spectral radius, cycles to settle, torques; the
    runs; the tuned controller."""
    from .stability import stability
    from .tuning import drive_model, tune

    d = drive_model(robot, "robot")
    sim = d.simulate_options()
    tuned = tune(robot, cycle, seed=seed, maxiter=maxiter, popsize=popsize)
    ctrls = {
        "paper's gains": paper_ctrl,
        "one-cycle optimum (Eq. 26)": one_cycle,
        "tuned on the drive": tuned.controller,
    }
    runs: dict[str, SimulationResult] = {}
    out: dict[str, Any] = {}
    stab_opts = {k: v for k, v in sim.items() if "noise" not in k}
    for name, ctrl in ctrls.items():
        st = stability(robot, cycle, ctrl, **stab_opts)
        res = simulate(robot, cycle, ctrl, cycles=DRIVE_CYCLES, **sim)
        runs[name] = res
        first, last = res.cycle(0), res.cycle(-1)
        n = st.settle_cycles(STEADY_TOL)
        out[name] = {
            "gains": {k: float(v) for k, v in ctrl.gains().items() if np.isfinite(v)},
            "spectral_radius": float(st.spectral_radius),
            "settle_cycles": None if n is None or not np.isfinite(n) else int(n),
            "cycle_1": _metrics_json(first),
            "steady_state": _metrics_json(last),
        }
    return (
        {
            "drive": d.summary(),
            "cycles": DRIVE_CYCLES,
            "controllers": out,
            "tuning": {
                "payloads_kg": list(tuned.payloads),
                "seeds": list(tuned.seeds),
                "box": tuned.box.summary(),
                "simulations": tuned.nsim,
                "wall_time_s": tuned.wall_time,
                "worst_peak_position_error_mm": tuned.worst("peak_position_error_mm"),
                "worst_peak_orientation_error_deg": tuned.worst("peak_orientation_error_deg"),
                "worst_saturated_samples": int(tuned.worst("saturated_samples")),
                "controller_toml": tuned.to_toml(),
            },
        },
        runs,
        tuned.controller,
    )


def _held_summary(robot: Robot, tuned: Any, law: str) -> dict[str, Any]:
    """The rate the tuned loop holds at 1 kg with :data:`HELD_ACCURACY` on the standard
    motion law ``law`` (the headline)."""
    from .maxrate import held_rate

    return held_rate(robot, HELD_ACCURACY, controller=tuned, payload=1.0, motion_law=law).summary()


def _drive_figure(runs: dict[str, SimulationResult], drive: dict[str, Any]) -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    a, b = fig.subplots(1, 2)
    for i, (name, res) in enumerate(runs.items()):
        p = res.cycle_peaks()
        k = np.arange(1, res.n_cycles + 1)
        rho = drive["controllers"][name]["spectral_radius"]
        label = f"{name} (spectral radius {rho:.3f})"
        a.semilogy(k, p["peak_position_error_mm"], "o-", ms=3, color=f"C{i}", label=label)
        b.semilogy(k, p["peak_orientation_error_deg"], "o-", ms=3, color=f"C{i}")
    a.set_ylabel("peak position error [mm]")
    b.set_ylabel("peak orientation error [deg]")
    from matplotlib.ticker import FuncFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")

    def sparse(v: float, _: object) -> str:
        # Minor ticks labelled at 2, 3 and 5 times a decade only: 0.9 beside 1 overlaps.
        lead = v / 10 ** math.floor(math.log10(v)) if v > 0 else 0.0
        return f"{v:g}" if round(lead) in (2, 3, 5) else ""

    for ax in (a, b):
        ax.set_xlabel("cycle")
        ax.grid(True, which="both", alpha=0.3)
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(FuncFormatter(sparse))
        ax.tick_params(axis="y", which="minor", labelsize=7)
    fig.legend(loc="outside lower center", ncol=2, frameon=False, fontsize=8)
    dr = drive["drive"]
    fig.suptitle(
        f"On the robot's drive ({dr['control_rate_Hz']:g} Hz, {dr['encoder_counts']} counts/rev, "
        f"{dr['velocity_estimator']} velocity, {dr['computation_delay_periods']} period delay, "
        f"{dr['torque_noise_Nm']:g} N m noise): per-cycle peak errors",
        fontsize=9,
    )
    return fig


def _drive_lines(s: dict[str, Any]) -> list[str]:
    """The section of ``report.md`` on ``s["drive"]`` (none if absent)."""
    dv = s.get("drive")
    if not dv:
        return []
    d = dv["drive"]
    head = (
        "| controller | gains | spectral radius | cycles to settle (1 %) | cycle 1: pos. [mm] / "
        "orient. [deg] | steady state: pos. [mm] / orient. [deg] | peak / RMS tau [N m] | "
        "saturated samples |"
    )
    lines = [
        "## On the robot's drive",
        "",
        f"The paper's figures above run with exact sensors (the paper's Simscape model). The "
        f"robot's drive: {d['control_rate_Hz']:g} Hz, {d['encoder_counts']} counts/rev encoder, "
        f"{d['velocity_estimator']} velocity"
        + (f" ({d['velocity_cutoff_Hz']:g} Hz)" if d["velocity_cutoff_Hz"] else "")
        + f", {d['sensor_delay_periods']} period(s) sensor and "
        f"{d['computation_delay_periods']} period(s) computation delay, "
        f"{d['torque_noise_Nm']:g} N m torque noise. {dv['cycles']} cycles back to back from "
        "rest; the spectral radius is that of the periodic loop (Floquet multipliers, "
        "`sf.stability`), the steady state the last cycle (`drive_steady_state.png`).",
        "",
        head,
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, c in dv["controllers"].items():
        g = ", ".join(f"{k} {v:.4g}" for k, v in c["gains"].items())
        c1, ss = c["cycle_1"], c["steady_state"]
        n = "-" if c["settle_cycles"] is None else str(c["settle_cycles"])
        lines.append(
            f"| {name} | {g} | {c['spectral_radius']:.3f} | {n} | "
            f"{max(c1['peak_position_error_mm']):.3f} / {c1['peak_orientation_error_deg']:.3f} | "
            f"{max(ss['peak_position_error_mm']):.3f} / {ss['peak_orientation_error_deg']:.3f} | "
            f"{max(ss['peak_tau_Nm']):.1f} / {max(ss['rms_tau_Nm']):.1f} | "
            f"{sum(ss['saturation_counts'])} |"
        )
    t = dv["tuning"]
    lines += [
        "",
        f"Tuned (`sf.tune`, `schoenflies tune`): computed torque with the lumped model, "
        f"searched in a box from the drive (bandwidth {t['box']['w_rad_s'][0]:.0f} to "
        f"{t['box']['w_rad_s'][1]:.0f} rad/s, upper end set by the drive's "
        f"{t['box']['w_max_set_by']}), for the steady state over payloads "
        f"{', '.join(f'{p:g}' for p in t['payloads_kg'])} kg and noise seeds {t['seeds']}: "
        f"worst {t['worst_peak_position_error_mm']:.3f} mm / "
        f"{t['worst_peak_orientation_error_deg']:.3f} deg, "
        f"{t['worst_saturated_samples']} saturated samples ({t['simulations']} simulations, "
        f"{t['wall_time_s']:.1f} s). Its `controller.toml`:",
        "",
        "```toml",
        t["controller_toml"].rstrip(),
        "```",
        "",
    ]
    h = s.get("max_rate_1kg", {}).get("held")
    if h:
        lines += [
            f"**Max rate held at 1 kg: {h['cpm']:.1f} cycles/min**: the highest rate at which "
            f"the tuned loop on this drive, in its periodic steady state, has no saturated "
            f"sample and meets {h['accuracy_mm']:g} mm / {h['accuracy_deg']:g} deg "
            f"({h['peak_position_error_mm']:.3f} mm / {h['peak_orientation_error_deg']:.3f} "
            f"deg there, spectral radius {h['spectral_radius']:.3f}, limited by "
            f"{h['limited_by']}). The torque reserve it leaves is measured: "
            f"{100 * h['torque_reserve']:.1f} % of the limit at the peak, where the "
            f"feed-forward alone takes {100 * h['feedforward_share']:.1f} %. The "
            f"feed-forward-only rate of the same law ({h['motion_law']}), "
            f"{h['cpm_upper_bound_feedforward']:.1f} cycles/min, is an upper bound "
            "(`docs/maxrate.md`, `docs/tuning.md`).",
            "",
        ]
    return lines


# ---- end of issue 22 ----------------------------------------------------------------------


def _f(v: float, nd: int = 3) -> str:
    return f"{v:.{nd}f}"


def _transmission(robot: Robot) -> str:
    """The platform transmission in words (the core's ``Platform`` gearing and architecture)."""
    pf = robot.platform
    if pf.gearing == "screw pair":
        return f"screw pair along z ({pf.architecture} platform)"
    ax = ", ".join(f"{v:g}" for v in pf.axis)
    return f"{pf.gearing} along ({ax}) ({pf.architecture} platform)"


def _robot_name(s: dict[str, Any]) -> str:
    r = s["robot"]
    sha = f", TOML SHA-256 `{r['toml_sha256'][:16]}...`" if r.get("toml_sha256") else ""
    if r.get("file"):
        what = "the default prototype" if r.get("is_prototype") else "not the default prototype"
        return f"`{r['file']}` ({what}{sha})"
    if r.get("is_prototype", False):
        return f"the default prototype (`data/prototype.toml`{sha})"
    return f"a robot given in Python (not the default prototype{sha})"


def _largest_error_bullet(s: dict[str, Any]) -> str:
    """Which axis carries the largest position error, against the paper's axis."""
    pa = s["paper"]
    lines = []
    for label, key in (("paper's", "paper_gains"), ("optimised", "optimized_gains")):
        e = np.abs(np.asarray(s[key]["position_error_at_peak_mm"]))
        lines.append((label, "xyz"[int(np.argmax(e))], float(np.max(e))))
    axis = lines[0][1]
    same = axis == pa["peak_position_axis"]
    return (
        f"- **The largest position error is along {axis}** ({lines[0][2]:.4f} mm with the "
        f"paper's gains, along {lines[1][1]} with {lines[1][2]:.4f} mm with the optimised "
        f"ones){', as' if same else ', not along ' + pa['peak_position_axis'] + ' as'} in the "
        f"paper ({pa['peak_position_error_mm']:g} mm). "
        + (
            ""
            if same
            else "The cycle moves 305 mm along x and 25 mm along z: the horizontal "
            "accelerations, and so the inertial torques and the model mismatch they excite, "
            "are the larger, and the error follows them."
        )
    )


def _bound_lines(s: dict[str, Any]) -> list[str]:
    op = s["optimization"]
    hits = op.get("on_bound") or {}
    if not hits:
        return []
    parts = []
    for name, side in hits.items():
        lo, hi = op["bounds"][name]
        parts.append(
            f"{name} = {op[name]:.4g} sits on the {side} bound "
            f"{hi if side == 'upper' else lo:g} of the search box [{lo:g}, {hi:g}]"
        )
    return [
        "**On a bound:** " + "; ".join(parts) + ". The search box, not a stationary point "
        "of the objective, stops the search there (the paper's kd = 1000 sits on its bound "
        "too): it is the best gain the box allows, and a wider box may lower the objective "
        "further.",
        "",
    ]


def _torque_bullet(s: dict[str, Any]) -> str:
    tau = s["paper_gains"]["peak_tau_Nm"]
    top = sorted(int(i) + 1 for i in np.argsort(tau)[-2:])
    if top == [2, 4]:
        return (
            "- **Joints 2 and 4 carry the largest torques**, as in the paper: they are the limbs "
            "on the carrier sub-platform, which carries the end effector and the payload."
        )
    return (
        f"- **Joints {top[0]} and {top[1]} carry the largest torques** here; the paper reports "
        "joints 2 and 4."
    )


def _lambda_bullet(s: dict[str, Any]) -> str:
    base = s["baselines"]
    with_lam = base.get("computed torque (lumped model, paper's lambda)", {})
    no_lam = base.get("computed torque (lumped model, lambda = 0)", {})
    if "iae_rad_s" not in with_lam or "iae_rad_s" not in no_lam:
        return "- **The paper's lambda term**: see the baselines table."
    if no_lam["iae_rad_s"] >= with_lam["iae_rad_s"]:
        return (
            "- **The paper's lambda term helps on this plant**: with lambda = 0 the objective of "
            f"Eq. 26 is {_f(1e3 * no_lam['iae_rad_s'], 4)} instead of "
            f"{_f(1e3 * with_lam['iae_rad_s'], 4)} mrad s."
        )
    return (
        "- **The paper's lambda term costs accuracy on our plant**: "
        "`lambda (sin theta - sin theta_dot)` (our reading of Eq. 23) is not zero at rest, so "
        "the controller adds torque that our plant (viscous + Coulomb friction) does not ask "
        f"for; with lambda = 0 the objective of Eq. 26 is {_f(1e3 * no_lam['iae_rad_s'], 4)} "
        f"instead of {_f(1e3 * with_lam['iae_rad_s'], 4)} mrad s and the peak x error "
        f"{_f(no_lam['peak_position_error_mm'][0], 3)} instead of "
        f"{_f(with_lam['peak_position_error_mm'][0], 3)} mm. On the paper's Simscape plant it "
        "may have modelled a real disturbance."
    )


def _slow_pole(kp: float, kd: float) -> float:
    """The slow root of ``s^2 + kd s + kp`` [1/s] (real part if complex)."""
    disc = kd * kd - 4.0 * kp
    return (-kd + np.sqrt(disc)) / 2.0 if disc >= 0.0 else -kd / 2.0


def _steady_section(s: dict[str, Any]) -> list[str]:
    ss = s["steady_state"]
    runs = ss["runs"]
    names = list(runs)
    paper, one, pid = runs[names[0]], runs[names[1]], runs[names[3]]
    n = ss["max_cycles"]

    def pk(m: dict[str, Any]) -> str:
        return (
            f"{_f(max(m['peak_position_error_mm']), 3)} / "
            f"{_f(m['peak_orientation_error_deg'], 3)} / {_f(1e3 * m['iae_rad_s'], 4)}"
        )

    def settle(r: dict[str, Any]) -> str:
        return str(r["steady_cycle"]) if r["steady_cycle"] is not None else f"not within {n}"

    pole = _slow_pole(s["paper"]["kp"], s["paper"]["kd"])
    pole_one = _slow_pole(s["optimization"]["kp"], s["optimization"]["kd"])
    sp, lp = paper["single_cycle"], paper["last_cycle"]
    k_paper = paper["steady_cycle"]
    lines = [
        "## Periodic steady state: what one cycle from rest hides",
        "",
        "The paper's figures, and Eq. 26 as the paper wrote it, are one cycle that starts on the "
        f"reference at rest. Run back to back ({n} cycles), the errors grow: with the paper's "
        "gains the per-cycle peak position error goes from "
        f"{_f(max(sp['peak_position_error_mm']), 3)} mm in the first cycle to "
        f"{_f(max(lp['peak_position_error_mm']), 3)} mm in cycle {n}, "
        f"the peak orientation error from {_f(sp['peak_orientation_error_deg'], 2)} to "
        f"{_f(lp['peak_orientation_error_deg'], 2)} deg"
        + (
            f" (settled, i.e. changing by less than {100 * ss['tol']:g} % per cycle, from cycle "
            f"{k_paper} on)."
            if k_paper is not None
            else f" (not settled to {100 * ss['tol']:g} % per cycle within {n} cycles)."
        ),
        f"The error dynamics `s^2 + kd s + kp` have a slow pole at {pole:.3f} 1/s (time "
        f"constant {-1.0 / pole:.2f} s, {-1.0 / pole / s['cycle']['period_s']:.1f} cycles): one "
        f"{s['cycle']['period_s']:.1f} s cycle from rest shows a transient that is still "
        "growing, not the error the robot runs with, and Eq. 26 over that one cycle scores the "
        "transient: it rewards gains that keep the first cycle small whatever the error later "
        f"(the one-cycle optimum here: kd = {_f(s['optimization']['kd'], 1)} 1/s, slow pole "
        f"{pole_one:.3f} 1/s, and a cycle-{n} orientation error of "
        f"{_f(runs[names[1]]['last_cycle']['peak_orientation_error_deg'], 2)} deg).",
        "",
        f"The steady-state optimum minimises Eq. 26 over cycle {ss['optimized_on_cycles']} of "
        f"{ss['optimized_on_cycles']} back-to-back cycles: kp = {_f(ss['optimization']['kp'], 1)} "
        f"1/s^2, kd = {_f(ss['optimization']['kd'], 1)} 1/s, lambda = "
        f"{_f(ss['optimization']['lam'], 3)} N m ({ss['optimization']['nsim']} simulations, "
        f"{ss['optimization']['wall_time_s']:.1f} s).",
        "",
        "| controller | gains | cycle 1: peak position [mm] / orientation [deg] / Eq. 26 "
        f"[mrad s] | cycle 6 | cycle {n} | settles at cycle |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        g = ", ".join(f"{k} = {v:g}" for k, v in r["gains"].items())
        six = pk(r["sixth_cycle"]) if r["sixth_cycle"] else "-"
        lines.append(
            f"| {name} | {g} | {pk(r['single_cycle'])} | {six} | {pk(r['last_cycle'])} | "
            f"{settle(r)} |"
        )
    six_pid = pid["sixth_cycle"]["peak_orientation_error_deg"]
    six_ct = paper["sixth_cycle"]["peak_orientation_error_deg"]
    lines += [
        "",
        f"Integral action: over 6 cycles the PID computed torque (ki = {ss['pid_ki']:g} 1/s^3 at "
        "the paper's kp, kd, lambda) "
        + ("lowers" if six_pid < six_ct else "does not lower")
        + f" the last cycle's peak orientation error to {_f(six_pid, 3)} deg against "
        f"{_f(six_ct, 3)} deg with ki = 0; in cycle {n} it is "
        f"{_f(pid['last_cycle']['peak_orientation_error_deg'], 3)} against "
        f"{_f(paper['last_cycle']['peak_orientation_error_deg'], 3)} deg. The optimised "
        f"one-cycle gains give {_f(one['last_cycle']['peak_orientation_error_deg'], 3)} deg in "
        f"cycle {n} (`steady_state.png`).",
        "",
    ]
    return lines


def render_report(s: dict[str, Any]) -> str:
    """``report.md`` from a summary dict (the content of ``summary.json``)."""
    pg, og, pa, op = s["paper_gains"], s["optimized_gains"], s["paper"], s["optimization"]
    cyc = s["cycle"]
    lines = [
        "# Reproduction of the seed paper",
        "",
        "Generated by `schoenflies reproduce` (schoenflies "
        f"{s['schoenflies_version']}, {s['elapsed_s']:.1f} s on {s['machine']['processor']}).",
        "",
        "## Setup",
        "",
        f"- Robot: {_robot_name(s)}, working mode "
        f"`{s['robot']['working_mode']}`, {s['robot']['platform']} of lead "
        f"{s['robot']['platform_lead_m_per_rev'] * 1e3:.0f} mm/rev, "
        f"payload {s['robot']['payload_kg']:g} kg.",
        f"- Test cycle: {cyc['rise_mm']:.1f} mm up, {cyc['span_mm']:.1f} mm across, down and back "
        f"at {cyc['cpm']:g} cycles/min (period {cyc['period_s']:.3f} s); path "
        f"{cyc['path_length_mm']:.0f} mm, peak speed {cyc['peak_speed_m_s']:.2f} m/s, "
        f"peak acceleration {cyc['peak_acceleration_m_s2']:.1f} m/s^2 (Figure 5: "
        "`fig5_trajectory.png`).",
        "- Controller: computed torque (Eq. 24-25) with the lumped model of the paper (Eq. 21-22) "
        "and the lambda term; plant: the rigid-body model with joint friction; control at "
        f"{s['setup']['control_rate_Hz']:.0f} Hz with zero-order hold. Every run uses the "
        '**ideal drive** (`drive="ideal"`: exact angles and rates, no delay, no noise): the '
        "paper's Simscape model has ideal sensors. The robot file's `[drive]` section (encoder, "
        "velocity filter, delays, noise) is not used here.",
        "",
        "## Our figures beside the paper's",
        "",
        "| quantity | paper | ours, paper's gains | ours, optimised gains |",
        "|---|---|---|---|",
        f"| k_p [1/s^2] | {pa['kp']:g} | {pa['kp']:g} | {_f(op['kp'], 1)} |",
        f"| k_D [1/s] | {pa['kd']:g} | {pa['kd']:g} | {_f(op['kd'], 1)} |",
        f"| lambda [N m] | {pa['lam']:g} | {pa['lam']:g} | {_f(op['lam'], 3)} |",
    ]
    for i in range(4):
        paper_tau = f"~{pa['peak_torque_Nm']:g}" if (i + 1) in pa["peak_torque_joints"] else "-"
        lines.append(
            f"| peak torque, joint {i + 1} [N m] | {paper_tau} | {_f(pg['peak_tau_Nm'][i], 2)} | "
            f"{_f(og['peak_tau_Nm'][i], 2)} |"
        )
    for j, ax in enumerate("xyz"):
        paper_e = f"{pa['peak_position_error_mm']:g}" if ax == pa["peak_position_axis"] else "-"
        lines.append(
            f"| peak position error {ax} [mm] | {paper_e} | "
            f"{_f(pg['position_error_at_peak_mm'][j], 4)} | "
            f"{_f(og['position_error_at_peak_mm'][j], 4)} |"
        )
    lines += [
        f"| peak orientation error [deg] | {pa['peak_orientation_error_deg']:g} | "
        f"{_f(pg['peak_orientation_error_deg'], 4)} | {_f(og['peak_orientation_error_deg'], 4)} |",
        f"| integral of abs(e)_2 dt (Eq. 26) [mrad s] | - | {_f(1e3 * pg['iae_rad_s'], 4)} | "
        f"{_f(1e3 * og['iae_rad_s'], 4)} |",
        "",
        f"The optimiser ({op['objective']}, differential evolution seeded with {op['seed']}, "
        f"at most {op['maxiter']} generations of {op['popsize']} x 3, then L-BFGS-B) ran "
        f"{op['nsim']} simulations ({op['ndiverged']} of them "
        f"{'diverged and was' if op['ndiverged'] == 1 else 'diverged and were'} penalised) in "
        f"{op['wall_time_s']:.1f} s (`optimization.png`). The optimum "
        f"{'lowers' if og['iae_rad_s'] <= pg['iae_rad_s'] else 'raises'} the objective of "
        f"Eq. 26 by {abs(100 * (1 - og['iae_rad_s'] / pg['iae_rad_s'])):.0f} % against the "
        "paper's "
        f"gains; the peak orientation error goes from {_f(pg['peak_orientation_error_deg'], 3)} "
        f"to {_f(og['peak_orientation_error_deg'], 3)} deg: Eq. 26 weighs the four joint errors "
        "alike, while `phi` follows the difference between the slider's and the carrier's "
        "limbs' errors, amplified by the platform transmission (the last row of `J` reaches "
        f"{s['robot']['phi_gain_rad_per_rad']:.0f} rad/rad at home). "
        "`--objective max_pose_error` optimises the pose instead.",
        "",
    ]
    lines += _bound_lines(s)
    lines += _steady_section(s)
    lines += [
        "## Baselines",
        "",
        "At the paper's gains; the PD laws act on torque, so they get the paper's gains times "
        f"the mean joint inertia of the lumped model at home "
        f"({s['baseline_gains']['mean_joint_inertia_kg_m2']:.4f} kg m^2): "
        f"k_p = {s['baseline_gains']['kp_Nm_per_rad']:.1f} N m/rad, "
        f"k_D = {s['baseline_gains']['kd_Nm_s_per_rad']:.1f} N m s/rad.",
        "",
        "| controller | peak abs(e) [mrad] | peak position error [mm] | "
        "peak orientation error [deg] | integral abs(e)_2 dt [mrad s] |",
        "|---|---|---|---|---|",
    ]
    for name, m in s["baselines"].items():
        if "diverged_at_s" in m:
            lines.append(f"| {name} | diverged at t = {m['diverged_at_s']:.3f} s | | | |")
            continue
        lines.append(
            f"| {name} | {_f(max(m['peak_e_mrad']), 3)} | "
            f"{_f(max(m['peak_position_error_mm']), 4)} | "
            f"{_f(m['peak_orientation_error_deg'], 4)} | {_f(1e3 * m['iae_rad_s'], 4)} |"
        )
    lines += [
        "",
        "## Why the numbers differ",
        "",
        "- **Table 1 is missing** from the paper's text: masses, inertias and the platform's "
        "lead are reconstructed (`docs/parameters.md`): the Aalborg Ragnar's geometry and link "
        f"masses, our choice of the lead of the {s['robot']['platform']}, the platform split, "
        "the arm's centre of mass, the rotor, "
        "the end effector and the friction. Peak torques scale with these masses; the paper's "
        "~48 N m implies heavier moving parts, a reflected actuator inertia, or harder "
        "accelerations than ours.",
        "- **The motion law of Figure 5 is not given**: we use overlapped rest-to-rest "
        "cycloidal moves (`docs/trajectories.md`); the peak acceleration above drives the "
        "inertial torques and the tracking errors.",
        "- **The plant differs**: the paper's Simscape model is not available; our plant is the "
        "rigid-body model of `docs/model.md` (arm inertia and centre of mass, reflected rotor, "
        "slender-rod distal links, end effector and payload inertia) with viscous and Coulomb "
        "joint friction. The controller keeps the paper's lumped model, so the tracking error "
        "is the model mismatch the feedback has to reject; its size depends on how different "
        "the two models are, which the paper does not quantify.",
        "- **The pose errors follow from the joint errors** through the Jacobian: the "
        "orientation error is amplified by the platform transmission (1 mm of relative travel "
        f"of the sub-platforms is {360.0 / (s['robot']['platform_lead_m_per_rev'] * 1e3):.1f} "
        "deg of "
        "end-effector rotation), so the lead we chose sets the ratio of orientation to position "
        "error.",
        _largest_error_bullet(s),
        _lambda_bullet(s),
        _torque_bullet(s),
        "",
        "## Files",
        "",
        "- `fig5_trajectory.*`: the test cycle (paper Fig. 5).",
        "- `fig7_joint_errors_torques_*.*`, `fig8_rate_errors_*.*`, `fig9_pose_errors_*.*`: "
        "paper Fig. 7-9, with the paper's and the optimised gains.",
        "- `workspace.*`: usable workspace at three heights; `optimization.*`: the search; "
        "`steady_state.*`: per-cycle peak errors over the cycles run back to back; "
        "`drive_steady_state.*`: the same on the robot's drive (paper's gains, one-cycle "
        "optimum, tuned controller); `payload_steady_state.*`: the part picked and placed "
        "every cycle, per-cycle peak errors and the adaptive law's estimate.",
        "- `timeseries_*.csv`: time series (SI units, header names); `summary.json`: every "
        "number of this report.",
        "",
    ]
    lines += _max_rate_lines(s)  # issue 13
    lines += _drive_lines(s)  # issue 22
    lines += payload_lines(s.get("pick_and_place"))  # issue 23
    return "\n".join(lines)
