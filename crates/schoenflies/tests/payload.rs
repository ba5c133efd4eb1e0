//! The payload schedule in the plant and in the controller's model (`docs/payload.md`): a
//! constant schedule is the fixed payload bit for bit; a run with a jump is two runs, the
//! second restarted from the first's state with the other payload; the run options carry it.

use std::f64::consts::TAU;

use nalgebra::Vector4;
use schoenflies::control::{self, Compensation, ControlInput, ControllerModel, JointState};
use schoenflies::dynamics::payload::scheduled_params;
use schoenflies::sim::options::Value;
use schoenflies::sim::{
    simulate, CartesianReference, Plant, RunOptions, SimConfig, SimLog, TaskSpacePlant,
};
use schoenflies::{
    Error, Friction, MassModel, MassModelKind, Model, PayloadSchedule, Reference, RobotParams,
    ScheduledMass,
};

fn model() -> Model {
    Model::new(RobotParams::prototype()).unwrap()
}

/// The robot with the schedule's payload `m` [kg] (and its inertia scaled with it).
fn loaded(m: &Model, mass: f64) -> Model {
    let mut l = *m;
    l.params = scheduled_params(&m.params, mass);
    l
}

/// A closed test cycle of period 0.5 s around home (x, z and phi move), sampled at `dt`.
fn reference_grid(m: &Model, dt: f64, n: usize) -> [Vec<f64>; 3] {
    let w = TAU / 0.5;
    let (mut p, mut v, mut a) = (vec![], vec![], vec![]);
    for k in 0..n {
        let t = k as f64 * dt;
        let (s, c) = (w * t).sin_cos();
        let pose = m.home + Vector4::new(0.07 * s, 0.0, 0.01 * (1.0 - c), 0.2 * s);
        let vel = Vector4::new(0.07 * w * c, 0.0, 0.01 * w * s, 0.2 * w * c);
        let acc = Vector4::new(-0.07 * w * w * s, 0.0, 0.01 * w * w * c, -0.2 * w * w * s);
        p.extend_from_slice(pose.as_slice());
        v.extend_from_slice(vel.as_slice());
        a.extend_from_slice(acc.as_slice());
    }
    [p, v, a]
}

/// One closed-loop run of computed torque (`cm`) on `plant` over one 0.5 s cycle at 2 kHz:
/// the logged (theta, tau, pose).
fn run(m: &Model, plant: &TaskSpacePlant, cm: &ControllerModel) -> [Vec<f64>; 3] {
    let (dt, steps) = (5e-4, 1000);
    let [p, v, a] = reference_grid(m, dt, steps + 1);
    let reference = CartesianReference::new(0.0, dt, &p, &v, &a).unwrap();
    let n = steps + 1;
    let mut rows: [Vec<f64>; 9] = core::array::from_fn(|_| vec![0.0; 4 * n]);
    let mut t = vec![0.0; n];
    let [theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, tau, pose, pose_dot, pose_d] =
        &mut rows;
    let mut log = SimLog {
        t: &mut t,
        theta,
        theta_dot,
        theta_d,
        theta_dot_d,
        theta_ddot_d,
        tau,
        pose,
        pose_dot,
        pose_d,
        law_state: &mut [],
    };
    let mut law = control::build("computed_torque", &[("kp", 955.0), ("kd", 60.0)], cm).unwrap();
    let mut plant = plant.clone();
    simulate(
        m,
        &mut plant,
        &mut law,
        &reference,
        &SimConfig::new(dt, steps),
        &mut log,
    )
    .unwrap();
    let [theta, _, _, _, _, tau, pose, ..] = rows;
    [theta, tau, pose]
}

fn plant_of(m: &Model, kind: MassModelKind) -> TaskSpacePlant {
    TaskSpacePlant::new(
        m,
        kind.build(m),
        Friction::from_params(&m.params.friction, 0.0),
        2,
    )
    .unwrap()
}

#[test]
fn a_constant_schedule_is_the_fixed_payload_bit_for_bit() {
    let m = model();
    for kind in [MassModelKind::Rigid, MassModelKind::Lumped] {
        let rigid = kind == MassModelKind::Rigid;
        for mass in [m.params.mass.payload, 2.0, 0.0] {
            // The fixed payload: the robot with that payload (and, for the rigid model, the
            // part's inertia scaled with it: the schedule's rule).
            let fixed_robot = if rigid {
                loaded(&m, mass)
            } else {
                m.with_payload(mass, "payload").unwrap()
            };
            let fixed = plant_of(&fixed_robot, kind);
            let cm_fixed =
                ControllerModel::new(&fixed_robot, None, rigid, Compensation::Params).unwrap();
            let s = PayloadSchedule::constant(0.5, mass).unwrap();
            let scheduled = plant_of(&m, kind)
                .with_schedule(ScheduledMass::of_robot(&m, kind, s))
                .unwrap();
            let cm_scheduled = ControllerModel::new(&m, None, rigid, Compensation::Params)
                .unwrap()
                .with_schedule(s, rigid);
            let a = run(&m, &fixed, &cm_fixed);
            let b = run(&m, &scheduled, &cm_scheduled);
            assert_eq!(a, b, "{kind:?} at {mass} kg");
        }
    }
    // At the robot's own payload, the schedule's model is the robot's model itself.
    let s = PayloadSchedule::constant(1.0, m.params.mass.payload).unwrap();
    let sm = ScheduledMass::of_robot(&m, MassModelKind::Rigid, s);
    assert_eq!(sm.models()[0], MassModel::rigid(&m, Default::default()));
}

