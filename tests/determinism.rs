//! What docs/speed.md claims about determinism: a run is bit-for-bit repeatable, and the thread
//! count does not change a single bit (every slot and body is computed alone; the force sums onto
//! bodies keep container order). Checked on a loading run with bond failures, 2D and 3D.

use crate::common;
use common::repo;
use dempar::case;
use dempar_engine::{BlockedDofs, CohFrictMaterial, Settings, Simulation, SphereSpec, Vec3};

/// Every position, velocity, spin, force and torque bit, and the break log, after `steps`.
fn run(case_path: &str, steps: u64, threads: usize) -> (Vec<u64>, usize) {
    run_split(case_path, steps, threads).0
}

/// `run`, how often the threads' split was made and followed (`Simulation::thread_splits`), and
/// how many threads computed a part of a contact pass (`Simulation::threads_seen`).
fn run_split(case_path: &str, steps: u64, threads: usize) -> ((Vec<u64>, usize), (u64, u64), usize) {
    let c = case::load(&repo().join(case_path)).unwrap();
    let mut sim: Simulation = case::build::build(&c);
    sim.set_threads(threads).unwrap();
    assert_eq!(sim.threads(), threads);
    case::build::bonding_step(&c, &mut sim).unwrap();
    for _ in 1..steps {
        sim.step();
    }
    (common::state_bits(&sim), sim.thread_splits(), sim.threads_seen())
}

/// The threads' split was followed through the collider's appends and removals past the peak,
/// not only made again (as after each balancing of the threads' work).
fn assert_followed(case_path: &str, steps: u64, threads: usize, one: &[u64]) {
    let ((bits, _), (made, followed), seen) = run_split(case_path, steps, threads);
    assert_eq!(one, bits, "{threads} threads");
    assert!(made > 0 && followed > 0, "{threads} threads: splits made {made}, followed {followed}");
    // That many threads computed (not only were asked for): over thousands of steps of these
    // specimens every worker of the team takes parts.
    assert_eq!(seen, threads, "threads that computed a contact pass");
}

#[test]
fn a_2d_compression_run_gives_the_same_bits_on_one_two_and_three_threads() {
    // The small compression case up to its post-peak stop (31500 steps): 51 bonds fail.
    let c = "fixtures/cases/small/compression-2d.json";
    let (one, breaks) = run(c, 31520, 1);
    assert!(breaks > 30, "the run must include bond failures to test anything ({breaks})");
    assert_eq!(one, run(c, 31520, 1).0, "repeat on one thread");
    assert_followed(c, 31520, 2, &one);
    assert_followed(c, 31520, 3, &one);
}

#[test]
fn a_3d_compression_past_its_peak_gives_the_same_bits_on_one_two_and_three_threads() {
    // A loaded 3D specimen through its first breaks to its post-peak stop (1100 steps, about
    // 1300 bonds broken): the order of each body's force sum shows in every moving body.
    let c = "fixtures/cases/determinism/compression-3d-fast.json";
    let (one, breaks) = run(c, 1100, 1);
    assert!(breaks > 500, "the run must include bond failures to test anything ({breaks})");
    assert_followed(c, 1100, 2, &one);
    assert_followed(c, 1100, 3, &one);
}

#[test]
fn a_lattice_with_the_moment_law_gives_the_same_bits_on_one_two_and_three_threads() {
    // Bonds with the moment law (twist and bending): a contact's moment is a share of its own,
    // and on several threads some contacts' shares, moments with them, are deferred to the
    // bodies' pass (`LeftShare`).
    // The ranges, not the threads, decide which shares are deferred; on 45 spheres a step's
    // parts take a microsecond or two, and the calling thread may take a part meant for a
    // worker that was not running yet (the team does not wait for it), so which threads ran
    // is not asserted here, only that the step was split.
    let c = "fixtures/cases/multibody/lattice-45.json";
    let (one, _) = run(c, 1500, 1);
    for threads in [2, 3] {
        let ((bits, _), (made, _), _) = run_split(c, 1500, threads);
        assert_eq!(one, bits, "{threads} threads");
        assert!(made > 0, "{threads} threads: the step was split into ranges");
    }
}

/// Each slot of the interaction container, potential ones included, in container order.
fn container(sim: &Simulation) -> Vec<(u32, u32, bool)> {
    let ix = sim.interactions();
    (0..ix.len()).map(|k| (ix.id1[k], ix.id2[k], ix.real[k])).collect()
}

