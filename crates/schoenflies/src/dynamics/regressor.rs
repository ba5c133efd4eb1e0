//! The rigid model + friction written linearly in its physical parameters:
//! `tau = Y(theta, theta_dot, theta_ddot) pi` (`docs/identification.md`).
//!
//! Every energy term of a [`MassModel`] is linear in its coefficient, and the assembler
//! ([`Model::dynamics_terms`]) is linear in the coefficients for a fixed state. So the column of
//! `Y` for one physical parameter is the inverse dynamics of a *basis* mass model that holds
//! one unit of that parameter and nothing else: the regressor reuses the model's one home
//! ([`Model::dynamics_terms`]) instead of a second copy of its equations, and cannot drift from
//! [`Model::inverse_dynamics`]. Its independent checks (`tests/regressor.rs`): `Y pi` against
//! `inverse_dynamics` to 1e-12, and the power balance `theta_dot . Y pi = d(T + V)/dt + P_f`
//! against [`Model::energy`] by finite differences.
//!
//! The physical parameters `pi` ([`N_PARAMS`], order of [`PARAMETER_NAMES`]), per limb `i`:
//!
//! - `arm_inertia_i` [kg m^2]: what turns rigidly with arm `i` about its axis `u_i` (the arm
//!   about the axis plus the reflected rotor, `inertia.arm_inertia + inertia.rotor_inertia`),
//!   without the distal link's share;
//! - `arm_moment_i` [kg m]: first moment of the arm about `A_i` along `e_i`
//!   (`inertia.arm_mass * inertia.arm_com`), which sets its gravity torque;
//! - `distal_mass_i` [kg]: one distal parallelogram (both rods), distributed as the
//!   [`DistalModel`] says (slender rods: `m/6` at `B_i`, `2m/3` at the midpoint, `m/6` at
//!   `C_i` on its sub-platform);
//!
//! and for the platform (which limb ends on which sub-platform is read from the platform
//! transmission, `limb.platform`): `slider_mass` (the slider sub-platform, the seed's upper
//! `m_pu`), `carrier_mass` (the carrier, the seed's lower `m_pl`), `ee_payload_mass` (end
//! effector + payload, moving with the carrier: its column equals `carrier_mass`'s, so only
//! their sum is identifiable),
//! `ee_payload_inertia` (end effector + payload about `e_z`, turning with `phi`); then per joint
//! `viscous_i` [N m s/rad] and `coulomb_i` [N m] of `f_i = viscous_i w_i + coulomb_i
//! tanh(w_i / velocity_scale)`; the Coulomb speed scale is not linear and is taken from the robot.
//!
//! Every parameter is a mass, a first moment of a body whose mass is free, or an inertia about
//! a fixed axis, so non-negativity of each is exactly the physical consistency of this model
//! (an arm with any `arm_inertia > 0`, `arm_moment >= 0` exists: give it a mass
//! `m >= max(arm_moment / b, arm_moment^2 / arm_inertia)` close enough to the axis).

use nalgebra::{SMatrix, SVector, Vector4};

use crate::config::{Configuration, Kinematics};
use crate::dynamics::{DistalModel, MassModel, RigidOptions};
use crate::error::{check_finite_at, Error, Result};
use crate::kinematics::Model;
use crate::params::{RobotParams, SubPlatform, N_LIMBS};

/// Number of physical parameters of the regressor.
pub const N_PARAMS: usize = 24;

/// Mass-model basis elements, one per mass parameter (`pi[0..16]`); the end effector's
/// (`pi[14]`) is the carrier's and is not assembled twice.
const N_BASIS: usize = 3 * N_LIMBS + 4;

/// One row of the regressor: `tau (4) = Y (4 x N_PARAMS) pi`.
pub type RegressorRow = SMatrix<f64, N_LIMBS, N_PARAMS>;

/// The physical parameter vector.
pub type Parameters = SVector<f64, N_PARAMS>;

/// Names of the physical parameters, in the order of `pi` (limbs 1-based).
pub const PARAMETER_NAMES: [&str; N_PARAMS] = [
    "arm_inertia_1",
    "arm_inertia_2",
    "arm_inertia_3",
    "arm_inertia_4",
    "arm_moment_1",
    "arm_moment_2",
    "arm_moment_3",
    "arm_moment_4",
    "distal_mass_1",
    "distal_mass_2",
    "distal_mass_3",
    "distal_mass_4",
    "slider_mass",
    "carrier_mass",
    "ee_payload_mass",
    "ee_payload_inertia",
    "viscous_1",
    "viscous_2",
    "viscous_3",
    "viscous_4",
    "coulomb_1",
    "coulomb_2",
    "coulomb_3",
    "coulomb_4",
];

