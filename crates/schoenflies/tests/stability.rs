//! The one-cycle map and the stability certificate: a run restarted from the loop state it
//! returned continues one long run bit for bit; the Floquet multipliers of a perfect model in
//! continuous time are `exp(p D)` of the closed-loop poles; bad input is named.

use std::f64::consts::TAU;
use std::sync::atomic::{AtomicBool, AtomicUsize};

use nalgebra::Vector4;
use schoenflies::analysis::{stability, StabilityOptions};
use schoenflies::control::ControllerModel;
use schoenflies::sim::{
    simulate, simulate_cycle, CartesianReference, LawSpec, OwnedLog, SimConfig, Start,
    TaskSpacePlant, VelocityEstimator,
};
use schoenflies::{Error, Friction, MassModel, Model, RobotParams};

const D: f64 = 0.5;
const RATE: f64 = 4000.0;
/// A rate whose period 2^-12 s is exact: the sample times `k T` of a long run and of a
/// restarted one are then the same numbers (at 4 kHz they differ in the last bit, and so do
/// the reference's interpolation weights).
const EXACT_RATE: f64 = 4096.0;

/// A smooth closed cycle of period `D` around home (150 mm in x, 25 mm in z, 0.2 rad in phi),
/// sampled at `RATE` for `cycles` cycles; the nodes of every cycle are those of the first,
/// and the last node is the first (a closed grid, bit for bit).
fn grid(model: &Model, cycles: usize) -> [Vec<f64>; 3] {
    grid_at(model, cycles, RATE)
}

fn grid_at(model: &Model, cycles: usize, rate: f64) -> [Vec<f64>; 3] {
    let w = TAU / D;
    let (ax, az, ap) = (0.075, 0.0125, 0.2);
    let n = (D * rate).round() as usize;
    let mut g = [Vec::new(), Vec::new(), Vec::new()];
    for k in 0..=cycles * n {
        let t = (k % n) as f64 / rate;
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
        for (a, v) in g.iter_mut().zip([pose, vel, acc]) {
            a.extend_from_slice(v.as_slice());
        }
    }
    g
}

fn model() -> Model {
    Model::new(RobotParams::prototype()).unwrap()
}

fn spec(model: &Model, name: &str, gains: &[(&str, f64)], rigid: bool) -> LawSpec {
    let mass = if rigid {
        MassModel::rigid(model, Default::default())
    } else {
        MassModel::lumped(model)
    };
    LawSpec {
        name: name.into(),
        gains: gains.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        model: ControllerModel {
            model: *model,
            mass,
            friction: Friction::from_params(&model.params.friction, 0.0),
            schedule: None,
        },
        options: Default::default(),
    }
}

/// A loop with state everywhere: PID integral, filtered velocity, sensor and actuator
/// delays.
fn stateful(steps: usize) -> SimConfig {
    let mut c = SimConfig::new(1.0 / EXACT_RATE, steps);
    c.sensor.velocity = VelocityEstimator::Filtered { cutoff: 400.0 };
    c.sensor.delay = 2;
    c.actuator.delay = 1;
    c
}

