//! The contact pass: geometry and law of every real slot of a range, with each contact's forces
//! added to its bodies (or left for `body_pass` on several threads).

use super::physics::physics_of_range;
use super::{
    Materials, SlotPhysics, StepContext, BOTH_ENDS, END1, END2, ERASED, EVENT, HAS_MOMENT, IDLE, KEPT, WAS_BOND,
};
use crate::contact::{self, ContactForces, LawOutcome, PairState, ShearIncrement};
use crate::interactions::Slots;
use crate::lanes::Wide;
use crate::math::Vec3;
use crate::planar::PlanarIncrement;
use crate::scene::{ForceSums, Kinematics};
use crate::wall;

/// Bit j set where `flags[j]` (at most 64) is true. Lists of slots made from such masks need
/// no branch per slot (potential slots sit at random among the real ones, and a branch on each
/// would be mispredicted about as often as one is met) and no store per slot.
#[inline(always)]
pub(super) fn mask_of(flags: &[bool]) -> u64 {
    debug_assert!(flags.len() <= 64);
    let mut chunks = flags.chunks_exact(16);
    let mut mask = 0;
    let mut at = 0;
    for c in &mut chunks {
        mask |= (sixteen_bits(c.try_into().expect("a chunk of 16")) as u64) << at;
        at += 16;
    }
    for (j, &f) in chunks.remainder().iter().enumerate() {
        mask |= (f as u64) << (at + j);
    }
    mask
}

/// Bit i set where `c[i]`. On x86-64 one byte move mask: (Measured, 2026-12-18: the eight-byte
/// multiply before it was vectorised by the compiler into some 127 instructions a mask, and
/// its five constants were kept in vector registers through the law loop, reloaded from the
/// stack for every contact.)
#[inline(always)]
fn sixteen_bits(c: &[bool; 16]) -> u32 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m128i, _mm_loadu_si128, _mm_movemask_epi8, _mm_slli_epi16};
        // SAFETY: SSE2 is part of x86-64; the 16 bytes read are `c`'s (a bool is one byte, 0
        // or 1, so bit 0 of byte i shifted to bit 7 is the byte's top bit, which the move
        // mask takes).
        unsafe { _mm_movemask_epi8(_mm_slli_epi16(_mm_loadu_si128(c.as_ptr() as *const __m128i), 7)) as u32 }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        c.iter().enumerate().fold(0, |m, (i, &f)| m | (f as u32) << i)
    }
}

#[cfg(test)]
mod mask_tests {
    /// Against the plain definition, for every length and pseudo-random flags.
    #[test]
    fn mask_of_sets_bit_j_for_flag_j() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for len in 0..=64 {
            for _ in 0..50 {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                let flags: Vec<bool> = (0..len).map(|j| x >> j & 1 != 0).collect();
                let want = flags.iter().enumerate().fold(0u64, |m, (j, &f)| m | (f as u64) << j);
                assert_eq!(super::mask_of(&flags), want, "len {len}");
            }
        }
    }
}

/// Bit j set where `values[j] == v` (at most 64 of them).
#[inline(always)]
fn equal_mask(values: &[u64], v: u64) -> u64 {
    // Compared into bytes first: a loop the compiler makes four compares wide.
    let mut flags = [false; 64];
    for (f, &x) in flags.iter_mut().zip(values) {
        *f = x == v;
    }
    mask_of(&flags[..values.len()])
}

/// docs/model.md 4.1: the shear force of a sphere pair made real in this step is zeroed before its
/// law. Done here for the slots `base + j` of the bits of `made_now` (a block's, before its
/// geometry and laws; none in most blocks), so that the law of every slot has no test of its
/// own (measured: 4 instructions a contact of about 200). For a pair Ip2 just made the shear
/// force is zero already; this matters for pairs loaded as made in this step, as at step 0.
#[inline(always)]
fn reset_made_now(ix: &mut Slots<'_>, base: usize, made_now: u64) {
    for j in set_bits(made_now) {
        ix.shear_force[base + j] = Vec3::ZERO;
    }
}

