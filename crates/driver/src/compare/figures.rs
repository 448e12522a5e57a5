//! The figures of one loading run that the paper's claims are judged on, beyond the summary's:
//! a ductility from energies, the stress's record-to-record fluctuation, and where the post-peak
//! breaks gather (the macro-crack). docs/paper.md gives the reasons for each definition.

use crate::results::loading::{CurveRow, Event};
use dempar_engine::specimen::Shape;
use serde::{Deserialize, Serialize};

/// (energy from the peak until the stress is back down to half the peak) / (energy up to the
/// peak), the areas under the recorded curve. Unlike (strain at half the peak / strain at the
/// peak, less 1) it does not jump when a later hump of a noisy softening branch decides where
/// "half the peak" is first crossed: a hump adds its area, not its strain. `peak` is the run's peak stress
/// (tracked every step, so at or above the largest record: the run's stop rule reads the same
/// half). `None` when the curve never falls to half the peak after it.
pub fn energy_ductility(curve: &[CurveRow], peak: f64) -> Option<f64> {
    let k = peak_record(curve)?;
    let area = |a: &CurveRow, b: &CurveRow| 0.5 * (a.stress + b.stress) * (b.strain - a.strain);
    let pre: f64 =
        curve[..=k].windows(2).map(|w| area(&w[0], &w[1])).sum::<f64>() + 0.5 * curve[0].stress * curve[0].strain;
    let mut post = 0.0;
    for w in curve[k..].windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if b.stress < 0.5 * peak {
            // The last segment up to where it crosses half the peak.
            let t = (a.stress - 0.5 * peak) / (a.stress - b.stress);
            let cross = CurveRow { strain: a.strain + t * (b.strain - a.strain), stress: 0.5 * peak, ..*a };
            post += area(a, &cross);
            return (pre > 0.0).then_some(post / pre);
        }
        post += area(a, b);
    }
    None
}

/// The record with the largest stress (the first of equals).
fn peak_record(curve: &[CurveRow]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, r) in curve.iter().enumerate() {
        if r.stress.is_finite() && best.is_none_or(|b| r.stress > curve[b].stress) {
            best = Some(i);
        }
    }
    best.filter(|&k| curve[k].stress > 0.0)
}

/// The stress's fluctuation on the loading branch: the root mean square of each record's
/// departure from the mean of its two neighbours (the part of the curve no smooth branch has),
/// over the peak stress, for the records from 10% of the peak up to the peak. Records are equally
/// spaced in strain, so a smooth branch gives about 0. `None` with fewer than three such records.
pub fn stress_fluctuation(curve: &[CurveRow]) -> Option<f64> {
    let k = peak_record(curve)?;
    let peak = curve[k].stress;
    let start = curve[..=k].iter().position(|r| r.stress >= 0.1 * peak)?;
    let branch = &curve[start..=k];
    if branch.len() < 3 {
        return None;
    }
    let sq: Vec<f64> = branch
        .windows(3)
        .map(|w| {
            let d = w[1].stress - 0.5 * (w[0].stress + w[2].stress);
            d * d
        })
        .collect();
    Some((sq.iter().sum::<f64>() / sq.len() as f64).sqrt() / peak)
}

/// Where the breaks after the peak gather: the band (a tenth of the specimen's height wide,
/// through the specimen's plane at any orientation) holding most of them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CrackBand {
    /// The band's direction from the horizontal, 0-90 degrees (0: a horizontal crack, 90: a
    /// vertical one; a band inclined either way gives the same angle).
    pub angle_deg: f64,
    /// The height of the band's centre line where it crosses the specimen's middle, over the
    /// height (0 bottom, 1 top). A steep band off the middle crosses it outside the specimen
    /// (below 0 or above 1): `across` places such a band.
    pub height: f64,
    /// Where the band's centre line crosses mid-height, over the width (0 left, 1 right).
    #[serde(default = "half")]
    pub across: f64,
    /// The share of the post-peak breaks inside the band.
    pub share: f64,
    /// The share of the specimen's in-plane area inside the band: what `share` would be if the
    /// breaks were spread evenly.
    pub area_share: f64,
    /// The breaks counted (after the peak).
    pub breaks: usize,
}

fn half() -> f64 {
    0.5
}

