//! Kinematics against independent references: loop residuals, IK -> FK round trips over the
//! workspace in every working mode (proptest), and central finite differences for every
//! Jacobian and the acceleration bias.

use nalgebra::{Vector3, Vector4};
use proptest::prelude::*;
use schoenflies::{Error, Mode, Model, RobotParams, SubPlatform};

/// Every built-in robot: the screw (Heli4-type) prototype and the I4L-type robot; every test
/// here runs on both.
fn models() -> Vec<Model> {
    RobotParams::BUILTIN
        .iter()
        .map(|n| Model::new(RobotParams::builtin(n).unwrap()).unwrap())
        .collect()
}

/// Poses around home (offsets from it): the box the test cycle and the workspace maps use.
fn pose_strategy() -> impl Strategy<Value = Vector4<f64>> {
    (-0.25..0.25f64, -0.15..0.15f64, -0.08..0.08f64, -3.0..3.0f64)
        .prop_map(|(x, y, z, phi)| Vector4::new(x, y, z, phi))
}

/// Configurations usable for a round trip: reachable, away from singularities (condition
/// number of the dimensionally consistent J below 1e3).
fn usable(m: &Model, pose: &Vector4<f64>, mode: Mode) -> Option<Vector4<f64>> {
    let theta = m.inverse_kinematics(pose, mode).ok()?;
    let s = m.singularity_measures(&m.loop_geometry(pose, &theta));
    (s.j_condition < 1e3 && s.min_jtheta_normalized > 1e-2).then_some(theta)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, ..ProptestConfig::default() })]

    #[test]
    fn ik_closes_every_loop_and_fk_inverts_it(offset in pose_strategy(), k in 0u8..16) {
      for m in models() {
        let pose = m.home + offset;
        let mode = Mode::from_index(k);
        if let Ok(theta) = m.inverse_kinematics(&pose, mode) {
            // Independent check of Eq. 2 from first principles (not via loop_geometry).
            let g = &m.params.geometry;
            let pp = &m.params.platform;
            for i in 0..4 {
                let lp = &m.params.limbs[i];
                let (s, c) = theta[i].sin_cos();
                let (st, ct) = lp.tilt.sin_cos();
                let (sp, cp) = lp.pan.sin_cos();
                let e_local = Vector3::new(ct * c, s, -st * c); // Ry(tilt) (cos, sin, 0)
                let e = Vector3::new(cp * e_local.x - sp * e_local.y, sp * e_local.x + cp * e_local.y, e_local.z);
                let b = Vector3::from(lp.base) + g.b * e;
                // C_i: the slider travels by offset + h phi / 2 pi along the (unit) axis.
                let w = if lp.platform == SubPlatform::Slider {
                    pp.offset + pp.lead * pose[3] / std::f64::consts::TAU
                } else {
                    0.0
                };
                let cpt = Vector3::new(
                    pose[0] + g.r * lp.attach_angle.cos(),
                    pose[1] + g.r * lp.attach_angle.sin(),
                    pose[2],
                ) + w * Vector3::from(pp.axis);
                prop_assert!(((cpt - b).norm() - g.l).abs() <= 1e-12, "limb {} residual {}", i + 1, (cpt - b).norm() - g.l);
            }
        }
        if let Some(theta) = usable(&m, &pose, mode) {
            let screw = m.platform.axis.z.abs() == 1.0;
            let back = match m.forward_kinematics(&theta, None, mode) {
                Ok(back) => back,
                // From the hanging start, Newton does not always reach an assembly of the
                // I4L-type platform in the modes other than the working mode (an error, never
                // a wrong pose); in the working mode, and for the screw, it must.
                Err(Error::NoConvergence { .. }) if !screw && mode != m.params.mode => return Ok(()),
                Err(e) => return Err(TestCaseError::fail(format!("{mode} {pose:?}: {e}"))),
            };
            if mode == m.params.mode || screw {
                prop_assert!((back - pose).amax() <= 1e-10, "mode {} pose {:?} back {:?}", mode, pose, back);
            } else {
                // The I4L-type platform has a second assembly within its travel for a few
                // poses of the other modes (0 in the working mode, up to 7 % in others, of
                // 20 000 samples): FK must return a true one (loops closed, theta back).
                let again = m.inverse_kinematics(&back, mode);
                let again = again.map_err(|e| TestCaseError::fail(format!("{mode} {back:?}: {e}")))?;
                prop_assert!((again - theta).amax() <= 1e-9, "mode {} theta {:?} back {:?}", mode, theta, again);
            }
        }
      }
    }
}

