//! Adaptive computed torque on a simulated run: the Lyapunov function of the passivity proof,
//! `V = 1/2 s^T M s + 1/2 pi~^T Gamma^-1 pi~`, does not increase (continuous-time idealisation:
//! the law at every integrator stage, a short period, exact sensors, the plant the regressor's
//! model with no friction mismatch), and the logged law state is the estimate the law holds.

use std::f64::consts::TAU;

use nalgebra::Vector4;
use schoenflies::control::{
    resolve_gains, AdaptiveComputedTorque, Compensation, ControllerModel, LawOptions, LAWS,
};
use schoenflies::sim::{simulate, CartesianReference, SimConfig, SimLog, TaskSpacePlant};
use schoenflies::{Configuration, Friction, MassModel, Model, RobotParams};

/// A closed cycle around home (period 0.5 s, 150 mm in x, 25 mm in z, 0.2 rad in phi).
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

#[test]
fn the_lyapunov_function_does_not_increase() {
    let model = Model::new(RobotParams::prototype()).unwrap();
    // The truth in the law's parameterisation: a 2 kg part whose yaw inertia scales with its
    // mass (the rule of a scheduled payload, which the law's payload column follows).
    let truth = Model::new(schoenflies::dynamics::payload::scheduled_params(
        &model.params,
        2.0,
    ))
    .unwrap();
    let plant_mass = MassModel::rigid(&truth, Default::default());
    let mut plant = TaskSpacePlant::new(&truth, plant_mass, Friction::none(), 1).unwrap();
    // The controller believes 1 kg; no friction anywhere.
    let cm = ControllerModel::new(&model, None, true, Compensation::None).unwrap();
    let spec = LAWS
        .iter()
        .find(|s| s.name == "adaptive_computed_torque")
        .unwrap();
    let g = resolve_gains(spec, &[("gamma", 2000.0), ("lam", 0.0)], &cm).unwrap();
    let mut law = AdaptiveComputedTorque::new(&g, &cm, &LawOptions::default()).unwrap();
    let gamma = law.gamma()[0];
    let lam = law.lambda_s();

    let (dt, duration) = (2e-4, 1.0);
    let n_ref = (duration / dt) as usize + 1;
    let (mut p, mut v, mut a) = (vec![], vec![], vec![]);
    for k in 0..n_ref {
        let [x, y, z] = cycle(&model, k as f64 * dt);
        p.extend_from_slice(x.as_slice());
        v.extend_from_slice(y.as_slice());
        a.extend_from_slice(z.as_slice());
    }
    let reference = CartesianReference::new(0.0, dt, &p, &v, &a).unwrap();
    let mut cfg = SimConfig::new(dt, (duration / dt) as usize);
    cfg.continuous = true;
    // Start 1 mm off in x: s is not zero at the start.
    cfg.initial_offset = Vector4::new(1e-3, 0.0, 0.0, 0.0);
    let n = cfg.steps + 1;
    let z = || vec![0.0; 4 * n];
    let (mut theta, mut theta_dot, mut theta_d, mut theta_dot_d) = (z(), z(), z(), z());
    let (mut theta_ddot_d, mut tau, mut pose, mut pose_dot, mut pose_d) = (z(), z(), z(), z(), z());
    let mut t = vec![0.0; n];
    let mut est = vec![0.0; n];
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
        law_state: &mut est,
    };
    simulate(&truth, &mut plant, &mut law, &reference, &cfg, &mut log).unwrap();
    // The last logged value is the law's estimate at the end.
    assert_eq!(est[n - 1], law.estimate()[0]);
    assert!(est.iter().all(|x| x.is_finite()));

    let row = |b: &[f64], k: usize| Vector4::from_column_slice(&b[4 * k..4 * k + 4]);
    let lyapunov: Vec<f64> = (0..n)
        .map(|k| {
            let (th, w) = (row(&theta, k), row(&theta_dot, k));
            let e = th - row(&theta_d, k);
            let s = (w - row(&theta_dot_d, k)) + lam * e;
            let c = Configuration::new(&truth, &row(&pose, k), &th).unwrap();
            let m = truth.dynamics_terms(&plant_mass, &c, &Vector4::zeros()).m;
            let dp = est[k] - 2.0;
            0.5 * s.dot(&(m * s)) + 0.5 * dp * dp / gamma
        })
        .collect();
    let v0 = lyapunov[0];
    assert!(v0 > 0.0);
    // Non-increasing sample to sample, to the O(T) of holding the estimate over a period.
    let mut worst = 0.0f64;
    for k in 1..n {
        worst = worst.max(lyapunov[k] - lyapunov[k - 1]);
    }
    assert!(
        worst <= 1e-6 * v0,
        "V grew by {worst:e} in one sample (V(0) = {v0:e})"
    );
    // And it falls: the estimate converges toward the truth, s toward 0.
    assert!(
        lyapunov[n - 1] < 0.5 * v0,
        "V {v0:e} -> {:e}",
        lyapunov[n - 1]
    );
    assert!((est[n - 1] - 2.0).abs() < (est[0] - 2.0).abs());
}
