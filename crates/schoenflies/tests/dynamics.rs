//! Dynamics against independent references: a Lagrangian built here from the positions of
//! mass points only (finite differences of T and V), energy and power balance, passivity,
//! the skew property, static weights, and the lumped/rigid equivalence.
//!
//! Convention checked: `tau = M theta_ddot + C theta_dot + G + f` with `G = dV/dtheta`, so a
//! robot held at rest needs `tau = +G = -J^T w_pose - sum (arm weights' generalised forces)`,
//! where `w_pose` is the generalised force of the weights on the pose coordinates.

use nalgebra::{DMatrix, DVector, Matrix4, Vector3, Vector4};
use proptest::prelude::*;
use schoenflies::{
    Configuration, DistalModel, Error, Friction, MassModel, Model, RigidOptions, RobotParams,
    SubPlatform, N_LIMBS,
};

/// Every built-in robot (screw and I4L-type platforms); every test here runs on both.
fn models() -> Vec<Model> {
    RobotParams::BUILTIN
        .iter()
        .map(|n| Model::new(RobotParams::builtin(n).unwrap()).unwrap())
        .collect()
}

/// The configuration of a consistent `(pose, theta)` (checked).
fn cfg(m: &Model, pose: &Vector4<f64>, theta: &Vector4<f64>) -> Configuration {
    Configuration::new(m, pose, theta).unwrap()
}

fn builtin_params() -> Vec<RobotParams> {
    RobotParams::BUILTIN
        .iter()
        .map(|n| RobotParams::builtin(n).unwrap())
        .collect()
}

/// Random pose in the workspace box around `home`.
fn pose_in_box(m: &Model, u: [f64; 4]) -> Vector4<f64> {
    m.home + Vector4::new(0.12 * u[0], 0.06 * u[1], 0.08 * u[2], 1.0 * u[3])
}

// ---------------------------------------------------------------------------------------------
// Independent reference: mass points and rotors as functions of the pose (IK is closed form).
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq)]
enum Ref {
    /// The paper's lumped model, written from Eq. 15 with DESIGN's fixes.
    Lumped,
    /// The rigid plant with slender distal rods.
    Rigid,
}

/// Arm direction `e_i = Rz(pan) Ry(tilt) (cos theta, sin theta, 0)`, written out here.
fn arm_dir(p: &RobotParams, i: usize, th: f64) -> Vector3<f64> {
    let (sp, cp) = p.limbs[i].pan.sin_cos();
    let (st, ct) = p.limbs[i].tilt.sin_cos();
    let (x, y, z) = (ct * th.cos(), th.sin(), -st * th.cos());
    Vector3::new(cp * x - sp * y, sp * x + cp * y, z)
}

/// The system's configuration as seen by the reference: kinetic points (mass, position),
/// weight-only points (mass, position), rotors (inertia, angle).
struct Config {
    points: Vec<(f64, Vector3<f64>)>,
    weights: Vec<(f64, Vector3<f64>)>,
    rotors: Vec<(f64, f64)>,
}

