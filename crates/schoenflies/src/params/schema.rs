//! The one schema of the robot description: one row per key (name, type, unit, range, doc,
//! and the default, which is [`RobotParams::prototype`]'s value), with the accessors that
//! read and write the key in a [`RobotParams`].
//!
//! Everything else follows from this table: [`check_ranges`] (the first half of
//! [`RobotParams::validate`]), the loading and dumping in the bindings (which only convert
//! a Python value to a [`Value`] of the row's [`Kind`]), the Python `schoenflies.params.SCHEMA`,
//! and `docs/parameters.md` (`python -m schoenflies.params --markdown`, kept equal by a test).
//! [`RENAMED`] lists the keys of earlier versions, so loaders can say what replaced them.

use super::{Mode, RobotParams, VelocityEstimatorKind, N_LIMBS};
use crate::error::{Error, Result};
use crate::platform::{PlatformKind, SubPlatform};

/// The type of a key's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// One number.
    Real,
    /// One number per joint (`[a, b, c, d]`).
    PerJoint,
    /// A 3-vector `[x, y, z]`.
    Vector,
    /// One number per limb (in `[[limb]]` tables).
    LimbReal,
    /// One point `[x, y, z]` per limb.
    LimbPoint,
    /// One of `choices` per limb.
    LimbChoice(&'static [&'static str]),
    /// One of `choices`.
    Choice(&'static [&'static str]),
    /// A working mode: four characters `+`/`-`.
    Mode,
}

impl Kind {
    /// The name of the kind in the Python schema and the docs.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Real => "real",
            Kind::PerJoint => "per_joint",
            Kind::Vector => "vector",
            Kind::LimbReal => "limb_real",
            Kind::LimbPoint => "limb_point",
            Kind::LimbChoice(_) => "limb_choice",
            Kind::Choice(_) => "choice",
            Kind::Mode => "mode",
        }
    }

    /// True for the keys of `[[limb]]` tables.
    pub fn per_limb(self) -> bool {
        matches!(self, Kind::LimbReal | Kind::LimbPoint | Kind::LimbChoice(_))
    }

    /// The allowed strings of a choice.
    pub fn choices(self) -> &'static [&'static str] {
        match self {
            Kind::LimbChoice(c) | Kind::Choice(c) => c,
            _ => &[],
        }
    }
}

/// A value of one key. Choices are indices into their [`Kind`]'s `choices`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    PerJoint([f64; N_LIMBS]),
    Vector([f64; 3]),
    LimbReal([f64; N_LIMBS]),
    LimbPoint([[f64; 3]; N_LIMBS]),
    LimbChoice([usize; N_LIMBS]),
    Choice(usize),
    Mode(Mode),
}

/// The interval every number of a key must lie in (each component for vectors).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    /// `min` itself excluded.
    pub min_open: bool,
}

impl Range {
    const fn closed(min: f64, max: f64) -> Range {
        Range {
            min,
            max,
            min_open: false,
        }
    }
    const fn positive(max: f64) -> Range {
        Range {
            min: 0.0,
            max,
            min_open: true,
        }
    }
    /// Does `x` lie in the range (false for NaN)?
    pub fn contains(&self, x: f64) -> bool {
        (if self.min_open {
            x > self.min
        } else {
            x >= self.min
        }) && x <= self.max
    }
}

const NONE: Range = Range::closed(f64::NEG_INFINITY, f64::INFINITY);
const TURN: f64 = 2.0 * std::f64::consts::PI;
const ANGLE: Range = Range::closed(-TURN, TURN);

/// One key of the robot description.
#[derive(Clone, Copy, Debug)]
pub struct Spec {
    /// Dotted key, `section.leaf` (`limb.*` are the keys of each `[[limb]]` table).
    pub key: &'static str,
    pub kind: Kind,
    /// SI unit, `-` for none.
    pub unit: &'static str,
    /// Range of every number of the key ([`NONE`]-like for choices).
    pub range: Range,
    pub doc: &'static str,
    /// Read the key.
    pub get: fn(&RobotParams) -> Value,
    /// Write the key; false if `Value` is not of the row's kind.
    pub set: fn(&mut RobotParams, Value) -> bool,
}

