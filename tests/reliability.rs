//! What a careless user or a busy cluster node does to a run, and what dempar must do then: no
//! silent NaN, output directories that never mix or lose results, YADE's problems told from the
//! user's, no panic on bad input. (Signals are in faults.rs.)

use crate::common;
use common::*;
use predicates::prelude::*;
use std::path::{Path, PathBuf};

const PAIR: &str = r#"{
  "materials": [{"name": "m", "young": 1e8, "poisson": 0.25, "friction_angle_deg": 30, "density": 2600,
                 "normal_cohesion": 1e6, "shear_cohesion": 1e6}],
  "spheres": [{"pos": [0, 0, 0], "radius": 0.01, "material": "m", "blocked": "xyzXYZ"},
              {"pos": [0.0199, 0, 0], "radius": 0.01, "material": "m", "velocity": [0.01, 0, 0]}],
  "time_step": {"p_wave_factor": 0.5},
  "steps": 200,
  "bonds": {"method": "explicit", "pairs": [[0, 1]]}
}"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(case: &Path, engine: &str, out: &Path) -> assert_cmd::Command {
    let mut c = dempar();
    c.args(["run", case.to_str().unwrap(), "--engine", engine, "--quiet", "--out", out.to_str().unwrap()]);
    c
}

/// A stand-in for YADE: a shell script that answers `--version` with `version` and runs
/// `body` for a script.
fn fake_yade(dir: &Path, version: &str, body: &str) -> PathBuf {
    let p = dir.join("yade");
    std::fs::write(&p, format!("#!/bin/sh\nif [ \"$1\" = --version ]; then {version}; exit 0; fi\n{body}\n")).unwrap();
    let mut perm = std::fs::metadata(&p).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(&p, perm).unwrap();
    p
}

/// The pair bonded so strongly that nothing breaks, at eight times the critical step: the
/// leapfrog scheme diverges, and the overlap grows past the radius in a few steps.
fn unstable_pair() -> String {
    PAIR.replace(r#""p_wave_factor": 0.5"#, r#""p_wave_factor": 8"#).replace("1e6", "1e20")
}

const VERSION_OK: &str = "echo 'Yade version: 2023.02a'";

#[test]
fn a_parity_run_that_blows_up_exits_3_naming_where_and_keeps_its_trace() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "fast.json", &unstable_pair());
    let out = d.path().join("o");
    run(&case, "rust", &out)
        .assert()
        .code(3)
        .stderr(predicate::str::contains("unstable at step").and(predicate::str::contains("body 1")));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("o.partial/meta.json")).unwrap()).unwrap();
    assert_eq!(meta["complete"], false);
    assert!(meta["detail"].as_str().unwrap().starts_with("unstable at step"), "{meta}");
    assert!(!out.exists());
}

/// A spin of 1e200 rad/s is finite, but the orientation it turns is NaN after one step: that is
/// a blow-up too (exit 3), not a trace of NaN quaternions with exit 0.
#[test]
fn a_spin_that_turns_the_orientation_to_nan_is_a_blow_up() {
    let d = tempfile::tempdir().unwrap();
    let case = write(
        d.path(),
        "spin.json",
        &PAIR.replace(r#""velocity": [0.01, 0, 0]"#, r#""velocity": [0.01, 0, 0], "angular_velocity": [0, 0, 1e200]"#),
    );
    run(&case, "rust", &d.path().join("o"))
        .assert()
        .code(3)
        .stderr(predicate::str::contains("body 1: orientation is not finite"));
}

#[test]
fn a_parity_blow_up_in_both_engines_is_one_verdict_not_nan_against_nan() {
    if !need_yade("a_parity_blow_up_in_both_engines_is_one_verdict_not_nan_against_nan") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "fast.json", &unstable_pair());
    let a = dempar()
        .args(["validate", case.to_str().unwrap(), "--yade", "live", "--json", "--out"])
        .arg(d.path().join("v"))
        .assert()
        .code(1);
    let v: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    let f = v["cases"][0]["failures"][0].as_str().unwrap();
    assert!(f.starts_with("unstable in both engines at step "), "{f}");
    assert!(v["cases"][0]["error"].is_null(), "{v}");
}

