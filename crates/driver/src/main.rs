//! `dempar`: run DEM cases in dempar's engine and in YADE 2023.02a, and compare them.

use clap::{Parser, Subcommand};
use dempar::error::DemparError;
use dempar::validate::{self, YadeMode};
use dempar::yade::YadeConfig;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(name = "dempar", version, about = "Cross-validate a DEM engine against YADE 2023.02a")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(clap::Args, Clone)]
struct YadeArgs {
    /// Where recorded YADE references live (for --yade recorded|auto and refresh-references).
    #[arg(long, default_value = "fixtures/reference")]
    references: PathBuf,
    /// Seconds YADE may run for one case before it is killed.
    #[arg(long, default_value_t = 600.0)]
    yade_timeout: f64,
    /// Directory holding parity.py.tmpl (default: the template built into dempar).
    #[arg(long)]
    yade_scripts: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Cmd {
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

#[derive(Clone, Copy, clap::ValueEnum)]
enum Engine {
    Rust,
    Yade,
}

fn yade_config(a: &YadeArgs) -> Result<YadeConfig, DemparError> {
    if !(a.yade_timeout.is_finite() && a.yade_timeout > 0.0) {
        return Err(DemparError::Input(format!(
            "--yade-timeout = {}: expected a positive number of seconds",
            a.yade_timeout
        )));
    }
    Ok(YadeConfig::from_env(Duration::from_secs_f64(a.yade_timeout), a.yade_scripts.clone()))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Cmd::Validate { cases, out, yade, json, sweep, yade_args } => yade_config(&yade_args).and_then(|cfg| {
            let (verdict, engine_failed) =
                validate::validate(&cases, &out, yade, &cfg, &yade_args.references, sweep.as_deref())?;
            if json {
                println!("{}", serde_json::to_string_pretty(&verdict).unwrap());
            } else {
                validate::print_table(&verdict);
                println!("verdict: {}", out.join("verdict.json").display());
                println!("report: {}", out.join("report.html").display());
            }
            Ok(if engine_failed {
                3
            } else if verdict.pass {
                0
            } else {
                1
            })
        }),
        Cmd::Sweep { case, param, out, engines, reference_dt_factor, json, yade_args } => {
            yade_config(&yade_args).and_then(|mut cfg| {
                let spec = dempar::sweep::parse_param(&param)?;
                let engines = dempar::sweep::parse_engines(&engines)?;
                cfg.progress = !json;
                let req = dempar::sweep::Request { case: &case, spec, engines, reference_dt_factor, out: &out };
                let sw = dempar::sweep::sweep(&cfg, req)?;
                if json {
                    println!("{}", serde_json::to_string_pretty(&sw).unwrap());
                } else {
                    dempar::sweep::print_table(&sw);
                    println!("sweep: {}", out.join("sweep.json").display());
                    println!("Pareto plot: {}", out.join("pareto.svg").display());
                }
                Ok(if sw.pass() { 0 } else { 1 })
            })
        }
        Cmd::Specimen { case, out } => dempar::table::write_specimen(&case, &out).map(|b| {
            println!(
                "{}: {} spheres, {} bonds (coordination {:.2}), built in {:.2} s",
                out.display(),
                b.specimen.len(),
                b.bonds.len(),
                dempar::specimen::coordination(&b),
                b.seconds
            );
            0
        }),
        Cmd::SpecimenTable { cases, out, json } => dempar::table::specimen_table(&cases).and_then(|t| {
            let text = serde_json::to_string_pretty(&t).unwrap();
            if let Some(o) = &out {
                dempar::fsutil::create_dir_all(o)?;
                dempar::fsutil::write_atomic(&o.join("specimen-table.json"), text.as_bytes())?;
            }
            if json {
                println!("{text}");
            } else {
                dempar::table::print_table(&t);
            }
            Ok(0)
        }),
        Cmd::Bench { case, steps, threads, savings, out, json, yade_args } => yade_config(&yade_args).and_then(|cfg| {
            if threads == 0 {
                return Err(DemparError::Input("--threads 0: expected at least one thread".into()));
            }
            if steps == 0 {
                return Err(DemparError::Input("--steps 0: expected at least one step".into()));
            }
            let c = dempar::case::load(&case)?;
            dempar::fsutil::create_dir_all(&out)?;
            let b = dempar::bench::bench(&cfg, &c, steps, threads, savings, &out)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b).unwrap());
            } else {
                for e in [&b.rust, &b.yade] {
                    println!(
                        "{:<5} {} threads, {} bodies, {} interactions: {:.1} steps/s, {:.1} ns per interaction-step ({:.2} s)",
                        e.engine, e.threads, e.bodies, e.interactions, e.steps_per_s, e.ns_per_interaction_step, e.wall_s
                    );
                }
                println!(
                    "ratio of steps per second, ours over YADE's: {:.2} (from CPU times: {:.2})",
                    b.ratio_steps_per_s, b.ratio_cpu
                );
                for s in &b.savings {
                    println!(
                        "saving: {}: {:.2}x ({:.1} steps/s with it, {:.1} without){}",
                        s.stage,
                        s.speedup,
                        s.steps_per_s_with,
                        s.steps_per_s_without,
                        if s.same_result { "" } else { "  RESULTS DIFFER" }
                    );
                }
            }
            Ok(0)
        }),
        Cmd::RefreshReferences { cases, yade_args } => yade_config(&yade_args).and_then(|mut cfg| {
            cfg.progress = true;
            let version = cfg.version()?;
            let files = validate::collect_cases(&cases)?;
            let work = tempfile::tempdir().map_err(|e| DemparError::Output(format!("temporary directory: {e}")))?;
            for f in files {
                let c = dempar::case::load(&f)?;
                let before = dempar::references::find(&c, &yade_args.references).ok();
                let d = work.path().join(&c.name);
                validate::run_yade(&cfg, &c, &d)?;
                let old_summary = before.as_ref().and_then(|(dir, _)| std::fs::read_to_string(dir.join("summary.json")).ok());
                let old_digests = before.as_ref().and_then(|(dir, _)| {
                    let t = std::fs::read_to_string(dir.join("trace-digests.json")).ok()?;
                    serde_json::from_str::<dempar::references::ParityReference>(&t).ok().map(|r| r.digests)
                });
                let dir = dempar::references::record(&c, &d, &yade_args.references, &version)?;
                let change = match (&before, old_summary) {
                    (None, _) => "new (or was stale)".to_string(),
                    (Some(_), Some(old)) => {
                        let new = std::fs::read_to_string(dir.join("summary.json")).unwrap_or_default();
                        let peak = |t: &str| serde_json::from_str::<serde_json::Value>(t).ok().and_then(|v| v["peak_stress"].as_f64());
                        match (peak(&old), peak(&new)) {
                            (Some(a), Some(b)) if a == b => "unchanged".to_string(),
                            (Some(a), Some(b)) => format!("peak stress {a:.6e} -> {b:.6e} Pa"),
                            _ => "rewritten".to_string(),
                        }
                    }
                    (Some((dir0, _)), None) => {
                        let digests = |d: &std::path::Path| -> Option<Vec<(u64, String)>> {
                            let t = std::fs::read_to_string(d.join("trace-digests.json")).ok()?;
                            serde_json::from_str::<dempar::references::ParityReference>(&t).ok().map(|r| r.digests)
                        };
                        match (old_digests.as_ref(), digests(&dir)) {
                            (Some(a), Some(b)) if *a == b => "unchanged".to_string(),
                            (Some(a), Some(b)) => match a.iter().zip(&b).position(|(x, y)| x != y) {
                                Some(k) => format!("trace differs from step {}", b[k].0),
                                None => format!("{} recorded steps, were {}", b.len(), a.len()),
                            },
                            _ => format!("rewritten (was {})", dir0.display()),
                        }
                    }
                };
                println!("{}: {} ({change})", c.name, dir.display());
            }
            Ok(0)
        }),
        Cmd::Run { case, engine, out, quiet, yade_args } => yade_config(&yade_args).and_then(|mut cfg| {
            let c = dempar::case::load(&case)?;
            dempar::fsutil::create_dir_all(out.parent().unwrap_or(std::path::Path::new(".")))?;
            cfg.progress = !quiet;
            let stage = dempar::fsutil::StagedDir::begin(&out)?;
            let d = &stage.staging;
            match (engine, c.loading.is_some()) {
                (Engine::Rust, true) => {
                    dempar::loadtest::run_rust(&c, d, quiet)?;
                }
                (Engine::Rust, false) => {
                    dempar::run::run_rust(&c, d)?;
                }
                (Engine::Yade, kind) => {
                    let script = if kind { dempar::yade::Script::Loading } else { dempar::yade::Script::Parity };
                    let script = cfg.render(&c, d, script)?;
                    cfg.run_script(&script, d)?;
                }
            }
            let summary = if c.loading.is_some() { Some(dempar::loadtest::summarize(d)?) } else { None };
            stage.commit()?;
            match summary {
                Some(s) => println!(
                    "{}: {} engine, {} steps in {:.1} s ({}), peak {:.4e} Pa at strain {:.4e}, final {:.4e} Pa, {} bonds broken",
                    out.display(),
                    s.meta.engine,
                    s.meta.steps,
                    s.meta.wall_s,
                    s.meta.stop_reason,
                    s.peak_stress,
                    s.strain_at_peak,
                    s.final_stress,
                    s.bonds_broken
                ),
                None => println!("{}", out.display()),
            }
            Ok(0)
        }),
        Cmd::HardCases { out, cases, quick, only, json, yade_args } => yade_config(&yade_args).and_then(|cfg| {
            let r = dempar::hard_cases::run_suite(&cfg, &cases, &out, quick, &only, !json)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r).unwrap());
            } else {
                dempar::hard_cases::print_table(&r);
                println!("results: {}", out.join("hard-cases.json").display());
            }
            // 3 if an engine failed on a case, 1 if ours did not behave as a case expects.
            Ok(if r.cases.iter().any(|c| c.rust.status == "error" || c.yade.status == "error") {
                3
            } else if r.cases.iter().all(|c| c.as_expected) {
                0
            } else {
                1
            })
        }),
    };
    match result {
        Ok(code) => ExitCode::from(code as u8),
        Err(e) => {
            eprintln!("dempar: error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
