//! What a loading run of ours measures, with the YADE script's formulas: the platens' stress
//! and the curve rows, the peak at every step, the bonds and their breaks.

use crate::case::ResolvedLoading;
use crate::results::float::repr;
use crate::results::loading::{CurveRow, Peak};
use dempar_engine::{Simulation, Vec3};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// What a loading test measures on the bodies, with the script's formulas and summation order.
pub(super) struct Probe<'a> {
    pub(super) lt: &'a ResolvedLoading,
    pub(super) sign: f64,
    y0_top: f64,
    y0_bottom: f64,
    pub(super) free: Vec<usize>,
    /// Bodies not in a boundary layer: the kinetic energy is theirs (the layers' motion is
    /// prescribed).
    pub(super) specimen: Vec<usize>,
    pub(super) gravity: Vec3,
}

impl Probe<'_> {
    pub(super) fn new<'a>(lt: &'a ResolvedLoading, sim: &Simulation, gravity: Vec3) -> Probe<'a> {
        Probe {
            lt,
            sign: lt.test.sign(),
            y0_top: y_of(sim, lt.top[0]),
            y0_bottom: y_of(sim, lt.bottom[0]),
            free: (0..sim.bodies().len()).filter(|&i| !sim.bodies().blocked[i].is_all()).collect(),
            specimen: (0..sim.bodies().len()).filter(|i| !lt.top.contains(i) && !lt.bottom.contains(i)).collect(),
            gravity,
        }
    }

    /// The strain and the two reactions' stresses: what the peak is tracked on at every step.
    pub(super) fn platens(&self, sim: &Simulation) -> (f64, f64, f64) {
        let mut s = 0.0;
        for &i in &self.lt.top {
            s += sim.force_on(i).0.y;
        }
        let mut sb = 0.0;
        for &i in &self.lt.bottom {
            sb += sim.force_on(i).0.y;
        }
        let dy_top = y_of(sim, self.lt.top[0]) - self.y0_top;
        let dy_bottom = y_of(sim, self.lt.bottom[0]) - self.y0_bottom;
        let strain = -self.sign * (dy_top - dy_bottom) / self.lt.height;
        (strain, self.sign * s / self.lt.area, -self.sign * sb / self.lt.area)
    }

    /// The mean of the two reactions.
    pub(super) fn stress(top: f64, bottom: f64) -> f64 {
        0.5 * (top + bottom)
    }

    /// One curve row.
    pub(super) fn measure(&self, sim: &Simulation, bonds_initial: usize) -> CurveRow {
        let b = sim.bodies();
        let (strain, stress_top, stress_bottom) = self.platens(sim);
        let mut ke = 0.0;
        for &i in &self.specimen {
            ke += 0.5 * b.mass[i] * b.vel[i].squared_norm() + 0.5 * b.inertia[i] * b.ang_vel[i].squared_norm();
        }
        let ix = sim.interactions();
        let (mut elastic, mut real, mut intact, mut fsum) = (0.0, 0usize, 0usize, 0.0);
        for k in 0..ix.len() {
            if !ix.real[k] {
                continue;
            }
            real += 1;
            if !ix.cohesion_broken[k] {
                intact += 1;
            }
            elastic += 0.5 * ix.normal_force[k].squared_norm() / ix.kn[k];
            if ix.ks[k] > 0.0 {
                elastic += 0.5 * ix.shear_force[k].squared_norm() / ix.ks[k];
            }
            fsum += (ix.normal_force[k] + ix.shear_force[k]).norm();
        }
        let mut usum = 0.0;
        for &i in &self.free {
            usum += (b.force[i] + b.mass[i] * self.gravity).norm();
        }
        let mut unbalanced = 0.0;
        if real > 0 && !self.free.is_empty() && fsum > 0.0 {
            unbalanced = (usum / self.free.len() as f64) / (fsum / real as f64);
        }
        CurveRow {
            step: sim.iter(),
            time: sim.iter() as f64 * sim.settings.dt,
            strain,
            stress: Probe::stress(stress_top, stress_bottom),
            stress_top,
            stress_bottom,
            // Over all bodies, walls included (docs/model.md 6.4).
            coordination: 2.0 * real as f64 / (b.len() + sim.walls().len()) as f64,
            bonds_intact: intact as u64,
            bonds_broken: bonds_initial as i64 - intact as i64,
            kinetic_energy: ke,
            elastic_energy: elastic,
            unbalanced_force: unbalanced,
        }
    }
}

/// An extensometer over the middle third: two bands of spheres, and the strain between their mean
/// displacements. Its rule is fixed, not a case field (so a case's hash, and its YADE reference,
/// do not depend on it): the spheres outside the boundary layers whose centre lies within the
/// largest radius of a third of the specimen's extent along y (from the lowest sphere's bottom
/// to the highest one's top), at the start. The template's `gauge_bands` is the same rule.
pub(super) struct Gauge {
    lower: Vec<usize>,
    upper: Vec<usize>,
    y0: Vec<f64>,
    /// The distance between the bands' mean centres at the start.
    length: f64,
    sign: f64,
}

