"""The check of a trajectory against a robot: the core's one usability verdict per sample
(reachability, platform travel, singularities, joint limits, arm clearance, joint-angle
jumps), and a report of the margins."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _core
from ..errors import ParameterError, TrajectoryError
from ._common import Array, _non_negative

if TYPE_CHECKING:
    from .container import CartesianTrajectory


@dataclass(frozen=True)
class CheckReport:
    """Result of :func:`check` on a trajectory that passed.

    Attributes:
        min_det_jx_normalized: smallest ``|det_jx_normalized|`` and the time [s] it occurs.
        min_jtheta_normalized: smallest ``min_jtheta_normalized`` and its time [s].
        max_j_condition: largest condition number of ``J`` and its time [s].
        thresholds: the thresholds used (``parallel``, ``serial``, optionally ``condition``).
        theta_range: (theta_min (4,), theta_max (4,)) over the trajectory [rad].
        joint_limits: the robot's (theta_min (4,), theta_max (4,)) [rad].
    """

    min_det_jx_normalized: tuple[float, float]
    min_jtheta_normalized: tuple[float, float]
    max_j_condition: tuple[float, float]
    thresholds: dict[str, float]
    theta_range: tuple[Array, Array]
    joint_limits: tuple[Array, Array]

    @property
    def joint_margin(self) -> Array:
        """Smallest distance of each joint to its limits over the trajectory (4,) [rad]."""
        lo, hi = self.theta_range
        lim_lo, lim_hi = self.joint_limits
        return np.minimum(lo - lim_lo, lim_hi - hi)

    def __str__(self) -> str:
        th = self.thresholds
        cond_limit = f"{th['condition']:.3g}" if "condition" in th else "-"
        rows = [
            ("min |det J_x| (normalized)", self.min_det_jx_normalized, f"{th['parallel']:.3g}"),
            ("min |J_theta,ii| (normalized)", self.min_jtheta_normalized, f"{th['serial']:.3g}"),
            ("max cond(J)", self.max_j_condition, cond_limit),
        ]
        lines = ["trajectory check passed: reachable, clear of singularities and joint limits"]
        lines += [
            f"  {n:<30} {v:>10.4g} at t = {t:.4f} s  (threshold {lim})" for n, (v, t), lim in rows
        ]
        lines.append("  joint  theta min [deg]  theta max [deg]  margin to limits [deg]")
        lo, hi = self.theta_range
        for i in range(4):
            lines.append(
                f"  {i + 1:>5}  {math.degrees(lo[i]):>15.2f}  {math.degrees(hi[i]):>15.2f}"
                f"  {math.degrees(self.joint_margin[i]):>22.2f}"
            )
        return "\n".join(lines)


def pose_text(pose: Array) -> str:
    """``pose (x, y, z, phi) = (.. mm, .. mm, .. mm, .. deg)``."""
    x, y, z, phi = pose
    return (
        f"pose (x, y, z, phi) = ({x * 1e3:.2f} mm, {y * 1e3:.2f} mm, {z * 1e3:.2f} mm, "
        f"{math.degrees(phi):.2f} deg)"
    )


#: Default ``max_jump`` of :func:`check` [rad]: no joint of a sampled trajectory moves
#: 90 deg between two samples; an inverse-geometry branch change does (the change is taken
#: wrapped, so a motion through +-180 deg is not a jump).
DEFAULT_MAX_JUMP = math.pi / 2


def check(
    trajectory: CartesianTrajectory,
    robot: Any,
    *,
    parallel: float | None = None,
    serial: float | None = None,
    condition: float | None = None,
    max_jump: float = DEFAULT_MAX_JUMP,
) -> CheckReport:
    """Check every sample of ``trajectory`` against ``robot`` with the one usability verdict,
    :meth:`~schoenflies.Robot.usable` (the core's, as the home search and the workspace map
    use it): reachable, ``phi`` within the platform's travel, clear of serial and parallel
    singularities, condition number of ``J`` at most ``condition`` (only if a condition
    threshold is given or the robot has one), the joints within their limits, the arms clear of
    each other, and no joint angle jumping by more than ``max_jump`` [rad] between two samples
    (a branch change; the change is wrapped, so a motion through +-180 deg is none). The
    error is about the *first* bad sample.

    The report's minima come from ``robot.singularity_measures`` and the joint ranges from
    ``robot.inverse_kinematics`` (one batch call each, after the verdict passed), in the turn
    of the joint limits (:func:`joint_range`: a motion through +-180 deg is one range).

    Args:
        trajectory: the trajectory.
        robot: a :class:`schoenflies.Robot` (or anything with ``usable``,
            ``singularity_measures``, ``inverse_kinematics``, ``joint_limits`` and
            ``singularity_thresholds``).
        parallel, serial, condition: thresholds overriding ``robot.singularity_thresholds``
            (e.g. to demand a margin).
        max_jump: largest joint-angle change between consecutive samples [rad] (default
            :data:`DEFAULT_MAX_JUMP`).

    Returns:
        A :class:`CheckReport`.

    Raises:
        TrajectoryError: with ``time`` [s], ``sample`` (0-based), ``value`` (the pose),
            ``reason`` (the verdict code) and, if a limb or joint is to blame, ``limb``
            (1-based); the message gives time, pose (mm, deg), the measure and the threshold
            that was applied (``parallel``/``serial``/``condition`` if given, else the
            robot's).
        ParameterError: a robot without ``usable``, or a bad threshold.
    """
    pose = trajectory.pose
    t = trajectory.t
    n = pose.shape[0]
    thresholds = dict(getattr(robot, "singularity_thresholds", {}) or {})
    for key, value in (("parallel", parallel), ("serial", serial), ("condition", condition)):
        if value is not None:
            thresholds[key] = _non_negative(key, value)
    thresholds.setdefault("parallel", 0.0)
    thresholds.setdefault("serial", 0.0)
    jump = _non_negative("max_jump", max_jump)
    if not callable(getattr(robot, "usable", None)):
        raise ParameterError(
            f"robot = {type(robot).__name__}: the check needs robot.usable(pose, ...), the "
            "usability verdict (schoenflies.Robot has it)",
            key="robot",
        )
    u = robot.usable(
        pose,
        parallel=thresholds["parallel"],
        serial=thresholds["serial"],
        condition=thresholds.get("condition", math.inf),
        max_jump=jump,
    )
    bad = ~np.asarray(u.usable, dtype=bool)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise verdict_error(
            u,
            k,
            f"trajectory fails at t = {t[k]:.6f} s (sample {k}), {pose_text(pose[k])}",
            time=float(t[k]),
            value=pose[k].copy(),
        )

    theta = np.asarray(robot.inverse_kinematics(pose), dtype=float)
    measures = {
        k: np.abs(np.asarray(v, dtype=float)) for k, v in robot.singularity_measures(pose).items()
    }
    det = measures["det_jx_normalized"]
    jt = measures["min_jtheta_normalized"]
    cond = measures.get("j_condition", np.full(n, np.nan))
    kd, kj = int(np.argmin(det)), int(np.argmin(jt))
    kc = int(np.nanargmax(cond)) if np.any(np.isfinite(cond)) else 0
    lim = tuple(np.asarray(a, dtype=float).copy() for a in robot.joint_limits)
    return CheckReport(
        (float(det[kd]), float(t[kd])),
        (float(jt[kj]), float(t[kj])),
        (float(cond[kc]), float(t[kc])),
        thresholds,
        joint_range(theta, lim[0], lim[1]),
        (lim[0], lim[1]),
    )


def joint_range(theta: Array, lo: Array, hi: Array) -> tuple[Array, Array]:
    """Smallest and largest angle of each joint over samples ``theta`` (N, 4) [rad] of the
    inverse geometry (in ``(-pi, pi]``), in the turn of its limits ``[lo, hi]``: the samples
    are unwrapped along time (consecutive samples differ by less than ``pi``, which the jump
    check ensures), then moved by whole turns so that the first lies within the limits (a
    range crossing ``+-pi``, e.g. ``[2.5, 3.8]`` rad, holds ``theta = -2.5`` as ``3.78``)."""
    th = np.unwrap(np.asarray(theta, dtype=float), axis=0)
    for i in range(th.shape[1]):
        for turns in (0, 1, -1, 2, -2):
            if lo[i] <= th[0, i] + turns * 2.0 * math.pi <= hi[i]:
                th[:, i] += turns * 2.0 * math.pi
                break
    return th.min(axis=0), th.max(axis=0)


#: Verdict codes whose ``limb`` names a limb, joint or arm to blame (the core's table).
_LIMB_CODES = tuple(code for code, (_, blame) in enumerate(_core.verdicts()) if blame)


def verdict_error(u: Any, k: int, where: str, **fields: Any) -> TrajectoryError:
    """The error of the usability verdict ``u`` (:class:`~schoenflies.robot.Usability`) at
    sample ``k``: ``"<where>: <the verdict in words, against the threshold applied>"``, with
    ``sample = k``, ``reason`` (the verdict code, :data:`~schoenflies.robot.VERDICTS`),
    ``limb`` (1-based, where a limb or joint is to blame) and ``fields`` (``time``,
    ``value``, ...). The one wording of :func:`check` and :func:`~schoenflies.time_optimal`."""
    code, limb = int(np.atleast_1d(u.reason)[k]), int(np.atleast_1d(u.limb)[k])
    return TrajectoryError(
        f"{where}: {u.describe(k)}",
        sample=k,
        reason=code,
        limb=limb if limb and code in _LIMB_CODES else None,
        **fields,
    )