fn config(m: &Model, kind: Ref, pose: &Vector4<f64>) -> Config {
    let p = &m.params;
    let ms = &p.mass;
    let g = &p.geometry;
    let theta = m.inverse_kinematics(pose, p.mode).unwrap();
    let centre = Vector3::new(pose[0], pose[1], pose[2]);
    // The slider's displacement: offset + h phi / 2 pi along the transmission axis.
    let pp = &p.platform;
    let lift = (pp.offset + pp.lead / std::f64::consts::TAU * pose[3]) * Vector3::from(pp.axis);
    let mut c = Config {
        points: vec![],
        weights: vec![],
        rotors: vec![],
    };
    for i in 0..N_LIMBS {
        let lp = &p.limbs[i];
        let a = Vector3::from(lp.base);
        let e = arm_dir(p, i, theta[i]);
        let b = a + g.b * e;
        let up = if lp.platform == SubPlatform::Slider {
            lift
        } else {
            Vector3::zeros()
        };
        let cj = centre
            + Vector3::new(
                g.r * lp.attach_angle.cos(),
                g.r * lp.attach_angle.sin(),
                0.0,
            )
            + up;
        match kind {
            Ref::Lumped => {
                let ml = ms.distal_mass / 2.0;
                c.rotors.push((ms.arm_mass * g.b * g.b / 3.0, theta[i]));
                c.weights.push((ms.arm_mass, a + 0.5 * g.b * e));
                c.points.push((ml, b));
                c.points.push((ml, cj));
            }
            Ref::Rigid => {
                c.rotors.push((ms.arm_inertia + ms.rotor_inertia, theta[i]));
                c.weights.push((ms.arm_mass, a + ms.arm_com * e));
                // Slender rod by 2-point Gauss-Legendre quadrature (exact for |v(s)|^2, quadratic in s).
                let d = 0.5 / 3f64.sqrt();
                c.points
                    .push((ms.distal_mass / 2.0, b + (0.5 - d) * (cj - b)));
                c.points
                    .push((ms.distal_mass / 2.0, b + (0.5 + d) * (cj - b)));
            }
        }
    }
    c.points.push((ms.slider_mass, centre + lift));
    match kind {
        Ref::Lumped => c.points.push((ms.carrier_mass + ms.payload, centre)),
        Ref::Rigid => {
            c.points
                .push((ms.carrier_mass + ms.ee_mass + ms.payload, centre));
            c.rotors.push((ms.ee_inertia + ms.payload_inertia, pose[3]));
        }
    }
    c
}

/// `q(pose)`: mass-weighted coordinates, `T = 1/2 |dq/dt|^2`.
fn q_of(m: &Model, kind: Ref, pose: &Vector4<f64>) -> DVector<f64> {
    let c = config(m, kind, pose);
    let mut q = Vec::new();
    for (mass, x) in &c.points {
        q.extend(x.iter().map(|v| mass.sqrt() * v));
    }
    for (inertia, ang) in &c.rotors {
        q.push(inertia.sqrt() * ang);
    }
    DVector::from_vec(q)
}

fn potential(m: &Model, kind: Ref, pose: &Vector4<f64>) -> f64 {
    let c = config(m, kind, pose);
    let g = m.params.mass.gravity;
    c.points
        .iter()
        .chain(c.weights.iter())
        .map(|(mass, x)| g * mass * x.z)
        .sum()
}

/// Fourth-order central difference of `f` at `x` along `dir` with step `h`.
fn d4<T, F>(f: F, h: f64) -> T
where
    F: Fn(f64) -> T,
    T: std::ops::Sub<Output = T> + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
{
    (f(-2.0 * h) * (1.0 / 12.0) - f(-h) * (8.0 / 12.0) + f(h) * (8.0 / 12.0)
        - f(2.0 * h) * (1.0 / 12.0))
        * (1.0 / h)
}

fn e4(j: usize) -> Vector4<f64> {
    let mut v = Vector4::zeros();
    v[j] = 1.0;
    v
}

/// Reference pose-space mass matrix `M_x = (dq/dpose)^T (dq/dpose)`.
fn mass_x(m: &Model, kind: Ref, pose: &Vector4<f64>) -> Matrix4<f64> {
    let h = 1e-4;
    let cols: Vec<DVector<f64>> = (0..4)
        .map(|j| d4(|s| q_of(m, kind, &(pose + e4(j) * s)), h))
        .collect();
    let d = DMatrix::from_columns(&cols);
    let mx = d.transpose() * d;
    Matrix4::from_fn(|r, c| mx[(r, c)])
}

/// `dtheta/dpose` by differences of the inverse geometry (= J^-1).
fn dtheta_dpose(m: &Model, pose: &Vector4<f64>) -> Matrix4<f64> {
    let mut d = Matrix4::zeros();
    for j in 0..4 {
        let col = d4(
            |s| {
                m.inverse_kinematics(&(pose + e4(j) * s), m.params.mode)
                    .unwrap()
            },
            1e-5,
        );
        d.set_column(j, &col);
    }
    d
}

/// A smooth pose path through the workspace.
struct Path {
    x0: Vector4<f64>,
    amp: Vector4<f64>,
    w: Vector4<f64>,
    ph: Vector4<f64>,
}

