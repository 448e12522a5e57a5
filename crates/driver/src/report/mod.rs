//! `report.html`: one self-contained page (inline SVG, no network) with, for each loading case,
//! both engines' curves overlaid, the coordination number and broken bonds against strain, the
//! pictures of the paper's Figs. 3-10 side by side for each engine (deformed specimen with its
//! broken bonds, porosity map, displacement fluctuations, contact force network) at the start,
//! the peak and after it, the metrics table and the wall times; a table of parity cases; and
//! the sweep's speed against error.

pub mod console;
mod loading;
mod maps;
pub mod paper;
pub mod plots;
pub mod sweep;

use crate::case::tolerances::LoadingMetric;
use crate::compare::verdict::{CaseMetrics, KindName, Verdict};
use crate::error::DemparError;
use plots::esc;
use std::fmt::Write as _;
use std::path::Path;

/// Writes `out/report.html` for a verdict. `yade_dir(case)` says where YADE's results are.
pub fn write(
    out: &Path,
    v: &Verdict,
    yade_dir: &dyn Fn(&str) -> std::path::PathBuf,
) -> Result<std::path::PathBuf, DemparError> {
    let mut body = String::new();
    let _ = write!(
        body,
        "<h1>dempar validation report</h1><p>YADE {} ({}). Verdict: {}.</p>",
        esc(&v.yade.version),
        v.yade.mode,
        if v.pass { "<b class=ok>all cases pass</b>" } else { "<b class=fail>some cases fail</b>" }
    );
    body.push_str(
        "<table><tr><th>case</th><th>kind</th><th>pass</th><th>details</th><th>wall dempar / YADE (s)</th></tr>",
    );
    for c in &v.cases {
        let details = match &c.metrics {
            Some(CaseMetrics::Parity(p)) => format!(
                "max_rel_force_diff {:e}, max_rel_position_diff {:e}, first divergent step {}",
                p.metrics.max_rel_force_diff,
                p.metrics.max_rel_position_diff,
                p.metrics.first_divergent_step.map(|s| s.to_string()).unwrap_or_else(|| "none".into())
            ),
            Some(CaseMetrics::Loading(m)) => {
                format!("peak stress rel. error {:e}", m[LoadingMetric::PeakStressRelErr.name()].value)
            }
            None => esc(c.error.as_deref().unwrap_or("")),
        };
        let wall = c.wall_s.as_ref().map(|w| format!("{:.2} / {:.2}", w.rust, w.yade)).unwrap_or_default();
        let _ = write!(
            body,
            "<tr><td><a href=\"#{0}\">{0}</a></td><td>{1}</td><td class={2}>{3}</td><td>{details}</td><td>{wall}</td></tr>",
            esc(&c.name),
            c.kind,
            if c.pass { "ok" } else { "fail" },
            if c.pass { "pass" } else { "FAIL" }
        );
    }
    body.push_str("</table>");
    for c in v.cases.iter().filter(|c| c.kind == KindName::Loading && c.metrics.is_some()) {
        body.push_str(&loading::loading_section(out, c, &yade_dir(&c.name)));
    }
    if let Some(sw) = &v.sweep {
        body.push_str(&sweep::report_section(&sw.dir));
    }
    let html = format!(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>dempar report</title><style>\
         body{{font-family:sans-serif;margin:16px;}} .row{{display:flex;flex-wrap:wrap;gap:8px;align-items:flex-start}}\
         table{{border-collapse:collapse;margin:8px 0}} td,th{{border:1px solid #ccc;padding:2px 6px;font-size:12px}}\
         .ok{{color:#2b8a3e}} .fail{{color:#c92a2a}} svg{{background:#fafafa}}</style></head><body>{body}</body></html>"
    );
    let p = out.join("report.html");
    crate::fsutil::write_atomic(&p, html.as_bytes())?;
    Ok(p)
}
