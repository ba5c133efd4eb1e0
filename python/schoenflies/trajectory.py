"""Cartesian pick-and-place trajectories: the test cycle, waypoints, CSV files, workspace checks.

Everything here is SI (m, rad, s) and follows ``docs/trajectories.md``. A pose is
``(x, y, z, phi)``; a batch is ``(N, 4)``.

The test cycle of the paper (section "Simulation and Experimental Tests", after Adept's
25 x 305 x 25 mm cycle) is built from *overlapped rest-to-rest moves*: the vertical and the
horizontal motion are each a rest-to-rest motion law (cycloidal by default), and the horizontal
move starts before the lift ends (and ends after the descent starts), which rounds the corners.
Every move starts and ends with zero velocity and zero acceleration, so position, velocity and
acceleration are continuous everywhere, the corners and the wrap from one cycle to the next
included, and every derivative is analytic.
"""

from __future__ import annotations

import csv
import math
import numbers
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ParameterError, TrajectoryError, UnreachablePoseError

__all__ = [
    "DEFAULT_CENTRE",
    "MOTION_LAWS",
    "CartesianTrajectory",
    "CheckReport",
    "MotionLaw",
    "check",
    "from_csv",
    "from_waypoints",
    "pick_and_place_cycle",
]

#: Default centre of the test cycle when no robot is given: (x, y, z, phi) [m, m, m, rad].
#: The lowest points of the cycle (pick and place) are at this height. It lies inside the
#: range the default robot's home is documented in, (0, 0, -0.45 .. -0.55) m.
DEFAULT_CENTRE = np.array([0.0, 0.0, -0.5, 0.0])

_DEFAULT_SAMPLE_RATE = 4000.0  # Hz

Array = NDArray[np.float64]
_Evaluator = Callable[[Array, int], tuple[Array, Array, Array]]


# --------------------------------------------------------------------------------------------
# Motion laws (Biagiotti & Melchiorri 2008, ch. 2-3): normalised q(tau), tau in [0, 1],
# q(0) = 0, q(1) = 1, with q' = q'' = 0 at both ends (so that rest-to-rest moves join C2).
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MotionLaw:
    """A normalised rest-to-rest motion law ``q(tau)`` on ``tau in [0, 1]``.

    Attributes:
        name: key in :data:`MOTION_LAWS`.
        q, dq, ddq: ``q(tau)`` and its first and second derivatives with respect to ``tau``.
        peak_acceleration: ``max |q''|`` (the acceleration coefficient ``C_a``).
        peak_velocity: ``max |q'|`` (the velocity coefficient ``C_v``).
    """

    name: str
    q: Callable[[Array], Array]
    dq: Callable[[Array], Array]
    ddq: Callable[[Array], Array]
    peak_velocity: float
    peak_acceleration: float

    def inverse(self, value: float) -> float:
        """``tau`` with ``q(tau) = value`` for ``value in [0, 1]`` (the law is monotonic)."""
        if value <= 0.0:
            return 0.0
        if value >= 1.0:
            return 1.0
        lo, hi = 0.0, 1.0
        for _ in range(200):  # bisection: exact to round-off, no scipy needed
            mid = 0.5 * (lo + hi)
            if float(self.q(np.array(mid))) < value:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-16:
                break
        return 0.5 * (lo + hi)


_TWO_PI = 2.0 * math.pi

MOTION_LAWS: dict[str, MotionLaw] = {
    # Cycloidal: q = tau - sin(2 pi tau) / 2 pi (B&M eq. 2.34).
    "cycloidal": MotionLaw(
        "cycloidal",
        lambda s: s - np.sin(_TWO_PI * s) / _TWO_PI,
        lambda s: 1.0 - np.cos(_TWO_PI * s),
        lambda s: _TWO_PI * np.sin(_TWO_PI * s),
        2.0,
        _TWO_PI,
    ),
    # Polynomial of degree 5 ("3-4-5"): q = 10 t^3 - 15 t^4 + 6 t^5 (B&M sec. 2.1.5).
    "poly5": MotionLaw(
        "poly5",
        lambda s: s**3 * (10.0 + s * (-15.0 + 6.0 * s)),
        lambda s: s**2 * (30.0 + s * (-60.0 + 30.0 * s)),
        lambda s: s * (60.0 + s * (-180.0 + 120.0 * s)),
        1.875,
        10.0 / math.sqrt(3.0),
    ),
    # Polynomial of degree 7 ("4-5-6-7"), zero jerk at the ends too (B&M sec. 2.1.6).
    "poly7": MotionLaw(
        "poly7",
        lambda s: s**4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s))),
        lambda s: s**3 * (140.0 + s * (-420.0 + s * (420.0 - 140.0 * s))),
        lambda s: s**2 * (420.0 + s * (-1680.0 + s * (2100.0 - 840.0 * s))),
        2.1875,
        7.5132,
    ),
}


def _law(motion_law: str | MotionLaw) -> MotionLaw:
    if isinstance(motion_law, MotionLaw):
        return motion_law
    try:
        return MOTION_LAWS[motion_law]
    except (KeyError, TypeError):
        raise ParameterError(
            f"motion_law = {_short(motion_law)} is not one of {sorted(MOTION_LAWS)}",
            key="motion_law",
            value=motion_law,
        ) from None


@dataclass(frozen=True)
class _Move:
    """One rest-to-rest move of ``delta`` (4,) over ``[t0, t1]``; zero outside it."""

    t0: float
    t1: float
    delta: Array


