//! `dempar hard-cases`: numerically hard cases, each run in both engines (ours and live YADE),
//! each judged stable or unstable by the same criteria in both, with an energy balance.
//!
//! The cases are case files in `fixtures/cases/hard/`; what each is expected to do, and what it
//! tests, is the table [`SUITE`]. Both engines step the case and look, at every record, for the
//! signs of a blown-up explicit scheme:
//! - a non-finite position, velocity, angular velocity or force;
//! - a real contact overlapping by more than the smaller radius;
//! - kinetic energy growing without load: the kinetic energy (from the half-step velocities, a
//!   positive quantity) above [`KINETIC_GROWTH_LIMIT`] times the energy the case holds or was given
//!   (its initial energy, plus the largest work done on it so far, plus the largest gravitational
//!   energy released so far).
//!
//! A run that meets one stops there and is reported `unstable` with what and where, and no energy
//! figures. A run that meets none is `stable`, with its energy balance:
//!
//! E(n) = sum over free degrees of freedom of 1/2 m v(n-1/2).v(n+1/2) (and 1/2 I w.w likewise),
//! plus the elastic energy of the contacts at x(n) (1/2 |Fn|^2/kn + 1/2 |Fs|^2/ks, and
//! 1/2 |Mb|^2/kr + 1/2 |Mt|^2/ktw where the moment law acts), plus the gravitational potential
//! -m g.(x(n) - x(0)); W(n) = the work done on the bodies by prescribed motion (-F.v dt on every
//! driven degree of freedom) and by constant external forces, summed step by step. The
//! leapfrog scheme conserves this synchronous form of the energy exactly for a linear spring, so
//! any change in an undamped elastic case is the scheme's error. With S = max(|E(0)|, max |W|,
//! max |E_gravity|), the imbalance is B(n) = E(n) - E(0) - W(n), and
//! - `energy_balance_error` = max(0, max_n B(n)) / S: energy created, which no passive model may
//!   do (damping, friction and breakage only remove energy);
//! - `energy_lost` = max(0, -min_n B(n)) / S: energy removed, by damping, friction and breakage
//!   (physics), or by the scheme in an undamped elastic case (its error).

use crate::case::{self, ResolvedCase};
use crate::error::DemparError;
use crate::fsutil::{self, write_atomic, StagedDir};
use crate::yade::{Script, YadeConfig};
use dempar_engine::{Simulation, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// The kinetic energy may reach this many times the energy in the case before the run is called
/// unstable. A stable leapfrog step near its limit shows half-step kinetic energies up to
/// 1/(1 - (w dt/2)^2) times the true energy (5.3 at 0.9 of the limit); a blow-up multiplies the
/// energy by more than 5 per step at 1.1 of the limit, so it passes any such bound in a few steps.
pub const KINETIC_GROWTH_LIMIT: f64 = 100.0;

/// What each engine writes beside its energy record.
pub const RESULT_FILE: &str = "hard-result.json";
pub const ENERGY_HEADER: &str = "step,kinetic,elastic,gravity,work,balance";

/// One case of the suite.
#[derive(Debug, Clone, Copy)]
pub struct SuiteEntry {
    /// The case file `<name>.json` in the cases directory.
    pub name: &'static str,
    pub expected: &'static str,
    /// Part of `--quick` (the CI subset: every expectation kind, a few seconds of YADE each).
    pub quick: bool,
    /// For an undamped elastic case: the bound on `energy_balance_error` and `energy_lost`.
    pub energy_bound: Option<f64>,
    pub tests: &'static str,
}

pub const SUITE: &[SuiteEntry] = &[
    SuiteEntry {
        name: "size-ratio-96",
        expected: "stable",
        quick: false,
        energy_bound: None,
        tests: "size ratio 96 (d_min 0.125 mm, d_max 12 mm): masses over five orders of magnitude, dt set by the smallest sphere",
    },
    SuiteEntry {
        name: "overlap-p125",
        expected: "stable",
        quick: false,
        energy_bound: None,
        tests: "p = 125%: an overlapping start, relaxed and bonded stress-free, then loaded",
    },
    SuiteEntry {
        name: "dt-0.9-critical",
        expected: "stable",
        quick: true,
        energy_bound: Some(1e-9),
        tests: "time step 0.9 x the critical step (PWaveTimeStep, here also the exact leapfrog limit of the pair)",
    },
    SuiteEntry {
        name: "dt-1.1-critical",
        expected: "unstable",
        quick: true,
        energy_bound: None,
        tests: "time step 1.1 x the critical step: must be reported unstable, with no figures",
    },
    SuiteEntry {
        name: "loading-rate-10x",
        expected: "stable",
        quick: false,
        energy_bound: None,
        tests: "loading 10x faster than the quasi-static default, past the peak",
    },
    SuiteEntry {
        name: "zero-cohesion-collapse",
        expected: "stable",
        quick: true,
        energy_bound: None,
        tests: "zero cohesion: a granular column collapsing under gravity, impacts and friction",
    },
    SuiteEntry {
        name: "undamped-pair-1e6",
        expected: "stable",
        quick: false,
        energy_bound: Some(1e-2),
        tests: "an undamped bonded pair over 1,000,000 steps: the energy drift of the scheme",
    },
];

/// One engine's outcome on one case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EngineOutcome {
    /// "stable", "unstable", or "error" (the engine failed: YADE missing, crashed, ...).
    pub status: String,
    pub detail: String,
    /// Energy created, relative (see the module documentation); null when unstable.
    pub energy_balance_error: Option<f64>,
    /// Energy removed, relative; null when unstable.
    pub energy_lost: Option<f64>,
    /// Stepping wall time (s), not counting start-up and scene building.
    pub wall_s: f64,
    pub steps: u64,
    pub dt: f64,
    /// The step at which the run was found unstable.
    pub unstable_step: Option<u64>,
}

