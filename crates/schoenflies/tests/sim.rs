//! Closed-loop simulation: exact tracking with a perfect model, the zero-order-hold order,
//! model mismatch, saturation, the sampled stability limit, determinism, option checks, the
//! parts behind their traits (a plant with `step` only, integral action, a controller model of
//! another robot, sensor delay and noise, the monitor).

use std::f64::consts::TAU;

use nalgebra::Vector4;
use schoenflies::control::{self, ControllerModel};
use schoenflies::sim::{
    simulate_monitored, ActuatorConfig, CartesianReference, Plant, PlantState, SimConfig, SimLog,
    SimSummary, TaskSpacePlant, VelocityEstimator,
};
use schoenflies::{Configuration, ControlLaw, Error, Friction, MassModel, Model, RobotParams};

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

type Law = Box<dyn ControlLaw + Send>;

fn run_on(
    model: &Model,
    plant: &mut dyn Plant,
    ctrl: &mut Law,
    cfg: &SimConfig,
    dt_ref: f64,
    monitor: &mut dyn FnMut(usize, f64) -> Result<(), Error>,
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
        law_state: &mut [],
    };
    let summary = simulate_monitored(model, plant, ctrl, &reference, cfg, &mut log, monitor)?;
    Ok(Run {
        summary,
        t,
        theta,
        theta_d,
        tau,
        pose,
    })
}

fn run(
    model: &Model,
    plant: &TaskSpacePlant,
    ctrl: &LawDef,
    cfg: &SimConfig,
    dt_ref: f64,
) -> Result<Run, Error> {
    let mut plant = plant.clone();
    let mut law = ctrl.build();
    run_on(model, &mut plant, &mut law, cfg, dt_ref, &mut |_, _| Ok(()))
}

/// A law of these tests by name, gains and model: built fresh for every run (what
/// `control::build` is for).
#[derive(Clone)]
struct LawDef {
    name: &'static str,
    gains: Vec<(&'static str, f64)>,
    model: ControllerModel,
}

impl LawDef {
    fn build(&self) -> Law {
        control::build(self.name, &self.gains, &self.model).unwrap()
    }
}

fn law(name: &'static str, gains: &[(&'static str, f64)], model: ControllerModel) -> LawDef {
    let def = LawDef {
        name,
        gains: gains.to_vec(),
        model,
    };
    def.build();
    def
}

fn model() -> Model {
    Model::new(RobotParams::prototype()).unwrap()
}

/// Plant = controller model (rigid), no friction anywhere.
fn matched(model: &Model, kp: f64, kd: f64) -> (TaskSpacePlant, LawDef) {
    let mass = MassModel::rigid(model, Default::default());
    let plant = TaskSpacePlant::new(model, mass, Friction::none(), 1).unwrap();
    let cm = ControllerModel {
        model: *model,
        mass,
        friction: Friction::none(),
        schedule: None,
    };
    (plant, law("computed_torque", &[("kp", kp), ("kd", kd)], cm))
}

const T_CYCLE: f64 = 0.5;

fn cfg(rate: f64) -> SimConfig {
    let mut c = SimConfig::new(1.0 / rate, (T_CYCLE * rate).round() as usize);
    c.actuator = ActuatorConfig::limited(model().params.limits.torque_max);
    c
}

/// Both built-in robots: the screw (Heli4-type) prototype and the I4L-type one.
fn models() -> Vec<Model> {
    RobotParams::BUILTIN
        .iter()
        .map(|n| Model::new(RobotParams::builtin(n).unwrap()).unwrap())
        .collect()
}