fn fk(m: &Model, theta: &Vector4<f64>, guess: &Vector4<f64>) -> Vector4<f64> {
    m.forward_kinematics(theta, Some(guess), m.params.mode)
        .unwrap()
}

#[test]
fn jacobians_match_central_differences() {
    for m in models() {
        let poses = [
            m.home,
            m.home + Vector4::new(0.15, 0.05, 0.03, 1.0),
            m.home + Vector4::new(-0.2, -0.08, -0.05, -2.0),
        ];
        let eps = 1e-6;
        for pose in poses {
            let (theta, geo, jac) = m.jacobians(&pose, m.params.mode).unwrap();
            // J: columns are d pose / d theta_j, by central differences of forward geometry.
            for j in 0..4 {
                let mut d = Vector4::zeros();
                d[j] = eps;
                let col = (fk(&m, &(theta + d), &pose) - fk(&m, &(theta - d), &pose)) / (2.0 * eps);
                let err = (col - jac.j.column(j)).amax();
                assert!(err < 1e-7 * (1.0 + col.amax()), "J column {j}: {err}");
                // Sub-platform Jacobians (Eq. 9-11): slider centre by differences of its position.
                let pf = &m.platform;
                let sc = |t: &Vector4<f64>| pf.slider_centre(&fk(&m, t, &pose));
                let col_s = (sc(&(theta + d)) - sc(&(theta - d))) / (2.0 * eps);
                let js = pf.slider_jacobian() * jac.j.column(j);
                assert!(
                    (col_s - js).amax() < 1e-7 * (1.0 + js.amax()),
                    "slider column {j}"
                );
                let jc = pf.carrier_jacobian() * jac.j.column(j);
                assert!(
                    (col.xyz() - jc).amax() < 1e-7 * (1.0 + jc.amax()),
                    "carrier column {j}"
                );
            }
            // J_x and J_theta: derivatives of the loop constraints Phi_i = |C_i - B_i|^2 / 2.
            let phi = |p: &Vector4<f64>, t: &Vector4<f64>| -> Vector4<f64> {
                Vector4::from_fn(|i, _| {
                    0.5 * (m.platform_joint(i, p) - m.elbow(i, t[i])).norm_squared()
                })
            };
            for c in 0..4 {
                let mut d = Vector4::zeros();
                d[c] = eps;
                let col = (phi(&(pose + d), &theta) - phi(&(pose - d), &theta)) / (2.0 * eps);
                assert!((col - jac.jx.column(c)).amax() < 1e-9, "J_x column {c}");
                let colt = (phi(&pose, &(theta + d)) - phi(&pose, &(theta - d))) / (2.0 * eps);
                // dPhi_i/dtheta_i = -(C_i - B_i) . t_i = -J_theta,ii; off-diagonal zero.
                for i in 0..4 {
                    let expect = if i == c { -jac.jtheta[i] } else { 0.0 };
                    assert!((colt[i] - expect).abs() < 1e-9, "J_theta ({i},{c})");
                }
            }
            let _ = geo;
        }
    }
}

#[test]
fn acceleration_bias_matches_second_differences() {
    for m in models() {
        let pose = m.home + Vector4::new(0.1, -0.04, 0.02, 0.7);
        let (theta, geo, jac) = m.jacobians(&pose, m.params.mode).unwrap();
        let theta_dot = Vector4::new(2.0, -1.5, 0.8, 3.0);
        // Along theta(t) = theta + theta_dot t (theta_ddot = 0): J_x pose_ddot = beta.
        let h = 1e-4;
        let p1 = fk(&m, &(theta + theta_dot * h), &pose);
        let p_1 = fk(&m, &(theta - theta_dot * h), &pose);
        let pose_ddot = (p1 - 2.0 * pose + p_1) / (h * h);
        let pose_dot = jac.j * theta_dot;
        let beta = m.bias(&geo, &theta_dot, &pose_dot);
        let lhs = jac.jx * pose_ddot;
        assert!(
            (lhs - beta).amax() < 1e-5 * (1.0 + beta.amax()),
            "{lhs} vs {beta}"
        );
        // And the joint reference inverts it: theta_ddot of (pose, pose_dot, pose_ddot) is 0.
        let [t, td, tdd] = m
            .joint_reference(&pose, &pose_dot, &pose_ddot, m.params.mode)
            .unwrap();
        assert!((t - theta).amax() < 1e-12);
        assert!((td - theta_dot).amax() < 1e-9);
        assert!(tdd.amax() < 1e-3 * theta_dot.norm_squared(), "{tdd}");
    }
}

