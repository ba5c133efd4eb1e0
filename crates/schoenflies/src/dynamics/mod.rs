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
pub mod payload;
pub mod regressor;

pub use friction::Friction;
pub use mass::{DistalModel, MassModel, MassModelKind, RigidOptions};
pub use payload::{PayloadSchedule, ScheduledMass};

use nalgebra::{Matrix4, Vector4};

use crate::config::{Configuration, Kinematics};
use crate::error::{check_finite, check_output, At, Error, Result};
use crate::kinematics::Model;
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
    /// Pose acceleration at `theta_ddot = 0`, `J_x^-1 beta` [m/s^2, rad/s^2], a by-product:
    /// `pose_ddot = J theta_ddot + pose_bias`.
    pub pose_bias: Vector4<f64>,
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
    /// Assemble `M`, `c`, `G` from the loop geometry and Jacobians of one configuration (see
    /// the module docs): the kernel of [`Model::dynamics_terms`], crate-private so that the
    /// parts always come from one configuration (or, in the plant, from one pose).
    #[inline(always)]
    pub(crate) fn assemble(
        &self,
        mm: &MassModel,
        kin: &Kinematics,
        theta_dot: &Vector4<f64>,
    ) -> DynamicsTerms {
        let pose_dot = kin.jac.j * theta_dot;
        self.assemble_moving(mm, kin, theta_dot, &pose_dot)
    }

    /// [`Model::assemble`] for a state whose platform velocity `pose_dot = J theta_dot` is
    /// known (the plant's task-space state: `theta_dot` was computed from it).
    #[inline(always)]
    pub(crate) fn assemble_moving(
        &self,
        mm: &MassModel,
        kin: &Kinematics,
        theta_dot: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
    ) -> DynamicsTerms {
        // Pose acceleration at theta_ddot = 0: Jdot theta_dot.
        let pose_bias = self.pose_bias(kin, theta_dot, pose_dot);
        self.assemble_biased(mm, kin, theta_dot, pose_dot, &pose_bias)
    }

    /// The pose acceleration at `theta_ddot = 0`, `Jdot theta_dot = J_x^-1 beta` [m/s^2,
    /// rad/s^2], of a state moving with `theta_dot` and `pose_dot = J theta_dot`: the part of
    /// the assembly that does not depend on the masses (shared by the regressor's columns).
    #[inline(always)]
    pub(crate) fn pose_bias(
        &self,
        kin: &Kinematics,
        theta_dot: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
    ) -> Vector4<f64> {
        kin.jac.jx_inv * self.bias(&kin.geo, theta_dot, pose_dot)
    }

    /// [`Model::assemble_moving`] with the pose bias [`Model::pose_bias`] already computed.
    #[inline(always)]
    pub(crate) fn assemble_biased(
        &self,
        mm: &MassModel,
        kin: &Kinematics,
        theta_dot: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        pose_bias: &Vector4<f64>,
    ) -> DynamicsTerms {
        let (geo, jac) = (&kin.geo, &kin.jac);
        let j = &jac.j;
        let pose_dot = *pose_dot;
        let pose_bias = *pose_bias;

        // Pose-space terms: the platform's 1/2 pose_dot^T W pose_dot and the P_i parts of the
        // distal-link midpoints (velocity (t_i theta_dot_i + P_i pose_dot) / 2), folded into
        // one constant W' = projected_mass (MassModel::refresh). W' = [a I_3, v; v^T, w] by
        // construction (translations plus travel along the axis plus yaw): six non-zeros for a
        // vertical axis, ten for a tilted one, used as such.
        let pm = &mm.projected_mass;
        debug_assert!(
            pm[(1, 1)] == pm[(0, 0)]
                && pm[(2, 2)] == pm[(0, 0)]
                && pm[(0, 1)] == 0.0
                && pm[(0, 2)] == 0.0
                && pm[(1, 2)] == 0.0
                && (pm - pm.transpose()).amax() == 0.0,
            "projected_mass is not [a I_3, v; v^T, w]: {pm}"
        );
        let (a, w33) = (pm[(0, 0)], pm[(3, 3)]);
        let v = [pm[(0, 3)], pm[(1, 3)], pm[(2, 3)]];
        let wmul = |x: &Vector4<f64>| {
            Vector4::new(
                a * x[0] + v[0] * x[3],
                a * x[1] + v[1] * x[3],
                a * x[2] + v[2] * x[3],
                v[0] * x[0] + v[1] * x[1] + v[2] * x[2] + w33 * x[3],
            )
        };
        let wj = Matrix4::from_columns(&[
            wmul(&j.column(0).into_owned()),
            wmul(&j.column(1).into_owned()),
            wmul(&j.column(2).into_owned()),
            wmul(&j.column(3).into_owned()),
        ]);
        // The pose-space force of the velocity products: W' pose_bias, less the midpoints'
        // centripetal part P_i^T (theta_dot_i^2 (B_i - A_i)) m_mid,i / 4.
        let mut f = wmul(&pose_bias);
        let grav = mm.gravity;
        let ax = self.platform.lead * self.platform.axis;
        let mut cross = [0.0f64; N_LIMBS];
        let mut g_own = [0.0f64; N_LIMBS];
        for i in 0..N_LIMBS {
            g_own[i] = mm.arm_gravity[i] * geo.tangents[i].z;
        }
        // Distal-link midpoints: Jm_i = (P_i J + t_i e_i^T) / 2; with P_i^T P_i in W' the
        // rest of m_mid Jm^T Jm is the symmetric
        // q_i (e_i r_i^T + r_i e_i^T + |t_i|^2 e_i e_i^T), q_i = m_mid,i / 4,
        // r_i = J^T u_i, u_i = P_i^T t_i = (t_i, s_i lead t_i . axis): the rows u_i^T J of
        // `rt`, one 4x4 product by columns.
        let mut q = [0.0f64; N_LIMBS];
        let mut tt = [0.0f64; N_LIMBS];
        let mut rt = Matrix4::zeros();
        let mids = mm.link_mid_mass.iter().any(|&mid| mid != 0.0);
        if mids {
            let mut ut = Matrix4::zeros();
            for i in 0..N_LIMBS {
                let mid = mm.link_mid_mass[i];
                if mid == 0.0 {
                    continue;
                }
                let t = &geo.tangents[i];
                let axi = self.platform.slider[i] * ax;
                q[i] = mid * 0.25;
                ut[(i, 0)] = t.x;
                ut[(i, 1)] = t.y;
                ut[(i, 2)] = t.z;
                ut[(i, 3)] = t.dot(&axi);
                tt[i] = q[i] * t.norm_squared();
                // Bias of the midpoint: (Bddot_i + Cddot_i)/2 at theta_ddot = 0 with
                // Bddot_i = -theta_dot_i^2 (B_i - A_i), Cddot_i = P_i pose_bias.
                let w2 = theta_dot[i] * theta_dot[i];
                let ba = geo.elbows[i] - self.limbs[i].a;
                let qw = q[i] * w2;
                f[0] -= qw * ba.x;
                f[1] -= qw * ba.y;
                f[2] -= qw * ba.z;
                f[3] -= qw * axi.dot(&ba);
                let pb = pose_bias.xyz() + axi * pose_bias[3];
                cross[i] = q[i] * t.dot(&(pb - w2 * ba));
                g_own[i] += 0.5 * mid * grav * t.z;
            }
            for col in 0..N_LIMBS {
                let rc = ut.column(0) * j[(0, col)]
                    + ut.column(1) * j[(1, col)]
                    + ut.column(2) * j[(2, col)]
                    + ut.column(3) * j[(3, col)];
                rt.set_column(col, &rc);
            }
        }
        // M = J^T W' J, plus on the diagonal the arm-fixed inertias I_i (their velocity is
        // t_i theta_dot_i; their centripetal acceleration is normal to t_i, so no C term),
        // plus the midpoints' terms (off the diagonal q_r r_r[c] + q_c r_c[r], the lower limb
        // first: the same sum in both triangles).
        let mut m = Matrix4::zeros();
        for col in 0..N_LIMBS {
            for r in 0..col {
                let mut x = j.column(r).dot(&wj.column(col));
                if mids {
                    x = x + q[r] * rt[(r, col)] + q[col] * rt[(col, r)];
                }
                m[(r, col)] = x;
                m[(col, r)] = x;
            }
            let mut x = j.column(col).dot(&wj.column(col)) + mm.joint_inertia(col);
            if mids {
                let qr = q[col] * rt[(col, col)];
                x = x + qr + qr + tt[col];
            }
            m[(col, col)] = x;
        }
        let mut c = j.tr_mul(&f);
        let mut g = j.tr_mul(&mm.projected_gravity);
        for i in 0..N_LIMBS {
            c[i] += cross[i];
            g[i] += g_own[i];
        }
        DynamicsTerms {
            m,
            c,
            g,
            pose_dot,
            pose_bias,
        }
    }

    /// `M(theta)`, `C(theta, theta_dot) theta_dot`, `G(theta)` (Eq. 21-22) of configuration
    /// `cfg` moving with joint rates `theta_dot` [rad/s].
    #[inline(always)]
    pub fn dynamics_terms(
        &self,
        mm: &MassModel,
        cfg: &Configuration,
        theta_dot: &Vector4<f64>,
    ) -> DynamicsTerms {
        self.assemble(mm, cfg.kinematics(), theta_dot)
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
        d.m * theta_ddot + d.c + d.g + friction.torque_sin(&cfg.kinematics().sin_theta, theta_dot)
    }

    /// Forward dynamics: `theta_ddot = M^-1 (tau - C theta_dot - G - f)` [rad/s^2] by `L D L^T`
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
        let rhs = tau - d.c - d.g - friction.torque_sin(&cfg.kinematics().sin_theta, theta_dot);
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
                let b_dot = geo.elbow_velocity(i, theta_dot[i]);
                let c_dot = self.platform_joint_velocity(i, &pose_dot);
                t += 0.5 * mid * (0.25 * (b_dot + c_dot).norm_squared());
                v += mm.gravity * mid * 0.5 * (geo.elbows[i].z + geo.joints[i].z);
            }
        }
        (t, v)
    }
}

