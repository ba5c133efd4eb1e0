//! `schoenflies._core.Model`: the core model with batch geometry functions.
//!
//! Every function takes `(N, 4)` float64 arrays (the Python layer reshapes single samples),
//! loops over the core's per-sample functions without the GIL, and returns new arrays.
//! Errors carry the sample index.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use schoenflies::kinematics::ARM_PAIRS;
use schoenflies::{Error, N_LIMBS};
use schoenflies::{Mode, UsableOptions, Verdict};

use crate::conv::{self, row, rows4, same_len};
use crate::errors::to_pyerr;

/// The immutable robot model of the core.
#[pyclass(frozen, module = "schoenflies._core")]
pub struct Model {
    pub inner: schoenflies::Model,
}

impl Model {
    /// `f(row, out_row)` for every row of an `(N, 4)` input (checked finite, errors naming
    /// `name` and the sample), into an `(N, width)` array, without the GIL.
    fn per_pose(
        &self,
        py: Python<'_>,
        input: &PyReadonlyArray2<'_, f64>,
        name: &'static str,
        width: usize,
        f: impl Fn(&nalgebra::Vector4<f64>, &mut [f64]) + Send + Sync,
    ) -> PyResult<Array2<f64>> {
        let v = rows4(input, name)?;
        py.detach(|| -> Result<Array2<f64>, Error> {
            let n = v.nrows();
            let mut out = Array2::zeros((n, width));
            let mut buf = [0.0; 12];
            for k in 0..n {
                let p = row(&v, k);
                schoenflies::error::check_finite_at(name, p.as_slice(), k)?;
                f(&p, &mut buf[..width]);
                for c in 0..width {
                    out[(k, c)] = buf[c];
                }
            }
            Ok(out)
        })
        .map_err(to_pyerr)
    }

    fn mode(&self, mode: Option<&str>) -> PyResult<Mode> {
        match mode {
            None => Ok(self.inner.params.mode),
            Some(s) => conv::mode(s, "mode"),
        }
    }
}

/// `(N, 12)` -> `(N, 4, 3)`.
fn to_n43(a: Array2<f64>) -> Array3<f64> {
    let n = a.nrows();
    a.into_shape_with_order((n, N_LIMBS, 3))
        .expect("(N, 12) is (N, 4, 3)")
}

fn put4(out: &mut Array2<f64>, k: usize, v: &nalgebra::Vector4<f64>) {
    for c in 0..N_LIMBS {
        out[(k, c)] = v[c];
    }
}

fn put34(out: &mut Array3<f64>, k: usize, m: &nalgebra::Matrix3x4<f64>) {
    for r in 0..3 {
        for c in 0..N_LIMBS {
            out[(k, r, c)] = m[(r, c)];
        }
    }
}

fn put44(out: &mut Array3<f64>, k: usize, m: &nalgebra::Matrix4<f64>) {
    for r in 0..N_LIMBS {
        for c in 0..N_LIMBS {
            out[(k, r, c)] = m[(r, c)];
        }
    }
}

#[pymethods]
impl Model {
    /// Build from a flat dict of dotted parameter keys (see `schoenflies.params`).
    #[new]
    fn new(params: &Bound<'_, PyDict>) -> PyResult<Self> {
        let p = conv::params_from_dict(params)?;
        let inner = schoenflies::Model::new(p).map_err(to_pyerr)?;
        Ok(Model { inner })
    }

