"""Size a robot: a payload x gain sweep of the test cycle, then a small design optimisation.

The sweep runs the cartesian product of payloads and computed-torque gains (one row per run,
Parquet with the spec beside it); give ``--scheduler tcp://host:8786`` to run it on a Dask
cluster instead of local threads. The design search is deliberately tiny (two free
dimensions, 2 generations); ``schoenflies design`` runs the full one. Needs the ``scale``
extra: ``pip install "schoenflies[scale]"``.

    python examples/sweep_and_design.py --out out
"""

from __future__ import annotations

import argparse
from pathlib import Path

import schoenflies as sf
from schoenflies.design import write_design


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out", help="directory for the Parquet file and figures")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address (optional)")
    args = parser.parse_args()
    out = Path(args.out)

    robot = sf.Robot.prototype()
    cycle = sf.pick_and_place_cycle(cpm=120, robot=robot)
    spec = {"inertia.payload": [0.0, 1.0, 2.0], "controller.kp": [500.0, 955.0]}
    res = sf.sweep(robot, cycle, spec, client=args.scheduler)
    for _, row in res.table.iterrows():
        print(
            f"payload {row['inertia.payload']:.1f} kg, kp {row['controller.kp']:.0f} 1/s^2: "
            f"peak torque {row['max_peak_tau_Nm']:.2f} N m, "
            f"IAE {row['iae_rad_s']:.3e} rad s"
        )
    path = res.save(out / "sweep")
    print(f"wrote {path} ({len(res.table)} runs, {res.meta['engine']})")

    base = robot.params
    fixed = {
        "base_half_x": (0.28, 0.28),
        "base_half_y": (0.114, 0.114),
        "platform_radius": (base["geometry.r"],) * 2,
        "lead": (0.05, 0.05),
    }
    design = sf.optimize_design(
        sf.DesignTask(cpm=120.0, payload=1.0),
        bounds={"arm_length": (0.2, 0.4), "link_length": (0.5, 0.75), **fixed},
        maxiter=2,
        popsize=4,
        client=args.scheduler,
    )
    print(design.summary())
    print(f"Pareto front: {len(design.front)} designs (peak torque [N m] vs workspace [L])")
    for p in write_design(design, out / "design"):
        print(f"wrote {p}")


if __name__ == "__main__":
    main()
