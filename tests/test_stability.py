"""sf.stability: the Floquet multipliers of the periodic closed loop against linear theory
(perfect model, continuous time: exp(p D)) and against long simulations (the per-cycle decay
or growth of a perturbation of the orbit), the loop state's parts, and bad input."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

import schoenflies as sf
from schoenflies import ComputedTorque, PIDComputedTorque

#: Exact sensors, ideal actuator: given explicitly (the default drive may become the robot's).
IDEAL: dict = dict(
    encoder_counts=None,
    velocity_estimator="exact",
    sensor_delay=0,
    angle_noise=0.0,
    delay=0,
    torque_noise=0.0,
    torque_limits=np.inf,
)
if "drive" in inspect.signature(sf.simulate).parameters:
    IDEAL["drive"] = "ideal"


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(robot=robot)


def slow_pole(kp: float, kd: float) -> complex:
    """The root of s^2 + kd s + kp with the largest real part."""
    return complex(max(np.roots([1.0, kd, kp]), key=lambda p: p.real))


@pytest.mark.parametrize(
    "kp, kd",
    [(955.0, 1000.0), (100.0, 25.0), (100.0, 4.0), (1e4, 200.0)],
    ids=["paper", "real-pair", "complex-pair", "well-damped"],
)
def test_a_perfect_model_in_continuous_time_has_multipliers_exp_p_d(robot, cycle, kp, kd):
    ctrl = ComputedTorque(kp=kp, kd=kd, lam=0.0, model="rigid", friction="params")
    res = sf.stability(
        robot, cycle, ctrl, plant="rigid", plant_friction="params", control_rate=None, **IDEAL
    )
    p = slow_pole(kp, kd)
    want = math.exp(p.real * cycle.duration)
    assert res.state_names[:2] == ("plant.x [m]", "plant.y [m]") and len(res.state_names) == 8
    if want < 1e-6:
        # kp = 1e4, kd = 200: a double pole at -100 1/s, exp(-50) = 2e-22 per cycle, below
        # what finite differences resolve: the certificate says "settled in one cycle".
        assert res.spectral_radius < 1e-6 and res.settle_cycles() == 1
        return
    assert res.spectral_radius == pytest.approx(want, rel=0.01)
    assert res.stable and res.settle_cycles(0.01) == math.ceil(math.log(0.01) / math.log(want))
    # Four joints, the slow multiplier four times (a complex pair: eight).
    k = 4 if p.imag == 0 else 8
    np.testing.assert_allclose(np.abs(res.multipliers[:k]), want, rtol=0.01)
    if p.imag:
        # exp(p D) = |.| exp(i Im(p) D): the angle mod 2 pi.
        ang = np.angle(res.multipliers[:k])
        want_ang = math.remainder(p.imag * cycle.duration, 2 * math.pi)
        assert np.all(np.abs(np.abs(ang) - abs(want_ang)) < 0.01), (ang, want_ang)
    assert np.all(np.diff(np.abs(res.multipliers)) <= 1e-15), "sorted by modulus, largest first"
    assert "stable" in res.summary() and "per cycle" in res.summary()


def _decay_rate(res, sim, first: int, last: int) -> float:
    """Per-cycle ratio of the deviation of a long run's cycle-start states from the orbit:
    ``(d_last / d_first)^(1 / (last - first))``, d the largest deviation in natural units."""
    n = res.steps
    x = np.hstack([sim.pose[::n], sim.pose_dot[::n]])
    d = np.max(np.abs((x - res.orbit[:8]) / res.scales[:8]), axis=1)
    return float((d[last] / d[first]) ** (1.0 / (last - first)))


def test_the_lumped_model_sampled_agrees_with_a_long_simulation(robot, cycle):
    ctrl = ComputedTorque()  # the paper's: lumped model, 955 / 1000 / 0.5, at 4 kHz
    res = sf.stability(robot, cycle, ctrl, **IDEAL)
    assert res.stable and 0.3 < res.spectral_radius < 1.0
    sim = sf.simulate(robot, cycle, ctrl, cycles=20, initial_offset=[1e-3, 0, 0, 0], **IDEAL)
    got = _decay_rate(res, sim, 3, 15)
    assert got == pytest.approx(res.spectral_radius, rel=0.05), (got, res.summary())


def test_a_pid_that_passes_the_routh_hurwitz_guard_is_reported_unstable(robot, cycle):
    ctrl = PIDComputedTorque(kp=1e4, kd=200.0, lam=0.0, ki=1e5)
    res = sf.stability(robot, cycle, ctrl, **IDEAL)
    assert not res.stable and res.spectral_radius > 1.0
    assert res.settle_cycles() == math.inf and "UNSTABLE" in res.summary()
    assert sum(name.startswith("law.integral_e_") for name in res.state_names) == 4
    assert res.state_names[8] == "law.integral_e_1 [rad s]"
    # The growth of a long run away from the (unstable) orbit, per cycle.
    sim = sf.simulate(robot, cycle, ctrl, cycles=25, max_error=3.0, **IDEAL)
    got = _decay_rate(res, sim, 8, 20)
    assert got == pytest.approx(res.spectral_radius, rel=0.05), (got, res.summary())


def test_delays_and_a_filter_are_state_and_agree_with_a_long_simulation(robot, cycle):
    ctrl = ComputedTorque()
    kw = IDEAL | dict(velocity_estimator="filtered", velocity_cutoff=400.0, sensor_delay=1, delay=1)
    res = sf.stability(robot, cycle, ctrl, **kw)
    names = res.state_names
    assert len(names) == 8 + 8 + 8 + 4
    for name in (
        "sensor.theta_prev_1 [rad]",
        "sensor.theta_dot_filtered_4 [rad/s]",
        "sensor.delay1.theta_2 [rad]",
        "sensor.delay1.theta_dot_3 [rad/s]",
        "actuator.delay1.tau_1 [N m]",
    ):
        assert name in names
    plain = sf.stability(robot, cycle, ctrl, **IDEAL)
    assert res.spectral_radius != plain.spectral_radius
    sim = sf.simulate(robot, cycle, ctrl, cycles=20, initial_offset=[1e-3, 0, 0, 0], **kw)
    got = _decay_rate(res, sim, 3, 15)
    assert got == pytest.approx(res.spectral_radius, rel=0.05), (got, res.summary())


def test_noise_and_quantisation_are_turned_off_and_said(robot, cycle):
    noisy = IDEAL | dict(encoder_counts=2**17, torque_noise=0.05, angle_noise=1e-5)
    res = sf.stability(robot, cycle, ComputedTorque(), **noisy)
    assert set(res.noise_off) == {"encoder_counts", "torque_noise", "angle_noise"}
    assert "noise off" in res.summary()
    plain = sf.stability(robot, cycle, ComputedTorque(), **IDEAL)
    assert res.spectral_radius == plain.spectral_radius and plain.noise_off == ()


class PythonPD(sf.Controller):
    def torque(self, t, theta, theta_dot, reference):
        return -10.0 * (theta - reference.theta)


def test_bad_input_is_named(robot, cycle):
    # Not closed: the first 0.4 s of the cycle ends elsewhere.
    k = int(0.8 * len(cycle.t))
    part = sf.CartesianTrajectory(
        cycle.t[:k], cycle.pose[:k], cycle.pose_dot[:k], cycle.pose_ddot[:k]
    )
    with pytest.raises(sf.ParameterError) as ei:
        sf.stability(robot, part, **IDEAL)
    assert ei.value.key == "trajectory" and "not closed" in str(ei.value)
    for kw, key in (
        (dict(cycles=3), "cycles"),
        (dict(plant="mujoco"), "plant"),
        (dict(frobnicate=1), "frobnicate"),
        (dict(control_rate=3001.0), "control_rate"),
        (dict(velocity_estimator="fast"), "velocity_estimator"),
    ):
        with pytest.raises(sf.ParameterError) as ei:
            sf.stability(robot, cycle, **(IDEAL | kw))
        assert ei.value.key == key, (kw, ei.value)
    with pytest.raises(sf.ParameterError) as ei:
        sf.stability(robot, cycle, PythonPD(), **IDEAL)
    assert ei.value.key == "controller" and "Python" in str(ei.value)
    with pytest.raises(sf.ParameterError, match=r"ki < kp kd.*necessary, not sufficient"):
        sf.stability(robot, cycle, PIDComputedTorque(kp=1.0, kd=1.0, ki=2.0))
    # No periodic orbit: unstable per sample (kd T = 3), the first cycle runs away.
    with pytest.raises(sf.PeriodicOrbitError) as pe:
        sf.stability(robot, cycle, ComputedTorque(kp=1e4, kd=12_000.0, lam=0.0), **IDEAL)
    e = pe.value
    assert isinstance(e, sf.SimulationDivergedError)
    assert e.growth == math.inf and 0.0 < e.time < cycle.duration and e.cycles == 1
    with pytest.raises(sf.ParameterError) as ei:
        sf.stability(robot, cycle, **IDEAL).settle_cycles(1.5)
    assert ei.value.key == "tol"


def test_progress_is_reported_and_ctrl_c_stops_it(robot, cycle):
    import os
    import signal
    import threading

    seen: list[tuple[int, int]] = []
    # 10 delayed samples (88 state values: about 180 cycle runs) under soft gains.
    soft = ComputedTorque(kp=100.0, kd=20.0)
    kw = IDEAL | dict(sensor_delay=10)
    res = sf.stability(robot, cycle, soft, progress=lambda k, n: seen.append((k, n)), **kw)
    assert seen and seen[-1] == (res.cycle_runs, res.cycle_runs)
    assert all(0 < k <= n for k, n in seen) and len(res.state_names) == 8 + 80
    # The same with 8 RK4 steps per period: seconds of work, stopped 0.3 s in.
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt) as ei:
            sf.stability(robot, cycle, soft, substeps=8, **kw)
    finally:
        timer.cancel()
    notes = getattr(ei.value, "__notes__", [])
    assert any("stability analysis interrupted" in n for n in notes), notes


def test_cli_prints_the_verdict_and_exits_by_it():
    import json

    from typer.testing import CliRunner

    from schoenflies.cli import app

    runner = CliRunner()
    ok = runner.invoke(app, ["stability"])
    assert ok.exit_code == 0, ok.output
    assert "STABLE" in ok.output and "|mu| [per cycle]" in ok.output
    bad = runner.invoke(
        app,
        [
            "stability",
            "--controller",
            "pidct",
            "--kp",
            "1e4",
            "--kd",
            "200",
            "--ki",
            "1e5",
            "--lam",
            "0",
            "--drive",
            "ideal",
            "--json",
        ],
    )
    assert bad.exit_code == 1, bad.output
    doc = json.loads(bad.stdout)  # the progress bar (on stderr) shows when it takes over 1 s
    assert doc["stable"] is False and doc["spectral_radius"] > 1.0
    assert doc["settle_cycles_1pct"] is None


@pytest.mark.parametrize(
    "args, kw",
    [
        ([], {}),
        (["--drive", "ideal"], dict(drive="ideal")),
        (["--delay", "0", "--velocity-cutoff", "300"], dict(delay=0, velocity_cutoff=300.0)),
        (["--strict"], dict(strict=True)),
    ],
    ids=["robot-drive", "ideal", "overrides", "strict"],
)
def test_cli_certifies_the_loop_sf_stability_does(robot, cycle, args, kw):
    """The command analyses sf.stability's loop with its defaults (the robot's drive) and
    only the drive options given on the command line."""
    import json

    from typer.testing import CliRunner

    from schoenflies.cli import app

    out = CliRunner().invoke(app, ["stability", "--json", *args])
    assert out.exit_code == 0, out.output
    doc = json.loads(out.stdout)
    res = sf.stability(robot, cycle, ComputedTorque(), **kw)
    assert doc["spectral_radius"] == res.spectral_radius
    assert doc["state_names"] == list(res.state_names)


def test_a_loop_near_its_delay_margin_is_set_by_the_delays_and_agrees_with_a_long_run(robot):
    """A multiplier that only the delay lines make: 500 Hz, 2 + 2 periods of sensor and
    computation delay, kd = 130 1/s (kd tau near pi / 2) and a double pole at -65 1/s that
    the plant alone would shed to 0.5 % per 0.1 s cycle. The delayed loop's spectral radius is
    ~0.6; a long run's per-cycle decay (a least-squares fit of the log of the joint-angle
    deviation from its settled cycle, cycles 8 to 24) agrees within 5 %. If the delay lines were
    not state (or their columns of J wrong), the certificate would miss this mode."""
    cyc = sf.pick_and_place_cycle(robot=robot, cpm=600.0, length=0.05, height=0.01)
    ctrl = ComputedTorque(kp=130.0**2 / 4, kd=130.0, lam=0.0, model="rigid", friction="params")
    base = dict(drive="ideal", control_rate=500.0, torque_limits=np.inf, plant_friction="params")
    delayed = base | dict(sensor_delay=2, delay=2)
    res = sf.stability(robot, cyc, ctrl, **delayed)
    plain = sf.stability(robot, cyc, ctrl, **base)
    assert len(res.state_names) == 8 + 16 + 8
    assert plain.spectral_radius < 0.05 and 0.3 < res.spectral_radius < 0.9
    cycles = 40
    sim = sf.simulate(robot, cyc, ctrl, cycles=cycles, initial_offset=[1e-3, 0, 0, 0], **delayed)
    n = res.steps
    theta = np.asarray(sim.theta)
    settled = theta[-n - 1 :]
    dev = np.array(
        [np.max(np.abs(theta[c * n : (c + 1) * n + 1] - settled)) for c in range(cycles)]
    )
    k = np.arange(8, 25)
    got = math.exp(np.polyfit(k, np.log(dev[k]), 1)[0])
    assert got == pytest.approx(res.spectral_radius, rel=0.05), (got, res.summary())


def test_a_state_beyond_the_bound_is_refused_by_its_delay_key(robot, cycle):
    # 8 + 8 * 100 values: more than the 512 the analysis takes (an n x n Jacobian, n + 1
    # cycle runs, an O(n^3) eigen-solve), refused before any run.
    seen: list[tuple[int, int]] = []
    with pytest.raises(sf.ParameterError) as ei:
        sf.stability(
            robot,
            cycle,
            ComputedTorque(),
            progress=lambda k, n: seen.append((k, n)),
            **(IDEAL | dict(sensor_delay=100)),
        )
    assert ei.value.key == "sensor_delay" and "512" in str(ei.value) and not seen
    with pytest.raises(sf.ParameterError) as ei:
        sf.stability(robot, cycle, ComputedTorque(), **(IDEAL | dict(delay=200)))
    assert ei.value.key == "delay"


def test_an_integral_without_gain_is_no_state(robot, cycle):
    # ki = 0: the integral does not reach the command (and, integrating an error that need
    # not average out over a cycle, has no periodic value): the loop is computed torque's.
    pid = sf.stability(robot, cycle, PIDComputedTorque(ki=0.0), **IDEAL)
    ct = sf.stability(robot, cycle, ComputedTorque(), **IDEAL)
    assert pid.state_names == ct.state_names and len(pid.state_names) == 8
    assert pid.spectral_radius == pytest.approx(ct.spectral_radius, rel=1e-9)


def test_batch_and_sweep_tables_carry_the_certificate_on_request(robot, cycle):
    """``simulate_batch(stability=True)`` and ``sweep(stability=True)``: each row's spectral
    radius is ``sf.stability`` of that run (the same options), the PID that passes the guard
    is not stable; without the option the columns are absent."""
    pytest.importorskip("pandas")
    ctrls = [
        ComputedTorque(kp=955.0, kd=1000.0, lam=0.5),
        PIDComputedTorque(kp=1e4, kd=200.0, lam=0.0, ki=1e5),
    ]
    batch = sf.simulate_batch(robot, cycle, controllers=ctrls, stability=True, drive="ideal")
    for row, c in zip(batch.rows, ctrls, strict=True):
        ref = sf.stability(robot, cycle, c, drive="ideal")
        assert row["spectral_radius"] == ref.spectral_radius
        assert row["stable"] == ref.stable
        assert row["settle_cycles"] == ref.settle_cycles(0.01)
    assert batch.rows[0]["stable"] and not batch.rows[1]["stable"]
    assert batch.rows[1]["spectral_radius"] > 1.0
    plain = sf.simulate_batch(robot, cycle, controllers=ctrls[:1], drive="ideal")
    assert "spectral_radius" not in plain.rows[0]
    with pytest.raises(sf.ParameterError, match="stability"):
        sf.simulate_batch(robot, cycle, controllers=ctrls[:1], stability="yes")

    pytest.importorskip("dask")
    grid = sf.sweep(robot, cycle, {"controller.kp": [300.0, 955.0]}, stability=True)
    t = grid.table
    for kp, rho in zip(t["controller.kp"], t["spectral_radius"], strict=True):
        ref = sf.stability(robot, cycle, ComputedTorque(kp=kp))
        assert rho == ref.spectral_radius
    assert t["stable"].all()
    assert "spectral_radius" not in sf.sweep(robot, cycle, {"controller.kp": [955.0]}).table


def test_runs_with_different_drives_differ_in_the_batch_table(robot, cycle):
    """Two runs with different drive dicts: the table shows each one's resolved drive."""
    batch = sf.simulate_batch(
        robot,
        cycle,
        runs=[{"drive": {"velocity_cutoff": 300.0}}, {"drive": {"velocity_cutoff": 600.0}}],
    )
    a, b = batch.rows
    assert a["drive"] == b["drive"] == "dict"
    assert (a["drive_velocity_cutoff_Hz"], b["drive_velocity_cutoff_Hz"]) == (300.0, 600.0)
    assert a["drive_control_rate_Hz"] == robot.params["drive.control_rate"]


