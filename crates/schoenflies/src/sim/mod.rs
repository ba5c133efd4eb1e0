//! Closed-loop sampled-data simulation (DESIGN §3; `docs/simulation.md`): one loop driving
//! composable parts.
//!
//! ```text
//!  reference --> [ControlLaw] --> [actuator] --> [Plant] --+--> log
//!                     ^                                    |
//!                     +---------- [sensor] <---------------+
//! ```
//!
//! - the [`Plant`] (`plant.rs`): the built-in task-space RK4 plant ([`TaskSpacePlant`], rigid or
//!   lumped mass model) or any other implementation (MuJoCo through the Python bindings);
//! - the sensor chain ([`sensor`]): angle noise, encoder quantisation, velocity estimation, delay;
//! - the [`ControlLaw`] ([`crate::control`]), stateful, built by name;
//! - the actuator ([`actuator`]): torque noise, saturation, computation delay;
//! - the robot's drive ([`drive`]): the robot file's `[drive]` section as the control period,
//!   the sensor and the actuator (the one conversion for every binding);
//! - the run options ([`options`]): the one table of a run's options (defaults, ranges, the
//!   rules between them) that every binding converts into, building the [`SimConfig`] and the
//!   built-in plant.
//!
//! The controller runs at the control period `T` with a zero-order hold (sampled mode), or at
//! every integrator stage of a plant that has stages (continuous-time mode). The reference is
//! the Cartesian grid of [`CartesianReference`], mapped to joints exactly.
//!
//! Everything is deterministic (the noises come from an in-crate seeded PRNG) and the loop does
//! not allocate per step: the caller passes the log buffers ([`SimLog`]); the parts allocate
//! only when built (the sensor's delay line once per run).

use nalgebra::Vector4;

use crate::control::{check_same_geometry, wrap_angle, ControlInput, ControlLaw, JointState};
use crate::error::{check_finite, Error, Result};
use crate::kinematics::Model;
use crate::params::N_LIMBS;

pub mod actuator;
mod batch;
pub mod drive;
pub mod metrics;
mod noise;
pub mod options;
mod plant;
mod reference;
pub mod sensor;
mod state;
mod step;

pub use actuator::{Actuator, ActuatorConfig};
pub use batch::{simulate_batch, BatchOptions, BatchRun, LawSpec, OwnedLog, RunOutput, RunSpec};
pub use metrics::{LogView, Metrics};

pub(crate) use batch::JointTable;
pub use noise::Gaussian;
pub use options::{FrictionSource, RunOptions};
pub use plant::{Plant, PlantState, StagePoint, TaskSpacePlant};
pub use reference::CartesianReference;
pub use sensor::{Sensor, SensorConfig, VelocityEstimator};
pub use state::{LoopState, StateLayout, StateName};
pub use step::{ControllerStep, StepReference};

use plant::diverged;

// --------------------------------------------------------------------------------------------
// Configuration
// --------------------------------------------------------------------------------------------

/// Options of one simulation run. Build with [`SimConfig::new`] and change fields, then
/// [`simulate`] checks them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimConfig {
    /// Control (sampled mode) and logging period `T` [s] (> 0).
    pub period: f64,
    /// Number of periods; the log has `steps + 1` samples, `t_k = t0 + k T`.
    pub steps: usize,
    /// Evaluate the controller at every integrator stage instead of holding it over the period.
    pub continuous: bool,
    /// The sensor chain.
    pub sensor: SensorConfig,
    /// The actuator.
    pub actuator: ActuatorConfig,
    /// Seed of the noises (sensor and actuator draw from separate streams).
    pub seed: u64,
    /// Divergence limit on `max_i |e_i|` [rad] (> 0).
    pub max_error: f64,
    /// Offset of the initial pose from the reference's (x, y, z, phi) [m, m, m, rad]; the
    /// initial velocity is the reference's.
    pub initial_offset: Vector4<f64>,
    /// Call the monitor of [`simulate_monitored`] every this many periods (>= 1).
    pub monitor_every: usize,
}

