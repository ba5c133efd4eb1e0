"""The payload schedule (``schoenflies.payload``, ``docs/payload.md``): the core's schedule
against a plain Python reference, a constant schedule equal to the fixed payload bit for bit,
the controller told the true schedule tracking better in the periodic steady state, batch
runs equal to single ones, and every bad input refused by name."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import schoenflies as sf
from schoenflies import PayloadSchedule


@pytest.fixture(scope="module")
def robot() -> sf.Robot:
    return sf.Robot.prototype()


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(robot=robot)


def _reference_mass(points: list[tuple[float, float]], period: float, t: float) -> float:
    """The schedule's definition, written plainly: ``t`` modulo the period (Rust's
    ``rem_euclid``: C's fmod, plus the period if negative); the last breakpoint at or before
    it, or the last of the period before the first."""
    tau = math.fmod(t, period)
    if tau < 0.0:
        tau += period
    before = [m for (tk, m) in points if tk <= tau]
    return before[-1] if before else points[-1][1]


@st.composite
def schedules(draw):
    period = draw(st.floats(1e-3, 100.0))
    n = draw(st.integers(1, 16))
    fractions = sorted(set(draw(st.lists(st.floats(0.0, 0.999), min_size=n, max_size=n))))
    times = sorted({f * period for f in fractions})
    masses = draw(st.lists(st.floats(0.0, 1000.0), min_size=len(times), max_size=len(times)))
    return list(zip(times, masses, strict=True)), period


@settings(max_examples=200, deadline=None)
@given(schedules(), st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=20))
def test_mass_at_is_the_plain_definition(sched, ts):
    points, period = sched
    s = PayloadSchedule(points, period=period)
    assert s.breakpoints == points and s.period == period
    got = s.mass_at(np.array(ts))
    want = [_reference_mass(points, period, t) for t in ts]
    assert got.tolist() == want
    assert s.mass_at(ts[0]) == want[0] and isinstance(s.mass_at(ts[0]), float)
    assert s.max_mass == max(m for _, m in points)
    assert s.holding(ts[0]) == (want[0] > 0.0)
    assert pickle.loads(pickle.dumps(s)) == s
    # The time average over one period, by the breakpoints' durations.
    ends = [t for t, _ in points[1:]] + [points[0][0] + period]
    mean = sum(m * (e - t) for (t, m), e in zip(points, ends, strict=True)) / period
    assert s.mean_mass == pytest.approx(mean, rel=1e-12, abs=1e-9)


def test_pick_and_place_takes_the_cycle_s_instants(robot):
    c = sf.pick_and_place_cycle(cpm=100.0, dwell=0.05, robot=robot)
    s = PayloadSchedule.pick_and_place(c, mass=2.0)
    # Out-stroke [0, T/2 - dwell] carries the part; the rests and the return stroke do not.
    assert s.period == c.period == pytest.approx(0.6)
    assert s.breakpoints == [(0.0, 2.0), (0.3 - 0.05, 0.0)]
    assert s.mass_at([0.0, 0.2, 0.26, 0.55, 0.6]).tolist() == [2.0, 2.0, 0.0, 0.0, 2.0]
    assert "2 kg from 0 ms" in str(s)
    assert PayloadSchedule.pick_and_place(c).max_mass == 1.0


def _same(a, b) -> None:
    for name in ("theta", "theta_dot", "tau", "pose"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_a_constant_schedule_is_the_fixed_payload_bit_for_bit(robot, cycle):
    """At the robot's own payload a constant schedule is the robot; at another mass it is the
    fixed payload on the lumped plant, and on the rigid one the robot whose part's inertia is
    scaled with the mass (the schedule's rule, ``docs/payload.md``)."""
    T = cycle.period
    m0 = float(robot.params["inertia.payload"])
    _same(
        sf.simulate(robot, cycle, drive="ideal"),
        sf.simulate(
            robot,
            cycle,
            drive="ideal",
            plant_payload=PayloadSchedule.constant(m0, T),
            controller_payload=PayloadSchedule.constant(m0, T),
        ),
    )
    _same(
        sf.simulate(robot, cycle, plant="lumped", drive="ideal", plant_payload=2.0),
        sf.simulate(
            robot,
            cycle,
            plant="lumped",
            drive="ideal",
            plant_payload=PayloadSchedule.constant(2.0, T),
        ),
    )
    i0 = float(robot.params["inertia.payload_inertia"])
    scaled = robot.replace({"inertia.payload_inertia": i0 * (2.0 / m0)})
    _same(
        sf.simulate(scaled, cycle, drive="ideal", plant_payload=2.0, controller_payload=0.5),
        sf.simulate(
            robot,
            cycle,
            drive="ideal",
            plant_payload=PayloadSchedule.constant(2.0, T),
            controller_payload=PayloadSchedule.constant(0.5, T),
        ),
    )


@pytest.mark.parametrize(
    ("controller", "ratio"),
    [
        # The plant's own model (rigid, its friction): told the schedule it tracks as a
        # perfect model does (measured 0.058 mm, 0.009 deg against 9.3 mm, 1.9 deg).
        (sf.ComputedTorque(kp=2500.0, kd=100.0, lam=0.0, model="rigid", friction="params"), 0.05),
        # The paper's lumped model (measured 2.8 mm, 8.6 deg against 9.1 mm, 43 deg).
        (sf.ComputedTorque(kp=2500.0, kd=100.0), 0.5),
    ],
)
def test_the_controller_told_the_schedule_tracks_better_in_the_steady_state(
    robot, cycle, controller, ratio
):
    """1.5 kg picked at the start of the out-stroke and placed at its end: computed torque
    whose model follows the gripper's schedule against the same law holding the robot's
    nominal 1 kg all cycle, in the periodic steady state: the loop's Floquet certificate says
    how many cycles a perturbation needs to settle (``settle_cycles``, as ``tune`` judges the
    steady state), the run is three cycles longer (the start is no small perturbation) and its
    last cycle is compared (settled by ``steady_state_cycle``)."""
    sched = PayloadSchedule.pick_and_place(cycle, mass=1.5)
    opts = dict(drive="ideal", plant_payload=sched)
    cert = sf.stability(robot, cycle, controller, controller_payload=sched, **opts)
    assert cert.stable
    n = math.ceil(cert.settle_cycles(0.01)) + 3
    told = sf.simulate(robot, cycle, controller, cycles=n, controller_payload=sched, **opts)
    nominal = sf.simulate(robot, cycle, controller, cycles=n, **opts)
    for r in (told, nominal):
        k = r.steady_state_cycle(0.01)
        assert k is not None, r.cycle_peaks()
    a, b = told.cycle(-1).metrics, nominal.cycle(-1).metrics
    assert max(a["peak_position_error_mm"]) < ratio * max(b["peak_position_error_mm"])
    assert a["peak_orientation_error_deg"] < ratio * b["peak_orientation_error_deg"]
    assert a["iae_rad_s"] < ratio * b["iae_rad_s"]


def test_a_batch_run_with_a_schedule_is_the_single_run(robot, cycle):
    sched = PayloadSchedule.pick_and_place(cycle, mass=0.8)
    runs = [{"plant_payload": sched}, {"plant_payload": sched, "controller_payload": sched}]
    batch = sf.simulate_batch(robot, cycle, runs=runs, drive="ideal")
    for run, res in zip(runs, batch.results, strict=True):
        _same(res, sf.simulate(robot, cycle, drive="ideal", **run))
    rows = batch.rows
    assert rows[0]["plant_payload_kg"] == 0.8 and rows[0]["plant_payload_schedule"] == repr(sched)
    assert rows[1]["controller_payload_kg"] == 0.8


@pytest.mark.parametrize(
    ("points", "period", "key"),
    [
        ([(0.0, 1.0)], 0.0, "payload_schedule.period"),
        ([(0.0, 1.0)], float("nan"), "payload_schedule.period"),
        ([], 0.5, "payload_schedule"),
        ([(0.0, 1.0)] * 17, 0.5, "payload_schedule"),
        ([(0.5, 1.0)], 0.5, "payload_schedule.time"),  # not over one period
        ([(-0.1, 1.0)], 0.5, "payload_schedule.time"),
        ([(0.3, 1.0), (0.1, 0.0)], 0.5, "payload_schedule.time"),  # out of order
        ([(0.1, 1.0), (0.1, 0.0)], 0.5, "payload_schedule.time"),
        ([(0.0, -1.0)], 0.5, "payload_schedule.mass"),
        ([(0.0, float("nan"))], 0.5, "payload_schedule.mass"),
        ([(0.0, 2000.0)], 0.5, "payload_schedule.mass"),
        ([(0.0, "1")], 0.5, "payload_schedule.mass"),
        ([0.0], 0.5, "payload_schedule"),
        ("0.0 1.0", 0.5, "payload_schedule"),
    ],
)
def test_bad_schedules_are_refused_naming_what_is_wrong(points, period, key):
    with pytest.raises(sf.ParameterError) as ei:
        PayloadSchedule(points, period=period)
    assert ei.value.key == key, str(ei.value)


def test_bad_uses_of_a_schedule_are_refused_by_name(robot, cycle):
    sched = PayloadSchedule.pick_and_place(cycle, mass=1.0)
    other = PayloadSchedule([(0.0, 1.0), (0.2, 0.0)], period=0.4)
    cases = [
        # The schedule's period is not the cycle's (both named in the message).
        (lambda: sf.simulate(robot, cycle, plant_payload=other), "plant_payload"),
        (lambda: sf.simulate(robot, cycle, controller_payload=other), "controller_payload"),
        (lambda: sf.stability(robot, cycle, plant_payload=other), "plant_payload"),
        # A schedule where a number is expected, and neither a number nor a schedule.
        (lambda: sf.simulate(robot, cycle, max_error=sched), "max_error"),
        (lambda: sf.simulate(robot, cycle, plant_payload="1 kg"), "plant_payload"),
        (lambda: sf.simulate(robot, cycle, plant_payload=True), "plant_payload"),
        (lambda: sf.simulate(robot, cycle, plant_payload=-1.0), "plant_payload"),
        # A general trajectory has no pick and place instants.
        (
            lambda: PayloadSchedule.pick_and_place(
                sf.CartesianTrajectory(cycle.t, cycle.pose, cycle.pose_dot, cycle.pose_ddot)
            ),
            "cycle",
        ),
        (lambda: PayloadSchedule.pick_and_place(cycle, mass=-2.0), "payload_schedule.mass"),
    ]
    for run, key in cases:
        with pytest.raises(sf.ParameterError) as ei:
            run()
        assert ei.value.key == key, str(ei.value)
    with pytest.raises(sf.ParameterError, match=r"400 ms.*500 ms"):
        sf.simulate(robot, cycle, plant_payload=other)
    # The core refuses a number where its run option is a schedule, by name.
    from schoenflies import _core

    pose = np.tile(robot.home, (11, 1))
    zero = np.zeros((11, 4))
    ctrl = sf.ComputedTorque().build(robot)
    with pytest.raises(sf.ParameterError) as ei:
        _core.simulate(
            robot._model,
            ctrl,
            0.0,
            1e-3,
            pose,
            zero,
            zero,
            period=1e-3,
            steps=10,
            plant_payload=1.0,
        )
    assert ei.value.key == "plant_payload" and "schedule" in str(ei.value)
    with pytest.raises(sf.ParameterError) as ei:
        _core.Controller(robot._model, "computed_torque", {}, payload="heavy")
    assert ei.value.key == "payload"

    # A plant written in Python carries its own payload.
    class Still:
        def reset(self, pose, pose_dot):
            return np.zeros((4, 4))

        def step(self, tau, period):
            return np.zeros((4, 4))

    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot, cycle, plant=Still(), plant_payload=sched)
    assert ei.value.key == "plant_payload"


