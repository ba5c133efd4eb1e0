//! Helpers of the ABI tests: handles through the C functions, an analytic reference.
#![allow(dead_code)]

use std::ffi::{CStr, CString};
use std::ptr;

use schoenflies_c::*;

pub const LAWS: [&str; 7] = [
    "computed_torque",
    "pid_computed_torque",
    "pd",
    "pd_gravity",
    "pd_feedforward",
    "adaptive_computed_torque",
    "adaptive_computed_torque base",
];

/// A spec of each law with gains that track the test reference.
pub fn spec_of(law: &str) -> &'static str {
    match law {
        "computed_torque" => "law = \"computed_torque\"\nkp = 955.0\nkd = 1000.0\nlam = 0.5",
        "pid_computed_torque" => {
            "law = \"pid_computed_torque\"\nkp = 955.0\nkd = 1000.0\nki = 2000.0\nintegral_limit = 0.05\nlam = 0.5\ncontrol_rate = 4000.0\nmodel = \"rigid\"\nfriction = \"params\""
        }
        "pd" => r#"{"law": "pd", "kp": 60.0, "kd": 3.0}"#,
        "pd_gravity" => {
            "law = \"pd_gravity\"\nkp = 60.0\nkd = 3.0\nmodel = \"rigid\"\nfriction = \"params\""
        }
        "pd_feedforward" => {
            "law = \"pd_feedforward\"\nkp = 60.0\nkd = 3.0\nlam = 0.2\nfriction = \"paper\""
        }
        "adaptive_computed_torque" => {
            "law = \"adaptive_computed_torque\"\nmodel = \"rigid\"\ncontrol_rate = 4000.0\nbounds = { payload = [0.0, 5.0] }\ngripper = { period = 0.5, points = [[0.0, 1.0], [0.25, 0.0]] }"
        }
        // The base parameters, one gain each (the number is the core's: 20 for the
        // prototype's rigid model with friction, checked by the build).
        "adaptive_computed_torque base" => {
            "law = \"adaptive_computed_torque\"\nadapt = \"base\"\nsigma = 2.0\nmodel = \"rigid\"\nbounds = { slider_mass = [0.0, inf] }"
        }
        other => panic!("no spec for {other}"),
    }
}

pub fn last_error() -> String {
    unsafe { CStr::from_ptr(sf_last_error()) }
        .to_str()
        .unwrap()
        .to_owned()
}

pub fn robot() -> *mut SfRobot {
    let mut r = ptr::null_mut();
    assert_eq!(unsafe { sf_robot_prototype(&mut r) }, SfStatus::SfOk);
    r
}

pub fn robot_from(text: &str) -> Result<*mut SfRobot, (SfStatus, String)> {
    let c = CString::new(text).unwrap();
    let mut r = ptr::null_mut();
    match unsafe { sf_robot_from_toml(c.as_ptr(), &mut r) } {
        SfStatus::SfOk => Ok(r),
        s => {
            assert!(r.is_null());
            Err((s, last_error()))
        }
    }
}

pub fn controller(
    robot: *const SfRobot,
    spec: &str,
) -> Result<*mut SfController, (SfStatus, String)> {
    let c = CString::new(spec).unwrap();
    let mut out = ptr::null_mut();
    match unsafe { sf_controller_new(robot, c.as_ptr(), &mut out) } {
        SfStatus::SfOk => Ok(out),
        s => {
            assert!(out.is_null());
            Err((s, last_error()))
        }
    }
}

pub fn home(robot: *const SfRobot) -> [f64; 4] {
    let mut h = [0.0; 4];
    assert_eq!(
        unsafe { sf_robot_home(robot, h.as_mut_ptr()) },
        SfStatus::SfOk
    );
    h
}

/// A smooth periodic reference about `home` (1 Hz; 40 mm, 30 mm, 20 mm, 0.5 rad) and its
/// first two derivatives, in closed form.
pub fn reference(home: &[f64; 4], t: f64) -> [[f64; 4]; 3] {
    let w = std::f64::consts::TAU;
    let (s1, c1) = (w * t).sin_cos();
    let (s2, c2) = (2.0 * w * t).sin_cos();
    let a = [0.04, 0.03, 0.02, 0.5];
    [
        [
            home[0] + a[0] * s1,
            home[1] + a[1] * s2,
            home[2] + a[2] * (1.0 - c1),
            home[3] + a[3] * s1,
        ],
        [
            a[0] * w * c1,
            2.0 * a[1] * w * c2,
            a[2] * w * s1,
            a[3] * w * c1,
        ],
        [
            -a[0] * w * w * s1,
            -4.0 * a[1] * w * w * s2,
            a[2] * w * w * c1,
            -a[3] * w * w * s1,
        ],
    ]
}
