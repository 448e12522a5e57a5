//! The paper's loading tests (fixtures/cases/paper) through `dempar paper`: two paper-scale
//! cases in our engine against their recorded YADE references, a small case with live YADE, and
//! the rows and trends built from the recorded references alone.

use crate::common;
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
/// tension (the dog-bone, 1955 spheres), each to post-peak in our engine: YADE's recorded curve,
/// bit for bit (the paper issue asks for peak_stress_rel_err <= 1e-9; we get 0). No YADE runs
/// (DEMPAR_YADE points nowhere): the references are YADE 2023.02a's runs of these very cases
/// (their stamps hash the resolved case), made again and compared by `make paper-references`;
/// the live path of `paper` is the next test's, on a case of seconds.
#[test]
fn paper_scale_compression_and_tension_are_yades_recorded_runs_bit_for_bit() {
    let d = tempfile::tempdir().unwrap();
    let a = paper(
        d.path(),
        &[
            "--engines",
            "rust,yade",
            "--yade",
            "recorded",
            "--only",
            "compression-2d-dmin1",
            "--only",
            "tension-2d-dmin1",
        ],
    )
    .env("DEMPAR_YADE", "/nonexistent/yade")
    .assert()
    .code(0);
    let p = json_of(&a.get_output().stdout);
    let sources = p["yade_source"].as_array().unwrap();
    assert!(sources.len() == 2 && sources.iter().all(|s| s[1] == "recorded"), "{}", p["yade_source"]);
    // Ours ran; YADE's side is the reference's directory, not a run.
    for case in ["compression-2d-dmin1", "tension-2d-dmin1"] {
        assert!(d.path().join("runs").join(case).join("rust/curve.csv").is_file(), "{case}: ours did not run");
        assert!(!d.path().join("runs").join(case).join("yade").exists(), "{case}: YADE ran");
    }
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
    assert!(
        md.contains("## The paper's claims") && md.contains("compression: vertical or inclined macro-cracks"),
        "{md}"
    );
    // With two cases, only the crack claims have all they read (each over the paper's cases that
    // were run); the series are not judged, so nothing fails (exit 0). With thin unbonded ends
    // the d_min 1 mm prism's post-peak breaks gather in a steep band (75 degrees across
    // mid-height, 2.8 times the even share; with the 10 mm bonded layers they spread, just
    // short of twice); the dog-bone's across its neck.
    let trends = p["trends"].as_array().unwrap();
    let judged: Vec<(&str, &str, &str)> = trends
        .iter()
        .filter(|t| t["judged"] == true)
        .map(|t| (t["engine"].as_str().unwrap(), t["name"].as_str().unwrap(), t["verdict"].as_str().unwrap()))
        .collect();
    let mut expected = Vec::new();
    for engine in ["rust", "yade"] {
        expected.push((engine, "compression: vertical or inclined macro-cracks", "holds"));
        expected.push((engine, "tension: one horizontal crack across the narrower region", "holds"));
    }
    assert_eq!(judged, expected);
}

/// `paper --yade live` runs YADE itself, through the matrix as ours, and the two meet bit for
/// bit: on compression-2d's prism at half the size and four times the strain rate (a case of its
/// own, so no other test runs it; YADE's run takes seconds).
#[test]
fn paper_with_live_yade_runs_yade_and_gives_ours_bit_for_bit() {
    if !need_yade("paper_with_live_yade_runs_yade_and_gives_ours_bit_for_bit") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let mut c: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/cases/small/compression-2d.json")).unwrap(),
    )
    .unwrap();
    c["specimen"]["generate"]["shape"]["prism"] = serde_json::json!({ "width": 0.02, "height": 0.02 });
    c["loading"]["strain_rate"] = 4.0.into();
    let case = d.path().join("compression-2d-half.json");
    std::fs::write(&case, c.to_string()).unwrap();
    let out = d.path().join("out");
    let a = paper(&out, &[case.to_str().unwrap(), "--engines", "rust,yade", "--yade", "live"]).assert().code(0);
    let p = json_of(&a.get_output().stdout);
    assert_eq!(p["yade_source"], serde_json::json!([["compression-2d-half", "live"]]));
    let g = &p["agreement"][0];
    assert_eq!(g["curve_identical"], true, "{g}");
    assert_eq!(g["peak_stress_rel_err"], 0.0, "{g}");
    assert_eq!(g["pass"], true, "{g}");
    // YADE's own run, in the paper's run directory, with what YADE's script wrote.
    let yade = out.join("runs/compression-2d-half/yade");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(yade.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["stop_reason"], "post_peak", "{meta}");
    let rows = p["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{rows:?}");
    let of = |e: &str| rows.iter().find(|r| r["engine"] == e).unwrap();
    assert!(of("rust")["spheres"].as_u64().unwrap() > 30, "{rows:?}");
    assert_eq!(of("yade")["spheres"], meta["spheres"]);
    for k in ["spheres", "bonds", "peak_stress", "strain_at_peak", "modulus", "steps", "broken_bonds_at_peak"] {
        assert_eq!(of("rust")[k], of("yade")[k], "{k}");
    }
    assert!(of("yade")["post_peak_reached"] == true && of("rust")["broken_bonds_at_peak"].as_u64().unwrap() > 0);
}

