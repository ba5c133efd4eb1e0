"""The model kept current (issue #23): identification from a log of the robot's normal cycle,
what it does and does not identify, the updated robot file, and the payoff fed back.

Ground truth is simulated: the plant is the prototype with +0.5 kg payload and 1.5 x its
viscous and Coulomb friction, running the pick-and-place cycle at 120 cycles/min on the
prototype's drive (4 kHz, 2^17-count encoder, filtered velocity, delay, torque noise) under
computed torque on the nominal model; the log is what that drive records.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import schoenflies as sf
from schoenflies import IdentificationError, LogError, ParameterError, UnidentifiableWarning
from schoenflies.identify import identify, load_log, physical_parameters
from schoenflies.identify.estimation import MIN_EXCITATION
from schoenflies.identify.payoff import kept_current

RIGID = sf.ComputedTorque(model="rigid", friction="params", lam=0.0)
#: Robot-file keys the identification may change (everything else stays the prior's).
IDENTIFIED_KEYS = {
    "inertia.arm_mass",
    "inertia.arm_com",
    "inertia.arm_inertia",
    "inertia.rotor_inertia",
    "inertia.distal_mass",
    "inertia.slider_mass",
    "inertia.ee_mass",
    "inertia.payload",
    "friction.viscous",
    "friction.coulomb",
}


@pytest.fixture(scope="module")
def nominal() -> sf.Robot:
    return sf.Robot.prototype()


@pytest.fixture(scope="module")
def plant(nominal: sf.Robot) -> sf.Robot:
    p = nominal.params
    return nominal.replace(
        {
            "inertia.payload": p["inertia.payload"] + 0.5,
            "friction.viscous": [1.5 * v for v in p["friction.viscous"]],
            "friction.coulomb": [1.5 * v for v in p["friction.coulomb"]],
        }
    )


@pytest.fixture(scope="module")
def cycle_run(nominal: sf.Robot, plant: sf.Robot) -> sf.SimulationResult:
    """Four cycles of the normal pick-and-place cycle on the plant, on the robot's drive."""
    return sf.simulate(
        plant, sf.pick_and_place_cycle(robot=nominal), RIGID, controller_robot=nominal, cycles=4
    )


@pytest.fixture(scope="module")
def cycle_log(cycle_run: sf.SimulationResult):
    # The drive's log: the angles through its 2^17-count encoder, the held commands.
    return load_log(cycle_run).with_measurement(encoder_counts=2**17)


def test_cycle_log_identifies_what_it_excites_and_holds_the_rest(
    nominal: sf.Robot, plant: sf.Robot, cycle_log
) -> None:
    # The cycle does not turn the end effector: only the tracking error moves phi, far below
    # min_excitation, so ee_payload_inertia is named (and why), not silently estimated.
    with pytest.raises(IdentificationError, match="ee_payload_inertia") as e:
        identify(nominal, cycle_log)
    assert e.value.value == ["ee_payload_inertia"]
    assert "not excited by this log" in str(e.value)
    with pytest.warns(UnidentifiableWarning, match="ee_payload_inertia"):
        res = identify(nominal, cycle_log, unexcited="prior")
    assert list(res.not_identified) == ["ee_payload_inertia"]
    assert res.not_identified["ee_payload_inertia"].startswith("not excited by this log")
    assert len(res.identifiable) == 13 and "ee_payload_mass" in res.identifiable
    j = res.base.base_names.index("ee_payload_inertia")
    assert res.excitation is not None and res.excitation[j] < 0.2 * MIN_EXCITATION
    assert np.all(np.delete(res.excitation, j) > 10 * MIN_EXCITATION)
    text = res.summary()
    assert "identified from this log: 13 of 14 base parameters" in text
    assert "ee_payload_inertia: not excited by this log" in text
    assert "excited %" in res.table()
    # What the log identifies moves to the truth: payload within 1 % (nominal: 33 % off),
    # every friction coefficient within 5 % (nominal: 33 % off).
    m, s = res.payload
    assert abs(m - 1.5) < 0.015 and s is not None and s < 0.01, (m, s)
    for kind in ("viscous", "coulomb"):
        true = plant.params[f"friction.{kind}"]
        for i in range(4):
            got = res.parameters[f"{kind}_{i + 1}"]
            assert abs(got - true[i]) < 0.05 * true[i], (kind, i, got, true[i])
    # The held parameter is exactly the prior's, and so is its base parameter.
    assert res.beta[j] == res.beta_prior[j] and res.beta_std[j] == 0.0
    # A lower threshold lets the tracking error's trace in: then it is estimated.
    loose = identify(nominal, cycle_log, min_excitation=1e-4)
    assert loose.not_identified == {} and len(loose.identifiable) == 14


