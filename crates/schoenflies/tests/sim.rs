//! Closed-loop simulation: exact tracking with a perfect model, the zero-order-hold order,
//! model mismatch, saturation, the sampled stability limit, determinism, option checks.

use std::f64::consts::TAU;

use nalgebra::Vector4;
use schoenflies::sim::{
    simulate, CartesianReference, Plant, SimConfig, SimLog, SimSummary, VelocityEstimator,
};
use schoenflies::{Controller, Error, Friction, Law, MassModel, Model, RobotParams};

/// A smooth closed test cycle of period `T = 0.5 s` around home: 150 mm across in x, 25 mm
/// up in z (twice per cycle), 0.2 rad in phi; exact derivatives.
fn cycle(model: &Model, t: f64) -> [Vector4<f64>; 3] {
    let w = TAU / 0.5;
    let (ax, az, ap) = (0.075, 0.0125, 0.2);
    let (s1, c1) = (w * t).sin_cos();
    let (s2, c2) = (2.0 * w * t).sin_cos();
    let pose = model.home + Vector4::new(ax * (1.0 - c1) - ax, 0.0, az * (1.0 - c2), ap * s1);
    let vel = Vector4::new(ax * w * s1, 0.0, az * 2.0 * w * s2, ap * w * c1);
    let acc = Vector4::new(
        ax * w * w * c1,
        0.0,
        az * 4.0 * w * w * c2,
        -ap * w * w * s1,
    );
    [pose, vel, acc]
}

struct Grid {
    dt: f64,
    pose: Vec<f64>,
    vel: Vec<f64>,
    acc: Vec<f64>,
}

fn grid(model: &Model, dt: f64, duration: f64) -> Grid {
    let n = (duration / dt).round() as usize + 1;
    let mut g = Grid {
        dt,
        pose: Vec::with_capacity(4 * n),
        vel: Vec::with_capacity(4 * n),
        acc: Vec::with_capacity(4 * n),
    };
    for k in 0..n {
        let [p, v, a] = cycle(model, k as f64 * dt);
        g.pose.extend_from_slice(p.as_slice());
        g.vel.extend_from_slice(v.as_slice());
        g.acc.extend_from_slice(a.as_slice());
    }
    g
}

struct Run {
    summary: SimSummary,
    t: Vec<f64>,
    theta: Vec<f64>,
    theta_d: Vec<f64>,
    tau: Vec<f64>,
    pose: Vec<f64>,
}

impl Run {
    fn max_error(&self) -> f64 {
        self.theta
            .iter()
            .zip(&self.theta_d)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }
}

fn run(
    model: &Model,
    plant: &Plant,
    ctrl: &Controller,
    cfg: &SimConfig,
    dt_ref: f64,
) -> Result<Run, Error> {
    let duration = cfg.steps as f64 * cfg.period;
    let g = grid(model, dt_ref, duration);
    let reference = CartesianReference::new(0.0, g.dt, &g.pose, &g.vel, &g.acc)?;
    let n = cfg.steps + 1;
    let z = || vec![0.0; 4 * n];
    let (mut theta, mut theta_dot, mut theta_d, mut theta_dot_d) = (z(), z(), z(), z());
    let (mut theta_ddot_d, mut tau, mut pose, mut pose_dot, mut pose_d) = (z(), z(), z(), z(), z());
    let mut t = vec![0.0; n];
    let mut log = SimLog {
        t: &mut t,
        theta: &mut theta,
        theta_dot: &mut theta_dot,
        theta_d: &mut theta_d,
        theta_dot_d: &mut theta_dot_d,
        theta_ddot_d: &mut theta_ddot_d,
        tau: &mut tau,
        pose: &mut pose,
        pose_dot: &mut pose_dot,
        pose_d: &mut pose_d,
    };
    let summary = simulate(model, plant, ctrl, &reference, cfg, &mut log)?;
    Ok(Run {
        summary,
        t,
        theta,
        theta_d,
        tau,
        pose,
    })
}

fn model() -> Model {
    Model::new(RobotParams::prototype()).unwrap()
}

