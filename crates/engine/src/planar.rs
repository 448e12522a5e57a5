//! The contact pass of a planar scene: every centre in one plane z = const, no velocity along z,
//! no angular velocity about x or y. There the 3D formulas' out-of-plane components are zeros
//! (of either sign) and their in-plane components reduce exactly to the expressions below, with
//! the same operations in the same order; so a planar step gives the same in-plane numbers and
//! the same spins as the 3D one, bit for bit, for about half the arithmetic. Only the sign of a
//! zero out-of-plane component can differ, and nothing reads those.

use crate::contact::{self, ContactForces, LawOutcome, PairState, ShearIncrement};
use crate::interactions::Slots;
use crate::lanes::{Lane, Wide};
use crate::math::Vec3;
use crate::scene::{Bodies, Kinematics};

/// True when `bodies` are planar in the sense above. Only the start-of-step state matters (the
/// forces of a step come from it), so this is checked at the start of every step: a load or
/// gravity that pushes bodies out of the plane switches the next step to the 3D path.
pub fn is_planar(bodies: &Bodies) -> bool {
    if bodies.is_empty() {
        return false;
    }
    let z0 = bodies.pos[0].z;
    // Non-short-circuit `&` within chunks of bodies (a branch-free sweep, as it runs every
    // step), and a stop at the first chunk that is not planar (a 3D scene stops at once).
    let (x, v, w) = (&bodies.pos, &bodies.vel, &bodies.ang_vel);
    (0..bodies.len()).step_by(64).all(|start| {
        (start..(start + 64).min(bodies.len()))
            .fold(true, |planar, b| planar & (x[b].z == z0) & (v[b].z == 0.0) & (w[b].x == 0.0) & (w[b].y == 0.0))
    })
}

/// In-plane centres, velocities and spins of one pair (what the planar geometry reads): `f64`
/// for one pair, `F4` for four.
#[derive(Clone, Copy)]
struct PlanarPair<T> {
    x1: (T, T),
    x2: (T, T),
    v1: (T, T),
    v2: (T, T),
    w1: T,
    w2: T,
    r1: T,
    r2: T,
}

impl<T: Lane> PlanarPair<T> {
    /// Lane l is pair `(i1[l], i2[l])` (`f64`: the one pair `(i1(0), i2(0))`).
    #[inline(always)]
    fn gather(b: &Kinematics<'_>, i1: impl Fn(usize) -> usize, i2: impl Fn(usize) -> usize) -> Self {
        PlanarPair {
            x1: T::gather_xy(|l| &b.pos[i1(l)]),
            x2: T::gather_xy(|l| &b.pos[i2(l)]),
            v1: T::gather_xy(|l| &b.vel[i1(l)]),
            v2: T::gather_xy(|l| &b.vel[i2(l)]),
            w1: T::gather(|l| b.ang_vel[i1(l)].z),
            w2: T::gather(|l| b.ang_vel[i2(l)].z),
            r1: T::gather(|l| b.radius[i1(l)]),
            r2: T::gather(|l| b.radius[i2(l)]),
        }
    }
}

/// What Ig2 in the plane computes for a pair (docs/model.md 2): contact point and normal (in-plane), overlap,
/// and the increment for the law.
struct PlanarGeometry<T> {
    contact_point: (T, T),
    normal: (T, T),
    un: T,
    shear: (T, T),
    oz: T,
}

