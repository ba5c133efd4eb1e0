//! Robot description: geometry, platform transmission, masses and inertias, friction, limits.
//!
//! All quantities are SI (m, rad, kg, kg m^2, N m, s). Every key of a robot file is one row
//! of [`schema::SCHEMA`] (key, type, unit, range, doc, and the default: the value of
//! [`RobotParams::prototype`]); loading, validation, dumping, the Python schema and
//! `docs/parameters.md` all follow from that table. Validation errors name the key.

pub mod schema;

use crate::error::{Error, Result};
pub use crate::mode::{Mode, N_LIMBS};
pub use crate::platform::{PlatformKind, PlatformParams, SubPlatform};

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
    /// `limb.platform`: the sub-platform the limb ends on (`s_i = 1` on the slider).
    pub platform: SubPlatform,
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
    /// `inertia.slider_mass`: slider sub-platform mass [kg] (the seed's upper sub-platform, `m_pu`).
    pub slider_mass: f64,
    /// `inertia.carrier_mass`: carrier sub-platform mass [kg] (the seed's lower sub-platform, `m_pl`).
    pub carrier_mass: f64,
    /// `inertia.ee_mass`: end-effector mass (moves with the carrier, turns with `phi`) [kg] (rigid model).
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

/// How the drive estimates the joint rate from the measured angles (`drive.velocity_estimator`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VelocityEstimatorKind {
    /// The true rate (an ideal tachometer; the only estimator in continuous time).
    #[default]
    Exact,
    /// Backward difference of the measured angles.
    Difference,
    /// The backward difference through a first-order low-pass at `drive.velocity_cutoff`.
    Filtered,
}

crate::named_enum!(
    VelocityEstimatorKind,
    "drive.velocity_estimator",
    "expected \"exact\", \"difference\" or \"filtered\"",
    { Exact => "exact", Difference => "difference", Filtered => "filtered" }
);

/// The servo drive between the controller and the joints (TOML `[drive]`): the loop's rate,
/// the sensor chain (encoder, velocity estimate, delay, noise) and the actuator's delay and
/// noise. Integers (`encoder_counts`, the delays) are stored as numbers, as the file has
/// them, and checked to be whole by [`RobotParams::validate`]. The simulation's sensor and
/// actuator are built from it by `sim::drive` (the one conversion, for every binding).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveParams {
    /// `drive.control_rate`: rate of the servo loop (sensor, controller, actuator) [Hz].
    pub control_rate: f64,
    /// `drive.encoder_counts`: encoder resolution at the joint [counts/rev]; 0 = exact angles,
    /// else a whole number >= 4.
    pub encoder_counts: f64,
    /// `drive.velocity_estimator`: how the rate is obtained.
    pub velocity_estimator: VelocityEstimatorKind,
    /// `drive.velocity_cutoff`: cutoff of the filtered estimator [Hz], below the Nyquist
    /// frequency `control_rate / 2`.
    pub velocity_cutoff: f64,
    /// `drive.sensor_delay`: the controller sees the measurement of this many periods ago
    /// [control periods] (whole number).
    pub sensor_delay: f64,
    /// `drive.computation_delay`: the torque computed at `t_k` acts from `t_(k+d)` [control
    /// periods] (whole number).
    pub computation_delay: f64,
    /// `drive.torque_noise`: standard deviation of white torque noise per joint, held over
    /// the period [N m].
    pub torque_noise: f64,
    /// `drive.angle_noise`: standard deviation of white noise on every measured angle [rad].
    pub angle_noise: f64,
}

impl DriveParams {
    /// The ideal drive at 4 kHz: exact angles and rates, no delay, no noise (the paper's
    /// Simscape model; and the drive of a robot file written before `[drive]` existed).
    pub fn ideal() -> DriveParams {
        DriveParams {
            control_rate: 4000.0,
            encoder_counts: 0.0,
            velocity_estimator: VelocityEstimatorKind::Exact,
            velocity_cutoff: 400.0,
            sensor_delay: 0.0,
            computation_delay: 0.0,
            torque_noise: 0.0,
            angle_noise: 0.0,
        }
    }

