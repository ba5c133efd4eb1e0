"""Tuning for the robot's drive (schoenflies.tuning), controller files, the held max rate."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

import schoenflies as sf
from schoenflies import tuning
from schoenflies.errors import ParameterError, TuningError


@pytest.fixture(scope="module")
def robot() -> sf.Robot:
    return sf.Robot.prototype()


@pytest.fixture(scope="module")
def cycle(robot: sf.Robot) -> sf.CartesianTrajectory:
    return sf.pick_and_place_cycle(cpm=120, robot=robot)


# ---- controller files ------------------------------------------------------------------------

CONTROLLERS = [
    sf.ComputedTorque(kp=123456.78901234, kd=601.25, lam=0.3, model="rigid", friction="params"),
    sf.PIDComputedTorque(kp=4e4, kd=300.0, ki=1.5e5, integral_limit=math.inf),
    sf.PIDComputedTorque(ki=20.0, integral_limit=0.05, friction="none"),
    sf.PD(kp=40.0, kd=2.0),
    sf.PDGravity(kp=3.0, kd=0.5, friction="paper", lam=0.2),
    sf.PDFeedforward(kp=3.0, kd=0.5, model="rigid"),
]


@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=lambda c: c.law)
def test_controller_file_round_trip(ctrl: sf.Controller, tmp_path: Path) -> None:
    path = tmp_path / "controller.toml"
    text = ctrl.to_toml(path, torque_limits=[80, 70, 60, math.inf], payload=0.7, comment="a\nb")
    assert path.read_text() == text and text.startswith("# a\n# b\n")
    back = sf.Controller.from_toml(path)
    assert type(back) is type(ctrl) and back == ctrl
    assert back.gains() == ctrl.gains()  # bit for bit (repr of the floats)
    opts = back.file_options
    np.testing.assert_array_equal(opts["torque_limits"], [80, 70, 60, math.inf])
    assert opts["payload"] == 0.7 and "control_rate" not in opts
    # Written again from the loaded controller: the same file.
    assert back.to_toml(comment="a\nb") == text
    # build() takes the file's limits and payload as its defaults.
    built = back.build(sf.Robot.prototype())
    ref = ctrl.build(sf.Robot.prototype(), torque_limits=[80, 70, 60, math.inf], payload=0.7)
    r = sf.Robot.prototype()
    home = r.home
    th = r.inverse_kinematics(home)
    state = (th + 0.01, np.full(4, 0.3), th, np.zeros(4), np.full(4, 5.0))
    pose = r.forward_kinematics(th + 0.01)
    tau = built.torque(*state, pose=pose, pose_d=home)
    np.testing.assert_array_equal(tau, ref.torque(*state, pose=pose, pose_d=home))
    assert np.max(np.abs(tau)) > 0.1


def test_controller_file_errors(tmp_path: Path) -> None:
    p = tmp_path / "c.toml"
    cases = {
        "kp = 1.0\n": ("law", "`law` is missing"),
        'law = "pid"\n': ("law", "expected one of"),
        'law = "pd"\nkp = 1.0\n': ("kd", "`kd` missing"),
        'law = "pd"\nkp = 1.0\nkd = 1.0\nlam = 0.5\n': ("lam", "not a key of a pd"),
        'law = "computed_torque"\nki = 1.0\n': ("ki", "not a key"),
        'law = "computed_torque"\nkp = -1.0\n': ("kp", "must be >= 0"),
        'law = "computed_torque"\ntorque_limits = [1, 2]\n': ("torque_limits", "4 values"),
        'law = "computed_torque"\npayload = -1\n': ("payload", ">= 0"),
        'law = "computed_torque"\ncontrol_rate = 0\n': ("control_rate", "> 0"),
    }
    for text, (key, words) in cases.items():
        p.write_text(text)
        with pytest.raises(ParameterError, match=words) as e:
            sf.Controller.from_toml(p)
        assert e.value.key == key and str(p) in str(e.value), text
    p.write_text('law = "pd"\nkp = 1.0\nkd = 1.0\n')
    with pytest.raises(ParameterError, match="is a PD, not a ComputedTorque"):
        sf.ComputedTorque.from_toml(p)
    assert isinstance(sf.PD.from_toml(p), sf.PD)


def test_controller_file_is_not_written_through_a_link(tmp_path: Path) -> None:
    target = tmp_path / "elsewhere.toml"
    target.write_text("keep")
    link = tmp_path / "controller.toml"
    os.symlink(target, link)
    with pytest.raises(ParameterError, match="symbolic link"):
        sf.ComputedTorque().to_toml(link)
    assert target.read_text() == "keep"


# ---- the search box ------------------------------------------------------------------------


def test_search_box_comes_from_the_drive(robot: sf.Robot) -> None:
    d = tuning.drive_model(robot, "robot")
    assert (d.control_rate, d.encoder_counts, d.velocity_cutoff) == (4000.0, 2**17, 400.0)
    box = tuning.search_box(robot, "computed_torque", d, phase_budget=0.35)
    # Independent: the drive's lag at w_max (dead time + first-order filter) is the budget.
    tau = (d.sensor_delay + d.computation_delay + 0.5) / d.control_rate
    lag = box.w_max * tau + math.atan(box.w_max / (2 * math.pi * 400.0))
    assert box.why == "phase" and lag == pytest.approx(0.35, rel=1e-9)
    assert box.w_min == pytest.approx(box.w_max / 40)
    # The noise floor: one count through the filter times kd_max is noise_share of 80 N m.
    q = 2 * math.pi / 2**17
    vq = q * 4000.0 * (1 - math.exp(-2 * math.pi * 400 / 4000))
    m = robot.dynamics_terms(robot.inverse_kinematics(robot.home), np.zeros(4)).M
    assert box.kd_max * float(np.max(np.diag(m))) * vq == pytest.approx(0.1 * 80.0, rel=1e-9)
    for x in ([math.log(box.w_max), 1.0], [math.log(box.w_min), 0.0]):
        g = box.gains(x)
        assert g["kd"] <= box.kd_max * (1 + 1e-12) or g["kd"] <= 2 * 0.5 * box.w_max * 1.0001
        w = math.sqrt(g["kp"])
        assert 0.5 - 1e-12 <= g["kd"] / (2 * w) <= 3.0 + 1e-12
    # No delay, exact sensors: a wider box; a slower loop rate: a narrower one.
    ideal = tuning.search_box(robot, "computed_torque", tuning.drive_model(robot, "ideal"))
    slow = tuning.search_box(
        robot, "computed_torque", tuning.drive_model(robot, {"control_rate": 1000.0})
    )
    assert ideal.w_max > 4 * box.w_max and slow.w_max < box.w_max
    assert ideal.kd_max == math.inf
    # The PD laws: the same bandwidth on torque gains (times the mean joint inertia).
    pd = tuning.search_box(robot, "pd", d)
    kp_ct = box.gains([0.0, 0.5])["kp"]
    assert pd.gains([0.0, 0.5])["kp"] == pytest.approx(kp_ct * float(np.mean(np.diag(m))))
    # PID: ki = kp w_i with w_i <= w/2, within half the Routh-Hurwitz bound kp kd.
    pid = tuning.search_box(robot, "pid_computed_torque", d)
    g = pid.gains([math.log(pid.w_max), 0.0, pid.ri_max])
    assert g["ki"] <= 0.5 * g["kp"] * g["kd"] * (1 + 1e-12)


def test_drive_entries_are_checked(robot: sf.Robot) -> None:
    for drive, key in (
        ("fast", "drive"),
        ({"bogus": 1}, "drive.bogus"),
        ({"control_rate": -1.0}, "drive.control_rate"),
        ({"encoder_counts": 1}, "drive.encoder_counts"),
        ({"velocity_estimator": "kalman"}, "drive.velocity_estimator"),
        ({"velocity_cutoff": None}, "drive.velocity_cutoff"),
        ({"torque_noise": -0.1}, "drive.torque_noise"),
    ):
        with pytest.raises(ParameterError) as e:
            tuning.drive_model(robot, drive)
        assert e.value.key == key, drive


# ---- tune: bad input -----------------------------------------------------------------------


def test_tune_refuses_bad_input(
    robot: sf.Robot, cycle: sf.CartesianTrajectory, monkeypatch: pytest.MonkeyPatch
) -> None:
    bad = [
        ({"law": "pid"}, "law"),
        ({"payloads": []}, "payloads"),
        ({"payloads": [0.0, -1.0]}, "payloads"),
        ({"payloads": "1.0"}, "payloads"),
        ({"seeds": ()}, "seeds"),
        ({"seeds": (0, 0)}, "seeds"),
        ({"seeds": (-1,)}, "seeds"),
        ({"torque_reserve": 1.0}, "torque_reserve"),
        ({"torque_reserve": -0.1}, "torque_reserve"),
        ({"torque_reserve": math.nan}, "torque_reserve"),
        ({"max_spectral_radius": 1.5}, "max_spectral_radius"),
        ({"max_spectral_radius": 0.0}, "max_spectral_radius"),
        ({"rms_feedback_budget": 0.0}, "rms_feedback_budget"),
        ({"drive": "fast"}, "drive"),
        ({"controller": sf.PD(kp=1, kd=1)}, "controller"),
        ({"cycles": 1}, "cycles"),
        ({"maxiter": 0}, "maxiter"),
        ({"zeta": (2.0, 1.0)}, "zeta"),
        ({"progress": 3}, "progress"),
    ]
    for kw, key in bad:
        with pytest.raises(ParameterError) as e:
            sf.tune(robot, cycle, **kw)
        assert e.value.key == key, kw
    with pytest.raises(ParameterError) as e:
        sf.tune("prototype")  # type: ignore[arg-type]
    assert e.value.key == "robot"
    with pytest.raises(ParameterError) as e:
        sf.tune(robot, cycle.pose)  # type: ignore[arg-type]
    assert e.value.key == "trajectory"
    # A registered law without gains to tune is refused by name (the registry as the core
    # would list such a law).
    laws = dict(sf._core.control_laws())
    laws["feedforward_only"] = ("tau_id(reference)", [("lam", "N m", None)])
    monkeypatch.setattr(tuning._core, "control_laws", lambda: laws)
    with pytest.raises(ParameterError, match=r"feedforward_only.*no kp, kd gains") as e:
        sf.tune(robot, cycle, "feedforward_only")
    assert e.value.key == "law"


# ---- tune: a cheap but real run ------------------------------------------------------------


@pytest.fixture(scope="module")
def tuned(robot: sf.Robot, cycle: sf.CartesianTrajectory) -> tuning.TuningResult:
    return sf.tune(robot, cycle, payloads=(0.0, 1.0), seeds=(0, 1), maxiter=2, popsize=3)


def test_tune_returns_a_stable_controller_within_its_constraints(
    tuned: tuning.TuningResult, robot: sf.Robot, cycle: sf.CartesianTrajectory
) -> None:
    ctrl = tuned.controller
    assert isinstance(ctrl, sf.ComputedTorque) and ctrl.model == "lumped"
    d = tuned.drive
    assert d.encoder_counts == 2**17 and d.computation_delay == 1
    # Gains inside the drive's box.
    w = math.sqrt(ctrl.kp)
    assert tuned.box.w_min * (1 - 1e-9) <= w <= tuned.box.w_max * (1 + 1e-9)
    assert ctrl.kd <= tuned.box.kd_max * (1 + 1e-9)
    # The certificate, recomputed independently at every payload of the range.
    opts = {k: v for k, v in d.simulate_options().items() if "noise" not in k}
    for p in tuned.payloads:
        s = sf.stability(robot, cycle, ctrl, plant_payload=p, **opts)
        assert s.stable and s.spectral_radius < tuned.constraints["max_spectral_radius"]
        if p == 1.0:
            assert s.spectral_radius == pytest.approx(tuned.stability.spectral_radius, rel=1e-9)
    # The table's steady state, against separate simulations of the same runs.
    assert len(tuned.rows) == 4
    allowed = 0.9 * 80.0
    for row in tuned.rows:
        res = sf.simulate(
            robot,
            cycle,
            ctrl,
            cycles=tuned.cycles,
            plant_payload=row["payload_kg"],
            seed=row["seed"],
            **d.simulate_options(),
        ).cycle(-1)
        m = res.metrics
        assert row["peak_position_error_mm"] == pytest.approx(
            float(np.max(m["peak_position_error_mm"])), rel=1e-12
        )
        assert row["peak_orientation_error_deg"] == pytest.approx(
            m["peak_orientation_error_deg"], rel=1e-12
        )
        assert int(np.sum(res.saturation)) == row["saturated_samples"] == 0
        assert float(np.max(np.abs(res.tau))) <= allowed
        assert 0.0 < row["rms_feedback_tau_Nm"] < row["rms_tau_Nm"]
    # The front: non-dominated, every entry feasible; the tuned controller is no worse than
    # the paper's gains on this drive (by far).
    assert tuned.front and all(f["objective_mm"] < tuning.PENALTY for f in tuned.front)
    paper = sf.simulate(
        robot, cycle, sf.ComputedTorque(), cycles=tuned.cycles, **d.simulate_options()
    )
    assert tuned.worst("peak_position_error_mm") < float(
        np.max(paper.cycle(-1).metrics["peak_position_error_mm"])
    )
    # The controller file reads back as the same controller.
    assert "spectral radius" in tuned.summary()


def test_tuned_controller_file_round_trip(tuned: tuning.TuningResult, tmp_path: Path) -> None:
    text = tuned.to_toml(tmp_path / "controller.toml")
    assert "# schoenflies tune" in text and "control_rate = 4000.0" in text
    back = sf.Controller.from_toml(tmp_path / "controller.toml")
    assert back == tuned.controller
    assert back.file_options["payload"] == 1.0


def test_tune_raises_when_no_candidate_meets_the_constraints(
    robot: sf.Robot, cycle: sf.CartesianTrajectory
) -> None:
    # 0.5 % of 80 N m is below the gravity load: no candidate can meet the reserve.
    with pytest.raises(TuningError, match=r"peak \|tau\|") as e:
        sf.tune(
            robot, cycle, payloads=(1.0,), seeds=(0,), maxiter=1, popsize=2, torque_reserve=0.995
        )
    assert e.value.key == "torque_reserve"


def test_tune_every_law_with_gains(robot: sf.Robot, cycle: sf.CartesianTrajectory) -> None:
    for law in ("pid_computed_torque", "pd_feedforward"):
        res = sf.tune(robot, cycle, law, payloads=(1.0,), seeds=(0,), maxiter=1, popsize=2)
        assert res.controller.law == law
        assert res.stability.spectral_radius < 0.9
        if law == "pid_computed_torque":
            c = res.controller
            assert 0.0 <= c.ki <= 0.5 * c.kp * c.kd


# ---- the rate the loop holds ----------------------------------------------------------------


def test_held_rate_is_held_by_an_independent_run(robot: sf.Robot) -> None:
    ctrl = sf.ComputedTorque(kp=1.2e5, kd=500.0, lam=0.0, model="rigid", friction="params")
    held = sf.held_rate(robot, (0.5, 0.5), controller=ctrl, rtol=0.02)
    assert 0.0 < held.cpm <= held.cpm_upper_bound
    assert held.saturated_samples == 0 and held.limited_by in (
        "saturation",
        "accuracy",
        "stability",
    )
    assert held.torque_reserve == pytest.approx(1.0 - float(np.max(held.peak_torque_ratio)))
    assert 0.0 < held.feedforward_share < 1.0 - held.torque_reserve + 1e-9 + 0.5
    # Independent: the cycle at that rate, run long (twice the check's cycles), steady state.
    cyc = sf.pick_and_place_cycle(cpm=held.cpm, robot=robot)
    res = sf.simulate(
        robot, cyc, ctrl, cycles=2 * held.cycles, **held.drive.simulate_options()
    ).cycle(-1)
    m = res.metrics
    assert int(np.sum(res.saturation)) == 0
    assert float(np.max(m["peak_position_error_mm"])) <= 0.5
    assert m["peak_orientation_error_deg"] <= 0.5
    # Above it (by the bisection's tolerance and more), the check fails.
    assert any(not ok and c > held.cpm for c, ok, _ in held.checks)
    with pytest.raises(ParameterError) as e:
        sf.held_rate(robot, (0.5,), controller=ctrl)
    assert e.value.key == "accuracy"
    with pytest.raises(ParameterError) as e:
        sf.held_rate(robot, (0.5, -1.0), controller=ctrl)
    assert e.value.key == "accuracy[1]"


# ---- the command line ----------------------------------------------------------------------


def test_cli_tune_writes_a_controller_file(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from schoenflies.cli import app

    out = tmp_path / "tuned"
    r = CliRunner().invoke(
        app,
        [
            "tune",
            "--out",
            str(out),
            "--payload",
            "1",
            "--noise-seed",
            "0",
            "--maxiter",
            "1",
            "--popsize",
            "2",
        ],
    )
    assert r.exit_code == 0, r.output
    assert "spectral radius" in r.stdout and "wrote controller.toml" in r.stdout
    ctrl = sf.Controller.from_toml(out / "controller.toml")
    doc = __import__("json").loads((out / "tuning.json").read_text())
    assert doc["gains"] == ctrl.gains() and doc["spectral_radius"] < 0.9
    assert (out / "tuning.csv").read_text().startswith("payload_kg,seed,")
    # Bad input: one line, exit status 2, nothing written.
    bad = tmp_path / "bad"
    r = CliRunner().invoke(app, ["tune", "--out", str(bad), "--torque-reserve", "1.5"])
    assert isinstance(r.exception, ParameterError) and r.exception.key == "torque_reserve"
    assert not (bad / "controller.toml").exists()


def test_nondominated_is_the_brute_force_front() -> None:
    from schoenflies._pareto import nondominated

    rng = np.random.default_rng(7)
    for k in (1, 2, 3):
        f = rng.integers(0, 6, size=(60, k)).astype(float)  # ties on purpose
        want = [
            i
            for i in range(len(f))
            if not any((f[j] <= f[i]).all() and (f[j] < f[i]).any() for j in range(len(f)))
        ]
        assert nondominated(f).tolist() == want


def test_tune_reports_progress_and_stops_on_ctrl_c(
    robot: sf.Robot, cycle: sf.CartesianTrajectory
) -> None:
    import signal
    import threading

    seen: list[tuple[int, int]] = []
    sf.tune(
        robot,
        cycle,
        payloads=(1.0,),
        seeds=(0,),
        maxiter=1,
        popsize=2,
        progress=lambda k, n: seen.append((k, n)),
    )
    assert seen and all(0 < k <= n for k, n in seen)
    assert [k for k, _ in seen] == sorted(k for k, _ in seen)
    # A search of minutes, interrupted 0.5 s in, raises KeyboardInterrupt (the batches stop
    # within about 50 ms of it).
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sf.tune(robot, cycle, maxiter=50, popsize=10)
    finally:
        timer.cancel()