impl EngineOutcome {
    fn error(e: &DemparError) -> Self {
        EngineOutcome {
            status: "error".into(),
            detail: e.to_string(),
            energy_balance_error: None,
            energy_lost: None,
            wall_s: 0.0,
            steps: 0,
            dt: 0.0,
            unstable_step: None,
        }
    }
}

#[derive(Debug, Serialize)]
pub struct CaseOutcome {
    pub name: String,
    pub description: String,
    pub tests: String,
    pub expected: String,
    pub energy_bound: Option<f64>,
    pub spheres: usize,
    pub rust: EngineOutcome,
    pub yade: EngineOutcome,
    /// Both engines reached the same status.
    pub engines_agree: bool,
    /// Our engine's status is the expected one (and within the energy bound, if the case has one).
    pub as_expected: bool,
}

#[derive(Debug, Serialize)]
pub struct HardCases {
    pub yade_version: Option<String>,
    pub quick: bool,
    pub kinetic_growth_limit: f64,
    pub cases: Vec<CaseOutcome>,
}

/// Records taken every this many steps (a loading case's record interval, else its output one).
fn record_interval(case: &ResolvedCase) -> u64 {
    case.loading.as_ref().map(|l| l.record_interval).unwrap_or(case.output_interval).max(1)
}

/// The energy bookkeeping, the same in both engines (the YADE template mirrors it).
#[derive(Default)]
struct Balance {
    e0: Option<f64>,
    scale: f64,
    max_b: f64,
    min_b: f64,
    gravity_max: f64,
    work_max: f64,
    /// The largest work done, and gravitational energy released, up to x(n+1).
    work_ahead_max: f64,
    gravity_ahead_max: f64,
}

impl Balance {
    /// Takes one record at x(n), with the work done up to x(n) and up to x(n+1); returns the
    /// imbalance B(n) and the energy budget for the growth check (which also counts the work and
    /// the gravitational energy of the half step the kinetic energy is measured at).
    fn record(&mut self, e: &Energies, work: f64, work_ahead: f64) -> (f64, f64) {
        let total = e.kinetic + e.elastic + e.gravity;
        let e0 = *self.e0.get_or_insert(total);
        self.work_max = self.work_max.max(work.abs());
        self.gravity_max = self.gravity_max.max(e.gravity.abs());
        self.scale = e0.abs().max(self.work_max).max(self.gravity_max);
        let b = total - e0 - work;
        self.max_b = self.max_b.max(b);
        self.min_b = self.min_b.min(b);
        self.work_ahead_max = self.work_ahead_max.max(work_ahead.abs()).max(self.work_max);
        self.gravity_ahead_max = self.gravity_ahead_max.max(e.gravity_ahead.abs()).max(self.gravity_max);
        (b, e0.abs() + self.work_ahead_max + self.gravity_ahead_max)
    }
    fn errors(&self) -> (f64, f64) {
        if self.scale > 0.0 {
            (self.max_b.max(0.0) / self.scale, (-self.min_b).max(0.0) / self.scale)
        } else {
            (0.0, 0.0)
        }
    }
}

