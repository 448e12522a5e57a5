//! `dempar`: run DEM cases in dempar's engine and in YADE 2023.02a, and compare them.
//! `main` -> `try_main` -> one function per subcommand; the exit code is decided in `main`.

use clap::Parser;
use dempar::cli::{self, Cli, Cmd, YadeArgs};
use dempar::error::DemparError;
use dempar::results::Engine;
use dempar::runs::{self, bench, hard_cases, matrix, specimen_table, sweep, validate};
use dempar::yade::YadeConfig;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// How a command ended, when it ran to its end.
enum Outcome {
    /// Everything passed (exit 0).
    Pass,
    /// A verdict failed (exit 1).
    Failed,
    /// An engine failed on some case, reported in the results (exit 3).
    EngineFailed,
}

/// A standard output that cannot be written (a closed pipe, `> /dev/full`) ends the run with one
/// line on stderr and exit 3, not a panic's backtrace: `println!` panics on a write error with a
/// message of its own, which is the one panic this hook turns into an error.
fn stdout_failure_is_an_error_not_a_crash() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let text = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if let Some(why) = text.strip_prefix("failed printing to stdout: ") {
            eprintln!("dempar: error: cannot write to standard output: {why}");
            std::process::exit(3);
        }
        default(info);
    }));
}

fn main() -> ExitCode {
    stdout_failure_is_an_error_not_a_crash();
    let code = match try_main(Cli::parse()) {
        Ok(Outcome::Pass) => 0,
        Ok(Outcome::Failed) => 1,
        Ok(Outcome::EngineFailed) => 3,
        Err(e) => {
            eprintln!("dempar: error: {e}");
            e.exit_code()
        }
    };
    ExitCode::from(code as u8)
}

