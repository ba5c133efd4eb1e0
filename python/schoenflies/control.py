"""Controllers (paper Eq. 24-25): the laws of the native core as frozen dataclasses, and the
base class :class:`Controller` for controllers written in Python.

Every law works on ``e = theta - theta_d``, ``e_dot = theta_dot - theta_dot_d`` with scalar
gains ``K_p = kp I``, ``K_D = kd I``:

- :class:`ComputedTorque` (Eq. 24-25): ``tau = M(theta) u + C theta_dot + G + f``,
  ``u = theta_ddot_d - kp e - kd e_dot``, with its own mass model (``"lumped"``, the paper's, or
  ``"rigid"``) and friction compensation ``f`` (``"paper"``: ``lam (sin theta - sin theta_dot)``
  only, as Eq. 23; ``"params"``: the robot's viscous + Coulomb friction plus that term;
  ``"none"``). Gains in 1/s^2 and 1/s.
- :class:`PIDComputedTorque`: the same with integral action, ``u -= ki integral e dt``
  (``ki`` [1/s^3], stable with a perfect model for ``kd kp > ki``), with anti-windup
  (conditional integration while the actuator saturates, ``|integral| <= integral_limit``).
- :class:`PD`: ``tau = -kp e - kd e_dot``, no model; gains in N m/rad and N m s/rad.
- :class:`PDGravity`: PD plus ``G(theta) + f(theta, theta_dot)`` of the controller's model.
- :class:`PDFeedforward`: PD plus the inverse dynamics of the controller's model along the
  reference.
- :class:`AdaptiveComputedTorque`: Slotine-Li adaptive computed torque, whose estimate of the
  payload (or of the base parameters) adapts online (``docs/simulation.md``).

``controller.build(robot)`` gives the native :class:`schoenflies._core.Controller`, whose
``torque(theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, pose=..., pose_d=...)`` is one
control step, and which :func:`schoenflies.simulate` runs in the native loop.

A controller written in Python subclasses :class:`Controller` and overrides
:meth:`Controller.torque` (and :meth:`Controller.reset` if it keeps state); the native loop
calls it once per control period (``docs/simulation.md``).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from . import _checks, _core
from .errors import ParameterError

__all__ = [
    "PD",
    "AdaptiveComputedTorque",
    "ComputedTorque",
    "Controller",
    "PDFeedforward",
    "PDGravity",
    "PIDComputedTorque",
    "law_classes",
    "registry",
]

MODELS = ("lumped", "rigid")
FRICTIONS = ("paper", "params", "none")


def registry() -> dict[str, dict[str, Any]]:
    """The core's registry of laws, by name, in its order: for each law its ``name``,
    ``short`` (the CLI's ``--controller``), ``title``, ``summary``, ``model_based`` (it has the
    fields ``model``, ``friction`` and ``lam``), ``friction`` (its default compensation) and
    ``gains`` as ``(name, unit, default or None if required)``. The dataclasses below take
    their names, gains and defaults from it (a test keeps them equal)."""
    return {law["name"]: dict(law) for law in _core.laws()}


_REGISTRY = registry()

#: Unit of every gain of every registered law, from the core's registry (for the messages).
_GAIN_UNITS: dict[str, dict[str, str]] = {
    law: {name: unit for name, unit, _ in spec["gains"]} for law, spec in _REGISTRY.items()
}


def _default(law: str, gain: str) -> float:
    """The registry's default of ``gain`` of ``law`` (the paper's Eq. 27 gains live there)."""
    value = next(d for name, _, d in _REGISTRY[law]["gains"] if name == gain)
    if value is None:
        raise RuntimeError(f"the core's registry has no default for {law}.{gain}")
    return float(value)


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    return _checks.choice(name, value, allowed)


class Controller:
    """Base of every controller.

    The built-in laws are its frozen dataclasses below (they run natively). A controller
    written in Python subclasses it and overrides :meth:`torque`::

        class MyPD(sf.Controller):
            def torque(self, t, theta, theta_dot, reference):
                e = theta - reference.theta_d
                return -40.0 * e - 2.0 * (theta_dot - reference.theta_dot_d)

    and runs in the same native loop as the built-in laws (every plant, sensor and actuator
    option; a control rate is needed). Its output is saturated by the actuator like theirs.
    """

    #: Name of the native law (built-in laws only).
    law: ClassVar[str | None] = None

    def torque(
        self, t: float, theta: np.ndarray, theta_dot: np.ndarray, reference: _core.Reference
    ) -> Any:
        """The command (4,) [N m] at time ``t`` [s] from the measured ``theta`` (4,) [rad],
        ``theta_dot`` (4,) [rad/s] and the reference (``reference.theta_d`` [rad],
        ``theta_dot_d`` [rad/s], ``theta_ddot_d`` [rad/s^2], ``pose`` [m, m, m, rad],
        ``pose_dot`` [m/s, rad/s]). Called once per control period, in time order."""
        raise NotImplementedError(
            f"{type(self).__name__} must override torque(t, theta, theta_dot, reference)"
        )

    def reset(self) -> None:
        """Forget any state (called at the start of every run). Default: nothing."""

    @property
    def is_native(self) -> bool:
        """True for the built-in laws (run in the core), False for a Python ``torque``."""
        return self.law is not None and type(self).torque is Controller.torque

    # ---- controller files (controller.toml) ------------------------------------------------
    @property
    def file_options(self) -> dict[str, Any]:
        """The options of :meth:`build` and the loop that came from a controller file
        (``torque_limits`` [N m] (4,), ``payload`` [kg], ``control_rate`` [Hz]; those the file
        sets), for a controller read by :meth:`from_toml`; empty otherwise. :meth:`build` uses
        them as its defaults. They are not dataclass fields: ``dataclasses.replace`` and
        ``==`` ignore them."""
        return dict(getattr(self, "_file_options", {}))

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Controller:
        """The built-in controller of a controller file (``controller.toml``, written by
        :meth:`to_toml` or ``schoenflies tune``): the dataclass of its ``law``, with the file's
        ``torque_limits``, ``payload`` and ``control_rate`` in :attr:`file_options`.

        The vocabulary is the C ABI's (``sf_controller_new`` reads the same file as it is):
        ``law``, ``kp``, ``kd``, ``lam``, ``model``, ``friction``, ``ki``, ``integral_limit``
        (the dataclass's fields, with its defaults), ``torque_limits`` (one number or 4 [N m],
        ``inf`` or ``"inf"`` for none), ``payload`` [kg], ``control_rate`` [Hz]. An unknown
        key, a missing gain without default or a bad value is a :class:`ParameterError`
        naming the key and the file. Called on a subclass, the file's law must be that
        class's."""
        from ._files import read_toml

        doc = read_toml(path, "controller file")
        where = f"controller file {os.fspath(path)}"
        return _from_dict(doc, where, cls)

    def to_toml(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        torque_limits: Any = None,
        payload: float | None = None,
        control_rate: float | None = None,
        comment: str | None = None,
    ) -> str:
        """The controller file of a built-in controller (see :meth:`from_toml`), written to
        ``path`` if given (never through a symbolic link) and returned. ``torque_limits``
        [N m], ``payload`` [kg] and ``control_rate`` [Hz] are written when given (default:
        those of :attr:`file_options`); ``comment``: lines put at the top as TOML comments.
        ``Controller.from_toml(path)`` gives back an equal controller, and the C ABI's
        ``sf_controller_new`` builds the same law from the text as it is."""
        if not self.is_native:
            raise ParameterError(
                f"{type(self).__name__} is written in Python: it has no controller file",
                key="controller",
            )
        units = self.gain_units()
        opts = self.file_options
        torque_limits = opts.get("torque_limits") if torque_limits is None else torque_limits
        payload = opts.get("payload") if payload is None else payload
        control_rate = opts.get("control_rate") if control_rate is None else control_rate
        lines = [f"# {line}".rstrip() for line in (comment or "").splitlines()]
        lines.append(f'law = "{self.law}"')
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if v is None:
                continue
            if isinstance(v, dict | tuple | list):
                lines.append(f"{f.name} = {_toml_value(v)}")
            elif isinstance(v, str):
                lines.append(f'{f.name} = "{v}"  # {_FIELD_DOCS.get(f.name, "")}'.rstrip())
            else:
                unit = units.get(f.name) or _FIELD_UNITS.get(f.name, "")
                lines.append(f"{f.name} = {_toml_float(float(v))}  # [{unit}]")
        if torque_limits is not None:
            tl = _checks.vector(
                "torque_limits", torque_limits, 4, allow_inf=True, broadcast=True, unit="N m"
            )
            vals = ", ".join(_toml_float(float(x)) for x in tl)
            lines.append(f"torque_limits = [{vals}]  # [N m] actuator limits per joint")
        if payload is not None:
            p = _checks.real("payload", payload, nonneg=True, unit="kg")
            lines.append(
                f"payload = {_toml_float(p)}  # [kg] the payload of the controller's model"
            )
        if control_rate is not None:
            r = _checks.real("control_rate", control_rate, positive=True, unit="Hz")
            lines.append(f"control_rate = {_toml_float(r)}  # [Hz] the loop's rate")
        text = "\n".join(lines) + "\n"
        if path is not None:
            from ._files import write_text

            write_text(path, text)
        return text

    # ---- built-in laws ---------------------------------------------------------------------
    def _model_options(self) -> tuple[str, str]:
        """(mass model, friction) passed to the native controller: the ``model`` and
        ``friction`` fields of a model-based law, else ``("lumped", "none")``."""
        return getattr(self, "model", "lumped"), getattr(self, "friction", "none")

    def gains(self) -> dict[str, float]:
        """The native law's named gains."""
        raise NotImplementedError(f"{type(self).__name__} is not a built-in law")

    def options(self) -> dict[str, Any]:
        """The native law's options beyond its gains (the registry's ``options``): a name, a
        list of numbers or a schedule ``{"period": s, "points": [(t, kg), ...]}`` each; empty
        for most laws."""
        return {}

    def gain_units(self) -> dict[str, str]:
        """The unit of each of :meth:`gains` (e.g. ``{"kp": "1/s^2", "kd": "1/s", "lam": "N m"}``),
        from the core's registry; empty for a controller written in Python."""
        return dict(_GAIN_UNITS.get(self.law or "", {}))

    def __post_init__(self) -> None:
        units = _GAIN_UNITS.get(self.law or "", {})
        for name in ("kp", "kd", "lam", "ki"):
            if hasattr(self, name):
                value = _checks.real(
                    name, getattr(self, name), nonneg=True, unit=units.get(name, "")
                )
                object.__setattr__(self, name, value)
        if hasattr(self, "integral_limit"):
            value = _checks.real(
                "integral_limit",
                self.integral_limit,
                nonneg=True,
                allow_inf=True,
                unit=units.get("integral_limit", ""),
            )
            object.__setattr__(self, "integral_limit", value)
        if hasattr(self, "model"):
            _choice("model", self.model, MODELS)  # type: ignore[attr-defined]
        if hasattr(self, "friction"):
            _choice("friction", self.friction, FRICTIONS)  # type: ignore[attr-defined]

    def build(
        self,
        robot: Any,
        *,
        torque_limits: Any = None,
        payload: Any = None,
    ) -> _core.Controller:
        """The native controller of a built-in law for ``robot``.

        Args:
            robot: a :class:`schoenflies.Robot`: the controller's model of the machine (it may
                differ from the plant's robot in masses and friction, not in geometry).
            torque_limits: per-joint limits (4,) [N m] (``inf`` for none) of
                ``_core.Controller.torque``; default the robot's ``limits.torque_max``.
            payload: payload [kg] the controller's model assumes (default the robot's): a
                mismatch between controller and plant; or a
                :class:`~schoenflies.PayloadSchedule` the model follows (``docs/payload.md``).
        """
        if not self.is_native:
            raise ParameterError(
                f"{type(self).__name__} is written in Python (it overrides torque): it has no "
                "native controller to build",
                key="controller",
            )
        from .robot import Robot

        if not isinstance(robot, Robot):
            raise ParameterError(
                f"robot = {_checks.show(robot)} must be a schoenflies.Robot (the controller's "
                "model of the machine)",
                key="robot",
            )
        # A controller read by from_toml brings the file's torque_limits and payload.
        loaded = self.file_options
        if torque_limits is None:
            torque_limits = loaded.get("torque_limits")
        if payload is None:
            payload = loaded.get("payload")
        model, friction = self._model_options()
        limits = None
        if torque_limits is not None:
            limits = _checks.vector(
                "torque_limits", torque_limits, 4, allow_inf=True, broadcast=True, unit="N m"
            ).tolist()
        return _core.Controller(
            robot._model,
            str(self.law),
            self.gains(),
            mass_model=model,
            friction=friction,
            payload=_native_payload(payload),
            torque_limits=limits,
            options=self.options() or None,
        )


