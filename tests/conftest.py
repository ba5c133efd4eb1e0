"""Test setup: the modules of this checkout take precedence over an installed schoenflies.

The editable install of the venv points at one worktree (``/work/main``); putting this
checkout's package directory first on ``schoenflies.__path__`` lets a branch test its own
pure-Python modules while the native ``_core`` and ``__init__`` still come from the install.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import schoenflies

_HERE = str(Path(__file__).resolve().parents[1] / "python" / "schoenflies")
if _HERE not in list(schoenflies.__path__):
    schoenflies.__path__.insert(0, _HERE)