#[test]
fn a_run_restarted_from_its_loop_state_continues_one_long_run_bit_for_bit() {
    let m = model();
    let n = (D * EXACT_RATE).round() as usize;
    let law = spec(
        &m,
        "pid_computed_torque",
        &[("kp", 400.0), ("kd", 40.0), ("ki", 2000.0), ("lam", 0.0)],
        false,
    );
    let plant = TaskSpacePlant::rigid(&m);
    let long = grid_at(&m, 2, EXACT_RATE);
    let one = grid_at(&m, 1, EXACT_RATE);
    let offset = Vector4::new(1e-3, -5e-4, 2e-4, 1e-3);

    // Two cycles in one run.
    let mut cfg = stateful(2 * n);
    cfg.initial_offset = offset;
    let r2 = CartesianReference::new(0.0, 1.0 / EXACT_RATE, &long[0], &long[1], &long[2]).unwrap();
    let mut log = OwnedLog {
        t: vec![0.0; 2 * n + 1],
        rows: core::array::from_fn(|_| vec![0.0; 4 * (2 * n + 1)]),
        ..Default::default()
    };
    simulate(
        &m,
        &mut plant.clone(),
        &mut law.build().unwrap(),
        &r2,
        &cfg,
        &mut log.log(2 * n + 1),
    )
    .unwrap();
    let pose_at = |k: usize| &log.rows[6][4 * k..4 * k + 4];
    let pose_dot_at = |k: usize| &log.rows[7][4 * k..4 * k + 4];
    // A torque limit at 70 % of each joint's peak command: the actuator clips, so the clip
    // flags (the PID's anti-windup input) are state that has to carry over.
    let mut limit = [0.0; 4];
    for k in 0..=2 * n {
        for (i, l) in limit.iter_mut().enumerate() {
            *l = f64::max(*l, 0.7 * log.rows[5][4 * k + i].abs());
        }
    }
    cfg.actuator.torque_max = limit;

    // The whole loop state after two cycles in one run of the map.
    let mut none = |_: usize, _: f64| Ok(());
    let (x2_long, sum2) = simulate_cycle(
        &m,
        &mut plant.clone(),
        &mut law.build().unwrap(),
        &r2,
        &cfg,
        Start::Reference,
        &mut none,
    )
    .unwrap();
    assert!(
        sum2.saturation.iter().all(|&k| k > 0),
        "every joint clips: {:?}",
        sum2.saturation
    );

    // The same as two one-cycle maps.
    let mut cfg1 = stateful(n);
    cfg1.initial_offset = offset;
    cfg1.actuator.torque_max = limit;
    let r1 = CartesianReference::new(0.0, 1.0 / EXACT_RATE, &one[0], &one[1], &one[2]).unwrap();
    let (x1, _) = simulate_cycle(
        &m,
        &mut plant.clone(),
        &mut law.build().unwrap(),
        &r1,
        &cfg1,
        Start::Reference,
        &mut none,
    )
    .unwrap();
    assert_eq!(
        x1.x.len(),
        8 + 4 + 8 + 16 + 4,
        "plant, integral, filter, 2 delayed samples, 1 delayed torque"
    );
    let (x2, _) = simulate_cycle(
        &m,
        &mut plant.clone(),
        &mut law.build().unwrap(),
        &r1,
        &cfg1,
        Start::State(&x1),
        &mut none,
    )
    .unwrap();
    // Every part bit for bit: plant, the law's integral, the sensor's previous angles,
    // filter and delay line, the actuator's delay line, and the clip flags.
    assert_eq!(x2.layout, x2_long.layout);
    for (i, (a, b)) in x2.x.iter().zip(&x2_long.x).enumerate() {
        assert_eq!(
            a.to_bits(),
            b.to_bits(),
            "value {i} of the loop state: {a} (two one-cycle runs) vs {b} (one run)"
        );
    }
    assert_eq!(x2.clipped, x2_long.clipped, "the clip flags carry over");
    assert_eq!(x2, x2_long);
    // Without the limit, the one-cycle maps continue `simulate`'s log (the plant part).
    let mut free1 = stateful(n);
    free1.initial_offset = offset;
    let (y1, _) = simulate_cycle(
        &m,
        &mut plant.clone(),
        &mut law.build().unwrap(),
        &r1,
        &free1,
        Start::Reference,
        &mut none,
    )
    .unwrap();
    let (y2, _) = simulate_cycle(
        &m,
        &mut plant.clone(),
        &mut law.build().unwrap(),
        &r1,
        &free1,
        Start::State(&y1),
        &mut none,
    )
    .unwrap();
    assert_eq!(&y1.x[0..4], pose_at(n));
    assert_eq!(&y1.x[4..8], pose_dot_at(n));
    assert_eq!(
        &y2.x[0..4],
        pose_at(2 * n),
        "the second cycle continues the first bit for bit"
    );
    assert_eq!(&y2.x[4..8], pose_dot_at(2 * n));
    // Every part is live: the integral (e integrated, not zero after a cycle with an
    // offset), the filter, the delay lines, and some clip flag set during the cycle.
    assert!(x2.law().iter().any(|z| *z != 0.0));
    assert!(x2.sensor().iter().any(|v| *v != 0.0) && x2.actuator().iter().any(|v| *v != 0.0));
    // A state of another layout is refused by name.
    let mut plain = SimConfig::new(1.0 / EXACT_RATE, n);
    plain.sensor.delay = 0;
    let e = simulate_cycle(
        &m,
        &mut plant.clone(),
        &mut law.build().unwrap(),
        &r1,
        &plain,
        Start::State(&x1),
        &mut none,
    )
    .unwrap_err();
    assert!(matches!(e, Error::Parameter { key: "state", .. }), "{e}");
}