def _evaluate_moves(
    moves: Sequence[_Move], law: MotionLaw, start: Array, t: Array, side: int
) -> tuple[Array, Array, Array]:
    """Sum of moves at times ``t`` (already folded into one period).

    ``side = -1`` gives the limit from the left at a breakpoint (a move is "running" on
    ``(t0, t1]``), ``side = +1`` the limit from the right (running on ``[t0, t1)``); away from
    breakpoints both are the same. Before a move it contributes 0, after it ``delta``.
    """
    n = t.shape[0]
    pose = np.broadcast_to(start, (n, 4)).copy()
    vel = np.zeros((n, 4))
    acc = np.zeros((n, 4))
    for m in moves:
        dur = m.t1 - m.t0
        if side < 0:
            done = t > m.t1
            running = (t > m.t0) & ~done
        else:
            done = t >= m.t1
            running = (t >= m.t0) & ~done
        pose[done] += m.delta
        if np.any(running):
            tau = (t[running] - m.t0) / dur
            rate = m.delta / dur  # in this order: no overflow for tiny moves
            pose[running] += law.q(tau)[:, None] * m.delta
            vel[running] += law.dq(tau)[:, None] * rate
            acc[running] += (law.ddq(tau) / dur)[:, None] * rate
    return pose, vel, acc


def _periodic_evaluator(
    moves: Sequence[_Move], law: MotionLaw, start: Array, period: float
) -> _Evaluator:
    """Evaluator of a periodic sum of moves; ``t`` is folded into ``[0, period)`` (right
    limits) or ``(0, period]`` (left limits), so the wrap is evaluated on both sides exactly."""

    def evaluate(t: Array, side: int) -> tuple[Array, Array, Array]:
        if side < 0:
            folded = t - period * np.maximum(np.ceil(t / period) - 1.0, 0.0)
        else:
            folded = t - period * np.floor(t / period)
        folded = np.clip(folded, 0.0, period)
        return _evaluate_moves(moves, law, start, folded, side)

    return evaluate


