//! The packer's tests: determinism, fill, relaxation, contact radii and bond pairs.

use super::contacts::*;
use super::grid::overlap;
use super::pack::*;
use super::shape::Shape;
use super::{norm, squared_norm, Phase, Point, Specimen};

fn small(fill: f64, seed: u64) -> SpecimenParams {
    let mut p = SpecimenParams::paper(Shape::prism_2d(0.04, 0.04), 0.001, fill, seed);
    p.grading.d_max = 0.006;
    p
}

#[test]
fn same_seed_same_specimen_bit_for_bit() {
    let (a, sa) = generate(&small(0.9, 5)).unwrap();
    let (b, sb) = generate(&small(0.9, 5)).unwrap();
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    let (c, _) = generate(&small(0.9, 6)).unwrap();
    assert_ne!(a.pos, c.pos);
}

#[test]
fn fill_and_aggregate_share_are_reached_and_spheres_stay_inside() {
    let p = small(0.95, 1);
    let (s, st) = generate(&p).unwrap();
    assert!(st.fill >= 0.95 && st.fill < 0.97, "{}", st.fill);
    assert!(st.aggregate_fraction >= 0.75 && st.aggregate_fraction < 0.80);
    // The figures are the specimen's, not only the drawing loops' targets: its discs cover
    // that share of the prism, and its aggregate discs that share.
    assert_eq!(s.len(), st.spheres);
    let share = |which: &dyn Fn(usize) -> bool| {
        (0..s.len()).filter(|&i| which(i)).map(|i| std::f64::consts::PI * s.radius[i] * s.radius[i]).sum::<f64>()
            / p.shape.measure()
    };
    assert!((share(&|_| true) - st.fill).abs() < 1e-12, "fill {} against {}", share(&|_| true), st.fill);
    let aggregate = share(&|i| s.phase[i] == Phase::Aggregate);
    assert!((aggregate - st.aggregate_fraction).abs() < 1e-12, "{aggregate} against {}", st.aggregate_fraction);
    for i in 0..s.len() {
        assert!(p.shape.contains(s.pos[i], s.radius[i]), "sphere {i} outside");
        assert_eq!(s.pos[i].z, 0.0);
        assert_eq!(s.phase[i] == Phase::Aggregate, 2.0 * s.radius[i] > 0.002);
    }
    // Numbered band by band along x, then along y (spatial_order).
    let band = |i: usize| (s.pos[i].x / p.grading.d_max).floor();
    for i in 1..s.len() {
        assert!(band(i - 1) < band(i) || (band(i - 1) == band(i) && s.pos[i - 1].y <= s.pos[i].y), "order at {i}");
    }
}

#[test]
fn loose_packing_relaxes_to_no_overlap() {
    let (s, st) = generate(&small(0.5, 2)).unwrap();
    assert!(st.max_overlap_ratio < 1e-4, "{}", st.max_overlap_ratio);
    for (i, j) in bond_pairs(&s, &Shape::prism_2d(0.04, 0.04), 1.0, 0.0) {
        let (i, j) = (i as usize, j as usize);
        let o = overlap(s.pos[i], s.radius[i], s.pos[j], s.radius[j]);
        assert!(o >= 0.0 && o <= 1e-4 * s.radius[i].min(s.radius[j]) * 1.01);
    }
}

#[test]
fn removing_overlaps_leaves_none() {
    let p = small(1.0, 3);
    let (mut s, _) = generate(&p).unwrap();
    assert!(!bond_pairs(&s, &p.shape, 1.0, 0.0).is_empty());
    let shrink = remove_overlaps(&mut s, &p.shape);
    assert!(shrink > 0.0 && shrink < 1.0);
    assert!(bond_pairs(&s, &p.shape, 1.0, 0.0).is_empty(), "overlaps remain");
    // By all pairs too, not only by the grid search that chose the pairs to shrink.
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            let reach = s.radius[i] + s.radius[j];
            assert!(squared_norm(&(s.pos[j] - s.pos[i])) > reach * reach, "{i} and {j} still touch");
        }
    }
}

