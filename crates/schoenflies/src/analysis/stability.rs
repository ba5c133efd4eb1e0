//! The stability certificate of the periodic closed loop: its Floquet multipliers.
//!
//! With `x` the whole loop state at the start of a cycle ([`LoopState`]: the plant's pose and
//! pose rate, the law's state such as the PID integral, the sensor's previous angles, velocity
//! filter and delay line, the actuator's delay line) and `F` the one-cycle map of the loop
//! tracking a periodic reference of period `D` ([`crate::sim::simulate_cycle`] over one cycle: the one loop
//! of [`crate::sim`]), the periodic orbit is `x* = F(x*)` and the **Floquet multipliers** are
//! the eigenvalues `mu` of `dF/dx` at `x*`. The loop is (locally, exponentially) stable when
//! every `|mu| < 1`; a small perturbation of the orbit shrinks by the spectral radius
//! `rho = max |mu|` per cycle. For a perfect model and continuous-time control the multipliers
//! are `exp(p D)` over the closed-loop poles `p` (DESIGN §1c; `docs/stability.md`).
//!
//! Method:
//! 1. `warmup_cycles` cycles of the loop from the reference (as [`crate::sim::simulate`]
//!    starts), then up to `extrapolate` cycles of the fixed-point iteration `x <- F(x)`
//!    accelerated by Anderson's method of depth 2 (Walker and Ni, SIAM J. Numer. Anal. 49,
//!    2011), which is exact for a deviation in one real mode or one complex pair: the slow
//!    modes that leave the warm-up's end far from the orbit (tens of natural units for the
//!    paper's gains). It stops once the residual is below `reuse_tolerance / 10` (the orbit
//!    is then about `residual / (1 - rho)` away), after `extrapolate` more runs, or when two
//!    runs in a row do not improve on the best point.
//! 2. Newton shooting from the best point found, `x <- x - (J - I)^-1 (F(x) - x)`: it finds
//!    unstable orbits too (plain iteration cannot). The Jacobian is kept while the residual
//!    shrinks tenfold per step (a chord method: one cycle run per step), else evaluated
//!    afresh.
//! 3. `J = dF/dx` by forward differences, one cycle run per state component (plus one at `x`
//!    unless known), on the rayon pool, in natural units `s_i` of the components (1 mm,
//!    1 mrad, 10 mm/s, 10 mrad/s, 1e-4 rad s, 0.1 N m): `J_nat = S^-1 J S`, the same
//!    eigenvalues. The step is `step * s_j`. Angle differences are wrapped. The joint
//!    reference at the samples is tabulated once for all runs (bit for bit what each would
//!    compute).
//! 4. The Jacobian in hand is kept for the multipliers when the orbit lies within
//!    `reuse_tolerance` (default 0.1 natural units) of where it was evaluated and the orbit's
//!    cycle has no clipped sample (a saturating loop's map is only piecewise smooth); else it
//!    is evaluated once more at the orbit. Measured on eight smooth loops
//!    (`docs/stability.md`), the kept Jacobian's spectral radius is within 4e-7 of the one at
//!    the orbit, its multipliers within 3e-5, below the differences' own error (a step of
//!    1e-5 instead of 1e-4 moves the spectral radius by up to 5e-5).
//! 5. The multipliers: the eigenvalues of `J_nat` (nalgebra's real Schur form), sorted by
//!    modulus, largest first.
//!
//! Noise is off: angle and torque noise are set to zero and the encoder quantisation is
//! removed (a quantiser is a staircase: its derivative is zero almost everywhere and the
//! differences would measure its steps); [`Stability::noise_off`] lists what was turned off.
//! Delays and the velocity estimator stay, as state. An orbit on which the actuator saturates
//! has a non-smooth map: [`Stability::saturation`] counts the clipped samples of its cycle.

use core::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use nalgebra::{Complex, DMatrix, DVector};
use rayon::prelude::*;

use crate::config::wrap_angle;
use crate::error::{Error, Result};
use crate::kinematics::Model;
use crate::params::N_LIMBS;
use crate::sim::{
    simulate_cycle_with, Actuator, CartesianReference, JointTable, LawSpec, LoopState, Plant,
    Sensor, SimConfig, SimSummary, Start, StateName,
};

