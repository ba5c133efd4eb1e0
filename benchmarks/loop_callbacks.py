"""Cost per control period of the parts of the native closed loop written in Python.

One 0.5 s test cycle at 4 kHz (2000 periods) through ``schoenflies.simulate``:

- the built-in loop (paper's computed torque, rigid plant) and the built-in PD;
- a Python controller: a PD written in Python, and one that replays logged torques (the bare
  callback: arrays in, reference object, result checked);
- the MuJoCo plant through its callback, beside MuJoCo's own stepping: the same
  ``MujocoPlant.step`` called in a plain Python loop, and bare ``mujoco.mj_step`` calls;
- a Python plant that returns a constant state (the bare plant callback).

Best of ``--repeat`` runs; times per control period in microseconds.

    python benchmarks/loop_callbacks.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import subprocess
import time

import numpy as np

import schoenflies as sf


def best(repeat: int, f) -> float:  # type: ignore[no-untyped-def]
    t = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - t0)
    return t


class PythonPD(sf.Controller):
    def torque(self, t, theta, theta_dot, reference):  # type: ignore[no-untyped-def]
        return -40.0 * (theta - reference.theta_d) - 2.0 * (theta_dot - reference.theta_dot_d)


class Replay(sf.Controller):
    """Returns the torque a built-in run logged: the bare cost of the controller callback."""

    def __init__(self, tau: np.ndarray, rate: float) -> None:
        self.tau, self.rate = tau, rate

    def torque(self, t, theta, theta_dot, reference):  # type: ignore[no-untyped-def]
        return self.tau[round(t * self.rate)]


class StillPlant:
    """A plant that never moves: the bare cost of the plant callback."""

    def __init__(self, robot: sf.Robot) -> None:
        theta = robot.inverse_kinematics(robot.home)
        self.state = np.stack([theta, np.zeros(4), robot.home, np.zeros(4)])

    def reset(self, pose, pose_dot):  # type: ignore[no-untyped-def]
        return self.state

    def step(self, tau, period):  # type: ignore[no-untyped-def]
        return self.state


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    robot = sf.Robot.prototype()
    traj = sf.pick_and_place_cycle(robot=robot)
    steps = 2000
    pd = sf.PD(kp=40.0, kd=2.0)
    us = 1e6 / steps
    replay = Replay(sf.simulate(robot, traj).tau, 4000.0)
    rows = [
        (
            "built-in loop: computed torque, rigid plant",
            best(args.repeat, lambda: sf.simulate(robot, traj)),
        ),
        ("built-in PD, rigid plant", best(args.repeat, lambda: sf.simulate(robot, traj, pd))),
        ("Python PD, rigid plant", best(args.repeat, lambda: sf.simulate(robot, traj, PythonPD()))),
        (
            "Python replay controller, rigid plant",
            best(args.repeat, lambda: sf.simulate(robot, traj, replay)),
        ),
        (
            "built-in PD, Python still plant",
            best(
                args.repeat,
                lambda: sf.simulate(robot, traj, pd, plant=StillPlant(robot), max_error=10.0),
            ),
        ),
    ]
    try:
        import mujoco

        from schoenflies.mujoco import MujocoPlant
    except ImportError:
        mujoco = None
    if mujoco is not None:
        plant = MujocoPlant(robot, timestep=2.5e-4 / 3)
        rows.append(
            (
                "computed torque, MuJoCo plant (callback)",
                best(args.repeat, lambda: sf.simulate(robot, traj, plant=plant)),
            )
        )
        tau = np.zeros(4)
        pose0, vel0, _ = traj.sample(0.0)

        def direct() -> None:
            plant.reset(pose0, vel0)
            for _ in range(steps):
                plant.step(tau, 2.5e-4)

        rows.append(
            ("MujocoPlant.step from a Python loop (3 mj_step each)", best(args.repeat, direct))
        )
        m, d = plant.model, plant.data

        def raw() -> None:
            plant.reset(pose0, vel0)
            for _ in range(3 * steps):
                mujoco.mj_step(m, d)

        rows.append(("bare mujoco.mj_step x 3", best(args.repeat, raw)))

    cpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "?"
    )
    print(f"machine: {model}; schoenflies {sf.__version__}; best of {args.repeat}; {steps} periods")
    print(f"{'run':55s} {'per period [us]':>16s} {'cycle [ms]':>11s}")
    for name, wall in rows:
        print(f"{name:55s} {wall * us:16.2f} {wall * 1e3:11.2f}")


if __name__ == "__main__":
    main()
