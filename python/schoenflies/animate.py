"""Pictures of the robot running a trajectory: a GIF (Pillow) or MP4 (ffmpeg) animation.

Two renderers:

- ``"matplotlib"`` (works anywhere matplotlib does): a 3-D line drawing in mm of the base,
  the actuated axes, the arms, both rods of every parallelogram, the two sub-platforms, the
  end effector, the desired path and the path traced so far;
- ``"mujoco"``: MuJoCo's offscreen renderer on the MJCF of :mod:`schoenflies.mujoco` (needs
  the ``mujoco`` extra and an OpenGL context, e.g. ``MUJOCO_GL=egl`` on a headless machine),
  with the desired path drawn as markers.

``"auto"`` tries MuJoCo and falls back to matplotlib. The motion is the trajectory's poses
assembled by the core's kinematics (``loop_geometry``), i.e. the desired motion.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import _checks
from ._files import check_target, write_figure, write_file, write_via_path
from .errors import ParameterError

if TYPE_CHECKING:
    from .robot import Robot
    from .trajectory import CartesianTrajectory

__all__ = ["animate", "draw_frame"]

FloatArray = NDArray[np.float64]
#: progress(frames done, frames)
Progress = Callable[[int, int], None]
_SLIDER = "#d9733a"
_CARRIER = "#3f8cd9"
_MAX_FRAMES = 100_000  # ~1 h at 25 frames/s


def _positive(key: str, value: Any, unit: str) -> float:
    """A finite real number > 0 (not a bool nor a string), else ParameterError(key=key)."""
    return _checks.real(key, value, positive=True, unit=unit)


def _frames(traj: CartesianTrajectory, fps: float, duration: float | None) -> FloatArray:
    span = traj.duration if duration is None else min(duration, traj.duration)
    if span * fps > _MAX_FRAMES:
        raise ParameterError(
            f"fps = {fps!r} frames/s over {span:.6g} s is {span * fps:.3g} frames, more than "
            f"{_MAX_FRAMES}; lower fps or give a shorter duration",
            key="fps",
            value=fps,
        )
    end = traj.t[0] + span
    return np.arange(traj.t[0], end + 1e-12, 1.0 / fps)


def draw_frame(
    ax: Any, robot: Robot, pose: FloatArray, path: FloatArray, trace: FloatArray
) -> None:
    """Draw the robot at ``pose`` [m, m, m, rad] on a 3-D axes (mm), with the desired
    ``path`` (N, 3) [m] and the ``trace`` (M, 3) [m] of the platform centre so far."""
    from .mujoco import BAR_HALF_WIDTH, _Geometry

    geo = _Geometry.of(robot)
    f = robot.params
    _, elbows, joints = robot.loop_geometry(pose)
    mm = 1e3
    base = geo.base * mm
    ring = np.vstack([base[[0, 1, 2, 3, 0]]])
    ax.plot(*ring.T, color="0.45", lw=2.5, label="base (A_i)")
    for i in range(4):
        u = geo.frames[i][:, 2]
        a = geo.base[i]
        axis = np.array([a - 0.05 * u, a + 0.05 * u]) * mm
        ax.plot(*axis.T, color="0.6", lw=1.2, label="actuated axes u_i" if i == 0 else None)
        arm = np.array([a, elbows[i]]) * mm
        ax.plot(*arm.T, color="k", lw=3.0, label="proximal arms" if i == 0 else None)
        for k, sgn in enumerate((1.0, -1.0)):
            w = sgn * BAR_HALF_WIDTH * u
            rod = np.array([elbows[i] + w, joints[i] + w]) * mm
            first = k == 0 and i == min(j for j in range(4) if geo.slider[j] == geo.slider[i])
            ax.plot(
                *rod.T,
                color=_SLIDER if geo.slider[i] else _CARRIER,
                lw=1.0,
                alpha=0.9,
                label=(
                    ("rods to slider" if geo.slider[i] else "rods to carrier") if first else None
                ),
            )
    for on_slider, colour, name in ((True, _SLIDER, "slider"), (False, _CARRIER, "carrier")):
        idx = [i for i in range(4) if geo.slider[i] == on_slider]
        p = robot.slider_centre(pose) if on_slider else pose[:3]
        pts = np.array([x for i in idx for x in (p, joints[i])] + [p]) * mm
        ax.plot(*pts.T, color=colour, lw=4.0, solid_capstyle="round", label=f"{name} sub-platform")
    r = float(f["geometry.r"])
    c = pose[:3]
    tip = np.array([c, c + [0, 0, -0.08]]) * mm
    ax.plot(*tip.T, color="0.3", lw=3.0)
    head = np.array(
        [c + [0, 0, -0.08], c + [0.6 * r * np.cos(pose[3]), 0.6 * r * np.sin(pose[3]), -0.08]]
    )
    ax.plot(*(head * mm).T, color="#c0392b", lw=2.5, label="end effector (phi)")
    ax.plot(*(path * mm).T, color="#2ca02c", lw=1.2, ls="--", label="desired path")
    if trace.shape[0] > 1:
        ax.plot(*(trace * mm).T, color="#2ca02c", lw=2.5, label="path so far")


def _style(ax: Any, robot: Robot, path: FloatArray, elbows: FloatArray) -> None:
    pts = np.vstack([np.asarray(robot.params["limb.base"], dtype=float), path, elbows])
    lo = pts.min(0) * 1e3 - [40.0, 40.0, 140.0]
    hi = pts.max(0) * 1e3 + [40.0, 40.0, 60.0]
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))  # equal aspect: one mm is one mm on every axis
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.view_init(elev=18, azim=-62)


def _matplotlib_figure(
    robot: Robot, traj: CartesianTrajectory, times: FloatArray
) -> tuple[Any, Any, Any]:
    """``(figure, 3-D axes, update(k))``: ``update`` draws frame ``k``. The legend is a figure
    legend right of the 3-D axes (inside them it hid the base and an arm)."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    poses, _, _ = traj.sample(times)
    path = traj.pose[:, :3]
    _, elbows, _ = robot.loop_geometry(poses)
    elbows = elbows.reshape(-1, 3)
    fig = plt.figure(figsize=(10.0, 6.4))
    ax = fig.add_axes((0.0, 0.02, 0.72, 0.92), projection="3d")

    def update(k: int) -> list[Any]:
        ax.cla()
        for legend in list(fig.legends):
            legend.remove()
        draw_frame(ax, robot, poses[k], path, poses[: k + 1, :3])
        _style(ax, robot, path, elbows)
        ax.set_title(f"schoenflies: pick-and-place cycle, t = {times[k] * 1e3:5.0f} ms")
        handles, labels = ax.get_legend_handles_labels()
        fig.legend(handles, labels, loc="center right", fontsize=8, frameon=False)
        return []

    return fig, ax, update


