//! Joint-space control laws (paper Eq. 24-25; DESIGN §3) behind one trait, [`ControlLaw`].
//!
//! Every law works on the tracking error `e = theta - theta_d`, `e_dot = theta_dot - theta_dot_d`
//! (Eq. 25; `e` wrapped into `(-pi, pi]`) with scalar gains `K_p = k_p I_4`, `K_D = k_d I_4`.
//! The laws, one file each, registered by name in [`LAWS`]:
//!
//! | name | file | command |
//! |---|---|---|
//! | `computed_torque` | `computed_torque.rs` | `M u + C theta_dot + G + f`, `u = theta_ddot_d - k_p e - k_d e_dot` (Eq. 24-25) |
//! | `pid_computed_torque` | `pid_computed_torque.rs` | the same with `u -= k_i integral e dt` (anti-windup) |
//! | `pd` | `pd.rs` | `-k_p e - k_d e_dot` |
//! | `pd_gravity` | `pd_gravity.rs` | `-k_p e - k_d e_dot + G(theta) + f` |
//! | `pd_feedforward` | `pd_feedforward.rs` | `tau_id(theta_d, theta_dot_d, theta_ddot_d) - k_p e - k_d e_dot` |
//! | `adaptive_computed_torque` | `adaptive_computed_torque.rs` | `Y_r pi_hat - K_D s`, `pi_hat_dot = -Gamma Y_r^T s` (Slotine-Li, projected) |
//!
//! A law is stateful (`command(&mut self, ..)`, [`ControlLaw::reset`]); it returns the
//! unsaturated command: saturation, delay and noise belong to the actuator
//! ([`crate::sim::actuator`]). Its model ([`ControllerModel`]: mass model, friction
//! compensation, and the kinematic [`Model`] of the robot it was built for) may come from another
//! robot than the plant's, with the same geometry ([`check_same_geometry`]).
//!
//! Build a law by name with named gains ([`build`]; with options beyond gains, [`build_with`]);
//! adding a law is one new file with a [`LawSpec`] plus one line in [`LAWS`], and its Python
//! dataclass (`docs/architecture.md`).
//! The spec is the one vocabulary of a law: its name and CLI short name, gains with units and
//! defaults (the paper's Eq. 27 gains in [`PAPER_GAINS`]), whether it has a model and its
//! default friction compensation; the bindings, the C ABI's controller spec, the Python
//! dataclasses, the CLI and the sweep files read it or are tested equal to it. Nothing here
//! allocates after construction.

use nalgebra::Vector4;

use crate::config::Configuration;
use crate::dynamics::{Friction, MassModel, MassModelKind, PayloadSchedule, ScheduledMass};
use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::params::{RobotParams, N_LIMBS};

mod adaptive_computed_torque;
mod computed_torque;
mod pd;
mod pd_feedforward;
mod pd_gravity;
mod pid_computed_torque;

pub use adaptive_computed_torque::{Adapt, AdaptiveComputedTorque};
pub use computed_torque::{ComputedTorque, PAPER_GAINS};
pub use pd::Pd;
pub use pd_feedforward::PdFeedforward;
pub use pd_gravity::PdGravity;
pub use pid_computed_torque::PidComputedTorque;

/// A measured (or true) joint state with the platform pose consistent with `theta`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    /// Platform pose `(x, y, z, phi)` [m, m, m, rad] consistent with `theta` (only meaningful
    /// for the laws whose [`ControlLaw::needs_pose`] is true).
    pub pose: Vector4<f64>,
    /// Joint angles [rad].
    pub theta: Vector4<f64>,
    /// Joint rates [rad/s].
    pub theta_dot: Vector4<f64>,
}

/// The reference at one instant: Cartesian and joint (the joint part from
/// [`Model::joint_reference`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// `pose_d` [m, m, m, rad].
    pub pose: Vector4<f64>,
    /// `pose_dot_d` [m/s, rad/s].
    pub pose_dot: Vector4<f64>,
    /// `theta_d` [rad].
    pub theta: Vector4<f64>,
    /// `theta_dot_d` [rad/s].
    pub theta_dot: Vector4<f64>,
    /// `theta_ddot_d` [rad/s^2].
    pub theta_ddot: Vector4<f64>,
}

