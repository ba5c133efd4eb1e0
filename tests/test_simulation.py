"""Closed-loop simulation through the Python API (the Rust tests in crates/schoenflies/tests/sim.rs
cover the same physics on an analytic cycle)."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import schoenflies as sf
from schoenflies.control import PD, ComputedTorque

PERFECT = ComputedTorque(model="rigid", friction="none", lam=0.0)


@pytest.fixture(scope="module")
def cycle(robot):
    return sf.pick_and_place_cycle(robot=robot)


@pytest.fixture(scope="module")
def paper(robot, cycle):
    # The sensor-chain tests change one option of the exact loop at a time: the ideal drive.
    return sf.simulate(robot, cycle, drive="ideal")


def peak(res) -> float:
    return float(np.max(np.abs(res.e)))


@pytest.fixture(scope="module")
def robot_cycle(robots):
    """Each built-in robot (screw and I4L-type platforms) with its own test cycle."""
    return robots, sf.pick_and_place_cycle(robot=robots)


def test_continuous_time_with_a_perfect_model_tracks_to_1e_8(robot_cycle):
    robot, cycle = robot_cycle
    res = sf.simulate(
        robot, cycle, PERFECT, plant_friction="none", control_rate=None, drive="ideal"
    )
    assert peak(res) <= 1e-8  # measured 1.2e-9 rad
    assert res.options["control_rate"] is None


def test_sampled_error_falls_at_first_order_in_the_control_period(robot_cycle):
    robot, cycle = robot_cycle
    rates = [1000.0, 2000.0, 4000.0, 8000.0]
    errs = [
        peak(
            sf.simulate(robot, cycle, PERFECT, plant_friction="none", control_rate=f, drive="ideal")
        )
        for f in rates
    ]
    slopes = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # Zero-order hold: the torque lags by T/2 on average, so the error is O(T).
    # Measured 0.92, 0.93, 0.97.
    assert np.all((slopes > 0.85) & (slopes < 1.15)), slopes


def test_model_mismatch_costs_accuracy_gains_buy_it_back_pd_is_worse(robot_cycle):
    robot, cycle = robot_cycle
    exact = peak(sf.simulate(robot, cycle, PERFECT, plant_friction="none", drive="ideal"))
    paper = sf.simulate(robot, cycle, drive="ideal")
    base = peak(paper)
    stiff = peak(sf.simulate(robot, cycle, ComputedTorque(kp=4 * 955.0, kd=2000.0), drive="ideal"))
    pd = peak(sf.simulate(robot, cycle, PD(kp=50.0, kd=50.0), drive="ideal"))
    # Measured (prototype): 2.7e-5, 1.67e-3, 8.9e-4, 4.3e-2 rad.
    assert base > 20 * exact
    assert stiff < 0.7 * base
    assert pd > 10 * base
    # The paper's controller on the core's rigid plant tracks the whole pick-and-place cycle
    # on both robots (the MuJoCo twin of this run is in test_mujoco.py).
    assert np.max(paper.metrics["peak_position_error_mm"]) < 1.0
    assert paper.t[-1] == pytest.approx(cycle.t[-1])


def test_controller_payload_mismatch_changes_the_result(robot, cycle, paper):
    light = sf.simulate(robot, cycle, controller_payload=0.0, drive="ideal")
    assert peak(light) > 1.2 * peak(paper)


def test_low_torque_limits_saturate_and_say_so(robot, cycle, paper):
    # The cycle needs ~21 N m peak; 18 N m clips every joint (measured 350-420 samples each).
    res = sf.simulate(robot, cycle, torque_limits=18.0, drive="ideal")
    assert np.all(res.saturation > 0)
    assert np.all(np.abs(res.tau) <= 18.0)
    np.testing.assert_array_equal(res.metrics["saturation_counts"], res.saturation)
    assert "saturated samples" in res.summary()
    assert np.all(paper.saturation == 0)
    assert peak(res) > 3 * peak(paper)
    # Far too little torque: the platform falls behind until the error limit trips.
    with pytest.raises(sf.SimulationDivergedError, match="max_error"):
        sf.simulate(robot, cycle, torque_limits=12.0, drive="ideal")


def test_the_stability_limit_kd_T_2_shows_when_the_rate_falls(robot, cycle):
    # Perfect model, zero-order hold: stable iff kd T < 2 (Jury test; 500 Hz at kd = 1000).
    kw = dict(plant_friction="none", torque_limits=np.inf)
    ok = sf.simulate(robot, cycle, PERFECT, control_rate=520.0, **kw, drive="ideal")
    assert peak(ok) < 1e-3
    with pytest.raises(sf.SimulationDivergedError) as ei:
        sf.simulate(robot, cycle, PERFECT, control_rate=450.0, **kw, drive="ideal")
    assert 0.0 < ei.value.time < 0.5
    assert "t = " in str(ei.value)


def test_runaway_error_is_reported_with_the_time(robot, cycle):
    with pytest.raises(sf.SimulationDivergedError, match="max_error") as ei:
        sf.simulate(robot, cycle, PD(kp=1.0, kd=1.0), max_error=0.01, drive="ideal")
    assert 0.0 < ei.value.time < 0.5


def test_same_inputs_same_outputs_bit_for_bit(robot, cycle):
    kw = dict(
        torque_noise=0.3,
        seed=5,
        encoder_counts=2**17,
        velocity_estimator="filtered",
        velocity_cutoff=800.0,
        delay=1,
    )
    a = sf.simulate(robot, cycle, **kw, drive="ideal")
    b = sf.simulate(robot, cycle, **kw, drive="ideal")
    for name in ("theta", "theta_dot", "tau", "pose", "pose_dot"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = sf.simulate(robot, cycle, **{**kw, "seed": 6}, drive="ideal")
    assert not np.array_equal(a.tau, c.tau)


def _dev(res, base) -> float:
    """Largest change of the plant's joint angles against the base run [rad]."""
    return float(np.max(np.abs(res.theta - base.theta)))


