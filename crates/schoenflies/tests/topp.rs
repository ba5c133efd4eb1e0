//! Time-optimal parameterisation (`schoenflies::topp`): the path dynamics against the model's
//! inverse dynamics and finite differences of the inverse geometry, the profile against the
//! limits at every grid and check point, optimality against a brute-force bisection of a
//! uniformly scaled motion law, and the typed errors of paths that cannot be followed.

#![allow(clippy::needless_range_loop)]

use nalgebra::Vector4;
use schoenflies::topp::{time_optimal, PathPoint, ToppLimits};
use schoenflies::{Error, Friction, MassModel, Model, RigidOptions, RobotParams};

struct Path {
    model: Model,
    mm: MassModel,
    friction: Friction,
}

/// A straight line from `p0` along the unit direction `dir` (pose-space), `s` in metres.
fn line(s: f64, p0: &Vector4<f64>, dir: &Vector4<f64>) -> [Vector4<f64>; 3] {
    [p0 + dir * s, *dir, Vector4::zeros()]
}

/// A half circle of radius `r` in the x-z plane over `p0`, parameterised by arc length.
fn arc(s: f64, p0: &Vector4<f64>, r: f64) -> [Vector4<f64>; 3] {
    let a = s / r;
    [
        p0 + Vector4::new(-r * a.cos(), 0.0, r * a.sin(), 0.0),
        Vector4::new(a.sin(), 0.0, a.cos(), 0.0),
        Vector4::new(a.cos() / r, 0.0, -a.sin() / r, 0.0),
    ]
}

impl Path {
    fn new(friction: bool) -> Path {
        let model = Model::new(RobotParams::prototype()).unwrap();
        let mm = MassModel::rigid(&model, RigidOptions::default());
        let friction = if friction {
            Friction::from_params(&model.params.friction, 0.0)
        } else {
            Friction::none()
        };
        Path {
            model,
            mm,
            friction,
        }
    }

    fn point(&self, g: &[Vector4<f64>; 3]) -> Result<PathPoint, Error> {
        self.model.path_point(
            &self.mm,
            &self.friction,
            &g[0],
            &g[1],
            &g[2],
            self.model.params.mode,
        )
    }

    /// Grid, points and mid points of `geom` over `[0, length]` with `n` points.
    #[allow(clippy::type_complexity)]
    fn sample(
        &self,
        n: usize,
        length: f64,
        geom: impl Fn(f64) -> [Vector4<f64>; 3],
    ) -> Result<(Vec<f64>, Vec<PathPoint>, Vec<PathPoint>), Error> {
        let s: Vec<f64> = (0..n).map(|k| length * k as f64 / (n - 1) as f64).collect();
        let mut pts = Vec::new();
        for (k, &sk) in s.iter().enumerate() {
            pts.push(self.point(&geom(sk)).map_err(|e| e.at_sample(k))?);
        }
        let mut mid = Vec::new();
        for k in 0..n - 1 {
            mid.push(self.point(&geom(0.5 * (s[k] + s[k + 1])))?);
        }
        Ok((s, pts, mid))
    }
}

fn limits(t: f64) -> ToppLimits {
    ToppLimits {
        torque: Vector4::repeat(t),
        speed: Vector4::repeat(f64::INFINITY),
    }
}

#[test]
fn path_dynamics_is_the_inverse_dynamics_along_the_path() {
    let p = Path::new(true);
    let mut no_coulomb = p.friction;
    no_coulomb.coulomb = [0.0; 4];
    let home = p.model.home;
    for k in 0..5 {
        let s = 0.04 * k as f64;
        let g = arc(s, &home, 0.12);
        let pt = p.point(&g).unwrap();
        // Finite differences of the inverse geometry along the path.
        let h = 1e-5;
        let ik = |ss: f64| {
            p.model
                .inverse_kinematics(&arc(ss, &home, 0.12)[0], p.model.params.mode)
                .unwrap()
        };
        let (tm, t0, tp) = (ik(s - h), ik(s), ik(s + h));
        let d1 = (tp - tm) / (2.0 * h);
        let d2 = (tp - 2.0 * t0 + tm) / (h * h);
        assert!(
            (d1 - pt.theta_s).amax() < 1e-7 * (1.0 + pt.theta_s.amax()),
            "{k}"
        );
        assert!(
            (d2 - pt.theta_ss).amax() < 1e-4 * (1.0 + pt.theta_ss.amax()),
            "{k}"
        );
        for (sd, sdd) in [(0.3, -4.0), (1.7, 12.0), (2.5, 0.0)] {
            let theta_dot = pt.theta_s * sd;
            let theta_ddot = pt.theta_s * sdd + pt.theta_ss * (sd * sd);
            let viscous_only = p.model.inverse_dynamics(
                &p.mm,
                &no_coulomb,
                &schoenflies::Configuration::from_consistent(&p.model, &g[0], &pt.theta).unwrap(),
                &theta_dot,
                &theta_ddot,
            );
            let ours = pt.torque(sdd, sd, 0.0);
            assert!((viscous_only - ours).amax() < 1e-10 * (1.0 + ours.amax()));
            // With Coulomb: the tanh law lies between the two extremes of the path model.
            let full = p.model.inverse_dynamics(
                &p.mm,
                &p.friction,
                &schoenflies::Configuration::from_consistent(&p.model, &g[0], &pt.theta).unwrap(),
                &theta_dot,
                &theta_ddot,
            );
            let hi = pt.torque(sdd, sd, 1.0);
            for j in 0..4 {
                let (lo_j, hi_j) = (ours[j].min(hi[j]), ours[j].max(hi[j]));
                assert!(full[j] >= lo_j - 1e-12 && full[j] <= hi_j + 1e-12);
            }
        }
    }
}

