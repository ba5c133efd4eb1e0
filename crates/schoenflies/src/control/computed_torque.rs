//! Computed torque (paper Eq. 24-25): `tau = M(theta) u + C(theta, theta_dot) theta_dot + G(theta)
//! + f(theta, theta_dot)`, `u = theta_ddot_d - k_p e - k_d e_dot`, with the controller's own model.
//!
//! Gains in 1/s^2 and 1/s: with a perfect model every joint error obeys
//! `e_ddot + k_d e_dot + k_p e = 0`.

use nalgebra::Vector4;

use super::{
    tracking_error, ControlInput, ControlLaw, ControllerModel, GainSpec, LawSpec, Reference,
};
use crate::error::Result;
use crate::kinematics::Model;

/// The paper's gains (Eq. 27): `k_p` [1/s^2], `k_D` [1/s] and `lambda` [N m] of the friction
/// term; the defaults of `computed_torque` and `pid_computed_torque` in every interface.
pub const PAPER_GAINS: [GainSpec; 3] = [
    GainSpec::optional("kp", "1/s^2", 955.0),
    GainSpec::optional("kd", "1/s", 1000.0),
    GainSpec::optional("lam", "N m", 0.5),
];

/// The registration of `computed_torque`.
pub(super) const SPEC: LawSpec = LawSpec {
    name: "computed_torque",
    short: "ct",
    title: "computed torque",
    summary: "M (theta_ddot_d - kp e - kd e_dot) + C theta_dot + G + f (Eq. 24-25)",
    model_based: true,
    friction: super::Compensation::Paper,
    gains: &PAPER_GAINS,
    options: &[],
    build: |g, m, _| {
        Ok(Box::new(ComputedTorque::new(
            g.get(0),
            g.get(1),
            with_lambda(m, g.get(2)),
        )))
    },
};

/// `m` with its friction compensation's `lambda` set to `lam`.
pub(super) fn with_lambda(m: &ControllerModel, lam: f64) -> ControllerModel {
    let mut m = *m;
    m.friction.lambda = lam;
    m
}

/// Computed torque, Eq. 24-25 (no state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComputedTorque {
    /// `k_p` [1/s^2].
    pub kp: f64,
    /// `k_d` [1/s].
    pub kd: f64,
    /// The controller's model.
    pub model: ControllerModel,
}

impl ComputedTorque {
    /// The law with gains `kp` [1/s^2], `kd` [1/s] (unchecked: use [`super::build`]).
    pub fn new(kp: f64, kd: f64, model: ControllerModel) -> ComputedTorque {
        ComputedTorque { kp, kd, model }
    }

    /// The command with an extra term `v` added to `u` [rad/s^2] (integral action).
    #[inline]
    pub(super) fn command_plus(
        &self,
        input: &ControlInput<'_>,
        r: &Reference,
        v: &Vector4<f64>,
    ) -> Result<Vector4<f64>> {
        let (e, e_dot) = tracking_error(&input.state, r);
        let (d, f) = self.model.terms(input)?;
        let u = r.theta_ddot - self.kp * e - self.kd * e_dot + v;
        Ok(d.m * u + d.c + d.g + f)
    }
}

impl ControlLaw for ComputedTorque {
    fn name(&self) -> &'static str {
        SPEC.name
    }

    #[inline]
    fn command(&mut self, input: &ControlInput<'_>, r: &Reference) -> Result<Vector4<f64>> {
        self.command_plus(input, r, &Vector4::zeros())
    }

    fn needs_pose(&self) -> bool {
        true
    }

    fn model(&self) -> Option<&Model> {
        Some(&self.model.model)
    }
}