def test_identified_robot_is_the_prior_with_the_identified_values(
    nominal: sf.Robot, cycle_log
) -> None:
    with pytest.warns(UnidentifiableWarning):
        res = identify(nominal, cycle_log, unexcited="prior")
    robot = res.robot
    before, after = nominal.params, robot.params
    assert set(before) == set(after)
    changed = {k for k in before if before[k] != after[k]}
    assert changed <= IDENTIFIED_KEYS, changed - IDENTIFIED_KEYS
    assert {"inertia.payload", "friction.viscous", "friction.coulomb"} <= changed
    # The end effector's inertia was not identified: its keys are the prior's, bit for bit.
    for key in ("inertia.ee_inertia", "inertia.payload_inertia"):
        assert after[key] == before[key]
    # The robot's model is the identified one (regressor parameters, shared limbs).
    got = res.parameterisation.of(physical_parameters(robot))
    np.testing.assert_allclose(got, res.values, rtol=1e-9, atol=1e-12)
    # One line feeds it to the controller's model.
    out = sf.simulate(
        robot, sf.pick_and_place_cycle(robot=nominal), RIGID, controller_robot=res.robot
    )
    assert out.options["controller_robot"] is not None


def test_kept_current_lowers_the_steady_state_error(
    nominal: sf.Robot, plant: sf.Robot, tmp_path
) -> None:
    # The short version of benchmarks/identify_feedback.py: 3 cycles logged (CSV, held
    # commands), 10-cycle steady-state runs (the paper's gains settle to 1 % in 10 cycles).
    res = kept_current(nominal, plant, record_cycles=3, cycles=10, log=tmp_path / "cycle.csv")
    assert (tmp_path / "cycle.csv").exists()
    label = next(iter({r.controller for r in res.rows}))
    nom, ide, true = (res.row(label, m) for m in ("nominal", "identified", "true"))
    # The identified model cuts the steady-state error to what the true model achieves.
    assert ide.peak_position_error_mm < 0.5 * nom.peak_position_error_mm
    assert ide.rms_position_error_mm < 0.5 * nom.rms_position_error_mm
    assert ide.peak_orientation_error_deg < 0.2 * nom.peak_orientation_error_deg
    assert ide.peak_position_error_mm < 1.1 * true.peak_position_error_mm
    assert ide.rms_position_error_mm < 1.1 * true.rms_position_error_mm
    m, _ = res.identification.payload
    assert abs(m - 1.5) < 0.1 * 0.5
    assert "| identified |" in res.markdown() and "steady state: cycle 10 of 10" in str(res)
    with pytest.raises(KeyError):
        res.row(label, "other")


def test_kept_current_from_an_mcap_log(nominal: sf.Robot, plant: sf.Robot, tmp_path) -> None:
    pytest.importorskip("mcap_ros2")
    res = kept_current(nominal, plant, record_cycles=2, cycles=2, log=tmp_path / "c.mcap")
    assert "c.mcap" in res.identification.fit.source
    assert abs(res.identification.payload[0] - 1.5) < 0.05


