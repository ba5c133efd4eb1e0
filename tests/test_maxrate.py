"""Time-optimal timing, maximum cycle rate and motor sizing (schoenflies.maxrate).

References independent of the TOPP-RA core: the model's own inverse dynamics on the resampled
trajectory, finite differences of the timed motion, brute-force bisection of uniformly scaled
standard laws, and the toppra library (friction-free case, same limits).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import schoenflies as sf

LIMIT = 80.0


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(cpm=120, robot=robot)


@pytest.fixture(scope="module")
def fast(robot, cycle):
    return sf.time_optimal(robot, cycle, payload=1.0)


def torques(robot, traj, friction="plant"):
    th, thd, thdd = robot.joint_reference(traj.pose, traj.pose_dot, traj.pose_ddot)
    tau = robot.inverse_dynamics(th, thd, thdd, model="rigid", friction=friction, pose=traj.pose)
    return np.asarray(tau), np.asarray(thd)


def test_time_optimal_torques_touch_the_limit_and_never_exceed_it(robot, fast):
    assert_on_the_limit(robot, fast, LIMIT)


@pytest.mark.parametrize(("payload", "margin"), [(0.0, 1.0), (2.0, 0.9)])
def test_time_optimal_on_the_limit_other_payloads(robot, cycle, payload, margin):
    fast = sf.time_optimal(robot, cycle, payload=payload, margin=margin)
    assert_on_the_limit(robot.replace(payload=payload), fast, margin * LIMIT)


def assert_on_the_limit(robot, fast, limit):
    tau, _ = torques(robot, fast)
    ratio = np.max(np.abs(tau) / limit, axis=1)
    assert np.all(ratio <= 1.0 + 1e-6), ratio.max()
    # At every 4 kHz sample more than 2 ms from the rest points (pick, place), one joint is
    # within 0.5 % of its limit (the switches between bounds included).
    t = fast.t
    rests = np.concatenate([[0.0], np.cumsum([p["duration"] for p in fast.meta["pieces"]])])
    away = np.min(np.abs(t[:, None] - rests[None, :]), axis=1) > 2e-3
    assert away.sum() > 0.95 * len(t) - 32, away.sum()
    inner = ratio[away]
    low = np.flatnonzero(inner < 0.995)
    assert not len(low), (
        f"{len(low)} of {len(inner)} samples below 99.5 % of the limit, e.g. t = "
        f"{1e3 * t[away][low[0]]:.2f} ms at {inner[low[0]]:.4f}"
    )


def test_time_optimal_is_a_consistent_closed_trajectory(robot, cycle, fast):
    assert isinstance(fast, sf.CartesianTrajectory)
    assert fast.meta["kind"] == "time_optimal" and fast.meta["closed"]
    assert len(fast.meta["pieces"]) == 2  # out-stroke and return stroke, rest to rest
    np.testing.assert_allclose(fast.pose[0], cycle.pose[0], atol=1e-9)
    np.testing.assert_allclose(fast.pose[-1], cycle.pose[0], atol=1e-9)
    np.testing.assert_allclose(fast.pose_dot[[0, -1]], 0.0, atol=1e-9)
    # Same geometry: every timed pose lies on the original path (nearest original sample).
    dense = cycle.resample(sample_rate=40000.0)
    d = np.min(np.linalg.norm(fast.pose[::20, None, :3] - dense.pose[None, :, :3], axis=2), axis=1)
    assert d.max() < 2e-4, d.max()
    # The derivatives are those of the motion: central differences of the exact sampler.
    t = np.linspace(0.01, fast.period - 0.01, 300)
    h = 1e-6
    p_m, v_m, _ = fast.sample(t - h)
    p_p, v_p, _ = fast.sample(t + h)
    _, v, a = fast.sample(t)
    np.testing.assert_allclose((p_p - p_m) / (2 * h), v, atol=1e-5 * np.abs(v).max())
    jumps = np.abs((v_p - v_m) / (2 * h) - a).max(axis=1)
    # s_ddot jumps at grid points, so compare where the difference is smooth (most points).
    assert np.median(jumps) < 1e-3 * np.abs(a).max()


def test_time_optimal_agrees_with_toppra_without_friction(robot, cycle):
    ta = pytest.importorskip("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    from schoenflies.maxrate import _Segment

    ours = sf.time_optimal(robot, cycle, friction="none")
    piece = ours.meta["pieces"][0]
    seg = _Segment(cycle, *piece["t_source"], 0.1, 2000)
    s = piece["s"]
    _, pose, ps, pss = seg.at(s)
    theta, _, _ = robot.joint_reference(pose, ps, pss)
    path = ta.SplineInterpolator(s, theta)

    def inv_dyn(q, qd, qdd):
        return robot.inverse_dynamics(q, qd, qdd, model="rigid", friction="none")

    pc = constraint.JointTorqueConstraint(
        inv_dyn,
        np.array([[-LIMIT, LIMIT]] * 4),
        np.zeros(4),
        discretization_scheme=constraint.DiscretizationType.Interpolation,
    )
    grid = np.linspace(0.0, s[-1], 601)
    inst = algo.TOPPRA([pc], path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    _, sd, _, _ = inst.compute_parameterization(0.0, 0.0, return_data=True)
    duration = inst.compute_trajectory(0.0, 0.0).duration
    assert abs(duration - piece["duration"]) < 0.01 * duration, (duration, piece["duration"])
    mine = np.interp(grid, s, piece["s_dot"])
    assert np.max(np.abs(sd - mine)) < 0.02 * np.max(mine)


def test_time_optimal_beats_every_standard_law_bisected_independently(robot, fast):
    period_opt = fast.period
    for law in ("cycloidal", "poly5", "poly7"):
        lo, hi = 50.0, 600.0  # cpm: brute-force bisection on the uniformly scaled law
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            tau, _ = torques(robot, sf.pick_and_place_cycle(cpm=mid, motion_law=law, robot=robot))
            if np.max(np.abs(tau)) <= LIMIT:
                lo = mid
            else:
                hi = mid
        assert period_opt <= 60.0 / lo, (law, period_opt, 60.0 / lo)


def test_speed_limits_hold_and_bind(robot, cycle, fast):
    _, thd_free = torques(robot, fast)
    limit = 0.6 * np.max(np.abs(thd_free))
    slow = sf.time_optimal(robot, cycle, speed_limits=limit)
    _, thd = torques(robot, slow)
    assert np.max(np.abs(thd)) <= limit * (1 + 1e-6)
    assert np.max(np.abs(thd)) >= 0.99 * limit
    assert slow.period > fast.period


def test_dwell_and_margin(robot, cycle, fast):
    rested = sf.time_optimal(robot, cycle, dwell=0.05)
    assert rested.period == pytest.approx(fast.period + 0.1, rel=1e-9)
    gentle = sf.time_optimal(robot, cycle, margin=0.8)
    tau, _ = torques(robot, gentle)
    assert np.max(np.abs(tau)) <= 0.8 * LIMIT * (1 + 1e-6)
    assert gentle.period > fast.period


def test_user_path_with_stops(robot):
    home = robot.home
    way = np.array([home + [-0.1, 0, 0, 0], home + [0.0, 0.05, 0.03, 0.5], home + [0.1, 0, 0, 0]])
    path = sf.from_waypoints(way, durations=[0.5, 0.5])
    timed = sf.time_optimal(robot, path)
    assert len(timed.meta["pieces"]) == 2 and not timed.meta["closed"]
    np.testing.assert_allclose(timed.pose[-1], way[-1], atol=1e-9)
    tau, _ = torques(robot, timed)
    assert np.max(np.abs(tau)) <= LIMIT * (1 + 1e-6)


def test_torque_limit_below_gravity_is_a_typed_error_naming_where(robot, cycle):
    theta = robot.inverse_kinematics(cycle.pose[0])
    g = robot.dynamics_terms(theta, np.zeros(4), model="rigid", pose=cycle.pose[0]).g
    with pytest.raises(sf.InfeasiblePathError) as info:
        sf.time_optimal(robot, cycle, torque_limits=0.5 * np.max(np.abs(g)))
    e = info.value
    assert isinstance(e, sf.TrajectoryError)
    assert e.limb in (1, 2, 3, 4) and e.s is not None and e.time is not None
    assert e.sample is not None
    assert "s = " in str(e) and "limb" in str(e) and "t = " in str(e)


def test_path_out_of_the_workspace_names_where(robot):
    far = sf.pick_and_place_cycle(cpm=60, length=2.0, robot=robot)
    with pytest.raises(sf.UnreachablePoseError) as info:
        sf.time_optimal(robot, far)
    e = info.value
    assert e.time is not None and e.sample is not None and e.s is not None
    assert e.limb in (1, 2, 3, 4) and "s = " in str(e)
    # The time is where the given trajectory leaves the workspace (its own check agrees).
    with pytest.raises(sf.TrajectoryError) as ref:
        far.check(robot)
    assert abs(e.time - ref.value.time) < 2.0 / 4000.0 + 1e-3


def test_path_through_a_singularity_names_where(robot):
    # Straight down from home: the vertical line crosses a parallel (type II) singularity
    # (det J_x changes sign) about 0.29 m below home, before it leaves the workspace at about
    # 0.30 m. The grid points need not come near it (the threshold is tight): the crossing is
    # found from the sign change and located, and it is what the error names, first along
    # the path.
    way = np.array([robot.home, robot.home + [0.0, 0.0, -0.5, 0.0]])
    path = sf.from_waypoints(way, durations=[1.0])
    with pytest.raises(sf.SingularityError) as info:
        sf.time_optimal(robot, path)
    e = info.value
    assert "parallel" in str(e) and "s = " in str(e) and "t = " in str(e)
    assert e.sample is not None and e.limb is None
    # Independent reference: the sign change of det J_x on a dense sampling of the path.
    t = np.linspace(0.0, 1.0, 20001)
    pose, _, _ = path.sample(t)
    det = robot.singularity_measures(pose)["det_jx_normalized"]
    k = int(np.flatnonzero(np.diff(np.sign(det)) != 0)[0])
    depth = robot.home[2] - pose[k, 2]
    assert abs(e.s - depth) < 1e-4, (e.s, depth)
    assert abs(e.time - t[k]) < 1e-3, (e.time, t[k])
    p, _, _ = path.sample(e.time)
    assert abs(robot.home[2] - p[2] - e.s) < 1e-6
    assert abs(robot.singularity_measures(p)["det_jx_normalized"]) < 1e-5


def test_joint_limits_are_checked(robot, cycle):
    tight = robot.replace({"limits.theta_max": list(np.full(4, 0.0))})
    with pytest.raises(sf.TrajectoryError) as info:
        sf.time_optimal(tight, cycle)
    e = info.value
    assert e.reason == 7 and e.limb in (1, 2, 3, 4), str(e)
    assert "outside its limits" in str(e) and "limits [" in str(e) and "s = " in str(e)
    # The error's point is one the core's verdict refuses, the same joint.
    pose = np.atleast_2d(cycle.sample(e.time)[0])[0]
    u = tight.usable(pose)
    assert not u.usable and u.reason == 7 and u.limb == e.limb


def test_time_optimal_takes_the_core_s_usability_verdict(robot, cycle):
    # Joint limits given one turn away from the angles (a range the core holds wrap-aware):
    # the timing is accepted, as by the trajectory check.
    theta = robot.inverse_kinematics(cycle.pose)
    lo, hi = theta.min(axis=0) - 0.1, theta.max(axis=0) + 0.1
    turn = np.where(hi > 0.0, -2.0 * np.pi, 2.0 * np.pi)
    turned = robot.replace(
        {"limits.theta_min": list(lo + turn), "limits.theta_max": list(hi + turn)}
    )
    cycle.check(turned)
    timed = sf.time_optimal(turned, cycle)
    assert timed.duration > 0.0
    # phi past the platform's travel: refused with the verdict's code and the angle (the
    # joint-angle check of before did not look at phi).
    turning = sf.pick_and_place_cycle(cpm=120, robot=robot, rotation=1.0)
    phi_top = float(turning.pose[:, 3].max())
    assert phi_top > 0.1
    short = robot.replace({"platform.phi_max": phi_top - 0.05})
    with pytest.raises(sf.TrajectoryError) as info:
        sf.time_optimal(short, turning)
    e = info.value
    assert e.reason == 6 and e.limb is None and "platform's travel" in str(e), str(e)
    assert phi_top - 0.05 < e.value <= phi_top and e.s is not None and e.sample is not None
    assert abs(np.atleast_2d(turning.sample(e.time)[0])[0, 3] - e.value) < 1e-6


@pytest.mark.parametrize(
    ("kw", "key"),
    [
        ({"margin": 0.0}, "margin"),
        ({"margin": 1.5}, "margin"),
        ({"torque_limits": [80, 80, -1, 80]}, "torque_limits"),
        ({"torque_limits": [80, 80, 80]}, "torque_limits"),
        ({"speed_limits": 0.0}, "speed_limits"),
        ({"speed_limits": np.nan}, "speed_limits"),
        ({"grid": 3}, "grid"),
        ({"friction": "lots"}, "friction"),
        ({"model": "cad"}, "model"),
        ({"payload": -1.0}, "payload"),
        ({"dwell": -0.1}, "dwell"),
        # Bounded before any allocation: no hang, no MemoryError.
        ({"grid": 10**9}, "grid"),
        ({"sample_rate": 1e9}, "sample_rate"),
    ],
)
def test_bad_options_are_parameter_errors(robot, cycle, kw, key):
    with pytest.raises(sf.ParameterError) as info:
        sf.time_optimal(robot, cycle, **kw)
    assert info.value.key == key


@pytest.mark.parametrize(
    ("kw", "key"),
    [
        ({"rtol": 1e-20}, "rtol"),
        ({"rtol": math.nan}, "rtol"),
        ({"margin": 0.0}, "margin"),
        ({"torque_limits": [80.0, math.nan, 80.0, 80.0]}, "torque_limits"),
        ({"payload": math.nan}, "payload"),
    ],
)
def test_bad_max_rate_options_are_parameter_errors(robot, kw, key):
    with pytest.raises(sf.ParameterError) as info:
        sf.max_rate(robot, **{"payload": 1.0, **kw}, verify_closed_loop=False)
    assert info.value.key == key


def test_a_timing_left_above_a_limit_is_an_error_not_a_result():
    from schoenflies.maxrate import _check_within_limits

    class Seg:
        length = 0.3

    sig = np.linspace(0.0, 0.3, 9)
    prof = {
        "torque_ratio": [1.0, 1.02, 0.9, 1.0],
        "speed_ratio": [0.1] * 4,
        "worst_interval": [0, 3, 0, 0],
    }
    with pytest.raises(sf.InfeasiblePathError, match="joint 2") as info:
        _check_within_limits(prof, sig, sig * 2.0, Seg(), np.full(4, 72.0), np.full(4, 10.0))
    assert info.value.limb == 2 and info.value.s == pytest.approx(sig[6])
    assert info.value.value == pytest.approx(1.02 * 72.0)
    prof["torque_ratio"] = [1.0] * 4
    _check_within_limits(prof, sig, sig, Seg(), np.full(4, 72.0), np.full(4, 10.0))


def test_path_must_be_a_trajectory(robot):
    with pytest.raises(sf.ParameterError):
        sf.time_optimal(robot, np.zeros((10, 4)))


def test_max_rate_at_1kg(robot):
    res = sf.max_rate(robot, payload=1.0)
    assert res.cpm_time_optimal >= res.cpm_standard > 0.0
    assert res.standard_law in res.cpm_by_law
    assert res.cpm_standard == max(res.cpm_by_law.values())
    # The bisection found the edge: 0.1 % faster, the best law leaves the 90 % limits.
    rp = robot.replace(payload=1.0)
    over = sf.pick_and_place_cycle(
        cpm=res.cpm_standard * 1.001, motion_law=res.standard_law, robot=rp
    )
    tau, _ = torques(rp, over)
    assert np.max(np.abs(tau)) > 0.9 * LIMIT
    tau, _ = torques(rp, res.standard)
    assert np.max(np.abs(tau)) <= 0.9 * LIMIT
    tau, _ = torques(rp, res.time_optimal)
    assert np.max(np.abs(tau)) <= 0.9 * LIMIT * (1 + 1e-6)
    for v in (res.verification_time_optimal, res.verification_standard):
        assert v is not None
        assert v.saturation.shape == (4,) and v.saturation.dtype.kind in "iu"
        assert np.all(np.isfinite(v.peak_position_error_mm)) and v.peak_orientation_error_deg >= 0
        assert np.all(v.peak_torque_ratio <= 1.0 + 1e-9)  # clipped at the full limit
    # The standard law leaves the controller its 10 %: no saturation, sub-mm tracking.
    assert not res.verification_standard.saturated
    assert np.max(res.verification_standard.peak_position_error_mm) < 1.0
    assert "cycles/min" in str(res) and res.summary()["cpm_time_optimal"] == res.cpm_time_optimal
    # The section `reproduce` adds to report.md, rendered from the summary.
    from schoenflies.report import _max_rate_lines

    text = "\n".join(_max_rate_lines({"max_rate_1kg": res.summary()}))
    assert f"**{res.cpm_time_optimal:.1f} cycles/min**" in text and res.standard_law in text


def test_max_rate_falls_with_payload(robot):
    curve = sf.max_rate_curve(robot, [0.0, 3.0], verify_closed_loop=False)
    assert curve[0].cpm_time_optimal > curve[1].cpm_time_optimal
    assert curve[0].cpm_standard > curve[1].cpm_standard
    with pytest.raises(sf.ParameterError):
        sf.max_rate_curve(robot, [])
    with pytest.raises(sf.ParameterError):
        sf.max_rate(robot, 1.0, motion_laws=["trapezoid"])


def test_sizing_against_independent_inverse_dynamics(robot):
    rep = sf.sizing(robot, cpm=120.0, payload=1.0, rms_limits=[79.0] * 4)
    traj = sf.pick_and_place_cycle(cpm=120.0, robot=robot)
    tau, thd = torques(robot.replace(payload=1.0), traj)
    np.testing.assert_allclose(rep.peak_torque, np.max(np.abs(tau), axis=0), rtol=1e-12)
    np.testing.assert_allclose(rep.peak_speed, np.max(np.abs(thd), axis=0), rtol=1e-12)
    np.testing.assert_allclose(rep.rms_torque, np.sqrt(np.mean(tau[:-1] ** 2, axis=0)), rtol=1e-9)
    k, j = np.unravel_index(np.argmax(np.abs(tau)), tau.shape)
    assert rep.within_limits
    assert rep.limiting_joint == j + 1 and rep.limiting_time == pytest.approx(traj.t[k])
    assert "limited by joint" in str(rep)
    tight = sf.sizing(robot, cpm=120.0, rms_limits=[1.0] * 4)
    assert tight.limiting_kind == "rms" and not tight.within_limits
    fig = rep.plot()
    assert len(fig.axes) == 4 and "N m" in fig.axes[0].get_ylabel()


def test_cli_max_rate(tmp_path):
    from typer.testing import CliRunner

    from schoenflies.cli import app

    out = tmp_path / "mr"
    r = CliRunner().invoke(
        app, ["max-rate", "--payload", "0.5", "--payload", "2", "--no-verify", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    assert "time-optimal [cpm]" in r.output and "payload [kg]" in r.output
    import json

    rows = json.loads((out / "max_rate.json").read_text())
    assert [row["payload_kg"] for row in rows] == [0.5, 2.0]
    assert rows[0]["cpm_time_optimal"] > rows[1]["cpm_time_optimal"]
    assert (out / "max_rate.png").stat().st_size > 0 and (out / "torque_speed.png").exists()
    bad = CliRunner().invoke(app, ["max-rate", "--margin", "2"])
    assert bad.exit_code != 0


@settings(max_examples=8, deadline=None)
@given(
    dx=st.floats(-0.12, 0.12),
    dy=st.floats(-0.08, 0.08),
    dz=st.floats(-0.05, 0.05),
    dphi=st.floats(-0.8, 0.8),
    limit=st.floats(40.0, 120.0),
)
def test_random_moves_stay_within_limits_and_beat_a_scaled_cycloid(dx, dy, dz, dphi, limit):
    robot = sf.Robot.prototype()
    a = robot.home + np.array([-dx, -dy, -dz, -dphi]) / 2
    b = robot.home + np.array([dx, dy, dz, dphi]) / 2
    assume(np.linalg.norm(b[:3] - a[:3]) + 0.1 * abs(b[3] - a[3]) > 0.02)
    path = sf.from_waypoints(np.array([a, b]), durations=[1.0])
    fast = sf.time_optimal(robot, path, torque_limits=limit, grid=400)
    tau, _ = torques(robot, fast)
    assert np.max(np.abs(tau)) <= limit * (1 + 1e-6)
    lo, hi = 0.01, 2.0  # s: shortest uniformly scaled cycloidal move within the limit
    for _ in range(25):
        mid = 0.5 * (lo + hi)
        tau, _ = torques(robot, sf.from_waypoints(np.array([a, b]), durations=[mid]))
        if np.max(np.abs(tau)) <= limit:
            hi = mid
        else:
            lo = mid
    assert fast.period <= hi * (1 + 1e-3), (fast.period, hi)