fn try_main(cli: Cli) -> Result<Outcome, DemparError> {
    dempar::interrupt::install();
    match cli.command {
        Cmd::Validate {
            cases,
            out,
            yade,
            json,
            sweep,
            references,
            max_output,
            threads,
            jobs,
            record_references,
            yade_args,
        } => {
            let cfg = yade_config(&yade_args)?;
            let req = validate::Request {
                paths: &cases,
                out: &out,
                mode: yade,
                cfg: &cfg,
                references: &references,
                sweep: sweep.as_deref(),
                max_output,
                threads,
                jobs: jobs.unwrap_or_else(cli::cores),
                record: record_references.as_deref(),
            };
            validate_cmd(&req, json)
        }
        Cmd::Sweep { case, param, out, engines, reference_dt_factor, reference_from, json, runner, yade_args } => {
            let run = runner.options(1, true, false, !json);
            // (Before the first packing writes its cache into `out`.)
            dempar::fsutil::refuse_foreign(&out)?;
            dempar::case::specimen_cache::keep_in(&out);
            let reference = (reference_dt_factor, reference_from.as_deref());
            sweep_cmd(&case, &param, &out, &engines, reference, json, run, &yade_args)
        }
        Cmd::Specimen { case, out } => specimen_cmd(&case, &out),
        Cmd::SpecimenTable { cases, relaxation, out, json } => {
            specimen_table_cmd(&cases, relaxation, out.as_deref(), json)
        }
        Cmd::Bench { case, end_to_end: true, threads, out, json, yade_args, .. } => {
            end_to_end_cmd(&case, threads, &out, json, &yade_args)
        }
        Cmd::Bench { case, steps, threads, savings, repeat, out, json, yade_args, .. } => {
            bench_cmd(&case, steps.unwrap_or(0), threads, savings, repeat, &out, json, &yade_args)
        }
        Cmd::BenchSeries { cases, steps, threads, out, json, yade_args } => {
            bench_series_cmd(&cases, steps, threads, &out, json, &yade_args)
        }
        Cmd::RefreshReferences { cases, from_matrix, references, jobs, yade_args } => {
            let jobs = jobs.unwrap_or_else(cli::cores);
            refresh_cmd(&cases, from_matrix.as_deref(), &references, jobs, &yade_args)
        }
        Cmd::Run { case, engine, out, quiet, threads, max_output, as_yade_resumed_at, save_state_at, yade_args } => {
            let ours = RunFlags { quiet, threads, max_output, as_yade_resumed_at, save_state_at };
            run_cmd(&case, engine, &out, ours, &yade_args)
        }
        Cmd::Matrix { cases, engines, param, wait, rerun_failed, out, json, runner, yade_args } => {
            let o = runner.options(cli::cores(), wait, rerun_failed, !json);
            dempar::case::specimen_cache::keep_in(&out);
            matrix_cmd(&cases, &engines, &param, &out, json, o, &yade_args)
        }
        Cmd::Paper { cases, engines, yade, only, out, json, references, windows, seeds, runner, yade_args } => {
            let run = runner.options(cli::cores(), true, false, !json);
            dempar::case::specimen_cache::keep_in(&out);
            let refs = (references, windows);
            paper_cmd(cases, &engines, yade, only, &out, json, refs, seeds as usize, run, &yade_args)
        }
        Cmd::Window {
            case,
            at,
            from,
            steps,
            out,
            perturb_shear,
            threads,
            quiet,
            json,
            recorded,
            record_into,
            rejudge,
            dump_at,
            yade_args,
        } => {
            let threads = threads_arg(threads)?;
            let spec = runs::window::WindowSpec {
                at,
                from,
                steps,
                perturb_shear,
                threads,
                quiet,
                recorded,
                record_into,
                rejudge,
                dump_at,
            };
            window_cmd(&case, &spec, &out, json, &yade_args)
        }
        Cmd::Compare { a, b, columns, out, json } => compare_cmd(&a, &b, columns.as_deref(), &out, json),
        Cmd::CaseFields => {
            print!("{}", dempar::case::fields::table());
            Ok(Outcome::Pass)
        }
        Cmd::MatrixTask { dir, index } => matrix::task::run_task(&dir, index).map(|_| Outcome::Pass),
        Cmd::HardCases { out, cases, quick, only, json, yade_args } => {
            hard_cases_cmd(&out, &cases, quick, &only, json, &yade_args)
        }
    }
}

/// `window`: a stretch of a loading run in both engines, YADE from our state.
fn window_cmd(
    case: &Path,
    spec: &runs::window::WindowSpec,
    out: &Path,
    json: bool,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let mut cfg = yade_config(yade_args)?;
    cfg.progress = !spec.quiet;
    let c = dempar::case::load(case)?;
    dempar::fsutil::create_dir_all(out)?;
    let v = runs::window::run_window(&cfg, &c, spec, out)?;
    if json {
        print_json(&v);
    } else {
        println!(
            "window of {} from step {}: {} steps compared: {}",
            v.case,
            v.from_step,
            v.steps_compared,
            match &v.first_divergence {
                None => "bit for bit".to_string(),
                Some(d) => format!("first divergence at {d}"),
            }
        );
        for f in &v.failures {
            println!("  {f}");
        }
        println!("  ours {:.1} s, YADE {:.1} s; {}", v.wall_s.rust, v.wall_s.yade, out.join("verdict.json").display());
    }
    Ok(if v.pass { Outcome::Pass } else { Outcome::Failed })
}

/// `bench --end-to-end`: a whole loading run in both engines.
fn end_to_end_cmd(
    case: &Path,
    threads: u32,
    out: &Path,
    json: bool,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let cfg = yade_config(yade_args)?;
    let threads = threads_arg(threads as usize)?;
    let c = dempar::case::load(case)?;
    dempar::fsutil::create_dir_all(out)?;
    let e = runs::bench_end_to_end::end_to_end(&cfg, &c, threads, out)?;
    if json {
        print_json(&e);
    } else {
        for r in [&e.rust, &e.yade] {
            println!(
                "{:<5} {} threads: {} steps ({}), peak {:.4e} Pa, {:.2} s wall, {:.2} s CPU, {:.0} MB peak RSS",
                r.engine, r.threads, r.steps, r.stop_reason, r.peak_stress, r.wall_s, r.cpu_s, r.max_rss_mb
            );
        }
        println!(
            "YADE over ours: {:.2} in wall time, {:.2} in CPU time; curves {}",
            e.ratio_wall,
            e.ratio_cpu,
            if e.same_curve { "identical" } else { "differ" }
        );
    }
    Ok(Outcome::Pass)
}

