"""The check of a trajectory against a robot: reachability, singularities, limits, and the
core's usability verdict (platform travel, arm clearance, joint-angle jumps)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import TrajectoryError, UnreachablePoseError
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


def _pose_text(pose: Array) -> str:
    x, y, z, phi = pose
    return (
        f"pose (x, y, z, phi) = ({x * 1e3:.2f} mm, {y * 1e3:.2f} mm, {z * 1e3:.2f} mm, "
        f"{math.degrees(phi):.2f} deg)"
    )


#: Default ``max_jump`` of :func:`check` [rad]: no joint of a sampled trajectory moves
#: 90 deg between two samples; an inverse-geometry branch change or a wrap through +-180 deg
#: does.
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
    """Check every sample of ``trajectory`` against ``robot``: reachable (inverse geometry),
    clear of parallel and serial singularities, within the joint limits, and, for a robot
    with the core's :meth:`~schoenflies.Robot.usable` check, ``phi`` within the platform's
    travel, the arms clear of each other and no joint angle jumping by more than
    ``max_jump`` [rad] between two samples (a branch change or a wrap through +-180 deg).

    One batch call per measure: ``robot.inverse_kinematics``, ``robot.singularity_measures``.
    A sample is bad when the inverse geometry fails, when ``|det_jx_normalized| < parallel``
    (type II), when ``min_jtheta_normalized < serial`` (type I), when ``j_condition >
    condition`` (only if a condition threshold is given or the robot has one), or when a joint
    is outside ``robot.joint_limits``. The error is about the *first* bad sample whatever the
    reason.

    Args:
        trajectory: the trajectory.
        robot: a :class:`schoenflies.Robot` (or anything with the same methods).
        parallel, serial, condition: thresholds overriding ``robot.singularity_thresholds``
            (e.g. to demand a margin).
        max_jump: largest joint-angle change between consecutive samples [rad] (default
            :data:`DEFAULT_MAX_JUMP`).

    Returns:
        A :class:`CheckReport`.

    Raises:
        TrajectoryError: with ``time`` [s], ``sample`` (0-based), ``value`` (the pose) and, if
            a limb is to blame, ``limb`` (1-based); the message gives time, pose (mm, deg),
            the measure and its threshold.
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

    # Inverse geometry. If sample k is unreachable, samples before k may still fail another
    # test first, so the others run on pose[:k].
    unreachable: UnreachablePoseError | None = None
    try:
        theta = np.asarray(robot.inverse_kinematics(pose), dtype=float)
        m = n
    except UnreachablePoseError as exc:
        unreachable = exc
        m = int(exc.sample) if exc.sample is not None else 0
        theta = np.asarray(robot.inverse_kinematics(pose[:m]), dtype=float) if m else None

    failures: list[tuple[int, str, int | None]] = []  # (sample, reason, limb)

    def first(bad: Array) -> int | None:
        return int(np.argmax(bad)) if np.any(bad) else None

    measures: dict[str, Array] = {}
    if m:
        measures = {
            k: np.abs(np.asarray(v, dtype=float))
            for k, v in robot.singularity_measures(pose[:m]).items()
        }
        det = measures["det_jx_normalized"]
        limit = thresholds["parallel"]
        k = first(~(det >= limit))  # NaN counts as bad
        if k is not None:
            reason = f"near a parallel (type II) singularity, |det_jx_normalized| = {det[k]:.3g}"
            failures.append((k, f"{reason} < threshold {limit:.3g}", None))
        jt = measures["min_jtheta_normalized"]
        limit = thresholds["serial"]
        k = first(~(jt >= limit))
        if k is not None:
            limb = None
            if "min_jtheta_limb" in measures:
                limb = int(measures["min_jtheta_limb"][k])
            who = f"limb {limb}" if limb is not None else "a limb"
            reason = f"near a serial (type I) singularity of {who}, min_jtheta_normalized"
            failures.append((k, f"{reason} = {jt[k]:.3g} < threshold {limit:.3g}", limb))
        if "condition" in thresholds and "j_condition" in measures:
            cond = measures["j_condition"]
            limit = thresholds["condition"]
            k = first(~(cond <= limit))
            if k is not None:
                reason = f"ill-conditioned, j_condition = {cond[k]:.3g}"
                failures.append((k, f"{reason} > threshold {limit:.3g}", None))
        lim_lo, lim_hi = (np.asarray(a, dtype=float) for a in robot.joint_limits)
        bad = ~((theta >= lim_lo) & (theta <= lim_hi))
        k = first(np.any(bad, axis=1))
        if k is not None:
            i = int(np.argmax(bad[k]))
            value = math.degrees(theta[k, i])
            if theta[k, i] < lim_lo[i]:
                limit_text = f"< theta_min = {math.degrees(lim_lo[i]):.2f} deg"
            else:
                limit_text = f"> theta_max = {math.degrees(lim_hi[i]):.2f} deg"
            reason = f"joint {i + 1} outside its limits, theta_{i + 1} = {value:.2f} deg"
            failures.append((k, f"{reason} {limit_text}", i + 1))
    usable = getattr(robot, "usable", None)
    if m and usable is not None:
        # The core's check covers what the measures above do not: the platform's travel,
        # arm clearance and joint-angle jumps (the singularities and limits are reported
        # above with their thresholds).
        jump = _non_negative("max_jump", max_jump)
        u = usable(pose[:m], parallel=0.0, serial=0.0, max_jump=jump)
        k = first(~u.usable & np.isin(u.reason, (6, 8, 9)))
        if k is not None:
            lb = int(u.limb[k]) or None
            failures.append((k, u.describe(k), lb if int(u.reason[k]) != 6 else None))
    if unreachable is not None:
        limb = unreachable.limb
        reason = f"unreachable, the loop of limb {limb} cannot close ({unreachable})"
        failures.append((m, reason, limb))
    if failures:
        k = min(f[0] for f in failures)
        reasons = [f for f in failures if f[0] == k]
        limb = next((f[2] for f in reasons if f[2] is not None), None)
        raise TrajectoryError(
            f"trajectory fails at t = {t[k]:.6f} s (sample {k}), {_pose_text(pose[k])}: "
            + "; ".join(f[1] for f in reasons),
            time=float(t[k]),
            sample=k,
            value=pose[k].copy(),
            limb=limb,
        ) from unreachable

    det = measures["det_jx_normalized"]
    jt = measures["min_jtheta_normalized"]
    cond = measures.get("j_condition", np.full(n, np.nan))
    kd, kj = int(np.argmin(det)), int(np.argmin(jt))
    kc = int(np.nanargmax(cond)) if np.any(np.isfinite(cond)) else 0
    lim = tuple(np.asarray(a, dtype=float).copy() for a in robot.joint_limits)
    assert theta is not None
    return CheckReport(
        (float(det[kd]), float(t[kd])),
        (float(jt[kj]), float(t[kj])),
        (float(cond[kc]), float(t[kc])),
        thresholds,
        (theta.min(axis=0), theta.max(axis=0)),
        (lim[0], lim[1]),
    )
