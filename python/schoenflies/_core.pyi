"""Stubs of the native core module (checked against the built module by mypy.stubtest)."""

from collections.abc import Callable
from typing import Any, Required, TypedDict, Unpack, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "REGRESSOR_NAMES",
    "REGRESSOR_UNITS",
    "Controller",
    "Model",
    "PathTable",
    "PayloadSchedule",
    "Reference",
    "__version__",
    "all_modes",
    "arm_pairs",
    "builtin_params",
    "builtin_robots",
    "check_drive",
    "control_laws",
    "cycle_window",
    "dynamics_terms",
    "energy",
    "forward_dynamics",
    "friction_torque",
    "inverse_dynamics",
    "laws",
    "log_metrics",
    "optional_sections",
    "regressor",
    "regressor_parameters",
    "renamed_keys",
    "run_options",
    "schema",
    "simulate",
    "simulate_batch",
    "stability",
    "time_optimal_pieces",
    "torque_profile",
    "unknown_key_hint",
    "verdicts",
]

__version__: str

_F = NDArray[np.float64]

@final
class PayloadSchedule:
    """The end effector's payload [kg] over one period [s], repeated (the core's
    ``PayloadSchedule``; ``schoenflies.PayloadSchedule`` wraps it). ``breakpoints``:
    ``[(t [s], mass [kg]), ...]``, times in ``[0, period)`` strictly increasing, 1 to 16 of them,
    masses in ``[0, 1000]`` kg; a bad one is a ``ParameterError`` (keys ``payload_schedule.*``)."""

    def __new__(cls, period: float, breakpoints: list[tuple[float, float]]) -> PayloadSchedule: ...
    @staticmethod
    def pick_and_place(period: float, pick: float, place: float, mass: float) -> PayloadSchedule:
        """``mass`` [kg] from ``pick`` to ``place`` [s] (in either order), nothing otherwise."""
    @property
    def period(self) -> float: ...
    @property
    def breakpoints(self) -> list[tuple[float, float]]: ...
    def mass_at(self, t: _F) -> _F:
        """The payload [kg] at each time of ``t`` (1-D float64) [s]."""
    @property
    def max_mass(self) -> float: ...
    @property
    def mean_mass(self) -> float: ...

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
    @property
    def platform(self) -> dict[str, Any]: ...
    @property
    def arm_frames(self) -> _F: ...
    def slider_travel(self, pose: _F) -> _F: ...
    def slider_travel_rate(self, pose_dot: _F) -> _F: ...
    def slider_centre(self, pose: _F) -> _F: ...
    def platform_joints(self, pose: _F) -> _F: ...
    def platform_joint_velocities(self, pose_dot: _F) -> _F: ...
    def elbows(self, theta: _F) -> _F: ...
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
    def elbow_velocities(self, pose: _F, theta_dot: _F, mode: str | None = None) -> _F: ...
    def arm_distances(self, theta: _F) -> _F: ...
    def mode_of(self, pose: _F, theta: _F) -> list[str]: ...
    def usable(
        self,
        pose: _F,
        mode: str | None = None,
        parallel: float | None = None,
        serial: float | None = None,
        condition: float | None = None,
        max_jump: float | None = None,
    ) -> dict[str, NDArray[Any]]: ...

def builtin_params(name: str) -> dict[str, Any]: ...
def builtin_robots() -> list[str]: ...
def schema() -> list[dict[str, Any]]: ...
def renamed_keys() -> list[tuple[str, str, str]]: ...
def optional_sections() -> dict[str, dict[str, Any]]: ...
def unknown_key_hint(key: str) -> str: ...
def check_drive(drive: dict[str, Any], continuous: bool = False) -> None: ...
def arm_pairs() -> list[tuple[int, int]]: ...
def verdicts() -> list[tuple[str, str]]: ...
def all_modes() -> list[str]: ...

