"""The C ABI from C and C++ (``crates/schoenflies-c``, ``include/schoenflies.h``).

Builds the library with cargo, installs it into a temporary prefix the way
``docs/realtime.md`` says (header, libraries, the pkg-config file from its template),
compiles ``examples/c/closed_loop.c`` (static library) and
``examples/cpp/hardware_interface.cpp`` (shared library through pkg-config) with the system
``cc`` / ``c++``, runs them on the paper's test cycle and compares their torques with
:func:`schoenflies.simulate`'s: the same controller closed over the same core plant, so they
must agree to 1e-12 N m, for every law, with TOML and JSON specs written from the Python
dataclasses, and on a robot file written by Python.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shlex
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import schoenflies as sf
from schoenflies.control import _toml_value, torque_gains

ROOT = Path(__file__).resolve().parents[1]
RATE = 4000.0
TOL_NM = 1e-12
#: The same bound relative to the run's peak torque, for robots whose torques are larger than
#: the prototype's ~20 N m (round-off grows with the values: the i4l peaks at 33 N m).
TOL_REL = 5e-14


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        pytest.fail(f"{name} is needed to build and test the C ABI (install it)")
    return path


def _run(cmd: list[str], **kw: Any) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1200, **kw)
    assert proc.returncode == 0, f"{shlex.join(cmd)}\n{proc.stdout}\n{proc.stderr}"
    return proc


def _pkg_config(pc_dir: Path, *args: str) -> list[str]:
    """``pkg-config ARGS schoenflies`` against the installed .pc file; without pkg-config,
    the same fields read from the file (so the test never skips)."""
    exe = shutil.which("pkg-config")
    if exe is not None:
        out = _run([exe, *args, "schoenflies"], env={"PKG_CONFIG_PATH": str(pc_dir)}).stdout
        return shlex.split(out)
    fields: dict[str, str] = {}
    for line in (pc_dir / "schoenflies.pc").read_text().splitlines():
        if "=" in line and not line.startswith("#") and ":" not in line.split("=")[0]:
            k, v = line.split("=", 1)
            fields[k.strip()] = v.strip()
        elif ":" in line and not line.startswith("#"):
            k, v = line.split(":", 1)
            fields[k.strip()] = v.strip()
    for _ in range(3):
        for k, v in fields.items():
            for name, val in fields.items():
                v = v.replace("${" + name + "}", val)
            fields[k] = v
    out = []
    if "--cflags" in args:
        out += shlex.split(fields["Cflags"])
    if "--libs" in args:
        out += shlex.split(fields["Libs"])
        if "--static" in args:
            out += shlex.split(fields["Libs.private"])
    return out


@pytest.fixture(scope="module")
def prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The library built with cargo and installed into a temporary prefix."""
    cargo = _tool("cargo")
    _run([cargo, "build", "-p", "schoenflies-c", "--release"], cwd=ROOT)
    meta = json.loads(
        _run([cargo, "metadata", "--no-deps", "--format-version", "1"], cwd=ROOT).stdout
    )
    built = Path(meta["target_directory"]) / "release"
    pre = tmp_path_factory.mktemp("prefix")
    (pre / "include").mkdir()
    (pre / "lib" / "pkgconfig").mkdir(parents=True)
    shutil.copy(ROOT / "include" / "schoenflies.h", pre / "include")
    for lib in ("libschoenflies_c.so", "libschoenflies_c.a"):
        shutil.copy(built / lib, pre / "lib")
    template = (ROOT / "crates" / "schoenflies-c" / "schoenflies.pc.in").read_text()
    pc = template.replace("@PREFIX@", str(pre)).replace("@VERSION@", sf.__version__)
    (pre / "lib" / "pkgconfig" / "schoenflies.pc").write_text(pc)
    return pre


@pytest.fixture(scope="module")
def c_loop(prefix: Path) -> Path:
    """``closed_loop.c`` linked against the static library."""
    pc_dir = prefix / "lib" / "pkgconfig"
    exe = prefix / "closed_loop"
    static_libs = [f for f in _pkg_config(pc_dir, "--libs", "--static") if f.startswith("-l")]
    static_libs = [f for f in static_libs if f != "-lschoenflies_c"]
    _run(
        [
            _tool("cc"),
            "-std=c11",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            *_pkg_config(pc_dir, "--cflags"),
            str(ROOT / "examples" / "c" / "closed_loop.c"),
            str(prefix / "lib" / "libschoenflies_c.a"),
            *static_libs,
            "-o",
            str(exe),
        ]
    )
    return exe


