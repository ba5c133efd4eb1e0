"""The table of ``docs/tuning.md``: on the prototype's drive, the tuned computed torque
against the paper's gains, the paper-box optimum of Eq. 26 (one cycle from rest) and the
wide-box optimum with exact sensors (kp <= 1e5, kd <= 1e4, scored on cycle 10), all in the
periodic steady state (the last of ``--cycles`` cycles back to back) at every payload and
noise seed of the tuning. Every run of the table is one ``simulate_batch``.

    python benchmarks/tuning_table.py [--cycles 20] [--wide KP KD]

``--wide KP KD`` takes the wide-box optimum as given instead of searching it again (about a
minute); the search's own figures are printed when it runs.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import schoenflies as sf
from schoenflies.tuning import drive_model


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=20)
    ap.add_argument("--wide", type=float, nargs=2, default=None, metavar=("KP", "KD"))
    args = ap.parse_args()
    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120.0, robot=robot)
    drive = drive_model(robot, "robot")
    ideal = drive_model(robot, "ideal").simulate_options()
    t0 = time.perf_counter()
    one = sf.optimize_gains(robot, cycle, **ideal)
    print(f"paper-box optimum (Eq. 26, one cycle, exact sensors): kp {one.kp:.1f}, kd {one.kd:.1f}")
    if args.wide is None:
        wide = sf.optimize_gains(
            robot, cycle, bounds={"kp": (1.0, 1e5), "kd": (1.0, 1e4)}, cycles=10, **ideal
        )
        kp_w, kd_w, lam_w = wide.kp, wide.kd, wide.lam
        print(
            f"wide-box optimum (exact sensors, cycle 10): kp {kp_w:.1f}, kd {kd_w:.1f}, "
            f"lam {lam_w:.3f} ({wide.nsim} simulations, {wide.wall_time:.1f} s)"
        )
    else:
        kp_w, kd_w, lam_w = args.wide[0], args.wide[1], 0.5
    t1 = time.perf_counter()
    tuned = sf.tune(robot, cycle)
    t_tune = time.perf_counter() - t1
    print(f"tuned on the drive in {t_tune:.1f} s (load {os.getloadavg()[0]:.1f}):")
    print(tuned.summary())
    ctrls = {
        "paper's gains (Eq. 27)": sf.ComputedTorque(kp=955.0, kd=1000.0, lam=0.5),
        "paper-box optimum, one cycle (Eq. 26)": one.controller,
        "wide-box optimum, exact sensors": sf.ComputedTorque(kp=kp_w, kd=kd_w, lam=lam_w),
        "tuned on the drive (sf.tune)": tuned.controller,
    }
    sim = drive.simulate_options()
    runs = [
        {"controller": c, "plant_payload": p, "seed": s}
        for c in ctrls.values()
        for p in tuned.payloads
        for s in tuned.seeds
    ]
    batch = sf.simulate_batch(
        robot,
        cycle,
        runs=runs,
        cycles=args.cycles,
        metrics_cycle=-1,
        keep_results=False,
        on_error="record",
        **sim,
    )
    per = len(tuned.payloads) * len(tuned.seeds)
    stab = {k: v for k, v in sim.items() if "noise" not in k}
    print()
    print(
        f"Prototype's drive ({drive.control_rate:g} Hz, {drive.encoder_counts} counts/rev, "
        f"{drive.velocity_estimator} velocity {drive.velocity_cutoff:g} Hz, "
        f"{drive.computation_delay} period computation delay, {drive.torque_noise:g} N m "
        f"torque noise); cycle {args.cycles} of {args.cycles} back to back; worst over payloads "
        f"{'/'.join(f'{p:g}' for p in tuned.payloads)} kg and seeds {list(tuned.seeds)}; "
        "nominal = 1 kg, seed 0"
    )
    print()
    print(
        "| controller | kp [1/s^2] | kd [1/s] | spectral radius | cycles to settle (1 %) | "
        "peak pos. worst / nominal [mm] | peak orient. worst / nominal [deg] | "
        "peak tau [N m] | RMS tau [N m] | saturated samples |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for i, (name, c) in enumerate(ctrls.items()):
        rows = batch.rows[i * per : (i + 1) * per]
        try:
            st = sf.stability(robot, cycle, c, **stab)
            n = st.settle_cycles(0.01)
            rho = f"{st.spectral_radius:.3f}"
            settle = "-" if not math.isfinite(n) else str(int(n))
        except sf.PeriodicOrbitError:  # e.g. a loop pinned at the torque limit
            rho, settle = "no periodic orbit", "-"
        if any(r["status"] != "ok" for r in rows):
            print(f"| {name} | {c.kp:.4g} | {c.kd:.4g} | {rho} | diverged |")
            continue
        nominal = next(r for r in rows if r["plant_payload_kg"] == 1.0 and r["seed"] == 0)
        pos = max(r["peak_position_error_mm"] for r in rows)
        ori = max(r["peak_orientation_error_deg"] for r in rows)
        peak = max(r[f"peak_tau_{j}_Nm"] for r in rows for j in range(1, 5))
        rms = max(r[f"rms_tau_{j}_Nm"] for r in rows for j in range(1, 5))
        sat = int(sum(r[f"saturation_{j}"] for r in rows for j in range(1, 5)))
        print(
            f"| {name} | {c.kp:.4g} | {c.kd:.4g} | {rho} | "
            f"{settle} | {pos:.3f} / {nominal['peak_position_error_mm']:.3f} | "
            f"{ori:.3f} / {nominal['peak_orientation_error_deg']:.3f} | {peak:.1f} | "
            f"{rms:.1f} | {sat} |"
        )
    print()
    print(f"total {time.perf_counter() - t0:.0f} s; tuned controller.toml:")
    print(tuned.to_toml())


if __name__ == "__main__":
    main()
