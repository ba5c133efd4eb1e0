//! Fuzz of the text parsers through the ABI (proptest): random texts, mutated valid specs and
//! robot files, and structured specs with random keys and values of random types, in TOML and
//! JSON. Whatever the text, `sf_controller_new` / `sf_robot_from_toml` / `sf_plant_new` return
//! OK or a typed error with a message, never a panic; a controller they accept steps.

mod common;

use std::ffi::CString;
use std::ptr;

use common::*;
use proptest::prelude::*;
use schoenflies_c::*;

const PROTOTYPE_TOML: &str = include_str!("../../../python/schoenflies/data/prototype.toml");

const SEEDS: [&str; 7] = [
    "law = \"pid_computed_torque\"\nkp = 955.0\nkd = 1000.0\nki = 100.0\nintegral_limit = inf\ncontrol_rate = 4000.0",
    "law = \"computed_torque\"\nkp = 955.0\nkd = 1000.0\nlam = 0.5\nmodel = \"lumped\"\nfriction = \"paper\"",
    r#"{"law": "pd", "kp": 60.0, "kd": 3.0, "torque_limits": [80, 80, "inf", 80]}"#,
    "law = \"pd_gravity\"\nkp = 60\nkd = 3\nmodel = \"rigid\"\nfriction = \"params\"\npayload = 0.5",
    r#"{"law": "pd_feedforward", "kp": 60.0, "kd": 3.0, "lam": 0.2, "friction": "paper", "torque_limits": 50}"#,
    "law = 'pd'\nkp = 1e3\nkd = 0",
    r#"{"law": "computed_torque"}"#,
];

/// Status of `sf_controller_new`; an accepted controller must step (or fail typed).
fn try_spec(robot: *const SfRobot, text: &str) -> Result<(), TestCaseError> {
    let Ok(c) = CString::new(text) else {
        return Ok(());
    };
    let mut ctl = ptr::null_mut();
    let s = unsafe { sf_controller_new(robot, c.as_ptr(), &mut ctl) };
    prop_assert_ne!(s, SfStatus::SfErrPanic, "{}", last_error());
    if s != SfStatus::SfOk {
        prop_assert!(ctl.is_null());
        prop_assert!(
            matches!(s, SfStatus::SfErrParse | SfStatus::SfErrParameter),
            "{s:?}: {}",
            last_error()
        );
        prop_assert!(
            last_error().starts_with("sf_controller_new: "),
            "{}",
            last_error()
        );
        return Ok(());
    }
    let h = home(robot);
    let mut theta = [0.0; 4];
    let z = [0.0; 4];
    let mut tau = [0.0; 4];
    unsafe {
        prop_assert_eq!(
            sf_inverse_kinematics(robot, h.as_ptr(), theta.as_mut_ptr()),
            SfStatus::SfOk
        );
        let s = sf_controller_step(
            ctl,
            0.0,
            theta.as_ptr(),
            z.as_ptr(),
            h.as_ptr(),
            z.as_ptr(),
            z.as_ptr(),
            tau.as_mut_ptr(),
        );
        prop_assert_eq!(s, SfStatus::SfOk, "{}", last_error());
        prop_assert!(tau.iter().all(|x| x.is_finite()));
        sf_controller_free(ctl);
    }
    Ok(())
}

/// Random edits of a text: delete a range, insert a character, or replace a token.
fn mutate(text: &str, edits: &[(u8, usize, usize, char)]) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for &(op, a, b, ch) in edits {
        // A C string ends at NUL: the ABI never sees one inside a text.
        let ch = if ch == '\0' { ' ' } else { ch };
        if s.is_empty() {
            s.push(ch);
            continue;
        }
        let i = a % s.len();
        match op % 4 {
            0 => {
                let j = (i + b % 8).min(s.len());
                s.drain(i..j);
            }
            1 => s.insert(i, ch),
            2 => s[i] = ch,
            _ => {
                // Swap two characters far apart (moves quotes, brackets, '=').
                let j = b % s.len();
                s.swap(i, j);
            }
        }
    }
    s.into_iter().collect()
}

