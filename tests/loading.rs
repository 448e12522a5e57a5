//! Uniaxial compression and tension of the small specimens (compression also between rigid
//! walls): each run ends past the peak and writes the full output set, with the same columns from
//! the same specimen and bonds as YADE's recorded runs, and (as the engines agree bit for bit) the
//! same numbers. Those recorded runs are YADE's today: tests/all_ci_cases.rs records every CI case
//! again with live YADE and compares the files, so that ours = recorded = live YADE.

use crate::common;
use common::*;
use std::path::Path;

const FILES: [&str; 11] = [
    "meta.json",
    "summary.json",
    "curve.csv",
    "gauge.csv",
    "events.csv",
    "snapshots/start/bodies.csv",
    "snapshots/start/contacts.csv",
    "snapshots/peak/bodies.csv",
    "snapshots/peak/contacts.csv",
    "snapshots/post-peak/bodies.csv",
    "snapshots/post-peak/contacts.csv",
];

/// What a run's meta.json or summary.json says of its run, without what differs between the
/// engines and between runs (which engine, its version, the times).
fn run_figures(p: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    for k in ["engine", "engine_version", "wall_s", "steps_per_s"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

fn run(case: &str, engine: &str, out: &Path) -> serde_json::Value {
    dempar()
        .current_dir(repo())
        .args(["run", &format!("fixtures/cases/small/{case}.json"), "--engine", engine, "--quiet", "--out"])
        .arg(out)
        .assert()
        .code(0);
    for f in FILES {
        assert!(out.join(f).is_file(), "{engine} {case}: {f} missing");
    }
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn check_past_peak(s: &serde_json::Value, what: &str) {
    let (peak, last) = (s["peak_stress"].as_f64().unwrap(), s["final_stress"].as_f64().unwrap());
    assert!(peak > 0.0 && last < 0.8 * peak, "{what}: peak {peak}, last {last}");
    assert_eq!(s["stop_reason"], "post_peak", "{what}");
    assert!(s["bonds_broken"].as_u64().unwrap() > 0, "{what}");
    assert!(s["initial_modulus"].as_f64().unwrap() > 0.0, "{what}");
}

fn lines(p: &Path) -> Vec<String> {
    std::fs::read_to_string(p).unwrap().lines().map(str::to_string).collect()
}

/// Same header; the same numbers, compared as doubles (the engines format them differently).
fn same_table(a: &Path, b: &Path) {
    let (la, lb) = (lines(a), lines(b));
    assert_eq!(la[0], lb[0], "{}: columns differ", a.display());
    assert_eq!(la.len(), lb.len(), "{}: row counts differ", a.display());
    for (k, (ra, rb)) in la.iter().zip(&lb).enumerate().skip(1) {
        assert_eq!(ra.split(',').count(), rb.split(',').count(), "{} line {}: field counts differ", a.display(), k + 1);
        for (x, y) in ra.split(',').zip(rb.split(',')) {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(u), Ok(v)) => assert_eq!(u, v, "{} line {}: {x} vs {y}", a.display(), k + 1),
                _ => assert_eq!(x, y, "{} line {}", a.display(), k + 1),
            }
        }
    }
}

/// compression-2d-walls: the same specimen between smooth rigid walls (utils.wall,
/// Ig2_Wall_Sphere_ScGeom, FrictPhys, CundallStrack) instead of boundary layers.
#[test]
fn small_compression_and_tension_end_past_the_peak_with_yades_numbers() {
    let d = tempfile::tempdir().unwrap();
    for case in ["compression-2d", "tension-2d", "compression-2d-itz", "compression-2d-walls"] {
        let r = d.path().join(case);
        let s = run(case, "rust", &r);
        check_past_peak(&s, case);
        // Quasi-static: the kinetic energy of the specimen stays below 5% of its elastic energy
        // while it is loaded to the peak (docs/cases.md's criterion).
        assert!(s["max_kinetic_over_elastic_before_peak"].as_f64().unwrap() < 0.05, "{case}: not quasi-static: {s}");
        let y = repo().join("fixtures/reference").join(case);
        let sy: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(y.join("summary.json")).unwrap()).unwrap();
        check_past_peak(&sy, &format!("YADE's {case}"));
        assert_eq!(sy["engine_version"], "2023.02a");
        // The same specimen and bonds (YADE checks its interactions against the list after the
        // bonding step, and exits 3 otherwise), the same numbers.
        for k in ["spheres", "bonds_initial", "peak_stress", "steps"] {
            assert_eq!(s[k], sy[k], "{case}: {k}");
        }
        for f in ["meta.json", "summary.json"] {
            assert_eq!(run_figures(&r.join(f)), run_figures(&y.join(f)), "{case}: {f}");
        }
        for f in FILES.iter().filter(|f| f.ends_with(".csv")) {
            same_table(&r.join(f), &y.join(f));
        }
    }
}

