"""MuJoCo vs the core's rigid plant on the same closed-loop test cycle.

Runs the paper's computed-torque controller (lumped model, kp = 955, kd = 1000, lam = 0.5,
4 kHz, zero-order hold) over one 0.5 s pick-and-place cycle, once on the core's rigid plant
(``schoenflies.mujoco.run_closed_loop_core``: RK4 in joint space on the core's forward
dynamics, driven from Python) and once on MuJoCo (``run_closed_loop``), and reports simulated
seconds per wall-clock second. Accuracy is matched: each plant's step is chosen so that its
joint-angle error against a converged reference (core RK4, 16 substeps per control period)
is below a common tolerance; the table lists every step tried with its error.

    python benchmarks/mujoco_vs_core.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import subprocess
import time

import numpy as np

import schoenflies
from schoenflies.mujoco import (
    MujocoPlant,
    computed_torque,
    run_closed_loop,
    run_closed_loop_core,
)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = schoenflies.Robot.prototype()
    traj = schoenflies.pick_and_place_cycle()
    ref = traj.joint_reference(robot)
    sim_time = float(traj.t[-1] - traj.t[0])

    def ctl():
        return computed_torque(robot, *ref)

    exact = run_closed_loop_core(robot, traj.t, ctl(), traj.pose[0], substeps=16)

    # controller alone (shared by both loops)
    c = ctl()
    t0 = time.perf_counter()
    for k in range(len(traj.t)):
        c(k, float(traj.t[k]), exact.theta[k], exact.theta_dot[k])
    t_ctl = time.perf_counter() - t0

    rows = []
    for sub in (1, 2):
        best = min(
            run_closed_loop_core(robot, traj.t, ctl(), traj.pose[0], substeps=sub).wall
            for _ in range(args.repeat)
        )
        res = run_closed_loop_core(robot, traj.t, ctl(), traj.pose[0], substeps=sub)
        err = np.abs(res.theta - exact.theta).max()
        rows.append(("core rigid, RK4", 0.25e-3 / sub, err, best, res))
    for dt in (2.5e-4, 1.25e-4, 5e-5):
        plant = MujocoPlant(robot, timestep=dt)
        walls, res = [], None
        for _ in range(args.repeat):
            res = run_closed_loop(plant, traj.t, ctl(), traj.pose[0])
            walls.append(res.wall)
        assert res is not None
        err = np.abs(res.theta - exact.theta).max()
        rows.append(("MuJoCo, RK4", dt, err, min(walls), res))

    cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "?"
    )
    print(f"machine: {model}; schoenflies {schoenflies.__version__}")
    print(f"controller alone (Python CT, {len(traj.t)} calls): {t_ctl * 1e3:.1f} ms")
    print(
        f"{'plant':18s} {'step [ms]':>10s} {'max |theta err| [rad]':>22s} "
        f"{'wall [s]':>9s} {'sim s / wall s':>15s} {'plant-only sim s / wall s':>26s} "
        f"{'peak tau [N m]':>15s} {'loop residual [m]':>18s}"
    )
    for name, dt, err, wall, res in rows:
        plant_only = sim_time / max(wall - t_ctl, 1e-9)
        print(
            f"{name:18s} {dt * 1e3:10.4f} {err:22.2e} {wall:9.3f} {sim_time / wall:15.2f} "
            f"{plant_only:26.2f} {np.abs(res.tau).max():15.3f} {res.residual.max():18.1e}"
        )


if __name__ == "__main__":
    main()