impl SimConfig {
    /// Sampled mode at period `period` for `steps` periods, exact measurements, an ideal
    /// actuator (no limits, delay or noise), divergence at `|e| > 0.5 rad`.
    pub fn new(period: f64, steps: usize) -> SimConfig {
        SimConfig {
            period,
            steps,
            continuous: false,
            sensor: SensorConfig::default(),
            actuator: ActuatorConfig::ideal(),
            seed: 0,
            max_error: 0.5,
            initial_offset: Vector4::zeros(),
            monitor_every: 256,
        }
    }

    /// Check every option against the reference; `Error::Parameter` names it.
    pub fn validate(&self, reference: &CartesianReference<'_>) -> Result<()> {
        if !(self.period > 0.0) || !self.period.is_finite() {
            return Err(param("period", self.period, "must be finite and > 0"));
        }
        if self.steps == 0 {
            return Err(param("steps", 0.0, "must be >= 1"));
        }
        let end = reference.t0() + self.steps as f64 * self.period;
        if end > reference.t_end() + 1e-9 * self.period.max(1.0) {
            return Err(param(
                "steps",
                self.steps as f64,
                "steps * period runs past the end of the reference",
            ));
        }
        self.sensor.validate(self.continuous)?;
        if let VelocityEstimator::Filtered { cutoff } = self.sensor.velocity {
            // A discrete low-pass cannot pass more than the Nyquist frequency 1 / (2 T).
            if cutoff * 2.0 * self.period >= 1.0 {
                return Err(param(
                    "velocity_cutoff",
                    cutoff,
                    "must be below the Nyquist frequency 1 / (2 T) of the control period",
                ));
            }
        }
        self.actuator.validate(self.continuous)?;
        if !(self.max_error > 0.0) {
            return Err(param("max_error", self.max_error, "must be > 0"));
        }
        if self.monitor_every == 0 {
            return Err(param("monitor_every", 0.0, "must be >= 1"));
        }
        check_finite("initial_offset", self.initial_offset.as_slice())?;
        Ok(())
    }
}

pub(crate) fn param(key: &'static str, value: f64, reason: &'static str) -> Error {
    Error::Parameter {
        key,
        limb: None,
        value,
        reason,
    }
}

// --------------------------------------------------------------------------------------------
// Log and summary
// --------------------------------------------------------------------------------------------

/// Caller-provided log buffers, one row per sample `k = 0..=steps`. `t` has `steps + 1`
/// values; every other buffer is row-major `(steps + 1, 4)`.
#[derive(Debug)]
pub struct SimLog<'a> {
    /// Time [s].
    pub t: &'a mut [f64],
    /// Plant joint angles [rad].
    pub theta: &'a mut [f64],
    /// Plant joint rates [rad/s].
    pub theta_dot: &'a mut [f64],
    /// Reference `theta_d` [rad].
    pub theta_d: &'a mut [f64],
    /// Reference `theta_dot_d` [rad/s].
    pub theta_dot_d: &'a mut [f64],
    /// Reference `theta_ddot_d` [rad/s^2].
    pub theta_ddot_d: &'a mut [f64],
    /// Applied torque (after noise and saturation) over `[t_k, t_(k+1))`; in continuous mode
    /// the torque at `t_k` [N m].
    pub tau: &'a mut [f64],
    /// Plant pose [m, m, m, rad].
    pub pose: &'a mut [f64],
    /// Plant pose rate [m/s, rad/s].
    pub pose_dot: &'a mut [f64],
    /// Reference pose [m, m, m, rad].
    pub pose_d: &'a mut [f64],
    /// The law's state after each sample ([`ControlLaw::save_state`], e.g. an adaptive law's
    /// estimate), row-major `(steps + 1, law.state_len())`; empty: not logged.
    pub law_state: &'a mut [f64],
}

