//! Random packing: sizes drawn from the grading until the sphere area (2D) or volume (3D)
//! reaches the target, placed largest first by random sequential addition, then relaxed by
//! pushing overlapping pairs apart. Above about 85% area coverage discs cannot all be separated,
//! so overlaps remain; they are bonded stress-free later. The spheres are then numbered in
//! space order (bands along x), so that neighbours have near ids: both engines then touch
//! memory in order, and a range of ids is a region (what a thread of our engine works on).

use super::grading::{power_law, Grading};
use super::rng::Rng;
use super::shape::Shape;
use crate::math::Vec3;
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Phase {
    Aggregate,
    Matrix,
    /// Aggregate carrying a one-layer interfacial transitional zone (the zone acts in its
    /// contacts with the matrix).
    Itz,
}

impl Phase {
    pub const ALL: [Phase; 3] = [Phase::Aggregate, Phase::Matrix, Phase::Itz];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Aggregate => "aggregate",
            Phase::Matrix => "matrix",
            Phase::Itz => "itz",
        }
    }

    pub fn parse(s: &str) -> Option<Phase> {
        Phase::ALL.into_iter().find(|p| p.name() == s)
    }
}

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
    /// `Jam` with the tolerance and budget measured on the paper's cases (README, Specimens).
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
pub struct Specimen {
    pub pos: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub phase: Vec<Phase>,
}

impl Specimen {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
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
}

impl std::fmt::Display for SpecimenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SpecimenError::Invalid(field, msg) => write!(f, "{field}: {msg}"),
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
    if g.d_max > smallest {
        return bad(
            "grading.d_max",
            format!("{} m does not fit in the shape, whose smallest dimension is {} m", g.d_max, smallest),
        );
    }
    let n = estimate_count(p);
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

/// A uniform grid of cells; each sphere is listed in every cell its box touches.
struct Grid {
    origin: Vec3,
    cell: f64,
    dims: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn new(shape: &Shape, cell: f64) -> Self {
        let ext = [shape.width(), shape.height(), shape.depth()];
        let dims = [0, 1, 2].map(|a| ((ext[a] / cell).ceil() as usize).max(1));
        Grid { origin: Vec3::ZERO, cell, dims, cells: vec![Vec::new(); dims[0] * dims[1] * dims[2]] }
    }

    fn range(&self, p: Vec3, r: f64) -> [(usize, usize); 3] {
        [0, 1, 2].map(|a| {
            let lo = ((p.get(a) - r - self.origin.get(a)) / self.cell).floor().max(0.0) as usize;
            let hi = ((p.get(a) + r - self.origin.get(a)) / self.cell).floor().max(0.0) as usize;
            (lo.min(self.dims[a] - 1), hi.min(self.dims[a] - 1))
        })
    }

    fn insert(&mut self, id: u32, p: Vec3, r: f64) {
        let [(x0, x1), (y0, y1), (z0, z1)] = self.range(p, r);
        for z in z0..=z1 {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    self.cells[(z * self.dims[1] + y) * self.dims[0] + x].push(id);
                }
            }
        }
    }

    fn clear(&mut self) {
        for c in self.cells.iter_mut() {
            c.clear();
        }
    }

    /// Calls `f(j)` once for every sphere listed near the box of (p, r).
    fn for_each_near(&self, p: Vec3, r: f64, stamp: &mut [u32], mark: u32, mut f: impl FnMut(u32)) {
        let [(x0, x1), (y0, y1), (z0, z1)] = self.range(p, r);
        for z in z0..=z1 {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    for &j in &self.cells[(z * self.dims[1] + y) * self.dims[0] + x] {
                        if stamp[j as usize] != mark {
                            stamp[j as usize] = mark;
                            f(j);
                        }
                    }
                }
            }
        }
    }
}

fn overlap(a: Vec3, ra: f64, b: Vec3, rb: f64) -> f64 {
    let d = (b - a).norm();
    ra + rb - d
}

