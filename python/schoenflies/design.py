"""Design optimisation (dimensional synthesis) of the robot's dimensions (``docs/design.md``).

Given a *task* (the pick-and-place test cycle at a cpm and payload, and a workspace box that
must be usable), :func:`optimize_design` searches arm length ``b``, link length ``l``, the
base half-widths (``|A_x|``, ``|A_y|`` of the actuated joints), platform radius ``r`` and
the transmission lead ``h`` within bounds for the design that minimises the peak (or RMS) joint
torque of the closed-loop test cycle, or maximises the time-optimal cycle rate
(:func:`~schoenflies.max_rate`), subject to:

- the robot assembles and every sampled pose of the box (x, y, z and phi over its ranges) is
  usable: reachable in the working mode, away from serial and parallel singularities, within
  the joint limits, arms at least ``limits.arm_clearance`` apart (so no crossing) and the
  condition number of ``diag(1,1,1,L) J`` at most ``condition_max``;
- the test cycle runs in closed loop (computed torque on the rigid plant by default).

The search is scipy's differential evolution, seeded; each generation's designs are checked
kinematically here and simulated together by one :func:`~schoenflies.sweep` (so on Dask
with a ``client``). Every evaluated design is kept; the Pareto front of peak torque against
workspace size (the volume of the largest box similar to the task box, about its centre,
that stays usable) is taken over all feasible ones.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _checks, _files
from ._pareto import nondominated
from .control import ComputedTorque, Controller
from .errors import ParameterError, SchoenfliesError
from .params import SCHEMA, dump_toml

__all__ = [
    "DESIGN_VARIABLES",
    "DesignResult",
    "DesignTask",
    "design_robot",
    "optimize_design",
    "pareto_front",
    "usable_fraction",
    "workspace_scale",
    "write_design",
]

#: The robot-file key of the transmission lead.
LEAD_KEY = "platform.lead"
assert LEAD_KEY in {k.name for k in SCHEMA}

#: Design variables: name -> (unit, meaning, default bounds as factors of the base robot's).
DESIGN_VARIABLES: dict[str, tuple[str, str, tuple[float, float]]] = {
    "arm_length": ("m", "proximal arm length b (geometry.b)", (0.6, 1.4)),
    "link_length": ("m", "distal link length l (geometry.l)", (0.7, 1.4)),
    "base_half_x": ("m", "base half-width |A_x| of the actuated joints (limb.base)", (0.6, 1.4)),
    "base_half_y": ("m", "base half-width |A_y| of the actuated joints (limb.base)", (0.6, 1.6)),
    "platform_radius": ("m", "platform joint radius r (geometry.r)", (0.6, 1.4)),
    "lead": ("m/rev", f"transmission lead h ({LEAD_KEY})", (0.5, 2.0)),
}
OBJECTIVES = ("peak_torque", "rms_torque", "max_rate")
#: Penalty of an infeasible design [N m]: above any torque a feasible design needs; grows
#: with the share of the box that is not usable, so the search is pushed towards feasibility.
INFEASIBLE_PENALTY = 1e6


def _base_values(robot: Any) -> dict[str, float]:
    p = robot.params
    base = np.asarray(p["limb.base"], dtype=np.float64)
    return {
        "arm_length": float(p["geometry.b"]),
        "link_length": float(p["geometry.l"]),
        "base_half_x": float(np.max(np.abs(base[:, 0]))),
        "base_half_y": float(np.max(np.abs(base[:, 1]))),
        "platform_radius": float(p["geometry.r"]),
        "lead": float(p[LEAD_KEY]),
    }


def design_changes(
    robot: Any, values: Mapping[str, float], scale_masses: bool = True
) -> dict[str, Any]:
    """The robot-file changes of a design (``values``: design variables, the rest kept).

    The limb bases keep their signs, heights and proportions and scale to the half-widths
    (the largest ``|A_x|``, ``|A_y|``); with
    ``scale_masses`` the arm's mass and centre of mass scale with ``b``, its inertia with
    ``b^3`` and the distal links' mass with ``l`` (same cross-sections)."""
    p = robot.params
    b0 = _base_values(robot)
    v = {**b0, **values}
    base = np.asarray(p["limb.base"], dtype=np.float64)
    # Every limb's base scales by the same factor per axis (a base on an axis stays there,
    # an asymmetric layout keeps its proportions); the half-widths are the largest |A_x|, |A_y|.
    bx = base[:, 0] * (v["base_half_x"] / b0["base_half_x"]) if b0["base_half_x"] else base[:, 0]
    by = base[:, 1] * (v["base_half_y"] / b0["base_half_y"]) if b0["base_half_y"] else base[:, 1]
    changes: dict[str, Any] = {
        "geometry.b": v["arm_length"],
        "geometry.l": v["link_length"],
        "geometry.r": v["platform_radius"],
        LEAD_KEY: v["lead"],
        "limb.base": [[float(bx[i]), float(by[i]), float(base[i, 2])] for i in range(4)],
    }
    if scale_masses:
        kb = v["arm_length"] / b0["arm_length"]
        kl = v["link_length"] / b0["link_length"]
        changes["inertia.arm_mass"] = float(p["inertia.arm_mass"]) * kb
        changes["inertia.arm_com"] = float(p["inertia.arm_com"]) * kb
        changes["inertia.arm_inertia"] = float(p["inertia.arm_inertia"]) * kb**3
        changes["inertia.distal_mass"] = float(p["inertia.distal_mass"]) * kl
    return changes


