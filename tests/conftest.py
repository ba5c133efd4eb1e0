"""Shared fixtures and an independent numpy implementation of the paper's geometry (Eq. 1-2),
used as the reference the native core is tested against."""

from __future__ import annotations

import os
import signal

import matplotlib
import numpy as np
import pytest
from hypothesis import settings

import schoenflies as sf

matplotlib.use("Agg")

settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)
settings.register_profile("dev", max_examples=100, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture(autouse=True)
def _python_sigint_handler():
    """Every test starts with Python's own SIGINT handler (KeyboardInterrupt): a library
    started by an earlier test (the session's Dask cluster, say) may have replaced it, and
    the Ctrl-C tests are of the native loops' signal checks, not of that library."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.fixture(scope="session")
def robot() -> sf.Robot:
    return sf.Robot.prototype()


#: The built-in robots: the screw (Heli4-type) prototype and the I4L-type robot. The checks
#: that must hold for every robot are parametrised over ``robots``.
ROBOTS = ("prototype", "i4l")


@pytest.fixture(scope="session", params=ROBOTS)
def robots(request) -> sf.Robot:
    return sf.Robot.builtin(request.param)


def ref_points(params: dict, pose: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elbows B_i and platform joints C_i, (4, 3) each, straight from DESIGN §3 / Eq. 1."""
    b = params["geometry.b"]
    r = params["geometry.r"]
    h = params["platform.lead"]
    offset = params["platform.offset"]
    axis = np.asarray(params["platform.axis"], dtype=float)
    elbows = np.zeros((4, 3))
    joints = np.zeros((4, 3))
    for i in range(4):
        pan, tilt = params["limb.pan"][i], params["limb.tilt"][i]
        rz = np.array([[np.cos(pan), -np.sin(pan), 0], [np.sin(pan), np.cos(pan), 0], [0, 0, 1]])
        ry = np.array(
            [[np.cos(tilt), 0, np.sin(tilt)], [0, 1, 0], [-np.sin(tilt), 0, np.cos(tilt)]]
        )
        e = rz @ ry @ np.array([np.cos(theta[i]), np.sin(theta[i]), 0.0])
        elbows[i] = np.array(params["limb.base"][i]) + b * e
        g = params["limb.attach_angle"][i]
        s = 1.0 if params["limb.platform"][i] == "slider" else 0.0
        travel = s * (offset + h * pose[3] / (2 * np.pi))
        joints[i] = pose[:3] + np.array([r * np.cos(g), r * np.sin(g), 0.0]) + travel * axis
    return elbows, joints


def random_poses(robot: sf.Robot, n: int, seed: int = 0) -> np.ndarray:
    """Poses in the box around home that the test cycle and the workspace maps use."""
    rng = np.random.default_rng(seed)
    h = robot.home
    return np.column_stack(
        [
            h[0] + rng.uniform(-0.25, 0.25, n),
            h[1] + rng.uniform(-0.15, 0.15, n),
            h[2] + rng.uniform(-0.08, 0.08, n),
            rng.uniform(-3.0, 3.0, n),
        ]
    )


@pytest.fixture(scope="session")
def cluster():
    """A Dask LocalCluster of 2 worker processes (1 thread each), shared by the sweep and
    design tests; skipped without the scale extra."""
    distributed = pytest.importorskip("distributed")
    cl = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    client = distributed.Client(cl, set_as_default=False)
    yield client
    client.close()
    cl.close()
