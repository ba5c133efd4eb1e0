//! Status codes, the error type of the ABI layer, the thread-local last-error message and the
//! guard every entry point runs in (`catch_unwind`, so no panic crosses the ABI).
//!
//! The message buffer is a fixed array in thread-local storage with a `const` initialiser:
//! recording an error never allocates, so even a failing `sf_controller_step` stays
//! allocation-free (the allocation test checks both paths).

use std::cell::RefCell;
use std::ffi::c_char;
use std::fmt::{self, Write as _};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Status code returned by every `sf_*` function (`SF_OK` = 0 on success). On failure,
/// `sf_last_error()` gives a message naming the function, the argument or key, the value
/// and where (limb, component).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SfStatus {
    /// Success.
    SfOk = 0,
    /// A required pointer argument is NULL.
    SfErrNullPointer = 1,
    /// A handle is not of the expected kind (e.g. a robot passed as a controller) or was
    /// already freed (best effort: use after free is undefined behaviour).
    SfErrInvalidHandle = 2,
    /// A text (robot file, controller or plant spec) is not UTF-8, not TOML or not JSON.
    SfErrParse = 3,
    /// A key or value of a robot file or spec is missing, unknown, of the wrong type or out
    /// of range (the message names the key).
    SfErrParameter = 4,
    /// An input array has a NaN or infinite value (the message names the argument and the
    /// component).
    SfErrNonFinite = 5,
    /// A pose is unreachable: a limb's loop cannot close (the message names the limb).
    SfErrUnreachable = 6,
    /// A configuration is (nearly) singular: parallel or serial singularity.
    SfErrSingular = 7,
    /// Forward geometry did not converge.
    SfErrNoConvergence = 8,
    /// Forward geometry converged to an assembly in another working mode.
    SfErrWrongMode = 9,
    /// The mass matrix is not positive definite.
    SfErrNotPositiveDefinite = 10,
    /// A plant left its valid region (non-finite state, unreachable or singular pose).
    SfErrDiverged = 11,
    /// A controller was built for another robot (geometry, limbs or working mode differ).
    SfErrWrongRobot = 12,
    /// A time went backwards or is not finite.
    SfErrTime = 13,
    /// An internal panic was caught at the boundary (a bug: please report it). The handle
    /// involved should be freed.
    SfErrPanic = 14,
}

impl SfStatus {
    /// The constant's name, e.g. `"SF_ERR_UNREACHABLE"`.
    pub const fn name(self) -> &'static str {
        match self {
            SfStatus::SfOk => "SF_OK",
            SfStatus::SfErrNullPointer => "SF_ERR_NULL_POINTER",
            SfStatus::SfErrInvalidHandle => "SF_ERR_INVALID_HANDLE",
            SfStatus::SfErrParse => "SF_ERR_PARSE",
            SfStatus::SfErrParameter => "SF_ERR_PARAMETER",
            SfStatus::SfErrNonFinite => "SF_ERR_NON_FINITE",
            SfStatus::SfErrUnreachable => "SF_ERR_UNREACHABLE",
            SfStatus::SfErrSingular => "SF_ERR_SINGULAR",
            SfStatus::SfErrNoConvergence => "SF_ERR_NO_CONVERGENCE",
            SfStatus::SfErrWrongMode => "SF_ERR_WRONG_MODE",
            SfStatus::SfErrNotPositiveDefinite => "SF_ERR_NOT_POSITIVE_DEFINITE",
            SfStatus::SfErrDiverged => "SF_ERR_DIVERGED",
            SfStatus::SfErrWrongRobot => "SF_ERR_WRONG_ROBOT",
            SfStatus::SfErrTime => "SF_ERR_TIME",
            SfStatus::SfErrPanic => "SF_ERR_PANIC",
        }
    }

    /// Same as [`SfStatus::name`], NUL-terminated for C.
    pub(crate) const fn c_name(self) -> &'static [u8] {
        match self {
            SfStatus::SfOk => b"SF_OK\0",
            SfStatus::SfErrNullPointer => b"SF_ERR_NULL_POINTER\0",
            SfStatus::SfErrInvalidHandle => b"SF_ERR_INVALID_HANDLE\0",
            SfStatus::SfErrParse => b"SF_ERR_PARSE\0",
            SfStatus::SfErrParameter => b"SF_ERR_PARAMETER\0",
            SfStatus::SfErrNonFinite => b"SF_ERR_NON_FINITE\0",
            SfStatus::SfErrUnreachable => b"SF_ERR_UNREACHABLE\0",
            SfStatus::SfErrSingular => b"SF_ERR_SINGULAR\0",
            SfStatus::SfErrNoConvergence => b"SF_ERR_NO_CONVERGENCE\0",
            SfStatus::SfErrWrongMode => b"SF_ERR_WRONG_MODE\0",
            SfStatus::SfErrNotPositiveDefinite => b"SF_ERR_NOT_POSITIVE_DEFINITE\0",
            SfStatus::SfErrDiverged => b"SF_ERR_DIVERGED\0",
            SfStatus::SfErrWrongRobot => b"SF_ERR_WRONG_ROBOT\0",
            SfStatus::SfErrTime => b"SF_ERR_TIME\0",
            SfStatus::SfErrPanic => b"SF_ERR_PANIC\0",
        }
    }
}

