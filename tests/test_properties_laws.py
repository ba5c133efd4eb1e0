"""Property tests of each control law's closed loop on a perfect model, through ``sf.simulate``
(the controller's model is the plant's: same mass model, the robot's friction compensated,
exact sensors, continuous-time control), each against an independent reference:

- computed torque: every joint error is the solution of ``e'' + kd e' + kp e = 0`` from the
  logged initial state (matrix exponential), along the moving pick-and-place cycle;
- PID computed torque: the same with the integral ``z``, advanced once per sample by the
  rectangle rule ``z += e T`` and held in between (the law's documented discretisation;
  ``e''' + kd e'' + kp e' + ki e = 0`` is its limit), solved exactly interval by interval;
- PD, PD + gravity and PD + feedforward holding a pose: the run settles where the law's
  torque at rest equals the gravity load ``G(theta)`` of ``Robot.dynamics_terms`` (solved
  by ``scipy.optimize.fsolve``); for PD + gravity ``V = e_dot' M e_dot / 2 + kp |e|^2 / 2``
  (``M`` of ``Robot.dynamics_terms``) never grows and obeys its energy balance
  ``dV/dt = -kd |e_dot|^2`` (integrated by the trapezoidal rule);
- the friction law through the public inverse dynamics (with and without friction): odd in
  the speed, zero at rest, bounded by ``viscous |w| + coulomb``, over random friction
  parameters of the robot.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import cumulative_trapezoid
from scipy.linalg import expm
from scipy.optimize import fsolve

import schoenflies as sf

ROBOT = sf.Robot.prototype()
CYCLE = sf.pick_and_place_cycle(robot=ROBOT)
PLANTS = ("rigid", "lumped")

offsets = st.tuples(
    st.floats(-0.004, 0.004), st.floats(-0.004, 0.004), st.floats(-0.003, 0.003),
    st.floats(-0.05, 0.05),
)  # fmt: skip


def _run(traj, controller, plant, offset):
    """The perfect-model loop: plant = controller model, robot friction on both sides."""
    return sf.simulate(
        ROBOT,
        traj,
        controller,
        plant=plant,
        plant_friction="params",
        control_rate=None,
        drive="ideal",
        initial_offset=list(offset),
    )


def _linear_response(a: np.ndarray, x0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``x(t) = expm(a t) x0`` on the uniform grid ``t`` (one exponential, then powers)."""
    step = expm(a * (t[1] - t[0]))
    out = np.empty((len(t), len(x0)))
    x = x0.copy()
    for k in range(len(t)):
        out[k] = x
        x = step @ x
    return out


def _assert_initial_error_is_the_offset(res, offset):
    """The run starts at the offset pose: its joint error is IK(pose_d + offset) - theta_d."""
    theta0 = ROBOT.inverse_kinematics(res.pose_d[0] + np.array(offset))
    np.testing.assert_allclose(res.e[0], theta0 - res.theta_d[0], atol=1e-12)


@settings(max_examples=12, deadline=None)
@given(
    omega=st.floats(3.0, 150.0),
    zeta=st.floats(0.1, 5.0),
    offset=offsets,
    plant=st.sampled_from(PLANTS),
)
def test_computed_torque_error_is_the_linear_second_order_solution(omega, zeta, offset, plant):
    # The gains by the error's natural frequency [rad/s] and damping ratio.
    kp, kd = omega**2, 2.0 * zeta * omega
    law = sf.ComputedTorque(kp=kp, kd=kd, lam=0.0, model=plant, friction="params")
    res = _run(CYCLE, law, plant, offset)
    _assert_initial_error_is_the_offset(res, offset)
    a = np.array([[0.0, 1.0], [-kp, -kd]])
    e0 = np.abs(res.e[0]).max()
    assume(e0 > 5e-4)
    t = res.t - res.t[0]
    for j in range(4):
        ref = _linear_response(a, np.array([res.e[0, j], res.e_dot[0, j]]), t)
        # RK4 on the nonlinear plant at 4 kHz: with no offset the loop tracks the cycle to
        # 1.5e-9 rad and 1.1e-6 rad/s (at the reference's jerk jumps; measured over these
        # gains); RK4's own error on the offset's response stays below 1e-5 of it in angle
        # and 5e-5 in rate (the fast pole, -1100/s at most, in the first samples).
        np.testing.assert_allclose(res.e[:, j], ref[:, 0], rtol=0, atol=1e-5 * e0 + 1e-8)
        scale = np.abs(ref[:, 1]).max()
        np.testing.assert_allclose(res.e_dot[:, j], ref[:, 1], rtol=0, atol=1e-4 * scale + 2e-6)


