//! Batch dynamics: `dynamics_terms`, `inverse_dynamics`, `forward_dynamics`, `energy`,
//! `torque_profile`. Conversion only; the model lives in `schoenflies::dynamics`.

use nalgebra::Vector4;
use numpy::ndarray::{Array1, Array2, Array3, ArrayView2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use schoenflies::dynamics::{Friction, MassModel, MassModelKind};
use schoenflies::error::check_output;
use schoenflies::{Configuration, Error, N_LIMBS};

use crate::conv::{parse_name, row, rows4, same_len};
use crate::errors::{parameter_error, to_pyerr};
use crate::model::Model;

/// `"lumped"` (the paper's Eq. 21-22) or `"rigid"` (the plant) -> the mass model.
pub fn mass_model(model: &schoenflies::Model, name: &str) -> PyResult<MassModel> {
    Ok(parse_name::<MassModelKind>(name, "model")?.build(model))
}

/// `"none"` or `"plant"` (the `[friction]` of the robot file), plus the paper's `lambda` term.
pub fn friction(model: &schoenflies::Model, name: &str, lam: f64) -> PyResult<Friction> {
    if !(lam.is_finite() && lam >= 0.0) {
        return Err(parameter_error(
            "lam",
            format!("lam = {lam} N m: must be finite and >= 0"),
        ));
    }
    match name {
        "none" => Ok(Friction::paper(lam)),
        "plant" => Ok(Friction::from_params(&model.params.friction, lam)),
        _ => Err(parameter_error(
            "friction",
            format!("friction = {name:?}: expected \"none\" or \"plant\""),
        )),
    }
}

fn put4(out: &mut Array2<f64>, k: usize, v: &Vector4<f64>) {
    for c in 0..N_LIMBS {
        out[(k, c)] = v[c];
    }
}

struct Batch<'a> {
    pose: numpy::ndarray::ArrayView2<'a, f64>,
    theta: numpy::ndarray::ArrayView2<'a, f64>,
    theta_dot: numpy::ndarray::ArrayView2<'a, f64>,
}

impl Batch<'_> {
    /// Every sample in turn: `pose` and `theta` one configuration (the core's
    /// [`Configuration::new`] checks it), `theta_dot` (and `extra`, named for errors) finite;
    /// then `f(k, configuration, theta_dot, extra)`.
    fn for_each(
        &self,
        m: &schoenflies::Model,
        extra: Option<(&ArrayView2<'_, f64>, &'static str)>,
        mut f: impl FnMut(usize, &Configuration, &Vector4<f64>, &Vector4<f64>) -> Result<(), Error>,
    ) -> Result<(), Error> {
        for k in 0..self.pose.nrows() {
            let (p, t, td) = (
                row(&self.pose, k),
                row(&self.theta, k),
                row(&self.theta_dot, k),
            );
            let cfg = Configuration::new(m, &p, &t).map_err(|e| e.at_sample(k))?;
            schoenflies::error::check_finite_at("theta_dot", td.as_slice(), k)?;
            let x = match extra {
                Some((v, what)) => {
                    let x = row(v, k);
                    schoenflies::error::check_finite_at(what, x.as_slice(), k)?;
                    x
                }
                None => Vector4::zeros(),
            };
            f(k, &cfg, &td, &x)?;
        }
        Ok(())
    }
}

fn batch<'a>(
    pose: &'a PyReadonlyArray2<'_, f64>,
    theta: &'a PyReadonlyArray2<'_, f64>,
    theta_dot: &'a PyReadonlyArray2<'_, f64>,
) -> PyResult<Batch<'a>> {
    let b = Batch {
        pose: rows4(pose, "pose")?,
        theta: rows4(theta, "theta")?,
        theta_dot: rows4(theta_dot, "theta_dot")?,
    };
    same_len(b.pose.nrows(), b.theta.nrows(), "theta")?;
    same_len(b.pose.nrows(), b.theta_dot.nrows(), "theta_dot")?;
    Ok(b)
}

