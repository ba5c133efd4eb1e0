"""Convergence of the plant integrator: error vs RK4 substeps per control period.

Run: ``python benchmarks/sim_convergence.py`` (prints a markdown table; docs/simulation.md).
The paper's situation (lumped computed torque, rigid + friction plant) on one
``pick_and_place_cycle()``; the reference solution uses 64 substeps.
"""

from __future__ import annotations

import time

import numpy as np

import schoenflies as sf


def main() -> None:
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(robot=robot)
    for label, kw in (
        ("sampled 4 kHz", dict(control_rate=4000.0)),
        ("continuous, 4 kHz samples", dict(control_rate=None)),
        ("sampled 1 kHz", dict(control_rate=1000.0)),
    ):
        ref = sf.simulate(robot, cycle, substeps=64, **kw)
        print(f"\n{label}: max |e| = {1e3 * np.abs(ref.e).max():.4f} mrad (64 substeps)\n")
        print("| substeps | step [us] | max theta error vs 64 [rad] | order | time [ms] |")
        print("|---|---|---|---|---|")
        prev = None
        for n in (1, 2, 4, 8, 16):
            t = time.perf_counter()
            res = sf.simulate(robot, cycle, substeps=n, **kw)
            ms = 1e3 * (time.perf_counter() - t)
            err = float(np.abs(res.theta - ref.theta).max())
            order = "" if prev is None or err == 0 else f"{np.log2(prev / err):.2f}"
            rate = kw["control_rate"] or 4000.0
            print(f"| {n} | {1e6 / rate / n:.1f} | {err:.3e} | {order} | {ms:.1f} |")
            prev = err


if __name__ == "__main__":
    main()