def test_encoder_quantisation_changes_the_run_by_less_than_a_count(robot, cycle, paper):
    # Quantisation error is at most half a count q/2 on the measured angle; the loop passes
    # it on filtered, so the plant moves by a fraction of q, and proportionally to q.
    devs = []
    for counts in (2**10, 2**12, 2**14, 2**16):
        q = 2.0 * np.pi / counts
        d = _dev(sf.simulate(robot, cycle, encoder_counts=counts, drive="ideal"), paper)
        assert 0.0 < d < 0.5 * q, counts
        devs.append(d)
    assert devs[0] > devs[1] > devs[2] > devs[3]
    assert 2.0 < devs[2] / devs[3] < 8.0  # ~4: proportional to the count


def test_velocity_estimators_lag_in_order(robot, cycle, paper):
    # The backward difference lags by T/2, the low-pass adds 1/(2 pi f_c): the tracking error
    # grows with the lag, about in proportion.
    period = 1.0 / 4000.0
    runs = [(0.5 * period, dict(velocity_estimator="difference"))] + [
        (
            0.5 * period + 1.0 / (2.0 * np.pi * fc),
            dict(velocity_estimator="filtered", velocity_cutoff=fc),
        )
        for fc in (1000.0, 300.0, 100.0)
    ]
    devs = [_dev(sf.simulate(robot, cycle, **kw, drive="ideal"), paper) for _, kw in runs]
    assert devs[0] > 0.0 and devs == sorted(devs)
    per_lag = [d / lag for d, (lag, _) in zip(devs, runs, strict=True)]
    assert max(per_lag) / min(per_lag) < 2.0


def test_delays_shift_the_run_in_proportion(robot, cycle, paper):
    # An actuator delay of d periods or a measurement d periods old: the change is linear in d
    # for small d. A measurement T old lags by theta_dot T, which the loop tracks away.
    period = 1.0 / 4000.0
    for key in ("delay", "sensor_delay"):
        d1, d2 = (_dev(sf.simulate(robot, cycle, **{key: d}, drive="ideal"), paper) for d in (1, 2))
        assert d1 > 0.0 and d2 / d1 == pytest.approx(2.0, rel=0.05), key
    lag = np.max(np.abs(paper.theta_dot_d)) * period
    d1 = _dev(sf.simulate(robot, cycle, sensor_delay=1, drive="ideal"), paper)
    assert 0.5 * lag < d1 < 1.5 * lag