#[test]
fn coincident_spheres_are_refused_at_input_with_both_ids() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "same.json", &PAIR.replace("[0.0199, 0, 0]", "[0, 0, 0]"));
    run(&case, "rust", &d.path().join("o")).assert().code(2).stderr(
        predicate::str::contains("spheres[1].pos")
            .and(predicate::str::contains("spheres 0 and 1 are at the same place")),
    );
    // A duplicated line in a sphere file is the same mistake.
    write(d.path(), "s.txt", "0.01 0.01 0 0.001\n0.02 0.01 0 0.001\n0.02 0.01 0 0.001\n");
    let imported = r#"{"materials": [{"name": "m", "young": 1e8, "poisson": 0.25, "friction_angle_deg": 30, "density": 2600}],
      "specimen": {"yade_text": "s.txt", "phase_materials": {"aggregate": "m", "matrix": "m"}},
      "time_step": {"absolute": 1e-6}, "steps": 10}"#;
    let case = write(d.path(), "imported.json", imported);
    run(&case, "rust", &d.path().join("o2"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("spheres 1 and 2 are at the same place"));
}

#[test]
fn yade_that_writes_nothing_or_garbage_is_an_engine_failure_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "pair.json", PAIR);
    // Exits 0 having written nothing.
    let silent = fake_yade(d.path(), VERSION_OK, "exit 0");
    run(&case, "yade", &d.path().join("a"))
        .env("DEMPAR_YADE", &silent)
        .assert()
        .code(3)
        .stderr(predicate::str::contains("wrote no").and(predicate::str::contains("meta.json")));
    assert!(!d.path().join("a").exists(), "not a complete result");
    // Writes a trace with a NaN in it.
    let nan = d.path().join("nan");
    std::fs::create_dir(&nan).unwrap();
    let garbled = fake_yade(
        &nan,
        VERSION_OK,
        "printf 'step,id,x,y,z,vx,vy,vz,wx,wy,wz,qw,qx,qy,qz,fx,fy,fz,tx,ty,tz\\n0,0,nan,0,0,0,0,0,0,0,0,1,0,0,0,0,0,0,0,0,0\\n' > bodies.csv\n\
         printf 'step,id1,id2,un,nx,ny,nz,cpx,cpy,cpz,fnx,fny,fnz,fsx,fsy,fsz,cohesive,unp,mtx,mty,mtz,mbx,mby,mbz\\n' > interactions.csv\n\
         echo '{\"engine\":\"yade\",\"engine_version\":\"2023.02a\",\"threads\":1,\"dt\":1e-5,\"mass\":[1],\"inertia\":[1],\"steps\":1,\"wall_s\":0,\"complete\":true}' > meta.json",
    );
    run(&case, "yade", &d.path().join("b"))
        .env("DEMPAR_YADE", &garbled)
        .assert()
        .code(3)
        .stderr(predicate::str::contains("bodies.csv: line 2").and(predicate::str::contains("not a finite number")));
}

#[test]
fn an_out_that_is_a_file_or_cannot_be_replaced_is_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "pair.json", PAIR);
    let f = write(d.path(), "results", "my notes");
    run(&case, "rust", &f).assert().code(2).stderr(predicate::str::contains("is a file, not a results directory"));
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "my notes", "the file is left as it was");
    assert!(!d.path().join("results.old").exists() && !d.path().join("results.partial").exists());
    dempar()
        .current_dir(d.path())
        .args(["run", "pair.json", "--engine", "rust", "--out", "."])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot be replaced as a whole"));
}

#[test]
fn a_users_dir_old_is_never_touched() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "pair.json", PAIR);
    let out = d.path().join("o");
    run(&case, "rust", &out).assert().code(0);
    let mine = d.path().join("o.old");
    std::fs::create_dir(&mine).unwrap();
    write(&mine, "keep.txt", "mine");
    // The second run replaces o, through a name of its own.
    run(&case, "rust", &out).assert().code(0);
    assert_eq!(std::fs::read_to_string(mine.join("keep.txt")).unwrap(), "mine");
    assert!(out.join("meta.json").is_file());
}

