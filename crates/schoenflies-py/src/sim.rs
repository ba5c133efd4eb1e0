//! `schoenflies._core.Controller` (a law of the core's registry: one control step, or the
//! controller of a run) and `schoenflies._core.simulate` (one closed-loop run as one native call
//! without the GIL; a plant or controller written in Python is called back per control period).

use std::borrow::Cow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::Duration;

use nalgebra::Vector4;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods, PyList, PyString};
use schoenflies::control::{self, Compensation, ControllerModel, LawOptions, OptionValue, LAWS};
use schoenflies::sim::{
    options, BatchOptions, BatchRun, CartesianReference, ControllerStep, LawSpec, LogView, Metrics,
    OwnedLog, Plant, RunOptions, RunSpec, SimConfig, SimSummary, StepReference, TaskSpacePlant,
};
use schoenflies::PayloadSchedule;
use schoenflies::{ControlLaw, Error, MassModelKind, N_LIMBS};

use crate::callback::{add_note, Failure, PyLaw, PyPlant};
use crate::conv::{parse_name, per_joint, set_run_option, vec4_any};
use crate::errors::{parameter_error, to_pyerr};
use crate::model::Model;

/// Largest number of samples one simulation may log (about 3 GB of logs).
const MAX_LOG_SAMPLES: usize = 10_000_000;

/// Periods between two checks for Ctrl-C (about 1 ms of the built-in loop at 4 kHz).
const SIGNAL_CHECK_EVERY: usize = 256;

fn limits(v: Option<Vec<f64>>, default: [f64; N_LIMBS]) -> PyResult<[f64; N_LIMBS]> {
    match v {
        None => Ok(default),
        Some(v) => Ok(per_joint(&v, "torque_limits", "N m")?.into()),
    }
}

/// A registry error with the name the caller used (the core's key is static).
pub(crate) fn law_error(
    e: Error,
    law: &str,
    gains: &[(String, f64)],
    options: &LawOptions,
) -> PyErr {
    if let Error::Parameter {
        key: "options",
        value,
        reason,
        ..
    } = e
    {
        let name = options
            .0
            .get(value as usize)
            .map(|o| o.0.as_str())
            .unwrap_or("?");
        let known: Vec<&str> = control::law_spec(law)
            .map(|s| s.options.iter().map(|o| o.name).collect())
            .unwrap_or_default();
        return parameter_error(
            name,
            format!(
                "law {law:?}, option {name:?}: {reason} (its options: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ),
        );
    }
    if let Error::Parameter {
        key: "gains",
        value,
        ..
    } = e
    {
        let name = gains
            .get(value as usize)
            .map(|g| g.0.as_str())
            .unwrap_or("?");
        let known: Vec<&str> = control::law_spec(law)
            .map(|s| s.gains.iter().map(|g| g.name).collect())
            .unwrap_or_default();
        return parameter_error(
            name,
            format!(
                "law {law:?} has no gain {name:?} (its gains: {})",
                known.join(", ")
            ),
        );
    }
    if let Error::Invalid { key: "law", .. } = e {
        let names: Vec<&str> = LAWS.iter().map(|s| s.name).collect();
        return parameter_error(
            "law",
            format!("law = {law:?}: expected one of {}", names.join(", ")),
        );
    }
    to_pyerr(e)
}

/// A law of the core's registry with its model and torque limits.
#[pyclass(module = "schoenflies._core")]
pub struct Controller {
    name: String,
    gains: Vec<(String, f64)>,
    cmodel: ControllerModel,
    options: LawOptions,
    torque_max: [f64; N_LIMBS],
    /// The core's step of the law (warm starts, clip flags, counters) for `torque` calls.
    step: Mutex<ControllerStep>,
}

impl Controller {
    /// The law's spec (a run builds a fresh law from it).
    fn spec(&self) -> LawSpec {
        LawSpec {
            name: self.name.clone(),
            gains: self.gains.clone(),
            model: self.cmodel,
            options: self.options.clone(),
        }
    }
}

/// A law's options from a dict: a `str` is a name, a dict `{"period": T [s], "points":
/// [(t [s], kg), ...]}` a payload schedule, another dict `{name: (low, high)}` bounds,
/// anything else a list of numbers.
fn law_options(options: Option<Bound<'_, PyDict>>) -> PyResult<LawOptions> {
    let mut out = LawOptions::default();
    let Some(d) = options else {
        return Ok(out);
    };
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let value = if let Ok(t) = v.extract::<String>() {
            OptionValue::Text(t)
        } else if let Ok(sd) = v.cast::<PyDict>() {
            if sd.contains("period")? {
                schedule(&key, sd)?
            } else {
                let mut b = Vec::with_capacity(sd.len());
                for (name, pair) in sd.iter() {
                    let name: String = name.extract()?;
                    let (lo, hi): (f64, f64) = pair.extract().map_err(|_| {
                        parameter_error(
                            &key,
                            format!("option {key}[{name:?}] = {pair}: expected (low, high)"),
                        )
                    })?;
                    b.push((name, lo, hi));
                }
                OptionValue::Bounds(b)
            }
        } else {
            let x: Vec<f64> = v.extract().map_err(|_| {
                parameter_error(
                    &key,
                    format!("option {key} = {v}: expected a name, numbers, a schedule or bounds"),
                )
            })?;
            OptionValue::Numbers(x)
        };
        out.0.push((key, value));
    }
    Ok(out)
}

