"""The drive in the robot file (``[drive]``) and ``simulate(..., drive=...)``: the schema's
rows, old files without the section, bad values named by key, the precedence of explicit
options over a dict over the robot's section, and "ideal" equal to exact options bit for bit."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

import schoenflies as sf
from schoenflies import _core
from schoenflies.cli import app
from schoenflies.params import OPTIONAL_SECTIONS, SCHEMA

DRIVE_KEYS = [k for k in SCHEMA if k.section == "drive"]
LOGS = ("theta", "theta_dot", "tau", "pose")


@pytest.fixture(scope="module")
def cycle(robot_module):
    return sf.pick_and_place_cycle(cpm=240.0, robot=robot_module)


@pytest.fixture(scope="module")
def robot_module():
    return sf.Robot.prototype()


def same(a, b):
    for name in LOGS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_the_schema_has_the_drive_section_with_units():
    assert [k.leaf for k in DRIVE_KEYS] == [
        "control_rate",
        "encoder_counts",
        "velocity_estimator",
        "velocity_cutoff",
        "sensor_delay",
        "computation_delay",
        "torque_noise",
        "angle_noise",
    ]
    units = {k.leaf: k.unit for k in DRIVE_KEYS}
    assert units["control_rate"] == "Hz" and units["torque_noise"] == "N m"
    assert units["encoder_counts"] == "counts/rev" and units["sensor_delay"] == "periods"
    assert sf.params.SECTIONS.index("drive") == sf.params.SECTIONS.index("limb") - 1
    # Both built-in robots: the typical drive, round trip through their files.
    for name in sf.Robot.builtin_names():
        p = _core.builtin_params(name)
        assert p["drive.encoder_counts"] == 2**17 and p["drive.velocity_estimator"] == "filtered"
        assert p["drive.computation_delay"] == 1 and p["drive.torque_noise"] == 0.05
        back = sf.Robot.from_toml(sf.Robot.data_file(name))
        assert {k: v for k, v in back.params.items() if k.startswith("drive.")} == {
            k: v for k, v in p.items() if k.startswith("drive.")
        }


def test_an_old_file_without_drive_gets_the_ideal_drive_and_a_partial_one_is_refused(
    robot_module, tmp_path
):
    doc = robot_module.to_dict()
    doc.pop("drive")
    old = sf.Robot.from_dict(doc)
    ideal = OPTIONAL_SECTIONS["drive"]
    assert {k: old.params[k] for k in ideal} == ideal
    assert ideal["drive.control_rate"] == 4000.0 and ideal["drive.encoder_counts"] == 0
    # The same through a file and through a flat dict.
    path = tmp_path / "old.toml"
    text = robot_module.to_toml()
    start = text.index("[drive]")
    end = text.index("\n\n", start) + 2
    path.write_text(text[:start] + text[end:])
    assert sf.Robot.from_toml(path) == old
    flat = {k: v for k, v in robot_module.params.items() if not k.startswith("drive.")}
    assert sf.Robot(flat) == old
    # A section that is present must be whole.
    doc = robot_module.to_dict()
    doc["drive"].pop("torque_noise")
    with pytest.raises(sf.ParameterError, match="missing key") as ei:
        sf.Robot.from_dict(doc)
    assert ei.value.key == "drive.torque_noise"


BAD = [
    ("control_rate", 0.0),
    ("control_rate", 2.0e6),
    ("encoder_counts", -4.0),
    ("encoder_counts", 2.0),
    ("encoder_counts", 4096.5),
    ("velocity_estimator", "kalman"),
    ("velocity_cutoff", 0.0),
    ("velocity_cutoff", 2500.0),  # above Nyquist of 4 kHz
    ("sensor_delay", 0.5),
    ("sensor_delay", 20000.0),
    ("computation_delay", -1.0),
    ("computation_delay", 1.5),
    ("torque_noise", -0.1),
    ("angle_noise", math.nan),
]


@pytest.mark.parametrize(("leaf", "value"), BAD)
def test_a_bad_drive_value_in_a_robot_file_names_the_key(robot_module, leaf, value):
    doc = robot_module.to_dict()
    doc["drive"][leaf] = value
    with pytest.raises(sf.ParameterError) as ei:
        sf.Robot.from_dict(doc)
    assert ei.value.key == f"drive.{leaf}", str(ei.value)
    assert f"drive.{leaf}" in str(ei.value)


@pytest.mark.parametrize(("leaf", "value"), BAD)
def test_a_bad_drive_dict_value_names_the_key(robot_module, cycle, leaf, value):
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot_module, cycle, drive={leaf: value})
    assert ei.value.key in (f"drive.{leaf}", leaf), str(ei.value)


def test_a_drive_dict_with_an_unknown_key_gets_the_nearest(robot_module, cycle):
    with pytest.raises(sf.ParameterError, match=r"did you mean `drive\.encoder_counts`") as ei:
        sf.simulate(robot_module, cycle, drive={"encoder_count": 4096})
    assert ei.value.key == "drive.encoder_count"
    with pytest.raises(sf.ParameterError, match="'robot', 'ideal'") as ei:
        sf.simulate(robot_module, cycle, drive="real")
    assert ei.value.key == "drive"
    # The cutoff is checked against the run's control rate too (explicit or the drive's).
    with pytest.raises(sf.ParameterError, match="Nyquist") as ei:
        sf.simulate(robot_module, cycle, control_rate=700.0)
    assert ei.value.key == "velocity_cutoff"


def test_ideal_is_the_old_exact_defaults_bit_for_bit(robot_module, cycle):
    ideal = sf.simulate(robot_module, cycle, drive="ideal")
    exact = sf.simulate(
        robot_module,
        cycle,
        control_rate=4000.0,
        encoder_counts=None,
        velocity_estimator="exact",
        sensor_delay=0,
        angle_noise=0.0,
        delay=0,
        torque_noise=0.0,
    )
    same(ideal, exact)
    assert ideal.options["drive_source"] == "ideal" and exact.options["drive_source"] == "robot"
    assert ideal.options["drive"] == exact.options["drive"]
    # A robot file without [drive] runs as before: the ideal drive by default.
    doc = robot_module.to_dict()
    doc.pop("drive")
    same(sf.simulate(sf.Robot.from_dict(doc), cycle), ideal)
    # "ideal" keeps the robot's control rate.
    slow = robot_module.replace({"drive.control_rate": 2000.0})
    assert sf.simulate(slow, cycle, drive="ideal").options["control_rate"] == 2000.0


def test_the_robot_s_drive_is_its_section_entry_by_entry(robot_module, cycle):
    by_robot = sf.simulate(robot_module, cycle)
    by_hand = sf.simulate(
        robot_module,
        cycle,
        drive="ideal",
        encoder_counts=2**17,
        velocity_estimator="filtered",
        velocity_cutoff=400.0,
        delay=1,
        torque_noise=0.05,
    )
    same(by_robot, by_hand)
    assert by_robot.options["drive_source"] == "robot"
    assert by_robot.options["encoder_counts"] == 2**17 and by_robot.options["delay"] == 1
    # The drive changes the result (it is not the ideal one).
    assert not np.array_equal(by_robot.tau, sf.simulate(robot_module, cycle, drive="ideal").tau)
    assert "drive (robot): 4000 Hz, 131072 counts/rev, velocity filtered at 400 Hz" in (
        by_robot.summary()
    )


def test_precedence_explicit_over_dict_over_robot(robot_module, cycle):
    d = {"encoder_counts": 4096, "computation_delay": 0, "velocity_cutoff": 300.0}
    res = sf.simulate(robot_module, cycle, drive=d, encoder_counts=8192)
    drive = res.options["drive"]
    assert drive["encoder_counts"] == 8192  # explicit > dict
    assert drive["computation_delay"] == 0 and drive["velocity_cutoff"] == 300.0
    assert drive["torque_noise"] == 0.05  # the robot's, untouched by the dict
    assert res.options["drive_source"] == "dict"
    same(
        res,
        sf.simulate(
            robot_module,
            cycle,
            drive="ideal",
            encoder_counts=8192,
            velocity_estimator="filtered",
            velocity_cutoff=300.0,
            torque_noise=0.05,
        ),
    )
    # Dotted keys are accepted in the dict as well.
    dotted = sf.simulate(robot_module, cycle, drive={"drive.torque_noise": 0.0})
    assert dotted.options["drive"]["torque_noise"] == 0.0


def test_continuous_time_runs_the_ideal_drive(robot_module, cycle):
    res = sf.simulate(robot_module, cycle, control_rate=None, sample_rate=2000.0)
    assert res.options["control_rate"] is None and res.options["drive_source"] == "ideal"
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot_module, cycle, control_rate=None, delay=1)
    assert ei.value.key == "delay"


def test_continuous_time_puts_a_drive_dict_over_the_ideal_drive(robot_module, cycle):
    # A dict's entries apply over the ideal drive: the robot's filtered estimator and delay
    # are not brought in (they used to be, and were refused as "velocity_estimator = NaN").
    ideal = sf.simulate(robot_module, cycle, control_rate=None, drive="ideal")
    res = sf.simulate(robot_module, cycle, control_rate=None, drive={"torque_noise": 0.0})
    same(res, ideal)
    assert res.options["drive_source"] == "dict"
    assert res.options["drive"]["velocity_estimator"] == "exact"
    noisy = sf.simulate(robot_module, cycle, control_rate=None, drive={"torque_noise": 0.5})
    assert not np.array_equal(noisy.tau, ideal.tau)
    # A dict entry that needs a control rate: refused by name, saying why.
    for leaf, value in (
        ("velocity_estimator", "filtered"),
        ("sensor_delay", 2),
        ("computation_delay", 1),
        ("angle_noise", 1e-4),
    ):
        with pytest.raises(sf.ParameterError, match="continuous time") as ei:
            sf.simulate(robot_module, cycle, control_rate=None, drive={leaf: value})
        assert ei.value.key == f"drive.{leaf}", str(ei.value)
        assert "nan" not in str(ei.value).lower()
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot_module, cycle, control_rate=None, velocity_estimator="difference")
    assert ei.value.key == "velocity_estimator" and "nan" not in str(ei.value).lower()


@pytest.mark.parametrize("estimator", ["exact", "difference", "filtered"])
def test_the_cutoff_rule_is_one_verdict_for_a_file_and_a_dict(robot_module, estimator):
    # 500 Hz: the robot's 400 Hz cutoff is above Nyquist, which matters to the filter only.
    entries = {"control_rate": 500.0, "velocity_estimator": estimator}
    doc = robot_module.to_dict()
    doc["drive"].update(entries)
    slow = sf.pick_and_place_cycle(cpm=20.0, robot=robot_module)
    if estimator == "filtered":
        with pytest.raises(sf.ParameterError, match="Nyquist") as file_error:
            sf.Robot.from_dict(doc)
        with pytest.raises(sf.ParameterError, match="Nyquist") as dict_error:
            sf.simulate(robot_module, slow, drive=entries)
        assert file_error.value.key == dict_error.value.key == "drive.velocity_cutoff"
    else:
        robot = sf.Robot.from_dict(doc)
        from_file = sf.simulate(robot, slow, drive="robot")
        from_dict = sf.simulate(robot_module, slow, drive=entries)
        same(from_file, from_dict)
        assert from_file.options["control_rate"] == 500.0


def test_batch_takes_drive_per_run_and_as_default(robot_module, cycle):
    b = sf.simulate_batch(
        robot_module,
        cycle,
        runs=[{}, {"drive": "robot"}, {"drive": {"torque_noise": 0.0}}],
        drive="ideal",
    )
    same(b.results[0], sf.simulate(robot_module, cycle, drive="ideal"))
    same(b.results[1], sf.simulate(robot_module, cycle))
    same(b.results[2], sf.simulate(robot_module, cycle, drive={"torque_noise": 0.0}))


def test_batch_drive_columns_keep_whole_numbers(robot_module, cycle):
    b = sf.simulate_batch(
        robot_module,
        cycle,
        runs=[
            {"drive": {"computation_delay": 0}, "encoder_counts": 0},
            {"drive": {"computation_delay": 1}, "encoder_counts": 65536},
        ],
    )
    a, c = b.rows
    assert (a["drive_computation_delay_periods"], c["drive_computation_delay_periods"]) == (0, 1)
    assert type(c["drive_computation_delay_periods"]) is int
    # The single option in its own words: None for exact angles, a whole count otherwise.
    assert (a["encoder_counts"], c["encoder_counts"]) == (None, 65536)
    assert type(c["encoder_counts"]) is int
    assert a["drive_encoder_counts"] == 0 and a["drive_velocity_estimator"] == "filtered"


def test_cli_simulate_drive():
    runner = CliRunner()
    out = {}
    for drive in ("robot", "ideal"):
        r = runner.invoke(app, ["simulate", "--drive", drive, "--cpm", "240", "--json"])
        assert r.exit_code == 0, r.output
        out[drive] = json.loads(r.output)
    assert out["robot"] != out["ideal"]
    r = runner.invoke(app, ["simulate", "--drive", "bogus"])
    assert isinstance(r.exception, sf.ParameterError) and r.exception.key == "drive"
