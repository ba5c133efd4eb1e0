//! Many closed-loop runs in one call, spread over threads (rayon): gains x payloads x robots x
//! rates. Each run is exactly [`simulate_with`] on the built-in plant and a registry law, so its
//! log is bit for bit that of a single run with the same inputs.
//!
//! Work done once instead of per run: the joint reference at the samples (inverse geometry,
//! Jacobians and bias of the reference pose) is computed once per group of runs sharing a
//! reference, a period and a geometry ([`JointTable`]), in parallel; the log buffers of a run
//! whose log is not kept are one scratch set per thread, reused. Nothing allocates per step.
//!
//! Errors: a run that fails (diverges, an unreachable reference, a bad option) gives
//! [`BatchRun::Failed`] with the core's error; the other runs are not affected. With
//! [`BatchOptions::stop_on_error`] the runs after the first failed one (by index) are skipped
//! ([`BatchRun::Skipped`]) as soon as it fails, while those before it always finish - so the
//! lowest failing index is the same whatever the thread count or the timing.

use core::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::control::{self, check_same_geometry, ControlLaw, ControllerModel, Reference};
use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::params::N_LIMBS;

use super::metrics::{cycle_window, saturation_in, LogView, Metrics};
use super::{
    simulate_with, CartesianReference, Plant, SimConfig, SimLog, SimSummary, TaskSpacePlant,
};

/// The joint reference at the samples `t_k = t0 + k T` of one reference, for one geometry and
/// working mode: `Model::joint_reference` of the interpolated pose, exactly as the loop would
/// compute it. The table stops before the first sample whose reference fails (the loop then
/// computes that sample itself and reports its error as without a table).
#[derive(Clone, Debug)]
pub(crate) struct JointTable {
    model: Model,
    t0: f64,
    period: f64,
    key: (usize, usize),
    samples: Vec<Reference>,
}

impl JointTable {
    /// The table of `samples` samples at period `period` (in parallel on the current rayon
    /// pool).
    pub(crate) fn new(
        model: &Model,
        reference: &CartesianReference<'_>,
        period: f64,
        samples: usize,
    ) -> JointTable {
        let t0 = reference.t0();
        let all: Vec<Result<Reference>> = (0..samples)
            .into_par_iter()
            .map(|k| reference.at(model, t0 + k as f64 * period))
            .collect();
        let good = all.iter().position(|r| r.is_err()).unwrap_or(all.len());
        let samples = all.into_iter().take(good).map(|r| r.unwrap()).collect();
        JointTable {
            model: *model,
            t0,
            period,
            key: reference.key(),
            samples,
        }
    }

    /// Samples tabulated (those before the first failing one).
    #[allow(dead_code)]
    pub(crate) fn len(&self) -> usize {
        self.samples.len()
    }

    /// True if not even the first sample could be tabulated.
    #[allow(dead_code)]
    pub(crate) fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The samples, if the table belongs to this model's geometry, this reference and period.
    pub(crate) fn check(
        &self,
        model: &Model,
        reference: &CartesianReference<'_>,
        period: f64,
    ) -> Result<&[Reference]> {
        let same = check_same_geometry(model, &self.model).is_ok()
            && self.t0 == reference.t0()
            && self.period == period
            && self.key == reference.key();
        if !same {
            return Err(super::param(
                "joints",
                period,
                "the joint table belongs to another geometry, reference or period",
            ));
        }
        Ok(&self.samples)
    }
}

/// A law of the registry ([`control::build`]) with its gains and model.
#[derive(Clone, Debug)]
pub struct LawSpec {
    /// Registered name (e.g. `computed_torque`).
    pub name: String,
    /// Named gains.
    pub gains: Vec<(String, f64)>,
    /// The controller's model (geometry equal to the plant's).
    pub model: ControllerModel,
    /// The law's options beyond its gains (`control::LawSpec::options`).
    pub options: control::LawOptions,
}

impl LawSpec {
    /// A fresh law (a run starts from the law as built).
    pub fn build(&self) -> Result<Box<dyn ControlLaw + Send>> {
        let g: Vec<(&str, f64)> = self.gains.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        control::build_with(&self.name, &g, &self.model, &self.options)
    }
}

/// One run of a batch.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The plant as built (reset by the run); its model is the run's kinematics.
    pub plant: TaskSpacePlant,
    /// The controller.
    pub law: LawSpec,
    /// Index into the batch's references.
    pub reference: usize,
    /// Options of the run.
    pub config: SimConfig,
    /// The metrics over cycle `k` of cycles of `span` [s] (see
    /// [`super::metrics::cycle_window`]); `None`: over the whole run.
    pub metrics_cycle: Option<(usize, f64)>,
}

/// Options of [`simulate_batch`].
#[derive(Clone, Copy, Debug, Default)]
pub struct BatchOptions {
    /// Worker threads; 0: one per core.
    pub threads: usize,
    /// Return each run's full log (else only the summary and metrics).
    pub keep_logs: bool,
    /// Skip the runs after the first failed one (by index) instead of running them all.
    pub stop_on_error: bool,
}