/// Most samples of the joint reference the analysis tabulates once for all its runs (160
/// bytes each: 42 MB); a longer cycle computes the reference in every run, as `simulate` does.
const MAX_TABLE: usize = 1 << 18;

/// Most values of the loop state the analysis takes (see [`stability`]): the Jacobian is
/// `n x n`, costs `n + 1` cycle runs and its eigenvalues `O(n^3)` operations; 512 values
/// (a 2 MB Jacobian, about 60 sensor or 125 computation delay periods) bound the memory and the
/// time before anything of that size is allocated.
pub const MAX_STATE: usize = 512;

/// Options of [`stability`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityOptions {
    /// Cycles run from the reference before the shooting starts (>= 1).
    pub warmup_cycles: usize,
    /// Most cycle runs of Anderson-accelerated iteration after the warm-up (see the module
    /// docs): they put the point where the Jacobian is evaluated near the orbit (0: none).
    pub extrapolate: usize,
    /// Most shooting steps (>= 1).
    pub max_iterations: usize,
    /// Convergence: `max_i |F(x) - x|_i / s_i` below this (natural units, > 0).
    pub tolerance: f64,
    /// Forward-difference step in natural units (> 0).
    pub step: f64,
    /// Keep the Jacobian in hand for the multipliers when the orbit lies within this distance
    /// (natural units, max norm) of where it was evaluated (>= 0; 0: always at the orbit).
    /// The default, 0.1, moves the multipliers by less than the differences' own error (see
    /// the module docs).
    pub reuse_tolerance: f64,
}

impl Default for StabilityOptions {
    fn default() -> Self {
        StabilityOptions {
            warmup_cycles: 1,
            extrapolate: 8,
            max_iterations: 20,
            tolerance: 1e-8,
            step: 1e-4,
            reuse_tolerance: 0.1,
        }
    }
}

/// The certificate: multipliers, the orbit, and how they were found.
#[derive(Clone, Debug)]
pub struct Stability {
    /// The Floquet multipliers, sorted by modulus, largest first.
    pub multipliers: Vec<Complex<f64>>,
    /// `max |mu|`.
    pub spectral_radius: f64,
    /// The periodic orbit's state at the start of a cycle.
    pub orbit: LoopState,
    /// Name, unit and kind of every state value.
    pub names: Vec<StateName>,
    /// The natural unit `s_i` of every state value (SI).
    pub scales: Vec<f64>,
    /// `dF/dx` in natural units (`J_ij s_j / s_i`), row-major, `n x n`.
    pub jacobian: DMatrix<f64>,
    /// `max_i |F(x*) - x*|_i / s_i` at the orbit found (natural units).
    pub residual: f64,
    /// Newton steps taken.
    pub iterations: usize,
    /// One-cycle runs done in all.
    pub cycle_runs: usize,
    /// The Jacobian was evaluated at the orbit itself (false: at a point within
    /// `reuse_tolerance` of it).
    pub jacobian_at_orbit: bool,
    /// The options of the run that were turned off (noise, quantisation), by key.
    pub noise_off: Vec<&'static str>,
    /// Per joint: the clipped samples in the orbit's cycle.
    pub saturation: [u64; N_LIMBS],
    /// The actuator's clip flags at the cycle's end differ from those at its start (the
    /// orbit is periodic in its continuous values but not in this discrete part: the map is
    /// not smooth there and the certificate does not hold).
    pub clip_mismatch: bool,
    /// Periods per cycle.
    pub steps: usize,
    /// The control (or, in continuous time, the integration) period [s].
    pub period: f64,
}

/// The natural unit of a state value of SI unit `unit` (the size of a small perturbation).
pub fn natural_scale(unit: &str) -> f64 {
    match unit {
        "m" | "rad" => 1e-3,
        "m/s" | "rad/s" => 1e-2,
        "rad s" => 1e-4,
        "N m" => 0.1,
        _ => 1.0,
    }
}

