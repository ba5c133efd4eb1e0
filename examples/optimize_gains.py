"""Optimise the computed-torque gains kp, kd, lambda on the test cycle (Eq. 26).

A deliberately tiny differential-evolution run (3 generations of 4 x 3 candidates) so that it
finishes in seconds; ``schoenflies reproduce`` runs the full search. Each candidate is one
closed-loop simulation (one native call); the objective is ``integral |e(t)|_2 dt``.

    python examples/optimize_gains.py
"""

from __future__ import annotations

import argparse

import schoenflies as sf


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="unused (no files are written)")
    parser.parse_args()

    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(robot=robot)

    paper = sf.simulate(robot, cycle, sf.ComputedTorque(kp=955.0, kd=1000.0, lam=0.5))
    print(f"paper's gains (955, 1000, 0.5): IAE {paper.metrics['iae_rad_s']:.4e} rad s")

    best = sf.optimize_gains(
        robot,
        cycle,
        # The paper's search box (the default): kp, kd in [1, 1000], lam in [1e-3, 10].
        bounds={"kp": (1.0, 1000.0), "kd": (1.0, 1000.0), "lam": (1e-3, 10.0)},
        objective="iae",
        maxiter=3,
        popsize=4,
        seed=0,  # repeatable
        polish=False,
    )
    print(f"best gains: kp = {best.kp:.1f} 1/s^2, kd = {best.kd:.1f} 1/s, lam = {best.lam:.3f} N m")
    print(f"IAE {best.fun:.4e} rad s after {best.nsim} simulations in {best.wall_time:.2f} s")
    print(f"diverged: {best.ndiverged}")

    # The best controller is ready for simulate().
    res = sf.simulate(robot, cycle, best.controller)
    print(f"peak |tau| [N m]: {', '.join(f'{v:.2f}' for v in res.metrics['peak_tau_Nm'])}")


if __name__ == "__main__":
    main()
