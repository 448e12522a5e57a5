//! `dempar bench`: the same specimen, the same steps, in both engines one after the other, timing
//! the stepping only (not YADE's start-up, scene building, or the bonding step 0).

use crate::case::{build, ResolvedCase};
use crate::error::DemparError;
use crate::yade::{Template, YadeConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// The YADE side of a bench: the same scene, stepped by `O.run` and timed.
pub const TEMPLATE: Template = Template {
    name: "bench",
    file: "bench.py.tmpl",
    text: include_str!("../../../../yade-scripts/bench.py.tmpl"),
    constants: Vec::new,
};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EngineBench {
    pub engine: String,
    pub engine_version: String,
    pub threads: u32,
    pub steps: u64,
    pub wall_s: f64,
    pub bodies: usize,
    /// Real interactions at the end of the run.
    pub interactions: usize,
    #[serde(default)]
    pub steps_per_s: f64,
    #[serde(default)]
    pub ns_per_interaction_step: f64,
    /// Process CPU time of the stepping (all threads), less sensitive than the wall time to
    /// other load on the machine.
    #[serde(default)]
    pub cpu_s: f64,
    /// FNV-1a of every body's position, velocity and angular velocity bits at the end (ours only):
    /// equal digests mean bit-identical runs.
    #[serde(skip)]
    pub state_digest: u64,
    /// How many times our collider ran during the timed steps (ours only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collider_runs: Option<u64>,
    /// How many threads computed parts of the contact passes (ours only): measured, where
    /// `threads` is what was asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads_seen: Option<u32>,
}

impl EngineBench {
    fn finish(mut self) -> Self {
        self.steps_per_s = self.steps as f64 / self.wall_s.max(1e-12);
        self.ns_per_interaction_step = self.wall_s * 1e9 / (self.steps as f64 * self.interactions.max(1) as f64);
        self
    }
}

#[derive(Debug, Serialize)]
pub struct Bench {
    pub case: String,
    pub rust: EngineBench,
    pub yade: EngineBench,
    /// Our steps per second over YADE's, same machine, same run.
    pub ratio_steps_per_s: f64,
    /// The same ratio from CPU times (YADE's over ours): less sensitive to other load.
    pub ratio_cpu: f64,
    /// With `--savings`: what each stage our engine skips is worth, measured by running again
    /// without that one saving.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub savings: Vec<Saving>,
    /// With `--repeat N` (N > 1): every pair, in the order run; `rust`, `yade` and the ratios
    /// above are the pair of median ratio.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pairs: Vec<Pair>,
    /// With `--repeat N` (N > 1): the smallest and largest of the pairs' ratios.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_spread: Option<Spread>,
}

/// One pair of a repeated bench: ours, then YADE, one after the other.
#[derive(Debug, Clone, Serialize)]
pub struct Pair {
    pub rust_steps_per_s: f64,
    pub yade_steps_per_s: f64,
    pub rust_cpu_s: f64,
    pub yade_cpu_s: f64,
    pub ratio_steps_per_s: f64,
    pub ratio_cpu: f64,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    pub min: f64,
    pub max: f64,
}

/// The stages our engine can skip when a scene does not need them.
#[derive(Debug, Clone, Copy)]
pub struct Stages {
    /// The planar kernel on a one-layer scene (out-of-plane components not computed).
    pub planar_kernel: bool,
    /// No orientation integration when nothing reads orientations (no moment law).
    pub skip_orientations: bool,
    /// The collider run only when a body has moved by more than the Verlet distance (YADE's
    /// `verletDist`); without it, every step (`verletDist = 0`), with exact bounding boxes.
    pub collider_skip: bool,
}

impl Stages {
    pub const ALL_SAVINGS: Stages = Stages { planar_kernel: true, skip_orientations: true, collider_skip: true };
}

#[derive(Debug, Serialize)]
pub struct Saving {
    pub stage: String,
    /// Our steps per second with every saving, and without this one.
    pub steps_per_s_with: f64,
    pub steps_per_s_without: f64,
    pub speedup: f64,
    /// Our collider's runs during the steps without this saving (with it: `rust.collider_runs`).
    pub collider_runs_without: Option<u64>,
    /// Whether the run without it ended in the same state, bit for bit: it must for the
    /// planar kernel and the orientation skip; the collider run every step finds the same
    /// contacts, but where new ones come within reach it may store them in another order, and
    /// the forces' sums follow that order.
    pub same_result: bool,
}

pub fn bench_rust(case: &ResolvedCase, steps: u64, threads: usize) -> Result<EngineBench, DemparError> {
    bench_rust_with(case, steps, threads, Stages::ALL_SAVINGS)
}

pub fn bench_rust_with(
    case: &ResolvedCase,
    steps: u64,
    threads: usize,
    stages: Stages,
) -> Result<EngineBench, DemparError> {
    let mut sim = build::build(case);
    sim.set_threads(threads).map_err(|e| DemparError::Engine(format!("--threads {threads}: {e}")))?;
    // Without the moment law nothing reads orientations, and the bench records none.
    sim.settings.integrate_orientations = !stages.skip_orientations;
    sim.settings.planar_kernel = stages.planar_kernel;
    if !stages.collider_skip {
        sim.settings.verlet_dist = 0.0;
    }
    build::bonding_step(case, &mut sim)?;
    // A blown-up scene is not a speed: `run` stops on it with exit 3, and so does the bench,
    // before timing a step above the contacts' stability limit, or after a blow-up.
    let unstable = |b: dempar_engine::stability::BlowUp| {
        DemparError::Unstable(format!("{}: our engine went {b} in the bench; nothing was timed", case.name))
    };
    if let Some(b) = dempar_engine::stability::check_time_step(&sim) {
        return Err(unstable(b));
    }
    let runs0 = sim.collider().runs;
    let (t0, c0) = (Instant::now(), process_cpu_s());
    sim.run(steps);
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), process_cpu_s() - c0);
    if let Some(b) = dempar_engine::stability::check_blow_up(&sim) {
        return Err(unstable(b));
    }
    Ok(EngineBench {
        engine: "rust".into(),
        engine_version: format!("dempar-engine {}", crate::ENGINE_VERSION),
        threads: sim.threads() as u32,
        steps,
        wall_s: wall,
        bodies: sim.bodies().len(),
        interactions: sim.interactions().count_real(),
        steps_per_s: 0.0,
        ns_per_interaction_step: 0.0,
        cpu_s: cpu,
        state_digest: state_digest(&sim),
        collider_runs: Some(sim.collider().runs - runs0),
        threads_seen: Some(sim.threads_seen() as u32),
    }
    .finish())
}