/// `refresh-references`: record YADE's results, live or from a finished matrix.
fn refresh_cmd(
    cases: &[PathBuf],
    from_matrix: Option<&Path>,
    references: &Path,
    jobs: usize,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    match (from_matrix, cases.is_empty()) {
        (Some(m), true) => {
            let (done, unfinished) = runs::refresh::record_from_matrix(m, references, &|r| println!("{r}"))?;
            if !unfinished.is_empty() {
                // Recorded what had finished; the rest is not a pass.
                return Err(DemparError::Input(format!(
                    "{}: {} recorded, {} not finished yet ({}): run the matrix to its end, then again",
                    m.display(),
                    done.len(),
                    unfinished.len(),
                    unfinished.join(", ")
                )));
            }
        }
        (Some(_), false) => {
            return Err(DemparError::Input("refresh-references: give cases or --from-matrix, not both".into()))
        }
        (None, true) => return Err(DemparError::Input("refresh-references: no cases given".into())),
        (None, false) => {
            let mut cfg = yade_config(yade_args)?;
            cfg.progress = true;
            runs::refresh::refresh(&cfg, cases, references, jobs, &|r| println!("{r}"))?;
        }
    }
    Ok(Outcome::Pass)
}

/// `paper`: the paper's loading tests, their trends and the report.
#[allow(clippy::too_many_arguments)]
fn paper_cmd(
    cases: Vec<PathBuf>,
    engines: &str,
    yade: dempar::runs::validate::YadeMode,
    only: Vec<String>,
    out: &Path,
    json: bool,
    (references, windows): (PathBuf, PathBuf),
    seeds: usize,
    run: matrix::Options,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let cfg = yade_config(yade_args)?;
    let engines = sweep::parse_engines(engines)?;
    let req = runs::paper::Request { cases, engines, yade, only, out, references, windows, seeds, run };
    dempar::fsutil::create_dir_all(out)?;
    let p = runs::paper::paper(&cfg, &req)?;
    if json {
        print_json(&p);
    } else {
        runs::paper::print_table(&p);
        println!("paper: {}", out.join("paper.json").display());
        println!("report: {}", out.join("report.html").display());
    }
    // A claim within the seed spread is not shown, but neither is it contradicted.
    let failed = |t: &dempar::compare::trends::Trend| t.verdict == dempar::compare::trends::Verdict::Fails;
    Ok(if !p.trends.iter().any(failed) && p.agreement.iter().all(|a| a.pass) { Outcome::Pass } else { Outcome::Failed })
}

/// `compare`: two stress-strain curves by the loading metrics.
fn compare_cmd(a: &Path, b: &Path, columns: Option<&str>, out: &Path, json: bool) -> Result<Outcome, DemparError> {
    let cols = match columns {
        Some(spec) => runs::compare::Columns::parse(spec)?,
        None => runs::compare::Columns::default(),
    };
    let c = runs::compare::compare(a, b, &cols, out)?;
    if json {
        print_json(&c);
    } else {
        runs::compare::print_table(&c);
        println!("compare: {} and {}", out.join("compare.json").display(), out.join("overlay.svg").display());
    }
    Ok(Outcome::Pass)
}

