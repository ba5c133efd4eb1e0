"""Robot description: TOML format, defaults, round trips and every kind of bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import schoenflies as sf
from schoenflies import _core
from schoenflies.params import SCHEMA, dump_toml, flat_to_nested, markdown


@pytest.mark.parametrize("name", sf.Robot.builtin_names())
def test_robot_files_are_the_core_robots_dumped(name):
    # One prototype (and one I4L robot): the core's; data/<name>.toml is its dump.
    robot = sf.Robot.builtin(name)
    path = sf.Robot.data_file(name)
    assert sf.Robot.from_toml(path) == robot
    assert robot.params == _core.builtin_params(name)
    body = [ln for ln in path.read_text().splitlines() if not ln.startswith("# ")]
    assert body == [ln for ln in dump_toml(robot.params).splitlines() if not ln.startswith("# ")]


def test_every_key_is_required_none_is_filled_in(robot):
    # The schema's `default` documents (the prototype's value); it is never a fallback: a robot
    # without any one key is refused, by the Python loader and by the core's, naming the key.
    flat = robot.params
    for k in SCHEMA:
        doc = robot.to_dict()
        (doc["limb"][2] if k.per_limb else doc[k.section]).pop(k.leaf)
        with pytest.raises(sf.ParameterError, match="missing key") as ei:
            sf.Robot.from_dict(doc)
        assert ei.value.key == k.name, (k.name, str(ei.value))
        with pytest.raises(sf.ParameterError) as ei:
            _core.Model({n: v for n, v in flat.items() if n != k.name})
        assert ei.value.key == k.name, (k.name, str(ei.value))


def test_the_schema_s_prototype_column_is_the_shipped_prototype_file(robot):
    # Read independently of the core (tomllib, not the loader): the value the docs show for
    # each key is the one data/prototype.toml holds.
    import tomllib

    doc = tomllib.loads(sf.Robot.data_file("prototype").read_text())
    for k in SCHEMA:
        if k.per_limb:
            value = [limb[k.leaf] for limb in doc["limb"]]
        else:
            value = doc[k.section][k.leaf]
        if k.kind == "mode":
            value = str(value)
        assert value == k.default, (k.name, value, k.default)


def test_docs_parameters_md_is_what_the_schema_prints():
    doc = (Path(__file__).parents[1] / "docs" / "parameters.md").read_text()
    begin, end = "<!-- schema: begin -->\n", "<!-- schema: end -->"
    assert begin in doc and end in doc
    generated = doc.split(begin, 1)[1].split(end, 1)[0]
    assert generated == markdown(), "regenerate with: python -m schoenflies.params"


def test_prototype_follows_the_paper(robot):
    p = robot.params
    q = math.pi / 4
    assert p["limb.base"] == [
        [0.28, 0.114, 0.0],
        [-0.28, 0.114, 0.0],
        [-0.28, -0.114, 0.0],
        [0.28, -0.114, 0.0],
    ]
    assert p["limb.tilt"] == [-q, q, q, -q]
    assert p["limb.attach_angle"] == [(2 * i + 1) * q for i in range(4)]
    assert p["limb.platform"] == ["slider", "carrier", "slider", "carrier"]
    assert p["platform.axis"] == [0.0, 0.0, 1.0]
    assert (p["geometry.b"], p["geometry.l"], p["geometry.r"]) == (0.30, 0.60, 0.10)


def test_toml_round_trip_is_exact(robot, tmp_path):
    path = tmp_path / "r.toml"
    changed = robot.replace({"geometry.b": 0.1 + 0.2, "inertia.payload": 1 / 3})
    changed.to_toml(path)
    back = sf.Robot.from_toml(path)
    assert back == changed
    assert back.params["geometry.b"] == 0.1 + 0.2  # 0.30000000000000004, bit for bit
    assert sf.Robot.from_dict(changed.to_dict()) == changed


def test_every_key_is_documented_with_a_unit(robot):
    text = robot.to_toml()
    for k in SCHEMA:
        assert k.unit and k.doc
        assert f"{k.leaf} = " in text
    doc = Path(__file__).parents[1] / "docs" / "parameters.md"
    body = doc.read_text()
    for k in SCHEMA:
        assert f"`{k.name}`" in body, f"{k.name} missing from docs/parameters.md"


def test_replace_derives_a_validated_copy(robot):
    r2 = robot.replace(payload=0.5)
    assert r2.params["inertia.payload"] == 0.5
    assert robot.params["inertia.payload"] == 1.0
    with pytest.raises(
        sf.ParameterError,
        match=r"parameter `nope` is not a key of any section \(docs/parameters\.md",
    ):
        robot.replace(nope=1.0)
    # A leaf in mm without its section still gets the SI key to write.
    with pytest.raises(
        sf.ParameterError, match=r"write `geometry\.b` in m \(the value in mm / 1000\)"
    ):
        robot.replace(b_mm=300.0)
    with pytest.raises(sf.ParameterError, match=r"inertia\.payload") as ei:
        robot.replace(payload=-1.0)
    assert ei.value.key == "inertia.payload"
    assert ei.value.value == -1.0


def test_the_native_loader_refuses_booleans_as_numbers(robot):
    # Python's True is an int: neither the Python check of a robot dict nor, behind it, the
    # core's own loader (called directly here) may read it as 1.0.
    from schoenflies import _core

    flat = dict(robot.params)
    for key, bad in [
        ("inertia.payload", True),
        ("friction.viscous", [0.02, False, 0.02, 0.02]),
        ("limb.base", [[0.28, 0.114, 0.0]] * 3 + [[True, 0.0, 0.0]]),
    ]:
        with pytest.raises(sf.ParameterError, match="must be a number") as ei:
            sf.Robot({**flat, key: bad})
        assert ei.value.key.startswith(key)  # the Python check names the element too
        with pytest.raises(sf.ParameterError, match="not True/False") as ei:
            _core.Model({**flat, key: bad})
        assert ei.value.key == key


def _write(tmp_path, doc) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(dump_toml_nested(doc))
    return p


def dump_toml_nested(doc) -> str:
    # Write an arbitrary (possibly malformed) document: flat_to_nested's inverse by hand.
    lines = []
    for section, table in doc.items():
        if section == "limb":
            continue
        lines.append(f"[{section}]")
        for k, v in table.items():
            lines.append(f"{k} = {_toml(v)}")
    for limb in doc.get("limb", []):
        lines.append("[[limb]]")
        for k, v in limb.items():
            lines.append(f"{k} = {_toml(v)}")
    return "\n".join(lines) + "\n"


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v)


@pytest.mark.parametrize(
    ("edit", "key", "text"),
    [
        (lambda d: d["geometry"].update(b=-0.3), "geometry.b", "must be positive"),
        (lambda d: d["geometry"].update(l=0.0), "geometry.l", "must be positive"),
        (lambda d: d["geometry"].update(r=float("nan")), "geometry.r", "finite"),
        (lambda d: d["inertia"].update(arm_mass=-0.16), "inertia.arm_mass", "negative"),
        (lambda d: d["inertia"].update(slider_mass=0.0), "inertia.slider_mass", "positive"),
        (lambda d: d["friction"].update(viscous=[0.1, 0.1, 0.1]), "friction.viscous", "4 values"),
        (
            lambda d: d["limits"].update(torque_max=[1.0, 1.0, -1.0, 1.0]),
            "limits.torque_max",
            "positive",
        ),
        (lambda d: d["geometry"].update(working_mode="-+-"), "geometry.working_mode", "four"),
        (lambda d: d["geometry"].update(bee=1.0), "geometry.bee", "is not a key of [geometry]"),
        (lambda d: d["geometry"].update(bb=1.0), "geometry.bb", "did you mean `geometry.b`"),
        (lambda d: d["geometry"].update(h=0.05), "geometry.h", "renamed to `platform.lead`"),
        (lambda d: d["limb"][0].update(upper=True), "limb.upper", 'platform = "slider"'),
        (lambda d: d["geometry"].update(l_mm=600.0), "geometry.l_mm", "write `geometry.l` in m"),
        (
            lambda d: d["geometry"].update(l=600.0),
            "geometry.l",
            "outside (0, 5] m; robot files are SI: if that was 600 mm, write 0.6",
        ),
        (lambda d: d["geometry"].update(b="0.3 m"), "geometry.b", "write the number alone"),
        (lambda d: d["platform"].pop("lead"), "platform.lead", "missing key"),
        (lambda d: d["platform"].update(kind="arc"), "platform.kind", "'translating'"),
        (lambda d: d["platform"].update(axis=[0.0, 1.0, 1.0]), "platform.axis", "unit vector"),
        (lambda d: d["platform"].update(phi_max=-1.0), "platform.phi_max", "must not be negative"),
        (lambda d: d.pop("friction"), "friction", "missing section"),
        (lambda d: d.update(extra={"a": 1}), "extra", "[extra] is not a section of a robot file"),
        (lambda d: d["limb"].pop(), "limb", "expected 4 [[limb]]"),
        (lambda d: d["limb"][2].update(tilt="45deg"), "limb[3].tilt", "must be a number"),
        (lambda d: d["limb"][1].update(base=[0.1, 0.2]), "limb[2].base", "point"),
        (lambda d: d["limb"][0].pop("platform"), "limb.platform", "missing key `platform`"),
        (lambda d: d["limb"][1].update(platform="upper"), "limb[2].platform", "'slider'"),
        (
            lambda d: [x.update(platform="carrier") for x in d["limb"]],
            "limb.platform",
            "at least one limb must end on each sub-platform",
        ),
        (lambda d: d["platform"].update(lead=0.0), "platform.lead", "non-zero"),
        (lambda d: d["geometry"].update(b=0.15, l=0.05), "geometry", "cannot assemble"),
        (lambda d: d["inertia"].update(arm_com=0.31), "inertia.arm_com", "beyond the elbow"),
        (lambda d: d["inertia"].update(arm_inertia=1e-5), "inertia.arm_inertia", "parallel-axis"),
        (
            lambda d: d["limits"].update(theta_max=[3.0, 3.0, -4.0, 3.0]),
            "limits.theta_max",
            "greater than",
        ),
    ],
)
def test_bad_robot_files_name_the_key(robot, tmp_path, edit, key, text):
    doc = robot.to_dict()
    edit(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(sf.ParameterError) as ei:
        sf.Robot.from_toml(path)
    msg = str(ei.value)
    assert text in msg, msg
    assert ei.value.key == key, (ei.value.key, msg)
    assert isinstance(ei.value, ValueError)


def test_unknown_key_is_said_once_with_the_nearest_key_or_the_sections_keys(tmp_path):
    """A misspelt key of a robot file: one plain sentence, through the command line too (it
    said "unknown key ...: is not a known key ... (known: ...)", twice over)."""
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_text("[geometry]\nlink_lenght = 0.3\n")
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "from schoenflies.cli import main; main()",
            "params",
            "show",
            "--robot",
            str(bad),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (
        f"error: {bad}: `geometry.link_lenght` is not a key of [geometry] "
        "(its keys: b, l, r, working_mode)\n"
    )
    doc = sf.Robot.prototype().to_dict()
    doc["inertia"]["paylod"] = doc["inertia"].pop("payload")
    with pytest.raises(sf.ParameterError) as ei:
        sf.Robot.from_toml(_write(tmp_path, doc))
    msg = str(ei.value)
    assert msg.endswith(
        "`inertia.paylod` is not a key of [inertia]; did you mean `inertia.payload`?"
    )
    for m in (msg, proc.stderr):
        m = m.split(".toml: ", 1)[1]  # the words after the file's path
        assert "unknown" not in m and "known" not in m and m.count("not a key") == 1, m


def test_unreadable_and_invalid_toml(tmp_path):
    with pytest.raises(sf.ParameterError, match="cannot read robot file"):
        sf.Robot.from_toml(tmp_path / "missing.toml")
    p = tmp_path / "broken.toml"
    p.write_text("[geometry\nb = 1")
    with pytest.raises(sf.ParameterError, match="not valid TOML"):
        sf.Robot.from_toml(p)


def test_dump_is_loadable_for_the_prototype(robot, tmp_path):
    text = dump_toml(robot.params)
    assert flat_to_nested(robot.params)["limb"][0]["platform"] == "slider"
    p = tmp_path / "p.toml"
    p.write_text(text)
    assert sf.Robot.from_toml(p).params == robot.params
    assert np.isfinite(sf.Robot.from_toml(p).home).all()
