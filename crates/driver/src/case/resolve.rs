//! Validation, one section of the case file at a time, into a [`ResolvedCase`]. Errors are
//! collected as `file: field = value: expected ...` and reported together.

use super::checker::Checker;
use super::schema::{
    material_index, BondCohesionRule, Bonds, BoundaryStressEntry, CaseFile, CompareEntry, StressFreeRule,
};
use super::specimen::{self, BuiltSpecimen};
use super::steps;
use super::tolerances::default_tolerances;
use super::{
    BondCohesion, BondMethod, BondStart, BoundaryStress, ResolvedBonds, ResolvedCase, ResolvedCompare, ResolvedLoad,
    ResolvedSphere,
};
use crate::error::DemparError;
use dempar_engine::material::BondPhysics;
use dempar_engine::{BlockedDofs, CohFrictMaterial, SphereMass};
use std::collections::HashMap;
use std::path::Path;

pub(super) fn resolve(f: CaseFile, path: &Path) -> Result<ResolvedCase, DemparError> {
    let mut c = Checker { file: path, errors: Vec::new() };
    let name = super::name_of(&f, path);
    // The name is a directory under --out: one plain path component ("." and ".." are not).
    let plain =
        name.chars().all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch)) && name.chars().any(|ch| ch != '.');
    if !plain {
        c.fail("name", format!("{name:?}"), "a name of letters, digits, '-', '_' or '.', not only dots");
    }
    check_materials(&f.materials, &mut c);
    let mat_index = material_index(&f.materials);
    let built = match &f.specimen {
        Some(sp) => {
            if !f.spheres.is_empty() {
                c.fail("spheres", "[...]", "no explicit spheres when `specimen` is given");
            }
            Some(specimen::build(sp, path)?)
        }
        None => {
            if f.spheres.is_empty() {
                c.fail("spheres", "[]", "at least one sphere (or a `specimen`)");
            }
            None
        }
    };
    let mut spheres = match (&built, &f.specimen) {
        (Some(b), Some(sp)) => specimen_spheres(b, sp, &f.materials, &mat_index, &mut c),
        _ => Vec::new(),
    };
    if built.as_ref().is_some_and(|b| spheres.len() != b.specimen.len()) {
        // A phase without a material: nothing further can be resolved (each part indexes the
        // spheres by the specimen's ids).
        return Err(DemparError::Input(c.errors.join("\n")));
    }
    let loads = explicit_spheres(&f, &mat_index, &mut spheres, &mut c);
    coincident_spheres(&spheres, built.is_some(), &mut c);
    c.finite3("gravity", f.gravity);
    let time_step =
        steps::nominal_time_step(steps::time_step(f.time_step, "time_step", &mut c), built.as_ref(), &f, &spheres);
    let density_scaling = steps::density_scaling(&f, built.as_ref(), &spheres, &mut c);
    if !(f.damping.is_finite() && (0.0..1.0).contains(&f.damping)) {
        c.fail("damping", f.damping, "a number in [0, 1)");
    }
    let output_steps = steps::run_length(&f, &mut c);
    let mut bonds = bonds(&f, built.as_ref(), &spheres, &mut c);
    c.finite("bond_settings.unp_max", f.bond_settings.unp_max);
    c.finite("verlet_dist", f.verlet_dist);
    let compare = compare(&f.compare, spheres.len(), &mut c);
    let mut walls = Vec::new();
    let loading = match (&f.loading, &built) {
        (None, _) => None,
        (Some(_), None) => {
            c.fail("loading", "{...}", "a `specimen` to load");
            None
        }
        (Some(l), Some(b)) => super::loading::resolve_loading(l, b, &f.materials, &mut spheres, &mut walls, &mut c),
    };
    if let (Some(l), Some(resolved)) = (&f.loading, &loading) {
        if !l.bonds_within_layers {
            super::loading::cut_bonds_within_layers(&mut bonds, resolved);
        }
    }
    if !c.errors.is_empty() {
        return Err(DemparError::Input(c.errors.join("\n")));
    }
    let case = ResolvedCase {
        name,
        source: path.to_path_buf(),
        compare,
        materials: f.materials,
        spheres,
        walls,
        loads,
        gravity: f.gravity,
        time_step,
        damping: f.damping,
        density_scaling,
        steps: f.steps,
        output_interval: f.output_interval,
        output_steps,
        bonds,
        bond_settings: f.bond_settings,
        law: f.law,
        verlet_dist: f.verlet_dist,
        avoid_self_interaction_mask: f.avoid_self_interaction_mask,
        specimen: built,
        specimen_entry: f.specimen,
        reference: f.reference,
        description: f.description,
        loading,
        bench_steps: None,
    };
    // A closed form holds for its own kind of scene only.
    if let Err(needs) = super::closed_form_scope::applies(&case) {
        let check = serde_json::to_value(&case.compare.closed_form).ok();
        let check = check.as_ref().and_then(|v| v["check"].as_str()).unwrap_or("?").to_string();
        let mut c = Checker { file: path, errors: vec![] };
        c.fail("compare.closed_form.check", check, &format!("a scene it holds for: {needs}"));
        return Err(DemparError::Input(c.errors.join("\n")));
    }
    Ok(case)
}