def design_robot(robot: Any, values: Mapping[str, float], scale_masses: bool = True) -> Any:
    """``robot`` with the design variables ``values`` (see :func:`design_changes`)."""
    for k in values:
        if k not in DESIGN_VARIABLES:
            raise ParameterError(
                f"unknown design variable `{k}` (known: {', '.join(DESIGN_VARIABLES)})", key=k
            )
    return robot.replace(design_changes(robot, values, scale_masses))


# ---- the task ------------------------------------------------------------------------------


@dataclass(frozen=True)
class DesignTask:
    """What the robot must do.

    Attributes:
        cpm: test-cycle rate [cycles/min].
        payload: payload [kg].
        box: ``((x_min, x_max), (y_min, y_max), (z_min, z_max))`` [m] in the base frame: every
            sampled pose in it must be usable. ``None``: x +-160 mm, y +-80 mm, z +-50 mm
            about the base robot's home (resolved by :func:`optimize_design`).
        phi: ``(phi_min, phi_max)`` [rad] the end effector must turn through in the box.
        samples: grid points along x, y, z and phi (each >= 2).
        condition_max: largest condition number of ``diag(1,1,1,L) J`` allowed [-].
        length, height: the cycle's span and rise [m] (25/305/25 mm by default).
        centre: the cycle's centre (x, y, z) [m]; ``None``: the box's centre.
    """

    cpm: float = 120.0
    payload: float = 1.0
    box: tuple[tuple[float, float], tuple[float, float], tuple[float, float]] | None = None
    phi: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    samples: tuple[int, int, int, int] = (5, 3, 3, 3)
    condition_max: float = 50.0
    length: float = 0.305
    height: float = 0.025
    centre: tuple[float, float, float] | None = None

    def resolved(self, robot: Any) -> DesignTask:
        """The task checked, with the default box and centre filled in for ``robot``."""
        cpm = _checks.real("task.cpm", self.cpm, positive=True, unit="cycles/min")
        payload = _checks.real("task.payload", self.payload, nonneg=True, unit="kg")
        cond = _checks.real("task.condition_max", self.condition_max, positive=True)
        if cond < 1.0:
            raise ParameterError(
                f"task.condition_max = {cond} must be >= 1 (a condition number)",
                key="task.condition_max",
                value=cond,
            )
        length = _checks.real("task.length", self.length, nonneg=True, unit="m")
        height = _checks.real("task.height", self.height, nonneg=True, unit="m")
        if self.box is None:
            h = robot.home
            box = ((-0.16, 0.16), (-0.08, 0.08), (h[2] - 0.05, h[2] + 0.05))
        else:
            box = self.box
        if not isinstance(box, Sequence) or len(box) != 3:
            raise ParameterError(
                f"task.box = {box!r}: expected ((x_min, x_max), (y_min, y_max), (z_min, z_max)) "
                "in m",
                key="task.box",
            )
        rb = []
        for axis, rng in zip("xyz", box, strict=True):
            lo, hi = _checks.vector(f"task.box.{axis}", rng, 2, unit="m")
            if not hi > lo:
                raise ParameterError(
                    f"task.box.{axis} = ({lo}, {hi}) m must be increasing",
                    key=f"task.box.{axis}",
                    value=(lo, hi),
                )
            rb.append((float(lo), float(hi)))
        plo, phi_hi = _checks.vector("task.phi", self.phi, 2, unit="rad")
        if not phi_hi >= plo:
            raise ParameterError(
                f"task.phi = ({plo}, {phi_hi}) rad must not decrease", key="task.phi"
            )
        if not isinstance(self.samples, Sequence) or len(self.samples) != 4:
            raise ParameterError(
                f"task.samples = {self.samples!r}: expected 4 counts (x, y, z, phi)",
                key="task.samples",
            )
        samples = tuple(
            _checks.integer(f"task.samples[{k}]", n, 2) for k, n in enumerate(self.samples)
        )
        if math.prod(samples) > 100_000:
            raise ParameterError(
                f"task.samples = {samples}: {math.prod(samples)} poses per design, more than "
                "100000",
                key="task.samples",
            )
        centre = self.centre
        if centre is None:
            centre = tuple(0.5 * (lo + hi) for lo, hi in rb)
        c = _checks.vector("task.centre", centre, 3, unit="m")
        return DesignTask(
            cpm,
            payload,
            (rb[0], rb[1], rb[2]),
            (float(plo), float(phi_hi)),
            samples,  # type: ignore[arg-type]
            cond,
            length,
            height,
            (float(c[0]), float(c[1]), float(c[2])),
        )

    def poses(self, scale: float = 1.0) -> np.ndarray:
        """The sampled poses of the box scaled by ``scale`` about its centre, ``(N, 4)``."""
        assert self.box is not None, "resolve the task first"
        nx, ny, nz, nphi = self.samples
        axes = []
        for (lo, hi), n in zip(self.box, (nx, ny, nz), strict=True):
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * scale
            axes.append(np.linspace(mid - half, mid + half, n))
        axes.append(np.linspace(self.phi[0], self.phi[1], nphi))
        grid = np.meshgrid(*axes, indexing="ij")
        return np.stack([g.ravel() for g in grid], axis=1)

    @property
    def volume(self) -> float:
        """Volume of the box [m^3]."""
        assert self.box is not None, "resolve the task first"
        return float(math.prod(hi - lo for lo, hi in self.box))

    def cycle(self) -> Any:
        """The test cycle, fixed in space at :attr:`centre`."""
        from .trajectory import pick_and_place_cycle

        assert self.centre is not None, "resolve the task first"
        return pick_and_place_cycle(
            cpm=self.cpm,
            length=self.length,
            height=self.height,
            centre=(*self.centre, 0.5 * (self.phi[0] + self.phi[1])),
        )


