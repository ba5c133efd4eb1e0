"""Controller dataclasses, the core's law registry and the native one-step controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

import schoenflies as sf
from schoenflies import _core
from schoenflies.control import PD, ComputedTorque, PDFeedforward, PDGravity, PIDComputedTorque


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
    classes = (ComputedTorque, PIDComputedTorque, PD, PDGravity, PDFeedforward)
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
