//! Identification: the regressor `tau = Y pi` of `schoenflies::dynamics::regressor` for
//! batches of measured joint states. Conversion only.

use nalgebra::Vector4;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use schoenflies::dynamics::regressor::{Regressor, N_PARAMS, PARAMETER_NAMES, PARAMETER_UNITS};
use schoenflies::{DistalModel, RigidOptions, N_LIMBS};

use crate::conv::{rows4, same_len};
use crate::errors::{parameter_error, to_pyerr};
use crate::model::Model;

fn options(distal: &str) -> PyResult<RigidOptions> {
    let distal = match distal {
        "slender_rod" => DistalModel::SlenderRod,
        "end_masses" => DistalModel::EndMasses,
        other => {
            return Err(parameter_error(
                "distal",
                format!("distal = {other:?}: expected \"slender_rod\" or \"end_masses\""),
            ))
        }
    };
    Ok(RigidOptions { distal })
}

fn contiguous<'a>(a: &'a PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<&'a [f64]> {
    rows4(a, what)?;
    a.as_slice()
        .map_err(|_| parameter_error(what, format!("{what} must be C-contiguous")))
}

/// `(Y (N, 4, P), pose (N, 4))` of a batch of joint states (see `_core.pyi`).
#[pyfunction]
#[pyo3(signature = (model, theta, theta_dot, theta_ddot, *, distal="slender_rod", pose_guess=None))]
#[allow(clippy::type_complexity)]
pub fn regressor<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    theta: PyReadonlyArray2<'py, f64>,
    theta_dot: PyReadonlyArray2<'py, f64>,
    theta_ddot: PyReadonlyArray2<'py, f64>,
    distal: &str,
    pose_guess: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<(Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<f64>>)> {
    let m = &model.inner;
    let reg = Regressor::new(m, options(distal)?);
    let (th, thd, thdd) = (
        contiguous(&theta, "theta")?,
        contiguous(&theta_dot, "theta_dot")?,
        contiguous(&theta_ddot, "theta_ddot")?,
    );
    let n = th.len() / N_LIMBS;
    same_len(n, thd.len() / N_LIMBS, "theta_dot")?;
    same_len(n, thdd.len() / N_LIMBS, "theta_ddot")?;
    let guess = match &pose_guess {
        None => None,
        Some(g) => {
            let g = g.as_array();
            if g.len() != N_LIMBS {
                return Err(parameter_error(
                    "pose_guess",
                    format!("pose_guess: expected 4 values, got {}", g.len()),
                ));
            }
            Some(Vector4::new(g[0], g[1], g[2], g[3]))
        }
    };
    let (y, pose) = py
        .detach(|| {
            let mut y = Array3::<f64>::zeros((n, N_LIMBS, N_PARAMS));
            let mut pose = Array2::<f64>::zeros((n, N_LIMBS));
            reg.batch(
                th,
                thd,
                thdd,
                guess.as_ref(),
                pose.as_slice_mut().expect("contiguous"),
                y.as_slice_mut().expect("contiguous"),
            )?;
            Ok::<_, schoenflies::Error>((y, pose))
        })
        .map_err(to_pyerr)?;
    Ok((y.into_pyarray(py), pose.into_pyarray(py)))
}

/// The physical parameters `pi` (P,) of the model's robot file.
#[pyfunction]
pub fn regressor_parameters<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
) -> Bound<'py, PyArray1<f64>> {
    let pi = Regressor::parameters(&model.inner.params);
    Array1::from_iter(pi.iter().copied()).into_pyarray(py)
}

/// Register the identification functions and the parameter names and units.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(regressor, m)?)?;
    m.add_function(wrap_pyfunction!(regressor_parameters, m)?)?;
    m.add("REGRESSOR_NAMES", PyTuple::new(m.py(), PARAMETER_NAMES)?)?;
    m.add("REGRESSOR_UNITS", PyTuple::new(m.py(), PARAMETER_UNITS)?)?;
    Ok(())
}
