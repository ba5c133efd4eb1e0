"""Parameter sweeps: many closed-loop simulations over a grid of robot, controller, rate and
trajectory values, on local threads or on the workers of a Dask cluster (``docs/sweep.md``).

A *spec* maps keys to lists of values; the sweep runs their cartesian product (the last key
varies fastest), or, given a list of such dicts, the products one after the other. Keys:

- robot-file keys (``inertia.payload``, ``geometry.b``, ``limb.base``, ... exactly as in the
  robot TOML, see ``docs/parameters.md``); per-limb and per-joint keys take one list of 4
  values per candidate;
- ``controller.<field>``: a field of the controller (``controller.kp``, ``controller.kd``,
  ``controller.lam``, ``controller.model``, ...);
- ``cpm`` and ``trajectory.<argument>`` (``length``, ``height``, ``rotation``, ``dwell``,
  ``blend``, ``direction``, ``motion_law``) of a :func:`~schoenflies.pick_and_place_cycle`;
- options of :func:`~schoenflies.simulate` (``control_rate``, ``cycles``, ``plant``,
  ``torque_noise``, ``seed``, ...), and ``pick_and_place`` [kg] (the part picked and placed
  every cycle of the run's own cycle; ``gripper_signal = true``: the controller's model
  follows it; ``docs/payload.md``).

Each run is one :func:`~schoenflies.simulate` call and gives one row (its spec values, status
and metrics with units in the column names); rows are ordered by run index whichever engine
ran them, and a run computes the same bits on any engine. On Dask the runs go out in chunks,
one task each, keyed by the chunk's content: a chunk lost with its worker is recomputed by Dask
and its rows arrive exactly once.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import inspect
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _checks, _files, params
from .control import ComputedTorque, Controller, law_classes
from .errors import (
    MissingDependencyError,
    ParameterError,
    ResourceError,
    SchedulerError,
    SchoenfliesError,
)

__all__ = [
    "METRIC_COLUMNS",
    "SIMULATE_KEYS",
    "STABILITY_COLUMNS",
    "TRAJECTORY_KEYS",
    "SweepResult",
    "SweepSpec",
    "connect",
    "count_runs",
    "expand_spec",
    "load_spec",
    "load_sweep",
    "normalize_spec",
    "sweep",
]

_ROBOT_KEYS = {k.name: k for k in params.SCHEMA}
_SCALAR_KINDS = ("float", "str", "real", "choice", "mode")
#: Arguments of :func:`pick_and_place_cycle` a spec may vary (``cpm`` also without prefix).
TRAJECTORY_KEYS = (
    "cpm",
    "length",
    "height",
    "direction",
    "rotation",
    "dwell",
    "blend",
    "motion_law",
)
#: Options of :func:`simulate` a spec (or ``simulate_kwargs``) may set: plain values only.
SIMULATE_KEYS = (
    "plant",
    "plant_friction",
    "plant_payload",
    "drive",
    "control_rate",
    "sample_rate",
    "substeps",
    "cycles",
    "torque_limits",
    "encoder_counts",
    "velocity_estimator",
    "velocity_cutoff",
    "sensor_delay",
    "angle_noise",
    "delay",
    "torque_noise",
    "seed",
    "controller_payload",
    "initial_offset",
    "max_error",
    "mujoco_timestep",
    *("pick_and_place", "gripper_signal"),
)
#: The sweep's payload keys in user words (``docs/payload.md``), turned into each run's
#: ``plant_payload`` (and ``controller_payload``) schedule on that run's own cycle:
#: ``pick_and_place`` [kg], the part picked and placed every cycle; ``gripper_signal`` (true:
#: the controller's model follows it).
PAYLOAD_KEYS = ("pick_and_place", "gripper_signal")

_JOINTS = range(1, 5)
#: The metric columns of every row (NaN where a run failed), units in the names.
METRIC_COLUMNS: tuple[str, ...] = (
    *(f"peak_e_{i}_rad" for i in _JOINTS),
    *(f"peak_tau_{i}_Nm" for i in _JOINTS),
    *(f"rms_tau_{i}_Nm" for i in _JOINTS),
    "max_peak_tau_Nm",
    "max_rms_tau_Nm",
    *(f"peak_position_error_{a}_mm" for a in "xyz"),
    "peak_orientation_error_deg",
    "iae_rad_s",
    "ise_rad2_s",
    "itae_rad_s2",
    *(f"saturation_{i}" for i in _JOINTS),
)
_STATUS_COLUMNS = ("run", "status", "error", "error_time_s")
#: The opt-in columns of ``sweep(..., stability=True)``: the Floquet certificate of each run's
#: periodic loop (:func:`schoenflies.stability`; ``settle_cycles`` to 1 %).
STABILITY_COLUMNS: tuple[str, ...] = (
    "spectral_radius",
    "stable",
    "settle_cycles",
    "stability_error",
)
_NO_STABILITY: dict[str, Any] = {
    "spectral_radius": math.nan,
    "stable": False,
    "settle_cycles": math.nan,
    "stability_error": "",
}

#: Bytes one run takes at the client while the sweep is assembled: its run tuple, the boxed
#: floats of its chunk's columns, the concatenated lists, the numpy columns and the
#: DataFrame (tracemalloc peak of 1.9 kB per run for 10^5 runs of 3 keys; kept above that),
#: plus _KEY_BYTES per spec key.
_ROW_BYTES = 2000
_KEY_BYTES = 100
#: Bytes one logged sample of a running simulation takes (the log arrays, the sampled
#: reference and the metrics' temporaries).
_SAMPLE_BYTES = 8 * 4 * 24
#: Share of the available memory a sweep may plan to use.
MEMORY_SHARE = 0.8


def _scale_dependency(what: str) -> MissingDependencyError:
    return MissingDependencyError(
        f"{what} needs the optional 'scale' dependencies (dask[distributed], pandas, pyarrow): "
        "pip install 'schoenflies[scale]'",
        key=what,
    )


def _pandas(what: str = "sweep") -> Any:
    try:
        import pandas as pd
    except ImportError:
        raise _scale_dependency(what) from None
    return pd


# ---- the spec ------------------------------------------------------------------------------


def _plain(value: Any) -> Any:
    """numpy scalars and arrays -> Python floats, ints and lists (JSON-able, hashable text)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables (as TOML writes ``inertia.payload = [...]``) -> dotted keys."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _kind(key: str, controller: Controller) -> str:
    """``robot``, ``controller``, ``trajectory`` or ``simulate``; unknown keys raise."""
    if key in _ROBOT_KEYS:
        return "robot"
    if key.startswith("controller."):
        name = key.split(".", 1)[1]
        fields = [f.name for f in dataclasses.fields(controller)] if controller.is_native else []
        if name not in fields:
            raise ParameterError(
                f"spec key `{key}`: {type(controller).__name__} has no field `{name}` "
                f"(fields: {', '.join(fields) or 'none'})",
                key=key,
            )
        return "controller"
    if key == "cpm" or (key.startswith("trajectory.") and key.split(".", 1)[1] in TRAJECTORY_KEYS):
        return "trajectory"
    if key in SIMULATE_KEYS:
        return "simulate"
    renamed = getattr(params, "RENAMED", {})
    if key in renamed:
        new, how = renamed[key]
        raise ParameterError(
            f"spec key `{key}` is not a parameter: it was renamed to `{new}` ({how})", key=key
        )
    known = [*_ROBOT_KEYS, *SIMULATE_KEYS, "cpm", *(f"trajectory.{k}" for k in TRAJECTORY_KEYS)]
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.75)
    if close:
        raise ParameterError(
            f"spec key `{key}` is not a parameter; did you mean `{close[0]}`?", key=key
        )
    raise ParameterError(
        f"spec key `{key}` is not a parameter: use a robot-file key (e.g. inertia.payload, "
        f"geometry.b; docs/parameters.md), controller.<field>, cpm, trajectory.<argument> "
        f"({', '.join(TRAJECTORY_KEYS)}) or a simulate option ({', '.join(SIMULATE_KEYS)})",
        key=key,
    )


