//! The regressor `tau = Y pi` against independent references: the rigid inverse dynamics with
//! friction (1e-12), the power balance `theta_dot . Y pi = d(T + V)/dt + theta_dot . f` with
//! `T + V` from `Model::energy` (finite differences), per-limb linearity (a robot whose limbs
//! differ), and the batch against single rows with its errors.

use nalgebra::Vector4;
use proptest::prelude::*;
use schoenflies::dynamics::regressor::{Regressor, N_PARAMS, PARAMETER_NAMES, PARAMETER_UNITS};
use schoenflies::{
    Configuration, DistalModel, Error, Friction, MassModel, Model, RigidOptions, RobotParams,
};

fn model_with(p: RobotParams) -> Model {
    Model::new(p).unwrap()
}

/// Both robot files: the screw (Heli4-type) prototype and the I4L-type one.
fn robots() -> [RobotParams; 2] {
    [RobotParams::prototype(), RobotParams::i4l()]
}

/// A robot unlike `base` in every mass and friction.
fn other_robot(base: RobotParams) -> RobotParams {
    let mut p = base;
    p.mass.arm_mass = 0.23;
    p.mass.arm_inertia = 0.0061;
    p.mass.arm_com = 0.14;
    p.mass.rotor_inertia = 3.0e-4;
    p.mass.distal_mass = 0.2;
    p.mass.slider_mass = 0.17;
    p.mass.carrier_mass = 0.08;
    p.mass.ee_mass = 0.11;
    p.mass.payload = 0.45;
    p.mass.ee_inertia = 1.0e-4;
    p.mass.payload_inertia = 7.0e-4;
    p.friction.viscous = [0.03, 0.05, 0.01, 0.07];
    p.friction.coulomb = [0.1, 0.3, 0.25, 0.05];
    p.friction.velocity_scale = 0.1;
    p
}

fn state(m: &Model, u: [f64; 4]) -> (Vector4<f64>, Vector4<f64>) {
    let pose = m.home + Vector4::new(0.12 * u[0], 0.06 * u[1], 0.08 * u[2], 1.0 * u[3]);
    let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
    (pose, theta)
}

#[test]
fn names_units_and_parameters_line_up() {
    assert_eq!(PARAMETER_NAMES.len(), N_PARAMS);
    assert_eq!(PARAMETER_UNITS.len(), N_PARAMS);
    let p = RobotParams::prototype();
    let pi = Regressor::parameters(&p);
    let at = |n: &str| pi[PARAMETER_NAMES.iter().position(|x| *x == n).unwrap()];
    assert_eq!(at("arm_inertia_3"), 0.0035 + 1.0e-4);
    assert!((at("arm_moment_2") - 0.16 * 0.12).abs() < 1e-15);
    assert_eq!(at("distal_mass_4"), 0.126);
    assert_eq!(at("ee_payload_mass"), 1.05);
    assert_eq!(at("ee_payload_inertia"), 4.0e-5 + 4.2e-4);
    assert_eq!(at("coulomb_1"), 0.2);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// `Y pi` equals the rigid inverse dynamics with friction, both distal models, two robots.
    #[test]
    fn y_pi_is_inverse_dynamics(
        u in prop::array::uniform4(-1.0f64..1.0),
        w in prop::array::uniform4(-4.0f64..4.0),
        a in prop::array::uniform4(-60.0f64..60.0),
        robot in 0usize..2,
        other in any::<bool>(),
        rod in any::<bool>(),
    ) {
        let base = robots()[robot];
        let p = if other { other_robot(base) } else { base };
        let m = model_with(p);
        let opts = RigidOptions {
            distal: if rod { DistalModel::SlenderRod } else { DistalModel::EndMasses },
        };
        let reg = Regressor::new(&m, opts);
        let (pose, theta) = state(&m, u);
        let (w, a) = (Vector4::from(w), Vector4::from(a));
        let y = reg.row(&pose, &theta, &w, &a).unwrap();
        let tau = y * Regressor::parameters(&p);
        let cfg = Configuration::new(&m, &pose, &theta).unwrap();
        let want = m.inverse_dynamics(
            &MassModel::rigid(&m, opts),
            &Friction::from_params(&p.friction, 0.0),
            &cfg,
            &w,
            &a,
        );
        prop_assert!((tau - want).amax() <= 1e-12 * want.amax().max(1.0), "{} vs {}", tau, want);
    }

    /// Limbs with different parameters: the per-limb columns add up to the sum of the
    /// per-limb mass models (each limb's share assembled on its own).
    #[test]
    fn per_limb_columns_superpose(
        u in prop::array::uniform4(-1.0f64..1.0),
        w in prop::array::uniform4(-4.0f64..4.0),
        a in prop::array::uniform4(-60.0f64..60.0),
        limb in 0usize..4,
        robot in 0usize..2,
    ) {
        let p = robots()[robot];
        let m = model_with(p);
        let reg = Regressor::new(&m, RigidOptions::default());
        let (pose, theta) = state(&m, u);
        let (w, a) = (Vector4::from(w), Vector4::from(a));
        let y = reg.row(&pose, &theta, &w, &a).unwrap();
        // Add 0.01 kg m^2 about limb `limb`'s axis and 0.05 kg at its elbow: the elbow mass is
        // 0.05 b^2 of inertia and 0.05 b of first moment.
        let b = p.geometry.b;
        let mut pi = Regressor::parameters(&p);
        pi[limb] += 0.01 + 0.05 * b * b;
        pi[4 + limb] += 0.05 * b;
        let mut mm = MassModel::rigid(&m, RigidOptions::default());
        mm.axis_inertia[limb] += 0.01;
        mm.elbow_mass[limb] += 0.05;
        let mm = mm.refresh(&m.platform);
        let cfg = Configuration::new(&m, &pose, &theta).unwrap();
        let want = m.inverse_dynamics(&mm, &Friction::from_params(&p.friction, 0.0), &cfg, &w, &a);
        let tau = y * pi;
        prop_assert!((tau - want).amax() <= 1e-12 * want.amax().max(1.0), "{} vs {}", tau, want);
    }
}

