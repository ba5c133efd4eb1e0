"""Controllers (paper Eq. 24-25) as frozen dataclasses, built into the native controller.

Every law works on ``e = theta - theta_d``, ``e_dot = theta_dot - theta_dot_d`` with scalar
gains ``K_p = kp I``, ``K_D = kd I``:

- :class:`ComputedTorque` (Eq. 24-25): ``tau = M(theta) u + C theta_dot + G + f``,
  ``u = theta_ddot_d - kp e - kd e_dot``, with its own mass model (``"lumped"``, the paper's, or
  ``"rigid"``) and friction compensation ``f`` (``"paper"``: ``lam (sin theta - sin theta_dot)``
  only, as Eq. 23; ``"params"``: the robot's viscous + Coulomb friction plus that term;
  ``"none"``). Gains in 1/s^2 and 1/s.
- :class:`PD`: ``tau = -kp e - kd e_dot``, no model; gains in N m/rad and N m s/rad.
- :class:`PDGravity`: PD plus ``G(theta) + f(theta, theta_dot)`` of the controller's model.
- :class:`PDFeedforward`: PD plus the inverse dynamics of the controller's model along the
  reference.

``controller.build(robot)`` gives the native :class:`schoenflies._core.Controller`, whose
``torque(theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, pose=..., pose_d=...)`` is one
control step (for a plant written in Python, e.g. MuJoCo) and which :func:`schoenflies.simulate`
runs in the native loop. The torque is clipped to the robot's ``limits.torque_max`` (or
``torque_limits``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from . import _checks, _core
from .errors import ParameterError

__all__ = ["PD", "ComputedTorque", "Controller", "PDFeedforward", "PDGravity"]

MODELS = ("lumped", "rigid")
FRICTIONS = ("paper", "params", "none")


def _gain(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name} = {value!r} must be a number", key=name, value=value)
    v = float(value)
    if not math.isfinite(v) or v < 0.0:
        raise ParameterError(f"{name} = {v!r} must be finite and >= 0", key=name, value=v)
    return v


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ParameterError(
            f"{name} = {value!r}: expected one of {', '.join(map(repr, allowed))}",
            key=name,
            value=value,
        )
    return str(value)


class Controller:
    """Base of the controller dataclasses: validation and :meth:`build`."""

    law: ClassVar[str]
    kp: float
    kd: float

    def _params(self) -> tuple[float, str, str]:
        """(lam, model, friction) passed to the native controller."""
        return 0.0, "lumped", "none"

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "lam"):
            if hasattr(self, name):
                object.__setattr__(self, name, _gain(name, getattr(self, name)))
        if hasattr(self, "model"):
            _choice("model", self.model, MODELS)  # type: ignore[attr-defined]
        if hasattr(self, "friction"):
            _choice("friction", self.friction, FRICTIONS)  # type: ignore[attr-defined]

    def build(
        self,
        robot: Any,
        *,
        torque_limits: Any = None,
        payload: float | None = None,
    ) -> _core.Controller:
        """The native controller for ``robot``.

        Args:
            robot: a :class:`schoenflies.Robot`.
            torque_limits: per-joint limits (4,) [N m] (``inf`` for none); default the robot's
                ``limits.torque_max``.
            payload: payload [kg] the controller's model assumes (default the robot's): a
                mismatch between controller and plant.
        """
        lam, model, friction = self._params()
        limits = None
        if torque_limits is not None:
            limits = _checks.vector(
                "torque_limits", torque_limits, 4, allow_inf=True, broadcast=True, unit="N m"
            ).tolist()
        return _core.Controller(
            robot._model,
            self.law,
            self.kp,
            self.kd,
            lam=lam,
            mass_model=model,
            friction=friction,
            payload=None if payload is None else _checks.real("payload", payload, nonneg=True),
            torque_limits=limits,
        )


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

    kp: float = 955.0
    kd: float = 1000.0
    lam: float = 0.5
    model: str = "lumped"
    friction: str = "paper"
    law: ClassVar[str] = "computed_torque"

    def _params(self) -> tuple[float, str, str]:
        return self.lam, self.model, self.friction


@dataclass(frozen=True)
class PD(Controller):
    """Independent-joint PD, no model. ``kp`` [N m/rad], ``kd`` [N m s/rad] (>= 0)."""

    kp: float
    kd: float
    law: ClassVar[str] = "pd"


@dataclass(frozen=True)
class _ModelPD(Controller):
    """PD plus a model term; ``model``, ``friction``, ``lam`` as in :class:`ComputedTorque`
    (default: no friction compensation)."""

    kp: float
    kd: float
    model: str = "lumped"
    friction: str = "none"
    lam: float = 0.0

    def _params(self) -> tuple[float, str, str]:
        return self.lam, self.model, self.friction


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
