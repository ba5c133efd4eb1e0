"""Robot kinematics against independent references (numpy re-implementation of Eq. 1-2,
finite differences), round trips over the workspace in all modes, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import schoenflies as sf
from conftest import random_poses, ref_points


def _fk_round_trip(robot, theta, poses, mode):
    """FK of IK is the pose; for the I4L-type platform in the modes other than the working
    mode, Newton from the hanging start may fail (an error) or find the transmission's other
    assembly: then that assembly must be true (IK of it gives theta back)."""
    if robot.platform.axis[2] == 1.0 or mode == robot.working_mode:
        back = robot.forward_kinematics(theta, mode=mode)
        assert np.max(np.abs(back - poses)) <= 1e-10
        return
    for t, p in zip(theta, poses, strict=True):
        try:
            back = robot.forward_kinematics(t, mode=mode)
        except sf.ConvergenceError:
            continue
        if np.max(np.abs(back - p)) > 1e-10:
            np.testing.assert_allclose(robot.inverse_kinematics(back, mode=mode), t, atol=1e-9)


@pytest.mark.parametrize("mode", sf.ALL_MODES)
def test_ik_residual_and_fk_round_trip_in_every_mode(robots, mode):
    robot = robots
    # 16 modes x 700 poses = 11,200 random poses (the Rust proptest adds 10,000 more).
    poses = random_poses(robot, 700, seed=hash(mode) % 2**32)
    m = robot.singularity_measures(poses, mode=mode)
    ok = m["reachable"] & (m["j_condition"] < 1e3) & (m["min_jtheta_normalized"] > 1e-2)
    assert ok.mean() > 0.95
    poses = poses[ok]
    theta = robot.inverse_kinematics(poses, mode=mode)
    link = robot.params["geometry.l"]
    for k in range(0, len(poses), 7):
        elbows, joints = ref_points(robot.params, poses[k], theta[k])
        assert np.max(np.abs(np.linalg.norm(joints - elbows, axis=1) - link)) <= 1e-12
    assert robot._model.mode_of(poses, theta) == [mode] * len(poses)
    _fk_round_trip(robot, theta, poses, mode)


@given(
    x=st.floats(-0.25, 0.25),
    y=st.floats(-0.15, 0.15),
    dz=st.floats(-0.08, 0.08),
    phi=st.floats(-3.0, 3.0),
    mode=st.sampled_from(sf.ALL_MODES),
)
def test_round_trip_property(robots, x, y, dz, phi, mode):
    robot = robots
    pose = np.array([x, y, robot.home[2] + dz, phi])
    m = robot.singularity_measures(pose, mode=mode)
    # A pose outside the well-conditioned workspace is not a case: hypothesis draws another
    # (a `return` here passed without reaching the assertion).
    assume(bool(m["reachable"] and m["j_condition"] < 1e3 and m["min_jtheta_normalized"] > 1e-2))
    theta = robot.inverse_kinematics(pose, mode=mode)
    _fk_round_trip(robot, theta[None], pose[None], mode)


def test_batch_equals_loop_bit_for_bit(robots):
    robot = robots
    poses = random_poses(robot, 50, seed=3)
    theta = robot.inverse_kinematics(poses)
    assert np.array_equal(theta, np.stack([robot.inverse_kinematics(p) for p in poses]))
    back = robot.forward_kinematics(theta)
    assert np.array_equal(back, np.stack([robot.forward_kinematics(t) for t in theta]))
    jb = robot.jacobians(poses)
    for k in (0, 17, 49):
        js = robot.jacobians(poses[k])
        for name in ("theta", "jx", "jtheta", "j", "j_slider", "j_carrier"):
            assert np.array_equal(getattr(jb, name)[k], getattr(js, name))
    td = np.random.default_rng(1).normal(size=(50, 4))
    beta = robot.bias(poses, td)
    assert np.array_equal(beta[5], robot.bias(poses[5], td[5]))
    ref = robot.joint_reference(poses, td, td)
    single = robot.joint_reference(poses[9], td[9], td[9])
    for a, b in zip(ref, single, strict=True):
        assert np.array_equal(a[9], b)


def _fk(robot, theta, guess):
    return robot.forward_kinematics(theta, guess=guess)


@pytest.mark.parametrize("k", range(4))
def test_jacobians_against_central_differences(robots, k):
    robot = robots
    pose = random_poses(robot, 4, seed=11)[k]
    jac = robot.jacobians(pose)
    eps = 1e-6
    p = robot.params
    axis = np.asarray(p["platform.axis"]) / np.linalg.norm(p["platform.axis"])

    def slider_centre(x):  # written from the robot file: p + (offset + h phi / 2 pi) axis
        return x[:3] + (p["platform.offset"] + p["platform.lead"] * x[3] / (2 * np.pi)) * axis

    for j in range(4):
        d = np.zeros(4)
        d[j] = eps
        fp, fm = _fk(robot, jac.theta + d, pose), _fk(robot, jac.theta - d, pose)
        col = (fp - fm) / (2 * eps)
        np.testing.assert_allclose(jac.j[:, j], col, rtol=1e-6, atol=1e-8)
        slide = (slider_centre(fp) - slider_centre(fm)) / (2 * eps)
        np.testing.assert_allclose(jac.j_slider[:, j], slide, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(jac.j_carrier[:, j], col[:3], rtol=1e-6, atol=1e-8)

    # J_x and J_theta from the reference loop constraints Phi_i = |C_i - B_i|^2 / 2.
    def phi(p, t):
        e, c = ref_points(robot.params, p, t)
        return 0.5 * np.sum((c - e) ** 2, axis=1)

    for c in range(4):
        d = np.zeros(4)
        d[c] = eps
        np.testing.assert_allclose(
            jac.jx[:, c],
            (phi(pose + d, jac.theta) - phi(pose - d, jac.theta)) / (2 * eps),
            atol=1e-9,
        )
        dt = (phi(pose, jac.theta + d) - phi(pose, jac.theta - d)) / (2 * eps)
        expect = np.zeros(4)
        expect[c] = -jac.jtheta[c]
        np.testing.assert_allclose(dt, expect, atol=1e-9)


def test_bias_and_joint_reference_against_differences(robots):
    robot = robots
    pose = robot.home + np.array([0.12, 0.05, -0.03, 0.9])
    jac = robot.jacobians(pose)
    td = np.array([1.5, -2.0, 0.7, 2.5])
    tdd = np.array([10.0, -5.0, 3.0, 8.0])
    h = 1e-4

    # theta(t) = theta + td t + tdd t^2 / 2; pose(t) by forward geometry.
    def pose_at(t):
        return _fk(robot, jac.theta + td * t + 0.5 * tdd * t * t, pose)

    p1, p0, pm = pose_at(h), pose, pose_at(-h)
    pose_ddot = (p1 - 2 * p0 + pm) / h**2
    beta = robot.bias(pose, td)
    np.testing.assert_allclose(jac.jx @ pose_ddot, jac.jtheta * tdd + beta, rtol=1e-5, atol=1e-5)
    th, thd, thdd = robot.joint_reference(pose, jac.j @ td, pose_ddot)
    np.testing.assert_allclose(th, jac.theta, atol=1e-12)
    np.testing.assert_allclose(thd, td, atol=1e-9)
    np.testing.assert_allclose(thdd, tdd, rtol=1e-4, atol=1e-3)


def test_jacobians_from_theta(robot):
    pose = robot.home + np.array([0.05, 0.02, 0.01, -0.4])
    a = robot.jacobians(pose)
    b = robot.jacobians(theta=a.theta)
    np.testing.assert_allclose(b.j, a.j, atol=1e-10)
    with pytest.raises(sf.ParameterError, match="exactly one"):
        robot.jacobians()


def test_unreachable_pose_names_limb_and_sample(robot):
    poses = np.tile(robot.home, (5, 1))
    poses[3, 0] = 2.0  # 2 m off to +x
    with pytest.raises(sf.UnreachablePoseError) as ei:
        robot.inverse_kinematics(poses)
    e = ei.value
    assert e.sample == 3
    assert e.limb in (1, 2, 3, 4)
    assert f"limb {e.limb}" in str(e) and "sample 3" in str(e)
    assert "2.000000 m" in str(e)
    assert isinstance(e, ValueError) and isinstance(e, sf.SchoenfliesError)


def test_non_finite_and_bad_shapes(robot):
    with pytest.raises(sf.ParameterError, match="non-finite") as ei:
        robot.inverse_kinematics([0.0, np.nan, -0.5, 0.0])
    assert ei.value.sample == 0
    with pytest.raises(sf.ParameterError, match=r"shape \(4,\) or \(N, 4\)"):
        robot.inverse_kinematics([0.0, 0.0, -0.5])
    with pytest.raises(sf.ParameterError, match="array of numbers"):
        robot.inverse_kinematics(["a", "b", "c", "d"])
    with pytest.raises(sf.ParameterError, match="mode"):
        robot.inverse_kinematics(robot.home, mode="++")
    with pytest.raises(sf.ParameterError, match="guess"):
        robot.forward_kinematics(np.zeros((2, 4)), guess=np.zeros((3, 4)))
    with pytest.raises(sf.ParameterError, match="theta_dot"):
        robot.bias(np.tile(robot.home, (2, 1)), np.zeros((3, 4)))
    with pytest.raises(sf.ParameterError, match="non-finite"):
        robot.bias(robot.home, [np.inf, 0, 0, 0])


def _boundary_pose(robot):
    lo, hi = robot.home[2] - 1.0, robot.home[2]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        try:
            robot.inverse_kinematics([0.0, 0.0, mid, 0.0])
            hi = mid
        except sf.UnreachablePoseError:
            lo = mid
    return np.array([0.0, 0.0, hi, 0.0])


def test_singular_pose_raises_singularity_error(robot):
    pose = _boundary_pose(robot)
    with pytest.raises(sf.SingularityError, match="serial") as ei:
        robot.jacobians(pose)
    assert ei.value.limb in (1, 2, 3, 4)
    assert ei.value.value < robot.singularity_thresholds["serial"]
    with pytest.raises(sf.SingularityError):
        robot.joint_reference(pose, np.zeros(4), np.zeros(4))
    m = robot.singularity_measures(pose)
    assert m["min_jtheta_normalized"] < 1e-6  # measures never raise


def test_fk_never_returns_a_wrong_pose(robot):
    # Joint angles of another working mode: FK must refuse, not answer.
    theta = robot.inverse_kinematics(robot.home, mode="+-+-")
    with pytest.raises(sf.WorkingModeError, match="limb"):
        robot.forward_kinematics(theta)
    assert np.allclose(robot.forward_kinematics(theta, mode="+-+-"), robot.home, atol=1e-10)
    with pytest.raises((sf.ConvergenceError, sf.WorkingModeError, sf.SingularityError)):
        robot.forward_kinematics([3.0, 3.0, 3.0, 3.0])


def test_default_mode_is_elbows_out_without_crossing(robot):
    d = robot.describe_mode()
    assert d.mode == "-+-+" == robot.working_mode
    assert all(lm.outboard for lm in d.limbs)
    assert not d.crossing and not d.collision
    coplanar = {p.limbs for p in d.pairs if p.coplanar}
    assert coplanar == {(1, 4), (2, 3)}
    # The paper's label "--++" in our sign convention crosses arms 2 and 3 (DESIGN §3).
    crossed = robot.describe_mode(mode="--++")
    assert crossed.crossing
    assert {p.limbs for p in crossed.pairs if p.crossing} == {(2, 3)}
    assert "outboard" in str(d) and "CROSSING" in str(crossed)


def test_default_mode_is_the_only_clear_one_and_well_conditioned(robot):
    # At home only "-+-+" has no crossing or colliding arms; along the workspace box its
    # conditioning is within 5 % of the best of all 16 modes (most of which cross).
    clear = [m for m in sf.ALL_MODES if not robot.describe_mode(mode=m).collision]
    assert clear == ["-+-+"]
    poses = random_poses(robot, 200, seed=5)
    conds = {
        m: np.nanmedian(robot.singularity_measures(poses, mode=m)["j_condition"])
        for m in sf.ALL_MODES
    }
    assert conds["-+-+"] <= min(conds.values()) * 1.05


def test_workspace_map(robot):
    w = robot.workspace(resolution=0.05)
    assert w.usable.shape == (3, w.y.size, w.x.size)
    assert w.usable.any() and not w.usable.all()
    assert np.all(w.usable <= w.reachable)
    k = np.argmin(np.abs(w.z - robot.home[2]))
    ix, iy = np.argmin(np.abs(w.x)), np.argmin(np.abs(w.y))
    assert w.usable[k, iy, ix]
    assert (w.area() > 0.1).all()
    fig = w.plot()
    assert fig.axes[0].get_xlabel() == "x [mm]"
    with pytest.raises(sf.ParameterError, match="resolution"):
        robot.workspace(resolution=0.0)
    with pytest.raises(sf.ParameterError, match="increasing"):
        robot.workspace(x=(0.1, -0.1))


def test_platform_transmission_from_the_core_against_the_robot_file(robots):
    """The native transmission (what Python's drawing, MJCF and MuJoCo plant read) against
    numpy formulas written from the robot file, and its rates against central differences."""
    robot = robots
    p = robot.params
    pf = robot.platform
    axis = np.asarray(p["platform.axis"], dtype=float)
    np.testing.assert_allclose(pf.axis, axis / np.linalg.norm(axis), atol=1e-15)
    assert pf.kind == p["platform.kind"]
    assert pf.lead == pytest.approx(p["platform.lead"] / (2 * np.pi), rel=1e-15)
    assert pf.offset == p["platform.offset"]
    assert pf.phi_limits == (p["platform.phi_min"], p["platform.phi_max"])
    assert pf.slider == tuple(s == "slider" for s in p["limb.platform"])
    g = np.asarray(p["limb.attach_angle"])
    r = p["geometry.r"]
    np.testing.assert_allclose(
        pf.attach, np.column_stack([r * np.cos(g), r * np.sin(g), np.zeros(4)]), atol=1e-15
    )

    poses = random_poses(robot, 50, seed=5)
    travel = p["platform.offset"] + p["platform.lead"] * poses[:, 3] / (2 * np.pi)
    np.testing.assert_allclose(robot.slider_travel(poses), travel, atol=1e-14)
    assert isinstance(robot.slider_travel(poses[0]), float)
    np.testing.assert_allclose(
        robot.slider_centre(poses), poses[:, :3] + travel[:, None] * pf.axis, atol=1e-14
    )
    joints = robot.platform_joints(poses)
    assert joints.shape == (50, 4, 3) and robot.platform_joints(poses[0]).shape == (4, 3)
    for k in range(50):
        _, ref = ref_points(p, poses[k], np.zeros(4))
        np.testing.assert_allclose(joints[k], ref, atol=1e-14)

    rng = np.random.default_rng(3)
    eps = 1e-6
    for k in range(5):
        v = rng.normal(size=4)
        fd = robot.platform_joints(poses[k] + eps * v) - robot.platform_joints(poses[k] - eps * v)
        np.testing.assert_allclose(robot.platform_joint_velocities(v), fd / (2 * eps), atol=1e-9)
        fd = robot.slider_travel(poses[k] + eps * v) - robot.slider_travel(poses[k] - eps * v)
        assert robot.slider_travel_rate(v) == pytest.approx(fd / (2 * eps), abs=1e-9)


def test_arm_frames_from_the_core_against_the_robot_file(robots):
    robot = robots
    p = robot.params
    frames = robot.arm_frames
    for i in range(4):
        pan, tilt = p["limb.pan"][i], p["limb.tilt"][i]
        rz = np.array([[np.cos(pan), -np.sin(pan), 0], [np.sin(pan), np.cos(pan), 0], [0, 0, 1]])
        ry = np.array(
            [[np.cos(tilt), 0, np.sin(tilt)], [0, 1, 0], [-np.sin(tilt), 0, np.cos(tilt)]]
        )
        np.testing.assert_allclose(frames[i], rz @ ry, atol=1e-15)
    # u_i is the hinge axis: the elbow moves perpendicular to it for every theta.
    _, elbows, _ = robot.loop_geometry(robot.home)
    bases = np.asarray(p["limb.base"])
    np.testing.assert_allclose(np.einsum("ij,ij->i", elbows - bases, robot.arm_axes), 0, atol=1e-14)


def test_elbows_from_the_core_against_the_robot_file(robots):
    # Any angles (no geometry solved), against Eq. 1b written from the robot file.
    robot = robots
    theta = np.random.default_rng(8).uniform(-np.pi, np.pi, (40, 4))
    got = robot.elbows(theta)
    assert got.shape == (40, 4, 3) and robot.elbows(theta[0]).shape == (4, 3)
    for k in range(40):
        ref, _ = ref_points(robot.params, robot.home, theta[k])
        np.testing.assert_allclose(got[k], ref, atol=1e-14)
    # At a solved configuration they are the loop geometry's elbows.
    th, elbows, _ = robot.loop_geometry(robot.home)
    np.testing.assert_allclose(robot.elbows(th), elbows, atol=1e-15)
    bad = theta[:3].copy()
    bad[1, 2] = np.inf
    with pytest.raises(sf.ParameterError, match=r"^theta has a non-finite .* sample 1$"):
        robot.elbows(bad)
    with pytest.raises(sf.ParameterError, match=r"shape \(4,\) or \(N, 4\)"):
        robot.elbows(np.zeros(5))


@pytest.mark.parametrize(
    "call",
    [
        lambda r, x: r.platform_joints(x),
        lambda r, x: r.slider_centre(x),
        lambda r, x: r.slider_travel(x),
        lambda r, x: r.slider_travel_rate(x),
        lambda r, x: r.platform_joint_velocities(x),
    ],
)
def test_platform_functions_reject_bad_input(robot, call):
    bad = np.tile(robot.home, (3, 1))
    bad[2, 3] = np.nan
    with pytest.raises(sf.ParameterError, match=r"^pose(_dot)? has a non-finite .* sample 2$"):
        call(robot, bad)
    with pytest.raises(sf.ParameterError, match=r"shape \(4,\) or \(N, 4\)"):
        call(robot, np.zeros(3))


def test_the_verdict_table_is_the_core_s_and_a_clearance_names_both_arms(robot):
    from schoenflies.robot import VERDICTS, VERDICTS_WITH_LIMB

    assert VERDICTS[0] == "usable" and VERDICTS[8] == "arms too close" and len(VERDICTS) == 10
    assert VERDICTS_WITH_LIMB == (2, 4, 7, 8, 9)
    # A clearance below every arm distance at home but above the closest approach of some
    # pair on a grid around it: home stays usable, the closest pose fails on the first pair
    # (in the core's order) that is too close, and both arms are named.
    grid = np.linspace(-0.3, 0.3, 13)
    poses = np.array([robot.home + [x, y, z, 0.0] for x in grid for y in grid for z in (-0.1, 0.1)])
    poses = poses[robot.usable(poses).usable]
    dist = robot.arm_distances(robot.inverse_kinematics(poses))
    home_min = float(robot.arm_distances(robot.inverse_kinematics(robot.home)).min())
    k = int(np.argmin(dist.min(axis=1)))
    assert dist[k].min() < 0.8 * home_min
    clearance = 0.9 * home_min
    tight = robot.replace({"limits.arm_clearance": clearance})
    u = tight.usable(poses[k])
    a, b = sf.robot._ARM_PAIRS[int(np.argmax(dist[k] < clearance))]
    assert u.reason == 8 and (u.limb, u.other) == (a, b), (u.limb, u.other)
    assert u.value == pytest.approx(dist[k][int(np.argmax(dist[k] < clearance))])
    text = u.describe(0)
    assert f"arms {a} and {b}" in text and "< limits.arm_clearance" in text, text


def test_elbow_velocities_match_finite_differences(robots: sf.Robot) -> None:
    """The core's Bdot_i = theta_dot_i t_i against central differences of the elbows B_i
    along a pose path moving with pose_dot (theta_dot from the core's J, i.e. d theta/dt);
    bad inputs get the project's errors."""
    pose = robots.home + np.array([0.02, -0.01, 0.015, 0.3])
    pose_dot = np.array([0.3, -0.2, 0.1, 2.0])
    _, theta_dot, _ = robots.joint_reference(pose, pose_dot, np.zeros(4))
    h = 1e-6
    _, b_plus, _ = robots.loop_geometry(pose + h * pose_dot)
    _, b_minus, _ = robots.loop_geometry(pose - h * pose_dot)
    fd = (b_plus - b_minus) / (2 * h)
    v = robots.elbow_velocities(pose, theta_dot)
    assert v.shape == (4, 3)
    np.testing.assert_allclose(v, fd, atol=1e-7)
    batch = robots.elbow_velocities(np.stack([pose, pose]), np.stack([theta_dot, 2 * theta_dot]))
    np.testing.assert_allclose(batch[1], 2 * v, rtol=1e-14)
    with pytest.raises(sf.ParameterError, match="theta_dot"):
        robots.elbow_velocities(np.stack([pose, pose]), theta_dot[None])
    with pytest.raises(sf.SchoenfliesError, match="theta_dot"):
        robots.elbow_velocities(pose, [np.nan, 0.0, 0.0, 0.0])


def test_platform_gearing_follows_the_robot_files_axis(robots: sf.Robot) -> None:
    """The core names the transmission from `platform.axis` of the robot file: vertical is the
    seed's screw pair (Heli4-type), horizontal the rack and pinion (I4L-type)."""
    axis = np.asarray(robots.params["platform.axis"], dtype=float)
    pf = robots.platform
    if abs(axis[2]) == 1.0:
        assert (pf.gearing, pf.architecture) == ("screw pair", "Heli4-type")
    else:
        assert abs(axis[2]) < 1e-12
        assert (pf.gearing, pf.architecture) == ("rack and pinion", "I4L-type")