@final
class Controller:
    """A law of the core's registry (see ``schoenflies.control`` and ``control_laws()``) with
    its model, torque limits and saturation counters.

    ``law``: a registered name (``laws()``, e.g. ``"computed_torque"``); ``gains``: its named
    gains (``kp``, ``kd``, ``ki`` [1/s^3], ``integral_limit`` [rad s], ``lam`` [N m]; units
    and defaults per law in ``laws()``); ``mass_model``: ``"lumped"`` or ``"rigid"``; ``friction``:
    ``"paper"``, ``"params"`` or ``"none"`` (``lam`` adds the paper's term to it); ``payload``:
    the payload the controller's model assumes [kg], or a :class:`PayloadSchedule` it follows;
    ``torque_limits``: 4 values [N m]
    (default the robot's ``limits.torque_max``). ``model`` is the robot the controller's model
    comes from: in a run its geometry must be the plant's. ``options``: the law's options
    beyond its gains (``laws()``'s ``options``): a name (``str``), a list of numbers, or a
    schedule ``{"period": s, "points": [(t, kg), ...]}``.
    """

    def __new__(
        cls,
        model: Model,
        law: str,
        gains: dict[str, float],
        *,
        mass_model: str = "lumped",
        friction: str = "paper",
        payload: float | PayloadSchedule | None = None,
        torque_limits: list[float] | None = None,
        options: dict[str, Any] | None = None,
    ) -> Controller: ...
    def torque(
        self,
        theta: _F,
        theta_dot: _F,
        theta_d: _F,
        theta_dot_d: _F,
        theta_ddot_d: _F,
        *,
        pose: _F | None = None,
        pose_d: _F | None = None,
        t: float = 0.0,
        period: float = 0.0,
    ) -> _F:
        """One control step: the saturated torque (4,) [N m] for the measured ``theta`` [rad],
        ``theta_dot`` [rad/s] and the reference ``theta_d``, ``theta_dot_d``, ``theta_ddot_d``
        (each (4,) float64). ``pose``: the platform pose consistent with ``theta`` (computed by
        forward geometry, warm-started at the previous call's, when omitted and the law needs
        it); ``pose_d``: the same for ``theta_d`` (only ``pd_feedforward`` reads it); ``t``
        [s]; ``period`` [s]: the step by which a law with state (the integral of
        ``pid_computed_torque``) advances (0: it does not), with anti-windup from the previous
        call's clipping. The core's ``sim::ControllerStep``, the same as ``sf_controller_step``
        of the C ABI."""
    @property
    def saturation_counts(self) -> NDArray[np.uint64]: ...
    def reset(self) -> None: ...
    @property
    def law(self) -> str: ...
    @property
    def gains(self) -> dict[str, float]: ...
    @property
    def torque_limits(self) -> _F: ...
    @property
    def state_names(self) -> list[tuple[str, str]]:
        """``(name, unit)`` of each value of the law's state (a run's ``law_state``
        columns)."""

@final
class Reference:
    """The reference a Python controller's ``torque(t, theta, theta_dot, reference)`` gets."""

    @property
    def theta_d(self) -> _F: ...
    @property
    def theta_dot_d(self) -> _F: ...
    @property
    def theta_ddot_d(self) -> _F: ...
    @property
    def pose(self) -> _F: ...
    @property
    def pose_dot(self) -> _F: ...

def control_laws() -> dict[str, tuple[str, list[tuple[str, str, float | None]]]]:
    """The registered laws: name -> (summary, [(gain, unit, default or None if required)])."""

_Default = bool | int | float | str | list[float] | None

def run_options() -> list[tuple[str, str, str, _Default, str, str]]:
    """The core's run options (``schoenflies::sim::options::OPTIONS``: every key of
    :class:`_RunOptions` but ``plant_model``), each ``(name, kind, unit, default, range, doc)``;
    ``kind`` is ``"bool"``, ``"int"``, ``"real"``, ``"name"``, ``"4 reals"`` or
    ``"payload schedule"``, ``default``
    ``None`` where there is none (required, or unset: the doc says what unset means)."""

class _Law(TypedDict):
    """One law of the core's registry (``laws()``)."""

    name: str  # the registered name, e.g. "computed_torque"
    short: str  # the CLI's --controller name, e.g. "ct"
    title: str  # the law in words, e.g. "computed torque"
    summary: str  # what it computes, one line
    model_based: bool  # uses the controller's model (keys model, friction, lam)
    friction: str  # default friction compensation: "paper", "params" or "none"
    gains: list[tuple[str, str, float | None]]  # (gain, unit, default or None if required)
    options: list[tuple[str, str, str, str]]  # (option, kind: text|numbers|schedule, unit, doc)

