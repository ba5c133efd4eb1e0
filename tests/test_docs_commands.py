"""Every command in README.md and docs/*.md works as written (issue 26).

The fenced code blocks of the docs are read here: shell blocks (``sh``, ``bash``, ``console``,
...; a bare or ``text`` block counts when a line starts with a program such as
``schoenflies`` or ``python``), with their ``$ `` prompts, comments and line continuations, and
``python`` blocks. Every command and every Python block must have a row in the tables below
(:data:`SHELL` and :data:`PYTHON`), which say what the test does with it:

- ``Run``: run as written, in a temporary directory holding what it needs (links to
  ``examples/``, ``include/``, ``crates/``, ``target/release``, the built-in robot files), with
  ``schoenflies``, ``python`` and ``.venv*/bin/...`` resolved to this interpreter's environment;
- ``Run(subst=...)``: the same after a stated substitution that keeps it cheap (fewer
  optimiser iterations, a temporary prefix, the user's ``app.c`` -> the shipped example);
- ``Parse``: too long for the suite (minutes); its documented arguments go through the CLI's
  own parser (click's ``make_context``: a renamed or removed option or a value of the wrong
  type fails; the checks a command makes in its body, such as ``--objective``'s, do not run);
- ``Skip``: not runnable in a test, for the reason given (installs, the suite itself,
  ``.ci/run`` runs it), with a cheap check where one exists.

A command or block without a row fails the test (new docs get classified); a row that matches
nothing fails too (no stale rows). Every ``--option`` of a ``schoenflies`` command in the docs
is also checked to exist. Measured cost: ~35 s on 2 cores.
"""

from __future__ import annotations

import ast
import inspect
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import typer

try:  # recent typer carries its own copy of click (the CLI catches its classes the same way)
    from typer._click.core import Command, Context
    from typer._click.exceptions import BadParameter, UsageError
except ImportError:  # pragma: no cover - typer on click
    from click import BadParameter, Command, Context, UsageError

import schoenflies as sf
from schoenflies.cli import app

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL_LANGS = {"sh", "bash", "shell", "console", "zsh", "shell-session"}
#: A line of a bare or ``text`` block that starts with one of these is a command.
PROGRAM = re.compile(
    r"^(\$ )?(schoenflies|python3?|pip3?|cargo|cc|c\+\+|\.venv[\w-]*/bin/\S+|\.ci/\S+|\./\S+"
    r"|git|cd|maturin|pytest|ruff|mypy|make|cmake|bash|sh|sudo|apt-get|export|pkg-config"
    r"|[A-Z_][A-Z0-9_]*=\S*)(\s|$)"
)
#: The fence languages of Python blocks.
PYTHON_LANGS = {"python", "py", "python3", "pycon"}
BIN = Path(sys.executable).parent
SCHOENFLIES = shutil.which("schoenflies", path=str(BIN))


# ---- reading the docs ---------------------------------------------------------------------


@dataclass(frozen=True)
class Block:
    doc: str  # path relative to the repository
    line: int  # line of the opening fence
    lang: str
    text: str  # the content, the fence's indentation removed (as Markdown renders it)


def blocks() -> list[Block]:
    out = []
    for path in DOCS:
        lines = path.read_text(encoding="utf-8").splitlines()
        i = 0
        while i < len(lines):
            m = re.match(r"^( *)(`{3,}|~{3,})\s*([\w+-]*)", lines[i])
            if not m:
                i += 1
                continue
            indent, fence, lang = len(m.group(1)), m.group(2), m.group(3).lower()
            start, body = i + 1, []
            i += 1
            while i < len(lines) and not re.match(rf"^ *{fence[0]}{{{len(fence)},}}\s*$", lines[i]):
                line = lines[i]
                body.append(line[min(indent, len(line) - len(line.lstrip(" "))) :])
                i += 1
            i += 1
            rel = path.relative_to(ROOT).as_posix()
            out.append(Block(rel, start, lang, "\n".join(body)))
    return out


def is_shell(b: Block) -> bool:
    if b.lang in SHELL_LANGS:
        return True
    return b.lang in ("", "text") and any(PROGRAM.match(x) for x in b.text.splitlines())


def _complete(text: str) -> bool:
    """The text is one whole shell line: no open quote, no trailing backslash."""
    if text.rstrip().endswith("\\"):
        return False
    try:
        shlex.split(text, comments=True)
    except ValueError:
        return False
    return True


