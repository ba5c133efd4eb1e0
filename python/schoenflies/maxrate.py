"""The fastest cycle the motors allow: time-optimal timing of a path under torque and speed
limits, the maximum cycle rate of the pick-and-place cycle, and motor sizing.

- :func:`time_optimal`: the fastest timing of a Cartesian path (any
  :class:`~schoenflies.CartesianTrajectory`: its geometry is kept, its timing replaced) such
  that the joint torques of the rigid model with friction and payload stay within
  ``margin * torque_limits`` and the joint speeds within ``speed_limits``, by the reachability
  method of TOPP-RA in the core (``schoenflies::topp``: exact path dynamics, viscous and
  Coulomb friction). The result is a ``CartesianTrajectory`` like any other.
- :func:`max_rate`: the shortest period of the 25/305/25 mm cycle with (a) the time-optimal
  timing and (b) the standard motion laws of :func:`~schoenflies.pick_and_place_cycle`
  (bisection on cpm per law), each verified in closed loop (computed torque on the rigid
  plant, saturation counted, tracking error reported).
- :func:`sizing`: peak and RMS torque and peak speed per joint for a target rate and payload,
  against the motor limits; which joint and which instant limit the cycle.

See ``docs/maxrate.md``. SI units inside; reports give N m, rpm, mm, cycles/min.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _checks, _core
from .errors import (
    InfeasiblePathError,
    ParameterError,
    SimulationDivergedError,
    SingularityError,
    TrajectoryError,
    UnreachablePoseError,
)

__all__ = [
    "HeldRate",
    "MaxRateResult",
    "SizingReport",
    "Verification",
    "held_rate",
    "max_rate",
    "max_rate_curve",
    "plot_max_rate",
    "sizing",
    "time_optimal",
]

Array = NDArray[np.float64]

#: Grid points per rest-to-rest segment of the path (TOPP-RA stages).
DEFAULT_GRID = 1000
#: Largest grid (points per stroke) and sample rate [Hz] accepted: bounded time and memory.
MAX_GRID = 200_000
MAX_SAMPLE_RATE = 1e6
# Local grid refinement where the timing switches between torque bounds (see docs/maxrate.md):
# solves on a grid REFINE_COARSE times coarser flag the intervals where no joint is within
# REFINE_TOL of its limit at the start, middle or end; those (and REFINE_REACH neighbours
# each side) are split into REFINE_FACTOR parts, REFINE_LEVELS times; the final grid is the
# uniform one plus the refined nodes.
REFINE_COARSE = 4
REFINE_TOL = 4e-3
REFINE_FACTOR = 8
REFINE_REACH = 1
REFINE_LEVELS = 3
# TOPP-RA passes of a locating solve (its tightening between grid points only sharpens the
# flags; 3 passes give the same final grid as 8 on the test cycle).
REFINE_PASSES = 3
_MOTION_LAWS = ("cycloidal", "poly5", "poly7")
_MODELS = ("rigid", "lumped")
_FRICTIONS = ("plant", "none")


# --------------------------------------------------------------------------------------------
# Path geometry: rest-to-rest segments of a trajectory, parameterised by weighted arc length
# --------------------------------------------------------------------------------------------


class _Segment:
    """One rest-to-rest piece ``[t0, t1]`` of a trajectory, sampled once into the core's
    path table (``_core.PathTable``): a path ``sigma -> pose`` with ``sigma`` the arc length
    of ``(x, y, z, L phi)`` [m]. The table's nodes are ``max(2 n, 2000) + 1`` uniform times
    plus the trajectory's own sample times and junctions inside the piece (both one-sided
    limits at a junction), so its quintic Hermite interpolant is exact for a piecewise
    quintic path and ``O(h^6)`` otherwise; ``at(sigma)`` gives the time of the given
    trajectory, the pose and its first and second derivatives with respect to ``sigma``."""

    def __init__(self, traj: Any, t0: float, t1: float, length_scale: float, n: int) -> None:
        self.traj, self.t0, self.t1 = traj, t0, t1
        m = max(2 * n, 2000)
        base = np.linspace(t0, t1, m + 1)
        tj = np.asarray(getattr(traj, "junctions", ()), dtype=float).reshape(-1)
        self.junction_times = tj[(tj > t0) & (tj < t1)]
        ts = np.asarray(traj.t, dtype=float)
        extra = np.union1d(self.junction_times, ts[(ts > t0) & (ts < t1)])
        if len(extra):
            # Uniform nodes next to a sample or junction give way to it (no sliver intervals).
            k = np.searchsorted(extra, base)
            near = np.minimum(
                np.abs(base - extra[np.clip(k - 1, 0, len(extra) - 1)]),
                np.abs(extra[np.clip(k, 0, len(extra) - 1)] - base),
            )
            keep = near > 1e-3 * (t1 - t0) / m
            keep[[0, -1]] = True
            t = np.union1d(base[keep], extra)
        else:
            t = base
        pose, v, a = traj.sample(t)
        v_left, a_left = v.copy(), a.copy()
        left = np.flatnonzero(np.isin(t, tj) | (t == t1))
        if len(left):
            _, vl, al = traj.sample(t[left], side="left")
            v_left[left], a_left[left] = np.atleast_2d(vl), np.atleast_2d(al)
        self.table = _core.PathTable(t, pose, v, a, v_left, a_left, float(length_scale))
        self.length = float(self.table.length)

    def at(self, sig: ArrayLike) -> tuple[Array, Array, Array, Array]:
        """``(t, pose, pose_s, pose_ss)`` at arc lengths ``sig`` (N,) [m]."""
        return self.table.at(np.ascontiguousarray(sig, dtype=float).reshape(-1))


def _segments(traj: Any, length_scale: float) -> list[tuple[float, float]]:
    """Rest-to-rest pieces ``(t0, t1)`` of ``traj``: maximal runs of motion between samples
    (or junctions) where the platform is at rest."""
    t = np.asarray(traj.t)
    v = np.asarray(traj.pose_dot) * np.array([1.0, 1.0, 1.0, length_scale])
    sd = np.linalg.norm(v, axis=1)
    top = float(np.max(sd)) if len(sd) else 0.0
    if not top > 0.0:
        raise TrajectoryError(
            "the path does not move (pose_dot is zero at every sample)", key="path"
        )
    rest = sd <= 1e-9 * top
    junctions = np.asarray(getattr(traj, "junctions", np.zeros(0)), dtype=float)
    out: list[tuple[float, float]] = []
    k, n = 0, len(t)
    while k < n:
        if rest[k]:
            k += 1
            continue
        a = k
        while k < n and not rest[k]:
            k += 1
        b = k - 1
        t0 = float(t[a - 1]) if a > 0 else float(t[0])
        t1 = float(t[b + 1]) if b + 1 < n else float(t[-1])
        # A rest instant between samples (a junction with zero speed) is the exact boundary.
        for lo, hi, pick in ((t0, float(t[a]), max), (float(t[b]), t1, min)):
            inside = junctions[(junctions >= lo) & (junctions <= hi)]
            if len(inside):
                _, vj, _ = traj.sample(inside)
                sj = np.linalg.norm(np.atleast_2d(vj) * np.array([1, 1, 1, length_scale]), axis=1)
                still = inside[sj <= 1e-9 * top]
                if len(still):
                    if pick is max:
                        t0 = float(pick(still))
                    else:
                        t1 = float(pick(still))
        out.append((t0, t1))
    return out


# --------------------------------------------------------------------------------------------
# Time-optimal parameterisation
# --------------------------------------------------------------------------------------------


def _robot_for(robot: Any, payload: float | None) -> Any:
    from .robot import Robot

    if not isinstance(robot, Robot):
        raise ParameterError(
            f"robot = {_checks.show(robot)} must be a schoenflies.Robot", key="robot"
        )
    if payload is None:
        return robot
    p = _checks.real("payload", payload, nonneg=True, unit="kg")
    return robot.replace(payload=p)


def _limits(
    robot: Any, torque_limits: Any, speed_limits: Any, margin: float
) -> tuple[Array, Array]:
    margin = _checks.real("margin", margin, positive=True)
    if margin > 1.0:
        raise ParameterError(
            f"margin = {margin} must be in (0, 1] (the share of torque_limits the timing may use)",
            key="margin",
            value=margin,
        )
    if torque_limits is None:
        tl = np.asarray(robot.torque_limits, dtype=float)
    else:
        tl = _checks.vector("torque_limits", torque_limits, 4, broadcast=True, unit="N m")
    bad = ~(tl > 0.0)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ParameterError(
            f"torque_limits[{i}] = {tl[i]} N m must be > 0", key="torque_limits", value=tl[i]
        )
    if speed_limits is None:
        sl = np.full(4, np.inf)
    else:
        sl = _checks.vector(
            "speed_limits", speed_limits, 4, allow_inf=True, broadcast=True, unit="rad/s"
        )
        bad = ~(sl > 0.0)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ParameterError(
                f"speed_limits[{i}] = {sl[i]} rad/s must be > 0", key="speed_limits", value=sl[i]
            )
    return margin * tl, sl


def _length_scale(params: dict[str, Any]) -> float:
    try:
        return float(params["singularity.characteristic_length"])
    except (KeyError, TypeError):
        return 0.1


#: Threads the pieces of a path are timed on (they are independent: rest to rest).
PIECE_THREADS = 2


def _solve_pieces(
    rob: Any, segs: list[_Segment], grid: int, tl: Array, sl: Array, model: str, friction: str
) -> list[tuple[Array, Array, dict[str, Any]]]:
    """TOPP-RA on every piece in one core call (``_core.time_optimal_pieces``: per piece
    ``grid`` uniform points refined at the switches between torque bounds, see
    docs/maxrate.md; the pieces in parallel): per piece ``(sig, t_at, profile)`` with
    ``sig``, ``t_at`` the arc length [m] and the time of the given trajectory [s] at the grid
    points and interval middles, interleaved. Path errors name ``s`` and the time of the
    given path."""
    try:
        profs = _core.time_optimal_pieces(
            rob._model,
            [seg.table for seg in segs],
            [seg.junction_times for seg in segs],
            tl.tolist(),
            sl.tolist(),
            mass_model=model,
            friction=friction,
            grid=grid,
            coarse=REFINE_COARSE,
            tol=REFINE_TOL,
            factor=REFINE_FACTOR,
            reach=REFINE_REACH,
            levels=REFINE_LEVELS,
            coarse_passes=REFINE_PASSES,
            threads=PIECE_THREADS,
        )
    except (UnreachablePoseError, SingularityError) as exc:
        s, t = getattr(exc, "s", None), exc.time
        if s is None or t is None:
            raise
        seg = segs[int(getattr(exc, "piece", 0))]
        raise type(exc)(
            f"{exc} (path point at s = {s:.6f} m of {seg.length:.6f} m, "
            f"t = {t:.6f} s of the given trajectory)",
            sample=exc.sample,
            time=t,
            limb=exc.limb,
            value=exc.value,
            s=s,
        ) from exc
    except InfeasiblePathError as exc:
        s = getattr(exc, "s", None)
        if s is None or exc.time is None:
            raise
        pose = segs[int(getattr(exc, "piece", 0))].at([s])[1][0]
        raise InfeasiblePathError(
            f"{exc}; at t = {exc.time:.6f} s of the given trajectory, pose "
            f"({1e3 * pose[0]:.2f}, {1e3 * pose[1]:.2f}, {1e3 * pose[2]:.2f}) mm, "
            f"{math.degrees(pose[3]):.2f} deg; torque limits {_fmt(tl)} N m",
            sample=exc.sample,
            time=exc.time,
            limb=exc.limb,
            value=exc.value,
            s=exc.s,
        ) from exc
    out = []
    for prof in profs:
        sig = np.empty(2 * len(prof["s"]) - 1)
        sig[0::2] = prof["s"]
        sig[1::2] = prof["s_mid"]
        out.append((sig, np.asarray(prof["t_source"]), prof))
    return out


def time_optimal(
    robot: Any,
    path: Any,
    *,
    payload: float | None = None,
    torque_limits: ArrayLike | None = None,
    speed_limits: ArrayLike | None = None,
    margin: float = 1.0,
    model: str = "rigid",
    friction: str = "plant",
    dwell: float = 0.0,
    grid: int = DEFAULT_GRID,
    sample_rate: float = 4000.0,
) -> Any:
    """The fastest timing of the geometric path of ``path`` within the torque and speed limits.

    The path is split where it comes to rest (for the pick-and-place cycle: at pick and at
    place, where it reverses); each rest-to-rest piece is parameterised by the arc length of
    ``(x, y, z, L phi)`` (``L`` = the robot's ``singularity.characteristic_length``) and timed
    by TOPP-RA in the core, from rest to rest. Between grid points the torques are checked
    too, so the limits hold along the whole motion; where the timing switches between torque
    bounds (found on a coarser grid), the grid is refined, so one joint is at its limit
    (within 0.5 %) at every instant except within microseconds of a switch.

    Args:
        robot: a :class:`~schoenflies.Robot`.
        path: a :class:`~schoenflies.CartesianTrajectory`; only its geometry is used.
        payload: payload [kg] (default the robot's).
        torque_limits: per-joint torque limits (4,) [N m] (default ``limits.torque_max``).
        speed_limits: per-joint speed limits (4,) [rad/s] (default none).
        margin: the share of ``torque_limits`` the timing may use, in (0, 1] (e.g. 0.9 leaves
            10 % for the feedback of the controller).
        model: mass model of the dynamics, ``"rigid"`` (the plant's, default) or ``"lumped"``.
        friction: ``"plant"`` (the robot's viscous + Coulomb friction) or ``"none"``.
        dwell: rest at each stop (pick, place) [s] (>= 0).
        grid: uniform grid points per rest-to-rest piece (>= 10); the grid is refined
            locally where the timing switches between torque bounds, and has the path's
            junctions as points.
        sample_rate: samples per second of the result [Hz].

    Returns:
        A ``CartesianTrajectory`` (exact evaluator behind :meth:`sample`); ``meta`` holds
        ``kind = "time_optimal"``, the limits, and per piece its duration, length, grid
        ``s`` [m], ``s_dot`` [m/s] and the largest torque ratio on the check points.

    Raises:
        UnreachablePoseError, SingularityError: the path leaves the workspace or meets a
            singularity (the robot's thresholds): ``time`` of ``path``, ``s`` [m], ``sample``
            of the arc-length grid, ``limb``.
        TrajectoryError: the path is not usable by the core's verdict
            (:meth:`~schoenflies.Robot.usable` on the check points: ``phi`` outside the
            platform's travel, a joint outside its limits, arms too close, a joint-angle jump
            over 90 deg between neighbouring check points): ``reason`` (the verdict code),
            ``limb`` (joint or arm), ``value`` (angle [rad], distance [m] or jump [rad]),
            ``sample`` (the check point), ``s`` [m] and ``time`` of ``path``.
        InfeasiblePathError: no speed follows the path within the limits, e.g. a torque
            limit below the gravity load (``s`` [m], ``time`` of ``path``, ``limb``).
        ParameterError: a bad option.
    """
    from .trajectory import CartesianTrajectory

    if not isinstance(path, CartesianTrajectory):
        raise ParameterError(
            f"path = {type(path).__name__} must be a CartesianTrajectory", key="path"
        )
    if model not in _MODELS:
        raise ParameterError(f"model = {model!r}: expected one of {_MODELS}", key="model")
    if friction not in _FRICTIONS:
        raise ParameterError(
            f"friction = {friction!r}: expected one of {_FRICTIONS}", key="friction"
        )
    grid = _checks.integer("grid", grid, 10)
    if grid > MAX_GRID:
        raise ParameterError(
            f"grid = {grid} points per stroke exceeds {MAX_GRID} (the solve's memory and time "
            "grow with it; 1000 converges the period to 1e-5)",
            key="grid",
            value=grid,
        )
    dwell = _checks.real("dwell", dwell, nonneg=True, unit="s")
    rate = _checks.real("sample_rate", sample_rate, positive=True, unit="Hz")
    if rate > MAX_SAMPLE_RATE:
        raise ParameterError(
            f"sample_rate = {rate!r} Hz exceeds {MAX_SAMPLE_RATE:.0e} Hz",
            key="sample_rate",
            value=rate,
        )
    rob = _robot_for(robot, payload)
    tl, sl = _limits(rob, torque_limits, speed_limits, margin)
    params = rob.params  # one copy
    scale = _length_scale(params)
    pieces = []
    spans = _segments(path, scale)
    # The result's samples, bounded before anything is allocated: the dwells' now, the
    # motion's once its duration is known (before the result is sampled).
    _checks.allocation(
        f"{len(spans)} rests of {dwell:g} s at {rate:g} Hz",
        len(spans) * dwell * rate * _BYTES_PER_RESULT_SAMPLE,
        "dwell",
        dwell,
    )
    segs = [_Segment(path, t0, t1, scale, grid) for t0, t1 in spans]
    for seg, (sig, t_at, prof) in zip(
        segs, _solve_pieces(rob, segs, grid, tl, sl, model, friction), strict=True
    ):
        _check_within_limits(prof, sig, t_at, seg, tl, sl)
        _check_usable(rob, seg, sig, t_at)
        pieces.append((seg, prof))
    payload_kg = float(params.get("inertia.payload", math.nan))
    total = sum(float(prof["t"][-1]) for _, prof in pieces) + len(pieces) * dwell
    slow = bool(np.any(np.isfinite(sl)))
    _checks.allocation(
        f"the timed motion of {total:.3g} s at {rate:g} Hz",
        (total * rate + 2.0) * _BYTES_PER_RESULT_SAMPLE,
        "speed_limits" if slow else "sample_rate",
        sl.tolist() if slow else rate,
    )
    return _assemble(path, pieces, dwell, rate, tl, sl, margin, model, friction, payload_kg)


#: Bytes a sample of :func:`time_optimal`'s result takes while it is made (pose, rate,
#: acceleration, time and the evaluator's temporaries).
_BYTES_PER_RESULT_SAMPLE = 512


def _fmt(v: Array) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in v) + ")"


def _assemble(
    path: Any,
    pieces: list[tuple[_Segment, dict[str, Any]]],
    dwell: float,
    rate: float,
    tl: Array,
    sl: Array,
    margin: float,
    model: str,
    friction: str,
    payload_kg: float,
) -> Any:
    """The timed trajectory: pieces one after the other, each followed by ``dwell``."""
    from .trajectory import CartesianTrajectory

    starts = []
    total = 0.0
    for _, prof in pieces:
        starts.append(total)
        total += float(prof["t"][-1]) + dwell
    starts_a = np.array(starts)
    durations = np.array([float(p["t"][-1]) for _, p in pieces])
    first_pose = pieces[0][0].at(np.array([0.0]))[1][0]

    def evaluate(tt: Array, side: int) -> tuple[Array, Array, Array]:
        tt = np.asarray(tt, dtype=float).reshape(-1)
        pose = np.empty((len(tt), 4))
        vel = np.zeros((len(tt), 4))
        acc = np.zeros((len(tt), 4))
        which = np.searchsorted(starts_a, tt, side="right" if side > 0 else "left") - 1
        which = np.clip(which, 0, len(pieces) - 1)
        for j, (seg, prof) in enumerate(pieces):
            sel = np.flatnonzero(which == j)
            if not len(sel):
                continue
            local = np.clip(tt[sel] - starts_a[j], 0.0, None)
            moving = local < durations[j]
            if side < 0:
                moving = local <= durations[j]
            loc = np.minimum(local, durations[j])
            p, v, a = seg.table.timed(
                prof["s"], prof["x"], prof["u_start"], prof["u_end"], prof["t"], loc, side > 0
            )
            still = ~moving
            v[still] = 0.0
            a[still] = 0.0
            pose[sel], vel[sel], acc[sel] = p, v, a
        return pose, vel, acc

    n = math.floor(total * rate + 1e-9)
    t = np.arange(n + 1) / rate
    if t[-1] < total - 1e-12:
        t = np.append(t, total)
    else:
        t[-1] = total
    pose, vel, acc = evaluate(t, 1)
    last_pose = pose[-1]
    closed = bool(np.allclose(first_pose, last_pose, atol=1e-9))
    junctions = np.unique(np.concatenate([starts_a, starts_a + durations, [total]]))
    meta = {
        "kind": "time_optimal",
        "source": dict(getattr(path, "meta", {})).get("kind", "trajectory"),
        "payload": payload_kg,
        "torque_limits": tl.copy(),
        "speed_limits": sl.copy(),
        "margin": margin,
        "model": model,
        "friction": friction,
        "dwell": dwell,
        "closed": closed,
        "pieces": [
            {
                "duration": float(prof["t"][-1]),
                "length": seg.length,
                "t_source": (seg.t0, seg.t1),
                "s": np.asarray(prof["s"]),
                "s_dot": np.sqrt(np.maximum(np.asarray(prof["x"]), 0.0)),
                "t": np.asarray(prof["t"]),
                "torque_ratio": np.asarray(prof["torque_ratio"]),
                "speed_ratio": np.asarray(prof["speed_ratio"]),
                "passes": int(prof["passes"]),
            }
            for seg, prof in pieces
        ],
    }
    if "cpm" in getattr(path, "meta", {}):
        meta["cpm"] = 60.0 / total
    return CartesianTrajectory(t, pose, vel, acc, total, junctions, meta, _evaluator=evaluate)


# --------------------------------------------------------------------------------------------
# Motor sizing
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SizingReport:
    """What one motion asks of each motor, against its limits.

    Attributes:
        cpm: cycle rate [cycles/min] (``nan`` for a trajectory without one).
        payload: payload [kg].
        peak_torque, rms_torque: per joint [N m] (RMS over one period).
        peak_speed: per joint [rad/s].
        peak_power: per joint [W].
        torque_limits: per joint [N m]; speed_limits [rad/s] (``inf``: none);
            rms_limits: continuous (RMS) torque per joint [N m] or ``None``.
        limiting_joint: 1-based joint closest to (or beyond) a limit, ``limiting_kind``
            ``"torque"``, ``"speed"`` or ``"rms"``, at ``limiting_time`` [s] with
            ``limiting_ratio`` = demand / limit.
        t, tau, theta_dot: the torque-speed history (N,), (N, 4) [s, N m, rad/s].
    """

    cpm: float
    payload: float
    peak_torque: Array
    rms_torque: Array
    peak_speed: Array
    peak_power: Array
    torque_limits: Array
    speed_limits: Array
    rms_limits: Array | None
    limiting_joint: int
    limiting_kind: str
    limiting_time: float
    limiting_ratio: float
    t: Array = field(repr=False)
    tau: Array = field(repr=False)
    theta_dot: Array = field(repr=False)

    @property
    def within_limits(self) -> bool:
        """True if no peak torque, peak speed or RMS torque exceeds its limit."""
        return bool(self.limiting_ratio <= 1.0 + 1e-9)

    def rows(self) -> list[tuple[str, list[float]]]:
        """The table as ``(label with unit, 4 values)`` rows."""
        rpm = 60.0 / (2.0 * math.pi)
        rows = [
            ("peak |tau| [N m]", list(self.peak_torque)),
            ("torque limit [N m]", list(self.torque_limits)),
            ("RMS tau [N m]", list(self.rms_torque)),
        ]
        if self.rms_limits is not None:
            rows.append(("RMS limit [N m]", list(self.rms_limits)))
        rows.append(("peak |theta_dot| [rpm]", list(self.peak_speed * rpm)))
        if np.any(np.isfinite(self.speed_limits)):
            rows.append(("speed limit [rpm]", list(self.speed_limits * rpm)))
        rows.append(("peak |power| [W]", list(self.peak_power)))
        return rows

    def __str__(self) -> str:
        head = f"{'':24s}" + "".join(f"{'joint ' + str(i + 1):>12s}" for i in range(4))
        lines = [head]
        for label, vals in self.rows():
            lines.append(f"{label:24s}" + "".join(f"{v:12.3f}" for v in vals))
        lines.append(
            f"limited by joint {self.limiting_joint} ({self.limiting_kind}) at "
            f"t = {self.limiting_time:.4f} s: {100.0 * self.limiting_ratio:.1f} % of its limit"
        )
        return "\n".join(lines)

    def plot(self, axes: Any = None, label: str | None = None) -> Any:
        """Torque-speed plot per joint (|theta_dot| [rpm] against tau [N m]) with the limits.
        ``axes``: four matplotlib axes to draw into (default: a new 2 x 2 figure)."""
        import matplotlib.pyplot as plt

        fig = None
        if axes is None:
            fig, grid = plt.subplots(2, 2, figsize=(9, 7), sharex=False, sharey=True)
            axes = grid.ravel()
        rpm = 60.0 / (2.0 * math.pi)
        for j, ax in enumerate(axes):
            ax.plot(self.theta_dot[:, j] * rpm, self.tau[:, j], lw=1.0, label=label)
            lim = self.torque_limits[j]
            ax.axhline(lim, color="k", lw=0.8, ls="--")
            ax.axhline(-lim, color="k", lw=0.8, ls="--")
            if np.isfinite(self.speed_limits[j]):
                ax.axvline(self.speed_limits[j] * rpm, color="k", lw=0.8, ls=":")
                ax.axvline(-self.speed_limits[j] * rpm, color="k", lw=0.8, ls=":")
            ax.set_title(f"joint {j + 1}", fontsize="medium")
            ax.set_xlabel("joint speed [rpm]")
            ax.set_ylabel("torque [N m]")
            ax.grid(True, lw=0.3)
        if fig is not None:
            fig.suptitle(
                f"Torque-speed demand at {self.cpm:.0f} cycles/min, payload {self.payload:g} kg "
                "(dashed: torque limit)",
                fontsize="medium",
            )
            fig.tight_layout()
            return fig
        return axes


def _joint_motion(rob: Any, traj: Any) -> tuple[Array, Array, Array]:
    return rob.joint_reference(traj.pose, traj.pose_dot, traj.pose_ddot)


#: Fewest samples a cycle of :func:`sizing`'s default test cycle has.
SIZING_SAMPLES = 2000


def sizing(
    robot: Any,
    trajectory: Any = None,
    *,
    cpm: float | None = None,
    payload: float | None = None,
    torque_limits: ArrayLike | None = None,
    speed_limits: ArrayLike | None = None,
    rms_limits: ArrayLike | None = None,
    motion_law: str = "cycloidal",
    friction: str = "plant",
) -> SizingReport:
    """Peak and RMS torque, peak speed and power per joint for a motion, against the motor
    limits, and which joint and which instant limit it.

    Args:
        robot: a :class:`~schoenflies.Robot`.
        trajectory: the motion (a ``CartesianTrajectory``, e.g. from :func:`time_optimal`);
            default the test cycle at ``cpm`` with ``motion_law``.
        cpm: cycle rate for the default test cycle [cycles/min] (default 120).
        payload: payload [kg] (default the robot's).
        torque_limits: peak torque per joint [N m] (default ``limits.torque_max``).
        speed_limits: speed per joint [rad/s] (default none).
        rms_limits: continuous (RMS) torque per joint [N m] (default none).
        motion_law: law of the default test cycle.
        friction: ``"plant"`` (the robot's friction) or ``"none"``.

    Returns:
        A :class:`SizingReport` (rigid model, the robot's friction).
    """
    from .trajectory import CartesianTrajectory, pick_and_place_cycle

    rob = _robot_for(robot, payload)
    if trajectory is not None and cpm is not None:
        raise ParameterError(
            f"cpm = {_checks.show(cpm)} applies to the default test cycle; the trajectory "
            "given has its own timing (pass one or the other)",
            key="cpm",
            value=cpm,
        )
    tl, sl = _limits(rob, torque_limits, speed_limits, 1.0)
    rl = None
    if rms_limits is not None:
        rl = _checks.vector("rms_limits", rms_limits, 4, broadcast=True, unit="N m")
    if friction not in _FRICTIONS:
        raise ParameterError(
            f"friction = {friction!r}: expected one of {_FRICTIONS}", key="friction"
        )
    if trajectory is None:
        rate = 120.0 if cpm is None else _checks.real("cpm", cpm, positive=True)
        # At least SIZING_SAMPLES samples a cycle, whatever the rate (a fast cycle at the
        # default 4 kHz would have two samples, and a peak speed of zero).
        trajectory = pick_and_place_cycle(
            cpm=rate,
            motion_law=motion_law,
            robot=rob,
            sample_rate=max(4000.0, SIZING_SAMPLES * rate / 60.0),
        )
    elif not isinstance(trajectory, CartesianTrajectory):
        raise ParameterError(
            f"trajectory = {type(trajectory).__name__} must be a CartesianTrajectory",
            key="trajectory",
        )
    th, thd, thdd = _joint_motion(rob, trajectory)
    tau = np.atleast_2d(
        rob.inverse_dynamics(th, thd, thdd, model="rigid", friction=friction, pose=trajectory.pose)
    )
    thd = np.atleast_2d(thd)
    t = np.asarray(trajectory.t)
    # One period, uniform samples: drop the closing sample of a closed motion for the RMS.
    body = slice(0, len(t) - 1) if len(t) > 2 else slice(0, len(t))
    prof = _core.torque_profile(np.ascontiguousarray(tau[body]), np.ascontiguousarray(thd[body]))
    peak = np.max(np.abs(tau), axis=0)
    speed = np.max(np.abs(thd), axis=0)
    ratios = np.abs(tau) / tl
    k, j = np.unravel_index(int(np.argmax(ratios)), ratios.shape)
    kind, when, ratio, joint = "torque", float(t[k]), float(ratios[k, j]), int(j)
    if np.any(np.isfinite(sl)):
        sr = np.abs(thd) / sl
        ks, js = np.unravel_index(int(np.argmax(sr)), sr.shape)
        if sr[ks, js] > ratio:
            kind, when, ratio, joint = "speed", float(t[ks]), float(sr[ks, js]), int(js)
    rms = np.asarray(prof["rms_torque"])
    if rl is not None:
        rr = rms / rl
        if np.max(rr) > ratio:
            kind, when, ratio, joint = "rms", float("nan"), float(np.max(rr)), int(np.argmax(rr))
    meta = getattr(trajectory, "meta", {})
    rate_meta = meta.get("cpm", 60.0 / trajectory.period if trajectory.period else math.nan)
    return SizingReport(
        cpm=float(rate_meta),
        payload=float(rob.params.get("inertia.payload", math.nan)),
        peak_torque=peak,
        rms_torque=rms,
        peak_speed=speed,
        peak_power=np.asarray(prof["peak_power"]),
        torque_limits=tl,
        speed_limits=sl,
        rms_limits=rl,
        limiting_joint=joint + 1,
        limiting_kind=kind,
        limiting_time=when,
        limiting_ratio=ratio,
        t=t,
        tau=tau,
        theta_dot=thd,
    )


# --------------------------------------------------------------------------------------------
# Closed-loop verification and maximum rate
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Verification:
    """A closed-loop run at one rate: computed torque on the rigid plant, torques clipped at
    ``torque_limits`` (not the margin).

    Attributes:
        cpm: the rate [cycles/min].
        saturation: per joint, control samples whose command was clipped (4,).
        peak_torque_ratio: per joint, peak |tau| / torque limit in the run (4,).
        peak_position_error_mm: x, y, z (3,) [mm]; peak_orientation_error_deg [deg].
        peak_joint_error_mrad: per joint (4,) [mrad].
        result: the :class:`~schoenflies.SimulationResult`.
    """

    cpm: float
    saturation: Array
    peak_torque_ratio: Array
    peak_position_error_mm: Array
    peak_orientation_error_deg: float
    peak_joint_error_mrad: Array
    result: Any = field(repr=False)

    @property
    def saturated(self) -> bool:
        """True if any command was clipped."""
        return bool(np.sum(self.saturation) > 0)

    def __str__(self) -> str:
        pe = self.peak_position_error_mm
        return (
            f"closed loop at {self.cpm:.1f} cycles/min: saturated samples "
            f"{[int(v) for v in self.saturation]}, peak torque "
            f"{100.0 * float(np.max(self.peak_torque_ratio)):.1f} % of the limit, peak error "
            f"({pe[0]:.3f}, {pe[1]:.3f}, {pe[2]:.3f}) mm, "
            f"{self.peak_orientation_error_deg:.3f} deg"
        )


def default_controller() -> Any:
    """The verification controller: computed torque with the plant's own (rigid) model and
    friction compensation, the paper's gains ``kp = 955 1/s^2``, ``kd = 1000 1/s``."""
    from .control import ComputedTorque

    return ComputedTorque(lam=0.0, model="rigid", friction="params")  # the paper's kp, kd


def _schedule_of(robot: Any, trajectory: Any, pick_and_place: Any) -> Any:
    """The plant's payload of a closed-loop check: ``None`` (the robot's, constant) or, with
    ``pick_and_place``, the robot's payload picked and placed on ``trajectory``."""
    from .payload import PayloadSchedule

    if not _checks.boolean("pick_and_place", pick_and_place):
        return None
    return PayloadSchedule.pick_and_place(trajectory, float(robot.params["inertia.payload"]))


def verify(
    robot: Any,
    trajectory: Any,
    *,
    torque_limits: ArrayLike | None = None,
    controller: Any = None,
    cycles: int = 2,
    pick_and_place: bool = False,
) -> Verification:
    """Run ``trajectory`` in closed loop (rigid plant with the robot's friction, the ideal
    drive at the robot's control rate) with ``controller`` (default
    :func:`default_controller`), torques clipped at ``torque_limits`` (default
    ``limits.torque_max``). ``pick_and_place``: the plant's payload is the robot's
    ``inertia.payload`` picked and placed every cycle
    (:meth:`~schoenflies.PayloadSchedule.pick_and_place` of ``trajectory``), the controller's
    model holds the robot's payload."""
    from .simulation import simulate

    tl, _ = _limits(robot, torque_limits, None, 1.0)
    ctrl = default_controller() if controller is None else controller
    res = simulate(
        robot,
        trajectory,
        ctrl,
        plant="rigid",
        torque_limits=tl,
        cycles=cycles,
        drive="ideal",
        plant_payload=_schedule_of(robot, trajectory, pick_and_place),
    )
    m = res.metrics
    return Verification(
        cpm=60.0 / float(trajectory.period),
        saturation=np.asarray(res.saturation),
        peak_torque_ratio=np.max(np.abs(res.tau), axis=0) / tl,
        peak_position_error_mm=np.asarray(m["peak_position_error_mm"]),
        peak_orientation_error_deg=float(m["peak_orientation_error_deg"]),
        peak_joint_error_mrad=1e3 * np.asarray(m["peak_e_rad"]),
        result=res,
    )


@dataclass(frozen=True)
class MaxRateResult:
    """The fastest 25/305/25 mm cycle a robot can run with a payload and its motors.

    Attributes:
        payload: [kg]; torque_limits: the motors' peak torque (4,) [N m]; margin: the share
            of it the timings may use; speed_limits (4,) [rad/s].
        cpm_time_optimal: cycles/min of the time-optimal timing (TOPP-RA).
        cpm_standard: cycles/min of the best standard motion law (``standard_law``), by
            bisection; cpm_by_law: each law's.
        time_optimal, standard: the two trajectories (``CartesianTrajectory``).
        verification_time_optimal, verification_standard: their closed-loop runs
            (:class:`Verification`, ``None`` if not verified).
        sizing_time_optimal, sizing_standard: their motor demands (:class:`SizingReport`).
    """

    payload: float
    torque_limits: Array
    margin: float
    speed_limits: Array
    cpm_time_optimal: float
    cpm_standard: float
    standard_law: str
    cpm_by_law: dict[str, float]
    time_optimal: Any = field(repr=False)
    standard: Any = field(repr=False)
    verification_time_optimal: Verification | None = field(repr=False)
    verification_standard: Verification | None = field(repr=False)
    sizing_time_optimal: SizingReport = field(repr=False)
    sizing_standard: SizingReport = field(repr=False)
    held: HeldRate | None = field(default=None, repr=False)

    @property
    def rate(self) -> float:
        """The rate [cycles/min] this result reports: the one the closed loop holds
        (:attr:`held`, with ``accuracy``), else the standard law's feed-forward rate."""
        return self.held.cpm if self.held is not None else self.cpm_standard

    @property
    def period_time_optimal(self) -> float:
        """[s]"""
        return 60.0 / self.cpm_time_optimal

    @property
    def period_standard(self) -> float:
        """[s]"""
        return 60.0 / self.cpm_standard

    @property
    def gain(self) -> float:
        """``cpm_time_optimal / cpm_standard - 1`` (the rate the time-optimal timing adds)."""
        return self.cpm_time_optimal / self.cpm_standard - 1.0

    def summary(self) -> dict[str, Any]:
        """Plain numbers (units in the keys), for JSON."""
        out: dict[str, Any] = {
            "payload_kg": self.payload,
            "torque_limits_Nm": [float(v) for v in self.torque_limits],
            "margin": self.margin,
            "cpm_time_optimal": self.cpm_time_optimal,
            "cpm_standard": self.cpm_standard,
            "standard_law": self.standard_law,
            "cpm_by_law": dict(self.cpm_by_law),
            "period_time_optimal_s": self.period_time_optimal,
            "period_standard_s": self.period_standard,
            "limiting_joint_time_optimal": self.sizing_time_optimal.limiting_joint,
            "limiting_joint_standard": self.sizing_standard.limiting_joint,
        }
        for name, v in (
            ("time_optimal", self.verification_time_optimal),
            ("standard", self.verification_standard),
        ):
            if v is not None:
                out[f"closed_loop_{name}"] = {
                    "saturated_samples": [int(x) for x in v.saturation],
                    "peak_torque_ratio": [float(x) for x in v.peak_torque_ratio],
                    "peak_position_error_mm": [float(x) for x in v.peak_position_error_mm],
                    "peak_orientation_error_deg": v.peak_orientation_error_deg,
                }
        if self.held is not None:
            out["held"] = self.held.summary()
        return out

    def __str__(self) -> str:
        lines = [
            f"payload {self.payload:g} kg, torque limits {_fmt(self.torque_limits)} N m, "
            f"margin {100.0 * self.margin:.0f} %",
            f"  time-optimal: {self.cpm_time_optimal:7.1f} cycles/min "
            f"(period {1e3 * self.period_time_optimal:.1f} ms, limited by joint "
            f"{self.sizing_time_optimal.limiting_joint})",
            f"  standard ({self.standard_law}): {self.cpm_standard:7.1f} cycles/min "
            f"(period {1e3 * self.period_standard:.1f} ms, limited by joint "
            f"{self.sizing_standard.limiting_joint}); time-optimal gains "
            f"{100.0 * self.gain:.1f} %",
        ]
        for name, v in (
            ("time-optimal", self.verification_time_optimal),
            ("standard", self.verification_standard),
        ):
            if v is not None:
                lines.append(f"  {name} {v}")
        if self.held is not None:
            lines.append(f"  {self.held}")
        return "\n".join(lines)


def _peak_ratio(rob: Any, traj: Any, tl: Array, sl: Array, friction: str) -> float:
    th, thd, thdd = _joint_motion(rob, traj)
    tau = rob.inverse_dynamics(th, thd, thdd, model="rigid", friction=friction, pose=traj.pose)
    r = float(np.max(np.abs(tau) / tl))
    if np.any(np.isfinite(sl)):
        r = max(r, float(np.max(np.abs(thd) / sl)))
    return r


#: Largest torque or speed ratio a final timing may have (the core tightens until then).
_RATIO_TOL = 1e-6


def _check_usable(rob: Any, seg: _Segment, sig: Array, t_at: Array) -> None:
    """The core's one usability verdict (:meth:`~schoenflies.Robot.usable`, the robot's
    thresholds) on the piece's check points ``sig`` (grid points and midpoints, in order):
    ``phi`` within the platform's travel, joints within their limits (wrap-aware), arms
    clear, no joint-angle jump over ``DEFAULT_MAX_JUMP`` between neighbours (the
    reachability and singularities the timing itself already required). The first failure
    is a ``TrajectoryError`` naming the verdict (``reason``), joint or limb, value, check
    point (``sample``), ``s`` and the time of the given trajectory."""
    from .trajectory.check import DEFAULT_MAX_JUMP, pose_text, verdict_error

    poses = seg.at(sig)[1]
    u = rob.usable(poses, max_jump=DEFAULT_MAX_JUMP)
    k = u.first_failure()
    if k is not None:
        raise verdict_error(
            u,
            k,
            f"the path is not usable at s = {sig[k]:.6f} m of {seg.length:.6f} m "
            f"(t = {t_at[k]:.6f} s of the given trajectory, check point {k}), "
            f"{pose_text(poses[k])}",
            time=float(t_at[k]),
            value=float(np.atleast_1d(u.value)[k]),
            s=float(sig[k]),
        )


def _check_within_limits(
    prof: dict[str, Any], sig: Array, t_at: Array, seg: Any, tl: Array, sl: Array
) -> None:
    """The core stops tightening after a bounded number of passes: a final timing that still
    exceeds a limit is an error naming the joint and the place, never a silent result."""
    for kind, ratio, limit, unit in (
        ("torque", prof["torque_ratio"], tl, "N m"),
        ("speed", prof["speed_ratio"], sl, "rad/s"),
    ):
        r = np.asarray(ratio, dtype=float)
        if np.all(r <= 1.0 + _RATIO_TOL):
            continue
        j = int(np.argmax(r))
        k = 2 * int(prof["worst_interval"][j])
        raise InfeasiblePathError(
            f"the time-optimal timing could not be brought within the {kind} limit of joint "
            f"{j + 1} ({limit[j]:.6g} {unit}): {r[j]:.6f} x the limit near s = {sig[k]:.6f} m "
            f"of {seg.length:.6f} m (t = {t_at[k]:.6f} s of the given trajectory); "
            "try a finer grid",
            sample=k // 2,
            time=float(t_at[k]),
            limb=j + 1,
            value=float(r[j] * limit[j]),
            s=float(sig[k]),
        )


#: Bisection steps on cpm at most (rtol >= 1e-12 needs about 40 after the bracket).
_MAX_BISECTIONS = 200


def _bisect_cpm(
    rob: Any,
    law: str,
    tl: Array,
    sl: Array,
    friction: str,
    start: float,
    rtol: float,
    cycle: dict[str, Any],
) -> float:
    """Largest cpm whose standard cycle with ``law`` keeps every torque (and speed) within the
    limits (inverse dynamics at 4 kHz)."""
    from .trajectory import pick_and_place_cycle

    def ok(cpm: float) -> bool:
        traj = pick_and_place_cycle(cpm=cpm, motion_law=law, robot=rob, **cycle)
        return _peak_ratio(rob, traj, tl, sl, friction) <= 1.0

    lo, hi = start, start
    if ok(start):
        hi = 2.0 * start
        while ok(hi):
            lo, hi = hi, 2.0 * hi
            if hi > 1e5:
                raise ParameterError(
                    f"the {law} cycle stays within the limits beyond 1e5 cycles/min: "
                    "check torque_limits",
                    key="torque_limits",
                )
    else:
        lo = 0.5 * start
        while not ok(lo):
            hi, lo = lo, 0.5 * lo
            if lo < 1e-3:
                raise InfeasiblePathError(
                    f"the {law} cycle exceeds the limits even at {lo:.2g} cycles/min "
                    "(torque limits below the gravity load?)",
                    key="torque_limits",
                )
    for _ in range(_MAX_BISECTIONS):
        if hi - lo <= rtol * lo:
            break
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def max_rate(
    robot: Any,
    payload: float | None = None,
    torque_limits: ArrayLike | None = None,
    *,
    margin: float = 0.9,
    speed_limits: ArrayLike | None = None,
    motion_laws: Sequence[str] = _MOTION_LAWS,
    path_law: str = "cycloidal",
    controller: Any = None,
    verify_closed_loop: bool = True,
    friction: str = "plant",
    grid: int = DEFAULT_GRID,
    rtol: float = 1e-4,
    length: float = 0.305,
    height: float = 0.025,
    blend: float | None = None,
    centre: ArrayLike | None = None,
    accuracy: tuple[float, float] | None = None,
    drive: Any = "robot",
    pick_and_place: bool = False,
) -> MaxRateResult:
    """The shortest period of the pick-and-place cycle (``height`` up, ``length`` across,
    ``height`` down and back; default 25/305/25 mm) within ``margin * torque_limits``:

    (a) time-optimal timing (:func:`time_optimal`) of the path of
    ``pick_and_place_cycle(motion_law=path_law)`` (its corner blends), and (b) each standard
    motion law of :func:`~schoenflies.pick_and_place_cycle` at the highest cpm whose
    inverse-dynamics torques stay within the same limits (bisection on cpm to ``rtol``).
    Each is then run in closed loop (:func:`verify`: computed torque on the rigid plant,
    torques clipped at the full ``torque_limits``, saturation counted, tracking errors).

    Args:
        robot: a :class:`~schoenflies.Robot`.
        payload: [kg] (default the robot's).
        torque_limits: motor peak torque per joint (4,) [N m] (default ``limits.torque_max``).
        margin: share of ``torque_limits`` the timings may use (0 < margin <= 1; the rest is
            the controller's).
        speed_limits: joint speed limits (4,) [rad/s] (default none).
        motion_laws: the standard laws to bisect.
        path_law: the law whose cycle gives the time-optimal path's geometry.
        controller: the closed-loop controller (default :func:`default_controller`).
        verify_closed_loop: run the closed-loop verifications.
        friction: ``"plant"`` or ``"none"`` in the timing models.
        grid: TOPP-RA grid points per stroke.
        rtol: relative tolerance of the bisection on cpm.
        length, height, blend, centre: the cycle (as :func:`~schoenflies.pick_and_place_cycle`).
        accuracy: ``(mm, deg)``: also find the rate the closed loop HOLDS (:func:`held_rate`:
            ``controller``, or a tuned one, on the robot's ``drive``, periodic steady state,
            no saturated sample, peak position error <= mm and orientation error <= deg);
            it is :attr:`MaxRateResult.rate`, and the feed-forward rates above are upper
            bounds of it.
        drive: the drive of the held-rate checks (``"robot"``, ``"ideal"`` or a dict).
        pick_and_place: the payload is picked and placed every cycle (carried over the
            out-stroke only, :meth:`~schoenflies.PayloadSchedule.pick_and_place`) in the
            closed-loop checks (:func:`verify`, :func:`held_rate`); the feed-forward timings
            and the sizing stay conservative: they carry the payload all cycle
            (``docs/payload.md``).

    Raises:
        InfeasiblePathError: the cycle cannot be run at any rate within the limits.
        TrajectoryError: the cycle leaves the workspace.
        ParameterError: a bad option.
    """
    from .control import Controller
    from .trajectory import pick_and_place_cycle

    rob = _robot_for(robot, payload)
    verify_closed_loop = _checks.boolean("verify_closed_loop", verify_closed_loop)
    pick_and_place = _checks.boolean("pick_and_place", pick_and_place)
    if controller is not None and not isinstance(controller, Controller):
        raise ParameterError(
            f"controller = {_checks.show(controller)} must be a schoenflies.Controller or None",
            key="controller",
        )
    if isinstance(motion_laws, str) or not isinstance(motion_laws, Sequence):
        raise ParameterError(
            f"motion_laws = {_checks.show(motion_laws)}: expected a non-empty list of "
            f"{_MOTION_LAWS}",
            key="motion_laws",
        )
    tl_full, sl = _limits(rob, torque_limits, speed_limits, 1.0)
    _, _ = _limits(rob, tl_full, None, margin)  # validates margin
    tl = margin * tl_full
    rtol = _checks.real("rtol", rtol, positive=True)
    if not 1e-12 <= rtol <= 0.5:
        raise ParameterError(f"rtol = {rtol!r} must be in [1e-12, 0.5]", key="rtol", value=rtol)
    laws = list(motion_laws)
    if not laws or any(law not in _MOTION_LAWS for law in laws):
        raise ParameterError(
            f"motion_laws = {laws!r}: expected a non-empty subset of {_MOTION_LAWS}",
            key="motion_laws",
        )
    cycle = {"length": length, "height": height, "blend": blend, "centre": centre}
    path = pick_and_place_cycle(cpm=120.0, motion_law=path_law, robot=rob, **cycle)
    fast = time_optimal(rob, path, torque_limits=tl, speed_limits=sl, friction=friction, grid=grid)
    cpm_opt = 60.0 / float(fast.period)
    by_law = {
        law: _bisect_cpm(rob, law, tl, sl, friction, 0.7 * cpm_opt, rtol, cycle) for law in laws
    }
    best = max(by_law, key=lambda k: by_law[k])
    std = pick_and_place_cycle(cpm=by_law[best], motion_law=best, robot=rob, **cycle)
    v_opt = v_std = None
    if verify_closed_loop:
        pp = {"pick_and_place": pick_and_place}
        v_opt = verify(rob, fast, torque_limits=tl_full, controller=controller, **pp)
        v_std = verify(rob, std, torque_limits=tl_full, controller=controller, **pp)
    return MaxRateResult(
        payload=float(rob.params.get("inertia.payload", math.nan)),
        torque_limits=tl_full,
        margin=margin,
        speed_limits=sl,
        cpm_time_optimal=cpm_opt,
        cpm_standard=by_law[best],
        standard_law=best,
        cpm_by_law=by_law,
        time_optimal=fast,
        standard=std,
        verification_time_optimal=v_opt,
        verification_standard=v_std,
        sizing_time_optimal=sizing(rob, fast, torque_limits=tl_full, speed_limits=sl),
        sizing_standard=sizing(rob, std, torque_limits=tl_full, speed_limits=sl),
        held=None
        if accuracy is None
        else held_rate(
            rob,
            accuracy,
            controller=controller,
            torque_limits=tl_full,
            motion_law=best,
            drive=drive,
            friction=friction,
            pick_and_place=pick_and_place,
            **cycle,
        ),
    )


def max_rate_curve(
    robot: Any,
    payloads: Iterable[float],
    *,
    progress: Any = None,
    **options: Any,
) -> list[MaxRateResult]:
    """:func:`max_rate` for each payload [kg] (``options`` as there); ``progress(k, n)`` is
    called after each."""
    loads = [_checks.real("payloads", p, nonneg=True, unit="kg") for p in payloads]
    if not loads:
        raise ParameterError("payloads is empty", key="payloads")
    out = []
    for k, p in enumerate(loads):
        out.append(max_rate(robot, p, **options))
        if progress is not None:
            progress(k + 1, len(loads))
    return out


def plot_max_rate(curve: Sequence[MaxRateResult]) -> dict[str, Any]:
    """Figures of a max-rate curve: ``"max_rate"`` (max cpm against payload for both timings)
    and ``"torque_speed"`` (each joint's torque-speed demand at the maximum rates of the
    heaviest payload, against the limits)."""
    import matplotlib.pyplot as plt

    loads = np.array([r.payload for r in curve])
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(loads, [r.cpm_time_optimal for r in curve], "o-", label="time-optimal (TOPP-RA)")
    ax.plot(
        loads,
        [r.cpm_standard for r in curve],
        "s--",
        label="best standard motion law (bisection)",
    )
    ax.set_xlabel("payload [kg]")
    ax.set_ylabel("maximum rate [cycles/min]")
    margin = curve[0].margin
    ax.set_title(f"Maximum rate of the 25/305/25 mm cycle ({100 * margin:.0f} % of motor torque)")
    ax.grid(True, lw=0.3)
    ax.legend()
    fig.tight_layout()
    heavy = curve[int(np.argmax(loads))]
    ts = heavy.sizing_standard.plot(label=f"standard, {heavy.cpm_standard:.0f} cpm")
    heavy.sizing_time_optimal.plot(
        axes=ts.axes, label=f"time-optimal, {heavy.cpm_time_optimal:.0f} cpm"
    )
    ts.axes[0].legend(fontsize="small", loc="lower left")
    ts.suptitle(
        f"Torque-speed demand per joint at the maximum rates, payload {heavy.payload:g} kg "
        "(dashed: torque limit)",
        fontsize="medium",
    )
    return {"max_rate": fig, "torque_speed": ts}


# --------------------------------------------------------------------------------------------
# The rate the closed loop holds (issue 22)
# --------------------------------------------------------------------------------------------

#: Relative tolerance of the held rate's bisection (each step: multipliers + a steady state).
HELD_RTOL = 2e-3
#: Cycles of a held-rate check's steady-state run (from the multipliers, within these).
HELD_MIN_CYCLES, HELD_MAX_CYCLES = 3, 40


@dataclass(frozen=True)
class HeldRate:
    """The highest rate at which the closed loop holds an accuracy (:func:`held_rate`).

    Attributes:
        cpm: the held rate [cycles/min]; cpm_upper_bound: the feed-forward-only rate of the
            same motion law (its inverse-dynamics torque reaches the full torque limit; no
            room for feedback): an upper bound of ``cpm``.
        accuracy_mm, accuracy_deg: the accuracy asked for (steady-state peak errors).
        motion_law: the cycle's law; controller: the controller checked (tuned or given);
        drive: the drive's entries (:class:`~schoenflies.tuning.DriveModel`).
        spectral_radius: of the periodic loop at ``cpm``; cycles: steady-state cycles run.
        peak_position_error_mm, peak_orientation_error_deg: in the steady-state cycle.
        saturated_samples: in that cycle (0 at a held rate).
        peak_torque_ratio: per joint, peak |tau| / torque limit in that cycle (4,).
        torque_reserve: ``1 - max(peak_torque_ratio)``: the reserve the loop leaves, measured.
        feedforward_share: the peak inverse-dynamics torque / limit at ``cpm``: the share the
            feed-forward takes (the rest of the peak is the feedback's).
        limited_by: what fails just above ``cpm``: ``"saturation"``, ``"accuracy"``,
            ``"stability"`` or ``"upper bound"`` (the loop holds up to the bound).
        checks: every check ``(cpm, held, why)`` in order.
    """

    cpm: float
    cpm_upper_bound: float
    accuracy_mm: float
    accuracy_deg: float
    motion_law: str
    controller: Any = field(repr=False)
    drive: Any = field(repr=False)
    spectral_radius: float
    cycles: int
    peak_position_error_mm: float
    peak_orientation_error_deg: float
    saturated_samples: int
    peak_torque_ratio: Array
    torque_reserve: float
    feedforward_share: float
    limited_by: str
    checks: list[tuple[float, bool, str]] = field(default_factory=list, repr=False)

    def summary(self) -> dict[str, Any]:
        """Plain numbers (units in the keys), for JSON."""
        c = self.controller
        return {
            "cpm": self.cpm,
            "cpm_upper_bound_feedforward": self.cpm_upper_bound,
            "accuracy_mm": self.accuracy_mm,
            "accuracy_deg": self.accuracy_deg,
            "motion_law": self.motion_law,
            "controller": {"law": c.law, **c.gains()},
            "drive": self.drive.summary(),
            "spectral_radius": self.spectral_radius,
            "cycles": self.cycles,
            "peak_position_error_mm": self.peak_position_error_mm,
            "peak_orientation_error_deg": self.peak_orientation_error_deg,
            "saturated_samples": self.saturated_samples,
            "peak_torque_ratio": [float(x) for x in self.peak_torque_ratio],
            "torque_reserve": self.torque_reserve,
            "feedforward_share": self.feedforward_share,
            "limited_by": self.limited_by,
            "checks": [list(c) for c in self.checks],
        }

    def __str__(self) -> str:
        return (
            f"held in closed loop ({self.motion_law}, steady state, the robot's drive): "
            f"{self.cpm:.1f} cycles/min at {self.peak_position_error_mm:.3f} mm / "
            f"{self.peak_orientation_error_deg:.3f} deg (asked {self.accuracy_mm:g} mm / "
            f"{self.accuracy_deg:g} deg), {self.saturated_samples} saturated samples, "
            f"measured torque reserve {100 * self.torque_reserve:.1f} % (feed-forward "
            f"{100 * self.feedforward_share:.1f} %), spectral radius "
            f"{self.spectral_radius:.3f}; limited by {self.limited_by}; feed-forward only "
            f"(upper bound): {self.cpm_upper_bound:.1f} cycles/min"
        )


def _accuracy(accuracy: Any) -> tuple[float, float]:
    pair = isinstance(accuracy, Sequence | np.ndarray) and not isinstance(accuracy, str | bytes)
    if not pair or len(accuracy) != 2:
        raise ParameterError(
            f"accuracy = {_checks.show(accuracy)}: expected (mm, deg), the steady-state peak "
            "position and orientation errors allowed",
            key="accuracy",
        )
    mm = _checks.real("accuracy[0]", accuracy[0], positive=True, unit="mm")
    deg = _checks.real("accuracy[1]", accuracy[1], positive=True, unit="deg")
    return mm, deg


def held_rate(
    robot: Any,
    accuracy: tuple[float, float],
    *,
    controller: Any = None,
    payload: float | None = None,
    torque_limits: ArrayLike | None = None,
    motion_law: str = "cycloidal",
    drive: Any = "robot",
    friction: str = "plant",
    seed: int = 0,
    rtol: float = HELD_RTOL,
    settle_tol: float = 0.01,
    progress: Any = None,
    length: float = 0.305,
    height: float = 0.025,
    blend: float | None = None,
    centre: ArrayLike | None = None,
    pick_and_place: bool = False,
) -> HeldRate:
    """The highest cycles/min at which the closed loop holds ``accuracy = (mm, deg)``.

    Each check at a rate ``cpm`` runs the pick-and-place cycle of ``motion_law`` at ``cpm``:
    the Floquet multipliers of the periodic loop (:func:`schoenflies.stability`; the loop
    must have a periodic orbit with spectral radius < 1), then ``settle_cycles(settle_tol)``
    cycles back to back (3 to 40) on the drive (noise seed ``seed``), torques clipped at
    ``torque_limits``; the rate is held if the LAST cycle has no saturated sample, a peak
    position error <= mm and an orientation error <= deg. Bisection (to ``rtol``) on the
    whole number ``N`` of control periods a cycle lasts (``cpm = 60 f_s / N``: the periodic
    loop needs one) between a held rate and the feed-forward-only rate (the law's
    inverse-dynamics torque at the full limit: the upper bound; above it even a perfect loop
    saturates). The torque
    reserve at the held rate is measured (``1 -`` its peak ratio), not assumed.

    ``controller``: the closed loop's (default: :func:`schoenflies.tune` of
    :func:`default_controller` on the 120 cycles/min cycle, on the same drive). The check is
    assumed monotone in cpm (faster is harder); ``checks`` lists every one.
    ``pick_and_place``: the plant's payload (``payload``, default the robot's) is picked and
    placed every cycle in the checks (:meth:`~schoenflies.PayloadSchedule.pick_and_place`);
    the upper bound still carries it all cycle.
    """
    from .control import Controller
    from .simulation import simulate
    from .stability import stability
    from .trajectory import pick_and_place_cycle
    from .tuning import drive_model, settle_count, tune

    mm, deg = _accuracy(accuracy)
    rob = _robot_for(robot, payload)
    pick_and_place = _checks.boolean("pick_and_place", pick_and_place)
    tl_full, sl = _limits(rob, torque_limits, None, 1.0)
    if motion_law not in _MOTION_LAWS:
        raise ParameterError(
            f"motion_law = {_checks.show(motion_law)}: expected one of {_MOTION_LAWS}",
            key="motion_law",
        )
    if friction not in _FRICTIONS:
        raise ParameterError(
            f"friction = {friction!r}: expected one of {_FRICTIONS}", key="friction"
        )
    rtol = _checks.real("rtol", rtol, positive=True)
    if not 1e-6 <= rtol <= 0.5:
        raise ParameterError(f"rtol = {rtol!r} must be in [1e-6, 0.5]", key="rtol", value=rtol)
    seed = _checks.seed("seed", seed)
    settle_tol = _checks.real("settle_tol", settle_tol, positive=True)
    d = drive_model(rob, drive)
    sim = d.simulate_options()
    cycle = {"length": length, "height": height, "blend": blend, "centre": centre}
    if controller is None:
        base = pick_and_place_cycle(cpm=120.0, robot=rob, **cycle)
        controller = tune(rob, base, controller=default_controller(), drive=drive).controller
    elif not isinstance(controller, Controller) or not controller.is_native:
        raise ParameterError(
            f"controller = {_checks.show(controller)}: a built-in controller is needed",
            key="controller",
        )
    upper = _bisect_cpm(rob, motion_law, tl_full, sl, friction, 120.0, 1e-4, cycle)
    checks: list[tuple[float, bool, str]] = []
    stab_opts = {k: v for k, v in sim.items() if k not in ("torque_noise", "angle_noise")}

    def check(cpm: float) -> tuple[bool, str, dict[str, Any]]:
        traj = pick_and_place_cycle(cpm=cpm, motion_law=motion_law, robot=rob, **cycle)
        load = {"plant_payload": _schedule_of(rob, traj, pick_and_place)}
        try:
            st = stability(rob, traj, controller, torque_limits=tl_full, **stab_opts, **load)
        except SimulationDivergedError as e:  # PeriodicOrbitError: no periodic orbit
            return False, f"stability: {e}", {}
        if not st.spectral_radius < 1.0:
            return False, f"stability: spectral radius {st.spectral_radius:.3f}", {}
        n = settle_count(st, settle_tol, HELD_MIN_CYCLES, HELD_MAX_CYCLES)
        try:
            res = simulate(
                rob, traj, controller, cycles=n, torque_limits=tl_full, seed=seed, **sim, **load
            )
        except SimulationDivergedError as e:
            return False, f"stability: {e}", {}
        last = res.cycle(-1)
        m = last.metrics
        pos = float(np.max(m["peak_position_error_mm"]))
        ori = float(m["peak_orientation_error_deg"])
        sat = int(np.sum(last.saturation))
        info = {
            "spectral_radius": float(st.spectral_radius),
            "cycles": n,
            "pos": pos,
            "ori": ori,
            "sat": sat,
            "ratio": np.max(np.abs(last.tau), axis=0) / tl_full,
            "traj": traj,
        }
        if sat > 0:
            return False, f"saturation: {sat} samples", info
        if pos > mm or ori > deg:
            return False, f"accuracy: {pos:.4f} mm, {ori:.4f} deg", info
        return True, "held", info

    def run(cpm: float) -> tuple[bool, str, dict[str, Any]]:
        ok, why, info = check(cpm)
        checks.append((cpm, ok, why))
        if progress is not None:
            progress(len(checks))
        return ok, why, info

    # The periodic loop runs a whole number N of control periods per cycle: bisect on N
    # (cpm = 60 f_s / N), from the upper bound's N down to a held one.
    rate = d.control_rate

    def cpm_of(n: int) -> float:
        return 60.0 * rate / n

    n_fast = max(1, math.ceil(60.0 * rate / upper - 1e-9))
    ok, why, info = run(cpm_of(n_fast))
    if ok:
        n_ok, ok_info, limited = n_fast, info, "upper bound"
    else:
        limited = why.split(":")[0]
        n_ok = 2 * n_fast
        while True:
            ok, why_lo, ok_info = run(cpm_of(n_ok))
            if ok:
                break
            n_fast, limited = n_ok, why_lo.split(":")[0]
            n_ok *= 2
            if cpm_of(n_ok) < 1.0:
                raise InfeasiblePathError(
                    f"the closed loop holds {mm:g} mm / {deg:g} deg at no rate above 1 "
                    f"cycle/min (last check: {why_lo})",
                    key="accuracy",
                )
        while n_ok - n_fast > max(1.0, rtol * n_fast):
            mid = (n_ok + n_fast) // 2
            ok, why, info = run(cpm_of(mid))
            if ok:
                n_ok, ok_info = mid, info
            else:
                n_fast, limited = mid, why.split(":")[0]
    lo, lo_info = cpm_of(n_ok), ok_info
    ff = _peak_ratio(rob, lo_info["traj"], tl_full, np.full(4, np.inf), friction)
    ratio = np.asarray(lo_info["ratio"], dtype=float)
    return HeldRate(
        cpm=lo,
        cpm_upper_bound=upper,
        accuracy_mm=mm,
        accuracy_deg=deg,
        motion_law=motion_law,
        controller=controller,
        drive=d,
        spectral_radius=lo_info["spectral_radius"],
        cycles=lo_info["cycles"],
        peak_position_error_mm=lo_info["pos"],
        peak_orientation_error_deg=lo_info["ori"],
        saturated_samples=lo_info["sat"],
        peak_torque_ratio=ratio,
        torque_reserve=1.0 - float(np.max(ratio)),
        feedforward_share=ff,
        limited_by=limited,
        checks=checks,
    )
