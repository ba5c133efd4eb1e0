//! # schoenflies-c
//!
//! The C ABI of the schoenflies core for real-time control loops (EtherCAT masters,
//! ros2_control hardware interfaces, PLC runtimes). The header is `include/schoenflies.h` at
//! the repository root, generated from this file by cbindgen (`tests/header.rs` fails when it
//! is stale; `SF_BLESS=1 cargo test -p schoenflies-c --release --test header` rewrites it).
//!
//! Opaque handles (`SfRobot`, `SfController`, `SfPlant`) and plain arrays of 4 doubles. Every
//! function returns an [`SfStatus`]; on failure `sf_last_error()` gives a thread-local
//! message naming the function, the argument or key, the value and where. Every entry point
//! runs under `catch_unwind`: no panic crosses the ABI. The control step does not allocate,
//! lock or do I/O (`tests/alloc.rs` counts allocations; `docs/realtime.md`).
//!
//! SI units: m, rad, s, N m. Pose `(x, y, z, phi)`, joints `theta_1..theta_4`.

// Indexed loops mirror the per-limb equations; `!(x > t)` is deliberate (true for NaN).
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod adapter;
pub mod robot;
pub mod spec;
pub mod status;
pub mod text;

use std::ffi::{c_char, c_int};
use std::ptr;

use nalgebra::Vector4;
use schoenflies::Model;

use adapter::{finite4, ControlStep, SimPlant};
use status::{guard, CError, CResult};
pub use status::{SfStatus, SF_MESSAGE_CAPACITY};

const MAGIC_ROBOT: u64 = 0x5346_5f52_4f42_4f54; // "SF_ROBOT"
const MAGIC_CONTROLLER: u64 = 0x5346_5f43_5452_4c52; // "SF_CTRLR"
const MAGIC_PLANT: u64 = 0x5346_5f50_4c41_4e54; // "SF_PLANT"
const MAGIC_FREED: u64 = 0x5346_5f46_5245_4544; // "SF_FREED"

/// A robot: its parameters and the model built from them. Immutable after construction.
#[repr(C)]
pub struct SfRobot {
    magic: u64,
    model: Model,
}

/// A controller: one control law (the core's `ControlLaw`, with its state) with its gains, its
/// own copy of the robot's model, and the state of a real-time step (forward-geometry warm
/// start, last time, clip flags, saturation counters).
#[repr(C)]
pub struct SfController {
    magic: u64,
    inner: ControlStep,
}

/// A simulated machine (the core's task-space rigid or lumped plant) for closed-loop tests.
#[repr(C)]
pub struct SfPlant {
    magic: u64,
    inner: SimPlant,
}

/// A handle type: its tag, its name in messages, and what it wraps.
trait Handle {
    const MAGIC: u64;
    const KIND: &'static str;
    type Inner;
    /// The handle of `inner`, tagged with [`Handle::MAGIC`].
    fn wrap(inner: Self::Inner) -> Self;
}
impl Handle for SfRobot {
    const MAGIC: u64 = MAGIC_ROBOT;
    const KIND: &'static str = "SfRobot";
    type Inner = Model;
    fn wrap(model: Model) -> Self {
        SfRobot {
            magic: Self::MAGIC,
            model,
        }
    }
}
impl Handle for SfController {
    const MAGIC: u64 = MAGIC_CONTROLLER;
    const KIND: &'static str = "SfController";
    type Inner = ControlStep;
    fn wrap(inner: ControlStep) -> Self {
        SfController {
            magic: Self::MAGIC,
            inner,
        }
    }
}
impl Handle for SfPlant {
    const MAGIC: u64 = MAGIC_PLANT;
    const KIND: &'static str = "SfPlant";
    type Inner = SimPlant;
    fn wrap(inner: SimPlant) -> Self {
        SfPlant {
            magic: Self::MAGIC,
            inner,
        }
    }
}

/// Check a handle: not NULL, aligned, and its tag is of kind `T` (every handle type starts
/// with its `u64` tag).
///
/// # Safety
/// `p` is NULL or points to memory of a handle returned by this library.
#[inline]
unsafe fn check<T: Handle>(p: *const T, arg: &'static str) -> CResult<()> {
    if p.is_null() {
        return Err(CError::Null { arg });
    }
    if (p as usize) % std::mem::align_of::<u64>() != 0 {
        return Err(CError::Handle {
            arg,
            expected: T::KIND,
        });
    }
    // SAFETY: every handle is a #[repr(C)] struct whose first field is the u64 tag.
    let tag = unsafe { ptr::read(p as *const u64) };
    if tag != T::MAGIC {
        return Err(CError::Handle {
            arg,
            expected: T::KIND,
        });
    }
    Ok(())
}