@settings(max_examples=10, deadline=None)
@given(
    kp=st.floats(100.0, 5000.0),
    kd=st.floats(10.0, 1000.0),
    ki_share=st.floats(0.01, 0.5),
    offset=offsets,
    plant=st.sampled_from(PLANTS),
)
def test_pid_computed_torque_error_with_its_sampled_integral(kp, kd, ki_share, offset, plant):
    ki = min(ki_share * kp * kd, 1e6)
    law = sf.PIDComputedTorque(kp=kp, kd=kd, ki=ki, lam=0.0, model=plant, friction="params")
    res = _run(CYCLE, law, plant, offset)
    _assert_initial_error_is_the_offset(res, offset)
    e0 = np.abs(res.e[0]).max()
    assume(e0 > 5e-4)
    period = res.t[1] - res.t[0]
    # Over [t_k, t_k+1): e'' = -kp e - kd e' + w with w = -ki z_k held; z_k = z_k-1 + e_k T.
    step = expm(np.array([[0.0, 1.0, 0.0], [-kp, -kd, 1.0], [0.0, 0.0, 0.0]]) * period)
    for j in range(4):
        x = np.array([res.e[0, j], res.e_dot[0, j], 0.0])
        z = 0.0
        ref = np.empty(len(res.t))
        for k in range(len(res.t)):
            ref[k] = x[0]
            z += x[0] * period
            x[2] = -ki * z
            x = step @ x
        np.testing.assert_allclose(res.e[:, j], ref, rtol=0, atol=1e-5 * e0 + 1e-8)


# ---- the PD laws holding a pose ------------------------------------------------------------

HOLD_S = 2.0


def _hold(pose: np.ndarray) -> sf.CartesianTrajectory:
    n = int(HOLD_S * 2000) + 1
    t = np.linspace(0.0, HOLD_S, n)
    zeros = np.zeros((n, 4))
    return sf.CartesianTrajectory(t, np.tile(pose, (n, 1)), zeros, zeros)


def _gravity(theta: np.ndarray) -> np.ndarray:
    return ROBOT.dynamics_terms(theta, np.zeros(4), model="rigid").g


