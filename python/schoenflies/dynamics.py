"""Dynamics of a :class:`~schoenflies.Robot` (batch): mass matrix, velocity and gravity
terms, inverse and forward dynamics, energy, torque profiles for motor sizing.

Two mass models (``docs/model.md``): ``"lumped"``, the paper's virtual-work model
(Eq. 21-22, the controller's model), and ``"rigid"``, the plant (arm inertia and centre of
mass, reflected rotor inertia, slender-rod distal links, end effector and payload).
Friction: ``"none"`` or ``"plant"`` (the robot file's ``[friction]``: viscous + smooth
Coulomb), plus the paper's ``lam (sin theta - sin theta_dot)`` term (Eq. 23).

``tau = M theta_ddot + c + G + f`` with ``c = C(theta, theta_dot) theta_dot`` and
``G = dV/dtheta``. Every function takes ``(4,)`` or ``(N, 4)`` arrays and an optional
``pose``; without it the pose is found by forward geometry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _checks, _core
from .errors import ParameterError

if TYPE_CHECKING:
    from .robot import Robot

__all__ = [
    "DynamicsTerms",
    "TorqueProfile",
    "dynamics_terms",
    "energy",
    "forward_dynamics",
    "inverse_dynamics",
    "torque_profile",
]

FloatArray = NDArray[np.float64]
_MODELS = ("lumped", "rigid")
_FRICTIONS = ("none", "plant")


@dataclass(frozen=True)
class DynamicsTerms:
    """``M`` [kg m^2] ``(4, 4)``, ``c = C theta_dot`` [N m] ``(4,)``, ``g = G`` [N m] ``(4,)``
    (leading ``N`` for a batch)."""

    M: FloatArray
    c: FloatArray
    g: FloatArray


@dataclass(frozen=True)
class TorqueProfile:
    """Motor-sizing figures per joint along a motion: ``peak_torque`` [N m], ``rms_torque``
    [N m], ``peak_speed`` [rad/s], ``peak_power`` [W]; ``tau`` is the torque history."""

    peak_torque: FloatArray
    rms_torque: FloatArray
    peak_speed: FloatArray
    peak_power: FloatArray
    tau: FloatArray

    def rows(self) -> list[tuple[str, list[float]]]:
        """The table as ``(label with unit, 4 values)`` rows."""
        return [
            ("peak |tau| [N m]", list(self.peak_torque)),
            ("RMS tau [N m]", list(self.rms_torque)),
            ("peak |theta_dot| [rpm]", list(self.peak_speed * 60.0 / (2.0 * np.pi))),
            ("peak |power| [W]", list(self.peak_power)),
        ]

    def __str__(self) -> str:
        head = f"{'':24s}" + "".join(f"{'joint ' + str(i + 1):>12s}" for i in range(4))
        lines = [head]
        for label, vals in self.rows():
            lines.append(f"{label:24s}" + "".join(f"{v:12.3f}" for v in vals))
        return "\n".join(lines)


def _batch(x: ArrayLike, what: str) -> tuple[FloatArray, bool]:
    return _checks.as_batch(x, what)


def _check(model: str, friction: str | None = None) -> None:
    if model not in _MODELS:
        raise ParameterError(f"model = {model!r}: expected one of {_MODELS}", key="model")
    if friction is not None and friction not in _FRICTIONS:
        raise ParameterError(
            f"friction = {friction!r}: expected one of {_FRICTIONS}", key="friction"
        )


def _pose(robot: Robot, theta: FloatArray, pose: ArrayLike | None) -> FloatArray:
    if pose is None:
        return np.asarray(robot.forward_kinematics(theta), dtype=np.float64)
    p, _ = _batch(pose, "pose")
    if p.shape != theta.shape:
        raise ParameterError(f"pose has shape {p.shape}, theta has {theta.shape}", key="pose")
    return p


def _out(a: Any, single: bool) -> Any:
    a = np.asarray(a)
    return a[0] if single else a


def _second_order(
    core_fn: Any,
    robot: Robot,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    x: ArrayLike,
    x_name: str,
    model: str,
    friction: str,
    lam: float,
    pose: ArrayLike | None,
) -> FloatArray:
    """The shared body of inverse and forward dynamics (``x``: ``theta_ddot`` or ``tau``)."""
    _check(model, friction)
    t, single = _batch(theta, "theta")
    td, _ = _batch(theta_dot, "theta_dot")
    xb, _ = _batch(x, x_name)
    p = _pose(robot, t, pose)
    lam = _checks.real("lam", lam, nonneg=True, unit="N m")
    return _out(core_fn(robot._model, p, t, td, xb, model, friction, lam), single)


def dynamics_terms(
    robot: Robot,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    model: str = "lumped",
    pose: ArrayLike | None = None,
) -> DynamicsTerms:
    """``M(theta)``, ``C(theta, theta_dot) theta_dot`` and ``G(theta)`` (Eq. 21-22)."""
    _check(model)
    t, single = _batch(theta, "theta")
    td, _ = _batch(theta_dot, "theta_dot")
    p = _pose(robot, t, pose)
    m, c, g = _core.dynamics_terms(robot._model, p, t, td, model)
    return DynamicsTerms(_out(m, single), _out(c, single), _out(g, single))


def inverse_dynamics(
    robot: Robot,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    theta_ddot: ArrayLike,
    model: str = "rigid",
    friction: str = "none",
    lam: float = 0.0,
    pose: ArrayLike | None = None,
) -> FloatArray:
    """Joint torques ``tau`` [N m] (Eq. 23) for joint motion [rad, rad/s, rad/s^2]."""
    return _second_order(
        _core.inverse_dynamics,
        robot,
        theta,
        theta_dot,
        theta_ddot,
        "theta_ddot",
        model,
        friction,
        lam,
        pose,
    )


def forward_dynamics(
    robot: Robot,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    tau: ArrayLike,
    model: str = "rigid",
    friction: str = "none",
    lam: float = 0.0,
    pose: ArrayLike | None = None,
) -> FloatArray:
    """Joint accelerations [rad/s^2] under torques ``tau`` [N m] (Cholesky of ``M``)."""
    return _second_order(
        _core.forward_dynamics, robot, theta, theta_dot, tau, "tau", model, friction, lam, pose
    )


def energy(
    robot: Robot,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    model: str = "rigid",
    pose: ArrayLike | None = None,
) -> tuple[Any, Any]:
    """``(T, V)`` [J]: kinetic energy and potential energy (heights from the base plane)."""
    _check(model)
    t, single = _batch(theta, "theta")
    td, _ = _batch(theta_dot, "theta_dot")
    p = _pose(robot, t, pose)
    kin, pot = _core.energy(robot._model, p, t, td, model)
    if single:
        return float(kin[0]), float(pot[0])
    return np.asarray(kin), np.asarray(pot)


def torque_profile(
    robot: Robot,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    theta_ddot: ArrayLike,
    model: str = "rigid",
    friction: str = "plant",
    lam: float = 0.0,
    pose: ArrayLike | None = None,
) -> TorqueProfile:
    """Inverse dynamics along a uniformly sampled joint motion -> peak and RMS torque, peak
    speed and peak power per joint (for actuator sizing)."""
    t, _ = _batch(theta, "theta")
    td, _ = _batch(theta_dot, "theta_dot")
    tau = np.atleast_2d(inverse_dynamics(robot, t, td, theta_ddot, model, friction, lam, pose=pose))
    d = _core.torque_profile(np.ascontiguousarray(tau), td)
    return TorqueProfile(
        np.asarray(d["peak_torque"]),
        np.asarray(d["rms_torque"]),
        np.asarray(d["peak_speed"]),
        np.asarray(d["peak_power"]),
        tau,
    )
