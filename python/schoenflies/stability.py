"""The stability certificate of the periodic closed loop: its Floquet multipliers.

With ``x`` the whole loop state at the start of a cycle (the plant's pose and pose rate, the
controller's state such as the PID integral, the sensor's previous angles, velocity filter and
delay line, the actuator's delay line) and ``F`` the one-cycle map of the loop tracking the
trajectory repeated, the periodic orbit is ``x* = F(x*)`` and the multipliers are the
eigenvalues of ``dF/dx`` at ``x*``. The loop is stable when every ``|mu| < 1``; a small
perturbation of the orbit shrinks by the spectral radius per cycle. The core finds the orbit
by Newton shooting and the Jacobian by finite differences of the native one-cycle map (the
one loop of :func:`schoenflies.simulate`), after an Anderson-accelerated iteration that brings
the shooting's start near the orbit; noise and encoder quantisation are off.
``docs/stability.md`` has the method and the checks against theory.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _checks, _core
from .control import Controller
from .errors import ParameterError

__all__ = ["StabilityResult", "stability"]

Array = np.ndarray

#: The options of :func:`schoenflies.simulate` that :func:`stability` does not take: it maps
#: one cycle of the trajectory, and it runs the built-in plants.
_NOT_TAKEN = ("cycles", "mujoco_timestep")


@dataclass(frozen=True, eq=False)
class StabilityResult:
    """The Floquet multipliers of a periodic closed loop (:func:`stability`).

    Attributes:
        multipliers: complex (n,), sorted by modulus, largest first.
        spectral_radius: ``max |mu|`` (the factor by which a perturbation shrinks per cycle).
        state_names: name and SI unit of every loop-state value, e.g. ``"plant.x [m]"``,
            ``"law.integral_e_1 [rad s]"``, ``"sensor.delay1.theta_2 [rad]"``.
        orbit: the periodic orbit's state at the start of a cycle (n,) [SI, as named].
        residual: ``max_i |F(x*) - x*|_i / s_i`` at the orbit found (natural units ``s_i``:
            1 mm, 1 mrad, 10 mm/s, 10 mrad/s, 1e-4 rad s, 0.1 N m).
        cycle_duration_s: the trajectory's period [s].
        period_s: the control period (continuous time: the integration step) [s].
        steps: periods per cycle.
        cycle_runs: one-cycle runs the analysis did.
        iterations: Newton steps.
        jacobian: ``dF/dx`` (n, n) in natural units (``J_ij s_j / s_i``).
        scales: the natural units ``s_i`` (n,) [SI].
        jacobian_at_orbit: the Jacobian was evaluated at the orbit (False: kept from a
            point within 0.1 natural units of it, where the accelerated iteration left the
            shooting's start; the multipliers then differ from those at the orbit by less
            than the differences' own error, see ``docs/stability.md``).
        noise_off: the options that were turned off for the certificate (``angle_noise``,
            ``encoder_counts``, ``torque_noise``): the multipliers are those of the noise-free
            loop.
        saturation: per joint, clipped samples in the orbit's cycle (4,); a loop saturating
            on its orbit has a non-smooth map.
        clip_mismatch: the actuator's clip flags at the cycle's end differ from those at its
            start: the orbit is not periodic in this discrete part (the anti-windup input) and
            the certificate does not hold there.
        wall_time_s: wall time of the analysis [s].
        options: the run's options as :func:`schoenflies.simulate` records them.
    """

    multipliers: Array
    spectral_radius: float
    state_names: tuple[str, ...]
    orbit: Array
    residual: float
    cycle_duration_s: float
    period_s: float
    steps: int
    cycle_runs: int
    iterations: int
    jacobian: Array
    scales: Array
    jacobian_at_orbit: bool
    noise_off: tuple[str, ...]
    saturation: Array
    clip_mismatch: bool
    wall_time_s: float
    options: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def stable(self) -> bool:
        """Every multiplier inside the unit circle."""
        return bool(self.spectral_radius < 1.0)

    def settle_cycles(self, tol: float = 0.01) -> float:
        """Cycles for a small perturbation of the orbit to shrink by ``tol`` (0 < tol < 1):
        ``ceil(log tol / log rho)``; ``inf`` if the loop is not stable, 1 if ``rho = 0``."""
        tol = _checks.real("tol", tol, positive=True)
        if not tol < 1.0:
            raise ParameterError(f"tol = {tol!r}: must be in (0, 1)", key="tol", value=tol)
        rho = self.spectral_radius
        if rho >= 1.0:
            return math.inf
        if rho == 0.0:
            return 1.0
        return float(max(1, math.ceil(math.log(tol) / math.log(rho) - 1e-12)))

    def summary(self) -> str:
        """A few lines with units."""
        n = len(self.state_names)
        parts: dict[str, int] = {}
        for name in self.state_names:
            head = name.split(".", 1)[0]
            parts[head] = parts.get(head, 0) + 1
        rho = self.spectral_radius
        settle = self.settle_cycles()
        if self.stable:
            verdict = (
                f"stable: a perturbation shrinks to 1 % in {settle:.0f} cycles "
                f"({settle * self.cycle_duration_s:.3g} s)"
            )
        else:
            verdict = "UNSTABLE: a perturbation of the orbit grows"
        mods = ", ".join(f"{abs(m):.4g}" for m in self.multipliers[:8])
        more = f" (+{n - 8} more)" if n > 8 else ""
        lines = [
            f"Floquet multipliers of the periodic loop: cycle {self.cycle_duration_s:g} s, "
            f"{self.steps} periods of {self.period_s * 1e3:.4g} ms, {n} state values "
            f"({', '.join(f'{k} {v}' for k, v in parts.items())})",
            f"  spectral radius rho = {rho:.4g} per cycle: {verdict}",
            f"  |mu|, largest first: {mods}{more}",
            f"  orbit: {self.iterations} Newton step(s), {self.cycle_runs} cycle runs, "
            f"residual {self.residual:.2e} (natural units), {self.wall_time_s * 1e3:.0f} ms",
        ]
        if self.noise_off:
            lines.append(f"  noise off for the certificate: {', '.join(self.noise_off)}")
        if np.any(self.saturation):
            lines.append(
                f"  the orbit saturates ({int(np.sum(self.saturation))} clipped joint samples "
                "per cycle): the map is not smooth there"
            )
        if self.clip_mismatch:
            lines.append(
                "  the clip flags at the cycle's end differ from its start: the orbit is not "
                "periodic in the anti-windup input, the certificate does not hold"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()


def stability(
    robot: Any,
    trajectory: Any,
    controller: Controller | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    strict: bool = False,
    **simulate_options: Any,
) -> StabilityResult:
    """The Floquet multipliers of the periodic closed loop of :func:`schoenflies.simulate`
    with ``trajectory`` repeated (one native call, GIL released).

    Args:
        robot, trajectory, controller: as :func:`schoenflies.simulate`; the trajectory must be
            closed (end pose and velocity those of the start) and last a whole number of
            control periods (in continuous time, of sample periods).
        progress: ``progress(cycle runs done, estimated total)``, called about every 50 ms
            while the analysis runs (a progress bar).
        strict: no accelerated iteration before the shooting, and the Jacobian always
            evaluated at the orbit itself (about twice the cycle runs; the default's
            multipliers agree with it within the differences' own error,
            ``docs/stability.md``).
        **simulate_options: the keywords of :func:`schoenflies.simulate` (checked by it) but
            ``cycles`` and ``mujoco_timestep``. ``initial_offset`` offsets the start of the
            warm-up cycle. Noise and encoder quantisation are turned off for the certificate
            (:attr:`StabilityResult.noise_off`); delays and velocity estimators stay, as state.

    Raises:
        ParameterError: a bad option (naming it); key ``trajectory`` for a trajectory that is
            not closed, ``control_rate``/``sample_rate`` when the cycle is not a whole number of
            periods, ``plant`` for a plant written in Python or MuJoCo, ``controller`` for a
            controller written in Python (neither exposes its state).
        PeriodicOrbitError: no periodic orbit found (a cycle run diverged, or the shooting did
            not converge): ``.growth``, ``.residual``, ``.time``, ``.value``.
        KeyboardInterrupt: Ctrl-C (stops within about 50 ms).
    """
    from .simulation import _prepare, simulate_defaults

    defaults = simulate_defaults()
    for key in simulate_options:
        if key in _NOT_TAKEN:
            raise ParameterError(
                f"{key}: stability maps one cycle of the trajectory on a built-in plant; "
                f"it takes the options of simulate but {', '.join(_NOT_TAKEN)}",
                key=key,
            )
        if key not in defaults or key == "controller":
            raise ParameterError(f"stability() got an unknown option {key!r}", key=key)
    if not isinstance(strict, bool | np.bool_):
        raise ParameterError(f"strict = {_checks.show(strict)} must be True or False", key="strict")
    if progress is not None and not callable(progress):
        raise ParameterError(
            f"progress = {_checks.show(progress)} must be callable", key="progress"
        )
    if controller is not None and isinstance(controller, Controller) and not controller.is_native:
        raise ParameterError(
            f"controller = {type(controller).__name__} is written in Python: it has no state "
            "the analysis can set and read; use a built-in controller",
            key="controller",
        )
    plant = simulate_options.get("plant", "rigid")
    if not (isinstance(plant, str) and plant in ("rigid", "lumped")):
        raise ParameterError(
            f"plant = {_checks.show(plant)}: the stability analysis runs the built-in plants "
            "'rigid' and 'lumped' (a plant written in Python or MuJoCo has no state it can set)",
            key="plant",
        )
    kw = {k: v for k, v in defaults.items() if k != "controller"} | simulate_options
    kw["cycles"] = 1
    p = _prepare(robot, trajectory, controller, **kw)
    span = float(trajectory.duration)
    t0 = float(trajectory.t[0])
    p0, v0, _ = trajectory.sample(t0)
    p1, v1, _ = trajectory.sample(t0 + span)
    gap = float(max(np.max(np.abs(p1 - p0)), np.max(np.abs(v1 - v0))))
    if not gap <= 1e-9:
        raise ParameterError(
            f"trajectory: not closed (its end pose or velocity differs from its start by "
            f"{gap:.3g} m, rad, m/s or rad/s): a periodic orbit needs a cycle that repeats",
            key="trajectory",
            value=gap,
        )
    period = float(p.core["period"])
    steps = int(p.core["steps"])
    rate_key = "control_rate" if p.options["control_rate"] is not None else "sample_rate"
    if abs(span / period - steps) > 1e-6:
        raise ParameterError(
            f"{rate_key} = {1.0 / period:g} Hz: the cycle ({span:g} s) is {span / period:.6g} "
            "periods, not a whole number; the periodic loop needs one",
            key=rate_key,
            value=1.0 / period,
        )
    method = dict(extrapolate=0, reuse_tolerance=0.0) if strict else {}
    raw = _core.stability(p.model, p.ctrl, *p.reference, progress=progress, **method, **p.core)
    mult = np.asarray(raw["multipliers_re"]) + 1j * np.asarray(raw["multipliers_im"])
    names = tuple(f"{n} [{u}]" for n, u in zip(raw["names"], raw["units"], strict=True))
    if progress is not None:
        progress(int(raw["cycle_runs"]), int(raw["cycle_runs"]))
    options = dict(p.options)
    options["cycles"] = 1
    return StabilityResult(
        multipliers=mult,
        spectral_radius=float(raw["spectral_radius"]),
        state_names=names,
        orbit=np.asarray(raw["orbit"]),
        residual=float(raw["residual"]),
        cycle_duration_s=span,
        period_s=period,
        steps=int(raw["steps"]),
        cycle_runs=int(raw["cycle_runs"]),
        iterations=int(raw["iterations"]),
        jacobian=np.asarray(raw["jacobian"]),
        scales=np.asarray(raw["scales"]),
        jacobian_at_orbit=bool(raw["jacobian_at_orbit"]),
        noise_off=tuple(raw["noise_off"]),
        saturation=np.asarray(raw["saturation"]).astype(np.int64),
        clip_mismatch=bool(raw["clip_mismatch"]),
        wall_time_s=float(raw["wall_time_s"]),
        options=options,
    )
