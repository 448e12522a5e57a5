//! How long a case runs and at what step: the time step (absolute, or a factor of the
//! nominal spheres' PWaveTimeStep), the steps, and the steps to record at.

use super::checker::Checker;
use super::schema::{CaseFile, TimeStep};
use super::specimen::BuiltSpecimen;
use super::{ResolvedDensityScaling, ResolvedSphere, ResolvedTimeStep, TimeStepKind};
use dempar_engine::SphereMass;

/// A time step of the field `field` (`time_step`, `density_scaling.target_dt`), checked.
pub(super) fn time_step(t: TimeStep, field: &str, c: &mut Checker) -> ResolvedTimeStep {
    let (kind, value, key) = match t {
        TimeStep::Absolute(v) => (TimeStepKind::Absolute, v, "absolute"),
        TimeStep::PWaveFactor(v) => (TimeStepKind::PWaveFactor, v, "p_wave_factor"),
    };
    c.positive(&format!("{field}.{key}"), value);
    ResolvedTimeStep { kind, value }
}

/// The density scaling's stepper, checked; its target step resolved as `time_step` is.
pub(super) fn density_scaling(
    f: &CaseFile,
    built: Option<&BuiltSpecimen>,
    spheres: &[ResolvedSphere],
    c: &mut Checker,
) -> Option<ResolvedDensityScaling> {
    let d = f.density_scaling?;
    let target = time_step(d.target_dt, "density_scaling.target_dt", c);
    c.positive("density_scaling.safety_coefficient", d.safety_coefficient);
    if d.update_interval == 0 {
        // (YADE would divide by it.)
        c.fail("density_scaling.update_interval", 0, "at least 1");
    }
    if let Some(m) = d.max_dt {
        c.positive("density_scaling.max_dt", m);
    }
    Some(ResolvedDensityScaling {
        target_dt: nominal_time_step(target, built, f, spheres),
        safety_coefficient: d.safety_coefficient,
        update_interval: d.update_interval,
        max_dt: d.max_dt,
    })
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