    /// This drive made ideal at its own control rate (and cutoff): exact sensing, no delay,
    /// no noise.
    pub fn idealized(&self) -> DriveParams {
        DriveParams {
            control_rate: self.control_rate,
            velocity_cutoff: self.velocity_cutoff,
            ..DriveParams::ideal()
        }
    }

    /// A typical industrial servo drive (the built-in robots' `[drive]`, `docs/parameters.md`):
    /// 4 kHz loop, 17-bit absolute encoder at the joint, 400 Hz filtered velocity, one period of
    /// computation delay, 0.05 N m torque noise.
    pub fn typical() -> DriveParams {
        DriveParams {
            control_rate: 4000.0,
            encoder_counts: 131072.0,
            velocity_estimator: VelocityEstimatorKind::Filtered,
            velocity_cutoff: 400.0,
            sensor_delay: 0.0,
            computation_delay: 1.0,
            torque_noise: 0.05,
            angle_noise: 0.0,
        }
    }

    /// The whole check of a drive on its own (a `drive=` dict of `simulate`, the C ABI's
    /// overrides): every entry against its row of [`schema::SCHEMA`], then [`Self::validate`];
    /// with `continuous` (no control rate) also that the sampled-only entries are ideal
    /// (exact velocity, no sensor or computation delay, no angle noise: they are per control
    /// period). The error names `drive.<key>`.
    pub fn check(&self, continuous: bool) -> Result<()> {
        let mut p = RobotParams::prototype();
        p.drive = *self;
        schema::check_section_ranges(&p, "drive")?;
        self.validate()?;
        if continuous {
            const WHY: &str = "continuous time (no control rate) has no sampled drive: this \
                               entry is per control period, give 0 or a control rate";
            if self.velocity_estimator != VelocityEstimatorKind::Exact {
                return Err(Error::Invalid {
                    key: "drive.velocity_estimator",
                    limb: None,
                    reason: "continuous time (no control rate) has no sampled drive: an \
                             estimator from sampled angles needs a control rate, give \
                             \"exact\" or a control rate",
                });
            }
            for (key, x) in [
                ("drive.sensor_delay", self.sensor_delay),
                ("drive.computation_delay", self.computation_delay),
                ("drive.angle_noise", self.angle_noise),
            ] {
                if x != 0.0 {
                    return Err(Error::Parameter {
                        key,
                        limb: None,
                        value: x,
                        reason: WHY,
                    });
                }
            }
        }
        Ok(())
    }

    /// The relations the schema's ranges cannot say: whole counts (0 or >= 4) and delays, the
    /// filtered estimator's cutoff below the Nyquist frequency (the cutoff is used by that
    /// estimator only, so the other estimators take any cutoff in its range). The error
    /// names the key.
    pub fn validate(&self) -> Result<()> {
        let whole = |key: &'static str, x: f64| {
            if x.fract() != 0.0 {
                Err(Error::Parameter {
                    key,
                    limb: None,
                    value: x,
                    reason: "must be a whole number",
                })
            } else {
                Ok(())
            }
        };
        whole("drive.encoder_counts", self.encoder_counts)?;
        if self.encoder_counts > 0.0 && self.encoder_counts < 4.0 {
            return Err(Error::Parameter {
                key: "drive.encoder_counts",
                limb: None,
                value: self.encoder_counts,
                reason: "must be 0 (exact angles) or >= 4 counts/rev",
            });
        }
        whole("drive.sensor_delay", self.sensor_delay)?;
        whole("drive.computation_delay", self.computation_delay)?;
        if self.velocity_estimator == VelocityEstimatorKind::Filtered
            && !(self.velocity_cutoff < 0.5 * self.control_rate)
        {
            return Err(Error::Parameter {
                key: "drive.velocity_cutoff",
                limb: None,
                value: self.velocity_cutoff,
                reason: "the filtered estimator's cutoff must be below the Nyquist frequency \
                         drive.control_rate / 2 [Hz]: give a lower cutoff or another estimator",
            });
        }
        Ok(())
    }
}

