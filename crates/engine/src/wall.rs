//! Smooth rigid walls as loading platens: YADE's `utils.wall(position, axis, sense,
//! material=FrictMat(...))`, fixed, moving with a prescribed velocity, with `Bo1_Wall_Aabb`,
//! `Ig2_Wall_Sphere_ScGeom`, `Ip2_FrictMat_FrictMat_FrictPhys` and
//! `Law2_ScGeom_FrictPhys_CundallStrack` (docs/model.md 7; reference values in 10.8).
//!
//! # Layout
//! Walls are a small structure of arrays of their own ([`Walls`]), apart from the spheres'
//! [`Bodies`](crate::scene::Bodies), so that a sphere-only scene keeps its columns and loops as
//! they were. Their body ids follow the spheres' (`n_spheres + index`), as in a YADE script that
//! appends the walls after all spheres. A wall–sphere interaction lives in the same container
//! as the sphere pairs, in container order, with the wall as body 1 (YADE swaps the collider's
//! `(min, max)` at the first dispatch, for potential pairs as well as real ones; here the pair is
//! stored swapped from the start, which nothing before that dispatch can tell apart). The
//! contact pass finds a block's wall slots from their `id1` and takes a slower path only for a
//! block of 64 slots that has one, where every law runs in container order, walls' and
//! spheres' alike, so that the force sums stay in YADE's order (docs/model.md 1.4, 4.7); a scene without
//! walls runs loops compiled without any wall code. Each wall sums its reactions
//! (`O.forces.f(wall)`, the platen force of a loading test) in the same order: at once on one
//! thread, after the contact pass on several (`Simulation::force_on` reads them).
//!
//! # Geometry, physics, law (docs/model.md 7)
//! With `a` the wall axis and `dist = x_s[a] - x_w[a]`: a pair that is not real is skipped when
//! `|dist| > r`; `n = ±e_a` (for `sense = 0` the sign of `dist`, `-1` when `dist == 0`, as
//! measured; else `sense`); `cp` is the sphere centre with its `a` coordinate the wall's;
//! `un = r - |dist|`; both reference radii are the sphere's `r`, so the shear increment is that
//! of docs/model.md 2.3 with `r1 = r2 = r` and the wall's velocity. Physics: `kna = Ea r`, `knb = Eb r`,
//! `kn = 2 kna knb / (kna + knb)`, `ks` likewise from `kna nua` and `knb nub`, `tan(min(phi))`;
//! the sphere side reads its CohFrictMat's young, poisson and friction angle. Law: erased when
//! `un < 0`; `Fn = kn max(un, 0) n`; `s = rotate(s) - ks shearInc`, capped when
//! `|s|^2 > |Fn|^2 tan^2` by `sqrt(|Fn|^2 tan^2) / |s|`; `F = -Fn - s` onto the wall, `-F` onto
//! the sphere, and the torque `(r - un/2) n x F` onto both. No cohesion, no moment.
//!
//! # Collider (measured on YADE 2023.02a)
//! `Bo1_Wall_Aabb` bounds a wall by `±inf` in its two in-plane directions and by
//! `[pos - sweep, pos + sweep]` along its axis; walls have a sweep length and a reference
//! position like any body (a wall at rest gets sweep 0 from its second update on, a moving wall
//! triggers collider runs), but neither the Verlet distance (half the smallest *sphere* radius)
//! nor PWaveTimeStep looks at them. The initial full sort is libstdc++'s unstable `std::sort`
//! of the bounds array built by body id (`[min0, max0, min1, max1, ...]`), comparing
//! coordinates only (the same body's equal bounds: min first), see [`crate::stdsort`]: the
//! walls' `-inf` lower bounds tie, and which wall's pairs come first depends on it (for N
//! spheres in a row with the two walls last: the lower-id wall for N = 1..6 and N >= 12, the
//! other for N = 7..11). Two walls whose boxes overlap (not parallel) make a potential pair that
//! never becomes real (no geometry functor) and that the collider never erases; two parallel
//! walls never overlap along their axis. Later runs are the usual incremental ones (erase the
//! potential pairs whose boxes separated, insertion sort on x, y, z with appends on inversions),
//! which infinite bounds do not disturb.
//!
//! All of this was checked against YADE 2023.02a, bit for bit, on the scenes of
//! `tests/walls.rs` (their scripts and records are in `tests/fixtures/walls-*`).