def _split_and(cmd: str) -> list[str]:
    """``a && b`` -> ``[a, b]`` (outside quotes)."""
    parts, cur, quote, k = [], "", "", 0
    while k < len(cmd):
        c = cmd[k]
        if quote:
            quote = "" if c == quote else quote
        elif c in "'\"":
            quote = c
        elif cmd.startswith("&&", k):
            parts.append(cur.strip())
            cur, k = "", k + 2
            continue
        cur += c
        k += 1
    return [p for p in [*parts, cur.strip()] if p]


def commands(b: Block) -> list[str]:
    """The commands of a shell block, in order: prompts and comment lines dropped (a
    ``console`` block's unprompted lines are output), continuations joined, ``&&`` split."""
    lines = b.text.splitlines()
    prompted = b.lang == "console" or any(x.startswith("$ ") for x in lines)
    out, cur = [], None
    for line in lines:
        if cur is None:
            if prompted:
                if not line.startswith("$ "):
                    continue
                line = line[2:]
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            cur = line
        else:
            cur += "\n" + line
        if _complete(cur):
            out.extend(_split_and(_strip_comment(cur)))
            cur = None
    assert cur is None, f"{b.doc}:{b.line}: unterminated command {cur!r}"
    return out


def _strip_comment(cmd: str) -> str:
    """``cmd   # comment`` -> ``cmd`` (a ``#`` outside quotes after a blank)."""
    quote = ""
    for k, c in enumerate(cmd):
        if quote:
            quote = "" if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c == "#" and (k == 0 or cmd[k - 1].isspace()):
            return cmd[:k].rstrip()
    return cmd


def key(cmd: str) -> str:
    """A command's row key: continuations joined, whitespace collapsed."""
    return " ".join(cmd.replace("\\\n", " ").split())


# ---- what the test does with each command ---------------------------------------------------


@dataclass(frozen=True)
class Run:
    why: str = "as written"
    subst: tuple[tuple[str, str], ...] = ()
    #: shell commands run first in the same directory (files the command reads)
    setup: str = ""
    needs: tuple[str, ...] = ()  # programs it needs (cc, c++, pkg-config)
    check: Callable[[Path, str], None] | None = None  # (directory, stdout) -> asserts


@dataclass(frozen=True)
class Parse:
    why: str
    argv: tuple[tuple[str, ...], ...]  # argument lists after `schoenflies`


@dataclass(frozen=True)
class Skip:
    why: str
    check: Callable[[], None] | None = None


def _in_stability_doc(out: str) -> None:
    """The certificate rows of the robot's drive and the method table's header, as printed
    by benchmarks/stability_checks.py, are in docs/stability.md (the figures the docs give)."""
    doc = (ROOT / "docs/stability.md").read_text(encoding="utf-8")
    rows = [ln for ln in out.splitlines() if "[drive]` (default; noise off)" in ln]
    rows += [ln for ln in out.splitlines() if ln.startswith("| loop | spectral radius (strict)")]
    assert len(rows) == 2, out
    for row in rows:
        assert row in doc, f"not in docs/stability.md: {row}"


#: A log of the normal cycle as a drive records it (the CSV of a 4 kHz run: held commands).
_CYCLE_CSV = (
    'python -c "import schoenflies as sf; sf.simulate(sf.Robot.prototype(), '
    "sf.pick_and_place_cycle(), sf.ComputedTorque(model='rigid', friction='params'), "
    "cycles=4).to_csv('cycle.csv')\""
)


def _same_robot(path: Path) -> None:
    """The robot file --write-robot wrote reads back, with the prototype's geometry and drive."""
    r = sf.Robot.from_toml(path)
    proto = sf.Robot.prototype().params
    for key, value in r.params.items():
        if key.startswith(("geometry.", "drive.", "limits.", "limb.", "platform.")):
            assert value == proto[key], key


def _in_identification_doc(out: str) -> None:
    """benchmarks/identify_feedback.py prints its table with the header docs/identification.md
    shows, the identified and true rows, and what the cycle does not identify."""
    doc = (ROOT / "docs/identification.md").read_text(encoding="utf-8")
    head = [ln for ln in out.splitlines() if ln.startswith("| controller | model |")]
    assert len(head) == 1 and head[0] in doc, out
    assert "| identified |" in out and "| true |" in out, out
    assert "ee_payload_inertia: not excited by this log" in out, out


def _exists(*paths: str) -> Callable[[], None]:
    def check() -> None:
        for p in paths:
            assert (ROOT / p).exists(), f"{p} named by the docs does not exist"

    return check


