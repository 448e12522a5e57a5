//! The loading section: which bodies are the platens (boundary layers of spheres, or two rigid
//! walls), how they move, and what the stress is measured over. The box is the spheres' extent
//! at their contact radii, wherever the specimen lies.

use super::checker::Checker;
use super::schema::{LayerRule, LoadingEntry, LoadingTest, PlatenKind};
use super::specimen::BuiltSpecimen;
use super::{ResolvedBonds, ResolvedLoading, ResolvedSphere, ResolvedWall, WallMaterial};
use dempar_engine::{BlockedDofs, CohFrictMaterial};

/// Picks the platens and gives them their speeds: layers are blocked in y (and in rotation if
/// asked), walls are appended to `walls`.
pub(super) fn resolve_loading(
    l: &LoadingEntry,
    b: &BuiltSpecimen,
    materials: &[CohFrictMaterial],
    spheres: &mut [ResolvedSphere],
    walls: &mut Vec<ResolvedWall>,
    c: &mut Checker,
) -> Option<ResolvedLoading> {
    c.positive("loading.strain_rate", l.strain_rate);
    c.positive("loading.max_strain", l.max_strain);
    if !(l.post_peak_fraction.is_finite() && l.post_peak_fraction > 0.0 && l.post_peak_fraction < 1.0) {
        c.fail("loading.post_peak_fraction", l.post_peak_fraction, "a fraction of the peak in (0, 1)");
    }
    if l.record_interval == 0 {
        c.fail("loading.record_interval", 0, "at least 1");
    }
    let (lo, hi) = b.extent();
    let height = hi.y - lo.y;
    // The loaded section: the dog-bone's neck where it fails, else the extent across.
    let section = match &b.shape {
        Some(dempar_engine::specimen::Shape::DogBone { neck, .. }) => *neck,
        _ => hi.x - lo.x,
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
        hi.z - lo.z
    };
    let speed = 0.5 * l.strain_rate * height;
    let top_velocity = match l.test {
        LoadingTest::Compression => -speed,
        LoadingTest::Tension => speed,
    };
    let (top, bottom) = match l.platens {
        PlatenKind::Layers => layers(l, b, spheres, top_velocity, c)?,
        PlatenKind::Walls => platen_walls(l, materials, spheres.len(), walls, (lo.y, hi.y), top_velocity, c)?,
    };
    Some(ResolvedLoading {
        test: l.test,
        platens: l.platens,
        top,
        bottom,
        top_velocity,
        height,
        y_bottom: lo.y,
        area: section * depth,
        post_peak_fraction: l.post_peak_fraction,
        max_strain: l.max_strain,
        record_interval: l.record_interval,
    })
}

/// The spheres within `layer` of the top and of the bottom (by surface or by centre), or the
/// spheres `layer_ids` lists, blocked in y and moved.
fn layers(
    l: &LoadingEntry,
    b: &BuiltSpecimen,
    spheres: &mut [ResolvedSphere],
    top_velocity: f64,
    c: &mut Checker,
) -> Option<(Vec<usize>, Vec<usize>)> {
    if l.wall.is_some() {
        c.fail("loading.wall", "{...}", "no `wall` with `platens: layers`");
    }
    let s = &b.specimen;
    let (top, bottom) = match (l.layer, &l.layer_ids) {
        (Some(_), Some(_)) => {
            c.fail("loading.layer_ids", "(given)", "either `layer` or `layer_ids`, not both");
            return None;
        }
        (None, None) => {
            c.fail("loading.layer", "(missing)", "the thickness (m) of each boundary layer, or `layer_ids`");
            return None;
        }
        (None, Some(ids)) => {
            if l.layer_by != LayerRule::Surface {
                c.fail(
                    "loading.layer_by",
                    "(given)",
                    "nothing: it says how `layer` picks spheres, and `layer_ids` lists them",
                );
            }
            for (field, list) in [("loading.layer_ids.top", &ids.top), ("loading.layer_ids.bottom", &ids.bottom)] {
                if let Some(&i) = list.iter().find(|&&i| i >= s.len()) {
                    c.fail(field, i, &format!("sphere ids below {} (the specimen's spheres)", s.len()));
                    return None;
                }
                let mut sorted = list.clone();
                sorted.sort_unstable();
                if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
                    c.fail(field, w[0], "each sphere once");
                    return None;
                }
            }
            (ids.top.clone(), ids.bottom.clone())
        }
        (Some(layer), None) => {
            c.positive("loading.layer", layer);
            let (lo, hi) = b.extent();
            let reach = |i: usize| match l.layer_by {
                LayerRule::Surface => b.contact_radius(i),
                LayerRule::Centre => 0.0,
            };
            let top: Vec<usize> = (0..s.len()).filter(|&i| s.pos[i].y + reach(i) >= hi.y - layer).collect();
            let bottom: Vec<usize> = (0..s.len()).filter(|&i| s.pos[i].y - reach(i) <= lo.y + layer).collect();
            (top, bottom)
        }
    };
    if top.is_empty() || bottom.is_empty() || top.iter().any(|i| bottom.contains(i)) {
        match l.layer {
            Some(layer) => {
                c.fail("loading.layer", layer, "a thickness that gives separate, non-empty top and bottom layers")
            }
            None => c.fail("loading.layer_ids", "(given)", "separate, non-empty top and bottom lists"),
        }
        return None;
    }
    let held = BlockedDofs::parse(if l.clamp_rotation { "yXYZ" } else { "y" }).unwrap();
    for (ids, v) in [(&top, top_velocity), (&bottom, -top_velocity)] {
        for &i in ids {
            spheres[i].blocked.0 |= held.0;
            spheres[i].velocity = [0.0, v, 0.0];
        }
    }
    Some((top, bottom))
}

