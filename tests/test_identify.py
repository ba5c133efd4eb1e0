"""Identification (issue #12): regressor, base parameters, excitation, estimation, logs.

Ground truth is simulated here: the core's rigid plant and MuJoCo run a robot that differs
from the prototype (payload, arm inertia, friction); the identification starts from the
prototype and must find the real robot.
"""

from __future__ import annotations

import math
import subprocess
import sys
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import schoenflies as sf
from conftest import ROBOTS
from schoenflies import IdentificationError, LogError, ParameterError
from schoenflies.identify import (
    Log,
    base_parameters,
    excitation_trajectory,
    fourier_series,
    identify,
    load_log,
    physical_parameters,
    read_csv,
    read_mcap,
    regressor,
    write_mcap,
)
from schoenflies.identify.parameters import parameterisation, pivoted_qr, random_states
from schoenflies.identify.payoff import payoff

#: The measurement model of the realistic data: encoder counts per revolution, torque noise.
ENCODER = 2**17
SIGMA = 0.5  # [N m]


@pytest.fixture(scope="module")
def prior() -> sf.Robot:
    return sf.Robot.prototype()


@pytest.fixture(scope="module")
def real() -> sf.Robot:
    """The robot the data come from: not the prototype."""
    return sf.Robot.prototype().replace(
        payload=0.6,
        payload_inertia=6e-4,
        arm_inertia=0.005,
        viscous=[0.03, 0.05, 0.01, 0.04],
        coulomb=[0.1, 0.3, 0.25, 0.15],
    )


@pytest.fixture(scope="module")
def excitation(prior: sf.Robot) -> sf.CartesianTrajectory:
    return excitation_trajectory(prior, maxiter=25)


def _truth(result: sf.IdentificationResult, robot: sf.Robot) -> np.ndarray:
    return result.base.values(result.parameterisation.of(physical_parameters(robot)))


# ------------------------------------------------------------------- both built-in robots
def _real_of(prior: sf.Robot) -> sf.Robot:
    """The robot the data come from: ``prior`` with another payload, arms and friction."""
    return prior.replace(
        payload=0.6,
        payload_inertia=6e-4,
        arm_inertia=1.25 * prior.params["inertia.arm_inertia"],
        viscous=[0.03, 0.05, 0.01, 0.04],
        coulomb=[0.1, 0.3, 0.25, 0.15],
    )


@pytest.fixture(scope="module", params=ROBOTS)
def pair(request) -> tuple[sf.Robot, sf.Robot]:
    """``(prior, real)`` on each built-in robot (screw prototype and the I4L-type robot)."""
    prior = sf.Robot.builtin(request.param)
    return prior, _real_of(prior)


# ------------------------------------------------------------------------------ regressor
def test_regressor_is_inverse_dynamics_from_python(pair) -> None:
    _, real = pair
    rng = np.random.default_rng(3)
    pose = real.home + rng.uniform(-1, 1, (30, 4)) * [0.08, 0.04, 0.05, 1.0]
    theta = real.inverse_kinematics(pose)
    w, a = rng.uniform(-3, 3, (30, 4)), rng.uniform(-40, 40, (30, 4))
    for distal in ("slender_rod", "end_masses"):
        y, fk_pose = regressor(real, theta, w, a, distal=distal)
        assert y.shape == (30, 4, 24)
        np.testing.assert_allclose(fk_pose, pose, atol=1e-10)
        if distal == "slender_rod":  # the plant's model
            want = real.inverse_dynamics(theta, w, a, model="rigid", friction="plant", pose=pose)
            np.testing.assert_allclose(y @ physical_parameters(real), want, rtol=0, atol=1e-12 * 50)


