//! Random testing at scale: over a million seeded random cases in all (each property counts
//! its cases, asserts the count and prints it), on both built-in robots, against independent
//! references (finite differences, the loop equations, the energy, the linear error dynamics):
//!
//! - inverse geometry closes every loop and forward geometry inverts it, in all 16 working
//!   modes (warm-started a few millimetres off, as a real-time loop does);
//! - `J_x`, `J_theta` against central differences of the loop constraints, `pose_dot = J
//!   theta_dot` and the acceleration bias against first and second differences of inverse
//!   geometry along random parabolas in pose space;
//! - `M` symmetric and positive definite (lumped and rigid mass models), `theta_dot^T (Mdot -
//!   2 C) theta_dot = 0` with `Mdot` by differences of `M`, and the power balance `dE/dt =
//!   theta_dot . tau` (frictionless inverse dynamics against differences of the energy);
//! - time-optimal profiles of random lines under random torque and speed limits: within the
//!   limits at every grid point (both sides) and at the middle of every interval;
//! - computed torque with the plant's own model gives `e_ddot = -kp e - kd e_dot`, and PD with
//!   gravity compensation `M theta_ddot + C theta_dot = -kp e - kd e_dot`, to rounding.
//!
//! The tolerances are those of docs/reliability.md ("Random testing"). The RNG is an in-file
//! xorshift64 with fixed seeds: every run checks the same cases. The proptests of the other
//! test files stay as they are (shrinking, regressions); this file is the volume.

#![allow(clippy::needless_range_loop)]

use std::io::Write as _;

use nalgebra::{Matrix4, Vector4};
use schoenflies::control::{
    self, Compensation, ControlInput, ControlLaw, ControllerModel, JointState,
};
use schoenflies::topp::{time_optimal, PathPoint, ToppLimits};
use schoenflies::{
    Configuration, Error, Friction, MassModel, Mode, Model, Reference, RigidOptions, RobotParams,
};

// --------------------------------------------------------------------------------------------
// Case counts (each property's test asserts its own; their sum is checked at compile time)
// --------------------------------------------------------------------------------------------

/// Round trips per robot and working mode (2 robots x 16 modes).
const ROUND_TRIPS_PER_MODE: usize = 16_000;
const JACOBIAN_CASES: usize = 150_000;
const MASS_MATRIX_CASES: usize = 200_000;
const SKEW_CASES: usize = 80_000;
const POWER_CASES: usize = 80_000;
const TOPP_RUNS: usize = 6_000;
/// Per law (computed torque, PD + gravity).
const LAW_CASES: usize = 100_000;

const TOTAL: usize = 2 * 16 * ROUND_TRIPS_PER_MODE
    + JACOBIAN_CASES
    + MASS_MATRIX_CASES
    + SKEW_CASES
    + POWER_CASES
    + TOPP_RUNS
    + 2 * LAW_CASES;
const _: () = assert!(TOTAL >= 1_000_000, "fewer than a million random cases");

// --------------------------------------------------------------------------------------------
// Helpers
// --------------------------------------------------------------------------------------------