fn yade_config(a: &YadeArgs) -> Result<YadeConfig, DemparError> {
    // (Up to a year: Duration would overflow on 1e30.)
    if !(a.yade_timeout.is_finite() && a.yade_timeout > 0.0 && a.yade_timeout <= 3.2e7) {
        return Err(DemparError::Input(format!(
            "--yade-timeout = {}: expected a positive number of seconds, at most a year (3.2e7)",
            a.yade_timeout
        )));
    }
    if let Some(d) = &a.yade_scripts {
        if !d.is_dir() {
            return Err(DemparError::Input(format!(
                "--yade-scripts {}: no such directory (it holds the YADE templates: scene.py.tmpl, parity.py.tmpl, ...)",
                d.display()
            )));
        }
    }
    let mut cfg = YadeConfig::from_env(Duration::from_secs_f64(a.yade_timeout), a.yade_scripts.clone());
    cfg.checkpoint_every = dempar::yade::checkpoint_every_from_env()?;
    Ok(cfg)
}

/// `--threads`: at least one, and at most the cores (more only slows the run down: each step
/// waits for every thread).
fn threads_arg(threads: usize) -> Result<usize, DemparError> {
    if threads == 0 {
        return Err(DemparError::Input("--threads 0: expected at least one thread".into()));
    }
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    if threads > cores {
        eprintln!("dempar: warning: --threads {threads} is more than the {cores} cores here: using {cores}");
        return Ok(cores);
    }
    Ok(threads)
}

fn print_json<T: serde::Serialize>(v: &T) {
    println!("{}", serde_json::to_string_pretty(v).unwrap());
}

fn validate_cmd(req: &validate::Request<'_>, json: bool) -> Result<Outcome, DemparError> {
    let (verdict, engine_failed) = validate::validate(req)?;
    let out = req.out;
    if json {
        print_json(&verdict);
    } else {
        validate::print_table(&verdict);
        println!("verdict: {}", out.join("verdict.json").display());
        println!("report: {}", out.join("report.html").display());
    }
    Ok(if engine_failed {
        Outcome::EngineFailed
    } else if verdict.pass {
        Outcome::Pass
    } else {
        Outcome::Failed
    })
}

#[allow(clippy::too_many_arguments)]
fn sweep_cmd(
    case: &Path,
    param: &str,
    out: &Path,
    engines: &str,
    (reference_dt_factor, reference_from): (Option<f64>, Option<&Path>),
    json: bool,
    run: matrix::Options,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let mut cfg = yade_config(yade_args)?;
    let spec = sweep::parse_param(param)?;
    let engines = sweep::parse_engines(engines)?;
    cfg.progress = !json;
    let req = sweep::Request { case, spec, engines, reference_dt_factor, reference_from, out, run };
    let sw = sweep::sweep(&cfg, req)?;
    if json {
        print_json(&sw);
    } else {
        sweep::print_table(&sw);
        println!("sweep: {}", out.join("sweep.json").display());
        println!("Pareto plot: {}", out.join("pareto.svg").display());
    }
    Ok(if sw.pass() { Outcome::Pass } else { Outcome::Failed })
}

fn specimen_cmd(case: &Path, out: &Path) -> Result<Outcome, DemparError> {
    let b = specimen_table::write_specimen(case, out)?;
    println!(
        "{}: {} spheres, {} bonds (coordination {:.2}), built in {:.2} s",
        out.display(),
        b.specimen.len(),
        b.bonds.len(),
        dempar::case::specimen::coordination(&b),
        b.seconds
    );
    Ok(Outcome::Pass)
}

fn specimen_table_cmd(
    cases: &[PathBuf],
    relaxation: Option<dempar::case::schema::RelaxationEntry>,
    out: Option<&Path>,
    json: bool,
) -> Result<Outcome, DemparError> {
    let t = specimen_table::specimen_table(cases, relaxation)?;
    let text = serde_json::to_string_pretty(&t).unwrap();
    if let Some(o) = out {
        dempar::fsutil::create_dir_all(o)?;
        dempar::fsutil::write_atomic(&o.join("specimen-table.json"), text.as_bytes())?;
    }
    if json {
        println!("{text}");
    } else {
        specimen_table::print_table(&t);
    }
    Ok(Outcome::Pass)
}

