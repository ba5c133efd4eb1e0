//! One piece of a sampled path timed in one call (`schoenflies::topp::time_optimal_piece`):
//! the refined timing against the limits at every grid and check point and against a
//! uniform-grid solve of the same path, serial and parallel pieces identical, and a path
//! that crosses a parallel singularity between grid points reported where a dense scan of
//! `det J_x` (through the model's own Jacobians) finds the crossing.

use nalgebra::Vector4;
use schoenflies::topp::{
    time_optimal, time_optimal_piece, time_optimal_pieces, PathTable, PieceModel, Refinement,
    ToppLimits,
};
use schoenflies::{Error, Friction, MassModel, Model, RigidOptions, RobotParams, SingularityKind};

/// `p0 + dir * d(t)` with a cycloidal `d` from 0 to `len` over `[0, 1]` s: the table of it.
fn straight(p0: Vector4<f64>, dir: Vector4<f64>, len: f64, n: usize) -> PathTable {
    let two_pi = 2.0 * std::f64::consts::PI;
    let t: Vec<f64> = (0..n).map(|k| k as f64 / (n - 1) as f64).collect();
    let d = |tt: f64| len * (tt - (two_pi * tt).sin() / two_pi);
    let dd = |tt: f64| len * (1.0 - (two_pi * tt).cos());
    let ddd = |tt: f64| len * two_pi * (two_pi * tt).sin();
    let pose = t.iter().map(|&tt| p0 + dir * d(tt)).collect::<Vec<_>>();
    let vel = t.iter().map(|&tt| dir * dd(tt)).collect::<Vec<_>>();
    let acc = t.iter().map(|&tt| dir * ddd(tt)).collect::<Vec<_>>();
    PathTable::new(t, pose, vel.clone(), acc.clone(), vel, acc, 0.1).unwrap()
}

struct Setup {
    model: Model,
    mm: MassModel,
    fr: Friction,
}

impl Setup {
    fn new() -> Setup {
        let model = Model::new(RobotParams::prototype()).unwrap();
        let mm = MassModel::rigid(&model, RigidOptions::default());
        let fr = Friction::from_params(&model.params.friction, 0.0);
        Setup { model, mm, fr }
    }
    fn piece(&self) -> PieceModel<'_> {
        PieceModel {
            model: &self.model,
            mass: &self.mm,
            friction: &self.fr,
            mode: self.model.params.mode,
        }
    }
}

fn limits(t: f64) -> ToppLimits {
    ToppLimits {
        torque: Vector4::repeat(t),
        speed: Vector4::repeat(f64::INFINITY),
    }
}

#[test]
fn refined_piece_is_within_the_limits_and_agrees_with_a_uniform_grid() {
    let su = Setup::new();
    let home = su.model.home;
    let dir = Vector4::new(0.8, 0.0, 0.6, 0.0);
    let tab = straight(home - dir * 0.1, dir, 0.2, 2001);
    let lim = limits(40.0);
    let res = time_optimal_piece(&tab, su.piece(), &[], &lim, 300, &Refinement::default()).unwrap();
    let prof = &res.profile;
    assert!(
        prof.torque_ratio.amax() <= 1.0 + 1e-6,
        "{}",
        prof.torque_ratio
    );
    assert_eq!(res.points.len(), prof.s.len());
    assert_eq!(res.t_source.len(), 2 * prof.s.len() - 1);
    assert!((prof.s[prof.s.len() - 1] - tab.length()).abs() < 1e-12);
    // The same path on a uniform grid of 1200 points, evaluated independently point by point.
    let n = 1200;
    let s: Vec<f64> = (0..n)
        .map(|k| tab.length() * k as f64 / (n - 1) as f64)
        .collect();
    let point = |sg: f64| {
        let (_, p, ps, pss) = tab.at(sg);
        su.model
            .path_point(&su.mm, &su.fr, &p, &ps, &pss, su.model.params.mode)
            .unwrap()
    };
    let pts: Vec<_> = s.iter().map(|&sg| point(sg)).collect();
    let mid: Vec<_> = s.windows(2).map(|w| point(0.5 * (w[0] + w[1]))).collect();
    let uni = time_optimal(&s, &pts, &mid, &lim, 0.0, 0.0).unwrap();
    let (a, b) = (prof.duration(), uni.duration());
    assert!((a - b).abs() < 2e-3 * b, "refined {a} s, uniform {b} s");
    // Times of the given trajectory increase along the grid.
    assert!(res.t_source.windows(2).all(|w| w[1] > w[0]));
}

#[test]
fn parallel_pieces_equal_serial_ones() {
    let su = Setup::new();
    let home = su.model.home;
    let a = straight(home, Vector4::new(1.0, 0.0, 0.0, 0.0), 0.1, 1001);
    let b = straight(home, Vector4::new(0.0, 0.6, 0.8, 0.0), 0.08, 1001);
    let pieces = [(&a, &[][..]), (&b, &[][..]), (&a, &[][..])];
    let lim = limits(60.0);
    let r = Refinement::default();
    let serial = time_optimal_pieces(&pieces, su.piece(), &lim, 200, &r, 1);
    let parallel = time_optimal_pieces(&pieces, su.piece(), &lim, 200, &r, 2);
    for (x, y) in serial.iter().zip(&parallel) {
        let (x, y) = (x.as_ref().unwrap(), y.as_ref().unwrap());
        assert_eq!(x.profile, y.profile);
    }
}

#[test]
fn a_parallel_singularity_between_grid_points_is_found_and_placed() {
    let su = Setup::new();
    let home = su.model.home;
    let down = Vector4::new(0.0, 0.0, -1.0, 0.0);
    // From home straight down 0.295 m: reachable all the way, det J_x changes sign near
    // 0.29 m (the grid points need not come within the threshold of it).
    let tab = straight(home, down, 0.295, 2001);
    // Reference: the sign change of det J_x along the line (the model's singularity
    // measures, which never fail), bisected.
    let det = |d: f64| {
        let pose = home + down * d;
        let theta = su
            .model
            .inverse_kinematics(&pose, su.model.params.mode)
            .unwrap();
        su.model
            .singularity_measures(&su.model.loop_geometry(&pose, &theta))
            .det_jx
    };
    let d0 = det(0.0);
    let mut lo = 0.0f64;
    while det(lo + 1e-3) * d0 > 0.0 {
        lo += 1e-3;
        assert!(lo < 0.295, "no crossing on the line");
    }
    let mut hi = lo + 1e-3;
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if det(m) * d0 > 0.0 {
            lo = m;
        } else {
            hi = m;
        }
    }
    let e = time_optimal_piece(
        &tab,
        su.piece(),
        &[],
        &limits(80.0),
        200,
        &Refinement::default(),
    )
    .unwrap_err();
    match e.error {
        Error::Singular {
            kind: SingularityKind::Parallel,
            ..
        } => {}
        other => panic!("expected a parallel singularity, got {other}"),
    }
    let place = e.place.expect("the place on the path");
    assert!((place.s - lo).abs() < 1e-5, "{} vs {lo}", place.s);
    assert!(place.time > 0.0 && place.time < 1.0);
}