/// `--out` is replaced as a whole, so a directory holding a user's files is refused (exit 2),
/// and nothing in it is touched: the user's notes, or the case file the run was given. A
/// result of dempar's is replaced as before; a user's `o.carried` beside it is not dempar's.
#[test]
fn an_out_holding_a_users_files_is_refused_and_left_as_it_is() {
    let d = tempfile::tempdir().unwrap();
    let mine = d.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    write(&mine, "thesis.txt", "chapter 1");
    let case = write(d.path(), "pair.json", PAIR);
    run(&case, "rust", &mine)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("mine").and(predicate::str::contains("thesis.txt")));
    assert_eq!(std::fs::read_to_string(mine.join("thesis.txt")).unwrap(), "chapter 1");
    assert_eq!(std::fs::read_dir(&mine).unwrap().count(), 1);
    // A sweep, which keeps its packings in its output, refuses before it packs (no cache named,
    // as a user runs it): it leaves no specimen-cache among the user's files.
    dempar()
        .current_dir(repo())
        .env_remove("DEMPAR_SPECIMEN_CACHE")
        .args(["sweep", "fixtures/cases/small/compression-2d.json", "--param", "damping=0.1,0.2", "--out"])
        .arg(&mine)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("thesis.txt"));
    assert_eq!(std::fs::read_dir(&mine).unwrap().count(), 1, "only the user's file");
    // A user's folder that happens to be named as dempar's specimen cache is the user's too.
    let theirs = d.path().join("theirs");
    std::fs::create_dir_all(theirs.join("specimen-cache")).unwrap();
    write(&theirs.join("specimen-cache"), "photo.jpg", "not a packing");
    run(&case, "rust", &theirs).assert().code(2).stderr(predicate::str::contains("specimen-cache"));
    assert_eq!(std::fs::read_to_string(theirs.join("specimen-cache/photo.jpg")).unwrap(), "not a packing");

    let cases = d.path().join("cases");
    std::fs::create_dir(&cases).unwrap();
    let in_cases = write(&cases, "a.json", PAIR);
    run(&in_cases, "rust", &cases).assert().code(2).stderr(predicate::str::contains("a.json"));
    assert_eq!(std::fs::read_to_string(&in_cases).unwrap(), PAIR, "the case file it was given is kept");

    let out = d.path().join("o");
    let carried = d.path().join("o.carried");
    std::fs::create_dir(&carried).unwrap();
    write(&carried, "keep.txt", "mine");
    run(&case, "rust", &out).assert().code(0);
    run(&case, "rust", &out).assert().code(0);
    assert_eq!(std::fs::read_to_string(carried.join("keep.txt")).unwrap(), "mine");
    // An empty directory is taken.
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    run(&case, "rust", &empty).assert().code(0);
    assert!(empty.join("meta.json").is_file());
}

/// A case's name is a directory under --out: "." or ".." would put its results beside --out,
/// over a user's directories. It is refused as input (exit 2), naming the field.
#[test]
fn a_case_named_dot_dot_is_refused_before_it_can_escape_out() {
    let d = tempfile::tempdir().unwrap();
    let outer = d.path().join("outer");
    std::fs::create_dir_all(outer.join("rust")).unwrap();
    write(&outer.join("rust"), "mine.txt", "mine");
    for name in ["..", "."] {
        let case = write(d.path(), "dots.json", &PAIR.replacen('{', &format!("{{\n  \"name\": \"{name}\","), 1));
        dempar()
            .args(["validate", case.to_str().unwrap(), "--yade", "recorded", "--out"])
            .arg(outer.join("v"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("name").and(predicate::str::contains(format!("{name:?}"))));
    }
    assert_eq!(std::fs::read_to_string(outer.join("rust").join("mine.txt")).unwrap(), "mine");
    assert!(!outer.join("yade").exists());
}

/// A recorded reference is read with the checks of live output: a garbled row or a NaN in its
/// curve stops `paper --yade recorded` (exit 3) naming the file and line, instead of passing or
/// being reported as the engines disagreeing.
#[test]
fn a_corrupted_recorded_reference_is_refused_naming_file_and_line() {
    let d = tempfile::tempdir().unwrap();
    let refs = d.path().join("refs");
    let case_dir = refs.join("compression-2d-dmin1");
    std::fs::create_dir_all(&case_dir).unwrap();
    let from = repo().join("fixtures/reference/paper/compression-2d-dmin1");
    for e in std::fs::read_dir(&from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), case_dir.join(e.file_name())).unwrap();
    }
    let curve = std::fs::read_to_string(from.join("curve.csv")).unwrap();
    let lines: Vec<&str> = curve.lines().collect();
    let with_nan: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if i == 5 {
                l.splitn(5, ',').enumerate().map(|(k, f)| if k == 3 { "nan" } else { f }).collect::<Vec<_>>().join(",")
            } else {
                l.to_string()
            }
        })
        .collect();
    for (text, what) in [
        (format!("{curve}1,2,banana\n"), format!("line {}: 3 columns, expected 12", lines.len() + 1)),
        (with_nan.join("\n") + "\n", "line 6: column 4 = \"nan\": expected a finite number".to_string()),
    ] {
        std::fs::write(case_dir.join("curve.csv"), text).unwrap();
        dempar()
            .current_dir(repo())
            .env("DEMPAR_YADE", "/nonexistent/yade")
            .args([
                "paper",
                "fixtures/cases/paper",
                "--engines",
                "yade",
                "--yade",
                "recorded",
                "--only",
                "compression-2d-dmin1",
            ])
            .arg("--references")
            .arg(&refs)
            .arg("--out")
            .arg(d.path().join("p"))
            .assert()
            .code(3)
            .stderr(predicate::str::contains("compression-2d-dmin1/curve.csv").and(predicate::str::contains(what)));
    }
}

