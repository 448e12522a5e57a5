//! `dempar window`: YADE parity for a stretch of a run too long for YADE to make whole. From
//! our engine's state at a record point (a loading checkpoint of ours, or our run from step 0),
//! both engines go on for K steps: ours after what YADE's rebuilt scene holds
//! (`Simulation::rebuild_as_yade`), YADE from a scene generated from that state
//! (`loading::export`, yade-scripts/loading.py.tmpl's `start_window`). After every step each
//! side writes a digest of every sphere's position, velocity, angular velocity, force and torque
//! (`loading::step_digest`); the verdict names the first step and quantities that differ, and
//! whether the window's curve, breaks and gauge are byte-identical.

use super::loading::{self, WINDOW_STATE, WINDOW_TEMPLATE};
use super::{checkpoint, RunOptions, WindowRun};
use crate::case::ResolvedCase;
use crate::compare::verdict::WallTimes;
use crate::error::DemparError;
use crate::fsutil::{create_dir_all, write_atomic};
use crate::yade::YadeConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where a window starts and how long it is.
#[derive(Debug, Clone)]
pub struct WindowSpec {
    /// The step it starts at (a record point); with `from`, the checkpoint's step if None.
    pub at: Option<u64>,
    /// Our loading checkpoint (`checkpoint/ours.cbor`) to start from; None: from step 0.
    pub from: Option<PathBuf>,
    pub steps: u64,
    /// A check of the check: YADE's copy of the state gets the largest shear-force component
    /// of all its interactions one ulp larger, and the window must then differ.
    pub perturb_shear: bool,
    pub threads: usize,
    pub quiet: bool,
    /// YADE's side from a recorded window (`record`) instead of a live run: no YADE needed.
    pub recorded: Option<PathBuf>,
    /// YADE's side of the window, bit for bit or not, is recorded under this directory
    /// (`CASE/FROM_STEP/`, with its verdict).
    pub record_into: Option<PathBuf>,
    /// Run nothing: judge (and record) the window already in the output directory again.
    pub rejudge: bool,
    /// After this step both sides write dump.csv (every sphere's force, torque, velocity,
    /// angular velocity, position), and the verdict names the first body that differs.
    pub dump_at: Option<u64>,
}

#[derive(Debug, Serialize)]
pub struct WindowVerdict {
    pub case: String,
    pub from_step: u64,
    pub steps: u64,
    /// Steps whose digests both engines wrote.
    pub steps_compared: usize,
    pub pass: bool,
    pub first_divergent_step: Option<u64>,
    /// E.g. "step 1202: force, torque differ".
    pub first_divergence: Option<String>,
    pub curve_identical: bool,
    pub events_identical: bool,
    pub gauge_identical: bool,
    /// With `--dump-at`: the first body and quantity that differ after that step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dump_difference: Option<String>,
    /// The perturbation given to YADE's copy (`--perturb-shear`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub perturbed: Option<String>,
    pub failures: Vec<String>,
    pub wall_s: WallTimes,
}

