//! Our engine's scene from a resolved case, built exactly as the YADE script builds its own,
//! and the bonding step (step 0) that every run starts with.

use super::{BondMethod, ResolvedCase, ResolvedTimeStep, TimeStepKind};
use crate::error::DemparError;
use dempar_engine::density_scaling::DensityScaling;
use dempar_engine::{
    BondCohesion, BondStart, ExternalLoad, FrictMaterial, Settings, Simulation, SphereMass, SphereSpec, Vec3, WallSpec,
};

/// The engine's settings for a case (the time step is set by `build`, from the bodies).
pub fn settings(case: &ResolvedCase) -> Settings {
    Settings {
        gravity: Vec3::from_array(case.gravity),
        damping: case.damping,
        verlet_dist: case.verlet_dist,
        law: case.law,
        ..Settings::default()
    }
}

/// The scene of a case with its bonds created (explicit method) or armed (detection factor):
/// ready for [`bonding_step`].
pub fn build(case: &ResolvedCase) -> Simulation {
    let spheres: Vec<SphereSpec> = case
        .spheres
        .iter()
        .map(|s| SphereSpec {
            pos: Vec3::from_array(s.pos),
            radius: s.radius,
            material: s.material,
            blocked: s.blocked,
            vel: Vec3::from_array(s.velocity),
            ang_vel: Vec3::from_array(s.angular_velocity),
            mass: s.mass.zip(s.inertia).map(|(mass, inertia)| SphereMass { mass, inertia }),
        })
        .collect();
    let mut sim = Simulation::new(case.materials.clone(), &spheres, settings(case));
    for w in &case.walls {
        let m = w.material;
        sim.add_wall(&WallSpec {
            position: w.position,
            axis: w.axis,
            sense: w.sense,
            vel: Vec3::from_array(w.velocity),
            material: FrictMaterial { young: m.young, poisson: m.poisson, friction_angle: m.friction_angle },
        });
    }
    sim.set_loads(
        case.loads
            .iter()
            .map(|l| ExternalLoad {
                body: l.body,
                force: Vec3::from_array(l.force),
                torque: Vec3::from_array(l.torque),
            })
            .collect(),
    );
    let p_wave = dempar_engine::stability::p_wave_time_step(sim.bodies(), sim.materials());
    let seconds = |t: ResolvedTimeStep| match t.kind {
        TimeStepKind::Absolute => t.value,
        TimeStepKind::PWaveFactor => t.value * p_wave,
    };
    sim.settings.dt = seconds(case.time_step);
    sim.settings.density_scaling = case.density_scaling.map(|d| DensityScaling {
        target_dt: seconds(d.target_dt),
        safety_coefficient: d.safety_coefficient,
        update_interval: d.update_interval,
        max_dt: d.max_dt.unwrap_or(f64::MAX),
    });
    let masks: Vec<u32> = case.spheres.iter().map(|s| s.group_mask).collect();
    if case.avoid_self_interaction_mask != 0 || masks.iter().any(|&m| m != 1) {
        sim.set_collision_masks(masks, case.avoid_self_interaction_mask);
    }
    let b = &case.bonds;
    match b.method {
        BondMethod::Explicit => {
            let cohesion = match &b.cohesion {
                super::BondCohesion::Physics(p) => BondCohesion::Physics(p),
                super::BondCohesion::SetCohesionNow => BondCohesion::SetCohesionNow,
                super::BondCohesion::InitCohesion => BondCohesion::InitCohesion,
            };
            let start = match &b.start {
                super::BondStart::StressFree => BondStart::StressFree,
                super::BondStart::RadiiMinusDistance => BondStart::RadiiMinusDistance,
                super::BondStart::Given(u) => BondStart::Given(u),
                super::BondStart::AsLaid => BondStart::AsLaid,
            };
            let unp_max = (!b.unp_max.is_empty()).then_some(&b.unp_max[..]);
            sim.bond(&b.pairs, cohesion, start, case.bond_settings, unp_max);
        }
        BondMethod::DetectionFactor => sim.begin_detection_bonding(b.factor),
        BondMethod::None => {}
    }
    sim
}

/// Step 0, and what a script does right after it: the end of a detection-factor bonding, then
/// the check that the interactions are exactly the bond list (when the case asks for it).
pub fn bonding_step(case: &ResolvedCase, sim: &mut Simulation) -> Result<(), DemparError> {
    sim.step();
    if case.bonds.method == BondMethod::DetectionFactor {
        sim.end_detection_bonding(case.bond_settings);
    }
    if !case.bonds.check_set {
        return Ok(());
    }
    let real = bond_candidates(case, sim.real_pairs());
    bond_set_difference(&real, &case.bonds.pairs).map_or(Ok(()), |e| {
        Err(DemparError::Engine(format!(
            "{}: our engine's interactions after the bonding step differ from the bond list: {e}",
            case.name
        )))
    })
}

/// The real interactions after the bonding step that should be exactly the bond list, as
/// sorted (smaller id, larger id) pairs: the bond list is of spheres (a wall's contacts are not
/// bonds), and a pair cut from the list (within one boundary layer) may touch: a contact, not a
/// bond. Used for both engines' runs.
pub fn bond_candidates(case: &ResolvedCase, real: impl IntoIterator<Item = (u32, u32)>) -> Vec<(u32, u32)> {
    let n = case.spheres.len() as u32;
    let mut pairs: Vec<(u32, u32)> = (real.into_iter())
        .map(|(a, b)| (a.min(b), a.max(b)))
        .filter(|&(a, b)| b < n && case.bonds.cut.binary_search(&(a, b)).is_err())
        .collect();
    pairs.sort_unstable();
    pairs
}

/// The first pair in which the real interactions after the bonding step (sorted) differ from
/// the bond list, described; None when they are the same set. Used for both engines' runs.
pub fn bond_set_difference(real: &[(u32, u32)], listed: &[[usize; 2]]) -> Option<String> {
    let mut listed: Vec<(u32, u32)> = listed.iter().map(|&[a, b]| (a.min(b) as u32, a.max(b) as u32)).collect();
    listed.sort_unstable();
    let (mut i, mut j) = (0, 0);
    loop {
        match (real.get(i), listed.get(j)) {
            (None, None) => return None,
            (Some(r), Some(l)) if r == l => {
                i += 1;
                j += 1;
            }
            (Some(r), l) if l.is_none_or(|l| r < l) => {
                return Some(format!("pair ({}, {}) is in contact but not in the bond list", r.0, r.1));
            }
            (_, Some(l)) => {
                return Some(format!("pair ({}, {}) is in the bond list but not bonded (broken at once?)", l.0, l.1))
            }
            (Some(_), None) => unreachable!("handled by the arm above"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::bond_set_difference;

    #[test]
    fn the_first_differing_pair_is_named() {
        assert_eq!(bond_set_difference(&[(0, 1), (1, 2)], &[[1, 0], [2, 1]]), None);
        let e = bond_set_difference(&[(0, 1), (0, 2), (1, 2)], &[[0, 1], [1, 2]]).unwrap();
        assert_eq!(e, "pair (0, 2) is in contact but not in the bond list");
        let e = bond_set_difference(&[(0, 1)], &[[0, 1], [2, 3]]).unwrap();
        assert_eq!(e, "pair (2, 3) is in the bond list but not bonded (broken at once?)");
    }
}