struct Energies {
    /// Synchronous: 1/2 m v(n-1/2).v(n+1/2).
    kinetic: f64,
    /// From the half-step velocities, 1/2 m v(n+1/2)^2: positive, for the growth check.
    kinetic_half: f64,
    elastic: f64,
    gravity: f64,
    /// The gravitational potential at x(n+1).
    gravity_ahead: f64,
}

fn energies(sim: &Simulation, vel0: &[Vec3], ang0: &[Vec3], x0: &[Vec3], always_moment: bool) -> Energies {
    let b = &sim.bodies;
    let (mut kinetic, mut half, mut gravity, mut ahead) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..b.len() {
        let (v, w) = (b.vel[i], b.ang_vel[i]);
        for c in 0..3 {
            if !b.blocked[i].translation(c) {
                kinetic += 0.5 * b.mass[i] * vel0[i].get(c) * v.get(c);
                half += 0.5 * b.mass[i] * v.get(c) * v.get(c);
                let xn = b.pos[i].get(c) - v.get(c) * sim.settings.dt;
                gravity -= b.mass[i] * sim.settings.gravity.get(c) * (xn - x0[i].get(c));
                ahead -= b.mass[i] * sim.settings.gravity.get(c) * (b.pos[i].get(c) - x0[i].get(c));
            }
            if !b.blocked[i].rotation(c) {
                kinetic += 0.5 * b.inertia[i] * ang0[i].get(c) * w.get(c);
                half += 0.5 * b.inertia[i] * w.get(c) * w.get(c);
            }
        }
    }
    let ix = &sim.interactions;
    let mut elastic = 0.0;
    for k in 0..ix.len() {
        if !ix.real[k] {
            continue;
        }
        elastic += 0.5 * ix.normal_force[k].squared_norm() / ix.kn[k];
        if ix.ks[k] > 0.0 {
            elastic += 0.5 * ix.shear_force[k].squared_norm() / ix.ks[k];
        }
        if ix.moment_rotation_law[k] && (!ix.cohesion_broken[k] || always_moment) {
            if ix.kr[k] > 0.0 {
                elastic += 0.5 * ix.moment_bending[k].squared_norm() / ix.kr[k];
            }
            if ix.ktw[k] > 0.0 {
                elastic += 0.5 * ix.moment_twist[k].squared_norm() / ix.ktw[k];
            }
        }
    }
    Energies { kinetic, kinetic_half: half, elastic, gravity, gravity_ahead: ahead }
}

/// The signs of a blown-up scheme (`dempar_engine::stability::check_blow_up`), as a message.
pub fn blow_up(sim: &Simulation) -> Option<String> {
    dempar_engine::stability::check_blow_up(sim).map(|b| b.to_string())
}

/// Runs a hard case in our engine, writing `energy.csv` and `hard-result.json` into `dir`.
pub fn run_rust(case: &ResolvedCase, dir: &Path) -> Result<EngineOutcome, DemparError> {
    let mut sim = case::build_simulation(case);
    let interval = record_interval(case);
    let b = &sim.bodies;
    // Degrees of freedom moved by a prescribed velocity: their work is the machine's.
    let driven: Vec<(usize, usize, f64)> = (0..b.len())
        .flat_map(|i| (0..3).map(move |c| (i, c)))
        .filter(|&(i, c)| b.blocked[i].translation(c) && b.vel[i].get(c) != 0.0)
        .map(|(i, c)| (i, c, b.vel[i].get(c)))
        .collect();
    let x0 = b.pos.clone();
    let mut work = 0.0;
    let mut bal = Balance::default();
    let mut csv = format!("{ENERGY_HEADER}\n");
    let mut unstable: Option<String> = None;
    let t0 = Instant::now();
    for k in 0..case.steps {
        let record = k == 0 || (k + 1) % interval == 0 || k + 1 == case.steps;
        let before = if record { Some((sim.bodies.vel.clone(), sim.bodies.ang_vel.clone())) } else { None };
        sim.step();
        if k == 0 {
            case::finish_bonding_step(case, &mut sim)?;
        }
        // The work done in this step (x(n) to x(n+1)); the record at x(n) precedes it.
        let bd = &sim.bodies;
        let mut w_step = 0.0;
        for &(i, c, v) in &driven {
            w_step -= bd.force[i].get(c) * v * sim.settings.dt;
        }
        for l in &sim.loads {
            for c in 0..3 {
                if !bd.blocked[l.body].translation(c) {
                    w_step += l.force.get(c) * bd.vel[l.body].get(c) * sim.settings.dt;
                }
            }
        }
        if let Some((v0, w0)) = before {
            if let Some(blow) = blow_up(&sim) {
                unstable = Some(blow);
                break;
            }
            let e = energies(&sim, &v0, &w0, &x0, case.law.always_use_moment_law);
            let (bal_n, budget) = bal.record(&e, work, work + w_step);
            let _ = writeln!(csv, "{},{:e},{:e},{:e},{work:e},{bal_n:e}", sim.iter(), e.kinetic, e.elastic, e.gravity);
            if e.kinetic_half > KINETIC_GROWTH_LIMIT * budget {
                unstable = Some(format!(
                    "unstable at step {}: kinetic energy {:e} J grew without load past {KINETIC_GROWTH_LIMIT} x the {budget:e} J put in",
                    sim.iter(), e.kinetic_half
                ));
                break;
            }
        }
        work += w_step;
    }
    let wall = t0.elapsed().as_secs_f64();
    let outcome = finish(unstable, &bal, wall, sim.iter(), sim.settings.dt);
    write_atomic(&dir.join("energy.csv"), csv.as_bytes())?;
    write_atomic(&dir.join(RESULT_FILE), serde_json::to_string_pretty(&outcome).unwrap().as_bytes())?;
    Ok(outcome)
}

