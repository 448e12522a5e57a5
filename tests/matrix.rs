//! The matrix: cases x engines as jobs, run locally and through a real Slurm (a one-node cluster
//! from scripts/local-slurm.sh; these tests fail without it under DEMPAR_REQUIRE_SLURM=1).

mod common;
use common::*;
use predicates::prelude::*;
use std::path::Path;

fn json_of(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(out)))
}

fn matrix(out: &Path, extra: &[&str]) -> assert_cmd::Command {
    let mut c = dempar();
    c.current_dir(repo()).arg("matrix");
    c.args(extra).arg("--out").arg(out).arg("--json");
    c
}

/// Each case's pass and metrics, by name.
fn verdicts(v: &serde_json::Value) -> Vec<(String, bool, serde_json::Value)> {
    let mut out: Vec<_> = v["verdict"]["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let mut m = c["metrics"].clone();
            // Wall times differ from run to run; every other metric must not.
            if let Some(o) = m.as_object_mut() {
                o.remove("wall_s");
            }
            (c["name"].as_str().unwrap().to_string(), c["pass"].as_bool().unwrap(), m)
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

const CASES: [&str; 3] = [
    "fixtures/cases/unit/a-bonded-compression.json",
    "fixtures/cases/unit/b-bonded-tension-break.json",
    "fixtures/cases/unit/i-explicit-stress-free-chain.json",
];

#[test]
fn a_local_matrix_runs_each_job_once() {
    if !need_yade("a_local_matrix_runs_each_job_once") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("m");
    let mut args: Vec<&str> = CASES.to_vec();
    args.extend(["--engines", "rust,yade", "--backend", "local", "--jobs", "2"]);
    let a = matrix(&out, &args).assert().code(0);
    let r = json_of(&a.get_output().stdout);
    assert_eq!(r["jobs"], 6);
    assert_eq!(r["ran"].as_array().unwrap().len(), 6);
    assert_eq!(r["tally"]["done"], 6);
    let v = verdicts(&r);
    assert_eq!(v.len(), 3);
    assert!(v.iter().all(|c| c.1), "{v:?}");
    assert!(out.join("verdict.json").is_file() && out.join("report.html").is_file());
    for c in ["a-bonded-compression", "b-bonded-tension-break"] {
        for e in ["rust", "yade"] {
            assert!(out.join(c).join(e).join("job.json").is_file(), "{c}/{e}");
        }
    }
    // The same matrix again: every job's inputs hash the same, so nothing runs.
    let a = matrix(&out, &args).assert().code(0);
    let again = json_of(&a.get_output().stdout);
    assert_eq!(again["ran"].as_array().unwrap().len(), 0, "{again}");
    assert_eq!(verdicts(&again), v);
}

#[test]
fn bad_matrix_input_exits_2_before_anything_runs() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("m");
    matrix(&out, &[CASES[0], "--engines", "rust", "--param", "speed=1,2"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown parameter \"speed\""));
    matrix(&out, &[CASES[0], "--engines", "rust,ours"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown engine"));
    matrix(&out, &["fixtures/cases/nosuch", "--engines", "rust"]).assert().code(2);
    // An empty directory is an empty matrix.
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    matrix(&out, &[empty.to_str().unwrap(), "--engines", "rust"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no *.json"));
    assert!(!out.join("plan.json").exists(), "nothing is planned from bad input");
}

#[test]
fn without_sbatch_the_slurm_backend_exits_3_saying_how_to_get_it() {
    let d = tempfile::tempdir().unwrap();
    matrix(&d.path().join("m"), &[CASES[0], "--engines", "rust", "--backend", "slurm"])
        .env("PATH", "/nonexistent")
        .assert()
        .code(3)
        .stderr(predicate::str::contains("sbatch is not on PATH").and(predicate::str::contains("--backend local")));
}

#[test]
fn a_slurm_matrix_gives_the_local_verdict_and_every_task_is_accounted_for() {
    if !need_yade("a_slurm_matrix_gives_the_local_verdict") || !need_slurm("a_slurm_matrix_gives_the_local_verdict") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let mut args: Vec<&str> = CASES.to_vec();
    args.extend(["--engines", "rust,yade"]);
    let local = {
        let mut a = args.clone();
        a.extend(["--backend", "local"]);
        json_of(&matrix(&d.path().join("local"), &a).assert().code(0).get_output().stdout)
    };
    let mut a = args.clone();
    a.extend(["--backend", "slurm", "--wait"]);
    let slurm = json_of(&matrix(&d.path().join("slurm"), &a).assert().code(0).get_output().stdout);
    assert_eq!(verdicts(&slurm), verdicts(&local));
    let tasks = slurm["accounting"].as_array().unwrap();
    assert_eq!(tasks.len(), 6, "sacct lists every task: {tasks:?}");
    assert!(tasks.iter().all(|t| t["state"] == "COMPLETED"), "{tasks:?}");
}

#[test]
fn a_cancelled_slurm_task_is_the_only_one_run_again() {
    if !need_yade("a_cancelled_slurm_task_is_the_only_one_run_again")
        || !need_slurm("a_cancelled_slurm_task_is_the_only_one_run_again")
    {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("m");
    // YADE's jobs wait 20 s before their scene, so that one can be cancelled while it runs.
    let scripts =
        edited_template(d.path(), "CASE_PATH = @CASE_JSON_PATH@\n", "CASE_PATH = @CASE_JSON_PATH@\ntime.sleep(20)\n");
    let mut args: Vec<&str> = CASES[..2].to_vec();
    args.extend(["--engines", "yade", "--backend", "slurm", "--yade-scripts", scripts.to_str().unwrap()]);
    let first = json_of(&matrix(&out, &args).assert().code(0).get_output().stdout);
    let job = first["slurm"]["job_id"].as_str().unwrap().to_string();
    // Wait until task 1 runs, then cancel it.
    let task = format!("{job}_1");
    let until = std::time::Instant::now() + std::time::Duration::from_secs(120);
    loop {
        let q = std::process::Command::new("squeue").args(["-h", "-r", "-j", &job, "-o", "%i %T"]).output().unwrap();
        if String::from_utf8_lossy(&q.stdout).lines().any(|l| l.trim() == format!("{task} RUNNING")) {
            break;
        }
        assert!(std::time::Instant::now() < until, "task {task} never ran");
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
    std::thread::sleep(std::time::Duration::from_secs(2));
    assert!(std::process::Command::new("scancel").arg(&task).status().unwrap().success());
    // Follow the array to its end: task 0 completes, task 1 is cancelled.
    let mut wait = args.clone();
    wait.push("--wait");
    // (Submitting again while task 0 still runs would submit it too: wait for the array first.)
    let until = std::time::Instant::now() + std::time::Duration::from_secs(180);
    loop {
        let q = std::process::Command::new("squeue").args(["-h", "-r", "-j", &job]).output().unwrap();
        if String::from_utf8_lossy(&q.stdout).trim().is_empty() {
            break;
        }
        assert!(std::time::Instant::now() < until, "the array did not end");
        std::thread::sleep(std::time::Duration::from_secs(1));
    }
    let status: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("logs/1.status.json")).unwrap()).unwrap();
    assert_eq!(status["state"], "cancelled", "{status}");
    let second = json_of(&matrix(&out, &wait).assert().code(0).get_output().stdout);
    assert_eq!(second["ran"], serde_json::json!([1]), "only the cancelled task runs again: {second}");
    assert_eq!(second["tally"]["done"], 2, "{second}");
}

#[test]
fn an_option_sbatch_rejects_exits_2_with_its_message() {
    if !need_slurm("an_option_sbatch_rejects_exits_2_with_its_message") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    matrix(
        &d.path().join("m"),
        &[CASES[0], "--engines", "rust", "--backend", "slurm", "--partition", "nosuchpartition"],
    )
    .assert()
    .code(2)
    .stderr(predicate::str::contains("sbatch rejected the matrix").and(predicate::str::contains("partition")));
}
