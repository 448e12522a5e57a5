//! The pair table: bond parameters per pair of phases, looked up for each initial bond of a
//! specimen. The bond physics itself is the engine's rule (`PairParameters::bond_physics`).

use super::checker::Checker;
use super::schema::PairEntry;
use super::specimen::BuiltSpecimen;
use super::ResolvedSphere;
use dempar_engine::material::{BondPhysics, PairParameters};
use dempar_engine::specimen::Phase;
use dempar_engine::CohFrictMaterial;

/// The physics of each initial bond from the table; `None` after reporting a problem.
pub(super) fn bond_physics(
    table: &[PairEntry],
    b: &BuiltSpecimen,
    materials: &[CohFrictMaterial],
    spheres: &[ResolvedSphere],
    c: &mut Checker,
) -> Option<Vec<BondPhysics>> {
    let mut ok = true;
    for (k, e) in table.iter().enumerate() {
        for (j, ph) in e.phases.iter().enumerate() {
            if ph != "*" && Phase::parse(ph).is_none() {
                c.fail(
                    &format!("pair_table[{k}].phases[{j}]"),
                    format!("{ph:?}"),
                    "a phase: aggregate, matrix, itz, or *",
                );
                ok = false;
            }
        }
        c.positive(&format!("pair_table[{k}].young"), e.young);
        c.finite(&format!("pair_table[{k}].poisson"), e.poisson);
        c.finite(&format!("pair_table[{k}].cohesion"), e.cohesion);
        c.finite(&format!("pair_table[{k}].tension"), e.tension);
        c.angle(&format!("pair_table[{k}].friction_angle_deg"), e.friction_angle_deg);
    }
    if !ok || spheres.len() != b.specimen.len() {
        return None;
    }
    let matches = |e: &PairEntry, a: &str, bb: &str| {
        let m = |x: &str, y: &str| x == "*" || x == y;
        (m(&e.phases[0], a) && m(&e.phases[1], bb)) || (m(&e.phases[0], bb) && m(&e.phases[1], a))
    };
    let s = &b.specimen;
    let mut out = Vec::with_capacity(b.bonds.len());
    for &(i, j) in &b.bonds {
        let (i, j) = (i as usize, j as usize);
        let (pa, pb) = (s.phase[i].name(), s.phase[j].name());
        let Some(e) = table.iter().find(|e| matches(e, pa, pb)) else {
            c.fail(
                "pair_table",
                format!("(no entry for {pa}-{pb})"),
                &format!("an entry for the phases {pa} and {pb}, bonded at spheres {i} and {j}"),
            );
            return None;
        };
        let params = PairParameters {
            young: e.young,
            poisson: e.poisson,
            friction_angle_deg: e.friction_angle_deg,
            cohesion: e.cohesion,
            tension: e.tension,
        };
        let fragile = materials[spheres[i].material].fragile || materials[spheres[j].material].fragile;
        out.push(params.bond_physics(s.radius[i], s.radius[j], fragile));
    }
    Some(out)
}