fn finish(unstable: Option<String>, bal: &Balance, wall: f64, steps: u64, dt: f64) -> EngineOutcome {
    match unstable {
        Some(detail) => {
            let step = detail.strip_prefix("unstable at step ").and_then(|s| s.split(':').next()?.parse().ok());
            EngineOutcome {
                status: "unstable".into(),
                detail,
                energy_balance_error: None,
                energy_lost: None,
                wall_s: wall,
                steps,
                dt,
                unstable_step: step,
            }
        }
        None => {
            let (created, lost) = bal.errors();
            EngineOutcome {
                status: "stable".into(),
                detail: format!("{steps} steps, no blow-up"),
                energy_balance_error: Some(created),
                energy_lost: Some(lost),
                wall_s: wall,
                steps,
                dt,
                unstable_step: None,
            }
        }
    }
}

/// Reads an engine's `hard-result.json` back, checked.
pub fn read_outcome(path: &Path) -> Result<EngineOutcome, DemparError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        DemparError::Engine(format!("{}: missing or unreadable ({e}): the run did not finish", path.display()))
    })?;
    let o: EngineOutcome = serde_json::from_str(&text).map_err(|e| {
        DemparError::Engine(format!("{}: malformed result (truncated or garbled?): {e}", path.display()))
    })?;
    if !matches!(o.status.as_str(), "stable" | "unstable") {
        return Err(DemparError::Engine(format!(
            "{}: status = {:?}: expected \"stable\" or \"unstable\"",
            path.display(),
            o.status
        )));
    }
    if o.status == "stable" && (o.energy_balance_error.is_none() || o.energy_lost.is_none()) {
        return Err(DemparError::Engine(format!("{}: a stable run without its energy balance", path.display())));
    }
    Ok(o)
}

/// Runs a hard case in live YADE into `dir` and reads its result back.
pub fn run_yade(cfg: &YadeConfig, case: &ResolvedCase, dir: &Path) -> Result<EngineOutcome, DemparError> {
    let script = cfg.render(case, dir, Script::Hard)?;
    cfg.run_script(&script, dir)?;
    read_outcome(&dir.join(RESULT_FILE))
}

/// One engine into `dir`, staged: the directory appears whole or not at all.
fn staged(
    dir: &Path,
    f: impl FnOnce(&Path) -> Result<EngineOutcome, DemparError>,
) -> Result<EngineOutcome, DemparError> {
    let stage = StagedDir::begin(dir)?;
    let o = f(&stage.staging)?;
    stage.commit()?;
    Ok(o)
}

/// An engine's failure is reported in its outcome; a failure to write results stops the suite.
fn outcome(r: Result<EngineOutcome, DemparError>) -> Result<EngineOutcome, DemparError> {
    match r {
        Ok(o) => Ok(o),
        Err(e @ DemparError::Output(_)) => Err(e),
        Err(e) => Ok(EngineOutcome::error(&e)),
    }
}

