//! Mass models: the coefficients of every kinetic- and potential-energy term the assembler
//! sums (DESIGN §3; paper Eq. 15, 21-22). See `docs/model.md`.
//!
//! A [`MassModel`] is a list of coefficients, not code: the same assembler
//! ([`Model::dynamics_terms`](crate::Model::dynamics_terms)) serves the lumped model of the
//! paper and the rigid plant.
//!
//! Terms, per limb `i`:
//! - everything rigid with the proximal arm: a scalar inertia `axis_inertia` about `u_i`
//!   (no potential), a point mass `com_mass` at `A_i + com_distance e_i` and a point mass
//!   `elbow_mass` at `B_i`;
//! - a point mass `link_mid_mass` at the midpoint `(B_i + C_i) / 2` of the distal link.
//!
//! and for the mobile platform:
//! - the slider (the screw's upper sub-platform), mass `slider_mass`, velocity
//!   `H_s pose_dot` with `H_s = [I_3 | lead axis]` (Eq. 9a for the screw), centre
//!   `p + (offset + lead phi) axis`;
//! - the carrier (the screw's lower sub-platform) with the end effector, mass
//!   `carrier_mass`, velocity `H_c pose_dot = [I_3 | 0] pose_dot` (Eq. 9b), centre `p`;
//! - a rotary inertia `yaw_inertia` about `e_z` turning with `phi`.
//!
//! The sub-platform velocity maps come from the robot's [`Platform`] transmission
//! ([`Model::platform`], its one home): the constructors take the [`Model`], and
//! [`MassModel::refresh`] the transmission to derive the pose-space terms for. Point masses at
//! the platform joints `C_i` are folded into `slider_mass` / `carrier_mass`.

use nalgebra::{Matrix4, Vector4};

use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::mode::N_LIMBS;
use crate::params::SubPlatform;
use crate::platform::Platform;

/// How the rigid model represents the distal parallelogram of mass `m_d` (both rods).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DistalModel {
    /// Slender rods, spin about their own axis ignored: `T = m_d/6 (|Bdot|^2 + Bdot.Cdot + |Cdot|^2)`,
    /// exactly `m_d/6` at `B_i` and `C_i` plus `2 m_d/3` at the midpoint. The plant's default.
    #[default]
    SlenderRod,
    /// The paper's lumping: `m_d/2` at each end (`T = m_d/4 (|Bdot|^2 + |Cdot|^2)`). This is
    /// the rod's translational energy plus three times its rotational energy
    /// (`T_end - T_rod = m_d/12 |Cdot - Bdot|^2`), not "the rod without rotation".
    EndMasses,
}

/// Options of [`MassModel::rigid`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct RigidOptions {
    /// Distal-link representation (default: slender rods).
    pub distal: DistalModel,
}

/// Which mass model, by the name every interface uses: `"lumped"` (the paper's Eq. 21-22,
/// [`MassModel::lumped`]) or `"rigid"` (the plant, [`MassModel::rigid`] with the default
/// options). The one mapping of these names (the run options, the controller's model, the
/// dynamics bindings, the C ABI's specs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MassModelKind {
    /// The paper's lumped model.
    Lumped,
    /// The rigid model (slender distal rods, end effector, reflected rotor inertia).
    Rigid,
}

crate::named_enum!(MassModelKind, "mass_model", "expected \"lumped\" or \"rigid\"", {
    Lumped => "lumped",
    Rigid => "rigid",
});

impl MassModelKind {
    /// The mass model of this kind for `model`'s robot.
    pub fn build(self, model: &Model) -> MassModel {
        match self {
            MassModelKind::Lumped => MassModel::lumped(model),
            MassModelKind::Rigid => MassModel::rigid(model, RigidOptions::default()),
        }
    }
}

