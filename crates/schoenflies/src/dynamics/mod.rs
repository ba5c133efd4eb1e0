//! Joint-space dynamics by projection (paper Eq. 14-23; DESIGN §3; `docs/model.md`).
//!
//! `tau = M(theta) theta_ddot + C(theta, theta_dot) theta_dot + G(theta) + f(theta, theta_dot)`
//! (Eq. 21, 23). Every kinetic-energy term of a [`MassModel`] is `1/2 v^T W v` with
//! `v = J_k theta_dot` the velocity of a point or coordinate and `W` constant, so
//!
//! - `M = sum_k J_k^T W_k J_k` (Eq. 22a),
//! - `c = C theta_dot = sum_k J_k^T W_k (Jdot_k theta_dot)` (Eq. 22b),
//! - `G = dV/dtheta = sum_k J_k^T m_k g e_z` (Eq. 22c; `G` is the gradient of the potential,
//!   so a static robot needs `tau = +G`),
//!
//! with the pose terms projected through `J = J_x^-1 J_theta` (Eq. 8) and the pose acceleration
//! bias `J_x^-1 beta` (`pose_ddot = J theta_ddot + J_x^-1 beta`). One assembler,
//! [`Model::assemble`], serves every mass model. Nothing here allocates.

mod friction;
mod mass;
pub mod regressor;

pub use friction::Friction;
pub use mass::{DistalModel, MassModel, RigidOptions};

use nalgebra::{Matrix3x4, Matrix4, Vector4};

use crate::config::Configuration;
use crate::error::{check_finite, check_output, At, Error, Result};
use crate::jacobian::Jacobians;
use crate::kinematics::{LoopGeometry, Model};
use crate::mode::N_LIMBS;

/// `M(theta)`, `c = C(theta, theta_dot) theta_dot` and `G(theta)` of one state (Eq. 21-22).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicsTerms {
    /// Joint-space mass matrix `M(theta)` [kg m^2], symmetric positive definite.
    pub m: Matrix4<f64>,
    /// Velocity-product torques `C(theta, theta_dot) theta_dot` [N m].
    pub c: Vector4<f64>,
    /// Gravity torques `G(theta) = dV/dtheta` [N m].
    pub g: Vector4<f64>,
    /// Platform velocity `pose_dot = J theta_dot` [m/s, rad/s], a by-product.
    pub pose_dot: Vector4<f64>,
}

/// Motor-sizing summary of a sampled joint trajectory, per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueProfile {
    /// `max_k |tau_i,k|` [N m].
    pub peak_torque: Vector4<f64>,
    /// `sqrt(mean_k tau_i,k^2)` [N m] (uniform samples).
    pub rms_torque: Vector4<f64>,
    /// `max_k |theta_dot_i,k|` [rad/s].
    pub peak_speed: Vector4<f64>,
    /// `max_k |tau_i,k theta_dot_i,k|` [W].
    pub peak_power: Vector4<f64>,
}

impl Model {
    /// Assemble `M`, `c`, `G` from the loop geometry and Jacobians of one [`Configuration`]
    /// (see the module docs): the kernel of [`Model::dynamics_terms`], private so that the
    /// parts always come from one configuration.
    #[inline]
    fn assemble(
        &self,
        mm: &MassModel,
        geo: &LoopGeometry,
        jac: &Jacobians,
        theta_dot: &Vector4<f64>,
    ) -> DynamicsTerms {
        let j = &jac.j;
        let pose_dot = j * theta_dot;
        let beta = self.bias(geo, theta_dot, &pose_dot);
        // Pose acceleration at theta_ddot = 0: Jdot theta_dot.
        let pose_bias = jac.jx_inv * beta;

        // Platform terms: 1/2 pose_dot^T W pose_dot.
        let wj = mm.pose_mass * j;
        let mut m = j.tr_mul(&wj);
        let mut c = j.tr_mul(&(mm.pose_mass * pose_bias));
        let mut g = j.tr_mul(&mm.pose_gravity);

        let grav = mm.gravity;
        let inv_b = 1.0 / mm.arm_length;
        for i in 0..N_LIMBS {
            let lf = &self.limbs[i];
            let t = &geo.tangents[i];
            // Arm-fixed masses: velocity along t_i theta_dot_i, so M_ii += I_i; their
            // centripetal acceleration is normal to t_i, so no C term.
            m[(i, i)] += mm.joint_inertia(i);
            g[i] += grav * mm.arm_moment(i) * inv_b * t.z;

            let mid = mm.link_mid_mass[i];
            if mid != 0.0 {
                // v_mid = (Bdot_i + Cdot_i) / 2 = Jm theta_dot,
                // Jm = (t_i e_i^T + P_i J) / 2, P_i = dC_i/dpose = [I_3 | s_i lead axis].
                let ax = self.platform.slider[i] * self.platform.lead * self.platform.axis;
                let mut jm = Matrix3x4::zeros();
                for col in 0..N_LIMBS {
                    for r in 0..3 {
                        jm[(r, col)] = 0.5 * (j[(r, col)] + ax[r] * j[(3, col)]);
                    }
                }
                jm[(0, i)] += 0.5 * t.x;
                jm[(1, i)] += 0.5 * t.y;
                jm[(2, i)] += 0.5 * t.z;
                // Bias: (Bddot_i + Cddot_i)/2 at theta_ddot = 0, with
                // Bddot_i = theta_dot_i^2 u_i x (u_i x (B_i - A_i)) = -theta_dot_i^2 (B_i - A_i).
                let w2 = theta_dot[i] * theta_dot[i];
                let ba = geo.elbows[i] - lf.a;
                let a_mid = 0.5 * (pose_bias.xyz() + ax * pose_bias[3] - w2 * ba);
                m += mid * jm.tr_mul(&jm);
                c += mid * jm.tr_mul(&a_mid);
                for col in 0..N_LIMBS {
                    g[col] += mid * grav * jm[(2, col)];
                }
            }
        }
        DynamicsTerms { m, c, g, pose_dot }
    }

