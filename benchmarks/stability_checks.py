"""The accuracy tables of docs/stability.md: the Floquet certificate against linear theory
and against long simulations (accuracy, not timing: the machine's load does not matter).

    python benchmarks/stability_checks.py

Prints two Markdown tables:

1. Perfect model, continuous time: the spectral radius against ``exp(p D)`` of the slowest
   closed-loop pole ``p`` of ``s^2 + kd s + kp``.
2. Sampled loops, their state parts and drives: the spectral radius against the per-cycle
   decay (or growth) of a long ``sf.simulate`` (the paper's gains on the lumped model, the
   unstable PID, delays and a filter, a loop near its delay margin, the robot's drive).
3. The default method (Anderson-accelerated start, the Jacobian kept within 0.1 natural
   units of the orbit) against ``strict=True`` (the Jacobian at the orbit itself), beside the
   forward differences' own error (the multipliers with a step of 1e-5 instead of 1e-4).
"""

from __future__ import annotations

import math

import numpy as np

import schoenflies as sf
from schoenflies import ComputedTorque, PIDComputedTorque

#: Exact sensors, no delay, no noise, no torque limit.
IDEAL = dict(drive="ideal", torque_limits=np.inf)


def slow_pole(kp: float, kd: float) -> complex:
    return complex(max(np.roots([1.0, kd, kp]), key=lambda p: p.real))


def cycle_start_decay(res, sim, first: int, last: int) -> float:
    """``(d_last / d_first)^(1 / (last - first))``, ``d_k`` the largest deviation of the
    plant state at the start of cycle ``k`` from the orbit, in natural units."""
    n = res.steps
    x = np.hstack([sim.pose[::n], sim.pose_dot[::n]])
    d = np.max(np.abs((x - res.orbit[:8]) / res.scales[:8]), axis=1)
    return float((d[last] / d[first]) ** (1.0 / (last - first)))


def envelope_decay(res, sim, cycles: int, first: int, last: int) -> float:
    """``exp`` of the least-squares slope of ``log e_k`` over cycles ``first..last``,
    ``e_k`` the largest joint-angle deviation within cycle ``k`` from the run's last cycle
    (for a complex dominant multiplier, whose cycle-start samples oscillate)."""
    n = res.steps
    theta = np.asarray(sim.theta)
    settled = theta[-n - 1 :]
    e = np.array([np.max(np.abs(theta[c * n : (c + 1) * n + 1] - settled)) for c in range(cycles)])
    k = np.arange(first, last + 1)
    return math.exp(np.polyfit(k, np.log(e[k]), 1)[0])


def perfect_model_table(robot: sf.Robot, cyc) -> None:
    print("| kp [1/s^2] | kd [1/s] | slow pole p [1/s] | exp(p D) | spectral radius | cycle runs |")
    print("|---|---|---|---|---|---|")
    for kp, kd in [(955.0, 1000.0), (100.0, 25.0), (100.0, 4.0), (1e4, 200.0)]:
        ctrl = ComputedTorque(kp=kp, kd=kd, lam=0.0, model="rigid", friction="params")
        res = sf.stability(
            robot, cyc, ctrl, plant="rigid", plant_friction="params", control_rate=None, **IDEAL
        )
        p = slow_pole(kp, kd)
        want = math.exp(p.real * cyc.duration)
        pole = f"{p.real:.4g}" + (f" +/- {abs(p.imag):.3g} i" if p.imag else "")
        print(
            f"| {kp:g} | {kd:g} | {pole} | {want:.6g} | {res.spectral_radius:.6g} | "
            f"{res.cycle_runs} |"
        )


def simulation_table(robot: sf.Robot, cyc) -> None:
    print(
        "| controller and drive | state values | spectral radius | long simulation | cycle runs |"
    )
    print("|---|---|---|---|---|")
    offset = [1e-3, 0.0, 0.0, 0.0]

    def row(label: str, res, got: float, how: str) -> None:
        print(
            f"| {label} | {len(res.state_names)} | {res.spectral_radius:.4f} | "
            f"{got:.4f} ({how}) | {res.cycle_runs} |"
        )

    ct = ComputedTorque()
    res = sf.stability(robot, cyc, ct, **IDEAL)
    sim = sf.simulate(robot, cyc, ct, cycles=20, initial_offset=offset, **IDEAL)
    row(
        "`ComputedTorque()` (paper: lumped, 955 / 1000 / 0.5), ideal drive, 4 kHz",
        res,
        cycle_start_decay(res, sim, 3, 15),
        "cycles 3-15",
    )

    pid = PIDComputedTorque(kp=1e4, kd=200.0, lam=0.0, ki=1e5)
    res = sf.stability(robot, cyc, pid, **IDEAL)
    sim = sf.simulate(robot, cyc, pid, cycles=25, max_error=3.0, **IDEAL)
    row(
        "`PIDComputedTorque(kp=1e4, kd=200, lam=0, ki=1e5)`, ideal drive",
        res,
        cycle_start_decay(res, sim, 8, 20),
        "cycles 8-20",
    )

    kw = IDEAL | dict(velocity_estimator="filtered", velocity_cutoff=400.0, sensor_delay=1, delay=1)
    res = sf.stability(robot, cyc, ct, **kw)
    sim = sf.simulate(robot, cyc, ct, cycles=20, initial_offset=offset, **kw)
    row(
        "`ComputedTorque()`, filtered velocity 400 Hz, sensor delay 1, computation delay 1",
        res,
        cycle_start_decay(res, sim, 3, 15),
        "cycles 3-15",
    )

    # Near the delay margin: the dominant multiplier is the delay lines' (the plant alone,
    # without delays, has rho < 0.05 here).
    short = sf.pick_and_place_cycle(robot=robot, cpm=600.0, length=0.05, height=0.01)
    near = ComputedTorque(kp=130.0**2 / 4, kd=130.0, lam=0.0, model="rigid", friction="params")
    base = IDEAL | dict(control_rate=500.0, plant_friction="params")
    kw = base | dict(sensor_delay=2, delay=2)
    res = sf.stability(robot, short, near, **kw)
    plain = sf.stability(robot, short, near, **base)
    sim = sf.simulate(robot, short, near, cycles=40, initial_offset=offset, **kw)
    row(
        "`ComputedTorque(kp=4225, kd=130, lam=0, model='rigid')`, 500 Hz, sensor delay 2, "
        f"computation delay 2, 0.1 s cycle (50 mm; without the delays rho = "
        f"{plain.spectral_radius:.4f})",
        res,
        envelope_decay(res, sim, 40, 8, 24),
        "fit over cycles 8-24",
    )

    # The robot's drive (sf.stability's default), its noise and quantisation off as in the
    # certificate, the robot's torque limits.
    res = sf.stability(robot, cyc, ct)
    quiet = dict(encoder_counts=None, angle_noise=0.0, torque_noise=0.0)
    sim = sf.simulate(robot, cyc, ct, cycles=20, initial_offset=offset, **quiet)
    row(
        "`ComputedTorque()`, the prototype's `[drive]` (default; noise off)",
        res,
        cycle_start_decay(res, sim, 3, 15),
        "cycles 3-15",
    )


