//! Broad phase: sweep-and-prune with a Verlet margin, run only when a body has moved past its
//! sweep length, as InsertionSortCollider does (docs/model.md 1.3, 1.4).
//!
//! Physics only needs that no pair within reach is missed (docs/model.md 1.5). The exact append order is
//! kept as well because it fixes the order of each body's force sum, which is what bit-for-bit
//! agreement on multi-contact bodies needs.

mod boxes;

use crate::interactions::Interactions;
use crate::math::Vec3;
use crate::parallel::{run_parts, split_at_cuts};
use crate::scene::Bodies;
use crate::settings::Settings;
use crate::stdsort::std_sort;
use crate::wall::Walls;
use boxes::{BoxColumns, SweepRule};

#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug)]
struct Bound {
    coord: f64,
    body: u32,
    is_min: bool,
}

impl Bound {
    /// YADE's `Bounds::operator<`: by coordinate; the two bounds of one body at the same
    /// coordinate (a box of zero width), min first.
    #[inline]
    fn less(&self, o: &Bound) -> bool {
        if self.body == o.body && self.coord == o.coord {
            return self.is_min;
        }
        self.coord < o.coord
    }

    /// YADE's `Bounds::operator>`, the insertion sort's test.
    #[inline]
    fn greater(&self, o: &Bound) -> bool {
        if self.body == o.body && self.coord == o.coord {
            return !self.is_min;
        }
        self.coord > o.coord
    }
}

/// A body's box as (min, max) on x and y, two to a cache line.
#[derive(Clone, Copy, Debug, Default)]
#[repr(align(32))]
struct Rect([[f64; 2]; 2]);

#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug)]
pub struct Collider {
    pub target_interval: f64,
    pub min_sweep_dist_factor: f64,
    verlet_dist: f64,
    sweep: Vec<f64>,
    ref_pos: Vec<Vec3>,
    last_update_iter: Vec<u64>,
    updated_once: Vec<bool>,
    /// Each body's box, one column per axis of (min, max): a sort along one axis reads 16 bytes
    /// of a body, not a whole box; an overlap test reads one entry per body and axis, not two
    /// columns; and a bound finds its coordinate at `[is max]`, with no branch (a bound list
    /// mixes minima and maxima at random).
    boxes: [Vec<[f64; 2]>; 3],
    /// The same boxes' x and y, 32 bytes a body, for the overlap tests of pairs in container
    /// order (random bodies): one read per body instead of three, from a column half the size
    /// of whole boxes. Rewritten with `boxes` at every run before any test, so not saved.
    #[cfg_attr(feature = "serde", serde(skip))]
    rects: Vec<Rect>,
    /// Every box holds the plane z = z0 at this run (`update_boxes`), so every pair's boxes
    /// overlap along z and the tests skip z.
    #[cfg_attr(feature = "serde", serde(skip))]
    z_overlaps_always: bool,
    bounds: [Vec<Bound>; 3],
    bodies_at_last_run: Option<usize>,
    /// Body id of the first wall, if any (walls follow the spheres).
    first_wall: Option<u32>,
    /// Set at the end of a step by the integrator when some body left its sweep margin.
    pub run_requested: bool,
    /// How many times the collider has run (for tests and diagnostics).
    pub runs: u64,
    /// Body groupMask and the collider's avoidSelfInteractionMask; None when every body may
    /// meet every other (all masks 1, no avoidance: the test is skipped).
    masks: Option<CollisionMasks>,
    /// Set by `restart`: the next full run keeps the bodies' sweep history.
    #[cfg_attr(feature = "serde", serde(default))]
    keep_sweeps: bool,
    /// The z bound list holds every minimum before every maximum (see `run`).
    #[cfg_attr(feature = "serde", serde(default))]
    z_separated: bool,
    /// The z list's two halves were left unsorted at some run since its last sort.
    #[cfg_attr(feature = "serde", serde(default))]
    z_stale: bool,
    /// Runs that sorted the z list from stale halves, because its layer stopped being held in
    /// its plane (see `run`): from then on the pair order may differ from YADE's.
    #[cfg_attr(feature = "serde", serde(default))]
    pub z_sorts_from_stale: u64,
    /// Runs that left the z list's halves unsorted (for tests and diagnostics).
    #[cfg_attr(feature = "serde", serde(default))]
    pub z_sorts_skipped: u64,
    /// Sort the z list at every run, as YADE does (the control of the skip's tests and timings).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub(crate) sort_z_always: bool,
    /// Every potential slot's boxes overlapped at the end of the last run, on every axis
    /// (`Tracking`). False until a run has examined every slot (after a checkpoint is read, or
    /// the container is replaced).
    #[cfg_attr(feature = "serde", serde(skip))]
    tracked: bool,
    /// The last run's `z_overlaps_always`.
    #[cfg_attr(feature = "serde", serde(skip))]
    held_last: bool,
    #[cfg_attr(feature = "serde", serde(skip))]
    tracking: Tracking,
    /// On several threads, where the bodies' ranges of the threads are cut (as the contact
    /// pass's): each range's boxes are made on a thread of the team the run is called in
    /// (`parallel::run_parts`).
    /// Empty on one thread. A work split only: the boxes are the same.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub(crate) body_cuts: Vec<usize>,
    /// The sorts' records, kept between runs for their capacity (empty between runs).
    #[cfg_attr(feature = "serde", serde(skip))]
    sort_events: [SortEvents; 2],
}