/// Runs the window of `case` into `out` (`out/rust`, `out/yade`, `out/verdict.json`).
pub fn run_window(
    cfg: &YadeConfig,
    case: &ResolvedCase,
    spec: &WindowSpec,
    out: &Path,
) -> Result<WindowVerdict, DemparError> {
    let bad = |why: String| Err(DemparError::Input(format!("window of {}: {why}", case.name)));
    let Some(lt) = &case.loading else { return bad("it has no loading test (a window continues one)".into()) };
    if !case.walls.is_empty() {
        return bad("its platens are walls; a window rebuilds sphere-sphere interactions only".into());
    }
    if spec.steps == 0 {
        return bad("--steps must be at least 1".into());
    }
    let at = match (&spec.from, spec.at) {
        (Some(p), at) => {
            let step = checkpoint::step_of(p, case)?;
            match at {
                Some(a) if a != step => {
                    return bad(format!("--at {a}, but the checkpoint {} is at step {step}", p.display()))
                }
                _ => step,
            }
        }
        (None, Some(a)) => a,
        (None, None) => return bad("give --at STEP or --from CHECKPOINT".into()),
    };
    if at == 0 || at % lt.record_interval != 0 || at >= case.steps {
        return bad(format!(
            "step {at} is not a record point of the run (a multiple of its record_interval, {}, between 1 and its {} steps)",
            lt.record_interval, case.steps
        ));
    }
    let (rust, yade) = (out.join("rust"), out.join("yade"));
    if spec.rejudge {
        let v = judge(case, at, spec.steps, &rust, &yade, None)?;
        write_atomic(&out.join("verdict.json"), serde_json::to_string_pretty(&v).unwrap().as_bytes())?;
        if let Some(root) = &spec.record_into {
            record(case, &v, &yade, root)?;
        }
        return Ok(v);
    }
    for d in [&rust, &yade] {
        let _ = std::fs::remove_dir_all(d);
        create_dir_all(d)?;
    }
    let opts = RunOptions {
        quiet: spec.quiet,
        threads: spec.threads,
        window: Some(WindowRun { at, steps: spec.steps, from: spec.from.clone(), dump_at: spec.dump_at }),
        ..Default::default()
    };
    if !spec.quiet {
        eprintln!("window: {} from step {at}, {} steps: our engine", case.name, spec.steps);
    }
    loading::run_rust(case, lt, &rust, &opts)?;
    let (yade, perturbed): (PathBuf, Option<String>) = match &spec.recorded {
        Some(r) => {
            let s = read_stamp(&r.join("stamp.json"))?;
            if s.case_sha256 != crate::results::references::case_hash(case) || s.from_step != at {
                return bad(format!(
                    "{} is a recorded window of another case or step ({}, from step {})",
                    r.display(),
                    s.case,
                    s.from_step
                ));
            }
            (r.clone(), None)
        }
        None => {
            let perturbed = copy_state(&rust.join(WINDOW_STATE), &yade.join(WINDOW_STATE), spec.perturb_shear)?;
            if !spec.quiet {
                eprintln!("window: YADE, from our state at step {at}");
            }
            let script = cfg.render(case, &yade, &WINDOW_TEMPLATE)?;
            cfg.run_script(&script, &yade)?;
            if !yade.join("meta.json").is_file() {
                return Err(DemparError::Engine(format!(
                    "YADE exited normally but wrote no {}: the window did not finish{}",
                    yade.join("meta.json").display(),
                    crate::yade::stderr_tail(&yade)
                )));
            }
            (yade, perturbed)
        }
    };
    let evidence = perturbed.is_none() && spec.recorded.is_none();
    let v = judge(case, at, spec.steps, &rust, &yade, perturbed)?;
    write_atomic(&out.join("verdict.json"), serde_json::to_string_pretty(&v).unwrap().as_bytes())?;
    // (A perturbed window is a check of the check, not YADE's evidence.)
    if let Some(root) = spec.record_into.as_deref().filter(|_| evidence) {
        let d = record(case, &v, &yade, root)?;
        if !spec.quiet {
            eprintln!("window: recorded in {}", d.display());
        }
    }
    Ok(v)
}

/// What a recorded window's `stamp.json` says of it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WindowStamp {
    pub case: String,
    pub case_sha256: String,
    pub from_step: u64,
    pub steps_compared: usize,
    pub pass: bool,
    pub yade_version: String,
}

/// The files of YADE's side a recorded window keeps (gauge.csv when the case has a gauge).
const RECORDED: [&str; 5] = ["trace.csv", "curve.csv", "events.csv", "gauge.csv", "meta.json"];

/// YADE's side of the window `v` into `root/CASE/FROM_STEP/`, with its verdict and stamp. Every
/// file of YADE's side is read, and its meta.json's version, before anything is written: a side
/// with one missing is refused and an earlier recording there is left as it was.
fn record(case: &ResolvedCase, v: &WindowVerdict, yade: &Path, root: &Path) -> Result<PathBuf, DemparError> {
    let incomplete = |p: &Path, why: String| {
        DemparError::Engine(format!(
            "{}: {why}: YADE's side of the window is incomplete; nothing recorded",
            p.display()
        ))
    };
    let mut files = Vec::new();
    for f in RECORDED {
        let p = yade.join(f);
        files.push((f, std::fs::read(&p).map_err(|e| incomplete(&p, e.to_string()))?));
    }
    let meta_path = yade.join("meta.json");
    let meta: serde_json::Value = serde_json::from_slice(&files.iter().find(|(f, _)| *f == "meta.json").unwrap().1)
        .map_err(|e| incomplete(&meta_path, format!("malformed ({e})")))?;
    let yade_version =
        meta["engine_version"].as_str().ok_or_else(|| incomplete(&meta_path, "no engine_version".into()))?.to_string();
    let d = root.join(&case.name).join(v.from_step.to_string());
    let _ = std::fs::remove_dir_all(&d);
    create_dir_all(&d)?;
    for (f, bytes) in &files {
        write_atomic(&d.join(f), bytes)?;
    }
    let stamp = WindowStamp {
        case: case.name.clone(),
        case_sha256: crate::results::references::case_hash(case),
        from_step: v.from_step,
        steps_compared: v.steps_compared,
        pass: v.pass,
        yade_version,
    };
    write_atomic(&d.join("verdict.json"), serde_json::to_string_pretty(v).unwrap().as_bytes())?;
    write_atomic(&d.join("stamp.json"), serde_json::to_string_pretty(&stamp).unwrap().as_bytes())?;
    Ok(d)
}

