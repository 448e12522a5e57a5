//! On several threads: which contact shares the contact pass adds to its bodies at once and which
//! the bodies' pass adds later, so that every body's sum keeps container order. Made from the
//! whole container, or followed through the container's logged appends and removals: past the
//! peak the collider moves a few slots at most of its runs, and making the split again each time
//! took a fifth of a two-thread step (compression-2d-dmin0.25, 2026-12-25).
//!
//! Thread t computes contact range t and owns body range t. The rule that keeps the order: every
//! slot with a *direct* end at body b lies in b's owner's contact range, and comes before every
//! slot with a *deferred* end at b. The owner's contact pass adds the direct ends in container
//! order, and its bodies' pass adds the deferred ones after them, in container order. Any split
//! that keeps the rule gives the same bits; the split only decides how much is deferred.

use super::{END1, END2};
use crate::interactions::LayoutChange;

/// The deferred ends of each slot. (The contact pass lists the kept contacts with a deferred
/// end, `LeftShare`, which the bodies' pass and the walls' sums read.)
#[derive(Clone, Debug, Default)]
pub(super) struct DeferredShares {
    /// Which ends of each slot (`END1`, `END2`) have their share added in `body_pass`. A wall's
    /// end always is.
    pub(super) deferred: Vec<u8>,
    /// Each body's first slot with a deferred end, or a lower bound of it (`usize::MAX`: none).
    first_deferred: Vec<usize>,
    /// One past each body's last slot with a direct end, or an upper bound of it (0: none).
    direct_until: Vec<usize>,
    /// Each slot's pair, as the split was made or followed (a logged removal names no pair).
    pairs: Vec<[u32; 2]>,
}

/// Where body b and slot k belong: `owner(b)` is b's range of bodies, `range(k)` k's range of
/// slots (the ranges' cuts, ascending).
struct Cuts<'a> {
    bodies: &'a [usize],
    slots: &'a [usize],
}

impl Cuts<'_> {
    fn owner(&self, b: u32) -> usize {
        self.bodies.partition_point(|&cut| cut <= b as usize)
    }

    fn range(&self, k: usize) -> usize {
        self.slots.partition_point(|&cut| cut <= k)
    }
}

/// A removal that would flip more direct slots than this to deferred (each found by walking the
/// slots after it) makes the split again instead.
const FLIP_WALK_LIMIT: usize = 8192;

impl DeferredShares {
    /// Makes the split of `id1`/`id2` (`nb` bodies; walls from `nb`) for the cuts: a body's
    /// shares are direct up to its first slot in another thread's contact range, deferred from
    /// there on. Slots are appended in sweep order and bodies are numbered in space order, so
    /// most shares are direct (a cache line that changes core costs ~220 ns here).
    pub(super) fn make(
        &mut self,
        id1: &[u32],
        id2: &[u32],
        nb: usize,
        body_bounds: &[usize],
        contact_bounds: &[usize],
    ) {
        let cuts = Cuts { bodies: body_bounds, slots: contact_bounds };
        let first = &mut self.first_deferred;
        first.clear();
        first.resize(nb, usize::MAX);
        let mut range = 0;
        for k in 0..id1.len() {
            while range < contact_bounds.len() && k >= contact_bounds[range] {
                range += 1;
            }
            debug_assert_eq!(range, cuts.range(k));
            for b in [id1[k], id2[k]] {
                if (b as usize) < nb && cuts.owner(b) != range && first[b as usize] == usize::MAX {
                    first[b as usize] = k;
                }
            }
        }
        self.deferred.clear();
        self.direct_until.clear();
        self.direct_until.resize(nb, 0);
        self.pairs.clear();
        for k in 0..id1.len() {
            let mut d = 0;
            for (end, b) in [(END1, id1[k]), (END2, id2[k])] {
                if b as usize >= nb || k >= self.first_deferred[b as usize] {
                    d |= end;
                } else {
                    self.direct_until[b as usize] = k + 1;
                }
            }
            self.deferred.push(d);
            self.pairs.push([id1[k], id2[k]]);
        }
    }

    /// Follows `log` (the container's changes since the split was made or last followed), with
    /// the cuts unchanged. Returns false when it gave up (a removal would flip too many shares,
    /// or the log does not lead to `id1`/`id2`): then the split must be made again.
    pub(super) fn follow(
        &mut self,
        log: &[LayoutChange],
        id1: &[u32],
        id2: &[u32],
        nb: usize,
        body_bounds: &[usize],
        contact_bounds: &[usize],
    ) -> bool {
        if self.first_deferred.len() != nb || self.direct_until.len() != nb {
            return false;
        }
        let cuts = Cuts { bodies: body_bounds, slots: contact_bounds };
        for change in log {
            let ok = match *change {
                LayoutChange::Appended { id1, id2 } => {
                    self.appended([id1, id2], nb, &cuts);
                    true
                }
                LayoutChange::Removed { at } => self.removed(at as usize, nb, &cuts),
            };
            if !ok {
                return false;
            }
        }
        let same = self.pairs.len() == id1.len()
            && (!cfg!(debug_assertions)
                || self.pairs.iter().zip(id1.iter().zip(id2)).all(|(p, (a, b))| *p == [*a, *b]));
        debug_assert!(same, "the layout log does not lead to the container");
        same
    }

