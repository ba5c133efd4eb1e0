"""Checks of user values at the Python boundary: every bad value becomes a
:class:`~schoenflies.errors.ParameterError` naming its key, never a bare numpy or type error.
Booleans and strings are not numbers here."""

from __future__ import annotations

import math
import numbers
import re
from typing import Any

import numpy as np

from .errors import ParameterError, SchoenfliesError

__all__ = [
    "CHUNK",
    "MAX_ALLOC",
    "MAX_BATCH",
    "MAX_COUNT",
    "allocation",
    "array",
    "as_batch",
    "boolean",
    "choice",
    "chunked",
    "count",
    "fmt_bytes",
    "integer",
    "real",
    "seed",
    "shifted",
    "show",
    "vector",
]

#: Largest count (cycles, samples, iterations, ...) any option takes unless it says otherwise.
MAX_COUNT = 10**9
#: Most samples (rows) one batch call takes: its outputs are up to 128 bytes a sample.
MAX_BATCH = 10_000_000
#: Most memory the arrays of one call may take [bytes] unless it says otherwise: a size the
#: user sets (samples, harmonics, grid points) that needs more is refused before anything is
#: allocated, with the size in the message.
MAX_ALLOC = 4 << 30


def fmt_bytes(n: float) -> str:
    """``n`` bytes for a human (kB, MB, GB, ... powers of 1000)."""
    for unit in ("bytes", "kB", "MB", "GB", "TB", "PB", "EB"):
        if abs(n) < 1000.0 or unit == "EB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} EB"  # pragma: no cover


def allocation(what: str, nbytes: float, key: str, value: Any, limit: int = MAX_ALLOC) -> None:
    """Refuse a call whose arrays would take ``nbytes`` (float: it may be beyond any int)
    if that is over ``limit``: a :class:`ParameterError` naming ``key`` (the user's size that
    makes it so), ``value`` and ``what`` (e.g. ``"2e+10 samples"``)."""
    if not nbytes <= limit:  # also NaN
        raise ParameterError(
            f"{key} = {show(value)}: {what} would take {fmt_bytes(nbytes)} of memory, more "
            f"than the {fmt_bytes(limit)} one call may use; make it smaller",
            key=key,
            value=value,
        )


def count(key: str, value: Any, minimum: int = 0, maximum: int = MAX_COUNT) -> int:
    """A count (cycles, delays in periods, samples): an integer, not a bool, not a float
    (``True`` is not 1, ``1.5`` not 1)."""
    return integer(key, value, minimum, maximum)


def show(value: Any, width: int = 40) -> str:
    """``repr(value)`` for a message, cut to ``width`` characters (an int of 400 digits, a
    long array) and floats with 6 significant digits."""
    if isinstance(value, float | np.floating) and math.isfinite(float(value)):
        text = repr(float(value))
        if len(text) > 12:
            text = f"{float(value):.6g}"
    elif isinstance(value, int | np.integer) and not isinstance(value, bool):
        v = int(value)
        if abs(v) < 10**15:
            text = str(v)
        else:  # no str() of the whole (Python refuses above 4300 digits)
            e = int(math.log10(abs(v)))
            m = abs(v) // 10 ** (e - 3)
            text = f"{'-' if v < 0 else ''}{m // 1000}.{m % 1000:03d}e+{e}"
    else:
        try:
            text = repr(value)
        except Exception:  # a repr that raises is still a bad value
            text = f"<{type(value).__name__}>"
    return text if len(text) <= width else text[: width - 3] + "..."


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
        raise ParameterError(
            f"{key} = {show(value)} must be a number{f' [{unit}]' if unit else ''}",
            key=key,
            value=value,
        )
    try:
        x = float(value)
    except OverflowError:  # an int beyond 1.8e308
        raise ParameterError(
            f"{key} = {show(value)}{u} is beyond the float range", key=key, value=value
        ) from None
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise ParameterError(f"{key} = {show(x)}{u} must be finite", key=key, value=x)
    if positive and not x > 0.0:
        raise ParameterError(f"{key} = {show(x)}{u} must be > 0", key=key, value=x)
    if nonneg and not x >= 0.0:
        raise ParameterError(f"{key} = {show(x)}{u} must be >= 0", key=key, value=x)
    return x