/// What a law sees at one evaluation.
#[derive(Clone, Copy, Debug)]
pub struct ControlInput<'a> {
    /// Time [s].
    pub t: f64,
    /// Control period `T` [s] (the integration step of a law with state).
    pub period: f64,
    /// True at a control sample: the law may advance its state (integrators). False at the
    /// intermediate integrator stages of a continuous-time run: the law must not change state.
    pub sample: bool,
    /// The measured state.
    pub state: JointState,
    /// The configuration of `(state.pose, state.theta)` (loop geometry, Jacobians), when
    /// already built (the built-in plants with exact sensors); the law builds it otherwise.
    pub configuration: Option<&'a Configuration>,
    /// Per joint: whether the actuator clipped the previous command (for anti-windup).
    pub saturated: [bool; N_LIMBS],
}

/// A joint-space control law: stateful, one command per call.
pub trait ControlLaw {
    /// The registered name (e.g. `"computed_torque"`).
    fn name(&self) -> &'static str;

    /// The unsaturated command [N m] for `input` and the reference `r`.
    fn command(&mut self, input: &ControlInput<'_>, r: &Reference) -> Result<Vector4<f64>>;

    /// Forget all state (integrators, filters): the law as built.
    fn reset(&mut self) {}

    /// Number of values of the law's state between two samples (0: a law without state).
    fn state_len(&self) -> usize {
        0
    }

    /// Name and unit of every value of the state, in the order of [`ControlLaw::save_state`]
    /// (`state_len` entries).
    fn state_names(&self) -> Vec<(String, &'static str)> {
        Vec::new()
    }

    /// Write the state into `out` (`state_len` values), e.g. to restart a run from it.
    fn save_state(&self, _out: &mut [f64]) {}

    /// Continue from a state written by [`ControlLaw::save_state`] (`state_len` values).
    fn load_state(&mut self, _x: &[f64]) {}

    /// True if the law evaluates its model at the measured state (it needs `state.pose`).
    fn needs_pose(&self) -> bool {
        false
    }

    /// True if the law evaluates its model along the reference (it needs `r.pose`; a caller
    /// with only the joint reference finds it by forward geometry).
    fn needs_reference_pose(&self) -> bool {
        false
    }

    /// The kinematic model the law was built for, if it has one (checked against the plant's
    /// geometry before a run).
    fn model(&self) -> Option<&Model> {
        None
    }
}

impl<L: ControlLaw + ?Sized> ControlLaw for Box<L> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn command(&mut self, input: &ControlInput<'_>, r: &Reference) -> Result<Vector4<f64>> {
        (**self).command(input, r)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn state_len(&self) -> usize {
        (**self).state_len()
    }
    fn state_names(&self) -> Vec<(String, &'static str)> {
        (**self).state_names()
    }
    fn save_state(&self, out: &mut [f64]) {
        (**self).save_state(out)
    }
    fn load_state(&mut self, x: &[f64]) {
        (**self).load_state(x)
    }
    fn needs_pose(&self) -> bool {
        (**self).needs_pose()
    }
    fn needs_reference_pose(&self) -> bool {
        (**self).needs_reference_pose()
    }
    fn model(&self) -> Option<&Model> {
        (**self).model()
    }
}

/// The controller's own model of the robot: kinematics (of the robot it was built for), mass
/// model and friction compensation (incl. the paper's `lambda` term), and optionally the
/// payload schedule the model follows (the gripper's signal, known to the controller).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerModel {
    /// Kinematic model (its geometry must equal the plant's).
    pub model: Model,
    /// Mass model (unused by `pd`); with a schedule, the model of the schedule's breakpoint in
    /// force is used instead ([`ControllerModel::mass_at`]).
    pub mass: MassModel,
    /// Friction compensation (unused by `pd`).
    pub friction: Friction,
    /// The payload schedule's mass models (`None`: the fixed payload of `mass`), built by
    /// [`ControllerModel::with_schedule`].
    pub schedule: Option<ScheduledMass>,
}

/// The friction a controller's model compensates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compensation {
    /// The paper's term `lambda (sin theta - sin theta_dot)` only.
    Paper,
    /// The robot's viscous and Coulomb friction plus that term.
    Params,
    /// None.
    None,
}

crate::named_enum!(
    Compensation,
    "friction",
    "expected \"paper\", \"params\" or \"none\"",
    { Paper => "paper", Params => "params", None => "none" }
);

impl ControllerModel {
    /// The paper's controller model (Eq. 24): lumped masses, `lambda (sin theta - sin theta_dot)`.
    pub fn paper(model: &Model, lambda: f64) -> ControllerModel {
        ControllerModel {
            model: *model,
            mass: MassModel::lumped(model),
            friction: Friction::paper(lambda),
            schedule: None,
        }
    }