def _native_payload(payload: Any) -> Any:
    """The core's payload of a controller's model: None, a number [kg] or the core's schedule."""
    from .payload import PayloadSchedule, as_payload

    p = as_payload("payload", payload)
    return p._core if isinstance(p, PayloadSchedule) else p


def _with_lam(c: Any, gains: dict[str, float]) -> dict[str, float]:
    # With friction="none" there is no compensation at all: lam is not used.
    if c.friction != "none":
        gains["lam"] = c.lam
    return gains


@dataclass(frozen=True)
class ComputedTorque(Controller):
    """Computed torque, Eq. 24-25; defaults are the paper's (Eq. 27) with the lumped model.

    Attributes:
        kp: proportional gain [1/s^2] (>= 0).
        kd: derivative gain [1/s] (>= 0).
        lam: ``lambda`` of the compensation ``lam (sin theta - sin theta_dot)`` [N m] (>= 0).
        model: the controller's mass model, ``"lumped"`` (the paper's) or ``"rigid"``.
        friction: ``"paper"`` (the lambda term only), ``"params"`` (the robot's friction plus the
            lambda term) or ``"none"``.
    """

    kp: float = _default("computed_torque", "kp")  # 955 [1/s^2]
    kd: float = _default("computed_torque", "kd")  # 1000 [1/s]
    lam: float = _default("computed_torque", "lam")  # 0.5 [N m]
    model: str = "lumped"
    friction: str = _REGISTRY["computed_torque"]["friction"]  # "paper"
    law: ClassVar[str] = "computed_torque"

    def gains(self) -> dict[str, float]:
        return _with_lam(self, {"kp": self.kp, "kd": self.kd})