impl Spec {
    /// Section of the key (`geometry`, `platform`, ..., `limb`).
    pub fn section(&self) -> &'static str {
        self.key.split_once('.').map_or(self.key, |(s, _)| s)
    }
    /// Key within its section.
    pub fn leaf(&self) -> &'static str {
        self.key.split_once('.').map_or(self.key, |(_, l)| l)
    }
    /// The prototype's value (the last column of `docs/parameters.md`): documentation, not a
    /// fallback; every key of a robot file is required.
    pub fn default_value(&self) -> Value {
        (self.get)(&RobotParams::prototype())
    }
}

/// Sections of a robot file, in file order (`limb` is the array of `[[limb]]` tables).
pub const SECTIONS: [&str; 8] = [
    "geometry",
    "platform",
    "inertia",
    "friction",
    "limits",
    "singularity",
    "drive",
    "limb",
];

/// Sections a robot file may leave out, with what stands in for them: `[drive]` came after
/// the other sections, and a file without it gets the ideal drive
/// ([`super::DriveParams::ideal`]: 4 kHz, exact sensing, no delay or noise), the drive every
/// simulation had before. A section that is present must have every key.
pub const OPTIONAL_SECTIONS: [&str; 1] = ["drive"];

/// Fill the optional `section` of `p` with what stands in for it when a file leaves it out
/// ([`OPTIONAL_SECTIONS`]); false for a required section.
pub fn fill_missing_section(p: &mut RobotParams, section: &str) -> bool {
    match section {
        "drive" => {
            p.drive = super::DriveParams::ideal();
            true
        }
        _ => false,
    }
}

/// Keys of earlier versions: `(old key, new key, how to convert)`.
pub const RENAMED: [(&str, &str, &str); 5] = [
    (
        "geometry.h",
        "platform.lead",
        "same value (the screw lead, m/rev); with platform.axis = [0, 0, 1] for the screw",
    ),
    (
        "geometry.z0",
        "platform.offset",
        "same value (the slider's travel at phi = 0, m)",
    ),
    (
        "limb.upper",
        "limb.platform",
        "upper = true -> platform = \"slider\", upper = false -> platform = \"carrier\"",
    ),
    (
        "inertia.upper_mass",
        "inertia.slider_mass",
        "same value (kg): the upper sub-platform is the screw's slider",
    ),
    (
        "inertia.lower_mass",
        "inertia.carrier_mass",
        "same value (kg): the lower sub-platform is the screw's carrier",
    ),
];

const PLATFORM_KINDS: &[&str] = &["translating"];
const ESTIMATORS: &[&str] = &VelocityEstimatorKind::NAMES;
const SUB_PLATFORMS: &[&str] = &["carrier", "slider"];

macro_rules! real {
    ($key:literal, $unit:literal, $range:expr, $doc:literal, $($f:ident).+) => {
        Spec {
            key: $key,
            kind: Kind::Real,
            unit: $unit,
            range: $range,
            doc: $doc,
            get: |p| Value::Real(p.$($f).+),
            set: |p, v| match v {
                Value::Real(x) => {
                    p.$($f).+ = x;
                    true
                }
                _ => false,
            },
        }
    };
}

macro_rules! per_joint {
    ($key:literal, $unit:literal, $range:expr, $doc:literal, $($f:ident).+) => {
        Spec {
            key: $key,
            kind: Kind::PerJoint,
            unit: $unit,
            range: $range,
            doc: $doc,
            get: |p| Value::PerJoint(p.$($f).+),
            set: |p, v| match v {
                Value::PerJoint(x) => {
                    p.$($f).+ = x;
                    true
                }
                _ => false,
            },
        }
    };
}

macro_rules! limb_real {
    ($key:literal, $unit:literal, $range:expr, $doc:literal, $f:ident) => {
        Spec {
            key: $key,
            kind: Kind::LimbReal,
            unit: $unit,
            range: $range,
            doc: $doc,
            get: |p| Value::LimbReal(p.limbs.map(|l| l.$f)),
            set: |p, v| match v {
                Value::LimbReal(x) => {
                    for i in 0..N_LIMBS {
                        p.limbs[i].$f = x[i];
                    }
                    true
                }
                _ => false,
            },
        }
    };
}

