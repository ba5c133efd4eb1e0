//! Plants: the simulated machine behind one trait, [`Plant`] (state; step over one control
//! period under a torque).
//!
//! The built-in [`TaskSpacePlant`] (the rigid or the lumped mass model with friction) keeps its
//! state in **task space**, `x = (pose, pose_dot)`: the joint state follows in closed form
//! (`theta = IK(pose)`, `theta_dot = J_theta^-1 J_x pose_dot`), the forward dynamics give
//! `theta_ddot`, and `pose_ddot = J theta_ddot + J_x^-1 beta`. No iterative forward geometry runs
//! in the integrator. It is integrated by classical RK4 with `substeps` fixed steps per period
//! (one RK4 body, [`TaskSpacePlant::rk4`]), so the torque discontinuities of a zero-order hold
//! fall on step boundaries and every step integrates a smooth right-hand side.
//!
//! The payload may follow a [`PayloadSchedule`](crate::PayloadSchedule)
//! ([`TaskSpacePlant::with_schedule`]): the mass model jumps between precomputed ones
//! ([`ScheduledMass`], one per breakpoint), the state does not. Each RK4 substep holds the
//! mass in force at its start: a jump takes effect at the first substep boundary at or after
//! its instant (`dynamics::payload`'s module docs, `docs/payload.md`).
//!
//! Other plants (MuJoCo through the Python bindings, a C callback) implement [`Plant`] with
//! [`Plant::step`] only; they run every sensor and actuator option, but not the continuous-time
//! controller (which needs the torque at every integrator stage).

use nalgebra::Vector4;

use crate::config::{Configuration, Kinematics};
use crate::dynamics::{solve_mass, Friction, MassModel, ScheduledMass};
use crate::error::{check_finite, Error, Result};
use crate::kinematics::Model;

/// The state of a plant at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Joint angles [rad].
    pub theta: Vector4<f64>,
    /// Joint rates [rad/s].
    pub theta_dot: Vector4<f64>,
    /// Platform pose [m, m, m, rad].
    pub pose: Vector4<f64>,
    /// Platform pose rate [m/s, rad/s].
    pub pose_dot: Vector4<f64>,
}

/// The plant's quantities at one integrator stage (continuous-time control).
#[derive(Clone, Copy, Debug)]
pub struct StagePoint<'a> {
    /// Stage time [s].
    pub t: f64,
    /// State at the stage.
    pub state: PlantState,
    /// The configuration of the stage state (pose, theta, loop geometry, Jacobians).
    pub configuration: &'a Configuration,
}

/// A simulated machine.
pub trait Plant {
    /// Assemble the machine at `pose` [m, m, m, rad] moving with `pose_dot` [m/s, rad/s], at
    /// time `t` [s].
    fn reset(&mut self, t: f64, pose: &Vector4<f64>, pose_dot: &Vector4<f64>) -> Result<()>;

    /// The current state.
    fn state(&self) -> PlantState;

    /// The configuration of the current state, if the plant has it exactly (the controller
    /// then skips its own forward geometry and Jacobians).
    fn configuration(&self) -> Option<&Configuration> {
        None
    }

    /// Advance from `t` by `period` [s] holding `tau` [N m]. A failure of the machine (non-finite
    /// state, unreachable or singular pose, ...) is returned as an error; the loop reports it as
    /// [`Error::Diverged`] at the time of the failure.
    fn step(&mut self, t: f64, period: f64, tau: &Vector4<f64>) -> Result<()>;

