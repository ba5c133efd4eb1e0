"""simulate_batch on this machine's cores: a batch of the paper's closed loop (rigid plant,
4 kHz, one 0.5 s cycle) over a grid of computed-torque gains on 1 thread and on every core
(best of N, alternated), the speed-up, and the per-run cost against single simulate calls.

    python benchmarks/batch.py [--runs 96] [-n 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import schoenflies as sf


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=96)
    ap.add_argument("-n", type=int, default=3, help="alternating rounds (best of)")
    args = ap.parse_args()
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(robot=robot)
    side = int(np.ceil(np.sqrt(args.runs)))
    grid = [(kp, kd) for kp in np.linspace(300, 1000, side) for kd in np.linspace(60, 1000, side)]
    ctrls = [sf.ComputedTorque(kp=kp, kd=kd) for kp, kd in grid[: args.runs]]
    cores = os.cpu_count() or 1
    best = {1: np.inf, cores: np.inf, "single": np.inf}
    for _ in range(args.n):
        for threads in (1, cores):
            t = time.perf_counter()
            sf.simulate_batch(robot, cycle, controllers=ctrls, threads=threads, keep_results=False)
            best[threads] = min(best[threads], time.perf_counter() - t)
        t = time.perf_counter()
        for c in ctrls[:16]:
            sf.simulate(robot, cycle, c)
        best["single"] = min(best["single"], (time.perf_counter() - t) / 16)
    print(
        f"load average (1 min) at the end: {os.getloadavg()[0]:.1f} on {cores} cores; "
        f"{args.runs} runs, best of {args.n}"
    )
    print(f"simulate, one run:            {best['single'] * 1e3:7.2f} ms")
    print(
        f"simulate_batch, 1 thread:     {best[1]:7.3f} s ({best[1] / args.runs * 1e3:.2f} ms/run)"
    )
    print(
        f"simulate_batch, {cores} threads:    {best[cores]:7.3f} s "
        f"({best[cores] / args.runs * 1e3:.2f} ms/run); speed-up {best[1] / best[cores]:.2f}x"
    )


if __name__ == "__main__":
    main()
