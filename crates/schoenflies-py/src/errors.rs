//! Core errors -> the exception classes of `schoenflies.errors`, with their fields set.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use schoenflies::Error;

/// Build the Python exception for a core error.
pub fn to_pyerr(e: Error) -> PyErr {
    Python::attach(|py| match build(py, &e) {
        Ok(err) => err,
        Err(fallback) => fallback,
    })
}

fn build(py: Python<'_>, e: &Error) -> PyResult<PyErr> {
    let class = match e {
        Error::Parameter { .. }
        | Error::Invalid { .. }
        | Error::OutOfRange { .. }
        | Error::Shape { .. } => "ParameterError",
        Error::NonFinite { .. } | Error::Inconsistent { .. } => "ParameterError",
        Error::Overflow { .. } => "ParameterError",
        Error::Unreachable { .. } => "UnreachablePoseError",
        Error::Singular { .. } | Error::NotPositiveDefinite { .. } => "SingularityError",
        Error::NoConvergence { .. } => "ConvergenceError",
        Error::WrongMode { .. } => "WorkingModeError",
        Error::Diverged { .. } => "SimulationDivergedError",
        Error::NoPeriodicOrbit { .. } => "PeriodicOrbitError",
        Error::PathInfeasible { .. } => "InfeasiblePathError",
    };
    let module = py.import("schoenflies.errors")?;
    let cls = module.getattr(class)?;
    let kw = PyDict::new(py);
    if let Some(s) = e.sample() {
        kw.set_item("sample", s)?;
    }
    if let Some(l) = e.limb() {
        kw.set_item("limb", l + 1)?;
    }
    match e {
        Error::Parameter { key, value, .. } | Error::OutOfRange { key, value, .. } => {
            kw.set_item("key", *key)?;
            kw.set_item("value", *value)?;
        }
        Error::NonFinite { value, what, .. } => {
            kw.set_item("key", *what)?;
            kw.set_item("value", *value)?;
        }
        Error::Invalid { key, .. } => kw.set_item("key", *key)?,
        Error::Overflow { cause, .. } => kw.set_item("key", *cause)?,
        Error::Singular { measure, .. } => kw.set_item("value", *measure)?,
        Error::NoConvergence { residual, .. } => kw.set_item("value", *residual)?,
        Error::Diverged {
            time, value, step, ..
        } => {
            kw.set_item("time", *time)?;
            kw.set_item("sample", *step)?;
            kw.set_item("value", *value)?;
        }
        Error::NoPeriodicOrbit {
            cycles,
            iterations,
            residual,
            growth,
            time,
            value,
            ..
        } => {
            kw.set_item("growth", *growth)?;
            kw.set_item("residual", *residual)?;
            kw.set_item("cycles", *cycles)?;
            kw.set_item("iterations", *iterations)?;
            if time.is_finite() {
                kw.set_item("time", *time)?;
            }
            kw.set_item("value", *value)?;
        }
        Error::Inconsistent { difference, .. } => {
            kw.set_item("key", "pose")?;
            kw.set_item("value", *difference)?;
        }
        Error::Unreachable { discriminant, .. } => {
            kw.set_item("key", "pose")?;
            kw.set_item("value", *discriminant)?;
        }
        Error::Shape { what, got, .. } => {
            kw.set_item("key", *what)?;
            kw.set_item("value", *got)?;
        }
        Error::PathInfeasible { needed, s, .. } => {
            kw.set_item("value", *needed)?;
            kw.set_item("s", *s)?;
        }
        Error::WrongMode { .. } | Error::NotPositiveDefinite { .. } => {}
    }
    let inst = cls.call((e.to_string(),), Some(&kw))?;
    Ok(PyErr::from_value(inst))
}

/// A `ParameterError` raised by the bindings themselves.
pub fn parameter_error(key: &str, message: String) -> PyErr {
    Python::attach(|py| {
        let make = || -> PyResult<PyErr> {
            let cls = py.import("schoenflies.errors")?.getattr("ParameterError")?;
            let kw = PyDict::new(py);
            kw.set_item("key", key)?;
            Ok(PyErr::from_value(cls.call((message.clone(),), Some(&kw))?))
        };
        make().unwrap_or_else(|e| e)
    })
}
