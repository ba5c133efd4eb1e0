"""Estimation: from a log to the robot's parameters with their uncertainty
(``docs/identification.md``).

1. **States.** The measured angles are low-passed without phase lag (4th-order Butterworth,
   forward and backward: ``scipy.signal.sosfiltfilt``; cut-off ``cutoff`` [Hz], default
   :data:`DEFAULT_CUTOFF`), then a quintic interpolating spline through them gives
   ``theta, theta_dot, theta_ddot`` at the time each torque belongs to: ``t_k`` for a
   measured torque, the middle of the period ``t_k + T/2`` for a held command (a
   sampled-data controller's output, ``Log.hold``). The torques are not filtered, so their
   noise stays white. The first and last ``3 / cutoff`` seconds (filter transients) are
   dropped.
2. **Regressor.** ``Y`` of the core (one native call), mapped to the parameterisation
   (``limbs``). **Parallel filtering** (Gautier 1997): the torques and every column of ``Y``
   go through one more zero-phase low-pass at half the position filter's cut-off (20 Hz by
   default; ``tau = Y pi`` is linear in ``pi``, so this keeps it exact), where the position
   filter is still flat, and its ``3 / f`` seconds are dropped at each end. The joint motion
   has content above any cut-off (the inverse geometry of a band-limited pose path is not
   band-limited), so filtering only the angles biases the estimates (noise-free, 20 Hz: up
   to 6.6 %), and one filter on both sides filters the angles' content twice (3.3 %); the
   two-filter scheme leaves 4e-4. It also removes the quantisation steps' acceleration
   spikes from the columns before they can bias the inertias (errors in variables).
   Both are then decimated to ``5 f_p`` (100 Hz by default: nothing above ``f_p`` is left to
   alias), the torque of the ``known`` parameters is taken off, and ``Y`` reduced to the
   base parameters. The fit (``result.fit``) compares the *measured* (unfiltered) torque at
   every sample.
3. **Identifiability on these data.** A base column that the log does not excite (RMS below
   ``min_excitation``, :data:`MIN_EXCITATION` = 1 %, of its RMS over random states of the
   workspace: a coordinate that only the tracking error moves, such as ``phi`` in a cycle
   without rotation, sits at 0.08-0.2 % and biases its estimate by 1-22 %; a commanded motion
   excites every column at 9 % or more), that is collinear with the others in this log
   (pivoted QR of the scaled columns, relative pivot below ``1e-6``), or whose estimate has
   a standard deviation above ``max_relative_std`` (100 %) of its prior value is
   *unidentifiable*: :class:`IdentificationError` naming it and why, or
   (``unexcited="prior"``, for a log of the robot's normal cycle) held at the prior robot's
   value with an :class:`UnidentifiableWarning`, the others estimated with the held ones'
   torque taken off (least squares in the identifiable subspace).
   ``IdentificationResult.identifiable`` and ``.not_identified`` (name -> reason) say which.
   A log that identifies nothing is an :class:`IdentificationError` in either mode.
4. **Weighted, bounded least squares.** Ordinary least squares first; each joint's equations
   are then weighted by ``1 / sigma_j`` (its residual standard deviation) and solved with
   the physical bounds (every mass, first moment, inertia and friction coefficient ``>= 0``,
   which is the whole physical consistency of this model; see the core's ``regressor.rs``)
   by ``scipy.optimize.lsq_linear`` (BVLS). Parameters that end on a bound are reported.
5. **Uncertainty.** Sandwich covariance of the weighted estimate whose middle term is the
   long-run covariance of the scores by batch means over blocks of ``2 ceil(rate / f_p)``
   samples (``f_p`` the parallel filter's cut-off), so residuals correlated over the
   filters' memory do not make the standard deviations shrink with oversampling; standard
   deviations in % of each estimate.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .. import _checks
from ..errors import (
    IdentificationError,
    LogError,
    ParameterError,
    SchoenfliesError,
    UnidentifiableWarning,
)
from .logs import Log, load_log
from .parameters import (
    BaseParameters,
    Parameterisation,
    base_parameters,
    parameterisation,
    physical_parameters,
    pivoted_qr,
    regressor,
)

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = [
    "DEFAULT_CUTOFF",
    "MIN_EXCITATION",
    "IdentificationResult",
    "TorquePrediction",
    "identify",
    "joint_states",
]

FloatArray = NDArray[np.float64]

#: Default cut-off of the position filter [Hz]. The torques and the regressor columns are
#: filtered in parallel at :data:`PARALLEL_FACTOR` times it (20 Hz): over three times the
#: highest harmonic of the default excitation (6 Hz), where the position filter is still
#: flat (its gain at 20 Hz is 1 - 0.4 %), and low enough to remove the acceleration spikes
#: that the steps of a 2^17-count encoder leave after the 40 Hz position filter. Faster
#: motions (the 120 cpm test cycle has torque content to 60 Hz) need a higher cut-off for
#: prediction: see :meth:`IdentificationResult.predict` and ``docs/identification.md``.
DEFAULT_CUTOFF = 40.0
#: Parallel filter cut-off over the position filter's.
PARALLEL_FACTOR = 0.5
#: Default ``min_excitation`` (step 3): a base column whose RMS on the log is below this
#: share of its RMS over random states of the usable workspace (joint rates to 3 rad/s,
#: accelerations to 50 rad/s^2) is not excited by the log. Measured on the prototype
#: (``docs/identification.md``): the pick-and-place cycle without rotation moves ``phi`` only
#: by the tracking error and excites ``ee_payload_inertia`` at 0.08-0.2 % (its estimate then
#: off by 1-22 %, up to 35 standard deviations); the same cycle turning 90 deg per stroke at
#: 8.7 %, the optimal excitation every column at 17 % or more. 1 % lies a factor 5 above the
#: first and 9 below the second.
MIN_EXCITATION = 1e-2
#: Relative pivot threshold of step 3 (collinear columns on this log).
COLLINEARITY_TOLERANCE = 1e-6


@dataclass(frozen=True)
class States:
    """Joint states at the torque instants, after filtering and trimming."""

    t: FloatArray
    theta: FloatArray
    theta_dot: FloatArray
    theta_ddot: FloatArray
    tau: FloatArray
    keep: NDArray[np.bool_]


def joint_states(
    log: Log, cutoff: float | None = DEFAULT_CUTOFF, *, velocity: str = "differentiate"
) -> States:
    """Step 1 of the module docs: filtered states at the torque instants (trimmed)."""
    rate = log.rate
    if cutoff is not None:
        cutoff = _checks.real("cutoff", cutoff, positive=True, unit="Hz")
        if cutoff >= 0.4 * rate:
            raise ParameterError(
                f"cutoff = {cutoff:g} Hz is not below 0.4 x the log's rate ({rate:g} Hz)",
                key="cutoff",
                value=cutoff,
            )
    if velocity not in ("differentiate", "log"):
        raise ParameterError(
            f"velocity = {velocity!r}: expected 'differentiate' or 'log'", key="velocity"
        )
    from scipy.interpolate import make_interp_spline
    from scipy.signal import butter, sosfiltfilt

    t = log.t
    theta = np.unwrap(log.theta, axis=0)
    if cutoff is not None:
        sos = butter(4, cutoff, fs=rate, output="sos")
        theta = sosfiltfilt(sos, theta, axis=0)
    spline = make_interp_spline(t, theta, k=5, axis=0)
    h = 1.0 / rate
    at = t + 0.5 * h if log.hold else t
    trim = math.ceil(3.0 * rate / cutoff) if cutoff is not None else 3
    keep = np.zeros(t.size, bool)
    keep[trim : t.size - trim - (1 if log.hold else 0)] = True
    if np.count_nonzero(keep) < 20:
        raise LogError(
            f"{log.source}: {t.size} samples ({log.duration:.3g} s) leave "
            f"{np.count_nonzero(keep)} after dropping {trim} at each end for the filter "
            f"(3 / cutoff); record longer",
            key="t",
            value=t.size,
        )
    tk = at[keep]
    th, thd, thdd = spline(tk), spline(tk, 1), spline(tk, 2)
    if velocity == "log":
        if log.theta_dot is None:
            raise LogError(f"{log.source}: velocity='log' but the log has no rates", key="velocity")
        wd = log.theta_dot
        if cutoff is not None:
            wd = sosfiltfilt(sos, wd, axis=0)
        thd = make_interp_spline(t, wd, k=5, axis=0)(tk)
    th = (th + np.pi) % (2.0 * np.pi) - np.pi
    return States(t[keep], th, thd, thdd, log.tau[keep], keep)


@dataclass(frozen=True, eq=False)
class TorquePrediction:
    """Measured against predicted torque on a log (:meth:`IdentificationResult.predict`).

    Attributes:
        t: time (N,) [s]; tau: measured (N, 4) [N m]; tau_predicted: (N, 4) [N m].
        source: the log's source.
    """

    t: FloatArray
    tau: FloatArray
    tau_predicted: FloatArray
    source: str = ""

    @property
    def residual(self) -> FloatArray:
        """``tau - tau_predicted`` (N, 4) [N m]."""
        return self.tau - self.tau_predicted

    @property
    def rms(self) -> FloatArray:
        """RMS residual per joint (4,) [N m]."""
        return np.sqrt(np.mean(self.residual**2, axis=0))

    @property
    def rms_total(self) -> float:
        """RMS residual over all joints [N m]."""
        return float(np.sqrt(np.mean(self.residual**2)))

    def plot(self, title: str = "") -> Any:
        """Measured and predicted torque and their difference per joint [N m] against time
        [s] (matplotlib Figure)."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8.0, 7.0), layout="constrained")
        axes = fig.subplots(4, 1, sharex=True)
        for i, ax in enumerate(axes):
            ax.plot(self.t, self.tau[:, i], color="0.65", lw=1.8, label="measured")
            ax.plot(self.t, self.tau_predicted[:, i], color="tab:blue", lw=0.8, label="predicted")
            ax.plot(self.t, self.residual[:, i], color="tab:red", lw=0.6, label="residual")
            ax.set_ylabel(f"τ{i + 1} [N m]")
            ax.set_title(f"joint {i + 1}: RMS residual {self.rms[i]:.3g} N m", fontsize=9)
            ax.grid(True, alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8, ncols=3)
        axes[-1].set_xlabel("t [s]")
        fig.suptitle(title or f"Measured vs predicted joint torque - {self.source}", fontsize=10)
        return fig


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """What :func:`identify` found.

    Attributes:
        prior: the robot the identification started from (geometry, known parameters).
        parameterisation: names, units and the map to the physical parameters.
        base: the base parameters (mapping printed by ``base.describe()``).
        beta, beta_std: base-parameter estimates and standard deviations (r,) [SI].
        beta_prior: the prior robot's base parameters (r,).
        values: every parameter's estimate (n,) (known and unidentifiable ones at the prior).
        held: names held at the prior's values (``known`` and unexcited ones).
        unexcited: base parameters the data do not identify (held, with a warning); the
            reasons are in ``not_identified``.
        at_bound: names whose bounded estimate sits on a bound.
        fit: measured vs predicted torque on the identification data.
        options: cutoff [Hz], rate [Hz], samples, limbs, distal, velocity, known,
            min_excitation, max_relative_std [%].
        notes: what was done (resampling, conversions, ...).
        not_identified: base parameter -> why this log does not identify it ("not excited
            by this log ...", "collinear ...", "standard deviation ..."); held at the prior.
        excitation: each base column's RMS on this log over its RMS at random states of the
            workspace (r,) (the ``min_excitation`` test).
    """

    prior: Robot
    parameterisation: Parameterisation
    base: BaseParameters
    beta: FloatArray
    beta_std: FloatArray
    beta_prior: FloatArray
    values: FloatArray
    held: tuple[str, ...]
    unexcited: tuple[str, ...]
    at_bound: tuple[str, ...]
    fit: TorquePrediction
    options: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    not_identified: dict[str, str] = field(default_factory=dict)
    excitation: FloatArray | None = None

    # ---- numbers --------------------------------------------------------------------
    @property
    def identifiable(self) -> tuple[str, ...]:
        """The base parameters this log identifies (estimated; the others are in
        ``not_identified`` and keep the prior robot's values)."""
        return tuple(n for n in self.base.base_names if n not in self.not_identified)

    @property
    def relative_std(self) -> FloatArray:
        """Standard deviation of each base parameter in % of its estimate (r,)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = 100.0 * self.beta_std / np.abs(self.beta)
        return np.where(np.abs(self.beta) > 0.0, rel, np.inf)

    @property
    def parameters(self) -> dict[str, float]:
        """Every parameter's estimate by name [SI]."""
        return dict(zip(self.parameterisation.names, self.values.tolist(), strict=True))

    def std_of(self, name: str) -> float | None:
        """Standard deviation of parameter ``name`` if it is a base parameter on its own
        (``None`` if it is held or only identifiable in a combination)."""
        j = self.parameterisation.index(name)
        if j not in self.base.base:
            return None
        r = self.base.base.index(j)
        if self.base.dependent and np.any(self.base.k[r] != 0.0):
            return None
        return float(self.beta_std[r])

    @property
    def payload(self) -> tuple[float, float | None]:
        """Identified payload [kg] (end effector + payload less the prior's end-effector
        mass) and its standard deviation [kg] (None if not identifiable on its own)."""
        m = self.parameters["ee_payload_mass"] - float(self.prior.params["inertia.ee_mass"])
        return m, self.std_of("ee_payload_mass")

    @property
    def robot(self) -> Robot:
        """The identified robot (a :class:`Robot`, writable with ``.to_toml``): the prior with
        the identified parameters and nothing else changed (geometry, drive, limits, and
        every parameter held or not identified keep the prior's keys as they are;
        ``limbs="shared"`` only; see :func:`robot_from`). The controller's model in one line:
        ``sf.simulate(plant, trajectory, controller, controller_robot=result.robot)``."""
        prior = self.parameterisation.of(physical_parameters(self.prior))
        return robot_from(
            self.prior,
            self.parameters,
            self.parameterisation.limbs,
            unchanged={
                n
                for n, v, v0 in zip(self.parameterisation.names, self.values, prior, strict=True)
                if v == v0
            },
        )

    def predict(
        self, log: Any, *, cutoff: float | str | None = "same", **kw: Any
    ) -> TorquePrediction:
        """Torque the identified model predicts on another log (cross-validation) against the
        measured (unfiltered) torque. ``cutoff`` [Hz]: the position filter (default the
        identification's; a faster trajectory needs a higher one); ``kw`` go to
        :func:`load_log`."""
        lg = load_log(log, **kw)
        fc = self.options["cutoff"] if cutoff == "same" else cutoff
        st = joint_states(lg, fc, velocity=self.options["velocity"])
        y, _ = _regress(self.prior, st, self.options["distal"])
        a = y @ self.parameterisation.matrix
        return TorquePrediction(st.t, st.tau, a @ self.values, lg.source)

    # ---- text -----------------------------------------------------------------------
    def table(self) -> str:
        """The base parameters: estimate, prior, standard deviation (SI and %), and how much
        the log excites each (% of its level at random states of the workspace)."""
        names = self.base.base_names
        w = max(24, *(len(n) for n in names)) + 2
        head = (
            f"{'base parameter':<{w}}{'unit':<11}{'estimate':>13}{'prior':>13}"
            f"{'std':>11}{'std %':>8}{'excited %':>11}"
        )
        lines = [head, "-" * len(head)]
        for j, name in enumerate(names):
            unit = self.base.units[self.base.base[j]]
            if name in self.unexcited:
                spread = f"{'held':>11}{'-':>8}"
            else:
                spread = f"{self.beta_std[j]:>11.3g}{self.relative_std[j]:>8.2f}"
            exc = f"{100.0 * self.excitation[j]:>11.3g}" if self.excitation is not None else ""
            lines.append(
                f"{name:<{w}}{unit:<11}{self.beta[j]:>13.6g}{self.beta_prior[j]:>13.6g}"
                f"{spread}{exc}"
            )
        if self.held:
            lines.append("held at the prior robot's values: " + ", ".join(self.held))
        if self.at_bound:
            lines.append("estimates on a physical bound (>= 0): " + ", ".join(self.at_bound))
        return "\n".join(lines)

    def identifiability(self) -> str:
        """Which base parameters this log identifies and, for the others, why not (they keep
        the prior robot's values)."""
        r = len(self.base.base)
        lines = [
            f"identified from this log: {len(self.identifiable)} of {r} base parameters"
            + (f" ({', '.join(self.identifiable)})" if self.not_identified else "")
        ]
        if self.not_identified:
            lines.append("not identified by this log (kept at the prior robot's values):")
            lines += [f"  {name}: {why}" for name, why in self.not_identified.items()]
        return "\n".join(lines)

    def summary(self) -> str:
        """Table, torque residuals and the payload."""
        o = self.options
        m, s = self.payload
        fit = self.fit
        lines = [
            f"identified from {self.fit.source}: {o['samples']} samples at {o['rate']:g} Hz, "
            f"position filter {o['cutoff'] if o['cutoff'] is not None else 'none'} Hz, "
            f"{o['limbs']} limbs, distal {o['distal']}",
            self.table(),
            self.identifiability(),
            "",
            "torque residual RMS per joint [N m]: "
            + ", ".join(f"{v:.4g}" for v in fit.rms)
            + " (measured torque RMS: "
            + ", ".join(f"{v:.4g}" for v in np.sqrt(np.mean(fit.tau**2, axis=0)))
            + ")",
            f"payload: {m:.4f} kg" + (f" +- {s:.2g} kg (1 sigma)" if s is not None else ""),
        ]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def plot(self) -> Any:
        """Measured vs predicted torque per joint on the identification data (Figure)."""
        return self.fit.plot(f"Identification fit - {self.fit.source}")


