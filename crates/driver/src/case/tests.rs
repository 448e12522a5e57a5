//! The case file's checks: every bad value named with its file and field.

use super::build::build;
use super::*;

const GOOD: &str = r#"{
  "materials": [{"name": "m", "young": 1e8, "poisson": 0.25, "friction_angle_deg": 30, "density": 2600}],
  "spheres": [{"pos": [0, 0, 0], "radius": 0.01, "material": "m", "blocked": "xyzXYZ"},
              {"pos": [0.02, 0, 0], "radius": 0.01, "material": "m"}],
  "time_step": {"p_wave_factor": 0.5},
  "steps": 10
}"#;

fn load_str(text: &str) -> Result<ResolvedCase, String> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.json");
    std::fs::write(&p, text).unwrap();
    load(&p).map_err(|e| e.to_string())
}

fn with(field: &str, replacement: &str) -> String {
    assert!(GOOD.contains(field), "{field}");
    GOOD.replacen(field, replacement, 1)
}

#[test]
fn good_case_resolves_with_yade_defaults() {
    let c = load_str(GOOD).unwrap();
    assert_eq!(c.name, "c");
    assert_eq!(c.damping, 0.2);
    assert_eq!(c.materials[0].normal_cohesion, -1.0, "YADE's default cohesion is -1");
    assert_eq!(c.materials[0].friction_angle, 30f64.to_radians());
    assert_eq!(c.bond_settings.unp_max, 0.0);
    assert_eq!(c.bonds.method, BondMethod::None);
    let sim = build(&c);
    assert_eq!(sim.settings.dt, 0.5 * dempar_engine::stability::p_wave_time_step(&sim.bodies, &sim.materials()));
}

#[test]
fn each_bad_value_names_file_field_and_value() {
    let cases = [
        (
            with(r#""radius": 0.01, "material": "m", "b"#, r#""radius": -0.01, "material": "m", "b"#),
            "spheres[0].radius = -0.01",
        ),
        (with(r#""young": 1e8"#, r#""young": 0"#), "materials[0].young = 0"),
        (with(r#""poisson": 0.25"#, r#""poisson": -1"#), "materials[0].poisson = -1"),
        (with(r#""friction_angle_deg": 30"#, r#""friction_angle_deg": 95"#), "materials[0].friction_angle_deg = 95"),
        (with(r#""material": "m", "b"#, r#""material": "rock", "b"#), "spheres[0].material = \"rock\""),
        (
            with(r#""blocked": "xyzXYZ""#, r#""blocked": "xq""#),
            "at field `spheres[0].blocked`: \"xq\": 'q' is not one of",
        ),
        (
            with(r#""blocked": "xyzXYZ""#, r#""blocked": "xxyz""#),
            "at field `spheres[0].blocked`: \"xxyz\": the letter 'x' is given twice",
        ),
        (with(r#""p_wave_factor": 0.5"#, r#""p_wave_factor": -0.5"#), "time_step.p_wave_factor = -0.5"),
        (with(r#""steps": 10"#, r#""steps": 0"#), "steps = 0"),
        (with(r#""steps": 10"#, r#""steps": 10, "damping": 1.5"#), "damping = 1.5"),
        (
            with(r#""steps": 10"#, r#""steps": 10, "bonds": {"method": "explicit", "pairs": [[0, 5]]}"#),
            "bonds.pairs[0] = [0, 5]",
        ),
        (
            with(r#""steps": 10"#, r#""steps": 10, "bonds": {"method": "detection_factor", "factor": 0.5}"#),
            "bonds.factor = 0.5",
        ),
    ];
    for (text, expected) in cases {
        let e = load_str(&text).unwrap_err();
        assert!(e.contains("c.json: ") && e.contains(expected), "expected {expected:?} in {e:?}");
    }
}

#[test]
fn syntax_errors_give_field_line_and_column() {
    let e =
        load_str(&with(r#""radius": 0.01, "material": "m", "b"#, r#""radius": NaN, "material": "m", "b"#)).unwrap_err();
    assert!(e.contains("spheres[0].radius") && e.contains("line 3 column"), "{e}");
    let e = load_str(&with(r#""steps": 10"#, r#""steps": 10, "stpes": 3"#)).unwrap_err();
    assert!(e.contains("unknown field `stpes`"), "{e}");
    let e = load_str("{\"materials\": [").unwrap_err();
    assert!(e.contains("line 1 column"), "{e}");
}

#[test]
fn explicit_stress_free_bonds_start_unloaded() {
    let text = with(
        r#""steps": 10"#,
        r#""steps": 10, "bonds": {"method": "explicit", "pairs": [[0, 1]], "stress_free": true}"#,
    )
    .replace("[0.02, 0, 0]", "[0.021, 0, 0]");
    // YADE's default cohesion of -1 gives a negative adhesion (spec trap 2): even an unloaded
    // bond fails at once.
    let mut sim = build(&load_str(&text).unwrap());
    assert_eq!(sim.interactions.un[0], -0.0010000000000000009);
    sim.step();
    assert!(!sim.interactions.real[0]);

    let text = text.replace(r#""density": 2600"#, r#""density": 2600, "normal_cohesion": 1e6"#);
    let mut sim = build(&load_str(&text).unwrap());
    sim.step();
    assert!(sim.interactions.is_bond(0), "a stress-free bond across a gap holds");
    assert_eq!(sim.interactions.normal_force[0], dempar_engine::Vec3::ZERO);
}
