//! The 45-sphere lattice of spec 10.7 in our engine alone, against the values the spec measured
//! from YADE 2023.02a (no YADE needed).
//!
//! Counts, stiffnesses, dt and the failure step are compared exactly. The forces are compared to
//! 1e-10 relative: live YADE 2023.02a running our fixture (the positions of `lattice-45.txt`)
//! gives our numbers bit for bit (tests/parity_yade.rs), e.g. sum f_z(top) = -165.67417282576747
//! at iter 1, while the spec prints -165.67417282524704. Iter 1 forces come from the initial
//! positions alone, and 3e-12 relative there is an ulp-level difference in un, so the spec's probe
//! must have started from positions an ulp away from those it printed.

mod common;

#[test]
fn lattice_45_matches_the_spec_reference_values() {
    let case = dempar::case::load(&common::repo().join("fixtures/cases/multibody/lattice-45.json")).unwrap();
    let mut sim = dempar::case::build_simulation(&case);
    assert_eq!(sim.dt, 7.216878364870322e-07);
    let top: Vec<usize> = (36..45).collect();
    let fz_top = |s: &dempar_engine::Simulation| top.iter().fold(0.0, |a, &i| a + s.bodies.force[i].z);
    let mut first_break = None;
    for _ in 0..300 {
        sim.step();
        if sim.iter == 1 {
            dempar::case::after_first_step(&case, &mut sim);
            let ix = &sim.interactions;
            assert_eq!(sim.bonds_intact(), 96);
            let k = (0..ix.len()).find(|&k| ix.real[k]).unwrap();
            assert_eq!((ix.kn[k], ix.ks[k], ix.normal_adhesion[k]), (150000000.0, 37500000.0, 100.0));
        }
        if sim.iter == 1 {
            assert_eq!(fz_top(&sim), -165.67417282576747, "live YADE 2023.02a's value for this fixture");
        }
        let expected_fz = match sim.iter {
            1 => Some(-165.67417282524704),
            2 => Some(-176.5472468053768),
            3 => Some(-178.35547610856108),
            100 => Some(-488.0737932251128),
            150 => Some(-738.1481496053518),
            _ => None,
        };
        if let Some(f) = expected_fz {
            let d = dempar::parity::rel_diff(fz_top(&sim), f);
            assert!(d < 1e-10, "sum f_z(top) at iter {}: {} vs spec {f} (rel {d:e})", sim.iter, fz_top(&sim));
        }
        let expected_stress = match sim.iter {
            51 => Some(242915.80295253472),
            101 => Some(549352.2125401181),
            151 => Some(818599.9871426505),
            _ => None,
        };
        if let Some(s) = expected_stress {
            let d = dempar::parity::rel_diff(-fz_top(&sim) / 0.0009, s);
            assert!(d < 1e-10, "stress at iter {}: rel {d:e} from the spec's {s}", sim.iter);
        }
        if first_break.is_none() && !sim.breaks.is_empty() {
            first_break = Some(sim.iter);
        }
        if sim.iter >= 275 {
            assert_eq!(sim.interactions.count_real(), 85, "real contacts at iter {}", sim.iter);
        }
    }
    assert_eq!(first_break, Some(164), "first bond failure");
}