/// CPU time of this process so far (all threads), in seconds.
pub fn process_cpu_s() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

pub fn state_digest(sim: &dempar_engine::Simulation) -> u64 {
    let b = sim.bodies();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for v in b.pos.iter().chain(&b.vel).chain(&b.ang_vel) {
        for x in v.to_array() {
            h = (h ^ x.to_bits()).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

pub fn bench_yade(cfg: &YadeConfig, case: &ResolvedCase, steps: u64, dir: &Path) -> Result<EngineBench, DemparError> {
    crate::fsutil::create_dir_all(dir)?;
    let mut c = case.clone();
    c.bench_steps = Some(steps);
    let script = cfg.render(&c, dir, &TEMPLATE)?;
    cfg.run_script(&script, dir)?;
    let p = dir.join("bench-meta.json");
    let text = std::fs::read_to_string(&p)
        .map_err(|e| DemparError::Engine(format!("{}: {e}: the YADE bench did not finish", p.display())))?;
    let b: EngineBench =
        serde_json::from_str(&text).map_err(|e| DemparError::Engine(format!("{}: malformed: {e}", p.display())))?;
    Ok(b.finish())
}

/// Each saving our engine makes, measured by turning it off alone.
pub fn savings(
    case: &ResolvedCase,
    steps: u64,
    threads: usize,
    with: &EngineBench,
) -> Result<Vec<Saving>, DemparError> {
    let all = Stages::ALL_SAVINGS;
    let mut out = Vec::new();
    for (stage, without) in [
        ("planar kernel (one-layer scene)", Stages { planar_kernel: false, ..all }),
        ("no orientation integration (no moment law)", Stages { skip_orientations: false, ..all }),
        ("collider skip (Verlet distance)", Stages { collider_skip: false, ..all }),
    ] {
        let b = bench_rust_with(case, steps, threads, without)?;
        out.push(Saving {
            stage: stage.into(),
            steps_per_s_with: with.steps_per_s,
            steps_per_s_without: b.steps_per_s,
            speedup: with.steps_per_s / b.steps_per_s,
            collider_runs_without: b.collider_runs,
            same_result: b.state_digest == with.state_digest,
        });
    }
    Ok(out)
}

/// Ours on `threads` threads, then YADE with `-j threads`; `repeat` (odd) such pairs, in turn,
/// so that a machine whose speed drifts meets both engines alike, and the pair of median ratio
/// reported (each pair's YADE files in `out/yade`, or `out/yade-<i>` when repeated). The
/// savings, if asked for, are measured in the first pair only.
#[allow(clippy::too_many_arguments)]
pub fn bench(
    cfg: &YadeConfig,
    case: &ResolvedCase,
    steps: u64,
    threads: u32,
    with_savings: bool,
    repeat: u32,
    out: &Path,
    progress: bool,
) -> Result<Bench, DemparError> {
    assert!(repeat % 2 == 1, "an odd count of pairs");
    let cfg = YadeConfig { threads, ..cfg.clone() };
    let (mut runs, mut pairs) = (Vec::new(), Vec::new());
    let mut savings_found = Vec::new();
    for i in 1..=repeat {
        let rust = bench_rust(case, steps, threads as usize)?;
        if with_savings && i == 1 {
            savings_found = savings(case, steps, threads as usize, &rust)?;
        }
        let dir = if repeat == 1 { out.join("yade") } else { out.join(format!("yade-{i}")) };
        let yade = bench_yade(&cfg, case, steps, &dir)?;
        let pair = Pair {
            rust_steps_per_s: rust.steps_per_s,
            yade_steps_per_s: yade.steps_per_s,
            rust_cpu_s: rust.cpu_s,
            yade_cpu_s: yade.cpu_s,
            ratio_steps_per_s: rust.steps_per_s / yade.steps_per_s,
            ratio_cpu: if rust.cpu_s > 0.0 && yade.cpu_s > 0.0 { yade.cpu_s / rust.cpu_s } else { f64::NAN },
        };
        if progress && repeat > 1 {
            eprintln!(
                "bench pair {i} of {repeat}: ours {:.1} steps/s, YADE {:.1}: ratio {:.2}",
                pair.rust_steps_per_s, pair.yade_steps_per_s, pair.ratio_steps_per_s
            );
        }
        runs.push((rust, yade));
        pairs.push(pair);
    }
    let mut order: Vec<usize> = (0..pairs.len()).collect();
    order.sort_by(|&a, &b| pairs[a].ratio_steps_per_s.total_cmp(&pairs[b].ratio_steps_per_s));
    let median = order[order.len() / 2];
    let spread = (repeat > 1).then(|| Spread {
        min: pairs[order[0]].ratio_steps_per_s,
        max: pairs[order[order.len() - 1]].ratio_steps_per_s,
    });
    let (rust, yade) = runs.swap_remove(median);
    let b = Bench {
        case: case.name.clone(),
        ratio_steps_per_s: pairs[median].ratio_steps_per_s,
        ratio_cpu: pairs[median].ratio_cpu,
        rust,
        yade,
        savings: savings_found,
        pairs: if repeat > 1 { pairs } else { Vec::new() },
        ratio_spread: spread,
    };
    crate::fsutil::write_atomic(&out.join("bench.json"), serde_json::to_string_pretty(&b).unwrap().as_bytes())?;
    Ok(b)
}
