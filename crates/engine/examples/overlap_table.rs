//! Overlap statistics of the paper's specimens (the cases of fixtures/cases/paper, seed 1, bonds
//! within 0.115 mm) and of the contact radii that remove the overlaps.
//!
//! cargo run --release -p dempar-engine --example overlap_table [-- [--jam] CASE-SUBSTRING...]
//!
//! `--jam` builds them with `Relaxation::jam()` instead of the default `Legacy`; `SWEEPS=N` sets
//! `relax_sweeps` (Legacy), `SEED=N` the seed (1).

use dempar_engine::specimen::{bond_pairs, contact_radii, generate, overlap_stats, Relaxation, Shape, SpecimenParams};
use std::time::Instant;

fn cases() -> Vec<(String, Shape, f64, f64)> {
    let prism = Shape::prism_2d(0.1, 0.1);
    let bone = Shape::dog_bone(0.1, 0.0);
    let mut v = Vec::new();
    for (test, shape) in [("compression", &prism), ("tension", &bone)] {
        for p in [90, 95, 100, 125] {
            v.push((format!("{test}-2d-p{p}"), shape.clone(), 0.0005, p as f64 / 100.0));
        }
        for d in ["1", "0.5", "0.25", "0.125"] {
            v.push((format!("{test}-2d-dmin{d}"), shape.clone(), d.parse::<f64>().unwrap() * 1e-3, 0.9));
        }
    }
    v.push(("compression-3d".into(), Shape::Prism { width: 0.05, height: 0.05, depth: 0.05 }, 0.001, 1.0));
    v.push(("tension-3d".into(), Shape::dog_bone(0.05, 0.05), 0.001, 1.0));
    v
}

fn main() {
    let seed: u64 = std::env::var("SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let sweeps: usize = std::env::var("SWEEPS").ok().and_then(|v| v.parse().ok()).unwrap_or(300);
    let mut filters: Vec<String> = std::env::args().skip(1).collect();
    let jam = filters.first().map(|f| f == "--jam").unwrap_or(false);
    if jam {
        filters.remove(0);
    }
    println!(
        "| case | spheres | fill | CN | overlapping | overlap mean / p95 / max (r_min) | mean over overlapping | shrink mean / max | bonded gap mean (r_min) | built in | sweeps | scale |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, shape, d_min, fill) in cases() {
        if !filters.is_empty() && !filters.iter().any(|f| name.contains(f.as_str())) {
            continue;
        }
        let mut p = SpecimenParams::paper(shape.clone(), d_min, fill, seed);
        p.relax_sweeps = sweeps;
        if jam {
            p.relaxation = Relaxation::jam();
        }
        let t0 = Instant::now();
        let (s, st) = generate(&p).unwrap();
        let secs = t0.elapsed().as_secs_f64();
        let bonds = bond_pairs(&s, &shape, 1.0, 1.15e-4);
        let c = contact_radii(&s);
        let o = overlap_stats(&s, &bonds, &c);
        println!(
            "| {name} | {} | {:.3} | {:.2} | {:.0}% | {:.3} / {:.3} / {:.2} | {:.3} | {:.1}% / {:.1}% | {:.3} | {:.2} s | {} | {:.4} |",
            s.len(),
            st.fill,
            2.0 * bonds.len() as f64 / s.len() as f64,
            100.0 * o.overlapping,
            o.overlap_mean,
            o.overlap_p95,
            o.overlap_max,
            o.overlap_mean_overlapping,
            100.0 * o.shrink_mean,
            100.0 * o.shrink_max,
            o.gap_mean,
            secs,
            st.sweeps,
            st.jam_scale.unwrap_or(f64::NAN)
        );
    }
}
