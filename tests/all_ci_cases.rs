//! The one live-YADE pass over every CI case (the walking skeleton's acceptance test: every
//! unit case, the 45-sphere lattice and the small generated specimens agree with YADE 2023.02a
//! at every step, the loading cases in every metric, and the recorded references are still
//! YADE's runs). Its module is named to sort first: libtest starts tests in the order of their
//! names, and this one, the longest of the suite (every CI case in YADE, about five minutes on
//! two cores), must start first for the suite to end soonest (measured: it ended last, alone,
//! when it started in its turn among tests/references.rs's).

use crate::common;
use crate::references::{all_cases, case_stems, same_as_committed, standstill, ALL};
use common::*;

/// With live YADE, one pass over every CI case serves two checks, one YADE run per case:
/// `validate --yade live` finds our engine's runs the same bits as YADE's (parity cases step by
/// step, with the same trace text byte for byte; loading cases with every metric exact), and
/// `--record-references` records those same YADE runs, which must equal the committed
/// references file for file: the committed references are what YADE 2023.02a gives today.
#[test]
fn live_yade_agrees_with_ours_and_with_the_recorded_references() {
    if !need_yade("live_yade_agrees_with_ours_and_with_the_recorded_references") {
        return;
    }
    let (out, fresh) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let assert = dempar()
        .current_dir(repo())
        .arg("validate")
        .args(ALL)
        .args(["--yade", "live", "--jobs", "2", "--json", "--record-references"])
        .arg(fresh.path())
        .arg("--out")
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
    assert_eq!(cases.len(), all_cases(), "a verdict row per case file");
    let parity: Vec<&serde_json::Value> = cases.iter().filter(|c| c["kind"] == "parity").collect();
    assert!(parity.len() >= 13, "{} parity cases", parity.len());
    for c in &parity {
        let name = c["name"].as_str().unwrap();
        let m = &c["metrics"];
        // Steps were compared: all those recorded, and more than the starting state.
        let dir = out.path().join(name);
        let recorded = dempar::results::trace::Trace::read(&dir.join("rust")).unwrap().steps.len();
        assert!(recorded >= 2, "{name}: {recorded} steps recorded");
        assert_eq!(m["steps_compared"].as_u64(), Some(recorded as u64), "{name}");
        assert_eq!(c["pass"], true, "{name}: {c}");
        assert_eq!(m["max_rel_force_diff"], 0.0, "{name}");
        assert_eq!(m["max_rel_position_diff"], 0.0, "{name}");
        assert!(m["first_divergent_step"].is_null(), "{name}");
        // The same numbers are the same text: both engines write Python's repr, zeros unsigned.
        for file in ["bodies.csv", "interactions.csv"] {
            let (ours, yade) = (dir.join("rust").join(file), dir.join("yade").join(file));
            assert!(
                std::fs::read(&ours).unwrap() == std::fs::read(&yade).unwrap(),
                "{name}: {file} differs as text from YADE's"
            );
        }
    }
    let lattice = cases.iter().find(|c| c["name"] == "lattice-45").unwrap();
    assert_eq!(lattice["metrics"]["first_break_step"]["yade"], 164);
    assert_eq!(lattice["metrics"]["first_break_step"]["rust"], 164);
    assert_eq!(lattice["metrics"]["boundary_stress_max_rel_diff"], 0.0);
    // The generated specimens stand still in both engines: bonded stress-free, nothing moves.
    for name in ["standstill-2d", "standstill-3d", "standstill-2d-itz"] {
        let c = cases.iter().find(|c| c["name"] == name).unwrap();
        assert!(c["metrics"]["first_break_step"]["yade"].is_null(), "{name}: a bond broke");
        for engine in ["rust", "yade"] {
            let (ke, bonds) = standstill(&out.path().join(name).join(engine));
            assert_eq!(ke, 0.0, "{name} {engine}: kinetic energy");
            assert!(bonds > 500, "{name} {engine}: {bonds} bonds");
        }
    }
    for c in cases.iter().filter(|c| c["kind"] == "loading") {
        assert_eq!(c["pass"], true, "{}: {c}", c["name"]);
        for m in ["peak_stress_rel_err", "strain_at_peak_rel_err", "modulus_rel_err", "coordination_start_diff"] {
            assert_eq!(c["metrics"][m]["value"], 0.0, "{}: {m}", c["name"]);
        }
    }
    assert_eq!(v["pass"], true);
    assert.code(0);

    // The YADE runs recorded: a reference for every case of ALL, no more, no fewer, each equal
    // to the committed one.
    let mut names: Vec<String> = std::fs::read_dir(fresh.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, case_stems(), "the recorded references against the case files");
    let n = same_as_committed(fresh.path(), &names);
    assert!(n >= all_cases() * 2, "{n} files compared");
}
