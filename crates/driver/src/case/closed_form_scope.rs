//! Which scenes a closed-form check holds for: part of validating a case (exit 2 if the case
//! asks for a check its scene does not fit), apart from the checks themselves
//! (`compare::closed_form`).

use super::schema::ClosedFormEntry;
use super::{BondMethod, ResolvedCase};
use dempar_engine::nalgebra::Vector3;
use dempar_engine::BlockedDofs;

fn v(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

/// Whether `case` is a scene the check's closed form holds for (else the message for exit 2).
pub(crate) fn applies(case: &ResolvedCase) -> Result<(), String> {
    let Some(cf) = &case.compare.closed_form else { return Ok(()) };
    let n = case.spheres.len();
    let need = |ok: bool, what: &str| if ok { Ok(()) } else { Err(what.to_string()) };
    match cf {
        ClosedFormEntry::LocalDamping { .. } => {
            need(case.damping > 0.0, "damping above 0 (the closed form is of the damped oscillator)")?
        }
        ClosedFormEntry::StaticChain { .. } => {
            need(case.damping > 0.0, "damping above 0 (local damping brings the chain to rest)")?
        }
        _ => need(case.damping == 0.0, "damping 0 (the closed forms are undamped)")?,
    }
    let loads_ok = case.loads.is_empty() || matches!(cf, ClosedFormEntry::StaticChain { .. });
    need(case.loading.is_none() && case.walls.is_empty() && loads_ok, "no loading, walls or loads")?;
    match cf {
        ClosedFormEntry::HeadOnImpact { .. } => {
            need(n == 2 && case.bonds.pairs.is_empty(), "two spheres and no bonds")?;
            need(case.gravity == [0.0; 3], "no gravity")?;
            need(case.output_interval == 1, "output_interval 1 (the contact is timed step by step)")?;
            let (a, b) = (&case.spheres[0], &case.spheres[1]);
            let d = v(b.pos) - v(a.pos);
            let dv = v(b.velocity) - v(a.velocity);
            need(
                d.cross(&dv).norm() <= 1e-12 * d.norm() * dv.norm() && d.dot(&dv) < 0.0,
                "velocities along the line of centres, approaching",
            )
        }
        ClosedFormEntry::FreeFall { .. } => {
            need(n == 1 && case.gravity != [0.0; 3], "one sphere under gravity")?;
            need(case.spheres[0].blocked == BlockedDofs::NONE, "a free sphere")
        }
        ClosedFormEntry::LocalDamping { .. } => {
            need(n == 2 && case.bonds.pairs.len() <= 1 && case.gravity == [0.0; 3], "two spheres, bonded, no gravity")?;
            need(case.output_interval == 1, "output_interval 1 (the extremes are found step by step)")?;
            let (a, b) = (&case.spheres[0], &case.spheres[1]);
            need(a.blocked == BlockedDofs::ALL && a.velocity == [0.0; 3], "sphere 0 fixed (blocked xyzXYZ, at rest)")?;
            let free_x = BlockedDofs::parse("yzXYZ").expect("valid letters");
            need(b.blocked == free_x, "sphere 1 free along x only (blocked yzXYZ)")?;
            let d = v(b.pos) - v(a.pos);
            need(
                d.y == 0.0 && d.z == 0.0 && b.velocity[1] == 0.0 && b.velocity[2] == 0.0,
                "the centres and the velocity along x",
            )?;
            need(
                (d.norm() - a.radius - b.radius).abs() <= 1e-12 * d.norm(),
                "the spheres touching (a stress-free bond at zero overlap)",
            )
        }
        ClosedFormEntry::BondedTensileBreak { .. } => {
            // (A bond found by the detection factor is made at the first step: not listed here.)
            need(n == 2 && case.bonds.pairs.len() <= 1, "two spheres, bonded")?;
            need(case.output_interval == 1, "output_interval 1 (the break is timed step by step)")?;
            let (a, b) = (&case.spheres[0], &case.spheres[1]);
            need(a.blocked == BlockedDofs::ALL && a.velocity == [0.0; 3], "sphere 0 fixed (blocked xyzXYZ, at rest)")?;
            need(b.blocked == BlockedDofs::ALL, "sphere 1 driven (blocked xyzXYZ, with a velocity)")?;
            let d = v(b.pos) - v(a.pos);
            need(
                d.cross(&v(b.velocity)).norm() <= 1e-12 * d.norm() * v(b.velocity).norm()
                    && d.dot(&v(b.velocity)) > 0.0,
                "sphere 1 moving away along the line of centres",
            )?;
            need(
                (d.norm() - a.radius - b.radius).abs() <= 1e-12 * d.norm(),
                "the spheres touching (a stress-free bond at zero overlap)",
            )
        }
        ClosedFormEntry::FrictionOnset { .. } => {
            need(case.bonds.method == BondMethod::None && !case.law.cohesion_on_new_contacts, "no bonds")?;
            driven_across(case)
        }
        ClosedFormEntry::BondedShearBreak { .. } => {
            need(
                case.bonds.method == BondMethod::DetectionFactor || case.bonds.pairs.len() == 1,
                "one bond between the two spheres",
            )?;
            driven_across(case)
        }
        ClosedFormEntry::StaticChain { .. } => {
            need(n >= 2 && case.gravity == [0.0; 3], "two spheres or more, no gravity")?;
            let chain: Vec<[usize; 2]> = (0..n - 1).map(|k| [k, k + 1]).collect();
            need(
                case.bonds.method == BondMethod::Explicit && case.bonds.pairs == chain,
                "bonds [k, k + 1] along the list",
            )?;
            let s0 = &case.spheres[0];
            need(s0.blocked == BlockedDofs::ALL, "sphere 0 fixed (blocked xyzXYZ)")?;
            let free_x = BlockedDofs::parse("yzXYZ").expect("valid letters");
            for (k, s) in case.spheres.iter().enumerate() {
                need(
                    s.pos[1] == s0.pos[1]
                        && s.pos[2] == s0.pos[2]
                        && s.velocity == [0.0; 3]
                        && s.angular_velocity == [0.0; 3],
                    "the spheres on one line along x, at rest",
                )?;
                need(k == 0 || s.blocked == free_x, "every sphere but the first free along x only (blocked yzXYZ)")?;
            }
            let last = n - 1;
            need(
                case.loads.len() == 1
                    && case.loads[0].body == last
                    && case.loads[0].force[0] != 0.0
                    && case.loads[0].force[1..] == [0.0, 0.0]
                    && case.loads[0].torque == [0.0; 3],
                "one force, along x, on the last sphere",
            )
        }
    }
}

/// The friction scenes: sphere 0 fixed, sphere 1 overlapping it and driven across the line of
/// centres (blocked, with a velocity), both without spin.
fn driven_across(case: &ResolvedCase) -> Result<(), String> {
    let need = |ok: bool, what: &str| if ok { Ok(()) } else { Err(what.to_string()) };
    need(case.spheres.len() == 2 && case.gravity == [0.0; 3], "two spheres, no gravity")?;
    need(case.output_interval == 1, "output_interval 1 (the onset is found step by step)")?;
    let (a, b) = (&case.spheres[0], &case.spheres[1]);
    need(a.blocked == BlockedDofs::ALL && a.velocity == [0.0; 3], "sphere 0 fixed (blocked xyzXYZ, at rest)")?;
    need(
        b.blocked == BlockedDofs::ALL && v(b.velocity).norm() > 0.0,
        "sphere 1 driven (blocked xyzXYZ, with a velocity)",
    )?;
    need(a.angular_velocity == [0.0; 3] && b.angular_velocity == [0.0; 3], "no spin")?;
    let d = v(b.pos) - v(a.pos);
    need(
        d.dot(&v(b.velocity)).abs() <= 1e-12 * d.norm() * v(b.velocity).norm(),
        "sphere 1 moving across the line of centres",
    )?;
    need(d.norm() < a.radius + b.radius, "the spheres overlapping (a normal force for friction)")
}
