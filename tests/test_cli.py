"""Every CLI command end to end on the default robot (small, fast settings), and user errors
as one line on stderr with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from schoenflies.cli import app

runner = CliRunner()


def ok(*args: str) -> str:
    r = runner.invoke(app, list(args))
    assert r.exit_code == 0, (r.output, r.exception)
    return r.output


def test_ik_fk_params():
    out = ok("ik", "--x", "50", "--phi", "30")
    assert "theta_1 [deg]" in out and "-+-+" in out
    out = ok("ik", "--all-modes")
    assert out.count("CROSSING") >= 10 and "unreachable" not in out
    out = ok("fk", "--", "101.705", "78.295", "-78.295", "-101.705")
    assert "z = -510.7" in out and "mm" in out
    assert "[geometry]" in ok("params", "show")


def test_params_validate_and_robot_option(tmp_path, robot):
    p = tmp_path / "r.toml"
    robot.replace(payload=0.5).to_toml(p)
    assert "valid" in ok("params", "validate", str(p))
    assert "theta_1" in ok("ik", "--robot", str(p))


def test_workspace(tmp_path):
    out = ok("workspace", "--resolution", "50", "--out", str(tmp_path))
    assert "usable area [m^2]" in out
    assert (tmp_path / "workspace.png").stat().st_size > 1000


def test_simulate(tmp_path):
    out = ok("simulate", "--out", str(tmp_path))
    assert "peak |tau| [N m]" in out and "peak pose error" in out and "deg" in out
    assert (tmp_path / "timeseries.csv").exists() and (tmp_path / "sim_joints.png").exists()
    assert "PDGravity" in ok("simulate", "--controller", "pdg", "--kp", "100", "--kd", "100")
    out = ok(
        "simulate",
        "--controller",
        "pidct",
        "--ki",
        "3000",
        "--cycles",
        "2",
        "--encoder-counts",
        "65536",
        "--velocity-estimator",
        "difference",
        "--sensor-delay",
        "1",
        "--delay",
        "1",
        "--torque-noise",
        "0.1",
    )
    assert "PIDComputedTorque" in out and "first and last of 2 cycles" in out


def test_optimize():
    out = ok("optimize", "--maxiter", "2", "--popsize", "3")
    assert "k_p [1/s^2]" in out and "simulations" in out and "one cycle from rest" in out
    out = ok("optimize", "--maxiter", "1", "--popsize", "2", "--cycles", "2")
    assert "the last of 2 cycles" in out


def test_reproduce(tmp_path):
    out = ok(
        "reproduce",
        "--out",
        str(tmp_path),
        "--maxiter",
        "2",
        "--popsize",
        "3",
        "--steady-cycles",
        "6",
    )
    assert "peak torque [N m]" in out and "peak z error [mm]" in out
    assert "cycle 6 of 6 back to back" in out
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["optimization"]["maxiter"] == 2
    assert (tmp_path / "report.md").read_text().startswith("# Reproduction of the seed paper")


def test_export_mjcf(tmp_path):
    p = tmp_path / "robot.xml"
    ok("export-mjcf", str(p))
    assert p.read_text().lstrip().startswith("<mujoco")


def test_animate_png(tmp_path):
    p = tmp_path / "frame.png"
    ok("animate", str(p), "--renderer", "matplotlib")
    assert p.stat().st_size > 1000


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", "from schoenflies.cli import main; main()", *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (("params", "validate", "/nonexistent/robot.toml"), "cannot read robot file"),
        (("simulate", "--kp", "-5"), "kp"),
        (("ik", "--z", "-5000"), "unreachable for limb"),
        (("simulate", "--robot", "INCOMPLETE"), "missing key"),
        (("simulate", "--robot", "NEGATIVE"), "parameter `geometry.b` = -0.3: must be positive"),
        (("simulate", "--plant", "simscape"), "plant"),
        (("simulate", "--ki", "10"), "--ki applies to --controller pidct"),
        (("simulate", "--sensor-delay", "-1"), "sensor_delay"),
        (("animate", "x.gif", "--fps", "inf"), "fps"),
    ],
)
def test_user_errors_are_one_line(args, text, tmp_path, robot):
    if args[-1] == "INCOMPLETE":
        bad = tmp_path / "bad.toml"
        bad.write_text("[geometry]\nb = -1\n")
        args = (*args[:-1], str(bad))
    elif args[-1] == "NEGATIVE":
        bad = tmp_path / "neg.toml"
        robot.replace().to_toml(bad)
        bad.write_text(bad.read_text().replace("b = 0.3  #", "b = -0.3  #"))
        args = (*args[:-1], str(bad))
    r = _cli(*args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("error: ") and text in lines[0]
    assert "Traceback" not in r.stderr


def test_bad_output_path_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = _cli("reproduce", "--out", str(blocker / "sub"), "--maxiter", "1", "--popsize", "2")
    assert r.returncode == 2 and "cannot create output directory" in r.stderr
    assert len([ln for ln in r.stderr.splitlines() if ln.strip()]) == 1
