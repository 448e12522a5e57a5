//! Inline-SVG plotting shared by `report.html` and `dempar sweep`: escaping, a framed plot area
//! with ticks, labels and a title, line plots and scatter plots with a marked Pareto front.

use std::fmt::Write as _;

pub const W: f64 = 420.0;
pub const H: f64 = 300.0;
pub const COLORS: [&str; 2] = ["#1f5fbf", "#d9480f"];

pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The data box (x0..x1, y0..y1) of the finite points, or None when there are none.
pub fn bounds<'a>(pts: impl Iterator<Item = &'a (f64, f64)>) -> Option<(f64, f64, f64, f64)> {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    x0.is_finite().then_some((x0, x1, y0, y1))
}

/// Three significant digits, without an exponent for 0.001 to 99900.
fn sig3(v: f64) -> String {
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// A W x H plot: the data box mapped onto the area inside the margins.
pub struct Frame {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
    /// A logarithmic x axis (x0 > 0).
    pub log_x: bool,
    l: f64,
    r: f64,
    t: f64,
    b: f64,
}

impl Frame {
    /// A frame over the box; an empty extent is widened by one unit.
    pub fn new(x0: f64, mut x1: f64, y0: f64, mut y1: f64) -> Self {
        if x1 == x0 {
            x1 = x0 + 1.0;
        }
        if y1 == y0 {
            y1 = y0 + 1.0;
        }
        Frame { x0, x1, y0, y1, log_x: false, l: 62.0, r: 12.0, t: 24.0, b: 40.0 }
    }

    /// A frame with a logarithmic x axis from x0 > 0 to x1.
    pub fn new_log_x(x0: f64, x1: f64, y0: f64, y1: f64) -> Self {
        let x1 = if x1 > x0 { x1 } else { x0 * 10.0 };
        Frame { log_x: true, ..Frame::new(x0, x1, y0, y1) }
    }

    pub fn sx(&self, x: f64) -> f64 {
        let u = if self.log_x {
            (x / self.x0).ln() / (self.x1 / self.x0).ln()
        } else {
            (x - self.x0) / (self.x1 - self.x0)
        };
        self.l + u * (W - self.l - self.r)
    }

    /// The k-th of five x ticks, evenly spaced on the axis's scale.
    fn x_tick(&self, k: usize) -> f64 {
        if self.log_x {
            self.x0 * (self.x1 / self.x0).powf(k as f64 / 4.0)
        } else {
            self.x0 + (self.x1 - self.x0) * k as f64 / 4.0
        }
    }

    pub fn sy(&self, y: f64) -> f64 {
        H - self.b - (y - self.y0) / (self.y1 - self.y0) * (H - self.t - self.b)
    }

    /// Where the n-th legend line goes (top right of the plot area).
    pub fn legend_at(&self, k: usize) -> (f64, f64) {
        (W - self.r - 110.0, self.t + 14.0 + 14.0 * k as f64)
    }

    /// The opening `<svg>` with its title, frame, five ticks per axis, axis labels and heading.
    /// The caller adds the data and `</svg>`.
    pub fn open(&self, title: &str, xlabel: &str, ylabel: &str) -> String {
        let (l, r, t, b) = (self.l, self.r, self.t, self.b);
        let mut s = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" class="plot"><title>{}</title>"#,
            esc(title)
        );
        let _ = write!(
            s,
            r##"<rect x="{l}" y="{t}" width="{}" height="{}" fill="#fff" stroke="#888"/>"##,
            W - l - r,
            H - t - b
        );
        for k in 0..=4 {
            let (xv, yv) = (self.x_tick(k), self.y0 + (self.y1 - self.y0) * k as f64 / 4.0);
            let xl = if self.log_x { sig3(xv) } else { format!("{xv:.3e}") };
            let _ = write!(
                s,
                r##"<text x="{:.1}" y="{:.1}" font-size="10" text-anchor="middle">{xl}</text>"##,
                self.sx(xv),
                H - b + 14.0
            );
            let _ = write!(
                s,
                r##"<text x="{:.1}" y="{:.1}" font-size="10" text-anchor="end">{yv:.3e}</text>"##,
                l - 4.0,
                self.sy(yv) + 3.0
            );
        }
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{}" font-size="11" text-anchor="middle">{}</text>"#,
            (l + W - r) / 2.0,
            H - 6.0,
            esc(xlabel)
        );
        let _ = write!(
            s,
            r#"<text x="12" y="{:.1}" font-size="11" transform="rotate(-90 12 {:.1})" text-anchor="middle">{}</text>"#,
            (t + H - b) / 2.0,
            (t + H - b) / 2.0,
            esc(ylabel)
        );
        let _ = write!(s, r#"<text x="{l}" y="16" font-size="12" font-weight="bold">{}</text>"#, esc(title));
        s
    }
}

