//! The paper's loading tests (fixtures/cases/paper) through `dempar paper`: two paper-scale
//! cases in both engines with live YADE (the rest are recorded references), and the rows and
//! trends built from the recorded references alone.

mod common;
use common::*;

fn paper(out: &std::path::Path, args: &[&str]) -> assert_cmd::Command {
    let mut c = dempar();
    c.current_dir(repo()).arg("paper").args(args).arg("--json").arg("--out").arg(out);
    c
}

fn json_of(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(bytes)))
}

/// One paper-scale compression (the 10 x 10 cm prism, d_min 1 mm, 1596 spheres) and one
/// tension (the dog-bone, 1955 spheres), each to post-peak in both engines: the same curve, bit
/// for bit (the paper issue asks for peak_stress_rel_err <= 1e-9; we get 0).
#[test]
fn paper_scale_compression_and_tension_match_live_yade() {
    if !need_yade("paper_scale_compression_and_tension_match_live_yade") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let a = paper(
        d.path(),
        &["--engines", "rust,yade", "--yade", "live", "--only", "compression-2d-dmin1", "--only", "tension-2d-dmin1"],
    )
    .assert()
    .code(0);
    let p = json_of(&a.get_output().stdout);
    // YADE ran for both cases (not read from the references, which the rows are compared with below).
    let sources = p["yade_source"].as_array().unwrap();
    assert!(sources.len() == 2 && sources.iter().all(|s| s[1] == "live"), "{}", p["yade_source"]);
    let agreement = p["agreement"].as_array().unwrap();
    assert_eq!(agreement.len(), 2, "{p}");
    for g in agreement {
        assert_eq!(g["curve_identical"], true, "{g}");
        assert_eq!(g["peak_stress_rel_err"], 0.0, "{g}");
        assert_eq!(g["pass"], true, "{g}");
    }
    let rows = p["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for r in rows {
        assert_eq!(r["post_peak_reached"], true, "{r}");
        assert!(r["broken_bonds_at_peak"].as_u64().unwrap() > 0, "{r}");
    }
    for case in ["compression-2d-dmin1", "tension-2d-dmin1"] {
        let of = |e: &str| rows.iter().find(|r| r["case"] == case && r["engine"] == e).unwrap();
        for k in ["spheres", "bonds", "peak_stress", "strain_at_peak", "modulus", "steps", "broken_bonds_at_peak"] {
            assert_eq!(of("rust")[k], of("yade")[k], "{case}: {k}");
        }
    }
    assert!(d.path().join("report.html").is_file());
    // paper.md: the same rows and trends as Markdown.
    let md = std::fs::read_to_string(d.path().join("paper.md")).unwrap();
    for r in rows {
        let line = format!(
            "| {} | {} | {} | {} | ",
            r["case"].as_str().unwrap(),
            r["engine"].as_str().unwrap(),
            r["spheres"],
            r["bonds"]
        );
        assert!(md.contains(&line), "{line} in {md}");
    }
    assert!(md.contains("| compression-2d-dmin1 | 0.00e0 | 0.00e0 | yes | pass |"), "{md}");
    assert!(md.contains("## The paper's trends") && md.contains("compression cracks are vertical"), "{md}");
    // With two cases, only the crack trend has all it reads; the series are not judged.
    let trends = p["trends"].as_array().unwrap();
    let judged: Vec<&str> =
        trends.iter().filter(|t| t["judged"] == true).map(|t| t["name"].as_str().unwrap()).collect();
    assert_eq!(judged.len(), 2, "{judged:?}");
    assert!(judged.iter().all(|n| n.starts_with("compression cracks are vertical")), "{judged:?}");
    assert!(trends.iter().filter(|t| t["judged"] == true).all(|t| t["holds"] == true), "{trends:?}");

    // The recorded references (fixtures/reference/paper, from the matrix) are what live YADE
    // gives today, and `--engines yade --yade recorded` builds the same rows from them alone,
    // with no YADE: DEMPAR_YADE points nowhere.
    let r = tempfile::tempdir().unwrap();
    let a = paper(
        r.path(),
        &["--engines", "yade", "--yade", "recorded", "--only", "compression-2d-dmin1", "--only", "tension-2d-dmin1"],
    )
    .env("DEMPAR_YADE", "/nonexistent/yade")
    .assert()
    .code(0);
    let rec = json_of(&a.get_output().stdout);
    let yade_rows = |v: &serde_json::Value| {
        let mut rows: Vec<serde_json::Value> = v["rows"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["engine"] == "yade")
            .map(|r| {
                let mut r = r.clone();
                r.as_object_mut().unwrap().remove("wall_s");
                r
            })
            .collect();
        rows.sort_by_key(|r| r["case"].as_str().unwrap().to_string());
        rows
    };
    assert_eq!(yade_rows(&rec), yade_rows(&p));
    assert!(rec["yade_source"].as_array().unwrap().iter().all(|s| s[1] == "recorded"), "{rec}");
    // Nothing ran: no run directory at all (the rows are the references').
    assert!(!r.path().join("runs").exists(), "an engine ran");
}

