"""Tuning for the robot: the gains of a built-in control law for the periodic steady state on
the robot's drive, over a payload range and several noise seeds, with a stability
certificate (``docs/tuning.md``).

:func:`schoenflies.optimize_gains` is the paper's Eq. 26: one cycle from rest, exact sensors,
the paper's box. :func:`tune` asks what a controls engineer asks of the controller they would
run:

- **Objective**: the periodic steady state. Every candidate runs the cycle ``cycles`` times
  back to back (from the Floquet multipliers of a reference candidate: the cycles a
  perturbation needs to shrink to ``settle_tol``, bounded) on the robot's drive (encoder,
  velocity estimator, delays, torque noise), for every payload of ``payloads`` (the plant's;
  the controller's model keeps the nominal one) and every noise seed; the objective is
  judged on the **last** cycle: the worst peak position error [mm] plus the worst peak
  orientation error times the robot's characteristic length [mm] over all those runs.
- **Constraints**: spectral radius of the periodic loop (:func:`schoenflies.stability`)
  ``<= max_spectral_radius`` at every payload; no saturated sample and
  ``peak |tau| <= (1 - torque_reserve) torque_max`` in the steady-state cycle of every run;
  optionally the RMS feedback torque (the torque beyond the plant's inverse dynamics along
  the reference) ``<= rms_feedback_budget`` [N m].
- **Search box from the drive, not the paper**: the gains are parametrised by a closed-loop
  bandwidth ``w`` [rad/s] and damping ``zeta``: ``kp = w^2``, ``kd = 2 zeta w`` for computed
  torque (for the PD laws, in N m/rad, both times the mean joint inertia of the lumped model
  at home, :func:`~schoenflies.control.torque_gains`), and for PID computed torque
  ``ki = kp w_i`` with ``w_i <= r_i w`` (``r_i = 0.5`` with ``zeta >= 0.5`` keeps ``ki`` at
  half the Routh-Hurwitz bound ``kp kd`` or less). ``w`` is bounded above where the drive's
  delay (sensor and computation delay plus half a period of the zero-order hold) and its
  velocity filter together lag by ``phase_budget`` rad, and where the derivative action on
  one encoder count (the velocity estimator's response to it) would exceed ``noise_share``
  of the torque limit; below by ``w_max / 40``.
- **Search**: scipy's differential evolution (seeded, small budget), every generation one
  :func:`schoenflies.simulate_batch` (one native call on all cores). The best candidates are
  then checked in order: Floquet multipliers at every payload, a steady-state run of
  ``settle_cycles`` cycles; the first that meets every constraint is returned. ``tune``
  never returns a controller whose loop is not stable: if no candidate passes,
  :class:`~schoenflies.errors.TuningError` names the constraint and the numbers.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _checks, _core
from .errors import ParameterError, SchoenfliesError, SimulationDivergedError, TuningError

if TYPE_CHECKING:
    from .robot import Robot
    from .trajectory import CartesianTrajectory

__all__ = ["DriveModel", "TuningResult", "search_box", "tune"]

#: Penalty of an infeasible candidate (far above any steady-state error in mm).
PENALTY = 1e4
#: Bounds of the search's cycle count and of the final check's.
MIN_CYCLES, MAX_SEARCH_CYCLES, MAX_CYCLES = 3, 8, 40
#: Candidates checked for stability (in order of the objective) before giving up.
MAX_CHECKS = 6


@dataclass(frozen=True)
class DriveModel:
    """The drive entries the tuning uses (the robot file's ``[drive]`` section, SI, as
    :func:`schoenflies.simulate` resolves it; ``entries`` the resolved leaf -> value).

    Attributes:
        control_rate [Hz]; encoder_counts [counts/rev] (``None``: exact angles);
        velocity_estimator (``"exact"``, ``"difference"``, ``"filtered"``); velocity_cutoff
        [Hz] (filtered only); sensor_delay, computation_delay [control periods];
        torque_noise [N m], angle_noise [rad] (std of white noise).
    """

    control_rate: float
    encoder_counts: int | None
    velocity_estimator: str
    velocity_cutoff: float | None
    sensor_delay: int
    computation_delay: int
    torque_noise: float
    angle_noise: float
    entries: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def delay_s(self) -> float:
        """Dead time of the loop [s]: sensor + computation delay + half a period (hold)."""
        return (self.sensor_delay + self.computation_delay + 0.5) / self.control_rate

    @property
    def velocity_quantum(self) -> float:
        """The velocity estimate's peak response to one encoder count [rad/s] (0 with exact
        angles or velocities): ``q f_s`` for the backward difference, ``q f_s a`` through the
        first-order filter (``a = 1 - exp(-2 pi f_c / f_s)``, its first step)."""
        if self.encoder_counts is None or self.velocity_estimator == "exact":
            return 0.0
        q = 2.0 * math.pi / self.encoder_counts
        v = q * self.control_rate
        if self.velocity_estimator == "filtered" and self.velocity_cutoff is not None:
            v *= 1.0 - math.exp(-2.0 * math.pi * self.velocity_cutoff / self.control_rate)
        return v

    def phase_lag(self, w: float) -> float:
        """Phase lag of the drive at ``w`` [rad/s] [rad]: dead time and velocity filter."""
        lag = w * self.delay_s
        if self.velocity_estimator == "filtered" and self.velocity_cutoff is not None:
            lag += math.atan(w / (2.0 * math.pi * self.velocity_cutoff))
        return lag

    def simulate_options(self) -> dict[str, Any]:
        """The keywords of :func:`schoenflies.simulate` that run this drive: ``drive=`` the
        resolved ``[drive]`` entries."""
        return {"drive": dict(self.entries)}

    def summary(self) -> dict[str, Any]:
        """Plain values with units in the keys (JSON)."""
        return {
            "control_rate_Hz": self.control_rate,
            "encoder_counts": self.encoder_counts,
            "velocity_estimator": self.velocity_estimator,
            "velocity_cutoff_Hz": self.velocity_cutoff,
            "sensor_delay_periods": self.sensor_delay,
            "computation_delay_periods": self.computation_delay,
            "torque_noise_Nm": self.torque_noise,
            "angle_noise_rad": self.angle_noise,
        }


def drive_model(robot: Any, drive: str | Mapping[str, Any] = "robot") -> DriveModel:
    """The drive of ``drive`` as :func:`schoenflies.simulate` resolves it: ``"robot"`` (the
    robot file's ``[drive]`` section), ``"ideal"`` (exact sensing, no delay or noise, at the
    robot's control rate) or a dict of ``[drive]`` entries over the robot's. Unknown keys and
    bad values are :class:`ParameterError` naming them (``drive.<entry>``)."""
    from . import _drive

    flat = robot.params
    robot_drive = {leaf: flat[f"drive.{leaf}"] for leaf in _drive.OPTION_LEAF.values()}
    entries, _ = _drive.resolve(robot_drive, drive, {})
    counts = int(entries["encoder_counts"])
    est = str(entries["velocity_estimator"])
    cutoff = float(entries["velocity_cutoff"])
    return DriveModel(
        control_rate=float(entries["control_rate"]),
        encoder_counts=None if counts == 0 else counts,
        velocity_estimator=est,
        velocity_cutoff=cutoff if est == "filtered" else None,
        sensor_delay=int(entries["sensor_delay"]),
        computation_delay=int(entries["computation_delay"]),
        torque_noise=float(entries["torque_noise"]),
        angle_noise=float(entries["angle_noise"]),
        entries=dict(entries),
    )


# --------------------------------------------------------------------------------------------
# The search box
# --------------------------------------------------------------------------------------------

#: Laws whose gains are computed-torque gains (kp in 1/s^2, by the core's registry); the others
#: are PD gains on torque.
_CT_LAWS = tuple(
    law
    for law, (_, gains) in _core.control_laws().items()
    if ("kp", "1/s^2") in {(name, unit) for name, unit, _ in gains}
)


@dataclass(frozen=True)
class SearchBox:
    """The box of the search: bandwidth ``w`` [rad/s] in ``(w_min, w_max)``, damping ``zeta``
    in ``(zeta_min, zeta_max)``, and for PID computed torque the integral corner ``w_i / w`` in
    ``(0, ri_max)``; ``inertia`` [kg m^2] the scale of the PD laws' gains (1 for computed
    torque); ``why`` says which drive entry set ``w_max``."""

    law: str
    w_min: float
    w_max: float
    zeta_min: float
    zeta_max: float
    ri_max: float
    inertia: float
    kd_max: float
    why: str

    @property
    def names(self) -> tuple[str, ...]:
        return ("log_w", "u", "ri") if self.law == "pid_computed_torque" else ("log_w", "u")

    def bounds(self) -> list[tuple[float, float]]:
        """Bounds of the search variables: ``log w``, ``u`` in [0, 1] (the damping's place
        between ``zeta_min`` and :meth:`zeta_top` at that ``w``) and, for PID, ``ri``."""
        b = [(math.log(self.w_min), math.log(self.w_max)), (0.0, 1.0)]
        if self.law == "pid_computed_torque":
            b.append((0.0, self.ri_max))
        return b

    def zeta_top(self, w: float) -> float:
        """The largest damping at ``w`` [rad/s]: ``zeta_max``, or lower where the derivative
        gain ``2 zeta w`` reaches the noise floor ``kd_max``."""
        return max(self.zeta_min, min(self.zeta_max, self.kd_max / (2.0 * w)))

    def w_zeta(self, x: Sequence[float]) -> tuple[float, float]:
        """Bandwidth [rad/s] and damping at the search variables ``x``."""
        w = math.exp(float(x[0]))
        return w, self.zeta_min + float(x[1]) * (self.zeta_top(w) - self.zeta_min)

    def gains(self, x: Sequence[float]) -> dict[str, float]:
        """The law's gains at the search variables ``x``."""
        w, zeta = self.w_zeta(x)
        kp, kd = w * w, 2.0 * zeta * w
        g = {"kp": kp * self.inertia, "kd": kd * self.inertia}
        if self.law == "pid_computed_torque":
            g["ki"] = kp * float(x[2]) * w
        return g

    def summary(self) -> dict[str, Any]:
        return {
            "w_rad_s": [self.w_min, self.w_max],
            "zeta": [self.zeta_min, self.zeta_max],
            "w_i_over_w": [0.0, self.ri_max] if self.law == "pid_computed_torque" else None,
            "gain_scale_kg_m2": self.inertia,
            "kd_max_noise_floor": self.kd_max,
            "w_max_set_by": self.why,
        }