/// The complete robot description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotParams {
    pub limbs: [LimbParams; N_LIMBS],
    pub geometry: Geometry,
    /// The platform transmission (`[platform]`).
    pub platform: PlatformParams,
    /// `geometry.working_mode`: the IK branch per limb.
    pub mode: Mode,
    pub mass: MassParams,
    pub friction: FrictionParams,
    pub limits: Limits,
    pub singularity: SingularityParams,
    /// The servo drive (`[drive]`).
    pub drive: DriveParams,
}

impl RobotParams {
    /// The default robot: the Ragnar-architecture prototype of the seed paper with the
    /// parameters reconstructed in `docs/parameters.md`, with its screw-pair (Heli4-type)
    /// platform: the slider is the upper sub-platform, on limbs 1 and 3, axis `e_z`.
    /// The defaults of [`schema::SCHEMA`] are its values.
    pub fn prototype() -> Self {
        let (ax, ay) = (0.28, 0.114);
        let q = std::f64::consts::FRAC_PI_4;
        let tilt = [-q, q, q, -q];
        let on = [
            SubPlatform::Slider,
            SubPlatform::Carrier,
            SubPlatform::Slider,
            SubPlatform::Carrier,
        ];
        let limbs = core::array::from_fn(|i| {
            let beta = (2 * i + 1) as f64 * q;
            LimbParams {
                base: [beta.cos().signum() * ax, beta.sin().signum() * ay, 0.0],
                pan: 0.0,
                tilt: tilt[i],
                attach_angle: beta,
                platform: on[i],
            }
        });
        RobotParams {
            limbs,
            geometry: Geometry {
                b: 0.30,
                l: 0.60,
                r: 0.10,
            },
            platform: PlatformParams {
                kind: PlatformKind::Translating,
                axis: [0.0, 0.0, 1.0],
                lead: 0.05,
                offset: 0.0,
                phi_min: -std::f64::consts::PI,
                phi_max: std::f64::consts::PI,
            },
            mode: Mode::PROTOTYPE,
            mass: MassParams {
                arm_mass: 0.16,
                arm_inertia: 0.0035,
                arm_com: 0.12,
                rotor_inertia: 1.0e-4,
                distal_mass: 0.126,
                slider_mass: 0.10,
                carrier_mass: 0.10,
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
            drive: DriveParams::typical(),
        }
    }

    /// The second built-in robot: the prototype's arms with an I4L-type platform
    /// (`docs/parameters.md`, "The I4L-type robot"). Two bars: the slider carries limbs 1
    /// and 2 (the `+y` side) and slides along `e_x` (parallel to `A_1 A_2`) on the carrier,
    /// which carries limbs 3 and 4 and the end effector; a rack on the slider turns a pinion
    /// of pitch radius 20 mm on the carrier (`h = 2 pi 20 mm = 125.7 mm/rev`), which turns the
    /// end effector; travel +/- 62.8 mm (`phi` within +/- 180 deg). The bars are heavier than
    /// the screw's sub-platforms (rack, pinion, guide); the rest is the prototype's.
    pub fn i4l() -> Self {
        let mut p = RobotParams::prototype();
        let on = [
            SubPlatform::Slider,
            SubPlatform::Slider,
            SubPlatform::Carrier,
            SubPlatform::Carrier,
        ];
        for (lp, s) in p.limbs.iter_mut().zip(on) {
            lp.platform = s;
        }
        p.platform = PlatformParams {
            kind: PlatformKind::Translating,
            axis: [1.0, 0.0, 0.0],
            lead: std::f64::consts::TAU * 0.020,
            offset: 0.0,
            phi_min: -std::f64::consts::PI,
            phi_max: std::f64::consts::PI,
        };
        p.mass.slider_mass = 0.12;
        p.mass.carrier_mass = 0.15;
        p
    }

    /// The built-in robots by name: `"prototype"` (screw, Heli4-type platform) and `"i4l"`
    /// (rack and pinion, I4L-type platform).
    pub fn builtin(name: &str) -> Option<RobotParams> {
        match name {
            "prototype" => Some(RobotParams::prototype()),
            "i4l" => Some(RobotParams::i4l()),
            _ => None,
        }
    }

    /// Names of [`RobotParams::builtin`].
    pub const BUILTIN: [&'static str; 2] = ["prototype", "i4l"];

    /// These parameters with another payload [kg] (a controller's model or a plant that
    /// assumes another load than the robot file): the one home of that override for the
    /// bindings and the C ABI. `payload` is checked against `inertia.payload`'s row of the
    /// schema ([`schema::Spec::check_value`]); the error names the caller's option `key`.
    pub fn with_payload(&self, payload: f64, key: &'static str) -> Result<RobotParams> {
        if let Some(spec) = schema::spec("inertia.payload") {
            spec.check_value(key, None, payload)?;
        }
        let mut p = *self;
        p.mass.payload = payload;
        Ok(p)
    }

    /// Check every value; the error names the key, the limb and the offending value.
    ///
    /// First every number against its row of [`schema::SCHEMA`] (finite, within its range),
    /// then the relations between keys.
    pub fn validate(&self) -> Result<()> {
        schema::check_ranges(self)?;
        self.drive.validate()?;
        let g = &self.geometry;
        let pp = &self.platform;
        let norm =
            (pp.axis[0] * pp.axis[0] + pp.axis[1] * pp.axis[1] + pp.axis[2] * pp.axis[2]).sqrt();
        if !((norm - 1.0).abs() <= 1e-9) {
            return Err(Error::Parameter {
                key: "platform.axis",
                limb: None,
                value: norm,
                reason: "must be a unit vector (the value is its length): divide it by its length",
            });
        }
        if pp.lead == 0.0 {
            return Err(Error::Parameter {
                key: "platform.lead",
                limb: None,
                value: pp.lead,
                reason: "must be non-zero, or phi is not controllable",
            });
        }
        if pp.phi_max <= pp.phi_min {
            return Err(Error::Parameter {
                key: "platform.phi_max",
                limb: None,
                value: pp.phi_max,
                reason: "must be greater than platform.phi_min",
            });
        }
        let n_slider = self
            .limbs
            .iter()
            .filter(|l| l.platform == SubPlatform::Slider)
            .count();
        if n_slider == 0 || n_slider == N_LIMBS {
            return Err(Error::Invalid {
                key: "limb.platform",
                limb: None,
                reason: "limbs on the slider: at least one limb must end on each sub-platform \
                         (\"slider\" and \"carrier\"), or phi is not controllable",
            });
        }
        let m = &self.mass;
        if m.arm_com > g.b {
            return Err(Error::Parameter {
                key: "inertia.arm_com",
                limb: None,
                value: m.arm_com,
                reason: "lies beyond the elbow (greater than geometry.b)",
            });
        }
        // The parallel-axis bound with a relative allowance of a few roundings: `m c^2`
        // computed as `(m c) c` or `m c c` differs by an ulp, which for a heavy arm is more
        // than any absolute slack.
        let bound = m.arm_mass * m.arm_com * m.arm_com;
        if m.arm_inertia < bound - 4.0 * f64::EPSILON * bound.abs() - 1e-15 {
            return Err(Error::Parameter {
                key: "inertia.arm_inertia",
                limb: None,
                value: m.arm_inertia,
                reason:
                    "below arm_mass * arm_com^2: no rigid body has that inertia about the axis \
                         (parallel-axis theorem)",
            });
        }
        let lim = &self.limits;
        for i in 0..N_LIMBS {
            if lim.theta_max[i] <= lim.theta_min[i] {
                return Err(Error::Parameter {
                    key: "limits.theta_max",
                    limb: Some(i),
                    value: lim.theta_max[i],
                    reason: "must be greater than limits.theta_min",
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_robots_are_valid() {
        for name in RobotParams::BUILTIN {
            RobotParams::builtin(name).unwrap().validate().unwrap();
        }
        assert!(RobotParams::builtin("h4").is_none());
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
        for l in p.limbs.iter_mut() {
            l.platform = SubPlatform::Carrier;
        }
        assert!(matches!(
            p.validate().unwrap_err(),
            Error::Invalid {
                key: "limb.platform",
                ..
            }
        ));

        let mut p = RobotParams::prototype();
        p.platform.axis = [0.0, 0.6, 0.6];
        let e = p.validate().unwrap_err();
        assert!(e.to_string().contains("platform.axis"), "{e}");
        assert!(e.to_string().contains("unit vector"), "{e}");
    }

    #[test]
    fn a_length_in_mm_gets_the_si_value_suggested() {
        let mut p = RobotParams::prototype();
        p.geometry.l = 600.0;
        let e = p.validate().unwrap_err();
        let s = e.to_string();
        assert!(
            matches!(
                e,
                Error::OutOfRange {
                    key: "geometry.l",
                    ..
                }
            ),
            "{s}"
        );
        assert!(s.contains("600 mm") && s.contains("0.6"), "{s}");
    }

    #[test]
    fn the_parallel_axis_bound_allows_rounding_for_heavy_arms_and_nothing_more() {
        let mut p = RobotParams::prototype();
        let (m, c) = (249.13047704915647_f64, 0.2578125_f64);
        p.mass.arm_mass = m;
        p.mass.arm_com = c;
        for inertia in [m * c * c, (m * c) * c, m * (c * c)] {
            p.mass.arm_inertia = inertia;
            assert!(p.validate().is_ok(), "{inertia:e}");
        }
        p.mass.arm_inertia = m * c * c * (1.0 - 1e-12);
        assert!(matches!(
            p.validate(),
            Err(Error::Parameter {
                key: "inertia.arm_inertia",
                ..
            })
        ));
    }

    #[test]
    fn a_payload_override_is_checked_and_named_by_the_caller_s_key() {
        let p = RobotParams::i4l();
        let q = p.with_payload(0.3, "plant_payload").unwrap();
        assert_eq!(q.mass.payload, 0.3);
        assert_eq!(q.mass.ee_mass, p.mass.ee_mass);
        let range = schema::spec("inertia.payload").unwrap().range;
        for bad in [-0.1, f64::NAN, f64::INFINITY, 1.0e4] {
            let e = p.with_payload(bad, "plant_payload").unwrap_err();
            assert!(
                matches!(
                    e,
                    Error::Parameter {
                        key: "plant_payload",
                        ..
                    } | Error::OutOfRange {
                        key: "plant_payload",
                        ..
                    }
                ),
                "{bad}: {e}"
            );
            // One line, the range and unit of the schema's row (not a hard-coded copy).
            let text = e.to_string();
            assert!(!text.contains("  ") && !text.contains('\n'), "{text}");
            if bad.is_finite() && bad > range.max {
                assert!(text.contains(&format!("{}] kg", range.max)), "{text}");
            }
        }
    }

    /// A drive on its own (`DriveParams::check`) gets the robot file's verdicts, and in
    /// continuous time refuses each sampled-only entry by name.
    #[test]
    fn a_drive_alone_is_checked_as_in_a_robot_file() {
        type Edit = fn(&mut DriveParams);
        let bad: [(&str, Edit); 4] = [
            ("drive.control_rate", |d| d.control_rate = 2.0e6),
            ("drive.torque_noise", |d| d.torque_noise = f64::NAN),
            ("drive.encoder_counts", |d| d.encoder_counts = 2.0),
            ("drive.velocity_cutoff", |d| d.control_rate = 500.0),
        ];
        for (key, edit) in bad {
            let mut p = RobotParams::prototype();
            edit(&mut p.drive);
            let (a, b) = (p.validate().unwrap_err(), p.drive.check(false).unwrap_err());
            assert_eq!(a.to_string(), b.to_string());
            assert!(b.to_string().contains(key), "{b}");
        }
        let ideal = DriveParams::ideal();
        ideal.check(true).unwrap();
        let typical = DriveParams::typical();
        typical.check(false).unwrap();
        let named = |d: DriveParams| match d.check(true).unwrap_err() {
            Error::Parameter { key, .. } | Error::Invalid { key, .. } => key,
            e => panic!("{e}"),
        };
        assert_eq!(named(typical), "drive.velocity_estimator");
        let sampled: [(&str, Edit); 3] = [
            ("drive.sensor_delay", |d| d.sensor_delay = 1.0),
            ("drive.computation_delay", |d| d.computation_delay = 2.0),
            ("drive.angle_noise", |d| d.angle_noise = 1e-4),
        ];
        for (key, edit) in sampled {
            let mut d = ideal;
            edit(&mut d);
            assert_eq!(named(d), key);
            assert!(d
                .check(true)
                .unwrap_err()
                .to_string()
                .contains("continuous"));
        }
        // Quantisation and torque noise exist in continuous time too.
        let mut d = ideal;
        d.encoder_counts = 4096.0;
        d.torque_noise = 0.1;
        d.check(true).unwrap();
    }

    /// Every key of `[drive]`: a bad value is refused naming `drive.<key>`.
    #[test]
    fn bad_drive_values_name_the_key() {
        type Edit = fn(&mut DriveParams);
        let cases: [(&str, Edit); 12] = [
            ("drive.control_rate", |d| d.control_rate = 0.0),
            ("drive.control_rate", |d| d.control_rate = f64::NAN),
            ("drive.encoder_counts", |d| d.encoder_counts = -1.0),
            ("drive.encoder_counts", |d| d.encoder_counts = 2.0),
            ("drive.encoder_counts", |d| d.encoder_counts = 1000.5),
            ("drive.velocity_cutoff", |d| d.velocity_cutoff = 0.0),
            ("drive.velocity_cutoff", |d| d.velocity_cutoff = 2000.0),
            ("drive.sensor_delay", |d| d.sensor_delay = 0.5),
            ("drive.sensor_delay", |d| d.sensor_delay = 10001.0),
            ("drive.computation_delay", |d| d.computation_delay = -1.0),
            ("drive.torque_noise", |d| d.torque_noise = -0.1),
            ("drive.angle_noise", |d| d.angle_noise = f64::INFINITY),
        ];
        for (key, edit) in cases {
            let mut p = RobotParams::prototype();
            edit(&mut p.drive);
            let e = p.validate().unwrap_err();
            let named = match e {
                Error::Parameter { key: k, .. } | Error::OutOfRange { key: k, .. } => k,
                _ => "",
            };
            assert_eq!(named, key, "{e}");
            assert!(e.to_string().contains(key), "{e}");
        }
        // At the Nyquist frequency itself: refused; just below: accepted.
        let mut p = RobotParams::prototype();
        p.drive.velocity_cutoff = 0.5 * p.drive.control_rate;
        assert!(p.validate().is_err());
        p.drive.velocity_cutoff = 1999.0;
        p.validate().unwrap();
        p.drive.encoder_counts = 0.0;
        p.validate().unwrap();
        // The cutoff is the filtered estimator's only: any cutoff in range for the others.
        for k in [
            VelocityEstimatorKind::Exact,
            VelocityEstimatorKind::Difference,
        ] {
            let mut p = RobotParams::prototype();
            p.drive.control_rate = 500.0;
            p.drive.velocity_estimator = k;
            p.validate().unwrap();
            p.drive.check(false).unwrap();
        }
        assert_eq!(
            "filtered".parse::<VelocityEstimatorKind>().unwrap(),
            VelocityEstimatorKind::Filtered
        );
        assert!("kalman".parse::<VelocityEstimatorKind>().is_err());
        for k in VelocityEstimatorKind::ALL {
            assert_eq!(k.name().parse::<VelocityEstimatorKind>().unwrap(), k);
        }
    }
}