/// The part of `config` the certificate runs: noise and quantisation off (and the keys of
/// what was on).
fn noise_free(config: &SimConfig) -> (SimConfig, Vec<&'static str>) {
    let mut c = *config;
    let mut off = Vec::new();
    if c.sensor.angle_noise > 0.0 {
        c.sensor.angle_noise = 0.0;
        off.push("angle_noise");
    }
    if c.sensor.encoder_counts.is_some() {
        c.sensor.encoder_counts = None;
        off.push("encoder_counts");
    }
    if c.actuator.torque_noise > 0.0 {
        c.actuator.torque_noise = 0.0;
        off.push("torque_noise");
    }
    (c, off)
}

/// Refuse a reference that is not one closed cycle of `config.steps` periods.
fn check_cycle(reference: &CartesianReference<'_>, config: &SimConfig) -> Result<()> {
    let end = reference.t0() + config.steps as f64 * config.period;
    if (end - reference.t_end()).abs() > 1e-9 * config.period.max(1.0) {
        return Err(Error::Parameter {
            key: "steps",
            limb: None,
            value: config.steps as f64,
            reason: "the stability analysis maps one cycle: steps * period must be the whole \
                     reference (one period of the trajectory, a whole number of control periods)",
        });
    }
    let [p0, v0, _] = reference.sample(reference.t0());
    let [p1, v1, _] = reference.sample(reference.t_end());
    let gap = (p1 - p0).amax().max((v1 - v0).amax());
    if !(gap <= 1e-9) {
        return Err(Error::Parameter {
            key: "trajectory",
            limb: None,
            value: gap,
            reason:
                "the trajectory is not closed (its end pose or velocity differs from its start \
                     by more than 1e-9 m, rad, m/s, rad/s): a periodic orbit needs a cycle that \
                     repeats",
        });
    }
    Ok(())
}

