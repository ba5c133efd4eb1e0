"""Robot description: the TOML format, read and written through the core's one schema.

The schema (key, type, unit, range, doc, default) is defined once, in the core
(``crates/schoenflies/src/params/schema.rs``); :data:`SCHEMA` is that table. A robot file is
SI throughout (m, rad, kg, kg m^2, N m, s); :func:`dump_toml` writes the unit and meaning of
every key as a comment, and ``docs/parameters.md`` is :func:`markdown` (a test keeps them
equal). Here the file's structure is checked (sections, keys, types, list lengths), with errors
that name the key and say how to fix it (unknown keys get the nearest known one, keys of
earlier versions their replacement, ``*_mm`` keys the SI form); the core checks the values
against the schema's ranges (a length given in mm gets its SI value suggested) and the relations
between them. Both raise :class:`~schoenflies.errors.ParameterError` naming the key.

In memory, parameters are a flat dict of dotted keys (``"geometry.b"``, ``"limb.tilt"`` with
one value per limb, ...), the form the native core takes.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import _checks, _core, _files
from .errors import ParameterError

__all__ = [
    "OPTIONAL_SECTIONS",
    "RENAMED",
    "SCHEMA",
    "SECTIONS",
    "Key",
    "check_flat",
    "dump_toml",
    "flat_to_nested",
    "load_toml",
    "markdown",
    "nested_to_flat",
    "resolve_key",
]

N_LIMBS = 4


@dataclass(frozen=True)
class Key:
    """One parameter of the core's schema: dotted name, kind, unit, range, meaning, and
    ``default``, the built-in prototype's value. It documents, it fills nothing in: every key
    of a robot file is required (a missing one is a ``ParameterError`` naming it), so that no
    value of the prototype slips unnoticed into another robot."""

    name: str
    # "real", "per_joint" (4), "vector" (3), "choice", "mode"; per limb: "limb_real",
    # "limb_point", "limb_choice"
    kind: str
    unit: str
    doc: str
    min: float
    max: float
    min_open: bool
    default: Any
    choices: tuple[str, ...] = ()

    @property
    def section(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def leaf(self) -> str:
        return self.name.split(".", 1)[1]

    @property
    def per_limb(self) -> bool:
        return self.kind.startswith("limb_")

    @property
    def range_text(self) -> str:
        """The range as an interval, ``-`` for choices and modes."""
        if self.kind in ("choice", "limb_choice"):
            return ", ".join(f"`{c}`" for c in self.choices)
        if self.kind == "mode":
            return "16 modes"
        lo = "(" if self.min_open else "["
        return f"{lo}{_num(self.min)}, {_num(self.max)}]"


def _num(x: float) -> str:
    if math.isinf(x):
        return "-inf" if x < 0 else "inf"
    return f"{x:g}"


SCHEMA: tuple[Key, ...] = tuple(
    Key(
        name=r["key"],
        kind=r["kind"],
        unit=r["unit"],
        doc=r["doc"],
        min=r["min"],
        max=r["max"],
        min_open=r["min_open"],
        default=r["default"],
        choices=tuple(r["choices"]),
    )
    for r in _core.schema()
)
#: Keys of earlier versions: ``old key -> (new key, how to convert)``.
RENAMED: dict[str, tuple[str, str]] = {old: (new, how) for old, new, how in _core.renamed_keys()}
#: Sections of a robot file, in file order (``limb`` is the array of ``[[limb]]`` tables).
SECTIONS: tuple[str, ...] = tuple(dict.fromkeys(k.section for k in SCHEMA))

#: Sections a robot file may leave out -> the flat keys and values that stand in for them
#: (the core's ``schema::OPTIONAL_SECTIONS``): ``drive`` -> the ideal drive (4 kHz, exact
#: sensing, no delay or noise: what every simulation had before ``[drive]`` existed). A
#: section that is present must have all its keys.
OPTIONAL_SECTIONS: dict[str, dict[str, Any]] = _core.optional_sections()

_BY_NAME = {k.name: k for k in SCHEMA}
_TABLES = tuple(s for s in SECTIONS if s != "limb")


def _unknown(name: str, where: str) -> ParameterError:
    """The error for a key the schema does not know, with what to write instead, said once
    (the core's wording, ``schema::unknown_key_hint``: renamed keys, ``*_mm`` keys, the
    nearest key of the section when one is close, else the section's keys)."""
    return ParameterError(f"{where}: `{name}` {_core.unknown_key_hint(name)}", key=name)


def _number(value: Any, where: str, key: Key) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(
            f"{where} must be a number in {key.unit}, got {_checks.show(value)}"
            + (" (write the number alone, in SI units)" if isinstance(value, str) else ""),
            key=where,
            value=value,
        )
    return _checks.real(where, value, unit=key.unit)


def _list(value: Any, n: int, where: str, what: str) -> list[Any]:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise ParameterError(f"{where} must be {what}, got {value!r}", key=where, value=value)
    return list(value)


def _choice(value: Any, where: str, key: Key) -> str:
    if not isinstance(value, str) or value not in key.choices:
        raise ParameterError(
            f"{where} = {value!r}: expected one of " + ", ".join(repr(c) for c in key.choices),
            key=where,
            value=value,
        )
    return value


def _check_value(key: Key, value: Any, where: str) -> Any:
    kind = key.kind
    if kind in ("real", "limb_real"):
        return _number(value, where, key)
    if kind == "mode":
        if not isinstance(value, str):
            raise ParameterError(
                f'{where} must be a string such as "-+-+", got {value!r}', key=where, value=value
            )
        return value
    if kind in ("choice", "limb_choice"):
        return _choice(value, where, key)
    if kind in ("vector", "limb_point"):
        what = "a unit vector [x, y, z]" if kind == "vector" else f"a point [x, y, z] in {key.unit}"
        v = _list(value, 3, where, what)
        return [_number(x, f"{where}[{j}]", key) for j, x in enumerate(v)]
    if kind == "per_joint":
        v = _list(value, N_LIMBS, where, f"a list of 4 values (one per joint) in {key.unit}")
        return [_number(x, f"{where}[{j}]", key) for j, x in enumerate(v)]
    raise AssertionError(kind)  # pragma: no cover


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
        if name not in SECTIONS:
            if not isinstance(doc[name], Mapping | list):
                # A key above every section (`b = 0.3` before `[geometry]`): the core's hint.
                raise _unknown(str(name), source)
            close = difflib.get_close_matches(name, SECTIONS, n=1)
            hint = (
                f"; did you mean [{close[0]}]?"
                if close
                else f" (its sections: {', '.join(SECTIONS)})"
            )
            raise ParameterError(
                f"{source}: [{name}] is not a section of a robot file{hint}", key=name
            )
    for section in _TABLES:
        table = doc.get(section)
        if table is None and section in OPTIONAL_SECTIONS:
            flat.update(OPTIONAL_SECTIONS[section])
            continue
        if not isinstance(table, Mapping):
            raise ParameterError(f"{source}: missing section [{section}]", key=section)
        keys = [k for k in SCHEMA if k.section == section]
        for leaf in table:
            if f"{section}.{leaf}" not in _BY_NAME:
                raise _unknown(f"{section}.{leaf}", source)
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
            if f"limb.{leaf}" not in _BY_NAME:
                err = _unknown(f"limb.{leaf}", f"{source}, limb {i + 1}")
                err.limb = i + 1
                raise err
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


def check_flat(flat: Mapping[str, Any], source: str = "Robot(params)") -> dict[str, Any]:
    """The flat dict of dotted keys, structure checked as a file's is: an unknown (misspelt)
    key, a missing one, ``True`` for a number or a string for a list is a
    :class:`ParameterError` naming the key, not silently dropped or converted. An optional
    section (:data:`OPTIONAL_SECTIONS`) with none of its keys gets its stand-in, as in a
    file."""
    if not isinstance(flat, Mapping):
        raise ParameterError(
            f"{source}: parameters are a dict of dotted keys, got {type(flat).__name__}",
            key="params",
        )
    for name in flat:
        if not isinstance(name, str) or name not in _BY_NAME:
            raise _unknown(str(name), source)
    out: dict[str, Any] = {}
    flat = dict(flat)
    for stand_in in OPTIONAL_SECTIONS.values():
        if not any(k in flat for k in stand_in):
            flat.update(stand_in)
    for k in SCHEMA:
        if k.name not in flat:
            raise ParameterError(f"{source}: missing key `{k.name}` [{k.unit}]", key=k.name)
        v = flat[k.name]
        if k.per_limb:
            vals = _list(v, N_LIMBS, k.name, f"4 values (one per limb) in {k.unit}")
            out[k.name] = [_check_value(k, x, f"{k.name}[{i}]") for i, x in enumerate(vals)]
        else:
            out[k.name] = _check_value(k, v, k.name)
    return out


def flat_to_nested(flat: Mapping[str, Any]) -> dict[str, Any]:
    """The flat dict of dotted keys -> the TOML document structure."""
    doc: dict[str, Any] = {s: {} for s in _TABLES}
    limbs: list[dict[str, Any]] = [{} for _ in range(N_LIMBS)]
    for k in SCHEMA:
        v = flat[k.name]
        if k.per_limb:
            for i in range(N_LIMBS):
                limbs[i][k.leaf] = v[i]
        else:
            doc[k.section][k.leaf] = v
    doc["limb"] = limbs
    return doc


#: Largest robot file read [bytes] (that of every TOML input, :data:`_files.MAX_TOML_BYTES`).
MAX_FILE_BYTES = _files.MAX_TOML_BYTES


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a robot file -> flat dict (structure checked, values checked later by the core).

    The file must be UTF-8 (a byte-order mark is accepted) and at most
    :data:`MAX_FILE_BYTES`; anything else is a :class:`ParameterError` naming the file and,
    for a bad byte, its line and column."""
    p = Path(path)
    doc = _files.read_toml(p, "robot file")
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
    for section in _TABLES:
        lines += ["", f"[{section}]"]
        for k in SCHEMA:
            if k.section == section:
                lines.append(f"{k.leaf} = {_fmt(flat[k.name])}  # {k.doc} [{k.unit}]")
    for i in range(N_LIMBS):
        lines += ["", f"[[limb]]  # limb {i + 1}"]
        for k in SCHEMA:
            if k.per_limb:
                lines.append(f"{k.leaf} = {_fmt(flat[k.name][i])}  # {k.doc} [{k.unit}]")
    return "\n".join(lines) + "\n"


def markdown() -> str:
    """The key tables of ``docs/parameters.md``, from the schema (one table per section)."""
    out: list[str] = []
    for section in SECTIONS:
        title = "[[limb]]` (four tables, limb 1 first" if section == "limb" else f"[{section}]"
        out += ["", f"### `{title}`" + (")" if section == "limb" else ""), ""]
        out += ["| key | type | unit | range | meaning | prototype's value |"]
        out += ["|---|---|---|---|---|---|"]
        for k in SCHEMA:
            if k.section == section:
                doc = k.doc.replace("|", "\\|")
                out.append(
                    f"| `{k.name}` | {k.kind} | {k.unit} | {k.range_text} | {doc} | "
                    f"`{_fmt(k.default)}` |"
                )
    return "\n".join(out).lstrip("\n") + "\n"


def resolve_key(name: str) -> str:
    """A dotted key, or a leaf name that is unique -> the dotted key."""
    if name in _BY_NAME:
        return name
    hits = [k.name for k in SCHEMA if k.leaf == name]
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        raise ParameterError(
            f"parameter name `{name}` is ambiguous: use one of {', '.join(hits)}", key=name
        )
    raise ParameterError(f"parameter `{name}` {_core.unknown_key_hint(name)}", key=name)


if __name__ == "__main__":  # pragma: no cover - `python -m schoenflies.params`
    print(markdown(), end="")
