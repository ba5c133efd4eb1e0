"""Hardening, round two, the Python side (issue #26): the surfaces added since round one
(identify, excite, max rate, sweep, design, files, Ctrl-C) and what a new user trips on.

Each class of the issue is one test (or one parametrised table): every bad input is a typed
:class:`~schoenflies.SchoenfliesError` naming the value and where, never a bare numpy, scipy,
mcap or Python error; no writer follows a symbolic link; machine-readable output parses when
piped; Ctrl-C stops a sweep. ``docs/reliability.md`` counts the cases.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import schoenflies as sf
from schoenflies import _files
from schoenflies.cli import app
from schoenflies.identify import excitation_trajectory, identify, load_log, read_csv, read_mcap

ROBOT = sf.Robot.prototype()
runner = CliRunner()


def _cli(*args: str, **kw) -> subprocess.CompletedProcess[str]:
    """The installed command line in a subprocess, its output piped (not a terminal)."""
    return subprocess.run(
        [sys.executable, "-c", "from schoenflies.cli import main; main()", *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
        **kw,
    )


@pytest.fixture(scope="module")
def run():
    """A short closed-loop run at 1 kHz (a 0.5 s log of 501 samples)."""
    return sf.simulate(ROBOT, sf.pick_and_place_cycle(robot=ROBOT), control_rate=1000.0)


@pytest.fixture(scope="module")
def logs(run, tmp_path_factory):
    """The run as a CSV and an MCAP log."""
    pytest.importorskip("mcap_ros2")
    d = tmp_path_factory.mktemp("logs")
    run.to_csv(d / "run.csv")
    run.to_mcap(d / "run.mcap")
    return d


# ---- 1. data written where it must not be --------------------------------------------------


def _victim(tmp_path: Path) -> Path:
    v = tmp_path / "victim.txt"
    v.write_text("precious\n")
    return v


def _link(at: Path, victim: Path) -> None:
    at.parent.mkdir(parents=True, exist_ok=True)
    at.symlink_to(victim)


def _refused(call, at: Path, victim: Path) -> None:
    with pytest.raises(sf.ParameterError, match="symbolic link") as ei:
        call()
    assert str(at) in str(ei.value)
    assert victim.read_text() == "precious\n"
    assert at.is_symlink()


@pytest.fixture(scope="module")
def small_sweep():
    pytest.importorskip("pyarrow")
    cycle = sf.pick_and_place_cycle(robot=ROBOT)
    return sf.sweep(ROBOT, cycle, {"inertia.payload": [0.5, 1.0]})


@pytest.mark.parametrize("name", ["results.parquet", "spec.json"])
def test_sweep_save_does_not_write_through_a_link(tmp_path, small_sweep, name):
    victim = _victim(tmp_path)
    _link(tmp_path / "o" / name, victim)
    _refused(lambda: small_sweep.save(tmp_path / "o"), tmp_path / "o" / name, victim)
    # Without the link it is written and reads back.
    (tmp_path / "o" / name).unlink()
    path = small_sweep.save(tmp_path / "o")
    back = sf.load_sweep(path)
    assert back.table["run"].tolist() == [0, 1]


@pytest.mark.parametrize(
    "writer",
    ["SimulationResult.to_mcap", "SimulationResult.to_csv", "CartesianTrajectory.to_csv"],
)
def test_result_writers_do_not_write_through_a_link(tmp_path, run, writer):
    if writer.endswith("to_mcap"):
        pytest.importorskip("mcap_ros2")
    victim = _victim(tmp_path)
    at = tmp_path / ("out.mcap" if writer.endswith("to_mcap") else "out.csv")
    _link(at, victim)
    call = {
        "SimulationResult.to_mcap": lambda: run.to_mcap(at),
        "SimulationResult.to_csv": lambda: run.to_csv(at),
        "CartesianTrajectory.to_csv": lambda: sf.pick_and_place_cycle(robot=ROBOT).to_csv(at),
    }[writer]
    _refused(call, at, victim)


@pytest.mark.parametrize(
    ("command", "name"),
    [
        ("sweep", "results.parquet"),
        ("sweep", "spec.json"),
        ("sweep", "spec.toml"),
        ("design", "best_robot.toml"),
        ("design", "designs.parquet"),
        ("design", "front.csv"),
        ("design", "front.png"),
    ],
)
def test_cli_out_directories_do_not_write_through_a_link(tmp_path, command, name):
    """Refused before any run or search (the preflight), one line, exit 2."""
    pytest.importorskip("pyarrow")
    victim = _victim(tmp_path)
    out = tmp_path / "o"
    _link(out / name, victim)
    spec = tmp_path / "spec.toml"
    spec.write_text("[sweep]\n'inertia.payload' = [0.5]\n")
    args = ["sweep", str(spec), "--out", str(out)] if command == "sweep" else ["design"]
    if command == "design":
        args += ["--out", str(out), "--maxiter", "1"]
    r = runner.invoke(app, args)
    assert isinstance(r.exception, sf.ParameterError), (r.output, r.exception)
    assert "symbolic link" in str(r.exception) and str(out / name) in str(r.exception)
    assert victim.read_text() == "precious\n"


def test_cli_sweep_says_what_it_replaced_and_takes_a_robot(tmp_path):
    pytest.importorskip("pyarrow")
    spec = tmp_path / "spec.toml"
    spec.write_text("[sweep]\n'inertia.payload' = [0.5, 1.0]\n")
    robot_file = tmp_path / "robot.toml"
    ROBOT.replace(payload=0.25).to_toml(robot_file)
    out = tmp_path / "o"
    first = _cli("sweep", str(spec), "--out", str(out), "--robot", str(robot_file))
    assert first.returncode == 0, first.stderr
    assert "replaced" not in first.stderr
    res = sf.load_sweep(out)
    assert "payload = 0.25" in res.meta["robot_toml"]
    second = _cli("sweep", str(spec), "--out", str(out))
    assert second.returncode == 0, second.stderr
    assert "replaced 3 earlier file(s)" in second.stderr
    assert (out / "spec.toml").read_text() == spec.read_text()


def test_the_one_writer_never_follows_a_link_planted_during_the_write(tmp_path):
    victim = _victim(tmp_path)
    target = tmp_path / "out.bin"

    def plant_then_write(f):
        # A link planted at the target between the check and the rename is replaced.
        target.symlink_to(victim)
        f.write(b"new")

    assert _files.write_file(target, plant_then_write) is False  # nothing there when checked
    assert not target.is_symlink() and target.read_bytes() == b"new"
    assert victim.read_text() == "precious\n"

    def writer_that_links(tmp: str) -> None:
        os.symlink(victim, tmp)

    with pytest.raises(sf.ParameterError, match="regular file"):
        _files.write_via_path(tmp_path / "anim.gif", writer_that_links)
    assert victim.read_text() == "precious\n" and not (tmp_path / "anim.gif").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin", "victim.txt"]  # no debris


def test_figures_go_through_the_writer(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure()
    victim = _victim(tmp_path)
    _link(tmp_path / "f.png", victim)
    _refused(lambda: _files.write_figure(tmp_path / "f.png", fig), tmp_path / "f.png", victim)
    assert _files.write_figure(tmp_path / "g.svg", fig) is False
    assert (tmp_path / "g.svg").read_text().lstrip().startswith("<?xml")
    plt.close(fig)


# ---- 2. machine-readable output, piped ------------------------------------------------------


def test_params_show_piped_is_valid_toml(tmp_path):
    r = _cli("params", "show")
    assert r.returncode == 0, r.stderr
    doc = tomllib.loads(r.stdout)  # rich wrapped long comments at 140 columns before
    assert sf.Robot.from_dict(doc).to_toml() == ROBOT.to_toml()
    assert r.stdout == ROBOT.to_toml() if ROBOT.to_toml().endswith("\n") else True


def test_long_lines_are_not_wrapped_when_piped():
    code = (
        "from schoenflies.cli import console, _print_plain\n"
        "console.print('| ' + ' | '.join(f'column {k} [unit]' for k in range(40)) + ' |')\n"
        "_print_plain('| ' + ' | '.join(f'header {k}' for k in range(60)) + ' |')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = r.stdout.splitlines()
    assert len(lines) == 2 and all(len(s) > 400 for s in lines)


def test_progress_bars_go_to_stderr(tmp_path):
    r = _cli("optimize", "--maxiter", "1", "--popsize", "2")
    assert r.returncode == 0, r.stderr
    assert "optimising" not in r.stdout
    assert "optimal gains" in r.stdout


# ---- 3. Ctrl-C ------------------------------------------------------------------------------


def test_ctrl_c_stops_a_long_sweep(monkeypatch):
    """A real SIGINT 0.5 s into a 20,000-run sweep: KeyboardInterrupt, a fraction of the runs
    done. Before, every chunk was submitted up front and the pool's exit waited for all."""
    pytest.importorskip("pandas")
    cycle = sf.pick_and_place_cycle(robot=ROBOT)
    spec = {
        "inertia.payload": list(np.linspace(0.0, 2.0, 200)),
        "cpm": [100.0 + k for k in range(100)],
    }
    done = []
    assert threading.current_thread() is threading.main_thread()
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sf.sweep(ROBOT, cycle, spec, chunk_size=16, progress=lambda d, n: done.append(d))
    finally:
        timer.cancel()
    elapsed = time.monotonic() - t0
    assert not done or done[-1] < 20_000
    assert elapsed < 5.0  # a bound on a hang (the full sweep takes minutes), not a timing


