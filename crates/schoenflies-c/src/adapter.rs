//! The one seam between the ABI and the core's control and simulation API.
//!
//! Everything the C functions need from `schoenflies::control` and `schoenflies::sim` goes
//! through here: building a law from a [`ControllerSpec`], one control step, and a stepping
//! plant. The rest of the crate never names a core controller or plant type, so a change of
//! the core's control API is confined to this file.
//!
//! On the current core API the law is the closed `schoenflies::Controller` (immutable,
//! `command(&self)`); the state a real-time caller needs (warm start of the forward geometry,
//! the last time, saturation counters) is kept by [`ControlStep`]. The plant reproduces the
//! core loop's task-space RK4 step for step (`sim.rs`: `plant_point`, `plant_accel` and the
//! sampled-mode stage sequence), so a loop closed through the ABI gives `sf.simulate`'s
//! torques.

use nalgebra::Vector4;
use schoenflies::dynamics::solve_mass;
use schoenflies::sim::Plant;
use schoenflies::{
    Controller, Error, Friction, Jacobians, JointState, Law, LoopGeometry, MassModel, Model,
    Reference, N_LIMBS,
};

use crate::spec::{ControllerSpec, PlantSpec};
use crate::status::{CError, CResult};

fn mass_model(params: &schoenflies::RobotParams, name: &str) -> MassModel {
    match name {
        "rigid" => MassModel::rigid(params, Default::default()),
        _ => MassModel::lumped(params),
    }
}

/// A control law with the state one real-time step needs.
#[derive(Clone, Copy, Debug)]
pub struct ControlStep {
    model: Model,
    law: Controller,
    /// Pose of the previous step: the warm start of the forward geometry.
    last_pose: Option<Vector4<f64>>,
    last_t: Option<f64>,
    saturation: [u64; N_LIMBS],
}

impl ControlStep {
    /// Build the law of `spec` for `model` (the gains checked by the core: `Error::Parameter`
    /// names `kp`, `kd`, `lam`, `torque_limits` with the limb).
    pub fn new(model: &Model, spec: &ControllerSpec) -> CResult<ControlStep> {
        let law = Law::from_name(spec.law).expect("spec names a known law");
        let mut params = model.params;
        if let Some(p) = spec.payload {
            params.mass.payload = p;
        }
        let mass = mass_model(&params, spec.model);
        let friction = match spec.friction {
            "paper" => Friction::paper(spec.lam),
            "params" => Friction::from_params(&params.friction, spec.lam),
            _ => Friction::none(),
        };
        let limits = spec.torque_limits.unwrap_or(params.limits.torque_max);
        // `lam` is validated even where the friction choice ignores it.
        Controller::new(
            law,
            spec.kp,
            spec.kd,
            mass,
            Friction::paper(spec.lam),
            limits,
        )?;
        let law = Controller::new(law, spec.kp, spec.kd, mass, friction, limits)?;
        Ok(ControlStep {
            model: *model,
            law,
            last_pose: None,
            last_t: None,
            saturation: [0; N_LIMBS],
        })
    }

    /// The robot this law was built for.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Forget the warm start and the clock, zero the saturation counters.
    pub fn reset(&mut self) {
        self.last_pose = None;
        self.last_t = None;
        self.saturation = [0; N_LIMBS];
    }

    /// Per joint, the number of steps whose command was clipped.
    pub fn saturation(&self) -> [u64; N_LIMBS] {
        self.saturation
    }

    /// One control step: the saturated torque [N m] for measured `theta` [rad], `theta_dot`
    /// [rad/s] and the Cartesian reference at `t` [s]. The joint reference comes from
    /// `Model::joint_reference`, the measured pose (laws with a model at the measured state)
    /// from forward geometry warm-started at the previous step's pose (the reference pose at
    /// the first step). Nothing allocates; on error the state is unchanged.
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
        finite4("theta", theta)?;
        finite4("theta_dot", theta_dot)?;
        finite4("pose_d", pose_d)?;
        finite4("pose_dot_d", pose_dot_d)?;
        finite4("pose_ddot_d", pose_ddot_d)?;
        let m = &self.model;
        let mode = m.params.mode;
        let [th_d, thd_d, thdd_d] = m.joint_reference(pose_d, pose_dot_d, pose_ddot_d, mode)?;
        let reference = Reference {
            pose: *pose_d,
            pose_dot: *pose_dot_d,
            theta: th_d,
            theta_dot: thd_d,
            theta_ddot: thdd_d,
        };
        let needs_pose = self.law.law.needs_state_model();
        let pose = if needs_pose {
            let guess = self.last_pose.unwrap_or(*pose_d);
            m.forward_kinematics(theta, Some(&guess), mode)?
        } else {
            m.home
        };
        let state = JointState {
            pose,
            theta: *theta,
            theta_dot: *theta_dot,
        };
        let cmd = self.law.command(m, &state, &reference)?;
        let mut counts = self.saturation;
        let tau = self.law.saturate(&cmd, &mut counts);
        finite4("the law's torque tau", &tau)?;
        self.saturation = counts;
        if needs_pose {
            self.last_pose = Some(pose);
        }
        self.last_t = Some(t);
        Ok(tau)
    }
}

/// The plant state at one point: joints by inverse geometry, Jacobians (as `sim.rs`).
struct PlantPoint {
    theta: Vector4<f64>,
    theta_dot: Vector4<f64>,
    geo: LoopGeometry,
    jac: Jacobians,
}

