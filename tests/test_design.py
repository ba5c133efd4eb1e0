"""Design optimisation (issue 14): the chosen design is feasible and best among the feasible
ones by an independent re-simulation, the workspace checks agree with the robot's own
measures, the front is non-dominated, the TOML round-trips, Dask gives the same designs."""

from __future__ import annotations

import math

import numpy as np
import pytest

import schoenflies as sf
from schoenflies.design import (
    DESIGN_VARIABLES,
    DesignTask,
    design_changes,
    load_task,
    pareto_front,
    usable_fraction,
    workspace_scale,
    write_design,
)

pytest.importorskip("pandas")

# Two free variables, the others at the prototype's values: a small, fast search.
BOUNDS = {"arm_length": (0.2, 0.4), "link_length": (0.45, 0.8)}


def _fixed(robot):
    p = robot.params
    base = np.abs(np.asarray(p["limb.base"]))
    from schoenflies.design import LEAD_KEY

    return {
        "base_half_x": (base[0, 0], base[0, 0]),
        "base_half_y": (base[0, 1], base[0, 1]),
        "platform_radius": (p["geometry.r"], p["geometry.r"]),
        "lead": (p[LEAD_KEY], p[LEAD_KEY]),
    }


@pytest.fixture(scope="module")
def result(robot):
    return sf.optimize_design(
        DesignTask(), bounds={**BOUNDS, **_fixed(robot)}, maxiter=2, popsize=4, seed=1
    )


def _independent_usable(robot, task, poses):
    """Usable per the robot's singularity measures and IK, computed here."""
    m = robot.singularity_measures(poses)
    th = robot.singularity_thresholds
    ok = np.asarray(m["reachable"], dtype=bool)
    with np.errstate(invalid="ignore"):
        ok = ok & (np.abs(m["det_jx_normalized"]) > th["parallel"])
        ok = ok & (m["min_jtheta_normalized"] > th["serial"])
        ok = ok & (m["min_arm_distance"] >= robot.params["limits.arm_clearance"])
        ok = ok & (m["j_condition"] <= task.condition_max)
    return ok


def test_chosen_design_is_the_best_feasible_one_by_resimulation(result):
    assert result.success and result.robot is not None
    d = result.designs
    assert len(d) >= 16 and d["feasible"].any() and not d["feasible"].all()
    for k, (lo, hi) in result.bounds.items():
        assert lo <= result.values[k] <= hi
    ok = d[d["feasible"] & (d["status"] == "ok")]
    assert result.fun == ok["objective"].min() == ok["max_peak_tau_Nm"].min()
    # Independent: simulate the chosen robot on the task's cycle ourselves.
    task = result.task
    res = sf.simulate(result.robot, task.cycle(), sf.ComputedTorque())
    assert float(np.max(res.metrics["peak_tau_Nm"])) == result.fun
    assert result.robot.params["inertia.payload"] == task.payload
    # Its box is usable by the robot's own measures; an infeasible design's is not.
    assert _independent_usable(result.robot, task, task.poses()).all()
    bad = d[~d["feasible"] & d["status"].str.startswith("workspace")].iloc[0]
    r_bad = sf.Robot.prototype().replace({"inertia.payload": task.payload})
    r_bad = r_bad.replace(design_changes(r_bad, {k: bad[k] for k in DESIGN_VARIABLES}))
    frac = _independent_usable(r_bad, task, task.poses()).mean()
    assert frac < 1.0 and frac == pytest.approx(bad["usable_fraction"])


def test_the_base_robot_is_evaluated_alike(result, robot):
    b = result.base
    assert b["feasible"] and b["status"] == "ok"
    task = result.task
    ref = sf.simulate(robot.replace({"inertia.payload": task.payload}), task.cycle())
    assert b["max_peak_tau_Nm"] == float(np.max(ref.metrics["peak_tau_Nm"]))
    # The workspace by the robot's own measures: usable at the reported scale, not at the
    # bisection's failing end just above it.
    s = b["workspace_scale"]
    assert b["workspace_volume_m3"] == pytest.approx(s**3 * task.volume)
    assert _independent_usable(robot, task, task.poses(s)).all()
    assert not _independent_usable(robot, task, task.poses(s + 2.0 / 2**8)).all()
    assert "base robot: peak |tau|" in result.summary()