    /// A slot of `pair` appended at the end, in the last contact range (every cut is at most the
    /// container's length): direct at a body of that range that has no deferred slot yet,
    /// deferred otherwise (it comes after every other slot, so after every direct one).
    fn appended(&mut self, pair: [u32; 2], nb: usize, cuts: &Cuts<'_>) {
        let k = self.pairs.len();
        let range = cuts.range(k);
        let mut d = 0;
        for (end, b) in [(END1, pair[0]), (END2, pair[1])] {
            if b as usize >= nb {
                d |= end;
                continue;
            }
            let (owner, b) = (cuts.owner(b), b as usize);
            if owner == range && self.first_deferred[b] == usize::MAX {
                self.direct_until[b] = k + 1;
            } else {
                d |= end;
                self.first_deferred[b] = self.first_deferred[b].min(k);
            }
        }
        self.deferred.push(d);
        self.pairs.push(pair);
    }

    /// Slot `at` removed, the last slot moved into it. The removed slot's bodies keep their
    /// bounds (a removal only raises a first deferred slot and lowers a last direct one). The
    /// moved slot is direct at a body where its new place allows it; where not, it is deferred,
    /// and the body's direct slots after it (if any) become deferred too.
    fn removed(&mut self, at: usize, nb: usize, cuts: &Cuts<'_>) -> bool {
        let Some(last) = self.pairs.len().checked_sub(1) else { return false };
        if at > last {
            return false;
        }
        let moved = self.pairs.pop().expect("a last slot");
        self.deferred.pop();
        if at == last {
            return true;
        }
        self.pairs[at] = moved;
        let range = cuts.range(at);
        let mut d = 0;
        for (end, b) in [(END1, moved[0]), (END2, moved[1])] {
            if b as usize >= nb {
                d |= end;
                continue;
            }
            let (owner, b) = (cuts.owner(b), b as usize);
            if owner == range && at < self.first_deferred[b] {
                self.direct_until[b] = self.direct_until[b].max(at + 1);
                continue;
            }
            // Deferred here: no direct slot of b may come after it.
            let until = self.direct_until[b].min(self.pairs.len());
            if until > at + 1 {
                if until - (at + 1) > FLIP_WALK_LIMIT {
                    return false;
                }
                for k in at + 1..until {
                    for (e, id) in [(END1, self.pairs[k][0]), (END2, self.pairs[k][1])] {
                        if id as usize == b {
                            self.deferred[k] |= e;
                        }
                    }
                }
            }
            self.direct_until[b] = self.direct_until[b].min(at);
            self.first_deferred[b] = self.first_deferred[b].min(at);
            d |= end;
        }
        self.deferred[at] = d;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interactions::Interactions;

    /// The rule of the module, checked against the container: each share of a body is direct
    /// only in its owner's contact range and before all its deferred ones; a wall's end is
    /// deferred.
    fn check(s: &DeferredShares, ix: &Interactions, nb: usize, cuts: &Cuts<'_>) -> Result<(), String> {
        if s.deferred.len() != ix.len() {
            return Err(format!("{} deferred entries for {} slots", s.deferred.len(), ix.len()));
        }
        let (mut last_direct, mut first_deferred) = (vec![None; nb], vec![None; nb]);
        for k in 0..ix.len() {
            for (end, b) in [(END1, ix.id1[k]), (END2, ix.id2[k])] {
                let deferred = s.deferred[k] & end != 0;
                if b as usize >= nb {
                    if !deferred {
                        return Err(format!("slot {k}: a wall end direct"));
                    }
                    continue;
                }
                let owner = cuts.owner(b);
                if deferred {
                    first_deferred[b as usize].get_or_insert(k);
                } else {
                    if owner != cuts.range(k) {
                        return Err(format!("slot {k}: body {b} direct outside its owner's range"));
                    }
                    last_direct[b as usize] = Some(k);
                }
            }
        }
        for b in 0..nb {
            if let (Some(d), Some(f)) = (last_direct[b], first_deferred[b]) {
                if d > f {
                    return Err(format!("body {b}: direct at slot {d} after deferred at {f}"));
                }
            }
        }
        Ok(())
    }

    fn xorshift(x: &mut u64) -> u64 {
        *x ^= *x << 13;
        *x ^= *x >> 7;
        *x ^= *x << 17;
        *x
    }

    /// Random appends and removals (pairs of near bodies, as the collider makes them, some with
    /// a wall), followed a batch at a time: the rule holds after every batch, on two and three
    /// threads. Most batches are followed, not made again.
    #[test]
    fn followed_appends_and_removals_keep_the_rule() {
        for (seed, threads) in [(1u64, 2usize), (2, 2), (3, 3), (4, 2)] {
            let mut x = 0x9e37_79b9_7f4a_7c15 ^ seed;
            let (nb, walls) = (200u32, 2u32);
            let mut ix = Interactions::default();
            let near = |x: &mut u64| {
                let a = (xorshift(x) % nb as u64) as u32;
                let b = if xorshift(x).is_multiple_of(16) {
                    nb + (xorshift(x) % walls as u64) as u32
                } else {
                    (a + 1 + (xorshift(x) % 12) as u32).min(nb - 1)
                };
                (a, b)
            };
            for _ in 0..600 {
                let (a, b) = near(&mut x);
                if a != b && ix.find(a, b).is_none() {
                    if b >= nb {
                        ix.push_potential_ordered(b, a);
                    } else {
                        ix.push_potential(a, b);
                    }
                }
            }
            let body_bounds: Vec<usize> = (1..threads).map(|t| t * nb as usize / threads).collect();
            let mut contact_bounds: Vec<usize> = (1..threads).map(|t| t * ix.len() / threads).collect();
            let mut s = DeferredShares::default();
            s.make(&ix.id1, &ix.id2, nb as usize, &body_bounds, &contact_bounds);
            check(&s, &ix, nb as usize, &Cuts { bodies: &body_bounds, slots: &contact_bounds }).unwrap();
            let mut seen = ix.layout_changes();
            ix.clear_layout_log();
            let mut followed = 0;
            for batch in 0..300 {
                for _ in 0..(xorshift(&mut x) % 6) {
                    if xorshift(&mut x).is_multiple_of(2) && !ix.is_empty() {
                        ix.swap_remove((xorshift(&mut x) % ix.len() as u64) as usize);
                    } else {
                        let (a, b) = near(&mut x);
                        if a != b && ix.find(a, b).is_none() {
                            ix.push_potential(a, b);
                        }
                    }
                }
                let log = ix.layout_log_since(seen).expect("every change logged").to_vec();
                let ok = s.follow(&log, &ix.id1, &ix.id2, nb as usize, &body_bounds, &contact_bounds);
                contact_bounds.iter_mut().for_each(|c| *c = (*c).min(ix.len()));
                if ok {
                    followed += 1;
                } else {
                    s.make(&ix.id1, &ix.id2, nb as usize, &body_bounds, &contact_bounds);
                }
                let cuts = Cuts { bodies: &body_bounds, slots: &contact_bounds };
                check(&s, &ix, nb as usize, &cuts).unwrap_or_else(|e| panic!("seed {seed}, batch {batch}: {e}"));
                seen = ix.layout_changes();
                ix.clear_layout_log();
            }
            assert!(followed > 250, "seed {seed}: {followed} of 300 batches followed");
        }
    }

    /// A removal that moves a slot to where its share must be deferred, before the body's
    /// direct slots: those become deferred too. The control, the same split without them
    /// flipped (as without the walk), fails the check.
    #[test]
    fn a_deferred_share_moved_before_direct_ones_defers_them() {
        // Bodies 0, 1, 2 in body range 0, 3, 4, 5 in range 1; slots 0..3 in contact range 0.
        let mut ix = Interactions::default();
        for (a, b) in [(0, 1), (1, 2), (0, 2), (3, 4), (4, 5), (3, 5), (0, 4)] {
            ix.push_potential(a, b);
        }
        let (body_bounds, contact_bounds) = (vec![3usize], vec![3usize]);
        let cuts = Cuts { bodies: &body_bounds, slots: &contact_bounds };
        let mut s = DeferredShares::default();
        s.make(&ix.id1, &ix.id2, 6, &body_bounds, &contact_bounds);
        check(&s, &ix, 6, &cuts).unwrap();
        // Body 4's shares are all direct: slots 3, 4 and 6 are in its owner's range.
        assert_eq!((s.deferred[3], s.deferred[4], s.deferred[6]), (0, 0, END1));
        let seen = ix.layout_changes();
        ix.swap_remove(0);
        // Slot 6, (0, 4), is now slot 0, in range 0: direct for body 0, deferred for body 4.
        let log = ix.layout_log_since(seen).unwrap().to_vec();
        assert!(s.follow(&log, &ix.id1, &ix.id2, 6, &body_bounds, &contact_bounds));
        check(&s, &ix, 6, &cuts).unwrap();
        assert_eq!((s.deferred[0], s.deferred[3], s.deferred[4]), (END2, END2, END1));
        let mut control = s.clone();
        (control.deferred[3], control.deferred[4]) = (0, 0);
        let err = check(&control, &ix, 6, &cuts).unwrap_err();
        assert!(err.contains("body 4: direct at slot 4 after deferred at 0"), "{err}");
    }
}
