//! The paper's trends (Nitka & Tejchman, section 3), judged on one engine's loading results:
//! each a statement, whether it holds, and the figures that say so.

use serde::{Deserialize, Serialize};

/// One loading run of a paper case, as `paper.json` lists it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PaperRow {
    pub case: String,
    pub engine: String,
    pub spheres: usize,
    pub bonds: usize,
    pub coordination_start: f64,
    /// Pa.
    pub peak_stress: f64,
    pub strain_at_peak: f64,
    /// Least-squares slope over 10-40% of the peak (Pa).
    pub modulus: f64,
    pub post_peak_reached: bool,
    pub broken_bonds_at_peak: u64,
    pub steps: u64,
    pub wall_s: f64,
    /// (strain at half the peak after it - strain at the peak) / strain at the peak: the
    /// post-peak part of the curve relative to the pre-peak one (small: brittle).
    pub ductility: Option<f64>,
    /// Of the broken bonds: the share whose crack (across the bond, perpendicular to its
    /// normal) is steeper than 45 degrees (isotropic damage: 0.5).
    pub steep_crack_share: f64,
    /// Of the broken bonds: the height of the band with most breaks over the specimen height,
    /// and the share of all breaks within a tenth of the height of it.
    pub main_crack_height: f64,
    pub main_crack_share: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trend {
    pub name: String,
    pub engine: String,
    /// Every case the trend reads was run (`paper --only` a subset leaves some unjudged: they
    /// neither hold nor fail the run).
    pub judged: bool,
    /// Judged, and it holds.
    pub holds: bool,
    pub evidence: String,
}

fn find<'a>(rows: &'a [PaperRow], engine: &str, case: &str) -> Option<&'a PaperRow> {
    rows.iter().find(|r| r.engine == engine && r.case == case)
}

fn mpa(x: f64) -> String {
    format!("{:.2} MPa", x / 1e6)
}

/// Whether `values` rise (or fall, `rising` false) strictly from one to the next.
fn monotone(values: &[f64], rising: bool) -> bool {
    values.windows(2).all(|w| if rising { w[1] > w[0] } else { w[1] < w[0] })
}

/// A trend over a series of cases (in order): each case's figure, and whether they rise or fall.
#[allow(clippy::too_many_arguments)]
fn series_trend(
    rows: &[PaperRow],
    engine: &str,
    absent: Absent,
    name: &str,
    cases: &[(&str, &str)],
    figure: fn(&PaperRow) -> Option<f64>,
    show: fn(f64) -> String,
    rising: bool,
) -> Trend {
    let found: Vec<(&str, Option<f64>)> =
        cases.iter().map(|(c, label)| (*label, find(rows, engine, c).and_then(figure))).collect();
    let evidence = cases
        .iter()
        .zip(&found)
        .map(|((c, _), (l, v))| {
            let value = match (v, find(rows, engine, c)) {
                (Some(v), _) => show(*v),
                (None, None) => absent(c).into(),
                // Only the ductility can be missing from a run.
                (None, Some(_)) => "not past half the peak".into(),
            };
            format!("{l}: {value}")
        })
        .collect::<Vec<_>>()
        .join(", ");
    let values: Vec<f64> = found.iter().filter_map(|(_, v)| *v).collect();
    // Run, but without the figure (a ductility not past half the peak): judged, and failed.
    let judged = cases.iter().all(|(c, _)| find(rows, engine, c).is_some());
    let holds = judged && values.len() == found.len() && values.len() >= 2 && monotone(&values, rising);
    Trend { name: name.into(), engine: engine.into(), judged, holds, evidence }
}

const P_SERIES: [(&str, &str); 4] =
    [("p90", "p = 90%"), ("p95", "p = 95%"), ("p100", "p = 100%"), ("p125", "p = 125%")];
const DMIN_SERIES: [(&str, &str); 4] = [
    ("dmin1", "d_min 1 mm"),
    ("dmin0.5", "d_min 0.5 mm"),
    ("dmin0.25", "d_min 0.25 mm"),
    ("dmin0.125", "d_min 0.125 mm"),
];

fn named(test: &str, series: &[(&'static str, &'static str)]) -> Vec<(String, &'static str)> {
    series.iter().map(|(s, l)| (format!("{test}-2d-{s}"), *l)).collect()
}

/// What a case without a row is said to be in a trend's evidence (see `trends_with`).
type Absent<'a> = &'a dyn Fn(&str) -> &'static str;

