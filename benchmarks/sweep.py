"""Sweeps (issue 14): the same 240 closed-loop runs of the test cycle (10 payloads x 8 kp x 3
kd) as a loop of ``sf.simulate``, as ``sf.sweep`` on local threads (one native batch per
chunk) and on a Dask ``LocalCluster`` of 2 worker processes; best of ``--repeat`` runs each,
wall time and runs per second. Needs the ``scale`` extra.

    python benchmarks/sweep.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import schoenflies as sf

SPEC = {
    "inertia.payload": list(np.linspace(0.0, 2.0, 10)),
    "controller.kp": list(np.linspace(300.0, 1000.0, 8)),
    "controller.kd": [600.0, 800.0, 1000.0],
}


def best(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120, robot=robot)
    n = len(SPEC["inertia.payload"]) * len(SPEC["controller.kp"]) * len(SPEC["controller.kd"])

    def loop() -> None:
        for p in SPEC["inertia.payload"]:
            r = robot.replace({"inertia.payload": p})
            for kp in SPEC["controller.kp"]:
                for kd in SPEC["controller.kd"]:
                    sf.simulate(r, cycle, sf.ComputedTorque(kp=kp, kd=kd))

    rows = [("loop of sf.simulate (1 thread)", best(loop, args.repeat))]
    for threads in (1, os.cpu_count() or 1):
        t = best(lambda th=threads: sf.sweep(robot, cycle, SPEC, workers=th), args.repeat)
        rows.append((f"sf.sweep, local, {threads} thread(s)", t))
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cl:
        with Client(cl) as client:
            sf.sweep(robot, cycle, {"cpm": [120.0]}, client=client)  # workers import schoenflies
            t = best(lambda: sf.sweep(robot, cycle, SPEC, client=client), args.repeat)
            rows.append(("sf.sweep, Dask LocalCluster, 2 workers x 1 thread", t))
    print(f"{n} runs (0.5 s cycle at 4 kHz, rigid plant), best of {args.repeat}:")
    for name, t in rows:
        print(f"  {name:<52} {t:7.2f} s  {n / t:6.0f} runs/s")


if __name__ == "__main__":
    main()