def test_front_is_non_dominated_and_covers_the_feasible_designs(result):
    d = result.designs
    ok = d[d["feasible"] & (d["status"] == "ok")]
    f = result.front
    assert len(f) >= 1 and f["pareto"].all()
    for _, a in f.iterrows():
        better = (ok["max_peak_tau_Nm"] <= a["max_peak_tau_Nm"]) & (
            ok["workspace_volume_m3"] >= a["workspace_volume_m3"]
        )
        strictly = (ok["max_peak_tau_Nm"] < a["max_peak_tau_Nm"]) | (
            ok["workspace_volume_m3"] > a["workspace_volume_m3"]
        )
        assert not (better & strictly).any()
    for _, a in ok[~ok["pareto"]].iterrows():
        assert (
            (f["max_peak_tau_Nm"] <= a["max_peak_tau_Nm"])
            & (f["workspace_volume_m3"] >= a["workspace_volume_m3"])
        ).any()
    assert list(pareto_front(np.array([3.0, 1.0, 2.0, 2.0]), np.array([3.0, 1.0, 2.0, 1.5]))) == [
        1,
        2,
        0,
    ]


def test_workspace_scale_brackets_the_largest_usable_box(result):
    task, r = result.task, result.robot
    s = workspace_scale(r, task)
    assert 1.0 <= s < 3.0
    assert usable_fraction(r, task, s) == 1.0
    assert usable_fraction(r, task, s + 2.0 / 2**8) < 1.0  # the bisection's failing end
    row = result.designs[result.designs["chosen"]].iloc[0]
    assert row["workspace_volume_m3"] == pytest.approx(s**3 * task.volume)


def test_written_robot_loads_back_and_the_front_plot(result, tmp_path):
    paths = write_design(result, tmp_path)
    back = sf.Robot.from_toml(tmp_path / "best_robot.toml")
    assert back == result.robot
    assert (tmp_path / "front.png").stat().st_size > 10_000
    assert {p.name for p in paths} >= {"best_robot.toml", "front.png", "front.csv"}
    fig = result.plot_front()
    ax = fig.axes[0]
    assert "[N m]" in ax.get_ylabel() and "[L]" in ax.get_xlabel()


def test_design_changes_scale_masses_and_keep_the_layout(robot):
    ch = design_changes(robot, {"arm_length": 0.45, "base_half_x": 0.35, "link_length": 0.3})
    p = robot.params
    assert ch["geometry.b"] == 0.45 and ch["geometry.l"] == 0.3
    assert ch["inertia.arm_mass"] == pytest.approx(p["inertia.arm_mass"] * 1.5)
    assert ch["inertia.arm_inertia"] == pytest.approx(p["inertia.arm_inertia"] * 1.5**3)
    assert ch["inertia.distal_mass"] == pytest.approx(p["inertia.distal_mass"] * 0.5)
    base = np.asarray(ch["limb.base"])
    assert np.array_equal(np.sign(base), np.sign(np.asarray(p["limb.base"])))
    assert np.allclose(np.abs(base[:, 0]), 0.35) and np.allclose(np.abs(base[:, 1]), 0.114)
    assert "inertia.arm_mass" not in design_changes(robot, {}, scale_masses=False)


def test_design_on_dask_equals_local(robot, cluster):
    kw = dict(bounds={"arm_length": (0.2, 0.4), **{k: v for k, v in _fixed(robot).items()}})
    kw["bounds"]["link_length"] = (0.6, 0.6)
    local = sf.optimize_design(DesignTask(), maxiter=1, popsize=3, seed=2, **kw)
    dask = sf.optimize_design(DesignTask(), maxiter=1, popsize=3, seed=2, client=cluster, **kw)
    cols = ["arm_length", "max_peak_tau_Nm", "max_rms_tau_Nm", "objective", "workspace_scale"]
    assert np.array_equal(
        local.designs[cols].to_numpy(), dask.designs[cols].to_numpy(), equal_nan=True
    )
    assert dask.values == local.values


def test_max_rate_objective_is_the_time_optimal_rate(robot):
    # One design (all variables fixed): the objective is max_rate's rate, computed anew.
    bounds = {"arm_length": (0.28, 0.28), "link_length": (0.6, 0.6), **_fixed(robot)}
    res = sf.optimize_design(DesignTask(), bounds=bounds, objective="max_rate")
    assert res.success and len(res.designs) == 1
    task = res.task
    ref = sf.max_rate(
        res.robot, payload=task.payload, verify_closed_loop=False, centre=(*task.centre, 0.0)
    )
    assert res.fun == -ref.cpm_time_optimal
    assert res.designs["cpm_time_optimal"].iloc[0] == ref.cpm_time_optimal