def test_noises_act_in_proportion_to_their_std(robot, cycle, paper):
    # Same seed: the same unit-variance sequence scaled by the std; the loop is linear in so
    # small a disturbance.
    for key, std in (("torque_noise", 0.5), ("angle_noise", 1e-5)):
        d1 = _dev(sf.simulate(robot, cycle, **{key: std}, drive="ideal"), paper)
        d2 = _dev(sf.simulate(robot, cycle, **{key: 2 * std}, drive="ideal"), paper)
        assert d1 > 0.0 and d2 / d1 == pytest.approx(2.0, rel=0.02), key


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
        # A cutoff given for an estimator that has none (the drive's cutoff is the default).
        (dict(velocity_estimator="difference", velocity_cutoff=300.0), "velocity_cutoff"),
        (dict(velocity_estimator="filtered", velocity_cutoff=-5.0), "velocity_cutoff"),
        # Above the Nyquist frequency of the 4 kHz control rate.
        (dict(velocity_estimator="filtered", velocity_cutoff=2000.0), "velocity_cutoff"),
        (dict(control_rate=None, velocity_estimator="difference"), "velocity_estimator"),
        (dict(control_rate=None, delay=1), "delay"),
        (dict(torque_noise=-0.1), "torque_noise"),
        (dict(seed=-1), "seed"),
        (dict(plant="soft"), "plant"),
        (dict(plant_friction="lots"), "plant_friction"),
        (dict(plant_friction={"viscous": [1.0, 2.0]}), "plant_friction"),
        (dict(plant_payload=-1.0), "plant_payload"),
        (dict(controller_payload=float("inf")), "controller_payload"),
        (dict(max_error=0.0), "max_error"),
        (dict(controller="pd"), "controller"),
    ],
)
def test_bad_options_name_the_value(robot, cycle, kw, key):
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot, cycle, **kw)
    assert ei.value.key == key, str(ei.value)


def test_plant_overrides_are_robot_keys(robot, cycle):
    """plant_friction's viscous/coulomb/velocity_scale and plant_payload are the robot keys
    friction.* and inertia.payload of the plant's robot: the same run as that robot's, with the
    controller's model left at the given robot."""
    over = {"viscous": [0.05, 0.1, 0.0, 0.2], "coulomb": [0.3] * 4, "velocity_scale": 0.02}
    a = sf.simulate(robot, cycle, plant_friction=over, plant_payload=1.4)
    heavy = robot.replace({f"friction.{k}": v for k, v in over.items()} | {"inertia.payload": 1.4})
    b = sf.simulate(heavy, cycle, controller_robot=robot)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert np.abs(a.tau - sf.simulate(robot, cycle).tau).max() > 1e-3
    with pytest.raises(sf.ParameterError, match=r"plant_friction: .*friction\.viscous") as ei:
        sf.simulate(robot, cycle, plant_friction={"viscous": [-1.0] * 4})
    assert ei.value.key == "plant_friction"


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
    text = res.summary()
    for unit in ("mrad", "N m", "mm", "deg", "Eq. 26"):
        assert unit in text


def test_iae_ise_itae_against_their_definitions(paper):
    # A log whose error is known in closed form, |e(t)|_2 = c t sqrt(2) on [t0, t0 + 1] s:
    # IAE = c sqrt(2) / 2, ISE = 2 c^2 / 3, ITAE = integral (t - t0) |e| dt = c sqrt(2) / 3.
    n, c, t0 = 2001, 0.01, 3.0
    t = t0 + np.linspace(0.0, 1.0, n)
    theta_d = np.zeros((n, 4))
    theta = theta_d.copy()
    theta[:, 0] = c * (t - t0)
    theta[:, 2] = -c * (t - t0)
    z = np.zeros((n, 4))
    res = dataclasses.replace(
        paper,
        t=t,
        theta=theta,
        theta_dot=z,
        theta_d=theta_d,
        theta_dot_d=z,
        theta_ddot_d=z,
        tau=z,
        pose=z,
        pose_dot=z,
        pose_d=z,
        options={},
    )
    m = res.metrics
    h2 = (1.0 / (n - 1)) ** 2  # the trapezoidal rule is exact for linear, O(h^2) for t^2
    assert m["iae_rad_s"] == pytest.approx(c * np.sqrt(2.0) / 2.0, rel=1e-12)
    assert m["ise_rad2_s"] == pytest.approx(2.0 * c * c / 3.0, rel=h2)
    assert m["itae_rad_s2"] == pytest.approx(c * np.sqrt(2.0) / 3.0, rel=h2)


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


