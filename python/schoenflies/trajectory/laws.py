"""Motion laws: normalised rest-to-rest profiles and the exact evaluators built from them."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ._common import Array, _Evaluator, _short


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