@settings(max_examples=8, deadline=None)
@given(
    law=st.sampled_from(["pd", "pd_gravity", "pd_feedforward"]),
    kp=st.floats(150.0, 1000.0),
    kd=st.floats(5.0, 30.0),
    target=st.tuples(st.floats(-0.05, 0.05), st.floats(-0.03, 0.03), st.floats(-0.02, 0.02),
                     st.floats(-1.0, 1.0)),
    offset=offsets,
)  # fmt: skip
def test_pd_laws_settle_where_their_torque_balances_gravity(law, kp, kd, target, offset):
    pose = ROBOT.home + np.array(target)
    try:
        theta_d = ROBOT.inverse_kinematics(pose)
    except sf.SchoenfliesError:
        assume(False)
    model = {"model": "rigid", "friction": "params"}
    controller, balance = {
        # The law's torque at rest minus the gravity load: zero at the equilibrium.
        "pd": (sf.PD(kp=kp, kd=kd), lambda th: -kp * (th - theta_d) - _gravity(th)),
        "pd_gravity": (sf.PDGravity(kp=kp, kd=kd, **model), lambda th: -kp * (th - theta_d)),
        "pd_feedforward": (
            sf.PDFeedforward(kp=kp, kd=kd, **model),
            lambda th: _gravity(theta_d) - kp * (th - theta_d) - _gravity(th),
        ),
    }[law]
    try:
        res = _run(_hold(pose), controller, "rigid", offset)
    except sf.SimulationDivergedError:
        assume(False)  # the offset pose out of reach
    _assert_initial_error_is_the_offset(res, offset)
    star = fsolve(balance, theta_d, xtol=1e-13)
    assert np.abs(balance(star)).max() < 1e-9
    # The distance to travel: the offset, and for PD the sag under gravity.
    d0 = np.abs(res.theta[0] - star).max()
    assume(d0 > 1e-4)
    # Settled: measured within 1.2e-6 rad of 1.9e-2 after 2 s at the slowest gains
    # (kp 150 N m/rad, kd 5 N m s/rad).
    np.testing.assert_allclose(res.theta[-1], star, rtol=0, atol=2e-3 * d0)
    assert np.abs(res.e_dot[-1]).max() < 1e-2 * d0
    if law == "pd_gravity":
        m = ROBOT.dynamics_terms(res.theta, res.theta_dot, model="rigid", pose=res.pose).M
        v = 0.5 * np.einsum("ni,nij,nj->n", res.e_dot, m, res.e_dot)
        v += 0.5 * kp * np.sum(res.e**2, axis=1)
        assert np.diff(v).max() <= 1e-9 * v[0], np.diff(v).max() / v[0]
        assert v[-1] < 1e-4 * v[0]
        # The energy balance V(t) - V(0) = -kd integral |e_dot|^2 dt (trapezoidal rule:
        # measured within 8e-5 of V(0) at kd = 30 N m s/rad).
        work = -kd * cumulative_trapezoid(np.sum(res.e_dot**2, axis=1), res.t, initial=0.0)
        np.testing.assert_allclose(v - v[0], work, rtol=0, atol=5e-4 * v[0])


# ---- friction through the public inverse dynamics ------------------------------------------

speeds = st.lists(st.floats(-30.0, 30.0), min_size=4, max_size=4).map(np.array)


@pytest.fixture(scope="module")
def state():
    theta = ROBOT.inverse_kinematics(ROBOT.home + np.array([0.03, -0.02, 0.01, 0.4]))
    return theta


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    viscous=st.lists(st.floats(0.0, 2.0), min_size=4, max_size=4),
    coulomb=st.lists(st.floats(0.0, 5.0), min_size=4, max_size=4),
    scale=st.floats(1e-3, 1.0),
    w=speeds,
    acc=st.lists(st.floats(-50.0, 50.0), min_size=4, max_size=4).map(np.array),
)
def test_friction_is_odd_zero_at_rest_and_bounded(state, viscous, coulomb, scale, w, acc):
    robot = ROBOT.replace(
        {"friction.viscous": viscous, "friction.coulomb": coulomb, "friction.velocity_scale": scale}
    )

    def friction(speed: np.ndarray) -> np.ndarray:
        with_f = robot.inverse_dynamics(state, speed, acc, model="rigid", friction="plant")
        without = robot.inverse_dynamics(state, speed, acc, model="rigid", friction="none")
        return np.asarray(with_f) - np.asarray(without)

    f, g = friction(w), friction(-w)
    # The inertial and Coriolis parts cancel in the difference to their rounding only.
    tol = 1e-12 * (1.0 + np.abs(robot.inverse_dynamics(state, w, acc, model="rigid")).max())
    np.testing.assert_allclose(f, -g, rtol=0, atol=tol)
    np.testing.assert_allclose(friction(np.zeros(4)), 0.0, rtol=0, atol=tol)
    bound = np.array(viscous) * np.abs(w) + np.array(coulomb)
    assert np.all(np.abs(f) <= bound + tol), (f, bound)
    # Dissipative: it opposes the motion of every joint (the sign of the speed).
    assert np.all(f * w >= -tol * np.abs(w))