def _extra(name: str) -> Callable[[], None]:
    def check() -> None:
        extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
            "optional-dependencies"
        ]
        for n in name.split(","):
            assert n in extras, f"extra [{n}] named by the docs is not in pyproject.toml"

    return check


def _files(*names: str) -> Callable[[Path, str], None]:
    def check(d: Path, out: str) -> None:
        for n in names:
            assert (d / n).exists() and (d / n).stat().st_size > 0, f"{n} was not written"

    return check


def _same_torques(d: Path, out: str) -> None:
    """The C and C++ example torques agree (both close the loop over the same spec)."""
    a = [list(map(float, x.split())) for x in (d / "tau.txt").read_text().splitlines()]
    b = [list(map(float, x.split())) for x in (d / "tau_cpp.txt").read_text().splitlines()]
    assert len(a) == len(b) == 2001
    assert (
        max(abs(x - y) for ra, rb in zip(a, b, strict=True) for x, y in zip(ra, rb, strict=True))
        < 1e-9
    )


C_TOOLS = ("cc", "c++")
VERSION_SED = f'-e "s|@VERSION@|{sf.__version__}|"'

#: Every shell command of the docs (its key: :func:`key`) -> what the test does with it.
SHELL: dict[str, Run | Parse | Skip] = {
    # README.md, Quick start
    "python3 -m venv .venv": Skip("creates a virtualenv (the test runs inside one)"),
    ".venv/bin/pip install .": Skip("an install (.ci/run installs the package fresh)"),
    ".venv/bin/schoenflies reproduce --out out": Parse(
        "the whole paper pipeline: ~90 s on 2 cores (tests/test_report.py runs it small)",
        (("reproduce", "--out", "out"),),
    ),
    "python3 -m venv .venv-test": Skip("creates a virtualenv (the test runs inside one)"),
    '.venv-test/bin/pip install ".[test,mujoco,identify,batch,scale]"': Skip(
        "an install (.ci/run runs it)", _extra("test,mujoco,identify,batch,scale")
    ),
    "cargo test -p schoenflies -p schoenflies-c --release": Skip(
        "the Rust suite: .ci/run runs this line of the README verbatim"
    ),
    ".venv-test/bin/python -m pytest": Skip("this suite itself"),
    # docs/design.md
    "schoenflies design --out DIR [--task TASK.toml] [--cpm 120] [--payload 1] [--objective "
    "peak_torque|rms_torque|max_rate] [--maxiter 15] [--popsize 8] [--seed 0] [--scheduler "
    "tcp://host:8786] [--robot BASE.toml]": Parse(
        "a synopsis; a design search takes ~15 s or more (tests/test_design.py runs small ones)",
        tuple(
            (
                "design",
                "--out",
                "DIR",
                "--task",
                "TASK.toml",
                "--cpm",
                "120",
                "--payload",
                "1",
                "--objective",
                obj,
                "--maxiter",
                "15",
                "--popsize",
                "8",
                "--seed",
                "0",
                "--scheduler",
                "tcp://host:8786",
                "--robot",
                "BASE.toml",
            )
            for obj in ("peak_torque", "rms_torque", "max_rate")
        ),
    ),
    # docs/identification.md
    "schoenflies excite --duration 20 --out excitation.csv": Run(
        "2 s with 2 iterations (20 s and the default 80 SLSQP iterations take ~10 s)",
        subst=(("--duration 20", "--duration 2 --maxiter 2"),),
        check=_files("excitation.csv"),
    ),
    "schoenflies identify run.mcap --robot nominal.toml --out identified": Run(
        "on a log made as the README says (schoenflies excite --log run.mcap), made short",
        setup="schoenflies excite --duration 4 --maxiter 3 --out e4.csv --log run.mcap\n"
        "schoenflies params show > nominal.toml",
        check=_files("identified/robot.toml", "identified/report.md"),
    ),
    "schoenflies params show > nominal.toml": Run(check=_files("nominal.toml")),
    "schoenflies identify cycle.csv --robot nominal.toml --held-torque --hold-unexcited "
    "--write-robot updated.toml": Run(
        "on a log of 4 normal cycles on the prototype's drive (its CSV: held commands)",
        setup=_CYCLE_CSV,
        check=lambda d, out: (
            _files("updated.toml", "identified/report.md")(d, out),
            _same_robot(d / "updated.toml"),
        ),
    ),
    "python benchmarks/identify_feedback.py": Run(
        "the script of docs/identification.md section 7, short (3 cycles logged, 4-cycle runs; "
        "the documented 10 and 20 take ~5 s): its table's header is the docs'",
        subst=(
            (
                "benchmarks/identify_feedback.py",
                str(ROOT / "benchmarks/identify_feedback.py") + " --record-cycles 3 --cycles 4",
            ),
        ),
        check=lambda d, out: _in_identification_doc(out),
    ),
    # docs/mujoco.md
    "python -c ' import numpy as np, schoenflies as sf from schoenflies.mujoco import "
    'MujocoPlant for name in ("prototype", "i4l"): robot = sf.Robot.builtin(name) p = '
    "MujocoPlant(robot, friction=False); p.reset(); print(name, p.residuals()) p = "
    "MujocoPlant(robot, friction=True); p.reset(); p.step(np.zeros(4), 0.1) print(name, "
    "p.residuals())'": Run(needs=("mujoco",)),
    "python -c ' import numpy as np, schoenflies as sf robot = sf.Robot.prototype(); cycle = "
    'sf.pick_and_place_cycle(robot=robot) kw = dict(drive="ideal") # ideal sensors as in the '
    "paper (default: the [drive] of the robot) a = sf.simulate(robot, cycle, "
    'plant="rigid", **kw); b = sf.simulate(robot, cycle, plant="mujoco", **kw) for r in (a, '
    'b): m = r.metrics print(m["peak_tau_Nm"], m["position_error_at_peak_mm"], '
    'm["peak_orientation_error_deg"]) print(np.abs(a.theta - b.theta).max(), '
    'b.options["max_loop_residual_m"])\'': Run(needs=("mujoco",)),
    # docs/realtime.md
    "cargo build -p schoenflies-c --release": Skip(
        "tests/test_c_abi.py runs this build; the blocks below use its target/release"
    ),
    "PREFIX=/opt/schoenflies": Run(
        "into a temporary prefix (the block runs as one script)",
        subst=(("PREFIX=/opt/schoenflies", 'PREFIX="$PWD/prefix"'),),
        needs=C_TOOLS,
    ),
    'install -Dm644 include/schoenflies.h "$PREFIX/include/schoenflies.h"': Run(needs=C_TOOLS),
    'install -Dm755 target/release/libschoenflies_c.so "$PREFIX/lib/libschoenflies_c.so"': Run(
        needs=C_TOOLS
    ),
    'install -Dm644 target/release/libschoenflies_c.a "$PREFIX/lib/libschoenflies_c.a"': Run(
        needs=C_TOOLS
    ),
    'mkdir -p "$PREFIX/lib/pkgconfig"': Run(needs=C_TOOLS),
    f'sed -e "s|@PREFIX@|$PREFIX|" {VERSION_SED} crates/schoenflies-c/schoenflies.pc.in > '
    '"$PREFIX/lib/pkgconfig/schoenflies.pc"': Run(
        "as written; the version it fills in is the package's (the row's key has it)",
        needs=C_TOOLS,
    ),
    'export PKG_CONFIG_PATH="$PREFIX/lib/pkgconfig"': Run(needs=C_TOOLS),
    "c++ -std=c++17 app.cpp $(pkg-config --cflags --libs schoenflies) "
    '-Wl,-rpath,"$PREFIX/lib"': Run(
        "app.cpp = examples/cpp/hardware_interface.cpp; the binary then runs (rpath)",
        subst=(
            ("app.cpp", "examples/cpp/hardware_interface.cpp -o app_cpp"),
            (
                '-Wl,-rpath,"$PREFIX/lib"',
                '-Wl,-rpath,"$PREFIX/lib" && ./app_cpp python/schoenflies/data/prototype.toml '
                "spec.toml REFERENCE.txt t1.txt",
            ),
        ),
        needs=(*C_TOOLS, "pkg-config"),
        setup='python -c "import schoenflies as sf; sf.pick_and_place_cycle(cpm=120)'
        ".to_control_table('REFERENCE.txt', rate=4000)\"\n"
        "printf 'law = \"computed_torque\"\\n' > spec.toml",
        check=_files("t1.txt", "t2.txt"),
    ),
    'cc -std=c11 app.c $(pkg-config --cflags schoenflies) "$PREFIX/lib/libschoenflies_c.a" '
    "-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc": Run(
        "app.c = examples/c/closed_loop.c; the binary then runs",
        subst=(
            ("app.c", "examples/c/closed_loop.c -o app_c"),
            (
                "-ldl -lc",
                "-ldl -lc && ./app_c python/schoenflies/data/prototype.toml spec.toml "
                "REFERENCE.txt t2.txt",
            ),
        ),
        needs=(*C_TOOLS, "pkg-config"),
    ),
    '.venv/bin/python -c "import schoenflies as sf; sf.pick_and_place_cycle(cpm=120)'
    ".to_control_table('REFERENCE.txt', rate=4000)\"": Run(needs=C_TOOLS),
    "printf 'law = \"computed_torque\"\\nkp = 955.0\\nkd = 1000.0\\nlam = 0.5\\n' > spec.toml": (
        Run(needs=C_TOOLS)
    ),
    "cc -std=c11 -O2 -Iinclude examples/c/closed_loop.c target/release/libschoenflies_c.a "
    "-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc -o closed_loop": Run(needs=C_TOOLS),
    "./closed_loop python/schoenflies/data/prototype.toml spec.toml REFERENCE.txt tau.txt": Run(
        needs=C_TOOLS
    ),
    "c++ -std=c++17 -O2 -Iinclude examples/cpp/hardware_interface.cpp -Ltarget/release "
    '-lschoenflies_c -Wl,-rpath,"$PWD/target/release" -o hardware_interface': Run(needs=C_TOOLS),
    "./hardware_interface python/schoenflies/data/prototype.toml spec.toml REFERENCE.txt "
    "tau_cpp.txt": Run(
        "as written; its torques equal the C loop's", needs=C_TOOLS, check=_same_torques
    ),
    # docs/reliability.md
    "cargo test -p schoenflies --release --test scale -- --nocapture": Skip(
        "a Rust test: part of `cargo test -p schoenflies` in .ci/run",
        _exists("crates/schoenflies/tests/scale.rs"),
    ),
    ".ci/valgrind .venv-test/bin/python": Skip(
        "the C ABI under valgrind: .ci/run runs it", _exists(".ci/valgrind")
    ),
    # docs/payload.md
    "schoenflies simulate --drive ideal --cycles 2 --pick-and-place 1.5": Run(),
    "schoenflies simulate --drive ideal --cycles 2 --pick-and-place 1.5 --gripper-signal": Run(),
    "schoenflies max-rate --payload 1 --pick-and-place": Run(),
    # docs/stability.md
    "python benchmarks/stability_checks.py": Run(
        "the script of docs/stability.md's three tables (about 10 s): its rows as the docs "
        "show them for the default drive and the method table's header",
        subst=(("benchmarks/stability_checks.py", str(ROOT / "benchmarks/stability_checks.py")),),
        check=lambda d, out: _in_stability_doc(out),
    ),
    # docs/sweep.md
    'pip install "schoenflies[scale]"': Skip("an install", _extra("scale")),
    "schoenflies sweep SPEC.toml --out DIR [--robot ROBOT.toml] [--scheduler tcp://host:8786] "
    "[--chunk-size N] [--workers N] [--timeout S]": Run(
        "a synopsis, run with the spec file of docs/sweep.md (12 runs) on local threads",
        subst=(
            (
                "[--robot ROBOT.toml] [--scheduler tcp://host:8786] [--chunk-size N] "
                "[--workers N] [--timeout S]",
                "--chunk-size 4 --workers 2 --timeout 60",
            ),
        ),
        setup="schoenflies params show > my_robot.toml",  # the spec's `robot = "my_robot.toml"`
        check=_files("DIR/results.parquet", "DIR/spec.json"),
    ),
}