    /// The parameters as a flat dict of dotted keys.
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        conv::params_to_dict(py, &self.inner.params)
    }

    /// Home pose (x, y, z, phi) [m, m, m, rad].
    #[getter]
    fn home<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.inner.home.iter().copied()).into_pyarray(py)
    }

    /// The working mode, e.g. `"-+-+"`.
    #[getter]
    fn working_mode(&self) -> String {
        self.inner.params.mode.to_string()
    }

    /// Platform transmission lead over 2 pi [m/rad].
    #[getter]
    fn lead(&self) -> f64 {
        self.inner.platform.lead
    }

    /// The platform transmission as the core holds it: dict with `kind` (str), `axis` (3,)
    /// unit, base frame, `lead` (h / 2 pi [m/rad]), `offset` [m], `phi_min`, `phi_max` [rad],
    /// `slider` (4 bools: limb on the slider), `attach` (4, 3) platform-joint offsets [m].
    #[getter]
    fn platform<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let pf = &self.inner.platform;
        let d = PyDict::new(py);
        d.set_item("kind", pf.kind.name())?;
        d.set_item("gearing", pf.gearing())?;
        d.set_item("architecture", pf.architecture())?;
        d.set_item(
            "axis",
            Array1::from_iter(pf.axis.iter().copied()).into_pyarray(py),
        )?;
        d.set_item("lead", pf.lead)?;
        d.set_item("offset", pf.offset)?;
        d.set_item("phi_min", pf.phi_min)?;
        d.set_item("phi_max", pf.phi_max)?;
        d.set_item("slider", pf.slider.map(|s| s > 0.0).to_vec())?;
        let attach = Array2::from_shape_fn((N_LIMBS, 3), |(i, c)| pf.attach[i][c]);
        d.set_item("attach", attach.into_pyarray(py))?;
        Ok(d)
    }

    /// Arm frames `R_i = Rz(pan_i) Ry(tilt_i)`, `(4, 3, 3)`; column 2 is the actuated axis `u_i`.
    #[getter]
    fn arm_frames<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let lf = &self.inner.limbs;
        Array3::from_shape_fn((N_LIMBS, 3, 3), |(i, r, c)| lf[i].rot[(r, c)]).into_pyarray(py)
    }

    /// Slider travel relative to the carrier `offset + lead phi` at each pose, `(N,)` [m].
    fn slider_travel<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pf = &self.inner.platform;
        self.per_pose(py, &pose, "pose", 1, |p, o| o[0] = pf.travel(p[3]))
            .map(|a| a.column(0).to_owned())
            .map(|a| a.into_pyarray(py))
    }

    /// Rate of the slider travel `lead phi_dot` at each platform velocity, `(N,)` [m/s].
    fn slider_travel_rate<'py>(
        &self,
        py: Python<'py>,
        pose_dot: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pf = &self.inner.platform;
        self.per_pose(py, &pose_dot, "pose_dot", 1, |p, o| {
            o[0] = pf.travel_rate(p[3])
        })
        .map(|a| a.column(0).to_owned())
        .map(|a| a.into_pyarray(py))
    }

    /// Centre of the slider `p + (offset + lead phi) axis` at each pose, `(N, 3)` [m].
    fn slider_centre<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pf = &self.inner.platform;
        self.per_pose(py, &pose, "pose", 3, |p, o| {
            o.copy_from_slice(pf.slider_centre(p).as_slice())
        })
        .map(|a| a.into_pyarray(py))
    }

    /// Platform joints `C_i(pose)`, `(N, 4, 3)` [m] (no inverse geometry needed).
    fn platform_joints<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let pf = &self.inner.platform;
        self.per_pose(py, &pose, "pose", 12, |p, o| {
            for i in 0..N_LIMBS {
                o[3 * i..3 * i + 3].copy_from_slice(pf.joint(i, p).as_slice());
            }
        })
        .map(|a| to_n43(a).into_pyarray(py))
    }

    /// Elbows `B_i = A_i + b e_i(theta_i)` (Eq. 1b) of joint angles `theta` `(N, 4)` [rad],
    /// `(N, 4, 3)` [m] (no geometry solved: defined for any angles).
    fn elbows<'py>(
        &self,
        py: Python<'py>,
        theta: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let m = &self.inner;
        self.per_pose(py, &theta, "theta", 12, |th, o| {
            for i in 0..N_LIMBS {
                o[3 * i..3 * i + 3].copy_from_slice(m.elbow(i, th[i]).as_slice());
            }
        })
        .map(|a| to_n43(a).into_pyarray(py))
    }

    /// Platform-joint velocities `Cdot_i(pose_dot)`, `(N, 4, 3)` [m/s].
    fn platform_joint_velocities<'py>(
        &self,
        py: Python<'py>,
        pose_dot: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let pf = &self.inner.platform;
        self.per_pose(py, &pose_dot, "pose_dot", 12, |p, o| {
            for i in 0..N_LIMBS {
                o[3 * i..3 * i + 3].copy_from_slice(pf.joint_velocity(i, p).as_slice());
            }
        })
        .map(|a| to_n43(a).into_pyarray(py))
    }

    #[pyo3(signature = (pose, mode=None))]
    fn inverse_kinematics<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        mode: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mode = self.mode(mode)?;
        let pv = rows4(&pose, "pose")?;
        let m = &self.inner;
        let out = py
            .detach(|| -> Result<Array2<f64>, Error> {
                let n = pv.nrows();
                let mut out = Array2::zeros((n, N_LIMBS));
                for k in 0..n {
                    let th = m
                        .inverse_kinematics(&row(&pv, k), mode)
                        .map_err(|e| e.at_sample(k))?;
                    put4(&mut out, k, &th);
                }
                Ok(out)
            })
            .map_err(to_pyerr)?;
        Ok(out.into_pyarray(py))
    }

    #[pyo3(signature = (theta, guess=None, mode=None))]
    fn forward_kinematics<'py>(
        &self,
        py: Python<'py>,
        theta: PyReadonlyArray2<'py, f64>,
        guess: Option<PyReadonlyArray2<'py, f64>>,
        mode: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mode = self.mode(mode)?;
        let tv = rows4(&theta, "theta")?;
        let gv = match &guess {
            Some(g) => {
                let v = rows4(g, "guess")?;
                same_len(tv.nrows(), v.nrows(), "guess")?;
                Some(v)
            }
            None => None,
        };
        let m = &self.inner;
        let out = py
            .detach(|| -> Result<Array2<f64>, Error> {
                let n = tv.nrows();
                let mut out = Array2::zeros((n, N_LIMBS));
                for k in 0..n {
                    let g = gv.as_ref().map(|g| row(g, k));
                    let p = m
                        .forward_kinematics(&row(&tv, k), g.as_ref(), mode)
                        .map_err(|e| e.at_sample(k))?;
                    put4(&mut out, k, &p);
                }
                Ok(out)
            })
            .map_err(to_pyerr)?;
        Ok(out.into_pyarray(py))
    }

    /// Jacobians at each pose: dict with `theta (N,4)`, `jx, j (N,4,4)`,
    /// `jtheta (N,4)` (diagonal of `J_theta`), `j_slider, j_carrier (N,3,4)` (velocity of
    /// each sub-platform's centre).
    #[pyo3(signature = (pose, mode=None))]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        mode: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mode = self.mode(mode)?;
        let pv = rows4(&pose, "pose")?;
        let m = &self.inner;
        type Out = (
            Array2<f64>,
            Array3<f64>,
            Array2<f64>,
            Array3<f64>,
            Array3<f64>,
            Array3<f64>,
        );
        let (theta, jx, jt, j, ju, jl) = py
            .detach(|| -> Result<Out, Error> {
                let n = pv.nrows();
                let mut o: Out = (
                    Array2::zeros((n, 4)),
                    Array3::zeros((n, 4, 4)),
                    Array2::zeros((n, 4)),
                    Array3::zeros((n, 4, 4)),
                    Array3::zeros((n, 3, 4)),
                    Array3::zeros((n, 3, 4)),
                );
                let (hs, hc) = (m.platform.slider_jacobian(), m.platform.carrier_jacobian());
                for k in 0..n {
                    let (th, _, jac) = m
                        .jacobians(&row(&pv, k), mode)
                        .map_err(|e| e.at_sample(k))?;
                    put4(&mut o.0, k, &th);
                    put44(&mut o.1, k, &jac.jx);
                    put4(&mut o.2, k, &jac.jtheta);
                    put44(&mut o.3, k, &jac.j);
                    put34(&mut o.4, k, &(hs * jac.j));
                    put34(&mut o.5, k, &(hc * jac.j));
                }
                Ok(o)
            })
            .map_err(to_pyerr)?;
        let d = PyDict::new(py);
        d.set_item("theta", theta.into_pyarray(py))?;
        d.set_item("jx", jx.into_pyarray(py))?;
        d.set_item("jtheta", jt.into_pyarray(py))?;
        d.set_item("j", j.into_pyarray(py))?;
        d.set_item("j_slider", ju.into_pyarray(py))?;
        d.set_item("j_carrier", jl.into_pyarray(py))?;
        Ok(d)
    }

    /// Acceleration bias `beta (N,4)` at `pose` for joint rates `theta_dot`.
    #[pyo3(signature = (pose, theta_dot, mode=None))]
    fn bias<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        theta_dot: PyReadonlyArray2<'py, f64>,
        mode: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mode = self.mode(mode)?;
        let pv = rows4(&pose, "pose")?;
        let tdv = rows4(&theta_dot, "theta_dot")?;
        same_len(pv.nrows(), tdv.nrows(), "theta_dot")?;
        let m = &self.inner;
        let out = py
            .detach(|| -> Result<Array2<f64>, Error> {
                let n = pv.nrows();
                let mut out = Array2::zeros((n, N_LIMBS));
                for k in 0..n {
                    let p = row(&pv, k);
                    let td = row(&tdv, k);
                    schoenflies::error::check_finite_at("theta_dot", td.as_slice(), k)?;
                    let (_, geo, jac) = m.jacobians(&p, mode).map_err(|e| e.at_sample(k))?;
                    let pd = jac.j * td;
                    let beta = m.bias(&geo, &td, &pd);
                    schoenflies::error::check_output("beta", "theta_dot", beta.as_slice())
                        .map_err(|e| e.at_sample(k))?;
                    put4(&mut out, k, &beta);
                }
                Ok(out)
            })
            .map_err(to_pyerr)?;
        Ok(out.into_pyarray(py))
    }

    /// Exact joint reference `(theta, theta_dot, theta_ddot)` of a Cartesian batch.
    #[pyo3(signature = (pose, pose_dot, pose_ddot, mode=None))]
    #[allow(clippy::type_complexity)]
    fn joint_reference<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        pose_dot: PyReadonlyArray2<'py, f64>,
        pose_ddot: PyReadonlyArray2<'py, f64>,
        mode: Option<&str>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let mode = self.mode(mode)?;
        let pv = rows4(&pose, "pose")?;
        let pdv = rows4(&pose_dot, "pose_dot")?;
        let pddv = rows4(&pose_ddot, "pose_ddot")?;
        same_len(pv.nrows(), pdv.nrows(), "pose_dot")?;
        same_len(pv.nrows(), pddv.nrows(), "pose_ddot")?;
        let m = &self.inner;
        let (a, b, c) = py
            .detach(
                || -> Result<(Array2<f64>, Array2<f64>, Array2<f64>), Error> {
                    let n = pv.nrows();
                    let mut o = (
                        Array2::zeros((n, 4)),
                        Array2::zeros((n, 4)),
                        Array2::zeros((n, 4)),
                    );
                    for k in 0..n {
                        let [th, td, tdd] = m
                            .joint_reference(&row(&pv, k), &row(&pdv, k), &row(&pddv, k), mode)
                            .map_err(|e| e.at_sample(k))?;
                        put4(&mut o.0, k, &th);
                        put4(&mut o.1, k, &td);
                        put4(&mut o.2, k, &tdd);
                    }
                    Ok(o)
                },
            )
            .map_err(to_pyerr)?;
        Ok((a.into_pyarray(py), b.into_pyarray(py), c.into_pyarray(py)))
    }

    /// Singularity measures of each pose, never raising: dict of `(N,)` arrays
    /// `reachable` (bool), `unreachable_limb` (1-based; 0 if reachable, -1 if the pose is not
    /// finite), `det_jx`,
    /// `det_jx_normalized`, `min_jtheta_normalized`, `min_jtheta_limb` (1-based),
    /// `jx_inverse_condition`, `j_condition`, `min_arm_distance` [m]; NaN where unreachable.
    #[pyo3(signature = (pose, mode=None))]
    fn singularity_measures<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        mode: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mode = self.mode(mode)?;
        let pv = rows4(&pose, "pose")?;
        let m = &self.inner;
        let n = pv.nrows();
        let (reach, limb, vals) = py.detach(|| {
            let mut reach = Array1::from_elem(n, false);
            let mut limb = Array1::<i64>::zeros(n);
            let mut vals = Array2::from_elem((7, n), f64::NAN);
            for k in 0..n {
                let p = row(&pv, k);
                match m.inverse_kinematics(&p, mode) {
                    Ok(th) => {
                        let geo = m.loop_geometry(&p, &th);
                        let s = m.singularity_measures(&geo);
                        reach[k] = true;
                        vals[(0, k)] = s.det_jx;
                        vals[(1, k)] = s.det_jx_normalized;
                        vals[(2, k)] = s.min_jtheta_normalized;
                        vals[(3, k)] = (s.min_jtheta_limb + 1) as f64;
                        vals[(4, k)] = s.jx_inverse_condition;
                        vals[(5, k)] = s.j_condition;
                        vals[(6, k)] = m
                            .arm_distances(&th)
                            .iter()
                            .copied()
                            .fold(f64::INFINITY, f64::min);
                    }
                    // -1: no limb to blame (a non-finite pose), never 0 (= reachable).
                    Err(e) => limb[k] = e.limb().map_or(-1, |l| l as i64 + 1),
                }
            }
            (reach, limb, vals)
        });
        let d = PyDict::new(py);
        d.set_item("reachable", reach.into_pyarray(py))?;
        d.set_item("unreachable_limb", limb.into_pyarray(py))?;
        let names = [
            "det_jx",
            "det_jx_normalized",
            "min_jtheta_normalized",
            "min_jtheta_limb",
            "jx_inverse_condition",
            "j_condition",
            "min_arm_distance",
        ];
        for (i, name) in names.iter().enumerate() {
            d.set_item(*name, vals.row(i).to_owned().into_pyarray(py))?;
        }
        Ok(d)
    }

    /// `(theta (N,4), elbows (N,4,3), joints (N,4,3))` at each pose [rad, m, m].
    #[pyo3(signature = (pose, mode=None))]
    #[allow(clippy::type_complexity)]
    fn loop_geometry<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        mode: Option<&str>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray3<f64>>,
        Bound<'py, PyArray3<f64>>,
    )> {
        let mode = self.mode(mode)?;
        let pv = rows4(&pose, "pose")?;
        let m = &self.inner;
        let (th, el, jo) = py
            .detach(
                || -> Result<(Array2<f64>, Array3<f64>, Array3<f64>), Error> {
                    let n = pv.nrows();
                    let mut o = (
                        Array2::zeros((n, 4)),
                        Array3::zeros((n, 4, 3)),
                        Array3::zeros((n, 4, 3)),
                    );
                    for k in 0..n {
                        let p = row(&pv, k);
                        let th = m.inverse_kinematics(&p, mode).map_err(|e| e.at_sample(k))?;
                        let geo = m.loop_geometry(&p, &th);
                        put4(&mut o.0, k, &th);
                        for i in 0..N_LIMBS {
                            for c in 0..3 {
                                o.1[(k, i, c)] = geo.elbows[i][c];
                                o.2[(k, i, c)] = geo.joints[i][c];
                            }
                        }
                    }
                    Ok(o)
                },
            )
            .map_err(to_pyerr)?;
        Ok((
            th.into_pyarray(py),
            el.into_pyarray(py),
            jo.into_pyarray(py),
        ))
    }

    /// Elbow velocities `Bdot_i = theta_dot_i t_i` (N, 4, 3) [m/s] at each pose moving with
    /// joint rates `theta_dot` (N, 4) [rad/s] (the core's loop geometry).
    #[pyo3(signature = (pose, theta_dot, mode=None))]
    fn elbow_velocities<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        theta_dot: PyReadonlyArray2<'py, f64>,
        mode: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let mode = self.mode(mode)?;
        let pv = rows4(&pose, "pose")?;
        let tv = rows4(&theta_dot, "theta_dot")?;
        same_len(pv.nrows(), tv.nrows(), "theta_dot")?;
        let m = &self.inner;
        let out = py
            .detach(|| -> Result<Array3<f64>, Error> {
                let n = pv.nrows();
                let mut o = Array3::zeros((n, 4, 3));
                for k in 0..n {
                    let p = row(&pv, k);
                    let td = row(&tv, k);
                    schoenflies::error::check_finite_at("theta_dot", td.as_slice(), k)?;
                    let th = m.inverse_kinematics(&p, mode).map_err(|e| e.at_sample(k))?;
                    let geo = m.loop_geometry(&p, &th);
                    for i in 0..N_LIMBS {
                        let v = geo.elbow_velocity(i, td[i]);
                        for c in 0..3 {
                            o[(k, i, c)] = v[c];
                        }
                    }
                }
                Ok(o)
            })
            .map_err(to_pyerr)?;
        Ok(out.into_pyarray(py))
    }

    /// Shortest distance between the proximal-arm segments of each pair in `arm_pairs()`,
    /// `(N, 6)` [m].
    fn arm_distances<'py>(
        &self,
        py: Python<'py>,
        theta: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let tv = rows4(&theta, "theta")?;
        let m = &self.inner;
        let out = py
            .detach(|| -> Result<Array2<f64>, Error> {
                let n = tv.nrows();
                let mut out = Array2::zeros((n, ARM_PAIRS.len()));
                for k in 0..n {
                    let t = row(&tv, k);
                    schoenflies::error::check_finite_at("theta", t.as_slice(), k)?;
                    for (c, d) in m.arm_distances(&t).iter().enumerate() {
                        out[(k, c)] = *d;
                    }
                }
                Ok(out)
            })
            .map_err(to_pyerr)?;
        Ok(out.into_pyarray(py))
    }

    /// The core's usability check ([`schoenflies::Model::usable_batch`]) of a batch of poses:
    /// dict of `(N,)` arrays `usable` (bool), `reason` (verdict code, 0 = usable), `limb`
    /// (1-based limb / joint / first arm of the pair, 0 if none), `other` (the second arm of
    /// the pair, 0 if none), `value` (the measure, angle
    /// [rad], distance [m] or jump [rad] behind the verdict, NaN if none). Thresholds default
    /// to the robot's (`None`); `condition` and `max_jump` to no limit.
    #[pyo3(signature = (pose, mode=None, parallel=None, serial=None, condition=None, max_jump=None))]
    #[allow(clippy::too_many_arguments)]
    fn usable<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        mode: Option<&str>,
        parallel: Option<f64>,
        serial: Option<f64>,
        condition: Option<f64>,
        max_jump: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mode = self.mode(mode)?;
        let pv = rows4(&pose, "pose")?;
        let m = &self.inner;
        let d = UsableOptions::of(m);
        let opts = UsableOptions {
            parallel: parallel.unwrap_or(d.parallel),
            serial: serial.unwrap_or(d.serial),
            condition: condition.unwrap_or(d.condition),
            max_jump: max_jump.unwrap_or(d.max_jump),
            joint_limits: true,
        };
        let n = pv.nrows();
        let (ok, reason, limb, other, value) = py.detach(|| {
            let poses: Vec<nalgebra::Vector4<f64>> = (0..n).map(|k| row(&pv, k)).collect();
            let mut out = vec![Verdict::Usable; n];
            m.usable_batch(&poses, mode, &opts, &mut out);
            (
                Array1::from_iter(out.iter().map(|v| v.is_usable())),
                Array1::from_iter(out.iter().map(|v| v.code() as i64)),
                Array1::from_iter(out.iter().map(|v| v.limb().map_or(0, |l| l as i64 + 1))),
                Array1::from_iter(
                    out.iter()
                        .map(|v| v.other_limb().map_or(0, |l| l as i64 + 1)),
                ),
                Array1::from_iter(out.iter().map(|v| v.value())),
            )
        });
        let dict = PyDict::new(py);
        dict.set_item("usable", ok.into_pyarray(py))?;
        dict.set_item("reason", reason.into_pyarray(py))?;
        dict.set_item("limb", limb.into_pyarray(py))?;
        dict.set_item("other", other.into_pyarray(py))?;
        dict.set_item("value", value.into_pyarray(py))?;
        Ok(dict)
    }

    /// Geometric working mode of each consistent `(pose, theta)` sample.
    fn mode_of(
        &self,
        pose: PyReadonlyArray2<'_, f64>,
        theta: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Vec<String>> {
        let pv = rows4(&pose, "pose")?;
        let tv = rows4(&theta, "theta")?;
        same_len(pv.nrows(), tv.nrows(), "theta")?;
        (0..pv.nrows())
            .map(|k| {
                let (p, t) = (row(&pv, k), row(&tv, k));
                self.inner
                    .check_consistent(&p, &t)
                    .map_err(|e| to_pyerr(e.at_sample(k)))?;
                let geo = self.inner.loop_geometry(&p, &t);
                Ok(self.inner.mode_of(&geo).to_string())
            })
            .collect()
    }
}

