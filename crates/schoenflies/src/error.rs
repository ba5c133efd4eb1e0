//! The one error type of the core.
//!
//! Every variant names what was wrong and where: the configuration key, the limb
//! (1-based in messages, as in the paper), the sample index of a batch and the time
//! of a simulation. Nothing here allocates, so errors can be built on the hot path.

use std::fmt;

/// Which kind of singularity was met.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SingularityKind {
    /// `det J_x = 0`: parallel (type II) singularity, the platform gains a freedom.
    Parallel,
    /// `J_theta,ii = 0`: serial (type I) singularity of limb `i`, the arm and the distal link
    /// are aligned so the limb loses a freedom.
    Serial,
}

impl fmt::Display for SingularityKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SingularityKind::Parallel => write!(f, "parallel (type II)"),
            SingularityKind::Serial => write!(f, "serial (type I)"),
        }
    }
}

/// A sample index that may be absent (single call) or present (batch).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct At(pub Option<usize>);

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(k) => write!(f, " at sample {k}"),
            None => Ok(()),
        }
    }
}

/// Limb number as printed: 1-based, as in the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LimbNo(pub usize);

impl fmt::Display for LimbNo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0 + 1)
    }
}

/// Errors of the core. Limb indices are 0-based in the fields, 1-based in messages.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum Error {
    /// A parameter value is out of its range (`key` is the TOML key, e.g. `geometry.b`).
    #[error("parameter `{key}`{limb_txt} = {num}: {reason}", limb_txt = LimbKey(*limb), num = Num(*value))]
    Parameter {
        key: &'static str,
        /// 0-based limb for per-limb keys.
        limb: Option<usize>,
        value: f64,
        reason: &'static str,
    },
    /// A parameter, option or choice is invalid as a whole, with no one number to show
    /// (an unknown name, a missing gain, a robot that cannot assemble, two models of different
    /// mechanisms): the message has no `= value`.
    #[error("parameter `{key}`{limb_txt}: {reason}", limb_txt = LimbKey(*limb))]
    Invalid {
        key: &'static str,
        /// 0-based limb for per-limb keys.
        limb: Option<usize>,
        reason: &'static str,
    },
    /// A parameter value is outside the range of its key in the schema. A length given in mm
    /// (a value that is in range once divided by 1000) gets the SI value suggested.
    #[error(
        "parameter `{key}`{limb_txt} = {num}: outside {open}{lo}, {hi}] {unit}{hint}",
        open = if *min_open { '(' } else { '[' }, num = Num(*value), lo = Num(*min), hi = Num(*max),
        limb_txt = LimbKey(*limb), hint = MmHint { value: *value, min: *min, max: *max, unit }
    )]
    OutOfRange {
        key: &'static str,
        /// 0-based limb (or joint) for per-limb keys.
        limb: Option<usize>,
        value: f64,
        min: f64,
        max: f64,
        /// `min` itself is outside the range.
        min_open: bool,
        /// SI unit of the key.
        unit: &'static str,
    },
    /// An input array value is not finite.
    #[error("{what} has a non-finite value {value} in component {component}{sample}")]
    NonFinite {
        what: &'static str,
        component: usize,
        value: f64,
        sample: At,
    },
    /// A result overflowed `f64` (inf or NaN) although every input was finite: an input is
    /// too large for the model (`cause` names the argument, e.g. `theta_dot`).
    #[error(
        "{what} is not finite in component {component}{sample} although the inputs are: \
         {cause} is too large for the model (the result overflows f64)"
    )]
    Overflow {
        what: &'static str,
        cause: &'static str,
        component: usize,
        sample: At,
    },
    /// The pose cannot be reached by one limb: the loop-closure discriminant is negative.
    #[error(
        "pose (x, y, z, phi) = ({:.6} m, {:.6} m, {:.6} m, {:.6} rad) is unreachable for limb {limb}{sample}: \
         discriminant I^2 + J^2 - K^2 = {discriminant:.3e} m^4 < 0",
        Num(pose[0]), Num(pose[1]), Num(pose[2]), Num(pose[3])
    )]
    Unreachable {
        limb: LimbNo,
        sample: At,
        pose: [f64; 4],
        discriminant: f64,
    },
    /// A Jacobian that must be inverted is (nearly) singular.
    #[error(
        "{kind} singularity{limb_txt}{sample}: measure {measure:.3e} below the threshold {threshold:.1e} \
         (pose ({:.6} m, {:.6} m, {:.6} m, {:.6} rad))",
        Num(pose[0]), Num(pose[1]), Num(pose[2]), Num(pose[3]), limb_txt = LimbKey(*limb)
    )]
    Singular {
        kind: SingularityKind,
        limb: Option<usize>,
        measure: f64,
        threshold: f64,
        sample: At,
        pose: [f64; 4],
    },
    /// Forward geometry did not converge.
    #[error(
        "forward geometry did not converge{sample}: loop residual {residual:.3e} m^2 after {iterations} \
         Newton iterations (theta = ({:.6}, {:.6}, {:.6}, {:.6}) rad)",
        Num(theta[0]), Num(theta[1]), Num(theta[2]), Num(theta[3])
    )]
    NoConvergence {
        iterations: usize,
        residual: f64,
        sample: At,
        theta: [f64; 4],
    },
    /// Forward geometry converged to a pose in which limb `limb` is not in the requested mode.
    #[error(
        "forward geometry{sample}: the assembly found puts limb {limb} in the other working mode \
         (the joint angles do not belong to working mode {mode}); pass a guess near the intended pose"
    )]
    WrongMode {
        limb: LimbNo,
        sample: At,
        mode: crate::mode::Mode,
    },
    /// The joint-space mass matrix `M(theta)` failed its `L D L^T` factorisation (not positive
    /// definite: a negative mass or inertia in the mass model, or a non-finite state).
    #[error(
        "mass matrix M(theta) is not positive definite{sample} (pose ({:.6} m, {:.6} m, {:.6} m, {:.6} rad)); \
         check the masses and inertias of the mass model",
        Num(pose[0]), Num(pose[1]), Num(pose[2]), Num(pose[3])
    )]
    NotPositiveDefinite { sample: At, pose: [f64; 4] },
    /// A `pose` given with `theta` is not the same configuration.
    #[error(
        "pose and theta are not one configuration{sample}: the loop of limb {limb} misses \
         closure by {difference:.3e} m (tolerance 1e-7 m)"
    )]
    Inconsistent {
        limb: LimbNo,
        sample: At,
        difference: f64,
    },
    /// An array has the wrong length or shape (raised at the binding boundary).
    #[error("{what}: expected {expected} values, got {got}")]
    Shape {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A path cannot be followed at any speed within the limits (time-optimal
    /// parameterisation, `topp`): at grid point `sample`, `s` [m] along the path, `limb`
    /// needs `torque` [N m] (or rad/s for a speed limit) beyond `limit`.
    #[error(
        "path cannot be followed{sample}, s = {s:.6} m along the path: {reason}{limb_txt} \
         (needs {:.4}, limit {:.4})",
        Num(*needed), Num(*limit),
        limb_txt = LimbKey(*limb)
    )]
    PathInfeasible {
        sample: At,
        s: f64,
        limb: Option<usize>,
        needed: f64,
        limit: f64,
        reason: &'static str,
    },
    /// A simulation left its valid region (non-finite state or runaway error).
    #[error("simulation diverged at t = {time:.6} s (step {step}): {reason} (value {value:.3e})")]
    Diverged {
        time: f64,
        step: usize,
        value: f64,
        reason: &'static str,
    },
    /// The periodic closed loop has no periodic orbit that could be found (stability
    /// analysis, `analysis::stability`): a cycle run diverged, or the shooting
    /// iteration did not converge.
    #[error(
        "no periodic orbit of the closed loop: {reason} (after {cycles} cycle runs, {iterations} \
         Newton steps; {})",
        orbit_detail(*residual, *growth, *time, *value)
    )]
    NoPeriodicOrbit {
        /// One-cycle runs done.
        cycles: usize,
        /// Newton (shooting) steps done.
        iterations: usize,
        /// The last fixed-point residual `max_i |F(x) - x|_i / s_i` (natural units `s_i` of
        /// the state; NaN if no cycle finished).
        residual: f64,
        /// The growth seen: ratio of the last two residuals (> 1: growing), infinite when a
        /// cycle run diverged.
        growth: f64,
        /// Time into the cycle at which a cycle run diverged [s] (NaN if none did).
        time: f64,
        /// The value of the divergence of a cycle run (the joint error [rad] for a runaway
        /// error, else the plant's measure; NaN if none diverged).
        value: f64,
        /// What happened (a diverged run's own reason).
        reason: &'static str,
    },
}