/// The positions of the set bits of `mask`, lowest first.
#[inline(always)]
pub(super) fn set_bits(mut mask: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        // Of a non-zero mask: then the optimiser knows each position is below 64, and a full
        // block's index needs no check.
        let j = std::num::NonZeroU64::new(mask)?.trailing_zeros() as usize;
        mask &= mask - 1;
        Some(j)
    })
}

/// Adds one kept contact's terms to the ends of `ends` (`END1`, `END2`), which `to` must own, in
/// the order of the single-pass loop (see `ContactForces`).
///
/// (Measured and not kept, same bits, 2026-12-18: the sums gathered per body from a slot column
/// through per-body slot lists in container order, 5% slower on the 2D bench; the sums as one
/// 64-byte record per body, added as whole vectors, no faster in 2D or 3D.)
#[inline(always)]
pub(super) fn add_ends(
    to: &mut ForceSums<'_>,
    i1: usize,
    i2: usize,
    f: &ContactForces,
    moment: Option<Vec3>,
    ends: u8,
) {
    let first = to.first;
    if ends & END1 != 0 {
        to.force[i1 - first] += f.force;
        to.torque[i1 - first] += f.torque1;
    }
    if ends & END2 != 0 {
        to.force[i2 - first] += -f.force;
        to.torque[i2 - first] += f.torque2;
    }
    if let Some(m) = moment {
        if ends & END1 != 0 {
            to.torque[i1 - first] += -m;
        }
        if ends & END2 != 0 {
            to.torque[i2 - first] += m;
        }
    }
}

/// `add_ends` for a planar contact (no moment law): its force has no z and its torques only z,
/// so only those components are added; adding the others would leave them the +0 they are
/// (the sums start at +0, and +0 + (-0) is +0).
#[inline(always)]
pub(super) fn add_ends_planar(to: &mut ForceSums<'_>, i1: usize, i2: usize, f: &ContactForces, ends: u8) {
    let first = to.first;
    if ends & END1 != 0 {
        let (s, t) = (&mut to.force[i1 - first], &mut to.torque[i1 - first].z);
        (s.x, s.y, *t) = (s.x + f.force.x, s.y + f.force.y, *t + f.torque1.z);
    }
    if ends & END2 != 0 {
        let (s, t) = (&mut to.force[i2 - first], &mut to.torque[i2 - first].z);
        (s.x, s.y, *t) = (s.x + -f.force.x, s.y + -f.force.y, *t + f.torque2.z);
    }
}

/// A kept contact with a deferred end (see `DeferredShares`): its forces, for the bodies' pass
/// (and the walls' sums). Each thread lists its own in container order, so the bodies' pass reads
/// them in order; left in a slot column instead, they were gathered from it at random (14% of
/// the real slots of compression-2d-dmin0.25 past its peak on two threads).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct LeftShare {
    pub(super) i1: u32,
    pub(super) i2: u32,
    /// The deferred ends (`END1`, `END2`), with `HAS_MOMENT` when `moment` is the moment law's.
    pub(super) ends: u8,
    pub(super) forces: ContactForces,
    pub(super) moment: Vec3,
}

/// One range of slots for the contact pass, with the same range of the step's scratch.
pub(super) struct ContactWork<'a> {
    pub(super) ix: Slots<'a>,
    /// The slots made real in this step (by the physics pass, or by `contact_pass` itself on
    /// several threads).
    pub(super) fresh: &'a mut [bool],
    /// On several threads, see `DeferredShares::deferred`; empty on one.
    pub(super) deferred: &'a [u8],
    pub(super) outcome: &'a mut [u8],
    /// On several threads, the thread's list of the contacts with a deferred end; None on one.
    /// (A split's halves have none: the caller gives each part its own.)
    pub(super) left: Option<&'a mut Vec<LeftShare>>,
}