/// Coefficients of the energy terms of one mass model (SI: kg, m, kg m^2, m/s^2).
///
/// Fields are public so a controller can use a perturbed model; keep masses and inertias
/// non-negative, or `M(theta)` may lose positive definiteness
/// ([`Error::NotPositiveDefinite`](crate::Error::NotPositiveDefinite)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassModel {
    /// Inertia about `u_i` of the parts rigid with arm `i` beyond the point masses below
    /// (arm about its centre of mass + reflected rotor) [kg m^2].
    pub axis_inertia: [f64; N_LIMBS],
    /// Point mass of arm `i` at its centre of mass [kg].
    pub com_mass: [f64; N_LIMBS],
    /// Distance of that centre of mass from `A_i` along `e_i` [m].
    pub com_distance: [f64; N_LIMBS],
    /// Point mass at the elbow `B_i` [kg].
    pub elbow_mass: [f64; N_LIMBS],
    /// Point mass at the distal-link midpoint `(B_i + C_i) / 2` [kg].
    pub link_mid_mass: [f64; N_LIMBS],
    /// Slider sub-platform plus the point masses at the slider's platform joints [kg].
    pub slider_mass: f64,
    /// Carrier sub-platform plus end effector, payload and the point masses at the carrier's
    /// platform joints [kg].
    pub carrier_mass: f64,
    /// Inertia about `e_z` of what turns with `phi` (end effector and payload) [kg m^2].
    pub yaw_inertia: f64,
    /// Gravitational acceleration `g` along `-e_z` [m/s^2].
    pub gravity: f64,
    /// `b` [m] (the elbow radius), copied from the geometry.
    pub arm_length: f64,
    /// Pose-space mass matrix of the platform terms,
    /// `W = m_s H_s^T H_s + m_c H_c^T H_c + I_z e_4 e_4^T` (derived from the coefficients and
    /// the robot's transmission by [`MassModel::refresh`]).
    pub pose_mass: Matrix4<f64>,
    /// Pose-space gravity gradient `dV/dpose = g (H_s^T m_s + H_c^T m_c) e_z` (derived).
    pub pose_gravity: Vector4<f64>,
    /// `pose_mass` plus the pose part of the distal-link midpoints,
    /// `sum_i m_mid,i / 4 P_i^T P_i` with `P_i = dC_i/dpose` (derived): the constant matrix
    /// the assembly projects once (`docs/model.md`).
    pub projected_mass: Matrix4<f64>,
    /// `pose_gravity` plus the midpoints' `sum_i m_mid,i g / 2 P_i^T e_z` (derived).
    pub projected_gravity: Vector4<f64>,
    /// Per limb `g arm_moment_i / b` [N]: the arm-fixed masses' gravity torque is this times
    /// `t_i . e_z` (derived; no division in the assembly).
    pub arm_gravity: [f64; N_LIMBS],
}

impl MassModel {
    /// The paper's lumped model (Eq. 15, 21-22) with DESIGN's fixes: arm inertia
    /// `(m_b/3 + m_l) b^2`, `m_l = m_d/2` at each end of the distal link, upper sub-platform
    /// `m_pu + 2 m_l`, lower `m_pl + 2 m_l + payload`, arm potential `(m_b/2 + m_l) g b e_i.e_z`
    /// (for any transmission: `m_l` at each platform joint, on the limb's sub-platform).
    ///
    /// Stored as: arm point mass `m_b` at `b/2` plus `m_b b^2/12` about the axis (together
    /// exactly `m_b b^2/3` and `m_b g b/2 e_i.e_z`), `m_l` at the elbow, and `m_l` at each
    /// platform joint folded into its sub-platform. No end-effector mass or yaw inertia.
    /// Masses from `model.params.mass`, the rest from `model` (for another payload, build
    /// from [`Model::with_payload`]).
    pub fn lumped(model: &Model) -> MassModel {
        let params = &model.params;
        let m = &params.mass;
        let b = params.geometry.b;
        let ml = 0.5 * m.distal_mass;
        let (mut slider, mut carrier) = (m.slider_mass, m.carrier_mass + m.payload);
        for lp in &params.limbs {
            match lp.platform {
                SubPlatform::Slider => slider += ml,
                SubPlatform::Carrier => carrier += ml,
            }
        }
        MassModel {
            axis_inertia: [m.arm_mass * b * b / 12.0; N_LIMBS],
            com_mass: [m.arm_mass; N_LIMBS],
            com_distance: [0.5 * b; N_LIMBS],
            elbow_mass: [ml; N_LIMBS],
            link_mid_mass: [0.0; N_LIMBS],
            slider_mass: slider,
            carrier_mass: carrier,
            yaw_inertia: 0.0,
            ..MassModel::platform_only(model)
        }
        .refresh(&model.platform)
    }

    /// The rigid plant: arm inertia about its axis plus reflected rotor inertia, arm centre of
    /// mass at `arm_com`, distal parallelograms per `options.distal`, sub-platforms, and an end
    /// effector (`ee_mass + payload`, `ee_inertia + payload_inertia` about z) moving with the
    /// carrier and turning with `phi`.
    ///
    /// With `rotor_inertia = ee_mass = ee_inertia = payload_inertia = 0`,
    /// `arm_inertia = m_b b^2/3`, `arm_com = b/2` and [`DistalModel::EndMasses`] it equals
    /// [`MassModel::lumped`].
    pub fn rigid(model: &Model, options: RigidOptions) -> MassModel {
        let params = &model.params;
        let m = &params.mass;
        let md = m.distal_mass;
        let (end, mid) = match options.distal {
            DistalModel::SlenderRod => (md / 6.0, 2.0 * md / 3.0),
            DistalModel::EndMasses => (0.5 * md, 0.0),
        };
        let (mut slider, mut carrier) = (m.slider_mass, m.carrier_mass + m.ee_mass + m.payload);
        for lp in &params.limbs {
            match lp.platform {
                SubPlatform::Slider => slider += end,
                SubPlatform::Carrier => carrier += end,
            }
        }
        MassModel {
            axis_inertia: [m.arm_inertia - m.arm_mass * m.arm_com * m.arm_com + m.rotor_inertia;
                N_LIMBS],
            com_mass: [m.arm_mass; N_LIMBS],
            com_distance: [m.arm_com; N_LIMBS],
            elbow_mass: [end; N_LIMBS],
            link_mid_mass: [mid; N_LIMBS],
            slider_mass: slider,
            carrier_mass: carrier,
            yaw_inertia: m.ee_inertia + m.payload_inertia,
            ..MassModel::platform_only(model)
        }
        .refresh(&model.platform)
    }

