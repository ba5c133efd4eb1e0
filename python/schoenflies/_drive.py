"""The drive of a run: the robot file's ``[drive]`` section, made ideal or overridden by a dict
and by :func:`~schoenflies.simulate`'s single options (``docs/simulation.md``, "Drive").

Precedence, lowest first: the base (``drive="robot"``: the robot's section; ``"ideal"``: the
robot's control rate with exact sensing, no delay, no noise), then a dict's entries
(``drive={...}``: leaf keys of ``[drive]`` over the robot's section), then the single
options given explicitly (``control_rate=``, ``encoder_counts=``, ...). Every value is checked
against its schema row (the core's ranges and units) and the section's relations (whole counts
and delays, the filter's cutoff below Nyquist); the errors name the key.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from . import _core
from .errors import ParameterError
from .params import SCHEMA, Key

__all__ = ["FROM_DRIVE", "OPTION_LEAF", "resolve"]


class _FromDrive:
    """The default of simulate's drive options: "not given, take the drive's value"."""

    _instance: _FromDrive | None = None

    def __new__(cls) -> _FromDrive:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "FROM_DRIVE"

    def __reduce__(self) -> str:
        return "FROM_DRIVE"


#: The default of :func:`simulate`'s drive options: the value comes from the run's drive.
FROM_DRIVE = _FromDrive()

#: simulate's single options -> the ``[drive]`` leaf each overrides.
OPTION_LEAF: dict[str, str] = {
    "control_rate": "control_rate",
    "encoder_counts": "encoder_counts",
    "velocity_estimator": "velocity_estimator",
    "velocity_cutoff": "velocity_cutoff",
    "sensor_delay": "sensor_delay",
    "angle_noise": "angle_noise",
    "delay": "computation_delay",
    "torque_noise": "torque_noise",
}

_ROWS: dict[str, Key] = {k.leaf: k for k in SCHEMA if k.section == "drive"}
_WHOLE = ("encoder_counts", "sensor_delay", "computation_delay")
SOURCES = ("robot", "ideal")


def _num(x: float) -> str:
    return f"{x:g}"


def check_value(leaf: str, value: Any, where: str) -> Any:
    """One value of ``drive.<leaf>`` against its schema row; the error names ``where``."""
    k = _ROWS[leaf]
    if k.kind == "choice":
        if not isinstance(value, str) or value not in k.choices:
            raise ParameterError(
                f"{where} = {value!r}: expected one of {', '.join(map(repr, k.choices))}",
                key=where,
                value=value,
            )
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        try:
            import numpy as np

            ok = isinstance(value, np.integer | np.floating) and not isinstance(value, np.bool_)
        except ImportError:  # pragma: no cover
            ok = False
        if not ok:
            raise ParameterError(
                f"{where} = {value!r}: must be a number [{k.unit}]", key=where, value=value
            )
    x = float(value)
    inside = (x > k.min if k.min_open else x >= k.min) and x <= k.max
    if not inside or x != x:
        lo = "(" if k.min_open else "["
        raise ParameterError(
            f"{where} = {x:g} {k.unit}: outside {lo}{_num(k.min)}, {_num(k.max)}] {k.unit}",
            key=where,
            value=x,
        )
    if leaf in _WHOLE and x != int(x):
        raise ParameterError(
            f"{where} = {x:g}: must be a whole number [{k.unit}]", key=where, value=x
        )
    if leaf == "encoder_counts" and 0 < x < 4:
        raise ParameterError(
            f"{where} = {x:g}: must be 0 (exact angles) or >= 4 counts/rev",
            key=where,
            value=x,
        )
    return x


def resolve(
    robot_drive: Mapping[str, Any], drive: Any, explicit: Mapping[str, Any]
) -> tuple[dict[str, Any], str]:
    """The run's drive (leaf -> value) and its source (``"robot"``, ``"ideal"`` or
    ``"dict"``), from the robot's section, ``drive`` and the explicit single options
    ``explicit`` (``[drive]`` leaf -> value, already checked by simulate)."""
    base = dict(robot_drive)
    if isinstance(drive, str):
        if drive not in SOURCES:
            raise ParameterError(
                f"drive = {drive!r}: expected 'robot', 'ideal' or a dict of [drive] keys",
                key="drive",
                value=drive,
            )
        source = drive
        if drive == "ideal":
            ideal = _core.optional_sections()["drive"]
            base = {k.split(".", 1)[1]: v for k, v in ideal.items()} | {
                "control_rate": base["control_rate"],
                "velocity_cutoff": base["velocity_cutoff"],
            }
    elif isinstance(drive, Mapping):
        source = "dict"
        for leaf, value in drive.items():
            if not isinstance(leaf, str) or leaf.removeprefix("drive.") not in _ROWS:
                hint = _core.unknown_key_hint(f"drive.{str(leaf).removeprefix('drive.')}")
                raise ParameterError(
                    f"drive key `{leaf}` {hint} (the keys of [drive]: {', '.join(_ROWS)})",
                    key=f"drive.{leaf}",
                )
            leaf = leaf.removeprefix("drive.")
            base[leaf] = check_value(leaf, value, f"drive.{leaf}")
    else:
        raise ParameterError(
            f"drive = {drive!r}: expected 'robot', 'ideal' or a dict of [drive] keys",
            key="drive",
        )
    base.update(explicit)
    return base, source


def check_nyquist(d: Mapping[str, Any], rate: float | None) -> None:
    """The filtered estimator's cutoff below the Nyquist frequency of the control rate."""
    if rate is None or d["velocity_estimator"] != "filtered":
        return
    if not d["velocity_cutoff"] < 0.5 * rate:
        raise ParameterError(
            f"velocity_cutoff = {d['velocity_cutoff']:g} Hz: the filtered estimator's cutoff must "
            f"be below the Nyquist frequency control_rate / 2 = {0.5 * rate:g} Hz: give a lower "
            "velocity_cutoff, another velocity_estimator, or drive='ideal'",
            key="velocity_cutoff",
            value=d["velocity_cutoff"],
        )
