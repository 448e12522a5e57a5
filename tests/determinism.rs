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

/// The whole state (every slot column, out-of-plane parts included) as the checkpoint writes it.
fn state_bytes(sim: &Simulation) -> Vec<u8> {
    let mut bytes = Vec::new();
    ciborium::into_writer(&sim.state(), &mut bytes).unwrap();
    bytes
}

#[test]
fn a_planar_run_in_one_call_leaves_every_slot_as_steps_one_by_one_do() {
    // Within one `run(n)` a planar step does not write the contact points' and normals' z again
    // (the last step's are in place; `StepContext::planar_z_kept`); `step()` writes them every
    // time. Through bond breaks (a compression past its peak) and through many contacts made
    // during the run (a cohesionless column collapsing under gravity), in the layer z = 0 and in
    // one shifted after the bonding step (so that the slots' z's are stale when the run
    // starts: its first step must write them), the whole state must agree bit for bit.
    for (path, steps, breaks, made) in
        [("small/compression-2d.json", 31_520, 30, 0), ("hard/zero-cohesion-collapse.json", 20_000, 0, 20)]
    {
        let c = case::load(&repo().join("fixtures/cases").join(path)).unwrap();
        for z in [0.0, 0.37] {
            let built = || {
                let mut sim: Simulation = case::build::build(&c);
                case::build::bonding_step(&c, &mut sim).unwrap();
                sim.bodies.pos.iter_mut().for_each(|x| x.z += z);
                sim
            };
            let (mut whole, mut one_by_one, mut two_threads) = (built(), built(), built());
            whole.run(steps);
            for _ in 0..steps {
                one_by_one.step();
            }
            two_threads.set_threads(2).unwrap();
            two_threads.run(steps);
            let at = format!("{path}, layer z {z}");
            assert!(whole.last_step_was_planar(), "{at}: the run must take the planar kernel");
            let ix = &whole.interactions;
            let made_now = (0..ix.len()).filter(|&k| ix.real[k] && ix.iter_made_real[k] > 1).count();
            assert!(made_now >= made, "{at}: contacts made during the run must be tested ({made_now})");
            assert!(whole.breaks.len() >= breaks, "{at}: bonds must break ({})", whole.breaks.len());
            // What the run kept must be what a planar step writes: each real slot's contact point
            // at its first body's height, its normal in the plane.
            let b = &whole.bodies;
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
