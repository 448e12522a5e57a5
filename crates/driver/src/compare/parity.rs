//! Step-by-step comparison of two traces of one case: the largest relative difference of every
//! traced quantity, the first step and quantity that differ, the first bond failure in each, and
//! optionally a boundary stress.

use super::rel_diff;
use crate::case::{BoundaryStress, ResolvedCompare};
use crate::results::references::{trace_digests, ParityReference};
use crate::results::trace::{first_break_step, BodyRow, IxRow, StepRecord, Trace, BODY_FIELDS, IX_FIELDS};
use serde::Serialize;
use std::collections::HashMap;

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BreakSteps {
    pub rust: Option<u64>,
    pub yade: Option<u64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ParityMetrics {
    /// Over body forces and torques, and interaction normal and shear forces and moments.
    pub max_rel_force_diff: f64,
    /// Over positions, velocities, angular velocities, orientations, and contact geometry.
    pub max_rel_position_diff: f64,
    pub first_divergent_step: Option<u64>,
    /// What differed first, e.g. "step 12: body 1 vx: rust 0.1, yade 0.10000000000000002".
    pub first_divergence: Option<String>,
    pub first_break_step: BreakSteps,
    pub steps_compared: usize,
    /// Largest relative difference of the boundary stress (within its range), when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary_stress_max_rel_diff: Option<f64>,
    /// Last step included in the boundary-stress comparison.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary_stress_last_step: Option<u64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CaseVerdict {
    pub pass: bool,
    pub metrics: ParityMetrics,
    /// Why it failed, one line each.
    pub failures: Vec<String>,
}

struct Tracker {
    tol: f64,
    max_force: f64,
    max_pos: f64,
    first: Option<(u64, String)>,
}

impl Tracker {
    fn diverge(&mut self, step: u64, what: String) {
        if self.first.is_none() {
            self.first = Some((step, what));
        }
    }
    fn check(&mut self, step: u64, force: bool, what: impl FnOnce() -> String, r: f64, y: f64) {
        let d = rel_diff(r, y);
        if force {
            self.max_force = self.max_force.max(d);
        } else {
            self.max_pos = self.max_pos.max(d);
        }
        if d > self.tol && self.first.is_none() {
            self.first = Some((step, format!("{}: rust {r:e}, yade {y:e}", what())));
        }
    }
}

/// The boundary stress `-sum(f[axis])/area` at every recorded step, summed in the listed order.
pub fn boundary_stress(t: &Trace, b: &BoundaryStress) -> Vec<(u64, f64)> {
    t.steps
        .iter()
        .map(|s| {
            let mut sum = 0.0;
            for &id in &b.bodies {
                if let Some(row) = s.bodies.iter().find(|r| r.id as usize == id) {
                    sum += row.v[13 + b.axis.index()];
                }
            }
            (s.step, -sum / b.area)
        })
        .collect()
}

impl Tracker {
    /// The bodies and interactions of one step recorded by both engines.
    fn compare_step(&mut self, step: u64, rs: &StepRecord, ys: &StepRecord) {
        let ybodies: HashMap<u32, &BodyRow> = ys.bodies.iter().map(|r| (r.id, r)).collect();
        for rb in &rs.bodies {
            let Some(yb) = ybodies.get(&rb.id) else {
                self.diverge(step, format!("step {step}: body {} missing from yade", rb.id));
                continue;
            };
            for f in 0..19 {
                self.check(
                    step,
                    f >= 13,
                    || format!("step {step}: body {} {}", rb.id, BODY_FIELDS[f]),
                    rb.v[f],
                    yb.v[f],
                );
            }
        }
        if rs.bodies.len() != ys.bodies.len() {
            self.diverge(step, format!("step {step}: {} bodies in rust, {} in yade", rs.bodies.len(), ys.bodies.len()));
        }
        let yix: HashMap<(u32, u32), &IxRow> = ys.interactions.iter().map(|r| ((r.id1, r.id2), r)).collect();
        for ri in &rs.interactions {
            let Some(yi) = yix.get(&(ri.id1, ri.id2)) else {
                self.diverge(step, format!("step {step}: interaction ({},{}) real in rust only", ri.id1, ri.id2));
                self.max_force = self.max_force.max(1.0);
                continue;
            };
            if ri.cohesive != yi.cohesive {
                self.diverge(
                    step,
                    format!(
                        "step {step}: interaction ({},{}) cohesive: rust {}, yade {}",
                        ri.id1, ri.id2, ri.cohesive, yi.cohesive
                    ),
                );
            }
            for f in 0..20 {
                let force = (7..13).contains(&f) || f >= 14;
                self.check(
                    step,
                    force,
                    || format!("step {step}: interaction ({},{}) {}", ri.id1, ri.id2, IX_FIELDS[f]),
                    ri.v[f],
                    yi.v[f],
                );
            }
        }
        let rset: std::collections::HashSet<(u32, u32)> = rs.interactions.iter().map(|r| (r.id1, r.id2)).collect();
        for yi in &ys.interactions {
            if !rset.contains(&(yi.id1, yi.id2)) {
                self.diverge(step, format!("step {step}: interaction ({},{}) real in yade only", yi.id1, yi.id2));
                self.max_force = self.max_force.max(1.0);
            }
        }
    }
}

/// The largest relative difference of the boundary stress over the steps both recorded (before
/// the first break if asked), and the last step compared; a failure at the first step beyond
/// the tolerance.
fn compare_boundary_stress(
    rust: &Trace,
    yade: &Trace,
    b: &BoundaryStress,
    breaks: &BreakSteps,
    failures: &mut Vec<String>,
) -> (f64, Option<u64>) {
    let limit = if b.until_first_break { [breaks.rust, breaks.yade].into_iter().flatten().min() } else { None };
    let y: HashMap<u64, f64> = boundary_stress(yade, b).into_iter().collect();
    let (mut max, mut last) = (0.0f64, None);
    for (step, s) in boundary_stress(rust, b) {
        if limit.is_some_and(|l| step >= l) {
            break;
        }
        if let Some(ys) = y.get(&step) {
            let d = rel_diff(s, *ys);
            max = max.max(d);
            last = Some(step);
            if d > b.rel_tol {
                failures.push(format!(
                    "step {step}: boundary stress rust {s:e}, yade {ys:e} (rel {d:e} > {:e})",
                    b.rel_tol
                ));
                break;
            }
        }
    }
    (max, last)
}

pub fn compare(rust: &Trace, yade: &Trace, opts: &ResolvedCompare) -> CaseVerdict {
    let mut tr = Tracker { tol: opts.trajectory_rel_tol, max_force: 0.0, max_pos: 0.0, first: None };
    tr.check(0, false, || "time step dt".into(), rust.meta.dt, yade.meta.dt);
    for (name, a, b) in
        [("mass", &rust.meta.mass, &yade.meta.mass), ("inertia", &rust.meta.inertia, &yade.meta.inertia)]
    {
        if a.len() != b.len() {
            tr.diverge(0, format!("{name}: {} bodies in rust, {} in yade", a.len(), b.len()));
        }
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            tr.check(0, false, || format!("body {i} {name}"), *x, *y);
        }
    }
    let yade_steps: HashMap<u64, usize> = yade.steps.iter().enumerate().map(|(k, s)| (s.step, k)).collect();
    let mut compared = 0;
    for rs in &rust.steps {
        match yade_steps.get(&rs.step) {
            Some(&k) => {
                compared += 1;
                tr.compare_step(rs.step, rs, &yade.steps[k]);
            }
            None => tr.diverge(rs.step, format!("step {} recorded by rust only", rs.step)),
        }
    }
    if rust.steps.len() != yade.steps.len() {
        tr.diverge(0, format!("{} steps recorded by rust, {} by yade", rust.steps.len(), yade.steps.len()));
    }
    let breaks = BreakSteps { rust: first_break_step(rust), yade: first_break_step(yade) };

    let mut failures = Vec::new();
    let (mut bs_max, mut bs_last) = (None, None);
    if let Some(b) = &opts.boundary_stress {
        let (max, last) = compare_boundary_stress(rust, yade, b, &breaks, &mut failures);
        (bs_max, bs_last) = (Some(max), last);
    }
    let first = tr.first.clone();
    if opts.require_trajectory {
        if let Some((_, what)) = &first {
            failures.push(format!("trajectories differ beyond {:e}: first at {what}", opts.trajectory_rel_tol));
        }
    }
    if breaks.rust != breaks.yade {
        failures.push(format!("first bond failure: rust at step {:?}, yade at step {:?}", breaks.rust, breaks.yade));
    }
    if !rust.meta.complete || !yade.meta.complete {
        failures.push("a run is incomplete".into());
    }
    CaseVerdict {
        pass: failures.is_empty(),
        metrics: ParityMetrics {
            max_rel_force_diff: tr.max_force,
            max_rel_position_diff: tr.max_pos,
            first_divergent_step: first.as_ref().map(|f| f.0),
            first_divergence: first.map(|f| f.1),
            first_break_step: breaks,
            steps_compared: compared,
            boundary_stress_max_rel_diff: bs_max,
            boundary_stress_last_step: bs_last,
        },
        failures,
    }
}