fn read_stamp(p: &Path) -> Result<WindowStamp, DemparError> {
    let text = std::fs::read_to_string(p)
        .map_err(|e| DemparError::Input(format!("{}: not a recorded window ({e})", p.display())))?;
    serde_json::from_str(&text).map_err(|e| DemparError::Input(format!("{}: {e}", p.display())))
}

/// The recorded windows of `case` under `root` (none: an empty list), in step order. One
/// recorded for another version of the case is an error, as a stale reference is.
pub fn recorded_windows(case: &ResolvedCase, root: &Path) -> Result<Vec<WindowStamp>, DemparError> {
    let Ok(entries) = std::fs::read_dir(root.join(&case.name)) else { return Ok(Vec::new()) };
    let hash = crate::results::references::case_hash(case);
    let mut out = Vec::new();
    for e in entries.flatten() {
        let s = read_stamp(&e.path().join("stamp.json"))?;
        if s.case_sha256 != hash {
            return Err(DemparError::Input(format!(
                "{}: the recorded window of case {:?} is stale: it was made for case hash {}, the case now hashes to {hash}",
                e.path().display(),
                case.name,
                s.case_sha256
            )));
        }
        out.push(s);
    }
    out.sort_by_key(|s| s.from_step);
    Ok(out)
}

/// What the recorded windows of a case say, as the paper's `yade_source` gives it.
pub fn windows_evidence(w: &[WindowStamp]) -> String {
    let same = w.iter().filter(|s| s.pass).count();
    let steps: Vec<String> = w.iter().map(|s| format!("{} ({} steps)", s.from_step, s.steps_compared)).collect();
    format!("windows: {same} of {} bit for bit, from steps {}", w.len(), steps.join(", "))
}

/// Our state file into YADE's directory, with one ulp more on the largest shear-force component
/// when asked (said in the returned text).
fn copy_state(ours: &Path, theirs: &Path, perturb: bool) -> Result<Option<String>, DemparError> {
    let text = std::fs::read(ours).map_err(|e| DemparError::Engine(format!("{}: {e}", ours.display())))?;
    if !perturb {
        write_atomic(theirs, &text)?;
        return Ok(None);
    }
    let mut s: serde_json::Value =
        serde_json::from_slice(&text).map_err(|e| DemparError::Engine(format!("{}: {e}", ours.display())))?;
    let mut best: Option<(usize, usize, f64)> = None;
    for (k, x) in s["interactions"].as_array().into_iter().flatten().enumerate() {
        for (c, f) in x["phys"]["shearForce"].as_array().into_iter().flatten().enumerate() {
            let f = f.as_f64().unwrap_or(0.0);
            if best.is_none_or(|b| f.abs() > b.2.abs()) {
                best = Some((k, c, f));
            }
        }
    }
    let Some((k, c, f)) = best.filter(|b| b.2 != 0.0) else {
        return Err(DemparError::Input(
            "--perturb-shear: no interaction has a shear force at the window's start".into(),
        ));
    };
    let g = f64::from_bits(f.to_bits() + 1);
    let x = &mut s["interactions"][k];
    x["phys"]["shearForce"][c] = serde_json::json!(g);
    let what = format!("interaction {} ({}, {}): shearForce[{c}] {f:e} -> {g:e} (one ulp)", k, x["id1"], x["id2"]);
    write_atomic(theirs, &serde_json::to_vec(&s).unwrap())?;
    Ok(Some(what))
}

type TraceRow = (u64, Vec<String>);

fn read_trace(p: &Path) -> Result<Vec<TraceRow>, DemparError> {
    let text = std::fs::read_to_string(p).map_err(|e| DemparError::Engine(format!("{}: {e}", p.display())))?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    if header != loading::step_digest::TRACE_HEADER {
        return Err(DemparError::Engine(format!(
            "{}: line 1: {header:?}: expected the header {:?}",
            p.display(),
            loading::step_digest::TRACE_HEADER
        )));
    }
    lines
        .enumerate()
        .map(|(k, line)| {
            let mut f = line.split(',');
            let step = f.next().and_then(|s| s.parse().ok());
            let d: Vec<String> = f.map(str::to_string).collect();
            match step {
                Some(s) if d.len() == 5 => Ok((s, d)),
                _ => Err(DemparError::Engine(format!(
                    "{}: line {}: {line:?}: expected a step and 5 digests",
                    p.display(),
                    k + 2
                ))),
            }
        })
        .collect()
}

