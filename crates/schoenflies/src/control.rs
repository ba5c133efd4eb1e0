//! Joint-space controllers (paper Eq. 24-25; DESIGN §3) with per-joint torque saturation.
//!
//! Every law works on the tracking error `e = theta - theta_d`, `e_dot = theta_dot - theta_dot_d`
//! (Eq. 25; `e` wrapped into `(-pi, pi]`) with scalar gains `K_p = k_p I_4`, `K_D = k_d I_4`:
//!
//! - [`Law::ComputedTorque`] (Eq. 24-25): `tau = M(theta) u + C(theta, theta_dot) theta_dot + G(theta) + f`,
//!   `u = theta_ddot_d - k_p e - k_d e_dot`, with the controller's own [`MassModel`] and
//!   friction compensation `f` (a [`Friction`], e.g. the paper's `lambda (sin theta - sin theta_dot)`).
//!   Gains in 1/s^2 and 1/s: with a perfect model every joint error obeys
//!   `e_ddot + k_d e_dot + k_p e = 0`.
//! - [`Law::Pd`]: `tau = -k_p e - k_d e_dot` (no model; gains in N m/rad and N m s/rad).
//! - [`Law::PdGravity`]: `tau = -k_p e - k_d e_dot + G(theta) + f(theta, theta_dot)`.
//! - [`Law::PdFeedforward`]: `tau = tau_id(theta_d, theta_dot_d, theta_ddot_d) - k_p e - k_d e_dot`
//!   with `tau_id` the controller model's inverse dynamics (Eq. 23) along the reference.
//!
//! The command is then clipped to `+/- torque_max` per joint ([`Controller::saturate`]).
//! Nothing here allocates.

use std::f64::consts::{PI, TAU};

use nalgebra::{Matrix4, Vector4};

use crate::dynamics::{Friction, MassModel};
use crate::error::{Error, Result};
use crate::jacobian::Jacobians;
use crate::kinematics::{LoopGeometry, Model};
use crate::params::N_LIMBS;

/// Which control law a [`Controller`] applies (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Law {
    /// Computed torque, Eq. 24-25.
    ComputedTorque,
    /// Independent-joint PD, no model.
    Pd,
    /// PD plus gravity (and friction) compensation at the measured state.
    PdGravity,
    /// PD plus the inverse dynamics of the reference (feedforward).
    PdFeedforward,
}

impl Law {
    /// `"computed_torque"`, `"pd"`, `"pd_gravity"`, `"pd_feedforward"`.
    pub fn name(self) -> &'static str {
        match self {
            Law::ComputedTorque => "computed_torque",
            Law::Pd => "pd",
            Law::PdGravity => "pd_gravity",
            Law::PdFeedforward => "pd_feedforward",
        }
    }

    /// Inverse of [`Law::name`].
    pub fn from_name(s: &str) -> Option<Law> {
        match s {
            "computed_torque" => Some(Law::ComputedTorque),
            "pd" => Some(Law::Pd),
            "pd_gravity" => Some(Law::PdGravity),
            "pd_feedforward" => Some(Law::PdFeedforward),
            _ => None,
        }
    }

    /// True if the law evaluates its model at the measured state (needs the measured pose).
    pub fn needs_state_model(self) -> bool {
        matches!(self, Law::ComputedTorque | Law::PdGravity)
    }
}

/// A measured (or true) joint state with the platform pose consistent with `theta`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    /// Platform pose `(x, y, z, phi)` [m, m, m, rad] consistent with `theta`
    /// (only read by the laws with a model at the measured state).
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

/// An immutable controller: law, gains, its own model and the torque limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controller {
    /// The control law.
    pub law: Law,
    /// `k_p` (1/s^2 for computed torque, N m/rad for the PD laws).
    pub kp: f64,
    /// `k_d` (1/s for computed torque, N m s/rad for the PD laws).
    pub kd: f64,
    /// The controller's mass model (unused by [`Law::Pd`]).
    pub mass: MassModel,
    /// The controller's friction compensation, incl. the paper's `lambda` term
    /// (unused by [`Law::Pd`]).
    pub friction: Friction,
    /// Per-joint torque limit [N m] (> 0; `f64::INFINITY` = none).
    pub torque_max: [f64; N_LIMBS],
}

