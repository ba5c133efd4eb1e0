//! The robot's drive (`[drive]`, [`DriveParams`]) as the loop's parts: the control period,
//! the [`SensorConfig`] and the [`ActuatorConfig`] of a drive, for a Rust caller running the
//! loop on a robot file's drive (the tests below, [`DriveParams::sim_config`]).
//!
//! The checks of a drive live in `params` ([`DriveParams::check`]: the schema rows, whole
//! counts and delays, the filtered estimator's cutoff below Nyquist, continuous time). The
//! Python package resolves a run's drive (the robot's section, a `drive=` dict, the single
//! options) and has it checked there through the PyO3 crate's `check_drive`; it then hands
//! the sensor and actuator options to the core by name (the run options of [`super::options`],
//! through `schoenflies-py/src/sim.rs`), not through these functions. The C ABI uses only `control_rate` (its controller's period).
//!
//! - `control_rate` [Hz] -> the control period `T = 1 / control_rate` [s];
//! - `encoder_counts` (0 = exact), `velocity_estimator` + `velocity_cutoff`, `sensor_delay`,
//!   `angle_noise` -> [`SensorConfig`];
//! - `computation_delay`, `torque_noise` (+ the robot's or the caller's torque limits) ->
//!   [`ActuatorConfig`].

use super::{ActuatorConfig, SensorConfig, SimConfig, VelocityEstimator};
use crate::error::Result;
use crate::params::{DriveParams, VelocityEstimatorKind, N_LIMBS};

impl DriveParams {
    /// The control period `1 / control_rate` [s].
    pub fn period(&self) -> f64 {
        1.0 / self.control_rate
    }

    /// The sensor chain of this drive. The drive is assumed valid
    /// ([`DriveParams::validate`]: whole counts and delays, in range).
    pub fn sensor_config(&self) -> SensorConfig {
        SensorConfig {
            encoder_counts: (self.encoder_counts > 0.0).then_some(self.encoder_counts as u64),
            velocity: match self.velocity_estimator {
                VelocityEstimatorKind::Exact => VelocityEstimator::Exact,
                VelocityEstimatorKind::Difference => VelocityEstimator::Difference,
                VelocityEstimatorKind::Filtered => VelocityEstimator::Filtered {
                    cutoff: self.velocity_cutoff,
                },
            },
            delay: self.sensor_delay as usize,
            angle_noise: self.angle_noise,
        }
    }

    /// The actuator of this drive with the per-joint limits `torque_max` [N m].
    pub fn actuator_config(&self, torque_max: [f64; N_LIMBS]) -> ActuatorConfig {
        ActuatorConfig {
            torque_max,
            delay: self.computation_delay as usize,
            torque_noise: self.torque_noise,
        }
    }

    /// A sampled run of `steps` periods on this drive (checked first, [`DriveParams::check`]):
    /// period, sensor and actuator set, the rest [`SimConfig::new`]'s defaults.
    pub fn sim_config(&self, steps: usize, torque_max: [f64; N_LIMBS]) -> Result<SimConfig> {
        self.check(false)?;
        let mut cfg = SimConfig::new(self.period(), steps);
        cfg.sensor = self.sensor_config();
        cfg.actuator = self.actuator_config(torque_max);
        Ok(cfg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use crate::params::RobotParams;

    #[test]
    fn the_ideal_drive_is_the_default_configuration() {
        let d = DriveParams::ideal();
        assert_eq!(d.sensor_config(), SensorConfig::default());
        assert_eq!(
            d.actuator_config([f64::INFINITY; N_LIMBS]),
            ActuatorConfig::ideal()
        );
        let cfg = d.sim_config(10, [f64::INFINITY; N_LIMBS]).unwrap();
        assert_eq!(cfg, SimConfig::new(1.0 / 4000.0, 10));
        assert_eq!(RobotParams::prototype().drive.idealized(), d);
    }

    #[test]
    fn the_prototype_s_drive_maps_key_by_key() {
        let d = RobotParams::prototype().drive;
        let s = d.sensor_config();
        assert_eq!(s.encoder_counts, Some(131_072));
        assert_eq!(s.velocity, VelocityEstimator::Filtered { cutoff: 400.0 });
        assert_eq!((s.delay, s.angle_noise), (0, 0.0));
        let a = d.actuator_config([80.0; N_LIMBS]);
        assert_eq!((a.delay, a.torque_noise), (1, 0.05));
        assert_eq!(d.period(), 2.5e-4);
        s.validate(false).unwrap();
        a.validate(false).unwrap();
    }

    #[test]
    fn a_bad_drive_is_refused_by_name() {
        let mut d = DriveParams::typical();
        d.velocity_cutoff = 2000.0;
        let e = d.sim_config(10, [1.0; N_LIMBS]).unwrap_err();
        assert!(matches!(
            e,
            Error::Parameter {
                key: "drive.velocity_cutoff",
                ..
            }
        ));
        assert!(e.to_string().contains("Nyquist"), "{e}");
    }
}
