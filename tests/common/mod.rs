//! Shared by the integration tests: paths, and the rule for tests that need YADE — they run
//! whenever YADE is installed, and fail instead of skipping when DEMPAR_REQUIRE_YADE=1 (CI).
#![allow(dead_code)]

use std::path::PathBuf;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// Whether YADE 2023.02a can be run: the executable (DEMPAR_YADE or `yade` on PATH) must answer
/// `--version` with that version within 60 s, not merely exist. Asked once per test binary.
pub fn yade_installed() -> bool {
    static OK: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *OK.get_or_init(|| {
        let name = std::env::var_os("DEMPAR_YADE").unwrap_or_else(|| "yade".into());
        let Ok(mut child) = std::process::Command::new(&name)
            .arg("--version")
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
        else {
            return false;
        };
        let until = std::time::Instant::now() + std::time::Duration::from_secs(60);
        while std::time::Instant::now() < until {
            if let Ok(Some(_)) = child.try_wait() {
                let mut out = String::new();
                let _ = std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut out);
                return out.lines().any(|l| l.trim() == "Yade version: 2023.02a");
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let _ = child.kill();
        false
    })
}

/// Whether an environment variable asks for a tool: any non-empty value but "0".
pub fn required(var: &str) -> bool {
    std::env::var(var).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// True if YADE can be used; false (with a note) if not and it is not required.
pub fn need_yade(test: &str) -> bool {
    if yade_installed() {
        return true;
    }
    if required("DEMPAR_REQUIRE_YADE") {
        panic!("{test}: DEMPAR_REQUIRE_YADE is set but YADE 2023.02a cannot be run (apt-get install yade)");
    }
    skipped(test, "YADE 2023.02a is not installed (set DEMPAR_REQUIRE_YADE=1 to make this a failure)");
    false
}

/// Says that `test` skipped and why: on stderr, and as a line of the file DEMPAR_SKIP_LOG names
/// (`make test` lists that file at its end, where the runner's captured stderr is not shown).
pub fn skipped(test: &str, why: &str) {
    eprintln!("{test}: SKIPPED, {why}");
    if let Some(path) = std::env::var_os("DEMPAR_SKIP_LOG").filter(|p| !p.is_empty()) {
        use std::io::Write;
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
            let _ = writeln!(f, "{test}: {why}");
        }
    }
}

/// Whether a Slurm cluster takes jobs here: sbatch on PATH and a node that sinfo shows up.
pub fn slurm_up() -> bool {
    let Ok(o) = std::process::Command::new("sinfo").args(["-h", "-o", "%t"]).output() else {
        return false;
    };
    let up = String::from_utf8_lossy(&o.stdout).lines().any(|l| matches!(l.trim(), "idle" | "mix" | "alloc" | "comp"));
    up && std::process::Command::new("sbatch").arg("--version").output().is_ok_and(|o| o.status.success())
}

/// True if Slurm can be used; false (with a note) if not and DEMPAR_REQUIRE_SLURM does not ask
/// for it (CI starts a one-node cluster with scripts/local-slurm.sh and sets it).
pub fn need_slurm(test: &str) -> bool {
    if slurm_up() {
        return true;
    }
    if required("DEMPAR_REQUIRE_SLURM") {
        panic!(
            "{test}: DEMPAR_REQUIRE_SLURM is set but no Slurm cluster takes jobs (sudo scripts/local-slurm.sh start)"
        );
    }
    skipped(test, "no Slurm cluster (sudo scripts/local-slurm.sh start; DEMPAR_REQUIRE_SLURM=1 makes this a failure)");
    false
}

/// The `dempar` binary, with the specimen cache of this test run: each packing is generated
/// once per run and read back by the other tests that build it (the paper's 20 specimens are
/// built by several tests). A test that must see the generator itself work (its progress, a
/// signal while packing, two packings compared) removes `DEMPAR_SPECIMEN_CACHE`.
pub fn dempar() -> assert_cmd::Command {
    let mut c = assert_cmd::Command::cargo_bin("dempar").unwrap();
    c.env("DEMPAR_SPECIMEN_CACHE", specimen_cache());
    c
}

/// The specimen cache's directory, emptied when this test binary first asks for it: entries of
/// an earlier run are not read (a run packs every specimen it uses at least once).
fn specimen_cache() -> &'static std::path::Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("specimen-cache");
        let _ = std::fs::remove_dir_all(&d);
        d
    })
}

/// A copy of the YADE templates with one edit (in whichever template holds `from`), in its own
/// directory, for fault tests.
pub fn edited_template(dir: &std::path::Path, from: &str, to: &str) -> PathBuf {
    let d = dir.join("scripts");
    std::fs::create_dir_all(&d).unwrap();
    let mut edited = false;
    for name in ["scene.py.tmpl", "parity.py.tmpl", "loading.py.tmpl", "hard.py.tmpl", "bench.py.tmpl"] {
        let mut t = std::fs::read_to_string(repo().join("yade-scripts").join(name)).unwrap();
        if !edited && t.contains(from) {
            t = t.replacen(from, to, 1);
            edited = true;
        }
        std::fs::write(d.join(name), t).unwrap();
    }
    assert!(edited, "no template contains {from:?}");
    d
}

/// Every position, velocity, spin, force and torque bit of `sim`, then its break log, and how
/// many bonds broke: what "the same result" means in the determinism tests.
pub fn state_bits(sim: &dempar_engine::Simulation) -> (Vec<u64>, usize) {
    let b = sim.bodies();
    let mut bits = Vec::new();
    for v in b.pos.iter().chain(&b.vel).chain(&b.ang_vel).chain(&b.force).chain(&b.torque) {
        bits.extend(v.to_array().map(f64::to_bits));
    }
    for e in sim.breaks() {
        bits.extend([e.step, e.id1 as u64, e.id2 as u64, e.mode as u64]);
    }
    (bits, sim.breaks().len())
}

/// Cancels, when its test ends (passing or panicking), every Slurm array submitted into a matrix
/// directory: a failed test must not leave tasks queued ahead of the next run's tests. For a
/// sweep's directory, its matrix is `jobs/`, in the staging `DIR.partial` until it is done.
pub struct CancelOnDrop(pub PathBuf);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        let staging = self.0.with_file_name(format!("{}.partial", self.0.file_name().unwrap().to_string_lossy()));
        for dir in [self.0.clone(), self.0.join("jobs"), staging.clone(), staging.join("jobs")] {
            let Ok(text) = std::fs::read_to_string(dir.join("slurm-submissions.json")) else { continue };
            let Ok(subs) = serde_json::from_str::<serde_json::Value>(&text) else { continue };
            for job in subs.as_array().into_iter().flatten().filter_map(|s| s["job_id"].as_str()) {
                let _ = std::process::Command::new("scancel").arg(job).status();
            }
        }
    }
}