@pytest.mark.parametrize("limbs", ["shared", "separate"])
@pytest.mark.parametrize("distal", ["slender_rod", "end_masses"])
def test_base_parameters_reproduce_the_torque_on_fresh_states(pair, limbs, distal) -> None:
    # The reduction found at one set of states must hold at others: Y p = Y_b beta(p) for any
    # p (known parameters at 0), and its size is the rank of Y by SVD (another algorithm than
    # the pivoted QR). Expected values computed here for each robot, never copied from one.
    prior, _ = pair
    bp = base_parameters(prior, limbs=limbs, distal=distal)
    par = parameterisation(limbs)
    rng = np.random.default_rng(11)
    y, _ = regressor(prior, *random_states(prior, 150, rng), distal=distal)
    a = (y @ par.matrix).reshape(-1, len(par.names))
    free = a[:, list(bp.free)]
    scaled = free / np.linalg.norm(free, axis=0)
    sv = np.linalg.svd(scaled, compute_uv=False)
    assert int(np.sum(sv > 1e-7 * sv[0])) == len(bp.base), (sv[-4:], bp.describe())
    for _ in range(3):
        p = np.zeros(len(par.names))
        p[list(bp.free)] = rng.uniform(0.01, 1.0, len(bp.free))
        tau = a @ p
        np.testing.assert_allclose(
            a[:, list(bp.base)] @ bp.values(p), tau, rtol=0, atol=1e-9 * np.max(np.abs(tau))
        )


def test_noisy_core_log_recovers_ground_truth(pair) -> None:
    # Ground truth simulated here: the real robot on the core's rigid plant, computed torque
    # at 1 kHz; the log as an encoder of 2^17 counts and torque noise of 0.5 N m record it.
    # The estimates are within 3.5 of their standard deviations of the truth.
    prior, real = pair
    exc = excitation_trajectory(prior, maxiter=5)
    res = sf.simulate(
        real,
        exc,
        sf.ComputedTorque(model="rigid", friction="params"),
        control_rate=1000.0,
        cycles=4,
        drive="ideal",
    )
    log = load_log(res).with_measurement(encoder_counts=ENCODER, torque_noise=SIGMA, seed=4)
    result = identify(prior, log)
    truth = _truth(result, real)
    z = (result.beta - truth) / result.beta_std
    assert np.all(np.abs(z) <= 3.5), dict(zip(result.base.base_names, z, strict=True))
    m, s = result.payload
    assert s is not None and abs(m - 0.6) <= 4 * s + 1e-3, (m, s)


def test_base_parameters_match_the_hand_derivation(prior: sf.Robot) -> None:
    b = prior.params["geometry.b"]
    rod = base_parameters(prior)
    # Slender rods: every shared parameter is identifiable once the carrier sub-platform is known.
    assert rod.dependent == () and len(rod.base) == 14
    # Without it, the end effector and the carrier sub-platform only appear as their sum; their
    # columns are equal, and the tie goes to the earlier parameter whatever the rounding.
    both = base_parameters(prior, known=())
    assert [both.names[d] for d in both.dependent] == ["ee_payload_mass"]
    assert "carrier_mass +1 ee_payload_mass" in both.base_names
    # The paper's end masses: m_d / 2 at the elbow is b^2 / 2 of inertia, b / 2 of moment.
    ends = base_parameters(prior, distal="end_masses")
    names = ends.base_names
    assert f"arm_inertia {b * b / 2:+.6g} distal_mass" in names
    assert f"arm_moment {b / 2:+.6g} distal_mass" in names
    assert "slider_mass +1 distal_mass" in names  # two limbs on the slider, half a link each
    text = ends.describe()
    assert "not identifiable alone" in text and "distal_mass" in text
    # Per limb: the end-mass model leaves each limb's distal mass in combinations.
    sep = base_parameters(prior, limbs="separate", distal="end_masses")
    assert len(sep.base) == 19
    assert [sep.names[d] for d in sep.dependent] == [f"distal_mass_{i}" for i in range(1, 5)]


