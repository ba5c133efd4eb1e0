"""Trajectories through waypoints."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError, TrajectoryError
from ._common import Array, _check_times, _floats, _grid, _grid_key, _real_array, _time_step
from .container import CartesianTrajectory
from .laws import MotionLaw, _evaluate_moves, _law, _Move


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
