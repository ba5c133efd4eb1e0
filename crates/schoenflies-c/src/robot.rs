//! The robot file (TOML, the format of `python/schoenflies/params.py` and
//! `docs/parameters.md`) read into the core's [`RobotParams`].
//!
//! Driven by the core's one schema ([`schema::SCHEMA`]): the sections are
//! [`schema::SECTIONS`], every row of a section is read from its table as a [`SValue`] of the
//! row's [`Kind`] (per-limb rows from the four `[[limb]]` tables); unknown keys (worded by
//! [`schema::unknown_key_hint`]: the replacement of a renamed key, the SI key of a `*_mm` key,
//! the nearest key), missing keys (with
//! their unit) and wrong types are named here; an optional section left out
//! ([`schema::OPTIONAL_SECTIONS`]: `[drive]`) gets what stands in for it (the ideal drive); the values' ranges are checked by the core's
//! `Model::new`, exactly as the Python package does (`params.nested_to_flat`, then the native
//! model). `tests/test_c_abi.py` checks that every robot Python writes reads back here to the
//! same robot.

use schoenflies::params::schema::{self, Kind, Spec, Value as SValue};
use schoenflies::{Mode, Model, RobotParams, N_LIMBS};

use crate::status::CResult;
use crate::text::{parse, Table, Value};

const WHAT: &str = "robot";

fn section<'a>(top: &Table<'a>, name: &str) -> CResult<Table<'a>> {
    match top.get(name) {
        Some(Value::Table(t)) => Ok(Table::new(WHAT, format!("{name}."), t)),
        Some(_) => Err(top.key_error(name, "must be a table (a [section])".into())),
        None => Err(top.key_error(name, "is missing: no section".into())),
    }
}

/// The rows of one section, in file order.
fn rows(section: &'static str) -> impl Iterator<Item = &'static Spec> {
    schema::SCHEMA
        .iter()
        .filter(move |s| s.section() == section)
}

/// Error for the first key of `t` that is not a row of `section`: a renamed key names its
/// replacement and how to convert.
fn only_schema_keys(t: &Table<'_>, section: &'static str) -> CResult<()> {
    for key in t.keys() {
        if rows(section).any(|s| s.leaf() == key) {
            continue;
        }
        let dotted = format!("{section}.{key}");
        return Err(t.key_error(key, schema::unknown_key_hint(&dotted)));
    }
    Ok(())
}

/// The index of the string `key` of `t` among `choices`.
fn choice(t: &Table<'_>, key: &str, choices: &[&str]) -> CResult<usize> {
    let list = || {
        choices
            .iter()
            .map(|c| format!("\"{c}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match t.string(key)? {
        None => Err(t.key_error(key, format!("is missing: one of {}", list()))),
        Some(s) => choices
            .iter()
            .position(|c| *c == s)
            .ok_or_else(|| t.key_error(key, format!("= \"{s}\": expected one of {}", list()))),
    }
}

/// One row of a section table.
fn read(t: &Table<'_>, s: &Spec) -> CResult<SValue> {
    let key = s.leaf();
    Ok(match s.kind {
        Kind::Real => SValue::Real(t.number(key, s.unit)?),
        Kind::PerJoint => SValue::PerJoint(t.numbers::<N_LIMBS>(key, s.unit)?),
        Kind::Vector => SValue::Vector(t.numbers::<3>(key, s.unit)?),
        Kind::Choice(c) => SValue::Choice(choice(t, key, c)?),
        Kind::Mode => {
            let text = t
                .string(key)?
                .ok_or_else(|| t.key_error(key, "is missing [-]".into()))?;
            let mode: Mode = text
                .parse()
                .map_err(|e: schoenflies::mode::ModeParseError| {
                    t.key_error(key, format!("= \"{text}\": {e}"))
                })?;
            SValue::Mode(mode)
        }
        Kind::LimbReal | Kind::LimbPoint | Kind::LimbChoice(_) => {
            // The schema's own test keeps per-limb rows in `limb`; no panic across the ABI.
            return Err(t.key_error(key, "is a per-limb key outside [[limb]]".into()));
        }
    })
}

/// The per-limb rows from the four `[[limb]]` tables.
fn read_limbs(top: &Table<'_>, p: &mut RobotParams) -> CResult<()> {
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
    let mut tables = Vec::with_capacity(N_LIMBS);
    for (i, v) in limbs.iter().enumerate() {
        let Value::Table(t) = v else {
            return Err(top.key_error(
                &format!("limb[{}]", i + 1),
                "must be a table of keys".into(),
            ));
        };
        let t = Table::new(WHAT, format!("limb[{}].", i + 1), t);
        only_schema_keys(&t, "limb")?;
        tables.push(t);
    }
    for s in rows("limb") {
        let key = s.leaf();
        let value = match s.kind {
            Kind::LimbReal => {
                let mut x = [0.0; N_LIMBS];
                for (i, t) in tables.iter().enumerate() {
                    x[i] = t.number(key, s.unit)?;
                }
                SValue::LimbReal(x)
            }
            Kind::LimbPoint => {
                let mut x = [[0.0; 3]; N_LIMBS];
                for (i, t) in tables.iter().enumerate() {
                    x[i] = t.numbers::<3>(key, s.unit)?;
                }
                SValue::LimbPoint(x)
            }
            Kind::LimbChoice(c) => {
                let mut x = [0; N_LIMBS];
                for (i, t) in tables.iter().enumerate() {
                    x[i] = choice(t, key, c)?;
                }
                SValue::LimbChoice(x)
            }
            _ => return Err(top.key_error(s.key, "is not a per-limb key (schema defect)".into())),
        };
        let set = (s.set)(p, value);
        debug_assert!(set, "{}: the value is of the row's kind", s.key);
    }
    Ok(())
}

/// Parse a robot file and build its model (values checked by the core).
pub fn model_from_toml(text: &str) -> CResult<Model> {
    let entries = parse(text, WHAT, false)?;
    let top = Table::new(WHAT, String::new(), &entries);
    // An unknown section, in the words of the other loaders (the Python package's and the
    // core's): `[geometri]` is not a section of a robot file; did you mean `geometry`?
    for key in top.keys() {
        if !schema::SECTIONS.contains(&key) {
            return Err(top.key_error(
                key,
                schoenflies::vocabulary::unknown_hint(
                    key,
                    "section",
                    "a robot file",
                    &schema::SECTIONS,
                ),
            ));
        }
    }
    // Every row is written below: the prototype only gives the struct its shape.
    let mut p = RobotParams::prototype();
    for name in schema::SECTIONS {
        if name == "limb" {
            continue;
        }
        // An optional section left out (a file older than `[drive]`): what stands in for it.
        if top.get(name).is_none() && schema::fill_missing_section(&mut p, name) {
            continue;
        }
        let t = section(&top, name)?;
        only_schema_keys(&t, name)?;
        for s in rows(name) {
            let value = read(&t, s)?;
            let set = (s.set)(&mut p, value);
            debug_assert!(set, "{}: the value is of the row's kind", s.key);
        }
    }
    read_limbs(&top, &mut p)?;
    Ok(Model::new(p)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_section_is_said_as_the_other_loaders_say_it() {
        let text = "[geometri]\nb = 0.3\n";
        let m = model_from_toml(text).unwrap_err().to_string();
        assert!(
            m.contains("is not a section of a robot file; did you mean `geometry`?"),
            "{m}"
        );
        let m = model_from_toml("[frobnicate]\nx = 1\n")
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("is not a section of a robot file (its sections: geometry"),
            "{m}"
        );
    }
}
