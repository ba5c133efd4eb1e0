"""The reproduce pipeline: every file is written, and the numbers of report.md and
summary.json are those of the result objects."""

from __future__ import annotations

import json

import numpy as np
import pytest

import schoenflies as sf
from schoenflies.report import PAPER, render_report, reproduce


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    return out, reproduce(out, maxiter=2, popsize=3, steady_cycles=6)


def test_files(run):
    out, res = run
    names = {p.name for p in res.files}
    for stem in (
        "fig5_trajectory",
        "fig7_joint_errors_torques_paper_gains",
        "fig7_joint_errors_torques_optimized",
        "fig8_rate_errors_paper_gains",
        "fig9_pose_errors_optimized",
        "workspace",
        "optimization",
    ):
        for ext in ("png", "svg"):
            assert f"{stem}.{ext}" in names
            assert (out / f"{stem}.{ext}").stat().st_size > 5000
    assert (out / "fig5_trajectory.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "workspace.svg").read_text().lstrip().startswith("<?xml")
    for name in ("report.md", "summary.json", "timeseries_paper_gains.csv"):
        assert name in names


def test_json_numbers_are_the_result_objects(run):
    out, res = run
    s = json.loads((out / "summary.json").read_text())
    m = res.paper_gains.metrics
    assert s["paper_gains"]["peak_tau_Nm"] == pytest.approx(m["peak_tau_Nm"].tolist(), rel=1e-15)
    assert s["paper_gains"]["iae_rad_s"] == m["iae_rad_s"]
    assert (
        s["optimized_gains"]["peak_orientation_error_deg"]
        == (res.optimized.metrics["peak_orientation_error_deg"])
    )
    assert s["optimization"]["kp"] == res.optimization.kp
    assert s["optimization"]["nsim"] == res.optimization.nsim
    assert s["paper"] == json.loads(json.dumps(PAPER))
    # The paper-gains run really used the paper's gains.
    c = res.paper_gains.options["controller"]
    assert (c.kp, c.kd, c.lam) == (955.0, 1000.0, 0.5)


def test_report_is_rendered_from_the_json(run):
    out, _ = run
    s = json.loads((out / "summary.json").read_text())
    text = (out / "report.md").read_text()
    assert text == render_report(s)
    pg = s["paper_gains"]
    assert f"| {pg['peak_tau_Nm'][1]:.2f} |" in text
    assert f"{pg['position_error_at_peak_mm'][2]:.4f}" in text
    assert f"{s['optimized_gains']['peak_orientation_error_deg']:.4f}" in text
    assert "| -0.491 |" in text and "~48" in text


def test_csv_round_trip(run):
    out, res = run
    data = np.genfromtxt(out / "timeseries_paper_gains.csv", delimiter=",", names=True)
    assert data.shape[0] == res.paper_gains.t.shape[0]


def test_bad_output_directory(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(sf.ParameterError, match="cannot create output directory"):
        reproduce(blocker / "sub", maxiter=1, popsize=2)


def test_steady_state_section_is_the_result_objects(run):
    out, res = run
    s = json.loads((out / "summary.json").read_text())
    ss = s["steady_state"]
    assert ss["max_cycles"] == 6 and set(res.steady) == set(ss["runs"])
    for name, r in ss["runs"].items():
        long = res.steady[name]
        assert long.n_cycles == 6
        assert (
            r["last_cycle"]["peak_orientation_error_deg"]
            == (long.cycle(-1).metrics["peak_orientation_error_deg"])
        )
        assert r["single_cycle"]["iae_rad_s"] == long.cycle(0).metrics["iae_rad_s"]
    # One cycle from rest hides the growth: the paper's gains' error in cycle 6 is larger.
    paper = ss["runs"]["paper's gains"]
    assert (
        paper["last_cycle"]["peak_orientation_error_deg"]
        > 2.0 * paper["single_cycle"]["peak_orientation_error_deg"]
    )
    # The multi-cycle optimum was scored on the last of its cycles.
    assert res.steady_optimization.cycles == ss["optimized_on_cycles"]
    text = (out / "report.md").read_text()
    assert "## Periodic steady state: what one cycle from rest hides" in text
    pid = next(r for n, r in ss["runs"].items() if n.startswith("PID"))
    six = pid["sixth_cycle"]["peak_orientation_error_deg"]
    assert f"{six:.3f} deg against" in text
    assert (out / "steady_state.png").stat().st_size > 5000


def test_drive_section_is_the_result_objects(run):
    """Issue 22: the paper's gains, the one-cycle optimum and the tuned controller on the
    robot's drive; the held max rate is the max-rate section's headline."""
    out, res = run
    s = json.loads((out / "summary.json").read_text())
    dv = s["drive"]
    assert dv["drive"]["encoder_counts"] == 2**17 and dv["drive"]["computation_delay_periods"] == 1
    names = list(dv["controllers"])
    assert names == ["paper's gains", "one-cycle optimum (Eq. 26)", "tuned on the drive"]
    assert dv["controllers"]["one-cycle optimum (Eq. 26)"]["gains"]["kp"] == res.optimization.kp
    tuned = dv["controllers"]["tuned on the drive"]
    assert tuned["spectral_radius"] < 0.9 and sum(tuned["steady_state"]["saturation_counts"]) == 0
    # The tuned loop beats the paper's gains on the drive in the steady state.
    paper = dv["controllers"]["paper's gains"]
    assert max(tuned["steady_state"]["peak_position_error_mm"]) < max(
        paper["steady_state"]["peak_position_error_mm"]
    )
    # The controller file in the report reads back as the tuned gains.
    assert (
        sf.Controller.from_toml(_write(out / "c.toml", dv["tuning"]["controller_toml"])).gains()
        == tuned["gains"]
    )
    held = s["max_rate_1kg"]["held"]
    assert held["saturated_samples"] == 0 and held["cpm"] <= held["cpm_upper_bound_feedforward"]
    assert held["controller"] == {"law": "computed_torque", **tuned["gains"]}
    text = (out / "report.md").read_text()
    assert "## On the robot's drive" in text
    assert f"**{held['cpm']:.1f} cycles/min held in closed loop**" in text
    assert f"{tuned['spectral_radius']:.3f}" in text
    assert (out / "drive_steady_state.png").stat().st_size > 5000


def _write(path, text):
    path.write_text(text)
    return path


def test_pick_and_place_section_is_the_result_objects(run):
    """Issue 23: the part picked and placed every cycle; five controllers at 120 cycles/min
    and at the held rate, in report.md as in summary.json; the figure written."""
    out, _res = run
    s = json.loads((out / "summary.json").read_text())
    pp = s["pick_and_place"]
    rates = list(pp["rates"].values())
    assert rates[0]["cpm"] == 120.0 and len(rates) == 2
    assert rates[1]["cpm"] == s["max_rate_1kg"]["held"]["cpm"]
    text = (out / "report.md").read_text()
    assert "## Pick and place: the part picked and released each cycle" in text
    for rate in rates:
        rows = rate["rows"]
        told = rows["computed torque, told the schedule"]
        nominal = rows["computed torque, nominal model"]
        act = rows["adaptive computed torque (payload, gripper signal)"]
        # Told the schedule beats the nominal model; the adaptive law without being told the
        # mass beats it too and has its estimate recorded.
        assert told["peak_position_error_mm"] < nominal["peak_position_error_mm"]
        assert act["peak_position_error_mm"] < nominal["peak_position_error_mm"]
        assert 0.5 < act["estimate_kg"] < 1.5
        assert (
            f"| computed torque, told the schedule | {told['peak_position_error_mm']:.4g} |" in text
        )
    for ext in ("png", "svg"):
        assert (out / f"payload_steady_state.{ext}").stat().st_size > 5000