# --------------------------------------------------------------------------------------------
# The trajectory container
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CartesianTrajectory:
    """A sampled Cartesian trajectory with exact derivatives.

    Attributes:
        t: sample times (N,) [s], strictly increasing.
        pose: ``chi = (x, y, z, phi)`` (N, 4) [m, m, m, rad].
        pose_dot: ``chi_dot`` (N, 4) [m/s, rad/s].
        pose_ddot: ``chi_ddot`` (N, 4) [m/s^2, rad/s^2].
        period: duration of one cycle [s] (the whole duration for a non-periodic trajectory).
        junctions: times where the pieces of the trajectory join (breakpoints of the motion
            laws or spline knots) [s]; :meth:`sample` with ``side`` evaluates either limit.
        meta: the parameters it was built from (informative).

    Build one with :func:`pick_and_place_cycle`, :func:`from_waypoints` or :func:`from_csv`.
    Constructed directly from arrays, :meth:`sample` interpolates with a quintic Hermite
    spline through ``(pose, pose_dot, pose_ddot)``.
    """

    t: Array
    pose: Array
    pose_dot: Array
    pose_ddot: Array
    period: float | None = None
    junctions: Array = field(default_factory=lambda: np.zeros(0))
    meta: dict[str, Any] = field(default_factory=dict)
    _evaluator: _Evaluator | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        t = _real_array("t", self.t).reshape(-1)
        arrays = {}
        for name in ("pose", "pose_dot", "pose_ddot"):
            a = _real_array(name, getattr(self, name))
            if a.ndim == 1:
                a = a.reshape(1, -1)
            if a.shape != (t.shape[0], 4):
                raise TrajectoryError(
                    f"{name} has shape {a.shape}, expected ({t.shape[0]}, 4) to match t",
                    key=name,
                    value=a.shape,
                )
            a.setflags(write=False)
            arrays[name] = a
        if t.shape[0] < 1:
            raise TrajectoryError("a trajectory needs at least one sample", key="t", value=0)
        _check_times(t, "t")
        for name, a in arrays.items():
            bad = ~np.all(np.isfinite(a), axis=1)
            if np.any(bad):
                k = int(np.argmax(bad))
                raise TrajectoryError(
                    f"{name}[{k}] = {_floats(a[k])} at t = {float(t[k]):.6g} s is not finite",
                    key=name,
                    sample=k,
                    time=float(t[k]),
                    value=a[k].copy(),
                )
        if self.period is None:
            period = float(t[-1] - t[0])
        else:
            period = _positive("period", self.period)
        t.setflags(write=False)
        object.__setattr__(self, "t", t)
        for name, a in arrays.items():
            object.__setattr__(self, name, a)
        object.__setattr__(self, "period", period)
        junctions = _real_array("junctions", self.junctions).reshape(-1)
        if not np.all(np.isfinite(junctions)):
            raise ParameterError("junctions must be finite", key="junctions", value=junctions)
        junctions.setflags(write=False)
        object.__setattr__(self, "junctions", junctions)

    # ---- evaluation ------------------------------------------------------------------------

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    def sample(self, t: ArrayLike, side: str = "right") -> tuple[Array, Array, Array]:
        """Exact pose, pose_dot, pose_ddot at arbitrary times ``t`` [s] in ``[t[0], t[-1]]``.

        Args:
            t: a time (returns three (4,) arrays) or times (N,) (returns three (N, 4)).
            side: ``"right"`` or ``"left"``: which one-sided limit to take at a junction.

        Raises:
            TrajectoryError: a time outside the trajectory or not finite.
        """
        if side not in ("left", "right"):
            raise ParameterError(f"side = {side!r}, expected 'left' or 'right'", key="side")
        tt = _real_array("t", t)
        scalar = tt.ndim == 0
        tt = tt.reshape(-1)
        tol = 1e-12 * max(1.0, abs(self.t[-1]))
        bad = ~np.isfinite(tt) | (tt < self.t[0] - tol) | (tt > self.t[-1] + tol)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise TrajectoryError(
                f"sample time t[{k}] = {float(tt[k])!r} s is outside the trajectory "
                f"[{self.t[0]:.6g}, {self.t[-1]:.6g}] s",
                key="t",
                sample=k,
                time=float(tt[k]),
                value=float(tt[k]),
            )
        tt = np.clip(tt, self.t[0], self.t[-1])
        evaluator = self._evaluator or self._hermite()
        pose, vel, acc = evaluator(tt, -1 if side == "left" else 1)
        if scalar:
            return pose[0], vel[0], acc[0]
        return pose, vel, acc

    def _hermite(self) -> _Evaluator:
        from scipy.interpolate import BPoly

        if len(self) < 2:
            return lambda t, side: (
                np.repeat(self.pose, t.shape[0], 0),
                np.repeat(self.pose_dot, t.shape[0], 0),
                np.repeat(self.pose_ddot, t.shape[0], 0),
            )
        y = np.stack([self.pose, self.pose_dot, self.pose_ddot], axis=1)  # (N, 3, 4)
        spline = BPoly.from_derivatives(self.t, y)
        d1, d2 = spline.derivative(1), spline.derivative(2)

        def evaluator(t: Any, side: str) -> Any:
            return spline(t), d1(t), d2(t)

        object.__setattr__(self, "_evaluator", evaluator)
        return evaluator

    def resample(
        self, t: ArrayLike | None = None, *, sample_rate: float | None = None
    ) -> CartesianTrajectory:
        """The same trajectory sampled at times ``t`` [s] or at ``sample_rate`` [Hz]."""
        if (t is None) == (sample_rate is None):
            raise ParameterError("give exactly one of t and sample_rate", key="t")
        if t is None:
            dt = 1.0 / _positive("sample_rate", sample_rate)
            t = self.t[0] + _grid(self.duration, dt, "sample_rate")
        tt = _real_array("t", t).reshape(-1)
        pose, vel, acc = self.sample(tt)
        period = self.period or None  # a single-sample trajectory has period 0
        return CartesianTrajectory(
            tt, pose, vel, acc, period, self.junctions, dict(self.meta), self._evaluator
        )

    # ---- robot -----------------------------------------------------------------------------

    def joint_reference(self, robot: Any) -> tuple[Array, Array, Array]:
        """``(theta, theta_dot, theta_ddot)``, each (N, 4), from ``robot.joint_reference``."""
        return robot.joint_reference(self.pose, self.pose_dot, self.pose_ddot)

    def check(self, robot: Any, **thresholds: float) -> CheckReport:
        """See :func:`check`."""
        return check(self, robot, **thresholds)

    # ---- reporting -------------------------------------------------------------------------

    def path_length(self) -> Array:
        """Cumulative length of the path of ``p = (x, y, z)`` at each sample (N,) [m]."""
        speed = np.linalg.norm(self.pose_dot[:, :3], axis=1)
        out = np.zeros(len(self))
        if len(self) > 1:
            # Trapezoid with the exact end-point derivatives (Hermite correction): O(dt^4).
            dt = np.diff(self.t)
            acc_t = _tangential(self.pose_dot[:, :3], self.pose_ddot[:, :3])
            seg = 0.5 * dt * (speed[1:] + speed[:-1]) + dt**2 / 12.0 * (acc_t[:-1] - acc_t[1:])
            out[1:] = np.cumsum(seg)
        return out

    def summary(self) -> dict[str, float]:
        """Key numbers: ``path_length`` [m] (per trajectory), ``peak_speed`` [m/s],
        ``peak_acceleration`` [m/s^2], ``peak_angular_rate`` [rad/s],
        ``peak_angular_acceleration`` [rad/s^2], ``period`` [s], ``duration`` [s],
        ``rise`` and ``span`` [m] (extent of the path in z and in the x-y plane),
        ``rotation`` [rad] (range of phi)."""
        p = self.pose[:, :3]
        horizontal = p[:, :2] - p[0, :2]
        return {
            "path_length": float(self.path_length()[-1]),
            "peak_speed": float(np.max(np.linalg.norm(self.pose_dot[:, :3], axis=1))),
            "peak_acceleration": float(np.max(np.linalg.norm(self.pose_ddot[:, :3], axis=1))),
            "peak_angular_rate": float(np.max(np.abs(self.pose_dot[:, 3]))),
            "peak_angular_acceleration": float(np.max(np.abs(self.pose_ddot[:, 3]))),
            "period": float(self.period),
            "duration": self.duration,
            "rise": float(np.ptp(p[:, 2])),
            "span": float(np.max(np.linalg.norm(horizontal, axis=1))),
            "rotation": float(np.ptp(self.pose[:, 3])),
        }

    def __str__(self) -> str:
        s = self.summary()
        rows = [
            ("samples", f"{len(self)}", ""),
            ("duration", f"{s['duration']:.4f}", "s"),
            ("period", f"{s['period']:.4f}", "s"),
            ("path length", f"{s['path_length'] * 1e3:.2f}", "mm"),
            ("rise", f"{s['rise'] * 1e3:.2f}", "mm"),
            ("span", f"{s['span'] * 1e3:.2f}", "mm"),
            ("rotation", f"{math.degrees(s['rotation']):.2f}", "deg"),
            ("peak speed", f"{s['peak_speed']:.3f}", "m/s"),
            ("peak acceleration", f"{s['peak_acceleration']:.2f}", "m/s^2"),
            ("peak angular rate", f"{math.degrees(s['peak_angular_rate']):.1f}", "deg/s"),
            (
                "peak angular acceleration",
                f"{math.degrees(s['peak_angular_acceleration']):.0f}",
                "deg/s^2",
            ),
        ]
        w0 = max(len(r[0]) for r in rows)
        w1 = max(len(r[1]) for r in rows)
        title = "CartesianTrajectory"
        if "kind" in self.meta:
            title += f" ({self.meta['kind']})"
        return "\n".join([title] + [f"  {a:<{w0}}  {b:>{w1}} {c}" for a, b, c in rows])

    def plot(self, ax: Any = None) -> Any:
        """Figure like the paper's Figure 5: the path in the vertical plane of the motion (mm),
        and the motion law against time: horizontal and vertical position [mm] (and the length
        travelled along the path), velocity [m/s] and acceleration [m/s^2], each with its
        magnitude, and phi [deg, deg/s, deg/s^2] on a second axis when it turns.

        Args:
            ax: ``None`` (a new figure), or a sequence of four matplotlib axes to draw into
                (path, position, velocity, acceleration).

        Returns:
            The matplotlib figure.
        """
        import matplotlib.pyplot as plt

        from .simulation import AXIS_COLOURS  # the same colour per axis in every figure

        c_u, c_z, c_phi = AXIS_COLOURS["x"], AXIS_COLOURS["z"], AXIS_COLOURS["phi"]
        if ax is None:
            fig = plt.figure(figsize=(10.0, 9.0), layout="constrained")
            grid = fig.add_gridspec(4, 1, height_ratios=(1.1, 1.0, 1.0, 1.0))
            axes = [fig.add_subplot(grid[i]) for i in range(4)]
            axes[2].sharex(axes[1])
            axes[3].sharex(axes[1])
        else:
            axes = list(ax)
            if len(axes) != 4:
                raise ParameterError(f"ax needs 4 axes, got {len(axes)}", key="ax")
            fig = axes[0].figure
        ax_path, ax_pos, ax_vel, ax_acc = axes
        t = self.t
        p = self.pose[:, :3]
        # Horizontal coordinate along the principal direction of the motion in the x-y plane.
        d = _principal_direction(p[:, :2])
        u = (p[:, :2] - p[0, :2]) @ d
        u_mid = 0.5 * (u.min() + u.max())
        u_dot = self.pose_dot[:, :2] @ d
        u_ddot = self.pose_ddot[:, :2] @ d
        along = "x" if abs(d[0]) > 0.999 else f"{math.degrees(math.atan2(d[1], d[0])):.0f} deg"
        ax_path.plot((u - u_mid) * 1e3, p[:, 2] * 1e3, color="0.2", lw=2.0, label="path of p")
        ax_path.plot((u[0] - u_mid) * 1e3, p[0, 2] * 1e3, "o", color="tab:red", label="start")
        if len(self.junctions):
            pj, _, _ = self.sample(self.junctions)
            uj = (pj[:, :2] - p[0, :2]) @ d
            ax_path.plot(
                (uj - u_mid) * 1e3, pj[:, 2] * 1e3, "|", color="k", ms=8, label="junctions"
            )
        z_lo, z_hi = p[:, 2].min() * 1e3, p[:, 2].max() * 1e3
        pad = max(0.15 * (z_hi - z_lo), 2.0)
        ax_path.set_ylim(z_lo - pad, z_hi + pad)
        ax_path.set_xlabel(f"horizontal position along {along}, from the middle [mm]")
        ax_path.set_ylabel("z [mm]")
        ax_path.set_title("Path in the vertical plane (axes not to scale)")
        ax_path.legend(loc="lower center", fontsize="small", ncols=3)

        ax_pos.plot(t, (u - u[0]) * 1e3, color=c_u, label="horizontal, along " + along)
        ax_pos.plot(t, (p[:, 2] - p[0, 2]) * 1e3, color=c_z, label="z, from start")
        ax_pos.plot(t, self.path_length() * 1e3, color="0.5", lw=1.0, ls=":", label="path length")
        ax_pos.set_ylabel("position [mm]")
        ax_pos.set_title("Motion law")
        turning = bool(np.ptp(self.pose[:, 3]) > 0.0)
        if turning:
            ax_phi = ax_pos.twinx()
            ax_phi.plot(
                t, np.degrees(self.pose[:, 3]), color=c_phi, ls="--", label="phi (right axis)"
            )
            ax_phi.set_ylabel("phi [deg]", color=c_phi)
            _merge_legends(ax_pos, ax_phi)
        else:
            ax_pos.legend(**_LEGEND_OUTSIDE)

        ax_vel.plot(t, u_dot, color=c_u, label="horizontal")
        ax_vel.plot(t, self.pose_dot[:, 2], color=c_z, label="z")
        speed = np.linalg.norm(self.pose_dot[:, :3], axis=1)
        ax_vel.plot(t, speed, color="k", lw=1.0, alpha=0.6, label="speed |p_dot|")
        ax_vel.set_ylabel("velocity [m/s]")
        if turning:
            ax_rate = ax_vel.twinx()
            ax_rate.plot(
                t, np.degrees(self.pose_dot[:, 3]), color=c_phi, ls="--", label="phi (right axis)"
            )
            ax_rate.set_ylabel("phi_dot [deg/s]", color=c_phi)
            _merge_legends(ax_vel, ax_rate)
        else:
            ax_vel.legend(**_LEGEND_OUTSIDE)

        ax_acc.plot(t, u_ddot, color=c_u, label="horizontal")
        ax_acc.plot(t, self.pose_ddot[:, 2], color=c_z, label="z")
        acc = np.linalg.norm(self.pose_ddot[:, :3], axis=1)
        ax_acc.plot(t, acc, color="k", lw=1.0, alpha=0.6, label="|p_ddot|")
        ax_acc.set_ylabel("acceleration [m/s^2]")
        ax_acc.set_xlabel("t [s]")
        if turning:
            ax_aa = ax_acc.twinx()
            ax_aa.plot(
                t, np.degrees(self.pose_ddot[:, 3]), color=c_phi, ls="--", label="phi (right axis)"
            )
            ax_aa.set_ylabel("phi_ddot [deg/s^2]", color=c_phi)
            _merge_legends(ax_acc, ax_aa)
        else:
            ax_acc.legend(**_LEGEND_OUTSIDE)
        for a in axes:
            a.grid(True, alpha=0.3)
        for a in (ax_pos, ax_vel, ax_acc):
            a.set_xlim(t[0], t[-1])
        for a in (ax_pos, ax_vel):
            a.tick_params(labelbottom=False)
        return fig

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write ``t, x, y, z, phi`` (SI) in the format :func:`from_csv` reads."""
        with open(path, "w", newline="") as f:
            f.write("# schoenflies trajectory: t [s], x y z [m], phi [rad]\n")
            f.write("t,x,y,z,phi\n")
            data = np.column_stack([self.t, self.pose])
            np.savetxt(f, data, delimiter=",", fmt="%.17g")


def _tangential(v: Array, a: Array) -> Array:
    """``d|v|/dt = v.a / |v|`` (0 where ``v = 0``)."""
    speed = np.linalg.norm(v, axis=1)
    dot = np.einsum("ij,ij->i", v, a)
    return np.divide(dot, speed, out=np.zeros_like(dot), where=speed > 1e-12)


def _principal_direction(xy: Array) -> Array:
    span = xy - xy.mean(axis=0)
    if not np.any(span):
        return np.array([1.0, 0.0])
    _, _, vt = np.linalg.svd(span, full_matrices=False)
    d = vt[0]
    return d if d[np.argmax(np.abs(d))] > 0 else -d


_LEGEND_OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.1, 1.0), "fontsize": "small"}


def _merge_legends(a: Any, b: Any) -> None:
    h1, l1 = a.get_legend_handles_labels()
    h2, l2 = b.get_legend_handles_labels()
    a.legend(h1 + h2, l1 + l2, **_LEGEND_OUTSIDE)


# --------------------------------------------------------------------------------------------
# Parameter checks
# --------------------------------------------------------------------------------------------


def _is_real(value: Any) -> bool:
    """A real number: int, float or a numpy integer/floating scalar (or 0-d array), not a
    ``bool`` (nor ``np.bool_``), a string or a complex."""
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, numbers.Real):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def _has_bool(value: Any) -> bool:
    """Whether a (nested) list or tuple holds a ``bool`` (numpy would silently make it 0/1)."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, (list, tuple)):
        return any(_has_bool(v) for v in value)
    return False