/// # Safety
/// As [`check`].
#[inline]
unsafe fn get<'a, T: Handle>(p: *const T, arg: &'static str) -> CResult<&'a T> {
    // SAFETY: checked to be a live handle of kind T.
    unsafe {
        check(p, arg)?;
        Ok(&*p)
    }
}

/// # Safety
/// As [`check`]; no other reference to `*p` is alive (one controller per thread).
#[inline]
unsafe fn get_mut<'a, T: Handle>(p: *mut T, arg: &'static str) -> CResult<&'a mut T> {
    // SAFETY: checked to be a live handle of kind T; exclusive by the caller's contract.
    unsafe {
        check(p, arg)?;
        Ok(&mut *p)
    }
}

/// Free a handle of kind `T` (NULL: nothing to do).
///
/// # Safety
/// `p` is NULL or a handle of this library not used afterwards.
unsafe fn free<T: Handle>(p: *mut T, arg: &'static str) -> CResult<()> {
    if p.is_null() {
        return Ok(());
    }
    // SAFETY: checked live handle, created by Box::into_raw; the tag is overwritten so a
    // second free is reported (best effort) instead of freeing twice.
    unsafe {
        check(p, arg)?;
        ptr::write(p as *mut u64, MAGIC_FREED);
        drop(Box::from_raw(p));
    }
    Ok(())
}

/// Read 4 doubles (no alignment required).
///
/// # Safety
/// `p` is NULL or points to 4 readable doubles.
#[inline]
unsafe fn read4(p: *const f64, arg: &'static str) -> CResult<Vector4<f64>> {
    if p.is_null() {
        return Err(CError::Null { arg });
    }
    // SAFETY: the caller passes 4 readable doubles.
    let a = unsafe { ptr::read_unaligned(p as *const [f64; 4]) };
    Ok(Vector4::new(a[0], a[1], a[2], a[3]))
}

/// An output pointer, checked before any work is done.
#[inline]
fn out_ptr<T>(p: *mut T, arg: &'static str) -> CResult<*mut T> {
    if p.is_null() {
        Err(CError::Null { arg })
    } else {
        Ok(p)
    }
}

/// Write 4 doubles (no alignment required).
///
/// # Safety
/// `p` is non-NULL and points to 4 writable doubles.
#[inline]
unsafe fn write4(p: *mut f64, v: &Vector4<f64>) {
    // SAFETY: the caller passes 4 writable doubles.
    unsafe { ptr::write_unaligned(p as *mut [f64; 4], [v[0], v[1], v[2], v[3]]) }
}

/// Store a new handle of `inner` into `*out` (which was set to NULL on entry).
///
/// # Safety
/// `out` is non-NULL and writable.
unsafe fn put_handle<T: Handle>(out: *mut *mut T, inner: T::Inner) {
    // SAFETY: the caller checked `out`.
    unsafe { *out = Box::into_raw(Box::new(T::wrap(inner))) }
}

/// Check `out` and set `*out = NULL`, so a failed constructor leaves NULL behind.
///
/// # Safety
/// `out` is NULL or writable.
unsafe fn clear_out<T>(out: *mut *mut T, arg: &'static str) -> CResult<()> {
    let out = out_ptr(out, arg)?;
    // SAFETY: non-NULL and writable by the caller's contract.
    unsafe { *out = ptr::null_mut() };
    Ok(())
}

// --------------------------------------------------------------------------------------------
// Status, errors, version
// --------------------------------------------------------------------------------------------

/// The library version, e.g. `"0.1.0"` (static string).
#[no_mangle]
pub extern "C" fn sf_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr() as *const c_char
}

