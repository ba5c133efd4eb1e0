"""Issue #23's first "must show": a part picked and placed every cycle, a controller that assumes
no part, and adaptive computed torque with the gripper's signal, judged in the periodic steady
state on the robot's drive against computed torque told the true schedule and computed torque
with the fixed nominal payload; the adaptive loop certified by ``sf.stability`` with its
estimate in the loop's state."""

from __future__ import annotations

import numpy as np
import pytest

import schoenflies as sf

CYCLES = 12
MODEL = dict(model="rigid", friction="params", lam=0.0)


@pytest.fixture(scope="module")
def setup():
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120, robot=robot)
    part = sf.PayloadSchedule.pick_and_place(cycle, mass=1.0)
    return robot, cycle, part


def _peaks(res: sf.SimulationResult) -> tuple[float, float]:
    m = res.cycle(-1).metrics
    return float(np.max(m["peak_position_error_mm"])), float(m["peak_orientation_error_deg"])


@pytest.fixture(scope="module")
def runs(setup):
    robot, cycle, part = setup
    ct = sf.ComputedTorque(**MODEL)
    kw = dict(cycles=CYCLES, plant_payload=part)  # the robot's drive (the default)
    return {
        "told": sf.simulate(robot, cycle, ct, controller_payload=part, **kw),
        "nominal": sf.simulate(robot, cycle, ct, **kw),  # the file's 1 kg, all cycle
        "adaptive": sf.simulate(
            robot,
            cycle,
            sf.AdaptiveComputedTorque(gripper=part, **MODEL),
            controller_payload=0.0,  # the model assumes no part: the estimate starts at 0
            **kw,
        ),
    }


def test_adaptive_tracks_within_1_5x_of_the_told_schedule_and_beats_the_nominal(runs):
    told, nominal, adaptive = (_peaks(runs[k]) for k in ("told", "nominal", "adaptive"))
    # Position and orientation, each: within 1.5x of computed torque told the schedule ...
    assert adaptive[0] <= 1.5 * told[0], (adaptive, told)
    assert adaptive[1] <= 1.5 * told[1], (adaptive, told)
    # A headline the loop holds: no saturated sample in the steady-state cycle.
    for k in ("told", "adaptive"):
        assert sum(runs[k].cycle(-1).metrics["saturation_counts"]) == 0, k
    # ... and far better than the fixed nominal payload (tens of mm and degrees there).
    assert adaptive[0] < 0.2 * nominal[0], (adaptive, nominal)
    assert adaptive[1] < 0.2 * nominal[1], (adaptive, nominal)


def test_the_payload_estimate_converges_to_the_part_s_mass(runs):
    est = runs["adaptive"].parameter_estimate
    assert est.names == ("payload",) and est.units == ("kg",)
    assert est.values[0, 0] == 0.0  # started from "no part"
    last = runs["adaptive"].cycle(-1).law_state[:, 0]
    # Within 5 % over the whole last cycle (the gripper's signal gates the column: the
    # estimate is the part's mass, constant over the cycle up to the drive's noise).
    assert np.all(np.abs(last - 1.0) < 0.05), (last.min(), last.max())


def test_the_adaptive_loop_is_certified_with_its_estimate_in_the_state(setup, runs):
    robot, cycle, part = setup
    st = sf.stability(
        robot,
        cycle,
        sf.AdaptiveComputedTorque(gripper=part, **MODEL),
        plant_payload=part,
        controller_payload=0.0,
    )
    names = [n for n in st.state_names if n.startswith("law.")]
    assert names == ["law.payload [kg]"]
    assert st.stable and st.spectral_radius < 0.9
    k = st.state_names.index(names[0])
    # The orbit's estimate is the simulated steady state's (the certificate and the run agree).
    last = runs["adaptive"].cycle(-1).law_state[0, 0]
    assert st.orbit[k] == pytest.approx(last, abs=0.02)
    assert st.orbit[k] == pytest.approx(1.0, rel=0.05)


def test_the_gripper_signal_s_bad_input_is_named(setup):
    robot, cycle, part = setup
    c100 = sf.pick_and_place_cycle(cpm=100, robot=robot)
    p100 = sf.PayloadSchedule.pick_and_place(c100, mass=1.0)
    act = sf.AdaptiveComputedTorque(gripper=part, **MODEL)  # a 120 cpm gripper
    # A gripper schedule of another cycle (100 cpm): refused, not read modulo its own period.
    with pytest.raises(sf.ParameterError, match="period") as e:
        sf.simulate(robot, c100, act, plant_payload=p100)
    assert e.value.key == "gripper"
    with pytest.raises(sf.ParameterError) as e:
        sf.stability(robot, c100, act, plant_payload=p100)
    assert e.value.key == "gripper"
    # The law estimates the payload: a model following a schedule is refused, not ignored.
    with pytest.raises(sf.ParameterError) as e:
        sf.simulate(
            robot,
            cycle,
            sf.AdaptiveComputedTorque(**MODEL),
            plant_payload=part,
            controller_payload=part,
        )
    assert e.value.key == "controller_payload"
    # The gripper's own values, checked when the law is made, named `gripper`.
    for bad in ({"period": 0.5, "points": [(0.0, -1.0)]}, {"period": 0.5, "points": [(0.6, 1.0)]}):
        with pytest.raises(sf.ParameterError) as e:
            sf.AdaptiveComputedTorque(gripper=bad)
        assert e.value.key == "gripper"


def test_a_sweep_s_gripper_signal_reaches_the_adaptive_law(setup):
    robot, cycle, _part = setup
    r = sf.sweep(
        robot,
        cycle,
        {"gripper_signal": [True, False]},
        controller=sf.AdaptiveComputedTorque(**MODEL),
        drive="ideal",
        pick_and_place=1.5,
    )
    iae = r.table["iae_rad_s"].to_numpy()
    assert list(r.table["status"]) == ["ok", "ok"]
    assert iae[0] < 0.5 * iae[1]  # the signal gates the payload column: it tracks better
    # The part's mass swept, the signal fixed: accepted (the base case takes the first mass).
    sf.sweep(robot, cycle, {"pick_and_place": [0.5, 1.5]}, gripper_signal=True, drive="ideal")