def robot_from(
    prior: Robot,
    values: dict[str, float],
    limbs: str = "shared",
    *,
    unchanged: set[str] | frozenset[str] = frozenset(),
) -> Robot:
    """The prior robot with identified parameters (``limbs="shared"`` names).

    The robot file holds ``arm_mass, arm_com, arm_inertia, rotor_inertia``; the model sees
    only ``arm_inertia + rotor_inertia`` and ``arm_mass * arm_com``. The prior's arm mass and
    rotor inertia are kept where they are consistent (``arm_com <= b``, the parallel-axis
    bound); otherwise the smallest consistent arm mass is used. ``ee_payload_mass`` and
    ``ee_payload_inertia`` go into ``payload`` and ``payload_inertia`` (the prior's end
    effector kept) unless they are below the prior's end effector alone.

    The robot-file keys of parameters named in ``unchanged`` (held at the prior's values or
    not identified by the log) are not touched: the prior's values stay as they are, bit for
    bit, and so does everything the identification does not estimate (geometry, drive,
    limits, the Coulomb law's speed scale).
    """
    if limbs != "shared":
        raise ParameterError(
            "the robot file has one arm and one distal link for all limbs: per-limb estimates "
            "(limbs='separate') have no robot file; identify with limbs='shared' or read "
            "result.parameters",
            key="limbs",
            value=limbs,
        )
    f = prior.params
    changes: dict[str, Any] = {}
    if not {"arm_inertia", "arm_moment"} <= unchanged:
        b = float(f["geometry.b"])
        j_arm = max(float(values["arm_inertia"]), 0.0)
        mom = max(float(values["arm_moment"]), 0.0)
        m_arm = max(float(f["inertia.arm_mass"]), mom / b, 1e-9)
        rotor = float(f["inertia.rotor_inertia"])
        if j_arm - rotor < mom**2 / m_arm:
            rotor = max(0.0, j_arm - mom**2 / m_arm)
        if j_arm - rotor < mom**2 / m_arm:
            m_arm = mom**2 / max(j_arm - rotor, 1e-300)
        arm_com = mom / m_arm if m_arm > 0 else 0.0
        changes.update(
            {
                "inertia.arm_mass": m_arm,
                "inertia.arm_com": arm_com,
                "inertia.arm_inertia": max(j_arm - rotor, m_arm * arm_com**2),
                "inertia.rotor_inertia": rotor,
            }
        )
    if "distal_mass" not in unchanged:
        changes["inertia.distal_mass"] = max(float(values["distal_mass"]), 0.0)
    for name in ("slider_mass", "carrier_mass"):
        if name not in unchanged:
            changes[f"inertia.{name}"] = max(float(values[name]), 1e-9)
    if "ee_payload_mass" not in unchanged:
        ee_mass, me = float(f["inertia.ee_mass"]), float(values["ee_payload_mass"])
        changes["inertia.ee_mass"] = min(ee_mass, max(me, 0.0))
        changes["inertia.payload"] = max(me - ee_mass, 0.0)
    if "ee_payload_inertia" not in unchanged:
        ee_inertia, ie = float(f["inertia.ee_inertia"]), float(values["ee_payload_inertia"])
        changes["inertia.ee_inertia"] = min(ee_inertia, max(ie, 0.0))
        changes["inertia.payload_inertia"] = max(ie - ee_inertia, 0.0)
    for kind in ("viscous", "coulomb"):
        names = [f"{kind}_{i}" for i in range(1, 5)]
        if not set(names) <= unchanged:
            old = list(f[f"friction.{kind}"])
            changes[f"friction.{kind}"] = [
                old[i] if n in unchanged else max(float(values[n]), 0.0)
                for i, n in enumerate(names)
            ]
    return prior.replace(changes) if changes else prior