    /// All-zero masses with `model`'s gravity and arm length (a base for hand-built models:
    /// set the coefficients, then [`MassModel::refresh`] with `&model.platform`).
    pub fn platform_only(model: &Model) -> MassModel {
        let params = &model.params;
        MassModel {
            axis_inertia: [0.0; N_LIMBS],
            com_mass: [0.0; N_LIMBS],
            com_distance: [0.0; N_LIMBS],
            elbow_mass: [0.0; N_LIMBS],
            link_mid_mass: [0.0; N_LIMBS],
            slider_mass: 0.0,
            carrier_mass: 0.0,
            yaw_inertia: 0.0,
            gravity: params.mass.gravity,
            arm_length: params.geometry.b,
            pose_mass: Matrix4::zeros(),
            pose_gravity: Vector4::zeros(),
            projected_mass: Matrix4::zeros(),
            projected_gravity: Vector4::zeros(),
            arm_gravity: [0.0; N_LIMBS],
        }
    }

    /// Recompute the derived pose-space terms (`pose_mass`, `pose_gravity`,
    /// `projected_mass`, `projected_gravity`, `arm_gravity`) for the transmission `platform` (the robot's
    /// [`Model::platform`]) after editing the coefficients.
    #[must_use]
    pub fn refresh(mut self, platform: &Platform) -> MassModel {
        let (ms, mc) = (self.slider_mass, self.carrier_mass);
        let (hs, hc) = (platform.slider_jacobian(), platform.carrier_jacobian());
        let mut w = ms * hs.tr_mul(&hs) + mc * hc.tr_mul(&hc);
        w[(3, 3)] += self.yaw_inertia;
        self.pose_mass = w;
        // V = g (m_s z_s + m_c z_c): the gradient is g (m_s H_s + m_c H_c)^T e_z.
        let gz = self.gravity;
        self.pose_gravity = Vector4::from_fn(|c, _| gz * (ms * hs[(2, c)] + mc * hc[(2, c)]));
        // The midpoint velocity is (Bdot_i + P_i pose_dot) / 2: its P_i part is constant in
        // pose space, like the sub-platforms'.
        let (mut wp, mut gp) = (w, self.pose_gravity);
        for i in 0..N_LIMBS {
            let mid = self.link_mid_mass[i];
            if mid != 0.0 {
                let p = platform.joint_jacobian(i);
                wp += (0.25 * mid) * p.tr_mul(&p);
                gp += (0.5 * mid * gz) * p.row(2).transpose();
            }
        }
        self.projected_mass = wp;
        self.projected_gravity = gp;
        let inv_b = 1.0 / self.arm_length;
        self.arm_gravity = core::array::from_fn(|i| gz * self.arm_moment(i) * inv_b);
        self
    }

    /// This model with the payload changed by `mass` [kg] (moving with the carrier, as the
    /// payload of [`MassModel::lumped`] and [`MassModel::rigid`]) and `yaw_inertia` [kg m^2]
    /// about `e_z` (turning with `phi`), derived terms refreshed for `platform`. Both models
    /// are linear in the payload, so this is the model built with the other payload (to
    /// rounding). A [`PayloadSchedule`](crate::dynamics::PayloadSchedule) applies its jumps
    /// with it. Nothing allocates.
    #[must_use]
    pub fn with_payload_change(
        mut self,
        mass: f64,
        yaw_inertia: f64,
        platform: &Platform,
    ) -> MassModel {
        self.carrier_mass += mass;
        self.yaw_inertia += yaw_inertia;
        self.refresh(platform)
    }