def test_plots_like_figures_7_to_9(paper, robot, cycle, tmp_path):
    figs = paper.plot()
    assert set(figs) == {"joints", "rates", "pose"}
    a, b = figs["joints"].axes
    assert "mrad" in a.get_ylabel() and "N m" in b.get_ylabel()
    colours = [line.get_color() for line in a.lines[:4]]
    assert colours == [line.get_color() for line in figs["rates"].axes[0].lines[:4]]
    np.testing.assert_allclose(a.lines[0].get_ydata(), 1e3 * paper.e[:, 0])
    p, o = figs["pose"].axes
    assert "mm" in p.get_ylabel() and "deg" in o.get_ylabel()
    # The gains in the titles carry their units (the paper's: 1/s^2, 1/s, N m).
    for fig in figs.values():
        title = fig.texts[0].get_text()
        assert "kp = 955 s$^{-2}$, kd = 1000 s$^{-1}$, λ = 0.500 N m" in title, title
    for name, fig in figs.items():
        fig.savefig(tmp_path / f"{name}.png", dpi=60)
    pd = sf.simulate(robot, cycle, PD(kp=40.0, kd=2.0))
    pd_title = pd.plot()["joints"].texts[0].get_text()
    assert "kp = 40.0 N m/rad, kd = 2.00 N m s/rad" in pd_title, pd_title


# ---- controllers and plants written in Python, through the native loop ------------------------


class PythonPD(sf.Controller):
    """The built-in PD, written in Python."""

    def __init__(self, kp: float, kd: float) -> None:
        self.kp, self.kd = kp, kd
        self.calls = 0

    def torque(self, t, theta, theta_dot, reference):
        self.calls += 1
        e = theta - reference.theta_d
        return -self.kp * e - self.kd * (theta_dot - reference.theta_dot_d)


class PythonPIDComputedTorque(sf.Controller):
    """A stateful controller: computed torque with integral action, written in Python from the
    robot's dynamics functions (lumped model, the paper's lambda term)."""

    def __init__(self, robot, kp: float, kd: float, ki: float, lam: float, period: float):
        self.robot, self.kp, self.kd, self.ki, self.lam, self.period = (
            robot,
            kp,
            kd,
            ki,
            lam,
            period,
        )
        self.reset()

    def reset(self) -> None:
        self.z = np.zeros(4)
        self.pose = None

    def torque(self, t, theta, theta_dot, reference):
        e = theta - reference.theta_d
        self.z = self.z + e * self.period
        self.pose = self.robot.forward_kinematics(theta, self.pose)
        d = self.robot.dynamics_terms(theta, theta_dot, model="lumped", pose=self.pose)
        u = (
            reference.theta_ddot_d
            - self.kp * e
            - self.kd * (theta_dot - reference.theta_dot_d)
            - self.ki * self.z
        )
        f = self.lam * (np.sin(theta) - np.sin(theta_dot))
        return d.M @ u + d.c + d.g + f


OPTIONS = {
    "exact": {},
    "sensors": dict(encoder_counts=2**16, velocity_estimator="difference", sensor_delay=1),
    "actuator": dict(delay=2, torque_noise=0.2, seed=3, torque_limits=15.0),
}


@pytest.mark.parametrize("opts", list(OPTIONS))
def test_a_python_pd_is_the_built_in_pd_to_1e_12(robot, cycle, opts):
    kw = OPTIONS[opts]
    mine = PythonPD(40.0, 2.0)
    py = sf.simulate(robot, cycle, mine, **kw)
    native = sf.simulate(robot, cycle, PD(kp=40.0, kd=2.0), **kw)
    assert mine.calls == len(py.t)
    assert np.abs(py.tau - native.tau).max() <= 1e-12
    assert np.abs(py.theta - native.theta).max() <= 1e-12
    np.testing.assert_array_equal(py.saturation, native.saturation)
    if opts == "actuator":
        assert native.saturation.sum() > 0
    assert "PythonPD (Python)" in py.plot()["joints"].texts[0].get_text()


def test_a_stateful_python_controller_is_the_built_in_pid_computed_torque(robot, cycle):
    ki = 3000.0
    mine = PythonPIDComputedTorque(robot, 955.0, 1000.0, ki, 0.5, 1.0 / 4000.0)
    py = sf.simulate(robot, cycle, mine, cycles=2)
    native = sf.simulate(robot, cycle, sf.PIDComputedTorque(ki=ki), cycles=2)
    # Forward geometry of the measured angles vs the plant's own pose: 1e-12-level apart.
    assert np.abs(py.tau - native.tau).max() < 1e-8
    again = sf.simulate(robot, cycle, mine, cycles=2)  # reset() between runs
    np.testing.assert_array_equal(again.tau, py.tau)
    ct = sf.simulate(robot, cycle, cycles=2)
    assert np.abs(native.tau - ct.tau).max() > 1e-3  # the integral does act