def _values(key: str, values: Any) -> list[Any]:
    """A spec entry -> the list of its candidate values (always a list: a bare value is
    refused, as it is not clear whether it is one candidate or a typo for a list;
    list-valued keys take a list of lists)."""
    # Scalar kinds of the schema; every other robot key (per joint, per limb, a point) holds
    # a list in the flat form the robot takes.
    list_valued = key in _ROBOT_KEYS and _ROBOT_KEYS[key].kind not in _SCALAR_KINDS
    if isinstance(values, np.ndarray):
        values = values.tolist()
    if isinstance(values, list | tuple):
        values = [_plain(v) for v in values]
        if list_valued and values and not isinstance(values[0], list | tuple):
            raise ParameterError(
                f"spec key `{key}` takes lists (one per limb or joint) as values: give a list of "
                f"them, e.g. `{key} = [[...], [...]]`",
                key=key,
            )
        return values
    if list_valued:
        raise ParameterError(
            f"spec key `{key}`: give a list of candidate values (each a list), got {values!r}",
            key=key,
        )
    raise ParameterError(
        f"spec key `{key}` = {_checks.show(values)}: give a list of candidate values, e.g. "
        f"`{key} = [{_checks.show(values)}]` for one run (a fixed option goes to the "
        "simulate section or keywords instead)",
        key=key,
        value=values,
    )


def normalize_spec(spec: Any, controller: Controller | None = None) -> list[dict[str, list[Any]]]:
    """``spec`` (a dict of key -> values, nested tables allowed, or a list of such) -> a list
    of flat dicts of key -> list of values, every key checked.

    Raises:
        ParameterError: an empty sweep, a key that is not a parameter (named), a key without
            values.
    """
    ctrl = ComputedTorque() if controller is None else controller
    if isinstance(spec, Mapping):
        parts = [spec]
    elif isinstance(spec, list | tuple):
        parts = list(spec)
    else:
        raise ParameterError(
            f"spec must be a dict of key -> values or a list of such dicts, got "
            f"{type(spec).__name__}",
            key="spec",
        )
    if not parts:
        raise ParameterError("the sweep is empty: the spec is an empty list", key="spec", value=0)
    out = []
    for n, part in enumerate(parts):
        where = "spec" if isinstance(spec, Mapping) else f"spec[{n}]"
        if not isinstance(part, Mapping):
            raise ParameterError(
                f"{where} must be a dict of key -> values, got {type(part).__name__}", key=where
            )
        flat = _flatten(part)
        if not flat:
            raise ParameterError(
                f"the sweep is empty: {where} has no keys (give e.g. "
                "{'inertia.payload': [0.5, 1.0]})",
                key=where,
                value=0,
            )
        norm: dict[str, list[Any]] = {}
        for key, values in flat.items():
            _kind(key, ctrl)
            vals = _values(key, values)
            if not vals:
                raise ParameterError(
                    f"the sweep is empty: {where} key `{key}` has no values", key=key, value=0
                )
            norm[key] = vals
        out.append(norm)
    return out


def count_runs(spec: Sequence[Mapping[str, Sequence[Any]]]) -> int:
    """Number of runs of a normalised spec (computed, nothing expanded)."""
    return sum(math.prod(len(v) for v in part.values()) for part in spec)


def expand_spec(spec: Sequence[Mapping[str, Sequence[Any]]]) -> list[tuple[tuple[str, Any], ...]]:
    """The runs of a normalised spec in run order: per run, its ``(key, value)`` pairs."""
    runs = []
    for part in spec:
        keys = list(part)
        for combo in itertools.product(*(part[k] for k in keys)):
            runs.append(tuple(zip(keys, combo, strict=True)))
    return runs


# ---- one chunk of runs ---------------------------------------------------------------------


@dataclass(frozen=True)
class _Context:
    """What every run of a sweep shares: sent once to each Dask worker."""

    robot: Any
    trajectory: Any
    controller: Controller
    options: dict[str, Any]
    #: Add the stability columns (``simulate_batch(stability=True)``).
    stability: bool = False