fn check_materials(materials: &[CohFrictMaterial], c: &mut Checker) {
    if materials.is_empty() {
        c.fail("materials", "[]", "at least one material");
    }
    let mut seen = HashMap::new();
    for (i, m) in materials.iter().enumerate() {
        let at = |field: &str| format!("materials[{i}].{field}");
        if seen.insert(m.label.as_str(), i).is_some() {
            c.fail(&at("name"), format!("{:?}", m.label), "a name not used by another material");
        }
        c.positive(&at("young"), m.young);
        if !(m.poisson.is_finite() && m.poisson >= 0.0) {
            c.fail(&at("poisson"), m.poisson, "a finite number >= 0 (the ratio ks/kn)");
        }
        // (Read in degrees and converted once; shown back in degrees, to 9 decimals.)
        let degrees = m.friction_angle.to_degrees();
        let shown = if degrees.is_finite() { (degrees * 1e9).round() / 1e9 } else { degrees };
        c.angle(&at("friction_angle_deg"), shown);
        c.positive(&at("density"), m.density);
        for (field, v) in [
            ("normal_cohesion", m.normal_cohesion),
            ("shear_cohesion", m.shear_cohesion),
            ("alpha_kr", m.alpha_kr),
            ("alpha_ktw", m.alpha_ktw),
            ("eta_roll", m.eta_roll),
            ("eta_twist", m.eta_twist),
        ] {
            c.finite(&at(field), v);
        }
    }
}

/// The spheres of a specimen, each with its phase's material.
fn specimen_spheres(
    b: &BuiltSpecimen,
    sp: &super::schema::SpecimenEntry,
    materials: &[CohFrictMaterial],
    mat_index: &HashMap<&str, usize>,
    c: &mut Checker,
) -> Vec<ResolvedSphere> {
    let blocked = sp.blocked.unwrap_or(if b.is_2d { BlockedDofs::parse("zXY").unwrap() } else { BlockedDofs::NONE });
    for (name, m) in &sp.phase_materials {
        if dempar_engine::specimen::Phase::parse(name).is_none() {
            c.fail(&format!("specimen.phase_materials.{name}"), format!("{m:?}"), "a phase: aggregate, matrix or itz");
        } else if !mat_index.contains_key(m.as_str()) {
            c.fail(
                &format!("specimen.phase_materials.{name}"),
                format!("{m:?}"),
                "the name of a material in `materials`",
            );
        }
    }
    let s = &b.specimen;
    let mut spheres = Vec::with_capacity(s.len());
    for i in 0..s.len() {
        let phase = s.phase[i].name();
        let Some(&material) = sp.phase_materials.get(phase).and_then(|m| mat_index.get(m.as_str())) else {
            c.fail(
                "specimen.phase_materials",
                format!("(no {phase:?})"),
                &format!("a material for phase {phase:?}, which sphere {i} has"),
            );
            return Vec::new();
        };
        // Shrunk contact radii keep the nominal sphere's mass and inertia.
        let nominal = b.contact_radii.as_ref().map(|_| SphereMass::of(s.radius[i], materials[material].density));
        spheres.push(ResolvedSphere {
            pos: s.pos[i].into(),
            radius: b.contact_radius(i),
            material,
            blocked,
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            mass: nominal.map(|m| m.mass),
            inertia: nominal.map(|m| m.inertia),
            group_mask: 1,
        });
    }
    spheres
}