/// Xorshift64 (seeded, reproducible).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        // Any non-zero state; mix the seed so that nearby seeds give unrelated streams.
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    fn next(&mut self) -> u64 {
        let mut s = self.0;
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        self.0 = s;
        s
    }
    /// Uniform in `[lo, hi)`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// Uniform in `[-a_i, a_i)` per component.
    fn sym4(&mut self, a: [f64; 4]) -> Vector4<f64> {
        Vector4::from_fn(|i, _| self.uniform(-a[i], a[i]))
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Both built-in robots: the screw (Heli4-type) prototype and the I4L-type robot.
fn models() -> [Model; 2] {
    [
        Model::new(RobotParams::prototype()).unwrap(),
        Model::new(RobotParams::i4l()).unwrap(),
    ]
}

/// The pose box around home the tests sample: x, y, z [m], phi [rad].
const BOX: [f64; 4] = [0.12, 0.06, 0.08, 1.0];

/// A random pose of the box whose configuration in `mode` is well conditioned (condition
/// number of the dimensionally consistent J below 1e3, no joint Jacobian below 1 % of b l),
/// with its angles; `None` for a pose that is unreachable or nearer a singularity (counted as
/// skipped by the caller).
fn conditioned(m: &Model, rng: &mut Rng, mode: Mode) -> Option<(Vector4<f64>, Vector4<f64>)> {
    let pose = m.home + rng.sym4(BOX);
    let theta = m.inverse_kinematics(&pose, mode).ok()?;
    let s = m.singularity_measures(&m.loop_geometry(&pose, &theta));
    (s.j_condition < 1e3 && s.min_jtheta_normalized > 1e-2).then_some((pose, theta))
}

/// `a - b` wrapped to `(-pi, pi]` (inverse geometry returns angles there).
fn wrapped(a: &Vector4<f64>, b: &Vector4<f64>) -> Vector4<f64> {
    use std::f64::consts::{PI, TAU};
    (a - b).map(|d| d - TAU * ((d + PI) / TAU).floor())
}

/// What a property checked: cases, skipped draws, the worst error as a fraction of its
/// tolerance. Printed straight to stderr (not captured: the counts show in the CI log).
struct Tally {
    name: &'static str,
    cases: usize,
    skipped: usize,
    worst: f64,
}

impl Tally {
    fn new(name: &'static str) -> Tally {
        Tally {
            name,
            cases: 0,
            skipped: 0,
            worst: 0.0,
        }
    }
    /// Record `err` against `tol` (fails the test past it).
    fn check(&mut self, err: f64, tol: f64, what: impl FnOnce() -> String) {
        assert!(
            err <= tol,
            "{}: {} (error {err:.3e} > {tol:.3e})",
            self.name,
            what()
        );
        self.worst = self.worst.max(err / tol);
    }
    /// Draws may be skipped (unreachable or ill-conditioned poses) but not most of them.
    fn finish(&self, want: usize) {
        assert_eq!(self.cases, want, "{}: case count", self.name);
        assert!(
            self.skipped <= 3 * self.cases,
            "{}: {} of {} draws skipped",
            self.name,
            self.skipped,
            self.cases + self.skipped
        );
        let _ = writeln!(
            std::io::stderr(),
            "scale: {}: {} cases ({} draws skipped), worst error {:.2e} of the tolerance",
            self.name,
            self.cases,
            self.skipped,
            self.worst
        );
    }
}

/// Fourth-order central difference of `f` at 0 with step `h`.
fn d4<T>(f: impl Fn(f64) -> T, h: f64) -> T
where
    T: std::ops::Sub<Output = T> + std::ops::Mul<f64, Output = T> + Copy,
{
    let (p1, m1, p2, m2) = (f(h), f(-h), f(2.0 * h), f(-2.0 * h));
    ((p1 - m1) * 8.0 - (p2 - m2)) * (1.0 / (12.0 * h))
}

// --------------------------------------------------------------------------------------------
// Kinematics
// --------------------------------------------------------------------------------------------

#[test]
fn ik_closes_the_loops_and_fk_inverts_it_in_every_mode() {
    let mut t = Tally::new("IK/FK round trips (2 robots x 16 modes)");
    for (r, m) in models().iter().enumerate() {
        let l = m.params.geometry.l;
        for mode in Mode::all() {
            let mut rng = Rng::new(1000 + 100 * r as u64 + mode.index() as u64);
            let mut done = 0;
            while done < ROUND_TRIPS_PER_MODE {
                let Some((pose, theta)) = conditioned(m, &mut rng, mode) else {
                    t.skipped += 1;
                    continue;
                };
                // Every loop closed: |C_i(pose) - B_i(theta_i)| = l.
                for i in 0..4 {
                    let res = (m.platform_joint(i, &pose) - m.elbow(i, theta[i])).norm() - l;
                    t.check(res.abs(), 1e-12, || {
                        format!("{mode} limb {} at {pose:?}", i + 1)
                    });
                }
                // Forward geometry from a start a few mm and a few degrees off.
                let guess = pose + rng.sym4([5e-3, 5e-3, 5e-3, 0.05]);
                let back = m
                    .forward_kinematics(&theta, Some(&guess), mode)
                    .unwrap_or_else(|e| panic!("{mode} {pose:?} from {guess:?}: {e}"));
                t.check((back - pose).amax(), 1e-10, || {
                    format!("{mode}: {pose:?} -> {back:?}")
                });
                done += 1;
                t.cases += 1;
            }
        }
    }
    t.finish(2 * 16 * ROUND_TRIPS_PER_MODE);
}

#[test]
fn jacobians_and_bias_match_finite_differences() {
    let mut t = Tally::new("Jacobians and bias vs finite differences");
    let ms = models();
    let mut rng = Rng::new(2);
    while t.cases < JACOBIAN_CASES {
        let m = &ms[rng.below(2)];
        let mode = Mode::from_index(rng.below(16) as u8);
        let Some((pose, _)) = conditioned(m, &mut rng, mode) else {
            t.skipped += 1;
            continue;
        };
        let (theta, geo, jac) = m.jacobians(&pose, mode).unwrap();
        // J_x and J_theta: the derivatives of Phi_i = |C_i(pose) - B_i(theta_i)|^2 / 2.
        let phi = |p: &Vector4<f64>, th: &Vector4<f64>| {
            Vector4::from_fn(|i, _| {
                0.5 * (m.platform_joint(i, p) - m.elbow(i, th[i])).norm_squared()
            })
        };
        let h = 1e-6;
        for c in 0..4 {
            let mut d = Vector4::zeros();
            d[c] = h;
            let col = (phi(&(pose + d), &theta) - phi(&(pose - d), &theta)) / (2.0 * h);
            t.check((col - jac.jx.column(c)).amax(), 1e-9, || {
                format!("J_x column {c}")
            });
            let col = (phi(&pose, &(theta + d)) - phi(&pose, &(theta - d))) / (2.0 * h);
            let want = Vector4::from_fn(|i, _| if i == c { -jac.jtheta[c] } else { 0.0 });
            // J_theta theta_dot = J_x pose_dot: dPhi/dtheta = -diag(J_theta).
            t.check((col - want).amax(), 1e-9, || format!("J_theta column {c}"));
        }
        // Along the parabola pose(s) = pose + v s + a s^2 / 2: theta'(0) by differences of
        // inverse geometry must be mapped by J to v, and J_x a = J_theta theta''(0) + beta.
        let v = rng.sym4([0.5, 0.5, 0.5, 3.0]);
        let a = rng.sym4([5.0, 5.0, 5.0, 30.0]);
        let ik = |s: f64| {
            let p = pose + v * s + a * (0.5 * s * s);
            wrapped(&m.inverse_kinematics(&p, mode).unwrap(), &theta)
        };
        let theta_dot = d4(ik, 1e-4);
        let pose_dot = jac.j * theta_dot;
        t.check((pose_dot - v).amax(), 1e-7 * (1.0 + v.amax()), || {
            format!("J theta_dot {pose_dot:?} vs {v:?} at {pose:?}")
        });
        let hs = 1e-4;
        let theta_ddot = (ik(hs) - ik(0.0) * 2.0 + ik(-hs)) / (hs * hs);
        let theta_dot_exact = (jac.jx * v).component_div(&jac.jtheta);
        let beta = m.bias(&geo, &theta_dot_exact, &v);
        let lhs = jac.jx * a;
        let rhs = jac.jtheta.component_mul(&theta_ddot) + beta;
        let scale = 1.0 + lhs.amax() + beta.amax();
        t.check((lhs - rhs).amax(), 1e-5 * scale, || {
            format!("J_x a {lhs:?} vs J_theta theta_ddot + beta {rhs:?} at {pose:?}")
        });
        t.cases += 1;
    }
    t.finish(JACOBIAN_CASES);
}

// --------------------------------------------------------------------------------------------
// Dynamics
// --------------------------------------------------------------------------------------------

fn mass_models(m: &Model) -> [MassModel; 2] {
    [
        MassModel::lumped(m),
        MassModel::rigid(m, RigidOptions::default()),
    ]
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut t = Tally::new("M symmetric positive definite (worst: condition number / 1e4)");
    let ms = models();
    let mms: Vec<[MassModel; 2]> = ms.iter().map(mass_models).collect();
    let mut rng = Rng::new(3);
    while t.cases < MASS_MATRIX_CASES {
        let r = rng.below(2);
        let (m, mm) = (&ms[r], &mms[r][rng.below(2)]);
        let Some((pose, theta)) = conditioned(m, &mut rng, m.params.mode) else {
            t.skipped += 1;
            continue;
        };
        let cfg = Configuration::new(m, &pose, &theta).unwrap();
        let d = m.dynamics_terms(mm, &cfg, &rng.sym4([3.0; 4]));
        t.check((d.m - d.m.transpose()).amax(), 1e-14 * d.m.amax(), || {
            format!("M not symmetric: {}", d.m)
        });
        let ev = d.m.symmetric_eigenvalues();
        // Positive definite, with margin: condition number below 1e4 (measured: below 100).
        assert!(ev.min() > 0.0, "eigenvalues {ev} at {pose:?}");
        t.check(ev.max() / ev.min(), 1e4, || {
            format!("eigenvalues {ev} at {pose:?}")
        });
        assert!(d.m.cholesky().is_some(), "no Cholesky factor at {pose:?}");
        t.cases += 1;
    }
    t.finish(MASS_MATRIX_CASES);
}

#[test]
fn mdot_minus_2c_is_skew_along_random_motions() {
    let mut t = Tally::new("theta_dot^T (Mdot - 2C) theta_dot = 0");
    let ms = models();
    let mms: Vec<[MassModel; 2]> = ms.iter().map(mass_models).collect();
    let mut rng = Rng::new(4);
    while t.cases < SKEW_CASES {
        let r = rng.below(2);
        let (m, mm) = (&ms[r], &mms[r][rng.below(2)]);
        let mode = m.params.mode;
        let Some((pose, theta)) = conditioned(m, &mut rng, mode) else {
            t.skipped += 1;
            continue;
        };
        let w = rng.sym4([3.0; 4]);
        let d = m.dynamics_terms(mm, &Configuration::new(m, &pose, &theta).unwrap(), &w);
        // Mdot along the motion: the pose line with velocity J theta_dot (M depends on the
        // configuration only).
        let m_at = |s: f64| -> Matrix4<f64> {
            let x = pose + d.pose_dot * s;
            let cfg = Configuration::at_pose(m, &x, mode).unwrap();
            m.dynamics_terms(mm, &cfg, &Vector4::zeros()).m
        };
        let m_dot = d4(m_at, 1e-4);
        let (lhs, rhs) = (w.dot(&(m_dot * w)), 2.0 * w.dot(&d.c));
        let scale = lhs.abs() + rhs.abs() + w.dot(&(d.m * w));
        t.check((lhs - rhs).abs(), 1e-9 * scale, || {
            format!("w^T Mdot w = {lhs} vs 2 w^T C w = {rhs} at {pose:?}")
        });
        t.cases += 1;
    }
    t.finish(SKEW_CASES);
}

#[test]
fn power_balance_along_random_motions() {
    let mut t = Tally::new("dE/dt = theta_dot . tau (no friction)");
    let ms = models();
    let mms: Vec<[MassModel; 2]> = ms.iter().map(mass_models).collect();
    let none = Friction::none();
    let mut rng = Rng::new(5);
    while t.cases < POWER_CASES {
        let r = rng.below(2);
        let (m, mm) = (&ms[r], &mms[r][rng.below(2)]);
        let mode = m.params.mode;
        let Some((pose, _)) = conditioned(m, &mut rng, mode) else {
            t.skipped += 1;
            continue;
        };
        // A parabola in pose space through the state; the joint motion by the exact joint
        // reference; E = T + V by `energy`, independent of the terms of the inverse dynamics.
        let (v, a) = (
            rng.sym4([0.5, 0.5, 0.5, 3.0]),
            rng.sym4([5.0, 5.0, 5.0, 30.0]),
        );
        let state = |s: f64| {
            let p = pose + v * s + a * (0.5 * s * s);
            let [th, thd, thdd] = m.joint_reference(&p, &(v + a * s), &a, mode).unwrap();
            (Configuration::new(m, &p, &th).unwrap(), thd, thdd)
        };
        let energy = |s: f64| {
            let (cfg, thd, _) = state(s);
            let (tk, vp) = m.energy(mm, &cfg, &thd);
            tk + vp
        };
        let (cfg, thd, thdd) = state(0.0);
        let tau = m.inverse_dynamics(mm, &none, &cfg, &thd, &thdd);
        let power = thd.dot(&tau);
        let de = d4(energy, 1e-4);
        let terms = m.dynamics_terms(mm, &cfg, &thd);
        let scale = thd
            .abs()
            .dot(&((terms.m * thdd).abs() + terms.c.abs() + terms.g.abs()));
        t.check((power - de).abs(), 1e-9 * scale, || {
            format!("power {power} W vs dE/dt {de} W at {pose:?}")
        });
        t.cases += 1;
    }
    t.finish(POWER_CASES);
}

// --------------------------------------------------------------------------------------------
// Time-optimal parameterisation
// --------------------------------------------------------------------------------------------

#[test]
fn time_optimal_profiles_stay_within_random_limits() {
    let mut t = Tally::new("TOPP within random torque and speed limits");
    let ms = models();
    let mut rng = Rng::new(6);
    let (mut points_checked, mut infeasible) = (0usize, 0usize);
    while t.cases < TOPP_RUNS {
        let m = &ms[rng.below(2)];
        let mm = if rng.below(2) == 0 {
            MassModel::lumped(m)
        } else {
            MassModel::rigid(m, RigidOptions::default())
        };
        let friction = if rng.below(2) == 0 {
            Friction::none()
        } else {
            Friction::from_params(&m.params.friction, 0.0)
        };
        // A random line: start in the box, a random direction, 2 to 20 cm (pose-space norm).
        let p0 = m.home + rng.sym4(BOX);
        let dir = rng.sym4([1.0, 1.0, 1.0, 5.0]);
        let dir = dir / dir.norm();
        let length = rng.uniform(0.02, 0.2);
        let n = 8 + rng.below(33);
        let s: Vec<f64> = (0..n).map(|k| length * k as f64 / (n - 1) as f64).collect();
        let zero = Vector4::zeros();
        let point =
            |sk: f64| m.path_point(&mm, &friction, &(p0 + dir * sk), &dir, &zero, m.params.mode);
        let pts: Result<Vec<PathPoint>, Error> = s.iter().map(|&sk| point(sk)).collect();
        let mid: Result<Vec<PathPoint>, Error> =
            s.windows(2).map(|w| point(0.5 * (w[0] + w[1]))).collect();
        let (Ok(pts), Ok(mid)) = (pts, mid) else {
            t.skipped += 1; // leaves the workspace or crosses a singularity
            continue;
        };
        // Torque limits above the static load (else infeasible by design), speed limits
        // finite for half the runs.
        let g_max = pts
            .iter()
            .chain(&mid)
            .map(|p| p.c.amax())
            .fold(0.0, f64::max);
        let limits = ToppLimits {
            torque: Vector4::from_fn(|_, _| g_max * rng.uniform(1.2, 4.0) + rng.uniform(0.5, 20.0)),
            speed: if rng.below(2) == 0 {
                Vector4::repeat(f64::INFINITY)
            } else {
                Vector4::from_fn(|_, _| rng.uniform(0.3, 5.0))
            },
        };
        let prof = match time_optimal(&s, &pts, &mid, &limits, 0.0, 0.0) {
            Ok(p) => p,
            Err(Error::PathInfeasible { .. }) => {
                infeasible += 1;
                t.skipped += 1;
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        // The limits at a path point with s_ddot = u, s_dot^2 = x, for both extremes of the
        // smooth Coulomb term.
        let mut check = |p: &PathPoint, u: f64, x: f64, at: &str| {
            let y = x.max(0.0).sqrt();
            for (j, (t0, t1)) in p
                .torque(u, y, 0.0)
                .iter()
                .zip(&p.torque(u, y, 1.0))
                .enumerate()
            {
                let ratio = t0.abs().max(t1.abs()) / limits.torque[j];
                t.check(ratio - 1.0, 1e-6, || {
                    format!("torque {ratio} of the limit, joint {j} {at}")
                });
                let speed = (p.theta_s[j] * y).abs() / limits.speed[j];
                t.check(speed - 1.0, 1e-6, || {
                    format!("speed {speed} of the limit, joint {j} {at}")
                });
            }
            points_checked += 1;
        };
        for i in 0..n {
            if i + 1 < n {
                check(
                    &pts[i],
                    prof.u_start[i],
                    prof.x[i],
                    &format!("grid {i} (start)"),
                );
                // Middle of interval i: u linear in s, x = x_i + 2 a sigma + (b - a) sigma^2 / h.
                let (a, b, h) = (prof.u_start[i], prof.u_end[i], s[i + 1] - s[i]);
                let x_mid = prof.x[i] + a * h + 0.25 * (b - a) * h;
                check(
                    &mid[i],
                    0.5 * (a + b),
                    x_mid,
                    &format!("middle of interval {i}"),
                );
            }
            if i > 0 {
                check(
                    &pts[i],
                    prof.u_end[i - 1],
                    prof.x[i],
                    &format!("grid {i} (end)"),
                );
            }
        }
        assert_eq!(prof.x[0], 0.0);
        assert_eq!(*prof.x.last().unwrap(), 0.0);
        t.cases += 1;
    }
    t.finish(TOPP_RUNS);
    let _ = writeln!(
        std::io::stderr(),
        "scale: TOPP: {points_checked} path points checked, {infeasible} runs infeasible (typed)"
    );
}

// --------------------------------------------------------------------------------------------
// Control laws on a perfect model
// --------------------------------------------------------------------------------------------

/// One random state of a law's error dynamics: the robot, its model, a configuration, rates
/// and a joint reference near it.
fn law_case(
    name: &str,
    ms: &[Model; 2],
    rng: &mut Rng,
    t: &mut Tally,
    check: impl Fn(
        &Model,
        &MassModel,
        &Configuration,
        &Vector4<f64>,
        [f64; 2],
        &Reference,
        Vector4<f64>,
        &mut Tally,
    ),
) {
    let m = &ms[rng.below(2)];
    let rigid = rng.below(2) == 0;
    let cm = ControllerModel::new(m, None, rigid, Compensation::Params).unwrap();
    let (kp, kd, lam) = (
        rng.uniform(0.0, 1e4),
        rng.uniform(0.0, 300.0),
        rng.uniform(0.0, 1.0),
    );
    let mut law = control::build(name, &[("kp", kp), ("kd", kd), ("lam", lam)], &cm).unwrap();
    let Some((pose, theta)) = conditioned(m, rng, m.params.mode) else {
        t.skipped += 1;
        return;
    };
    let theta_dot = rng.sym4([3.0; 4]);
    let r = Reference {
        pose: m.home,
        pose_dot: Vector4::zeros(),
        theta: theta + rng.sym4([0.05; 4]),
        theta_dot: theta_dot + rng.sym4([0.5; 4]),
        theta_ddot: rng.sym4([50.0; 4]),
    };
    let input = ControlInput {
        t: 0.0,
        period: 2.5e-4,
        sample: true,
        state: JointState {
            pose,
            theta,
            theta_dot,
        },
        configuration: None,
        saturated: [false; 4],
    };
    let tau = law.command(&input, &r).unwrap();
    // The plant: the controller's own mass model and friction (with the law's lambda).
    let mut friction = cm.friction;
    friction.lambda = lam;
    let cfg = Configuration::new(m, &pose, &theta).unwrap();
    let theta_ddot = m
        .forward_dynamics(&cm.mass, &friction, &cfg, &theta_dot, &tau)
        .unwrap();
    check(m, &cm.mass, &cfg, &theta_dot, [kp, kd], &r, theta_ddot, t);
    t.cases += 1;
}

#[test]
fn computed_torque_on_a_perfect_model_has_the_linear_error_dynamics() {
    let mut t = Tally::new("computed torque: e_ddot = -kp e - kd e_dot");
    let ms = models();
    let mut rng = Rng::new(7);
    while t.cases < LAW_CASES {
        law_case(
            "computed_torque",
            &ms,
            &mut rng,
            &mut t,
            |_, _, cfg, thd, [kp, kd], r, thdd, t| {
                let e = wrapped(cfg.theta(), &r.theta);
                let e_dot = thd - r.theta_dot;
                let e_ddot = thdd - r.theta_ddot;
                let resid = e_ddot + e * kp + e_dot * kd;
                let scale =
                    1.0 + thdd.amax() + r.theta_ddot.amax() + kp * e.amax() + kd * e_dot.amax();
                t.check(resid.amax(), 1e-13 * scale, || {
                    format!("e_ddot + kp e + kd e_dot = {resid:?} (kp {kp}, kd {kd})")
                });
            },
        );
    }
    t.finish(LAW_CASES);
}

#[test]
fn pd_with_gravity_compensation_on_a_perfect_model_leaves_the_pd_dynamics() {
    let mut t = Tally::new("PD + gravity: M theta_ddot + C theta_dot = -kp e - kd e_dot");
    let ms = models();
    let mut rng = Rng::new(8);
    while t.cases < LAW_CASES {
        law_case(
            "pd_gravity",
            &ms,
            &mut rng,
            &mut t,
            |m, mm, cfg, thd, [kp, kd], r, thdd, t| {
                let e = wrapped(cfg.theta(), &r.theta);
                let e_dot = thd - r.theta_dot;
                let d = m.dynamics_terms(mm, cfg, thd);
                let lhs = d.m * thdd + d.c;
                let rhs = -e * kp - e_dot * kd;
                let scale = 1.0 + (d.m * thdd).amax() + d.c.amax() + d.g.amax() + rhs.amax();
                t.check((lhs - rhs).amax(), 1e-13 * scale, || {
                    format!("M theta_ddot + C theta_dot = {lhs:?} vs -kp e - kd e_dot = {rhs:?}")
                });
            },
        );
    }
    t.finish(LAW_CASES);
}
