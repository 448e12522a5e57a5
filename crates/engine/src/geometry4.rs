//! The 3D sphere–sphere geometry (spec 2) of four contacts at once, for the slots that are not
//! fresh and whose twist and bending nobody reads (no moment law): `contact::update_geometry`
//! with the same IEEE operations in the same order per lane, so the same bits. Why: one contact's
//! geometry is one long chain (a square root, then four divisions), and four chains in the same
//! instructions share those latencies (as the planar kernel's `geometry4` does).

use crate::contact::ShearIncrement;
use crate::interactions::Slots;
use crate::lanes::{Wide, V3};
use crate::scene::Kinematics;

/// `contact::update_geometry(.., is_new: false, track_rotations: false)` of the four slots
/// `base + js[l]`; each increment goes to `incs[js[l]]`.
#[inline(always)]
pub fn geometry4<W: Wide>(
    ix: &mut Slots<'_>,
    base: usize,
    js: [usize; 4],
    b: &Kinematics<'_>,
    dt: f64,
    incs: &mut [ShearIncrement],
) {
    let (ks, i1, i2) = ix.four(base, js);
    let (x1, x2) = (V3::<W>::gather(|l| b.pos[i1[l]]), V3::<W>::gather(|l| b.pos[i2[l]]));
    let (r1, r2) = (W::gather(|l| b.radius[i1[l]]), W::gather(|l| b.radius[i2[l]]));
    let n_old = V3::<W>::gather(|l| ix.normal[ks[l]]);

    let d = x2.sub(x1);
    let l = d.dot(d).sqrt();
    let n = d.div(l);
    let un = (r1 + r2) - l;
    let contact_point = x1.add(n.scaled_by(r1 - W::splat(0.5) * un));
    let ortho_axis = n_old.cross(n);
    let (w1, w2) = (V3::<W>::gather(|l| b.ang_vel[i1[l]]), V3::<W>::gather(|l| b.ang_vel[i2[l]]));
    let twist_axis = n_old.scaled_by(W::splat(dt * 0.5) * n_old.dot(w1.add(w2)));

    // contact::shear_increment
    let (v1, v2) = (V3::<W>::gather(|l| b.vel[i1[l]]), V3::<W>::gather(|l| b.vel[i2[l]]));
    let alpha = (r1 + r2) / (r1 + r2 - un);
    let vrel = v2.sub(v1).times(alpha).add(w2.cross(n.scaled_by(-r2))).sub(w1.cross(n.scaled_by(r1)));
    let vrel = vrel.sub(n.scaled_by(n.dot(vrel)));
    let shear = vrel.times(W::splat(dt));

    let (cp, n, un) = (contact_point.lane_vectors(), n.lane_vectors(), un.to_lanes());
    let (shear, ortho_axis, twist_axis) = (shear.lane_vectors(), ortho_axis.lane_vectors(), twist_axis.lane_vectors());
    for l in 0..4 {
        let k = ks[l];
        ix.contact_point[k] = cp[l];
        ix.normal[k] = n[l];
        ix.un[k] = un[l];
        incs[js[l]] = ShearIncrement { shear: shear[l], ortho_axis: ortho_axis[l], twist_axis: twist_axis[l] };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{update_geometry, PairState};
    use crate::interactions::Interactions;
    use crate::math::{Quat, Vec3};

    /// Pseudo-random numbers in [-1, 1) (xorshift; the test needs no crate).
    struct Noise(u64);
    impl Noise {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
        fn vec(&mut self, scale: f64) -> Vec3 {
            Vec3::new(self.next() * scale, self.next() * scale, self.next() * scale)
        }
    }

    /// Four lanes of every kind give `update_geometry`'s bits in every field it writes and
    /// returns, on random touching pairs with random old normals.
    fn same_as_scalar<W: Wide>() {
        let mut rng = Noise(0x9e37_79b9_7f4a_7c15);
        let n = 40;
        let pos: Vec<Vec3> = (0..n).map(|_| rng.vec(3e-3)).collect();
        let vel: Vec<Vec3> = (0..n).map(|_| rng.vec(0.2)).collect();
        let ang_vel: Vec<Vec3> = (0..n).map(|_| rng.vec(50.0)).collect();
        let radius: Vec<f64> = (0..n).map(|_| 1e-3 * (1.5 + rng.next())).collect();
        let (ori, material) = (vec![Quat::IDENTITY; n], vec![0; n]);
        let b = Kinematics { pos: &pos, vel: &vel, ang_vel: &ang_vel, ori: &ori, radius: &radius, material: &material };
        let mut c = Interactions::default();
        for i in 0..n as u32 {
            for j in [(i + 1) % n as u32, (i + 7) % n as u32] {
                let k = c.push_potential(i, j);
                c.normal[k] = rng.vec(1.0).normalized();
            }
        }
        let mut scalar = c.clone();
        let dt = 1.3e-7;
        let slots = c.len();
        let mut incs = vec![ShearIncrement::default(); slots];
        for base in (0..slots - 8).step_by(8) {
            geometry4::<W>(&mut c.slots(), base, [0, 2, 3, 7], &b, dt, &mut incs[base..]);
        }
        let mut ix = scalar.slots();
        for base in (0..slots - 8).step_by(8) {
            for j in [0, 2, 3, 7] {
                let k = base + j;
                let p = PairState::gather(&b, ix.id1[k] as usize, ix.id2[k] as usize, false);
                let want = update_geometry(&mut ix, k, &p, dt, false, false);
                let got = incs[k];
                let bits = |v: Vec3| v.to_array().map(f64::to_bits);
                for (g, w) in
                    [(got.shear, want.shear), (got.ortho_axis, want.ortho_axis), (got.twist_axis, want.twist_axis)]
                {
                    assert_eq!(bits(g), bits(w), "slot {k}");
                }
                assert_eq!(bits(c.normal[k]), bits(ix.normal[k]), "slot {k}");
                assert_eq!(bits(c.contact_point[k]), bits(ix.contact_point[k]), "slot {k}");
                assert_eq!(c.un[k].to_bits(), ix.un[k].to_bits(), "slot {k}");
            }
        }
        // The other slots were not touched.
        assert!(c.un.iter().enumerate().all(|(k, &u)| [0, 2, 3, 7].contains(&(k % 8)) || u == 0.0));
    }

    #[test]
    fn four_lanes_give_the_scalar_geometry() {
        same_as_scalar::<crate::lanes::F4>();
    }

    /// The AVX lanes, where the CPU has them (the only place they run).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_lanes_give_the_scalar_geometry() {
        if !crate::isa::has_v3() {
            eprintln!("this CPU has no AVX2: the AVX lanes never run here");
            return;
        }
        same_as_scalar::<crate::lanes::F4x>();
    }
}