    /// The model a controller of `model`'s robot assumes: the robot with `payload` [kg] if given
    /// (`Error::Parameter` key `payload` outside the schema's range), its lumped or (`rigid`)
    /// rigid mass model, and `compensation` (with `lambda = 0`: a law sets its own from its
    /// gain `lam`). The one constructor behind `_core.Controller` and `sf_controller_new`.
    pub fn new(
        model: &Model,
        payload: Option<f64>,
        rigid: bool,
        compensation: Compensation,
    ) -> Result<ControllerModel> {
        // The robot with the payload: only its masses change (as `Model::with_payload`, which
        // lives above this module in model.rs).
        let mut loaded = *model;
        if let Some(p) = payload {
            loaded.params = RobotParams::with_payload(&model.params, p, "payload")?;
        }
        Ok(ControllerModel {
            model: *model,
            mass: if rigid {
                MassModel::rigid(&loaded, Default::default())
            } else {
                MassModel::lumped(&loaded)
            },
            friction: match compensation {
                Compensation::Paper => Friction::paper(0.0),
                Compensation::Params => Friction::from_params(&loaded.params.friction, 0.0),
                Compensation::None => Friction::none(),
            },
            schedule: None,
        })
    }

    /// This model with its payload following `schedule`: the lumped or (`rigid`) rigid mass
    /// model of the model's robot at every breakpoint (`dynamics::payload::scheduled_params`:
    /// the payload and its inertia scaled with it), in place of the fixed payload. Built once;
    /// the laws read the breakpoint in force at each sample ([`ControllerModel::mass_at`]).
    pub fn with_schedule(mut self, schedule: PayloadSchedule, rigid: bool) -> ControllerModel {
        let kind = if rigid {
            MassModelKind::Rigid
        } else {
            MassModelKind::Lumped
        };
        self.schedule = Some(ScheduledMass::of_robot(&self.model, kind, schedule));
        self
    }

    /// The mass model at time `t` [s] for a command held over `period` [s] (0 for an
    /// instant): `mass` without a schedule, else the schedule's breakpoint in force at `t`
    /// (a jump takes effect at the first sample at or after its instant, as in the plant;
    /// `dynamics::payload`).
    #[inline]
    pub fn mass_at(&self, t: f64, period: f64) -> &MassModel {
        match &self.schedule {
            None => &self.mass,
            Some(s) => s.at(t, period),
        }
    }

    /// `M`, `C theta_dot`, `G` and the friction compensation `f` [N m] at the measured state,
    /// with the given configuration or one built from the state.
    #[inline]
    pub(crate) fn terms(
        &self,
        input: &ControlInput<'_>,
    ) -> Result<(crate::DynamicsTerms, Vector4<f64>)> {
        let s = &input.state;
        let owned;
        let cfg = match input.configuration {
            Some(cfg) => cfg,
            None => {
                owned = Configuration::from_consistent(&self.model, &s.pose, &s.theta)?;
                &owned
            }
        };
        let mass = self.mass_at(input.t, input.period);
        let d = self.model.dynamics_terms(mass, cfg, &s.theta_dot);
        let f = self
            .friction
            .torque_sin(&cfg.kinematics().sin_theta, &s.theta_dot);
        Ok((d, f))
    }
}

/// `Error::Parameter` with key `controller_robot` unless `a` and `b` have the same geometry
/// (limbs, geometry, platform transmission, working mode): a controller may use other masses
/// and friction than the plant, never another mechanism.
pub fn check_same_geometry(plant: &Model, controller: &Model) -> Result<()> {
    let (p, c) = (&plant.params, &controller.params);
    if p.limbs != c.limbs
        || p.geometry != c.geometry
        || p.platform != c.platform
        || p.mode != c.mode
    {
        return Err(Error::Invalid {
            key: "controller_robot",
            limb: None,
            reason: "the controller's robot has another geometry than the plant's (limbs, \
                     geometry, platform or working mode differ); only masses and friction may \
                     differ",
        });
    }
    Ok(())
}

/// Wrap an angle difference into `(-pi, pi]` (its home is [`crate::config`], with the other
/// joint-angle arithmetic).
pub use crate::config::wrap_angle;