/// A simulation made by `make` (after its first step) run straight to step `until`, and saved
/// at step `save_at` (through the checkpoint's encoding), read back into another made by `make`
/// and run on to `until`: the same bits, container and collider. Returns the straight run, the
/// bytes and the z sorts the collider had skipped when it was saved.
fn resumed_matches(make: impl Fn() -> Simulation, save_at: u64, until: u64) -> (Simulation, Vec<u8>, u64) {
    let mut straight = make();
    for _ in straight.iter()..save_at {
        straight.step();
    }
    let mut bytes = Vec::new();
    ciborium::into_writer(&straight.state(), &mut bytes).unwrap();
    let skipped_at_save = straight.collider().z_sorts_skipped;
    for _ in save_at..until {
        straight.step();
    }
    let mut resumed = make();
    let state: dempar_engine::simulation::checkpoint::State = ciborium::from_reader(bytes.as_slice()).unwrap();
    resumed.resume(state).unwrap();
    assert_eq!(resumed.iter(), save_at);
    assert_eq!(resumed.collider().z_sorts_skipped, skipped_at_save, "the collider's counts are saved");
    for _ in save_at..until {
        resumed.step();
    }
    assert_eq!(common::state_bits(&straight).0, common::state_bits(&resumed).0);
    let (a, b) = (container(&straight), container(&resumed));
    let first = (0..a.len().max(b.len())).find(|&k| a.get(k) != b.get(k));
    assert!(
        first.is_none(),
        "the container differs first at slot {first:?}: {:?} against {:?}",
        first.map(|k| a.get(k)),
        first.map(|k| b.get(k))
    );
    let (sc, rc) = (straight.collider(), resumed.collider());
    assert_eq!(sc.runs, rc.runs, "the collider ran as often");
    assert_eq!(sc.z_sorts_skipped, rc.z_sorts_skipped, "and skipped the z sort as often");
    assert_eq!((sc.z_sorts_from_stale, rc.z_sorts_from_stale), (0, 0));
    (straight, bytes, skipped_at_save)
}

#[test]
fn a_run_resumed_from_its_checkpoint_gives_the_same_bits_container_and_collider() {
    // The 3D specimen of the test above, saved at step 400, run to step 1100.
    let c = case::load(&repo().join("fixtures/cases/determinism/compression-3d-fast.json")).unwrap();
    let make = || {
        let mut sim = case::build::build(&c);
        case::build::bonding_step(&c, &mut sim).unwrap();
        sim
    };
    let (straight, bytes, _) = resumed_matches(make, 400, 1100);
    let breaks = common::state_bits(&straight).1;
    assert!(breaks > 500, "the run must include bond failures to test anything ({breaks})");
    assert_eq!(straight.collider().z_sorts_skipped, 0, "a 3D specimen never skips the z sort");
    // Another scene's state is refused.
    let other = case::load(&repo().join("fixtures/cases/small/compression-2d.json")).unwrap();
    let state: dempar_engine::simulation::checkpoint::State = ciborium::from_reader(bytes.as_slice()).unwrap();
    let e = case::build::build(&other).resume(state).unwrap_err();
    assert!(e.contains("spheres"), "{e}");
}

#[test]
fn a_layer_resumed_while_its_collider_skips_the_z_sort_gives_the_same_bits_container_and_collider() {
    // A layer of 400 spheres held in its plane (blocked zXY) on a jittered grid, moving fast
    // in the plane with a small Verlet distance, so that the collider runs at most steps: saved
    // at step 150, when the saved z bounds are stale halves, and run to step 400.
    let make = || {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rand = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let spheres: Vec<SphereSpec> = (0..400)
            .map(|k| SphereSpec {
                pos: Vec3::new(2e-3 * (k % 20) as f64 + 2e-4 * rand(), 2e-3 * (k / 20) as f64 + 2e-4 * rand(), 0.0),
                radius: 6e-4 + 4e-4 * rand(),
                material: 0,
                blocked: BlockedDofs::parse("zXY").unwrap(),
                vel: Vec3::new(4.0 * (rand() - 0.5), 4.0 * (rand() - 0.5), 0.0),
                ang_vel: Vec3::ZERO,
                mass: None,
            })
            .collect();
        let mat =
            CohFrictMaterial { young: 1e8, poisson: 0.25, friction_angle: 0.5, density: 2600.0, ..Default::default() };
        let mut sim =
            Simulation::new(vec![mat], &spheres, Settings { dt: 1e-6, verlet_dist: -0.02, ..Default::default() });
        sim.step();
        sim
    };
    let (straight, _, skipped_at_save) = resumed_matches(make, 150, 400);
    assert!(skipped_at_save > 50, "saved while skipping ({skipped_at_save} skips)");
    assert!(straight.collider().z_sorts_skipped > skipped_at_save + 50, "and skipping after the resume");
}

/// The whole state (every slot column, out-of-plane parts included) as the checkpoint writes it.
fn state_bytes(sim: &Simulation) -> Vec<u8> {
    let mut bytes = Vec::new();
    ciborium::into_writer(&sim.state(), &mut bytes).unwrap();
    bytes
}