/// What lets a run examine only the potential slots whose boxes may have parted, not all of
/// them (at 28k spheres the full pass was a third of a run, and erased 0.3 slots a run).
///
/// A pair whose boxes overlapped at the last run and do not now has parted on some axis: there
/// one box's maximum is now below the other's minimum, where it was not below it before. In
/// that axis's sorted list the maximum then moves below the minimum, which the insertion sort
/// does by a shift (`parted`), unless it was below it already with the two equal (boxes that
/// touched: `touching`, kept from the last run's lists). Every other potential slot overlapped
/// at the last run's end, or became potential since (`Interactions::untested`). The slots to
/// erase are the potential ones among these whose boxes are apart, erased in the order the pass
/// over every slot would have (`erase_apart`), before the pairs this run found are appended.
#[derive(Clone, Debug, Default)]
struct Tracking {
    /// Pairs whose maximum passed the other's minimum in this run's sorts.
    parted: Vec<(u32, u32)>,
    /// Pairs that touched (a maximum equal to the other's minimum, before it in a list) at the
    /// end of the last run, and of this one.
    touching: Vec<(u32, u32)>,
    touching_next: Vec<(u32, u32)>,
    /// In a tracked run, the new pairs are appended after the erasures: these, in the order
    /// found, and the same as a set of `(min id, max id)`.
    deferring: bool,
    deferred: Vec<(u32, u32)>,
    deferred_set: std::collections::HashSet<(u32, u32)>,
    /// A coordinate of this run's sorts was NaN: this run and the next examine every slot.
    saw_nan: bool,
    /// The tests' control: a tracked run that leaves out the touching pairs.
    #[cfg(test)]
    ignore_touching: bool,
    erase: Vec<usize>,
}

/// YADE's collision masks, as measured in 2023.02a: two bodies' boxes make a pair only if their
/// group masks share a bit and they are not equal masks sharing a bit with
/// avoidSelfInteractionMask. Only the collider tests them: `createInteraction` makes a pair
/// whatever the masks.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionMasks {
    /// One per body id (bodies beyond the list, such as walls, have 1).
    pub group: Vec<u32>,
    pub avoid_self_interaction: u32,
}

impl CollisionMasks {
    #[inline]
    pub fn may_collide(&self, a: usize, b: usize) -> bool {
        let mask = |k: usize| self.group.get(k).copied().unwrap_or(1);
        let (ga, gb) = (mask(a), mask(b));
        ga & gb != 0 && !(ga == gb && ga & self.avoid_self_interaction != 0)
    }
}

/// Whether a body at `pos` has left its sweep margin `sweep` around `reference`: the largest
/// coordinate distance (NaN components ignored) is nonzero and at least the sweep. Written
/// without the NaN-aware maximum: a component that is at least the sweep and above zero decides
/// it alone, which (the sweep is never negative) is a component at least
/// `max(sweep, smallest subnormal)`; NaN fails the comparison.
#[inline(always)]
pub fn beyond_margin(pos: Vec3, reference: Vec3, sweep: f64) -> bool {
    let d = pos - reference;
    // (A NaN sweep, which the old form never met either, stays NaN.)
    let at_least = if !(sweep <= 0.0) { sweep } else { f64::from_bits(1) };
    (d.x.abs() >= at_least) | (d.y.abs() >= at_least) | (d.z.abs() >= at_least)
}

impl Default for Collider {
    fn default() -> Self {
        Collider {
            target_interval: 100.0,
            min_sweep_dist_factor: 0.1,
            verlet_dist: 0.0,
            sweep: Vec::new(),
            ref_pos: Vec::new(),
            last_update_iter: Vec::new(),
            updated_once: Vec::new(),
            boxes: Default::default(),
            rects: Vec::new(),
            z_overlaps_always: false,
            bounds: [Vec::new(), Vec::new(), Vec::new()],
            bodies_at_last_run: None,
            first_wall: None,
            run_requested: false,
            runs: 0,
            masks: None,
            keep_sweeps: false,
            z_separated: false,
            z_stale: false,
            z_sorts_from_stale: 0,
            z_sorts_skipped: 0,
            sort_z_always: false,
            tracked: false,
            held_last: false,
            tracking: Tracking::default(),
            body_cuts: Vec::new(),
            sort_events: Default::default(),
        }
    }
}

impl Collider {
    /// Sets the collision masks (None, or masks that let every pair meet: no test).
    pub fn set_masks(&mut self, masks: Option<CollisionMasks>) {
        self.masks = masks.filter(|m| !(m.avoid_self_interaction == 0 && m.group.iter().all(|&g| g == 1)));
    }

    /// Forgets the sorted bounds: the next run is a full sort and sweep, as the first one is,
    /// but each body keeps its sweep history (YADE saves a body's bound with it).
    pub fn restart(&mut self) {
        self.bodies_at_last_run = None;
        self.keep_sweeps = true;
    }