def _trajectory_args(trajectory: Any) -> dict[str, Any] | None:
    meta = getattr(trajectory, "meta", {}) or {}
    if meta.get("kind") != "pick_and_place_cycle":
        return None
    return {
        k: meta[k]
        for k in (*TRAJECTORY_KEYS, "centre", "cycles", "dt")
        if k in meta and meta[k] is not None
    }


def _check_robot_value(key: str, value: Any) -> None:
    """A robot-key value on its own: its type and shape (the robot file's checks of that key)
    and its range in the schema. Relations to other keys (arm_com below b, assembly) are
    checked by the core when a run builds its robot: that run's row carries the error, since
    another value in the same run may satisfy them."""
    from .params import N_LIMBS, _check_value

    k = _ROBOT_KEYS[key]
    if k.per_limb:
        if not isinstance(value, list) or len(value) != N_LIMBS:
            raise ParameterError(
                f"{key} is per limb: give 4 values (limb 1 first), got {value!r}", key=key
            )
        items = [_check_value(k, v, f"limb[{i + 1}].{k.leaf}") for i, v in enumerate(value)]
    else:
        items = [_check_value(k, value, key)]
    flat = [x for v in items for x in (v if isinstance(v, list) else [v])]
    for x in flat:
        if isinstance(x, bool) or not isinstance(x, int | float):
            continue
        low_ok = x > k.min if k.min_open else x >= k.min
        if not (low_ok and x <= k.max):
            raise ParameterError(
                f"parameter `{key}` = {x!r} {k.unit}: outside its range {k.range_text}",
                key=key,
                value=x,
            )


def _split(values: Sequence[tuple[str, Any]]) -> tuple[dict, dict, dict, dict]:
    robot, ctrl, traj, sim = {}, {}, {}, {}
    for key, v in values:
        if key in _ROBOT_KEYS:
            robot[key] = v
        elif key.startswith("controller."):
            ctrl[key.split(".", 1)[1]] = v
        elif key == "cpm" or key.startswith("trajectory."):
            traj[key.split(".", 1)[-1]] = v
        else:
            sim[key] = v
    return robot, ctrl, traj, sim


def _nan_metrics() -> dict[str, float]:
    return dict.fromkeys(METRIC_COLUMNS, math.nan)


def _metric_row(m: Mapping[str, Any]) -> dict[str, float]:
    """``SimulationResult.metrics`` -> the sweep's metric columns, through the one mapping
    of metrics to columns (:func:`schoenflies.batch._row_metrics`)."""
    from .batch import _row_metrics

    return _batch_metrics(_row_metrics(dict(m)))


def _failed(row: dict[str, Any], e: SchoenfliesError, message: str | None = None) -> None:
    row.update(_nan_metrics())
    row["status"] = type(e).__name__
    row["error"] = str(e) if message is None else message
    row["error_time_s"] = math.nan if e.time is None else float(e.time)


def _with_loads(options: Mapping[str, Any], trajectory: Any) -> dict[str, Any]:
    """``options`` with :data:`PAYLOAD_KEYS` turned into :func:`simulate`'s payload options:
    ``pick_and_place`` [kg] -> ``plant_payload`` = the part picked and placed on
    ``trajectory`` (:meth:`PayloadSchedule.pick_and_place`), and with ``gripper_signal``
    also ``controller_payload``. Both set with the option they replace: a ParameterError."""
    from .payload import PayloadSchedule

    o = dict(options)
    mass = o.pop("pick_and_place", None)
    signal = _checks.boolean("gripper_signal", o.pop("gripper_signal", False))
    if mass is None:
        if signal:
            raise ParameterError(
                "gripper_signal = true needs pick_and_place [kg] (the schedule the controller "
                "follows)",
                key="gripper_signal",
            )
        return o
    mass = _checks.real("pick_and_place", mass, nonneg=True, unit="kg")
    for key in ("plant_payload", *(("controller_payload",) if signal else ())):
        if o.get(key) is not None:
            raise ParameterError(
                f"pick_and_place = {mass:g} kg sets {key}: give one of the two",
                key="pick_and_place",
                value=mass,
            )
    sched = PayloadSchedule.pick_and_place(trajectory, mass=mass)
    o["plant_payload"] = sched
    if signal:
        o["controller_payload"] = sched
    return o


