"""Controller gain optimisation (the paper's Eq. 26).

``minimise  f = integral_0^T |e(t)|_2 dt   over  0 < k_p, k_D <= 1000,  0 < lambda <= 10``

with ``e = theta - theta_d`` from a closed-loop simulation of the computed-torque controller
(Eq. 24-25) on the plant: over one cycle from rest as the paper did (``cycles=1``), or over
the last of ``cycles`` back-to-back cycles (the periodic steady state). The default search
is scipy's differential evolution (seeded, bounded, global) with a local L-BFGS-B polish.
Each generation of the search is one :func:`schoenflies.simulate_batch` (one native call over
all cores without the GIL), and so is each value-and-gradient of the polish (the point and its
forward-difference neighbours); a named metric objective is read from the batch's table
(computed natively over the last cycle) without building the full results.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import OptimizeResult

from . import _checks
from .batch import simulate_batch
from .errors import ParameterError, SchoenfliesError, SimulationDivergedError

if TYPE_CHECKING:
    from .robot import Robot
    from .trajectory import CartesianTrajectory

__all__ = ["DEFAULT_BOUNDS", "OBJECTIVES", "GainOptimizationResult", "optimize_gains"]

#: The paper's bounds (Eq. 26), with the open lower ends closed at a small positive value.
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    "kp": (1.0, 1000.0),
    "kd": (1.0, 1000.0),
    "lam": (1e-3, 10.0),
}
_NAMES = ("kp", "kd", "lam")

#: Penalty base for a diverged simulation (much larger than any finite objective value of a
#: simulation that stays on track; grows the earlier it diverges).
DIVERGED_PENALTY = 1e3


def _iae(res: Any, robot: Robot) -> float:
    """Eq. 26: integral of |e(t)|_2 dt [rad s]."""
    return float(res.metrics["iae_rad_s"])


def _ise(res: Any, robot: Robot) -> float:
    """Integral of |e(t)|_2^2 dt [rad^2 s]."""
    return float(res.metrics["ise_rad2_s"])


def _itae(res: Any, robot: Robot) -> float:
    """Integral of t |e(t)|_2 dt [rad s^2]."""
    return float(res.metrics["itae_rad_s2"])


def _max_pose_error(res: Any, robot: Robot) -> float:
    """Largest platform pose error [m]: ``max(|dx|, |dy|, |dz|, L |dphi|)`` with ``L`` the
    robot's ``singularity.characteristic_length``."""
    pe = np.asarray(res.pose_error)
    length = float(robot.params["singularity.characteristic_length"])
    return float(max(np.max(np.abs(pe[:, :3])), length * np.max(np.abs(pe[:, 3]))))


#: The table column of each named objective that is a metric (read without the full results).
_COLUMNS = {"iae": "iae_rad_s", "ise": "ise_rad2_s", "itae": "itae_rad_s2"}

#: Relative forward-difference step of the polish's gradient (scipy's 2-point default).
_STEP = float(np.finfo(np.float64).eps) ** 0.5

#: Named objectives: ``f(result, robot) -> float``.
OBJECTIVES: dict[str, Callable[[Any, Any], float]] = {
    "iae": _iae,
    "ise": _ise,
    "itae": _itae,
    "max_pose_error": _max_pose_error,
}


class GainOptimizationResult(OptimizeResult):
    """Result of :func:`optimize_gains` (a :class:`scipy.optimize.OptimizeResult`).

    Keys: ``x`` (best ``kp, kd, lam`` in that order), ``kp``, ``kd``, ``lam``, ``fun`` (the
    objective there), ``objective`` (its name), ``nsim`` (simulations run), ``ndiverged``
    (of which diverged), ``wall_time`` [s], ``history`` (``(nsim, 4)``: ``kp, kd, lam, f`` of
    every simulation in order), ``success``, ``message``, ``nit``, ``bounds``, ``cycles``
    (the objective is that of the last of them), ``controller`` (the best controller, ready
    for :func:`schoenflies.simulate`), ``on_bound`` (see :meth:`on_bound`).
    """

    def on_bound(self, rel: float = 5e-3) -> dict[str, str]:
        """The free gains whose optimum lies on a bound, to ``rel`` of the bound's value (and
        of the box's width): name -> ``"lower"`` or ``"upper"`` (the box, not a stationary
        point of the objective, stopped them)."""
        out = {}
        for name in _NAMES:
            lo, hi = self["bounds"][name]
            v = float(self[name])
            if hi > lo:
                for side, bound in (("upper", hi), ("lower", lo)):
                    tol = rel * min(hi - lo, max(abs(bound), 1e-12))
                    if abs(v - bound) <= tol:
                        out[name] = side
        return out


