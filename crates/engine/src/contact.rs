//! One interaction's pass through the loop: sphere–sphere geometry with incremental shear
//! (Ig2_Sphere_Sphere_ScGeom6D, docs/model.md 2), the pair physics and its cohesion
//! (Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, docs/model.md 3) and the cohesive-frictional law with the
//! optional moment law (Law2_ScGeom6D_CohFrictPhys_CohesionMoment, docs/model.md 4).

use crate::interactions::Slots;
use crate::lanes::{Lane, V3};
use crate::material::{CohFrictMaterial, PairCohesion, PairStiffness};
use crate::math::{Quat, Vec3};
use crate::scene::Kinematics;
use crate::settings::LawSettings;

/// The start-of-step state of the two bodies of one pair.
#[derive(Clone, Copy)]
pub struct PairState {
    pub x1: Vec3,
    pub x2: Vec3,
    pub v1: Vec3,
    pub v2: Vec3,
    pub w1: Vec3,
    pub w2: Vec3,
    pub q1: Quat,
    pub q2: Quat,
    pub r1: f64,
    pub r2: f64,
}

impl PairState {
    /// `orientations`: also the two orientations (else identity), which only a new contact's
    /// rotation reference and the moment law's twist and bending read.
    #[inline(always)]
    pub fn gather(b: &Kinematics<'_>, i1: usize, i2: usize, orientations: bool) -> Self {
        let (q1, q2) = if orientations { (b.ori[i1], b.ori[i2]) } else { (Quat::IDENTITY, Quat::IDENTITY) };
        PairState {
            x1: b.pos[i1],
            x2: b.pos[i2],
            v1: b.vel[i1],
            v2: b.vel[i2],
            w1: b.ang_vel[i1],
            w2: b.ang_vel[i2],
            q1,
            q2,
            r1: b.radius[i1],
            r2: b.radius[i2],
        }
    }
}

/// The distance test made for pairs that are not real yet (docs/model.md 1.2); equality passes.
#[inline]
pub fn within_detection(x1: Vec3, x2: Vec3, r1: f64, r2: f64, detection_factor: f64) -> bool {
    reach_gap(x1.into(), x2.into(), r1, r2, detection_factor) >= 0.0
}

/// `(factor (r1 + r2))^2 - |x2 - x1|^2`, at least 0 within detection reach (docs/model.md 1.2): for one
/// pair, or four in lanes (the physics pass's reach test).
#[inline(always)]
pub(crate) fn reach_gap<T: Lane>(x1: V3<T>, x2: V3<T>, r1: T, r2: T, detection_factor: T) -> T {
    let reach = detection_factor * (r1 + r2);
    let d = x2.sub(x1);
    reach * reach - d.dot(d)
}

/// Rotates a stored tangential vector to the new contact plane: two small-angle steps (docs/model.md 2.2).
#[inline]
pub fn rotate_to_new_plane(s: Vec3, ortho: Vec3, twist_axis: Vec3) -> Vec3 {
    rotated_to_new_plane(s.into(), ortho.into(), twist_axis.into()).into()
}

// The law's arithmetic, written once for one pair (`T = f64`: `apply_law`) and for four in lanes
// (`geometry4::law4`), so that the two are the same operations in the same order, bit for bit.
// What differs is only the control: one pair branches to the plastic slip, the break and the
// erasure; four lanes keep those that stay elastic, well inside the cap, and leave the others to
// `apply_law` (see `law4`). The planar law is these formulas with the out-of-plane terms left out
// (`planar::contact_force`; in lanes it measured slower, docs/notes/2026-12-18-planar-law-lanes.md).

/// `rotate_to_new_plane`, for one vector or four.
#[inline(always)]
pub(crate) fn rotated_to_new_plane<T: Lane>(s: V3<T>, ortho: V3<T>, twist_axis: V3<T>) -> V3<T> {
    let s = s.sub(s.cross(ortho));
    s.sub(s.cross(twist_axis))
}

/// The normal force's magnitude before the adhesion's cap (docs/model.md 4.2).
#[inline(always)]
pub(crate) fn trial_normal_force<T: Lane>(kn: T, un: T, unp: T) -> T {
    kn * (un - unp)
}