def search_box(
    robot: Any,
    law: str,
    drive: DriveModel,
    *,
    phase_budget: float = 0.35,
    noise_share: float = 0.1,
    zeta: tuple[float, float] = (0.5, 3.0),
) -> SearchBox:
    """The search box of ``law`` from the drive (see the module): ``w_max`` the smallest of
    the bandwidth where the drive lags by ``phase_budget`` [rad] and the one where the
    derivative action on one encoder count reaches ``noise_share`` of the smallest torque
    limit at ``zeta_min``; ``w_min = w_max / 40``."""
    phase_budget = _checks.real("phase_budget", phase_budget, positive=True, unit="rad")
    if phase_budget >= math.pi / 2:
        raise ParameterError(
            f"phase_budget = {phase_budget} rad must be below pi/2", key="phase_budget"
        )
    noise_share = _checks.real("noise_share", noise_share, positive=True)
    z_lo = _checks.real("zeta[0]", zeta[0], positive=True)
    z_hi = _checks.real("zeta[1]", zeta[1], positive=True)
    if z_hi < z_lo:
        raise ParameterError(f"zeta = {zeta}: need low <= high", key="zeta", value=zeta)
    # The bandwidth where the drive's lag reaches the budget (the lag grows with w).
    lo, hi = 0.0, 1.0
    while drive.phase_lag(hi) < phase_budget:
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if drive.phase_lag(mid) < phase_budget else (lo, mid)
    w_phase = lo
    theta = robot.inverse_kinematics(robot.home)
    m = robot.dynamics_terms(theta, np.zeros(4), model="lumped", pose=robot.home).M
    m_max = float(np.max(np.diag(m)))
    inertia = 1.0 if law in _CT_LAWS else float(np.mean(np.diag(m)))
    tau_min = float(np.min(robot.torque_limits))
    vq = drive.velocity_quantum
    # Derivative torque on one count: m_max kd vq (computed torque) <= noise_share tau_max.
    kd_max = math.inf if vq == 0.0 else noise_share * tau_min / (m_max * vq)
    w_noise = kd_max / (2.0 * z_lo)
    w_max, why = (w_phase, "phase") if w_phase <= w_noise else (w_noise, "noise")
    return SearchBox(
        law=law,
        w_min=w_max / 40.0,
        w_max=w_max,
        zeta_min=z_lo,
        zeta_max=z_hi,
        ri_max=0.5,
        inertia=inertia,
        kd_max=kd_max,
        why=why,
    )


