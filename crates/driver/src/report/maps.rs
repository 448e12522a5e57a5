//! The specimen pictures of the paper's Figs. 7-10, from a loading run's snapshots: the deformed
//! specimen with its broken bonds, the porosity map, the displacement fluctuations and the
//! contact normal-force network.

use super::plots::esc;
use std::fmt::Write as _;
use std::path::Path;

pub(super) struct Snap {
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

pub(super) fn read_snap(dir: &Path) -> Option<Snap> {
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
pub(super) enum Picture {
    Cracks,
    Porosity,
    Fluctuation,
    Forces,
}

pub(super) fn specimen_svg(s: &Snap, what: Picture, breaks: &[(f64, f64)], title: &str) -> String {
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

pub(super) fn events_until(dir: &Path, step: f64) -> Vec<(f64, f64)> {
    csv_rows(&dir.join("events.csv"))
        .iter()
        .filter_map(|r| {
            let s: f64 = r.first()?.parse().ok()?;
            let xy = (r.get(3)?.parse().ok()?, r.get(4)?.parse().ok()?);
            (s <= step).then_some(xy)
        })
        .collect()
}