#: Synopses also parsed with every option (a synopsis has placeholders, so it is not run as
#: written): the row's key -> argument lists after `schoenflies`.
SYNOPSIS_PARSE = {
    "schoenflies sweep SPEC.toml --out DIR [--robot ROBOT.toml] [--scheduler tcp://host:8786] "
    "[--chunk-size N] [--workers N] [--timeout S]": (
        (
            "sweep",
            "SPEC.toml",
            "--out",
            "DIR",
            "--robot",
            "ROBOT.toml",
            "--scheduler",
            "tcp://host:8786",
            "--chunk-size",
            "4",
            "--workers",
            "2",
            "--timeout",
            "5",
        ),
    ),
}


@dataclass(frozen=True)
class Py:
    """What the test does with a ``python`` block: ``run`` it (after ``prelude``, with the
    ``subst`` replacements, in a directory prepared by the shell ``setup``), or only check
    that every ``sf.<name>`` and ``from schoenflies... import`` name exists and every call of
    one takes the keywords given (``why``: the reason it is not run)."""

    doc: str
    marker: str  # a text that occurs in exactly one python block of `doc`
    run: bool
    why: str = ""
    prelude: str = ""
    subst: tuple[tuple[str, str], ...] = ()
    setup: str = ""
    needs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = field(default=())


