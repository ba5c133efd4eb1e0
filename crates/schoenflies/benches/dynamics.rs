//! Dynamics benchmarks (single thread): `M`, `C theta_dot`, `G` of the lumped and rigid
//! models, inverse and forward dynamics, at a generic moving state near `home`; the regressor
//! `Y` (24 columns) and the Slotine-Li reference regressor `Y_r` (all 24 columns; the one
//! payload column; 16 mass columns) at a configuration already built.
//! Run: `cargo bench -p schoenflies --bench dynamics`. Results: `docs/benchmarks.md`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;
use schoenflies::dynamics::regressor::{Regressor, RegressorRow};
use schoenflies::{Configuration, Friction, MassModel, Model, RigidOptions, RobotParams};

fn bench(c: &mut Criterion) {
    let model = Model::new(RobotParams::prototype()).unwrap();
    let pose = model.home + Vector4::new(0.04, -0.02, 0.03, 0.4);
    let theta = model.inverse_kinematics(&pose, model.params.mode).unwrap();
    let theta_dot = Vector4::new(1.5, -2.0, 0.7, 1.1);
    let theta_ddot = Vector4::new(20.0, -10.0, 5.0, 30.0);
    let lumped = MassModel::lumped(&model);
    let rigid = MassModel::rigid(&model, RigidOptions::default());
    let friction = Friction::from_params(&model.params.friction, 0.5);
    let tau = model.inverse_dynamics(
        &rigid,
        &friction,
        &Configuration::from_consistent(&model, &pose, &theta).unwrap(),
        &theta_dot,
        &theta_ddot,
    );

    let mut g = c.benchmark_group("dynamics");
    // The kinematic part every call pays: loop geometry + J_x, J_x^-1, J (with singularity checks).
    g.bench_function("geometry_and_jacobians", |b| {
        b.iter(|| {
            let geo = model.loop_geometry(black_box(&pose), black_box(&theta));
            model.jacobians_of(&geo, black_box(&pose)).unwrap()
        })
    });
    g.bench_function("terms_lumped", |b| {
        b.iter(|| {
            model.dynamics_terms(
                black_box(&lumped),
                &Configuration::from_consistent(&model, black_box(&pose), black_box(&theta))
                    .unwrap(),
                black_box(&theta_dot),
            )
        })
    });
    g.bench_function("terms_rigid", |b| {
        b.iter(|| {
            model.dynamics_terms(
                black_box(&rigid),
                &Configuration::from_consistent(&model, black_box(&pose), black_box(&theta))
                    .unwrap(),
                black_box(&theta_dot),
            )
        })
    });
    g.bench_function("inverse_dynamics_rigid_friction", |b| {
        b.iter(|| {
            model.inverse_dynamics(
                black_box(&rigid),
                black_box(&friction),
                &Configuration::from_consistent(&model, black_box(&pose), black_box(&theta))
                    .unwrap(),
                black_box(&theta_dot),
                black_box(&theta_ddot),
            )
        })
    });
    g.bench_function("forward_dynamics_rigid_friction", |b| {
        b.iter(|| {
            model
                .forward_dynamics(
                    black_box(&rigid),
                    black_box(&friction),
                    &Configuration::from_consistent(&model, black_box(&pose), black_box(&theta))
                        .unwrap(),
                    black_box(&theta_dot),
                    black_box(&tau),
                )
                .unwrap()
        })
    });
    g.bench_function("forward_dynamics_lumped", |b| {
        b.iter(|| {
            model
                .forward_dynamics(
                    black_box(&lumped),
                    black_box(&Friction::none()),
                    &Configuration::from_consistent(&model, black_box(&pose), black_box(&theta))
                        .unwrap(),
                    black_box(&theta_dot),
                    black_box(&tau),
                )
                .unwrap()
        })
    });
    let cfg = Configuration::from_consistent(&model, &pose, &theta).unwrap();
    let reg = Regressor::new(&model, RigidOptions::default());
    let qd_r = theta_dot * 0.9;
    g.bench_function("regressor_row_24", |b| {
        b.iter(|| {
            reg.row_at(
                black_box(&cfg),
                black_box(&theta_dot),
                black_box(&theta_ddot),
            )
        })
    });
    let all: Vec<usize> = (0..24).collect();
    for (name, cols) in [
        ("reference_regressor_24", &all[..]),
        ("reference_regressor_payload", &[14][..]),
        ("reference_regressor_16_masses", &all[..16]),
    ] {
        g.bench_function(name, |b| {
            let mut y = RegressorRow::zeros();
            b.iter(|| {
                reg.reference_columns_at(
                    black_box(&cfg),
                    black_box(&theta_dot),
                    black_box(&qd_r),
                    black_box(&theta_ddot),
                    cols,
                    &mut y,
                );
                black_box(&y);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
