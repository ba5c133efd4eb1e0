//! Parts of the closed loop written in Python, wrapped as core parts: a plant (`PyPlant`, e.g.
//! the MuJoCo plant) and a controller (`PyLaw`, a subclass of `schoenflies.Controller` with a
//! `torque` method). The core loop runs without the GIL and takes it for each callback.
//!
//! A callback that fails keeps its Python exception here and returns a marker error to the
//! core, which stops the run; the bindings then raise the kept exception (see
//! [`Failure::take`]).

use nalgebra::Vector4;
use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1, PyArrayDescrMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use schoenflies::sim::{Plant, PlantState};
use schoenflies::{ControlInput, ControlLaw, Error, Reference as CoreReference};

/// The reference a Python controller receives at each call.
#[pyclass(module = "schoenflies._core", name = "Reference", frozen)]
pub struct PyReference {
    r: CoreReference,
}

fn arr<'py>(py: Python<'py>, v: &Vector4<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_iter(v.iter().copied()).into_pyarray(py)
}

#[pymethods]
impl PyReference {
    /// `theta_d` (4,) [rad].
    #[getter]
    fn theta_d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.r.theta)
    }
    /// `theta_dot_d` (4,) [rad/s].
    #[getter]
    fn theta_dot_d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.r.theta_dot)
    }
    /// `theta_ddot_d` (4,) [rad/s^2].
    #[getter]
    fn theta_ddot_d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.r.theta_ddot)
    }
    /// `pose_d` (4,) [m, m, m, rad].
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.r.pose)
    }
    /// `pose_dot_d` (4,) [m/s, rad/s].
    #[getter]
    fn pose_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.r.pose_dot)
    }
    fn __repr__(&self) -> String {
        let r = &self.r;
        format!(
            "Reference(theta_d={:?}, theta_dot_d={:?}, theta_ddot_d={:?}, pose={:?})",
            r.theta.as_slice(),
            r.theta_dot.as_slice(),
            r.theta_ddot.as_slice(),
            r.pose.as_slice()
        )
    }
}

/// The Python exception of a failed callback, kept until the run returns.
#[derive(Default)]
pub struct Failure(Option<PyErr>);

impl Failure {
    /// Keep `e` (the first failure wins) and return the core's marker error.
    pub fn keep(&mut self, e: PyErr, key: &'static str, time: f64) -> Error {
        if self.0.is_none() {
            self.0 = Some(e);
        }
        Error::Parameter {
            key,
            limb: None,
            value: time,
            reason: "a part written in Python failed (its exception is raised instead)",
        }
    }

    /// The kept exception, if any.
    pub fn take(&mut self) -> Option<PyErr> {
        self.0.take()
    }
}

/// What `out` holds if it is not real numbers: numpy's type-changing conversion below would
/// turn booleans into 0/1, drop an imaginary part (a `ComplexWarning` at most) and parse
/// numeric strings, so those are refused first. `None` for real numbers (ints, floats).
fn not_real(py: Python<'_>, out: &Bound<'_, PyAny>) -> Option<&'static str> {
    let kind = match out.cast::<PyUntypedArray>() {
        Ok(a) => a.dtype().kind(),
        Err(_) => {
            let asarray = || -> PyResult<u8> {
                let a = py.import("numpy")?.call_method1("asarray", (out,))?;
                Ok(a.cast::<PyUntypedArray>()?.dtype().kind())
            };
            match asarray() {
                Ok(k) => k,
                Err(_) => return Some("not an array of numbers"),
            }
        }
    };
    match kind {
        b'i' | b'u' | b'f' => None,
        b'b' => Some("booleans"),
        b'c' => Some("complex numbers"),
        b'U' | b'S' => Some("strings"),
        b'O' => Some("Python objects, not numbers"),
        _ => Some("not real numbers"),
    }
}

fn error_class<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("schoenflies.errors")?.getattr(name)
}

/// `cls(message, time=..., **extra)` from `schoenflies.errors`, chained to `cause`.
fn typed(
    py: Python<'_>,
    class: &str,
    message: String,
    time: f64,
    extra: &[(&str, &str)],
    cause: Option<PyErr>,
) -> PyErr {
    let make = || -> PyResult<PyErr> {
        let kw = PyDict::new(py);
        kw.set_item("time", time)?;
        for (k, v) in extra {
            kw.set_item(*k, *v)?;
        }
        let err = PyErr::from_value(error_class(py, class)?.call((message.clone(),), Some(&kw))?);
        if let Some(c) = cause {
            err.set_cause(py, Some(c));
        }
        Ok(err)
    };
    make().unwrap_or_else(|e| e)
}

/// A `KeyboardInterrupt` (or other non-`Exception`) passes through unchanged, with a note of
/// where the run stopped.
fn is_interrupt(py: Python<'_>, e: &PyErr) -> bool {
    !e.is_instance_of::<pyo3::exceptions::PyException>(py)
}

