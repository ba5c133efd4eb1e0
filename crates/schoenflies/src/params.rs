//! Robot description: geometry, masses and inertias, friction, limits.
//!
//! All quantities are SI (m, rad, kg, kg m^2, N m, s). The TOML keys of the Python
//! package are given in the doc comment of each field; validation errors name them.

use crate::error::{Error, Result};
use crate::kinematics::Mode;

/// Number of limbs of the robots this crate models.
pub const N_LIMBS: usize = 4;

/// One limb's attachment geometry (TOML `[[limb]]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimbParams {
    /// `limb.base`: centre of the actuated joint `A_i` in the base frame [m].
    pub base: [f64; 3],
    /// `limb.pan`: rotation of the arm frame about the base z axis [rad]; `R_i = Rz(pan) Ry(tilt)`.
    pub pan: f64,
    /// `limb.tilt`: rotation of the arm frame about its y axis [rad]; the actuated axis is `u_i = R_i e_z`.
    pub tilt: f64,
    /// `limb.attach_angle`: angle `g_i` of the platform joint `C_i` about the platform centre [rad].
    pub attach_angle: f64,
    /// `limb.upper`: true if the limb ends on the upper sub-platform (`s_i = 1`).
    pub upper: bool,
}

/// Geometry shared by all limbs (TOML `[geometry]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// `geometry.b`: proximal arm length `b` (`|B_i - A_i|`) [m].
    pub b: f64,
    /// `geometry.l`: distal link length `l` (`|C_i - B_i|`) [m].
    pub l: f64,
    /// `geometry.r`: radius `r` of the platform joints about the platform centre [m].
    pub r: f64,
    /// `geometry.h`: screw lead `h` (relative sub-platform travel per end-effector turn) [m/rev].
    pub h: f64,
    /// `geometry.z0`: height of the upper sub-platform joints above the lower ones at `phi = 0` [m].
    pub z0: f64,
}

/// Masses and inertias (TOML `[inertia]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassParams {
    /// `inertia.arm_mass`: proximal arm mass `m_b` [kg].
    pub arm_mass: f64,
    /// `inertia.arm_inertia`: proximal arm inertia about its actuated axis [kg m^2] (rigid model).
    pub arm_inertia: f64,
    /// `inertia.arm_com`: distance of the arm's centre of mass from `A_i` along the arm [m] (rigid model).
    pub arm_com: f64,
    /// `inertia.rotor_inertia`: actuator inertia reflected to the joint (rotor and gearbox) [kg m^2] (rigid model).
    pub rotor_inertia: f64,
    /// `inertia.distal_mass`: mass of one distal parallelogram (both rods) [kg]; `m_l` is half of it.
    pub distal_mass: f64,
    /// `inertia.upper_mass`: upper sub-platform mass `m_pu` [kg].
    pub upper_mass: f64,
    /// `inertia.lower_mass`: lower sub-platform mass `m_pl` [kg].
    pub lower_mass: f64,
    /// `inertia.ee_mass`: end-effector mass (moves with the lower sub-platform, turns with `phi`) [kg] (rigid model).
    pub ee_mass: f64,
    /// `inertia.ee_inertia`: end-effector inertia about the vertical axis [kg m^2] (rigid model).
    pub ee_inertia: f64,
    /// `inertia.payload`: payload mass, carried by the end effector [kg].
    pub payload: f64,
    /// `inertia.payload_inertia`: payload inertia about the vertical axis [kg m^2] (rigid model).
    pub payload_inertia: f64,
    /// `inertia.gravity`: gravitational acceleration `g`, acting along `-e_z` [m/s^2].
    pub gravity: f64,
}

/// Joint friction of the plant (TOML `[friction]`): `tau_f = viscous * w + coulomb * tanh(w / velocity_scale)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionParams {
    /// `friction.viscous`: viscous coefficient per joint [N m s/rad].
    pub viscous: [f64; N_LIMBS],
    /// `friction.coulomb`: Coulomb friction torque per joint [N m].
    pub coulomb: [f64; N_LIMBS],
    /// `friction.velocity_scale`: joint speed at which the smoothed Coulomb term reaches tanh(1) of its value [rad/s].
    pub velocity_scale: f64,
}

/// Joint and actuator limits (TOML `[limits]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// `limits.theta_min`: lower joint limit per joint [rad].
    pub theta_min: [f64; N_LIMBS],
    /// `limits.theta_max`: upper joint limit per joint [rad].
    pub theta_max: [f64; N_LIMBS],
    /// `limits.torque_max`: actuator peak torque per joint [N m].
    pub torque_max: [f64; N_LIMBS],
    /// `limits.arm_clearance`: smallest allowed distance between two proximal arm axes (tube diameter) [m].
    pub arm_clearance: f64,
}