    /// Advance from `t` by `period` with the torque evaluated at every integrator stage by
    /// `torque(stage)` (continuous-time control). The default refuses: a plant stepped once per
    /// period has no stages.
    fn step_continuous(
        &mut self,
        _t: f64,
        _period: f64,
        _torque: &mut dyn FnMut(&StagePoint<'_>) -> Result<Vector4<f64>>,
    ) -> Result<()> {
        Err(Error::Invalid {
            key: "control_rate",
            limb: None,
            reason: "this plant is stepped once per control period: continuous-time control \
                     (the torque at every integrator stage) needs a built-in plant",
        })
    }

    /// Evaluations of the right-hand side so far (0 if the plant does not count them).
    fn rhs_evaluations(&self) -> usize {
        0
    }
}

impl<P: Plant + ?Sized> Plant for Box<P> {
    fn reset(&mut self, t: f64, pose: &Vector4<f64>, pose_dot: &Vector4<f64>) -> Result<()> {
        (**self).reset(t, pose, pose_dot)
    }
    fn state(&self) -> PlantState {
        (**self).state()
    }
    fn configuration(&self) -> Option<&Configuration> {
        (**self).configuration()
    }
    fn step(&mut self, t: f64, period: f64, tau: &Vector4<f64>) -> Result<()> {
        (**self).step(t, period, tau)
    }
    fn step_continuous(
        &mut self,
        t: f64,
        period: f64,
        torque: &mut dyn FnMut(&StagePoint<'_>) -> Result<Vector4<f64>>,
    ) -> Result<()> {
        (**self).step_continuous(t, period, torque)
    }
    fn rhs_evaluations(&self) -> usize {
        (**self).rhs_evaluations()
    }
}

/// The kinematics of a task-space state in the RK4 body: its configuration (a sample, the
/// state the plant reports, or a stage the controller sees), or only what the dynamics read
/// (a stage under a held torque, which no one sees: the joint angles' `atan2` is skipped).
#[derive(Clone, Copy, Debug)]
enum Kin {
    Configured(Configuration),
    Dynamics(Kinematics),
}

impl Kin {
    #[inline]
    fn kinematics(&self) -> &Kinematics {
        match self {
            Kin::Configured(cfg) => cfg.kinematics(),
            Kin::Dynamics(kin) => kin,
        }
    }

    #[inline]
    fn configuration(&self) -> Option<&Configuration> {
        match self {
            Kin::Configured(cfg) => Some(cfg),
            Kin::Dynamics(_) => None,
        }
    }
}

/// The plant's joint-side quantities at a task-space state.
#[derive(Clone, Copy, Debug)]
struct Point {
    kin: Kin,
    theta_dot: Vector4<f64>,
}

/// The torque of an RK4 body: held over the period (a zero-order hold) or evaluated at every
/// stage by the controller.
enum Torque<F> {
    Held(Vector4<f64>),
    AtStages(F),
}

/// The built-in plant: a mass model and friction integrated in task space by RK4.
#[derive(Clone, Debug)]
pub struct TaskSpacePlant {
    model: Model,
    /// Mass model of the plant (without a schedule; with one, the schedule's models are used,
    /// [`TaskSpacePlant::mass_over`]).
    pub mass: MassModel,
    /// The payload schedule's mass models, if the payload follows one.
    schedule: Option<ScheduledMass>,
    /// Friction of the plant.
    pub friction: Friction,
    substeps: usize,
    pose: Vector4<f64>,
    pose_dot: Vector4<f64>,
    point: Option<Point>,
    rhs: usize,
}

/// Map a plant-side error to `Diverged` at `time` (the loop fills in the step).
pub(crate) fn diverged(e: Error, time: f64, step: usize) -> Error {
    let (reason, value) = match e {
        Error::Unreachable { discriminant, .. } => (
            "the plant pose is unreachable (a limb's loop cannot close)",
            discriminant,
        ),
        Error::Singular { measure, .. } => ("the plant reached a singularity", measure),
        Error::NotPositiveDefinite { .. } => {
            ("the plant mass matrix is not positive definite", f64::NAN)
        }
        Error::NonFinite { value, .. } => ("the plant state is not finite", value),
        Error::Overflow { .. } => (
            "the plant dynamics overflowed (runaway state)",
            f64::INFINITY,
        ),
        Error::NoConvergence { residual, .. } => (
            "forward geometry of the measured angles did not converge",
            residual,
        ),
        Error::WrongMode { .. } => ("the measured angles left the working mode", f64::NAN),
        Error::Diverged {
            time,
            value,
            reason,
            ..
        } => {
            return Error::Diverged {
                time,
                step,
                value,
                reason,
            }
        }
        other => return other,
    };
    Error::Diverged {
        time,
        step,
        value,
        reason,
    }
}

/// Most RK4 substeps per control period (beyond, shorten the period instead): bounds the
/// work between two checks for Ctrl-C.
pub const MAX_SUBSTEPS: usize = 1000;

impl TaskSpacePlant {
    /// A plant of `model`'s kinematics with the given mass model and friction, `substeps` RK4
    /// steps per control period (>= 1, key `substeps`). Call [`Plant::reset`] before stepping.
    /// The mass model must be `model`'s ([`MassModel::check_for`], key `plant`).
    pub fn new(
        model: &Model,
        mass: MassModel,
        friction: Friction,
        substeps: usize,
    ) -> Result<Self> {
        if substeps == 0 || substeps > MAX_SUBSTEPS {
            return Err(super::param(
                "substeps",
                substeps as f64,
                "must be between 1 and 1000 RK4 steps per control period",
            ));
        }
        mass.check_for(model, "plant")?;
        let f = &friction;
        let bad = f
            .viscous
            .iter()
            .chain(f.coulomb.iter())
            .any(|x| !(x.is_finite() && *x >= 0.0));
        // velocity_scale a normal number: 1 / velocity_scale must not overflow.
        if bad || !(f.velocity_scale.is_finite() && f.velocity_scale >= f64::MIN_POSITIVE) {
            return Err(super::param(
                "plant_friction",
                f64::NAN,
                "viscous and Coulomb coefficients must be finite and >= 0 (negative friction \
                 feeds energy in), velocity_scale finite and > 0 (a normal number)",
            ));
        }
        if !(f.lambda.is_finite() && f.lambda >= 0.0) {
            return Err(super::param(
                "plant_friction",
                f.lambda,
                "lambda must be finite and >= 0",
            ));
        }
        Ok(TaskSpacePlant {
            model: *model,
            mass,
            friction,
            substeps,
            schedule: None,
            pose: model.home,
            pose_dot: Vector4::zeros(),
            point: None,
            rhs: 0,
        })
    }