fn value_text(kind: u8, x: f64, word: &str, json: bool) -> String {
    match kind % 7 {
        0 => format!("{x:?}"),
        1 => format!("\"{word}\""),
        2 => (if json { "true" } else { "false" }).into(),
        3 => format!("[{x:?}, {x:?}, {x:?}, {x:?}]"),
        4 => format!("[{x:?}, \"inf\"]"),
        5 => {
            if json {
                "null".into()
            } else {
                "nan".into()
            }
        }
        _ => {
            if json {
                format!("{{\"a\": {x:?}}}")
            } else {
                format!("{{ a = {x:?} }}")
            }
        }
    }
}

fn structured(entries: &[(u8, u8, f64, u8)], json: bool) -> String {
    const KEYS: [&str; 11] = [
        "law",
        "kp",
        "kd",
        "lam",
        "model",
        "friction",
        "torque_limits",
        "payload",
        "ki",
        "gain",
        "LAW",
    ];
    const WORDS: [&str; 12] = [
        "computed_torque",
        "pd",
        "pd_gravity",
        "pd_feedforward",
        "lumped",
        "rigid",
        "paper",
        "params",
        "none",
        "inf",
        "",
        "PD",
    ];
    let mut parts = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for &(k, kind, x, w) in entries {
        let key = KEYS[k as usize % KEYS.len()];
        if !seen.insert(key) {
            continue; // duplicate keys are a parse error in TOML; keep the case meaningful
        }
        let v = value_text(kind, x, WORDS[w as usize % WORDS.len()], json);
        parts.push(if json {
            format!("\"{key}\": {v}")
        } else {
            format!("{key} = {v}")
        });
    }
    if json {
        format!("{{{}}}", parts.join(", "))
    } else {
        parts.join("\n")
    }
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(-1.0),
        Just(1e308),
        Just(-0.0),
        Just(5e-324),
        -1e4..1e4f64,
        Just(955.0),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_texts_never_crash_the_spec_parser(text in "\\PC{0,200}") {
        let r = robot();
        try_spec(r, &text)?;
        unsafe { sf_robot_free(r) };
    }

    #[test]
    fn mutated_specs_never_crash(seed in 0usize..SEEDS.len(), edits in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>(), any::<char>()), 1..6)) {
        let r = robot();
        try_spec(r, &mutate(SEEDS[seed], &edits))?;
        unsafe { sf_robot_free(r) };
    }

    #[test]
    fn structured_specs_are_accepted_or_rejected_typed(
        entries in prop::collection::vec((any::<u8>(), any::<u8>(), number(), any::<u8>()), 0..9),
        json in any::<bool>(),
    ) {
        let r = robot();
        try_spec(r, &structured(&entries, json))?;
        unsafe { sf_robot_free(r) };
    }

    #[test]
    fn plant_specs_never_crash(text in "\\PC{0,80}", edits in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>(), any::<char>()), 0..4)) {
        let r = robot();
        let h = home(r);
        let z = [0.0; 4];
        for t in [text.clone(), mutate("model = \"lumped\"\nfriction = \"none\"\nsubsteps = 4\npayload = 0.2", &edits)] {
            let Ok(c) = CString::new(t) else { continue };
            let mut p = ptr::null_mut();
            let s = unsafe { sf_plant_new(r, c.as_ptr(), h.as_ptr(), z.as_ptr(), &mut p) };
            prop_assert!(matches!(s, SfStatus::SfOk | SfStatus::SfErrParse | SfStatus::SfErrParameter), "{s:?}: {}", last_error());
            unsafe { sf_plant_free(p) };
        }
        unsafe { sf_robot_free(r) };
    }
}

proptest! {
    // Each accepted robot builds its model (a scan for the home pose): fewer cases.
    #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_robot_files_never_crash(edits in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>(), any::<char>()), 1..5)) {
        let text = mutate(PROTOTYPE_TOML, &edits);
        match robot_from(&text) {
            Ok(r) => unsafe { sf_robot_free(r); },
            Err((s, m)) => {
                prop_assert!(matches!(s, SfStatus::SfErrParse | SfStatus::SfErrParameter), "{s:?}: {m}");
                prop_assert!(m.starts_with("sf_robot_from_toml: "), "{m}");
            }
        }
    }
}

#[test]
fn the_seeds_themselves_are_valid() {
    let r = robot();
    for s in SEEDS {
        let c = controller(r, s).unwrap_or_else(|e| panic!("{s}: {e:?}"));
        // Freed: .ci/run runs these tests under valgrind, which counts a leak as an error.
        assert_eq!(unsafe { sf_controller_free(c) }, SfStatus::SfOk);
    }
    unsafe { sf_robot_free(r) };
}