/// An error of the ABI layer: the core's, or one of the boundary's own.
#[derive(Debug)]
pub enum CError {
    /// An error of the core (names its value, limb, component).
    Core(schoenflies::Error),
    /// A required pointer argument is NULL.
    Null { arg: &'static str },
    /// A handle of the wrong kind or freed.
    Handle {
        arg: &'static str,
        expected: &'static str,
    },
    /// A text is not UTF-8 / TOML / JSON; `what` names the text (e.g. "spec").
    Parse { what: &'static str, detail: String },
    /// A key of a text is missing, unknown or has a bad value; `key` is the dotted key.
    Key {
        what: &'static str,
        key: String,
        detail: String,
    },
    /// A controller used with a robot it was not built for.
    WrongRobot,
    /// A time value that went backwards or is not finite.
    Time {
        arg: &'static str,
        value: f64,
        previous: f64,
    },
}

impl From<schoenflies::Error> for CError {
    fn from(e: schoenflies::Error) -> Self {
        CError::Core(e)
    }
}

impl CError {
    /// The status code of this error.
    pub fn status(&self) -> SfStatus {
        use schoenflies::Error as E;
        match self {
            CError::Core(e) => match e {
                E::Parameter { .. }
                | E::Invalid { .. }
                | E::OutOfRange { .. }
                | E::Shape { .. } => SfStatus::SfErrParameter,
                E::NonFinite { .. } | E::Overflow { .. } => SfStatus::SfErrNonFinite,
                E::Unreachable { .. } => SfStatus::SfErrUnreachable,
                E::Singular { .. } => SfStatus::SfErrSingular,
                E::NoConvergence { .. } => SfStatus::SfErrNoConvergence,
                E::WrongMode { .. } => SfStatus::SfErrWrongMode,
                E::NotPositiveDefinite { .. } => SfStatus::SfErrNotPositiveDefinite,
                // Not produced by any function of this ABI: a pose given with angles
                // (Inconsistent), time-optimal path timing (PathInfeasible).
                E::Inconsistent { .. } | E::PathInfeasible { .. } => SfStatus::SfErrParameter,
                E::Diverged { .. } => SfStatus::SfErrDiverged,
                // Not produced by this ABI (the stability analysis); closest: divergence.
                E::NoPeriodicOrbit { .. } => SfStatus::SfErrDiverged,
            },
            CError::Null { .. } => SfStatus::SfErrNullPointer,
            CError::Handle { .. } => SfStatus::SfErrInvalidHandle,
            CError::Parse { .. } => SfStatus::SfErrParse,
            CError::Key { .. } => SfStatus::SfErrParameter,
            CError::WrongRobot => SfStatus::SfErrWrongRobot,
            CError::Time { .. } => SfStatus::SfErrTime,
        }
    }
}

impl fmt::Display for CError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CError::Core(e) => write!(f, "{e}"),
            CError::Null { arg } => write!(f, "argument `{arg}` is NULL"),
            CError::Handle { arg, expected } => write!(
                f,
                "argument `{arg}` is not a live {expected} handle (another kind of handle, \
                 or already freed)"
            ),
            CError::Parse { what, detail } => write!(f, "{what}: {detail}"),
            CError::Key { what, key, detail } => write!(f, "{what}: `{key}` {detail}"),
            CError::WrongRobot => write!(
                f,
                "the controller was built for another robot (geometry, limbs or working mode \
                 differ): build it with this robot"
            ),
            CError::Time {
                arg,
                value,
                previous,
            } => {
                if value.is_finite() {
                    write!(
                        f,
                        "`{arg}` = {value} s is earlier than the previous step's {previous} s \
                         (call sf_controller_reset to restart the clock)"
                    )
                } else {
                    write!(f, "`{arg}` = {value} s must be finite")
                }
            }
        }
    }
}

pub type CResult<T> = Result<T, CError>;

/// Capacity of the thread-local message, NUL included; longer messages are truncated.
pub const SF_MESSAGE_CAPACITY: usize = 1024;

struct Message {
    buf: [u8; SF_MESSAGE_CAPACITY],
    len: usize,
}

impl fmt::Write for Message {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for ch in s.chars() {
            let ch = if ch == '\0' { '?' } else { ch };
            let n = ch.len_utf8();
            if self.len + n >= SF_MESSAGE_CAPACITY {
                return Err(fmt::Error);
            }
            ch.encode_utf8(&mut self.buf[self.len..self.len + n]);
            self.len += n;
        }
        Ok(())
    }
}

thread_local! {
    static LAST_ERROR: RefCell<Message> = const {
        RefCell::new(Message { buf: [0; SF_MESSAGE_CAPACITY], len: 0 })
    };
}

/// Record `function: message` as this thread's last error (truncated to the buffer).
fn record(function: &str, msg: fmt::Arguments<'_>) {
    LAST_ERROR.with(|m| {
        let mut m = m.borrow_mut();
        m.len = 0;
        // A full buffer ends the message early; what fits is kept.
        let _ = write!(m, "{function}: {msg}");
        let n = m.len;
        m.buf[n] = 0;
    });
}

/// Pointer to this thread's last error message (NUL-terminated; empty if none yet).
pub(crate) fn last_error_ptr() -> *const c_char {
    LAST_ERROR.with(|m| m.borrow().buf.as_ptr() as *const c_char)
}

/// Run an entry point: its error becomes the status and the thread's message; a panic is
/// caught (`SF_ERR_PANIC`) instead of unwinding into C.
#[inline]
pub(crate) fn guard(function: &'static str, f: impl FnOnce() -> CResult<()>) -> SfStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => SfStatus::SfOk,
        Ok(Err(e)) => {
            record(function, format_args!("{e}"));
            e.status()
        }
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .copied()
                .or_else(|| payload.downcast_ref::<String>().map(|s| s.as_str()))
                .unwrap_or("(no message)");
            record(
                function,
                format_args!("internal panic caught at the C boundary: {what}"),
            );
            SfStatus::SfErrPanic
        }
    }
}