def _signal_to_law(ctrl: Any, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    """The gripper's signal (``controller_payload`` = the run's schedule, from
    ``gripper_signal``) given to an adaptive law as its own ``gripper`` option: the law
    estimates the payload, its model does not follow a schedule."""
    from .control import AdaptiveComputedTorque
    from .payload import PayloadSchedule

    sched = options.get("controller_payload")
    if isinstance(ctrl, AdaptiveComputedTorque) and isinstance(sched, PayloadSchedule):
        return dataclasses.replace(ctrl, gripper=sched), {**options, "controller_payload": None}
    return ctrl, options


def _batchable(ctrl: Controller, options: Mapping[str, Any]) -> bool:
    """Whether :func:`simulate_batch` can run it: a built-in law on a built-in plant."""
    plant = options.get("plant", "rigid")
    return ctrl.is_native and isinstance(plant, str) and plant in ("rigid", "lumped")


def _run_chunk(
    ctx: _Context, runs: Sequence[tuple[int, tuple[tuple[str, Any], ...]]], threads: int = 1
) -> dict:
    """Simulate the runs of one chunk -> columns (``run``, status, metrics), in run order.

    The one place that runs simulations for a sweep: the chunk's runs of one trajectory go to
    :func:`~schoenflies.simulate_batch` as one native call on ``threads`` threads (MuJoCo
    plants and controllers written in Python, which need the GIL, go one by one through
    :func:`~schoenflies.simulate`). A run whose robot, trajectory or simulation fails with a
    schoenflies error gets its status (the error's class) and message instead of metrics;
    anything else (a bug) propagates.
    """
    from .batch import _describe, simulate_batch
    from .simulation import simulate
    from .trajectory import pick_and_place_cycle

    robots: dict[str, Any] = {}
    trajectories: dict[str, Any] = {}
    base_traj = _trajectory_args(ctx.trajectory)
    rows: dict[int, dict[str, Any]] = {}
    batches: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    for index, values in runs:
        r_changes, c_changes, t_changes, s_changes = _split(values)
        row: dict[str, Any] = {"run": index, "status": "ok", "error": "", "error_time_s": math.nan}
        rows[index] = row
        try:
            rkey = json.dumps(r_changes, sort_keys=True)
            if rkey not in robots:
                robots[rkey] = ctx.robot.replace(r_changes) if r_changes else ctx.robot
            tkey = json.dumps(t_changes, sort_keys=True)
            if tkey not in trajectories:
                if t_changes:
                    assert base_traj is not None  # checked by sweep()
                    trajectories[tkey] = pick_and_place_cycle(**{**base_traj, **t_changes})
                else:
                    trajectories[tkey] = ctx.trajectory
            ctrl = dataclasses.replace(ctx.controller, **c_changes) if c_changes else ctx.controller
            options = _with_loads({**ctx.options, **s_changes}, trajectories[tkey])
            ctrl, options = _signal_to_law(ctrl, options)
            if not _batchable(ctrl, options):
                res = simulate(robots[rkey], trajectories[tkey], ctrl, **options)
                row.update(_metric_row(res.metrics))
                continue
        except SchoenfliesError as e:
            _failed(row, e)
            continue
        # The run's own options (a payload key of the fixed ones becomes the run's schedule).
        own = {k: v for k, v in options.items() if k in s_changes or ctx.options.get(k) is not v}
        batches.setdefault(tkey, []).append(
            (index, {"robot": robots[rkey], "controller": ctrl, **own})
        )
    for tkey, pending in batches.items():
        while pending:
            try:
                batch = simulate_batch(
                    ctx.robot,
                    trajectories[tkey],
                    runs=[kw for _, kw in pending],
                    threads=threads,
                    keep_results=False,
                    on_error="record",
                    stability=ctx.stability,
                    **{k: v for k, v in ctx.options.items() if k not in PAYLOAD_KEYS},
                )
            except SchoenfliesError as e:
                # A run the batch refused before running any (its options): that run's row,
                # and the others again without it.
                k = getattr(e, "run", None)
                if k is None:
                    raise
                index, kw = pending[k]
                prefix = f"run {k} ({_describe(kw)}): "
                msg = str(e)
                _failed(rows[index], e, msg[len(prefix) :] if msg.startswith(prefix) else msg)
                pending = pending[:k] + pending[k + 1 :]
                continue
            for k, ((index, kw), brow) in enumerate(zip(pending, batch.rows, strict=True)):
                if brow["status"] == "ok":
                    rows[index].update(_batch_metrics(brow))
                    if ctx.stability:
                        rows[index].update({c: brow[c] for c in STABILITY_COLUMNS})
                else:
                    e = batch.errors[k]
                    prefix = f"run {k} ({_describe(kw)}): "
                    msg = str(e)
                    _failed(rows[index], e, msg[len(prefix) :] if msg.startswith(prefix) else msg)
            break
    names = (*_STATUS_COLUMNS, *METRIC_COLUMNS, *(STABILITY_COLUMNS if ctx.stability else ()))
    cols: dict[str, list[Any]] = {c: [] for c in names}
    for index, _ in runs:
        row = rows[index]
        for c in cols:
            # A run that failed, or that no batch could certify (MuJoCo, a Python
            # controller): NaN radius, not stable.
            cols[c].append(row.get(c, _NO_STABILITY.get(c)))
    return cols


def _batch_metrics(brow: Mapping[str, Any]) -> dict[str, float]:
    """A :func:`simulate_batch` row -> the sweep's metric columns (the same values)."""
    row = {c: float(brow[c]) for c in METRIC_COLUMNS if c in brow}
    row["max_peak_tau_Nm"] = max(row[f"peak_tau_{i}_Nm"] for i in _JOINTS)
    row["max_rms_tau_Nm"] = max(row[f"rms_tau_{i}_Nm"] for i in _JOINTS)
    return row


def _identity(x: Any) -> Any:
    return x


# ---- results -------------------------------------------------------------------------------


@dataclass
class SweepResult:
    """Rows of a sweep and what produced them.

    Attributes:
        table: ``pandas.DataFrame``, one row per run in run order: ``run``, one column per
            spec key (its value), ``status`` (``"ok"`` or the error's class), ``error``,
            ``error_time_s`` and :data:`METRIC_COLUMNS` (units in the names).
        spec: the normalised spec (list of dicts of key -> values).
        meta: base robot (TOML text), controller, trajectory, simulate options, engine,
            number of runs and chunks, wall time [s], schoenflies version.
    """

    table: Any
    spec: list[dict[str, list[Any]]]
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> Any:
        """The rows whose run finished (``status == "ok"``)."""
        return self.table[self.table["status"] == "ok"]

    def save(self, out: str | os.PathLike[str]) -> Path:
        """Write ``results.parquet`` (pyarrow; spec and meta in its metadata under
        ``schoenflies``) and ``spec.json`` beside it into directory ``out`` (never through
        a symbolic link: :class:`~schoenflies.ParameterError` naming it); returns the
        Parquet path. :func:`load_sweep` reads them back."""
        return self._save(_files.OutputDir(out)).root / "results.parquet"

    def _save(self, d: _files.OutputDir) -> _files.OutputDir:
        """:meth:`save` into ``d`` (which records what it replaced)."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise _scale_dependency("SweepResult.save") from None
        d.preflight(["results.parquet", "spec.json"])
        doc = {"spec": self.spec, "meta": self.meta}
        text = json.dumps(doc, indent=2, default=str)
        table = pa.Table.from_pandas(self.table, preserve_index=False)
        md = dict(table.schema.metadata or {})
        md[b"schoenflies"] = text.encode()
        table = table.replace_schema_metadata(md)
        d.file("results.parquet", lambda f: pq.write_table(table, f))
        d.text("spec.json", text + "\n")
        return d


def load_sweep(path: str | os.PathLike[str]) -> SweepResult:
    """Read a sweep written by :meth:`SweepResult.save` (the directory or its Parquet file)."""
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise _scale_dependency("load_sweep") from None
    p = Path(path)
    if p.is_dir():
        p = p / "results.parquet"
    try:
        table = pq.read_table(p)
    except (OSError, ValueError) as e:
        raise ParameterError(f"cannot read sweep results {p}: {e}", key=str(p)) from None
    raw = (table.schema.metadata or {}).get(b"schoenflies")
    if raw is None:
        raise ParameterError(f"{p} was not written by SweepResult.save (no spec)", key=str(p))
    doc = json.loads(raw)
    return SweepResult(table.to_pandas(), doc["spec"], doc["meta"])


# ---- memory --------------------------------------------------------------------------------


def available_memory() -> int:
    """Memory available for new allocations [bytes] (``MemAvailable`` on Linux)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not Linux or macOS
        return 2**62


def _fmt_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(n) < 1000.0:
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} EB"