/// Solve `M x = rhs` for a symmetric `M` by an unrolled `L D L^T` factorisation (no square
/// roots, one division per pivot; the lower triangle of `M` is read);
/// [`Error::NotPositiveDefinite`] if a pivot is not > 0 (or not a number). `pose` only labels
/// the error.
#[inline]
pub fn solve_mass(
    m: &Matrix4<f64>,
    rhs: &Vector4<f64>,
    pose: &Vector4<f64>,
) -> Result<Vector4<f64>> {
    const N: usize = N_LIMBS;
    // l[i][k] = L_ik for k < i; ld[i][k] = L_ik d_k; inv_d[k] = 1 / d_k.
    let mut l = [[0.0f64; N]; N];
    let mut ld = [[0.0f64; N]; N];
    let mut inv_d = [0.0f64; N];
    for jj in 0..N {
        let mut d = m[(jj, jj)];
        for k in 0..jj {
            d -= l[jj][k] * ld[jj][k];
        }
        if !(d > 0.0) {
            return Err(Error::NotPositiveDefinite {
                sample: At(None),
                pose: [pose[0], pose[1], pose[2], pose[3]],
            });
        }
        inv_d[jj] = 1.0 / d;
        for i in jj + 1..N {
            let mut x = m[(i, jj)];
            for k in 0..jj {
                x -= l[i][k] * ld[jj][k];
            }
            ld[i][jj] = x;
            l[i][jj] = x * inv_d[jj];
        }
    }
    // L y = rhs, then D z = y, then L^T x = z.
    let mut y = [0.0f64; N];
    for i in 0..N {
        let mut v = rhs[i];
        for k in 0..i {
            v -= l[i][k] * y[k];
        }
        y[i] = v;
    }
    let mut x = [0.0f64; N];
    for i in (0..N).rev() {
        let mut v = y[i] * inv_d[i];
        for k in i + 1..N {
            v -= l[k][i] * x[k];
        }
        x[i] = v;
    }
    Ok(Vector4::new(x[0], x[1], x[2], x[3]))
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
        // The message names the pose (its z of home, to the digits printed).
        let z_home = format!("{:.4}", model.home[2]);
        assert!(e.to_string().contains(&z_home), "{e} (home z {z_home})");
        // The solve itself: a non-positive pivot, also a NaN one, is refused.
        let pose = Vector4::new(0.1, 0.2, 0.3, 0.4);
        let mut m = Matrix4::identity();
        m[(2, 2)] = -1.0;
        assert!(solve_mass(&m, &z, &pose).is_err());
        m[(2, 2)] = f64::NAN;
        assert!(solve_mass(&m, &z, &pose).is_err());
        // And a positive-definite one solves: M x = rhs to rounding.
        let a = Matrix4::new(
            4.0, 1.0, 0.5, 0.2, 1.0, 3.0, 0.3, 0.1, 0.5, 0.3, 2.0, 0.4, 0.2, 0.1, 0.4, 1.5,
        );
        let rhs = Vector4::new(1.0, -2.0, 0.5, 3.0);
        let x = solve_mass(&a, &rhs, &pose).unwrap();
        assert!((a * x - rhs).amax() < 1e-14);
        // Positive diagonal, yet indefinite: the last pivot is negative.
        let mut ind = Matrix4::identity();
        ind[(2, 3)] = 2.0;
        ind[(3, 2)] = 2.0;
        assert!(ind.cholesky().is_none());
        assert!(solve_mass(&ind, &rhs, &pose).is_err());
        // Leading 2x2 minor negative with a positive diagonal.
        let mut ind = Matrix4::identity();
        ind[(0, 1)] = 1.5;
        ind[(1, 0)] = 1.5;
        assert!(solve_mass(&ind, &rhs, &pose).is_err());
    }

    /// The unrolled `L D L^T` against nalgebra's Cholesky on random SPD matrices spanning six
    /// orders of condition number, and its verdict against Cholesky's on random symmetric ones.
    #[test]
    fn solve_mass_matches_cholesky() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let pose = Vector4::zeros();
        for k in 0..20_000 {
            let a = Matrix4::from_fn(|_, _| next());
            let spread = 10f64.powf(3.0 * (k % 3) as f64);
            let d = Matrix4::from_diagonal(&Vector4::new(1.0, spread.sqrt(), spread, 1.0));
            let m = a * d * a.transpose() + Matrix4::identity() * 1e-3;
            let rhs = Vector4::from_fn(|_, _| next());
            let want = m.cholesky().unwrap().solve(&rhs);
            let got = solve_mass(&m, &rhs, &pose).unwrap();
            let cond = {
                let e = m.symmetric_eigenvalues();
                e.amax() / e.amin()
            };
            assert!(
                (got - want).amax() <= 1e-13 * cond * want.amax(),
                "{got} vs {want} (condition {cond:e})"
            );
            let sym = {
                let b = Matrix4::from_fn(|_, _| next());
                b + b.transpose() + Matrix4::identity() * (2.0 * next())
            };
            assert_eq!(
                solve_mass(&sym, &rhs, &pose).is_ok(),
                sym.cholesky().is_some(),
                "{sym}"
            );
        }
    }
}
