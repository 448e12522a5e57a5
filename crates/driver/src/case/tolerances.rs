//! The metrics a loading test is judged by, each with its default tolerance and direction; a
//! case's `compare.tolerances` may replace any default. `compare::loading` computes them: one
//! list, the enum below, which its computation matches exhaustively.

use std::collections::BTreeMap;

/// Whether a metric passes at most or at least its tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    AtMost,
    AtLeast,
}

/// Declares the metrics once: variant, name in verdict.json and case files, default tolerance,
/// direction.
macro_rules! loading_metrics {
    ($($(#[$doc:meta])* $variant:ident = $name:literal, $tol:expr, $bound:ident;)*) => {
        /// A loading test's metric (two runs of one case compared).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum LoadingMetric {
            $($(#[$doc])* $variant,)*
        }

        impl LoadingMetric {
            pub const ALL: &'static [LoadingMetric] = &[$(LoadingMetric::$variant,)*];

            /// Its name in verdict.json and in a case's `compare.tolerances`.
            pub fn name(self) -> &'static str {
                match self {
                    $(LoadingMetric::$variant => $name,)*
                }
            }

            pub fn default_tolerance(self) -> f64 {
                match self {
                    $(LoadingMetric::$variant => $tol,)*
                }
            }

            pub fn bound(self) -> Bound {
                match self {
                    $(LoadingMetric::$variant => Bound::$bound,)*
                }
            }
        }
    };
}

loading_metrics! {
    /// Before any bond breaks the two engines should agree to round-off.
    StressBeforeFirstBreakRelDiff = "stress_before_first_break_rel_diff", 1e-9, AtMost;
    PeakStressRelErr = "peak_stress_rel_err", 0.03, AtMost;
    StrainAtPeakRelErr = "strain_at_peak_rel_err", 0.05, AtMost;
    ModulusRelErr = "modulus_rel_err", 0.01, AtMost;
    /// RMS stress difference on a common strain grid, over the reference peak.
    CurveDistancePrePeak = "curve_distance_pre_peak", 0.03, AtMost;
    CurveDistancePostPeak = "curve_distance_post_peak", 0.15, AtMost;
    EnergyRelErr = "energy_rel_err", 0.10, AtMost;
    CoordinationStartDiff = "coordination_start_diff", 0.01, AtMost;
    CoordinationPeakDiff = "coordination_peak_diff", 0.1, AtMost;
    CoordinationEndDiff = "coordination_end_diff", 0.3, AtMost;
    BondsBrokenAtPeakRelDiff = "bonds_broken_at_peak_rel_diff", 0.5, AtMost;
    TensionShareDiff = "tension_share_diff", 0.2, AtMost;
    CrackMapCorrelation = "crack_map_correlation", 0.5, AtLeast;
    OrientationHistogramDistance = "orientation_histogram_distance", 0.3, AtMost;
    MainCrackLocationDiff = "main_crack_location_diff", 0.2, AtMost;
}

impl LoadingMetric {
    /// The metric of that name.
    pub fn parse(name: &str) -> Option<LoadingMetric> {
        LoadingMetric::ALL.iter().copied().find(|m| m.name() == name)
    }
}

/// Default tolerances by name.
pub fn default_tolerances() -> BTreeMap<String, f64> {
    LoadingMetric::ALL.iter().map(|m| (m.name().to_string(), m.default_tolerance())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_metric_has_one_name_and_parses_back() {
        let names: std::collections::BTreeSet<&str> = LoadingMetric::ALL.iter().map(|m| m.name()).collect();
        assert_eq!(names.len(), LoadingMetric::ALL.len());
        for &m in LoadingMetric::ALL {
            assert_eq!(LoadingMetric::parse(m.name()), Some(m));
        }
        assert_eq!(LoadingMetric::parse("peak_stress"), None);
        assert_eq!(LoadingMetric::CrackMapCorrelation.bound(), Bound::AtLeast);
    }
}
