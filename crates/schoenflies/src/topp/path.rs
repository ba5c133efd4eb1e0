//! A Cartesian path sampled once, parameterised by the weighted arc length
//! `sigma` of `(x, y, z, L phi)` [m].
//!
//! The table holds the given trajectory's pose, velocity and acceleration at its nodes
//! `t_k` (the trajectory's junctions among them, with both one-sided limits there).
//! `sigma(t)` is integrated node to node with the end-slope corrected trapezoid
//! (Euler-Maclaurin, `O(h^4)`); at every node the exact `pose_s = pose_dot / sigma_dot` and
//! `pose_ss = (pose_ddot - pose_s sigma_ddot) / sigma_dot^2` follow from the exact time
//! derivatives (at a rest node, where they are limits, those of the nearest moving node).
//! Between nodes the pose is the quintic Hermite interpolant *in `sigma`* of
//! `(pose, pose_s, pose_ss)` at both ends: the path's geometry is smooth in its arc length
//! (even where the timing comes to rest), so the interpolant's `pose_s`, `pose_ss` are
//! accurate there too (an interpolant in `t` would divide its error by `sigma_dot^2`).
//! `t(sigma)` inverts the cubic Hermite interpolant of `sigma(t)` (exact slopes) by Newton.

use nalgebra::Vector4;

use crate::error::{check_finite_at, At, Error, Result};

/// A path `sigma -> pose` from samples of a trajectory (see the module docs).
#[derive(Clone, Debug)]
pub struct PathTable {
    t: Vec<f64>,
    pose: Vec<Vector4<f64>>,
    /// `pose_s`, `pose_ss` at the nodes: right limits (the start of the interval that begins
    /// there) and left limits (the end of the interval that ends there).
    ps: Vec<Vector4<f64>>,
    pss: Vec<Vector4<f64>>,
    ps_left: Vec<Vector4<f64>>,
    pss_left: Vec<Vector4<f64>>,
    sig: Vec<f64>,
    /// `d sigma / dt` at the nodes, right and left.
    sd: Vec<f64>,
    sd_left: Vec<f64>,
}

/// Value and first and second derivatives of the quintic Hermite interpolant on `[0, h]`
/// through `(p0, v0, a0)` and `(p1, v1, a1)`, at `r h`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn hermite5(
    r: f64,
    h: f64,
    p0: &Vector4<f64>,
    v0: &Vector4<f64>,
    a0: &Vector4<f64>,
    p1: &Vector4<f64>,
    v1: &Vector4<f64>,
    a1: &Vector4<f64>,
) -> (Vector4<f64>, Vector4<f64>, Vector4<f64>) {
    let (r2, r3) = (r * r, r * r * r);
    let (r4, r5) = (r3 * r, r3 * r2);
    let hh = h * h;
    // Basis of p0, h v0, h^2 a0, h^2 a1, h v1, p1 and its first and second r-derivatives.
    let b = [
        1.0 - 10.0 * r3 + 15.0 * r4 - 6.0 * r5,
        r - 6.0 * r3 + 8.0 * r4 - 3.0 * r5,
        0.5 * (r2 - 3.0 * r3 + 3.0 * r4 - r5),
        0.5 * (r3 - 2.0 * r4 + r5),
        -4.0 * r3 + 7.0 * r4 - 3.0 * r5,
        10.0 * r3 - 15.0 * r4 + 6.0 * r5,
    ];
    let d = [
        -30.0 * r2 + 60.0 * r3 - 30.0 * r4,
        1.0 - 18.0 * r2 + 32.0 * r3 - 15.0 * r4,
        0.5 * (2.0 * r - 9.0 * r2 + 12.0 * r3 - 5.0 * r4),
        0.5 * (3.0 * r2 - 8.0 * r3 + 5.0 * r4),
        -12.0 * r2 + 28.0 * r3 - 15.0 * r4,
        30.0 * r2 - 60.0 * r3 + 30.0 * r4,
    ];
    let dd = [
        -60.0 * r + 180.0 * r2 - 120.0 * r3,
        -36.0 * r + 96.0 * r2 - 60.0 * r3,
        0.5 * (2.0 - 18.0 * r + 36.0 * r2 - 20.0 * r3),
        0.5 * (6.0 * r - 24.0 * r2 + 20.0 * r3),
        -24.0 * r + 84.0 * r2 - 60.0 * r3,
        60.0 * r - 180.0 * r2 + 120.0 * r3,
    ];
    // The value relative to p0 (H0 = 1 - H5). The derivatives take p1 - p0 from the end
    // derivatives (Euler-Maclaurin, O(h^5)) rather than from the poses: where the nodes
    // crowd (near a rest) the poses' round-off divided by h^2 would swamp pose_ss.
    let dp = p1 - p0;
    let dp_est = (v0 + v1) * (0.5 * h) + (a0 - a1) * (hh / 12.0);
    let comb = |c: &[f64; 6], dp: &Vector4<f64>| {
        dp * c[5] + v0 * (h * c[1]) + a0 * (hh * c[2]) + a1 * (hh * c[3]) + v1 * (h * c[4])
    };
    (
        p0 + comb(&b, &dp),
        comb(&d, &dp_est) / h,
        comb(&dd, &dp_est) / hh,
    )
}

