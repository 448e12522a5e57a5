//! The loading section: which spheres form the boundary layers, how they move, and what the
//! stress is measured over.

use super::checker::Checker;
use super::schema::{LoadingEntry, LoadingTest};
use super::specimen::BuiltSpecimen;
use super::{ResolvedLoading, ResolvedSphere};
use dempar_engine::BlockedDofs;

/// Picks the boundary layers, blocks them in y and gives them their speeds.
pub(super) fn resolve_loading(
    l: &LoadingEntry,
    b: &BuiltSpecimen,
    spheres: &mut [ResolvedSphere],
    c: &mut Checker,
) -> Option<ResolvedLoading> {
    c.positive("loading.strain_rate", l.strain_rate);
    c.positive("loading.layer", l.layer);
    c.positive("loading.max_strain", l.max_strain);
    if !(l.post_peak_fraction.is_finite() && l.post_peak_fraction > 0.0 && l.post_peak_fraction < 1.0) {
        c.fail("loading.post_peak_fraction", l.post_peak_fraction, "a fraction of the peak in (0, 1)");
    }
    if l.record_interval == 0 {
        c.fail("loading.record_interval", 0, "at least 1");
    }
    let s = &b.specimen;
    let (height, section, depth) = match &b.shape {
        Some(shape) => {
            let neck = match shape {
                dempar_engine::specimen::Shape::DogBone { neck, .. } => *neck,
                _ => shape.width(),
            };
            (shape.height(), neck, shape.depth())
        }
        None => {
            let hi = (0..s.len()).map(|i| s.pos[i].y + s.radius[i]).fold(0.0, f64::max);
            let wide = (0..s.len()).map(|i| s.pos[i].x + s.radius[i]).fold(0.0, f64::max);
            let deep = if b.is_2d { 0.0 } else { (0..s.len()).map(|i| s.pos[i].z + s.radius[i]).fold(0.0, f64::max) };
            (hi, wide, deep)
        }
    };
    let depth = if b.is_2d {
        match l.depth {
            Some(d) => {
                c.positive("loading.depth", d);
                d
            }
            None => {
                c.fail("loading.depth", "(missing)", "the layer depth (m) of a one-layer specimen, for the stress");
                return None;
            }
        }
    } else {
        depth
    };
    let top: Vec<usize> = (0..s.len()).filter(|&i| s.pos[i].y + s.radius[i] >= height - l.layer).collect();
    let bottom: Vec<usize> = (0..s.len()).filter(|&i| s.pos[i].y - s.radius[i] <= l.layer).collect();
    if top.is_empty() || bottom.is_empty() || top.iter().any(|i| bottom.contains(i)) {
        c.fail("loading.layer", l.layer, "a thickness that gives separate, non-empty top and bottom layers");
        return None;
    }
    let speed = 0.5 * l.strain_rate * height;
    let top_velocity = match l.test {
        LoadingTest::Compression => -speed,
        LoadingTest::Tension => speed,
    };
    let held_in_y = BlockedDofs::parse("y").unwrap();
    for (ids, v) in [(&top, top_velocity), (&bottom, -top_velocity)] {
        for &i in ids {
            spheres[i].blocked.0 |= held_in_y.0;
            spheres[i].velocity = [0.0, v, 0.0];
        }
    }
    Some(ResolvedLoading {
        test: l.test,
        top,
        bottom,
        top_velocity,
        height,
        area: section * depth,
        post_peak_fraction: l.post_peak_fraction,
        max_strain: l.max_strain,
        record_interval: l.record_interval,
    })
}