impl Gauge {
    /// The bands at the start, or None if either is empty (a specimen thinner than its largest
    /// sphere's three diameters).
    pub(super) fn new(lt: &ResolvedLoading, sim: &Simulation) -> Option<Gauge> {
        let b = sim.bodies();
        let y0: Vec<f64> = b.pos.iter().map(|p| p.y).collect();
        let (mut lo, mut hi, mut hw) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for i in 0..b.len() {
            lo = lo.min(y0[i] - b.radius[i]);
            hi = hi.max(y0[i] + b.radius[i]);
            hw = hw.max(b.radius[i]);
        }
        let band = |c: f64| -> Vec<usize> {
            (0..b.len()).filter(|i| !lt.top.contains(i) && !lt.bottom.contains(i) && (y0[*i] - c).abs() <= hw).collect()
        };
        let (lower, upper) = (band(lo + (hi - lo) / 3.0), band(lo + 2.0 * (hi - lo) / 3.0));
        if lower.is_empty() || upper.is_empty() {
            return None;
        }
        let length = mean(&upper, |i| y0[i]) - mean(&lower, |i| y0[i]);
        Some(Gauge { lower, upper, y0, length, sign: lt.test.sign() })
    }

    /// The strain between the bands (compression positive, as the platens' strain).
    pub(super) fn strain(&self, sim: &Simulation) -> f64 {
        let u = |i: usize| sim.bodies().pos[i].y - self.y0[i];
        -self.sign * (mean(&self.upper, u) - mean(&self.lower, u)) / self.length
    }
}

/// The mean of `f` over `ids`, summed in their order (as the template's loop).
fn mean(ids: &[usize], f: impl Fn(usize) -> f64) -> f64 {
    let mut s = 0.0;
    for &i in ids {
        s += f(i);
    }
    s / ids.len() as f64
}

/// The y coordinate of a platen body: a sphere's centre or a wall's plane.
pub(super) fn y_of(sim: &Simulation, id: usize) -> f64 {
    if sim.walls().is_wall(id) {
        sim.walls().pos[id - sim.walls().first].y
    } else {
        sim.bodies().pos[id].y
    }
}

/// The largest stress seen at any step.
pub(super) fn track(peak: &mut Peak, probe: &Probe, sim: &Simulation) {
    let (strain, top, bottom) = probe.platens(sim);
    let stress = Probe::stress(top, bottom);
    if stress > peak.stress {
        *peak = Peak { step: sim.iter(), strain, stress };
    }
}

/// Cohesive interactions: (id1, id2) -> (contact point, normal).
pub(super) fn bond_state(sim: &Simulation) -> BTreeMap<(u32, u32), (Vec3, Vec3)> {
    let ix = sim.interactions();
    (0..ix.len())
        .filter(|&k| ix.is_bond(k))
        .map(|k| ((ix.id1[k], ix.id2[k]), (ix.contact_point[k], ix.normal[k])))
        .collect()
}

/// Appends to `events` each bond of `previous` that is not in `now`: in shear if the pair is
/// still in contact (cohesion lost at the Mohr-Coulomb cap), else in tension (erased).
pub(super) fn log_breaks(
    sim: &Simulation,
    previous: &BTreeMap<(u32, u32), (Vec3, Vec3)>,
    now: &BTreeMap<(u32, u32), (Vec3, Vec3)>,
    events: &mut String,
) {
    for (pair, (cp0, n0)) in previous {
        if now.contains_key(pair) {
            continue;
        }
        let slot = sim.interactions().find(pair.0, pair.1).filter(|&k| sim.interactions().real[k]);
        let (mode, cp, n) = match slot {
            Some(k) => ("shear", sim.interactions().contact_point[k], sim.interactions().normal[k]),
            None => ("tension", *cp0, *n0),
        };
        let v = [cp.x, cp.y, cp.z, n.x, n.y, n.z].map(repr);
        let _ = writeln!(events, "{},{},{},{},{mode}", sim.iter(), pair.0, pair.1, v.join(","));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A uniform strain of every sphere is what the gauge reads, whatever the bands; the bands
    /// lie in the middle third and leave out the layers.
    #[test]
    fn the_gauge_reads_a_uniform_strain_and_its_bands_are_the_middle_thirds() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/cases/small/compression-2d.json");
        let case = crate::case::load(std::path::Path::new(path)).unwrap();
        let lt = case.loading.as_ref().unwrap();
        let mut sim = crate::case::build::build(&case);
        let g = Gauge::new(lt, &sim).expect("bands");
        let (lo, hi) = case.specimen.as_ref().unwrap().extent();
        let h = hi.y - lo.y;
        let r_max = sim.bodies().radius.iter().fold(0.0f64, |a, &r| a.max(r));
        for (band, third) in [(&g.lower, 1.0), (&g.upper, 2.0)] {
            assert!(band.len() >= 5, "{band:?}");
            for &i in band {
                let y = sim.bodies().pos[i].y;
                assert!((y - (lo.y + third * h / 3.0)).abs() <= r_max * (1.0 + 1e-12), "sphere {i} at {y}");
                assert!(!lt.top.contains(&i) && !lt.bottom.contains(&i));
            }
        }
        assert!(g.strain(&sim).abs() < 1e-300);
        // Shortened by 1e-3 about the bottom: compression, positive.
        sim.move_bodies(|_, p| p.y = lo.y + (p.y - lo.y) * (1.0 - 1e-3));
        assert!((g.strain(&sim) - 1e-3).abs() < 1e-12, "{}", g.strain(&sim));
    }
}
