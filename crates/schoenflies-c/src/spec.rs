//! Controller and plant specs: TOML or JSON texts in the vocabulary of the Python package.
//!
//! A controller spec names the law by its name in the core's registry, the `law` of its Python
//! dataclass (`schoenflies.control`: `ComputedTorque.law == "computed_torque"`, ...), and takes
//! that dataclass's fields with the same defaults (both are the registry's), plus the two
//! options of `Controller.build` and the control rate:
//!
//! ```toml
//! law = "computed_torque"   # required
//! kp = 955.0                # [1/s^2] (computed torque) or [N m/rad] (PD laws); >= 0
//! kd = 1000.0               # [1/s] or [N m s/rad]; >= 0
//! lam = 0.5                 # [N m] lambda of lam (sin theta - sin theta_dot); not for "pd"
//! model = "lumped"          # controller mass model: "lumped" | "rigid"; not for "pd"
//! friction = "paper"        # "paper" | "params" | "none"; not for "pd"
//! torque_limits = [80.0, 80.0, 80.0, 80.0]  # [N m], or one number; "inf" = none; default the robot's
//! payload = 1.0             # [kg] payload the controller's model assumes; default the robot's
//! control_rate = 4000.0     # [Hz] the loop's rate: the integration step of laws with state
//!                           # (1e-3 to 1e9); default the robot's drive.control_rate
//! ```
//!
//! `pid_computed_torque` adds `ki` [1/s^3] (default 0) and `integral_limit` [rad s] (default
//! `"inf"`). A law's options beyond its gains (`LawSpec::options`, e.g. those of
//! `adaptive_computed_torque`) are keys of the same names: a name (`adapt = "base"`), a list of
//! numbers (`gamma = [200.0]`, the vector form of the gain of that name; `inf` allowed), bounds
//! (`bounds = { payload = [0.0, 5.0] }`) or a schedule
//! (`gripper = { period = 0.5, points = [[0.0, 1.0], [0.25, 0.0]] }` [s, kg]). The same as JSON: `{"law": "pd", "kp": 40.0, "kd": 2.0}`. A key the law does not
//! have is an error (as a dataclass rejects it), so is a missing gain without a default (`kp`,
//! `kd` of the PD laws). Names, gains, units, defaults and which laws have a model (`lam`,
//! `model`, `friction`) are the core's registry's (`schoenflies::control::LAWS`): a law added
//! there is a law of the spec, with nothing to add here. The law itself is built by the
//! registry (`schoenflies::control::build`) from the named gains.
//!
//! A plant spec (for the simulated plant, `sf_plant_new`) has the vocabulary of
//! `schoenflies.simulate`: `model` (`plant`: "rigid" | "lumped", default "rigid"),
//! `friction` (`plant_friction`: "params" | "none", default "params"), `substeps` (RK4 steps
//! per control period, 1 to 1000, default 1) and `payload` [kg] (`plant_payload`). The first
//! three are the core's run options (`schoenflies::sim::options`: names, defaults and ranges
//! there, read through `RunOptions::set` under the core's keys); the payload's range is the
//! core's robot schema's (`RobotParams::with_payload`). The controller spec's `model` and
//! `friction` are the core's `MassModelKind` and `Compensation` names (their `FromStr`).

use schoenflies::control::{
    self, Compensation, LawOptions, LawSpec, OptionKind, OptionValue, LAWS, MAX_GAINS,
};
use schoenflies::sim::options::{self, RunOptions};
use schoenflies::PayloadSchedule;
use schoenflies::{Error, MassModelKind, N_LIMBS};

use crate::status::CResult;
use crate::text::{parse, Table, Value};