fn csv_rows(p: &Path) -> Vec<Vec<f64>> {
    lines(p).iter().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect()).collect()
}

/// `bonds_within_layers: false` leaves out exactly the generator's bonds whose two spheres lie in
/// the same boundary layer (the layers' spheres found as the loading finds them: within `layer`
/// of the top or bottom); the bonds that tie a layer to the prism stay. YADE is given the same
/// list, and the two curves are the same numbers (YADE's recorded run of the case).
#[test]
fn boundary_layers_left_unbonded_within_themselves_keep_only_the_other_bonds() {
    let d = tempfile::tempdir().unwrap();
    let spec = d.path().join("specimen");
    dempar()
        .current_dir(repo())
        .args(["specimen", "fixtures/cases/small/compression-2d-cut-layers.json", "--out"])
        .arg(&spec)
        .assert()
        .code(0);
    let spheres = csv_rows(&spec.join("specimen.csv")); // id,x,y,z,radius,phase
    let (lo, hi) = spheres.iter().fold((f64::MAX, f64::MIN), |(lo, hi), s| (lo.min(s[2] - s[4]), hi.max(s[2] + s[4])));
    let layer = 0.002;
    let layer_of = |i: usize| {
        let s = &spheres[i];
        if s[2] + s[4] >= hi - layer {
            1
        } else if s[2] - s[4] <= lo + layer {
            2
        } else {
            0
        }
    };
    let all: Vec<(usize, usize)> =
        csv_rows(&spec.join("bonds.csv")).iter().map(|r| (r[0] as usize, r[1] as usize)).collect();
    let mut kept: Vec<(usize, usize)> =
        all.iter().copied().filter(|&(i, j)| layer_of(i) == 0 || layer_of(i) != layer_of(j)).collect();
    kept.sort_unstable();
    let cut = all.len() - kept.len();
    let tying = kept.iter().filter(|&&(i, j)| (layer_of(i) == 0) != (layer_of(j) == 0)).count();
    assert!(cut > 10 && tying > 10, "the test specimen must have bonds within its layers ({cut}) and across ({tying})");

    let case = "compression-2d-cut-layers";
    let r = d.path().join("rust");
    let s = run(case, "rust", &r);
    check_past_peak(&s, case);
    assert_eq!(s["bonds_initial"].as_u64().unwrap() as usize, kept.len(), "{s}");
    let mut bonded: Vec<(usize, usize)> = csv_rows(&r.join("snapshots/start/contacts.csv"))
        .iter()
        .filter(|c| c[6] == 1.0)
        .map(|c| ((c[0] as usize).min(c[1] as usize), (c[0] as usize).max(c[1] as usize)))
        .collect();
    bonded.sort_unstable();
    assert_eq!(bonded, kept, "the bonds at the start are the generator's less those within a layer");

    // YADE, given the same list, makes the same bonds and gives the same numbers: its recorded
    // run of this very case (tests/all_ci_cases.rs runs YADE on it again and finds these files).
    let resolved = dempar::case::load(&repo().join(format!("fixtures/cases/small/{case}.json"))).unwrap();
    let (y, _) = dempar::results::references::recorded(&resolved, &repo().join("fixtures/reference"))
        .expect("the recorded reference is of this very case (its stamp)")
        .expect("a recorded reference");
    let sy: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(y.join("summary.json")).unwrap()).unwrap();
    assert_eq!(sy["engine_version"], "2023.02a");
    assert_eq!(sy["bonds_initial"], s["bonds_initial"]);
    for f in ["curve.csv", "events.csv", "snapshots/start/contacts.csv", "snapshots/peak/contacts.csv"] {
        same_table(&r.join(f), &y.join(f));
    }
}