@pytest.fixture(scope="module")
def cpp_hw(prefix: Path) -> Path:
    """``hardware_interface.cpp`` linked against the shared library through pkg-config."""
    pc_dir = prefix / "lib" / "pkgconfig"
    exe = prefix / "hardware_interface"
    _run(
        [
            _tool("c++"),
            "-std=c++17",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            str(ROOT / "examples" / "cpp" / "hardware_interface.cpp"),
            *_pkg_config(pc_dir, "--cflags", "--libs"),
            f"-Wl,-rpath,{prefix / 'lib'}",
            "-o",
            str(exe),
        ]
    )
    return exe


def _reference(cycle: Any) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """The cycle sampled on the control grid the way ``simulate`` samples it (one cycle)."""
    t0 = float(cycle.t[0])
    steps = math.floor(float(cycle.duration) * RATE + 1e-9)
    local = np.arange(steps + 1) / RATE
    pose, pose_dot, pose_ddot = cycle.sample(t0 + np.minimum(local, float(cycle.duration)))
    return t0, pose, pose_dot, pose_ddot


def _write_reference(path: Path, cycle: Any) -> np.ndarray:
    """The reference table of the C examples, written by the public
    ``CartesianTrajectory.to_control_table`` (what docs/realtime.md tells users to run) and
    checked against the grid ``simulate`` samples, to the last bit."""
    n = cycle.to_control_table(path, rate=RATE)
    t0, pose, pose_dot, pose_ddot = _reference(cycle)
    head = path.read_text().splitlines()[0].split()
    assert (
        (float(head[0]), float(head[1]), int(head[2]))
        == (t0, 1.0 / RATE, pose.shape[0])
        == (
            t0,
            1.0 / RATE,
            n,
        )
    )
    rows = np.loadtxt(path, skiprows=1)
    np.testing.assert_array_equal(rows, np.hstack([pose, pose_dot, pose_ddot]))
    return pose


def _json_value(v: Any) -> Any:
    # JSON has no infinity: the spec takes "inf" for an unbounded limit.
    if isinstance(v, dict):
        return {k: _json_value(x) for k, x in v.items()}
    if isinstance(v, tuple | list):
        return [_json_value(x) for x in v]
    return "inf" if v == math.inf else v


def _spec_json(ctrl: sf.Controller) -> str:
    fields = {k: _json_value(v) for k, v in dataclasses.asdict(ctrl).items() if v is not None}
    return json.dumps({"law": ctrl.law, **fields}, allow_nan=False)


