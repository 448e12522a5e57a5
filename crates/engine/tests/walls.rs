//! Walls (spec section 7) against YADE 2023.02a: the reference values of spec 10.8, and small
//! wall scenes run in YADE whose every recorded number must come out bit for bit.

use dempar_engine::*;

fn sphere_mat(young: f64, poisson: f64, phi_deg: f64) -> CohFrictMaterial {
    CohFrictMaterial { young, poisson, friction_angle: phi_deg.to_radians(), density: 2600.0, ..Default::default() }
}

/// Spec 10.8 (probe p10): a wall (axis z, FrictMat E 2e8, nu 0.3, phi 20 deg) moving at
/// (0.05, 0, 0.001) under a fixed sphere of r = 0.01 (CohFrictMat E 1e8, nu 0.25, phi 30 deg).
#[test]
fn spec_10_8_wall_reference_values() {
    let spheres = [SphereSpec {
        pos: Vec3::new(0.0, 0.0, 0.0099),
        radius: 0.01,
        material: 0,
        blocked: BlockedDofs::ALL,
        vel: Vec3::ZERO,
        ang_vel: Vec3::ZERO,
        mass: None,
    }];
    let mut sim = Simulation::new(vec![sphere_mat(1e8, 0.25, 30.0)], &spheres, Settings { dt: 1e-4, ..Default::default() });
    let wall = sim.add_wall(&WallSpec {
        position: 0.0,
        axis: 2,
        sense: 0,
        vel: Vec3::new(0.05, 0.0, 0.001),
        material: FrictMaterial { young: 2e8, poisson: 0.3, friction_angle: 20f64.to_radians() },
    });
    assert_eq!(wall, 1);
    sim.step();
    let ix = &sim.interactions;
    assert_eq!((ix.len(), ix.id1[0], ix.id2[0], ix.real[0]), (1, 1, 0, true), "the wall is body 1");
    assert_eq!(ix.kn[0], 1333333.3333333333);
    assert_eq!(ix.ks[0], 352941.17647058825);
    assert_eq!(ix.tan_friction[0], 0.36397023426620234);
    assert_eq!(ix.un[0], 9.99999999999994e-05);
    assert_eq!(ix.normal_force[0], Vec3::new(0.0, 0.0, 133.33333333333252));
    assert_eq!(ix.shear_force[0], Vec3::new(1.7735737511084835, 0.0, 0.0));
    let (f_sphere, t_sphere) = sim.force_on(0);
    assert_eq!(t_sphere, Vec3::new(0.0, -0.01764705882352941, 0.0));
    // Newton's third law on the wall, and the same torque (the sphericalBodies rule).
    let (f_wall, t_wall) = sim.force_on(wall);
    assert_eq!(f_wall, -f_sphere);
    assert_eq!(t_wall, t_sphere);
    let cap = |sim: &Simulation| sim.interactions.normal_force[0].norm() * sim.interactions.tan_friction[0];
    let mut sliding_from = None;
    for step in 2..=32u64 {
        sim.step();
        let s = sim.interactions.shear_force[0].norm();
        if sliding_from.is_none() && s >= cap(&sim) * (1.0 - 1e-12) {
            sliding_from = Some(step);
        }
    }
    assert_eq!(sliding_from, Some(29), "sliding from iter 29 on");
    assert_eq!(sim.interactions.shear_force[0].x, 50.03377487046065);
    assert_eq!(sim.interactions.normal_force[0].z, 137.46666666666675);
}
