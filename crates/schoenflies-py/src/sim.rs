//! `schoenflies._core.Controller` (one control step, for plants written in Python) and
//! `schoenflies._core.simulate` (one closed-loop run as one native call, without the GIL).

use nalgebra::Vector4;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};
use schoenflies::sim::{CartesianReference, Plant, SimConfig, SimLog, VelocityEstimator};
use schoenflies::{
    Controller as CoreController, Friction, JointState, Law, MassModel, Reference, RobotParams,
    N_LIMBS,
};

use crate::errors::{parameter_error, to_pyerr};
use crate::model::Model;

/// Largest number of samples one simulation may log (about 3 GB of logs).
const MAX_LOG_SAMPLES: usize = 10_000_000;

fn vec4(v: &PyReadonlyArray1<'_, f64>, what: &str) -> PyResult<Vector4<f64>> {
    let a = v.as_array();
    if a.len() != N_LIMBS {
        return Err(parameter_error(
            what,
            format!("{what}: expected 4 values, got {}", a.len()),
        ));
    }
    Ok(Vector4::new(a[0], a[1], a[2], a[3]))
}

fn mass_model(params: &RobotParams, which: &str, key: &str) -> PyResult<MassModel> {
    match which {
        "lumped" => Ok(MassModel::lumped(params)),
        "rigid" => Ok(MassModel::rigid(params, Default::default())),
        other => Err(parameter_error(
            key,
            format!("{key} = {other:?}: expected \"lumped\" or \"rigid\""),
        )),
    }
}

/// A controller of the core with its saturation counters and the warm starts of the forward
/// geometry it runs when the caller gives no pose.
#[pyclass(module = "schoenflies._core")]
pub struct Controller {
    inner: CoreController,
    model: schoenflies::Model,
    saturation: [u64; N_LIMBS],
    last_pose: Option<Vector4<f64>>,
    last_pose_d: Option<Vector4<f64>>,
}

