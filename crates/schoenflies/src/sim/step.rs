//! One control step outside the simulation loop: a law of the registry called by a real-time
//! caller (the C ABI's `sf_controller_step`) or from Python (`_core.Controller.torque`), with
//! the state such a step needs around the law: the forward-geometry warm starts of the
//! measured and the reference pose, the actuator's clip flags of the previous step (for
//! anti-windup) and the saturation counters. Both bindings only convert their arguments.
//!
//! Nothing allocates in a step.

use nalgebra::Vector4;

use super::actuator::{self, ActuatorConfig};
use crate::control::{ControlInput, ControlLaw, JointState, Reference};
use crate::error::{check_finite, Error, Result};
use crate::kinematics::Model;
use crate::params::N_LIMBS;

/// The reference of one step in joint space; `pose` the platform pose of `theta` if known
/// (else it is found by forward geometry when the law evaluates its model along the reference).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReference {
    /// `theta_d` [rad].
    pub theta: Vector4<f64>,
    /// `theta_dot_d` [rad/s].
    pub theta_dot: Vector4<f64>,
    /// `theta_ddot_d` [rad/s^2].
    pub theta_ddot: Vector4<f64>,
    /// `pose_d` [m, m, m, rad] (checked to be the configuration of `theta`), if known.
    pub pose: Option<Vector4<f64>>,
    /// `pose_dot_d` [m/s, rad/s] (zero if unknown; no built-in law reads it).
    pub pose_dot: Vector4<f64>,
}

/// A control law with the state one step outside the simulation loop needs around it.
pub struct ControllerStep {
    law: Box<dyn ControlLaw + Send>,
    model: Model,
    torque_max: [f64; N_LIMBS],
    last_pose: Option<Vector4<f64>>,
    last_pose_d: Option<Vector4<f64>>,
    clipped: [bool; N_LIMBS],
    saturation: [u64; N_LIMBS],
}

impl ControllerStep {
    /// `law`, built for `model`, its commands clipped at `torque_max` [N m] (each > 0;
    /// infinity for none: `Error::Parameter` `torque_limits` with the limb otherwise).
    pub fn new(
        law: Box<dyn ControlLaw + Send>,
        model: &Model,
        torque_max: [f64; N_LIMBS],
    ) -> Result<ControllerStep> {
        ActuatorConfig::limited(torque_max).validate(false)?;
        Ok(ControllerStep {
            law,
            model: *model,
            torque_max,
            last_pose: None,
            last_pose_d: None,
            clipped: [false; N_LIMBS],
            saturation: [0; N_LIMBS],
        })
    }

    /// The robot the law was built for.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The torque limits [N m].
    pub fn torque_max(&self) -> &[f64; N_LIMBS] {
        &self.torque_max
    }

    /// Per joint, the number of steps whose command was clipped.
    pub fn saturation(&self) -> [u64; N_LIMBS] {
        self.saturation
    }

    /// Reset the law (integrators), forget the warm starts and the clip flags, zero the
    /// counters.
    pub fn reset(&mut self) {
        self.law.reset();
        self.last_pose = None;
        self.last_pose_d = None;
        self.clipped = [false; N_LIMBS];
        self.saturation = [0; N_LIMBS];
    }

