"""The pick-and-place test cycle (Adept cycle; the paper's Figure 5)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _checks
from ..errors import ParameterError
from ._common import (
    _DEFAULT_SAMPLE_RATE,
    _MAX_SAMPLES,
    _centre,
    _finite,
    _grid,
    _grid_key,
    _non_negative,
    _positive,
    _short,
    _time_step,
)
from .container import CartesianTrajectory
from .laws import MotionLaw, _law, _Move, _periodic_evaluator

#: Longest stroke or rise of the test cycle [m]: far beyond any robot, short of the range
#: where its accelerations overflow.
MAX_SPAN = 1000.0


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
    for key, v in (("length", length), ("height", height)):
        if v > MAX_SPAN:
            raise ParameterError(
                f"{key} = {v:.6g} m is not the size of a robot's cycle (at most {MAX_SPAN:g} m; "
                "the cycle is in metres)",
                key=key,
                value=v,
            )
    direction = _finite("direction", direction)
    rotation = _finite("rotation", rotation)
    dwell = _non_negative("dwell", dwell)
    law = _law(motion_law)
    if (
        isinstance(cycles, bool)
        or not isinstance(cycles, (int, np.integer))
        or not 1 <= cycles <= _checks.MAX_COUNT
    ):
        raise ParameterError(
            f"cycles = {_short(cycles)} must be an integer between 1 and {_checks.MAX_COUNT:.0e}",
            key="cycles",
        )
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