/// Plant = controller model (rigid), no friction anywhere.
fn matched(model: &Model, kp: f64, kd: f64) -> (Plant, Controller) {
    let mass = MassModel::rigid(&model.params, Default::default());
    let plant = Plant {
        mass,
        friction: Friction::none(),
    };
    let ctrl = Controller::new(
        Law::ComputedTorque,
        kp,
        kd,
        mass,
        Friction::none(),
        model.params.limits.torque_max,
    )
    .unwrap();
    (plant, ctrl)
}

const T_CYCLE: f64 = 0.5;

fn cfg(rate: f64) -> SimConfig {
    SimConfig::new(1.0 / rate, (T_CYCLE * rate).round() as usize)
}

#[test]
fn continuous_computed_torque_with_a_perfect_model_tracks_exactly() {
    let m = model();
    let (plant, ctrl) = matched(&m, 955.0, 1000.0);
    let mut c = cfg(4000.0);
    c.continuous = true;
    let r = run(&m, &plant, &ctrl, &c, 1.0 / 4000.0).unwrap();
    let e = r.max_error();
    println!("continuous, perfect model: max |e| = {e:.3e} rad");
    assert!(e <= 1e-8, "{e}");
    assert_eq!(r.summary.saturation, [0; 4]);
    assert!((r.t[r.t.len() - 1] - T_CYCLE).abs() < 1e-12);
}

#[test]
fn sampled_error_falls_at_the_zero_order_hold_order() {
    let m = model();
    let (plant, ctrl) = matched(&m, 955.0, 1000.0);
    let rates = [1000.0, 2000.0, 4000.0, 8000.0];
    let errs: Vec<f64> = rates
        .iter()
        .map(|&f| {
            run(&m, &plant, &ctrl, &cfg(f), 1.0 / f)
                .unwrap()
                .max_error()
        })
        .collect();
    let slopes: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("ZOH: errors {errs:?} rad, slopes {slopes:?}");
    for s in &slopes {
        assert!((0.85..=1.15).contains(s), "{slopes:?}");
    }
}

fn paper_situation(m: &Model, kp: f64, kd: f64) -> (Plant, Controller) {
    (Plant::rigid(m), Controller::paper(m, kp, kd, 0.5).unwrap())
}

#[test]
fn model_mismatch_costs_accuracy_and_higher_gains_buy_it_back() {
    let m = model();
    let (plant, ctrl) = paper_situation(&m, 955.0, 1000.0);
    let c = cfg(4000.0);
    let base = run(&m, &plant, &ctrl, &c, 2.5e-4).unwrap().max_error();
    let (pm, cm) = matched(&m, 955.0, 1000.0);
    let exact = run(&m, &pm, &cm, &c, 2.5e-4).unwrap().max_error();
    let (_, stiff) = paper_situation(&m, 4.0 * 955.0, 4.0 * 1000.0 / 2.0);
    let (_, stiffer) = paper_situation(&m, 16.0 * 955.0, 4.0 * 1000.0 / 2.0 * 2.0);
    let e2 = run(&m, &plant, &stiff, &c, 2.5e-4).unwrap().max_error();
    let e3 = run(&m, &plant, &stiffer, &c, 2.5e-4).unwrap().max_error();
    // PD with the same stiffness per unit inertia, no model at all.
    let pd = Controller::new(
        Law::Pd,
        955.0 * 0.05,
        1000.0 * 0.05,
        ctrl.mass,
        Friction::none(),
        ctrl.torque_max,
    )
    .unwrap();
    let epd = run(&m, &plant, &pd, &c, 2.5e-4).unwrap().max_error();
    println!("mismatch: exact {exact:.3e}, paper {base:.3e}, x4 {e2:.3e}, x16 {e3:.3e}, PD {epd:.3e} rad");
    assert!(base > 10.0 * exact);
    assert!(e2 < 0.7 * base && e3 < 0.7 * e2);
    assert!(epd > 5.0 * base);
}

#[test]
fn low_torque_limits_saturate_and_say_so() {
    let m = model();
    let (plant, mut ctrl) = paper_situation(&m, 955.0, 1000.0);
    ctrl.torque_max = [5.0; 4];
    let r = run(&m, &plant, &ctrl, &cfg(4000.0), 2.5e-4).unwrap();
    println!("saturation at 5 N m: {:?}", r.summary.saturation);
    assert!(r.summary.saturation.iter().all(|&n| n > 0));
    assert!(r.tau.iter().all(|v| v.abs() <= 5.0));
    let free = run(
        &m,
        &plant,
        &paper_situation(&m, 955.0, 1000.0).1,
        &cfg(4000.0),
        2.5e-4,
    )
    .unwrap();
    assert_eq!(free.summary.saturation, [0; 4]);
    assert!(r.max_error() > 3.0 * free.max_error());
}

