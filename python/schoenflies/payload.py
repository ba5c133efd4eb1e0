"""The payload over the cycle: picked at one instant, released at another, repeated every period
(``docs/payload.md``).

:class:`PayloadSchedule` is the core's schedule (``dynamics/payload.rs``, the one home of the
concept: its checks, its ``mass_at``); this class builds one, reads a cycle's pick and place
instants, and pickles (sweeps send runs to worker processes). Passed as ``plant_payload=`` the
plant's payload follows it (the mass jumps, the state does not); as ``controller_payload=`` the
controller's model follows it (the gripper's signal is known to the controller).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _checks, _core
from .errors import ParameterError

__all__ = ["PayloadSchedule", "as_payload", "check_period"]

#: Relative tolerance of "the schedule's period is the cycle's" (both are computed, e.g.
#: ``60 / cpm``).
PERIOD_RTOL = 1e-9


class PayloadSchedule:
    """The end effector's payload [kg] over one period [s], piecewise constant, repeated.

    ``PayloadSchedule([(t0, m0), (t1, m1), ...], period=T)``: from ``t_k`` to ``t_(k+1)`` the
    end effector carries ``m_k`` [kg]; after the last breakpoint ``m_last`` holds until ``t0``
    of the next period (and before ``t0`` in the first). Times in ``[0, T)``, strictly
    increasing, 1 to 16 breakpoints; masses finite, ``>= 0`` and ``<= 1000`` kg. A bad value
    is a :class:`~schoenflies.ParameterError` naming it (keys ``payload_schedule.period``,
    ``payload_schedule.time``, ``payload_schedule.mass``, ``payload_schedule``).

    The time is the run's time (the trajectory's own, ``t = 0`` at its start for the cycles).
    In a run the mass is held over each integrator step, so a jump takes effect at the first
    step boundary at or after its instant (exact for instants on the control grid, as the
    cycle's are). The rigid model's part turns with the end effector: its inertia about z is
    the robot file's ``payload_inertia`` scaled by ``mass / payload`` (zero if the file's
    payload is 0; the lumped model has no yaw inertia).
    """

    __slots__ = ("_core",)
    _core: Any

    def __init__(self, breakpoints: Iterable[tuple[float, float]], period: float) -> None:
        period = _checks.real("payload_schedule.period", period, positive=True, unit="s")
        if isinstance(breakpoints, str | bytes) or not isinstance(breakpoints, Iterable):
            raise ParameterError(
                f"breakpoints = {_checks.show(breakpoints)}: expected [(t [s], mass [kg]), ...]",
                key="payload_schedule",
            )
        points = []
        for k, p in enumerate(breakpoints):
            try:
                t, m = p
            except (TypeError, ValueError):
                raise ParameterError(
                    f"breakpoint {k} = {_checks.show(p)}: expected a pair (t [s], mass [kg])",
                    key="payload_schedule",
                    value=k,
                ) from None
            points.append(
                (
                    _checks.real("payload_schedule.time", t, unit="s"),
                    _checks.real("payload_schedule.mass", m, unit="kg"),
                )
            )
        self._core = _core.PayloadSchedule(period, points)

    @classmethod
    def _of(cls, native: Any) -> PayloadSchedule:
        s = cls.__new__(cls)
        s._core = native
        return s

    @classmethod
    def constant(cls, mass: float, period: float) -> PayloadSchedule:
        """The same payload ``mass`` [kg] all the time, over periods of ``period`` [s]."""
        return cls([(0.0, mass)], period=period)

    @classmethod
    def pick_and_place(cls, cycle: Any, mass: float = 1.0) -> PayloadSchedule:
        """The gripper's schedule on ``cycle`` (a :func:`~schoenflies.pick_and_place_cycle`,
        or the time-optimal timing of one, :func:`~schoenflies.time_optimal`): the part of
        ``mass`` [kg] is carried over the out-stroke, from the pick instant ``t = 0`` (the end
        of the rest at the pick point) to the place instant, the arrival at the place point
        (``T/2 - dwell``; the time-optimal cycle: its first piece's end); the return stroke and
        both rests are empty. The period is the cycle's ``T = 60 / cpm``.

        Raises:
            ParameterError: ``cycle`` is not a pick-and-place cycle (a general trajectory has
                no pick and place instants; key ``cycle``), or a bad ``mass``.
        """
        meta = getattr(cycle, "meta", None)
        meta = meta if isinstance(meta, dict) else {}
        pieces = meta.get("pieces", [])
        if meta.get("kind") == "pick_and_place_cycle":
            place = float(cycle.period) / 2.0 - float(meta["dwell"])
        elif (
            meta.get("kind") == "time_optimal"
            and meta.get("source") == "pick_and_place_cycle"
            and len(pieces) == 2
        ):
            # The time-optimal timing of the cycle: out-stroke, dwell, return stroke, dwell.
            place = float(pieces[0]["duration"])
        else:
            raise ParameterError(
                f"cycle = {_checks.show(cycle)} has no pick and place instants: "
                "PayloadSchedule.pick_and_place needs a pick_and_place_cycle (for another "
                "trajectory give the breakpoints: PayloadSchedule([(t, kg), ...], period=...))",
                key="cycle",
            )
        mass = _checks.real("payload_schedule.mass", mass, unit="kg")
        period = float(cycle.period)
        return cls._of(_core.PayloadSchedule.pick_and_place(period, 0.0, place, mass))

    @property
    def period(self) -> float:
        """The period [s]."""
        return float(self._core.period)

    @property
    def breakpoints(self) -> list[tuple[float, float]]:
        """The breakpoints ``[(t [s], mass [kg]), ...]``, in order."""
        return list(self._core.breakpoints)

    @property
    def max_mass(self) -> float:
        """The largest scheduled payload [kg]."""
        return float(self._core.max_mass)

    @property
    def mean_mass(self) -> float:
        """The time-average payload [kg] over one period."""
        return float(self._core.mean_mass)

    def mass_at(self, t: ArrayLike) -> Any:
        """The payload [kg] at time(s) ``t`` [s] (a float for a scalar, else an array of the
        same shape); the schedule repeats (``t`` modulo the period)."""
        a = np.asarray(t, dtype=np.float64)
        out = self._core.mass_at(np.ascontiguousarray(a.reshape(-1))).reshape(a.shape)
        return float(out) if out.ndim == 0 else out

    def holding(self, t: ArrayLike) -> Any:
        """True while the gripper holds a part (a payload above zero) at time(s) ``t`` [s]."""
        m = self.mass_at(t)
        return bool(m > 0.0) if isinstance(m, float) else m > 0.0

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PayloadSchedule):
            return NotImplemented
        return self.period == other.period and self.breakpoints == other.breakpoints

    def __hash__(self) -> int:
        return hash((self.period, tuple(self.breakpoints)))

    def __reduce__(self) -> tuple[Any, ...]:
        return (PayloadSchedule, (self.breakpoints, self.period))

    def __repr__(self) -> str:
        pts = ", ".join(f"({t:g}, {m:g})" for t, m in self.breakpoints)
        return f"PayloadSchedule([{pts}], period={self.period:g})"

    def __str__(self) -> str:
        pts = ", ".join(f"{m:g} kg from {t * 1e3:g} ms" for t, m in self.breakpoints)
        return f"payload schedule over {self.period * 1e3:g} ms: {pts}"


def as_payload(key: str, value: Any) -> float | PayloadSchedule | None:
    """A payload option at the boundary: ``None``, a number [kg] (finite, ``>= 0``) or a
    :class:`PayloadSchedule`; anything else is a :class:`ParameterError` naming ``key``."""
    if value is None or isinstance(value, PayloadSchedule):
        return value
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.number):
        raise ParameterError(
            f"{key} = {_checks.show(value)}: expected a payload [kg] or a "
            "schoenflies.PayloadSchedule",
            key=key,
        )
    return _checks.real(key, value, nonneg=True, unit="kg")


def check_period(key: str, schedule: Any, period: float, what: str = "the trajectory") -> None:
    """:class:`ParameterError` (``key``) unless ``schedule`` (if a schedule) repeats with
    ``period`` [s], the period of ``what``."""
    if isinstance(schedule, PayloadSchedule) and not math.isclose(
        schedule.period, period, rel_tol=PERIOD_RTOL, abs_tol=0.0
    ):
        raise ParameterError(
            f"{key}: the schedule's period {schedule.period * 1e3:.6g} ms is not the period of "
            f"{what} ({period * 1e3:.6g} ms): a payload schedule is one period of the cycle",
            key=key,
            value=schedule.period,
        )