/// `paper --engines yade --yade recorded` on the whole paper, with no YADE: the cases recorded
/// give their rows (each what YADE's script wrote), the two never recorded (d_min 0.125 mm, a day
/// of YADE) are said and left out, the d_min claims wait for them, and the other claims are
/// judged as docs/paper-results.md's "Against the paper's claims" reads them (a change in the judging, or
/// in a reference, must change both). Exit 1: a judged claim fails.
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
    // The d_min 0.125 mm pair has YADE windows from our state instead (fixtures/reference/windows,
    // `dempar window --record-into`), and says how many are bit for bit: all of them, since ours
    // restarts its collider as YADE's rebuilt scene does (docs/windows.md, "The collider at the
    // first step"). compression: after the first breaks, at the peak, after it; tension: after
    // the first breaks, its first maximum, the drop after it, and the run's highest stress.
    let windows = |case: &str| {
        match case {
        "compression-2d-dmin0.125" => {
            "windows: 3 of 3 bit for bit, from steps 78400 (2000 steps), 227360 (2000 steps), 313600 (2000 steps)"
        }
        _ => "windows: 4 of 4 bit for bit, from steps 50240 (2000 steps), 97968 (2600 steps), 150720 (2000 steps), 828960 (2600 steps)",
    }
    };
    for s in sources {
        let case = s[0].as_str().unwrap();
        let want = if missing.contains(&case) { windows(case) } else { "recorded" };
        assert_eq!(s[1], want, "{case}");
    }
    let report = std::fs::read_to_string(d.path().join("paper.md")).unwrap();
    for case in missing {
        let w = windows(case);
        assert!(err.contains(&format!("paper: {case}: no whole YADE reference, so no YADE row; YADE's {w}")), "{err}");
        assert!(report.contains(&format!("| {case} | {w} |")), "{report}");
    }
    let rows = p["rows"].as_array().unwrap();
    let mut row_cases: Vec<&str> = rows.iter().map(|r| r["case"].as_str().unwrap()).collect();
    row_cases.sort();
    assert_eq!(row_cases, names);
    // Each row is YADE's run as YADE's script wrote it (meta.json: its own count of spheres and
    // bonds, its steps and stop, the peak it tracked at every step; curve.csv: its records),
    // not dempar's summary of it read back.
    for r in rows {
        let case = r["case"].as_str().unwrap();
        assert_eq!(r["engine"], "yade", "{case}");
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(refs.join(case).join("meta.json")).unwrap()).unwrap();
        for (row, written) in [
            ("spheres", &meta["spheres"]),
            ("bonds", &meta["bonds_initial"]),
            ("steps", &meta["steps"]),
            ("peak_stress", &meta["peak"]["stress"]),
            ("strain_at_peak", &meta["peak"]["strain"]),
        ] {
            assert_eq!(&r[row], written, "{case}: {row}");
        }
        assert_eq!(r["post_peak_reached"], meta["stop_reason"] == "post_peak", "{case}");
        // The curve's first record gives the starting coordination; the record nearest the
        // peak's step (the first of two as near) its broken bonds.
        let curve = std::fs::read_to_string(refs.join(case).join("curve.csv")).unwrap();
        let mut lines = curve.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
        let records: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect()).collect();
        assert_eq!(r["coordination_start"].as_f64().unwrap(), records[0][col("coordination_number")], "{case}");
        let peak_step = meta["peak"]["step"].as_f64().unwrap();
        let nearest =
            records.iter().min_by(|a, b| (a[0] - peak_step).abs().total_cmp(&(b[0] - peak_step).abs())).unwrap();
        assert_eq!(r["broken_bonds_at_peak"].as_f64().unwrap(), nearest[col("bonds_broken")], "{case}");
    }
    let verdicts: Vec<(String, String)> = p["trends"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            assert_eq!(t["engine"], "yade", "{t}");
            assert!(!t["claim"].as_str().unwrap().is_empty(), "{t}");
            (t["name"].as_str().unwrap().to_string(), t["verdict"].as_str().unwrap().to_string())
        })
        .collect();
    let expected: [(&str, &str); 24] = [
        ("compression: strength rises with p", "fails"),
        ("compression: stiffness rises with p", "holds"),
        ("compression: ductility falls as p rises", "fails"),
        ("tension: strength rises with p", "holds"),
        ("tension: stiffness rises with p", "holds"),
        ("tension: ductility falls as p rises", "holds"),
        ("tension: the strength more than twice the laboratory's", "not_judged"),
        ("compression: less brittle after the peak as d_min falls", "not_judged"),
        ("compression: the peak almost the same over d_min", "not_judged"),
        ("compression: the strain at the peak almost the same over d_min", "not_judged"),
        ("tension: the ductility not affected by d_min", "not_judged"),
        ("tension: the strength falls as d_min falls", "not_judged"),
        ("tension: d_min 1 mm about 50% and d_min 0.5 mm about 10% above", "fails"),
        // Holds since the 2D prisms have thin unbonded ends: energy ductility 3D 0.333 against
        // 2D d_min 1 mm 0.270 (with 10 mm bonded layers it failed).
        ("compression: 3D more ductile than 2D", "holds"),
        ("compression: 3D stress fluctuations smaller than 2D", "holds"),
        ("compression: 3D very similar to the laboratory", "not_judged"),
        ("tension: 3D ductility too small and strength too high", "not_judged"),
        ("compression: the three-phase (ITZ) material more ductile", "fails"),
        // Holds, narrowly, since the dog-bones have thin glued ends: 0.084 against 0.078 (one
        // seed; the seeds' spread is larger, see docs/paper-results.md).
        ("tension: the three-phase (ITZ) material more ductile", "holds"),
        ("the three-phase (ITZ) curves against the laboratory", "not_judged"),
        ("compression: vertical or inclined macro-cracks", "fails"),
        ("tension: one horizontal crack across the narrower region", "fails"),
        ("compression: two cracks near the peak", "not_judged"),
        ("tension: a horizontal crack running from one side", "not_judged"),
    ];
    assert_eq!(verdicts.len(), expected.len(), "{verdicts:?}");
    for ((name, verdict), (start, v)) in verdicts.iter().zip(expected) {
        assert!(name.starts_with(start), "{name} where {start} was expected");
        assert_eq!(verdict, v, "{name}");
    }
    // The d_min claims wait for the d_min 0.125 mm references, never recorded, and say so; the
    // laboratory ones say there is no citable value; the two of sec. 3.5 why they are not measured.
    for t in p["trends"].as_array().unwrap().iter().filter(|t| t["verdict"] == "not_judged") {
        let e = t["evidence"].as_str().unwrap();
        let why = if t["section"] == "3.2" {
            e.contains("d_min 0.125 mm: not recorded") && !e.contains("not run")
        } else if t["section"] == "3.5" {
            e.contains("is not measured")
        } else {
            e.contains("citable source")
        };
        assert!(why, "{t}");
    }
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
    // The one reference that is fine gives its paper (exit 0: on that prism alone, the
    // compression crack claim holds, and nothing else is judged).
    run(&["compression-2d-dmin1"], 0);
    assert!(d.path().join("out").join("paper.json").exists());
}