#[pymethods]
impl Controller {
    /// See `_core.pyi`.
    #[new]
    #[pyo3(signature = (model, law, kp, kd, *, lam=0.0, mass_model="lumped", friction="paper", payload=None, torque_limits=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: PyRef<'_, Model>,
        law: &str,
        kp: f64,
        kd: f64,
        lam: f64,
        mass_model: &str,
        friction: &str,
        payload: Option<f64>,
        torque_limits: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        let m = model.inner;
        let law = Law::from_name(law).ok_or_else(|| {
            parameter_error(
                "law",
                format!(
                    "law = {law:?}: expected \"computed_torque\", \"pd\", \"pd_gravity\" or \"pd_feedforward\""
                ),
            )
        })?;
        let mut params = m.params;
        if let Some(p) = payload {
            if !(p.is_finite() && p >= 0.0) {
                return Err(parameter_error(
                    "payload",
                    format!("controller payload = {p} kg must be finite and >= 0"),
                ));
            }
            params.mass.payload = p;
        }
        let mass = self::mass_model(&params, mass_model, "model")?;
        let fr = match friction {
            "paper" => Friction::paper(lam),
            "params" => Friction::from_params(&params.friction, lam),
            "none" => Friction::none(),
            other => {
                return Err(parameter_error(
                    "friction",
                    format!("friction = {other:?}: expected \"paper\", \"params\" or \"none\""),
                ))
            }
        };
        let lim = match torque_limits {
            None => params.limits.torque_max,
            Some(v) if v.len() == N_LIMBS => [v[0], v[1], v[2], v[3]],
            Some(v) => {
                return Err(parameter_error(
                    "torque_limits",
                    format!("torque_limits: expected 4 values [N m], got {}", v.len()),
                ))
            }
        };
        // `lam` is validated even when the law or the friction choice ignores it.
        CoreController::new(law, kp, kd, mass, Friction::paper(lam), lim).map_err(to_pyerr)?;
        let inner = CoreController::new(law, kp, kd, mass, fr, lim).map_err(to_pyerr)?;
        Ok(Controller {
            inner,
            model: m,
            saturation: [0; N_LIMBS],
            last_pose: None,
            last_pose_d: None,
        })
    }

    /// See `_core.pyi`.
    #[pyo3(signature = (theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, *, pose=None, pose_d=None))]
    #[allow(clippy::too_many_arguments)]
    fn torque<'py>(
        &mut self,
        py: Python<'py>,
        theta: PyReadonlyArray1<'py, f64>,
        theta_dot: PyReadonlyArray1<'py, f64>,
        theta_d: PyReadonlyArray1<'py, f64>,
        theta_dot_d: PyReadonlyArray1<'py, f64>,
        theta_ddot_d: PyReadonlyArray1<'py, f64>,
        pose: Option<PyReadonlyArray1<'py, f64>>,
        pose_d: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = &self.model;
        let mode = m.params.mode;
        let theta = vec4(&theta, "theta")?;
        let theta_d = vec4(&theta_d, "theta_d")?;
        let needs_pose = self.inner.law.needs_state_model();
        let pose = match pose {
            Some(p) => {
                let p = vec4(&p, "pose")?;
                m.check_consistent(&p, &theta).map_err(to_pyerr)?;
                p
            }
            None if needs_pose => {
                let guess = self.last_pose.unwrap_or(m.home);
                m.forward_kinematics(&theta, Some(&guess), mode)
                    .map_err(to_pyerr)?
            }
            None => m.home,
        };
        let pose_d = match pose_d {
            Some(p) => {
                let p = vec4(&p, "pose_d")?;
                m.check_consistent(&p, &theta_d).map_err(|e| {
                    let e = to_pyerr(e);
                    Python::attach(|py| {
                        let _ = e.value(py).setattr("key", "pose_d");
                    });
                    e
                })?;
                p
            }
            None if self.inner.law == Law::PdFeedforward => {
                let guess = self.last_pose_d.unwrap_or(m.home);
                m.forward_kinematics(&theta_d, Some(&guess), mode)
                    .map_err(to_pyerr)?
            }
            None => m.home,
        };
        let state = JointState {
            pose,
            theta,
            theta_dot: vec4(&theta_dot, "theta_dot")?,
        };
        let r = Reference {
            pose: pose_d,
            pose_dot: Vector4::zeros(),
            theta: theta_d,
            theta_dot: vec4(&theta_dot_d, "theta_dot_d")?,
            theta_ddot: vec4(&theta_ddot_d, "theta_ddot_d")?,
        };
        for (what, v) in [
            ("theta", &state.theta),
            ("theta_dot", &state.theta_dot),
            ("theta_d", &r.theta),
            ("theta_dot_d", &r.theta_dot),
            ("theta_ddot_d", &r.theta_ddot),
        ] {
            if let Some(c) = v.iter().position(|x| !x.is_finite()) {
                return Err(to_pyerr(schoenflies::Error::NonFinite {
                    what,
                    component: c,
                    value: v[c],
                    sample: Default::default(),
                }));
            }
        }
        let cmd = self.inner.command(m, &state, &r).map_err(to_pyerr)?;
        let tau = self.inner.saturate(&cmd, &mut self.saturation);
        if needs_pose {
            self.last_pose = Some(pose);
        }
        if self.inner.law == Law::PdFeedforward {
            self.last_pose_d = Some(pose_d);
        }
        Ok(Array1::from_iter(tau.iter().copied()).into_pyarray(py))
    }

    /// Per joint, the number of `torque` calls whose command was clipped.
    #[getter]
    fn saturation_counts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        Array1::from_iter(self.saturation.iter().copied()).into_pyarray(py)
    }

    /// Zero the saturation counters and forget the forward-geometry warm starts.
    fn reset(&mut self) {
        self.saturation = [0; N_LIMBS];
        self.last_pose = None;
        self.last_pose_d = None;
    }

    /// The law's name.
    #[getter]
    fn law(&self) -> &'static str {
        self.inner.law.name()
    }

    /// `k_p`.
    #[getter]
    fn kp(&self) -> f64 {
        self.inner.kp
    }

    /// `k_d`.
    #[getter]
    fn kd(&self) -> f64 {
        self.inner.kd
    }

    /// `lambda` of the friction compensation [N m].
    #[getter]
    fn lam(&self) -> f64 {
        self.inner.friction.lambda
    }

    /// Per-joint torque limits [N m].
    #[getter]
    fn torque_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.inner.torque_max.iter().copied()).into_pyarray(py)
    }
}