/// The robot description, one row per key, in file order.
pub static SCHEMA: &[Spec] = &[
    real!(
        "geometry.b",
        "m",
        Range::positive(5.0),
        "proximal arm length b = |B_i - A_i|",
        geometry.b
    ),
    real!(
        "geometry.l",
        "m",
        Range::positive(5.0),
        "distal link length l = |C_i - B_i|",
        geometry.l
    ),
    real!(
        "geometry.r",
        "m",
        Range::closed(0.0, 2.0),
        "radius of the platform joints C_i about their sub-platform's centre",
        geometry.r
    ),
    Spec {
        key: "geometry.working_mode",
        kind: Kind::Mode,
        unit: "-",
        range: NONE,
        doc: "IK branch per limb, e.g. '-+-+' (docs/kinematics.md)",
        get: |p| Value::Mode(p.mode),
        set: |p, v| match v {
            Value::Mode(m) => {
                p.mode = m;
                true
            }
            _ => false,
        },
    },
    Spec {
        key: "platform.kind",
        kind: Kind::Choice(PLATFORM_KINDS),
        unit: "-",
        range: NONE,
        doc: "platform transmission: 'translating' = two sub-platforms on a prismatic pair \
              along platform.axis, geared to phi (screw: Heli4-type; rack and pinion: I4L-type)",
        get: |p| {
            Value::Choice(
                PlatformKind::ALL
                    .iter()
                    .position(|k| *k == p.platform.kind)
                    .unwrap_or(0),
            )
        },
        set: |p, v| match v {
            Value::Choice(k) if k < PlatformKind::ALL.len() => {
                p.platform.kind = PlatformKind::ALL[k];
                true
            }
            _ => false,
        },
    },
    Spec {
        key: "platform.axis",
        kind: Kind::Vector,
        unit: "-",
        range: Range::closed(-1.0, 1.0),
        doc: "unit axis of the slider's travel in the base frame ([0, 0, 1]: screw; [1, 0, 0]: \
              rack along x)",
        get: |p| Value::Vector(p.platform.axis),
        set: |p, v| match v {
            Value::Vector(a) => {
                p.platform.axis = a;
                true
            }
            _ => false,
        },
    },
    real!(
        "platform.lead",
        "m/rev",
        Range::closed(-1.0, 1.0),
        "slider travel per end-effector turn h, non-zero (screw lead, or 2 pi x pinion radius)",
        platform.lead
    ),
    real!(
        "platform.offset",
        "m",
        Range::closed(-2.0, 2.0),
        "slider travel at phi = 0 (the seed's z0)",
        platform.offset
    ),
    real!(
        "platform.phi_min",
        "rad",
        Range::closed(-1000.0, 0.0),
        "lower limit of phi (end of the transmission's travel)",
        platform.phi_min
    ),
    real!(
        "platform.phi_max",
        "rad",
        Range::closed(0.0, 1000.0),
        "upper limit of phi",
        platform.phi_max
    ),
    real!(
        "inertia.arm_mass",
        "kg",
        Range::closed(0.0, 1000.0),
        "proximal arm mass m_b",
        mass.arm_mass
    ),
    real!(
        "inertia.arm_inertia",
        "kg m^2",
        Range::closed(0.0, 100.0),
        "arm inertia about its actuated axis (rigid)",
        mass.arm_inertia
    ),
    real!(
        "inertia.arm_com",
        "m",
        Range::closed(0.0, 5.0),
        "arm centre of mass: distance from A_i (rigid)",
        mass.arm_com
    ),
    real!(
        "inertia.rotor_inertia",
        "kg m^2",
        Range::closed(0.0, 100.0),
        "actuator inertia reflected to the joint",
        mass.rotor_inertia
    ),
    real!(
        "inertia.distal_mass",
        "kg",
        Range::closed(0.0, 1000.0),
        "one distal parallelogram, both rods (m_l = half)",
        mass.distal_mass
    ),
    real!(
        "inertia.slider_mass",
        "kg",
        Range::positive(1000.0),
        "slider sub-platform mass (the screw's upper sub-platform, m_pu)",
        mass.slider_mass
    ),
    real!(
        "inertia.carrier_mass",
        "kg",
        Range::positive(1000.0),
        "carrier sub-platform mass (the screw's lower sub-platform, m_pl)",
        mass.carrier_mass
    ),
    real!(
        "inertia.ee_mass",
        "kg",
        Range::closed(0.0, 1000.0),
        "end effector: moves with the carrier, turns with phi (rigid)",
        mass.ee_mass
    ),
    real!(
        "inertia.ee_inertia",
        "kg m^2",
        Range::closed(0.0, 100.0),
        "end-effector inertia about z (rigid)",
        mass.ee_inertia
    ),
    real!(
        "inertia.payload",
        "kg",
        Range::closed(0.0, 1000.0),
        "payload carried by the end effector",
        mass.payload
    ),
    real!(
        "inertia.payload_inertia",
        "kg m^2",
        Range::closed(0.0, 100.0),
        "payload inertia about z (rigid)",
        mass.payload_inertia
    ),
    real!(
        "inertia.gravity",
        "m/s^2",
        Range::closed(0.0, 100.0),
        "gravitational acceleration, along -z",
        mass.gravity
    ),
    per_joint!(
        "friction.viscous",
        "N m s/rad",
        Range::closed(0.0, 1000.0),
        "viscous friction per joint (plant)",
        friction.viscous
    ),
    per_joint!(
        "friction.coulomb",
        "N m",
        Range::closed(0.0, 10000.0),
        "Coulomb friction per joint (plant, tanh-smoothed)",
        friction.coulomb
    ),
    real!(
        "friction.velocity_scale",
        "rad/s",
        Range::positive(1000.0),
        "speed scale of the tanh Coulomb law",
        friction.velocity_scale
    ),
    per_joint!(
        "limits.theta_min",
        "rad",
        ANGLE,
        "lower joint limit per joint",
        limits.theta_min
    ),
    per_joint!(
        "limits.theta_max",
        "rad",
        ANGLE,
        "upper joint limit per joint",
        limits.theta_max
    ),
    per_joint!(
        "limits.torque_max",
        "N m",
        Range::positive(1.0e6),
        "actuator peak torque per joint",
        limits.torque_max
    ),
    real!(
        "limits.arm_clearance",
        "m",
        Range::closed(0.0, 1.0),
        "smallest allowed distance between two arm axes",
        limits.arm_clearance
    ),
    real!(
        "singularity.characteristic_length",
        "m",
        Range::positive(10.0),
        "length L that makes phi commensurate with positions",
        singularity.characteristic_length
    ),
    real!(
        "singularity.parallel_threshold",
        "-",
        Range::closed(0.0, 1.0),
        "smallest |det(J_x diag(1,1,1,1/L))| / l^4 allowed",
        singularity.parallel_threshold
    ),
    real!(
        "singularity.serial_threshold",
        "-",
        Range::closed(0.0, 1.0),
        "smallest |J_theta,ii| / (b l) allowed",
        singularity.serial_threshold
    ),
    real!(
        "drive.control_rate",
        "Hz",
        Range::positive(1.0e6),
        "rate of the servo loop (sensor, controller, actuator); typical EtherCAT servo drives \
         close the position loop at 4-8 kHz (ours: 4 kHz, the paper's rate)",
        drive.control_rate
    ),
    real!(
        "drive.encoder_counts",
        "counts/rev",
        Range::closed(0.0, 4_294_967_296.0),
        "encoder resolution at the joint, a whole number: 0 = exact angles, else >= 4 (ours: \
         2^17 = 131072, a 17-bit absolute encoder; typical drives have 17-23 bits)",
        drive.encoder_counts
    ),
    Spec {
        key: "drive.velocity_estimator",
        kind: Kind::Choice(ESTIMATORS),
        unit: "-",
        range: NONE,
        doc: "joint rate seen by the controller: 'exact' (the true rate), 'difference' \
              (backward difference of the measured angles) or 'filtered' (that through a \
              first-order low-pass at drive.velocity_cutoff; ours)",
        get: |p| {
            Value::Choice(
                VelocityEstimatorKind::ALL
                    .iter()
                    .position(|k| *k == p.drive.velocity_estimator)
                    .unwrap_or(0),
            )
        },
        set: |p, v| match v {
            Value::Choice(k) if k < VelocityEstimatorKind::ALL.len() => {
                p.drive.velocity_estimator = VelocityEstimatorKind::ALL[k];
                true
            }
            _ => false,
        },
    },
    real!(
        "drive.velocity_cutoff",
        "Hz",
        Range::positive(1.0e6),
        "cutoff of the filtered estimator's low-pass, below the Nyquist frequency \
         control_rate / 2 (ours: 400 Hz, a tenth of the loop rate)",
        drive.velocity_cutoff
    ),
    real!(
        "drive.sensor_delay",
        "periods",
        Range::closed(0.0, 10000.0),
        "measurement delay in control periods, a whole number (ours: 0, the drive samples \
         the encoder at the start of the period)",
        drive.sensor_delay
    ),
    real!(
        "drive.computation_delay",
        "periods",
        Range::closed(0.0, 10000.0),
        "actuator delay in control periods, a whole number: the torque computed at t_k acts \
         from t_(k+d) (ours: 1, the typical one-cycle compute latency of a fieldbus drive)",
        drive.computation_delay
    ),
    real!(
        "drive.torque_noise",
        "N m",
        Range::closed(0.0, 1.0e6),
        "std of white torque noise per joint, held over the period (ours: 0.05 N m, about \
         0.1 % of the 80 N m peak torque); no torque ripple is modelled",
        drive.torque_noise
    ),
    real!(
        "drive.angle_noise",
        "rad",
        Range::closed(0.0, 1.0),
        "std of white noise on every measured angle, drawn per period (ours: 0; the \
         encoder's quantisation is drive.encoder_counts)",
        drive.angle_noise
    ),
    Spec {
        key: "limb.base",
        kind: Kind::LimbPoint,
        unit: "m",
        range: Range::closed(-10.0, 10.0),
        doc: "centre A_i of the actuated joint",
        get: |p| Value::LimbPoint(p.limbs.map(|l| l.base)),
        set: |p, v| match v {
            Value::LimbPoint(x) => {
                for i in 0..N_LIMBS {
                    p.limbs[i].base = x[i];
                }
                true
            }
            _ => false,
        },
    },
    limb_real!(
        "limb.pan",
        "rad",
        ANGLE,
        "arm frame rotation about z: R_i = Rz(pan) Ry(tilt)",
        pan
    ),
    limb_real!(
        "limb.tilt",
        "rad",
        ANGLE,
        "arm frame rotation about y; actuated axis u_i = R_i e_z",
        tilt
    ),
    limb_real!(
        "limb.attach_angle",
        "rad",
        ANGLE,
        "angle g_i of C_i about its sub-platform's centre",
        attach_angle
    ),
    Spec {
        key: "limb.platform",
        kind: Kind::LimbChoice(SUB_PLATFORMS),
        unit: "-",
        range: NONE,
        doc: "sub-platform the limb ends on: 'carrier' (centre p, carries the end effector) or \
              'slider' (travels by offset + lead phi / 2 pi along platform.axis)",
        get: |p| {
            Value::LimbChoice(p.limbs.map(|l| {
                SubPlatform::ALL
                    .iter()
                    .position(|s| *s == l.platform)
                    .unwrap_or(0)
            }))
        },
        set: |p, v| match v {
            Value::LimbChoice(x) if x.iter().all(|&k| k < SubPlatform::ALL.len()) => {
                for i in 0..N_LIMBS {
                    p.limbs[i].platform = SubPlatform::ALL[x[i]];
                }
                true
            }
            _ => false,
        },
    },
];