    /// The rigid model (slender distal rods) with the parameters' viscous + Coulomb friction,
    /// one RK4 step per period.
    pub fn rigid(model: &Model) -> TaskSpacePlant {
        TaskSpacePlant::new(
            model,
            MassModel::rigid(model, Default::default()),
            Friction::from_params(&model.params.friction, 0.0),
            1,
        )
        .expect("the parameters' friction is validated")
    }

    /// The lumped model of the paper with the parameters' friction, one RK4 step per period.
    pub fn lumped(model: &Model) -> TaskSpacePlant {
        TaskSpacePlant::new(
            model,
            MassModel::lumped(model),
            Friction::from_params(&model.params.friction, 0.0),
            1,
        )
        .expect("the parameters' friction is validated")
    }

    /// The plant's kinematics and parameters.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// RK4 steps per period.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// This plant with its payload following `schedule`'s mass models (one per breakpoint,
    /// each checked to be this plant's robot's, [`MassModel::check_for`], key `plant_payload`).
    /// The state is kept: the part is at rest relative to the gripper when it is gripped.
    pub fn with_schedule(mut self, schedule: ScheduledMass) -> Result<Self> {
        for m in schedule.models() {
            m.check_for(&self.model, "plant_payload")?;
        }
        self.schedule = Some(schedule);
        Ok(self)
    }

    /// The payload schedule's mass models, if the payload follows one.
    pub fn schedule(&self) -> Option<&ScheduledMass> {
        self.schedule.as_ref()
    }

    /// The mass model held over an integrator step of `h` [s] from `t` [s]: [`Self::mass`]
    /// without a schedule, else the schedule's at the step's start ([`ScheduledMass::at`]).
    #[inline]
    pub fn mass_over(&self, t: f64, h: f64) -> &MassModel {
        match &self.schedule {
            None => &self.mass,
            Some(s) => s.at(t, h),
        }
    }

    /// The point of a task-space state; its configuration (with the joint angles) only if
    /// `configured`.
    #[inline]
    fn point(
        &self,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        configured: bool,
    ) -> Result<Point> {
        check_finite("plant state", pose.as_slice())?;
        check_finite("plant state", pose_dot.as_slice())?;
        let (m, mode) = (&self.model, self.model.params.mode);
        let kin = if configured {
            Kin::Configured(Configuration::at_pose_half_angles(m, pose, mode)?)
        } else {
            Kin::Dynamics(Kinematics::at_pose(m, pose, mode)?)
        };
        let jac = &kin.kinematics().jac;
        let theta_dot = (jac.jx * pose_dot).component_div(&jac.jtheta);
        Ok(Point { kin, theta_dot })
    }

    /// `pose_ddot = J theta_ddot + J_x^-1 beta` with `theta_ddot` from the forward dynamics
    /// (the bias `J_x^-1 beta` is the one the assembly computed).
    #[inline]
    fn accel(
        &self,
        mass: &MassModel,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        p: &Point,
        tau: &Vector4<f64>,
    ) -> Result<Vector4<f64>> {
        let kin = p.kin.kinematics();
        let d = self
            .model
            .assemble_moving(mass, kin, &p.theta_dot, pose_dot);
        let rhs = tau - d.c - d.g - self.friction.torque_sin(&kin.sin_theta, &p.theta_dot);
        let theta_ddot = solve_mass(&d.m, &rhs, pose)?;
        Ok(kin.jac.j * theta_ddot + d.pose_bias)
    }

