//! The actuator between the controller and the plant, the same for every plant:
//! command + torque noise -> saturation -> delay.
//!
//! - noise: white Gaussian torque noise of standard deviation `torque_noise` [N m], drawn per
//!   control sample and held over the period (a disturbance at the motor);
//! - saturation: per-joint clipping to `+/- torque_max` [N m], counted per joint;
//! - delay: the torque computed at `t_k` is applied over `[t_(k+d), t_(k+d+1))` (computation
//!   delay, `d` control samples); the first `d` periods apply the first command.
//!
//! Allocation happens only in [`Actuator::new`] (the delay line).

use nalgebra::Vector4;

use super::noise::Gaussian;
use super::param;
use crate::error::{Error, Result};
use crate::params::N_LIMBS;

/// Options of the actuator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorConfig {
    /// Per-joint torque limit [N m] (> 0; `f64::INFINITY` = none).
    pub torque_max: [f64; N_LIMBS],
    /// Computation delay [control samples] (sampled mode only).
    pub delay: usize,
    /// Standard deviation of the white torque noise [N m] (>= 0).
    pub torque_noise: f64,
}

impl ActuatorConfig {
    /// No limits, no delay, no noise.
    pub fn ideal() -> ActuatorConfig {
        ActuatorConfig {
            torque_max: [f64::INFINITY; N_LIMBS],
            delay: 0,
            torque_noise: 0.0,
        }
    }

    /// Limits `torque_max`, no delay, no noise.
    pub fn limited(torque_max: [f64; N_LIMBS]) -> ActuatorConfig {
        ActuatorConfig {
            torque_max,
            ..ActuatorConfig::ideal()
        }
    }

    /// Check every option; `Error::Parameter` names it (with the limb for a limit).
    pub fn validate(&self, continuous: bool) -> Result<()> {
        for (i, &t) in self.torque_max.iter().enumerate() {
            if !(t > 0.0) {
                return Err(Error::Parameter {
                    key: "torque_limits",
                    limb: Some(i),
                    value: t,
                    reason: "a torque limit must be > 0 (infinity for none)",
                });
            }
        }
        if !(self.torque_noise >= 0.0) || !self.torque_noise.is_finite() {
            return Err(param(
                "torque_noise",
                self.torque_noise,
                "must be finite and >= 0",
            ));
        }
        if self.delay > super::sensor::MAX_DELAY {
            return Err(param(
                "delay",
                self.delay as f64,
                "must be <= 10000 samples",
            ));
        }
        if continuous && self.delay > 0 {
            return Err(param(
                "delay",
                self.delay as f64,
                "a computation delay needs a sampled controller (a control rate)",
            ));
        }
        Ok(())
    }
}