def _spec_toml(ctrl: sf.Controller) -> str:
    lines = [f'law = "{ctrl.law}"']
    for k, v in dataclasses.asdict(ctrl).items():
        if v is None:
            continue
        if isinstance(v, dict | tuple | list):
            lines.append(f"{k} = {_toml_value(v)}")
        else:
            lines.append(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {float(v)!r}")
    return "\n".join(lines) + "\n"


def _torques(path: Path) -> tuple[np.ndarray, np.ndarray]:
    data = np.loadtxt(path)
    return data[:, 0], data[:, 1:]


def _cases(robot: sf.Robot) -> list[tuple[str, sf.Controller, str]]:
    kp, kd = torque_gains(robot, 955.0, 1000.0)
    return [
        ("computed_torque", sf.ComputedTorque(), "json"),
        (
            "pid_computed_torque",
            sf.PIDComputedTorque(ki=2000.0, integral_limit=0.05),
            "toml",
        ),
        ("pd", sf.PD(kp=kp, kd=kd), "toml"),
        ("pd_gravity", sf.PDGravity(kp=kp, kd=kd, model="rigid", friction="params"), "toml"),
        ("pd_feedforward", sf.PDFeedforward(kp=kp, kd=kd, lam=0.3, friction="paper"), "json"),
        (
            "adaptive_computed_torque",
            sf.AdaptiveComputedTorque(
                model="rigid",
                bounds={"payload": (0.0, 5.0)},
                gripper={"period": 0.5, "points": [(0.0, 1.0), (0.25, 0.0)]},
            ),
            "toml",
        ),
        (
            "adaptive_computed_torque base",
            sf.AdaptiveComputedTorque(adapt="base", sigma=2.0, bounds={"slider_mass": (0.0, 1.0)}),
            "json",
        ),
    ]


def _setup(tmp: Path, robot: sf.Robot, ctrl: sf.Controller, fmt: str) -> list[str]:
    robot.to_toml(tmp / "robot.toml")
    spec = _spec_json(ctrl) if fmt == "json" else _spec_toml(ctrl)
    (tmp / "spec.txt").write_text(spec)
    return [str(tmp / "robot.toml"), str(tmp / "spec.txt"), str(tmp / "ref.txt")]


LAWS = [
    "computed_torque",
    "pid_computed_torque",
    "pd",
    "pd_gravity",
    "pd_feedforward",
    "adaptive_computed_torque",
    "adaptive_computed_torque base",
]


@pytest.mark.parametrize("robot_name", ["prototype", "i4l"])
@pytest.mark.parametrize("law", LAWS)
def test_c_closed_loop_equals_simulate(
    c_loop: Path, tmp_path: Path, law: str, robot_name: str
) -> None:
    # Both built-in robots (screw and I4L-type platforms), and a robot other than the
    # built-in ones, written by Python: the C reader must read each the same.
    robot = sf.Robot.builtin(robot_name)
    if law == "pd_feedforward":
        robot = robot.replace({"platform.lead": 0.08, "inertia.payload": 0.5})
    name, ctrl, fmt = next(c for c in _cases(robot) if c[0] == law)
    cycle = sf.pick_and_place_cycle(cpm=120, robot=robot)
    args = _setup(tmp_path, robot, ctrl, fmt)
    pose = _write_reference(tmp_path / "ref.txt", cycle)
    res = sf.simulate(robot, cycle, ctrl, control_rate=RATE, drive="ideal")
    # The reference written is the one simulate tracked.
    np.testing.assert_array_equal(res.pose_d, pose)

    proc = _run([str(c_loop), *args, str(tmp_path / "tau.txt")])
    assert "steps at 4000 Hz" in proc.stdout and "sf_controller_step: mean" in proc.stdout
    t, tau = _torques(tmp_path / "tau.txt")
    assert tau.shape == res.tau.shape == (2001, 4)
    np.testing.assert_array_equal(t, res.t)
    err = float(np.max(np.abs(tau - res.tau)))
    print(f"{name}: max |tau_C - tau_simulate| = {err:.3e} N m")
    tol = max(TOL_NM, TOL_REL * float(np.max(np.abs(res.tau))))
    if law.startswith("adaptive"):
        # Its estimate integrates the rounding of the measured pose (forward geometry in C,
        # the plant's own pose in simulate) over the 2000 samples.
        tol *= 10.0
    assert err <= tol, f"{name}: max |tau_C - tau_simulate| = {err:.3e} N m"
    assert float(np.max(np.abs(res.tau))) > 0.1, "the cycle loads the joints"


def test_c_loop_paced_in_real_time(c_loop: Path, tmp_path: Path) -> None:
    """With --realtime the loop keeps absolute 250 us deadlines (0.5 s of wall time) and
    computes the same torques."""
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120, robot=robot)
    args = _setup(tmp_path, robot, sf.ComputedTorque(), "json")
    _write_reference(tmp_path / "ref.txt", cycle)
    res = sf.simulate(robot, cycle, sf.ComputedTorque(), control_rate=RATE, drive="ideal")
    proc = _run([str(c_loop), *args, str(tmp_path / "tau.txt"), "--realtime"])
    assert "(paced)" in proc.stdout and "deadline overruns:" in proc.stdout
    _, tau = _torques(tmp_path / "tau.txt")
    assert float(np.max(np.abs(tau - res.tau))) <= TOL_NM


def test_cpp_hardware_interface_equals_simulate(cpp_hw: Path, tmp_path: Path) -> None:
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120, robot=robot)
    ctrl = sf.ComputedTorque(kp=400.0, kd=40.0, lam=0.5, model="rigid", friction="params")
    args = _setup(tmp_path, robot, ctrl, "toml")
    _write_reference(tmp_path / "ref.txt", cycle)
    res = sf.simulate(robot, cycle, ctrl, control_rate=RATE, drive="ideal")
    proc = _run([str(cpp_hw), *args, str(tmp_path / "tau.txt")])
    assert "2001 cycles of read/update/write at 4000 Hz" in proc.stdout
    _, tau = _torques(tmp_path / "tau.txt")
    err = float(np.max(np.abs(tau - res.tau)))
    assert err <= TOL_NM, f"max |tau_C++ - tau_simulate| = {err:.3e} N m"


