//! Independent-joint PD, no model: `tau = -k_p e - k_d e_dot` (gains in N m/rad, N m s/rad).

use nalgebra::Vector4;

use super::{tracking_error, ControlInput, ControlLaw, GainSpec, LawSpec, Reference};
use crate::error::Result;

/// The registration of `pd`.
pub(super) const SPEC: LawSpec = LawSpec {
    name: "pd",
    short: "pd",
    title: "PD",
    summary: "-kp e - kd e_dot (no model)",
    model_based: false,
    friction: super::Compensation::None,
    gains: &[
        GainSpec::required("kp", "N m/rad"),
        GainSpec::required("kd", "N m s/rad"),
    ],
    options: &[],
    build: |g, _, _| {
        Ok(Box::new(Pd {
            kp: g.get(0),
            kd: g.get(1),
        }))
    },
};

/// Independent-joint PD (no state, no model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pd {
    /// `k_p` [N m/rad].
    pub kp: f64,
    /// `k_d` [N m s/rad].
    pub kd: f64,
}

impl ControlLaw for Pd {
    fn name(&self) -> &'static str {
        SPEC.name
    }

    #[inline]
    fn command(&mut self, input: &ControlInput<'_>, r: &Reference) -> Result<Vector4<f64>> {
        let (e, e_dot) = tracking_error(&input.state, r);
        Ok(-self.kp * e - self.kd * e_dot)
    }
}
