//! The robot file (TOML, the format of `python/schoenflies/params.py` and
//! `docs/parameters.md`) read into the core's [`RobotParams`].
//!
//! The structure is checked here (sections, keys, types, list lengths; unknown and missing keys
//! named with their unit), the values by the core's `Model::new`, exactly as the Python
//! package does (`params.nested_to_flat`, then the native model). The key table mirrors
//! `params.SCHEMA`; `tests/test_c_abi.py` checks that every robot Python writes reads back here
//! to the same robot.

use schoenflies::params::{
    FrictionParams, Geometry, LimbParams, Limits, MassParams, SingularityParams,
};
use schoenflies::{Mode, Model, RobotParams, N_LIMBS};

use crate::status::CResult;
use crate::text::{parse, Table, Value};

const WHAT: &str = "robot";

const SECTIONS: [&str; 6] = [
    "geometry",
    "inertia",
    "friction",
    "limits",
    "singularity",
    "limb",
];
const GEOMETRY: [&str; 6] = ["b", "l", "r", "h", "z0", "working_mode"];
const INERTIA: [&str; 12] = [
    "arm_mass",
    "arm_inertia",
    "arm_com",
    "rotor_inertia",
    "distal_mass",
    "upper_mass",
    "lower_mass",
    "ee_mass",
    "ee_inertia",
    "payload",
    "payload_inertia",
    "gravity",
];
const FRICTION: [&str; 3] = ["viscous", "coulomb", "velocity_scale"];
const LIMITS: [&str; 4] = ["theta_min", "theta_max", "torque_max", "arm_clearance"];
const SINGULARITY: [&str; 3] = [
    "characteristic_length",
    "parallel_threshold",
    "serial_threshold",
];
const LIMB: [&str; 5] = ["base", "pan", "tilt", "attach_angle", "upper"];

fn section<'a>(top: &Table<'a>, name: &str) -> CResult<Table<'a>> {
    match top.get(name) {
        Some(Value::Table(t)) => Ok(Table::new(WHAT, format!("{name}."), t)),
        Some(_) => Err(top.key_error(name, "must be a table (a [section])".into())),
        None => Err(top.key_error(name, "is missing: no section".into())),
    }
}

/// Parse a robot file and build its model (values checked by the core).
pub fn model_from_toml(text: &str) -> CResult<Model> {
    let entries = parse(text, WHAT, false)?;
    let top = Table::new(WHAT, String::new(), &entries);
    top.only(&SECTIONS)?;

    let g = section(&top, "geometry")?;
    g.only(&GEOMETRY)?;
    let geometry = Geometry {
        b: g.number("b", "m")?,
        l: g.number("l", "m")?,
        r: g.number("r", "m")?,
        h: g.number("h", "m/rev")?,
        z0: g.number("z0", "m")?,
    };
    let mode_text = g
        .string("working_mode")?
        .ok_or_else(|| g.key_error("working_mode", "is missing [-]".into()))?;
    let mode: Mode = mode_text
        .parse()
        .map_err(|e: schoenflies::kinematics::ModeParseError| {
            g.key_error("working_mode", format!("= \"{mode_text}\": {e}"))
        })?;

    let m = section(&top, "inertia")?;
    m.only(&INERTIA)?;
    let mass = MassParams {
        arm_mass: m.number("arm_mass", "kg")?,
        arm_inertia: m.number("arm_inertia", "kg m^2")?,
        arm_com: m.number("arm_com", "m")?,
        rotor_inertia: m.number("rotor_inertia", "kg m^2")?,
        distal_mass: m.number("distal_mass", "kg")?,
        upper_mass: m.number("upper_mass", "kg")?,
        lower_mass: m.number("lower_mass", "kg")?,
        ee_mass: m.number("ee_mass", "kg")?,
        ee_inertia: m.number("ee_inertia", "kg m^2")?,
        payload: m.number("payload", "kg")?,
        payload_inertia: m.number("payload_inertia", "kg m^2")?,
        gravity: m.number("gravity", "m/s^2")?,
    };

    let f = section(&top, "friction")?;
    f.only(&FRICTION)?;
    let friction = FrictionParams {
        viscous: f.numbers::<N_LIMBS>("viscous", "N m s/rad")?,
        coulomb: f.numbers::<N_LIMBS>("coulomb", "N m")?,
        velocity_scale: f.number("velocity_scale", "rad/s")?,
    };

    let l = section(&top, "limits")?;
    l.only(&LIMITS)?;
    let limits = Limits {
        theta_min: l.numbers::<N_LIMBS>("theta_min", "rad")?,
        theta_max: l.numbers::<N_LIMBS>("theta_max", "rad")?,
        torque_max: l.numbers::<N_LIMBS>("torque_max", "N m")?,
        arm_clearance: l.number("arm_clearance", "m")?,
    };

    let s = section(&top, "singularity")?;
    s.only(&SINGULARITY)?;
    let singularity = SingularityParams {
        characteristic_length: s.number("characteristic_length", "m")?,
        parallel_threshold: s.number("parallel_threshold", "-")?,
        serial_threshold: s.number("serial_threshold", "-")?,
    };

    let limbs = match top.get("limb") {
        Some(Value::Arr(a)) if a.len() == N_LIMBS => a,
        Some(Value::Arr(a)) => {
            return Err(top.key_error(
                "limb",
                format!("expected 4 [[limb]] tables, got {}", a.len()),
            ))
        }
        Some(_) => {
            return Err(top.key_error("limb", "must be an array of 4 [[limb]] tables".into()))
        }
        None => return Err(top.key_error("limb", "is missing: expected 4 [[limb]] tables".into())),
    };
    let mut out = [LimbParams {
        base: [0.0; 3],
        pan: 0.0,
        tilt: 0.0,
        attach_angle: 0.0,
        upper: false,
    }; N_LIMBS];
    for (i, v) in limbs.iter().enumerate() {
        let Value::Table(t) = v else {
            return Err(top.key_error(
                &format!("limb[{}]", i + 1),
                "must be a table of keys".into(),
            ));
        };
        let t = Table::new(WHAT, format!("limb[{}].", i + 1), t);
        t.only(&LIMB)?;
        out[i] = LimbParams {
            base: t.numbers::<3>("base", "m")?,
            pan: t.number("pan", "rad")?,
            tilt: t.number("tilt", "rad")?,
            attach_angle: t.number("attach_angle", "rad")?,
            upper: t.boolean("upper")?,
        };
    }
    let params = RobotParams {
        limbs: out,
        geometry,
        mode,
        mass,
        friction,
        limits,
        singularity,
    };
    Ok(Model::new(params)?)
}
