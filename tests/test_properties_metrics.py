"""Property test of a result's metrics helpers (``SimulationResult.metrics``, ``cycle``,
``cycle_peaks``, ``steady_state_cycle``) against numpy on the same arrays: random logs of one
to four cycles, angles that need wrapping, torques at their limits, per-cycle error levels
that settle or not. The reference is written here from the documented definitions (peak,
sample RMS, trapezoidal IAE/ISE/ITAE, the cycle window with both ends, the saturated samples
of a window but its last, the settling rule)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from schoenflies.simulation import SimulationResult

WRAP_TOL = 8 * np.finfo(float).eps * np.pi


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(a), np.cos(a))  # another formula than the library's modulo


def _metrics(t, theta, theta_d, w, w_d, tau, pose, pose_d):
    e = _wrap(theta - theta_d)
    norm = np.linalg.norm(e, axis=1)
    dp = pose[:, :3] - pose_d[:, :3]
    at = np.argmax(np.abs(dp), axis=0)
    s = t - t[0]
    return {
        "peak_e_rad": np.abs(e).max(axis=0),
        "peak_e_dot_rad_s": np.abs(w - w_d).max(axis=0),
        "peak_tau_Nm": np.abs(tau).max(axis=0),
        "rms_tau_Nm": np.sqrt(np.mean(tau**2, axis=0)),
        "peak_position_error_mm": 1e3 * np.abs(dp).max(axis=0),
        "position_error_at_peak_mm": 1e3 * dp[at, np.arange(3)],
        "peak_orientation_error_deg": math.degrees(np.abs(_wrap(pose[:, 3] - pose_d[:, 3])).max()),
        "iae_rad_s": np.trapezoid(norm, t),
        "ise_rad2_s": np.trapezoid(norm**2, t),
        "itae_rad_s2": np.trapezoid(s * norm, t),
    }


@settings(max_examples=40, deadline=None)
@given(
    cycles=st.integers(1, 4),
    per_cycle=st.integers(3, 30),
    period=st.floats(1e-3, 0.05),
    levels=st.lists(st.floats(0.2, 2.0), min_size=4, max_size=4),
    settle=st.integers(1, 4),
    tol=st.sampled_from([1e-3, 1e-2, 0.1]),
    seed=st.integers(0, 2**32 - 1),
)
def test_result_metrics_and_cycles_equal_numpy(cycles, per_cycle, period, levels, settle, tol,
                                               seed):  # fmt: skip
    rng = np.random.default_rng(seed)
    n = cycles * per_cycle + 1
    t = 0.3 + period * np.arange(n)
    span = per_cycle * period
    # Per-cycle error level: random until cycle `settle`, then constant (a periodic steady
    # state), so the settling rule has both outcomes to find.
    level = np.array([levels[min(k, settle)] if k < cycles else levels[-1] for k in range(cycles)])
    scale = np.repeat(level, per_cycle)
    scale = np.append(scale, scale[-1])
    base = rng.normal(size=(per_cycle, 4))
    shape = np.vstack([np.tile(base, (cycles, 1)), base[:1]])
    theta_d = rng.normal(scale=2.0, size=(n, 4))
    theta = theta_d + 3.0 * rng.normal(size=(n, 4))  # errors past pi: wrapped
    w_d, w = rng.normal(size=(n, 4)), rng.normal(size=(n, 4))
    limits = rng.uniform(1.0, 3.0, 4)
    tau = np.clip(rng.normal(scale=2.0, size=(n, 4)), -limits, limits)
    pose_d = rng.normal(size=(n, 4))
    pose = pose_d + 1e-3 * scale[:, None] * shape
    pose[:, 3] = pose_d[:, 3] + 0.5 * scale * shape[:, 3]
    saturation = (np.abs(tau[:-1]) >= limits).sum(axis=0)
    res = SimulationResult(
        t=t,
        theta=theta,
        theta_dot=w,
        theta_d=theta_d,
        theta_dot_d=w_d,
        theta_ddot_d=np.zeros((n, 4)),
        tau=tau,
        pose=pose,
        pose_dot=np.zeros((n, 4)),
        pose_d=pose_d,
        saturation=saturation,
        options={"cycles": cycles, "cycle_duration_s": span, "torque_limits": limits.tolist()},
    )

    def check(m, ref):
        for key, want in ref.items():
            np.testing.assert_allclose(m[key], want, rtol=1e-12, atol=WRAP_TOL * 1e3, err_msg=key)

    ref = _metrics(t, theta, theta_d, w, w_d, tau, pose, pose_d)
    check(res.metrics, ref)
    np.testing.assert_array_equal(res.metrics["saturation_counts"], saturation)

    peaks = {"peak_position_error_mm": [], "peak_orientation_error_deg": [], "iae_rad_s": []}
    for k in range(cycles):
        lo, hi = t[0] + k * span, t[0] + (k + 1) * span
        sel = (t >= lo - 1e-9) & (t <= hi + 1e-9)  # both ends: the shared samples
        idx = np.flatnonzero(sel)
        assert len(idx) == per_cycle + 1
        part = res.cycle(k)
        np.testing.assert_array_equal(part.t, t[sel])
        sub = _metrics(t[sel], theta[sel], theta_d[sel], w[sel], w_d[sel], tau[sel], pose[sel],
                       pose_d[sel])  # fmt: skip
        check(part.metrics, sub)
        # Saturated samples of the window but its last (whose torque acts beyond it).
        want = (np.abs(tau[idx[:-1]]) >= limits).sum(axis=0)
        np.testing.assert_array_equal(part.saturation, want)
        peaks["peak_position_error_mm"].append(sub["peak_position_error_mm"].max())
        peaks["peak_orientation_error_deg"].append(sub["peak_orientation_error_deg"])
        peaks["iae_rad_s"].append(sub["iae_rad_s"])
    got = res.cycle_peaks()
    for key, want in peaks.items():
        np.testing.assert_allclose(got[key], want, rtol=1e-12, atol=WRAP_TOL * 1e3, err_msg=key)
    np.testing.assert_array_equal(res.cycle(-1).t, res.cycle(cycles - 1).t)

    # The settling rule: the first k >= 1 from which every next cycle's peaks change by at
    # most tol (relative) from the one before.
    a = np.array(peaks["peak_position_error_mm"])
    b = np.array(peaks["peak_orientation_error_deg"])

    def steady(x, j):
        return abs(x[j] - x[j - 1]) <= tol * abs(x[j])

    want_k = next(
        (
            k
            for k in range(1, cycles)
            if all(steady(a, j) and steady(b, j) for j in range(k, cycles))
        ),
        None,
    )
    assert res.steady_state_cycle(tol) == want_k