@dataclass(frozen=True)
class PIDComputedTorque(Controller):
    """Computed torque with integral action and anti-windup.

    ``u = theta_ddot_d - kp e - kd e_dot - ki z``, ``z = integral e dt`` (advanced once per
    control period), ``tau = M u + C theta_dot + G + f``. With a perfect model the error obeys
    ``e''' + kd e'' + kp e' + ki e = 0``, stable for ``kd kp > ki``; building refuses
    ``ki >= kp kd``. That condition is necessary, not sufficient: with the controller's model
    not the plant, a sampled controller, a filter or a delay, a loop that passes it can be
    unstable (``PIDComputedTorque(kp=1e4, kd=200, lam=0, ki=1e5)`` on the lumped model grows
    about x1.2 per cycle); :func:`schoenflies.stability` decides. Anti-windup: a joint stops
    integrating while the actuator clipped its last command and the integral would grow, and
    ``|z_i| <= integral_limit`` always.

    Attributes:
        kp [1/s^2], kd [1/s], lam [N m], model, friction: as :class:`ComputedTorque`.
        ki: integral gain [1/s^3] (>= 0; 0 is :class:`ComputedTorque`).
        integral_limit: bound on ``|z_i|`` [rad s] (``inf``: none).
    """

    kp: float = _default("pid_computed_torque", "kp")  # 955 [1/s^2]
    kd: float = _default("pid_computed_torque", "kd")  # 1000 [1/s]
    ki: float = _default("pid_computed_torque", "ki")  # 0 [1/s^3]
    lam: float = _default("pid_computed_torque", "lam")  # 0.5 [N m]
    integral_limit: float = _default("pid_computed_torque", "integral_limit")  # inf [rad s]
    model: str = "lumped"
    friction: str = _REGISTRY["pid_computed_torque"]["friction"]  # "paper"
    law: ClassVar[str] = "pid_computed_torque"

    def gains(self) -> dict[str, float]:
        g = {"kp": self.kp, "kd": self.kd, "ki": self.ki, "integral_limit": self.integral_limit}
        return _with_lam(self, g)


