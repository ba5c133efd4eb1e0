//! Stability certificate benchmark: the Floquet multipliers of the standard one-cycle loop
//! (prototype, 0.5 s cycle = 120 cycles/min, rigid plant with friction, the paper's computed
//! torque on the lumped model), on the rayon pool (all cores), in two cases:
//! - `cycle_4khz_lumped_ct`: the ideal drive at 4 kHz (exact sensors, no delay: 8 state
//!   values);
//! - `cycle_robot_drive_lumped_ct`: the prototype's `[drive]` (what `sf.stability` runs by
//!   default: filtered velocity and a computation delay, 20 state values; noise and
//!   quantisation off as in every certificate).
//!
//! Each case prints its cycle runs once. The cycle's end is its start (a closed reference).
//! Run: `cargo bench -p schoenflies --bench stability`. Results: `docs/benchmarks.md`.

use std::f64::consts::TAU;
use std::hint::black_box;
use std::sync::atomic::{AtomicBool, AtomicUsize};

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;
use schoenflies::analysis::{stability, StabilityOptions};
use schoenflies::control::ControllerModel;
use schoenflies::sim::{ActuatorConfig, CartesianReference, LawSpec, SimConfig, TaskSpacePlant};
use schoenflies::{Model, RobotParams};

/// The closed cycle sampled at `rate` (a whole number of periods in 0.5 s).
fn cycle(model: &Model, rate: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let steps = (0.5 * rate).round() as usize;
    // A smooth closed cycle: 150 mm in x, 25 mm in z, 0.2 rad in phi per 0.5 s.
    let w = TAU / 0.5;
    let (mut p, mut v, mut a) = (vec![], vec![], vec![]);
    for k in 0..=steps {
        let t = (k % steps) as f64 / rate;
        let (s1, c1) = (w * t).sin_cos();
        let (s2, c2) = (2.0 * w * t).sin_cos();
        let pose = model.home
            + Vector4::new(
                0.075 * (1.0 - c1) - 0.075,
                0.0,
                0.0125 * (1.0 - c2),
                0.2 * s1,
            );
        p.extend_from_slice(pose.as_slice());
        v.extend_from_slice(&[0.075 * w * s1, 0.0, 0.025 * w * s2, 0.2 * w * c1]);
        a.extend_from_slice(&[
            0.075 * w * w * c1,
            0.0,
            0.05 * w * w * c2,
            -0.2 * w * w * s1,
        ]);
    }
    (p, v, a)
}

fn bench(c: &mut Criterion) {
    let model = Model::new(RobotParams::prototype()).unwrap();
    let rate = 4000.0;
    let steps = 2000;
    let (p, v, a) = cycle(&model, rate);
    let reference = CartesianReference::new(0.0, 1.0 / rate, &p, &v, &a).unwrap();
    let drive = model.params.drive;
    let robot_rate = drive.control_rate;
    let robot_steps = (0.5 * robot_rate).round() as usize;
    let (rp, rv, ra) = cycle(&model, robot_rate);
    let robot_reference = CartesianReference::new(0.0, 1.0 / robot_rate, &rp, &rv, &ra).unwrap();
    let robot_cfg = drive
        .sim_config(robot_steps, model.params.limits.torque_max)
        .unwrap();
    let plant = TaskSpacePlant::rigid(&model);
    let law = LawSpec {
        name: "computed_torque".into(),
        gains: vec![("kp".into(), 955.0), ("kd".into(), 1000.0)],
        model: ControllerModel::paper(&model, 0.5),
        options: Default::default(),
    };
    let mut cfg = SimConfig::new(1.0 / rate, steps);
    cfg.actuator = ActuatorConfig::limited(model.params.limits.torque_max);
    let (cancel, progress) = (AtomicBool::new(false), AtomicUsize::new(0));
    let o = StabilityOptions::default();
    for (name, r, cf) in [
        ("ideal drive", &reference, &cfg),
        ("robot drive", &robot_reference, &robot_cfg),
    ] {
        let s = stability(&model, &plant, &law, r, cf, &o, &cancel, &progress).unwrap();
        eprintln!(
            "{name}: {} state values, {} cycle runs ({} Newton steps, Jacobian at the orbit: \
             {}), rho {:.5}",
            s.names.len(),
            s.cycle_runs,
            s.iterations,
            s.jacobian_at_orbit,
            s.spectral_radius
        );
    }
    let mut g = c.benchmark_group("stability");
    g.sample_size(20);
    g.bench_function("cycle_4khz_lumped_ct", |b| {
        b.iter(|| {
            stability(
                &model,
                &plant,
                &law,
                black_box(&reference),
                &cfg,
                &o,
                &cancel,
                &progress,
            )
            .unwrap()
        })
    });
    g.bench_function("cycle_robot_drive_lumped_ct", |b| {
        b.iter(|| {
            stability(
                &model,
                &plant,
                &law,
                black_box(&robot_reference),
                &robot_cfg,
                &o,
                &cancel,
                &progress,
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