/// Pushes overlapping pairs apart for up to `sweeps` sweeps (Jacobi: displacements from the
/// positions at the start of each sweep, the lighter sphere moving more). Returns the sweeps done
/// and the largest overlap over the smaller radius seen in the last one.
fn relax(
    pos: &mut [Vec3],
    radii: &[f64],
    shape: &Shape,
    grid: &mut Grid,
    stamp: &mut [u32],
    sweeps: usize,
) -> (usize, f64) {
    let n = pos.len();
    let mut disp = vec![Vec3::ZERO; n];
    let mut max_ratio = 0.0;
    for sweep in 0..sweeps {
        grid.clear();
        for i in 0..n {
            grid.insert(i as u32, pos[i], radii[i]);
        }
        stamp.iter_mut().for_each(|s| *s = u32::MAX);
        max_ratio = 0.0f64;
        disp.iter_mut().for_each(|d| *d = Vec3::ZERO);
        for i in 0..n {
            let (pi, ri) = (pos[i], radii[i]);
            grid.for_each_near(pi, ri, stamp, i as u32, |j| {
                let j = j as usize;
                if j <= i {
                    return;
                }
                let d = pos[j] - pi;
                let dist = d.norm();
                let o = ri + radii[j] - dist;
                if o <= 0.0 {
                    return;
                }
                max_ratio = max_ratio.max(o / ri.min(radii[j]));
                let nrm = if dist > 0.0 { d / dist } else { Vec3::new(1.0, 0.0, 0.0) };
                // Weights by cross-section (r^2) in 2D and 3D alike: the lighter sphere moves more.
                let (wi, wj) = (ri * ri, radii[j] * radii[j]);
                // 0.6 damps the overshoot of simultaneous pushes.
                let push = 0.6 * o / (wi + wj);
                disp[i] -= (push * wj) * nrm;
                disp[j] += (push * wi) * nrm;
            });
        }
        if max_ratio < 1e-4 {
            return (sweep + 1, max_ratio);
        }
        for i in 0..n {
            pos[i] = shape.confine(pos[i] + disp[i], radii[i]);
        }
    }
    (sweeps, max_ratio)
}

/// `Relaxation::Jam`: the first scale increase tried, its floor (below it the packing counts as
/// jammed), and its growth after a success.
const JAM_STEP: f64 = 0.005;
const JAM_MIN_STEP: f64 = 1e-4;
const JAM_GROW: f64 = 1.5;
/// Sweeps of one attempt at most; every `JAM_WINDOW` of them the worst overlap must have fallen
/// to `JAM_PROGRESS` of what it was, or the attempt is given up.
const JAM_ATTEMPT: usize = 2000;
const JAM_WINDOW: usize = 50;
const JAM_PROGRESS: f64 = 0.8;
/// Pair list: skin in smallest radii, and headroom of the scale it is built for.
const JAM_SKIN: f64 = 2.0;
const JAM_HEADROOM: f64 = 0.02;

