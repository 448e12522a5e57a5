//! Recorded YADE references: a verdict without YADE, stale references refused, and their
//! refresh. (The live pass over every CI case, which finds them still YADE's runs, is
//! tests/all_ci_cases.rs.)

use crate::common;
use common::*;
use predicates::prelude::*;

pub(crate) const ALL: [&str; 5] = [
    "fixtures/cases/unit",
    "fixtures/cases/closed-form",
    "fixtures/cases/multibody",
    "fixtures/cases/specimen",
    "fixtures/cases/small",
];

/// The case files in ALL: every one has a recorded reference and is in the verdict.
pub(crate) fn all_cases() -> usize {
    ALL.iter()
        .map(|d| {
            std::fs::read_dir(repo().join(d))
                .unwrap()
                .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "json"))
                .count()
        })
        .sum()
}

/// A PATH with no yade on it.
fn no_yade_path() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn recorded_mode_passes_every_ci_case_without_yade() {
    let out = tempfile::tempdir().unwrap();
    let empty = no_yade_path();
    // `auto` without YADE is `recorded`, case by case: one case shows it (the whole set ran in
    // both modes before, the same runs twice).
    let a = dempar()
        .current_dir(repo())
        .env("PATH", empty.path())
        .env_remove("DEMPAR_YADE")
        .args(["validate", "fixtures/cases/unit/b-bonded-tension-break.json", "--yade", "auto", "--json", "--out"])
        .arg(out.path().join("auto"))
        .assert()
        .code(0);
    let v: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    assert_eq!(v["yade"]["mode"], "recorded", "auto without YADE");
    assert_eq!((v["pass"].clone(), v["cases"].as_array().unwrap().len()), (true.into(), 1));
    for mode in ["recorded"] {
        let a = dempar()
            .current_dir(repo())
            .env("PATH", empty.path())
            .env_remove("DEMPAR_YADE")
            .arg("validate")
            .args(ALL)
            .args(["--yade", mode, "--json", "--out"])
            .arg(out.path().join(mode))
            .assert()
            .code(0);
        let v: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
        assert_eq!(v["yade"]["mode"], "recorded", "{mode}");
        assert_eq!(v["yade"]["version"], "2023.02a");
        assert_eq!(v["pass"], true);
        let cases = v["cases"].as_array().unwrap();
        assert_eq!(cases.len(), all_cases());
        assert!(cases.len() >= 23, "{} cases", cases.len());
        let html = std::fs::read_to_string(out.path().join(mode).join("report.html")).unwrap();
        assert!(html.matches("<svg").count() >= 6 * 3, "report.html has {} plots", html.matches("<svg").count());
        assert!(
            !html.contains("src=\"http") && !html.contains("href=\"http"),
            "the report loads nothing from the network"
        );
        for c in cases {
            assert!(html.contains(&format!("id=\"{}\"", c["name"].as_str().unwrap())) || c["kind"] == "parity");
        }
        for c in cases.iter().filter(|c| c["kind"] == "loading") {
            for m in ["peak_stress_rel_err", "strain_at_peak_rel_err", "modulus_rel_err", "coordination_start_diff"] {
                assert_eq!(c["metrics"][m]["value"], 0.0, "{}: {m}", c["name"]);
            }
            assert_eq!(c["metrics"]["crack_map_correlation"]["value"], 1.0);
        }
    }
}

