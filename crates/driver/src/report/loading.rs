//! A loading case in the report: both engines' curves overlaid, the specimen pictures at the
//! start, the peak and after it for each engine side by side, the metrics and the wall times.

use super::maps::{events_until, fluctuation_svg, read_snap, specimen_svg, Picture};
use super::plots::{esc, line_plot, COLORS};
use crate::compare::verdict::{CaseMetrics, CaseReport};
use crate::results::loading::{read_curve, CurveRow};
use std::fmt::Write as _;
use std::path::Path;

pub(super) fn loading_section(out: &Path, case: &CaseReport, yade_dir: &Path) -> String {
    let dir = out.join(&case.name);
    let engines = [("dempar", dir.join("rust")), ("YADE", yade_dir.to_path_buf())];
    let curves: Vec<_> =
        engines.iter().map(|(n, d)| (*n, read_curve(&d.join("curve.csv")).unwrap_or_default())).collect();
    // Strain in per mille against one quantity of each record.
    let series = |y: fn(&CurveRow) -> f64| -> Vec<(&str, &str, Vec<(f64, f64)>)> {
        curves
            .iter()
            .enumerate()
            .map(|(k, (n, c))| (*n, COLORS[k], c.iter().map(|r| (r.strain * 1e3, y(r))).collect()))
            .collect()
    };
    let mut s = format!("<h2 id=\"{0}\">{0}</h2>", esc(&case.name));
    let _ = write!(
        s,
        "<p>{}</p><div class=\"row\">",
        if case.pass { "<b class=ok>pass</b>" } else { "<b class=fail>FAIL</b>" }
    );
    s.push_str(&line_plot("Stress against strain", "strain (‰)", "stress (MPa)", &series(|r| r.stress * 1e-6)));
    s.push_str(&line_plot("Coordination number", "strain (‰)", "coordination number", &series(|r| r.coordination)));
    s.push_str(&line_plot("Broken bonds", "strain (‰)", "bonds broken", &series(|r| r.bonds_broken as f64)));
    s.push_str("</div>");
    let pictures = [
        (Picture::Cracks, "Deformed specimen and broken bonds"),
        (Picture::Porosity, "Porosity"),
        (Picture::Forces, "Contact normal forces"),
    ];
    for (what, label) in pictures {
        let _ = write!(s, "<h3>{label}</h3><div class=\"row\">");
        for (name, d) in &engines {
            for snap in ["start", "peak", "post-peak"] {
                let Some(sn) = read_snap(&d.join("snapshots").join(snap)) else { continue };
                let step = match snap {
                    "start" => 1.0,
                    "peak" => {
                        let c = read_curve(&d.join("curve.csv")).unwrap_or_default();
                        c.iter().max_by(|a, b| a.stress.total_cmp(&b.stress)).map(|r| r.step as f64).unwrap_or(0.0)
                    }
                    _ => f64::INFINITY,
                };
                s.push_str(&specimen_svg(&sn, what, &events_until(d, step), &format!("{name}, {snap}")));
            }
        }
        s.push_str("</div>");
    }
    s.push_str(&fluctuations(&engines, "<h3>Displacement fluctuations (eq. 5)</h3>"));
    if let Some(CaseMetrics::Loading(m)) = &case.metrics {
        s.push_str("<table><tr><th>metric</th><th>value</th><th>tolerance</th><th></th></tr>");
        for (k, v) in m {
            let _ = write!(
                s,
                "<tr><td>{k}</td><td>{:.4e}</td><td>{:e}</td><td class={}>{}</td></tr>",
                v.value,
                v.tolerance,
                if v.pass { "ok" } else { "fail" },
                if v.pass { "pass" } else { "FAIL" }
            );
        }
        s.push_str("</table>");
    }
    if let Some(w) = &case.wall_s {
        let steps = curves[0].1.last().map(|r| r.step as f64).unwrap_or(0.0);
        let _ = write!(
            s,
            "<p>Wall time: dempar {:.2} s ({:.0} steps/s), YADE {:.2} s ({:.0} steps/s).</p>",
            w.rust,
            steps / w.rust.max(1e-9),
            w.yade,
            steps / w.yade.max(1e-9)
        );
    }
    s
}

/// Each engine's displacement fluctuations (the paper's eq. 5) from the start to the peak and
/// from the peak to the last record, under `heading`.
pub(super) fn fluctuations(engines: &[(&str, std::path::PathBuf)], heading: &str) -> String {
    let mut s = format!("{heading}<div class=\"row\">");
    for (name, d) in engines {
        let snap = |k: &str| read_snap(&d.join("snapshots").join(k));
        let (Some(a), Some(b), Some(c)) = (snap("start"), snap("peak"), snap("post-peak")) else { continue };
        s.push_str(&fluctuation_svg(&a, &b, &format!("{name}, start to peak")));
        s.push_str(&fluctuation_svg(&b, &c, &format!("{name}, peak to the last record")));
    }
    s.push_str("</div>");
    s
}