/// The trial shear force (docs/model.md 4.3): the stored one `s0` carried into the new contact plane,
/// less `ks` times the shear increment.
#[inline(always)]
pub(crate) fn trial_shear_force<T: Lane>(s0: V3<T>, inc: &Increment<T>, ks: T) -> V3<T> {
    rotated_to_new_plane(s0, inc.ortho_axis, inc.twist_axis).sub(inc.shear.scaled_by(ks))
}

/// A `ShearIncrement` of one pair or four.
#[derive(Clone, Copy)]
pub(crate) struct Increment<T> {
    pub(crate) shear: V3<T>,
    pub(crate) ortho_axis: V3<T>,
    pub(crate) twist_axis: V3<T>,
}

impl From<&ShearIncrement> for Increment<f64> {
    #[inline(always)]
    fn from(i: &ShearIncrement) -> Self {
        Increment { shear: i.shear.into(), ortho_axis: i.ortho_axis.into(), twist_axis: i.twist_axis.into() }
    }
}

/// The force on body 1 and the torques on bodies 1 and 2 of a contact at `cp` between centres
/// `x1` and `x2`, from its normal and shear forces (docs/model.md 4.4).
#[inline(always)]
pub(crate) fn contact_forces<T: Lane>(normal_force: V3<T>, s: V3<T>, cp: V3<T>, x1: V3<T>, x2: V3<T>) -> [V3<T>; 3] {
    let f = normal_force.neg().sub(s);
    [f, cp.sub(x1).cross(f), cp.sub(x2).cross(f).neg()]
}

/// A shear force whose square is below `INSIDE_CAP` times the cap's square (and the cap's square
/// above `CAP_SQUARED_MIN`) is inside the cap for certain: see `mohr_coulomb_cap`.
pub(crate) const INSIDE_CAP: f64 = 1.0 - 1e-12;
pub(crate) const CAP_SQUARED_MIN: f64 = 1e-290;

/// What the geometry hands the law within one step (ScGeom6D's shearIncrement, orthonormal_axis
/// and twist_axis). Nothing reads them across steps, so they are not stored per slot.
#[derive(Clone, Copy, Debug, Default)]
pub struct ShearIncrement {
    pub shear: Vec3,
    pub ortho_axis: Vec3,
    pub twist_axis: Vec3,
}

/// Updates the ScGeom6D fields of slot k. `track_rotations`: compute twist and bending.
#[inline(always)]
pub fn update_geometry(
    ix: &mut Slots<'_>,
    k: usize,
    p: &PairState,
    dt: f64,
    is_new: bool,
    track_rotations: bool,
) -> ShearIncrement {
    let d = p.x2 - p.x1;
    let l = d.norm();
    let n = d / l;
    let un = (p.r1 + p.r2) - l;
    // The slot's old values are read before its new ones are written (see `Leapfrog::run`).
    let n_old = ix.normal[k];
    ix.contact_point[k] = p.x1 + (p.r1 - 0.5 * un) * n;
    let mut inc = ShearIncrement::default();
    if !is_new {
        inc.ortho_axis = n_old.cross(n);
        inc.twist_axis = ((dt * 0.5) * n_old.dot(p.w1 + p.w2)) * n_old;
    }
    ix.normal[k] = n;
    ix.un[k] = un;

    inc.shear = shear_increment(p, n, un, dt);

    if is_new {
        reset_rotation_reference(ix, k, p);
    } else if track_rotations {
        let delta = ((p.q1 * ix.init_ori1[k].conj()) * (ix.init_ori2[k] * p.q2.conj())).normalized();
        let (theta, u) = delta.to_angle_axis();
        let twist = theta * u.dot(n);
        ix.twist[k] = twist;
        ix.bending[k] = theta * u - twist * n;
    }
    inc
}

/// The shear increment of a step (docs/model.md 2.3, with avoidGranularRatcheting) from the pair's
/// start-of-step state and the new normal and overlap.
#[inline(always)]
pub fn shear_increment(p: &PairState, n: Vec3, un: f64, dt: f64) -> Vec3 {
    let alpha = (p.r1 + p.r2) / (p.r1 + p.r2 - un);
    let mut vrel = ((p.v2 - p.v1) * alpha + p.w2.cross((-p.r2) * n)) - p.w1.cross(p.r1 * n);
    vrel = vrel - n.dot(vrel) * n;
    vrel * dt
}

