//! The whole state of the sampled-data loop between two samples, as one vector: what a run
//! needs to continue from (the plant's task-space state, the law's integrators, the sensor's
//! previous angles, filter and delay line, the actuator's delay line), so that
//! [`super::simulate_cycle`] maps the state at the start of a cycle to the state at its end.
//!
//! Layout of [`LoopState::x`] (SI units; names from [`LoopState::names`]):
//!
//! | values | what | unit |
//! |---|---|---|
//! | 4 | plant pose `(x, y, z, phi)` | m, m, m, rad |
//! | 4 | plant pose rate | m/s, m/s, m/s, rad/s |
//! | `law` | the law's state ([`ControlLaw::save_state`], e.g. the PID integral) | law's |
//! | `sensor` | previous measured angles, filtered rate, delay line ([`Sensor::save_state`]) | rad, rad/s |
//! | `actuator` | the computed torques in the delay line ([`Actuator::save_state`]) | N m |
//!
//! The actuator's clip flags of the last sample (the anti-windup input) are carried along in
//! [`LoopState::clipped`]: discrete, not part of the vector. Noise generators are not state.

use nalgebra::Vector4;

use super::{Actuator, Sensor};
use crate::control::ControlLaw;
use crate::params::N_LIMBS;

/// How many values each part contributes to a [`LoopState`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateLayout {
    /// Values of the law's state.
    pub law: usize,
    /// Values of the sensor chain's state.
    pub sensor: usize,
    /// Values of the actuator's state.
    pub actuator: usize,
}

impl StateLayout {
    /// The layout of a loop of these parts.
    pub fn of<L: ControlLaw + ?Sized>(law: &L, sensor: &Sensor, actuator: &Actuator) -> Self {
        StateLayout {
            law: law.state_len(),
            sensor: sensor.state_len(),
            actuator: actuator.state_len(),
        }
    }

    /// Total number of values (8 of the plant plus the parts').
    pub fn len(&self) -> usize {
        8 + self.law + self.sensor + self.actuator
    }

    /// Never empty (the plant has 8 values); for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The name, unit and kind of one value of a [`LoopState`].
#[derive(Clone, Debug, PartialEq)]
pub struct StateName {
    /// Name, e.g. `plant.x`, `law.integral_e_1`, `sensor.delay1.theta_2`.
    pub name: String,
    /// SI unit, e.g. `m`, `rad/s`, `N m`.
    pub unit: &'static str,
    /// A joint angle: differences of it are wrapped into `(-pi, pi]`.
    pub angle: bool,
}

/// The whole loop state between two samples (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct LoopState {
    /// The values, in the layout of the module docs.
    pub x: Vec<f64>,
    /// Per joint: the actuator clipped the last command (discrete; carried along).
    pub clipped: [bool; N_LIMBS],
    /// How many values each part has.
    pub layout: StateLayout,
}

impl LoopState {
    /// The state of a loop's parts (the plant's `pose`, `pose_dot`).
    pub fn save<L: ControlLaw + ?Sized>(
        layout: StateLayout,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
        law: &L,
        sensor: &Sensor,
        actuator: &Actuator,
    ) -> LoopState {
        let mut x = vec![0.0; layout.len()];
        x[0..4].copy_from_slice(pose.as_slice());
        x[4..8].copy_from_slice(pose_dot.as_slice());
        let (a, b) = (8, 8 + layout.law);
        law.save_state(&mut x[a..b]);
        let c = b + layout.sensor;
        sensor.save_state(&mut x[b..c]);
        actuator.save_state(&mut x[c..]);
        LoopState {
            x,
            clipped: actuator.last_clipped,
            layout,
        }
    }

    /// The plant's pose [m, m, m, rad].
    pub fn pose(&self) -> Vector4<f64> {
        Vector4::from_column_slice(&self.x[0..4])
    }

    /// The plant's pose rate [m/s, rad/s].
    pub fn pose_dot(&self) -> Vector4<f64> {
        Vector4::from_column_slice(&self.x[4..8])
    }

    /// The law's values.
    pub fn law(&self) -> &[f64] {
        &self.x[8..8 + self.layout.law]
    }

    /// The sensor's values.
    pub fn sensor(&self) -> &[f64] {
        let a = 8 + self.layout.law;
        &self.x[a..a + self.layout.sensor]
    }

    /// The actuator's values.
    pub fn actuator(&self) -> &[f64] {
        &self.x[8 + self.layout.law + self.layout.sensor..]
    }

    /// Name, unit and kind of every value, for a loop of these parts.
    pub fn names<L: ControlLaw + ?Sized>(
        law: &L,
        sensor: &Sensor,
        actuator: &Actuator,
    ) -> Vec<StateName> {
        let mut out = Vec::new();
        let plant = [
            ("plant.x", "m"),
            ("plant.y", "m"),
            ("plant.z", "m"),
            ("plant.phi", "rad"),
            ("plant.x_dot", "m/s"),
            ("plant.y_dot", "m/s"),
            ("plant.z_dot", "m/s"),
            ("plant.phi_dot", "rad/s"),
        ];
        for (name, unit) in plant {
            out.push(StateName {
                name: name.to_string(),
                unit,
                angle: false,
            });
        }
        for (name, unit) in law.state_names() {
            out.push(StateName {
                name,
                unit,
                angle: false,
            });
        }
        for (name, unit, angle) in sensor.state_names() {
            out.push(StateName { name, unit, angle });
        }
        for (name, unit) in actuator.state_names() {
            out.push(StateName {
                name,
                unit,
                angle: false,
            });
        }
        out
    }
}
