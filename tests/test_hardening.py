"""Bad inputs of every public array function and constructor (issue #16).

Properties (hypothesis): finite input gives a finite output or a typed
:class:`~schoenflies.SchoenfliesError`, never NaN, inf or a bare numpy/PyO3 error; any
non-numeric, wrong-shaped or out-of-range input gives a :class:`~schoenflies.ParameterError`
naming the argument. Then one test per class of the issue's examples. Nothing here measures
wall-clock time: "quickly" is shown by bounds that refuse before any work is done.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import schoenflies as sf
from schoenflies import _core

ROBOT = sf.Robot.prototype()
HOME = ROBOT.home
TH = ROBOT.inverse_kinematics(HOME)
Z4 = np.zeros(4)

# (name of the varied argument, function of it), for every public array function.
ARRAY_FUNCTIONS = {
    "inverse_kinematics": ("pose", lambda x: ROBOT.inverse_kinematics(x)),
    "forward_kinematics": ("theta", lambda x: ROBOT.forward_kinematics(x)),
    "forward_kinematics(guess)": ("guess", lambda x: ROBOT.forward_kinematics(TH, guess=x)),
    "jacobians": ("pose", lambda x: ROBOT.jacobians(x)),
    "bias(pose)": ("pose", lambda x: ROBOT.bias(x, Z4)),
    "bias(theta_dot)": ("theta_dot", lambda x: ROBOT.bias(HOME, x)),
    "joint_reference(pose)": ("pose", lambda x: ROBOT.joint_reference(x, Z4, Z4)),
    "joint_reference(pose_dot)": ("pose_dot", lambda x: ROBOT.joint_reference(HOME, x, Z4)),
    "joint_reference(pose_ddot)": ("pose_ddot", lambda x: ROBOT.joint_reference(HOME, Z4, x)),
    "loop_geometry": ("pose", lambda x: ROBOT.loop_geometry(x)),
    "arm_distances": ("theta", lambda x: ROBOT.arm_distances(x)),
    "describe_mode": ("pose", lambda x: ROBOT.describe_mode(x)),
    "dynamics_terms(theta_dot)": ("theta_dot", lambda x: ROBOT.dynamics_terms(TH, x, pose=HOME)),
    "dynamics_terms(theta)": ("theta", lambda x: ROBOT.dynamics_terms(x, Z4)),
    "inverse_dynamics(theta_dot)": (
        "theta_dot",
        lambda x: ROBOT.inverse_dynamics(TH, x, Z4, pose=HOME, friction="plant", lam=0.5),
    ),
    "inverse_dynamics(theta_ddot)": (
        "theta_ddot",
        lambda x: ROBOT.inverse_dynamics(TH, Z4, x, pose=HOME),
    ),
    "forward_dynamics(tau)": ("tau", lambda x: ROBOT.forward_dynamics(TH, Z4, x, pose=HOME)),
    "forward_dynamics(theta_dot)": (
        "theta_dot",
        lambda x: ROBOT.forward_dynamics(TH, x, Z4, pose=HOME),
    ),
    "energy": ("theta_dot", lambda x: ROBOT.energy(TH, x, pose=HOME)),
    "torque_profile(theta_ddot)": (
        "theta_ddot",
        lambda x: ROBOT.torque_profile(TH, Z4, x, pose=HOME),
    ),
    "torque_profile(theta_dot)": (
        "theta_dot",
        lambda x: ROBOT.torque_profile(TH, x, Z4, pose=HOME),
    ),
    "to_mjcf": ("pose", lambda x: ROBOT.to_mjcf(x)),
    "Controller.torque": (
        "theta_dot",
        lambda x: (
            sf.ComputedTorque(lam=0.0)
            .build(ROBOT, torque_limits=[np.inf] * 4)
            .torque(TH, x, TH, Z4, Z4, pose=HOME)
        ),
    ),
    "Controller.torque(theta_ddot_d)": (
        "theta_ddot_d",
        lambda x: (
            sf.ComputedTorque(lam=0.0)
            .build(ROBOT, torque_limits=[np.inf] * 4)
            .torque(TH, Z4, TH, Z4, x, pose=HOME)
        ),
    ),
}

# (argument, function of it) for the constructors and option-taking functions.
CYCLE = sf.pick_and_place_cycle(robot=ROBOT)
CONSTRUCTORS = {
    "ComputedTorque.kp": ("kp", lambda x: sf.ComputedTorque(kp=x)),
    "PIDComputedTorque.ki": ("ki", lambda x: sf.PIDComputedTorque(ki=x)),
    "PD.kd": ("kd", lambda x: sf.PD(kp=1.0, kd=x)),
    "Robot.replace(b)": ("geometry.b", lambda x: ROBOT.replace(b=x)),
    "Robot.replace(payload)": ("inertia.payload", lambda x: ROBOT.replace(payload=x)),
    "pick_and_place_cycle(cpm)": ("cpm", lambda x: sf.pick_and_place_cycle(cpm=x)),
    "pick_and_place_cycle(length)": ("length", lambda x: sf.pick_and_place_cycle(length=x)),
    "from_waypoints(poses)": ("poses", lambda x: sf.from_waypoints([HOME, x], times=[0.0, 0.2])),
    "workspace(resolution)": ("resolution", lambda x: ROBOT.workspace(resolution=x)),
    "simulate(torque_noise)": ("torque_noise", lambda x: sf.simulate(ROBOT, CYCLE, torque_noise=x)),
    "simulate(velocity_cutoff)": (
        "velocity_cutoff",
        lambda x: sf.simulate(ROBOT, CYCLE, velocity_estimator="filtered", velocity_cutoff=x),
    ),
    "optimize_gains(tol)": ("tol", lambda x: sf.optimize_gains(ROBOT, CYCLE, tol=x, maxiter=1)),
}


def _finite(out: object) -> bool:
    """Every number in ``out`` (arrays, tuples, dicts, dataclasses, floats) is finite."""
    if isinstance(out, np.ndarray):
        return out.dtype.kind not in "fc" or bool(np.all(np.isfinite(out)))
    if isinstance(out, float):
        return math.isfinite(out)
    if isinstance(out, tuple | list):
        return all(_finite(v) for v in out)
    if isinstance(out, dict):
        return all(_finite(v) for v in out.values())
    if dataclasses.is_dataclass(out):
        return all(_finite(getattr(out, f.name)) for f in dataclasses.fields(out))
    return True


# Finite values from tiny to 1e300, around a valid sample (so some calls succeed).
magnitudes = st.sampled_from([0.0, 1e-9, 1e-3, 0.1, 1.0, 10.0, 1e3, 1e6, 1e12, 1e100, 1e154, 1e300])
finite_vectors = st.tuples(
    st.lists(st.tuples(magnitudes, st.sampled_from([-1.0, 1.0])), min_size=4, max_size=4),
    st.booleans(),
).map(lambda v: np.array([m * s for m, s in v[0]]) * (1.0 if v[1] else 1e-2))


@pytest.mark.parametrize("name", sorted(ARRAY_FUNCTIONS))
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=finite_vectors)
def test_finite_input_gives_finite_output_or_a_typed_error(name, x):
    arg, fn = ARRAY_FUNCTIONS[name]
    base = {"pose": HOME, "guess": HOME, "theta": TH}.get(arg, Z4)
    for value in (base + x, x):
        try:
            out = fn(value)
        except sf.SchoenfliesError:
            continue
        assert _finite(out), (name, value, out)


GARBAGE = [
    ("strings", np.array(["a", "b", "c", "d"])),
    ("a string", "0 0 0 0"),
    ("booleans", np.ones(4, dtype=bool)),
    ("complex", np.ones(4, dtype=complex)),
    ("objects", np.array([1.0, 2.0, None, 4.0], dtype=object)),
    ("ragged", [1.0, [2.0], 3.0, 4.0]),
    ("a dict", {"x": 1.0}),
    ("too short", np.zeros(3)),
    ("too long", np.zeros(5)),
    ("3-d", np.zeros((2, 4, 4))),
    ("NaN", np.array([0.0, np.nan, 0.0, 0.0])),
    ("inf", np.array([np.inf, 0.0, 0.0, 0.0])),
    ("an int beyond float", [10**400, 0, 0, 0]),
]


@pytest.mark.parametrize("name", sorted(ARRAY_FUNCTIONS))
@pytest.mark.parametrize(("kind", "bad"), GARBAGE, ids=[g[0] for g in GARBAGE])
def test_garbage_arrays_are_refused_by_name(name, kind, bad):
    arg, fn = ARRAY_FUNCTIONS[name]
    if name.startswith("Controller.torque") and kind == "3-d":
        bad = np.zeros((2, 4))  # one sample only: (N, 4) is its wrong shape
    with pytest.raises(sf.SchoenfliesError) as ei:
        fn(bad)
    # ParameterError, or TrajectoryError for a trajectory's data: both are ValueErrors.
    assert isinstance(ei.value, ValueError) and ei.value.key == arg, (name, kind, str(ei.value))
    assert len(str(ei.value)) < 400  # no 400-digit numbers


SCALAR_GARBAGE = [
    ("a string", "19"),
    ("a bool", True),
    ("None-like list", [1.0]),
    ("complex", 1j),
    ("NaN", float("nan")),
    ("an int beyond float", 10**400),
    ("negative", -1.0),
]


@pytest.mark.parametrize("name", sorted(CONSTRUCTORS))
@pytest.mark.parametrize(("kind", "bad"), SCALAR_GARBAGE, ids=[g[0] for g in SCALAR_GARBAGE])
def test_garbage_options_are_refused_by_name(name, kind, bad):
    arg, fn = CONSTRUCTORS[name]
    if name.startswith("from_waypoints"):
        bad = [bad, 0.0, HOME[2], 0.0] if not isinstance(bad, list) else bad
        if kind == "negative":
            pytest.skip("a negative x is a valid pose coordinate")
    with pytest.raises(sf.SchoenfliesError) as ei:
        fn(bad)
    assert isinstance(ei.value, ValueError) and ei.value.key == arg, (name, kind, str(ei.value))
    assert len(str(ei.value)) < 400


@settings(max_examples=60, deadline=None)
@given(
    value=st.one_of(
        st.integers(min_value=-(10**30), max_value=10**30),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=5),
        st.booleans(),
        st.none(),
        st.lists(st.floats(), max_size=3),
    ),
    key=st.sampled_from(["substeps", "cycles", "seed", "encoder_counts", "sensor_delay"]),
)
def test_simulate_counts_are_bounded_and_typed(value, key):
    """Every count of simulate is an integer in a bounded range, or a ParameterError."""
    bounds = {
        "substeps": (1, 1000),
        "cycles": (1, 10**9),
        "seed": (0, 2**64 - 1),
        "encoder_counts": (4, 2**32),
        "sensor_delay": (0, 10_000),
    }
    lo, hi = bounds[key]
    ok = isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi
    if key == "encoder_counts" and value is None:
        return  # None: exact angles, the default
    # A bool is not a count: sensor_delay=True is refused, not one period (issue #26).
    if ok and value > 64:
        return  # valid but long: the run itself is not what is tested here
    if ok and key == "cycles" and value > 1:
        return
    try:
        sf.simulate(ROBOT, CYCLE, **{key: value})
    except sf.ParameterError as e:
        assert not ok and e.key == key, (key, value, str(e))
    except sf.SimulationDivergedError:
        # Accepted, then the loop went unstable: a sensor delay of tens of periods (found by
        # hypothesis: 52 periods = 13 ms at 4 kHz; the first is 43) is a valid count the gains
        # cannot take.
        assert ok and key == "sensor_delay" and value > 32, (key, value)
    else:
        assert ok, (key, value)


# ---- the examples, one test per class ---------------------------------------------


def test_huge_counts_are_refused_before_any_work():
    cases = [
        (lambda: sf.simulate(ROBOT, CYCLE, substeps=2**63), "substeps"),
        (lambda: sf.simulate(ROBOT, CYCLE, cycles=10**400), "cycles"),
        (lambda: sf.simulate(ROBOT, CYCLE, seed=-1), "seed"),
        (lambda: sf.simulate(ROBOT, CYCLE, seed=2**64), "seed"),
        (lambda: sf.optimize_gains(ROBOT, CYCLE, seed=-1), "seed"),
        (lambda: sf.optimize_gains(ROBOT, CYCLE, maxiter=10**12), "maxiter"),
        (lambda: ROBOT.workspace(resolution=1e-9), "resolution"),
        (lambda: ROBOT.workspace(z=np.zeros(10**4), resolution=0.01), "resolution"),
    ]
    for fn, key in cases:
        with pytest.raises(sf.ParameterError) as ei:
            fn()
        assert ei.value.key == key, str(ei.value)
    # The core refuses too, for callers of the native module.
    with pytest.raises(sf.ParameterError, match="substeps"):
        _core.simulate(
            ROBOT._model,
            sf.ComputedTorque().build(ROBOT),
            0.0,
            1e-3,
            np.tile(HOME, (20, 1)),
            np.zeros((20, 4)),
            np.zeros((20, 4)),
            period=1e-3,
            steps=10,
            substeps=2**63,
        )


def test_grid_size_is_named_in_the_message():
    with pytest.raises(sf.ParameterError, match=r"resolution = 1e-06 mm gives a grid of") as ei:
        ROBOT.workspace(resolution=1e-9)
    assert ei.value.value == 1e-9


def test_long_batches_are_split_so_ctrl_c_is_seen(monkeypatch):
    """A batch longer than one chunk is many native calls: a signal arriving during it is
    raised between two of them, and results and sample indices are those of one call."""
    from schoenflies import _checks as robot_module

    monkeypatch.setattr(robot_module, "CHUNK", 64)
    poses = np.tile(HOME, (1000, 1))
    poses[:, 0] += np.linspace(-0.1, 0.1, 1000)
    whole = ROBOT.inverse_kinematics(poses)
    monkeypatch.setattr(robot_module, "CHUNK", 1 << 16)
    np.testing.assert_array_equal(whole, ROBOT.inverse_kinematics(poses))
    monkeypatch.setattr(robot_module, "CHUNK", 64)
    poses[700, 2] = -5.0
    with pytest.raises(sf.UnreachablePoseError) as ei:
        ROBOT.inverse_kinematics(poses)
    assert ei.value.sample == 700 and "sample 700" in str(ei.value)
    # Ctrl-C during a long batch: the handler's exception comes out between chunks.
    calls = []
    real = ROBOT._model.singularity_measures

    class Model:
        def __getattr__(self, name):
            return getattr(real.__self__, name)

        def singularity_measures(self, p, mode):
            calls.append(len(p))
            if len(calls) == 3:
                signal.raise_signal(signal.SIGINT)
            return real(p, mode)

    assert threading.current_thread() is threading.main_thread()
    r = sf.Robot.prototype()
    r._model = Model()
    with pytest.raises(KeyboardInterrupt):
        r.singularity_measures(np.tile(HOME, (64 * 10, 1)))
    assert len(calls) < 10


def test_outputs_are_checked_not_only_inputs():
    cases = [
        (lambda: ROBOT.dynamics_terms(TH, np.full(4, 1e300), pose=HOME), "theta_dot"),
        (lambda: ROBOT.forward_dynamics(TH, Z4, np.full(4, 1.7e308), pose=HOME), "tau"),
        (lambda: ROBOT.energy(TH, np.full(4, 1e160), pose=HOME), "theta_dot"),
        (lambda: ROBOT.bias(HOME, np.full(4, 1e160)), "theta_dot"),
        (lambda: ROBOT.joint_reference(HOME, np.full(4, 1e160), Z4), "pose_dot"),
        (lambda: ROBOT.joint_reference(HOME, Z4, np.full(4, 1e308)), "pose_ddot"),
        (lambda: ROBOT.torque_profile(TH, np.full(4, 1e160), Z4, pose=HOME), "theta_dot"),
    ]
    for fn, key in cases:
        with pytest.raises(sf.ParameterError, match="not finite") as ei:
            fn()
        assert ei.value.key == key, str(ei.value)
    ctrl = sf.ComputedTorque().build(ROBOT, torque_limits=[np.inf] * 4)
    with pytest.raises(sf.ParameterError, match="not finite") as ei:
        ctrl.torque(TH, np.full(4, 1e160), TH, Z4, Z4, pose=HOME)
    assert ei.value.key == "theta_dot"
    # A law whose gains times the error overflow (no limit to clip at): named, not inf.
    pd = sf.PD(kp=1.7e308, kd=0.0).build(ROBOT, torque_limits=[np.inf] * 4)
    with pytest.raises(sf.ParameterError, match="controller torque") as ei:
        pd.torque(TH + 1.0, Z4, TH - 1.0, Z4, Z4)
    assert ei.value.key == "gains"


def test_untyped_errors_are_typed():
    with pytest.raises(sf.ParameterError) as ei:
        sf.ComputedTorque(lam=10**400)
    assert ei.value.key == "lam" and "1.000e+400" in str(ei.value)
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(None, CYCLE)
    assert ei.value.key == "robot"
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(ROBOT, None)
    assert ei.value.key == "trajectory"
    for bounds, key in (
        ({"kp": "19"}, "bounds.kp"),
        ({"kp": (1.0,)}, "bounds.kp"),
        ([1.0, 2.0], "bounds"),
        ({"kp": ("1", 2.0)}, "bounds.kp[0]"),
        ({"kp": (np.nan, 2.0)}, "bounds.kp[0]"),
        ({"ki": (1.0, 2.0)}, "bounds.ki"),
    ):
        with pytest.raises(sf.ParameterError) as ei:
            sf.optimize_gains(ROBOT, CYCLE, bounds=bounds, maxiter=1)
        assert ei.value.key == key, (bounds, str(ei.value))
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(ROBOT, CYCLE, velocity_cutoff=True, velocity_estimator="filtered")
    assert ei.value.key == "velocity_cutoff"
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(ROBOT, CYCLE, velocity_estimator=1)
    assert ei.value.key == "velocity_estimator"
    with pytest.raises(sf.ParameterError) as ei:
        ROBOT.describe_mode("abc")
    assert ei.value.key == "pose"
    with pytest.raises(sf.ParameterError) as ei:
        ROBOT.to_mjcf([1.0, 2.0])
    assert ei.value.key == "pose"


def test_messages_print_numbers_briefly():
    with pytest.raises(sf.UnreachablePoseError) as ei:
        ROBOT.inverse_kinematics([1e300, 0.0, 0.0, 0.0])
    assert "1.000000e300 m" in str(ei.value) and len(str(ei.value)) < 300
    assert ei.value.key == "pose"
    with pytest.raises(sf.ParameterError) as ei:
        ROBOT.replace(b=1e300)
    assert len(str(ei.value)) < 200, str(ei.value)


def test_fortran_ordered_arrays_are_read_as_they_show():
    t = np.arange(21) * 1e-3
    pose = np.tile(HOME, (21, 1))
    pose[:, 0] += 0.01 * t
    pose_dot = np.zeros((21, 4))
    pose_dot[:, 0] = 0.01
    args = dict(period=1e-3, steps=20)
    ctrl = sf.ComputedTorque().build(ROBOT)
    c = _core.simulate(ROBOT._model, ctrl, 0.0, 1e-3, pose, pose_dot, np.zeros((21, 4)), **args)
    f = _core.simulate(
        ROBOT._model,
        ctrl,
        0.0,
        1e-3,
        np.asfortranarray(pose),
        np.asfortranarray(pose_dot),
        np.asfortranarray(np.zeros((21, 4))),
        **args,
    )
    np.testing.assert_array_equal(c["theta"], f["theta"])
    np.testing.assert_array_equal(c["pose_d"], pose)
    # And through the Robot API (any layout, any stride).
    jac = ROBOT.jacobians(np.asfortranarray(np.tile(HOME, (3, 1))))
    np.testing.assert_array_equal(jac.j[0], ROBOT.jacobians(HOME).j)


def test_start_times_float64_cannot_resolve_are_refused():
    pose = np.tile(HOME, (21, 1))
    ctrl = sf.ComputedTorque().build(ROBOT)
    with pytest.raises(sf.ParameterError, match="too large for float64") as ei:
        _core.simulate(
            ROBOT._model,
            ctrl,
            1e12,
            1e-3,
            pose,
            np.zeros((21, 4)),
            np.zeros((21, 4)),
            period=1e-3,
            steps=20,
        )
    assert ei.value.key == "t0"


def test_a_seeded_optimisation_is_the_same_every_time():
    kw = dict(maxiter=2, popsize=3, seed=3, workers=2, polish=False, control_rate=1000.0)
    a = sf.optimize_gains(ROBOT, CYCLE, **kw)
    b = sf.optimize_gains(ROBOT, CYCLE, **kw)
    np.testing.assert_array_equal(a.history, b.history)
    assert a.on_bound() == b.on_bound()


def test_torque_saturation_is_named_as_such():
    fast = sf.pick_and_place_cycle(cpm=400, robot=ROBOT)
    with pytest.raises(sf.SimulationDivergedError, match="torque saturation"):
        sf.simulate(ROBOT, fast, torque_limits=0.5)
    # Lost track without saturation (peak torque ~21 N m, limits ~33 N m): not saturation.
    with pytest.raises(sf.SimulationDivergedError, match="exceeded max_error") as ei:
        sf.simulate(ROBOT, CYCLE, max_error=1e-4)
    assert "saturation" not in str(ei.value)


# ---- the robot file: a TOML fuzz, encodings included ---------------------------------------

TEXT = ROBOT.to_toml()


def _load(tmp_path, data: bytes):
    p = tmp_path / "robot.toml"
    p.write_bytes(data)
    return sf.Robot.from_toml(p)


BAD_VALUES = ["true", '"0.3"', "-1.0", "1e400", "nan", "inf", "[]", "[1, 2]", "{}"]
BAD_VALUES += ["1979-05-27", "0x10", "3000", "1e-300", '"+-+-"', "-0.0"]
ENCODINGS = ["utf-16", "utf-32", "latin-1"]


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    edit=st.one_of(
        # one byte anywhere replaced by any byte
        st.tuples(st.just("byte"), st.integers(0, len(TEXT) - 1), st.integers(0, 255)),
        # a value replaced by something of another type or range
        st.tuples(
            st.just("value"),
            st.sampled_from([ln for ln in TEXT.splitlines() if " = " in ln]),
            st.sampled_from(BAD_VALUES),
        ),
        # a line dropped, duplicated or its key misspelt
        st.tuples(
            st.sampled_from(["drop", "dup", "typo"]),
            st.integers(0, len(TEXT.splitlines()) - 1),
            st.just(0),
        ),
        # the whole text in another encoding
        st.tuples(st.just("encoding"), st.sampled_from(ENCODINGS), st.just(0)),
    )
)
def test_robot_file_fuzz_gives_a_robot_or_a_named_parameter_error(tmp_path, edit):
    kind, where, what = edit
    lines = TEXT.splitlines()
    if kind == "byte":
        b = bytearray(TEXT.encode())
        b[where] = what
        data = bytes(b)
    elif kind == "value":
        k = lines.index(where)
        key = where.split(" = ", 1)[0]
        lines[k] = f"{key} = {what}"
        data = "\n".join(lines).encode()
    elif kind == "drop":
        data = "\n".join(lines[:where] + lines[where + 1 :]).encode()
    elif kind == "dup":
        data = "\n".join(lines[: where + 1] + lines[where:]).encode()
    elif kind == "typo":
        ln = lines[where]
        lines[where] = ln.replace("_", "", 1) if "_" in ln else ln.replace("a", "e", 1)
        data = "\n".join(lines).encode()
    else:
        data = TEXT.replace("# ", "# café ", 1).encode(where)
    try:
        r = _load(tmp_path, data)
    except sf.ParameterError as e:
        assert e.key, str(e)
        assert "\n" not in str(e).strip() or "TOML" in str(e), str(e)
        assert len(str(e)) < 2000
        return
    # Accepted: then it is a consistent robot (reads back to itself).
    assert sf.Robot.from_dict(r.to_dict()) == r


def test_robot_file_encodings_and_sizes(tmp_path):
    # A UTF-8 byte-order mark is not content.
    assert _load(tmp_path, b"\xef\xbb\xbf" + TEXT.encode()) == ROBOT
    # One Latin-1 comment: named with its line and column.
    latin = TEXT.replace("# ", "# caf\xe9 ", 1).encode("latin-1")
    with pytest.raises(sf.ParameterError, match=r"line \d+, column \d+: byte 0xe9 is not UTF-8"):
        _load(tmp_path, latin)
    # A 50 MB file is refused by its size, before it is read.
    big = tmp_path / "big.toml"
    with big.open("wb") as f:
        f.truncate(50 * 1024 * 1024)
    with pytest.raises(sf.ParameterError, match="MB is not a robot file") as ei:
        sf.Robot.from_toml(big)
    assert ei.value.value == 50 * 1024 * 1024
    # A directory, a missing file.
    with pytest.raises(sf.ParameterError, match="cannot read robot file"):
        sf.Robot.from_toml(tmp_path)
    with pytest.raises(sf.ParameterError, match="cannot read robot file"):
        sf.Robot.from_toml(tmp_path / "missing.toml")


@pytest.mark.parametrize(
    ("load", "what", "text"),
    [
        ("schoenflies.sweep:load_spec", "sweep spec", "[sweep]\ncpm = [60.0]\n"),
        ("schoenflies.design:load_task", "design task", "[task]\ncpm = 90.0\n"),
    ],
)
def test_every_toml_input_is_read_like_a_robot_file(tmp_path, load, what, text):
    """Sweep specs and design tasks go through the robot file's reader (_files.read_toml):
    a BOM is not content, a bad byte is named by line and column, a huge file by its size."""
    import importlib

    module, name = load.split(":")
    fn = getattr(importlib.import_module(module), name)
    f = tmp_path / "input.toml"
    f.write_bytes(b"\xef\xbb\xbf" + text.encode())
    fn(f)  # parses
    f.write_bytes(("# caf\xe9\n" + text).encode("latin-1"))
    with pytest.raises(sf.ParameterError, match=r"line 1, column 6: byte 0xe9 is not UTF-8"):
        fn(f)
    with f.open("wb") as h:
        h.truncate(50 * 1024 * 1024)
    with pytest.raises(sf.ParameterError, match=f"MB is not a {what}"):
        fn(f)
    with pytest.raises(sf.ParameterError, match=f"cannot read {what}"):
        fn(tmp_path / "missing.toml")


def test_robot_dict_constructor_checks_like_a_file():
    p = ROBOT.params
    cases = [
        ({**p, "geometry.bb": 0.3}, "geometry.bb", "did you mean `geometry.b`"),
        ({**p, "geometry.b": True}, "geometry.b", "must be a number"),
        ({**p, "inertia.payload": "1"}, "inertia.payload", "must be a number"),
        ({k: v for k, v in p.items() if k != "geometry.b"}, "geometry.b", "missing key"),
        ({**p, "limb.tilt": [0.1, 0.2]}, "limb.tilt", "4 values"),
        ({**p, "geometry.b": 10**400}, "geometry.b", "beyond the float range"),
    ]
    for flat, key, text in cases:
        with pytest.raises(sf.ParameterError, match=text) as ei:
            sf.Robot(flat)
        assert ei.value.key == key, str(ei.value)
    with pytest.raises(sf.ParameterError) as ei:
        ROBOT.replace(b=True)
    assert ei.value.key == "geometry.b"


def test_regressor_chunks_chain_their_warm_start(monkeypatch):
    from schoenflies.identify import parameters

    tr = sf.pick_and_place_cycle(robot=ROBOT)
    th, td, tdd = tr.joint_reference(ROBOT)
    th, td, tdd = th[:300], td[:300], tdd[:300]
    y1, p1 = parameters.regressor(ROBOT, th, td, tdd)
    monkeypatch.setattr(parameters, "_CHUNK", 37)
    y2, p2 = parameters.regressor(ROBOT, th, td, tdd)
    np.testing.assert_allclose(y2, y1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p2, p1, rtol=0, atol=1e-12)
    bad = th.copy()
    bad[200] = np.nan
    with pytest.raises(sf.ParameterError) as ei:
        parameters.regressor(ROBOT, bad, td, tdd)
    assert ei.value.sample == 200 and "sample 200" in str(ei.value)
