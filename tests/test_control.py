"""Controller dataclasses, the core's law registry and the native one-step controller."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import schoenflies as sf
from schoenflies import _core
from schoenflies.control import PD, ComputedTorque, PDFeedforward, PDGravity, PIDComputedTorque

ACT = sf.AdaptiveComputedTorque


def test_defaults_are_the_papers():
    c = ComputedTorque()
    assert (c.kp, c.kd, c.lam, c.model, c.friction) == (955.0, 1000.0, 0.5, "lumped", "paper")


@pytest.mark.parametrize(
    ("make", "key"),
    [
        (lambda: ComputedTorque(kp=-1.0), "kp"),
        (lambda: ComputedTorque(kd=math.nan), "kd"),
        (lambda: ComputedTorque(lam=math.inf), "lam"),
        (lambda: ComputedTorque(kp="1"), "kp"),
        (lambda: ComputedTorque(kp=True), "kp"),
        (lambda: ComputedTorque(model="exact"), "model"),
        (lambda: ComputedTorque(friction="coulomb"), "friction"),
        (lambda: PD(kp=1.0, kd=-2.0), "kd"),
        (lambda: PDGravity(kp=1.0, kd=1.0, model="x"), "model"),
        (lambda: PDFeedforward(kp=-1.0, kd=1.0), "kp"),
        (lambda: PIDComputedTorque(ki=-1.0), "ki"),
        (lambda: PIDComputedTorque(integral_limit=math.nan), "integral_limit"),
    ],
)
def test_bad_gains_name_the_field(make, key):
    with pytest.raises(sf.ParameterError) as ei:
        make()
    assert ei.value.key == key
    assert key in str(ei.value)


def test_gain_errors_carry_the_laws_unit():
    """One finite-number check (``_checks.real``), the unit from the core's law registry."""
    with pytest.raises(sf.ParameterError, match=r"^kp = nan N m/rad must be finite$"):
        PD(kp=math.nan, kd=1.0)
    with pytest.raises(sf.ParameterError, match=r"^kp = -1.0 1/s\^2 must be >= 0$"):
        ComputedTorque(kp=-1.0)
    assert PIDComputedTorque(integral_limit=math.inf).integral_limit == math.inf


def test_a_divergent_integral_gain_is_refused_before_the_run(robot):
    # e''' + kd e'' + kp e' + ki e = 0 needs ki < kp kd (9.55e5 1/s^3 here).
    PIDComputedTorque(kp=955.0, kd=1000.0, ki=9.5e5).build(robot)
    with pytest.raises(sf.ParameterError, match="ki < kp kd") as ei:
        PIDComputedTorque(kp=955.0, kd=1000.0, ki=9.55e5).build(robot)
    assert ei.value.key == "ki" and ei.value.value == 9.55e5


def test_native_validation_names_the_value(robot):
    with pytest.raises(sf.ParameterError, match="kp") as ei:
        _core.Controller(robot._model, "pd", {"kp": -1.0, "kd": 1.0})
    assert ei.value.key == "kp"
    with pytest.raises(sf.ParameterError, match="pid_computed_torque") as ei:
        _core.Controller(robot._model, "pid", {"kp": 1.0, "kd": 1.0})
    assert ei.value.key == "law"
    with pytest.raises(sf.ParameterError, match="kd") as ei:
        _core.Controller(robot._model, "pd", {"kp": 1.0})
    assert ei.value.key == "kd"
    with pytest.raises(sf.ParameterError, match='no gain "kx"') as ei:
        _core.Controller(robot._model, "pd", {"kp": 1.0, "kd": 1.0, "kx": 2.0})
    assert ei.value.key == "kx"
    with pytest.raises(sf.ParameterError) as ei:
        _core.Controller(robot._model, "pd", {"kp": 1.0, "kd": 1.0, "ki": 2.0})
    assert ei.value.key == "ki"
    with pytest.raises(sf.ParameterError) as ei:
        _core.Controller(robot._model, "pd", {"kp": "x", "kd": 1.0})
    assert ei.value.key == "kp"
    with pytest.raises(sf.ParameterError) as ei:
        ComputedTorque().build(robot, torque_limits=[1.0, 1.0, 0.0, 1.0])
    assert ei.value.key == "torque_limits"
    assert ei.value.limb == 3
    with pytest.raises(sf.ParameterError) as ei:
        ComputedTorque().build(robot, payload=-1.0)
    assert ei.value.key == "payload"