impl<'a> ContactWork<'a> {
    /// Slots `start..start + len` (indices from 0), with the same range of `deferred` where
    /// there is one (on one thread it is empty), and the same list.
    #[inline(always)]
    fn sub(&mut self, start: usize, len: usize) -> ContactWork<'_> {
        let d = if self.deferred.is_empty() { 0..0 } else { start..start + len };
        ContactWork {
            ix: self.ix.sub(start, len),
            fresh: &mut self.fresh[start..start + len],
            deferred: &self.deferred[d],
            outcome: &mut self.outcome[start..start + len],
            left: self.left.as_deref_mut(),
        }
    }

    /// Lists a kept contact's forces for its deferred `ends` (`moment`: the moment law's).
    #[inline(always)]
    fn leave(&mut self, i1: usize, i2: usize, ends: u8, forces: ContactForces, moment: Option<Vec3>) {
        let left = self.left.as_deref_mut().expect("a threads' range has its list of deferred shares");
        let has = if moment.is_some() { HAS_MOMENT } else { 0 };
        left.push(LeftShare {
            i1: i1 as u32,
            i2: i2 as u32,
            ends: ends | has,
            forces,
            moment: moment.unwrap_or_default(),
        });
    }

    pub(super) fn split_at(self, mid: usize) -> (Self, Self) {
        let (ix1, ix2) = self.ix.split_at(mid);
        let (f1, f2) = self.fresh.split_at_mut(mid);
        let (d1, d2) = self.deferred.split_at(mid);
        let (o1, o2) = self.outcome.split_at_mut(mid);
        (
            ContactWork { ix: ix1, fresh: f1, deferred: d1, outcome: o1, left: None },
            ContactWork { ix: ix2, fresh: f2, deferred: d2, outcome: o2, left: None },
        )
    }
}

/// Pass 2: geometry and law of every real slot of the range. Independent per slot. Geometry of a
/// block of slots first, then their law: shorter independent chains that the CPU can overlap
/// (square roots and divisions have long latencies).
///
/// Each contact's forces go onto the bodies of `sums` at once, in container order: on one
/// thread all of them; on several, the ends that are not deferred (see `DeferredShares::deferred`),
/// while a contact with a deferred end is listed (`LeftShare`) for the bodies' pass.
/// Returns how many slots have an event for `record_events` (erased, or a bond broken in shear).
#[inline(never)]
/// `wall_sums`: on one thread the walls' sums (their shares are added at once); on several,
/// empty: a wall's share is deferred (listed, see `LeftShare`). Apart from `w`, whose view
/// of a block the compiler keeps in registers.
pub(super) fn contact_pass(
    w: &mut ContactWork<'_>,
    bodies: &Kinematics<'_>,
    sums: &mut ForceSums<'_>,
    wall_sums: &mut ForceSums<'_>,
    ctx: &StepContext,
) -> usize {
    // The physics first, where the pass makes it: its own sweep over the range, before the
    // range's contacts (each slot's physics reads only the start-of-step bodies and its own
    // slot, so any order gives the same numbers). Made block by block inside the contact loop,
    // it cost two threads' parts 0.08 ms a step together, against 0.03 ms for the same physics
    // in its own pass (compression-2d-dmin0.25 intact, 2026-12-25).
    if let Some((all, detection_factor)) = ctx.physics_here {
        let m = Materials { all, of_body: bodies.material };
        let physics = SlotPhysics {
            bodies,
            materials: &m,
            iter: ctx.iter,
            law: &ctx.law,
            detection_factor,
            walls: ctx.walls,
            planar: ctx.planar,
        };
        physics_of_range(&physics, &mut w.ix, w.fresh);
    }
    // One compiled loop per combination of the choices (`Loop`), so that no branch for an
    // unused stage sits in it. (An empty range may take either loop.) A scene without walls
    // takes loops that have no wall code at all.
    let threaded = !w.deferred.is_empty() || ctx.physics_here.is_some();
    let walls = !ctx.walls.pos.is_empty();
    macro_rules! dispatch {
        ($($p:literal $t:literal $w:literal),*) => {
            match (ctx.planar, threaded, walls) {
                $(($p, $t, $w) => contact_loop::<Loop<$p, $t, $w>>(w, bodies, sums, wall_sums, ctx),)*
            }
        };
    }
    dispatch!(
        true false false, true true false, false false false, false true false,
        true false true, true true true, false false true, false true true
    )
}

