//! Critical time step (PWaveTimeStep, docs/model.md 6.1).

use crate::material::CohFrictMaterial;
use crate::scene::Bodies;
use std::f64::consts::PI;

/// `min r / sqrt(E / rho)` over the spheres, with rho recovered from each body's mass.
/// 1.0 when there is no body, as in YADE.
pub fn p_wave_time_step(bodies: &Bodies, materials: &[CohFrictMaterial]) -> f64 {
    p_wave_time_step_of(
        (0..bodies.len()).map(|b| (bodies.radius[b], bodies.mass[b], materials[bodies.material[b]].young)),
    )
}

/// PWaveTimeStep over (radius, mass, young) of each sphere: for spheres that are not bodies, such
/// as a specimen's nominal spheres when its contact radii are shrunk.
pub fn p_wave_time_step_of(spheres: impl Iterator<Item = (f64, f64, f64)>) -> f64 {
    let mut dt = f64::INFINITY;
    for (r, mass, young) in spheres {
        let density = mass / ((4.0 / 3.0) * PI * crate::math::c_pow(r, 3.0));
        dt = dt.min(r / (young / density).sqrt());
    }
    if dt.is_finite() {
        dt
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use crate::scene::{BlockedDofs, SphereSpec};

    fn one(r: f64, young: f64, density: f64) -> (Bodies, Vec<CohFrictMaterial>) {
        let mats = vec![CohFrictMaterial { young, density, ..Default::default() }];
        let mut b = Bodies::default();
        b.push(
            &SphereSpec {
                pos: Vec3::ZERO,
                radius: r,
                material: 0,
                blocked: BlockedDofs::NONE,
                vel: Vec3::ZERO,
                ang_vel: Vec3::ZERO,
                mass: None,
            },
            &mats,
        );
        (b, mats)
    }

    #[test]
    fn spec_p07_p_wave_time_step() {
        let (b, m) = one(0.01, 5e7, 2000.0);
        assert_eq!(p_wave_time_step(&b, &m), 6.324555320336758e-05);
        let (b, m) = one(0.01, 3e7, 2600.0);
        assert_eq!(p_wave_time_step(&b, &m), 9.309493362512628e-05);
        let (mut b, m) = one(0.011, 3e7, 2600.0);
        b.mass[0] *= 2.0;
        assert_eq!(p_wave_time_step(&b, &m), 0.0001448217294929643);
    }

    #[test]
    fn spec_10_7_lattice_time_step() {
        let (b, m) = one(0.005, 30e9, 2500.0);
        assert_eq!(0.5 * p_wave_time_step(&b, &m), 7.216878364870322e-07);
    }
}

/// What made a run unstable, and where.
#[derive(Clone, Debug, PartialEq)]
pub struct BlowUp {
    /// Completed steps when it was found.
    pub step: u64,
    pub body: usize,
    pub quantity: String,
}

impl std::fmt::Display for BlowUp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "unstable at step {}: body {}: {}", self.step, self.body, self.quantity)
    }
}

/// Looks for the signs of a blown-up explicit scheme: a non-finite position, velocity, force or
/// angular velocity, or a real contact whose elastic overlap exceeds the smaller radius. Elastic:
/// beyond its stress-free overlap `unp` (`un - unp`), since a specimen bonded stress-free may start
/// with overlaps deeper than a small sphere's radius (p = 125%, size ratio 96), which push nothing.
pub fn check_blow_up(sim: &crate::Simulation) -> Option<BlowUp> {
    let b = &sim.bodies;
    let at = |body: usize, quantity: String| Some(BlowUp { step: sim.iter(), body, quantity });
    for i in 0..b.len() {
        for (name, v) in
            [("position", b.pos[i]), ("velocity", b.vel[i]), ("angular velocity", b.ang_vel[i]), ("force", b.force[i])]
        {
            if !v.is_finite() {
                return at(i, format!("{name} is not finite ({:?})", v.to_array()));
            }
        }
        // A spin of 1e200 rad/s stays finite while the orientation it turns goes NaN.
        let q = b.ori[i];
        if ![q.w, q.x, q.y, q.z].iter().all(|c| c.is_finite()) {
            return at(i, format!("orientation is not finite ({}, {}, {}, {})", q.w, q.x, q.y, q.z));
        }
    }
    let ix = &sim.interactions;
    for k in 0..ix.len() {
        if !ix.real[k] {
            continue;
        }
        let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
        // (A wall, body 1 of its contacts, has no radius: the sphere's alone.)
        let rmin = if sim.walls.is_wall(i1) { b.radius[i2] } else { b.radius[i1].min(b.radius[i2]) };
        if ix.un[k] - ix.unp[k] > rmin {
            return at(
                i1,
                format!(
                    "overlap {:e} m (stress-free at {:e} m) with body {i2} exceeds the smaller radius {rmin:e} m",
                    ix.un[k], ix.unp[k]
                ),
            );
        }
    }
    None
}