# ---- 4. untyped or misleading errors --------------------------------------------------------


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def test_log_readers_refuse_bad_files_by_name(tmp_path, logs):
    text = (logs / "run.csv").read_text()
    cases = {
        "latin1.csv": ("# température\n" + text).encode("latin-1"),
        "utf16.csv": text.encode("utf-16"),
        "utf16le.csv": text.encode("utf-16-le"),
        "binary.csv": np.random.default_rng(1).bytes(4096),
        "nul.csv": text.encode()[:200] + b"\x00" + text.encode()[200:],
        "empty.mcap": b"",
        "csv.mcap": text.encode(),
    }
    raw = (logs / "run.mcap").read_bytes()
    bad = bytearray(raw)
    mid = len(raw) // 3
    bad[mid : mid + 64] = bytes(64)  # inside the (zstd) chunk
    cases["chunk.mcap"] = bytes(bad)
    cases["truncated.mcap"] = raw[: len(raw) // 2]
    for name, data in cases.items():
        p = _write(tmp_path / name, data)
        with pytest.raises(sf.LogError) as ei:
            load_log(p)
        assert str(p) in str(ei.value), name
        assert str(ei.value).strip() and "()" not in str(ei.value), name
    with pytest.raises(sf.LogError, match="UTF-16"):
        read_csv(tmp_path / "utf16.csv")
    with pytest.raises(sf.LogError, match="line 1, column 7: byte 0xe9"):
        read_csv(tmp_path / "latin1.csv")
    with pytest.raises(sf.LogError, match="empty"):
        read_mcap(tmp_path / "empty.mcap")
    with pytest.raises(sf.LogError, match="not an MCAP file"):
        read_mcap(tmp_path / "csv.mcap")


def test_time_in_the_wrong_unit_is_named(tmp_path, logs):
    lines = (logs / "run.csv").read_text().splitlines()
    head, rows = lines[0], lines[1:]
    for scale in (1e-310, 1e-9, 1e5):
        body = []
        for row in rows:
            cells = row.split(",")
            cells[0] = repr(float(cells[0]) * scale)
            body.append(",".join(cells))
        p = tmp_path / f"t{scale:g}.csv"
        p.write_text("\n".join([head, *body]) + "\n")
        with pytest.raises(sf.LogError, match="in seconds") as ei:
            identify(ROBOT, p)
        assert ei.value.key == "t"


def test_csv_with_a_bom_and_mcap_without_summary_are_read(tmp_path, logs):
    from mcap.reader import make_reader
    from mcap.writer import IndexType, Writer

    plain = read_csv(logs / "run.csv")
    bom = read_csv(_write(tmp_path / "bom.csv", b"\xef\xbb\xbf" + (logs / "run.csv").read_bytes()))
    np.testing.assert_array_equal(bom.theta, plain.theta)
    # The same messages and metadata rewritten with no summary section (no index, no
    # statistics): what a recorder that stopped early leaves.
    src, dst = logs / "run.mcap", tmp_path / "nosummary.mcap"
    with src.open("rb") as f, dst.open("wb") as g:
        rd = make_reader(f)
        w = Writer(
            g,
            index_types=IndexType.NONE,
            repeat_channels=False,
            repeat_schemas=False,
            use_statistics=False,
            use_summary_offsets=False,
            use_chunking=False,
        )
        w.start("ros2", "test")
        schemas, channels = {}, {}
        for m in rd.iter_metadata():
            w.add_metadata(m.name, m.metadata)
        for schema, channel, msg in rd.iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            w.add_message(channels[channel.id], msg.log_time, msg.data, msg.publish_time)
        w.finish()
    with dst.open("rb") as f:
        assert make_reader(f).get_summary() is None
    a, b = read_mcap(src), read_mcap(dst)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert a.hold == b.hold is True
    with pytest.raises(sf.LogError, match="unknown topic"):
        read_mcap(dst, topic="/nope")


def test_identify_cli_prints_one_line_for_bad_logs(tmp_path, logs):
    bad = _write(tmp_path / "empty.mcap", b"")
    lines = (logs / "run.csv").read_text().splitlines()
    scaled = [lines[0]] + [
        ",".join([repr(float(r.split(",")[0]) * 1e-310), *r.split(",")[1:]]) for r in lines[1:]
    ]
    t = tmp_path / "t.csv"
    t.write_text("\n".join(scaled) + "\n")
    for log in (bad, t):
        r = _cli("identify", str(log), "--out", str(tmp_path / "id"))
        assert r.returncode == 2, r.stderr
        assert "Traceback" not in r.stderr and str(log) in r.stderr


IDENTIFY_OPTIONS = [
    (dict(bounds=(1, 0)), "bounds"),
    (dict(bounds="a"), "bounds"),
    (dict(bounds=(1, 2, 3)), "bounds"),
    (dict(bounds=[1]), "bounds"),
    (dict(bounds={"payload_mass": (1.0, 0.0)}), "bounds"),
    (dict(bounds={"payload_mass": "a"}), "bounds"),
    (dict(bounds={"payload_mass": (1, 2, 3)}), "bounds"),
    (dict(bounds={"payload_mass": [1]}), "bounds"),
    (dict(bounds={"payload_mass": (math.nan, 1.0)}), "bounds"),
    (dict(max_relative_std="x"), "max_relative_std"),
    (dict(max_relative_std=math.nan), "max_relative_std"),
    (dict(max_relative_std=-1.0), "max_relative_std"),
    (dict(known=None), "known"),
    (dict(known="payload_mass"), "known"),
    (dict(progress=1), "progress"),
    (dict(robot=None), "robot"),
    (dict(hold="yes"), "hold"),
    (dict(max_gap=math.nan), "max_gap"),
    (dict(max_gap=0.5), "max_gap"),
]


@pytest.mark.parametrize(("kw", "key"), IDENTIFY_OPTIONS)
def test_identify_options_are_typed(logs, kw, key):
    kw = dict(kw)
    robot = kw.pop("robot", ROBOT)
    with pytest.raises(sf.ParameterError) as ei:
        identify(robot, logs / "run.csv", **kw)
    assert key in str(ei.value) or ei.value.key == key


@pytest.mark.parametrize(
    "kw",
    [
        dict(joint_names=()),
        dict(joint_names="theta1"),
        dict(joint_names=("a", "a", "b", "c")),
        dict(hold="yes"),
        dict(max_gap=math.nan),
        dict(topic=1),
    ],
)
def test_mcap_reader_options_are_typed(logs, kw):
    with pytest.raises(sf.ParameterError) as ei:
        read_mcap(logs / "run.mcap", **kw)
    assert next(iter(kw)) in str(ei.value)


EXCITATION = [
    (dict(duration=1e7), "duration", "GB"),
    (dict(rate=1e12), "duration", "PB"),
    (dict(samples=10**9), "samples", "GB"),
    (dict(harmonics=10**6), "harmonics", "between 2 and 100"),
    (dict(seed=-1), "seed", "integer"),
    (dict(seed=1.5), "seed", "integer"),
    (dict(duration=1e-9, period=1e-9), "rate", "samples per period"),
    (dict(samples=20, harmonics=10), "samples", "cannot resolve"),
    (dict(progress=1), "progress", "function"),
]


@pytest.mark.parametrize(("kw", "key", "text"), EXCITATION)
def test_excitation_sizes_are_bounded_before_allocation(kw, key, text):
    with pytest.raises(sf.ParameterError, match=text) as ei:
        excitation_trajectory(ROBOT, **kw)
    assert ei.value.key == key


MAX_RATE = [
    (lambda: sf.max_rate(ROBOT, speed_limits=[1e-6] * 4, verify_closed_loop=False), "speed_limits"),
    (lambda: sf.time_optimal(ROBOT, sf.pick_and_place_cycle(robot=ROBOT), dwell=1e6), "dwell"),
    (lambda: sf.max_rate(ROBOT, length=1e300, verify_closed_loop=False), "length"),
    (lambda: sf.max_rate(ROBOT, motion_laws=None, verify_closed_loop=False), "motion_laws"),
    (lambda: sf.max_rate(None), "robot"),
    (lambda: sf.time_optimal(None, sf.pick_and_place_cycle()), "robot"),
    (lambda: sf.max_rate(ROBOT, controller="x", verify_closed_loop=False), "controller"),
    (lambda: sf.max_rate(ROBOT, verify_closed_loop="yes"), "verify_closed_loop"),
    (
        lambda: sf.sizing(ROBOT, trajectory=sf.pick_and_place_cycle(robot=ROBOT), cpm=100.0),
        "cpm",
    ),
]


@pytest.mark.parametrize(("call", "key"), MAX_RATE)
def test_max_rate_arguments_are_typed(call, key):
    with pytest.raises(sf.ParameterError) as ei:
        call()
    assert ei.value.key == key


def test_sizing_of_a_fast_cycle_is_sampled_finely_enough():
    """The same path at 1e6 cpm: joint rates scale with the rate (an exact time scaling).
    Before, the cycle had two samples and a peak speed of zero."""
    slow = sf.sizing(ROBOT, cpm=120.0)
    fast = sf.sizing(ROBOT, cpm=1e6)
    np.testing.assert_allclose(fast.peak_speed, slow.peak_speed * 1e6 / 120.0, rtol=1e-3)


DESIGN = [
    (dict(control_rate=-5.0), "control_rate"),
    (dict(controller="x"), "controller"),
    (dict(bogus=1), "bogus"),
    (dict(bounds={"arm_length": (0.2, 1e300)}), "bounds.arm_length"),
    (dict(seed=-1), "seed"),
    (dict(bounds=[(0.2, 0.3)]), "bounds"),
    (dict(task="x"), "task"),
    (dict(robot="x"), "robot"),
    (dict(objective="x"), "objective"),
    (dict(progress=1), "progress"),
]


@pytest.mark.parametrize(("kw", "key"), DESIGN)
def test_optimize_design_errors_are_the_real_ones(kw, key):
    pytest.importorskip("pandas")
    with pytest.raises(sf.ParameterError) as ei:
        sf.optimize_design(maxiter=1, popsize=2, **kw)
    assert ei.value.key == key and "map-like" not in str(ei.value)


def test_design_cli_checks_the_objective_first_and_names_itself(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    r = runner.invoke(app, ["design", "--out", str(tmp_path / "d"), "--objective", "foo"])
    assert r.exit_code == 2 and "--objective" in r.output and "foo" in r.output
    r = runner.invoke(app, ["design", "--out", str(tmp_path / "d")])
    assert isinstance(r.exception, sf.MissingDependencyError)
    assert "schoenflies design" in str(r.exception) and "sweep" not in str(r.exception)


SWEEP = [
    (dict(progress=1), "progress"),
    (dict(timeout=-1.0), "timeout"),
    (dict(timeout=math.nan), "timeout"),
    (dict(spec={"inertia.payload": 0.5}), "inertia.payload"),
    (dict(spec={"cpm": 60.0}), "cpm"),
]


@pytest.mark.parametrize(("kw", "key"), SWEEP)
def test_sweep_options_are_typed(kw, key):
    pytest.importorskip("pandas")
    kw = dict(kw)
    spec = kw.pop("spec", {"cpm": [60.0]})
    with pytest.raises(sf.ParameterError) as ei:
        sf.sweep(ROBOT, sf.pick_and_place_cycle(robot=ROBOT), spec, **kw)
    assert ei.value.key == key


def test_a_malformed_scheduler_address_does_not_stall():
    pytest.importorskip("distributed")
    code = (
        "import schoenflies as sf\n"
        "try:\n"
        "    sf.sweep(sf.Robot.prototype(), sf.pick_and_place_cycle(), {'cpm': [60.0]},"
        " client='garbage', timeout=1.0)\n"
        "except sf.SchedulerError as e:\n"
        "    print('typed:', e)\n"
    )
    t0 = time.monotonic()
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert "typed: invalid scheduler address 'garbage'" in r.stdout
    assert "Exception ignored" not in r.stderr, r.stderr
    assert time.monotonic() - t0 < 15.0  # a bound on the 20 s stall (import ~2 s), not a timing


class _Returns(sf.Controller):
    def __init__(self, value):
        self.value = value

    def torque(self, t, theta, theta_dot, reference):
        return self.value(theta)


class _Plant:
    """A plant object whose state comes back as ``kind`` (complex, booleans, strings)."""

    def __init__(self, kind):
        self.kind = kind

    def _state(self, pose, pose_dot):
        th = ROBOT.inverse_kinematics(pose)
        s = np.array([th, np.zeros(4), pose, pose_dot])
        if self.kind == "complex":
            return s.astype(complex)
        if self.kind == "bool":
            return s != 0.0
        return s.astype(str)

    def reset(self, pose, pose_dot):
        self.s = self._state(np.asarray(pose, float), np.asarray(pose_dot, float))
        return self.s

    def step(self, tau, period):
        return self.s


@pytest.mark.parametrize(
    "value",
    [
        lambda th: th.astype(complex),
        lambda th: [1.0 + 0j, 0.0, 0.0, 0.0],
        lambda th: [True, False, True, False],
        lambda th: np.ones(4, bool),
        lambda th: ["1.0", "0", "0", "0"],
        lambda th: [1.0, None, 0.0, 0.0],
    ],
)
def test_python_controller_results_must_be_real_numbers(value):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way
        with pytest.raises(sf.ControllerError, match="real numbers") as ei:
            sf.simulate(ROBOT, sf.pick_and_place_cycle(robot=ROBOT), _Returns(value))
    assert ei.value.time == 0.0 and ei.value.controller == "_Returns"


@pytest.mark.parametrize("kind", ["complex", "bool", "str"])
def test_python_plant_states_must_be_real_numbers(kind):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(sf.PlantError, match="real numbers") as ei:
            sf.simulate(ROBOT, sf.pick_and_place_cycle(robot=ROBOT), plant=_Plant(kind))
    assert ei.value.plant == "_Plant"


OLDER = [
    (lambda: sf.simulate(ROBOT, sf.pick_and_place_cycle(), controller_robot=1), "controller_robot"),
    (lambda: sf.ComputedTorque().build(None), "robot"),
    (lambda: sf.Robot.from_toml(None), "path"),
    (lambda: sf.pick_and_place_cycle(cycles=10**400), "cycles"),
    (lambda: sf.pick_and_place_cycle(length=1.7e308), "length"),
    (lambda: sf.pick_and_place_cycle(height=1e300), "height"),
    (lambda: sf.simulate(ROBOT, sf.pick_and_place_cycle(), sensor_delay=True), "sensor_delay"),
    (lambda: sf.simulate(ROBOT, sf.pick_and_place_cycle(), delay=True), "delay"),
    (lambda: sf.simulate(ROBOT, sf.pick_and_place_cycle(), plant=None), "plant"),
    (
        lambda: sf.simulate(ROBOT, sf.pick_and_place_cycle(), mujoco_timestep=-1.0),
        "mujoco_timestep",
    ),
    (
        lambda: sf.simulate(ROBOT, sf.pick_and_place_cycle(), mujoco_timestep=1e-3),
        "mujoco_timestep",
    ),
]


@pytest.mark.parametrize(("call", "key"), OLDER)
def test_older_surfaces_are_typed(call, key):
    with pytest.raises(sf.ParameterError) as ei:
        call()
    assert ei.value.key == key and key in str(ei.value)


# ---- 5. what a new user trips on ------------------------------------------------------------


def _fails(*args: str) -> str:
    """The message of a refused command (a usage error or a typed error), never untyped."""
    r = runner.invoke(app, list(args))
    assert r.exit_code != 0, r.output
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        assert isinstance(r.exception, sf.SchoenfliesError), repr(r.exception)
        return str(r.exception)
    return r.output


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("ik", "--phi", "400"), ["--phi", "400 deg", "[-180, 180] deg"]),
        (("workspace", "--phi", "400"), ["--phi", "400 deg"]),
        (("simulate", "--rotation", "400"), ["--rotation 400 deg", "phi = -200.000 deg"]),
        (("simulate", "--stroke", "305000"), ["--stroke 305000 mm", "x = -152500.000 mm"]),
        (("simulate", "--height", "25000"), ["--height 25000 mm", "unreachable"]),
        (("simulate", "--rate", "-5"), ["--rate", "-5 Hz"]),
        (("simulate", "--plant", "soft"), ["--plant", "rigid, lumped or mujoco"]),
        (("simulate", "--angle-noise", "-1"), ["--angle-noise -1 rad", ">= 0"]),
        (("simulate", "--sensor-delay", "-1"), ["--sensor-delay -1 control periods"]),
        (("workspace", "--resolution", "0"), ["--resolution", "0 mm"]),
        (("max-rate", "--torque", "-1", "--no-verify"), ["--torque", "-1 N m"]),
        (("max-rate", "--speed", "-1", "--no-verify"), ["--speed", "-1 rpm"]),
        (("max-rate", "--margin", "2", "--no-verify"), ["--margin", "(0, 1]"]),
        (("max-rate", "--payload", "-1", "--no-verify"), ["--payload", "-1 kg"]),
        (("max-rate", "--payload", "1e9", "--no-verify"), ["--payload", "[0, 1000] kg"]),
        (
            ("max-rate", "--speed", "1e-6", "--no-verify", "--payload", "0"),
            ["--speed", "1e-06 rpm"],
        ),
        (
            ("max-rate", "--torque", "1e300", "--no-verify", "--payload", "0"),
            ["--torque", "1e+300 N m", "check --torque"],
        ),
    ],
)
def test_cli_errors_in_the_words_typed(args, words):
    message = _fails(*args)
    for w in words:
        assert w in message, message
    for python_words in (
        "control_rate =",
        "or a plant object",
        " m must",
        "rad must",
        "torque_limits",
        "speed_limits",
        "rad/s",
        "margin =",
        "payloads =",
        "inertia.payload",
    ):
        assert python_words not in message, message


def test_cli_hints_and_honest_titles():
    r = runner.invoke(app, ["simulate", "--stroke", "0.305", "--cycles", "2"])
    assert r.exit_code == 0, r.output
    assert "if that was 305 mm (0.305 m), give --stroke 305" in r.output
    assert "first and last of 2 cycles" in r.output and "periodic steady state" not in r.output
    r = runner.invoke(app, ["ik", "--y", "-0.0001"])
    assert r.exit_code == 0 and "y = 0.000 mm" in r.output and "-0.000" not in r.output


def test_negative_zero_is_printed_as_zero():
    from schoenflies.cli import _num

    assert [_num(v) for v in (-0.0, -1e-9, -0.0004, -0.0006, 0.0)] == [
        "0.000",
        "0.000",
        "0.000",
        "-0.001",
        "0.000",
    ]
    assert _num(-1e-9, "+.4f") == "+0.0000" and _num(2e-5, "+.4f") == "+0.0000"