/// Step `plant` under computed torque with model `cm` holding home from sample `k0` to `k1`
/// (period `dt`); the states after every step.
fn hold(
    plant: &mut TaskSpacePlant,
    cm: &ControllerModel,
    k0: usize,
    k1: usize,
    dt: f64,
) -> Vec<Vector4<f64>> {
    let m = *plant.model();
    let [theta_d, ..] = m
        .joint_reference(&m.home, &Vector4::zeros(), &Vector4::zeros(), m.params.mode)
        .unwrap();
    let r = Reference {
        pose: m.home,
        pose_dot: Vector4::zeros(),
        theta: theta_d,
        theta_dot: Vector4::zeros(),
        theta_ddot: Vector4::zeros(),
    };
    let mut law = control::build("computed_torque", &[("kp", 400.0), ("kd", 40.0)], cm).unwrap();
    let mut out = vec![];
    for k in k0..k1 {
        let t = k as f64 * dt;
        let s = plant.state();
        let input = ControlInput {
            t,
            period: dt,
            sample: true,
            state: JointState {
                pose: s.pose,
                theta: s.theta,
                theta_dot: s.theta_dot,
            },
            configuration: plant.configuration(),
            saturated: [false; 4],
        };
        let tau = law.command(&input, &r).unwrap();
        plant.step(t, dt, &tau).unwrap();
        let s = plant.state();
        out.push(s.pose);
        out.push(s.pose_dot);
    }
    out
}

#[test]
fn a_jump_is_two_runs_the_second_restarted_from_the_first_s_state() {
    // Picked at sample 300 (t = 0.075 s at 4 kHz): the scheduled plant and controller equal a
    // run with no payload up to there and a run with 1.5 kg restarted from its state.
    let m = model();
    let (dt, jump, end) = (2.5e-4, 300, 700);
    let t_jump = jump as f64 * dt;
    let s = PayloadSchedule::new(1.0, &[(0.0, 0.0), (t_jump, 1.5)]).unwrap();
    let kind = MassModelKind::Rigid;
    // The controller's lumped model (not the plant's rigid one): the platform moves.
    let cm = |robot: &Model| ControllerModel::new(robot, None, false, Compensation::Paper);
    let mut scheduled = plant_of(&m, kind)
        .with_schedule(ScheduledMass::of_robot(&m, kind, s))
        .unwrap();
    scheduled.reset(0.0, &m.home, &Vector4::zeros()).unwrap();
    let cm_s = cm(&m).unwrap().with_schedule(s, false);
    let whole = hold(&mut scheduled, &cm_s, 0, end, dt);

    let (empty, full) = (loaded(&m, 0.0), loaded(&m, 1.5));
    let mut first = plant_of(&empty, kind);
    first.reset(0.0, &m.home, &Vector4::zeros()).unwrap();
    let mut split = hold(&mut first, &cm(&empty).unwrap(), 0, jump, dt);
    let at_jump = first.state();
    let mut second = plant_of(&full, kind);
    second
        .reset(t_jump, &at_jump.pose, &at_jump.pose_dot)
        .unwrap();
    split.extend(hold(&mut second, &cm(&full).unwrap(), jump, end, dt));
    assert_eq!(whole, split);
    // The platform moved after the jump: the test compares motion, not rest.
    let sag = (whole[2 * end - 2] - whole[2 * jump - 2]).norm();
    assert!(sag > 1e-6, "{sag}");
}

#[test]
fn the_run_options_carry_the_plant_s_schedule_and_refuse_it_elsewhere() {
    let m = model();
    let s = PayloadSchedule::pick_and_place(0.5, 0.0, 0.25, 1.0).unwrap();
    let mut o = RunOptions::new();
    o.set("plant_payload", Value::Schedule(&s)).unwrap();
    let plant = o.plant(&m, None).unwrap();
    let sm = plant.schedule().expect("the plant follows the schedule");
    assert_eq!(sm.schedule(), &s);
    assert_eq!(
        plant.mass_over(0.1, 1e-3).carrier_mass,
        MassModel::rigid(&loaded(&m, 1.0), Default::default()).carrier_mass
    );
    assert_eq!(
        plant.mass_over(0.3, 1e-3),
        &MassModel::rigid(&loaded(&m, 0.0), Default::default())
    );
    // A schedule where a number is expected, and a number where a schedule is.
    let e = RunOptions::new()
        .set("max_error", Value::Schedule(&s))
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::Invalid {
                key: "max_error",
                ..
            }
        ),
        "{e}"
    );
    let e = RunOptions::new()
        .set("plant_payload", Value::Real(1.0))
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::Invalid {
                key: "plant_payload",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("schedule"), "{e}");
    // A plant written elsewhere carries its own payload.
    let e = o.check_external_plant().unwrap_err();
    assert!(
        matches!(
            e,
            Error::Invalid {
                key: "plant_payload",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn a_jump_on_a_sample_takes_effect_at_that_sample_despite_rounding() {
    // Samples t_k = k T at 4 kHz and a pick at 0.25 s = sample 1000 (0.25 is not k T exactly
    // in floating point for every k nearby): the model switches at sample 1000, not 1001.
    let m = model();
    for (rate, place) in [(4000.0, 0.25), (3000.0, 0.2), (1000.0, 0.123)] {
        let s = PayloadSchedule::pick_and_place(0.5, 0.0, place, 1.0).unwrap();
        let sm = ScheduledMass::of_robot(&m, MassModelKind::Lumped, s);
        let period = 1.0 / rate;
        let k_place = (place * rate).round() as usize;
        for k in 0..(0.5 * rate) as usize {
            let t = k as f64 * period;
            let expected = if k < k_place { 1.0 } else { 0.0 };
            let held = sm.at(t, period);
            let want = &sm.models()[if expected > 0.0 { 0 } else { 1 }];
            assert_eq!(held, want, "rate {rate}, k = {k}, t = {t}");
        }
    }
}