/// A line plot of several (name, colour, points) series with axes and a legend.
pub fn line_plot(title: &str, xlabel: &str, ylabel: &str, series: &[(&str, &str, Vec<(f64, f64)>)]) -> String {
    let Some((x0, x1, y0, y1)) = bounds(series.iter().flat_map(|s| s.2.iter())) else {
        return format!("<p>{}: no data</p>", esc(title));
    };
    let f = Frame::new(x0, x1, y0.min(0.0), y1);
    let mut s = f.open(title, xlabel, ylabel);
    for (k, (name, color, data)) in series.iter().enumerate() {
        let mut path = String::new();
        for (i, &(x, y)) in data.iter().enumerate() {
            let _ = write!(path, "{}{:.1},{:.1}", if i == 0 { "M" } else { " L" }, f.sx(x), f.sy(y));
        }
        let dash = if k == 1 { r#" stroke-dasharray="5,3""# } else { "" };
        let _ = write!(s, r#"<path d="{path}" fill="none" stroke="{color}" stroke-width="1.5"{dash}/>"#);
        let (lx, ly) = f.legend_at(k);
        let _ = write!(s, r#"<text x="{lx}" y="{ly}" font-size="11" fill="{color}">{}</text>"#, esc(name));
    }
    s.push_str("</svg>");
    s
}

/// One labelled point of a scatter plot.
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// Indices of the points not dominated by another (smaller or equal x and y, one of them
/// strictly smaller): the Pareto front when both are to be minimised. Non-finite points are
/// never on it.
pub fn pareto_front(pts: &[(f64, f64)]) -> Vec<usize> {
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    (0..pts.len())
        .filter(|&i| {
            ok(&pts[i])
                && !pts
                    .iter()
                    .any(|q| ok(q) && q.0 <= pts[i].0 && q.1 <= pts[i].1 && (q.0 < pts[i].0 || q.1 < pts[i].1))
        })
        .collect()
}

/// A scatter plot of several (name, colour, points) series, each point labelled, on a logarithmic
/// x axis (x > 0, e.g. wall times) and a y axis from 0, with the Pareto front over all series
/// (both axes minimised) ringed and joined by a dashed staircase.
pub fn scatter_plot(title: &str, xlabel: &str, ylabel: &str, series: &[(&str, &str, Vec<Point>)]) -> String {
    let all: Vec<(f64, f64)> = series.iter().flat_map(|s| s.2.iter().map(|p| (p.x, p.y))).collect();
    let shown: Vec<(f64, f64)> = all.iter().copied().filter(|p| p.0 > 0.0).collect();
    let Some((x0, x1, _, y1)) = bounds(shown.iter()) else {
        return format!("<p>{}: no data</p>", esc(title));
    };
    // Room for the labels right of the last points and for the legend above them.
    let f = Frame::new_log_x(x0 / 1.25, x1 * 1.25, 0.0, if y1 > 0.0 { y1 * 1.3 } else { 1.0 });
    let mut s = f.open(title, xlabel, ylabel);
    let mut front: Vec<(f64, f64)> = pareto_front(&shown).into_iter().map(|i| shown[i]).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    if !front.is_empty() {
        let mut path = format!("M{:.1},{:.1}", f.sx(front[0].0), f.sy(front[0].1));
        for w in front.windows(2) {
            let _ = write!(path, " H{:.1} V{:.1}", f.sx(w[1].0), f.sy(w[1].1));
        }
        let _ =
            write!(s, r##"<path d="{path}" fill="none" stroke="#2b8a3e" stroke-width="1.2" stroke-dasharray="4,3"/>"##);
        for &(x, y) in &front {
            let _ = write!(
                s,
                r##"<circle cx="{:.1}" cy="{:.1}" r="7" fill="none" stroke="#2b8a3e" stroke-width="1.5"/>"##,
                f.sx(x),
                f.sy(y)
            );
        }
    }
    for (k, (name, color, pts)) in series.iter().enumerate() {
        for p in pts.iter().filter(|p| p.x.is_finite() && p.x > 0.0 && p.y.is_finite()) {
            let (cx, cy) = (f.sx(p.x), f.sy(p.y));
            if k == 0 {
                let _ = write!(s, r#"<circle cx="{cx:.1}" cy="{cy:.1}" r="3.5" fill="{color}"/>"#);
            } else {
                let _ =
                    write!(s, r#"<rect x="{:.1}" y="{:.1}" width="7" height="7" fill="{color}"/>"#, cx - 3.5, cy - 3.5);
            }
            let _ = write!(
                s,
                r#"<text x="{:.1}" y="{:.1}" font-size="9" fill="{color}">{}</text>"#,
                cx + 5.0,
                cy - 4.0,
                esc(&p.label)
            );
        }
        let (lx, ly) = f.legend_at(k);
        let _ = write!(s, r#"<text x="{lx}" y="{ly}" font-size="11" fill="{color}">{}</text>"#, esc(name));
    }
    let (lx, ly) = f.legend_at(series.len());
    let _ = write!(s, r##"<text x="{lx}" y="{ly}" font-size="11" fill="#2b8a3e">Pareto front</text>"##);
    s.push_str("</svg>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_keeps_only_undominated_points() {
        let pts = [(1.0, 5.0), (2.0, 2.0), (3.0, 3.0), (4.0, 0.0), (2.0, 2.0), (f64::NAN, 0.0)];
        assert_eq!(pareto_front(&pts), vec![0, 1, 3, 4]);
    }

    #[test]
    fn escaping_and_empty_plots() {
        assert_eq!(esc("a<b & c>d"), "a&lt;b &amp; c&gt;d");
        assert!(line_plot("t", "x", "y", &[("a", COLORS[0], vec![])]).contains("no data"));
        let p = scatter_plot("t", "x", "y", &[("a", COLORS[0], vec![Point { x: 1.0, y: 0.0, label: "0.1".into() }])]);
        assert!(p.starts_with("<svg") && p.ends_with("</svg>") && p.contains("Pareto front"));
    }
}