def test_integral_action_lowers_the_last_cycle_orientation_error_over_6_cycles(robot, cycle):
    ct = sf.simulate(robot, cycle, sf.PIDComputedTorque(ki=0.0), cycles=6)
    pid = sf.simulate(robot, cycle, sf.PIDComputedTorque(ki=3000.0), cycles=6)
    np.testing.assert_array_equal(ct.tau, sf.simulate(robot, cycle, cycles=6).tau)
    e_ct = ct.cycle(-1).metrics["peak_orientation_error_deg"]
    e_pid = pid.cycle(-1).metrics["peak_orientation_error_deg"]
    # Measured: 6.33 deg with ki = 0, 2.15 deg with ki = 3000 1/s^3.
    assert e_pid < 0.5 * e_ct
    # Anti-windup: a tight integral limit leaves computed torque's error.
    clamped = sf.PIDComputedTorque(ki=3000.0, integral_limit=1e-9)
    e_cl = sf.simulate(robot, cycle, clamped, cycles=6).cycle(-1).metrics
    assert e_cl["peak_orientation_error_deg"] == pytest.approx(e_ct, rel=1e-3)


def test_cycles_cut_the_run_and_the_summary_shows_first_and_last(robot, cycle, paper):
    res = sf.simulate(robot, cycle, cycles=3, drive="ideal")
    first, last = res.cycle(0), res.cycle(-1)
    # A run is causal: its first cycle is the one-cycle run.
    np.testing.assert_allclose(first.tau[:-1], paper.tau[:-1], rtol=0, atol=1e-12)
    assert first.metrics["iae_rad_s"] == pytest.approx(paper.metrics["iae_rad_s"], rel=1e-9)
    assert last.t[0] == pytest.approx(2 * cycle.duration) and len(last.t) == len(paper.t)
    assert res.cycle(2).t[-1] == res.t[-1]
    assert last.metrics["peak_orientation_error_deg"] > first.metrics["peak_orientation_error_deg"]
    text = res.summary()
    assert "per cycle (of 3)" in text and f"{last.metrics['iae_rad_s']:.4g}" in text
    assert paper.cycle(-1) is paper and "per cycle" not in paper.summary()
    for bad in (3, -4, 1.0, True):
        with pytest.raises(sf.ParameterError) as ei:
            res.cycle(bad)
        assert ei.value.key == "cycle"
    # The window is the core's (sim::metrics::cycle_window): the samples from t0 + k D to
    # t0 + (k + 1) D, both ends included, as an independent mask finds them; saturation counts
    # as counted here (every sample of the window but the last, at a limit).
    limits = 0.95 * np.abs(paper.tau).max(axis=0)  # clipped a little, still tracking
    clipped = sf.simulate(robot, cycle, cycles=3, torque_limits=limits, drive="ideal")
    span, tol = cycle.duration, 1e-9
    for k in range(3):
        c = clipped.cycle(k)
        t = clipped.t
        inside = np.flatnonzero((t >= t[0] + k * span - tol) & (t <= t[0] + (k + 1) * span + tol))
        np.testing.assert_array_equal(c.t, t[inside[0] : inside[-1] + 1])
        expected = np.sum(np.abs(c.tau[:-1]) >= limits, axis=0)
        np.testing.assert_array_equal(c.saturation, expected)
    assert clipped.cycle(1).saturation.sum() > 0
    with pytest.raises(sf.ParameterError, match="no sample") as ei:
        sf._core.cycle_window(t, clipped.tau, 7, span, list(limits))
    assert ei.value.key == "cycle"
    long = sf.simulate(robot, cycle, cycles=12, drive="ideal")
    k = long.steady_state_cycle(0.01)
    peaks = long.cycle_peaks()["peak_orientation_error_deg"]
    assert k is not None and abs(peaks[k] - peaks[k - 1]) <= 0.01 * peaks[k]
    assert abs(peaks[k - 1] - peaks[k - 2]) > 0.01 * peaks[k - 1]


def test_the_controller_model_may_come_from_another_robot(robot, cycle, paper):
    heavier = robot.replace(payload=1.5)
    res = sf.simulate(robot, cycle, controller_robot=heavier, drive="ideal")
    assert np.abs(res.tau - paper.tau).max() > 1e-3
    same = sf.simulate(robot, cycle, controller_robot=robot, drive="ideal")
    np.testing.assert_array_equal(same.tau, paper.tau)
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot, cycle, controller_robot=robot.replace({"geometry.b": 0.31}))
    assert ei.value.key == "controller_robot"
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot, cycle, PythonPD(1.0, 1.0), controller_robot=heavier)
    assert ei.value.key == "controller_robot"