    /// Forgets the sorted bounds and every body's sweep history: the next run is a full sort
    /// and sweep with each body's box new, as in a YADE scene built again body by body (no
    /// body has a bound until the collider's first run).
    pub fn forget(&mut self) {
        self.bodies_at_last_run = None;
        self.keep_sweeps = false;
    }

    /// The interaction container was replaced: the next run examines every potential slot.
    pub fn untrack(&mut self) {
        self.tracked = false;
    }

    pub fn must_run(&self, n_bodies: usize) -> bool {
        self.run_requested || self.bodies_at_last_run != Some(n_bodies) || self.verlet_dist == 0.0
    }

    /// The reference positions and sweep lengths of bodies `first..first + n`, for the
    /// end-of-step test of NewtonIntegrator, `beyond_margin` (empty when the collider has not
    /// run for them yet: then no body has left a margin).
    pub fn margins(&self, first: usize, n: usize) -> (&[Vec3], &[f64]) {
        match (self.ref_pos.get(first..first + n), self.sweep.get(first..first + n)) {
            (Some(r), Some(s)) => (r, s),
            _ => (&[], &[]),
        }
    }

    /// Boxes as Bo1_Sphere_Aabb / Bo1_Wall_Aabb make them, then grown by the sweep length on
    /// every side (`(pos - r) - sweep`, as YADE's bound dispatcher adds it afterwards); the
    /// spheres' in the ranges `body_cuts` makes, each on a thread of the current pool.
    /// Returns whether every body is held in one plane z = z0 (z translation blocked, no z
    /// velocity, every z equal to body 0's, no wall normal to z): then every box's z minimum is
    /// at most z0 and its maximum at least z0, and (checked again at every run) stays so while
    /// nothing outside the step unblocks or moves a body in z.
    fn update_boxes(&mut self, bodies: &Bodies, walls: &Walls, aabb_enlarge_factor: f64, iter: u64) -> bool {
        let n = bodies.len() + walls.len();
        self.sweep.resize(n, 0.0);
        self.ref_pos.resize(n, Vec3::ZERO);
        self.last_update_iter.resize(n, 0);
        self.updated_once.resize(n, false);
        for ax in 0..3 {
            self.boxes[ax].resize(n, [0.0; 2]);
        }
        self.rects.resize(n, Rect::default());
        let rule = SweepRule {
            verlet_dist: self.verlet_dist,
            min_sweep_dist_factor: self.min_sweep_dist_factor,
            target_interval: self.target_interval,
            iter,
        };
        let z0 = bodies.pos.first().map_or(0.0, |p| p.z);
        let nb = bodies.len();
        // Cuts made for another count of bodies (before bodies were added) still split the work.
        let cuts: &[usize] = &self.body_cuts;
        let usable = cuts.windows(2).all(|w| w[0] <= w[1]) && cuts.last().is_none_or(|&c| c <= nb);
        let [bx, by, bz] = &mut self.boxes;
        let all = BoxColumns {
            first: 0,
            sweep: &mut self.sweep,
            ref_pos: &mut self.ref_pos,
            last_update_iter: &mut self.last_update_iter,
            updated_once: &mut self.updated_once,
            boxes: [bx, by, bz],
            rects: &mut self.rects,
        };
        let (mut spheres, mut wall_boxes) = all.split_at(nb);
        let mut held = if cuts.is_empty() || !usable {
            spheres.spheres(bodies, &rule, aabb_enlarge_factor, z0)
        } else {
            let parts = split_at_cuts(spheres, cuts, |c, m| c.split_at(m));
            let held = std::sync::atomic::AtomicBool::new(true);
            run_parts(parts, |mut part| {
                if !part.spheres(bodies, &rule, aabb_enlarge_factor, z0) {
                    held.store(false, std::sync::atomic::Ordering::Relaxed);
                }
            });
            held.into_inner()
        };
        for w in 0..walls.len() {
            let pos = walls.pos[w];
            let sweep = rule.update(&mut wall_boxes, w, pos);
            let mut lo = Vec3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
            let mut hi = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
            let a = walls.axis[w];
            lo.set(a, pos.get(a) - sweep);
            hi.set(a, pos.get(a) + sweep);
            wall_boxes.set(w, lo, hi);
            held &= a != 2;
        }
        held
    }

    #[inline]
    fn overlap(&self, a: usize, b: usize) -> bool {
        let apart = |a: [f64; 2], b: [f64; 2]| a[1] < b[0] || b[1] < a[0];
        let (ra, rb) = (&self.rects[a].0, &self.rects[b].0);
        !apart(ra[0], rb[0])
            && !apart(ra[1], rb[1])
            && (self.z_overlaps_always || !apart(self.boxes[2][a], self.boxes[2][b]))
    }

