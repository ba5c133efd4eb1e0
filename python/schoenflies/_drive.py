"""The drive of a run: the robot file's ``[drive]`` section, made ideal or overridden by a dict
and by :func:`~schoenflies.simulate`'s single options (``docs/simulation.md``, "Drive").

Precedence, lowest first: the base (``drive="robot"``: the robot's section; ``"ideal"``: the
robot's control rate with exact sensing, no delay, no noise), then a dict's entries
(``drive={...}``: leaf keys of ``[drive]`` over the robot's section), then the single
options given explicitly (``control_rate=``, ``encoder_counts=``, ...). The drive of the
base and the dict is checked by the core (``_core.check_drive``: the schema's rows, whole counts
and delays, the filtered estimator's cutoff below Nyquist, continuous time), the one home of
those rules; its errors name ``drive.<key>``. The single options are checked by the core's run
configuration when the run starts, naming the option.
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


def resolve(
    robot_drive: Mapping[str, Any],
    drive: Any,
    explicit: Mapping[str, Any],
    *,
    continuous: bool = False,
) -> tuple[dict[str, Any], str]:
    """The run's drive (leaf -> value) and its source (``"robot"``, ``"ideal"`` or
    ``"dict"``), from the robot's section, ``drive`` and the explicit single options
    ``explicit`` (``[drive]`` leaf -> value). In ``continuous`` time the base is the ideal
    drive (continuous time has no sampled drive), and a dict entry that needs a control rate
    is refused naming it."""
    base = dict(robot_drive)
    if isinstance(drive, str):
        if drive not in SOURCES:
            raise ParameterError(
                f"drive = {drive!r}: expected 'robot', 'ideal' or a dict of [drive] keys",
                key="drive",
                value=drive,
            )
        source = drive
    elif isinstance(drive, Mapping):
        source = "dict"
    else:
        raise ParameterError(
            f"drive = {drive!r}: expected 'robot', 'ideal' or a dict of [drive] keys",
            key="drive",
        )
    if continuous and source == "robot":
        source = "ideal"
    if source == "ideal" or continuous:
        ideal = _core.optional_sections()["drive"]
        base = {k.split(".", 1)[1]: v for k, v in ideal.items()} | {
            "control_rate": base["control_rate"],
            "velocity_cutoff": base["velocity_cutoff"],
        }
    if isinstance(drive, Mapping):
        for leaf, value in drive.items():
            if not isinstance(leaf, str) or leaf.removeprefix("drive.") not in _ROWS:
                hint = _core.unknown_key_hint(f"drive.{str(leaf).removeprefix('drive.')}")
                raise ParameterError(
                    f"drive key `{leaf}` {hint}",
                    key=f"drive.{leaf}",
                )
            base[leaf.removeprefix("drive.")] = value
    _core.check_drive(base, continuous)
    out = {leaf: _normal(leaf, base[leaf]) for leaf in _ROWS}
    out.update(explicit)
    return out, source


def _normal(leaf: str, value: Any) -> Any:
    """A checked drive value as the run records it: whole counts and delays as int, the
    estimator as its name, the rest as float."""
    if _ROWS[leaf].kind == "choice":
        return value
    return int(value) if leaf in _WHOLE else float(value)
