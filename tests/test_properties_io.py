"""Property tests of the data paths around the core (hypothesis), each against an independent
reference:

- the quintic Hermite of a plain ``CartesianTrajectory``: polynomials of degree <= 5
  reproduced exactly (``numpy.polynomial``), a sextic not; C2 at the knots (both sides);
- ``from_waypoints``: straight segments timed by the textbook's cycloidal, 3-4-5 and
  4-5-6-7 laws (written here);
- ``from_csv``: samples of a polynomial of degree <= the spline's degree, columns shuffled
  and an extra column, give the polynomial and its derivatives; ``to_csv`` and
  ``to_control_table`` read back by numpy equal the samples bit for bit;
- robot files: every key of the schema drawn over its whole range survives
  ``dump_toml`` -> ``load_toml`` bit for bit; the physical keys through
  ``Robot.to_toml`` -> ``Robot.from_toml`` as well;
- sweep specs in every accepted form (nested tables, a single dict, numpy arrays, list-valued
  keys) against a flattening and ``itertools.product`` written here;
- the Pareto front (``_pareto.nondominated`` in 1 to 4 objectives with ties and NaN, and
  ``design.pareto_front``) against the O(n^2) definition;
- the identification log's resampling of irregular stamps: torques by ``numpy.interp``,
  angles exact for cubic motion (the cubic spline's reproduction).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.polynomial import polynomial as npoly

import schoenflies as sf
from schoenflies import params as P
from schoenflies._pareto import nondominated
from schoenflies.design import pareto_front
from schoenflies.sweep import expand_spec, normalize_spec

SEEDS = st.integers(0, 2**32 - 1)
TMP = [HealthCheck.function_scoped_fixture]


def _poly(rng: np.random.Generator, degree: int, t0: float) -> np.ndarray:
    """Coefficients (degree + 1, 4) of a random polynomial per coordinate, in (t - t0), scaled
    so that every term is O(1) over the span."""
    return rng.normal(size=(degree + 1, 4)) / np.arange(1, degree + 2)[:, None]


def _eval(c: np.ndarray, t: np.ndarray, t0: float, der: int = 0) -> np.ndarray:
    return np.column_stack([npoly.polyval(t - t0, npoly.polyder(c[:, j], der)) for j in range(4)])


# ---- the quintic Hermite ------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(degree=st.integers(0, 5), n=st.integers(2, 9), seed=SEEDS)
def test_hermite_reproduces_polynomials_up_to_degree_five(degree, n, seed):
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.4, n - 1))])
    c = _poly(rng, degree, t[0])
    traj = sf.CartesianTrajectory(t, _eval(c, t, 0.0), _eval(c, t, 0.0, 1), _eval(c, t, 0.0, 2))
    tt = rng.uniform(t[0], t[-1], 50)
    p, v, a = traj.sample(tt)
    np.testing.assert_allclose(p, _eval(c, tt, 0.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, _eval(c, tt, 0.0, 1), rtol=0, atol=1e-10)
    np.testing.assert_allclose(a, _eval(c, tt, 0.0, 2), rtol=0, atol=1e-8)


@settings(max_examples=10, deadline=None)
@given(n=st.integers(2, 6), seed=SEEDS)
def test_hermite_does_not_reproduce_a_sextic(n, seed):
    """The reference above can fail: a degree-6 term is not in the interpolant's space."""
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 0.4, n - 1))])
    c = np.zeros((7, 4))
    c[6] = 1.0
    traj = sf.CartesianTrajectory(t, _eval(c, t, 0.0), _eval(c, t, 0.0, 1), _eval(c, t, 0.0, 2))
    mid = 0.5 * (t[:-1] + t[1:])
    # Between nodes h apart the error of t^6 is (t - a)^3 (t - b)^3: h^6 / 64 at the middle.
    err = np.abs(traj.sample(mid)[0] - _eval(c, mid, 0.0))
    np.testing.assert_allclose(err[:, 0], np.diff(t) ** 6 / 64, rtol=1e-6)