PYTHON = [
    Py(
        "README.md",
        "class MyPD(sf.Controller)",
        run=False,
        why="touches every part: gain optimisation, tuning, design, max rate (~30 s); each "
        "call is run by its module's tests (run as written by hand when this test was written)",
    ),
    Py(
        "docs/design.md",
        "sf.optimize_design(",
        run=False,
        why="a design search (~14 s; tests/test_design.py runs small ones)",
    ),
    Py(
        "docs/identification.md",
        'sf.identify(prior, "run.csv")',
        run=True,
        why="with a short, little-optimised excitation (the default takes ~8 s)",
        subst=(
            (
                "sf.excitation_trajectory(prior, 20.0)",
                "sf.excitation_trajectory(prior, 2.0, maxiter=2)",
            ),
        ),
        setup="schoenflies params show > nominal.toml\n"
        "schoenflies excite --duration 4 --maxiter 3 --out e4.csv --log run.csv\n"
        "cp run.csv other_run.csv",
        outputs=("identified.toml",),
    ),
    Py(
        "docs/identification.md",
        'sf.identify(nominal, "cycle.csv"',
        run=True,
        why="on a log of 4 normal cycles on the prototype's drive",
        setup="schoenflies params show > nominal.toml\n" + _CYCLE_CSV,
        outputs=("updated.toml",),
    ),
    Py("docs/maxrate.md", "sf.max_rate(robot, payload=1.0, margin=0.9)", run=True),
    Py(
        "docs/simulation.md",
        "class MyPD(sf.Controller)",
        run=True,
        prelude="import schoenflies as sf\nrobot = sf.Robot.prototype()\n"
        "trajectory = sf.pick_and_place_cycle(robot=robot)\n",
        needs=("mujoco",),
    ),
    Py("docs/payload.md", "sf.PayloadSchedule.pick_and_place(cycle, mass=1.5)", run=True),
    Py("docs/stability.md", "sf.stability(r, c, sf.ComputedTorque())", run=True),
    Py(
        "docs/sweep.md",
        "res = sf.sweep(robot, cycle, spec)",
        run=True,
        why="without its last line, which needs a running cluster at tcp://host:8786",
        subst=(('res = sf.sweep(robot, cycle, spec, client="tcp://host:8786", timeout=10)', ""),),
        needs=("distributed", "pyarrow"),
        outputs=("out/results.parquet",),
    ),
    Py(
        "docs/trajectories.md",
        "pick_and_place_cycle(cpm=120, rotation=math.pi / 2, robot=robot)",
        run=True,
        prelude="import math\nimport schoenflies as sf\nrobot = sf.Robot.prototype()\n",
        outputs=("cycle.png", "cycle.csv"),
    ),
    Py(
        "docs/tuning.md",
        "sf.tune(robot)",
        run=False,
        why="a tuning search (~10 s; tests/test_tuning.py runs small ones)",
    ),
]


