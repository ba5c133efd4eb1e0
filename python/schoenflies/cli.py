"""The ``schoenflies`` command line (typer + rich).

Humans read mm and degrees: every command takes and prints those, and says so. User errors
(bad TOML, unreachable poses, bad options) print one line and exit with status 2.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from .errors import SchoenfliesError
from .robot import Robot

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Kinematics, dynamics and control of four-limb Schoenflies-motion robots.",
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)

RobotOpt = Annotated[
    Path | None,
    typer.Option("--robot", "-r", help="Robot TOML file (default: the prototype of the paper)."),
]


def _robot(path: Path | None) -> Robot:
    return Robot.prototype() if path is None else Robot.from_toml(path)


def _pose_si(x: float, y: float, z: float | None, phi: float, robot: Robot) -> np.ndarray:
    zz = robot.home[2] if z is None else z * 1e-3
    return np.array([x * 1e-3, y * 1e-3, zz, np.radians(phi)])


def _fmt_pose(p: np.ndarray) -> str:
    return (
        f"x = {p[0] * 1e3:.3f} mm, y = {p[1] * 1e3:.3f} mm, z = {p[2] * 1e3:.3f} mm, "
        f"phi = {np.degrees(p[3]):.3f} deg"
    )


@app.command()
def ik(
    x: Annotated[float, typer.Option(help="x [mm]")] = 0.0,
    y: Annotated[float, typer.Option(help="y [mm]")] = 0.0,
    z: Annotated[float | None, typer.Option(help="z [mm] (default: home height)")] = None,
    phi: Annotated[float, typer.Option(help="end-effector angle phi [deg]")] = 0.0,
    mode: Annotated[str | None, typer.Option(help="working mode, e.g. -+-+")] = None,
    all_modes: Annotated[bool, typer.Option("--all-modes", help="solve in all 16 modes")] = False,
    robot: RobotOpt = None,
) -> None:
    """Inverse geometry: joint angles [deg] of a pose given in mm and deg."""
    r = _robot(robot)
    pose = _pose_si(x, y, z, phi, r)
    console.print(f"pose: {_fmt_pose(pose)}")
    from .robot import ALL_MODES

    modes = list(ALL_MODES) if all_modes else [mode or r.working_mode]
    table = Table(title="inverse geometry")
    table.add_column("mode")
    for i in range(4):
        table.add_column(f"theta_{i + 1} [deg]", justify="right")
    table.add_column("cond(J) [-]", justify="right")
    table.add_column("arms")
    for m in modes:
        try:
            theta = r.inverse_kinematics(pose, mode=m)
        except SchoenfliesError as e:
            if not all_modes:
                raise
            table.add_row(m, *["-"] * 4, "-", f"unreachable (limb {e.limb})")
            continue
        meas = r.singularity_measures(pose, mode=m)
        desc = r.describe_mode(pose, mode=m)
        arms = "CROSSING" if desc.crossing else ("COLLISION" if desc.collision else "clear")
        table.add_row(
            m + (" (robot)" if m == r.working_mode else ""),
            *[f"{np.degrees(t):.4f}" for t in theta],
            f"{float(meas['j_condition']):.2f}",
            arms,
        )
    console.print(table)


@app.command()
def fk(
    theta: Annotated[list[float], typer.Argument(help="four joint angles [deg]")],
    robot: RobotOpt = None,
) -> None:
    """Forward geometry: the pose (mm, deg) of four joint angles [deg].

    Put `--` before negative angles: `schoenflies fk -- 101.7 78.3 -78.3 -101.7`."""
    if len(theta) != 4:
        raise typer.BadParameter(f"need 4 joint angles, got {len(theta)}")
    r = _robot(robot)
    pose = r.forward_kinematics(np.radians(theta))
    console.print(f"pose: {_fmt_pose(pose)}  (working mode {r.working_mode})")


params_app = typer.Typer(help="Show or validate a robot description.", no_args_is_help=True)
app.add_typer(params_app, name="params")


@params_app.command("show")
def params_show(robot: RobotOpt = None) -> None:
    """Print the robot description as TOML (SI units, documented keys)."""
    console.print(_robot(robot).to_toml(), highlight=False, markup=False)


@params_app.command("validate")
def params_validate(file: Annotated[Path, typer.Argument(help="robot TOML file")]) -> None:
    """Check a robot file: structure, values, assembly."""
    r = Robot.from_toml(file)
    console.print(f"{file}: valid; home pose {_fmt_pose(r.home)}, working mode {r.working_mode}")


@app.command()
def workspace(
    phi: Annotated[float, typer.Option(help="end-effector angle [deg]")] = 0.0,
    resolution: Annotated[float, typer.Option(help="grid step [mm]")] = 10.0,
    out: Annotated[Path | None, typer.Option(help="write the map as PNG/SVG here")] = None,
    robot: RobotOpt = None,
) -> None:
    """Workspace map: usable area per height, optionally a figure."""
    r = _robot(robot)
    w = r.workspace(phi=np.radians(phi), resolution=resolution * 1e-3)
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
        out.mkdir(parents=True, exist_ok=True)
        fig = w.plot()
        for ext in ("png", "svg"):
            fig.savefig(out / f"workspace.{ext}", dpi=150)
        console.print(f"wrote {out / 'workspace.png'} and .svg")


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
    xml = r.to_mjcf(_pose_si(x, y, z, phi, r), friction=friction)
    if out is None:
        sys.stdout.write(xml)
    else:
        out.write_text(xml, encoding="utf-8")
        err_console.print(
            f"wrote {out} (MJCF, assembled at {_fmt_pose(_pose_si(x, y, z, phi, r))})"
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
    robot: RobotOpt = None,
) -> None:
    """Render the robot running the pick-and-place test cycle, desired path drawn."""
    from .animate import animate as run

    r = _robot(robot)
    path, used = run(r, out, renderer=renderer, fps=fps, duration=duration)
    console.print(f"wrote {path} ({used} renderer)")


# ---- end of the MuJoCo block --------------------------------------------------------------


def main() -> None:
    """Entry point: typer reports usage errors itself (exit 2); schoenflies errors and OS
    errors become one line on stderr and exit status 2, never a traceback."""
    try:
        app()
    except SchoenfliesError as e:
        err_console.print(f"error: {e}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(2)
    except OSError as e:
        err_console.print(f"error: {e}", highlight=False, markup=False, soft_wrap=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