def _real_array(key: str, value: Any) -> Array:
    """``value`` as a float array, if it holds real numbers only (no strings, booleans,
    complex or ragged nesting); otherwise :class:`ParameterError` naming ``key``."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        a = None
    if a is None or a.dtype.kind not in "iuf" or _has_bool(value):
        kind = "ragged or non-numeric" if a is None else f"{a.dtype} (not real numbers)"
        raise ParameterError(
            f"{key} must be real numbers, got {_short(value)} of type {kind}",
            key=key,
            value=value,
        )
    return a.astype(float)


def _short(value: Any, limit: int = 60) -> str:
    """``repr`` for messages, with numpy real scalars printed as plain numbers."""
    if _is_real(value):
        value = int(value) if isinstance(value, numbers.Integral) else float(value)
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _floats(a: Array) -> str:
    """``(0.1, nan, ...)``: an array's values as plain numbers."""
    return "(" + ", ".join(repr(float(v)) for v in np.asarray(a).reshape(-1)) + ")"


def _finite(key: str, value: Any) -> float:
    if not _is_real(value):
        raise ParameterError(
            f"{key} = {_short(value)} is not a real number ({type(value).__name__})",
            key=key,
            value=value,
        )
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{key} = {v!r} must be finite", key=key, value=v)
    return v