/// The name of a status code, e.g. `"SF_ERR_UNREACHABLE"` (static string;
/// `"SF_UNKNOWN_STATUS"` for a value that is not a status).
#[no_mangle]
pub extern "C" fn sf_status_str(status: c_int) -> *const c_char {
    use SfStatus::*;
    let all = [
        SfOk,
        SfErrNullPointer,
        SfErrInvalidHandle,
        SfErrParse,
        SfErrParameter,
        SfErrNonFinite,
        SfErrUnreachable,
        SfErrSingular,
        SfErrNoConvergence,
        SfErrWrongMode,
        SfErrNotPositiveDefinite,
        SfErrDiverged,
        SfErrWrongRobot,
        SfErrTime,
        SfErrPanic,
    ];
    match all.iter().find(|s| **s as c_int == status) {
        Some(s) => s.c_name().as_ptr() as *const c_char,
        None => c"SF_UNKNOWN_STATUS".as_ptr(),
    }
}

/// The message of the last failing `sf_*` call on the calling thread: the function, the
/// argument or key, the value and where (limb, component). Never NULL (empty before the first
/// error). Successful calls do not clear it. The string is owned by the library and valid
/// until the next failing call on this thread; copy it to keep it. At most 1023 bytes
/// (longer messages are truncated). Recording a message never allocates.
#[no_mangle]
pub extern "C" fn sf_last_error() -> *const c_char {
    status::last_error_ptr()
}

// --------------------------------------------------------------------------------------------
// Robot and geometry
// --------------------------------------------------------------------------------------------

/// Build a robot from the text of a robot file (TOML, the format of `docs/parameters.md`;
/// e.g. `python/schoenflies/data/prototype.toml`). On success `*out` is a new robot, to be
/// freed with `sf_robot_free`; on failure `*out` is NULL and the message names the key
/// (`SF_ERR_PARSE`, `SF_ERR_PARAMETER`).
///
/// # Safety
/// `text` is NULL or a NUL-terminated string; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sf_robot_from_toml(
    text: *const c_char,
    out: *mut *mut SfRobot,
) -> SfStatus {
    guard("sf_robot_from_toml", || unsafe {
        clear_out(out, "out")?;
        let text = text::c_text(text, "text")?;
        let model = robot::model_from_toml(text)?;
        put_handle(out, model);
        Ok(())
    })
}

/// The seed paper's prototype robot (the default of the Python package). Free with
/// `sf_robot_free`.
///
/// # Safety
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sf_robot_prototype(out: *mut *mut SfRobot) -> SfStatus {
    guard("sf_robot_prototype", || unsafe {
        clear_out(out, "out")?;
        let model = Model::new(schoenflies::RobotParams::prototype())?;
        put_handle(out, model);
        Ok(())
    })
}

/// Free a robot (NULL: nothing to do). Controllers and plants built from it keep their own
/// copy of the model and stay valid.
///
/// # Safety
/// `robot` is NULL or a robot of this library, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn sf_robot_free(robot: *mut SfRobot) -> SfStatus {
    guard("sf_robot_free", || unsafe { free(robot, "robot") })
}

/// The robot's home pose `pose[4]` (x, y, z [m], phi [rad]): on the vertical axis below the
/// base centre, phi = 0, mid-way along the reachable, well-conditioned interval.
///
/// # Safety
/// `robot` is NULL or a robot; `pose` is NULL or 4 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn sf_robot_home(robot: *const SfRobot, pose: *mut f64) -> SfStatus {
    guard("sf_robot_home", || unsafe {
        let r = get(robot, "robot")?;
        let pose = out_ptr(pose, "pose")?;
        write4(pose, &r.model.home);
        Ok(())
    })
}

/// Inverse geometry in the robot's working mode: `theta[4]` [rad] of `pose[4]`
/// (x, y, z [m], phi [rad]). `SF_ERR_UNREACHABLE` names the limb whose loop cannot close.
///
/// # Safety
/// `robot` is NULL or a robot; `pose`, `theta` are NULL or 4 doubles.
#[no_mangle]
pub unsafe extern "C" fn sf_inverse_kinematics(
    robot: *const SfRobot,
    pose: *const f64,
    theta: *mut f64,
) -> SfStatus {
    guard("sf_inverse_kinematics", || unsafe {
        let r = get(robot, "robot")?;
        let pose = read4(pose, "pose")?;
        let theta = out_ptr(theta, "theta")?;
        finite4("pose", &pose)?;
        let th = r.model.inverse_kinematics(&pose, r.model.params.mode)?;
        write4(theta, &th);
        Ok(())
    })
}

