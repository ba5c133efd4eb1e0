"""Sweeps (issue 14): local threads and a Dask LocalCluster give the rows of single simulate
calls bit for bit; a worker killed mid-sweep loses and duplicates nothing; bad specs, grids
too large for memory and unreachable schedulers raise typed errors that name the cause."""

from __future__ import annotations

import os
import pickle
import re
import signal
import socket
import sys
import time

import numpy as np
import pytest

import schoenflies as sf
from schoenflies.sweep import METRIC_COLUMNS, count_runs, load_spec, normalize_spec

pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(cpm=120, robot=robot)


def _metrics_row(res) -> dict[str, float]:
    from schoenflies.sweep import _metric_row

    return _metric_row(res.metrics)


def _assert_rows_equal(a, b) -> None:
    """Two sweep tables hold the same rows, every float bit for bit (NaN where both failed)."""
    assert list(a.columns) == list(b.columns)
    assert len(a) == len(b)
    for col in a.columns:
        x, y = a[col].to_numpy(), b[col].to_numpy()
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), col
        else:
            assert list(x) == list(y), col


SPEC = {
    "inertia.payload": [0.0, 1.5],
    "controller.kp": [500.0, 955.0],
    "cpm": [90.0, 120.0],
    "control_rate": [2000.0, 4000.0],
}


def test_sweep_equals_single_simulate_calls_bit_for_bit(robot, cycle):
    res = sf.sweep(robot, cycle, SPEC, chunk_size=3)
    t = res.table
    assert len(t) == 16 and list(t["run"]) == list(range(16))
    # Cartesian product in key order, the last key fastest.
    assert list(t["control_rate"][:2]) == [2000.0, 4000.0]
    assert list(t["inertia.payload"][:8]) == [0.0] * 8
    assert (t["status"] == "ok").all()
    for _, row in t.iterrows():
        ref = sf.simulate(
            robot.replace({"inertia.payload": row["inertia.payload"]}),
            sf.pick_and_place_cycle(cpm=row["cpm"], robot=robot),
            sf.ComputedTorque(kp=row["controller.kp"]),
            control_rate=row["control_rate"],
        )
        expect = _metrics_row(ref)
        for col in METRIC_COLUMNS:
            assert row[col] == expect[col], (row["run"], col)
    # Heavier payload, more torque: the rows are not all alike.
    heavy = t[t["inertia.payload"] == 1.5]["max_peak_tau_Nm"].to_numpy()
    light = t[t["inertia.payload"] == 0.0]["max_peak_tau_Nm"].to_numpy()
    assert np.all(heavy > light)


def test_list_of_dicts_per_limb_keys_and_failed_runs(robot, cycle, tmp_path):
    tilt = list(robot.params["limb.tilt"])
    spec = [
        {"max_error": [1e-9, 0.5]},
        {"limb.tilt": [tilt, [t * 1.01 for t in tilt]], "controller.kd": [800.0]},
    ]
    res = sf.sweep(robot, cycle, spec)
    t = res.table
    assert len(t) == 4
    assert list(t["status"]) == ["SimulationDivergedError", "ok", "ok", "ok"]
    assert "max_error" in t["error"][0] and t["error_time_s"][0] > 0.0
    assert np.isnan(t["iae_rad_s"][0]) and np.isfinite(t["iae_rad_s"][1])
    # Keys absent from a part are None there.
    assert t["limb.tilt"][0] is None and list(t["limb.tilt"][3]) == pytest.approx(
        [x * 1.01 for x in tilt]
    )
    ref = sf.simulate(
        robot.replace({"limb.tilt": spec[1]["limb.tilt"][1]}), cycle, sf.ComputedTorque(kd=800.0)
    )
    assert t["iae_rad_s"][3] == ref.metrics["iae_rad_s"]
    # Per-limb values (lists, None where a part lacks the key) survive Parquet.
    pytest.importorskip("pyarrow")
    back = sf.load_sweep(res.save(tmp_path))
    assert back.table["limb.tilt"][0] is None
    assert list(back.table["limb.tilt"][3]) == list(t["limb.tilt"][3])
    _assert_rows_equal(back.table.drop(columns="limb.tilt"), t.drop(columns="limb.tilt"))