#[test]
fn the_sampled_loop_loses_stability_near_kd_dt_2() {
    let m = model();
    let (plant, mut ctrl) = matched(&m, 955.0, 1000.0);
    ctrl.torque_max = [f64::INFINITY; 4];
    // Perfect model, zero-order hold: per joint `e_ddot = u` held over T, so
    // (e, e_dot)_(k+1) = A (e, e_dot)_k with trace A = 2 - kd T - kp T^2/2, det A = 1 - kd T + kp T^2/2.
    // Jury: 1 + trace + det = 4 - 2 kd T > 0, i.e. stable iff kd T < 2 (500 Hz at kd = 1000).
    // Just past it (490 Hz, root -1.04) the growth over one cycle is too slow to trip the limit.
    for rate in [1000.0, 700.0, 560.0, 520.0] {
        match run(&m, &plant, &ctrl, &cfg(rate), 1.0 / rate) {
            Ok(r) => println!(
                "{rate} Hz (kd T = {:.2}): stable, max |e| {:.3e}",
                1000.0 / rate,
                r.max_error()
            ),
            Err(e) => panic!("{rate} Hz: {e}"),
        }
    }
    for rate in [450.0, 400.0] {
        match run(&m, &plant, &ctrl, &cfg(rate), 1.0 / rate) {
            Err(Error::Diverged {
                time,
                step,
                value,
                reason,
            }) => {
                println!("{rate} Hz (kd T = {:.2}): diverged at t = {time} s, step {step}: {reason} ({value:.3e})", 1000.0 / rate);
                assert!(time > 0.0 && time < T_CYCLE);
                assert!((time - step as f64 / rate).abs() <= 1.0 / rate);
            }
            Err(e) => panic!("{rate} Hz: {e}"),
            Ok(r) => panic!("{rate} Hz: stable, max |e| {:.3e}", r.max_error()),
        }
    }
}

#[test]
fn same_inputs_same_outputs_bit_for_bit() {
    let m = model();
    let (plant, ctrl) = paper_situation(&m, 955.0, 1000.0);
    let mut c = cfg(4000.0);
    c.torque_noise = 0.5;
    c.seed = 11;
    c.encoder_counts = Some(1 << 16);
    c.velocity = VelocityEstimator::Filtered { cutoff: 500.0 };
    c.delay = true;
    let a = run(&m, &plant, &ctrl, &c, 2.5e-4).unwrap();
    let b = run(&m, &plant, &ctrl, &c, 2.5e-4).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.theta), bits(&b.theta));
    assert_eq!(bits(&a.tau), bits(&b.tau));
    assert_eq!(bits(&a.pose), bits(&b.pose));
    c.seed = 12;
    let d = run(&m, &plant, &ctrl, &c, 2.5e-4).unwrap();
    assert_ne!(bits(&a.tau), bits(&d.tau));
}

#[test]
fn bad_options_name_the_value() {
    let m = model();
    let (plant, ctrl) = paper_situation(&m, 955.0, 1000.0);
    let key = |c: SimConfig| match run(&m, &plant, &ctrl, &c, 2.5e-4) {
        Err(Error::Parameter { key, .. }) => key,
        other => panic!("{:?}", other.map(|r| r.summary)),
    };
    let mut c = cfg(4000.0);
    c.substeps = 0;
    assert_eq!(key(c), "substeps");
    let mut c = cfg(4000.0);
    c.torque_noise = -1.0;
    assert_eq!(key(c), "torque_noise");
    let mut c = cfg(4000.0);
    c.encoder_counts = Some(2);
    assert_eq!(key(c), "encoder_counts");
    let mut c = cfg(4000.0);
    c.continuous = true;
    c.delay = true;
    assert_eq!(key(c), "delay");
    let mut c = cfg(4000.0);
    c.velocity = VelocityEstimator::Filtered { cutoff: 0.0 };
    assert_eq!(key(c), "velocity_cutoff");
    let mut c = cfg(4000.0);
    c.max_error = f64::NAN;
    assert_eq!(key(c), "max_error");
}
