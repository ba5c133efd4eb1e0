"""Robot description: the TOML format, its schema and its checks.

A robot file is SI throughout (m, rad, kg, kg m^2, N m, s); every key is documented below
and carries its unit in the comment written by :func:`dump_toml`. The structure (sections,
keys, types, list lengths) is checked here; the values (positive lengths, non-negative
masses, assembly of the geometry) are checked by the core, and both raise
:class:`~schoenflies.errors.ParameterError` naming the key.

In memory, parameters are a flat dict of dotted keys (``"geometry.b"``, ``"limb.tilt"`` with
one value per limb, ...), the form the native core takes.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ParameterError

__all__ = ["SCHEMA", "Key", "dump_toml", "flat_to_nested", "load_toml", "nested_to_flat"]


@dataclass(frozen=True)
class Key:
    """One parameter: dotted name, kind, unit and meaning."""

    name: str
    # "float", "str", "float4" (one per joint); per-limb: "point", "limb_float", "limb_bool"
    kind: str
    unit: str
    doc: str

    @property
    def section(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def leaf(self) -> str:
        return self.name.split(".", 1)[1]


SCHEMA: tuple[Key, ...] = (
    Key("geometry.b", "float", "m", "proximal arm length b = |B_i - A_i|"),
    Key("geometry.l", "float", "m", "distal link length l = |C_i - B_i|"),
    Key("geometry.r", "float", "m", "radius of the platform joints C_i about the platform centre"),
    Key("geometry.h", "float", "m/rev", "screw lead h: sub-platform travel per end-effector turn"),
    Key("geometry.z0", "float", "m", "height of the upper sub-platform joints at phi = 0"),
    Key(
        "geometry.working_mode", "str", "-", "IK branch per limb, e.g. '-+-+' (docs/kinematics.md)"
    ),
    Key("limb.base", "point", "m", "centre A_i of the actuated joint"),
    Key("limb.pan", "limb_float", "rad", "arm frame rotation about z: R_i = Rz(pan) Ry(tilt)"),
    Key(
        "limb.tilt", "limb_float", "rad", "arm frame rotation about y; actuated axis u_i = R_i e_z"
    ),
    Key("limb.attach_angle", "limb_float", "rad", "angle g_i of C_i about the platform centre"),
    Key("limb.upper", "limb_bool", "-", "true if the limb ends on the upper sub-platform"),
    Key("inertia.arm_mass", "float", "kg", "proximal arm mass m_b"),
    Key("inertia.arm_inertia", "float", "kg m^2", "arm inertia about its actuated axis (rigid)"),
    Key("inertia.arm_com", "float", "m", "arm centre of mass: distance from A_i (rigid)"),
    Key("inertia.rotor_inertia", "float", "kg m^2", "actuator inertia reflected to the joint"),
    Key("inertia.distal_mass", "float", "kg", "one distal parallelogram, both rods (m_l = half)"),
    Key("inertia.upper_mass", "float", "kg", "upper sub-platform mass m_pu"),
    Key("inertia.lower_mass", "float", "kg", "lower sub-platform mass m_pl"),
    Key(
        "inertia.ee_mass", "float", "kg", "end effector: moves with the lower sub-platform (rigid)"
    ),
    Key("inertia.ee_inertia", "float", "kg m^2", "end-effector inertia about z (rigid)"),
    Key("inertia.payload", "float", "kg", "payload carried by the end effector"),
    Key("inertia.payload_inertia", "float", "kg m^2", "payload inertia about z (rigid)"),
    Key("inertia.gravity", "float", "m/s^2", "gravitational acceleration, along -z"),
    Key("friction.viscous", "float4", "N m s/rad", "viscous friction per joint (plant)"),
    Key("friction.coulomb", "float4", "N m", "Coulomb friction per joint (plant, tanh-smoothed)"),
    Key("friction.velocity_scale", "float", "rad/s", "speed scale of the tanh Coulomb law"),
    Key("limits.theta_min", "float4", "rad", "lower joint limit per joint"),
    Key("limits.theta_max", "float4", "rad", "upper joint limit per joint"),
    Key("limits.torque_max", "float4", "N m", "actuator peak torque per joint"),
    Key("limits.arm_clearance", "float", "m", "smallest allowed distance between two arm axes"),
    Key(
        "singularity.characteristic_length",
        "float",
        "m",
        "length L that makes phi commensurate with positions",
    ),
    Key(
        "singularity.parallel_threshold",
        "float",
        "-",
        "smallest |det(J_x diag(1,1,1,1/L))| / l^4 allowed",
    ),
    Key("singularity.serial_threshold", "float", "-", "smallest |J_theta,ii| / (b l) allowed"),
)

_BY_NAME = {k.name: k for k in SCHEMA}
_SECTIONS = ("geometry", "inertia", "friction", "limits", "singularity")
N_LIMBS = 4


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{where} must be a number, got {value!r}", key=where, value=value)
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError(f"{where} = {x} must be finite", key=where, value=x)
    return x


def _check_value(key: Key, value: Any, where: str) -> Any:
    if key.kind in ("float", "limb_float"):
        return _number(value, where)
    if key.kind == "str":
        if not isinstance(value, str):
            raise ParameterError(f"{where} must be a string, got {value!r}", key=where, value=value)
        return value
    if key.kind == "limb_bool":
        if not isinstance(value, bool):
            raise ParameterError(
                f"{where} must be true or false, got {value!r}", key=where, value=value
            )
        return value
    if key.kind == "point":
        if not isinstance(value, list | tuple) or len(value) != 3:
            raise ParameterError(
                f"{where} must be a point [x, y, z] in m, got {value!r}", key=where, value=value
            )
        return [_number(v, f"{where}[{j}]") for j, v in enumerate(value)]
    if key.kind == "float4":
        if not isinstance(value, list | tuple) or len(value) != N_LIMBS:
            raise ParameterError(
                f"{where} must be a list of 4 values (one per joint), got {value!r}",
                key=where,
                value=value,
            )
        return [_number(v, f"{where}[{j}]") for j, v in enumerate(value)]
    raise AssertionError(key.kind)  # pragma: no cover


def nested_to_flat(doc: Mapping[str, Any], source: str = "robot") -> dict[str, Any]:
    """A parsed TOML document -> the flat dict of dotted keys, structure checked.

    ``source`` names the file in error messages.
    """
    if not isinstance(doc, Mapping):
        raise ParameterError(
            f"{source}: a robot description is a table of sections, got {type(doc).__name__}",
            key="robot",
        )
    flat: dict[str, Any] = {}
    for name in doc:
        if name not in (*_SECTIONS, "limb"):
            raise ParameterError(
                f"{source}: unknown section or key `{name}` (known: {', '.join(_SECTIONS)}, limb)",
                key=name,
            )
    for section in _SECTIONS:
        table = doc.get(section)
        if not isinstance(table, Mapping):
            raise ParameterError(f"{source}: missing section [{section}]", key=section)
        keys = [k for k in SCHEMA if k.section == section]
        known = {k.leaf for k in keys}
        for leaf in table:
            if leaf not in known:
                raise ParameterError(
                    f"{source}: unknown key `{section}.{leaf}` (known: {', '.join(sorted(known))})",
                    key=f"{section}.{leaf}",
                )
        for k in keys:
            if k.leaf not in table:
                raise ParameterError(f"{source}: missing key `{k.name}` [{k.unit}]", key=k.name)
            flat[k.name] = _check_value(k, table[k.leaf], k.name)
    limbs = doc.get("limb")
    if not isinstance(limbs, list) or len(limbs) != N_LIMBS:
        got = len(limbs) if isinstance(limbs, list) else 0
        raise ParameterError(
            f"{source}: expected 4 [[limb]] tables, got {got}", key="limb", value=got
        )
    limb_keys = [k for k in SCHEMA if k.section == "limb"]
    known = {k.leaf for k in limb_keys}
    for k in limb_keys:
        flat[k.name] = []
    for i, table in enumerate(limbs):
        if not isinstance(table, Mapping):
            raise ParameterError(
                f"{source}: limb {i + 1} must be a table of keys, got {table!r}",
                key="limb",
                limb=i + 1,
            )
        for leaf in table:
            if leaf not in known:
                raise ParameterError(
                    f"{source}: unknown key `limb.{leaf}` in limb {i + 1} "
                    f"(known: {', '.join(sorted(known))})",
                    key=f"limb.{leaf}",
                    limb=i + 1,
                )
        for k in limb_keys:
            where = f"limb[{i + 1}].{k.leaf}"
            if k.leaf not in table:
                raise ParameterError(
                    f"{source}: missing key `{k.leaf}` in limb {i + 1} [{k.unit}]",
                    key=k.name,
                    limb=i + 1,
                )
            flat[k.name].append(_check_value(k, table[k.leaf], where))
    return flat


def flat_to_nested(flat: Mapping[str, Any]) -> dict[str, Any]:
    """The flat dict of dotted keys -> the TOML document structure."""
    doc: dict[str, Any] = {s: {} for s in _SECTIONS}
    limbs: list[dict[str, Any]] = [{} for _ in range(N_LIMBS)]
    for k in SCHEMA:
        v = flat[k.name]
        if k.section == "limb":
            for i in range(N_LIMBS):
                limbs[i][k.leaf] = v[i]
        else:
            doc[k.section][k.leaf] = v
    doc["limb"] = limbs
    return doc


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a robot file -> flat dict (structure checked, values checked later by the core)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ParameterError(f"cannot read robot file {p}: {e.strerror}", key=str(p)) from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{p}: not valid TOML: {e}", key=str(p)) from None
    return nested_to_flat(doc, source=str(p))


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, int):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    raise TypeError(type(v))  # pragma: no cover


def dump_toml(flat: Mapping[str, Any], header: str = "") -> str:
    """Flat dict -> TOML text with the unit and meaning of every key as a comment.

    Floats are written with ``repr`` so :func:`load_toml` reads back exactly the same values.
    """
    lines = [
        "# schoenflies robot description. SI units: m, rad, kg, kg m^2, N m, s.",
        "# Every key is documented in docs/parameters.md.",
    ]
    if header:
        lines += [f"# {h}" for h in header.splitlines()]
    for section in _SECTIONS:
        lines += ["", f"[{section}]"]
        for k in SCHEMA:
            if k.section == section:
                lines.append(f"{k.leaf} = {_fmt(flat[k.name])}  # {k.doc} [{k.unit}]")
    for i in range(N_LIMBS):
        lines += ["", f"[[limb]]  # limb {i + 1}"]
        for k in SCHEMA:
            if k.section == "limb":
                lines.append(f"{k.leaf} = {_fmt(flat[k.name][i])}  # {k.doc} [{k.unit}]")
    return "\n".join(lines) + "\n"


def resolve_key(name: str) -> str:
    """A dotted key, or a leaf name that is unique outside ``limb`` -> the dotted key."""
    if name in _BY_NAME:
        return name
    hits = [k.name for k in SCHEMA if k.leaf == name]
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        raise ParameterError(
            f"parameter name `{name}` is ambiguous: use one of {', '.join(hits)}", key=name
        )
    raise ParameterError(f"unknown parameter `{name}`", key=name)