def _check_bounds(
    bounds: Mapping[str, tuple[float, float]] | None,
) -> dict[str, tuple[float, float]]:
    b = dict(DEFAULT_BOUNDS)
    if bounds is not None:
        if not isinstance(bounds, Mapping):
            raise ParameterError(
                f"bounds = {_checks.show(bounds)}: expected a dict such as {{'kp': (1, 1000)}}",
                key="bounds",
            )
        for k, v in bounds.items():
            if k not in DEFAULT_BOUNDS:
                raise ParameterError(
                    f"bounds: unknown gain {_checks.show(k)} (known: kp, kd, lam)",
                    key=f"bounds.{k}",
                )
            pair = isinstance(v, Sequence | np.ndarray) and not isinstance(v, str | bytes)
            if not pair or len(v) != 2:
                raise ParameterError(
                    f"bounds[{k!r}] = {_checks.show(v)}: expected (low, high)", key=f"bounds.{k}"
                )
            b[k] = (
                _checks.real(f"bounds.{k}[0]", v[0], allow_inf=True),
                _checks.real(f"bounds.{k}[1]", v[1], allow_inf=True),
            )
    for k, (lo, hi) in b.items():
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi):
            raise ParameterError(
                f"bounds[{k!r}] = ({lo}, {hi}): need finite 0 <= low <= high",
                key=f"bounds.{k}",
                value=(lo, hi),
            )
        if k != "lam" and hi <= 0.0:
            raise ParameterError(f"bounds[{k!r}]: the upper gain must be positive", key=k)
    return b


