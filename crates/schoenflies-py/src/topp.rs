//! Time-optimal path parameterisation (`schoenflies::topp`). Conversion only.

use nalgebra::Vector4;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use schoenflies::topp::{self, PathPoint, Profile, ToppLimits};
use schoenflies::{Error, N_LIMBS};

use crate::conv::{row, rows4, same_len};
use crate::dynamics::{friction as friction_of, mass_model as mass_model_of};
use crate::errors::{parameter_error, to_pyerr};
use crate::model::Model;

fn vec4(v: &[f64], key: &str) -> PyResult<Vector4<f64>> {
    if v.len() != N_LIMBS {
        return Err(parameter_error(
            key,
            format!("{key}: expected 4 values, one per joint, got {}", v.len()),
        ));
    }
    Ok(Vector4::new(v[0], v[1], v[2], v[3]))
}

/// Time-optimal parameterisation of one rest-to-rest path segment.
///
/// `s` (2N-1,) interleaves the grid points (even rows) and the interval middles (odd rows);
/// `pose`, `pose_s`, `pose_ss` (2N-1, 4) are the path and its derivatives there. Returns a
/// dict: `s`, `x`, `t` of the grid, `u_start`, `u_end` of the intervals, `theta`, `theta_s`, `theta_ss` (N, 4) of the grid,
/// `torque_ratio`, `speed_ratio`, `torque_used` (4,), `passes`. Errors carry the row of `s`
/// as `sample` (path-dynamics errors) or the grid index (`PathInfeasible`).
#[pyfunction]
#[pyo3(signature = (model, s, pose, pose_s, pose_ss, torque_limits, speed_limits, mass_model="rigid", friction="plant", s_dot_start=0.0, s_dot_end=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn time_optimal<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    s: PyReadonlyArray1<'py, f64>,
    pose: PyReadonlyArray2<'py, f64>,
    pose_s: PyReadonlyArray2<'py, f64>,
    pose_ss: PyReadonlyArray2<'py, f64>,
    torque_limits: Vec<f64>,
    speed_limits: Vec<f64>,
    mass_model: &str,
    friction: &str,
    s_dot_start: f64,
    s_dot_end: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let m = &model.inner;
    let mm = mass_model_of(m, mass_model)?;
    let fr = friction_of(m, friction, 0.0)?;
    let limits = ToppLimits {
        torque: vec4(&torque_limits, "torque_limits")?,
        speed: vec4(&speed_limits, "speed_limits")?,
    };
    let sv = s.as_array();
    let (pv, dv, ddv) = (
        rows4(&pose, "pose")?,
        rows4(&pose_s, "pose_s")?,
        rows4(&pose_ss, "pose_ss")?,
    );
    let rows = sv.len();
    same_len(rows, pv.nrows(), "pose")?;
    same_len(rows, dv.nrows(), "pose_s")?;
    same_len(rows, ddv.nrows(), "pose_ss")?;
    if rows < 3 || rows % 2 == 0 {
        return Err(parameter_error(
            "s",
            format!(
                "s: expected 2 N - 1 rows (grid points and interval middles, N >= 2), got {rows}"
            ),
        ));
    }
    let s_all: Vec<f64> = sv.iter().copied().collect();
    let mode = m.params.mode;
    let out = py
        .detach(|| -> Result<_, Error> {
            let mut grid = Vec::with_capacity(rows / 2 + 1);
            let mut mid = Vec::with_capacity(rows / 2);
            let mut s_grid = Vec::with_capacity(rows / 2 + 1);
            for (k, &sk) in s_all.iter().enumerate() {
                let p = m
                    .path_point(&mm, &fr, &row(&pv, k), &row(&dv, k), &row(&ddv, k), mode)
                    .map_err(|e| e.at_sample(k))?;
                if k % 2 == 0 {
                    grid.push(p);
                    s_grid.push(sk);
                } else {
                    mid.push(p);
                }
            }
            let prof = topp::time_optimal(&s_grid, &grid, &mid, &limits, s_dot_start, s_dot_end)?;
            Ok((s_grid, grid, prof))
        })
        .map_err(to_pyerr)?;
    let (s_grid, grid, prof) = out;
    let n = grid.len();
    let pick = |f: fn(&PathPoint) -> Vector4<f64>| {
        let mut a = Array2::zeros((n, N_LIMBS));
        for (k, p) in grid.iter().enumerate() {
            let v = f(p);
            for c in 0..N_LIMBS {
                a[(k, c)] = v[c];
            }
        }
        a.into_pyarray(py)
    };
    let d = PyDict::new(py);
    d.set_item("s", Array1::from(s_grid).into_pyarray(py))?;
    d.set_item("x", Array1::from(prof.x).into_pyarray(py))?;
    d.set_item("u_start", Array1::from(prof.u_start).into_pyarray(py))?;
    d.set_item("u_end", Array1::from(prof.u_end).into_pyarray(py))?;
    d.set_item("t", Array1::from(prof.t).into_pyarray(py))?;
    d.set_item("theta", pick(|p| p.theta))?;
    d.set_item("theta_s", pick(|p| p.theta_s))?;
    d.set_item("theta_ss", pick(|p| p.theta_ss))?;
    d.set_item("torque_ratio", prof.torque_ratio.as_slice().to_vec())?;
    d.set_item("speed_ratio", prof.speed_ratio.as_slice().to_vec())?;
    d.set_item("torque_used", prof.torque_used.as_slice().to_vec())?;
    d.set_item("worst_interval", prof.worst_interval.to_vec())?;
    d.set_item("passes", prof.passes)?;
    Ok(d)
}