def test_a_sweep_picks_and_places_on_each_run_s_own_cycle(robot, cycle):
    """``pick_and_place`` [kg] is a sweep key in user words: each run's schedule is built on
    that run's cycle (here 100 and 120 cycles/min), equal to the run made by hand."""
    res = sf.sweep(robot, cycle, {"pick_and_place": [1.5], "cpm": [100.0, 120.0]}, drive="ideal")
    for cpm, iae in zip([100.0, 120.0], res.table["iae_rad_s"], strict=True):
        c = sf.pick_and_place_cycle(cpm=cpm, robot=robot)
        s = PayloadSchedule.pick_and_place(c, mass=1.5)
        assert iae == sf.simulate(robot, c, drive="ideal", plant_payload=s).metrics["iae_rad_s"]
    told = sf.sweep(robot, cycle, {"seed": [0]}, pick_and_place=1.5, gripper_signal=True)
    s = PayloadSchedule.pick_and_place(cycle, mass=1.5)
    want = sf.simulate(robot, cycle, plant_payload=s, controller_payload=s).metrics["iae_rad_s"]
    assert told.table["iae_rad_s"][0] == want
    for kw, key in (
        (dict(gripper_signal=True), "gripper_signal"),
        (dict(pick_and_place=1.0, plant_payload=0.5), "pick_and_place"),
        (dict(pick_and_place=-1.0), "pick_and_place"),
    ):
        with pytest.raises(sf.ParameterError) as ei:
            sf.sweep(robot, cycle, {"seed": [0]}, **kw)
        assert ei.value.key == key, str(ei.value)


