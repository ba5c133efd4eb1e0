"""The ``schoenflies`` command line (typer + rich).

Humans read mm and degrees: every command takes and prints those, and says so. User errors
(bad TOML, unreachable poses, bad options) print one line and exit with status 2.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from . import _files
from .errors import (
    ConvergenceError,
    SchoenfliesError,
    SingularityError,
    UnreachablePoseError,
    WorkingModeError,
)
from .robot import Robot

try:  # recent typer vendors click
    from typer._click.exceptions import ClickException, UsageError
except ImportError:  # pragma: no cover - typer on click
    from click.exceptions import ClickException, UsageError

app = typer.Typer(
    # --install-completion / --show-completion for bash, zsh, fish and PowerShell.
    add_completion=True,
    no_args_is_help=True,
    help="Kinematics, dynamics and control of four-limb Schoenflies-motion robots.",
    pretty_exceptions_enable=False,
    # Help texts carry units in brackets ("[mm]"): no rich markup, or they vanish.
    rich_markup_mode=None,
)
# No console markup: units are written in brackets ("z [mm]"), which rich would take for
# style tags. Piped or captured output gets a width that keeps every table header on one
# line; a terminal keeps its own width. Text is never wrapped (soft_wrap): a line of TOML,
# Markdown or a message stays one line whatever the width; machine-readable output (TOML,
# JSON, Markdown) is written with _print_plain, past rich altogether.
console = Console(markup=False, soft_wrap=True, width=None if sys.stdout.isatty() else 140)
err_console = Console(stderr=True, markup=False, width=None if sys.stderr.isatty() else 400)

RobotOpt = Annotated[
    Path | None,
    typer.Option("--robot", "-r", help="Robot TOML file (default: the prototype of the paper)."),
]
JsonOpt = Annotated[
    bool, typer.Option("--json", help="print the result as JSON (units in the keys), no table")
]
# The test cycle's geometry (the paper's 25 x 305 x 25 mm Adept cycle by default).
StrokeOpt = Annotated[
    float, typer.Option(help="horizontal stroke of the test cycle [mm] (paper: 305)")
]
HeightOpt = Annotated[float, typer.Option(help="rise of the test cycle [mm] (paper: 25)")]
RotationOpt = Annotated[
    float, typer.Option(help="end-effector rotation per stroke [deg] (paper: 0)")
]


def _version(value: bool) -> None:
    if value:
        from . import __version__

        console.print(f"schoenflies {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="print the version and exit"
        ),
    ] = False,
) -> None:
    """Kinematics, dynamics and control of four-limb Schoenflies-motion robots."""


def _print_json(doc: Any) -> None:
    sys.stdout.write(json.dumps(doc, indent=2) + "\n")


def _print_plain(text: str) -> None:
    """``text`` on stdout as it is: no wrapping, no markup, no highlighting (TOML, Markdown)."""
    sys.stdout.write(text if text.endswith("\n") else text + "\n")


class _LazyProgress:
    """A rich progress bar drawn only from its first update: arguments are validated (and
    refused in one line) before any bar appears."""

    def __init__(self, *columns: Any, enabled: bool = True):
        self._bar = Progress(*columns, console=err_console)  # stderr: stdout is the result
        self._on = False
        self._enabled = enabled

    def __enter__(self) -> _LazyProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._on:
            self._bar.stop()

    def add_task(self, description: str, **kw: Any) -> Any:
        return self._bar.add_task(description, **kw)

    def update(self, task: Any, **kw: Any) -> None:
        if self._enabled and not self._on:
            self._bar.start()
            self._on = True
        self._bar.update(task, **kw)


def _user_units(e: SchoenfliesError, what: str) -> SchoenfliesError:
    """The same error, its message in the units the user typed (mm, deg)."""
    return type(e)(what, **vars(e))


def _robot(path: Path | None) -> Robot:
    return Robot.prototype() if path is None else Robot.from_toml(path)


def _pose_si(x: float, y: float, z: float | None, phi: float, robot: Robot) -> np.ndarray:
    zz = robot.home[2] if z is None else z * 1e-3
    return np.array([x * 1e-3, y * 1e-3, zz, np.radians(phi)])


def _num(v: float, fmt: str = ".3f") -> str:
    """``v`` formatted, a negative zero (``-0.000``) printed as ``0.000`` (``+0.000``)."""
    text = format(float(v), fmt)
    if text.lstrip("+-").strip("0.") == "" and text.startswith("-"):
        text = ("+" if "+" in fmt else "") + text[1:]
    return text


def _fmt_pose(p: np.ndarray) -> str:
    return (
        f"x = {_num(p[0] * 1e3)} mm, y = {_num(p[1] * 1e3)} mm, z = {_num(p[2] * 1e3)} mm, "
        f"phi = {_num(np.degrees(p[3]))} deg"
    )


def _check_phi(phi: float, robot: Robot, flag: str) -> None:
    """``phi`` [deg] within the platform's travel (``platform.phi_min/max``), as
    :meth:`Robot.usable` judges it."""
    lo, hi = (float(np.degrees(robot.params[f"platform.phi_{k}"])) for k in ("min", "max"))
    if not lo <= phi <= hi:
        raise typer.BadParameter(
            f"{phi:g} deg is outside the platform's travel [{lo:g}, {hi:g}] deg "
            "(platform.phi_min/max of the robot file)",
            param_hint=flag,
        )


#: Options of simulate and their flag and unit on the command line, for its errors.
_SIMULATE_FLAGS = {
    "control_rate": ("--rate", "Hz"),
    "sample_rate": ("--rate", "Hz"),
    "cycles": ("--cycles", ""),
    "encoder_counts": ("--encoder-counts", "counts/rev"),
    "velocity_estimator": ("--velocity-estimator", ""),
    "velocity_cutoff": ("--velocity-cutoff", "Hz"),
    "sensor_delay": ("--sensor-delay", "control periods"),
    "angle_noise": ("--angle-noise", "rad"),
    "delay": ("--delay", "control periods"),
    "torque_noise": ("--torque-noise", "N m"),
    "seed": ("--seed", ""),
    "plant": ("--plant", ""),
    "plant_payload": ("--plant-payload", "kg"),
    "drive": ("--drive", ""),
}


def _drive_overrides(
    rate: float | None,
    encoder_counts: Any,
    velocity_estimator: Any,
    velocity_cutoff: Any,
    sensor_delay: Any,
    angle_noise: Any,
    delay: Any,
    torque_noise: Any,
) -> dict[str, Any]:
    """The drive options given on the command line (None: not given, the drive's entry),
    as keywords of simulate and stability; ``--rate 0`` is continuous time."""
    given = {
        "control_rate": None if rate == 0 else rate,
        "encoder_counts": encoder_counts,
        "velocity_estimator": velocity_estimator,
        "velocity_cutoff": velocity_cutoff,
        "sensor_delay": sensor_delay,
        "angle_noise": angle_noise,
        "delay": delay,
        "torque_noise": torque_noise,
    }
    return {k: v for k, v in given.items() if v is not None or (k == "control_rate" and rate == 0)}


def _in_flags(e: SchoenfliesError, flags: dict[str, tuple[str, str]], typed: dict[str, Any]) -> Any:
    """``e`` (about a Python keyword ``key = value``) in the words of the command line: the
    flag and the value as typed, with its unit; other errors unchanged."""
    key = e.key
    if key not in flags:
        return e
    flag, unit = flags[key]
    value = typed.get(flag)
    shown = f"{value:g}" if isinstance(value, float) else str(value)
    text = str(e)
    # "control_rate = -5.0 must be > 0" -> "--rate -5 Hz: must be > 0"
    for prefix in (f"{key} = {e.value!r}", f"{key} = {_show(e.value)}", f"{key} = {shown}"):
        if text.startswith(prefix):
            text = text[len(prefix) :].lstrip(" :")
            break
    else:
        text = text.replace(f"{key} ", f"{flag} ", 1)
    if unit and text.startswith(unit):
        text = text[len(unit) :].lstrip(" :")
    text = text.replace(" or a plant object", "")
    return type(e)(f"{flag} {shown}{' ' + unit if unit else ''}: {text}", **vars(e))


def _show(v: Any) -> str:
    from ._checks import show

    return show(v)


def _pose_text(x: float, y: float, z: float | None, phi: float, robot: Robot) -> str:
    zz = robot.home[2] * 1e3 if z is None else z
    return f"x = {x:g} mm, y = {y:g} mm, z = {zz:g} mm, phi = {phi:g} deg"


def _check_mode(mode: str | None) -> None:
    from .robot import ALL_MODES

    if mode is not None and mode not in ALL_MODES:
        raise typer.BadParameter(
            f"{mode!r}: a working mode is four characters + or -, e.g. -+-+", param_hint="--mode"
        )


@app.command()
def ik(
    x: Annotated[float, typer.Option(help="x [mm]")] = 0.0,
    y: Annotated[float, typer.Option(help="y [mm]")] = 0.0,
    z: Annotated[float | None, typer.Option(help="z [mm] (default: home height)")] = None,
    phi: Annotated[float, typer.Option(help="end-effector angle phi [deg]")] = 0.0,
    mode: Annotated[str | None, typer.Option(help="working mode, e.g. -+-+")] = None,
    all_modes: Annotated[bool, typer.Option("--all-modes", help="solve in all 16 modes")] = False,
    as_json: JsonOpt = False,
    robot: RobotOpt = None,
) -> None:
    """Inverse geometry: joint angles [deg] of a pose given in mm and deg."""
    _check_mode(mode)
    r = _robot(robot)
    _check_phi(phi, r, "--phi")
    pose = _pose_si(x, y, z, phi, r)
    from .robot import ALL_MODES

    modes = list(ALL_MODES) if all_modes else [mode or r.working_mode]
    rows: list[dict[str, Any]] = []
    for m in modes:
        try:
            theta = r.inverse_kinematics(pose, mode=m)
        except (UnreachablePoseError, SingularityError) as e:
            if not all_modes:
                raise _user_units(
                    e,
                    f"pose {_pose_text(x, y, z, phi, r)} is unreachable for limb {e.limb} "
                    f"in working mode {m}"
                    if isinstance(e, UnreachablePoseError)
                    else f"pose {_pose_text(x, y, z, phi, r)}: {e}",
                ) from None
            rows.append({"mode": m, "reachable": False, "unreachable_limb": e.limb})
            continue
        meas = r.singularity_measures(pose, mode=m)
        desc = r.describe_mode(pose, mode=m)
        arms = "CROSSING" if desc.crossing else ("COLLISION" if desc.collision else "clear")
        rows.append(
            {
                "mode": m,
                "reachable": True,
                "theta_deg": [float(np.degrees(t)) for t in theta],
                "j_condition": float(meas["j_condition"]),
                "arms": arms,
            }
        )
    if as_json:
        _print_json(
            {
                "pose": {"x_mm": x, "y_mm": y, "z_mm": float(pose[2] * 1e3), "phi_deg": phi},
                "robot_mode": r.working_mode,
                "solutions": rows,
            }
        )
        return
    console.print(f"pose: {_fmt_pose(pose)}")
    table = Table(title="inverse geometry")
    table.add_column("mode")
    for i in range(4):
        table.add_column(f"theta_{i + 1} [deg]", justify="right")
    table.add_column("cond(J) [-]", justify="right")
    table.add_column("arms")
    for row in rows:
        m = row["mode"]
        if not row["reachable"]:
            table.add_row(m, *["-"] * 4, "-", f"unreachable (limb {row['unreachable_limb']})")
            continue
        table.add_row(
            m + (" (robot)" if m == r.working_mode else ""),
            *[f"{t:.4f}" for t in row["theta_deg"]],
            f"{row['j_condition']:.2f}",
            row["arms"],
        )
    console.print(table)


@app.command()
def fk(
    theta: Annotated[list[float], typer.Argument(help="four joint angles [deg]")],
    mode: Annotated[
        str | None,
        typer.Option(help="working mode the angles belong to, e.g. ++++ (default: the robot's)"),
    ] = None,
    guess: Annotated[
        tuple[float, float, float, float] | None,
        typer.Option(
            help="start of the search: X Y Z [mm] PHI [deg] near the intended pose "
            "(default: links hanging below the elbows)"
        ),
    ] = None,
    as_json: JsonOpt = False,
    robot: RobotOpt = None,
) -> None:
    """Forward geometry: the pose (mm, deg) of four joint angles [deg].

    Put `--` before negative angles: `schoenflies fk -- 101.7 78.3 -78.3 -101.7`."""
    if len(theta) != 4:
        raise typer.BadParameter(f"need 4 joint angles [deg], got {len(theta)}")
    _check_mode(mode)
    r = _robot(robot)
    g = None if guess is None else _pose_si(guess[0], guess[1], guess[2], guess[3], r)
    m = mode or r.working_mode
    angles = ", ".join(f"{t:g}" for t in theta)
    try:
        pose = r.forward_kinematics(np.radians(theta), guess=g, mode=m)
    except WorkingModeError as e:
        raise _user_units(
            e,
            f"joint angles ({angles}) deg: the assembly found puts limb {e.limb} outside working "
            f"mode {m}; give the angles' mode with --mode, or --guess X Y Z PHI (mm, deg) near "
            "the intended pose",
        ) from None
    except ConvergenceError as e:
        raise _user_units(
            e,
            f"joint angles ({angles}) deg: forward geometry did not converge (no assembly "
            "near the start); try --guess X Y Z PHI (mm, deg) near the intended pose",
        ) from None
    except SingularityError as e:
        raise _user_units(e, f"joint angles ({angles}) deg: {e}") from None
    if as_json:
        _print_json(
            {
                "theta_deg": [float(t) for t in theta],
                "mode": m,
                "pose": {
                    "x_mm": float(pose[0] * 1e3),
                    "y_mm": float(pose[1] * 1e3),
                    "z_mm": float(pose[2] * 1e3),
                    "phi_deg": float(np.degrees(pose[3])),
                },
            }
        )
        return
    console.print(f"pose: {_fmt_pose(pose)}  (working mode {m})")


params_app = typer.Typer(
    help="Show or validate a robot description.", no_args_is_help=True, rich_markup_mode=None
)
app.add_typer(params_app, name="params")


@params_app.command("show")
def params_show(robot: RobotOpt = None) -> None:
    """Print the robot description as TOML (SI units, documented keys)."""
    _print_plain(_robot(robot).to_toml())


@params_app.command("validate")
def params_validate(file: Annotated[Path, typer.Argument(help="robot TOML file")]) -> None:
    """Check a robot file: structure, values, assembly."""
    r = Robot.from_toml(file)
    console.print(f"{file}: valid; home pose {_fmt_pose(r.home)}, working mode {r.working_mode}")


@app.command()
def workspace(
    phi: Annotated[float, typer.Option(help="end-effector angle [deg]")] = 0.0,
    resolution: Annotated[float, typer.Option(help="grid step [mm]")] = 10.0,
    z: Annotated[
        list[float] | None,
        typer.Option(help="height of a slice [mm]; repeat for several (default: home, +-100)"),
    ] = None,
    out: Annotated[Path | None, typer.Option(help="write the map as PNG/SVG here")] = None,
    robot: RobotOpt = None,
) -> None:
    """Workspace map: usable area per height, optionally a figure."""
    r = _robot(robot)
    if not (np.isfinite(resolution) and resolution > 0.0):
        raise typer.BadParameter(f"{resolution:g} mm: must be > 0", param_hint="--resolution")
    if not np.isfinite(phi):
        raise typer.BadParameter(f"{phi:g} deg: must be finite", param_hint="--phi")
    _check_phi(phi, r, "--phi")
    w = r.workspace(
        z=None if not z else [v * 1e-3 for v in z],
        phi=np.radians(phi),
        resolution=resolution * 1e-3,
    )
    table = Table(title=f"usable workspace (phi = {phi:g} deg)")
    table.add_column("z [mm]", justify="right")
    table.add_column("usable area [m^2]", justify="right")
    table.add_column("best cond(J) [-]", justify="right")
    for k, z in enumerate(w.z):
        cond = np.where(w.usable[k], w.measures["j_condition"][k], np.nan)
        best = f"{np.nanmin(cond):.2f}" if np.any(w.usable[k]) else "-"
        table.add_row(f"{z * 1e3:.0f}", f"{w.area()[k]:.4f}", best)
    console.print(table)
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")
        d = _files.OutputDir(out)
        fig = w.plot()
        for ext in ("png", "svg"):
            d.figure(f"workspace.{ext}", fig, dpi=150)
        _replaced(d)
        console.print(f"wrote {out / 'workspace.png'} and .svg")


# ---- simulation, optimisation, the paper's pipeline -------------------------------------------
def _cli_laws() -> dict[str, dict[str, Any]]:
    """The core's registry of laws by their CLI short name (``ct``, ``pidct``, ...)."""
    from .control import registry

    return {law["short"]: law for law in registry().values()}


_CLI_LAWS = _cli_laws()
_CONTROLLERS = tuple(_CLI_LAWS)
_CONTROLLER_HELP = ", ".join(
    k if law["title"].lower() == k else f"{k} ({law['title']})" for k, law in _CLI_LAWS.items()
)
#: The CLI names of the laws with integral action (a gain ``ki``).
_WITH_KI = ", ".join(k for k, law in _CLI_LAWS.items() if "ki" in {g[0] for g in law["gains"]})
#: The laws whose friction compensation is on by default: --lam is theirs.
_WITH_LAM = ", ".join(k for k, law in _CLI_LAWS.items() if law["friction"] != "none")
#: The paper's gains (Eq. 27), the registry's defaults of computed torque.
_PAPER: dict[str, float] = {
    name: float(default)
    for law in _CLI_LAWS.values()
    if law["name"] == "computed_torque"
    for name, _, default in law["gains"]
    if default is not None
}

#: The law options simulate and stability share (one declaration, one help text).
KiOpt = Annotated[float, typer.Option(help=f"integral gain [1/s^3] ({_WITH_KI} only)")]
LamOpt = Annotated[
    float | None,
    typer.Option(
        help=f"lambda of Eq. 23 [N m] ({_WITH_LAM}; default the law's: "
        f"{_PAPER['lam']:g} for ct, pidct, 0 for act)"
    ),
]
ModelOpt = Annotated[str, typer.Option(help="controller model: lumped or rigid")]
AdaptOpt = Annotated[
    str | None,
    typer.Option(help="what act adapts: payload (default) or base (the base parameters)"),
]


def _controller(
    kind: str,
    kp: float | None,
    kd: float | None,
    lam: float | None,
    model: str,
    robot: Robot,
    ki: float = 0.0,
    adapt: str | None = None,
) -> object:
    from .control import law_classes, torque_gains

    if kind not in _CONTROLLERS:
        raise typer.BadParameter(f"controller {kind!r}: expected one of {', '.join(_CONTROLLERS)}")
    law = _CLI_LAWS[kind]
    gains = {name: default for name, _, default in law["gains"]}
    if ki and "ki" not in gains:
        from .errors import ParameterError

        raise ParameterError(f"--ki applies to --controller {_WITH_KI}, not {kind!r}", key="ki")
    kwargs: dict[str, Any] = {}
    if gains.get("kp") is not None and gains.get("kd") is not None:
        # Acceleration gains with defaults (the paper's for computed torque).
        kwargs["kp"] = gains["kp"] if kp is None else kp
        kwargs["kd"] = gains["kd"] if kd is None else kd
    else:
        # PD laws act on torque: default to the paper's bandwidth times the joint inertia.
        kp_eq, kd_eq = torque_gains(robot, _PAPER["kp"], _PAPER["kd"])
        kwargs["kp"] = kp_eq if kp is None else kp
        kwargs["kd"] = kd_eq if kd is None else kd
    if "ki" in gains:
        kwargs["ki"] = ki
    if law["friction"] != "none":
        kwargs["lam"] = gains["lam"] if lam is None else lam
    if law["model_based"]:
        kwargs["model"] = model
    if adapt is not None:
        if "adapt" not in {o[0] for o in law["options"]}:
            from .errors import ParameterError

            with_adapt = ", ".join(
                k for k, v in _CLI_LAWS.items() if "adapt" in {o[0] for o in v["options"]}
            )
            raise ParameterError(
                f"--adapt applies to --controller {with_adapt}, not {kind!r}", key="adapt"
            )
        kwargs["adapt"] = adapt
    return law_classes()[law["name"]](**kwargs)


def _cycle(
    robot: Robot, cpm: float, stroke: float = 305.0, height: float = 25.0, rotation: float = 0.0
) -> object:
    """The test cycle from the CLI's units (mm, deg)."""
    from .errors import ParameterError, TrajectoryError
    from .trajectory import pick_and_place_cycle

    for name, v in (("--stroke", stroke), ("--height", height)):
        if not (np.isfinite(v) and v >= 0.0):
            raise typer.BadParameter(f"{v:g} mm: must be finite and >= 0", param_hint=name)
        if 0.0 < v < 1.0:
            err_console.print(
                f"note: {name} {v:g} is in mm: a {v:g} mm move; if that was {v * 1e3:g} mm "
                f"({v:g} m), give {name} {v * 1e3:g}",
                highlight=False,
                soft_wrap=True,
            )
    if not np.isfinite(rotation):
        raise typer.BadParameter(f"{rotation:g} deg: must be finite", param_hint="--rotation")
    if not (np.isfinite(cpm) and cpm > 0.0):
        raise typer.BadParameter(f"{cpm:g} cycles/min: must be > 0", param_hint="--cpm")
    where = f"--stroke {stroke:g} mm, --height {height:g} mm, --rotation {rotation:g} deg"
    try:
        cycle = pick_and_place_cycle(
            cpm=cpm,
            length=stroke * 1e-3,
            height=height * 1e-3,
            rotation=float(np.radians(rotation)),
            robot=robot,
        )
    except ParameterError as e:
        flag = {"length": "--stroke", "height": "--height", "cpm": "--cpm"}.get(str(e.key))
        raise ParameterError(
            f"{where}: {e}" if flag is None else f"{flag}: {e}", **vars(e)
        ) from None
    # Reachability and the platform's travel, in mm and deg, before any simulation (the
    # run would report the first unreachable reference in SI, or a torque divergence).
    u = robot.usable(cycle.pose)
    hard = np.isin(np.asarray(u.reason), (2, 6))
    if np.any(hard):
        k = int(np.argmax(hard))
        cls = UnreachablePoseError if int(u.reason[k]) == 2 else TrajectoryError
        raise cls(
            f"{where}: the test cycle leaves the workspace at t = {cycle.t[k]:.4f} s, pose "
            f"{_fmt_pose(cycle.pose[k])}: {u.describe(k)}",
            key="trajectory",
            sample=k,
            time=float(cycle.t[k]),
            limb=int(u.limb[k]) or None,
        )
    return cycle


def _save_figures(figs: dict[str, object], out: _files.OutputDir, prefix: str) -> None:
    for name, fig in figs.items():
        for ext in ("png", "svg"):
            out.figure(f"{prefix}{name}.{ext}", fig, dpi=150)


def _replaced(d: _files.OutputDir) -> None:
    note = d.replaced_note()
    if note is not None:
        err_console.print(note, highlight=False, markup=False, soft_wrap=True)


def _metrics_table(res: object, title: str) -> Table:
    m = res.metrics  # type: ignore[attr-defined]
    table = Table(title=title)
    table.add_column("quantity")
    for i in range(4):
        table.add_column(f"joint {i + 1}", justify="right")
    table.add_row("peak |e| [mrad]", *[f"{1e3 * v:.4f}" for v in m["peak_e_rad"]])
    table.add_row("peak |e_dot| [mrad/s]", *[f"{1e3 * v:.3f}" for v in m["peak_e_dot_rad_s"]])
    table.add_row("peak |tau| [N m]", *[f"{v:.3f}" for v in m["peak_tau_Nm"]])
    table.add_row("RMS tau [N m]", *[f"{v:.3f}" for v in m["rms_tau_Nm"]])
    table.add_row("saturated samples", *[str(int(v)) for v in m["saturation_counts"]])
    return table


def _cycles_table(res: object) -> Table:
    n = res.n_cycles  # type: ignore[attr-defined]
    first, last = res.cycle(0).metrics, res.cycle(-1).metrics  # type: ignore[attr-defined]
    # The last cycle is the periodic steady state only once the tracking error has settled
    # (10 to 30 cycles for the built-in laws): the title says what it is, not what it may be.
    table = Table(title=f"first and last of {n} cycles run back to back")
    for col in ("quantity", "cycle 1", f"cycle {n}"):
        table.add_column(col, justify="right" if col != "quantity" else "left")
    table.add_row(
        "peak position error [mm]",
        f"{max(first['peak_position_error_mm']):.4f}",
        f"{max(last['peak_position_error_mm']):.4f}",
    )
    table.add_row(
        "peak orientation error [deg]",
        f"{first['peak_orientation_error_deg']:.4f}",
        f"{last['peak_orientation_error_deg']:.4f}",
    )
    table.add_row(
        "integral |e|_2 dt [mrad s]",
        f"{1e3 * first['iae_rad_s']:.4f}",
        f"{1e3 * last['iae_rad_s']:.4f}",
    )
    return table


def _pose_line(res: object) -> str:
    m = res.metrics  # type: ignore[attr-defined]
    e = m["position_error_at_peak_mm"]
    return (
        f"peak pose error: x {_num(e[0], '+.4f')} mm, y {_num(e[1], '+.4f')} mm, "
        f"z {_num(e[2], '+.4f')} mm, phi {_num(m['peak_orientation_error_deg'], '.4f')} deg; "
        f"integral |e|_2 dt = {1e3 * m['iae_rad_s']:.4f} mrad s"
    )


@app.command()
def simulate(
    controller: Annotated[
        str,
        typer.Option(help=_CONTROLLER_HELP),
    ] = "ct",
    kp: Annotated[
        float | None,
        typer.Option(
            help=f"proportional gain: [1/s^2] for ct (default {_PAPER['kp']:g}), [N m/rad] for "
            f"the PD laws (default {_PAPER['kp']:g} times the mean joint inertia)"
        ),
    ] = None,
    kd: Annotated[
        float | None,
        typer.Option(
            help=f"derivative gain: [1/s] for ct (default {_PAPER['kd']:g}), [N m s/rad] for "
            f"the PD laws (default {_PAPER['kd']:g} times the mean joint inertia)"
        ),
    ] = None,
    ki: KiOpt = 0.0,
    lam: LamOpt = None,
    model: ModelOpt = "lumped",
    adapt: AdaptOpt = None,
    plant: Annotated[str, typer.Option(help="plant: rigid, lumped or mujoco")] = "rigid",
    plant_payload: Annotated[
        float | None,
        typer.Option(help="the plant's payload [kg] (default the robot's): a model mismatch"),
    ] = None,
    drive: Annotated[
        str,
        typer.Option(
            help="robot: the robot file's [drive] (encoder, velocity filter, delays, noise); "
            "ideal: exact sensing, no delay or noise (the paper's model). The options below "
            "override single entries"
        ),
    ] = "robot",
    rate: Annotated[
        float | None,
        typer.Option(help="control rate [Hz] (default the drive's); 0 = continuous time"),
    ] = None,
    cpm: Annotated[float, typer.Option(help="test cycles per minute")] = 120.0,
    cycles: Annotated[int, typer.Option(help="number of cycles run back to back")] = 1,
    encoder_counts: Annotated[
        int | None,
        typer.Option(help="encoder resolution [counts/rev], 0 = exact (default the drive's)"),
    ] = None,
    velocity_estimator: Annotated[
        str | None,
        typer.Option(help="exact, difference or filtered (default the drive's)"),
    ] = None,
    velocity_cutoff: Annotated[
        float | None,
        typer.Option(help="low-pass cutoff of the filtered estimator [Hz] (default the drive's)"),
    ] = None,
    sensor_delay: Annotated[
        int | None, typer.Option(help="measurement delay [control periods] (default the drive's)")
    ] = None,
    angle_noise: Annotated[
        float | None, typer.Option(help="angle noise std [rad] (default the drive's)")
    ] = None,
    delay: Annotated[
        int | None, typer.Option(help="computation delay [control periods] (default the drive's)")
    ] = None,
    torque_noise: Annotated[
        float | None, typer.Option(help="torque noise std [N m] (default the drive's)")
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the noises")] = 0,
    pick_and_place: Annotated[
        float | None,
        typer.Option(
            "--pick-and-place",
            help="a part of this mass [kg] is picked at the start of the out-stroke and placed "
            "at its end, every cycle (default: the robot's payload, carried all cycle)",
        ),
    ] = None,
    gripper_signal: Annotated[
        bool,
        typer.Option(
            "--gripper-signal",
            help="with --pick-and-place: the controller's model follows the pick and place "
            "(adaptive computed torque: its estimate is the part's mass, counted while the "
            "gripper holds it; default: the model holds the robot's payload)",
        ),
    ] = False,
    stroke: StrokeOpt = 305.0,
    height: HeightOpt = 25.0,
    rotation: RotationOpt = 0.0,
    out: Annotated[Path | None, typer.Option(help="write CSV and figures here")] = None,
    as_json: JsonOpt = False,
    robot: RobotOpt = None,
) -> None:
    """Closed-loop simulation of the pick-and-place test cycle (mm, deg, N m in the tables)."""
    from .report import _metrics_json
    from .simulation import simulate as run

    r = _robot(robot)
    if rate is not None and not (np.isfinite(rate) and rate >= 0.0):
        raise typer.BadParameter(
            f"{rate:g} Hz: must be > 0, or 0 for continuous time", param_hint="--rate"
        )
    if plant not in ("rigid", "lumped", "mujoco"):
        raise typer.BadParameter(
            f"{plant!r}: expected rigid, lumped or mujoco", param_hint="--plant"
        )
    ctrl = _controller(controller, kp, kd, lam, model, r, ki=ki, adapt=adapt)
    if out is not None:
        _files.OutputDir(out).preflight(
            ["timeseries.csv"]
            + [f"sim_{n}.{e}" for n in ("joints", "rates", "pose") for e in ("png", "svg")]
        )
    typed = {
        "--rate": rate,
        "--cycles": cycles,
        "--encoder-counts": encoder_counts,
        "--velocity-estimator": velocity_estimator,
        "--velocity-cutoff": velocity_cutoff,
        "--sensor-delay": sensor_delay,
        "--angle-noise": angle_noise,
        "--delay": delay,
        "--torque-noise": torque_noise,
        "--seed": seed,
        "--plant": plant,
        "--plant-payload": plant_payload,
        "--drive": drive,
    }
    cycle = _cycle(r, cpm, stroke, height, rotation)
    load: dict[str, Any] = {}
    if pick_and_place is not None:
        if not (math.isfinite(pick_and_place) and pick_and_place >= 0.0):
            raise typer.BadParameter(
                f"{pick_and_place:g} kg: must be finite and >= 0", param_hint="--pick-and-place"
            )
        from .payload import PayloadSchedule

        if plant_payload is not None:
            raise typer.BadParameter(
                "give either --plant-payload KG (carried all cycle) or --pick-and-place KG "
                "(picked and placed every cycle), not both",
                param_hint="--pick-and-place",
            )
        from .control import AdaptiveComputedTorque

        part = PayloadSchedule.pick_and_place(cycle, mass=pick_and_place)
        load["plant_payload"] = part
        if gripper_signal and isinstance(ctrl, AdaptiveComputedTorque):
            # The adaptive law's own use of the signal: its estimate is the part's mass.
            ctrl = dataclasses.replace(ctrl, gripper=part)
        elif gripper_signal:
            load["controller_payload"] = part
    else:
        load["plant_payload"] = plant_payload
    if gripper_signal and pick_and_place is None:
        raise typer.BadParameter(
            "--gripper-signal needs --pick-and-place KG (the schedule the controller follows)",
            param_hint="--gripper-signal",
        )
    try:
        res = run(
            r,
            cycle,
            ctrl,
            plant=plant,
            cycles=cycles,
            seed=seed,
            drive=drive,
            **load,
            **_drive_overrides(
                rate,
                encoder_counts,
                velocity_estimator,
                velocity_cutoff,
                sensor_delay,
                angle_noise,
                delay,
                torque_noise,
            ),
        )
    except SchoenfliesError as e:
        raise _in_flags(e, _SIMULATE_FLAGS, typed) from None
    if as_json:
        doc = {
            "controller": type(ctrl).__name__,
            "gains": {k: float(v) for k, v in ctrl.gains().items()},  # type: ignore[attr-defined]
            "plant": plant,
            "cycles": cycles,
            "pick_and_place_kg": pick_and_place,
            "metrics": _metrics_json(res),
            "saturated": bool(np.any(res.saturation)),
        }
        if cycles > 1:
            doc["last_cycle"] = _metrics_json(res.cycle(-1))
        est = res.parameter_estimate
        if est is not None:
            doc["parameter_estimate"] = {
                f"{n}_{u.replace(' ', '_').replace('^', '')}": v
                for (n, v), u in zip(est.final.items(), est.units, strict=True)
            }
        _print_json(doc)
    else:
        console.print(_metrics_table(res, f"{type(ctrl).__name__} on the {plant} plant"))
        console.print(_pose_line(res))
        est = res.parameter_estimate
        if est is not None:
            shown = ", ".join(
                f"{n} {v:.4g} {u}" for (n, v), u in zip(est.final.items(), est.units, strict=True)
            )
            console.print(f"final estimate: {shown}", highlight=False, soft_wrap=True)
        if np.any(res.saturation):
            console.print(
                "torque saturation: the commands of joint(s) "
                + ", ".join(str(i + 1) for i in np.flatnonzero(res.saturation))
                + " were clipped at limits.torque_max (see 'saturated samples')"
            )
        if cycles > 1:
            console.print(_cycles_table(res))
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")
        d = _files.OutputDir(out)
        d.stream("timeseries.csv", res.to_csv)
        _save_figures(res.plot(), d, "sim_")
        _replaced(d)
        err_console.print(f"wrote {out}/timeseries.csv and sim_*.png/svg")


@app.command("stability")
def stability_cmd(
    controller: Annotated[
        str,
        typer.Option(help=_CONTROLLER_HELP),
    ] = "ct",
    kp: Annotated[
        float | None,
        typer.Option(help=f"proportional gain (as for simulate; default {_PAPER['kp']:g})"),
    ] = None,
    kd: Annotated[
        float | None,
        typer.Option(help=f"derivative gain (as for simulate; default {_PAPER['kd']:g})"),
    ] = None,
    ki: KiOpt = 0.0,
    lam: LamOpt = None,
    model: ModelOpt = "lumped",
    adapt: AdaptOpt = None,
    plant: Annotated[str, typer.Option(help="plant: rigid or lumped")] = "rigid",
    drive: Annotated[
        str,
        typer.Option(
            help="robot: the robot file's [drive] (encoder, velocity filter, delays); "
            "ideal: exact sensing, no delay (the paper's model). The options below override "
            "single entries; noise and quantisation are off in the certificate"
        ),
    ] = "robot",
    rate: Annotated[
        float | None,
        typer.Option(help="control rate [Hz] (default the drive's); 0 = continuous time"),
    ] = None,
    cpm: Annotated[float, typer.Option(help="test cycles per minute")] = 120.0,
    encoder_counts: Annotated[
        int | None,
        typer.Option(
            help="encoder resolution [counts/rev], 0 = exact (default the drive's; "
            "the certificate removes the quantisation)"
        ),
    ] = None,
    velocity_estimator: Annotated[
        str | None,
        typer.Option(help="exact, difference or filtered (default the drive's)"),
    ] = None,
    velocity_cutoff: Annotated[
        float | None,
        typer.Option(help="low-pass cutoff of the filtered estimator [Hz] (default the drive's)"),
    ] = None,
    sensor_delay: Annotated[
        int | None, typer.Option(help="measurement delay [control periods] (default the drive's)")
    ] = None,
    angle_noise: Annotated[
        float | None,
        typer.Option(help="angle noise std [rad] (default the drive's; off in the certificate)"),
    ] = None,
    delay: Annotated[
        int | None, typer.Option(help="computation delay [control periods] (default the drive's)")
    ] = None,
    torque_noise: Annotated[
        float | None,
        typer.Option(help="torque noise std [N m] (default the drive's; off in the certificate)"),
    ] = None,
    strict: Annotated[
        bool,
        typer.Option(
            help="the Jacobian always at the orbit itself, no accelerated start (about twice "
            "the cycle runs; a check of the default)"
        ),
    ] = False,
    stroke: StrokeOpt = 305.0,
    height: HeightOpt = 25.0,
    rotation: RotationOpt = 0.0,
    as_json: JsonOpt = False,
    robot: RobotOpt = None,
) -> None:
    """Stability certificate of the periodic closed loop: its Floquet multipliers (noise off).
    Exit status 0 if the loop is stable (spectral radius < 1), 1 if not, 2 for bad input."""

    import time

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from .stability import stability

    r = _robot(robot)
    if rate is not None and not (np.isfinite(rate) and rate >= 0.0):
        raise typer.BadParameter(
            f"{rate:g} Hz: must be > 0, or 0 for continuous time", param_hint="--rate"
        )
    ctrl = _controller(controller, kp, kd, lam, model, r, ki=ki, adapt=adapt)
    typed = {
        "--rate": rate,
        "--encoder-counts": encoder_counts,
        "--velocity-estimator": velocity_estimator,
        "--velocity-cutoff": velocity_cutoff,
        "--sensor-delay": sensor_delay,
        "--angle-noise": angle_noise,
        "--delay": delay,
        "--torque-noise": torque_noise,
        "--plant": plant,
        "--drive": drive,
    }
    bar = Progress(
        TextColumn("stability"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("cycle runs"),
        console=err_console,
    )
    start, task = time.perf_counter(), None

    def progress(done: int, total: int) -> None:
        nonlocal task
        # A bar only for an analysis longer than a second.
        if task is None and time.perf_counter() - start > 1.0:
            bar.start()
            task = bar.add_task("stability", total=total)
        if task is not None:
            bar.update(task, completed=done, total=total)

    try:
        res = stability(
            r,
            _cycle(r, cpm, stroke, height, rotation),
            ctrl,
            progress=progress,
            strict=strict,
            plant=plant,
            drive=drive,
            **_drive_overrides(
                rate,
                encoder_counts,
                velocity_estimator,
                velocity_cutoff,
                sensor_delay,
                angle_noise,
                delay,
                torque_noise,
            ),
        )
    except SchoenfliesError as e:
        raise _in_flags(e, _SIMULATE_FLAGS, typed) from None
    finally:
        if task is not None:
            bar.stop()
    settle = res.settle_cycles(0.01)
    if as_json:
        _print_json(
            {
                "controller": type(ctrl).__name__,
                "gains": {k: float(v) for k, v in ctrl.gains().items()},  # type: ignore[attr-defined]
                "drive": drive,
                "stable": res.stable,
                "spectral_radius": res.spectral_radius,
                "settle_cycles_1pct": None if math.isinf(settle) else int(settle),
                "multiplier_moduli": [float(abs(m)) for m in res.multipliers],
                "cycle_duration_s": res.cycle_duration_s,
                "state_names": list(res.state_names),
                "noise_off": list(res.noise_off),
                "cycle_runs": res.cycle_runs,
                "wall_time_s": res.wall_time_s,
            }
        )
    else:
        table = Table(
            title=f"Floquet multipliers of {type(ctrl).__name__} on the {plant} plant, "
            f"{drive} drive"
        )
        table.add_column("#", justify="right")
        table.add_column("|mu| [per cycle]", justify="right")
        table.add_column("arg mu [deg]", justify="right")
        for i, m in enumerate(res.multipliers[:12]):
            table.add_row(str(i + 1), f"{abs(m):.5g}", f"{math.degrees(np.angle(m)):.1f}")
        console.print(table)
        console.print(res.summary())
        console.print(
            f"verdict: {'STABLE' if res.stable else 'UNSTABLE'} (spectral radius "
            f"{res.spectral_radius:.4g} per {res.cycle_duration_s:g} s cycle"
            + (f"; settles to 1 % in {settle:.0f} cycles)" if res.stable else ")")
        )
    if not res.stable:
        raise typer.Exit(1)


@app.command()
def optimize(
    objective: Annotated[str, typer.Option(help="iae (Eq. 26), ise, itae, max_pose_error")] = "iae",
    maxiter: Annotated[int, typer.Option(help="differential-evolution generations")] = 25,
    popsize: Annotated[int, typer.Option(help="population per free gain")] = 8,
    seed: Annotated[int, typer.Option(help="random seed")] = 0,
    workers: Annotated[int | None, typer.Option(help="threads (default: all cores)")] = None,
    cpm: Annotated[float, typer.Option(help="test cycles per minute")] = 120.0,
    cycles: Annotated[
        int,
        typer.Option(
            help="run this many cycles back to back and score the last (1: Eq. 26 over one "
            "cycle from rest, as the paper)"
        ),
    ] = 1,
    drive: Annotated[
        str,
        typer.Option(
            help="robot: the robot file's [drive] (encoder, velocity filter, delays, noise); "
            "ideal: exact sensing, no delay or noise (the paper's situation, as in reproduce)"
        ),
    ] = "robot",
    stroke: StrokeOpt = 305.0,
    height: HeightOpt = 25.0,
    rotation: RotationOpt = 0.0,
    as_json: JsonOpt = False,
    robot: RobotOpt = None,
) -> None:
    """Optimise kp, kd, lambda of computed torque on the test cycle (the paper's Eq. 26
    search; on the robot's drive, --drive ideal for the paper's ideal sensing)."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    from .optimize import optimize_gains

    if drive not in ("robot", "ideal"):
        raise typer.BadParameter(f"{drive!r}: expected robot or ideal", param_hint="--drive")
    r = _robot(robot)
    cycle = _cycle(r, cpm, stroke, height, rotation)
    with _LazyProgress(
        TextColumn("optimising"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} gen"),
        TextColumn("best {task.fields[best]}"),
        TimeElapsedColumn(),
        enabled=not as_json,
    ) as bar:
        task = bar.add_task("opt", total=maxiter, best="-")

        def cb(nsim: int, best: float) -> None:
            bar.update(task, advance=1, best=f"{best:.4g}")

        res = optimize_gains(
            r,
            cycle,
            objective=objective,
            maxiter=maxiter,
            popsize=popsize,
            seed=seed,
            workers=workers,
            callback=cb,
            cycles=cycles,
            drive=drive,
        )
        bar.update(task, completed=maxiter)  # the search may stop early on its tolerance
    scored = "one cycle from rest" if cycles == 1 else f"the last of {cycles} cycles"
    on_bound = res.on_bound()
    if as_json:
        _print_json(
            {
                "kp_per_s2": res.kp,
                "kd_per_s": res.kd,
                "lam_Nm": res.lam,
                "objective": objective,
                "objective_value": res.fun,
                "scored_on": scored,
                "drive": drive,
                "simulations": res.nsim,
                "diverged": res.ndiverged,
                "on_bound": on_bound,
                "bounds": {k: list(v) for k, v in res.bounds.items()},
                "wall_time_s": res.wall_time,
            }
        )
        return
    table = Table(title=f"optimal gains ({objective} over {scored}, {drive} drive)")
    for col in ("k_p [1/s^2]", "k_D [1/s]", "lambda [N m]", "objective", "simulations", "time [s]"):
        table.add_column(col, justify="right")
    table.add_row(
        f"{res.kp:.2f}",
        f"{res.kd:.2f}",
        f"{res.lam:.4f}",
        f"{res.fun:.6g}",
        str(res.nsim),
        f"{res.wall_time:.1f}",
    )
    console.print(table)
    for name, side in on_bound.items():
        bound = res.bounds[name][1 if side == "upper" else 0]
        console.print(
            f"note: the optimum {name} sits on its {side} bound {bound:g} (the search box, "
            "not the objective, stops it there)"
        )


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option(help="output directory")] = Path("out"),
    maxiter: Annotated[int, typer.Option(help="optimiser generations")] = 25,
    popsize: Annotated[int, typer.Option(help="optimiser population per gain")] = 8,
    seed: Annotated[int, typer.Option(help="random seed")] = 0,
    steady_cycles: Annotated[
        int, typer.Option(help="cycles run back to back for the periodic steady state (>= 6)")
    ] = 30,
    robot: RobotOpt = None,
) -> None:
    """The paper's pipeline: optimise the gains, simulate the test cycle with them and with
    the paper's, one cycle from rest and in the periodic steady state (also a steady-state
    optimum and computed torque with integral action), write figures (PNG, SVG), time series
    (CSV), summary.json and report.md."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    from .report import reproduce as run

    r = _robot(robot)
    with _LazyProgress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
    ) as bar:
        task = bar.add_task("optimising gains on one cycle (generations)", total=2 * maxiter)

        def cb(stage: str, nsim: int, best: float) -> None:
            if stage == "steady state":
                bar.update(task, description="periodic steady state")
            elif stage == "optimize steady state":
                bar.update(task, advance=1, description="optimising on the steady cycle")
            else:
                bar.update(task, advance=1)

        result = run(
            out,
            r,
            maxiter=maxiter,
            popsize=popsize,
            seed=seed,
            progress=cb,
            steady_cycles=steady_cycles,
            robot_file=robot,
        )
        bar.update(task, completed=2 * maxiter, description="figures and report written")
    s = result.summary
    table = Table(title="the paper beside ours (paper's gains / optimised gains)")
    table.add_column("quantity")
    table.add_column("paper", justify="right")
    table.add_column("paper's gains", justify="right")
    table.add_column("optimised", justify="right")
    pg, og, op = s["paper_gains"], s["optimized_gains"], s["optimization"]
    table.add_row(
        "k_p, k_D, lambda",
        "955, 1000, 0.5",
        "955, 1000, 0.5",
        f"{op['kp']:.1f}, {op['kd']:.1f}, {op['lam']:.3f}",
    )
    table.add_row(
        "peak torque [N m]",
        "~48 (joints 2, 4)",
        f"{max(pg['peak_tau_Nm']):.2f}",
        f"{max(og['peak_tau_Nm']):.2f}",
    )

    def largest(m: dict[str, Any]) -> str:
        e = np.asarray(m["position_error_at_peak_mm"])
        j = int(np.argmax(np.abs(e)))
        return f"{e[j]:+.4f} ({'xyz'[j]})"

    table.add_row(
        "largest position error [mm] (axis)",
        "-0.491 (z)",
        largest(pg),
        largest(og),
    )
    table.add_row(
        "peak orientation error [deg]",
        "0.8",
        f"{pg['peak_orientation_error_deg']:.4f}",
        f"{og['peak_orientation_error_deg']:.4f}",
    )
    console.print(table)
    ss = s["steady_state"]
    n = ss["max_cycles"]
    steady = Table(title=f"one cycle from rest vs cycle {n} of {n} back to back")
    for col in ("controller", "cycle 1 orientation [deg]", f"cycle {n} orientation [deg]"):
        steady.add_column(col, justify="left" if col == "controller" else "right")
    for name, run_ in ss["runs"].items():
        steady.add_row(
            name,
            f"{run_['single_cycle']['peak_orientation_error_deg']:.3f}",
            f"{run_['last_cycle']['peak_orientation_error_deg']:.3f}",
        )
    console.print(steady)
    if result.replaced:
        err_console.print(
            f"replaced {len(result.replaced)} file(s) of an earlier run in {out}/",
            highlight=False,
            markup=False,
        )
    console.print(
        f"wrote {len(result.files)} files to {out}/ (report.md, summary.json, figures, CSV)"
    )


# ---- MuJoCo (issue #7): export-mjcf, animate -------------------------------------------------
@app.command("export-mjcf")
def export_mjcf(
    out: Annotated[Path | None, typer.Argument(help="MJCF file to write (default: stdout)")] = None,
    x: Annotated[float, typer.Option(help="assembly pose x [mm]")] = 0.0,
    y: Annotated[float, typer.Option(help="assembly pose y [mm]")] = 0.0,
    z: Annotated[float | None, typer.Option(help="assembly z [mm] (default: home)")] = None,
    phi: Annotated[float, typer.Option(help="assembly end-effector angle [deg]")] = 0.0,
    friction: Annotated[
        bool, typer.Option(help="write the viscous joint friction as hinge damping")
    ] = True,
    robot: RobotOpt = None,
) -> None:
    """Write the robot as a MuJoCo MJCF model, assembled at a pose (docs/mujoco.md)."""
    r = _robot(robot)
    try:
        xml = r.to_mjcf(_pose_si(x, y, z, phi, r), friction=friction)
    except UnreachablePoseError as e:
        raise _user_units(
            e, f"assembly pose {_pose_text(x, y, z, phi, r)} is unreachable for limb {e.limb}"
        ) from None
    if out is None:
        sys.stdout.write(xml)
    else:
        replaced = _files.write_text(out, xml)
        err_console.print(
            f"{'replaced' if replaced else 'wrote'} {out} (MJCF, assembled at "
            f"{_fmt_pose(_pose_si(x, y, z, phi, r))})"
        )


@app.command()
def animate(
    out: Annotated[Path, typer.Argument(help="output .gif, .mp4 (needs ffmpeg) or .png (a frame)")],
    renderer: Annotated[
        str, typer.Option(help="auto (MuJoCo if it renders here), mujoco or matplotlib")
    ] = "auto",
    fps: Annotated[float, typer.Option(help="frames per second [1/s]")] = 25.0,
    duration: Annotated[
        float | None, typer.Option(help="render only the first DURATION [s]")
    ] = None,
    stroke: StrokeOpt = 305.0,
    height: HeightOpt = 25.0,
    rotation: RotationOpt = 0.0,
    robot: RobotOpt = None,
) -> None:
    """Render the robot running the pick-and-place test cycle, desired path drawn."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    from .animate import animate as run

    r = _robot(robot)
    _files.check_target(out)
    with _LazyProgress(
        TextColumn("rendering"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} frames"),
        TimeElapsedColumn(),
    ) as bar:
        task = bar.add_task("frames", total=None)

        def frame(k: int, n: int) -> None:
            bar.update(task, completed=k, total=n)

        path, used = run(
            r,
            out,
            _cycle(r, 120.0, stroke, height, rotation),
            renderer=renderer,
            fps=fps,
            duration=duration,
            progress=frame,
        )
    console.print(f"wrote {path} ({used} renderer)")


# ---- end of the MuJoCo block --------------------------------------------------------------

# ---- identification (issue #12): identify, excite -------------------------------------------


@app.command()
def identify(
    log: Annotated[Path, typer.Argument(help="log: .csv (docs/identification.md) or .mcap")],
    out: Annotated[Path, typer.Option(help="output directory")] = Path("identified"),
    cutoff: Annotated[
        float, typer.Option(help="position filter cut-off [Hz]; torques at half of it")
    ] = 40.0,
    limbs: Annotated[str, typer.Option(help="shared (robot file) or separate")] = "shared",
    known: Annotated[
        list[str] | None, typer.Option(help="parameter held at the robot file's value")
    ] = None,
    topic: Annotated[str | None, typer.Option(help="MCAP JointState topic")] = None,
    predict: Annotated[
        Path | None, typer.Option(help="a second log to predict (cross-validation)")
    ] = None,
    predict_cutoff: Annotated[
        float, typer.Option(help="position filter cut-off for --predict [Hz]")
    ] = 60.0,
    hold_unexcited: Annotated[
        bool, typer.Option(help="hold unexcited parameters at the robot file's values")
    ] = False,
    held_torque: Annotated[
        bool | None,
        typer.Option(
            "--held-torque/--measured-torque",
            help="the log's torques are commands held over each period / measured torques "
            "(default: measured for CSV, the file's metadata for MCAP)",
        ),
    ] = None,
    write_robot: Annotated[
        Path | None,
        typer.Option(
            help="also write the updated robot file here (the robot file with the identified "
            "values, every other key as it was; read by --robot / sf.Robot.from_toml)"
        ),
    ] = None,
    robot: RobotOpt = None,
) -> None:
    """Identify the robot's dynamic parameters from a log: writes the identified robot file,
    the parameter table with standard deviations, torque figures and the payoff of computed
    torque with the identified model (report.md). A log of the robot's normal cycle keeps the
    model current: with --hold-unexcited what it does not excite keeps the robot file's
    values, and the summary says which and why."""
    import warnings

    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    from .errors import ParameterError, UnidentifiableWarning
    from .identify import identify as run
    from .identify.payoff import payoff
    from .identify.report import write_report

    r = _robot(robot)
    if write_robot is not None:
        # Checked before the work: a link, a directory or a missing directory is refused now.
        if limbs != "shared":
            raise ParameterError(
                f"--write-robot with --limbs {limbs}: per-limb estimates have no robot file "
                "(the robot file has one arm and one distal link for all limbs)",
                key="write_robot",
            )
        _files.check_target(write_robot)
        if not write_robot.parent.is_dir():
            raise ParameterError(
                f"--write-robot {write_robot}: the directory {write_robot.parent} does not exist",
                key="write_robot",
                value=str(write_robot),
            )
    stages = ["reading the log", "filtering", "regressor", "identifiability", "least squares"]
    extra = ["prediction"] * (predict is not None) + ["payoff", "report"]
    with _LazyProgress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn()) as bar:
        task = bar.add_task("identification", total=len(stages) + len(extra))
        done = [0]

        def step(stage: str) -> None:
            # No bar until the options are checked and the log is read: a bad option or an
            # unusable log is refused in one line, with nothing drawn.
            done[0] += 1
            if stage != "reading the log":
                bar.update(task, completed=done[0] - 1, description=stage)

        kw: dict[str, object] = {"topic": topic} if topic is not None else {}
        if held_torque is not None:
            kw["hold"] = held_torque
        with warnings.catch_warnings():
            # --hold-unexcited: what the log does not identify is in the summary, with why.
            warnings.simplefilter("ignore", UnidentifiableWarning)
            res = run(
                r,
                log,
                cutoff=cutoff,
                limbs=limbs,
                known=tuple(known) if known else ("carrier_mass",),
                unexcited="prior" if hold_unexcited else "error",
                progress=step,
                **kw,
            )
        pred = None
        if predict is not None:
            step("prediction")
            pred = res.predict(predict, cutoff=predict_cutoff)
        step("payoff")
        table = None
        if limbs == "shared":
            # The identified robot is the best estimate of the real machine: its plant.
            table = payoff(res.robot, {"robot file (nominal)": r, "identified": res.robot})
        step("report")
        files = write_report(res, out, prediction=pred, payoff=table)
        if write_robot is not None:
            verb = "replaced" if write_robot.exists() else "wrote"
            _files.write_text(write_robot, res.robot.to_toml())  # atomic, never through a link
    _print_plain(res.summary())
    if pred is not None:
        console.print(
            f"prediction on {pred.source}: RMS residual [N m] "
            + ", ".join(f"{v:.4g}" for v in pred.rms)
        )
    if table is not None:
        _print_plain(str(table))
    console.print(f"wrote {len(files)} files to {out}/ (robot.toml, report.md, figures)")
    if write_robot is not None:
        console.print(
            f"{verb} {write_robot}: the robot file with the identified values "
            f"({len(res.identifiable)} of {len(res.base.base)} base parameters from this log)"
        )


@app.command()
def excite(
    out: Annotated[Path, typer.Option(help="trajectory CSV to write")] = Path("excitation.csv"),
    duration: Annotated[float, typer.Option(help="length [s], a whole number of periods")] = 10.0,
    period: Annotated[float, typer.Option(help="period of the Fourier series [s]")] = 1.0,
    harmonics: Annotated[int, typer.Option(help="number of harmonics")] = 6,
    maxiter: Annotated[int, typer.Option(help="optimiser iterations")] = 80,
    seed: Annotated[int, typer.Option(help="seed of the random start")] = 0,
    log: Annotated[
        Path | None,
        typer.Option(help="also simulate it on the rigid plant and write the log (.csv or .mcap)"),
    ] = None,
    robot: RobotOpt = None,
) -> None:
    """An optimal exciting trajectory (finite Fourier series, rest to rest) inside the usable
    workspace, within joint and torque limits, minimising the base regressor's condition
    number; written as a trajectory CSV."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    from .identify import excitation_trajectory

    r = _robot(robot)
    for target in (out, log):  # checked before the optimisation, not after
        if target is not None:
            _files.check_target(target)
    with _LazyProgress(
        TextColumn("optimising the excitation (SLSQP)"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} iterations (at most)"),
        TimeElapsedColumn(),
    ) as bar:
        task = bar.add_task("excitation", total=maxiter)
        traj = excitation_trajectory(
            r,
            duration,
            period=period,
            harmonics=harmonics,
            maxiter=maxiter,
            seed=seed,
            progress=lambda k, n: bar.update(task, completed=k),
        )
        bar.update(task, completed=maxiter)  # SLSQP may converge in fewer iterations
    verb = "replaced" if out.exists() else "wrote"
    traj.to_csv(out)
    m = traj.meta
    console.print(
        f"{verb} {out}: {duration:g} s, period {period:g} s, {harmonics} harmonics; condition "
        f"number of the scaled base regressor {m['condition_number']:.4g} "
        f"({m['optimiser']['message']})"
    )
    if log is not None:
        from .control import ComputedTorque
        from .simulation import simulate as sim

        # Continuous-time control: each torque sample is the torque at its instant, as a
        # torque sensor records it (a CSV log's default reading).
        res = sim(
            r,
            traj,
            ComputedTorque(model="rigid", friction="params"),
            control_rate=None,
            sample_rate=1000.0,
            substeps=4,
        )
        verb = "replaced" if log.exists() else "wrote"
        if log.suffix.lower() == ".mcap":
            res.to_mcap(log)
        else:
            res.to_csv(log)
        console.print(f"{verb} the simulated log {log} ({duration:g} s at 1000 Hz)")


# ---- end of the identification block ----------------------------------------------------------


# ---- max-rate block (issue 13): time-optimal cycle rate and motor sizing -------------------


@app.command("max-rate")
def max_rate_cmd(
    payload: Annotated[
        list[float] | None,
        typer.Option(help="payload [kg]; repeat for several (default 0, 0.5, ..., 3)"),
    ] = None,
    torque: Annotated[
        float | None, typer.Option(help="motor peak torque [N m] (default limits.torque_max)")
    ] = None,
    speed: Annotated[
        float | None, typer.Option(help="motor speed limit [rpm] (default none)")
    ] = None,
    margin: Annotated[
        float, typer.Option(help="share of the torque the timing may use, in (0, 1]")
    ] = 0.9,
    verify: Annotated[
        bool, typer.Option(help="verify each rate in closed loop (computed torque, rigid plant)")
    ] = True,
    pick_and_place: Annotated[
        bool,
        typer.Option(
            "--pick-and-place",
            help="the payload is picked and placed each cycle (carried on the out-stroke only) "
            "in the closed-loop checks; the timings carry it all cycle (conservative)",
        ),
    ] = False,
    out: Annotated[
        Path | None, typer.Option(help="write max_rate.json and the figures (PNG) here")
    ] = None,
    robot: RobotOpt = None,
) -> None:
    """Fastest 25/305/25 mm cycle per payload: time-optimal vs standard motion laws (cpm)."""

    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    from .maxrate import max_rate_curve

    r = _robot(robot)
    loads = list(payload) if payload else [0.5 * k for k in range(7)]
    # The options in the words and units typed (the Python API names torque_limits[0] and
    # speeds in rad/s).
    for flag, value, unit in (("--torque", torque, "N m"), ("--speed", speed, "rpm")):
        if value is not None and not (math.isfinite(value) and value > 0.0):
            raise typer.BadParameter(f"{value:g} {unit}: must be finite and > 0", param_hint=flag)
    if not (math.isfinite(margin) and 0.0 < margin <= 1.0):
        raise typer.BadParameter(
            f"{margin:g}: the share of the torque the timing may use must be in (0, 1]",
            param_hint="--margin",
        )
    for p in loads:
        if not (math.isfinite(p) and p >= 0.0):
            raise typer.BadParameter(f"{p:g} kg: must be finite and >= 0", param_hint="--payload")
    limits = None if torque is None else [torque] * 4
    speeds = None if speed is None else [speed * 2.0 * np.pi / 60.0] * 4
    with _LazyProgress(  # drawn from the first finished payload: options are checked first
        TextColumn("max rate"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} payloads"),
        TimeElapsedColumn(),
    ) as bar:
        task = bar.add_task("rate", total=len(loads))
        try:
            curve = max_rate_curve(
                r,
                loads,
                torque_limits=limits,
                speed_limits=speeds,
                margin=margin,
                verify_closed_loop=verify,
                pick_and_place=pick_and_place,
                progress=lambda k, n: bar.update(task, completed=k),
            )
        except SchoenfliesError as e:
            # Said of the flag, with the value and unit typed (the API names torque_limits,
            # speeds in rad/s, the robot file's inertia.payload).
            flags = {
                "speed_limits": ("--speed", speed, "rpm"),
                "torque_limits": ("--torque", torque, "N m"),
                "inertia.payload": ("--payload", e.value, "kg"),
                "payloads": ("--payload", e.value, "kg"),
            }
            if e.key not in flags or flags[e.key][1] is None:
                raise
            flag, typed, unit = flags[e.key]
            why = str(e)
            if why.startswith(f"{e.key} ") or why.startswith(f"parameter `{e.key}`"):
                why = why.split(": ", 1)[-1]
            why = why.replace(f"check {e.key}", f"check {flag}")
            if flag == "--speed":
                why = why.replace("make it smaller", "a higher --speed shortens it")
            raise typer.BadParameter(f"{typed:g} {unit}: {why}", param_hint=flag) from None
    table = Table(title=f"maximum cycle rate, 25/305/25 mm cycle, {100 * margin:.0f} % of torque")
    cols = ["payload [kg]", "time-optimal [cpm]", "standard [cpm]", "law", "gain [%]", "joint"]
    if verify:
        cols += ["sat. TO/std [samples]", "peak error TO/std [mm]"]
    for col in cols:
        table.add_column(col, justify="right")
    for res in curve:
        row = [
            f"{res.payload:g}",
            f"{res.cpm_time_optimal:.1f}",
            f"{res.cpm_standard:.1f}",
            res.standard_law,
            f"{100 * res.gain:.1f}",
            str(res.sizing_time_optimal.limiting_joint),
        ]
        vo, vs = res.verification_time_optimal, res.verification_standard
        if vo is not None and vs is not None:
            row.append(f"{int(np.sum(vo.saturation))}/{int(np.sum(vs.saturation))}")
            eo = float(np.max(vo.peak_position_error_mm))
            es = float(np.max(vs.peak_position_error_mm))
            row.append(f"{eo:.3f}/{es:.3f}")
        table.add_row(*row)
    console.print(table)
    if out is not None:
        from .maxrate import plot_max_rate

        d = _files.OutputDir(out)
        d.text("max_rate.json", json.dumps([res.summary() for res in curve], indent=2) + "\n")
        figs = plot_max_rate(curve)
        for name, fig in figs.items():
            d.figure(f"{name}.png", fig, dpi=120)
        _replaced(d)
        console.print(f"wrote max_rate.json and {', '.join(f'{n}.png' for n in figs)} to {out}")


# ---- end of the max-rate block --------------------------------------------------------------


@app.command()
def tune(
    out: Annotated[Path, typer.Option(help="output directory (controller.toml, tuning.json)")],
    law: Annotated[
        str,
        typer.Option(help=", ".join(law["name"] for law in _CLI_LAWS.values())),
    ] = "computed_torque",
    payload: Annotated[
        list[float] | None,
        typer.Option(help="plant payload [kg]; repeat for several (default 0, half, nominal)"),
    ] = None,
    noise_seed: Annotated[
        list[int] | None, typer.Option(help="noise seed; repeat for several (default 0 and 1)")
    ] = None,
    drive: Annotated[str, typer.Option(help="robot (the robot's drive) or ideal")] = "robot",
    max_spectral_radius: Annotated[
        float, typer.Option(help="largest Floquet multiplier modulus accepted, in (0, 1]")
    ] = 0.9,
    torque_reserve: Annotated[
        float, typer.Option(help="share of torque_max the steady-state peak leaves free")
    ] = 0.1,
    rms_feedback_budget: Annotated[
        float | None, typer.Option(help="largest RMS feedback torque [N m] (default none)")
    ] = None,
    maxiter: Annotated[int, typer.Option(help="differential-evolution generations")] = 8,
    popsize: Annotated[int, typer.Option(help="population per tuned variable")] = 4,
    seed: Annotated[int, typer.Option(help="seed of the search")] = 0,
    cpm: Annotated[float, typer.Option(help="test cycles per minute")] = 120.0,
    stroke: StrokeOpt = 305.0,
    height: HeightOpt = 25.0,
    rotation: RotationOpt = 0.0,
    as_json: JsonOpt = False,
    robot: RobotOpt = None,
) -> None:
    """Tune a control law for the periodic steady state on the robot's drive; write
    controller.toml (read by sf.Controller.from_toml and the C ABI's sf_controller_new)."""
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    from .tuning import tune as tune_fn

    r = _robot(robot)
    cycle = _cycle(r, cpm, stroke, height, rotation)
    d = _files.OutputDir(out)
    d.preflight(["controller.toml", "tuning.json", "tuning.csv"])
    bar = Progress(
        TextColumn("tuning"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} steps"),
        TimeElapsedColumn(),
        console=err_console,
        transient=True,
    )
    task = bar.add_task("tune", total=1)
    started = [False]

    def progress(k: int, n: int) -> None:
        if not started[0]:
            bar.start()
            started[0] = True
        bar.update(task, completed=k, total=n)

    try:
        res = tune_fn(
            r,
            cycle,
            law,
            payloads=payload,
            seeds=tuple(noise_seed) if noise_seed else (0, 1),
            drive=drive,
            max_spectral_radius=max_spectral_radius,
            torque_reserve=torque_reserve,
            rms_feedback_budget=rms_feedback_budget,
            maxiter=maxiter,
            popsize=popsize,
            seed=seed,
            progress=progress,
        )
    finally:
        if started[0]:
            bar.stop()
    d.text("controller.toml", res.to_toml())
    doc = res.as_dict()
    d.text("tuning.json", json.dumps(doc, indent=2, default=float) + "\n")
    cols = list(res.rows[0])
    lines = [",".join(cols)] + [",".join(f"{row[c]!r}" for c in cols) for row in res.rows]
    d.text("tuning.csv", "\n".join(lines) + "\n")
    _replaced(d)
    if as_json:
        _print_json(doc)
        return
    console.print(res.summary(), highlight=False)
    table = Table(title="steady-state cycle per payload and seed")
    heads = {
        "payload_kg": "payload [kg]",
        "seed": "seed",
        "peak_position_error_mm": "peak pos. [mm]",
        "rms_position_error_mm": "RMS pos. [mm]",
        "peak_orientation_error_deg": "peak orient. [deg]",
        "peak_tau_Nm": "peak tau [N m]",
        "rms_tau_Nm": "RMS tau [N m]",
        "rms_feedback_tau_Nm": "RMS feedback [N m]",
        "saturated_samples": "saturated",
        "spectral_radius": "spectral radius",
    }
    for c in heads.values():
        table.add_column(c, justify="right")
    for row in res.rows:
        table.add_row(*(str(row[k]) if isinstance(row[k], int) else f"{row[k]:.4g}" for k in heads))
    console.print(table)
    console.print(f"wrote controller.toml, tuning.json and tuning.csv to {out}")


# ---- scale block (issue 14): sweeps on Dask, design optimisation -------------------------------


def _progress_bar(label: str, unit: str) -> object:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    # Drawn from the first progress report: the spec and options are checked before.
    return _LazyProgress(
        TextColumn(label),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(unit),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )


@app.command("sweep")
def sweep_cmd(
    spec: Annotated[Path, typer.Argument(help="sweep spec TOML file (docs/sweep.md)")],
    out: Annotated[Path, typer.Option(help="write results.parquet, spec.json, spec.toml here")],
    scheduler: Annotated[
        str | None,
        typer.Option(help="Dask scheduler address, e.g. tcp://host:8786 (default: local threads)"),
    ] = None,
    chunk_size: Annotated[
        int | None,
        typer.Option(help="runs per chunk (one native batch; default: see docs/sweep.md)"),
    ] = None,
    workers: Annotated[
        int | None, typer.Option(help="local threads (default: all cores; not with --scheduler)")
    ] = None,
    timeout: Annotated[
        float, typer.Option(help="seconds to reach the scheduler and find a worker")
    ] = 10.0,
    robot: Annotated[
        Path | None,
        typer.Option(
            "--robot", "-r", help="Robot TOML file (default: the spec's robot, else the prototype)"
        ),
    ] = None,
) -> None:
    """Run a parameter sweep (cartesian product of the spec's values) locally or on Dask."""
    from .sweep import count_runs, load_spec, normalize_spec

    s = load_spec(spec, robot=None if robot is None else Robot.from_toml(robot))
    n = count_runs(normalize_spec(s.spec, s.controller))
    d = _files.OutputDir(out)
    d.preflight(["results.parquet", "spec.json", "spec.toml"])  # before the runs, not after
    spec_bytes = spec.read_bytes()
    where = f"Dask scheduler {scheduler}" if scheduler else "local threads"
    console.print(f"{n} runs on {where}")
    with _progress_bar("sweep", "runs") as bar:  # type: ignore[attr-defined]
        task = bar.add_task("sweep", total=n)
        res = s.run(
            scheduler,
            chunk_size=chunk_size,
            workers=workers,
            timeout=timeout,
            progress=lambda done, total: bar.update(task, completed=done),
        )
    res._save(d)
    path = out / "results.parquet"
    d.bytes("spec.toml", spec_bytes)
    _replaced(d)
    t = res.table
    ok = t[t["status"] == "ok"]
    table = Table(
        title=f"sweep of {n} runs ({res.meta['engine']}, {res.meta['wall_time_s']:.1f} s)"
    )
    for col in ("runs ok", "failed", "peak |tau| min..max [N m]", "IAE min..max [rad s]"):
        table.add_column(col, justify="right")
    if len(ok):
        tau = f"{ok['max_peak_tau_Nm'].min():.3f}..{ok['max_peak_tau_Nm'].max():.3f}"
        iae = f"{ok['iae_rad_s'].min():.4g}..{ok['iae_rad_s'].max():.4g}"
    else:
        tau = iae = "-"
    table.add_row(str(len(ok)), str(len(t) - len(ok)), tau, iae)
    console.print(table)
    failed = t[t["status"] != "ok"]
    for _, row in failed.head(5).iterrows():
        console.print(f"run {row['run']}: {row['status']}: {row['error']}")
    if len(failed) > 5:
        console.print(f"... and {len(failed) - 5} more failed runs (see the status column)")
    console.print(f"wrote {path}, {out / 'spec.json'} and {out / 'spec.toml'}")


@app.command("design")
def design_cmd(
    out: Annotated[
        Path, typer.Option(help="write best_robot.toml, designs.parquet, front.csv/png")
    ],
    task: Annotated[
        Path | None, typer.Option(help="task TOML: [task] and [bounds] (docs/design.md)")
    ] = None,
    cpm: Annotated[
        float | None, typer.Option(help="test cycles per minute (overrides task)")
    ] = None,
    payload: Annotated[float | None, typer.Option(help="payload [kg] (overrides task)")] = None,
    objective: Annotated[
        str, typer.Option(help="peak_torque, rms_torque or max_rate")
    ] = "peak_torque",
    maxiter: Annotated[int, typer.Option(help="differential-evolution generations")] = 15,
    popsize: Annotated[int, typer.Option(help="population per free design variable")] = 8,
    seed: Annotated[int, typer.Option(help="random seed")] = 0,
    scheduler: Annotated[
        str | None,
        typer.Option(help="Dask scheduler address, e.g. tcp://host:8786 (default: local threads)"),
    ] = None,
    robot: RobotOpt = None,
) -> None:
    """Dimensional synthesis: arm, link, base and platform sizes and the lead that minimise
    the cycle's joint torque with the task's workspace box usable; Pareto front plotted."""
    import dataclasses

    import matplotlib

    matplotlib.use("Agg")
    from .design import (
        DESIGN_FILES,
        DESIGN_VARIABLES,
        OBJECTIVES,
        DesignTask,
        _write_design,
        load_task,
        optimize_design,
    )
    from .sweep import _pandas

    if objective not in OBJECTIVES:  # before the extras, the task file, anything else
        raise typer.BadParameter(
            f"{objective!r}: expected one of {', '.join(OBJECTIVES)}", param_hint="--objective"
        )
    _pandas("schoenflies design")
    t, bounds = load_task(task) if task is not None else (DesignTask(), {})
    d = _files.OutputDir(out)
    d.preflight(DESIGN_FILES)  # before the search, not after
    if cpm is not None:
        t = dataclasses.replace(t, cpm=cpm)
    if payload is not None:
        t = dataclasses.replace(t, payload=payload)
    with _progress_bar("design", "generations") as bar:  # type: ignore[attr-defined]
        job = bar.add_task("design", total=maxiter)
        res = optimize_design(
            t,
            robot=None if robot is None else _robot(robot),
            bounds=bounds,
            objective=objective,
            client=scheduler,
            seed=seed,
            maxiter=maxiter,
            popsize=popsize,
            progress=lambda g, n: bar.update(job, completed=g),
        )
        bar.update(job, completed=maxiter)  # the search may stop early on its tolerance
    paths = _write_design(res, d).written
    _replaced(d)
    if not res.success:
        from .errors import ParameterError

        raise ParameterError(res.message + f"; the designs tried are in {out}", key="bounds")
    console.print(f"{res.nsim} simulations in {res.wall_time:.1f} s")
    table = Table(title=f"chosen design ({objective})")
    table.add_column("variable")
    table.add_column("value", justify="right")
    table.add_column("bounds", justify="right")
    for k, v in res.values.items():
        lo, hi = res.bounds[k]
        unit = "mm/rev" if DESIGN_VARIABLES[k][0] == "m/rev" else "mm"
        table.add_row(f"{k} [{unit}]", f"{v * 1e3:.1f}", f"{lo * 1e3:.1f}..{hi * 1e3:.1f}")
    console.print(table)
    best = res.designs[res.designs["chosen"]].iloc[0]
    console.print(
        f"peak |tau| {best['max_peak_tau_Nm']:.2f} N m, RMS {best['max_rms_tau_Nm']:.2f} N m, "
        f"usable workspace {best['workspace_volume_m3'] * 1e3:.1f} L "
        f"(task box {res.task.volume * 1e3:.1f} L); Pareto front: {len(res.front)} designs"
    )
    b = res.base
    if b.get("feasible") and b.get("status") == "ok":
        console.print(
            f"base robot: peak |tau| {b['max_peak_tau_Nm']:.2f} N m, RMS "
            f"{b['max_rms_tau_Nm']:.2f} N m, usable workspace "
            f"{b['workspace_volume_m3'] * 1e3:.1f} L"
        )
    else:
        console.print(f"base robot: infeasible for the task ({b.get('status')})")
    console.print("wrote " + ", ".join(str(p) for p in paths))


# ---- end of the scale block -----------------------------------------------------------------


def main() -> None:
    """Entry point: every user error (a usage error, a schoenflies error, an OS error, a
    file that is not text) is one line on stderr and exit status 2, never a traceback."""

    def fail(message: str) -> None:
        err_console.print(f"error: {message}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(2)

    try:
        rv = app(standalone_mode=False, prog_name="schoenflies")
    except UsageError as e:
        ctx = e.ctx
        where = f" (see: {ctx.command_path} --help)" if ctx is not None else ""
        fail(f"{e.format_message()}{where}")
    except ClickException as e:
        fail(e.format_message())
    except typer.Abort:
        err_console.print("aborted")
        sys.exit(130)
    except SchoenfliesError as e:
        fail(str(e))
    except UnicodeDecodeError as e:
        fail(f"a file is not UTF-8 text ({e.reason} at byte {e.start})")
    except OSError as e:
        fail(str(e))
    sys.exit(rv if isinstance(rv, int) else 0)


if __name__ == "__main__":
    main()