/// `paper --engines yade --yade recorded` on the whole paper, with no YADE: the cases recorded
/// give their rows (each its reference's summary), the two never recorded (d_min 0.125 mm, a day
/// of YADE) are said and left out, the d_min trends wait for them, and the other nine trends are
/// judged as the README's "Against the paper's statements" reads them (a change in the judging,
/// or in a reference, must change both). Exit 1: a judged trend does not hold.
#[test]
fn the_recorded_references_alone_give_the_paper_rows_and_the_readmes_trends() {
    let refs = repo().join("fixtures/reference/paper");
    let mut names: Vec<String> =
        std::fs::read_dir(&refs).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names.len(), 18, "{names:?}");
    let missing = ["compression-2d-dmin0.125", "tension-2d-dmin0.125"];
    let d = tempfile::tempdir().unwrap();
    let a = paper(d.path(), &["--engines", "yade", "--yade", "recorded"])
        .env("DEMPAR_YADE", "/nonexistent/yade")
        .assert()
        .code(1);
    let p = json_of(&a.get_output().stdout);
    let err = String::from_utf8_lossy(&a.get_output().stderr);
    assert!(!d.path().join("runs").exists(), "an engine ran");
    let sources = p["yade_source"].as_array().unwrap();
    assert_eq!(sources.len(), 20, "{}", p["yade_source"]);
    for s in sources {
        let case = s[0].as_str().unwrap();
        let want = if missing.contains(&case) { "not recorded" } else { "recorded" };
        assert_eq!(s[1], want, "{case}");
    }
    for case in missing {
        assert!(err.contains(&format!("paper: {case}: no recorded YADE reference")), "{err}");
    }
    let rows = p["rows"].as_array().unwrap();
    let mut row_cases: Vec<&str> = rows.iter().map(|r| r["case"].as_str().unwrap()).collect();
    row_cases.sort();
    assert_eq!(row_cases, names);
    for r in rows {
        let case = r["case"].as_str().unwrap();
        assert_eq!(r["engine"], "yade", "{case}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(refs.join(case).join("summary.json")).unwrap()).unwrap();
        for (row, summary) in [
            ("spheres", "spheres"),
            ("bonds", "bonds_initial"),
            ("coordination_start", "coordination_start"),
            ("peak_stress", "peak_stress"),
            ("strain_at_peak", "strain_at_peak"),
            ("broken_bonds_at_peak", "bonds_broken_at_peak"),
            ("steps", "steps"),
        ] {
            assert_eq!(r[row], s[summary], "{case}: {row}");
        }
        assert_eq!(r["post_peak_reached"], s["stop_reason"] == "post_peak", "{case}");
    }
    let verdicts: Vec<(String, bool, bool)> = p["trends"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            assert_eq!(t["engine"], "yade", "{t}");
            (t["name"].as_str().unwrap().to_string(), t["judged"] == true, t["holds"] == true)
        })
        .collect();
    let expected: [(&str, bool, bool); 11] = [
        ("compression: strength rises with p", true, false),
        ("compression: stiffness rises with p", true, true),
        ("compression: brittleness rises with p", true, false),
        ("tension: strength rises with p", true, true),
        ("tension: stiffness rises with p", true, true),
        ("tension: brittleness rises with p", true, true),
        ("compression: the peak stays within +-10% over the d_min series", false, false),
        ("tension: strength falls as d_min falls", false, false),
        ("3D is more ductile than 2D in compression", true, false),
        ("the three-phase (ITZ) specimen differs from the two-phase one", true, true),
        ("compression cracks are vertical or inclined", true, false),
    ];
    assert_eq!(verdicts.len(), expected.len(), "{verdicts:?}");
    for ((name, judged, holds), (start, j, h)) in verdicts.iter().zip(expected) {
        assert!(name.starts_with(start), "{name} where {start} was expected");
        assert_eq!((*judged, *holds), (j, h), "{name}: (judged, holds)");
    }
    // The two waiting trends say why: the d_min 0.125 mm references were never recorded.
    let unjudged: Vec<&str> = p["trends"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["judged"] == false)
        .map(|t| t["evidence"].as_str().unwrap())
        .collect();
    assert_eq!(unjudged.len(), 2);
    assert!(
        unjudged.iter().all(|e| e.contains("d_min 0.125 mm: not recorded") && !e.contains("not run")),
        "{unjudged:?}"
    );
}