/// The first step whose digests differ, and what differs in it.
fn first_divergence(ours: &[TraceRow], yade: &[TraceRow]) -> Option<(u64, String)> {
    for ((s, a), (t, b)) in ours.iter().zip(yade) {
        if s != t {
            return Some((*s.min(t), format!("the rows are of steps {s} (ours) and {t} (YADE)")));
        }
        let differ: Vec<&str> =
            (0..5).filter(|&c| a[c] != b[c]).map(|c| loading::step_digest::TRACE_QUANTITIES[c]).collect();
        if !differ.is_empty() {
            return Some((
                *s,
                format!("step {s}: {} differ{}", differ.join(", "), if differ.len() == 1 { "s" } else { "" }),
            ));
        }
    }
    if ours.len() != yade.len() {
        let n = ours.len().min(yade.len());
        let step = ours.get(n).or(yade.get(n)).map_or(0, |r| r.0);
        return Some((step, format!("ours has {} steps, YADE {}", ours.len(), yade.len())));
    }
    None
}

fn judge(
    case: &ResolvedCase,
    at: u64,
    steps: u64,
    rust: &Path,
    yade: &Path,
    perturbed: Option<String>,
) -> Result<WindowVerdict, DemparError> {
    let (a, b) = (read_trace(&rust.join("trace.csv"))?, read_trace(&yade.join("trace.csv"))?);
    let first = first_divergence(&a, &b);
    let same = |name: &str| std::fs::read(rust.join(name)).ok() == std::fs::read(yade.join(name)).ok();
    let (curve, events, gauge) = (same("curve.csv"), same("events.csv"), same("gauge.csv"));
    let mut failures = Vec::new();
    if let Some((_, what)) = &first {
        failures.push(format!("the engines' states differ: {what}"));
    }
    for (ok, name) in [(curve, "curve.csv"), (events, "events.csv"), (gauge, "gauge.csv")] {
        if !ok {
            failures.push(format!("the window's {name} differs"));
        }
    }
    Ok(WindowVerdict {
        case: case.name.clone(),
        from_step: at,
        steps,
        steps_compared: a.len().min(b.len()),
        pass: failures.is_empty(),
        first_divergent_step: first.as_ref().map(|f| f.0),
        first_divergence: first.map(|f| f.1),
        curve_identical: curve,
        events_identical: events,
        gauge_identical: gauge,
        dump_difference: dump_difference(&rust.join("dump.csv"), &yade.join("dump.csv")),
        perturbed,
        failures,
        wall_s: WallTimes { rust: super::wall_s(rust), yade: super::wall_s(yade) },
    })
}

/// The first body and column whose dump.csv rows differ, and how many bodies differ.
fn dump_difference(ours: &Path, yade: &Path) -> Option<String> {
    let (a, b) = (std::fs::read_to_string(ours).ok()?, std::fs::read_to_string(yade).ok()?);
    let header: Vec<&str> = loading::step_digest::DUMP_HEADER.split(',').collect();
    let mut first = None;
    let mut bodies = 0;
    for (x, y) in a.lines().zip(b.lines()).skip(1) {
        let (xs, ys): (Vec<&str>, Vec<&str>) = (x.split(',').collect(), y.split(',').collect());
        // Compared as doubles: the two engines write the same double in different forms.
        let same =
            |k: usize| xs.get(k).and_then(|v| v.parse::<f64>().ok()) == ys.get(k).and_then(|v| v.parse::<f64>().ok());
        if let Some(k) = (1..header.len()).find(|&k| !same(k)) {
            bodies += 1;
            first.get_or_insert_with(|| {
                format!("body {}: {} ours {}, YADE {}", xs[0], header[k], xs[k], ys.get(k).unwrap_or(&"-"))
            });
        }
    }
    Some(match first {
        None => "none".to_string(),
        Some(f) => format!("{f} ({bodies} bodies differ)"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(s: u64, d: [&str; 5]) -> TraceRow {
        (s, d.iter().map(|x| x.to_string()).collect())
    }

    #[test]
    fn the_first_differing_step_and_its_quantities_are_named() {
        let a = vec![row(11, ["a", "b", "c", "d", "e"]), row(12, ["a", "b", "c", "d", "e"])];
        let mut b = a.clone();
        assert_eq!(first_divergence(&a, &b), None);
        b[1].1[3] = "x".into();
        b[1].1[4] = "y".into();
        assert_eq!(first_divergence(&a, &b), Some((12, "step 12: force, torque differ".into())));
        assert_eq!(first_divergence(&a, &a[..1]), Some((12, "ours has 2 steps, YADE 1".into())));
    }
}
