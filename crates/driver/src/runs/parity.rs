//! A parity run: the per-step trace of a case (`bodies.csv`, `interactions.csv`, `meta.json`),
//! in our engine here and in YADE through `yade-scripts/parity.py.tmpl`.

use super::{Comparison, RunKind, RunOptions, YadeSide};
use crate::case::{build, ResolvedCase};
use crate::compare::verdict::{CaseMetrics, KindName, ParityReport, WallTimes};
use crate::error::DemparError;
use crate::results::references;
use crate::results::trace::{Meta, Trace, TraceWriter, BODY_HEADER, IX_HEADER};
use crate::yade::template::py_str;
use crate::yade::Template;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// The YADE side of a parity run.
pub const TEMPLATE: Template = Template {
    name: "parity",
    file: "parity.py.tmpl",
    text: include_str!("../../../../yade-scripts/parity.py.tmpl"),
    constants: || vec![("BODY_HEADER", py_str(BODY_HEADER)), ("IX_HEADER", py_str(IX_HEADER))],
};

/// Steps the case and writes `bodies.csv`, `interactions.csv` and `meta.json` into `dir`. The
/// blow-up check runs at every record: a run that blows up stops there, its trace kept and
/// marked incomplete, with exit 3 naming the step, the body and the quantity.
pub fn run_rust(case: &ResolvedCase, dir: &Path) -> Result<Meta, DemparError> {
    let mut sim = build::build(case);
    let mut w = TraceWriter::create(dir)?;
    w.record(&sim)?;
    let t0 = Instant::now();
    build::bonding_step(case, &mut sim)?;
    let mut unstable = None;
    loop {
        let it = sim.iter();
        if it.is_multiple_of(case.output_interval) || it == case.steps || case.output_steps.binary_search(&it).is_ok() {
            if let Some(b) = dempar_engine::stability::check_blow_up(&sim) {
                unstable = Some(b.to_string());
                break;
            }
            w.record(&sim)?;
        }
        if sim.iter() >= case.steps {
            break;
        }
        if sim.iter().is_multiple_of(256) {
            crate::interrupt::check("our engine ran the parity trace")?;
        }
        sim.step();
    }
    let meta = Meta {
        engine: "rust".into(),
        engine_version: format!("dempar-engine {}", crate::ENGINE_VERSION),
        threads: 1,
        dt: sim.settings.dt,
        mass: sim.bodies().mass.clone(),
        inertia: sim.bodies().inertia.clone(),
        steps: sim.iter(),
        wall_s: t0.elapsed().as_secs_f64(),
        complete: unstable.is_none(),
        detail: unstable.clone(),
    };
    w.finish(&meta)?;
    match unstable {
        None => Ok(meta),
        Some(u) => Err(DemparError::Unstable(format!(
            "{}: our engine went {u}; the trace so far is in {} (marked incomplete)",
            case.name,
            dir.display()
        ))),
    }
}

/// A closed-form case's derived outputs (contact time, largest overlap, restitution, ...), the
/// expected values and the verdict, in `dir/summary.json` beside the trace of either engine.
fn write_closed_form_summary(case: &ResolvedCase, dir: &Path) -> Result<(), DemparError> {
    if case.compare.closed_form.is_none() {
        return Ok(());
    }
    let t = Trace::read(dir)?;
    let Some(cf) = crate::compare::closed_form::evaluate(case, &t) else { return Ok(()) };
    let summary = serde_json::json!({
        "engine": t.meta.engine,
        "steps": t.meta.steps,
        "wall_s": t.meta.wall_s,
        "closed_form": cf,
    });
    crate::fsutil::write_atomic(&dir.join("summary.json"), serde_json::to_string_pretty(&summary).unwrap().as_bytes())
}

/// A per-step trace, compared step by step (or with the recorded digests of YADE's trace).
pub struct Parity;

impl RunKind for Parity {
    fn name(&self) -> KindName {
        KindName::Parity
    }

    fn template(&self) -> &'static Template {
        &TEMPLATE
    }

    fn run_ours(&self, case: &ResolvedCase, dir: &Path, _opts: &RunOptions) -> Result<(), DemparError> {
        run_rust(case, dir)?;
        write_closed_form_summary(case, dir)
    }

    fn check_yade(&self, case: &ResolvedCase, dir: &Path) -> Result<(), DemparError> {
        let t = Trace::read(dir)?;
        match (&t.meta.detail, t.meta.complete) {
            (Some(u), false) => Err(DemparError::Unstable(format!(
                "{}: YADE went {u}; the trace so far is in {} (marked incomplete)",
                case.name,
                dir.display()
            ))),
            _ => write_closed_form_summary(case, dir),
        }
    }

    fn compare(&self, case: &ResolvedCase, rust: &Path, yade: YadeSide<'_>) -> Result<Comparison, DemparError> {
        let r = Trace::read(rust)?;
        let (verdict, yade_wall, yade_trace) = match yade {
            YadeSide::Live(d) => {
                let y = Trace::read(d)?;
                (crate::compare::parity::compare(&r, &y, &case.compare), y.meta.wall_s, Some(y))
            }
            YadeSide::Recorded(d) => {
                let rec = references::read_trace_digests(d)?;
                (crate::compare::parity::compare_digests(&r, &rec), rec.meta.wall_s, None)
            }
        };
        let (mut pass, mut failures) = (verdict.pass, verdict.failures);
        let mut metrics = ParityReport { metrics: verdict.metrics, closed_form: BTreeMap::new() };
        // The closed form, on our run (bit for bit YADE's when the trajectories agree) and on
        // a live YADE run's own trace.
        for (engine, t) in [("rust", Some(&r)), ("yade", yade_trace.as_ref())] {
            let Some(cf) = t.and_then(|t| crate::compare::closed_form::evaluate(case, t)) else { continue };
            for (name, f) in cf.figures.iter().filter(|(_, f)| !f.pass) {
                failures.push(format!(
                    "closed form {} ({engine}): {name} = {:e}, expected {:e} within {:e}",
                    cf.check, f.value, f.expected, f.tolerance
                ));
            }
            pass &= cf.pass;
            metrics.closed_form.insert(engine, cf);
        }
        let metrics = CaseMetrics::Parity(metrics);
        Ok(Comparison { pass, failures, metrics, wall_s: WallTimes { rust: r.meta.wall_s, yade: yade_wall } })
    }

    fn record(&self, _case: &ResolvedCase, yade_dir: &Path, into: &Path) -> Result<(), DemparError> {
        references::write_trace_digests(yade_dir, into)
    }
}