/// The contact loop's compile-time choices, one compiled loop per combination.
pub(super) trait LoopKind {
    /// A 2D layer: the planar geometry and law.
    const PLANAR: bool;
    /// On several threads: a contact with a deferred end is listed for the bodies' pass (`LeftShare`).
    const THREADED: bool;
    /// The scene has walls: wall slots have their own law and sums.
    const WALLS: bool;
}

/// The three choices as one type.
pub(super) struct Loop<const PLANAR: bool, const THREADED: bool, const WALLS: bool>;

impl<const P: bool, const T: bool, const W: bool> LoopKind for Loop<P, T, W> {
    const PLANAR: bool = P;
    const THREADED: bool = T;
    const WALLS: bool = W;
}

crate::isa::two_isa_copies! {
    fn contact_loop<K: LoopKind>(
        w: &mut ContactWork<'_>,
        bodies: &Kinematics<'_>,
        sums: &mut ForceSums<'_>,
        wall_sums: &mut ForceSums<'_>,
        ctx: &StepContext,
    ) -> usize = contact_loop_body with lanes;
}

#[inline(always)]
fn contact_loop_body<K: LoopKind, W: Wide>(
    w: &mut ContactWork<'_>,
    bodies: &Kinematics<'_>,
    sums: &mut ForceSums<'_>,
    wall_sums: &mut ForceSums<'_>,
    ctx: &StepContext,
) -> usize {
    // Every body column as long as the first: one index check per body read, not per column.
    let bodies = &bodies.same_lengths();
    let mut sums = sums.same_lengths();
    if !K::THREADED {
        // On one thread the sums are every body's, from body 0: then a body's check for its
        // centre serves its sums too, and no offset is subtracted.
        let n = bodies.pos.len();
        assert!(sums.first == 0 && sums.force.len() == n);
        sums = ForceSums { first: 0, force: &mut sums.force[..n], torque: &mut sums.torque[..n] };
    }
    let sums = &mut sums;
    let mut events = 0;
    let n = w.ix.len();
    let mut incs = Increments {
        full: [ShearIncrement::default(); BLOCK],
        planar: [PlanarIncrement::default(); BLOCK],
        laws: [ContactForces::default(); BLOCK],
        planar_forces: [(0.0, 0.0); BLOCK],
    };
    let mut block = |w: &mut ContactWork<'_>, base: usize, len: usize| {
        contact_block::<K, W>(w, base, len, bodies, sums, wall_sums, ctx, &mut incs)
    };
    // Every slot column cut to one length, so that each block's view of them is checked once,
    // not once per column; and the block a view of its own, a full one walked with its length a
    // constant: no index from its masks then needs a check (4-6% on one thread; on two, the
    // contact pass 22% cheaper than indexing each block from its start in the whole range,
    // same bits: compression-2d-dmin0.25 intact, 2026-12-25).
    let mut w = ContactWork {
        ix: w.ix.same_lengths(),
        fresh: &mut w.fresh[..n],
        deferred: if K::THREADED { &w.deferred[..n] } else { &[] },
        outcome: &mut w.outcome[..n],
        left: w.left.as_deref_mut(),
    };
    for start in (0..n).step_by(BLOCK) {
        let len = BLOCK.min(n - start);
        events += if len == BLOCK {
            block(&mut w.sub(start, BLOCK), 0, BLOCK)
        } else {
            block(&mut w.sub(start, len), 0, len)
        };
    }
    events
}

const BLOCK: usize = 64;

/// A block's geometry results for its law: the planar kernel's or the 3D one's; and the forces
/// of the slots whose law the 3D four-wide kernel already applied.
struct Increments {
    full: [ShearIncrement; BLOCK],
    planar: [PlanarIncrement; BLOCK],
    laws: [ContactForces; BLOCK],
    /// The planar contact forces, from the laws to the bodies (`planar_laws`).
    planar_forces: [(f64, f64); BLOCK],
}

