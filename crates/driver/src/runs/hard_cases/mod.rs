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
use crate::fsutil::{self, write_atomic};
use crate::yade::template::py_str;
use crate::yade::{Template, YadeConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The kinetic energy may reach this many times the energy in the case before the run is called
/// unstable. A stable leapfrog step near its limit shows half-step kinetic energies up to
/// 1/(1 - (w dt/2)^2) times the true energy (5.3 at 0.9 of the limit); a blow-up multiplies the
/// energy by more than 5 per step at 1.1 of the limit, so it passes any such bound in a few steps.
pub const KINETIC_GROWTH_LIMIT: f64 = 100.0;

/// The YADE side of a hard case, filled with the limits and headers above.
mod energy;

pub use energy::{blow_up, run_rust};

pub const TEMPLATE: Template = Template {
    name: "hard",
    file: "hard.py.tmpl",
    text: include_str!("../../../../../yade-scripts/hard.py.tmpl"),
    constants: || {
        vec![
            ("KINETIC_GROWTH_LIMIT", format!("{KINETIC_GROWTH_LIMIT:?}")),
            ("ENERGY_HEADER", py_str(ENERGY_HEADER)),
            ("RESULT_FILE", py_str(RESULT_FILE)),
        ]
    },
};

/// What each engine writes beside its energy record.
pub const RESULT_FILE: &str = "hard-result.json";
pub const ENERGY_HEADER: &str = "step,kinetic,elastic,gravity,work,balance";

/// How an engine came through a hard case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HardStatus {
    /// No sign of a blow-up: the energy balance is reported.
    Stable,
    /// A blow-up check stopped it, with what and where.
    Unstable,
    /// The engine failed (YADE missing, crashed, ...).
    Error,
}

impl std::fmt::Display for HardStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            HardStatus::Stable => "stable",
            HardStatus::Unstable => "unstable",
            HardStatus::Error => "error",
        })
    }
}

/// One case of the suite.
#[derive(Debug, Clone, Copy)]
pub struct SuiteEntry {
    /// The case file `<name>.json` in the cases directory.
    pub name: &'static str,
    pub expected: HardStatus,
    /// Part of `--quick` (the CI subset: every expectation kind, a few seconds of YADE each).
    pub quick: bool,
    /// For an undamped elastic case: the bound on `energy_balance_error` and `energy_lost`.
    pub energy_bound: Option<f64>,
    pub tests: &'static str,
}

pub const SUITE: &[SuiteEntry] = &[
    SuiteEntry {
        name: "size-ratio-96",
        expected: HardStatus::Stable,
        quick: false,
        energy_bound: None,
        tests: "size ratio 96 (d_min 0.125 mm, d_max 12 mm): masses over five orders of magnitude, dt set by the smallest sphere",
    },
    SuiteEntry {
        name: "overlap-p125",
        expected: HardStatus::Stable,
        quick: false,
        energy_bound: None,
        tests: "p = 125%: an overlapping start, relaxed and bonded stress-free, then loaded",
    },
    SuiteEntry {
        name: "dt-0.9-critical",
        expected: HardStatus::Stable,
        quick: true,
        energy_bound: Some(1e-9),
        tests: "time step 0.9 x the critical step (PWaveTimeStep, here also the exact leapfrog limit of the pair)",
    },
    SuiteEntry {
        name: "dt-1.1-critical",
        expected: HardStatus::Unstable,
        quick: true,
        energy_bound: None,
        tests: "time step 1.1 x the critical step: must be reported unstable, with no figures",
    },
    SuiteEntry {
        name: "loading-rate-10x",
        expected: HardStatus::Stable,
        quick: false,
        energy_bound: None,
        tests: "loading 10x faster than the quasi-static default, past the peak",
    },
    SuiteEntry {
        name: "zero-cohesion-collapse",
        expected: HardStatus::Stable,
        quick: true,
        energy_bound: None,
        tests: "zero cohesion: a granular column collapsing under gravity, impacts and friction",
    },
    SuiteEntry {
        name: "undamped-pair-1e6",
        expected: HardStatus::Stable,
        quick: false,
        energy_bound: Some(1e-2),
        tests: "an undamped bonded pair over 1,000,000 steps: the energy drift of the scheme",
    },
];

/// One engine's outcome on one case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EngineOutcome {
    pub status: HardStatus,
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
            status: HardStatus::Error,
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
    pub expected: HardStatus,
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
/// Reads an engine's `hard-result.json` back, checked.
pub fn read_outcome(path: &Path) -> Result<EngineOutcome, DemparError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        DemparError::Engine(format!("{}: missing or unreadable ({e}): the run did not finish", path.display()))
    })?;
    let o: EngineOutcome = serde_json::from_str(&text).map_err(|e| {
        DemparError::Engine(format!("{}: malformed result (truncated or garbled?): {e}", path.display()))
    })?;
    if o.status == HardStatus::Error {
        return Err(DemparError::Engine(format!(
            "{}: status = \"error\": expected \"stable\" or \"unstable\"",
            path.display()
        )));
    }
    if o.status == HardStatus::Stable && (o.energy_balance_error.is_none() || o.energy_lost.is_none()) {
        return Err(DemparError::Engine(format!("{}: a stable run without its energy balance", path.display())));
    }
    Ok(o)
}

/// Runs a hard case in live YADE into `dir` and reads its result back.
pub fn run_yade(cfg: &YadeConfig, case: &ResolvedCase, dir: &Path) -> Result<EngineOutcome, DemparError> {
    let script = cfg.render(case, dir, &TEMPLATE)?;
    cfg.run_script(&script, dir)?;
    read_outcome(&dir.join(RESULT_FILE))
}

/// An engine's failure is reported in its outcome; a failure to write results stops the suite.
fn outcome(r: Result<EngineOutcome, DemparError>) -> Result<EngineOutcome, DemparError> {
    match r {
        Ok(o) => Ok(o),
        Err(e @ (DemparError::Output(_) | DemparError::Interrupted { .. })) => Err(e),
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
    if let Some(n) = only.iter().find(|n| quick && !SUITE.iter().any(|e| e.quick && e.name == n.as_str())) {
        let names: Vec<&str> = SUITE.iter().filter(|e| e.quick).map(|e| e.name).collect();
        return Err(DemparError::Input(format!(
            "--only {n}: not in the quick set (--quick runs {}); drop --quick to run it",
            names.join(", ")
        )));
    }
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
            let y = s.spawn(|| super::staged(&dir.join("yade"), |d| run_yade(cfg, c, d)));
            let r = super::staged(&dir.join("rust"), |d| run_rust(c, d));
            (r, y.join().unwrap_or_else(|_| Err(DemparError::Engine("YADE runner panicked".into()))))
        });
        // An output failure is not a property of the case: stop, keeping what was written.
        let (rust, yade) = (outcome(rust)?, outcome(yade)?);
        let within = |o: &EngineOutcome| match e.energy_bound {
            None => true,
            Some(b) => {
                o.status != HardStatus::Stable
                    || (o.energy_balance_error.unwrap_or(f64::INFINITY) <= b
                        && o.energy_lost.unwrap_or(f64::INFINITY) <= b)
            }
        };
        let as_expected = rust.status == e.expected && within(&rust);
        let engines_agree = rust.status == yade.status;
        cases.push(CaseOutcome {
            name: c.name.clone(),
            description: c.description.clone(),
            tests: e.tests.into(),
            expected: e.expected,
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
            if o.status != HardStatus::Stable {
                println!("    {who}: {}", o.detail.lines().next().unwrap_or(""));
            }
        }
    }
}
