"""The paper's gain optimisation (Eq. 26) with the defaults of ``schoenflies.optimize_gains``:
wall time, simulations and the optimum, on this machine's cores.

    python benchmarks/optimize_gains.py [--workers N]
"""

from __future__ import annotations

import argparse
import os
import subprocess

import schoenflies as sf


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(robot=robot)
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "?"
    )
    for workers in [args.workers] if args.workers else [1, os.cpu_count() or 1]:
        res = sf.optimize_gains(robot, cycle, workers=workers)
        print(
            f"{model}, {workers} worker(s): {res.wall_time:.2f} s, {res.nsim} simulations "
            f"({res.nsim / res.wall_time:.0f}/s, {res.ndiverged} diverged); optimum kp = "
            f"{res.kp:.1f} 1/s^2, kd = {res.kd:.1f} 1/s, lam = {res.lam:.4f} N m, "
            f"IAE = {res.fun * 1e3:.5f} mrad s"
        )


if __name__ == "__main__":
    main()
