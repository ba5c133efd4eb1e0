"""Shared checks and helpers of the trajectory package (sample grids, times, centres)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _checks
from ..errors import ParameterError, TrajectoryError

#: Default centre of the test cycle when no robot is given: (x, y, z, phi) [m, m, m, rad].
#: The lowest points of the cycle (pick and place) are at this height. It lies inside the
#: range the default robot's home is documented in, (0, 0, -0.45 .. -0.55) m.
DEFAULT_CENTRE = np.array([0.0, 0.0, -0.5, 0.0])


_DEFAULT_SAMPLE_RATE = 4000.0  # Hz


Array = NDArray[np.float64]


_Evaluator = Callable[[Array, int], tuple[Array, Array, Array]]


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
    """A finite real number (the package's one check, :func:`schoenflies._checks.real`)."""
    return _checks.real(key, value)


def _positive(key: str, value: Any) -> float:
    return _checks.real(key, value, positive=True)


def _non_negative(key: str, value: Any) -> float:
    return _checks.real(key, value, nonneg=True)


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
