//! A loop closed through the ABI (controller step + simulated plant) gives the core loop's
//! (`schoenflies::sim::simulate`) torques, for every law: the ABI adds no arithmetic of its
//! own to the control law.

mod common;

use std::ptr;

use common::*;
use schoenflies::control::{self, ControlLaw, ControllerModel, LawOptions, OptionValue};
use schoenflies::sim::{
    simulate, ActuatorConfig, CartesianReference, SimConfig, SimLog, TaskSpacePlant,
};
use schoenflies::{Friction, MassModel, Model, PayloadSchedule, RobotParams};
use schoenflies_c::*;

const PERIOD: f64 = 1.0 / 4000.0;
const STEPS: usize = 2000;

/// The core law a spec of `common::spec_of` describes, built by the registry directly.
fn core_law(model: &Model, law: &str) -> Box<dyn ControlLaw + Send> {
    let p = &model.params;
    let cm = |mass, friction| ControllerModel {
        model: *model,
        mass,
        friction,
        schedule: None,
    };
    let lumped = MassModel::lumped(model);
    match law {
        "computed_torque" => control::build(
            law,
            &[("kp", 955.0), ("kd", 1000.0), ("lam", 0.5)],
            &cm(lumped, Friction::paper(0.0)),
        ),
        "pid_computed_torque" => control::build(
            law,
            &[
                ("kp", 955.0),
                ("kd", 1000.0),
                ("ki", 2000.0),
                ("integral_limit", 0.05),
                ("lam", 0.5),
            ],
            &cm(
                MassModel::rigid(model, Default::default()),
                Friction::from_params(&p.friction, 0.0),
            ),
        ),
        "pd" => control::build(
            law,
            &[("kp", 60.0), ("kd", 3.0)],
            &cm(lumped, Friction::none()),
        ),
        "pd_gravity" => control::build(
            law,
            &[("kp", 60.0), ("kd", 3.0), ("lam", 0.0)],
            &cm(
                MassModel::rigid(model, Default::default()),
                Friction::from_params(&p.friction, 0.0),
            ),
        ),
        "pd_feedforward" => control::build(
            law,
            &[("kp", 60.0), ("kd", 3.0), ("lam", 0.2)],
            &cm(lumped, Friction::paper(0.0)),
        ),
        "adaptive_computed_torque" => {
            let schedule = PayloadSchedule::new(0.5, &[(0.0, 1.0), (0.25, 0.0)]).unwrap();
            let options = LawOptions(vec![
                (
                    "bounds".into(),
                    OptionValue::Bounds(vec![("payload".into(), 0.0, 5.0)]),
                ),
                ("gripper".into(), OptionValue::Schedule(Box::new(schedule))),
            ]);
            control::build_with(
                law,
                &[],
                &cm(
                    MassModel::rigid(model, Default::default()),
                    Friction::from_params(&p.friction, 0.0),
                ),
                &options,
            )
        }
        "adaptive_computed_torque base" => {
            let options = LawOptions(vec![
                ("adapt".into(), OptionValue::Text("base".into())),
                (
                    "bounds".into(),
                    OptionValue::Bounds(vec![("slider_mass".into(), 0.0, f64::INFINITY)]),
                ),
            ]);
            control::build_with(
                "adaptive_computed_torque",
                &[("sigma", 2.0)],
                &cm(
                    MassModel::rigid(model, Default::default()),
                    Friction::from_params(&p.friction, 0.0),
                ),
                &options,
            )
        }
        _ => unreachable!(),
    }
    .unwrap()
}

#[test]
fn abi_loop_equals_the_core_loop() {
    let model = Model::new(RobotParams::prototype()).unwrap();
    let h = [model.home[0], model.home[1], model.home[2], model.home[3]];
    let mut nodes = [Vec::new(), Vec::new(), Vec::new()];
    for k in 0..=STEPS {
        let r = reference(&h, k as f64 * PERIOD);
        for d in 0..3 {
            nodes[d].extend_from_slice(&r[d]);
        }
    }
    let reference_grid =
        CartesianReference::new(0.0, PERIOD, &nodes[0], &nodes[1], &nodes[2]).unwrap();
    let robot = robot();
    for law in LAWS {
        let n = STEPS + 1;
        let mut bufs: Vec<Vec<f64>> = (0..9).map(|_| vec![0.0; 4 * n]).collect();
        let mut t = vec![0.0; n];
        {
            let [theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d, tau, pose, pose_dot, pose_d] =
                &mut bufs[..]
            else {
                unreachable!()
            };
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
            let mut cfg = SimConfig::new(PERIOD, STEPS);
            cfg.actuator = ActuatorConfig::limited(model.params.limits.torque_max);
            let mut plant = TaskSpacePlant::rigid(&model);
            let mut law = core_law(&model, law);
            simulate(
                &model,
                &mut plant,
                &mut law,
                &reference_grid,
                &cfg,
                &mut log,
            )
            .unwrap();
        }
        let want = &bufs[5];

        let ctl = controller(robot, spec_of(law)).unwrap();
        let mut plant = ptr::null_mut();
        let z = |k: usize, d: usize| {
            [
                nodes[d][4 * k],
                nodes[d][4 * k + 1],
                nodes[d][4 * k + 2],
                nodes[d][4 * k + 3],
            ]
        };
        unsafe {
            assert_eq!(
                sf_plant_new(
                    robot,
                    c"".as_ptr(),
                    z(0, 0).as_ptr(),
                    z(0, 1).as_ptr(),
                    &mut plant
                ),
                SfStatus::SfOk
            );
        }
        let mut worst = 0.0f64;
        let (mut p, mut pd, mut th, mut thd, mut tau) =
            ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        for k in 0..=STEPS {
            let tk = k as f64 * PERIOD;
            let (r, rd, rdd) = (z(k, 0), z(k, 1), z(k, 2));
            unsafe {
                assert_eq!(
                    sf_plant_state(
                        plant,
                        p.as_mut_ptr(),
                        pd.as_mut_ptr(),
                        th.as_mut_ptr(),
                        thd.as_mut_ptr()
                    ),
                    SfStatus::SfOk
                );
                let s = sf_controller_step(
                    ctl,
                    tk,
                    th.as_ptr(),
                    thd.as_ptr(),
                    r.as_ptr(),
                    rd.as_ptr(),
                    rdd.as_ptr(),
                    tau.as_mut_ptr(),
                );
                assert_eq!(s, SfStatus::SfOk, "{law} at step {k}: {}", last_error());
                if k < STEPS {
                    assert_eq!(sf_plant_step(plant, tau.as_ptr(), PERIOD), SfStatus::SfOk);
                }
            }
            for i in 0..4 {
                worst = worst.max((tau[i] - want[4 * k + i]).abs());
            }
        }
        let peak = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        println!("{law}: max |tau_abi - tau_core| = {worst:.3e} N m (peak {peak:.3} N m)");
        assert!(peak > 0.1);
        // Bit for bit until one of two roundings enters: the laws with a model at the measured
        // state find the pose by forward geometry (converged to ~1e-15 m) where the core loop
        // knows the plant's exact kinematics, and where `k T / T != k` in floating point the
        // core's reference interpolates a hair (s ~ 1e-13) off the node this loop reads (fed
        // the core's interpolated samples instead, `pd` and `pd_feedforward` agree exactly).
        // The closed loop carries those ~1e-15 N m to a few 1e-13 N m over the run.
        assert!(worst <= 1e-12, "{law}: {worst:e}");
        unsafe {
            sf_plant_free(plant);
            sf_controller_free(ctl);
        }
    }
    unsafe { sf_robot_free(robot) };
}