/// A parsed controller spec (values of the gains are checked by the core's registry).
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    pub law: &'static str,
    /// The named gains for `control::build`, the first `n_gains` of them.
    gains: [(&'static str, f64); MAX_GAINS],
    n_gains: usize,
    pub model: MassModelKind,
    pub friction: Compensation,
    pub torque_limits: Option<[f64; N_LIMBS]>,
    pub payload: Option<f64>,
    /// The loop's rate [Hz] (> 0); `None`: the robot's `drive.control_rate`.
    pub control_rate: Option<f64>,
    /// The law's options beyond its gains (`control::LawSpec::options`), by their names.
    pub options: LawOptions,
}

impl ControllerSpec {
    /// The named gains handed to the core's registry (`lam` only with a friction
    /// compensation, as the Python dataclasses pass it).
    pub fn gains(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.gains[..self.n_gains].iter().copied()
    }
}

/// A parsed plant spec.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSpec {
    /// The core's run options of the built-in plant (`plant`, `plant_friction`, `substeps`;
    /// the rest at their defaults): `RunOptions::plant` builds it.
    pub options: RunOptions,
    pub payload: Option<f64>,
}

/// The plant spec's keys -> the core's run options (`sim::options::OPTIONS`).
pub const PLANT_KEYS: [(&str, &str); 3] = [
    ("model", "plant"),
    ("friction", "plant_friction"),
    ("substeps", "substeps"),
];

const WHAT: &str = "spec";
const PLANT_WHAT: &str = "plant spec";

/// A limit: a number [unit], or infinite (`inf` in TOML, `"inf"` in both formats).
fn limit(t: &Table<'_>, key: &str, v: &Value, unit: &str) -> CResult<f64> {
    match v {
        Value::Str(s) if s == "inf" => Ok(f64::INFINITY),
        Value::Num(x) if *x == f64::INFINITY => Ok(*x),
        _ => t.number_of(key, v).map_err(|_| {
            t.key_error(
                key,
                format!("must be a number [{unit}] or \"inf\" (no limit)"),
            )
        }),
    }
}

/// The payload [kg]; its range is checked by the core (`RobotParams::with_payload`) when the
/// controller or plant is built.
fn payload(t: &Table<'_>) -> CResult<Option<f64>> {
    t.opt_number("payload")
}

/// Slowest and fastest control rate [Hz] a spec may give: a period of 1000 s to 1 ns. The core
/// needs a finite period > 0 (`ControllerStep::step`); `5e-324` Hz would be an infinite one.
pub const CONTROL_RATE_RANGE: (f64, f64) = (1e-3, 1e9);

/// The spec's `control_rate` [Hz] (finite: `number_of` checked it), within
/// [`CONTROL_RATE_RANGE`].
fn control_rate(t: &Table<'_>, r: f64) -> CResult<f64> {
    let (lo, hi) = CONTROL_RATE_RANGE;
    if (lo..=hi).contains(&r) {
        Ok(r)
    } else {
        Err(t.key_error(
            "control_rate",
            format!(
                "= {} Hz must be within {lo} to {hi:e} Hz (a control period of 1 ns to 1000 s)",
                schoenflies::error::Num(r)
            ),
        ))
    }
}

