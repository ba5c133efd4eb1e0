//! The one place where Python objects become core types (shapes and dtypes checked here;
//! the core keeps `debug_assert!`s only).

use nalgebra::Vector4;
use numpy::ndarray::ArrayView2;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyAnyMethods, PyBool, PyDict, PyDictMethods};
use schoenflies::params::schema::{self, Kind, Value};
use schoenflies::params::{DriveParams, RobotParams};
use schoenflies::{Mode, N_LIMBS};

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

/// One value per joint (`what` [unit]) -> `Vector4`; another count is a `ParameterError`
/// naming `what`.
pub fn per_joint(v: &[f64], what: &str, unit: &str) -> PyResult<Vector4<f64>> {
    if v.len() != N_LIMBS {
        return Err(parameter_error(
            what,
            format!(
                "{what}: expected 4 values [{unit}], one per joint, got {}",
                v.len()
            ),
        ));
    }
    Ok(Vector4::new(v[0], v[1], v[2], v[3]))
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

/// A flat dict of dotted keys (`geometry.b`, `limb.tilt` (4 values), ...) -> `RobotParams`.
///
/// Driven by the core's schema ([`schema::SCHEMA`]): every row is read from the dict and
/// converted to a [`Value`] of its kind; a missing key, a key the schema does not know, or a
/// value of the wrong type is a `ParameterError` naming the key (a renamed key names its
/// replacement). The values' ranges are checked by the core when the model is built.
pub fn params_from_dict(d: &Bound<'_, PyDict>) -> PyResult<RobotParams> {
    for (k, _) in d.iter() {
        let k: String = k.extract()?;
        if schema::spec(&k).is_none() {
            let msg = format!("parameter `{k}` {}", schema::unknown_key_hint(&k));
            return Err(parameter_error(&k, msg));
        }
    }
    let mut p = RobotParams::prototype();
    for s in schema::SCHEMA {
        let v = d
            .get_item(s.key)?
            .ok_or_else(|| parameter_error(s.key, format!("missing parameter `{}`", s.key)))?;
        let value = value_of(s, &v)?;
        if !(s.set)(&mut p, value) {
            return Err(parameter_error(
                s.key,
                format!("parameter `{}`: value of the wrong kind", s.key),
            ));
        }
    }
    Ok(p)
}

/// The drive of a run (`[drive]` leaf -> value, every leaf, e.g. `{"control_rate": 4000.0,
/// ...}`) -> [`DriveParams`], each value converted by its schema row; an unknown, missing or
/// wrongly typed entry is a `ParameterError` naming `drive.<leaf>`. Not yet checked: the
/// caller runs [`DriveParams::check`].
pub fn drive_from_dict(d: &Bound<'_, PyDict>) -> PyResult<DriveParams> {
    for (k, _) in d.iter() {
        let leaf: String = k.extract()?;
        let key = format!("drive.{leaf}");
        if schema::spec(&key).is_none() {
            return Err(parameter_error(
                &key,
                format!("drive key `{leaf}` {}", schema::unknown_key_hint(&key)),
            ));
        }
    }
    let mut p = RobotParams::prototype();
    for s in schema::SCHEMA.iter().filter(|s| s.section() == "drive") {
        let leaf = &s.key["drive.".len()..];
        let v = d
            .get_item(leaf)?
            .ok_or_else(|| parameter_error(s.key, format!("missing drive key `{}`", s.key)))?;
        if !(s.set)(&mut p, value_of(s, &v)?) {
            return Err(parameter_error(
                s.key,
                format!("parameter `{}`: value of the wrong kind", s.key),
            ));
        }
    }
    Ok(p.drive)
}

fn wrong_type(s: &schema::Spec, what: &str) -> PyErr {
    parameter_error(
        s.key,
        format!("parameter `{}` must be {what} [{}]", s.key, s.unit),
    )
}

fn choice(s: &schema::Spec, v: &Bound<'_, PyAny>) -> PyResult<usize> {
    let choices = s.kind.choices();
    let text: String = v
        .extract()
        .map_err(|_| wrong_type(s, &format!("one of {}", choices.join(", "))))?;
    choices.iter().position(|c| *c == text).ok_or_else(|| {
        parameter_error(
            s.key,
            format!(
                "parameter `{}` = {text:?}: expected one of {}",
                s.key,
                choices.join(", ")
            ),
        )
    })
}

fn n_values<T: for<'a, 'py> FromPyObject<'a, 'py> + Copy + Default, const N: usize>(
    s: &schema::Spec,
    v: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<[T; N]> {
    let list: Vec<T> = v.extract().map_err(|_| wrong_type(s, what))?;
    if list.len() != N {
        return Err(parameter_error(
            s.key,
            format!(
                "parameter `{}` must be {what}, got {} values",
                s.key,
                list.len()
            ),
        ));
    }
    let mut out = [T::default(); N];
    out.copy_from_slice(&list);
    Ok(out)
}

/// A bool anywhere in `v` (itself or an item of a list, one level deep per call): Python's
/// `True` is an int, which `extract::<f64>` would take as 1.0.
fn has_bool(v: &Bound<'_, PyAny>) -> bool {
    if v.is_instance_of::<PyBool>() {
        return true;
    }
    if v.is_instance_of::<pyo3::types::PyString>() {
        return false;
    }
    v.try_iter()
        .map(|it| it.flatten().any(|x| has_bool(&x)))
        .unwrap_or(false)
}

/// One Python value -> the [`Value`] of the row's kind.
fn value_of(s: &schema::Spec, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    if !matches!(s.kind, Kind::Choice(_) | Kind::LimbChoice(_) | Kind::Mode) && has_bool(v) {
        return Err(wrong_type(s, "a number (not True/False)"));
    }
    Ok(match s.kind {
        Kind::Real => Value::Real(v.extract::<f64>().map_err(|_| wrong_type(s, "a number"))?),
        Kind::PerJoint => Value::PerJoint(n_values(s, v, "4 numbers, one per joint")?),
        Kind::LimbReal => Value::LimbReal(n_values(s, v, "4 numbers, one per limb")?),
        Kind::Vector => Value::Vector(n_values(s, v, "3 numbers [x, y, z]")?),
        Kind::LimbPoint => {
            let pts: Vec<[f64; 3]> = v
                .extract()
                .map_err(|_| wrong_type(s, "4 points [x, y, z], one per limb"))?;
            if pts.len() != N_LIMBS {
                return Err(wrong_type(s, "4 points [x, y, z], one per limb"));
            }
            Value::LimbPoint(core::array::from_fn(|i| pts[i]))
        }
        Kind::Choice(_) => Value::Choice(choice(s, v)?),
        Kind::LimbChoice(_) => {
            let items: Vec<Bound<'_, PyAny>> = v
                .extract()
                .map_err(|_| wrong_type(s, "4 names, one per limb"))?;
            if items.len() != N_LIMBS {
                return Err(wrong_type(s, "4 names, one per limb"));
            }
            let mut out = [0usize; N_LIMBS];
            for i in 0..N_LIMBS {
                out[i] = choice(s, &items[i])?;
            }
            Value::LimbChoice(out)
        }
        Kind::Mode => {
            let text: String = v
                .extract()
                .map_err(|_| wrong_type(s, "a string such as \"-+-+\""))?;
            Value::Mode(mode(&text, s.key)?)
        }
    })
}

/// One [`Value`] -> its Python value (choices as their names).
fn py_value<'py>(py: Python<'py>, s: &schema::Spec, v: Value) -> PyResult<Bound<'py, PyAny>> {
    let names = s.kind.choices();
    Ok(match v {
        Value::Real(x) => x.into_pyobject(py)?.into_any(),
        Value::PerJoint(x) | Value::LimbReal(x) => x.to_vec().into_pyobject(py)?.into_any(),
        Value::Vector(x) => x.to_vec().into_pyobject(py)?.into_any(),
        Value::LimbPoint(x) => x
            .iter()
            .map(|p| p.to_vec())
            .collect::<Vec<_>>()
            .into_pyobject(py)?
            .into_any(),
        Value::Choice(k) => names[k].into_pyobject(py)?.into_any(),
        Value::LimbChoice(k) => k
            .iter()
            .map(|&i| names[i])
            .collect::<Vec<_>>()
            .into_pyobject(py)?
            .into_any(),
        Value::Mode(m) => m.to_string().into_pyobject(py)?.into_any(),
    })
}