/// Geometry, then law, of the real slots `base..base + len` of `w` (at most `BLOCK`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn contact_block<K: LoopKind, W: Wide>(
    w: &mut ContactWork<'_>,
    base: usize,
    len: usize,
    bodies: &Kinematics<'_>,
    sums: &mut ForceSums<'_>,
    wall_sums: &mut ForceSums<'_>,
    ctx: &StepContext,
    incs: &mut Increments,
) -> usize {
    let mut events = 0;
    // The block's real slots, and those made real in this step; the wall slots among them
    // (none in a scene without walls).
    let real = mask_of(&w.ix.real[base..base + len]);
    let fresh = mask_of(&w.fresh[base..base + len]);
    let walls = if K::WALLS { real & ctx.walls.mask(&w.ix.id1[base..base + len]) } else { 0 };
    let spheres = real & !walls;
    let made_now = spheres & equal_mask(&w.ix.iter_made_real[base..base + len], ctx.iter);
    reset_made_now(&mut w.ix, base, made_now);
    // Four at a time where it can; the rest (fresh ones, those whose twist and bending are
    // tracked, and up to three) one by one.
    let rotations =
        if !K::PLANAR && ctx.track_rotations { mask_of(&w.ix.moment_rotation_law[base..base + len]) } else { 0 };
    let mut rest = spheres & !fresh & !rotations;
    // The slots whose law is applied too (their forces in `incs.laws`).
    let mut law_done = 0u64;
    while rest.count_ones() >= 4 {
        let js = take4(&mut rest);
        if K::PLANAR {
            if ctx.planar_z_kept {
                crate::planar::geometry4::<W, false>(&mut w.ix, base, js, bodies, ctx.dt, &mut incs.planar);
            } else {
                crate::planar::geometry4::<W, true>(&mut w.ix, base, js, bodies, ctx.dt, &mut incs.planar);
            }
        } else {
            let done = crate::geometry4::geometry4::<W>(
                &mut w.ix,
                base,
                js,
                bodies,
                ctx.dt,
                ctx.iter,
                &mut incs.full,
                &mut incs.laws,
            );
            for (l, j) in js.into_iter().enumerate() {
                law_done |= ((done >> l & 1) as u64) << j;
            }
        }
    }
    let one_by_one = rest | (spheres & (fresh | rotations));
    for j in set_bits(one_by_one) {
        let k = base + j;
        let fresh = fresh & (1 << j) != 0;
        if K::PLANAR {
            incs.planar[j] = crate::planar::geometry(&mut w.ix, k, bodies, ctx.dt, fresh);
        } else {
            let (i1, i2) = (w.ix.id1[k] as usize, w.ix.id2[k] as usize);
            let rotations = !fresh && ctx.track_rotations && w.ix.moment_rotation_law[k];
            let p = PairState::gather(bodies, i1, i2, fresh || rotations);
            incs.full[j] = contact::update_geometry(&mut w.ix, k, &p, ctx.dt, fresh, rotations);
        }
    }
    w.outcome[base..base + len].fill(IDLE);
    // In 3D the law of the slots on its common path was applied in `geometry4` already
    // (`law_done`): its arithmetic (two rotations, two cross products) is worth the lanes there,
    // +6% on the 3D bench. In the plane it is not: the law four at a time, in lanes, measured
    // 5-8% slower, same bits (docs/notes/2026-12-18-planar-law-lanes.md).
    if K::PLANAR && walls == 0 {
        events += planar_laws::<K>(w, base, real, bodies, sums, incs);
    } else if walls == 0 {
        for j in set_bits(real) {
            events += sphere_law::<K>(w, base + j, j, bodies, sums, ctx, incs, law_done & (1 << j) != 0);
        }
    } else {
        events += mixed_laws::<K>(w, base, real, walls, bodies, sums, wall_sums, ctx, incs, fresh, law_done);
    }
    events
}

