"""The paper's gain optimisation (Eq. 26) with the defaults of ``schoenflies.optimize_gains``
in the paper's situation (``drive="ideal"``: exact sensing, no delay or noise, as the
reproduction; the function's own default is the robot's drive): wall time, simulations and the
optimum, on this machine's cores. One untimed short search
first (imports, e.g. scipy.stats for the Sobol start, and caches warm), then 1 worker and all
cores, alternated over ``--rounds`` (the issue's target: <= 1.5 s on 2 cores).

    python benchmarks/optimize_gains.py [--workers N] [--rounds 2]
"""

from __future__ import annotations

import argparse
import os
import subprocess

import schoenflies as sf


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(robot=robot)
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "?"
    )
    sf.optimize_gains(robot, cycle, maxiter=1, polish=False, drive="ideal")
    counts = [args.workers] if args.workers else [1, os.cpu_count() or 1]
    runs = [c for k in range(args.rounds) for c in (counts if k % 2 == 0 else counts[::-1])]
    for workers in runs:
        res = sf.optimize_gains(robot, cycle, workers=workers, drive="ideal")
        print(
            f"{model}, ideal drive, {workers} worker(s): {res.wall_time:.2f} s, "
            f"{res.nsim} simulations ({res.nsim / res.wall_time:.0f}/s, {res.ndiverged} "
            f"diverged); optimum kp = "
            f"{res.kp:.1f} 1/s^2, kd = {res.kd:.1f} 1/s, lam = {res.lam:.4f} N m, "
            f"IAE = {res.fun * 1e3:.5f} mrad s; load {os.getloadavg()[0]:.1f}"
        )


if __name__ == "__main__":
    main()