/// The row of `key`, if it is one.
pub fn spec(key: &str) -> Option<&'static Spec> {
    SCHEMA.iter().find(|s| s.key == key)
}

/// The replacement of a key of an earlier version: `(new key, how to convert)`.
pub fn renamed(key: &str) -> Option<(&'static str, &'static str)> {
    RENAMED
        .iter()
        .find(|(old, _, _)| *old == key)
        .map(|&(_, new, how)| (new, how))
}

use crate::vocabulary::{close_enough, edit_distance};

/// What is wrong with `key` (`section.leaf`; the keys of `[[limb]]` tables as `limb.leaf`), a
/// key the schema does not know, and what to write instead, as the words that follow the
/// backticked key in a message (`` `inertia.paylod` is not a key of [inertia]; did you mean
/// `inertia.payload`? ``): its replacement if it was renamed ([`RENAMED`]), the SI key for a
/// `*_mm` key, the nearest key of its section when one is close, otherwise the section's keys.
/// Every loader (the Python package, the bindings, the C ABI) words its unknown-key errors
/// with it, once: callers write `` `{key}` {hint} `` and add no list of their own.
pub fn unknown_key_hint(key: &str) -> String {
    if let Some((new, how)) = renamed(key) {
        return format!("was renamed to `{new}`: {how}");
    }
    let (section, leaf) = key.split_once('.').unwrap_or(("", key));
    let rows: Vec<&Spec> = SCHEMA
        .iter()
        .filter(|s| section.is_empty() || s.section() == section)
        .collect();
    let place = match section {
        "" => "any section".to_string(),
        "limb" => "[[limb]]".to_string(),
        s => format!("[{s}]"),
    };
    if rows.is_empty() {
        return format!(
            "is not a key: a robot file has no section [{section}] (its sections: {})",
            SECTIONS.join(", ")
        );
    }
    if let Some(s) = leaf
        .strip_suffix("_mm")
        .and_then(|stem| rows.iter().find(|s| s.leaf() == stem))
    {
        // Without a section (`robot.replace(b_mm=...)`), the leaf of any section.
        return format!(
            "is not a key: robot files are SI, write `{}` in {} (the value in mm / 1000)",
            s.key, s.unit
        );
    }
    let nearest = rows
        .iter()
        .map(|s| {
            // Without a section, a leaf name (`payload`) or a dotted key may be meant.
            let d = edit_distance(s.leaf(), leaf);
            let d = if section.is_empty() {
                d.min(edit_distance(s.key, leaf))
            } else {
                d
            };
            (d, s)
        })
        .min_by_key(|(d, _)| *d);
    match nearest {
        Some((d, s)) if close_enough(leaf, d) => {
            format!("is not a key of {place}; did you mean `{}`?", s.key)
        }
        _ if section.is_empty() => {
            format!("is not a key of {place} (docs/parameters.md lists every key)")
        }
        _ => {
            let leaves: Vec<&str> = rows.iter().map(|s| s.leaf()).collect();
            format!("is not a key of {place} (its keys: {})", leaves.join(", "))
        }
    }
}