def test_max_rate_verifies_the_picked_and_placed_payload(robot):
    """The closed-loop checks of max_rate run the schedule on the timed cycle itself: the part
    is placed where the time-optimal out-stroke ends (its first piece)."""
    plain = sf.max_rate(robot, payload=2.0, motion_laws=["cycloidal"])
    res = sf.max_rate(robot, payload=2.0, motion_laws=["cycloidal"], pick_and_place=True)
    assert res.cpm_time_optimal == plain.cpm_time_optimal  # the timing carries it all cycle
    v = res.verification_time_optimal
    s = v.result.options["plant_payload"]
    fast = res.time_optimal
    assert s.period == fast.period
    assert s.breakpoints == [(0.0, 2.0), (fast.meta["pieces"][0]["duration"], 0.0)]
    std = res.verification_standard.result.options["plant_payload"]
    assert std == PayloadSchedule.pick_and_place(res.standard, mass=2.0)
    # The controller holds the 2 kg all cycle: the empty return stroke is tracked worse.
    assert max(v.peak_position_error_mm) > max(
        plain.verification_time_optimal.peak_position_error_mm
    )


def test_the_cli_picks_and_places(tmp_path):
    import json

    from typer.testing import CliRunner

    from schoenflies.cli import app

    runner = CliRunner()
    args = ["simulate", "--drive", "ideal", "--json", "--pick-and-place", "1.5"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    fixed = json.loads(r.stdout)
    r = runner.invoke(app, [*args, "--gripper-signal"])
    told = json.loads(r.stdout)
    assert told["pick_and_place_kg"] == 1.5
    robot = sf.Robot.prototype()
    c = sf.pick_and_place_cycle(robot=robot)
    s = PayloadSchedule.pick_and_place(c, mass=1.5)
    want = sf.simulate(robot, c, drive="ideal", plant_payload=s, controller_payload=s)
    assert told["metrics"]["iae_rad_s"] == pytest.approx(want.metrics["iae_rad_s"], rel=1e-12)
    assert fixed["metrics"]["iae_rad_s"] > told["metrics"]["iae_rad_s"]
    for bad, flag in (
        (["--pick-and-place", "-1"], "--pick-and-place"),
        (["--gripper-signal"], "--gripper-signal"),
    ):
        r = runner.invoke(app, ["simulate", "--drive", "ideal", *bad])
        assert r.exit_code == 2 and flag in r.output, r.output
    r = runner.invoke(app, ["max-rate", "--payload", "1", "--pick-and-place"])
    assert r.exit_code == 0, r.output