def test_runs_refused_by_the_batch_and_python_controllers(robot, cycle):
    # A bad simulate value is refused up front, named, like the other kinds.
    with pytest.raises(sf.ParameterError, match=r"`control_rate` value 0 \(-1.0\).*> 0"):
        sf.sweep(robot, cycle, {"control_rate": [-1.0, 4000.0]})
    # A combination the batch refuses before running (ki >= kp kd: unstable) is that run's row.
    res = sf.sweep(
        robot,
        cycle,
        {"controller.ki": [0.0, 5e6]},
        controller=sf.PIDComputedTorque(),
    )
    t = res.table
    assert list(t["status"]) == ["ok", "ParameterError"]
    assert "ki" in t["error"][1] and not t["error"][1].startswith("run ")

    class MyPD(sf.Controller):  # needs the GIL per step: run through simulate, one by one
        def torque(self, t, theta, theta_dot, ref):
            return -60.0 * (theta - ref.theta_d) - 3.0 * (theta_dot - ref.theta_dot_d)

    ctrl = MyPD()
    res = sf.sweep(robot, cycle, {"inertia.payload": [0.5, 1.0]}, controller=ctrl)
    ref = sf.simulate(robot.replace({"inertia.payload": 1.0}), cycle, ctrl)
    assert res.table["iae_rad_s"][1] == ref.metrics["iae_rad_s"]
    assert res.table["max_peak_tau_Nm"][1] == np.max(ref.metrics["peak_tau_Nm"])


def test_parquet_round_trip_with_spec(robot, cycle, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    res = sf.sweep(robot, cycle, {"inertia.payload": [0.5, 1.0], "max_error": [1e-9, 0.5]})
    path = res.save(tmp_path / "out")
    assert (tmp_path / "out" / "spec.json").exists()
    back = sf.load_sweep(tmp_path / "out")
    _assert_rows_equal(back.table, res.table)
    assert back.spec == res.spec == [{"inertia.payload": [0.5, 1.0], "max_error": [1e-9, 0.5]}]
    assert back.meta["robot_toml"] == robot.to_toml()
    assert b"schoenflies" in pq.read_schema(path).metadata
    # The base robot stored beside the rows loads back.
    assert sf.Robot.from_dict(__import__("tomllib").loads(back.meta["robot_toml"])) == robot


def test_robot_pickles_as_its_parameters(robot):
    back = pickle.loads(pickle.dumps(robot))
    assert back == robot
    assert np.array_equal(back.inverse_kinematics(robot.home), robot.inverse_kinematics(robot.home))


# ---- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({}, "the sweep is empty"),
        ([], "the sweep is empty"),
        ({"inertia.payload": []}, "`inertia.payload` has no values"),
        ([{"cpm": [60.0]}, {}], r"spec\[1\] has no keys"),
        (
            {"inertia.paylod": [1.0]},
            r"`inertia.paylod` is not a parameter; did you mean `inertia\.payload`\?$",
        ),
        ({"payload_kg": [1.0]}, "`payload_kg` is not a parameter"),
        ({"controller.kx": [1.0]}, "ComputedTorque has no field `kx`"),
        ({"limb.tilt": [[0.0, 0.0, 0.0, "a"]]}, r"`limb.tilt` value 0 .* must be a number"),
        ({"inertia.payload": [1.0, -2.0]}, r"`inertia.payload` value 1 \(-2.0\).*range"),
        ({"geometry.h": [0.05]}, "renamed to `platform.lead`"),
        ({"limb.tilt": [0.1, 0.2]}, "takes lists"),
        ({"cpm": [0.0]}, "cpm"),
        ("payload", "spec must be a dict"),
    ],
)
def test_bad_specs_are_named(robot, cycle, spec, match):
    with pytest.raises(sf.ParameterError, match=match):
        sf.sweep(robot, cycle, spec)