def test_errors_reach_the_c_caller(c_loop: Path, cpp_hw: Path, tmp_path: Path) -> None:
    """A bad spec or robot file stops the programs with the library's message."""
    robot = sf.Robot.prototype()
    args = _setup(tmp_path, robot, sf.ComputedTorque(), "json")
    _write_reference(tmp_path / "ref.txt", sf.pick_and_place_cycle(cpm=120, robot=robot))
    (tmp_path / "spec.txt").write_text('law = "computed_torque"\nkp = -1.0\n')
    for exe in (c_loop, cpp_hw):
        proc = subprocess.run(
            [str(exe), *args, str(tmp_path / "tau.txt")], capture_output=True, text=True
        )
        assert proc.returncode == 1
        assert (
            "sf_controller_new: parameter `kp` = -1: a gain must be finite and >= 0" in proc.stderr
        )
    (tmp_path / "spec.txt").write_text(_spec_json(sf.ComputedTorque()))
    text = (tmp_path / "robot.toml").read_text().replace("b = 0.3", "b = -0.3")
    (tmp_path / "robot.toml").write_text(text)
    proc = subprocess.run(
        [str(c_loop), *args, str(tmp_path / "tau.txt")], capture_output=True, text=True
    )
    assert proc.returncode == 1
    assert "sf_robot_from_toml" in proc.stderr and "geometry.b" in proc.stderr
    assert "SF_ERR_PARAMETER" in proc.stderr


def test_every_python_controller_spec_is_accepted(c_loop: Path, tmp_path: Path) -> None:
    """The spec vocabulary is the dataclasses': every built-in controller class (with its
    defaults, and with the test's fields), in both formats, is accepted and runs the cycle."""
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120, robot=robot)
    _write_reference(tmp_path / "ref.txt", cycle)
    cases = [c[1] for c in _cases(robot)] + [
        sf.PIDComputedTorque(),
        sf.ComputedTorque(),
        sf.AdaptiveComputedTorque(),
        sf.AdaptiveComputedTorque(gamma=(300.0,)),
    ]
    assert {c.law for c in cases} == {law.split()[0] for law in LAWS}
    for ctrl in cases:
        for fmt in ("json", "toml"):
            args = _setup(tmp_path, robot, ctrl, fmt)
            _run([str(c_loop), *args, str(tmp_path / "tau.txt")])


def test_tuned_controller_file_is_read_by_the_c_abi_as_it_is(c_loop: Path, tmp_path: Path) -> None:
    """``tune`` -> ``controller.toml`` -> ``sf_controller_new`` (the C loop reads the file as
    the SPEC, unchanged): the torques equal those of ``Controller.from_toml(...).build(robot)``
    in ``simulate`` (exact sensors, like the C loop), and its first torque is that one control
    step of the built controller."""
    from schoenflies.tuning import drive_model

    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120, robot=robot)
    tuned = sf.tune(robot, cycle, payloads=(1.0,), seeds=(0,), maxiter=1, popsize=2)
    spec = tmp_path / "controller.toml"
    tuned.to_toml(spec)
    robot.to_toml(tmp_path / "robot.toml")
    _write_reference(tmp_path / "ref.txt", cycle)
    _run(
        [
            str(c_loop),
            str(tmp_path / "robot.toml"),
            str(spec),
            str(tmp_path / "ref.txt"),
            str(tmp_path / "tau.txt"),
        ]
    )
    _, tau = _torques(tmp_path / "tau.txt")
    ctrl = sf.Controller.from_toml(spec)
    assert ctrl == tuned.controller
    ideal = drive_model(robot, "ideal").simulate_options()
    res = sf.simulate(robot, cycle, ctrl, **ideal)
    # One control step agrees to 1e-12 N m (below); over the 2000 steps of the loop the
    # round-off of the two runs is fed back through the tuned gain (kp ~ 2e5 1/s^2, 200 x the
    # paper's): the runs stay within 1e-9 N m of each other.
    assert float(np.max(np.abs(tau - res.tau))) <= 1e-9
    native = ctrl.build(robot)
    first = native.torque(
        res.theta[0],
        res.theta_dot[0],
        res.theta_d[0],
        res.theta_dot_d[0],
        res.theta_ddot_d[0],
        pose=res.pose[0],
        pose_d=res.pose_d[0],
    )
    assert float(np.max(np.abs(np.asarray(first) - tau[0]))) <= TOL_NM
    assert float(np.max(np.abs(tau))) > 0.1