/// Forward geometry: the pose `pose[4]` of `theta[4]` [rad] in the robot's working mode, by
/// Newton iteration from `guess[4]` (e.g. the previous pose, or `sf_robot_home`).
/// `SF_ERR_NO_CONVERGENCE`, or `SF_ERR_WRONG_MODE` if the assembly found is in another mode.
///
/// # Safety
/// `robot` is NULL or a robot; `theta`, `guess`, `pose` are NULL or 4 doubles.
#[no_mangle]
pub unsafe extern "C" fn sf_forward_kinematics(
    robot: *const SfRobot,
    theta: *const f64,
    guess: *const f64,
    pose: *mut f64,
) -> SfStatus {
    guard("sf_forward_kinematics", || unsafe {
        let r = get(robot, "robot")?;
        let theta = read4(theta, "theta")?;
        let guess = read4(guess, "guess")?;
        let pose = out_ptr(pose, "pose")?;
        finite4("theta", &theta)?;
        finite4("guess", &guess)?;
        let p = r
            .model
            .forward_kinematics(&theta, Some(&guess), r.model.params.mode)?;
        write4(pose, &p);
        Ok(())
    })
}

/// The exact joint reference of one Cartesian sample (what the controller tracks):
/// `theta[4]` by inverse geometry, `theta_dot = J_theta^-1 J_x pose_dot`,
/// `theta_ddot = J_theta^-1 (J_x pose_ddot - beta)`. Inputs `pose[4]` [m, rad],
/// `pose_dot[4]` [m/s, rad/s], `pose_ddot[4]` [m/s^2, rad/s^2]; outputs [rad], [rad/s],
/// [rad/s^2].
///
/// # Safety
/// `robot` is NULL or a robot; every array is NULL or 4 doubles.
#[no_mangle]
pub unsafe extern "C" fn sf_joint_reference(
    robot: *const SfRobot,
    pose: *const f64,
    pose_dot: *const f64,
    pose_ddot: *const f64,
    theta: *mut f64,
    theta_dot: *mut f64,
    theta_ddot: *mut f64,
) -> SfStatus {
    guard("sf_joint_reference", || unsafe {
        let r = get(robot, "robot")?;
        let (p, pd, pdd) = (
            read4(pose, "pose")?,
            read4(pose_dot, "pose_dot")?,
            read4(pose_ddot, "pose_ddot")?,
        );
        let (o1, o2, o3) = (
            out_ptr(theta, "theta")?,
            out_ptr(theta_dot, "theta_dot")?,
            out_ptr(theta_ddot, "theta_ddot")?,
        );
        finite4("pose", &p)?;
        let [a, b, c] = r
            .model
            .joint_reference(&p, &pd, &pdd, r.model.params.mode)?;
        write4(o1, &a);
        write4(o2, &b);
        write4(o3, &c);
        Ok(())
    })
}

// --------------------------------------------------------------------------------------------
// Controller
// --------------------------------------------------------------------------------------------

/// Build a controller for `robot` from a spec: a TOML or JSON text naming the law and its
/// gains in the vocabulary of the Python dataclasses (`schoenflies.control`), e.g.
/// `law = "computed_torque"\nkp = 955.0\nkd = 1000.0\nlam = 0.5` or
/// `{"law": "pd", "kp": 40.0, "kd": 2.0}`. Laws: every law of the core's registry
/// (`schoenflies::control::LAWS`, listed in `docs/realtime.md`) by its name, with its gains
/// and defaults; keys `kp`, `kd`, `ki`,
/// `integral_limit`, `lam`, `model`, `friction`, `torque_limits`, `payload`, `control_rate`
/// (see `docs/realtime.md`; `control_rate` defaults to the robot file's `drive.control_rate`). The law is built by the core's registry; the controller copies
/// the robot's model. Free with `sf_controller_free`. Not real-time: call before the loop
/// starts.
///
/// # Safety
/// `robot` is NULL or a robot; `spec` is NULL or a NUL-terminated string; `out` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn sf_controller_new(
    robot: *const SfRobot,
    spec: *const c_char,
    out: *mut *mut SfController,
) -> SfStatus {
    guard("sf_controller_new", || unsafe {
        clear_out(out, "out")?;
        let r = get(robot, "robot")?;
        let text = text::c_text(spec, "spec")?;
        let spec = spec::controller_spec(text)?;
        let inner = ControlStep::new(&r.model, &spec)?;
        put_handle(out, inner);
        Ok(())
    })
}

