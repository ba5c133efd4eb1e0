//! Time-optimal path parameterisation (`schoenflies::topp`). Conversion only.

use nalgebra::Vector4;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use schoenflies::topp::ToppLimits;
use schoenflies::topp::{
    self, PathPlace, PathPoint, PieceError, PieceModel, PieceTiming, Profile, Refinement,
};
use schoenflies::N_LIMBS;

use crate::conv::{per_joint, row, rows4, same_len};
use crate::dynamics::{friction as friction_of, mass_model as mass_model_of};
use crate::errors::{parameter_error, to_pyerr};
use crate::model::Model;

fn rows_of(v: &PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<Vec<Vector4<f64>>> {
    let a = rows4(v, what)?;
    Ok((0..a.nrows()).map(|k| row(&a, k)).collect())
}

fn floats(v: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    v.as_array().iter().copied().collect()
}

/// A core error with its place on the path: the exception gets `s` [m] and `time` [s] (of
/// the given trajectory) as attributes.
fn piece_err(e: PieceError) -> PyErr {
    let err = to_pyerr(e.error);
    if let Some(PathPlace { s, time }) = e.place {
        Python::attach(|py| {
            let v = err.value(py);
            let _ = v.setattr("s", s);
            let _ = v.setattr("time", time);
        });
    }
    err
}

/// A path sampled once (`schoenflies::topp::PathTable`): nodes `t` (N,), `pose`, the right
/// limits `pose_dot`, `pose_ddot` and the left limits `pose_dot_left`, `pose_ddot_left`
/// (N, 4) there; `length_scale` [m] weighs `phi` in the arc length.
#[pyclass(frozen, module = "schoenflies._core")]
pub struct PathTable {
    inner: topp::PathTable,
}

#[pymethods]
impl PathTable {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        t: PyReadonlyArray1<'_, f64>,
        pose: PyReadonlyArray2<'_, f64>,
        pose_dot: PyReadonlyArray2<'_, f64>,
        pose_ddot: PyReadonlyArray2<'_, f64>,
        pose_dot_left: PyReadonlyArray2<'_, f64>,
        pose_ddot_left: PyReadonlyArray2<'_, f64>,
        length_scale: f64,
    ) -> PyResult<Self> {
        let inner = topp::PathTable::new(
            floats(&t),
            rows_of(&pose, "pose")?,
            rows_of(&pose_dot, "pose_dot")?,
            rows_of(&pose_ddot, "pose_ddot")?,
            rows_of(&pose_dot_left, "pose_dot_left")?,
            rows_of(&pose_ddot_left, "pose_ddot_left")?,
            length_scale,
        )
        .map_err(to_pyerr)?;
        Ok(PathTable { inner })
    }

    /// Arc length of the path [m].
    #[getter]
    fn length(&self) -> f64 {
        self.inner.length()
    }

    /// `(t, pose, pose_s, pose_ss)` at arc lengths `s` (N,) [m].
    #[allow(clippy::type_complexity)]
    fn at<'py>(
        &self,
        py: Python<'py>,
        s: PyReadonlyArray1<'py, f64>,
    ) -> (
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    ) {
        let sv = s.as_array();
        let n = sv.len();
        let mut t = Array1::zeros(n);
        let (mut p, mut d, mut dd) = (
            Array2::zeros((n, N_LIMBS)),
            Array2::zeros((n, N_LIMBS)),
            Array2::zeros((n, N_LIMBS)),
        );
        for (k, &sk) in sv.iter().enumerate() {
            let (tk, pk, dk, ddk) = self.inner.at(sk);
            t[k] = tk;
            for c in 0..N_LIMBS {
                p[(k, c)] = pk[c];
                d[(k, c)] = dk[c];
                dd[(k, c)] = ddk[c];
            }
        }
        (
            t.into_pyarray(py),
            p.into_pyarray(py),
            d.into_pyarray(py),
            dd.into_pyarray(py),
        )
    }

    /// Arc length [m] at times `t` (N,) [s] of the given trajectory.
    fn sigma_of<'py>(
        &self,
        py: Python<'py>,
        t: PyReadonlyArray1<'py, f64>,
    ) -> Bound<'py, PyArray1<f64>> {
        t.as_array()
            .mapv(|tt| self.inner.sigma_of(tt))
            .into_pyarray(py)
    }

    /// `(pose, pose_dot, pose_ddot)` (N, 4) at `times` [s] of the path timed by the profile
    /// `(s, x, u_start, u_end, t)` (the arrays of [`time_optimal_piece`]'s dict); `right`:
    /// at a grid time, the interval that starts there.
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    #[pyo3(signature = (s, x, u_start, u_end, t, times, right=true))]
    fn timed<'py>(
        &self,
        py: Python<'py>,
        s: PyReadonlyArray1<'py, f64>,
        x: PyReadonlyArray1<'py, f64>,
        u_start: PyReadonlyArray1<'py, f64>,
        u_end: PyReadonlyArray1<'py, f64>,
        t: PyReadonlyArray1<'py, f64>,
        times: PyReadonlyArray1<'py, f64>,
        right: bool,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    )> {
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
            s: floats(&s),
            x: floats(&x),
            u_start: floats(&u_start),
            u_end: floats(&u_end),
            t: floats(&t),
            torque_ratio: Vector4::zeros(),
            speed_ratio: Vector4::zeros(),
            worst_interval: [0; N_LIMBS],
            torque_used: Vector4::zeros(),
            passes: 0,
        };
        let tv = times.as_array();
        let m = tv.len();
        let (mut p, mut d, mut dd) = (
            Array2::zeros((m, N_LIMBS)),
            Array2::zeros((m, N_LIMBS)),
            Array2::zeros((m, N_LIMBS)),
        );
        for (k, &tt) in tv.iter().enumerate() {
            if !tt.is_finite() {
                return Err(parameter_error(
                    "times",
                    format!("times[{k}] = {tt} s is not finite"),
                ));
            }
            let (sg, sd, sdd) = prof.sample(tt, right);
            let (pk, dk, ddk) = self.inner.timed(sg, sd, sdd);
            for c in 0..N_LIMBS {
                p[(k, c)] = pk[c];
                d[(k, c)] = dk[c];
                dd[(k, c)] = ddk[c];
            }
        }
        Ok((p.into_pyarray(py), d.into_pyarray(py), dd.into_pyarray(py)))
    }
}

