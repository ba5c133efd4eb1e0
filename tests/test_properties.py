"""Property tests of the Python surfaces (hypothesis), each against an independent reference:
the friction law (odd in speed, bounded, the formula of docs/model.md), the metrics of a log
(numpy), the quintic Hermite reference (its nodes, finite differences), robot files (dump and
load), waypoints and CSV round trips, sweep specs (itertools), the Pareto front (brute
force), resampling, and each model-based law's error dynamics on a perfect model through the
binding (the plant's forward dynamics).

The core's own proptests (crates/schoenflies/tests) cover the kinematics and dynamics
kernels; these check what the bindings and the Python layer add on top.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import schoenflies as sf
from schoenflies import _core
from schoenflies.design import pareto_front
from schoenflies.sweep import count_runs, expand_spec, normalize_spec

finite = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
vec4 = st.lists(finite, min_size=4, max_size=4).map(np.array)


@pytest.fixture(scope="module")
def proto() -> sf.Robot:
    return sf.Robot.prototype()


# ---- friction ------------------------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(theta=vec4, w=vec4)
def test_friction_is_odd_in_speed_bounded_and_the_documented_law(proto, theta, w):
    p = proto.params
    f = _core.friction_torque(proto._model, theta[None], w[None])[0]
    g = _core.friction_torque(proto._model, theta[None], -w[None])[0]
    np.testing.assert_array_equal(f, -g)
    visc, coul = np.asarray(p["friction.viscous"]), np.asarray(p["friction.coulomb"])
    assert np.all(np.abs(f) <= visc * np.abs(w) + coul + 1e-12)
    expected = visc * w + coul * np.tanh(w / p["friction.velocity_scale"])
    np.testing.assert_allclose(f, expected, rtol=1e-14, atol=1e-14)


# ---- metrics of a log ----------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 60), seed=st.integers(0, 2**32 - 1))
def test_log_metrics_equal_a_numpy_reference(n, seed):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(1e-4, 1e-2, n))
    a = [np.ascontiguousarray(rng.normal(size=(n, 4))) for _ in range(6)]
    theta, theta_dot, theta_d, theta_dot_d, tau, pose = a
    pose_d = np.ascontiguousarray(pose + 1e-3 * rng.normal(size=(n, 4)))
    m = _core.log_metrics(t, theta, theta_dot, theta_d, theta_dot_d, tau, pose, pose_d)
    e = (theta - theta_d + np.pi) % (2 * np.pi) - np.pi
    # Wrapped angles agree to a few ulp of pi (the wrap's own rounding), not relatively.
    wrap_tol = 8 * np.finfo(float).eps * np.pi
    np.testing.assert_allclose(m["peak_e"], np.abs(e).max(axis=0), rtol=1e-14, atol=wrap_tol)
    np.testing.assert_allclose(m["peak_e_dot"], np.abs(theta_dot - theta_dot_d).max(axis=0))
    np.testing.assert_allclose(m["peak_tau"], np.abs(tau).max(axis=0))
    norm = np.linalg.norm(e, axis=1)
    dt = np.diff(t)
    iae = float(np.sum(dt * (norm[1:] + norm[:-1]) / 2))
    ise = float(np.sum(dt * (norm[1:] ** 2 + norm[:-1] ** 2) / 2))
    np.testing.assert_allclose(m["iae"], iae, rtol=1e-12, atol=wrap_tol * t[-1])
    np.testing.assert_allclose(m["ise"], ise, rtol=1e-12, atol=wrap_tol * t[-1])
    dpos = np.abs(pose[:, :3] - pose_d[:, :3]).max(axis=0)
    np.testing.assert_allclose(m["peak_position_error"], dpos, rtol=1e-14)
    dphi = np.abs((pose[:, 3] - pose_d[:, 3] + np.pi) % (2 * np.pi) - np.pi).max()
    np.testing.assert_allclose(m["peak_orientation_error"], dphi, rtol=1e-12, atol=wrap_tol)


# ---- the quintic Hermite reference ---------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(n=st.integers(3, 12), seed=st.integers(0, 2**32 - 1))
def test_hermite_reference_hits_its_nodes_and_its_derivatives_are_consistent(n, seed):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    pose, vel, acc = (rng.normal(size=(n, 4)) for _ in range(3))
    traj = sf.CartesianTrajectory(t, pose, vel, acc)
    p, v, a = traj.sample(t)
    np.testing.assert_allclose(p, pose, atol=1e-12)
    np.testing.assert_allclose(v, vel, atol=1e-10)
    np.testing.assert_allclose(a, acc, atol=1e-8)
    # Between the nodes: pose_dot and pose_ddot are the derivatives of pose (central FD).
    tm = t[:-1] + rng.uniform(0.2, 0.8, n - 1) * np.diff(t)
    h = 1e-5
    pp, _, _ = traj.sample(tm + h)
    pm, _, _ = traj.sample(tm - h)
    p0, v0, a0 = traj.sample(tm)
    scale = 1.0 + np.abs(v0).max()
    np.testing.assert_allclose((pp - pm) / (2 * h), v0, atol=1e-5 * scale)
    np.testing.assert_allclose((pp - 2 * p0 + pm) / h**2, a0, atol=1e-3 * (1 + np.abs(a0).max()))


# ---- robot files ---------------------------------------------------------------------------


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    scale=st.floats(0.9, 1.1),
    payload=st.floats(0.0, 5.0),
    viscous=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4),
    lead=st.floats(0.02, 0.2),
)
def test_robot_file_dump_and_load_round_trip(
    tmp_path_factory, proto, scale, payload, viscous, lead
):
    p = proto.params
    try:
        robot = proto.replace(
            {
                "geometry.b": p["geometry.b"] * scale,
                "inertia.payload": payload,
                "friction.viscous": viscous,
                "platform.lead": lead,
            }
        )
    except sf.SchoenfliesError:
        assume(False)
    path = tmp_path_factory.mktemp("rt") / "robot.toml"
    robot.to_toml(path)
    back = sf.Robot.from_toml(path)
    assert back.params == robot.params
    assert back.to_toml() == robot.to_toml()
    np.testing.assert_array_equal(back.home, robot.home)


# ---- waypoints, CSV, resampling ------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(k=st.integers(2, 5), seed=st.integers(0, 2**32 - 1))
def test_waypoints_are_passed_at_rest_and_survive_a_csv_round_trip(tmp_path_factory, k, seed):
    rng = np.random.default_rng(seed)
    poses = rng.normal(scale=0.05, size=(k, 4))
    durations = rng.uniform(0.1, 0.4, k - 1)
    traj = sf.from_waypoints(poses, durations=durations, sample_rate=1000.0)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    p, v, a = traj.sample(times)
    np.testing.assert_allclose(p, poses, atol=1e-12)
    np.testing.assert_allclose(v, 0.0, atol=1e-9)
    np.testing.assert_allclose(a, 0.0, atol=1e-6)
    path = tmp_path_factory.mktemp("csv") / "traj.csv"
    traj.to_csv(path)
    back = sf.from_csv(path)
    np.testing.assert_array_equal(back.t, traj.t)
    # from_csv fits its own quintic spline through the samples: the nodes to rounding.
    np.testing.assert_allclose(back.pose, traj.pose, rtol=1e-14, atol=1e-16)
    # resample at its own times gives its samples (the exact law, to rounding); at other
    # times it equals sample().
    same = traj.resample(traj.t)
    np.testing.assert_allclose(same.pose, traj.pose, rtol=0, atol=1e-15)
    tt = np.sort(rng.uniform(traj.t[0], traj.t[-1], 17))
    r = traj.resample(tt)
    np.testing.assert_array_equal(r.pose, traj.sample(tt)[0])


# ---- sweep specs ---------------------------------------------------------------------------

_SPEC_KEYS = ("inertia.payload", "controller.kp", "controller.kd", "control_rate")
_SPEC_VALUES = {
    "inertia.payload": st.floats(0.0, 3.0),
    "controller.kp": st.floats(1.0, 2000.0),
    "controller.kd": st.floats(1.0, 2000.0),
    "control_rate": st.floats(1000.0, 8000.0),
}


@st.composite
def specs(draw):
    parts = []
    for _ in range(draw(st.integers(1, 3))):
        keys = draw(st.lists(st.sampled_from(_SPEC_KEYS), min_size=1, max_size=4, unique=True))
        parts.append(
            {k: draw(st.lists(_SPEC_VALUES[k], min_size=1, max_size=3, unique=True)) for k in keys}
        )
    return parts


@settings(max_examples=80, deadline=None)
@given(spec=specs())
def test_sweep_spec_expands_to_the_cartesian_product_of_each_part(spec):
    norm = normalize_spec(spec)
    runs = expand_spec(norm)
    expected = [
        tuple(zip(part, combo, strict=True))
        for part in spec
        for combo in itertools.product(*part.values())
    ]
    assert (
        count_runs(norm)
        == len(runs)
        == len(expected)
        == sum(math.prod(len(v) for v in part.values()) for part in spec)
    )
    assert [tuple((k, float(v)) for k, v in r) for r in runs] == [
        tuple((k, float(v)) for k, v in r) for r in expected
    ]


# ---- Pareto front --------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(
    pts=st.lists(
        st.tuples(st.integers(0, 20), st.integers(0, 20)).map(lambda p: (float(p[0]), float(p[1]))),
        min_size=1,
        max_size=40,
    )
)
def test_pareto_front_is_exactly_the_non_dominated_set(pts):
    torque = np.array([p[0] for p in pts])
    volume = np.array([p[1] for p in pts])
    front = pareto_front(torque, volume)
    brute = {
        i
        for i, (ti, vi) in enumerate(pts)
        if not any(tj <= ti and vj >= vi and (tj < ti or vj > vi) for tj, vj in pts)
    }
    assert set(front.tolist()) == brute
    assert np.all(np.diff(volume[front]) >= 0)


# ---- each model-based law on a perfect model -----------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    law=st.sampled_from(["computed_torque", "pid_computed_torque"]),
    dpose=st.tuples(
        st.floats(-0.1, 0.1), st.floats(-0.05, 0.05), st.floats(-0.03, 0.03), st.floats(-2, 2)
    ),
    e=st.lists(st.floats(-0.02, 0.02), min_size=4, max_size=4),
    e_dot=st.lists(st.floats(-0.5, 0.5), min_size=4, max_size=4),
    acc=st.lists(st.floats(-20, 20), min_size=4, max_size=4),
    kp=st.floats(1.0, 5e4),
    kd=st.floats(1.0, 500.0),
)
def test_a_perfect_model_gives_the_linear_error_dynamics(proto, law, dpose, e, e_dot, acc, kp, kd):
    """Computed torque with the plant's own model (rigid, the robot's friction, no lambda):
    the plant's forward dynamics under the law's torque is exactly
    ``theta_ddot = theta_ddot_d - kp e - kd e_dot`` (the law's defining property, Eq. 25);
    PID computed torque at its first step has integrated one period of the error
    (``z = e T``, the rectangle rule of the law) and adds ``-ki z``."""
    model = proto._model
    pose = proto.home + np.array(dpose)
    try:
        theta = proto.inverse_kinematics(pose)
    except sf.SchoenfliesError:
        assume(False)
    e, e_dot, acc = np.array(e), np.array(e_dot), np.array(acc)
    theta_d = theta - e
    rng = np.random.default_rng(0)
    theta_dot = rng.normal(scale=0.5, size=4)
    theta_dot_d = theta_dot - e_dot
    gains = {"kp": kp, "kd": kd, "lam": 0.0}
    if law == "pid_computed_torque":
        gains["ki"] = 0.5 * kp * kd
    ctrl = _core.Controller(
        model, law, gains, mass_model="rigid", friction="params", torque_limits=[math.inf] * 4
    )
    tau = ctrl.torque(theta, theta_dot, theta_d, theta_dot_d, acc, pose=pose, period=2.5e-4)
    qdd = _core.forward_dynamics(
        model, pose[None], theta[None], theta_dot[None], tau[None], "rigid", "plant", 0.0
    )[0]
    expected = acc - kp * e - kd * e_dot - gains.get("ki", 0.0) * 2.5e-4 * e
    np.testing.assert_allclose(qdd, expected, rtol=1e-9, atol=1e-9 * (1 + np.abs(expected).max()))
