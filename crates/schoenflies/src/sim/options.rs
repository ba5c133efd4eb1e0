//! The options of one simulation run (`schoenflies.simulate`'s native options, one run of
//! `simulate_batch`, the stability analysis' run), owned here: [`OPTIONS`] is the one table of
//! keys (name, kind, unit, default, range, one line of doc); [`RunOptions`] is built from
//! key-value pairs ([`RunOptions::set`] with a [`Value`]), checks every value against its row
//! when it is set and the rules between options once ([`RunOptions::check`]), and builds what
//! a run needs: the [`SimConfig`] ([`RunOptions::config`]) and the built-in plant
//! ([`RunOptions::plant`], a [`TaskSpacePlant`]).
//!
//! The PyO3 crate converts each Python value into a [`Value`] by the row's [`Kind`] and calls
//! [`RunOptions::set`]; it keeps only what is a Python object (a plant or controller written in
//! Python, the plant's `Model`). The C ABI's plant spec maps its keys onto these names
//! (`model` -> `plant`, `friction` -> `plant_friction`, `substeps`). A run's options are not
//! the robot's drive: `sim::drive` turns a robot file's `[drive]` into the sensor and actuator;
//! the Python package resolves a run's drive and passes the result here, key by key.
//!
//! Rules between options ([`RunOptions::check`]): `period` and `steps` are required; the
//! `"filtered"` velocity estimator needs `velocity_cutoff` and the other estimators refuse one;
//! `plant_lambda` is a term of the `"params"` friction only. The rules that need the period or
//! the reference (the cutoff below Nyquist, continuous time without delays or noise, `steps`
//! within the reference) are [`SimConfig::validate`]'s, checked when the run starts.
//!
//! The names of the option enums are mapped here once, by `FromStr` and `name()`:
//! [`MassModelKind`] (`plant`), [`FrictionSource`] (`plant_friction`) and
//! [`VelocityEstimatorKind`] (`velocity_estimator`, the robot file's names too).

use nalgebra::Vector4;

use super::plant::MAX_SUBSTEPS;
use super::sensor::MAX_DELAY;
use super::{ActuatorConfig, SensorConfig, SimConfig, TaskSpacePlant, VelocityEstimator};
use crate::control::check_same_geometry;
use crate::dynamics::{Friction, MassModelKind, PayloadSchedule, ScheduledMass};
use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::params::{VelocityEstimatorKind, N_LIMBS};

/// The friction of the built-in plant (`plant_friction`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrictionSource {
    /// The plant robot's `[friction]` (viscous and Coulomb) plus `plant_lambda`'s term.
    Params,
    /// No friction.
    None,
}

crate::named_enum!(FrictionSource, "plant_friction", "expected \"params\" or \"none\"", {
    Params => "params",
    None => "none",
});

/// The value of one option as a caller gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value<'a> {
    /// `true` / `false`.
    Bool(bool),
    /// A whole number (wide enough for every `u64` and every negative `i64`).
    Int(i128),
    /// A real number (an [`Value::Int`] is accepted where a real is expected).
    Real(f64),
    /// A name.
    Text(&'a str),
    /// Real numbers, one per joint or per pose coordinate.
    Reals(&'a [f64]),
    /// A payload schedule (checked when it was built).
    Schedule(&'a PayloadSchedule),
}

/// What an option's value is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// [`Value::Bool`].
    Bool,
    /// [`Value::Int`].
    Int,
    /// [`Value::Real`] (or [`Value::Int`]).
    Real,
    /// [`Value::Text`], one of [`Range::Names`].
    Text,
    /// [`Value::Reals`] of 4 values.
    Reals4,
    /// [`Value::Schedule`].
    Schedule,
}

/// The values an option accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any value of the kind (finite, for numbers).
    Any,
    /// Whole numbers `min..=max`; `reason` is the message of a value outside.
    Int {
        min: i128,
        max: i128,
        reason: &'static str,
    },
    /// Real numbers in `[min, max]` (`(min, max]` when `min_open`); for 4 values, each.
    Real { min: f64, max: f64, min_open: bool },
    /// One of these names.
    Names(&'static [&'static str]),
}

impl Range {
    /// The range as the docs print it.
    pub fn describe(&self) -> String {
        let num = |x: f64| crate::error::Num(x).to_string();
        match self {
            Range::Any => "any".into(),
            Range::Int { min, max, .. } if *max == U64_MAX => format!(">= {min}"),
            Range::Int { min, max, .. } => format!("{min} to {max}"),
            Range::Real { min, max, min_open } => match (min_open, max.is_infinite()) {
                (true, true) => format!("> {}", num(*min)),
                (false, true) => format!(">= {}", num(*min)),
                (true, false) => format!("({}, {}]", num(*min), num(*max)),
                (false, false) => format!("[{}, {}]", num(*min), num(*max)),
            },
            Range::Names(names) => names
                .iter()
                .map(|n| format!("\"{n}\""))
                .collect::<Vec<_>>()
                .join(" | "),
        }
    }
}