fn piece_dict<'py>(py: Python<'py>, res: PieceTiming) -> PyResult<Bound<'py, PyDict>> {
    let n = res.points.len();
    let pick = |f: fn(&PathPoint) -> Vector4<f64>| {
        let mut a = Array2::zeros((n, N_LIMBS));
        for (k, p) in res.points.iter().enumerate() {
            let v = f(p);
            for c in 0..N_LIMBS {
                a[(k, c)] = v[c];
            }
        }
        a.into_pyarray(py)
    };
    let prof = &res.profile;
    let d = PyDict::new(py);
    d.set_item("theta", pick(|p| p.theta))?;
    d.set_item("theta_s", pick(|p| p.theta_s))?;
    d.set_item("theta_ss", pick(|p| p.theta_ss))?;
    d.set_item("torque_ratio", prof.torque_ratio.as_slice().to_vec())?;
    d.set_item("speed_ratio", prof.speed_ratio.as_slice().to_vec())?;
    d.set_item("torque_used", prof.torque_used.as_slice().to_vec())?;
    d.set_item("worst_interval", prof.worst_interval.to_vec())?;
    d.set_item("passes", prof.passes)?;
    d.set_item("level_sizes", res.level_sizes.clone())?;
    d.set_item("s_mid", Array1::from(res.s_mid).into_pyarray(py))?;
    d.set_item("t_source", Array1::from(res.t_source).into_pyarray(py))?;
    let prof = res.profile;
    d.set_item("s", Array1::from(prof.s).into_pyarray(py))?;
    d.set_item("x", Array1::from(prof.x).into_pyarray(py))?;
    d.set_item("u_start", Array1::from(prof.u_start).into_pyarray(py))?;
    d.set_item("u_end", Array1::from(prof.u_end).into_pyarray(py))?;
    d.set_item("t", Array1::from(prof.t).into_pyarray(py))?;
    Ok(d)
}

/// Time-optimal timing of the rest-to-rest pieces `tables` of a path
/// (`schoenflies::topp::time_optimal_pieces`, on up to `threads` threads): per piece `grid`
/// uniform points refined at the switches, its `junctions` (times [s] of the given
/// trajectory) as grid points. Returns one dict per piece: `s`, `x`, `t` of the grid,
/// `u_start`, `u_end` of the intervals, `s_mid`, `t_source` (2N-1: grid points and middles
/// interleaved), `theta`, `theta_s`, `theta_ss` (N, 4), `torque_ratio`, `speed_ratio`,
/// `torque_used` (4,), `worst_interval`, `passes`, `level_sizes`. The first failing piece's
/// error is raised (its index as `piece`); with a place on the path it carries `s` and
/// `time`.
#[pyfunction]
#[pyo3(signature = (model, tables, junctions, torque_limits, speed_limits, mass_model="rigid", friction="plant", grid=1000, coarse=4, tol=4e-3, factor=8, reach=1, levels=3, coarse_passes=3, threads=2))]
#[allow(clippy::too_many_arguments)]
pub fn time_optimal_pieces<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    tables: Vec<PyRef<'py, PathTable>>,
    junctions: Vec<PyReadonlyArray1<'py, f64>>,
    torque_limits: Vec<f64>,
    speed_limits: Vec<f64>,
    mass_model: &str,
    friction: &str,
    grid: usize,
    coarse: usize,
    tol: f64,
    factor: usize,
    reach: usize,
    levels: usize,
    coarse_passes: usize,
    threads: usize,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let m = &model.inner;
    let mm = mass_model_of(m, mass_model)?;
    let fr = friction_of(m, friction, 0.0)?;
    let limits = ToppLimits {
        torque: per_joint(&torque_limits, "torque_limits", "N m")?,
        speed: per_joint(&speed_limits, "speed_limits", "rad/s")?,
    };
    same_len(tables.len(), junctions.len(), "junctions")?;
    let refine = Refinement {
        coarse,
        tol,
        factor,
        reach,
        levels,
        coarse_passes,
    };
    let joints: Vec<Vec<f64>> = junctions.iter().map(floats).collect();
    let pieces: Vec<(&topp::PathTable, &[f64])> = tables
        .iter()
        .zip(&joints)
        .map(|(t, j)| (&t.inner, j.as_slice()))
        .collect();
    let piece = PieceModel {
        model: m,
        mass: &mm,
        friction: &fr,
        mode: m.params.mode,
    };
    let results =
        py.detach(|| topp::time_optimal_pieces(&pieces, piece, &limits, grid, &refine, threads));
    let mut out = Vec::with_capacity(results.len());
    for (k, r) in results.into_iter().enumerate() {
        match r {
            Ok(res) => out.push(piece_dict(py, res)?),
            Err(e) => {
                let err = piece_err(e);
                let _ = err.value(py).setattr("piece", k);
                return Err(err);
            }
        }
    }
    Ok(out)
}