class Raises(sf.Controller):
    def torque(self, t, theta, theta_dot, reference):
        if t > 0.1:
            raise ValueError("sensor fault")
        return np.zeros(4)


class WrongShape(sf.Controller):
    def torque(self, t, theta, theta_dot, reference):
        return np.zeros(3)


class NotANumber(sf.Controller):
    def torque(self, t, theta, theta_dot, reference):
        return np.array([0.0, 0.0, np.nan, 0.0]) if t >= 0.05 else np.zeros(4)


class NotAnArray(sf.Controller):
    def torque(self, t, theta, theta_dot, reference):
        return "tau"


@pytest.mark.parametrize(
    ("ctrl", "text", "t_min"),
    [
        (Raises(), "raised ValueError at t = 0.100250 s: sensor fault", 0.1),
        (WrongShape(), "returned 3 values", 0.0),
        (NotANumber(), "non-finite torque NaN for joint 3", 0.05),
        (NotAnArray(), "returned 'tau'", 0.0),
    ],
)
def test_a_failing_python_controller_stops_the_run_naming_time_and_controller(
    robot, cycle, ctrl, text, t_min
):
    with pytest.raises(sf.ControllerError, match=text) as ei:
        sf.simulate(robot, cycle, ctrl)
    e = ei.value
    assert e.controller == type(ctrl).__name__ and type(ctrl).__name__ in str(e)
    assert t_min <= e.time < t_min + 1e-3
    if isinstance(ctrl, Raises):
        assert isinstance(e.__cause__, ValueError)
    with pytest.raises(sf.ParameterError) as pe:
        sf.simulate(robot, cycle, ctrl, control_rate=None)
    assert pe.value.key == "control_rate"


class BadReset(PythonPD):
    def reset(self):
        raise KeyError("no state")


def test_a_python_controller_is_reset_once_per_run_and_a_failing_reset_stops_it(robot, cycle):
    class Counting(PythonPD):
        resets = 0

        def reset(self):
            self.resets += 1

    c = Counting(40.0, 2.0)
    sf.simulate(robot, cycle, c)
    assert c.resets == 1
    with pytest.raises(sf.ControllerError, match="in reset") as ei:
        sf.simulate(robot, cycle, BadReset(40.0, 2.0))
    assert isinstance(ei.value.__cause__, KeyError) and ei.value.controller == "BadReset"


class JointSpacePlant:
    """A plant written in Python: the rigid model with the robot's friction, integrated by RK4
    in joint space (the built-in plant integrates in task space)."""

    def __init__(self, robot):
        self.robot = robot

    def _accel(self, theta, theta_dot, tau):
        pose = self.robot.forward_kinematics(theta, self.pose)
        return self.robot.forward_dynamics(
            theta, theta_dot, tau, model="rigid", friction="plant", pose=pose
        )

    def _state(self):
        self.pose = self.robot.forward_kinematics(self.theta, self.pose)
        pose_dot = self.robot.jacobians(self.pose).j @ self.theta_dot
        return np.stack([self.theta, self.theta_dot, self.pose, pose_dot])

    def reset(self, pose, pose_dot):
        self.pose = np.asarray(pose, dtype=float)
        self.theta, self.theta_dot, _ = self.robot.joint_reference(pose, pose_dot, np.zeros(4))
        return self._state()

    def step(self, tau, period):
        th, w, h = self.theta, self.theta_dot, period
        a1 = self._accel(th, w, tau)
        a2 = self._accel(th + h / 2 * w, w + h / 2 * a1, tau)
        a3 = self._accel(th + h / 2 * (w + h / 2 * a1), w + h / 2 * a2, tau)
        a4 = self._accel(th + h * (w + h / 2 * a2), w + h * a3, tau)
        self.theta = th + h * w + h * h / 6 * (a1 + a2 + a3)
        self.theta_dot = w + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        return self._state()


