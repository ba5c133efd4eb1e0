//! The reference of a run: a Cartesian trajectory on a uniform grid, interpolated between the
//! nodes by quintic Hermite polynomials (exact position, velocity and acceleration at the nodes,
//! C2), mapped to joints by [`Model::joint_reference`] (exact Jacobians and bias).

use nalgebra::Vector4;

use crate::control::Reference;
use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::params::N_LIMBS;

use super::param;

/// A Cartesian reference on a uniform time grid `t_k = t0 + k dt`, `k = 0..n`, borrowed from the
/// caller: `pose`, `pose_dot`, `pose_ddot` are row-major `(n, 4)` slices (length `4 n`).
#[derive(Clone, Copy, Debug)]
pub struct CartesianReference<'a> {
    t0: f64,
    dt: f64,
    n: usize,
    pose: &'a [f64],
    pose_dot: &'a [f64],
    pose_ddot: &'a [f64],
}

#[inline]
fn row(a: &[f64], k: usize) -> Vector4<f64> {
    Vector4::new(a[4 * k], a[4 * k + 1], a[4 * k + 2], a[4 * k + 3])
}

impl<'a> CartesianReference<'a> {
    /// Check and wrap the grid: `dt > 0` finite (key `dt_ref`), `t0` finite, at least two
    /// samples, the three arrays of equal length `4 n` and finite.
    pub fn new(
        t0: f64,
        dt: f64,
        pose: &'a [f64],
        pose_dot: &'a [f64],
        pose_ddot: &'a [f64],
    ) -> Result<Self> {
        if !(dt > 0.0) || !dt.is_finite() {
            return Err(param(
                "dt_ref",
                dt,
                "the reference step must be finite and > 0",
            ));
        }
        if !t0.is_finite() {
            return Err(param("t0", t0, "the start time must be finite"));
        }
        if pose.len() % N_LIMBS != 0 || pose.len() < 2 * N_LIMBS {
            return Err(Error::Shape {
                what: "reference pose (at least 2 rows of 4)",
                expected: 2 * N_LIMBS,
                got: pose.len(),
            });
        }
        for (what, a) in [
            ("reference pose_dot", pose_dot),
            ("reference pose_ddot", pose_ddot),
        ] {
            if a.len() != pose.len() {
                return Err(Error::Shape {
                    what,
                    expected: pose.len(),
                    got: a.len(),
                });
            }
        }
        let n = pose.len() / N_LIMBS;
        for (what, a) in [
            ("reference pose", pose),
            ("reference pose_dot", pose_dot),
            ("reference pose_ddot", pose_ddot),
        ] {
            for k in 0..n {
                crate::error::check_finite_at(what, &a[4 * k..4 * k + 4], k)?;
            }
        }
        Ok(CartesianReference {
            t0,
            dt,
            n,
            pose,
            pose_dot,
            pose_ddot,
        })
    }

    /// Identity of the borrowed grid (address and length of the poses): a joint table built
    /// for one reference is not used with another.
    pub(crate) fn key(&self) -> (usize, usize) {
        (self.pose.as_ptr() as usize, self.pose.len())
    }

    /// Number of grid nodes (at least two).
    pub fn nodes(&self) -> usize {
        self.n
    }

    /// First time [s].
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// Last time `t0 + (n - 1) dt` [s].
    pub fn t_end(&self) -> f64 {
        self.t0 + (self.n - 1) as f64 * self.dt
    }

