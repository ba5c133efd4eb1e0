"""The payoff of identification: computed torque with the identified model against the
nominal one, on a plant that is not the nominal robot (``docs/identification.md``).

The controller's model and the plant are different robots here:
:func:`schoenflies.simulate` runs the *plant* robot with the controller built on the *model*
robot (``controller_robot=``; same geometry, other masses and friction).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._drive import FROM_DRIVE
from ..control import ComputedTorque, Controller

if TYPE_CHECKING:
    from ..robot import Robot
    from ..trajectory import CartesianTrajectory

__all__ = ["KeptCurrent", "PayoffRow", "PayoffTable", "SteadyStateRow", "kept_current", "payoff"]


@dataclass(frozen=True)
class PayoffRow:
    """Tracking of one controller model: peak joint error [mrad], peak position error per
    axis [mm], peak orientation error [deg], integral of |e|_2 [rad s], RMS torque [N m]."""

    model: str
    peak_e_mrad: float
    peak_position_error_mm: float
    peak_orientation_error_deg: float
    iae_rad_s: float
    rms_tau_Nm: float


@dataclass(frozen=True)
class PayoffTable:
    """Rows of :func:`payoff` and what was run."""

    rows: tuple[PayoffRow, ...]
    setting: str

    def markdown(self) -> str:
        """The table in Markdown, units in the header."""
        head = (
            "| controller model | peak abs(e) [mrad] | peak position error [mm] | "
            "peak orientation error [deg] | integral abs(e) dt [rad s] | RMS torque [N m] |"
        )
        lines = [head, "|---|---|---|---|---|---|"]
        for r in self.rows:
            lines.append(
                f"| {r.model} | {r.peak_e_mrad:.4g} | {r.peak_position_error_mm:.4g} | "
                f"{r.peak_orientation_error_deg:.4g} | {r.iae_rad_s:.4g} | {r.rms_tau_Nm:.4g} |"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return f"{self.setting}\n\n{self.markdown()}"

    def row(self, model: str) -> PayoffRow:
        """The row of ``model``."""
        return next(r for r in self.rows if r.model == model)


def payoff(
    plant: Robot,
    models: dict[str, Robot],
    trajectory: CartesianTrajectory | None = None,
    *,
    controller: Controller | None = None,
    plant_model: str = "rigid",
    cycles: int = 3,
    control_rate: Any = FROM_DRIVE,
    drive: Any = "ideal",
) -> PayoffTable:
    """Track ``trajectory`` (default the pick-and-place cycle) on ``plant`` with
    ``controller`` (default computed torque with the rigid model and its friction, the
    paper's gains) built on each robot of ``models`` ({label: robot}); metrics of the last
    of ``cycles`` cycles (the periodic steady state, not the transient from rest).
    ``drive``: as :func:`~schoenflies.simulate`'s; ``"ideal"`` by default, so the table shows
    what the model buys without the drive's noise floor (``"robot"`` for the robot's drive).
    ``control_rate`` [Hz]: default the drive's (the robot file's ``drive.control_rate``)."""
    from ..simulation import simulate
    from ..trajectory import pick_and_place_cycle

    traj = pick_and_place_cycle(robot=plant) if trajectory is None else trajectory
    ctrl = controller or ComputedTorque(model="rigid", friction="params", lam=0.0)
    rows = []
    rate = 0.0
    for label, model in models.items():
        res = simulate(
            plant,
            traj,
            ctrl,
            controller_robot=model,
            plant=plant_model,
            control_rate=control_rate,
            cycles=cycles,
            drive=drive,
        )
        rate = res.options["sample_rate"]
        last = res.t >= res.t[-1] - traj.duration + 0.5 / rate
        e = res.e[last]
        pe = res.pose_error[last]
        norm = np.linalg.norm(e, axis=1)
        rows.append(
            PayoffRow(
                model=label,
                peak_e_mrad=float(1e3 * np.max(np.abs(e))),
                peak_position_error_mm=float(1e3 * np.max(np.abs(pe[:, :3]))),
                peak_orientation_error_deg=float(np.degrees(np.max(np.abs(pe[:, 3])))),
                iae_rad_s=float(np.trapezoid(norm, res.t[last])),
                rms_tau_Nm=float(np.sqrt(np.mean(res.tau[last] ** 2))),
            )
        )
    setting = (
        f"{type(ctrl).__name__}(kp={ctrl.kp:g}, kd={ctrl.kd:g}"
        + (f", model {ctrl.model}" if hasattr(ctrl, "model") else "")  # type: ignore[attr-defined]
        + f") on the {plant_model} plant of the real robot, "
        f"{drive if isinstance(drive, str) else 'given'} drive at {rate:g} Hz, "
        f"last of {cycles} cycles of a {traj.duration:g} s trajectory"
    )
    return PayoffTable(tuple(rows), setting)


# ---- the model kept current: a log of the normal cycle, identified and fed back ---------------
@dataclass(frozen=True)
class SteadyStateRow:
    """The periodic steady state (the last cycle of a run) of one controller with one model:
    peak and RMS position error [mm] (largest axis), peak and RMS orientation error [deg],
    RMS torque [N m] (largest joint)."""

    controller: str
    model: str
    peak_position_error_mm: float
    rms_position_error_mm: float
    peak_orientation_error_deg: float
    rms_orientation_error_deg: float
    rms_tau_Nm: float


@dataclass(frozen=True, eq=False)
class KeptCurrent:
    """What :func:`kept_current` found: the identification of the cycle log and the steady
    state of each controller with the nominal, identified and true models."""

    identification: Any  # IdentificationResult
    rows: tuple[SteadyStateRow, ...]
    setting: str

    def row(self, controller: str, model: str) -> SteadyStateRow:
        """The row of ``controller`` with ``model`` (``"nominal"``, ``"identified"``,
        ``"true"``)."""
        for r in self.rows:
            if r.controller == controller and r.model == model:
                return r
        raise KeyError((controller, model))

    def markdown(self) -> str:
        """The steady-state table in Markdown, units in the header."""
        head = (
            "| controller | model | peak position error [mm] | RMS position error [mm] | "
            "peak orientation error [deg] | RMS orientation error [deg] | RMS torque [N m] |"
        )
        lines = [head, "|---|---|---:|---:|---:|---:|---:|"]
        for r in self.rows:
            lines.append(
                f"| {r.controller} | {r.model} | {r.peak_position_error_mm:.4g} | "
                f"{r.rms_position_error_mm:.4g} | {r.peak_orientation_error_deg:.4g} | "
                f"{r.rms_orientation_error_deg:.4g} | {r.rms_tau_Nm:.4g} |"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return f"{self.setting}\n\n{self.markdown()}"


def _default_controllers() -> dict[str, Controller]:
    """The default controller of :func:`kept_current`: computed torque with the rigid model
    and the model's friction (what an identified model feeds), the paper's gains, no lambda
    term (the plant has none)."""
    return {
        "computed torque (paper's gains)": ComputedTorque(model="rigid", friction="params", lam=0.0)
    }


def kept_current(
    nominal: Robot,
    plant: Robot,
    trajectory: CartesianTrajectory | None = None,
    *,
    controllers: dict[str, Controller] | None = None,
    record_cycles: int = 10,
    cycles: int = 20,
    log: Any = None,
    seed: int = 0,
    drive: Any = "robot",
    progress: Any = None,
    **identify_options: Any,
) -> KeptCurrent:
    """The model kept current from the robot's own log (``docs/identification.md``).

    1. **Record**: ``plant`` (the real machine: other payload, friction, ...) runs
       ``trajectory`` (default the pick-and-place cycle at 120 cycles/min) ``record_cycles``
       times on its drive (the robot file's ``[drive]``: rate, encoder, velocity filter,
       delay, torque noise; noise seed ``seed``) under the first of ``controllers`` built on
       the ``nominal`` model; the log is what the drive records: the angles through its
       encoder, the commanded torques held over each period. With ``log`` (a ``.mcap`` or
       ``.csv`` path) it is written there and read back (``.csv`` as held commands).
    2. **Identify** it with ``nominal`` as the prior, ``unexcited="prior"``: what the cycle
       does not excite keeps the nominal value (``identification.not_identified``).
    3. **Feed back**: every controller with the nominal, the identified
       (``identification.robot``) and the true (``plant``) model runs ``cycles`` cycles on
       the same plant and drive (noise seed ``seed + 1``); the rows are the last cycle, the
       periodic steady state.

    ``drive``: as :func:`~schoenflies.simulate`'s (default the plant's ``[drive]``; the
    encoder of the log is the drive's). ``progress``: called with each stage's name.
    ``identify_options`` go to :func:`~schoenflies.identify.identify` (``cutoff``,
    ``min_excitation``, ...).
    """
    import warnings

    from .. import _checks
    from ..errors import ParameterError, UnidentifiableWarning
    from ..robot import Robot
    from ..simulation import simulate
    from ..trajectory import pick_and_place_cycle
    from .estimation import identify
    from .logs import load_log

    for name, r in (("nominal", nominal), ("plant", plant)):
        if not isinstance(r, Robot):
            raise ParameterError(
                f"{name} = {_checks.show(r)} must be a schoenflies.Robot", key=name
            )
    record_cycles = _checks.integer("record_cycles", record_cycles, 1, 10_000)
    cycles = _checks.integer("cycles", cycles, 2, 10_000)
    ctrls = _default_controllers() if controllers is None else dict(controllers)
    if not ctrls or not all(isinstance(c, Controller) for c in ctrls.values()):
        raise ParameterError(
            "controllers must be a non-empty dict {label: schoenflies.Controller}",
            key="controllers",
        )
    say = progress if callable(progress) else (lambda _stage: None)
    traj = pick_and_place_cycle(robot=nominal) if trajectory is None else trajectory
    first = next(iter(ctrls.values()))

    say("recording the cycle log")
    rec = simulate(
        plant, traj, first, controller_robot=nominal, cycles=record_cycles, seed=seed, drive=drive
    )
    counts = int(rec.options["drive"]["encoder_counts"]) or None
    if log is not None:
        from pathlib import Path

        path = Path(log)
        if path.suffix.lower() == ".mcap":
            rec.to_mcap(path)
            lg = load_log(path)
        elif path.suffix.lower() == ".csv":
            rec.to_csv(path)
            lg = load_log(path, hold=rec.options["control_rate"] is not None)
        else:
            raise ParameterError(
                f"log = {path}: expected a .mcap or .csv file name", key="log", value=str(path)
            )
    else:
        lg = load_log(rec)
    lg = lg.with_measurement(encoder_counts=counts)

    say("identifying")
    with warnings.catch_warnings():
        # Expected on a cycle log: what it does not excite is held (and recorded in the
        # result's not_identified).
        warnings.simplefilter("ignore", UnidentifiableWarning)
        ident = identify(nominal, lg, unexcited="prior", **identify_options)
    models = {"nominal": nominal, "identified": ident.robot, "true": plant}

    rows = []
    rate = 0.0
    for label, ctrl in ctrls.items():
        for mname, model in models.items():
            say(f"steady state: {label}, {mname} model")
            res = simulate(
                plant, traj, ctrl, controller_robot=model, cycles=cycles, seed=seed + 1, drive=drive
            )
            rate = res.options["sample_rate"]
            last = res.cycle(-1)
            pe = last.pose_error
            rows.append(
                SteadyStateRow(
                    controller=label,
                    model=mname,
                    peak_position_error_mm=float(1e3 * np.max(np.abs(pe[:, :3]))),
                    rms_position_error_mm=float(
                        1e3 * np.max(np.sqrt(np.mean(pe[:, :3] ** 2, axis=0)))
                    ),
                    peak_orientation_error_deg=float(np.degrees(np.max(np.abs(pe[:, 3])))),
                    rms_orientation_error_deg=float(np.degrees(np.sqrt(np.mean(pe[:, 3] ** 2)))),
                    rms_tau_Nm=float(np.max(np.sqrt(np.mean(last.tau**2, axis=0)))),
                )
            )
    setting = (
        f"{traj.duration:g} s cycle on the plant's drive ({rec.options['drive_source']}, "
        f"{rate:g} Hz); log: {record_cycles} cycles under the nominal model, "
        + (f"angles through the {counts}-count encoder" if counts else "exact angles")
        + f", held commands; steady state: cycle {cycles} of {cycles}"
    )
    return KeptCurrent(ident, tuple(rows), setting)