/// Free a controller (NULL: nothing to do).
///
/// # Safety
/// `ctl` is NULL or a controller of this library, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn sf_controller_free(ctl: *mut SfController) -> SfStatus {
    guard("sf_controller_free", || unsafe { free(ctl, "ctl") })
}

/// Reset a controller's state: the law's own (the integral of `pid_computed_torque`), the
/// forward-geometry warm start, the last time, the saturation counters (e.g. before a new
/// run, or after the drives were disabled). Real-time safe.
///
/// # Safety
/// `ctl` is NULL or a controller, not used by another thread at the same time.
#[no_mangle]
pub unsafe extern "C" fn sf_controller_reset(ctl: *mut SfController) -> SfStatus {
    guard("sf_controller_reset", || unsafe {
        get_mut(ctl, "ctl")?.inner.reset();
        Ok(())
    })
}

/// One control step: the joint torques `tau[4]` [N m], clipped to the torque limits, for the
/// measured `theta[4]` [rad] and `theta_dot[4]` [rad/s] at time `t` [s] and the Cartesian
/// reference `pose_d[4]` [m, rad], `pose_dot_d[4]` [m/s, rad/s], `pose_ddot_d[4]`
/// [m/s^2, rad/s^2] at `t`. The controller computes the joint reference
/// (`sf_joint_reference`) and, for the laws with a model at the measured state
/// (`computed_torque`, `pd_gravity`), the measured pose by forward geometry warm-started at
/// its previous pose. `t` must not decrease between steps (`SF_ERR_TIME`; reset to restart).
/// A law with state (`pid_computed_torque`) advances it once per call by the spec's
/// `control_rate` (default the robot's `drive.control_rate`), with anti-windup from the previous step's clipping.
///
/// Real-time safe: no allocation, no lock, no I/O, bounded work (forward geometry: at most 60
/// Newton iterations, typically a few from the warm start). On any error `tau` is not written
/// and the controller's state is unchanged (except an integrator already advanced when the
/// law's model fails): the caller keeps its own safe fallback.
///
/// # Safety
/// `ctl` is NULL or a controller, not used by another thread at the same time; every array is
/// NULL or 4 doubles.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn sf_controller_step(
    ctl: *mut SfController,
    t: f64,
    theta: *const f64,
    theta_dot: *const f64,
    pose_d: *const f64,
    pose_dot_d: *const f64,
    pose_ddot_d: *const f64,
    tau: *mut f64,
) -> SfStatus {
    guard("sf_controller_step", || unsafe {
        let c = get_mut(ctl, "ctl")?;
        let theta = read4(theta, "theta")?;
        let theta_dot = read4(theta_dot, "theta_dot")?;
        let pose_d = read4(pose_d, "pose_d")?;
        let pose_dot_d = read4(pose_dot_d, "pose_dot_d")?;
        let pose_ddot_d = read4(pose_ddot_d, "pose_ddot_d")?;
        let tau = out_ptr(tau, "tau")?;
        let out = c
            .inner
            .step(t, &theta, &theta_dot, &pose_d, &pose_dot_d, &pose_ddot_d)?;
        write4(tau, &out);
        Ok(())
    })
}

/// Per joint, the number of steps since construction or reset whose command was clipped to
/// the torque limit: `counts[4]`.
///
/// # Safety
/// `ctl` is NULL or a controller; `counts` is NULL or 4 writable `uint64_t`.
#[no_mangle]
pub unsafe extern "C" fn sf_controller_saturation_counts(
    ctl: *const SfController,
    counts: *mut u64,
) -> SfStatus {
    guard("sf_controller_saturation_counts", || unsafe {
        let c = get(ctl, "ctl")?;
        let counts = out_ptr(counts, "counts")?;
        ptr::write_unaligned(counts as *mut [u64; 4], c.inner.saturation());
        Ok(())
    })
}

/// `SF_OK` if `ctl` was built for this robot (same limbs, geometry and working mode),
/// `SF_ERR_WRONG_ROBOT` if not: check at configuration time that the controller matches the
/// machine it will drive (e.g. the robot file loaded by the hardware interface).
///
/// # Safety
/// `ctl` is NULL or a controller; `robot` is NULL or a robot.
#[no_mangle]
pub unsafe extern "C" fn sf_controller_check_robot(
    ctl: *const SfController,
    robot: *const SfRobot,
) -> SfStatus {
    guard("sf_controller_check_robot", || unsafe {
        let c = get(ctl, "ctl")?;
        let r = get(robot, "robot")?;
        schoenflies::control::check_same_geometry(&r.model, c.inner.model())
            .map_err(|_| CError::WrongRobot)
    })
}