fn gain(key: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::Parameter {
            key,
            limb: None,
            value,
            reason: "must be finite and >= 0",
        })
    }
}

/// Wrap an angle difference into `(-pi, pi]`.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let mut x = a % TAU;
    if x <= -PI {
        x += TAU;
    } else if x > PI {
        x -= TAU;
    }
    x
}

impl Controller {
    /// A validated controller: `kp`, `kd` finite and >= 0 (`Error::Parameter` with key `kp` /
    /// `kd`), the friction's `lambda` finite and >= 0 (key `lam`), every torque limit > 0 (key
    /// `torque_limits`, with the limb).
    pub fn new(
        law: Law,
        kp: f64,
        kd: f64,
        mass: MassModel,
        friction: Friction,
        torque_max: [f64; N_LIMBS],
    ) -> Result<Controller> {
        gain("kp", kp)?;
        gain("kd", kd)?;
        gain("lam", friction.lambda)?;
        for (i, &t) in torque_max.iter().enumerate() {
            if !(t > 0.0) {
                return Err(Error::Parameter {
                    key: "torque_limits",
                    limb: Some(i),
                    value: t,
                    reason: "a torque limit must be > 0 (infinity for none)",
                });
            }
        }
        Ok(Controller {
            law,
            kp,
            kd,
            mass,
            friction,
            torque_max,
        })
    }

    /// The paper's controller (Eq. 24-25, 27): computed torque with the lumped model, the
    /// `lambda (sin theta - sin theta_dot)` compensation, limits `params.limits.torque_max`.
    pub fn paper(model: &Model, kp: f64, kd: f64, lambda: f64) -> Result<Controller> {
        Controller::new(
            Law::ComputedTorque,
            kp,
            kd,
            MassModel::lumped(&model.params),
            Friction::paper(lambda),
            model.params.limits.torque_max,
        )
    }

    /// The unsaturated command [N m] (see the module docs). `geo` and `jac` must belong to
    /// `(state.pose, state.theta)`; pass them when already computed (the simulation does),
    /// or use [`Controller::command`].
    #[inline]
    pub fn command_with(
        &self,
        model: &Model,
        geo: &LoopGeometry,
        jac: &Jacobians,
        state: &JointState,
        reference: &Reference,
    ) -> Result<Vector4<f64>> {
        let e = Vector4::from_fn(|i, _| wrap_angle(state.theta[i] - reference.theta[i]));
        let e_dot = state.theta_dot - reference.theta_dot;
        let pd = -self.kp * e - self.kd * e_dot;
        Ok(match self.law {
            Law::Pd => pd,
            Law::ComputedTorque => {
                let d = model.assemble(&self.mass, geo, jac, &state.theta_dot);
                let u = reference.theta_ddot + pd;
                d.m * u + d.c + d.g + self.friction.torque(&state.theta, &state.theta_dot)
            }
            Law::PdGravity => {
                let d = model.assemble(&self.mass, geo, jac, &state.theta_dot);
                pd + d.g + self.friction.torque(&state.theta, &state.theta_dot)
            }
            Law::PdFeedforward => {
                let cfg = crate::config::Configuration::from_consistent(
                    model,
                    &reference.pose,
                    &reference.theta,
                )?;
                let ff = model.inverse_dynamics(
                    &self.mass,
                    &self.friction,
                    &cfg,
                    &reference.theta_dot,
                    &reference.theta_ddot,
                );
                ff + pd
            }
        })
    }

    /// The unsaturated command [N m], computing the loop geometry and Jacobians of `state`
    /// (only for the laws that need them). `SingularityError` if `state` is singular.
    pub fn command(
        &self,
        model: &Model,
        state: &JointState,
        reference: &Reference,
    ) -> Result<Vector4<f64>> {
        let geo = model.loop_geometry(&state.pose, &state.theta);
        let jac = if self.law.needs_state_model() {
            model.jacobians_of(&geo, &state.pose)?
        } else {
            // Not read by the other laws.
            Jacobians {
                jx: Matrix4::zeros(),
                jtheta: Vector4::zeros(),
                jx_inv: Matrix4::zeros(),
                j: Matrix4::zeros(),
            }
        };
        self.command_with(model, &geo, &jac, state, reference)
    }