def _quintic_pieces(t, pose, vel, acc):
    """Per interval, the quintic in ``s = t - t_k`` with the nodes' value, rate and acceleration
    at both ends (a 6 x 6 solve per interval): coefficients (N - 1, 6, 4)."""
    out = []
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        a = np.zeros((6, 6))
        for i in range(6):
            a[0, i] = 1.0 if i == 0 else 0.0
            a[1, i] = 1.0 if i == 1 else 0.0
            a[2, i] = 2.0 if i == 2 else 0.0
            a[3, i] = h**i
            a[4, i] = i * h ** (i - 1) if i >= 1 else 0.0
            a[5, i] = i * (i - 1) * h ** (i - 2) if i >= 2 else 0.0
        rhs = np.stack([pose[k], vel[k], acc[k], pose[k + 1], vel[k + 1], acc[k + 1]])
        out.append(np.linalg.solve(a, rhs))
    return np.array(out)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(3, 10), seed=SEEDS)
def test_hermite_is_the_c2_quintic_through_the_nodes(n, seed):
    """Random nodes: the interpolant is, on every interval, the quintic with the nodes' value,
    rate and acceleration at both ends, so its pieces meet at the knots with equal value, rate
    and acceleration (C2); checked inside each interval and within 1e-9 s of every knot."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.3, n))
    pose, vel, acc = (rng.normal(size=(n, 4)) for _ in range(3))
    traj = sf.CartesianTrajectory(t, pose, vel, acc)
    pieces = _quintic_pieces(t, pose, vel, acc)
    # C2 of the reference itself: each piece ends at the next node's data.
    for k in range(n - 1):
        h = t[k + 1] - t[k]
        for der, node in enumerate((pose, vel, acc)):
            end = _eval(pieces[k], np.array([h]), 0.0, der)[0]
            np.testing.assert_allclose(end, node[k + 1], rtol=1e-9, atol=1e-9)
    d = 1e-9
    tt = np.concatenate([
        (t[:-1] + rng.uniform(0.0, 1.0, (4, n - 1)) * np.diff(t)).ravel(),
        t[1:-1] - d, t[1:-1] + d, t,
    ])  # fmt: skip
    which = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, n - 2)
    for der, got in enumerate(traj.sample(tt)):
        want = np.stack(
            [
                _eval(pieces[w], np.array([x - t[w]]), 0.0, der)[0]
                for w, x in zip(which, tt, strict=True)
            ]
        )
        scale = 1.0 + np.abs(want).max()
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * scale)


# ---- waypoints -----------------------------------------------------------------------------

#: The rest-to-rest laws as the textbook writes them (q, dq/dtau, d2q/dtau2 on tau in [0, 1]).
_LAWS = {
    "cycloidal": (
        lambda u: u - np.sin(2 * np.pi * u) / (2 * np.pi),
        lambda u: 1 - np.cos(2 * np.pi * u),
        lambda u: 2 * np.pi * np.sin(2 * np.pi * u),
    ),
    "poly5": (
        lambda u: 10 * u**3 - 15 * u**4 + 6 * u**5,
        lambda u: 30 * u**2 - 60 * u**3 + 30 * u**4,
        lambda u: 60 * u - 180 * u**2 + 120 * u**3,
    ),
    "poly7": (
        lambda u: 35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7,
        lambda u: 140 * u**3 - 420 * u**4 + 420 * u**5 - 140 * u**6,
        lambda u: 420 * u**2 - 1680 * u**3 + 2100 * u**4 - 840 * u**5,
    ),
}


@settings(max_examples=30, deadline=None)
@given(k=st.integers(2, 5), law=st.sampled_from(sorted(_LAWS)), seed=SEEDS)
def test_waypoints_move_on_straight_segments_by_the_motion_law(k, law, seed):
    rng = np.random.default_rng(seed)
    poses = rng.normal(scale=0.05, size=(k, 4))
    times = 0.5 + np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.5, k - 1))])
    traj = sf.from_waypoints(poses, times=times, motion_law=law, sample_rate=500.0)
    tt = rng.uniform(times[0], times[-1], 60)
    seg = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, k - 2)
    span = times[seg + 1] - times[seg]
    u = (tt - times[seg]) / span
    q, dq, ddq = _LAWS[law]
    step = poses[seg + 1] - poses[seg]
    p, v, a = traj.sample(tt)
    np.testing.assert_allclose(p, poses[seg] + step * q(u)[:, None], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, step * (dq(u) / span)[:, None], rtol=0, atol=1e-10)
    np.testing.assert_allclose(a, step * (ddq(u) / span**2)[:, None], rtol=0, atol=1e-7)
    # The samples are the law at the grid's times, the waypoints at theirs.
    np.testing.assert_allclose(traj.sample(times)[0], poses, rtol=0, atol=1e-12)
    assert traj.t[0] == times[0] and traj.t[-1] == pytest.approx(times[-1], abs=1e-12)


# ---- CSV and control tables ----------------------------------------------------------------


@settings(max_examples=25, deadline=None, suppress_health_check=TMP)
@given(degree=st.integers(3, 5), poly=st.integers(0, 5), n=st.integers(8, 40), seed=SEEDS)
def test_from_csv_of_polynomial_samples_gives_the_polynomial(tmp_path, degree, poly, n, seed):
    degree = max(degree, poly)
    rng = np.random.default_rng(seed)
    t = 1.5 + np.cumsum(rng.uniform(0.01, 0.05, n))
    c = _poly(rng, poly, t[0])
    pose = _eval(c, t, t[0])
    cols = {"t": t, "x": pose[:, 0], "y": pose[:, 1], "z": pose[:, 2], "phi": pose[:, 3]}
    cols["note"] = rng.normal(size=n)  # ignored
    order = list(rng.permutation(list(cols)))
    path = tmp_path / f"poly_{seed}.csv"
    lines = ["# a comment", ",".join(order)]
    lines += [",".join(repr(float(cols[k][i])) for k in order) for i in range(n)]
    path.write_text("\n".join(lines) + "\n")
    traj = sf.from_csv(path, degree=degree)
    np.testing.assert_array_equal(traj.t, t)
    np.testing.assert_allclose(traj.pose, pose, rtol=0, atol=1e-12)
    # The interpolating spline of degree >= poly is the polynomial itself.
    np.testing.assert_allclose(traj.pose_dot, _eval(c, t, t[0], 1), rtol=0, atol=1e-7)
    np.testing.assert_allclose(traj.pose_ddot, _eval(c, t, t[0], 2), rtol=0, atol=1e-4)


@settings(max_examples=20, deadline=None, suppress_health_check=TMP)
@given(n=st.integers(2, 30), seed=SEEDS, rate=st.floats(50.0, 2000.0))
def test_csv_and_control_table_read_back_by_numpy(tmp_path, n, seed, rate):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(1e-3, 0.05, n)) - 0.01
    pose, vel, acc = (rng.normal(size=(n, 4)) for _ in range(3))
    traj = sf.CartesianTrajectory(t, pose, vel, acc)
    path = tmp_path / f"traj_{seed}.csv"
    traj.to_csv(path)
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=2, ndmin=2)
    assert path.read_text().splitlines()[1] == "t,x,y,z,phi"
    np.testing.assert_array_equal(data, np.column_stack([t, pose]))
    table = tmp_path / f"table_{seed}.txt"
    rows = traj.to_control_table(table, rate=rate)
    head = np.loadtxt(table, max_rows=1)
    body = np.loadtxt(table, skiprows=1, ndmin=2)
    steps = math.floor((t[-1] - t[0]) * rate + 1e-9)
    assert rows == steps + 1 == body.shape[0] == int(head[2])
    assert head[0] == t[0] and head[1] == pytest.approx(1.0 / rate, rel=1e-15)
    grid = t[0] + np.arange(rows) / rate
    p, v, a = traj.sample(np.minimum(grid, t[-1]))
    np.testing.assert_allclose(body, np.hstack([p, v, a]), rtol=1e-15, atol=1e-15)


# ---- robot files over the schema's ranges --------------------------------------------------


def _real(key: P.Key) -> st.SearchStrategy[float]:
    lo, hi = key.min, key.max
    return st.one_of(
        st.floats(lo, hi, exclude_min=key.min_open, allow_subnormal=True),
        st.sampled_from([x for x in (lo, hi) if not (x == lo and key.min_open)]),
    )


def _value(key: P.Key) -> st.SearchStrategy:
    if key.kind == "real":
        return _real(key)
    if key.kind == "per_joint":
        return st.lists(_real(key), min_size=4, max_size=4)
    if key.kind == "vector":
        return st.lists(_real(key), min_size=3, max_size=3)
    if key.kind == "choice":
        return st.sampled_from(key.choices)
    if key.kind == "mode":
        return st.sampled_from(sf.ALL_MODES)
    if key.kind == "limb_real":
        return st.lists(_real(key), min_size=4, max_size=4)
    if key.kind == "limb_point":
        return st.lists(st.lists(_real(key), min_size=3, max_size=3), min_size=4, max_size=4)
    if key.kind == "limb_choice":
        return st.lists(st.sampled_from(key.choices), min_size=4, max_size=4)
    raise AssertionError(f"a schema kind this test does not know: {key.kind}")


ALL_KEYS = st.fixed_dictionaries({k.name: _value(k) for k in P.SCHEMA})


@settings(max_examples=40, deadline=None, suppress_health_check=TMP)
@given(flat=ALL_KEYS)
def test_every_schema_value_survives_dump_and_load(tmp_path, flat):
    text = P.dump_toml(flat)
    path = tmp_path / "robot.toml"
    path.write_text(text)
    back = P.load_toml(path)
    assert back == flat  # floats bit for bit (repr), lists, choices
    assert P.dump_toml(back) == text


#: Keys that leave the geometry (and so the home pose) alone: drawn over their whole range.
PHYSICAL = [
    k for k in P.SCHEMA if k.section in ("inertia", "friction") or k.name == "limits.torque_max"
]


PROTOTYPE = sf.Robot.prototype()


@st.composite
def physical(draw):
    """Every physical key over its schema range, within the core's two relations between
    them (``RobotParams::validate``): the arm's centre of mass lies on the arm
    (``arm_com <= geometry.b``) and its inertia about the axis is at least
    ``arm_mass arm_com^2`` (parallel-axis theorem)."""
    out = draw(st.fixed_dictionaries({k.name: _value(k) for k in PHYSICAL}))
    out["inertia.arm_com"] = draw(st.floats(0.0, PROTOTYPE.params["geometry.b"]))
    # In the core's order of operations: its slack is 1e-15 absolute, below one ulp of an
    # inertia over ~4 kg m^2, so m * c**2 (rounded otherwise) can be refused at the bound.
    least = out["inertia.arm_mass"] * out["inertia.arm_com"] * out["inertia.arm_com"]
    top = next(k.max for k in P.SCHEMA if k.name == "inertia.arm_inertia")
    out["inertia.arm_inertia"] = draw(st.floats(least, top) | st.just(least))
    return out


@settings(max_examples=15, deadline=None, suppress_health_check=TMP)
@given(changes=physical())
def test_robot_file_round_trip_over_the_physical_ranges(tmp_path, changes):
    robot = PROTOTYPE.replace(changes)
    path = tmp_path / "robot.toml"
    text = robot.to_toml(path)
    back = sf.Robot.from_toml(path)
    assert back.params == robot.params
    for k, v in changes.items():
        assert back.params[k] == v, k
    assert back.to_toml() == text
    np.testing.assert_array_equal(back.home, robot.home)


# ---- sweep specs ---------------------------------------------------------------------------

_SCALAR = {
    "inertia.payload": st.floats(0.0, 3.0),
    "controller.kp": st.floats(1.0, 2000.0),
    "control_rate": st.floats(1000.0, 8000.0),
    "cpm": st.floats(30.0, 150.0),
}
_LISTED = {"friction.viscous": st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4)}


@st.composite
def part_spec(draw):
    keys = draw(
        st.lists(st.sampled_from([*_SCALAR, *_LISTED]), min_size=1, max_size=4, unique=True)
    )
    part = {}
    for k in keys:
        strat = _SCALAR[k] if k in _SCALAR else _LISTED[k]
        part[k] = draw(st.lists(strat, min_size=1, max_size=3))
    return part


def _nest(part: dict, style: int) -> dict:
    """The same part as nested tables (``{"inertia": {"payload": [...]}}``) or with numpy
    arrays for the scalar keys' values."""
    if style == 0:
        return part
    if style == 1:
        out: dict = {}
        for k, v in part.items():
            head, _, leaf = k.partition(".")
            if leaf:
                out.setdefault(head, {})[leaf] = v
            else:
                out[k] = v
        return out
    return {k: (np.array(v) if k in _SCALAR else v) for k, v in part.items()}


