//! The case and sphere-file parsers never panic: whatever a user writes, they return a case or
//! an input error naming the file.

use crate::common;
use proptest::prelude::*;

const CASE: &str = r#"{
  "materials": [{"name": "m", "young": 1e8, "poisson": 0.25, "friction_angle_deg": 30, "density": 2600,
                 "normal_cohesion": 1e6, "shear_cohesion": 1e6}],
  "spheres": [{"pos": [0, 0, 0], "radius": 0.01, "material": "m", "blocked": "xyzXYZ"},
              {"pos": [0.02, 0, 0], "radius": 0.01, "material": "m"}],
  "time_step": {"absolute": 1e-5},
  "steps": 10,
  "bonds": {"method": "explicit", "pairs": [[0, 1]], "stress_free": true}
}"#;

fn load(text: &str, name: &str) -> Result<(), String> {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join(name);
    std::fs::write(&p, text).unwrap();
    match dempar::case::load(&p) {
        Ok(_) => Ok(()),
        Err(e) => {
            let msg = e.to_string();
            assert_eq!(e.exit_code(), 2, "{msg}");
            assert!(msg.contains(name), "the error does not name the file: {msg}");
            Err(msg)
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn a_case_with_any_one_byte_changed_loads_or_is_refused_cleanly(at in 0usize..CASE.len(), byte in 32u8..127) {
        let mut b = CASE.as_bytes().to_vec();
        b[at] = byte;
        let text = String::from_utf8_lossy(&b).into_owned();
        let _ = load(&text, "mutated.json");
    }

    #[test]
    fn any_number_in_a_numeric_field_loads_or_is_refused_cleanly(
        field in prop::sample::select(vec!["\"radius\": 0.01", "\"young\": 1e8", "\"steps\": 10", "\"absolute\": 1e-5", "\"density\": 2600"]),
        value in prop::num::f64::ANY,
    ) {
        let key = field.split(':').next().unwrap();
        let text = CASE.replacen(field, &format!("{key}: {value:e}"), 1);
        let _ = load(&text, "numbers.json");
    }

    #[test]
    fn a_sphere_text_file_of_random_lines_parses_or_names_its_line(
        lines in prop::collection::vec("[ 0-9eE.+-]{0,30}", 1..6),
    ) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("s.txt");
        std::fs::write(&p, lines.join("\n")).unwrap();
        if let Err(e) = dempar::case::specimen::read_yade_text(&p, 0.002) {
            let msg = e.to_string();
            prop_assert!(msg.contains("s.txt"), "{msg}");
        }
    }
}

/// Every leaf of a JSON value, as a path of keys and indices.
fn leaves(v: &serde_json::Value, at: Vec<serde_json::Value>, out: &mut Vec<Vec<serde_json::Value>>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let mut p = at.clone();
                p.push(k.clone().into());
                leaves(x, p, out);
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let mut p = at.clone();
                p.push(i.into());
                leaves(x, p, out);
            }
        }
        _ => out.push(at),
    }
}

fn at_path<'a>(v: &'a mut serde_json::Value, path: &[serde_json::Value]) -> &'a mut serde_json::Value {
    path.iter().fold(v, |v, k| match k {
        serde_json::Value::String(s) => &mut v[s.as_str()],
        serde_json::Value::Number(n) => &mut v[n.as_u64().unwrap() as usize],
        _ => unreachable!(),
    })
}

/// Fixture cases, small enough to resolve many times (loading ones included).
const FIXTURES: [&str; 5] = [
    "fixtures/cases/unit/e-two-radii-two-materials.json",
    "fixtures/cases/unit/i-explicit-stress-free-chain.json",
    "fixtures/cases/small/compression-2d.json",
    "fixtures/cases/small/tension-2d.json",
    "fixtures/cases/small/compression-2d-itz.json",
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(120))]

    /// A fixture with one value replaced by anything (a bad number, a string, a negative,
    /// null, an empty list, a huge count): resolved, or refused with exit 2; never a panic.
    #[test]
    fn a_mutated_fixture_resolves_or_is_refused_never_panics(
        file in 0usize..FIXTURES.len(),
        pick in any::<prop::sample::Index>(),
        replacement in prop_oneof![
            Just(serde_json::json!(0)),
            Just(serde_json::json!(-1)),
            Just(serde_json::json!(-0.001)),
            Just(serde_json::json!(1e300)),
            Just(serde_json::json!(18446744073709551615u64)),
            Just(serde_json::json!("nosuch")),
            Just(serde_json::json!(null)),
            Just(serde_json::json!([])),
            Just(serde_json::json!({})),
            Just(serde_json::json!(true)),
            Just(serde_json::json!(0.5)),
        ],
    ) {
        let text = std::fs::read_to_string(common::repo().join(FIXTURES[file])).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut paths = Vec::new();
        leaves(&v, vec![], &mut paths);
        let path = pick.get(&paths).clone();
        *at_path(&mut v, &path) = replacement;
        let r = std::panic::catch_unwind(|| load(&v.to_string(), "mutated.json"));
        prop_assert!(r.is_ok(), "a panic on {} with {path:?} replaced", FIXTURES[file]);
    }
}