/// Two spheres at the same position have no contact normal: reported with both ids.
fn coincident_spheres(spheres: &[ResolvedSphere], from_specimen: bool, c: &mut Checker) {
    let mut at = HashMap::new();
    for (i, s) in spheres.iter().enumerate() {
        // (+0.0 makes -0 and 0 the same key.)
        let key = s.pos.map(|x| (x + 0.0).to_bits());
        if let Some(j) = at.insert(key, i) {
            let field = if from_specimen { "specimen".to_string() } else { format!("spheres[{i}].pos") };
            c.fail(
                &field,
                format!("{:?}", s.pos),
                &format!("a position of its own: spheres {j} and {i} are at the same place"),
            );
            return;
        }
    }
}

/// Appends the case's explicit spheres; returns their constant loads.
fn explicit_spheres(
    f: &CaseFile,
    mat_index: &HashMap<&str, usize>,
    spheres: &mut Vec<ResolvedSphere>,
    c: &mut Checker,
) -> Vec<ResolvedLoad> {
    let mut loads = Vec::new();
    for (i, s) in f.spheres.iter().enumerate() {
        let at = |field: &str| format!("spheres[{i}].{field}");
        c.finite3(&at("pos"), s.pos);
        c.positive(&at("radius"), s.radius);
        c.finite3(&at("velocity"), s.velocity);
        c.finite3(&at("angular_velocity"), s.angular_velocity);
        c.finite3(&at("force"), s.force);
        c.finite3(&at("torque"), s.torque);
        let material = match mat_index.get(s.material.as_str()) {
            Some(&m) => m,
            None => {
                c.fail(&at("material"), format!("{:?}", s.material), "the name of a material in `materials`");
                0
            }
        };
        // A radius or density whose mass or inertia is not a normal double (r = 1e300 gives an
        // infinite mass, density 5e-324 a zero one) would only show later as a blow-up.
        if let Some(m) = f.materials.get(material).filter(|_| s.radius > 0.0 && s.radius.is_finite()) {
            let sm = SphereMass::of(s.radius, m.density);
            if !(sm.mass.is_normal() && sm.inertia.is_normal()) {
                c.fail(
                    &at("radius"),
                    s.radius,
                    &format!(
                        "a radius whose mass and inertia with the density {:e} of material {:?} are finite, nonzero doubles \
(they are {:e} kg and {:e} kg m2)",
                        m.density, m.label, sm.mass, sm.inertia
                    ),
                );
            }
        }
        if s.force != [0.0; 3] || s.torque != [0.0; 3] {
            loads.push(ResolvedLoad { body: i, force: s.force, torque: s.torque });
        }
        spheres.push(ResolvedSphere {
            pos: s.pos,
            radius: s.radius,
            material,
            blocked: s.blocked,
            velocity: s.velocity,
            angular_velocity: s.angular_velocity,
            mass: None,
            inertia: None,
            group_mask: s.group_mask,
        });
        if s.group_mask > i32::MAX as u32 {
            c.fail(&at("group_mask"), s.group_mask, "a mask from 0 to 2147483647 (YADE's int)");
        }
    }
    loads
}

fn bonds(f: &CaseFile, built: Option<&BuiltSpecimen>, spheres: &[ResolvedSphere], c: &mut Checker) -> ResolvedBonds {
    let n = spheres.len();
    let none = ResolvedBonds::unlisted;
    if let Some(b) = built {
        return specimen_bonds(f, b, spheres, c);
    }
    if f.pair_table.is_some() {
        c.fail("pair_table", "[...]", "a `specimen` (the table is looked up by phase)");
    }
    match &f.bonds {
        Bonds::None => none(BondMethod::None, 1.0),
        &Bonds::DetectionFactor { factor } => {
            if !(factor.is_finite() && factor >= 1.0) {
                c.fail("bonds.factor", factor, "a finite interaction detection factor >= 1");
            }
            none(BondMethod::DetectionFactor, factor)
        }
        explicit @ Bonds::Explicit { .. } => explicit_bonds(explicit, n, c),
    }
}