/// The registered law names, quoted, for messages.
fn law_names() -> String {
    LAWS.iter()
        .map(|l| format!("\"{}\"", l.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The keys a controller spec of `law` may have: `law`, its gains, `model` and `friction` for
/// a law with a model, and the options of the controller and the loop.
fn known_keys(law: &LawSpec) -> Vec<&'static str> {
    let mut known = vec!["law"];
    known.extend(law.gains.iter().map(|g| g.name));
    if law.model_based {
        known.extend(["model", "friction"]);
    }
    known.extend(law.options.iter().map(|o| o.name));
    known.extend(["torque_limits", "payload", "control_rate"]);
    known
}

/// A number that may be infinite (`inf`, `-inf`, or the strings `"inf"`, `"-inf"`).
fn extended(t: &Table<'_>, key: &str, v: &Value) -> CResult<f64> {
    match v {
        Value::Str(s) if s == "inf" => Ok(f64::INFINITY),
        Value::Str(s) if s == "-inf" => Ok(f64::NEG_INFINITY),
        Value::Num(x) if x.is_infinite() => Ok(*x),
        _ => t.number_of(key, v),
    }
}

/// The law's options of the spec (the registry's names and kinds): a name, a list of numbers
/// (`inf` allowed), or a schedule `{ period = T, points = [[t, kg], ...] }` [s, kg].
fn law_options(t: &Table<'_>, law: &LawSpec) -> CResult<LawOptions> {
    let mut out = LawOptions::default();
    for o in law.options {
        let Some(v) = t.get(o.name) else { continue };
        if law.gain(o.name).is_some() && !matches!(v, Value::Arr(_)) {
            continue; // the gain of that name (a number), not its vector form
        }
        let bad = |what: &str| t.key_error(o.name, format!("must be {what}, got {}", v.kind()));
        let value = match (o.kind, v) {
            (OptionKind::Text, Value::Str(s)) => OptionValue::Text(s.clone()),
            (OptionKind::Text, _) => return Err(bad("a name")),
            (OptionKind::Numbers, Value::Arr(a)) => {
                let mut x = Vec::with_capacity(a.len());
                for (j, e) in a.iter().enumerate() {
                    x.push(extended(t, &format!("{}[{j}]", o.name), e)?);
                }
                OptionValue::Numbers(x)
            }
            (OptionKind::Numbers, _) => {
                return Err(bad(&format!("a list of numbers [{}]", o.unit)))
            }
            (OptionKind::Schedule, Value::Table(entries)) => {
                let sub = Table::new(WHAT, format!("{}.", o.name), entries);
                sub.only(&["period", "points"])?;
                let period = sub.number("period", "s")?;
                let Some(Value::Arr(rows)) = sub.get("points") else {
                    return Err(sub.key_error("points", "must be a list of [t, kg] pairs".into()));
                };
                let mut pts = Vec::with_capacity(rows.len());
                for (j, r) in rows.iter().enumerate() {
                    match r {
                        Value::Arr(p) if p.len() == 2 => pts.push((
                            sub.number_of(&format!("points[{j}][0]"), &p[0])?,
                            sub.number_of(&format!("points[{j}][1]"), &p[1])?,
                        )),
                        _ => {
                            return Err(sub.key_error(
                                &format!("points[{j}]"),
                                "must be a pair [t [s], mass [kg]]".into(),
                            ))
                        }
                    }
                }
                OptionValue::Schedule(Box::new(PayloadSchedule::new(period, &pts)?))
            }
            (OptionKind::Schedule, _) => {
                return Err(bad("a schedule { period = T, points = [[t, kg], ...] }"))
            }
            (OptionKind::Bounds, Value::Table(entries)) => {
                let sub = Table::new(WHAT, format!("{}.", o.name), entries);
                let mut b = Vec::with_capacity(entries.len());
                for (name, pair) in entries {
                    match pair {
                        Value::Arr(p) if p.len() == 2 => b.push((
                            name.clone(),
                            extended(&sub, &format!("{name}[0]"), &p[0])?,
                            extended(&sub, &format!("{name}[1]"), &p[1])?,
                        )),
                        _ => return Err(sub.key_error(name, "must be a pair [low, high]".into())),
                    }
                }
                OptionValue::Bounds(b)
            }
            (OptionKind::Bounds, _) => return Err(bad("a table { name = [low, high], ... }")),
        };
        out.0.push((o.name.to_string(), value));
    }
    Ok(out)
}

/// Parse a controller spec.
pub fn controller_spec(text: &str) -> CResult<ControllerSpec> {
    let entries = parse(text, WHAT, true)?;
    let t = Table::new(WHAT, String::new(), &entries);
    let law_name = t.string("law")?.ok_or_else(|| {
        t.key_error(
            "law",
            format!("is missing: name the law, one of {}", law_names()),
        )
    })?;
    let info = control::law_spec(law_name).ok_or_else(|| {
        t.key_error(
            "law",
            format!("= \"{law_name}\": expected one of {}", law_names()),
        )
    })?;
    t.only(&known_keys(info))?;
    let mut gains = [("", 0.0); MAX_GAINS];
    for (slot, g) in gains.iter_mut().zip(info.gains) {
        // A list where a gain is expected: the law's option of that name (e.g. one
        // adaptation gain per parameter), the gain at its default.
        let given = t.get(g.name).filter(|v| {
            !(matches!(v, Value::Arr(_))
                && info
                    .option(g.name)
                    .is_some_and(|o| o.kind == OptionKind::Numbers))
        });
        let v = match (given, g.default) {
            (Some(v), _) if control::MAY_BE_INFINITE.contains(&g.name) => {
                limit(&t, g.name, v, g.unit)?
            }
            (Some(v), _) => t.number_of(g.name, v)?,
            (None, Some(d)) => d,
            (None, None) => {
                return Err(t.key_error(
                    g.name,
                    format!("is missing (no default for this law) [{}]", g.unit),
                ))
            }
        };
        // Checked here: with no friction compensation it is not handed on.
        if g.name == "lam" && !(v >= 0.0) {
            return Err(t.key_error("lam", format!("= {v} must be finite and >= 0 [N m]")));
        }
        *slot = (g.name, v);
    }
    let model = match t.string("model")? {
        None => MassModelKind::Lumped,
        Some(name) => name.parse().map_err(|e| name_error(&t, "model", name, e))?,
    };
    let friction = match t.string("friction")? {
        None => info.friction,
        Some(name) => name
            .parse()
            .map_err(|e| name_error(&t, "friction", name, e))?,
    };
    // As the Python dataclasses: with no friction compensation, lambda is not used.
    let mut n = 0;
    for k in 0..info.gains.len() {
        if !(gains[k].0 == "lam" && friction == Compensation::None) {
            gains[n] = gains[k];
            n += 1;
        }
    }
    let torque_limits = match t.get("torque_limits") {
        None => None,
        Some(Value::Arr(a)) if a.len() == N_LIMBS => {
            let mut out = [0.0; N_LIMBS];
            for (j, v) in a.iter().enumerate() {
                out[j] = limit(&t, &format!("torque_limits[{j}]"), v, "N m")?;
            }
            Some(out)
        }
        Some(Value::Arr(a)) => {
            return Err(t.key_error(
                "torque_limits",
                format!(
                    "must be one number or a list of 4 [N m], got {} values",
                    a.len()
                ),
            ))
        }
        Some(v) => Some([limit(&t, "torque_limits", v, "N m")?; N_LIMBS]),
    };
    let control_rate = match t.opt_number("control_rate")? {
        None => None,
        Some(r) => Some(control_rate(&t, r)?),
    };
    Ok(ControllerSpec {
        law: info.name,
        gains,
        n_gains: n,
        model,
        friction,
        torque_limits,
        payload: payload(&t)?,
        control_rate,
        options: law_options(&t, info)?,
    })
}

/// `key = "name"`, a name the core's `FromStr` refused (`e`), as the spec's error.
fn name_error(t: &Table<'_>, key: &str, name: &str, e: Error) -> crate::status::CError {
    match e {
        Error::Invalid { reason, .. } => t.key_error(key, format!("= \"{name}\": {reason}")),
        other => other.into(),
    }
}

/// Parse a plant spec (an empty text is the default plant): its keys read by the core's run
/// options ([`PLANT_KEYS`]), their errors under the spec's key names.
pub fn plant_spec(text: &str) -> CResult<PlantSpec> {
    let entries = parse(text, PLANT_WHAT, true)?;
    let t = Table::new(PLANT_WHAT, String::new(), &entries);
    t.only(&["model", "friction", "substeps", "payload"])?;
    let mut opts = RunOptions::new();
    for (key, core_key) in PLANT_KEYS {
        let Some(v) = t.get(key) else { continue };
        let value = match v {
            Value::Str(s) => options::Value::Text(s),
            Value::Bool(b) => options::Value::Bool(*b),
            // Whole numbers as integers (a TOML or JSON number is a float here).
            Value::Num(x) if x.fract() == 0.0 && x.abs() < 9.0e18 => {
                options::Value::Int(*x as i128)
            }
            Value::Num(x) => options::Value::Real(*x),
            other => {
                return Err(t.key_error(
                    key,
                    format!("must be a string or a number, got {}", other.kind()),
                ))
            }
        };
        opts.set(core_key, value).map_err(|e| match e {
            Error::Invalid { reason, .. } => {
                let shown = match v {
                    Value::Str(s) => format!("\"{s}\""),
                    Value::Num(x) => schoenflies::error::Num(*x).to_string(),
                    Value::Bool(b) => b.to_string(),
                    _ => String::new(),
                };
                t.key_error(key, format!("= {shown}: {reason}"))
            }
            other => {
                // The core's message without its own "parameter `key`" (the spec's key leads).
                let m = other.to_string();
                let prefix = format!("parameter `{core_key}` ");
                t.key_error(key, m.strip_prefix(&prefix).unwrap_or(&m).to_string())
            }
        })?;
    }
    Ok(PlantSpec {
        options: opts,
        payload: payload(&t)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_the_dataclasses() {
        let c = controller_spec("law = \"computed_torque\"").unwrap();
        let named: Vec<_> = c.gains().collect();
        assert_eq!(named, [("kp", 955.0), ("kd", 1000.0), ("lam", 0.5)]);
        assert_eq!(
            (c.model, c.friction, c.control_rate),
            (MassModelKind::Lumped, Compensation::Paper, None)
        );
        let g = controller_spec(r#"{"law": "pd_gravity", "kp": 3, "kd": 0.5}"#).unwrap();
        assert_eq!(g.gains().collect::<Vec<_>>(), [("kp", 3.0), ("kd", 0.5)]);
        assert_eq!(g.friction, Compensation::None);
        let i =
            controller_spec("law = 'pid_computed_torque'\nki = 20\nfriction = 'params'").unwrap();
        assert_eq!(
            i.gains().collect::<Vec<_>>(),
            [
                ("kp", 955.0),
                ("kd", 1000.0),
                ("ki", 20.0),
                ("integral_limit", f64::INFINITY),
                ("lam", 0.5)
            ]
        );
        let p = controller_spec("law = 'pd'\nkp = 1\nkd = 2\ntorque_limits = 'inf'").unwrap();
        assert_eq!(p.torque_limits, Some([f64::INFINITY; 4]));
        let l = controller_spec("law = 'pd'\nkp = 1\nkd = 2\ntorque_limits = [1, 2, inf, 'inf']")
            .unwrap();
        assert_eq!(
            l.torque_limits,
            Some([1.0, 2.0, f64::INFINITY, f64::INFINITY])
        );
    }

    #[test]
    fn errors_name_the_key() {
        let msg = |t: &str| controller_spec(t).unwrap_err().to_string();
        assert!(
            msg("kp = 1").contains("`law` is missing"),
            "{}",
            msg("kp = 1")
        );
        assert!(msg("law = 'pid'").contains("\"pid\": expected one of"));
        assert!(msg("law = 'pd'\nkp = 1").contains("`kd` is missing"));
        assert!(msg("law = 'pd'\nkp = 1\nkd = 1\nlam = 0.5").contains("`lam` is not a key of the spec (its keys: law, kp, kd, torque_limits, payload, control_rate)"));
        assert!(msg("law = 'computed_torque'\nki = 1").contains("`ki` is not a key of the spec"));
        assert!(msg("law = 'pid_computed_torque'\nintegral_limit = 'big'")
            .contains("[rad s] or \"inf\""));
        assert!(
            msg("law = 'pd'\nkp = 1\nkd = 1\ncontrol_rate = 0").contains("`control_rate` = 0 Hz")
        );
        assert!(msg("law = 'computed_torque'\nki = 1").contains("`ki` is not a key of the spec"));
        assert!(msg("law = 'pid_computed_torque'\nintegral_limit = 'big'")
            .contains("[rad s] or \"inf\""));
        assert!(
            msg("law = 'pd'\nkp = 1\nkd = 1\ncontrol_rate = 0").contains("`control_rate` = 0 Hz")
        );
        assert!(msg("law = 'pd_gravity'\nkp = 'a'\nkd = 1").contains("`kp` must be a number"));
        // A misspelt key: the nearest key the text does not have yet (not `law` for `lam`).
        assert!(msg("law = 'pd'\nkp = 1\nkdd = 1")
            .contains("`kdd` is not a key of the spec; did you mean `kd`?"));
        assert!(msg("kp = 1\nlaw = 'pd'\nkd = 1\nlam = 1").contains("(its keys: law, kp, kd"));
        assert!(msg("law = 'computed_torque'\nkd = nan").contains("`kd` = NaN must be finite"));
        assert!(msg("law = 'computed_torque'\nmodel = 'exact'").contains("`model` = \"exact\""));
        assert!(msg("law = 'computed_torque'\ntorque_limits = [1, 2]").contains("got 2 values"));
        // The payload's range is the core's (RobotParams::with_payload), checked when the
        // controller is built for a robot: named there with its value.
        let spec = controller_spec("law = 'computed_torque'\npayload = -1").unwrap();
        let model = schoenflies::Model::new(schoenflies::RobotParams::prototype()).unwrap();
        match crate::adapter::ControlStep::new(&model, &spec) {
            Err(e) => {
                let m = e.to_string();
                assert!(
                    m.contains("payload") && m.contains("-1") && m.contains("not be negative"),
                    "{m}"
                );
            }
            Ok(_) => panic!("a negative payload was accepted"),
        }
        assert!(msg("{\"law\": ").contains("not valid JSON"));
        assert!(msg("law = ").contains("not valid TOML"));
        assert!(msg("[1, 2]").contains("not valid TOML"));
        let m = plant_spec("substeps = 2.5").unwrap_err().to_string();
        assert!(m.contains("`substeps` = 2.5"), "{m}");
        assert_eq!(plant_spec("").unwrap().options, RunOptions::new());
        assert!(
            msg("law = 'pd_gravity'\nkp = 1\nkd = 1\nfriction = 'plant'")
                .contains("`friction` = \"plant\": expected \"paper\", \"params\" or \"none\"")
        );
    }

    #[test]
    fn the_plant_spec_reads_the_core_s_run_options() {
        // The core's range of substeps (the spec once took up to 1000000).
        let m = plant_spec("substeps = 1001").unwrap_err().to_string();
        assert!(
            m.contains(
                "`substeps` = 1001: must be a whole number of RK4 steps per period, 1 to 1000"
            ),
            "{m}"
        );
        let mut want = RunOptions::new();
        want.set("substeps", options::Value::Int(1000)).unwrap();
        want.set("plant", options::Value::Text("lumped")).unwrap();
        want.set("plant_friction", options::Value::Text("none"))
            .unwrap();
        let got = plant_spec("substeps = 1000\nmodel = 'lumped'\nfriction = 'none'").unwrap();
        assert_eq!(got.options, want);
        // The spec's names for the core's keys, in its errors.
        for (text, key, detail) in [
            (
                "model = 'mujoco'",
                "model",
                "= \"mujoco\": expected \"lumped\" or \"rigid\"",
            ),
            (
                "friction = 'plant'",
                "friction",
                "= \"plant\": expected \"params\" or \"none\"",
            ),
            (
                "substeps = 0",
                "substeps",
                "= 0: must be a whole number of RK4 steps per period, 1 to 1000",
            ),
            (
                "substeps = 'many'",
                "substeps",
                "= \"many\": expected a whole number",
            ),
            ("model = 1", "model", "= 1: expected a name"),
        ] {
            let m = plant_spec(text).unwrap_err().to_string();
            assert!(m.contains(&format!("`{key}` {detail}")), "{text}: {m}");
        }
        // Every spec key maps onto a core option.
        for (_, core) in PLANT_KEYS {
            assert!(options::spec(core).is_some(), "{core}");
        }
    }
}
