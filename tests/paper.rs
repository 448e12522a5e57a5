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
