//! Critical time step (PWaveTimeStep, spec 6.1).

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

#[cfg(test)]
mod blow_up_tests {
    use super::check_blow_up;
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
