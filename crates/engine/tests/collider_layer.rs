//! The collider's z-sort skip in a one-layer scene (`Collider::run`): a layer of spheres held in
//! its plane, stepped with the skip and with the z list sorted at every run as YADE sorts it,
//! gives the same pairs in the same container order and the same bits at every step. The
//! control (a layer free in z) never skips; a layer let out of its plane mid-run is counted.

use dempar_engine::*;

/// A 2D layer of `n` x `n` spheres of mixed radii, bonded nowhere, on a jittered grid, with
/// in-plane velocities large enough that the collider runs at most steps; `blocked` for all.
fn layer(n: usize, blocked: BlockedDofs) -> Simulation {
    layer_at(n, blocked, 0.0)
}

/// `layer`, in the plane z = `z`.
fn layer_at(n: usize, blocked: BlockedDofs, z: f64) -> Simulation {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let spheres: Vec<SphereSpec> = (0..n * n)
        .map(|k| {
            let (i, j) = ((k % n) as f64, (k / n) as f64);
            SphereSpec {
                pos: Vec3::new(2e-3 * i + 2e-4 * rand(), 2e-3 * j + 2e-4 * rand(), z),
                radius: 6e-4 + 4e-4 * rand(),
                material: 0,
                blocked,
                vel: Vec3::new(4.0 * (rand() - 0.5), 4.0 * (rand() - 0.5), 0.0),
                ang_vel: Vec3::ZERO,
                mass: None,
            }
        })
        .collect();
    let mat =
        CohFrictMaterial { young: 1e8, poisson: 0.25, friction_angle: 0.5, density: 2600.0, ..Default::default() };
    Simulation::new(vec![mat], &spheres, Settings { dt: 1e-6, verlet_dist: -0.02, ..Default::default() })
}

fn pairs(sim: &Simulation) -> Vec<(u32, u32, bool)> {
    let ix = sim.interactions();
    (0..ix.len()).map(|k| (ix.id1[k], ix.id2[k], ix.real[k])).collect()
}

#[test]
fn a_layer_held_in_its_plane_gives_the_same_pairs_with_the_z_sort_skipped() {
    let held = BlockedDofs::parse("zXY").unwrap();
    let (mut skip, mut always) = (layer(24, held), layer(24, held));
    always.set_collider_sorts_z_always(true);
    let mut most_contacts = 0;
    for step in 0..400 {
        skip.step();
        always.step();
        assert_eq!(pairs(&skip), pairs(&always), "container after step {step}");
        assert_eq!(skip.bodies().pos, always.bodies().pos, "positions after step {step}");
        assert_eq!(skip.bodies().vel, always.bodies().vel, "velocities after step {step}");
        most_contacts = most_contacts.max(skip.interactions().real.iter().filter(|&&r| r).count());
    }
    let (c, control) = (skip.collider(), always.collider());
    assert!(c.runs > 100, "the collider ran often ({} runs)", c.runs);
    assert!(control.runs == c.runs && control.z_sorts_skipped == 0);
    assert_eq!(c.z_sorts_skipped, c.runs - 1, "every run but the first full one skipped the z sort");
    assert!(most_contacts > 30, "spheres met (at most {most_contacts} contacts at once)");
    assert_eq!(c.z_sorts_from_stale, 0);
}

#[test]
fn a_layer_free_in_z_sorts_z_at_every_run() {
    let mut sim = layer(12, BlockedDofs::parse("XY").unwrap());
    sim.run(400);
    assert!(sim.collider().runs > 50, "{} runs", sim.collider().runs);
    assert_eq!(sim.collider().z_sorts_skipped, 0, "z not blocked: no skip");
}

#[test]
fn a_layer_let_out_of_its_plane_mid_run_is_counted() {
    let mut sim = layer(12, BlockedDofs::parse("zXY").unwrap());
    sim.run(400);
    let skipped = sim.collider().z_sorts_skipped;
    assert!(skipped > 50, "{skipped} skipped of {}", sim.collider().runs);
    sim.set_blocked(7, BlockedDofs::parse("XY").unwrap());
    let v = sim.bodies().vel[7];
    sim.set_velocity(7, Vec3::new(v.x, v.y, 0.3));
    sim.run(200);
    let c = sim.collider();
    assert_eq!(c.z_sorts_from_stale, 1, "one sort from stale halves, then sorted at every run");
    assert_eq!(c.z_sorts_skipped, skipped, "no skip once the layer left its plane");
}

#[test]
fn a_layer_whose_z_bounds_tie_sorts_z_at_every_run() {
    // At z = 1e15 a box's z extent (about 1 mm) is below half an ulp of z (0.125 m): every z
    // bound is z itself, the full sort leaves minima and maxima interleaved among the ties, and
    // the skip (which needs every minimum before every maximum) must not start.
    let held = BlockedDofs::parse("zXY").unwrap();
    let (mut sim, mut control) = (layer_at(12, held, 1e15), layer_at(12, held, 1e15));
    control.set_collider_sorts_z_always(true);
    for step in 0..400 {
        sim.step();
        control.step();
        assert_eq!(pairs(&sim), pairs(&control), "container after step {step}");
    }
    assert!(sim.collider().runs > 50, "{} runs", sim.collider().runs);
    assert_eq!(sim.collider().z_sorts_skipped, 0);
}