/// A payload schedule option `{"period": T [s], "points": [(t [s], kg), ...]}`.
fn schedule(key: &str, sd: &Bound<'_, PyDict>) -> PyResult<OptionValue> {
    let bad = || {
        parameter_error(
            key,
            format!(
                "option {key}: a schedule is {{\"period\": T [s], \"points\": [(t [s], kg), ...]}}"
            ),
        )
    };
    let period: f64 = sd
        .get_item("period")?
        .ok_or_else(bad)?
        .extract()
        .map_err(|_| bad())?;
    let points: Vec<(f64, f64)> = sd
        .get_item("points")?
        .ok_or_else(bad)?
        .extract()
        .map_err(|_| bad())?;
    Ok(OptionValue::Schedule(Box::new(
        PayloadSchedule::new(period, &points).map_err(to_pyerr)?,
    )))
}

#[pymethods]
impl Controller {
    /// See `_core.pyi`.
    #[new]
    #[pyo3(signature = (model, law, gains, *, mass_model="lumped", friction="paper", payload=None, torque_limits=None, options=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: PyRef<'_, Model>,
        law: &str,
        gains: Bound<'_, PyDict>,
        mass_model: &str,
        friction: &str,
        payload: Option<Bound<'_, PyAny>>,
        torque_limits: Option<Vec<f64>>,
        options: Option<Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let options = law_options(options)?;
        let m = model.inner;
        let rigid = parse_name::<MassModelKind>(mass_model, "model")? == MassModelKind::Rigid;
        let compensation: Compensation = parse_name(friction, "friction")?;
        // A number [kg] (the fixed payload) or a schedule (the gripper's signal).
        let (fixed, schedule) = match &payload {
            None => (None, None),
            Some(p) => match p.extract::<crate::payload::PayloadSchedule>() {
                Ok(s) => (None, Some(s.inner)),
                Err(_) => (
                    Some(p.extract::<f64>().map_err(|_| {
                        crate::errors::parameter_error(
                            "payload",
                            format!(
                                "payload = {}: expected a number [kg] or a payload schedule",
                                p.repr().map_or_else(|_| "?".into(), |r| r.to_string())
                            ),
                        )
                    })?),
                    None,
                ),
            },
        };
        let mut cmodel = ControllerModel::new(&m, fixed, rigid, compensation).map_err(to_pyerr)?;
        if let Some(s) = schedule {
            cmodel = cmodel.with_schedule(s, rigid);
        }
        let mut g = Vec::with_capacity(gains.len());
        for (k, v) in gains.iter() {
            let key: String = k.extract()?;
            let val: f64 = v.extract().map_err(|_| {
                parameter_error(&key, format!("gain {key} = {v}: must be a number"))
            })?;
            g.push((key, val));
        }
        let torque_max = limits(torque_limits, m.params.limits.torque_max)?;
        let gv: Vec<(&str, f64)> = g.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let built = control::build_with(law, &gv, &cmodel, &options)
            .map_err(|e| law_error(e, law, &g, &options))?;
        let step = ControllerStep::new(built, &m, torque_max).map_err(to_pyerr)?;
        Ok(Controller {
            name: law.to_string(),
            gains: g,
            cmodel,
            options,
            torque_max,
            step: Mutex::new(step),
        })
    }

    /// See `_core.pyi`.
    #[pyo3(signature = (theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, *, pose=None, pose_d=None, t=0.0, period=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn torque<'py>(
        &mut self,
        py: Python<'py>,
        theta: Bound<'py, PyAny>,
        theta_dot: Bound<'py, PyAny>,
        theta_d: Bound<'py, PyAny>,
        theta_dot_d: Bound<'py, PyAny>,
        theta_ddot_d: Bound<'py, PyAny>,
        pose: Option<Bound<'py, PyAny>>,
        pose_d: Option<Bound<'py, PyAny>>,
        t: f64,
        period: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pose = pose.map(|p| vec4_any(&p, "pose")).transpose()?;
        let r = StepReference {
            theta: vec4_any(&theta_d, "theta_d")?,
            theta_dot: vec4_any(&theta_dot_d, "theta_dot_d")?,
            theta_ddot: vec4_any(&theta_ddot_d, "theta_ddot_d")?,
            pose: pose_d.map(|p| vec4_any(&p, "pose_d")).transpose()?,
            pose_dot: Vector4::zeros(),
        };
        let tau = self
            .step
            .lock()
            .expect("not poisoned")
            .step(
                t,
                period,
                &vec4_any(&theta, "theta")?,
                &vec4_any(&theta_dot, "theta_dot")?,
                pose.as_ref(),
                &r,
            )
            .map_err(to_pyerr)?;
        Ok(Array1::from_iter(tau.iter().copied()).into_pyarray(py))
    }

    /// Per joint, the number of `torque` calls whose command was clipped.
    #[getter]
    fn saturation_counts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        let counts = self.step.lock().expect("not poisoned").saturation();
        Array1::from_iter(counts.iter().copied()).into_pyarray(py)
    }

    /// Zero the saturation counters, reset the law's state (integrators), forget the
    /// forward-geometry warm starts.
    fn reset(&mut self) {
        self.step.lock().expect("not poisoned").reset();
    }

    /// The law's name.
    #[getter]
    fn law(&self) -> &str {
        &self.name
    }

    /// The gains as given (name -> value).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.gains {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Name and unit of each value of the law's state (e.g. an adaptive law's estimate), in
    /// the order of a run's `law_state` columns.
    #[getter]
    fn state_names(&self) -> PyResult<Vec<(String, &'static str)>> {
        let law = self
            .spec()
            .build()
            .map_err(|e| law_error(e, &self.name, &self.gains, &self.options))?;
        Ok(law.state_names())
    }

    /// Per-joint torque limits [N m].
    #[getter]
    fn torque_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.torque_max.iter().copied()).into_pyarray(py)
    }
}

