"""One vocabulary of the control laws, the core's registry (``_core.laws()``): the Python
dataclasses, the CLI's names, the sweep files' names and ``docs/architecture.md``'s list of the
files a new law touches are derived from it or checked against it here."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
from pathlib import Path

import pytest

import schoenflies as sf
from schoenflies import _core, cli, control

sweep = importlib.import_module("schoenflies.sweep")  # sf.sweep is the function

ROOT = Path(__file__).resolve().parents[1]
LAWS = _core.laws()


def test_the_registry_is_what_control_laws_says() -> None:
    """The two views of the registry agree (``control_laws()`` is the older one)."""
    old = _core.control_laws()
    assert [law["name"] for law in LAWS] == list(old)
    for law in LAWS:
        assert (law["summary"], law["gains"]) == (old[law["name"]][0], old[law["name"]][1])
        assert law["model_based"] == any(g[0] == "lam" for g in law["gains"])
        assert law["friction"] in control.FRICTIONS
    assert len({law["short"] for law in LAWS}) == len(LAWS)


@pytest.mark.parametrize("law", LAWS, ids=[law["name"] for law in LAWS])
def test_every_law_has_its_dataclass_with_the_registry_s_gains(law: dict) -> None:
    """Fields are the registry's gains (plus ``model``, ``friction`` for a model-based law),
    with its defaults (required gains have none), the default compensation, and the units
    the docstring states."""
    cls = control.law_classes()[law["name"]]
    assert cls.law == law["name"] and getattr(sf, cls.__name__) is cls
    assert cls.__name__ in control.__all__ and cls.__name__ in sf.__all__
    fields = {f.name: f for f in dataclasses.fields(cls)}
    extra = {"model", "friction"} if law["model_based"] else set()
    # A law with options beyond its gains (the registry's `options`) has fields for them,
    # declared in `option_fields`, and hands them over by `options()`.
    option_fields = set(getattr(cls, "option_fields", ()))
    assert bool(option_fields) == bool(law["options"]), law["name"]
    assert set(fields) == {g[0] for g in law["gains"]} | extra | option_fields
    for name, _unit, default in law["gains"]:
        f = fields[name]
        if default is None:
            assert f.default is dataclasses.MISSING, name
        else:
            assert f.default == default, name
    if law["model_based"]:
        assert fields["friction"].default == law["friction"]
        assert fields["model"].default == "lumped"
    # The units a docstring states are the registry's (kp, kd at least are stated).
    doc = inspect.getdoc(cls) or ""
    stated = dict(re.findall(r"\b(kp|kd|ki|lam|integral_limit)\b[^\[\n]{0,40}\[([^\]]+)\]", doc))
    assert {"kp", "kd"} <= set(stated), doc
    for name, unit, _ in law["gains"]:
        if name in stated:
            assert stated[name] == unit, (name, stated[name], unit)
    # The gains a built controller hands over are the registry's, by name.
    required = {g[0]: 1.0 for g in law["gains"] if g[2] is None}
    ctrl = cls(**required)
    assert set(ctrl.gains()) <= {g[0] for g in law["gains"]}
    assert set(ctrl.options()) <= {o[0] for o in law["options"]}
    assert ctrl.gain_units() == {g[0]: g[1] for g in law["gains"]}


def test_the_cli_and_sweep_names_are_the_registry_s() -> None:
    assert cli._CONTROLLERS == tuple(law["short"] for law in LAWS)
    for law in LAWS:
        assert law["short"] in cli._CONTROLLER_HELP
    classes = control.law_classes()
    assert sweep._LAWS == tuple(classes[law["name"]].__name__ for law in LAWS)
    paper = {g[0]: g[2] for g in LAWS[0]["gains"]}
    assert LAWS[0]["name"] == "computed_torque"
    assert (paper["kp"], paper["kd"], paper["lam"]) == (955.0, 1000.0, 0.5)
    assert cli._PAPER == paper
    assert sf.report.PAPER["kp"] == 955.0 and sf.report.PAPER["kd"] == 1000.0


def test_each_cli_name_builds_its_law_with_the_defaults() -> None:
    """The CLI's controller of each short name: the registry's law, its defaults for the
    computed-torque laws and the paper's bandwidth on torque for the PD laws."""
    robot = sf.Robot.prototype()
    kp_eq, kd_eq = control.torque_gains(robot, 955.0, 1000.0)
    for law in LAWS:
        c = cli._controller(law["short"], None, None, 0.5, "rigid", robot)
        assert c.law == law["name"]
        defaults = {g[0]: g[2] for g in law["gains"]}
        if defaults["kp"] is None:
            assert (c.kp, c.kd) == pytest.approx((kp_eq, kd_eq), rel=1e-15)
        else:
            assert (c.kp, c.kd) == (defaults["kp"], defaults["kd"])
        if law["model_based"]:
            assert c.model == "rigid"
            assert c.lam == (0.5 if law["friction"] != "none" else 0.0)
            # Without --lam: the law's own default.
            d = cli._controller(law["short"], None, None, None, "rigid", robot)
            assert d.lam == (defaults["lam"] if law["friction"] != "none" else 0.0)
    assert cli._controller("ct", None, None, 0.5, "lumped", robot) == sf.ComputedTorque()
    assert cli._controller("ct", None, None, None, "lumped", robot) == sf.ComputedTorque()
    act = cli._controller("act", None, None, None, "rigid", robot, adapt="base")
    assert act == sf.AdaptiveComputedTorque(model="rigid", adapt="base")
    with pytest.raises(sf.ParameterError, match="--adapt applies to --controller act"):
        cli._controller("ct", None, None, None, "lumped", robot, adapt="base")
    with pytest.raises(sf.ParameterError, match="--ki applies to --controller pidct"):
        cli._controller("pd", 1.0, 1.0, 0.5, "lumped", robot, ki=1.0)


def _names_every_law(text: str) -> bool:
    names = [law["name"] for law in LAWS]
    classes = [c.__name__ for c in control.law_classes().values()]

    def has(w: str) -> bool:
        return re.search(rf"(?<!\w){re.escape(w)}(?!\w)", text) is not None

    return all(map(has, names)) or all(map(has, classes))


def test_architecture_lists_the_files_that_name_every_law() -> None:
    """A new law edits the files that name every law today: the list in
    ``docs/architecture.md`` is that set, found by searching the sources."""
    sources = [
        *ROOT.glob("crates/*/src/**/*.rs"),
        *ROOT.glob("python/schoenflies/**/*.py"),
        *ROOT.glob("python/schoenflies/*.pyi"),
        *ROOT.glob("include/*.h"),
    ]
    found = {
        p.relative_to(ROOT).as_posix() for p in sources if _names_every_law(p.read_text("utf-8"))
    }
    doc = (ROOT / "docs" / "architecture.md").read_text("utf-8")
    section = doc.split("## Adding a control law", 1)[1].split("\n## ", 1)[0]
    listed_text = section.split("The source files that name every registered law", 1)[1]
    listed = set(re.findall(r"`((?:crates|python|include)/[^`]+)`", listed_text))
    assert found == listed, f"name every law: {sorted(found)}; docs list {sorted(listed)}"
    # The walk-through's files exist, and the new-law steps name the two core files.
    for path in re.findall(r"`((?:crates|python|include|docs)/[^`*]+\.(?:rs|py|md))`", section):
        if "my_law" not in path:
            assert (ROOT / path).exists(), path
    assert "control/mod.rs" in section and "python/schoenflies/control.py" in section
