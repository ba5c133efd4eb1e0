"""Pareto fronts (a leaf): the non-dominated rows of a table of minimised objectives, behind
``design.pareto_front`` (dimensional synthesis) and ``tuning`` (the tuned gains' front)."""

from __future__ import annotations

import numpy as np

__all__ = ["nondominated"]


def nondominated(objectives: np.ndarray) -> np.ndarray:
    """Indices (in order) of the rows of ``objectives`` (n, k), all minimised, that no other
    row dominates (no worse in every column and better in one): the Pareto front. A row with
    a NaN neither dominates nor is dominated."""
    f = np.asarray(objectives, dtype=np.float64)
    f = f.reshape(len(f), -1)
    idx = []
    for i in range(len(f)):
        dominated = np.any(np.all(f <= f[i], axis=1) & np.any(f < f[i], axis=1))
        if not dominated:
            idx.append(i)
    return np.asarray(idx, dtype=np.int64)
