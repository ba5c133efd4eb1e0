"""Tests of schoenflies.trajectory: continuity, exact derivatives, dimensions, checks, I/O."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from schoenflies.errors import ParameterError, TrajectoryError, UnreachablePoseError
from schoenflies.robot import Usability
from schoenflies.trajectory import (
    DEFAULT_CENTRE,
    MOTION_LAWS,
    CartesianTrajectory,
    check,
    from_csv,
    from_waypoints,
    pick_and_place_cycle,
)

LAWS = sorted(MOTION_LAWS)


def cycloid(s: float) -> float:
    """Independent copy of the cycloidal law (B&M eq. 2.34)."""
    return s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi)


def default_lift_duration(stroke: float, length: float = 0.305, height: float = 0.025) -> float:
    """T_v of the default cycle (blend = height / 2, symmetric law: sigma = 1/2)."""
    r = math.sqrt(height / length)
    return r / (1.0 + r) * stroke


def first_grid_time_after(t_star: float, dt: float) -> float:
    return math.floor(t_star / dt + 1.0) * dt


# ---------------------------------------------------------------------------------------------
# A tiny fake robot with analytically known bad regions
# ---------------------------------------------------------------------------------------------


class FakeRobot:
    """Reachable for z <= z_max (limb 1) and horizontal radius <= rho_max (limb 2); a
    parallel singularity on the plane x = x_sing, a serial one (limb 3) on y = y_sing;
    joint 4 follows phi and is limited to +-1 rad."""

    def __init__(self, z_max=-0.3, rho_max=0.4, x_sing=1.0, y_sing=1.0, home=None):
        self.singularity_thresholds = {"parallel": 0.01, "serial": 0.01}
        self.joint_limits = (np.array([-2.0, -2, -2, -1]), np.array([2.0, 2, 2, 1]))
        self.z_max, self.rho_max, self.x_sing, self.y_sing = z_max, rho_max, x_sing, y_sing
        self.home = np.array([0.0, 0.0, -0.5, 0.0] if home is None else home)
        self.calls = {"inverse_kinematics": 0, "singularity_measures": 0, "usable": 0}

    def inverse_kinematics(self, pose):
        self.calls["inverse_kinematics"] += 1
        pose = np.atleast_2d(pose)
        high = pose[:, 2] > self.z_max
        wide = np.hypot(pose[:, 0], pose[:, 1]) > self.rho_max
        bad = high | wide
        if np.any(bad):
            k = int(np.argmax(bad))
            raise UnreachablePoseError(
                f"pose {k} unreachable", sample=k, limb=1 if high[k] else 2, value=pose[k]
            )
        return np.column_stack([pose[:, 0] / 0.3, pose[:, 1] / 0.3, pose[:, 2] + 1.0, pose[:, 3]])

    def singularity_measures(self, pose):
        self.calls["singularity_measures"] += 1
        pose = np.atleast_2d(pose)
        det = np.abs(pose[:, 0] - self.x_sing)
        jt = np.abs(pose[:, 1] - self.y_sing)
        return {
            "det_jx_normalized": det,
            "min_jtheta_normalized": jt,
            "min_jtheta_limb": np.full(len(pose), 3.0),
            "j_condition": 1.0 / np.minimum(det, jt),
        }

    def usable(self, pose, parallel=None, serial=None, condition=None, max_jump=None):
        """The verdict per pose, in the core's order of criteria (unreachable, serial,
        parallel, condition, joint limit; then the jump from the previous sample)."""
        self.calls["usable"] += 1
        pose = np.atleast_2d(pose)
        n = len(pose)
        th = self.singularity_thresholds
        parallel = th["parallel"] if parallel is None else parallel
        serial = th["serial"] if serial is None else serial
        condition = math.inf if condition is None else condition
        max_jump = math.inf if max_jump is None else max_jump
        high = pose[:, 2] > self.z_max
        wide = np.hypot(pose[:, 0], pose[:, 1]) > self.rho_max
        det = np.abs(pose[:, 0] - self.x_sing)
        jt = np.abs(pose[:, 1] - self.y_sing)
        cond = 1.0 / np.minimum(det, jt)
        theta = np.column_stack([pose[:, 0] / 0.3, pose[:, 1] / 0.3, pose[:, 2] + 1.0, pose[:, 3]])
        lo, hi = self.joint_limits
        outside = (theta < lo) | (theta > hi)
        step = np.vstack([np.zeros((1, 4)), np.abs(np.diff(theta, axis=0))])
        reason, limb, value = np.zeros(n, np.int64), np.zeros(n, np.int64), np.full(n, np.nan)
        # Lowest priority first: a higher one overwrites it.
        criteria = [
            (np.any(step > max_jump, axis=1), 9, np.argmax(step > max_jump, axis=1) + 1, 0.0),
            (np.any(outside, axis=1), 7, np.argmax(outside, axis=1) + 1, None),
            (~(cond <= condition), 5, 0, cond),
            (~(det >= parallel), 3, 0, det),
            (~(jt >= serial), 4, 3, jt),
            (high | wide, 2, np.where(high, 1, 2), np.nan),
        ]
        for bad, code, lb, v in criteria:
            reason[bad] = code
            limb[bad] = np.broadcast_to(lb, n)[bad]
            if v is None:  # the joint angle of the limited joint
                v = theta[np.arange(n), np.clip(limb - 1, 0, 3)]
            value[bad] = np.broadcast_to(v, n)[bad]
        lo, hi = self.joint_limits
        criteria = {"parallel": parallel, "serial": serial, "theta_min": lo, "theta_max": hi}
        if math.isfinite(condition):
            criteria["condition"] = condition
        return Usability(reason == 0, reason, limb, value, criteria)

    def joint_reference(self, pose, pose_dot, pose_ddot):
        scale = np.array([1 / 0.3, 1 / 0.3, 1.0, 1.0])
        return self.inverse_kinematics(pose), pose_dot * scale, pose_ddot * scale


# ---------------------------------------------------------------------------------------------
# The test cycle: continuity, derivatives, dimensions
# ---------------------------------------------------------------------------------------------


def assert_continuous(traj: CartesianTrajectory, tol: float = 1e-9) -> None:
    """Left and right limits agree at every junction (evaluated exactly, not sampled)."""
    for tj in traj.junctions:
        left = traj.sample(tj, side="left")
        right = traj.sample(tj, side="right")
        for name, a, b in zip(("pose", "pose_dot", "pose_ddot"), left, right, strict=True):
            assert np.max(np.abs(a - b)) <= tol, f"{name} jumps at t = {tj} s: {a} vs {b}"


def assert_wraps(traj: CartesianTrajectory, tol: float = 1e-9) -> None:
    """The end of a cycle joins the start of the next: same pose, velocity, acceleration."""
    end = traj.sample(traj.t[-1], side="left")
    start = traj.sample(traj.t[0], side="right")
    for a, b in zip(end, start, strict=True):
        assert np.max(np.abs(a - b)) <= tol


def assert_exact_derivatives(traj: CartesianTrajectory, h: float = 1e-6) -> None:
    """Central finite differences of the evaluator equal the analytic derivatives (away from
    the junctions by 2 h: the jerk of the cycloidal and quintic laws jumps there)."""
    t = np.linspace(traj.t[0] + 2 * h, traj.t[-1] - 2 * h, 997)
    if len(traj.junctions):
        t = t[np.min(np.abs(t[:, None] - traj.junctions[None, :]), axis=1) > 2 * h]
    p_plus, v_plus, _ = traj.sample(t + h)
    p_minus, v_minus, _ = traj.sample(t - h)
    _, v, a = traj.sample(t)
    vel_scale = max(1.0, np.max(np.abs(v)))
    acc_scale = max(1.0, np.max(np.abs(a)))
    np.testing.assert_allclose((p_plus - p_minus) / (2 * h), v, atol=1e-6 * vel_scale)
    np.testing.assert_allclose((v_plus - v_minus) / (2 * h), a, atol=1e-5 * acc_scale)


@pytest.mark.parametrize("law", LAWS)
def test_default_cycle_continuous_everywhere(law):
    traj = pick_and_place_cycle(motion_law=law, cycles=3)
    assert len(traj.junctions) > 10
    assert_continuous(traj)
    assert_wraps(traj)


def test_default_cycle_junctions_are_where_the_motion_law_changes():
    traj = pick_and_place_cycle()
    period = 0.5
    t_v = default_lift_duration(period / 2)
    expected = [0.0, t_v / 2, t_v, 0.25 - t_v, 0.25 - t_v / 2, 0.25]
    expected += [period / 2 + e for e in expected[1:]]
    np.testing.assert_allclose(traj.junctions, expected, atol=1e-12)


def test_acceleration_is_not_trivially_continuous():
    """The junction test is not vacuous: a naive piecewise law would jump; here the one-sided
    limits exist and the acceleration away from junctions is large."""
    traj = pick_and_place_cycle()
    assert traj.summary()["peak_acceleration"] > 40.0
    # Inside the lift the acceleration is the cycloid's: 2 pi h / T_v^2 at a quarter.
    t_v = default_lift_duration(0.25)
    _, _, acc = traj.sample(t_v / 4)
    assert acc[2] == pytest.approx(2 * math.pi * 0.025 / t_v**2, rel=1e-12)


@pytest.mark.parametrize("law", LAWS)
def test_samples_are_the_evaluator(law):
    traj = pick_and_place_cycle(motion_law=law, rotation=math.pi / 2, dwell=0.03)
    pose, vel, acc = traj.sample(traj.t)
    np.testing.assert_array_equal(pose, traj.pose)
    np.testing.assert_array_equal(vel, traj.pose_dot)
    np.testing.assert_array_equal(acc, traj.pose_ddot)


@pytest.mark.parametrize("law", LAWS)
def test_derivatives_are_exact(law):
    assert_exact_derivatives(pick_and_place_cycle(motion_law=law, rotation=1.0, dwell=0.02))


def test_sampled_derivatives_match_finite_differences_of_samples():
    traj = pick_and_place_cycle(sample_rate=20000.0)
    dt = traj.t[1] - traj.t[0]
    fd_v = (traj.pose[2:] - traj.pose[:-2]) / (2 * dt)
    fd_a = (traj.pose[2:] - 2 * traj.pose[1:-1] + traj.pose[:-2]) / dt**2
    np.testing.assert_allclose(fd_v, traj.pose_dot[1:-1], atol=2e-5)
    # The jerk of the cycloid jumps at the junctions: there the second difference is off by
    # about jerk * dt / 6 (~0.1 m/s^2 at 20 kHz); elsewhere it is O(dt^2).
    np.testing.assert_allclose(fd_a, traj.pose_ddot[1:-1], atol=0.2)


def test_default_cycle_dimensions_and_period():
    traj = pick_and_place_cycle()
    s = traj.summary()
    assert traj.period == pytest.approx(0.5, abs=1e-15)
    assert traj.t[0] == 0.0
    assert traj.t[-1] == pytest.approx(0.5, abs=1e-15)
    assert len(traj) == 2001  # 4000 Hz, both ends included
    assert s["rise"] == pytest.approx(0.025, abs=1e-15)
    assert s["span"] == pytest.approx(0.305, abs=1e-15)
    # Pick and place at the centre height, symmetric about the centre, top at +height.
    np.testing.assert_allclose(traj.pose[0], DEFAULT_CENTRE + [-0.1525, 0, 0, 0], atol=1e-15)
    place, _, _ = traj.sample(0.25)
    np.testing.assert_allclose(place, DEFAULT_CENTRE + [0.1525, 0, 0, 0], atol=1e-15)
    assert traj.pose[:, 2].min() == pytest.approx(DEFAULT_CENTRE[2], abs=1e-15)
    assert traj.pose[:, 2].max() == pytest.approx(DEFAULT_CENTRE[2] + 0.025, abs=1e-15)
    np.testing.assert_array_equal(traj.pose[:, 1], 0.0)
    # Out and back: 2 (305 + 2 * 25) mm minus what the rounded corners cut.
    assert 0.69 < s["path_length"] < 0.71


def test_lift_is_vertical_until_the_blend():
    traj = pick_and_place_cycle(blend=0.005)
    p, _, _ = traj.sample(np.linspace(0.0, 0.25, 5001))
    early = p[:, 2] < DEFAULT_CENTRE[2] + 0.020 - 1e-12
    going_up = np.arange(len(p)) < np.argmax(p[:, 2])
    np.testing.assert_array_equal(p[early & going_up, 0], -0.1525)


@pytest.mark.parametrize("cpm", [30.0, 120.0, 150.0])
def test_period_and_cycles(cpm):
    traj = pick_and_place_cycle(cpm=cpm, cycles=2, dt=1e-3)
    assert traj.period == pytest.approx(60.0 / cpm, rel=1e-15)
    assert traj.t[-1] == pytest.approx(2 * 60.0 / cpm, rel=1e-15)
    one, _, _ = traj.sample(0.3 * traj.period)
    two, _, _ = traj.sample(1.3 * traj.period)
    np.testing.assert_allclose(one, two, atol=1e-14)


def test_rotation_reaches_its_target_and_returns():
    traj = pick_and_place_cycle(rotation=math.pi / 2, centre=[0.01, 0.02, -0.48, 0.1])
    p0, _, _ = traj.sample(0.0)
    p1, v1, a1 = traj.sample(0.25)
    p2, _, _ = traj.sample(0.5)
    assert p0[3] == pytest.approx(0.1 - math.pi / 4, abs=1e-15)
    assert p1[3] - p0[3] == pytest.approx(math.pi / 2, abs=1e-14)
    assert p2[3] == pytest.approx(p0[3], abs=1e-14)
    assert v1[3] == pytest.approx(0.0, abs=1e-12) and a1[3] == pytest.approx(0.0, abs=1e-9)


def test_direction_and_dwell():
    traj = pick_and_place_cycle(direction=math.pi / 2, dwell=0.05)
    place, _, _ = traj.sample(0.2)
    np.testing.assert_allclose(place[:3], DEFAULT_CENTRE[:3] + [0, 0.1525, 0], atol=1e-15)
    # At rest during the dwell at place and at pick.
    for t in (0.2, 0.22, 0.25, 0.45, 0.48, 0.5):
        _, v, a = traj.sample(t)
        np.testing.assert_allclose(v, 0.0, atol=1e-12)
        np.testing.assert_allclose(a, 0.0, atol=1e-9)
    assert_continuous(traj)


def test_centre_from_robot_home():
    robot = FakeRobot(home=[0.05, -0.02, -0.47, 0.0])
    traj = pick_and_place_cycle(robot=robot)
    assert traj.pose[:, 2].min() == pytest.approx(-0.47, abs=1e-15)
    np.testing.assert_allclose(traj.meta["centre"], robot.home)


@settings(max_examples=60, deadline=None)
@given(
    cpm=st.floats(10.0, 240.0),
    length=st.floats(0.0, 0.5),
    height=st.floats(0.0, 0.1),
    dwell_fraction=st.floats(0.0, 0.9),
    rotation=st.floats(-math.pi, math.pi),
    blend_fraction=st.floats(0.0, 1.0),
    law=st.sampled_from(LAWS),
)
def test_cycle_properties(cpm, length, height, dwell_fraction, rotation, blend_fraction, law):
    period = 60.0 / cpm
    traj = pick_and_place_cycle(
        cpm=cpm,
        length=length,
        height=height,
        dwell=dwell_fraction * period / 2,
        rotation=rotation,
        blend=blend_fraction * height,
        motion_law=law,
        cycles=2,
        dt=period / 400,
    )
    assert traj.period == pytest.approx(period, rel=1e-14)
    assert_continuous(traj, tol=1e-9 * max(1.0, 1.0 / period**2))
    assert_wraps(traj, tol=1e-9 * max(1.0, 1.0 / period**2))
    # Exact dimensions, evaluated where the lift ends and at the place point (the top may be
    # reached only for an instant, between samples, when the lift is capped).
    top, _, _ = traj.sample(traj.meta["lift_duration"])
    place, _, _ = traj.sample(period / 2)
    assert top[2] - traj.pose[0, 2] == pytest.approx(height, abs=1e-14)
    assert np.linalg.norm(place[:2] - traj.pose[0, :2]) == pytest.approx(length, abs=1e-14)
    s = traj.summary()
    assert s["rise"] <= height + 1e-14 and s["span"] <= length + 1e-14
    assert s["rotation"] == pytest.approx(abs(rotation), rel=1e-13, abs=1e-14)
    place, v, _ = traj.sample(period / 2 - traj.meta["dwell"])
    assert place[3] - traj.pose[0, 3] == pytest.approx(rotation, abs=1e-13)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    # The path never goes below the pick/place height nor above the top.
    assert traj.pose[:, 2].min() >= DEFAULT_CENTRE[2] - 1e-15
    assert traj.pose[:, 2].max() <= DEFAULT_CENTRE[2] + height + 1e-15


# ---------------------------------------------------------------------------------------------
# Bad parameters
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"cpm": 0.0}, "cpm"),
        ({"cpm": -5.0}, "cpm"),
        ({"cpm": float("nan")}, "cpm"),
        ({"length": -0.1}, "length"),
        ({"height": -0.01}, "height"),
        ({"dwell": -0.01}, "dwell"),
        ({"dwell": 0.25}, "dwell"),
        ({"dwell": 1.0}, "dwell"),
        ({"blend": 0.03}, "blend"),
        ({"blend": -0.001}, "blend"),
        ({"motion_law": "trapezoid"}, "motion_law"),
        ({"cycles": 0}, "cycles"),
        ({"cycles": 1.5}, "cycles"),
        ({"sample_rate": 0.0}, "sample_rate"),
        ({"dt": -1e-3}, "dt"),
        ({"dt": 1e-3, "sample_rate": 1000.0}, "dt"),
        ({"centre": [0.0, 0.0]}, "centre"),
        ({"centre": [0.0, 0.0, float("inf"), 0.0]}, "centre"),
        ({"rotation": float("nan")}, "rotation"),
        # Booleans and strings are not numbers (numpy real scalars are: below).
        ({"cpm": True}, "cpm"),
        ({"cpm": "120"}, "cpm"),
        ({"cpm": np.bool_(True)}, "cpm"),
        ({"cpm": 120.0 + 0j}, "cpm"),
        ({"length": False}, "length"),
        ({"height": "0.025"}, "height"),
        ({"rotation": "x"}, "rotation"),
        ({"direction": True}, "direction"),
        ({"dwell": b"0"}, "dwell"),
        ({"blend": True}, "blend"),
        ({"sample_rate": True}, "sample_rate"),
        ({"dt": "1e-3"}, "dt"),
        ({"sample_rate": None, "dt": [1e-3]}, "dt"),
    ],
)
def test_bad_cycle_parameters(kwargs, key):
    with pytest.raises(ParameterError) as info:
        pick_and_place_cycle(**kwargs)
    assert info.value.key == key
    assert key in str(info.value)


def test_dwell_error_names_the_limit():
    with pytest.raises(ParameterError, match=r"dwell = 0\.3 s .* 0\.25 s"):
        pick_and_place_cycle(dwell=0.3)


def test_sample_outside_the_trajectory():
    traj = pick_and_place_cycle()
    with pytest.raises(TrajectoryError, match="outside") as info:
        traj.sample([0.1, 0.6])
    assert info.value.sample == 1 and info.value.time == 0.6


# ---------------------------------------------------------------------------------------------
# Workspace check
# ---------------------------------------------------------------------------------------------


def test_default_cycle_passes_the_fake_robot_with_one_call_per_measure():
    robot = FakeRobot()
    report = check(pick_and_place_cycle(), robot)
    assert robot.calls == {"inverse_kinematics": 1, "singularity_measures": 1, "usable": 1}
    assert report.min_det_jx_normalized[0] == pytest.approx(1.0 - 0.1525)
    # First reached when the horizontal move ends, at 0.25 s - t_s.
    t_v = default_lift_duration(0.25)
    assert report.min_det_jx_normalized[1] == pytest.approx(0.25 - t_v / 2, abs=1 / 4000)
    np.testing.assert_allclose(report.theta_range[0][0], -0.1525 / 0.3)
    assert "threshold" in str(report) and "[deg]" in str(report)


def test_the_report_s_joint_range_runs_through_plus_minus_pi():
    # Joint 4 follows phi from 2.85 to 3.45 rad, limited to [2.5, 3.8] rad; the inverse
    # geometry gives it in (-pi, pi] (as the core's does). The range and margin are those
    # of the motion, not of the wrapped numbers (-pi .. pi).
    class Wrapping(FakeRobot):
        def inverse_kinematics(self, pose):
            theta = super().inverse_kinematics(pose)
            theta[:, 3] = np.angle(np.exp(1j * theta[:, 3]))
            return theta

    robot = Wrapping()
    robot.joint_limits = (np.array([-2.0, -2, -2, 2.5]), np.array([2.0, 2, 2, 3.8]))
    traj = pick_and_place_cycle(rotation=0.6, centre=[0, 0, -0.5, 3.15])
    assert np.ptp(robot.inverse_kinematics(traj.pose)[:, 3]) > 6.0  # wrapped
    report = check(traj, robot)
    lo, hi = report.theta_range
    assert lo[3] == pytest.approx(2.85, abs=1e-9) and hi[3] == pytest.approx(3.45, abs=1e-9)
    assert report.joint_margin[3] == pytest.approx(0.35, abs=1e-9)


def test_unreachable_sample_gives_its_time_and_limb():
    # z_max 20 mm above the pick: the lift crosses it at q(t/T_v) = 0.8.
    robot = FakeRobot(z_max=-0.48)
    traj = pick_and_place_cycle()
    t_v = default_lift_duration(0.25)
    t_star = t_v * brentq(lambda s: cycloid(s) - 0.8, 0.0, 1.0, xtol=1e-15)
    with pytest.raises(TrajectoryError) as info:
        traj.check(robot)
    err = info.value
    assert err.time == pytest.approx(first_grid_time_after(t_star, 1 / 4000), abs=1e-12)
    assert err.sample == round(err.time * 4000)
    assert err.limb == 1
    assert f"t = {err.time:.6f} s" in str(err)
    assert "mm" in str(err) and "deg" in str(err) and "limb 1" in str(err)
    np.testing.assert_array_equal(err.value, traj.pose[err.sample])


def test_parallel_singularity_gives_its_time():
    # |x - 0.16| < 0.01 once the horizontal move passes x = 0.15.
    robot = FakeRobot(x_sing=0.16)
    traj = pick_and_place_cycle()
    t_v = default_lift_duration(0.25)
    t_s, t_h = t_v / 2, 0.25 - t_v
    frac = brentq(lambda s: cycloid(s) - 0.3025 / 0.305, 0.0, 1.0, xtol=1e-15)
    t_star = t_s + frac * t_h
    with pytest.raises(TrajectoryError, match=r"parallel .* < threshold 0\.01") as info:
        check(traj, robot)
    assert info.value.time == pytest.approx(first_grid_time_after(t_star, 1 / 4000), abs=1e-12)


def test_serial_singularity_names_the_limb():
    robot = FakeRobot(y_sing=0.005)
    with pytest.raises(TrajectoryError, match=r"serial .* limb 3") as info:
        check(pick_and_place_cycle(), robot)
    assert info.value.time == 0.0 and info.value.limb == 3


def test_joint_limit_gives_its_time():
    # phi from -0.5 to 1.1 rad; joint 4 = phi is limited to 1 rad: q(t / T_s) = 1.5 / 1.6.
    robot = FakeRobot()
    traj = pick_and_place_cycle(rotation=1.6, centre=[0, 0, -0.5, 0.3])
    t_star = 0.25 * brentq(lambda s: cycloid(s) - 1.5 / 1.6, 0.0, 1.0, xtol=1e-15)
    with pytest.raises(TrajectoryError, match="joint 4 outside its limits") as info:
        check(traj, robot)
    assert info.value.time == pytest.approx(first_grid_time_after(t_star, 1 / 4000), abs=1e-12)
    assert info.value.limb == 4


def test_first_bad_sample_wins_whatever_the_reason():
    traj = pick_and_place_cycle()
    # Singular from t = 0 (x < -0.15), unreachable only later: the singularity is reported.
    with pytest.raises(TrajectoryError, match="parallel") as info:
        check(traj, FakeRobot(z_max=-0.48, x_sing=-0.16))
    assert info.value.time == 0.0
    # Unreachable during the lift, singular later: the unreachable sample is reported.
    with pytest.raises(TrajectoryError, match="unreachable") as info:
        check(traj, FakeRobot(z_max=-0.48, x_sing=0.16))
    assert info.value.time < 0.05


def test_check_threshold_override():
    robot = FakeRobot()
    with pytest.raises(TrajectoryError, match=r"< threshold 0\.9"):
        check(pick_and_place_cycle(), robot, parallel=0.9)
    with pytest.raises(TrajectoryError, match="ill-conditioned"):
        check(pick_and_place_cycle(), robot, condition=1.1)


def test_cycle_moved_out_of_the_workspace_fails_at_its_first_sample():
    robot = FakeRobot(rho_max=0.4)
    traj = pick_and_place_cycle(centre=[0.3, 0.0, -0.5, 0.0])  # place at x = 0.4525
    with pytest.raises(TrajectoryError, match="limb 2") as info:
        check(traj, robot)
    t_v = default_lift_duration(0.25)
    frac = brentq(lambda s: cycloid(s) - (0.4 - 0.1475) / 0.305, 0.0, 1.0, xtol=1e-15)
    t_star = t_v / 2 + frac * (0.25 - t_v)
    assert info.value.time == pytest.approx(first_grid_time_after(t_star, 1 / 4000), abs=1e-12)


def test_joint_reference_goes_through_the_robot():
    traj = pick_and_place_cycle()
    theta, theta_dot, theta_ddot = traj.joint_reference(FakeRobot())
    assert theta.shape == theta_dot.shape == theta_ddot.shape == (len(traj), 4)
    np.testing.assert_allclose(theta_dot[:, 0], traj.pose_dot[:, 0] / 0.3)


# ---------------------------------------------------------------------------------------------
# The real robot
# ---------------------------------------------------------------------------------------------


def _prototype():
    import schoenflies

    return schoenflies.Robot.prototype()


def test_default_cycle_passes_on_the_prototype():
    robot = _prototype()
    traj = pick_and_place_cycle(robot=robot)
    report = traj.check(robot)
    assert report.min_det_jx_normalized[0] > robot.singularity_thresholds["parallel"]
    theta, theta_dot, theta_ddot = traj.joint_reference(robot)
    assert np.all(np.isfinite(theta) & np.isfinite(theta_dot) & np.isfinite(theta_ddot))


def test_industrial_cycle_passes_on_the_prototype():
    robot = _prototype()
    check(pick_and_place_cycle(rotation=math.pi / 2, robot=robot), robot)


def test_cycle_out_of_the_prototype_workspace_fails_with_its_time():
    robot = _prototype()
    # 2 m above home no loop can close (b + l = 0.9 m): the very first sample is unreachable.
    home = robot.home
    traj = pick_and_place_cycle(centre=home + [0.0, 0.0, 2.0, 0.0], robot=robot)
    with pytest.raises(TrajectoryError, match="unreachable") as info:
        check(traj, robot)
    assert info.value.time == 0.0 and info.value.sample == 0


# ---------------------------------------------------------------------------------------------
# Waypoints and CSV
# ---------------------------------------------------------------------------------------------

WAYPOINTS = np.array(
    [
        [-0.1, 0.0, -0.5, 0.0],
        [-0.1, 0.0, -0.47, 0.0],
        [0.1, 0.05, -0.47, 0.5],
        [0.1, 0.05, -0.5, 0.5],
    ]
)


@pytest.mark.parametrize("law", LAWS)
def test_waypoints_rest_at_each_and_are_c2(law):
    traj = from_waypoints(WAYPOINTS, durations=[0.1, 0.2, 0.1], motion_law=law)
    assert traj.duration == pytest.approx(0.4)
    np.testing.assert_allclose(traj.junctions, [0.0, 0.1, 0.3, 0.4], atol=1e-15)
    for tk, pk in zip(traj.junctions, WAYPOINTS, strict=True):
        p, v, a = traj.sample(tk)
        np.testing.assert_allclose(p, pk, atol=1e-15)
        np.testing.assert_allclose(v, 0.0, atol=1e-12)
        np.testing.assert_allclose(a, 0.0, atol=1e-9)
    assert_continuous(traj)
    assert_exact_derivatives(traj)


def test_waypoints_with_absolute_times():
    traj = from_waypoints(WAYPOINTS, times=[1.0, 1.1, 1.3, 1.4], dt=1e-3)
    assert traj.t[0] == 1.0 and traj.t[-1] == 1.4
    np.testing.assert_allclose(traj.pose[-1], WAYPOINTS[-1], atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"times": [0.0, 0.1, 0.1, 0.2]}, TrajectoryError, r"times\[2\]"),
        ({"times": [0.0, 0.1, 0.3]}, TrajectoryError, "3 entries for 4 waypoints"),
        ({"durations": [0.1, -0.2, 0.1]}, TrajectoryError, r"durations\[1\]"),
        ({"durations": [0.1, 0.1]}, TrajectoryError, "expected 3"),
        ({}, ParameterError, "exactly one"),
        ({"times": [0, 1, 2, 3], "durations": [1, 1, 1]}, ParameterError, "exactly one"),
        ({"durations": [0.1] * 3, "motion_law": "bang"}, ParameterError, "motion_law"),
    ],
)
def test_bad_waypoints(kwargs, error, match):
    with pytest.raises(error, match=match):
        from_waypoints(WAYPOINTS, **kwargs)


def test_bad_waypoint_poses():
    with pytest.raises(TrajectoryError, match="expected"):
        from_waypoints(WAYPOINTS[:1], durations=[])
    bad = WAYPOINTS.copy()
    bad[2, 1] = np.nan
    with pytest.raises(TrajectoryError, match=r"poses\[2\]") as info:
        from_waypoints(bad, durations=[0.1, 0.1, 0.1])
    assert info.value.sample == 2


def test_csv_round_trip(tmp_path):
    traj = pick_and_place_cycle(rotation=math.pi / 2)
    path = tmp_path / "cycle.csv"
    traj.to_csv(path)
    back = from_csv(path)
    np.testing.assert_array_equal(back.t, traj.t)
    np.testing.assert_allclose(back.pose, traj.pose, atol=1e-12)
    # Derivatives of the interpolating quintic spline against the exact ones.
    interior = slice(20, -20)
    v_scale = np.max(np.abs(traj.pose_dot), axis=0)
    a_scale = np.max(np.abs(traj.pose_ddot), axis=0)
    assert np.all(np.max(np.abs(back.pose_dot - traj.pose_dot), axis=0) <= 1e-4 * v_scale)
    err_a = np.abs(back.pose_ddot - traj.pose_ddot)[interior]
    assert np.all(np.median(err_a, axis=0) <= 1e-6 * a_scale)
    # A spline of degree 5 cannot follow the jerk jumps of the cycloid exactly.
    assert np.all(np.max(err_a, axis=0) <= 1e-2 * a_scale)
    # And the loaded trajectory is smooth between the samples: exact derivatives.
    assert_exact_derivatives(back)


def test_csv_smoothing_of_noisy_data(tmp_path):
    traj = pick_and_place_cycle(dt=1e-3)
    rng = np.random.default_rng(4)
    noisy = CartesianTrajectory(
        traj.t, traj.pose + rng.normal(0.0, 1e-5, traj.pose.shape), traj.pose_dot, traj.pose_ddot
    )
    path = tmp_path / "noisy.csv"
    noisy.to_csv(path)
    raw = from_csv(path)
    smooth = from_csv(path, smoothing=1e-5)
    err_raw = np.max(np.abs(raw.pose_ddot - traj.pose_ddot))
    err_smooth = np.max(np.abs(smooth.pose_ddot - traj.pose_ddot))
    assert err_smooth < 0.1 * err_raw
    assert np.max(np.abs(smooth.pose - traj.pose)) < 1e-4


def write(tmp_path, text: str):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


GOOD_ROWS = "".join(f"{0.01 * k},0,0,-0.5,0\n" for k in range(8))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("t,x,y,phi\n" + GOOD_ROWS, r"misses column\(s\) \['z'\]"),
        ("t,x,y,z,phi\n" + GOOD_ROWS + "0.08,0,0,nan,0\n", r"row 10, column 'z'.*not finite"),
        ("t,x,y,z,phi\n" + GOOD_ROWS + "0.08,0,zero,-0.5,0\n", r"row 10, column 'y'.*number"),
        ("t,x,y,z,phi\n" + GOOD_ROWS + "0.07,0,0,-0.5,0\n", r"row 10: time t = 0\.07 s"),
        ("t,x,y,z,phi\n0,0,0,-0.5,0\n0.1,0,0,-0.5,0\n", "needs at least 6"),
        ("", "no header"),
    ],
)
def test_bad_csv(tmp_path, text, match):
    with pytest.raises(TrajectoryError, match=match):
        from_csv(write(tmp_path, text))


def test_csv_columns_in_any_order_with_comments(tmp_path):
    # Columns phi, t, x, y, z, extra: each value must land in its own column of the pose.
    rows = "".join(
        f"{0.1 * k},{0.01 * k},{0.001 * k},{0.002 * k},{-0.5 + 0.003 * k},99\n" for k in range(8)
    )
    traj = from_csv(write(tmp_path, "# units: SI\nphi,t,x,y,z,extra\n" + rows))
    assert len(traj) == 8
    k = np.arange(8)
    np.testing.assert_allclose(traj.t, 0.01 * k, atol=1e-15)
    np.testing.assert_allclose(traj.pose[:, 0], 0.001 * k, atol=1e-12)
    np.testing.assert_allclose(traj.pose[:, 1], 0.002 * k, atol=1e-12)
    np.testing.assert_allclose(traj.pose[:, 2], -0.5 + 0.003 * k, atol=1e-12)
    np.testing.assert_allclose(traj.pose[:, 3], 0.1 * k, atol=1e-12)


@pytest.mark.parametrize("smoothing", [-1.0, float("nan"), [0.0, 0.0], "a"])
def test_bad_smoothing(tmp_path, smoothing):
    path = write(tmp_path, "t,x,y,z,phi\n" + GOOD_ROWS)
    with pytest.raises(ParameterError, match="smoothing"):
        from_csv(path, smoothing=smoothing)


def test_missing_file(tmp_path):
    with pytest.raises(TrajectoryError, match="cannot read"):
        from_csv(tmp_path / "nope.csv")


# ---------------------------------------------------------------------------------------------
# Container, summary, plot
# ---------------------------------------------------------------------------------------------


def test_container_validates_shapes():
    t = np.linspace(0, 1, 5)
    with pytest.raises(TrajectoryError, match=r"pose_dot has shape \(5, 3\)"):
        CartesianTrajectory(t, np.zeros((5, 4)), np.zeros((5, 3)), np.zeros((5, 4)))
    with pytest.raises(TrajectoryError, match=r"t\[3\]"):
        CartesianTrajectory([0, 1, 2, 2, 3], *(np.zeros((5, 4)),) * 3)


def test_container_is_immutable():
    traj = pick_and_place_cycle()
    with pytest.raises(ValueError, match="read-only"):
        traj.pose[0, 0] = 1.0
    with pytest.raises(AttributeError):
        traj.t = np.zeros(3)  # type: ignore[misc]


def test_plain_container_samples_by_quintic_hermite():
    traj = pick_and_place_cycle(dt=2e-3)
    plain = CartesianTrajectory(traj.t, traj.pose, traj.pose_dot, traj.pose_ddot)
    t = np.linspace(0.0, 0.5, 777)
    exact = traj.sample(t)
    approx = plain.sample(t)
    np.testing.assert_allclose(approx[0], exact[0], atol=1e-9)
    np.testing.assert_allclose(approx[1], exact[1], atol=1e-4)
    # Within ~1% of the peak: an interval holding a jerk jump is off by ~ jerk * dt / 10.
    np.testing.assert_allclose(approx[2], exact[2], atol=0.5)


def test_resample():
    traj = pick_and_place_cycle()
    fine = traj.resample(sample_rate=10000.0)
    assert len(fine) == 5001
    np.testing.assert_array_equal(fine.pose, traj.sample(fine.t)[0])


def test_summary_and_str():
    traj = pick_and_place_cycle(rotation=math.pi / 2)
    s = traj.summary()
    assert set(s) >= {
        "path_length",
        "peak_speed",
        "peak_acceleration",
        "peak_angular_rate",
        "period",
    }
    assert s["peak_speed"] == pytest.approx(np.max(np.linalg.norm(traj.pose_dot[:, :3], axis=1)))
    assert s["rotation"] == pytest.approx(math.pi / 2)
    text = str(traj)
    for unit in ("mm", "m/s", "m/s^2", "deg/s", " s"):
        assert unit in text


def test_path_length_of_a_straight_move_is_exact():
    traj = from_waypoints(WAYPOINTS[:2], durations=[0.1], dt=1e-3)
    assert traj.path_length()[-1] == pytest.approx(0.03, rel=1e-9)


def test_plot(tmp_path):
    traj = pick_and_place_cycle(rotation=math.pi / 2, cycles=2)
    fig = traj.plot()
    axes = fig.get_axes()
    assert len(axes) >= 4
    for ax in axes:
        assert ax.get_ylabel(), "every axis has a label"
        assert "[" in ax.get_ylabel()
    assert "[mm]" in axes[0].get_xlabel() and "[s]" in axes[3].get_xlabel()
    fig.savefig(tmp_path / "cycle.png", dpi=60)
    plt.close(fig)
    fig, ax = plt.subplots(4)
    assert traj.plot(ax=ax) is fig
    plt.close(fig)


def test_zero_and_subnormal_length_give_a_finite_cycle():
    # Regression: a subnormal length made height / length overflow and the timing NaN.
    for length in (0.0, 2.225073858507e-311, 1e-300):
        traj = pick_and_place_cycle(cpm=10.0, length=length, height=0.0625)
        assert np.all(np.isfinite(traj.pose)) and np.all(np.isfinite(traj.pose_ddot))
        assert_continuous(traj)


# ---------------------------------------------------------------------------------------------
# Argument types: booleans and strings are not numbers; numpy real scalars are
# ---------------------------------------------------------------------------------------------


def test_cycle_accepts_numpy_real_scalars():
    ref = pick_and_place_cycle(cpm=120.0, length=0.305, dt=1e-3)
    traj = pick_and_place_cycle(cpm=np.int64(120), length=np.float64(0.305), dt=np.float64(1e-3))
    assert len(traj) == len(ref)
    np.testing.assert_allclose(traj.pose, ref.pose, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"durations": [0.1, 0.1, 0.1], "sample_rate": True}, "sample_rate"),
        ({"durations": [0.1, 0.1, 0.1], "dt": "0.001"}, "dt"),
    ],
)
def test_waypoints_reject_booleans_and_strings(kwargs, key):
    with pytest.raises(ParameterError) as info:
        from_waypoints(WAYPOINTS, **kwargs)
    assert info.value.key == key


@pytest.mark.parametrize("smoothing", [True, "0.001", ["0", "0", "0", "0"], [True, 0.0, 0.0, 0.0]])
def test_csv_smoothing_rejects_booleans_and_strings(tmp_path, smoothing):
    path = write(tmp_path, "t,x,y,z,phi\n" + GOOD_ROWS)
    with pytest.raises(ParameterError) as info:
        from_csv(path, smoothing=smoothing)
    assert info.value.key == "smoothing"


def test_csv_smoothing_accepts_numpy_scalars(tmp_path):
    path = write(tmp_path, "t,x,y,z,phi\n" + GOOD_ROWS)
    assert len(from_csv(path, smoothing=np.float64(0.0))) == 8
    assert len(from_csv(path, smoothing=np.zeros(4))) == 8


# ---------------------------------------------------------------------------------------------
# Sample counts are bounded (checked before allocating)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"sample_rate": 1e10}, "sample_rate"),
        ({"sample_rate": 2e8}, "sample_rate"),
        ({"dt": 1e-12}, "dt"),
        ({"cpm": 1e-9}, "cpm"),
        ({"cpm": 1e-300}, "cpm"),
        ({"cycles": 10**9}, "cycles"),
        ({"cpm": 1e-9, "sample_rate": 1.0}, "cpm"),
    ],
)
def test_cycle_sample_count_is_bounded(kwargs, key):
    with pytest.raises(ParameterError, match="samples") as info:
        pick_and_place_cycle(**kwargs)
    assert info.value.key == key
    assert key in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"durations": [1e9, 0.1, 0.1]}, "durations"),
        ({"durations": [1e308, 1e308, 1e308]}, "durations"),
        ({"times": [0.0, 0.1, 0.2, 1e9]}, "times"),
        ({"durations": [0.1, 0.1, 0.1], "sample_rate": 1e12}, "sample_rate"),
        ({"durations": [0.1, 0.1, 0.1], "dt": 1e-15}, "dt"),
    ],
)
def test_waypoint_sample_count_is_bounded(kwargs, key):
    with pytest.raises(ParameterError, match="samples") as info:
        from_waypoints(WAYPOINTS, **kwargs)
    assert info.value.key == key


def test_resample_count_is_bounded():
    with pytest.raises(ParameterError, match="samples") as info:
        pick_and_place_cycle(dt=1e-3).resample(sample_rate=1e12)
    assert info.value.key == "sample_rate"


# ---------------------------------------------------------------------------------------------
# The container rejects non-finite and non-numeric data
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["pose", "pose_dot", "pose_ddot"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_container_rejects_non_finite_samples(name, bad):
    t = np.linspace(0.0, 0.4, 5)
    arrays = {k: np.zeros((5, 4)) for k in ("pose", "pose_dot", "pose_ddot")}
    arrays[name][3, 2] = bad
    arrays[name][4, 0] = bad
    with pytest.raises(TrajectoryError, match=rf"{name}\[3\].*t = 0\.3 s") as info:
        CartesianTrajectory(t, **arrays)
    assert info.value.key == name
    assert info.value.sample == 3 and info.value.time == pytest.approx(0.3)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_container_rejects_non_finite_times(bad):
    with pytest.raises(TrajectoryError, match=r"t\[2\]") as info:
        CartesianTrajectory([0.0, 0.1, bad, 0.3], *(np.zeros((4, 4)),) * 3)
    assert info.value.key == "t" and info.value.sample == 2


@pytest.mark.parametrize("period", [0.0, -1.0, np.nan, np.inf, True, "1"])
def test_container_rejects_bad_period(period):
    with pytest.raises(ParameterError) as info:
        CartesianTrajectory(np.linspace(0, 1, 3), *(np.zeros((3, 4)),) * 3, period=period)
    assert info.value.key == "period"


@pytest.mark.parametrize("name", ["t", "pose", "pose_dot", "pose_ddot"])
@pytest.mark.parametrize("bad", ["a", "0.5", None, [1, [2, 3]]])
def test_container_rejects_non_numeric_arrays(name, bad):
    arrays = {
        "t": np.linspace(0, 1, 3),
        "pose": np.zeros((3, 4)),
        "pose_dot": np.zeros((3, 4)),
        "pose_ddot": np.zeros((3, 4)),
    }
    values = np.asarray(arrays[name], dtype=object)
    values.flat[1] = bad
    arrays[name] = values.tolist()
    with pytest.raises(ParameterError) as info:
        CartesianTrajectory(**arrays)
    assert info.value.key == name


def test_single_sample_container_still_resamples():
    one = CartesianTrajectory([0.0], np.zeros(4), np.zeros(4), np.zeros(4))
    assert one.period == 0.0
    assert len(one.resample([0.0])) == 1


# ---------------------------------------------------------------------------------------------
# Non-numeric arguments name the argument
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("centre", ["abc", ["0", "0", "-0.5", "0"], [0.0, 0.0, True], [0, [0, 1]]])
def test_non_numeric_centre(centre):
    with pytest.raises(ParameterError) as info:
        pick_and_place_cycle(centre=centre)
    assert info.value.key == "centre"


@pytest.mark.parametrize("t", ["a", ["0.1"], [0.1, None], True, 0.1 + 0j])
def test_non_numeric_sample_time(t):
    traj = pick_and_place_cycle(dt=1e-3)
    with pytest.raises(ParameterError) as info:
        traj.sample(t)
    assert info.value.key == "t"


def test_sample_accepts_numpy_scalars():
    traj = pick_and_place_cycle(dt=1e-3)
    np.testing.assert_array_equal(traj.sample(np.float64(0.1))[0], traj.sample(0.1)[0])
    np.testing.assert_array_equal(traj.sample(np.int64(0))[0], traj.sample(0.0)[0])


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"poses": "abc", "durations": [0.1]}, "poses"),
        ({"poses": [["0"] * 4, ["1"] * 4], "durations": [0.1]}, "poses"),
        ({"poses": [[0.0] * 4, [0.0, 1]], "durations": [0.1]}, "poses"),
        ({"poses": WAYPOINTS[:2], "times": ["0", "1"]}, "times"),
        ({"poses": WAYPOINTS[:2], "times": "ab"}, "times"),
        ({"poses": WAYPOINTS[:2], "durations": ["0.1"]}, "durations"),
        ({"poses": WAYPOINTS[:2], "durations": [True]}, "durations"),
    ],
)
def test_non_numeric_waypoint_arguments(kwargs, key):
    with pytest.raises(ParameterError) as info:
        from_waypoints(**kwargs)
    assert info.value.key == key


# ---------------------------------------------------------------------------------------------
# Messages print plain numbers, not numpy reprs
# ---------------------------------------------------------------------------------------------


def test_messages_print_plain_floats():
    traj = pick_and_place_cycle()
    with pytest.raises(TrajectoryError) as info:
        traj.sample(np.array([0.1, 0.6]))
    assert "t[1] = 0.6 s" in str(info.value) and "np." not in str(info.value)
    with pytest.raises(TrajectoryError) as info:
        from_waypoints(WAYPOINTS, durations=np.array([0.1, -0.2, 0.1]))
    assert "durations[1] = -0.2 s" in str(info.value) and "np." not in str(info.value)
    assert type(info.value.value) is float
    with pytest.raises(TrajectoryError) as info:
        from_waypoints(WAYPOINTS, times=np.array([0.0, 0.1, 0.1, 0.2]))
    assert "np." not in str(info.value)
    with pytest.raises(ParameterError) as info:
        pick_and_place_cycle(sample_rate=np.float64(1e3), dt=np.float64(1e-3))
    assert "np." not in str(info.value)
    with pytest.raises(ParameterError) as info:
        pick_and_place_cycle(cpm=np.float64(-1.0))
    assert "cpm = -1.0 " in str(info.value)


def test_plot_uses_the_simulation_axis_colours():
    from matplotlib.colors import same_color

    from schoenflies.simulation import AXIS_COLOURS

    fig = pick_and_place_cycle(rotation=math.pi / 2).plot()
    seen = set()
    for ax in fig.get_axes()[1:]:
        for line in ax.get_lines():
            label = line.get_label()
            axis = (
                "x"
                if label.startswith("horizontal")
                else "z"
                if label.startswith("z")
                else "phi"
                if label.startswith("phi")
                else None
            )
            if axis is not None:
                seen.add(axis)
                assert same_color(line.get_color(), AXIS_COLOURS[axis]), (label, axis)
            else:  # speed, path length: not the colour of an axis
                assert not any(same_color(line.get_color(), c) for c in AXIS_COLOURS.values())
    assert seen == {"x", "z", "phi"}
    plt.close(fig)


@pytest.mark.parametrize("name", ["prototype", "i4l"])
def test_default_cycle_is_usable_on_both_robots(name):
    import schoenflies

    robot = schoenflies.Robot.builtin(name)
    traj = pick_and_place_cycle(robot=robot)
    check(traj, robot)
    u = robot.usable(traj.pose, max_jump=0.01)
    assert u.usable.all(), u.describe(int(np.argmin(u.usable)))


def test_check_reports_what_only_the_core_check_sees():
    import schoenflies

    robot = schoenflies.Robot.prototype()
    # (Arm clearance: the core's unit test; a robot whose arms collide has no home pose.)
    # phi past the platform's travel (+-180 deg) once the rotation passes it.
    with pytest.raises(TrajectoryError, match="phi outside the platform's travel"):
        check(pick_and_place_cycle(rotation=7.0, robot=robot), robot)
    # A joint-angle jump: any motion between two samples exceeds a 1 urad allowance.
    traj = pick_and_place_cycle(robot=robot)
    with pytest.raises(TrajectoryError, match="joint-angle jump"):
        check(traj, robot, max_jump=1e-6)
    with pytest.raises(schoenflies.ParameterError, match="max_jump"):
        check(traj, robot, max_jump=-1.0)
