//! Metrics between two runs of one loading test (ours and YADE's): the curves, the coordination
//! numbers, the bond breaks and the crack patterns, each with a tolerance and a pass or fail.

use super::rel_diff;
use crate::case::schema::LoadingTest;
use crate::case::tolerances::{bound, Bound};
use crate::case::ResolvedLoading;
use crate::error::DemparError;
use crate::results::loading::{read_curve, read_events, read_summary, Event};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, Serialize)]
pub struct Metric {
    pub value: f64,
    pub tolerance: f64,
    pub pass: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct CurveVerdict {
    pub pass: bool,
    pub metrics: BTreeMap<String, Metric>,
    pub failures: Vec<String>,
}

/// Stress at `strain` by linear interpolation on the loading order of the records.
fn stress_at(rows: &[[f64; 11]], strain: f64) -> Option<f64> {
    rows.windows(2).find(|w| (w[0][2] <= strain && strain <= w[1][2]) || (w[1][2] <= strain && strain <= w[0][2])).map(
        |w| {
            let (e0, e1) = (w[0][2], w[1][2]);
            if e1 == e0 {
                w[0][3]
            } else {
                w[0][3] + (w[1][3] - w[0][3]) * (strain - e0) / (e1 - e0)
            }
        },
    )
}

/// RMS of the stress difference over `n` strains from `a` to `b`, over `scale`.
pub fn curve_distance(r: &[[f64; 11]], y: &[[f64; 11]], a: f64, b: f64, scale: f64) -> f64 {
    let n = 100;
    let mut sum = 0.0;
    let mut count = 0;
    for k in 0..=n {
        let e = a + (b - a) * k as f64 / n as f64;
        if let (Some(sr), Some(sy)) = (stress_at(r, e), stress_at(y, e)) {
            sum += (sr - sy) * (sr - sy);
            count += 1;
        }
    }
    if count == 0 || scale == 0.0 {
        0.0
    } else {
        (sum / count as f64).sqrt() / scale
    }
}

fn area_until(rows: &[[f64; 11]], limit: f64) -> f64 {
    let mut a = 0.0;
    for w in rows.windows(2) {
        if w[1][2] > limit {
            break;
        }
        a += 0.5 * (w[0][3] + w[1][3]) * (w[1][2] - w[0][2]);
    }
    a
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa == 0.0 && sbb == 0.0 {
        1.0
    } else if saa == 0.0 || sbb == 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// Broken-bond density on a grid over the box of both engines' breaks.
fn density_maps(r: &[Event], y: &[Event], cells: usize) -> (Vec<f64>, Vec<f64>) {
    let all = r.iter().chain(y);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for e in all {
        x0 = x0.min(e.x);
        x1 = x1.max(e.x);
        y0 = y0.min(e.y);
        y1 = y1.max(e.y);
    }
    let map = |ev: &[Event]| {
        let mut m = vec![0.0; cells * cells];
        for e in ev {
            let i =
                (((e.x - x0) / (x1 - x0).max(1e-12)) * cells as f64).floor().clamp(0.0, cells as f64 - 1.0) as usize;
            let j =
                (((e.y - y0) / (y1 - y0).max(1e-12)) * cells as f64).floor().clamp(0.0, cells as f64 - 1.0) as usize;
            m[j * cells + i] += 1.0;
        }
        m
    };
    (map(r), map(y))
}

/// Histogram of in-plane orientations of broken-bond normals, modulo pi, as shares.
fn orientation_histogram(ev: &[Event], bins: usize) -> Vec<f64> {
    let mut h = vec![0.0; bins];
    for e in ev {
        let mut a = e.ny.atan2(e.nx);
        if a < 0.0 {
            a += std::f64::consts::PI;
        }
        let k = ((a / std::f64::consts::PI) * bins as f64).floor().clamp(0.0, bins as f64 - 1.0) as usize;
        h[k] += 1.0;
    }
    let n = ev.len().max(1) as f64;
    h.iter().map(|x| x / n).collect()
}

/// Tension: the height (over the specimen height) of the band with most breaks. Compression: the
/// inclination of the breaks' principal axis, over pi/2.
fn main_crack(ev: &[Event], tension: bool, height: f64) -> f64 {
    if ev.is_empty() {
        return 0.0;
    }
    if tension {
        let bins = 20;
        let mut h = vec![0usize; bins];
        for e in ev {
            h[((e.y / height) * bins as f64).floor().clamp(0.0, bins as f64 - 1.0) as usize] += 1;
        }
        let k = (0..bins).max_by_key(|&k| h[k]).unwrap_or(0);
        (k as f64 + 0.5) / bins as f64
    } else {
        let n = ev.len() as f64;
        let (mx, my) = (ev.iter().map(|e| e.x).sum::<f64>() / n, ev.iter().map(|e| e.y).sum::<f64>() / n);
        let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
        for e in ev {
            sxx += (e.x - mx) * (e.x - mx);
            syy += (e.y - my) * (e.y - my);
            sxy += (e.x - mx) * (e.y - my);
        }
        let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        angle.abs() / std::f64::consts::FRAC_PI_2
    }
}

/// Compares our run in `rust` with the reference run in `yade` (both loading-test directories).
/// `tolerances` holds every metric's tolerance (a case's `compare.tolerances`, resolved).
pub fn compare(
    rust: &Path,
    yade: &Path,
    lt: &ResolvedLoading,
    tolerances: &BTreeMap<String, f64>,
) -> Result<CurveVerdict, DemparError> {
    let (tension, height) = (lt.test == LoadingTest::Tension, lt.height);
    let (cr, cy) = (read_curve(&rust.join("curve.csv"))?, read_curve(&yade.join("curve.csv"))?);
    let (sr, sy) = (read_summary(rust)?, read_summary(yade)?);
    let (er, ey) = (read_events(&rust.join("events.csv"))?, read_events(&yade.join("events.csv"))?);
    let mut m: BTreeMap<String, f64> = BTreeMap::new();

    let first_break = |c: &[[f64; 11]]| c.iter().position(|r| r[7] > 0.0).unwrap_or(c.len());
    let until = first_break(&cr).min(first_break(&cy)).min(cr.len()).min(cy.len());
    let mut before = 0.0f64;
    for k in 0..until {
        if cr[k][0] == cy[k][0] && (cr[k][3].abs() > 1e-3 * sy.peak_stress || cy[k][3].abs() > 1e-3 * sy.peak_stress) {
            before = before.max(rel_diff(cr[k][3], cy[k][3]));
        }
    }
    m.insert("stress_before_first_break_rel_diff".into(), before);
    m.insert("peak_stress_rel_err".into(), rel_diff(sr.peak_stress, sy.peak_stress));
    m.insert("strain_at_peak_rel_err".into(), rel_diff(sr.strain_at_peak, sy.strain_at_peak));
    m.insert("modulus_rel_err".into(), rel_diff(sr.initial_modulus, sy.initial_modulus));
    let scale = sy.peak_stress.abs();
    m.insert("curve_distance_pre_peak".into(), curve_distance(&cr, &cy, 0.0, sy.strain_at_peak, scale));
    let end = cr.last().map(|r| r[2]).unwrap_or(0.0).min(cy.last().map(|r| r[2]).unwrap_or(0.0));
    m.insert("curve_distance_post_peak".into(), curve_distance(&cr, &cy, sy.strain_at_peak, end, scale));
    m.insert("energy_rel_err".into(), rel_diff(area_until(&cr, end), area_until(&cy, end)));
    let at_peak = |c: &[[f64; 11]]| (0..c.len()).max_by(|&a, &b| c[a][3].total_cmp(&c[b][3])).unwrap_or(0);
    let (pr, py) = (at_peak(&cr), at_peak(&cy));
    let col = |c: &[[f64; 11]], k: usize, j: usize| c.get(k).map(|r| r[j]).unwrap_or(0.0);
    m.insert("coordination_start_diff".into(), (col(&cr, 0, 5) - col(&cy, 0, 5)).abs());
    m.insert("coordination_peak_diff".into(), (col(&cr, pr, 5) - col(&cy, py, 5)).abs());
    m.insert(
        "coordination_end_diff".into(),
        (col(&cr, cr.len().saturating_sub(1), 5) - col(&cy, cy.len().saturating_sub(1), 5)).abs(),
    );
    m.insert("bonds_broken_at_peak_rel_diff".into(), rel_diff(col(&cr, pr, 7), col(&cy, py, 7)));
    let share =
        |e: &[Event]| if e.is_empty() { 0.0 } else { e.iter().filter(|x| x.tension).count() as f64 / e.len() as f64 };
    m.insert("tension_share_diff".into(), (share(&er) - share(&ey)).abs());
    let (dr, dy) = density_maps(&er, &ey, 8);
    m.insert("crack_map_correlation".into(), if er.is_empty() && ey.is_empty() { 1.0 } else { pearson(&dr, &dy) });
    let (hr, hy) = (orientation_histogram(&er, 18), orientation_histogram(&ey, 18));
    m.insert(
        "orientation_histogram_distance".into(),
        0.5 * hr.iter().zip(&hy).map(|(a, b)| (a - b).abs()).sum::<f64>(),
    );
    m.insert(
        "main_crack_location_diff".into(),
        (main_crack(&er, tension, height) - main_crack(&ey, tension, height)).abs(),
    );

    let mut metrics = BTreeMap::new();
    let mut failures = Vec::new();
    for (name, value) in m {
        let t = tolerances[&name];
        let pass = match bound(&name) {
            Bound::AtLeast => value >= t,
            Bound::AtMost => value <= t,
        };
        if !pass {
            failures.push(format!("{name} = {value:.4e} (tolerance {t:e})"));
        }
        metrics.insert(name, Metric { value, tolerance: t, pass });
    }
    Ok(CurveVerdict { pass: failures.is_empty(), metrics, failures })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_and_distances() {
        let mut a = [[0.0; 11]; 3];
        for (k, r) in a.iter_mut().enumerate() {
            r[2] = k as f64 * 1e-3;
            r[3] = k as f64 * 10.0;
        }
        assert_eq!(stress_at(&a, 0.5e-3), Some(5.0));
        assert_eq!(curve_distance(&a, &a, 0.0, 2e-3, 20.0), 0.0);
        let mut b = a;
        for r in b.iter_mut() {
            r[3] *= 1.1;
        }
        let d = curve_distance(&a, &b, 0.0, 2e-3, 20.0);
        assert!(d > 0.0 && d < 0.1, "{d}");
        assert!((area_until(&a, 2e-3) - 0.02).abs() < 1e-12);
    }

    #[test]
    fn crack_pattern_measures() {
        let ev = |x: f64, y: f64, ang: f64| Event { step: 0, x, y, nx: ang.cos(), ny: ang.sin(), tension: true };
        let a = vec![ev(0.0, 0.5, 1.5), ev(1.0, 0.5, 1.5), ev(0.5, 0.5, 1.6)];
        let b = vec![ev(0.0, 0.5, 1.5), ev(1.0, 0.5, 1.5), ev(0.5, 0.5, 1.6)];
        let (ma, mb) = density_maps(&a, &b, 4);
        assert_eq!(pearson(&ma, &mb), 1.0);
        let h = orientation_histogram(&a, 18);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((main_crack(&a, true, 1.0) - 0.525).abs() < 1e-12);
    }
}