# ---- running ------------------------------------------------------------------------------


def _shim(d: Path, name: str, target: str) -> None:
    p = d / name
    p.write_text(f'#!/bin/sh\nexec "{target}" "$@"\n')
    p.chmod(0o755)


@pytest.fixture
def workdir(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """A directory laid out as the repository's root is for the docs' commands (links to the
    parts they read) and the environment that runs them with this interpreter's package."""
    for part in ("examples", "include", "crates", "benchmarks"):
        (tmp_path / part).symlink_to(ROOT / part)
    (tmp_path / "python" / "schoenflies").mkdir(parents=True)
    (tmp_path / "python" / "schoenflies" / "data").symlink_to(ROOT / "python/schoenflies/data")
    (tmp_path / "target").mkdir()
    (tmp_path / "target" / "release").symlink_to(ROOT / "target" / "release")
    for venv in (".venv", ".venv-test"):
        (tmp_path / venv / "bin").mkdir(parents=True)
        _shim(tmp_path / venv / "bin", "python", sys.executable)
        assert SCHOENFLIES is not None, f"no schoenflies console script in {BIN}"
        _shim(tmp_path / venv / "bin", "schoenflies", SCHOENFLIES)
    env = {
        **os.environ,
        "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
        "MPLBACKEND": "Agg",
        "NO_COLOR": "1",
    }
    return tmp_path, env


def _sh(script: str, cwd: Path, env: dict[str, str], what: str) -> str:
    proc = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", script],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"{what}\n$ {script}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def _need(programs: tuple[str, ...]) -> None:
    for p in programs:
        if p in ("mujoco", "distributed", "pyarrow", "pandas"):
            pytest.importorskip(p)
        elif shutil.which(p) is None:
            pytest.skip(f"needs {p}")
    if (
        any(p in C_TOOLS for p in programs)
        and not (ROOT / "target/release/libschoenflies_c.a").exists()
    ):
        # tests/test_c_abi.py builds it (the same `cargo build` the docs give); alone, build it.
        _sh("cargo build -p schoenflies-c --release", ROOT, dict(os.environ), "the C library")


def _click_command() -> Command:
    return typer.main.get_command(app)


def _is_group(cmd: Command) -> bool:
    return hasattr(cmd, "list_commands")


def parse(argv: tuple[str, ...]) -> None:
    """``schoenflies ARGV`` through the CLI's parser, the command itself not run."""
    cmd = _click_command()
    ctx = cmd.make_context("schoenflies", list(argv))
    while _is_group(cmd):
        rest = [*getattr(ctx, "_protected_args", getattr(ctx, "protected_args", [])), *ctx.args]
        name, sub, args = cmd.resolve_command(ctx, rest)  # type: ignore[attr-defined]
        assert sub is not None, f"no command {name}"
        cmd = sub
        ctx = cmd.make_context(name or "", args, parent=ctx)


def _options(path: list[str]) -> tuple[Command, set[str]]:
    cmd = _click_command()
    for name in path:
        assert _is_group(cmd), path
        sub = cmd.get_command(Context(cmd), name)  # type: ignore[attr-defined]
        assert sub is not None, f"docs name `schoenflies {' '.join(path)}`: no such command"
        cmd = sub
    opts = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts) if o.startswith("--")}
    return cmd, opts | {"--help"}


