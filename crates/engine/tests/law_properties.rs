//! Invariants of the contact law and the integrator, over random pairs and assemblies:
//! the shear force never exceeds its Mohr-Coulomb cap, a broken bond never regains cohesion,
//! the forces on a pair are equal and opposite, and a free assembly conserves momentum.

use dempar_engine::*;
use proptest::prelude::*;

fn material(cohesion: f64, fragile: bool) -> CohFrictMaterial {
    CohFrictMaterial {
        young: 1e8,
        poisson: 0.25,
        friction_angle: 0.5,
        density: 2600.0,
        normal_cohesion: cohesion,
        shear_cohesion: cohesion,
        fragile,
        ..Default::default()
    }
}

fn sphere(pos: [f64; 3], r: f64, vel: [f64; 3], w: [f64; 3], blocked: &str) -> SphereSpec {
    SphereSpec {
        pos: Vec3::from_array(pos),
        radius: r,
        material: 0,
        blocked: BlockedDofs::parse(blocked).unwrap(),
        vel: Vec3::from_array(vel),
        ang_vel: Vec3::from_array(w),
        mass: None,
    }
}

fn v3(lo: f64, hi: f64) -> impl Strategy<Value = [f64; 3]> {
    [lo..hi, lo..hi, lo..hi]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn shear_within_cap_cohesion_never_returns_and_forces_balance(
        gap in -2e-4f64..1e-4,
        dir in v3(-1.0, 1.0),
        v in v3(-0.3, 0.3),
        w in v3(-20.0, 20.0),
        cohesion in 1e4f64..1e6,
        fragile in any::<bool>(),
    ) {
        let d = Vec3::from_array(dir);
        prop_assume!(d.norm() > 0.1);
        let n = d.normalized();
        let x1 = n * (0.02 + gap);
        let mut sim = Simulation::new(
            vec![material(cohesion, fragile)],
            &[
                sphere([0.0; 3], 0.01, [0.0; 3], [0.0; 3], "xyzXYZ"),
                sphere(x1.to_array(), 0.01, v, w, "xyzXYZ"),
            ], Default::default(),
        );
        sim.settings.dt = 1e-5;
        sim.settings.detection_factor = 1.05;
        sim.settings.aabb_enlarge_factor = 1.05;
        sim.set_cohesion_now();
        let mut was_broken = false;
        for step in 0..300 {
            // The step's forces come from the positions at its start (the bodies move with
            // their velocities, blocked or not).
            let x = sim.bodies().pos.clone();
            sim.step();
            if step == 0 {
                sim.settings.detection_factor = 1.0;
                sim.settings.aabb_enlarge_factor = 1.0;
            }
            let ix = sim.interactions();
            for k in 0..ix.len() {
                if !ix.real[k] {
                    continue;
                }
                let fn_ = ix.kn[k] * (ix.un[k] - ix.unp[k]);
                let cap = if ix.cohesion_broken[k] {
                    f64::max(0.0, fn_ * ix.tan_friction[k])
                } else {
                    f64::max(0.0, ix.shear_adhesion[k] + fn_.max(-ix.normal_adhesion[k]) * ix.tan_friction[k])
                };
                let fs = ix.shear_force[k].norm();
                prop_assert!(fs <= cap * (1.0 + 1e-12) + 1e-12, "step {step}: |Fs| = {fs} above cap {cap}");
                if was_broken {
                    prop_assert!(ix.cohesion_broken[k], "step {step}: a broken bond regained cohesion");
                }
                if ix.cohesion_broken[k] {
                    was_broken = true;
                }
            }
            if sim.interactions().count_real() == 0 && sim.iter() > 1 {
                was_broken = true;
            }
            let b = sim.bodies();
            let f = b.force[0] + b.force[1];
            prop_assert!(f.max_abs() <= 1e-12 * (1.0 + b.force[0].max_abs()), "forces not opposite: {f:?}");
            // The moments balance too (each body's torque is its lever arm from the contact
            // point, with opposite signs, and moments cancel): a wrong lever arm or sign on one
            // side would not, though the forces (one value added with both signs) still would.
            let m = x[0].cross(b.force[0]) + b.torque[0] + x[1].cross(b.force[1]) + b.torque[1];
            let scale = 1.0
                + x[0].norm() * b.force[0].norm()
                + x[1].norm() * b.force[1].norm()
                + b.torque[0].norm()
                + b.torque[1].norm();
            prop_assert!(m.max_abs() <= 1e-12 * scale, "step {step}: moments do not balance: {m:?}");
        }
    }

    #[test]
    fn a_free_assembly_conserves_momentum(
        seeds in prop::collection::vec((v3(-0.01, 0.01), v3(-0.5, 0.5)), 3..7),
    ) {
        // Spheres in a loose cluster, no damping, no gravity, unbonded: contacts only exchange
        // momentum.
        let specs: Vec<SphereSpec> = seeds
            .iter()
            .enumerate()
            .map(|(i, (p, v))| {
                let pos = [p[0] + 0.015 * i as f64, p[1], p[2]];
                sphere(pos, 0.008, *v, [0.0; 3], "")
            })
            .collect();
        let mut m = material(0.0, true);
        m.is_cohesive = false;
        let mut sim = Simulation::new(vec![m], &specs, Default::default());
        sim.settings.dt = 1e-5;
        sim.settings.damping = 0.0;
        let momentum = |s: &Simulation| {
            let mut p = Vec3::ZERO;
            for i in 0..s.bodies().len() {
                p += s.bodies().mass[i] * s.bodies().vel[i];
            }
            p
        };
        let p0 = momentum(&sim);
        let scale: f64 = (0..sim.bodies().len()).map(|i| sim.bodies().mass[i] * sim.bodies().vel[i].norm()).sum();
        let mut touched = false;
        for _ in 0..500 {
            sim.step();
            touched |= sim.interactions().count_real() > 0;
        }
        // A cluster whose spheres never met proves nothing of the contacts: not counted.
        prop_assume!(touched);
        let dp = momentum(&sim) - p0;
        prop_assert!(dp.max_abs() <= 1e-12 * scale.max(1e-30), "momentum drifted by {dp:?}");
    }
}
