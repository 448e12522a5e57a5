//! The hot passes' two compiled copies (baseline x86-64 and x86-64-v3, see `isa`) give the same
//! bits. Its own test binary, so that turning the v3 copies off touches no other test.

use crate::common;
use common::repo;
use dempar::case;
use dempar_engine::{isa, Simulation};

/// Every position, velocity, spin, force and torque bit, and the break log, after `steps`.
fn run(case_path: &str, steps: u64, threads: usize) -> (Vec<u64>, usize) {
    let c = case::load(&repo().join(case_path)).unwrap();
    let mut sim: Simulation = case::build::build(&c);
    sim.set_threads(threads).unwrap();
    case::build::bonding_step(&c, &mut sim).unwrap();
    sim.run(steps - 1);
    common::state_bits(&sim)
}

#[test]
fn the_baseline_and_v3_copies_give_the_same_bits() {
    if !isa::has_v3() {
        // Without v3 the two copies are one: comparing them would prove nothing.
        if common::required("DEMPAR_REQUIRE_V3") {
            panic!("DEMPAR_REQUIRE_V3 is set but this CPU has no x86-64-v3");
        }
        common::skipped(
            "the_baseline_and_v3_copies_give_the_same_bits",
            "this CPU has no x86-64-v3 (only the baseline copies exist)",
        );
        return;
    }
    // The small 2D compression case to its post-peak stop (bond failures: the law's rare
    // branches), on one thread and on two; and a loaded 3D specimen past its peak.
    let cases = [
        ("fixtures/cases/small/compression-2d.json", 31500, 1),
        ("fixtures/cases/small/compression-2d.json", 31500, 2),
        ("fixtures/cases/determinism/compression-3d-fast.json", 1100, 1),
    ];
    for (c, steps, threads) in cases {
        isa::set_baseline_only(false);
        let (v3, breaks) = run(c, steps, threads);
        isa::set_baseline_only(true);
        let (baseline, _) = run(c, steps, threads);
        isa::set_baseline_only(false);
        assert_eq!(v3, baseline, "{c} on {threads} threads");
        assert!(breaks > 30, "{c}: the run must include bond failures to test anything ({breaks})");
    }
}
