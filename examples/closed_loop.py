"""Closed-loop simulation of the test cycle: the paper's computed torque and a PD baseline.

Computed torque (Eq. 24-25) with the paper's gains kp = 955, kd = 1000, lambda = 0.5 and
the lumped model, against an independent-joint PD with equivalent gains, both on the rigid
plant with friction, 4 kHz control with a zero-order hold. Saves the paper's Figures 7-9
(joint errors and torques, joint-rate errors, platform pose errors) of the computed-torque run.

    python examples/closed_loop.py [--out DIR]

Writes ``fig7_joints.png``, ``fig8_rates.png`` and ``fig9_pose.png`` to DIR (default: a new
temporary directory).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import schoenflies as sf


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="directory for the figures")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="schoenflies-closed-loop-"))
    out.mkdir(parents=True, exist_ok=True)

    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(robot=robot)  # 120 cpm: 0.5 s, 25 x 305 x 25 mm

    # The paper's controller (these are also simulate()'s defaults). One native call.
    ct = sf.ComputedTorque(kp=955.0, kd=1000.0, lam=0.5, model="lumped")
    res_ct = sf.simulate(robot, cycle, ct, plant="rigid", control_rate=4000.0)
    print("== computed torque ==")
    print(res_ct.summary())

    # PD acts on torque, computed torque on acceleration: scale the paper's gains by the mean
    # joint inertia of the lumped model at home to get the same closed-loop bandwidth.
    theta_home = robot.inverse_kinematics(robot.home)
    terms = robot.dynamics_terms(theta_home, np.zeros(4), pose=robot.home)
    m_bar = float(np.mean(np.diag(terms.M)))  # [kg m^2]
    pd = sf.PD(kp=955.0 * m_bar, kd=1000.0 * m_bar)  # [N m/rad], [N m s/rad]
    print(f"\n== PD (kp = {pd.kp:.1f} N m/rad, kd = {pd.kd:.1f} N m s/rad) ==")
    try:
        res_pd = sf.simulate(robot, cycle, pd)
        print(res_pd.summary())
        ratio = res_pd.metrics["iae_rad_s"] / res_ct.metrics["iae_rad_s"]
        print(f"\nPD's integral error is {ratio:.1f} times the computed torque's")
    except sf.SimulationDivergedError as exc:  # a weak controller may lose the reference
        print(f"PD diverged at t = {exc.time:.4f} s")

    # The paper's Figures 7-9 as matplotlib Figure objects (no pyplot, no window).
    names = {"joints": "fig7_joints.png", "rates": "fig8_rates.png", "pose": "fig9_pose.png"}
    for key, fig in res_ct.plot().items():
        fig.savefig(out / names[key], dpi=100)
        print(f"wrote {out / names[key]}")


if __name__ == "__main__":
    main()
