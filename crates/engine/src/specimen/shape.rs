//! Specimen shapes. x is the width, y the height (the loading axis), z the depth. A 2D specimen
//! is one layer: every centre at z = 0, the layer as deep as one grain.
//!
//! The dog-bone is van Vliet & van Mier's: width D at the ends, 0.6 D at mid-height, height
//! 1.5 D, the neck cut by two circular arcs of radius 0.725 D (for D = 10 cm: 15 cm high, 10 cm
//! wide, 6 cm at the neck, arcs of 72.5 mm spanning the middle 10 cm, straight 2.5 cm ends; area
//! 122.5 cm^2, which is also the ratio 1.23 of the paper's tension to compression sphere counts).

use super::rng::Rng;
use super::Point;

#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A rectangle (2D) or box (3D) of width x height (x depth).
    Prism { width: f64, height: f64, depth: f64 },
    /// The dog-bone: `width` at the ends, `neck` at mid-height, neck arcs of `arc_radius`.
    DogBone { width: f64, height: f64, neck: f64, arc_radius: f64, depth: f64 },
}

impl Shape {
    pub fn prism_2d(width: f64, height: f64) -> Self {
        Shape::Prism { width, height, depth: 0.0 }
    }

    /// van Vliet & van Mier's dog-bone of end width `d`.
    pub fn dog_bone(d: f64, depth: f64) -> Self {
        Shape::DogBone { width: d, height: 1.5 * d, neck: 0.6 * d, arc_radius: 0.725 * d, depth }
    }

    pub fn width(&self) -> f64 {
        match *self {
            Shape::Prism { width, .. } | Shape::DogBone { width, .. } => width,
        }
    }

    pub fn height(&self) -> f64 {
        match *self {
            Shape::Prism { height, .. } | Shape::DogBone { height, .. } => height,
        }
    }

    pub fn depth(&self) -> f64 {
        match *self {
            Shape::Prism { depth, .. } | Shape::DogBone { depth, .. } => depth,
        }
    }

    /// Depth 0 means one layer of centres at z = 0.
    pub fn is_2d(&self) -> bool {
        self.depth() == 0.0
    }

    /// (arc centre's distance from the centreline, arc half-span in y, arc radius) of the
    /// dog-bone's neck; `None` for a prism.
    fn arcs(&self) -> Option<(f64, f64, f64)> {
        match *self {
            Shape::DogBone { width, neck, arc_radius: r, .. } => {
                let cut = 0.5 * (width - neck);
                let half_span = (r * r - (r - cut) * (r - cut)).sqrt();
                Some((0.5 * neck + r, half_span, r))
            }
            Shape::Prism { .. } => None,
        }
    }

    /// Width of the section at height y.
    pub fn section_width(&self, y: f64) -> f64 {
        match self.arcs() {
            None => self.width(),
            Some((offset, half_span, r)) => {
                let dy = y - 0.5 * self.height();
                if dy.abs() >= half_span {
                    self.width()
                } else {
                    2.0 * (offset - (r * r - dy * dy).sqrt())
                }
            }
        }
    }

    /// The in-plane area (exact for the arcs).
    pub fn area(&self) -> f64 {
        let full = self.width() * self.height();
        match self.arcs() {
            None => full,
            Some((_, half_span, r)) => {
                // Removed per side: the circular segment of the arc's disc.
                let theta = 2.0 * (half_span / r).asin();
                full - r * r * (theta - theta.sin())
            }
        }
    }

    /// Area (2D) or volume (3D) that the sphere cross-sections or volumes are measured against.
    pub fn measure(&self) -> f64 {
        if self.is_2d() {
            self.area()
        } else {
            self.area() * self.depth()
        }
    }

    /// Moves a centre so that a sphere of radius r lies inside the shape.
    pub fn confine(&self, p: Point, r: f64) -> Point {
        let (w, h) = (self.width(), self.height());
        let mut q = Point::new(clamp(p.x, r, w - r), clamp(p.y, r, h - r), p.z);
        q.z = if self.is_2d() { 0.0 } else { clamp(p.z, r, self.depth() - r) };
        if let Some((offset, _, arc_r)) = self.arcs() {
            let cy = 0.5 * h;
            for side in [-1.0, 1.0] {
                let cx = 0.5 * w + side * offset;
                let (dx, dy) = (q.x - cx, q.y - cy);
                let d = (dx * dx + dy * dy).sqrt();
                let min = arc_r + r;
                if d < min {
                    if d > 0.0 {
                        q.x = cx + dx / d * min;
                        q.y = cy + dy / d * min;
                    } else {
                        q.x = cx - side * min;
                    }
                }
            }
            q.x = clamp(q.x, r, w - r);
            q.y = clamp(q.y, r, h - r);
        }
        q
    }

    pub fn contains(&self, p: Point, r: f64) -> bool {
        let q = self.confine(p, r);
        (q - p).amax() <= 1e-12 * self.width()
    }

    /// A uniform random centre for a sphere of radius r inside the shape.
    pub fn sample(&self, rng: &mut Rng, r: f64) -> Point {
        let (w, h, d) = (self.width(), self.height(), self.depth());
        for _ in 0..1000 {
            let p = Point::new(
                rng.range(r, (w - r).max(r)),
                rng.range(r, (h - r).max(r)),
                if self.is_2d() { 0.0 } else { rng.range(r, (d - r).max(r)) },
            );
            if self.contains(p, r) {
                return p;
            }
        }
        self.confine(Point::new(0.5 * w, 0.5 * h, 0.5 * d), r)
    }
}

fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    if lo > hi {
        0.5 * (lo + hi)
    } else {
        x.clamp(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dog_bone_of_the_paper() {
        let s = Shape::dog_bone(0.1, 0.0);
        assert!((s.section_width(0.075) - 0.06).abs() < 1e-12);
        assert_eq!(s.section_width(0.01), 0.1);
        assert!((s.area() - 0.012250).abs() < 2e-5, "{}", s.area());
        // the arcs span the middle 10 cm
        assert!((s.section_width(0.025 + 1e-9) - 0.1).abs() < 1e-5);
        assert!(s.contains(Point::new(0.05, 0.075, 0.0), 0.029));
        assert!(!s.contains(Point::new(0.05, 0.075, 0.0), 0.031));
        assert!(!s.contains(Point::new(0.005, 0.075, 0.0), 0.001));
    }

    #[test]
    fn confined_centres_keep_spheres_inside() {
        let s = Shape::Prism { width: 0.05, height: 0.05, depth: 0.05 };
        let q = s.confine(Point::new(-1.0, 0.02, 0.07), 0.003);
        assert_eq!(q, Point::new(0.003, 0.02, 0.047));
        let mut rng = Rng::new(1);
        let b = Shape::dog_bone(0.1, 0.0);
        for _ in 0..1000 {
            let p = b.sample(&mut rng, 0.002);
            assert!(b.contains(p, 0.002) && p.z == 0.0);
        }
    }
}
