//! `dempar compare A B`: curves from dempar runs and from users' own CSVs (YADE's saveDataTxt
//! layout, other column names, other units), the metrics' values on curves with a known
//! difference, and bad input with exit 2 naming the file, line and column.

use crate::common;
use common::*;
use predicates::prelude::*;
use std::path::Path;

const RUN: &str = "fixtures/reference/compression-2d";

fn compare(a: &Path, b: &Path, extra: &[&str], out: &Path) -> assert_cmd::Command {
    let mut c = dempar();
    c.current_dir(repo()).arg("compare").arg(a).arg(b).args(extra).arg("--json").arg("--out").arg(out);
    c
}

fn json_of(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(out)))
}

/// The recorded run's (strain, stress) points.
fn points() -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(repo().join(RUN).join("curve.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (f[2], f[3])
        })
        .collect()
}

#[test]
fn a_users_yade_curve_in_other_units_matches_the_run_it_was_made_from() {
    let d = tempfile::tempdir().unwrap();
    // As YADE's plot.saveDataTxt writes it: '# ' and tab-separated names; here strain in per
    // mille and stress in MPa, compression negative.
    let mut text = String::from("# i\teps\tsyy\n");
    for (k, (e, s)) in points().iter().enumerate() {
        text.push_str(&format!("{k}\t{}\t{}\n", e * 1e3, -s / 1e6));
    }
    let user = d.path().join("yade-run.txt");
    std::fs::write(&user, text).unwrap();
    let a = compare(
        &user,
        &repo().join(RUN),
        &["--columns", "strain=eps,stress=syy,strain_scale=1e-3,stress_scale=-1e6"],
        &d.path().join("c"),
    )
    .assert()
    .code(0);
    let c = json_of(&a.get_output().stdout);
    // The same curve up to the rounding of the unit changes.
    for k in ["peak_stress_rel_err", "strain_at_peak_rel_err", "modulus_rel_err", "curve_distance", "energy_rel_err"] {
        assert!(c[k].as_f64().unwrap() < 1e-12, "{k}: {c}");
    }
    // Every data row of the user's file was read (b is the run the rows were made from).
    assert_eq!(c["a"]["points"].as_u64().unwrap() as usize, points().len(), "{c}");
    assert_eq!(c["b"]["points"].as_u64().unwrap() as usize, points().len());
    assert!(d.path().join("c/overlay.svg").is_file() && d.path().join("c/compare.json").is_file());
}

/// A spreadsheet's CSV starts with a UTF-8 byte-order mark: it is not part of the first
/// column's name (it once made "no column \"strain\" (the columns are \u{feff}strain, ...)").
#[test]
fn a_users_csv_with_a_byte_order_mark_is_read_as_without() {
    let d = tempfile::tempdir().unwrap();
    let mut text = String::from("\u{feff}strain,stress\n");
    for (e, s) in points() {
        text.push_str(&format!("{e},{s}\n"));
    }
    let user = d.path().join("excel.csv");
    std::fs::write(&user, text).unwrap();
    let c = json_of(&compare(&user, &repo().join(RUN), &[], &d.path().join("c")).assert().code(0).get_output().stdout);
    assert_eq!(c["peak_stress_rel_err"], 0.0, "{c}");
    assert_eq!(c["a"]["points"].as_u64().unwrap() as usize, points().len(), "{c}");
}

#[test]
fn a_curve_ten_percent_higher_is_ten_percent_off() {
    let d = tempfile::tempdir().unwrap();
    let mut text = String::from("strain,stress\n");
    for (e, s) in points() {
        text.push_str(&format!("{e},{}\n", 1.1 * s));
    }
    let user = d.path().join("higher.csv");
    std::fs::write(&user, text).unwrap();
    let c = json_of(&compare(&user, &repo().join(RUN), &[], &d.path().join("c")).assert().code(0).get_output().stdout);
    // |1.1 s - s| / (1.1 s) at the peak and on the modulus; the same strains.
    for k in ["peak_stress_rel_err", "modulus_rel_err", "energy_rel_err"] {
        assert!((c[k].as_f64().unwrap() - 0.1 / 1.1).abs() < 1e-9, "{k}: {c}");
    }
    assert_eq!(c["strain_at_peak_rel_err"], 0.0);
    assert_eq!(c["identical"], false);
    // A dempar run against itself: identical, every error exactly 0.
    let c = json_of(
        &compare(&repo().join(RUN), &repo().join(RUN), &[], &d.path().join("s")).assert().code(0).get_output().stdout,
    );
    assert_eq!(c["identical"], true);
    assert_eq!(c["curve_distance"], 0.0);
}

#[test]
fn bad_curves_exit_2_naming_the_file_the_line_and_the_column() {
    let d = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = d.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let run = repo().join(RUN);
    let cases: Vec<(std::path::PathBuf, Vec<&str>, String)> = vec![
        (
            write("names.csv", "eps,sig\n0,0\n1,1\n"),
            vec![],
            "line 1: no column \"strain\" (the columns are eps, sig)".into(),
        ),
        (
            write("text.csv", "strain,stress\n0,0\n1e-3,fast\n"),
            vec![],
            "text.csv: line 3: stress = \"fast\": not a number".into(),
        ),
        (
            write("short.csv", "strain,stress\n0,0\n1e-3\n"),
            vec![],
            "short.csv: line 3: 1 fields, no column \"stress\"".into(),
        ),
        (write("one.csv", "strain,stress\n0,0\n"), vec![], "1 data rows: a curve needs at least 2".into()),
        (
            write("ok.csv", "strain,stress\n0,0\n1,1\n"),
            vec!["--columns", "strain=e,size=3"],
            "unknown key \"size\"".into(),
        ),
        (write("ok2.csv", "strain,stress\n0,0\n1,1\n"), vec!["--columns", "stress_scale=0"], "stress_scale = 0".into()),
        (d.path().join("missing.csv"), vec![], "missing.csv: cannot read".into()),
    ];
    for (file, extra, expected) in cases {
        compare(&file, &run, &extra, &d.path().join("never"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains(expected.as_str()));
    }
    assert!(!d.path().join("never").exists(), "nothing is written from bad input");
}
