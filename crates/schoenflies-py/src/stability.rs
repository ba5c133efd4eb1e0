//! `schoenflies._core.stability`: the Floquet multipliers of the periodic closed loop
//! (`schoenflies::analysis::stability`) as one native call without the GIL. The run is built by
//! the same `RunArgs` as `_core.simulate`; the analysis runs on a worker thread (its cycle runs
//! on the rayon pool) while this thread checks for Ctrl-C and reports progress.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::Duration;

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};
use schoenflies::analysis::{stability as analyse, StabilityOptions};
use schoenflies::sim::{Actuator, CartesianReference, Sensor, StateLayout};

use crate::callback::add_note;
use crate::errors::{parameter_error, to_pyerr};
use crate::model::Model;
use crate::sim::{flat, law_error, AnyLaw, AnyPlant, RunArgs};

/// The stability certificate of one periodic run (see `_core.pyi` and `schoenflies.stability`).
#[pyfunction]
#[pyo3(signature = (model, controller, t0, dt_ref, pose, pose_dot, pose_ddot, *, progress=None, warmup_cycles=None, extrapolate=None, max_iterations=None, tolerance=None, step=None, reuse_tolerance=None, **options))]
#[allow(clippy::too_many_arguments)]
pub fn stability<'py>(
    py: Python<'py>,
    model: PyRef<'py, Model>,
    controller: Bound<'py, PyAny>,
    t0: f64,
    dt_ref: f64,
    pose: PyReadonlyArray2<'py, f64>,
    pose_dot: PyReadonlyArray2<'py, f64>,
    pose_ddot: PyReadonlyArray2<'py, f64>,
    progress: Option<Bound<'py, PyAny>>,
    warmup_cycles: Option<usize>,
    extrapolate: Option<usize>,
    max_iterations: Option<usize>,
    tolerance: Option<f64>,
    step: Option<f64>,
    reuse_tolerance: Option<f64>,
    options: Option<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = model.inner;
    let options = options.unwrap_or_else(|| PyDict::new(py));
    let args = RunArgs::from_dict(&options, &[])?;
    let (plant, law, cfg) = args.build(py, &m, &controller)?;
    let AnyPlant::Native(plant) = plant else {
        return Err(parameter_error(
            "plant",
            "the stability analysis runs the built-in plants (\"rigid\", \"lumped\"): a plant \
             written in Python has no state the analysis can set and read"
                .into(),
        ));
    };
    let AnyLaw::Native(law) = law else {
        return Err(parameter_error(
            "controller",
            "the stability analysis runs the built-in controllers: a controller written in \
             Python has no state the analysis can set and read"
                .into(),
        ));
    };
    let built = law
        .build()
        .map_err(|e| law_error(e, &law.name, &law.gains, &law.options))?;
    // The options not given: the core's defaults.
    let d = StabilityOptions::default();
    let opts = StabilityOptions {
        warmup_cycles: warmup_cycles.unwrap_or(d.warmup_cycles),
        extrapolate: extrapolate.unwrap_or(d.extrapolate),
        max_iterations: max_iterations.unwrap_or(d.max_iterations),
        tolerance: tolerance.unwrap_or(d.tolerance),
        step: step.unwrap_or(d.step),
        reuse_tolerance: reuse_tolerance.unwrap_or(d.reuse_tolerance),
    };
    // The state's size, for the progress bar's total (usually the warm-up, 3 cycles of the
    // Anderson step, n + 1 for the Jacobian and 2 Newton steps).
    let n = StateLayout::of(
        &built,
        &Sensor::new(cfg.sensor, cfg.period, cfg.seed),
        &Actuator::new(cfg.actuator, cfg.seed),
    )
    .len();
    let total = if opts.extrapolate == 0 && opts.reuse_tolerance == 0.0 {
        // Strict: a Jacobian at the warm-up's end, a few chord steps, one at the orbit.
        opts.warmup_cycles + 2 * n + 6
    } else {
        opts.warmup_cycles + opts.extrapolate.min(4) + n + 3
    };
    let (p, pd, pdd) = (
        flat(&pose, "pose")?,
        flat(&pose_dot, "pose_dot")?,
        flat(&pose_ddot, "pose_ddot")?,
    );
    let reference = CartesianReference::new(t0, dt_ref, &p, &pd, &pdd).map_err(to_pyerr)?;
    let (cancel, done) = (AtomicBool::new(false), AtomicUsize::new(0));
    let mut stop: Option<PyErr> = None;
    let wall = std::time::Instant::now();
    let outcome = std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        let (reference, plant, law, cancel, done, cfg, m) =
            (&reference, &*plant, &law, &cancel, &done, &cfg, &m);
        s.spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                analyse(m, plant, law, reference, cfg, &opts, cancel, done)
            }));
            let _ = tx.send(r);
        });
        let rx = Mutex::new(rx);
        let mut reported = 0usize;
        loop {
            let wait = || {
                rx.lock()
                    .expect("not poisoned")
                    .recv_timeout(Duration::from_millis(50))
            };
            match py.detach(wait) {
                Ok(r) => break r,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if stop.is_some() {
                        continue;
                    }
                    if let Err(e) = py.check_signals() {
                        cancel.store(true, Ordering::Relaxed);
                        stop = Some(e);
                        continue;
                    }
                    let k = done.load(Ordering::Relaxed);
                    if let (Some(cb), true) = (&progress, k != reported) {
                        reported = k;
                        if let Err(e) = cb.call1((k, total.max(k))) {
                            cancel.store(true, Ordering::Relaxed);
                            stop = Some(e);
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    unreachable!("the analysis thread sends before it ends")
                }
            }
        }
    });
    if let Some(e) = stop {
        add_note(py, &e, "stability analysis interrupted".into());
        return Err(e);
    }
    let s = outcome
        .map_err(|_| PyRuntimeError::new_err("stability: the analysis thread panicked"))?
        .map_err(to_pyerr)?;
    let wall = wall.elapsed().as_secs_f64();
    let n = s.names.len();
    let d = PyDict::new(py);
    let re: Vec<f64> = s.multipliers.iter().map(|c| c.re).collect();
    let im: Vec<f64> = s.multipliers.iter().map(|c| c.im).collect();
    d.set_item("multipliers_re", Array1::from_vec(re).into_pyarray(py))?;
    d.set_item("multipliers_im", Array1::from_vec(im).into_pyarray(py))?;
    d.set_item("spectral_radius", s.spectral_radius)?;
    d.set_item(
        "orbit",
        Array1::from_vec(s.orbit.x.clone()).into_pyarray(py),
    )?;
    d.set_item("clipped", s.orbit.clipped.to_vec())?;
    let names: Vec<&str> = s.names.iter().map(|x| x.name.as_str()).collect();
    let units: Vec<&str> = s.names.iter().map(|x| x.unit).collect();
    d.set_item("names", names)?;
    d.set_item("units", units)?;
    d.set_item(
        "scales",
        Array1::from_vec(s.scales.clone()).into_pyarray(py),
    )?;
    let jac = Array2::from_shape_fn((n, n), |(i, j)| s.jacobian[(i, j)]);
    d.set_item("jacobian", jac.into_pyarray(py))?;
    d.set_item("residual", s.residual)?;
    d.set_item("iterations", s.iterations)?;
    d.set_item("cycle_runs", s.cycle_runs)?;
    d.set_item("jacobian_at_orbit", s.jacobian_at_orbit)?;
    d.set_item("clip_mismatch", s.clip_mismatch)?;
    d.set_item("noise_off", s.noise_off.clone())?;
    d.set_item(
        "saturation",
        Array1::from_iter(s.saturation.iter().copied()).into_pyarray(py),
    )?;
    d.set_item("steps", s.steps)?;
    d.set_item("period", s.period)?;
    d.set_item("wall_time_s", wall)?;
    Ok(d)
}
