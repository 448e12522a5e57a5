//! The walking skeleton's acceptance test: every unit case, the 45-sphere lattice and the small
//! generated specimens (2D, 3D, three phases with the pair table), in our engine and in live
//! YADE 2023.02a, agree bit for bit at every step. For the specimens that also means the same
//! bond list in both (each engine checks its interaction set after the bonding step and fails
//! otherwise), and that both stand still: zero kinetic energy, no bond lost, for 1000 steps.
//! Their trace files are the same text, byte for byte.

use crate::common;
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
            "fixtures/cases/specimen",
            "--yade",
            "live",
            "--json",
            "--out",
        ])
        .arg(out.path())
        .assert();
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).to_string();
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("verdict.json")).unwrap()).unwrap();
    assert_eq!(v, on_disk);
    assert_eq!(v["yade"]["version"], "2023.02a");
    assert_eq!(v["yade"]["mode"], "live");
    let cases = v["cases"].as_array().unwrap();
    // Every case of the three folders is in the verdict.
    let files: usize = ["unit", "multibody", "specimen"]
        .iter()
        .map(|d| {
            let dir = std::fs::read_dir(r.join("fixtures/cases").join(d)).unwrap();
            dir.filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "json")).count()
        })
        .sum();
    assert!(files >= 13, "{files} case files");
    assert_eq!(cases.len(), files, "a verdict row per case file");
    for c in cases {
        let m = &c["metrics"];
        // Steps were compared: all those recorded, and more than the starting state.
        let recorded = dempar::results::trace::Trace::read(&out.path().join(c["name"].as_str().unwrap()).join("rust"))
            .unwrap()
            .steps
            .len();
        assert!(recorded >= 2, "{}: {recorded} steps recorded", c["name"]);
        assert_eq!(m["steps_compared"].as_u64(), Some(recorded as u64), "{}", c["name"]);
        assert_eq!(c["pass"], true, "{}: {}", c["name"], c);
        assert_eq!(m["max_rel_force_diff"], 0.0, "{}", c["name"]);
        assert_eq!(m["max_rel_position_diff"], 0.0, "{}", c["name"]);
        assert!(m["first_divergent_step"].is_null(), "{}", c["name"]);
        // The same numbers are the same text: both engines write Python's repr, zeros unsigned.
        let dir = out.path().join(c["name"].as_str().unwrap());
        for file in ["bodies.csv", "interactions.csv"] {
            let (ours, yade) = (dir.join("rust").join(file), dir.join("yade").join(file));
            assert!(
                std::fs::read(&ours).unwrap() == std::fs::read(&yade).unwrap(),
                "{}: {file} differs as text from YADE's",
                c["name"]
            );
        }
    }
    let lattice = cases.iter().find(|c| c["name"] == "lattice-45").unwrap();
    assert_eq!(lattice["metrics"]["first_break_step"]["yade"], 164);
    assert_eq!(lattice["metrics"]["first_break_step"]["rust"], 164);
    assert_eq!(lattice["metrics"]["boundary_stress_max_rel_diff"], 0.0);
    for name in ["standstill-2d", "standstill-3d", "standstill-2d-itz"] {
        let c = cases.iter().find(|c| c["name"] == name).unwrap();
        assert!(c["metrics"]["first_break_step"]["yade"].is_null(), "{name}: a bond broke");
        for engine in ["rust", "yade"] {
            let (ke, bonds) = standstill(&out.path().join(name).join(engine));
            assert_eq!(ke, 0.0, "{name} {engine}: kinetic energy");
            assert!(bonds > 500, "{name} {engine}: {bonds} bonds");
        }
    }
    assert_eq!(v["pass"], true);
    assert.code(0);
}

/// Largest kinetic energy over the recorded steps, and the bonds intact at the last one.
fn standstill(dir: &std::path::Path) -> (f64, usize) {
    let t = dempar::results::trace::Trace::read(dir).unwrap();
    let mut max_ke = 0.0f64;
    for s in &t.steps {
        let ke: f64 = s
            .bodies
            .iter()
            .map(|b| {
                let (m, i) = (t.meta.mass[b.id as usize], t.meta.inertia[b.id as usize]);
                let sq = |k: usize| b.v[k] * b.v[k] + b.v[k + 1] * b.v[k + 1] + b.v[k + 2] * b.v[k + 2];
                0.5 * m * sq(3) + 0.5 * i * sq(6)
            })
            .sum();
        max_ke = max_ke.max(ke);
    }
    let last = t.steps.last().unwrap();
    (max_ke, last.interactions.iter().filter(|r| r.cohesive).count())
}