def _samples_per_run(spec: list[dict[str, list[Any]]], trajectory: Any, options: dict) -> float:
    """Most samples one run of the sweep logs (largest rate x cycles x duration)."""

    def largest(key: str, default: Any) -> float:
        vals = [default] + [v for part in spec for v in part.get(key, [])]
        nums = [float(v) for v in vals if isinstance(v, int | float) and not isinstance(v, bool)]
        return max(nums) if nums else 0.0

    rate = max(
        largest("control_rate", options.get("control_rate", 4000.0) or 4000.0),
        largest("sample_rate", options.get("sample_rate") or 0.0),
    )
    cycles = largest("cycles", options.get("cycles", 1))
    duration = float(trajectory.duration)
    cpms = [
        float(v)
        for part in spec
        for key in ("cpm", "trajectory.cpm")
        for v in part.get(key, [])
        if isinstance(v, int | float) and not isinstance(v, bool) and v > 0
    ]
    base_cpm = (getattr(trajectory, "meta", {}) or {}).get("cpm")
    if cpms and base_cpm:
        duration *= float(base_cpm) / min(cpms)
    return rate * cycles * duration + 1.0


def _check_memory(
    n_runs: int,
    samples: float,
    concurrent: int,
    n_spec_columns: int,
    max_memory: int | None,
) -> dict[str, int]:
    per_row = _ROW_BYTES + _KEY_BYTES * n_spec_columns
    working = concurrent * samples * _SAMPLE_BYTES
    need = n_runs * per_row + working
    have = int(MEMORY_SHARE * available_memory()) if max_memory is None else int(max_memory)
    if need > have:
        limit = "max_memory" if max_memory is not None else f"{MEMORY_SHARE:.0%} of what is free"
        raise ResourceError(
            f"the sweep of {n_runs:,} runs needs about {_fmt_bytes(need)} ({_fmt_bytes(per_row)} "
            f"per run for its table, {_fmt_bytes(working)} for {concurrent} simulations of "
            f"{samples:,.0f} samples in flight), more than the {_fmt_bytes(have)} it may use "
            f"({limit}): "
            "split the spec into smaller sweeps or coarsen the grid",
            key="spec",
            value=int(need),
            available=have,
        )
    return {"estimated_bytes": int(need), "available_bytes": have}


# ---- Dask ----------------------------------------------------------------------------------


def connect(address: str, timeout: float = 10.0) -> Any:
    """A ``dask.distributed.Client`` connected to the scheduler at ``address``
    (``tcp://host:8786``) within ``timeout`` [s], or :class:`SchedulerError` naming it."""
    try:
        import distributed
    except ImportError:
        raise _scale_dependency("sweep on a Dask scheduler") from None
    timeout = _checks.real("timeout", timeout, positive=True, unit="s")
    if not isinstance(address, str) or not address.strip():
        raise ParameterError(
            f"scheduler address = {address!r}: expected e.g. 'tcp://host:8786'", key="scheduler"
        )
    # A malformed address is refused here: a Client built on one fails half-way and its
    # finaliser then waits seconds at exit for a connection that never was.
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, loc = parse_address(address)
        if scheme in ("tcp", "tls", "ucx", "ws", "wss"):
            parse_host_port(loc)
    except (ValueError, TypeError) as e:
        raise SchedulerError(
            f"invalid scheduler address {address!r} ({e}): expected e.g. 'tcp://host:8786'",
            key="scheduler",
            address=address,
        ) from None
    try:
        return distributed.Client(address, timeout=timeout, set_as_default=False)
    except Exception as e:
        # OSError / TimeoutError: nothing answers; ValueError: a malformed address; anything
        # else (e.g. MemoryError from a reply's bogus frame length): not a Dask scheduler.
        raise SchedulerError(
            f"cannot reach the Dask scheduler at {address} within {timeout:g} s: "
            f"{type(e).__name__}: {e}",
            key="scheduler",
            address=address,
        ) from None


def _client_address(client: Any) -> str:
    try:
        return str(client.scheduler.address)
    except AttributeError:  # pragma: no cover - not a distributed.Client
        return "?"


