//! Runs a resolved case in our engine and writes its trace.

use crate::case::{self, ResolvedCase};
use crate::error::DemparError;
use crate::trace::{Meta, TraceWriter};
use std::path::Path;
use std::time::Instant;

pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Steps the case and writes `bodies.csv`, `interactions.csv` and `meta.json` into `dir`.
pub fn run_rust(case: &ResolvedCase, dir: &Path) -> Result<Meta, DemparError> {
    let mut sim = case::build_simulation(case);
    let mut w = TraceWriter::create(dir)?;
    w.record(&sim)?;
    let t0 = Instant::now();
    for k in 0..case.steps {
        sim.step();
        if k == 0 {
            case::finish_bonding_step(case, &mut sim)?;
        }
        if sim.iter() % case.output_interval == 0 || k + 1 == case.steps {
            w.record(&sim)?;
        }
    }
    let meta = Meta {
        engine: "rust".into(),
        engine_version: format!("dempar-engine {ENGINE_VERSION}"),
        threads: 1,
        dt: sim.settings.dt,
        mass: sim.bodies.mass.clone(),
        inertia: sim.bodies.inertia.clone(),
        steps: sim.iter(),
        wall_s: t0.elapsed().as_secs_f64(),
        complete: true,
    };
    w.finish(&meta)?;
    Ok(meta)
}
