//! The metrics a loading test is judged by, each with its default tolerance and direction; a
//! case's `compare.tolerances` may replace any default. `compare` computes the metrics.

use std::collections::BTreeMap;

/// Whether a metric passes at most or at least its tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    AtMost,
    AtLeast,
}

/// Name, default tolerance, and direction of each metric.
pub const METRICS: [(&str, f64, Bound); 15] = [
    // Before any bond breaks the two engines should agree to round-off.
    ("stress_before_first_break_rel_diff", 1e-9, Bound::AtMost),
    ("peak_stress_rel_err", 0.03, Bound::AtMost),
    ("strain_at_peak_rel_err", 0.05, Bound::AtMost),
    ("modulus_rel_err", 0.01, Bound::AtMost),
    // RMS stress difference on a common strain grid, over the reference peak.
    ("curve_distance_pre_peak", 0.03, Bound::AtMost),
    ("curve_distance_post_peak", 0.15, Bound::AtMost),
    ("energy_rel_err", 0.10, Bound::AtMost),
    ("coordination_start_diff", 0.01, Bound::AtMost),
    ("coordination_peak_diff", 0.1, Bound::AtMost),
    ("coordination_end_diff", 0.3, Bound::AtMost),
    ("bonds_broken_at_peak_rel_diff", 0.5, Bound::AtMost),
    ("tension_share_diff", 0.2, Bound::AtMost),
    ("crack_map_correlation", 0.5, Bound::AtLeast),
    ("orientation_histogram_distance", 0.3, Bound::AtMost),
    ("main_crack_location_diff", 0.2, Bound::AtMost),
];

/// Default tolerances by name.
pub fn default_tolerances() -> BTreeMap<String, f64> {
    METRICS.iter().map(|&(k, v, _)| (k.to_string(), v)).collect()
}

/// The direction of a metric (`AtMost` for a name not listed).
pub fn bound(name: &str) -> Bound {
    METRICS.iter().find(|m| m.0 == name).map(|m| m.2).unwrap_or(Bound::AtMost)
}
