"""Every script in examples/ runs, prints what it promises (with units) and writes its figures."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def assert_figure(path: Path, min_side: int = 200) -> None:
    """``path`` is a PNG image of a drawn figure: decodable, not tiny, not one flat colour
    (an empty canvas), with ink covering a share of it."""
    from PIL import Image

    with Image.open(path) as img:
        assert img.format == "PNG", img.format
        assert min(img.size) >= min_side, img.size
        pixels = np.asarray(img.convert("L"), dtype=float)
    background = np.median(pixels)
    ink = np.mean(np.abs(pixels - background) > 16)
    assert 0.01 < ink < 0.9, f"{path.name}: {ink:.3f} of the pixels differ from the background"
    assert len(np.unique(pixels)) > 16, f"{path.name}: a flat image"


def run(name: str, out: Path) -> str:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_every_example_is_tested() -> None:
    tested = {
        "kinematics_tour.py",
        "custom_robot.py",
        "closed_loop.py",
        "optimize_gains.py",
        "sweep_and_design.py",
    }
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_kinematics_tour(tmp_path: Path) -> None:
    out = run("kinematics_tour.py", tmp_path)
    for text in ("theta [deg]", "FK round trip", " mm", "J_theta", "m/s", "working mode -+-+"):
        assert text in out
    assert "usable workspace at z = " in out and "m^2" in out
    assert "arms cross = True" in out  # "+-+-" puts coplanar arms on top of each other
    assert_figure(tmp_path / "workspace.png")


def test_custom_robot(tmp_path: Path) -> None:
    out = run("custom_robot.py", tmp_path)
    assert "reloaded robot equals the variant: True" in out
    assert "peak |tau| [N m]" in out and "change [%]" in out
    assert "h=0.08 m/rev" in out and "payload=0.5 kg" in out
    import schoenflies as sf

    # The file is the variant the script describes, read back by the library.
    written = sf.Robot.from_toml(tmp_path / "custom_robot.toml")
    expected = sf.Robot.prototype().replace({"platform.lead": 0.08}, payload=0.5)
    assert written.params == expected.params


def test_closed_loop(tmp_path: Path) -> None:
    out = run("closed_loop.py", tmp_path)
    assert "== computed torque ==" in out and "== PD" in out
    assert "peak |tau|" in out and "N m" in out and "mrad" in out
    assert "peak position error [mm]" in out and " deg" in out
    for name in ("fig7_joints.png", "fig8_rates.png", "fig9_pose.png"):
        assert_figure(tmp_path / name)


@pytest.mark.slow
def test_optimize_gains(tmp_path: Path) -> None:
    out = run("optimize_gains.py", tmp_path)
    assert "best gains: kp = " in out and "1/s^2" in out and "lam = " in out
    assert "rad s" in out and "simulations in" in out


def test_sweep_and_design(tmp_path: Path) -> None:
    pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    out = run("sweep_and_design.py", tmp_path)
    assert "peak torque" in out and " N m" in out and "kg" in out
    assert "Pareto front" in out and "arm_length" in out and " mm" in out
    import pandas as pd

    import schoenflies as sf

    # The table holds the runs the script says it wrote: the spec's product, each with its
    # metrics; the peak torque grows with the payload at either gain.
    table = pd.read_parquet(tmp_path / "sweep" / "results.parquet")
    runs = re.search(r"\((\d+) runs, ", out)
    assert runs is not None, out
    assert len(table) == int(runs.group(1)) == 6
    pairs = set(zip(table["inertia.payload"], table["controller.kp"], strict=True))
    assert pairs == {(m, kp) for m in (0.0, 1.0, 2.0) for kp in (500.0, 955.0)}
    for kp, group in table.groupby("controller.kp"):
        peak = group.sort_values("inertia.payload")["max_peak_tau_Nm"].to_numpy()
        assert np.all(np.isfinite(peak)) and np.all(np.diff(peak) > 0), (kp, peak)
    assert_figure(tmp_path / "design" / "front.png")
    # The chosen design within the script's bounds, its fixed dimensions as given.
    best = sf.Robot.from_toml(tmp_path / "design" / "best_robot.toml").params
    assert 0.2 <= best["geometry.b"] <= 0.4 and 0.5 <= best["geometry.l"] <= 0.75
    assert best["platform.lead"] == 0.05