    /// A new potential pair of boxes that overlap, stored `(min id, max id)`; a wall–sphere
    /// pair with the wall first (see `wall`). Appended now, or after the erasures of a tracked
    /// run (`Tracking::deferred`).
    fn handle_inversion(&mut self, a: u32, b: u32, ix: &mut Interactions) {
        let allowed = || self.masks.as_ref().is_none_or(|m| m.may_collide(a as usize, b as usize));
        if a != b && self.overlap(a as usize, b as usize) && allowed() && ix.find(a, b).is_none() {
            let (lo, hi) = (a.min(b), a.max(b));
            let pair = if self.first_wall.is_some_and(|w| hi >= w && lo < w) { (hi, lo) } else { (lo, hi) };
            let t = &mut self.tracking;
            if !t.deferring {
                ix.push_potential_ordered(pair.0, pair.1);
            } else if t.deferred_set.insert((lo, hi)) {
                t.deferred.push(pair);
            }
        }
    }

    /// Erases the potential slots whose boxes are apart, examining every slot: each hole is
    /// filled with the last slot, which is examined there in turn.
    fn erase_every_apart(&mut self, ix: &mut Interactions) {
        let mut k = 0;
        while k < ix.len() {
            if !ix.real[k] && !self.overlap(ix.id1[k] as usize, ix.id2[k] as usize) {
                ix.swap_remove(k);
            } else {
                k += 1;
            }
        }
    }

    /// The potential slots among the pairs that may have parted whose boxes are apart, erased
    /// as the pass over every slot erases them: in slot order, each hole filled with the last
    /// slot, which is examined there in turn.
    fn erase_apart(&mut self, ix: &mut Interactions) {
        let mut e = std::mem::take(&mut self.tracking.erase);
        e.clear();
        let t = &self.tracking;
        #[cfg(test)]
        let touching = if t.ignore_touching { &[][..] } else { &t.touching[..] };
        #[cfg(not(test))]
        let touching = &t.touching[..];
        for &(a, b) in ix.untested().iter().chain(&t.parted).chain(touching) {
            if let Some(k) = ix.find(a, b) {
                if !ix.real[k] && !self.overlap(ix.id1[k] as usize, ix.id2[k] as usize) {
                    e.push(k);
                }
            }
        }
        e.sort_unstable();
        e.dedup();
        let mut i = 0;
        while i < e.len() {
            let k = e[i];
            loop {
                let last = ix.len() - 1;
                ix.swap_remove(k);
                if k == last {
                    break;
                }
                // The slot now at k was the last: erased there too if it is one of them.
                match e[i + 1..].binary_search(&last) {
                    Ok(p) => {
                        e.remove(i + 1 + p);
                    }
                    Err(_) => break,
                }
            }
            i += 1;
        }
        self.tracking.erase = e;
    }

    fn bound_coord(&self, bd: &Bound, axis: usize) -> f64 {
        self.boxes[axis][bd.body as usize][!bd.is_min as usize]
    }

    /// Runs the collider at the start of step `iter`, with YADE's `verletDist` and
    /// `aabbEnlargeFactor` from `settings` (the Verlet distance is fixed at a full run).
    /// Walls are bodies `bodies.len()..` (see `wall`).
    pub fn run(&mut self, bodies: &Bodies, walls: &Walls, ix: &mut Interactions, settings: &Settings, iter: u64) {
        debug_assert_eq!(walls.first, bodies.len());
        let n = bodies.len() + walls.len();
        self.first_wall = (!walls.is_empty()).then_some(walls.first as u32);
        let full = self.bodies_at_last_run != Some(n);
        let aabb_enlarge_factor = settings.aabb_enlarge_factor;
        if full {
            let rmin = bodies.radius.iter().copied().fold(f64::INFINITY, f64::min);
            let setting = settings.verlet_dist;
            self.verlet_dist = if setting < 0.0 { -setting * rmin } else { setting };
            if !std::mem::take(&mut self.keep_sweeps) {
                self.updated_once.clear();
            }
        }
        let held_in_plane = self.update_boxes(bodies, walls, aabb_enlarge_factor, iter);
        self.z_overlaps_always = held_in_plane;
        // Only the pairs that may have parted are examined (`Tracking`) when every potential
        // slot overlapped on every axis the test reads now at the last run's end (a layer that
        // left its plane since makes z count again, and its list may be stale).
        let tracked = !full && self.tracked && (held_in_plane || !self.held_last);
        if tracked {
            self.tracking.deferring = true;
        } else {
            self.erase_every_apart(ix);
        }
        if full {
            self.full_sort_and_sweep(ix);
            self.z_stale = false;
            self.z_separated = self.z_list_separated();
        } else {
            // Side by side on several threads (`body_cuts`: a pool to run in).
            self.sort_x_and_y(ix, !self.body_cuts.is_empty());
            // A one-layer scene's z list: while it holds every minimum before every maximum, an
            // insertion sort moves minima only among minima and maxima among maxima, so it finds
            // no inversion, and a layer held in its plane keeps it so (`update_boxes`). Its halves'
            // order then matters to no pair, now or later, and the sort (a third of a run) is
            // skipped. Should the layer leave its plane (a DOF unblocked mid-run), the list is
            // sorted from the halves as they stand; their ties may then be ordered otherwise than
            // YADE's, which sorted at every run (counted in `z_sorts_from_stale`).
            if held_in_plane && self.z_separated && !self.sort_z_always {
                self.z_stale = true;
                self.z_sorts_skipped += 1;
            } else {
                self.z_sorts_from_stale += std::mem::take(&mut self.z_stale) as u64;
                self.sort_axis(2, ix);
                self.z_separated = self.z_list_separated();
            }
        }
        if tracked {
            // A NaN coordinate stops the sorts' shifts at it, so they may not see a pair part.
            if self.tracking.saw_nan {
                self.erase_every_apart(ix);
            } else {
                self.erase_apart(ix);
            }
            let t = &mut self.tracking;
            for &(a, b) in &t.deferred {
                ix.push_potential_ordered(a, b);
            }
            t.deferring = false;
            t.deferred.clear();
            t.deferred_set.clear();
        }
        ix.clear_untested();
        let t = &mut self.tracking;
        t.parted.clear();
        std::mem::swap(&mut t.touching, &mut t.touching_next);
        t.touching_next.clear();
        self.tracked = !std::mem::take(&mut t.saw_nan);
        self.held_last = held_in_plane;
        self.bodies_at_last_run = Some(n);
        self.run_requested = false;
        self.runs += 1;
    }