def optimize_gains(
    robot: Robot,
    trajectory: CartesianTrajectory,
    *,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    objective: str | Callable[[Any], float] = "iae",
    controller: Any = None,
    seed: int | None = 0,
    maxiter: int = 25,
    popsize: int = 8,
    tol: float = 1e-3,
    polish: bool = True,
    workers: int | None = None,
    callback: Callable[[int, float], None] | None = None,
    cycles: int = 1,
    **simulate_kwargs: Any,
) -> GainOptimizationResult:
    """Optimise ``kp, kd, lam`` of a computed-torque controller on ``trajectory``.

    ``controller``: the template :class:`~schoenflies.ComputedTorque` whose gains are varied
    (default: the paper's, lumped model). ``objective``: ``"iae"`` (Eq. 26), ``"ise"``,
    ``"itae"``, ``"max_pose_error"`` or a callable of a
    :class:`~schoenflies.simulation.SimulationResult`. A bound with ``low == high`` fixes
    that gain. ``workers``: threads of the batches (default: all cores).
    ``callback(nsim, best_f)`` is called after every generation (progress bars).
    ``cycles``: run the trajectory ``cycles`` times back to back and evaluate the objective
    on the **last** cycle only (the periodic steady state the robot runs in; ``1``, the
    default, is Eq. 26 as the paper wrote it: one cycle from rest). Other keywords go to
    :func:`schoenflies.simulate` (``plant``, ``drive`` (default the robot's ``[drive]``;
    ``"ideal"`` for the paper's exact sensing), ``control_rate``, ...; the built-in plants and
    controllers only: the runs are batches). Diverging simulations are penalised, not raised.
    """
    from .control import ComputedTorque, PIDComputedTorque

    b = _check_bounds(bounds)
    if isinstance(objective, str):
        if objective not in OBJECTIVES:
            raise ParameterError(
                f"objective = {objective!r}: expected one of {sorted(OBJECTIVES)} or a callable",
                key="objective",
            )
        named = OBJECTIVES[objective]
        obj_name = objective

        def obj(res: Any) -> float:
            return named(res, robot)

    elif callable(objective):
        obj_name, obj = getattr(objective, "__name__", "custom"), objective
    else:
        raise ParameterError("objective must be a name or a callable", key="objective")
    maxiter = _checks.integer("maxiter", maxiter, 1)
    popsize = _checks.integer("popsize", popsize, 2)
    tol = _checks.real("tol", tol, positive=True)
    if seed is not None:
        seed = _checks.seed("seed", seed)
    polish = _checks.boolean("polish", polish)
    template = controller if controller is not None else ComputedTorque()
    if not isinstance(template, ComputedTorque | PIDComputedTorque):
        raise ParameterError(
            f"controller = {template!r}: the gains kp, kd, lam of Eq. 26 belong to a "
            "ComputedTorque (or PIDComputedTorque) controller",
            key="controller",
        )
    n_workers = _checks.integer("workers", workers, 1) if workers is not None else None

    free = [k for k in _NAMES if b[k][1] > b[k][0]]
    fixed = {k: b[k][0] for k in _NAMES if b[k][1] == b[k][0]}
    history: list[tuple[float, float, float, float]] = []
    n_diverged = 0
    cycles = _checks.integer("cycles", cycles, 1)
    simulate_kwargs["cycles"] = cycles
    duration = float(trajectory.t[-1] - trajectory.t[0]) * cycles
    # A named metric is read from the batch's table (computed natively over the last cycle);
    # other objectives need the full results.
    column = _COLUMNS.get(obj_name) if isinstance(objective, str) else None

    def gains_of(x: np.ndarray) -> dict[str, float]:
        g = dict(fixed)
        g.update({k: float(v) for k, v in zip(free, x, strict=True)})
        return g

    def evaluate(xs: np.ndarray) -> np.ndarray:
        """The objective at every row of ``xs`` (S, len(free)): one simulate_batch."""
        nonlocal n_diverged
        gains = [gains_of(x) for x in xs]
        batch = simulate_batch(
            robot,
            trajectory,
            controllers=[replace(template, **g) for g in gains],
            threads=n_workers,
            keep_results=column is None,
            on_error="record",
            metrics_cycle=-1,
            **simulate_kwargs,
        )
        vals = np.empty(len(gains))
        for i, g in enumerate(gains):
            err = batch.errors.get(i)
            if err is not None and not isinstance(err, SimulationDivergedError):
                raise err
            val = math.nan
            if err is None:
                val = (
                    float(batch.rows[i][column])
                    if column is not None
                    else float(obj(batch.results[i].cycle(-1)))  # type: ignore[index]
                )
            if err is not None or not np.isfinite(val):
                # Earlier divergence -> larger penalty, so the search is pushed back to
                # stability.
                t_div = err.time if err is not None and err.time is not None else duration
                val = DIVERGED_PENALTY * (2.0 - min(t_div / max(duration, 1e-12), 1.0))
                n_diverged += 1
            vals[i] = val
            history.append((g["kp"], g["kd"], g["lam"], val))
        return vals

    def value_and_gradient(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> Any:
        """The objective and its forward-difference gradient at ``x`` in one batch of
        ``len(x) + 1`` runs (the steps of scipy's 2-point rule, reversed at an upper bound)."""
        h = _STEP * np.maximum(1.0, np.abs(x))
        h = np.where(x + h > hi, -h, h)
        pts = np.vstack([x, x + np.diag(h)])
        v = evaluate(pts)
        return float(v[0]), (v[1:] - v[0]) / h

    t0 = time.perf_counter()
    if not free:
        val = float(evaluate(np.zeros((1, 0)))[0])
        best = gains_of(np.zeros(0))
        res = GainOptimizationResult(
            x=np.array([best[k] for k in _NAMES]),
            fun=val,
            nit=0,
            success=True,
            message="all gains fixed by their bounds",
        )
    else:
        from scipy.optimize import differential_evolution, minimize

        best_f = [np.inf]

        def de_callback(intermediate_result: OptimizeResult) -> None:
            best_f[0] = float(intermediate_result.fun)
            if callback is not None:
                callback(len(history), best_f[0])

        def polish_fn(_f: Any, x0: np.ndarray, bounds: Any, **_: Any) -> OptimizeResult:
            lo, hi = np.asarray(bounds.lb, float), np.asarray(bounds.ub, float)
            return minimize(
                value_and_gradient,
                x0,
                args=(lo, hi),
                jac=True,
                method="L-BFGS-B",
                bounds=list(zip(lo, hi, strict=True)),
            )

        try:
            de = differential_evolution(
                lambda xt: evaluate(np.atleast_2d(xt.T)),
                bounds=[b[k] for k in free],
                seed=seed,
                maxiter=maxiter,
                popsize=popsize,
                tol=tol,
                polish=polish_fn if polish else False,
                init="sobol",
                updating="deferred",
                vectorized=True,
                callback=de_callback,
            )
        except RuntimeError as e:
            # scipy wraps a ValueError of the objective (our ParameterError for a bad simulate
            # option) in its own message about map-like callables: report the user's error.
            if isinstance(e.__cause__, SchoenfliesError):
                raise e.__cause__ from None
            raise
        best = gains_of(de.x)
        res = GainOptimizationResult(
            x=np.array([best[k] for k in _NAMES]),
            fun=float(de.fun),
            nit=int(de.nit),
            success=bool(de.success),
            message=str(de.message),
        )
    wall = time.perf_counter() - t0
    res.update(
        kp=best["kp"],
        kd=best["kd"],
        lam=best["lam"],
        objective=obj_name,
        nsim=len(history),
        cycles=cycles,
        ndiverged=n_diverged,
        wall_time=wall,
        history=np.array(history, dtype=np.float64).reshape(-1, 4),
        bounds=b,
        controller=replace(template, **best),
    )
    return res
