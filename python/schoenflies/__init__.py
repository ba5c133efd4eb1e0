"""schoenflies: dynamics and control of four-limb parallel Schoenflies-motion robots.

Start with :meth:`Robot.prototype` (the Ragnar-architecture robot of the seed paper) or
:meth:`Robot.from_toml`. SI units inside (m, rad, s, kg, N m); pose ``(x, y, z, phi)``.
"""

from __future__ import annotations

from ._core import __version__
from .batch import BatchResult, simulate_batch
from .control import (
    PD,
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
    PlantError,
    ResourceError,
    SchedulerError,
    SchoenfliesError,
    SimulationDivergedError,
    SingularityError,
    TrajectoryError,
    UnidentifiableWarning,
    UnreachablePoseError,
    WorkingModeError,
)
from .identify import IdentificationResult, excitation_trajectory, identify
from .maxrate import (
    MaxRateResult,
    SizingReport,
    Verification,
    max_rate,
    max_rate_curve,
    sizing,
    time_optimal,
)
from .optimize import GainOptimizationResult, optimize_gains
from .robot import ALL_MODES, ArmPair, Jacobians, LimbMode, ModeDescription, Robot
from .simulation import SimulationResult, simulate
from .sweep import SweepResult, load_sweep, sweep
from .trajectory import (
    CartesianTrajectory,
    CheckReport,
    from_csv,
    from_waypoints,
    pick_and_place_cycle,
)
from .workspace import WorkspaceMap

__all__ = [
    "ALL_MODES",
    "PD",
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
    "PlantError",
    "ResourceError",
    "Robot",
    "SchedulerError",
    "SchoenfliesError",
    "SimulationDivergedError",
    "SimulationResult",
    "SingularityError",
    "SizingReport",
    "SweepResult",
    "TorqueProfile",
    "TrajectoryError",
    "UnidentifiableWarning",
    "UnreachablePoseError",
    "Verification",
    "WorkingModeError",
    "WorkspaceMap",
    "__version__",
    "excitation_trajectory",
    "from_csv",
    "from_waypoints",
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
    "sweep",
    "time_optimal",
]