    /// `Error::Parameter` with key `key` unless this is a mass model of `model`: every
    /// coefficient finite, `arm_length` the model's `geometry.b` and the derived terms those of
    /// its transmission (`model.platform`). A mass model built for a robot with another arm
    /// length or transmission, or edited without [`MassModel::refresh`], is refused rather
    /// than simulated with stale terms. The plant and the control laws call it.
    pub fn check_for(&self, model: &Model, key: &'static str) -> Result<()> {
        let scalars = [
            self.slider_mass,
            self.carrier_mass,
            self.yaw_inertia,
            self.gravity,
            self.arm_length,
        ];
        let bad = self
            .axis_inertia
            .iter()
            .chain(&self.com_mass)
            .chain(&self.com_distance)
            .chain(&self.elbow_mass)
            .chain(&self.link_mid_mass)
            .chain(&scalars)
            .find(|x| !x.is_finite());
        if let Some(&value) = bad {
            return Err(Error::Parameter {
                key,
                limb: None,
                value,
                reason: "every coefficient of the mass model must be finite",
            });
        }
        if self.arm_length != model.params.geometry.b {
            return Err(Error::Parameter {
                key,
                limb: None,
                value: self.arm_length,
                reason: "the mass model's arm_length [m] is not this robot's geometry.b (a mass \
                         model of another robot)",
            });
        }
        if self.refresh(&model.platform) != *self {
            return Err(Error::Invalid {
                key,
                limb: None,
                reason: "the mass model's pose-space terms are not those of this robot's \
                         platform transmission (built for another robot, or coefficients edited \
                         without MassModel::refresh(&model.platform))",
            });
        }
        Ok(())
    }

    /// Joint-space diagonal inertia of limb `i`:
    /// `axis_inertia + com_mass com_distance^2 + elbow_mass b^2` [kg m^2].
    #[inline]
    pub fn joint_inertia(&self, i: usize) -> f64 {
        let b = self.arm_length;
        self.axis_inertia[i]
            + self.com_mass[i] * self.com_distance[i] * self.com_distance[i]
            + self.elbow_mass[i] * b * b
    }

    /// First moment of the arm-fixed masses of limb `i` about `A_i` along `e_i`,
    /// `com_mass com_distance + elbow_mass b` [kg m]; their potential is `g * this * e_i.e_z`.
    #[inline]
    pub fn arm_moment(&self, i: usize) -> f64 {
        self.com_mass[i] * self.com_distance[i] + self.elbow_mass[i] * self.arm_length
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projected_mass_has_the_structure_the_assembly_uses() {
        // The assembly reads W' = [a I_3, v; v^T, w] from five entries: it must be exactly that.
        for name in ["prototype", "i4l"] {
            let m = Model::new(crate::params::RobotParams::builtin(name).unwrap()).unwrap();
            for mm in [
                MassModel::lumped(&m),
                MassModel::rigid(&m, RigidOptions::default()),
            ] {
                let w = mm.projected_mass;
                assert_eq!(w, w.transpose(), "{name}");
                assert!(w[(0, 0)] > 0.0 && w[(1, 1)] == w[(0, 0)] && w[(2, 2)] == w[(0, 0)]);
                assert_eq!([w[(0, 1)], w[(0, 2)], w[(1, 2)]], [0.0; 3], "{name}");
                assert_eq!(
                    mm.pose_mass.upper_triangle(),
                    mm.pose_mass.lower_triangle().transpose()
                );
            }
        }
    }

    #[test]
    fn a_payload_change_is_the_model_built_with_the_other_payload() {
        for name in ["prototype", "i4l"] {
            let m = Model::new(crate::params::RobotParams::builtin(name).unwrap()).unwrap();
            let p0 = m.params.mass.payload;
            let m2 = m.with_payload(p0 + 0.7, "payload").unwrap();
            let di = 0.7 * m.params.mass.payload_inertia / p0;
            let mut p = m2.params;
            p.mass.payload_inertia += di;
            let m2 = Model::new(p).unwrap();
            for (a, b) in [
                (
                    MassModel::lumped(&m).with_payload_change(0.7, 0.0, &m.platform),
                    MassModel::lumped(&m2),
                ),
                (
                    MassModel::rigid(&m, RigidOptions::default()).with_payload_change(
                        0.7,
                        di,
                        &m.platform,
                    ),
                    MassModel::rigid(&m2, RigidOptions::default()),
                ),
            ] {
                assert!((a.pose_mass - b.pose_mass).abs().max() < 1e-12, "{name}");
                assert!((a.projected_gravity - b.projected_gravity).abs().max() < 1e-12);
                assert!((a.carrier_mass - b.carrier_mass).abs() < 1e-12);
                assert!((a.yaw_inertia - b.yaw_inertia).abs() < 1e-15);
            }
        }
    }
    #[test]
    fn the_schedule_s_payload_cap_is_the_schema_s() {
        let r = crate::params::schema::spec("inertia.payload")
            .unwrap()
            .range;
        assert_eq!(r.max, crate::dynamics::payload::MAX_PAYLOAD);
    }
}