def test_a_plant_written_in_python_runs_in_the_native_loop(robot, cycle, paper):
    res = sf.simulate(robot, cycle, plant=JointSpacePlant(robot), encoder_counts=2**18)
    ref = sf.simulate(robot, cycle, encoder_counts=2**18)
    # Same ODE, other coordinates: RK4 at 4 kHz agrees to far below the tracking error.
    assert np.abs(res.theta - ref.theta).max() < 1e-8
    assert np.abs(res.tau - ref.tau).max() < 1e-4
    assert res.options["plant"] == "JointSpacePlant"
    with pytest.raises(sf.ParameterError) as ei:
        sf.simulate(robot, cycle, plant=JointSpacePlant(robot), plant_payload=2.0)
    assert ei.value.key == "plant_payload"


class BrokenPlant(JointSpacePlant):
    def step(self, tau, period):
        if tau[0] > -1e9 and self.theta[0] > -10 and getattr(self, "n", 0) > 5:
            raise RuntimeError("motor driver fault")
        self.n = getattr(self, "n", 0) + 1
        return super().step(tau, period)


class ShapelessPlant(JointSpacePlant):
    def step(self, tau, period):
        return np.zeros(3)


class NaNPosePlant(JointSpacePlant):
    def step(self, tau, period):
        state = np.array(super().step(tau, period), dtype=float)
        state[2, 1] = np.nan
        return state


def test_a_python_plant_returning_nan_names_the_row_and_time(robot, cycle):
    with pytest.raises(sf.PlantError, match=r"non-finite state: pose\[1\] = NaN") as ei:
        sf.simulate(robot, cycle, plant=NaNPosePlant(robot))
    assert ei.value.plant == "NaNPosePlant" and 0.0 <= ei.value.time <= 1.0 / 4000.0


def test_a_failing_python_plant_names_the_plant_and_time(robot, cycle):
    with pytest.raises(sf.PlantError, match="motor driver fault") as ei:
        sf.simulate(robot, cycle, plant=BrokenPlant(robot))
    assert ei.value.plant == "BrokenPlant" and ei.value.time == pytest.approx(6 / 4000)
    assert isinstance(ei.value.__cause__, RuntimeError)
    with pytest.raises(sf.PlantError, match=r"\(4, 4\) float array") as ei:
        sf.simulate(robot, cycle, plant=ShapelessPlant(robot))
    with pytest.raises(sf.ParameterError) as pe:
        sf.simulate(robot, cycle, plant=object())
    assert pe.value.key == "plant"


def test_simulate_passes_exactly_the_core_s_run_options(robot, cycle, monkeypatch):
    """The native options of a run are the core's table (``sim::options::OPTIONS``), plus the
    binding's ``plant_model``: an option added in one place only fails here. The stub's
    ``_RunOptions`` lists the same keys."""
    import ast
    from pathlib import Path

    from schoenflies import _core

    table = _core.run_options()
    core_keys = {row[0] for row in table}
    assert len(core_keys) == len(table) == 19
    native = _core.simulate
    seen: list[set[str]] = []

    def spy(*args, **kwargs):
        seen.append(set(kwargs))
        return native(*args, **kwargs)

    monkeypatch.setattr(_core, "simulate", spy)
    sf.simulate(robot, cycle, control_rate=1000.0)
    sf.simulate(robot, cycle, control_rate=1000.0, plant="lumped", plant_payload=0.5, seed=3)
    sf.simulate(robot, cycle, control_rate=None, sample_rate=1000.0, drive="ideal")
    assert len(seen) == 3
    for keys in seen:
        assert keys == core_keys | {"plant_model"}, keys ^ (core_keys | {"plant_model"})
    stub = ast.parse((Path(sf.__file__).parent / "_core.pyi").read_text())
    (run_dict,) = (n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == "_RunOptions")
    stub_keys = {n.target.id for n in run_dict.body if isinstance(n, ast.AnnAssign)}
    assert stub_keys == core_keys | {"plant_model"}
    # The table as the core applies it: each row's default is what a run gets without it.
    rows = {row[0]: row for row in table}
    assert rows["max_error"][3] == 0.5 and rows["max_error"][2] == "rad"
    assert rows["substeps"][3] == 1 and rows["substeps"][4] == "1 to 1000"
    assert rows["period"][3] is None and "required" in rows["period"][5]
    assert rows["plant"][3] == "rigid" and rows["plant"][4] == '"lumped" | "rigid"'
    assert rows["initial_offset"][3] == [0.0] * 4
    # The Python layer's own copies of the core's ranges and names, kept equal.
    from schoenflies import batch, control, simulation

    def names(*ns: str) -> str:
        return " | ".join(f'"{n}"' for n in ns)

    assert rows["substeps"][4] == f"1 to {simulation.MAX_SUBSTEPS}"
    assert rows["plant"][4] == names(*control.MODELS) == names(*sorted(batch._BATCH_PLANTS))
    assert rows["plant_friction"][4] == names("params", "none")
    assert rows["velocity_estimator"][4] == names("exact", "difference", "filtered")