@pytest.fixture(scope="module")
def state(robot):
    pose = robot.home + np.array([0.02, -0.01, 0.01, 0.2])
    pd = np.array([0.3, 0.1, -0.2, 0.5])
    pdd = np.array([2.0, -1.0, 3.0, 4.0])
    th, thd, thdd = robot.joint_reference(pose, pd, pdd)
    return pose, th, thd, thdd


def test_on_the_reference_every_model_law_gives_the_inverse_dynamics(robot, state):
    pose, th, thd, thdd = state
    ct = ComputedTorque().build(robot)
    ff = PDFeedforward(kp=10.0, kd=1.0, friction="paper", lam=0.5).build(robot)
    a = ct.torque(th, thd, th, thd, thdd, pose=pose)
    b = ff.torque(th, thd, th, thd, thdd, pose_d=pose)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
    # Without the pose the controller finds it by forward geometry.
    np.testing.assert_allclose(ct.torque(th, thd, th, thd, thdd), a, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ff.torque(th, thd, th, thd, thdd), a, rtol=0, atol=1e-9)
    # Static: gravity only; PD + gravity gives the same at rest on the reference.
    z = np.zeros(4)
    g = PDGravity(kp=10.0, kd=1.0).build(robot).torque(th, z, th, z, z)
    np.testing.assert_allclose(ComputedTorque(lam=0.0).build(robot).torque(th, z, th, z, z), g)
    assert np.all(np.abs(g) > 0.1)


def test_pd_law_saturation_and_counters(robot, state):
    _, th, thd, thdd = state
    c = PD(kp=100.0, kd=10.0).build(robot, torque_limits=[1.0, 50.0, 50.0, 50.0])
    e = np.array([0.02, -0.01, 0.0, 0.0])
    tau = c.torque(th + e, thd, th, thd, thdd)
    np.testing.assert_allclose(tau, [-1.0, 1.0, 0.0, 0.0], atol=1e-12)
    assert list(c.saturation_counts) == [1, 0, 0, 0]
    c.reset()
    assert list(c.saturation_counts) == [0, 0, 0, 0]
    assert c.law == "pd" and c.gains == {"kp": 100.0, "kd": 10.0}
    np.testing.assert_array_equal(c.torque_limits, [1.0, 50.0, 50.0, 50.0])


def test_torque_checks_its_inputs(robot, state):
    _, th, thd, thdd = state
    c = PD(kp=1.0, kd=1.0).build(robot)
    with pytest.raises(sf.ParameterError, match="theta_dot"):
        c.torque(th, thd[:3], th, thd, thdd)
    bad = thd.copy()
    bad[2] = np.nan
    with pytest.raises(sf.ParameterError, match="theta_dot_d"):
        c.torque(th, thd, th, bad, thdd)


def test_the_registry_lists_every_built_in_law():
    laws = _core.control_laws()
    classes = (ComputedTorque, PIDComputedTorque, PD, PDGravity, PDFeedforward, ACT)
    assert sorted(laws) == sorted(c.law for c in classes)
    summary, gains = laws["pid_computed_torque"]
    assert "ki" in summary
    assert [g[0] for g in gains] == ["kp", "kd", "ki", "integral_limit", "lam"]
    assert dict((g[0], g[1]) for g in gains)["ki"] == "1/s^3"


