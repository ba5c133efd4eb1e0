//! Computed torque with integral action: `u = theta_ddot_d - k_p e - k_d e_dot - k_i z`,
//! `z = integral e dt` [rad s], `tau = M u + C theta_dot + G + f` (as `computed_torque`).
//!
//! With a perfect model every joint error obeys `e''' + k_d e'' + k_p e' + k_i e = 0`: stable
//! for `k_d k_p > k_i` (Routh-Hurwitz). The build refuses `k_i >= k_p k_d`; that condition is
//! necessary, not sufficient: a controller model that is not the plant, a sampled controller, a
//! filter or a delay can make a loop that passes it unstable (e.g. `k_p = 1e4, k_d = 200,
//! k_i = 1e5` on the lumped model grows about x1.2 per cycle). The stability certificate of
//! the periodic loop (`analysis::stability`, `sf.stability`) decides. The integral removes the error a constant (or slowly
//! varying) model mismatch leaves, e.g. a wrong payload or friction.
//!
//! `z` is advanced once per control sample (`z += e T`, forward Euler; in a continuous-time run
//! the stages between samples use the held `z`). Anti-windup: joint `i` stops integrating while
//! its previous command was clipped by the actuator and the new error would drive it further
//! into the limit (conditional integration), and `|z_i| <= integral_limit` [rad s] always.
//! This file was added as docs/architecture.md describes: one file plus its line in `LAWS`
//! (and its Python dataclass).

use nalgebra::Vector4;

use super::computed_torque::{with_lambda, ComputedTorque, PAPER_GAINS};
use super::{tracking_error, ControlInput, ControlLaw, GainSpec, LawSpec, Reference};
use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::params::N_LIMBS;

/// The registration of `pid_computed_torque`.
pub(super) const SPEC: LawSpec = LawSpec {
    name: "pid_computed_torque",
    short: "pidct",
    title: "computed torque with integral action",
    summary: "computed torque with u -= ki integral(e) dt, anti-windup",
    model_based: true,
    friction: super::Compensation::Paper,
    gains: &[
        PAPER_GAINS[0],
        PAPER_GAINS[1],
        GainSpec::optional("ki", "1/s^3", 0.0),
        GainSpec::optional("integral_limit", "rad s", f64::INFINITY),
        PAPER_GAINS[2],
    ],
    options: &[],
    build: |g, m, _| {
        // e''' + kd e'' + kp e' + ki e = 0 (perfect model) is stable iff kd kp > ki
        // (Routh-Hurwitz): refuse a divergent integral gain before the run.
        if g.get(2) > 0.0 && g.get(2) >= g.get(0) * g.get(1) {
            return Err(Error::Parameter {
                key: "ki",
                limb: None,
                value: g.get(2),
                reason: "unstable: needs ki < kp kd [1/s^3] (Routh-Hurwitz for a perfect model: \
                         necessary, not sufficient; check the loop with sf.stability)",
            });
        }
        Ok(Box::new(PidComputedTorque {
            ct: ComputedTorque::new(g.get(0), g.get(1), with_lambda(m, g.get(4))),
            ki: g.get(2),
            integral_limit: g.get(3),
            z: Vector4::zeros(),
        }))
    },
};

/// Computed torque with integral action and anti-windup (state: the error integral).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidComputedTorque {
    /// The computed-torque part (`kp`, `kd`, model).
    pub ct: ComputedTorque,
    /// `k_i` [1/s^3].
    pub ki: f64,
    /// Bound on `|z_i|` [rad s] (may be infinite).
    pub integral_limit: f64,
    /// `z = integral e dt` [rad s].
    pub z: Vector4<f64>,
}

impl ControlLaw for PidComputedTorque {
    fn name(&self) -> &'static str {
        SPEC.name
    }

    #[inline]
    fn command(&mut self, input: &ControlInput<'_>, r: &Reference) -> Result<Vector4<f64>> {
        if input.sample {
            let (e, _) = tracking_error(&input.state, r);
            for i in 0..N_LIMBS {
                let zi = self.z[i] + e[i] * input.period;
                // Conditional integration (clamping): while joint i's last command was clipped,
                // |z_i| may not grow; it may shrink, which unwinds the integral.
                let deeper = input.saturated[i] && zi.abs() > self.z[i].abs();
                if !deeper {
                    self.z[i] = zi.clamp(-self.integral_limit, self.integral_limit);
                }
            }
        }
        let v = -self.ki * self.z;
        self.ct.command_plus(input, r, &v)
    }

    fn reset(&mut self) {
        self.z = Vector4::zeros();
    }

    /// The integral (4 values), none when `ki = 0`: it then has no effect on the command (and,
    /// integrating an error that need not average out, no periodic value).
    fn state_len(&self) -> usize {
        if self.ki == 0.0 {
            0
        } else {
            N_LIMBS
        }
    }

    fn state_names(&self) -> Vec<(String, &'static str)> {
        (1..=self.state_len())
            .map(|i| (format!("law.integral_e_{i}"), "rad s"))
            .collect()
    }

    fn save_state(&self, out: &mut [f64]) {
        if self.state_len() > 0 {
            out.copy_from_slice(self.z.as_slice());
        }
    }

    fn load_state(&mut self, x: &[f64]) {
        if self.state_len() > 0 {
            self.z = Vector4::from_column_slice(x);
        }
    }

    fn needs_pose(&self) -> bool {
        true
    }

    fn model(&self) -> Option<&Model> {
        Some(&self.ct.model.model)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{input, setup};
    use super::super::{build, ControllerModel};
    use super::*;

    #[test]
    fn integrates_per_sample_and_not_deeper_into_saturation() {
        let (model, mut state, r) = setup();
        state.theta[0] += 1e-3;
        state.theta[1] -= 2e-3;
        let cm = ControllerModel::paper(&model, 0.5);
        let gains = [
            ("kp", 955.0),
            ("kd", 1000.0),
            ("ki", 50.0),
            ("integral_limit", 3e-7),
        ];
        let mut law = build("pid_computed_torque", &gains, &cm).unwrap();
        let mut inp = input(state);
        let t0 = law.command(&inp, &r).unwrap();
        // A stage between samples does not advance the integral.
        inp.sample = false;
        assert_eq!(law.command(&inp, &r).unwrap(), t0);
        // Joint 1 clipped: its integral stays; joint 2 integrates on until the limit.
        inp.sample = true;
        inp.saturated = [true, false, false, false];
        let mut pid = PidComputedTorque {
            ct: ComputedTorque::new(955.0, 1000.0, cm),
            ki: 50.0,
            integral_limit: 6e-7,
            z: Vector4::zeros(),
        };
        pid.command(&input(state), &r).unwrap();
        let z1 = pid.z;
        assert!((z1[0] - 1e-3 * 2.5e-4).abs() < 1e-18 && (z1[1] + 2e-3 * 2.5e-4).abs() < 1e-18);
        pid.command(&inp, &r).unwrap();
        assert_eq!(pid.z[0], z1[0]);
        assert!(
            (pid.z[1] + 6e-7).abs() < 1e-18,
            "clamped at the limit: {}",
            pid.z[1]
        );
        pid.reset();
        assert_eq!(pid.z, Vector4::zeros());
    }
}