/// Every trend of the paper's section 3 for one engine.
pub fn trends(rows: &[PaperRow], engine: &str) -> Vec<Trend> {
    trends_with(rows, engine, &|_| "not run")
}

/// `trends`, with what the evidence says of a case that has no row (or whose figure is
/// missing): `absent(case)`, e.g. "not recorded" for a YADE reference never made.
pub fn trends_with(rows: &[PaperRow], engine: &str, absent: Absent) -> Vec<Trend> {
    let mut out = Vec::new();
    let peak = |r: &PaperRow| Some(r.peak_stress);
    let modulus = |r: &PaperRow| Some(r.modulus);
    let ductility = |r: &PaperRow| r.ductility;
    let gpa = |x: f64| format!("{:.1} GPa", x / 1e9);
    let plain = |x: f64| format!("{x:.3}");
    for test in ["compression", "tension"] {
        let p = named(test, &P_SERIES);
        let p: Vec<(&str, &str)> = p.iter().map(|(c, l)| (c.as_str(), *l)).collect();
        out.push(series_trend(rows, engine, absent, &format!("{test}: strength rises with p"), &p, peak, mpa, true));
        out.push(series_trend(
            rows,
            engine,
            absent,
            &format!("{test}: stiffness rises with p"),
            &p,
            modulus,
            gpa,
            true,
        ));
        out.push(series_trend(
            rows,
            engine,
            absent,
            &format!("{test}: brittleness rises with p (ductility falls)"),
            &p,
            ductility,
            plain,
            false,
        ));
    }
    out.push(dmin_compression(rows, engine, absent));
    let t = named("tension", &DMIN_SERIES);
    let t: Vec<(&str, &str)> = t.iter().map(|(c, l)| (c.as_str(), *l)).collect();
    out.push(series_trend(rows, engine, absent, "tension: strength falls as d_min falls", &t, peak, mpa, false));
    out.push(three_d(rows, engine));
    out.push(itz(rows, engine, absent));
    out.push(cracks(rows, engine));
    out
}

/// Over the d_min series the compression peak stays within +-10% of its mean.
fn dmin_compression(rows: &[PaperRow], engine: &str, absent: Absent) -> Trend {
    let cases = named("compression", &DMIN_SERIES);
    let found: Vec<(&str, Option<f64>)> =
        cases.iter().map(|(c, l)| (*l, find(rows, engine, c).map(|r| r.peak_stress))).collect();
    let values: Vec<f64> = found.iter().filter_map(|x| x.1).collect();
    let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
    let worst = values.iter().map(|v| (v - mean).abs() / mean).fold(0.0, f64::max);
    let evidence = format!(
        "{}; mean {}, largest deviation {:.1}%",
        cases
            .iter()
            .zip(&found)
            .map(|((c, _), (l, v))| format!("{l}: {}", v.map(mpa).unwrap_or_else(|| absent(c).into())))
            .collect::<Vec<_>>()
            .join(", "),
        mpa(mean),
        100.0 * worst
    );
    Trend {
        name: "compression: the peak stays within +-10% over the d_min series".into(),
        engine: engine.into(),
        judged: values.len() == found.len(),
        holds: values.len() == found.len() && worst <= 0.10,
        evidence,
    }
}

/// 3D is more ductile than 2D in compression (the 5 cm cube against the 2D prism of the same
/// grading, d_min = 1 mm): the paper's "the material indicated more ductility" (sec. 3.3). Its
/// 3D tension is not claimed more ductile ("the calculated ductility is too small", against the
/// laboratory), so the dog-bones' ductilities are given as evidence, not judged.
fn three_d(rows: &[PaperRow], engine: &str) -> Trend {
    let pair = |test: &str| {
        let (a, b) = (find(rows, engine, &format!("{test}-3d")), find(rows, engine, &format!("{test}-2d-dmin1")));
        (a.is_some() && b.is_some(), a.and_then(|r| r.ductility).zip(b.and_then(|r| r.ductility)))
    };
    let (judged, compression) = pair("compression");
    let mut parts = vec![match compression {
        Some((d3, d2)) => format!("compression: ductility 3D {d3:.3}, 2D {d2:.3}"),
        None => "compression: not run, or not past half the peak".into(),
    }];
    if let (_, Some((d3, d2))) = pair("tension") {
        parts.push(format!(
            "tension (not judged: the paper finds it too brittle in 3D): ductility 3D {d3:.3}, 2D {d2:.3}"
        ));
    }
    Trend {
        name: "3D is more ductile than 2D in compression".into(),
        engine: engine.into(),
        judged,
        holds: judged && compression.is_some_and(|(d3, d2)| d3 > d2),
        evidence: parts.join("; "),
    }
}