#[test]
fn the_jacobian_acts_on_the_sensor_and_actuator_state_as_the_map_does() {
    // J times a perturbation of a filter, delay-line or delayed-torque value of the orbit
    // is what one cycle run from the perturbed orbit gives: a central difference of two runs,
    // +-10 times the forward difference step (its error O(eps^2), below J's own O(h), about
    // 1e-5 natural units here).
    let m = model();
    let n = (D * EXACT_RATE).round() as usize;
    let one = grid_at(&m, 1, EXACT_RATE);
    let r1 = CartesianReference::new(0.0, 1.0 / EXACT_RATE, &one[0], &one[1], &one[2]).unwrap();
    let plant = TaskSpacePlant::rigid(&m);
    let law = spec(
        &m,
        "computed_torque",
        &[("kp", 4e4), ("kd", 400.0), ("lam", 0.0)],
        false,
    );
    let cfg = stateful(n);
    let (cancel, progress) = (AtomicBool::new(false), AtomicUsize::new(0));
    let s = stability(
        &m,
        &plant,
        &law,
        &r1,
        &cfg,
        &StabilityOptions::default(),
        &cancel,
        &progress,
    )
    .unwrap();
    let mut none = |_: usize, _: f64| Ok(());
    let mut f = |x: &schoenflies::sim::LoopState| {
        simulate_cycle(
            &m,
            &mut plant.clone(),
            &mut law.build().unwrap(),
            &r1,
            &cfg,
            Start::State(x),
            &mut none,
        )
        .unwrap()
        .0
    };
    let eps = 1e-3;
    let first_sensor = 8 + s.orbit.layout.law;
    let mut checked = 0;
    for (j, name) in s.names.iter().enumerate().skip(first_sensor) {
        let mut xp = s.orbit.clone();
        xp.x[j] += eps * s.scales[j];
        let fp = f(&xp);
        let mut xm = s.orbit.clone();
        xm.x[j] -= eps * s.scales[j];
        let fm = f(&xm);
        let col = s.jacobian.column(j);
        let big = col.amax();
        for i in 0..s.names.len() {
            let got = (fp.x[i] - fm.x[i]) / s.scales[i] / (2.0 * eps);
            assert!(
                (got - col[i]).abs() <= 2e-3 * big + 1e-4,
                "d {} / d {}: one run {got}, J {}",
                s.names[i].name,
                name.name,
                col[i]
            );
        }
        // The column is not empty: a delayed value moves the next cycle's state.
        checked += usize::from(big > 1e-2);
    }
    assert!(
        checked > 0,
        "no sensor or actuator value acts on the cycle's end"
    );
}

#[test]
fn a_state_beyond_max_state_is_refused_before_anything_is_allocated() {
    let m = model();
    let n = (D * RATE).round() as usize;
    let one = grid(&m, 1);
    let r1 = CartesianReference::new(0.0, 1.0 / RATE, &one[0], &one[1], &one[2]).unwrap();
    let plant = TaskSpacePlant::rigid(&m);
    let law = spec(
        &m,
        "computed_torque",
        &[("kp", 955.0), ("kd", 1000.0), ("lam", 0.0)],
        false,
    );
    let (cancel, progress) = (AtomicBool::new(false), AtomicUsize::new(0));
    let o = StabilityOptions::default();
    let mut cfg = SimConfig::new(1.0 / RATE, n);
    // 808 values: refused by the delay that makes them, before any cycle run.
    cfg.sensor.delay = 100;
    let e = stability(&m, &plant, &law, &r1, &cfg, &o, &cancel, &progress).unwrap_err();
    assert!(
        matches!(e, Error::Parameter { key: "sensor_delay", value, .. } if value == 100.0),
        "{e}"
    );
    assert!(e.to_string().contains("512"), "{e}");
    cfg.sensor.delay = 0;
    cfg.actuator.delay = 200;
    let e = stability(&m, &plant, &law, &r1, &cfg, &o, &cancel, &progress).unwrap_err();
    assert!(matches!(e, Error::Parameter { key: "delay", .. }), "{e}");
    assert_eq!(
        progress.load(core::sync::atomic::Ordering::Relaxed),
        0,
        "no cycle was run"
    );
    assert_eq!(schoenflies::analysis::MAX_STATE, 512);
}

/// Slowest root of `s^2 + kd s + kp` (real part, and imaginary part if complex).
fn slow_pole(kp: f64, kd: f64) -> (f64, f64) {
    let disc = kd * kd - 4.0 * kp;
    if disc >= 0.0 {
        ((-kd + disc.sqrt()) / 2.0, 0.0)
    } else {
        (-kd / 2.0, (-disc).sqrt() / 2.0)
    }
}