/// `(e, e_dot)` of Eq. 25, `e` wrapped.
#[inline]
pub fn tracking_error(state: &JointState, r: &Reference) -> (Vector4<f64>, Vector4<f64>) {
    let e = Vector4::from_fn(|i, _| wrap_angle(state.theta[i] - r.theta[i]));
    (e, state.theta_dot - r.theta_dot)
}

// --------------------------------------------------------------------------------------------
// Registry
// --------------------------------------------------------------------------------------------

/// Most gains a law may declare.
pub const MAX_GAINS: usize = 6;

/// One gain of a law: its name, unit and default (`None`: required).
///
/// The default is the one of every interface (the Python dataclass's field, the C ABI's
/// controller spec, the CLI). One exception in [`build`] itself: a build without `lam` takes
/// the controller model's own `lambda` ([`ControllerModel::paper`]); the interfaces build
/// their model with `lambda = 0` and pass `lam` (its default here) whenever the law
/// compensates friction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainSpec {
    /// Name (`kp`, `kd`, ...).
    pub name: &'static str,
    /// Unit, for messages and docs (e.g. `"1/s^2"`).
    pub unit: &'static str,
    /// Default value; `None` for a required gain.
    pub default: Option<f64>,
}

impl GainSpec {
    /// A gain the caller must give.
    pub const fn required(name: &'static str, unit: &'static str) -> Self {
        GainSpec {
            name,
            unit,
            default: None,
        }
    }

    /// A gain with a default value.
    pub const fn optional(name: &'static str, unit: &'static str, default: f64) -> Self {
        GainSpec {
            name,
            unit,
            default: Some(default),
        }
    }
}

/// The resolved gains of one law, in the order of its [`LawSpec::gains`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains(pub [f64; MAX_GAINS]);

impl Gains {
    /// The gain at `index` of the law's spec.
    #[inline]
    pub fn get(&self, index: usize) -> f64 {
        self.0[index]
    }
}

/// A registered law: everything an interface needs to name, document and build it (the
/// Python dataclasses, the CLI, the sweep files and the C ABI's controller spec read this,
/// `_core.laws()`).
#[derive(Clone, Copy)]
pub struct LawSpec {
    /// Registered name (`law` of the Python dataclass and of a controller spec).
    pub name: &'static str,
    /// Short name of the CLI's `--controller` (e.g. `ct`).
    pub short: &'static str,
    /// The law in words, for help texts (e.g. `"computed torque"`).
    pub title: &'static str,
    /// One line of what the law computes.
    pub summary: &'static str,
    /// True if the law uses the controller's model (mass model and friction compensation:
    /// the keys `model`, `friction` and the gain `lam` of the interfaces); false for a law
    /// without a model (`pd`), which has none of them.
    pub model_based: bool,
    /// The friction compensation a model-based law has by default; `Compensation::None` for a
    /// law without model.
    pub friction: Compensation,
    /// Its gains in order (at most [`MAX_GAINS`]); every gain must be finite and >= 0
    /// (`integral_limit` may be infinite).
    pub gains: &'static [GainSpec],
    /// Its options that are not scalar gains (a mode name, a vector, a schedule), in order;
    /// empty for most laws.
    pub options: &'static [OptionSpec],
    /// Build the law from validated gains, its model and its options (only keys of
    /// `options`, each once: checked by [`build_with`]).
    pub build: fn(&Gains, &ControllerModel, &LawOptions) -> Result<Box<dyn ControlLaw + Send>>,
}

/// What kind of value a law option takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptionKind {
    /// A name (e.g. a mode).
    Text,
    /// A list of numbers.
    Numbers,
    /// A periodic payload schedule ([`PayloadSchedule`]).
    Schedule,
    /// Bounds by parameter name: `(name, low, high)`.
    Bounds,
}

/// One option of a law beyond its scalar gains: name, kind, unit and what it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OptionSpec {
    /// Name (`adapt`, `gammas`, ...).
    pub name: &'static str,
    /// Kind of value.
    pub kind: OptionKind,
    /// Unit of its numbers (`""` for a name).
    pub unit: &'static str,
    /// One line of what it is, for help texts.
    pub doc: &'static str,
}

/// The value of a law option.
#[derive(Clone, Debug, PartialEq)]
pub enum OptionValue {
    /// A name.
    Text(String),
    /// Numbers.
    Numbers(Vec<f64>),
    /// A payload schedule (boxed: it is fixed-size and large).
    Schedule(Box<PayloadSchedule>),
    /// Bounds by parameter name: `(name, low, high)`.
    Bounds(Vec<(String, f64, f64)>),
}