#[test]
fn a_second_run_into_the_same_out_waits_for_nobody_and_says_who_holds_it() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "pair.json", PAIR);
    let out = d.path().join("o");
    // A lock held by a live process (this test's own): the run is refused, naming it.
    write(d.path(), "o.lock", &std::process::id().to_string());
    run(&case, "rust", &out).assert().code(2).stderr(
        predicate::str::contains(format!("process {}", std::process::id())).and(predicate::str::contains("o.lock")),
    );
    assert!(!out.exists());
    // A lock left by a process that is gone is taken over.
    write(d.path(), "o.lock", "999999999");
    run(&case, "rust", &out).assert().code(0);
    assert!(!d.path().join("o.lock").exists(), "the lock goes with the run");
}

#[test]
fn a_run_that_would_write_too_much_is_refused_with_the_estimate() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "long.json", &PAIR.replace(r#""steps": 200"#, r#""steps": 1000000000000"#));
    run(&case, "rust", &d.path().join("o"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("would write about").and(predicate::str::contains("--max-output")));
}

#[test]
fn a_duplicated_bond_pair_is_the_users_mistake() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "dup.json", &PAIR.replace("[[0, 1]]", "[[0, 1], [1, 0]]"));
    run(&case, "rust", &d.path().join("o")).assert().code(2).stderr(
        predicate::str::contains("bonds.pairs[1] = [1, 0]").and(predicate::str::contains("it is bonds.pairs[0]")),
    );
}