/// The planar geometry's formulas, written once for one pair and for four. `n_old`: the normal
/// before this step.
#[inline(always)]
fn planar_geometry<T: Lane>(p: &PlanarPair<T>, n_old: (T, T), dt: T) -> PlanarGeometry<T> {
    let (dx, dy) = (p.x2.0 - p.x1.0, p.x2.1 - p.x1.1);
    let l = (dx * dx + dy * dy).sqrt();
    let (nx, ny) = (dx / l, dy / l);
    let un = (p.r1 + p.r2) - l;
    let a = p.r1 - T::splat(0.5) * un;
    // n_old x n is along z; the twist axis is (dt/2 n_old.(w1+w2)) n_old = 0.
    let oz = n_old.0 * ny - n_old.1 * nx;
    let alpha = (p.r1 + p.r2) / (p.r1 + p.r2 - un);
    let (m1x, m1y) = (p.r1 * nx, p.r1 * ny);
    let (m2x, m2y) = ((-p.r2) * nx, (-p.r2) * ny);
    // ((v2 - v1) alpha + w2 x (-r2 n)) - w1 x (r1 n), in-plane components.
    let vx = ((p.v2.0 - p.v1.0) * alpha - p.w2 * m2y) + p.w1 * m1y;
    let vy = ((p.v2.1 - p.v1.1) * alpha + p.w2 * m2x) - p.w1 * m1x;
    let d = nx * vx + ny * vy;
    PlanarGeometry {
        contact_point: (p.x1.0 + a * nx, p.x1.1 + a * ny),
        normal: (nx, ny),
        un,
        shear: ((vx - d * nx) * dt, (vy - d * ny) * dt),
        oz,
    }
}

/// What the planar geometry hands the planar law: the in-plane shear increment and the z of the
/// orthonormal axis (every other component of a `ShearIncrement` is zero in a planar scene, and
/// the law reads none of them). A third of the size: fewer stores and loads per contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct PlanarIncrement {
    pub sx: f64,
    pub sy: f64,
    pub oz: f64,
}

impl From<ShearIncrement> for PlanarIncrement {
    fn from(i: ShearIncrement) -> Self {
        PlanarIncrement { sx: i.shear.x, sy: i.shear.y, oz: i.ortho_axis.z }
    }
}

/// Ig2 geometry in the plane (docs/model.md 2) of slot k, whose first body is at height `z1`.
#[inline(always)]
fn update_geometry(ix: &mut Slots<'_>, k: usize, p: &PlanarPair<f64>, z1: f64, dt: f64) -> PlanarIncrement {
    // The slot's old values are read before its new ones are written (see `Leapfrog::run`).
    let n_old = ix.normal[k];
    let g = planar_geometry(p, (n_old.x, n_old.y), dt);
    ix.contact_point[k] = Vec3::new(g.contact_point.0, g.contact_point.1, z1);
    ix.normal[k] = Vec3::new(g.normal.0, g.normal.1, 0.0);
    ix.un[k] = g.un;
    PlanarIncrement { sx: g.shear.0, sy: g.shear.1, oz: g.oz }
}

/// Law2 in the plane (docs/model.md 4, no moment law).
#[inline(always)]
fn apply_law(ix: &mut Slots<'_>, k: usize, x1: Vec3, x2: Vec3, inc: &PlanarIncrement) -> LawOutcome {
    match contact_force(ix, k, inc) {
        Some(f) => LawOutcome::Keep(forces_on_bodies(ix, k, x1, x2, f), None),
        None => LawOutcome::Erase,
    }
}

/// The law's part on slot k alone (docs/model.md 4.2, 4.3): its new shear and normal forces stored, and
/// the contact force on body 1 returned (in-plane); None when the slot is to be erased.
#[inline(always)]
pub fn contact_force(ix: &mut Slots<'_>, k: usize, inc: &PlanarIncrement) -> Option<(f64, f64)> {
    let fn_ = contact::normal_law(ix, k)?;
    let n = ix.normal[k];
    let (s0, oz) = (ix.shear_force[k], inc.oz);
    // s - s x ortho with ortho along z; the twist step changes nothing.
    let (sx, sy) = (s0.x - s0.y * oz, s0.y + s0.x * oz);
    let ks = ix.ks[k];
    let (sx, sy) = (sx - ks * inc.sx, sy - ks * inc.sy);
    let fs_squared = sx * sx + sy * sy;
    let nf = Vec3::new(fn_ * n.x, fn_ * n.y, 0.0);
    let (s, normal_force) = contact::mohr_coulomb_cap(ix, k, fn_, nf, Vec3::new(sx, sy, 0.0), fs_squared);
    ix.shear_force[k] = s;
    ix.normal_force[k] = normal_force;
    Some(((-normal_force.x) - s.x, (-normal_force.y) - s.y))
}