impl Path {
    fn new(m: &Model) -> Path {
        let tau = std::f64::consts::TAU;
        Path {
            x0: m.home + Vector4::new(0.01, -0.01, 0.02, 0.1),
            amp: Vector4::new(0.08, 0.04, 0.05, 0.8),
            w: Vector4::new(2.0 * tau, 1.5 * tau, 2.5 * tau, 1.8 * tau),
            ph: Vector4::new(0.3, 1.1, -0.4, 2.0),
        }
    }
    fn pos(&self, t: f64) -> Vector4<f64> {
        self.x0 + Vector4::from_fn(|i, _| self.amp[i] * (self.w[i] * t + self.ph[i]).sin())
    }
    fn vel(&self, t: f64) -> Vector4<f64> {
        Vector4::from_fn(|i, _| self.amp[i] * self.w[i] * (self.w[i] * t + self.ph[i]).cos())
    }
    fn acc(&self, t: f64) -> Vector4<f64> {
        Vector4::from_fn(|i, _| {
            -self.amp[i] * self.w[i] * self.w[i] * (self.w[i] * t + self.ph[i]).sin()
        })
    }
}

/// Lagrange's equations in pose coordinates, mapped to joint torques by virtual work
/// (`F = (dtheta/dpose)^T tau`): returns `(theta, theta_dot, theta_ddot, tau)` at `t`.
fn lagrangian_torque(
    m: &Model,
    kind: Ref,
    path: &Path,
    t: f64,
) -> (Vector4<f64>, Vector4<f64>, Vector4<f64>, Vector4<f64>) {
    let x = path.pos(t);
    let xd = path.vel(t);
    let ht = 1e-3;
    let hx = 1e-4;
    // d/dt (dT/dxdot) = d/dt (M_x xdot).
    let p_dot = d4(|s| mass_x(m, kind, &path.pos(t + s)) * path.vel(t + s), ht);
    // dT/dx at fixed xdot, and dV/dx.
    let mut dt_dx = Vector4::zeros();
    let mut dv_dx = Vector4::zeros();
    for j in 0..4 {
        dt_dx[j] = d4(
            |s| 0.5 * xd.dot(&(mass_x(m, kind, &(x + e4(j) * s)) * xd)),
            hx,
        );
        dv_dx[j] = d4(|s| potential(m, kind, &(x + e4(j) * s)), hx);
    }
    let f = p_dot - dt_dx + dv_dx;
    let dth = dtheta_dpose(m, &x);
    let tau = dth.transpose().lu().solve(&f).unwrap();
    let theta_of = |s: f64| {
        m.inverse_kinematics(&path.pos(t + s), m.params.mode)
            .unwrap()
    };
    let theta = theta_of(0.0);
    let theta_dot = d4(theta_of, ht);
    let theta_ddot = d4(|s| d4(|r| theta_of(s + r), ht), ht);
    (theta, theta_dot, theta_ddot, tau)
}

fn mass_model(m: &Model, kind: Ref) -> MassModel {
    match kind {
        Ref::Lumped => MassModel::lumped(m),
        Ref::Rigid => MassModel::rigid(m, RigidOptions::default()),
    }
}

fn check_against_lagrangian(m: &Model, kind: Ref) {
    let mm = mass_model(m, kind);
    let path = Path::new(m);
    for &t in &[0.0, 0.11, 0.23, 0.37] {
        let (theta, theta_dot, theta_ddot, want) = lagrangian_torque(m, kind, &path, t);
        let pose = path.pos(t);
        let got = m.inverse_dynamics(
            &mm,
            &Friction::none(),
            &cfg(m, &pose, &theta),
            &theta_dot,
            &theta_ddot,
        );
        let scale = want.amax().max(1e-3);
        assert!(
            (got - want).amax() <= 1e-6 * scale,
            "t = {t}: tau {got} vs Lagrangian {want} (scale {scale})"
        );
    }
}

#[test]
fn inverse_dynamics_matches_lagrangian_lumped() {
    for m in models() {
        check_against_lagrangian(&m, Ref::Lumped);
    }
}

#[test]
fn inverse_dynamics_matches_lagrangian_rigid() {
    for m in models() {
        check_against_lagrangian(&m, Ref::Rigid);
    }
}