@dataclass(frozen=True)
class PD(Controller):
    """Independent-joint PD, no model. ``kp`` [N m/rad], ``kd`` [N m s/rad] (>= 0)."""

    kp: float
    kd: float
    law: ClassVar[str] = "pd"

    def gains(self) -> dict[str, float]:
        return {"kp": self.kp, "kd": self.kd}


@dataclass(frozen=True)
class _ModelPD(Controller):
    """PD plus a model term; ``model``, ``friction``, ``lam`` as in :class:`ComputedTorque`
    (default: no friction compensation)."""

    kp: float
    kd: float
    model: str = "lumped"
    friction: str = "none"
    lam: float = 0.0

    def gains(self) -> dict[str, float]:
        return _with_lam(self, {"kp": self.kp, "kd": self.kd})


@dataclass(frozen=True)
class PDGravity(_ModelPD):
    """PD plus gravity (and friction) compensation at the measured state.

    ``kp`` [N m/rad], ``kd`` [N m s/rad]; ``model``, ``friction``, ``lam`` as in
    :class:`ComputedTorque` (default: no friction compensation).
    """

    law: ClassVar[str] = "pd_gravity"


@dataclass(frozen=True)
class PDFeedforward(_ModelPD):
    """PD plus the controller model's inverse dynamics along the reference (feedforward).

    ``kp`` [N m/rad], ``kd`` [N m s/rad]; ``model``, ``friction``, ``lam`` as in
    :class:`ComputedTorque` (default: no friction compensation).
    """

    law: ClassVar[str] = "pd_feedforward"