fn reset_rotation_reference(ix: &mut Slots<'_>, k: usize, p: &PairState) {
    ix.init_ori1[k] = p.q1;
    ix.init_ori2[k] = p.q2;
    ix.twist[k] = 0.0;
    ix.bending[k] = Vec3::ZERO;
}

/// Creates the physics of a contact whose geometry succeeded for the first time.
pub fn create_physics(
    ix: &mut Slots<'_>,
    k: usize,
    ma: &CohFrictMaterial,
    mb: &CohFrictMaterial,
    p: &PairState,
    iter: u64,
) {
    write_fresh_physics(ix, k, &PairStiffness::combine(ma, p.r1, mb, p.r2), iter);
}

/// Slot k's physics as a fresh unbonded contact with stiffnesses `s`, made real at `iter`: no
/// cohesion (broken, fragile), no plastic state, no forces yet. Sphere-sphere and wall contacts
/// alike.
pub fn write_fresh_physics(ix: &mut Slots<'_>, k: usize, s: &PairStiffness, iter: u64) {
    ix.kn[k] = s.kn;
    ix.ks[k] = s.ks;
    ix.kr[k] = s.kr;
    ix.ktw[k] = s.ktw;
    ix.tan_friction[k] = s.tan_friction;
    ix.max_roll_pl[k] = s.max_roll_pl;
    ix.max_twist_pl[k] = s.max_twist_pl;
    ix.moment_rotation_law[k] = s.moment_rotation_law;
    ix.normal_adhesion[k] = 0.0;
    ix.shear_adhesion[k] = 0.0;
    ix.fragile[k] = true;
    ix.cohesion_broken[k] = true;
    ix.init_cohesion[k] = false;
    ix.cohesion_disables_friction[k] = false;
    ix.unp[k] = 0.0;
    ix.unp_max[k] = 0.0;
    ix.normal_force[k] = Vec3::ZERO;
    ix.shear_force[k] = Vec3::ZERO;
    ix.moment_twist[k] = Vec3::ZERO;
    ix.moment_bending[k] = Vec3::ZERO;
    ix.real[k] = true;
    ix.iter_made_real[k] = iter;
}

/// Makes slot k cohesive (docs/model.md 3.2). Stiffness, shear force, `unp` and overlap are kept.
pub fn assign_cohesion(ix: &mut Slots<'_>, k: usize, ma: &CohFrictMaterial, mb: &CohFrictMaterial, p: &PairState) {
    let c = PairCohesion::combine(ma, p.r1, mb, p.r2);
    ix.cohesion_broken[k] = false;
    ix.normal_adhesion[k] = c.normal_adhesion;
    ix.shear_adhesion[k] = c.shear_adhesion;
    ix.fragile[k] = c.fragile;
    reset_rotation_reference(ix, k, p);
}

/// What the law does to the two bodies of one contact. The caller adds these in container order,
/// each as its own sum, because that order fixes the rounding of every body's force:
/// `force[1] += force`, `torque[1] += torque1`, `force[2] += -force`, `torque[2] += torque2`,
/// then `torque[1] += -moment` and `torque[2] += moment`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForces {
    /// On body 1 (body 2 gets its negative).
    pub force: Vec3,
    pub torque1: Vec3,
    pub torque2: Vec3,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LawOutcome {
    /// The forces, and the moment law's moment (`-moment` on body 1, `+moment` on body 2).
    Keep(ContactForces, Option<Vec3>),
    /// The law erased the interaction (tension failure, or a non-cohesive contact opened).
    Erase,
}

