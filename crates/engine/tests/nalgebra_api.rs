//! The engine driven through nalgebra's types, as a library caller would: a scene made from
//! `Vector3`s runs to the same bits as one made from `Vec3`s, and `Simulation::body` gives the
//! columns' values exactly, with the rotation as a `UnitQuaternion`.

use dempar_engine::nalgebra::{UnitQuaternion, Vector3};
use dempar_engine::*;

fn material() -> CohFrictMaterial {
    CohFrictMaterial { young: 1e8, poisson: 0.25, friction_angle: 0.5, density: 2600.0, ..Default::default() }
}

/// Two spheres of radius 1 cm, the second pressed onto the first, sliding and spinning.
fn run(spheres: Vec<SphereSpec>, steps: u64) -> Simulation {
    let mut sim = Simulation::new(vec![material()], &spheres, Default::default());
    sim.settings.dt = 1e-5;
    sim.settings.integrate_orientations = true;
    sim.run(steps);
    sim
}

#[test]
fn a_scene_made_of_nalgebra_vectors_runs_as_one_made_of_vec3() {
    let mut a = SphereSpec::at(Vector3::new(0.0, 0.0, 0.0), 0.01, 0);
    a.blocked = BlockedDofs::parse("xyzXYZ").unwrap();
    let mut b = SphereSpec::at(Vector3::new(0.0195, 0.001, 0.0), 0.01, 0);
    b.vel = Vector3::new(-0.01, 0.05, 0.0).into();
    b.ang_vel = Vector3::new(0.0, 0.0, 3.0).into();
    let from_nalgebra = run(vec![a.clone(), b.clone()], 200);

    let mut a2 = SphereSpec::at([0.0, 0.0, 0.0], 0.01, 0);
    a2.blocked = a.blocked;
    let mut b2 = SphereSpec::at(Vec3::new(0.0195, 0.001, 0.0), 0.01, 0);
    b2.vel = Vec3::new(-0.01, 0.05, 0.0);
    b2.ang_vel = Vec3::new(0.0, 0.0, 3.0);
    let from_vec3 = run(vec![a2, b2], 200);

    for id in 0..2 {
        let (a, b) = (from_nalgebra.body(id), from_vec3.body(id));
        assert_eq!(
            (a.pos, a.vel, a.ang_vel, a.force, a.torque),
            (b.pos, b.vel, b.ang_vel, b.force, b.torque),
            "sphere {id}"
        );
        // (nalgebra's UnitQuaternion == takes q and -q as equal: compare the components.)
        assert_eq!(Quat::from(a.ori), Quat::from(b.ori), "sphere {id}");
    }
    let s = from_nalgebra.body(1);
    let bodies = from_nalgebra.bodies();
    assert_eq!(Vec3::from(s.pos), bodies.pos[1]);
    assert_eq!(Vec3::from(s.vel), bodies.vel[1]);
    assert_eq!(Vec3::from(s.ang_vel), bodies.ang_vel[1]);
    assert_eq!(Quat::from(s.ori), bodies.ori[1]);
    assert_eq!(Vec3::from(s.force), bodies.force[1]);
    // Turned about z by the spin; and, in contact early on, pushed away from the fixed sphere.
    let early = run(vec![a, b], 10).body(1);
    assert!(early.force.x > 0.0, "{:?}", early.force);
    let turned = s.ori.angle_to(&UnitQuaternion::identity());
    assert!(turned > 1e-3, "{turned}");
    assert!(s.ori.axis().unwrap().z.abs() > 0.99, "{:?}", s.ori.axis());
}
