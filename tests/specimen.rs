//! Specimens: the paper's table, determinism, the generated files pinned, the stress-free start,
//! and bad input.

use crate::common;
use common::*;
use predicates::prelude::*;

fn json_of(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(out)))
}

#[test]
fn paper_table_counts_and_coordination_numbers() {
    let out = tempfile::tempdir().unwrap();
    let a = dempar()
        .current_dir(repo())
        .args(["specimen-table", "fixtures/cases/paper", "--json", "--out"])
        .arg(out.path())
        .assert()
        .code(0);
    let t = json_of(&a.get_output().stdout);
    let rows = t["rows"].as_array().unwrap();
    // The paper's eighteen specimens and the two three-phase (ITZ) ones of its section 3.4.
    assert_eq!(rows.len(), 20);
    assert!(out.path().join("specimen-table.json").is_file());
    for r in rows {
        let name = r["case"].as_str().unwrap();
        // (The ITZ specimens are the d_min = 0.25 mm ones, for which the paper gives no count.)
        let Some(ratio) = r["spheres_ratio"].as_f64() else {
            assert!(name.contains("itz"), "{name}: no sphere count to compare");
            continue;
        };
        // The paper's tension d_min = 1 mm count (1071) is below its compression count (1356)
        // in a 23% larger area; no grading reproduces both (docs/cases.md), so that row is exempt.
        if name != "tension-2d-dmin1" {
            assert!((0.7..=1.3).contains(&ratio), "{name}: {} spheres, ratio {ratio}", r["spheres"]);
        }
        if let Some(d) = r["coordination_diff"].as_f64() {
            assert!(
                d.abs() <= 0.5,
                "{name}: coordination {} vs the paper's {}",
                r["coordination"],
                r["paper_coordination"]
            );
        }
    }
    let with_cn = rows.iter().filter(|r| r["paper_coordination"].is_number()).count();
    assert_eq!(with_cn, 10);
}