/// Applies the contact law to slot k; returns the forces and torques for the two bodies.
#[inline(always)]
pub fn apply_law(
    ix: &mut Slots<'_>,
    k: usize,
    p: &PairState,
    inc: &ShearIncrement,
    dt: f64,
    law: &LawSettings,
) -> LawOutcome {
    let Some(fn_) = normal_law(ix, k) else {
        return LawOutcome::Erase;
    };
    let (n, cp) = (ix.normal[k], ix.contact_point[k]);
    let s: Vec3 = trial_shear_force::<f64>(ix.shear_force[k].into(), &inc.into(), ix.ks[k]).into();
    let (s, normal_force) = mohr_coulomb_cap(ix, k, fn_, fn_ * n, s, s.squared_norm());
    ix.shear_force[k] = s;
    ix.normal_force[k] = normal_force;

    let [f, t1, t2] = contact_forces::<f64>(normal_force.into(), s.into(), cp.into(), p.x1.into(), p.x2.into());
    let out = ContactForces { force: f.into(), torque1: t1.into(), torque2: t2.into() };
    let mut m = None;
    if ix.moment_rotation_law[k] && (!ix.cohesion_broken[k] || law.always_use_moment_law) {
        m = Some(moment(ix, k, p, inc, dt, law.use_incremental_form));
    }
    LawOutcome::Keep(out, m)
}

/// The normal part of the law (docs/model.md 4.2): the scalar normal force, or None when the
/// interaction is to be erased. (The shear force of a contact made in this step is zeroed for
/// its whole block before, by `contact_loop::reset_made_now`.)
#[inline(always)]
pub(crate) fn normal_law(ix: &mut Slots<'_>, k: usize) -> Option<f64> {
    let un = ix.un[k];
    let kn = ix.kn[k];
    let fn_ = trial_normal_force(kn, un, ix.unp[k]);
    let normal_adhesion = ix.normal_adhesion[k];
    if -fn_ > normal_adhesion {
        if ix.fragile[k] {
            return None;
        }
        ix.unp[k] = un + normal_adhesion / kn;
        if ix.unp_max[k] >= 0.0 && -ix.unp[k] > ix.unp_max[k] {
            return None;
        }
        return Some(-normal_adhesion);
    }
    Some(fn_)
}

/// The Mohr–Coulomb cap on the trial shear force `s` of squared norm `fs_squared` (docs/model.md 4.3): breaks the bond
/// when it is exceeded, and returns the shear and normal forces to keep.
#[inline(always)]
pub(crate) fn mohr_coulomb_cap(
    ix: &mut Slots<'_>,
    k: usize,
    fn_: f64,
    normal_force: Vec3,
    s: Vec3,
    fs_squared: f64,
) -> (Vec3, Vec3) {
    let tan = ix.tan_friction[k];
    let mut max_fs = ix.shear_adhesion[k];
    if !ix.cohesion_disables_friction[k] || max_fs == 0.0 {
        max_fs += fn_ * tan;
    }
    max_fs = f64::max(0.0, max_fs);
    // Most contacts are well inside the cap, and there the norm is not needed: when fs^2 is
    // below max_fs^2 (1 - 1e-12), the rounded sqrt(fs^2) is below max_fs for certain (the
    // margin exceeds the few ulps of rounding in m*m, the product and the root), so the decision
    // is YADE's without the square root. Near the cap, or for subnormal or NaN values, the norm
    // is taken and compared as YADE does.
    let m2 = max_fs * max_fs;
    if m2 > CAP_SQUARED_MIN && fs_squared < m2 * INSIDE_CAP {
        return (s, normal_force);
    }
    let fs = fs_squared.sqrt();
    // Not `fs <= max_fs`: a NaN force must take the same branch as in YADE.
    if !(fs > max_fs) {
        return (s, normal_force);
    }
    if ix.fragile[k] && !ix.cohesion_broken[k] {
        ix.cohesion_broken[k] = true;
        ix.normal_adhesion[k] = 0.0;
        ix.shear_adhesion[k] = 0.0;
        max_fs = f64::max(0.0, fn_ * tan);
    }
    (s * (max_fs / fs), if fn_ < 0.0 { Vec3::ZERO } else { normal_force })
}

