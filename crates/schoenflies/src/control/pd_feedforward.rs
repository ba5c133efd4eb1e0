//! PD plus feedforward: `tau = tau_id(theta_d, theta_dot_d, theta_ddot_d) - k_p e - k_d e_dot`
//! with `tau_id` the controller model's inverse dynamics (Eq. 23) along the reference
//! (gains in N m/rad, N m s/rad).

use nalgebra::Vector4;

use super::computed_torque::with_lambda;
use super::pd_gravity::MODEL_PD_GAINS;
use super::{tracking_error, ControlInput, ControlLaw, ControllerModel, LawSpec, Reference};
use crate::error::Result;
use crate::kinematics::Model;

/// The registration of `pd_feedforward`.
pub(super) const SPEC: LawSpec = LawSpec {
    name: "pd_feedforward",
    short: "pdff",
    title: "PD + feedforward",
    summary: "tau_id(reference) - kp e - kd e_dot",
    model_based: true,
    friction: super::Compensation::None,
    gains: MODEL_PD_GAINS,
    options: &[],
    build: |g, m, _| {
        Ok(Box::new(PdFeedforward {
            kp: g.get(0),
            kd: g.get(1),
            model: with_lambda(m, g.get(2)),
        }))
    },
};

/// PD + inverse-dynamics feedforward along the reference (no state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdFeedforward {
    /// `k_p` [N m/rad].
    pub kp: f64,
    /// `k_d` [N m s/rad].
    pub kd: f64,
    /// The controller's model.
    pub model: ControllerModel,
}

impl ControlLaw for PdFeedforward {
    fn name(&self) -> &'static str {
        SPEC.name
    }

    #[inline]
    fn command(&mut self, input: &ControlInput<'_>, r: &Reference) -> Result<Vector4<f64>> {
        let (e, e_dot) = tracking_error(&input.state, r);
        let m = &self.model;
        let cfg = crate::config::Configuration::from_consistent(&m.model, &r.pose, &r.theta)?;
        let ff = m.model.inverse_dynamics(
            m.mass_at(input.t, input.period),
            &m.friction,
            &cfg,
            &r.theta_dot,
            &r.theta_ddot,
        );
        Ok(ff - self.kp * e - self.kd * e_dot)
    }

    fn needs_reference_pose(&self) -> bool {
        true
    }

    fn model(&self) -> Option<&Model> {
        Some(&self.model.model)
    }
}