/// One row of [`OPTIONS`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OptionSpec {
    /// The key (`_core.simulate`'s keyword, a batch run's dict key).
    pub name: &'static str,
    /// What the value is.
    pub kind: Kind,
    /// SI unit (`"-"` for none).
    pub unit: &'static str,
    /// The default; `None`: required (`period`, `steps`) or unset (the doc says what unset
    /// means).
    pub default: Option<Value<'static>>,
    /// The values accepted.
    pub range: Range,
    /// One line of documentation.
    pub doc: &'static str,
}

const fn row(
    name: &'static str,
    kind: Kind,
    unit: &'static str,
    default: Option<Value<'static>>,
    range: Range,
    doc: &'static str,
) -> OptionSpec {
    OptionSpec {
        name,
        kind,
        unit,
        default,
        range,
        doc,
    }
}

const POSITIVE: Range = Range::Real {
    min: 0.0,
    max: f64::INFINITY,
    min_open: true,
};
const NON_NEGATIVE: Range = Range::Real {
    min: 0.0,
    max: f64::INFINITY,
    min_open: false,
};
const U64_MAX: i128 = u64::MAX as i128;
const DELAY: Range = Range::Int {
    min: 0,
    max: MAX_DELAY as i128,
    reason: "must be a whole number of samples, 0 to 10000",
};

/// Every option of a run: the one table (the Python package's `_core.run_options()` and the
/// docs show it; `simulate` passes exactly these keys, a test checks it).
#[rustfmt::skip]
pub const OPTIONS: [OptionSpec; 19] = [
    row("period", Kind::Real, "s", None, POSITIVE,
        "control (sampled mode) and logging period T; required"),
    row("steps", Kind::Int, "-", None,
        Range::Int { min: 1, max: U64_MAX, reason: "must be a whole number >= 1" },
        "number of periods (the log has steps + 1 samples); required"),
    row("substeps", Kind::Int, "-", Some(Value::Int(1)),
        Range::Int { min: 1, max: MAX_SUBSTEPS as i128,
                     reason: "must be a whole number of RK4 steps per period, 1 to 1000" },
        "RK4 steps of the built-in plant per period"),
    row("continuous", Kind::Bool, "-", Some(Value::Bool(false)), Range::Any,
        "evaluate the controller at every integrator stage instead of holding it over a period"),
    row("plant", Kind::Text, "-", Some(Value::Text("rigid")), Range::Names(&MassModelKind::NAMES),
        "mass model of the built-in plant"),
    row("plant_friction", Kind::Text, "-", Some(Value::Text("params")),
        Range::Names(&FrictionSource::NAMES),
        "friction of the built-in plant: the plant robot's [friction], or none"),
    row("plant_payload", Kind::Schedule, "kg", None, Range::Any,
        "the built-in plant's payload over the cycle (picked, released, repeated); unset: the \
         plant robot's inertia.payload, constant"),
    row("plant_lambda", Kind::Real, "N m", Some(Value::Real(0.0)), Range::Any,
        "the paper's term lambda (sin theta - sin theta_dot) of the plant, >= 0 (checked with the \
         plant's friction, key plant_friction); \"params\" only"),
    row("encoder_counts", Kind::Int, "counts/rev", None,
        Range::Int { min: 4, max: U64_MAX,
                     reason: "must be a whole number >= 4 counts/rev (unset: exact angles)" },
        "encoder resolution: measured angles rounded to 2 pi / counts; unset: exact angles"),
    row("velocity_estimator", Kind::Text, "-", Some(Value::Text("exact")),
        Range::Names(&VelocityEstimatorKind::NAMES),
        "theta_dot for the controller: the true rate, the backward difference, or it low-passed"),
    row("velocity_cutoff", Kind::Real, "Hz", None, POSITIVE,
        "cutoff of the \"filtered\" estimator (below Nyquist, 1 / (2 T)); \"filtered\" only"),
    row("sensor_delay", Kind::Int, "samples", Some(Value::Int(0)), DELAY,
        "measurement delay (sampled mode only)"),
    row("angle_noise", Kind::Real, "rad", Some(Value::Real(0.0)), NON_NEGATIVE,
        "standard deviation of the white angle noise (sampled mode only)"),
    row("torque_limits", Kind::Reals4, "N m", None, POSITIVE,
        "per-joint torque limit (inf: none); unset: the controller's limits"),
    row("delay", Kind::Int, "samples", Some(Value::Int(0)), DELAY,
        "computation delay of the actuator (sampled mode only)"),
    row("torque_noise", Kind::Real, "N m", Some(Value::Real(0.0)), NON_NEGATIVE,
        "standard deviation of the white torque noise, held over a period"),
    row("seed", Kind::Int, "-", Some(Value::Int(0)),
        Range::Int { min: 0, max: U64_MAX, reason: "must be a whole number, 0 to 2^64 - 1" },
        "seed of the noises (sensor and actuator draw from separate streams)"),
    row("max_error", Kind::Real, "rad", Some(Value::Real(0.5)), POSITIVE,
        "divergence limit on the largest joint error"),
    row("initial_offset", Kind::Reals4, "m, m, m, rad", Some(Value::Reals(&[0.0; 4])), Range::Any,
        "offset of the initial pose from the reference's (the initial velocity is the reference's)"),
];

