//! What `dempar run` prints when a run has finished: a loading test's summary line (and where
//! YADE resumed, if it did), or a parity run's steps, speed and closed-form figures.

use crate::error::DemparError;
use std::path::Path;

/// The summary of the run in `out`, either kind.
pub fn print_run(out: &Path) -> Result<(), DemparError> {
    match crate::results::loading::read_summary(out) {
        Ok(s) if !s.meta.resumed.is_empty() => {
            print_loading_summary(out, &s);
            let at = s.meta.resumed.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
            // Ours resumes bit for bit (tests/faults.rs); YADE's O.load does not keep the
            // collider's potential pairs (docs/reliability.md).
            if s.meta.engine == "yade" {
                println!(
                    "{}: YADE resumed from a checkpoint at step {at}: from there on its force sums can differ from a run made in one go in their last bits",
                    out.display()
                );
            } else {
                println!(
                    "{}: resumed from its checkpoint at step {at}, bit for bit as a run made in one go",
                    out.display()
                );
            }
        }
        Ok(s) => print_loading_summary(out, &s),
        _ => print_trace_summary(out)?,
    }
    Ok(())
}

fn print_loading_summary(out: &Path, s: &crate::results::loading::Summary) {
    println!(
            "{}: {} engine, {} steps in {:.1} s ({:.0} steps/s, {}), peak {:.4e} Pa at strain {:.4e}, final {:.4e} Pa, {} bonds broken",
            out.display(),
            s.meta.engine,
            s.meta.steps,
            s.meta.wall_s,
            s.meta.steps as f64 / s.meta.wall_s.max(1e-9),
            s.meta.stop_reason,
            s.peak_stress,
            s.strain_at_peak,
            s.final_stress,
            s.bonds_broken
        );
}

/// What a parity run did: steps and speed from its meta.json, and a closed form's figures.
fn print_trace_summary(out: &Path) -> Result<(), DemparError> {
    let meta: crate::results::trace::Meta = crate::results::loading::read_json(&out.join("meta.json"))?;
    println!(
        "{}: {} engine, {} steps in {:.3} s ({:.0} steps/s){}",
        out.display(),
        meta.engine,
        meta.steps,
        meta.wall_s,
        meta.steps as f64 / meta.wall_s.max(1e-9),
        if meta.complete { "" } else { ", incomplete" }
    );
    // A parity run writes a summary only when its case states a closed form.
    #[derive(serde::Deserialize)]
    struct Summary {
        closed_form: crate::compare::closed_form::ClosedFormRead,
    }
    let path = out.join("summary.json");
    if path.is_file() {
        let cf = crate::results::loading::read_json::<Summary>(&path)?.closed_form;
        for (name, f) in &cf.figures {
            println!(
                "  closed form {}: {name} = {:e}, expected {:e} within {:e}: {}",
                cf.check,
                f.value,
                f.expected,
                f.tolerance,
                if f.pass { "ok" } else { "FAILS" }
            );
        }
    }
    Ok(())
}