    /// Whether the z bound list holds every minimum before every maximum.
    fn z_list_separated(&self) -> bool {
        let v = &self.bounds[2];
        let first_max = v.iter().position(|b| !b.is_min).unwrap_or(v.len());
        v[first_max..].iter().all(|b| !b.is_min)
    }

    fn full_sort_and_sweep(&mut self, ix: &mut Interactions) {
        let n = self.boxes[0].len() as u32;
        for axis in 0..3 {
            let mut v: Vec<Bound> = (0..n)
                .flat_map(|b| {
                    [Bound { coord: 0.0, body: b, is_min: true }, Bound { coord: 0.0, body: b, is_min: false }]
                })
                .collect();
            for bd in v.iter_mut() {
                bd.coord = self.bound_coord(bd, axis);
            }
            // libstdc++'s std::sort, unstable: ties (walls' infinite bounds, touching boxes) end
            // in YADE's order.
            std_sort(&mut v, &|a: &Bound, b: &Bound| a.less(b));
            for p in 0..v.len() {
                self.tracking.saw_nan |= v[p].coord.is_nan();
                note_touching(&v, p, &mut self.tracking.touching_next);
            }
            self.bounds[axis] = v;
        }
        let v = std::mem::take(&mut self.bounds[0]);
        for i in 0..v.len() {
            if !v[i].is_min {
                continue;
            }
            let mut j = i + 1;
            while j < v.len() && v[j].body != v[i].body {
                if v[j].is_min {
                    self.handle_inversion(v[i].body, v[j].body, ix);
                }
                j += 1;
            }
        }
        self.bounds[0] = v;
    }

    /// Sorts axis `axis`'s bound list, recording what its shifts found in `ev`; reads only
    /// the boxes, so the x and y sorts of one run may run side by side (`sort_x_and_y`).
    fn insertion_sort(&self, v: &mut [Bound], axis: usize, ev: &mut SortEvents) {
        // Each bound takes its new coordinate as the sort reaches it: the ones before it, all it
        // is compared with, have theirs already (one pass over the list instead of two).
        // `last` is v[i - 1] as the previous bound left it, kept in registers: read back from
        // the list, the bound just stored field by field waited for its stores (a quarter of
        // the sort at 28k spheres after the peak, where the collider runs at most steps).
        // A bound passing another is a pair's boxes meeting (a minimum passing a maximum) or
        // parting (a maximum passing a minimum, `Tracking::parted`) on this axis.
        let mut last: Option<Bound> = None;
        let mut nan = false;
        for i in 0..v.len() {
            #[cfg(target_arch = "x86_64")]
            if let Some(ahead) = v.get(i + PREFETCH_AHEAD) {
                // SAFETY: a prefetch is only a hint; the address is of an element of `boxes`.
                unsafe {
                    use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
                    let p = self.boxes[axis].as_ptr().add(ahead.body as usize);
                    _mm_prefetch(p as *const i8, _MM_HINT_T0);
                }
            }
            let mut vi = v[i];
            vi.coord = self.bound_coord(&vi, axis);
            nan |= vi.coord.is_nan();
            match last {
                Some(prev) if prev.greater(&vi) => {
                    // Out of order: shift, as the plain insertion sort does.
                    v[i] = prev;
                    ev.passed(&vi, &prev);
                    let mut j = i - 1;
                    while j > 0 && v[j - 1].greater(&vi) {
                        v[j] = v[j - 1];
                        let other = v[j - 1];
                        ev.passed(&vi, &other);
                        j -= 1;
                    }
                    v[j] = vi;
                    note_touching(v, j, &mut ev.touching);
                    // v[i] now holds `prev`, which stays the last.
                }
                Some(prev) => {
                    v[i] = vi;
                    last = Some(vi);
                    if prev.coord == vi.coord {
                        note_touching(v, i, &mut ev.touching);
                    }
                }
                None => {
                    v[i] = vi;
                    last = Some(vi);
                }
            }
        }
        ev.saw_nan |= nan;
    }