SHELL_BLOCKS = [b for b in blocks() if is_shell(b)]
PY_BLOCKS = [b for b in blocks() if b.lang in PYTHON_LANGS]


def _row(cmd: str) -> Run | Parse | Skip:
    return SHELL[key(cmd)]


def test_every_docs_command_is_classified() -> None:
    found = {key(c): f"{b.doc}:{b.line}" for b in SHELL_BLOCKS for c in commands(b)}
    missing = {k: where for k, where in found.items() if k not in SHELL}
    assert not missing, (
        "commands in the docs that tests/test_docs_commands.py does not know (add a row to "
        "SHELL: Run, Parse or Skip):\n" + "\n".join(f"  {w}: {k!r}" for k, w in missing.items())
    )
    stale = set(SHELL) - set(found)
    assert not stale, f"rows of SHELL that no docs command matches: {sorted(stale)}"
    assert set(SYNOPSIS_PARSE) <= set(SHELL)
    # The bare block of docs/stability.md counts as a shell block (its line is a command).
    assert any(b.doc == "docs/stability.md" and b.lang == "" for b in SHELL_BLOCKS)
    for b in PY_BLOCKS:
        rows = [p for p in PYTHON if p.doc == b.doc and p.marker in b.text]
        assert len(rows) == 1, f"{b.doc}:{b.line}: python block with {len(rows)} rows in PYTHON"
    for p in PYTHON:
        hits = [b for b in PY_BLOCKS if b.doc == p.doc and p.marker in b.text]
        assert len(hits) == 1, f"row {p.doc} {p.marker!r} matches {len(hits)} python blocks"


def test_every_documented_option_exists() -> None:
    """Every ``--option`` after ``schoenflies SUBCOMMAND`` in a docs command is an option of
    that command (a renamed option fails here even for commands that are not run)."""
    checked = 0
    for b in SHELL_BLOCKS:
        for c in commands(b):
            for m in re.finditer(r"^(?:\S*/)?schoenflies\s+(.*)", key(c)):
                words = m.group(1).split()
                path = []
                for w in words:
                    if not re.fullmatch(r"[a-z][a-z-]*", w):
                        break
                    path.append(w)
                    if not _is_group(_options(path)[0]):
                        break
                _, opts = _options(path)
                for opt in re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", m.group(1)):
                    assert opt in opts, (
                        f"{b.doc}:{b.line}: `schoenflies {' '.join(path)}` has no {opt}"
                    )
                    checked += 1
    assert checked > 20


