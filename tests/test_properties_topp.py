"""Property test of the time-optimal timing (``sf.time_optimal``, TOPP-RA in the core) over
random paths, per-joint torque and speed limits, margins, payloads, mass models and friction.

Two independent references, neither the core's path dynamics:

- the limits: the model's own inverse dynamics (``Robot.inverse_dynamics``, the same mass
  model and friction) on the timed motion, sampled densely, against ``margin * torque_limits``
  and ``speed_limits``;
- the duration: each rest-to-rest piece of the path timed by a standard motion law
  (``from_waypoints``: the same straight geometry, another timing), its duration scaled
  uniformly and bisected to the shortest one that is itself checked feasible on a dense
  sampling. The time-optimal piece is never longer than that feasible law.
"""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import schoenflies as sf

#: Relative slack on the limits: the core checks its torques between grid points and
#: measured ratios stay below 1 + 1e-7.
LIMIT_TOL = 1e-6
#: The time-optimal duration may exceed a feasible law's by the grid's discretisation only.
DURATION_TOL = 1e-3
#: Dense sampling of both timings [Hz] (the limits are checked between the result's samples).
DENSE = 20000.0

ROBOT = sf.Robot.prototype()
_PAYLOADED: dict[float, sf.Robot] = {}


def _robot(payload: float) -> sf.Robot:
    if payload not in _PAYLOADED:
        _PAYLOADED[payload] = ROBOT.replace(payload=payload)
    return _PAYLOADED[payload]


def _load(robot, traj, model, friction):
    """Joint torques [N m] and rates [rad/s] of ``traj`` by the model's inverse dynamics."""
    th, thd, thdd = robot.joint_reference(traj.pose, traj.pose_dot, traj.pose_ddot)
    tau = robot.inverse_dynamics(th, thd, thdd, model=model, friction=friction, pose=traj.pose)
    return np.asarray(tau), np.asarray(thd)


def _feasible(robot, traj, tl, sl, model, friction) -> bool:
    tau, thd = _load(robot, traj.resample(sample_rate=DENSE), model, friction)
    return bool(np.all(np.abs(tau) <= tl) and np.all(np.abs(thd) <= sl))


def _shortest_scaled_law(robot, a, b, law, tl, sl, model, friction) -> float:
    """The shortest duration [s] of the rest-to-rest move a -> b with ``law`` that is
    feasible (bisection on the duration; the upper end checked feasible first)."""
    hi = 0.5
    while not _feasible(
        robot, sf.from_waypoints([a, b], durations=[hi], motion_law=law), tl, sl, model, friction
    ):
        hi *= 2.0
        assert hi < 100.0, "no scaled law is feasible: the limits are too low for this test"
    lo = 0.0
    for _ in range(18):
        mid = 0.5 * (lo + hi)
        traj = sf.from_waypoints([a, b], durations=[mid], motion_law=law)
        if _feasible(robot, traj, tl, sl, model, friction):
            hi = mid
        else:
            lo = mid
    return hi


offset = st.tuples(
    st.floats(-0.1, 0.1), st.floats(-0.06, 0.06), st.floats(-0.04, 0.04), st.floats(-0.8, 0.8)
)


@settings(max_examples=10, deadline=None)
@given(
    offsets=st.lists(offset, min_size=2, max_size=3),
    torque=st.lists(st.floats(40.0, 120.0), min_size=4, max_size=4),
    speed=st.lists(st.one_of(st.just(np.inf), st.floats(3.0, 40.0)), min_size=4, max_size=4),
    margin=st.floats(0.5, 1.0),
    payload=st.sampled_from([0.0, 1.0, 2.5]),
    model=st.sampled_from(["rigid", "lumped"]),
    friction=st.sampled_from(["plant", "none"]),
    law=st.sampled_from(["cycloidal", "poly5"]),
)
def test_time_optimal_keeps_every_limit_and_beats_a_feasible_scaled_law(
    offsets, torque, speed, margin, payload, model, friction, law
):
    robot = _robot(payload)
    way = robot.home + np.array(offsets)
    steps = np.diff(way, axis=0)
    # Moves of a few mm at least (a stop in place is not a piece to time).
    assume(bool(np.all(np.linalg.norm(steps[:, :3], axis=1) + 0.1 * np.abs(steps[:, 3]) > 0.02)))
    path = sf.from_waypoints(way, durations=[0.5] * len(steps))
    tl = np.array(torque)
    sl = np.array(speed)
    try:
        timed = sf.time_optimal(
            ROBOT,
            path,
            payload=payload,
            torque_limits=tl,
            speed_limits=sl,
            margin=margin,
            model=model,
            friction=friction,
            grid=300,
        )
    except (sf.UnreachablePoseError, sf.SingularityError, sf.TrajectoryError):
        assume(False)  # a path out of the workspace, near a singularity, or under gravity
    limit = margin * tl

    # The limits hold on the result's samples and between them (dense resampling).
    for traj in (timed, timed.resample(sample_rate=DENSE)):
        tau, thd = _load(robot, traj, model, friction)
        ratio = np.abs(tau) / limit
        assert ratio.max() <= 1.0 + LIMIT_TOL, (
            ratio.max(),
            np.unravel_index(ratio.argmax(), ratio.shape),
        )
        assert np.all(np.abs(thd) <= sl * (1.0 + LIMIT_TOL)), np.abs(thd).max(axis=0)
    # It is time-optimal in the sense that matters: some joint is at a limit somewhere.
    tau, thd = _load(robot, timed, model, friction)
    assert max((np.abs(tau) / limit).max(), (np.abs(thd) / sl).max()) >= 0.99

    # Each rest-to-rest piece is no slower than the scaled standard law, checked feasible.
    pieces = timed.meta["pieces"]
    assert len(pieces) == len(steps)
    for j, piece in enumerate(pieces):
        ref = _shortest_scaled_law(robot, way[j], way[j + 1], law, limit, sl, model, friction)
        assert piece["duration"] <= ref * (1.0 + DURATION_TOL), (j, piece["duration"], ref)
    np.testing.assert_allclose(timed.pose[-1], way[-1], atol=1e-9)
