//! The ABI on good and bad input: round trips against the core, and every bad input (NULL,
//! NaN, unreachable pose, malformed spec or robot file, wrong handle, wrong robot, time going
//! backwards) gives its status code and a message naming the value and where, never a crash.

mod common;

use std::ffi::{c_char, CStr, CString};
use std::ptr;

use common::*;
use schoenflies::{Model, RobotParams};
use schoenflies_c::*;

const PROTOTYPE_TOML: &str = include_str!("../../../python/schoenflies/data/prototype.toml");

fn ok(s: SfStatus) {
    assert_eq!(s, SfStatus::SfOk, "{}", last_error());
}

fn err(s: SfStatus, want: SfStatus, needles: &[&str]) {
    assert_eq!(s, want, "{}", last_error());
    let m = last_error();
    for n in needles {
        assert!(m.contains(n), "message {m:?} lacks {n:?}");
    }
}

#[test]
fn robot_file_reads_as_the_prototype_and_geometry_round_trips() {
    let r = robot_from(PROTOTYPE_TOML).unwrap();
    let core = Model::new(RobotParams::prototype()).unwrap();
    assert_eq!(
        home(r),
        [core.home[0], core.home[1], core.home[2], core.home[3]]
    );
    let pose = [
        core.home[0] + 0.05,
        core.home[1] - 0.03,
        core.home[2] + 0.02,
        0.7,
    ];
    let (mut theta, mut back) = ([0.0; 4], [0.0; 4]);
    unsafe {
        ok(sf_inverse_kinematics(r, pose.as_ptr(), theta.as_mut_ptr()));
        let h = home(r);
        ok(sf_forward_kinematics(
            r,
            theta.as_ptr(),
            h.as_ptr(),
            back.as_mut_ptr(),
        ));
    }
    let want = core
        .inverse_kinematics(&pose.into(), core.params.mode)
        .unwrap();
    assert_eq!(theta, [want[0], want[1], want[2], want[3]]);
    for i in 0..4 {
        assert!((back[i] - pose[i]).abs() < 1e-12, "{back:?} vs {pose:?}");
    }
    // The joint reference against central differences of inverse geometry along a line.
    let (pd, pdd) = ([0.3, -0.2, 0.1, 2.0], [1.0, 2.0, -3.0, 5.0]);
    let (mut th, mut thd, mut thdd) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    unsafe {
        ok(sf_joint_reference(
            r,
            pose.as_ptr(),
            pd.as_ptr(),
            pdd.as_ptr(),
            th.as_mut_ptr(),
            thd.as_mut_ptr(),
            thdd.as_mut_ptr(),
        ))
    };
    let ik = |s: f64| {
        let p: [f64; 4] = core::array::from_fn(|i| pose[i] + pd[i] * s + 0.5 * pdd[i] * s * s);
        let mut out = [0.0; 4];
        unsafe { ok(sf_inverse_kinematics(r, p.as_ptr(), out.as_mut_ptr())) };
        out
    };
    let hs = 1e-4;
    let (a, b) = (ik(hs), ik(-hs));
    for i in 0..4 {
        let v = (a[i] - b[i]) / (2.0 * hs);
        let acc = (a[i] - 2.0 * th[i] + b[i]) / (hs * hs);
        assert!(
            (v - thd[i]).abs() < 1e-6 * (1.0 + thd[i].abs()),
            "theta_dot {i}: {v} vs {}",
            thd[i]
        );
        assert!(
            (acc - thdd[i]).abs() < 1e-3 * (1.0 + thdd[i].abs()),
            "theta_ddot {i}: {acc} vs {}",
            thdd[i]
        );
    }
    unsafe { ok(sf_robot_free(r)) };
}

