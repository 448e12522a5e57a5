//! Critical time step (PWaveTimeStep, spec 6.1).

use crate::material::CohFrictMaterial;
use crate::scene::Bodies;
use std::f64::consts::PI;

/// `min r / sqrt(E / rho)` over the spheres, with rho recovered from each body's mass.
/// 1.0 when there is no body, as in YADE.
pub fn p_wave_time_step(bodies: &Bodies, materials: &[CohFrictMaterial]) -> f64 {
    let mut dt = f64::INFINITY;
    for b in 0..bodies.len() {
        let r = bodies.radius[b];
        let density = bodies.mass[b] / ((4.0 / 3.0) * PI * crate::math::c_pow(r, 3.0));
        dt = dt.min(r / (materials[bodies.material[b]].young / density).sqrt());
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
