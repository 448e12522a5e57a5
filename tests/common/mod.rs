//! Shared by the integration tests: paths, and the rule for tests that need YADE — they run
//! whenever YADE is installed, and fail instead of skipping when DEMPAR_REQUIRE_YADE=1 (CI).
#![allow(dead_code)]

use std::path::PathBuf;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

pub fn yade_installed() -> bool {
    let name = std::env::var_os("DEMPAR_YADE").unwrap_or_else(|| "yade".into());
    let p = PathBuf::from(&name);
    if p.components().count() > 1 {
        return p.is_file();
    }
    std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()).any(|d| d.join(&p).is_file())
}

/// True if YADE can be used; false (with a note) if not and it is not required.
pub fn need_yade(test: &str) -> bool {
    if yade_installed() {
        return true;
    }
    if std::env::var("DEMPAR_REQUIRE_YADE").as_deref() == Ok("1") {
        panic!("{test}: DEMPAR_REQUIRE_YADE=1 but YADE is not installed (apt-get install yade)");
    }
    eprintln!("{test}: SKIPPED, YADE is not installed (set DEMPAR_REQUIRE_YADE=1 to make this a failure)");
    false
}

pub fn dempar() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("dempar").unwrap()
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
    let b = &sim.bodies;
    let mut bits = Vec::new();
    for v in b.pos.iter().chain(&b.vel).chain(&b.ang_vel).chain(&b.force).chain(&b.torque) {
        bits.extend(v.to_array().map(f64::to_bits));
    }
    for e in &sim.breaks {
        bits.extend([e.step, e.id1 as u64, e.id2 as u64, e.mode as u64]);
    }
    (bits, sim.breaks.len())
}
