"""Identification speed: a 20 s log at 1 kHz (20 001 samples of 4 joints) identified.

The log: the robot of the tests (payload 0.6 kg, other arm inertia and friction) on the
core's rigid plant running the default excitation (1 s period) for 20 periods, measured
with 2^17-count encoders and 0.5 N m torque noise, written as CSV and MCAP. Timed (best of
5): ``identify`` from the in-memory log, from the CSV (reading included), reading the MCAP,
and the stages (filter, regressor, least squares).

Run: python benchmarks/identify.py   (target: identification of the log under 1 s)
"""

from __future__ import annotations

import platform
import tempfile
import time
from pathlib import Path

import numpy as np

import schoenflies as sf
from schoenflies.identify import excitation_trajectory, identify, load_log, read_csv, read_mcap
from schoenflies.identify.estimation import joint_states
from schoenflies.identify.parameters import regressor


def best_of(f, repeat: int = 5) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    prior = sf.Robot.prototype()
    real = prior.replace(
        payload=0.6,
        payload_inertia=6e-4,
        arm_inertia=0.005,
        viscous=[0.03, 0.05, 0.01, 0.04],
        coulomb=[0.1, 0.3, 0.25, 0.15],
    )
    traj = excitation_trajectory(prior)
    res = sf.simulate(
        real,
        traj,
        sf.ComputedTorque(model="rigid", friction="params"),
        control_rate=1000.0,
        cycles=20,
    )
    log = load_log(res).with_measurement(encoder_counts=2**17, torque_noise=0.5, seed=1)
    print(f"python {platform.python_version()}, numpy {np.__version__}; log {len(log)} samples")
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "log.csv"
        mcap = Path(tmp) / "log.mcap"
        np.savetxt(
            csv,
            np.column_stack([log.t, log.theta, log.tau]),
            delimiter=",",
            header="t_s,"
            + ",".join(f"theta_{i}_rad" for i in range(1, 5))
            + ","
            + ",".join(f"tau_{i}_Nm" for i in range(1, 5)),
            comments="",
            fmt="%.17g",
        )
        res.to_mcap(mcap)
        identify(prior, log)  # warm up
        t_log = best_of(lambda: identify(prior, log))
        t_csv = best_of(lambda: identify(prior, read_csv(csv, hold=True)))
        t_read_csv = best_of(lambda: read_csv(csv))
        t_mcap = best_of(lambda: read_mcap(mcap), repeat=2)
    st = joint_states(log)
    t_filter = best_of(lambda: joint_states(log))
    t_reg = best_of(lambda: regressor(prior, st.theta, st.theta_dot, st.theta_ddot))
    result = identify(prior, log)
    print(f"identify(Log)                 {t_log * 1e3:8.1f} ms  (target < 1000 ms)")
    print(f"identify(read_csv(...))       {t_csv * 1e3:8.1f} ms")
    print(f"  read_csv                    {t_read_csv * 1e3:8.1f} ms")
    print(f"  filter + spline derivatives {t_filter * 1e3:8.1f} ms")
    print(
        f"  regressor (native, batch)   {t_reg * 1e3:8.1f} ms "
        f"({t_reg / st.t.size * 1e9:.0f} ns/sample)"
    )
    print(f"read_mcap (20 001 JointState) {t_mcap * 1e3:8.1f} ms")
    m, s = result.payload
    print(f"payload {m:.4f} kg +- {s:.4f} kg (truth 0.6 kg)")


if __name__ == "__main__":
    main()