/// A specimen is bonded by its list, stress-free, and the list must be the whole set. Each
/// bond's physics is set when a pair table gives it, or when the contact radii are not the
/// nominal ones (the bonds keep the nominal spheres' stiffness and strength).
fn specimen_bonds(f: &CaseFile, b: &BuiltSpecimen, spheres: &[ResolvedSphere], c: &mut Checker) -> ResolvedBonds {
    if !matches!(f.bonds, Bonds::None) {
        c.fail("bonds", "{...}", "no `bonds` when `specimen` is given: a specimen is bonded by its own list");
    }
    let overrides = match (&f.pair_table, &b.contact_radii) {
        (Some(table), _) => super::pair_table::bond_physics(table, b, &f.materials, spheres, c).unwrap_or_default(),
        (None, Some(_)) if spheres.len() == b.specimen.len() => {
            let (s, m) = (&b.specimen, &f.materials);
            b.bonds
                .iter()
                .map(|&(i, j)| {
                    let (i, j) = (i as usize, j as usize);
                    BondPhysics::from_materials(
                        &m[spheres[i].material],
                        s.radius[i],
                        &m[spheres[j].material],
                        s.radius[j],
                    )
                })
                .collect()
        }
        _ => vec![],
    };
    ResolvedBonds {
        pairs: b.bonds.iter().map(|&(i, j)| [i as usize, j as usize]).collect(),
        start: BondStart::StressFree,
        check_set: true,
        cohesion: if overrides.is_empty() { BondCohesion::InitCohesion } else { BondCohesion::Physics(overrides) },
        ..ResolvedBonds::unlisted(BondMethod::Explicit, 1.0)
    }
}

/// A case's own bond list (`bonds.pairs`), checked pair by pair and field by field.
fn explicit_bonds(bonds: &Bonds, n: usize, c: &mut Checker) -> ResolvedBonds {
    let Bonds::Explicit { pairs, stress_free, unp, physics, unp_max, cohesion, check_set } = bonds else {
        unreachable!("called for the explicit list only")
    };
    let mut seen = HashMap::new();
    for (k, [a, b]) in pairs.iter().copied().enumerate() {
        if a >= n || b >= n || a == b {
            c.fail(
                &format!("bonds.pairs[{k}]"),
                format!("[{a}, {b}]"),
                &format!("two different sphere indices below {n}"),
            );
        } else if let Some(first) = seen.insert((a.min(b), a.max(b)), k) {
            // (YADE would stop: "Interaction #a+#b already exists".)
            c.fail(
                &format!("bonds.pairs[{k}]"),
                format!("[{a}, {b}]"),
                &format!("a pair not listed before (it is bonds.pairs[{first}])"),
            );
        }
    }
    let rule = stress_free.rule();
    if !unp.is_empty() {
        if rule.is_some() {
            c.fail("bonds.unp", "[...]", "no `unp` list with `stress_free` (one or the other)");
        } else if unp.len() != pairs.len() {
            c.fail("bonds.unp", format!("{} values", unp.len()), &format!("one per pair ({})", pairs.len()));
        }
        for (k, v) in unp.iter().enumerate() {
            c.finite(&format!("bonds.unp[{k}]"), *v);
        }
    }
    if !physics.is_empty() && physics.len() != pairs.len() {
        c.fail("bonds.physics", format!("{} entries", physics.len()), &format!("one per pair ({})", pairs.len()));
    }
    if !unp_max.is_empty() && unp_max.len() != pairs.len() {
        c.fail("bonds.unp_max", format!("{} values", unp_max.len()), &format!("one per pair ({})", pairs.len()));
    }
    for (k, v) in unp_max.iter().enumerate() {
        c.finite(&format!("bonds.unp_max[{k}]"), *v);
    }
    let set_cohesion_now = *cohesion == BondCohesionRule::SetCohesionNow;
    if set_cohesion_now && !physics.is_empty() {
        c.fail(
            "bonds.cohesion",
            "\"set_cohesion_now\"",
            "no `physics` with it (bonds given their physics are cohesive at once)",
        );
    }
    for (k, p) in physics.iter().enumerate() {
        let at = |f: &str| format!("bonds.physics[{k}].{f}");
        c.positive(&at("kn"), p.kn);
        if !(p.ks.is_finite() && p.ks >= 0.0) {
            c.fail(&at("ks"), p.ks, "a finite number >= 0");
        }
        if !(p.tan_friction.is_finite() && p.tan_friction >= 0.0) {
            c.fail(&at("tan_friction"), p.tan_friction, "a finite number >= 0 (tan of the friction angle)");
        }
        c.finite(&at("normal_adhesion"), p.normal_adhesion);
        c.finite(&at("shear_adhesion"), p.shear_adhesion);
    }
    ResolvedBonds {
        pairs: pairs.clone(),
        start: match rule {
            Some(StressFreeRule::PenetrationDepth) => BondStart::StressFree,
            Some(StressFreeRule::RadiiMinusDistance) => BondStart::RadiiMinusDistance,
            None if !unp.is_empty() => BondStart::Given(unp.clone()),
            None => BondStart::AsLaid,
        },
        check_set: *check_set,
        cohesion: match (physics.is_empty(), set_cohesion_now) {
            (false, _) => BondCohesion::Physics(physics.clone()),
            (true, true) => BondCohesion::SetCohesionNow,
            (true, false) => BondCohesion::InitCohesion,
        },
        unp_max: unp_max.clone(),
        ..ResolvedBonds::unlisted(BondMethod::Explicit, 1.0)
    }
}