/// What both benches check first: YADE's settings, the threads and the steps asked for.
fn bench_setup(yade_args: &YadeArgs, threads: u32, steps: u64) -> Result<(YadeConfig, u32), DemparError> {
    let cfg = yade_config(yade_args)?;
    let threads = threads_arg(threads as usize)? as u32;
    if steps == 0 {
        return Err(DemparError::Input("--steps 0: expected at least one step".into()));
    }
    Ok((cfg, threads))
}

fn bench_series_cmd(
    cases: &[PathBuf],
    steps: u64,
    threads: u32,
    out: &Path,
    json: bool,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let (cfg, threads) = bench_setup(yade_args, threads, steps)?;
    dempar::fsutil::create_dir_all(out)?;
    let s = runs::bench_series::bench_series(&cfg, cases, steps, threads, out, !json)?;
    if json {
        print_json(&s);
        return Ok(Outcome::Pass);
    }
    println!(
        "{:<28} {:>8} {:>12} {:>10} {:>10} {:>7}",
        "case", "spheres", "interactions", "ours (ns)", "YADE (ns)", "ratio"
    );
    for r in &s.rows {
        println!(
            "{:<28} {:>8} {:>12} {:>10.1} {:>10.1} {:>7.2}",
            r.case,
            r.spheres,
            r.interactions,
            r.rust_ns_per_interaction_step,
            r.yade_ns_per_interaction_step,
            r.ratio_steps_per_s
        );
    }
    println!("series: {}", out.join("series.json").display());
    Ok(Outcome::Pass)
}

fn bench_cmd(
    case: &Path,
    steps: u64,
    threads: u32,
    savings: bool,
    repeat: u32,
    out: &Path,
    json: bool,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let (cfg, threads) = bench_setup(yade_args, threads, steps)?;
    if repeat.is_multiple_of(2) || repeat > 99 {
        return Err(DemparError::Input(format!(
            "--repeat {repeat}: expected an odd count of pairs from 1 to 99 (the median is then one pair's)"
        )));
    }
    let c = dempar::case::load(case)?;
    dempar::fsutil::create_dir_all(out)?;
    let b = bench::bench(&cfg, &c, steps, threads, savings, repeat, out, !json)?;
    if json {
        print_json(&b);
        return Ok(Outcome::Pass);
    }
    for e in [&b.rust, &b.yade] {
        // Ours says how many threads really computed when that is fewer than asked for.
        let seen = match e.threads_seen {
            Some(n) if n < e.threads => format!(" ({n} of them computed)"),
            _ => String::new(),
        };
        println!(
            "{:<5} {} threads{seen}, {} bodies, {} interactions: {:.1} steps/s, {:.1} ns per interaction-step ({:.2} s)",
            e.engine, e.threads, e.bodies, e.interactions, e.steps_per_s, e.ns_per_interaction_step, e.wall_s
        );
    }
    println!(
        "ratio of steps per second, ours over YADE's: {:.2} (from CPU times: {:.2})",
        b.ratio_steps_per_s, b.ratio_cpu
    );
    if let Some(s) = &b.ratio_spread {
        println!(
            "the pair of median ratio of {} (above); the ratios ranged from {:.2} to {:.2}",
            b.pairs.len(),
            s.min,
            s.max
        );
    }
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
    Ok(Outcome::Pass)
}

/// `dempar run`'s own flags.
struct RunFlags {
    quiet: bool,
    threads: usize,
    max_output: f64,
    as_yade_resumed_at: Vec<u64>,
    save_state_at: Vec<u64>,
}