/// The registered laws: name -> (summary, [(gain, unit, default or None)]).
#[pyfunction]
pub fn control_laws(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for s in LAWS {
        let gains: Vec<(&str, &str, Option<f64>)> = s
            .gains
            .iter()
            .map(|g| (g.name, g.unit, g.default))
            .collect();
        d.set_item(s.name, (s.summary, gains))?;
    }
    Ok(d)
}

/// A `(N, 4)` batch as row-major values: borrowed if C-contiguous, else copied in logical
/// order (a Fortran-ordered or strided array is read as the values it shows, not its memory).
pub(crate) fn flat<'a>(a: &'a PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<Cow<'a, [f64]>> {
    let v = a.as_array();
    if v.shape()[1] != N_LIMBS {
        return Err(parameter_error(
            what,
            format!("{what}: expected shape (N, 4), got {:?}", v.shape()),
        ));
    }
    if a.is_c_contiguous() {
        if let Ok(s) = a.as_slice() {
            return Ok(Cow::Borrowed(s));
        }
    }
    Ok(Cow::Owned(v.iter().copied().collect()))
}

/// Either plant of a run (one per run: its size does not matter).
#[allow(clippy::large_enum_variant)]
pub(crate) enum AnyPlant {
    Native(Box<TaskSpacePlant>),
    Python(PyPlant),
}

/// Either controller of a run (one per run: its size does not matter).
#[allow(clippy::large_enum_variant)]
pub(crate) enum AnyLaw {
    Native(LawSpec),
    Python(PyLaw),
}

/// The options of one run as Python passes them (`_core.simulate`'s keywords, or one dict of
/// `_core.simulate_batch`'s runs): the core's run options (`schoenflies::sim::options`, every
/// value converted and checked there) and what is a Python object: a plant written in Python
/// (`plant` given as an object, not a name) and the robot of the built-in plant's dynamics.
pub(crate) struct RunArgs<'py> {
    options: RunOptions,
    /// A plant written in Python (`None`: the built-in plant of `options`).
    plant: Option<Bound<'py, PyAny>>,
    /// The robot of the plant's dynamics (masses, payload, friction), of the run's geometry;
    /// `None`: the run's model.
    plant_model: Option<schoenflies::Model>,
}