/// `(s, s_dot, s_ddot)` of a profile (the arrays of [`time_optimal`]'s dict) at `times` [s];
/// `right`: at a grid time, the interval that starts there.
#[pyfunction]
#[pyo3(signature = (s, x, u_start, u_end, t, times, right=true))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn profile_sample<'py>(
    py: Python<'py>,
    s: PyReadonlyArray1<'py, f64>,
    x: PyReadonlyArray1<'py, f64>,
    u_start: PyReadonlyArray1<'py, f64>,
    u_end: PyReadonlyArray1<'py, f64>,
    t: PyReadonlyArray1<'py, f64>,
    times: PyReadonlyArray1<'py, f64>,
    right: bool,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
)> {
    let v = |a: &PyReadonlyArray1<'py, f64>| a.as_array().iter().copied().collect::<Vec<f64>>();
    let n = s.len()?;
    same_len(n, x.len()?, "x")?;
    same_len(n, t.len()?, "t")?;
    if n < 2 {
        return Err(parameter_error(
            "s",
            format!("s: expected at least 2 grid points, got {n}"),
        ));
    }
    same_len(n - 1, u_start.len()?, "u_start")?;
    same_len(n - 1, u_end.len()?, "u_end")?;
    let prof = Profile {
        s: v(&s),
        x: v(&x),
        u_start: v(&u_start),
        u_end: v(&u_end),
        t: v(&t),
        torque_ratio: Vector4::zeros(),
        speed_ratio: Vector4::zeros(),
        worst_interval: [0; N_LIMBS],
        torque_used: Vector4::zeros(),
        passes: 0,
    };
    let tv = times.as_array();
    let m = tv.len();
    let (mut a, mut b, mut c) = (Array1::zeros(m), Array1::zeros(m), Array1::zeros(m));
    for (k, &tt) in tv.iter().enumerate() {
        if !tt.is_finite() {
            return Err(parameter_error(
                "times",
                format!("times[{k}] = {tt} s is not finite"),
            ));
        }
        let (sg, sd, sdd) = prof.sample(tt, right);
        a[k] = sg;
        b[k] = sd;
        c[k] = sdd;
    }
    Ok((a.into_pyarray(py), b.into_pyarray(py), c.into_pyarray(py)))
}
