//! The multi-threaded part of a step: how slots and bodies are split between threads, and the
//! bodies' pass that adds the deferred contact forces and moves each thread's bodies.

use super::contact_loop::add_ends;
use super::{Simulation, END1, END2, HAS_MOMENT, KEPT};
use crate::contact::ContactForces;
use crate::integrate::{BodyRange, Leapfrog};
use crate::math::Vec3;
use crate::parallel::{run_parts, split_at_cuts};
use crate::scene::ForceSums;

/// The contact pass's deferred results of a multi-threaded step, to be added onto bodies in
/// container order.
pub(super) struct SlotForces<'a> {
    id1: &'a [u32],
    id2: &'a [u32],
    outcome: &'a [u8],
    deferred: &'a [u8],
    forces: &'a [ContactForces],
    moments: &'a [Vec3],
}

impl SlotForces<'_> {
    /// Adds the deferred shares of every kept contact of `slots` (in container order) to the
    /// bodies of `to`.
    fn add_to(&self, to: &mut ForceSums<'_>, slots: &[u32]) {
        for &k in slots {
            let k = k as usize;
            let o = self.outcome[k];
            if o & KEPT == 0 {
                continue;
            }
            let (i1, i2) = (self.id1[k] as usize, self.id2[k] as usize);
            let mine = if to.owns(i1) { END1 } else { 0 } | if to.owns(i2) { END2 } else { 0 };
            let moment = (o & HAS_MOMENT != 0).then(|| self.moments[k]);
            add_ends(to, i1, i2, &self.forces[k], moment, self.deferred[k] & mine);
        }
    }
}

impl Simulation {
    /// The bodies' part of a multi-threaded step, one range of bodies per thread: add the
    /// deferred contact terms in container order (after the contact pass's direct ones, which
    /// come earlier in that order), then the external loads, then move the bodies (with
    /// `integrate`). Returns whether a body left its collider margin.
    #[inline(never)]
    pub(super) fn body_pass(&mut self, integrate: Option<Leapfrog>) -> bool {
        let n = self.interactions.len();
        let sc = &self.scratch;
        let slots = SlotForces {
            id1: &self.interactions.id1,
            id2: &self.interactions.id2,
            outcome: &sc.outcome[..n],
            deferred: &sc.deferred[..n],
            forces: &sc.forces[..n],
            moments: &sc.moments[..n],
        };
        let (loads, collider) = (&self.loads, &self.collider);
        let ranges = split_at_cuts(BodyRange::all(&mut self.bodies), &sc.body_bounds, |r, m| r.split_at(m));
        let parts: Vec<_> = ranges.into_iter().zip(&sc.part_slots).collect();
        let moved = std::sync::atomic::AtomicBool::new(false);
        let _ = run_parts(parts, |(mut r, list)| {
            let mut sums = ForceSums { first: r.first, force: &mut *r.force, torque: &mut *r.torque };
            slots.add_to(&mut sums, list);
            for l in loads {
                if sums.owns(l.body) {
                    sums.force[l.body - sums.first] += l.force;
                    sums.torque[l.body - sums.first] += l.torque;
                }
            }
            if let Some(lf) = integrate {
                if lf.run(&mut r, collider) {
                    moved.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            }
        });
        moved.into_inner()
    }

    /// On several threads, after the contact pass: the walls' shares of the kept wall contacts,
    /// in container order.
    pub(super) fn add_wall_shares(&mut self) {
        let (ix, sc, walls) = (&self.interactions, &self.scratch, &mut self.walls);
        for &k in &sc.wall_slots {
            let k = k as usize;
            if sc.outcome[k] & KEPT != 0 {
                let w = ix.id1[k] as usize - walls.first;
                walls.force[w] += sc.forces[k].force;
                walls.torque[w] += sc.forces[k].torque1;
            }
        }
    }

    /// Remakes the threads' split of slots and bodies when the container changed (not every
    /// step: the real slots only drift between collider runs, and the split only balances the
    /// work; which shares are deferred depends on slot positions alone).
    pub(super) fn refresh_thread_split(&mut self) {
        let key = (self.collider.runs, self.interactions.len(), self.bodies.len(), self.threads);
        if self.scratch.split_for == Some(key) {
            return;
        }
        self.make_contact_bounds();
        self.make_deferred();
        self.scratch.split_for = Some(key);
    }

    /// Cuts the container into one range per thread, at `real_shares` of the real slots.
    fn make_contact_bounds(&mut self) {
        let threads = self.threads;
        let sc = &mut self.scratch;
        if sc.real_shares.len() != threads {
            sc.real_shares = vec![1.0 / threads as f64; threads];
        }
        let real = &self.interactions.real;
        let total = real.iter().filter(|r| **r).count() as f64;
        let b = &mut sc.contact_bounds;
        b.clear();
        let (mut seen, mut part, mut cut) = (0.0, 1, sc.real_shares[0] * total);
        for (k, r) in real.iter().enumerate() {
            if part < threads && seen >= cut {
                b.push(k);
                cut += sc.real_shares[part] * total;
                part += 1;
            }
            seen += *r as u8 as f64;
        }
        while b.len() < threads - 1 {
            b.push(real.len());
        }
    }

    /// Moves the contact ranges' cuts towards equal finishing times, from the times of the last
    /// `BALANCE_STEPS` steps (the work of a slot differs between kernels and between real and
    /// potential slots, and the thread started second starts later). The split only balances
    /// the work: the results do not depend on it.
    pub(super) fn balance_contact_ranges(&mut self, finished: &[f64]) {
        const BALANCE_STEPS: u32 = 32;
        let sc = &mut self.scratch;
        if sc.finish_times.len() != finished.len() {
            sc.finish_times = vec![0.0; finished.len()];
            sc.finish_steps = 0;
        }
        sc.finish_times.iter_mut().zip(finished).for_each(|(a, f)| *a += f);
        sc.finish_steps += 1;
        if sc.finish_steps < BALANCE_STEPS || sc.real_shares.len() != finished.len() {
            return;
        }
        let times = std::mem::take(&mut sc.finish_times);
        sc.finish_steps = 0;
        let (lo, hi) = times.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &t| (lo.min(t), hi.max(t)));
        if hi <= 0.0 || (hi - lo) / hi < 0.03 {
            return;
        }
        // Each range's speed (share per second) predicts the shares that finish together; move
        // half way there.
        let speeds: Vec<f64> = sc.real_shares.iter().zip(&times).map(|(s, t)| s / t.max(1e-12)).collect();
        let sum: f64 = speeds.iter().sum();
        for (s, v) in sc.real_shares.iter_mut().zip(&speeds) {
            *s = 0.5 * *s + 0.5 * v / sum;
        }
        sc.split_for = None;
    }

