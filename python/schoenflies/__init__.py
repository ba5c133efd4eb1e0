"""schoenflies: dynamics and control of four-limb parallel Schoenflies-motion robots.

Start with :meth:`Robot.prototype` (the Ragnar-architecture robot of the seed paper) or
:meth:`Robot.from_toml`. SI units inside (m, rad, s, kg, N m); pose ``(x, y, z, phi)``.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from ._core import __version__
from .control import (
    PD,
    AdaptiveComputedTorque,
    ComputedTorque,
    Controller,
    PDFeedforward,
    PDGravity,
    PIDComputedTorque,
)
from .design import DesignResult, DesignTask, optimize_design
from .dynamics import DynamicsTerms, TorqueProfile
from .errors import (
    ControllerError,
    ConvergenceError,
    IdentificationError,
    InfeasiblePathError,
    LogError,
    MissingDependencyError,
    ParameterError,
    PeriodicOrbitError,
    PlantError,
    ResourceError,
    SchedulerError,
    SchoenfliesError,
    SimulationDivergedError,
    SingularityError,
    TrajectoryError,
    TuningError,
    UnidentifiableWarning,
    UnreachablePoseError,
    WorkingModeError,
)
from .payload import PayloadSchedule
from .robot import ALL_MODES, ArmPair, Jacobians, LimbMode, ModeDescription, Robot
from .simulation import FROM_DRIVE, ParameterEstimate, SimulationResult, simulate
from .stability import StabilityResult, stability
from .sweep import SweepResult, load_sweep, sweep
from .trajectory import (
    CartesianTrajectory,
    CheckReport,
    from_csv,
    from_waypoints,
    pick_and_place_cycle,
)

#: Names loaded on first use (module ``__getattr__``, PEP 562), so that ``import schoenflies``
#: does not pay for scipy (optimisation, identification), the time-optimal and workspace
#: tools or the batch runner until they are used: name -> submodule.
_LAZY = {
    "BatchResult": "batch",
    "simulate_batch": "batch",
    "IdentificationResult": "identify",
    "excitation_trajectory": "identify",
    "identify": "identify",
    "HeldRate": "maxrate",
    "MaxRateResult": "maxrate",
    "SizingReport": "maxrate",
    "Verification": "maxrate",
    "held_rate": "maxrate",
    "max_rate": "maxrate",
    "max_rate_curve": "maxrate",
    "sizing": "maxrate",
    "time_optimal": "maxrate",
    "GainOptimizationResult": "optimize",
    "optimize_gains": "optimize",
    "TuningResult": "tuning",
    "tune": "tuning",
    "WorkspaceMap": "workspace",
}

if TYPE_CHECKING:  # static analysers see the lazy names as ordinary imports
    from .batch import BatchResult, simulate_batch
    from .identify import IdentificationResult, excitation_trajectory, identify
    from .maxrate import (
        HeldRate,
        MaxRateResult,
        SizingReport,
        Verification,
        held_rate,
        max_rate,
        max_rate_curve,
        sizing,
        time_optimal,
    )
    from .optimize import GainOptimizationResult, optimize_gains
    from .tuning import TuningResult, tune
    from .workspace import WorkspaceMap


def __getattr__(name: str) -> Any:
    """Load a lazy name (or a submodule, e.g. ``schoenflies.optimize``) on first use."""
    module = _LAZY.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value
    try:
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":
            raise
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


#: Functions named like the submodule they live in. The import system binds every submodule it
#: loads as an attribute of its package (``schoenflies.identify`` = the subpackage, as soon as
#: anything imports from it: ``sf.excitation_trajectory``, the CLI, ``from schoenflies.identify
#: import load_log``), which would hide the function ``sf.identify``; :class:`_Package` keeps
#: the function. The submodules stay importable by name (``from schoenflies.identify import``).
_NAMED_LIKE_THEIR_MODULE = ("identify", "stability", "sweep")


class _Package(types.ModuleType):
    """The type of the ``schoenflies`` module object: binding a submodule in place of the
    function of the same name (:data:`_NAMED_LIKE_THEIR_MODULE`) binds the function."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _NAMED_LIKE_THEIR_MODULE and isinstance(value, types.ModuleType):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "ALL_MODES",
    "FROM_DRIVE",
    "PD",
    "AdaptiveComputedTorque",
    "ArmPair",
    "BatchResult",
    "CartesianTrajectory",
    "CheckReport",
    "ComputedTorque",
    "Controller",
    "ControllerError",
    "ConvergenceError",
    "DesignResult",
    "DesignTask",
    "DynamicsTerms",
    "GainOptimizationResult",
    "HeldRate",
    "IdentificationError",
    "IdentificationResult",
    "InfeasiblePathError",
    "Jacobians",
    "LimbMode",
    "LogError",
    "MaxRateResult",
    "MissingDependencyError",
    "ModeDescription",
    "PDFeedforward",
    "PDGravity",
    "PIDComputedTorque",
    "ParameterError",
    "ParameterEstimate",
    "PayloadSchedule",
    "PeriodicOrbitError",
    "PlantError",
    "ResourceError",
    "Robot",
    "SchedulerError",
    "SchoenfliesError",
    "SimulationDivergedError",
    "SimulationResult",
    "SingularityError",
    "SizingReport",
    "StabilityResult",
    "SweepResult",
    "TorqueProfile",
    "TrajectoryError",
    "TuningError",
    "TuningResult",
    "UnidentifiableWarning",
    "UnreachablePoseError",
    "Verification",
    "WorkingModeError",
    "WorkspaceMap",
    "__version__",
    "excitation_trajectory",
    "from_csv",
    "from_waypoints",
    "held_rate",
    "identify",
    "load_sweep",
    "max_rate",
    "max_rate_curve",
    "optimize_design",
    "optimize_gains",
    "pick_and_place_cycle",
    "simulate",
    "simulate_batch",
    "sizing",
    "stability",
    "sweep",
    "time_optimal",
    "tune",
]