def test_pivoted_qr_is_lapack_s_and_breaks_ties_by_column_order() -> None:
    import scipy.linalg

    rng = np.random.default_rng(3)
    a = rng.standard_normal((30, 6)) * np.array([1.0, 5.0, 2.0, 0.5, 3.0, 1.5])
    d, piv = pivoted_qr(a)
    _, r, p = scipy.linalg.qr(a, pivoting=True)
    np.testing.assert_array_equal(piv, p)
    np.testing.assert_allclose(d, np.abs(np.diag(r)), rtol=1e-12)
    # Columns equal but for rounding: LAPACK takes the (barely) longer, later one; here the
    # earlier one pivots and the later one is the dependent column, in either case.
    x, y = 3.0 * rng.standard_normal(20), rng.standard_normal(20)
    for c in (np.column_stack([x, y, x * (1 + 1e-13)]), np.column_stack([x * (1 + 1e-13), y, x])):
        d, piv = pivoted_qr(c)
        assert list(piv) == [0, 1, 2] and d[2] < 1e-12 * d[0]
    _, _, p = scipy.linalg.qr(np.column_stack([x, y, x * (1 + 1e-13)]), pivoting=True)
    assert p[0] == 2  # what the tie rule is for
    assert np.all(pivoted_qr(np.zeros((3, 2)))[0] == 0.0)