# ---- kinematic checks ----------------------------------------------------------------------


def _usable(robot: Any, poses: np.ndarray, condition_max: float) -> np.ndarray:
    """Per pose: usable (the one place that decides it for a design).

    The core's one check, :meth:`Robot.usable`: reachable, ``phi`` within the platform's
    travel, both singularity measures above the robot's thresholds, condition number of
    ``diag(1,1,1,L) J`` at most ``condition_max``, joints within their limits, arms at least
    ``limits.arm_clearance`` apart; no joint-jump check (the poses are a grid, not a path)."""
    return np.asarray(
        robot.usable(poses, condition=condition_max, max_jump=math.inf).usable, dtype=bool
    )


def usable_fraction(robot: Any, task: DesignTask, scale: float = 1.0) -> float:
    """Share of the task box's sampled poses (scaled by ``scale``) that are usable [-]."""
    return float(np.mean(_usable(robot, task.poses(scale), task.condition_max)))


def workspace_scale(robot: Any, task: DesignTask, s_max: float = 3.0, iterations: int = 8) -> float:
    """Largest ``s`` in ``[1, s_max]`` such that the task box scaled by ``s`` about its centre
    is usable at every sample (bisection; 0 if the box itself is not)."""
    if usable_fraction(robot, task) < 1.0:
        return 0.0
    if usable_fraction(robot, task, s_max) == 1.0:
        return s_max
    lo, hi = 1.0, s_max
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if usable_fraction(robot, task, mid) == 1.0:
            lo = mid
        else:
            hi = mid
    return lo


# ---- results -------------------------------------------------------------------------------


