"""MuJoCo vs the core's rigid plant on the same closed-loop test cycle.

The paper's computed-torque controller (lumped model, kp = 955, kd = 1000, lam = 0.5, 4 kHz,
zero-order hold) over one 0.5 s pick-and-place cycle, through ``schoenflies.simulate`` with
``plant="rigid"`` (one native call: task-space RK4 on the core's rigid model) and
``plant="mujoco"`` (the native loop with MuJoCo's mechanism as its plant, one callback per period).
Reports simulated seconds per wall-clock second at matched accuracy: each plant's step is
listed with its joint-angle error against a converged reference (core RK4, 16 substeps per
control period); compare rows with errors below a common tolerance.

    python benchmarks/mujoco_vs_core.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import subprocess
import time

import numpy as np

import schoenflies
from schoenflies import simulate


def _timed(repeat: int, f):  # type: ignore[no-untyped-def]
    best, res = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = f()
        best = min(best, time.perf_counter() - t0)
    return best, res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = schoenflies.Robot.prototype()
    traj = schoenflies.pick_and_place_cycle(robot=robot)
    sim_time = float(traj.t[-1] - traj.t[0])
    exact = simulate(robot, traj, substeps=16)

    rows = []
    for sub in (1, 2, 4):
        wall, res = _timed(args.repeat, lambda sub=sub: simulate(robot, traj, substeps=sub))
        rows.append((f"core rigid, RK4 x{sub}", 0.25e-3 / sub, res, wall))
    for dt in (2.5e-4, 1.25e-4, 5e-5):
        wall, res = _timed(
            args.repeat, lambda dt=dt: simulate(robot, traj, plant="mujoco", mujoco_timestep=dt)
        )
        rows.append(("MuJoCo, RK4", dt, res, wall))

    cpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "?"
    )
    print(f"machine: {model}; schoenflies {schoenflies.__version__}; best of {args.repeat}")
    print(
        f"{'plant':22s} {'step [ms]':>10s} {'max |theta err| [rad]':>22s} {'wall [s]':>9s} "
        f"{'sim s / wall s':>15s} {'peak tau [N m]':>15s} {'loop residual [m]':>18s}"
    )
    for name, dt, res, wall in rows:
        err = np.abs(res.theta - exact.theta).max()
        resid = res.options.get("max_loop_residual_m", 0.0)
        print(
            f"{name:22s} {dt * 1e3:10.4f} {err:22.2e} {wall:9.4f} {sim_time / wall:15.1f} "
            f"{np.abs(res.tau).max():15.3f} {resid:18.1e}"
        )


if __name__ == "__main__":
    main()