#[test]
fn bad_robot_files_name_the_key() {
    let case = |text: &str, want: SfStatus, needles: &[&str]| match robot_from(text) {
        Ok(_) => panic!("accepted, wanted {needles:?}"),
        Err((s, m)) => {
            assert_eq!(s, want, "{m}");
            for n in needles {
                assert!(m.contains(n), "{m:?} lacks {n:?}");
            }
        }
    };
    case(
        "[geometry",
        SfStatus::SfErrParse,
        &["sf_robot_from_toml: robot: not valid TOML", "line 1"],
    );
    case(
        &PROTOTYPE_TOML.replace("b = 0.3", "b = -0.3"),
        SfStatus::SfErrParameter,
        &["geometry.b", "-0.3"],
    );
    case(
        &PROTOTYPE_TOML.replace("l = 0.6 ", "l = \"long\" "),
        SfStatus::SfErrParameter,
        &["`geometry.l` must be a number, got a string"],
    );
    case(
        &PROTOTYPE_TOML.replace("offset = 0.0", "offset = nan"),
        SfStatus::SfErrParameter,
        &["`platform.offset` = NaN must be finite"],
    );
    // Keys of earlier versions name their replacement.
    case(
        &PROTOTYPE_TOML.replace("[geometry]\n", "[geometry]\nh = 0.05\n"),
        SfStatus::SfErrParameter,
        &["`geometry.h` was renamed to `platform.lead`"],
    );
    case(
        &PROTOTYPE_TOML.replacen("platform = \"slider\"", "upper = true", 1),
        SfStatus::SfErrParameter,
        &["`limb[1].upper` was renamed to `limb.platform`", "slider"],
    );
    case(
        &PROTOTYPE_TOML.replace("kind = \"translating\"", "kind = \"arc\""),
        SfStatus::SfErrParameter,
        &[
            "platform.kind",
            "\"arc\"",
            "expected one of \"translating\"",
        ],
    );
    case(
        &PROTOTYPE_TOML.replace("working_mode = \"-+-+\"", "working_mode = \"-+x+\""),
        SfStatus::SfErrParameter,
        &["geometry.working_mode", "-+x+"],
    );
    case(
        &PROTOTYPE_TOML.replace("payload = 1.0", "payload_mass = 1.0"),
        SfStatus::SfErrParameter,
        &["`inertia.payload_mass` is not a key of [inertia] (its keys: "],
    );
    case(
        &PROTOTYPE_TOML.replace("payload = 1.0", "paylod = 1.0"),
        SfStatus::SfErrParameter,
        &["`inertia.paylod` is not a key of [inertia]; did you mean `inertia.payload`?"],
    );
    case(
        &PROTOTYPE_TOML.replace("coulomb = [0.2, 0.2, 0.2, 0.2]", "coulomb = [0.2, 0.2]"),
        SfStatus::SfErrParameter,
        &["friction.coulomb", "4 numbers", "got 2"],
    );
    case(
        &PROTOTYPE_TOML.replacen("platform = \"slider\"", "platform = 1", 1),
        SfStatus::SfErrParameter,
        &["`limb[1].platform` must be a string, got a number"],
    );
    case(
        &PROTOTYPE_TOML.replacen("base = [-0.28, 0.114, 0.0]", "base = [-0.28, 0.114]", 1),
        SfStatus::SfErrParameter,
        &["limb[2].base"],
    );
    case(
        &PROTOTYPE_TOML.replace("velocity_scale = 0.05", ""),
        SfStatus::SfErrParameter,
        &["`friction.velocity_scale` is missing [rad/s]"],
    );
    // A robot whose arms are too short to assemble anywhere: the core's check.
    let short = PROTOTYPE_TOML
        .replace("b = 0.3 ", "b = 0.02 ")
        .replace("l = 0.6 ", "l = 0.02 ")
        .replace("arm_com = 0.12", "arm_com = 0.01");
    case(&short, SfStatus::SfErrParameter, &["sf_robot_from_toml"]);
    let limb = PROTOTYPE_TOML.find("[[limb]]  # limb 4").unwrap();
    case(
        &PROTOTYPE_TOML[..limb],
        SfStatus::SfErrParameter,
        &["expected 4 [[limb]] tables, got 3"],
    );
    // Not UTF-8 and NULL.
    let bytes = b"b = \xff\0";
    let mut r = ptr::dangling_mut();
    unsafe {
        err(
            sf_robot_from_toml(bytes.as_ptr() as *const c_char, &mut r),
            SfStatus::SfErrParse,
            &["not valid UTF-8"],
        );
        assert!(r.is_null(), "a failed constructor leaves NULL");
        err(
            sf_robot_from_toml(ptr::null(), &mut r),
            SfStatus::SfErrNullPointer,
            &["`text` is NULL"],
        );
        let t = CString::new(PROTOTYPE_TOML).unwrap();
        err(
            sf_robot_from_toml(t.as_ptr(), ptr::null_mut()),
            SfStatus::SfErrNullPointer,
            &["`out` is NULL"],
        );
    }
}

