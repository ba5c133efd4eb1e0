//! Analyses of the closed loop built on the simulation ([`crate::sim`]): they run the one
//! sampled-data loop, never a second one.
//!
//! - [`stability`]: the Floquet multipliers of the periodic closed loop (the eigenvalues of the
//!   one-cycle map's Jacobian at its periodic orbit), the loop's stability certificate.

pub mod stability;

pub use stability::{stability, Stability, StabilityOptions, MAX_STATE};