impl SimLog<'_> {
    fn check(&self, samples: usize, law_width: usize) -> Result<()> {
        if !self.law_state.is_empty() && self.law_state.len() != samples * law_width {
            return Err(Error::Shape {
                what: "log buffer law_state (samples x the law's state, or empty)",
                expected: samples * law_width,
                got: self.law_state.len(),
            });
        }
        if self.t.len() != samples {
            return Err(Error::Shape {
                what: "log buffer t",
                expected: samples,
                got: self.t.len(),
            });
        }
        for (what, b) in [
            ("log buffer theta", &self.theta),
            ("log buffer theta_dot", &self.theta_dot),
            ("log buffer theta_d", &self.theta_d),
            ("log buffer theta_dot_d", &self.theta_dot_d),
            ("log buffer theta_ddot_d", &self.theta_ddot_d),
            ("log buffer tau", &self.tau),
            ("log buffer pose", &self.pose),
            ("log buffer pose_dot", &self.pose_dot),
            ("log buffer pose_d", &self.pose_d),
        ] {
            if b.len() != 4 * samples {
                return Err(Error::Shape {
                    what,
                    expected: 4 * samples,
                    got: b.len(),
                });
            }
        }
        Ok(())
    }
}

#[inline]
fn put(buf: &mut [f64], k: usize, v: &Vector4<f64>) {
    buf[4 * k..4 * k + 4].copy_from_slice(v.as_slice());
}

/// What a finished run reports besides the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSummary {
    /// Periods simulated.
    pub steps: usize,
    /// Logged samples (`steps + 1`).
    pub samples: usize,
    /// Per joint: the number of logged samples at which its command was clipped.
    pub saturation: [u64; N_LIMBS],
    /// Evaluations of the plant's right-hand side.
    pub rhs_evaluations: usize,
}
// --------------------------------------------------------------------------------------------
// The loop
// --------------------------------------------------------------------------------------------

/// The pose the law sees: the plant's own when the angles are exact (or the law needs no pose),
/// else by forward geometry of the measured angles.
#[inline]
fn measured_pose(
    model: &Model,
    needs_pose: bool,
    exact: bool,
    true_pose: &Vector4<f64>,
    theta_m: &Vector4<f64>,
) -> Result<Vector4<f64>> {
    if exact || !needs_pose {
        Ok(*true_pose)
    } else {
        // Forward geometry of the measured angles, warm-started at the true pose (as a real
        // controller warm-starts at its last estimate).
        model.forward_kinematics(theta_m, Some(true_pose), model.params.mode)
    }
}

/// Run one closed-loop simulation from `t0` of the reference for `config.steps` periods,
/// filling `log` (see [`SimLog`]); [`simulate_monitored`] without a monitor.
pub fn simulate<P, L>(
    model: &Model,
    plant: &mut P,
    law: &mut L,
    reference: &CartesianReference<'_>,
    config: &SimConfig,
    log: &mut SimLog<'_>,
) -> Result<SimSummary>
where
    P: Plant + ?Sized,
    L: ControlLaw + ?Sized,
{
    simulate_monitored(
        model,
        plant,
        law,
        reference,
        config,
        log,
        &mut |_, _| Ok(()),
    )
}

/// Run one closed-loop simulation from `t0` of the reference for `config.steps` periods,
/// filling `log` (see [`SimLog`]). `model` is the plant's kinematics (joint reference, error,
/// forward geometry of the measured angles); the law's own model must have its geometry.
///
/// The plant is reset onto the reference (`pose_d(t0) + initial_offset`, `pose_dot_d(t0)`) and
/// the law reset. `monitor(step, t)` is called every `config.monitor_every` periods (e.g. to
/// check for Ctrl-C); its error stops the run and is returned as it is.
///
/// Divergence - a non-finite state, `max_i |e_i| > config.max_error`, an unreachable or
/// singular plant pose, a mass matrix that is not positive definite, a non-finite torque -
/// returns [`Error::Diverged`] with the time and step; the log is filled up to the last good
/// sample. An error in the reference itself (e.g. unreachable) is returned with the step as
/// sample. Errors of the plant or the law that are not divergence pass through.
#[allow(clippy::too_many_arguments)]
pub fn simulate_monitored<P, L>(
    model: &Model,
    plant: &mut P,
    law: &mut L,
    reference: &CartesianReference<'_>,
    config: &SimConfig,
    log: &mut SimLog<'_>,
    monitor: &mut dyn FnMut(usize, f64) -> Result<()>,
) -> Result<SimSummary>
where
    P: Plant + ?Sized,
    L: ControlLaw + ?Sized,
{
    simulate_with(model, plant, law, reference, None, config, log, monitor)
}

