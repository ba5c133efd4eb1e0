//! Working modes: the inverse-geometry branch of every limb (DESIGN §3, `docs/kinematics.md`).
//!
//! A leaf module (it imports nothing of the crate), so parameters, errors and kinematics can
//! all name a mode without importing each other.

use std::fmt;
use std::str::FromStr;

/// Number of limbs of the robots this crate models.
pub const N_LIMBS: usize = 4;

/// A working mode: the IK branch of every limb (`+` or `-` in Eq. 3).
///
/// Geometrically, `+` puts the elbow `B_i` counter-clockwise about `u_i` of the line from
/// `A_i` to `C_i` (projected on the arm's plane of motion): `u_i . ((C_i - A_i) x (B_i - A_i)) > 0`;
/// `-` puts it clockwise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Mode(pub [bool; N_LIMBS]);

impl Mode {
    /// The default mode of the prototype, `"-+-+"`: every elbow outboard (limbs 1 and 2 towards
    /// +y, limbs 3 and 4 towards -y), so the arms that share a plane (1 with 4, 2 with 3) never
    /// cross, and `J` is best conditioned of the 16 modes. See `docs/kinematics.md`.
    pub const PROTOTYPE: Mode = Mode([false, true, false, true]);

    /// All 16 modes, in the order of their index (`bit i` set = limb `i` is `+`).
    pub fn all() -> [Mode; 16] {
        core::array::from_fn(|k| Mode::from_index(k as u8))
    }

    /// The mode with index `k` (`bit i` set = limb `i` is `+`).
    pub fn from_index(k: u8) -> Mode {
        Mode(core::array::from_fn(|i| (k >> i) & 1 == 1))
    }

    /// Index of the mode, inverse of [`Mode::from_index`].
    pub fn index(self) -> u8 {
        self.0
            .iter()
            .enumerate()
            .fold(0u8, |acc, (i, &plus)| acc | ((plus as u8) << i))
    }

    /// Sign of limb `i`: `+1.0` or `-1.0`.
    #[inline]
    pub fn sign(self, i: usize) -> f64 {
        if self.0[i] {
            1.0
        } else {
            -1.0
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for &plus in &self.0 {
            write!(f, "{}", if plus { '+' } else { '-' })?;
        }
        Ok(())
    }
}

/// A mode string that is not four `+`/`-` characters.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModeParseError;

impl fmt::Display for ModeParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "a working mode is four characters '+' or '-', one per limb, e.g. \"+--+\""
        )
    }
}

impl FromStr for Mode {
    type Err = ModeParseError;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        let b = s.as_bytes();
        if b.len() != N_LIMBS {
            return Err(ModeParseError);
        }
        let mut m = [false; N_LIMBS];
        for i in 0..N_LIMBS {
            m[i] = match b[i] {
                b'+' => true,
                b'-' => false,
                _ => return Err(ModeParseError),
            };
        }
        Ok(Mode(m))
    }
}