def integer(key: str, value: Any, minimum: int, maximum: int = MAX_COUNT) -> int:
    """An integer in ``[minimum, maximum]`` (not a bool; every count is bounded)."""
    span = f"between {minimum} and {show(maximum)}"
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise ParameterError(
            f"{key} = {show(value)} must be an integer {span}", key=key, value=value
        )
    if not minimum <= value <= maximum:
        raise ParameterError(
            f"{key} = {show(value)} must be an integer {span}", key=key, value=int(value)
        )
    return int(value)


def seed(key: str, value: Any) -> int:
    """A random seed: an integer in ``[0, 2^64)`` (numpy's and the core's range)."""
    return integer(key, value, 0, 2**64 - 1)


def choice(key: str, value: Any, options: tuple[str, ...]) -> str:
    """One of the strings ``options`` (an int or a list is refused by name, not cast)."""
    if not isinstance(value, str) or value not in options:
        raise ParameterError(
            f"{key} = {show(value)}: expected one of {', '.join(repr(o) for o in options)}",
            key=key,
            value=value,
        )
    return value


def array(key: str, value: Any, *, finite: bool = False) -> np.ndarray:
    """A float64 array of numbers (ints or floats; not bools, strings, objects, complex),
    refused by name if it is ragged or larger than :data:`MAX_BATCH` rows."""
    if isinstance(value, np.ndarray):
        a = value
    else:
        try:
            a = np.asarray(value)
        except (TypeError, ValueError, OverflowError):
            raise ParameterError(
                f"{key} = {show(value)} must be an array of numbers (not ragged)", key=key
            ) from None
    if a.dtype.kind not in "iuf":
        what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}.get(
            a.dtype.kind, "numbers"
        )
        raise ParameterError(
            f"{key} must be an array of numbers (real), got "
            + (what if what != "numbers" else f"dtype {a.dtype}")
            + f" ({show(value)})",
            key=key,
        )
    if a.ndim > 0 and a.shape[0] > MAX_BATCH:
        raise ParameterError(
            f"{key} has {a.shape[0]} samples, more than {MAX_BATCH} in one call: split it",
            key=key,
            value=a.shape[0],
        )
    a = a.astype(np.float64, copy=False)
    if finite and a.size and not np.all(np.isfinite(a)):
        idx = np.unravel_index(int(np.argmax(~np.isfinite(a))), a.shape)
        raise ParameterError(
            f"{key}{list(idx)} = {a[idx]} must be finite", key=key, value=float(a[idx])
        )
    return a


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
    except (TypeError, ValueError, OverflowError):
        a = np.asarray([None])
    if a.dtype.kind not in "iuf":
        raise ParameterError(f"{key} = {show(value)} must be numbers{u}", key=key, value=value)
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
    a = array(what, x)
    if a.ndim == 1 and a.shape[0] == 4:
        return np.ascontiguousarray(a[None, :]), True
    if a.ndim == 2 and a.shape[1] == 4:
        return np.ascontiguousarray(a), False
    raise ParameterError(
        f"{what} must have shape (4,) or (N, 4), got {a.shape}", key=what, value=a.shape
    )


#: Rows per native call: a longer batch is split so that Ctrl-C is seen between two chunks
#: (a chunk takes well under a second) and errors still name the sample of the whole batch.
CHUNK = 1 << 16


def shifted(e: SchoenfliesError, offset: int) -> SchoenfliesError:
    """``e`` of a chunk starting at row ``offset``, its sample index (attribute and message)
    that of the whole batch."""
    if e.sample is None or offset == 0:
        return e
    k = int(e.sample)
    return type(e)(
        re.sub(rf"\bsample {k}\b", f"sample {k + offset}", str(e)),
        **{**vars(e), "sample": k + offset},
    )


def chunked(fn: Any, arrays: tuple[np.ndarray | None, ...], *args: Any) -> Any:
    """``fn(*arrays, *args)`` over row chunks of the ``(N, ...)`` ``arrays`` (``None`` passed
    through), the results (an array, a tuple or a dict of arrays) joined along the rows."""
    first = arrays[0]
    assert first is not None
    n = first.shape[0]
    if n <= CHUNK:
        return fn(*arrays, *args)
    parts = []
    for i in range(0, n, CHUNK):
        try:
            parts.append(fn(*(None if a is None else a[i : i + CHUNK] for a in arrays), *args))
        except SchoenfliesError as e:
            raise shifted(e, i) from None
    head = parts[0]
    if isinstance(head, dict):
        return {key: np.concatenate([p[key] for p in parts]) for key in head}
    if isinstance(head, tuple):
        return tuple(np.concatenate([p[j] for p in parts]) for j in range(len(head)))
    return np.concatenate(parts)
