"""Gain optimisation (Eq. 26): known optima, determinism, penalised divergence, bad input."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.optimize import OptimizeResult

import schoenflies as sf


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(robot=robot)


# No model mismatch (lumped plant = lumped controller, no friction, lambda fixed at 0): the
# only error is the zero-order hold's, and it falls as the gains rise, so the optimum is at
# the upper bound.
EXACT = {"plant": "lumped", "plant_friction": "none"}


def test_known_optimum_kd_ends_at_the_bound(robot, cycle):
    res = sf.optimize_gains(
        robot,
        cycle,
        bounds={"kp": (500.0, 500.0), "lam": (0.0, 0.0)},
        maxiter=8,
        popsize=5,
        **EXACT,
        drive="ideal",
    )
    assert res.kd == pytest.approx(1000.0, rel=1e-3)
    assert res.kp == 500.0 and res.lam == 0.0


def test_known_optimum_kp_ends_at_the_bound(robot, cycle):
    res = sf.optimize_gains(
        robot,
        cycle,
        bounds={"kd": (1000.0, 1000.0), "lam": (0.0, 0.0), "kp": (100.0, 1000.0)},
        maxiter=8,
        popsize=5,
        **EXACT,
        drive="ideal",
    )
    assert res.kp == pytest.approx(1000.0, rel=1e-2)
    # Cross-check the claim the test rests on: the objective falls as kp rises.
    f = [
        sf.simulate(
            robot, cycle, sf.ComputedTorque(kp=kp, kd=1000.0, lam=0.0), **EXACT, drive="ideal"
        ).metrics["iae_rad_s"]
        for kp in (200.0, 600.0, 1000.0)
    ]
    assert f[0] > f[1] > f[2]


def test_result_fields_and_the_best_controller(robot, cycle):
    start = time.perf_counter()
    res = sf.optimize_gains(robot, cycle, maxiter=3, popsize=4, seed=1, drive="ideal")
    elapsed = time.perf_counter() - start
    assert isinstance(res, OptimizeResult) and isinstance(res, sf.GainOptimizationResult)
    assert res.x.tolist() == [res.kp, res.kd, res.lam]
    assert res.history.shape == (res.nsim, 4)
    # wall_time is the search's own time in seconds: within the call's.
    assert res.nsim > 12 and 0.0 < res.wall_time <= elapsed
    # Every row of the history is a simulation of its gains: one checked again.
    kp, kd, lam, f = res.history[res.nsim // 2]
    again = sf.simulate(robot, cycle, sf.ComputedTorque(kp=kp, kd=kd, lam=lam), drive="ideal")
    assert again.metrics["iae_rad_s"] == pytest.approx(f, rel=1e-12)
    assert res.fun == pytest.approx(res.history[:, 3].min())
    assert res.controller == sf.ComputedTorque(kp=res.kp, kd=res.kd, lam=res.lam)
    # The objective is the simulation's own metric at the optimum.
    sim = sf.simulate(robot, cycle, res.controller, drive="ideal")
    assert sim.metrics["iae_rad_s"] == pytest.approx(res.fun, rel=1e-12)
    for k, (lo, hi) in sf.optimize.DEFAULT_BOUNDS.items():
        assert lo <= getattr(res, k) <= hi


def test_deterministic_for_a_seed_and_any_worker_count(robot, cycle):
    a = sf.optimize_gains(robot, cycle, maxiter=3, popsize=4, seed=7, workers=1, drive="ideal")
    b = sf.optimize_gains(robot, cycle, maxiter=3, popsize=4, seed=7, workers=2, drive="ideal")
    assert np.array_equal(a.x, b.x) and a.fun == b.fun
    # The history itself, in order (each generation in population order), not only its set.
    assert np.array_equal(a.history, b.history)


def test_custom_and_named_objectives(robot, cycle):
    def peak_x(res):
        return float(np.max(np.abs(res.pose_error[:, 0])))

    res = sf.optimize_gains(
        robot, cycle, objective=peak_x, maxiter=2, popsize=3, polish=False, drive="ideal"
    )
    assert res.objective == "peak_x"
    assert res.fun == pytest.approx(
        peak_x(sf.simulate(robot, cycle, res.controller, drive="ideal"))
    )
    res = sf.optimize_gains(
        robot, cycle, objective="max_pose_error", maxiter=2, popsize=3, polish=False, drive="ideal"
    )
    assert 0 < res.fun < 0.01  # m


def test_divergent_gains_are_penalised_not_raised(robot, cycle):
    # At 400 Hz the sampled loop is unstable for kd > 2 / T = 800 1/s (without torque limits,
    # which would otherwise hold it in a limit cycle).
    res = sf.optimize_gains(
        robot,
        cycle,
        bounds={"kd": (700.0, 1000.0)},
        control_rate=400.0,
        maxiter=2,
        popsize=4,
        polish=False,
        torque_limits=[np.inf] * 4,
        drive="ideal",
    )
    assert res.ndiverged > 0
    assert np.isfinite(res.fun) and res.fun < sf.optimize.DIVERGED_PENALTY
    assert res.kd < 800.0


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"bounds": {"ki": (0, 1)}}, "bounds.ki"),
        ({"bounds": {"kp": (10.0, 1.0)}}, "bounds.kp"),
        ({"bounds": {"kd": (-1.0, 5.0)}}, "bounds.kd"),
        ({"bounds": {"lam": (0.0, np.inf)}}, "bounds.lam"),
        ({"bounds": {"kp": 5.0}}, "bounds.kp"),
        ({"objective": "fastest"}, "objective"),
        ({"objective": 3}, "objective"),
        ({"maxiter": 0}, "maxiter"),
        ({"popsize": 1}, "popsize"),
        ({"tol": -1.0}, "tol"),
        ({"workers": 0}, "workers"),
        ({"cycles": 0}, "cycles"),
        ({"controller": sf.PD(kp=1.0, kd=1.0)}, "controller"),
    ],
)
def test_bad_input(robot, cycle, kwargs, key):
    with pytest.raises(sf.ParameterError) as ei:
        sf.optimize_gains(robot, cycle, **kwargs, drive="ideal")
    assert ei.value.key == key


def test_cycles_score_the_last_cycle(robot, cycle):
    fixed = {"kp": (955.0, 955.0), "kd": (1000.0, 1000.0), "lam": (0.5, 0.5)}
    one = sf.optimize_gains(robot, cycle, bounds=fixed, drive="ideal")
    three = sf.optimize_gains(robot, cycle, bounds=fixed, cycles=3, drive="ideal")
    run = sf.simulate(robot, cycle, cycles=3, drive="ideal")
    assert one.fun == sf.simulate(robot, cycle, drive="ideal").metrics["iae_rad_s"]
    assert three.fun == run.cycle(-1).metrics["iae_rad_s"] and three.cycles == 3
    # The steady cycle's error is several times the first cycle's.
    assert three.fun > 2.0 * one.fun
    pid = sf.optimize_gains(
        robot,
        cycle,
        bounds=fixed,
        controller=sf.PIDComputedTorque(ki=3000.0),
        cycles=3,
        drive="ideal",
    )
    assert pid.controller.ki == 3000.0 and pid.fun < 0.5 * three.fun


def test_on_bound_names_only_gains_at_a_bound():
    res = sf.GainOptimizationResult(
        kp=999.9,
        kd=500.0,
        lam=0.0228,
        bounds={"kp": (1.0, 1000.0), "kd": (1.0, 1000.0), "lam": (1e-3, 10.0)},
    )
    assert res.on_bound() == {"kp": "upper"}
    res["lam"] = 1.000001e-3
    assert res.on_bound() == {"kp": "upper", "lam": "lower"}
    res["bounds"] = {**res["bounds"], "kp": (999.9, 999.9)}  # fixed: not a bound hit
    assert "kp" not in res.on_bound()