/// A run's log, owned: `t` (`n`) and row-major `(n, 4)` buffers in the order of [`SimLog`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OwnedLog {
    /// Time [s].
    pub t: Vec<f64>,
    /// `theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, tau, pose, pose_dot, pose_d`.
    pub rows: [Vec<f64>; 9],
    /// The law's state per sample, row-major `(n, law_width)` (empty: not logged).
    pub law_state: Vec<f64>,
    /// Values of the law's state per sample.
    pub law_width: usize,
}

impl OwnedLog {
    /// Grow (never shrink) the buffers to hold `n` samples.
    pub fn sized(&mut self, n: usize) {
        self.t.resize(n, 0.0);
        for b in &mut self.rows {
            b.resize(N_LIMBS * n, 0.0);
        }
        self.law_state.resize(self.law_width * n, 0.0);
    }

    /// The first `n` samples as the loop's log buffers.
    pub fn log(&mut self, n: usize) -> SimLog<'_> {
        let [theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, tau, pose, pose_dot, pose_d] =
            &mut self.rows;
        SimLog {
            t: &mut self.t[..n],
            theta: &mut theta[..N_LIMBS * n],
            theta_dot: &mut theta_dot[..N_LIMBS * n],
            theta_d: &mut theta_d[..N_LIMBS * n],
            theta_dot_d: &mut theta_dot_d[..N_LIMBS * n],
            theta_ddot_d: &mut theta_ddot_d[..N_LIMBS * n],
            tau: &mut tau[..N_LIMBS * n],
            pose: &mut pose[..N_LIMBS * n],
            pose_dot: &mut pose_dot[..N_LIMBS * n],
            pose_d: &mut pose_d[..N_LIMBS * n],
            law_state: &mut self.law_state[..self.law_width * n],
        }
    }

    /// The first `n` samples as the metrics' view.
    pub fn view(&self, n: usize) -> LogView<'_> {
        let r = &self.rows;
        let q = N_LIMBS * n;
        LogView {
            t: &self.t[..n],
            theta: &r[0][..q],
            theta_dot: &r[1][..q],
            theta_d: &r[2][..q],
            theta_dot_d: &r[3][..q],
            tau: &r[5][..q],
            pose: &r[6][..q],
            pose_d: &r[8][..q],
        }
    }
}

/// What a finished run of a batch gives.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// As [`super::simulate`] returns.
    pub summary: SimSummary,
    /// Over the window of [`RunSpec::metrics_cycle`].
    pub metrics: Metrics,
    /// Per joint, the samples of that window whose applied torque sits at its limit (the
    /// summary's count for the whole run).
    pub saturation: [u64; N_LIMBS],
    /// The log, with [`BatchOptions::keep_logs`].
    pub log: Option<OwnedLog>,
    /// Wall time of the run on its thread [s].
    pub wall_time: f64,
}

/// The outcome of one run of a batch.
#[derive(Clone, Debug)]
pub enum BatchRun {
    /// It ran to the end.
    Done(Box<RunOutput>),
    /// It failed with this error (e.g. `Error::Diverged`).
    Failed(Error),
    /// It was not run (or was stopped): a lower-index run failed under
    /// [`BatchOptions::stop_on_error`], or the caller cancelled the batch.
    Skipped,
}

/// Runs grouped by (reference, period, geometry): one joint table each.
struct Group {
    runs: Vec<usize>,
    samples: usize,
}

fn groups(runs: &[RunSpec]) -> Vec<Group> {
    let mut out: Vec<Group> = Vec::new();
    let mut last = 0usize;
    for (i, r) in runs.iter().enumerate() {
        let same = |g: &Group| {
            let o = &runs[g.runs[0]];
            o.reference == r.reference
                && o.config.period == r.config.period
                && check_same_geometry(r.plant.model(), o.plant.model()).is_ok()
        };
        let n = r.config.steps.saturating_add(1);
        let found = if out.get(last).is_some_and(same) {
            Some(last)
        } else {
            out.iter().position(same)
        };
        match found {
            Some(g) => {
                out[g].runs.push(i);
                out[g].samples = out[g].samples.max(n);
                last = g;
            }
            None => {
                out.push(Group {
                    runs: vec![i],
                    samples: n,
                });
                last = out.len() - 1;
            }
        }
    }
    out
}

/// Most samples one run of [`simulate_batch`] may log (`steps + 1`; each sample takes 296
/// bytes: `t` and nine rows of 4).
pub const MAX_LOG_SAMPLES: usize = 10_000_000;

