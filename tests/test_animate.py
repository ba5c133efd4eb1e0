"""Argument checks, renderer errors and the frame layout of ``schoenflies.animate``."""

from __future__ import annotations

import os
import subprocess
import sys

import matplotlib.pyplot as plt
import numpy as np
import pytest

from schoenflies import ParameterError, Robot
from schoenflies.animate import animate
from schoenflies.trajectory import pick_and_place_cycle


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.prototype()


@pytest.fixture(autouse=True)
def _restore_mujoco_gl(monkeypatch):
    # animate() sets MUJOCO_GL=egl on a machine without a display; keep it out of other tests.
    monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))


@pytest.mark.parametrize("fps", [0, -25.0, float("inf"), float("nan"), True, "25", None, 1e9])
def test_bad_fps(robot, tmp_path, fps):
    with pytest.raises(ParameterError, match="fps") as info:
        animate(robot, tmp_path / "a.png", renderer="matplotlib", fps=fps)
    assert info.value.key == "fps"
    assert not (tmp_path / "a.png").exists()


@pytest.mark.parametrize("duration", [0.0, -0.1, float("nan"), float("inf"), True, "0.1"])
def test_bad_duration(robot, tmp_path, duration):
    with pytest.raises(ParameterError, match="duration") as info:
        animate(robot, tmp_path / "a.png", renderer="matplotlib", duration=duration)
    assert info.value.key == "duration"


def _frames_of(path):
    """The frames of an image file as grey-level arrays (one for a PNG)."""
    from PIL import Image, ImageSequence

    with Image.open(path) as img:
        fmt = img.format
        frames = [np.asarray(f.convert("L"), dtype=float) for f in ImageSequence.Iterator(img)]
    return fmt, frames


def _assert_drawn(frame):
    """A drawn frame, not an empty canvas: ink on a share of it, many grey levels."""
    ink = np.mean(np.abs(frame - np.median(frame)) > 16)
    assert 0.005 < ink < 0.9, ink
    assert len(np.unique(frame)) > 16


def test_numpy_fps_and_duration(robot, tmp_path):
    out, used = animate(
        robot,
        tmp_path / "a.png",
        renderer="matplotlib",
        fps=np.float64(50.0),
        duration=np.float64(0.04),
        dpi=50,
    )
    assert used == "matplotlib" and out == tmp_path / "a.png"
    fmt, frames = _frames_of(out)
    assert fmt == "PNG" and len(frames) == 1
    _assert_drawn(frames[0])


def test_explicit_mujoco_without_mujoco_says_what_to_do(robot, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # "import mujoco" raises ImportError
    with pytest.raises(ParameterError) as info:
        animate(robot, tmp_path / "a.png", renderer="mujoco", duration=0.04)
    assert info.value.key == "renderer"
    text = str(info.value)
    assert "mujoco" in text and "MUJOCO_GL=egl" in text and "--renderer matplotlib" in text
    assert isinstance(info.value.__cause__, ImportError)


def test_auto_falls_back_to_matplotlib_and_writes_every_frame(robot, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    calls = []
    out, used = animate(
        robot,
        tmp_path / "a.gif",
        renderer="auto",
        fps=25.0,
        duration=0.08,
        dpi=40,
        progress=lambda done, total: calls.append((done, total)),
    )
    assert used == "matplotlib" and out == tmp_path / "a.gif"
    # One frame per 1/fps over the duration, both ends included: t = 0, 0.04, 0.08 s.
    fmt, frames = _frames_of(out)
    assert fmt == "GIF" and len(frames) == 3
    assert [c[0] for c in calls] == [1, 2, 3] and {c[1] for c in calls} == {3}
    for frame in frames:
        _assert_drawn(frame)
    # The robot moves along the cycle: the last frame is not the first.
    assert np.mean(frames[0] != frames[-1]) > 1e-3


@pytest.mark.mujoco
def test_explicit_mujoco_without_gl_context(tmp_path):
    pytest.importorskip("mujoco")
    code = (
        "from schoenflies import Robot, ParameterError\n"
        "from schoenflies.animate import animate\n"
        "try:\n"
        f"    animate(Robot.prototype(), {str(tmp_path / 'a.png')!r}, renderer='mujoco',"
        " duration=0.04)\n"
        "except ParameterError as e:\n"
        "    assert e.key == 'renderer' and e.__cause__ is not None, e\n"
        "    print('OK', e)\n"
    )
    env = dict(os.environ, MUJOCO_GL="osmesa")
    env.pop("PYOPENGL_PLATFORM", None)
    run = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    if not run.stdout.startswith("OK"):
        pytest.skip("OSMesa is installed here: MuJoCo rendered without failing")
    assert "MUJOCO_GL=osmesa" in run.stdout and "MUJOCO_GL=egl" in run.stdout


def test_frame_legend_is_outside_the_3d_axes(robot, tmp_path):
    from schoenflies.animate import _matplotlib_figure

    traj = pick_and_place_cycle(robot=robot, dt=1e-3)
    times = np.array([0.0, 0.1, 0.2])
    fig, ax, update = _matplotlib_figure(robot, traj, times)
    for k in range(3):  # redrawn every frame, never stacked
        update(k)
    fig.canvas.draw()
    assert ax.get_legend() is None
    assert len(fig.legends) == 1
    renderer = fig.canvas.get_renderer()
    legend_box = fig.legends[0].get_window_extent(renderer)
    axes_box = ax.get_window_extent(renderer)
    assert legend_box.x0 >= axes_box.x1 - 1.0, (legend_box, axes_box)
    assert legend_box.x1 <= fig.bbox.x1 + 1.0  # not cut off
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "base (A_i)" in labels and "path so far" in labels
    fig.savefig(tmp_path / "frame.png", dpi=60)
    plt.close(fig)