def _regress(robot: Robot, st: States, distal: str) -> tuple[FloatArray, FloatArray]:
    try:
        return regressor(robot, st.theta, st.theta_dot, st.theta_ddot, distal=distal)
    except SchoenfliesError as exc:
        k = exc.sample
        if k is None:
            raise
        raise LogError(
            f"the measured angles at t = {st.t[k]:.6g} s are not a configuration of the robot "
            f"({exc})",
            key="theta",
            sample=k,
            time=float(st.t[k]),
        ) from exc


def _check_bounds(bounds: Any) -> dict[str, tuple[float, float]]:
    """``{name: (low, high)}`` with low < high, numbers (inf allowed, not NaN)."""
    if bounds is None:
        return {}
    if not isinstance(bounds, Mapping):
        raise ParameterError(
            f"bounds = {_checks.show(bounds)} must be a dict {{name: (low, high)}}",
            key="bounds",
            value=bounds,
        )
    out = {}
    for name, b in bounds.items():
        key = f"bounds[{name!r}]"
        if isinstance(b, str | bytes) or not isinstance(b, Sequence) or len(b) != 2:
            raise ParameterError(
                f"{key} = {_checks.show(b)} must be a pair (low, high)", key="bounds", value=b
            )
        lo = _checks.real(f"{key} low", b[0], allow_inf=True)
        hi = _checks.real(f"{key} high", b[1], allow_inf=True)
        if not lo < hi:
            raise ParameterError(
                f"{key} = ({lo:g}, {hi:g}): low must be below high", key="bounds", value=(lo, hi)
            )
        out[name] = (lo, hi)
    return out