/// A smooth pose path through the workspace and its derivatives (closed form).
fn path(m: &Model, t: f64) -> [Vector4<f64>; 3] {
    let (a, wv) = (
        Vector4::new(0.08, 0.04, 0.05, 0.8),
        Vector4::new(3.0, 5.0, 7.0, 4.0),
    );
    let p = m.home + a.component_mul(&wv.map(|w| (w * t).sin()));
    let v = a.component_mul(&wv.map(|w| w * (w * t).cos()));
    let acc = -a.component_mul(&wv.map(|w| w * w * (w * t).sin()));
    [p, v, acc]
}

#[test]
fn power_balance_against_energy() {
    // theta_dot . (Y pi) = d(T + V)/dt + theta_dot . f, with T + V from Model::energy.
    for p in robots().map(other_robot) {
        power_balance_of(p);
    }
}

fn power_balance_of(p: RobotParams) {
    let m = model_with(p);
    for opts in [
        RigidOptions::default(),
        RigidOptions {
            distal: DistalModel::EndMasses,
        },
    ] {
        let reg = Regressor::new(&m, opts);
        let mm = MassModel::rigid(&m, opts);
        let fr = Friction::from_params(&p.friction, 0.0);
        let pi = Regressor::parameters(&p);
        let js = |t: f64| {
            let [x, v, a] = path(&m, t);
            let [th, thd, thdd] = m.joint_reference(&x, &v, &a, m.params.mode).unwrap();
            (x, th, thd, thdd)
        };
        let energy = |t: f64| {
            let (x, th, thd, _) = js(t);
            let cfg = Configuration::new(&m, &x, &th).unwrap();
            let (tk, v) = m.energy(&mm, &cfg, &thd);
            tk + v
        };
        for k in 0..12 {
            let t = 0.037 * k as f64;
            let (x, th, thd, thdd) = js(t);
            let tau = reg.row(&x, &th, &thd, &thdd).unwrap() * pi;
            let h = 1e-4;
            // Fourth-order central difference.
            let de = (energy(t - 2.0 * h) - 8.0 * energy(t - h) + 8.0 * energy(t + h)
                - energy(t + 2.0 * h))
                / (12.0 * h);
            let power = thd.dot(&tau) - thd.dot(&fr.torque(&th, &thd));
            let scale = thd.norm() * tau.norm();
            assert!(
                (power - de).abs() <= 1e-8 * scale,
                "t = {t}: power {power} W vs dE/dt {de} W"
            );
        }
    }
}

#[test]
fn batch_matches_rows_and_names_bad_samples() {
    for p in robots().map(other_robot) {
        batch_of(p);
    }
}

fn batch_of(p: RobotParams) {
    let m = model_with(p);
    let reg = Regressor::new(&m, RigidOptions::default());
    let n = 20;
    let (mut th, mut thd, mut thdd) = (vec![0.0; 4 * n], vec![0.0; 4 * n], vec![0.0; 4 * n]);
    let mut poses = vec![];
    for k in 0..n {
        let [x, v, a] = path(&m, 0.01 * k as f64);
        let [q, qd, qdd] = m.joint_reference(&x, &v, &a, m.params.mode).unwrap();
        th[4 * k..4 * k + 4].copy_from_slice(q.as_slice());
        thd[4 * k..4 * k + 4].copy_from_slice(qd.as_slice());
        thdd[4 * k..4 * k + 4].copy_from_slice(qdd.as_slice());
        poses.push((x, q, qd, qdd));
    }
    let mut pose_out = vec![0.0; 4 * n];
    let mut y = vec![0.0; 4 * N_PARAMS * n];
    reg.batch(&th, &thd, &thdd, None, &mut pose_out, &mut y)
        .unwrap();
    for (k, (x, q, qd, qdd)) in poses.iter().enumerate() {
        let got = Vector4::from_column_slice(&pose_out[4 * k..4 * k + 4]);
        assert!((got - x).amax() < 1e-10, "pose {k}: {got} vs {x}");
        let row = reg.row(x, q, qd, qdd).unwrap();
        for r in 0..4 {
            for c in 0..N_PARAMS {
                let v = y[k * 4 * N_PARAMS + r * N_PARAMS + c];
                assert!((v - row[(r, c)]).abs() <= 1e-9 * (1.0 + row[(r, c)].abs()));
            }
        }
    }
    // A NaN at sample 7 is named with its sample.
    thd[4 * 7 + 2] = f64::NAN;
    let e = reg
        .batch(&th, &thd, &thdd, None, &mut pose_out, &mut y)
        .unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    assert_eq!(e.sample(), Some(7));
    // Buffers of the wrong length.
    let e = reg
        .batch(&th, &thd, &thdd, None, &mut pose_out, &mut y[..10])
        .unwrap_err();
    assert!(matches!(e, Error::Shape { .. }), "{e}");
}