    /// Sorts one axis and applies what it found.
    fn sort_axis(&mut self, axis: usize, ix: &mut Interactions) {
        let (mut v, mut ev) = (std::mem::take(&mut self.bounds[axis]), std::mem::take(&mut self.sort_events[0]));
        self.insertion_sort(&mut v, axis, &mut ev);
        self.bounds[axis] = v;
        self.apply(&mut ev, ix);
        self.sort_events[0] = ev;
    }

    /// The x and y sorts, side by side on the current pool's threads when `side_by_side`. What
    /// each found is applied after both, x's first: the same calls in the same order as
    /// sorting x, applying, sorting y, applying, because a sort reads only the boxes and
    /// applying reads nothing a sort writes (the pairs met are tested against the boxes, the
    /// masks and the container, which only applying changes).
    fn sort_x_and_y(&mut self, ix: &mut Interactions, side_by_side: bool) {
        if !side_by_side {
            self.sort_axis(0, ix);
            self.sort_axis(1, ix);
            return;
        }
        let (mut vx, mut vy) = (std::mem::take(&mut self.bounds[0]), std::mem::take(&mut self.bounds[1]));
        let [mut ex, mut ey] = std::mem::take(&mut self.sort_events);
        let this = &*self;
        crate::parallel::join(|| this.insertion_sort(&mut vx, 0, &mut ex), || this.insertion_sort(&mut vy, 1, &mut ey));
        (self.bounds[0], self.bounds[1]) = (vx, vy);
        self.apply(&mut ex, ix);
        self.apply(&mut ey, ix);
        self.sort_events = [ex, ey];
    }

    /// What a sort found, in the order found: the pairs whose boxes met (each a potential slot
    /// if new, see `handle_inversion`), parted and touch. Leaves `ev` empty.
    fn apply(&mut self, ev: &mut SortEvents, ix: &mut Interactions) {
        for &(a, b) in &ev.met {
            self.handle_inversion(a, b, ix);
        }
        let t = &mut self.tracking;
        t.parted.extend_from_slice(&ev.parted);
        t.touching_next.extend_from_slice(&ev.touching);
        t.saw_nan |= ev.saw_nan;
        ev.met.clear();
        ev.parted.clear();
        ev.touching.clear();
        ev.saw_nan = false;
    }
}

/// What one axis's insertion sort found, in the order found (see `Collider::apply`).
#[derive(Clone, Debug, Default)]
struct SortEvents {
    /// (moving minimum, the maximum it passed): boxes that may have met.
    met: Vec<(u32, u32)>,
    /// (moving maximum, the minimum it passed): boxes that may have parted (`Tracking::parted`).
    parted: Vec<(u32, u32)>,
    /// Touching pairs (`Tracking::touching`).
    touching: Vec<(u32, u32)>,
    saw_nan: bool,
}

impl SortEvents {
    /// `moving` was shifted below `other` in a sort.
    #[inline(always)]
    fn passed(&mut self, moving: &Bound, other: &Bound) {
        if moving.is_min && !other.is_min {
            self.met.push((moving.body, other.body));
        } else if !moving.is_min && other.is_min {
            self.parted.push((moving.body, other.body));
        }
    }
}

/// How many bounds ahead the sort asks for a box (24 and 48 measured alike at 28k spheres).
const PREFETCH_AHEAD: usize = 48;

/// If `v[p]` is a minimum, the pairs it makes with the maxima before it at its coordinate
/// (boxes that touch, the maximum first: `Tracking::touching`).
#[inline(always)]
fn note_touching(v: &[Bound], p: usize, out: &mut Vec<(u32, u32)>) {
    let b = v[p];
    if !b.is_min {
        return;
    }
    let mut q = p;
    while q > 0 && v[q - 1].coord == b.coord {
        if !v[q - 1].is_min && v[q - 1].body != b.body {
            out.push((v[q - 1].body, b.body));
        }
        q -= 1;
    }
}

#[cfg(test)]
mod margin_tests {
    use super::*;

    /// The nine mask combinations measured in YADE 2023.02a (two overlapping spheres, one
    /// step): (mask a, mask b, avoidSelfInteractionMask, a pair made).
    #[test]
    fn collision_masks_as_yade_measured_them() {
        let measured = [
            (1, 1, 0, true),
            (1, 2, 0, false),
            (3, 2, 0, true),
            (2, 2, 2, false),
            (3, 2, 2, true),
            (3, 3, 1, false),
            (3, 3, 4, true),
            (6, 5, 4, true),
            (5, 5, 4, false),
        ];
        for (a, b, avoid, pair) in measured {
            let m = CollisionMasks { group: vec![a, b], avoid_self_interaction: avoid };
            assert_eq!(m.may_collide(0, 1), pair, "masks {a}, {b}, avoid {avoid}");
        }
    }

