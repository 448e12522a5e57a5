//! Bonds as a script makes them before step 0: `createInteraction` for a list of pairs (with
//! physics set on each, or cohesion from the materials), or by distance for one step
//! (setCohesionNow with enlarged detection factors, docs/model.md 1.6).

use super::{CohesionLatch, Simulation};
use crate::contact::{self, PairState};
use crate::material::BondPhysics;
use crate::settings::BondSettings;

/// How an initial bond starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BondStart<'a> {
    /// Loaded by its initial overlap or gap (docs/model.md 1.6: no equilibrium offset).
    AsLaid,
    /// `unp` set to the initial overlap (`penetrationDepth`): every force starts at zero.
    StressFree,
    /// `unp = -(x2 - x1).norm() + r1 + r2`, as scripts often write it: the same overlap by
    /// another sum, which can differ from `penetrationDepth` in its last bit.
    RadiiMinusDistance,
    /// One `unp` per pair, as given.
    Given(&'a [f64]),
}

/// How an initial bond list becomes cohesive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BondCohesion<'a> {
    /// One physics per pair, set on `i.phys` right after `createInteraction`: cohesive at once.
    Physics(&'a [BondPhysics]),
    /// `i.phys.initCohesion = True` on each: made cohesive from the materials in the next step.
    InitCohesion,
    /// `Ip2.setCohesionNow = True` after the list is made: the next step bonds every pair the
    /// physics functor visits, the listed ones and any other contact found then (docs/model.md 3.2).
    SetCohesionNow,
}

impl Simulation {
    /// Ip2.setCohesionNow = True: bonds every pair the physics functor visits in one iteration.
    pub fn set_cohesion_now(&mut self) {
        self.cohesion_now = CohesionLatch { set: true, iter: None };
    }

    /// YADE's `createInteraction(a, b)`: geometry and physics made now, at any distance, appended
    /// to the container. Returns the slot. Spheres only (a wall's contacts come from the
    /// collider).
    pub fn create_interaction(&mut self, a: usize, b: usize) -> usize {
        let k = match self.interactions.find(a as u32, b as u32) {
            Some(k) => k,
            None => self.interactions.push_potential(a as u32, b as u32),
        };
        let (i1, i2) = (self.interactions.id1[k] as usize, self.interactions.id2[k] as usize);
        let p = PairState::gather(&self.bodies.kinematics(), i1, i2, true);
        // The increment of a geometry made outside the loop is not used: the next step remakes it.
        let _ = contact::update_geometry(
            &mut self.interactions.slots(),
            k,
            &p,
            self.settings.dt,
            true,
            self.track_rotations,
        );
        self.physics_functor(k, &p, false);
        k
    }

    /// Sets the per-bond options on every real interaction (as a script does after bonding).
    pub fn apply_bond_settings(&mut self, s: BondSettings) {
        let ix = &mut self.interactions;
        for k in 0..ix.len() {
            if ix.real[k] {
                ix.unp_max[k] = s.unp_max;
                ix.cohesion_disables_friction[k] = s.cohesion_disables_friction;
            }
        }
    }

    /// Bonds each pair as a script does with `createInteraction` before step 0: geometry and
    /// physics made now, at any distance, and made cohesive as `cohesion` says (docs/model.md 3.2).
    /// `StressFree` sets `unp` to the initial overlap, so that the bond starts unloaded. Then
    /// `settings` go on every real interaction, and `unp_max` (one per pair, if given) on each
    /// bond, as a script setting `i.phys.unpMax` pair by pair.
    pub fn bond(
        &mut self,
        pairs: &[[usize; 2]],
        cohesion: BondCohesion<'_>,
        start: BondStart<'_>,
        settings: BondSettings,
        unp_max: Option<&[f64]>,
    ) {
        let mut slots = Vec::with_capacity(if unp_max.is_some() { pairs.len() } else { 0 });
        for (n, &[a, b]) in pairs.iter().enumerate() {
            let k = self.create_interaction(a, b);
            if unp_max.is_some() {
                slots.push(k);
            }
            let ix = &mut self.interactions;
            match cohesion {
                BondCohesion::Physics(p) => {
                    let o = p[n];
                    ix.kn[k] = o.kn;
                    ix.ks[k] = o.ks;
                    ix.tan_friction[k] = o.tan_friction;
                    ix.normal_adhesion[k] = o.normal_adhesion;
                    ix.shear_adhesion[k] = o.shear_adhesion;
                    ix.fragile[k] = o.fragile;
                    ix.cohesion_broken[k] = false;
                }
                BondCohesion::InitCohesion => ix.init_cohesion[k] = true,
                BondCohesion::SetCohesionNow => {}
            }
            match start {
                BondStart::AsLaid => {}
                BondStart::StressFree => ix.unp[k] = ix.un[k],
                BondStart::RadiiMinusDistance => {
                    let (p1, p2) = (self.bodies.pos[a], self.bodies.pos[b]);
                    // Python's left-to-right: (-(d.norm()) + r1) + r2.
                    ix.unp[k] = -(p2 - p1).norm() + self.bodies.radius[a] + self.bodies.radius[b];
                }
                BondStart::Given(unp) => ix.unp[k] = unp[n],
            }
        }
        self.apply_bond_settings(settings);
        if let Some(u) = unp_max {
            // (A slot stays where it is until an erase: nothing has been erased yet.)
            for (&k, &v) in slots.iter().zip(u) {
                self.interactions.unp_max[k] = v;
            }
        }
        if cohesion == BondCohesion::SetCohesionNow {
            self.set_cohesion_now();
        }
    }

    /// Bonding by distance in the next step (docs/model.md 1.6): Ig2.interactionDetectionFactor =
    /// Bo1.aabbEnlargeFactor = `factor` and setCohesionNow; `end_detection_bonding` after it.
    pub fn begin_detection_bonding(&mut self, factor: f64) {
        self.settings.detection_factor = factor;
        self.settings.aabb_enlarge_factor = factor;
        self.set_cohesion_now();
    }

    /// After the bonding step: both factors back to 1 (bonds made stay real; no new pair is
    /// found at a distance), and `settings` on every bond.
    pub fn end_detection_bonding(&mut self, settings: BondSettings) {
        self.settings.detection_factor = 1.0;
        self.settings.aabb_enlarge_factor = 1.0;
        self.apply_bond_settings(settings);
    }

    /// Body groupMask (one per sphere) and InsertionSortCollider.avoidSelfInteractionMask.
    pub fn set_collision_masks(&mut self, group: Vec<u32>, avoid_self_interaction: u32) {
        self.collider.set_masks(Some(crate::collide::CollisionMasks { group, avoid_self_interaction }));
    }

    /// The real interactions as (id1, id2), sorted.
    pub fn real_pairs(&self) -> Vec<(u32, u32)> {
        let ix = &self.interactions;
        let mut v: Vec<(u32, u32)> = (0..ix.len()).filter(|&k| ix.real[k]).map(|k| (ix.id1[k], ix.id2[k])).collect();
        v.sort_unstable();
        v
    }
}
