//! The sensor chain between the plant's joints and the controller, the same for every plant:
//! angle noise -> encoder quantisation -> velocity estimation -> delay.
//!
//! - noise: white Gaussian noise of standard deviation `angle_noise` [rad] on every angle;
//! - encoder: angles rounded to `2 pi / counts`;
//! - velocity: the plant's true rate ([`VelocityEstimator::Exact`]), or the backward difference
//!   of the measured angles, optionally through a first-order low-pass;
//! - delay: the controller sees the measurement of `delay` samples ago (the first samples
//!   repeat the first measurement).
//!
//! Allocation happens only in [`Sensor::new`] (the delay line); [`Sensor::measure`] does not
//! allocate.

use nalgebra::Vector4;

use super::noise::Gaussian;
use super::param;
use crate::control::wrap_angle;
use crate::error::{Error, Result};

/// How the controller obtains `theta_dot`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum VelocityEstimator {
    /// The true rate (the plant's `theta_dot`).
    #[default]
    Exact,
    /// Backward difference of the measured positions, `(theta_k - theta_(k-1)) / T`.
    Difference,
    /// The backward difference through a first-order low-pass of cutoff `cutoff` [Hz]:
    /// `w_k = a w_(k-1) + (1 - a) d_k`, `a = exp(-2 pi cutoff T)`.
    Filtered {
        /// Cutoff frequency [Hz] (> 0).
        cutoff: f64,
    },
}

/// Options of the sensor chain.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SensorConfig {
    /// Encoder resolution [counts/rev] (>= 4): measured angles are rounded to `2 pi / counts`.
    pub encoder_counts: Option<u64>,
    /// Velocity estimation (only [`VelocityEstimator::Exact`] in continuous time).
    pub velocity: VelocityEstimator,
    /// Measurement delay [control samples] (sampled mode only).
    pub delay: usize,
    /// Standard deviation of the white angle noise [rad] (>= 0; sampled mode only).
    pub angle_noise: f64,
}

/// Longest delay line accepted [samples].
pub const MAX_DELAY: usize = 10_000;

impl SensorConfig {
    /// True if the controller sees the plant's angles exactly (no noise, quantisation or delay;
    /// the rate estimator does not matter for the pose).
    pub fn exact_angles(&self) -> bool {
        self.encoder_counts.is_none() && self.delay == 0 && self.angle_noise == 0.0
    }

    /// Check every option; `Error::Parameter` names it.
    pub fn validate(&self, continuous: bool) -> Result<()> {
        if let Some(c) = self.encoder_counts {
            if c < 4 {
                return Err(param("encoder_counts", c as f64, "must be >= 4 counts/rev"));
            }
        }
        if let VelocityEstimator::Filtered { cutoff } = self.velocity {
            if !(cutoff > 0.0) || !cutoff.is_finite() {
                return Err(param(
                    "velocity_cutoff",
                    cutoff,
                    "must be finite and > 0 Hz",
                ));
            }
        }
        if !(self.angle_noise >= 0.0) || !self.angle_noise.is_finite() {
            return Err(param(
                "angle_noise",
                self.angle_noise,
                "must be finite and >= 0 rad",
            ));
        }
        if self.delay > MAX_DELAY {
            return Err(param(
                "sensor_delay",
                self.delay as f64,
                "must be <= 10000 samples",
            ));
        }
        if continuous {
            if self.velocity != VelocityEstimator::Exact {
                return Err(Error::Invalid {
                    key: "velocity_estimator",
                    limb: None,
                    reason: "an estimator from sampled angles needs a sampled controller (a \
                             control rate); continuous time has the exact rate only",
                });
            }
            if self.delay > 0 {
                return Err(param(
                    "sensor_delay",
                    self.delay as f64,
                    "a measurement delay needs a sampled controller (a control rate)",
                ));
            }
            if self.angle_noise > 0.0 {
                return Err(param(
                    "angle_noise",
                    self.angle_noise,
                    "angle noise is drawn per control sample: it needs a control rate",
                ));
            }
        }
        Ok(())
    }
}

