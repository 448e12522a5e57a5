//! Errors a user can cause, through the `dempar` binary: each exits with its code and a message
//! that names the problem.

use crate::common;
use common::*;
use predicates::prelude::*;

const CASE: &str = r#"{
  "materials": [{"name": "m", "young": 1e8, "poisson": 0.25, "friction_angle_deg": 30, "density": 2600,
                 "normal_cohesion": 1e6, "shear_cohesion": 1e6}],
  "spheres": [{"pos": [0, 0, 0], "radius": 0.01, "material": "m", "blocked": "xyzXYZ"},
              {"pos": [0.02, 0, 0], "radius": 0.01, "material": "m", "blocked": "xyzXYZ", "velocity": [0.01, 0, 0]}],
  "time_step": {"absolute": 1e-5},
  "steps": 200,
  "bonds": {"method": "detection_factor", "factor": 1.0}
}"#;

fn case_file(dir: &std::path::Path, text: &str) -> std::path::PathBuf {
    let p = dir.join("case.json");
    std::fs::write(&p, text).unwrap();
    p
}

fn validate(case: &std::path::Path, out: &std::path::Path) -> assert_cmd::Command {
    let mut c = dempar();
    c.arg("validate").arg(case).arg("--out").arg(out).arg("--yade").arg("live");
    c
}

