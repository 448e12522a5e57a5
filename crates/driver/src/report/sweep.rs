//! The sweep in the report: the Pareto plots of wall time against each error, and the table.

use super::plots;
use crate::results::sweep::{fmt_value, Point, Sweep};
use crate::results::Engine;
use std::fmt::Write as _;
use std::path::Path;

/// The two Pareto plots side by side, one `<svg>`.
pub fn pareto_svg(sw: &Sweep) -> String {
    let series = |err: fn(&Point) -> Option<f64>| -> Vec<(&'static str, &'static str, Vec<plots::Point>)> {
        [(Engine::Rust, "dempar"), (Engine::Yade, "YADE")]
            .iter()
            .enumerate()
            .filter(|(_, (e, _))| sw.engines.contains(e))
            .map(|(k, (e, name))| {
                let pts = sw
                    .points
                    .iter()
                    .filter(|p| p.engine == *e)
                    .filter_map(|p| Some(plots::Point { x: p.wall_s?, y: err(p)?, label: fmt_value(p.value) }))
                    .collect();
                (*name, plots::COLORS[k], pts)
            })
            .collect()
    };
    let title = |what: &str| format!("{what} against wall time, {} sweep", sw.param);
    let a = plots::scatter_plot(
        &title("Peak-stress error"),
        "wall time (s, log scale)",
        "peak-stress rel. error",
        &series(|p| p.peak_stress_rel_err),
    );
    let b = plots::scatter_plot(
        &title("Curve distance"),
        "wall time (s, log scale)",
        "curve distance",
        &series(|p| p.curve_distance),
    );
    let note = format!(
        "{}: {} = {}; reference YADE {} at dt_factor {} (peak {:.4e} Pa). Labels: {}.",
        sw.case,
        sw.param,
        sw.values.iter().map(|v| fmt_value(*v)).collect::<Vec<_>>().join(", "),
        sw.reference.yade_version,
        sw.reference.dt_factor,
        sw.reference.peak_stress,
        sw.param
    );
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" class=\"pareto\"><title>{}</title>\
         <g>{a}</g><g transform=\"translate({},0)\">{b}</g>\
         <text x=\"4\" y=\"{}\" font-size=\"11\">{}</text></svg>\n",
        2.0 * plots::W + 10.0,
        plots::H + 22.0,
        plots::esc(&format!("Speed against error: {}", sw.case)),
        plots::W + 10.0,
        plots::H + 15.0,
        plots::esc(&note)
    )
}

/// The "Speed against error" section of report.html: the Pareto plot and the table.
pub fn report_section(dir: &Path) -> String {
    let mut s = String::from("<h2 id=\"speed-against-error\">Speed against error</h2>");
    let sw = match crate::results::sweep::read(dir) {
        Ok(sw) => sw,
        Err(e) => return s + &format!("<p class=fail>{}</p>", plots::esc(&e.to_string())),
    };
    let _ = write!(
        s,
        "<p>{} ({}) run at {} = {} in {}; each run against YADE {} at dt_factor {}: {}. {} \
         Errors: compare's peak_stress_rel_err and curve distance (RMS stress difference over the common strain \
         range, over the reference peak). Ringed: the Pareto front. {}</p>",
        plots::esc(&sw.case),
        plots::esc(&sw.source),
        sw.param,
        sw.values.iter().map(|v| fmt_value(*v)).collect::<Vec<_>>().join(", "),
        sw.engines.iter().map(|e| e.name()).collect::<Vec<_>>().join(" and "),
        plots::esc(&sw.reference.yade_version),
        sw.reference.dt_factor,
        plots::esc(&sw.reference.why),
        plots::esc(&sw.wall_time),
        match sw.rust_at_reference_identical {
            Some(true) => "<b class=ok>Our engine at the reference setting reproduces the reference curve exactly.</b>",
            Some(false) =>
                "<b class=fail>Our engine at the reference setting does NOT reproduce the reference curve.</b>",
            None => "",
        }
    );
    match std::fs::read_to_string(dir.join("pareto.svg")) {
        Ok(t) => {
            let t = t.trim_start();
            let body = if t.starts_with("<?xml") { t.split_once("?>").map(|x| x.1).unwrap_or(t) } else { t };
            s.push_str("<div class=\"row\">");
            s.push_str(body.trim());
            s.push_str("</div>");
        }
        Err(e) => {
            let _ = write!(s, "<p class=fail>{}: {e}</p>", plots::esc(&dir.join("pareto.svg").display().to_string()));
        }
    }
    s.push_str(
        "<table><tr><th>engine</th><th>value</th><th>status</th><th>steps</th><th>wall (s)</th><th>peak stress (Pa)</th>\
         <th>peak-stress error</th><th>curve distance</th><th>identical to reference</th><th>Pareto front</th></tr>",
    );
    for p in &sw.points {
        let front = match (p.pareto_peak, p.pareto_curve) {
            (true, true) => "both",
            (true, false) => "peak error",
            (false, true) => "curve distance",
            _ => "",
        };
        let identical = match p.curve_identical {
            Some(true) => "yes",
            Some(false) => "no",
            None => "-",
        };
        s.push_str("<tr>");
        for cell in p.cells().iter().map(String::as_str).chain([identical, front]) {
            let _ = write!(s, "<td>{}</td>", plots::esc(cell));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    s
}