/// Grows all radii together from `scale` towards full size, as far as they can be separated:
/// Gauss-Seidel projection, every pair closer than `lam (r_i + r_j)` moved apart by the whole
/// deficit, split in proportion to the other sphere's radius (so a small sphere squeezed
/// between large ones can still push them apart, which mass weights r^2 or r^3 all but
/// forbid), then the spheres near the boundary confined (nominal radius). After each increase
/// of `lam` the sweeps go on until no pair overlaps by more than `tol` of its target distance;
/// when they stall, the increase is halved, and below `JAM_MIN_STEP` the packing is jammed.
/// Ends with the last separated state. Returns (sweeps, its scale).
fn relax_jam(
    pos_out: &mut [Vec3],
    radii_in: &[f64],
    shape: &Shape,
    scale: f64,
    tol: f64,
    max_sweeps: usize,
) -> (usize, f64) {
    let n = pos_out.len();
    let is_2d = shape.is_2d();
    // Work in space order (bands along x, then y in 3D), so that the pairs of the list, sorted
    // by their lower id, touch memory in order; the result goes back in the caller's order.
    let rmax = radii_in.iter().cloned().fold(0.0, f64::max);
    let cell = rmax / 3.0;
    let key = |p: Vec3| ((p.x / cell).floor() as i64, if is_2d { 0 } else { (p.y / cell).floor() as i64 });
    let mut perm: Vec<usize> = (0..n).collect();
    perm.sort_by(|&a, &b| {
        let (pa, pb) = (pos_out[a], pos_out[b]);
        let last = if is_2d { pa.y.total_cmp(&pb.y) } else { pa.z.total_cmp(&pb.z) };
        key(pa).cmp(&key(pb)).then(last).then(a.cmp(&b))
    });
    let mut pos: Vec<Vec3> = perm.iter().map(|&k| pos_out[k]).collect();
    let radii: Vec<f64> = perm.iter().map(|&k| radii_in[k]).collect();
    let skin = JAM_SKIN * radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut list: Vec<(u32, u32)> = Vec::new();
    let mut list_pos: Vec<Vec3> = Vec::new();
    let mut list_lam = f64::NEG_INFINITY;
    // Spheres within the skin of the boundary when the list was built: the only ones the
    // boundary can reach until the next build.
    let mut near_wall: Vec<u32> = Vec::new();
    let mut lam = scale;
    let mut step = JAM_STEP;
    let mut sweeps = 0;
    let mut good_pos = pos.clone();
    while sweeps < max_sweeps {
        let try_lam = (lam + step).min(1.0);
        let mut converged = false;
        let mut window_start = f64::INFINITY;
        for t in 0..JAM_ATTEMPT {
            // The list holds every pair that can overlap while the spheres moved less than half
            // the skin and the scale stays within the headroom it was built with.
            let moved = pos.iter().zip(&list_pos).map(|(a, b)| (*a - *b).squared_norm()).fold(0.0, f64::max);
            if list_pos.len() != n || 4.0 * moved > skin * skin || try_lam > list_lam + JAM_HEADROOM {
                list_lam = try_lam;
                let s = Specimen { pos: pos.clone(), radius: radii.clone(), phase: Vec::new() };
                list = bond_pairs(&s, shape, list_lam + JAM_HEADROOM, skin);
                list_pos.clone_from(&pos);
                near_wall =
                    (0..n).filter(|&i| shape.confine(pos[i], radii[i] + skin) != pos[i]).map(|i| i as u32).collect();
            }
            let mut worst = 0.0f64;
            for &(a, b) in &list {
                let (a, b) = (a as usize, b as usize);
                let d = pos[b] - pos[a];
                let (ra, rb) = (radii[a], radii[b]);
                let target = try_lam * (ra + rb);
                let d2 = d.squared_norm();
                if d2 >= target * target {
                    continue;
                }
                let dist = d2.sqrt();
                let o = target - dist;
                worst = worst.max(o / target);
                let nrm = if dist > 0.0 { d / dist } else { Vec3::new(1.0, 0.0, 0.0) };
                let corr = o / (ra + rb);
                pos[a] -= (corr * rb) * nrm;
                pos[b] += (corr * ra) * nrm;
            }
            for &i in &near_wall {
                let i = i as usize;
                pos[i] = shape.confine(pos[i], radii[i]);
            }
            sweeps += 1;
            if worst < tol {
                converged = true;
                break;
            }
            if (t + 1) % JAM_WINDOW == 0 {
                if worst > JAM_PROGRESS * window_start {
                    break;
                }
                window_start = worst;
            }
        }
        if converged {
            lam = try_lam;
            good_pos.copy_from_slice(&pos);
            if lam >= 1.0 {
                break;
            }
            step *= JAM_GROW;
        } else {
            step *= 0.5;
            if step < JAM_MIN_STEP {
                break;
            }
        }
    }
    for (k, &o) in perm.iter().enumerate() {
        pos_out[o] = good_pos[k];
    }
    (sweeps, lam)
}

/// Largest overlap over the smaller radius of the pair.
fn max_overlap_ratio(pos: &[Vec3], radii: &[f64], shape: &Shape) -> f64 {
    let s = Specimen { pos: pos.to_vec(), radius: radii.to_vec(), phase: Vec::new() };
    bond_pairs(&s, shape, 1.0, 0.0)
        .iter()
        .map(|&(i, j)| {
            let (i, j) = (i as usize, j as usize);
            overlap(pos[i], radii[i], pos[j], radii[j]) / radii[i].min(radii[j])
        })
        .fold(0.0, f64::max)
}

