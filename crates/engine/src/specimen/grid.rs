//! The packer's uniform cell grid, for finding the spheres near a sphere.

use super::shape::Shape;
use super::{norm, Point};

/// A uniform grid of cells; each sphere is listed in every cell its box touches.
pub(super) struct Grid {
    origin: Point,
    cell: f64,
    dims: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl Grid {
    pub(super) fn new(shape: &Shape, cell: f64) -> Self {
        let ext = [shape.width(), shape.height(), shape.depth()];
        let dims = [0, 1, 2].map(|a| ((ext[a] / cell).ceil() as usize).max(1));
        Grid { origin: Point::zeros(), cell, dims, cells: vec![Vec::new(); dims[0] * dims[1] * dims[2]] }
    }

    fn range(&self, p: Point, r: f64) -> [(usize, usize); 3] {
        [0, 1, 2].map(|a| {
            let lo = ((p[a] - r - self.origin[a]) / self.cell).floor().max(0.0) as usize;
            let hi = ((p[a] + r - self.origin[a]) / self.cell).floor().max(0.0) as usize;
            (lo.min(self.dims[a] - 1), hi.min(self.dims[a] - 1))
        })
    }

    pub(super) fn insert(&mut self, id: u32, p: Point, r: f64) {
        let [(x0, x1), (y0, y1), (z0, z1)] = self.range(p, r);
        for z in z0..=z1 {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    self.cells[(z * self.dims[1] + y) * self.dims[0] + x].push(id);
                }
            }
        }
    }

    pub(super) fn clear(&mut self) {
        for c in self.cells.iter_mut() {
            c.clear();
        }
    }

    /// Calls `f(j)` once for every sphere listed near the box of (p, r).
    pub(super) fn for_each_near(&self, p: Point, r: f64, stamp: &mut [u32], mark: u32, mut f: impl FnMut(u32)) {
        let [(x0, x1), (y0, y1), (z0, z1)] = self.range(p, r);
        for z in z0..=z1 {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    for &j in &self.cells[(z * self.dims[1] + y) * self.dims[0] + x] {
                        if stamp[j as usize] != mark {
                            stamp[j as usize] = mark;
                            f(j);
                        }
                    }
                }
            }
        }
    }
}

pub(super) fn overlap(a: Point, ra: f64, b: Point, rb: f64) -> f64 {
    let d = norm(&(b - a));
    ra + rb - d
}