#[test]
fn malformed_json_exits_2_with_line_and_column() {
    let d = tempfile::tempdir().unwrap();
    let p = case_file(d.path(), &CASE.replace(r#""steps": 200,"#, r#""steps": 200,,"#));
    validate(&p, &d.path().join("out"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("case.json").and(predicate::str::contains("line 7 column")));
}

#[test]
fn unknown_field_exits_2_and_names_it() {
    let d = tempfile::tempdir().unwrap();
    let p = case_file(d.path(), &CASE.replace(r#""steps": 200"#, r#""steps": 200, "dampng": 0.1"#));
    validate(&p, &d.path().join("out")).assert().code(2).stderr(predicate::str::contains("unknown field `dampng`"));
}

#[test]
fn negative_radius_exits_2_and_names_the_field() {
    let d = tempfile::tempdir().unwrap();
    let p = case_file(d.path(), &CASE.replacen(r#""radius": 0.01"#, r#""radius": -0.01"#, 1));
    validate(&p, &d.path().join("out"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("spheres[0].radius = -0.01: expected a positive finite number"));
}

#[test]
fn nan_radius_exits_2_and_names_the_field() {
    let d = tempfile::tempdir().unwrap();
    let p = case_file(d.path(), &CASE.replacen(r#""radius": 0.01"#, r#""radius": NaN"#, 1));
    validate(&p, &d.path().join("out")).assert().code(2).stderr(predicate::str::contains("spheres[0].radius"));
}

#[test]
fn missing_case_file_exits_2() {
    let d = tempfile::tempdir().unwrap();
    validate(&d.path().join("nope.json"), &d.path().join("out"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("nope.json: no such case file"));
}

#[test]
fn yade_not_on_path_exits_3_and_says_how_to_install() {
    let d = tempfile::tempdir().unwrap();
    let p = case_file(d.path(), CASE);
    let empty = tempfile::tempdir().unwrap();
    validate(&p, &d.path().join("out"))
        .env("PATH", empty.path())
        .env_remove("DEMPAR_YADE")
        .assert()
        .code(3)
        .stderr(predicate::str::contains("not on PATH").and(predicate::str::contains("apt-get install yade")));
}

#[test]
fn yade_script_error_exits_3_with_the_tail_of_its_stderr() {
    if !need_yade("yade_script_error_exits_3_with_the_tail_of_its_stderr") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let p = case_file(d.path(), CASE);
    let scripts =
        edited_template(d.path(), "O.dt = seconds(case['time_step'])", "raise RuntimeError('deliberate failure')");
    validate(&p, &d.path().join("out"))
        .arg("--yade-scripts")
        .arg(&scripts)
        .assert()
        .code(3)
        .stdout(predicate::str::contains("YADE failed (exit code 1)"))
        .stdout(predicate::str::contains("RuntimeError: deliberate failure"));
}

#[test]
fn yade_past_its_timeout_is_killed_and_exits_3() {
    if !need_yade("yade_past_its_timeout_is_killed_and_exits_3") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let p = case_file(d.path(), CASE);
    let scripts = edited_template(
        d.path(),
        "O.dt = seconds(case['time_step'])",
        "time.sleep(60)\nO.dt = seconds(case['time_step'])",
    );
    let t0 = std::time::Instant::now();
    validate(&p, &d.path().join("out"))
        .args(["--yade-scripts", scripts.to_str().unwrap(), "--yade-timeout", "3"])
        .assert()
        .code(3)
        .stdout(predicate::str::contains("YADE timed out after 3 s"));
    assert!(t0.elapsed().as_secs() < 30, "the timeout did not stop YADE");
}

#[test]
fn yade_killed_by_a_signal_exits_3_and_keeps_earlier_results() {
    if !need_yade("yade_killed_by_a_signal_exits_3_and_keeps_earlier_results") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let p = case_file(d.path(), CASE);
    let out = d.path().join("out");
    validate(&p, &out).assert().code(0);
    let kept = std::fs::read_to_string(out.join("case/yade/meta.json")).unwrap();
    let scripts =
        edited_template(d.path(), "    O.step()\n", "    O.step()\n    if k == 50: os.kill(os.getpid(), 9)\n");
    validate(&p, &out)
        .arg("--yade-scripts")
        .arg(&scripts)
        .assert()
        .code(3)
        .stdout(predicate::str::contains("killed by signal 9"));
    assert_eq!(std::fs::read_to_string(out.join("case/yade/meta.json")).unwrap(), kept, "earlier results were lost");
    assert!(out.join("case/yade.partial/yade.stderr").exists(), "the failed run is kept aside for inspection");
}

#[test]
fn a_real_divergence_fails_the_verdict_and_names_the_first_step() {
    if !need_yade("a_real_divergence_fails_the_verdict_and_names_the_first_step") {
        return;
    }
    // YADE is given a damping one ulp-scale away from the case's: the harness must see it.
    let d = tempfile::tempdir().unwrap();
    let text = CASE.replace(r#""blocked": "xyzXYZ", "velocity""#, r#""velocity""#);
    let p = case_file(d.path(), &text);
    let scripts = edited_template(d.path(), "damping=case['damping']", "damping=case['damping'] * (1 + 1e-15)");
    let out = d.path().join("out");
    validate(&p, &out).arg("--yade-scripts").arg(&scripts).arg("--json").assert().code(1);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("verdict.json")).unwrap()).unwrap();
    assert_eq!(v["pass"], false);
    let m = &v["cases"][0]["metrics"];
    // The first step whose bodies differ, not step 0 (which is where a dt, mass or inertia
    // mismatch shows): the traces are the same bodies at every recorded step before it.
    let n = m["first_divergent_step"].as_u64().unwrap_or_else(|| panic!("{m}"));
    assert!(n > 0, "{m}");
    assert!(m["first_divergence"].as_str().unwrap().starts_with(&format!("step {n}: body ")), "{m}");
    assert!(m["max_rel_position_diff"].as_f64().unwrap() > 0.0);
    let trace = |who: &str| dempar::results::trace::Trace::read(&out.join("case").join(who)).unwrap();
    let (rust, yade) = (trace("rust"), trace("yade"));
    for (r, y) in rust.steps.iter().zip(&yade.steps) {
        assert_eq!(r.step, y.step);
        assert_eq!(r.bodies == y.bodies, r.step < n, "step {} (first divergent {n})", r.step);
        if r.step >= n {
            break;
        }
    }
}

#[test]
fn bench_reports_both_engines_and_their_ratio() {
    let d = tempfile::tempdir().unwrap();
    let case = repo().join("fixtures/cases/specimen/standstill-2d.json");
    dempar()
        .arg("bench")
        .arg(&case)
        .args(["--steps", "100", "--threads", "0", "--out"])
        .arg(d.path())
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--threads 0"));
    if !need_yade("bench_reports_both_engines_and_their_ratio") {
        return;
    }
    let started = std::time::Instant::now();
    let a = dempar().arg("bench").arg(&case).args(["--steps", "200", "--json", "--out"]).arg(d.path()).assert().code(0);
    let elapsed = started.elapsed().as_secs_f64();
    let b: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    let f = |e: &str, k: &str| b[e][k].as_f64().unwrap();
    // The two engines' wall times are of runs inside this command, timed one after the other:
    // together at most the command's own time, measured here from outside (a time in another
    // unit, or one not measured at all, fails this).
    assert!(f("rust", "wall_s") + f("yade", "wall_s") <= elapsed, "{b} in a command of {elapsed} s");
    for e in ["rust", "yade"] {
        assert_eq!(b[e]["steps"], 200);
        assert_eq!(b[e]["bodies"], 241);
        // Nothing moves in this specimen: its 584 contacts (as YADE 2023.02a counts them at the end
        // of a 200-step run) stay.
        assert_eq!(b[e]["interactions"], 584, "{e}");
        // The rates are the steps over the measured wall time, not some other figure.
        assert_eq!(f(e, "steps_per_s"), 200.0 / f(e, "wall_s"), "{e}");
        assert!(f(e, "wall_s") > 0.0 && f(e, "cpu_s") > 0.0);
    }
    // YADE's figures are the times YADE's script took of its own O.run, by Python's clocks
    // (yade/bench-meta.json), not a clock around the process: start-up, scene building and the
    // bonding step are left out, as they are of ours, so the ratio compares stepping with stepping.
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("yade/bench-meta.json")).unwrap()).unwrap();
    assert_eq!(
        (&b["yade"]["wall_s"], &b["yade"]["cpu_s"], &meta["steps"]),
        (&meta["wall_s"], &meta["cpu_s"], &serde_json::json!(200))
    );
    // The same 200 steps in both, so the ratios are YADE's stepping time over ours, wall and CPU
    // (as quotients of rates, to within rounding).
    let near = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.abs();
    let (yw, yc) = (meta["wall_s"].as_f64().unwrap(), meta["cpu_s"].as_f64().unwrap());
    assert!(near(b["ratio_steps_per_s"].as_f64().unwrap(), yw / f("rust", "wall_s")), "{b}");
    assert!(near(b["ratio_cpu"].as_f64().unwrap(), yc / f("rust", "cpu_s")), "{b}");
    // One pair (no --repeat): no list of pairs, no spread.
    assert!(b.get("pairs").is_none() && b.get("ratio_spread").is_none(), "{b}");
    assert!(d.path().join("bench.json").is_file());
}

/// A scene that blew up is not a speed: the bench stops with exit 3, as `run` does, before
/// YADE is started (it once reported a ratio of 473.77 at p_wave_factor 20, exit 0).
#[test]
fn a_bench_of_a_scene_that_blows_up_exits_3_and_times_nothing() {
    let d = tempfile::tempdir().unwrap();
    let mut c: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/cases/small/compression-2d.json")).unwrap(),
    )
    .unwrap();
    c["time_step"] = serde_json::json!({"p_wave_factor": 20.0});
    let case = d.path().join("dt20.json");
    std::fs::write(&case, c.to_string()).unwrap();
    let out = d.path().join("b");
    dempar()
        .arg("bench")
        .arg(&case)
        .args(["--steps", "300", "--out"])
        .arg(&out)
        .assert()
        .code(3)
        .stderr(predicate::str::contains("unstable at step").and(predicate::str::contains("nothing was timed")));
    assert!(!out.join("bench.json").exists() && !out.join("yade").exists());
}

#[test]
fn a_repeated_bench_reports_the_pair_of_median_ratio_with_every_pair() {
    let d = tempfile::tempdir().unwrap();
    let case = repo().join("fixtures/cases/specimen/standstill-2d.json");
    for bad in ["2", "0", "101"] {
        dempar()
            .arg("bench")
            .arg(&case)
            .args(["--steps", "100", "--repeat", bad, "--out"])
            .arg(d.path())
            .assert()
            .code(2)
            .stderr(predicate::str::contains(format!("--repeat {bad}: expected an odd count")));
    }
    if !need_yade("a_repeated_bench_reports_the_pair_of_median_ratio_with_every_pair") {
        return;
    }
    let started = std::time::Instant::now();
    let a = dempar()
        .arg("bench")
        .arg(&case)
        .args(["--steps", "100", "--repeat", "3", "--json", "--out"])
        .arg(d.path())
        .assert()
        .code(0);
    let elapsed = started.elapsed().as_secs_f64();
    let b: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    let pairs = b["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 3);
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    // Six timed runs, one after another inside this command: their times (the steps over each
    // rate) add up to at most the command's own, measured here from outside.
    let timed: f64 = pairs.iter().map(|p| 100.0 / f(p, "rust_steps_per_s") + 100.0 / f(p, "yade_steps_per_s")).sum();
    assert!(timed <= elapsed, "{timed} s timed in a command of {elapsed} s: {b}");
    let mut ratios: Vec<f64> = pairs.iter().map(|p| f(p, "ratio_steps_per_s")).collect();
    for (i, p) in pairs.iter().enumerate() {
        // Each pair's YADE figures are what its own YADE run timed of its stepping
        // (yade-<i>/bench-meta.json), and the ratio is that time over ours for the same steps.
        let meta: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.path().join(format!("yade-{}/bench-meta.json", i + 1))).unwrap(),
        )
        .unwrap();
        let yw = meta["wall_s"].as_f64().unwrap();
        assert_eq!(f(p, "yade_steps_per_s"), 100.0 / yw, "{p}");
        assert_eq!(p["yade_cpu_s"], meta["cpu_s"], "{p}");
        let ours = 100.0 / f(p, "rust_steps_per_s");
        assert!((f(p, "ratio_steps_per_s") - yw / ours).abs() <= 1e-12 * yw / ours, "{p}");
        assert!(f(p, "rust_cpu_s") > 0.0 && f(p, "yade_cpu_s") > 0.0, "{p}");
    }
    ratios.sort_by(f64::total_cmp);
    // The reported runs are the median pair's, whole: its ratio, and each engine's figures.
    assert_eq!(f(&b, "ratio_steps_per_s"), ratios[1]);
    let median = pairs.iter().find(|p| f(p, "ratio_steps_per_s") == ratios[1]).unwrap();
    assert_eq!(f(&b["rust"], "steps_per_s"), f(median, "rust_steps_per_s"));
    assert_eq!(f(&b["yade"], "steps_per_s"), f(median, "yade_steps_per_s"));
    assert_eq!(f(&b, "ratio_cpu"), f(median, "ratio_cpu"));
    assert_eq!((f(&b["ratio_spread"], "min"), f(&b["ratio_spread"], "max")), (ratios[0], ratios[2]));
    for i in 1..=3 {
        assert!(d.path().join(format!("yade-{i}/bench-meta.json")).is_file(), "pair {i}'s YADE files");
    }
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("bench.json")).unwrap()).unwrap();
    assert_eq!(written, b);
}

#[test]
fn bench_savings_turn_each_stage_off_alone_and_keep_the_bits() {
    if !need_yade("bench_savings_turn_each_stage_off_alone_and_keep_the_bits") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // A loading run (one layer, no moment law), so that spheres move and the planar kernel and
    // the orientation skip apply.
    let case = repo().join("fixtures/cases/small/compression-2d.json");
    let a = dempar()
        .arg("bench")
        .arg(&case)
        .args(["--steps", "400", "--savings", "--json", "--out"])
        .arg(d.path())
        .assert()
        .code(0);
    let b: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    let s = b["savings"].as_array().unwrap();
    let stages: Vec<&str> = s.iter().map(|x| x["stage"].as_str().unwrap()).collect();
    assert_eq!(
        stages,
        [
            "planar kernel (one-layer scene)",
            "no orientation integration (no moment law)",
            "collider skip (Verlet distance)"
        ]
    );
    for x in s {
        // Each run without one saving ends in the very state of the run with all of them (the
        // collider's too here, where no new contact comes within reach in 400 steps).
        assert_eq!(x["same_result"], true, "{x}");
        assert_eq!(x["steps_per_s_with"], b["rust"]["steps_per_s"]);
        let (with, without) = (x["steps_per_s_with"].as_f64().unwrap(), x["steps_per_s_without"].as_f64().unwrap());
        assert_eq!(x["speedup"].as_f64().unwrap(), with / without, "{x}");
    }
    // The collider skip is real: with it the collider ran in few of the steps (none here: no
    // sphere moves by the Verlet distance in 400 steps), without it in every one.
    let runs = b["rust"]["collider_runs"].as_u64().unwrap();
    assert!(runs < 100, "{runs} collider runs in 400 steps");
    assert_eq!(s[2]["collider_runs_without"], 400);
    assert_eq!(s[0]["collider_runs_without"], runs);
}

#[test]
fn bench_on_two_threads_runs_both_engines_on_two_threads() {
    if !need_yade("bench_on_two_threads_runs_both_engines_on_two_threads") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // The bench's 2D specimen (4216 spheres): on a 241-sphere one, a step's parts take
    // microseconds, and the calling thread had done both before the other woke (threads_seen 1).
    let case = repo().join("fixtures/cases/bench/compression-2d-p95.json");
    let a = dempar()
        .arg("bench")
        .arg(&case)
        .args(["--steps", "300", "--threads", "2", "--json", "--out"])
        .arg(d.path())
        .assert()
        .code(0);
    let b: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    assert_eq!(b["rust"]["threads"], 2);
    // Both of ours computed (what was asked for is only an echo of the flag).
    assert_eq!(b["rust"]["threads_seen"], 2, "{}", b["rust"]);
    assert_eq!(b["yade"]["threads"], 2);
    assert_eq!(b["rust"]["interactions"], b["yade"]["interactions"]);
}

#[test]
fn an_unstable_time_step_stops_with_exit_3_and_keeps_the_partial_results() {
    let d = tempfile::tempdir().unwrap();
    let mut c: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/cases/small/compression-2d.json")).unwrap(),
    )
    .unwrap();
    // Three times PWaveTimeStep: before its time step was checked against the contacts', this
    // stopped "post_peak" after 20 steps at 0.17 MPa (the true peak is 10.5 MPa), exit 0.
    c["time_step"] = serde_json::json!({"p_wave_factor": 3.0});
    let p = d.path().join("too-large-dt.json");
    std::fs::write(&p, c.to_string()).unwrap();
    let out = d.path().join("run");
    dempar()
        .args(["run", p.to_str().unwrap(), "--engine", "rust", "--quiet", "--out", out.to_str().unwrap()])
        .assert()
        .code(3)
        .stderr(
            predicate::str::contains("unstable at step 1:")
                .and(predicate::str::contains("stability limit with its contacts")),
        );
    assert!(!out.exists(), "no results directory is presented as complete");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("run.partial/meta.json")).unwrap()).unwrap();
    assert_eq!(meta["complete"], false);
    assert!(meta["stop_reason"].as_str().unwrap().starts_with("unstable"));
    assert!(std::fs::read_to_string(d.path().join("run.partial/curve.csv")).unwrap().lines().count() >= 2);
}

/// Option values that mean nothing are refused (exit 2) naming the option, before any work:
/// once `--max-output nan` was "no limit", `--jobs 0` silently 1, and `--time-limit 0`,
/// `--time-limit 99999999999` and `--max-parallel 0` went to sbatch as no limit.
#[test]
fn meaningless_option_values_are_refused_naming_the_option() {
    for (args, what) in [
        ("run x.json --engine rust --out o --max-output nan", "--max-output"),
        ("validate x.json --out o --max-output nan", "--max-output"),
        ("validate x.json --out o --jobs 0", "--jobs"),
        ("matrix x.json --out o --jobs 0", "--jobs"),
        ("paper --out o --jobs 0", "--jobs"),
        ("sweep x.json --param damping=0.1,0.2 --out o --jobs 0", "--jobs"),
        ("matrix x.json --out o --time-limit 0", "--time-limit"),
        ("matrix x.json --out o --time-limit 99999999999", "--time-limit"),
        ("matrix x.json --out o --max-parallel 0", "--max-parallel"),
    ] {
        dempar()
            .args(args.split(' '))
            .assert()
            .code(2)
            .stderr(predicate::str::contains(format!("for '{what} <")).and(predicate::str::contains("expected")));
    }
}

/// References are recorded from YADE's own runs: asked of a validation against recorded ones,
/// it is the user's mistake, before anything runs.
#[test]
fn recording_references_without_live_yade_is_refused() {
    let d = tempfile::tempdir().unwrap();
    dempar()
        .current_dir(repo())
        .args(["validate", "fixtures/cases/unit/b-bonded-tension-break.json", "--yade", "recorded", "--out"])
        .arg(d.path().join("o"))
        .arg("--record-references")
        .arg(d.path().join("refs"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--record-references needs live YADE"));
    assert!(!d.path().join("refs").exists() && !d.path().join("o").exists());
}

/// A run stopped by its strain limit before the loading branch has two records to fit gives no
/// modulus: summary.json says null and why, not 0.0.
#[test]
fn a_modulus_that_cannot_be_fitted_is_null_with_the_reason() {
    let d = tempfile::tempdir().unwrap();
    let mut c: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/cases/small/compression-2d.json")).unwrap(),
    )
    .unwrap();
    c["loading"]["max_strain"] = serde_json::json!(1e-7);
    let p = d.path().join("short.json");
    std::fs::write(&p, c.to_string()).unwrap();
    let out = d.path().join("o");
    dempar().args(["run", p.to_str().unwrap(), "--engine", "rust", "--quiet", "--out"]).arg(&out).assert().code(0);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["stop_reason"], "max_strain", "{s}");
    assert_eq!(s["modulus"], serde_json::Value::Null, "{s}");
    assert!(s["modulus_missing"].as_str().unwrap().contains("a slope needs two"), "{s}");
}

/// A standard output that cannot be written is one line on stderr and exit 3, not a panic:
/// `> /dev/full`, and a pipe whose reader has gone (`| head -c1` once the pipe is closed).
#[test]
fn an_unwritable_stdout_is_one_line_and_exit_3_not_a_panic() {
    let run = |out: std::process::Stdio| {
        let o =
            std::process::Command::new(env!("CARGO_BIN_EXE_dempar")).arg("case-fields").stdout(out).output().unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).to_string())
    };
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let (code, err) = run(full.into());
    assert_eq!(code, Some(3), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("cannot write to standard output") && !err.contains("panicked"), "{err}");
    // The reader closed before the first write: the pipe is broken however large the buffer.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let (code, err) = run(writer.into());
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("Broken pipe") && !err.contains("panicked"), "{err}");
}

