//! The one place where Python objects become core types (shapes and dtypes checked here;
//! the core keeps `debug_assert!`s only).

use nalgebra::Vector4;
use numpy::ndarray::ArrayView2;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyAnyMethods, PyDict, PyDictMethods};
use schoenflies::kinematics::Mode;
use schoenflies::params::{
    FrictionParams, Geometry, LimbParams, Limits, MassParams, RobotParams, SingularityParams,
};
use schoenflies::N_LIMBS;

use crate::errors::parameter_error;

/// A batch `(N, 4)` of float64, as an ndarray view; `what` names the argument in errors.
pub fn rows4<'a>(arr: &'a PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<ArrayView2<'a, f64>> {
    let v = arr.as_array();
    if v.shape()[1] != N_LIMBS {
        return Err(parameter_error(
            what,
            format!("{what}: expected shape (N, 4), got (N, {})", v.shape()[1]),
        ));
    }
    Ok(v)
}

/// Any array-like of 4 real numbers (ints or floats; not bools, strings, objects, complex)
/// -> `Vector4`; everything else is a `ParameterError` naming `what` (never PyO3's cast
/// message).
pub fn vec4_any(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector4<f64>> {
    let py = obj.py();
    let bad =
        |detail: String| parameter_error(what, format!("{what} must be 4 real numbers{detail}"));
    let arr = py
        .import("numpy")?
        .call_method1("asarray", (obj,))
        .map_err(|_| bad(" (not a ragged sequence)".into()))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        return Err(bad(format!(", got an array of dtype kind {kind:?}")));
    }
    let arr = arr.call_method1("astype", ("float64",))?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape != [N_LIMBS] {
        return Err(bad(format!(", got shape {shape:?}")));
    }
    let v: Vec<f64> = arr.call_method0("tolist")?.extract()?;
    Ok(Vector4::new(v[0], v[1], v[2], v[3]))
}

/// Row `k` of a `(N, 4)` view.
#[inline]
pub fn row(v: &ArrayView2<'_, f64>, k: usize) -> Vector4<f64> {
    Vector4::new(v[(k, 0)], v[(k, 1)], v[(k, 2)], v[(k, 3)])
}

/// Two batches must have the same number of samples.
pub fn same_len(a: usize, b: usize, what: &str) -> PyResult<()> {
    if a == b {
        Ok(())
    } else {
        Err(parameter_error(
            what,
            format!("{what}: expected {a} samples (as many as the first argument), got {b}"),
        ))
    }
}

/// Parse a working mode string such as `"-+-+"`.
pub fn mode(s: &str, key: &str) -> PyResult<Mode> {
    s.parse::<Mode>()
        .map_err(|e| parameter_error(key, format!("{key} = {s:?}: {e}")))
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| parameter_error(key, format!("missing parameter `{key}`")))
}

fn f(d: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
    item(d, key)?
        .extract::<f64>()
        .map_err(|_| parameter_error(key, format!("parameter `{key}` must be a number")))
}

fn arr4<T: for<'a, 'py> FromPyObject<'a, 'py> + Copy + Default>(
    d: &Bound<'_, PyDict>,
    key: &str,
) -> PyResult<[T; N_LIMBS]> {
    let v: Vec<T> = item(d, key)?.extract().map_err(|_| {
        parameter_error(
            key,
            format!("parameter `{key}` must be a list of 4 values, one per limb"),
        )
    })?;
    if v.len() != N_LIMBS {
        return Err(parameter_error(
            key,
            format!(
                "parameter `{key}` must have 4 values, one per limb, got {}",
                v.len()
            ),
        ));
    }
    let mut out = [T::default(); N_LIMBS];
    out.copy_from_slice(&v);
    Ok(out)
}

