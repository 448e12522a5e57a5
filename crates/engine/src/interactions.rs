//! The interaction container: structure of arrays, in YADE's container order (spec 1.4).
//!
//! A slot is either *potential* (created by the collider, no geometry, no physics) or *real*.
//! Appends go to the end; removing slot k moves the last slot into k. Resetting a real slot to
//! potential keeps it where it is.

use crate::math::{Quat, Vec3};
use std::collections::HashMap;

#[derive(Clone, Debug, Default)]
pub struct Interactions {
    pub id1: Vec<u32>,
    pub id2: Vec<u32>,
    pub real: Vec<bool>,
    pub iter_made_real: Vec<u64>,
    // geometry (ScGeom6D)
    pub normal: Vec<Vec3>,
    pub un: Vec<f64>,
    pub contact_point: Vec<Vec3>,
    pub shear_inc: Vec<Vec3>,
    pub ortho_axis: Vec<Vec3>,
    pub twist_axis: Vec<Vec3>,
    pub twist: Vec<f64>,
    pub bending: Vec<Vec3>,
    pub init_ori1: Vec<Quat>,
    pub init_ori2: Vec<Quat>,
    // physics (CohFrictPhys)
    pub kn: Vec<f64>,
    pub ks: Vec<f64>,
    pub kr: Vec<f64>,
    pub ktw: Vec<f64>,
    pub tan_friction: Vec<f64>,
    pub max_roll_pl: Vec<f64>,
    pub max_twist_pl: Vec<f64>,
    pub moment_rotation_law: Vec<bool>,
    pub normal_adhesion: Vec<f64>,
    pub shear_adhesion: Vec<f64>,
    pub fragile: Vec<bool>,
    pub cohesion_broken: Vec<bool>,
    pub init_cohesion: Vec<bool>,
    pub cohesion_disables_friction: Vec<bool>,
    pub unp: Vec<f64>,
    pub unp_max: Vec<f64>,
    pub normal_force: Vec<Vec3>,
    pub shear_force: Vec<Vec3>,
    pub moment_twist: Vec<Vec3>,
    pub moment_bending: Vec<Vec3>,
    index: HashMap<(u32, u32), usize>,
}

macro_rules! for_each_column {
    ($self:ident, $m:ident $(, $arg:expr)*) => {
        $self.id1.$m($($arg),*); $self.id2.$m($($arg),*); $self.real.$m($($arg),*);
        $self.iter_made_real.$m($($arg),*); $self.normal.$m($($arg),*); $self.un.$m($($arg),*);
        $self.contact_point.$m($($arg),*); $self.shear_inc.$m($($arg),*);
        $self.ortho_axis.$m($($arg),*); $self.twist_axis.$m($($arg),*); $self.twist.$m($($arg),*);
        $self.bending.$m($($arg),*); $self.init_ori1.$m($($arg),*); $self.init_ori2.$m($($arg),*);
        $self.kn.$m($($arg),*); $self.ks.$m($($arg),*); $self.kr.$m($($arg),*);
        $self.ktw.$m($($arg),*); $self.tan_friction.$m($($arg),*); $self.max_roll_pl.$m($($arg),*);
        $self.max_twist_pl.$m($($arg),*); $self.moment_rotation_law.$m($($arg),*);
        $self.normal_adhesion.$m($($arg),*); $self.shear_adhesion.$m($($arg),*);
        $self.fragile.$m($($arg),*); $self.cohesion_broken.$m($($arg),*);
        $self.init_cohesion.$m($($arg),*); $self.cohesion_disables_friction.$m($($arg),*);
        $self.unp.$m($($arg),*); $self.unp_max.$m($($arg),*); $self.normal_force.$m($($arg),*);
        $self.shear_force.$m($($arg),*); $self.moment_twist.$m($($arg),*);
        $self.moment_bending.$m($($arg),*);
    };
}