/// [`simulate_monitored`] with the joint reference at the samples taken from `joints` (built
/// by `JointTable::new` for this model's geometry, this reference and this period; the
/// results are bit for bit those without it). `Error::Parameter` (key `joints`) if the table
/// belongs to another geometry, period or start time.
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate_with<P, L>(
    model: &Model,
    plant: &mut P,
    law: &mut L,
    reference: &CartesianReference<'_>,
    joints: Option<&JointTable>,
    config: &SimConfig,
    log: &mut SimLog<'_>,
    monitor: &mut dyn FnMut(usize, f64) -> Result<()>,
) -> Result<SimSummary>
where
    P: Plant + ?Sized,
    L: ControlLaw + ?Sized,
{
    let table = prepare(model, law, reference, joints, config)?;
    let samples = config.steps + 1;
    log.check(samples, law.state_len())?;
    let mut sensor = Sensor::new(config.sensor, config.period, config.seed);
    let mut actuator = Actuator::new(config.actuator, config.seed);
    law.reset();
    let t0 = reference.t0();
    let r0 = reference.at(model, t0).map_err(|e| e.at_sample(0))?;
    plant
        .reset(t0, &(r0.pose + config.initial_offset), &r0.pose_dot)
        .map_err(|e| diverged(e, t0, 0))?;
    let parts = Parts {
        model,
        plant,
        law,
        sensor: &mut sensor,
        actuator: &mut actuator,
    };
    run_loop(
        parts,
        reference,
        table,
        config,
        r0,
        Some(log),
        Last::Sampled,
        monitor,
    )
}

/// The checks before a run: the options, the joint table, the law's geometry.
fn prepare<'t, L: ControlLaw + ?Sized>(
    model: &Model,
    law: &L,
    reference: &CartesianReference<'_>,
    joints: Option<&'t JointTable>,
    config: &SimConfig,
) -> Result<&'t [crate::control::Reference]> {
    config.validate(reference)?;
    let table: &[crate::control::Reference] = match joints {
        Some(j) => j.check(model, reference, config.period)?,
        None => &[],
    };
    if let Some(cm) = law.model() {
        check_same_geometry(model, cm)?;
    }
    Ok(table)
}

/// Where a run of [`simulate_cycle`] starts.
#[derive(Clone, Copy, Debug)]
pub enum Start<'s> {
    /// As [`simulate`]: the plant on the reference (plus `initial_offset`), the law reset,
    /// the sensor and the actuator as built (their first sample initialises them).
    Reference,
    /// From a whole loop state (plant, law, sensor, actuator), e.g. the end of a cycle.
    State(&'s LoopState),
}

/// Run the loop for `config.steps` periods from `start` and return the whole loop state at
/// the last sample, before it is measured (the state a next run would continue from; see
/// [`LoopState`]), with the summary of the periods run. No log is written; the plant and the
/// law are left at that state. With `config.steps` the periods of one cycle of a periodic
/// reference this is the one-cycle map of the periodic loop (`analysis::stability`).
///
/// The same loop as [`simulate`] (the same checks, errors and monitor); from
/// [`Start::Reference`] the states it passes through are those of [`simulate`] bit for bit, and
/// a run from the state it returns continues them as one longer run would: bit for bit when
/// the sample times `t0 + k T` are exact (e.g. `T = 2^-12 s`; otherwise the reference's
/// interpolation weights differ in the last bit), the noises excepted (their generators
/// restart from `config.seed`). `Error::Parameter` (key
/// `state`) for a state of another layout than this loop's ([`StateLayout::of`]).
pub fn simulate_cycle<P, L>(
    model: &Model,
    plant: &mut P,
    law: &mut L,
    reference: &CartesianReference<'_>,
    config: &SimConfig,
    start: Start<'_>,
    monitor: &mut dyn FnMut(usize, f64) -> Result<()>,
) -> Result<(LoopState, SimSummary)>
where
    P: Plant + ?Sized,
    L: ControlLaw + ?Sized,
{
    simulate_cycle_with(model, plant, law, reference, None, config, start, monitor)
}