/// SI unit of each physical parameter.
pub const PARAMETER_UNITS: [&str; N_PARAMS] = [
    "kg m^2",
    "kg m^2",
    "kg m^2",
    "kg m^2",
    "kg m",
    "kg m",
    "kg m",
    "kg m",
    "kg",
    "kg",
    "kg",
    "kg",
    "kg",
    "kg",
    "kg",
    "kg m^2",
    "N m s/rad",
    "N m s/rad",
    "N m s/rad",
    "N m s/rad",
    "N m",
    "N m",
    "N m",
    "N m",
];

/// Index of the first viscous-friction parameter in `pi`.
pub const VISCOUS: usize = 16;
/// Index of the first Coulomb parameter in `pi`.
pub const COULOMB: usize = 20;
/// Index of `ee_payload_mass` in `pi` (no basis element of its own: its column is the
/// carrier's).
pub const EE_MASS: usize = 14;
/// Index of `carrier_mass` in `pi`.
pub const CARRIER_MASS: usize = 13;

/// The motion of a Slotine-Li reference at one state, the mass-independent part of
/// `M(theta) theta_ddot_r + C(theta, theta_dot) theta_dot_r + G(theta)`.
///
/// `C theta_dot = sum_k J_k^T W_k (Jdot_k(theta_dot) theta_dot)` (the assembler's
/// factorisation) is a quadratic form `c(v)` of the rates whose bilinear form is symmetric
/// (through the Hessian of each point's position: `Jdot_k(a) b = H_k[a, b] = Jdot_k(b) a`), so
/// `C(theta, theta_dot) theta_dot_r = [c(theta_dot + theta_dot_r) - c(theta_dot - theta_dot_r)] / 4`
/// by polarisation: two assemblies at the rates `theta_dot +- theta_dot_r`, whose pose
/// velocities and pose biases (no mass in them) are computed once here for every column.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ReferenceMotion {
    plus: Vector4<f64>,
    minus: Vector4<f64>,
    pose_dot_plus: Vector4<f64>,
    pose_dot_minus: Vector4<f64>,
    bias_plus: Vector4<f64>,
    bias_minus: Vector4<f64>,
    theta_ddot_r: Vector4<f64>,
}

impl ReferenceMotion {
    /// The shared part at the configuration `kin` moving with `theta_dot` [rad/s] for the
    /// reference rates `theta_dot_r` [rad/s] and accelerations `theta_ddot_r` [rad/s^2].
    #[inline(always)]
    pub(crate) fn new(
        model: &Model,
        kin: &Kinematics,
        theta_dot: &Vector4<f64>,
        theta_dot_r: &Vector4<f64>,
        theta_ddot_r: &Vector4<f64>,
    ) -> ReferenceMotion {
        let plus = theta_dot + theta_dot_r;
        let minus = theta_dot - theta_dot_r;
        let pose_dot_plus = kin.jac.j * plus;
        let pose_dot_minus = kin.jac.j * minus;
        ReferenceMotion {
            plus,
            minus,
            pose_dot_plus,
            pose_dot_minus,
            bias_plus: model.pose_bias(kin, &plus, &pose_dot_plus),
            bias_minus: model.pose_bias(kin, &minus, &pose_dot_minus),
            theta_ddot_r: *theta_ddot_r,
        }
    }

    /// `M theta_ddot_r + C(theta, theta_dot) theta_dot_r + G` [N m] of the mass model `mm`.
    #[inline(always)]
    pub(crate) fn torque(&self, model: &Model, mm: &MassModel, kin: &Kinematics) -> Vector4<f64> {
        let p = model.assemble_biased(mm, kin, &self.plus, &self.pose_dot_plus, &self.bias_plus);
        let m = model.assemble_biased(mm, kin, &self.minus, &self.pose_dot_minus, &self.bias_minus);
        p.m * self.theta_ddot_r + (p.c - m.c) * 0.25 + p.g
    }
}

/// The regressor of one robot: its model, unit mass models (built once for the model's
/// transmission) and the Coulomb speed scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Regressor {
    model: Model,
    basis: [MassModel; N_BASIS],
    velocity_scale: f64,
}