/// A sphere that moves more than its own radius in one step, the sign of a quasi-static test run
/// above its stable time step before any overlap shows it: bonds torn at once, spheres flying
/// apart, the stress falling to a fake "post-peak" (small/compression-2d at 3 x PWaveTimeStep
/// looked like a peak of 0.17 MPa broken in 20 steps). A loading test's spheres move at the
/// platens' speed, many orders of magnitude below a radius a step. Not for every scene: a free
/// flight may be fast and right.
pub fn check_runaway(sim: &crate::Simulation) -> Option<BlowUp> {
    let (b, dt) = (&sim.bodies, sim.settings.dt);
    (0..b.len()).find(|&i| b.vel[i].norm() * dt > b.radius[i]).map(|i| BlowUp {
        step: sim.iter(),
        body: i,
        quantity: format!(
            "it moves {:e} m in one step ({:e} m/s), more than its radius {:e} m: the time step is above the stable one",
            b.vel[i].norm() * dt,
            b.vel[i].norm(),
            b.radius[i]
        ),
    })
}

/// A time step above the stability limit of the contact network as it is: the leapfrog scheme
/// amplifies any mode with omega * dt > 2, and omega_max^2 is at least every diagonal entry of
/// M^-1 K, so body i along a free axis a gives omega^2 >= sum over its acting contacts of
/// kn n_a^2 / m_i (the shear stiffness and the rotations, left out, only raise it). Acting:
/// intact bonds, and other contacts while compressed. Found at the first record, before a
/// stop rule reads a stress that is only the scheme coming apart.
pub fn check_time_step(sim: &crate::Simulation) -> Option<BlowUp> {
    let (b, ix, dt) = (&sim.bodies, &sim.interactions, sim.settings.dt);
    let mut diag = vec![[0.0f64; 3]; b.len()];
    for k in 0..ix.len() {
        if !ix.real[k] || !(ix.is_bond(k) || ix.un[k] > 0.0) {
            continue;
        }
        let n = ix.normal[k].to_array();
        for id in [ix.id1[k] as usize, ix.id2[k] as usize] {
            if let Some(d) = diag.get_mut(id) {
                for a in 0..3 {
                    d[a] += ix.kn[k] * n[a] * n[a];
                }
            }
        }
    }
    let mut worst: Option<(usize, f64)> = None;
    let scaled = sim.settings.density_scaling.is_some();
    for (i, d) in diag.iter().enumerate() {
        let free = (0..3).filter(|&a| !b.blocked[i].translation(a));
        let k = free.map(|a| d[a]).fold(0.0, f64::max);
        // With density scaling the body moves as if its mass were m / ds.
        let ds = b.density_scaling.get(i).copied().unwrap_or(-1.0);
        let m = if scaled && ds > 0.0 { b.mass[i] / ds } else { b.mass[i] };
        if k > 0.0 && m > 0.0 {
            let limit = 2.0 * (m / k).sqrt();
            if worst.is_none_or(|(_, l)| limit < l) {
                worst = Some((i, limit));
            }
        }
    }
    let (i, limit) = worst?;
    (dt > limit).then(|| BlowUp {
        step: sim.iter(),
        body: i,
        quantity: format!(
            "the time step {dt:e} s is above this body's stability limit with its contacts, {limit:e} s \
(2 sqrt(m / k), k its normal stiffness along a free axis, m its mass{}): lower {}",
            if scaled { " over its density scaling" } else { "" },
            if scaled { "density_scaling.target_dt" } else { "time_step" }
        ),
    })
}

#[cfg(test)]
mod blow_up_tests {
    use super::{check_blow_up, check_runaway, check_time_step};
    use crate::material::CohFrictMaterial;
    use crate::math::Vec3;
    use crate::scene::{BlockedDofs, SphereSpec};
    use crate::Simulation;

    /// Two spheres of radius 1 mm and 4 mm overlapping by 1.5 mm, bonded.
    fn deep_pair() -> (Simulation, usize) {
        let sphere = |x: f64, r: f64| SphereSpec {
            pos: Vec3::new(x, 0.0, 0.0),
            radius: r,
            material: 0,
            blocked: BlockedDofs::NONE,
            vel: Vec3::ZERO,
            ang_vel: Vec3::ZERO,
            mass: None,
        };
        let mats = vec![CohFrictMaterial { young: 1e9, density: 2500.0, ..Default::default() }];
        let mut sim = Simulation::new(mats, &[sphere(0.0, 1e-3), sphere(3.5e-3, 4e-3)], Default::default());
        let k = sim.create_interaction(0, 1);
        (sim, k)
    }