#[test]
fn same_seed_same_specimen_files() {
    let d = tempfile::tempdir().unwrap();
    let case = repo().join("fixtures/cases/paper/tension-2d-dmin1.json");
    // Two packings (no cache: the generator itself twice).
    for k in ["a", "b"] {
        let mut c = dempar();
        c.env_remove("DEMPAR_SPECIMEN_CACHE").arg("specimen").arg(&case).arg("--out").arg(d.path().join(k));
        c.assert().code(0);
    }
    for f in ["specimen.csv", "bonds.csv", "specimen.txt"] {
        let a = std::fs::read(d.path().join("a").join(f)).unwrap();
        assert!(!a.is_empty());
        assert_eq!(a, std::fs::read(d.path().join("b").join(f)).unwrap(), "{f} differs between two builds");
    }
    // The specimen cache gives the packed specimen: stored by one build, read by the next, and
    // packed again when its entry is damaged; every file the same bytes as without it.
    let cache = d.path().join("cache");
    let build = |k: &str| {
        dempar()
            .env("DEMPAR_SPECIMEN_CACHE", &cache)
            .arg("specimen")
            .arg(&case)
            .arg("--out")
            .arg(d.path().join(k))
            .assert()
            .code(0);
    };
    let entries = || -> Vec<std::path::PathBuf> {
        std::fs::read_dir(&cache).map(|r| r.map(|e| e.unwrap().path()).collect()).unwrap_or_default()
    };
    build("stored");
    let stored = entries();
    assert_eq!(stored.len(), 1, "one entry, no temporary left: {stored:?}");
    build("read");
    let whole = std::fs::read_to_string(&stored[0]).unwrap();
    std::fs::write(&stored[0], &whole[..whole.len() / 2]).unwrap();
    build("repacked");
    assert_eq!(std::fs::read_to_string(&stored[0]).unwrap(), whole, "the damaged entry written again whole");
    for k in ["stored", "read", "repacked"] {
        for f in ["specimen.csv", "bonds.csv", "specimen.txt", "specimen.json"] {
            let a = std::fs::read(d.path().join("a").join(f)).unwrap();
            let mut b = std::fs::read(d.path().join(k).join(f)).unwrap();
            if f == "specimen.json" {
                // The seconds the build took are the one field that may differ.
                let strip = |t: &[u8]| {
                    let mut v: serde_json::Value = serde_json::from_slice(t).unwrap();
                    v.as_object_mut().unwrap().retain(|k, _| !k.contains("seconds"));
                    v.to_string().into_bytes()
                };
                assert_eq!(strip(&a), strip(&b), "{k}: {f}");
                b = a.clone();
            }
            assert!(a == b, "{k}: {f} differs from the packed specimen's");
        }
    }
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("a/specimen.json")).unwrap()).unwrap();
    assert_eq!(side["params"]["seed"], 1);
    // The side file counts what the two files hold.
    let rows = |f: &str| std::fs::read_to_string(d.path().join("a").join(f)).unwrap().lines().count() - 1;
    let (spheres, bonds) = (rows("specimen.csv"), rows("bonds.csv"));
    assert_eq!(side["spheres"], spheres);
    assert_eq!(side["bonds"], bonds);
    // The coordination is the one YADE counted over its own interaction container, built from
    // this specimen, at its first record (2 x real interactions / bodies, in its recorded
    // reference): a bond list YADE made otherwise (a pair twice, a pair it would not make)
    // would show here.
    let cn = side["coordination"].as_f64().unwrap();
    let yade: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/reference/paper/tension-2d-dmin1/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(cn, yade["coordination_start"].as_f64().unwrap(), "against YADE's count");
    // And near the paper's 4.51 for this specimen: the bond gap is fitted to the paper's 2D
    // coordination numbers and leaves every 2D d_min case within 0.42 of them (docs/cases.md,
    // specimen table); this one is 0.16 below.
    assert!((cn - 4.51).abs() < 0.25, "coordination {cn}");
}

/// The generated specimens are the ones the recorded YADE references were made from: the packer,
/// its random numbers, the relaxation, the phases and the bond list of two paper cases.
/// - A reference's stamp hashes the resolved case, spheres and bonds included
///   (`references::case_hash`). So the case resolved now must hash to the stamp of its
///   reference (fixtures/reference/paper), and a change of the generator fails here, naming the
///   case. The recorded paper test would only call that reference stale.
/// - The files `dempar specimen` writes are pinned as sha256, so that a change of their format
///   shows as well.
///
/// A change here must come with the references made again (`make paper-references`) and these
/// digests updated, in the same change.
#[test]
fn the_generated_specimens_are_the_ones_the_references_were_made_from() {
    use sha2::{Digest, Sha256};
    let pinned = [
        (
            "tension-2d-dmin1",
            "476ae6abf61e408efd3d919c2e212583aa6ee9ac0c6aa0c52111a1e662f73ce1",
            "a60e3b1bcb76a242b8866aabe280973c34fc7e556ee30475e2d06e7a678471d5",
        ),
        (
            "compression-2d-itz",
            "ad353135c75af83f294676c407d48b5e2120dcd3b07034be4501e644a9eb483f",
            "e0f58b2de5b32745a20f0cf8a5eb3e579eedc33eab4d4bbd11c45eaf1b588806",
        ),
    ];
    let d = tempfile::tempdir().unwrap();
    for (case, spheres, bonds) in pinned {
        let out = d.path().join(case);
        let path = repo().join(format!("fixtures/cases/paper/{case}.json"));
        let stamp: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(repo().join(format!("fixtures/reference/paper/{case}/stamp.json"))).unwrap(),
        )
        .unwrap();
        let resolved = dempar::case::load(&path).unwrap();
        assert_eq!(
            dempar::results::references::case_hash(&resolved),
            stamp["case_sha256"].as_str().unwrap(),
            "{case}: the resolved case (its spheres and bonds) is not the one its YADE reference was made from"
        );
        dempar().arg("specimen").arg(&path).arg("--out").arg(&out).assert().code(0);
        for (file, want) in [("specimen.csv", spheres), ("bonds.csv", bonds)] {
            let got: String =
                Sha256::digest(std::fs::read(out.join(file)).unwrap()).iter().map(|b| format!("{b:02x}")).collect();
            assert_eq!(got, want, "{case}: {file} is not the one its YADE reference was made from");
        }
    }
}