impl Regressor {
    /// The regressor of the rigid model of `model` (`options.distal` fixes how a distal
    /// parallelogram's mass is distributed; geometry, transmission, gravity and the Coulomb
    /// speed scale come from `model`).
    pub fn new(model: &Model, options: RigidOptions) -> Regressor {
        let params = &model.params;
        let zero = MassModel::platform_only(model);
        let b = params.geometry.b;
        let (end, mid) = match options.distal {
            DistalModel::SlenderRod => (1.0 / 6.0, 2.0 / 3.0),
            DistalModel::EndMasses => (0.5, 0.0),
        };
        let basis = core::array::from_fn(|k| {
            let mut m = zero;
            let i = k % N_LIMBS;
            match k {
                0..=3 => m.axis_inertia[i] = 1.0,
                4..=7 => {
                    // A unit first moment with no inertia: 1/b at the elbow (moment 1,
                    // inertia b) less b about the axis. The assembler is linear, so signs
                    // are free in a basis element.
                    m.elbow_mass[i] = 1.0 / b;
                    m.axis_inertia[i] = -b;
                }
                8..=11 => {
                    m.elbow_mass[i] = end;
                    m.link_mid_mass[i] = mid;
                    match params.limbs[i].platform {
                        SubPlatform::Slider => m.slider_mass = end,
                        SubPlatform::Carrier => m.carrier_mass = end,
                    }
                }
                12 => m.slider_mass = 1.0,
                13 | EE_MASS => m.carrier_mass = 1.0,
                _ => m.yaw_inertia = 1.0,
            }
            m.refresh(&model.platform)
        });
        Regressor {
            model: *model,
            basis,
            velocity_scale: params.friction.velocity_scale,
        }
    }

    /// The physical parameters `pi` of a robot file (what [`MassModel::rigid`] and
    /// [`Friction::from_params`](crate::Friction::from_params) use): `Y pi` is its rigid
    /// inverse dynamics with friction.
    pub fn parameters(params: &RobotParams) -> Parameters {
        let m = &params.mass;
        let f = &params.friction;
        let mut pi = Parameters::zeros();
        for i in 0..N_LIMBS {
            pi[i] = m.arm_inertia + m.rotor_inertia;
            pi[N_LIMBS + i] = m.arm_mass * m.arm_com;
            pi[2 * N_LIMBS + i] = m.distal_mass;
            pi[VISCOUS + i] = f.viscous[i];
            pi[COULOMB + i] = f.coulomb[i];
        }
        pi[12] = m.slider_mass;
        pi[13] = m.carrier_mass;
        pi[EE_MASS] = m.ee_mass + m.payload;
        pi[15] = m.ee_inertia + m.payload_inertia;
        pi
    }

    /// The robot this regressor is of.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The unit mass model of mass parameter `k < 16` (`ee_payload_mass`'s is the carrier's).
    #[inline]
    pub(crate) fn basis_model(&self, k: usize) -> &MassModel {
        &self.basis[if k == EE_MASS { CARRIER_MASS } else { k }]
    }

    /// The Coulomb speed scale [rad/s] of the friction columns.
    pub fn velocity_scale(&self) -> f64 {
        self.velocity_scale
    }

    /// The Slotine-Li regressor `Y_r(theta, theta_dot, theta_dot_r, theta_ddot_r)`, only the
    /// physical columns `columns` (indices into `pi`, each < [`N_PARAMS`]): column `c` of `out`
    /// is column `columns[c]` of
    /// `Y_r pi = M(theta) theta_ddot_r + C(theta, theta_dot) theta_dot_r + G(theta) + f(theta_dot)`
    /// (friction at the measured rate `theta_dot`), at the configuration `cfg`. The kinematics
    /// is the configuration's, the rate-dependent part shared by every column
    /// (a crate-private `ReferenceMotion`); nothing allocates. `Y_r(q, qd, qd, qdd) = Y(q, qd, qdd)`.
    #[inline]
    pub fn reference_columns_at(
        &self,
        cfg: &Configuration,
        theta_dot: &Vector4<f64>,
        theta_dot_r: &Vector4<f64>,
        theta_ddot_r: &Vector4<f64>,
        columns: &[usize],
        out: &mut RegressorRow,
    ) {
        let kin = cfg.kinematics();
        let needs_motion = columns.iter().any(|&k| k < VISCOUS);
        let motion = needs_motion
            .then(|| ReferenceMotion::new(&self.model, kin, theta_dot, theta_dot_r, theta_ddot_r));
        let inv = 1.0 / self.velocity_scale;
        for (c, &k) in columns.iter().enumerate() {
            let col = match (k, &motion) {
                (0..VISCOUS, Some(mo)) => mo.torque(&self.model, self.basis_model(k), kin),
                (VISCOUS..COULOMB, _) => {
                    let i = k - VISCOUS;
                    let mut v = Vector4::zeros();
                    v[i] = theta_dot[i];
                    v
                }
                _ => {
                    let i = k - COULOMB;
                    let mut v = Vector4::zeros();
                    v[i] = (theta_dot[i] * inv).tanh();
                    v
                }
            };
            out.set_column(c, &col);
        }
    }