def torque_gains(robot: Any, kp: float, kd: float) -> tuple[float, float]:
    """PD gains on torque [N m/rad, N m s/rad] with the bandwidth of computed-torque gains
    ``kp`` [1/s^2], ``kd`` [1/s]: those times the mean joint inertia of the lumped model at
    the robot's home (the baselines of ``schoenflies reproduce`` and the CLI's defaults)."""
    theta = robot.inverse_kinematics(robot.home)
    m = robot.dynamics_terms(theta, np.zeros(4), model="lumped", pose=robot.home).M
    m_bar = float(np.mean(np.diag(m)))
    return kp * m_bar, kd * m_bar


#: Units of the dataclass fields that are not gains of the registry (controller files).
_FIELD_UNITS = {"lam": "N m", "integral_limit": "rad s"}
_FIELD_DOCS = {
    "model": "the controller's mass model: lumped | rigid",
    "friction": "friction compensation: paper | params | none",
}
#: Keys of a controller file besides the dataclass fields (the C ABI's spec, spec.rs).
_FILE_KEYS = ("torque_limits", "payload", "control_rate")


def _toml_float(x: float) -> str:
    """``x`` as a TOML float that reads back exactly (``inf`` for infinity)."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x))


def _toml_value(v: Any) -> str:
    """A number, name, array or inline table as TOML (a law's options)."""
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return f'"{v}"'
    return _toml_float(float(v))


#: What :class:`AdaptiveComputedTorque` can adapt.
ADAPT = ("payload", "base")


def _schedule(value: Any) -> dict[str, Any]:
    """A gripper schedule as the core takes it: ``{"period": s, "points": [(t, kg), ...]}``
    from such a dict, a pair ``(period, points)`` or an object with ``period`` and
    ``points`` (or ``breakpoints``) attributes (e.g. ``sf.PayloadSchedule``)."""
    if isinstance(value, dict):
        period, points = value.get("period"), value.get("points")
    elif isinstance(value, tuple | list) and len(value) == 2:
        period, points = value
    else:
        period = getattr(value, "period", None)
        points = getattr(value, "points", getattr(value, "breakpoints", None))
        if callable(points):
            points = points()
    if period is None or points is None:
        raise ParameterError(
            f"gripper = {_checks.show(value)}: expected a payload schedule, e.g. "
            "{'period': 0.5, 'points': [(0.0, 1.0), (0.25, 0.0)]} [s, kg]",
            key="gripper",
            value=value,
        )
    from .payload import PayloadSchedule

    try:  # the one home of a schedule's checks (the core's), the error named `gripper`
        sched = PayloadSchedule(points, period=period)
    except ParameterError as e:
        raise ParameterError(f"gripper: {e}", key="gripper", value=value) from None
    return {"period": sched.period, "points": sched.breakpoints}


@dataclass(frozen=True)
class AdaptiveComputedTorque(Controller):
    """Adaptive computed torque (Slotine-Li, passivity-based; ``docs/simulation.md``).

    ``s = e_dot + Lambda e``, ``Lambda = kp / kd``, ``tau = Y_r(theta, theta_dot, theta_dot_r,
    theta_ddot_r) pi_hat - K_D s + lam (sin theta - sin theta_dot)`` with
    ``theta_dot_r = theta_dot_d - Lambda e``, ``K_D = kd M_0`` (``M_0`` the model's mass matrix
    at home), and the estimate ``pi_hat_dot = -Gamma Y_r^T s - sigma (pi_hat - pi_0)``
    (once per control sample) projected onto its bounds. With a perfect model near home the
    error obeys ``(p + kd)(p + kp/kd) e = 0``: the paper's gains are the defaults.
    The estimate is read back per sample as :attr:`SimulationResult.parameter_estimate`.

    Attributes:
        kp: [1/s^2] and kd: [1/s] (> 0), as for :class:`ComputedTorque`.
        gamma: adaptation gain [N m/rad] (> 0) on the normalised parameters (each parameter
            times the RMS torque of its regressor column at random states), or one per adapted
            parameter (a sequence).
        sigma: leakage toward the initial estimate [1/s] (>= 0): a direction the cycle does
            not excite then decays instead of drifting (its Floquet multiplier
            ``exp(-sigma T_cycle)`` instead of 1).
        lam: ``lambda`` of the fixed term ``lam (sin theta - sin theta_dot)`` [N m] (>= 0).
        adapt: ``"payload"`` (the payload mass only; default) or ``"base"`` (the base
            parameters of the rigid model + friction).
        bounds: ``{name: (low, high)}`` replacing the physical bound ``(0, inf)`` of a
            parameter (``schoenflies.identify.PHYSICAL_NAMES``; SI) or, with
            ``adapt="payload"``, of ``"payload"`` [kg].
        gripper: the gripper's signal, a payload schedule (``sf.PayloadSchedule``,
            ``{"period": s, "points": [(t, kg), ...]}``): the payload column counts while its
            mass is > 0, so the estimate is the part's mass.
        model, friction: the controller's model as for :class:`ComputedTorque`; it gives the
            initial estimate ``pi_0`` (default friction ``"params"``: the robot's viscous and
            Coulomb friction, adapted in ``"base"`` mode).
    """

    kp: float = _default("adaptive_computed_torque", "kp")  # 955 [1/s^2]
    kd: float = _default("adaptive_computed_torque", "kd")  # 1000 [1/s]
    gamma: float | tuple[float, ...] = _default("adaptive_computed_torque", "gamma")  # [N m/rad]
    sigma: float = _default("adaptive_computed_torque", "sigma")  # [1/s]
    lam: float = _default("adaptive_computed_torque", "lam")  # [N m]
    model: str = "lumped"
    friction: str = _REGISTRY["adaptive_computed_torque"]["friction"]  # "params"
    adapt: str = "payload"
    bounds: Any = None
    gripper: Any = None
    law: ClassVar[str] = "adaptive_computed_torque"
    #: Fields that are the law's options, not gains (see :meth:`options`).
    option_fields: ClassVar[tuple[str, ...]] = ("adapt", "bounds", "gripper")

    def __post_init__(self) -> None:
        units = _GAIN_UNITS["adaptive_computed_torque"]
        g = self.gamma
        if isinstance(g, str) or not np.isscalar(g):
            try:
                arr = np.asarray(g, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise ParameterError(
                    f"gamma = {_checks.show(g)}: expected a number or one per adapted "
                    "parameter [N m/rad]",
                    key="gamma",
                    value=g,
                ) from None
            for i, x in enumerate(arr):
                if not (math.isfinite(x) and x > 0.0):
                    raise ParameterError(
                        f"gamma[{i}] = {x:g} N m/rad: every adaptation gain must be finite "
                        "and > 0 (Gamma positive definite)",
                        key="gamma",
                        value=float(x),
                    )
            if arr.size == 0:
                raise ParameterError("gamma = []: no adaptation gain", key="gamma", value=g)
            object.__setattr__(self, "gamma", tuple(float(x) for x in arr))
        else:
            v = _checks.real("gamma", g, positive=True, unit=units["gamma"])
            object.__setattr__(self, "gamma", v)
        for name in ("kp", "kd"):
            _checks.real(name, getattr(self, name), positive=True, unit=units[name])
        v = _checks.real("sigma", self.sigma, nonneg=True, unit=units["sigma"])
        object.__setattr__(self, "sigma", v)
        _choice("adapt", self.adapt, ADAPT)
        if self.bounds is not None:
            from .identify.estimation import _check_bounds

            b = _check_bounds(self.bounds)
            names = (*_core.REGRESSOR_NAMES, "payload")
            for k in b:
                if k not in names:
                    raise ParameterError(
                        f"bounds[{k!r}]: not a parameter (one of {', '.join(names)})",
                        key="bounds",
                        value=k,
                    )
                if (k == "payload") != (self.adapt == "payload"):
                    raise ParameterError(
                        f"bounds[{k!r}] does not apply to adapt = {self.adapt!r} (payload mode "
                        "bounds 'payload' [kg]; base mode the physical parameters)",
                        key="bounds",
                        value=k,
                    )
            object.__setattr__(self, "bounds", b)
        if self.gripper is not None:
            object.__setattr__(self, "gripper", _schedule(self.gripper))
        super().__post_init__()

    def gains(self) -> dict[str, float]:
        g: dict[str, float] = {"kp": self.kp, "kd": self.kd, "sigma": self.sigma}
        if isinstance(self.gamma, float):
            g["gamma"] = self.gamma
        return _with_lam(self, g)

    def options(self) -> dict[str, Any]:
        o: dict[str, Any] = {"adapt": self.adapt}
        if not isinstance(self.gamma, float):
            o["gamma"] = list(self.gamma)
        if self.bounds:
            o["bounds"] = {k: (float(a), float(b)) for k, (a, b) in self.bounds.items()}
        if self.gripper is not None:
            o["gripper"] = self.gripper
        return o


#: The dataclass of each law; a new law of the registry adds its class here.
_CLASSES: tuple[type[Controller], ...] = (
    ComputedTorque,
    PIDComputedTorque,
    PD,
    PDGravity,
    PDFeedforward,
    AdaptiveComputedTorque,
)


def law_classes() -> dict[str, type[Controller]]:
    """The dataclass of every law of the core's registry, by law name, in the registry's order
    (every registered law has one: a test checks it)."""
    by_law = {str(c.law): c for c in _CLASSES}
    return {name: by_law[name] for name in _REGISTRY if name in by_law}


def _from_dict(doc: dict[str, Any], where: str, cls: type[Controller]) -> Controller:
    """The controller of a parsed controller file (``where`` names it in the messages)."""
    laws = law_classes()
    law = doc.get("law")
    if law is None:
        raise ParameterError(
            f"{where}: `law` is missing: name the law, one of {', '.join(map(repr, laws))}",
            key="law",
        )
    if not isinstance(law, str) or law not in laws:
        raise ParameterError(
            f"{where}: law = {_checks.show(law)}: expected one of {', '.join(map(repr, laws))}",
            key="law",
            value=law,
        )
    klass = laws[law]
    if cls is not Controller and not issubclass(klass, cls):
        raise ParameterError(
            f"{where}: law = {law!r} is a {klass.__name__}, not a {cls.__name__}",
            key="law",
            value=law,
        )
    fields = {f.name for f in dataclasses.fields(klass)}  # type: ignore[arg-type]
    known = {"law", *fields, *_FILE_KEYS}
    for k in doc:
        if k not in known:
            raise ParameterError(
                f"{where}: `{k}` is not a key of a {law} controller file (known: "
                f"{', '.join(sorted(known))})",
                key=str(k),
            )
    kwargs: dict[str, Any] = {}
    for k in fields:
        if k in doc:
            v = doc[k]
            if k == "integral_limit" and v == "inf":
                v = math.inf
            kwargs[k] = v
    try:
        ctrl = klass(**kwargs)
    except TypeError as e:  # a gain without default is missing
        missing = sorted(fields - set(kwargs) - {"model", "friction", "lam"})
        raise ParameterError(
            f"{where}: {', '.join(f'`{m}`' for m in missing)} missing (no default for {law})",
            key=missing[0] if missing else "law",
        ) from e
    except ParameterError as e:
        raise ParameterError(f"{where}: {e}", key=e.key, value=e.value) from None
    opts: dict[str, Any] = {}
    if "torque_limits" in doc:
        raw = doc["torque_limits"]
        raw = [math.inf if x == "inf" else x for x in raw] if isinstance(raw, list) else raw
        raw = math.inf if raw == "inf" else raw
        try:
            opts["torque_limits"] = _checks.vector(
                "torque_limits", raw, 4, allow_inf=True, broadcast=True, unit="N m"
            )
        except ParameterError as e:
            raise ParameterError(f"{where}: {e}", key="torque_limits") from None
    for k, unit, positive in (("payload", "kg", False), ("control_rate", "Hz", True)):
        if k in doc:
            try:
                opts[k] = _checks.real(k, doc[k], positive=positive, nonneg=True, unit=unit)
            except ParameterError as e:
                raise ParameterError(f"{where}: {e}", key=k, value=doc[k]) from None
    object.__setattr__(ctrl, "_file_options", opts)
    return ctrl
