"""Identification accuracy and payoff, the figures of ``docs/identification.md``.

The real robot differs from the prototype (payload 0.6 kg instead of 1 kg, arm inertia
0.005 kg m^2, per-joint friction); identification starts from the prototype.

1. Noise-free: the core's rigid plant in continuous time (2 kHz samples, 16 RK4 steps per
   sample), 3 periods of the default excitation: largest relative error of the base
   parameters.
2. Realistic: MuJoCo closed loop at 1 kHz on 6 periods of the excitation, measured with
   2^17-count encoders and 0.5 N m Gaussian torque noise (seeds 1..3): largest
   |error| / sigma of the base parameters, payload error, and the RMS torque prediction
   error on the pick-and-place cycle (MuJoCo, measured the same way) over the noise.
3. Payoff: computed torque (paper's gains, rigid model with friction) with the nominal,
   identified and true models on the real robot's rigid and MuJoCo plants, last of 3 cycles.

Run: python benchmarks/identify_accuracy.py   (about a minute; needs the mujoco extra)
"""

from __future__ import annotations

import numpy as np

import schoenflies as sf
from schoenflies.identify import excitation_trajectory, identify, load_log, physical_parameters
from schoenflies.identify.payoff import payoff

ENCODER, SIGMA = 2**17, 0.5


def truth(result: sf.IdentificationResult, robot: sf.Robot) -> np.ndarray:
    return result.base.values(result.parameterisation.of(physical_parameters(robot)))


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
    print(f"excitation: condition number {traj.meta['condition_number']:.4g}")
    ctrl = sf.ComputedTorque(model="rigid", friction="params")

    exact = sf.simulate(
        real, traj, ctrl, control_rate=None, sample_rate=2000.0, substeps=16, cycles=3
    )
    r0 = identify(prior, load_log(exact).slice(0.1, 10.0), cutoff=None)
    t0 = truth(r0, real)
    print(f"noise-free rigid plant: max relative error {np.max(np.abs(r0.beta - t0) / t0):.2e}")

    ident = sf.simulate(real, traj, ctrl, plant="mujoco", control_rate=1000.0, cycles=6)
    check = sf.simulate(
        real,
        sf.pick_and_place_cycle(robot=real),
        ctrl,
        plant="mujoco",
        control_rate=1000.0,
        cycles=2,
    )
    print("\nMuJoCo, 2^17 counts/rev, 0.5 N m torque noise, 6 s at 1 kHz:")
    print("seed  max|err|/sigma  payload [kg]  payload err [%]  prediction RMS / noise")
    best = None
    for seed in (1, 2, 3):
        log = load_log(ident).with_measurement(
            encoder_counts=ENCODER, torque_noise=SIGMA, seed=seed
        )
        r = identify(prior, log)
        z = (r.beta - truth(r, real)) / r.beta_std
        m, _ = r.payload
        pp = load_log(check).with_measurement(
            encoder_counts=ENCODER, torque_noise=SIGMA, seed=seed + 10
        )
        pred = r.predict(pp, cutoff=60.0)
        print(
            f"{seed:>4}  {np.max(np.abs(z)):>14.2f}  {m:>12.4f}  {100 * (m - 0.6) / 0.6:>15.2f}"
            f"  {pred.rms_total / SIGMA:>22.3f}"
        )
        best = best or r
    assert best is not None
    print("\n" + best.table())
    for plant in ("rigid", "mujoco"):
        table = payoff(
            real,
            {"nominal (robot file)": prior, "identified": best.robot, "true robot": real},
            plant_model=plant,
            control_rate=4000.0 if plant == "rigid" else 1000.0,
        )
        print("\n" + str(table))


if __name__ == "__main__":
    main()
