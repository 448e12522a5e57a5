//! Bonds and collisions as YADE scripts set them, in our engine: setCohesionNow on an explicit
//! list also bonds the contacts the collider finds in step 0; unpMax set bond by bond; the
//! collision masks keep apart what they should and nothing else (the same cases run bit for bit
//! against live YADE in tests/parity_yade.rs).

use crate::common;
use common::*;
use predicates::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;

/// Runs `case` (a path or a JSON value written to a file) in our engine; returns for each pair
/// the recorded steps it was real at, with whether it was cohesive.
fn pairs_of(case: &Value, dir: &std::path::Path) -> BTreeMap<(u32, u32), Vec<(u64, bool)>> {
    let p = dir.join("case.json");
    std::fs::write(&p, case.to_string()).unwrap();
    let out = dir.join("out");
    dempar().current_dir(repo()).arg("run").arg(&p).args(["--engine", "rust", "--out"]).arg(&out).assert().success();
    let mut pairs: BTreeMap<(u32, u32), Vec<(u64, bool)>> = BTreeMap::new();
    let mut r = csv::Reader::from_path(out.join("interactions.csv")).unwrap();
    for rec in r.records() {
        let rec = rec.unwrap();
        let n = |k: usize| rec[k].parse::<u64>().unwrap();
        pairs.entry((n(1) as u32, n(2) as u32)).or_default().push((n(0), &rec[16] == "1"));
    }
    pairs
}

fn unit(name: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(repo().join("fixtures/cases/unit").join(name)).unwrap()).unwrap()
}

#[test]
fn set_cohesion_now_bonds_the_unlisted_contact_too() {
    let d = tempfile::tempdir().unwrap();
    let case = unit("n-explicit-set-cohesion-now.json");
    let pairs = pairs_of(&case, d.path());
    // Pair (1, 2) is not in the list; found by the collider in step 0, it is bonded then.
    // (At step 0, before any step, the listed pair is made but not yet cohesive.)
    let at_10 = |p: &[(u64, bool)]| p.iter().find(|r| r.0 == 10).copied();
    assert_eq!(pairs[&(1, 2)][0], (10, true), "{pairs:?}");
    assert_eq!(at_10(&pairs[&(0, 1)]), Some((10, true)), "{pairs:?}");
    // With initCohesion (the default) the listed bond alone is cohesive.
    let mut init = case.clone();
    init["bonds"]["cohesion"] = "init_cohesion".into();
    let d2 = tempfile::tempdir().unwrap();
    let pairs = pairs_of(&init, d2.path());
    assert_eq!(at_10(&pairs[&(0, 1)]), Some((10, true)), "{pairs:?}");
    assert_eq!(pairs[&(1, 2)][0], (10, false), "{pairs:?}");
}

#[test]
fn unp_max_is_set_bond_by_bond() {
    let d = tempfile::tempdir().unwrap();
    let pairs = pairs_of(&unit("o-explicit-unp-max-per-bond.json"), d.path());
    // unpMax -1: plastic to the end; 2.5e-5 m: erased after step 250.
    assert_eq!(pairs[&(0, 1)].last().unwrap().0, 400, "{pairs:?}");
    assert_eq!(pairs[&(2, 3)].last().unwrap().0, 250, "{pairs:?}");
}

#[test]
fn collision_masks_keep_apart_only_the_pairs_they_exclude() {
    let d = tempfile::tempdir().unwrap();
    let case = unit("p-collision-masks.json");
    let pairs = pairs_of(&case, d.path());
    let met: Vec<(u32, u32)> = pairs.keys().copied().collect();
    assert_eq!(met, [(0, 2), (1, 2), (3, 5), (6, 7)], "{pairs:?}");
    // Without the masks, the spheres they kept apart meet.
    let mut open = case.clone();
    for s in open["spheres"].as_array_mut().unwrap() {
        s.as_object_mut().unwrap().remove("group_mask");
    }
    open.as_object_mut().unwrap().remove("avoid_self_interaction_mask");
    let d2 = tempfile::tempdir().unwrap();
    let pairs = pairs_of(&open, d2.path());
    assert!(pairs.contains_key(&(0, 1)) && pairs.contains_key(&(3, 4)), "{pairs:?}");
}

#[test]
fn bad_per_bond_lists_and_masks_are_input_errors() {
    let d = tempfile::tempdir().unwrap();
    let run = |case: &Value, name: &str| {
        let p = d.path().join(name);
        std::fs::write(&p, case.to_string()).unwrap();
        dempar()
            .current_dir(repo())
            .arg("run")
            .arg(&p)
            .args(["--engine", "rust", "--out"])
            .arg(d.path().join("x"))
            .assert()
    };
    let mut c = unit("o-explicit-unp-max-per-bond.json");
    c["bonds"]["unp_max"] = serde_json::json!([-1.0]);
    run(&c, "short.json")
        .code(2)
        .stderr(predicate::str::contains("bonds.unp_max = 1 values: expected one per pair (2)"));
    let mut c = unit("p-collision-masks.json");
    c["spheres"][1]["group_mask"] = serde_json::json!(3_000_000_000u64);
    run(&c, "mask.json")
        .code(2)
        .stderr(predicate::str::contains("spheres[1].group_mask = 3000000000: expected a mask from 0 to 2147483647"));
    let mut c = unit("n-explicit-set-cohesion-now.json");
    c["bonds"]["cohesion"] = "now".into();
    run(&c, "rule.json").code(2).stderr(predicate::str::contains("cohesion"));
}
