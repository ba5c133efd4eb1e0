"""Python dynamics API against independent references: gravity torques from finite
differences of a potential written here from the reference geometry, power balance with
finite-difference energy rates, inverse/forward round trips, batch == loop, bad input.
(The Rust suite checks both models against a full Lagrangian.)"""

from __future__ import annotations

import numpy as np
import pytest

import schoenflies as sf
from conftest import random_poses, ref_points


def lumped_potential(robot, theta, guess):
    """V of the paper's lumped model (DESIGN §3) from reference positions [J]."""
    p = robot.params
    pose = robot.forward_kinematics(theta, guess=guess)
    elbows, _ = ref_points(p, pose, theta)
    g = p["inertia.gravity"]
    mb, ml = p["inertia.arm_mass"], p["inertia.distal_mass"] / 2
    bases = np.array(p["limb.base"])
    v = 0.0
    for i in range(4):
        mid_z = 0.5 * (bases[i, 2] + elbows[i, 2])
        v += mb * g * mid_z + ml * g * elbows[i, 2]
    axis = np.asarray(p["platform.axis"]) / np.linalg.norm(p["platform.axis"])
    w = (p["platform.offset"] + p["platform.lead"] * pose[3] / (2 * np.pi)) * axis[2]
    n_slider = sum(s == "slider" for s in p["limb.platform"])
    v += (p["inertia.slider_mass"] + n_slider * ml) * g * (pose[2] + w)
    v += (p["inertia.carrier_mass"] + (4 - n_slider) * ml + p["inertia.payload"]) * g * pose[2]
    return v