/// A simulated machine (the core's task-space plant) stepped one control period at a time
/// under a held torque.
#[derive(Clone, Copy, Debug)]
pub struct SimPlant {
    model: Model,
    plant: Plant,
    substeps: usize,
    pose: Vector4<f64>,
    pose_dot: Vector4<f64>,
    t: f64,
    /// Periods stepped since construction.
    steps: usize,
}

fn point(
    model: &Model,
    pose: &Vector4<f64>,
    pose_dot: &Vector4<f64>,
) -> schoenflies::Result<PlantPoint> {
    for (c, &v) in pose.iter().chain(pose_dot.iter()).enumerate() {
        if !v.is_finite() {
            return Err(Error::NonFinite {
                what: "plant state (pose, pose_dot)",
                component: c,
                value: v,
                sample: Default::default(),
            });
        }
    }
    let theta = model.inverse_kinematics(pose, model.params.mode)?;
    let geo = model.loop_geometry(pose, &theta);
    let jac = model.jacobians_of(&geo, pose)?;
    let theta_dot = (jac.jx * pose_dot).component_div(&jac.jtheta);
    Ok(PlantPoint {
        theta,
        theta_dot,
        geo,
        jac,
    })
}

impl SimPlant {
    /// A plant of `spec` at `pose` [m, m, m, rad] moving at `pose_dot` [m/s, rad/s].
    pub fn new(
        model: &Model,
        spec: &PlantSpec,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
    ) -> CResult<SimPlant> {
        let mut params = model.params;
        if let Some(p) = spec.payload {
            params.mass.payload = p;
        }
        let plant = Plant {
            mass: mass_model(&params, spec.model),
            friction: match spec.friction {
                "params" => Friction::from_params(&params.friction, 0.0),
                _ => Friction::none(),
            },
        };
        finite4("pose", pose)?;
        finite4("pose_dot", pose_dot)?;
        point(model, pose, pose_dot)?;
        Ok(SimPlant {
            model: *model,
            plant,
            substeps: spec.substeps,
            pose: *pose,
            pose_dot: *pose_dot,
            t: 0.0,
            steps: 0,
        })
    }

    /// `(pose, pose_dot, theta, theta_dot)` of the current state.
    pub fn state(&self) -> CResult<[Vector4<f64>; 4]> {
        let p = point(&self.model, &self.pose, &self.pose_dot)?;
        Ok([self.pose, self.pose_dot, p.theta, p.theta_dot])
    }

    /// Simulated time since construction [s].
    pub fn time(&self) -> f64 {
        self.t
    }

    fn accel(
        &self,
        pose: &Vector4<f64>,
        p: &PlantPoint,
        tau: &Vector4<f64>,
    ) -> schoenflies::Result<Vector4<f64>> {
        let d = self
            .model
            .assemble(&self.plant.mass, &p.geo, &p.jac, &p.theta_dot);
        let rhs = tau - d.c - d.g - self.plant.friction.torque(&p.theta, &p.theta_dot);
        let theta_ddot = solve_mass(&d.m, &rhs, pose)?;
        let beta = self.model.bias(&p.geo, &p.theta_dot, &d.pose_dot);
        Ok(p.jac.j * theta_ddot + p.jac.jx_inv * beta)
    }

    fn deriv(
        &self,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        tau: &Vector4<f64>,
    ) -> schoenflies::Result<Vector4<f64>> {
        let p = point(&self.model, pose, pose_dot)?;
        self.accel(pose, &p, tau)
    }

    /// Integrate one period [s] under the held torque `tau` [N m] (classical RK4, `substeps`
    /// steps). A plant leaving its valid region gives `Error::Diverged` with the time and the
    /// state is left at the start of the period.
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
        let h = period / self.substeps as f64;
        let (mut pose, mut pose_dot) = (self.pose, self.pose_dot);
        for j in 0..self.substeps {
            let ts = self.t + j as f64 * h;
            let fail = |e: Error| CError::Core(diverged(e, ts, self.steps));
            let k1v = pose_dot;
            let k1a = self.deriv(&pose, &pose_dot, tau).map_err(fail)?;
            let (p2, v2) = (pose + 0.5 * h * k1v, pose_dot + 0.5 * h * k1a);
            let k2v = v2;
            let k2a = self.deriv(&p2, &v2, tau).map_err(fail)?;
            let (p3, v3) = (pose + 0.5 * h * k2v, pose_dot + 0.5 * h * k2a);
            let k3v = v3;
            let k3a = self.deriv(&p3, &v3, tau).map_err(fail)?;
            let (p4, v4) = (pose + h * k3v, pose_dot + h * k3a);
            let k4v = v4;
            let k4a = self.deriv(&p4, &v4, tau).map_err(fail)?;
            pose += (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            pose_dot += (h / 6.0) * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
            if !(pose.iter().chain(pose_dot.iter()).all(|v| v.is_finite())) {
                return Err(CError::Core(Error::Diverged {
                    time: ts + h,
                    step: self.steps,
                    value: f64::NAN,
                    reason: "the plant state is not finite",
                }));
            }
        }
        // The state is valid at the end of the period (checked before it is committed).
        point(&self.model, &pose, &pose_dot)
            .map_err(|e| CError::Core(diverged(e, self.t + period, self.steps)))?;
        self.pose = pose;
        self.pose_dot = pose_dot;
        self.t += period;
        self.steps += 1;
        Ok(())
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

/// A plant-side error as `Error::Diverged` at `time` in period `step`.
fn diverged(e: Error, time: f64, step: usize) -> Error {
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
        other => return other,
    };
    Error::Diverged {
        time,
        step,
        value,
        reason,
    }
}