/// [`simulate_cycle`] with the joint reference at the samples taken from `joints` (as
/// [`simulate_with`]: bit for bit the results without it; the stability analysis builds the
/// table once for its many runs of one cycle).
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate_cycle_with<P, L>(
    model: &Model,
    plant: &mut P,
    law: &mut L,
    reference: &CartesianReference<'_>,
    joints: Option<&JointTable>,
    config: &SimConfig,
    start: Start<'_>,
    monitor: &mut dyn FnMut(usize, f64) -> Result<()>,
) -> Result<(LoopState, SimSummary)>
where
    P: Plant + ?Sized,
    L: ControlLaw + ?Sized,
{
    let table = prepare(model, law, reference, joints, config)?;
    let mut sensor = Sensor::new(config.sensor, config.period, config.seed);
    let mut actuator = Actuator::new(config.actuator, config.seed);
    law.reset();
    let layout = StateLayout::of(law, &sensor, &actuator);
    let t0 = reference.t0();
    let r0 = reference.at(model, t0).map_err(|e| e.at_sample(0))?;
    let (pose, pose_dot) = match start {
        Start::Reference => (r0.pose + config.initial_offset, r0.pose_dot),
        Start::State(x) => {
            if x.layout != layout || x.x.len() != layout.len() {
                return Err(param(
                    "state",
                    x.x.len() as f64,
                    "the loop state has another layout than this loop's (law, sensor or \
                     actuator state of other options)",
                ));
            }
            check_finite("state", &x.x)?;
            law.load_state(x.law());
            sensor.load_state(x.sensor());
            actuator.load_state(x.actuator(), x.clipped);
            (x.pose(), x.pose_dot())
        }
    };
    plant
        .reset(t0, &pose, &pose_dot)
        .map_err(|e| diverged(e, t0, 0))?;
    let summary = run_loop(
        Parts {
            model,
            plant: &mut *plant,
            law: &mut *law,
            sensor: &mut sensor,
            actuator: &mut actuator,
        },
        reference,
        table,
        config,
        r0,
        None,
        Last::Unmeasured,
        monitor,
    )?;
    let s = plant.state();
    let state = LoopState::save(layout, &s.pose, &s.pose_dot, law, &sensor, &actuator);
    Ok((state, summary))
}

/// The parts of one run.
struct Parts<'a, P: Plant + ?Sized, L: ControlLaw + ?Sized> {
    model: &'a Model,
    plant: &'a mut P,
    law: &'a mut L,
    sensor: &'a mut Sensor,
    actuator: &'a mut Actuator,
}

/// What the loop does at its last sample.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Last {
    /// Measure, command and log it (a simulation's last row).
    Sampled,
    /// Stop before measuring it (the loop state is that at the start of the next period).
    Unmeasured,
}

