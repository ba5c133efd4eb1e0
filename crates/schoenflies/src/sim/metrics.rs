//! Tracking and effort metrics of a run's log (one home: `SimulationResult.metrics` and the
//! rows of `simulate_batch` both come from [`Metrics::of`]).
//!
//! All in SI: errors in rad, rad/s, m; torques in N m; the integrals by the trapezoidal rule
//! over the logged samples.

use core::ops::Range;

use crate::control::wrap_angle;
use crate::error::{Error, Result};
use crate::params::N_LIMBS;

/// The logged signals the metrics read, row-major `(n, 4)` except `t` (`n`).
#[derive(Clone, Copy, Debug)]
pub struct LogView<'a> {
    /// Time [s].
    pub t: &'a [f64],
    /// Plant joint angles [rad].
    pub theta: &'a [f64],
    /// Plant joint rates [rad/s].
    pub theta_dot: &'a [f64],
    /// Reference angles [rad].
    pub theta_d: &'a [f64],
    /// Reference rates [rad/s].
    pub theta_dot_d: &'a [f64],
    /// Applied torque [N m].
    pub tau: &'a [f64],
    /// Plant pose [m, m, m, rad].
    pub pose: &'a [f64],
    /// Reference pose [m, m, m, rad].
    pub pose_d: &'a [f64],
}

impl LogView<'_> {
    /// Number of samples; `Error::Shape` if the buffers disagree.
    pub fn samples(&self) -> Result<usize> {
        let n = self.t.len();
        for (what, b) in [
            ("theta", self.theta),
            ("theta_dot", self.theta_dot),
            ("theta_d", self.theta_d),
            ("theta_dot_d", self.theta_dot_d),
            ("tau", self.tau),
            ("pose", self.pose),
            ("pose_d", self.pose_d),
        ] {
            if b.len() != N_LIMBS * n {
                return Err(Error::Shape {
                    what,
                    expected: N_LIMBS * n,
                    got: b.len(),
                });
            }
        }
        if n == 0 {
            return Err(Error::Shape {
                what: "t (at least one sample)",
                expected: 1,
                got: 0,
            });
        }
        Ok(n)
    }
}

/// Metrics of the samples of a window of a run (see `SimulationResult.metrics`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// `max |e_i|` per joint, `e` wrapped into `(-pi, pi]` [rad].
    pub peak_e: [f64; N_LIMBS],
    /// `max |e_dot_i|` per joint [rad/s].
    pub peak_e_dot: [f64; N_LIMBS],
    /// `max |tau_i|` per joint [N m].
    pub peak_tau: [f64; N_LIMBS],
    /// `sqrt(mean tau_i^2)` per joint [N m].
    pub rms_tau: [f64; N_LIMBS],
    /// `max |pose - pose_d|` per axis x, y, z [m].
    pub peak_position_error: [f64; 3],
    /// The signed position error at the sample of that peak, per axis [m].
    pub position_error_at_peak: [f64; 3],
    /// `max |phi - phi_d|` (wrapped) [rad].
    pub peak_orientation_error: f64,
    /// `integral |e|_2 dt` [rad s] (the objective of the paper's Eq. 26).
    pub iae: f64,
    /// `integral |e|_2^2 dt` [rad^2 s].
    pub ise: f64,
    /// `integral (t - t_0) |e|_2 dt` [rad s^2].
    pub itae: f64,
}

#[inline]
fn row(a: &[f64], k: usize) -> [f64; N_LIMBS] {
    [a[4 * k], a[4 * k + 1], a[4 * k + 2], a[4 * k + 3]]
}

/// A running maximum in which NaN sticks (a NaN sample is never hidden by a later finite one).
#[inline]
fn keep_max(m: &mut f64, v: f64) -> bool {
    if m.is_nan() {
        return false;
    }
    if v > *m || v.is_nan() {
        *m = v;
        return true;
    }
    false
}