/// Every number of `p` finite and within its row's range; the error names the key and limb
/// (the limb for per-joint and per-limb keys).
impl Spec {
    /// Check one number `x` of this key against its range: finite, then within
    /// [`Spec::range`]. The error names `key` (the row's own key, or a caller's option that
    /// takes this key's value, e.g. `plant_payload` for `inertia.payload`) and `limb`.
    pub fn check_value(&self, key: &'static str, limb: Option<usize>, x: f64) -> Result<()> {
        if !x.is_finite() {
            return Err(Error::Parameter {
                key,
                limb,
                value: x,
                reason: "must be a finite number",
            });
        }
        if self.range.contains(x) {
            return Ok(());
        }
        if self.range.min == 0.0 && x <= 0.0 {
            return Err(Error::Parameter {
                key,
                limb,
                value: x,
                reason: if self.range.min_open {
                    "must be positive"
                } else {
                    "must not be negative"
                },
            });
        }
        Err(Error::OutOfRange {
            key,
            limb,
            value: x,
            min: self.range.min,
            max: self.range.max,
            min_open: self.range.min_open,
            unit: self.unit,
        })
    }
}

/// Every number of `p` against its row (finite, within the range); the error names the key.
pub fn check_ranges(p: &RobotParams) -> Result<()> {
    check_rows(p, SCHEMA.iter())
}

