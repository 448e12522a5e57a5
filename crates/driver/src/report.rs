//! `report.html`: one self-contained page (inline SVG, no network) with, for each loading case,
//! both engines' curves overlaid, the coordination number and broken bonds against strain, the
//! pictures of the paper's Figs. 3-10 side by side for each engine (deformed specimen with its
//! broken bonds, porosity map, displacement fluctuations, contact force network) at the start,
//! the peak and after it, the metrics table and the wall times; and a table of parity cases.

use crate::error::DemparError;
use crate::loadtest::read_curve;
use crate::svg::{esc, line_plot, COLORS};
use crate::validate::Verdict;
use std::fmt::Write as _;
use std::path::Path;

struct Snap {
    id: Vec<usize>,
    x: Vec<f64>,
    y: Vec<f64>,
    r: Vec<f64>,
    dx: Vec<f64>,
    dy: Vec<f64>,
    contacts: Vec<(usize, usize, f64, bool)>,
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn read_snap(dir: &Path) -> Option<Snap> {
    let b = csv_rows(&dir.join("bodies.csv"));
    if b.is_empty() {
        return None;
    }
    let f = |row: &Vec<String>, k: usize| row.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    let mut s = Snap { id: vec![], x: vec![], y: vec![], r: vec![], dx: vec![], dy: vec![], contacts: vec![] };
    for row in &b {
        s.id.push(f(row, 0) as usize);
        s.x.push(f(row, 1));
        s.y.push(f(row, 2));
        s.r.push(f(row, 4));
        s.dx.push(f(row, 5));
        s.dy.push(f(row, 6));
    }
    for row in csv_rows(&dir.join("contacts.csv")) {
        s.contacts.push((
            f(&row, 0) as usize,
            f(&row, 1) as usize,
            f(&row, 5),
            row.get(6).map(|v| v == "1").unwrap_or(false),
        ));
    }
    Some(s)
}

/// A colour from blue (0) through white to red (1).
fn ramp(v: f64) -> String {
    let v = v.clamp(0.0, 1.0);
    let (r, g, b) = if v < 0.5 {
        let t = v / 0.5;
        (40.0 + 215.0 * t, 90.0 + 165.0 * t, 200.0 + 55.0 * t)
    } else {
        let t = (v - 0.5) / 0.5;
        (255.0, 255.0 - 190.0 * t, 255.0 - 215.0 * t)
    };
    format!("rgb({:.0},{:.0},{:.0})", r, g, b)
}

/// What a specimen picture shows.
#[derive(Clone, Copy)]
enum Picture {
    Cracks,
    Porosity,
    Fluctuation,
    Forces,
}

fn specimen_svg(s: &Snap, what: Picture, breaks: &[(f64, f64)], title: &str) -> String {
    let n = s.x.len();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        x0 = x0.min(s.x[i] - s.r[i]);
        x1 = x1.max(s.x[i] + s.r[i]);
        y0 = y0.min(s.y[i] - s.r[i]);
        y1 = y1.max(s.y[i] + s.r[i]);
    }
    let size = 200.0;
    let scale = size / (x1 - x0).max(y1 - y0).max(1e-12);
    let (w, h) = ((x1 - x0) * scale, (y1 - y0) * scale);
    let px = |x: f64| (x - x0) * scale;
    let py = |y: f64| h - (y - y0) * scale;
    let mut out = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" class="map"><title>{}</title><text x="0" y="11" font-size="11">{}</text><g transform="translate(0,16)">"#,
        w.max(120.0),
        h + 18.0,
        esc(title),
        esc(title)
    );
    match what {
        Picture::Porosity => {
            let cells = 10;
            let (cw, ch) = ((x1 - x0) / cells as f64, (y1 - y0) / cells as f64);
            let mut solid = vec![0.0; cells * cells];
            for i in 0..n {
                let cx = (((s.x[i] - x0) / cw).floor() as usize).min(cells - 1);
                let cy = (((s.y[i] - y0) / ch).floor() as usize).min(cells - 1);
                solid[cy * cells + cx] += std::f64::consts::PI * s.r[i] * s.r[i];
            }
            for cy in 0..cells {
                for cx in 0..cells {
                    let porosity = (1.0 - solid[cy * cells + cx] / (cw * ch)).clamp(0.0, 1.0);
                    let _ = write!(
                        out,
                        r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{}"><title>porosity {porosity:.2}</title></rect>"#,
                        px(x0 + cx as f64 * cw),
                        py(y0 + (cy + 1) as f64 * ch),
                        cw * scale,
                        ch * scale,
                        ramp(porosity * 2.0)
                    );
                }
            }
        }
        Picture::Forces => {
            let index: std::collections::HashMap<usize, usize> =
                s.id.iter().enumerate().map(|(k, &i)| (i, k)).collect();
            let fmax = s.contacts.iter().map(|c| c.2.abs()).fold(0.0, f64::max).max(1e-30);
            for &(a, b, f, _) in &s.contacts {
                if let (Some(&i), Some(&j)) = (index.get(&a), index.get(&b)) {
                    let color = if f >= 0.0 { "#1f3f9f" } else { "#c92a2a" };
                    let _ = write!(
                        out,
                        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{color}" stroke-width="{:.2}"/>"#,
                        px(s.x[i]),
                        py(s.y[i]),
                        px(s.x[j]),
                        py(s.y[j]),
                        0.2 + 3.0 * f.abs() / fmax
                    );
                }
            }
        }
        Picture::Cracks | Picture::Fluctuation => {
            let (mx, my) = (s.dx.iter().sum::<f64>() / n as f64, s.dy.iter().sum::<f64>() / n as f64);
            let fl: Vec<f64> = (0..n).map(|i| ((s.dx[i] - mx).powi(2) + (s.dy[i] - my).powi(2)).sqrt()).collect();
            let fmax = fl.iter().copied().fold(0.0, f64::max).max(1e-30);
            for i in 0..n {
                let fill = match what {
                    Picture::Fluctuation => ramp(0.5 + 0.5 * fl[i] / fmax),
                    _ => "#d8d8d8".to_string(),
                };
                let _ = write!(
                    out,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="{:.2}" fill="{fill}" stroke="#777" stroke-width="0.2"/>"##,
                    px(s.x[i]),
                    py(s.y[i]),
                    s.r[i] * scale
                );
            }
            if let Picture::Cracks = what {
                for &(x, y) in breaks {
                    let _ = write!(out, r##"<circle cx="{:.1}" cy="{:.1}" r="1.6" fill="#e03131"/>"##, px(x), py(y));
                }
            }
        }
    }
    out.push_str("</g></svg>");
    out
}