/// The options of one law by name (built once; the law keeps what it needs, fixed-size).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LawOptions(pub Vec<(String, OptionValue)>);

impl LawOptions {
    /// The value of option `name`, if given.
    pub fn get(&self, name: &str) -> Option<&OptionValue> {
        self.0.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }

    /// True if no option is given.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl std::fmt::Debug for LawSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LawSpec")
            .field("name", &self.name)
            .field("short", &self.short)
            .field("model_based", &self.model_based)
            .field("friction", &self.friction)
            .field("gains", &self.gains)
            .field("options", &self.options)
            .finish()
    }
}

/// Every law, by name, in the order the interfaces list them. Registration of a new law:
/// one line here (`docs/architecture.md`).
pub const LAWS: &[LawSpec] = &[
    computed_torque::SPEC,
    pid_computed_torque::SPEC,
    pd::SPEC,
    pd_gravity::SPEC,
    pd_feedforward::SPEC,
    adaptive_computed_torque::SPEC,
];

/// The spec of the law called `name`.
pub fn law_spec(name: &str) -> Option<&'static LawSpec> {
    LAWS.iter().find(|s| s.name == name)
}

impl LawSpec {
    /// The gain called `name`, if the law has it.
    pub fn gain(&self, name: &str) -> Option<&'static GainSpec> {
        self.gains.iter().find(|g| g.name == name)
    }

    /// The option called `name`, if the law has it.
    pub fn option(&self, name: &str) -> Option<&'static OptionSpec> {
        self.options.iter().find(|o| o.name == name)
    }
}

/// Gain names that may be infinite (limits; `inf` or `"inf"` in a controller spec).
pub const MAY_BE_INFINITE: &[&str] = &["integral_limit"];

/// Resolve `gains` (name, value) against the law's spec: `Error::Parameter` with key `gains`
/// (`value` = the index of the entry) for a name no law knows, with the gain's name as key for
/// a gain of another law, a missing required gain, a repeated one or a bad value (not finite
/// or < 0).
pub fn resolve_gains(
    spec: &LawSpec,
    gains: &[(&str, f64)],
    model: &ControllerModel,
) -> Result<Gains> {
    let mut out = [f64::NAN; MAX_GAINS];
    let mut seen = [false; MAX_GAINS];
    for (index, &(name, value)) in gains.iter().enumerate() {
        let Some(j) = spec.gains.iter().position(|g| g.name == name) else {
            let other = LAWS
                .iter()
                .flat_map(|s| s.gains.iter())
                .find(|g| g.name == name);
            return Err(match other {
                Some(g) => Error::Parameter {
                    key: g.name,
                    limb: None,
                    value,
                    reason: "not a gain of this control law",
                },
                None => Error::Parameter {
                    key: "gains",
                    limb: None,
                    value: index as f64,
                    reason: "unknown gain name (value = its index in the list)",
                },
            });
        };
        let g = &spec.gains[j];
        if seen[j] {
            return Err(Error::Parameter {
                key: g.name,
                limb: None,
                value,
                reason: "given twice",
            });
        }
        let infinite_ok = MAY_BE_INFINITE.contains(&g.name) && value == f64::INFINITY;
        if !((value.is_finite() || infinite_ok) && value >= 0.0) {
            return Err(Error::Parameter {
                key: g.name,
                limb: None,
                value,
                reason: "a gain must be finite and >= 0",
            });
        }
        seen[j] = true;
        out[j] = value;
    }
    for (j, g) in spec.gains.iter().enumerate() {
        if !seen[j] {
            out[j] = match (g.name, g.default) {
                ("lam", _) => model.friction.lambda,
                (_, Some(d)) => d,
                (_, None) => {
                    return Err(Error::Invalid {
                        key: g.name,
                        limb: None,
                        reason: "missing: this control law needs it",
                    })
                }
            };
        }
    }
    Ok(Gains(out))
}

/// Build the law `name` with named `gains` and the controller's `model`. A gain may also be
/// an option of the same name (a vector form, e.g. one adaptation gain per parameter): given
/// as the option, the gain keeps its default and the law uses the option.
///
/// Errors (`Error::Parameter`): key `law` for an unknown name; key `controller_robot` for a
/// mass model that is not its kinematic model's ([`MassModel::check_for`]); the gain keys of
/// [`resolve_gains`]; key `lam` for a bad friction `lambda` of the model.
pub fn build(
    name: &str,
    gains: &[(&str, f64)],
    model: &ControllerModel,
) -> Result<Box<dyn ControlLaw + Send>> {
    build_with(name, gains, model, &LawOptions::default())
}

