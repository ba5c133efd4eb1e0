//! Velocity and acceleration maps (paper Eq. 5-13; DESIGN §3) and singularity measures.
//!
//! `J_x pose_dot = J_theta theta_dot`, `pose_dot = J theta_dot` with `J = J_x^-1 J_theta` (Eq. 8);
//! `J_x pose_ddot = J_theta theta_ddot + beta` (acceleration bias).

use nalgebra::{Matrix4, Vector3, Vector4};

use crate::error::{check_finite, check_output, Result};
pub use crate::fastmath::{adjugate_det, det4};
use crate::kinematics::{LoopGeometry, Model};
use crate::mode::{Mode, N_LIMBS};

/// The Jacobians of one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jacobians {
    /// Forward Jacobian `J_x` (Eq. 6a, 7a) [m, m, m, m^2/rad per row].
    pub jx: Matrix4<f64>,
    /// Diagonal of the inverse Jacobian `J_theta` (Eq. 6b, 7b) [m^2/rad].
    pub jtheta: Vector4<f64>,
    /// `J_x^-1`.
    pub jx_inv: Matrix4<f64>,
    /// Kinematic Jacobian `J = J_x^-1 J_theta` (Eq. 8): `pose_dot = J theta_dot`.
    pub j: Matrix4<f64>,
    /// `det J_x` [m^4 * (m/rad)] (its sign changes across a parallel singularity).
    pub det_jx: f64,
}

/// The Jacobians from `J_x`, `J_theta`, the adjugate and determinant of `J_x` (`det != 0`).
#[inline(always)]
fn jacobians_from(
    jx: Matrix4<f64>,
    jtheta: Vector4<f64>,
    adj: &Matrix4<f64>,
    det: f64,
) -> Jacobians {
    // One division.
    let jx_inv = adj * (1.0 / det);
    let mut j = jx_inv;
    for c in 0..N_LIMBS {
        for r in 0..N_LIMBS {
            j[(r, c)] *= jtheta[c];
        }
    }
    Jacobians {
        jx,
        jtheta,
        jx_inv,
        j,
        det_jx: det,
    }
}

/// Singularity measures of one configuration (all dimensionless but `det_jx`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularityMeasures {
    /// `det J_x` [m^4 * (m/rad)].
    pub det_jx: f64,
    /// `det(J_x diag(1,1,1,1/L)) / l^4`, the quantity checked against `singularity.parallel_threshold`.
    pub det_jx_normalized: f64,
    /// `min_i |J_theta,ii| / (b l)`, checked against `singularity.serial_threshold`.
    pub min_jtheta_normalized: f64,
    /// Limb (0-based) with the smallest `|J_theta,ii|`.
    pub min_jtheta_limb: usize,
    /// Inverse condition number of `J_x diag(1,1,1,1/L)`, in `[0, 1]`.
    pub jx_inverse_condition: f64,
    /// Condition number of the dimensionally consistent `diag(1,1,1,L) J`, in `[1, inf)`.
    pub j_condition: f64,
}

impl Model {
    /// Jacobians of a consistent `(pose, theta)`; `SingularityError` past the thresholds.
    #[inline(always)]
    pub fn jacobians_of(&self, geo: &LoopGeometry, pose: &Vector4<f64>) -> Result<Jacobians> {
        let jx = self.jx(geo);
        // One cofactor expansion gives both the determinant for the check and the inverse.
        let (adj, det) = adjugate_det(&jx);
        let jtheta = Vector4::from_fn(|i, _| geo.links[i].dot(&geo.tangents[i]));
        self.check_singular_parts(det, &jtheta, pose)?;
        Ok(jacobians_from(jx, jtheta, &adj, det))
    }

    /// [`Model::jacobians_of`] without the robot's singularity thresholds, for
    /// [`Model::usable`], whose own thresholds passed; `None` if `det J_x` is zero or not
    /// finite (no inverse).
    #[inline]
    pub(crate) fn jacobians_unchecked(&self, geo: &LoopGeometry) -> Option<Jacobians> {
        let jx = self.jx(geo);
        let (adj, det) = adjugate_det(&jx);
        if !(det != 0.0 && det.is_finite()) {
            return None;
        }
        let jtheta = Vector4::from_fn(|i, _| geo.links[i].dot(&geo.tangents[i]));
        Some(jacobians_from(jx, jtheta, &adj, det))
    }

    /// Jacobians at `pose` (inverse geometry in `mode` first).
    pub fn jacobians(
        &self,
        pose: &Vector4<f64>,
        mode: Mode,
    ) -> Result<(Vector4<f64>, LoopGeometry, Jacobians)> {
        let half = self.half_angles(pose, mode)?;
        let (sin, cos) = half.sin_cos();
        let geo = self.loop_geometry_sc(pose, &sin, &cos);
        let jac = self.jacobians_of(&geo, pose)?;
        Ok((half.theta(), geo, jac))
    }

    /// Acceleration bias `beta` (DESIGN §3):
    /// `beta_i = theta_dot_i^2 n_i . (u_i x (u_i x (B_i - A_i))) - |Cdot_i - Bdot_i|^2`,
    /// with `pose_dot` the platform velocity consistent with `theta_dot`. `B_i - A_i = b e_i` is
    /// normal to `u_i`, so the double cross product is `-(B_i - A_i)`.
    #[inline(always)]
    pub fn bias(
        &self,
        geo: &LoopGeometry,
        theta_dot: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
    ) -> Vector4<f64> {
        let mut beta = Vector4::zeros();
        for i in 0..N_LIMBS {
            let ba = geo.elbows[i] - self.limbs[i].a;
            let b_dot = geo.elbow_velocity(i, theta_dot[i]);
            let c_dot = self.platform_joint_velocity(i, pose_dot);
            let rel = c_dot - b_dot;
            beta[i] = -theta_dot[i] * theta_dot[i] * geo.links[i].dot(&ba) - rel.norm_squared();
        }
        beta
    }