    /// Thread t computes contact range t and owns body range t (its sums and its integration).
    /// A body's shares of the slots before its first slot in another thread's range are added
    /// by the contact pass at once, in container order; the later ones in `body_pass`, in
    /// container order after them. Slots are appended in sweep order and bodies are numbered in
    /// space order, so most shares are of the first kind (a cache line that changes core costs
    /// ~220 ns here).
    fn make_deferred(&mut self) {
        let (nb, threads) = (self.bodies.len(), self.threads);
        let ix = &self.interactions;
        let sc = &mut self.scratch;
        sc.body_bounds.clear();
        sc.body_bounds.extend((1..threads).map(|t| nb * t / threads));
        let owner = |b: u32| sc.body_bounds.partition_point(|&cut| cut <= b as usize);
        let range_of = |k: usize| sc.contact_bounds.partition_point(|&cut| cut <= k);
        let mut foreign_from = vec![usize::MAX; nb];
        for k in 0..ix.len() {
            for b in [ix.id1[k], ix.id2[k]] {
                // (A wall's share is always deferred, see `wall_slots`.)
                if (b as usize) < nb && owner(b) != range_of(k) {
                    foreign_from[b as usize] = foreign_from[b as usize].min(k);
                }
            }
        }
        sc.deferred.clear();
        sc.wall_slots.clear();
        sc.part_slots.resize(threads, Vec::new());
        sc.part_slots.iter_mut().for_each(Vec::clear);
        for k in 0..ix.len() {
            let mut d = 0;
            for (end, b) in [(END1, ix.id1[k]), (END2, ix.id2[k])] {
                if b as usize >= nb {
                    d |= end;
                    if sc.wall_slots.last() != Some(&(k as u32)) {
                        sc.wall_slots.push(k as u32);
                    }
                } else if k >= foreign_from[b as usize] {
                    d |= end;
                    let list = &mut sc.part_slots[owner(b)];
                    if list.last() != Some(&(k as u32)) {
                        list.push(k as u32);
                    }
                }
            }
            sc.deferred.push(d);
        }
    }
}