/// The one key of a run besides the core's options (`sim::options::OPTIONS`) and a caller's
/// `extra` keys: the built-in plant's robot, a `_core.Model`.
const PLANT_MODEL: &str = "plant_model";

fn item<'py, T: FromPyObjectOwned<'py>>(
    d: &Bound<'py, PyDict>,
    key: &str,
    default: Option<T>,
) -> PyResult<T> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() || default.is_none() => v.extract().map_err(|_| {
            parameter_error(
                key,
                format!(
                    "{key} = {}: wrong type",
                    v.repr().map_or_else(|_| "?".into(), |r| r.to_string())
                ),
            )
        }),
        _ => default.ok_or_else(|| parameter_error(key, format!("{key} is missing"))),
    }
}

fn opt_item<'py, T: FromPyObjectOwned<'py>>(
    d: &Bound<'py, PyDict>,
    key: &str,
) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => {
            Ok(Some(v.extract().map_err(|_| {
                parameter_error(key, format!("{key}: wrong type"))
            })?))
        }
        _ => Ok(None),
    }
}

impl<'py> RunArgs<'py> {
    /// The options of `d` (the core's keys, `plant_model`; a key missing or `None` keeps the
    /// core's default); any other key but those of `extra` is refused by name, with the
    /// nearest option as a hint.
    pub(crate) fn from_dict(d: &Bound<'py, PyDict>, extra: &[&str]) -> PyResult<Self> {
        for k in d.keys() {
            let k: String = k.extract()?;
            if options::spec(&k).is_none() && k != PLANT_MODEL && !extra.contains(&k.as_str()) {
                return Err(parameter_error(
                    &k,
                    format!("`{k}` {}", options::unknown_key_hint(&k)),
                ));
            }
        }
        let mut args = RunArgs {
            options: RunOptions::new(),
            plant: None,
            plant_model: None,
        };
        for (k, v) in d.iter() {
            if v.is_none() {
                continue;
            }
            let k: String = k.extract()?;
            if k == PLANT_MODEL {
                let m = v.extract::<PyRef<'_, Model>>().map_err(|_| {
                    parameter_error(PLANT_MODEL, "plant_model must be a _core.Model".into())
                })?;
                args.plant_model = Some(m.inner);
            } else if let Some(spec) = options::spec(&k) {
                if spec.name == "plant" && !v.is_instance_of::<PyString>() {
                    args.plant = Some(v);
                } else {
                    set_run_option(&mut args.options, spec, &v)?;
                }
            }
        }
        Ok(args)
    }

    /// Plant, controller and configuration of the run on `m` (the plant's kinematics).
    pub(crate) fn build(
        &self,
        _py: Python<'py>,
        m: &schoenflies::Model,
        controller: &Bound<'py, PyAny>,
    ) -> PyResult<(AnyPlant, AnyLaw, SimConfig)> {
        let the_plant = match &self.plant {
            None => AnyPlant::Native(Box::new(
                self.options
                    .plant(m, self.plant_model.as_ref())
                    .map_err(to_pyerr)?,
            )),
            Some(plant) => {
                if self.plant_model.is_some() {
                    return Err(parameter_error(
                        PLANT_MODEL,
                        "plant_model belongs to a built-in plant; a plant object carries its own"
                            .into(),
                    ));
                }
                self.options.check_external_plant().map_err(to_pyerr)?;
                for method in ["reset", "step"] {
                    if !plant.hasattr(method)? {
                        return Err(parameter_error(
                            "plant",
                            format!(
                                "plant = {}: expected \"rigid\", \"lumped\" or an object with \
                                 reset(pose, pose_dot) and step(tau, period)",
                                plant.repr()?
                            ),
                        ));
                    }
                }
                AnyPlant::Python(PyPlant::new(plant)?)
            }
        };
        let (the_law, default_limits) = if let Ok(c) = controller.cast::<Controller>() {
            let c = c.borrow();
            (AnyLaw::Native(c.spec()), c.torque_max)
        } else if controller.hasattr("torque")? {
            if self.options.continuous() {
                return Err(parameter_error(
                    "control_rate",
                    "a controller written in Python runs once per control period: it needs a \
                     control rate (continuous time calls the law at every integrator stage)"
                        .into(),
                ));
            }
            let robot = self.plant_model.as_ref().unwrap_or(m);
            (
                AnyLaw::Python(PyLaw::new(controller)?),
                robot.params.limits.torque_max,
            )
        } else {
            return Err(parameter_error(
                "controller",
                format!(
                    "controller = {}: expected a _core.Controller or an object with torque(t, \
                     theta, theta_dot, reference)",
                    controller.repr()?
                ),
            ));
        };
        let mut cfg = self.options.config(default_limits).map_err(to_pyerr)?;
        cfg.monitor_every = SIGNAL_CHECK_EVERY;
        samples_of(cfg.steps)?;
        Ok((the_plant, the_law, cfg))
    }
}