/// The one sampled-data loop: samples `0..=config.steps` from the plant, law, sensor and
/// actuator as they are (set up by the caller), the reference at sample 0 `r0`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn run_loop<P, L>(
    parts: Parts<'_, P, L>,
    reference: &CartesianReference<'_>,
    table: &[crate::control::Reference],
    config: &SimConfig,
    r0: crate::control::Reference,
    mut log: Option<&mut SimLog<'_>>,
    last: Last,
    monitor: &mut dyn FnMut(usize, f64) -> Result<()>,
) -> Result<SimSummary>
where
    P: Plant + ?Sized,
    L: ControlLaw + ?Sized,
{
    let Parts {
        model,
        plant,
        law,
        sensor,
        actuator,
    } = parts;
    let samples = config.steps + 1;
    let period = config.period;
    let exact = config.sensor.exact_angles();
    let needs_pose = law.needs_pose();
    let law_width = law.state_len();
    let t0 = reference.t0();
    for k in 0..samples {
        let t = t0 + k as f64 * period;
        if k > 0 && k % config.monitor_every == 0 {
            monitor(k, t)?;
        }
        let s = plant.state();
        let r = if k == 0 {
            r0
        } else if k < table.len() {
            table[k]
        } else {
            reference.at(model, t).map_err(|e| e.at_sample(k))?
        };
        let mut emax = 0.0f64;
        for i in 0..N_LIMBS {
            let e = wrap_angle(s.theta[i] - r.theta[i]).abs();
            // NaN sticks: once a limb's error is NaN, no later finite one replaces it.
            if !(e <= emax) || emax.is_nan() {
                emax = if emax.is_nan() { emax } else { e };
            }
        }
        if !(emax <= config.max_error) {
            // A law that is stable but asks for more than the actuators give loses track
            // with its torque at the limit: name that (torque saturation), not instability.
            let reason = if actuator.last_clipped.iter().any(|&c| c) {
                "torque saturation: the actuators were at their torque limit when the joint \
                 error max_i |theta_i - theta_d,i| [rad] exceeded max_error (the motion or \
                 the gains ask for more torque than limits.torque_max)"
            } else {
                "the joint error max_i |theta_i - theta_d,i| [rad] exceeded max_error"
            };
            return Err(Error::Diverged {
                time: t,
                step: k,
                value: emax,
                reason,
            });
        }
        if k == config.steps && last == Last::Unmeasured {
            break;
        }
        let (theta_m, theta_dot_m) = sensor.measure(k, &s.theta, &s.theta_dot);
        let cfg = if exact { plant.configuration() } else { None };
        let pose_m = measured_pose(model, needs_pose, exact, &s.pose, &theta_m)
            .map_err(|e| diverged(e, t, k))?;
        let input = ControlInput {
            t,
            period,
            sample: true,
            state: JointState {
                pose: pose_m,
                theta: theta_m,
                theta_dot: theta_dot_m,
            },
            configuration: cfg,
            saturated: actuator.last_clipped,
        };
        let cmd = law.command(&input, &r).map_err(|e| diverged(e, t, k))?;
        let applied = actuator.apply(&cmd);
        if !applied.iter().all(|v| v.is_finite()) {
            return Err(Error::Diverged {
                time: t,
                step: k,
                value: applied.amax(),
                reason: "the controller's torque is not finite",
            });
        }

        if let Some(log) = log.as_deref_mut() {
            log.t[k] = t;
            put(log.theta, k, &s.theta);
            put(log.theta_dot, k, &s.theta_dot);
            put(log.theta_d, k, &r.theta);
            put(log.theta_dot_d, k, &r.theta_dot);
            put(log.theta_ddot_d, k, &r.theta_ddot);
            put(log.tau, k, &applied);
            put(log.pose, k, &s.pose);
            put(log.pose_dot, k, &s.pose_dot);
            put(log.pose_d, k, &r.pose);
            if law_width > 0 && !log.law_state.is_empty() {
                law.save_state(&mut log.law_state[k * law_width..(k + 1) * law_width]);
            }
        }
        if k == config.steps {
            break;
        }

        if !config.continuous {
            plant
                .step(t, period, &applied)
                .map_err(|e| diverged(e, t, k))?;
            continue;
        }
        // Continuous time: the law at every stage (exact rates, quantised angles, the held
        // noise); the first stage is the sample just computed.
        let mut first = true;
        let mut reference_error: Option<Error> = None;
        let saturated = actuator.last_clipped;
        let mut torque = |sp: &StagePoint<'_>| -> Result<Vector4<f64>> {
            if first {
                first = false;
                return Ok(applied);
            }
            let r = reference.at(model, sp.t).inspect_err(|e| {
                reference_error = Some(*e);
            })?;
            let st = &sp.state;
            let theta_m = sensor.quantise(&st.theta);
            let pose_m = measured_pose(model, needs_pose, exact, &st.pose, &theta_m)
                .map_err(|e| diverged(e, sp.t, k))?;
            let input = ControlInput {
                t: sp.t,
                period,
                sample: false,
                state: JointState {
                    pose: pose_m,
                    theta: theta_m,
                    theta_dot: st.theta_dot,
                },
                configuration: if exact { Some(sp.configuration) } else { None },
                saturated,
            };
            let cmd = law.command(&input, &r).map_err(|e| diverged(e, sp.t, k))?;
            Ok(actuator.stage(&cmd))
        };
        let res = plant.step_continuous(t, period, &mut torque);
        if let Err(e) = res {
            return Err(match reference_error {
                Some(re) => re.at_sample(k),
                None => diverged(e, t, k),
            });
        }
    }
    Ok(SimSummary {
        steps: config.steps,
        samples,
        saturation: actuator.saturation,
        rhs_evaluations: plant.rhs_evaluations(),
    })
}