impl PathTable {
    /// The table of a trajectory sampled at nodes `t` (strictly increasing, at least 2):
    /// `pose`, and the right (`vel`, `acc`) and left (`vel_left`, `acc_left`) limits of its
    /// derivatives there (equal except at junctions), with the arc-length weight
    /// `length_scale` [m] on `phi`.
    ///
    /// Errors: [`Error::Shape`] for mismatched lengths, [`Error::NonFinite`] (with the node as
    /// `sample`), [`Error::Parameter`] for bad times or `length_scale`, or a path that does
    /// not move.
    pub fn new(
        t: Vec<f64>,
        pose: Vec<Vector4<f64>>,
        vel: Vec<Vector4<f64>>,
        acc: Vec<Vector4<f64>>,
        vel_left: Vec<Vector4<f64>>,
        acc_left: Vec<Vector4<f64>>,
        length_scale: f64,
    ) -> Result<PathTable> {
        let n = t.len();
        if n < 2 {
            return Err(Error::Shape {
                what: "path table nodes (at least 2)",
                expected: 2,
                got: n,
            });
        }
        for (what, got) in [
            ("pose", pose.len()),
            ("pose_dot", vel.len()),
            ("pose_ddot", acc.len()),
            ("pose_dot_left", vel_left.len()),
            ("pose_ddot_left", acc_left.len()),
        ] {
            if got != n {
                return Err(Error::Shape {
                    what,
                    expected: n,
                    got,
                });
            }
        }
        if !(length_scale.is_finite() && length_scale > 0.0) {
            return Err(Error::Parameter {
                key: "singularity.characteristic_length",
                limb: None,
                value: length_scale,
                reason: "the arc-length weight of phi must be finite and > 0 m",
            });
        }
        for k in 0..n {
            if !t[k].is_finite() || (k > 0 && !(t[k] > t[k - 1])) {
                return Err(Error::Parameter {
                    key: "t",
                    limb: None,
                    value: t[k],
                    reason: "the path table's times must be finite and strictly increasing",
                });
            }
            check_finite_at("pose", pose[k].as_slice(), k)?;
            check_finite_at("pose_dot", vel[k].as_slice(), k)?;
            check_finite_at("pose_ddot", acc[k].as_slice(), k)?;
            check_finite_at("pose_dot_left", vel_left[k].as_slice(), k)?;
            check_finite_at("pose_ddot_left", acc_left[k].as_slice(), k)?;
        }
        let w = Vector4::new(1.0, 1.0, 1.0, length_scale);
        // sigma_dot, sigma_ddot, pose_s, pose_ss from the time derivatives (`None` at rest).
        let geo = |v: &Vector4<f64>, a: &Vector4<f64>| {
            let (wv, wa) = (v.component_mul(&w), a.component_mul(&w));
            let sd = wv.norm();
            let sdd = if sd > 0.0 { wv.dot(&wa) / sd } else { 0.0 };
            let ps = v / sd;
            (sd, sdd, ps, (a - ps * sdd) / (sd * sd))
        };
        let mut sd = vec![0.0; n];
        let mut sd_left = vec![0.0; n];
        let mut sdd = vec![0.0; n];
        let mut sdd_left = vec![0.0; n];
        let mut ps = vec![Vector4::zeros(); n];
        let mut pss = vec![Vector4::zeros(); n];
        let mut ps_left = vec![Vector4::zeros(); n];
        let mut pss_left = vec![Vector4::zeros(); n];
        for k in 0..n {
            (sd[k], sdd[k], ps[k], pss[k]) = geo(&vel[k], &acc[k]);
            (sd_left[k], sdd_left[k], ps_left[k], pss_left[k]) = geo(&vel_left[k], &acc_left[k]);
        }
        let sd_max = sd.iter().chain(&sd_left).fold(0.0f64, |m, &v| m.max(v));
        let mut sig = vec![0.0; n];
        for k in 0..n - 1 {
            let h = t[k + 1] - t[k];
            sig[k + 1] = sig[k]
                + 0.5 * h * (sd[k] + sd_left[k + 1])
                + h * h / 12.0 * (sdd[k] - sdd_left[k + 1]);
        }
        if !(sig[n - 1] > 0.0) || !(sd_max > 0.0) {
            return Err(Error::Parameter {
                key: "path",
                limb: None,
                value: sig[n - 1],
                reason: "the path does not move (zero arc length)",
            });
        }
        // At rest the arc-length derivatives are limits: those of the nearest moving node on
        // the interval's side (a hair inside the path; it does not move in between).
        let rest = 1e-7 * sd_max;
        let moving_right: Vec<bool> = sd.iter().map(|&v| v > rest).collect();
        let moving_left: Vec<bool> = sd_left.iter().map(|&v| v > rest).collect();
        for k in 0..n {
            if !moving_right[k] {
                if let Some(j) = (k + 1..n).find(|&j| moving_left[j]) {
                    (ps[k], pss[k]) = (ps_left[j], pss_left[j]);
                }
            }
        }
        for k in (0..n).rev() {
            if !moving_left[k] {
                if let Some(j) = (0..k).rev().find(|&j| moving_right[j]) {
                    (ps_left[k], pss_left[k]) = (ps[j], pss[j]);
                }
            }
        }
        // The left limit at the first node and the right limit at the last are never used.
        (ps_left[0], pss_left[0]) = (ps[0], pss[0]);
        (ps[n - 1], pss[n - 1]) = (ps_left[n - 1], pss_left[n - 1]);
        for k in 0..n {
            for (what, v) in [
                ("pose_s", &ps[k]),
                ("pose_ss", &pss[k]),
                ("pose_s", &ps_left[k]),
                ("pose_ss", &pss_left[k]),
            ] {
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(Error::NonFinite {
                        what,
                        component: v.iter().position(|x| !x.is_finite()).unwrap_or(0),
                        value: f64::NAN,
                        sample: At(Some(k)),
                    });
                }
            }
        }
        Ok(PathTable {
            t,
            pose,
            ps,
            pss,
            ps_left,
            pss_left,
            sig,
            sd,
            sd_left,
        })
    }

    /// Arc length of the whole path [m].
    pub fn length(&self) -> f64 {
        self.sig[self.sig.len() - 1]
    }

    /// First and last time of the table [s].
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// Interval `k` with `x[k] <= v < x[k + 1]` (clamped to the table).
    #[inline]
    fn interval(x: &[f64], v: f64) -> usize {
        x.partition_point(|&a| a <= v).clamp(1, x.len() - 1) - 1
    }

    /// Arc length [m] at time `time` of the given trajectory (the cubic Hermite interpolant
    /// of `sigma(t)` that [`PathTable::time_of`] inverts; exact at the nodes).
    pub fn sigma_of(&self, time: f64) -> f64 {
        let (t0, t1) = self.span();
        let tt = time.clamp(t0, t1);
        let k = Self::interval(&self.t, tt);
        let h = self.t[k + 1] - self.t[k];
        let r = (tt - self.t[k]) / h;
        let (r2, r3) = (r * r, r * r * r);
        (2.0 * r3 - 3.0 * r2 + 1.0) * self.sig[k]
            + (r3 - 2.0 * r2 + r) * h * self.sd[k]
            + (-2.0 * r3 + 3.0 * r2) * self.sig[k + 1]
            + (r3 - r2) * h * self.sd_left[k + 1]
    }

    /// `(interval, r)`: the time of the given trajectory at arc length `sigma` [m] as the
    /// node interval and the fraction of it. Newton on the cubic Hermite interpolant of
    /// `sigma(t)`, from the chord (quadratic convergence: round-off after 3 steps).
    fn locate(&self, sigma: f64) -> (usize, f64) {
        let s = sigma.clamp(0.0, self.length());
        let k = Self::interval(&self.sig, s);
        let (sa, sb) = (self.sig[k], self.sig[k + 1]);
        let h = self.t[k + 1] - self.t[k];
        let (da, db) = (h * self.sd[k], h * self.sd_left[k + 1]);
        let span = sb - sa;
        let mut r = if span > 0.0 { (s - sa) / span } else { 0.0 };
        for _ in 0..3 {
            let (r2, r3) = (r * r, r * r * r);
            let val = (2.0 * r3 - 3.0 * r2 + 1.0) * sa
                + (r3 - 2.0 * r2 + r) * da
                + (-2.0 * r3 + 3.0 * r2) * sb
                + (r3 - r2) * db
                - s;
            let d = (6.0 * r2 - 6.0 * r) * sa
                + (3.0 * r2 - 4.0 * r + 1.0) * da
                + (-6.0 * r2 + 6.0 * r) * sb
                + (3.0 * r2 - 2.0 * r) * db;
            let step = if d > 0.0 { val / d } else { 0.0 };
            r = (r - step).clamp(0.0, 1.0);
        }
        (k, r)
    }

    /// `(pose, pose_s, pose_ss)` of the interpolant at `sigma` in node interval `k`.
    #[inline]
    fn eval(&self, k: usize, sigma: f64) -> (Vector4<f64>, Vector4<f64>, Vector4<f64>) {
        let h = self.sig[k + 1] - self.sig[k];
        if !(h > 0.0) {
            return (self.pose[k], self.ps[k], self.pss[k]);
        }
        let r = ((sigma - self.sig[k]) / h).clamp(0.0, 1.0);
        hermite5(
            r,
            h,
            &self.pose[k],
            &self.ps[k],
            &self.pss[k],
            &self.pose[k + 1],
            &self.ps_left[k + 1],
            &self.pss_left[k + 1],
        )
    }

    /// Time [s] of the given trajectory at arc length `sigma` [m].
    pub fn time_of(&self, sigma: f64) -> f64 {
        let (k, r) = self.locate(sigma);
        self.t[k] + r * (self.t[k + 1] - self.t[k])
    }

    /// `(t, pose, pose_s, pose_ss)` at arc length `sigma` [m] (clamped to the path): the time
    /// of the given trajectory [s], the pose and its first and second derivatives with
    /// respect to `sigma`.
    pub fn at(&self, sigma: f64) -> (f64, Vector4<f64>, Vector4<f64>, Vector4<f64>) {
        let s = sigma.clamp(0.0, self.length());
        let k = Self::interval(&self.sig, s);
        let (pose, ps, pss) = self.eval(k, s);
        (self.time_of(s), pose, ps, pss)
    }

    /// `(pose, pose_dot, pose_ddot)` of the path followed with the timing `s_dot` [m/s],
    /// `s_ddot` [m/s^2] at arc length `sigma` [m]: `pose_s s_dot` and
    /// `pose_s s_ddot + pose_ss s_dot^2`.
    pub fn timed(
        &self,
        sigma: f64,
        s_dot: f64,
        s_ddot: f64,
    ) -> (Vector4<f64>, Vector4<f64>, Vector4<f64>) {
        let s = sigma.clamp(0.0, self.length());
        let k = Self::interval(&self.sig, s);
        let (pose, ps, pss) = self.eval(k, s);
        (pose, ps * s_dot, ps * s_ddot + pss * (s_dot * s_dot))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.12;
    const SWEEP: f64 = 2.5; // rad of arc

    /// A circular arc of radius R in the x-z plane, phi rising with the arc, followed rest
    /// to rest with a cycloidal law over 1 s from t = 0.2 s: `(pose, pose_dot, pose_ddot)`.
    fn motion(t: f64) -> [Vector4<f64>; 3] {
        let tau = t - 0.2;
        let two_pi = 2.0 * std::f64::consts::PI;
        let q = tau - (two_pi * tau).sin() / two_pi;
        let qd = 1.0 - (two_pi * tau).cos();
        let qdd = two_pi * (two_pi * tau).sin();
        let (th, thd, thdd) = (SWEEP * q, SWEEP * qd, SWEEP * qdd);
        let g = geometry(R * th);
        [
            g[0],
            g[1] * (R * thd),
            g[1] * (R * thdd) + g[2] * (R * thd).powi(2),
        ]
    }

    /// Pose, d pose/d sigma, d^2 pose/d sigma^2 at arc length `sigma` of the weighted metric
    /// (`L = 0.1` m on phi; phi = 0.5 rad per m of arc in x-z).
    fn geometry(u: f64) -> [Vector4<f64>; 3] {
        // u: arc length in x-z [m]; sigma = u sqrt(1 + (0.1 * 0.5)^2).
        let a = u / R;
        [
            Vector4::new(R * a.sin(), 0.05, -0.5 + R * a.cos(), 0.5 * u),
            Vector4::new(a.cos(), 0.0, -a.sin(), 0.5),
            Vector4::new(-a.sin() / R, 0.0, -a.cos() / R, 0.0),
        ]
    }

    fn table(n: usize) -> PathTable {
        let t: Vec<f64> = (0..n).map(|k| 0.2 + k as f64 / (n - 1) as f64).collect();
        let s: Vec<[Vector4<f64>; 3]> = t.iter().map(|&tt| motion(tt)).collect();
        let col = |i: usize| s.iter().map(|v| v[i]).collect::<Vec<_>>();
        PathTable::new(t.clone(), col(0), col(1), col(2), col(1), col(2), 0.1).unwrap()
    }

    #[test]
    fn interpolant_matches_the_exact_geometry_up_to_the_rests() {
        let tab = table(2001);
        let k = (1.0f64 + 0.05 * 0.05).sqrt(); // d sigma / du
        let length = R * SWEEP * k;
        assert!(
            (tab.length() - length).abs() < 1e-12,
            "{}",
            tab.length() - length
        );
        for f in [
            0.0,
            1e-9,
            1e-7,
            1e-5,
            1e-3,
            0.1,
            0.37,
            0.5,
            0.8,
            1.0 - 1e-6,
            1.0 - 1e-9,
            1.0,
        ] {
            let sg = f * length;
            let (_, p, ps, pss) = tab.at(sg);
            let g = geometry(sg / k);
            let (gs, gss) = (g[1] / k, g[2] / (k * k));
            assert!((p - g[0]).amax() < 1e-12, "{f}: pose {}", (p - g[0]).amax());
            // At a rest node: the nearest moving node's (1e-10 of the length inside).
            assert!((ps - gs).amax() < 1e-8, "{f}: pose_s {}", (ps - gs).amax());
            assert!(
                (pss - gss).amax() < 1e-5 * gss.amax(),
                "{f}: pose_ss {}",
                (pss - gss).amax()
            );
        }
    }

    #[test]
    fn arc_length_time_round_trip() {
        let tab = table(801);
        let len = tab.length();
        for k in 1..40 {
            let sg = len * k as f64 / 40.0;
            let tt = tab.time_of(sg);
            assert!((tab.sigma_of(tt) - sg).abs() < 1e-12 * len);
            // The given trajectory is at that arc length then (closed form of the law).
            let (_, p, _, _) = tab.at(sg);
            assert!(
                (motion(tt)[0] - p).amax() < 1e-9,
                "{}",
                (motion(tt)[0] - p).amax()
            );
        }
    }

    #[test]
    fn bad_tables_are_typed_errors() {
        let v = vec![Vector4::zeros(); 3];
        let t = vec![0.0, 0.1, 0.1];
        let e = PathTable::new(
            t,
            v.clone(),
            v.clone(),
            v.clone(),
            v.clone(),
            v.clone(),
            0.1,
        );
        assert!(matches!(e, Err(Error::Parameter { key: "t", .. })));
        let t = vec![0.0, 0.1, 0.2];
        let e = PathTable::new(
            t.clone(),
            v.clone(),
            v.clone(),
            v.clone(),
            v.clone(),
            v.clone(),
            0.1,
        );
        assert!(matches!(e, Err(Error::Parameter { key: "path", .. })));
        let mut bad = v.clone();
        bad[1][2] = f64::NAN;
        let e = PathTable::new(
            t.clone(),
            v.clone(),
            bad,
            v.clone(),
            v.clone(),
            v.clone(),
            0.1,
        );
        assert!(matches!(
            e,
            Err(Error::NonFinite {
                sample: At(Some(1)),
                ..
            })
        ));
        let e = PathTable::new(t, v.clone(), v.clone(), v.clone(), v.clone(), v, 0.0);
        assert!(matches!(e, Err(Error::Parameter { .. })));
    }
}
