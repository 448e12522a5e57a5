//! The walking skeleton's acceptance test: every unit case and the 45-sphere lattice, in our
//! engine and in live YADE 2023.02a, agree bit for bit at every step.

mod common;
use common::*;

#[test]
fn unit_and_multibody_cases_agree_bit_for_bit_with_live_yade() {
    if !need_yade("unit_and_multibody_cases_agree_bit_for_bit_with_live_yade") {
        return;
    }
    let out = tempfile::tempdir().unwrap();
    let r = repo();
    let assert = dempar()
        .current_dir(&r)
        .args([
            "validate",
            "fixtures/cases/unit",
            "fixtures/cases/multibody",
            "--yade",
            "live",
            "--json",
            "--out",
        ])
        .arg(out.path())
        .assert();
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).to_string();
    let v: serde_json::Value =
        serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("verdict.json")).unwrap())
            .unwrap();
    assert_eq!(v, on_disk);
    assert_eq!(v["yade"]["version"], "2023.02a");
    assert_eq!(v["yade"]["mode"], "live");
    let cases = v["cases"].as_array().unwrap();
    assert!(cases.len() >= 9, "{} cases", cases.len());
    for c in cases {
        let m = &c["metrics"];
        assert_eq!(c["pass"], true, "{}: {}", c["name"], c);
        assert_eq!(m["max_rel_force_diff"], 0.0, "{}", c["name"]);
        assert_eq!(m["max_rel_position_diff"], 0.0, "{}", c["name"]);
        assert!(m["first_divergent_step"].is_null(), "{}", c["name"]);
    }
    let lattice = cases.iter().find(|c| c["name"] == "lattice-45").unwrap();
    assert_eq!(lattice["metrics"]["first_break_step"]["yade"], 164);
    assert_eq!(lattice["metrics"]["first_break_step"]["rust"], 164);
    assert_eq!(lattice["metrics"]["boundary_stress_max_rel_diff"], 0.0);
    assert_eq!(v["pass"], true);
    assert.code(0);
}
