//! `dempar hard-cases`: the whole suite in both engines (ours must behave as each case expects,
//! both must agree), the schema of hard-cases.json, and the suite without YADE.

use crate::common;
use common::*;
use serde_json::Value;

fn hard_cases(out: &std::path::Path) -> assert_cmd::Command {
    let mut c = dempar();
    c.current_dir(repo()).arg("hard-cases").arg("--out").arg(out).arg("--json");
    c
}

fn num_or_null(v: &Value) -> bool {
    v.is_null() || v.as_f64().is_some_and(f64::is_finite)
}

/// Checks one engine's outcome against the schema; returns its status.
fn engine(case: &str, who: &str, o: &Value) -> String {
    let status = o["status"].as_str().unwrap_or_else(|| panic!("{case}.{who}: no status in {o}"));
    assert!(["stable", "unstable", "error"].contains(&status), "{case}.{who}: status {status}");
    assert!(o["detail"].as_str().is_some_and(|d| !d.is_empty()), "{case}.{who}: detail in {o}");
    assert!(o["wall_s"].as_f64().is_some_and(|w| w >= 0.0), "{case}.{who}: wall_s in {o}");
    for k in ["energy_balance_error", "energy_lost"] {
        assert!(num_or_null(&o[k]), "{case}.{who}: {k} in {o}");
        // An unstable run gives no figures; a stable one always does.
        assert_eq!(o[k].is_null(), status != "stable", "{case}.{who}: {k} = {} with status {status}", o[k]);
    }
    if status == "unstable" {
        assert!(o["detail"].as_str().unwrap().starts_with("unstable at step"), "{case}.{who}: {o}");
        assert!(o["unstable_step"].as_u64().is_some(), "{case}.{who}: {o}");
    }
    status.to_string()
}

#[test]
fn hard_case_suite_behaves_as_expected_in_both_engines() {
    if !need_yade("hard_case_suite_behaves_as_expected_in_both_engines") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("hard");
    let a = hard_cases(&out).assert().code(0);
    let printed: Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    let written: Value = serde_json::from_str(&std::fs::read_to_string(out.join("hard-cases.json")).unwrap()).unwrap();
    assert_eq!(printed, written, "--json prints what hard-cases.json holds");
    let cases = written["cases"].as_array().unwrap();
    assert!(cases.len() >= 6, "at least six cases, got {}", cases.len());
    let names: Vec<&str> = cases.iter().map(|c| c["name"].as_str().unwrap()).collect();
    for n in [
        "size-ratio-96",
        "overlap-p125",
        "dt-0.9-critical",
        "dt-1.1-critical",
        "loading-rate-10x",
        "zero-cohesion-collapse",
        "undamped-pair-1e6",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    let mut kinds = std::collections::BTreeSet::new();
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let expected = c["expected"].as_str().unwrap();
        assert!(["stable", "unstable"].contains(&expected), "{name}: expected {expected}");
        kinds.insert(expected);
        let rust = engine(name, "rust", &c["rust"]);
        let yade = engine(name, "yade", &c["yade"]);
        assert_eq!(rust, expected, "{name}: our engine is {rust}, expected {expected}: {}", c["rust"]);
        assert_eq!(yade, expected, "{name}: YADE is {yade}, expected {expected}: {}", c["yade"]);
        assert_eq!(c["engines_agree"], Value::Bool(rust == yade), "{name}");
        assert_eq!(c["as_expected"], Value::Bool(true), "{name}: {c}");
        // The two cases that state an energy bound state it (so the check below runs).
        let stated = match name {
            "dt-0.9-critical" => Some(1e-9),
            "undamped-pair-1e6" => Some(1e-2),
            _ => None,
        };
        assert_eq!(c["energy_bound"].as_f64(), stated, "{name}: energy_bound {}", c["energy_bound"]);
        if let Some(bound) = c["energy_bound"].as_f64() {
            for who in ["rust", "yade"] {
                for k in ["energy_balance_error", "energy_lost"] {
                    let e = c[who][k].as_f64().unwrap();
                    assert!(e <= bound, "{name}.{who}: {k} {e} above the stated bound {bound}");
                }
            }
        }
        for who in ["rust", "yade"] {
            let dir = out.join(name).join(who);
            assert!(dir.join("hard-result.json").is_file() && dir.join("energy.csv").is_file(), "{}", dir.display());
        }
    }
    assert_eq!(kinds.len(), 2, "both expectation kinds are covered");
    // The 1.1x step is caught within a few records, in both engines at the same step.
    let c = cases.iter().find(|c| c["name"] == "dt-1.1-critical").unwrap();
    assert_eq!(c["rust"]["unstable_step"], c["yade"]["unstable_step"]);
    assert!(c["rust"]["unstable_step"].as_u64().unwrap() <= 100);
    // The million steps were all taken.
    let c = cases.iter().find(|c| c["name"] == "undamped-pair-1e6").unwrap();
    assert_eq!(c["rust"]["steps"], 1_000_000);
    assert_eq!(c["yade"]["steps"], 1_000_000);
}

