"""Checks of user values at the Python boundary: every bad value becomes a
:class:`~schoenflies.errors.ParameterError` naming its key, never a bare numpy or type error.
Booleans and strings are not numbers here."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from .errors import ParameterError

__all__ = ["as_batch", "boolean", "integer", "real", "vector"]


def real(
    key: str,
    value: Any,
    *,
    positive: bool = False,
    nonneg: bool = False,
    allow_inf: bool = False,
    unit: str = "",
) -> float:
    """A real number (int, float or a numpy real scalar), finite unless ``allow_inf``."""
    u = f" {unit}" if unit else ""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{key} = {value!r} must be a number{u}", key=key, value=value)
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise ParameterError(f"{key} = {x}{u} must be finite", key=key, value=x)
    if positive and not x > 0.0:
        raise ParameterError(f"{key} = {x}{u} must be > 0", key=key, value=x)
    if nonneg and not x >= 0.0:
        raise ParameterError(f"{key} = {x}{u} must be >= 0", key=key, value=x)
    return x


def integer(key: str, value: Any, minimum: int) -> int:
    """An integer ``>= minimum`` (not a bool)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise ParameterError(f"{key} = {value!r} must be an integer >= {minimum}", key=key)
    if value < minimum:
        raise ParameterError(
            f"{key} = {value} must be an integer >= {minimum}", key=key, value=int(value)
        )
    return int(value)


def boolean(key: str, value: Any) -> bool:
    """True or False (also numpy booleans); ``"no"`` or ``1`` are refused."""
    if not isinstance(value, bool | np.bool_):
        raise ParameterError(f"{key} = {value!r} must be True or False", key=key, value=value)
    return bool(value)


def vector(
    key: str,
    value: Any,
    n: int,
    *,
    nonneg: bool = False,
    allow_inf: bool = False,
    broadcast: bool = False,
    unit: str = "",
) -> np.ndarray:
    """A float vector of ``n`` finite values (a scalar is broadcast if ``broadcast``)."""
    u = f" {unit}" if unit else ""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        a = np.asarray([None])
    if a.dtype.kind not in "iuf" or a.dtype == np.bool_:
        raise ParameterError(f"{key} = {value!r} must be numbers{u}", key=key, value=value)
    a = a.astype(np.float64)
    if broadcast and a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ParameterError(
            f"{key} must have {n} values{u}, got shape {a.shape}", key=key, value=a.shape
        )
    bad = np.isnan(a) | (np.isinf(a) if not allow_inf else np.zeros(n, bool))
    if nonneg:
        bad |= a < 0.0
    if np.any(bad):
        i = int(np.argmax(bad))
        what = "finite and >= 0" if nonneg else "finite"
        raise ParameterError(f"{key}[{i}] = {a[i]}{u} must be {what}", key=key, value=float(a[i]))
    return a


def as_batch(x: Any, what: str) -> tuple[np.ndarray, bool]:
    """``(4,)`` or ``(N, 4)`` -> C-contiguous float64 ``(N, 4)`` and whether it was one sample."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{what} must be an array of numbers", key=what) from None
    if a.ndim == 1 and a.shape[0] == 4:
        return np.ascontiguousarray(a[None, :]), True
    if a.ndim == 2 and a.shape[1] == 4:
        return np.ascontiguousarray(a), False
    raise ParameterError(
        f"{what} must have shape (4,) or (N, 4), got {a.shape}", key=what, value=a.shape
    )