def pareto_front(torque: np.ndarray, volume: np.ndarray) -> np.ndarray:
    """Indices of the designs no other design beats in both (lower ``torque``, larger
    ``volume``), sorted by volume."""
    t = np.asarray(torque, dtype=np.float64).reshape(-1)
    v = np.asarray(volume, dtype=np.float64).reshape(-1)
    idx_arr = nondominated(np.column_stack([t, -v]))
    return idx_arr[np.argsort(v[idx_arr], kind="stable")]


@dataclass
class DesignResult:
    """Result of :func:`optimize_design`.

    Attributes:
        robot: the chosen design (the best objective among the feasible ones), or ``None`` if
            no design was feasible (``success`` False).
        values: its design variables [m, m/rev].
        objective: the objective's name; ``fun`` its value there (N m, or -cpm for
            ``max_rate``).
        designs: ``pandas.DataFrame`` of every evaluated design: the variables, ``feasible``,
            ``usable_fraction``, ``status`` (sweep status, or why not simulated),
            ``max_peak_tau_Nm``, ``max_rms_tau_Nm``, ``cpm_time_optimal`` (``max_rate``
            only), ``workspace_scale``, ``workspace_volume_m3``, ``objective``, ``pareto``.
        front: the rows of ``designs`` on the Pareto front (peak torque vs workspace volume).
        base: the same evaluation of the base robot's own dimensions (for comparison).
        task: the resolved task; bounds: the bounds used; nsim (simulations of the search),
        wall_time [s], nit, message.
    """

    robot: Any
    values: dict[str, float]
    objective: str
    fun: float
    designs: Any
    task: DesignTask
    bounds: dict[str, tuple[float, float]]
    success: bool
    message: str
    nit: int = 0
    nsim: int = 0
    wall_time: float = 0.0
    base: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def objective_text(self) -> str:
        """The objective's value with its unit (``max_rate``: the rate, positive, in cpm)."""
        if self.objective == "max_rate":
            return f"{-self.fun:.4g} cycles/min (time-optimal)"
        return f"{self.fun:.4g} N m"

    @property
    def front(self) -> Any:
        """The Pareto-optimal designs, by workspace volume."""
        d = self.designs[self.designs["pareto"]]
        return d.sort_values("workspace_volume_m3", kind="stable")

    def plot_front(self) -> Any:
        """Peak joint torque [N m] against workspace volume [L] of the feasible designs, the
        front drawn through, the chosen design marked. Returns a matplotlib ``Figure``."""
        from matplotlib.figure import Figure

        d = self.designs
        feas = d[d["feasible"] & (d["status"] == "ok")]
        fig = Figure(figsize=(7.0, 4.6), layout="constrained")
        ax = fig.subplots()

        def mark(rows: Any, fmt: str, **style: Any) -> None:
            """Designs at (workspace volume [L], peak torque [N m])."""
            ax.plot(1e3 * rows["workspace_volume_m3"], rows["max_peak_tau_Nm"], fmt, **style)

        mark(feas, "o", ms=3.5, color="0.65", label="feasible designs")
        mark(self.front, "o-", color="tab:blue", ms=5, label="Pareto front")
        if self.robot is not None:
            chosen = f"chosen ({self.objective.replace('_', ' ')})"
            mark(d.loc[d["chosen"]].iloc[0], "*", color="tab:red", ms=14, label=chosen)
        b = self.base
        if b.get("feasible") and b.get("status") == "ok":
            mark(b, "D", color="k", ms=7, label="base robot")
        ax.axvline(1e3 * self.task.volume, color="0.4", ls="--", lw=0.8, label="task box")
        ax.set_xlabel("usable workspace: largest similar box about the task's centre [L]")
        ax.set_ylabel("peak joint torque over the cycle [N m]")
        ax.set_title(
            f"Design front: {self.task.cpm:g} cpm, {self.task.payload:g} kg payload",
            fontsize=11,
        )
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        return fig

    def summary(self) -> str:
        """The chosen design and the front as text (mm, m/rev, N m, L)."""
        lines = [f"{self.message} ({self.nsim} simulations, {self.wall_time:.1f} s)"]
        if self.robot is not None:
            for k, v in self.values.items():
                unit = DESIGN_VARIABLES[k][0]
                shown = f"{v * 1e3:.1f} mm" if unit == "m" else f"{v * 1e3:.1f} mm/rev"
                lines.append(f"  {k:<16} {shown}")
            lines.append(f"  {self.objective}: {self.objective_text}")
        b = self.base
        if b:
            if b.get("feasible") and b.get("status") == "ok":
                lines.append(
                    f"  base robot: peak |tau| {b['max_peak_tau_Nm']:.2f} N m, usable workspace "
                    f"{1e3 * b['workspace_volume_m3']:.1f} L"
                )
            else:
                lines.append(f"  base robot: infeasible for the task ({b.get('status')})")
        return "\n".join(lines)


