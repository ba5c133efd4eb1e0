"""simulate_batch: many runs in one native call equal single simulate calls bit for bit; the
table's metrics are SimulationResult.metrics; errors name the run; bad input is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

import schoenflies as sf
from schoenflies import batch as batch_mod
from schoenflies.control import PD, ComputedTorque, PIDComputedTorque

LOGS = (
    "t",
    "theta",
    "theta_dot",
    "theta_d",
    "theta_dot_d",
    "theta_ddot_d",
    "tau",
    "pose",
    "pose_dot",
    "pose_d",
    "saturation",
)


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(robot=robot)


def same(a: sf.SimulationResult, b: sf.SimulationResult) -> None:
    for f in LOGS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape and x.dtype == y.dtype, f
        assert np.array_equal(x, y), f"{f} differs"
    oa = {k: v for k, v in a.options.items() if k != "wall_time_s"}
    ob = {k: v for k, v in b.options.items() if k != "wall_time_s"}
    assert oa.keys() == ob.keys()
    for k in oa:
        assert np.array_equal(np.asarray(oa[k]), np.asarray(ob[k])) or oa[k] == ob[k], k


@pytest.fixture(scope="module")
def mixed(robot, cycle):
    """A batch of different robots (geometry and masses), payloads, rates, gains, laws, plants,
    noise and cycles, and the same runs one by one."""
    heavy = robot.replace({"inertia.payload": 1.6})
    wider = robot.replace({"geometry.r": float(robot.params["geometry.r"]) * 1.03})
    runs = [
        {},
        {"controller": ComputedTorque(kp=400.0, kd=40.0), "plant_payload": 0.3},
        {"robot": heavy, "control_rate": 2000.0},
        {"robot": wider, "controller": ComputedTorque(model="rigid", friction="params")},
        {"controller": PIDComputedTorque(ki=2000.0), "plant": "lumped", "substeps": 2},
        {"controller": PD(kp=60.0, kd=1.5), "controller_payload": 0.1, "control_rate": 8000.0},
        {"angle_noise": 1e-5, "torque_noise": 0.05, "seed": 7, "encoder_counts": 2**18},
        {"control_rate": None, "sample_rate": 2000.0, "robot": heavy},
        {"cycles": 2, "velocity_estimator": "difference", "delay": 1},
    ]
    b = sf.simulate_batch(robot, cycle, runs=runs, threads=2)
    singles = []
    for r in runs:
        kw = dict(r)
        rb = kw.pop("robot", robot)
        c = kw.pop("controller", None)
        singles.append(sf.simulate(rb, cycle, c, **kw))
    return runs, b, singles


def test_every_run_is_bit_for_bit_the_single_simulate(mixed):
    runs, b, singles = mixed
    assert len(b) == len(runs) and len(b.results) == len(runs)
    for got, want in zip(b.results, singles, strict=True):
        same(got, want)


def test_the_table_rows_are_the_metrics_of_the_results(mixed):
    runs, b, singles = mixed
    tab = b.table
    assert list(tab["run"]) == list(range(len(runs)))
    assert (tab["status"] == "ok").all()
    for i, res in enumerate(singles):
        m = res.metrics
        row = tab.loc[i]
        assert row["iae_rad_s"] == m["iae_rad_s"]
        assert row["itae_rad_s2"] == m["itae_rad_s2"]
        assert row["peak_orientation_error_deg"] == m["peak_orientation_error_deg"]
        assert row["peak_position_error_mm"] == max(m["peak_position_error_mm"])
        for j in range(4):
            assert row[f"rms_tau_{j + 1}_Nm"] == m["rms_tau_Nm"][j]
            assert row[f"saturation_{j + 1}"] == m["saturation_counts"][j]
    # the inputs are in the table, with the effective values
    assert tab.loc[1, "kp"] == 400.0 and tab.loc[1, "plant_payload_kg"] == 0.3
    assert tab.loc[2, "plant_payload_kg"] == 1.6 and tab.loc[2, "control_rate_Hz"] == 2000.0
    assert math.isnan(tab.loc[7, "control_rate_Hz"]) and tab.loc[7, "sample_rate_Hz"] == 2000.0
    assert tab.loc[5, "law"] == "pd" and tab.loc[5, "controller_payload_kg"] == 0.1
    assert tab.loc[6, "seed"] == 7 and tab.loc[6, "angle_noise"] == 1e-5
    assert tab.loc[0, "angle_noise"] == 0.0  # an option set in one run is a column for all


def test_metrics_agree_with_an_independent_numpy_computation(mixed):
    _, b, _ = mixed
    res = b.results[6]
    e = (res.theta - res.theta_d + np.pi) % (2 * np.pi) - np.pi
    norm = np.linalg.norm(e, axis=1)
    pe = res.pose - res.pose_d
    m = res.metrics
    assert m["iae_rad_s"] == pytest.approx(np.trapezoid(norm, res.t), rel=1e-12)
    assert m["ise_rad2_s"] == pytest.approx(np.trapezoid(norm**2, res.t), rel=1e-12)
    assert m["itae_rad_s2"] == pytest.approx(
        np.trapezoid((res.t - res.t[0]) * norm, res.t), rel=1e-12
    )
    # the wrap (a + pi) % 2 pi - pi rounds at 1 ulp of pi
    np.testing.assert_allclose(m["peak_e_rad"], np.max(np.abs(e), axis=0), rtol=0, atol=1e-15)
    np.testing.assert_allclose(m["rms_tau_Nm"], np.sqrt(np.mean(res.tau**2, axis=0)), rtol=1e-13)
    np.testing.assert_allclose(
        m["peak_position_error_mm"], 1e3 * np.max(np.abs(pe[:, :3]), axis=0), rtol=1e-14
    )
    k = np.argmax(np.abs(pe[:, :3]), axis=0)
    np.testing.assert_array_equal(m["position_error_at_peak_mm"], 1e3 * pe[k, np.arange(3)])


def test_metrics_cycle_is_the_metrics_of_that_cycle(robot, cycle):
    b = sf.simulate_batch(
        robot, cycle, runs=[{"cycles": 3}, {"cycles": 2, "seed": 1}], metrics_cycle=-1
    )
    for i in range(2):
        m = b.results[i].cycle(-1).metrics
        assert b.rows[i]["iae_rad_s"] == m["iae_rad_s"]
        assert b.rows[i]["peak_tau_2_Nm"] == m["peak_tau_Nm"][1]
        assert b.rows[i]["saturation_1"] == m["saturation_counts"][0]
    with pytest.raises(sf.ParameterError, match="metrics_cycle") as ei:
        sf.simulate_batch(robot, cycle, runs=[{"cycles": 2}], metrics_cycle=2)
    assert ei.value.run == 0


def test_threads_and_kept_logs_do_not_change_the_rows(robot, cycle):
    ctrls = [ComputedTorque(kp=kp, kd=kd) for kp, kd in [(955, 1000), (300, 35), (800, 80)]]
    one = sf.simulate_batch(robot, cycle, controllers=ctrls, threads=1)
    two = sf.simulate_batch(robot, cycle, controllers=ctrls, threads=2, keep_results=False)
    assert two.results is None
    assert one.rows == two.rows
    assert one.threads == 1 and two.threads == 2
    np.testing.assert_array_equal(two.metric("iae_rad_s"), [r["iae_rad_s"] for r in one.rows])


def test_a_diverging_run_fails_fast_naming_the_run(robot, cycle):
    ctrls = [ComputedTorque(), PD(kp=1.0, kd=1.0), ComputedTorque(kp=300.0, kd=35.0)]
    with pytest.raises(sf.SimulationDivergedError, match=r"^run 1 \(controller=PD\(kp=1.0") as ei:
        sf.simulate_batch(robot, cycle, controllers=ctrls, max_error=0.01)
    assert ei.value.run == 1 and 0.0 < ei.value.time < 0.5


def test_record_keeps_the_other_runs_and_marks_the_failed_one(robot, cycle):
    ctrls = [PD(kp=1.0, kd=1.0), ComputedTorque(), PD(kp=0.5, kd=0.1)]
    b = sf.simulate_batch(robot, cycle, controllers=ctrls, max_error=0.01, on_error="record")
    assert list(b.table["status"]) == [
        "SimulationDivergedError",
        "ok",
        "SimulationDivergedError",
    ]
    assert b.results[0] is None and b.results[2] is None
    assert sorted(b.errors) == [0, 2] and b.errors[2].run == 2
    assert "run 0 (controller=PD" in b.rows[0]["error"]
    assert math.isnan(b.rows[0]["iae_rad_s"])
    same(b.results[1], sf.simulate(robot, cycle, ComputedTorque(), max_error=0.01))


@pytest.mark.parametrize(
    ("kwargs", "key", "match"),
    [
        ({"runs": []}, "runs", "empty"),
        ({}, "runs", "no runs"),
        ({"runs": [{}], "controllers": [None, None]}, "controllers", "one entry per run"),
        ({"runs": [{"kp": 3.0}]}, "kp", "not an option of simulate"),
        ({"runs": [{}], "bogus": 1}, "bogus", "not an option"),
        ({"runs": [{}, {"control_rate": -5.0}]}, "control_rate", r"^run 1 \(control_rate=-5.0"),
        ({"runs": [{"plant": "mujoco"}]}, "plant", "built-in plants"),
        ({"runs": [{}], "threads": 0}, "threads", "threads"),
        ({"runs": [{}], "on_error": "ignore"}, "on_error", "raise"),
        ({"runs": {"seed": 1}}, "runs", "must be a list"),
        ({"runs": [3]}, "runs", "expected a dict"),
    ],
)
def test_bad_input_is_refused_before_any_run(robot, cycle, kwargs, key, match):
    with pytest.raises(sf.ParameterError, match=match) as ei:
        sf.simulate_batch(robot, cycle, **kwargs)
    assert ei.value.key == key


def test_a_python_controller_is_refused_with_the_run(robot, cycle):
    class Mine(sf.Controller):
        def torque(self, t, theta, theta_dot, reference):
            return np.zeros(4)

    with pytest.raises(sf.ParameterError, match=r"run 1 .*written in Python") as ei:
        sf.simulate_batch(robot, cycle, controllers=[ComputedTorque(), Mine()])
    assert ei.value.run == 1


def test_too_many_logs_are_refused_before_allocating(robot, cycle, monkeypatch):
    monkeypatch.setattr(batch_mod, "MAX_LOG_BYTES", 1000)
    with pytest.raises(sf.ParameterError, match=r"GiB.*keep_results=False") as ei:
        sf.simulate_batch(robot, cycle, runs=[{}, {}])
    assert ei.value.key == "keep_results" and ei.value.value == 2 * 320 * 2001
    b = sf.simulate_batch(robot, cycle, runs=[{}, {}], keep_results=False)
    assert len(b) == 2


def test_functions_named_like_their_module_stay_functions():
    """``sf.identify`` is the function however its subpackage was first imported (the import
    system binds a loaded submodule as its package's attribute: after
    ``sf.excitation_trajectory``, ``sf.identify`` was the module, and docs/identification.md's
    snippet failed with "'module' object is not callable")."""
    import subprocess
    import sys

    code = (
        "import schoenflies as sf, types; sf.excitation_trajectory; "
        "import schoenflies.identify, schoenflies.sweep, schoenflies.stability; "
        "from schoenflies.identify import load_log; "
        "bad = [n for n in ('identify', 'sweep', 'stability') "
        "       if isinstance(getattr(sf, n), types.ModuleType) or not callable(getattr(sf, n))]; "
        "assert not bad, bad; assert sf.identify.__module__ == 'schoenflies.identify.estimation'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_import_schoenflies_leaves_the_heavy_dependencies_for_later():
    """``import schoenflies`` loads no scipy, matplotlib, pandas or mujoco (the lazy names
    load them on first use), and every name of ``__all__`` still resolves."""
    import subprocess
    import sys

    code = (
        "import sys, schoenflies as sf; "
        "heavy = [m for m in ('scipy', 'matplotlib', 'pandas', 'mujoco') if m in sys.modules]; "
        "assert not heavy, heavy; "
        "[getattr(sf, n) for n in sf.__all__]; "
        "assert 'scipy' in sys.modules and sf.optimize.DEFAULT_BOUNDS; "
        "assert set(sf.__all__) <= set(dir(sf)); "
        "from schoenflies import *"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = sf.nope