/// Two walls touching the specimen's bottom and top, moved towards each other.
fn platen_walls(
    l: &LoadingEntry,
    materials: &[CohFrictMaterial],
    n_spheres: usize,
    walls: &mut Vec<ResolvedWall>,
    (y_lo, y_hi): (f64, f64),
    top_velocity: f64,
    c: &mut Checker,
) -> Option<(Vec<usize>, Vec<usize>)> {
    if l.test != LoadingTest::Compression {
        c.fail("loading.platens", "\"walls\"", "\"layers\" for a tension test (a wall cannot pull)");
        return None;
    }
    // Each layer-only field named by itself.
    for (field, given) in [
        ("loading.layer", l.layer.is_some()),
        ("loading.layer_by", l.layer_by != LayerRule::Surface),
        ("loading.layer_ids", l.layer_ids.is_some()),
        ("loading.clamp_rotation", l.clamp_rotation),
        ("loading.bonds_within_layers", !l.bonds_within_layers),
    ] {
        if given {
            c.fail(field, "(given)", "nothing: it is for `platens: layers`, not `walls`");
        }
    }
    let w = l.wall.clone().unwrap_or(super::schema::WallEntry { young: None, poisson: None, friction_angle_deg: 0.0 });
    let first = materials.first()?;
    let material = WallMaterial {
        young: w.young.unwrap_or(first.young),
        poisson: w.poisson.unwrap_or(first.poisson),
        friction_angle: w.friction_angle_deg.to_radians(),
    };
    c.positive("loading.wall.young", material.young);
    if !(material.poisson.is_finite() && material.poisson >= 0.0) {
        c.fail("loading.wall.poisson", material.poisson, "a finite number >= 0 (the ratio ks/kn)");
    }
    c.angle("loading.wall.friction_angle_deg", w.friction_angle_deg);
    let bottom = n_spheres + walls.len();
    walls.push(ResolvedWall { position: y_lo, axis: 1, sense: 1, velocity: [0.0, -top_velocity, 0.0], material });
    let top = n_spheres + walls.len();
    walls.push(ResolvedWall { position: y_hi, axis: 1, sense: -1, velocity: [0.0, top_velocity, 0.0], material });
    Some((vec![top], vec![bottom]))
}

/// Drops the bonds whose two spheres lie in the same boundary layer (`bonds_within_layers:
/// false`), with their per-bond values; the bonds that tie a layer to the specimen stay. Both
/// engines are given the list that is left.
pub(super) fn cut_bonds_within_layers(bonds: &mut ResolvedBonds, loading: &ResolvedLoading) {
    let n = loading.top.iter().chain(&loading.bottom).copied().max().map_or(0, |m| m + 1);
    let mut layer_of = vec![0u8; n];
    for &i in &loading.top {
        layer_of[i] = 1;
    }
    for &i in &loading.bottom {
        layer_of[i] = 2;
    }
    let within = |[i, j]: [usize; 2]| {
        let (a, b) = (layer_of.get(i).copied().unwrap_or(0), layer_of.get(j).copied().unwrap_or(0));
        a != 0 && a == b
    };
    let keep: Vec<bool> = bonds.pairs.iter().map(|&p| !within(p)).collect();
    fn retain_kept<T>(v: &mut Vec<T>, keep: &[bool]) {
        if v.len() == keep.len() {
            let mut k = keep.iter();
            v.retain(|_| *k.next().unwrap());
        }
    }
    if let super::BondCohesion::Physics(p) = &mut bonds.cohesion {
        retain_kept(p, &keep);
    }
    if let super::BondStart::Given(u) = &mut bonds.start {
        retain_kept(u, &keep);
    }
    retain_kept(&mut bonds.unp_max, &keep);
    bonds.cut = (bonds.pairs.iter().zip(&keep))
        .filter(|(_, &k)| !k)
        .map(|(&[a, b], _)| (a.min(b) as u32, a.max(b) as u32))
        .collect();
    bonds.cut.sort_unstable();
    retain_kept(&mut bonds.pairs, &keep);
}