use crate::contact::{rotate_to_new_plane, shear_increment, ContactForces, LawOutcome, PairState, ShearIncrement};
use crate::interactions::Slots;
use crate::material::{CohFrictMaterial, PairStiffness};
use crate::math::{Quat, Vec3};

/// YADE's FrictMat, as far as a wall contact reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FrictMaterial {
    pub young: f64,
    /// Used as the ratio ks/kn of this side, as in CohFrictMat.
    pub poisson: f64,
    /// Radians.
    pub friction_angle: f64,
}

impl Default for FrictMaterial {
    /// YADE's FrictMat defaults.
    fn default() -> Self {
        FrictMaterial { young: 1e9, poisson: 0.25, friction_angle: 0.5 }
    }
}

/// One wall, as `utils.wall(position, axis, sense, material)` with `state.vel = vel`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSpec {
    /// Its coordinate along `axis` (the other two coordinates are 0).
    pub position: f64,
    /// 0, 1 or 2 (x, y, z).
    pub axis: usize,
    /// -1, 0 or +1: the side its contacts push towards (0: both sides).
    pub sense: i8,
    /// Prescribed velocity (the wall is fixed: forces do not move it).
    pub vel: Vec3,
    pub material: FrictMaterial,
}

/// The walls of a scene, one entry per wall; wall `w` is body `first + w`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug, Default)]
pub struct Walls {
    /// Body id of the first wall (the number of spheres).
    pub first: usize,
    pub pos: Vec<Vec3>,
    pub vel: Vec<Vec3>,
    pub axis: Vec<usize>,
    pub sense: Vec<i8>,
    pub material: Vec<FrictMaterial>,
    /// The reactions of this step's contacts on each wall (YADE's `O.forces.f(id)`, `t(id)`).
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
}

impl Walls {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Appends a wall; returns its body id.
    pub fn push(&mut self, s: &WallSpec) -> usize {
        assert!(s.axis < 3, "wall axis {} (0, 1 or 2)", s.axis);
        assert!((-1..=1).contains(&s.sense), "wall sense {} (-1, 0 or 1)", s.sense);
        let mut pos = Vec3::ZERO;
        pos.set(s.axis, s.position);
        self.pos.push(pos);
        self.vel.push(s.vel);
        self.axis.push(s.axis);
        self.sense.push(s.sense);
        self.material.push(s.material);
        self.force.push(Vec3::ZERO);
        self.torque.push(Vec3::ZERO);
        self.first + self.len() - 1
    }

    /// Whether body `id` is a wall (ids of walls follow those of the spheres).
    #[inline(always)]
    pub fn is_wall(&self, id: usize) -> bool {
        id >= self.first
    }

    pub fn view(&self) -> WallView<'_> {
        WallView {
            first: self.first,
            pos: &self.pos,
            vel: &self.vel,
            axis: &self.axis,
            sense: &self.sense,
            material: &self.material,
        }
    }

    /// Every wall's contacts lie in the plane z = const of a planar scene: its axis is in the
    /// plane and it does not move out of it.
    pub fn in_plane(&self) -> bool {
        (0..self.len()).all(|w| self.axis[w] != 2 && self.vel[w].z == 0.0)
    }
}

/// What the contact pass reads of the walls.
#[derive(Clone, Copy)]
pub struct WallView<'a> {
    pub first: usize,
    pub pos: &'a [Vec3],
    pub vel: &'a [Vec3],
    pub axis: &'a [usize],
    pub sense: &'a [i8],
    pub material: &'a [FrictMaterial],
}

impl WallView<'_> {
    /// Bit j set where slot `j` of `id1` (at most 64 slots) has a wall as body 1.
    #[inline(always)]
    pub fn mask(&self, id1: &[u32]) -> u64 {
        if self.pos.is_empty() {
            return 0;
        }
        let first = self.first as u32;
        id1.iter().enumerate().fold(0u64, |m, (j, &i)| m | ((i >= first) as u64) << j)
    }

    /// The start-of-step state of wall `id` (body 1) and sphere `s` (body 2) as a pair, with
    /// both radii the sphere's (refR1 = refR2 = r).
    #[inline(always)]
    pub fn pair(&self, id: usize, s: usize, b: &crate::scene::Kinematics<'_>) -> PairState {
        let w = id - self.first;
        let r = b.radius[s];
        PairState {
            x1: self.pos[w],
            x2: b.pos[s],
            v1: self.vel[w],
            v2: b.vel[s],
            w1: Vec3::ZERO,
            w2: b.ang_vel[s],
            q1: Quat::IDENTITY,
            q2: Quat::IDENTITY,
            r1: r,
            r2: r,
        }
    }
}

