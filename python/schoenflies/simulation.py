"""Closed-loop simulation: one native call per run (see ``docs/simulation.md``).

:func:`simulate` samples the Cartesian reference on the control grid, hands it to the native
loop (task-space RK4 plant, quintic Hermite reference between the nodes, controller with a
zero-order hold or at every integrator stage) and wraps the logs in a
:class:`SimulationResult` with the tracking errors, metrics, a summary table, CSV/pandas
export and the paper's Figures 7-9.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import re
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from . import _checks, _core, _drive
from ._drive import FROM_DRIVE
from ._style import AXIS_COLOURS
from .control import ComputedTorque, Controller
from .errors import ParameterError
from .payload import PayloadSchedule, as_payload, check_period

__all__ = ["FROM_DRIVE", "ParameterEstimate", "SimulationResult", "simulate"]

Array = np.ndarray

#: One colour per joint / axis, the same in every figure.
JOINT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def _positive(name: str, value: Any) -> float:
    return _checks.real(name, value, positive=True)


def _int(name: str, value: Any, minimum: int) -> int:
    return _checks.integer(name, value, minimum)


#: Most samples one simulation may log (the core's limit too).
MAX_SAMPLES = 10_000_000
#: Fewest control periods a run must have to mean anything.
MIN_STEPS = 10
#: Most RK4 steps per control period of the built-in plants (the core's limit too).
MAX_SUBSTEPS = 1000
#: Longest sensor or actuator delay [control periods] (the core's limit too).
MAX_DELAY = 10_000


def _gain_text(v: float) -> str:
    """A gain for a figure title: 3 significant digits, no exponent (955, 1000, 0.487)."""
    v = float(v)
    if v == 0.0 or not math.isfinite(v):
        return f"{v:g}"
    digits = max(0, 2 - math.floor(math.log10(abs(v))))
    return f"{v:.{digits}f}"


def _unit_text(unit: str) -> str:
    """A unit for a figure (matplotlib mathtext): ``1/s^2`` -> s^-2, ``N m s/rad`` as it is."""
    m = re.fullmatch(r"1/(\w+)(?:\^(\d))?", unit)
    if m:
        return f"{m[1]}$^{{-{m[2] or 1}}}$"
    return re.sub(r"\^(\d)", r"$^{\1}$", unit)


def _wrap(a: Array) -> Array:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def metrics_from_core(native: dict[str, Any], saturation: Any) -> dict[str, Any]:
    """The metrics dict of :attr:`SimulationResult.metrics` from the core's
    (``_core.log_metrics``, SI) and the saturation counts: one conversion for single runs and
    the rows of :func:`schoenflies.simulate_batch`."""
    return {
        "peak_e_rad": native["peak_e"],
        "peak_e_dot_rad_s": native["peak_e_dot"],
        "peak_tau_Nm": native["peak_tau"],
        "rms_tau_Nm": native["rms_tau"],
        "peak_position_error_mm": 1e3 * native["peak_position_error"],
        "position_error_at_peak_mm": 1e3 * native["position_error_at_peak"],
        "peak_orientation_error_deg": math.degrees(native["peak_orientation_error"]),
        "iae_rad_s": float(native["iae"]),
        "ise_rad2_s": float(native["ise"]),
        "itae_rad_s2": float(native["itae"]),
        "saturation_counts": np.asarray(saturation, dtype=np.int64).copy(),
    }


@dataclass(frozen=True, eq=False)
class ParameterEstimate:
    """An adaptive law's estimate per logged sample (:attr:`SimulationResult.parameter_estimate`).

    Attributes:
        t: time (N,) [s].
        values: the estimate after each sample's update (N, n), SI units.
        names: the adapted parameters (n,): ``"payload"`` [kg], or the base parameters, each
            named after its regressor column and the parameters it absorbs (e.g.
            ``"carrier_mass+ee_payload_mass"``).
        units: SI unit of each (n,).
    """

    t: Array
    values: Array
    names: tuple[str, ...]
    units: tuple[str, ...]

    def __getitem__(self, name: str) -> Array:
        """The estimate of ``name`` over time (N,)."""
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            raise ParameterError(
                f"no adapted parameter {name!r} (adapted: {', '.join(self.names)})",
                key="parameter",
                value=name,
            ) from None

    @property
    def final(self) -> dict[str, float]:
        """The last estimate, by name."""
        return {n: float(v) for n, v in zip(self.names, self.values[-1], strict=True)}


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Logs of one closed-loop run, sampled at the control (or sample) rate.

    Attributes:
        t: time (N,) [s].
        theta, theta_dot: plant joint angles [rad] and rates [rad/s], (N, 4).
        theta_d, theta_dot_d, theta_ddot_d: the joint reference, (N, 4).
        tau: applied torque after noise and saturation, held over ``[t_k, t_k+1)`` (N, 4) [N m].
        pose, pose_dot: plant platform pose [m, m, m, rad] and rate, (N, 4).
        pose_d: reference pose (N, 4).
        saturation: per joint, the number of control samples whose command was clipped (4,).
        options: the settings of the run (controller, plant, rates, ...).
        law_state: the native law's state after each sample (N, n) (e.g. the integral of
            :class:`PIDComputedTorque`, the estimate of :class:`AdaptiveComputedTorque`);
            ``law_state_names``: its ``(name, unit)`` pairs.
    """

    t: Array
    theta: Array
    theta_dot: Array
    theta_d: Array
    theta_dot_d: Array
    theta_ddot_d: Array
    tau: Array
    pose: Array
    pose_dot: Array
    pose_d: Array
    saturation: Array
    options: dict[str, Any] = field(default_factory=dict)
    law_state: Array = field(default_factory=lambda: np.zeros((0, 0)))
    law_state_names: tuple[tuple[str, str], ...] = ()

    @property
    def parameter_estimate(self) -> ParameterEstimate | None:
        """The estimate of an adaptive law per sample, with names and units (``None`` for a
        law that estimates nothing)."""
        c = self.options.get("controller")
        if getattr(c, "law", None) != "adaptive_computed_torque" or not self.law_state_names:
            return None
        names = tuple(n.removeprefix("law.") for n, _ in self.law_state_names)
        units = tuple(u for _, u in self.law_state_names)
        return ParameterEstimate(self.t, self.law_state, names, units)

    @property
    def e(self) -> Array:
        """Joint error ``theta - theta_d`` (N, 4) [rad], wrapped into ``[-pi, pi)``."""
        return _wrap(self.theta - self.theta_d)

    @property
    def e_dot(self) -> Array:
        """Joint-rate error ``theta_dot - theta_dot_d`` (N, 4) [rad/s]."""
        return self.theta_dot - self.theta_dot_d

    @property
    def pose_error(self) -> Array:
        """``pose - pose_d`` (N, 4): x, y, z [m], phi [rad] (wrapped)."""
        d = self.pose - self.pose_d
        d[:, 3] = _wrap(d[:, 3])
        return d

    @cached_property
    def metrics(self) -> dict[str, Any]:
        """Tracking and effort metrics; the unit is in each key.

        - ``peak_e_rad``, ``peak_e_dot_rad_s``: ``max |e_i|``, ``max |e_dot_i|`` per joint (4,).
        - ``peak_tau_Nm``, ``rms_tau_Nm``: per joint (4,).
        - ``peak_position_error_mm``: ``max |pose_error|`` per axis x, y, z (3,);
          ``position_error_at_peak_mm``: the signed error at that sample (3,).
        - ``peak_orientation_error_deg``: ``max |phi - phi_d|``.
        - ``iae_rad_s``: ``integral |e(t)|_2 dt`` (the objective of Eq. 26);
          ``ise_rad2_s``: ``integral |e|_2^2 dt``; ``itae_rad_s2``: ``integral t |e|_2 dt``
          (trapezoidal rule).
        - ``saturation_counts``: per joint (4,).

        Computed by the core (``sim::metrics``), the same code as the rows of
        :func:`schoenflies.simulate_batch`.
        """
        c = np.ascontiguousarray
        native = _core.log_metrics(
            c(self.t),
            c(self.theta),
            c(self.theta_dot),
            c(self.theta_d),
            c(self.theta_dot_d),
            c(self.tau),
            c(self.pose),
            c(self.pose_d),
        )
        return metrics_from_core(native, self.saturation)

    # ---- cycles (periodic steady state) ----------------------------------------------------

    @property
    def n_cycles(self) -> int:
        """How many trajectory cycles the run covers (``cycles`` of :func:`simulate`)."""
        return int(self.options.get("cycles", 1))

    def cycle(self, k: int) -> SimulationResult:
        """The result restricted to cycle ``k`` (0-based; ``-1`` the last, as in a list): the
        samples from ``t0 + k D`` to ``t0 + (k + 1) D`` inclusive (``D`` the trajectory's
        duration), with its own metrics. ``saturation`` counts the samples of that cycle whose
        applied torque sits at a limit. Window and counts are the core's (``sim::metrics``),
        the same as a :func:`simulate_batch` row's over ``metrics_cycle``."""
        n = self.n_cycles
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not -n <= k < n:
            raise ParameterError(
                f"cycle k = {k!r}: the run has {n} cycle(s) (0..{n - 1}, or -1 for the last)",
                key="cycle",
                value=k,
            )
        k = int(k) % n
        if n == 1:
            return self
        limits = np.asarray(self.options.get("torque_limits", np.full(4, np.inf)), dtype=float)
        start, stop, sat = _core.cycle_window(
            np.ascontiguousarray(self.t),
            np.ascontiguousarray(self.tau),
            k,
            float(self.options["cycle_duration_s"]),
            limits.tolist(),
        )
        sl = slice(start, stop)
        tau = self.tau[sl]
        opts = dict(self.options)
        opts.update(cycles=1, cycle_index=k, of_cycles=n)
        return dataclasses.replace(
            self,
            t=self.t[sl],
            theta=self.theta[sl],
            theta_dot=self.theta_dot[sl],
            theta_d=self.theta_d[sl],
            theta_dot_d=self.theta_dot_d[sl],
            theta_ddot_d=self.theta_ddot_d[sl],
            tau=tau,
            pose=self.pose[sl],
            pose_dot=self.pose_dot[sl],
            pose_d=self.pose_d[sl],
            saturation=sat.astype(np.int64),
            options=opts,
            law_state=self.law_state[sl] if len(self.law_state) else self.law_state,
        )

    def cycle_peaks(self) -> dict[str, Array]:
        """Per cycle: ``peak_position_error_mm`` (largest of x, y, z),
        ``peak_orientation_error_deg`` and ``iae_rad_s`` (Eq. 26 over that cycle), each
        (cycles,)."""
        cs = [self.cycle(k).metrics for k in range(self.n_cycles)]
        return {
            "peak_position_error_mm": np.array([max(m["peak_position_error_mm"]) for m in cs]),
            "peak_orientation_error_deg": np.array([m["peak_orientation_error_deg"] for m in cs]),
            "iae_rad_s": np.array([m["iae_rad_s"] for m in cs]),
        }

    def steady_state_cycle(self, tol: float = 0.01) -> int | None:
        """The first cycle ``k >= 1`` from which on the per-cycle peak position and orientation
        errors change by less than ``tol`` (relative) from one cycle to the next: the periodic
        steady state. ``None`` if the run never settles that far."""
        tol = _checks.real("tol", tol, positive=True)
        p = self.cycle_peaks()
        a, b = p["peak_position_error_mm"], p["peak_orientation_error_deg"]

        def settled(x: Array, k: int) -> bool:
            return bool(abs(x[k] - x[k - 1]) <= tol * max(abs(x[k]), 1e-300))

        for k in range(1, self.n_cycles):
            if all(settled(a, j) and settled(b, j) for j in range(k, self.n_cycles)):
                return k
        return None

    def summary(self) -> str:
        """A plain-text table of the metrics with units (prints as-is, also through rich).
        With more than one cycle, the first and the last cycle are compared below it."""
        text = self._summary()
        if self.n_cycles > 1:
            first, last = self.cycle(0).metrics, self.cycle(-1).metrics
            rows = [
                ("peak position error", "mm", "peak_position_error_mm", max),
                ("peak orientation error", "deg", "peak_orientation_error_deg", float),
                ("integral |e|_2 dt", "rad s", "iae_rad_s", float),
                ("peak |tau|", "N m", "peak_tau_Nm", max),
            ]
            lines = [
                "",
                f"{'per cycle (of ' + str(self.n_cycles) + ')':<26}{'unit':<8}"
                f"{'first':>12}{'last':>12}",
            ]
            for name, unit, key, f in rows:
                lines.append(f"{name:<26}{unit:<8}{f(first[key]):>12.4g}{f(last[key]):>12.4g}")
            text += "\n" + "\n".join(lines)
        return text

    def _summary(self) -> str:
        m = self.metrics
        rows = [
            ("peak |e|", "mrad", 1e3 * m["peak_e_rad"]),
            ("peak |e_dot|", "mrad/s", 1e3 * m["peak_e_dot_rad_s"]),
            ("peak |tau|", "N m", m["peak_tau_Nm"]),
            ("rms tau", "N m", m["rms_tau_Nm"]),
            ("saturated samples", "-", m["saturation_counts"]),
        ]
        head = "".join(f"{f'joint {i}':>11}" for i in range(1, 5))
        lines = [f"{'per joint':<20}{'unit':<8}" + head]
        for name, unit, v in rows:
            lines.append(f"{name:<20}{unit:<8}" + "".join(f"{x:>11.4g}" for x in v))
        pe, at = m["peak_position_error_mm"], m["position_error_at_peak_mm"]
        lines.append("")
        lines.append(
            "peak position error [mm]: "
            + ", ".join(
                f"{a} {p:.4g} (signed {s:+.4g})" for a, p, s in zip("xyz", pe, at, strict=True)
            )
        )
        lines.append(f"peak orientation error: {m['peak_orientation_error_deg']:.4g} deg")
        lines.append(
            f"integral |e|_2 dt (Eq. 26): {m['iae_rad_s']:.4e} rad s; "
            f"ISE {m['ise_rad2_s']:.4e} rad^2 s; ITAE {m['itae_rad_s2']:.4e} rad s^2"
        )
        o = self.options
        if o:
            lines.append(
                f"{o.get('controller')!r}; plant {o.get('plant')!r}; "
                + (
                    f"control rate {o['control_rate']:g} Hz"
                    if o.get("control_rate")
                    else f"continuous time, {o.get('sample_rate'):g} Hz samples"
                )
                + (
                    f", MuJoCo RK4 at {o['mujoco_timestep_s'] * 1e3:g} ms, loop residual "
                    f"{o['max_loop_residual_m']:.1e} m"
                    if "mujoco_timestep_s" in o
                    else f", {o.get('substeps')} RK4 steps per sample"
                )
            )
            if "drive" in o:
                lines.append(_drive_line(o["drive"], o.get("drive_source", "")))
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    # ---- export ----------------------------------------------------------------------------

    def _columns(self) -> dict[str, Array]:
        cols: dict[str, Array] = {"t_s": self.t}
        for name, unit, a in (
            ("theta", "rad", self.theta),
            ("theta_dot", "rad_s", self.theta_dot),
            ("theta_d", "rad", self.theta_d),
            ("theta_dot_d", "rad_s", self.theta_dot_d),
            ("theta_ddot_d", "rad_s2", self.theta_ddot_d),
            ("e", "rad", self.e),
            ("e_dot", "rad_s", self.e_dot),
            ("tau", "Nm", self.tau),
        ):
            for i in range(4):
                cols[f"{name}_{i + 1}_{unit}"] = a[:, i]
        poses = (("pose", self.pose), ("pose_d", self.pose_d), ("pose_error", self.pose_error))
        for name, a in poses:
            for j, (axis, unit) in enumerate((("x", "m"), ("y", "m"), ("z", "m"), ("phi", "rad"))):
                cols[f"{name}_{axis}_{unit}"] = a[:, j]
        return cols

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write every log column (SI, the unit in each header) to a CSV file (never through
        a symbolic link)."""
        from ._files import write_file

        cols = self._columns()
        data = np.column_stack(list(cols.values()))
        write_file(
            path,
            lambda f: np.savetxt(
                f, data, delimiter=",", header=",".join(cols), comments="", fmt="%.17g"
            ),
        )

    def to_mcap(self, path: str | os.PathLike[str]) -> None:
        """Write the run as MCAP (ROS 2 JointState and PoseStamped; see ``identify.logs``;
        never through a symbolic link)."""
        from .identify.logs import write_mcap

        write_mcap(self, path)

    def to_pandas(self) -> Any:
        """The logs as a ``pandas.DataFrame`` indexed by ``t_s`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as exc:
            raise ImportError(
                "SimulationResult.to_pandas() needs pandas: pip install pandas"
            ) from exc
        cols = self._columns()
        t = cols.pop("t_s")
        return pd.DataFrame(cols, index=pd.Index(t, name="t_s"))

    # ---- figures ---------------------------------------------------------------------------

    def plot(self) -> dict[str, Any]:
        """The paper's figures as matplotlib ``Figure`` objects (no pyplot state):

        - ``"joints"`` (Figure 7): joint errors [mrad] and torques [N m] vs time;
        - ``"rates"`` (Figure 8): joint-rate errors [mrad/s];
        - ``"pose"`` (Figure 9): platform position errors x, y, z [mm] and orientation [deg].

        One colour per joint (and per axis), the same in every figure.
        """
        from matplotlib.figure import Figure

        t = self.t
        title = self._title()

        def joint_axis(ax: Any, y: Array, ylabel: str) -> None:
            for i in range(4):
                ax.plot(t, y[:, i], color=JOINT_COLOURS[i], lw=1.2, label=f"joint {i + 1}")
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            ax.axhline(0.0, color="0.5", lw=0.6)
            ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
            ax.set_xlim(t[0], t[-1])

        f7 = Figure(figsize=(8.0, 6.0), layout="constrained")
        a, b = f7.subplots(2, 1, sharex=True)
        joint_axis(a, 1e3 * self.e, r"$\theta - \theta_d$ [mrad]")
        a.set_title("(a) joint errors")
        joint_axis(b, self.tau, r"$\tau$ [N m]")
        b.set_title("(b) joint torques")
        b.set_xlabel("t [s]")
        f7.suptitle(f"Joint errors and torques (cf. paper Fig. 7)\n{title}", fontsize=10)

        f8 = Figure(figsize=(8.0, 3.6), layout="constrained")
        ax = f8.subplots()
        joint_axis(ax, 1e3 * self.e_dot, r"$\dot\theta - \dot\theta_d$ [mrad/s]")
        ax.set_xlabel("t [s]")
        f8.suptitle(f"Joint-rate errors (cf. paper Fig. 8)\n{title}", fontsize=10)

        pe = self.pose_error
        f9 = Figure(figsize=(8.0, 6.0), layout="constrained")
        a, b = f9.subplots(2, 1, sharex=True)
        for j, axis in enumerate("xyz"):
            a.plot(t, 1e3 * pe[:, j], color=AXIS_COLOURS[axis], lw=1.2, label=f"δ{axis}")
        a.set_ylabel("position error [mm]")
        a.set_title("(a) position")
        b.plot(t, np.degrees(pe[:, 3]), color=AXIS_COLOURS["phi"], lw=1.2, label="δφ")
        b.set_ylabel("orientation error [deg]")
        b.set_title("(b) orientation")
        b.set_xlabel("t [s]")
        for ax in (a, b):
            ax.grid(True, alpha=0.3)
            ax.axhline(0.0, color="0.5", lw=0.6)
            ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
            ax.set_xlim(t[0], t[-1])
        f9.suptitle(f"Platform pose errors (cf. paper Fig. 9)\n{title}", fontsize=10)
        return {"joints": f7, "rates": f8, "pose": f9}

    def _title(self) -> str:
        o = self.options
        c = o.get("controller")
        if isinstance(c, Controller) and c.is_native:
            name = type(c).__name__
            units = c.gain_units()
            gains = ", ".join(
                f"{'λ' if k == 'lam' else k} = "
                + f"{_gain_text(v)} {_unit_text(units.get(k, ''))}".rstrip()
                for k, v in c.gains().items()
                if k != "integral_limit" and not (k == "lam" and not v)
            )
            model = getattr(c, "model", None)
            head = f"{name}({gains}{', ' + model if model else ''})"
        elif isinstance(c, Controller):
            head = f"{type(c).__name__} (Python)"
        else:
            head = "controller"
        if o.get("cycle_index") is not None:
            head += f", cycle {o['cycle_index'] + 1} of {o['of_cycles']}"
        return f"{head}, plant {o.get('plant', '?')}"


#: The keys of a ``plant_friction`` dict that are robot keys (``friction.<key>``).
_PLANT_FRICTION_KEYS = ("viscous", "coulomb", "velocity_scale")


def _plant_dynamics(
    robot: Any, plant_friction: Any, plant_payload: float | None
) -> tuple[Any, bool, float]:
    """``(plant robot, friction on, lambda [N m])`` of a built-in or MuJoCo plant: ``robot``
    with the plant's payload and friction overrides as robot keys (``inertia.payload``,
    ``friction.viscous``, ...; checked by the robot's schema, the one home of their ranges),
    whether the plant has friction, and the paper's term ``lambda`` it adds."""
    if not (plant_friction in ("params", "none") or isinstance(plant_friction, dict)):
        raise ParameterError(
            f"plant_friction = {_checks.show(plant_friction)}: expected 'params', 'none' or a dict",
            key="plant_friction",
        )
    changes: dict[str, Any] = {}
    lam = 0.0
    if isinstance(plant_friction, dict):
        for k, v in plant_friction.items():
            if k == "lambda":
                lam = v
            elif k in _PLANT_FRICTION_KEYS:
                changes[f"friction.{k}"] = v
            else:
                raise ParameterError(
                    f"plant_friction: unknown key {k!r} (viscous, coulomb, velocity_scale, lambda)",
                    key="plant_friction",
                )
        try:
            lam = _checks.real("lambda", lam, nonneg=True, unit="N m")
        except ParameterError as e:
            raise ParameterError(f"plant_friction: {e}", key="plant_friction") from None

    def replaced(key: str, values: dict[str, Any]) -> Any:
        try:
            return robot.replace(values)
        except ParameterError as e:
            raise ParameterError(f"{key}: {e}", key=key, value=e.value, limb=e.limb) from None

    if changes:
        robot = replaced("plant_friction", changes)
    if plant_payload is not None:
        robot = replaced("plant_payload", {"inertia.payload": plant_payload})
    return robot, plant_friction != "none", float(lam)


def _mujoco_plant(
    plant_robot: Any,
    friction: bool,
    lam: float,
    rate: float,
    timestep: Any,
    payload: PayloadSchedule | None = None,
    t0: float = 0.0,
) -> Any:
    from .mujoco import SOLVER, MujocoPlant

    ts = SOLVER["timestep"] if timestep is None else _positive("mujoco_timestep", timestep)
    # Whole physics steps per control period: the largest step <= the requested one.
    period = 1.0 / rate
    n = max(1, math.ceil(period / ts - 1e-9))
    return MujocoPlant(
        plant_robot, friction=friction, timestep=period / n, lam=lam, payload=payload, t0=t0
    )


def _drive_line(d: dict[str, Any], source: str) -> str:
    """One line of :meth:`SimulationResult.summary`: the run's drive with units."""
    rate = "continuous time" if d["control_rate"] is None else f"{d['control_rate']:g} Hz"
    counts = int(d["encoder_counts"])
    enc = "exact angles" if counts == 0 else f"{counts} counts/rev"
    est = d["velocity_estimator"]
    if est == "filtered":
        est = f"filtered at {d['velocity_cutoff']:g} Hz"
    return (
        f"drive ({source}): {rate}, {enc}, velocity {est}, sensor delay "
        f"{int(d['sensor_delay'])} and computation delay {int(d['computation_delay'])} periods, "
        f"torque noise {d['torque_noise']:g} N m, angle noise {d['angle_noise']:g} rad"
    )


def _delay(key: str, value: Any) -> int:
    """A delay in control periods: an integer in [0, 10000] (not a bool: True is not 1)."""
    return _checks.count(key, value, 0, MAX_DELAY)


def _check_objects(controller_robot: Any, plant: Any, mujoco_timestep: Any) -> None:
    """The object options of :func:`~schoenflies.simulate`: ``controller_robot`` a Robot or
    None, ``plant`` a name or an object with ``reset`` and ``step`` (not None), and
    ``mujoco_timestep`` only with ``plant="mujoco"`` (a positive time)."""
    from .robot import Robot

    if controller_robot is not None and not isinstance(controller_robot, Robot):
        raise ParameterError(
            f"controller_robot = {_checks.show(controller_robot)} must be a schoenflies.Robot "
            "or None",
            key="controller_robot",
        )
    if not isinstance(plant, str) and not all(
        callable(getattr(plant, m, None)) for m in ("reset", "step")
    ):
        raise ParameterError(
            f"plant = {_checks.show(plant)}: expected 'rigid', 'lumped', 'mujoco' or a plant "
            "object with reset(pose, pose_dot) and step(tau, period)",
            key="plant",
        )
    if mujoco_timestep is not None:
        _checks.real("mujoco_timestep", mujoco_timestep, positive=True, unit="s")
        if plant != "mujoco":
            raise ParameterError(
                f"mujoco_timestep = {_checks.show(mujoco_timestep)} s applies to "
                f"plant='mujoco' only (plant = {_checks.show(plant)})",
                key="mujoco_timestep",
                value=mujoco_timestep,
            )


def _resolve_drive(robot: Any, kw: dict[str, Any]) -> tuple[dict[str, Any], str, bool]:
    """The run's drive ([drive] leaf -> value; ``control_rate`` None in continuous time), its
    source, and whether ``velocity_cutoff`` was given explicitly (``_drive.resolve``)."""
    given = {name: kw[name] for name in _drive.OPTION_LEAF if kw[name] is not FROM_DRIVE}
    explicit: dict[str, Any] = {}
    continuous = "control_rate" in given and given["control_rate"] is None
    if "control_rate" in given and not continuous:
        explicit["control_rate"] = _positive("control_rate", given["control_rate"])
    if "encoder_counts" in given:
        c = given["encoder_counts"]
        explicit["encoder_counts"] = (
            0
            if c is None or (isinstance(c, int | np.integer) and not isinstance(c, bool) and c == 0)
            else _checks.integer("encoder_counts", c, 4, 2**32)
        )
    if "velocity_estimator" in given:
        explicit["velocity_estimator"] = _checks.choice(
            "velocity_estimator", given["velocity_estimator"], ("exact", "difference", "filtered")
        )
    explicit_cutoff = given.get("velocity_cutoff") is not None
    if explicit_cutoff:
        explicit["velocity_cutoff"] = _checks.real(
            "velocity_cutoff", given["velocity_cutoff"], positive=True, unit="Hz"
        )
    for name in ("sensor_delay", "delay"):
        if name in given:
            explicit[_drive.OPTION_LEAF[name]] = _delay(name, given[name])
    if "torque_noise" in given:
        explicit["torque_noise"] = _checks.real(
            "torque_noise", given["torque_noise"], nonneg=True, unit="N m"
        )
    if "angle_noise" in given:
        explicit["angle_noise"] = _checks.real(
            "angle_noise", given["angle_noise"], nonneg=True, unit="rad"
        )
    flat = robot._flat
    robot_drive = {leaf: flat[f"drive.{leaf}"] for leaf in _drive.OPTION_LEAF.values()}
    # Continuous time has no sampled drive: the base is the ideal one, and a dict entry that
    # needs a control rate is refused by name.
    d, source = _drive.resolve(robot_drive, kw["drive"], explicit, continuous=continuous)
    if continuous:
        d["control_rate"] = None
    return d, source, explicit_cutoff


def simulate(
    robot: Any,
    trajectory: Any,
    controller: Controller | None = None,
    *,
    controller_robot: Any = None,
    plant: Any = "rigid",
    plant_friction: str | dict[str, Any] = "params",
    plant_payload: float | PayloadSchedule | None = None,
    drive: str | dict[str, Any] = "robot",
    control_rate: Any = FROM_DRIVE,
    sample_rate: float | None = None,
    substeps: int = 1,
    cycles: int = 1,
    torque_limits: Any = None,
    encoder_counts: Any = FROM_DRIVE,
    velocity_estimator: Any = FROM_DRIVE,
    velocity_cutoff: Any = FROM_DRIVE,
    sensor_delay: Any = FROM_DRIVE,
    angle_noise: Any = FROM_DRIVE,
    delay: Any = FROM_DRIVE,
    torque_noise: Any = FROM_DRIVE,
    seed: int = 0,
    controller_payload: float | PayloadSchedule | None = None,
    initial_offset: Any = None,
    max_error: float = 0.5,
    mujoco_timestep: float | None = None,
) -> SimulationResult:
    """Simulate ``robot`` tracking ``trajectory`` in closed loop (one native call).

    The loop (``docs/simulation.md``): reference -> controller -> actuator -> plant ->
    sensor -> controller, the same parts for every plant. The defaults are the paper's
    controller on the user's robot: :class:`ComputedTorque` ``(955, 1000, 0.5)`` with the
    lumped model, rigid plant with the robot's friction, and the robot's drive (its ``[drive]``
    section: control rate, encoder, velocity estimate, delays, noise). ``drive="ideal"`` is the
    paper's situation (exact sensing, no delay or noise, at the drive's control rate).

    The drive options (``control_rate``, ``encoder_counts``, ``velocity_estimator``,
    ``velocity_cutoff``, ``sensor_delay``, ``angle_noise``, ``delay``, ``torque_noise``) default
    to :data:`FROM_DRIVE`, "not given": the value comes from ``drive``. Given explicitly they
    override that one entry (precedence: explicit option > ``drive`` dict > the robot's
    section). ``None`` keeps its meaning: ``control_rate=None`` is continuous time (which runs
    the ideal drive: delays, estimators and noise are per control period),
    ``encoder_counts=None`` exact angles.

    Args:
        robot: a :class:`schoenflies.Robot`: the plant's machine (and the reference's
            kinematics).
        trajectory: a :class:`CartesianTrajectory` (e.g. :func:`pick_and_place_cycle`);
            sampled exactly with ``trajectory.sample`` on the control grid.
        controller: a built-in controller (:class:`ComputedTorque` by default,
            :class:`PIDComputedTorque`, :class:`PD`, ...) or a subclass of
            :class:`schoenflies.Controller` written in Python (its ``torque`` is called once
            per control period; needs a control rate).
        controller_robot: the robot the built-in controller's model is built from (default
            ``robot``): other masses, payload or friction than the plant's, e.g. an identified
            model; a different geometry raises :class:`ParameterError` (key
            ``controller_robot``).
        plant: ``"rigid"`` or ``"lumped"`` (the core's task-space RK4 plant with that mass
            model), ``"mujoco"`` (the multibody mechanism of ``schoenflies.mujoco``, needs the
            ``mujoco`` extra), or a plant object with ``reset(pose, pose_dot)`` and
            ``step(tau, period)`` returning the (4, 4) state (e.g. a
            :class:`schoenflies.mujoco.MujocoPlant`).
        plant_friction: ``"params"`` (viscous + Coulomb of the robot), ``"none"``, or a dict
            with any of ``viscous`` (4,) [N m s/rad], ``coulomb`` (4,) [N m],
            ``velocity_scale`` [rad/s], ``lambda`` [N m] overriding the robot's values (the
            first three are the plant robot's keys ``friction.*``, checked by its schema).
        plant_payload: the plant's payload [kg] (default the robot's; the plant robot's
            ``inertia.payload``), or a :class:`~schoenflies.PayloadSchedule` the plant's
            payload follows (picked, released, repeated; its period must be the trajectory's
            ``period``; ``docs/payload.md``): the mass jumps, the state does not.
        drive: ``"robot"`` (default: the robot's ``[drive]`` section), ``"ideal"`` (the robot's
            control rate, exact angles and rates, no delay, no noise: the paper's Simscape
            model) or a dict of ``[drive]`` leaf keys (``{"encoder_counts": 4096, ...}``)
            overriding the robot's section; an unknown key or a value outside its schema row
            is a :class:`ParameterError` naming ``drive.<key>``. The resolved drive is
            ``result.options["drive"]`` (its source ``options["drive_source"]``).
        control_rate: controller rate [Hz] with a zero-order hold (default the drive's
            ``control_rate``); ``None``: continuous time (the controller at every RK4 stage;
            built-in plants and controllers only).
        sample_rate: log rate [Hz] in continuous time (default 4000); with a control rate the
            log is at the control rate and ``sample_rate`` must be None or equal to it.
        substeps: RK4 steps per sample (>= 1) of the built-in plants (MuJoCo's step is
            ``mujoco_timestep``).
        cycles: how many times the trajectory is run back to back (it must be closed if > 1).
            The run covers ``floor(cycles * duration * rate)`` periods (at least 10): a
            trajectory whose duration is not a whole number of periods ends at the last one.
            :meth:`SimulationResult.cycle` cuts the result into cycles.
        torque_limits: actuator limits per joint (4,) [N m]; default ``limits.torque_max``.
        encoder_counts: encoder resolution [counts/rev] (None or 0: exact angles).
        velocity_estimator: ``"exact"``, ``"difference"`` (backward difference of the measured
            angles) or ``"filtered"`` (that through a first-order low-pass at ``velocity_cutoff``
            Hz, below the Nyquist frequency ``control_rate / 2``); the estimators need a
            control rate.
        sensor_delay: the controller sees the measurement of this many control periods ago
            (needs a control rate).
        angle_noise: std of white Gaussian noise on every measured angle [rad], drawn per
            control period (needs a control rate).
        delay: computation delay of the actuator in control periods (an integer): the
            torque computed at ``t_k`` acts over ``[t_k+d, t_k+d+1)`` (needs a control rate).
        torque_noise: std of white Gaussian torque noise per joint, held per sample [N m].
        seed: seed of the noises (runs are bit-for-bit repeatable).
        controller_payload: the payload [kg] the controller's model assumes (mismatch), or a
            :class:`~schoenflies.PayloadSchedule` its model follows (the gripper's signal is
            known to the controller; e.g. the plant's schedule).
        initial_offset: initial pose offset from the reference (x, y, z, phi) [m, m, m, rad].
        max_error: divergence threshold on ``max |e_i|`` [rad].
        mujoco_timestep: MuJoCo's physics step [s] with ``plant="mujoco"`` (default
            ``schoenflies.mujoco.SOLVER["timestep"]``; the period is split into whole steps
            no longer than it).

    Raises:
        ParameterError: a bad option (naming it).
        SimulationDivergedError: non-finite or runaway state, unreachable or singular plant
            pose; ``.time`` is the time [s].
        ControllerError: a Python controller raised, returned a wrong shape or a non-finite
            torque (``.time``, ``.controller``).
        PlantError: a Python plant failed (``.time``, ``.plant``).
        KeyboardInterrupt: Ctrl-C during the run (checked every 256 periods), with a note of
            the time reached.
    """
    return _run(_prepare(**locals()))


@functools.cache
def simulate_defaults() -> dict[str, Any]:
    """The keyword defaults of :func:`simulate` (and ``controller``: None), read from its
    signature: the one home of the run options' defaults for :func:`simulate_batch`,
    :func:`schoenflies.stability` and :func:`schoenflies.sweep`."""
    import inspect

    sig = inspect.signature(simulate)
    return {
        k: p.default for k, p in sig.parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY
    } | {"controller": None}


@dataclass
class _Prepared:
    """One run checked and converted for the core: ``_core.simulate``'s arguments and the
    options recorded in its :class:`SimulationResult`."""

    model: Any
    ctrl: Any
    reference: tuple[float, float, Array, Array, Array]
    reference_key: tuple[Any, ...]
    core: dict[str, Any]
    options: dict[str, Any]
    plant: Any


def _reference(
    trajectory: Any, rate: float, steps: int, cycles: int, cache: dict[Any, Any] | None
) -> tuple[tuple[Any, ...], tuple[float, float, Array, Array, Array]]:
    """The reference grid of a run: the trajectory sampled at ``rate`` for ``steps`` periods
    (cycles back to back), once per (trajectory, rate, steps, cycles) in a batch."""
    key = (id(trajectory), rate, steps, cycles)
    if cache is not None and key in cache:
        return key, cache[key]
    t0 = float(trajectory.t[0])
    span = float(trajectory.duration)
    k = np.arange(steps + 1)
    local = (k / rate) % span if cycles > 1 else k / rate
    if cycles > 1:
        # The end of each cycle is the start of the next.
        local[np.isclose(local, span, rtol=0.0, atol=1e-12)] = 0.0
    pose, pose_dot, pose_ddot = trajectory.sample(t0 + np.minimum(local, span))
    ref = (
        t0,
        1.0 / rate,
        np.ascontiguousarray(pose),
        np.ascontiguousarray(pose_dot),
        np.ascontiguousarray(pose_ddot),
    )
    if cache is not None:
        cache[key] = ref
    return key, ref


def _prepare(
    robot: Any,
    trajectory: Any,
    controller: Any,
    *,
    _cache: dict[Any, Any] | None = None,
    **kw: Any,
) -> _Prepared:
    """Check the options of one run (those of :func:`simulate`, every one given) and convert
    them for the core; raises what :func:`simulate` documents for bad options."""
    controller_robot = kw["controller_robot"]
    plant = kw["plant"]
    plant_friction = kw["plant_friction"]
    plant_payload = kw["plant_payload"]
    control_rate = kw["control_rate"]
    sample_rate = kw["sample_rate"]
    substeps = kw["substeps"]
    cycles = kw["cycles"]
    torque_limits = kw["torque_limits"]
    seed = kw["seed"]
    controller_payload = kw["controller_payload"]
    initial_offset = kw["initial_offset"]
    max_error = kw["max_error"]
    mujoco_timestep = kw["mujoco_timestep"]
    from .robot import Robot

    if not isinstance(robot, Robot):
        raise ParameterError(
            f"robot = {_checks.show(robot)} must be a schoenflies.Robot", key="robot"
        )
    if not (hasattr(trajectory, "sample") and hasattr(trajectory, "duration")):
        raise ParameterError(
            f"trajectory = {_checks.show(trajectory)} must be a CartesianTrajectory",
            key="trajectory",
        )
    if controller is None:
        controller = ComputedTorque()
    if not isinstance(controller, Controller):
        raise ParameterError(
            f"controller = {controller!r} must be a schoenflies.Controller (a built-in law or "
            "a subclass overriding torque)",
            key="controller",
        )
    drive, drive_source, explicit_cutoff = _resolve_drive(robot, kw)
    control_rate = drive["control_rate"]
    encoder_counts = int(drive["encoder_counts"]) or None
    velocity_estimator = drive["velocity_estimator"]
    velocity_cutoff = drive["velocity_cutoff"] if velocity_estimator == "filtered" else None
    if velocity_cutoff is None and explicit_cutoff:
        velocity_cutoff = drive["velocity_cutoff"]  # refused by the core, by name
    sensor_delay = int(drive["sensor_delay"])
    angle_noise = drive["angle_noise"]
    delay = int(drive["computation_delay"])
    torque_noise = drive["torque_noise"]
    if control_rate is not None:
        rate = _positive("control_rate", control_rate)
        if sample_rate is not None and _positive("sample_rate", sample_rate) != rate:
            raise ParameterError(
                f"sample_rate = {sample_rate!r} Hz: with a control rate the log is at the "
                f"control rate ({rate!r} Hz); give sample_rate only in continuous time",
                key="sample_rate",
                value=sample_rate,
            )
    else:
        rate = _positive("sample_rate", 4000.0 if sample_rate is None else sample_rate)
    substeps = _checks.integer("substeps", substeps, 1, MAX_SUBSTEPS)
    cycles = _int("cycles", cycles, 1)
    seed = _checks.seed("seed", seed)
    plant_name = plant if isinstance(plant, str) else type(plant).__name__
    if isinstance(plant, str) and plant not in ("rigid", "lumped", "mujoco"):
        raise ParameterError(
            f"plant = {plant!r}: expected 'rigid', 'lumped', 'mujoco' or a plant object",
            key="plant",
            value=plant,
        )
    _check_objects(controller_robot, plant, mujoco_timestep)
    max_error = _checks.real("max_error", max_error, positive=True, unit="rad")
    plant_payload = as_payload("plant_payload", plant_payload)
    controller_payload = as_payload("controller_payload", controller_payload)
    for key, value in (
        ("plant_payload", plant_payload),
        ("controller_payload", controller_payload),
    ):
        check_period(key, value, float(trajectory.period), "the trajectory's cycle")
    gripper = getattr(controller, "gripper", None)
    if isinstance(gripper, dict) and "period" in gripper:
        # The adaptive law's gripper signal: one period of the same cycle as the plant's.
        check_period(
            "gripper",
            PayloadSchedule(gripper["points"], period=gripper["period"]),
            float(trajectory.period),
            "the trajectory's cycle",
        )
    plant_schedule = plant_payload if isinstance(plant_payload, PayloadSchedule) else None
    limits = _checks.vector(
        "torque_limits",
        robot.torque_limits if torque_limits is None else torque_limits,
        4,
        allow_inf=True,
        broadcast=True,
        unit="N m",
    )
    if np.any(limits <= 0.0):
        i = int(np.argmax(limits <= 0.0))
        raise ParameterError(
            f"torque_limits[{i}] = {limits[i]} N m must be > 0 (inf for none)",
            key="torque_limits",
            value=float(limits[i]),
        )
    if controller.is_native:
        ctrl = controller.build(
            robot if controller_robot is None else controller_robot,
            torque_limits=limits,
            payload=controller_payload,
        )
    else:
        for key, given in (
            ("controller_robot", controller_robot is not None),
            ("controller_payload", controller_payload is not None),
        ):
            if given:
                raise ParameterError(
                    f"{key} configures a built-in controller's model; "
                    f"{type(controller).__name__} is written in Python",
                    key=key,
                )
        ctrl = controller

    t0 = float(trajectory.t[0])
    span = float(trajectory.duration)
    total = cycles * span
    steps = math.floor(total * rate + 1e-9)
    rate_key = "control_rate" if control_rate is not None else "sample_rate"
    if steps < MIN_STEPS:
        raise ParameterError(
            f"the trajectory ({total:g} s) spans {steps} samples at {rate:g} Hz; a closed loop "
            f"needs at least {MIN_STEPS}: raise {rate_key} or slow the trajectory",
            key=rate_key,
            value=rate,
        )
    if steps + 1 > MAX_SAMPLES:
        raise ParameterError(
            f"{total:g} s at {rate:g} Hz is {steps + 1} samples, more than {MAX_SAMPLES}: "
            f"lower {rate_key} or the duration",
            key=rate_key,
            value=rate,
        )
    if cycles > 1:
        p0, v0, _ = trajectory.sample(t0)
        p1, v1, _ = trajectory.sample(t0 + span)
        if not (np.allclose(p0, p1, atol=1e-9) and np.allclose(v0, v1, atol=1e-9)):
            raise ParameterError(
                f"cycles = {cycles}: the trajectory does not end where it starts, so it cannot "
                "be repeated",
                key="cycles",
                value=cycles,
            )
    reference_key, reference = _reference(trajectory, rate, steps, cycles, _cache)

    offset = None
    if initial_offset is not None:
        offset = np.ascontiguousarray(
            _checks.vector("initial_offset", initial_offset, 4, unit="[m, m, m, rad]")
        )
    core_plant: Any = plant
    plant_dynamics: dict[str, Any] = {}
    if isinstance(plant, str):
        plant_robot, friction_on, lam = _plant_dynamics(
            robot, plant_friction, None if plant_schedule is not None else plant_payload
        )
        if plant == "mujoco":
            if substeps != 1:
                raise ParameterError(
                    f"substeps = {substeps}: MuJoCo's integration step is mujoco_timestep, not "
                    "RK4 substeps",
                    key="substeps",
                    value=substeps,
                )
            core_plant = _mujoco_plant(
                plant_robot, friction_on, lam, rate, mujoco_timestep, plant_schedule, t0
            )
        else:
            plant_dynamics = {
                "plant_model": None if plant_robot is robot else plant_robot._model,
                "plant_friction": "params" if friction_on else "none",
                "plant_lambda": lam,
                "plant_payload": None if plant_schedule is None else plant_schedule._core,
            }
    elif plant_friction != "params" or plant_payload is not None:
        raise ParameterError(
            "plant_friction and plant_payload configure a built-in plant; a plant object "
            "carries its own",
            key="plant_friction" if plant_friction != "params" else "plant_payload",
        )
    core = {
        "period": 1.0 / rate,
        "steps": steps,
        "substeps": substeps,
        "continuous": control_rate is None,
        "plant": core_plant,
        "plant_payload": None,
        **plant_dynamics,
        "encoder_counts": encoder_counts,
        "velocity_estimator": velocity_estimator,
        "velocity_cutoff": velocity_cutoff,
        "sensor_delay": sensor_delay,
        "angle_noise": angle_noise,
        "torque_limits": limits.tolist(),
        "delay": delay,
        "torque_noise": float(torque_noise),
        "seed": int(seed),
        "max_error": float(max_error),
        "initial_offset": offset,
    }
    options: dict[str, Any] = {
        "controller": controller,
        "controller_robot": controller_robot,
        "plant": plant_name,
        "plant_friction": plant_friction,
        "plant_payload": plant_payload,
        "control_rate": None if control_rate is None else rate,
        "sample_rate": rate,
        "substeps": substeps,
        "cycles": cycles,
        "cycle_duration_s": span,
        "torque_limits": limits,
        "encoder_counts": encoder_counts,
        "velocity_estimator": velocity_estimator,
        "sensor_delay": sensor_delay,
        "angle_noise": float(angle_noise),
        "delay": delay,
        "torque_noise": float(torque_noise),
        "seed": int(seed),
        "controller_payload": controller_payload,
        "drive": drive,
        "drive_source": drive_source,
    }
    return _Prepared(
        model=robot._model,
        ctrl=ctrl,
        reference=reference,
        reference_key=reference_key,
        core=core,
        options=options,
        plant=core_plant,
    )


def _run(p: _Prepared) -> SimulationResult:
    wall = time.perf_counter()
    raw = _core.simulate(p.model, p.ctrl, *p.reference, **p.core)
    return _result(raw, p, time.perf_counter() - wall)


def _result(raw: dict[str, Any], p: _Prepared, wall: float) -> SimulationResult:
    """The :class:`SimulationResult` of a run from the core's logs."""
    options = dict(p.options)
    options["rhs_evaluations"] = int(raw["rhs_evaluations"])
    options["wall_time_s"] = wall
    core_plant = p.plant
    if hasattr(core_plant, "max_residual"):
        options["max_loop_residual_m"] = float(core_plant.max_residual)
        options["mujoco_timestep_s"] = float(core_plant.model.opt.timestep)
    return SimulationResult(
        t=raw["t"],
        theta=raw["theta"],
        theta_dot=raw["theta_dot"],
        theta_d=raw["theta_d"],
        theta_dot_d=raw["theta_dot_d"],
        theta_ddot_d=raw["theta_ddot_d"],
        tau=raw["tau"],
        pose=raw["pose"],
        pose_dot=raw["pose_dot"],
        pose_d=raw["pose_d"],
        saturation=raw["saturation"].astype(np.int64),
        options=options,
        law_state=raw["law_state"],
        law_state_names=tuple(getattr(p.ctrl, "state_names", ())),
    )