#[test]
fn inverse_dynamics_matches_lagrangian_without_gravity() {
    // Gravity off: only inertial and velocity-product terms remain, so they cannot hide.
    for mut p in builtin_params() {
        p.mass.gravity = 0.0;
        let m = Model::new(p).unwrap();
        check_against_lagrangian(&m, Ref::Rigid);
        check_against_lagrangian(&m, Ref::Lumped);
    }
}

#[test]
fn energy_matches_reference_points() {
    for m in models() {
        let path = Path::new(&m);
        for kind in [Ref::Lumped, Ref::Rigid] {
            let mm = mass_model(&m, kind);
            for &t in &[0.05, 0.3] {
                let x = path.pos(t);
                let xd = path.vel(t);
                let [theta, theta_dot, _] = m
                    .joint_reference(&x, &xd, &path.acc(t), m.params.mode)
                    .unwrap();
                let (tk, v) = m.energy(&mm, &cfg(&m, &x, &theta), &theta_dot);
                let t_ref = 0.5 * xd.dot(&(mass_x(&m, kind, &x) * xd));
                let v_ref = potential(&m, kind, &x);
                assert!((tk - t_ref).abs() <= 1e-9 * t_ref, "T {tk} vs {t_ref}");
                assert!(
                    (v - v_ref).abs() <= 1e-12 * v_ref.abs().max(1.0),
                    "V {v} vs {v_ref}"
                );
            }
        }
    }
}

#[test]
fn power_balance_along_trajectory() {
    // theta_dot . tau = d(T + V)/dt for the frictionless model.
    for m in models() {
        let path = Path::new(&m);
        for mm in [
            MassModel::lumped(&m),
            MassModel::rigid(&m, RigidOptions::default()),
        ] {
            let state = |t: f64| {
                m.joint_reference(&path.pos(t), &path.vel(t), &path.acc(t), m.params.mode)
                    .unwrap()
            };
            let energy = |t: f64| {
                let [th, thd, _] = state(t);
                let (tk, v) = m.energy(&mm, &cfg(&m, &path.pos(t), &th), &thd);
                tk + v
            };
            for k in 0..10 {
                let t = 0.043 * k as f64;
                let [th, thd, thdd] = state(t);
                let tau = m.inverse_dynamics(
                    &mm,
                    &Friction::none(),
                    &cfg(&m, &path.pos(t), &th),
                    &thd,
                    &thdd,
                );
                let power = thd.dot(&tau);
                let de = d4(|s| energy(t + s), 1e-4);
                let scale = thd.norm() * tau.norm();
                assert!(
                    (power - de).abs() <= 1e-9 * scale,
                    "t = {t}: power {power} vs dE/dt {de}"
                );
            }
        }
    }
}

/// Passive RK4 in the state `(pose, theta_dot)`: `pose' = J theta_dot`, `theta_dot' = FD(tau=0)`.
fn passive_energy_drift(
    m: &Model,
    mm: &MassModel,
    start: Vector4<f64>,
    horizon: f64,
) -> (f64, f64) {
    let f = |x: &Vector4<f64>, w: &Vector4<f64>| {
        let theta = m.inverse_kinematics(x, m.params.mode).unwrap();
        let (_, _, jac) = m.jacobians(x, m.params.mode).unwrap();
        let acc = m
            .forward_dynamics(
                mm,
                &Friction::none(),
                &cfg(m, x, &theta),
                w,
                &Vector4::zeros(),
            )
            .unwrap();
        (jac.j * w, acc)
    };
    let energy = |x: &Vector4<f64>, w: &Vector4<f64>| {
        let theta = m.inverse_kinematics(x, m.params.mode).unwrap();
        let (t, v) = m.energy(mm, &cfg(m, x, &theta), w);
        (t, t + v)
    };
    let dt = 2e-4;
    let steps = (horizon / dt).round() as usize;
    let (mut x, mut w) = (start, Vector4::zeros());
    let (_, e0) = energy(&x, &w);
    let (mut drift, mut t_max) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        let (k1x, k1w) = f(&x, &w);
        let (k2x, k2w) = f(&(x + k1x * (dt / 2.0)), &(w + k1w * (dt / 2.0)));
        let (k3x, k3w) = f(&(x + k2x * (dt / 2.0)), &(w + k2w * (dt / 2.0)));
        let (k4x, k4w) = f(&(x + k3x * dt), &(w + k3w * dt));
        x += (k1x + 2.0 * k2x + 2.0 * k3x + k4x) * (dt / 6.0);
        w += (k1w + 2.0 * k2w + 2.0 * k3w + k4w) * (dt / 6.0);
        let (t, e) = energy(&x, &w);
        drift = drift.max((e - e0).abs());
        t_max = t_max.max(t);
    }
    (drift, t_max)
}

