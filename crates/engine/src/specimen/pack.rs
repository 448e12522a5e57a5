//! Random packing: sizes drawn from the grading until the sphere area (2D) or volume (3D)
//! reaches the target, placed largest first by random sequential addition, then relaxed by
//! pushing overlapping pairs apart. Above about 85% area coverage discs cannot all be separated,
//! so overlaps remain; they are bonded stress-free later. The spheres are then numbered in
//! space order (bands along x), so that neighbours have near ids: both engines then touch
//! memory in order, and a range of ids is a region (what a thread of our engine works on).

use super::grading::{power_law, Grading};
use super::grid::{overlap, Grid};
use super::relax::{max_overlap_ratio, relax, relax_jam};
use super::rng::Rng;
use super::shape::Shape;
use super::{Phase, Point, Specimen};
use std::f64::consts::PI;

/// How the placed spheres are grown to full size and relaxed.
#[derive(Clone, Debug, PartialEq)]
pub enum Relaxation {
    /// Growth in `relax_sweeps / 6` steps of 3 Jacobi sweeps (pushes weighted by r^2), then the
    /// rest of `relax_sweeps` at full size. What every recorded specimen was built with.
    Legacy,
    /// Growth to jamming: all radii grown together, by as little as needed, while the spheres
    /// are kept apart (no pair closer than `1 - tol` of its target distance), until they are at
    /// full size or can be grown no further; the packing is the last one separated. Above
    /// jamming the overlaps left at full size are then nearly the same strain o / (r_i + r_j)
    /// everywhere, 1 - `jam_scale` of `PackingStats`, and `contact_radii` shrinks every sphere by
    /// about that much (the paper's gradings jam at 88-89% area coverage in 2D, 72% volume in
    /// 3D, so about 1 - sqrt(0.885 / p) in 2D; p = 90% at d_min <= 0.25 mm is below jamming).
    /// Same radii, so same counts, as `Legacy`. `relax_sweeps` is not used; `max_sweeps` bounds
    /// the work.
    Jam { tol: f64, max_sweeps: usize },
}

impl Relaxation {
    /// `Jam` with the tolerance and budget measured on the paper's cases (docs/cases.md, Specimens).
    pub fn jam() -> Self {
        Relaxation::Jam { tol: 1e-3, max_sweeps: 40_000 }
    }
}

/// Everything a specimen is a function of.
#[derive(Clone, Debug, PartialEq)]
pub struct SpecimenParams {
    pub shape: Shape,
    pub grading: Grading,
    /// Share of the specimen area (volume) covered by aggregate, 0.75 in the paper.
    pub aggregate_fraction: f64,
    /// p: total sphere area (volume) over specimen area (volume), e.g. 0.90.
    pub fill: f64,
    pub seed: u64,
    /// Spheres larger than this are aggregate (2 mm in the paper's two-phase runs, 1 mm in its
    /// three-phase run).
    pub phase_split: f64,
    /// Aggregate diameters that carry an ITZ (5-12 mm in the paper's three-phase run).
    pub itz_range: Option<(f64, f64)>,
    pub relax_sweeps: usize,
    pub relaxation: Relaxation,
    /// Tries per sphere in the sequential addition.
    pub placement_tries: usize,
    /// Largest number of spheres allowed (a guard against gradings that would never finish).
    pub max_spheres: usize,
}

