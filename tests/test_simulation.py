"""Closed-loop simulation through the Python API (the Rust tests in crates/schoenflies/tests/sim.rs
cover the same physics on an analytic cycle)."""

from __future__ import annotations

import sys
import time

import numpy as np
import pytest

import schoenflies as sf
from schoenflies.control import PD, ComputedTorque

PERFECT = ComputedTorque(model="rigid", friction="none", lam=0.0)


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(robot=robot)


@pytest.fixture(scope="module")
def paper(robot, cycle):
    return sf.simulate(robot, cycle)


def peak(res) -> float:
    return float(np.max(np.abs(res.e)))


def test_continuous_time_with_a_perfect_model_tracks_to_1e_8(robot, cycle):
    res = sf.simulate(robot, cycle, PERFECT, plant_friction="none", control_rate=None)
    assert peak(res) <= 1e-8  # measured 1.2e-9 rad
    assert res.options["control_rate"] is None


def test_sampled_error_falls_at_first_order_in_the_control_period(robot, cycle):
    rates = [1000.0, 2000.0, 4000.0, 8000.0]
    errs = [
        peak(sf.simulate(robot, cycle, PERFECT, plant_friction="none", control_rate=f))
        for f in rates
    ]
    slopes = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # Zero-order hold: the torque lags by T/2 on average, so the error is O(T).
    # Measured 0.92, 0.93, 0.97.
    assert np.all((slopes > 0.85) & (slopes < 1.15)), slopes


def test_model_mismatch_costs_accuracy_gains_buy_it_back_pd_is_worse(robot, cycle, paper):
    exact = peak(sf.simulate(robot, cycle, PERFECT, plant_friction="none"))
    base = peak(paper)
    stiff = peak(sf.simulate(robot, cycle, ComputedTorque(kp=4 * 955.0, kd=2000.0)))
    pd = peak(sf.simulate(robot, cycle, PD(kp=50.0, kd=50.0)))
    # Measured: 2.7e-5, 1.67e-3, 8.9e-4, 4.3e-2 rad.
    assert base > 20 * exact
    assert stiff < 0.7 * base
    assert pd > 10 * base


def test_controller_payload_mismatch_changes_the_result(robot, cycle, paper):
    light = sf.simulate(robot, cycle, controller_payload=0.0)
    assert peak(light) > 1.2 * peak(paper)


def test_low_torque_limits_saturate_and_say_so(robot, cycle, paper):
    # The cycle needs ~21 N m peak; 18 N m clips every joint (measured 350-420 samples each).
    res = sf.simulate(robot, cycle, torque_limits=18.0)
    assert np.all(res.saturation > 0)
    assert np.all(np.abs(res.tau) <= 18.0)
    np.testing.assert_array_equal(res.metrics["saturation_counts"], res.saturation)
    assert "saturated samples" in res.summary()
    assert np.all(paper.saturation == 0)
    assert peak(res) > 3 * peak(paper)
    # Far too little torque: the platform falls behind until the error limit trips.
    with pytest.raises(sf.SimulationDivergedError, match="max_error"):
        sf.simulate(robot, cycle, torque_limits=12.0)


def test_the_stability_limit_kd_T_2_shows_when_the_rate_falls(robot, cycle):
    # Perfect model, zero-order hold: stable iff kd T < 2 (Jury test; 500 Hz at kd = 1000).
    kw = dict(plant_friction="none", torque_limits=np.inf)
    ok = sf.simulate(robot, cycle, PERFECT, control_rate=520.0, **kw)
    assert peak(ok) < 1e-3
    with pytest.raises(sf.SimulationDivergedError) as ei:
        sf.simulate(robot, cycle, PERFECT, control_rate=450.0, **kw)
    assert 0.0 < ei.value.time < 0.5
    assert "t = " in str(ei.value)


def test_runaway_error_is_reported_with_the_time(robot, cycle):
    with pytest.raises(sf.SimulationDivergedError, match="max_error") as ei:
        sf.simulate(robot, cycle, PD(kp=1.0, kd=1.0), max_error=0.01)
    assert 0.0 < ei.value.time < 0.5


