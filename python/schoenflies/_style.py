"""Figure style shared by every module that plots (a leaf: imports nothing of the package)."""

from __future__ import annotations

#: The same colour per pose axis in every figure.
AXIS_COLOURS = {"x": "tab:blue", "y": "tab:orange", "z": "tab:green", "phi": "tab:purple"}