# ---- the search ----------------------------------------------------------------------------


#: Largest high bound of a design variable [m or m/rev]: far beyond any robot, short of the
#: range where scaled masses and inertias overflow.
MAX_DIMENSION = 100.0


def _check_bounds(
    robot: Any, bounds: Mapping[str, Sequence[float]] | None
) -> dict[str, tuple[float, float]]:
    base = _base_values(robot)
    b = {k: (f[0] * base[k], f[1] * base[k]) for k, (_, _, f) in DESIGN_VARIABLES.items()}
    if bounds is not None and not isinstance(bounds, Mapping):
        raise ParameterError(
            f"bounds = {_checks.show(bounds)} must be a dict {{variable: (low, high)}} "
            f"(variables: {', '.join(DESIGN_VARIABLES)})",
            key="bounds",
        )
    for k, v in (bounds or {}).items():
        if k not in DESIGN_VARIABLES:
            raise ParameterError(
                f"bounds: unknown design variable `{k}` (known: {', '.join(DESIGN_VARIABLES)})",
                key=f"bounds.{k}",
            )
        lo, hi = _checks.vector(f"bounds.{k}", v, 2, unit=DESIGN_VARIABLES[k][0])
        if not 0.0 < lo <= hi:
            raise ParameterError(
                f"bounds.{k} = ({lo}, {hi}) {DESIGN_VARIABLES[k][0]}: need 0 < low <= high",
                key=f"bounds.{k}",
                value=(lo, hi),
            )
        if hi > MAX_DIMENSION:
            raise ParameterError(
                f"bounds.{k} = ({lo:g}, {hi:g}) {DESIGN_VARIABLES[k][0]}: the high bound is "
                f"not a robot's size (at most {MAX_DIMENSION:g} {DESIGN_VARIABLES[k][0]})",
                key=f"bounds.{k}",
                value=(lo, hi),
            )
        b[k] = (float(lo), float(hi))
    return b


