"""Many closed-loop simulations in one native call, spread over threads (``docs/simulation.md``).

:func:`simulate_batch` checks and converts every run exactly as :func:`schoenflies.simulate`
does, samples each distinct reference grid once, and hands the whole batch to the core, which
runs it on a rayon pool without the GIL (the joint reference computed once per shared
reference, period and geometry; no allocation per step). Each run's log is bit for bit what
``simulate`` returns for the same inputs.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from . import _checks, _core
from ._drive import OPTION_LEAF
from .control import ComputedTorque, Controller
from .errors import MissingDependencyError, ParameterError, SchoenfliesError
from .payload import PayloadSchedule
from .simulation import SimulationResult, _prepare, _result, metrics_from_core, simulate_defaults

__all__ = ["BatchResult", "simulate_batch"]

#: Largest total of kept logs of one batch [bytes] (10 arrays of (samples, 4) float64 per run);
#: beyond it ``keep_results=True`` is refused before anything is allocated.
MAX_LOG_BYTES = 4 * 2**30

#: Per-run keys of :func:`simulate_batch`'s ``runs`` besides the options of ``simulate``.
_RUN_KEYS = ("robot", "controller")

#: Built-in plants a batch can run (a MuJoCo or Python plant needs the GIL: use simulate).
_BATCH_PLANTS = ("rigid", "lumped")


def _cores() -> int:
    """Cores this process may use (rayon's default pool size: affinity and cgroups aware)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def _describe(run: Mapping[str, Any]) -> str:
    """A short text of a run's parameters for error messages."""
    parts = []
    for k, v in run.items():
        if k == "robot":
            parts.append(f"robot={getattr(v, 'name', type(v).__name__)!r}")
        else:
            parts.append(f"{k}={v!r}")
    return ", ".join(parts)


def _in_run(e: BaseException, index: int, run: Mapping[str, Any]) -> BaseException:
    """``e`` with its message prefixed by the run index and parameters (``.run`` set)."""
    if e.args and isinstance(e.args[0], str):
        e.args = (f"run {index} ({_describe(run)}): {e.args[0]}", *e.args[1:])
    try:
        e.run = index  # type: ignore[attr-defined]
    except AttributeError:  # pragma: no cover - exceptions without a __dict__
        pass
    return e


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The outcome of :func:`simulate_batch`.

    Attributes:
        runs: per run, the parameters it was given (its entry of ``controllers``, ``robots``,
            ``runs``), in order.
        rows: per run, the table row (inputs and metrics) as a dict.
        results: per run, the full :class:`SimulationResult` (``None`` for a run that failed
            under ``on_error="record"``); ``None`` altogether with ``keep_results=False``.
        errors: run index -> the exception of each failed run (``on_error="record"``).
        wall_time_s: wall time of the native batch [s]; ``threads``: worker threads used.
    """

    runs: list[dict[str, Any]]
    rows: list[dict[str, Any]]
    results: list[SimulationResult | None] | None
    errors: dict[int, SchoenfliesError] = field(default_factory=dict)
    wall_time_s: float = 0.0
    threads: int = 0

    def __len__(self) -> int:
        return len(self.rows)

    def metric(self, name: str) -> np.ndarray:
        """One column of the table as a float array (e.g. ``"iae_rad_s"``), without pandas."""
        if not self.rows or name not in self.rows[0]:
            known = ", ".join(self.rows[0]) if self.rows else "none"
            raise ParameterError(f"metric {name!r}: not a column (columns: {known})", key=name)
        return np.array([r[name] for r in self.rows], dtype=np.float64)

    @cached_property
    def table(self) -> Any:
        """One row per run: ``run``, the inputs - ``controller``, ``law``, the gains,
        ``robot`` (with ``robots``: the index of the first identical robot in it), ``plant``,
        ``plant_payload_kg``, ``controller_payload_kg``, ``control_rate_Hz``, ``cycles``,
        ``seed`` and every other option set per run or in common - and the metrics of
        :attr:`SimulationResult.metrics` split per joint / axis with their units
        (``iae_rad_s``, ``peak_position_error_mm``, ``peak_tau_1_Nm``, ...), ``status``
        (``"ok"`` or the error class of a failed run) and ``error`` (its message). A
        ``pandas.DataFrame`` (needs pandas: ``pip install "schoenflies[batch]"``)."""
        try:
            import pandas as pd
        except ImportError as exc:
            raise MissingDependencyError(
                "BatchResult.table needs pandas: pip install 'schoenflies[batch]' (or pandas)"
            ) from exc
        return pd.DataFrame(self.rows).set_index("run", drop=False)


def _gains(c: Controller) -> dict[str, float]:
    try:
        return dict(c.gains())
    except NotImplementedError:
        return {}


#: Options with a normalised column of their own in the table.
_NORMALISED = (
    "robot",
    "controller",
    "plant",
    "plant_payload",
    "controller_payload",
    "control_rate",
    "sample_rate",
    "cycles",
    "seed",
)


def _kg(payload: Any) -> float:
    """A payload's mass [kg]: the number, or a schedule's largest (the part's) mass."""
    return payload.max_mass if isinstance(payload, PayloadSchedule) else float(payload)


def _row_inputs(
    i: int, kw: dict[str, Any], extra: Sequence[str], prep: Any, robot: Any, robot_id: int | None
) -> dict[str, Any]:
    o = prep.options
    c = o["controller"]
    row: dict[str, Any] = {
        "run": i,
        "controller": type(c).__name__,
        "law": c.law,
        "controller_model": getattr(c, "model", None),
    }
    for g in ("kp", "kd", "lam", "ki", "integral_limit"):
        row[g] = float(getattr(c, g)) if hasattr(c, g) else math.nan
    if robot_id is not None:
        row["robot"] = robot_id
    payload = float(robot.params["inertia.payload"])
    pp, cp = o["plant_payload"], o["controller_payload"]
    # A schedule: the part's mass in the kg column, the schedule itself in a column of its own.
    for key, v in (("plant_payload", pp), ("controller_payload", cp)):
        if isinstance(v, PayloadSchedule):
            row[f"{key}_schedule"] = repr(v)
    row.update(
        plant=o["plant"],
        plant_payload_kg=payload if pp is None else _kg(pp),
        controller_payload_kg=(
            float((o["controller_robot"] or robot).params["inertia.payload"])
            if cp is None
            else _kg(cp)
        ),
        control_rate_Hz=math.nan if o["control_rate"] is None else float(o["control_rate"]),
        sample_rate_Hz=float(o["sample_rate"]),
        cycles=int(o["cycles"]),
        seed=int(o["seed"]),
    )
    drive = o.get("drive", {})
    for k in extra:
        # A drive option's effective value (the drive's when the run did not give it).
        if k in OPTION_LEAF and drive:
            # Whole counts and delays are ints in the resolved drive; 0 counts: exact (None).
            v = drive[OPTION_LEAF[k]]
            if k == "encoder_counts" and v == 0:
                v = None
        elif k == "drive":
            v = o["drive_source"]
            # Runs with different drive dicts differ in these columns, not in "dict".
            for leaf, col in _DRIVE_COLUMNS.items():
                row[col] = drive.get(leaf)
        else:
            v = kw[k]
        row[k] = v if v is None or np.isscalar(v) else repr(v)
    return row


#: The resolved drive of a run that sets ``drive``: one table column per entry, unit in the name.
_DRIVE_COLUMNS = {
    "control_rate": "drive_control_rate_Hz",
    "encoder_counts": "drive_encoder_counts",
    "velocity_estimator": "drive_velocity_estimator",
    "velocity_cutoff": "drive_velocity_cutoff_Hz",
    "sensor_delay": "drive_sensor_delay_periods",
    "computation_delay": "drive_computation_delay_periods",
    "torque_noise": "drive_torque_noise_Nm",
    "angle_noise": "drive_angle_noise_rad",
}

_NAN4 = (math.nan,) * 4


def _row_metrics(m: dict[str, Any] | None) -> dict[str, Any]:
    row: dict[str, Any] = {}
    if m is None:
        row.update(
            iae_rad_s=math.nan,
            ise_rad2_s=math.nan,
            itae_rad_s2=math.nan,
            peak_position_error_mm=math.nan,
            peak_orientation_error_deg=math.nan,
        )
        axes = dict.fromkeys(("x", "y", "z"), math.nan)
        joints = {"peak_tau": _NAN4, "rms_tau": _NAN4, "peak_e": _NAN4, "sat": _NAN4}
    else:
        pe = m["peak_position_error_mm"]
        row.update(
            iae_rad_s=m["iae_rad_s"],
            ise_rad2_s=m["ise_rad2_s"],
            itae_rad_s2=m["itae_rad_s2"],
            peak_position_error_mm=float(np.max(pe)),
            peak_orientation_error_deg=m["peak_orientation_error_deg"],
        )
        axes = dict(zip(("x", "y", "z"), map(float, pe), strict=True))
        joints = {
            "peak_tau": m["peak_tau_Nm"],
            "rms_tau": m["rms_tau_Nm"],
            "peak_e": m["peak_e_rad"],
            "sat": m["saturation_counts"],
        }
    for a, v in axes.items():
        row[f"peak_position_error_{a}_mm"] = v
    for j in range(4):
        row[f"peak_tau_{j + 1}_Nm"] = float(joints["peak_tau"][j])
        row[f"rms_tau_{j + 1}_Nm"] = float(joints["rms_tau"][j])
        row[f"peak_e_{j + 1}_rad"] = float(joints["peak_e"][j])
        row[f"saturation_{j + 1}"] = float(joints["sat"][j])
    return row


def _runs(
    controllers: Sequence[Any] | None,
    robots: Sequence[Any] | None,
    runs: Sequence[Mapping[str, Any]] | None,
) -> list[dict[str, Any]]:
    """The per-run parameters: ``controllers[i]``, ``robots[i]`` and ``runs[i]`` merged."""
    given = {
        name: v
        for name, v in (("controllers", controllers), ("robots", robots), ("runs", runs))
        if v is not None
    }
    for name, v in given.items():
        if isinstance(v, str | bytes | Mapping) or not isinstance(v, Sequence):
            raise ParameterError(
                f"{name} must be a list (one entry per run), got {type(v).__name__}", key=name
            )
    lengths = {name: len(v) for name, v in given.items()}
    if not lengths:
        raise ParameterError(
            "simulate_batch: no runs (give controllers=[...], robots=[...] and/or "
            "runs=[{...}, ...])",
            key="runs",
        )
    if len(set(lengths.values())) != 1:
        raise ParameterError(
            "simulate_batch: the per-run lists must have one entry per run, got "
            + ", ".join(f"{k}: {n}" for k, n in lengths.items()),
            key=next(iter(lengths)),
        )
    n = next(iter(lengths.values()))
    if n == 0:
        raise ParameterError("simulate_batch: the batch is empty (0 runs)", key="runs")
    out: list[dict[str, Any]] = [{} for _ in range(n)]
    defaults = simulate_defaults()
    for i in range(n):
        if runs is not None:
            r = runs[i]
            if not isinstance(r, Mapping):
                raise ParameterError(
                    f"runs[{i}] = {r!r}: expected a dict of simulate options", key="runs"
                )
            for k in r:
                if k not in defaults and k not in _RUN_KEYS:
                    raise ParameterError(
                        f"runs[{i}]: {k!r} is not an option of simulate (nor robot, controller)",
                        key=str(k),
                    )
            out[i].update(r)
        if controllers is not None:
            out[i]["controller"] = controllers[i]
        if robots is not None:
            out[i]["robot"] = robots[i]
    return out


#: Options of a run that :func:`schoenflies.stability` does not take (it maps one cycle).
_NOT_FOR_STABILITY = ("robot", "controller", "cycles", "mujoco_timestep")


def _stability_columns(run: tuple[Any, Any, Any, Mapping[str, Any]] | None) -> dict[str, Any]:
    """The opt-in stability columns of one row: :func:`schoenflies.stability` of the run
    ``(plant robot, trajectory, controller, its options)`` (``None``: a failed run, NaN). A
    loop without a periodic orbit gets NaN and the message; any other error (a trajectory that
    is not closed, ...) propagates."""
    from .errors import PeriodicOrbitError
    from .stability import stability

    if run is None:
        return {
            "spectral_radius": math.nan,
            "stable": False,
            "settle_cycles": math.nan,
            "stability_error": "",
        }
    robot, trajectory, controller, kw = run
    options = {k: v for k, v in kw.items() if k not in _NOT_FOR_STABILITY}
    try:
        res = stability(robot, trajectory, controller, **options)
    except PeriodicOrbitError as e:
        return {
            "spectral_radius": math.nan,
            "stable": False,
            "settle_cycles": math.nan,
            "stability_error": str(e),
        }
    return {
        "spectral_radius": float(res.spectral_radius),
        "stable": bool(res.stable),
        "settle_cycles": res.settle_cycles(0.01),
        "stability_error": "",
    }


def simulate_batch(
    robot: Any,
    trajectory: Any,
    controllers: Sequence[Controller] | None = None,
    robots: Sequence[Any] | None = None,
    *,
    runs: Sequence[Mapping[str, Any]] | None = None,
    threads: int | None = None,
    keep_results: bool = True,
    on_error: str = "raise",
    metrics_cycle: int | None = None,
    stability: bool = False,
    **options: Any,
) -> BatchResult:
    """Run many closed-loop simulations in one native call on ``threads`` threads.

    Run ``i`` is ``simulate(robots[i], trajectory, controllers[i], **options, **runs[i])``:
    the per-run lists (``controllers``, ``robots``, ``runs``; give any of them, each with one
    entry per run) are zipped, ``robot`` stands in for a missing ``robots`` and every keyword
    of :func:`schoenflies.simulate` not varied per run goes in ``options``. A ``runs`` entry
    may set any option of ``simulate`` (``plant_payload``, ``control_rate``, ``seed``,
    ``controller_payload``, ``torque_limits``, ``cycles``, ...) and ``robot``/``controller``.

    Every run's log is bit for bit what ``simulate`` returns for the same inputs; the metrics
    of the table are those of :attr:`SimulationResult.metrics` (the same core code).

    Args:
        robot, trajectory: as :func:`schoenflies.simulate` (``robot``: the default plant).
        controllers: built-in controllers, one per run (default ``ComputedTorque()``).
        robots: plant robots, one per run (geometry, masses, friction may all differ).
        runs: per-run option dicts.
        threads: worker threads (default: one per core).
        keep_results: keep every run's full log as a :class:`SimulationResult`
            (``BatchResult.results``); ``False`` keeps only the table (e.g. an optimiser's
            thousands of runs). Refused above ``MAX_LOG_BYTES`` of logs, before allocating.
        on_error: ``"raise"`` (default): fail fast - the first failing run (lowest index)
            stops the runs after it and its error is raised, its message starting with
            ``run i (its parameters):`` and ``.run = i``; ``"record"``: every run runs, a
            failed one (e.g. diverged gains) gets ``status`` = its error class and NaN metrics
            in the table, ``None`` in ``results``, and its exception in ``errors``. Bad inputs
            (an unknown option, a bad value) always raise before any run starts.
        metrics_cycle: the table's metrics over cycle ``k`` of each run (as
            :meth:`SimulationResult.cycle`, ``-1`` the last); ``None``: over the whole run.
        stability: add the Floquet certificate of each run's periodic loop to the table
            (opt-in: it costs 20-60 one-cycle runs per run; :func:`schoenflies.stability` with
            the run's options, noise and quantisation off): ``spectral_radius``, ``stable``,
            ``settle_cycles`` (cycles for a perturbation to shrink to 1 %) and
            ``stability_error`` (the message where no periodic orbit was found: NaN radius,
            ``stable`` False). A failed run gets NaN. The trajectory must be closed.
        options: keywords of :func:`schoenflies.simulate` common to every run.

    Only the built-in plants (``"rigid"``, ``"lumped"``) and controllers run in a batch: a
    MuJoCo plant or a controller written in Python needs the GIL per step (use
    ``simulate``). Ctrl-C stops the batch within about 50 ms plus a monitor period.

    Raises:
        ParameterError: a bad option (naming it and the run), an empty batch, lists of
            different lengths, too many logs to keep.
        SimulationDivergedError, UnreachablePoseError, ...: with ``on_error="raise"``, the
            error of the first failing run (``.run`` its index).
    """
    if on_error not in ("raise", "record"):
        raise ParameterError(
            f"on_error = {on_error!r}: expected 'raise' or 'record'", key="on_error", value=on_error
        )
    keep_results = _checks.boolean("keep_results", keep_results)
    stability = _checks.boolean("stability", stability)
    n_threads = 0 if threads is None else _checks.integer("threads", threads, 1)
    defaults = simulate_defaults()
    for k in options:
        if k not in defaults:
            raise ParameterError(f"{k!r} is not an option of simulate", key=k)
    per_run = _runs(controllers, robots, runs)
    cache: dict[Any, Any] = {}
    refs: list[Any] = []
    ref_index: dict[Any, int] = {}
    core_runs: list[dict[str, Any]] = []
    preps: list[Any] = []
    plant_robots: list[Any] = []
    kws: list[dict[str, Any]] = []
    log_bytes = 0
    extra = sorted(({k for run in per_run for k in run} | set(options)).difference(_NORMALISED))
    for i, run in enumerate(per_run):
        kw = defaults | options | run
        kws.append(dict(kw))
        r = kw.pop("robot", robot)
        c = kw.pop("controller")
        try:
            if c is None:
                c = ComputedTorque()
            if not isinstance(c, Controller) or not c.is_native:
                raise ParameterError(
                    f"controller = {c!r}: simulate_batch runs the built-in controllers; one "
                    "written in Python needs the GIL per step (use simulate)",
                    key="controller",
                )
            if not (isinstance(kw["plant"], str) and kw["plant"] in _BATCH_PLANTS):
                raise ParameterError(
                    f"plant = {kw['plant']!r}: simulate_batch runs the built-in plants "
                    "'rigid' and 'lumped' (MuJoCo and Python plants need the GIL: use simulate)",
                    key="plant",
                )
            prep = _prepare(r, trajectory, c, _cache=cache, **kw)
            window = None
            if metrics_cycle is not None:
                cycles = prep.options["cycles"]
                k = metrics_cycle
                if (
                    isinstance(k, bool)
                    or not isinstance(k, int | np.integer)
                    or not (-cycles <= k < cycles)
                ):
                    raise ParameterError(
                        f"metrics_cycle = {k!r}: the run has {cycles} cycle(s)",
                        key="metrics_cycle",
                        value=k,
                    )
                if cycles > 1:
                    window = (int(k) % cycles, float(prep.options["cycle_duration_s"]))
        except SchoenfliesError as e:
            raise _in_run(e, i, run) from None
        if prep.reference_key not in ref_index:
            ref_index[prep.reference_key] = len(refs)
            refs.append(prep.reference)
        core_runs.append(
            {
                "model": prep.model,
                "controller": prep.ctrl,
                "reference": ref_index[prep.reference_key],
                "metrics_cycle": window,
                **prep.core,
            }
        )
        preps.append(prep)
        plant_robots.append(r)
        log_bytes += 10 * 4 * 8 * (prep.core["steps"] + 1)
    if keep_results and log_bytes > MAX_LOG_BYTES:
        raise ParameterError(
            f"simulate_batch: keeping the logs of {len(per_run)} runs needs "
            f"{log_bytes / 2**30:.1f} GiB (limit {MAX_LOG_BYTES / 2**30:.0f} GiB): pass "
            "keep_results=False (the table only) or split the batch",
            key="keep_results",
            value=log_bytes,
        )
    wall = time.perf_counter()
    try:
        raw = _core.simulate_batch(
            refs,
            core_runs,
            threads=n_threads,
            keep_logs=keep_results,
            stop_on_error=on_error == "raise",
        )
    except SchoenfliesError as e:
        i = getattr(e, "run", None)
        raise (e if i is None else _in_run(e, i, per_run[i])) from None
    wall = time.perf_counter() - wall
    robot_ids: dict[int, int] | None = None
    if robots is not None:  # the index of the first identical robot in robots
        robot_ids = {}
        for j, x in enumerate(robots):
            robot_ids.setdefault(id(x), j)
    rows: list[dict[str, Any]] = []
    results: list[SimulationResult | None] = []
    errors: dict[int, SchoenfliesError] = {}
    for i, out in enumerate(raw):
        rid = None if robot_ids is None else robot_ids[id(plant_robots[i])]
        row = _row_inputs(i, kws[i], extra, preps[i], plant_robots[i], rid)
        if isinstance(out, BaseException):
            e = _in_run(out, i, per_run[i])
            if on_error == "raise":
                raise e
            errors[i] = e  # type: ignore[assignment]
            row |= _row_metrics(None)
            row.update(status=type(out).__name__, error=str(out))
            if stability:
                row |= _stability_columns(None)
            results.append(None)
        elif out is None:
            continue  # skipped after an earlier failure: that error is raised above
        else:
            m = metrics_from_core(out["metrics"], out["window_saturation"])
            row |= _row_metrics(m)
            row.update(status="ok", error="")
            if stability:
                try:
                    row |= _stability_columns(
                        (plant_robots[i], trajectory, kws[i].get("controller"), kws[i])
                    )
                except SchoenfliesError as e:
                    raise _in_run(e, i, per_run[i]) from None
            results.append(
                _result(out, preps[i], float(out["wall_time_s"])) if keep_results else None
            )
        rows.append(row)
    return BatchResult(
        runs=per_run,
        rows=rows,
        results=results if keep_results else None,
        errors=errors,
        wall_time_s=wall,
        threads=n_threads or _cores(),
    )