/// `(M (N,4,4), c = C theta_dot (N,4), G (N,4))` of a consistent batch.
#[pyfunction]
#[pyo3(signature = (model, pose, theta, theta_dot, mass_model="lumped"))]
#[allow(clippy::type_complexity)]
pub fn dynamics_terms<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    pose: PyReadonlyArray2<'py, f64>,
    theta: PyReadonlyArray2<'py, f64>,
    theta_dot: PyReadonlyArray2<'py, f64>,
    mass_model: &str,
) -> PyResult<(
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
)> {
    let m = &model.inner;
    let mm = self::mass_model(m, mass_model)?;
    let b = batch(&pose, &theta, &theta_dot)?;
    let (mo, co, go) = py
        .detach(
            || -> Result<(Array3<f64>, Array2<f64>, Array2<f64>), Error> {
                let n = b.pose.nrows();
                let mut o = (
                    Array3::zeros((n, 4, 4)),
                    Array2::zeros((n, 4)),
                    Array2::zeros((n, 4)),
                );
                b.for_each(m, None, |k, cfg, td, _| {
                    let d = m.dynamics_terms(&mm, cfg, td);
                    check_output("c (velocity terms)", "theta_dot", d.c.as_slice())
                        .map_err(|e| e.at_sample(k))?;
                    for r in 0..4 {
                        for c in 0..4 {
                            o.0[(k, r, c)] = d.m[(r, c)];
                        }
                    }
                    put4(&mut o.1, k, &d.c);
                    put4(&mut o.2, k, &d.g);
                    Ok(())
                })?;
                Ok(o)
            },
        )
        .map_err(to_pyerr)?;
    Ok((
        mo.into_pyarray(py),
        co.into_pyarray(py),
        go.into_pyarray(py),
    ))
}

/// A core dynamics function of one sample: `(mm, friction, pose, theta, theta_dot, x) -> y`
/// (`Model::inverse_dynamics` with `x = theta_ddot`, `Model::forward_dynamics` with `x = tau`).
type SampleFn = fn(
    &schoenflies::Model,
    &MassModel,
    &Friction,
    &Configuration,
    &Vector4<f64>,
    &Vector4<f64>,
) -> Result<Vector4<f64>, Error>;

/// Finite inputs, a non-finite result `y` (tau or theta_ddot): name the input too large, the
/// rate (through the velocity terms or the friction) or `x` (theta_ddot or tau).
fn blame(
    m: &schoenflies::Model,
    mm: &MassModel,
    fr: &Friction,
    cfg: &Configuration,
    td: &Vector4<f64>,
    y: &Vector4<f64>,
    x_name: &'static str,
) -> Result<(), Error> {
    if y.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    let d = m.dynamics_terms(mm, cfg, td);
    check_output("c (velocity terms)", "theta_dot", d.c.as_slice())?;
    let f = fr.torque(cfg.theta(), td);
    check_output("friction torque", "theta_dot", f.as_slice())?;
    let what = if x_name == "tau" { "theta_ddot" } else { "tau" };
    check_output(what, x_name, y.as_slice())
}

/// The batch loop shared by inverse and forward dynamics; `x_name` names `x` in errors.
#[allow(clippy::too_many_arguments)]
fn second_order<'py>(
    py: Python<'py>,
    model: &Model,
    pose: &PyReadonlyArray2<'py, f64>,
    theta: &PyReadonlyArray2<'py, f64>,
    theta_dot: &PyReadonlyArray2<'py, f64>,
    x: &PyReadonlyArray2<'py, f64>,
    x_name: &'static str,
    mass_model: &str,
    friction: &str,
    lam: f64,
    f: SampleFn,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = &model.inner;
    let mm = self::mass_model(m, mass_model)?;
    let fr = self::friction(m, friction, lam)?;
    let b = batch(pose, theta, theta_dot)?;
    let xv = rows4(x, x_name)?;
    same_len(b.pose.nrows(), xv.nrows(), x_name)?;
    let out = py
        .detach(|| -> Result<Array2<f64>, Error> {
            let mut out = Array2::zeros((b.pose.nrows(), 4));
            b.for_each(m, Some((&xv, x_name)), |k, cfg, td, xk| {
                let y = f(m, &mm, &fr, cfg, td, xk).map_err(|e| e.at_sample(k))?;
                blame(m, &mm, &fr, cfg, td, &y, x_name).map_err(|e| e.at_sample(k))?;
                put4(&mut out, k, &y);
                Ok(())
            })?;
            Ok(out)
        })
        .map_err(to_pyerr)?;
    Ok(out.into_pyarray(py))
}

/// Joint torques `tau = M theta_ddot + c + G + f` [N m] (Eq. 23).
#[pyfunction]
#[pyo3(signature = (model, pose, theta, theta_dot, theta_ddot, mass_model="rigid", friction="none", lam=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    pose: PyReadonlyArray2<'py, f64>,
    theta: PyReadonlyArray2<'py, f64>,
    theta_dot: PyReadonlyArray2<'py, f64>,
    theta_ddot: PyReadonlyArray2<'py, f64>,
    mass_model: &str,
    friction: &str,
    lam: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    second_order(
        py,
        &model,
        &pose,
        &theta,
        &theta_dot,
        &theta_ddot,
        "theta_ddot",
        mass_model,
        friction,
        lam,
        |m, mm, fr, cfg, td, tdd| Ok(m.inverse_dynamics(mm, fr, cfg, td, tdd)),
    )
}