def nearest_gap(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance from a multiplier of ``a`` to the nearest of ``b``."""
    return float(max(np.min(np.abs(b - z)) for z in a))


def method_table(robot: sf.Robot, cyc) -> None:
    # The difference step is not a public option: the core's binding takes it.
    from schoenflies import _core
    from schoenflies.simulation import _prepare, simulate_defaults

    short = sf.pick_and_place_cycle(robot=robot, cpm=600.0, length=0.05, height=0.01)
    near = ComputedTorque(kp=130.0**2 / 4, kd=130.0, lam=0.0, model="rigid", friction="params")
    filt = dict(velocity_estimator="filtered", velocity_cutoff=400.0, sensor_delay=1, delay=1)
    cases = [
        ("`ComputedTorque()`, ideal drive", cyc, ComputedTorque(), IDEAL),
        ("`ComputedTorque()`, the prototype's `[drive]`", cyc, ComputedTorque(), {}),
        ("the same, lumped plant", cyc, ComputedTorque(), dict(plant="lumped")),
        ("`ComputedTorque()`, filter 400 Hz, delays 1 + 1", cyc, ComputedTorque(), IDEAL | filt),
        (
            "`ComputedTorque(kp=100, kd=20, lam=0)`, `[drive]` (complex pair)",
            cyc,
            ComputedTorque(kp=100.0, kd=20.0, lam=0.0),
            {},
        ),
        (
            "`ComputedTorque(kp=1.6e5, kd=800, lam=0)`, `[drive]`",
            cyc,
            ComputedTorque(kp=1.6e5, kd=800.0, lam=0.0),
            {},
        ),
        (
            "unstable PID of table 2, ideal drive",
            cyc,
            PIDComputedTorque(kp=1e4, kd=200.0, lam=0.0, ki=1e5),
            IDEAL,
        ),
        (
            "near the delay margin (table 2)",
            short,
            near,
            IDEAL | dict(control_rate=500.0, plant_friction="params", sensor_delay=2, delay=2),
        ),
        (
            "`ComputedTorque()`, `[drive]`, 245 cycles/min (the orbit saturates)",
            sf.pick_and_place_cycle(robot=robot, cpm=240000.0 / 980.0),
            ComputedTorque(),
            {},
        ),
    ]
    print(
        "| loop | spectral radius (strict) | default: rho - strict | default: largest multiplier "
        "gap | step 1e-5: rho - strict | step 1e-5: largest gap | cycle runs: strict -> default |"
    )
    print("|---|---|---|---|---|---|---|")
    defaults = {k: v for k, v in simulate_defaults().items() if k != "controller"}
    for name, c, ctrl, opt in cases:
        fast = sf.stability(robot, c, ctrl, **opt)
        exact = sf.stability(robot, c, ctrl, strict=True, **opt)
        p = _prepare(robot, c, ctrl, **(defaults | opt | dict(cycles=1)))
        fine = _core.stability(
            p.model, p.ctrl, *p.reference, extrapolate=0, reuse_tolerance=0.0, step=1e-5, **p.core
        )
        fine_mu = np.asarray(fine["multipliers_re"]) + 1j * np.asarray(fine["multipliers_im"])
        print(
            f"| {name} | {exact.spectral_radius:.6f} | "
            f"{fast.spectral_radius - exact.spectral_radius:+.1e} | "
            f"{nearest_gap(fast.multipliers, exact.multipliers):.1e} | "
            f"{fine['spectral_radius'] - exact.spectral_radius:+.1e} | "
            f"{nearest_gap(fine_mu, exact.multipliers):.1e} | "
            f"{exact.cycle_runs} -> {fast.cycle_runs} |"
        )


def main() -> None:
    robot = sf.Robot.prototype()
    cyc = sf.pick_and_place_cycle(robot=robot)
    print(f"schoenflies {sf.__version__}: prototype, pick_and_place_cycle (D = {cyc.duration} s)")
    print()
    perfect_model_table(robot, cyc)
    print()
    simulation_table(robot, cyc)
    print()
    method_table(robot, cyc)


if __name__ == "__main__":
    main()