#[test]
fn a_stale_or_missing_reference_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let mut c: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/cases/unit/b-bonded-tension-break.json")).unwrap(),
    )
    .unwrap();
    c["steps"] = 1999.into();
    let p = d.path().join("b-bonded-tension-break.json");
    std::fs::write(&p, c.to_string()).unwrap();
    let refs = repo().join("fixtures/reference");
    dempar()
        .args(["validate", p.to_str().unwrap(), "--yade", "recorded", "--references", refs.to_str().unwrap(), "--out"])
        .arg(d.path().join("o"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("is stale").and(predicate::str::contains("refresh-references")));
    let q = d.path().join("brand-new.json");
    std::fs::write(&q, c.to_string()).unwrap();
    dempar()
        .args(["validate", q.to_str().unwrap(), "--yade", "recorded", "--references", refs.to_str().unwrap(), "--out"])
        .arg(d.path().join("o"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no recorded YADE reference"));
}

/// `refresh-references` itself (YADE run again, two cases at a time), on a parity case, one that
/// breaks a bond and the shortest small loading case: the same references as committed, each
/// said to be unchanged.
#[test]
fn refresh_references_records_what_yade_gives_and_says_what_changed() {
    if !need_yade("refresh_references_records_what_yade_gives_and_says_what_changed") {
        return;
    }
    let fresh = tempfile::tempdir().unwrap();
    let names = ["a-bonded-compression", "b-bonded-tension-break", "compression-2d-density-scaling"];
    // A stale copy of one of them first: the refresh replaces it and says so.
    let stale = fresh.path().join(names[0]);
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join("stamp.json"), "{}").unwrap();
    let a = dempar()
        .current_dir(repo())
        .args(["refresh-references", "--jobs", "2", "--references"])
        .arg(fresh.path())
        .args([
            "fixtures/cases/unit/a-bonded-compression.json",
            "fixtures/cases/unit/b-bonded-tension-break.json",
            "fixtures/cases/small/compression-2d-density-scaling.json",
        ])
        .assert()
        .code(0);
    let stdout = String::from_utf8_lossy(&a.get_output().stdout).to_string();
    let said: Vec<&str> = stdout.lines().collect();
    assert_eq!(said.len(), 3, "one line per case, in their order: {stdout}");
    for (line, name) in said.iter().zip(names) {
        assert!(line.starts_with(&format!("{name}: ")) && line.ends_with(" (new (or was stale))"), "{line}");
    }
    let files = same_as_committed(fresh.path(), &names.map(String::from));
    assert_eq!(files, 2 + 2 + 2 + dempar::results::references::LOADING_FILES.len());
    // Again into the same directory: the same run, said to be unchanged.
    let a = dempar()
        .current_dir(repo())
        .args(["refresh-references", "--references"])
        .arg(fresh.path())
        .arg("fixtures/cases/unit/b-bonded-tension-break.json")
        .assert()
        .code(0);
    let stdout = String::from_utf8_lossy(&a.get_output().stdout).to_string();
    let line = stdout.trim_end();
    assert!(
        line.starts_with("b-bonded-tension-break: ") && line.ends_with(" (unchanged)") && !line.contains('\n'),
        "{stdout}"
    );
}

/// Compares each reference in `fresh` with the committed one, file by file (the wall times
/// aside); returns how many files were compared.
pub(crate) fn same_as_committed(fresh: &std::path::Path, names: &[String]) -> usize {
    let committed = repo().join("fixtures/reference");
    let json = |path: &std::path::Path, volatile: &[&str]| {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        for k in volatile {
            v.as_object_mut().unwrap().remove(*k);
        }
        v
    };
    let mut n = 0;
    for name in names {
        let (a, b) = (fresh.join(name), committed.join(name));
        let kind = json(&a.join("stamp.json"), &[])["kind"].as_str().unwrap().to_string();
        let files: Vec<&str> = match kind.as_str() {
            "parity" => vec!["stamp.json", "trace-digests.json"],
            // Every CI loading case's reference has the gauge (recorded since it came).
            "loading" => {
                ["stamp.json", "gauge.csv"].into_iter().chain(dempar::results::references::LOADING_FILES).collect()
            }
            k => panic!("{name}: a reference of kind {k}"),
        };
        for f in files {
            let what = format!("{name}/{f}: the recorded reference no longer matches YADE");
            match f {
                // The wall times differ run to run; nothing else may.
                "trace-digests.json" => {
                    let strip = |p: &std::path::Path| {
                        let mut v = json(p, &[]);
                        v["meta"]["wall_s"] = 0.into();
                        v
                    };
                    assert_eq!(strip(&a.join(f)), strip(&b.join(f)), "{what}");
                }
                "meta.json" | "summary.json" => {
                    let volatile = ["wall_s", "steps_per_s"];
                    assert_eq!(json(&a.join(f), &volatile), json(&b.join(f), &volatile), "{what}");
                }
                _ => assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{what}"),
            }
            n += 1;
        }
    }
    n
}

/// Largest kinetic energy over the recorded steps, and the bonds intact at the last one.
pub(crate) fn standstill(dir: &std::path::Path) -> (f64, usize) {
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

/// The names of the case files in ALL (a case's reference is named after its file), sorted.
pub(crate) fn case_stems() -> Vec<String> {
    let mut stems: Vec<String> = ALL
        .iter()
        .flat_map(|d| std::fs::read_dir(repo().join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    stems.sort();
    stems
}

/// The recorded YADE run the engine's p03 test reads (fixtures/yade-records/p03-shear) is what
/// YADE 2023.02a prints for its script today, line for line.
#[test]
fn recorded_p03_run_is_what_yade_prints() {
    if !need_yade("recorded_p03_run_is_what_yade_prints") {
        return;
    }
    let dir = repo().join("fixtures/yade-records/p03-shear");
    let yade = std::env::var_os("DEMPAR_YADE").unwrap_or_else(|| "yade".into());
    let o = std::process::Command::new(yade).args(["-n", "-x", "p03.py"]).current_dir(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed: Vec<String> =
        String::from_utf8_lossy(&o.stdout).lines().filter(|l| l.starts_with("iter")).map(str::to_string).collect();
    let recorded: Vec<String> =
        std::fs::read_to_string(dir.join("p03.out")).unwrap().lines().map(str::to_string).collect();
    assert_eq!(printed.len(), 16);
    assert_eq!(printed, recorded);
}