#[test]
fn a_yade_text_specimen_round_trips_through_a_case() {
    let d = tempfile::tempdir().unwrap();
    let case = repo().join("fixtures/cases/specimen/standstill-2d.json");
    dempar().arg("specimen").arg(&case).arg("--out").arg(d.path().join("s")).assert().code(0);
    let mut c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&case).unwrap()).unwrap();
    c["specimen"] = serde_json::json!({"yade_text": "s/specimen.txt", "phase_materials": {"aggregate": "concrete", "matrix": "concrete"}});
    let p = d.path().join("imported.json");
    std::fs::write(&p, c.to_string()).unwrap();
    dempar().arg("specimen").arg(&p).arg("--out").arg(d.path().join("t")).assert().code(0);
    assert_eq!(
        std::fs::read(d.path().join("s/bonds.csv")).unwrap(),
        std::fs::read(d.path().join("t/bonds.csv")).unwrap(),
        "the imported specimen gets the same bonds"
    );
}

fn kinetic_energy(sim: &dempar_engine::Simulation) -> f64 {
    let b = sim.bodies();
    (0..b.len())
        .map(|i| 0.5 * b.mass[i] * b.vel[i].squared_norm() + 0.5 * b.inertia[i] * b.ang_vel[i].squared_norm())
        .sum()
}

#[test]
fn stress_free_bonding_stands_still_and_bonding_as_it_lies_does_not() {
    let mut case = dempar::case::load(&repo().join("fixtures/cases/specimen/standstill-2d.json")).unwrap();
    let mut sim = dempar::case::build::build(&case);
    for _ in 0..1000 {
        sim.step();
    }
    assert_eq!(kinetic_energy(&sim), 0.0);
    assert!(sim.breaks().is_empty());
    assert_eq!(sim.bonds_intact(), case.bonds.pairs.len());
    assert!(matches!(case.bonds.start, dempar::case::BondStart::StressFree));

    // The same bonds made as the spheres lie (overlaps in compression, gaps in tension).
    case.bonds.start = dempar::case::BondStart::AsLaid;
    let mut sim = dempar::case::build::build(&case);
    for _ in 0..200 {
        sim.step();
    }
    assert!(kinetic_energy(&sim) > 1e-9, "KE {}", kinetic_energy(&sim));
}

fn bad_case(dir: &std::path::Path, edit: impl FnOnce(&mut serde_json::Value)) -> std::path::PathBuf {
    let mut c: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/cases/specimen/standstill-2d-itz.json")).unwrap(),
    )
    .unwrap();
    edit(&mut c);
    let p = dir.join("bad.json");
    std::fs::write(&p, serde_json::to_string_pretty(&c).unwrap()).unwrap();
    p
}

