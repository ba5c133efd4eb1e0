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

__all__ = ["PayoffRow", "PayoffTable", "payoff"]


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