    /// The one RK4 body: `substeps` classical steps over `[t, t + period]` with the torque
    /// `torque(stage)` at every stage. Errors of the plant become [`Error::Diverged`] at the
    /// time of the failing step; errors of `torque` pass through unchanged.
    #[inline]
    pub fn rk4<F>(&mut self, t: f64, period: f64, torque: F) -> Result<()>
    where
        F: FnMut(&StagePoint<'_>) -> Result<Vector4<f64>>,
    {
        self.rk4_with(t, period, Torque::AtStages(torque))
    }

    /// The RK4 body of [`TaskSpacePlant::rk4`] and of a held torque. Under a held torque the
    /// stage points are not configurations (no joint angles, [`Kin::Dynamics`]); the state
    /// at the end of every step always is.
    #[inline]
    fn rk4_with<F>(&mut self, t: f64, period: f64, mut torque: Torque<F>) -> Result<()>
    where
        F: FnMut(&StagePoint<'_>) -> Result<Vector4<f64>>,
    {
        let h = period / self.substeps as f64;
        let configured = matches!(torque, Torque::AtStages(_));
        if self.point.is_none() {
            let p = self
                .point(&self.pose, &self.pose_dot, true)
                .map_err(|e| diverged(e, t, 0))?;
            self.point = Some(p);
        }
        let (mut pose, mut pose_dot) = (self.pose, self.pose_dot);
        for j in 0..self.substeps {
            debug_assert!(pose == self.pose && pose_dot == self.pose_dot);
            let ts = t + j as f64 * h;
            let fail = |e| diverged(e, ts, 0);
            // The points are used in place (each is about 1 kB): no copies per stage.
            let this = &*self;
            let mass = this.mass_over(ts, h);
            let mut evaluated = 0usize; // right-hand sides evaluated, also when a stage fails
            let stages = (|| -> Result<[Vector4<f64>; 8]> {
                let mut stage = |torque: &mut Torque<F>, ts, pose: &_, pose_dot: &_, q: &Point| {
                    let r = this.stage(mass, torque, ts, pose, pose_dot, q, fail);
                    evaluated += 1;
                    r
                };
                // Set before the loop and after every step.
                let Some(p1) = this.point.as_ref() else {
                    return Err(Error::Diverged {
                        time: ts,
                        step: 0,
                        value: f64::NAN,
                        reason: "the plant has no state",
                    });
                };
                let k1v = pose_dot;
                let k1a = stage(&mut torque, ts, &pose, &pose_dot, p1)?;
                let (p2, v2) = (pose + 0.5 * h * k1v, pose_dot + 0.5 * h * k1a);
                let q2 = this.point(&p2, &v2, configured).map_err(fail)?;
                let k2a = stage(&mut torque, ts + 0.5 * h, &p2, &v2, &q2)?;
                let (p3, v3) = (pose + 0.5 * h * v2, pose_dot + 0.5 * h * k2a);
                let q3 = this.point(&p3, &v3, configured).map_err(fail)?;
                let k3a = stage(&mut torque, ts + 0.5 * h, &p3, &v3, &q3)?;
                let (p4, v4) = (pose + h * v3, pose_dot + h * k3a);
                let q4 = this.point(&p4, &v4, configured).map_err(fail)?;
                let k4a = stage(&mut torque, ts + h, &p4, &v4, &q4)?;
                Ok([k1v, k1a, v2, k2a, v3, k3a, v4, k4a])
            })();
            self.rhs += evaluated;
            let [k1v, k1a, k2v, k2a, k3v, k3a, k4v, k4a] = stages?;
            pose += (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            pose_dot += (h / 6.0) * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
            if !(pose.iter().chain(pose_dot.iter()).all(|v| v.is_finite())) {
                return Err(Error::Diverged {
                    time: ts + h,
                    step: 0,
                    value: f64::NAN,
                    reason: "the plant state is not finite",
                });
            }
            // The next step's (and the next sample's) first stage: always a configuration.
            // The state and its point advance together, substep by substep: after a failure
            // the plant holds the last state it reached, consistent with its point.
            let p = self
                .point(&pose, &pose_dot, true)
                .map_err(|e| diverged(e, ts + h, 0))?;
            self.point = Some(p);
            self.pose = pose;
            self.pose_dot = pose_dot;
        }
        Ok(())
    }

    /// One RK4 stage: the torque at the stage point `q` of `(pose, pose_dot)` and the
    /// acceleration it gives. Errors of the torque pass through, the plant's through `fail`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn stage<F>(
        &self,
        mass: &MassModel,
        torque: &mut Torque<F>,
        ts: f64,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        q: &Point,
        fail: impl Fn(Error) -> Error,
    ) -> Result<Vector4<f64>>
    where
        F: FnMut(&StagePoint<'_>) -> Result<Vector4<f64>>,
    {
        let tau = match torque {
            Torque::Held(tau) => *tau,
            Torque::AtStages(f) => {
                // Stage points are configurations when the torque is evaluated at them.
                let owned;
                let cfg = match q.kin.configuration() {
                    Some(cfg) => cfg,
                    None => {
                        let m = &self.model;
                        owned = Configuration::at_pose_half_angles(m, pose, m.params.mode)
                            .map_err(&fail)?;
                        &owned
                    }
                };
                f(&StagePoint {
                    t: ts,
                    state: PlantState {
                        theta: *cfg.theta(),
                        theta_dot: q.theta_dot,
                        pose: *pose,
                        pose_dot: *pose_dot,
                    },
                    configuration: cfg,
                })?
            }
        };
        self.accel(mass, pose, pose_dot, q, &tau).map_err(fail)
    }
}

impl Plant for TaskSpacePlant {
    fn reset(&mut self, t: f64, pose: &Vector4<f64>, pose_dot: &Vector4<f64>) -> Result<()> {
        self.pose = *pose;
        self.pose_dot = *pose_dot;
        self.rhs = 0;
        self.point = None;
        self.point = Some(
            self.point(pose, pose_dot, true)
                .map_err(|e| diverged(e, t, 0))?,
        );
        Ok(())
    }

    fn state(&self) -> PlantState {
        let (theta, theta_dot) = match &self.point {
            Some(Point {
                kin: Kin::Configured(cfg),
                theta_dot,
            }) => (*cfg.theta(), *theta_dot),
            _ => (Vector4::repeat(f64::NAN), Vector4::repeat(f64::NAN)),
        };
        PlantState {
            theta,
            theta_dot,
            pose: self.pose,
            pose_dot: self.pose_dot,
        }
    }

    fn configuration(&self) -> Option<&Configuration> {
        self.point.as_ref().and_then(|p| p.kin.configuration())
    }

    #[inline]
    fn step(&mut self, t: f64, period: f64, tau: &Vector4<f64>) -> Result<()> {
        self.rk4_with(
            t,
            period,
            Torque::<fn(&StagePoint<'_>) -> Result<Vector4<f64>>>::Held(*tau),
        )
    }

    fn step_continuous(
        &mut self,
        t: f64,
        period: f64,
        torque: &mut dyn FnMut(&StagePoint<'_>) -> Result<Vector4<f64>>,
    ) -> Result<()> {
        self.rk4(t, period, torque)
    }

    fn rhs_evaluations(&self) -> usize {
        self.rhs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;

    #[test]
    fn a_divergence_inside_a_call_leaves_the_last_state_reached() {
        // Four substeps per call and a torque that throws the platform out of reach: the
        // failing call had advanced some substeps; the plant reports the last state it reached,
        // its angles and configuration those of its pose.
        let model = Model::new(RobotParams::prototype()).unwrap();
        let mass = MassModel::rigid(&model, Default::default());
        let mut plant = TaskSpacePlant::new(&model, mass, Friction::none(), 4).unwrap();
        plant.reset(0.0, &model.home, &Vector4::zeros()).unwrap();
        let tau = Vector4::new(40.0, -40.0, 40.0, -40.0);
        let (period, mut before) = (0.004, plant.state());
        let err = (0..10_000)
            .find_map(|k| {
                before = plant.state();
                plant.step(k as f64 * period, period, &tau).err()
            })
            .expect("the torque drives the plant out of reach");
        assert!(matches!(err, Error::Diverged { .. }), "{err}");
        let s = plant.state();
        assert_ne!(
            s.pose, before.pose,
            "the failure came in the call's first substep"
        );
        let theta = model
            .inverse_kinematics(&s.pose, model.params.mode)
            .unwrap();
        assert!((theta - s.theta).amax() < 1e-12, "{theta} vs {}", s.theta);
        assert_eq!(plant.configuration().unwrap().pose(), &s.pose);
    }
}