def _positive(key: str, value: Any) -> float:
    v = _finite(key, value)
    if v <= 0.0:
        raise ParameterError(f"{key} = {v!r} must be > 0", key=key, value=v)
    return v


def _non_negative(key: str, value: Any) -> float:
    v = _finite(key, value)
    if v < 0.0:
        raise ParameterError(f"{key} = {v!r} must be >= 0", key=key, value=v)
    return v


def _time_step(sample_rate: float | None, dt: float | None) -> float:
    if sample_rate is not None and dt is not None:
        raise ParameterError(
            f"give sample_rate ({_short(sample_rate)} Hz) or dt ({_short(dt)} s), not both",
            key="dt",
            value=dt,
        )
    if dt is not None:
        return _positive("dt", dt)
    return 1.0 / _positive(
        "sample_rate", _DEFAULT_SAMPLE_RATE if sample_rate is None else sample_rate
    )


#: Largest number of samples a trajectory grid may have (10**8 samples of (t, 3 x 4 poses)
#: are ~10 GB): a bigger one is a mistake in the sample rate or the duration.
_MAX_SAMPLES = 10**8


def _grid_key(
    duration: float,
    sample_rate: float | None,
    dt: float | None,
    duration_key: str,
) -> str:
    """Which argument to blame for a too-long grid: the duration (``duration_key``) when it is
    too long at the default sample rate, else the sampling argument the caller gave."""
    if duration * _DEFAULT_SAMPLE_RATE > _MAX_SAMPLES or (sample_rate is None and dt is None):
        return duration_key
    return "dt" if dt is not None else "sample_rate"


def _grid(duration: float, dt: float, key: str = "dt") -> Array:
    """``0, dt, 2 dt, ...`` up to ``duration``; the end is included when it is on the grid
    (to 1e-9 of a step), otherwise appended, so the last sample is always at ``duration``.

    Raises:
        ParameterError: more than :data:`_MAX_SAMPLES` samples, naming ``key`` (checked before
            anything is allocated).
    """
    steps = duration / dt
    if not steps <= _MAX_SAMPLES - 2:  # also inf and NaN
        raise ParameterError(
            f"{key}: {duration:.6g} s sampled every {dt:.6g} s ({1.0 / dt:.6g} Hz) would be "
            f"{steps:.3g} samples, more than the limit of {_MAX_SAMPLES:.0e}; "
            "lower the sample rate or shorten the trajectory",
            key=key,
            value=steps,
        )
    n = math.floor(steps + 1e-9)
    t = np.arange(n + 1) * dt
    if duration - t[-1] > 1e-9 * dt:
        t = np.append(t, duration)
    else:
        t[-1] = duration
    return t


def _check_times(t: Array, where: str, row_offset: int | None = None) -> None:
    """Finite and strictly increasing; the error names the first bad index (or file row)."""

    def loc(k: int) -> str:
        return f"row {k + row_offset}" if row_offset is not None else f"{where}[{k}]"

    bad = ~np.isfinite(t)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise TrajectoryError(
            f"time at {loc(k)} is {float(t[k])!r}", key=where, sample=k, value=float(t[k])
        )
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0)) + 1
        raise TrajectoryError(
            f"time is not strictly increasing at {loc(k)}: "
            f"t = {float(t[k])!r} s after {float(t[k - 1])!r} s",
            key=where,
            sample=k,
            time=float(t[k]),
            value=float(t[k]),
        )