/// Builds a specimen. Same parameters, same specimen, bit for bit.
pub fn generate(p: &SpecimenParams) -> Result<(Specimen, PackingStats), SpecimenError> {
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
    let mut pos: Vec<Vec3> = Vec::with_capacity(n);
    for (i, &r0) in radii.iter().enumerate() {
        let r = r0 * start_scale;
        let mut best = (f64::INFINITY, Vec3::ZERO);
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
                relax(&mut pos, &scaled, &p.shape, &mut grid, &mut stamp, 3);
                sweeps += 3;
            }
            let rest = p.relax_sweeps.saturating_sub(sweeps).max(1);
            let (done, max_ratio) = relax(&mut pos, &radii, &p.shape, &mut grid, &mut stamp, rest);
            sweeps += done;
            (sweeps, max_ratio)
        }
        &Relaxation::Jam { tol, max_sweeps } => {
            let (sweeps, lam) = relax_jam(&mut pos, &radii, &p.shape, start_scale, tol, max_sweeps);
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

/// Shrinks radii until no two spheres overlap: each overlapping pair (in sorted order) gives up
/// its overlap in proportion to the radii, and a radius only ever shrinks, so pairs already
/// treated stay apart. Returns the largest relative shrinkage. For the paper's p >= 90%, whose
/// overlaps "are not taken into account" (its sec. 3.1): an overlapping bond broken in tension
/// would otherwise come back as a contact pushing with the whole initial overlap.
pub fn remove_overlaps(s: &mut Specimen, shape: &Shape) -> f64 {
    let pairs = bond_pairs(s, shape, 1.0, 0.0);
    let original = s.radius.clone();
    for (i, j) in pairs {
        let (i, j) = (i as usize, j as usize);
        let d = (s.pos[j] - s.pos[i]).norm();
        let o = s.radius[i] + s.radius[j] - d;
        if o > 0.0 {
            // A hair more than the overlap, so that rounding cannot leave them touching.
            let cut = o * (1.0 + 1e-9) + 1e-15;
            let (ri, rj) = (s.radius[i], s.radius[j]);
            s.radius[i] = ri - cut * ri / (ri + rj);
            s.radius[j] = rj - cut * rj / (ri + rj);
        }
    }
    (0..s.len()).map(|k| 1.0 - s.radius[k] / original[k]).fold(0.0, f64::max)
}

/// Contact radii under which no two spheres overlap, for loading a packing that keeps initial
/// overlaps (p >= 90%) with bonds made stress-free across the resulting gaps and nominal masses.
///
/// The rule: an overlapping pair (i, j), overlap o = r_i + r_j - |x_j - x_i| > 0, asks each of
/// its spheres for a share of o in proportion to its radius, o r_i / (r_i + r_j) of i and
/// o r_j / (r_i + r_j) of j; each sphere gives the largest share any of its pairs asks of it,
/// c_i = r_i - max_j o_ij r_i / (r_i + r_j), and a sphere overlapping nothing keeps its radius.
/// Every pair then gets c_i + c_j <= r_i + r_j - o_ij = |x_j - x_i|: no overlap, and no sphere
/// shrinks more than one of its pairs needs (the relative shrink 1 - c_i / r_i is the largest
/// strain o_ij / (r_i + r_j) among its pairs). A pair whose spheres gave more for other pairs is
/// left with a gap. Pure: positions and radii are not changed. Rounding is settled by a few ulps
/// more on the pairs that would otherwise still touch by more than zero.
pub fn contact_radii(s: &Specimen) -> Vec<f64> {
    let mut c = s.radius.clone();
    if s.is_empty() {
        return c;
    }
    let pairs = bond_pairs(s, &bounding_prism(s), 1.0, 0.0);
    for &(i, j) in &pairs {
        let (i, j) = (i as usize, j as usize);
        let (ri, rj) = (s.radius[i], s.radius[j]);
        let o = ri + rj - (s.pos[j] - s.pos[i]).norm();
        if o > 0.0 {
            let f = o / (ri + rj);
            c[i] = c[i].min(ri - f * ri);
            c[j] = c[j].min(rj - f * rj);
        }
    }
    // Rounding can leave c_i + c_j a few ulps above the distance; take those ulps off the pair.
    for _ in 0..4 {
        let mut clean = true;
        for &(i, j) in &pairs {
            let (i, j) = (i as usize, j as usize);
            let excess = c[i] + c[j] - (s.pos[j] - s.pos[i]).norm();
            if excess > 0.0 {
                clean = false;
                let t = excess + 4.0 * f64::EPSILON * (c[i] + c[j]);
                let (ci, cj) = (c[i], c[j]);
                c[i] -= t * ci / (ci + cj);
                c[j] -= t * cj / (ci + cj);
            }
        }
        if clean {
            break;
        }
    }
    c
}

/// A box around the spheres, for the pair search grid.
fn bounding_prism(s: &Specimen) -> Shape {
    let mut hi = Vec3::ZERO;
    for (p, r) in s.pos.iter().zip(&s.radius) {
        hi = Vec3::new(hi.x.max(p.x + r), hi.y.max(p.y + r), hi.z.max(p.z + r));
    }
    let flat = s.pos.iter().all(|p| p.z == 0.0);
    Shape::Prism { width: hi.x.max(1e-9), height: hi.y.max(1e-9), depth: if flat { 0.0 } else { hi.z.max(1e-9) } }
}

/// How much a packing overlaps, over a bond list, and what `contact_radii` makes of it.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct OverlapStats {
    pub bonds: usize,
    /// Share of the bonded pairs whose nominal spheres overlap.
    pub overlapping: f64,
    /// Overlap of a bonded pair over the smaller radius of the pair (a gap counts as 0): mean,
    /// 95th percentile, largest.
    pub overlap_mean: f64,
    pub overlap_p95: f64,
    pub overlap_max: f64,
    /// Mean over the overlapping bonded pairs only.
    pub overlap_mean_overlapping: f64,
    /// Relative shrink 1 - c / r of `contact_radii`, over all spheres: mean and largest.
    pub shrink_mean: f64,
    pub shrink_max: f64,
    /// Gap between the contact radii of a bonded pair over its smaller nominal radius, mean.
    pub gap_mean: f64,
}