fn friction_spec(params: &RobotParams, spec: &Bound<'_, PyAny>) -> PyResult<Friction> {
    if let Ok(s) = spec.extract::<String>() {
        return match s.as_str() {
            "params" => Ok(Friction::from_params(&params.friction, 0.0)),
            "none" => Ok(Friction::none()),
            other => Err(parameter_error(
                "plant_friction",
                format!("plant_friction = {other:?}: expected \"params\", \"none\" or a dict"),
            )),
        };
    }
    let d = spec.cast::<PyDict>().map_err(|_| {
        parameter_error(
            "plant_friction",
            "plant_friction must be \"params\", \"none\" or a dict".into(),
        )
    })?;
    let mut f = Friction::from_params(&params.friction, 0.0);
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let bad = |what: &str| {
            parameter_error(
                "plant_friction",
                format!("plant_friction[{key:?}] must be {what}"),
            )
        };
        match key.as_str() {
            "viscous" | "coulomb" => {
                let a: Vec<f64> = v.extract().map_err(|_| bad("4 numbers"))?;
                if a.len() != N_LIMBS || a.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                    return Err(bad("4 finite numbers >= 0 (negative friction feeds energy in)"));
                }
                let arr = [a[0], a[1], a[2], a[3]];
                if key == "viscous" {
                    f.viscous = arr;
                } else {
                    f.coulomb = arr;
                }
            }
            "velocity_scale" => {
                let x: f64 = v.extract().map_err(|_| bad("a number > 0"))?;
                if !(x.is_finite() && x > 0.0) {
                    return Err(bad("a number > 0 [rad/s]"));
                }
                f.velocity_scale = x;
            }
            "lambda" => {
                let x: f64 = v.extract().map_err(|_| bad("a number"))?;
                if !(x.is_finite() && x >= 0.0) {
                    return Err(bad("a finite number >= 0 [N m]"));
                }
                f.lambda = x;
            }
            _ => {
                return Err(parameter_error(
                    "plant_friction",
                    format!(
                        "plant_friction: unknown key {key:?} (viscous, coulomb, velocity_scale, lambda)"
                    ),
                ))
            }
        }
    }
    Ok(f)
}

fn flat<'a>(a: &'a PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<&'a [f64]> {
    let shape = a.as_array().shape().to_vec();
    if shape[1] != N_LIMBS {
        return Err(parameter_error(
            what,
            format!("{what}: expected shape (N, 4), got {shape:?}"),
        ));
    }
    a.as_slice()
        .map_err(|_| parameter_error(what, format!("{what} must be C-contiguous")))
}

