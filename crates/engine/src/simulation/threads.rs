//! The multi-threaded part of a step: how slots and bodies are split between threads, and the
//! bodies' pass that adds the deferred contact forces and moves each thread's bodies.

use super::contact_loop::{add_ends, LeftShare};
use super::{Simulation, END1, END2, HAS_MOMENT};
use crate::integrate::{BodyRange, Leapfrog};
use crate::parallel::{run_parts, split_at_cuts};
use crate::scene::ForceSums;

/// Adds the deferred shares of `lists` (in container order) that fall on the bodies of `to`.
fn add_left(to: &mut ForceSums<'_>, lists: &[Vec<LeftShare>]) {
    for s in lists.iter().flatten() {
        let (i1, i2) = (s.i1 as usize, s.i2 as usize);
        let mine = if to.owns(i1) { END1 } else { 0 } | if to.owns(i2) { END2 } else { 0 };
        let ends = s.ends & mine;
        if ends != 0 {
            let moment = (s.ends & HAS_MOMENT != 0).then_some(s.moment);
            add_ends(to, i1, i2, &s.forces, moment, ends);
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
        let sc = &self.scratch;
        let lists = &sc.left[..];
        let (loads, collider) = (&self.loads, &self.collider);
        let ranges = split_at_cuts(BodyRange::all(&mut self.bodies), &sc.body_bounds, |r, m| r.split_at(m));
        let moved = std::sync::atomic::AtomicBool::new(false);
        let _ = run_parts(ranges, |mut r| {
            let mut sums = ForceSums { first: r.first, force: &mut *r.force, torque: &mut *r.torque };
            add_left(&mut sums, lists);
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
    /// in container order (a wall is a slot's first body, and its share always deferred).
    pub(super) fn add_wall_shares(&mut self) {
        let (sc, walls) = (&self.scratch, &mut self.walls);
        for s in sc.left.iter().flatten() {
            if let Some(w) = (s.i1 as usize).checked_sub(walls.first) {
                walls.force[w] += s.forces.force;
                walls.torque[w] += s.forces.torque1;
            }
        }
    }

    /// Brings the threads' split up to date when slots were added or removed since it was made
    /// (not at every collider run: after the peak it runs at most steps, and most runs move no
    /// slot). Appends and removals are followed with the cuts kept (the cuts only balance the
    /// work); the split is made again, cuts and all, when the bodies or threads changed, the
    /// balancing moved the cuts, or the changes were not all logged.
    pub(super) fn refresh_thread_split(&mut self) {
        let ix = &self.interactions;
        let key = (ix.layout_changes(), ix.len(), self.bodies.len(), self.threads);
        let sc = &mut self.scratch;
        if sc.split_for == Some(key) {
            return;
        }
        let followed = match (sc.split_for, key) {
            (Some((seen, _, nb, threads)), (_, n, nb_now, threads_now)) if nb == nb_now && threads == threads_now => {
                ix.layout_log_since(seen).is_some_and(|log| {
                    let followed = sc.shares.follow(log, &ix.id1, &ix.id2, nb, &sc.body_bounds, &sc.contact_bounds);
                    // A removal may leave a cut past the end; it cuts at the end then.
                    sc.contact_bounds.iter_mut().for_each(|c| *c = (*c).min(n));
                    followed
                })
            }
            _ => false,
        };
        if !followed {
            self.make_contact_bounds();
            let (ix, sc) = (&self.interactions, &mut self.scratch);
            body_cuts(
                &ix.id1,
                &ix.id2,
                &ix.real,
                self.bodies.len(),
                &sc.contact_bounds,
                &mut sc.body_bounds,
                &mut sc.body_cut,
            );
            sc.shares.make(&ix.id1, &ix.id2, self.bodies.len(), &sc.body_bounds, &sc.contact_bounds);
            sc.splits_made += 1;
        } else {
            self.scratch.splits_followed += 1;
        }
        self.scratch.split_for = Some(key);
        self.interactions.clear_layout_log();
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
}

/// `body_cuts`'s columns, kept between splits: a few hundred KiB at 9k bodies, and the split is
/// made again dozens of times in 3000 steps past the peak (no allocation in the step loop; the
/// speed it gives was within the noise, docs/speed.md).
#[derive(Clone, Debug, Default)]
pub(super) struct BodyCutScratch {
    first: Vec<usize>,
    deferred: Vec<u32>,
}

/// Where to cut the bodies into `contact_bounds.len() + 1` ranges so that as few real slot ends
/// as possible are deferred under `DeferredShares::make`'s rule: body b's shares are deferred
/// from its first slot (of any kind: a potential one may become real in the pass) outside its
/// owner's contact range on. Each deferred share is a body read from the other core and a list
/// entry for the bodies' pass. Equal body counts suit the container in sweep order, but the
/// contact cuts move with the balancing: with equal counts 45% of the shares of
/// compression-2d-dmin0.25 on two threads were deferred from about step 90,000 on (measured
/// 2026-12-24). Only real ends are counted: a potential slot has no forces to share. (Counting
/// every slot's ends outside its range instead, the potential slots that follow the bonds of a
/// bonded specimen pulled the cut to body 956 of the 3D bench's 24,707, and 57% of its real
/// slots were deferred; measured 2026-12-25.) The results do not depend on the cuts. The cuts
/// are made one after another, each no lower than the one before, the bodies above a cut
/// counted as owned by the range just above it (exact for two threads).
fn body_cuts(
    id1: &[u32],
    id2: &[u32],
    real: &[bool],
    nb: usize,
    contact_bounds: &[usize],
    cuts: &mut Vec<usize>,
    scratch: &mut BodyCutScratch,
) {
    cuts.clear();
    let parts = contact_bounds.len() + 1;
    let BodyCutScratch { first, deferred } = scratch;
    // first[b * parts + r]: body b's first slot in contact range r (usize::MAX: none).
    first.clear();
    first.resize(nb * parts, usize::MAX);
    let mut r = 0;
    for k in 0..id1.len() {
        while r < contact_bounds.len() && k >= contact_bounds[r] {
            r += 1;
        }
        for b in [id1[k] as usize, id2[k] as usize] {
            if b < nb && first[b * parts + r] == usize::MAX {
                first[b * parts + r] = k;
            }
        }
    }
    // Then, in place, where b's shares start being deferred when range t owns it: its first
    // slot in any other range.
    for body in first.chunks_exact_mut(parts) {
        // The smallest first slot (and its range) and the next smallest: the smallest outside
        // range t is the second for t its range, else the first.
        let (mut m1, mut at, mut m2) = (usize::MAX, usize::MAX, usize::MAX);
        for (r, &f) in body.iter().enumerate() {
            if f < m1 {
                (m2, m1, at) = (m1, f, r);
            } else if f < m2 {
                m2 = f;
            }
        }
        for (t, from) in body.iter_mut().enumerate() {
            *from = if t == at { m2 } else { m1 };
        }
    }
    let from = &*first;
    // deferred[b * parts + t]: b's real ends deferred when range t owns it.
    deferred.clear();
    deferred.resize(nb * parts, 0);
    for k in (0..id1.len()).filter(|&k| real[k]) {
        for b in [id1[k] as usize, id2[k] as usize] {
            if b < nb {
                for t in 0..parts {
                    deferred[b * parts + t] += (k >= from[b * parts + t]) as u32;
                }
            }
        }
    }
    let mut low = 0;
    for t in 1..parts {
        // Among equal costs (bodies with no real slot), the cut nearest an equal count of bodies.
        let even = (nb * t / parts).max(low);
        let (mut cost, mut best, mut best_cost) = (0i64, low, 0i64);
        for b in low..nb {
            // Moving the cut past body b: range t - 1 owns it instead of range t.
            cost += deferred[b * parts + t - 1] as i64 - deferred[b * parts + t] as i64;
            if cost < best_cost || (cost == best_cost && (b + 1).abs_diff(even) < best.abs_diff(even)) {
                (best, best_cost) = (b + 1, cost);
            }
        }
        cuts.push(best);
        low = best;
    }
}

#[cfg(test)]
mod tests {
    use super::super::shares::DeferredShares;
    use super::super::{END1, END2};
    use super::{body_cuts, BodyCutScratch};

    /// Slots 0..4 touch bodies 0..5, slots 4..8 bodies 5..10: with the contact cut at slot 4 the
    /// body cut falls at 5 (no misplaced end), not at an equal count.
    #[test]
    fn the_body_cut_follows_the_contact_cut() {
        let id1 = [0, 1, 2, 3, 5, 6, 7, 8];
        let id2 = [1, 2, 3, 4, 6, 7, 8, 9];
        let (mut cuts, mut scratch) = (Vec::new(), BodyCutScratch::default());
        let real = [true; 8];
        body_cuts(&id1, &id2, &real, 10, &[4], &mut cuts, &mut scratch);
        assert_eq!(cuts, vec![5]);
        // Moved: slots 0..2 alone in the first range (bodies 0..3), the rest after. Body 2 has a
        // slot in each: owned by the first range, its share in slot 2 is deferred; owned by the
        // second, both (slot 1 comes first, outside its range). So the cut falls at 3.
        body_cuts(&id1, &id2, &real, 10, &[2], &mut cuts, &mut scratch);
        assert_eq!(cuts, vec![3]);
        // No slot at all: equal counts.
        body_cuts(&[], &[], &[], 10, &[0, 0], &mut cuts, &mut scratch);
        assert_eq!(cuts, vec![3, 6]);
        // Walls (ids from the bodies' count) are not bodies: any cut from 1 to 9 places bodies
        // 0 and 9 with their slots, and 5 is the equal count.
        body_cuts(&[10, 10], &[0, 9], &[true; 2], 10, &[1], &mut cuts, &mut scratch);
        assert_eq!(cuts, vec![5]);
        body_cuts(&[10, 10], &[0, 1], &[true; 2], 10, &[1], &mut cuts, &mut scratch);
        assert_eq!(cuts, vec![1]);
        // Potential slots have no forces to share: not counted. Bodies 0..5 bonded in slots
        // 0..4 (range 0), then each body in two potential slots (range 1): counted, they would
        // put the cut at 0; the real ones alone put it at 5.
        let (mut a, mut b, mut real) = (id1[..4].to_vec(), id2[..4].to_vec(), vec![true; 4]);
        for i in 0..10u32 {
            a.extend([i, i]);
            b.extend([(i + 1) % 10, (i + 2) % 10]);
            real.extend([false, false]);
        }
        body_cuts(&a, &b, &real, 10, &[4], &mut cuts, &mut scratch);
        assert_eq!(cuts, vec![5]);
    }

    /// On two threads the cut defers the fewest real shares that `DeferredShares::make` can
    /// for the contact cut: checked against every cut on random containers (pairs of near
    /// bodies, a third of them potential, some of them walls).
    #[test]
    fn the_body_cut_defers_the_fewest_real_shares() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = |m: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % m
        };
        // One scratch for all the trials: what a split leaves there must not change the next.
        let mut scratch = BodyCutScratch::default();
        for trial in 0..40 {
            let nb = 10 + next(50) as usize;
            let slots = next(4 * nb as u64) as usize;
            let (mut id1, mut id2, mut real) = (vec![], vec![], vec![]);
            for _ in 0..slots {
                let a = next(nb as u64) as u32;
                let b = if next(10) == 0 { nb as u32 } else { (a + 1 + next(6) as u32).min(nb as u32 - 1) };
                if a == b {
                    continue;
                }
                let (a, b) = if b as usize >= nb { (b, a) } else { (a, b) };
                id1.push(a);
                id2.push(b);
                real.push(next(3) != 0);
            }
            let contact_cut = next(id1.len() as u64 + 1) as usize;
            let deferred_real = |cut: usize| {
                let mut s = DeferredShares::default();
                s.make(&id1, &id2, nb, &[cut], &[contact_cut]);
                (0..id1.len())
                    .filter(|&k| real[k])
                    .map(|k| {
                        [(END1, id1[k]), (END2, id2[k])]
                            .iter()
                            .filter(|(e, b)| (*b as usize) < nb && s.deferred[k] & e != 0)
                            .count()
                    })
                    .sum::<usize>()
            };
            let mut cuts = Vec::new();
            body_cuts(&id1, &id2, &real, nb, &[contact_cut], &mut cuts, &mut scratch);
            let fewest = (0..=nb).map(deferred_real).min().unwrap();
            assert_eq!(deferred_real(cuts[0]), fewest, "trial {trial}: cut {} of {nb}", cuts[0]);
        }
    }
}