/// The exception `e` raised by the Python part `who` (e.g. `controller MyPD`, `plant
/// MujocoPlant.step()`) `when` (e.g. `at t = 0.100250 s`), as the run reports it: an interrupt
/// (`KeyboardInterrupt`, ...) or an error of the package's own tree (e.g. the MuJoCo plant's
/// `SimulationDivergedError`) passes through with a note of where; anything else becomes the
/// typed `class` (`ControllerError`, `PlantError`) naming the part (`key = name`) and the time,
/// chained to `e`.
fn raised(
    py: Python<'_>,
    e: PyErr,
    class: &str,
    (key, name): (&str, &str),
    who: &str,
    when: &str,
    t: f64,
) -> PyErr {
    let own = error_class(py, "SchoenfliesError")
        .map(|c| e.value(py).is_instance(&c).unwrap_or(false))
        .unwrap_or(false);
    if own || is_interrupt(py, &e) {
        add_note(py, &e, format!("in {who} {when}"));
        return e;
    }
    let msg = format!(
        "{who} raised {} {when}: {}",
        e.get_type(py)
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default(),
        e.value(py)
    );
    typed(py, class, msg, t, &[(key, name)], Some(e))
}

/// Add `note` to the exception (PEP 678).
pub fn add_note(py: Python<'_>, e: &PyErr, note: String) {
    let _ = e.value(py).call_method1("add_note", (note,));
}

/// A control law written in Python: `obj.torque(t, theta, theta_dot, reference)` -> (4,) [N m].
pub struct PyLaw {
    obj: Py<PyAny>,
    name: String,
    pub failure: Failure,
}

impl PyLaw {
    /// Wrap `obj` (it must have a callable `torque`).
    pub fn new(obj: &Bound<'_, PyAny>) -> PyResult<PyLaw> {
        let name = obj.get_type().name()?.to_string();
        Ok(PyLaw {
            obj: obj.clone().unbind(),
            name,
            failure: Failure::default(),
        })
    }

    /// `e`, raised by the controller `when`, as the run reports it.
    fn raised(&self, py: Python<'_>, e: PyErr, when: &str, t: f64) -> PyErr {
        let who = format!("controller {}", self.name);
        raised(
            py,
            e,
            "ControllerError",
            ("controller", &self.name),
            &who,
            when,
            t,
        )
    }