#[test]
fn a_planar_run_in_one_call_leaves_every_slot_as_steps_one_by_one_do() {
    // A planar step after a planar step does not write the contact points' and normals' z again
    // (the last step's are in place; `StepContext::planar_z_kept`); a step after a change to the
    // bodies writes them. So a run in one call, which writes them at its first step only, is
    // compared with one stepped one by one with a change between steps (a velocity set to what
    // it is), which writes them at every step. Through bond breaks (a compression past its
    // peak) and through many contacts made during the run (a cohesionless column collapsing
    // under gravity), in the layer z = 0 and in one shifted after the bonding step
    // (`move_bodies`: the slots' z's are stale when the run starts, so its first step must write
    // them), the whole state must agree bit for bit, and each real slot must hold what a planar
    // step writes.
    for (path, steps, breaks, made) in
        [("small/compression-2d.json", 31_520, 30, 0), ("hard/zero-cohesion-collapse.json", 20_000, 0, 20)]
    {
        let c = case::load(&repo().join("fixtures/cases").join(path)).unwrap();
        for z in [0.0, 0.37] {
            let built = || {
                let mut sim: Simulation = case::build::build(&c);
                case::build::bonding_step(&c, &mut sim).unwrap();
                sim.move_bodies(|_, x| x.z += z);
                sim
            };
            let (mut whole, mut one_by_one, mut two_threads) = (built(), built(), built());
            whole.run(steps);
            for _ in 0..steps {
                let v = one_by_one.bodies().vel[0];
                one_by_one.set_velocity(0, v);
                one_by_one.step();
            }
            two_threads.set_threads(2).unwrap();
            two_threads.run(steps);
            let at = format!("{path}, layer z {z}");
            assert!(whole.last_step_was_planar(), "{at}: the run must take the planar kernel");
            let ix = whole.interactions();
            let made_now = (0..ix.len()).filter(|&k| ix.real[k] && ix.iter_made_real[k] > 1).count();
            assert!(made_now >= made, "{at}: contacts made during the run must be tested ({made_now})");
            assert!(whole.breaks().len() >= breaks, "{at}: bonds must break ({})", whole.breaks().len());
            // What the run kept must be what a planar step writes: each real slot's contact point
            // at its first body's height, its normal in the plane.
            let b = whole.bodies();
            let real: Vec<usize> = (0..ix.len()).filter(|&k| ix.real[k]).collect();
            assert!(real.len() > 20, "{at}: real slots ({})", real.len());
            for &k in &real {
                let (p, n) = (ix.contact_point[k], ix.normal[k]);
                assert!(p.z.to_bits() == b.pos[ix.id1[k] as usize].z.to_bits(), "{at}: slot {k}'s contact point {p:?}");
                assert!(n.z.to_bits() == 0, "{at}: slot {k}'s normal {n:?}");
            }
            assert!(state_bytes(&whole) == state_bytes(&one_by_one), "{at}: the states differ");
            assert!(state_bytes(&whole) == state_bytes(&two_threads), "{at}: two threads' state differs");
        }
    }
}

#[test]
fn density_scaling_gives_the_same_bits_on_two_threads_and_resumed_from_its_checkpoint() {
    // compression-2d-density-scaling (walls, each sphere's scale from its contacts) through its
    // first breaks on one and two threads; then saved at step 2501 and resumed: the checkpoint
    // must keep each body's scale (which caps the next at +5 %) and the stepper's memory.
    let c = "fixtures/cases/small/compression-2d-density-scaling.json";
    let (one, breaks) = run(c, 7000, 1);
    assert!(breaks > 10, "the run must include bond failures to test anything ({breaks})");
    let ((two, _), _, seen) = run_split(c, 7000, 2);
    assert_eq!(one, two, "two threads");
    assert_eq!(seen, 2, "threads that computed a contact pass");
    let case = case::load(&repo().join(c)).unwrap();
    let make = || {
        let mut sim = case::build::build(&case);
        case::build::bonding_step(&case, &mut sim).unwrap();
        sim
    };
    let (straight, _, _) = resumed_matches(make, 2501, 2800);
    let scales = &straight.bodies().density_scaling;
    assert!(scales.iter().any(|&s| s > 0.0 && s != 1.0), "the stepper set the scales");
    // The stepper's own memory (computedOnce, previousDt): fixture r, the stepper every third
    // step, resumed at step 230 in the middle of its impact (contact at steps 219-255), where a
    // stepper that forgot it had run would run at once instead of at step 231.
    let r = case::load(&repo().join("fixtures/cases/unit/r-density-scaling-impact.json")).unwrap();
    let make = || {
        let mut sim = case::build::build(&r);
        case::build::bonding_step(&r, &mut sim).unwrap();
        sim
    };
    resumed_matches(make, 230, 600);
}