/// The core's run options (`sim::options::OPTIONS`): `[(name, kind, unit, default, range,
/// doc)]`, the default `None` where a run has none (required, or unset).
#[pyfunction]
pub fn run_options(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    use schoenflies::sim::options::{Kind as K, Value as V};
    let out = PyList::empty(py);
    for s in &options::OPTIONS {
        let kind = match s.kind {
            K::Bool => "bool",
            K::Int => "int",
            K::Real => "real",
            K::Text => "name",
            K::Reals4 => "4 reals",
            K::Schedule => "payload schedule",
        };
        let default: Bound<'_, PyAny> = match s.default {
            None => py.None().into_bound(py),
            Some(V::Bool(b)) => b.into_pyobject(py)?.to_owned().into_any(),
            Some(V::Int(n)) => n.into_pyobject(py)?.into_any(),
            Some(V::Real(x)) => x.into_pyobject(py)?.into_any(),
            Some(V::Text(t)) => t.into_pyobject(py)?.into_any(),
            Some(V::Reals(v)) => PyList::new(py, v)?.into_any(),
            Some(V::Schedule(s)) => crate::payload::PayloadSchedule { inner: *s }
                .into_pyobject(py)?
                .into_any(),
        };
        out.append((s.name, kind, s.unit, default, s.range.describe(), s.doc))?;
    }
    Ok(out)
}

/// `steps + 1`, refused above [`MAX_LOG_SAMPLES`].
fn samples_of(steps: usize) -> PyResult<usize> {
    steps
        .checked_add(1)
        .filter(|&n| n <= MAX_LOG_SAMPLES)
        .ok_or_else(|| {
            parameter_error(
                "steps",
                format!(
                    "steps = {steps}: more than {MAX_LOG_SAMPLES} logged samples (10 arrays of \
                     (steps + 1, 4) float64); lower the control or sample rate or the duration"
                ),
            )
        })
}

const LOG_NAMES: [&str; 9] = [
    "theta",
    "theta_dot",
    "theta_d",
    "theta_dot_d",
    "theta_ddot_d",
    "tau",
    "pose",
    "pose_dot",
    "pose_d",
];

/// The log and summary of a run as the dict `_core.simulate` returns.
fn log_dict<'py>(
    py: Python<'py>,
    log: OwnedLog,
    summary: &SimSummary,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let n = log.t.len();
    out.set_item("t", Array1::from_vec(log.t).into_pyarray(py))?;
    for (name, a) in LOG_NAMES.into_iter().zip(log.rows) {
        let a = Array2::from_shape_vec((n, N_LIMBS), a).expect("(n, 4) row-major");
        out.set_item(name, a.into_pyarray(py))?;
    }
    let w = log.law_width;
    let ls = Array2::from_shape_vec((if w == 0 { 0 } else { n }, w), log.law_state)
        .expect("(n, width) row-major");
    out.set_item("law_state", ls.into_pyarray(py))?;
    out.set_item(
        "saturation",
        Array1::from_iter(summary.saturation.iter().copied()).into_pyarray(py),
    )?;
    out.set_item("rhs_evaluations", summary.rhs_evaluations)?;
    Ok(out)
}

fn metrics_dict<'py>(py: Python<'py>, m: &Metrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let a = |v: &[f64]| Array1::from_vec(v.to_vec()).into_pyarray(py);
    d.set_item("peak_e", a(&m.peak_e))?;
    d.set_item("peak_e_dot", a(&m.peak_e_dot))?;
    d.set_item("peak_tau", a(&m.peak_tau))?;
    d.set_item("rms_tau", a(&m.rms_tau))?;
    d.set_item("peak_position_error", a(&m.peak_position_error))?;
    d.set_item("position_error_at_peak", a(&m.position_error_at_peak))?;
    d.set_item("peak_orientation_error", m.peak_orientation_error)?;
    d.set_item("iae", m.iae)?;
    d.set_item("ise", m.ise)?;
    d.set_item("itae", m.itae)?;
    Ok(d)
}