    /// `(pose, pose_dot, pose_ddot)` at `t` by quintic Hermite interpolation of the two
    /// neighbouring nodes (exact at the nodes; times outside the grid are clamped to it).
    #[inline]
    pub fn sample(&self, t: f64) -> [Vector4<f64>; 3] {
        let u = ((t - self.t0) / self.dt).max(0.0);
        let k = (u.floor() as usize).min(self.n - 2);
        let s = (u - k as f64).min(1.0);
        if s == 0.0 {
            return [
                row(self.pose, k),
                row(self.pose_dot, k),
                row(self.pose_ddot, k),
            ];
        }
        let h = self.dt;
        let (p0, v0, a0) = (
            row(self.pose, k),
            row(self.pose_dot, k),
            row(self.pose_ddot, k),
        );
        let (p1, v1, a1) = (
            row(self.pose, k + 1),
            row(self.pose_dot, k + 1),
            row(self.pose_ddot, k + 1),
        );
        let (s2, s3) = (s * s, s * s * s);
        let (s4, s5) = (s3 * s, s3 * s2);
        // Quintic Hermite basis and its first two derivatives in s.
        let h0 = [
            1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5,
            -30.0 * s2 + 60.0 * s3 - 30.0 * s4,
            -60.0 * s + 180.0 * s2 - 120.0 * s3,
        ];
        let h1 = [
            s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5,
            1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4,
            -36.0 * s + 96.0 * s2 - 60.0 * s3,
        ];
        let h2 = [
            0.5 * (s2 - 3.0 * s3 + 3.0 * s4 - s5),
            0.5 * (2.0 * s - 9.0 * s2 + 12.0 * s3 - 5.0 * s4),
            0.5 * (2.0 - 18.0 * s + 36.0 * s2 - 20.0 * s3),
        ];
        let h4 = [
            -4.0 * s3 + 7.0 * s4 - 3.0 * s5,
            -12.0 * s2 + 28.0 * s3 - 15.0 * s4,
            -24.0 * s + 84.0 * s2 - 60.0 * s3,
        ];
        let h5 = [
            0.5 * (s3 - 2.0 * s4 + s5),
            0.5 * (3.0 * s2 - 8.0 * s3 + 5.0 * s4),
            0.5 * (6.0 * s - 24.0 * s2 + 20.0 * s3),
        ];
        let dp = p1 - p0;
        let scale = [1.0, 1.0 / h, 1.0 / (h * h)];
        let out: [Vector4<f64>; 3] = core::array::from_fn(|d| {
            let v = p0 * if d == 0 { 1.0 } else { 0.0 }
                + dp * (-h0[d] + if d == 0 { 1.0 } else { 0.0 })
                + v0 * (h * h1[d])
                + a0 * (h * h * h2[d])
                + v1 * (h * h4[d])
                + a1 * (h * h * h5[d]);
            v * scale[d]
        });
        out
    }

    /// The full reference at `t`: Cartesian by [`CartesianReference::sample`], joint by
    /// [`Model::joint_reference`] in the model's working mode.
    #[inline]
    pub fn at(&self, model: &Model, t: f64) -> Result<Reference> {
        let [pose, pose_dot, pose_ddot] = self.sample(t);
        let [theta, theta_dot, theta_ddot] =
            model.joint_reference(&pose, &pose_dot, &pose_ddot, model.params.mode)?;
        Ok(Reference {
            pose,
            pose_dot,
            theta,
            theta_dot,
            theta_ddot,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_is_exact_for_quintics() {
        // p(t) = t^5 - 2 t^3 + t on a grid with dt = 0.1 from t0 = -0.3.
        let f = |t: f64| {
            [
                t.powi(5) - 2.0 * t.powi(3) + t,
                5.0 * t.powi(4) - 6.0 * t * t + 1.0,
                20.0 * t.powi(3) - 12.0 * t,
            ]
        };
        let (t0, dt, n) = (-0.3, 0.1, 7);
        let mut a = [vec![0.0; 4 * n], vec![0.0; 4 * n], vec![0.0; 4 * n]];
        for k in 0..n {
            let v = f(t0 + k as f64 * dt);
            for d in 0..3 {
                for c in 0..4 {
                    a[d][4 * k + c] = v[d] * (c + 1) as f64;
                }
            }
        }
        let r = CartesianReference::new(t0, dt, &a[0], &a[1], &a[2]).unwrap();
        for &t in &[-0.3, -0.271, 0.0, 0.05, 0.123, 0.2999, 0.3] {
            let s = r.sample(t);
            let v = f(t);
            for d in 0..3 {
                for c in 0..4 {
                    let want = v[d] * (c + 1) as f64;
                    assert!(
                        (s[d][c] - want).abs() < 1e-12,
                        "t={t} d={d}: {} vs {want}",
                        s[d][c]
                    );
                }
            }
        }
    }
}