def laws() -> list[_Law]:
    """Every registered law with its vocabulary, in the registry's order."""

class _RunOptions(TypedDict, total=False):
    """The options of one run: the keywords of :func:`simulate`, the keys of a run dict of
    :func:`simulate_batch` (a missing key or ``None``: the default shown). Checked by the core
    (:func:`run_options` lists them, with units, ranges and docs); ``plant`` may be a plant
    object and ``plant_model`` a :class:`Model`, which the binding keeps."""

    period: Required[float]
    steps: Required[int]
    substeps: int  # 1
    continuous: bool  # False
    plant: Any  # "rigid"
    plant_model: Model | None  # the run's model: the plant's masses, payload, friction
    plant_friction: str  # "params" (plant_model's viscous + Coulomb) or "none"
    plant_lambda: float  # 0.0: the paper's friction term [N m], with "params"
    plant_payload: PayloadSchedule | None  # the plant's payload schedule; None: plant_model's
    encoder_counts: int | None
    velocity_estimator: str  # "exact"
    velocity_cutoff: float | None
    sensor_delay: int  # 0
    angle_noise: float  # 0.0
    torque_limits: list[float] | None
    delay: int  # 0
    torque_noise: float  # 0.0
    seed: int  # 0
    max_error: float  # 0.5
    initial_offset: _F | None

def simulate(
    model: Model,
    controller: Any,
    t0: float,
    dt_ref: float,
    pose: _F,
    pose_dot: _F,
    pose_ddot: _F,
    **options: Unpack[_RunOptions],
) -> dict[str, Any]:
    """One closed-loop run without the GIL; the reference is (N, 4) C-contiguous float64 on
    the grid ``t0 + k dt_ref``. ``controller``: a :class:`Controller` or an object with
    ``torque(t, theta, theta_dot, reference)`` (called back once per period); ``plant``:
    ``"rigid"`` (default), ``"lumped"`` or an object with ``reset(pose, pose_dot)`` and
    ``step(tau, period)`` returning the (4, 4) state (rows theta, theta_dot, pose,
    pose_dot). Ctrl-C is checked every 256 periods. Returns the logs (``t``, ``theta``,
    ``theta_dot``, ``theta_d``, ``theta_dot_d``, ``theta_ddot_d``, ``tau``, ``pose``,
    ``pose_dot``, ``pose_d``), ``saturation`` (4,) and ``rhs_evaluations``."""

def stability(
    model: Model,
    controller: Any,
    t0: float,
    dt_ref: float,
    pose: _F,
    pose_dot: _F,
    pose_ddot: _F,
    *,
    progress: Callable[[int, int], object] | None = None,
    warmup_cycles: int | None = None,
    extrapolate: int | None = None,
    max_iterations: int | None = None,
    tolerance: float | None = None,
    step: float | None = None,
    reuse_tolerance: float | None = None,
    **options: Unpack[_RunOptions],
) -> dict[str, Any]:
    """The Floquet multipliers of the periodic loop of a run (the options of
    :func:`simulate`; ``steps`` periods = one closed cycle of the reference), without the GIL:
    built-in plants and controllers only. The analysis's own options (``warmup_cycles`` ...
    ``reuse_tolerance``; None: the core's ``StabilityOptions::default()``).
    ``progress(cycle runs done, estimated total)`` about every 50 ms; Ctrl-C checked as often.
    Returns ``multipliers_re``/``multipliers_im`` (n,) sorted by modulus, ``spectral_radius``,
    ``orbit`` (n,), ``clipped``, ``names``, ``units``, ``scales`` (n,), ``jacobian`` (n, n) in
    natural units, ``residual``, ``iterations``, ``cycle_runs``, ``jacobian_at_orbit``,
    ``clip_mismatch``, ``noise_off``, ``saturation`` (4,), ``steps``, ``period``,
    ``wall_time_s``. Raises ``PeriodicOrbitError`` when no orbit is found."""