@settings(max_examples=60, deadline=None)
@given(parts=st.lists(part_spec(), min_size=1, max_size=3), style=st.integers(0, 2))
def test_sweep_spec_forms_expand_to_the_product(parts, style):
    spec = [_nest(p, style) for p in parts]
    runs = expand_spec(normalize_spec(spec if len(spec) > 1 else spec[0]))
    expected = [
        tuple(zip(p, combo, strict=True)) for p in parts for combo in itertools.product(*p.values())
    ]
    # Keys in the order given (a nested table groups its keys: compare as mappings too).
    assert len(runs) == len(expected)
    for got, want in zip(runs, expected, strict=True):
        assert dict(got) == dict(want)
        if style != 1:
            assert [k for k, _ in got] == [k for k, _ in want]


# ---- Pareto fronts -------------------------------------------------------------------------


def _dominates(a, b) -> bool:
    return all(x <= y for x, y in zip(a, b, strict=True)) and any(
        x < y for x, y in zip(a, b, strict=True)
    )


@settings(max_examples=80, deadline=None)
@given(
    k=st.integers(1, 4),
    rows=st.lists(
        st.lists(st.one_of(st.integers(0, 6).map(float), st.just(math.nan)), min_size=4,
                 max_size=4),
        min_size=1,
        max_size=30,
    ),
)  # fmt: skip
def test_nondominated_is_the_set_no_row_dominates(k, rows):
    f = [r[:k] for r in rows]
    front = nondominated(np.array(f))
    brute = [i for i, a in enumerate(f) if not any(_dominates(b, a) for b in f)]
    assert front.tolist() == brute  # in order
    kept = set(brute)
    for i, a in enumerate(f):
        if i not in kept:  # every dropped row is dominated by a row of the front
            assert any(_dominates(f[j], a) for j in kept), (i, a)