/// A flat dict of dotted keys (`geometry.b`, `limb.tilt` (4 values), ...) -> `RobotParams`.
pub fn params_from_dict(d: &Bound<'_, PyDict>) -> PyResult<RobotParams> {
    let bases: Vec<[f64; 3]> = item(d, "limb.base")?.extract().map_err(|_| {
        parameter_error(
            "limb.base",
            "parameter `limb.base` must be 4 points [x, y, z] in m".into(),
        )
    })?;
    if bases.len() != N_LIMBS {
        return Err(parameter_error(
            "limb.base",
            format!(
                "parameter `limb.base` must have 4 points, got {}",
                bases.len()
            ),
        ));
    }
    let pan: [f64; 4] = arr4(d, "limb.pan")?;
    let tilt: [f64; 4] = arr4(d, "limb.tilt")?;
    let attach: [f64; 4] = arr4(d, "limb.attach_angle")?;
    let upper: [bool; 4] = arr4(d, "limb.upper")?;
    let limbs = core::array::from_fn(|i| LimbParams {
        base: bases[i],
        pan: pan[i],
        tilt: tilt[i],
        attach_angle: attach[i],
        upper: upper[i],
    });
    let mode_s: String = item(d, "geometry.working_mode")?.extract().map_err(|_| {
        parameter_error(
            "geometry.working_mode",
            "geometry.working_mode must be a string".into(),
        )
    })?;
    Ok(RobotParams {
        limbs,
        geometry: Geometry {
            b: f(d, "geometry.b")?,
            l: f(d, "geometry.l")?,
            r: f(d, "geometry.r")?,
            h: f(d, "geometry.h")?,
            z0: f(d, "geometry.z0")?,
        },
        mode: mode(&mode_s, "geometry.working_mode")?,
        mass: MassParams {
            arm_mass: f(d, "inertia.arm_mass")?,
            arm_inertia: f(d, "inertia.arm_inertia")?,
            arm_com: f(d, "inertia.arm_com")?,
            rotor_inertia: f(d, "inertia.rotor_inertia")?,
            distal_mass: f(d, "inertia.distal_mass")?,
            upper_mass: f(d, "inertia.upper_mass")?,
            lower_mass: f(d, "inertia.lower_mass")?,
            ee_mass: f(d, "inertia.ee_mass")?,
            ee_inertia: f(d, "inertia.ee_inertia")?,
            payload: f(d, "inertia.payload")?,
            payload_inertia: f(d, "inertia.payload_inertia")?,
            gravity: f(d, "inertia.gravity")?,
        },
        friction: FrictionParams {
            viscous: arr4(d, "friction.viscous")?,
            coulomb: arr4(d, "friction.coulomb")?,
            velocity_scale: f(d, "friction.velocity_scale")?,
        },
        limits: Limits {
            theta_min: arr4(d, "limits.theta_min")?,
            theta_max: arr4(d, "limits.theta_max")?,
            torque_max: arr4(d, "limits.torque_max")?,
            arm_clearance: f(d, "limits.arm_clearance")?,
        },
        singularity: SingularityParams {
            characteristic_length: f(d, "singularity.characteristic_length")?,
            parallel_threshold: f(d, "singularity.parallel_threshold")?,
            serial_threshold: f(d, "singularity.serial_threshold")?,
        },
    })
}

/// `RobotParams` -> the flat dict of dotted keys (inverse of [`params_from_dict`]).
pub fn params_to_dict<'py>(py: Python<'py>, p: &RobotParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let bases: Vec<Vec<f64>> = p.limbs.iter().map(|l| l.base.to_vec()).collect();
    d.set_item("limb.base", bases)?;
    d.set_item("limb.pan", p.limbs.map(|l| l.pan).to_vec())?;
    d.set_item("limb.tilt", p.limbs.map(|l| l.tilt).to_vec())?;
    d.set_item(
        "limb.attach_angle",
        p.limbs.map(|l| l.attach_angle).to_vec(),
    )?;
    d.set_item("limb.upper", p.limbs.map(|l| l.upper).to_vec())?;
    let g = &p.geometry;
    d.set_item("geometry.b", g.b)?;
    d.set_item("geometry.l", g.l)?;
    d.set_item("geometry.r", g.r)?;
    d.set_item("geometry.h", g.h)?;
    d.set_item("geometry.z0", g.z0)?;
    d.set_item("geometry.working_mode", p.mode.to_string())?;
    let m = &p.mass;
    for (k, v) in [
        ("inertia.arm_mass", m.arm_mass),
        ("inertia.arm_inertia", m.arm_inertia),
        ("inertia.arm_com", m.arm_com),
        ("inertia.rotor_inertia", m.rotor_inertia),
        ("inertia.distal_mass", m.distal_mass),
        ("inertia.upper_mass", m.upper_mass),
        ("inertia.lower_mass", m.lower_mass),
        ("inertia.ee_mass", m.ee_mass),
        ("inertia.ee_inertia", m.ee_inertia),
        ("inertia.payload", m.payload),
        ("inertia.payload_inertia", m.payload_inertia),
        ("inertia.gravity", m.gravity),
        ("friction.velocity_scale", p.friction.velocity_scale),
        ("limits.arm_clearance", p.limits.arm_clearance),
        (
            "singularity.characteristic_length",
            p.singularity.characteristic_length,
        ),
        (
            "singularity.parallel_threshold",
            p.singularity.parallel_threshold,
        ),
        (
            "singularity.serial_threshold",
            p.singularity.serial_threshold,
        ),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item("friction.viscous", p.friction.viscous.to_vec())?;
    d.set_item("friction.coulomb", p.friction.coulomb.to_vec())?;
    d.set_item("limits.theta_min", p.limits.theta_min.to_vec())?;
    d.set_item("limits.theta_max", p.limits.theta_max.to_vec())?;
    d.set_item("limits.torque_max", p.limits.torque_max.to_vec())?;
    Ok(d)
}