#[test]
fn continuous_computed_torque_with_a_perfect_model_tracks_exactly() {
    for m in models() {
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
}

#[test]
fn sampled_error_falls_at_the_zero_order_hold_order() {
    for m in models() {
        zoh_order_of(&m);
    }
}

fn zoh_order_of(m: &Model) {
    let m = *m;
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

fn paper_situation(m: &Model, kp: f64, kd: f64) -> (TaskSpacePlant, LawDef) {
    let cm = ControllerModel::paper(m, 0.5);
    (
        TaskSpacePlant::rigid(m),
        law("computed_torque", &[("kp", kp), ("kd", kd)], cm),
    )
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
    let pd = law(
        "pd",
        &[("kp", 955.0 * 0.05), ("kd", 1000.0 * 0.05)],
        ControllerModel::paper(&m, 0.0),
    );
    let epd = run(&m, &plant, &pd, &c, 2.5e-4).unwrap().max_error();
    println!("mismatch: exact {exact:.3e}, paper {base:.3e}, x4 {e2:.3e}, x16 {e3:.3e}, PD {epd:.3e} rad");
    assert!(base > 10.0 * exact);
    assert!(e2 < 0.7 * base && e3 < 0.7 * e2);
    assert!(epd > 5.0 * base);
}

#[test]
fn low_torque_limits_saturate_and_say_so() {
    let m = model();
    let (plant, ctrl) = paper_situation(&m, 955.0, 1000.0);
    let mut c = cfg(4000.0);
    c.actuator.torque_max = [5.0; 4];
    let r = run(&m, &plant, &ctrl, &c, 2.5e-4).unwrap();
    println!("saturation at 5 N m: {:?}", r.summary.saturation);
    assert!(r.summary.saturation.iter().all(|&n| n > 0));
    assert!(r.tau.iter().all(|v| v.abs() <= 5.0));
    let free = run(&m, &plant, &ctrl, &cfg(4000.0), 2.5e-4).unwrap();
    assert_eq!(free.summary.saturation, [0; 4]);
    assert!(r.max_error() > 3.0 * free.max_error());
}

#[test]
fn the_sampled_loop_loses_stability_near_kd_dt_2() {
    let m = model();
    let (plant, ctrl) = matched(&m, 955.0, 1000.0);
    // Perfect model, zero-order hold: per joint `e_ddot = u` held over T, so
    // (e, e_dot)_(k+1) = A (e, e_dot)_k with trace A = 2 - kd T - kp T^2/2, det A = 1 - kd T + kp T^2/2.
    // Jury: 1 + trace + det = 4 - 2 kd T > 0, i.e. stable iff kd T < 2 (500 Hz at kd = 1000).
    // Just past it (490 Hz, root -1.04) the growth over one cycle is too slow to trip the limit.
    let free = |rate: f64| {
        let mut c = cfg(rate);
        c.actuator = ActuatorConfig::ideal();
        c
    };
    for rate in [1000.0, 700.0, 560.0, 520.0] {
        match run(&m, &plant, &ctrl, &free(rate), 1.0 / rate) {
            Ok(r) => println!(
                "{rate} Hz (kd T = {:.2}): stable, max |e| {:.3e}",
                1000.0 / rate,
                r.max_error()
            ),
            Err(e) => panic!("{rate} Hz: {e}"),
        }
    }
    for rate in [450.0, 400.0] {
        match run(&m, &plant, &ctrl, &free(rate), 1.0 / rate) {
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
    c.actuator.torque_noise = 0.5;
    c.seed = 11;
    c.sensor.encoder_counts = Some(1 << 16);
    c.sensor.velocity = VelocityEstimator::Filtered { cutoff: 500.0 };
    c.sensor.angle_noise = 1e-5;
    c.sensor.delay = 1;
    c.actuator.delay = 1;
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
    assert!(matches!(
        TaskSpacePlant::new(&m, plant.mass, plant.friction, 0),
        Err(Error::Parameter {
            key: "substeps",
            ..
        })
    ));
    let mut neg = plant.friction;
    neg.viscous[2] = -0.1;
    assert!(matches!(
        TaskSpacePlant::new(&m, plant.mass, neg, 1),
        Err(Error::Parameter {
            key: "plant_friction",
            ..
        })
    ));
    // A subnormal velocity scale (1 / it overflows: NaN friction at rest) is refused too.
    let mut tiny = plant.friction;
    tiny.velocity_scale = 1e-310;
    assert!(matches!(
        TaskSpacePlant::new(&m, plant.mass, tiny, 1),
        Err(Error::Parameter {
            key: "plant_friction",
            ..
        })
    ));
    let mut c = cfg(4000.0);
    c.actuator.torque_noise = -1.0;
    assert_eq!(key(c), "torque_noise");
    let mut c = cfg(4000.0);
    c.sensor.encoder_counts = Some(2);
    assert_eq!(key(c), "encoder_counts");
    let mut c = cfg(4000.0);
    c.continuous = true;
    c.actuator.delay = 1;
    assert_eq!(key(c), "delay");
    let mut c = cfg(4000.0);
    c.continuous = true;
    c.sensor.delay = 1;
    assert_eq!(key(c), "sensor_delay");
    let mut c = cfg(4000.0);
    c.sensor.angle_noise = f64::NAN;
    assert_eq!(key(c), "angle_noise");
    let mut c = cfg(4000.0);
    c.sensor.velocity = VelocityEstimator::Filtered { cutoff: 0.0 };
    assert_eq!(key(c), "velocity_cutoff");
    let mut c = cfg(4000.0);
    c.max_error = f64::NAN;
    assert_eq!(key(c), "max_error");
    let mut c = cfg(4000.0);
    c.actuator.torque_max[3] = 0.0;
    assert_eq!(key(c), "torque_limits");
}

/// The built-in plant seen only through `reset`, `state` and `step`, as a plant outside the
/// core (MuJoCo, a C callback) is: no kinematics, so the controller runs forward geometry of
/// the measured angles.
struct StepOnly(TaskSpacePlant);

impl Plant for StepOnly {
    fn reset(&mut self, t: f64, pose: &Vector4<f64>, pose_dot: &Vector4<f64>) -> Result<(), Error> {
        self.0.reset(t, pose, pose_dot)
    }
    fn state(&self) -> PlantState {
        self.0.state()
    }
    fn step(&mut self, t: f64, period: f64, tau: &Vector4<f64>) -> Result<(), Error> {
        self.0.step(t, period, tau)
    }
}

#[test]
fn a_plant_with_only_step_runs_every_option_and_agrees_with_the_built_in() {
    let m = model();
    let (plant, ctrl) = paper_situation(&m, 955.0, 1000.0);
    let mut c = cfg(4000.0);
    c.actuator.torque_noise = 0.2;
    c.actuator.delay = 1;
    c.sensor.velocity = VelocityEstimator::Difference;
    c.sensor.delay = 2;
    let a = run(&m, &plant, &ctrl, &c, 2.5e-4).unwrap();
    let mut other = StepOnly(plant.clone());
    let b = run_on(
        &m,
        &mut other,
        &mut ctrl.build(),
        &c,
        2.5e-4,
        &mut |_, _| Ok(()),
    )
    .unwrap();
    let d = a
        .tau
        .iter()
        .zip(&b.tau)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    println!("step-only plant vs built-in: max |d tau| = {d:.3e} N m");
    assert!(d < 1e-8, "{d}");
    // The configuration through `Plant::configuration` is only an optimisation.
    let none: Option<&Configuration> = other.configuration();
    assert!(none.is_none());
    // Continuous time needs the torque at every stage: refused by name.
    c.actuator.delay = 0;
    c.sensor = Default::default();
    c.continuous = true;
    let e = run_on(
        &m,
        &mut other,
        &mut ctrl.build(),
        &c,
        2.5e-4,
        &mut |_, _| Ok(()),
    );
    assert!(
        matches!(
            e,
            Err(Error::Invalid {
                key: "control_rate",
                ..
            })
        ),
        "{:?}",
        e.err()
    );
}

#[test]
fn integral_action_removes_the_error_of_a_wrong_payload() {
    // The controller believes in no payload, the plant carries 1.5 kg more: a slowly varying
    // disturbance. Over 4 cycles the integral of `pid_computed_torque` brings the last cycle's
    // peak error well below computed torque's at the same kp, kd.
    let m = model();
    let hm = m
        .with_payload(m.params.mass.payload + 1.5, "plant_payload")
        .unwrap();
    let plant = TaskSpacePlant::new(
        &hm,
        MassModel::rigid(&hm, Default::default()),
        Friction::none(),
        1,
    )
    .unwrap();
    let cm = ControllerModel {
        model: m,
        mass: MassModel::rigid(&m, Default::default()),
        friction: Friction::none(),
        schedule: None,
    };
    let rate = 2000.0;
    let mut c = SimConfig::new(1.0 / rate, (4.0 * T_CYCLE * rate) as usize);
    c.actuator = ActuatorConfig::ideal();
    let last_peak = |r: &Run| {
        let per = (T_CYCLE * rate) as usize;
        let start = 4 * (r.t.len() - 1 - per);
        r.theta[start..]
            .iter()
            .zip(&r.theta_d[start..])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let (kp, kd) = (100.0, 20.0);
    let ct = law("computed_torque", &[("kp", kp), ("kd", kd)], cm);
    let pid = law(
        "pid_computed_torque",
        &[("kp", kp), ("kd", kd), ("ki", 400.0)],
        cm,
    );
    let e_ct = last_peak(&run(&hm, &plant, &ct, &c, 1.0 / rate).unwrap());
    let e_pid = last_peak(&run(&hm, &plant, &pid, &c, 1.0 / rate).unwrap());
    // Anti-windup: a tight integral limit bounds the integral's effect.
    let clamped = law(
        "pid_computed_torque",
        &[
            ("kp", kp),
            ("kd", kd),
            ("ki", 400.0),
            ("integral_limit", 1e-6),
        ],
        cm,
    );
    let e_clamped = last_peak(&run(&hm, &plant, &clamped, &c, 1.0 / rate).unwrap());
    println!(
        "wrong payload, last cycle: CT {e_ct:.3e}, PID-CT {e_pid:.3e}, clamped {e_clamped:.3e} rad"
    );
    assert!(e_pid < 0.7 * e_ct, "{e_pid} vs {e_ct}");
    assert!((e_clamped - e_ct).abs() < 0.05 * e_ct);
}

#[test]
fn the_controller_model_may_come_from_another_robot_with_the_same_geometry() {
    let m = model();
    let plant = TaskSpacePlant::rigid(&m);
    let mut p = m.params;
    p.mass.payload += 0.5;
    let other = Model::new(p).unwrap();
    let ct = law(
        "computed_torque",
        &[("kp", 955.0), ("kd", 1000.0)],
        ControllerModel::paper(&other, 0.5),
    );
    let r = run(&m, &plant, &ct, &cfg(4000.0), 2.5e-4).unwrap();
    let (_, own) = paper_situation(&m, 955.0, 1000.0);
    let r0 = run(&m, &plant, &own, &cfg(4000.0), 2.5e-4).unwrap();
    assert!(r.max_error() != r0.max_error());
    p.geometry.b *= 1.02;
    let bent = Model::new(p).unwrap();
    let ct = law(
        "computed_torque",
        &[("kp", 955.0), ("kd", 1000.0)],
        ControllerModel::paper(&bent, 0.5),
    );
    assert!(matches!(
        run(&m, &plant, &ct, &cfg(4000.0), 2.5e-4),
        Err(Error::Invalid {
            key: "controller_robot",
            ..
        })
    ));
    // A mass model of another transmission (the i4l's) with the prototype's kinematics: one
    // platform for the Jacobians, another for the platform's inertia. Refused by the plant and
    // by the law's builder.
    let i4l = Model::new(RobotParams::i4l()).unwrap();
    let foreign = MassModel::rigid(&i4l, Default::default());
    let e = TaskSpacePlant::new(&m, foreign, Friction::none(), 1).unwrap_err();
    assert!(matches!(e, Error::Invalid { key: "plant", .. }), "{e}");
    assert!(!e.to_string().contains("NaN"), "{e}");
    let mixed = ControllerModel {
        mass: foreign,
        ..ControllerModel::paper(&m, 0.5)
    };
    let e = match control::build("computed_torque", &[("kp", 1.0), ("kd", 1.0)], &mixed) {
        Ok(_) => panic!("a law on a mixed controller model was built"),
        Err(e) => e,
    };
    assert!(
        matches!(
            e,
            Error::Invalid {
                key: "controller_robot",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn sensor_delay_costs_accuracy_and_the_monitor_can_stop_the_run() {
    let m = model();
    let (plant, ctrl) = paper_situation(&m, 955.0, 1000.0);
    let base = run(&m, &plant, &ctrl, &cfg(4000.0), 2.5e-4)
        .unwrap()
        .max_error();
    let mut c = cfg(4000.0);
    c.sensor.delay = 4;
    let late = run(&m, &plant, &ctrl, &c, 2.5e-4).unwrap().max_error();
    println!("sensor delay 4 samples: max |e| {late:.3e} vs {base:.3e} rad");
    assert!(late > 1.2 * base);
    let mut p = plant.clone();
    let mut calls = vec![];
    let stop = Error::Parameter {
        key: "interrupt",
        limb: None,
        value: 0.0,
        reason: "stop",
    };
    let mut c = cfg(4000.0);
    c.monitor_every = 100;
    let r = run_on(&m, &mut p, &mut ctrl.build(), &c, 2.5e-4, &mut |k, t| {
        calls.push((k, t));
        if k >= 300 {
            Err(stop)
        } else {
            Ok(())
        }
    });
    assert_eq!(r.err(), Some(stop));
    assert_eq!(calls.len(), 3);
    assert_eq!(calls[0].0, 100);
    assert!((calls[2].1 - 300.0 / 4000.0).abs() < 1e-12);
}

mod delay_lines {
    use nalgebra::Vector4;
    use proptest::prelude::*;
    use schoenflies::sim::{Actuator, ActuatorConfig, Sensor, SensorConfig};

    proptest! {
        /// Both delay lines return the input of `d` samples ago, the first input before that.
        #[test]
        fn sensor_and_actuator_delay_by_d_samples(
            d in 0usize..8,
            xs in proptest::collection::vec(-10.0f64..10.0, 1..40),
        ) {
            let mut s = Sensor::new(SensorConfig { delay: d, ..Default::default() }, 1e-3, 0);
            let mut a = Actuator::new(ActuatorConfig { delay: d, ..ActuatorConfig::ideal() }, 0);
            for (k, &x) in xs.iter().enumerate() {
                let want = xs[k.saturating_sub(d)];
                let v = Vector4::repeat(x);
                prop_assert_eq!(s.measure(k, &v, &v).0[0], want);
                prop_assert_eq!(a.apply(&v)[2], want);
            }
        }
    }
}

/// The step of a law outside the loop (`sim::ControllerStep`, what the C ABI and
/// `_core.Controller.torque` call): a measured pose found by forward geometry gives the
/// torque of the pose given; the Cartesian step is the joint step at the exact joint
/// reference; the law that evaluates its model along the reference finds the reference pose.
#[test]
fn controller_step_finds_the_poses_it_needs_and_agrees_with_them_given() {
    use schoenflies::sim::{ControllerStep, StepReference};
    for m in models() {
        let cm = ControllerModel::paper(&m, 0.5);
        let [pose_d, vel_d, acc_d] = cycle(&m, 0.13);
        let [th_d, thd_d, thdd_d] = m
            .joint_reference(&pose_d, &vel_d, &acc_d, m.params.mode)
            .unwrap();
        // The measured state: 1 mrad off the reference, moving with it.
        let theta = th_d + Vector4::new(1e-3, -1e-3, 5e-4, 0.0);
        let pose = m
            .forward_kinematics(&theta, Some(&pose_d), m.params.mode)
            .unwrap();
        let r = |pose: Option<Vector4<f64>>| StepReference {
            theta: th_d,
            theta_dot: thd_d,
            theta_ddot: thdd_d,
            pose,
            pose_dot: vel_d,
        };
        for name in ["computed_torque", "pd_feedforward"] {
            let gains: &[(&str, f64)] = if name == "computed_torque" {
                &[("kp", 955.0), ("kd", 1000.0)]
            } else {
                &[("kp", 40.0), ("kd", 2.0)]
            };
            let step = || {
                let law = control::build(name, gains, &cm).unwrap();
                ControllerStep::new(law, &m, [f64::INFINITY; 4]).unwrap()
            };
            let given = step()
                .step(0.1, 1e-3, &theta, &thd_d, Some(&pose), &r(Some(pose_d)))
                .unwrap();
            let found = step()
                .step(0.1, 1e-3, &theta, &thd_d, None, &r(None))
                .unwrap();
            let cartesian = step()
                .step_cartesian(0.1, 1e-3, &theta, &thd_d, &pose_d, &vel_d, &acc_d)
                .unwrap();
            assert!((given - found).amax() < 1e-9, "{name}: {given} vs {found}");
            assert!((given - cartesian).amax() < 1e-9, "{name}");
        }
    }
}

/// Bad input to a step is a typed error naming it; a clipped command is counted and flags the
/// joint for the law's anti-windup at the next step; reset forgets both.
#[test]
fn controller_step_checks_its_inputs_and_counts_clipping() {
    use schoenflies::sim::{ControllerStep, StepReference};
    let m = model();
    let cm = ControllerModel::paper(&m, 0.0);
    let law = control::build("pd", &[("kp", 100.0), ("kd", 0.0)], &cm).unwrap();
    let mut s = ControllerStep::new(law, &m, [1.0, 50.0, 50.0, 50.0]).unwrap();
    let th = m.inverse_kinematics(&m.home, m.params.mode).unwrap();
    let z = Vector4::zeros();
    let r = StepReference {
        theta: th,
        theta_dot: z,
        theta_ddot: z,
        pose: Some(m.home),
        pose_dot: z,
    };
    let e = Vector4::new(0.02, 0.0, 0.0, 0.0);
    let tau = s.step(0.0, 1e-3, &(th + e), &z, None, &r).unwrap();
    assert_eq!(tau[0], -1.0); // -100 * 0.02 = -2 N m, clipped at 1 N m
    assert_eq!(s.saturation(), [1, 0, 0, 0]);
    s.reset();
    assert_eq!(s.saturation(), [0, 0, 0, 0]);
    let mut nan = z;
    nan[2] = f64::NAN;
    let key_of = |e: Error| match e {
        Error::NonFinite { what, .. } => what,
        Error::Parameter { key, .. } => key,
        other => panic!("{other}"),
    };
    let mut bad_r = r;
    bad_r.pose = Some(m.home + Vector4::new(0.01, 0.0, 0.0, 0.0));
    let cases = [
        s.step(f64::NAN, 1e-3, &th, &z, None, &r),
        s.step(0.0, -1.0, &th, &z, None, &r),
        s.step(0.0, 1e-3, &th, &nan, None, &r),
        s.step(0.0, 1e-3, &th, &z, None, &bad_r),
    ];
    let keys: Vec<&str> = cases.into_iter().map(|c| key_of(c.unwrap_err())).collect();
    assert_eq!(keys, ["t", "period", "theta_dot", "pose_d"]);
    assert!(matches!(
        ControllerStep::new(
            control::build("pd", &[("kp", 1.0), ("kd", 0.0)], &cm).unwrap(),
            &m,
            [1.0, 0.0, 1.0, 1.0]
        ),
        Err(Error::Parameter {
            key: "torque_limits",
            limb: Some(1),
            ..
        })
    ));
}

/// The controller model of a robot with a payload: the mass model and friction of the robot
/// with that payload (built by hand here); a payload outside the schema is named.
#[test]
fn controller_model_of_a_payload_is_the_robots_with_it() {
    use schoenflies::control::Compensation;
    let m = model();
    let mut heavy = m.params;
    heavy.mass.payload = 1.4;
    let heavy = Model::new(heavy).unwrap();
    let cm = ControllerModel::new(&m, Some(1.4), true, Compensation::Params).unwrap();
    assert_eq!(cm.mass, MassModel::rigid(&heavy, Default::default()));
    assert_eq!(
        cm.friction,
        Friction::from_params(&heavy.params.friction, 0.0)
    );
    let lumped = ControllerModel::new(&m, None, false, Compensation::Paper).unwrap();
    assert_eq!(lumped, ControllerModel::paper(&m, 0.0));
    assert!(matches!(
        ControllerModel::new(&m, Some(-1.0), false, Compensation::None),
        Err(Error::Parameter { key: "payload", .. })
    ));
}