def _unwrapped(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` (scipy's differential evolution), re-raising a schoenflies error of the
    objective as itself: scipy wraps what the vectorised objective raises in a
    ``RuntimeError`` ("the map-like callable must be ...") with the real error as the cause."""

    def call(*args: Any, **kw: Any) -> Any:
        try:
            return fn(*args, **kw)
        except RuntimeError as e:
            cause = e.__cause__ or e.__context__
            if isinstance(cause, SchoenfliesError):
                raise cause from None
            raise

    return call


def optimize_design(
    task: DesignTask | None = None,
    *,
    robot: Any = None,
    bounds: Mapping[str, Sequence[float]] | None = None,
    objective: str = "peak_torque",
    controller: Controller | None = None,
    client: Any = None,
    scale_masses: bool = True,
    seed: int | None = 0,
    maxiter: int = 15,
    popsize: int = 8,
    tol: float = 1e-3,
    progress: Callable[[int, int], None] | None = None,
    **simulate_kwargs: Any,
) -> DesignResult:
    """Dimensional synthesis: the design (module docstring, ``docs/design.md``) that minimises
    ``objective`` for ``task`` within ``bounds``.

    Args:
        task: the :class:`DesignTask` (default: the paper's cycle at 120 cpm, 1 kg, a
            320 x 160 x 100 mm box, phi +-90 deg, about the base robot's home).
        robot: the base robot (default the prototype): masses, joint layout, limits and
            thresholds of every design; its values are the centre of the default bounds.
        bounds: ``{variable: (low, high)}`` [m, m/rev] for any of :data:`DESIGN_VARIABLES`;
            default factors of the base robot's values; ``low == high`` fixes a variable.
        objective: ``"peak_torque"`` (largest peak |tau| over joints and the cycle [N m]),
            ``"rms_torque"`` (largest RMS [N m]) or ``"max_rate"`` (maximise
            :func:`~schoenflies.max_rate`'s time-optimal rate at the task's payload [cpm];
            not a closed-loop simulation, so not through :func:`~schoenflies.sweep`: each
            generation's rates run as Dask tasks with a ``client``, else on a local thread
            pool of its own, one thread per core).
        controller: the closed loop's controller (default :class:`ComputedTorque`, the
            paper's gains).
        client: ``None`` (local threads), a ``dask.distributed.Client`` or a scheduler address:
            every generation's simulations run as one :func:`~schoenflies.sweep` there.
        scale_masses: scale arm and link masses with their lengths (see
            :func:`design_changes`).
        seed, maxiter, popsize, tol: of scipy's differential evolution (``popsize`` per
            free variable).
        progress: ``progress(generation, maxiter)`` after each generation.
        simulate_kwargs: options of every simulation (``plant``, ``control_rate``, ...).

    Returns:
        :class:`DesignResult` (``success`` False, ``robot`` None if no design was feasible).

    Raises:
        ParameterError: a bad task, bound, objective or option (named).
    """
    from scipy.optimize import differential_evolution

    from .robot import Robot
    from .sweep import _pandas, sweep

    if objective not in OBJECTIVES:
        raise ParameterError(
            f"objective = {objective!r}: expected one of {', '.join(OBJECTIVES)}",
            key="objective",
        )
    pd = _pandas("optimize_design (the design command)")
    if robot is not None and not isinstance(robot, Robot):
        raise ParameterError(
            f"robot = {_checks.show(robot)} must be a schoenflies.Robot or None", key="robot"
        )
    if task is not None and not isinstance(task, DesignTask):
        raise ParameterError(
            f"task = {_checks.show(task)} must be a DesignTask or None", key="task"
        )
    if controller is not None and not isinstance(controller, Controller):
        raise ParameterError(
            f"controller = {_checks.show(controller)} must be a schoenflies.Controller or None",
            key="controller",
        )
    if progress is not None and not callable(progress):
        raise ParameterError(
            f"progress = {_checks.show(progress)} must be a function (generation, maxiter)",
            key="progress",
        )
    if seed is not None:
        seed = _checks.seed("seed", seed)
    base = Robot.prototype() if robot is None else robot
    if objective not in OBJECTIVES:
        raise ParameterError(
            f"objective = {objective!r}: expected one of {', '.join(OBJECTIVES)}",
            key="objective",
        )
    task = (task or DesignTask()).resolved(base)
    b = _check_bounds(base, bounds)
    maxiter = _checks.integer("maxiter", maxiter, 1)
    popsize = _checks.integer("popsize", popsize, 2)
    tol = _checks.real("tol", tol, positive=True)
    scale_masses = _checks.boolean("scale_masses", scale_masses)
    ctrl = ComputedTorque() if controller is None else controller
    loaded = base.replace({"inertia.payload": task.payload})
    cycle = task.cycle()
    free = [k for k in DESIGN_VARIABLES if b[k][1] > b[k][0]]
    fixed = {k: b[k][0] for k in DESIGN_VARIABLES if b[k][1] == b[k][0]}
    rows: list[dict[str, Any]] = []
    nsim = [0]
    generation = [0]
    t0 = time.perf_counter()

    def values_of(x: np.ndarray) -> dict[str, float]:
        v = dict(fixed)
        v.update({k: float(xi) for k, xi in zip(free, x, strict=True)})
        return {k: v[k] for k in DESIGN_VARIABLES}

    def evaluate(xs: np.ndarray) -> np.ndarray:
        """One generation: columns of ``xs`` are designs -> objective values."""
        out, gen_rows = evaluate_designs([values_of(xs[:, j]) for j in range(xs.shape[1])])
        for row in gen_rows:
            row["generation"] = generation[0]
        rows.extend(gen_rows)
        return out

    def evaluate_designs(designs: list[dict[str, float]]) -> tuple[np.ndarray, list[dict]]:
        out = np.empty(len(designs))
        batch: list[tuple[int, dict[str, Any], Any]] = []
        gen_rows = []
        for j, v in enumerate(designs):
            row: dict[str, Any] = {**v, "feasible": False, "usable_fraction": 0.0}
            row.update(
                status="",
                max_peak_tau_Nm=math.nan,
                max_rms_tau_Nm=math.nan,
                cpm_time_optimal=math.nan,
                workspace_scale=0.0,
                workspace_volume_m3=0.0,
            )
            try:
                changes = design_changes(loaded, v, scale_masses)
                r = loaded.replace(changes)
            except SchoenfliesError as e:
                row["status"] = f"does not assemble: {e}"
                out[j] = INFEASIBLE_PENALTY * 2.0
                gen_rows.append(row)
                continue
            frac = usable_fraction(r, task)
            row["usable_fraction"] = frac
            if frac < 1.0:
                row["status"] = "workspace box not usable"
                out[j] = INFEASIBLE_PENALTY * (2.0 - frac)
            else:
                row["feasible"] = True
                s = workspace_scale(r, task)
                row["workspace_scale"] = s
                row["workspace_volume_m3"] = s**3 * task.volume
                batch.append((j, changes, r))
            gen_rows.append(row)
        if batch:
            spec = [{k: [val] for k, val in changes.items()} for _, changes, _ in batch]
            res = sweep(loaded, cycle, spec, client, controller=ctrl, **simulate_kwargs).table
            nsim[0] += len(batch)
            rates = (
                _max_rates([r for _, _, r in batch], task, client)
                if objective == "max_rate"
                else None
            )
            for n, (j, _, _) in enumerate(batch):
                row = gen_rows[j]
                status = str(res["status"].iloc[n])
                row["status"] = status if status == "ok" else f"{status}: {res['error'].iloc[n]}"
                row["max_peak_tau_Nm"] = float(res["max_peak_tau_Nm"].iloc[n])
                row["max_rms_tau_Nm"] = float(res["max_rms_tau_Nm"].iloc[n])
                if status != "ok":
                    row["feasible"] = False
                    out[j] = INFEASIBLE_PENALTY
                    continue
                if objective == "peak_torque":
                    out[j] = row["max_peak_tau_Nm"]
                elif objective == "rms_torque":
                    out[j] = row["max_rms_tau_Nm"]
                else:
                    assert rates is not None
                    row["cpm_time_optimal"] = rates[n]
                    if math.isfinite(rates[n]):
                        out[j] = -rates[n]
                    else:
                        row["feasible"] = False
                        row["status"] = "max_rate found no feasible timing"
                        out[j] = INFEASIBLE_PENALTY
        for j, row in enumerate(gen_rows):
            row["objective"] = float(out[j])
        return out, gen_rows

    def callback(intermediate_result: Any = None) -> None:
        generation[0] += 1
        if progress is not None:
            progress(min(generation[0], maxiter), maxiter)

    own_client = isinstance(client, str)
    if own_client:
        from .sweep import connect

        client = connect(client)
    try:
        if free:
            de = _unwrapped(differential_evolution)(
                evaluate,
                bounds=[b[k] for k in free],
                seed=seed,
                maxiter=maxiter,
                popsize=popsize,
                tol=tol,
                polish=False,
                init="sobol",
                vectorized=True,
                updating="deferred",
                callback=callback,
            )
            nit, message = int(de.nit), str(de.message)
        else:
            evaluate(np.zeros((0, 1)))
            nit, message = 0, "all design variables fixed by their bounds"
        # The base robot's own dimensions, for comparison (plotted; not a candidate unless
        # the search evaluated them too).
        n_search = nsim[0]
        base_row = evaluate_designs([_base_values(base)])[1][0]
    finally:
        if own_client:
            client.close()
    wall = time.perf_counter() - t0

    designs = pd.DataFrame(rows)
    ok = designs["feasible"] & (designs["status"] == "ok")
    designs["pareto"] = False
    if ok.any():
        sub = designs[ok]
        front = pareto_front(
            sub["max_peak_tau_Nm"].to_numpy(), sub["workspace_volume_m3"].to_numpy()
        )
        designs.loc[sub.index[front], "pareto"] = True
    designs["chosen"] = False
    if ok.any():
        k = designs[ok]["objective"].idxmin()
        designs.loc[k, "chosen"] = True
        values = {v: float(designs.loc[k, v]) for v in DESIGN_VARIABLES}
        best = design_robot(loaded, values, scale_masses)
        fun = float(designs.loc[k, "objective"])
        success = True
        message = f"best of {int(ok.sum())} feasible designs (search: {message})"
    else:
        best, values, fun, success = None, {}, math.inf, False
        message = (
            f"no design within the bounds makes the task box usable and runs the cycle "
            f"({len(designs)} designs tried): widen the bounds or shrink the box"
        )
    return DesignResult(
        robot=best,
        values=values,
        objective=objective,
        fun=fun,
        designs=designs,
        task=task,
        bounds=b,
        success=success,
        message=message,
        nit=nit,
        nsim=n_search,
        wall_time=wall,
        base=base_row,
        meta={"scale_masses": scale_masses, "controller": repr(ctrl), "seed": seed},
    )


def _max_rate_of(robot: Any, payload: float, centre: Sequence[float]) -> float:
    from .maxrate import max_rate

    try:
        return float(
            max_rate(
                robot, payload=payload, verify_closed_loop=False, centre=(*centre, 0.0)
            ).cpm_time_optimal
        )
    except SchoenfliesError:
        return math.nan


def _max_rates(robots: list[Any], task: DesignTask, client: Any) -> list[float]:
    """:func:`max_rate` of each robot, on the Dask workers or local threads."""
    assert task.centre is not None
    if client is not None:
        c = client
        futures = c.map(_max_rate_of, robots, payload=task.payload, centre=task.centre, pure=True)
        return [float(x) for x in c.gather(futures)]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
        return list(pool.map(lambda r: _max_rate_of(r, task.payload, task.centre), robots))


def write_design(result: DesignResult, out: str | os.PathLike[str]) -> list[Path]:
    """Write ``best_robot.toml`` (loads back with :meth:`Robot.from_toml`), ``designs.parquet``,
    ``front.csv`` and ``front.png`` into ``out`` (never through a symbolic link:
    :class:`ParameterError` naming it); returns the paths."""
    return _write_design(result, _files.OutputDir(out)).written


def _write_design(result: DesignResult, d: _files.OutputDir) -> _files.OutputDir:
    """:func:`write_design` into ``d`` (which records what it replaced)."""
    d.preflight(DESIGN_FILES)
    if result.robot is not None:
        t = result.task
        header = (
            f"Design of schoenflies.optimize_design: {result.objective} = "
            f"{result.objective_text} for "
            f"the test cycle at {t.cpm:g} cpm with {t.payload:g} kg, workspace box "
            + " x ".join(f"[{lo * 1e3:.0f}, {hi * 1e3:.0f}]" for lo, hi in t.box or ())
            + " mm"
        )
        d.text("best_robot.toml", dump_toml(result.robot.params, header=header))
    try:
        import pyarrow  # noqa: F401
    except ImportError:  # pragma: no cover - pyarrow is in the same extra as pandas
        pass
    else:
        d.file("designs.parquet", lambda f: result.designs.to_parquet(f, index=False))
    d.text("front.csv", result.front.to_csv(index=False))
    fig = result.plot_front()
    d.figure("front.png", fig, dpi=130)
    return d


#: The files :func:`write_design` writes.
DESIGN_FILES = ["best_robot.toml", "designs.parquet", "front.csv", "front.png"]


_TASK_KEYS = tuple(f for f in DesignTask.__dataclass_fields__)


def load_task(path: str | os.PathLike[str]) -> tuple[DesignTask, dict[str, tuple[float, float]]]:
    """Read a design task TOML file: ``[task]`` (the fields of :class:`DesignTask`, SI) and
    ``[bounds]`` (``variable = [low, high]`` in m or m/rev). Returns ``(task, bounds)``;
    unknown sections and keys raise :class:`ParameterError` naming them."""
    p = Path(path)
    doc = _files.read_toml(p, "design task")
    for name in doc:
        if name not in ("task", "bounds"):
            raise ParameterError(f"{p}: unknown section `{name}` (known: task, bounds)", key=name)
    t = doc.get("task", {})
    for k in t:
        if k not in _TASK_KEYS:
            raise ParameterError(
                f"{p}: unknown key `task.{k}` (known: {', '.join(_TASK_KEYS)})", key=f"task.{k}"
            )
    kw = {
        k: tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v
        for k, v in t.items()
    }
    bounds = doc.get("bounds", {})
    for k in bounds:
        if k not in DESIGN_VARIABLES:
            raise ParameterError(
                f"{p}: unknown design variable `bounds.{k}` (known: {', '.join(DESIGN_VARIABLES)})",
                key=f"bounds.{k}",
            )
    return DesignTask(**kw), dict(bounds)