/// Overlap statistics of the bonded pairs `bonds` of `s`, with contact radii `contact`.
pub fn overlap_stats(s: &Specimen, bonds: &[(u32, u32)], contact: &[f64]) -> OverlapStats {
    let mut st = OverlapStats { bonds: bonds.len(), ..Default::default() };
    if !s.is_empty() {
        let shrink = (0..s.len()).map(|k| 1.0 - contact[k] / s.radius[k]);
        st.shrink_mean = shrink.clone().sum::<f64>() / s.len() as f64;
        st.shrink_max = shrink.fold(0.0, f64::max);
    }
    if bonds.is_empty() {
        return st;
    }
    let mut ov = Vec::with_capacity(bonds.len());
    let (mut n_over, mut gap) = (0usize, 0.0);
    for &(i, j) in bonds {
        let (i, j) = (i as usize, j as usize);
        let d = (s.pos[j] - s.pos[i]).norm();
        let rmin = s.radius[i].min(s.radius[j]);
        let o = s.radius[i] + s.radius[j] - d;
        if o > 0.0 {
            n_over += 1;
        }
        ov.push(o.max(0.0) / rmin);
        gap += (d - contact[i] - contact[j]) / rmin;
    }
    let n = bonds.len() as f64;
    st.overlapping = n_over as f64 / n;
    st.overlap_mean = ov.iter().sum::<f64>() / n;
    st.overlap_mean_overlapping = if n_over > 0 { ov.iter().sum::<f64>() / n_over as f64 } else { 0.0 };
    st.gap_mean = gap / n;
    ov.sort_by(|a, b| a.total_cmp(b));
    st.overlap_max = ov[ov.len() - 1];
    st.overlap_p95 = ov[((0.95 * (ov.len() - 1) as f64).round() as usize).min(ov.len() - 1)];
    st
}