#[test]
fn bad_geometry_input() {
    let r = robot();
    let h = home(r);
    let (mut out, z) = ([7.0; 4], [0.0; 4]);
    unsafe {
        err(
            sf_inverse_kinematics(r, [h[0] + 2.0, h[1], h[2], 0.0].as_ptr(), out.as_mut_ptr()),
            SfStatus::SfErrUnreachable,
            &["sf_inverse_kinematics", "unreachable for limb"],
        );
        assert_eq!(out, [7.0; 4], "an error writes no output");
        err(
            sf_inverse_kinematics(r, [h[0], f64::NAN, h[2], 0.0].as_ptr(), out.as_mut_ptr()),
            SfStatus::SfErrNonFinite,
            &["pose has a non-finite value NaN in component 1"],
        );
        err(
            sf_inverse_kinematics(r, ptr::null(), out.as_mut_ptr()),
            SfStatus::SfErrNullPointer,
            &["`pose` is NULL"],
        );
        err(
            sf_inverse_kinematics(r, h.as_ptr(), ptr::null_mut()),
            SfStatus::SfErrNullPointer,
            &["`theta` is NULL"],
        );
        err(
            sf_inverse_kinematics(ptr::null(), h.as_ptr(), out.as_mut_ptr()),
            SfStatus::SfErrNullPointer,
            &["`robot` is NULL"],
        );
        err(
            sf_forward_kinematics(
                r,
                [f64::INFINITY, 0.0, 0.0, 0.0].as_ptr(),
                h.as_ptr(),
                out.as_mut_ptr(),
            ),
            SfStatus::SfErrNonFinite,
            &["theta", "inf"],
        );
        err(
            sf_forward_kinematics(r, z.as_ptr(), ptr::null(), out.as_mut_ptr()),
            SfStatus::SfErrNullPointer,
            &["`guess` is NULL"],
        );
        err(
            sf_joint_reference(
                r,
                h.as_ptr(),
                [0.0, f64::NAN, 0.0, 0.0].as_ptr(),
                z.as_ptr(),
                out.as_mut_ptr(),
                out.as_mut_ptr(),
                out.as_mut_ptr(),
            ),
            SfStatus::SfErrNonFinite,
            &["pose_dot", "component 1"],
        );
        sf_robot_free(r);
    }
}

