"""Batch inverse geometry from Python: schoenflies (one native call) against a vectorised
NumPy implementation of the same closed form (Eq. 3 with DESIGN's Eq. 4).

Run: python benchmarks/batch_kinematics.py [N]   (prints poses per second, best of 5)
"""

from __future__ import annotations

import platform
import sys
import time

import numpy as np

import schoenflies as sf


def numpy_ik(params: dict, pose: np.ndarray, mode: str) -> np.ndarray:
    """Vectorised reference: theta (N, 4) of poses (N, 4)."""
    b, link, r = (params[f"geometry.{k}"] for k in ("b", "l", "r"))
    h, offset = params["platform.lead"], params["platform.offset"]
    axis = np.asarray(params["platform.axis"], dtype=float)
    out = np.empty_like(pose)
    for i in range(4):
        pan, tilt = params["limb.pan"][i], params["limb.tilt"][i]
        rz = np.array([[np.cos(pan), -np.sin(pan), 0], [np.sin(pan), np.cos(pan), 0], [0, 0, 1]])
        ry = np.array(
            [[np.cos(tilt), 0, np.sin(tilt)], [0, 1, 0], [-np.sin(tilt), 0, np.cos(tilt)]]
        )
        rt = (rz @ ry).T
        g = params["limb.attach_angle"][i]
        s = 1.0 if params["limb.platform"][i] == "slider" else 0.0
        c = pose[:, :3] + np.array([r * np.cos(g), r * np.sin(g), 0.0])
        c += s * (offset + h * pose[:, 3:4] / (2 * np.pi)) * axis
        d = (c - np.array(params["limb.base"][i])) @ rt.T
        ii, jj = -2 * b * d[:, 1], -2 * b * d[:, 0]
        kk = np.sum(d * d, axis=1) + b * b - link * link
        root = np.sqrt(ii * ii + jj * jj - kk * kk)
        sign = 1.0 if mode[i] == "+" else -1.0
        th = 2 * np.arctan2(-ii + sign * root, kk - jj)
        out[:, i] = (th + np.pi) % (2 * np.pi) - np.pi
    return out


def best_of(f, repeat: int = 5) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def main(n: int = 1_000_000) -> None:
    robot = sf.Robot.prototype()
    rng = np.random.default_rng(0)
    h = robot.home
    poses = np.column_stack(
        [
            rng.uniform(-0.2, 0.2, n),
            rng.uniform(-0.1, 0.1, n),
            h[2] + rng.uniform(-0.05, 0.05, n),
            rng.uniform(-2.0, 2.0, n),
        ]
    )
    ours = robot.inverse_kinematics(poses)
    ref = numpy_ik(robot.params, poses, robot.working_mode)
    diff = np.abs(np.angle(np.exp(1j * (ours - ref)))).max()
    t_ours = best_of(lambda: robot.inverse_kinematics(poses))
    t_np = best_of(lambda: numpy_ik(robot.params, poses, robot.working_mode))
    print(
        f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}"
    )
    print(f"N = {n} poses, best of 5")
    print(
        f"schoenflies batch IK: {n / t_ours / 1e6:8.2f} M poses/s ({t_ours / n * 1e9:6.1f} ns/pose)"
    )
    print(f"numpy reference IK:   {n / t_np / 1e6:8.2f} M poses/s ({t_np / n * 1e9:6.1f} ns/pose)")
    print(f"ratio: {t_np / t_ours:.1f}x; max |difference| {diff:.1e} rad")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000)