#[test]
fn without_yade_the_quick_suite_exits_3_and_still_reports_our_engine() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("hard");
    let empty = tempfile::tempdir().unwrap();
    let a = hard_cases(&out).arg("--quick").env("PATH", empty.path()).env_remove("DEMPAR_YADE").assert().code(3);
    let r: Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    assert_eq!(r["quick"], true);
    let cases = r["cases"].as_array().unwrap();
    let kinds: std::collections::BTreeSet<&str> = cases.iter().map(|c| c["expected"].as_str().unwrap()).collect();
    assert_eq!(kinds.len(), 2, "the quick subset covers both expectation kinds");
    for c in cases {
        let name = c["name"].as_str().unwrap();
        assert_eq!(engine(name, "rust", &c["rust"]), c["expected"].as_str().unwrap(), "{name}");
        assert_eq!(engine(name, "yade", &c["yade"]), "error", "{name}");
        assert!(c["yade"]["detail"].as_str().unwrap().contains("not on PATH"), "{name}: {}", c["yade"]);
        assert_eq!(c["engines_agree"], false);
        assert_eq!(c["as_expected"], true, "{name}");
    }
    assert!(out.join("hard-cases.json").is_file());
}

#[test]
fn an_unknown_case_or_a_missing_case_file_exits_2() {
    let d = tempfile::tempdir().unwrap();
    hard_cases(&d.path().join("o"))
        .args(["--only", "no-such-case"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("--only no-such-case: not a hard case"));
    hard_cases(&d.path().join("o"))
        .arg("--cases")
        .arg(d.path())
        .args(["--only", "dt-0.9-critical"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("dt-0.9-critical.json: no such case file"));
}

#[test]
fn a_stress_free_overlapping_start_is_not_taken_for_a_blow_up() {
    // The p = 125% specimen starts with bonded overlaps deeper than the smaller sphere's radius;
    // bonded stress-free they push nothing, and a loading run must not stop at step 1.
    let d = tempfile::tempdir().unwrap();
    let case = repo().join("fixtures/cases/hard/overlap-p125.json");
    dempar().arg("specimen").arg(&case).arg("--out").arg(d.path().join("spec")).assert().code(0);
    let rows = |f: &str| -> Vec<Vec<String>> {
        let t = std::fs::read_to_string(d.path().join("spec").join(f)).unwrap();
        t.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect()
    };
    let s: Vec<(f64, f64, f64)> = rows("specimen.csv")
        .iter()
        .map(|r| (r[1].parse().unwrap(), r[2].parse().unwrap(), r[4].parse().unwrap()))
        .collect();
    let deep = rows("bonds.csv").iter().any(|r| {
        let (a, b) = (&s[r[0].parse::<usize>().unwrap()], &s[r[1].parse::<usize>().unwrap()]);
        let dist = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
        a.2 + b.2 - dist > a.2.min(b.2)
    });
    assert!(deep, "the specimen no longer starts with an overlap deeper than a radius: the test would prove nothing");
    let mut c: Value = serde_json::from_str(&std::fs::read_to_string(&case).unwrap()).unwrap();
    c["steps"] = serde_json::json!(300);
    let p = d.path().join("p125.json");
    std::fs::write(&p, c.to_string()).unwrap();
    let out = d.path().join("run");
    dempar()
        .args(["run", p.to_str().unwrap(), "--engine", "rust", "--quiet", "--out", out.to_str().unwrap()])
        .assert()
        .code(0);
    let meta: Value = serde_json::from_str(&std::fs::read_to_string(out.join("meta.json")).unwrap()).unwrap();
    // It ran its 300 steps, not stopped early for any reason (complete alone would also be a
    // post-peak or strain-limit stop).
    assert_eq!(meta["complete"], true);
    assert_eq!((meta["steps"].as_u64(), meta["stop_reason"].as_str()), (Some(300), Some("max_steps")), "{meta}");
}