/// `--yade recorded` leaves out only a reference never made: a stale one (its case changed since)
/// is an error, and so is a paper with no reference at all.
#[test]
fn a_stale_reference_or_none_at_all_stops_the_recorded_paper() {
    let d = tempfile::tempdir().unwrap();
    let refs = d.path().join("refs");
    // Two references as recorded, then one of them made stale.
    for case in ["tension-2d-dmin1", "compression-2d-dmin1"] {
        let from = repo().join("fixtures/reference/paper").join(case);
        std::fs::create_dir_all(refs.join(case)).unwrap();
        for e in std::fs::read_dir(&from).unwrap() {
            let e = e.unwrap();
            if e.path().is_file() {
                std::fs::copy(e.path(), refs.join(case).join(e.file_name())).unwrap();
            }
        }
    }
    let stale = "tension-2d-dmin1";
    let stamp = refs.join(stale).join("stamp.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stamp).unwrap()).unwrap();
    v["case_sha256"] = serde_json::json!("0".repeat(64));
    std::fs::write(&stamp, v.to_string()).unwrap();
    // The case files themselves (not the whole paper's folder, whose 20 specimens take a minute
    // to build).
    let run = |cases: &[&str], code: i32| {
        let files: Vec<String> = cases.iter().map(|c| format!("fixtures/cases/paper/{c}.json")).collect();
        let mut args: Vec<&str> = files.iter().map(String::as_str).collect();
        args.extend(["--engines", "yade", "--yade", "recorded", "--references", refs.to_str().unwrap()]);
        let a = paper(&d.path().join("out"), &args).env("DEMPAR_YADE", "/nonexistent/yade").assert().code(code);
        String::from_utf8_lossy(&a.get_output().stderr).to_string()
    };
    let err = run(&[stale, "compression-2d-dmin1"], 2);
    assert!(err.contains(&format!("the recorded YADE reference of case \"{stale}\" is stale")), "{err}");
    // tension-2d-p95 has no reference there at all.
    let err = run(&["tension-2d-p95"], 2);
    assert!(err.contains("no recorded YADE reference for case \"tension-2d-p95\""), "{err}");
    assert!(!d.path().join("out").join("paper.json").exists());
    // The one reference that is fine gives its paper.
    run(&["compression-2d-dmin1"], 0);
    assert!(d.path().join("out").join("paper.json").exists());
}