def test_unreachable_task_has_no_feasible_design(robot):
    task = DesignTask(box=((-0.1, 0.1), (-0.1, 0.1), (-1.6, -1.5)))  # beyond b + l
    bounds = {"arm_length": (0.25, 0.35), "link_length": (0.6, 0.6), **_fixed(robot)}
    res = sf.optimize_design(task, bounds=bounds, maxiter=1, popsize=2)
    assert not res.success and res.robot is None and math.isinf(res.fun)
    assert "no design within the bounds" in res.message
    assert (res.designs["usable_fraction"] == 0.0).all()


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"bounds": {"arm_len": (0.2, 0.3)}}, "unknown design variable `arm_len`"),
        ({"bounds": {"arm_length": (0.3, 0.2)}}, r"bounds.arm_length = \(0.3, 0.2\)"),
        ({"bounds": {"lead": (-0.01, 0.05)}}, "bounds.lead"),
        ({"objective": "mass"}, "objective = 'mass'"),
        ({"task": DesignTask(payload=-1.0)}, "task.payload"),
        ({"task": DesignTask(cpm=0.0)}, "task.cpm"),
        ({"task": DesignTask(box=((0.1, -0.1), (-0.1, 0.1), (-0.6, -0.5)))}, "task.box.x"),
        ({"task": DesignTask(samples=(100, 100, 100, 3))}, "task.samples"),
        ({"task": DesignTask(condition_max=0.5)}, "task.condition_max"),
        ({"maxiter": 0}, "maxiter"),
    ],
)
def test_bad_design_input_is_named(kw, match):
    with pytest.raises(sf.ParameterError, match=match):
        sf.optimize_design(**kw)


TASK_TOML = """
[task]
cpm = 100.0
payload = 0.5
box = [[-0.16, 0.16], [-0.06, 0.06], [-0.55, -0.47]]
samples = [3, 3, 2, 2]

[bounds]
arm_length = [0.25, 0.35]
link_length = [0.6, 0.6]
base_half_x = [0.28, 0.28]
base_half_y = [0.114, 0.114]
platform_radius = [0.1, 0.1]
lead = [0.05, 0.05]
"""


def test_design_cli_writes_a_robot_that_loads(tmp_path):
    from typer.testing import CliRunner

    from schoenflies.cli import app

    f = tmp_path / "task.toml"
    f.write_text(TASK_TOML)
    task, bounds = load_task(f)
    assert task.cpm == 100.0 and task.box[2] == (-0.55, -0.47) and bounds["lead"] == [0.05, 0.05]
    out = tmp_path / "out"
    r = CliRunner().invoke(
        app, ["design", "--task", str(f), "--out", str(out), "--maxiter", "1", "--popsize", "2"]
    )
    assert r.exit_code == 0, r.output
    assert "arm_length [mm]" in r.output and "Pareto front" in r.output
    back = sf.Robot.from_toml(out / "best_robot.toml")
    assert back.params["inertia.payload"] == 0.5
    assert 0.25 <= back.params["geometry.b"] <= 0.35
    f.write_text("[task]\nspeed = 1.0\n")
    r = CliRunner().invoke(app, ["design", "--task", str(f), "--out", str(out)])
    assert isinstance(r.exception, sf.ParameterError) and "task.speed" in str(r.exception)


def test_the_horizontal_transmission_robot_is_designed_alike():
    from importlib import resources

    with resources.as_file(resources.files("schoenflies").joinpath("data/i4l.toml")) as p:
        i4l = sf.Robot.from_toml(p)
    task = DesignTask(phi=(-0.5, 0.5))
    res = sf.optimize_design(
        task, robot=i4l, bounds=_fixed(i4l) | {"arm_length": (0.3, 0.3), "link_length": (0.6, 0.6)}
    )
    assert res.success and len(res.designs) == 1
    assert res.robot.params["platform.axis"] == [1.0, 0.0, 0.0]
    ref = sf.simulate(res.robot, res.task.cycle(), sf.ComputedTorque())
    assert res.fun == float(np.max(ref.metrics["peak_tau_Nm"]))