/// The laws of a planar block without wall slots (`real`, its real slots), and their forces
/// onto the bodies, as `finish` adds them. In two passes: every slot's law, then every kept
/// slot's forces, in container order. (One pass held too many columns for the registers: it
/// reloaded some fifteen column addresses from the stack for every contact.) Returns the count
/// of events, as `finish`.
#[inline(always)]
fn planar_laws<K: LoopKind>(
    w: &mut ContactWork<'_>,
    base: usize,
    real: u64,
    bodies: &Kinematics<'_>,
    sums: &mut ForceSums<'_>,
    incs: &mut Increments,
) -> usize {
    let (mut events, mut kept) = (0, 0u64);
    for j in set_bits(real) {
        let k = base + j;
        let was_bond = !w.ix.cohesion_broken[k];
        let erased = match crate::planar::contact_force(&mut w.ix, k, &incs.planar[j]) {
            Some(f) => {
                incs.planar_forces[j] = f;
                kept |= 1 << j;
                false
            }
            None => true,
        };
        // (The flags made only where they are stored: 2 instructions a contact fewer.)
        let event = is_event(erased, was_bond, || w.ix.cohesion_broken[k]);
        if event {
            let bond = if was_bond { WAS_BOND } else { 0 };
            w.outcome[k] = bond | if erased { ERASED } else { KEPT } | if event { EVENT } else { 0 };
        }
        events += event as usize;
    }
    for j in set_bits(kept) {
        let k = base + j;
        let (i1, i2) = (w.ix.id1[k] as usize, w.ix.id2[k] as usize);
        let f = crate::planar::forces_on_bodies(&w.ix, k, bodies.pos[i1], bodies.pos[i2], incs.planar_forces[j]);
        let deferred = if K::THREADED { w.deferred[k] } else { 0 };
        if deferred != BOTH_ENDS {
            add_ends_planar(sums, i1, i2, &f, BOTH_ENDS & !deferred);
        }
        if deferred != 0 {
            w.leave(i1, i2, deferred, f, None);
        }
    }
    events
}

/// The law of sphere slot `k` (block index `j`) after its geometry (or its forces, when `done`
/// already), and its forces.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sphere_law<K: LoopKind>(
    w: &mut ContactWork<'_>,
    k: usize,
    j: usize,
    bodies: &Kinematics<'_>,
    sums: &mut ForceSums<'_>,
    ctx: &StepContext,
    incs: &Increments,
    done: bool,
) -> usize {
    // The pair read once, for the law and the sums (read again after the law's stores, they
    // were loaded and checked a second time).
    let (i1, i2) = (w.ix.id1[k] as usize, w.ix.id2[k] as usize);
    let was_bond = if w.ix.cohesion_broken[k] { 0 } else { WAS_BOND };
    let outcome = if K::PLANAR {
        crate::planar::law(&mut w.ix, k, bodies, i1, i2, &incs.planar[j])
    } else if done {
        LawOutcome::Keep(incs.laws[j], None)
    } else {
        let p = PairState::gather(bodies, i1, i2, false);
        contact::apply_law(&mut w.ix, k, &p, &incs.full[j], ctx.dt, &ctx.law)
    };
    finish::<K>(w, k, i1, i2, was_bond, outcome, sums)
}

/// A block with wall slots (`walls`, real ones): their geometry, then every real slot's law in
/// container order, walls' and spheres' alike, so that each body's sum keeps that order.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn mixed_laws<K: LoopKind>(
    w: &mut ContactWork<'_>,
    base: usize,
    real: u64,
    walls: u64,
    bodies: &Kinematics<'_>,
    sums: &mut ForceSums<'_>,
    wall_sums: &mut ForceSums<'_>,
    ctx: &StepContext,
    incs: &mut Increments,
    fresh: u64,
    law_done: u64,
) -> usize {
    let wv = &ctx.walls;
    for j in set_bits(walls) {
        let k = base + j;
        let (i1, i2) = (w.ix.id1[k] as usize, w.ix.id2[k] as usize);
        let p = wv.pair(i1, i2, bodies);
        let iw = i1 - wv.first;
        incs.full[j] =
            wall::update_geometry(&mut w.ix, k, &p, wv.axis[iw], wv.sense[iw], ctx.dt, fresh & (1 << j) != 0);
    }
    let mut events = 0;
    for j in set_bits(real) {
        let k = base + j;
        if walls & (1 << j) == 0 {
            events += sphere_law::<K>(w, k, j, bodies, sums, ctx, incs, law_done & (1 << j) != 0);
            continue;
        }
        let i2 = w.ix.id2[k] as usize;
        let outcome = wall::apply_law(&mut w.ix, k, bodies.radius[i2], &incs.full[j]);
        events += finish_wall::<K>(w, k, outcome, sums, wall_sums);
    }
    events
}