/// The row of `key`, if it is an option.
pub fn spec(key: &str) -> Option<&'static OptionSpec> {
    OPTIONS.iter().find(|s| s.name == key)
}

/// What to write instead of `key`, an option [`OPTIONS`] does not have: the nearest key (by
/// edit distance), if one is close. Every binding words its unknown-key errors with it (the
/// key itself is the caller's text, which an [`Error`] cannot hold).
pub fn unknown_key_hint(key: &str) -> String {
    match crate::vocabulary::nearest(key, OPTIONS.iter().map(|s| s.name)) {
        Some(name) => format!("is not a run option; did you mean `{name}`?"),
        _ => format!(
            "is not a run option (the options: {})",
            OPTIONS.map(|s| s.name).join(", ")
        ),
    }
}

/// The options of one run (see the module docs). Build with [`RunOptions::new`] (every
/// default of [`OPTIONS`]) and [`RunOptions::set`]; fields are read-only outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    period: Option<f64>,
    steps: Option<usize>,
    substeps: usize,
    continuous: bool,
    plant: MassModelKind,
    plant_friction: FrictionSource,
    plant_lambda: f64,
    plant_payload: Option<PayloadSchedule>,
    encoder_counts: Option<u64>,
    velocity_estimator: VelocityEstimatorKind,
    velocity_cutoff: Option<f64>,
    sensor_delay: usize,
    angle_noise: f64,
    torque_limits: Option<[f64; N_LIMBS]>,
    delay: usize,
    torque_noise: f64,
    seed: u64,
    max_error: f64,
    initial_offset: Vector4<f64>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions::new()
    }
}

fn invalid(key: &'static str, reason: &'static str) -> Error {
    Error::Invalid {
        key,
        limb: None,
        reason,
    }
}

/// `e` (a name's `FromStr` error) with the key of the option.
fn rekey(e: Error, key: &'static str) -> Error {
    match e {
        Error::Invalid { limb, reason, .. } => Error::Invalid { key, limb, reason },
        other => other,
    }
}

impl RunOptions {
    /// Every option at its default of [`OPTIONS`]; `period` and `steps` unset.
    pub fn new() -> RunOptions {
        let mut o = RunOptions {
            period: None,
            steps: None,
            substeps: 0,
            continuous: false,
            plant: MassModelKind::Rigid,
            plant_friction: FrictionSource::Params,
            plant_lambda: 0.0,
            plant_payload: None,
            encoder_counts: None,
            velocity_estimator: VelocityEstimatorKind::Exact,
            velocity_cutoff: None,
            sensor_delay: 0,
            angle_noise: 0.0,
            torque_limits: None,
            delay: 0,
            torque_noise: 0.0,
            seed: 0,
            max_error: 0.0,
            initial_offset: Vector4::zeros(),
        };
        for s in &OPTIONS {
            if let Some(v) = s.default {
                o.set(s.name, v)
                    .expect("the table's defaults are in range (tested)");
            }
        }
        o
    }