#[test]
fn profile_is_within_the_limits_and_saturates_one_joint_everywhere() {
    for friction in [false, true] {
        let p = Path::new(friction);
        let (s, pts, mid) = p
            .sample(801, 0.12 * std::f64::consts::PI, |s| {
                arc(s, &p.model.home, 0.12)
            })
            .unwrap();
        let lim = limits(40.0);
        let prof = time_optimal(&s, &pts, &mid, &lim, 0.0, 0.0).unwrap();
        assert!(
            prof.torque_ratio.amax() <= 1.0 + 1e-6,
            "{:?}",
            prof.torque_ratio
        );
        assert_eq!(prof.x[0], 0.0);
        assert_eq!(*prof.x.last().unwrap(), 0.0);
        // At every interior grid point, on both sides (the s_ddot that starts the next
        // interval and the one that ends the previous), one joint is at its limit (0.5 %).
        let n = s.len();
        let ratio = |p: &PathPoint, u: f64, x: f64| {
            let y = x.sqrt();
            let (t0, t1) = (p.torque(u, y, 0.0), p.torque(u, y, 1.0));
            (0..4)
                .map(|j| t0[j].abs().max(t1[j].abs()) / 40.0)
                .fold(0.0, f64::max)
        };
        let mut low = 0;
        for i in 1..n - 1 {
            for r in [
                ratio(&pts[i], prof.u_start[i], prof.x[i]),
                ratio(&pts[i], prof.u_end[i - 1], prof.x[i]),
            ] {
                assert!(r <= 1.0 + 1e-6, "grid point {i}: ratio {r}");
                if r < 0.995 {
                    low += 1;
                }
            }
        }
        // Only at the few switches between accelerating and braking (one interval each).
        assert!(low <= 6, "{low} grid points below 99.5 % of the limit");
        // Duration from the profile is the sum of 2 ds / (y_i + y_i+1).
        assert!(prof.duration() > 0.0 && prof.duration().is_finite());
    }
}

#[test]
fn time_optimal_beats_every_uniformly_scaled_motion_law() {
    // Brute force: a cycloidal rest-to-rest law along the same straight line, its duration
    // bisected to the shortest one within the torque limit (checked on a fine time grid by
    // the model's own inverse dynamics), must not be faster than the time-optimal profile.
    let p = Path::new(true);
    let dir = Vector4::new(1.0, 0.0, 0.0, 0.0);
    let p0 = p.model.home - dir * 0.15;
    let length = 0.3;
    let lim = 30.0;
    let (s, pts, mid) = p.sample(601, length, |s| line(s, &p0, &dir)).unwrap();
    let prof = time_optimal(&s, &pts, &mid, &limits(lim), 0.0, 0.0).unwrap();
    let peak = |dur: f64| {
        let mut worst = 0.0f64;
        for k in 0..=400 {
            let tau = k as f64 / 400.0;
            let two_pi = 2.0 * std::f64::consts::PI;
            let q = tau - (two_pi * tau).sin() / two_pi;
            let dq = (1.0 - (two_pi * tau).cos()) / dur;
            let ddq = two_pi * (two_pi * tau).sin() / (dur * dur);
            let (pose, pose_dot, pose_ddot) = (
                p0 + dir * (q * length),
                dir * (dq * length),
                dir * (ddq * length),
            );
            let [th, thd, thdd] = p
                .model
                .joint_reference(&pose, &pose_dot, &pose_ddot, p.model.params.mode)
                .unwrap();
            let t = p.model.inverse_dynamics(
                &p.mm,
                &p.friction,
                &schoenflies::Configuration::from_consistent(&p.model, &pose, &th).unwrap(),
                &thd,
                &thdd,
            );
            worst = worst.max(t.amax());
        }
        worst
    };
    let (mut lo, mut hi) = (0.01, 5.0);
    assert!(peak(hi) < lim && peak(lo) > lim);
    for _ in 0..40 {
        let m = 0.5 * (lo + hi);
        if peak(m) > lim {
            lo = m;
        } else {
            hi = m;
        }
    }
    let t_opt = prof.duration();
    assert!(
        t_opt <= hi,
        "time-optimal {t_opt} s vs scaled cycloidal {hi} s"
    );
    // And not absurdly faster: a bang-bang profile gains a bounded factor on a cycloid.
    assert!(
        t_opt > 0.4 * hi,
        "time-optimal {t_opt} s vs scaled cycloidal {hi} s"
    );
}

