"""Independent validation of the core's kinematics and rigid dynamics in MuJoCo (issue #7).

MuJoCo integrates the multibody mechanism of ``schoenflies.mujoco.to_mjcf`` (a tree closed
by equality constraints); it shares only the parameters with the core's projected model.
"""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import schoenflies
from conftest import ref_points
from schoenflies import ParameterError, Robot, pick_and_place_cycle, simulate

pytestmark = pytest.mark.mujoco
mujoco = pytest.importorskip("mujoco")

from schoenflies.mujoco import MujocoPlant, run_open_loop  # noqa: E402


@pytest.fixture(scope="module", params=["prototype", "i4l"])
def robot_name(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def robot(robot_name: str) -> Robot:
    """Every MuJoCo check runs on both built-in robots (screw and I4L-type platforms)."""
    return Robot.builtin(robot_name)


def _states(robot: Robot, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        pose = robot.home + np.array([0.12, 0.06, 0.04, 1.0]) * rng.uniform(-1, 1, 4)
        pose_dot = np.array([1.0, 1.0, 1.0, 10.0]) * rng.uniform(-1, 1, 4)
        yield pose, pose_dot, rng.uniform(-20, 20, 4)


def test_mjcf_needs_no_mujoco_and_has_the_mechanism(robot: Robot) -> None:
    code = (
        "import sys, schoenflies; x = schoenflies.Robot.prototype().to_mjcf(); "
        "assert 'mujoco' not in sys.modules, 'to_mjcf imported mujoco'; print(len(x))"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    root = ET.fromstring(robot.to_mjcf())
    joints = root.findall(".//joint")
    kinds = [j.get("type") for j in joints]
    assert kinds.count("hinge") == 5  # four arms and phi
    assert kinds.count("ball") == 8  # two rods per parallelogram
    assert kinds.count("slide") == 4  # x, y, z and the transmission
    assert len(root.findall("./equality/connect")) == 8
    assert len(root.findall("./equality/tendon")) == 1
    assert root.find("./option").get("gravity") == "0 0 -9.81"


def test_assembled_state_satisfies_every_constraint(robot: Robot) -> None:
    plant = MujocoPlant(robot, friction=False)
    plant.reset()
    res = plant.residuals()
    assert res["connect"] < 1e-12 and res["loop"] < 1e-12 and res["transmission"] < 1e-12
    for pose, pose_dot, _ in _states(robot, 4):
        plant.reset(pose, pose_dot)
        res = plant.residuals()
        assert res["connect"] < 1e-12, res
        assert res["loop"] < 1e-12, res
        assert res["velocity"] < 1e-12, res
        np.testing.assert_allclose(plant.theta, robot.inverse_kinematics(pose), atol=1e-13)


def test_loop_residual_is_the_loop_equation_on_mujoco_s_own_points(robot: Robot) -> None:
    # MuJoCo's bodies against the core: each elbow B_i is the midpoint of its two rod
    # bodies' origins (+-w along the hinge axis), each platform joint C_i the site joint{i}.
    plant = MujocoPlant(robot, friction=False)
    model, data = plant.model, plant.data
    for pose, pose_dot, _ in _states(robot, 3, seed=4):
        plant.reset(pose, pose_dot)
        rods = [
            0.5 * (data.xpos[model.body(f"rod{i}a").id] + data.xpos[model.body(f"rod{i}b").id])
            for i in range(1, 5)
        ]
        np.testing.assert_allclose(robot.elbows(plant.theta), rods, atol=1e-12)
        sites = [data.site_xpos[model.site(f"joint{i}").id] for i in range(1, 5)]
        np.testing.assert_allclose(sites, robot.platform_joints(pose), atol=1e-12)
    # Turn hinge 2 alone by 2 mrad: the loop residual is |C_2 - B_2| - l of the turned arm,
    # written from the robot file (conftest.ref_points), the other loops still closed.
    plant.reset(robot.home)
    q = int(model.jnt_qposadr[model.joint("theta2").id])
    theta = plant.theta.copy()
    theta[1] += 2e-3
    data.qpos[q] = theta[1]
    elbows, joints = ref_points(robot.params, robot.home, theta)
    want = abs(np.linalg.norm(joints[1] - elbows[1]) - robot.params["geometry.l"])
    assert want > 1e-4
    assert plant.residuals()["loop"] == pytest.approx(want, rel=1e-9)


def test_applied_joint_torque_is_the_core_friction_less_its_viscous_part(robot: Robot) -> None:
    # Viscous friction is MJCF damping; the rest (smoothed Coulomb, lam) is qfrc_applied,
    # written here from the robot file.
    p = robot.params
    plant = MujocoPlant(robot, lam=0.3)
    plant.reset(robot.home, np.array([0.2, -0.1, 0.3, 4.0]))
    th, w = plant.theta, plant.theta_dot
    coulomb = np.asarray(p["friction.coulomb"]) * np.tanh(w / p["friction.velocity_scale"])
    want = -(coulomb + 0.3 * (np.sin(th) - np.sin(w)))
    np.testing.assert_allclose(plant._joint_torque(), want, rtol=1e-13, atol=1e-15)
    with pytest.raises(ParameterError, match="lam"):
        MujocoPlant(robot, lam=-1.0)


def test_energy_equals_the_core_rigid_model(robot: Robot) -> None:
    plant = MujocoPlant(robot, friction=False)
    plant.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    for pose, pose_dot, _ in _states(robot, 5, seed=1):
        plant.reset(pose, pose_dot)
        kin, pot = robot.energy(plant.theta, plant.theta_dot, model="rigid", pose=pose)
        assert plant.data.energy[1] == pytest.approx(kin, rel=1e-12)
        assert plant.data.energy[0] == pytest.approx(pot, rel=1e-12)


def test_hard_constrained_mujoco_dynamics_equal_the_core(robot: Robot) -> None:
    """MuJoCo's own M, constraint Jacobian and bias forces, with the loop constraints hard
    (``J qacc = -Jdot qvel``), give the core's rigid forward dynamics."""
    plant = MujocoPlant(robot, friction=False)
    m, d = plant.model, plant.data
    eps = 1e-6
    for pose, pose_dot, tau in _states(robot, 3, seed=2):
        plant.reset(pose, pose_dot)
        qpos, qvel = d.qpos.copy(), d.qvel.copy()
        jac = []
        for sgn in (1.0, -1.0):
            q = qpos.copy()
            mujoco.mj_integratePos(m, q, qvel, sgn * eps)
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            jac.append(d.efc_J.reshape(d.nefc, m.nv).copy())
        jdot_v = (jac[0] - jac[1]) @ qvel / (2 * eps)
        d.qpos[:] = qpos
        d.ctrl[:] = tau
        mujoco.mj_forward(m, d)
        mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, mass)
        j = d.efc_J.reshape(d.nefc, m.nv)
        force = d.qfrc_actuator + d.qfrc_passive - d.qfrc_bias
        kkt = np.block([[mass, j.T], [j, np.zeros((d.nefc, d.nefc))]])
        sol = np.linalg.lstsq(kkt, np.concatenate([force, -jdot_v]), rcond=None)[0]
        theta_ddot = sol[: m.nv][plant._v_theta]
        core = robot.forward_dynamics(
            plant.theta, plant.theta_dot, tau, model="rigid", friction="none", pose=pose
        )
        np.testing.assert_allclose(theta_ddot, core, rtol=1e-6, atol=1e-6 * np.abs(core).max())


def test_loop_closure_stays_small_in_a_passive_drop(robot: Robot) -> None:
    plant = MujocoPlant(robot, friction=True)
    plant.reset()
    plant.step(np.zeros(4), 0.1)  # falls from rest under gravity, arms swinging
    res = plant.residuals()
    assert plant.pose[2] < robot.home[2] - 0.02  # it did move
    assert res["connect"] < 1e-7 and res["loop"] < 1e-7 and res["transmission"] < 1e-7, res


def test_rigid_inverse_dynamics_torques_reproduce_the_motion_open_loop(robot: Robot) -> None:
    traj = pick_and_place_cycle()
    n = round(0.05 / float(traj.t[1] - traj.t[0])) + 1  # 50 ms
    theta, theta_dot, theta_ddot = traj.joint_reference(robot)
    tau = robot.inverse_dynamics(
        theta[:n],
        theta_dot[:n],
        theta_ddot[:n],
        model="rigid",
        friction="none",
        pose=traj.pose[:n],
    )
    plant = MujocoPlant(robot, friction=False)
    res = run_open_loop(plant, traj.t[:n], tau, traj.pose[0], traj.pose_dot[0])
    moved = np.abs(theta[n - 1] - theta[0]).max()
    assert moved > 0.05  # the reference really moves in the window [rad]
    assert np.abs(res.theta - theta[:n]).max() < 5e-5  # drift [rad] (measured 7e-6)
    assert np.abs(res.pose[:, :3] - traj.pose[:n, :3]).max() < 1e-5  # [m] (measured 1.6e-6)
    assert res.residual.max() < 1e-7


def test_cli_export_mjcf_loads_in_mujoco(tmp_path) -> None:
    from typer.testing import CliRunner

    from schoenflies.cli import app

    out = tmp_path / "robot.xml"
    result = CliRunner().invoke(app, ["export-mjcf", str(out), "--x", "40", "--phi", "20"])
    assert result.exit_code == 0, result.output
    m = mujoco.MjModel.from_xml_path(str(out))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert np.abs(d.efc_pos).max() < 1e-12
    assert d.qpos[m.jnt_qposadr[m.joint("x").id]] == pytest.approx(0.04)
    assert schoenflies.__version__


def test_closed_loop_computed_torque_on_mujoco_matches_the_rigid_plant(robot: Robot) -> None:
    """``simulate(plant="mujoco")`` against ``simulate(plant="rigid")``: the paper's controller
    (lumped model, kp = 955, kd = 1000, lam = 0.5, the same core controller) at 4 kHz with
    zero-order hold over the whole test cycle, plant friction on both."""
    traj = pick_and_place_cycle(robot=robot)
    core = simulate(robot, traj, plant="rigid", drive="ideal")
    mj = simulate(robot, traj, plant="mujoco", drive="ideal")
    mc, mm = core.metrics, mj.metrics
    # The cycle is really tracked on both robots (measured: 0.76 mm prototype, 0.53 mm i4l).
    assert np.max(mc["peak_position_error_mm"]) < 1.0
    assert core.t[-1] == pytest.approx(traj.t[-1])
    # Measured: peak torques agree to 1e-5, pose errors to 0.1 %; ten times that is allowed.
    np.testing.assert_allclose(mm["peak_tau_Nm"], mc["peak_tau_Nm"], rtol=1e-4)
    np.testing.assert_allclose(
        mm["peak_position_error_mm"], mc["peak_position_error_mm"], rtol=0.01, atol=1e-3
    )
    assert mm["peak_orientation_error_deg"] == pytest.approx(
        mc["peak_orientation_error_deg"], rel=0.01
    )
    assert np.abs(mj.theta - core.theta).max() < 1e-5  # measured 8e-7 rad
    assert mj.options["max_loop_residual_m"] < 1e-7  # measured 3e-8 m


def test_animate_matplotlib_gif_and_png(robot: Robot, tmp_path) -> None:
    from PIL import Image

    from schoenflies.animate import animate

    gif, used = animate(robot, tmp_path / "c.gif", renderer="matplotlib", fps=20, duration=0.1)
    assert used == "matplotlib"
    with Image.open(gif) as im:
        assert im.n_frames == 3
    png, _ = animate(robot, tmp_path / "c.png", renderer="matplotlib", duration=0.1)
    with Image.open(png) as im:
        assert im.size[0] > 300


def test_animate_rejects_bad_output(robot: Robot, tmp_path) -> None:
    from schoenflies.animate import animate

    with pytest.raises(schoenflies.ParameterError, match="gif"):
        animate(robot, tmp_path / "c.avi")


#: Every sensor and actuator option (and the plant's own options), one at a time.
LOOP_OPTIONS = {
    "encoder": dict(encoder_counts=2**16),
    "difference": dict(velocity_estimator="difference"),
    "filtered": dict(velocity_estimator="filtered", velocity_cutoff=500.0),
    "sensor_delay": dict(sensor_delay=2),
    "angle_noise": dict(angle_noise=1e-5, seed=1),
    "delay": dict(delay=1),
    "torque_noise": dict(torque_noise=0.2, seed=4),
    "torque_limits": dict(torque_limits=None),  # per robot: TORQUE_LIMITS
    "initial_offset": dict(initial_offset=[1e-3, 0.0, 0.0, 0.01]),
    "plant_payload": dict(plant_payload=1.2),
    "plant_friction": dict(plant_friction={"coulomb": [0.05] * 4, "lambda": 0.2}),
}

#: Torque limits that clip the two most loaded joints of the test cycle to about 94 % of their
#: unclipped peak (prototype: 20.8 N m on joints 2 and 4; i4l: 33.2 N m on joints 3 and 4,
#: the carrier's limbs). The prototype's limits on the i4l (19.5 N m on joint 4, 59 % of its
#: peak) lose the cycle on every plant alike, rigid and MuJoCo: the actuator cannot hold
#: the carrier, a physical loss of tracking, not a plant defect.
TORQUE_LIMITS = {"prototype": [60.0, 19.5, 60.0, 19.5], "i4l": [60.0, 60.0, 31.5, 31.5]}
#: With every option at once the plant carries 1.2 kg (plant_payload): the i4l's carrier joints
#: then peak at 38.2 N m (two limbs hold the payload); below 35 N m the cycle is lost on every
#: plant. Clipped at 37 N m (97 %, some 1,500 clipped samples of 4,000) the plants agree to 4 %
#: in the peak joint error; harder clipping makes the loop bang-bang and amplifies the plants'
#: 1e-6 rad difference (36 N m: 11 %).
TORQUE_LIMITS_ALL = {"prototype": [60.0, 19.5, 60.0, 19.5], "i4l": [60.0, 60.0, 37.0, 37.0]}


def _loop_options(robot_name: str, name: str) -> dict:
    opts = dict(LOOP_OPTIONS[name])
    if "torque_limits" in opts:
        opts["torque_limits"] = TORQUE_LIMITS[robot_name]
    return opts


@pytest.mark.parametrize("name", list(LOOP_OPTIONS))
def test_every_loop_option_runs_on_mujoco_and_agrees_with_the_rigid_plant(
    robot: Robot, robot_name: str, name: str
) -> None:
    """The sensor chain and the actuator are the native loop's, whatever the plant: with the
    same option MuJoCo and the rigid plant agree as without (measured on both robots: peak
    torque to 5e-5, peak joint error to 0.04 %, theta to 4e-6 rad)."""
    # One option at a time on the ideal drive (exact sensing otherwise).
    opts = {"drive": "ideal", **_loop_options(robot_name, name)}
    traj = pick_and_place_cycle(robot=robot)
    core = simulate(robot, traj, plant="rigid", **opts)
    mj = simulate(robot, traj, plant="mujoco", **opts)
    mc, mm = core.metrics, mj.metrics
    np.testing.assert_allclose(mm["peak_tau_Nm"], mc["peak_tau_Nm"], rtol=1e-4)
    np.testing.assert_allclose(mm["peak_e_rad"], mc["peak_e_rad"], rtol=0.01)
    np.testing.assert_array_equal(mj.saturation, core.saturation)
    assert np.abs(mj.theta - core.theta).max() < 1e-5
    if name == "torque_limits":
        assert mj.saturation.sum() > 100
    if name in ("plant_payload", "plant_friction"):
        # The option reaches the MuJoCo model: without it the run differs.
        plain = simulate(robot, traj, plant="mujoco", drive="ideal")
        assert np.abs(plain.tau - mj.tau).max() > 1e-3


def test_all_options_at_once_run_on_all_three_plants(robot: Robot, robot_name: str) -> None:
    traj = pick_and_place_cycle(robot=robot)
    opts: dict = {}
    for name in LOOP_OPTIONS:
        opts.update(_loop_options(robot_name, name))
    opts["torque_limits"] = TORQUE_LIMITS_ALL[robot_name]
    runs = {p: simulate(robot, traj, plant=p, **opts) for p in ("rigid", "lumped", "mujoco")}
    for p, res in runs.items():
        assert np.all(np.isfinite(res.tau)) and res.saturation.sum() > 0, p
        assert np.all(np.abs(res.tau).max(axis=0) <= TORQUE_LIMITS_ALL[robot_name])
    # Heavy clipping, two delays and noise make this loop rough: the plants still agree in
    # the joint error to a few per cent (measured 2 % prototype, 4 % i4l).
    np.testing.assert_allclose(
        runs["mujoco"].metrics["peak_e_rad"], runs["rigid"].metrics["peak_e_rad"], rtol=0.1
    )
    with pytest.raises(ParameterError) as ei:
        simulate(robot, traj, plant="mujoco", control_rate=None)
    assert ei.value.key == "control_rate"
    with pytest.raises(ParameterError) as ei:
        simulate(robot, traj, plant="mujoco", substeps=2)
    assert ei.value.key == "substeps"


def test_a_mujoco_timestep_that_does_not_divide_the_period_is_refused(robot: Robot) -> None:
    from schoenflies.mujoco import MujocoPlant

    traj = pick_and_place_cycle(robot=robot, cpm=240.0)
    with pytest.raises(ParameterError, match="whole number of MuJoCo steps") as ei:
        simulate(robot, traj, plant=MujocoPlant(robot, timestep=1e-4))
    assert ei.value.key == "timestep"


def test_a_mujoco_plant_object_and_a_python_controller(robot: Robot) -> None:
    from schoenflies.mujoco import MujocoPlant

    traj = pick_and_place_cycle(robot=robot, cpm=240.0)

    # kp = 200 N m/rad: the i4l's carrier joints need it (at kp = 40 its joint error passes
    # 0.5 rad on the rigid plant and on MuJoCo alike).
    class PythonPD(schoenflies.Controller):
        def torque(self, t, theta, theta_dot, reference):
            return -200.0 * (theta - reference.theta_d) - 4.0 * (theta_dot - reference.theta_dot_d)

    plant = MujocoPlant(robot, timestep=2.5e-4 / 3)
    a = simulate(robot, traj, PythonPD(), plant=plant)
    b = simulate(robot, traj, schoenflies.PD(kp=200.0, kd=4.0), plant="mujoco")
    assert np.abs(a.tau - b.tau).max() <= 1e-12
    assert a.options["plant"] == "MujocoPlant" and a.options["max_loop_residual_m"] < 1e-6


@pytest.mark.parametrize("controller_follows", [False, True])
def test_a_payload_schedule_on_mujoco_agrees_with_the_rigid_plant(
    robot: Robot, controller_follows: bool
) -> None:
    """The pick-and-place schedule (1.5 kg over the out-stroke): MuJoCo's ``ee`` body takes the
    part's mass and inertia between control periods as the core's plant switches its mass
    model, and the two plants agree as with a fixed payload (measured on both robots: peak
    torque to 1.5e-5, peak joint error to 0.04 %, theta to 1e-6 rad), with the controller's
    model told the schedule or holding the robot's payload."""
    traj = pick_and_place_cycle(robot=robot)
    sched = schoenflies.PayloadSchedule.pick_and_place(traj, mass=1.5)
    opts = dict(drive="ideal", plant_payload=sched)
    if controller_follows:
        opts["controller_payload"] = sched
    core = simulate(robot, traj, plant="rigid", **opts)
    mj = simulate(robot, traj, plant="mujoco", **opts)
    mc, mm = core.metrics, mj.metrics
    np.testing.assert_allclose(mm["peak_tau_Nm"], mc["peak_tau_Nm"], rtol=1e-4)
    np.testing.assert_allclose(mm["peak_e_rad"], mc["peak_e_rad"], rtol=0.01)
    assert np.abs(mj.theta - core.theta).max() < 1e-5
    # The schedule reaches the MuJoCo model: a fixed 1.5 kg runs otherwise, and the payload's
    # jump shows in the torque at the place instant (half the cycle).
    fixed = simulate(robot, traj, plant="mujoco", drive="ideal", plant_payload=1.5)
    assert np.abs(fixed.tau - mj.tau).max() > 1e-2
    assert mj.options["max_loop_residual_m"] < 1e-7
    # A number where the plant takes a schedule (its fixed payload is the robot's).
    with pytest.raises(ParameterError) as ei:
        MujocoPlant(robot, payload=1.5)
    assert ei.value.key == "payload"