@pytest.mark.parametrize(
    "argv",
    [a for row in SHELL.values() if isinstance(row, Parse) for a in row.argv]
    + [a for argvs in SYNOPSIS_PARSE.values() for a in argvs],
    ids=lambda a: " ".join(a[:3]),
)
def test_expensive_commands_parse(argv: tuple[str, ...]) -> None:
    parse(argv)


def test_parse_catches_a_bad_option() -> None:
    """The parse check is not vacuous: a removed option or a bad choice fails."""
    with pytest.raises(UsageError):
        parse(("reproduce", "--out", "o", "--no-such-option"))
    with pytest.raises(BadParameter):
        parse(("design", "--out", "d", "--maxiter", "many"))


def test_skipped_commands_checks() -> None:
    for row in SHELL.values():
        if isinstance(row, Skip) and row.check is not None:
            row.check()


@pytest.mark.parametrize(
    "block",
    [b for b in SHELL_BLOCKS if any(isinstance(_row(c), Run) for c in commands(b))],
    ids=lambda b: f"{b.doc}:{b.line}",
)
def test_shell_block_runs(block: Block, workdir: tuple[Path, dict[str, str]]) -> None:
    """The block's commands, in order, as one script in a directory laid out as the
    repository (the commands of a block build on each other: REFERENCE.txt, spec.toml)."""
    d, env = workdir
    rows = [(c, _row(c)) for c in commands(block)]
    for _, row in rows:
        if isinstance(row, Run):
            _need(row.needs)
    if block.doc == "docs/sweep.md":
        # The synopsis runs with the spec file the same page shows.
        spec = next(b for b in blocks() if b.doc == block.doc and b.lang == "toml")
        (d / "SPEC.toml").write_text(spec.text + "\n")
    script = []
    for c, row in rows:
        if not isinstance(row, Run):
            continue
        if row.setup:
            script.append(row.setup)
        for old, new in row.subst:
            assert old in c, f"substitution {old!r} does not apply to {c!r}"
            c = c.replace(old, new)
        script.append(c)
    out = _sh("\n".join(script), d, env, f"{block.doc}:{block.line}")
    for _, row in rows:
        if isinstance(row, Run) and row.check is not None:
            row.check(d, out)


def _names_check(p: Py, code: str) -> None:
    """Every ``sf.X`` (and ``sf.X.Y``) exists; every call of one binds its keywords."""
    tree = ast.parse(code)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("schoenflies"):
            mod = __import__(node.module, fromlist=["_"])
            for a in node.names:
                assert hasattr(mod, a.name), f"{p.doc}: {node.module} has no {a.name}"
        if isinstance(node, ast.Call):
            target = _sf_attr(node.func)
            if target is None:
                continue
            params = inspect.signature(target).parameters
            if any(x.kind is inspect.Parameter.VAR_KEYWORD for x in params.values()):
                continue
            for kw in node.keywords:
                assert kw.arg is None or kw.arg in params, (
                    f"{p.doc}: {ast.unparse(node.func)}() takes no keyword {kw.arg!r}"
                )
        if isinstance(node, ast.Attribute):
            _sf_attr(node)


def _sf_attr(node: ast.expr) -> object | None:
    """The object an ``sf.X.Y`` expression names (asserting it exists), else None."""
    chain = []
    while isinstance(node, ast.Attribute):
        chain.append(node.attr)
        node = node.value
    if not (isinstance(node, ast.Name) and node.id == "sf"):
        return None
    obj: object = sf
    for name in reversed(chain):
        assert hasattr(obj, name), f"sf.{'.'.join(reversed(chain))}: no {name}"
        obj = getattr(obj, name)
    return obj if callable(obj) else None


@pytest.mark.parametrize("row", PYTHON, ids=lambda p: f"{p.doc}:{p.marker[:24]}")
def test_python_block(row: Py, workdir: tuple[Path, dict[str, str]]) -> None:
    block = next(b for b in PY_BLOCKS if b.doc == row.doc and row.marker in b.text)
    code = block.text
    for old, new in row.subst:
        assert old in code, f"substitution {old!r} does not apply to {row.doc}"
        code = code.replace(old, new)
    _names_check(row, row.prelude + code)
    if not row.run:
        assert row.why, row
        return
    _need(row.needs)
    d, env = workdir
    if row.setup:
        _sh(row.setup, d, env, f"setup of {row.doc}")
    (d / "snippet.py").write_text(row.prelude + textwrap.dedent(code) + "\n")
    _sh(f'"{sys.executable}" snippet.py', d, env, f"{row.doc}:{block.line}")
    for name in row.outputs:
        assert (d / name).exists(), f"{row.doc}: {name} was not written"