/// Run every run of `runs` (their references in `references`) on `options.threads` threads.
///
/// Returns one [`BatchRun`] per run, in order. `cancel` (e.g. set on Ctrl-C) stops the runs
/// under way at their next monitor check (every `config.monitor_every` periods) and skips the
/// rest. Fails as a whole only if the thread pool cannot be built, a run names a reference
/// that does not exist (`Error::Parameter`, key `reference`) or would log more than
/// [`MAX_LOG_SAMPLES`] samples (key `steps`, checked before anything is allocated).
pub fn simulate_batch(
    references: &[CartesianReference<'_>],
    runs: &[RunSpec],
    options: &BatchOptions,
    cancel: &AtomicBool,
) -> Result<Vec<BatchRun>> {
    // Every run's log is allocated (joint table, buffers) before its options are checked by
    // the loop: bound its size first.
    if let Some(r) = runs.iter().find(|r| r.config.steps >= MAX_LOG_SAMPLES) {
        return Err(super::param(
            "steps",
            r.config.steps as f64,
            "a run would log more than 10000000 samples (296 bytes each, 3 GB): lower the \
             control rate or the duration",
        ));
    }
    if let Some(r) = runs.iter().find(|r| r.reference >= references.len()) {
        return Err(super::param(
            "reference",
            r.reference as f64,
            "a run names a reference the batch does not have",
        ));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()
        .map_err(|_| {
            super::param(
                "threads",
                options.threads as f64,
                "the worker threads could not be started",
            )
        })?;
    let first_failed = AtomicUsize::new(usize::MAX);
    let groups = groups(runs);
    let mut out: Vec<(usize, BatchRun)> = pool.install(|| {
        groups
            .par_iter()
            .flat_map(|g| {
                let r0 = &runs[g.runs[0]];
                let table = (g.runs.len() > 1).then(|| {
                    JointTable::new(
                        r0.plant.model(),
                        &references[r0.reference],
                        r0.config.period,
                        g.samples,
                    )
                });
                g.runs
                    .par_iter()
                    .map_init(OwnedLog::default, |scratch, &i| {
                        let out = run_one(
                            i,
                            &runs[i],
                            &references[runs[i].reference],
                            table.as_ref(),
                            options,
                            cancel,
                            &first_failed,
                            scratch,
                        );
                        (i, out)
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    });
    out.sort_unstable_by_key(|(i, _)| *i);
    Ok(out.into_iter().map(|(_, r)| r).collect())
}

#[allow(clippy::too_many_arguments)]
fn run_one(
    index: usize,
    run: &RunSpec,
    reference: &CartesianReference<'_>,
    table: Option<&JointTable>,
    options: &BatchOptions,
    cancel: &AtomicBool,
    first_failed: &AtomicUsize,
    scratch: &mut OwnedLog,
) -> BatchRun {
    let stopped = || {
        cancel.load(Ordering::Relaxed)
            || (options.stop_on_error && first_failed.load(Ordering::Relaxed) < index)
    };
    if stopped() {
        return BatchRun::Skipped;
    }
    let fail = |e: Error| {
        first_failed.fetch_min(index, Ordering::Relaxed);
        BatchRun::Failed(e)
    };
    let start = std::time::Instant::now();
    let mut law = match run.law.build() {
        Ok(l) => l,
        Err(e) => return fail(e),
    };
    let mut plant = run.plant.clone();
    let model = *plant.model();
    let n = run.config.steps.saturating_add(1);
    let mut own = OwnedLog {
        law_width: law.state_len(),
        ..OwnedLog::default()
    };
    let buf = if options.keep_logs { &mut own } else { scratch };
    buf.sized(n);
    let mut aborted = false;
    let mut monitor = |_k: usize, _t: f64| -> Result<()> {
        if stopped() {
            aborted = true;
            return Err(super::param("cancel", f64::NAN, "the batch was stopped"));
        }
        Ok(())
    };
    let res = {
        let mut log = buf.log(n);
        let law: &mut dyn ControlLaw = &mut *law;
        let plant: &mut dyn Plant = &mut plant;
        simulate_with(
            &model,
            plant,
            law,
            reference,
            table,
            &run.config,
            &mut log,
            &mut monitor,
        )
    };
    let summary = match res {
        Ok(s) => s,
        Err(_) if aborted => return BatchRun::Skipped,
        Err(e) => return fail(e),
    };
    let view = buf.view(n);
    let window = match run.metrics_cycle {
        None => 0..n,
        Some((k, span)) => match cycle_window(view.t, k, span) {
            Some(w) => w,
            None => {
                return fail(super::param(
                    "metrics_cycle",
                    k as f64,
                    "the run has no sample in that cycle",
                ))
            }
        },
    };
    let metrics = match Metrics::of(&view, window.clone()) {
        Ok(m) => m,
        Err(e) => return fail(e),
    };
    let saturation = if run.metrics_cycle.is_none() {
        summary.saturation
    } else {
        saturation_in(view.tau, window, &run.config.actuator.torque_max)
    };
    BatchRun::Done(Box::new(RunOutput {
        summary,
        metrics,
        saturation,
        log: options.keep_logs.then_some(own),
        wall_time: start.elapsed().as_secs_f64(),
    }))
}