def _token(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def _traj_token(trajectory: Any) -> str:
    h = hashlib.sha256()
    for a in (trajectory.t, trajectory.pose, trajectory.pose_dot, trajectory.pose_ddot):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(json.dumps(getattr(trajectory, "meta", {}), sort_keys=True, default=str).encode())
    return h.hexdigest()


def _run_dask(
    client: Any,
    ctx: _Context,
    ctx_token: str,
    chunks: list[list[tuple[int, tuple[tuple[str, Any], ...]]]],
    progress: Callable[[int, int], None] | None,
    n_runs: int,
    timeout: float,
) -> list[dict]:
    import distributed

    address = _client_address(client)
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError) as e:
        raise SchedulerError(
            f"the Dask scheduler at {address} has no workers (waited {timeout:g} s): {e}",
            key="scheduler",
            address=address,
        ) from None
    # The shared context is a task of its own (not scattered data): if the worker holding
    # it dies, Dask recomputes it like any other task.
    ctx_future = client.submit(_identity, ctx, key=f"schoenflies-sweep-context-{ctx_token}")
    futures = {}
    for k, chunk in enumerate(chunks):
        key = f"schoenflies-sweep-{ctx_token[:16]}-{k}-{_token(chunk)[:16]}"
        futures[client.submit(_run_chunk, ctx_future, chunk, key=key, pure=True)] = k
    out: list[dict | None] = [None] * len(chunks)
    done = 0
    try:
        for fut in distributed.as_completed(list(futures), loop=client.loop):
            k = futures[fut]
            out[k] = fut.result()
            done += len(chunks[k])
            if progress is not None:
                progress(done, n_runs)
    except (OSError, distributed.client.FutureCancelledError, TimeoutError) as e:
        raise SchedulerError(
            f"lost the Dask scheduler at {address} during the sweep: {type(e).__name__}: {e}",
            key="scheduler",
            address=address,
        ) from None
    except Exception as e:
        if type(e).__name__ == "KilledWorker":
            raise SchedulerError(
                f"a sweep chunk killed every worker it ran on (scheduler {address}): {e}",
                key="scheduler",
                address=address,
            ) from None
        raise
    finally:
        for fut in futures:
            fut.release()
        ctx_future.release()
    return [c for c in out if c is not None]


# ---- the sweep -----------------------------------------------------------------------------