/// The metrics of a log (see `_core.pyi` and `SimulationResult.metrics`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn log_metrics<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    theta: PyReadonlyArray2<'py, f64>,
    theta_dot: PyReadonlyArray2<'py, f64>,
    theta_d: PyReadonlyArray2<'py, f64>,
    theta_dot_d: PyReadonlyArray2<'py, f64>,
    tau: PyReadonlyArray2<'py, f64>,
    pose: PyReadonlyArray2<'py, f64>,
    pose_d: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (theta, theta_dot, theta_d, theta_dot_d, tau, pose, pose_d) = (
        flat(&theta, "theta")?,
        flat(&theta_dot, "theta_dot")?,
        flat(&theta_d, "theta_d")?,
        flat(&theta_dot_d, "theta_dot_d")?,
        flat(&tau, "tau")?,
        flat(&pose, "pose")?,
        flat(&pose_d, "pose_d")?,
    );
    let t_owned: Vec<f64> = t.as_array().iter().copied().collect();
    let view = LogView {
        t: &t_owned,
        theta: &theta,
        theta_dot: &theta_dot,
        theta_d: &theta_d,
        theta_dot_d: &theta_dot_d,
        tau: &tau,
        pose: &pose,
        pose_d: &pose_d,
    };
    let n = view.samples().map_err(to_pyerr)?;
    let m = Metrics::of(&view, 0..n).map_err(to_pyerr)?;
    metrics_dict(py, &m)
}

/// The samples `start..stop` of cycle `k` of a log at times `t` [s] of cycles `span` [s] long,
/// and the saturation counts (4,) in them against `torque_limits` [N m] (the window and counts
/// of `simulate_batch`'s `metrics_cycle`; see `_core.pyi` and `SimulationResult.cycle`).
#[pyfunction]
pub fn cycle_window<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    tau: PyReadonlyArray2<'py, f64>,
    k: usize,
    span: f64,
    torque_limits: Vec<f64>,
) -> PyResult<(usize, usize, Bound<'py, PyArray1<u64>>)> {
    if !(span.is_finite() && span > 0.0) {
        return Err(parameter_error(
            "span",
            format!("span = {span}: the cycle duration must be a positive number of seconds"),
        ));
    }
    let limits = limits(Some(torque_limits), [f64::INFINITY; N_LIMBS])?;
    let t: Vec<f64> = t.as_array().iter().copied().collect();
    let tau = flat(&tau, "tau")?;
    if tau.len() != N_LIMBS * t.len() {
        return Err(parameter_error(
            "tau",
            format!(
                "tau: expected {} samples (as many as t), got {}",
                t.len(),
                tau.len() / N_LIMBS
            ),
        ));
    }
    let w = schoenflies::sim::metrics::cycle_window(&t, k, span).ok_or_else(|| {
        parameter_error(
            "cycle",
            format!("cycle k = {k}: no sample of the log falls in it (cycles of {span} s)"),
        )
    })?;
    let sat = schoenflies::sim::metrics::saturation_in(&tau, w.clone(), &limits);
    Ok((
        w.start,
        w.end,
        Array1::from_vec(sat.to_vec()).into_pyarray(py),
    ))
}