@settings(max_examples=60, deadline=None)
@given(pts=st.lists(st.tuples(st.floats(0.0, 100.0), st.floats(0.0, 1.0)), min_size=1, max_size=40))
def test_pareto_front_of_designs_with_real_values(pts):
    torque = np.array([p[0] for p in pts])
    volume = np.array([p[1] for p in pts])
    front = pareto_front(torque, volume)
    beats = [[(tj <= ti and vj >= vi) and (tj < ti or vj > vi) for tj, vj in pts] for ti, vi in pts]
    brute = {i for i in range(len(pts)) if not any(beats[i])}
    assert set(front.tolist()) == brute and len(front) == len(brute)
    assert np.all(np.diff(volume[front]) >= 0)
    for i in set(range(len(pts))) - brute:
        assert any(beats[i][j] for j in brute)


# ---- resampling of a log with irregular stamps ---------------------------------------------


@settings(max_examples=20, deadline=None, suppress_health_check=TMP)
@given(n=st.integers(60, 200), jitter=st.floats(0.05, 0.4), seed=SEEDS)
def test_log_resampling_is_numpy_interp_for_torques_and_exact_for_cubic_angles(
    tmp_path, n, jitter, seed
):
    from schoenflies.identify import read_csv

    rng = np.random.default_rng(seed)
    h = 1e-3
    t = 0.2 + h * (np.arange(n) + rng.uniform(-jitter, jitter, n))
    t[0] = 0.2  # the grid starts at the first stamp
    # A cubic whose every term is O(1) over the log's span (a quartic term of that size would
    # leave the cubic spline ~1e-9 rad off).
    span = t[-1] - t[0]
    c = rng.normal(size=(4, 4)) / span ** np.arange(4)[:, None]
    theta = _eval(c, t, 0.2)
    tau = rng.normal(size=(n, 4))
    cols = ["t_s", *(f"theta_{i}_rad" for i in range(1, 5)), *(f"tau_{i}_Nm" for i in range(1, 5))]
    data = np.column_stack([t, theta, tau])
    path = tmp_path / f"log_{seed}.csv"
    path.write_text(
        ",".join(cols) + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in data) + "\n"
    )
    log = read_csv(path)
    dt = np.diff(t)
    period = float(np.median(dt))
    assert np.max(np.abs(dt - period)) > 1e-6 * period  # irregular: resampled
    grid = t[0] + period * np.arange(math.floor((t[-1] - t[0]) / period + 1e-9) + 1)
    np.testing.assert_allclose(log.t, grid, rtol=0, atol=1e-15)
    expected = np.column_stack([np.interp(grid, t, tau[:, i]) for i in range(4)])
    np.testing.assert_allclose(log.tau, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(log.theta, _eval(c, grid, 0.2), rtol=0, atol=1e-12)
    assert any("resampled" in note for note in log.notes)