    /// `Cdot_i` for a platform velocity `pose_dot` [m/s] (from the platform transmission).
    #[inline]
    pub fn platform_joint_velocity(&self, i: usize, pose_dot: &Vector4<f64>) -> Vector3<f64> {
        self.platform.joint_velocity(i, pose_dot)
    }

    /// Exact joint reference of one Cartesian sample: `theta` by inverse geometry,
    /// `theta_dot = J_theta^-1 J_x pose_dot`, `theta_ddot = J_theta^-1 (J_x pose_ddot - beta)`.
    pub fn joint_reference(
        &self,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        pose_ddot: &Vector4<f64>,
        mode: Mode,
    ) -> Result<[Vector4<f64>; 3]> {
        check_finite("pose_dot", pose_dot.as_slice())?;
        check_finite("pose_ddot", pose_ddot.as_slice())?;
        // J_x and J_theta only (with the singularity checks): no inverse is needed.
        let half = self.half_angles(pose, mode)?;
        let (sin, cos) = half.sin_cos();
        let geo = self.loop_geometry_sc(pose, &sin, &cos);
        let jx = self.jx(&geo);
        let jtheta = Vector4::from_fn(|i, _| geo.links[i].dot(&geo.tangents[i]));
        self.check_singular_parts(det4(&jx), &jtheta, pose)?;
        let inv_jtheta = jtheta.map(|v| 1.0 / v);
        let theta_dot = (jx * pose_dot).component_mul(&inv_jtheta);
        check_output("theta_dot", "pose_dot", theta_dot.as_slice())?;
        let beta = self.bias(&geo, &theta_dot, pose_dot);
        check_output(
            "beta (velocity terms of theta_ddot)",
            "pose_dot",
            beta.as_slice(),
        )?;
        let theta_ddot = (jx * pose_ddot - beta).component_mul(&inv_jtheta);
        check_output("theta_ddot", "pose_ddot", theta_ddot.as_slice())?;
        Ok([half.theta(), theta_dot, theta_ddot])
    }

    /// Singularity measures of a consistent `(pose, theta)`; never fails (a singular
    /// configuration gives zero or infinite measures).
    pub fn singularity_measures(&self, geo: &LoopGeometry) -> SingularityMeasures {
        let jx = self.jx(geo);
        let big_l = self.params.singularity.characteristic_length;
        let (det_n, _) = self.normalized_measures(&jx, geo);
        let g = &self.params.geometry;
        let (mut min_v, mut min_i) = (f64::INFINITY, 0);
        for i in 0..N_LIMBS {
            let v = geo.links[i].dot(&geo.tangents[i]).abs() / (g.b * g.l);
            if v < min_v {
                min_v = v;
                min_i = i;
            }
        }
        let mut jxs = jx / g.l;
        for r in 0..N_LIMBS {
            jxs[(r, 3)] /= big_l;
        }
        let sv = jxs.singular_values();
        let jx_inverse_condition = if sv.max() > 0.0 {
            sv.min() / sv.max()
        } else {
            0.0
        };
        let j_condition = match jx.try_inverse() {
            Some(inv) => {
                let mut j = inv;
                for c in 0..N_LIMBS {
                    let jt = geo.links[c].dot(&geo.tangents[c]);
                    for r in 0..N_LIMBS {
                        j[(r, c)] *= jt;
                    }
                }
                for c in 0..N_LIMBS {
                    j[(3, c)] *= big_l;
                }
                let sj = j.singular_values();
                if sj.min() > 0.0 {
                    sj.max() / sj.min()
                } else {
                    f64::INFINITY
                }
            }
            None => f64::INFINITY,
        };
        SingularityMeasures {
            det_jx: jx.determinant(),
            det_jx_normalized: det_n,
            min_jtheta_normalized: min_v,
            min_jtheta_limb: min_i,
            jx_inverse_condition,
            j_condition,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;

    #[test]
    fn adjugate_inverts() {
        let a = Matrix4::new(
            0.3, -1.2, 0.5, 2.0, 1.1, 0.4, -0.7, 0.2, -0.6, 0.9, 1.5, -0.3, 0.8, 0.1, -0.4, 1.7,
        );
        let (adj, det) = adjugate_det(&a);
        assert!((det - a.determinant()).abs() < 1e-13);
        assert!((a * adj / det - Matrix4::identity()).amax() < 1e-14);
        assert!((adj / det - a.try_inverse().unwrap()).amax() < 1e-13);
        assert!((det4(&a) - det).abs() <= 4.0 * f64::EPSILON * det.abs());
    }

    #[test]
    fn j_maps_rates_to_pose_velocity() {
        let m = Model::new(RobotParams::prototype()).unwrap();
        let pose = m.home + Vector4::new(0.03, -0.02, 0.01, 0.3);
        let (theta, _, jac) = m.jacobians(&pose, m.params.mode).unwrap();
        let td = Vector4::new(0.3, -0.2, 0.5, 0.1);
        let eps = 1e-6;
        let p1 = m
            .forward_kinematics(&(theta + td * eps), Some(&pose), m.params.mode)
            .unwrap();
        let p0 = m
            .forward_kinematics(&(theta - td * eps), Some(&pose), m.params.mode)
            .unwrap();
        let fd = (p1 - p0) / (2.0 * eps);
        assert!((fd - jac.j * td).amax() < 1e-7, "{fd} vs {}", jac.j * td);
    }
}