    /// `M(theta)`, `C(theta, theta_dot) theta_dot`, `G(theta)` (Eq. 21-22) of configuration
    /// `cfg` moving with joint rates `theta_dot` [rad/s].
    #[inline]
    pub fn dynamics_terms(
        &self,
        mm: &MassModel,
        cfg: &Configuration,
        theta_dot: &Vector4<f64>,
    ) -> DynamicsTerms {
        self.assemble(mm, cfg.geometry(), cfg.jacobians(), theta_dot)
    }

    /// Inverse dynamics (Eq. 23): `tau = M theta_ddot + C theta_dot + G + f` [N m].
    #[inline]
    pub fn inverse_dynamics(
        &self,
        mm: &MassModel,
        friction: &Friction,
        cfg: &Configuration,
        theta_dot: &Vector4<f64>,
        theta_ddot: &Vector4<f64>,
    ) -> Vector4<f64> {
        let d = self.dynamics_terms(mm, cfg, theta_dot);
        d.m * theta_ddot + d.c + d.g + friction.torque(cfg.theta(), theta_dot)
    }

    /// Forward dynamics: `theta_ddot = M^-1 (tau - C theta_dot - G - f)` [rad/s^2] by Cholesky
    /// of `M`; [`Error::NotPositiveDefinite`] if `M` is not positive definite.
    #[inline]
    pub fn forward_dynamics(
        &self,
        mm: &MassModel,
        friction: &Friction,
        cfg: &Configuration,
        theta_dot: &Vector4<f64>,
        tau: &Vector4<f64>,
    ) -> Result<Vector4<f64>> {
        let d = self.dynamics_terms(mm, cfg, theta_dot);
        let rhs = tau - d.c - d.g - friction.torque(cfg.theta(), theta_dot);
        solve_mass(&d.m, &rhs, cfg.pose())
    }

    /// Kinetic and potential energy `(T, V)` [J] of a state. `V = g sum_k m_k z_k` with the
    /// absolute heights of the mass points in the base frame (sub-platform heights: `z` for the
    /// carrier, the z component of `p + (offset + lead phi) axis` for the slider).
    pub fn energy(
        &self,
        mm: &MassModel,
        cfg: &Configuration,
        theta_dot: &Vector4<f64>,
    ) -> (f64, f64) {
        let (pose, geo) = (cfg.pose(), cfg.geometry());
        let pose_dot = cfg.pose_dot(theta_dot);
        let mut t = 0.5 * pose_dot.dot(&(mm.pose_mass * pose_dot));
        let mut v = mm.gravity
            * (mm.carrier_mass * pose[2] + mm.slider_mass * self.platform.slider_centre(pose).z);
        for i in 0..N_LIMBS {
            let lf = &self.limbs[i];
            t += 0.5 * mm.joint_inertia(i) * theta_dot[i] * theta_dot[i];
            let e_z = (geo.elbows[i].z - lf.a.z) / mm.arm_length;
            v += mm.gravity
                * ((mm.com_mass[i] + mm.elbow_mass[i]) * lf.a.z + mm.arm_moment(i) * e_z);
            let mid = mm.link_mid_mass[i];
            if mid != 0.0 {
                let b_dot = geo.tangents[i] * theta_dot[i];
                let c_dot = self.platform_joint_velocity(i, &pose_dot);
                t += 0.5 * mid * (0.25 * (b_dot + c_dot).norm_squared());
                v += mm.gravity * mid * 0.5 * (geo.elbows[i].z + geo.joints[i].z);
            }
        }
        (t, v)
    }
}

