//! Sizes a caller sets are bounded by the memory they would take and refused, with the size
//! in the message, before anything is allocated: the time-optimal pieces' grid and
//! refinement, a batch run's log.

use std::sync::atomic::AtomicBool;

use nalgebra::Vector4;
use schoenflies::control::{Compensation, ControllerModel};
use schoenflies::sim::{simulate_batch, BatchOptions, LawSpec, RunSpec, SimConfig, TaskSpacePlant};
use schoenflies::topp::{
    time_optimal_piece, PathTable, PieceModel, Refinement, ToppLimits, MAX_GRID_POINTS,
};
use schoenflies::{Error, Friction, MassModel, Model, RigidOptions, RobotParams};

/// A straight cycloidal motion of 0.2 m over 1 s through home, sampled at `n` points.
fn table(m: &Model, n: usize) -> PathTable {
    let two_pi = 2.0 * std::f64::consts::PI;
    let dir = Vector4::new(0.8, 0.0, 0.6, 0.0);
    let t: Vec<f64> = (0..n).map(|k| k as f64 / (n - 1) as f64).collect();
    let d = |tt: f64| 0.2 * (tt - (two_pi * tt).sin() / two_pi) - 0.1;
    let dd = |tt: f64| 0.2 * (1.0 - (two_pi * tt).cos());
    let ddd = |tt: f64| 0.2 * two_pi * (two_pi * tt).sin();
    let pose: Vec<_> = t.iter().map(|&tt| m.home + dir * d(tt)).collect();
    let vel: Vec<_> = t.iter().map(|&tt| dir * dd(tt)).collect();
    let acc: Vec<_> = t.iter().map(|&tt| dir * ddd(tt)).collect();
    PathTable::new(t, pose, vel.clone(), acc.clone(), vel, acc, 0.1).unwrap()
}

fn parameter(e: &Error) -> (&'static str, f64) {
    match e {
        Error::Parameter { key, value, .. } => (key, *value),
        other => panic!("not a parameter error: {other}"),
    }
}

#[test]
fn time_optimal_piece_sizes_are_bounded_before_allocating() {
    let m = Model::new(RobotParams::prototype()).unwrap();
    let (mm, fr) = (
        MassModel::rigid(&m, RigidOptions::default()),
        Friction::from_params(&m.params.friction, 0.0),
    );
    let piece = PieceModel {
        model: &m,
        mass: &mm,
        friction: &fr,
        mode: m.params.mode,
    };
    let tab = table(&m, 201);
    let lim = ToppLimits {
        torque: Vector4::repeat(40.0),
        speed: Vector4::repeat(f64::INFINITY),
    };
    let ok = Refinement::default();
    // A grid of 10^12 points (0.7 PB) and a usize::MAX one: refused by size, not attempted.
    for grid in [1_000_000_000_000, usize::MAX] {
        let e = time_optimal_piece(&tab, piece, &[], &lim, grid, &ok).unwrap_err();
        assert_eq!(parameter(&e.error), ("grid", grid as f64));
        let msg = e.to_string();
        assert!(msg.contains("more than 1000000 grid points"), "{msg}");
        assert!(msg.contains("bytes"), "{msg}");
    }
    let levels = Refinement {
        levels: usize::MAX,
        ..ok
    };
    let e = time_optimal_piece(&tab, piece, &[], &lim, 300, &levels).unwrap_err();
    assert_eq!(parameter(&e.error).0, "refine.levels");
    let factor = Refinement {
        factor: 1 << 40,
        ..ok
    };
    let e = time_optimal_piece(&tab, piece, &[], &lim, 300, &factor).unwrap_err();
    assert_eq!(parameter(&e.error), ("refine.factor", (1u64 << 40) as f64));
    // A refinement that would split every interval of a 25,000-point locating grid into 1024
    // parts (tol 0: every interval is "off the limit"): refused at the size it would reach.
    let split_all = Refinement {
        factor: 1024,
        tol: 0.0,
        ..ok
    };
    let e = time_optimal_piece(&tab, piece, &[], &lim, 100_000, &split_all).unwrap_err();
    let (key, size) = parameter(&e.error);
    assert_eq!(key, "refine");
    assert!(size > MAX_GRID_POINTS as f64, "{size}");
    assert!(e.to_string().contains("more than 1000000 points"), "{e}");
    // At the bounds' own values the options are accepted.
    time_optimal_piece(&tab, piece, &[], &lim, 300, &ok).unwrap();
}

#[test]
fn a_batch_run_longer_than_the_log_limit_is_refused_before_allocating() {
    let m = Model::new(RobotParams::prototype()).unwrap();
    let plant = TaskSpacePlant::new(
        &m,
        MassModel::rigid(&m, RigidOptions::default()),
        Friction::none(),
        1,
    )
    .unwrap();
    let law = LawSpec {
        name: "computed_torque".into(),
        gains: vec![
            ("kp".into(), 955.0),
            ("kd".into(), 1000.0),
            ("lam".into(), 0.5),
        ],
        model: ControllerModel::new(&m, None, true, Compensation::Params).unwrap(),
        options: Default::default(),
    };
    let run = |steps: usize| RunSpec {
        plant: plant.clone(),
        law: law.clone(),
        reference: 0,
        config: SimConfig::new(1e-9, steps),
        metrics_cycle: None,
    };
    let cancel = AtomicBool::new(false);
    // 10^12 steps (296 TB of log) and usize::MAX: refused by size, before the reference
    // (the batch has none) is even looked at.
    for steps in [1_000_000_000_000, usize::MAX] {
        let e = simulate_batch(
            &[],
            &[run(10), run(steps)],
            &BatchOptions::default(),
            &cancel,
        )
        .unwrap_err();
        assert_eq!(parameter(&e), ("steps", steps as f64));
        let msg = e.to_string();
        assert!(
            msg.contains("more than 10000000 samples") && msg.contains("bytes"),
            "{msg}"
        );
    }
    // Within the limit, the next check speaks: the missing reference.
    let e = simulate_batch(&[], &[run(9_999_999)], &BatchOptions::default(), &cancel).unwrap_err();
    assert_eq!(parameter(&e).0, "reference");
}