/// The figures of [`Error::NoPeriodicOrbit`] that apply: those of a cycle run that diverged
/// (its value and time), or those of a shooting that did not converge (residual, growth).
fn orbit_detail(residual: f64, growth: f64, time: f64, value: f64) -> String {
    if time.is_finite() {
        format!(
            "a cycle run diverged {time:.6} s into the cycle, the divergence's value {value:.3e}"
        )
    } else {
        format!(
            "residual |F(x) - x| = {residual:.3e} in natural units, growth {growth:.3e} per step"
        )
    }
}

/// A number as a message prints it: plain for magnitudes in `[1e-4, 1e6)`, otherwise in
/// exponent notation (`1e300`, not 301 digits).
pub struct Num(pub f64);
impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        let plain = !self.0.is_finite() || a == 0.0 || (1e-4..1e6).contains(&a);
        match (plain, f.precision()) {
            (true, None) => write!(f, "{}", self.0),
            (true, Some(p)) => write!(f, "{:.*}", p, self.0),
            (false, None) => write!(f, "{:e}", self.0),
            (false, Some(p)) => write!(f, "{:.*e}", p.min(6), self.0),
        }
    }
}

struct LimbKey(Option<usize>);
impl fmt::Display for LimbKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(i) => write!(f, " of limb {}", i + 1),
            None => Ok(()),
        }
    }
}