#[test]
fn bad_controller_specs_name_the_key() {
    let r = robot();
    let case = |spec: &str, want: SfStatus, needles: &[&str]| match controller(r, spec) {
        Ok(_) => panic!("accepted: {spec}"),
        Err((s, m)) => {
            assert_eq!(s, want, "{spec}: {m}");
            assert!(m.starts_with("sf_controller_new: "), "{m}");
            for n in needles {
                assert!(m.contains(n), "{spec}: {m:?} lacks {n:?}");
            }
        }
    };
    case(
        "law = \"computed_torque\"\nkp = -5",
        SfStatus::SfErrParameter,
        &["parameter `kp` = -5: a gain must be finite and >= 0"],
    );
    case(
        r#"{"law": "pd", "kp": 1, "kd": 1, "torque_limits": [1, 0, 1, 1]}"#,
        SfStatus::SfErrParameter,
        &["torque_limits", "of limb 2", "= 0"],
    );
    case(
        r#"{"law": "pd", "kp": 1, "kd": 1, "torque_limits": null}"#,
        SfStatus::SfErrParameter,
        &["`torque_limits` must be a number [N m] or \"inf\""],
    );
    case(
        "law = 'pd_gravity'\nkp = 1\nkd = 1\nlam = -0.5",
        SfStatus::SfErrParameter,
        &["`lam` = -0.5"],
    );
    case(
        "law = 'computed_torque'\nki = 10",
        SfStatus::SfErrParameter,
        &["`ki` is not a key of the spec"],
    );
    case(
        "law = 'PD'",
        SfStatus::SfErrParameter,
        &["`law` = \"PD\": expected one of \"computed_torque\", \"pid_computed_torque\", \"pd\""],
    );
    case(
        r#"{"law": "pd", "kp": 1"#,
        SfStatus::SfErrParse,
        &["spec: not valid JSON", "line 1"],
    );
    case(
        "law = computed_torque",
        SfStatus::SfErrParse,
        &["spec: not valid TOML"],
    );
    case("", SfStatus::SfErrParameter, &["`law` is missing"]);
    // A rate whose period 1 / rate the core cannot step (5e-324 Hz: an infinite period; every
    // step failed after the controller was accepted) or out of any loop's range: refused at
    // creation, naming the key and the value.
    for (rate, shown) in [
        ("5e-324", "5e-324 Hz"),
        ("0", "= 0 Hz"),
        ("-4000", "= -4000 Hz"),
        ("1e-4", "= 0.0001 Hz"),
        ("2e9", "= 2e9 Hz"),
        ("1e300", "= 1e300 Hz"),
    ] {
        for spec in [
            format!("law = 'pd'\nkp = 1\nkd = 1\ncontrol_rate = {rate}"),
            format!(r#"{{"law": "pd", "kp": 1, "kd": 1, "control_rate": {rate}}}"#),
        ] {
            case(
                &spec,
                SfStatus::SfErrParameter,
                &["`control_rate`", shown, "must be within 0.001 to 1e9 Hz"],
            );
        }
    }
    case(
        "law = 'pd'\nkp = 1\nkd = 1\ncontrol_rate = inf",
        SfStatus::SfErrParameter,
        &["`control_rate` = inf must be finite"],
    );
    // A key given twice: TOML's parser refuses it; JSON's kept the last one silently.
    case(
        r#"{"law": "pd", "kp": 1, "kd": 1, "kp": 2}"#,
        SfStatus::SfErrParse,
        &["spec: not valid JSON", "duplicate key `kp`", "line 1"],
    );
    case(
        "{\n  \"law\": \"pd\",\n  \"law\": \"pd\",\n  \"kp\": 1, \"kd\": 1\n}",
        SfStatus::SfErrParse,
        &["duplicate key `law`", "line 3"],
    );
    case(
        "law = 'pd'\nkp = 1\nkd = 1\nkp = 2",
        SfStatus::SfErrParse,
        &["spec: not valid TOML", "duplicate key", "kp"],
    );
    // The payload override is the core's (RobotParams::with_payload): the range of
    // inertia.payload's schema row, by the option's name.
    case(
        "law = 'pd_gravity'\nkp = 1\nkd = 1\npayload = -0.5",
        SfStatus::SfErrParameter,
        &["payload", "-0.5", "must not be negative"],
    );
    case(
        "law = 'pd_gravity'\nkp = 1\nkd = 1\npayload = 2000",
        SfStatus::SfErrParameter,
        &["payload", "2000", "outside [0, 1000] kg"],
    );
    case(
        r#"{"law": 3}"#,
        SfStatus::SfErrParameter,
        &["`law` must be a string, got a number"],
    );
    unsafe {
        let mut out = ptr::dangling_mut();
        err(
            sf_controller_new(r, ptr::null(), &mut out),
            SfStatus::SfErrNullPointer,
            &["`spec` is NULL"],
        );
        assert!(out.is_null());
        err(
            sf_controller_new(ptr::null(), c"law = 'pd'".as_ptr(), &mut out),
            SfStatus::SfErrNullPointer,
            &["`robot` is NULL"],
        );
        sf_robot_free(r);
    }
}

#[test]
fn the_control_rates_at_the_bounds_step() {
    // The slowest and fastest rate a spec may give make a law with state (the integral of
    // pid_computed_torque, advanced by 1 / control_rate) that steps, at home and off it.
    let r = robot();
    let h = home(r);
    let z = [0.0; 4];
    let mut theta = [0.0; 4];
    unsafe { ok(sf_inverse_kinematics(r, h.as_ptr(), theta.as_mut_ptr())) };
    for rate in ["0.001", "1e9"] {
        let spec = format!(
            "law = 'pid_computed_torque'\nkp = 955\nkd = 1000\nki = 2000\ncontrol_rate = {rate}"
        );
        let ctl = controller(r, &spec).unwrap();
        let off = [theta[0] + 1e-3, theta[1], theta[2], theta[3]];
        for (k, th) in [theta, off, off].iter().enumerate() {
            let mut tau = [f64::NAN; 4];
            unsafe {
                ok(sf_controller_step(
                    ctl,
                    k as f64 * 1e-3,
                    th.as_ptr(),
                    z.as_ptr(),
                    h.as_ptr(),
                    z.as_ptr(),
                    z.as_ptr(),
                    tau.as_mut_ptr(),
                ))
            };
            assert!(tau.iter().all(|x| x.is_finite()), "{rate} Hz: {tau:?}");
        }
        unsafe { ok(sf_controller_free(ctl)) };
    }
    unsafe { sf_robot_free(r) };
}

#[test]
fn bad_step_input_and_wrong_handles() {
    let r = robot();
    let h = home(r);
    let ctl = controller(r, spec_of("computed_torque")).unwrap();
    let z = [0.0; 4];
    let mut theta = [0.0; 4];
    unsafe { ok(sf_inverse_kinematics(r, h.as_ptr(), theta.as_mut_ptr())) };
    let step = |t: f64, th: *const f64, pose: &[f64; 4], tau: *mut f64| unsafe {
        sf_controller_step(
            ctl,
            t,
            th,
            z.as_ptr(),
            pose.as_ptr(),
            z.as_ptr(),
            z.as_ptr(),
            tau,
        )
    };
    let mut tau = [9.0; 4];
    ok(step(0.0, theta.as_ptr(), &h, tau.as_mut_ptr()));
    assert!(tau.iter().all(|x| x.is_finite() && *x != 9.0));
    let before = tau;
    err(
        step(
            0.001,
            [theta[0], theta[1], f64::NAN, theta[3]].as_ptr(),
            &h,
            tau.as_mut_ptr(),
        ),
        SfStatus::SfErrNonFinite,
        &["sf_controller_step: theta has a non-finite value NaN in component 2"],
    );
    assert_eq!(tau, before, "an error writes no torque");
    err(
        step(
            0.001,
            theta.as_ptr(),
            &[h[0], h[1], h[2] - 3.0, 0.0],
            tau.as_mut_ptr(),
        ),
        SfStatus::SfErrUnreachable,
        &["unreachable for limb"],
    );
    err(
        step(0.001, ptr::null(), &h, tau.as_mut_ptr()),
        SfStatus::SfErrNullPointer,
        &["`theta` is NULL"],
    );
    err(
        step(0.001, theta.as_ptr(), &h, ptr::null_mut()),
        SfStatus::SfErrNullPointer,
        &["`tau` is NULL"],
    );
    err(
        step(-1.0, theta.as_ptr(), &h, tau.as_mut_ptr()),
        SfStatus::SfErrTime,
        &["`t` = -1 s is earlier than the previous step's 0 s"],
    );
    err(
        step(f64::NAN, theta.as_ptr(), &h, tau.as_mut_ptr()),
        SfStatus::SfErrTime,
        &["`t` = NaN s must be finite"],
    );
    // Joint angles no assembly of this working mode has: forward geometry fails, typed.
    let s = step(
        0.002,
        [theta[0] + 2.5, theta[1] - 2.5, theta[2], theta[3]].as_ptr(),
        &h,
        tau.as_mut_ptr(),
    );
    assert!(
        matches!(
            s,
            SfStatus::SfErrNoConvergence | SfStatus::SfErrWrongMode | SfStatus::SfErrSingular
        ),
        "{s:?}: {}",
        last_error()
    );
    assert!(
        last_error().contains("forward geometry") || last_error().contains("singularity"),
        "{}",
        last_error()
    );
    // The step still works after errors, and reset restarts the clock.
    ok(step(0.003, theta.as_ptr(), &h, tau.as_mut_ptr()));
    unsafe { ok(sf_controller_reset(ctl)) };
    ok(step(0.0, theta.as_ptr(), &h, tau.as_mut_ptr()));

    // Handles of the wrong kind, and a double free (best effort).
    unsafe {
        err(
            sf_controller_step(
                r as *mut SfController,
                0.0,
                theta.as_ptr(),
                z.as_ptr(),
                h.as_ptr(),
                z.as_ptr(),
                z.as_ptr(),
                tau.as_mut_ptr(),
            ),
            SfStatus::SfErrInvalidHandle,
            &["`ctl` is not a live SfController handle"],
        );
        err(
            sf_inverse_kinematics(ctl as *const SfRobot, h.as_ptr(), tau.as_mut_ptr()),
            SfStatus::SfErrInvalidHandle,
            &["`robot` is not a live SfRobot handle"],
        );
        err(
            sf_controller_step(
                ptr::null_mut(),
                0.0,
                theta.as_ptr(),
                z.as_ptr(),
                h.as_ptr(),
                z.as_ptr(),
                z.as_ptr(),
                tau.as_mut_ptr(),
            ),
            SfStatus::SfErrNullPointer,
            &["`ctl` is NULL"],
        );
        ok(sf_controller_free(ptr::null_mut()));
    }

    // Wrong robot for a controller: same file, other geometry.
    let other = robot_from(&PROTOTYPE_TOML.replace("r = 0.1 ", "r = 0.09 ")).unwrap();
    unsafe {
        ok(sf_controller_check_robot(ctl, r));
        err(
            sf_controller_check_robot(ctl, other),
            SfStatus::SfErrWrongRobot,
            &["sf_controller_check_robot", "built for another robot"],
        );
        let mut counts = [7u64; 4];
        ok(sf_controller_saturation_counts(ctl, counts.as_mut_ptr()));
        assert_eq!(counts, [0; 4]);
        ok(sf_controller_free(ctl));
        sf_robot_free(other);
        sf_robot_free(r);
    }
}

#[test]
fn every_law_of_the_core_registry_is_reachable_from_a_spec() {
    // Each law of the registry, with its required gains and nothing else: the spec reads
    // the registry, so a law added there needs nothing in the C crate.
    let r = robot();
    for s in schoenflies::control::LAWS {
        let mut text = format!("law = \"{}\"\n", s.name);
        for g in s.gains.iter().filter(|g| g.default.is_none()) {
            text.push_str(&format!("{} = 1.0\n", g.name));
        }
        unsafe { sf_controller_free(controller(r, &text).unwrap()) };
    }
    for law in LAWS {
        unsafe { sf_controller_free(controller(r, spec_of(law)).unwrap()) };
    }
    unsafe { sf_robot_free(r) };
}

#[test]
fn the_integral_law_keeps_state_and_reset_clears_it() {
    let r = robot();
    let h = home(r);
    let ctl = controller(r, spec_of("pid_computed_torque")).unwrap();
    let fresh = controller(r, spec_of("pid_computed_torque")).unwrap();
    let z = [0.0; 4];
    let mut theta = [0.0; 4];
    unsafe { ok(sf_inverse_kinematics(r, h.as_ptr(), theta.as_mut_ptr())) };
    let off = [theta[0] + 0.01, theta[1], theta[2], theta[3]];
    let step = |c: *mut SfController, t: f64| {
        let mut tau = [0.0; 4];
        unsafe {
            ok(sf_controller_step(
                c,
                t,
                off.as_ptr(),
                z.as_ptr(),
                h.as_ptr(),
                z.as_ptr(),
                z.as_ptr(),
                tau.as_mut_ptr(),
            ))
        };
        tau
    };
    let first = step(ctl, 0.0);
    let mut later = first;
    for k in 1..200 {
        later = step(ctl, k as f64 / 4000.0);
    }
    // A constant error of 10 mrad on joint 1 integrates: the torque moves.
    assert!((later[0] - first[0]).abs() > 1e-3, "{first:?} -> {later:?}");
    unsafe { ok(sf_controller_reset(ctl)) };
    assert_eq!(step(ctl, 0.0), first, "reset restores the law as built");
    assert_eq!(step(fresh, 0.0), first);
    unsafe {
        sf_controller_free(ctl);
        sf_controller_free(fresh);
        sf_robot_free(r);
    }
}

#[test]
fn torques_are_saturated_and_counted() {
    let r = robot();
    let h = home(r);
    let ctl = controller(
        r,
        r#"{"law": "pd", "kp": 1000.0, "kd": 0.0, "torque_limits": [1.0, 2.0, "inf", 4.0]}"#,
    )
    .unwrap();
    let z = [0.0; 4];
    let mut theta = [0.0; 4];
    unsafe { ok(sf_inverse_kinematics(r, h.as_ptr(), theta.as_mut_ptr())) };
    let off = [
        theta[0] - 0.1,
        theta[1] + 0.1,
        theta[2] - 0.1,
        theta[3] + 0.001,
    ];
    let mut tau = [0.0; 4];
    unsafe {
        ok(sf_controller_step(
            ctl,
            0.0,
            off.as_ptr(),
            z.as_ptr(),
            h.as_ptr(),
            z.as_ptr(),
            z.as_ptr(),
            tau.as_mut_ptr(),
        ));
        let mut counts = [0u64; 4];
        ok(sf_controller_saturation_counts(ctl, counts.as_mut_ptr()));
        assert_eq!(counts, [1, 1, 0, 0]);
        sf_controller_free(ctl);
        sf_robot_free(r);
    }
    assert_eq!(tau[0], 1.0);
    assert_eq!(tau[1], -2.0);
    assert!((tau[2] - 100.0).abs() < 1e-9, "{tau:?}");
    assert!((tau[3] + 1.0).abs() < 1e-9, "{tau:?}");
}

#[test]
fn plant_errors() {
    let r = robot();
    let h = home(r);
    let z = [0.0; 4];
    let mut p = ptr::dangling_mut();
    unsafe {
        err(
            sf_plant_new(
                r,
                c"model = 'stiff'".as_ptr(),
                h.as_ptr(),
                z.as_ptr(),
                &mut p,
            ),
            SfStatus::SfErrParameter,
            &["plant spec: `model` = \"stiff\""],
        );
        assert!(p.is_null());
        err(
            sf_plant_new(
                r,
                c"{\"substeps\": 1, \"substeps\": 4}".as_ptr(),
                h.as_ptr(),
                z.as_ptr(),
                &mut p,
            ),
            SfStatus::SfErrParse,
            &["plant spec: not valid JSON", "duplicate key `substeps`"],
        );
        assert!(p.is_null());
        err(
            sf_plant_new(
                r,
                c"".as_ptr(),
                [h[0], h[1], h[2] - 5.0, 0.0].as_ptr(),
                z.as_ptr(),
                &mut p,
            ),
            SfStatus::SfErrUnreachable,
            &["sf_plant_new"],
        );
        ok(sf_plant_new(
            r,
            c"".as_ptr(),
            h.as_ptr(),
            z.as_ptr(),
            &mut p,
        ));
        err(
            sf_plant_step(p, [0.0, f64::NAN, 0.0, 0.0].as_ptr(), 1e-3),
            SfStatus::SfErrNonFinite,
            &["tau", "component 1"],
        );
        err(
            sf_plant_step(p, z.as_ptr(), 0.0),
            SfStatus::SfErrParameter,
            &["`period` = 0"],
        );
        // A huge torque throws the platform out of the workspace: diverged, with the time.
        let mut s = SfStatus::SfOk;
        for _ in 0..1000 {
            s = sf_plant_step(p, [1e4, -1e4, 1e4, -1e4].as_ptr(), 1e-3);
            if s != SfStatus::SfOk {
                break;
            }
        }
        err(
            s,
            SfStatus::SfErrDiverged,
            &["sf_plant_step: simulation diverged at t = "],
        );
        let mut t = 0.0;
        ok(sf_plant_time(p, &mut t));
        assert!(t > 0.0 && t < 1.0, "{t}");
        ok(sf_plant_free(p));
        sf_robot_free(r);
    }
}

#[test]
fn statuses_have_names_and_messages_are_per_thread() {
    let name = |s: i32| {
        unsafe { CStr::from_ptr(sf_status_str(s)) }
            .to_str()
            .unwrap()
            .to_owned()
    };
    assert_eq!(name(0), "SF_OK");
    assert_eq!(
        name(SfStatus::SfErrUnreachable as i32),
        "SF_ERR_UNREACHABLE"
    );
    assert_eq!(name(14), "SF_ERR_PANIC");
    assert_eq!(name(-3), "SF_UNKNOWN_STATUS");
    let v = unsafe { CStr::from_ptr(sf_version()) }.to_str().unwrap();
    assert_eq!(v, env!("CARGO_PKG_VERSION"));
    unsafe { sf_robot_home(ptr::null(), ptr::null_mut()) };
    let here = last_error();
    assert!(here.contains("sf_robot_home"), "{here}");
    let there = std::thread::spawn(|| {
        let before = last_error();
        unsafe { sf_robot_prototype(ptr::null_mut()) };
        (before, last_error())
    })
    .join()
    .unwrap();
    assert_eq!(there.0, "", "a new thread has no error yet");
    assert!(there.1.contains("sf_robot_prototype"), "{}", there.1);
    assert_eq!(
        last_error(),
        here,
        "another thread's error does not show here"
    );
    // A very long message is truncated at the buffer, NUL-terminated, valid UTF-8.
    let long = format!(
        "{{\"law\": \"pd\", \"kp\": 1, \"kd\": 1, \"{}\": 1}}",
        "é".repeat(2000)
    );
    let (_, m) = controller(ptr::null(), &long).unwrap_err();
    assert!(m.len() < SF_MESSAGE_CAPACITY);
    let r = robot();
    let (_, m) = controller(r, &long).unwrap_err();
    assert!(
        m.len() < SF_MESSAGE_CAPACITY && m.starts_with("sf_controller_new: spec: `éé"),
        "{m}"
    );
    unsafe { sf_robot_free(r) };
}

/// The prototype's file with `[drive]` cut out (a robot file written before the section).
fn without_drive_section(text: &str) -> String {
    let start = text.find("[drive]").expect("the prototype has [drive]");
    let end = start + text[start..].find("\n\n").expect("a blank line ends it") + 2;
    format!("{}{}", &text[..start], &text[end..])
}

/// The integral's torque after 100 steps of a constant 10 mrad error, stepped at 1 kHz.
fn integral_after_100_steps(r: *mut SfRobot, spec: &str) -> [f64; 4] {
    let ctl = controller(r, spec).unwrap();
    let h = home(r);
    let z = [0.0; 4];
    let mut theta = [0.0; 4];
    unsafe { ok(sf_inverse_kinematics(r, h.as_ptr(), theta.as_mut_ptr())) };
    let off = [theta[0] + 0.01, theta[1], theta[2], theta[3]];
    let mut tau = [0.0; 4];
    for k in 0..100 {
        unsafe {
            ok(sf_controller_step(
                ctl,
                k as f64 / 1000.0,
                off.as_ptr(),
                z.as_ptr(),
                h.as_ptr(),
                z.as_ptr(),
                z.as_ptr(),
                tau.as_mut_ptr(),
            ))
        };
    }
    unsafe { sf_controller_free(ctl) };
    tau
}

#[test]
fn the_control_rate_defaults_to_the_robot_s_drive() {
    const PID: &str = "law = \"pid_computed_torque\"\nki = 2000.0";
    let at = |rate: f64| format!("{PID}\ncontrol_rate = {rate:?}");
    // A robot whose drive runs at 1 kHz: a spec without control_rate integrates at 1 kHz.
    let text = PROTOTYPE_TOML.replacen("control_rate = 4000.0", "control_rate = 1000.0", 1);
    assert_ne!(text, PROTOTYPE_TOML);
    let r = robot_from(&text).unwrap();
    let default = integral_after_100_steps(r, PID);
    assert_eq!(default, integral_after_100_steps(r, &at(1000.0)));
    assert_ne!(default, integral_after_100_steps(r, &at(4000.0)));
    unsafe { sf_robot_free(r) };
    // A file without [drive] reads, with the ideal drive's 4 kHz.
    let old = without_drive_section(PROTOTYPE_TOML);
    assert!(!old.contains("[drive]") && old.contains("[[limb]]"));
    let r = robot_from(&old).unwrap();
    assert_eq!(
        integral_after_100_steps(r, PID),
        integral_after_100_steps(r, &at(4000.0))
    );
    unsafe { sf_robot_free(r) };
    // A [drive] that is present must be whole: a missing key is named.
    let partial = PROTOTYPE_TOML.replacen("torque_noise = 0.05", "", 1);
    let (status, msg) = robot_from(&partial).unwrap_err();
    assert_eq!(status, SfStatus::SfErrParameter, "{msg}");
    assert!(msg.contains("drive.torque_noise"), "{msg}");
    // A bad drive value is the core's error, naming the key.
    let bad = PROTOTYPE_TOML.replacen("velocity_cutoff = 400.0", "velocity_cutoff = 2500.0", 1);
    let (status, msg) = robot_from(&bad).unwrap_err();
    assert_eq!(status, SfStatus::SfErrParameter, "{msg}");
    assert!(
        msg.contains("drive.velocity_cutoff") && msg.contains("Nyquist"),
        "{msg}"
    );
}
