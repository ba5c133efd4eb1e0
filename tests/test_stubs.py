"""The native module's stubs match the built module."""

from __future__ import annotations

import subprocess
import sys


def test_stubtest_passes():
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "schoenflies._core"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stdout + r.stderr
