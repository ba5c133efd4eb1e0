"""Stubs of the native core module (checked against the built module by mypy.stubtest)."""

from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Model",
    "__version__",
    "all_modes",
    "arm_pairs",
    "dynamics_terms",
    "energy",
    "forward_dynamics",
    "inverse_dynamics",
    "prototype_params",
    "torque_profile",
]

__version__: str

_F = NDArray[np.float64]

@final
class Model:
    def __new__(cls, params: dict[str, Any]) -> Model: ...
    def params(self) -> dict[str, Any]: ...
    @property
    def home(self) -> _F: ...
    @property
    def working_mode(self) -> str: ...
    @property
    def lead(self) -> float: ...
    def inverse_kinematics(self, pose: _F, mode: str | None = None) -> _F: ...
    def forward_kinematics(
        self, theta: _F, guess: _F | None = None, mode: str | None = None
    ) -> _F: ...
    def jacobians(self, pose: _F, mode: str | None = None) -> dict[str, _F]: ...
    def bias(self, pose: _F, theta_dot: _F, mode: str | None = None) -> _F: ...
    def joint_reference(
        self, pose: _F, pose_dot: _F, pose_ddot: _F, mode: str | None = None
    ) -> tuple[_F, _F, _F]: ...
    def singularity_measures(
        self, pose: _F, mode: str | None = None
    ) -> dict[str, NDArray[Any]]: ...
    def loop_geometry(self, pose: _F, mode: str | None = None) -> tuple[_F, _F, _F]: ...
    def arm_distances(self, theta: _F) -> _F: ...
    def mode_of(self, pose: _F, theta: _F) -> list[str]: ...

def prototype_params() -> dict[str, Any]: ...
def arm_pairs() -> list[tuple[int, int]]: ...
def all_modes() -> list[str]: ...
def dynamics_terms(
    model: Model, pose: _F, theta: _F, theta_dot: _F, mass_model: str = "lumped"
) -> tuple[_F, _F, _F]: ...
def inverse_dynamics(
    model: Model,
    pose: _F,
    theta: _F,
    theta_dot: _F,
    theta_ddot: _F,
    mass_model: str = "rigid",
    friction: str = "none",
    lam: float = 0.0,
) -> _F: ...
def forward_dynamics(
    model: Model,
    pose: _F,
    theta: _F,
    theta_dot: _F,
    tau: _F,
    mass_model: str = "rigid",
    friction: str = "none",
    lam: float = 0.0,
) -> _F: ...
def energy(
    model: Model, pose: _F, theta: _F, theta_dot: _F, mass_model: str = "rigid"
) -> tuple[_F, _F]: ...
def torque_profile(tau: _F, theta_dot: _F) -> dict[str, list[float]]: ...
