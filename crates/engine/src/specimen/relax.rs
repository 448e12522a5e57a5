//! Relaxing a packing: pushing overlapping pairs apart, by sweeps (`legacy`) or by jamming
//! the radii up to their drawn size (`jam`).

use super::contacts::bond_pairs;
use super::grid::{overlap, Grid};
use super::pack::{Progress, Stopped, Watch};
use super::shape::Shape;
use super::{norm, squared_norm, Point, Specimen};

/// Pushes overlapping pairs apart for up to `sweeps` sweeps (Jacobi: displacements from the
/// positions at the start of each sweep, the lighter sphere moving more). Returns the sweeps done
/// and the largest overlap over the smaller radius seen in the last one.
pub(super) fn relax(
    pos: &mut [Point],
    radii: &[f64],
    shape: &Shape,
    grid: &mut Grid,
    stamp: &mut [u32],
    sweeps: usize,
    watch: &mut Watch,
) -> Result<(usize, f64), Stopped> {
    let n = pos.len();
    let mut disp = vec![Point::zeros(); n];
    let mut max_ratio = 0.0;
    for sweep in 0..sweeps {
        watch(Progress::Relaxing)?;
        grid.clear();
        for i in 0..n {
            grid.insert(i as u32, pos[i], radii[i]);
        }
        stamp.iter_mut().for_each(|s| *s = u32::MAX);
        max_ratio = 0.0f64;
        disp.iter_mut().for_each(|d| *d = Point::zeros());
        for i in 0..n {
            let (pi, ri) = (pos[i], radii[i]);
            grid.for_each_near(pi, ri, stamp, i as u32, |j| {
                let j = j as usize;
                if j <= i {
                    return;
                }
                let d = pos[j] - pi;
                let dist = norm(&d);
                let o = ri + radii[j] - dist;
                if o <= 0.0 {
                    return;
                }
                max_ratio = max_ratio.max(o / ri.min(radii[j]));
                let nrm = if dist > 0.0 { d / dist } else { Point::new(1.0, 0.0, 0.0) };
                // Weights by cross-section (r^2) in 2D and 3D alike: the lighter sphere moves more.
                let (wi, wj) = (ri * ri, radii[j] * radii[j]);
                // 0.6 damps the overshoot of simultaneous pushes.
                let push = 0.6 * o / (wi + wj);
                disp[i] -= (push * wj) * nrm;
                disp[j] += (push * wi) * nrm;
            });
        }
        if max_ratio < 1e-4 {
            return Ok((sweep + 1, max_ratio));
        }
        for i in 0..n {
            pos[i] = shape.confine(pos[i] + disp[i], radii[i]);
        }
    }
    Ok((sweeps, max_ratio))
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
pub(super) fn relax_jam(
    pos_out: &mut [Point],
    radii_in: &[f64],
    shape: &Shape,
    scale: f64,
    tol: f64,
    max_sweeps: usize,
    watch: &mut Watch,
) -> Result<(usize, f64), Stopped> {
    let n = pos_out.len();
    let is_2d = shape.is_2d();
    // Work in space order (bands along x, then y in 3D), so that the pairs of the list, sorted
    // by their lower id, touch memory in order; the result goes back in the caller's order.
    let rmax = radii_in.iter().cloned().fold(0.0, f64::max);
    let cell = rmax / 3.0;
    let key = |p: Point| ((p.x / cell).floor() as i64, if is_2d { 0 } else { (p.y / cell).floor() as i64 });
    let mut perm: Vec<usize> = (0..n).collect();
    perm.sort_by(|&a, &b| {
        let (pa, pb) = (pos_out[a], pos_out[b]);
        let last = if is_2d { pa.y.total_cmp(&pb.y) } else { pa.z.total_cmp(&pb.z) };
        key(pa).cmp(&key(pb)).then(last).then(a.cmp(&b))
    });
    let mut pos: Vec<Point> = perm.iter().map(|&k| pos_out[k]).collect();
    let radii: Vec<f64> = perm.iter().map(|&k| radii_in[k]).collect();
    let skin = JAM_SKIN * radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut list: Vec<(u32, u32)> = Vec::new();
    let mut list_pos: Vec<Point> = Vec::new();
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
            let moved = pos.iter().zip(&list_pos).map(|(a, b)| squared_norm(&(*a - *b))).fold(0.0, f64::max);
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
                let d2 = squared_norm(&d);
                if d2 >= target * target {
                    continue;
                }
                let dist = d2.sqrt();
                let o = target - dist;
                worst = worst.max(o / target);
                let nrm = if dist > 0.0 { d / dist } else { Point::new(1.0, 0.0, 0.0) };
                let corr = o / (ra + rb);
                pos[a] -= (corr * rb) * nrm;
                pos[b] += (corr * ra) * nrm;
            }
            for &i in &near_wall {
                let i = i as usize;
                pos[i] = shape.confine(pos[i], radii[i]);
            }
            sweeps += 1;
            watch(Progress::Relaxing)?;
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
    Ok((sweeps, lam))
}

/// Largest overlap over the smaller radius of the pair.
pub(super) fn max_overlap_ratio(pos: &[Point], radii: &[f64], shape: &Shape) -> f64 {
    let s = Specimen { pos: pos.to_vec(), radius: radii.to_vec(), phase: Vec::new() };
    bond_pairs(&s, shape, 1.0, 0.0)
        .iter()
        .map(|&(i, j)| {
            let (i, j) = (i as usize, j as usize);
            overlap(pos[i], radii[i], pos[j], radii[j]) / radii[i].min(radii[j])
        })
        .fold(0.0, f64::max)
}