/// Wall slot k's law outcome: `-F` and the torque onto the sphere (body 2, in `sums`), `F` and
/// the torque onto the wall (its sums on one thread; deferred on several). Returns 1 when
/// erased.
#[inline(always)]
fn finish_wall<K: LoopKind>(
    w: &mut ContactWork<'_>,
    k: usize,
    outcome: LawOutcome,
    sums: &mut ForceSums<'_>,
    wall_sums: &mut ForceSums<'_>,
) -> usize {
    let (i1, i2) = (w.ix.id1[k] as usize, w.ix.id2[k] as usize);
    w.outcome[k] = match outcome {
        LawOutcome::Keep(f, _) => {
            let deferred = if K::THREADED { w.deferred[k] } else { 0 };
            if deferred & END2 == 0 {
                if K::PLANAR {
                    add_ends_planar(sums, i1, i2, &f, END2);
                } else {
                    add_ends(sums, i1, i2, &f, None, END2);
                }
            }
            if deferred != 0 {
                w.leave(i1, i2, deferred, f, None);
            }
            if !K::THREADED {
                add_ends(wall_sums, i1, i2, &f, None, END1);
            }
            KEPT
        }
        LawOutcome::Erase => ERASED | EVENT,
    };
    (w.outcome[k] & ERASED != 0) as usize
}

/// The four lowest set bits of `mask`, removed from it (it has at least four).
#[inline(always)]
pub(super) fn take4(mask: &mut u64) -> [usize; 4] {
    let mut next = || {
        let j = mask.trailing_zeros() as usize;
        *mask &= *mask - 1;
        j
    };
    [next(), next(), next(), next()]
}

/// The rule of both law loops (`finish`, `planar_laws`): a slot its law erased (reset later),
/// or a bond its law broke in shear (`was_bond`, and its cohesion `broken` after the law), is an
/// event for `record_events`. (`broken` read only when it decides: read always, it cost 5
/// instructions a contact on the 2D bench.)
#[inline(always)]
fn is_event(erased: bool, was_bond: bool, broken: impl FnOnce() -> bool) -> bool {
    erased || (was_bond && broken())
}

/// Slot k's (bodies `i1`, `i2`) law outcome: its forces onto the bodies (or listed for the
/// deferred ends), its outcome flags (only for an event, see `LoopScratch::outcome`). Returns 1 for an event to record (erased, or a bond broken in shear).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn finish<K: LoopKind>(
    w: &mut ContactWork<'_>,
    k: usize,
    i1: usize,
    i2: usize,
    was_bond: u8,
    outcome: LawOutcome,
    sums: &mut ForceSums<'_>,
) -> usize {
    let flags = was_bond
        | match outcome {
            LawOutcome::Keep(f, moment) => {
                // (On one thread nothing is deferred.)
                let deferred = if K::THREADED { w.deferred[k] } else { 0 };
                if deferred != BOTH_ENDS {
                    if K::PLANAR {
                        add_ends_planar(sums, i1, i2, &f, BOTH_ENDS & !deferred);
                    } else {
                        add_ends(sums, i1, i2, &f, moment, BOTH_ENDS & !deferred);
                    }
                }
                if deferred != 0 {
                    w.leave(i1, i2, deferred, f, moment);
                }
                KEPT
            }
            LawOutcome::Erase => ERASED,
        };
    let event = is_event(flags & ERASED != 0, was_bond != 0, || w.ix.cohesion_broken[k]);
    if event {
        w.outcome[k] = flags | EVENT;
    }
    event as usize
}