/// One closed-loop simulation (see `_core.pyi` and `schoenflies.simulate`): the options are
/// the keywords of a run (as one run dict of `simulate_batch`, read by `RunArgs::from_dict`).
#[pyfunction]
#[pyo3(signature = (model, controller, t0, dt_ref, pose, pose_dot, pose_ddot, **options))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    controller: Bound<'py, PyAny>,
    t0: f64,
    dt_ref: f64,
    pose: PyReadonlyArray2<'py, f64>,
    pose_dot: PyReadonlyArray2<'py, f64>,
    pose_ddot: PyReadonlyArray2<'py, f64>,
    options: Option<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = model.inner;
    let options = options.unwrap_or_else(|| PyDict::new(py));
    let args = RunArgs::from_dict(&options, &[])?;
    let (mut the_plant, the_law, cfg) = args.build(py, &m, &controller)?;
    let steps = cfg.steps;
    let mut the_law = match the_law {
        AnyLaw::Native(spec) => NativeOrPy::Native(
            spec.build()
                .map_err(|e| law_error(e, &spec.name, &spec.gains, &spec.options))?,
        ),
        AnyLaw::Python(l) => NativeOrPy::Python(l),
    };
    let (p, pd, pdd) = (
        flat(&pose, "pose")?,
        flat(&pose_dot, "pose_dot")?,
        flat(&pose_ddot, "pose_ddot")?,
    );
    let n = samples_of(steps)?;
    let mut interrupted = Failure::default();
    let result = py.detach(|| {
        let reference = CartesianReference::new(t0, dt_ref, &p, &pd, &pdd)?;
        cfg.validate(&reference)?;
        let width = match &the_law {
            NativeOrPy::Native(l) => l.state_len(),
            NativeOrPy::Python(l) => l.state_len(),
        };
        let mut log = OwnedLog {
            t: vec![0.0; n],
            rows: core::array::from_fn(|_| vec![0.0; N_LIMBS * n]),
            law_state: vec![0.0; width * n],
            law_width: width,
        };
        let summary = {
            let mut sim_log = log.log(n);
            let mut monitor = |k: usize, time: f64| -> schoenflies::Result<()> {
                Python::attach(|py| {
                    py.check_signals().map_err(|e| {
                        add_note(
                            py,
                            &e,
                            format!("simulation interrupted at t = {time:.6} s (step {k})"),
                        );
                        interrupted.keep(e, "interrupt", time)
                    })
                })
            };
            let plant: &mut dyn Plant = match &mut the_plant {
                AnyPlant::Native(p) => &mut **p,
                AnyPlant::Python(p) => p,
            };
            let law: &mut dyn ControlLaw = match &mut the_law {
                NativeOrPy::Native(l) => l,
                NativeOrPy::Python(l) => l,
            };
            schoenflies::sim::simulate_monitored(
                &m,
                plant,
                law,
                &reference,
                &cfg,
                &mut sim_log,
                &mut monitor,
            )?
        };
        Ok::<_, schoenflies::Error>((log, summary))
    });
    let kept = interrupted
        .take()
        .or_else(|| match &mut the_law {
            NativeOrPy::Python(l) => l.failure.take(),
            NativeOrPy::Native(_) => None,
        })
        .or_else(|| match &mut the_plant {
            AnyPlant::Python(p) => p.failure.take(),
            AnyPlant::Native(_) => None,
        });
    if let Some(e) = kept {
        return Err(e);
    }
    let (log, summary) = result.map_err(to_pyerr)?;
    log_dict(py, log, &summary)
}

/// A built controller of a single run.
enum NativeOrPy {
    Native(Box<dyn ControlLaw + Send>),
    Python(PyLaw),
}

/// Mark `e` as the error of run `index` of a batch (attribute `run`, and a note).
fn in_run(py: Python<'_>, e: PyErr, index: usize) -> PyErr {
    let _ = e.value(py).setattr("run", index);
    add_note(py, &e, format!("in run {index} of the batch"));
    e
}

