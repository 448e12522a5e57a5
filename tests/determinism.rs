//! What the README claims about determinism: a run is bit-for-bit repeatable, and the thread
//! count does not change a single bit (every slot and body is computed alone; the force sums onto
//! bodies keep container order). Checked on a loading run with bond failures, 2D and 3D.

mod common;
use common::repo;
use dempar::case;
use dempar_engine::Simulation;

/// Every position, velocity, spin, force and torque bit, and the break log, after `steps`.
fn run(case_path: &str, steps: u64, threads: usize) -> (Vec<u64>, usize) {
    let c = case::load(&repo().join(case_path)).unwrap();
    let mut sim: Simulation = case::build::build(&c);
    sim.set_threads(threads).unwrap();
    assert_eq!(sim.threads(), threads);
    case::build::bonding_step(&c, &mut sim).unwrap();
    for _ in 1..steps {
        sim.step();
    }
    // That many threads computed (not only were asked for).
    assert_eq!(sim.threads_seen(), threads, "threads that computed a contact pass");
    common::state_bits(&sim)
}

#[test]
fn a_2d_compression_run_gives_the_same_bits_on_one_two_and_three_threads() {
    // The small compression case up to its post-peak stop (31500 steps): 51 bonds fail.
    let c = "fixtures/cases/small/compression-2d.json";
    let (one, breaks) = run(c, 31520, 1);
    assert!(breaks > 30, "the run must include bond failures to test anything ({breaks})");
    assert_eq!(one, run(c, 31520, 1).0, "repeat on one thread");
    assert_eq!(one, run(c, 31520, 2).0, "two threads");
    assert_eq!(one, run(c, 31520, 3).0, "three threads");
}

#[test]
fn a_3d_compression_past_its_peak_gives_the_same_bits_on_one_two_and_three_threads() {
    // A loaded 3D specimen through its first breaks to its post-peak stop (1100 steps, about
    // 1300 bonds broken): the order of each body's force sum shows in every moving body.
    let c = "fixtures/cases/determinism/compression-3d-fast.json";
    let (one, breaks) = run(c, 1100, 1);
    assert!(breaks > 500, "the run must include bond failures to test anything ({breaks})");
    assert_eq!(one, run(c, 1100, 2).0, "two threads");
    assert_eq!(one, run(c, 1100, 3).0, "three threads");
}

/// Each slot of the interaction container, potential ones included, in container order.
fn container(sim: &Simulation) -> Vec<(u32, u32, bool)> {
    let ix = &sim.interactions;
    (0..ix.len()).map(|k| (ix.id1[k], ix.id2[k], ix.real[k])).collect()
}

#[test]
fn a_run_resumed_from_its_checkpoint_gives_the_same_bits_container_and_collider() {
    // The 3D specimen of the test above, saved at step 400 (through the checkpoint's encoding),
    // read back into a simulation built afresh from the case, and run to step 1100.
    let c = case::load(&repo().join("fixtures/cases/determinism/compression-3d-fast.json")).unwrap();
    let mut straight: Simulation = case::build::build(&c);
    case::build::bonding_step(&c, &mut straight).unwrap();
    for _ in 1..400 {
        straight.step();
    }
    let mut bytes = Vec::new();
    ciborium::into_writer(&straight.state(), &mut bytes).unwrap();
    for _ in 400..1100 {
        straight.step();
    }
    let mut resumed: Simulation = case::build::build(&c);
    let state: dempar_engine::simulation::checkpoint::State = ciborium::from_reader(bytes.as_slice()).unwrap();
    resumed.resume(state).unwrap();
    assert_eq!(resumed.iter(), 400);
    for _ in 400..1100 {
        resumed.step();
    }
    let (bits, breaks) = common::state_bits(&straight);
    assert!(breaks > 500, "the run must include bond failures to test anything ({breaks})");
    assert_eq!(bits, common::state_bits(&resumed).0);
    let (a, b) = (container(&straight), container(&resumed));
    let first = (0..a.len().max(b.len())).find(|&k| a.get(k) != b.get(k));
    assert!(
        first.is_none(),
        "the container differs first at slot {first:?}: {:?} against {:?}",
        first.map(|k| a.get(k)),
        first.map(|k| b.get(k))
    );
    assert_eq!(straight.collider().runs, resumed.collider().runs, "the collider ran as often");
    // Another scene's state is refused.
    let other = case::load(&repo().join("fixtures/cases/small/compression-2d.json")).unwrap();
    let state: dempar_engine::simulation::checkpoint::State = ciborium::from_reader(bytes.as_slice()).unwrap();
    let e = case::build::build(&other).resume(state).unwrap_err();
    assert!(e.contains("spheres"), "{e}");
}
