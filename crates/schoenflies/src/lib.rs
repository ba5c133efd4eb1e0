//! # schoenflies
//!
//! Kinematics, dynamics and control of four-limb parallel Schoenflies-motion robots with
//! Ragnar-type revolute arms, parallelogram distal links and a mobile platform of two
//! sub-platforms joined by a **translating transmission** ([`platform`]): the slider travels
//! `offset + h phi / 2 pi` along a fixed unit axis relative to the carrier, which carries
//! the end effector, and each limb ends on one of the two.
//!
//! Supported, and built in ([`RobotParams::builtin`]): the seed paper's robot with a screw
//! pair along `e_z` (Heli4-type platform, `prototype`), and the same arms on a rack and
//! pinion along `e_x` (I4L-type platform, `i4l`).
//!
//! Not supported: Par4/Quattro's articulated plate (its parts move on an arc, through a
//! parallelogram, not along a line) and H4's platform (revolute joints between its parts).
//! [`platform::PlatformKind`] is the seam where such a transmission would be added (its own
//! platform joints `C_i(pose)`, `J_x` rows and sub-platform velocities); today it has one
//! variant, `Translating`.
//!
//! The core is Python-free and allocation-free: an immutable [`Model`] built once from
//! [`RobotParams`], and free functions / methods that work on fixed-size nalgebra types.
//! SI units everywhere: m, rad, s, kg, N m. Pose `(x, y, z, phi)`, joints `theta_1..theta_4`.

// Indexed loops mirror the per-limb equations of the paper; `!(x > t)` is deliberate: it is
// true for NaN, which must fail the check.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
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
pub mod vocabulary;

pub use config::{Configuration, UsableOptions, Verdict};
pub use control::{ControlInput, ControlLaw, ControllerModel, JointState, Reference};
pub use dynamics::{
    torque_profile, DistalModel, DynamicsTerms, Friction, MassModel, MassModelKind,
    PayloadSchedule, RigidOptions, ScheduledMass, TorqueProfile,
};
pub use error::{Error, Result, SingularityKind};
pub use jacobian::{Jacobians, SingularityMeasures};
pub use kinematics::{LoopGeometry, Model};
pub use mode::{Mode, N_LIMBS};
pub use params::RobotParams;
pub use platform::{Platform, PlatformKind, SubPlatform};