/// The sensor chain's state (see the module docs).
#[derive(Clone, Debug)]
pub struct Sensor {
    config: SensorConfig,
    quantum: Option<f64>,
    alpha: f64,
    period: f64,
    prev_theta: Vector4<f64>,
    filtered: Vector4<f64>,
    rng: Gaussian,
    /// Delay line of `(theta, theta_dot)`, `delay + 1` entries.
    line: Vec<(Vector4<f64>, Vector4<f64>)>,
    head: usize,
    count: usize,
    /// The state was loaded ([`Sensor::load_state`]): sample 0 is not the first measurement.
    resumed: bool,
}

impl Sensor {
    /// A sensor for control period `period` [s]; `seed` seeds the angle noise (a stream apart
    /// from the actuator's).
    pub fn new(config: SensorConfig, period: f64, seed: u64) -> Sensor {
        let quantum = config
            .encoder_counts
            .map(|c| std::f64::consts::TAU / c as f64);
        let alpha = match config.velocity {
            VelocityEstimator::Filtered { cutoff } => {
                (-std::f64::consts::TAU * cutoff * period).exp()
            }
            _ => 0.0,
        };
        Sensor {
            config,
            quantum,
            alpha,
            period,
            prev_theta: Vector4::zeros(),
            filtered: Vector4::zeros(),
            rng: Gaussian::new(seed ^ 0x5E45_0125_0000_0001),
            line: vec![(Vector4::zeros(), Vector4::zeros()); config.delay + 1],
            head: 0,
            count: 0,
            resumed: false,
        }
    }

    /// The options.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// Number of values of the chain's state between two samples (see [`Sensor::save_state`]).
    pub fn state_len(&self) -> usize {
        let velocity = match self.config.velocity {
            VelocityEstimator::Exact => 0,
            VelocityEstimator::Difference => 4,
            VelocityEstimator::Filtered { .. } => 8,
        };
        velocity + 8 * self.config.delay
    }

    /// Name, unit and whether it is a joint angle (its difference is wrapped) of every value
    /// of the state, in the order of [`Sensor::save_state`].
    pub fn state_names(&self) -> Vec<(String, &'static str, bool)> {
        let mut out = Vec::with_capacity(self.state_len());
        let joints = |out: &mut Vec<(String, &'static str, bool)>, what: &str, unit, angle| {
            for i in 1..=4 {
                out.push((format!("{what}_{i}"), unit, angle));
            }
        };
        if self.config.velocity != VelocityEstimator::Exact {
            joints(&mut out, "sensor.theta_prev", "rad", true);
        }
        if let VelocityEstimator::Filtered { .. } = self.config.velocity {
            joints(&mut out, "sensor.theta_dot_filtered", "rad/s", false);
        }
        for j in 1..=self.config.delay {
            joints(&mut out, &format!("sensor.delay{j}.theta"), "rad", true);
            joints(
                &mut out,
                &format!("sensor.delay{j}.theta_dot"),
                "rad/s",
                false,
            );
        }
        out
    }