/// `RobotParams` -> the flat dict of dotted keys (inverse of [`params_from_dict`]).
pub fn params_to_dict<'py>(py: Python<'py>, p: &RobotParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for s in schema::SCHEMA {
        d.set_item(s.key, py_value(py, s, (s.get)(p))?)?;
    }
    Ok(d)
}

/// The schema as a list of dicts: `key, kind, unit, min, max, min_open, doc, default,
/// choices` (the default is the prototype's value), for `schoenflies.params.SCHEMA`.
pub fn schema_rows<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    schema::SCHEMA
        .iter()
        .map(|s| {
            let d = PyDict::new(py);
            d.set_item("key", s.key)?;
            d.set_item("kind", s.kind.name())?;
            d.set_item("unit", s.unit)?;
            d.set_item("min", s.range.min)?;
            d.set_item("max", s.range.max)?;
            d.set_item("min_open", s.range.min_open)?;
            d.set_item("doc", s.doc)?;
            d.set_item("default", py_value(py, s, s.default_value())?)?;
            d.set_item("choices", s.kind.choices().to_vec())?;
            Ok(d)
        })
        .collect()
}

/// A name of one of the core's option enums (`FromStr` of the core: the one mapping of the
/// names) -> the enum; a name it does not know is a `ParameterError` naming `key` and the value.
pub fn parse_name<T>(s: &str, key: &str) -> PyResult<T>
where
    T: std::str::FromStr<Err = schoenflies::Error>,
{
    s.parse().map_err(|e| match e {
        schoenflies::Error::Invalid { reason, .. } => {
            parameter_error(key, format!("{key} = {s:?}: {reason}"))
        }
        other => crate::errors::to_pyerr(other),
    })
}