#[test]
fn bad_specimen_input_exits_2_naming_the_field_or_line() {
    let d = tempfile::tempdir().unwrap();
    let cases: Vec<(Box<dyn FnOnce(&mut serde_json::Value)>, &str)> = vec![
        (Box::new(|c| c["specimen"]["generate"]["d_min"] = 1e-6.into()), "grading.d_min"),
        (Box::new(|c| c["specimen"]["generate"]["d_min"] = 0.005.into()), "below d_min"),
        (Box::new(|c| c["specimen"]["generate"]["fill"] = 2.5.into()), "expected p in (0, 200%]"),
        // Once a panic (exit 101) in the packing: sizes drawn as NaN.
        (Box::new(|c| c["specimen"]["generate"]["q_aggregate"] = 1e300.into()), "grading.q_aggregate: 1e300"),
        (Box::new(|c| c["specimen"]["generate"]["q_matrix"] = 1e300.into()), "grading.q_matrix: 1e300"),
        (Box::new(|c| c["specimen"]["generate"]["fill"] = 0.0.into()), "expected p in (0, 200%]"),
        (
            Box::new(|c| c["specimen"]["generate"]["fill"] = 1e-300.into()),
            "fill: 1e-300: the grading would draw about 0",
        ),
        (Box::new(|c| c["specimen"]["generate"]["d_max"] = 0.05.into()), "does not fit in the shape"),
        (Box::new(|c| c["pair_table"][0]["phases"][0] = "mortar".into()), "pair_table[0].phases[0] = \"mortar\""),
        (Box::new(|c| c["specimen"]["phase_materials"]["itz"] = "steel".into()), "specimen.phase_materials.itz"),
    ];
    for (edit, expected) in cases {
        let p = bad_case(d.path(), edit);
        dempar()
            .arg("specimen")
            .arg(&p)
            .arg("--out")
            .arg(d.path().join("o"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains(expected));
    }
    std::fs::write(d.path().join("s.txt"), "0.01 0.01 0 0.001\n0.02 0.01 0 one\n").unwrap();
    let p = bad_case(d.path(), |c| {
        c["specimen"] = serde_json::json!({"yade_text": "s.txt", "phase_materials": {"aggregate": "aggregate", "matrix": "matrix"}});
        c.as_object_mut().unwrap().remove("pair_table");
    });
    dempar()
        .arg("specimen")
        .arg(&p)
        .arg("--out")
        .arg(d.path().join("o"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("s.txt: line 2: r = \"one\": expected a number"));
}

const CHAIN: &str = r#"{
  "materials": [{"name": "m", "young": 1e8, "poisson": 0.25, "friction_angle_deg": 30, "density": 2600,
                 "normal_cohesion": 1e6, "shear_cohesion": 1e6}],
  "spheres": [{"pos": [0, 0, 0], "radius": 0.01, "material": "m", "blocked": "xyzXYZ"},
              {"pos": [0.0199, 0, 0], "radius": 0.01, "material": "m"},
              {"pos": [0.0398, 0, 0], "radius": 0.01, "material": "m"}],
  "time_step": {"absolute": 1e-5},
  "steps": 10,
  "bonds": {"method": "explicit", "pairs": [[0, 1]], "stress_free": true, "check_set": true}
}"#;

#[test]
fn a_bond_list_missing_a_contact_fails_loudly_in_our_engine() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("chain.json");
    std::fs::write(&p, CHAIN).unwrap();
    dempar()
        .args(["run", p.to_str().unwrap(), "--engine", "rust", "--out", d.path().join("r").to_str().unwrap()])
        .assert()
        .code(3)
        .stderr(predicate::str::contains("pair (1, 2) is in contact but not in the bond list"));
}

#[test]
fn a_bond_list_missing_a_contact_fails_loudly_in_yade() {
    if !need_yade("a_bond_list_missing_a_contact_fails_loudly_in_yade") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("chain.json");
    std::fs::write(&p, CHAIN).unwrap();
    dempar()
        .args(["run", p.to_str().unwrap(), "--engine", "yade", "--out", d.path().join("y").to_str().unwrap()])
        .assert()
        .code(3)
        // The script writes its interactions after the bonding step; dempar checks them with the
        // same function as its own engine's.
        .stderr(predicate::str::contains("YADE's interactions after the bonding step differ from the bond list"))
        .stderr(predicate::str::contains("pair (1, 2) is in contact but not in the bond list"));
}