impl Metrics {
    /// The metrics of samples `range` of `log` (all of it for `0..n`). `Error::Shape` for
    /// disagreeing buffers or an empty or out-of-bounds range.
    pub fn of(log: &LogView<'_>, range: Range<usize>) -> Result<Metrics> {
        let n = log.samples()?;
        if range.start >= range.end || range.end > n {
            return Err(Error::Shape {
                what: "metrics window (samples start..end within the log)",
                expected: n,
                got: range.end,
            });
        }
        let mut m = Metrics {
            peak_e: [0.0; N_LIMBS],
            peak_e_dot: [0.0; N_LIMBS],
            peak_tau: [0.0; N_LIMBS],
            rms_tau: [0.0; N_LIMBS],
            peak_position_error: [0.0; 3],
            position_error_at_peak: [0.0; 3],
            peak_orientation_error: 0.0,
            iae: 0.0,
            ise: 0.0,
            itae: 0.0,
        };
        let t0 = log.t[range.start];
        let mut prev: Option<(f64, f64)> = None; // (t, |e|_2) of the previous sample
        let mut sq = [0.0; N_LIMBS];
        for k in range.clone() {
            let (th, thd) = (row(log.theta, k), row(log.theta_d, k));
            let (w, wd) = (row(log.theta_dot, k), row(log.theta_dot_d, k));
            let tau = row(log.tau, k);
            let mut norm2 = 0.0;
            for i in 0..N_LIMBS {
                let e = wrap_angle(th[i] - thd[i]);
                norm2 += e * e;
                keep_max(&mut m.peak_e[i], e.abs());
                keep_max(&mut m.peak_e_dot[i], (w[i] - wd[i]).abs());
                keep_max(&mut m.peak_tau[i], tau[i].abs());
                sq[i] += tau[i] * tau[i];
            }
            let (p, pd) = (row(log.pose, k), row(log.pose_d, k));
            for a in 0..3 {
                let d = p[a] - pd[a];
                if keep_max(&mut m.peak_position_error[a], d.abs()) || k == range.start {
                    m.position_error_at_peak[a] = d;
                }
            }
            keep_max(
                &mut m.peak_orientation_error,
                wrap_angle(p[3] - pd[3]).abs(),
            );
            let norm = norm2.sqrt();
            let t = log.t[k];
            if let Some((tp, np)) = prev {
                let h = 0.5 * (t - tp);
                m.iae += h * (norm + np);
                m.ise += h * (norm * norm + np * np);
                m.itae += h * ((t - t0) * norm + (tp - t0) * np);
            }
            prev = Some((t, norm));
        }
        let count = (range.end - range.start) as f64;
        for i in 0..N_LIMBS {
            m.rms_tau[i] = (sq[i] / count).sqrt();
        }
        Ok(m)
    }
}

/// Samples `k` in `range` except the last whose applied torque sits at (or beyond) its limit,
/// per joint: the saturation count of a window of a run (each logged torque is held over the
/// period after its sample; the last one of a window acts beyond it).
pub fn saturation_in(
    tau: &[f64],
    range: Range<usize>,
    torque_max: &[f64; N_LIMBS],
) -> [u64; N_LIMBS] {
    let mut c = [0u64; N_LIMBS];
    let end = range.end.saturating_sub(1).max(range.start);
    for k in range.start..end {
        let r = row(tau, k);
        for i in 0..N_LIMBS {
            if r[i].abs() >= torque_max[i] {
                c[i] += 1;
            }
        }
    }
    c
}

/// The samples of cycle `k` (0-based) of a run of `cycles` cycles of `span` [s] each logged at
/// times `t`: those with `t_0 + k span - tol <= t <= t_0 + (k + 1) span + tol`, `tol = 1e-9
/// max(span, 1)` (the ends belong to both neighbours). `None` if no sample falls in it.
pub fn cycle_window(t: &[f64], k: usize, span: f64) -> Option<Range<usize>> {
    let t0 = *t.first()?;
    let tol = 1e-9 * span.max(1.0);
    let (lo, hi) = (t0 + k as f64 * span - tol, t0 + (k + 1) as f64 * span + tol);
    let first = t.iter().position(|&x| x >= lo && x <= hi)?;
    let last = t.iter().rposition(|&x| x >= lo && x <= hi)?;
    Some(first..last + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrals_of_a_constant_error() {
        // e = (0.3, 0.4, 0, 0) -> |e| = 0.5 at every sample; t = 0, 0.1, ..., 1.0.
        let n = 11;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
        let mut theta = vec![0.0; 4 * n];
        for k in 0..n {
            theta[4 * k] = 0.3;
            theta[4 * k + 1] = 0.4;
        }
        let z = vec![0.0; 4 * n];
        let mut tau = vec![0.0; 4 * n];
        tau[4 * 3 + 2] = -7.0;
        let mut pose = vec![0.0; 4 * n];
        pose[4 * 5] = -0.002;
        let v = LogView {
            t: &t,
            theta: &theta,
            theta_dot: &z,
            theta_d: &z,
            theta_dot_d: &z,
            tau: &tau,
            pose: &pose,
            pose_d: &z,
        };
        let m = Metrics::of(&v, 0..n).unwrap();
        assert!((m.iae - 0.5).abs() < 1e-12);
        assert!((m.ise - 0.25).abs() < 1e-12);
        assert!((m.itae - 0.25).abs() < 1e-12); // integral of 0.5 t over [0, 1]
        assert_eq!(m.peak_e, [0.3, 0.4, 0.0, 0.0]);
        assert_eq!(m.peak_tau[2], 7.0);
        assert!((m.rms_tau[2] - (49.0 / 11.0f64).sqrt()).abs() < 1e-12);
        assert_eq!(m.peak_position_error[0], 0.002);
        assert_eq!(m.position_error_at_peak[0], -0.002);
        assert_eq!(
            saturation_in(&tau, 0..n, &[1.0, 1.0, 7.0, 1.0]),
            [0, 0, 1, 0]
        );
        assert_eq!(
            saturation_in(&tau, 0..4, &[1.0, 1.0, 7.0, 1.0]),
            [0, 0, 0, 0]
        );
        assert_eq!(cycle_window(&t, 1, 0.5), Some(5..11));
        assert_eq!(cycle_window(&t, 0, 0.5), Some(0..6));
        assert_eq!(cycle_window(&t, 3, 0.5), None);
        assert!(Metrics::of(&v, 3..3).is_err());
    }
}