/// The Floquet multipliers of the loop of `plant` (cloned per run), the law `law` (built per
/// run) and `config` tracking the periodic `reference`: one cycle of `config.steps` periods,
/// closed (end pose and velocity those of the start). See the module docs.
///
/// `cancel` stops the runs (checked every `config.monitor_every` periods; the error is
/// `Error::Invalid` with key `interrupt`); `progress` counts the cycle runs done.
///
/// Errors: `Error::Parameter` key `trajectory` (not closed), `steps` (not one whole cycle),
/// the options' keys ([`SimConfig::validate`]), `stability` (bad options), `sensor_delay` or
/// `delay` (a state of more than [`MAX_STATE`] values, before any run); the law's build
/// errors; [`Error::NoPeriodicOrbit`] when a cycle run diverges or the shooting does not
/// converge (with the residuals' growth, or the joint error and time of the divergence).
#[allow(clippy::too_many_arguments)]
pub fn stability<P>(
    model: &Model,
    plant: &P,
    law: &LawSpec,
    reference: &CartesianReference<'_>,
    config: &SimConfig,
    options: &StabilityOptions,
    cancel: &AtomicBool,
    progress: &AtomicUsize,
) -> Result<Stability>
where
    P: Plant + Clone + Send + Sync,
{
    let o = options;
    let bad = |key, value: f64, reason| Error::Parameter {
        key,
        limb: None,
        value,
        reason,
    };
    if o.warmup_cycles == 0 || o.max_iterations == 0 {
        return Err(bad(
            "stability",
            0.0,
            "warmup_cycles and max_iterations must be >= 1",
        ));
    }
    if o.extrapolate > 1000 {
        return Err(bad(
            "stability",
            o.extrapolate as f64,
            "extrapolate (cycle runs of the accelerated iteration) must be <= 1000",
        ));
    }
    if !(o.tolerance > 0.0
        && o.tolerance.is_finite()
        && o.step > 0.0
        && o.step.is_finite()
        && o.reuse_tolerance >= 0.0)
    {
        return Err(bad(
            "stability",
            f64::NAN,
            "tolerance and step must be finite and > 0, reuse_tolerance >= 0",
        ));
    }
    let (cfg, noise_off) = noise_free(config);
    cfg.validate(reference)?;
    check_cycle(reference, &cfg)?;

    // The layout and names of the loop's state.
    let probe = law.build()?;
    let sensor_len = Sensor::new(cfg.sensor, cfg.period, cfg.seed).state_len();
    let actuator_len = Actuator::new(cfg.actuator, cfg.seed).state_len();
    let total = 8 + probe.state_len() + sensor_len + actuator_len;
    if total > MAX_STATE {
        // Name the delay that contributes most (each sensor delay period 8 values, each
        // computation delay period 4).
        let (key, value) = if sensor_len >= actuator_len {
            ("sensor_delay", cfg.sensor.delay as f64)
        } else {
            ("delay", cfg.actuator.delay as f64)
        };
        return Err(Error::Parameter {
            key,
            limb: None,
            value,
            reason: "the loop state would exceed the stability analysis's 512 values \
                     (MAX_STATE: an n x n Jacobian from n + 1 cycle runs and an O(n^3) \
                     eigenvalue solve); each sensor delay period adds 8 values, each \
                     computation delay period 4",
        });
    }
    let names = LoopState::names(
        &probe,
        &Sensor::new(cfg.sensor, cfg.period, cfg.seed),
        &Actuator::new(cfg.actuator, cfg.seed),
    );
    drop(probe);
    let n = names.len();
    let scales: Vec<f64> = names.iter().map(|s| natural_scale(s.unit)).collect();

    // The joint reference at the samples, once for all runs (bit for bit what each run would
    // compute itself).
    let table = (cfg.steps < MAX_TABLE)
        .then(|| JointTable::new(model, reference, cfg.period, cfg.steps + 1));
    let runs = AtomicUsize::new(0);
    // The Newton steps done so far (for the error of a run that diverges).
    let steps_done = AtomicUsize::new(0);
    let run = |start: Start<'_>| -> Result<(LoopState, SimSummary)> {
        let mut p = plant.clone();
        let mut l = law.build()?;
        let mut monitor = |_: usize, _: f64| -> Result<()> {
            if cancel.load(Ordering::Relaxed) {
                Err(Error::Invalid {
                    key: "interrupt",
                    limb: None,
                    reason: "the stability analysis was cancelled",
                })
            } else {
                Ok(())
            }
        };
        let out = simulate_cycle_with(
            model,
            &mut p,
            &mut l,
            reference,
            table.as_ref(),
            &cfg,
            start,
            &mut monitor,
        );
        runs.fetch_add(1, Ordering::Relaxed);
        progress.fetch_add(1, Ordering::Relaxed);
        out.map_err(|e| match e {
            Error::Diverged {
                time,
                value,
                reason,
                ..
            } => Error::NoPeriodicOrbit {
                cycles: runs.load(Ordering::Relaxed),
                iterations: steps_done.load(Ordering::Relaxed),
                residual: f64::NAN,
                growth: f64::INFINITY,
                time: time - reference.t0(),
                value,
                reason,
            },
            other => other,
        })
    };
    // F(x) - x in natural units, angle differences wrapped.
    let diff = |a: &LoopState, b: &LoopState| -> DVector<f64> {
        DVector::from_fn(n, |i, _| {
            let d = a.x[i] - b.x[i];
            let d = if names[i].angle { wrap_angle(d) } else { d };
            d / scales[i]
        })
    };
    let h = o.step;
    // F(x) and the Jacobian at x in natural units (F(x) given or run as column 0).
    let jacobian = |x: &LoopState,
                    fx: Option<&(LoopState, SimSummary)>|
     -> Result<((LoopState, SimSummary), DMatrix<f64>)> {
        let cols: Vec<Result<(LoopState, SimSummary)>> = (0..=n)
            .into_par_iter()
            .map(|j| {
                if j == 0 {
                    return match fx {
                        Some(f) => Ok(f.clone()),
                        None => run(Start::State(x)),
                    };
                }
                let mut xp = x.clone();
                xp.x[j - 1] += h * scales[j - 1];
                run(Start::State(&xp))
            })
            .collect();
        let mut cols = cols.into_iter().collect::<Result<Vec<_>>>()?;
        let f0 = cols.remove(0);
        let mut jac = DMatrix::zeros(n, n);
        for (j, fj) in cols.iter().enumerate() {
            jac.set_column(j, &(diff(&fj.0, &f0.0) / h));
        }
        Ok((f0, jac))
    };
    let fail = |iterations: usize, residual: f64, growth: f64, reason| Error::NoPeriodicOrbit {
        cycles: runs.load(Ordering::Relaxed),
        iterations,
        residual,
        growth,
        time: f64::NAN,
        value: f64::NAN,
        reason,
    };

    // 1. Warm-up from the reference.
    let mut x = run(Start::Reference)?.0;
    for _ in 1..o.warmup_cycles {
        x = run(Start::State(&x))?.0;
    }
    // 1b. Anderson acceleration of the fixed-point iteration x <- F(x) (depth 2; Walker and
    // Ni, SIAM J. Numer. Anal. 49, 2011): with g_k = F(x_k) - x_k in natural units, the next
    // point is x_k + g_k - (dX + dG) gamma, gamma the least-squares solution of
    // dG gamma = g_k over the last two differences dX, dG of the points and residuals. It is
    // exact for a deviation from the orbit in one real mode or one complex pair, the slow
    // modes of a loop that settles in tens of cycles, which leave the warm-up's end far from
    // the orbit. It stops when the residual is below reuse_tolerance / 10 (the orbit is then
    // about residual / (1 - rho) away; the distance actually moved decides the Jacobian's
    // reuse below), after `extrapolate` more runs, or when two runs in a row do not improve
    // on the best point; the shooting starts at the best point found, whose F is known.
    let mut fx_known: Option<(LoopState, SimSummary)> = None;
    if o.extrapolate > 0 {
        let f0 = run(Start::State(&x))?;
        let g0 = diff(&f0.0, &x);
        // Points (natural units, relative to x1) and their residuals.
        let x1 = x.clone();
        let at_point = |y: &DVector<f64>| {
            let mut s = x1.clone();
            for i in 0..n {
                s.x[i] += y[i] * scales[i];
            }
            s
        };
        let mut ys = vec![DVector::<f64>::zeros(n)];
        let mut gs = vec![g0];
        // The best point, its residual and its F.
        let mut best = (x1.clone(), gs[0].amax(), f0);
        let mut worse = 0;
        let stop_at = (o.reuse_tolerance / 10.0).max(o.tolerance);
        for _ in 0..o.extrapolate {
            if best.1 <= stop_at || worse >= 2 {
                break;
            }
            let k = ys.len() - 1;
            let depth = k.min(2);
            let mut y = &ys[k] + &gs[k];
            if depth > 0 {
                let dg = DMatrix::from_fn(n, depth, |i, j| gs[k - j][i] - gs[k - j - 1][i]);
                let dy = DMatrix::from_fn(n, depth, |i, j| ys[k - j][i] - ys[k - j - 1][i]);
                if let Ok(gamma) = dg.clone().svd(true, true).solve(&gs[k], 1e-12) {
                    if gamma.iter().all(|v| v.is_finite()) {
                        y -= (dy + dg) * gamma;
                    }
                }
            }
            let xy = at_point(&y);
            let fy = match run(Start::State(&xy)) {
                Ok(f) => f,
                // A step too far (the run diverged): stop here.
                Err(Error::NoPeriodicOrbit { .. }) => break,
                Err(e) => return Err(e),
            };
            let g = diff(&fy.0, &xy);
            let r = g.amax();
            ys.push(y);
            gs.push(g);
            if r < best.1 {
                best = (xy, r, fy);
                worse = 0;
            } else {
                worse += 1;
            }
        }
        x = best.0;
        fx_known = Some(best.2);
    }
    // 2. Shooting: Newton steps with the Jacobian kept while it contracts well (a chord
    // method: one cycle run per step), evaluated afresh when the residual shrinks by less
    // than 10x per step.
    let ident = DMatrix::<f64>::identity(n, n);
    let (mut fx, mut jac) = jacobian(&x, fx_known.as_ref())?;
    // Where the Jacobian was evaluated.
    let mut at = x.clone();
    let mut lu = (&jac - &ident).lu();
    let mut r = diff(&fx.0, &x);
    let mut rn = r.amax();
    let mut iterations = 0usize;
    let mut grew = 0usize;
    // The last step was taken with a Jacobian evaluated at its start (a full Newton step).
    let mut fresh = true;
    loop {
        if !rn.is_finite() {
            return Err(fail(
                iterations,
                rn,
                f64::INFINITY,
                "the cycle map is not finite",
            ));
        }
        if rn <= o.tolerance {
            break;
        }
        if iterations >= o.max_iterations {
            return Err(fail(
                iterations,
                rn,
                f64::NAN,
                "the Newton shooting did not converge within max_iterations steps",
            ));
        }
        let Some(dy) = lu.solve(&(-&r)) else {
            return Err(fail(
                iterations,
                rn,
                f64::NAN,
                "J - I is singular (a multiplier at 1: the orbit is not isolated)",
            ));
        };
        let mut xn = x.clone();
        for i in 0..n {
            xn.x[i] += dy[i] * scales[i];
        }
        iterations += 1;
        steps_done.store(iterations, Ordering::Relaxed);
        let fxn = run(Start::State(&xn))?;
        let rn_new = diff(&fxn.0, &xn).amax();
        if !rn_new.is_finite() {
            return Err(fail(
                iterations,
                rn_new,
                f64::INFINITY,
                "the cycle map is not finite",
            ));
        }
        // The round-off floor of the map: a full Newton step (Jacobian fresh at its start)
        // stopped shrinking a tiny residual. After a chord step a slow decrease only says the
        // Jacobian in hand is stale: a fresh one follows.
        let floor = fresh && rn_new < 1e-5 && rn_new > 0.2 * rn;
        // Two steps in a row that do not halve the residual, the second with a fresh
        // Jacobian: the map has no isolated fixed point near (a multiplier at 1, e.g. an
        // integrator whose input does not average out) or Newton left its basin.
        grew = if rn_new > 0.5 * rn && !floor {
            grew + 1
        } else {
            0
        };
        if grew >= 2 {
            return Err(fail(
                iterations,
                rn_new,
                rn_new / rn,
                if rn_new > rn {
                    "the Newton shooting diverged (the residual grew twice in a row)"
                } else {
                    "the Newton shooting stalled (the residual did not halve twice in a row: a \
                     multiplier at or near 1, no isolated orbit)"
                },
            ));
        }
        let slow = rn_new > 0.1 * rn && rn_new > o.tolerance && !floor;
        x = xn;
        fx = fxn;
        r = diff(&fx.0, &x);
        rn = rn_new;
        if floor {
            break;
        }
        fresh = slow;
        if slow {
            // A fresh Jacobian at the new point (a full Newton step next).
            let (f, j) = jacobian(&x, Some(&fx))?;
            fx = f;
            jac = j;
            at = x.clone();
            lu = (&jac - &ident).lu();
        }
    }
    // The Jacobian at the orbit: the one in hand if the orbit is within `reuse_tolerance`
    // of where it was evaluated and its cycle does not saturate, else evaluated there. A
    // clipped sample makes the map piecewise smooth: a Jacobian from a point a little away
    // may belong to another piece (the paper's controller at 245 cycles/min, 43 clipped
    // samples: 5.7e-4 off in the spectral radius at 0.1 natural units).
    let moved = diff(&x, &at).amax();
    let saturates = fx.1.saturation.iter().any(|&c| c > 0);
    let (fx, jac, at_orbit) = if moved <= o.reuse_tolerance && !saturates {
        (fx, jac, moved == 0.0)
    } else {
        let (f, j) = jacobian(&x, Some(&fx))?;
        (f, j, true)
    };
    let (orbit, residual) = (x, rn);
    let clip_mismatch = fx.0.clipped != orbit.clipped;
    // 3. The multipliers.
    let mut multipliers: Vec<Complex<f64>> =
        jac.clone().complex_eigenvalues().iter().copied().collect();
    multipliers.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    let spectral_radius = multipliers.first().map_or(0.0, |m| m.norm());
    Ok(Stability {
        multipliers,
        spectral_radius,
        orbit,
        names,
        scales,
        jacobian: jac,
        residual,
        iterations,
        cycle_runs: runs.load(Ordering::Relaxed),
        jacobian_at_orbit: at_orbit,
        noise_off,
        saturation: fx.1.saturation,
        clip_mismatch,
        steps: cfg.steps,
        period: cfg.period,
    })
}