/// Runs the suite (or its quick part) from the case files in `cases_dir`, into `out`, and
/// writes `out/hard-cases.json`. Case files that cannot be read are input errors (exit 2).
pub fn run_suite(
    cfg: &YadeConfig,
    cases_dir: &Path,
    out: &Path,
    quick: bool,
    only: &[String],
    progress: bool,
) -> Result<HardCases, DemparError> {
    for n in only {
        if !SUITE.iter().any(|e| e.name == n) {
            let names: Vec<&str> = SUITE.iter().map(|e| e.name).collect();
            return Err(DemparError::Input(format!("--only {n}: not a hard case (the cases: {})", names.join(", "))));
        }
    }
    let entries: Vec<&SuiteEntry> =
        SUITE.iter().filter(|e| (!quick || e.quick) && (only.is_empty() || only.iter().any(|n| n == e.name))).collect();
    let mut loaded = Vec::new();
    for e in &entries {
        let p = cases_dir.join(format!("{}.json", e.name));
        if !p.is_file() {
            return Err(DemparError::Input(format!("{}: no such case file (the hard-case suite)", p.display())));
        }
        loaded.push(case::load(&p)?);
    }
    fsutil::create_dir_all(out)?;
    // Fail early, before any result is touched, if the output cannot be written at all.
    write_atomic(&out.join(".dempar-write-test"), b"")?;
    let _ = std::fs::remove_file(out.join(".dempar-write-test"));
    let version = cfg.version().ok();
    let mut cases = Vec::new();
    for (e, c) in entries.iter().zip(&loaded) {
        let dir = out.join(&c.name);
        fsutil::create_dir_all(&dir)?;
        if progress {
            eprintln!("hard case {}: running in both engines ...", c.name);
        }
        let (rust, yade) = std::thread::scope(|s| {
            let y = s.spawn(|| staged(&dir.join("yade"), |d| run_yade(cfg, c, d)));
            let r = staged(&dir.join("rust"), |d| run_rust(c, d));
            (r, y.join().unwrap_or_else(|_| Err(DemparError::Engine("YADE runner panicked".into()))))
        });
        // An output failure is not a property of the case: stop, keeping what was written.
        let (rust, yade) = (outcome(rust)?, outcome(yade)?);
        let within = |o: &EngineOutcome| match e.energy_bound {
            None => true,
            Some(b) => {
                o.status != "stable"
                    || (o.energy_balance_error.unwrap_or(f64::INFINITY) <= b
                        && o.energy_lost.unwrap_or(f64::INFINITY) <= b)
            }
        };
        let as_expected = rust.status == e.expected && within(&rust);
        let engines_agree = rust.status == yade.status;
        cases.push(CaseOutcome {
            name: c.name.clone(),
            description: case_description(c),
            tests: e.tests.into(),
            expected: e.expected.into(),
            energy_bound: e.energy_bound,
            spheres: c.spheres.len(),
            rust,
            yade,
            engines_agree,
            as_expected,
        });
    }
    let report = HardCases { yade_version: version, quick, kinetic_growth_limit: KINETIC_GROWTH_LIMIT, cases };
    write_atomic(&out.join("hard-cases.json"), serde_json::to_string_pretty(&report).unwrap().as_bytes())?;
    Ok(report)
}

fn case_description(c: &ResolvedCase) -> String {
    std::fs::read_to_string(&c.source)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["description"].as_str().map(str::to_string))
        .unwrap_or_default()
}

pub fn print_table(r: &HardCases) {
    println!(
        "{:<24} {:<9} {:<9} {:<9} {:<6} {:>11} {:>11} {:>9} {:>9}",
        "case", "expected", "rust", "yade", "agree", "rust E err", "yade E err", "rust s", "yade s"
    );
    let fmt = |x: Option<f64>| x.map(|v| format!("{v:.2e}")).unwrap_or_else(|| "-".into());
    for c in &r.cases {
        println!(
            "{:<24} {:<9} {:<9} {:<9} {:<6} {:>11} {:>11} {:>9.2} {:>9.2}{}",
            c.name,
            c.expected,
            c.rust.status,
            c.yade.status,
            if c.engines_agree { "yes" } else { "NO" },
            fmt(c.rust.energy_balance_error),
            fmt(c.yade.energy_balance_error),
            c.rust.wall_s,
            c.yade.wall_s,
            if c.as_expected { "" } else { "   <- not as expected" }
        );
        for (who, o) in [("rust", &c.rust), ("yade", &c.yade)] {
            if o.status != "stable" {
                println!("    {who}: {}", o.detail.lines().next().unwrap_or(""));
            }
        }
    }
}
