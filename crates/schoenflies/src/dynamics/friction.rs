//! Joint friction and the paper's unmodeled-error term (Eq. 23; DESIGN §3).
//!
//! `f_i(theta, theta_dot) = viscous_i w_i + coulomb_i tanh(w_i / velocity_scale)
//!                        + lambda (sin theta_i - sin theta_dot_i)`, `w = theta_dot`.
//!
//! `f` enters on the torque side as in Eq. 23: `tau = M theta_ddot + C theta_dot + G + f`.
//! The last term is DESIGN's reading of the garbled Eq. 23, `f = lambda (sin theta - sin theta_dot)`;
//! it is not a dissipative friction law (it is not zero at rest), only a shape the paper's
//! controller compensates with the gain `lambda`.

use nalgebra::Vector4;

use crate::mode::N_LIMBS;
use crate::params::FrictionParams;

/// Per-joint friction / unmodeled-torque law. Built from the plant's parameters or, for a
/// controller, from its own guess.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Friction {
    /// Viscous coefficient per joint [N m s/rad].
    pub viscous: [f64; N_LIMBS],
    /// Coulomb torque per joint [N m].
    pub coulomb: [f64; N_LIMBS],
    /// Speed of the tanh smoothing of the Coulomb term [rad/s] (> 0).
    pub velocity_scale: f64,
    /// `lambda` of Eq. 23 [N m].
    pub lambda: f64,
}

impl Friction {
    /// No friction, no unmodeled term.
    pub fn none() -> Friction {
        Friction {
            viscous: [0.0; N_LIMBS],
            coulomb: [0.0; N_LIMBS],
            velocity_scale: 1.0,
            lambda: 0.0,
        }
    }

    /// Viscous + smooth Coulomb friction of `params` plus the Eq. 23 term with gain `lambda`.
    pub fn from_params(params: &FrictionParams, lambda: f64) -> Friction {
        Friction {
            viscous: params.viscous,
            coulomb: params.coulomb,
            velocity_scale: params.velocity_scale,
            lambda,
        }
    }

    /// Only the paper's term `lambda (sin theta_i - sin theta_dot_i)` (the controller's `f` of Eq. 24).
    pub fn paper(lambda: f64) -> Friction {
        Friction {
            lambda,
            ..Friction::none()
        }
    }

    /// `f(theta, theta_dot)` [N m], the torque the actuators must supply on top of
    /// `M theta_ddot + C theta_dot + G`.
    #[inline]
    pub fn torque(&self, theta: &Vector4<f64>, theta_dot: &Vector4<f64>) -> Vector4<f64> {
        if self.lambda == 0.0 {
            return self.torque_sin(theta, theta_dot);
        }
        let (sin, _) = crate::fastmath::sin_cos4(&[theta[0], theta[1], theta[2], theta[3]]);
        self.torque_sin(&Vector4::from(sin), theta_dot)
    }

    /// [`Friction::torque`] from `sin theta` instead of `theta` (the only way the angles enter).
    #[inline]
    pub(crate) fn torque_sin(
        &self,
        sin_theta: &Vector4<f64>,
        theta_dot: &Vector4<f64>,
    ) -> Vector4<f64> {
        // Term by term over the four joints (each loop vectorises; the sines of the rates in
        // one four-lane call).
        let mut f = [0.0f64; N_LIMBS];
        for i in 0..N_LIMBS {
            f[i] = self.viscous[i] * theta_dot[i];
        }
        if self.coulomb.iter().any(|&c| c != 0.0) {
            let inv_scale = 1.0 / self.velocity_scale;
            for i in 0..N_LIMBS {
                f[i] += self.coulomb[i] * crate::fastmath::tanh(theta_dot[i] * inv_scale);
            }
        }
        if self.lambda != 0.0 {
            let w = [theta_dot[0], theta_dot[1], theta_dot[2], theta_dot[3]];
            let (sin_w, _) = crate::fastmath::sin_cos4(&w);
            for i in 0..N_LIMBS {
                f[i] += self.lambda * (sin_theta[i] - sin_w[i]);
            }
        }
        Vector4::from(f)
    }

    /// True if every coefficient is zero (the law adds nothing).
    pub fn is_none(&self) -> bool {
        self.lambda == 0.0
            && self.viscous.iter().all(|&v| v == 0.0)
            && self.coulomb.iter().all(|&v| v == 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;

    #[test]
    fn law_by_hand() {
        let p = RobotParams::prototype();
        let f = Friction::from_params(&p.friction, 0.5);
        let th = Vector4::new(0.1, -0.2, 0.3, 0.0);
        let w = Vector4::new(1.0, -0.01, 0.0, 2.0);
        let t = f.torque(&th, &w);
        let fp = &p.friction;
        for i in 0..N_LIMBS {
            let want = fp.viscous[i] * w[i]
                + fp.coulomb[i] * (w[i] / fp.velocity_scale).tanh()
                + 0.5 * (th[i].sin() - w[i].sin());
            assert!((t[i] - want).abs() < 1e-15);
        }
        assert_eq!(Friction::none().torque(&th, &w), Vector4::zeros());
        assert!(Friction::none().is_none());
        assert!(!Friction::paper(0.5).is_none());
    }
}