/// Joint accelerations `theta_ddot = M^-1 (tau - c - G - f)` [rad/s^2].
#[pyfunction]
#[pyo3(signature = (model, pose, theta, theta_dot, tau, mass_model="rigid", friction="none", lam=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn forward_dynamics<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    pose: PyReadonlyArray2<'py, f64>,
    theta: PyReadonlyArray2<'py, f64>,
    theta_dot: PyReadonlyArray2<'py, f64>,
    tau: PyReadonlyArray2<'py, f64>,
    mass_model: &str,
    friction: &str,
    lam: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    second_order(
        py,
        &model,
        &pose,
        &theta,
        &theta_dot,
        &tau,
        "tau",
        mass_model,
        friction,
        lam,
        schoenflies::Model::forward_dynamics,
    )
}

/// `(T (N,), V (N,))`: kinetic and potential energy [J] of a consistent batch.
#[pyfunction]
#[pyo3(signature = (model, pose, theta, theta_dot, mass_model="rigid"))]
pub fn energy<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    pose: PyReadonlyArray2<'py, f64>,
    theta: PyReadonlyArray2<'py, f64>,
    theta_dot: PyReadonlyArray2<'py, f64>,
    mass_model: &str,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
    let m = &model.inner;
    let mm = self::mass_model(m, mass_model)?;
    let b = batch(&pose, &theta, &theta_dot)?;
    let (t_out, v_out) = py
        .detach(|| -> Result<(Array1<f64>, Array1<f64>), Error> {
            let n = b.pose.nrows();
            let (mut t_out, mut v_out) = (Array1::zeros(n), Array1::zeros(n));
            b.for_each(m, None, |k, cfg, td, _| {
                (t_out[k], v_out[k]) = m.energy(&mm, cfg, td);
                check_output("kinetic energy T", "theta_dot", &[t_out[k]])
                    .map_err(|e| e.at_sample(k))?;
                Ok(())
            })?;
            Ok((t_out, v_out))
        })
        .map_err(to_pyerr)?;
    Ok((t_out.into_pyarray(py), v_out.into_pyarray(py)))
}

/// Friction torque `f(theta, theta_dot)` (N, 4) [N m] of the core's law (`friction`
/// `"none"` or `"plant"`, plus the paper's `lam` term); `viscous=False` leaves the viscous
/// part out (for a plant that applies it itself: MuJoCo's joint damping). Any angles.
#[pyfunction]
#[pyo3(signature = (model, theta, theta_dot, friction="plant", lam=0.0, viscous=true))]
pub fn friction_torque<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    theta: PyReadonlyArray2<'py, f64>,
    theta_dot: PyReadonlyArray2<'py, f64>,
    friction: &str,
    lam: f64,
    viscous: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let mut fr = self::friction(&model.inner, friction, lam)?;
    if !viscous {
        fr.viscous = [0.0; N_LIMBS];
    }
    let (tv, wv) = (rows4(&theta, "theta")?, rows4(&theta_dot, "theta_dot")?);
    same_len(tv.nrows(), wv.nrows(), "theta_dot")?;
    let out = py
        .detach(|| -> Result<Array2<f64>, Error> {
            let mut out = Array2::zeros((tv.nrows(), N_LIMBS));
            for k in 0..tv.nrows() {
                let (t, w) = (row(&tv, k), row(&wv, k));
                schoenflies::error::check_finite_at("theta", t.as_slice(), k)?;
                schoenflies::error::check_finite_at("theta_dot", w.as_slice(), k)?;
                put4(&mut out, k, &fr.torque(&t, &w));
            }
            Ok(out)
        })
        .map_err(to_pyerr)?;
    Ok(out.into_pyarray(py))
}

/// Motor-sizing figures of a torque history: dict of `(4,)` arrays `peak_torque` [N m],
/// `rms_torque` [N m], `peak_speed` [rad/s], `peak_power` [W].
#[pyfunction]
pub fn torque_profile<'py>(
    py: Python<'py>,
    tau: PyReadonlyArray2<'py, f64>,
    theta_dot: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let tv = rows4(&tau, "tau")?;
    let sv = rows4(&theta_dot, "theta_dot")?;
    same_len(tv.nrows(), sv.nrows(), "theta_dot")?;
    let tau: Vec<Vector4<f64>> = (0..tv.nrows()).map(|k| row(&tv, k)).collect();
    let td: Vec<Vector4<f64>> = (0..sv.nrows()).map(|k| row(&sv, k)).collect();
    let p = schoenflies::dynamics::torque_profile(&tau, &td).map_err(to_pyerr)?;
    let d = PyDict::new(py);
    d.set_item("peak_torque", p.peak_torque.as_slice().to_vec())?;
    d.set_item("rms_torque", p.rms_torque.as_slice().to_vec())?;
    d.set_item("peak_speed", p.peak_speed.as_slice().to_vec())?;
    d.set_item("peak_power", p.peak_power.as_slice().to_vec())?;
    Ok(d)
}