    /// Set option `key` to `value`, checked against its row of [`OPTIONS`]: the kind
    /// (`Error::Invalid`), the range (`Error::OutOfRange`, with the joint for a torque limit;
    /// `Error::NonFinite` for a non-finite number), the names (`Error::Invalid`), 4 values
    /// (`Error::Shape`). Every error names the key; an unknown key is `Error::Invalid` with key
    /// `run_option` (word its message with [`unknown_key_hint`]).
    pub fn set(&mut self, key: &str, value: Value<'_>) -> Result<()> {
        let s = spec(key).ok_or(invalid(
            "run_option",
            "is not a known run option (sim::options::OPTIONS lists them)",
        ))?;
        let k = s.name;
        let wrong = || {
            invalid(
                k,
                match s.kind {
                    Kind::Bool => "expected true or false",
                    Kind::Int => "expected a whole number",
                    Kind::Real => "expected a real number",
                    Kind::Text => "expected a name",
                    Kind::Reals4 => "expected 4 real numbers",
                    Kind::Schedule => "expected a payload schedule",
                },
            )
        };
        // `component` of 4 values; `limb` for a per-joint limit (which may be infinite).
        let real = |x: f64, component: usize, limb: Option<usize>| -> Result<f64> {
            let unlimited = limb.is_some() && x == f64::INFINITY;
            if !(x.is_finite() || unlimited) {
                return Err(Error::NonFinite {
                    what: k,
                    component,
                    value: x,
                    sample: Default::default(),
                });
            }
            if let Range::Real { min, max, min_open } = s.range {
                if x < min || (min_open && x == min) || x > max {
                    return Err(Error::OutOfRange {
                        key: k,
                        limb,
                        value: x,
                        min,
                        max,
                        min_open,
                        unit: s.unit,
                    });
                }
            }
            Ok(x)
        };
        match (s.kind, value) {
            (Kind::Bool, Value::Bool(b)) => self.continuous = b,
            (Kind::Int, Value::Int(n)) => {
                if let Range::Int { min, max, reason } = s.range {
                    if n < min || n > max {
                        return Err(Error::Parameter {
                            key: k,
                            limb: None,
                            value: n as f64,
                            reason,
                        });
                    }
                }
                match k {
                    "steps" => self.steps = Some(n as usize),
                    "substeps" => self.substeps = n as usize,
                    "encoder_counts" => self.encoder_counts = Some(n as u64),
                    "sensor_delay" => self.sensor_delay = n as usize,
                    "delay" => self.delay = n as usize,
                    "seed" => self.seed = n as u64,
                    _ => unreachable!("every whole-number row is stored"),
                }
            }
            (Kind::Real, Value::Real(_) | Value::Int(_)) => {
                let x = match value {
                    Value::Int(n) => n as f64,
                    Value::Real(x) => x,
                    _ => unreachable!(),
                };
                // plant_lambda's range is the plant's friction check (TaskSpacePlant::new).
                let x = if k == "plant_lambda" {
                    x
                } else {
                    real(x, 0, None)?
                };
                match k {
                    "period" => self.period = Some(x),
                    "plant_lambda" => self.plant_lambda = x,
                    "velocity_cutoff" => self.velocity_cutoff = Some(x),
                    "angle_noise" => self.angle_noise = x,
                    "torque_noise" => self.torque_noise = x,
                    "max_error" => self.max_error = x,
                    _ => unreachable!("every real row is stored"),
                }
            }
            (Kind::Text, Value::Text(t)) => match k {
                "plant" => self.plant = t.parse().map_err(|e| rekey(e, k))?,
                "plant_friction" => self.plant_friction = t.parse()?,
                "velocity_estimator" => {
                    self.velocity_estimator = t.parse().map_err(|e| rekey(e, k))?
                }
                _ => unreachable!("every named row is stored"),
            },
            (Kind::Reals4, Value::Reals(v)) => {
                if v.len() != N_LIMBS {
                    return Err(Error::Shape {
                        what: k,
                        expected: N_LIMBS,
                        got: v.len(),
                    });
                }
                let mut out = [0.0; N_LIMBS];
                for (i, &x) in v.iter().enumerate() {
                    out[i] = real(x, i, (k == "torque_limits").then_some(i))?;
                }
                match k {
                    "torque_limits" => self.torque_limits = Some(out),
                    "initial_offset" => self.initial_offset = Vector4::from(out),
                    _ => unreachable!("every 4-value row is stored"),
                }
            }
            (Kind::Schedule, Value::Schedule(sch)) => self.plant_payload = Some(*sch),
            _ => return Err(wrong()),
        }
        Ok(())
    }

    /// The rules between options (see the module docs); `Error::Invalid` or
    /// `Error::Parameter` naming the key that breaks one.
    pub fn check(&self) -> Result<()> {
        if self.period.is_none() {
            return Err(invalid(
                "period",
                "the control period is missing (a run needs one, in s)",
            ));
        }
        if self.steps.is_none() {
            return Err(invalid(
                "steps",
                "the number of steps is missing (a run needs one)",
            ));
        }
        match (self.velocity_estimator, self.velocity_cutoff) {
            (VelocityEstimatorKind::Filtered, None) => {
                return Err(invalid(
                    "velocity_cutoff",
                    "velocity_estimator = \"filtered\" needs velocity_cutoff [Hz]",
                ))
            }
            (VelocityEstimatorKind::Exact | VelocityEstimatorKind::Difference, Some(c)) => {
                return Err(Error::Parameter {
                    key: "velocity_cutoff",
                    limb: None,
                    value: c,
                    reason: "velocity_cutoff only applies to velocity_estimator = \"filtered\"",
                })
            }
            _ => {}
        }
        self.check_plant()
    }

    /// The rules between the built-in plant's options (part of [`RunOptions::check`]).
    fn check_plant(&self) -> Result<()> {
        if self.plant_friction == FrictionSource::None && self.plant_lambda != 0.0 {
            return Err(Error::Parameter {
                key: "plant_lambda",
                limb: None,
                value: self.plant_lambda,
                reason: "plant_lambda is a term of the plant's friction: plant_friction = \
                         \"none\" has none",
            });
        }
        Ok(())
    }

    /// `Error::Invalid` naming the first option of the built-in plant (`plant_friction`,
    /// `plant_lambda`, `substeps`) that is not at its default: a run on another plant (one
    /// written in Python) must not be given them, as that plant carries its own.
    pub fn check_external_plant(&self) -> Result<()> {
        let d = RunOptions::new();
        for (key, given) in [
            ("plant_friction", self.plant_friction != d.plant_friction),
            ("plant_lambda", self.plant_lambda != d.plant_lambda),
            ("plant_payload", self.plant_payload.is_some()),
            ("substeps", self.substeps != d.substeps),
        ] {
            if given {
                return Err(invalid(
                    key,
                    "belongs to a built-in plant; a plant object carries its own",
                ));
            }
        }
        Ok(())
    }