/// For a key in m or m/rev whose value fits its range once divided by 1000: the suggestion
/// that it was given in mm, with the SI value to write instead.
struct MmHint<'a> {
    value: f64,
    min: f64,
    max: f64,
    unit: &'a str,
}
impl fmt::Display for MmHint<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let si = self.value / 1000.0;
        if (self.unit == "m" || self.unit == "m/rev") && si >= self.min && si <= self.max {
            write!(
                f,
                "; robot files are SI: if that was {} mm, write {si} ({})",
                self.value, self.unit
            )
        } else {
            Ok(())
        }
    }
}

/// The pattern of the variants that carry a batch sample index, binding it to `$s` (one list
/// for [`Error::at_sample`] and [`Error::sample`]).
macro_rules! with_sample {
    ($s:ident) => {
        Error::NonFinite { sample: $s, .. }
            | Error::Overflow { sample: $s, .. }
            | Error::Unreachable { sample: $s, .. }
            | Error::Singular { sample: $s, .. }
            | Error::NoConvergence { sample: $s, .. }
            | Error::WrongMode { sample: $s, .. }
            | Error::NotPositiveDefinite { sample: $s, .. }
            | Error::Inconsistent { sample: $s, .. }
            | Error::PathInfeasible { sample: $s, .. }
    };
}

impl Error {
    /// Attach a batch sample index to an error raised by a per-sample function.
    pub fn at_sample(mut self, k: usize) -> Self {
        match &mut self {
            with_sample!(sample) => *sample = At(Some(k)),
            // Listed, not `_`: a new variant must say whether it has a sample.
            Error::Parameter { .. }
            | Error::Invalid { .. }
            | Error::OutOfRange { .. }
            | Error::Shape { .. }
            | Error::Diverged { .. }
            | Error::NoPeriodicOrbit { .. } => {}
        }
        self
    }

    /// The batch sample index, if any.
    pub fn sample(&self) -> Option<usize> {
        match self {
            with_sample!(sample) => sample.0,
            _ => None,
        }
    }

    /// The 0-based limb, if the error concerns one.
    pub fn limb(&self) -> Option<usize> {
        match self {
            Error::Parameter { limb, .. }
            | Error::Invalid { limb, .. }
            | Error::OutOfRange { limb, .. }
            | Error::Singular { limb, .. }
            | Error::PathInfeasible { limb, .. } => *limb,
            Error::Unreachable { limb, .. }
            | Error::WrongMode { limb, .. }
            | Error::Inconsistent { limb, .. } => Some(limb.0),
            _ => None,
        }
    }
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Check that every component of `v` is finite.
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<()> {
    for (component, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            return Err(Error::NonFinite {
                what,
                component,
                value,
                sample: At(None),
            });
        }
    }
    Ok(())
}

/// The one check of results: every component of the output `what` is finite, else
/// [`Error::Overflow`] blaming the input `cause` (inputs are checked finite before).
#[inline]
pub fn check_output(what: &'static str, cause: &'static str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(component) => Err(Error::Overflow {
            what,
            cause,
            component,
            sample: At(None),
        }),
    }
}

/// [`check_finite`] for sample `k` of a batch.
pub fn check_finite_at(what: &'static str, v: &[f64], k: usize) -> Result<()> {
    check_finite(what, v).map_err(|e| e.at_sample(k))
}