#[test]
fn passive_simulation_conserves_energy() {
    for m in models() {
        let start = m.home + Vector4::new(0.02, -0.01, 0.03, 0.3);
        for mm in [
            MassModel::lumped(&m),
            MassModel::rigid(&m, RigidOptions::default()),
        ] {
            let (drift, t_max) = passive_energy_drift(&m, &mm, start, 0.15);
            // The robot falls: the exchanged energy is the scale.
            assert!(
                t_max > 0.05,
                "the test must move the robot (T_max = {t_max} J)"
            );
            assert!(
                drift <= 1e-8 * t_max,
                "energy drift {drift} J vs exchanged {t_max} J"
            );
        }
    }
}

#[test]
fn velocity_terms_are_not_negligible() {
    // Guards the C checks against being vacuous at the test states.
    for m in models() {
        let mm = MassModel::lumped(&m);
        let start = m.home + Vector4::new(0.02, -0.01, 0.03, 0.3);
        let x = start;
        let theta = m.inverse_kinematics(&x, m.params.mode).unwrap();
        let w = Vector4::new(2.0, -1.0, 1.5, 0.5);
        let d = m.dynamics_terms(&mm, &cfg(&m, &x, &theta), &w);
        assert!(
            d.c.amax() > 1e-3 * d.g.amax(),
            "velocity terms are not negligible: {}",
            d.c
        );
    }
}

#[test]
fn rigid_equals_lumped_with_extras_zeroed() {
    for mut p in builtin_params() {
        let b = p.geometry.b;
        p.mass.rotor_inertia = 0.0;
        p.mass.ee_mass = 0.0;
        p.mass.ee_inertia = 0.0;
        p.mass.payload_inertia = 0.0;
        p.mass.arm_inertia = p.mass.arm_mass * b * b / 3.0;
        p.mass.arm_com = b / 2.0;
        let m = Model::new(p).unwrap();
        let lumped = MassModel::lumped(&m);
        let rigid = MassModel::rigid(
            &m,
            RigidOptions {
                distal: DistalModel::EndMasses,
            },
        );
        let rod = MassModel::rigid(&m, RigidOptions::default());
        let mut rng = 0x2545F4914F6CDD1Du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..50 {
            let pose = pose_in_box(&m, [next(), next(), next(), next()]);
            let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
            let w = Vector4::new(next(), next(), next(), next()) * 3.0;
            let a = m.dynamics_terms(&lumped, &cfg(&m, &pose, &theta), &w);
            let r = m.dynamics_terms(&rigid, &cfg(&m, &pose, &theta), &w);
            let tol = 1e-12;
            assert!((a.m - r.m).amax() <= tol * a.m.amax(), "{} vs {}", a.m, r.m);
            assert!((a.c - r.c).amax() <= tol * a.c.amax().max(1e-9));
            assert!((a.g - r.g).amax() <= tol * a.g.amax());
            // Slender rods differ from end masses by exactly m_d/12 |Cdot - Bdot|^2 per limb.
            let (t_end, v_end) = m.energy(&rigid, &cfg(&m, &pose, &theta), &w);
            let (t_rod, v_rod) = m.energy(&rod, &cfg(&m, &pose, &theta), &w);
            let geo = m.loop_geometry(&pose, &theta);
            let mut extra = 0.0;
            for i in 0..N_LIMBS {
                let bd = geo.tangents[i] * w[i];
                let cd = m.platform_joint_velocity(i, &a.pose_dot);
                extra += m.params.mass.distal_mass / 12.0 * (cd - bd).norm_squared();
            }
            assert!((t_end - t_rod - extra).abs() <= 1e-12 * t_end);
            assert!((v_end - v_rod).abs() <= 1e-12 * v_end.abs());
        }
    }
}

