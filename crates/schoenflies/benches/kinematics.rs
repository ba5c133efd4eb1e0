//! Kinematics benchmarks (single thread): IK per pose, Jacobians + bias, FK.
//! Targets (issue #2): IK <= 100 ns, Jacobians + bias <= 200 ns, FK <= 1 us.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;
use schoenflies::{Model, RobotParams};
use std::hint::black_box;

fn poses(m: &Model) -> Vec<Vector4<f64>> {
    // A spread of poses over the test cycle's region (deterministic).
    (0..64)
        .map(|k| {
            let s = k as f64 / 64.0;
            m.home
                + Vector4::new(
                    0.15 * (std::f64::consts::TAU * s).sin(),
                    0.05 * (12.57 * s).cos(),
                    0.025 * (18.85 * s).sin(),
                    1.0 * (std::f64::consts::TAU * s).cos(),
                )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let m = Model::new(RobotParams::prototype()).unwrap();
    let ps = poses(&m);
    let mode = m.params.mode;
    let thetas: Vec<_> = ps
        .iter()
        .map(|p| m.inverse_kinematics(p, mode).unwrap())
        .collect();
    let td = Vector4::new(1.0, -2.0, 0.5, 1.5);

    let mut k = 0usize;
    c.bench_function("inverse_kinematics", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            black_box(m.inverse_kinematics(black_box(&ps[k]), mode).unwrap())
        })
    });
    c.bench_function("jacobians_and_bias", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let geo = m.loop_geometry(black_box(&ps[k]), &thetas[k]);
            let jac = m.jacobians_of(&geo, &ps[k]).unwrap();
            let pd = jac.j * td;
            black_box((jac, m.bias(&geo, &td, &pd)))
        })
    });
    c.bench_function("forward_kinematics_default_start", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            black_box(
                m.forward_kinematics(black_box(&thetas[k]), None, mode)
                    .unwrap(),
            )
        })
    });
    c.bench_function("forward_kinematics_warm_start", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let guess = ps[(k + 1) & 63] * 0.02 + ps[k] * 0.98;
            black_box(
                m.forward_kinematics(black_box(&thetas[k]), Some(&guess), mode)
                    .unwrap(),
            )
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