// --------------------------------------------------------------------------------------------
// Simulated plant
// --------------------------------------------------------------------------------------------

/// A simulated machine for closed-loop tests without hardware: the core's task-space plant
/// (the one `schoenflies.simulate` integrates) at `pose[4]` moving at `pose_dot[4]`. `spec`:
/// TOML or JSON with `model` ("rigid" | "lumped", default "rigid"), `friction` ("params" |
/// "none", default "params"), `substeps` (RK4 steps per period, 1 to 1000, default 1),
/// `payload` [kg] (default the robot's); `""` is the default plant. Free with `sf_plant_free`.
///
/// # Safety
/// `robot` is NULL or a robot; `spec` is NULL or a NUL-terminated string; `pose`, `pose_dot`
/// are NULL or 4 doubles; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sf_plant_new(
    robot: *const SfRobot,
    spec: *const c_char,
    pose: *const f64,
    pose_dot: *const f64,
    out: *mut *mut SfPlant,
) -> SfStatus {
    guard("sf_plant_new", || unsafe {
        clear_out(out, "out")?;
        let r = get(robot, "robot")?;
        let text = text::c_text(spec, "spec")?;
        let pose = read4(pose, "pose")?;
        let pose_dot = read4(pose_dot, "pose_dot")?;
        let spec = spec::plant_spec(text)?;
        let inner = SimPlant::new(&r.model, &spec, &pose, &pose_dot)?;
        put_handle(out, inner);
        Ok(())
    })
}

/// Free a plant (NULL: nothing to do).
///
/// # Safety
/// `plant` is NULL or a plant of this library, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn sf_plant_free(plant: *mut SfPlant) -> SfStatus {
    guard("sf_plant_free", || unsafe { free(plant, "plant") })
}

/// Advance the plant by one control period `period` [s] under the torque `tau[4]` [N m]
/// held constant (zero-order hold; classical RK4). `SF_ERR_DIVERGED` (with the time) if the
/// plant leaves its valid region; the state then stays at the start of the period.
///
/// # Safety
/// `plant` is NULL or a plant, not used by another thread at the same time; `tau` is NULL or
/// 4 doubles.
#[no_mangle]
pub unsafe extern "C" fn sf_plant_step(
    plant: *mut SfPlant,
    tau: *const f64,
    period: f64,
) -> SfStatus {
    guard("sf_plant_step", || unsafe {
        let p = get_mut(plant, "plant")?;
        let tau = read4(tau, "tau")?;
        p.inner.step(&tau, period)
    })
}

/// The plant's state: `pose[4]` [m, rad], `pose_dot[4]` [m/s, rad/s], and what encoders
/// and tachometers would read, `theta[4]` [rad] and `theta_dot[4]` [rad/s].
///
/// # Safety
/// `plant` is NULL or a plant; every array is NULL or 4 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn sf_plant_state(
    plant: *const SfPlant,
    pose: *mut f64,
    pose_dot: *mut f64,
    theta: *mut f64,
    theta_dot: *mut f64,
) -> SfStatus {
    guard("sf_plant_state", || unsafe {
        let p = get(plant, "plant")?;
        let outs = [
            out_ptr(pose, "pose")?,
            out_ptr(pose_dot, "pose_dot")?,
            out_ptr(theta, "theta")?,
            out_ptr(theta_dot, "theta_dot")?,
        ];
        let vals = p.inner.state()?;
        for (o, v) in outs.iter().zip(vals.iter()) {
            write4(*o, v);
        }
        Ok(())
    })
}

/// Simulated time of the plant since construction: `*t` [s].
///
/// # Safety
/// `plant` is NULL or a plant; `t` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn sf_plant_time(plant: *const SfPlant, t: *mut f64) -> SfStatus {
    guard("sf_plant_time", || unsafe {
        let p = get(plant, "plant")?;
        let t = out_ptr(t, "t")?;
        *t = p.inner.time();
        Ok(())
    })
}
