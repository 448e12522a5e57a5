//! How long a case runs and at what step: the time step (absolute, or a factor of the
//! nominal spheres' PWaveTimeStep), the steps, and the steps to record at.

use super::checker::Checker;
use super::schema::{CaseFile, TimeStep};
use super::specimen::BuiltSpecimen;
use super::{ResolvedSphere, ResolvedTimeStep, TimeStepKind};
use dempar_engine::SphereMass;

pub(super) fn time_step(t: TimeStep, c: &mut Checker) -> ResolvedTimeStep {
    let (kind, value, field) = match t {
        TimeStep::Absolute(v) => (TimeStepKind::Absolute, v, "time_step.absolute"),
        TimeStep::PWaveFactor(v) => (TimeStepKind::PWaveFactor, v, "time_step.p_wave_factor"),
    };
    c.positive(field, value);
    ResolvedTimeStep { kind, value }
}

/// With contact radii shrunk below the nominal ones, the nominal spheres' PWaveTimeStep (the
/// shrunk ones would give a smaller one), given to both engines as the absolute step it makes.
pub(super) fn nominal_time_step(
    t: ResolvedTimeStep,
    built: Option<&BuiltSpecimen>,
    f: &CaseFile,
    spheres: &[ResolvedSphere],
) -> ResolvedTimeStep {
    match (built, t.kind) {
        (Some(b), TimeStepKind::PWaveFactor) if b.contact_radii.is_some() && spheres.len() == b.specimen.len() => {
            let s = &b.specimen;
            let nominal = (0..s.len()).map(|i| {
                let m = &f.materials[spheres[i].material];
                (s.radius[i], SphereMass::of(s.radius[i], m.density).mass, m.young)
            });
            ResolvedTimeStep {
                kind: TimeStepKind::Absolute,
                value: t.value * dempar_engine::stability::p_wave_time_step_of(nominal),
            }
        }
        _ => t,
    }
}

/// The steps, the output interval and the further steps to record at, checked; those steps
/// sorted, without repeats.
pub(super) fn run_length(f: &CaseFile, c: &mut Checker) -> Vec<u64> {
    if f.steps == 0 {
        c.fail("steps", 0, "at least 1");
    }
    if f.output_interval == 0 {
        c.fail("output_interval", 0, "at least 1");
    }
    for (k, &n) in f.output_steps.iter().enumerate() {
        if n == 0 || n > f.steps {
            c.fail(&format!("output_steps[{k}]"), n, &format!("a step in 1..={}", f.steps));
        }
    }
    let mut output_steps = f.output_steps.clone();
    output_steps.sort_unstable();
    output_steps.dedup();
    output_steps
}