def test_pid_integrates_once_per_period_and_resets(robot, state):
    pose, th, thd, thdd = state
    pid = PIDComputedTorque(kp=955.0, kd=1000.0, ki=100.0, lam=0.0).build(robot)
    ct = ComputedTorque(kp=955.0, kd=1000.0, lam=0.0).build(robot)
    e = np.array([1e-3, 0.0, 0.0, 0.0])
    a = ct.torque(th + e, thd, th, thd, thdd, pose=robot.forward_kinematics(th + e, pose))
    m = robot.dynamics_terms(th + e, thd, model="lumped").M
    # Each call with period T adds -ki e T to u: tau = CT + M (-ki z).
    for k in range(1, 4):
        b = pid.torque(th + e, thd, th, thd, thdd, period=0.01)
        np.testing.assert_allclose(b - a, m @ (-100.0 * e * 0.01 * k), rtol=1e-9, atol=1e-12)
    pid.reset()
    np.testing.assert_allclose(pid.torque(th + e, thd, th, thd, thdd, period=0.0), a, atol=1e-12)


def test_python_controllers_are_told_apart_from_built_in_ones(robot):
    class Mine(sf.Controller):
        def torque(self, t, theta, theta_dot, reference):
            return np.zeros(4)

    class Subclassed(PD):
        def torque(self, t, theta, theta_dot, reference):
            return np.zeros(4)

    assert PD(kp=1.0, kd=1.0).is_native and ComputedTorque().is_native
    assert not Mine().is_native and not Subclassed(kp=1.0, kd=1.0).is_native
    with pytest.raises(sf.ParameterError) as ei:
        Mine().build(robot)
    assert ei.value.key == "controller"
    with pytest.raises(NotImplementedError, match="torque"):
        sf.Controller().torque(0.0, np.zeros(4), np.zeros(4), None)


# ---- adaptive computed torque ---------------------------------------------------------------


@pytest.fixture(scope="module")
def cycle120():
    return sf.trajectory.pick_and_place_cycle(120.0)


def _steady_peak(res, k: int = -1) -> float:
    return float(max(res.cycle(k).metrics["peak_position_error_mm"]))


@pytest.mark.parametrize(
    ("make", "key"),
    [
        (lambda: ACT(gamma=0.0), "gamma"),
        (lambda: ACT(gamma=-1.0), "gamma"),
        (lambda: ACT(gamma=math.nan), "gamma"),
        (lambda: ACT(gamma=(1.0, 0.0)), "gamma"),
        (lambda: ACT(gamma=[]), "gamma"),
        (lambda: ACT(kd=0.0), "kd"),
        (lambda: ACT(sigma=-1.0), "sigma"),
        (lambda: ACT(adapt="all"), "adapt"),
        (lambda: ACT(bounds={"payload": (2.0, 1.0)}), "bounds"),
        (lambda: ACT(bounds={"nope": (0.0, 1.0)}), "bounds"),
        (lambda: ACT(adapt="base", bounds={"payload": (0.0, 1.0)}), "bounds"),
        (lambda: ACT(gripper="open"), "gripper"),
    ],
)
def test_adaptive_bad_input_is_named(make, key):
    with pytest.raises(sf.ParameterError) as e:
        make()
    assert e.value.key == key


def test_adaptive_bad_input_found_by_the_core(robot):
    """A gain vector of the wrong length and bounds that exclude the nominal parameters are
    found when the law is built (the core knows how many base parameters there are)."""
    with pytest.raises(sf.ParameterError, match="one gain per adapted parameter") as e:
        ACT(gamma=(1.0, 2.0)).build(robot)
    assert e.value.key == "gamma"
    with pytest.raises(sf.ParameterError, match="slider_mass") as e:
        ACT(adapt="base", bounds={"slider_mass": (0.0, 0.01)}).build(robot)
    assert e.value.key == "slider_mass"
    with pytest.raises(sf.ParameterError) as e:
        ACT(bounds={"payload": (1.5, 3.0)}).build(robot)  # the robot's payload is 1 kg
    assert e.value.key == "payload"
    with pytest.raises(sf.ParameterError) as e:
        _core.Controller(robot._model, "computed_torque", {}, options={"adapt": "base"})
    assert e.value.key == "adapt"


