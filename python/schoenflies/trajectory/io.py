"""Trajectories from CSV files."""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ParameterError, TrajectoryError
from ._common import Array, _real_array, _short
from .container import CartesianTrajectory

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