#[test]
fn static_gravity_torques_balance_the_weights() {
    // Lumped model, weights written here: the platform carries M_s = m_s + m_l per slider
    // limb (slider) and M_c = m_c + m_l per carrier limb + payload (carrier); their
    // generalised force on the pose is w_pose = -g (0, 0, M_s + M_c, M_s (h / 2 pi) axis_z).
    // Arm i: weight (m_b/2 + m_l) g b at its effective lever, generalised force
    // -g (m_b/2 + m_l) b d(e_i.e_z)/dtheta_i.
    for m in models() {
        let p = &m.params;
        let ms = &p.mass;
        let (g, b, ml) = (ms.gravity, p.geometry.b, ms.distal_mass / 2.0);
        let mut mu = ms.slider_mass;
        let mut mlow = ms.carrier_mass + ms.payload;
        for lp in &p.limbs {
            if lp.platform == SubPlatform::Slider {
                mu += ml;
            } else {
                mlow += ml;
            }
        }
        let w_pose = -g
            * Vector4::new(
                0.0,
                0.0,
                mu + mlow,
                mu * p.platform.lead / std::f64::consts::TAU * p.platform.axis[2],
            );
        let mm = MassModel::lumped(&m);
        let z = Vector4::zeros();
        for u in [
            [0.0, 0.0, 0.0, 0.0],
            [0.7, -0.4, 0.5, 0.9],
            [-0.9, 0.8, -0.6, -0.5],
        ] {
            let pose = pose_in_box(&m, u);
            let (theta, _, jac) = m.jacobians(&pose, p.mode).unwrap();
            let mut want = -jac.j.transpose() * w_pose;
            for i in 0..N_LIMBS {
                let dez = d4(|s| arm_dir(p, i, theta[i] + s).z, 1e-4);
                want[i] += g * (ms.arm_mass / 2.0 + ml) * b * dez;
            }
            let tau = m.inverse_dynamics(&mm, &Friction::none(), &cfg(&m, &pose, &theta), &z, &z);
            assert!((tau - want).amax() <= 1e-9 * want.amax(), "{tau} vs {want}");

            // Rigid plant: G = dV/dtheta with V of the reference points, through forward geometry.
            let rigid = MassModel::rigid(&m, RigidOptions::default());
            let tau_r =
                m.inverse_dynamics(&rigid, &Friction::none(), &cfg(&m, &pose, &theta), &z, &z);
            let mut want_r = Vector4::zeros();
            for j in 0..N_LIMBS {
                want_r[j] = d4(
                    |s| {
                        let x = m
                            .forward_kinematics(&(theta + e4(j) * s), Some(&pose), p.mode)
                            .unwrap();
                        potential(&m, Ref::Rigid, &x)
                    },
                    1e-4,
                );
            }
            assert!(
                (tau_r - want_r).amax() <= 1e-7 * want_r.amax(),
                "{tau_r} vs {want_r}"
            );
        }
    }
}

#[test]
fn friction_is_added_on_the_torque_side() {
    for m in models() {
        let mm = MassModel::lumped(&m);
        let fr = Friction::from_params(&m.params.friction, 0.5);
        let pose = m.home;
        let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
        let w = Vector4::new(0.3, -0.2, 0.0, 1.0);
        let a = Vector4::new(1.0, 2.0, -3.0, 0.5);
        let with = m.inverse_dynamics(&mm, &fr, &cfg(&m, &pose, &theta), &w, &a);
        let without = m.inverse_dynamics(&mm, &Friction::none(), &cfg(&m, &pose, &theta), &w, &a);
        let fp = &m.params.friction;
        for i in 0..N_LIMBS {
            let f = fp.viscous[i] * w[i]
                + fp.coulomb[i] * (w[i] / fp.velocity_scale).tanh()
                + 0.5 * (theta[i].sin() - w[i].sin());
            assert!((with[i] - without[i] - f).abs() < 1e-12);
        }
    }
}