#[test]
fn speed_limits_are_respected() {
    let p = Path::new(false);
    let dir = Vector4::new(1.0, 0.0, 0.0, 0.0);
    let p0 = p.model.home - dir * 0.15;
    let (s, pts, mid) = p.sample(401, 0.3, |s| line(s, &p0, &dir)).unwrap();
    let free = time_optimal(&s, &pts, &mid, &limits(60.0), 0.0, 0.0).unwrap();
    let mut lim = limits(60.0);
    lim.speed = Vector4::repeat(3.0); // rad/s
    let slow = time_optimal(&s, &pts, &mid, &lim, 0.0, 0.0).unwrap();
    assert!(slow.speed_ratio.amax() <= 1.0 + 1e-6);
    assert!(slow.speed_ratio.amax() > 0.999, "{:?}", slow.speed_ratio);
    assert!(slow.duration() > free.duration());
}

#[test]
fn torque_limit_below_the_gravity_load_names_the_point_and_the_joint() {
    let p = Path::new(false);
    let dir = Vector4::new(1.0, 0.0, 0.0, 0.0);
    let p0 = p.model.home - dir * 0.1;
    let (s, pts, mid) = p.sample(101, 0.2, |s| line(s, &p0, &dir)).unwrap();
    let g_max = pts.iter().map(|q| q.c.amax()).fold(0.0, f64::max);
    let e = time_optimal(&s, &pts, &mid, &limits(0.5 * g_max), 0.0, 0.0).unwrap_err();
    match e {
        Error::PathInfeasible {
            sample,
            limb,
            needed,
            limit,
            ..
        } => {
            assert!(sample.0.is_some());
            let j = limb.unwrap();
            assert!(needed > limit, "{e}");
            assert!((limit - 0.5 * g_max).abs() < 1e-12);
            let k = sample.0.unwrap();
            assert!((pts[k].c[j].abs() - needed).abs() < 1e-12);
        }
        other => panic!("unexpected {other}"),
    }
    let msg = e.to_string();
    assert!(msg.contains("limb") && msg.contains("s = "), "{msg}");
}

#[test]
fn a_path_out_of_the_workspace_is_an_unreachable_error_at_its_sample() {
    let p = Path::new(false);
    let dir = Vector4::new(0.0, 0.0, -1.0, 0.0);
    // Straight down from home by 1 m: leaves the workspace part way.
    let e = p
        .sample(101, 1.0, |s| line(s, &p.model.home, &dir))
        .unwrap_err();
    assert!(matches!(e, Error::Unreachable { .. }), "{e}");
    let k = e.sample().unwrap();
    assert!(k > 0 && k < 100);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let p = Path::new(false);
    let dir = Vector4::new(1.0, 0.0, 0.0, 0.0);
    let (s, pts, mid) = p.sample(11, 0.1, |s| line(s, &p.model.home, &dir)).unwrap();
    assert!(matches!(
        time_optimal(&s, &pts[..5], &mid, &limits(50.0), 0.0, 0.0),
        Err(Error::Shape { .. })
    ));
    assert!(matches!(
        time_optimal(&s, &pts, &mid[..3], &limits(50.0), 0.0, 0.0),
        Err(Error::Shape { .. })
    ));
    let mut bad = limits(50.0);
    bad.torque[2] = f64::NAN;
    assert!(matches!(
        time_optimal(&s, &pts, &mid, &bad, 0.0, 0.0),
        Err(Error::Parameter {
            key: "torque_limits",
            limb: Some(2),
            ..
        })
    ));
    let mut rev = s.clone();
    rev[4] = rev[3];
    assert!(matches!(
        time_optimal(&rev, &pts, &mid, &limits(50.0), 0.0, 0.0),
        Err(Error::Parameter { key: "s", .. })
    ));
    assert!(matches!(
        time_optimal(&s, &pts, &mid, &limits(50.0), -1.0, 0.0),
        Err(Error::Parameter {
            key: "s_dot_start",
            ..
        })
    ));
    // The paper's lambda term is refused by the path dynamics.
    let g = line(0.0, &p.model.home, &dir);
    let e = p
        .model
        .path_point(
            &p.mm,
            &Friction::paper(0.5),
            &g[0],
            &g[1],
            &g[2],
            p.model.params.mode,
        )
        .unwrap_err();
    assert!(matches!(
        e,
        Error::Parameter {
            key: "friction.lambda",
            ..
        }
    ));
}