/// The kinds of the core's usability verdict, indexed by code: `(name, what "limb" names:
/// "limb", "joint", "arm" or "")`.
#[pyfunction]
pub fn verdicts() -> Vec<(&'static str, &'static str)> {
    schoenflies::config::VERDICT_KINDS.to_vec()
}

/// The limb pairs (1-based) of the columns of `Model.arm_distances`.
#[pyfunction]
pub fn arm_pairs() -> Vec<(usize, usize)> {
    ARM_PAIRS.iter().map(|&(a, b)| (a + 1, b + 1)).collect()
}

/// The parameters (flat dict) of a built-in robot: `"prototype"` or `"i4l"`.
#[pyfunction]
pub fn builtin_params<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    match schoenflies::RobotParams::builtin(name) {
        Some(p) => conv::params_to_dict(py, &p),
        None => Err(crate::errors::parameter_error(
            "robot",
            format!(
                "robot = {name:?}: the built-in robots are {}",
                schoenflies::RobotParams::BUILTIN.join(", ")
            ),
        )),
    }
}

/// Names of the built-in robots.
#[pyfunction]
pub fn builtin_robots() -> Vec<&'static str> {
    schoenflies::RobotParams::BUILTIN.to_vec()
}

/// The robot description's schema, one dict per key (see `schoenflies.params.SCHEMA`).
#[pyfunction]
pub fn schema(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    conv::schema_rows(py)
}