/// Thresholds of the singularity checks (TOML `[singularity]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularityParams {
    /// `singularity.characteristic_length`: length that makes `phi` commensurate with positions in
    /// condition numbers [m].
    pub characteristic_length: f64,
    /// `singularity.parallel_threshold`: smallest allowed `|det J_x'|`, where
    /// `J_x' = J_x diag(1, 1, 1, 1/L) / l` is dimensionless [-].
    pub parallel_threshold: f64,
    /// `singularity.serial_threshold`: smallest allowed `|J_theta,ii| / (b l)` (the sine of the angle
    /// between the distal link and the plane normal to the arm's motion) [-].
    pub serial_threshold: f64,
}

/// The complete robot description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotParams {
    pub limbs: [LimbParams; N_LIMBS],
    pub geometry: Geometry,
    /// `geometry.working_mode`: the IK branch per limb.
    pub mode: Mode,
    pub mass: MassParams,
    pub friction: FrictionParams,
    pub limits: Limits,
    pub singularity: SingularityParams,
}

impl RobotParams {
    /// The default robot: the Ragnar-architecture prototype of the seed paper with the
    /// parameters reconstructed in `docs/parameters.md`.
    pub fn prototype() -> Self {
        let (ax, ay) = (0.28, 0.114);
        let q = std::f64::consts::FRAC_PI_4;
        let tilt = [-q, q, q, -q];
        let upper = [true, false, true, false];
        let limbs = core::array::from_fn(|i| {
            let beta = (2 * i + 1) as f64 * q;
            LimbParams {
                base: [beta.cos().signum() * ax, beta.sin().signum() * ay, 0.0],
                pan: 0.0,
                tilt: tilt[i],
                attach_angle: beta,
                upper: upper[i],
            }
        });
        RobotParams {
            limbs,
            geometry: Geometry {
                b: 0.30,
                l: 0.60,
                r: 0.10,
                h: 0.05,
                z0: 0.0,
            },
            mode: Mode::PROTOTYPE,
            mass: MassParams {
                arm_mass: 0.16,
                arm_inertia: 0.0035,
                arm_com: 0.12,
                rotor_inertia: 1.0e-4,
                distal_mass: 0.126,
                upper_mass: 0.10,
                lower_mass: 0.10,
                ee_mass: 0.05,
                ee_inertia: 4.0e-5,
                payload: 1.0,
                payload_inertia: 4.2e-4,
                gravity: 9.81,
            },
            friction: FrictionParams {
                viscous: [0.02; N_LIMBS],
                coulomb: [0.2; N_LIMBS],
                velocity_scale: 0.05,
            },
            limits: Limits {
                theta_min: [-std::f64::consts::PI; N_LIMBS],
                theta_max: [std::f64::consts::PI; N_LIMBS],
                torque_max: [80.0; N_LIMBS],
                arm_clearance: 0.02,
            },
            singularity: SingularityParams {
                characteristic_length: 0.10,
                parallel_threshold: 1.0e-6,
                serial_threshold: 1.0e-6,
            },
        }
    }

