"""``schoenflies.tune`` of computed torque on the prototype's drive with the defaults (3
payloads x 2 noise seeds, the paper's test cycle at 120 cycles/min): wall time, simulations
and the result (the issue's target: under 30 s on this 2-core machine). The load average is
printed beside each figure (other work on the machine slows the runs).

    python benchmarks/tune.py [--rounds 1] [--law computed_torque]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time

import schoenflies as sf


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--law", default="computed_torque")
    args = ap.parse_args()
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120.0, robot=robot)
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "?"
    )
    sf.simulate(robot, cycle)  # imports and caches warm
    for _ in range(args.rounds):
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        res = sf.tune(robot, cycle, args.law)
        wall = time.perf_counter() - t0
        print(
            f"{model}, {os.cpu_count()} cores, load {load:.1f}: tune({args.law!r}) of "
            f"{len(res.payloads)} payloads x {len(res.seeds)} seeds in {wall:.1f} s "
            f"({res.nsim} simulations of {res.search_cycles} cycles in the search, "
            f"{res.nit} generations; checked on {res.cycles} cycles)"
        )
        print(res.summary())


if __name__ == "__main__":
    main()
