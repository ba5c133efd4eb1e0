"""Bad input across the Python boundary: every case gets a typed schoenflies error naming
the value and where it was, never a numpy/Type/Index/Memory error or a crash (found in
review; each case failed before its fix)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import schoenflies as sf
from schoenflies import _core


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(robot=robot)


def test_dynamics_accept_every_working_mode(robot):
    # pose/theta consistency is loop closure, not the robot's default mode.
    theta = robot.inverse_kinematics(robot.home, mode="++++")
    tau = robot.inverse_dynamics(theta, np.zeros(4), np.zeros(4), pose=robot.home)
    assert np.all(np.isfinite(tau))
    with pytest.raises(sf.ParameterError, match=r"misses closure by .* m") as ei:
        robot.inverse_dynamics(theta + 0.01, np.zeros(4), np.zeros(4), pose=robot.home)
    assert ei.value.limb == 1 and ei.value.sample == 0 and ei.value.key == "pose"


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"control_rate": 1e12}, "control_rate"),
        ({"control_rate": True}, "control_rate"),
        ({"control_rate": 10.0}, "control_rate"),  # 5 samples: too few for a closed loop
        ({"delay": "no"}, "delay"),
        ({"torque_noise": "x"}, "torque_noise"),
        ({"plant_payload": "x"}, "plant_payload"),
        ({"initial_offset": [0.0, 0.0]}, "initial_offset"),
        ({"torque_limits": [1.0, 2.0]}, "torque_limits"),
        ({"torque_limits": "x"}, "torque_limits"),
        ({"controller_payload": "x"}, "controller_payload"),
        ({"plant_friction": {"viscous": [-0.5] * 4}}, "plant_friction"),
        ({"plant_friction": {"lambda": -1.0}}, "plant_friction"),
        ({"plant": "mujoco", "substeps": 2}, "substeps"),
    ],
)
def test_simulate_options(robot, cycle, kwargs, key):
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot, cycle, **kwargs)
    assert ei.value.key == key, (ei.value.key, str(ei.value))


def test_core_simulate_caps_the_log_and_checks_the_robot(robot):
    pose = np.tile(robot.home, (11, 1))
    zero = np.zeros((11, 4))
    ctrl = _core.Controller(robot._model, "computed_torque", {"kp": 955.0, "kd": 1000.0})
    with pytest.raises(sf.ParameterError, match="logged samples") as ei:
        _core.simulate(robot._model, ctrl, 0.0, 1e-3, pose, zero, zero, period=1e-300, steps=2**40)
    assert ei.value.key == "steps"
    other = robot.replace({"geometry.b": 0.32})
    foreign = _core.Controller(other._model, "computed_torque", {"kp": 955.0, "kd": 1000.0})
    with pytest.raises(sf.ParameterError, match="another geometry") as ei:
        _core.simulate(robot._model, foreign, 0.0, 1e-3, pose, zero, zero, period=1e-3, steps=10)
    assert ei.value.key == "controller_robot"
    # The keywords are the options of a batch run (one definition): a key of the batch's run
    # dict that is not an option, a misspelt one and a wrong type are refused by name.
    for bad, key in (
        ({"reference": 0}, "reference"),
        ({"torque_limit": [1.0] * 4}, "torque_limit"),
        ({"seed": "x"}, "seed"),
    ):
        with pytest.raises(sf.ParameterError) as ei:
            _core.simulate(
                robot._model, ctrl, 0.0, 1e-3, pose, zero, zero, period=1e-3, steps=10, **bad
            )
        assert ei.value.key == key, str(ei.value)
    # The plant's dynamics come as a robot (plant_model) of the same geometry.
    other_model = robot.replace({"geometry.b": 0.32})._model
    for bad, key in (
        ({"plant_model": other_model}, "plant_model"),
        ({"plant_model": "heavy"}, "plant_model"),
        ({"plant_friction": "none", "plant_lambda": 0.5}, "plant_lambda"),
        ({"plant_friction": {"viscous": [0.1] * 4}}, "plant_friction"),
        ({"plant_lambda": -1.0}, "plant_friction"),  # the core plant's check of lambda
    ):
        with pytest.raises(sf.ParameterError) as ei:
            _core.simulate(
                robot._model, ctrl, 0.0, 1e-3, pose, zero, zero, period=1e-3, steps=10, **bad
            )
        assert ei.value.key == key, str(ei.value)
    with pytest.raises(sf.ParameterError, match="period is missing"):
        _core.simulate(robot._model, ctrl, 0.0, 1e-3, pose, zero, zero, steps=10)


def test_controller_torque_checks_a_given_pose(robot):
    ctrl = sf.ComputedTorque().build(robot)
    theta = robot.inverse_kinematics(robot.home)
    z = np.zeros(4)
    tau = ctrl.torque(theta, z, theta, z, z, pose=robot.home)
    assert np.all(np.isfinite(tau))
    with pytest.raises(sf.ParameterError, match="misses closure"):
        ctrl.torque(theta, z, theta, z, z, pose=robot.home + [0.01, 0, 0, 0])
    with pytest.raises(sf.ParameterError, match="non-finite"):
        ctrl.torque(theta, z, theta, z, z, pose=np.array([np.nan, 0, -0.5, 0]))
    with pytest.raises(sf.ParameterError) as ei:
        ctrl.torque(theta, z, theta, z, z, pose_d=robot.home + [0.01, 0, 0, 0])
    assert ei.value.key == "pose_d"


def test_unreachable_reference_is_not_a_plant_divergence(robot):
    # The reference jumps out of reach at t = 50 ms while the plant is at rest at home: the
    # error is the reference's (UnreachablePoseError with the sample), in both modes.
    t = np.linspace(0.0, 0.1, 401)
    pose = np.tile(robot.home, (t.size, 1))
    pose[t > 0.05, 2] -= 0.5
    zero = np.zeros_like(pose)
    traj = sf.CartesianTrajectory(t, pose, zero, zero)
    for rate in (4000.0, None):
        with pytest.raises(sf.UnreachablePoseError) as ei:
            sf.simulate(robot, traj, control_rate=rate)
        assert ei.value.sample is not None and ei.value.limb in (1, 2, 3, 4)
        assert ei.value.sample >= 190  # t ~ 50 ms at 4 kHz


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"control_rate": -1.0}, "control_rate"),
        ({"plant": "simscape"}, "plant"),
        ({"controller": sf.PD(kp=1.0, kd=1.0)}, "controller"),
        ({"maxiter": True}, "maxiter"),
        ({"workers": True}, "workers"),
        ({"tol": "x"}, "tol"),
    ],
)
def test_optimize_reports_the_user_error_not_scipys(robot, cycle, kwargs, key):
    with pytest.raises(sf.ParameterError) as ei:
        sf.optimize_gains(robot, cycle, **{"maxiter": 1, "popsize": 2, **kwargs})
    assert ei.value.key == key


def test_dynamics_lambda(robot):
    theta = robot.inverse_kinematics(robot.home)
    z = np.zeros(4)
    for lam in ("x", -1.0, np.nan, True):
        with pytest.raises(sf.ParameterError) as ei:
            robot.inverse_dynamics(theta, z, z, lam=lam, pose=robot.home)
        assert ei.value.key == "lam"


@pytest.mark.parametrize(
    ("call", "key"),
    [
        (lambda r: r.replace(tilt=0.5), "limb.tilt"),
        (lambda r: r.replace(base=[0.1, 0.1, 0.0]), "limb.base"),
        (lambda r: sf.Robot.from_dict(None), "robot"),
        (lambda r: sf.Robot.from_dict({**r.to_dict(), "limb": [1, 2, 3, 4]}), "limb"),
        (lambda r: r.workspace(x=("a", "b")), "x"),
        (lambda r: r.workspace(phi="x"), "phi"),
        (lambda r: r.workspace(z="abc"), "z"),
        (lambda r: r.workspace(threshold_factor=np.nan), "threshold_factor"),
        (lambda r: r.workspace(threshold_factor=-1.0), "threshold_factor"),
        (lambda r: r.workspace(resolution=0.2).plot(measure="foo"), "measure"),
    ],
)
def test_robot_and_workspace(robot, call, key):
    with pytest.raises(sf.ParameterError) as ei:
        call(robot)
    assert ei.value.key == key


@pytest.mark.parametrize("phi", [0.0, 3.0])
def test_workspace_grid_covers_the_reach(robots, phi):
    # At phi = 3 rad the i4l's slider limbs sit 60 mm along x from the carrier's.
    w = robots.workspace(resolution=0.05, phi=phi, z=[float(robots.home[2])])
    assert w.usable.any() and w.reachable.any()
    # No reachable cell on the border of the grid: the map is not clipped.
    for cells in (w.reachable, w.usable):
        assert not cells[:, 0, :].any() and not cells[:, -1, :].any()
        assert not cells[:, :, 0].any() and not cells[:, :, -1].any()


def test_singularity_measures_flag_non_finite_poses(robot):
    m = robot.singularity_measures([np.nan, 0.0, -0.5, 0.0])
    assert not m["reachable"] and m["unreachable_limb"] == -1
    with pytest.raises(sf.ParameterError, match="non-finite"):
        robot._model.mode_of(np.array([[np.nan, 0, -0.5, 0]]), np.zeros((1, 4)))


def test_diverged_error_carries_time_and_step(robot, cycle):
    with pytest.raises(sf.SimulationDivergedError) as ei:
        sf.simulate(robot, cycle, control_rate=400.0, torque_limits=[np.inf] * 4, drive="ideal")
    e = ei.value
    assert e.time is not None and e.sample is not None
    assert e.time == pytest.approx(e.sample / 400.0)


def test_missing_mujoco_is_a_typed_error(monkeypatch):
    from schoenflies import mujoco as smj

    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(sf.MissingDependencyError, match=r"schoenflies\[mujoco\]") as ei:
        smj._import_mujoco()
    assert isinstance(ei.value, ImportError) and isinstance(ei.value, sf.SchoenfliesError)