/// One closed-loop simulation (see `_core.pyi` and `schoenflies.simulate`).
#[pyfunction]
#[pyo3(signature = (
    model, controller, t0, dt_ref, pose, pose_dot, pose_ddot, *, period, steps, substeps=1,
    continuous=false, plant_model="rigid", plant_friction=None, plant_payload=None,
    encoder_counts=None, velocity_estimator="exact", velocity_cutoff=None, delay=false,
    torque_noise=0.0, seed=0, max_error=0.5, initial_offset=None
))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    controller: PyRef<'py, Controller>,
    t0: f64,
    dt_ref: f64,
    pose: PyReadonlyArray2<'py, f64>,
    pose_dot: PyReadonlyArray2<'py, f64>,
    pose_ddot: PyReadonlyArray2<'py, f64>,
    period: f64,
    steps: usize,
    substeps: usize,
    continuous: bool,
    plant_model: &str,
    plant_friction: Option<Bound<'py, PyAny>>,
    plant_payload: Option<f64>,
    encoder_counts: Option<u64>,
    velocity_estimator: &str,
    velocity_cutoff: Option<f64>,
    delay: bool,
    torque_noise: f64,
    seed: u64,
    max_error: f64,
    initial_offset: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = model.inner;
    let mut params = m.params;
    if let Some(p) = plant_payload {
        if !(p.is_finite() && p >= 0.0) {
            return Err(parameter_error(
                "plant_payload",
                format!("plant payload = {p} kg must be finite and >= 0"),
            ));
        }
        params.mass.payload = p;
    }
    let plant = Plant {
        mass: mass_model(&params, plant_model, "plant")?,
        friction: match &plant_friction {
            None => Friction::from_params(&params.friction, 0.0),
            Some(spec) => friction_spec(&params, spec)?,
        },
    };
    let velocity = match (velocity_estimator, velocity_cutoff) {
        ("exact", None) => VelocityEstimator::Exact,
        ("difference", None) => VelocityEstimator::Difference,
        ("filtered", Some(cutoff)) => VelocityEstimator::Filtered { cutoff },
        ("filtered", None) => {
            return Err(parameter_error(
                "velocity_cutoff",
                "velocity_estimator = \"filtered\" needs velocity_cutoff [Hz]".into(),
            ))
        }
        ("exact" | "difference", Some(_)) => {
            return Err(parameter_error(
                "velocity_cutoff",
                "velocity_cutoff only applies to velocity_estimator = \"filtered\"".into(),
            ))
        }
        (other, _) => {
            return Err(parameter_error(
                "velocity_estimator",
                format!(
                    "velocity_estimator = {other:?}: expected \"exact\", \"difference\" or \"filtered\""
                ),
            ))
        }
    };
    let mut cfg = SimConfig::new(period, steps);
    cfg.substeps = substeps;
    cfg.continuous = continuous;
    cfg.encoder_counts = encoder_counts;
    cfg.velocity = velocity;
    cfg.delay = delay;
    cfg.torque_noise = torque_noise;
    cfg.seed = seed;
    cfg.max_error = max_error;
    if let Some(o) = &initial_offset {
        cfg.initial_offset = vec4(o, "initial_offset")?;
    }
    let (p, pd, pdd) = (
        flat(&pose, "pose")?,
        flat(&pose_dot, "pose_dot")?,
        flat(&pose_ddot, "pose_ddot")?,
    );
    let ctrl = controller.inner;
    let n = steps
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
        })?;
    let cp = &controller.model.params;
    let mp = &m.params;
    if cp.limbs != mp.limbs || cp.geometry != mp.geometry || cp.mode != mp.mode {
        return Err(parameter_error(
            "controller",
            "the controller was built for another robot (geometry, limbs or working mode \
             differ): build it with this robot"
                .into(),
        ));
    }
    let result = py.detach(move || {
        let reference = CartesianReference::new(t0, dt_ref, p, pd, pdd)?;
        cfg.validate(&reference)?;
        let z = || Array2::<f64>::zeros((n, N_LIMBS));
        let mut t = Array1::<f64>::zeros(n);
        let mut b: [Array2<f64>; 9] = core::array::from_fn(|_| z());
        let summary = {
            let [theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, tau, pose, pose_dot, pose_d] =
                &mut b;
            let mut log = SimLog {
                t: t.as_slice_mut().expect("contiguous"),
                theta: theta.as_slice_mut().expect("contiguous"),
                theta_dot: theta_dot.as_slice_mut().expect("contiguous"),
                theta_d: theta_d.as_slice_mut().expect("contiguous"),
                theta_dot_d: theta_dot_d.as_slice_mut().expect("contiguous"),
                theta_ddot_d: theta_ddot_d.as_slice_mut().expect("contiguous"),
                tau: tau.as_slice_mut().expect("contiguous"),
                pose: pose.as_slice_mut().expect("contiguous"),
                pose_dot: pose_dot.as_slice_mut().expect("contiguous"),
                pose_d: pose_d.as_slice_mut().expect("contiguous"),
            };
            schoenflies::sim::simulate(&m, &plant, &ctrl, &reference, &cfg, &mut log)?
        };
        Ok::<_, schoenflies::Error>((t, b, summary))
    });
    let (t, b, summary) = result.map_err(to_pyerr)?;
    let out = PyDict::new(py);
    out.set_item("t", t.into_pyarray(py))?;
    let names = [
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
    for (name, a) in names.into_iter().zip(b) {
        out.set_item(name, a.into_pyarray(py))?;
    }
    out.set_item(
        "saturation",
        Array1::from_iter(summary.saturation.iter().copied()).into_pyarray(py),
    )?;
    out.set_item("rhs_evaluations", summary.rhs_evaluations)?;
    Ok(out)
}