#[test]
fn singular_configuration_is_an_error() {
    for m in models() {
        let mm = MassModel::lumped(&m);
        // A pose with an inconsistent theta whose distal link is along the elbow tangent is
        // hard to build; instead push the thresholds up so the home pose counts as singular.
        let mut p = m.params;
        p.singularity.serial_threshold = 10.0;
        let strict = Model { params: p, ..m };
        let theta = m.inverse_kinematics(&m.home, m.params.mode).unwrap();
        // A singular configuration cannot even be built, so no dynamics are computed there.
        let _ = &mm;
        let e = Configuration::new(&strict, &m.home, &theta).unwrap_err();
        assert!(matches!(e, Error::Singular { .. }), "{e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn mass_matrix_is_spd(u in prop::array::uniform4(-1.0f64..1.0), rigid in any::<bool>()) {
        for m in models() {
        let mm = if rigid { mass_model(&m, Ref::Rigid) } else { mass_model(&m, Ref::Lumped) };
        let pose = pose_in_box(&m, u);
        let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
        let d = m.dynamics_terms(&mm, &cfg(&m, &pose, &theta), &Vector4::zeros());
        prop_assert!((d.m - d.m.transpose()).amax() <= 1e-14 * d.m.amax());
        let ev = d.m.symmetric_eigenvalues();
        prop_assert!(ev.min() > 1e-6 * ev.max(), "eigenvalues {}", ev);
        // The independent reference mass matrix, mapped to joints: J^T M_x J.
        let kind = if rigid { Ref::Rigid } else { Ref::Lumped };
        let (_, _, jac) = m.jacobians(&pose, m.params.mode).unwrap();
        let want = jac.j.transpose() * mass_x(&m, kind, &pose) * jac.j;
        prop_assert!((d.m - want).amax() <= 1e-8 * want.amax(), "{} vs {}", d.m, want);
        }
    }

    #[test]
    fn mdot_minus_2c_is_skew(
        u in prop::array::uniform4(-1.0f64..1.0),
        w in prop::array::uniform4(-3.0f64..3.0),
        rigid in any::<bool>(),
    ) {
        for m in models() {
        let mm = if rigid { mass_model(&m, Ref::Rigid) } else { mass_model(&m, Ref::Lumped) };
        let pose = pose_in_box(&m, u);
        let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
        let w = Vector4::from(w);
        let d = m.dynamics_terms(&mm, &cfg(&m, &pose, &theta), &w);
        // Mdot along the motion: the straight pose line with velocity J theta_dot.
        let m_at = |s: f64| {
            let x = pose + d.pose_dot * s;
            let th = m.inverse_kinematics(&x, m.params.mode).unwrap();
            m.dynamics_terms(&mm, &cfg(&m, &x, &th), &Vector4::zeros()).m
        };
        let m_dot = d4(m_at, 1e-4);
        let lhs = w.dot(&(m_dot * w));
        let rhs = 2.0 * w.dot(&d.c);
        let scale = lhs.abs() + rhs.abs() + w.dot(&(d.m * w));
        prop_assert!((lhs - rhs).abs() <= 1e-7 * scale, "wT Mdot w = {} vs 2 wT c = {}", lhs, rhs);
        }
    }

    #[test]
    fn forward_dynamics_inverts_inverse_dynamics(
        u in prop::array::uniform4(-1.0f64..1.0),
        w in prop::array::uniform4(-3.0f64..3.0),
        a in prop::array::uniform4(-50.0f64..50.0),
        rigid in any::<bool>(),
    ) {
        for m in models() {
        let mm = if rigid { mass_model(&m, Ref::Rigid) } else { mass_model(&m, Ref::Lumped) };
        let fr = Friction::from_params(&m.params.friction, 0.5);
        let pose = pose_in_box(&m, u);
        let theta = m.inverse_kinematics(&pose, m.params.mode).unwrap();
        let (w, a) = (Vector4::from(w), Vector4::from(a));
        let tau = m.inverse_dynamics(&mm, &fr, &cfg(&m, &pose, &theta), &w, &a);
        let back = m.forward_dynamics(&mm, &fr, &cfg(&m, &pose, &theta), &w, &tau).unwrap();
        prop_assert!((back - a).amax() <= 1e-9 * (1.0 + a.amax()), "{} vs {}", back, a);
        }
    }
}
