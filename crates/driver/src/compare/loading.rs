//! Metrics between two runs of one loading test (ours and YADE's): the curves, the coordination
//! numbers, the bond breaks and the crack patterns, each with a tolerance and a pass or fail.

use super::rel_diff;
use crate::case::schema::LoadingTest;
use crate::case::tolerances::{Bound, LoadingMetric};
use crate::case::ResolvedLoading;
use crate::error::DemparError;
use crate::results::loading::{read_curve, read_events, read_summary, CurveRow, Event};
use dempar_engine::nalgebra::{Matrix2, Vector2};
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
    /// Every metric of `LoadingMetric::ALL`, by name (verdict.json's shape).
    pub metrics: BTreeMap<String, Metric>,
    pub failures: Vec<String>,
}

impl CurveVerdict {
    /// One metric: `compare` computes every one, so it is always there.
    pub fn metric(&self, m: LoadingMetric) -> &Metric {
        &self.metrics[m.name()]
    }
}

/// Stress at `strain` by linear interpolation on the loading order of the records.
pub(crate) fn stress_at(rows: &[CurveRow], strain: f64) -> Option<f64> {
    rows.windows(2)
        .find(|w| (w[0].strain <= strain && strain <= w[1].strain) || (w[1].strain <= strain && strain <= w[0].strain))
        .map(|w| {
            let (e0, e1) = (w[0].strain, w[1].strain);
            if e1 == e0 {
                w[0].stress
            } else {
                w[0].stress + (w[1].stress - w[0].stress) * (strain - e0) / (e1 - e0)
            }
        })
}