def test_bad_fixed_option_and_trajectory_keys(robot, cycle):
    with pytest.raises(sf.ParameterError, match="plant"):
        sf.sweep(robot, cycle, {"cpm": [60.0]}, plant="rigidd")
    with pytest.raises(sf.ParameterError, match="`controller_robot` is fixed by the sweep"):
        sf.sweep(robot, cycle, {"cpm": [60.0]}, controller_robot=robot)
    with pytest.raises(sf.ParameterError, match="`rate` is not an option of simulate"):
        sf.sweep(robot, cycle, {"cpm": [60.0]}, rate=1.0)
    csv_like = sf.CartesianTrajectory(cycle.t, cycle.pose, cycle.pose_dot, cycle.pose_ddot)
    with pytest.raises(sf.ParameterError, match="pick_and_place_cycle"):
        sf.sweep(robot, csv_like, {"cpm": [60.0]})


def test_grid_too_big_is_refused_before_allocating(robot, cycle, monkeypatch):
    import importlib

    sw = importlib.import_module("schoenflies.sweep")  # the module, not sf.sweep

    def no_expansion(*a, **k):  # the refusal must come before the runs exist
        raise AssertionError("expanded")

    monkeypatch.setattr(sw, "expand_spec", no_expansion)
    spec = {
        "inertia.payload": np.linspace(0, 2, 10_000),
        "controller.kp": np.linspace(1, 999, 10_000),
        "cpm": np.linspace(60, 120, 10_000),
    }
    assert count_runs(normalize_spec(spec)) == 10**12
    with pytest.raises(
        sf.ResourceError, match=r"1,000,000,000,000 runs needs about [0-9.]+ [TP]B"
    ) as e:
        sf.sweep(robot, cycle, spec)
    assert isinstance(e.value, MemoryError)
    assert e.value.value > e.value.available > 0
    # An explicit budget: 100 runs of ~1 kB each do not fit in 10 kB.
    with pytest.raises(sf.ResourceError, match="max_memory"):
        sf.sweep(robot, cycle, {"inertia.payload": np.linspace(0, 1, 100)}, max_memory=10_000)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_is_a_typed_error_with_the_address(robot, cycle):
    pytest.importorskip("distributed")
    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.monotonic()
    with pytest.raises(sf.SchedulerError, match=address) as e:
        sf.sweep(robot, cycle, {"cpm": [60.0]}, client=address, timeout=1.0)
    assert e.value.address == address
    assert isinstance(e.value, ConnectionError)
    assert time.monotonic() - t0 < 5.0  # a bound on a hang (timeout 1 s), not a timing
    with pytest.raises(sf.SchedulerError, match="invalid"):
        sf.sweep(robot, cycle, {"cpm": [60.0]}, client="no-such::address", timeout=1.0)