impl Interactions {
    pub fn len(&self) -> usize {
        self.id1.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id1.is_empty()
    }

    pub fn find(&self, a: u32, b: u32) -> Option<usize> {
        self.index.get(&(a.min(b), a.max(b))).copied()
    }

    /// Appends a potential pair, stored as `(min id, max id)`. Returns its slot.
    pub fn push_potential(&mut self, a: u32, b: u32) -> usize {
        let (id1, id2) = (a.min(b), a.max(b));
        let k = self.len();
        self.id1.push(id1);
        self.id2.push(id2);
        self.real.push(false);
        self.iter_made_real.push(0);
        self.normal.push(Vec3::ZERO);
        self.un.push(0.0);
        self.contact_point.push(Vec3::ZERO);
        self.shear_inc.push(Vec3::ZERO);
        self.ortho_axis.push(Vec3::ZERO);
        self.twist_axis.push(Vec3::ZERO);
        self.twist.push(0.0);
        self.bending.push(Vec3::ZERO);
        self.init_ori1.push(Quat::IDENTITY);
        self.init_ori2.push(Quat::IDENTITY);
        self.kn.push(0.0);
        self.ks.push(0.0);
        self.kr.push(0.0);
        self.ktw.push(0.0);
        self.tan_friction.push(0.0);
        self.max_roll_pl.push(0.0);
        self.max_twist_pl.push(0.0);
        self.moment_rotation_law.push(false);
        self.normal_adhesion.push(0.0);
        self.shear_adhesion.push(0.0);
        self.fragile.push(true);
        self.cohesion_broken.push(true);
        self.init_cohesion.push(false);
        self.cohesion_disables_friction.push(false);
        self.unp.push(0.0);
        self.unp_max.push(0.0);
        self.normal_force.push(Vec3::ZERO);
        self.shear_force.push(Vec3::ZERO);
        self.moment_twist.push(Vec3::ZERO);
        self.moment_bending.push(Vec3::ZERO);
        self.index.insert((id1, id2), k);
        k
    }

    /// Drops geometry and physics; the slot stays, as a potential pair.
    pub fn reset(&mut self, k: usize) {
        self.real[k] = false;
        self.shear_force[k] = Vec3::ZERO;
        self.normal_force[k] = Vec3::ZERO;
        self.moment_twist[k] = Vec3::ZERO;
        self.moment_bending[k] = Vec3::ZERO;
        self.unp[k] = 0.0;
        self.unp_max[k] = 0.0;
        self.init_cohesion[k] = false;
        self.cohesion_disables_friction[k] = false;
    }

    /// Removes slot k by moving the last slot into it.
    pub fn swap_remove(&mut self, k: usize) {
        self.index.remove(&(self.id1[k], self.id2[k]));
        for_each_column!(self, swap_remove, k);
        if k < self.len() {
            self.index.insert((self.id1[k], self.id2[k]), k);
        }
    }

    pub fn count_real(&self) -> usize {
        self.real.iter().filter(|r| **r).count()
    }

    /// Real and still cohesive.
    pub fn is_bond(&self, k: usize) -> bool {
        self.real[k] && !self.cohesion_broken[k]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erase_moves_last_slot_into_the_hole() {
        // spec 1.4: (0,1),(1,2),(2,3),(3,4) becomes (0,1),(3,4),(2,3) once (1,2) is erased.
        let mut c = Interactions::default();
        for (a, b) in [(0, 1), (2, 1), (2, 3), (3, 4)] {
            c.push_potential(a, b);
        }
        c.swap_remove(c.find(1, 2).unwrap());
        let pairs: Vec<_> = (0..c.len()).map(|k| (c.id1[k], c.id2[k])).collect();
        assert_eq!(pairs, vec![(0, 1), (3, 4), (2, 3)]);
        assert_eq!(c.find(4, 3), Some(1));
        assert_eq!(c.find(1, 2), None);
    }
}
