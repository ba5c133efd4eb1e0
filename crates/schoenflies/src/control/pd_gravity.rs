//! PD plus gravity (and friction) compensation at the measured state:
//! `tau = -k_p e - k_d e_dot + G(theta) + f(theta, theta_dot)` (gains in N m/rad, N m s/rad).

use nalgebra::Vector4;

use super::computed_torque::with_lambda;
use super::{
    tracking_error, ControlInput, ControlLaw, ControllerModel, GainSpec, LawSpec, Reference,
};
use crate::error::Result;
use crate::kinematics::Model;

/// The gains of the model-based PD laws (`pd_gravity`, `pd_feedforward`): `kp` [N m/rad],
/// `kd` [N m s/rad] (required) and the paper's friction term `lam` [N m] (default 0: these
/// laws compensate no friction by default).
pub(super) const MODEL_PD_GAINS: &[GainSpec] = &[
    GainSpec::required("kp", "N m/rad"),
    GainSpec::required("kd", "N m s/rad"),
    GainSpec::optional("lam", "N m", 0.0),
];

/// The registration of `pd_gravity`.
pub(super) const SPEC: LawSpec = LawSpec {
    name: "pd_gravity",
    short: "pdg",
    title: "PD + gravity",
    summary: "-kp e - kd e_dot + G(theta) + f(theta, theta_dot)",
    model_based: true,
    friction: super::Compensation::None,
    gains: MODEL_PD_GAINS,
    options: &[],
    build: |g, m, _| {
        Ok(Box::new(PdGravity {
            kp: g.get(0),
            kd: g.get(1),
            model: with_lambda(m, g.get(2)),
        }))
    },
};

/// PD + gravity compensation (no state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdGravity {
    /// `k_p` [N m/rad].
    pub kp: f64,
    /// `k_d` [N m s/rad].
    pub kd: f64,
    /// The controller's model.
    pub model: ControllerModel,
}

impl ControlLaw for PdGravity {
    fn name(&self) -> &'static str {
        SPEC.name
    }

    #[inline]
    fn command(&mut self, input: &ControlInput<'_>, r: &Reference) -> Result<Vector4<f64>> {
        let (e, e_dot) = tracking_error(&input.state, r);
        let (d, f) = self.model.terms(input)?;
        Ok(-self.kp * e - self.kd * e_dot + d.g + f)
    }

    fn needs_pose(&self) -> bool {
        true
    }

    fn model(&self) -> Option<&Model> {
        Some(&self.model.model)
    }
}
