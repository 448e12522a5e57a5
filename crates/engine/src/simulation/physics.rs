//! The physics functor (Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, docs/model.md 3): a pair's stiffnesses,
//! friction and bond strengths, made when a pair first comes within reach or is bonded, with the
//! one-iteration setCohesionNow latch. Its own pass when the latch counts calls in order or on
//! one thread; on several otherwise, each thread's over its range of slots, before its contacts.

use super::contact_loop::{mask_of, set_bits, take4};
use super::Simulation;
use crate::contact::{self, PairState};
use crate::interactions::Slots;
use crate::lanes::{Wide, V3};
use crate::material::CohFrictMaterial;
use crate::scene::Kinematics;
use crate::settings::LawSettings;
use crate::wall::{self, WallStiffness, WallView};

/// The materials, and which one each body is made of.
#[derive(Clone, Copy)]
pub(super) struct Materials<'a> {
    pub(super) all: &'a [CohFrictMaterial],
    pub(super) of_body: &'a [usize],
}

/// The one-iteration latch of Ip2.setCohesionNow (docs/model.md 3.2), evaluated at each physics call.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct CohesionLatch {
    pub(super) set: bool,
    /// The iteration of its first call.
    pub(super) iter: Option<u64>,
}

impl CohesionLatch {
    pub(super) fn active(&mut self, now: u64) -> bool {
        if !self.set {
            return false;
        }
        match self.iter {
            None => {
                self.iter = Some(now);
                true
            }
            Some(i) if i == now => true,
            Some(_) => {
                *self = CohesionLatch::default();
                false
            }
        }
    }
}

/// What the physics of one step reads besides the slots.
pub(super) struct SlotPhysics<'a> {
    pub(super) bodies: &'a Kinematics<'a>,
    pub(super) materials: &'a Materials<'a>,
    pub(super) iter: u64,
    pub(super) law: &'a LawSettings,
    pub(super) detection_factor: f64,
    pub(super) walls: WallView<'a>,
    /// Every centre in one plane z = const (as in a planar step): then the reach test leaves
    /// out z, whose square is +0 there (same bits: see `out_of_reach`).
    pub(super) planar: bool,
}