@pytest.mark.parametrize("k", range(3))
def test_static_gravity_torques_are_the_potential_gradient(robots, k):
    robot = robots
    pose = random_poses(robot, 3, seed=21)[k]
    theta = robot.inverse_kinematics(pose)
    terms = robot.dynamics_terms(theta, np.zeros(4), model="lumped", pose=pose)
    eps = 1e-6
    grad = np.zeros(4)
    for i in range(4):
        d = np.zeros(4)
        d[i] = eps
        grad[i] = (
            lumped_potential(robot, theta + d, pose) - lumped_potential(robot, theta - d, pose)
        ) / (2 * eps)
    np.testing.assert_allclose(terms.g, grad, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(terms.c, 0.0, atol=1e-14)  # at rest
    # Holding still takes tau = G.
    tau = robot.inverse_dynamics(theta, np.zeros(4), np.zeros(4), model="lumped", pose=pose)
    np.testing.assert_allclose(tau, terms.g, atol=1e-12)


@pytest.mark.parametrize("model", ["lumped", "rigid"])
def test_mass_matrix_symmetric_positive_definite(robots, model):
    robot = robots
    poses = random_poses(robot, 40, seed=4)
    theta = robot.inverse_kinematics(poses)
    td = np.random.default_rng(2).normal(size=(40, 4))
    terms = robot.dynamics_terms(theta, td, model=model, pose=poses)
    np.testing.assert_allclose(terms.M, np.swapaxes(terms.M, 1, 2), atol=1e-14)
    assert np.all(np.linalg.eigvalsh(terms.M) > 0)


@pytest.mark.parametrize("model", ["lumped", "rigid"])
def test_power_balance_along_the_test_cycle(robots, model):
    robot = robots
    tr = sf.pick_and_place_cycle(robot=robot)
    th, td, tdd = tr.joint_reference(robot)
    tau = robot.inverse_dynamics(th, td, tdd, model=model, pose=tr.pose)
    kin, pot = robot.energy(th, td, model=model, pose=tr.pose)
    e = kin + pot
    dt = tr.t[1] - tr.t[0]
    de = (e[2:] - e[:-2]) / (2 * dt)
    power = np.sum(tau * td, axis=1)[1:-1]
    scale = np.max(np.abs(power))
    assert np.max(np.abs(de - power)) < 2e-3 * scale


def test_forward_inverts_inverse_with_friction(robots):
    robot = robots
    poses = random_poses(robot, 20, seed=8)
    theta = robot.inverse_kinematics(poses)
    rng = np.random.default_rng(3)
    td, tdd = rng.normal(size=(20, 4)), 50 * rng.normal(size=(20, 4))
    for model in ("lumped", "rigid"):
        tau = robot.inverse_dynamics(
            theta, td, tdd, model=model, friction="plant", lam=0.5, pose=poses
        )
        back = robot.forward_dynamics(
            theta, td, tau, model=model, friction="plant", lam=0.5, pose=poses
        )
        np.testing.assert_allclose(back, tdd, rtol=1e-9, atol=1e-9)


def test_pose_is_found_when_not_given_and_batch_equals_loop(robot):
    poses = random_poses(robot, 10, seed=9)
    theta = robot.inverse_kinematics(poses)
    td = np.ones((10, 4))
    a = robot.inverse_dynamics(theta, td, td)
    b = robot.inverse_dynamics(theta, td, td, pose=poses)
    np.testing.assert_allclose(a, b, atol=1e-9)
    single = np.stack(
        [robot.inverse_dynamics(theta[k], td[k], td[k], pose=poses[k]) for k in range(10)]
    )
    assert np.array_equal(single, b)


def test_rigid_minus_lumped_is_exactly_the_extra_terms(robot):
    """tau_rigid - tau_lumped along the test cycle, derived term by term from what the rigid
    model adds (docs/model.md), not from the assembler: the arm's inertia, rotor and centre of
    mass (per joint, closed form), the end effector's mass and yaw inertia (J^T F with the
    Cartesian accelerations of the trajectory), and the slender rods, whose kinetic energy is
    m_d/12 |Cdot - Bdot|^2 below the end masses' (power balance, the velocities of the elbows
    B_i and platform joints C_i by finite differences of the geometry)."""
    p = robot.params
    tr = sf.pick_and_place_cycle(robot=robot)
    t = np.linspace(tr.t[0], tr.t[-1], 8001)
    pose, pd, pdd = tr.sample(t)
    th, td, tdd = robot.joint_reference(pose, pd, pdd)
    diff = robot.inverse_dynamics(th, td, tdd, model="rigid", pose=pose) - robot.inverse_dynamics(
        th, td, tdd, model="lumped", pose=pose
    )
    assert np.max(np.abs(diff)) > 0.1  # N m: the extras are there, and they matter
    g, b, mb = p["inertia.gravity"], p["geometry.b"], p["inertia.arm_mass"]
    tilt = np.array(p["limb.tilt"])
    # Arm + rotor about the axis against the lumped m_b b^2 / 3; the arm's centre of mass at
    # arm_com against b / 2 (e_i . e_z = -sin(tilt) cos(theta), pan = 0).
    d_inertia = p["inertia.arm_inertia"] + p["inertia.rotor_inertia"] - mb * b * b / 3.0
    d_arm = d_inertia * tdd + g * mb * (p["inertia.arm_com"] - b / 2) * np.sin(tilt) * np.sin(th)
    # End effector with the lower sub-platform, ee + payload yaw inertia: tau = J^T F.
    force = np.zeros_like(pose)
    force[:, :3] = p["inertia.ee_mass"] * pdd[:, :3]
    force[:, 2] += p["inertia.ee_mass"] * g
    force[:, 3] = (p["inertia.ee_inertia"] + p["inertia.payload_inertia"]) * pdd[:, 3]
    d_ee = np.einsum("nji,nj->ni", robot.jacobians(pose).j, force)
    rods = diff - d_arm - d_ee
    # The rods change only the kinetic energy: theta_dot . tau_rods = d(Delta T)/dt.
    _, elbows, joints = robot.loop_geometry(pose)
    b_dot = np.gradient(elbows, t, axis=0)
    c_dot = np.gradient(joints, t, axis=0)
    delta_t = -p["inertia.distal_mass"] / 12.0 * np.sum((c_dot - b_dot) ** 2, axis=(1, 2))
    power = np.gradient(delta_t, t)
    inner = slice(2, -2)  # np.gradient is first order at the ends
    residual = np.sum(td * rods, axis=1)[inner] - power[inner]
    assert np.max(np.abs(power)) > 1.0  # W: the rod term is not negligible
    # Finite differences of step 62.5 us leave ~1e-3 W; a 5 % error in the arm term is 0.1 W.
    assert np.max(np.abs(residual)) < 3e-3


def test_torque_profile(robot):
    tr = sf.pick_and_place_cycle(robot=robot)
    th, td, tdd = tr.joint_reference(robot)
    prof = robot.torque_profile(th, td, tdd, pose=tr.pose)
    tau = robot.inverse_dynamics(th, td, tdd, model="rigid", friction="plant", pose=tr.pose)
    np.testing.assert_allclose(prof.peak_torque, np.max(np.abs(tau), axis=0))
    np.testing.assert_allclose(prof.rms_torque, np.sqrt(np.mean(tau**2, axis=0)))
    np.testing.assert_allclose(prof.peak_speed, np.max(np.abs(td), axis=0))
    np.testing.assert_allclose(prof.peak_power, np.max(np.abs(tau * td), axis=0))
    # The paper's observation: joints 2 and 4 carry the largest torques on this cycle.
    assert prof.peak_torque[1] > prof.peak_torque[0]
    assert prof.peak_torque[3] > prof.peak_torque[2]
    text = str(prof)
    assert "[N m]" in text and "[rpm]" in text and "[W]" in text


def test_bad_input(robot):
    theta = robot.inverse_kinematics(robot.home)
    with pytest.raises(sf.ParameterError, match="model"):
        robot.inverse_dynamics(theta, np.zeros(4), np.zeros(4), model="simscape")
    with pytest.raises(sf.ParameterError, match="friction"):
        robot.inverse_dynamics(theta, np.zeros(4), np.zeros(4), friction="lots")
    with pytest.raises(sf.ParameterError, match="not one configuration at sample 0") as ei:
        robot.inverse_dynamics(theta + 0.1, np.zeros(4), np.zeros(4), pose=robot.home)
    assert ei.value.sample == 0 and ei.value.limb == 1
    with pytest.raises(sf.ParameterError, match="non-finite"):
        robot.forward_dynamics(theta, [0, np.nan, 0, 0], np.zeros(4), pose=robot.home)
    with pytest.raises(sf.ParameterError, match="lam"):
        robot.inverse_dynamics(theta, np.zeros(4), np.zeros(4), lam=np.inf, pose=robot.home)
    with pytest.raises(sf.ParameterError, match="theta_ddot"):
        robot.inverse_dynamics(
            np.tile(theta, (2, 1)),
            np.zeros((2, 4)),
            np.zeros((3, 4)),
            pose=np.tile(robot.home, (2, 1)),
        )


def test_friction_torque_from_the_core_against_the_robot_file(robots):
    # The core's law (what the MuJoCo plant applies besides MJCF damping), written here from
    # the robot file: viscous w + coulomb tanh(w / velocity_scale) + lam (sin theta - sin w).
    from schoenflies import _core

    robot, p = robots, robots.params
    rng = np.random.default_rng(2)
    th, w = rng.uniform(-3, 3, (20, 4)), rng.uniform(-5, 5, (20, 4))
    visc, coul = np.asarray(p["friction.viscous"]), np.asarray(p["friction.coulomb"])
    smooth = coul * np.tanh(w / p["friction.velocity_scale"])
    paper = 0.4 * (np.sin(th) - np.sin(w))
    f = _core.friction_torque(robot._model, th, w, "plant", 0.4)
    np.testing.assert_allclose(f, visc * w + smooth + paper, rtol=1e-14, atol=1e-15)
    f = _core.friction_torque(robot._model, th, w, "plant", 0.4, viscous=False)
    np.testing.assert_allclose(f, smooth + paper, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(_core.friction_torque(robot._model, th, w, "none", 0.0), 0.0)
    bad = w.copy()
    bad[5, 1] = np.nan
    with pytest.raises(sf.ParameterError, match=r"theta_dot.*sample 5"):
        _core.friction_torque(robot._model, th, bad)
    with pytest.raises(sf.ParameterError, match="lam"):
        _core.friction_torque(robot._model, th, w, "plant", -1.0)
    with pytest.raises(sf.ParameterError, match="friction"):
        _core.friction_torque(robot._model, th, w, "dry")