/// Many closed-loop simulations on threads without the GIL (see `_core.pyi` and
/// `schoenflies.simulate_batch`).
#[pyfunction]
#[pyo3(signature = (references, runs, *, threads=0, keep_logs=true, stop_on_error=true))]
pub fn simulate_batch<'py>(
    py: Python<'py>,
    references: Vec<(
        f64,
        f64,
        PyReadonlyArray2<'py, f64>,
        PyReadonlyArray2<'py, f64>,
        PyReadonlyArray2<'py, f64>,
    )>,
    runs: Vec<Bound<'py, PyDict>>,
    threads: usize,
    keep_logs: bool,
    stop_on_error: bool,
) -> PyResult<Bound<'py, PyList>> {
    let mut grids = Vec::with_capacity(references.len());
    // Row-major views of the references (a copy only for a Fortran-ordered or strided one),
    // alive as long as the grids that borrow them.
    let flats = references
        .iter()
        .map(|(_, _, p, pd, pdd)| {
            Ok((
                flat(p, "pose")?,
                flat(pd, "pose_dot")?,
                flat(pdd, "pose_ddot")?,
            ))
        })
        .collect::<PyResult<Vec<_>>>()?;
    for (i, ((t0, dt, ..), (p, pd, pdd))) in references.iter().zip(&flats).enumerate() {
        let r = CartesianReference::new(*t0, *dt, p, pd, pdd).map_err(|e| {
            let e = to_pyerr(e);
            add_note(py, &e, format!("in reference {i} of the batch"));
            e
        })?;
        grids.push(r);
    }
    let mut specs = Vec::with_capacity(runs.len());
    for (i, d) in runs.iter().enumerate() {
        let spec = (|| -> PyResult<RunSpec> {
            let model: PyRef<'_, Model> = item(d, "model", None::<Bound<'py, PyAny>>)?
                .extract()
                .map_err(|_| parameter_error("model", "model must be a _core.Model".into()))?;
            let controller: Bound<'py, PyAny> = item(d, "controller", None)?;
            let reference: usize = item(d, "reference", None)?;
            if reference >= grids.len() {
                return Err(parameter_error(
                    "reference",
                    format!(
                        "reference = {reference}: the batch has {} reference(s)",
                        grids.len()
                    ),
                ));
            }
            let metrics_cycle: Option<(usize, f64)> = opt_item(d, "metrics_cycle")?;
            let args =
                RunArgs::from_dict(d, &["model", "controller", "reference", "metrics_cycle"])?;
            let (plant, law, cfg) = args.build(py, &model.inner, &controller)?;
            let (AnyPlant::Native(plant), AnyLaw::Native(law)) = (plant, law) else {
                return Err(parameter_error(
                    "plant",
                    "simulate_batch runs the built-in plants (\"rigid\", \"lumped\") and \
                     controllers; a plant or controller written in Python runs with simulate"
                        .into(),
                ));
            };
            law.build()
                .map_err(|e| law_error(e, &law.name, &law.gains, &law.options))?;
            cfg.validate(&grids[reference]).map_err(to_pyerr)?;
            Ok(RunSpec {
                plant: *plant,
                law,
                reference,
                config: cfg,
                metrics_cycle,
            })
        })()
        .map_err(|e| in_run(py, e, i))?;
        specs.push(spec);
    }
    let options = BatchOptions {
        threads,
        keep_logs,
        stop_on_error,
    };
    let cancel = AtomicBool::new(false);
    let mut interrupt: Option<PyErr> = None;
    let outcome = std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        let (grids, specs, cancel) = (&grids, &specs, &cancel);
        s.spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                schoenflies::sim::simulate_batch(grids, specs, &options, cancel)
            }));
            let _ = tx.send(r);
        });
        // The receiver is only used here; the mutex makes it shareable with the GIL released.
        let rx = Mutex::new(rx);
        loop {
            let wait = || {
                rx.lock()
                    .expect("not poisoned")
                    .recv_timeout(Duration::from_millis(50))
            };
            match py.detach(wait) {
                Ok(r) => break r,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupt.is_none() {
                        if let Err(e) = py.check_signals() {
                            cancel.store(true, Ordering::Relaxed);
                            interrupt = Some(e);
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    unreachable!("the batch thread sends before it ends")
                }
            }
        }
    });
    if let Some(e) = interrupt {
        add_note(py, &e, "simulate_batch interrupted".into());
        return Err(e);
    }
    let outcome = outcome
        .map_err(|_| PyRuntimeError::new_err("simulate_batch: a worker thread panicked"))?
        .map_err(to_pyerr)?;
    let out = PyList::empty(py);
    for (i, run) in outcome.into_iter().enumerate() {
        match run {
            BatchRun::Done(r) => {
                let r = *r;
                let d = match r.log {
                    Some(log) => log_dict(py, log, &r.summary)?,
                    None => {
                        let d = PyDict::new(py);
                        d.set_item(
                            "saturation",
                            Array1::from_iter(r.summary.saturation.iter().copied())
                                .into_pyarray(py),
                        )?;
                        d.set_item("rhs_evaluations", r.summary.rhs_evaluations)?;
                        d
                    }
                };
                d.set_item("metrics", metrics_dict(py, &r.metrics)?)?;
                d.set_item("wall_time_s", r.wall_time)?;
                d.set_item(
                    "window_saturation",
                    Array1::from_iter(r.saturation.iter().copied()).into_pyarray(py),
                )?;
                out.append(d)?;
            }
            BatchRun::Failed(e) => {
                let e = in_run(py, to_pyerr(e), i);
                out.append(e.into_value(py))?;
            }
            BatchRun::Skipped => out.append(py.None())?,
        }
    }
    Ok(out)
}