    /// The number of periods (`None` until set).
    pub fn steps(&self) -> Option<usize> {
        self.steps
    }

    /// Whether the controller runs in continuous time.
    pub fn continuous(&self) -> bool {
        self.continuous
    }

    /// The run's configuration ([`RunOptions::check`] first); `torque_max` [N m] are the limits
    /// when `torque_limits` is unset (the controller's). The monitor is called every 256
    /// periods ([`SimConfig::new`]'s). The rules that need the reference are
    /// [`SimConfig::validate`]'s, when the run starts.
    pub fn config(&self, torque_max: [f64; N_LIMBS]) -> Result<SimConfig> {
        self.check()?;
        let (Some(period), Some(steps)) = (self.period, self.steps) else {
            unreachable!("check() refuses a run without them")
        };
        let velocity = match (self.velocity_estimator, self.velocity_cutoff) {
            (VelocityEstimatorKind::Exact, _) => VelocityEstimator::Exact,
            (VelocityEstimatorKind::Difference, _) => VelocityEstimator::Difference,
            (VelocityEstimatorKind::Filtered, c) => VelocityEstimator::Filtered {
                cutoff: c.unwrap_or(f64::NAN),
            },
        };
        let mut cfg = SimConfig::new(period, steps);
        cfg.continuous = self.continuous;
        cfg.sensor = SensorConfig {
            encoder_counts: self.encoder_counts,
            velocity,
            delay: self.sensor_delay,
            angle_noise: self.angle_noise,
        };
        cfg.actuator = ActuatorConfig {
            torque_max: self.torque_limits.unwrap_or(torque_max),
            delay: self.delay,
            torque_noise: self.torque_noise,
        };
        cfg.seed = self.seed;
        cfg.max_error = self.max_error;
        cfg.initial_offset = self.initial_offset;
        Ok(cfg)
    }

