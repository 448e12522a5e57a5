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
            body_cuts(&ix.id1, &ix.id2, self.bodies.len(), &sc.contact_bounds, &mut sc.body_bounds);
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

/// Where to cut the bodies into `contact_bounds.len() + 1` ranges so that as few slot ends as
/// possible fall in a body range other than their slot's contact range: each such end is a
/// deferred share and a body read from the other core. Equal body counts suit the container
/// in sweep order, but the contact cuts move with the balancing: with equal counts 45% of the
/// shares of compression-2d-dmin0.25 on two threads were deferred from about step 90,000 on,
/// with these cuts 15-23% (measured 2026-12-24). The results do not depend on the cuts. Each
/// cut minimizes its own count of misplaced ends (a body below it with an end in a later
/// contact range, or above it with one in an earlier), no lower than the cut before.
fn body_cuts(id1: &[u32], id2: &[u32], nb: usize, contact_bounds: &[usize], cuts: &mut Vec<usize>) {
    cuts.clear();
    // ends[b]: body b's slot ends in each contact range (walls, ids from nb, are not counted).
    let parts = contact_bounds.len() + 1;
    let mut ends = vec![0u32; nb * parts];
    let mut part = 0;
    for k in 0..id1.len() {
        while part < contact_bounds.len() && k >= contact_bounds[part] {
            part += 1;
        }
        for b in [id1[k] as usize, id2[k] as usize] {
            if b < nb {
                ends[b * parts + part] += 1;
            }
        }
    }
    let mut low = 0;
    for t in 1..parts {
        // Cost of cutting at c: ends of bodies < c in ranges >= t, plus ends of bodies >= c in
        // ranges < t. Start from c = low and move it up one body at a time.
        let below = |b: usize| ends[b * parts..b * parts + t].iter().sum::<u32>() as i64;
        let above = |b: usize| ends[b * parts + t..(b + 1) * parts].iter().sum::<u32>() as i64;
        // Among equal costs (bodies with no slot), the cut nearest an equal count of bodies.
        let even = (nb * t / parts).max(low);
        let (mut cost, mut best, mut best_cost) = (0i64, low, 0i64);
        for b in low..nb {
            // Moving the cut past body b: its ends in ranges >= t become misplaced, those in
            // ranges < t stop being so.
            cost += above(b) - below(b);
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
    use super::body_cuts;

    /// Slots 0..4 touch bodies 0..5, slots 4..8 bodies 5..10: with the contact cut at slot 4 the
    /// body cut falls at 5 (no misplaced end), not at an equal count.
    #[test]
    fn the_body_cut_follows_the_contact_cut() {
        let id1 = [0, 1, 2, 3, 5, 6, 7, 8];
        let id2 = [1, 2, 3, 4, 6, 7, 8, 9];
        let mut cuts = Vec::new();
        body_cuts(&id1, &id2, 10, &[4], &mut cuts);
        assert_eq!(cuts, vec![5]);
        // Moved: slots 0..2 alone in the first range (bodies 0..3), the rest after. Body 2 has
        // an end in each, so cuts 2 and 3 cost one end each: the tie goes to the one nearer an
        // equal count.
        body_cuts(&id1, &id2, 10, &[2], &mut cuts);
        assert_eq!(cuts, vec![3]);
        // No slot at all: equal counts.
        body_cuts(&[], &[], 10, &[0, 0], &mut cuts);
        assert_eq!(cuts, vec![3, 6]);
        // Walls (ids from the bodies' count) are not bodies: any cut from 1 to 9 places bodies
        // 0 and 9 with their slots, and 5 is the equal count.
        body_cuts(&[10, 10], &[0, 9], 10, &[1], &mut cuts);
        assert_eq!(cuts, vec![5]);
        body_cuts(&[10, 10], &[0, 1], 10, &[1], &mut cuts);
        assert_eq!(cuts, vec![1]);
    }
}
