"""The model kept current: a log of the robot's normal cycle, identified and fed back to
computed torque (the figures of ``docs/identification.md``, "The model kept current").

The plant is the nominal robot file with another payload and friction (default: +0.5 kg
payload, 1.5 x the viscous and Coulomb friction of every joint). It runs the pick-and-place
cycle (default 120 cycles/min) on its drive (the robot file's ``[drive]``: 4 kHz, 2^17-count
encoder, 400 Hz velocity filter, one period of computation delay, 0.05 N m torque noise)
under computed torque built on the nominal model; the drive's log (encoder angles, held
commands) is written as MCAP and read back, identified with the nominal robot as the prior
(what the cycle does not excite keeps the nominal value), and the identified robot becomes
the controller's model: ``sf.simulate(plant, cycle, ctrl, controller_robot=result.robot)``.
The table is the periodic steady state (the last of ``--cycles`` cycles) with the nominal,
the identified and the true model, for the paper's gains and the gains ``sf.tune`` found for
this drive (``docs/tuning.md``), both with the rigid model and its friction, no lambda term.

Run: python benchmarks/identify_feedback.py [--cpm 120] [--payload-change 0.5]
[--friction-scale 1.5] [--record-cycles 10] [--cycles 20] [--seed 0] [--drive robot]
[--log cycle.mcap]   (about 5 s; progress on stderr)
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import schoenflies as sf
from schoenflies.identify.payoff import kept_current

#: The gains sf.tune found for the prototype's drive (docs/tuning.md), kp [1/s^2], kd [1/s].
TUNED = (1.999e5, 631.4)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(
        description="Identify a log of the normal cycle on a plant with another payload and "
        "friction, feed it back to computed torque, print the steady-state tracking table."
    )
    ap.add_argument("--cpm", type=float, default=120.0, help="cycles per minute [1/min]")
    ap.add_argument(
        "--payload-change", type=float, default=0.5, help="plant payload - nominal [kg]"
    )
    ap.add_argument(
        "--friction-scale",
        type=float,
        default=1.5,
        help="plant viscous and Coulomb friction over the nominal's [-]",
    )
    ap.add_argument("--record-cycles", type=int, default=10, help="cycles in the log")
    ap.add_argument(
        "--cycles", type=int, default=20, help="cycles per steady-state run (judged on the last)"
    )
    ap.add_argument("--seed", type=int, default=0, help="noise seed of the log (runs: seed + 1)")
    ap.add_argument(
        "--drive", default="robot", help="robot (the robot file's [drive]) or ideal (exact)"
    )
    ap.add_argument(
        "--log",
        type=Path,
        default=None,
        help="write the log here (.mcap or .csv; default a temp file)",
    )
    ap.add_argument(
        "--robot", type=Path, default=None, help="nominal robot file (default the prototype)"
    )
    a = ap.parse_args(argv)

    nominal = sf.Robot.from_toml(a.robot) if a.robot is not None else sf.Robot.prototype()
    p = nominal.params
    plant = nominal.replace(
        {
            "inertia.payload": p["inertia.payload"] + a.payload_change,
            "friction.viscous": [a.friction_scale * v for v in p["friction.viscous"]],
            "friction.coulomb": [a.friction_scale * v for v in p["friction.coulomb"]],
        }
    )
    rigid = {"model": "rigid", "friction": "params", "lam": 0.0}
    ctrls = {
        "paper's gains (kp 955, kd 1000)": sf.ComputedTorque(**rigid),
        f"tuned (kp {TUNED[0]:.4g}, kd {TUNED[1]:g})": sf.ComputedTorque(
            kp=TUNED[0], kd=TUNED[1], **rigid
        ),
    }
    cycle = sf.pick_and_place_cycle(cpm=a.cpm, robot=nominal)
    t0 = time.perf_counter()

    def say(stage: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f} s] {stage}", file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        log = a.log if a.log is not None else Path(tmp) / "cycle.mcap"
        res = kept_current(
            nominal,
            plant,
            cycle,
            controllers=ctrls,
            record_cycles=a.record_cycles,
            cycles=a.cycles,
            log=log,
            seed=a.seed,
            drive=a.drive,
            progress=say,
        )
    ident = res.identification
    m, s = ident.payload
    truth = p["inertia.payload"] + a.payload_change
    print(
        f"plant: payload {truth:g} kg (nominal {p['inertia.payload']:g}), viscous and Coulomb "
        f"friction x {a.friction_scale:g}; cycle at {a.cpm:g} cycles/min"
    )
    print(f"identified payload: {m:.4f} kg +- {s or 0.0:.2g} kg (true {truth:g} kg)")
    for kind in ("viscous", "coulomb"):
        got = ", ".join(f"{ident.parameters[f'{kind}_{i}']:.4g}" for i in range(1, 5))
        unit = "N m s/rad" if kind == "viscous" else "N m"
        nom = p[f"friction.{kind}"][0]
        print(
            f"identified {kind} friction [{unit}]: {got} "
            f"(true {a.friction_scale * nom:g}, nominal {nom:g})"
        )
    print(ident.identifiability())
    print()
    print(res)


if __name__ == "__main__":
    main()
