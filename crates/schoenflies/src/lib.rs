//! # schoenflies
//!
//! Kinematics, dynamics and control of four-limb parallel Schoenflies-motion generators
//! (Ragnar, Quattro/Par4, H4, Heli4), starting with the Ragnar-architecture robot with a
//! screw-pair mobile platform of the seed paper.
//!
//! The core is Python-free and allocation-free: an immutable [`Model`] built once from
//! [`RobotParams`], and free functions / methods that work on fixed-size nalgebra types.
//! SI units everywhere: m, rad, s, kg, N m. Pose `(x, y, z, phi)`, joints `theta_1..theta_4`.

// Indexed loops mirror the per-limb equations of the paper; `!(x > t)` is deliberate: it is
// true for NaN, which must fail the check.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod config;
pub mod control;
pub mod dynamics;
pub mod error;
mod fastmath;
pub mod jacobian;
pub mod kinematics;
pub mod mode;
pub mod model;
pub mod params;
pub mod platform;
pub mod sim;
pub mod topp;

pub use config::{Configuration, UsableOptions, Verdict};
pub use control::{ControlInput, ControlLaw, ControllerModel, JointState, Reference};
pub use dynamics::{
    torque_profile, DistalModel, DynamicsTerms, Friction, MassModel, RigidOptions, TorqueProfile,
};
pub use error::{Error, Result, SingularityKind};
pub use jacobian::{Jacobians, SingularityMeasures};
pub use kinematics::{LoopGeometry, Model};
pub use mode::{Mode, N_LIMBS};
pub use params::RobotParams;
pub use platform::{Platform, PlatformKind, SubPlatform};