/// [`build`] with the law's options beyond its gains ([`LawSpec::options`]).
///
/// Errors besides [`build`]'s: `Error::Parameter` key `options` (`value` = the index of the
/// entry) for an option the law does not have, given twice or of the wrong kind; the law's own
/// checks of the values (named by the option's key).
pub fn build_with(
    name: &str,
    gains: &[(&str, f64)],
    model: &ControllerModel,
    options: &LawOptions,
) -> Result<Box<dyn ControlLaw + Send>> {
    let spec = law_spec(name).ok_or(Error::Invalid {
        key: "law",
        limb: None,
        reason: "unknown control law (the registered names are in control::LAWS)",
    })?;
    model.mass.check_for(&model.model, "controller_robot")?;
    if let Some(s) = &model.schedule {
        for m in s.models() {
            m.check_for(&model.model, "controller_payload")?;
        }
    }
    let g = resolve_gains(spec, gains, model)?;
    let lam = model.friction.lambda;
    if !(lam.is_finite() && lam >= 0.0) {
        return Err(Error::Parameter {
            key: "lam",
            limb: None,
            value: lam,
            reason: "must be finite and >= 0",
        });
    }
    for (index, (key, value)) in options.0.iter().enumerate() {
        let bad = |reason| Error::Parameter {
            key: "options",
            limb: None,
            value: index as f64,
            reason,
        };
        let Some(o) = spec.option(key) else {
            return Err(bad(
                "not an option of this control law (value = its index in the options)",
            ));
        };
        if options.0[..index].iter().any(|(k, _)| k == key) {
            return Err(bad("option given twice (value = its index in the options)"));
        }
        let kind = match value {
            OptionValue::Text(_) => OptionKind::Text,
            OptionValue::Numbers(_) => OptionKind::Numbers,
            OptionValue::Schedule(_) => OptionKind::Schedule,
            OptionValue::Bounds(_) => OptionKind::Bounds,
        };
        if kind != o.kind {
            return Err(bad(
                "option of the wrong kind: a name, numbers, a schedule or bounds (value = its index)",
            ));
        }
    }
    (spec.build)(&g, model, options)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::params::RobotParams;
    use std::f64::consts::TAU;

    pub(super) fn setup() -> (Model, JointState, Reference) {
        let model = Model::new(RobotParams::prototype()).unwrap();
        let pose = model.home + Vector4::new(0.02, -0.01, 0.01, 0.2);
        let pd = Vector4::new(0.3, 0.1, -0.2, 0.5);
        let pdd = Vector4::new(2.0, -1.0, 3.0, 4.0);
        let [theta, theta_dot, theta_ddot] = model
            .joint_reference(&pose, &pd, &pdd, model.params.mode)
            .unwrap();
        let state = JointState {
            pose,
            theta,
            theta_dot,
        };
        let r = Reference {
            pose,
            pose_dot: pd,
            theta,
            theta_dot,
            theta_ddot,
        };
        (model, state, r)
    }

    pub(super) fn input(state: JointState) -> ControlInput<'static> {
        ControlInput {
            t: 0.0,
            period: 2.5e-4,
            sample: true,
            state,
            configuration: None,
            saturated: [false; N_LIMBS],
        }
    }

    #[test]
    fn on_the_reference_the_model_laws_are_inverse_dynamics_and_pd_is_zero() {
        let (model, state, r) = setup();
        let cm = ControllerModel::paper(&model, 0.5);
        let cfg = crate::config::Configuration::new(&model, &state.pose, &state.theta).unwrap();
        let id = model.inverse_dynamics(
            &cm.mass,
            &cm.friction,
            &cfg,
            &state.theta_dot,
            &r.theta_ddot,
        );
        for name in ["computed_torque", "pd_feedforward", "pid_computed_torque"] {
            let mut law = build(
                name,
                &[("kp", 955.0), ("kd", 1000.0), ("ki", 50.0)]
                    [..if name == "pid_computed_torque" { 3 } else { 2 }],
                &cm,
            )
            .unwrap();
            let tau = law.command(&input(state), &r).unwrap();
            assert!((tau - id).amax() < 1e-12, "{name}");
        }
        let mut pd = build("pd", &[("kp", 10.0), ("kd", 1.0)], &cm).unwrap();
        assert_eq!(pd.command(&input(state), &r).unwrap(), Vector4::zeros());
    }

    #[test]
    fn pd_law_and_wrapping() {
        let (model, mut state, r) = setup();
        let cm = ControllerModel::paper(&model, 0.0);
        let mut c = build("pd", &[("kp", 10.0), ("kd", 2.0)], &cm).unwrap();
        state.theta[0] += 0.1 + TAU;
        state.theta_dot[1] -= 0.5;
        let tau = c.command(&input(state), &r).unwrap();
        assert!((tau[0] + 1.0).abs() < 1e-9, "{tau}");
        assert!((tau[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_registry_names_every_bad_input() {
        let (model, ..) = setup();
        let cm = ControllerModel::paper(&model, 0.5);
        let key = |r: Result<Box<dyn ControlLaw + Send>>| match r {
            Err(Error::Parameter { key, .. } | Error::Invalid { key, .. }) => key,
            Err(e) => panic!("{e:?}"),
            Ok(_) => panic!("accepted"),
        };
        assert_eq!(key(build("pid", &[], &cm)), "law");
        assert_eq!(key(build("pd", &[("kp", -1.0), ("kd", 1.0)], &cm)), "kp");
        assert_eq!(
            key(build("pd", &[("kp", 1.0), ("kd", f64::NAN)], &cm)),
            "kd"
        );
        assert_eq!(key(build("pd", &[("kp", 1.0)], &cm)), "kd");
        assert_eq!(key(build("pd", &[("kp", 1.0), ("kp", 1.0)], &cm)), "kp");
        assert_eq!(
            key(build("pd", &[("kp", 1.0), ("kd", 1.0), ("ki", 1.0)], &cm)),
            "ki"
        );
        assert_eq!(
            key(build("pd", &[("kp", 1.0), ("kd", 1.0), ("kx", 1.0)], &cm)),
            "gains"
        );
        assert_eq!(
            key(build(
                "computed_torque",
                &[("kp", 1.0), ("kd", 1.0), ("lam", f64::INFINITY)],
                &cm
            )),
            "lam"
        );
        let mut bad = cm;
        bad.friction.lambda = -1.0;
        assert_eq!(
            key(build("computed_torque", &[("kp", 1.0), ("kd", 1.0)], &bad)),
            "lam"
        );
        // ki >= kp kd is unstable (Routh-Hurwitz) and refused by name.
        assert_eq!(
            key(build(
                "pid_computed_torque",
                &[("kp", 1.0), ("kd", 1.0), ("ki", 1.0)],
                &cm
            )),
            "ki"
        );
        assert!(build(
            "pid_computed_torque",
            &[
                ("kp", 1.0),
                ("kd", 1.0),
                ("ki", 0.5),
                ("integral_limit", f64::INFINITY)
            ],
            &cm
        )
        .is_ok());
        for s in LAWS {
            assert_eq!(law_spec(s.name).unwrap().name, s.name);
            assert!(s.gains.len() <= MAX_GAINS);
        }
    }

    /// The registry's vocabulary is consistent: unique names and short names, `lam` exactly
    /// for the model-based laws, a known default compensation, defaults that pass the
    /// registry's own checks, and `model_based` true exactly for the laws that carry a model.
    #[test]
    fn every_spec_says_what_the_interfaces_need() {
        let (model, ..) = setup();
        let cm = ControllerModel::paper(&model, 0.0);
        for (i, s) in LAWS.iter().enumerate() {
            for t in &LAWS[i + 1..] {
                assert_ne!(s.name, t.name);
                assert_ne!(s.short, t.short);
            }
            assert!(!s.short.is_empty() && !s.title.is_empty() && !s.summary.is_empty());
            assert_eq!(s.gain("lam").is_some(), s.model_based, "{}", s.name);
            if !s.model_based {
                assert_eq!(s.friction, Compensation::None);
            }
            for (j, g) in s.gains.iter().enumerate() {
                assert!(s.gains[j + 1..].iter().all(|h| h.name != g.name));
                assert!(!g.unit.is_empty());
            }
            // The required gains at 1, the others at their defaults: a valid law whose
            // `model()` says whether it has a model.
            let given: Vec<(&str, f64)> = s
                .gains
                .iter()
                .map(|g| (g.name, g.default.unwrap_or(1.0)))
                .collect();
            let law = build(s.name, &given, &cm).unwrap();
            assert_eq!(law.name(), s.name);
            assert_eq!(law.model().is_some(), s.model_based, "{}", s.name);
            assert_eq!(s.gain("kp").map(|g| g.name), Some("kp"));
            assert!(s.gain("nope").is_none());
        }
        // The paper's gains (Eq. 27) are the defaults of both computed-torque laws.
        for name in ["computed_torque", "pid_computed_torque"] {
            let s = law_spec(name).unwrap();
            let d = |k: &str| s.gain(k).unwrap().default;
            assert_eq!(
                (d("kp"), d("kd"), d("lam")),
                (Some(955.0), Some(1000.0), Some(0.5))
            );
        }
    }

    /// The transmission's one home is the model: a mass model's derived pose-space terms and
    /// arm length are checked against it, by the law and by the plant. One built for a robot
    /// with another transmission, one edited without `refresh`, one with another arm length
    /// and one with a NaN coefficient are refused;
    /// one edited and refreshed, and one of another payload, are the robot's.
    #[test]
    fn a_mass_model_not_of_this_robot_is_refused() {
        let (model, ..) = setup();
        let mut other = RobotParams::i4l();
        other.mass = model.params.mass;
        let other = Model::new(other).unwrap();
        assert_ne!(other.platform, model.platform);
        let refused = |mass: MassModel, what: &str| {
            let cm = ControllerModel {
                model,
                mass,
                friction: Friction::none(),
                schedule: None,
            };
            assert!(
                matches!(
                    build("computed_torque", &[], &cm),
                    Err(Error::Parameter {
                        key: "controller_robot",
                        ..
                    } | Error::Invalid {
                        key: "controller_robot",
                        ..
                    })
                ),
                "{what}"
            );
            assert!(
                matches!(
                    crate::sim::TaskSpacePlant::new(&model, mass, Friction::none(), 1),
                    Err(Error::Parameter { key: "plant", .. } | Error::Invalid { key: "plant", .. })
                ),
                "{what}"
            );
        };
        let accepted = |mass: MassModel| {
            assert!(crate::sim::TaskSpacePlant::new(&model, mass, Friction::none(), 1).is_ok());
            let cm = ControllerModel {
                model,
                mass,
                friction: Friction::none(),
                schedule: None,
            };
            let gains = [("kp", 100.0), ("kd", 20.0), ("lam", 0.0)];
            assert!(build("computed_torque", &gains, &cm).is_ok());
        };
        refused(MassModel::lumped(&other), "another transmission");
        let mut edited = MassModel::lumped(&model);
        edited.slider_mass += 0.5;
        refused(edited, "edited without refresh");
        accepted(edited.refresh(&model.platform));
        let mut nan = MassModel::lumped(&model);
        nan.com_mass[2] = f64::NAN;
        let e = nan.check_for(&model, "plant").unwrap_err();
        assert!(matches!(e, Error::Parameter { key: "plant", value, .. } if value.is_nan()));
        refused(nan, "NaN");
        let mut long = MassModel::lumped(&model);
        long.arm_length *= 1.1;
        refused(long, "another arm length");
        accepted(MassModel::lumped(&model));
        // A payload override reaches the mass model (carrier mass) and keeps the transmission.
        let heavy = model
            .with_payload(model.params.mass.payload + 1.5, "payload")
            .unwrap();
        let mm = MassModel::lumped(&heavy);
        let own = MassModel::lumped(&model);
        assert!((mm.carrier_mass - own.carrier_mass - 1.5).abs() < 1e-12);
        assert_eq!(mm.slider_mass, own.slider_mass);
        accepted(mm);
        assert!(model.with_payload(-1.0, "payload").is_err());
    }

    #[test]
    fn another_geometry_is_refused() {
        let (model, ..) = setup();
        let mut p = model.params;
        p.mass.payload += 1.0;
        assert!(check_same_geometry(&model, &Model::new(p).unwrap()).is_ok());
        p.geometry.l *= 1.01;
        assert!(matches!(
            check_same_geometry(&model, &Model::new(p).unwrap()),
            Err(Error::Invalid {
                key: "controller_robot",
                ..
            })
        ));
        // No number stands for a whole robot: the message shows none.
        let text = check_same_geometry(&model, &Model::new(p).unwrap())
            .unwrap_err()
            .to_string();
        assert!(
            text.starts_with("parameter `controller_robot`: ") && !text.contains("NaN"),
            "{text}"
        );
    }
}