def identify(
    robot: Robot,
    log: Any,
    *,
    cutoff: float | None = DEFAULT_CUTOFF,
    limbs: str = "shared",
    known: Sequence[str] = ("carrier_mass",),
    distal: str = "slender_rod",
    velocity: str = "differentiate",
    bounds: dict[str, tuple[float, float]] | None = None,
    unexcited: str = "error",
    max_relative_std: float = 100.0,
    min_excitation: float = MIN_EXCITATION,
    progress: Callable[[str], None] | None = None,
    **log_options: Any,
) -> IdentificationResult:
    """Identify ``robot``'s dynamic parameters from a measured log (see the module docs).

    Args:
        robot: the prior robot: geometry, working mode, gravity, the Coulomb speed scale, and
            the values of ``known`` parameters.
        log: a ``.csv`` or ``.mcap`` path, a :class:`SimulationResult` or a :class:`Log`.
        cutoff: position filter cut-off [Hz] (None: no filter, for noise-free data).
        limbs: ``"shared"`` (the robot file's structure) or ``"separate"`` (per limb).
        known: parameters held at the prior's values (default the carrier sub-platform mass,
            which is never separable from the end effector's).
        distal: ``"slender_rod"`` (the plant) or ``"end_masses"`` (the paper's lumping).
        velocity: ``"differentiate"`` the filtered angles (default) or use the ``"log"``'s rates.
        bounds: ``{name: (low, high)}`` replacing the physical bound ``(0, inf)``.
        unexcited: what to do with base parameters the log does not identify: ``"error"``
            (default) or ``"prior"`` (hold them at the prior's values with an
            :class:`UnidentifiableWarning` and estimate the others: a log of the robot's
            normal cycle keeps the model current where it can; ``result.not_identified``
            says which and why).
        max_relative_std: a base parameter whose standard deviation exceeds this [%] of its
            prior value (of its estimate if the prior is zero) counts as unidentifiable on
            these data.
        min_excitation: a base column whose RMS on the log is below this share of its RMS
            at random states of the workspace is not excited by the log (0 < x < 1; default
            :data:`MIN_EXCITATION`, 1 %).
        progress: called with the name of each stage (for progress bars).
        log_options: passed to the log reader (``topic``, ``joint_names``, ``max_gap``).

    Raises:
        LogError: an unusable log (what and where).
        IdentificationError: parameters the log does not identify (``value``: their names),
            or, whatever ``unexcited``, a log that identifies none.
        ParameterError: a bad option.
    """
    from ..robot import Robot

    if not isinstance(robot, Robot):
        raise ParameterError(
            f"robot = {_checks.show(robot)} must be a schoenflies.Robot (the prior)", key="robot"
        )
    if progress is not None and not callable(progress):
        raise ParameterError(
            f"progress = {_checks.show(progress)} must be a function of the stage name or None",
            key="progress",
        )
    say = progress or (lambda _stage: None)
    if unexcited not in ("error", "prior"):
        raise ParameterError(
            f"unexcited = {unexcited!r}: expected 'error' or 'prior'", key="unexcited"
        )
    if isinstance(known, str) or not isinstance(known, Sequence):
        raise ParameterError(
            f"known = {_checks.show(known)} must be a list of parameter names (() for none)",
            key="known",
            value=known,
        )
    for name in known:
        if not isinstance(name, str):
            raise ParameterError(
                f"known: {_checks.show(name)} is not a parameter name", key="known", value=name
            )
    max_relative_std = _checks.real("max_relative_std", max_relative_std, positive=True, unit="%")
    min_excitation = _checks.real("min_excitation", min_excitation, positive=True)
    if not min_excitation < 1.0:
        raise ParameterError(
            f"min_excitation = {min_excitation:g} must be below 1 (a share of the column's RMS "
            "at random states; default 0.01)",
            key="min_excitation",
            value=min_excitation,
        )
    bounds = _check_bounds(bounds)
    say("reading the log")
    lg = load_log(log, **log_options)
    say("filtering")
    st = joint_states(lg, cutoff, velocity=velocity)
    par = parameterisation(limbs)
    for name in known:
        par.index(name)
    say("regressor")
    y, _ = _regress(robot, st, distal)
    a_full = y @ par.matrix  # (N, 4, n)
    n = len(par.names)
    p0 = par.of(physical_parameters(robot))
    bp = base_parameters(robot, limbs=limbs, known=known, distal=distal)
    held = [par.names[i] for i in range(n) if i not in bp.free]
    # Parallel filtering: the torques and every regressor column through the same zero-phase
    # filter (tau = Y pi is linear in pi, so filtering both keeps it exact), then the
    # filter's ends dropped again.
    a_est, tau_est = a_full, st.tau
    if cutoff is not None:
        from scipy.signal import butter, sosfiltfilt

        fp = cutoff * PARALLEL_FACTOR
        sos = butter(4, fp, fs=lg.rate, output="sos")
        cut = math.ceil(3.0 * lg.rate / fp)
        if st.t.size <= 2 * cut + 20:
            raise LogError(
                f"{lg.source}: {lg.duration:.3g} s is too short for the {fp:g} Hz filter "
                f"(it needs more than {2 * (2 * cut + 20) / lg.rate:.3g} s); record longer",
                key="t",
                value=lg.t.size,
            )
        # Decimated to 5 f_p (the filtered signals have nothing above f_p to alias).
        dec = max(1, math.floor(lg.rate / (5.0 * fp)))
        a_est = sosfiltfilt(sos, a_full, axis=0)[cut:-cut:dec]
        tau_est = sosfiltfilt(sos, st.tau, axis=0)[cut:-cut:dec]
        est_rate = lg.rate / dec
    else:
        est_rate = lg.rate
    kn = [par.index(k) for k in known]
    tau = tau_est - a_est[:, :, kn] @ p0[kn]
    a_base = a_est[:, :, list(bp.base)]  # (N, 4, r)
    r = len(bp.base)
    beta0 = bp.values(p0)

    say("identifiability")
    ref = _random_column_rms(robot, bp, par, distal)
    flat = a_base.reshape(-1, r)
    rms = np.sqrt(np.mean(flat**2, axis=0))
    excitation = rms / ref
    why: dict[int, str] = {}
    for j in range(r):
        if not excitation[j] >= min_excitation:
            why[j] = (
                f"not excited by this log (its regressor column's RMS is "
                f"{100.0 * excitation[j]:.2g} % of its RMS at random states of the workspace, "
                f"below min_excitation = {100.0 * min_excitation:g} %)"
            )
    ok = [j for j in range(r) if j not in why]
    if ok:
        # Pivoted QR of a square factor R (R^T R = A^T A, from the Gram matrix's eigen
        # decomposition): the same pivots as of the tall matrix A, at m x m cost.
        sc = flat[:, ok] / rms[ok]
        lam, vec = np.linalg.eigh(sc.T @ sc)
        r_ok = np.sqrt(np.maximum(lam, 0.0))[:, None] * vec.T
        d, piv = pivoted_qr(r_ok)
        for m in range(len(ok)):
            if not d[m] > COLLINEARITY_TOLERANCE * d[0]:
                why[ok[int(piv[m])]] = (
                    f"collinear with the others on this log (relative pivot "
                    f"{d[m] / d[0]:.2g} of the scaled regressor's pivoted QR, below "
                    f"{COLLINEARITY_TOLERANCE:g})"
                )
    say("least squares")

    def fit(bad: list[int]) -> tuple[list[int], Any, Any, Any]:
        """Estimate every base parameter but ``bad`` (held at the prior's values)."""
        est = [j for j in range(r) if j not in bad]
        tau_est = tau - a_base[:, :, bad] @ beta0[bad]
        return est, *_solve(a_base[:, :, est], tau_est, bp, par, p0, est, bounds, cutoff, est_rate)

    def nothing(bad: list[int]) -> IdentificationError:
        return IdentificationError(
            f"{lg.source}: nothing is identifiable from this log: none of the {r} base "
            "parameters is excited enough (" + _reasons(bp, why) + "). Record the robot "
            "moving (the normal cycle or an exciting trajectory: schoenflies excite)",
            key="unexcited",
            value=[bp.base_names[j] for j in bad],
        )

    def loose_of(est: list[int], beta_e: Any, std_e: Any) -> list[int]:
        # Statistically unidentifiable: a standard deviation above max_relative_std of the
        # parameter's size (the prior's value; the estimate's if the prior is zero), not of
        # the estimate, which a noise-driven fit can make arbitrarily large.
        size = np.where(beta0[est] != 0.0, np.abs(beta0[est]), np.abs(beta_e))
        out = []
        for m in range(len(est)):
            if std_e[m] > 0.01 * max_relative_std * size[m]:
                out.append(est[m])
                rel = 100.0 * std_e[m] / size[m] if size[m] > 0 else math.inf
                why[est[m]] = (
                    f"standard deviation {rel:.3g} % of its size on this log, above "
                    f"max_relative_std = {max_relative_std:g} %"
                )
        return out

    bad = sorted(why)
    if len(bad) == r:
        raise nothing(bad)
    est, beta_e, std_e, at_bound = fit(bad)
    bad = sorted(set(bad) | set(loose_of(est, beta_e, std_e)))
    bad_names = [bp.base_names[j] for j in bad]
    if bad and unexcited == "error":
        raise IdentificationError(
            f"{lg.source}: the log does not excite {', '.join(bad_names)} enough to be "
            f"identified ({len(bad)} of {r} base parameters): " + _reasons(bp, why) + ". Use an "
            "exciting trajectory (schoenflies excite), add them to known=, or pass "
            "unexcited='prior' to hold them at the prior robot's values and update the others",
            key="unexcited",
            value=bad_names,
        )
    if len(bad) == r:
        raise nothing(bad)
    if bad:
        warnings.warn(
            f"{lg.source}: the log does not excite {', '.join(bad_names)} enough to be "
            "identified; held at the prior robot's values (result.not_identified says why)",
            UnidentifiableWarning,
            stacklevel=2,
        )
        est, beta_e, std_e, at_bound = fit(bad)
    beta = beta0.copy()
    beta[est] = beta_e
    beta_std = np.zeros(r)
    beta_std[est] = std_e
    values = p0.copy()
    for j, i in enumerate(bp.base):
        if j in est:
            values[i] = beta[j] - (bp.k[j] @ p0[list(bp.dependent)] if bp.dependent else 0.0)
    pred = a_full @ values
    fit = TorquePrediction(st.t, st.tau, pred, lg.source)
    options = {
        "cutoff": cutoff,
        "rate": lg.rate,
        "samples": int(st.t.size),
        "limbs": limbs,
        "distal": distal,
        "velocity": velocity,
        "known": tuple(known),
        "min_excitation": min_excitation,
        "max_relative_std": max_relative_std,
    }
    unexc = tuple(bad_names)
    return IdentificationResult(
        prior=robot,
        parameterisation=par,
        base=bp,
        beta=beta,
        beta_std=beta_std,
        beta_prior=beta0,
        values=values,
        held=tuple(held) + tuple(par.names[bp.base[j]] for j in bad),
        unexcited=unexc,
        at_bound=tuple(bp.base_names[est[j]] for j in at_bound),
        fit=fit,
        options=options,
        notes=lg.notes,
        not_identified={bp.base_names[j]: why[j] for j in bad},
        excitation=excitation,
    )


