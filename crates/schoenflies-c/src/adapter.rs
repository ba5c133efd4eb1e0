//! The one seam between the ABI and the core's control and simulation API.
//!
//! Everything the C functions need from `schoenflies::control` and `schoenflies::sim` goes
//! through here: building a law from a [`ControllerSpec`] by the core's registry
//! (`control::build`, a stateful `ControlLaw`), one control step, and a stepping plant (the
//! core's `TaskSpacePlant` behind its `Plant` trait). The rest of the crate never names a core
//! controller or plant type.
//!
//! The law's state lives in the law (integrators); what a real-time caller needs around it
//! (warm start of the forward geometry, the actuator's clip flags for anti-windup, saturation
//! counters) is kept by the core's `sim::ControllerStep`, the same as `_core.Controller`'s;
//! [`ControlStep`] adds the control period and the clock of the ABI.

use nalgebra::Vector4;
use schoenflies::control::{self, ControllerModel};
use schoenflies::sim::{ControllerStep, Plant, TaskSpacePlant};
use schoenflies::{Error, MassModelKind, Model, N_LIMBS};

use crate::spec::{ControllerSpec, PlantSpec};
use crate::status::{CError, CResult};

/// A control law with the state one real-time step needs around it: the core's
/// [`ControllerStep`] (warm starts, clip flags, counters), its control period and the time of
/// the last step (the ABI refuses a step back in time).
pub struct ControlStep {
    inner: ControllerStep,
    period: f64,
    last_t: Option<f64>,
}

impl ControlStep {
    /// Build the law of `spec` for `model` by the core's registry (the gains checked there:
    /// `Error::Parameter` names `kp`, `kd`, `ki`, `lam`, ...; the torque limits by the
    /// actuator's check).
    pub fn new(model: &Model, spec: &ControllerSpec) -> CResult<ControlStep> {
        let rigid = spec.model == MassModelKind::Rigid;
        let cmodel = ControllerModel::new(model, spec.payload, rigid, spec.friction)?;
        let torque_max = spec.torque_limits.unwrap_or(model.params.limits.torque_max);
        let gains: Vec<(&str, f64)> = spec.gains().collect();
        let law = control::build_with(spec.law, &gains, &cmodel, &spec.options)?;
        Ok(ControlStep {
            inner: ControllerStep::new(law, model, torque_max)?,
            // The spec's rate, else the robot's drive (the one conversion: sim::drive).
            period: spec
                .control_rate
                .map_or_else(|| model.params.drive.period(), |r| 1.0 / r),
            last_t: None,
        })
    }

    /// The robot this law was built for.
    pub fn model(&self) -> &Model {
        self.inner.model()
    }

    /// Reset the law (integrators), forget the warm start and the clock, zero the counters.
    pub fn reset(&mut self) {
        self.inner.reset();
        self.last_t = None;
    }

    /// Per joint, the number of steps whose command was clipped.
    pub fn saturation(&self) -> [u64; N_LIMBS] {
        self.inner.saturation()
    }

    /// One control step (see `sf_controller_step`). Nothing allocates. On an error before the
    /// law ran the state is unchanged; a law that fails keeps whatever state it had.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t: f64,
        theta: &Vector4<f64>,
        theta_dot: &Vector4<f64>,
        pose_d: &Vector4<f64>,
        pose_dot_d: &Vector4<f64>,
        pose_ddot_d: &Vector4<f64>,
    ) -> CResult<Vector4<f64>> {
        if !t.is_finite() || self.last_t.is_some_and(|p| t < p) {
            return Err(CError::Time {
                arg: "t",
                value: t,
                previous: self.last_t.unwrap_or(f64::NAN),
            });
        }
        let tau = self.inner.step_cartesian(
            t,
            self.period,
            theta,
            theta_dot,
            pose_d,
            pose_dot_d,
            pose_ddot_d,
        )?;
        self.last_t = Some(t);
        Ok(tau)
    }
}

/// A simulated machine (the core's task-space plant) stepped one control period at a time
/// under a held torque.
#[derive(Clone, Debug)]
pub struct SimPlant {
    plant: TaskSpacePlant,
    t: f64,
    steps: usize,
}

impl SimPlant {
    /// A plant of `spec` at `pose` [m, m, m, rad] moving at `pose_dot` [m/s, rad/s].
    pub fn new(
        model: &Model,
        spec: &PlantSpec,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
    ) -> CResult<SimPlant> {
        finite4("pose", pose)?;
        finite4("pose_dot", pose_dot)?;
        let loaded = match spec.payload {
            Some(p) => model.with_payload(p, "payload")?,
            None => *model,
        };
        // The core's run options build the plant (mass model, friction, substeps) of the
        // loaded robot, as for `schoenflies.simulate`.
        let mut plant = spec.options.plant(model, Some(&loaded))?;
        // The initial state is the caller's input: its own error (unreachable, singular), not
        // a divergence.
        model.jacobians(pose, model.params.mode)?;
        plant.reset(0.0, pose, pose_dot)?;
        Ok(SimPlant {
            plant,
            t: 0.0,
            steps: 0,
        })
    }

    /// `(pose, pose_dot, theta, theta_dot)` of the current state.
    pub fn state(&self) -> CResult<[Vector4<f64>; 4]> {
        let s = self.plant.state();
        Ok([s.pose, s.pose_dot, s.theta, s.theta_dot])
    }

    /// Simulated time since construction [s].
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Integrate one period [s] under the held torque `tau` [N m]. A plant leaving its valid
    /// region gives `Error::Diverged` with the time; the state is then left at the start of
    /// the period.
    pub fn step(&mut self, tau: &Vector4<f64>, period: f64) -> CResult<()> {
        if !(period > 0.0) || !period.is_finite() {
            return Err(CError::Core(Error::Parameter {
                key: "period",
                limb: None,
                value: period,
                reason: "the control period [s] must be finite and > 0",
            }));
        }
        finite4("tau", tau)?;
        let before = self.plant.clone();
        match self.plant.step(self.t, period, tau) {
            Ok(()) => {
                self.t += period;
                self.steps += 1;
                Ok(())
            }
            Err(e) => {
                self.plant = before;
                Err(CError::Core(match e {
                    Error::Diverged {
                        time,
                        value,
                        reason,
                        ..
                    } => Error::Diverged {
                        time,
                        step: self.steps,
                        value,
                        reason,
                    },
                    other => other,
                }))
            }
        }
    }
}

/// `Error::NonFinite` naming `what` and the first bad component.
#[inline]
pub fn finite4(what: &'static str, v: &Vector4<f64>) -> CResult<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(c) => Err(CError::Core(Error::NonFinite {
            what,
            component: c,
            value: v[c],
            sample: Default::default(),
        })),
    }
}
