"""simulate_batch on this machine's cores: a batch of the paper's closed loop (rigid plant,
4 kHz, one 0.5 s cycle) over a grid of computed-torque gains on 1 thread and on 2 (or
``--threads``; best of N, alternated after one untimed warm-up batch), the speed-up, and the
per-run cost against single simulate calls. The issue's target: 2 threads >= 1.8x 1 thread.

    python benchmarks/batch.py [--runs 96] [-n 3] [--threads 1,2]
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
    ap.add_argument("--threads", default="1,2", help="the two thread counts to compare")
    args = ap.parse_args()
    one, many = (int(x) for x in args.threads.split(","))
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(robot=robot)
    side = int(np.ceil(np.sqrt(args.runs)))
    grid = [(kp, kd) for kp in np.linspace(300, 1000, side) for kd in np.linspace(60, 1000, side)]
    ctrls = [sf.ComputedTorque(kp=kp, kd=kd) for kp, kd in grid[: args.runs]]
    best = {one: np.inf, many: np.inf, "single": np.inf}
    sf.simulate_batch(robot, cycle, controllers=ctrls[:4], threads=many, keep_results=False)
    loads = []
    for k in range(args.n):
        for threads in (one, many) if k % 2 == 0 else (many, one):
            t = time.perf_counter()
            sf.simulate_batch(robot, cycle, controllers=ctrls, threads=threads, keep_results=False)
            best[threads] = min(best[threads], time.perf_counter() - t)
            loads.append(os.getloadavg()[0])
        t = time.perf_counter()
        for c in ctrls[:16]:
            sf.simulate(robot, cycle, c)
        best["single"] = min(best["single"], (time.perf_counter() - t) / 16)
    print(
        f"load average (1 min) during the batches: {min(loads):.1f} to {max(loads):.1f} on "
        f"{os.cpu_count()} cores; {args.runs} runs, best of {args.n}"
    )
    print(f"simulate, one run:            {best['single'] * 1e3:7.2f} ms")
    for threads in (one, many):
        print(
            f"simulate_batch, {threads} thread(s): {best[threads]:7.3f} s "
            f"({best[threads] / args.runs * 1e3:.2f} ms/run)"
        )
    print(f"speed-up {many} threads / {one}: {best[one] / best[many]:.2f}x")


if __name__ == "__main__":
    main()