def test_adaptive_with_a_perfect_model_is_computed_torque(robot, cycle120):
    """Controller model = plant (rigid, same friction), continuous time: the estimate does not
    move and the tracking is computed torque's. What is left is the plant's RK4 error: it
    falls by more than 100x from 4 to 16 kHz (fourth order), for both laws."""
    drift = {}
    for rate in (4000.0, 16000.0):
        kw = dict(drive="ideal", control_rate=None, sample_rate=rate)
        ctl = ComputedTorque(model="rigid", friction="params", lam=0)
        ct = sf.simulate(robot, cycle120, ctl, **kw)
        for adapt in ("payload", "base"):
            act = sf.simulate(robot, cycle120, ACT(model="rigid", adapt=adapt), **kw)
            est = act.parameter_estimate
            assert est is not None and est.values.shape == (act.t.size, len(est.names))
            rel = np.abs(est.values - est.values[0]) / np.maximum(np.abs(est.values[0]), 1.0)
            drift[rate, adapt] = float(np.max(rel))
            assert np.max(np.abs(act.e)) < 1e-7 and np.max(np.abs(ct.e)) < 1e-8
            assert np.max(np.abs(act.tau - ct.tau)) < 1e-4 * np.max(np.abs(ct.tau))
    for adapt in ("payload", "base"):
        assert drift[16000.0, adapt] < 1e-6
        assert drift[16000.0, adapt] < drift[4000.0, adapt] / 100.0, drift


def test_adaptive_payload_estimate_converges_and_tracks(robot, cycle120):
    """The plant carries 2 kg, the controller's model 1 kg: the payload estimate converges to
    the true mass within 5 % (1 % on the ideal drive), and the periodic steady-state error on
    the robot's drive is within 1.5x of computed torque told the truth and far below computed
    torque with the wrong payload. (On the ideal drive computed torque told the truth tracks to
    6.5 um, the sampling's floor; the adaptive law settles at about 25 um there, its estimate
    absorbing part of the zero-order hold's effect: 2 % of the wrong payload's 8 mm.)"""
    for drive, tol in (("ideal", 0.01), ("robot", 0.05)):
        kw = dict(drive=drive, cycles=8, plant_payload=2.0)
        act = sf.simulate(robot, cycle120, ACT(model="rigid"), **kw)
        ct = ComputedTorque(model="rigid", friction="params", lam=0.0)
        wrong = sf.simulate(robot, cycle120, ct, **kw)
        told = sf.simulate(robot, cycle120, ct, controller_payload=2.0, **kw)
        est = act.parameter_estimate
        assert est.names == ("payload",) and est.units == ("kg",)
        last = act.cycle(-1).law_state[:, 0]
        assert np.all(np.abs(last - 2.0) < tol * 2.0), (drive, last.min(), last.max())
        assert est.final["payload"] == pytest.approx(2.0, rel=tol)
        if drive == "robot":
            assert _steady_peak(act) < 1.5 * _steady_peak(told)
            assert _steady_peak(act) < 0.3 * _steady_peak(wrong)
        else:
            assert _steady_peak(act) < 0.01 * _steady_peak(wrong)


def test_adaptive_base_parameters_adapt(robot, cycle120):
    """Base mode, 1 kg too little in the model: the carrier + payload base parameter moves
    toward the truth and the steady-state error is far below computed torque's."""
    kw = dict(drive="ideal", cycles=6, plant_payload=2.0)
    act = sf.simulate(robot, cycle120, ACT(model="rigid", adapt="base"), **kw)
    ct = sf.simulate(robot, cycle120, ComputedTorque(model="rigid", friction="params"), **kw)
    est = act.parameter_estimate
    name = next(n for n in est.names if "ee_payload_mass" in n)
    assert est.units[est.names.index(name)] == "kg"
    first, final = est[name][0], est.final[name]
    truth = first + 1.0
    assert abs(final - truth) < 0.25 * abs(first - truth)
    assert _steady_peak(act) < 0.1 * _steady_peak(ct)


def test_adaptive_gripper_signal_gates_the_payload_column(robot, state):
    """While the gripper schedule's mass is 0 the payload column is off: the command is the
    model without payload; while holding it is the model with the estimate."""
    _pose, th, thd, thdd = state
    grip = {"period": 1.0, "points": [(0.0, 1.0), (0.5, 0.0)]}
    # On the reference (s = 0, so K_D s, the only other difference, drops out).
    args = (th, thd, th, thd, thdd)
    with_grip = ACT(model="rigid", gripper=grip).build(robot)
    none = ACT(model="rigid").build(robot, payload=0.0)
    full = ACT(model="rigid").build(robot)
    np.testing.assert_allclose(with_grip.torque(*args, t=0.75), none.torque(*args), rtol=1e-12)
    np.testing.assert_allclose(with_grip.torque(*args, t=1.25), full.torque(*args), rtol=1e-12)
    assert not np.allclose(none.torque(*args), full.torque(*args))