#[test]
fn contact_radii_follow_the_rule_on_three_discs() {
    // 0 and 1 overlap by 0.3 (radii 1 and 2: shares 0.1 and 0.2); 1 and 2 by 0.6 (radii 2
    // and 1: shares 0.4 and 0.2); 3 touches nothing.
    let s = Specimen {
        pos: vec![
            Point::new(1.0, 5.0, 0.0),
            Point::new(3.7, 5.0, 0.0),
            Point::new(6.1, 5.0, 0.0),
            Point::new(9.0, 9.0, 0.0),
        ],
        radius: vec![1.0, 2.0, 1.0, 0.5],
        phase: vec![Phase::Matrix; 4],
    };
    let c = contact_radii(&s);
    let want = [0.9, 1.6, 0.8, 0.5];
    for k in 0..4 {
        assert!((c[k] - want[k]).abs() < 1e-12, "{k}: {} vs {}", c[k], want[k]);
    }
    assert_eq!(c[3], 0.5);
    // Pair (0, 1) is left with the gap 1 took for (1, 2): 2.7 - 0.9 - 1.6 = 0.2.
    let st = overlap_stats(&s, &[(0, 1), (1, 2)], &c);
    assert!((st.gap_mean - 0.5 * (0.2 / 1.0 + 0.0)).abs() < 1e-9, "{}", st.gap_mean);
    assert!((st.overlap_max - 0.6).abs() < 1e-12 && st.overlapping == 1.0);
    assert!((st.shrink_max - 0.2).abs() < 1e-12);
}

#[test]
fn contact_radii_leave_no_overlap_and_shrink_no_more_than_a_pair_asks() {
    for (fill, seed) in [(1.0, 3), (1.25, 4)] {
        let (s, _) = generate(&small(fill, seed)).unwrap();
        let c = contact_radii(&s);
        let mut want = s.radius.clone();
        let mut overlapping = 0;
        for i in 0..s.len() {
            for j in i + 1..s.len() {
                let d = norm(&(s.pos[j] - s.pos[i]));
                assert!(c[i] + c[j] <= d, "({i}, {j}) overlap by {}", c[i] + c[j] - d);
                let (ri, rj) = (s.radius[i], s.radius[j]);
                let o = ri + rj - d;
                if o > 0.0 {
                    overlapping += 1;
                    want[i] = want[i].min(ri - o * ri / (ri + rj));
                    want[j] = want[j].min(rj - o * rj / (ri + rj));
                }
            }
        }
        assert!(overlapping > 100, "{overlapping}");
        for k in 0..s.len() {
            assert!((want[k] - c[k]).abs() <= 1e-12 * s.radius[k], "{k}: {} vs {}", c[k], want[k]);
        }
        assert_eq!(s, generate(&small(fill, seed)).unwrap().0, "contact_radii changed the specimen");
    }
}

fn jam(fill: f64, seed: u64) -> SpecimenParams {
    let mut p = small(fill, seed);
    p.relaxation = Relaxation::jam();
    p
}

#[test]
fn legacy_is_the_default_and_jam_is_deterministic() {
    assert_eq!(small(0.9, 1).relaxation, Relaxation::Legacy);
    let (a, sa) = generate(&jam(1.0, 5)).unwrap();
    let (b, sb) = generate(&jam(1.0, 5)).unwrap();
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    assert_ne!(a.pos, generate(&small(1.0, 5)).unwrap().0.pos);
}

#[test]
fn jam_keeps_the_spheres_and_their_count() {
    for (fill, bone) in [(0.9, false), (1.25, false), (1.25, true)] {
        let shape = |mut p: SpecimenParams| {
            if bone {
                p.shape = Shape::dog_bone(0.04, 0.0);
            }
            p
        };
        let (l, sl) = generate(&shape(small(fill, 2))).unwrap();
        let p = shape(jam(fill, 2));
        let (j, sj) = generate(&p).unwrap();
        // The same radii in the same space-ordered numbering scheme: only positions differ.
        let sorted = |s: &Specimen| {
            let mut r = s.radius.clone();
            r.sort_by(|a, b| a.total_cmp(b));
            r
        };
        assert_eq!(sorted(&l), sorted(&j));
        assert_eq!((sl.spheres, sl.aggregate, sl.matrix, sl.fill), (sj.spheres, sj.aggregate, sj.matrix, sj.fill));
        for i in 0..j.len() {
            assert!(p.shape.contains(j.pos[i], j.radius[i]), "sphere {i} outside");
            assert_eq!(j.pos[i].z, 0.0);
        }
    }
}