fn events_until(dir: &Path, step: f64) -> Vec<(f64, f64)> {
    csv_rows(&dir.join("events.csv"))
        .iter()
        .filter_map(|r| {
            let s: f64 = r.first()?.parse().ok()?;
            let xy = (r.get(3)?.parse().ok()?, r.get(4)?.parse().ok()?);
            (s <= step).then_some(xy)
        })
        .collect()
}

fn loading_section(out: &Path, case: &crate::validate::CaseReport, yade_dir: &Path) -> String {
    let dir = out.join(&case.name);
    let engines = [("dempar", dir.join("rust")), ("YADE", yade_dir.to_path_buf())];
    let curves: Vec<_> =
        engines.iter().map(|(n, d)| (*n, read_curve(&d.join("curve.csv")).unwrap_or_default())).collect();
    let series = |col: usize| -> Vec<(&str, &str, Vec<(f64, f64)>)> {
        curves
            .iter()
            .enumerate()
            .map(|(k, (n, c))| (*n, COLORS[k], c.iter().map(|r| (r[2], r[col])).collect()))
            .collect()
    };
    let mut s = format!("<h2 id=\"{0}\">{0}</h2>", esc(&case.name));
    let _ = write!(
        s,
        "<p>{}</p><div class=\"row\">",
        if case.pass { "<b class=ok>pass</b>" } else { "<b class=fail>FAIL</b>" }
    );
    s.push_str(&line_plot("Stress against strain", "strain", "stress (Pa)", &series(3)));
    s.push_str(&line_plot("Coordination number", "strain", "coordination number", &series(5)));
    s.push_str(&line_plot("Broken bonds", "strain", "bonds broken", &series(7)));
    s.push_str("</div>");
    let pictures = [
        (Picture::Cracks, "Deformed specimen and broken bonds"),
        (Picture::Porosity, "Porosity"),
        (Picture::Fluctuation, "Displacement fluctuation"),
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
                        c.iter().max_by(|a, b| a[3].total_cmp(&b[3])).map(|r| r[0]).unwrap_or(0.0)
                    }
                    _ => f64::INFINITY,
                };
                s.push_str(&specimen_svg(&sn, what, &events_until(d, step), &format!("{name}, {snap}")));
            }
        }
        s.push_str("</div>");
    }
    if let Some(m) = &case.metrics {
        s.push_str("<table><tr><th>metric</th><th>value</th><th>tolerance</th><th></th></tr>");
        if let Some(obj) = m.as_object() {
            for (k, v) in obj {
                let pass = v["pass"].as_bool().unwrap_or(false);
                let _ = write!(
                    s,
                    "<tr><td>{k}</td><td>{:.4e}</td><td>{:e}</td><td class={}>{}</td></tr>",
                    v["value"].as_f64().unwrap_or(f64::NAN),
                    v["tolerance"].as_f64().unwrap_or(f64::NAN),
                    if pass { "ok" } else { "fail" },
                    if pass { "pass" } else { "FAIL" }
                );
            }
        }
        s.push_str("</table>");
    }
    if let Some(w) = &case.wall_s {
        let steps = curves[0].1.last().map(|r| r[0]).unwrap_or(0.0);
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
        let details = match (&c.metrics, c.kind) {
            (Some(m), "parity") => format!(
                "max_rel_force_diff {:e}, max_rel_position_diff {:e}, first divergent step {}",
                m["max_rel_force_diff"].as_f64().unwrap_or(f64::NAN),
                m["max_rel_position_diff"].as_f64().unwrap_or(f64::NAN),
                m["first_divergent_step"].as_u64().map(|s| s.to_string()).unwrap_or_else(|| "none".into())
            ),
            (Some(m), _) => {
                format!("peak stress rel. error {:e}", m["peak_stress_rel_err"]["value"].as_f64().unwrap_or(f64::NAN))
            }
            (None, _) => esc(c.error.as_deref().unwrap_or("")),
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
    for c in v.cases.iter().filter(|c| c.kind == "loading" && c.metrics.is_some()) {
        body.push_str(&loading_section(out, c, &yade_dir(&c.name)));
    }
    if let Some(sw) = &v.sweep {
        body.push_str(&crate::sweep::report_section(&sw.dir));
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