#[test]
fn yade_problems_are_yades_and_user_errors_the_users() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "pair.json", PAIR);
    // `yade --version` that hangs: timed out, exit 3, in bounded time.
    let hangs = fake_yade(d.path(), "sleep 600", "exit 0");
    let t0 = std::time::Instant::now();
    dempar()
        .args(["validate", case.to_str().unwrap(), "--yade", "live", "--yade-timeout", "3", "--out"])
        .arg(d.path().join("a"))
        .env("DEMPAR_YADE", &hangs)
        .assert()
        .code(3)
        .stderr(predicate::str::contains("--version did not answer"));
    assert!(t0.elapsed().as_secs() < 60, "{:?}", t0.elapsed());
    // A missing template directory is the user's.
    run(&case, "yade", &d.path().join("b"))
        .args(["--yade-scripts", "/nonexistent"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--yade-scripts /nonexistent: no such directory"));
    // An absurd timeout is refused, not a panic.
    run(&case, "rust", &d.path().join("c")).args(["--yade-timeout", "1e30"]).assert().code(2);
    // Another YADE version is said.
    let dir = d.path().join("other");
    std::fs::create_dir(&dir).unwrap();
    let other = fake_yade(&dir, "echo 'Yade version: 2022.01a'", "exit 1");
    dempar()
        .args(["refresh-references", case.to_str().unwrap(), "--references"])
        .arg(d.path().join("refs"))
        .env("DEMPAR_YADE", &other)
        .assert()
        .stderr(predicate::str::contains("is YADE 2022.01a").and(predicate::str::contains("2023.02a")));
}

#[test]
fn a_bad_phase_material_in_a_loading_case_is_exit_2_not_a_panic() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("fixtures/cases/small/compression-2d.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["specimen"]["phase_materials"] = serde_json::json!({"aggregate": "concrete", "matrix": "nosuch"});
    let case = write(d.path(), "bad.json", &v.to_string());
    run(&case, "rust", &d.path().join("o"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("specimen.phase_materials.matrix"));
    v["specimen"]["phase_materials"] = serde_json::json!({"aggregate": "concrete"});
    let case = write(d.path(), "missing.json", &v.to_string());
    run(&case, "rust", &d.path().join("o"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("a material for phase \"matrix\""));
}

#[test]
fn small_things_a_user_meets() {
    let d = tempfile::tempdir().unwrap();
    // Far more threads than cores: capped, with a warning.
    let case = write(d.path(), "pair.json", PAIR);
    run(&case, "rust", &d.path().join("o"))
        .args(["--threads", "1000"])
        .assert()
        .code(0)
        .stderr(predicate::str::contains("more than the"));
    // A case not in the quick set.
    dempar()
        .current_dir(repo())
        .args(["hard-cases", "--quick", "--only", "undamped-pair-1e6", "--out"])
        .arg(d.path().join("h"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not in the quick set"));
    // A repeated letter in blocked.
    let case = write(d.path(), "xx.json", &PAIR.replace(r#""blocked": "xyzXYZ""#, r#""blocked": "xxyz""#));
    run(&case, "rust", &d.path().join("o")).assert().code(2).stderr(predicate::str::contains("given twice"));
    // A byte order mark is accepted.
    let case = write(d.path(), "bom.json", &format!("\u{feff}{PAIR}"));
    run(&case, "rust", &d.path().join("o")).assert().code(0);
    // A time step with both keys, or none: the allowed keys are named.
    for ts in [r#"{"absolute": 1e-5, "p_wave_factor": 0.5}"#, "{}"] {
        let case = write(d.path(), "ts.json", &PAIR.replace(r#"{"p_wave_factor": 0.5}"#, ts));
        run(&case, "rust", &d.path().join("o"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("time_step").and(predicate::str::contains("exactly one of `absolute`")));
    }
}

/// Our engine's side of "a failed run never touches the earlier results": a loading run that
/// blows up (a time step 4 times PWaveTimeStep) into the directory of a good run exits 3, keeps
/// what it wrote in DIR.partial marked incomplete, and leaves the good run's files as they were.
#[test]
fn a_blown_up_run_of_our_engine_keeps_the_earlier_results() {
    let d = tempfile::tempdir().unwrap();
    let mut c: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("fixtures/cases/small/compression-2d.json")).unwrap(),
    )
    .unwrap();
    c["steps"] = serde_json::json!(400);
    let good = write(d.path(), "good.json", &c.to_string());
    c["time_step"] = serde_json::json!({"p_wave_factor": 4.0});
    let bad = write(d.path(), "bad.json", &c.to_string());
    let out = d.path().join("run");
    run(&good, "rust", &out).assert().code(0);
    let files = ["summary.json", "curve.csv", "events.csv", "meta.json"];
    let kept: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();
    run(&bad, "rust", &out).assert().code(3).stderr(predicate::str::contains("went unstable at step"));
    for (f, k) in files.iter().zip(&kept) {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), k, "{f} of the earlier run changed");
    }
    let partial = d.path().join("run.partial");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(partial.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["complete"], false);
}

/// The lines of `dir`'s `name`.
fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display()))
}

/// Density scaling across a YADE resume: O.save keeps each body's `densityScaling` but not the
/// stepper's `computedOnce`, so the stepper runs at the first step after O.load whatever its
/// interval (`Simulation::reload_as_yade`). YADE with density scaling, stopped by its timeout
/// about half way and run again, resumes from its checkpoint; our engine told to reload at that
/// step gives the resumed run's curve and breaks byte for byte. (YADE's resumed run is not its
/// uninterrupted one: the stepper's extra run at the resume sets another time step from there.)
#[test]
fn a_yade_run_with_density_scaling_resumed_from_its_checkpoint_is_ours_reloaded_there() {
    if !need_yade("a_yade_run_with_density_scaling_resumed_from_its_checkpoint_is_ours_reloaded_there") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let case = repo().join("fixtures/cases/small/compression-2d-density-scaling.json");
    let out = d.path().join("r");
    // YADE takes about 9 s for the whole run; checkpoints every second, stopped at 5 s.
    run(&case, "yade", &out).args(["--yade-timeout", "5"]).env("DEMPAR_CHECKPOINT_S", "1").assert().code(3);
    assert!(d.path().join("r.partial/checkpoint/scene.yade.gz").is_file(), "no checkpoint before the timeout");
    run(&case, "yade", &out).env("DEMPAR_CHECKPOINT_S", "1").assert().code(0);
    assert!(read(&out, "yade.stdout").contains("checkpoint: resumed at step "));
    let meta: serde_json::Value = serde_json::from_str(&read(&out, "meta.json")).unwrap();
    let at = meta["resumed"][0].as_u64().unwrap_or(0);
    assert!(at > 0 && at < meta["steps"].as_u64().unwrap(), "{meta}");
    let ours = d.path().join("ours");
    run(&case, "rust", &ours).args(["--as-yade-resumed-at", &at.to_string()]).assert().code(0);
    for f in ["curve.csv", "events.csv"] {
        assert!(read(&ours, f) == read(&out, f), "{f}: ours reloaded at step {at} differs from YADE resumed there");
    }
    // The resume shows: our plain run, which YADE's uninterrupted reference equals, is not it.
    let plain = d.path().join("plain");
    run(&case, "rust", &plain).assert().code(0);
    assert!(read(&plain, "curve.csv") != read(&out, "curve.csv"), "the resume at step {at} changed nothing");
}

#[test]
fn a_yade_loading_run_stopped_by_its_timeout_resumes_from_its_checkpoint() {
    if !need_yade("a_yade_loading_run_stopped_by_its_timeout_resumes_from_its_checkpoint") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let (case, reference) = (
        repo().join("fixtures/cases/small/compression-2d-walls.json"),
        repo().join("fixtures/reference/compression-2d-walls"),
    );
    let out = d.path().join("r");
    // Checkpoints every second; killed at 12 s, about a third of the way (YADE needs over 30 s).
    run(&case, "yade", &out)
        .args(["--yade-timeout", "12"])
        .env("DEMPAR_CHECKPOINT_S", "1")
        .assert()
        .code(3)
        .stderr(predicate::str::contains("YADE timed out"));
    let partial = d.path().join("r.partial");
    assert!(partial.join("checkpoint/run.pickle").is_file() && partial.join("checkpoint/scene.yade.gz").is_file());
    assert!(read(&partial, "yade.stdout").contains("checkpoint: step "));
    // The checkpoint belongs to its case: another case run into a directory holding it starts
    // from step 0 (stopped at once: only its first lines matter).
    let other = d.path().join("t.partial/checkpoint");
    std::fs::create_dir_all(&other).unwrap();
    for f in ["run.pickle", "scene.yade.gz"] {
        std::fs::copy(partial.join("checkpoint").join(f), other.join(f)).unwrap();
    }
    run(&repo().join("fixtures/cases/small/tension-2d.json"), "yade", &d.path().join("t"))
        .args(["--yade-timeout", "6"])
        .env("DEMPAR_CHECKPOINT_S", "0")
        .assert()
        .code(3);
    let t = read(&d.path().join("t.partial"), "yade.stdout");
    assert!(t.contains("is of another script or case; starting from step 0") && !t.contains("resumed at"), "{t}");
    // Run again: it resumes, and ends as the reference, recorded in one go, ends.
    run(&case, "yade", &out).env("DEMPAR_CHECKPOINT_S", "1").assert().code(0);
    assert!(read(&out, "yade.stdout").contains("checkpoint: resumed at step "));
    let meta: serde_json::Value = serde_json::from_str(&read(&out, "meta.json")).unwrap();
    let at = meta["resumed"][0].as_u64().unwrap_or(0);
    assert!(at > 1000 && at < meta["steps"].as_u64().unwrap(), "{meta}");
    assert_eq!(
        meta["steps"],
        serde_json::from_str::<serde_json::Value>(&read(&reference, "meta.json")).unwrap()["steps"]
    );
    // The same breaks, at the same steps.
    assert!(read(&out, "events.csv") == read(&reference, "events.csv"), "events.csv differs from the reference's");
    // The curve: byte for byte up to the resume. After it, YADE's force sums may differ in their
    // last bits: O.save keeps only the real interactions, so the collider makes the potential
    // ones again in another order, and a contact that becomes real later is summed in another
    // place (measured here: the top wall's reaction in 4 records, by 2 units in the 17th digit;
    // on a paper-scale prism the difference grows after the peak: see docs/reliability.md).
    let (ours, theirs) = (read(&out, "curve.csv"), read(&reference, "curve.csv"));
    let (ours, theirs): (Vec<&str>, Vec<&str>) = (ours.lines().collect(), theirs.lines().collect());
    assert_eq!(ours.len(), theirs.len());
    for (a, b) in ours.iter().zip(&theirs) {
        let step = a.split(',').next().unwrap().parse::<u64>().unwrap_or(0);
        if step <= at {
            assert_eq!(a, b, "before the resume at step {at}");
            continue;
        }
        for (x, y) in a.split(',').zip(b.split(',')) {
            let (x, y) = (x.parse::<f64>().unwrap(), y.parse::<f64>().unwrap());
            assert!((x - y).abs() <= 1e-13 * x.abs().max(y.abs()), "step {step}: {x} against {y}");
        }
    }
    // Finished, the run keeps no checkpoint.
    assert!(!out.join("checkpoint").exists() && !d.path().join("r.partial").exists());
    // Our engine, told to drop at that step what O.save/O.load drops (the potential
    // interactions; the collider's sorted bounds, each body keeping its sweep), gives the resumed
    // run's files byte for byte: the resume's whole effect, accounted for.
    let emulated = d.path().join("ours");
    run(&case, "rust", &emulated).args(["--as-yade-resumed-at", &at.to_string()]).assert().code(0);
    for f in ["curve.csv", "events.csv"] {
        assert!(
            read(&emulated, f) == read(&out, f),
            "{f}: ours as resumed at step {at} differs from YADE's resumed run"
        );
    }
    let emulated_meta: serde_json::Value = serde_json::from_str(&read(&emulated, "meta.json")).unwrap();
    assert_eq!(emulated_meta["as_yade_resumed_at"], serde_json::json!([at]));
    // `dempar paper` makes that check itself: the resumed run recorded as the case's reference
    // (with the reference's stamp: the same case), the paper's agreement says that our plain run
    // differs from it, and that ours run as YADE resumed does not.
    let refs = d.path().join("refs");
    let recorded = refs.join("compression-2d-walls");
    for f in ["curve.csv", "events.csv", "meta.json", "summary.json"].map(String::from).into_iter().chain(
        ["start", "peak", "post-peak"]
            .iter()
            .flat_map(|s| ["bodies.csv", "contacts.csv"].map(|f| format!("snapshots/{s}/{f}"))),
    ) {
        std::fs::create_dir_all(recorded.join(&f).parent().unwrap()).unwrap();
        std::fs::copy(out.join(&f), recorded.join(&f)).unwrap();
    }
    std::fs::copy(reference.join("stamp.json"), recorded.join("stamp.json")).unwrap();
    let paper = d.path().join("paper");
    let agreement = || {
        assert_cmd::Command::cargo_bin("dempar")
            .unwrap()
            .current_dir(repo())
            .args(["paper", case.to_str().unwrap(), "--engines", "rust,yade", "--yade", "recorded", "--json"])
            .arg("--references")
            .arg(&refs)
            .arg("--out")
            .arg(&paper)
            .assert()
            .success();
        let p: serde_json::Value = serde_json::from_str(&read(&paper, "paper.json")).unwrap();
        p["agreement"][0].clone()
    };
    let a = agreement();
    assert_eq!(a["yade_resumed_at"], serde_json::json!([at]), "{a}");
    // Our plain run is the reference made in one go (tests/loading.rs), so it meets the resumed
    // run as the reference does (they differ when the resume changed a last bit, as above).
    assert_eq!(a["curve_identical"], read(&out, "curve.csv") == read(&reference, "curve.csv"), "{a}");
    assert_eq!(a["as_yade_resumed_identical"], true, "{a}");
    let checked = paper.join("runs/compression-2d-walls/rust-as-yade-resumed");
    assert_eq!(read(&checked, "curve.csv"), read(&out, "curve.csv"));
    assert!(read(&paper, "paper.md").contains("ours run as YADE resumed: yes"), "{}", read(&paper, "paper.md"));
    // A recorded resumed run that is not YADE's (the last record's elastic energy changed in its
    // last digit) fails the check; our run as YADE resumed is taken as it is from the first call.
    let made = std::fs::metadata(checked.join("curve.csv")).unwrap().modified().unwrap();
    let curve = read(&recorded, "curve.csv");
    let last = curve.trim_end().rsplit_once(',').unwrap().0.len() - 1;
    let mut bytes = curve.into_bytes();
    bytes[last] = if bytes[last] == b'1' { b'2' } else { b'1' };
    std::fs::write(recorded.join("curve.csv"), bytes).unwrap();
    let a = agreement();
    assert_eq!(a["as_yade_resumed_identical"], false, "{a}");
    assert_eq!(std::fs::metadata(checked.join("curve.csv")).unwrap().modified().unwrap(), made, "ran again");
}

#[test]
fn a_bad_checkpoint_interval_is_the_users_mistake_named() {
    let d = tempfile::tempdir().unwrap();
    let case = write(d.path(), "pair.json", PAIR);
    for bad in ["soon", "-5", "1e400"] {
        run(&case, "yade", &d.path().join("o"))
            .env("DEMPAR_CHECKPOINT_S", bad)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(format!("DEMPAR_CHECKPOINT_S = {bad:?}: expected the seconds")));
    }
}

/// A build during a long run replaces the binary at its path (cargo writes a new file there).
/// The run must go on as the build that started it: its states and checkpoints hash the
/// running binary (before, the first one read the file at the path, which no longer existed,
/// and the run stopped), and a matrix starts its jobs from the running binary too (before,
/// from the path: no job could start, or a job ran another build than the one its plan hashed).
#[test]
fn a_run_and_a_matrix_go_on_when_their_binary_is_replaced_underneath() {
    let d = tempfile::tempdir().unwrap();
    let exe = d.path().join("dempar-copy");
    std::fs::copy(assert_cmd::cargo::cargo_bin("dempar"), &exe).unwrap();
    let started = |args: &[&str]| {
        let mut c = std::process::Command::new(&exe);
        c.current_dir(repo()).env("DEMPAR_SPECIMEN_CACHE", "").args(args);
        c.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
        c.spawn().unwrap()
    };
    let small = "fixtures/cases/small/tension-2d.json";
    let run_out = d.path().join("run");
    let run = started(&[
        "run",
        small,
        "--engine",
        "rust",
        "--quiet",
        "--save-state-at",
        "38000",
        "--out",
        run_out.to_str().unwrap(),
    ]);
    let matrix_out = d.path().join("matrix");
    let matrix = started(&["matrix", small, "--engines", "rust", "--json", "--out", matrix_out.to_str().unwrap()]);
    // Both have started (spawn returns once the program is loaded); the file goes away.
    std::fs::remove_file(&exe).unwrap();
    for (what, child) in [("run", run), ("matrix", matrix)] {
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{what}: {:?}\n{}", o.status, String::from_utf8_lossy(&o.stderr));
    }
    assert!(run_out.join("states/38000.cbor").is_file());
    let summary = matrix_out.join("tension-2d/rust/summary.json");
    assert!(summary.is_file(), "{}", summary.display());
    // With no cache named, the matrix kept the packing it planned with for its jobs.
    let kept = std::fs::read_dir(matrix_out.join("specimen-cache")).unwrap().count();
    assert_eq!(kept, 1, "the specimen of the matrix's one case");
}
