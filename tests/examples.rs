//! The README's examples (fixtures/cases/examples and the cases it points to) run as shown.

use crate::common;
use common::*;

fn summary(case: &str, out: &std::path::Path) -> serde_json::Value {
    dempar().current_dir(repo()).args(["run", case, "--engine", "rust", "--quiet", "--out"]).arg(out).assert().code(0);
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// An imported YADE sphere text: compression-2d's own specimen, moved 5 cm in x. The same
/// spheres and bonds give the same test, up to rounding: x + 0.05 m rounds each position anew
/// (by up to 7e-18 m), which the elastic branch keeps at 5e-9 in the modulus and the breaks
/// amplify to 3.6e-5 in the peak (measured), with the same bonds broken at the peak.
#[test]
fn an_imported_packing_away_from_the_origin_is_the_specimen_it_was_exported_from() {
    let d = tempfile::tempdir().unwrap();
    let imported = summary("fixtures/cases/examples/imported-packing.json", &d.path().join("imported"));
    let generated = summary("fixtures/cases/small/compression-2d.json", &d.path().join("generated"));
    for k in ["spheres", "bonds_initial"] {
        assert_eq!(imported[k], generated[k], "{k}");
    }
    assert_eq!(imported["stop_reason"], "post_peak");
    assert_eq!(imported["bonds_broken_at_peak"], generated["bonds_broken_at_peak"]);
    let rel = |k: &str| {
        let (a, b) = (imported[k].as_f64().unwrap(), generated[k].as_f64().unwrap());
        (a - b).abs() / b.abs()
    };
    assert!(rel("modulus") < 1e-7, "modulus off by {}", rel("modulus"));
    assert!(rel("peak_stress") < 1e-4, "peak off by {}", rel("peak_stress"));
}

/// Every case file the README's examples name runs in our engine.
#[test]
fn the_examples_named_in_the_readme_load() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let section = readme.split("## Examples").nth(1).expect("an Examples section").split("\n## ").next().unwrap();
    let named: Vec<&str> =
        section.split('`').filter(|s| s.starts_with("fixtures/cases/") && s.ends_with(".json")).collect();
    assert!(named.len() >= 5, "{named:?}");
    for case in named {
        let d = tempfile::tempdir().unwrap();
        dempar()
            .current_dir(repo())
            .args(["run", case, "--engine", "rust", "--quiet", "--out"])
            .arg(d.path().join("o"))
            .assert()
            .code(0);
    }
}
