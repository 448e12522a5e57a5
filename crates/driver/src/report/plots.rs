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

/// Round tick values covering `lo..hi`: a step of 1, 2 or 5 times a power of ten giving about
/// four intervals, from the multiple of the step at or below `lo` to the one at or above `hi`.
pub fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (lo, hi) = if hi > lo { (lo, hi) } else { (lo, lo + 1.0) };
    let raw = (hi - lo) / 4.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|&s| s >= raw * 0.999).unwrap_or(10.0 * mag);
    let (first, last) = ((lo / step).floor() as i64, (hi / step).ceil() as i64);
    // Multiples of the step, each rounded to the step's decimals (no 0.30000000000000004).
    let decimals = (-step.log10().floor()).max(0.0) as i32;
    let round = |v: f64| {
        let p = 10f64.powi(decimals);
        (v * p).round() / p
    };
    (first..=last).map(|k| round(k as f64 * step)).collect()
}

/// A tick label: as few decimals as the step between ticks needs.
fn tick_label(v: f64, step: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e6).contains(&a) {
        return format!("{v:.1e}");
    }
    let decimals = (-step.abs().log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// A W x H plot: the data box mapped onto the area inside the margins.
pub struct Frame {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
    /// A logarithmic x axis (x0 > 0).
    pub log_x: bool,
    x_ticks: Vec<f64>,
    y_ticks: Vec<f64>,
    l: f64,
    r: f64,
    t: f64,
    b: f64,
}

impl Frame {
    /// A frame over the box, widened to round tick values on both axes.
    pub fn new(x0: f64, x1: f64, y0: f64, y1: f64) -> Self {
        let (x_ticks, y_ticks) = (nice_ticks(x0, x1), nice_ticks(y0, y1));
        let (x0, x1) = (x_ticks[0], *x_ticks.last().unwrap());
        let (y0, y1) = (y_ticks[0], *y_ticks.last().unwrap());
        Frame { x0, x1, y0, y1, log_x: false, x_ticks, y_ticks, l: 62.0, r: 12.0, t: 24.0, b: 40.0 }
    }

    /// A frame with a logarithmic x axis from x0 > 0 to x1, ticked at powers of ten and their
    /// doubles and fives when they fall in it (else at the ends).
    pub fn new_log_x(x0: f64, x1: f64, y0: f64, y1: f64) -> Self {
        let x1 = if x1 > x0 { x1 } else { x0 * 10.0 };
        let (lo, hi) = (x0 / 1.2, x1 * 1.2);
        let mut x_ticks: Vec<f64> = (lo.log10().floor() as i32..=hi.log10().ceil() as i32)
            .flat_map(|e| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(e)))
            .filter(|&v| v >= lo && v <= hi)
            .collect();
        if x_ticks.len() < 2 {
            x_ticks = vec![lo, hi];
        }
        Frame { log_x: true, x0: lo, x1: hi, x_ticks, ..Frame::new(x0, x1, y0, y1) }
    }

    pub fn sx(&self, x: f64) -> f64 {
        let u = if self.log_x {
            (x / self.x0).ln() / (self.x1 / self.x0).ln()
        } else {
            (x - self.x0) / (self.x1 - self.x0)
        };
        self.l + u * (W - self.l - self.r)
    }

    pub fn sy(&self, y: f64) -> f64 {
        H - self.b - (y - self.y0) / (self.y1 - self.y0) * (H - self.t - self.b)
    }

    /// Where the n-th legend line goes (top right of the plot area).
    pub fn legend_at(&self, k: usize) -> (f64, f64) {
        (W - self.r - 110.0, self.t + 14.0 + 14.0 * k as f64)
    }

    /// The opening `<svg>` with its title, frame, round ticks on both axes, axis labels and
    /// heading. The caller adds the data and `</svg>`.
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
        let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
        let (xs, ys) = (step(&self.x_ticks), step(&self.y_ticks));
        for &xv in &self.x_ticks {
            let xl = if self.log_x { tick_label(xv, xv) } else { tick_label(xv, xs) };
            let _ = write!(
                s,
                r##"<line x1="{0:.1}" y1="{1:.1}" x2="{0:.1}" y2="{2:.1}" stroke="#888"/><text x="{0:.1}" y="{3:.1}" font-size="10" text-anchor="middle">{xl}</text>"##,
                self.sx(xv),
                H - b,
                H - b + 4.0,
                H - b + 14.0
            );
        }
        for &yv in &self.y_ticks {
            let _ = write!(
                s,
                r##"<line x1="{0:.1}" y1="{1:.1}" x2="{2:.1}" y2="{1:.1}" stroke="#888"/><text x="{3:.1}" y="{4:.1}" font-size="10" text-anchor="end">{5}</text>"##,
                l - 4.0,
                self.sy(yv),
                l,
                l - 6.0,
                self.sy(yv) + 3.0,
                tick_label(yv, ys)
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
    let styled: Vec<Line> = series
        .iter()
        .enumerate()
        .map(|(k, (name, color, points))| Line { name, color, dashed: k == 1, points })
        .collect();
    lines_plot(title, xlabel, ylabel, &styled)
}

/// One line of a plot: its legend, colour, dash and points.
pub struct Line<'a> {
    pub name: &'a str,
    pub color: &'a str,
    pub dashed: bool,
    pub points: &'a [(f64, f64)],
}

/// Colours for up to eight lines told apart.
pub const PALETTE: [&str; 8] = ["#1f5fbf", "#d9480f", "#2b8a3e", "#862e9c", "#e67700", "#0b7285", "#c2255c", "#495057"];

/// A line plot of several styled lines, with axes and a legend.
pub fn lines_plot(title: &str, xlabel: &str, ylabel: &str, lines: &[Line]) -> String {
    lines_in(title, xlabel, ylabel, lines, Frame::new)
}

/// `lines_plot` on a logarithmic x axis (every x > 0).
pub fn log_x_lines_plot(title: &str, xlabel: &str, ylabel: &str, lines: &[Line]) -> String {
    lines_in(title, xlabel, ylabel, lines, Frame::new_log_x)
}

fn lines_in(title: &str, xlabel: &str, ylabel: &str, lines: &[Line], frame: fn(f64, f64, f64, f64) -> Frame) -> String {
    let Some((x0, x1, y0, y1)) = bounds(lines.iter().flat_map(|l| l.points.iter())) else {
        return format!("<p>{}: no data</p>", esc(title));
    };
    let f = frame(x0, x1, y0.min(0.0), y1);
    let mut s = f.open(title, xlabel, ylabel);
    for (k, l) in lines.iter().enumerate() {
        let mut path = String::new();
        for (i, &(x, y)) in l.points.iter().enumerate() {
            let _ = write!(path, "{}{:.1},{:.1}", if i == 0 { "M" } else { " L" }, f.sx(x), f.sy(y));
        }
        let dash = if l.dashed { r#" stroke-dasharray="5,3""# } else { "" };
        let _ = write!(s, r#"<path d="{path}" fill="none" stroke="{}" stroke-width="1.5"{dash}/>"#, l.color);
        let (lx, ly) = f.legend_at(k);
        let _ = write!(s, r#"<text x="{lx}" y="{ly}" font-size="11" fill="{}">{}</text>"#, l.color, esc(l.name));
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
    let mut front: Vec<(f64, f64)> =
        crate::results::sweep::pareto_front(&shown).into_iter().map(|i| shown[i]).collect();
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
        assert_eq!(crate::results::sweep::pareto_front(&pts), vec![0, 1, 3, 4]);
    }

    #[test]
    fn escaping_and_empty_plots() {
        assert_eq!(esc("a<b & c>d"), "a&lt;b &amp; c&gt;d");
        assert!(line_plot("t", "x", "y", &[("a", COLORS[0], vec![])]).contains("no data"));
        let p = scatter_plot("t", "x", "y", &[("a", COLORS[0], vec![Point { x: 1.0, y: 0.0, label: "0.1".into() }])]);
        assert!(p.starts_with("<svg") && p.ends_with("</svg>") && p.contains("Pareto front"));
    }
}

#[cfg(test)]
mod tick_tests {
    use super::{nice_ticks, tick_label};

    #[test]
    fn ticks_are_round_and_cover_the_data() {
        // A stress curve's raw extremes, as they used to be printed: 5.134e-8 .. 1.152e7 Pa.
        assert_eq!(nice_ticks(0.0, 11.52), vec![0.0, 5.0, 10.0, 15.0]);
        assert_eq!(nice_ticks(0.0, 1.534), vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(nice_ticks(-0.13, 0.91), vec![-0.5, 0.0, 0.5, 1.0]);
        assert_eq!(nice_ticks(0.1, 0.7), vec![0.0, 0.2, 0.4, 0.6, 0.8]);
        let t = nice_ticks(3.0, 3.0);
        assert!(t[0] <= 3.0 && *t.last().unwrap() >= 4.0, "{t:?}");
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
        assert_eq!(tick_label(15.0, 5.0), "15");
        assert_eq!(tick_label(0.0, 5.0), "0");
    }
}
