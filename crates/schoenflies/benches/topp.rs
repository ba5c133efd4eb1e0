//! Time-optimal parameterisation (`schoenflies::topp`), single thread: the path dynamics of
//! one grid point, and a whole stroke-like path (a 120 mm-radius half circle in the x-z
//! plane, 2000 grid points + 1999 interval middles, rigid model + friction, 80 N m limits):
//! the path dynamics of every point, and the TOPP-RA passes on them; and the whole timing of
//! that half circle as one piece (`time_optimal_piece`: its path table of 2001 nodes, a
//! 1000-point grid refined at the switches, every solve).
//! Run: `cargo bench -p schoenflies --bench topp`. Results: `docs/benchmarks.md`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;
use schoenflies::topp::{
    time_optimal, time_optimal_piece, PathPoint, PathTable, PieceModel, Refinement, ToppLimits,
};
use schoenflies::{Friction, MassModel, Model, RigidOptions, RobotParams};

const N: usize = 2000;
const R: f64 = 0.12;

fn arc(s: f64, p0: &Vector4<f64>) -> [Vector4<f64>; 3] {
    let a = s / R;
    [
        p0 + Vector4::new(-R * a.cos(), 0.0, R * a.sin(), 0.0),
        Vector4::new(a.sin(), 0.0, a.cos(), 0.0),
        Vector4::new(a.cos() / R, 0.0, -a.sin() / R, 0.0),
    ]
}

fn bench(c: &mut Criterion) {
    let model = Model::new(RobotParams::prototype()).unwrap();
    let mm = MassModel::rigid(&model, RigidOptions::default());
    let fr = Friction::from_params(&model.params.friction, 0.0);
    let mode = model.params.mode;
    let home = model.home;
    let length = std::f64::consts::PI * R;
    let s_all: Vec<f64> = (0..2 * N - 1)
        .map(|k| length * k as f64 / (2 * N - 2) as f64)
        .collect();
    let points = |s_all: &[f64]| -> (Vec<f64>, Vec<PathPoint>, Vec<PathPoint>) {
        let (mut s, mut grid, mut mid) = (Vec::new(), Vec::new(), Vec::new());
        for (k, &sk) in s_all.iter().enumerate() {
            let g = arc(sk, &home);
            let p = model
                .path_point(&mm, &fr, &g[0], &g[1], &g[2], mode)
                .unwrap();
            if k % 2 == 0 {
                s.push(sk);
                grid.push(p);
            } else {
                mid.push(p);
            }
        }
        (s, grid, mid)
    };
    let (s, grid, mid) = points(&s_all);
    let limits = ToppLimits {
        torque: Vector4::repeat(80.0),
        speed: Vector4::repeat(f64::INFINITY),
    };
    let g0 = arc(0.3 * length, &home);
    let mut g = c.benchmark_group("topp");
    g.bench_function("path_point", |b| {
        b.iter(|| {
            model
                .path_point(&mm, &fr, black_box(&g0[0]), &g0[1], &g0[2], mode)
                .unwrap()
        })
    });
    g.bench_function("path_points_3999", |b| b.iter(|| points(black_box(&s_all))));
    g.bench_function("time_optimal_2000", |b| {
        b.iter(|| time_optimal(black_box(&s), &grid, &mid, &limits, 0.0, 0.0).unwrap())
    });
    // The half circle followed rest to rest with a cycloidal law over 0.2 s, as a table.
    let nodes = 2001;
    let two_pi = 2.0 * std::f64::consts::PI;
    let (mut t, mut pose, mut vel, mut acc) = (vec![], vec![], vec![], vec![]);
    for k in 0..nodes {
        let tt = 0.2 * k as f64 / (nodes - 1) as f64;
        let tau = tt / 0.2;
        let q = length * (tau - (two_pi * tau).sin() / two_pi);
        let qd = length * (1.0 - (two_pi * tau).cos()) / 0.2;
        let qdd = length * two_pi * (two_pi * tau).sin() / 0.04;
        let g = arc(q, &home);
        t.push(tt);
        pose.push(g[0]);
        vel.push(g[1] * qd);
        acc.push(g[1] * qdd + g[2] * (qd * qd));
    }
    let table = PathTable::new(t, pose, vel.clone(), acc.clone(), vel, acc, 0.1).unwrap();
    let piece = PieceModel {
        model: &model,
        mass: &mm,
        friction: &fr,
        mode,
    };
    let refine = Refinement::default();
    g.bench_function("piece_1000_refined", |b| {
        b.iter(|| {
            time_optimal_piece(black_box(&table), piece, &[], &limits, 1000, &refine).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