def _centre(centre: ArrayLike | None, robot: Any) -> Array:
    if centre is None:
        c = np.asarray(robot.home, dtype=float) if robot is not None else DEFAULT_CENTRE
    else:
        c = _real_array("centre", centre)
    if c.shape == (3,):
        c = np.append(c, 0.0)
    if c.shape != (4,):
        raise ParameterError(
            f"centre has shape {c.shape}, expected (4,) (x, y, z, phi) or (3,)",
            key="centre",
            value=c,
        )
    if not np.all(np.isfinite(c)):
        raise ParameterError(f"centre = {_floats(c)} must be finite", key="centre", value=c)
    return c.copy()


# --------------------------------------------------------------------------------------------
# The test cycle
# --------------------------------------------------------------------------------------------


def pick_and_place_cycle(
    cpm: float = 120.0,
    length: float = 0.305,
    height: float = 0.025,
    centre: ArrayLike | None = None,
    direction: float = 0.0,
    rotation: float = 0.0,
    dwell: float = 0.0,
    blend: float | None = None,
    motion_law: str | MotionLaw = "cycloidal",
    cycles: int = 1,
    sample_rate: float | None = None,
    dt: float | None = None,
    robot: Any = None,
) -> CartesianTrajectory:
    """The pick-and-place test cycle: ``height`` up, ``length`` across, ``height`` down and
    back (Adept cycle 25 x 305 x 25 mm; the paper's Figure 5), ``cycles`` times.

    One cycle lasts ``T = 60 / cpm`` s: out-stroke ``[0, T/2 - dwell]``, rest at the place
    point, return stroke ``[T/2, T - dwell]``, rest at the pick point. Each stroke is three
    overlapped rest-to-rest moves with ``motion_law``: lift by ``height`` over ``[0, T_v]``,
    horizontal move by ``length`` over ``[t_s, T_s - t_s]``, descent over ``[T_s - T_v, T_s]``
    (``T_s = T/2 - dwell``); ``phi`` turns by ``rotation`` over the whole stroke. The horizontal
    move starts when the lift has ``blend`` left to go, so the corner is rounded over the top
    ``blend`` of the rise (``blend = 0``: sharp corner, the platform stops there;
    ``blend = height``: the horizontal move starts with the lift). ``T_v`` balances the peak
    vertical and horizontal accelerations (see ``docs/trajectories.md``).

    Args:
        cpm: cycles per minute (> 0).
        length: horizontal span between pick and place [m] (>= 0).
        height: rise above pick and place [m] (>= 0).
        centre: (x, y, z, phi) [m, m, m, rad]: midway between pick and place, at their height
            (the lowest points of the cycle), phi midway through the rotation. ``None``:
            ``robot.home`` if ``robot`` is given, else :data:`DEFAULT_CENTRE`.
        direction: direction of the stroke in the x-y plane [rad], 0 = along +x.
        rotation: end-effector rotation per stroke [rad] (pi/2: the industrial variant);
            phi goes from ``centre_phi - rotation/2`` to ``centre_phi + rotation/2`` and back.
        dwell: rest at pick and at place [s], ``0 <= dwell < T/2``.
        blend: corner rounding, the part of the rise the horizontal move overlaps [m],
            ``0 <= blend <= height``; ``None``: ``height / 2``.
        motion_law: ``"cycloidal"``, ``"poly5"`` or ``"poly7"`` (see :data:`MOTION_LAWS`).
        cycles: number of cycles back to back (>= 1).
        sample_rate: samples per second [Hz] (default 4000), or
        dt: the sample step [s] (give one of the two).
        robot: only used for the default centre.

    Returns:
        The sampled trajectory, from t = 0 to ``cycles * T`` (both included), with an exact
        evaluator behind :meth:`CartesianTrajectory.sample`.

    Raises:
        ParameterError: a parameter out of range, naming it and its value.
    """
    cpm = _positive("cpm", cpm)
    length = _non_negative("length", length)
    height = _non_negative("height", height)
    direction = _finite("direction", direction)
    rotation = _finite("rotation", rotation)
    dwell = _non_negative("dwell", dwell)
    law = _law(motion_law)
    if isinstance(cycles, bool) or not isinstance(cycles, (int, np.integer)) or cycles < 1:
        raise ParameterError(f"cycles = {_short(cycles)} must be an integer >= 1", key="cycles")
    period = 60.0 / cpm
    if dwell >= period / 2.0:
        raise ParameterError(
            f"dwell = {dwell!r} s must be shorter than half the period "
            f"(60 / cpm / 2 = {period / 2.0!r} s at cpm = {cpm!r})",
            key="dwell",
            value=dwell,
        )
    if blend is None:
        blend = height / 2.0
    blend = _non_negative("blend", blend)
    if blend > height * (1.0 + 1e-12):
        raise ParameterError(
            f"blend = {blend!r} m must not exceed height = {height!r} m",
            key="blend",
            value=blend,
        )
    step = _time_step(sample_rate, dt)
    c = _centre(centre, robot)

    stroke = period / 2.0 - dwell
    t_v, t_s = _stroke_timing(stroke, length, height, blend, law)
    u = np.array([math.cos(direction), math.sin(direction), 0.0, 0.0])
    across = length * u
    across[3] = rotation
    up = np.array([0.0, 0.0, height, 0.0])
    start = c - 0.5 * across  # pick point; `across` includes the rotation for phi
    across_xyz = across.copy()
    across_xyz[3] = 0.0
    turn = np.array([0.0, 0.0, 0.0, rotation])

    moves: list[_Move] = []
    for t0, sign in ((0.0, 1.0), (period / 2.0, -1.0)):
        if height > 0.0:
            moves.append(_Move(t0, t0 + t_v, up))
            moves.append(_Move(t0 + stroke - t_v, t0 + stroke, -up))
        if length > 0.0:
            moves.append(_Move(t0 + t_s, t0 + stroke - t_s, sign * across_xyz))
        if rotation != 0.0:
            moves.append(_Move(t0, t0 + stroke, sign * turn))
    evaluator = _periodic_evaluator(moves, law, start, period)

    total = cycles * period
    blame = "cycles" if cycles > 1 and period * _DEFAULT_SAMPLE_RATE <= _MAX_SAMPLES else "cpm"
    t = _grid(total, step, _grid_key(total, sample_rate, dt, blame))
    breaks = sorted({m.t0 for m in moves} | {m.t1 for m in moves} | {0.0, period / 2.0})
    junctions = np.unique(
        np.concatenate([np.array(breaks) + k * period for k in range(cycles)] + [[cycles * period]])
    )
    pose, vel, acc = evaluator(t, 1)
    meta = {
        "kind": "pick_and_place_cycle",
        "cpm": cpm,
        "length": length,
        "height": height,
        "centre": c,
        "direction": direction,
        "rotation": rotation,
        "dwell": dwell,
        "blend": blend,
        "motion_law": law.name,
        "cycles": int(cycles),
        "dt": step,
        "lift_duration": t_v,
        "horizontal_start": t_s,
        "pick": start.copy(),
        "place": start + across,
    }
    return CartesianTrajectory(t, pose, vel, acc, period, junctions, meta, evaluator)