/// The three-phase (ITZ) specimen differs from the two-phase one at the same d_min, and how.
fn itz(rows: &[PaperRow], engine: &str, absent: Absent) -> Trend {
    let mut parts = Vec::new();
    let mut differs = false;
    let mut all = true;
    for test in ["compression", "tension"] {
        let names = (format!("{test}-2d-itz"), format!("{test}-2d-dmin0.25"));
        let (a, b) = (find(rows, engine, &names.0), find(rows, engine, &names.1));
        let (Some(a), Some(b)) = (a, b) else {
            all = false;
            let missing = if a.is_none() { &names.0 } else { &names.1 };
            parts.push(format!("{test}: {}", absent(missing)));
            continue;
        };
        let rel = |x: f64, y: f64| (x - y) / y;
        let (dp, dm) = (rel(a.peak_stress, b.peak_stress), rel(a.modulus, b.modulus));
        differs |= dp.abs() > 0.02 || dm.abs() > 0.02;
        let duct = match (a.ductility, b.ductility) {
            (Some(x), Some(y)) => format!(", ductility {x:.3} against {y:.3}"),
            _ => String::new(),
        };
        parts.push(format!(
            "{test}: peak {} against {} ({:+.1}%), modulus {:+.1}%{duct}",
            mpa(a.peak_stress),
            mpa(b.peak_stress),
            100.0 * dp,
            100.0 * dm
        ));
    }
    Trend {
        name: "the three-phase (ITZ) specimen differs from the two-phase one (d_min 0.25 mm)".into(),
        engine: engine.into(),
        judged: all,
        holds: all && differs,
        evidence: parts.join("; "),
    }
}