# --------------------------------------------------------------------------------------------
# The result
# --------------------------------------------------------------------------------------------

#: The table's metric columns (per payload and seed, over the steady-state cycle).
COLUMNS = (
    "payload_kg",
    "seed",
    "peak_position_error_mm",
    "rms_position_error_mm",
    "peak_orientation_error_deg",
    "peak_tau_Nm",
    "rms_tau_Nm",
    "rms_feedback_tau_Nm",
    "saturated_samples",
    "spectral_radius",
)


@dataclass(frozen=True, eq=False)
class TuningResult:
    """Result of :func:`tune`.

    Attributes:
        controller: the tuned built-in controller (a dataclass of :mod:`schoenflies.control`).
        stability: its :class:`~schoenflies.stability.StabilityResult` at the nominal payload.
        rows: per payload and seed, the metrics of the steady-state cycle (keys of
            :data:`COLUMNS`, units in the names): see :attr:`table`.
        front: the non-dominated candidates of the search (worst steady-state peak position
            error [mm], orientation error [deg], RMS torque [N m] or, with a budget, RMS
            feedback torque), feasible ones only: a list of dicts with the gains and those
            three numbers, sorted by position error.
        law, box (:class:`SearchBox`), drive (:class:`DriveModel`), payloads [kg], seeds,
        cycles (of the steady-state check), search_cycles, nsim (simulations run), nit
        (generations), wall_time [s], objective (of the tuned controller [mm]),
        constraints (the limits used), checked (candidates checked for stability, with why
        the rejected ones failed).
    """

    controller: Any
    stability: Any
    rows: list[dict[str, Any]]
    front: list[dict[str, Any]]
    law: str
    box: SearchBox
    drive: DriveModel
    payloads: tuple[float, ...]
    seeds: tuple[int, ...]
    cycles: int
    search_cycles: int
    nsim: int
    nit: int
    wall_time: float
    objective: float
    constraints: dict[str, Any]
    checked: list[dict[str, Any]] = field(default_factory=list)

    @property
    def table(self) -> Any:
        """:attr:`rows` as a ``pandas.DataFrame`` (with the ``batch`` extra), else a dict of
        arrays (one per column)."""
        try:
            import pandas as pd
        except ImportError:
            return {k: np.array([r[k] for r in self.rows]) for k in COLUMNS}
        return pd.DataFrame(self.rows, columns=list(COLUMNS))

    def worst(self, column: str) -> float:
        """The largest value of a column of :attr:`rows` (e.g. ``"peak_position_error_mm"``)."""
        if column not in COLUMNS:
            raise ParameterError(f"column {column!r}: expected one of {COLUMNS}", key="column")
        return float(max(r[column] for r in self.rows))

    def summary(self) -> str:
        """A plain-text summary with units."""
        c = self.controller
        gains = ", ".join(
            f"{k} = {v:.6g} [{u}]" for (k, v), u in zip(c.gains().items(), _units(c), strict=True)
        )
        s = self.stability
        lines = [
            f"tuned {self.law} on the robot's drive ({_drive_text(self.drive)})",
            f"  gains: {gains}",
            f"  spectral radius {s.spectral_radius:.4f} at the nominal payload "
            f"{self.constraints['controller_payload_kg']:g} kg, at most "
            f"{self.worst('spectral_radius'):.4f} over {self.payloads_text()} (limit "
            f"{self.constraints['max_spectral_radius']:g}); steady state judged on cycle "
            f"{self.cycles} of {self.cycles}",
            f"  worst over payloads {self.payloads_text()} and seeds {list(self.seeds)}: "
            f"peak position error {self.worst('peak_position_error_mm'):.4f} mm, "
            f"orientation {self.worst('peak_orientation_error_deg'):.4f} deg, "
            f"peak |tau| {self.worst('peak_tau_Nm'):.2f} N m, RMS tau "
            f"{self.worst('rms_tau_Nm'):.2f} N m, RMS feedback "
            f"{self.worst('rms_feedback_tau_Nm'):.2f} N m, saturated samples "
            f"{int(self.worst('saturated_samples'))}",
            f"  search: {self.nsim} simulations in {self.nit} generations, "
            f"{self.wall_time:.1f} s; box w = {self.box.w_min:.4g}..{self.box.w_max:.4g} "
            f"rad/s (upper end set by the drive's {self.box.why}), zeta = "
            f"{self.box.zeta_min:g}..{self.box.zeta_max:g}",
        ]
        return "\n".join(lines)

    def payloads_text(self) -> str:
        return (
            "nominal payload"
            if len(self.payloads) == 0
            else ("/".join(f"{p:g}" for p in self.payloads) + " kg")
        )

    def to_toml(self, path: Any = None, *, robot: Any = None) -> str:
        """The controller file of the tuned controller (``controller.toml``, see
        :meth:`schoenflies.Controller.to_toml`): the gains, model and friction, the torque
        limits and payload it was tuned with, the control rate, and as comments how it was
        tuned. ``sf.Controller.from_toml`` and the C ABI's ``sf_controller_new`` read it as
        it is."""
        opts = self.constraints
        note = (
            f"schoenflies tune: {self.law} for the periodic steady state on the robot's drive\n"
            f"drive: {_drive_text(self.drive)}\n"
            f"spectral radius {self.stability.spectral_radius:.4f} (limit "
            f"{opts['max_spectral_radius']:g}) at the nominal payload\n"
            f"worst steady state over payloads {self.payloads_text()}, seeds "
            f"{list(self.seeds)}: {self.worst('peak_position_error_mm'):.4f} mm, "
            f"{self.worst('peak_orientation_error_deg'):.4f} deg, peak |tau| "
            f"{self.worst('peak_tau_Nm'):.2f} N m, saturated samples "
            f"{int(self.worst('saturated_samples'))}"
        )
        return self.controller.to_toml(
            path,
            torque_limits=opts["torque_limits_Nm"],
            payload=opts["controller_payload_kg"],
            control_rate=self.drive.control_rate,
            comment=note,
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain values (units in the keys), for JSON."""
        c = self.controller
        return {
            "law": self.law,
            "gains": c.gains(),
            "gain_units": c.gain_units(),
            "spectral_radius": float(self.stability.spectral_radius),
            "cycles": self.cycles,
            "search_cycles": self.search_cycles,
            "payloads_kg": list(self.payloads),
            "seeds": list(self.seeds),
            "drive": self.drive.summary(),
            "box": self.box.summary(),
            "constraints": {
                k: (list(map(float, v)) if isinstance(v, np.ndarray) else v)
                for k, v in self.constraints.items()
            },
            "objective_mm": self.objective,
            "rows": self.rows,
            "front": self.front,
            "simulations": self.nsim,
            "generations": self.nit,
            "wall_time_s": self.wall_time,
            "checked": self.checked,
        }


def _units(c: Any) -> list[str]:
    u = c.gain_units()
    return [u.get(k, "") for k in c.gains()]


def _drive_text(d: DriveModel) -> str:
    enc = "exact angles" if d.encoder_counts is None else f"{d.encoder_counts} counts/rev"
    vel = d.velocity_estimator + (
        f" {d.velocity_cutoff:g} Hz" if d.velocity_cutoff is not None else ""
    )
    return (
        f"{d.control_rate:g} Hz, {enc}, velocity {vel}, delay {d.sensor_delay}+"
        f"{d.computation_delay} periods, torque noise {d.torque_noise:g} N m"
    )


# --------------------------------------------------------------------------------------------
# tune
# --------------------------------------------------------------------------------------------


def _template(law: str, controller: Any) -> Any:
    """The controller whose gains are tuned: ``controller`` or the law's dataclass with its
    defaults (the PD laws with the model's gravity and friction compensation off)."""
    from .control import Controller, law_classes

    laws = _core.control_laws()
    if not isinstance(law, str) or law not in laws:
        raise ParameterError(
            f"law = {_checks.show(law)}: expected one of {', '.join(map(repr, laws))}",
            key="law",
            value=law,
        )
    names = {name for name, _, _ in laws[law][1]}
    if not {"kp", "kd"} <= names:
        raise ParameterError(
            f"law = {law!r} has no kp, kd gains to tune (its gains: {sorted(names) or 'none'})",
            key="law",
            value=law,
        )
    if controller is not None:
        if not isinstance(controller, Controller) or controller.law != law:
            raise ParameterError(
                f"controller = {controller!r}: the template must be a built-in controller of "
                f"law {law!r}",
                key="controller",
            )
        return controller
    classes = law_classes()
    if law not in classes:  # a law of the registry without a dataclass
        raise ParameterError(
            f"law = {law!r} has no dataclass in schoenflies.control to tune", key="law"
        )
    cls = classes[law]
    return cls() if law in _CT_LAWS else cls(kp=1.0, kd=1.0)


def _payloads(robot: Any, payloads: Any) -> tuple[float, ...]:
    nominal = float(robot.params["inertia.payload"])
    if payloads is None:
        return (0.0, 0.5 * nominal, nominal) if nominal > 0 else (0.0,)
    if isinstance(payloads, str | bytes) or not isinstance(payloads, Sequence | np.ndarray):
        raise ParameterError(
            f"payloads = {_checks.show(payloads)}: expected a list of payloads [kg]",
            key="payloads",
        )
    out = tuple(_checks.real("payloads", p, nonneg=True, unit="kg") for p in payloads)
    if not out:
        raise ParameterError("payloads is empty: give at least one payload [kg]", key="payloads")
    return out


def _seeds(seeds: Any) -> tuple[int, ...]:
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence | np.ndarray):
        raise ParameterError(
            f"seeds = {_checks.show(seeds)}: expected a list of noise seeds", key="seeds"
        )
    out = tuple(_checks.seed("seeds", s) for s in seeds)
    if not out:
        raise ParameterError("seeds is empty: give at least one noise seed", key="seeds")
    if len(set(out)) != len(out):
        raise ParameterError(f"seeds = {list(out)} repeats a seed", key="seeds", value=out)
    return out


def _steady(
    robot: Any,
    trajectory: Any,
    ctrls: Sequence[Any],
    payloads: tuple[float, ...],
    seeds: tuple[int, ...],
    cycles: int,
    sim: dict[str, Any],
    keep: bool,
) -> Any:
    """Every controller at every payload and seed in ONE simulate_batch, metrics over the
    last of ``cycles`` cycles. Run order: controller-major, then payload, then seed."""
    from .batch import simulate_batch

    runs = [
        {"controller": c, "plant_payload": p, "seed": s}
        for c in ctrls
        for p in payloads
        for s in seeds
    ]
    return simulate_batch(
        robot,
        trajectory,
        runs=runs,
        keep_results=keep,
        on_error="record",
        metrics_cycle=-1,
        cycles=cycles,
        **sim,
    )


def _feedforward(robot: Any, res: Any, payload: float, friction: str) -> np.ndarray:
    """The plant's inverse dynamics (rigid model) along the reference of ``res`` [N m]."""
    plant = robot.replace(payload=payload)
    return np.atleast_2d(
        plant.inverse_dynamics(
            res.theta_d,
            res.theta_dot_d,
            res.theta_ddot_d,
            model="rigid",
            friction=friction,
            pose=res.pose_d,
        )
    )


def _row(
    row: dict[str, Any], res: Any, robot: Any, payload: float, seed: int, ff_cache: dict[Any, Any]
) -> dict[str, Any]:
    """A table row from a batch row (and the run's last-cycle log, for the RMS errors and the
    feedback torque)."""
    out: dict[str, Any] = {"payload_kg": payload, "seed": seed}
    out["peak_position_error_mm"] = float(row["peak_position_error_mm"])
    out["peak_orientation_error_deg"] = float(row["peak_orientation_error_deg"])
    out["peak_tau_Nm"] = max(float(row[f"peak_tau_{j}_Nm"]) for j in range(1, 5))
    out["rms_tau_Nm"] = max(float(row[f"rms_tau_{j}_Nm"]) for j in range(1, 5))
    out["saturated_samples"] = int(sum(float(row[f"saturation_{j}"]) for j in range(1, 5)))
    out["rms_position_error_mm"] = math.nan
    out["rms_feedback_tau_Nm"] = math.nan
    if res is not None:
        last = res.cycle(-1)
        pe = last.pose_error
        out["rms_position_error_mm"] = 1e3 * float(np.max(np.sqrt(np.mean(pe[:, :3] ** 2, axis=0))))
        key = (payload, len(last.t), float(last.t[0]))
        if key not in ff_cache:
            ff_cache[key] = _feedforward(robot, last, payload, "plant")
        fb = last.tau - ff_cache[key]
        out["rms_feedback_tau_Nm"] = float(np.max(np.sqrt(np.mean(fb**2, axis=0))))
    out["spectral_radius"] = math.nan
    return out


def tune(
    robot: Robot,
    trajectory: CartesianTrajectory | None = None,
    law: str = "computed_torque",
    *,
    controller: Any = None,
    payloads: Sequence[float] | None = None,
    seeds: Sequence[int] = (0, 1),
    drive: str | Mapping[str, Any] = "robot",
    max_spectral_radius: float = 0.9,
    torque_reserve: float = 0.1,
    rms_feedback_budget: float | None = None,
    cycles: int | None = None,
    settle_tol: float = 0.01,
    maxiter: int = 8,
    popsize: int = 4,
    seed: int = 0,
    phase_budget: float = 0.35,
    noise_share: float = 0.1,
    zeta: tuple[float, float] = (0.5, 3.0),
    progress: Callable[[int, int], None] | None = None,
) -> TuningResult:
    """Tune the gains of ``law`` for the periodic steady state on the robot's drive.

    Args:
        robot: a :class:`~schoenflies.Robot` (plant and the controller's model).
        trajectory: the closed cycle to run (default: the paper's test cycle,
            :func:`~schoenflies.pick_and_place_cycle` at 120 cycles/min).
        law: a registered law with gains ``kp``, ``kd`` (``schoenflies.control.registry()``,
            e.g. ``"computed_torque"``, ``"pd"``).
        controller: the template whose gains are tuned (its model, friction, ``lam``,
            ``integral_limit`` are kept); default the law's dataclass defaults.
        payloads: the plant's payloads [kg] (default ``0``, half and all of the robot's); the
            controller's model assumes the robot's nominal payload.
        seeds: noise seeds (every payload runs every seed).
        drive: ``"robot"`` (the robot's drive), ``"ideal"`` or a dict of drive entries
            (:class:`DriveModel`).
        max_spectral_radius: the largest modulus of a Floquet multiplier accepted, in (0, 1].
        torque_reserve: share of ``torque_max`` the steady-state peak must leave free, in
            [0, 1): ``peak |tau| <= (1 - torque_reserve) torque_max``.
        rms_feedback_budget: largest RMS feedback torque [N m] of any joint (``None``: none).
        cycles: cycles per candidate in the search (default: the settle cycles of the box
            centre's multipliers to ``settle_tol``, 3 to 8).
        settle_tol: how far a perturbation must have shrunk for the steady state (relative).
        maxiter, popsize, seed: differential evolution's generations, population per
            variable and seed.
        phase_budget, noise_share, zeta: the search box (:func:`search_box`).
        progress: ``progress(done, total)`` after every generation and every check.

    Raises:
        ParameterError: a bad input (a law without gains, an empty payload range, a bad
            reserve, ...), naming it.
        TuningError: no candidate met the constraints (``key``: which; the message: the
            numbers).
    """
    from .robot import Robot as RobotClass
    from .trajectory import CartesianTrajectory as Trajectory
    from .trajectory import pick_and_place_cycle

    t_start = time.perf_counter()
    if not isinstance(robot, RobotClass):
        raise ParameterError(
            f"robot = {_checks.show(robot)} must be a schoenflies.Robot", key="robot"
        )
    if trajectory is not None and not isinstance(trajectory, Trajectory):
        raise ParameterError(
            f"trajectory = {_checks.show(trajectory)} must be a CartesianTrajectory (a closed "
            "cycle)",
            key="trajectory",
        )
    if progress is not None and not callable(progress):
        raise ParameterError(
            f"progress = {_checks.show(progress)} must be callable", key="progress"
        )
    template = _template(law, controller)
    loads = _payloads(robot, payloads)
    noise_seeds = _seeds(seeds)
    rho_max = _checks.real("max_spectral_radius", max_spectral_radius, positive=True)
    if rho_max > 1.0:
        raise ParameterError(
            f"max_spectral_radius = {rho_max} must be in (0, 1] (above 1 the loop diverges)",
            key="max_spectral_radius",
            value=rho_max,
        )
    reserve = _checks.real("torque_reserve", torque_reserve, nonneg=True)
    if reserve >= 1.0:
        raise ParameterError(
            f"torque_reserve = {reserve} must be in [0, 1) (the share of torque_max left "
            "free for the feedback)",
            key="torque_reserve",
            value=reserve,
        )
    budget = None
    if rms_feedback_budget is not None:
        budget = _checks.real("rms_feedback_budget", rms_feedback_budget, positive=True)
    settle_tol = _checks.real("settle_tol", settle_tol, positive=True)
    if settle_tol >= 1.0:
        raise ParameterError(f"settle_tol = {settle_tol} must be < 1", key="settle_tol")
    maxiter = _checks.integer("maxiter", maxiter, 1, 1000)
    popsize = _checks.integer("popsize", popsize, 2, 1000)
    seed = _checks.seed("seed", seed)
    if cycles is not None:
        cycles = _checks.integer("cycles", cycles, 2, MAX_CYCLES)
    d = drive_model(robot, drive)
    box = search_box(robot, law, d, phase_budget=phase_budget, noise_share=noise_share, zeta=zeta)
    if trajectory is None:
        trajectory = pick_and_place_cycle(cpm=120.0, robot=robot)
    sim = d.simulate_options()
    tau_max = np.asarray(robot.torque_limits, dtype=float)
    allowed = (1.0 - reserve) * float(np.min(tau_max))
    length = float(robot.params["singularity.characteristic_length"])
    nominal = float(robot.params["inertia.payload"])

    def make(x: Sequence[float]) -> Any:
        return replace(template, **box.gains(x))

    total = maxiter + 1 + 2 * MAX_CHECKS
    done = [0]

    def tick(k: int = 1) -> None:
        done[0] += k
        if progress is not None:
            progress(min(done[0], total), total)

    def rho_of(ctrl: Any, payload: float) -> Any:
        from .stability import stability

        return stability(robot, trajectory, ctrl, plant_payload=payload, **_stability_opts(sim))

    # Cycles of the search: how fast the box centre's loop forgets its start.
    centre = np.array([np.mean(b) for b in box.bounds()])
    if cycles is None:
        try:
            s0 = rho_of(make(centre), nominal)
            cycles = settle_count(s0, settle_tol, MIN_CYCLES, MAX_SEARCH_CYCLES)
        except SimulationDivergedError:  # no periodic orbit (PeriodicOrbitError) or diverged
            cycles = MAX_SEARCH_CYCLES
        cycles = min(max(cycles, MIN_CYCLES), MAX_SEARCH_CYCLES)
    search_cycles = int(cycles)

    history: list[tuple[np.ndarray, float, dict[str, float]]] = []
    nsim = [0]
    per = len(loads) * len(noise_seeds)

    def score(batch: Any, i: int) -> tuple[float, dict[str, float]]:
        """Objective and worst metrics of candidate ``i`` of a batch."""
        rows = batch.rows[i * per : (i + 1) * per]
        if any(r["status"] != "ok" for r in rows):
            bad = next(r for r in rows if r["status"] != "ok")
            if bad["status"] != SimulationDivergedError.__name__:
                raise batch.errors[int(bad["run"])]
            return PENALTY * 10.0, {"diverged": 1.0}
        pos = max(float(r["peak_position_error_mm"]) for r in rows)
        ori = max(float(r["peak_orientation_error_deg"]) for r in rows)
        peak = max(float(r[f"peak_tau_{j}_Nm"]) for r in rows for j in range(1, 5))
        rms = max(float(r[f"rms_tau_{j}_Nm"]) for r in rows for j in range(1, 5))
        sat = sum(float(r[f"saturation_{j}"]) for r in rows for j in range(1, 5))
        worst = {"pos_mm": pos, "ori_deg": ori, "peak_tau": peak, "rms_tau": rms, "sat": sat}
        if batch.results is not None:
            ff: dict[Any, Any] = {}
            fb = 0.0
            for k, r in enumerate(rows):
                res = batch.results[i * per + k]
                p, s = loads[k // len(noise_seeds)], noise_seeds[k % len(noise_seeds)]
                fb = max(fb, _row(r, res, robot, p, s, ff)["rms_feedback_tau_Nm"])
            worst["rms_fb"] = fb
        f = pos + length * math.radians(ori) * 1e3
        excess = max(peak / allowed - 1.0, 0.0) + (1.0 if sat > 0 else 0.0)
        if budget is not None:
            excess += max(worst["rms_fb"] / budget - 1.0, 0.0)
        if excess > 0.0:
            f = PENALTY * (1.0 + excess)
        return f, worst

    keep = budget is not None

    def evaluate(xs: np.ndarray) -> np.ndarray:
        ctrls = [make(x) for x in xs]
        batch = _steady(robot, trajectory, ctrls, loads, noise_seeds, search_cycles, sim, keep)
        nsim[0] += len(batch.rows)
        out = np.empty(len(xs))
        for i, x in enumerate(xs):
            out[i], worst = score(batch, i)
            history.append((np.array(x, dtype=float), float(out[i]), worst))
        return out

    from scipy.optimize import differential_evolution

    # Sobol's start needs a power of two: round the population up to one only when it is
    # close (the budget is the point of a small search); Latin hypercube otherwise.
    n_pop = popsize * len(box.bounds())
    init = "sobol" if n_pop & (n_pop - 1) == 0 else "latinhypercube"

    def de_callback(intermediate_result: Any) -> None:
        tick()

    try:
        de = differential_evolution(
            lambda xt: evaluate(np.atleast_2d(xt.T)),
            bounds=box.bounds(),
            seed=seed,
            maxiter=maxiter,
            popsize=popsize,
            tol=1e-3,
            polish=False,
            init=init,
            updating="deferred",
            vectorized=True,
            callback=de_callback,
        )
    except RuntimeError as e:
        if isinstance(e.__cause__, SchoenfliesError):
            raise e.__cause__ from None
        raise
    nit = int(de.nit)
    done[0] = maxiter + 1
    tick(0)

    # Check the best candidates in order: stability at every payload, then the steady state
    # over as many cycles as the multipliers need.
    order = sorted(range(len(history)), key=lambda k: history[k][1])
    seen: set[tuple[float, ...]] = set()
    checked: list[dict[str, Any]] = []
    failures: dict[str, tuple[float, float]] = {}
    best_ctrl = best_stab = None
    rows: list[dict[str, Any]] = []
    final_cycles = search_cycles
    for k in order:
        x, f, _ = history[k]
        key = tuple(np.round(x, 12))
        if key in seen:
            continue
        seen.add(key)
        if len(checked) >= MAX_CHECKS:
            break
        ctrl = make(x)
        entry: dict[str, Any] = {"gains": ctrl.gains(), "search_objective_mm": f}
        checked.append(entry)
        if f >= PENALTY:
            entry["rejected"] = "infeasible in the search"
            _worse(failures, "torque_reserve", history[k][2].get("peak_tau", math.inf), allowed)
            break  # the rest are worse still
        stabs = {}
        try:
            for p in loads if nominal in loads else (*loads, nominal):
                stabs[p] = rho_of(ctrl, p)
        except SimulationDivergedError as e:  # PeriodicOrbitError: no periodic orbit
            entry["rejected"] = f"no periodic orbit: {e}"
            _worse(failures, "max_spectral_radius", math.inf, rho_max)
            tick()
            continue
        tick()
        rho = max(s.spectral_radius for s in stabs.values())
        entry["spectral_radius"] = rho
        if not rho <= rho_max:
            entry["rejected"] = f"spectral radius {rho:.4f} > {rho_max:g}"
            _worse(failures, "max_spectral_radius", rho, rho_max)
            continue
        final_cycles = settle_count(stabs[nominal], settle_tol, search_cycles, MAX_CYCLES)
        batch = _steady(robot, trajectory, [ctrl], loads, noise_seeds, final_cycles, sim, True)
        nsim[0] += len(batch.rows)
        tick()
        if batch.errors:
            entry["rejected"] = f"diverged over {final_cycles} cycles"
            _worse(failures, "max_spectral_radius", math.inf, rho_max)
            continue
        ff: dict[Any, Any] = {}
        rows = []
        for j, r in enumerate(batch.rows):
            p, s = loads[j // len(noise_seeds)], noise_seeds[j % len(noise_seeds)]
            row = _row(r, batch.results[j], robot, p, s, ff)  # type: ignore[index]
            row["spectral_radius"] = float(stabs[p].spectral_radius)
            rows.append(row)
        peak = max(r["peak_tau_Nm"] for r in rows)
        sat = sum(r["saturated_samples"] for r in rows)
        fb = max(r["rms_feedback_tau_Nm"] for r in rows)
        if sat > 0 or peak > allowed:
            entry["rejected"] = (
                f"steady state over {final_cycles} cycles: peak |tau| {peak:.2f} N m "
                f"(allowed {allowed:.2f}), {sat} saturated samples"
            )
            _worse(failures, "torque_reserve", peak, allowed)
            continue
        if budget is not None and fb > budget:
            entry["rejected"] = f"RMS feedback torque {fb:.3f} N m > budget {budget:g} N m"
            _worse(failures, "rms_feedback_budget", fb, budget)
            continue
        best_ctrl, best_stab = ctrl, stabs[nominal]
        entry["accepted"] = True
        break
    if best_ctrl is None:
        raise _no_candidate(failures, law, len(checked))

    front = _front(history, box, make, budget is not None)
    f_best = max(r["peak_position_error_mm"] for r in rows) + length * 1e3 * math.radians(
        max(r["peak_orientation_error_deg"] for r in rows)
    )
    return TuningResult(
        controller=best_ctrl,
        stability=best_stab,
        rows=rows,
        front=front,
        law=law,
        box=box,
        drive=d,
        payloads=loads,
        seeds=noise_seeds,
        cycles=final_cycles,
        search_cycles=search_cycles,
        nsim=nsim[0],
        nit=nit,
        wall_time=time.perf_counter() - t_start,
        objective=f_best,
        constraints={
            "max_spectral_radius": rho_max,
            "torque_reserve": reserve,
            "allowed_peak_torque_Nm": allowed,
            "torque_limits_Nm": tau_max,
            "rms_feedback_budget_Nm": budget,
            "controller_payload_kg": nominal,
            "settle_tol": settle_tol,
        },
        checked=checked,
    )


def settle_count(st: Any, tol: float, lo: int, hi: int) -> int:
    """Cycles to run for the steady state from a :class:`StabilityResult`: one more than its
    ``settle_cycles(tol)`` (a perturbation of the start shrunk to ``tol``), within
    ``[lo, hi]`` (``hi`` for a loop that does not settle)."""
    n = st.settle_cycles(tol)
    n = hi if n is None or not math.isfinite(n) else int(n) + 1
    return min(max(n, lo), hi)


def _stability_opts(sim: dict[str, Any]) -> dict[str, Any]:
    """The drive options of :func:`schoenflies.stability` (it turns noise and quantisation off
    itself: the certificate is of the deterministic loop)."""
    return dict(sim)


def _worse(failures: dict[str, tuple[float, float]], key: str, value: float, limit: float) -> None:
    """Record the best (smallest) value seen of a failed constraint."""
    old = failures.get(key)
    if old is None or value < old[0]:
        failures[key] = (value, limit)


def _no_candidate(failures: dict[str, tuple[float, float]], law: str, n: int) -> TuningError:
    what = {
        "max_spectral_radius": "spectral radius",
        "torque_reserve": "peak |tau| [N m]",
        "rms_feedback_budget": "RMS feedback torque [N m]",
    }
    parts = [f"{what[k]}: best {v:.4g}, limit {lim:.4g}" for k, (v, lim) in failures.items()]
    key = next(iter(failures), "max_spectral_radius")
    err = TuningError(
        f"tune({law!r}): none of the {n} best candidates meets the constraints ("
        + "; ".join(parts)
        + "): relax the constraint, widen the box (zeta, phase_budget) or raise maxiter",
        key=key,
        value=failures.get(key, (math.nan, math.nan))[0],
    )
    return err


def _front(
    history: list[tuple[np.ndarray, float, dict[str, float]]],
    box: SearchBox,
    make: Callable[[Sequence[float]], Any],
    feedback: bool,
) -> list[dict[str, Any]]:
    """The Pareto front of the feasible candidates of the search (minimise all three:
    position error, orientation error, RMS torque or RMS feedback torque)."""
    from ._pareto import nondominated

    ok = [h for h in history if h[1] < PENALTY]
    if not ok:
        return []
    effort = "rms_fb" if feedback else "rms_tau"
    objs = np.array([[h[2]["pos_mm"], h[2]["ori_deg"], h[2][effort]] for h in ok])
    out = []
    for i in nondominated(objs):
        x, f, w = ok[int(i)]
        out.append(
            {
                **make(x).gains(),
                "peak_position_error_mm": w["pos_mm"],
                "peak_orientation_error_deg": w["ori_deg"],
                ("rms_feedback_tau_Nm" if feedback else "rms_tau_Nm"): w[effort],
                "objective_mm": f,
            }
        )
    return sorted(out, key=lambda r: r["peak_position_error_mm"])
