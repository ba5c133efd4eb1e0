"""Derive a robot from the prototype, save it, load it back, and size its actuators.

The variant has a longer screw lead (80 mm per end-effector turn instead of 50 mm) and
carries a 0.5 kg payload (the prototype: 1 kg). Both robots run the paper's test cycle; the
rigid-body inverse dynamics (with the robot's friction) gives the torque each motor needs.

    python examples/custom_robot.py [--out DIR]

Writes ``custom_robot.toml`` to DIR (default: a new temporary directory).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import schoenflies as sf


def peak_torques(robot: sf.Robot) -> np.ndarray:
    """Peak |tau| per joint [N m] along the 120 cpm test cycle (rigid model, friction)."""
    cycle = sf.pick_and_place_cycle(robot=robot)  # 25 x 305 x 25 mm in 0.5 s, at home
    profile = robot.torque_profile(*cycle.joint_reference(robot), pose=cycle.pose)
    return profile.peak_torque


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="directory for the robot file")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="schoenflies-custom-"))
    out.mkdir(parents=True, exist_ok=True)

    base = sf.Robot.prototype()
    # Keys are dotted ("platform.lead") or unique leaf names ("payload"); SI units.
    # The copy is validated anew (a bad value raises sf.ParameterError naming the key).
    variant = base.replace({"platform.lead": 0.08}, payload=0.5)
    print("prototype:", base)
    print("variant:  ", variant)

    # Save as TOML (SI, the unit in each key's comment) and read it back: the same robot.
    path = out / "custom_robot.toml"
    variant.to_toml(path)
    loaded = sf.Robot.from_toml(path)
    print(f"wrote {path}; reloaded robot equals the variant: {loaded == variant}")

    # Actuator sizing along the test cycle.
    tau_base = peak_torques(base)
    tau_var = peak_torques(loaded)
    print(f"{'peak |tau| [N m]':<20}" + "".join(f"{f'joint {i}':>10}" for i in range(1, 5)))
    print(f"{'prototype':<20}" + "".join(f"{v:10.3f}" for v in tau_base))
    print(f"{'variant':<20}" + "".join(f"{v:10.3f}" for v in tau_var))
    change = 100.0 * (tau_var - tau_base) / tau_base
    print(f"{'change [%]':<20}" + "".join(f"{v:10.1f}" for v in change))
    print(f"torque limit of the variant: {loaded.torque_limits.max():.0f} N m per joint")


if __name__ == "__main__":
    main()