    /// Check every value; the error names the TOML key, the limb and the offending value.
    pub fn validate(&self) -> Result<()> {
        let g = &self.geometry;
        positive("geometry.b", None, g.b)?;
        positive("geometry.l", None, g.l)?;
        non_negative("geometry.r", None, g.r)?;
        finite("geometry.z0", None, g.z0)?;
        finite("geometry.h", None, g.h)?;
        if g.h == 0.0 {
            return Err(Error::Parameter {
                key: "geometry.h",
                limb: None,
                value: g.h,
                reason: "the screw lead must be non-zero, or phi is not controllable",
            });
        }
        let mut n_upper = 0;
        for (i, limb) in self.limbs.iter().enumerate() {
            for &v in &limb.base {
                finite("limb.base", Some(i), v)?;
            }
            finite("limb.pan", Some(i), limb.pan)?;
            finite("limb.tilt", Some(i), limb.tilt)?;
            finite("limb.attach_angle", Some(i), limb.attach_angle)?;
            n_upper += limb.upper as usize;
        }
        if n_upper != 2 {
            return Err(Error::Parameter {
                key: "limb.upper",
                limb: None,
                value: n_upper as f64,
                reason: "exactly two limbs must end on the upper sub-platform",
            });
        }
        let m = &self.mass;
        non_negative("inertia.arm_mass", None, m.arm_mass)?;
        non_negative("inertia.arm_inertia", None, m.arm_inertia)?;
        non_negative("inertia.arm_com", None, m.arm_com)?;
        non_negative("inertia.rotor_inertia", None, m.rotor_inertia)?;
        non_negative("inertia.distal_mass", None, m.distal_mass)?;
        positive("inertia.upper_mass", None, m.upper_mass)?;
        positive("inertia.lower_mass", None, m.lower_mass)?;
        non_negative("inertia.ee_mass", None, m.ee_mass)?;
        non_negative("inertia.ee_inertia", None, m.ee_inertia)?;
        non_negative("inertia.payload", None, m.payload)?;
        non_negative("inertia.payload_inertia", None, m.payload_inertia)?;
        non_negative("inertia.gravity", None, m.gravity)?;
        if m.arm_com > g.b {
            return Err(Error::Parameter {
                key: "inertia.arm_com",
                limb: None,
                value: m.arm_com,
                reason: "lies beyond the elbow (greater than geometry.b)",
            });
        }
        if m.arm_inertia + 1e-15 < m.arm_mass * m.arm_com * m.arm_com {
            return Err(Error::Parameter {
                key: "inertia.arm_inertia",
                limb: None,
                value: m.arm_inertia,
                reason:
                    "below arm_mass * arm_com^2: no rigid body has that inertia about the axis \
                         (parallel-axis theorem)",
            });
        }
        let f = &self.friction;
        for i in 0..N_LIMBS {
            non_negative("friction.viscous", Some(i), f.viscous[i])?;
            non_negative("friction.coulomb", Some(i), f.coulomb[i])?;
        }
        positive("friction.velocity_scale", None, f.velocity_scale)?;
        let lim = &self.limits;
        for i in 0..N_LIMBS {
            finite("limits.theta_min", Some(i), lim.theta_min[i])?;
            finite("limits.theta_max", Some(i), lim.theta_max[i])?;
            if lim.theta_max[i] <= lim.theta_min[i] {
                return Err(Error::Parameter {
                    key: "limits.theta_max",
                    limb: Some(i),
                    value: lim.theta_max[i],
                    reason: "must be greater than limits.theta_min",
                });
            }
            positive("limits.torque_max", Some(i), lim.torque_max[i])?;
        }
        non_negative("limits.arm_clearance", None, lim.arm_clearance)?;
        let s = &self.singularity;
        positive(
            "singularity.characteristic_length",
            None,
            s.characteristic_length,
        )?;
        non_negative("singularity.parallel_threshold", None, s.parallel_threshold)?;
        non_negative("singularity.serial_threshold", None, s.serial_threshold)?;
        Ok(())
    }
}

fn finite(key: &'static str, limb: Option<usize>, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::Parameter {
            key,
            limb,
            value,
            reason: "must be a finite number",
        })
    }
}

fn positive(key: &'static str, limb: Option<usize>, value: f64) -> Result<()> {
    finite(key, limb, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(Error::Parameter {
            key,
            limb,
            value,
            reason: "must be positive",
        })
    }
}

fn non_negative(key: &'static str, limb: Option<usize>, value: f64) -> Result<()> {
    finite(key, limb, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(Error::Parameter {
            key,
            limb,
            value,
            reason: "must not be negative",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prototype_is_valid() {
        RobotParams::prototype().validate().unwrap();
    }

    #[test]
    fn prototype_bases_follow_the_paper() {
        let p = RobotParams::prototype();
        // Eq. 1a: A_i = (sgn cos b_i a_x, sgn sin b_i a_y, 0), x parallel to A1A2.
        assert_eq!(p.limbs[0].base, [0.28, 0.114, 0.0]);
        assert_eq!(p.limbs[1].base, [-0.28, 0.114, 0.0]);
        assert_eq!(p.limbs[2].base, [-0.28, -0.114, 0.0]);
        assert_eq!(p.limbs[3].base, [0.28, -0.114, 0.0]);
    }

    #[test]
    fn bad_values_name_the_key() {
        let mut p = RobotParams::prototype();
        p.geometry.b = -0.3;
        let e = p.validate().unwrap_err();
        assert!(matches!(
            e,
            Error::Parameter {
                key: "geometry.b",
                ..
            }
        ));
        assert!(e.to_string().contains("geometry.b"));
        assert!(e.to_string().contains("-0.3"));

        let mut p = RobotParams::prototype();
        p.friction.coulomb[2] = f64::NAN;
        let e = p.validate().unwrap_err();
        assert!(matches!(
            e,
            Error::Parameter {
                key: "friction.coulomb",
                limb: Some(2),
                ..
            }
        ));
        assert!(e.to_string().contains("limb 3"), "{e}");

        let mut p = RobotParams::prototype();
        p.mass.arm_inertia = 1e-4;
        assert!(matches!(
            p.validate().unwrap_err(),
            Error::Parameter {
                key: "inertia.arm_inertia",
                ..
            }
        ));

        let mut p = RobotParams::prototype();
        p.limbs[1].upper = true;
        assert!(matches!(
            p.validate().unwrap_err(),
            Error::Parameter {
                key: "limb.upper",
                ..
            }
        ));
    }
}