def _reasons(bp: BaseParameters, why: dict[int, str]) -> str:
    """``name: reason; ...`` of the base parameters in ``why`` (in base order)."""
    return "; ".join(f"{bp.base_names[j]}: {why[j]}" for j in sorted(why))


def _random_column_rms(
    robot: Robot, bp: BaseParameters, par: Parameterisation, distal: str
) -> FloatArray:
    from .parameters import random_states

    y, _ = regressor(robot, *random_states(robot, 100, np.random.default_rng(1)), distal=distal)
    a = (y @ par.matrix)[:, :, list(bp.base)].reshape(-1, len(bp.base))
    return np.sqrt(np.mean(a**2, axis=0))


def _solve(
    a: FloatArray,
    tau: FloatArray,
    bp: BaseParameters,
    par: Parameterisation,
    p0: FloatArray,
    est: list[int],
    bounds: dict[str, tuple[float, float]] | None,
    cutoff: float | None,
    rate: float,
) -> tuple[FloatArray, FloatArray, list[int]]:
    """Weighted bounded least squares and the Newey-West covariance (module docs 4-5)."""
    import scipy.linalg
    from scipy.optimize import lsq_linear

    nt, _, m = a.shape
    if m == 0:
        return np.zeros(0), np.zeros(0), []
    flat = a.reshape(-1, m)
    scale = np.sqrt(np.mean(flat**2, axis=0))
    scale[scale == 0.0] = 1.0
    x, _ = _lstsq(flat / scale, tau.reshape(-1))
    res = tau - a @ (x / scale)
    sigma = np.sqrt(np.sum(res**2, axis=0) / max(nt - m / 4.0, 1.0))
    floor = 1e-12 * max(float(np.sqrt(np.mean(tau**2))), 1e-300)
    w = 1.0 / np.maximum(sigma, floor)
    aw = (a * w[None, :, None]).reshape(-1, m) / scale
    bw = (tau * w[None, :]).reshape(-1)

    # Bounds on beta_j = pi_b + K pi_d with pi_d at the prior: those of pi_b, shifted.
    lo = np.zeros(len(bp.base))
    hi = np.full(len(bp.base), np.inf)
    bounds = dict(bounds or {})
    for name in bounds:
        par.index(name)
    for j, i in enumerate(bp.base):
        lo_i, hi_i = bounds.get(par.names[i], (0.0, math.inf))
        shift = bp.k[j] @ p0[list(bp.dependent)] if bp.dependent else 0.0
        lo[j], hi[j] = lo_i + shift, hi_i + shift
    lo, hi = lo[est], hi[est]
    xw, rw = _lstsq(aw, bw)
    beta_ols = xw / scale
    if np.all(beta_ols >= lo) and np.all(beta_ols <= hi):
        beta, active = beta_ols, []
    else:
        sol = lsq_linear(aw, bw, bounds=(lo * scale, hi * scale), method="bvls", tol=1e-12)
        beta = sol.x / scale
        active = [j for j in range(m) if np.isclose(beta[j], lo[j]) or np.isclose(beta[j], hi[j])]

    # Long-run covariance of the scores (residuals correlated over the position filter's
    # memory): batch means over blocks of 2 ceil(rate / cutoff) samples, in scaled
    # coordinates.
    e = bw - aw @ (beta * scale)
    g = (aw.reshape(nt, 4, m) * e.reshape(nt, 4, 1)).sum(axis=1)  # (N, m) scores
    block = 2 * math.ceil(rate / (cutoff * PARALLEL_FACTOR)) if cutoff is not None else 4
    block = max(1, min(block, nt // 8))
    nb = nt // block
    sums = g[: nb * block].reshape(nb, block, m).sum(axis=1)
    s = (sums.T @ sums) * (nt / (nb * block))
    bread = scipy.linalg.cho_solve(rw, np.eye(m))  # (A^T A)^-1
    cov = bread @ s @ bread
    std = np.sqrt(np.maximum(np.diag(cov), 0.0)) / scale
    return beta, std, active


def _lstsq(a: FloatArray, b: FloatArray) -> tuple[FloatArray, Any]:
    """Least squares of column-scaled ``a`` by the normal equations (one BLAS-3 product and a
    Cholesky of the small Gram matrix: fast for tall logs; ``a`` is scaled to unit column
    RMS, so the Gram matrix's condition is the square of the scaled regressor's, ~1e6 for
    the excitation). Returns the solution and the Cholesky factor of ``a^T a``."""
    import scipy.linalg

    g = a.T @ a
    try:
        c = scipy.linalg.cho_factor(g)
    except np.linalg.LinAlgError as exc:
        raise IdentificationError(
            "the regressor of the identifiable parameters is singular on these data",
            key="unexcited",
        ) from exc
    return scipy.linalg.cho_solve(c, a.T @ b), c
