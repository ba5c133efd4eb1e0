"""Every script in examples/ runs, prints what it promises (with units) and writes its figures."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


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
    assert (tmp_path / "workspace.png").stat().st_size > 0


def test_custom_robot(tmp_path: Path) -> None:
    out = run("custom_robot.py", tmp_path)
    assert "reloaded robot equals the variant: True" in out
    assert "peak |tau| [N m]" in out and "change [%]" in out
    assert "h=0.08 m/rev" in out and "payload=0.5 kg" in out
    assert (tmp_path / "custom_robot.toml").stat().st_size > 0


def test_closed_loop(tmp_path: Path) -> None:
    out = run("closed_loop.py", tmp_path)
    assert "== computed torque ==" in out and "== PD" in out
    assert "peak |tau|" in out and "N m" in out and "mrad" in out
    assert "peak position error [mm]" in out and " deg" in out
    for name in ("fig7_joints.png", "fig8_rates.png", "fig9_pose.png"):
        assert (tmp_path / name).stat().st_size > 0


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
    assert (tmp_path / "sweep" / "results.parquet").exists()
    assert (tmp_path / "design" / "front.png").stat().st_size > 0
    import schoenflies as sf

    sf.Robot.from_toml(tmp_path / "design" / "best_robot.toml")