def sweep(
    robot: Any,
    trajectory: Any,
    spec: Any,
    client: Any = None,
    *,
    controller: Controller | None = None,
    chunk_size: int | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    timeout: float = 10.0,
    max_memory: int | None = None,
    stability: bool = False,
    **simulate_kwargs: Any,
) -> SweepResult:
    """Run the closed-loop simulations of ``spec`` (module docstring, ``docs/sweep.md``).

    Args:
        robot: the base :class:`~schoenflies.Robot`; robot keys of the spec change copies.
        trajectory: the base trajectory (fixed in space: a robot of other dimensions follows
            the same path); ``cpm`` and ``trajectory.*`` keys rebuild it and need one made by
            :func:`~schoenflies.pick_and_place_cycle`.
        spec: dict of key -> list of values (cartesian product, last key fastest), nested
            tables allowed, or a list of such dicts (run one after the other).
        client: ``None`` (local threads), a ``dask.distributed.Client`` (chunks run as Dask
            tasks on its workers) or a scheduler address ``"tcp://host:8786"``.
        controller: the base controller (default :class:`ComputedTorque`, the paper's gains);
            ``controller.<field>`` keys change copies.
        chunk_size: runs per chunk. Locally each chunk is one native
            :func:`~schoenflies.simulate_batch` on all ``workers`` threads (default: 8 runs per
            thread, at least 1/50 of the sweep, at most 256); on Dask each chunk is one task run
            on one thread of its worker (default: about four chunks per worker thread).
        workers: local threads (default: all cores); ignored with a client (give the Dask
            workers one thread per core instead).
        progress: ``progress(done, total)`` after every chunk (progress bars).
        timeout: seconds to reach the scheduler and to wait for a worker.
        max_memory: memory the sweep may plan to use [bytes] (default: 80 % of the available
            memory); a larger grid is refused before anything is allocated.
        stability: add the columns :data:`STABILITY_COLUMNS` (opt-in, 20-60 one-cycle runs
            per run): each run's spectral radius by :func:`~schoenflies.stability` with its
            options (NaN for a failed run, a MuJoCo plant or a Python controller).
        simulate_kwargs: fixed options of every :func:`~schoenflies.simulate` call
            (``plant``, ``control_rate``, ...; see :data:`SIMULATE_KEYS`).

    Returns:
        :class:`SweepResult`: ``.table`` (pandas, one row per run, in run order), ``.spec``,
        ``.meta``; ``.save(dir)`` writes Parquet with the spec beside it.

    Raises:
        ParameterError: an empty sweep, a key that is not a parameter (named), a bad value
            (named with its key), a bad fixed option.
        ResourceError: the grid's table would not fit in memory (with the size).
        SchedulerError: the scheduler cannot be reached within ``timeout`` or has no workers
            (with its address).
        MissingDependencyError: the ``scale`` extra is not installed.
    """
    from .simulation import simulate
    from .trajectory import pick_and_place_cycle

    pd = _pandas()
    if progress is not None and not callable(progress):
        raise ParameterError(
            f"progress = {_checks.show(progress)} must be a function (done, total) or None",
            key="progress",
        )
    timeout = _checks.real("timeout", timeout, positive=True, unit="s")
    ctrl = ComputedTorque() if controller is None else controller
    if not isinstance(ctrl, Controller):
        raise ParameterError(
            f"controller = {ctrl!r} must be a schoenflies.Controller", key="controller"
        )
    norm = normalize_spec(spec, ctrl)
    for key in simulate_kwargs:
        if key not in SIMULATE_KEYS:
            known = set(inspect.signature(simulate).parameters)
            why = "is fixed by the sweep" if key in known else "is not an option of simulate"
            raise ParameterError(
                f"sweep option `{key}` {why} (options: {', '.join(SIMULATE_KEYS)})", key=key
            )
    options = {k: _plain(v) for k, v in simulate_kwargs.items()}
    base_traj = _trajectory_args(trajectory)
    keys = list(dict.fromkeys(k for part in norm for k in part))
    if any(_kind(k, ctrl) == "trajectory" for k in keys) and base_traj is None:
        raise ParameterError(
            "spec keys cpm and trajectory.* rebuild the test cycle: give a trajectory made by "
            "pick_and_place_cycle",
            key=next(k for k in keys if _kind(k, ctrl) == "trajectory"),
        )
    n_runs = count_runs(norm)
    if client is None:
        n_threads = (
            _checks.integer("workers", workers, 1) if workers is not None else (os.cpu_count() or 1)
        )
    else:
        n_threads = 0  # known once connected
    if chunk_size is not None:
        chunk_size = _checks.integer("chunk_size", chunk_size, 1)
    samples = _samples_per_run(norm, trajectory, options)
    concurrent = max(n_threads, 1)
    memory = _check_memory(n_runs, samples, concurrent, len(keys), max_memory)

    # The fixed options, on the base case, by the one home of simulate's option checks (no
    # simulation is run): a bad one raises with simulate's message.
    from .simulation import _prepare, simulate_defaults

    base_kw = {k: v for k, v in simulate_defaults().items() if k != "controller"} | options
    cache: dict[Any, Any] = {}
    # A gripper signal with the part's mass swept: the base case takes the first mass.
    swept_mass = next((p["pick_and_place"][0] for p in norm if "pick_and_place" in p), None)
    if base_kw.get("pick_and_place") is None and swept_mass is not None:
        base_kw = base_kw | {"pick_and_place": swept_mass}
    c0, kw0 = _signal_to_law(ctrl, _with_loads(base_kw, trajectory))
    _prepare(robot, trajectory, c0, _cache=cache, **kw0)
    # Every value on its own, against the base: a bad value raises here, named, before any
    # simulation (a combination that fails is a row with its status).
    for part in norm:
        for key, vals in part.items():
            kind = _kind(key, ctrl)
            for j, v in enumerate(vals):
                try:
                    if kind == "robot":
                        _check_robot_value(key, v)
                    elif kind == "controller":
                        dataclasses.replace(ctrl, **{key.split(".", 1)[1]: v})
                    elif kind == "trajectory":
                        assert base_traj is not None
                        pick_and_place_cycle(**{**base_traj, key.split(".", 1)[-1]: v})
                    else:
                        c, kw = _signal_to_law(ctrl, _with_loads(base_kw | {key: v}, trajectory))
                        _prepare(robot, trajectory, c, _cache=cache, **kw)
                except ParameterError as e:
                    raise ParameterError(
                        f"spec `{key}` value {j} ({v!r}): {e}", key=key, value=v
                    ) from None
                except TypeError as e:
                    raise ParameterError(
                        f"spec `{key}` value {j} ({v!r}): {e}", key=key, value=v
                    ) from None

    runs = list(enumerate(expand_spec(norm)))
    ctx = _Context(robot, trajectory, ctrl, options, _checks.boolean("stability", stability))
    ctx_token = _token(
        {
            "robot": robot.to_toml(),
            "trajectory": _traj_token(trajectory),
            "controller": repr(ctrl),
            "options": options,
            "stability": ctx.stability,
        }
    )
    t0 = time.perf_counter()
    own_client = False
    if client is not None:
        if isinstance(client, str):
            client = connect(client, timeout)
            own_client = True
        elif not hasattr(client, "submit"):
            raise ParameterError(
                f"client = {client!r}: expected a dask.distributed.Client or a scheduler "
                "address 'tcp://host:8786'",
                key="client",
            )
    try:
        if client is not None:
            address = _client_address(client)
            try:
                n_threads = sum(client.nthreads().values()) or 1
            except (OSError, TimeoutError) as e:
                raise SchedulerError(
                    f"lost the Dask scheduler at {address}: {e}", key="scheduler", address=address
                ) from None
        if chunk_size is not None:
            size = chunk_size
        elif client is None:
            # One native batch per chunk over all threads: large enough to keep them busy,
            # small enough for a progress bar that moves.
            size = max(1, min(256, max(8 * n_threads, math.ceil(n_runs / 50))))
        else:
            size = max(1, min(256, math.ceil(n_runs / (4 * max(n_threads, 1)))))
        chunks = [runs[i : i + size] for i in range(0, n_runs, size)]
        if client is None:
            engine = f"threads ({n_threads})"
            parts = _run_local(ctx, chunks, n_threads, progress, n_runs)
        else:
            engine = f"dask ({_client_address(client)}, {n_threads} threads)"
            parts = _run_dask(client, ctx, ctx_token, chunks, progress, n_runs, timeout)
    finally:
        if own_client:
            client.close()
    wall = time.perf_counter() - t0

    names = (*_STATUS_COLUMNS, *METRIC_COLUMNS, *(STABILITY_COLUMNS if ctx.stability else ()))
    cols: dict[str, list[Any]] = {c: [] for c in names}
    for part_cols in parts:
        for c in cols:
            cols[c].extend(part_cols[c])
    index = np.asarray(cols["run"], dtype=np.int64)
    if not np.array_equal(index, np.arange(n_runs)):
        # Cannot happen (chunks are assembled by their index); never return such a table.
        raise RuntimeError(f"sweep rows out of order or missing: {index[:10]}...")
    table: dict[str, Any] = {"run": index}
    for key in keys:
        vals = [dict(values).get(key) for _, values in runs]
        table[key] = vals
    table["status"] = cols["status"]
    table["error"] = cols["error"]
    table["error_time_s"] = np.asarray(cols["error_time_s"], dtype=np.float64)
    for c in METRIC_COLUMNS:
        table[c] = np.asarray(cols[c], dtype=np.float64)
    if ctx.stability:
        table["spectral_radius"] = np.asarray(cols["spectral_radius"], dtype=np.float64)
        table["stable"] = np.asarray(cols["stable"], dtype=bool)
        table["settle_cycles"] = np.asarray(cols["settle_cycles"], dtype=np.float64)
        table["stability_error"] = cols["stability_error"]
    df = pd.DataFrame(table)
    from . import __version__

    meta = {
        "schoenflies_version": __version__,
        "robot_toml": robot.to_toml(),
        "controller": repr(ctrl),
        "trajectory": _plain(dict(getattr(trajectory, "meta", {}) or {})),
        "simulate_options": options,
        "engine": engine,
        "runs": n_runs,
        "chunks": len(chunks),
        "chunk_size": size,
        "wall_time_s": wall,
        **memory,
    }
    return SweepResult(df, norm, meta)


#: Chunks submitted at once by a local sweep: its two threads busy and one chunk queued.
_IN_FLIGHT = 3