/// Keys of earlier versions: `(old key, new key, how to convert)`.
#[pyfunction]
pub fn renamed_keys() -> Vec<(&'static str, &'static str, &'static str)> {
    schoenflies::params::schema::RENAMED.to_vec()
}

/// The sections a robot file may leave out, each with the flat keys and values that stand in
/// for it (`schema::OPTIONAL_SECTIONS`: `drive` -> the ideal drive).
#[pyfunction]
pub fn optional_sections(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use schoenflies::params::schema;
    let out = PyDict::new(py);
    for section in schema::OPTIONAL_SECTIONS {
        let mut p = schoenflies::RobotParams::prototype();
        schema::fill_missing_section(&mut p, section);
        let all = conv::params_to_dict(py, &p)?;
        let d = PyDict::new(py);
        for s in schema::SCHEMA.iter().filter(|s| s.section() == section) {
            d.set_item(s.key, all.get_item(s.key)?)?;
        }
        out.set_item(section, d)?;
    }
    Ok(out)
}

/// What to write instead of a key the schema does not know (the core's wording).
#[pyfunction]
pub fn unknown_key_hint(key: &str) -> String {
    schoenflies::params::schema::unknown_key_hint(key)
}

/// Check a run's drive (`[drive]` leaf -> value, every leaf) by the core's rules
/// (`DriveParams::check`: the schema's rows, whole counts and delays, the filtered
/// estimator's cutoff below Nyquist; with `continuous` the sampled-only entries ideal). The
/// one home of those rules: `simulate`'s `drive=` resolution calls this. A bad entry is a
/// `ParameterError` naming `drive.<leaf>`.
#[pyfunction]
#[pyo3(signature = (drive, continuous = false))]
pub fn check_drive(drive: &Bound<'_, PyDict>, continuous: bool) -> PyResult<()> {
    conv::drive_from_dict(drive)?
        .check(continuous)
        .map_err(to_pyerr)
}

/// All 16 working modes.
#[pyfunction]
pub fn all_modes() -> Vec<String> {
    Mode::all().iter().map(|m| m.to_string()).collect()
}