/// Slot k's contact force `(fx, fy)` (from `contact_force`) on its bodies, centred at `x1`
/// and `x2` (docs/model.md 4.4).
#[inline(always)]
pub fn forces_on_bodies(ix: &Slots<'_>, k: usize, x1: Vec3, x2: Vec3, (fx, fy): (f64, f64)) -> ContactForces {
    let cp = ix.contact_point[k];
    let t1 = (cp.x - x1.x) * fy - (cp.y - x1.y) * fx;
    let t2 = -((cp.x - x2.x) * fy - (cp.y - x2.y) * fx);
    ContactForces { force: Vec3::new(fx, fy, 0.0), torque1: Vec3::new(0.0, 0.0, t1), torque2: Vec3::new(0.0, 0.0, t2) }
}

/// Geometry of real slot k of a planar scene.
#[inline(always)]
pub fn geometry(ix: &mut Slots<'_>, k: usize, bodies: &Kinematics<'_>, dt: f64, fresh: bool) -> PlanarIncrement {
    let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
    if fresh {
        // The 3D path's fresh-contact bookkeeping (zero axes, rotation reference).
        let full = PairState::gather(bodies, i1, i2, true);
        contact::update_geometry(ix, k, &full, dt, true, false).into()
    } else {
        let p = PlanarPair::gather(bodies, |_| i1, |_| i2);
        update_geometry(ix, k, &p, bodies.pos[i1].z, dt)
    }
}

/// Law of real slot k (bodies `i1`, `i2`) of a planar scene without the moment law, after its
/// geometry.
#[inline(always)]
pub fn law(
    ix: &mut Slots<'_>,
    k: usize,
    bodies: &Kinematics<'_>,
    i1: usize,
    i2: usize,
    inc: &PlanarIncrement,
) -> LawOutcome {
    apply_law(ix, k, bodies.pos[i1], bodies.pos[i2], inc)
}

/// `geometry` of four real slots that are not fresh, `base + js[l]`, lane by lane the same
/// operations; each increment goes to `incs[js[l]]`. Without `STORE_Z` the out-of-plane parts
/// of the contact point and normal are left as they are: the caller knows they hold what would
/// be written (the last step was planar; see `StepContext::planar_z_kept`). That saves a load
/// and two stores a contact (measured: 5 of about 190 instructions, 1.7% of the 2D bench).
#[inline(always)]
pub fn geometry4<W: Wide, const STORE_Z: bool>(
    ix: &mut Slots<'_>,
    base: usize,
    js: [usize; 4],
    b: &Kinematics<'_>,
    dt: f64,
    incs: &mut [PlanarIncrement],
) {
    let (ks, i1, i2) = ix.four(base, js);
    let p = PlanarPair::<W>::gather(b, |l| i1[l], |l| i2[l]);
    let n_old = W::gather_xy(|l| &ix.normal[ks[l]]);
    let g = planar_geometry(&p, n_old, W::splat(dt));
    let (cx, cy) = (g.contact_point.0.to_lanes(), g.contact_point.1.to_lanes());
    let (nx, ny, un) = (g.normal.0.to_lanes(), g.normal.1.to_lanes(), g.un.to_lanes());
    let (sx, sy, oz) = (g.shear.0.to_lanes(), g.shear.1.to_lanes(), g.oz.to_lanes());
    for l in 0..4 {
        let k = ks[l];
        if STORE_Z {
            ix.contact_point[k] = Vec3::new(cx[l], cy[l], b.pos[i1[l]].z);
            ix.normal[k] = Vec3::new(nx[l], ny[l], 0.0);
        } else {
            (ix.contact_point[k].x, ix.contact_point[k].y) = (cx[l], cy[l]);
            (ix.normal[k].x, ix.normal[k].y) = (nx[l], ny[l]);
        }
        ix.un[k] = un[l];
        incs[js[l]] = PlanarIncrement { sx: sx[l], sy: sy[l], oz: oz[l] };
    }
}