def simulate_batch(
    references: list[tuple[float, float, _F, _F, _F]],
    runs: list[dict[str, Any]],
    *,
    threads: int = 0,
    keep_logs: bool = True,
    stop_on_error: bool = True,
) -> list[dict[str, Any] | BaseException | None]:
    """Many runs of the built-in plants and :class:`Controller` laws on ``threads`` rayon
    threads (0: one per core) without the GIL. ``references``: ``(t0, dt_ref, pose, pose_dot,
    pose_ddot)`` grids as :func:`simulate` takes them; each run a dict with ``model``,
    ``controller``, ``reference`` (index), ``metrics_cycle`` (``None`` or ``(k, span_s)``)
    and :func:`simulate`'s keywords. Per run: the dict of :func:`simulate` (logs only with
    ``keep_logs``) plus ``metrics`` (as :func:`log_metrics`, over the window),
    ``window_saturation`` (4,) and ``wall_time_s``; or the exception of a failed run (not
    raised; ``.run`` its index); or ``None`` for a run skipped after a lower-index failure
    (``stop_on_error``). Bad run options raise before any run, with ``.run`` set."""

def log_metrics(
    t: _F,
    theta: _F,
    theta_dot: _F,
    theta_d: _F,
    theta_dot_d: _F,
    tau: _F,
    pose: _F,
    pose_d: _F,
) -> dict[str, Any]:
    """Metrics of a log in SI (``t`` (N,), the rest (N, 4) C-contiguous): ``peak_e``,
    ``peak_e_dot``, ``peak_tau``, ``rms_tau`` (4,), ``peak_position_error``,
    ``position_error_at_peak`` (3,) [m], ``peak_orientation_error`` [rad], ``iae`` [rad s],
    ``ise`` [rad^2 s], ``itae`` [rad s^2] (trapezoidal)."""

def cycle_window(
    t: _F, tau: _F, k: int, span: float, torque_limits: list[float]
) -> tuple[int, int, NDArray[np.uint64]]:
    """``(start, stop, saturation)``: the samples ``start:stop`` of cycle ``k`` (0-based) of a
    log at times ``t`` (N,) [s] made of cycles ``span`` [s] long (the ends belong to both
    neighbours), and per joint the samples of that window whose torque ``tau`` (N, 4) [N m]
    sits at ``torque_limits`` (4,) [N m] (as ``metrics_cycle`` of :func:`simulate_batch`).
    ``ParameterError`` if no sample falls in the cycle."""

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
def friction_torque(
    model: Model,
    theta: _F,
    theta_dot: _F,
    friction: str = "plant",
    lam: float = 0.0,
    viscous: bool = True,
) -> _F: ...
def torque_profile(tau: _F, theta_dot: _F) -> dict[str, list[float]]: ...

# Identification (crates/schoenflies-py/src/identify.rs)
REGRESSOR_NAMES: tuple[str, ...]
REGRESSOR_UNITS: tuple[str, ...]

def regressor(
    model: Model,
    theta: _F,
    theta_dot: _F,
    theta_ddot: _F,
    *,
    distal: str = "slender_rod",
    pose_guess: _F | None = None,
) -> tuple[NDArray[np.float64], _F]: ...
def regressor_parameters(model: Model) -> _F: ...

@final
class PathTable:
    def __new__(
        cls,
        t: _F,
        pose: _F,
        pose_dot: _F,
        pose_ddot: _F,
        pose_dot_left: _F,
        pose_ddot_left: _F,
        length_scale: float,
    ) -> PathTable: ...
    @property
    def length(self) -> float: ...
    def at(self, s: _F) -> tuple[_F, _F, _F, _F]: ...
    def sigma_of(self, t: _F) -> _F: ...
    def timed(
        self, s: _F, x: _F, u_start: _F, u_end: _F, t: _F, times: _F, right: bool = True
    ) -> tuple[_F, _F, _F]: ...

def time_optimal_pieces(
    model: Model,
    tables: list[PathTable],
    junctions: list[_F],
    torque_limits: list[float],
    speed_limits: list[float],
    mass_model: str = "rigid",
    friction: str = "plant",
    grid: int = 1000,
    coarse: int = 4,
    tol: float = 4e-3,
    factor: int = 8,
    reach: int = 1,
    levels: int = 3,
    coarse_passes: int = 3,
    threads: int = 2,
) -> list[dict[str, Any]]: ...