#[test]
fn jam_separates_the_spheres_at_its_scale_and_shrinks_less() {
    let p = jam(1.25, 3);
    let (s, st) = generate(&p).unwrap();
    let lam = st.jam_scale.unwrap();
    assert!(lam > 0.75 && lam < 1.0, "{lam}");
    // Every pair at least (1 - tol) of lam (r_i + r_j) apart.
    for i in 0..s.len() {
        for k in i + 1..s.len() {
            let d = norm(&(s.pos[k] - s.pos[i]));
            assert!(d >= lam * (1.0 - 1e-3) * (s.radius[i] + s.radius[k]) * (1.0 - 1e-12), "({i}, {k})");
        }
    }
    let shrink = |s: &Specimen| {
        let c = contact_radii(s);
        let v: Vec<f64> = (0..s.len()).map(|k| 1.0 - c[k] / s.radius[k]).collect();
        (v.iter().sum::<f64>() / v.len() as f64, v.iter().cloned().fold(0.0, f64::max))
    };
    let (mean, max) = shrink(&s);
    assert!(max <= 1.0 - lam * (1.0 - 1e-3) + 1e-9, "{max} vs {lam}");
    let (legacy_mean, legacy_max) = shrink(&generate(&small(1.25, 3)).unwrap().0);
    assert!(mean < 0.7 * legacy_mean && max < 0.5 * legacy_max, "{mean} {max} vs {legacy_mean} {legacy_max}");
}

#[test]
fn jam_below_jamming_reaches_full_size_without_overlap() {
    let (s, st) = generate(&jam(0.6, 4)).unwrap();
    assert_eq!(st.jam_scale, Some(1.0));
    assert!(st.max_overlap_ratio < 2e-3 * 6.0, "{}", st.max_overlap_ratio);
    let c = contact_radii(&s);
    assert!((0..s.len()).all(|k| c[k] >= s.radius[k] * (1.0 - 1e-3)));
}

#[test]
fn bond_pairs_match_an_all_pairs_search() {
    let p = small(1.0, 3);
    let (s, _) = generate(&p).unwrap();
    for (factor, gap) in [(1.0, 0.0), (1.05, 0.0), (1.0, 1.2e-4)] {
        let fast = bond_pairs(&s, &p.shape, factor, gap);
        let mut slow = Vec::new();
        for i in 0..s.len() {
            for j in i + 1..s.len() {
                let reach = factor * (s.radius[i] + s.radius[j]) + gap;
                if squared_norm(&(s.pos[j] - s.pos[i])) <= reach * reach {
                    slow.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(fast, slow);
    }
}

#[test]
fn bad_parameters_are_refused_with_the_field() {
    let mut p = small(0.9, 1);
    p.grading.d_min = 0.01;
    assert!(matches!(validate(&p), Err(SpecimenError::Invalid("grading.d_max", _))));
    let mut p = small(2.5, 1);
    p.fill = 2.5;
    assert!(matches!(validate(&p), Err(SpecimenError::Invalid("fill", _))));
    let mut p = small(0.9, 1);
    p.grading.d_max = 0.05;
    assert!(matches!(validate(&p), Err(SpecimenError::Invalid("grading.d_max", _))));
    let mut p = small(0.9, 1);
    p.grading.d_min = 1e-6;
    p.grading.d_split = 0.002;
    assert!(matches!(validate(&p), Err(SpecimenError::Invalid("grading.d_min", m)) if m.contains("cannot fill")));
}

/// Found by tests/parser_properties.rs: a dog-bone 1e300 m wide (its area NaN) drew no sphere
/// and the packer indexed an empty list. It is refused, naming the shape.
#[test]
fn a_dog_bone_of_unbounded_width_is_refused_not_packed() {
    let mut p = SpecimenParams::paper(Shape::dog_bone(0.1, 0.0), 0.001, 0.9, 1);
    if let Shape::DogBone { width, .. } = &mut p.shape {
        *width = 1e300;
    }
    match generate(&p) {
        Err(SpecimenError::Invalid(field, _)) => assert_eq!(field, "shape"),
        other => panic!("expected the shape refused, got {:?}", other.map(|(s, _)| s.len())),
    }
}