/// docs/case-fields.md is `dempar case-fields`: the field table is generated from the schema,
/// so it cannot drift from what a case file may hold. (After a schema change:
/// `make case-fields`.)
#[test]
fn the_case_field_table_is_current() {
    let out = dempar().current_dir(repo()).arg("case-fields").output().unwrap();
    assert!(out.status.success());
    let table = String::from_utf8(out.stdout).unwrap();
    let committed = std::fs::read_to_string(repo().join("docs/case-fields.md")).unwrap();
    assert!(table == committed, "docs/case-fields.md is stale: run `make case-fields`");
    // The README points at it rather than holding a copy that could go stale.
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    assert!(readme.contains("(docs/case-fields.md)"), "README.md links docs/case-fields.md");
    assert!(!readme.contains("| `materials` |"), "README.md holds no copy of the field table");
    // Every top-level field of a case file is in it, with its default or `required`.
    for f in ["`materials` | [CohFrictMaterial] | required", "`damping` | number | `0.2` | NewtonIntegrator.damping."] {
        assert!(table.contains(f), "{f}");
    }
    assert!(table.contains("`normal_cohesion` | number | `-1.0` | Pa (YADE: `normalCohesion`, T)"));
}

/// `bench-series`: each case's bench in turn, both engines, the table and the plot of the cost
/// per contact-step against the spheres; the rows are the benches' own figures.
#[test]
fn bench_series_tabulates_each_cases_bench() {
    let d = tempfile::tempdir().unwrap();
    dempar()
        .current_dir(repo())
        .args(["bench-series", "fixtures/cases/specimen/standstill-2d.json", "--steps", "0", "--out"])
        .arg(d.path().join("z"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--steps 0"));
    if !need_yade("bench_series_tabulates_each_cases_bench") {
        return;
    }
    let out = d.path().join("s");
    let a = dempar()
        .current_dir(repo())
        .args([
            "bench-series",
            "fixtures/cases/specimen/standstill-2d.json",
            "fixtures/cases/specimen/standstill-3d.json",
        ])
        .args(["--steps", "50", "--json", "--out"])
        .arg(&out)
        .assert()
        .code(0);
    let s: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    let rows = s["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{s}");
    for (r, name) in rows.iter().zip(["standstill-2d", "standstill-3d"]) {
        assert_eq!(r["case"], name);
        let b: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(name).join("bench.json")).unwrap()).unwrap();
        assert_eq!(r["spheres"], b["rust"]["bodies"]);
        assert_eq!(r["rust_ns_per_interaction_step"], b["rust"]["ns_per_interaction_step"]);
        assert_eq!(r["yade_ns_per_interaction_step"], b["yade"]["ns_per_interaction_step"]);
        assert_eq!(r["steps"], 50);
    }
    assert_eq!(rows[0]["rust_cost_over_first"], 1.0);
    assert!(rows[1]["spheres"].as_u64() > rows[0]["spheres"].as_u64(), "{s}");
    let svg = std::fs::read_to_string(out.join("series.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("YADE -j1"));
    assert_eq!(std::fs::read_to_string(out.join("series.csv")).unwrap().lines().count(), 3);
}

/// `bench --end-to-end`: a loading case whole in both engines (the same test, bit for bit:
/// the same curve and steps), each with its wall time, CPU time and peak memory; a parity case
/// has no stop to run to (exit 2). The case is the small compression with density scaling:
/// past its peak in 10,020 steps (YADE's 9 s, where tension-2d's 39,540 took a minute).
#[test]
fn bench_end_to_end_runs_a_loading_case_whole_in_both_engines() {
    if !need_yade("bench_end_to_end_runs_a_loading_case_whole_in_both_engines") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let a = dempar()
        .current_dir(repo())
        .args(["bench", "fixtures/cases/small/compression-2d-density-scaling.json", "--end-to-end", "--json", "--out"])
        .arg(d.path())
        .assert()
        .code(0);
    let e: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    assert_eq!(e["same_curve"], true, "{e}");
    assert_eq!(e["rust"]["steps"], e["yade"]["steps"]);
    assert_eq!(e["rust"]["peak_stress"], e["yade"]["peak_stress"]);
    for engine in ["rust", "yade"] {
        assert_eq!(e[engine]["stop_reason"], "post_peak", "{e}");
        // A process that ran has used memory and time; YADE's RSS is its own (a child's).
        for k in ["wall_s", "cpu_s", "max_rss_mb"] {
            assert!(e[engine][k].as_f64().unwrap() > 0.0, "{engine} {k}: {e}");
        }
    }
    assert!(d.path().join("bench.json").is_file() && d.path().join("yade/curve.csv").is_file());
    dempar()
        .current_dir(repo())
        .args(["bench", "fixtures/cases/unit/a-bonded-compression.json", "--end-to-end", "--out"])
        .arg(d.path().join("p"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--end-to-end times a loading test"));
}

/// `--threads 0` is an input error (exit 2, with what was expected) in every command that
/// takes it, not silently one thread.
#[test]
fn zero_threads_is_an_input_error_everywhere() {
    let d = tempfile::tempdir().unwrap();
    let case = "fixtures/cases/unit/a-bonded-compression.json";
    let small = "fixtures/cases/small/compression-2d.json";
    let out = d.path().join("x");
    let out = out.to_str().unwrap();
    for args in [
        vec!["validate", case, "--threads", "0", "--out", out],
        vec!["matrix", case, "--threads", "0", "--out", out],
        vec!["paper", small, "--threads", "0", "--out", out],
        vec!["sweep", small, "--param", "damping=0.2", "--threads", "0", "--out", out],
        vec!["run", case, "--engine", "rust", "--threads", "0", "--out", out],
    ] {
        dempar()
            .current_dir(repo())
            .args(&args)
            .assert()
            .code(2)
            .stderr(predicate::str::contains("at least one thread").or(predicate::str::contains("at least 1")));
    }
    assert!(!d.path().join("x").exists(), "nothing written");
}

/// `--as-yade-resumed-at` takes only what a YADE run can resume at, and `--save-state-at` only
/// where a window can start: our engine, a loading test, a record point within the run;
/// anything else is exit 2 naming the flag, the step and the rule.
#[test]
fn as_yade_resumed_at_and_save_state_at_take_only_a_record_point_of_a_loading_run_of_ours() {
    let d = tempfile::tempdir().unwrap();
    let small = "fixtures/cases/small/compression-2d.json";
    let out = d.path().join("x");
    let out = out.to_str().unwrap();
    let interval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo().join(small)).unwrap()).unwrap();
    let interval = interval["loading"]["record_interval"].as_u64().unwrap();
    let off = (interval + 1).to_string();
    for (args, says) in [
        (vec!["run", small, "--engine", "yade"], "(--engine rust)"),
        (vec!["run", "fixtures/cases/closed-form/head-on-impact.json", "--engine", "rust"], "has no loading test"),
        (vec!["run", small, "--engine", "rust", "--as-yade-resumed-at", &off], "not a record point of compression-2d"),
        (vec!["run", small, "--engine", "rust", "--save-state-at", &off], "--save-state-at 21: not a record point"),
        (vec!["run", small, "--engine", "yade", "--save-state-at", "20"], "(--engine rust)"),
        (vec!["run", small, "--engine", "rust", "--as-yade-resumed-at", "0"], "between 1 and its"),
        (vec!["run", small, "--engine", "rust", "--as-yade-resumed-at", "soon"], "invalid value 'soon'"),
    ] {
        let mut a = args.clone();
        if !a.contains(&"--as-yade-resumed-at") && !a.contains(&"--save-state-at") {
            a.extend(["--as-yade-resumed-at", "8"]);
        }
        a.extend(["--out", out]);
        dempar().current_dir(repo()).args(&a).assert().code(2).stderr(predicate::str::contains(says));
    }
    assert!(!d.path().join("x").exists(), "nothing written");
}

/// `dempar run` says what it did: steps and steps/s, and for a closed-form case each figure with
/// its verdict (also kept in summary.json), for a loading case how it stopped and its peak.
#[test]
fn run_prints_a_summary_of_a_trace_run() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("impact");
    let o = dempar()
        .current_dir(repo())
        .args(["run", "fixtures/cases/closed-form/head-on-impact.json", "--engine", "rust", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("rust engine, 1000 steps in") && text.contains("steps/s)"), "{text}");
    assert!(text.contains("closed form head_on_impact: contact_time = ") && text.contains(": ok"), "{text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["closed_form"]["check"], "head_on_impact");
    assert_eq!(s["closed_form"]["pass"], true);
    // A loading run: steps, steps/s, how it stopped, the peak.
    let o = dempar()
        .current_dir(repo())
        .args(["run", "fixtures/cases/small/tension-2d.json", "--engine", "rust", "--quiet", "--out"])
        .arg(d.path().join("tension"))
        .output()
        .unwrap();
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("steps/s, post_peak), peak ") && text.contains("bonds broken"), "{text}");
}