    /// The sweep a body's first box gets, as YADE 2023.02a gave it to four spheres of r = 1 mm
    /// (verletDist 0.5 mm) whose scene's first collider run came at step N: the Verlet
    /// distance at N = 0; minSweepDistFactor times it at N = 1, 2, 5, 7, 50, 1000, for
    /// factors 0.3, 0.1 and 0 (the probe of docs/windows.md, "The collider at the first step").
    #[test]
    fn a_first_box_after_step_zero_gets_the_smallest_sweep() {
        use crate::material::CohFrictMaterial;
        use crate::scene::SphereSpec;
        let materials = [CohFrictMaterial::default()];
        let mut bodies = Bodies::default();
        for (x, y) in [(0.003, 0.001), (0.0055, 0.001), (0.05, 0.02), (-0.01, 0.0)] {
            bodies.push(&SphereSpec::at([x, y, 0.0], 0.001, 0), &materials);
        }
        let settings = Settings::default();
        for (factor, n, want) in [(0.1, 0, 0.0005), (0.1, 1, 5e-5), (0.1, 1000, 5e-5), (0.3, 7, 0.00015), (0.0, 7, 0.0)]
        {
            let mut c = Collider { min_sweep_dist_factor: factor, ..Collider::default() };
            let mut ix = Interactions::default();
            c.run(&bodies, &Walls { first: 4, ..Walls::default() }, &mut ix, &settings, n);
            let (_, sweeps) = c.margins(0, 4);
            assert!(sweeps.iter().all(|&s| s == want), "factor {factor}, step {n}: {sweeps:?}");
        }
    }

    /// `beyond_margin` decides as the plain definition does, NaN and zero sweeps included.
    #[test]
    fn beyond_margin_is_the_largest_distance_test() {
        let plain = |p: Vec3, r: Vec3, s: f64| {
            let dist = (p - r).max_abs();
            dist != 0.0 && dist >= s
        };
        let tiny = f64::from_bits(1);
        let values = [0.0, -0.0, tiny, -tiny, 1e-300, 0.1, -0.1, 0.25, -0.3, 1.0, f64::NAN, f64::INFINITY];
        let r = Vec3::new(0.0, 0.0, 0.0);
        for &x in &values {
            for &y in &values {
                for &z in &values {
                    for s in [0.0, tiny, 1e-300, 0.1, 0.25, 1.0, f64::NAN] {
                        let p = Vec3::new(x, y, z);
                        assert_eq!(beyond_margin(p, r, s), plain(p, r, s), "{p:?} sweep {s}");
                    }
                }
            }
        }
    }
}

