"""Plot helpers of the trajectory figures (legends outside the axes)."""

from __future__ import annotations

from typing import Any

_LEGEND_OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.1, 1.0), "fontsize": "small"}


def _merge_legends(a: Any, b: Any) -> None:
    h1, l1 = a.get_legend_handles_labels()
    h2, l2 = b.get_legend_handles_labels()
    a.legend(h1 + h2, l1 + l2, **_LEGEND_OUTSIDE)
