//! The command line: `dempar <verb> [CASE...] --out DIR`, as clap types. `main` runs them.

use crate::case::schema::RelaxationEntry;
use crate::results::Engine;
use crate::runs::matrix::Backend;
use crate::runs::validate::YadeMode;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "dempar", version, about = "Cross-validate a DEM engine against YADE 2023.02a")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Cmd,
}

#[derive(clap::Args, Clone)]
pub struct YadeArgs {
    /// Seconds YADE may run for one case before it is killed.
    #[arg(long, default_value_t = 600.0)]
    pub yade_timeout: f64,
    /// Directory holding parity.py.tmpl (default: the template built into dempar).
    #[arg(long)]
    pub yade_scripts: Option<PathBuf>,
}

/// Where the runs of `matrix`, `paper` and `sweep` go: here, or to Slurm as one job array, with
/// what a cluster needs passed through to sbatch.
#[derive(clap::Args, Debug, Clone)]
pub struct RunnerArgs {
    #[arg(long, value_enum, default_value_t = Backend::Local)]
    pub backend: Backend,
    /// Jobs at a time on the local backend (default: the number of cores; for `sweep` 1: a
    /// sweep measures wall times, and runs side by side share the cores and memory bandwidth).
    #[arg(long, value_parser = at_least_one_job)]
    pub jobs: Option<usize>,
    /// Our engine's threads in each job (the results are the same on any number; YADE -j1).
    /// On Slurm, also the task's --cpus-per-task.
    #[arg(long, default_value_t = 1, value_parser = at_least_one_thread)]
    pub threads: usize,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm account.
    #[arg(long)]
    pub account: Option<String>,
    /// Minutes per task (default: from the jobs' steps and interactions), 1 to 527040 (a year).
    #[arg(long, value_parser = minutes_per_task)]
    pub time_limit: Option<u64>,
    /// Memory per task, as sbatch takes it (e.g. 4G).
    #[arg(long)]
    pub mem: Option<String>,
    /// At most this many array tasks at once.
    #[arg(long, value_parser = at_least_one_task)]
    pub max_parallel: Option<usize>,
    /// A further sbatch argument (repeatable), passed as it is.
    #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// Slurm --wait gives up (exit 3; the tasks stay queued) once every remaining task has been
    /// held or unable to start (node down or drained, partition down, ...) for this long.
    #[arg(long, default_value_t = 300)]
    pub stuck_after: u64,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Run each case in both engines and compare them step by step; writes DIR/verdict.json.
    Validate {
        /// Case files, or directories of *.json case files.
        #[arg(required = true)]
        cases: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value_t = YadeMode::Auto)]
        yade: YadeMode,
        /// Print the verdict as JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// A `dempar sweep` output directory: its Pareto plot and table go into the report.
        #[arg(long)]
        sweep: Option<PathBuf>,
        /// Where recorded YADE references live (for --yade recorded|auto).
        #[arg(long, default_value = "fixtures/reference")]
        references: PathBuf,
        /// Refuse a case whose files would be larger than this (bytes, per engine).
        #[arg(long, default_value_t = crate::runs::MAX_OUTPUT, value_parser = byte_limit)]
        max_output: f64,
        /// Our engine's threads (the results are the same on any number; YADE -j1).
        #[arg(long, default_value_t = 1, value_parser = at_least_one_thread)]
        threads: usize,
        /// Cases at a time, each with YADE on one thread (default: the number of cores); the
        /// verdict is the same, in the cases' order.
        #[arg(long, value_parser = at_least_one_job)]
        jobs: Option<usize>,
        /// With live YADE: also record each YADE run as its case's reference in DIR, as
        /// `refresh-references --references DIR` would, without running YADE a second time.
        #[arg(long, value_name = "DIR")]
        record_references: Option<PathBuf>,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// Run a loading case at several settings of one parameter (dt_factor, damping, d_min, strain_rate or
    /// target_dt_factor), in our engine and optionally YADE, each against a fine-step YADE reference (for
    /// target_dt_factor: the case's own step with the nominal masses); writes
    /// DIR/sweep.json, DIR/sweep.csv and the Pareto plot DIR/pareto.svg.
    Sweep {
        case: PathBuf,
        /// NAME=V1,V2,... with NAME dt_factor (time_step.p_wave_factor), damping, d_min
        /// (specimen.generate.d_min, m), strain_rate (loading.strain_rate, 1/s) or target_dt_factor
        /// (density scaling's targetDt over PWaveTimeStep; 0: off).
        #[arg(long)]
        param: String,
        #[arg(long)]
        out: PathBuf,
        /// rust, yade or rust,yade.
        #[arg(long, default_value = "rust")]
        engines: String,
        /// The reference's dt_factor (default: the smallest of a dt_factor list; the case's for a strain_rate sweep; else 0.1).
        #[arg(long)]
        reference_dt_factor: Option<f64>,
        /// Recorded YADE references (e.g. fixtures/reference): when one was recorded of exactly the
        /// reference's case (its hash), it is read instead of run; otherwise YADE runs it.
        #[arg(long, value_name = "DIR")]
        reference_from: Option<PathBuf>,
        /// Print sweep.json instead of a table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        runner: RunnerArgs,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// Build a case's specimen and write specimen.csv (+ .json sidecar), bonds.csv and
    /// specimen.txt (YADE's `x y z r`) to DIR.
    Specimen {
        case: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Build the specimen of each case and print sphere counts and coordination numbers beside
    /// the paper's; writes OUT/specimen-table.json.
    SpecimenTable {
        #[arg(required = true)]
        cases: Vec<PathBuf>,
        /// Pack every generated specimen with this relaxation instead of its own (legacy, jam).
        #[arg(long, value_enum)]
        relaxation: Option<RelaxationEntry>,
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Time the same specimen and steps in both engines, one after the other (stepping only:
    /// not start-up, specimen loading or the bonding step); writes DIR/bench.json with the ratio
    /// of steps per second.
    Bench {
        case: PathBuf,
        /// Steps to time (the stepping only); not with --end-to-end.
        #[arg(long, required_unless_present = "end_to_end", conflicts_with = "end_to_end")]
        steps: Option<u64>,
        /// Time a loading case whole, to its stop, in both engines (wall, CPU, peak memory).
        #[arg(long)]
        end_to_end: bool,
        /// Our engine's threads, and YADE's -j.
        #[arg(long, default_value_t = 1)]
        threads: u32,
        /// Also run our engine without each of its stage savings, to measure what each is worth.
        #[arg(long)]
        savings: bool,
        /// Time N pairs (ours, then YADE), alternating, and report the pair of median ratio with
        /// every pair and the spread (N odd, so that the median is one pair's); not with
        /// --end-to-end.
        #[arg(long, default_value_t = 1, conflicts_with = "end_to_end")]
        repeat: u32,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// The stepping bench of each case in turn (one grading at several sizes, say), both engines:
    /// the cost per contact-step against the spheres in DIR/series.json, series.csv and series.svg.
    BenchSeries {
        /// Case files or directories, in the order of the table (the first is the ratios' base).
        #[arg(required = true)]
        cases: Vec<PathBuf>,
        /// Steps to time in each case (the stepping only).
        #[arg(long)]
        steps: u64,
        /// Our engine's threads, and YADE's -j.
        #[arg(long, default_value_t = 1)]
        threads: u32,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// Re-run each case in live YADE and record its results as the reference (with YADE's
    /// version and the case's hash); prints what changed.
    RefreshReferences {
        /// Case files or directories (run again in YADE); none with --from-matrix.
        cases: Vec<PathBuf>,
        /// Record the YADE results of this finished matrix instead of running YADE again.
        #[arg(long)]
        from_matrix: Option<PathBuf>,
        /// Where the recorded YADE references are written.
        #[arg(long, default_value = "fixtures/reference")]
        references: PathBuf,
        /// YADE runs at a time, each on one thread (default: the number of cores).
        #[arg(long)]
        jobs: Option<usize>,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// Run one case in one engine into DIR: its loading test (curve.csv, events.csv, snapshots/,
    /// summary.json) when it has one, else its per-step trace.
    Run {
        case: PathBuf,
        #[arg(long, value_enum)]
        engine: Engine,
        #[arg(long)]
        out: PathBuf,
        /// No progress lines.
        #[arg(long)]
        quiet: bool,
        /// Our engine's threads (the results are the same on any number).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Refuse a run whose files would be larger than this (bytes).
        #[arg(long, default_value_t = crate::runs::MAX_OUTPUT, value_parser = byte_limit)]
        max_output: f64,
        /// Our engine: at these steps, drop what YADE's O.save/O.load drops (the potential
        /// interactions, the collider's sorted state), to compare with a YADE run that resumed
        /// from its checkpoints there (its meta.json's `resumed`).
        #[arg(long, value_delimiter = ',', value_name = "STEP,...")]
        as_yade_resumed_at: Vec<u64>,
        /// Our engine: at these record points, keep the state in DIR/states/STEP.cbor (the run
        /// goes on), for `dempar window --from` (YADE continuing from it).
        #[arg(long, value_delimiter = ',', value_name = "STEP,...")]
        save_state_at: Vec<u64>,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// YADE parity for a stretch of a loading run: from our engine's state at a record point
    /// (--from one of our loading checkpoints, or --at a step, run to from step 0), both engines
    /// go on for --steps steps (YADE from a scene generated from that state) and are compared
    /// step by step (DIR/verdict.json: the first step and quantity that differ).
    Window {
        case: PathBuf,
        /// The step to start at (a multiple of the case's record_interval).
        #[arg(long)]
        at: Option<u64>,
        /// Our loading checkpoint to start from (a run's `checkpoint/ours.cbor`).
        #[arg(long)]
        from: Option<PathBuf>,
        #[arg(long)]
        steps: u64,
        #[arg(long)]
        out: PathBuf,
        /// A check of the check: one ulp more on the largest shear-force component in YADE's
        /// copy of the state; the window must then differ (exit 1).
        #[arg(long)]
        perturb_shear: bool,
        /// Our engine's threads (the results are the same on any number).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        #[arg(long)]
        quiet: bool,
        #[arg(long)]
        json: bool,
        /// YADE's side from a recorded window (DIR/CASE/STEP, made by --record-into) instead of
        /// a live run: ours is checked against it with no YADE.
        #[arg(long)]
        recorded: Option<PathBuf>,
        /// Record YADE's side and the verdict under DIR (DIR/CASE/STEP/), e.g.
        /// fixtures/reference/windows, which `dempar paper` reads.
        #[arg(long)]
        record_into: Option<PathBuf>,
        /// Run nothing: judge the window already in --out again (with --record-into, record it).
        #[arg(long)]
        rejudge: bool,
        /// After this step both engines write dump.csv (every sphere's force, torque, velocity,
        /// angular velocity and position): the verdict names the first body that differs.
        #[arg(long)]
        dump_at: Option<u64>,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// Run every case x engine x parameter value as one job, here (`--backend local`, N at a
    /// time) or as one Slurm job array (`--backend slurm`); jobs whose results exist with the
    /// same inputs are skipped. Once all have ended, writes DIR/verdict.json and report.html.
    Matrix {
        /// Case files, or directories of *.json case files.
        #[arg(required = true)]
        cases: Vec<PathBuf>,
        /// rust, yade or rust,yade.
        #[arg(long, default_value = "rust,yade")]
        engines: String,
        /// NAME=V1,V2,... (dt_factor, damping, d_min, strain_rate, target_dt_factor or seed; a sweep takes all but seed); repeat for a product of settings.
        #[arg(long)]
        param: Vec<String>,
        /// Slurm: follow the array until every task has ended, then build the verdict.
        #[arg(long)]
        wait: bool,
        /// Run again the jobs that failed (they are listed, with their logs' ends, and skipped
        /// otherwise).
        #[arg(long)]
        rerun_failed: bool,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        runner: RunnerArgs,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// The paper's loading tests (default fixtures/cases/paper) in our engine and in YADE (live,
    /// through the matrix, or recorded): DIR/paper.json (rows, the paper's trends, the engines'
    /// agreement) and DIR/report.html (its Figures 3-10).
    Paper {
        cases: Vec<PathBuf>,
        /// rust, yade or rust,yade.
        #[arg(long, default_value = "rust,yade")]
        engines: String,
        #[arg(long, value_enum, default_value_t = YadeMode::Auto)]
        yade: YadeMode,
        /// Only these cases (repeatable).
        #[arg(long)]
        only: Vec<String>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
        /// Where the recorded YADE references of the paper's cases live.
        #[arg(long, default_value = "fixtures/reference/paper")]
        references: PathBuf,
        /// Where the recorded YADE windows of the paper's cases live (`dempar window
        /// --record-into`): a case with no reference but windows says so.
        #[arg(long, default_value = "fixtures/reference/windows")]
        windows: PathBuf,
        /// Specimens per case in our engine: the case's own (the one YADE's parity is of) and
        /// N - 1 more with the next seeds; the claims are judged on their mean and spread.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=100))]
        seeds: u16,
        #[command(flatten)]
        runner: RunnerArgs,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// Two stress-strain curves compared by the loading metrics (peak, strain at peak, modulus,
    /// curve distances), B the reference: each a dempar run directory, its curve.csv, or a CSV
    /// of your own (comma- or whitespace-separated, YADE's saveDataTxt too); writes
    /// DIR/compare.json and DIR/overlay.svg.
    Compare {
        a: PathBuf,
        b: PathBuf,
        /// For CSVs of your own: strain=COL,stress=COL[,strain_scale=F,stress_scale=F], or a
        /// JSON file with those keys (default: columns named strain and stress, in dempar's units).
        #[arg(long)]
        columns: Option<String>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Print the table of every case-file field (type, default, unit, YADE attribute),
    /// generated from the schema (docs/case-fields.md is this output).
    CaseFields,
    /// One job of a matrix (what a Slurm array task runs): `matrix-task DIR INDEX`.
    #[command(hide = true)]
    MatrixTask { dir: PathBuf, index: usize },
    /// Run the numerically hard cases (fixtures/cases/hard) in both engines, each judged stable
    /// or unstable by the same checks, with its energy balance; writes DIR/hard-cases.json.
    HardCases {
        #[arg(long)]
        out: PathBuf,
        /// The directory holding the suite's case files.
        #[arg(long, default_value = "fixtures/cases/hard")]
        cases: PathBuf,
        /// Only the quick subset (every expectation kind, for CI).
        #[arg(long)]
        quick: bool,
        /// Only this case (repeatable).
        #[arg(long)]
        only: Vec<String>,
        /// Print hard-cases.json instead of a table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        yade_args: YadeArgs,
    },
}

impl RunnerArgs {
    /// The matrix options these give, with `default_jobs` when --jobs is not given.
    pub fn options(
        &self,
        default_jobs: usize,
        wait: bool,
        rerun_failed: bool,
        progress: bool,
    ) -> crate::runs::matrix::Options {
        crate::runs::matrix::Options {
            backend: self.backend,
            jobs: self.jobs.unwrap_or(default_jobs).max(1),
            wait,
            rerun_failed,
            slurm: crate::runs::matrix::slurm::SlurmOptions {
                partition: self.partition.clone(),
                account: self.account.clone(),
                time_limit_min: self.time_limit,
                mem: self.mem.clone(),
                extra: self.sbatch_args.clone(),
                max_parallel: self.max_parallel,
                stuck_after_s: Some(self.stuck_after),
            },
            progress,
            verdict: true,
            threads: self.threads,
        }
    }
}

/// A whole number from 1 of `what` (clap exits 2 with the message): 0 is not "one" or "no
/// limit", it is refused.
fn at_least_one(s: &str, what: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err(format!("expected at least one {what}")),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("{e}: expected a whole number of {what}s, at least 1")),
    }
}

fn at_least_one_job(s: &str) -> Result<usize, String> {
    at_least_one(s, "job")
}

fn at_least_one_task(s: &str) -> Result<usize, String> {
    at_least_one(s, "task")
}

/// `--time-limit`: minutes from 1 to a year (sbatch reads 0 and huge values as no limit).
fn minutes_per_task(s: &str) -> Result<u64, String> {
    match s.parse::<u64>() {
        Ok(m) if (1..=527_040).contains(&m) => Ok(m),
        Ok(m) => Err(format!("{m} min: expected minutes from 1 to 527040 (a year)")),
        Err(e) => Err(format!("{e}: expected whole minutes from 1 to 527040")),
    }
}

/// `--max-output`: bytes above 0 (`inf` for no limit); NaN is refused, not read as no limit.
fn byte_limit(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(b) if b > 0.0 => Ok(b),
        Ok(b) => Err(format!("{b}: expected a number of bytes above 0 (inf for no limit)")),
        Err(e) => Err(format!("{e}: expected a number of bytes")),
    }
}

/// `--threads N` of the runners: a whole number from 1 (clap exits 2 with this message).
fn at_least_one_thread(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("expected at least one thread".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("{e}: expected a whole number of threads, at least 1")),
    }
}

/// This machine's cores: the local backend's default jobs at a time.
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}