/// The tracked runs (only the pairs that may have parted examined) against the pass over every
/// potential slot, run by run on the same motions: the same container, slot for slot. The
/// scenes put boxes exactly touching (lattice positions, no sweep), part pairs that touched,
/// turn real slots back to potential, make a coordinate NaN for a run and move walls; one keeps
/// a layer in its plane (the z list skipped). The controls, a tracked collider that forgets the
/// slots reset to potential and one that leaves out the touching pairs, must fail.
#[cfg(test)]
mod tracking_tests {
    use super::*;
    use crate::material::CohFrictMaterial;
    use crate::scene::{BlockedDofs, SphereSpec};
    use crate::wall::WallSpec;

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }
    }

    fn columns(ix: &Interactions) -> Vec<(u32, u32, bool)> {
        (0..ix.len()).map(|k| (ix.id1[k], ix.id2[k], ix.real[k])).collect()
    }

    /// Runs `runs` collider runs on a random lattice scene with both colliders and compares
    /// them; `sabotage` makes the tracked one forget the slots made potential outside it.
    #[derive(Clone, Copy, PartialEq)]
    enum Sabotage {
        None,
        ForgetResets,
        IgnoreTouching,
    }

    fn compare(seed: u64, planar: bool, verlet: f64, with_walls: bool, sabotage: Sabotage) -> Result<usize, String> {
        let mut rng = Rng(seed);
        let materials = [CohFrictMaterial::default()];
        let mut bodies = Bodies::default();
        let n = 60;
        // Radius 1/8 on a lattice of 1/4: neighbours' boxes touch exactly when no sweep is added.
        for _ in 0..n {
            let (x, y) = (rng.below(12) as f64 * 0.25, rng.below(12) as f64 * 0.25);
            let z = if planar { 0.0 } else { rng.below(4) as f64 * 0.25 };
            bodies.push(&SphereSpec::at([x, y, z], 0.125, 0), &materials);
            if planar {
                *bodies.blocked.last_mut().unwrap() = BlockedDofs(4);
            }
        }
        let mut walls = Walls { first: n, ..Walls::default() };
        if with_walls {
            let spec = WallSpec { position: -0.5, axis: 1, sense: 0, vel: Vec3::ZERO, material: Default::default() };
            walls.push(&spec);
        }
        let settings = Settings { verlet_dist: verlet, ..Settings::default() };
        let (mut tracked, mut every) = (Collider::default(), Collider::default());
        tracked.tracking.ignore_touching = sabotage == Sabotage::IgnoreTouching;
        let (mut a, mut b) = (Interactions::default(), Interactions::default());
        let mut erased = 0;
        let mut nan_at: Option<(usize, f64)> = None;
        for iter in 0..200u64 {
            tracked.run(&bodies, &walls, &mut a, &settings, iter);
            every.untrack();
            let before = b.len();
            every.run(&bodies, &walls, &mut b, &settings, iter);
            erased += before.saturating_sub(b.len());
            if columns(&a) != columns(&b) {
                return Err(format!("seed {seed}, run {iter}: the containers differ"));
            }
            // Contacts made and broken: a few potential slots made real, a few real ones reset.
            for _ in 0..3 {
                if a.is_empty() {
                    break;
                }
                let k = rng.below(a.len() as u64) as usize;
                if a.real[k] {
                    a.reset(k);
                    b.reset(k);
                    if sabotage == Sabotage::ForgetResets {
                        a.clear_untested();
                    }
                } else {
                    a.real[k] = true;
                    b.real[k] = true;
                }
            }
            // Moves of a lattice step (exact), so boxes part from touching and meet again.
            for _ in 0..4 {
                let i = rng.below(n as u64) as usize;
                let ax = rng.below(if planar { 2 } else { 3 }) as usize;
                let d = if rng.below(2) == 0 { 0.25 } else { -0.25 };
                let mut p = bodies.pos[i];
                p.set(ax, p.get(ax) + d);
                bodies.pos[i] = p;
            }
            if with_walls && iter % 7 == 0 {
                walls.pos[0].y += 0.25;
            }
            // A coordinate NaN for one run (as at a blow-up's first step), then finite again.
            if let Some((i, x)) = nan_at.take() {
                bodies.pos[i].x = x;
            } else if iter % 50 == 20 {
                let i = rng.below(n as u64) as usize;
                nan_at = Some((i, bodies.pos[i].x));
                bodies.pos[i].x = f64::NAN;
            }
        }
        Ok(erased)
    }

    #[test]
    fn a_tracked_run_erases_and_appends_as_the_pass_over_every_slot() {
        let mut erased = 0;
        for seed in 1..=12u64 {
            for (planar, verlet, walls) in
                [(false, 0.0, false), (true, 0.0, false), (false, 0.0, true), (true, 0.03, true)]
            {
                let s = seed * 7919 + planar as u64 * 2 + walls as u64;
                erased += compare(s, planar, verlet, walls, Sabotage::None).unwrap();
            }
        }
        assert!(erased > 1000, "the scenes must erase parted pairs: {erased}");
    }

    #[test]
    fn the_controls_forgetting_reset_or_touching_pairs_are_caught() {
        for sabotage in [Sabotage::ForgetResets, Sabotage::IgnoreTouching] {
            let caught = (1..=12u64).any(|seed| {
                [(false, false), (true, false), (false, true)]
                    .iter()
                    .any(|&(planar, walls)| compare(seed * 104_729, planar, 0.0, walls, sabotage).is_err())
            });
            assert!(caught, "a tracked collider with a sabotage must differ somewhere");
        }
    }
}

#[cfg(test)]
mod box_split_tests {
    use super::*;
    use crate::material::CohFrictMaterial;
    use crate::scene::SphereSpec;
    use crate::wall::WallSpec;

    /// Boxes made in ranges on a team's threads (`body_cuts`, as on several threads) are the
    /// boxes made in one pass: every run of a scene whose bodies move leaves the same boxes,
    /// sweep history and container. A range's local index off by its start, or a cut range
    /// left unboxed, would show here.
    #[test]
    fn boxes_made_in_ranges_on_threads_are_the_boxes_made_in_one_pass() {
        let materials = [CohFrictMaterial::default()];
        let mut bodies = Bodies::default();
        let n = 50;
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % 1000) as f64 / 1000.0
        };
        for _ in 0..n {
            bodies.push(&SphereSpec::at([next() * 3.0, next() * 3.0, next()], 0.1 + 0.1 * next(), 0), &materials);
        }
        let mut walls = Walls { first: n, ..Walls::default() };
        walls.push(&WallSpec { position: -0.5, axis: 1, sense: 0, vel: Vec3::ZERO, material: Default::default() });
        let settings = Settings { verlet_dist: 0.05, ..Settings::default() };
        let team = crate::team::Team::new(3).unwrap();
        let (mut one, mut split) = (Collider::default(), Collider::default());
        split.body_cuts = vec![17, 40];
        let (mut a, mut b) = (Interactions::default(), Interactions::default());
        for iter in 0..60u64 {
            one.run(&bodies, &walls, &mut a, &settings, iter);
            team.install(|| split.run(&bodies, &walls, &mut b, &settings, iter));
            assert_eq!(
                format!("{:?}", (&one.boxes, &one.sweep, &one.ref_pos)),
                format!("{:?}", (&split.boxes, &split.sweep, &split.ref_pos)),
                "run {iter}"
            );
            assert_eq!((&a.id1, &a.id2), (&b.id1, &b.id2), "run {iter}");
            for i in 0..n {
                let mut p = bodies.pos[i];
                p.x += 0.02 * (next() - 0.5);
                p.y += 0.02 * (next() - 0.5);
                bodies.pos[i] = p;
            }
        }
        assert!(!a.is_empty() && one.runs == 60);
    }
}