/// The moment law (docs/model.md 4.5): stores and returns `moment_twist + moment_bending`.
fn moment(ix: &mut Slots<'_>, k: usize, p: &PairState, inc: &ShearIncrement, dt: f64, incremental: bool) -> Vec3 {
    let n = ix.normal[k];
    let (mut mt, mut mb);
    if incremental {
        let (ortho, ta) = (inc.ortho_axis, inc.twist_axis);
        let wr = p.w2 - p.w1;
        let wn = n.dot(wr);
        mb = rotate_to_new_plane(ix.moment_bending[k], ortho, ta) - ix.kr[k] * ((wr - wn * n) * dt);
        mt = rotate_to_new_plane(ix.moment_twist[k], ortho, ta) - ix.ktw[k] * ((wn * n) * dt);
    } else {
        mt = (ix.twist[k] * ix.ktw[k]) * n;
        mb = ix.bending[k] * ix.kr[k];
    }
    let fn_norm = ix.normal_force[k].norm();
    let roll = ix.max_roll_pl[k];
    if roll >= 0.0 {
        let cap = roll * fn_norm;
        let nb = mb.norm();
        if nb > cap {
            mb = mb * (cap / nb);
        }
    }
    let tw = ix.max_twist_pl[k];
    if tw >= 0.0 {
        let cap = tw * fn_norm;
        let nt = mt.norm();
        if nt > cap {
            mt = mt * (cap / nt);
        }
    }
    ix.moment_twist[k] = mt;
    ix.moment_bending[k] = mb;
    mt + mb
}

#[cfg(test)]
mod cap_shortcut_tests {
    use super::mohr_coulomb_cap;
    use crate::interactions::Interactions;
    use crate::math::Vec3;

    /// docs/model.md 4.3 as written, for an intact fragile bond with no friction: the norm, YADE's
    /// comparison; past the cap the bond breaks and the shear force is scaled to the friction cap
    /// max(0, Fn tan) = 0.
    fn spec_cap(max_fs: f64, s: Vec3, fn_: f64, normal_force: Vec3) -> (Vec3, Vec3, bool) {
        let fs = s.squared_norm().sqrt();
        if !(fs > max_fs) {
            return (s, normal_force, false);
        }
        (s * (0.0 / fs), if fn_ < 0.0 { Vec3::ZERO } else { normal_force }, true)
    }

    /// `mohr_coulomb_cap` itself, with its shortcut, against the rule of docs/model.md 4.3: for shear forces
    /// just under, at and over the cap, over 300 orders of magnitude, the same forces and the
    /// same decision to break, bit for bit. (With the margin's sign turned, `m2 * (1 + 1e-12)`,
    /// the shortcut keeps forces just over the cap and this test fails.)
    #[test]
    fn the_cap_decides_as_the_spec_does() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut ix = Interactions::default();
        let k = ix.push_potential(0, 1);
        let (mut kept, mut broken) = (0, 0);
        for _ in 0..200_000 {
            // A cohesive fragile bond: cap = adhesion (no normal force, no friction).
            let m = 10f64.powf(next() * 300.0 - 150.0);
            let (a, b) = (next() - 0.5, next() - 0.5);
            let dir = Vec3::new(a, b, next() - 0.5);
            let unit = dir * (1.0 / dir.squared_norm().sqrt());
            // Lengths just under, at and over the cap.
            let s = unit * (m * (1.0 + (next() - 0.5) * 4e-12));
            {
                let sl = ix.slots();
                sl.shear_adhesion[k] = m;
                sl.tan_friction[k] = 0.0;
                sl.fragile[k] = true;
                sl.cohesion_broken[k] = false;
                sl.cohesion_disables_friction[k] = false;
            }
            let nf = Vec3::new(0.0, 0.0, 0.0);
            let got = mohr_coulomb_cap(&mut ix.slots(), k, 0.0, nf, s, s.squared_norm());
            let want = spec_cap(m, s, 0.0, nf);
            assert_eq!(got.0.to_array().map(f64::to_bits), want.0.to_array().map(f64::to_bits), "m {m:e} s {s:?}");
            assert_eq!(ix.cohesion_broken[k], want.2, "m {m:e} s {s:?}");
            if want.2 {
                broken += 1;
            } else {
                kept += 1;
            }
        }
        assert!(kept > 10_000 && broken > 10_000, "both sides of the cap are tried: {kept} kept, {broken} broken");
    }
}