/// `paper --seeds 3` runs the case's own specimen and two more (seeds 2 and 3, as matrix settings
/// `seed=K`) in our engine: three rows of the one case, three different specimens, and the claims
/// say how many seeds they read.
#[test]
fn seeds_are_more_specimens_of_the_same_case() {
    let d = tempfile::tempdir().unwrap();
    let a = paper(d.path(), &["fixtures/cases/small/tension-2d.json", "--engines", "rust", "--seeds", "3"])
        .assert()
        .code(0);
    let p = json_of(&a.get_output().stdout);
    let rows = p["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3, "{rows:?}");
    let mut seeds: Vec<u64> = rows.iter().map(|r| r["seed"].as_u64().unwrap()).collect();
    seeds.sort_unstable();
    assert_eq!(seeds, [1, 2, 3]);
    assert!(rows.iter().all(|r| r["case"] == "tension-2d" && r["engine"] == "rust"), "{rows:?}");
    // Other specimens: other sphere sets, other peaks.
    let peaks: std::collections::BTreeSet<u64> =
        rows.iter().map(|r| r["peak_stress"].as_f64().unwrap().to_bits()).collect();
    assert_eq!(peaks.len(), 3, "{rows:?}");
    // The case's own seed is the recorded run's.
    let own = rows.iter().find(|r| r["seed"] == 1).unwrap();
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/reference/tension-2d/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(own["peak_stress"], s["peak_stress"]);
    // The case over its seeds: the peaks' mean and sample standard deviation.
    let o = &p["over_seeds"][0];
    assert_eq!((o["case"].as_str(), o["seeds"].as_array().map(Vec::len)), (Some("tension-2d"), Some(3)), "{o}");
    let peaks: Vec<f64> = rows.iter().map(|r| r["peak_stress"].as_f64().unwrap()).collect();
    let mean = peaks.iter().sum::<f64>() / 3.0;
    let sd = (peaks.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / 2.0).sqrt();
    let (m, spread) = (o["peak_stress"]["mean"].as_f64().unwrap(), o["peak_stress"]["spread"].as_f64().unwrap());
    assert!((m - mean).abs() <= 1e-9 * mean && (spread - sd).abs() <= 1e-9 * mean, "{o}");
    let md = std::fs::read_to_string(d.path().join("paper.md")).unwrap();
    assert!(
        md.contains("## Over the seeds")
            && md.contains(&format!("| tension-2d | rust | 3 | {:.3} +- {:.3} (3 seeds) |", mean / 1e6, sd / 1e6)),
        "{md}"
    );
    // A bad count is a usage error.
    paper(&d.path().join("x"), &["fixtures/cases/small/tension-2d.json", "--engines", "rust", "--seeds", "0"])
        .assert()
        .code(2);
}
