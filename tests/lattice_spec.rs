//! The 45-sphere lattice of docs/model.md 10.7 in our engine alone, against the values the spec measured
//! from YADE 2023.02a (no YADE needed): every one of them exactly.
//!
//! These agreed only to 3e-11 until the case file's positions were parsed to the nearest double
//! (serde_json's `float_roundtrip`): the default parser put some positions an ulp off, and
//! since YADE read our resolved case, both engines agreed with each other but not with the spec.

use crate::common;

#[test]
fn lattice_45_matches_the_spec_reference_values() {
    let case = dempar::case::load(&common::repo().join("fixtures/cases/multibody/lattice-45.json")).unwrap();
    let mut sim = dempar::case::build::build(&case);
    assert_eq!(sim.settings.dt, 7.216878364870322e-07);
    let top: Vec<usize> = (36..45).collect();
    let fz_top = |s: &dempar_engine::Simulation| top.iter().fold(0.0, |a, &i| a + s.bodies().force[i].z);
    let mut first_break = None;
    for _ in 0..300 {
        if sim.iter() == 0 {
            dempar::case::build::bonding_step(&case, &mut sim).unwrap();
        } else {
            sim.step();
        }
        if sim.iter() == 1 {
            let ix = sim.interactions();
            assert_eq!(sim.bonds_intact(), 96);
            let k = (0..ix.len()).find(|&k| ix.real[k]).unwrap();
            assert_eq!((ix.kn[k], ix.ks[k], ix.normal_adhesion[k]), (150000000.0, 37500000.0, 100.0));
        }
        let expected_fz = match sim.iter() {
            1 => Some(-165.67417282524704),
            2 => Some(-176.5472468053768),
            3 => Some(-178.35547610856108),
            100 => Some(-488.0737932251128),
            150 => Some(-738.1481496053518),
            _ => None,
        };
        if let Some(f) = expected_fz {
            assert_eq!(fz_top(&sim), f, "sum f_z(top) at iter {}", sim.iter());
        }
        let expected_stress = match sim.iter() {
            51 => Some(242915.80295253472),
            101 => Some(549352.2125401181),
            151 => Some(818599.9871426505),
            _ => None,
        };
        if let Some(s) = expected_stress {
            assert_eq!(-fz_top(&sim) / 0.0009, s, "stress at iter {}", sim.iter());
        }
        if first_break.is_none() && !sim.breaks().is_empty() {
            first_break = Some(sim.iter());
        }
        if sim.iter() >= 275 {
            assert_eq!(sim.interactions().count_real(), 85, "real contacts at iter {}", sim.iter());
        }
    }
    assert_eq!(first_break, Some(164), "first bond failure");
}