/// Every pair with centre distance at most `factor * (r1 + r2) + gap`, as (lower id, higher id),
/// sorted. With `factor >= 1` and `gap >= 0` this includes every pair in contact.
///
/// The paper's cases use factor 1 and gap 0.115 mm: surfaces closer than about a tenth of a
/// millimetre are bonded. An absolute gap, unlike a factor of the radii, gives fine spheres
/// relatively more reach, and this is what reproduces the paper's coordination numbers rising
/// as d_min falls (4.51 to 5.25); 0.115 mm was fitted to them (all ten within 0.45).
pub fn bond_pairs(s: &Specimen, shape: &Shape, factor: f64, gap: f64) -> Vec<(u32, u32)> {
    let n = s.len();
    if n == 0 {
        return Vec::new();
    }
    let mut sorted = s.radius.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let median = sorted[n / 2];
    let rmax = sorted[n - 1];
    let mut grid = Grid::new(shape, (4.0 * median).max(rmax / 8.0));
    for i in 0..n {
        grid.insert(i as u32, s.pos[i], factor * s.radius[i] + 0.5 * gap);
    }
    let mut stamp = vec![u32::MAX; n];
    let mut pairs = Vec::new();
    for i in 0..n {
        let (pi, ri) = (s.pos[i], s.radius[i]);
        grid.for_each_near(pi, factor * ri + 0.5 * gap, &mut stamp, i as u32, |j| {
            let j = j as usize;
            if j > i {
                let reach = factor * (ri + s.radius[j]) + gap;
                if (s.pos[j] - pi).squared_norm() <= reach * reach {
                    pairs.push((i as u32, j as u32));
                }
            }
        });
    }
    pairs.sort_unstable();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(fill: f64, seed: u64) -> SpecimenParams {
        let mut p = SpecimenParams::paper(Shape::prism_2d(0.04, 0.04), 0.001, fill, seed);
        p.grading.d_max = 0.006;
        p
    }

    #[test]
    fn same_seed_same_specimen_bit_for_bit() {
        let (a, sa) = generate(&small(0.9, 5)).unwrap();
        let (b, sb) = generate(&small(0.9, 5)).unwrap();
        assert_eq!(a, b);
        assert_eq!(sa, sb);
        let (c, _) = generate(&small(0.9, 6)).unwrap();
        assert_ne!(a.pos, c.pos);
    }

    #[test]
    fn fill_and_aggregate_share_are_reached_and_spheres_stay_inside() {
        let p = small(0.95, 1);
        let (s, st) = generate(&p).unwrap();
        assert!(st.fill >= 0.95 && st.fill < 0.97, "{}", st.fill);
        assert!(st.aggregate_fraction >= 0.75 && st.aggregate_fraction < 0.80);
        for i in 0..s.len() {
            assert!(p.shape.contains(s.pos[i], s.radius[i]), "sphere {i} outside");
            assert_eq!(s.pos[i].z, 0.0);
            assert_eq!(s.phase[i] == Phase::Aggregate, 2.0 * s.radius[i] > 0.002);
        }
        // Numbered band by band along x, then along y (spatial_order).
        let band = |i: usize| (s.pos[i].x / p.grading.d_max).floor();
        for i in 1..s.len() {
            assert!(band(i - 1) < band(i) || (band(i - 1) == band(i) && s.pos[i - 1].y <= s.pos[i].y), "order at {i}");
        }
    }

    #[test]
    fn loose_packing_relaxes_to_no_overlap() {
        let (s, st) = generate(&small(0.5, 2)).unwrap();
        assert!(st.max_overlap_ratio < 1e-4, "{}", st.max_overlap_ratio);
        for (i, j) in bond_pairs(&s, &Shape::prism_2d(0.04, 0.04), 1.0, 0.0) {
            let (i, j) = (i as usize, j as usize);
            let o = overlap(s.pos[i], s.radius[i], s.pos[j], s.radius[j]);
            assert!(o >= 0.0 && o <= 1e-4 * s.radius[i].min(s.radius[j]) * 1.01);
        }
    }

    #[test]
    fn removing_overlaps_leaves_none() {
        let p = small(1.0, 3);
        let (mut s, _) = generate(&p).unwrap();
        assert!(!bond_pairs(&s, &p.shape, 1.0, 0.0).is_empty());
        let shrink = remove_overlaps(&mut s, &p.shape);
        assert!(shrink > 0.0 && shrink < 1.0);
        assert!(bond_pairs(&s, &p.shape, 1.0, 0.0).is_empty(), "overlaps remain");
    }

    #[test]
    fn contact_radii_follow_the_rule_on_three_discs() {
        // 0 and 1 overlap by 0.3 (radii 1 and 2: shares 0.1 and 0.2); 1 and 2 by 0.6 (radii 2
        // and 1: shares 0.4 and 0.2); 3 touches nothing.
        let s = Specimen {
            pos: vec![
                Vec3::new(1.0, 5.0, 0.0),
                Vec3::new(3.7, 5.0, 0.0),
                Vec3::new(6.1, 5.0, 0.0),
                Vec3::new(9.0, 9.0, 0.0),
            ],
            radius: vec![1.0, 2.0, 1.0, 0.5],
            phase: vec![Phase::Matrix; 4],
        };
        let c = contact_radii(&s);
        let want = [0.9, 1.6, 0.8, 0.5];
        for k in 0..4 {
            assert!((c[k] - want[k]).abs() < 1e-12, "{k}: {} vs {}", c[k], want[k]);
        }
        assert_eq!(c[3], 0.5);
        // Pair (0, 1) is left with the gap 1 took for (1, 2): 2.7 - 0.9 - 1.6 = 0.2.
        let st = overlap_stats(&s, &[(0, 1), (1, 2)], &c);
        assert!((st.gap_mean - 0.5 * (0.2 / 1.0 + 0.0)).abs() < 1e-9, "{}", st.gap_mean);
        assert!((st.overlap_max - 0.6).abs() < 1e-12 && st.overlapping == 1.0);
        assert!((st.shrink_max - 0.2).abs() < 1e-12);
    }

    #[test]
    fn contact_radii_leave_no_overlap_and_shrink_no_more_than_a_pair_asks() {
        for (fill, seed) in [(1.0, 3), (1.25, 4)] {
            let (s, _) = generate(&small(fill, seed)).unwrap();
            let c = contact_radii(&s);
            let mut want = s.radius.clone();
            let mut overlapping = 0;
            for i in 0..s.len() {
                for j in i + 1..s.len() {
                    let d = (s.pos[j] - s.pos[i]).norm();
                    assert!(c[i] + c[j] <= d, "({i}, {j}) overlap by {}", c[i] + c[j] - d);
                    let (ri, rj) = (s.radius[i], s.radius[j]);
                    let o = ri + rj - d;
                    if o > 0.0 {
                        overlapping += 1;
                        want[i] = want[i].min(ri - o * ri / (ri + rj));
                        want[j] = want[j].min(rj - o * rj / (ri + rj));
                    }
                }
            }
            assert!(overlapping > 100, "{overlapping}");
            for k in 0..s.len() {
                assert!((want[k] - c[k]).abs() <= 1e-12 * s.radius[k], "{k}: {} vs {}", c[k], want[k]);
            }
            assert_eq!(s, generate(&small(fill, seed)).unwrap().0, "contact_radii changed the specimen");
        }
    }

    fn jam(fill: f64, seed: u64) -> SpecimenParams {
        let mut p = small(fill, seed);
        p.relaxation = Relaxation::jam();
        p
    }

    #[test]
    fn legacy_is_the_default_and_jam_is_deterministic() {
        assert_eq!(small(0.9, 1).relaxation, Relaxation::Legacy);
        let (a, sa) = generate(&jam(1.0, 5)).unwrap();
        let (b, sb) = generate(&jam(1.0, 5)).unwrap();
        assert_eq!(a, b);
        assert_eq!(sa, sb);
        assert_ne!(a.pos, generate(&small(1.0, 5)).unwrap().0.pos);
    }

    #[test]
    fn jam_keeps_the_spheres_and_their_count() {
        for (fill, bone) in [(0.9, false), (1.25, false), (1.25, true)] {
            let shape = |mut p: SpecimenParams| {
                if bone {
                    p.shape = Shape::dog_bone(0.04, 0.0);
                }
                p
            };
            let (l, sl) = generate(&shape(small(fill, 2))).unwrap();
            let p = shape(jam(fill, 2));
            let (j, sj) = generate(&p).unwrap();
            // The same radii in the same space-ordered numbering scheme: only positions differ.
            let sorted = |s: &Specimen| {
                let mut r = s.radius.clone();
                r.sort_by(|a, b| a.total_cmp(b));
                r
            };
            assert_eq!(sorted(&l), sorted(&j));
            assert_eq!((sl.spheres, sl.aggregate, sl.matrix, sl.fill), (sj.spheres, sj.aggregate, sj.matrix, sj.fill));
            for i in 0..j.len() {
                assert!(p.shape.contains(j.pos[i], j.radius[i]), "sphere {i} outside");
                assert_eq!(j.pos[i].z, 0.0);
            }
        }
    }

    #[test]
    fn jam_separates_the_spheres_at_its_scale_and_shrinks_less() {
        let p = jam(1.25, 3);
        let (s, st) = generate(&p).unwrap();
        let lam = st.jam_scale.unwrap();
        assert!(lam > 0.75 && lam < 1.0, "{lam}");
        // Every pair at least (1 - tol) of lam (r_i + r_j) apart.
        for i in 0..s.len() {
            for k in i + 1..s.len() {
                let d = (s.pos[k] - s.pos[i]).norm();
                assert!(d >= lam * (1.0 - 1e-3) * (s.radius[i] + s.radius[k]) * (1.0 - 1e-12), "({i}, {k})");
            }
        }
        let shrink = |s: &Specimen| {
            let c = contact_radii(s);
            let v: Vec<f64> = (0..s.len()).map(|k| 1.0 - c[k] / s.radius[k]).collect();
            (v.iter().sum::<f64>() / v.len() as f64, v.iter().cloned().fold(0.0, f64::max))
        };
        let (mean, max) = shrink(&s);
        assert!(max <= 1.0 - lam * (1.0 - 1e-3) + 1e-9, "{max} vs {lam}");
        let (legacy_mean, legacy_max) = shrink(&generate(&small(1.25, 3)).unwrap().0);
        assert!(mean < 0.7 * legacy_mean && max < 0.5 * legacy_max, "{mean} {max} vs {legacy_mean} {legacy_max}");
    }

    #[test]
    fn jam_below_jamming_reaches_full_size_without_overlap() {
        let (s, st) = generate(&jam(0.6, 4)).unwrap();
        assert_eq!(st.jam_scale, Some(1.0));
        assert!(st.max_overlap_ratio < 2e-3 * 6.0, "{}", st.max_overlap_ratio);
        let c = contact_radii(&s);
        assert!((0..s.len()).all(|k| c[k] >= s.radius[k] * (1.0 - 1e-3)));
    }

    #[test]
    fn bond_pairs_match_an_all_pairs_search() {
        let p = small(1.0, 3);
        let (s, _) = generate(&p).unwrap();
        for (factor, gap) in [(1.0, 0.0), (1.05, 0.0), (1.0, 1.2e-4)] {
            let fast = bond_pairs(&s, &p.shape, factor, gap);
            let mut slow = Vec::new();
            for i in 0..s.len() {
                for j in i + 1..s.len() {
                    let reach = factor * (s.radius[i] + s.radius[j]) + gap;
                    if (s.pos[j] - s.pos[i]).squared_norm() <= reach * reach {
                        slow.push((i as u32, j as u32));
                    }
                }
            }
            assert_eq!(fast, slow);
        }
    }

    #[test]
    fn bad_parameters_are_refused_with_the_field() {
        let mut p = small(0.9, 1);
        p.grading.d_min = 0.01;
        assert!(matches!(validate(&p), Err(SpecimenError::Invalid("grading.d_max", _))));
        let mut p = small(2.5, 1);
        p.fill = 2.5;
        assert!(matches!(validate(&p), Err(SpecimenError::Invalid("fill", _))));
        let mut p = small(0.9, 1);
        p.grading.d_max = 0.05;
        assert!(matches!(validate(&p), Err(SpecimenError::Invalid("grading.d_max", _))));
        let mut p = small(0.9, 1);
        p.grading.d_min = 1e-6;
        p.grading.d_split = 0.002;
        assert!(matches!(validate(&p), Err(SpecimenError::Invalid("grading.d_min", m)) if m.contains("cannot fill")));
    }
}