/// The layers chosen three ways give what each says: `layer_by: centre` takes the spheres whose
/// centre lies within `layer` of a face (fewer than by surface), and `layer_ids` listing exactly
/// those spheres gives the same run, number for number; YADE, given the list, the same curve.
/// (At four times the case's strain rate: the layers are what is tested, and the runs, YADE's
/// included, reach their stop past the peak in a quarter of the steps.)
#[test]
fn layers_by_centre_and_listed_by_id_are_the_same_layers_in_both_engines() {
    let d = tempfile::tempdir().unwrap();
    let base = repo().join("fixtures/cases/small/compression-2d-cut-layers.json");
    let case: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&base).unwrap()).unwrap();
    let spec = d.path().join("specimen");
    dempar().current_dir(repo()).arg("specimen").arg(&base).arg("--out").arg(&spec).assert().code(0);
    let spheres = csv_rows(&spec.join("specimen.csv")); // id,x,y,z,radius,phase
    let (lo, hi) = spheres.iter().fold((f64::MAX, f64::MIN), |(lo, hi), s| (lo.min(s[2] - s[4]), hi.max(s[2] + s[4])));
    let layer = case["loading"]["layer"].as_f64().unwrap();
    let by_centre = |top: bool| -> Vec<usize> {
        (0..spheres.len())
            .filter(|&i| if top { spheres[i][2] >= hi - layer } else { spheres[i][2] <= lo + layer })
            .collect()
    };
    let by_surface = spheres.iter().filter(|s| s[2] + s[4] >= hi - layer || s[2] - s[4] <= lo + layer).count();
    let (top, bottom) = (by_centre(true), by_centre(false));
    assert!(!top.is_empty() && !bottom.is_empty() && top.len() + bottom.len() < by_surface, "{top:?} {bottom:?}");

    let write = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        let mut c = case.clone();
        c["loading"]["strain_rate"] = 4.0.into();
        edit(&mut c["loading"]);
        let p = d.path().join(format!("{name}.json"));
        std::fs::write(&p, serde_json::to_string_pretty(&c).unwrap()).unwrap();
        p
    };
    let centre = write("centre", &|l| l["layer_by"] = "centre".into());
    let listed = write("listed", &|l| {
        l.as_object_mut().unwrap().remove("layer");
        l["layer_ids"] = serde_json::json!({"top": top, "bottom": bottom});
    });
    let go = |p: &Path, engine: &str| {
        let out = d.path().join(format!("{}-{engine}", p.file_stem().unwrap().to_string_lossy()));
        dempar()
            .current_dir(repo())
            .arg("run")
            .arg(p)
            .args(["--engine", engine, "--quiet", "--out"])
            .arg(&out)
            .assert()
            .code(0);
        out
    };
    let (rc, rl) = (go(&centre, "rust"), go(&listed, "rust"));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rc.join("summary.json")).unwrap()).unwrap();
    check_past_peak(&s, "centre");
    for f in ["curve.csv", "events.csv", "snapshots/start/contacts.csv"] {
        assert_eq!(lines(&rc.join(f)), lines(&rl.join(f)), "{f}: by centre and listed differ");
    }
    // Not the default rule's layers: by surface (the recorded run of the case as it is) the
    // layers are larger and cut more bonds.
    let surface: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/reference/compression-2d-cut-layers/summary.json")).unwrap(),
    )
    .unwrap();
    assert!(surface["bonds_initial"].as_u64().unwrap() < s["bonds_initial"].as_u64().unwrap(), "{surface} {s}");

    if !need_yade("layers_by_centre_and_listed_by_id_are_the_same_layers_in_both_engines") {
        return;
    }
    let y = go(&listed, "yade");
    for f in ["curve.csv", "events.csv"] {
        same_table(&rl.join(f), &y.join(f));
    }
}
