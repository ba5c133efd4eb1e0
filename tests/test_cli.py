"""Every CLI command end to end on the default robot (small, fast settings), and user errors
as one line on stderr with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

import schoenflies as sf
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


def test_optimize_drive():
    # --drive reaches the optimiser: the ideal drive scores as optimize_gains(drive="ideal").
    args = ("optimize", "--maxiter", "1", "--popsize", "2", "--json")
    ideal = json.loads(ok(*args, "--drive", "ideal"))
    robot = json.loads(ok(*args))
    assert (ideal["drive"], robot["drive"]) == ("ideal", "robot")
    r = sf.Robot.prototype()
    lib = sf.optimize_gains(
        r, sf.pick_and_place_cycle(cpm=120.0, robot=r), maxiter=1, popsize=2, drive="ideal"
    )
    assert ideal["objective_value"] == lib.fun and ideal["kp_per_s2"] == lib.kp
    assert ideal["objective_value"] != robot["objective_value"]
    r = runner.invoke(app, [*args, "--drive", "real"])
    assert r.exit_code != 0 and "--drive" in r.output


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
    assert "peak torque [N m]" in out and "largest position error [mm] (axis)" in out
    assert "cycle 6 of 6 back to back" in out
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["optimization"]["maxiter"] == 2
    assert s["robot"]["file"] is None and len(s["robot"]["toml_sha256"]) == 64
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("# Reproduction of the seed paper")
    # The report says along which axis the largest position error lies, against the paper.
    e = np.abs(s["paper_gains"]["position_error_at_peak_mm"])
    axis = "xyz"[int(np.argmax(e))]
    assert f"The largest position error is along {axis}**" in report
    if axis != "z":
        assert "not along z as in the paper" in report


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
        (("simulate", "--sensor-delay", "-1"), "--sensor-delay -1 control periods"),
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


def test_version_and_completion():
    from schoenflies import __version__

    assert ok("--version").strip() == f"schoenflies {__version__}"
    assert "--install-completion" in ok("--help")


def test_json_output():
    ik = json.loads(ok("ik", "--x", "50", "--json"))
    theta = ik["solutions"][0]["theta_deg"]
    assert ik["pose"]["x_mm"] == 50.0 and len(theta) == 4
    fk = json.loads(ok("fk", "--json", "--", *[str(t) for t in theta]))
    assert fk["pose"]["x_mm"] == pytest.approx(50.0, abs=1e-6)
    sim = json.loads(ok("simulate", "--rate", "1000", "--json"))
    assert len(sim["metrics"]["peak_tau_Nm"]) == 4 and sim["controller"] == "ComputedTorque"
    opt = json.loads(ok("optimize", "--maxiter", "1", "--popsize", "2", "--json"))
    assert {"kp_per_s2", "kd_per_s", "lam_Nm", "on_bound"} <= set(opt)


def test_fk_mode_and_guess(robot):
    # Angles of another working mode: refused in the robot's mode with the way out named,
    # solved with --mode (and --guess picks the assembly).
    pose = robot.home + np.array([0.02, 0.01, 0.0, 0.0])
    theta = np.degrees(robot.inverse_kinematics(pose, mode="++++"))
    r = _cli("fk", "--", *[f"{t:.9f}" for t in theta])
    assert r.returncode == 2 and "--mode" in r.stderr and "--guess" in r.stderr
    out = ok("fk", "--mode", "++++", "--guess", "20", "10", str(pose[2] * 1e3), "0", "--json",
             "--", *[f"{t:.9f}" for t in theta])  # fmt: skip
    got = json.loads(out)["pose"]
    assert got["x_mm"] == pytest.approx(20.0, abs=1e-5) and got["y_mm"] == pytest.approx(10.0)


def test_cycle_geometry_and_workspace_z(tmp_path):
    short = json.loads(
        ok("simulate", "--drive", "ideal", "--rate", "1000", "--stroke", "100", "--json")
    )
    full = json.loads(ok("simulate", "--drive", "ideal", "--rate", "1000", "--json"))
    # A third of the stroke in the same time: smaller accelerations, smaller torques.
    assert max(short["metrics"]["peak_tau_Nm"]) < max(full["metrics"]["peak_tau_Nm"])
    out = ok("workspace", "--resolution", "50", "--z", "-450", "--z", "-550")
    assert "-450" in out and "-550" in out and "-511" not in out


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (("ik", "--x", "900"), "x = 900 mm"),  # the units the user typed
        (("fk", "1", "2"), "need 4 joint angles"),
        (("simulate", "--cycles", "abc"), "--cycles"),
        (("ik", "--mode", "xx"), "--mode"),
        (("simulate", "--seed", "-1"), "seed"),
        (("optimize", "--seed", "-1", "--maxiter", "1"), "seed"),
        (("workspace", "--resolution", "0.000001"), "resolution"),
        (("nonsense",), "No such command"),
    ],
)
def test_every_bad_input_is_one_line(args, text):
    r = _cli(*args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and text in lines[0], r.stderr
    # Refused before any progress bar is drawn.
    assert "optimising" not in r.stdout


def test_robot_file_not_utf8_is_one_line(tmp_path, robot):
    p = tmp_path / "latin1.toml"
    p.write_bytes(robot.to_toml().encode() + "# caf\xe9\n".encode("latin-1"))
    r = _cli("params", "validate", str(p))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "UTF-8" in r.stderr


def test_outputs_never_follow_links_and_say_what_they_replace(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / "timeseries.csv").symlink_to(victim)
    r = _cli("simulate", "--rate", "1000", "--out", str(out))
    assert r.returncode == 2 and "symbolic link" in r.stderr, r.stderr
    assert victim.read_text() == "precious"
    (out / "timeseries.csv").unlink()
    mjcf = tmp_path / "robot.xml"
    mjcf.symlink_to(victim)
    r = _cli("export-mjcf", str(mjcf))
    assert r.returncode == 2 and "symbolic link" in r.stderr
    assert victim.read_text() == "precious"
    # A second run into the same directory says what it replaced.
    first = runner.invoke(app, ["simulate", "--rate", "1000", "--out", str(out)])
    assert first.exit_code == 0 and "replaced" not in first.output
    second = _cli("simulate", "--rate", "1000", "--out", str(out))
    assert (
        second.returncode == 0 and "replaced" in second.stderr and "timeseries.csv" in second.stderr
    )


def test_reproduce_refuses_a_link_before_any_work(tmp_path):
    victim = tmp_path / "victim.md"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").symlink_to(victim)
    r = _cli("reproduce", "--out", str(out), "--maxiter", "1", "--popsize", "2")
    assert r.returncode == 2 and "symbolic link" in r.stderr and "report.md" in r.stderr
    assert victim.read_text() == "precious" and "optimising" not in r.stdout


def test_output_dir_checks_every_component(tmp_path):
    from schoenflies import _files

    outside = tmp_path / "outside"
    outside.mkdir()
    d = _files.OutputDir(tmp_path / "out")
    (d.root / "sub").symlink_to(outside)
    with pytest.raises(sf.ParameterError, match="symbolic link"):
        d.text("sub/report.md", "x")
    with pytest.raises(sf.ParameterError, match="leaves the output directory"):
        d.text("../escape.md", "x")
    assert list(outside.iterdir()) == [] and not (tmp_path / "escape.md").exists()
    d.text("a.txt", "1")
    d.text("a.txt", "2")
    assert (d.root / "a.txt").read_text() == "2" and [p.name for p in d.replaced] == ["a.txt"]
    assert d.replaced_note() is not None and "a.txt" in d.replaced_note()