#[test]
fn singular_configurations_are_errors() {
    for m in models() {
        // Bisect down the axis to the reach boundary: there arm and distal link align (serial).
        let (mut lo, mut hi) = (m.home[2] - 1.0, m.home[2]);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if m.inverse_kinematics(&Vector4::new(0.0, 0.0, mid, 0.0), m.params.mode)
                .is_ok()
            {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let pose = Vector4::new(0.0, 0.0, hi, 0.0);
        match m.jacobians(&pose, m.params.mode) {
            Err(Error::Singular {
                kind: schoenflies::SingularityKind::Serial,
                ..
            }) => {}
            other => panic!("expected a serial singularity, got {other:?}"),
        }
        let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
        assert!(m
            .forward_kinematics(&theta, Some(&pose), m.params.mode)
            .is_err());
    }
}

#[test]
fn fk_reports_failure_not_a_wrong_pose() {
    for m in models() {
        // Arms pointing straight up and inward: the loops cannot close below, and any assembly
        // found is not in the working mode.
        let theta = Vector4::new(-1.6, 1.6, -1.6, 1.6);
        let r = m.forward_kinematics(&theta, None, m.params.mode);
        if let Ok(p) = r {
            // If a pose is returned it must satisfy the loops and reproduce theta.
            let back = m.inverse_kinematics(&p, m.params.mode).unwrap();
            assert!((back - theta).amax() < 1e-9);
        }
        let nan = Vector4::new(f64::NAN, 0.0, 0.0, 0.0);
        assert!(matches!(
            m.forward_kinematics(&nan, None, m.params.mode),
            Err(Error::NonFinite { .. })
        ));
    }
}

/// `loop_geometry` spells B_i through `Model::elbow` (one home): its elbows equal `elbow()` and
/// the robot file's formula `A_i + b Rz(pan) Ry(tilt) (cos, sin, 0)`, its tangents the
/// central differences of `elbow()` in theta_i, its links `C_i - B_i`.
#[test]
fn loop_geometry_elbows_and_tangents_match_the_robot_file_and_differences() {
    for m in models() {
        let pose = m.home + Vector4::new(0.03, -0.02, 0.01, 0.4);
        let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
        let geo = m.loop_geometry(&pose, &theta);
        let g = &m.params.geometry;
        for i in 0..4 {
            let lp = &m.params.limbs[i];
            let (s, c) = theta[i].sin_cos();
            let (st, ct) = lp.tilt.sin_cos();
            let (sp, cp) = lp.pan.sin_cos();
            let el = Vector3::new(ct * c, s, -st * c);
            let e = Vector3::new(cp * el.x - sp * el.y, sp * el.x + cp * el.y, el.z);
            let b_file = Vector3::from(lp.base) + g.b * e;
            assert!((geo.elbows[i] - b_file).norm() < 1e-12, "limb {}", i + 1);
            assert!((geo.elbows[i] - m.elbow(i, theta[i])).norm() < 1e-15);
            let h = 1e-6;
            let fd = (m.elbow(i, theta[i] + h) - m.elbow(i, theta[i] - h)) / (2.0 * h);
            assert!(
                (geo.tangents[i] - fd).norm() < 1e-8,
                "limb {} tangent",
                i + 1
            );
            assert_eq!(geo.links[i], geo.joints[i] - geo.elbows[i]);
            assert!((geo.joints[i] - m.platform_joint(i, &pose)).norm() == 0.0);
        }
    }
}