impl SpecimenParams {
    pub fn paper(shape: Shape, d_min: f64, fill: f64, seed: u64) -> Self {
        SpecimenParams {
            shape,
            grading: Grading::paper(d_min),
            aggregate_fraction: 0.75,
            fill,
            seed,
            phase_split: 0.002,
            itz_range: None,
            relax_sweeps: 300,
            relaxation: Relaxation::Legacy,
            placement_tries: 30,
            max_spheres: 3_000_000,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PackingStats {
    pub spheres: usize,
    pub aggregate: usize,
    pub matrix: usize,
    pub itz: usize,
    /// Achieved p and aggregate share.
    pub fill: f64,
    pub aggregate_fraction: f64,
    pub sweeps: usize,
    /// Largest overlap over the smaller radius, after relaxation.
    pub max_overlap_ratio: f64,
    /// `Relaxation::Jam`: the scale of the radii at which the spheres were last separated.
    pub jam_scale: Option<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum SpecimenError {
    /// A parameter out of range: (field, message).
    Invalid(&'static str, String),
    /// The watcher of `generate_watched` asked to stop.
    Stopped,
}

/// Where a packing is, for the watcher of `generate_watched`: every 1024 spheres placed, and
/// every relaxation sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Progress {
    Placing { placed: usize, of: usize },
    Relaxing,
}

/// The watcher asked to stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stopped;

/// Called as a packing goes (progress, a stop request): `Err(Stopped)` ends it.
pub type Watch<'a> = dyn FnMut(Progress) -> Result<(), Stopped> + 'a;

impl From<Stopped> for SpecimenError {
    fn from(_: Stopped) -> Self {
        SpecimenError::Stopped
    }
}

impl std::fmt::Display for SpecimenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SpecimenError::Invalid(field, msg) => write!(f, "{field}: {msg}"),
            SpecimenError::Stopped => write!(f, "stopped before the packing was done"),
        }
    }
}

fn sphere_measure(r: f64, is_2d: bool) -> f64 {
    if is_2d {
        PI * r * r
    } else {
        (4.0 / 3.0) * PI * r * r * r
    }
}

/// Expected number of spheres for a power-law fraction [a, b] covering `measure`.
fn expected_count(a: f64, b: f64, q: f64, measure: f64, is_2d: bool) -> f64 {
    let k = if is_2d { 2.0 } else { 3.0 };
    let moment = |m: f64| {
        if (m + 1.0).abs() < 1e-9 {
            (b / a).ln()
        } else {
            (b.powf(m + 1.0) - a.powf(m + 1.0)) / (m + 1.0)
        }
    };
    let mean = moment(k - q) / moment(-q);
    let per_sphere = if is_2d { PI / 4.0 * mean } else { PI / 6.0 * mean };
    measure / per_sphere
}

pub fn validate(p: &SpecimenParams) -> Result<(), SpecimenError> {
    let g = &p.grading;
    let bad = |f: &'static str, m: String| Err(SpecimenError::Invalid(f, m));
    if !(g.d_min.is_finite() && g.d_min > 0.0) {
        return bad("grading.d_min", format!("{} m: expected a positive diameter", g.d_min));
    }
    if !(g.d_max.is_finite() && g.d_max >= g.d_min) {
        return bad("grading.d_max", format!("{} m is below d_min = {} m", g.d_max, g.d_min));
    }
    // Each fraction's sizes are drawn as d^(1 - q): an exponent that overflows or underflows
    // that power at the grading's extremes draws NaN sizes (1e300 once panicked in the packing).
    for (field, q) in [("grading.q_aggregate", g.q_aggregate), ("grading.q_matrix", g.q_matrix)] {
        let power = |d: f64| d.powf(1.0 - q);
        let drawable = |d: f64| power(d).is_finite() && power(d) > 0.0;
        if !(q.is_finite() && drawable(g.d_min) && drawable(g.d_max)) {
            return bad(
                field,
                format!(
                    "{q:e}: expected an exponent for which d^(1 - q) is a finite, nonzero number from d_min to d_max (the paper's are 2.6 and 3.25)"
                ),
            );
        }
    }
    if !(p.fill.is_finite() && p.fill > 0.0 && p.fill <= 2.0) {
        return bad("fill", format!("{}: expected p in (0, 200%]", p.fill));
    }
    if !(p.aggregate_fraction.is_finite() && (0.0..=1.0).contains(&p.aggregate_fraction)) {
        return bad("aggregate_fraction", format!("{}: expected a share in [0, 1]", p.aggregate_fraction));
    }
    let s = &p.shape;
    let smallest = match s {
        Shape::Prism { width, height, depth } => {
            if s.is_2d() {
                width.min(*height)
            } else {
                width.min(*height).min(*depth)
            }
        }
        Shape::DogBone { neck, height, depth, .. } => {
            if s.is_2d() {
                neck.min(*height)
            } else {
                neck.min(*height).min(*depth)
            }
        }
    };
    if !(smallest.is_finite() && smallest > 0.0) {
        return bad("shape", "expected positive dimensions".into());
    }
    // Every dimension finite, the dog-bone's width too (a width of 1e300 made an area of NaN,
    // and no sphere was drawn to fill it).
    let measure = s.measure();
    if !(measure.is_finite() && measure > 0.0 && s.width().is_finite()) {
        return bad("shape", format!("an area (or volume) of {measure}: expected finite, positive dimensions"));
    }
    if g.d_max > smallest {
        return bad(
            "grading.d_max",
            format!("{} m does not fit in the shape, whose smallest dimension is {} m", g.d_max, smallest),
        );
    }
    let n = estimate_count(p);
    // (A fill of 1e-300 once passed here and failed later as an empty boundary layer.)
    if !(n >= 2.0) {
        return bad(
            "fill",
            format!(
                "{:e}: the grading would draw about {n:.0} spheres in the shape: expected a fill that draws at least two",
                p.fill
            ),
        );
    }
    if n > p.max_spheres as f64 {
        return bad(
            "grading.d_min",
            format!(
                "{} m would need about {:.0} spheres to fill the shape (limit {}): the grading cannot fill it",
                g.d_min, n, p.max_spheres
            ),
        );
    }
    Ok(())
}

fn fractions(p: &SpecimenParams) -> ((f64, f64), (f64, f64), f64, f64) {
    let g = &p.grading;
    let split = g.d_split.clamp(g.d_min, g.d_max);
    let agg_target = p.aggregate_fraction.min(p.fill);
    let (agg_share, mat_share) = if split >= g.d_max {
        (0.0, p.fill)
    } else if split <= g.d_min {
        (p.fill, 0.0)
    } else {
        (agg_target, p.fill - agg_target)
    };
    ((split, g.d_max), (g.d_min, split), agg_share, mat_share)
}

/// Expected sphere count of a specimen, from the grading alone.
pub fn estimate_count(p: &SpecimenParams) -> f64 {
    let is_2d = p.shape.is_2d();
    let m = p.shape.measure();
    let ((a0, a1), (m0, m1), sa, sm) = fractions(p);
    let mut n = 0.0;
    if sa > 0.0 {
        n += expected_count(a0, a1, p.grading.q_aggregate, sa * m, is_2d);
    }
    if sm > 0.0 {
        n += expected_count(m0, m1, p.grading.q_matrix, sm * m, is_2d);
    }
    n
}

/// Builds a specimen. Same parameters, same specimen, bit for bit.
pub fn generate(p: &SpecimenParams) -> Result<(Specimen, PackingStats), SpecimenError> {
    generate_watched(p, &mut |_| Ok(()))
}

/// `generate`, telling `watch` how far it is; the same specimen whatever `watch` does, unless
/// it stops it.
pub fn generate_watched(p: &SpecimenParams, watch: &mut Watch) -> Result<(Specimen, PackingStats), SpecimenError> {
    validate(p)?;
    let mut rng = Rng::new(p.seed);
    let is_2d = p.shape.is_2d();
    let total = p.shape.measure();
    let ((a0, a1), (m0, m1), sa, sm) = fractions(p);
    let mut radii = Vec::new();
    let mut covered = 0.0;
    while covered < sa * total {
        let r = 0.5 * power_law(&mut rng, a0, a1, p.grading.q_aggregate);
        covered += sphere_measure(r, is_2d);
        radii.push(r);
    }
    let agg_covered = covered;
    while covered < (sa + sm) * total {
        let r = 0.5 * power_law(&mut rng, m0, m1, p.grading.q_matrix);
        covered += sphere_measure(r, is_2d);
        radii.push(r);
    }
    radii.sort_by(|a, b| b.total_cmp(a));
    let n = radii.len();
    if n == 0 {
        return Err(SpecimenError::Invalid(
            "fill",
            format!("{}: no sphere of the grading is drawn to fill the shape", p.fill),
        ));
    }

    // Cells about twice the median diameter: small spheres meet few others per cell.
    let median = radii[n / 2];
    let mut grid = Grid::new(&p.shape, (4.0 * median).max(p.grading.d_max / 16.0));
    let mut stamp = vec![u32::MAX; n];
    // Place at a reduced scale (half the target coverage), where sequential addition mostly
    // finds free room, then grow.
    let start_scale = if p.fill <= 0.5 {
        1.0
    } else if is_2d {
        (0.5 / p.fill).sqrt()
    } else {
        (0.5 / p.fill).cbrt()
    };
    let mut pos: Vec<Point> = Vec::with_capacity(n);
    for (i, &r0) in radii.iter().enumerate() {
        if i % 1024 == 0 {
            watch(Progress::Placing { placed: i, of: n })?;
        }
        let r = r0 * start_scale;
        let mut best = (f64::INFINITY, Point::zeros());
        for t in 0..p.placement_tries {
            let c = p.shape.sample(&mut rng, r);
            let mut worst = 0.0f64;
            let mark = (i * p.placement_tries + t) as u32 % (u32::MAX - 1);
            grid.for_each_near(c, r, &mut stamp, mark, |j| {
                let o = overlap(c, r, pos[j as usize], radii[j as usize]);
                worst = worst.max(o);
            });
            if worst < best.0 {
                best = (worst, c);
            }
            if worst <= 0.0 {
                break;
            }
        }
        pos.push(best.1);
        grid.insert(i as u32, best.1, r);
    }

    // Grow all radii from the placed scale to full size, relaxing as they grow: the overlaps
    // that remain above jamming end up spread over the whole packing instead of concentrated
    // where the last spheres were squeezed in.
    let mut jam_scale = None;
    let (sweeps, max_ratio) = match &p.relaxation {
        Relaxation::Legacy => {
            let growth_steps = p.relax_sweeps / 6;
            let mut sweeps = 0;
            let mut scaled = vec![0.0; n];
            for k in 1..=growth_steps {
                let s = start_scale + (1.0 - start_scale) * k as f64 / growth_steps as f64;
                for i in 0..n {
                    scaled[i] = radii[i] * s;
                }
                relax(&mut pos, &scaled, &p.shape, &mut grid, &mut stamp, 3, watch)?;
                sweeps += 3;
            }
            let rest = p.relax_sweeps.saturating_sub(sweeps).max(1);
            let (done, max_ratio) = relax(&mut pos, &radii, &p.shape, &mut grid, &mut stamp, rest, watch)?;
            sweeps += done;
            (sweeps, max_ratio)
        }
        &Relaxation::Jam { tol, max_sweeps } => {
            let (sweeps, lam) = relax_jam(&mut pos, &radii, &p.shape, start_scale, tol, max_sweeps, watch)?;
            jam_scale = Some(lam);
            (sweeps, max_overlap_ratio(&pos, &radii, &p.shape))
        }
    };

    let phase: Vec<Phase> = radii
        .iter()
        .map(|&r| {
            let d = 2.0 * r;
            if d > p.phase_split {
                match p.itz_range {
                    Some((lo, hi)) if d >= lo && d <= hi => Phase::Itz,
                    _ => Phase::Aggregate,
                }
            } else {
                Phase::Matrix
            }
        })
        .collect();
    let count = |ph: Phase| phase.iter().filter(|x| **x == ph).count();
    let stats = PackingStats {
        spheres: n,
        aggregate: count(Phase::Aggregate),
        matrix: count(Phase::Matrix),
        itz: count(Phase::Itz),
        fill: covered / total,
        aggregate_fraction: agg_covered / total,
        sweeps,
        max_overlap_ratio: max_ratio,
        jam_scale,
    };
    let mut sp = Specimen { pos, radius: radii, phase };
    spatial_order(&mut sp, p.grading.d_max, is_2d);
    Ok((sp, stats))
}

/// Renumbers the spheres band by band along x (cells of width `cell`), then along y (and z):
/// neighbours get near ids, so a step touches memory in order and ranges of ids are regions.
fn spatial_order(s: &mut Specimen, cell: f64, is_2d: bool) {
    let key = |i: usize| {
        let p = s.pos[i];
        let (cx, cy) = ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
        if is_2d {
            (cx, 0, p.y)
        } else {
            (cx, cy, p.z)
        }
    };
    let mut order: Vec<usize> = (0..s.len()).collect();
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        (ka.0, ka.1).cmp(&(kb.0, kb.1)).then(ka.2.total_cmp(&kb.2))
    });
    s.pos = order.iter().map(|&i| s.pos[i]).collect();
    s.radius = order.iter().map(|&i| s.radius[i]).collect();
    s.phase = order.iter().map(|&i| s.phase[i]).collect();
}