def test_missing_scale_extra_is_named(robot, cycle, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(sf.MissingDependencyError, match=r"schoenflies\[scale\]"):
        sf.sweep(robot, cycle, {"cpm": [60.0]})


# ---- Dask -----------------------------------------------------------------------------------


DASK_SPEC = {
    "inertia.payload": [0.0, 0.7, 1.4, 2.1],
    "controller.kp": [400.0, 955.0],
    "controller.kd": [600.0, 1000.0],
    "max_error": [1e-9, 0.5],
}


def test_dask_equals_local_bit_for_bit(robot, cycle, cluster):
    local = sf.sweep(robot, cycle, DASK_SPEC, chunk_size=4)
    dask = sf.sweep(robot, cycle, DASK_SPEC, client=cluster, chunk_size=4)
    assert dask.meta["engine"].startswith("dask")
    _assert_rows_equal(dask.table, local.table)
    assert (local.table["status"] == "ok").sum() == 16


def test_killed_worker_loses_and_duplicates_nothing(robot, cycle, cluster):
    local = sf.sweep(robot, cycle, DASK_SPEC, chunk_size=4)
    pids = cluster.run(os.getpid)
    killed: list[tuple[str, tuple]] = []

    def kill_a_busy_worker(done: int, total: int) -> None:
        if killed:
            return
        for worker, keys in cluster.processing().items():
            if keys and worker in pids:
                os.kill(pids[worker], signal.SIGKILL)
                killed.append((worker, tuple(keys)))
                return

    res = sf.sweep(
        robot, cycle, DASK_SPEC, client=cluster, chunk_size=4, progress=kill_a_busy_worker
    )
    assert killed, "no worker was busy after the first chunk"
    worker, keys = killed[0]
    assert any(k.startswith("schoenflies-sweep-") for k in keys)
    # The killed process is gone; its chunks ran again elsewhere: every run exactly once.
    with pytest.raises(ProcessLookupError):
        for _ in range(100):
            os.kill(pids[worker], 0)
            time.sleep(0.05)
    assert list(res.table["run"]) == list(range(len(local.table)))
    _assert_rows_equal(res.table, local.table)


def test_scheduler_without_workers_is_refused(robot, cycle):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cl:
        with distributed.Client(cl, set_as_default=False) as client:
            with pytest.raises(sf.SchedulerError, match="has no workers") as e:
                sf.sweep(robot, cycle, {"cpm": [60.0]}, client=client, timeout=0.5)
            assert e.value.address == cl.scheduler_address


# ---- spec files and the CLI -----------------------------------------------------------------

SPEC_TOML = """
[trajectory]
cpm = 120.0

[controller]
law = "ComputedTorque"
kp = 955.0

[simulate]
control_rate = 4000.0

[sweep]
inertia.payload = [0.0, 1.0]
"controller.kd" = [600.0, 1000.0]
"""


def test_spec_file_and_cli(robot, tmp_path):
    from typer.testing import CliRunner

    from schoenflies.cli import app

    f = tmp_path / "spec.toml"
    f.write_text(SPEC_TOML)
    s = load_spec(f)
    assert s.spec == {"inertia": {"payload": [0.0, 1.0]}, "controller.kd": [600.0, 1000.0]}
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["sweep", str(f), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "4 runs" in r.output and "peak |tau|" in r.output
    back = sf.load_sweep(out)
    _assert_rows_equal(back.table, s.run().table)
    assert (out / "spec.toml").read_text() == SPEC_TOML


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[sweep]\ninertia.paylod = [1.0]\n", "inertia.paylod"),
        ("[sweep]\n", "the sweep is empty"),
        ("[trajectory]\ncpm = 60.0\n", r"no \[sweep\]"),
        ("[sweeps]\ncpm = [60.0]\n", "unknown section or key `sweeps`"),
        ("[controller]\nlaw = 'LQR'\n[sweep]\ncpm = [60.0]\n", "controller.law"),
        ("[simulate]\nrate = 1.0\n[sweep]\ncpm = [60.0]\n", "simulate.rate"),
        ("[sweep\n", "not valid TOML"),
    ],
)
def test_bad_spec_files_are_named(tmp_path, text, match):
    from typer.testing import CliRunner

    from schoenflies.cli import app

    f = tmp_path / "spec.toml"
    f.write_text(text)
    r = CliRunner().invoke(app, ["sweep", str(f), "--out", str(tmp_path / "o")])
    # main() turns this into one line on stderr and exit status 2 (test_cli_unreachable_...).
    assert isinstance(r.exception, sf.ParameterError), r.output
    assert re.search(match, str(r.exception)), str(r.exception)


def test_cli_unreachable_scheduler(tmp_path):
    import subprocess

    pytest.importorskip("distributed")
    f = tmp_path / "spec.toml"
    f.write_text(SPEC_TOML)
    address = f"tcp://127.0.0.1:{_free_port()}"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "schoenflies.cli",
            "sweep",
            str(f),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            address,
            "--timeout",
            "1",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 2 and address in r.stderr, r.stderr
    assert "SchedulerError" not in r.stderr and "Traceback" not in r.stderr


def test_scheduler_lost_mid_sweep_is_a_typed_error_not_a_hang(robot, cycle):
    distributed = pytest.importorskip("distributed")
    cl = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    address = cl.scheduler_address
    with distributed.Client(cl, set_as_default=False) as client:

        def close_the_cluster(done: int, total: int) -> None:
            if cl.status.name != "closed":
                cl.close(timeout=10)

        spec = {"inertia.payload": list(np.linspace(0.0, 2.0, 40))}
        with pytest.raises(sf.SchedulerError, match="lost the Dask scheduler") as e:
            sf.sweep(robot, cycle, spec, client=client, chunk_size=2, progress=close_the_cluster)
        assert e.value.address == address