def test_same_inputs_same_outputs_bit_for_bit(robot, cycle):
    kw = dict(
        torque_noise=0.3,
        seed=5,
        encoder_counts=2**17,
        velocity_estimator="filtered",
        velocity_cutoff=800.0,
        delay=True,
    )
    a = sf.simulate(robot, cycle, **kw)
    b = sf.simulate(robot, cycle, **kw)
    for name in ("theta", "theta_dot", "tau", "pose", "pose_dot"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = sf.simulate(robot, cycle, **{**kw, "seed": 6})
    assert not np.array_equal(a.tau, c.tau)


def test_realistic_machine_options_degrade_gracefully(robot, cycle, paper):
    base = peak(paper)
    for kw in (
        dict(encoder_counts=2**14),
        dict(velocity_estimator="difference"),
        dict(velocity_estimator="filtered", velocity_cutoff=500.0),
        dict(delay=True),
        dict(torque_noise=0.5),
    ):
        res = sf.simulate(robot, cycle, **kw)
        assert base * 0.5 < peak(res) < 20 * base, kw


@pytest.mark.parametrize(
    ("kw", "key"),
    [
        (dict(substeps=0), "substeps"),
        (dict(substeps=1.5), "substeps"),
        (dict(control_rate=-1.0), "control_rate"),
        (dict(control_rate=float("nan")), "control_rate"),
        (dict(control_rate=None, sample_rate=0.0), "sample_rate"),
        (dict(sample_rate=1000.0), "sample_rate"),
        (dict(cycles=0), "cycles"),
        (dict(encoder_counts=2), "encoder_counts"),
        (dict(velocity_estimator="kalman"), "velocity_estimator"),
        (dict(velocity_estimator="filtered"), "velocity_cutoff"),
        (dict(velocity_estimator="filtered", velocity_cutoff=-5.0), "velocity_cutoff"),
        (dict(control_rate=None, velocity_estimator="difference"), "velocity_estimator"),
        (dict(control_rate=None, delay=True), "delay"),
        (dict(torque_noise=-0.1), "torque_noise"),
        (dict(seed=-1), "seed"),
        (dict(plant="soft"), "plant"),
        (dict(plant_friction="lots"), "plant_friction"),
        (dict(plant_friction={"viscous": [1.0, 2.0]}), "plant_friction"),
        (dict(plant_payload=-1.0), "plant_payload"),
        (dict(controller_payload=float("inf")), "payload"),
        (dict(max_error=0.0), "max_error"),
        (dict(controller="pd"), "controller"),
    ],
)
def test_bad_options_name_the_value(robot, cycle, kw, key):
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot, cycle, **kw)
    assert ei.value.key == key, str(ei.value)


def test_result_arrays_metrics_and_speed(robot, cycle, paper):
    res = paper
    n = 2001
    assert res.t.shape == (n,) and res.t[-1] == pytest.approx(0.5)
    for name in ("theta", "theta_dot", "theta_d", "theta_dot_d", "theta_ddot_d", "tau", "pose"):
        assert getattr(res, name).shape == (n, 4)
    # Starts on the reference; the reference is the trajectory's, exactly.
    assert np.all(res.e[0] == 0.0) and np.all(res.pose_error[0] == 0.0)
    np.testing.assert_allclose(res.pose_d, cycle.sample(res.t)[0], atol=1e-15)
    m = res.metrics
    assert m["peak_e_rad"].shape == (4,) and m["peak_position_error_mm"].shape == (3,)
    np.testing.assert_allclose(m["peak_tau_Nm"], np.max(np.abs(res.tau), axis=0))
    norm = np.linalg.norm(res.e, axis=1)
    assert m["iae_rad_s"] == pytest.approx(np.sum((norm[1:] + norm[:-1]) / 2) / 4000.0)
    assert m["ise_rad2_s"] > 0 and m["itae_rad_s2"] > 0
    text = res.summary()
    for unit in ("mrad", "N m", "mm", "deg", "Eq. 26"):
        assert unit in text
    t = time.perf_counter()
    sf.simulate(robot, cycle)
    assert time.perf_counter() - t < 0.1  # measured ~11 ms


def test_cycles_and_initial_offset(robot, cycle, paper):
    two = sf.simulate(robot, cycle, cycles=2)
    assert two.t[-1] == pytest.approx(1.0) and two.t.shape == (4001,)
    np.testing.assert_allclose(two.pose_d[2000:], two.pose_d[:2001], atol=1e-12)
    off = sf.simulate(robot, cycle, initial_offset=[0.0, 0.0, 0.002, 0.0])
    assert off.pose_error[0, 2] == pytest.approx(0.002)
    # kp = 955, kd = 1000: the slow pole is at -0.96/s, so the offset decays slowly but surely.
    assert abs(off.pose_error[-1, 2]) < abs(off.pose_error[0, 2])
    with pytest.raises(sf.ParameterError, match="does not end where it starts"):
        sf.simulate(
            robot, sf.from_waypoints([robot.home, robot.home + 0.01], times=[0.0, 0.2]), cycles=2
        )


def test_csv_and_pandas(robot, paper, tmp_path, monkeypatch):
    path = tmp_path / "run.csv"
    paper.to_csv(path)
    head = path.read_text().splitlines()[0].split(",")
    assert (
        head[:2] == ["t_s", "theta_1_rad"] and "tau_4_Nm" in head and "pose_error_phi_rad" in head
    )
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], paper.t)
    np.testing.assert_array_equal(data[:, head.index("tau_2_Nm")], paper.tau[:, 1])
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="needs pandas"):
        paper.to_pandas()


def test_plots_like_figures_7_to_9(paper, tmp_path):
    figs = paper.plot()
    assert set(figs) == {"joints", "rates", "pose"}
    a, b = figs["joints"].axes
    assert "mrad" in a.get_ylabel() and "N m" in b.get_ylabel()
    colours = [line.get_color() for line in a.lines[:4]]
    assert colours == [line.get_color() for line in figs["rates"].axes[0].lines[:4]]
    np.testing.assert_allclose(a.lines[0].get_ydata(), 1e3 * paper.e[:, 0])
    p, o = figs["pose"].axes
    assert "mm" in p.get_ylabel() and "deg" in o.get_ylabel()
    for name, fig in figs.items():
        fig.savefig(tmp_path / f"{name}.png", dpi=60)
