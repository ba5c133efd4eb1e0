//! Simulation benchmark (single thread): one 0.5 s cycle at 4 kHz control (2000 periods, one
//! RK4 step each), rigid plant with friction, the paper's computed-torque controller (lumped
//! model, kp = 955, kd = 1000, lambda = 0.5), sampled and continuous-time; and sampled with
//! adaptive computed torque (the same gains and model, the payload or the base parameters
//! adapted, the estimate logged per sample).
//! Run: `cargo bench -p schoenflies --bench sim`. Results: `docs/benchmarks.md`.

use std::f64::consts::TAU;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector4;
use schoenflies::control::{self, ControlLaw, ControllerModel, LawOptions, OptionValue};
use schoenflies::sim::{
    simulate, ActuatorConfig, CartesianReference, SimConfig, SimLog, TaskSpacePlant,
};
use schoenflies::{Model, RobotParams};

fn bench(c: &mut Criterion) {
    let model = Model::new(RobotParams::prototype()).unwrap();
    let rate = 4000.0;
    let steps = 2000;
    // A smooth closed cycle: 150 mm in x, 25 mm in z, 0.2 rad in phi per 0.5 s.
    let w = TAU / 0.5;
    let (mut p, mut v, mut a) = (vec![], vec![], vec![]);
    for k in 0..=steps {
        let t = k as f64 / rate;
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
    let reference = CartesianReference::new(0.0, 1.0 / rate, &p, &v, &a).unwrap();
    let mut plant = TaskSpacePlant::rigid(&model);
    let mut ctrl = control::build(
        "computed_torque",
        &[("kp", 955.0), ("kd", 1000.0)],
        &ControllerModel::paper(&model, 0.5),
    )
    .unwrap();
    let n = steps + 1;
    let mut bufs: Vec<Vec<f64>> = (0..9).map(|_| vec![0.0; 4 * n]).collect();
    let mut t = vec![0.0; n];

    let paper = ControllerModel::paper(&model, 0.5);
    let base = LawOptions(vec![("adapt".into(), OptionValue::Text("base".into()))]);
    let mut adaptive = control::build_with(
        "adaptive_computed_torque",
        &[],
        &paper,
        &LawOptions::default(),
    )
    .unwrap();
    let mut adaptive_base =
        control::build_with("adaptive_computed_torque", &[("sigma", 2.0)], &paper, &base).unwrap();
    let mut est = vec![0.0; n * adaptive_base.state_len()];

    let mut g = c.benchmark_group("sim");
    g.throughput(Throughput::Elements(steps as u64));
    for (name, continuous, law) in [
        ("cycle_4khz_rigid_sampled", false, 0),
        ("cycle_4khz_rigid_continuous", true, 0),
        ("cycle_4khz_rigid_sampled_adaptive", false, 1),
        ("cycle_4khz_rigid_sampled_adaptive_base", false, 2),
    ] {
        let mut cfg = SimConfig::new(1.0 / rate, steps);
        cfg.continuous = continuous;
        cfg.actuator = ActuatorConfig::limited(model.params.limits.torque_max);
        g.bench_function(name, |b| {
            b.iter(|| {
                let [th, thd, thr, thdr, thddr, tau, pose, posed, posr] = &mut bufs[..] else {
                    unreachable!()
                };
                let law: &mut dyn ControlLaw = match law {
                    0 => &mut ctrl,
                    1 => &mut adaptive,
                    _ => &mut adaptive_base,
                };
                let width = law.state_len();
                let mut log = SimLog {
                    t: &mut t,
                    theta: th,
                    theta_dot: thd,
                    theta_d: thr,
                    theta_dot_d: thdr,
                    theta_ddot_d: thddr,
                    tau,
                    pose,
                    pose_dot: posed,
                    pose_d: posr,
                    law_state: &mut est[..n * width],
                };
                simulate(
                    &model,
                    &mut plant,
                    law,
                    black_box(&reference),
                    &cfg,
                    &mut log,
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