/// Our trace against a recorded reference's per-step digests (see `references`): equal digests
/// mean equal doubles. The size of a difference is not recorded, so a mismatch reports the step
/// and leaves the relative differences unknown (NaN, null in JSON).
pub fn compare_digests(rust: &Trace, rec: &ParityReference) -> CaseVerdict {
    let ours = trace_digests(rust);
    let mut first = None;
    if rust.meta.dt != rec.meta.dt {
        first = Some((0, format!("time step dt: rust {:e}, yade {:e}", rust.meta.dt, rec.meta.dt)));
    } else if rust.meta.mass != rec.meta.mass || rust.meta.inertia != rec.meta.inertia {
        first = Some((0, "masses or inertias differ from the recorded YADE run".to_string()));
    }
    if first.is_none() {
        for (k, (step, d)) in rec.digests.iter().enumerate() {
            match ours.get(k) {
                Some((s, o)) if s == step && o == d => {}
                Some((s, _)) if s == step => {
                    first = Some((*step, format!("step {step}: trace differs from the recorded YADE digest (run --yade live to see the quantity)")));
                    break;
                }
                _ => {
                    first = Some((*step, format!("step {step}: recorded by yade, not at the same place in our trace")));
                    break;
                }
            }
        }
        if first.is_none() && ours.len() != rec.digests.len() {
            first = Some((0, format!("{} steps recorded by rust, {} by yade", ours.len(), rec.digests.len())));
        }
    }
    let breaks = BreakSteps { rust: first_break_step(rust), yade: rec.first_break_step };
    let mut failures = Vec::new();
    if let Some((_, what)) = &first {
        failures.push(format!("trajectories differ from the recorded YADE run: first at {what}"));
    }
    if breaks.rust != breaks.yade {
        failures.push(format!("first bond failure: rust at step {:?}, yade at step {:?}", breaks.rust, breaks.yade));
    }
    let unknown = if first.is_some() { f64::NAN } else { 0.0 };
    CaseVerdict {
        pass: failures.is_empty(),
        metrics: ParityMetrics {
            max_rel_force_diff: unknown,
            max_rel_position_diff: unknown,
            first_divergent_step: first.as_ref().map(|f| f.0),
            first_divergence: first.map(|f| f.1),
            first_break_step: breaks,
            steps_compared: rec.digests.len(),
            boundary_stress_max_rel_diff: None,
            boundary_stress_last_step: None,
        },
        failures,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::trace::{BodyRow, IxRow, Meta, StepRecord};

    fn trace(x: f64, cohesive_at_2: bool) -> Trace {
        let meta = Meta {
            engine: "t".into(),
            engine_version: "0".into(),
            threads: 1,
            dt: 1e-5,
            mass: vec![1.0, 1.0],
            inertia: vec![1.0, 1.0],
            steps: 2,
            wall_s: 0.0,
            complete: true,
            detail: None,
        };
        let steps = (0..3)
            .map(|s| StepRecord {
                step: s,
                bodies: vec![BodyRow { id: 0, v: [0.0; 19] }, BodyRow { id: 1, v: [if s == 2 { x } else { 0.5 }; 19] }],
                interactions: vec![IxRow { id1: 0, id2: 1, cohesive: s < 2 || cohesive_at_2, v: [1.0; 20] }],
            })
            .collect();
        Trace { meta, steps }
    }

    fn opts() -> ResolvedCompare {
        ResolvedCompare {
            trajectory_rel_tol: 0.0,
            require_trajectory: true,
            boundary_stress: None,
            tolerances: Default::default(),
            closed_form: None,
        }
    }

    #[test]
    fn identical_traces_pass_with_zero_differences() {
        let v = compare(&trace(0.5, true), &trace(0.5, true), &opts());
        assert!(v.pass, "{:?}", v.failures);
        assert_eq!(v.metrics.max_rel_force_diff, 0.0);
        assert_eq!(v.metrics.max_rel_position_diff, 0.0);
        assert_eq!(v.metrics.first_divergent_step, None);
    }

    #[test]
    fn one_ulp_is_found_with_its_step_and_quantity() {
        let bumped = f64::from_bits(0.5f64.to_bits() + 1);
        let v = compare(&trace(bumped, true), &trace(0.5, true), &opts());
        assert!(!v.pass);
        assert_eq!(v.metrics.first_divergent_step, Some(2));
        assert!(v.metrics.first_divergence.as_deref().unwrap().starts_with("step 2: body 1 x:"));
        assert!(v.metrics.max_rel_position_diff > 0.0 && v.metrics.max_rel_force_diff > 0.0);
    }

    #[test]
    fn a_different_break_step_fails() {
        let v = compare(&trace(0.5, false), &trace(0.5, true), &opts());
        assert_eq!(v.metrics.first_break_step, BreakSteps { rust: Some(2), yade: None });
        assert!(!v.pass);
    }

    #[test]
    fn rel_diff_treats_signed_zeros_as_equal() {
        assert_eq!(rel_diff(0.0, -0.0), 0.0);
        assert_eq!(rel_diff(1.0, 2.0), 0.5);
        assert_eq!(rel_diff(f64::NAN, 1.0), f64::INFINITY);
    }
}