def _matplotlib(
    robot: Robot,
    traj: CartesianTrajectory,
    times: FloatArray,
    out: Path,
    fps: float,
    dpi: int,
    progress: Progress | None = None,
) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib import animation

    fig, _, update = _matplotlib_figure(robot, traj, times)
    if out.suffix.lower() == ".png":
        update(len(times) // 3)
        write_figure(out, fig, dpi=dpi)
    else:
        anim = animation.FuncAnimation(fig, update, frames=len(times), blit=False)
        if out.suffix.lower() == ".mp4":
            writer: Any = animation.FFMpegWriter(fps=fps)
        else:
            writer = animation.PillowWriter(fps=fps)
        write_via_path(
            out,
            lambda tmp: anim.save(
                tmp,
                writer=writer,
                dpi=dpi,
                progress_callback=None if progress is None else (lambda i, n: progress(i + 1, n)),
            ),
        )
    plt.close(fig)
    return out


def _mujoco(
    robot: Robot,
    traj: CartesianTrajectory,
    times: FloatArray,
    out: Path,
    fps: float,
    progress: Progress | None = None,
) -> Path:
    import mujoco

    from .mujoco import MujocoPlant

    plant = MujocoPlant(robot, friction=False)
    m, d = plant.model, plant.data
    width, height = 640, 480
    renderer = mujoco.Renderer(m, height, width)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = [0.0, 0.0, -0.3]
    cam.distance, cam.azimuth, cam.elevation = 1.9, 120.0, -20.0
    poses, _, _ = traj.sample(times)
    path = traj.pose[:: max(1, len(traj) // 120), :3]
    images = []
    for k in range(len(times)):
        plant.reset(poses[k])
        renderer.update_scene(d, cam)
        scn = renderer.scene
        for pnt in path:
            if scn.ngeom >= scn.maxgeom:
                break
            mujoco.mjv_initGeom(
                scn.geoms[scn.ngeom],
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([0.004, 0.0, 0.0]),
                pnt,
                np.eye(3).reshape(-1),
                np.array([0.1, 0.9, 0.1, 1.0], dtype=np.float32),
            )
            scn.ngeom += 1
        images.append(renderer.render().copy())
        if progress is not None:
            progress(k + 1, len(times))
    renderer.close()
    if out.suffix.lower() == ".png":
        from PIL import Image

        frame = Image.fromarray(images[len(images) // 3])
        write_file(out, lambda f: frame.save(f, format="PNG"))
        return out
    if out.suffix.lower() == ".mp4":
        import matplotlib.pyplot as plt
        from matplotlib import animation

        fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
        im = fig.figimage(images[0])
        anim = animation.FuncAnimation(
            fig, lambda k: [im.set_data(images[k])], frames=len(images), blit=False
        )
        write_via_path(out, lambda tmp: anim.save(tmp, writer=animation.FFMpegWriter(fps=fps)))
        plt.close(fig)
        return out
    from PIL import Image

    frames = [Image.fromarray(a) for a in images]
    write_file(
        out,
        lambda f: frames[0].save(
            f,
            format="GIF",
            save_all=True,
            append_images=frames[1:],
            duration=round(1000 / fps),
            loop=0,
        ),
    )
    return out


def animate(
    robot: Robot,
    out: str | os.PathLike[str],
    trajectory: CartesianTrajectory | None = None,
    *,
    renderer: str = "auto",
    fps: float = 25.0,
    duration: float | None = None,
    dpi: int = 90,
    progress: Progress | None = None,
) -> tuple[Path, str]:
    """Render ``robot`` running ``trajectory`` (default: the test cycle) to ``out``.

    ``out`` ending in ``.gif`` (Pillow), ``.mp4`` (needs ffmpeg) or ``.png`` (one frame).
    ``renderer``: ``"auto"`` (MuJoCo if it renders here, else matplotlib), ``"mujoco"`` or
    ``"matplotlib"``. ``fps`` [1/s] and ``duration`` [s] (default: the whole trajectory) are
    finite and > 0. ``progress(frames done, frames)`` is called as frames are rendered (a
    progress bar). Returns ``(path written, renderer used)``.

    Raises:
        ParameterError: a bad argument, naming it (``key``); with ``renderer="mujoco"``, also
            when MuJoCo cannot render here (not installed, no OpenGL context), with the
            original error as ``__cause__``.
    """
    from .trajectory import pick_and_place_cycle

    path = Path(out)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4", ".png"):
        raise ParameterError(f"out = {str(path)!r}: expected a .gif, .mp4 or .png file", key="out")
    check_target(path)
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ParameterError("MP4 needs ffmpeg on the PATH; write a .gif instead", key="out")
    if renderer not in ("auto", "mujoco", "matplotlib"):
        raise ParameterError(
            f"renderer = {renderer!r}: expected 'auto', 'mujoco' or 'matplotlib'", key="renderer"
        )
    fps = _positive("fps", fps, "frames/s")
    if duration is not None:
        duration = _positive("duration", duration, "s")
    traj = pick_and_place_cycle(robot=robot) if trajectory is None else trajectory
    times = _frames(traj, fps, duration)
    if renderer in ("auto", "mujoco"):
        import warnings

        # Headless machine: EGL, not GLFW (which needs a display); set before mujoco loads.
        if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
            os.environ["MUJOCO_GL"] = "egl"
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return _mujoco(robot, traj, times, path, fps, progress), "mujoco"
        except Exception as e:
            if renderer == "mujoco":
                gl = os.environ.get("MUJOCO_GL", "unset")
                raise ParameterError(
                    f"renderer = 'mujoco' failed: {type(e).__name__}: {e} (MUJOCO_GL={gl}). "
                    "It needs the mujoco package (pip install 'schoenflies[mujoco]') and an "
                    "OpenGL context: on a headless machine set MUJOCO_GL=egl, or use "
                    "renderer='matplotlib' (--renderer matplotlib on the command line)",
                    key="renderer",
                    value=renderer,
                ) from e
    return _matplotlib(robot, traj, times, path, fps, dpi, progress), "matplotlib"