    fn call(
        &self,
        py: Python<'_>,
        input: &ControlInput<'_>,
        r: &CoreReference,
    ) -> Result<Vector4<f64>, PyErr> {
        let t = input.t;
        let s = &input.state;
        let reference = Py::new(py, PyReference { r: *r })?;
        let out = self
            .obj
            .bind(py)
            .call_method1(
                "torque",
                (t, arr(py, &s.theta), arr(py, &s.theta_dot), reference),
            )
            .map_err(|e| self.raised(py, e, &format!("at t = {t:.6} s"), t))?;
        let bad = |what: String| {
            typed(
                py,
                "ControllerError",
                format!("controller {} at t = {t:.6} s: {what}", self.name),
                t,
                &[("controller", &self.name)],
                None,
            )
        };
        if let Some(what) = not_real(py, &out) {
            return Err(bad(format!(
                "torque() returned {} ({what}), expected 4 torques [N m] (real numbers)",
                out.repr().map(|r| r.to_string()).unwrap_or_default()
            )));
        }
        let a = numpy::PyArrayLike1::<f64, numpy::AllowTypeChange>::extract(out.as_borrowed())
            .map_err(|_| {
                bad(format!(
                    "torque() returned {}, expected 4 torques [N m] (a sequence of numbers)",
                    out.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?;
        let v = a.as_array();
        if v.len() != 4 {
            return Err(bad(format!(
                "torque() returned {} values (shape {:?}), expected 4 [N m]",
                v.len(),
                a.shape()
            )));
        }
        let tau = Vector4::new(v[0], v[1], v[2], v[3]);
        if let Some(i) = tau.iter().position(|x| !x.is_finite()) {
            return Err(bad(format!(
                "torque() returned a non-finite torque {} for joint {} ({:?} N m)",
                tau[i],
                i + 1,
                tau.as_slice()
            )));
        }
        Ok(tau)
    }
}

impl ControlLaw for PyLaw {
    fn name(&self) -> &'static str {
        "python"
    }

    fn command(
        &mut self,
        input: &ControlInput<'_>,
        r: &CoreReference,
    ) -> schoenflies::Result<Vector4<f64>> {
        if self.failure.0.is_some() {
            // `reset` failed: stop at the first command.
            return Err(Error::Parameter {
                key: "controller",
                limb: None,
                value: input.t,
                reason: "the Python controller's reset() failed",
            });
        }
        let res = Python::attach(|py| self.call(py, input, r));
        res.map_err(|e| self.failure.keep(e, "controller", input.t))
    }

    fn reset(&mut self) {
        let res = Python::attach(|py| -> PyResult<()> {
            let obj = self.obj.bind(py);
            if obj.hasattr("reset")? {
                obj.call_method0("reset")
                    .map_err(|e| self.raised(py, e, "in reset() before the run", f64::NAN))?;
            }
            Ok(())
        });
        if let Err(e) = res {
            self.failure.keep(e, "controller", f64::NAN);
        }
    }
}

/// A plant written in Python: `reset(pose, pose_dot)` and `step(tau, period)`, each returning
/// the new state as a (4, 4) array of rows `theta` [rad], `theta_dot` [rad/s], `pose`
/// [m, m, m, rad], `pose_dot` [m/s, rad/s].
pub struct PyPlant {
    obj: Py<PyAny>,
    name: String,
    state: PlantState,
    pub failure: Failure,
}

impl PyPlant {
    /// Wrap `obj` (it must have `reset` and `step`).
    pub fn new(obj: &Bound<'_, PyAny>) -> PyResult<PyPlant> {
        let name = obj.get_type().name()?.to_string();
        let nan = Vector4::repeat(f64::NAN);
        Ok(PyPlant {
            obj: obj.clone().unbind(),
            name,
            state: PlantState {
                theta: nan,
                theta_dot: nan,
                pose: nan,
                pose_dot: nan,
            },
            failure: Failure::default(),
        })
    }

    fn parse(
        &self,
        py: Python<'_>,
        out: &Bound<'_, PyAny>,
        method: &str,
        t: f64,
    ) -> PyResult<PlantState> {
        let bad = || {
            typed(
                py,
                "PlantError",
                format!(
                    "plant {} at t = {t:.6} s: {method}() must return the state as a (4, 4) float \
                     array (rows theta, theta_dot, pose, pose_dot), got {}",
                    self.name,
                    out.repr().map(|r| r.to_string()).unwrap_or_default()
                ),
                t,
                &[("plant", &self.name)],
                None,
            )
        };
        if let Some(what) = not_real(py, out) {
            return Err(typed(
                py,
                "PlantError",
                format!(
                    "plant {} at t = {t:.6} s: {method}() returned {} ({what}); the state is a \
                     (4, 4) array of real numbers (rows theta, theta_dot, pose, pose_dot)",
                    self.name,
                    out.repr().map(|r| r.to_string()).unwrap_or_default()
                ),
                t,
                &[("plant", &self.name)],
                None,
            ));
        }
        let a = numpy::PyArrayLike2::<f64, numpy::AllowTypeChange>::extract(out.as_borrowed())
            .map_err(|_| bad())?;
        let v = a.as_array();
        if v.shape() != [4, 4] {
            return Err(bad());
        }
        const ROWS: [&str; 4] = ["theta", "theta_dot", "pose", "pose_dot"];
        if let Some(((i, j), x)) = v.indexed_iter().find(|(_, x)| !x.is_finite()) {
            return Err(typed(
                py,
                "PlantError",
                format!(
                    "plant {} at t = {t:.6} s: {method}() returned a non-finite state: {}[{j}] = {x}",
                    self.name, ROWS[i]
                ),
                t,
                &[("plant", &self.name)],
                None,
            ));
        }
        let r = |i: usize| Vector4::new(v[(i, 0)], v[(i, 1)], v[(i, 2)], v[(i, 3)]);
        Ok(PlantState {
            theta: r(0),
            theta_dot: r(1),
            pose: r(2),
            pose_dot: r(3),
        })
    }

    /// `e`, raised by the plant's `method`, as the run reports it.
    fn wrap(&self, py: Python<'_>, e: PyErr, method: &str, t: f64) -> PyErr {
        let who = format!("plant {}.{method}()", self.name);
        let when = format!("at t = {t:.6} s");
        raised(py, e, "PlantError", ("plant", &self.name), &who, &when, t)
    }
}

impl Plant for PyPlant {
    fn reset(
        &mut self,
        t: f64,
        pose: &Vector4<f64>,
        pose_dot: &Vector4<f64>,
    ) -> schoenflies::Result<()> {
        let res = Python::attach(|py| -> PyResult<PlantState> {
            let out = self
                .obj
                .bind(py)
                .call_method1("reset", (arr(py, pose), arr(py, pose_dot)))
                .map_err(|e| self.wrap(py, e, "reset", t))?;
            self.parse(py, &out, "reset", t)
        });
        match res {
            Ok(s) => {
                self.state = s;
                Ok(())
            }
            Err(e) => Err(self.failure.keep(e, "plant", t)),
        }
    }

    fn state(&self) -> PlantState {
        self.state
    }

    fn step(&mut self, t: f64, period: f64, tau: &Vector4<f64>) -> schoenflies::Result<()> {
        let res = Python::attach(|py| -> PyResult<PlantState> {
            let out = self
                .obj
                .bind(py)
                .call_method1("step", (arr(py, tau), period))
                .map_err(|e| self.wrap(py, e, "step", t))?;
            self.parse(py, &out, "step", t + period)
        });
        match res {
            Ok(s) => {
                self.state = s;
                Ok(())
            }
            Err(e) => Err(self.failure.keep(e, "plant", t)),
        }
    }
}