/// Compression cracks are vertical or inclined (most breaks open cracks steeper than 45
/// degrees); tension gives one crack across the neck (at least half the breaks within a tenth of
/// the height of the main band, which lies in the neck).
fn cracks(rows: &[PaperRow], engine: &str) -> Trend {
    let mine: Vec<&PaperRow> = rows.iter().filter(|r| r.engine == engine).collect();
    let comp: Vec<&&PaperRow> = mine.iter().filter(|r| r.case.starts_with("compression")).collect();
    let tens: Vec<&&PaperRow> = mine.iter().filter(|r| r.case.starts_with("tension")).collect();
    let steep = comp.iter().filter(|r| r.steep_crack_share > 0.5).count();
    let one_crack =
        tens.iter().filter(|r| r.main_crack_share >= 0.5 && (0.2..=0.8).contains(&r.main_crack_height)).count();
    Trend {
        name: "compression cracks are vertical or inclined; tension gives one crack across the neck".into(),
        engine: engine.into(),
        judged: !comp.is_empty() && !tens.is_empty(),
        holds: !comp.is_empty() && !tens.is_empty() && steep == comp.len() && one_crack == tens.len(),
        evidence: format!(
            "compression: {steep} of {} cases with most cracks steeper than 45 degrees ({}); tension: {one_crack} of {} \
             with one band across the neck ({})",
            comp.len(),
            comp.iter()
                .map(|r| format!("{} {:.0}%", r.case, 100.0 * r.steep_crack_share))
                .collect::<Vec<_>>()
                .join(", "),
            tens.len(),
            tens.iter()
                .map(|r| format!("{} at {:.2} H, {:.0}% of breaks", r.case, r.main_crack_height, 100.0 * r.main_crack_share))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(case: &str, peak: f64, modulus: f64, ductility: f64) -> PaperRow {
        PaperRow {
            case: case.into(),
            engine: "rust".into(),
            spheres: 1,
            bonds: 1,
            coordination_start: 4.0,
            peak_stress: peak,
            strain_at_peak: 1e-3,
            modulus,
            post_peak_reached: true,
            broken_bonds_at_peak: 0,
            steps: 1,
            wall_s: 0.0,
            ductility: Some(ductility),
            steep_crack_share: 0.8,
            main_crack_height: 0.5,
            main_crack_share: 0.7,
        }
    }

    #[test]
    fn a_rising_series_holds_and_a_dip_does_not() {
        let rows = vec![
            row("compression-2d-p90", 30e6, 20e9, 0.5),
            row("compression-2d-p95", 35e6, 22e9, 0.4),
            row("compression-2d-p100", 40e6, 25e9, 0.3),
            row("compression-2d-p125", 38e6, 30e9, 0.2),
        ];
        let t = trends(&rows, "rust");
        let by = |n: &str| t.iter().find(|x| x.name == n).unwrap().clone();
        let s = by("compression: strength rises with p");
        assert!(!s.holds && s.evidence.contains("p = 125%: 38.00 MPa"), "{s:?}");
        assert!(by("compression: stiffness rises with p").holds);
        assert!(by("compression: brittleness rises with p (ductility falls)").holds);
        assert!(s.judged && !s.holds);
        // The tension series was not run: its trends are not judged (and do not hold), and say so.
        let t = by("tension: strength rises with p");
        assert!(!t.judged && !t.holds && t.evidence.contains("not run"), "{t:?}");
        // Run without the figure (not past half the peak): judged, and it fails.
        let mut rows = rows;
        rows[3].ductility = None;
        let b = trends(&rows, "rust").into_iter().find(|x| x.name.starts_with("compression: brittleness")).unwrap();
        assert!(b.judged && !b.holds, "{b:?}");
        assert!(b.evidence.contains("p = 125%: not past half the peak") && !b.evidence.contains("not run"), "{b:?}");
    }

    /// A case without a row is what `absent` says of it, in every kind of trend that reads it;
    /// the others keep "not run".
    #[test]
    fn the_evidence_says_what_a_missing_case_is() {
        let mut rows = vec![
            row("compression-2d-dmin1", 30e6, 20e9, 0.5),
            row("compression-2d-dmin0.5", 31e6, 20e9, 0.5),
            row("compression-2d-dmin0.25", 32e6, 20e9, 0.5),
            row("tension-2d-dmin1", 3e6, 20e9, 0.5),
            row("tension-2d-dmin0.5", 2.9e6, 20e9, 0.5),
            row("tension-2d-dmin0.25", 2.8e6, 20e9, 0.5),
            row("compression-2d-itz", 30e6, 20e9, 0.5),
        ];
        rows.iter_mut().for_each(|r| r.engine = "yade".into());
        let absent =
            |c: &str| if c.ends_with("dmin0.125") || c == "tension-2d-itz" { "not recorded" } else { "not run" };
        let t = trends_with(&rows, "yade", &absent);
        let by = |n: &str| t.iter().find(|x| x.name.starts_with(n)).unwrap().clone();
        let d = by("compression: the peak stays");
        assert!(!d.judged && d.evidence.contains("d_min 0.125 mm: not recorded"), "{d:?}");
        let d = by("tension: strength falls");
        assert!(!d.judged && d.evidence.contains("d_min 0.125 mm: not recorded"), "{d:?}");
        let i = by("the three-phase");
        assert!(!i.judged && i.evidence.contains("tension: not recorded"), "{i:?}");
        let p = by("compression: strength rises with p");
        assert!(!p.judged && p.evidence.contains("p = 90%: not run") && !p.evidence.contains("recorded"), "{p:?}");
    }

    #[test]
    fn the_dmin_compression_band_is_ten_percent_of_the_mean() {
        let mk = |p: [f64; 4]| {
            ["dmin1", "dmin0.5", "dmin0.25", "dmin0.125"]
                .iter()
                .zip(p)
                .map(|(s, v)| row(&format!("compression-2d-{s}"), v, 1.0, 1.0))
                .collect::<Vec<_>>()
        };
        // Mean 40: 44 is 10% above it.
        assert!(dmin_compression(&mk([44e6, 40e6, 38e6, 38e6]), "rust", &|_| "not run").holds);
        assert!(!dmin_compression(&mk([46e6, 40e6, 37e6, 37e6]), "rust", &|_| "not run").holds);
    }

    /// Judged on compression alone; tension is evidence only (the paper calls 3D tension too
    /// brittle against the laboratory, not more ductile than 2D).
    #[test]
    fn three_d_ductility_is_judged_on_compression() {
        let mut rows = vec![
            row("compression-3d", 1.0, 1.0, 0.9),
            row("compression-2d-dmin1", 1.0, 1.0, 0.7),
            row("tension-3d", 1.0, 1.0, 0.1),
            row("tension-2d-dmin1", 1.0, 1.0, 0.7),
        ];
        let t = three_d(&rows, "rust");
        assert!(t.judged && t.holds, "{t:?}");
        assert!(t.evidence.contains("tension (not judged"), "{t:?}");
        rows[0].ductility = Some(0.5);
        assert!(!three_d(&rows, "rust").holds);
        let t = three_d(&rows[2..], "rust");
        assert!(!t.judged && !t.holds, "{t:?}");
    }
}
