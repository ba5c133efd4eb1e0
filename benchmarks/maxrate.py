"""Time-optimal timing and maximum rate (issue 13): wall time of one time-optimal
parameterisation of the test cycle (target < 50 ms) and of one max-rate curve over 10
payloads, each closed-loop verified (target < 10 s). The process CPU time of the
parameterisation is printed too (all threads; on a shared machine it is steadier than the
wall time).

    python benchmarks/maxrate.py [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time

import numpy as np

import schoenflies as sf


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "?"
    )
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120.0, robot=robot)
    sf.time_optimal(robot, cycle)  # warm-up
    times, cpu = [], []
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fast = sf.time_optimal(robot, cycle)
        cpu.append(time.process_time() - c0)
        times.append(time.perf_counter() - t0)
    print(
        f"{model}, load {os.getloadavg()[0]:.1f}: time_optimal(test cycle, grid "
        f"{sf.maxrate.DEFAULT_GRID}/stroke): best {1e3 * min(times):.1f} ms, median "
        f"{1e3 * float(np.median(times)):.1f} ms over {args.repeat} (CPU best "
        f"{1e3 * min(cpu):.1f} ms, median {1e3 * float(np.median(cpu)):.1f} ms); period "
        f"{1e3 * fast.period:.4f} ms ({60.0 / fast.period:.1f} cycles/min at 1 kg, 80 N m)"
    )
    # The Must-show criterion at the time-optimal timing: inverse-dynamics torques of the
    # 4 kHz samples against the limit, and one joint within 0.5 % of it at every sample more
    # than 2 ms from the rest points (pick, place).
    th, thd, thdd = robot.joint_reference(fast.pose, fast.pose_dot, fast.pose_ddot)
    tau = robot.inverse_dynamics(th, thd, thdd, model="rigid", friction="plant", pose=fast.pose)
    ratio = np.max(np.abs(np.asarray(tau)) / np.asarray(fast.meta["torque_limits"]), axis=1)
    rests = np.concatenate([[0.0], np.cumsum([p["duration"] for p in fast.meta["pieces"]])])
    away = np.min(np.abs(fast.t[:, None] - rests[None, :]), axis=1) > 2e-3
    print(
        f"torque / limit at the {len(fast.t)} samples: max {ratio.max():.9f}; more than 2 ms "
        f"from the rests: {int(np.sum(ratio[away] >= 0.995))} of {int(away.sum())} within "
        f"0.5 % of the limit, min {ratio[away].min():.4f}"
    )
    loads = np.linspace(0.0, 3.0, 10)
    t0 = time.perf_counter()
    curve = sf.max_rate_curve(robot, loads)
    wall = time.perf_counter() - t0
    print(
        f"max_rate_curve(10 payloads 0-3 kg, both timings, closed-loop verified): {wall:.2f} s; "
        "cpm time-optimal / standard: "
        + ", ".join(
            f"{r.payload:.2f} kg {r.cpm_time_optimal:.0f}/{r.cpm_standard:.0f}" for r in curve
        )
    )


if __name__ == "__main__":
    main()