def test_bad_input_of_the_new_surfaces(nominal: sf.Robot, plant: sf.Robot, cycle_log) -> None:
    # Too short for the filters: named, with how long it is.
    with pytest.raises(LogError, match="record longer") as e:
        identify(nominal, cycle_log.slice(0.0, 0.3), unexcited="prior")
    assert e.value.key == "t"
    for bad in (0.0, 1.0, -0.1, float("nan")):
        with pytest.raises(ParameterError, match="min_excitation") as e:
            identify(nominal, cycle_log, min_excitation=bad)
        assert e.value.key == "min_excitation"
    with pytest.raises(ParameterError, match="nominal"):
        kept_current("robot.toml", plant)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="record_cycles"):
        kept_current(nominal, plant, record_cycles=0)
    with pytest.raises(ParameterError, match="controllers"):
        kept_current(nominal, plant, controllers={})
    with pytest.raises(ParameterError, match=r"\.mcap or \.csv"):
        kept_current(nominal, plant, record_cycles=1, cycles=2, log="log.txt")


# ------------------------------------------------------------------------------------- CLI
@pytest.fixture(scope="module")
def cycle_csv(cycle_run: sf.SimulationResult, tmp_path_factory):
    path = tmp_path_factory.mktemp("cycle") / "cycle.csv"
    cycle_run.to_csv(path)
    return path


def _cli(*args: str):
    from typer.testing import CliRunner

    from schoenflies.cli import app

    return CliRunner().invoke(app, ["identify", *args])


def test_cli_write_robot_round_trips(nominal: sf.Robot, cycle_csv, tmp_path) -> None:
    out, path = tmp_path / "id", tmp_path / "updated.toml"
    flags = ("--held-torque", "--hold-unexcited", "--out", str(out))
    r = _cli(str(cycle_csv), *flags, "--write-robot", str(path))
    assert r.exit_code == 0, r.output
    assert f"wrote {path}" in r.output and "13 of 14 base parameters" in r.output
    assert "ee_payload_inertia: not excited by this log" in r.output
    back = sf.Robot.from_toml(path)
    with pytest.warns(UnidentifiableWarning):
        res = identify(nominal, load_log(cycle_csv, hold=True), unexcited="prior")
    assert back == res.robot
    assert back.to_toml() == path.read_text()
    np.testing.assert_allclose(
        res.parameterisation.of(physical_parameters(back)), res.values, rtol=1e-9, atol=1e-12
    )
    # Written again: replaced, said so.
    r = _cli(str(cycle_csv), *flags, "--write-robot", str(path))
    assert r.exit_code == 0 and f"replaced {path}" in r.output, r.output
    # Without --hold-unexcited the cycle log is refused, naming the parameter.
    r = _cli(str(cycle_csv), "--held-torque", "--out", str(out), "--write-robot", str(path))
    assert isinstance(r.exception, IdentificationError), r.output
    assert "ee_payload_inertia" in str(r.exception)


def _refused(r, match: str) -> None:
    assert isinstance(r.exception, ParameterError), (r.exception, r.output)
    assert match in str(r.exception), str(r.exception)


def test_cli_write_robot_refuses_links_directories_and_missing_directories(
    cycle_csv, tmp_path
) -> None:
    flags = ("--held-torque", "--hold-unexcited", "--out", str(tmp_path / "id"))
    target = tmp_path / "elsewhere.toml"
    link = tmp_path / "link.toml"
    os.symlink(target, link)
    _refused(_cli(str(cycle_csv), *flags, "--write-robot", str(link)), "symbolic link")
    assert not target.exists() and link.is_symlink()
    assert not (tmp_path / "id").exists()  # refused before any work
    _refused(_cli(str(cycle_csv), *flags, "--write-robot", str(tmp_path)), "is a directory")
    missing = tmp_path / "no" / "robot.toml"
    _refused(_cli(str(cycle_csv), *flags, "--write-robot", str(missing)), "does not exist")
    _refused(
        _cli(str(cycle_csv), *flags, "--limbs", "separate", "--write-robot", str(tmp_path / "x")),
        "per-limb",
    )
    # From the shell: one line on stderr, exit status 2.
    proc = subprocess.run(
        [sys.executable, "-m", "schoenflies.cli", "identify", str(cycle_csv), *flags]
        + ["--write-robot", str(link)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: ") and "symbolic link" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