    /// The built-in plant of the run on `model` (the run's kinematics): the mass model `plant`
    /// of `plant_model`'s robot (masses, payload, friction; `None`: `model`'s), which must have
    /// `model`'s geometry (`Error::Invalid` key `plant_model`), its friction `plant_friction`
    /// with `plant_lambda`, `substeps` RK4 steps per period; with `plant_payload`, the payload
    /// follows that schedule (`dynamics::payload`: that robot's model per breakpoint).
    pub fn plant(&self, model: &Model, plant_model: Option<&Model>) -> Result<TaskSpacePlant> {
        self.check_plant()?;
        let loaded = match plant_model {
            Some(pm) => {
                check_same_geometry(model, pm).map_err(|_| {
                    invalid(
                        "plant_model",
                        "plant_model has another geometry than the run's model (limbs, \
                         geometry, platform or working mode differ); only masses and friction \
                         may differ",
                    )
                })?;
                pm
            }
            None => model,
        };
        let friction = match self.plant_friction {
            FrictionSource::Params => {
                Friction::from_params(&loaded.params.friction, self.plant_lambda)
            }
            FrictionSource::None => Friction::none(),
        };
        let plant = TaskSpacePlant::new(model, self.plant.build(loaded), friction, self.substeps)?;
        match &self.plant_payload {
            None => Ok(plant),
            Some(s) => plant.with_schedule(ScheduledMass::of_robot(loaded, self.plant, *s)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::sim::CartesianReference;

    fn model() -> Model {
        Model::new(RobotParams::prototype()).unwrap()
    }

    fn key_of(e: &Error) -> &'static str {
        match e {
            Error::Parameter { key, .. }
            | Error::Invalid { key, .. }
            | Error::OutOfRange { key, .. } => key,
            Error::NonFinite { what, .. } | Error::Shape { what, .. } => what,
            other => panic!("not an option error: {other}"),
        }
    }

    #[test]
    fn every_default_is_the_documented_one() {
        let o = RunOptions::new();
        assert_eq!((o.period, o.steps), (None, None));
        assert_eq!(o.substeps, 1);
        assert!(!o.continuous);
        assert_eq!(o.plant, MassModelKind::Rigid);
        assert_eq!(o.plant_friction, FrictionSource::Params);
        assert_eq!(o.plant_lambda, 0.0);
        assert_eq!(o.encoder_counts, None);
        assert_eq!(o.velocity_estimator, VelocityEstimatorKind::Exact);
        assert_eq!(o.velocity_cutoff, None);
        assert_eq!((o.sensor_delay, o.angle_noise), (0, 0.0));
        assert_eq!(o.torque_limits, None);
        assert_eq!((o.delay, o.torque_noise, o.seed), (0, 0.0, 0));
        assert_eq!(o.max_error, 0.5);
        assert_eq!(o.initial_offset, Vector4::zeros());
        // The defaults are SimConfig::new's (an ideal run).
        let mut o = o;
        o.set("period", Value::Real(1e-3)).unwrap();
        o.set("steps", Value::Int(10)).unwrap();
        assert_eq!(
            o.config([f64::INFINITY; N_LIMBS]).unwrap(),
            SimConfig::new(1e-3, 10)
        );
        // Every row's default is accepted by its own check, and the table has no key twice.
        for s in &OPTIONS {
            if let Some(v) = s.default {
                RunOptions::new().set(s.name, v).unwrap();
            }
            assert_eq!(OPTIONS.iter().filter(|t| t.name == s.name).count(), 1);
            assert!(!s.doc.is_empty() && !s.unit.is_empty(), "{}", s.name);
        }
    }

    #[test]
    fn a_bad_value_of_every_key_is_refused_by_name() {
        // One value out of range (or of the wrong name or size) and one of the wrong kind per
        // key; plant_lambda's range is the plant's check (below).
        let too_many = [1.0; 5];
        let bad: [(&str, Value<'_>); 19] = [
            ("period", Value::Real(0.0)),
            ("steps", Value::Int(0)),
            ("substeps", Value::Int(MAX_SUBSTEPS as i128 + 1)),
            ("continuous", Value::Int(1)),
            ("plant", Value::Text("mujoco")),
            ("plant_friction", Value::Text("plant")),
            ("plant_payload", Value::Real(1.0)),
            ("plant_lambda", Value::Text("0.5")),
            ("encoder_counts", Value::Int(3)),
            ("velocity_estimator", Value::Text("kalman")),
            ("velocity_cutoff", Value::Real(-1.0)),
            ("sensor_delay", Value::Int(MAX_DELAY as i128 + 1)),
            ("angle_noise", Value::Real(f64::NAN)),
            ("torque_limits", Value::Reals(&[1.0, 0.0, 1.0, 1.0])),
            ("delay", Value::Int(-1)),
            ("torque_noise", Value::Real(-0.1)),
            ("seed", Value::Int(u64::MAX as i128 + 1)),
            ("max_error", Value::Real(0.0)),
            ("initial_offset", Value::Reals(&too_many)),
        ];
        assert_eq!(bad.map(|b| b.0), OPTIONS.map(|s| s.name));
        for (key, v) in bad {
            let e = RunOptions::new().set(key, v).unwrap_err();
            assert_eq!(key_of(&e), key, "{e}");
            assert!(e.to_string().contains(key), "{e}");
            let kind = match spec(key).unwrap().kind {
                Kind::Text => Value::Real(1.0),
                _ => Value::Text("x"),
            };
            let e = RunOptions::new().set(key, kind).unwrap_err();
            assert!(
                matches!(e, Error::Invalid { key: k, .. } if k == key),
                "{e}"
            );
        }
        let e = RunOptions::new()
            .set("torque_limits", Value::Reals(&[1.0, 0.0, 1.0, 1.0]))
            .unwrap_err();
        assert_eq!(e.limb(), Some(1), "{e}");
        RunOptions::new()
            .set("torque_limits", Value::Reals(&[f64::INFINITY; 4]))
            .unwrap();
        // A lambda out of range: the plant's friction check, by name.
        let mut o = RunOptions::new();
        o.set("plant_lambda", Value::Real(-1.0)).unwrap();
        let e = o.plant(&model(), None).unwrap_err();
        assert_eq!(key_of(&e), "plant_friction", "{e}");
    }

    #[test]
    fn an_unknown_key_gets_the_nearest() {
        let e = RunOptions::new().set("torque_limit", Value::Real(1.0));
        assert!(matches!(
            e,
            Err(Error::Invalid {
                key: "run_option",
                ..
            })
        ));
        assert!(unknown_key_hint("torque_limit").contains("did you mean `torque_limits`?"));
        assert!(unknown_key_hint("sead").contains("`seed`"));
        let far = unknown_key_hint("reference");
        assert!(
            far.contains("not a run option") && far.contains("initial_offset"),
            "{far}"
        );
    }

    /// The table's ranges are those of `SimConfig::validate` and `TaskSpacePlant::new`: a
    /// value just outside a range is refused by both, under the same key.
    #[test]
    fn the_ranges_agree_with_the_loop_s_own_checks() {
        let m = model();
        let pose = [m.home[0], m.home[1], m.home[2], m.home[3]].repeat(11);
        let zero = vec![0.0; 44];
        let reference = CartesianReference::new(0.0, 1e-3, &pose, &zero, &zero).unwrap();
        let base = SimConfig::new(1e-3, 10);
        let cases: [(&str, SimConfig); 7] = [
            (
                "period",
                SimConfig {
                    period: 0.0,
                    ..base
                },
            ),
            ("steps", SimConfig { steps: 0, ..base }),
            (
                "max_error",
                SimConfig {
                    max_error: 0.0,
                    ..base
                },
            ),
            (
                "angle_noise",
                SimConfig {
                    sensor: SensorConfig {
                        angle_noise: -1e-9,
                        ..base.sensor
                    },
                    ..base
                },
            ),
            (
                "encoder_counts",
                SimConfig {
                    sensor: SensorConfig {
                        encoder_counts: Some(3),
                        ..base.sensor
                    },
                    ..base
                },
            ),
            (
                "sensor_delay",
                SimConfig {
                    sensor: SensorConfig {
                        delay: MAX_DELAY + 1,
                        ..base.sensor
                    },
                    ..base
                },
            ),
            (
                "delay",
                SimConfig {
                    actuator: ActuatorConfig {
                        delay: MAX_DELAY + 1,
                        ..base.actuator
                    },
                    ..base
                },
            ),
        ];
        for (key, cfg) in cases {
            let e = cfg.validate(&reference).unwrap_err();
            assert_eq!(key_of(&e), key, "{e}");
        }
        let noisy = SimConfig {
            actuator: ActuatorConfig {
                torque_noise: -1e-9,
                ..base.actuator
            },
            ..base
        };
        assert_eq!(
            key_of(&noisy.validate(&reference).unwrap_err()),
            "torque_noise"
        );
        // Each edge as the table has it: inside accepted, outside refused.
        for (key, inside, outside) in [
            ("period", Value::Real(1e-300), Value::Real(0.0)),
            ("steps", Value::Int(1), Value::Int(0)),
            ("max_error", Value::Real(1e-300), Value::Real(0.0)),
            ("angle_noise", Value::Real(0.0), Value::Real(-1e-9)),
            ("torque_noise", Value::Real(0.0), Value::Real(-1e-9)),
            ("encoder_counts", Value::Int(4), Value::Int(3)),
            (
                "sensor_delay",
                Value::Int(MAX_DELAY as i128),
                Value::Int(MAX_DELAY as i128 + 1),
            ),
            (
                "delay",
                Value::Int(MAX_DELAY as i128),
                Value::Int(MAX_DELAY as i128 + 1),
            ),
            (
                "substeps",
                Value::Int(MAX_SUBSTEPS as i128),
                Value::Int(MAX_SUBSTEPS as i128 + 1),
            ),
        ] {
            RunOptions::new().set(key, inside).unwrap();
            assert_eq!(
                key_of(&RunOptions::new().set(key, outside).unwrap_err()),
                key
            );
        }
        // The plant's own check of substeps has the table's upper end.
        let f = Friction::none();
        let mm = MassModelKind::Rigid.build(&m);
        assert!(TaskSpacePlant::new(&m, mm, f, MAX_SUBSTEPS).is_ok());
        let e = TaskSpacePlant::new(&m, mm, f, MAX_SUBSTEPS + 1).unwrap_err();
        assert_eq!(key_of(&e), "substeps");
    }

    #[test]
    fn each_rule_between_options_names_its_key() {
        let ready = || {
            let mut o = RunOptions::new();
            o.set("period", Value::Real(1e-3)).unwrap();
            o.set("steps", Value::Int(10)).unwrap();
            o
        };
        let inf = [f64::INFINITY; N_LIMBS];
        // period and steps are required.
        let mut o = RunOptions::new();
        let e = o.config(inf).unwrap_err();
        assert_eq!(key_of(&e), "period");
        assert!(e.to_string().contains("period is missing"), "{e}");
        o.set("period", Value::Real(1e-3)).unwrap();
        let e = o.config(inf).unwrap_err();
        assert!(e.to_string().contains("steps is missing"), "{e}");
        // "filtered" needs a cutoff, the others refuse one.
        let mut o = ready();
        o.set("velocity_estimator", Value::Text("filtered"))
            .unwrap();
        assert_eq!(key_of(&o.config(inf).unwrap_err()), "velocity_cutoff");
        o.set("velocity_cutoff", Value::Real(100.0)).unwrap();
        assert_eq!(
            o.config(inf).unwrap().sensor.velocity,
            VelocityEstimator::Filtered { cutoff: 100.0 }
        );
        for other in ["exact", "difference"] {
            o.set("velocity_estimator", Value::Text(other)).unwrap();
            let e = o.config(inf).unwrap_err();
            assert!(
                matches!(e, Error::Parameter { key: "velocity_cutoff", value, .. } if value == 100.0)
            );
        }
        // plant_lambda only with the "params" friction.
        let mut o = ready();
        o.set("plant_lambda", Value::Real(0.5)).unwrap();
        assert!(o.check().is_ok());
        o.set("plant_friction", Value::Text("none")).unwrap();
        assert_eq!(key_of(&o.check().unwrap_err()), "plant_lambda");
        assert_eq!(
            key_of(&o.plant(&model(), None).unwrap_err()),
            "plant_lambda"
        );
        o.set("plant_lambda", Value::Real(0.0)).unwrap();
        assert!(o.plant(&model(), None).is_ok());
        // The built-in plant's options, refused for another plant.
        assert!(ready().check_external_plant().is_ok());
        for (key, v) in [
            ("plant_friction", Value::Text("none")),
            ("plant_lambda", Value::Real(0.1)),
            ("substeps", Value::Int(2)),
        ] {
            let mut o = ready();
            o.set(key, v).unwrap();
            assert_eq!(key_of(&o.check_external_plant().unwrap_err()), key);
        }
        // A plant robot of another geometry.
        let mut p = RobotParams::prototype();
        p.geometry.b += 0.02;
        let other = Model::new(p).unwrap();
        let e = ready().plant(&model(), Some(&other)).unwrap_err();
        assert_eq!(key_of(&e), "plant_model");
        // Continuous time: the loop's own rules, by the sensor's and actuator's keys.
        let mut o = ready();
        o.set("continuous", Value::Bool(true)).unwrap();
        o.set("delay", Value::Int(1)).unwrap();
        let cfg = o.config(inf).unwrap();
        assert_eq!(key_of(&cfg.actuator.validate(true).unwrap_err()), "delay");
    }

    #[test]
    fn options_reach_the_config_and_the_plant() {
        let m = model();
        let mut o = RunOptions::new();
        for (k, v) in [
            ("period", Value::Real(2.5e-4)),
            ("steps", Value::Int(40)),
            ("substeps", Value::Int(3)),
            ("encoder_counts", Value::Int(4096)),
            ("velocity_estimator", Value::Text("difference")),
            ("sensor_delay", Value::Int(2)),
            ("angle_noise", Value::Real(1e-5)),
            (
                "torque_limits",
                Value::Reals(&[1.0, 2.0, 3.0, f64::INFINITY]),
            ),
            ("delay", Value::Int(1)),
            ("torque_noise", Value::Int(1)),
            ("seed", Value::Int(u64::MAX as i128)),
            ("max_error", Value::Real(0.25)),
            ("initial_offset", Value::Reals(&[1e-3, 0.0, 0.0, 0.01])),
            ("plant", Value::Text("lumped")),
            ("plant_lambda", Value::Real(0.5)),
        ] {
            o.set(k, v).unwrap();
        }
        let cfg = o.config([9.0; N_LIMBS]).unwrap();
        let mut want = SimConfig::new(2.5e-4, 40);
        want.sensor = SensorConfig {
            encoder_counts: Some(4096),
            velocity: VelocityEstimator::Difference,
            delay: 2,
            angle_noise: 1e-5,
        };
        want.actuator = ActuatorConfig {
            torque_max: [1.0, 2.0, 3.0, f64::INFINITY],
            delay: 1,
            torque_noise: 1.0,
        };
        want.seed = u64::MAX;
        want.max_error = 0.25;
        want.initial_offset = Vector4::new(1e-3, 0.0, 0.0, 0.01);
        assert_eq!(cfg, want);
        let plant = o.plant(&m, None).unwrap();
        let direct = TaskSpacePlant::new(
            &m,
            crate::MassModel::lumped(&m),
            Friction::from_params(&m.params.friction, 0.5),
            3,
        )
        .unwrap();
        assert_eq!(format!("{plant:?}"), format!("{direct:?}"));
        // Unset limits: the caller's (the controller's).
        let mut o = RunOptions::new();
        o.set("period", Value::Real(1e-3)).unwrap();
        o.set("steps", Value::Int(1)).unwrap();
        assert_eq!(
            o.config([7.0; N_LIMBS]).unwrap().actuator.torque_max,
            [7.0; 4]
        );
    }

    #[test]
    fn names_and_enums_round_trip() {
        for k in MassModelKind::ALL {
            assert_eq!(k.name().parse::<MassModelKind>().unwrap(), k);
        }
        assert_eq!(MassModelKind::ALL.map(|k| k.name()), MassModelKind::NAMES);
        for k in FrictionSource::ALL {
            assert_eq!(k.name().parse::<FrictionSource>().unwrap(), k);
        }
        assert_eq!(FrictionSource::ALL.map(|k| k.name()), FrictionSource::NAMES);
        for k in VelocityEstimatorKind::ALL {
            assert_eq!(k.name().parse::<VelocityEstimatorKind>().unwrap(), k);
        }
        for k in crate::control::Compensation::ALL {
            assert_eq!(k.name().parse::<crate::control::Compensation>().unwrap(), k);
        }
        assert_eq!(
            crate::control::Compensation::ALL.map(|k| k.name()),
            crate::control::Compensation::NAMES
        );
        for bad in ["", "Rigid", "rigid ", "plant"] {
            assert!(bad.parse::<MassModelKind>().is_err());
            assert!(bad.parse::<FrictionSource>().is_err());
            assert!(bad.parse::<crate::control::Compensation>().is_err());
        }
        // The kinds build their mass models.
        let m = model();
        assert_eq!(
            MassModelKind::Lumped.build(&m),
            crate::MassModel::lumped(&m)
        );
        assert_eq!(
            MassModelKind::Rigid.build(&m),
            crate::MassModel::rigid(&m, Default::default())
        );
        // Each named row's range lists exactly its enum's names.
        for (key, names) in [
            ("plant", &MassModelKind::NAMES[..]),
            ("plant_friction", &FrictionSource::NAMES[..]),
            ("velocity_estimator", &VelocityEstimatorKind::NAMES[..]),
        ] {
            assert_eq!(spec(key).unwrap().range, Range::Names(names));
        }
    }
}