impl CrackBand {
    /// Where the band lies, in words: a steep band (45 degrees and more) by where it crosses
    /// mid-height, a flat one by where it crosses the middle.
    pub fn place(&self) -> String {
        if self.angle_deg >= 45.0 {
            format!("{:.0} deg across mid-height at {:.2} W", self.angle_deg, self.across)
        } else {
            format!("{:.0} deg at {:.2} H", self.angle_deg, self.height)
        }
    }

    /// share / area_share: 1 for breaks spread evenly, larger as they localize.
    pub fn localization(&self) -> f64 {
        if self.area_share > 0.0 {
            self.share / self.area_share
        } else {
            0.0
        }
    }
}

/// The densest band of the breaks after `peak_step`, over orientations every 5 degrees and
/// offsets every 40th of the height. `None` with fewer than 10 such breaks (no crack to place).
/// `y_bottom` is the specimen's lowest y (the shape's y = 0).
pub fn crack_band(events: &[Event], peak_step: u64, shape: &Shape, y_bottom: f64) -> Option<CrackBand> {
    let (w, h) = (shape.width(), shape.height());
    let pts: Vec<(f64, f64)> =
        events.iter().filter(|e| e.step > peak_step).map(|e| (e.at.x - 0.5 * w, e.at.y - y_bottom - 0.5 * h)).collect();
    // Fewer breaks make no band worth the name.
    if pts.len() < 10 {
        return None;
    }
    // The specimen's area as a grid of points, each inside the shape's outline.
    let n = 120;
    let mut area = Vec::new();
    for i in 0..n {
        let y = (i as f64 + 0.5) / n as f64 * h;
        let half = 0.5 * shape.section_width(y);
        for j in 0..n {
            let x = (j as f64 + 0.5) / n as f64 * w;
            if (x - 0.5 * w).abs() <= half {
                area.push((x - 0.5 * w, y - 0.5 * h));
            }
        }
    }
    let half_band = 0.05 * h;
    // The band with the largest share; of equal shares, the one whose breaks lie nearest its
    // centre line (a straight crack at 60 degrees also fits whole in the bands at 55 and 65).
    let mut best: Option<(CrackBand, f64)> = None;
    for a in 0..36 {
        // The band's direction at angle t from the x axis; its normal (-sin t, cos t).
        let t = (a as f64 * 5.0).to_radians();
        let (nx, ny) = (-t.sin(), t.cos());
        let offset = |p: &(f64, f64)| p.0 * nx + p.1 * ny;
        for k in -20..=20 {
            let c = k as f64 * h / 40.0;
            let inside = |p: &&(f64, f64)| (offset(p) - c).abs() <= half_band;
            let (count, sq) = pts.iter().filter(inside).fold((0usize, 0.0), |(n, s), p| {
                let d = offset(p) - c;
                (n + 1, s + d * d)
            });
            let share = count as f64 / pts.len() as f64;
            let fit = if count > 0 { sq / count as f64 } else { f64::INFINITY };
            if best.is_none_or(|(b, f)| share > b.share || (share == b.share && fit < f)) {
                let area_share = area.iter().filter(inside).count() as f64 / area.len().max(1) as f64;
                // Where the centre line crosses x = 0 (the specimen's middle): c / cos t.
                let height = if ny.abs() > 1e-9 { 0.5 + c / ny / h } else { 0.5 };
                // And where it crosses y = 0 (mid-height): -c / sin t.
                let across = if nx.abs() > 1e-9 { 0.5 + c / nx / w } else { 0.5 };
                let deg = a as f64 * 5.0;
                let band = CrackBand {
                    angle_deg: if deg > 90.0 { 180.0 - deg } else { deg },
                    height,
                    across,
                    share,
                    area_share,
                    breaks: pts.len(),
                };
                best = Some((band, fit));
            }
        }
    }
    best.map(|(b, _)| b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::curves::tests::curve;
    use dempar_engine::nalgebra::Vector2;

    /// A triangle up to the peak and a line down to zero: pre = 1/2 e_p s_p; post to half the
    /// peak = the trapezoid (s_p + s_p/2)/2 x (half the descent's strain).
    #[test]
    fn energy_ductility_is_the_ratio_of_the_areas() {
        let c = curve(&[(0.0, 0.0), (1.0, 10.0), (2.0, 20.0), (3.0, 10.0), (4.0, 0.0)]);
        // pre = 5 + 15 = 20; the stress is back at half the peak (10) at strain 3, so post is
        // the trapezoid from strain 2 to 3: 15.
        assert_eq!(energy_ductility(&c, 20.0), Some(15.0 / 20.0));
        // Never back down to half the peak: none.
        assert_eq!(energy_ductility(&curve(&[(0.0, 0.0), (1.0, 10.0), (2.0, 8.0)]), 10.0), None);
        // Half of a tracked peak above the largest record (21, between records): the crossing
        // at 10.5, 0.95 of the way from (2, 20) to (3, 10).
        let d = energy_ductility(&c, 21.0).unwrap();
        assert!((d - 0.5 * (20.0 + 10.5) * 0.95 / 20.0).abs() < 1e-12, "{d}");
        // A second hump after the first fall below half is not counted.
        let humped = curve(&[(0.0, 0.0), (1.0, 10.0), (2.0, 4.0), (3.0, 9.0), (4.0, 0.0)]);
        let d = energy_ductility(&humped, 10.0).unwrap();
        // pre 5; post: from (1,10) to the crossing at stress 5, t = 5/6: 0.5 (10 + 5) 5/6 = 6.25.
        assert!((d - 6.25 / 5.0).abs() < 1e-12, "{d}");
    }

    #[test]
    fn a_straight_branch_has_no_fluctuation_and_a_sawtooth_does() {
        let straight = curve(&(0..20).map(|i| (i as f64, i as f64)).collect::<Vec<_>>());
        assert!(stress_fluctuation(&straight).unwrap() < 1e-15);
        // +-0.5 on every other record of a ramp to 19: each departure is 0.5 - (-0.5) = 1 in
        // magnitude, over the peak.
        let saw: Vec<(f64, f64)> =
            (0..20).map(|i| (i as f64, i as f64 + if i % 2 == 0 { 0.5 } else { -0.5 })).collect();
        let f = stress_fluctuation(&curve(&saw)).unwrap();
        // The peak is 18.5 (records 18 and 19).
        assert!((f - 1.0 / 18.5).abs() < 1e-12, "{f}");
    }

    fn ev(step: u64, x: f64, y: f64) -> Event {
        Event { step, at: Vector2::new(x, y), normal: Vector2::new(0.0, 1.0), tension: true }
    }

    /// Breaks along a line at 60 degrees through the middle of a 0.1 m prism are found there,
    /// localized; breaks spread over the whole prism are not.
    #[test]
    fn the_band_finds_an_inclined_crack_and_not_diffuse_damage() {
        let shape = Shape::prism_2d(0.1, 0.1);
        let t = 60f64.to_radians();
        let line: Vec<Event> = (0..50)
            .map(|i| {
                let s = (i as f64 / 49.0 - 0.5) * 0.08;
                ev(10, 0.05 + s * t.cos(), 0.05 + s * t.sin())
            })
            .collect();
        let b = crack_band(&line, 5, &shape, 0.0).unwrap();
        assert_eq!(b.angle_deg, 60.0, "{b:?}");
        assert!((b.height - 0.5).abs() < 0.03 && b.share == 1.0 && b.localization() > 5.0, "{b:?}");
        // Before the peak: not counted.
        assert!(crack_band(&line, 10, &shape, 0.0).is_none());
        let mut rng = dempar_engine::specimen::rng::Rng::new(7);
        let spread: Vec<Event> = (0..2000).map(|_| ev(10, 0.1 * rng.uniform(), 0.1 * rng.uniform())).collect();
        let b = crack_band(&spread, 5, &shape, 0.0).unwrap();
        assert!(b.localization() < 1.3, "{b:?}");
    }

    /// A vertical crack at a quarter of the width crosses the middle line nowhere inside the
    /// specimen: it is placed by where it crosses mid-height.
    #[test]
    fn a_steep_band_off_the_middle_is_placed_across_the_width() {
        let shape = Shape::prism_2d(0.1, 0.1);
        let line: Vec<Event> = (0..50).map(|i| ev(10, 0.025, 0.01 + 0.08 * i as f64 / 49.0)).collect();
        let b = crack_band(&line, 5, &shape, 0.0).unwrap();
        assert_eq!(b.angle_deg, 90.0, "{b:?}");
        assert!((b.across - 0.25).abs() < 0.03, "{b:?}");
        assert!(b.place().starts_with("90 deg across mid-height at 0.2"), "{}", b.place());
    }
}
