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


def test_lumped_is_close_to_rigid_but_not_equal(robot):
    tr = sf.pick_and_place_cycle(robot=robot)
    th, td, tdd = tr.joint_reference(robot)
    tl = robot.inverse_dynamics(th, td, tdd, model="lumped", pose=tr.pose)
    trg = robot.inverse_dynamics(th, td, tdd, model="rigid", pose=tr.pose)
    rel = np.max(np.abs(tl - trg)) / np.max(np.abs(trg))
    assert 1e-4 < rel < 0.2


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