impl SlotPhysics<'_> {
    /// Ip2 on the slots of `range` that need it, in container order: potential pairs within
    /// detection distance (docs/model.md 1.2) get their physics and bonds to assign their cohesion (with
    /// `all`, every real pair is visited). `cohesion_now` is asked at each call, as the
    /// setCohesionNow latch needs; `made_real(k)` is told of each pair made real.
    #[inline(always)]
    pub(super) fn block<W: Wide>(
        &self,
        ix: &mut Slots<'_>,
        range: std::ops::Range<usize>,
        all: bool,
        cohesion_now: impl FnMut() -> bool,
        made_real: impl FnMut(usize),
    ) {
        if range.is_empty() {
            return;
        }
        let (real, bond) = (mask_of(&ix.real[range.clone()]), mask_of(&ix.init_cohesion[range.clone()]));
        let in_range = u64::MAX >> (64 - range.len());
        let walls = self.walls.mask(&ix.id1[range.clone()]);
        let visit = if all {
            in_range
        } else {
            // The potential sphere pairs out of reach have nothing to do: drop them here, four
            // distance tests at a time (`visit` would make the same test, one at a time).
            let candidates = !real & !walls & in_range;
            let out_of_reach = if self.planar {
                self.out_of_reach::<W, true>(ix, range.start, candidates)
            } else {
                self.out_of_reach::<W, false>(ix, range.start, candidates)
            };
            (!real | bond) & in_range & !out_of_reach
        };
        // One loop without a wall test for the blocks without a wall slot (all of them in a
        // scene without walls), one with it.
        if walls == 0 {
            self.visit::<false>(ix, range.start, visit, 0, cohesion_now, made_real);
        } else {
            self.visit::<true>(ix, range.start, visit, walls, cohesion_now, made_real);
        }
    }

    /// The slots `start + j` among `candidates` whose pair is beyond detection reach (not
    /// `contact::within_detection`: its `reach_gap` in lanes), four at a time; the last few are
    /// left in (`visit` tests them).
    #[inline(always)]
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x >= 0)` is true for a NaN, as it must be
    fn out_of_reach<W: Wide, const PLANAR: bool>(&self, ix: &Slots<'_>, start: usize, mut candidates: u64) -> u64 {
        // The radii cut to the centres' length: one index check then serves both (see
        // `Kinematics::same_lengths`, which does not reach here through `self`).
        let x = self.bodies.pos;
        let r = &self.bodies.radius[..x.len()];
        let mut out = 0;
        while candidates.count_ones() >= 4 {
            let before = candidates;
            let js = take4(&mut candidates);
            let (_, i1, i2) = ix.four(start, js);
            let (r1, r2) = (W::gather(|l| r[i1[l]]), W::gather(|l| r[i2[l]]));
            let factor = W::splat(self.detection_factor);
            let gap = if PLANAR {
                // `reach_gap` in the plane: its x*x + (y*y + z*z) with z*z = +0 is x*x + y*y.
                let ((x1, y1), (x2, y2)) = (W::gather_xy(|l| &x[i1[l]]), W::gather_xy(|l| &x[i2[l]]));
                let reach = factor * (r1 + r2);
                let (dx, dy) = (x2 - x1, y2 - y1);
                reach * reach - (dx * dx + dy * dy)
            } else {
                let (x1, x2) = (V3::<W>::gather(|l| &x[i1[l]]), V3::<W>::gather(|l| &x[i2[l]]));
                contact::reach_gap(x1, x2, r1, r2, factor)
            };
            // Lane l beyond reach: not `0 <= gap` (a NaN gap is beyond too). All four lanes or
            // none, as most groups are, are the group's bits as they stand.
            let beyond = 0xf & !W::splat(0.0).le_mask(gap);
            out |= match beyond {
                0xf => before & !candidates,
                0 => 0,
                _ => (0..4).fold(0, |m, l| m | ((beyond >> l & 1) as u64) << js[l]),
            };
        }
        out
    }

    /// `block`'s visit of the slots `start + j` for the bits j of `visit`; `walls`, the wall
    /// slots among them, only `WALLS`.
    #[inline(always)]
    pub(super) fn visit<const WALLS: bool>(
        &self,
        ix: &mut Slots<'_>,
        start: usize,
        visit: u64,
        walls: u64,
        mut cohesion_now: impl FnMut() -> bool,
        mut made_real: impl FnMut(usize),
    ) {
        let (x, r) = (self.bodies.pos, self.bodies.radius);
        for j in set_bits(visit) {
            let k = start + j;
            if WALLS && walls & (1 << j) != 0 {
                // Ip2_FrictMat_FrictMat_FrictPhys: only once, and not part of the
                // setCohesionNow latch.
                if !ix.real[k] && self.wall_physics(ix, k) {
                    made_real(k);
                }
                continue;
            }
            let was_real = ix.real[k];
            let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
            if !was_real && !contact::within_detection(x[i1], x[i2], r[i1], r[i2], self.detection_factor) {
                continue;
            }
            let p = PairState::gather(self.bodies, i1, i2, true);
            pair_physics(ix, k, self.materials, &p, self.iter, self.law, cohesion_now(), was_real);
            if !was_real {
                made_real(k);
            }
        }
    }
}

impl SlotPhysics<'_> {
    /// Wall slot k, not real: the distance test of Ig2_Wall_Sphere_ScGeom, then the FrictPhys.
    /// A wall–wall pair has no geometry functor and stays potential. Returns whether it became
    /// real.
    #[inline(never)]
    pub(super) fn wall_physics(&self, ix: &mut Slots<'_>, k: usize) -> bool {
        let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
        let walls = &self.walls;
        if i2 >= walls.first {
            return false;
        }
        let w = i1 - walls.first;
        let r = self.bodies.radius[i2];
        if !wall::within_reach(walls.pos[w], walls.axis[w], self.bodies.pos[i2], r) {
            return false;
        }
        let sphere = &self.materials.all[self.materials.of_body[i2]];
        wall::create_physics(ix, k, &WallStiffness::combine(&walls.material[w], sphere, r), self.iter);
        true
    }
}

/// Ip2 on slot k (docs/model.md 3): physics for a contact made now, cohesion where asked.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn pair_physics(
    ix: &mut Slots<'_>,
    k: usize,
    m: &Materials<'_>,
    p: &PairState,
    iter: u64,
    law: &LawSettings,
    cohesion_now: bool,
    was_real: bool,
) {
    let (i1, i2) = (ix.id1[k] as usize, ix.id2[k] as usize);
    let (ma, mb) = (&m.all[m.of_body[i1]], &m.all[m.of_body[i2]]);
    let cohesive = ma.is_cohesive && mb.is_cohesive;
    if !was_real {
        contact::create_physics(ix, k, ma, mb, p, iter);
        if (law.cohesion_on_new_contacts || cohesion_now) && cohesive {
            contact::assign_cohesion(ix, k, ma, mb, p);
        }
    } else if (cohesion_now && cohesive) || ix.init_cohesion[k] {
        contact::assign_cohesion(ix, k, ma, mb, p);
        ix.init_cohesion[k] = false;
    }
}

crate::isa::two_isa_copies! {
    pub(super) fn physics_pass_copies(sim: &mut Simulation, planar: bool) -> () = Simulation::physics_pass_here with lanes;
}

crate::isa::two_isa_copies! {
    /// On several threads, without the setCohesionNow latch: the physics of one thread's range
    /// of slots (`fresh`, its flags, set for the slots made real), before its contacts.
    pub(super) fn physics_of_range(p: &SlotPhysics<'_>, ix: &mut Slots<'_>, fresh: &mut [bool]) -> () = physics_of_range_here with lanes;
}

#[inline(always)]
fn physics_of_range_here<W: Wide>(p: &SlotPhysics<'_>, ix: &mut Slots<'_>, fresh: &mut [bool]) {
    fresh.fill(false);
    p.each_block::<W>(ix, false, || false, |k| fresh[k] = true);
}

impl SlotPhysics<'_> {
    /// `block` on every block of 64 slots of `ix`, in container order.
    #[inline(always)]
    fn each_block<W: Wide>(
        &self,
        ix: &mut Slots<'_>,
        all: bool,
        mut cohesion_now: impl FnMut() -> bool,
        mut made_real: impl FnMut(usize),
    ) {
        for start in (0..ix.len()).step_by(64) {
            let end = (start + 64).min(ix.len());
            self.block::<W>(ix, start..end, all, &mut cohesion_now, &mut made_real);
        }
    }
}

impl Simulation {
    pub(super) fn physics_functor(&mut self, k: usize, p: &PairState, was_real: bool) {
        let cohesion_now = self.cohesion_now.active(self.iter);
        let m = Materials { all: &self.materials, of_body: &self.bodies.material };
        pair_physics(&mut self.interactions.slots(), k, &m, p, self.iter, &self.settings.law, cohesion_now, was_real);
    }

    /// Pass 1, in container order: potential pairs that come within reach get their physics, and
    /// bonds are assigned where asked. Rare after the first step; the setCohesionNow latch counts
    /// these calls, so they stay sequential.
    pub(super) fn physics_pass(&mut self, planar: bool) {
        physics_pass_copies(self, planar);
    }

    #[inline(always)]
    fn physics_pass_here<W: Wide>(&mut self, planar: bool) {
        let b = &self.bodies;
        let m = Materials { all: &self.materials, of_body: &b.material };
        let mut ix = self.interactions.slots();
        let (latch, iter, fresh) = (&mut self.cohesion_now, self.iter, &mut self.scratch.fresh);
        let all = latch.set;
        let kinematics = b.kinematics();
        let visit = SlotPhysics {
            bodies: &kinematics,
            materials: &m,
            iter,
            law: &self.settings.law,
            detection_factor: self.settings.detection_factor,
            walls: self.walls.view(),
            planar,
        };
        visit.each_block::<W>(&mut ix, all, || latch.active(iter), |k| fresh[k] = true);
    }
}
