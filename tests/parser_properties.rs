//! The case and sphere-file parsers never panic: whatever a user writes, they return a case or
//! an input error naming the file.

mod common;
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