# ----------------------------------------------------------------------------- excitation
@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    harmonics=st.integers(2, 8),
    period=st.floats(0.5, 4.0),
)
def test_fourier_series_is_rest_to_rest_and_consistent(
    seed: int, harmonics: int, period: float
) -> None:
    c = np.random.default_rng(seed).standard_normal((4, 2, harmonics - 1)) * 0.05
    centre = np.array([0.0, 0.0, -0.5, 0.0])
    t = np.linspace(0.0, period, 4001)
    p, v, a = fourier_series(c, period, t, centre)
    np.testing.assert_allclose(p[0], centre, atol=1e-15)
    np.testing.assert_allclose(v[[0, -1]], 0.0, atol=1e-13)
    np.testing.assert_allclose(a[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(p[-1], p[0], atol=1e-13)
    h = t[1] - t[0]
    # Central differences (error h^2/6 of the third derivative) against the closed form.
    scale_v = 1e-5 * (1 + np.max(np.abs(a))) * harmonics / period
    scale_a = 1e-5 * (1 + np.max(np.abs(a))) * (harmonics / period) ** 2
    np.testing.assert_allclose((p[2:] - p[:-2]) / (2 * h), v[1:-1], atol=scale_v)
    np.testing.assert_allclose((v[2:] - v[:-2]) / (2 * h), a[1:-1], atol=scale_a)


def test_excitation_respects_its_limits_and_beats_its_start(
    prior: sf.Robot, excitation: sf.CartesianTrajectory
) -> None:
    m = excitation.meta
    hw = np.array(m["half_widths"])
    dev = np.abs(excitation.pose - np.array(m["centre"]))
    assert np.all(dev <= hw * (1 + 1e-9))
    th, thd, thdd = excitation.joint_reference(prior)
    tau = prior.inverse_dynamics(th, thd, thdd, model="rigid", friction="plant")
    assert np.max(np.abs(tau)) <= 0.8 * 80.0
    np.testing.assert_allclose(excitation.pose_dot[[0, -1]], 0.0, atol=1e-12)
    # The optimiser lowers the condition number below its random start (same seed, no
    # iterations beyond the first).
    start = excitation_trajectory(prior, maxiter=1)
    assert m["condition_number"] < start.meta["condition_number"]
    excitation.check(prior)


def test_excitation_box_outside_the_workspace_is_named(prior: sf.Robot) -> None:
    with pytest.raises(sf.TrajectoryError, match="excitation box") as e:
        excitation_trajectory(prior, half_widths=(0.6, 0.05, 0.05, 0.5), maxiter=1)
    assert e.value.key == "half_widths"
    with pytest.raises(ParameterError, match="torque_margin"):
        excitation_trajectory(prior, torque_margin=1.0)
    with pytest.raises(ParameterError, match="whole number of periods"):
        excitation_trajectory(prior, 2.5, period=1.0)


# ---------------------------------------------------------- noise-free closed loop: 1e-6
def test_noise_free_rigid_closed_loop_recovers_base_parameters(
    prior: sf.Robot, real: sf.Robot, excitation: sf.CartesianTrajectory
) -> None:
    # Continuous-time computed torque (the torque sample is the torque at t_k), exact
    # measurements; 16 RK4 steps per 0.5 ms sample so the plant is integrated to ~1e-9.
    res = sf.simulate(
        real,
        excitation,
        sf.ComputedTorque(model="rigid", friction="params"),
        control_rate=None,
        sample_rate=2000.0,
        substeps=16,
        cycles=3,
        drive="ideal",
    )
    log = load_log(res).slice(0.1, 10.0)  # past the controller's 1 ms start transient
    result = identify(prior, log, cutoff=None)
    # An excitation identifies every base parameter (the cycle log does not: see
    # tests/test_identify_feedback.py), each excited well above min_excitation.
    assert result.not_identified == {} and result.identifiable == tuple(result.base.base_names)
    assert result.excitation is not None and np.all(result.excitation > 0.1)
    truth = _truth(result, real)
    rel = np.abs(result.beta - truth) / np.abs(truth)
    assert np.max(rel) < 1e-6, dict(zip(result.base.base_names, rel, strict=True))
    m, _ = result.payload
    assert abs(m - 0.6) < 1e-6
    # Limb by limb: 23 base parameters (every limb's arm and distal link), as exact.
    per_limb = identify(prior, log, cutoff=None, limbs="separate")
    truth = _truth(per_limb, real)
    assert len(truth) == 23
    assert np.max(np.abs(per_limb.beta - truth) / np.abs(truth)) < 1e-6


def test_identified_robot_round_trips_as_toml(
    prior: sf.Robot, real: sf.Robot, excitation: sf.CartesianTrajectory, tmp_path
) -> None:
    res = sf.simulate(
        real,
        excitation,
        sf.ComputedTorque(model="rigid", friction="params"),
        control_rate=1000.0,
        cycles=2,
        substeps=4,
        drive="ideal",
    )
    result = identify(prior, res)
    path = tmp_path / "robot.toml"
    result.robot.to_toml(path)
    back = sf.Robot.from_toml(path)
    assert back == result.robot
    got = result.parameterisation.of(physical_parameters(back))
    np.testing.assert_allclose(got, result.values, rtol=1e-9, atol=1e-12)
    # The CSV a SimulationResult writes is a log (its torques are held commands).
    csv = tmp_path / "run.csv"
    res.to_csv(csv)
    again = identify(prior, read_csv(csv, hold=True))
    np.testing.assert_allclose(again.beta, result.beta, rtol=1e-9)
    # A bound the data push against is active and reported (the true value is 0.1 N m).
    bounded = identify(prior, res, bounds={"coulomb_1": (0.12, math.inf)})
    assert bounded.parameters["coulomb_1"] == pytest.approx(0.12)
    assert bounded.at_bound == ("coulomb_1",)
    assert "on a physical bound" in bounded.table()
    # The logged rates instead of the differentiated angles: the same robot within noise.
    rates = identify(prior, read_csv(csv, hold=True), velocity="log")
    np.testing.assert_allclose(rates.beta, result.beta, rtol=0.02)


# ----------------------------------------------------------------------- MuJoCo, realistic
@pytest.fixture(scope="module")
def mujoco_runs(real: sf.Robot, excitation: sf.CartesianTrajectory):
    pytest.importorskip("mujoco")
    ctrl = sf.ComputedTorque(model="rigid", friction="params")
    ident = sf.simulate(
        real, excitation, ctrl, plant="mujoco", control_rate=1000.0, cycles=5, drive="ideal"
    )
    cycle = sf.pick_and_place_cycle(robot=real)
    check = sf.simulate(
        real, cycle, ctrl, plant="mujoco", control_rate=1000.0, cycles=2, drive="ideal"
    )
    return ident, check


@pytest.fixture(scope="module")
def realistic(prior: sf.Robot, mujoco_runs):
    ident, _ = mujoco_runs
    log = load_log(ident).with_measurement(encoder_counts=ENCODER, torque_noise=SIGMA, seed=1)
    return identify(prior, log)


@pytest.mark.mujoco
def test_mujoco_with_quantisation_noise_and_friction(
    realistic: sf.IdentificationResult, real: sf.Robot, mujoco_runs
) -> None:
    result = realistic
    truth = _truth(result, real)
    z = (result.beta - truth) / result.beta_std
    assert np.all(np.abs(z) <= 3.0), dict(zip(result.base.base_names, z, strict=True))
    m, s = result.payload
    assert abs(m - 0.6) <= 0.03 * 0.6, (m, s)
    assert s is not None and s < 0.01
    # Torque prediction on another trajectory, the pick-and-place cycle (measured the same
    # way, new noise): no more than 1.2 x the injected noise. Its content reaches 60 Hz.
    _, check = mujoco_runs
    log = load_log(check).with_measurement(encoder_counts=ENCODER, torque_noise=SIGMA, seed=2)
    pred = result.predict(log, cutoff=60.0)
    assert pred.rms_total <= 1.2 * SIGMA, pred.rms
    fig = pred.plot()
    assert len(fig.axes) == 4 and "N m" in fig.axes[0].get_ylabel()


@pytest.mark.mujoco
def test_payoff_identified_model_tracks_better(
    realistic: sf.IdentificationResult, prior: sf.Robot, real: sf.Robot
) -> None:
    table = payoff(real, {"nominal": prior, "identified": realistic.robot}, cycles=2)
    nom, ide = table.row("nominal"), table.row("identified")
    assert ide.peak_e_mrad < 0.2 * nom.peak_e_mrad
    assert ide.peak_position_error_mm < nom.peak_position_error_mm
    assert "| identified |" in table.markdown()


# ------------------------------------------------------------------------------- bad logs
def _log_arrays(res: sf.SimulationResult):
    return res.t.copy(), res.theta.copy(), res.tau.copy()


@pytest.fixture(scope="module")
def short_run(real: sf.Robot, excitation: sf.CartesianTrajectory) -> sf.SimulationResult:
    return sf.simulate(
        real,
        excitation,
        sf.ComputedTorque(model="rigid", friction="params"),
        control_rate=500.0,
        cycles=1,
        drive="ideal",
    )


def _write_csv(path, t, theta, tau, drop: str | None = None) -> None:
    cols = {"t_s": t}
    for i in range(4):
        cols[f"theta_{i + 1}_rad"] = theta[:, i]
        cols[f"tau_{i + 1}_Nm"] = tau[:, i]
    if drop:
        cols.pop(drop)
    np.savetxt(
        path,
        np.column_stack(list(cols.values())),
        delimiter=",",
        header=",".join(cols),
        comments="",
        fmt="%.17g",
    )


def test_bad_csv_logs_are_named(tmp_path, short_run, prior: sf.Robot) -> None:
    t, th, tau = _log_arrays(short_run)
    p = tmp_path / "log.csv"
    _write_csv(p, t[:20], th[:20], tau[:20])
    with pytest.raises(LogError, match="20 samples") as e:
        identify(prior, p)
    assert e.value.key == "t"
    _write_csv(p, t, th, tau, drop="tau_3_Nm")
    with pytest.raises(LogError, match=r"missing column.*tau_3_Nm") as e:
        read_csv(p)
    assert e.value.key == "tau_3_Nm"
    th2 = th.copy()
    th2[123, 1] = np.nan
    _write_csv(p, t, th2, tau)
    with pytest.raises(LogError, match="theta of joint 2 is nan at sample 123") as e:
        read_csv(p)
    assert e.value.sample == 123 and e.value.time == pytest.approx(t[123])
    t2 = t.copy()
    t2[200] = t2[198]
    _write_csv(p, t2, th, tau)
    with pytest.raises(LogError, match="not strictly increasing at sample 200") as e:
        read_csv(p)
    assert e.value.sample == 200
    t3 = t.copy()
    t3[300:] += 0.5
    _write_csv(p, t3, th, tau)
    with pytest.raises(LogError, match="gap"):
        read_csv(p)
    _write_csv(p, t, th, tau)
    lines = p.read_text().splitlines()
    cells = lines[7].split(",")
    cells[3] = "n/a"
    lines[7] = ",".join(cells)
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogError, match=r"line 8, column theta_2_rad: 'n/a' is not a number") as e:
        read_csv(p)
    assert e.value.key == "theta_2_rad"
    p.write_text("t_s,theta_1_rad\n0,abc\n")
    with pytest.raises(LogError, match="missing column"):
        read_csv(p)
    with pytest.raises(LogError, match="unknown log format"):
        load_log(tmp_path / "log.txt")


def test_a_log_that_does_not_excite_names_the_parameters(prior: sf.Robot, real: sf.Robot) -> None:
    # The robot held still at home: no rate, no acceleration, one pose. Nothing but gravity
    # reaches the torques, so friction and inertias are not excited, and the four gravity
    # torques of one pose cannot split the masses (each with a standard deviation > 100 %).
    t = np.linspace(0.0, 1.0, 1001)
    still = np.tile(real.home, (t.size, 1))
    traj = sf.CartesianTrajectory(t, still, 0 * still, 0 * still)
    res = sf.simulate(
        real,
        traj,
        sf.ComputedTorque(model="rigid", friction="params"),
        control_rate=1000.0,
        drive="ideal",
    )
    log = load_log(res).with_measurement(encoder_counts=ENCODER, torque_noise=SIGMA)
    with pytest.raises(IdentificationError, match="does not excite") as e:
        identify(prior, log)
    for name in ("arm_inertia", "ee_payload_inertia", "viscous_2", "coulomb_4"):
        assert name in e.value.value, e.value.value
    assert "not excited by this log" in str(e.value) and "standard deviation" in str(e.value)
    # Holding the unidentifiable ones at the prior leaves nothing to estimate: said so, not a
    # result that silently equals the prior.
    with pytest.raises(IdentificationError, match="nothing is identifiable") as e:
        identify(prior, log, unexcited="prior")
    assert len(e.value.value) == 14


def test_bad_options(prior: sf.Robot, short_run) -> None:
    with pytest.raises(ParameterError, match="cutoff"):
        identify(prior, short_run, cutoff=300.0)
    with pytest.raises(ParameterError, match="unknown parameter 'payload'"):
        identify(prior, short_run, known=("payload",))
    with pytest.raises(ParameterError, match="limbs"):
        identify(prior, short_run, limbs="some")
    with pytest.raises(LogError, match=r"expected a \.csv or \.mcap path"):
        identify(prior, 42)
    with pytest.raises(ParameterError, match="unknown parameter 'friction'"):
        identify(prior, short_run, bounds={"friction": (0.0, 1.0)})
    sep = identify(prior, short_run, limbs="separate", unexcited="prior")
    with pytest.raises(ParameterError, match="per-limb"):
        _ = sep.robot


# ------------------------------------------------------------------------------------ MCAP
def test_mcap_round_trip_irregular_stamps_and_unknown_topics(tmp_path, short_run) -> None:
    pytest.importorskip("mcap_ros2")
    path = tmp_path / "run.mcap"
    short_run.to_mcap(path)
    log = read_mcap(path)
    np.testing.assert_allclose(log.t, short_run.t, atol=1e-9)
    np.testing.assert_array_equal(log.theta, short_run.theta)
    np.testing.assert_array_equal(log.tau, short_run.tau)
    np.testing.assert_array_equal(log.theta_dot, short_run.theta_dot)
    # The numpy CDR decoder against mcap-ros2-support's generic one, message by message.
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from schoenflies.identify.logs import _cdr_joint_state

    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, raw, msg in reader.iter_decoded_messages(topics=["/joint_states"]):
            sec, nsec, names, pos, vel, eff = _cdr_joint_state(raw.data)
            assert (sec, nsec, names) == (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.name)
            assert pos.tolist() == msg.position and eff.tolist() == msg.effort
            assert vel.tolist() == msg.velocity
    with pytest.raises(ValueError, match="little-endian"):
        _cdr_joint_state(b"\x00\x00\x00\x00" + bytes(40))
    with pytest.raises(LogError, match=r"unknown topic '/nope'.*/joint_states") as e:
        read_mcap(path, topic="/nope")
    assert e.value.key == "topic"
    with pytest.raises(LogError, match="carries geometry_msgs/msg/PoseStamped"):
        read_mcap(path, topic="/platform_pose")
    with pytest.raises(LogError, match=r"not .*theta9"):
        read_mcap(path, joint_names=("theta1", "theta2", "theta3", "theta9"))
    # Irregular stamps (jitter of 20 % of the period) are resampled onto a uniform grid.
    rng = np.random.default_rng(0)
    t = short_run.t + rng.uniform(-0.2, 0.2, short_run.t.size) / 500.0
    t[0] = short_run.t[0]
    jittered = types.SimpleNamespace(
        t=t,
        theta=short_run.theta,
        theta_dot=short_run.theta_dot,
        tau=short_run.tau,
        theta_d=short_run.theta_d,
        theta_dot_d=short_run.theta_dot_d,
        pose=short_run.pose,
    )
    p2 = tmp_path / "jitter.mcap"
    write_mcap(jittered, p2)
    log2 = read_mcap(p2)
    assert any("resampled" in n for n in log2.notes)
    assert np.ptp(np.diff(log2.t)) < 1e-9
    # Non-monotonic stamps are an error with the sample.
    t[50] = t[48]
    write_mcap(types.SimpleNamespace(**{**jittered.__dict__, "t": t}), p2)
    with pytest.raises(LogError, match="not strictly increasing at sample"):
        read_mcap(p2)


def test_log_validation_and_measurement_model(short_run) -> None:
    log = load_log(short_run)
    assert log.hold and log.rate == pytest.approx(500.0)
    m = log.with_measurement(encoder_counts=ENCODER, torque_noise=0.1, seed=3)
    q = 2 * math.pi / ENCODER
    np.testing.assert_allclose(np.round(m.theta / q) * q, m.theta, atol=1e-15)
    assert np.max(np.abs(m.theta - log.theta)) <= q / 2 + 1e-15
    assert np.std(m.tau - log.tau) == pytest.approx(0.1, rel=0.1)
    with pytest.raises(LogError, match="shape"):
        Log(log.t, log.theta[:, :3], log.tau)


# ------------------------------------------------------------------------------------- CLI
def test_cli_excite_and_identify(tmp_path) -> None:
    from typer.testing import CliRunner

    from schoenflies.cli import app

    runner = CliRunner()
    traj, run = tmp_path / "traj.csv", tmp_path / "run.csv"
    r = runner.invoke(
        app, ["excite", "--out", str(traj), "--maxiter", "3", "--log", str(run), "--duration", "3"]
    )
    assert r.exit_code == 0, r.output
    assert traj.exists() and run.exists() and "condition number" in r.output
    out = tmp_path / "id"
    r = runner.invoke(app, ["identify", str(run), "--out", str(out)])
    assert r.exit_code == 0, r.output
    for name in ("robot.toml", "report.md", "fit.png", "parameters.json"):
        assert (out / name).exists(), name
    report = (out / "report.md").read_text()
    assert "| identified |" in report and "base parameters" in report
    sf.Robot.from_toml(out / "robot.toml")
    # A bad log: one line on stderr, exit status 2.
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,theta_1_rad\n0,0\n")
    proc = subprocess.run(
        [sys.executable, "-m", "schoenflies.cli", "identify", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and "missing column" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ROBOTS)
def test_random_states_pass_the_core_usability_check(name: str) -> None:
    """random_states keeps only poses the core's `usable` accepts with a 10x singularity
    margin; checked here independently: forward kinematics of the returned angles gives a pose
    whose inverse kinematics closes, whose measures clear 10x the thresholds, and whose joints
    lie within the robot file's limits."""
    robot = sf.Robot.builtin(name)
    theta, _, _ = random_states(robot, 60, np.random.default_rng(3))
    assert theta.shape == (60, 4)
    pose = robot.forward_kinematics(theta)
    np.testing.assert_allclose(robot.inverse_kinematics(pose), theta, atol=1e-9)
    m = robot.singularity_measures(pose)
    thr = robot.singularity_thresholds
    assert np.all(np.abs(m["det_jx_normalized"]) > 10 * thr["parallel"])
    assert np.all(m["min_jtheta_normalized"] > 10 * thr["serial"])
    lo, hi = robot.joint_limits
    assert np.all((theta >= lo) & (theta <= hi))
    with pytest.raises(ParameterError, match="usable poses"):
        random_states(robot, 5, np.random.default_rng(0), half_widths=[5.0, 5.0, 5.0, 0.0])
