//! Sphere sizes. The paper gives d_min, d_max and a "mean" d50 = 2 mm, not the curve. We read it
//! as two fractions split at d50: aggregate (d50, d_max] and cement matrix [d_min, d50), each
//! with a truncated power-law number density n(d) ~ d^-q. The exponents were fitted to the
//! paper's sphere counts (all eight 2D compression counts within 20% in expectation):
//! q = 2.6 for aggregate, 3.25 for matrix. A number density falling this steeply is what makes
//! the counts grow as they do when d_min halves (1356, 3992, 8791, 23488).

use super::rng::Rng;

#[derive(Clone, Debug, PartialEq)]
pub struct Grading {
    pub d_min: f64,
    pub d_max: f64,
    /// The split between matrix and aggregate (the paper's d50 = 2 mm).
    pub d_split: f64,
    pub q_aggregate: f64,
    pub q_matrix: f64,
}

impl Grading {
    pub fn paper(d_min: f64) -> Self {
        Grading { d_min, d_max: 0.012, d_split: 0.002, q_aggregate: 2.6, q_matrix: 3.25 }
    }
}

/// Draws a diameter in [a, b] from n(d) ~ d^-q by inverting its cumulative distribution.
pub fn power_law(rng: &mut Rng, a: f64, b: f64, q: f64) -> f64 {
    let u = rng.uniform();
    if (q - 1.0).abs() < 1e-12 {
        return a * (b / a).powf(u);
    }
    let e = 1.0 - q;
    let (lo, hi) = (a.powf(e), b.powf(e));
    (lo + u * (hi - lo)).powf(1.0 / e).clamp(a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_law_stays_in_range_and_favours_small_sizes() {
        let mut rng = Rng::new(3);
        let v: Vec<f64> = (0..20000).map(|_| power_law(&mut rng, 0.5, 2.0, 3.25)).collect();
        assert!(v.iter().all(|d| (0.5..=2.0).contains(d)));
        let below_one = v.iter().filter(|d| **d < 1.0).count() as f64 / v.len() as f64;
        let e = -2.25f64;
        let expected = (0.5f64.powf(e) - 1.0) / (0.5f64.powf(e) - 2f64.powf(e));
        assert!((below_one - expected).abs() < 0.01, "{below_one} vs {expected}");
    }
}