fn run_cmd(
    case: &Path,
    engine: Engine,
    out: &Path,
    flags: RunFlags,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let RunFlags { quiet, threads, max_output, as_yade_resumed_at, save_state_at } = flags;
    let mut cfg = yade_config(yade_args)?;
    let threads = threads_arg(threads)?;

    let c = dempar::case::load(case)?;
    runs::check_record_points(&c, engine, "--as-yade-resumed-at", &as_yade_resumed_at)?;
    runs::check_record_points(&c, engine, "--save-state-at", &save_state_at)?;
    runs::check_output_size(&c, max_output)?;
    dempar::fsutil::create_dir_all(out.parent().unwrap_or(Path::new(".")))?;
    cfg.progress = !quiet;
    match engine {
        Engine::Rust => {
            let opts = runs::RunOptions {
                quiet,
                threads,
                checkpoint_every: cfg.checkpoint_every,
                as_yade_resumed_at,
                save_state_at,
                ..Default::default()
            };
            runs::run_ours(&c, out, &opts)?
        }
        Engine::Yade => runs::run_yade(&cfg, &c, out)?,
    }
    dempar::report::console::print_run(out)?;
    Ok(Outcome::Pass)
}

fn hard_cases_cmd(
    out: &Path,
    cases: &Path,
    quick: bool,
    only: &[String],
    json: bool,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let cfg = yade_config(yade_args)?;
    let r = hard_cases::run_suite(&cfg, cases, out, quick, only, !json)?;
    if json {
        print_json(&r);
    } else {
        hard_cases::print_table(&r);
        println!("results: {}", out.join("hard-cases.json").display());
    }
    // 3 if an engine failed on a case, 1 if ours did not behave as a case expects.
    Ok(
        if r.cases
            .iter()
            .any(|c| c.rust.status == hard_cases::HardStatus::Error || c.yade.status == hard_cases::HardStatus::Error)
        {
            Outcome::EngineFailed
        } else if r.cases.iter().all(|c| c.as_expected) {
            Outcome::Pass
        } else {
            Outcome::Failed
        },
    )
}

fn matrix_cmd(
    cases: &[PathBuf],
    engines: &str,
    params: &[String],
    out: &Path,
    json: bool,
    o: matrix::Options,
    yade_args: &YadeArgs,
) -> Result<Outcome, DemparError> {
    let cfg = yade_config(yade_args)?;
    let engines = sweep::parse_engines(engines)?;
    let params = params.iter().map(|p| sweep::parse_param(p)).collect::<Result<Vec<_>, _>>()?;
    if o.jobs == 0 {
        return Err(DemparError::Input("--jobs 0: expected at least one job at a time".into()));
    }
    let r = matrix::run(&cfg, &matrix::Request::product(cases, &engines, params, out)?, &o)?;
    if json {
        print_json(&r);
    } else {
        let t = &r.tally;
        println!(
            "matrix {}: {} jobs: {} done, {} running, {} failed, {} cancelled, {} not run; this submission ran {}",
            out.display(),
            r.jobs,
            t.done,
            t.running,
            t.failed,
            t.cancelled,
            t.missing,
            r.ran.len()
        );
        if let Some(s) = &r.slurm {
            println!("slurm job {} ({} tasks)", s.job_id, s.indices.len());
        }
        for a in &r.accounting {
            println!("  sacct {}: {} (exit {}, {})", a.task, a.state, a.exit_code, a.elapsed);
        }
        for f in &r.failed {
            println!(
                "  {:?}: job {} {} in {}: {}",
                f.state,
                f.index,
                f.label,
                f.engine,
                f.message.as_deref().unwrap_or("")
            );
            for l in f.log_tail.lines() {
                println!("      {l}");
            }
        }
        if let Some(v) = &r.verdict {
            validate::print_table(v);
            println!("verdict: {}", out.join("verdict.json").display());
        }
    }
    Ok(match &r.verdict {
        _ if !r.failed.is_empty() => Outcome::EngineFailed,
        Some(v) if !v.pass => Outcome::Failed,
        _ => Outcome::Pass,
    })
}