/// RMS of the stress difference at 101 strains from `a` to `b`, over `scale`.
pub fn curve_distance(r: &[CurveRow], y: &[CurveRow], a: f64, b: f64, scale: f64) -> f64 {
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

/// The area under the curve from its start to strain `limit`, the segment across `limit` cut
/// there (linearly): two curves that end 1 ulp apart in strain have the same work.
pub(crate) fn area_until(rows: &[CurveRow], limit: f64) -> f64 {
    let mut a = 0.0;
    for w in rows.windows(2) {
        let (e0, e1) = (w[0].strain, w[1].strain);
        if e0 >= limit {
            break;
        }
        if e1 > limit {
            let s = w[0].stress + (w[1].stress - w[0].stress) * (limit - e0) / (e1 - e0);
            a += 0.5 * (w[0].stress + s) * (limit - e0);
            break;
        }
        a += 0.5 * (w[0].stress + w[1].stress) * (e1 - e0);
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
    let (mut lo, mut hi) = (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY));
    for e in r.iter().chain(y) {
        (lo, hi) = (lo.inf(&e.at), hi.sup(&e.at));
    }
    let size = (hi - lo).map(|s| s.max(1e-12));
    let map = |ev: &[Event]| {
        let mut m = vec![0.0; cells * cells];
        for e in ev {
            let [i, j] = [0, 1].map(|a| {
                (((e.at[a] - lo[a]) / size[a]) * cells as f64).floor().clamp(0.0, cells as f64 - 1.0) as usize
            });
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
        let mut a = e.normal.y.atan2(e.normal.x);
        if a < 0.0 {
            a += std::f64::consts::PI;
        }
        let k = ((a / std::f64::consts::PI) * bins as f64).floor().clamp(0.0, bins as f64 - 1.0) as usize;
        h[k] += 1.0;
    }
    let n = ev.len().max(1) as f64;
    h.iter().map(|x| x / n).collect()
}

/// The height of the band (of 20) with most breaks over the specimen height, from its bottom
/// `y0`.
fn main_band(ev: &[Event], y0: f64, height: f64) -> f64 {
    let bins = 20;
    let mut h = vec![0usize; bins];
    for e in ev {
        h[(((e.at.y - y0) / height) * bins as f64).floor().clamp(0.0, bins as f64 - 1.0) as usize] += 1;
    }
    let k = (0..bins).max_by_key(|&k| h[k]).unwrap_or(0);
    (k as f64 + 0.5) / bins as f64
}

/// The inclination of the breaks' principal axis over 90 degrees (1: vertical): the angle of
/// the covariance matrix's principal direction, in closed form for a 2 x 2.
fn inclination(ev: &[Event]) -> f64 {
    let mean = ev.iter().fold(Vector2::zeros(), |m, e| m + e.at) / ev.len() as f64;
    let cov: Matrix2<f64> = ev.iter().fold(Matrix2::zeros(), |c, e| {
        let d = e.at - mean;
        c + d * d.transpose()
    });
    let angle = 0.5 * (2.0 * cov[(0, 1)]).atan2(cov[(0, 0)] - cov[(1, 1)]);
    angle.abs() / std::f64::consts::FRAC_PI_2
}

/// Tension: the height of the band with most breaks, over the height. Compression: the
/// inclination of the breaks' principal axis, over 90 degrees.
fn main_crack(ev: &[Event], tension: bool, y0: f64, height: f64) -> f64 {
    if ev.is_empty() {
        0.0
    } else if tension {
        main_band(ev, y0, height)
    } else {
        inclination(ev)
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

    let first_break = |c: &[CurveRow]| c.iter().position(|r| r.bonds_broken > 0).unwrap_or(c.len());
    let until = first_break(&cr).min(first_break(&cy)).min(cr.len()).min(cy.len());
    let mut before = 0.0f64;
    for k in 0..until {
        let (a, b) = (cr[k].stress, cy[k].stress);
        if cr[k].step == cy[k].step && (a.abs() > 1e-3 * sy.peak_stress || b.abs() > 1e-3 * sy.peak_stress) {
            before = before.max(rel_diff(a, b));
        }
    }
    let scale = sy.peak_stress.abs();
    let end = cr.last().map(|r| r.strain).unwrap_or(0.0).min(cy.last().map(|r| r.strain).unwrap_or(0.0));
    // The records nearest each run's peak step, and the first and last.
    let at = |c: &[CurveRow], step: u64| c.iter().min_by_key(|r| r.step.abs_diff(step)).copied().unwrap_or_default();
    let (pr, py) = (at(&cr, sr.meta.peak.step), at(&cy, sy.meta.peak.step));
    let (first, last) = (
        |c: &[CurveRow]| c.first().copied().unwrap_or_default(),
        |c: &[CurveRow]| c.last().copied().unwrap_or_default(),
    );
    let share =
        |e: &[Event]| if e.is_empty() { 0.0 } else { e.iter().filter(|x| x.tension).count() as f64 / e.len() as f64 };
    let value_of = |metric: LoadingMetric| -> f64 {
        use LoadingMetric::*;
        match metric {
            StressBeforeFirstBreakRelDiff => before,
            PeakStressRelErr => rel_diff(sr.peak_stress, sy.peak_stress),
            StrainAtPeakRelErr => rel_diff(sr.strain_at_peak, sy.strain_at_peak),
            ModulusRelErr => rel_diff(sr.initial_modulus, sy.initial_modulus),
            CurveDistancePrePeak => curve_distance(&cr, &cy, 0.0, sy.strain_at_peak, scale),
            CurveDistancePostPeak => curve_distance(&cr, &cy, sy.strain_at_peak, end, scale),
            EnergyRelErr => rel_diff(area_until(&cr, end), area_until(&cy, end)),
            CoordinationStartDiff => (first(&cr).coordination - first(&cy).coordination).abs(),
            CoordinationPeakDiff => (pr.coordination - py.coordination).abs(),
            CoordinationEndDiff => (last(&cr).coordination - last(&cy).coordination).abs(),
            BondsBrokenAtPeakRelDiff => rel_diff(pr.bonds_broken as f64, py.bonds_broken as f64),
            TensionShareDiff => (share(&er) - share(&ey)).abs(),
            CrackMapCorrelation => {
                let (dr, dy) = density_maps(&er, &ey, 8);
                if er.is_empty() && ey.is_empty() {
                    1.0
                } else {
                    pearson(&dr, &dy)
                }
            }
            OrientationHistogramDistance => {
                let (hr, hy) = (orientation_histogram(&er, 18), orientation_histogram(&ey, 18));
                0.5 * hr.iter().zip(&hy).map(|(a, b)| (a - b).abs()).sum::<f64>()
            }
            MainCrackLocationDiff => {
                (main_crack(&er, tension, lt.y_bottom, height) - main_crack(&ey, tension, lt.y_bottom, height)).abs()
            }
        }
    };
    // In the order of their names, as verdict.json has always listed them.
    let m: BTreeMap<&'static str, (LoadingMetric, f64)> =
        LoadingMetric::ALL.iter().map(|&k| (k.name(), (k, value_of(k)))).collect();

    let mut metrics = BTreeMap::new();
    let mut failures = Vec::new();
    for (name, (metric, value)) in m {
        let t = tolerances[name];
        let pass = match metric.bound() {
            Bound::AtLeast => value >= t,
            Bound::AtMost => value <= t,
        };
        if !pass {
            failures.push(format!("{name} = {value:.4e} (tolerance {t:e})"));
        }
        metrics.insert(name.to_string(), Metric { value, tolerance: t, pass });
    }
    Ok(CurveVerdict { pass: failures.is_empty(), metrics, failures })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(stresses: &[f64], strain_step: f64) -> Vec<CurveRow> {
        stresses
            .iter()
            .enumerate()
            .map(|(k, &stress)| CurveRow {
                step: k as u64,
                strain: k as f64 * strain_step,
                stress,
                ..Default::default()
            })
            .collect()
    }

    #[test]
    fn interpolation_and_distances() {
        let a = line(&[0.0, 10.0, 20.0], 1e-3);
        assert_eq!(stress_at(&a, 0.5e-3), Some(5.0));
        assert_eq!(curve_distance(&a, &a, 0.0, 2e-3, 20.0), 0.0);
        // 10% higher everywhere: the difference is 0.1 s(e) = 1000 e on e = 2e-3 k/100, k = 0..100,
        // so the RMS over the scale 20 is 0.1 sqrt(sum k^2 / (101 100^2)) = 0.1 sqrt(201/600).
        let b: Vec<CurveRow> = a.iter().map(|r| CurveRow { stress: r.stress * 1.1, ..*r }).collect();
        let d = curve_distance(&a, &b, 0.0, 2e-3, 20.0);
        assert!((d - 0.1 * (201.0f64 / 600.0).sqrt()).abs() < 1e-12, "{d}");
        // Shifted by a constant 2: RMS 2 over the scale 20.
        let c: Vec<CurveRow> = a.iter().map(|r| CurveRow { stress: r.stress + 2.0, ..*r }).collect();
        assert!((curve_distance(&a, &c, 0.0, 2e-3, 20.0) - 0.1).abs() < 1e-12);
        assert!((area_until(&a, 2e-3) - 0.02).abs() < 1e-12);
        assert!((area_until(&c, 2e-3) - 0.024).abs() < 1e-12);
        // Cut inside a segment: 0.5 * 10 * 1e-3 + 0.5 * (10 + 15) * 0.5e-3.
        assert!((area_until(&a, 1.5e-3) - 0.01125).abs() < 1e-15, "{}", area_until(&a, 1.5e-3));
    }

    #[test]
    fn crack_pattern_measures() {
        let ev = |x: f64, y: f64, ang: f64| Event {
            step: 0,
            at: Vector2::new(x, y),
            normal: Vector2::new(ang.cos(), ang.sin()),
            tension: true,
        };
        let a = vec![ev(0.0, 0.5, 1.5), ev(1.0, 0.5, 1.5), ev(0.5, 0.5, 1.6)];
        let (ma, mb) = density_maps(&a, &a, 4);
        assert_eq!(pearson(&ma, &mb), 1.0);
        let h = orientation_histogram(&a, 18);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // The band with most breaks, 0.50-0.55 of the height, over the height: 0.525.
        assert!((main_crack(&a, true, 0.0, 1.0) - 0.525).abs() < 1e-12);
        // The same crack 0.2 higher: its band moves by 0.2.
        let up: Vec<Event> = a.iter().map(|e| Event { at: e.at + Vector2::new(0.0, 0.2), ..e.clone() }).collect();
        assert!((main_crack(&up, true, 0.0, 1.0) - main_crack(&a, true, 0.0, 1.0) - 0.2).abs() < 1e-12);
        // Breaks in two cells of a 2 x 2 grid against breaks in the other two: correlation -1.
        let left = vec![ev(0.0, 0.0, 0.0), ev(0.0, 1.0, 0.0)];
        let right = vec![ev(1.0, 0.0, 0.0), ev(1.0, 1.0, 0.0)];
        let (ml, mr) = density_maps(&left, &right, 2);
        assert!((pearson(&ml, &mr) + 1.0).abs() < 1e-12);
        // Normals turned by 90 degrees fall in a bin 9 of 18 away: total variation 1.
        let turned: Vec<Event> =
            a.iter().map(|e| Event { normal: Vector2::new(-e.normal.y, e.normal.x), ..e.clone() }).collect();
        let (ha, ht) = (orientation_histogram(&a, 18), orientation_histogram(&turned, 18));
        assert!((0.5 * ha.iter().zip(&ht).map(|(x, y)| (x - y).abs()).sum::<f64>() - 1.0).abs() < 1e-12);
        // Compression: breaks along a line at 45 degrees give an inclination of 0.5 (of 90 degrees).
        let diagonal: Vec<Event> = (0..5).map(|k| ev(k as f64, k as f64, 0.0)).collect();
        assert!((main_crack(&diagonal, false, 0.0, 1.0) - 0.5).abs() < 1e-12);
    }
}