/// The numbers of one section of `p` (e.g. `"drive"`) against their rows.
pub fn check_section_ranges(p: &RobotParams, section: &str) -> Result<()> {
    check_rows(p, SCHEMA.iter().filter(|s| s.section() == section))
}

fn check_rows<'a>(p: &RobotParams, rows: impl Iterator<Item = &'a Spec>) -> Result<()> {
    for s in rows {
        let check = |limb: Option<usize>, x: f64| s.check_value(s.key, limb, x);
        match (s.get)(p) {
            Value::Real(x) => check(None, x)?,
            Value::PerJoint(x) | Value::LimbReal(x) => {
                for (i, &v) in x.iter().enumerate() {
                    check(Some(i), v)?;
                }
            }
            Value::Vector(x) => {
                for &v in &x {
                    check(None, v)?;
                }
            }
            Value::LimbPoint(x) => {
                for (i, pt) in x.iter().enumerate() {
                    for &v in pt {
                        check(Some(i), v)?;
                    }
                }
            }
            Value::LimbChoice(_) | Value::Choice(_) | Value::Mode(_) => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_round_trips_through_its_accessors() {
        let proto = RobotParams::prototype();
        let other = RobotParams::i4l();
        let mut p = proto;
        for s in SCHEMA {
            assert!((s.set)(&mut p, (s.get)(&other)), "{}", s.key);
            assert_eq!((s.get)(&p), (s.get)(&other), "{}", s.key);
        }
        assert_eq!(p, other, "the schema covers every field");
        for s in SCHEMA {
            assert!(!(s.set)(&mut p, Value::Choice(99)), "{}", s.key);
        }
    }

    /// A robot whose every number and choice differs from the prototype's, written as full
    /// struct literals (no `..`): a field added to `RobotParams` must be added here, and if the
    /// schema has no row for it, setting every row leaves the prototype's value and the test
    /// fails.
    fn all_different() -> RobotParams {
        use crate::params::{
            DriveParams, FrictionParams, Geometry, LimbParams, Limits, MassParams, PlatformParams,
            SingularityParams,
        };
        let limb = |i: f64, platform| LimbParams {
            base: [0.1 + i, 0.2 + i, 0.3 + i],
            pan: 0.4 + i,
            tilt: 0.5 + i,
            attach_angle: 0.6 + i,
            platform,
        };
        RobotParams {
            limbs: [
                limb(0.01, SubPlatform::Carrier),
                limb(0.02, SubPlatform::Slider),
                limb(0.03, SubPlatform::Carrier),
                limb(0.04, SubPlatform::Slider),
            ],
            geometry: Geometry {
                b: 0.31,
                l: 0.61,
                r: 0.11,
            },
            platform: PlatformParams {
                // The only kind: it cannot differ (a second kind must be added here).
                kind: PlatformKind::Translating,
                axis: [0.6, 0.0, 0.8],
                lead: 0.051,
                offset: 0.01,
                phi_min: -3.0,
                phi_max: 3.0,
            },
            mode: "+-+-".parse().unwrap(),
            mass: MassParams {
                arm_mass: 0.161,
                arm_inertia: 0.0036,
                arm_com: 0.121,
                rotor_inertia: 1.1e-4,
                distal_mass: 0.127,
                slider_mass: 0.101,
                carrier_mass: 0.102,
                ee_mass: 0.051,
                ee_inertia: 4.1e-5,
                payload: 1.01,
                payload_inertia: 4.3e-4,
                gravity: 9.8,
            },
            friction: FrictionParams {
                viscous: [0.021, 0.022, 0.023, 0.024],
                coulomb: [0.21, 0.22, 0.23, 0.24],
                velocity_scale: 0.051,
            },
            limits: Limits {
                theta_min: [-3.0, -3.01, -3.02, -3.03],
                theta_max: [3.0, 3.01, 3.02, 3.03],
                torque_max: [81.0, 82.0, 83.0, 84.0],
                arm_clearance: 0.021,
            },
            singularity: SingularityParams {
                characteristic_length: 0.11,
                parallel_threshold: 1.1e-6,
                serial_threshold: 1.2e-6,
            },
            drive: DriveParams {
                control_rate: 8000.0,
                encoder_counts: 1048576.0,
                velocity_estimator: VelocityEstimatorKind::Difference,
                velocity_cutoff: 300.0,
                sensor_delay: 2.0,
                computation_delay: 3.0,
                torque_noise: 0.07,
                angle_noise: 1.0e-6,
            },
        }
    }

    #[test]
    fn the_schema_covers_every_field() {
        let other = all_different();
        let proto = RobotParams::prototype();
        let mut p = proto;
        for s in SCHEMA {
            // platform.kind has one choice today: it cannot differ.
            if s.key != "platform.kind" {
                assert_ne!((s.get)(&other), (s.get)(&proto), "{}: not different", s.key);
            }
            assert!((s.set)(&mut p, (s.get)(&other)), "{}", s.key);
        }
        assert_eq!(p, other, "a field of RobotParams has no row in SCHEMA");
    }

    #[test]
    fn unknown_keys_get_what_to_write_instead() {
        let h = unknown_key_hint("geometry.h");
        assert!(h.contains("renamed to `platform.lead`"), "{h}");
        let h = unknown_key_hint("geometry.l_mm");
        assert_eq!(
            h,
            "is not a key: robot files are SI, write `geometry.l` in m (the value in mm / 1000)"
        );
        let h = unknown_key_hint("b_mm");
        assert!(h.contains("write `geometry.b` in m"), "{h}");
        let h = unknown_key_hint("inertia.paylod");
        assert_eq!(
            h,
            "is not a key of [inertia]; did you mean `inertia.payload`?"
        );
        let h = unknown_key_hint("limb.attach_angel");
        assert_eq!(
            h,
            "is not a key of [[limb]]; did you mean `limb.attach_angle`?"
        );
        // Nothing close: the section's keys, all of them, once.
        let h = unknown_key_hint("geometry.link_lenght");
        assert_eq!(
            h,
            "is not a key of [geometry] (its keys: b, l, r, working_mode)"
        );
        let h = unknown_key_hint("inertia.colour");
        let keys: Vec<&str> = SCHEMA
            .iter()
            .filter(|s| s.section() == "inertia")
            .map(|s| s.leaf())
            .collect();
        assert_eq!(
            h,
            format!("is not a key of [inertia] (its keys: {})", keys.join(", "))
        );
        let h = unknown_key_hint("paylod");
        assert_eq!(
            h,
            "is not a key of any section; did you mean `inertia.payload`?"
        );
        let h = unknown_key_hint("colour");
        assert!(h.contains("(docs/parameters.md lists every key)"), "{h}");
        let h = unknown_key_hint("geometri.b");
        assert!(
            h.contains("no section [geometri] (its sections: geometry, "),
            "{h}"
        );
        // Said once: the hint never repeats what the key's own words say ("unknown ... not known").
        for k in [
            "geometry.link_lenght",
            "inertia.paylod",
            "colour",
            "geometry.l_mm",
        ] {
            let h = unknown_key_hint(k);
            assert!(!h.contains("known key") && !h.contains("unknown"), "{h}");
        }
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn keys_are_unique_and_in_known_sections() {
        for (k, s) in SCHEMA.iter().enumerate() {
            assert!(SECTIONS.contains(&s.section()), "{}", s.key);
            assert!(SCHEMA[k + 1..].iter().all(|t| t.key != s.key), "{}", s.key);
            assert_eq!(s.kind.per_limb(), s.section() == "limb", "{}", s.key);
        }
        for (old, new, _) in RENAMED {
            assert!(spec(old).is_none() && spec(new).is_some(), "{old} -> {new}");
        }
    }
}