def test_adaptive_is_certified_by_the_floquet_multipliers(robot, cycle120):
    """At the paper's gains on the robot's drive, 1 kg model error: payload mode is stable
    (the estimator state in the periodic state); base mode with leakage sigma = 2 1/s too,
    the unexcited directions at exp(-sigma T) = 0.37."""
    s = sf.stability(robot, cycle120, ACT(model="rigid"), plant_payload=2.0)
    assert s.stable and s.spectral_radius < 1.0
    assert [n for n in s.state_names if n.startswith("law.")] == ["law.payload [kg]"]
    c = ACT(model="rigid", adapt="base", sigma=2.0)
    b = sf.stability(robot, cycle120, c, plant_payload=2.0)
    assert b.stable and sum(n.startswith("law.") for n in b.state_names) > 10
    m = np.abs(b.multipliers)
    assert np.any(np.abs(m - math.exp(-2.0 * 0.5)) < 1e-3)


@settings(max_examples=12, deadline=None)
@given(
    gamma=st.floats(10.0, 1e5),
    lo=st.floats(0.0, 0.99),
    hi=st.floats(0.01, 0.8),
    adapt=st.sampled_from(["payload", "base"]),
)
def test_adaptive_projection_keeps_the_estimate_in_bounds(robot, cycle120, gamma, lo, hi, adapt):
    """Whatever the gain, the estimate stays in its bounds (here tighter than the truth, 2 kg
    of payload, so the projection acts)."""
    if adapt == "payload":
        nominal, name, bounds = 1.0, "payload", {"payload": (lo, 1.0 + hi)}
    else:
        # The base parameter carrier + ee_payload: its interval is the sum of theirs.
        nominal, name = 1.05, "ee_payload_mass"  # end effector 0.05 kg + payload 1 kg
        bounds = {"carrier_mass": (0.09, 0.11), name: (lo, nominal + hi)}
    c = ACT(model="rigid", adapt=adapt, gamma=gamma, bounds=bounds)
    try:
        res = sf.simulate(robot, cycle120, c, drive="ideal", plant_payload=2.0, cycles=2)
    except sf.SimulationDivergedError:
        assume(False)  # a gain this high may lose track; the bounds are checked on runs that finish
    est = res.parameter_estimate
    j = next(i for i, n in enumerate(est.names) if name in n)
    v = est.values[:, j]
    low, high = (lo, 1.0 + hi) if adapt == "payload" else (0.09 + lo, 0.11 + nominal + hi)
    assert np.all((v >= low - 1e-12) & (v <= high + 1e-12)), (v.min(), v.max())
    if adapt == "payload":
        # The truth (2 kg) lies above the bound and the payload is excited every cycle: the
        # estimate climbs to the bound and the projection holds it there.
        assert v.max() == pytest.approx(high, abs=1e-9), (v.max(), high)


def test_adaptive_controller_file_round_trips(tmp_path):
    """Controller files carry the options (a gain vector, bounds, the gripper schedule) in the
    C ABI's vocabulary and read back equal."""
    c = ACT(
        gamma=(150.0,),
        sigma=0.1,
        bounds={"payload": (0.0, 4.0)},
        gripper={"period": 0.5, "points": [(0.0, 1.0), (0.25, 0.0)]},
    )
    text = c.to_toml(tmp_path / "c.toml")
    assert 'adapt = "payload"' in text and "gamma = [150.0]" in text
    back = sf.Controller.from_toml(tmp_path / "c.toml")
    assert back == c
    b = ACT(adapt="base", bounds={"slider_mass": (0.0, math.inf)})
    b.to_toml(tmp_path / "b.toml")
    assert sf.Controller.from_toml(tmp_path / "b.toml") == b