/// The distance test of a pair that is not real yet: `|dist| > r` means no contact.
#[inline]
pub fn within_reach(wall_pos: Vec3, axis: usize, sphere_pos: Vec3, r: f64) -> bool {
    !((sphere_pos.get(axis) - wall_pos.get(axis)).abs() > r)
}

/// The FrictPhys of a wall (material `a`, body 1) and a sphere of radius `r` (material `b`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallStiffness {
    pub kn: f64,
    pub ks: f64,
    pub tan_friction: f64,
}

impl WallStiffness {
    pub fn combine(a: &FrictMaterial, b: &CohFrictMaterial, r: f64) -> Self {
        let (kna, knb) = (a.young * r, b.young * r);
        let (ksa, ksb) = (kna * a.poisson, knb * b.poisson);
        WallStiffness {
            kn: 2.0 * kna * knb / (kna + knb),
            ks: 2.0 * ksa * ksb / (ksa + ksb),
            tan_friction: a.friction_angle.min(b.friction_angle).tan(),
        }
    }
}

/// Ip2_FrictMat_FrictMat_FrictPhys on slot k, whose geometry succeeded for the first time: a
/// frictional, non-cohesive contact with no moment law.
pub fn create_physics(ix: &mut Slots<'_>, k: usize, s: &WallStiffness, iter: u64) {
    let frictional = PairStiffness {
        kn: s.kn,
        ks: s.ks,
        kr: 0.0,
        ktw: 0.0,
        tan_friction: s.tan_friction,
        max_roll_pl: 0.0,
        max_twist_pl: 0.0,
        moment_rotation_law: false,
    };
    crate::contact::write_fresh_physics(ix, k, &frictional, iter);
}

/// Ig2_Wall_Sphere_ScGeom on real slot k (wall `axis`, `sense`): normal, overlap and contact
/// point, and the increment for the law. `p` is the pair as `WallView::pair` makes it.
#[inline(always)]
pub fn update_geometry(
    ix: &mut Slots<'_>,
    k: usize,
    p: &PairState,
    axis: usize,
    sense: i8,
    dt: f64,
    is_new: bool,
) -> ShearIncrement {
    let dist = p.x2.get(axis) - p.x1.get(axis);
    let mut n = Vec3::ZERO;
    n.set(
        axis,
        if sense == 0 {
            if dist > 0.0 {
                1.0
            } else {
                -1.0
            }
        } else {
            sense as f64
        },
    );
    let un = p.r2 - dist.abs();
    let mut cp = p.x2;
    cp.set(axis, p.x1.get(axis));
    let n_old = ix.normal[k];
    let mut inc = ShearIncrement::default();
    if !is_new {
        inc.ortho_axis = n_old.cross(n);
        inc.twist_axis = ((dt * 0.5) * n_old.dot(p.w1 + p.w2)) * n_old;
    }
    ix.normal[k] = n;
    ix.un[k] = un;
    ix.contact_point[k] = cp;
    inc.shear = shear_increment(p, n, un, dt);
    inc
}

/// Law2_ScGeom_FrictPhys_CundallStrack on real slot k after its geometry, for a sphere of
/// radius `r`: the force onto the wall (body 1) and the torque, the same onto both bodies.
#[inline(always)]
pub fn apply_law(ix: &mut Slots<'_>, k: usize, r: f64, inc: &ShearIncrement) -> LawOutcome {
    let un = ix.un[k];
    if un < 0.0 {
        return LawOutcome::Erase;
    }
    let n = ix.normal[k];
    // std::max(un, 0): un itself unless it is below 0 (a -0 stays -0).
    let normal_force = (ix.kn[k] * if un < 0.0 { 0.0 } else { un }) * n;
    let s = rotate_to_new_plane(ix.shear_force[k], inc.ortho_axis, inc.twist_axis);
    let mut s = s - ix.ks[k] * inc.shear;
    let tan = ix.tan_friction[k];
    let max_fs = normal_force.squared_norm() * (tan * tan);
    if s.squared_norm() > max_fs {
        let ratio = max_fs.sqrt() / s.norm();
        s = s * ratio;
    }
    ix.shear_force[k] = s;
    ix.normal_force[k] = normal_force;
    let f = (-normal_force) - s;
    let t = (r - 0.5 * un) * n.cross(f);
    LawOutcome::Keep(ContactForces { force: f, torque1: t, torque2: t }, None)
}
