//! What a packing's contacts are: the bond list, the overlap-free contact radii, and how much
//! the packing overlaps.

use super::grid::Grid;
use super::shape::Shape;
use super::{norm, squared_norm, Point, Specimen};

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
        let d = norm(&(s.pos[j] - s.pos[i]));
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
        let o = ri + rj - norm(&(s.pos[j] - s.pos[i]));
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
            let excess = c[i] + c[j] - norm(&(s.pos[j] - s.pos[i]));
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
pub(super) fn bounding_prism(s: &Specimen) -> Shape {
    let mut hi = Point::zeros();
    for (p, r) in s.pos.iter().zip(&s.radius) {
        hi = Point::new(hi.x.max(p.x + r), hi.y.max(p.y + r), hi.z.max(p.z + r));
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
        let d = norm(&(s.pos[j] - s.pos[i]));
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
                if squared_norm(&(s.pos[j] - pi)) <= reach * reach {
                    pairs.push((i as u32, j as u32));
                }
            }
        });
    }
    pairs.sort_unstable();
    pairs
}