def _run_local(
    ctx: _Context,
    chunks: list[list[tuple[int, tuple[tuple[str, Any], ...]]]],
    n_threads: int,
    progress: Callable[[int, int], None] | None,
    n_runs: int,
) -> list[dict]:
    """The chunks, each one native batch on ``n_threads`` threads, two in flight: while one
    chunk's batch runs in the core (GIL released), the other thread prepares the next
    chunk's runs in Python, so the cores are not left idle during the preparation.

    Chunks are submitted as earlier ones finish (two running and one queued, never all at
    once): on Ctrl-C the queued one is cancelled and the call returns at once; the two running
    finish in the background (a chunk is well under a second), not the whole sweep."""
    from concurrent.futures import Future, ThreadPoolExecutor

    out: list[dict] = []
    done = 0
    pool = ThreadPoolExecutor(max_workers=2)
    pending: list[Future[dict]] = []
    try:
        for k in range(min(_IN_FLIGHT, len(chunks))):
            pending.append(pool.submit(_run_chunk, ctx, chunks[k], n_threads))
        nxt = len(pending)
        for chunk in chunks:
            fut = pending.pop(0)
            out.append(fut.result())  # a lock wait: Ctrl-C interrupts it
            if nxt < len(chunks):
                pending.append(pool.submit(_run_chunk, ctx, chunks[nxt], n_threads))
                nxt += 1
            done += len(chunk)
            if progress is not None:
                progress(done, n_runs)
    except BaseException:
        for fut in pending:
            fut.cancel()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return out


# ---- spec files ----------------------------------------------------------------------------

#: Controller laws a spec file names in ``[controller] law``: the class names of the
#: dataclasses of the core's registry (``ComputedTorque``, ``PIDComputedTorque``, ``PD``, ...).
_LAWS = tuple(c.__name__ for c in law_classes().values())
_LAW_NAMES = {c.__name__: name for name, c in law_classes().items()}
_FILE_SECTIONS = ("robot", "trajectory", "controller", "simulate", "sweep")


@dataclass(frozen=True)
class SweepSpec:
    """A sweep spec file read by :func:`load_spec` (format: ``docs/sweep.md``)."""

    robot: Any
    trajectory: Any
    controller: Controller
    simulate: dict[str, Any]
    spec: Any
    source: str = ""

    def run(self, client: Any = None, **kw: Any) -> SweepResult:
        """:func:`sweep` of this spec (keywords go to it)."""
        return sweep(
            self.robot,
            self.trajectory,
            self.spec,
            client,
            controller=self.controller,
            **{**self.simulate, **kw},
        )


def load_spec(path: str | os.PathLike[str], robot: Any = None) -> SweepSpec:
    """Read a sweep spec TOML file: ``robot`` (a robot file, relative to the spec; default the
    prototype; a :class:`~schoenflies.Robot` given as ``robot`` replaces it), ``[trajectory]``
    (arguments of :func:`pick_and_place_cycle`; the centre defaults to the robot's home),
    ``[controller]`` (``law`` and its fields), ``[simulate]`` (fixed options)
    and ``[sweep]`` (key -> values) or ``[[sweep]]`` (a list of those).

    Raises:
        ParameterError: unreadable or invalid TOML, an unknown section or key (named).
    """
    from .robot import Robot
    from .trajectory import pick_and_place_cycle

    p = Path(path)
    doc = _files.read_toml(p, "sweep spec")
    for name in doc:
        if name not in _FILE_SECTIONS:
            raise ParameterError(
                f"{p}: unknown section or key `{name}` (known: {', '.join(_FILE_SECTIONS)})",
                key=name,
            )
    if "sweep" not in doc:
        raise ParameterError(f"{p}: the sweep is empty: no [sweep] table", key="sweep", value=0)
    robot_file = doc.get("robot")
    if robot is not None:
        if not isinstance(robot, Robot):
            raise ParameterError(
                f"robot = {_checks.show(robot)} must be a schoenflies.Robot", key="robot"
            )
    elif robot_file is None:
        robot = Robot.prototype()
    elif isinstance(robot_file, str):
        rp = Path(robot_file)
        robot = Robot.from_toml(rp if rp.is_absolute() else p.parent / rp)
    else:
        raise ParameterError(f"{p}: robot must be a file name, got {robot_file!r}", key="robot")

    def table(name: str) -> dict[str, Any]:
        t = doc.get(name, {})
        if not isinstance(t, Mapping):
            raise ParameterError(f"{p}: [{name}] must be a table", key=name)
        return dict(t)

    targs = table("trajectory")
    for k in targs:
        if k not in (*TRAJECTORY_KEYS, "centre", "cycles", "sample_rate", "dt"):
            raise ParameterError(
                f"{p}: unknown key `trajectory.{k}` (arguments of pick_and_place_cycle: "
                f"{', '.join(TRAJECTORY_KEYS)}, centre, cycles, sample_rate, dt)",
                key=f"trajectory.{k}",
            )
    try:
        trajectory = pick_and_place_cycle(**targs, robot=robot)
    except ParameterError as e:
        raise ParameterError(f"{p}: [trajectory] {e}", key=f"trajectory.{e.key}") from None
    cargs = table("controller")
    law = cargs.pop("law", "ComputedTorque")
    if law not in _LAWS:
        raise ParameterError(
            f"{p}: controller.law = {law!r}: expected one of {', '.join(_LAWS)}",
            key="controller.law",
        )
    cls = law_classes()[_LAW_NAMES[law]]
    known = [f.name for f in dataclasses.fields(cls)]
    for k in cargs:
        if k not in known:
            raise ParameterError(
                f"{p}: unknown key `controller.{k}` ({law} fields: {', '.join(known)})",
                key=f"controller.{k}",
            )
    try:
        controller = cls(**cargs)
    except TypeError as e:
        raise ParameterError(f"{p}: [controller] {e}", key="controller") from None
    sim = table("simulate")
    for k in sim:
        if k not in SIMULATE_KEYS:
            raise ParameterError(
                f"{p}: unknown key `simulate.{k}` (options: {', '.join(SIMULATE_KEYS)})",
                key=f"simulate.{k}",
            )
    return SweepSpec(robot, trajectory, controller, sim, doc["sweep"], str(p))