def _stroke_timing(
    stroke: float, length: float, height: float, blend: float, law: MotionLaw
) -> tuple[float, float]:
    """``(T_v, t_s)``: duration of the lift and start of the horizontal move in a stroke.

    ``t_s = sigma T_v`` with ``q(sigma) = 1 - blend / height``. ``T_v`` makes the peak vertical
    acceleration ``C_a height / T_v^2`` equal the horizontal one ``C_a length / T_h^2``
    (``T_h = stroke - 2 t_s``): ``T_v = r T_h``, ``r = sqrt(height / length)``, capped so that
    the lift ends before the descent starts and the horizontal move keeps half the stroke.
    """
    if height == 0.0:
        return 0.0, 0.0
    sigma = law.inverse(1.0 - blend / height)
    cap = 1.0 / (2.0 * (1.0 + sigma))  # T_v <= stroke / (2 (1 + sigma))
    # r / (1 + 2 sigma r) written with 1/r = sqrt(length / height), so that a zero or
    # subnormal length (r -> inf) gives the cap instead of inf/inf.
    denom = math.sqrt(length / height) + 2.0 * sigma
    frac = cap if denom == 0.0 else min(1.0 / denom, cap)
    t_v = frac * stroke
    return t_v, sigma * t_v


# --------------------------------------------------------------------------------------------
# User trajectories
# --------------------------------------------------------------------------------------------


def from_waypoints(
    poses: ArrayLike,
    *,
    times: ArrayLike | None = None,
    durations: ArrayLike | None = None,
    motion_law: str | MotionLaw = "cycloidal",
    sample_rate: float | None = None,
    dt: float | None = None,
) -> CartesianTrajectory:
    """Rest-to-rest straight moves (in pose space) through waypoints.

    Segment k goes from ``poses[k]`` to ``poses[k+1]`` along a straight line with
    ``motion_law`` (all four coordinates together), starting and ending at rest with zero
    acceleration, so the whole trajectory is C2; the platform stops at every waypoint.

    Args:
        poses: waypoints (K, 4) [m, m, m, rad], K >= 2.
        times: arrival times (K,) [s], strictly increasing (the trajectory starts at times[0]);
        durations: or the segment durations (K-1,) [s], > 0 (the trajectory starts at 0).
        motion_law: see :data:`MOTION_LAWS`.
        sample_rate, dt: sampling as in :func:`pick_and_place_cycle`.

    Raises:
        TrajectoryError: bad waypoints or times, naming the index.
        ParameterError: bad options.
    """
    law = _law(motion_law)
    step = _time_step(sample_rate, dt)
    p = _real_array("poses", poses)
    if p.ndim != 2 or p.shape[1] != 4 or p.shape[0] < 2:
        raise TrajectoryError(
            f"poses has shape {p.shape}, expected (K, 4) with K >= 2", key="poses", value=p.shape
        )
    bad = ~np.all(np.isfinite(p), axis=1)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise TrajectoryError(
            f"poses[{k}] = {_floats(p[k])} is not finite", key="poses", sample=k, value=p[k]
        )
    if (times is None) == (durations is None):
        raise ParameterError("give exactly one of times and durations", key="times")
    if times is not None:
        tk = _real_array("times", times).reshape(-1)
        if tk.shape[0] != p.shape[0]:
            raise TrajectoryError(
                f"times has {tk.shape[0]} entries for {p.shape[0]} waypoints",
                key="times",
                value=tk.shape,
            )
        _check_times(tk, "times")
    else:
        d = _real_array("durations", durations).reshape(-1)
        if d.shape[0] != p.shape[0] - 1:
            raise TrajectoryError(
                f"durations has {d.shape[0]} entries for {p.shape[0]} waypoints "
                f"(expected {p.shape[0] - 1})",
                key="durations",
                value=d.shape,
            )
        bad_d = ~np.isfinite(d) | (d <= 0.0)
        if np.any(bad_d):
            k = int(np.argmax(bad_d))
            raise TrajectoryError(
                f"durations[{k}] = {float(d[k])!r} s must be finite and > 0",
                key="durations",
                sample=k,
                value=float(d[k]),
            )
        with np.errstate(over="ignore"):  # an infinite total is caught by _grid
            tk = np.concatenate([[0.0], np.cumsum(d)])
    moves = [_Move(tk[k], tk[k + 1], p[k + 1] - p[k]) for k in range(p.shape[0] - 1)]
    t0, t_end = float(tk[0]), float(tk[-1])

    def evaluator(t: Array, side: int) -> tuple[Array, Array, Array]:
        return _evaluate_moves(moves, law, p[0], t, side)

    span_key = "times" if times is not None else "durations"
    t = t0 + _grid(t_end - t0, step, _grid_key(t_end - t0, sample_rate, dt, span_key))
    t[-1] = t_end
    pose, vel, acc = evaluator(t, 1)
    meta = {"kind": "from_waypoints", "motion_law": law.name, "waypoints": p, "times": tk}
    return CartesianTrajectory(t, pose, vel, acc, t_end - t0, tk, meta, evaluator)