/// Solve `M x = rhs` by Cholesky; `pose` only labels the error.
#[inline]
pub fn solve_mass(
    m: &Matrix4<f64>,
    rhs: &Vector4<f64>,
    pose: &Vector4<f64>,
) -> Result<Vector4<f64>> {
    match m.cholesky() {
        Some(ch) => Ok(ch.solve(rhs)),
        None => Err(Error::NotPositiveDefinite {
            sample: At(None),
            pose: [pose[0], pose[1], pose[2], pose[3]],
        }),
    }
}

/// Peak and RMS torque, peak speed and peak power per joint of a sampled trajectory
/// (uniform sampling assumed for the RMS). `tau` [N m] and `theta_dot` [rad/s] have one row
/// per sample; `Error::Shape` if the lengths differ or are zero, `Error::NonFinite` (with the
/// sample) for a non-finite value.
pub fn torque_profile(tau: &[Vector4<f64>], theta_dot: &[Vector4<f64>]) -> Result<TorqueProfile> {
    if theta_dot.len() != tau.len() {
        return Err(Error::Shape {
            what: "theta_dot (one row per tau sample)",
            expected: tau.len(),
            got: theta_dot.len(),
        });
    }
    if tau.is_empty() {
        return Err(Error::Shape {
            what: "tau (at least one sample)",
            expected: 1,
            got: 0,
        });
    }
    let mut p = TorqueProfile {
        peak_torque: Vector4::zeros(),
        rms_torque: Vector4::zeros(),
        peak_speed: Vector4::zeros(),
        peak_power: Vector4::zeros(),
    };
    for (k, (t, w)) in tau.iter().zip(theta_dot).enumerate() {
        check_finite("tau", t.as_slice()).map_err(|e| e.at_sample(k))?;
        check_finite("theta_dot", w.as_slice()).map_err(|e| e.at_sample(k))?;
        for i in 0..N_LIMBS {
            p.peak_torque[i] = p.peak_torque[i].max(t[i].abs());
            p.peak_speed[i] = p.peak_speed[i].max(w[i].abs());
            p.peak_power[i] = p.peak_power[i].max((t[i] * w[i]).abs());
        }
    }
    let n = tau.len() as f64;
    // The sum of squares overflows first: scale by the peak (exact for a finite peak).
    for i in 0..N_LIMBS {
        let peak = p.peak_torque[i];
        p.rms_torque[i] = if peak > 0.0 {
            let s: f64 = tau.iter().map(|t| (t[i] / peak) * (t[i] / peak)).sum();
            peak * (s / n).sqrt()
        } else {
            0.0
        };
    }
    check_output("peak_power", "tau", p.peak_power.as_slice())?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;

    #[test]
    fn profile_by_hand() {
        let tau = [
            Vector4::new(1.0, -2.0, 0.0, 3.0),
            Vector4::new(-3.0, 2.0, 0.0, 4.0),
        ];
        let w = [
            Vector4::new(0.5, 1.0, -2.0, 0.0),
            Vector4::new(0.1, -1.0, 1.0, 1.0),
        ];
        let p = torque_profile(&tau, &w).unwrap();
        assert_eq!(p.peak_torque, Vector4::new(3.0, 2.0, 0.0, 4.0));
        assert!((p.rms_torque[0] - 5.0f64.sqrt()).abs() < 1e-15);
        assert!((p.rms_torque[3] - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(p.peak_speed, Vector4::new(0.5, 1.0, 2.0, 1.0));
        assert_eq!(p.peak_power, Vector4::new(0.5, 2.0, 0.0, 4.0));
        assert!(matches!(
            torque_profile(&tau, &w[..1]),
            Err(Error::Shape {
                expected: 2,
                got: 1,
                ..
            })
        ));
        assert!(matches!(torque_profile(&[], &[]), Err(Error::Shape { .. })));
        let bad = [Vector4::new(0.0, f64::NAN, 0.0, 0.0)];
        assert_eq!(torque_profile(&bad, &bad).unwrap_err().sample(), Some(0));
    }

    #[test]
    fn negative_inertia_is_an_error_not_garbage() {
        let model = Model::new(RobotParams::prototype()).unwrap();
        let mut mm = MassModel::lumped(&model);
        mm.axis_inertia = [-1.0; N_LIMBS];
        let cfg = Configuration::at_pose(&model, &model.home, model.params.mode).unwrap();
        let z = Vector4::zeros();
        let e = model
            .forward_dynamics(&mm, &Friction::none(), &cfg, &z, &z)
            .unwrap_err();
        assert!(matches!(e, Error::NotPositiveDefinite { .. }), "{e}");
    }
}
