"""The sampled Cartesian trajectory: :class:`CartesianTrajectory`."""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError, TrajectoryError
from ._common import Array, _check_times, _Evaluator, _floats, _grid, _positive, _real_array

if TYPE_CHECKING:
    from .check import CheckReport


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
        from .check import check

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
        from .plot import plot_trajectory

        return plot_trajectory(self, ax)

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write ``t, x, y, z, phi`` (SI) in the format :func:`from_csv` reads (never through
        a symbolic link)."""
        from .._files import write_file

        data = np.column_stack([self.t, self.pose])

        def write(f: Any) -> None:
            f.write(b"# schoenflies trajectory: t [s], x y z [m], phi [rad]\n")
            f.write(b"t,x,y,z,phi\n")
            np.savetxt(f, data, delimiter=",", fmt="%.17g")

        write_file(path, write)

    #: Most rows :meth:`to_control_table` writes (about 3 GB of text at the limit).
    MAX_TABLE_ROWS: ClassVar[int] = 10_000_000

    def to_control_table(self, path: str | os.PathLike[str], rate: float = 4000.0) -> int:
        """Write the reference sampled on the control grid of ``rate`` [Hz] in the format of
        the C examples' ``REFERENCE.txt`` (``examples/c/closed_loop.c``,
        ``examples/cpp/hardware_interface.cpp``, ``docs/realtime.md``): a first line
        ``t0 period n`` [s, s, -], then ``n`` rows of 12 numbers, pose (x, y, z [m], phi [rad]),
        pose_dot [m/s, rad/s], pose_ddot [m/s^2, rad/s^2], at ``t0 + k / rate``,
        ``k = 0 .. floor(duration rate)`` (the grid :func:`schoenflies.simulate` samples).
        Never written through a symbolic link. Returns ``n``."""
        from .._checks import real
        from .._files import write_text

        rate = real("rate", rate, positive=True, unit="Hz")
        steps = math.floor(self.duration * rate + 1e-9)
        if steps + 1 > self.MAX_TABLE_ROWS:
            raise ParameterError(
                f"rate = {rate:g} Hz: {self.duration:g} s of trajectory is {steps + 1} rows, "
                f"more than {self.MAX_TABLE_ROWS}; lower the rate",
                key="rate",
                value=rate,
            )
        t0 = float(self.t[0])
        local = np.arange(steps + 1) / rate
        pose, pose_dot, pose_ddot = self.sample(t0 + np.minimum(local, self.duration))
        rows = np.hstack([pose, pose_dot, pose_ddot])
        buf = io.StringIO()
        buf.write(f"{t0!r} {1.0 / rate!r} {rows.shape[0]}\n")
        np.savetxt(buf, rows, fmt="%.17g")
        write_text(path, buf.getvalue())
        return int(rows.shape[0])


def _tangential(v: Array, a: Array) -> Array:
    """``d|v|/dt = v.a / |v|`` (0 where ``v = 0``)."""
    speed = np.linalg.norm(v, axis=1)
    dot = np.einsum("ij,ij->i", v, a)
    return np.divide(dot, speed, out=np.zeros_like(dot), where=speed > 1e-12)
