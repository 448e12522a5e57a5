//! The command line: `dempar <verb> [CASE...] --out DIR`, as clap types. `main` runs them.

use crate::results::Engine;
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
        #[command(flatten)]
        yade_args: YadeArgs,
    },
    /// Run a loading case at several settings of one parameter (dt_factor, damping or d_min), in
    /// our engine and optionally YADE, each against a fine-step YADE reference; writes
    /// DIR/sweep.json, DIR/sweep.csv and the Pareto plot DIR/pareto.svg.
    Sweep {
        case: PathBuf,
        /// NAME=V1,V2,... with NAME dt_factor (time_step.p_wave_factor), damping or d_min
        /// (specimen.generate.d_min, m).
        #[arg(long)]
        param: String,
        #[arg(long)]
        out: PathBuf,
        /// rust, yade or rust,yade.
        #[arg(long, default_value = "rust")]
        engines: String,
        /// The reference's dt_factor (default: the smallest of a dt_factor list, else 0.1).
        #[arg(long)]
        reference_dt_factor: Option<f64>,
        /// Print sweep.json instead of a table.
        #[arg(long)]
        json: bool,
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
        #[arg(long)]
        steps: u64,
        /// Our engine's threads, and YADE's -j.
        #[arg(long, default_value_t = 1)]
        threads: u32,
        /// Also run our engine without each of its stage savings, to measure what each is worth.
        #[arg(long)]
        savings: bool,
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
        #[arg(required = true)]
        cases: Vec<PathBuf>,
        /// Where the recorded YADE references are written.
        #[arg(long, default_value = "fixtures/reference")]
        references: PathBuf,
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
        #[command(flatten)]
        yade_args: YadeArgs,
    },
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