    /// `Y` at configuration `cfg` (of [`Regressor::model`]) moving with joint rates
    /// `theta_dot` [rad/s] and accelerations `theta_ddot` [rad/s^2].
    #[inline]
    pub fn row_at(
        &self,
        cfg: &Configuration,
        theta_dot: &Vector4<f64>,
        theta_ddot: &Vector4<f64>,
    ) -> RegressorRow {
        let mut y = RegressorRow::zeros();
        for (k, mm) in self.basis.iter().enumerate() {
            if k == EE_MASS {
                continue;
            }
            let d = self.model.dynamics_terms(mm, cfg, theta_dot);
            y.set_column(k, &(d.m * theta_ddot + d.c + d.g));
        }
        let carrier = y.column(13).into_owned();
        y.set_column(EE_MASS, &carrier);
        let inv = 1.0 / self.velocity_scale;
        for i in 0..N_LIMBS {
            let w = theta_dot[i];
            y[(i, VISCOUS + i)] = w;
            y[(i, COULOMB + i)] = (w * inv).tanh();
        }
        y
    }

    /// `Y(theta, theta_dot, theta_ddot)` at the state `pose` [m, m, m, rad], `theta` [rad],
    /// consistent by how it was computed (forward or inverse geometry); rates [rad/s],
    /// accelerations [rad/s^2]. `SingularityError` past the thresholds.
    #[inline]
    pub fn row(
        &self,
        pose: &Vector4<f64>,
        theta: &Vector4<f64>,
        theta_dot: &Vector4<f64>,
        theta_ddot: &Vector4<f64>,
    ) -> Result<RegressorRow> {
        let cfg = Configuration::from_consistent(&self.model, pose, theta)?;
        Ok(self.row_at(&cfg, theta_dot, theta_ddot))
    }

    /// The regressor of a batch of measured joint states, rows `k = 0..n`: `theta`,
    /// `theta_dot`, `theta_ddot` are row-major `(n, 4)` slices; the pose of each sample comes
    /// from forward geometry, warm-started at the previous sample's (the first from
    /// `guess`, or from the hanging-links start). Writes the poses into `pose_out`
    /// (`(n, 4)`) and `Y` into `y_out` (`(n, 4, N_PARAMS)`, row-major). Nothing allocates.
    ///
    /// Errors carry the sample: `Shape` for mismatched buffers, `NonFinite`, and forward
    /// geometry's (no convergence, singular, other working mode).
    pub fn batch(
        &self,
        theta: &[f64],
        theta_dot: &[f64],
        theta_ddot: &[f64],
        guess: Option<&Vector4<f64>>,
        pose_out: &mut [f64],
        y_out: &mut [f64],
    ) -> Result<()> {
        let n = theta.len() / N_LIMBS;
        if theta.len() % N_LIMBS != 0 {
            return Err(Error::Shape {
                what: "theta (rows of 4)",
                expected: N_LIMBS * n,
                got: theta.len(),
            });
        }
        for (what, got, expected) in [
            ("theta_dot", theta_dot.len(), N_LIMBS * n),
            ("theta_ddot", theta_ddot.len(), N_LIMBS * n),
            ("pose buffer", pose_out.len(), N_LIMBS * n),
            ("regressor buffer", y_out.len(), N_LIMBS * N_PARAMS * n),
        ] {
            if got != expected {
                return Err(Error::Shape {
                    what,
                    expected,
                    got,
                });
            }
        }
        let model = &self.model;
        let row4 = |a: &[f64], k: usize| Vector4::from_column_slice(&a[4 * k..4 * k + 4]);
        let mut last: Option<Vector4<f64>> = guess.copied();
        for k in 0..n {
            let (th, w, a) = (row4(theta, k), row4(theta_dot, k), row4(theta_ddot, k));
            check_finite_at("theta", th.as_slice(), k)?;
            check_finite_at("theta_dot", w.as_slice(), k)?;
            check_finite_at("theta_ddot", a.as_slice(), k)?;
            let pose = model
                .forward_kinematics(&th, last.as_ref(), model.params.mode)
                .map_err(|e| e.at_sample(k))?;
            let y = self.row(&pose, &th, &w, &a).map_err(|e| e.at_sample(k))?;
            pose_out[4 * k..4 * k + 4].copy_from_slice(pose.as_slice());
            let out = &mut y_out[k * N_LIMBS * N_PARAMS..(k + 1) * N_LIMBS * N_PARAMS];
            for r in 0..N_LIMBS {
                for c in 0..N_PARAMS {
                    out[r * N_PARAMS + c] = y[(r, c)];
                }
            }
            last = Some(pose);
        }
        Ok(())
    }
}