def test_the_core_refuses_run_options_by_key(robot):
    """``_core.simulate`` only converts: ranges, names and the rules between options are the
    core's, each refused under its key (with the value), an unknown key with the nearest."""
    from schoenflies import _core

    pose = np.tile(robot.home, (11, 1))
    zero = np.zeros((11, 4))
    ctrl = sf.ComputedTorque().build(robot)
    base = {"period": 1e-3, "steps": 10}
    for bad, key, text in (
        ({"torque_limit": [1.0] * 4}, "torque_limit", "did you mean `torque_limits`?"),
        ({"substeps": 1001}, "substeps", "= 1001: must be a whole number of RK4 steps"),
        ({"substeps": 1.5}, "substeps", "substeps = 1.5: expected a whole number"),
        ({"seed": 2**64}, "seed", "0 to 2^64 - 1"),
        ({"seed": -1}, "seed", "`seed` = -1: must be a whole number"),
        ({"plant": "mujoco"}, "plant", 'plant = \'mujoco\': expected "lumped" or "rigid"'),
        ({"velocity_estimator": "kalman"}, "velocity_estimator", "'kalman'"),
        ({"velocity_estimator": "filtered"}, "velocity_cutoff", "needs velocity_cutoff"),
        ({"velocity_cutoff": 100.0}, "velocity_cutoff", "only applies"),
        ({"encoder_counts": 3}, "encoder_counts", "= 3: must be a whole number >= 4"),
        ({"torque_limits": [1.0, -1.0, 1.0, 1.0]}, "torque_limits", "of limb 2"),
        ({"initial_offset": [0.0, 0.0]}, "initial_offset", "expected 4 values, got 2"),
        ({"continuous": 1}, "continuous", "expected true or false"),
    ):
        with pytest.raises(sf.ParameterError) as ei:
            _core.simulate(robot._model, ctrl, 0.0, 1e-3, pose, zero, zero, **base, **bad)
        assert ei.value.key == key, str(ei.value)
        assert text in str(ei.value), str(ei.value)


def test_ctrl_c_interrupts_a_long_run(robot, cycle, monkeypatch):
    import os
    import signal
    import threading

    from schoenflies import _core

    native = _core.simulate
    timers = []

    def start_then_run(*args, **kwargs):
        # SIGINT 0.2 s into the native loop (not during the sampling of the reference).
        timers.append(threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT)))
        timers[-1].start()
        return native(*args, **kwargs)

    monkeypatch.setattr(_core, "simulate", start_then_run)
    # Python's own SIGINT handler, whatever an earlier test or library (a Dask cluster of
    # the session, say) installed: the test is of the native loop's signal check.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt) as ei:
            # About 15 s of work uninterrupted (160 cycles, 8 RK4 steps per period).
            sf.simulate(robot, cycle, cycles=160, substeps=8)
    finally:
        for t in timers:
            t.cancel()
        signal.signal(signal.SIGINT, previous)
    assert len(timers) == 1, "sf.simulate did not go through _core.simulate"
    notes = getattr(ei.value, "__notes__", [])
    assert any(n.startswith("simulation interrupted at t = ") for n in notes), notes


@settings(max_examples=12, deadline=None)
@given(
    kp=st.floats(5.0, 200.0),
    kd=st.floats(0.5, 10.0),
    sensor_delay=st.integers(0, 3),
    delay=st.integers(0, 2),
    counts=st.sampled_from([None, 4096, 2**16]),
)
def test_python_pd_equals_built_in_pd_for_any_gains_and_delays(
    robot, cycle, kp, kd, sensor_delay, delay, counts
):
    kw = dict(sensor_delay=sensor_delay, delay=delay, encoder_counts=counts, max_error=5.0)
    try:
        native = sf.simulate(robot, cycle, PD(kp=kp, kd=kd), **kw)
    except sf.SimulationDivergedError as e:
        with pytest.raises(sf.SimulationDivergedError) as ei:
            sf.simulate(robot, cycle, PythonPD(kp, kd), **kw)
        assert ei.value.time == e.time
        return
    py = sf.simulate(robot, cycle, PythonPD(kp, kd), **kw)
    assert np.abs(py.tau - native.tau).max() <= 1e-12