def test_strict_evaluates_the_jacobian_at_the_orbit_and_agrees_with_the_default(robot, cycle):
    # The robot's drive (20 state values): the default's accelerated start keeps one
    # Jacobian near the orbit; strict evaluates one at the warm-up's end and one at the orbit.
    fast = sf.stability(robot, cycle, ComputedTorque())
    exact = sf.stability(robot, cycle, ComputedTorque(), strict=True)
    n = len(exact.state_names)
    assert n == 20 and exact.jacobian_at_orbit
    assert exact.cycle_runs >= 2 * n and fast.cycle_runs <= n + 12
    assert fast.spectral_radius == pytest.approx(exact.spectral_radius, abs=1e-5)
    gap = max(np.min(np.abs(exact.multipliers - z)) for z in fast.multipliers)
    assert gap <= 1e-4
    # The same orbit (both converged to 1e-8 natural units).
    assert np.max(np.abs((fast.orbit - exact.orbit) / exact.scales)) <= 1e-6
    with pytest.raises(sf.ParameterError, match="strict"):
        sf.stability(robot, cycle, ComputedTorque(), strict="yes")


def test_a_saturating_orbit_gets_its_jacobian_at_the_orbit(robot):
    # 245 cycles/min on the prototype's drive: the orbit clips some 40 samples per cycle, so
    # the map is only piecewise smooth and a Jacobian from a point 0.1 natural units away
    # was 5.7e-4 off in the spectral radius; the default now evaluates it at the orbit.
    fast_cycle = sf.pick_and_place_cycle(robot=robot, cpm=240000.0 / 980.0)
    fast = sf.stability(robot, fast_cycle, ComputedTorque())
    exact = sf.stability(robot, fast_cycle, ComputedTorque(), strict=True)
    assert np.sum(fast.saturation) > 0 and fast.jacobian_at_orbit
    assert fast.spectral_radius == pytest.approx(exact.spectral_radius, abs=1e-6)