    /// The saturated torque [N m] of one step at time `t` [s] (a stateful law integrates over
    /// `period` [s], `>= 0`) from the measured `theta` [rad], `theta_dot` [rad/s], the measured
    /// `pose` if known (checked to be the configuration of `theta`; else forward geometry,
    /// warm-started at the previous step's, if the law evaluates its model at the measured
    /// state; the first step starts at `r.pose` if known, else at home) and the reference `r`.
    ///
    /// Errors: a non-finite input (`Error::NonFinite` naming it), a given pose that is not the
    /// configuration of its angles (`Error::Inconsistent`; for `r.pose` `Error::Parameter`
    /// `pose_d`), forward geometry failing, the law's own errors, and a non-finite command
    /// from finite inputs (`Error::Overflow`, blaming the largest rate input or the gains).
    /// On an error the step's state is unchanged (a law that fails keeps its own).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t: f64,
        period: f64,
        theta: &Vector4<f64>,
        theta_dot: &Vector4<f64>,
        pose: Option<&Vector4<f64>>,
        r: &StepReference,
    ) -> Result<Vector4<f64>> {
        if !t.is_finite() {
            return Err(Error::Parameter {
                key: "t",
                limb: None,
                value: t,
                reason: "the time [s] must be finite",
            });
        }
        if !(period.is_finite() && period >= 0.0) {
            return Err(Error::Parameter {
                key: "period",
                limb: None,
                value: period,
                reason: "the control period [s] must be finite and >= 0",
            });
        }
        for (what, v) in [
            ("theta", theta),
            ("theta_dot", theta_dot),
            ("theta_d", &r.theta),
            ("theta_dot_d", &r.theta_dot),
            ("theta_ddot_d", &r.theta_ddot),
            ("pose_dot_d", &r.pose_dot),
        ] {
            check_finite(what, v.as_slice())?;
        }
        let m = &self.model;
        let mode = m.params.mode;
        let needs_pose = self.law.needs_pose();
        let needs_pose_d = self.law.needs_reference_pose();
        let pose = match pose {
            Some(p) => {
                m.check_consistent(p, theta)?;
                *p
            }
            None if needs_pose => {
                let guess = self.last_pose.or(r.pose).unwrap_or(m.home);
                m.forward_kinematics(theta, Some(&guess), mode)?
            }
            None => m.home,
        };
        let pose_d = match &r.pose {
            Some(p) => {
                check_finite("pose_d", p.as_slice())?;
                m.check_consistent(p, &r.theta).map_err(|e| match e {
                    Error::Inconsistent {
                        limb, difference, ..
                    } => Error::Parameter {
                        key: "pose_d",
                        limb: Some(limb.0),
                        value: difference,
                        reason: "pose_d and theta_d are not one configuration: the loop of \
                                 that limb misses closure by that much [m] (tolerance 1e-7 m)",
                    },
                    other => other,
                })?;
                *p
            }
            None if needs_pose_d => {
                let guess = self.last_pose_d.unwrap_or(m.home);
                m.forward_kinematics(&r.theta, Some(&guess), mode)?
            }
            None => m.home,
        };
        let reference = Reference {
            pose: pose_d,
            pose_dot: r.pose_dot,
            theta: r.theta,
            theta_dot: r.theta_dot,
            theta_ddot: r.theta_ddot,
        };
        let input = ControlInput {
            t,
            period,
            sample: true,
            state: JointState {
                pose,
                theta: *theta,
                theta_dot: *theta_dot,
            },
            configuration: None,
            saturated: self.clipped,
        };
        let cmd = self.law.command(&input, &reference)?;
        if let Some(component) = cmd.iter().position(|x| !x.is_finite()) {
            // Finite inputs, a non-finite torque: the largest of the rate inputs, or (modest
            // rates) the gains times the errors overflowed.
            let cause = [
                ("theta_dot", theta_dot.amax()),
                ("theta_dot_d", r.theta_dot.amax()),
                ("theta_ddot_d", r.theta_ddot.amax()),
            ]
            .into_iter()
            .fold(("theta_dot", -1.0), |a, b| if b.1 > a.1 { b } else { a });
            return Err(Error::Overflow {
                what: "controller torque",
                cause: if cause.1 < 1e100 { "gains" } else { cause.0 },
                component,
                sample: Default::default(),
            });
        }
        let mut counts = self.saturation;
        let tau = actuator::saturate(&self.torque_max, &cmd, &mut counts);
        for i in 0..N_LIMBS {
            self.clipped[i] = counts[i] != self.saturation[i];
        }
        self.saturation = counts;
        if needs_pose {
            self.last_pose = Some(pose);
        }
        if needs_pose_d {
            self.last_pose_d = Some(pose_d);
        }
        Ok(tau)
    }

    /// [`ControllerStep::step`] for a Cartesian reference `pose_d` [m, m, m, rad],
    /// `pose_dot_d` [m/s, rad/s], `pose_ddot_d` [m/s^2, rad/s^2] (the joint reference by the
    /// robot's exact inverse kinematics, in its working mode).
    #[allow(clippy::too_many_arguments)]
    pub fn step_cartesian(
        &mut self,
        t: f64,
        period: f64,
        theta: &Vector4<f64>,
        theta_dot: &Vector4<f64>,
        pose_d: &Vector4<f64>,
        pose_dot_d: &Vector4<f64>,
        pose_ddot_d: &Vector4<f64>,
    ) -> Result<Vector4<f64>> {
        check_finite("pose_d", pose_d.as_slice())?;
        check_finite("pose_dot_d", pose_dot_d.as_slice())?;
        check_finite("pose_ddot_d", pose_ddot_d.as_slice())?;
        let m = &self.model;
        let [th, thd, thdd] = m.joint_reference(pose_d, pose_dot_d, pose_ddot_d, m.params.mode)?;
        let r = StepReference {
            theta: th,
            theta_dot: thd,
            theta_ddot: thdd,
            pose: Some(*pose_d),
            pose_dot: *pose_dot_d,
        };
        self.step(t, period, theta, theta_dot, None, &r)
    }
}