/// Clip `tau` to `+/- torque_max` per joint; `counts[i]` is incremented for every joint that was
/// clipped. A NaN component stays NaN (the caller's finiteness check sees it).
#[inline]
pub fn saturate(
    torque_max: &[f64; N_LIMBS],
    tau: &Vector4<f64>,
    counts: &mut [u64; N_LIMBS],
) -> Vector4<f64> {
    Vector4::from_fn(|i, _| {
        let lim = torque_max[i];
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

/// The actuator's state (see the module docs).
#[derive(Clone, Debug)]
pub struct Actuator {
    config: ActuatorConfig,
    rng: Gaussian,
    noise: Vector4<f64>,
    /// Per joint: number of control samples whose command was clipped.
    pub saturation: [u64; N_LIMBS],
    /// Per joint: whether the last sample's command was clipped.
    pub last_clipped: [bool; N_LIMBS],
    line: Vec<Vector4<f64>>,
    head: usize,
    count: usize,
}

impl Actuator {
    /// An actuator; `seed` seeds the torque noise.
    pub fn new(config: ActuatorConfig, seed: u64) -> Actuator {
        Actuator {
            config,
            rng: Gaussian::new(seed),
            noise: Vector4::zeros(),
            saturation: [0; N_LIMBS],
            last_clipped: [false; N_LIMBS],
            line: vec![Vector4::zeros(); config.delay + 1],
            head: 0,
            count: 0,
        }
    }

    /// The options.
    pub fn config(&self) -> &ActuatorConfig {
        &self.config
    }

    /// Number of values of the actuator's state between two samples: the computed torques
    /// [N m] of the last `delay` samples (see [`Actuator::save_state`]).
    pub fn state_len(&self) -> usize {
        N_LIMBS * self.config.delay
    }

    /// Name and unit of every value of the state, in the order of [`Actuator::save_state`].
    pub fn state_names(&self) -> Vec<(String, &'static str)> {
        (1..=self.config.delay)
            .flat_map(|j| (1..=N_LIMBS).map(move |i| (format!("actuator.delay{j}.tau_{i}"), "N m")))
            .collect()
    }

    /// Write the delay line into `out`: the torques computed 1, 2, .., `delay` samples ago
    /// (saturated) [N m]. The held noise is not state (the stability analysis runs without
    /// noise); the clip flags are [`Actuator::last_clipped`].
    pub fn save_state(&self, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.state_len());
        let n = self.line.len();
        for j in 1..=self.config.delay {
            let v = if self.count == 0 {
                Vector4::zeros()
            } else {
                self.line[(self.head + n - j.min(self.count)) % n]
            };
            out[N_LIMBS * (j - 1)..N_LIMBS * j].copy_from_slice(v.as_slice());
        }
    }

    /// Load a state written by [`Actuator::save_state`] and the clip flags of the last
    /// sample; the saturation counters restart from zero.
    pub fn load_state(&mut self, x: &[f64], clipped: [bool; N_LIMBS]) {
        debug_assert_eq!(x.len(), self.state_len());
        let n = self.line.len();
        for j in 1..=self.config.delay {
            self.line[(n - j) % n] = Vector4::from_column_slice(&x[N_LIMBS * (j - 1)..N_LIMBS * j]);
        }
        self.head = 0;
        self.count = n;
        self.last_clipped = clipped;
        self.saturation = [0; N_LIMBS];
    }

    /// The torque applied over the coming period for the command `cmd` computed at this
    /// control sample: noise drawn (and held), saturation counted, delay applied.
    #[inline]
    pub fn apply(&mut self, cmd: &Vector4<f64>) -> Vector4<f64> {
        if self.config.torque_noise > 0.0 {
            let s = self.config.torque_noise;
            self.noise = Vector4::from_fn(|_, _| s * self.rng.normal());
        }
        let before = self.saturation;
        let computed = saturate(
            &self.config.torque_max,
            &(cmd + self.noise),
            &mut self.saturation,
        );
        for i in 0..N_LIMBS {
            self.last_clipped[i] = self.saturation[i] != before[i];
        }
        if self.config.delay == 0 {
            return computed;
        }
        let n = self.line.len();
        if self.count == 0 {
            // The first `delay` periods apply the first command.
            self.line.iter_mut().for_each(|v| *v = computed);
        }
        self.line[self.head] = computed;
        self.count = (self.count + 1).min(n);
        let idx = (self.head + n - self.config.delay.min(n - 1)) % n;
        self.head = (self.head + 1) % n;
        self.line[idx]
    }

    /// The torque at an intermediate integrator stage of a continuous-time run: the command
    /// plus the noise held since the last sample, saturated (not counted).
    #[inline]
    pub fn stage(&self, cmd: &Vector4<f64>) -> Vector4<f64> {
        let mut dummy = [0u64; N_LIMBS];
        saturate(&self.config.torque_max, &(cmd + self.noise), &mut dummy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_counts_and_delay() {
        let mut a = Actuator::new(
            ActuatorConfig {
                torque_max: [5.0; N_LIMBS],
                delay: 2,
                torque_noise: 0.0,
            },
            0,
        );
        let got: Vec<f64> = [1.0, 2.0, 3.0, 9.0, 4.0]
            .iter()
            .map(|&x| a.apply(&Vector4::repeat(x))[0])
            .collect();
        assert_eq!(got, vec![1.0, 1.0, 1.0, 2.0, 3.0]);
        assert_eq!(a.saturation, [1; N_LIMBS]);
        assert_eq!(a.last_clipped, [false; N_LIMBS]);
        let mut n = [0; N_LIMBS];
        let s = saturate(&[5.0; 4], &Vector4::new(6.0, -7.0, 1.0, 5.0), &mut n);
        assert_eq!(s, Vector4::new(5.0, -5.0, 1.0, 5.0));
        assert_eq!(n, [1, 1, 0, 0]);
        let bad = ActuatorConfig::limited([1.0, 0.0, 1.0, 1.0]);
        assert!(matches!(
            bad.validate(false),
            Err(Error::Parameter {
                key: "torque_limits",
                limb: Some(1),
                ..
            })
        ));
    }
}