    /// Write the state into `out` ([`Sensor::state_len`] values): the previous measured
    /// angles [rad] (difference estimators), the filtered rate [rad/s] (filtered estimator),
    /// then the delay line's measurements `(theta, theta_dot)` of 1, 2, .., `delay` samples ago.
    /// Noise draws are not state (the stability analysis runs without noise).
    pub fn save_state(&self, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.state_len());
        let mut w = 0;
        let mut put = |v: &Vector4<f64>| {
            out[w..w + 4].copy_from_slice(v.as_slice());
            w += 4;
        };
        if self.config.velocity != VelocityEstimator::Exact {
            put(&self.prev_theta);
        }
        if let VelocityEstimator::Filtered { .. } = self.config.velocity {
            put(&self.filtered);
        }
        let n = self.line.len();
        for j in 1..=self.config.delay {
            // Before the line has filled, the samples older than the first are the first
            // (what the line returns for them).
            let (th, w) = if self.count == 0 {
                (Vector4::zeros(), Vector4::zeros())
            } else {
                self.line[(self.head + n - j.min(self.count)) % n]
            };
            put(&th);
            put(&w);
        }
    }

    /// Load a state written by [`Sensor::save_state`]: the chain continues from it (the next
    /// sample is not a first measurement, whatever its index).
    pub fn load_state(&mut self, x: &[f64]) {
        debug_assert_eq!(x.len(), self.state_len());
        let mut r = 0;
        let mut get = || {
            let v = Vector4::from_column_slice(&x[r..r + 4]);
            r += 4;
            v
        };
        if self.config.velocity != VelocityEstimator::Exact {
            self.prev_theta = get();
        }
        if let VelocityEstimator::Filtered { .. } = self.config.velocity {
            self.filtered = get();
        }
        let n = self.line.len();
        for j in 1..=self.config.delay {
            let th = get();
            let w = get();
            self.line[(n - j) % n] = (th, w);
        }
        self.head = 0;
        self.count = n;
        self.resumed = true;
    }

    /// Encoder quantisation of `theta` (identity without an encoder).
    #[inline]
    pub fn quantise(&self, theta: &Vector4<f64>) -> Vector4<f64> {
        match self.quantum {
            None => *theta,
            Some(q) => theta.map(|a| (a / q).round() * q),
        }
    }

    /// Measured angles and estimated rates at control sample `k` from the plant's true
    /// `theta`, `theta_dot`.
    #[inline]
    pub fn measure(
        &mut self,
        k: usize,
        theta: &Vector4<f64>,
        theta_dot: &Vector4<f64>,
    ) -> (Vector4<f64>, Vector4<f64>) {
        let noisy = if self.config.angle_noise > 0.0 {
            let s = self.config.angle_noise;
            theta + Vector4::from_fn(|_, _| s * self.rng.normal())
        } else {
            *theta
        };
        let th = self.quantise(&noisy);
        let w = match self.config.velocity {
            VelocityEstimator::Exact => *theta_dot,
            VelocityEstimator::Difference | VelocityEstimator::Filtered { .. } => {
                // At k = 0 the estimator starts from the true rate (the machine at rest or
                // on a known trajectory before the run).
                let first = k == 0 && !self.resumed;
                let d = if first {
                    *theta_dot
                } else {
                    Vector4::from_fn(|i, _| wrap_angle(th[i] - self.prev_theta[i]) / self.period)
                };
                if let VelocityEstimator::Filtered { .. } = self.config.velocity {
                    if first {
                        self.filtered = d;
                    } else {
                        self.filtered = self.alpha * self.filtered + (1.0 - self.alpha) * d;
                    }
                    self.filtered
                } else {
                    d
                }
            }
        };
        self.prev_theta = th;
        if self.config.delay == 0 {
            return (th, w);
        }
        // Delay line: write the newest, read the one `delay` samples old (or the oldest
        // available before the line has filled).
        let n = self.line.len();
        self.line[self.head] = (th, w);
        self.count = (self.count + 1).min(n);
        let back = (self.count - 1).min(self.config.delay);
        let idx = (self.head + n - back) % n;
        self.head = (self.head + 1) % n;
        self.line[idx]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_line_returns_the_sample_of_d_periods_ago() {
        let cfg = SensorConfig {
            delay: 3,
            ..Default::default()
        };
        let mut s = Sensor::new(cfg, 1e-3, 0);
        let z = Vector4::zeros();
        let got: Vec<f64> = (0..8)
            .map(|k| s.measure(k, &Vector4::repeat(k as f64), &z).0[0])
            .collect();
        assert_eq!(got, vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn quantisation_difference_and_filter() {
        let cfg = SensorConfig {
            encoder_counts: Some(4),
            velocity: VelocityEstimator::Difference,
            ..Default::default()
        };
        let mut s = Sensor::new(cfg, 0.5, 0);
        let q = std::f64::consts::FRAC_PI_2;
        let (a, w0) = s.measure(0, &Vector4::repeat(0.1), &Vector4::repeat(7.0));
        assert_eq!((a[0], w0[0]), (0.0, 7.0));
        let (b, w1) = s.measure(1, &Vector4::repeat(q * 1.1), &Vector4::repeat(7.0));
        assert_eq!(b[0], q);
        assert!((w1[0] - q / 0.5).abs() < 1e-15);
        let bad = SensorConfig {
            velocity: VelocityEstimator::Filtered { cutoff: 0.0 },
            ..Default::default()
        };
        assert!(bad.validate(false).is_err());
        let noisy = SensorConfig {
            angle_noise: 1e-3,
            ..Default::default()
        };
        assert!(noisy.validate(true).is_err());
        assert!(noisy.validate(false).is_ok());
    }
}
