//! One trend per claim of the paper's section 3, each with its sentence. The reasons for each
//! reading (which figure, which cases, which band) are in docs/paper.md, "The claims".

use super::judge::{above, all_of, ratio_within, same, series, Claim, Ctx};
use super::{PaperRow, Trend, Verdict};

fn mpa(x: f64) -> String {
    format!("{:.2} MPa", x / 1e6)
}
fn gpa(x: f64) -> String {
    format!("{:.1} GPa", x / 1e9)
}
fn plain(x: f64) -> String {
    format!("{x:.3}")
}
fn permille(x: f64) -> String {
    format!("{:.3} per mille", 1e3 * x)
}
fn percent(x: f64) -> String {
    format!("{:.3}%", 100.0 * x)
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

fn claim(name: impl Into<String>, section: &'static str, quote: &'static str) -> Claim {
    Claim { name: name.into(), section, quote }
}

const NO_DUCTILITY: &str = "not past half the peak";
const P_QUOTE: &str = "The higher the initial porosity p, the larger is the strength and stiffness, and the smaller \
is the material ductility.";
const DMIN_SAME: &str = "The stress peak and strain corresponding to the peak are almost the same.";
const DMIN_TENSION: &str = "In turn, for tension, the material ductility is not affected, however the strength \
decreases with decreasing minimum sphere diameter d_min (Fig.4B).";
const ITZ_QUOTE: &str = "The material ductility was improved.";
const CRACK_QUOTE: &str = "For compression, vertical and inclined cracks appear (Fig.7A), and for tension, a single \
crack forms in a narrower specimen region and propagates then horizontally across it (Figs.7B).";
const NO_LAB: &str = "not judged: no laboratory value of van Mier (1986) or van Vliet & van Mier (2000) from a \
citable source is in the project (docs/paper.md, \"The laboratory\")";

pub(super) fn all(ctx: &Ctx) -> Vec<Trend> {
    let peak: fn(&PaperRow) -> Option<f64> = |r| Some(r.peak_stress);
    let modulus: fn(&PaperRow) -> Option<f64> = |r| r.modulus.is_finite().then_some(r.modulus);
    let strain: fn(&PaperRow) -> Option<f64> = |r| Some(r.strain_at_peak);
    let ductility: fn(&PaperRow) -> Option<f64> = |r| r.energy_ductility;
    let fluctuation: fn(&PaperRow) -> Option<f64> = |r| r.stress_fluctuation;
    let mut out = Vec::new();

    // 3.1, Fig. 3.
    for test in ["compression", "tension"] {
        let p = named(test, &P_SERIES);
        let c = |what: &str| claim(format!("{test}: {what}"), "3.1", P_QUOTE);
        out.push(series(ctx, &c("strength rises with p"), &p, peak, mpa, "no figure", true));
        out.push(series(ctx, &c("stiffness rises with p"), &p, modulus, gpa, "no figure", true));
        out.push(series(ctx, &c("ductility falls as p rises"), &p, ductility, plain, NO_DUCTILITY, false));
    }
    out.push(ctx.trend(
        &claim(
            "tension: the strength more than twice the laboratory's",
            "3.1",
            "Moreover, the tensile strength is more than twice bigger than in a laboratory test [9].",
        ),
        Verdict::NotJudged,
        0,
        NO_LAB.into(),
    ));

    // 3.2, Fig. 4.
    let dc = named("compression", &DMIN_SERIES);
    let dt = named("tension", &DMIN_SERIES);
    out.push(series(
        ctx,
        &claim(
            "compression: less brittle after the peak as d_min falls",
            "3.2",
            "For compression, if smaller spheres are taken (Fig.4A), the concrete response after the peak is less \
brittle.",
        ),
        &dc,
        ductility,
        plain,
        NO_DUCTILITY,
        true,
    ));
    out.push(same(
        ctx,
        &claim("compression: the peak almost the same over d_min", "3.2", DMIN_SAME),
        &dc,
        peak,
        mpa,
        0.10,
    ));
    out.push(same(
        ctx,
        &claim("compression: the strain at the peak almost the same over d_min", "3.2", DMIN_SAME),
        &dc,
        strain,
        permille,
        0.10,
    ));
    out.push(same(
        ctx,
        &claim("tension: the ductility not affected by d_min", "3.2", DMIN_TENSION),
        &dt,
        ductility,
        plain,
        0.10,
    ));
    out.push(series(
        ctx,
        &claim("tension: the strength falls as d_min falls", "3.2", DMIN_TENSION),
        &dt,
        peak,
        mpa,
        "no figure",
        false,
    ));
    // "about 50%" and "about 10%", each read to the nearest 10%: (1.45 to 1.55) / (1.15 to 1.05).
    out.push(ratio_within(
        ctx,
        &claim(
            "tension: d_min 1 mm about 50% and d_min 0.5 mm about 10% above the laboratory (their ratio)",
            "3.2",
            "The concrete strength is too high at d_min =1mm (by about 50%) and at d_min =0.5 mm (by about 10%).",
        ),
        dt[0].clone(),
        dt[1].clone(),
        peak,
        mpa,
        (1.45 / 1.15, 1.55 / 1.05),
    ));

    // 3.3, Fig. 5: the cube against the 2D prism of the same grading (d_min 1 mm).
    let quote = "The material indicated more ductility and the stress fluctuations were smaller.";
    let (cube, prism) = (("compression-3d".to_string(), "3D"), ("compression-2d-dmin1".to_string(), "2D"));
    out.push(above(
        ctx,
        &claim("compression: 3D more ductile than 2D", "3.3", quote),
        cube.clone(),
        prism.clone(),
        ductility,
        plain,
        NO_DUCTILITY,
    ));
    out.push(above(
        ctx,
        &claim("compression: 3D stress fluctuations smaller than 2D", "3.3", quote),
        prism,
        cube,
        fluctuation,
        percent,
        "no loading branch",
    ));
    for (name, quote) in [
        (
            "compression: 3D very similar to the laboratory",
            "The numerical material response was very similar to the laboratory test (note that during compression, \
the size effect is almost negligible [8]).",
        ),
        (
            "tension: 3D ductility too small and strength too high against the laboratory",
            "The DEM results for tension (Fig.5B) show that the calculated ductility is too small due to the lack of \
small aggregate particles. The calculated strength is too high caused mainly by a size effect [9].",
        ),
    ] {
        out.push(ctx.trend(&claim(name, "3.3", quote), Verdict::NotJudged, 0, NO_LAB.into()));
    }

    // 3.4, Fig. 6: the three-phase specimen against the two-phase one of the same d_min.
    for test in ["compression", "tension"] {
        out.push(above(
            ctx,
            &claim(format!("{test}: the three-phase (ITZ) material more ductile"), "3.4", ITZ_QUOTE),
            (format!("{test}-2d-itz"), "ITZ"),
            (format!("{test}-2d-dmin0.25"), "two phases, d_min 0.25 mm"),
            ductility,
            plain,
            NO_DUCTILITY,
        ));
    }
    out.push(ctx.trend(
        &claim(
            "the three-phase (ITZ) curves against the laboratory",
            "3.4",
            "The calculated stress-strain curves correspond well to the laboratory test results (Fig.6).",
        ),
        Verdict::NotJudged,
        0,
        NO_LAB.into(),
    ));
    out.push(cracks(ctx, "compression"));
    out.push(cracks(ctx, "tension"));

    // 3.5, Figs. 8-10: which side a crack starts from or wins is the specimen's, not the model's.
    for (name, quote) in [
        (
            "compression: two cracks near the peak, one dominating after it",
            "For compression, two cracks develop near the peak stress, however after the peak, the left one dominates.",
        ),
        (
            "tension: a horizontal crack running from one side to the other",
            "For tension, an almost horizontal crack starts from the left side of the specimen and propagates next to \
the right side.",
        ),
    ] {
        out.push(
            ctx.trend(
                &claim(name, "3.5", quote),
                Verdict::NotJudged,
                0,
                "not judged: the order in which a crack grows, and which of two wins, is not measured (which side is \
the random specimen's, not a claim another specimen can repeat)"
                    .into(),
            ),
        );
    }
    out
}

/// Whether a run's post-peak breaks form the test's macro-crack: a band (a tenth of the height
/// wide) holding at least twice the share of the breaks an even spread would put there, steeper
/// than 45 degrees in compression, within 30 degrees of horizontal and inside the narrower middle
/// (0.2 to 0.8 of the height) in tension.
fn macro_crack(r: &PaperRow, compression: bool) -> bool {
    r.crack_band.is_some_and(|b| {
        let oriented =
            if compression { b.angle_deg >= 45.0 } else { b.angle_deg <= 30.0 && (0.2..=0.8).contains(&b.height) };
        b.localization() >= 2.0 && oriented
    })
}

/// The crack claim for one test, over every case of it: each case has the macro-crack in more
/// than half its seeds.
fn cracks(ctx: &Ctx, test: &str) -> Trend {
    let compression = test == "compression";
    let name = if compression {
        "compression: vertical or inclined macro-cracks"
    } else {
        "tension: one horizontal crack across the narrower region"
    };
    let c = claim(name, "3.4", CRACK_QUOTE);
    // The paper's specimens of the test (a case of another name is not one the paper shows).
    let mut paper: Vec<String> =
        named(test, &P_SERIES).into_iter().chain(named(test, &DMIN_SERIES)).map(|c| c.0).collect();
    paper.extend([format!("{test}-2d-itz"), format!("{test}-3d")]);
    let mut cases: Vec<&str> = paper.iter().map(String::as_str).filter(|case| !ctx.runs(case).is_empty()).collect();
    cases.sort();
    cases.dedup();
    if cases.is_empty() {
        return ctx.trend(&c, Verdict::NotJudged, 0, format!("no paper {test} case run"));
    }
    let mut verdicts = Vec::new();
    let mut parts = Vec::new();
    let mut seeds = usize::MAX;
    for case in &cases {
        let runs = ctx.runs(case);
        seeds = seeds.min(runs.len());
        let with = runs.iter().filter(|r| macro_crack(r, compression)).count();
        verdicts.push(if 2 * with > runs.len() { Verdict::Holds } else { Verdict::Fails });
        let bands = runs
            .iter()
            .map(|r| match r.crack_band {
                Some(b) => format!("{}, {:.1}x even", b.place(), b.localization()),
                None => "fewer than 10 post-peak breaks".into(),
            })
            .collect::<Vec<_>>()
            .join("; ");
        parts.push(format!("{case} {with} of {} ({bands})", runs.len()));
    }
    let held = verdicts.iter().filter(|v| **v == Verdict::Holds).count();
    ctx.trend(
        &c,
        all_of(verdicts),
        seeds,
        format!("{held} of {} cases with the macro-crack in most seeds: {}", cases.len(), parts.join(", ")),
    )
}