    #[test]
    fn an_overlap_deeper_than_the_small_radius_is_a_blow_up() {
        let (sim, _) = deep_pair();
        let b = check_blow_up(&sim).expect("1.5 mm overlap of a 1 mm sphere");
        assert_eq!(b.body, 0);
        assert!(b.quantity.contains("exceeds the smaller radius"), "{}", b.quantity);
    }

    #[test]
    fn the_same_overlap_made_stress_free_is_not() {
        let (mut sim, k) = deep_pair();
        sim.interactions.unp[k] = sim.interactions.un[k];
        assert_eq!(check_blow_up(&sim), None);
        sim.interactions.unp[k] -= 1.1e-3;
        assert!(check_blow_up(&sim).is_some(), "1.1 mm beyond its stress-free overlap");
    }

    /// The lighter sphere of a compressed pair along the pair's axis: 2 sqrt(m / kn) is its
    /// stability limit; a step a thousandth above it is unstable, a thousandth below is not
    /// (for this scene, the limit of the whole scheme is lower still, so this is the bound).
    #[test]
    fn a_time_step_above_a_bodys_limit_with_its_contacts_is_unstable() {
        let (mut sim, k) = deep_pair();
        let limit = 2.0 * (sim.bodies.mass[0] / sim.interactions.kn[k]).sqrt();
        sim.settings.dt = 1.001 * limit;
        let b = check_time_step(&sim).expect("above the limit");
        assert_eq!(b.body, 0);
        assert!(b.quantity.contains("stability limit"), "{}", b.quantity);
        sim.settings.dt = 0.999 * limit;
        assert_eq!(check_time_step(&sim), None);
        // Blocked along the axis, the body has no such mode: only the other one counts.
        sim.bodies.blocked[0] = BlockedDofs::parse("x").unwrap();
        sim.settings.dt = 1.001 * limit;
        assert_ne!(check_time_step(&sim).map(|b| b.body), Some(0));
    }

    #[test]
    fn with_density_scaling_the_limit_is_that_of_the_scaled_mass() {
        let (mut sim, k) = deep_pair();
        let limit = 2.0 * (sim.bodies.mass[0] / sim.interactions.kn[k]).sqrt();
        sim.settings.density_scaling = Some(crate::density_scaling::DensityScaling::with_target(4.0 * limit));
        // The bodies move as if 16 times as heavy: a step of 3.9 limits is stable, of 4.1 not.
        sim.bodies.density_scaling.fill(1.0 / 16.0);
        sim.settings.dt = 3.9 * limit;
        assert_eq!(check_time_step(&sim), None);
        sim.settings.dt = 4.1 * limit;
        let b = check_time_step(&sim).expect("above the scaled limit");
        assert!(b.quantity.contains("density_scaling.target_dt"), "{}", b.quantity);
        // A body the stepper has not scaled yet (-1) keeps its own mass.
        sim.bodies.density_scaling.fill(-1.0);
        sim.settings.dt = 1.001 * limit;
        assert!(check_time_step(&sim).is_some());
    }

    #[test]
    fn a_sphere_moving_more_than_its_radius_in_a_step_is_a_runaway() {
        let (mut sim, _) = deep_pair();
        sim.settings.dt = 1e-6;
        sim.bodies.vel[1] = Vec3::new(3999.0, 0.0, 0.0);
        assert_eq!(check_runaway(&sim), None, "3.999 mm a step, radius 4 mm");
        sim.bodies.vel[1] = Vec3::new(0.0, -4001.0, 0.0);
        assert_eq!(check_runaway(&sim).map(|b| b.body), Some(1));
    }

    #[test]
    fn a_non_finite_orientation_is_a_blow_up_naming_the_body() {
        let (mut sim, _) = deep_pair();
        sim.interactions.unp[0] = sim.interactions.un[0];
        sim.bodies.ori[0].x = f64::NAN;
        let b = check_blow_up(&sim).unwrap();
        assert_eq!(b.body, 0);
        assert!(b.quantity.starts_with("orientation is not finite"), "{}", b.quantity);
    }

    #[test]
    fn a_non_finite_velocity_is_a_blow_up_naming_the_body() {
        let (mut sim, _) = deep_pair();
        sim.interactions.unp[0] = sim.interactions.un[0];
        sim.bodies.vel[1] = Vec3::new(f64::NAN, 0.0, 0.0);
        let b = check_blow_up(&sim).unwrap();
        assert_eq!((b.body, b.step), (1, 0));
        assert!(b.quantity.starts_with("velocity is not finite"), "{}", b.quantity);
    }
}