#[test]
fn a_perfect_model_in_continuous_time_has_the_multipliers_exp_p_d() {
    let m = model();
    let n = (D * RATE).round() as usize;
    let one = grid(&m, 1);
    let r1 = CartesianReference::new(0.0, 1.0 / RATE, &one[0], &one[1], &one[2]).unwrap();
    let plant = TaskSpacePlant::rigid(&m);
    let mut cfg = SimConfig::new(1.0 / RATE, n);
    cfg.continuous = true;
    let (cancel, progress) = (AtomicBool::new(false), AtomicUsize::new(0));
    // The paper's gains (slow real pole -0.957 1/s), a faster real pair, a complex pair.
    for (kp, kd) in [(955.0, 1000.0), (100.0, 25.0), (100.0, 4.0)] {
        let law = spec(
            &m,
            "computed_torque",
            &[("kp", kp), ("kd", kd), ("lam", 0.0)],
            true,
        );
        let s = stability(
            &m,
            &plant,
            &law,
            &r1,
            &cfg,
            &StabilityOptions::default(),
            &cancel,
            &progress,
        )
        .unwrap();
        let (re, im) = slow_pole(kp, kd);
        let want = (re * D).exp();
        let rho = s.spectral_radius;
        assert!(
            (rho / want - 1.0).abs() < 0.01,
            "kp {kp} kd {kd}: rho {rho} vs exp(pD) {want}"
        );
        // Four joints: the slow multiplier four times (a complex pair eight times over).
        let k = if im == 0.0 { 4 } else { 8 };
        for mu in &s.multipliers[..k] {
            assert!(
                (mu.norm() / want - 1.0).abs() < 0.01,
                "kp {kp} kd {kd}: {mu}"
            );
            if im != 0.0 {
                // The angle of exp(p D) is im * D (mod 2 pi), up to the sign.
                let d = (mu.arg().abs() - (im * D).rem_euclid(TAU)).abs();
                let d = d.min((TAU - (im * D).rem_euclid(TAU) - mu.arg().abs()).abs());
                assert!(d < 0.01, "kp {kp} kd {kd}: arg {} vs {}", mu.arg(), im * D);
            }
        }
        assert_eq!(s.names.len(), 8);
        assert!(s.residual <= 1e-5, "{}", s.residual);
    }
}