_CSV_COLUMNS = ("t", "x", "y", "z", "phi")


def from_csv(
    path: str | os.PathLike[str],
    smoothing: float | Sequence[float] = 0.0,
    *,
    degree: int = 5,
) -> CartesianTrajectory:
    """Load a trajectory from a CSV file with columns ``t, x, y, z, phi`` (SI: s, m, rad).

    The header names the columns (any order; other columns are ignored); lines starting with
    ``#`` are comments. Each coordinate is fitted with a smoothing spline of ``degree`` 5
    (``scipy.interpolate.UnivariateSpline``, so the acceleration is C2-smooth, not piecewise
    linear as with a cubic), and the velocity and acceleration are its exact derivatives.

    Args:
        path: the file.
        smoothing: allowed RMS deviation of the spline from the data, one value for all four
            coordinates or four values (x, y, z [m], phi [rad]); 0 interpolates the data.
            Internally ``UnivariateSpline(..., s=N * smoothing**2)``.
        degree: spline degree, 5 (default) or 3 <= degree <= 5 (needs degree + 1 rows).

    Raises:
        TrajectoryError: a missing column, a non-numeric or non-finite value, time not
            strictly increasing or too few rows, naming the row (1-based line of the file)
            and column.
        ParameterError: a bad ``smoothing`` or ``degree``.
    """
    from scipy.interpolate import UnivariateSpline

    if isinstance(degree, bool) or degree not in (3, 4, 5):
        raise ParameterError(
            f"degree = {_short(degree)} must be 3, 4 or 5", key="degree", value=degree
        )
    sm = _real_array("smoothing", smoothing).reshape(-1)
    if sm.shape[0] not in (1, 4) or np.any(~np.isfinite(sm) | (sm < 0.0)):
        raise ParameterError(
            f"smoothing = {_short(smoothing)} must be one or four finite values >= 0",
            key="smoothing",
            value=smoothing,
        )
    sm = np.broadcast_to(sm, (4,))
    rows, lines = _read_csv(path)
    if len(rows) < degree + 1:
        raise TrajectoryError(
            f"{path}: {len(rows)} data rows, a degree-{degree} spline needs at least {degree + 1}",
            value=len(rows),
        )
    t = rows[:, 0]
    _check_times_rows(t, lines, path)
    pose = np.empty((t.shape[0], 4))
    vel = np.empty_like(pose)
    acc = np.empty_like(pose)
    splines = []
    for j in range(4):
        spline = UnivariateSpline(t, rows[:, j + 1], k=degree, s=t.shape[0] * sm[j] ** 2)
        splines.append((spline, spline.derivative(1), spline.derivative(2)))
        pose[:, j], vel[:, j], acc[:, j] = (f(t) for f in splines[-1])

    def evaluator(tt: Array, side: int) -> tuple[Array, Array, Array]:
        out = [np.column_stack([s[i](tt) for s in splines]) for i in range(3)]
        return out[0], out[1], out[2]

    knots = splines[0][0].get_knots()
    meta = {"kind": "from_csv", "path": os.fspath(path), "smoothing": sm.copy(), "degree": degree}
    return CartesianTrajectory(t, pose, vel, acc, None, knots, meta, evaluator)


def _read_csv(path: str | os.PathLike[str]) -> tuple[Array, list[int]]:
    """Data rows (M, 5) in the order t, x, y, z, phi, with their 1-based file line numbers."""
    try:
        with open(path, newline="") as f:
            text = f.read()
    except OSError as exc:
        raise TrajectoryError(f"cannot read trajectory file {path}: {exc}") from exc
    header: list[str] | None = None
    index: list[int] = []
    data: list[list[float]] = []
    lines: list[int] = []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = [h.strip() for h in row]
            missing = [c for c in _CSV_COLUMNS if c not in header]
            if missing:
                raise TrajectoryError(
                    f"{path}, row {lineno}: header {header} misses column(s) {missing}; "
                    f"expected {list(_CSV_COLUMNS)} (SI: s, m, m, m, rad)",
                    value=missing,
                )
            index = [header.index(c) for c in _CSV_COLUMNS]
            continue
        values = []
        for c, i in zip(_CSV_COLUMNS, index, strict=True):
            cell = row[i].strip() if i < len(row) else ""
            try:
                v = float(cell)
            except ValueError:
                raise TrajectoryError(
                    f"{path}, row {lineno}, column {c!r}: {cell!r} is not a number",
                    sample=len(data),
                    value=cell,
                ) from None
            if not math.isfinite(v):
                raise TrajectoryError(
                    f"{path}, row {lineno}, column {c!r}: {v!r} is not finite",
                    sample=len(data),
                    value=v,
                )
            values.append(v)
        data.append(values)
        lines.append(lineno)
    if header is None:
        raise TrajectoryError(f"{path}: no header line (expected {list(_CSV_COLUMNS)})")
    return np.array(data, dtype=float).reshape(-1, 5), lines


def _check_times_rows(t: Array, lines: list[int], path: Any) -> None:
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0)) + 1
        raise TrajectoryError(
            f"{path}, row {lines[k]}: time t = {float(t[k])!r} s is not after the previous "
            f"row's {float(t[k - 1])!r} s (time must increase strictly)",
            sample=k,
            time=float(t[k]),
            value=float(t[k]),
        )


# --------------------------------------------------------------------------------------------
# Workspace check
# --------------------------------------------------------------------------------------------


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