/// A 1-D array-like of real numbers (ints or floats; not bools, strings, objects), any length.
fn real_list(obj: &Bound<'_, PyAny>) -> Option<Vec<f64>> {
    let arr = obj.py().import("numpy").ok()?;
    let arr = arr.call_method1("asarray", (obj,)).ok()?;
    let kind: String = arr
        .getattr("dtype")
        .ok()?
        .getattr("kind")
        .ok()?
        .extract()
        .ok()?;
    let ndim: usize = arr.getattr("ndim").ok()?.extract().ok()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") || ndim != 1 {
        return None;
    }
    let arr = arr.call_method1("astype", ("float64",)).ok()?;
    arr.call_method0("tolist").ok()?.extract().ok()
}

/// Set the run option of row `spec` (the core's table, `sim::options::OPTIONS`) to the Python
/// value `v`: converted to the core's value of the row's kind, then checked by the core
/// (`RunOptions::set`); every error a `ParameterError` naming the key (and the value).
pub fn set_run_option(
    options: &mut schoenflies::sim::RunOptions,
    spec: &schoenflies::sim::options::OptionSpec,
    v: &Bound<'_, PyAny>,
) -> PyResult<()> {
    use schoenflies::sim::options::{Kind as K, Value as V};
    let key = spec.name;
    let show = || v.repr().map_or_else(|_| "?".into(), |r| r.to_string());
    let wrong = |what: &str| parameter_error(key, format!("{key} = {}: expected {what}", show()));
    let (text, reals, schedule);
    let value = match spec.kind {
        K::Bool => V::Bool(v.extract().map_err(|_| wrong("true or false"))?),
        K::Int => V::Int(v.extract().map_err(|_| {
            if v.is_instance_of::<pyo3::types::PyInt>() {
                wrong(&format!("a whole number, {}", spec.range.describe()))
            } else {
                wrong("a whole number")
            }
        })?),
        K::Real => V::Real(v.extract().map_err(|_| wrong("a real number"))?),
        K::Text => {
            text = v.extract::<String>().map_err(|_| wrong("a name"))?;
            V::Text(&text)
        }
        K::Reals4 => {
            reals = real_list(v).ok_or_else(|| wrong("4 real numbers"))?;
            V::Reals(&reals)
        }
        K::Schedule => {
            schedule = v
                .extract::<crate::payload::PayloadSchedule>()
                .map_err(|_| wrong("a payload schedule (schoenflies.PayloadSchedule)"))?
                .inner;
            V::Schedule(&schedule)
        }
    };
    options.set(key, value).map_err(|e| match e {
        schoenflies::Error::Invalid { reason, .. } => {
            parameter_error(key, format!("{key} = {}: {reason}", show()))
        }
        other => crate::errors::to_pyerr(other),
    })
}