    /// Clip `tau` to `+/- torque_max` per joint; `counts[i]` is incremented for every joint
    /// that was clipped. A NaN component stays NaN (the caller's divergence check sees it).
    #[inline]
    pub fn saturate(&self, tau: &Vector4<f64>, counts: &mut [u64; N_LIMBS]) -> Vector4<f64> {
        Vector4::from_fn(|i, _| {
            let lim = self.torque_max[i];
            if tau[i] > lim {
                counts[i] += 1;
                lim
            } else if tau[i] < -lim {
                counts[i] += 1;
                -lim
            } else {
                tau[i]
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;

    fn setup() -> (Model, JointState, Reference) {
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

    #[test]
    fn on_the_reference_computed_torque_is_inverse_dynamics() {
        let (model, state, r) = setup();
        let c = Controller::paper(&model, 955.0, 1000.0, 0.5).unwrap();
        let tau = c.command(&model, &state, &r).unwrap();
        let cfg = crate::config::Configuration::new(&model, &state.pose, &state.theta).unwrap();
        let id =
            model.inverse_dynamics(&c.mass, &c.friction, &cfg, &state.theta_dot, &r.theta_ddot);
        assert!((tau - id).amax() < 1e-12);
        // PD + feedforward equals it on the reference too; PD gives zero.
        let ff = Controller {
            law: Law::PdFeedforward,
            ..c
        };
        assert!((ff.command(&model, &state, &r).unwrap() - id).amax() < 1e-12);
        let pd = Controller { law: Law::Pd, ..c };
        assert_eq!(pd.command(&model, &state, &r).unwrap(), Vector4::zeros());
    }

    #[test]
    fn pd_law_and_wrapping() {
        let (model, mut state, r) = setup();
        let c = Controller::new(
            Law::Pd,
            10.0,
            2.0,
            MassModel::lumped(&model.params),
            Friction::none(),
            [5.0; N_LIMBS],
        )
        .unwrap();
        state.theta[0] += 0.1 + TAU;
        state.theta_dot[1] -= 0.5;
        let tau = c.command(&model, &state, &r).unwrap();
        assert!((tau[0] + 1.0).abs() < 1e-9, "{tau}");
        assert!((tau[1] - 1.0).abs() < 1e-12);
        let mut n = [0; N_LIMBS];
        let s = c.saturate(&Vector4::new(6.0, -7.0, 1.0, 5.0), &mut n);
        assert_eq!(s, Vector4::new(5.0, -5.0, 1.0, 5.0));
        assert_eq!(n, [1, 1, 0, 0]);
    }

    #[test]
    fn gains_are_validated() {
        let p = RobotParams::prototype();
        let mm = MassModel::lumped(&p);
        let lim = p.limits.torque_max;
        let key = |r: Result<Controller>| match r {
            Err(Error::Parameter { key, .. }) => key,
            other => panic!("{other:?}"),
        };
        let f = Friction::none();
        assert_eq!(key(Controller::new(Law::Pd, -1.0, 1.0, mm, f, lim)), "kp");
        assert_eq!(
            key(Controller::new(Law::Pd, 1.0, f64::NAN, mm, f, lim)),
            "kd"
        );
        let bad = Friction::paper(f64::INFINITY);
        assert_eq!(key(Controller::new(Law::Pd, 1.0, 1.0, mm, bad, lim)), "lam");
        let l0 = [1.0, 0.0, 1.0, 1.0];
        assert_eq!(
            key(Controller::new(Law::Pd, 1.0, 1.0, mm, f, l0)),
            "torque_limits"
        );
        assert!(Controller::new(Law::Pd, 0.0, 0.0, mm, f, [f64::INFINITY; 4]).is_ok());
        for law in [
            Law::ComputedTorque,
            Law::Pd,
            Law::PdGravity,
            Law::PdFeedforward,
        ] {
            assert_eq!(Law::from_name(law.name()), Some(law));
        }
    }
}