fn compare(f: &CompareEntry, n: usize, c: &mut Checker) -> ResolvedCompare {
    if !(f.trajectory_rel_tol.is_finite() && f.trajectory_rel_tol >= 0.0) {
        c.fail("compare.trajectory_rel_tol", f.trajectory_rel_tol, "a finite number >= 0");
    }
    let boundary_stress = f.boundary_stress.as_ref().map(|b| boundary_stress(b, n, c));
    let mut tolerances = default_tolerances();
    for (k, v) in &f.tolerances {
        if !tolerances.contains_key(k) {
            let names: Vec<&str> = tolerances.keys().map(String::as_str).collect();
            c.fail(&format!("compare.tolerances.{k}"), v, &format!("one of the metrics: {}", names.join(", ")));
        } else if super::tolerances::LoadingMetric::parse(k).map(|m| m.bound())
            == Some(super::tolerances::Bound::AtLeast)
        {
            // (The one such metric is a correlation.)
            if !(v.is_finite() && (-1.0..=1.0).contains(v)) {
                c.fail(&format!("compare.tolerances.{k}"), v, "a correlation from -1 to 1");
            }
        } else if !(v.is_finite() && *v >= 0.0) {
            c.fail(&format!("compare.tolerances.{k}"), v, "a finite number >= 0 (an error or a distance)");
        }
    }
    tolerances.extend(f.tolerances.iter().map(|(k, v)| (k.clone(), *v)));
    ResolvedCompare {
        trajectory_rel_tol: f.trajectory_rel_tol,
        require_trajectory: f.require_trajectory,
        boundary_stress,
        tolerances,
        closed_form: f.closed_form.clone(),
    }
}

fn boundary_stress(b: &BoundaryStressEntry, n: usize, c: &mut Checker) -> BoundaryStress {
    c.positive("compare.boundary_stress.area", b.area);
    if !(b.rel_tol.is_finite() && b.rel_tol >= 0.0) {
        c.fail("compare.boundary_stress.rel_tol", b.rel_tol, "a finite number >= 0");
    }
    for (k, &id) in b.bodies.iter().enumerate() {
        if id >= n {
            c.fail(&format!("compare.boundary_stress.bodies[{k}]"), id, &format!("a sphere index below {n}"));
        }
    }
    BoundaryStress {
        bodies: b.bodies.clone(),
        axis: b.axis,
        area: b.area,
        rel_tol: b.rel_tol,
        until_first_break: b.until_first_break,
    }
}