/// The multiplier of `b` nearest to `mu`, and the distance.
fn nearest(mu: &nalgebra::Complex<f64>, b: &[nalgebra::Complex<f64>]) -> f64 {
    b.iter()
        .map(|z| (z - mu).norm())
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_accelerated_start_keeps_the_multipliers_and_saves_a_jacobian() {
    // The default (Anderson-accelerated iteration before the shooting, the Jacobian kept
    // when the orbit is within 0.1 natural units of where it was evaluated) against the plain
    // method (no acceleration, the Jacobian always evaluated at the orbit itself): the same
    // multipliers within 1e-4 (the forward differences' own error is about that: a step of
    // 1e-5 instead of 1e-4 moves them by up to 2.7e-4 on these loops), one Jacobian instead
    // of two. A loop with the paper's slow pole (a real dominant multiplier, the warm-up's end
    // far from the orbit), one with a complex dominant pair, both on a drive with a velocity
    // filter and delays (20 and more state values).
    let m = model();
    let n = (D * EXACT_RATE).round() as usize;
    let one = grid_at(&m, 1, EXACT_RATE);
    let r1 = CartesianReference::new(0.0, 1.0 / EXACT_RATE, &one[0], &one[1], &one[2]).unwrap();
    let plant = TaskSpacePlant::rigid(&m);
    let mut cfg = stateful(n);
    cfg.sensor.delay = 0;
    let (cancel, progress) = (AtomicBool::new(false), AtomicUsize::new(0));
    let plain = StabilityOptions {
        extrapolate: 0,
        reuse_tolerance: 0.0,
        ..StabilityOptions::default()
    };
    for gains in [
        [("kp", 955.0), ("kd", 1000.0), ("lam", 0.5)],
        [("kp", 100.0), ("kd", 20.0), ("lam", 0.0)],
    ] {
        let law = spec(&m, "computed_torque", &gains, false);
        let run = |o: &StabilityOptions| {
            stability(&m, &plant, &law, &r1, &cfg, o, &cancel, &progress).unwrap()
        };
        let (fast, slow) = (run(&StabilityOptions::default()), run(&plain));
        let k = fast.names.len();
        assert!(k >= 20, "{k} state values");
        assert!(
            (fast.spectral_radius - slow.spectral_radius).abs() <= 1e-5,
            "{gains:?}: rho {} vs {} at the orbit",
            fast.spectral_radius,
            slow.spectral_radius
        );
        assert!(slow.spectral_radius > 0.5, "{}", slow.spectral_radius);
        for mu in &fast.multipliers {
            let d = nearest(mu, &slow.multipliers);
            assert!(d <= 1e-4, "{gains:?}: {mu} is {d} from the plain method's");
        }
        // Plain: a Jacobian at the warm-up's end and one at the orbit (2 k runs and more);
        // accelerated: one, plus a few runs of the iteration and the shooting.
        assert!(slow.cycle_runs >= 2 * k, "{}", slow.cycle_runs);
        assert!(
            fast.cycle_runs <= k + 12,
            "{gains:?}: {} cycle runs for {k} state values",
            fast.cycle_runs
        );
        assert!(fast.residual <= 1e-8 && slow.residual <= 1e-8);
    }
}

#[test]
fn bad_input_is_named() {
    let m = model();
    let n = (D * RATE).round() as usize;
    let mut g = grid(&m, 1);
    let plant = TaskSpacePlant::rigid(&m);
    let law = spec(
        &m,
        "computed_torque",
        &[("kp", 955.0), ("kd", 1000.0), ("lam", 0.0)],
        false,
    );
    let (cancel, progress) = (AtomicBool::new(false), AtomicUsize::new(0));
    let o = StabilityOptions::default();
    // Not closed: the end 1 mm off the start.
    g[0][4 * n] += 1e-3;
    let r = CartesianReference::new(0.0, 1.0 / RATE, &g[0], &g[1], &g[2]).unwrap();
    let cfg = SimConfig::new(1.0 / RATE, n);
    let e = stability(&m, &plant, &law, &r, &cfg, &o, &cancel, &progress).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Parameter {
                key: "trajectory",
                ..
            }
        ),
        "{e}"
    );
    g[0][4 * n] -= 1e-3;
    // Not one whole cycle.
    let r = CartesianReference::new(0.0, 1.0 / RATE, &g[0], &g[1], &g[2]).unwrap();
    let short = SimConfig::new(1.0 / RATE, n - 1);
    let e = stability(&m, &plant, &law, &r, &short, &o, &cancel, &progress).unwrap_err();
    assert!(matches!(e, Error::Parameter { key: "steps", .. }), "{e}");
    // A loop unstable per sample (kd T = 3): the first cycle diverges, no orbit.
    let wild = spec(
        &m,
        "computed_torque",
        &[("kp", 1e4), ("kd", 12_000.0), ("lam", 0.0)],
        false,
    );
    let e = stability(&m, &plant, &wild, &r, &cfg, &o, &cancel, &progress).unwrap_err();
    // The message has the figures that apply to a run that diverged, no NaN placeholders.
    let text = e.to_string();
    assert!(
        text.contains("a cycle run diverged") && !text.contains("NaN"),
        "{text}"
    );
    match e {
        Error::NoPeriodicOrbit {
            growth,
            time,
            cycles,
            ..
        } => {
            assert!(
                growth.is_infinite() && time > 0.0 && time < D && cycles == 1,
                "{e}"
            );
        }
        other => panic!("{other}"),
    }
    // The analysis's own options out of range, before any run.
    for bad in [
        StabilityOptions {
            warmup_cycles: 0,
            ..o
        },
        StabilityOptions {
            extrapolate: 1001,
            ..o
        },
        StabilityOptions {
            reuse_tolerance: f64::NAN,
            ..o
        },
        StabilityOptions { step: 0.0, ..o },
        StabilityOptions {
            step: f64::INFINITY,
            ..o
        },
        StabilityOptions {
            tolerance: f64::INFINITY,
            ..o
        },
    ] {
        let before = progress.load(std::sync::atomic::Ordering::Relaxed);
        let e = stability(&m, &plant, &law, &r, &cfg, &bad, &cancel, &progress).unwrap_err();
        assert!(
            matches!(
                e,
                Error::Parameter {
                    key: "stability",
                    ..
                }
            ),
            "{bad:?}: {e}"
        );
        assert_eq!(progress.load(std::sync::atomic::Ordering::Relaxed), before);
    }
    // Cancelled: stops with the interrupt key.
    let cancelled = AtomicBool::new(true);
    let e = stability(&m, &plant, &law, &r, &cfg, &o, &cancelled, &progress).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Invalid {
                key: "interrupt",
                ..
            }
        ),
        "{e}"
    );
}
