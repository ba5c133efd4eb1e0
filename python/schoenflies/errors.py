"""Exception tree of schoenflies.

Every error is a :class:`SchoenfliesError` and also the matching built-in, so callers can
catch either. Messages name the bad value, the limit and where it was (config key, limb,
sample index, time). The native core raises these classes directly (see
``crates/schoenflies-py/src/errors.rs``), with the attributes below filled in.
"""

from __future__ import annotations

__all__ = [
    "ControllerError",
    "ConvergenceError",
    "IdentificationError",
    "InfeasiblePathError",
    "LogError",
    "MissingDependencyError",
    "ParameterError",
    "PeriodicOrbitError",
    "PlantError",
    "ResourceError",
    "SchedulerError",
    "SchoenfliesError",
    "SimulationDivergedError",
    "SingularityError",
    "TrajectoryError",
    "UnidentifiableWarning",
    "UnreachablePoseError",
    "WorkingModeError",
]


class SchoenfliesError(Exception):
    """Base class of every schoenflies error.

    Attributes (``None`` where they do not apply):
        key: configuration key (e.g. ``"geometry.b"``).
        limb: 1-based limb number, as in the paper.
        sample: 0-based index of the sample in a batch.
        time: simulation or trajectory time [s].
        value: the offending value.
    """

    key: str | None = None
    limb: int | None = None
    sample: int | None = None
    time: float | None = None
    value: object = None

    def __init__(self, message: str, **fields: object) -> None:
        super().__init__(message)
        for name, val in fields.items():
            setattr(self, name, val)


class ParameterError(SchoenfliesError, ValueError):
    """A robot parameter, controller gain, option or config entry is invalid."""


class UnreachablePoseError(SchoenfliesError, ValueError):
    """A pose is outside the workspace: the loop of ``limb`` cannot close."""


class SingularityError(SchoenfliesError, ValueError):
    """A configuration is at or too near a serial or parallel singularity."""


class ConvergenceError(SchoenfliesError, ArithmeticError):
    """An iterative solve (forward geometry) did not converge."""


class WorkingModeError(SchoenfliesError, ValueError):
    """Forward geometry found an assembly outside the requested working mode."""


class TrajectoryError(SchoenfliesError, ValueError):
    """A trajectory is malformed, or leaves the workspace at ``time``/``sample``. Raised from
    a usability verdict (:func:`~schoenflies.trajectory.check`,
    :func:`~schoenflies.time_optimal`), ``reason`` is its code
    (:data:`schoenflies.robot.VERDICTS`: 6 phi travel, 7 joint limit, 8 arm clearance, 9
    joint-angle jump, ...)."""

    reason: int | None = None


class InfeasiblePathError(TrajectoryError):
    """A path cannot be followed at any speed within the torque (and speed) limits: the
    gravity load exceeds a joint's limit, or the joints' limits admit no path acceleration.
    ``s`` [m] is the place along the path, ``sample`` the grid point, ``time`` the time of
    the given trajectory there, ``limb`` the joint, ``value`` what it needs [N m]."""

    s: float | None = None


class SimulationDivergedError(SchoenfliesError, RuntimeError):
    """A simulation produced a non-finite or runaway state at ``time``."""


class PeriodicOrbitError(SimulationDivergedError):
    """The periodic closed loop has no periodic orbit that :func:`schoenflies.stability` could
    find: a cycle run diverged (``time`` [s] into the cycle, ``value`` its joint error or the
    plant's measure, ``growth`` infinite), or the Newton shooting did not converge (``growth``
    the ratio of its last two residuals, ``residual`` the last one in the state's natural units,
    ``iterations`` its steps). ``cycles`` is the number of one-cycle runs done."""

    growth: float | None = None
    residual: float | None = None
    cycles: int | None = None
    iterations: int | None = None


class MissingDependencyError(SchoenfliesError, ImportError):
    """An optional dependency (e.g. the ``mujoco`` extra) is not installed."""


class ResourceError(SchoenfliesError, MemoryError):
    """A job would need more memory than the machine has: refused before anything is
    allocated. ``value`` is the estimated need [bytes], ``available`` what there is [bytes]."""

    available: int | None = None


class SchedulerError(SchoenfliesError, ConnectionError):
    """The Dask scheduler at ``address`` cannot be reached (within the timeout), has no
    workers, or went away during a sweep."""

    address: str | None = None


class ControllerError(SchoenfliesError, RuntimeError):
    """A controller written in Python failed during a run: it raised, returned the wrong
    shape or a non-finite torque. ``time`` is the simulation time [s], ``controller`` the
    controller's class name; the original exception, if any, is the ``__cause__``."""

    controller: str | None = None


class PlantError(SchoenfliesError, RuntimeError):
    """A plant written in Python failed during a run (raised an exception that is not a
    schoenflies error, or returned a malformed state) at ``time`` [s]; ``plant`` is its class
    name and the original exception the ``__cause__``."""

    plant: str | None = None


class LogError(SchoenfliesError, ValueError):
    """A measured log is unusable: missing column or topic, NaN, time not increasing, a gap,
    too few samples (``key``: the column or topic; ``sample``, ``time``: where)."""


class IdentificationError(SchoenfliesError, ValueError):
    """The data cannot identify what was asked (``value``: the unidentifiable parameters)."""


class UnidentifiableWarning(UserWarning):
    """Parameters the data do not excite were held at the prior robot's values."""


class TuningError(SchoenfliesError, RuntimeError):
    """:func:`schoenflies.tune` found no controller that meets its constraints (or the law
    has no gains to tune). ``key`` names the constraint that failed (``"max_spectral_radius"``,
    ``"torque_reserve"``, ``"rms_feedback_budget"``, ...) and ``value`` the best value it
    saw; the message gives the numbers and the limit."""
