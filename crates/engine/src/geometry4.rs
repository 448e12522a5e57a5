//! The 3D sphere–sphere geometry (docs/model.md 2) of four contacts at once, for the slots that are not
//! fresh and whose twist and bending nobody reads (no moment law): `contact::update_geometry`
//! with the same IEEE operations in the same order per lane, so the same bits. Why: one contact's
//! geometry is one long chain (a square root, then four divisions), and four chains in the same
//! instructions share those latencies (as the planar kernel's `geometry4` does). Then, while
//! the normal, contact point and centres are still in lanes, the law of the lanes on its common
//! path (`law4`): about sixty operations per contact (two rotations of the shear force, two
//! cross products), which four lanes do in a quarter of the instructions. 3D bench, nine
//! alternating runs each, same digest: median 175.3 -> 186.5 steps/s.

use crate::contact::{self, ContactForces, ShearIncrement};
use crate::interactions::Slots;
use crate::lanes::{Wide, V3};
use crate::scene::Kinematics;

/// `contact::update_geometry(.., is_new: false, track_rotations: false)` of the four slots
/// `base + js[l]`; each increment goes to `incs[js[l]]`. Then the law of the lanes on its common
/// path (see `law4`): returns their lanes' bits, each with its forces in `laws[js[l]]`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn geometry4<W: Wide>(
    ix: &mut Slots<'_>,
    base: usize,
    js: [usize; 4],
    b: &Kinematics<'_>,
    dt: f64,
    iter: u64,
    incs: &mut [ShearIncrement],
    laws: &mut [ContactForces],
) -> u32 {
    let (ks, i1, i2) = ix.four(base, js);
    let (x1, x2) = (V3::<W>::gather(|l| &b.pos[i1[l]]), V3::<W>::gather(|l| &b.pos[i2[l]]));
    let (r1, r2) = (W::gather(|l| b.radius[i1[l]]), W::gather(|l| b.radius[i2[l]]));
    let n_old = V3::<W>::gather(|l| &ix.normal[ks[l]]);

    let d = x2.sub(x1);
    let l = d.dot(d).sqrt();
    let n = d.div(l);
    let un = (r1 + r2) - l;
    let contact_point = x1.add(n.scaled_by(r1 - W::splat(0.5) * un));
    let ortho_axis = n_old.cross(n);
    let (w1, w2) = (V3::<W>::gather(|l| &b.ang_vel[i1[l]]), V3::<W>::gather(|l| &b.ang_vel[i2[l]]));
    let twist_axis = n_old.scaled_by(W::splat(dt * 0.5) * n_old.dot(w1.add(w2)));

    // contact::shear_increment
    let (v1, v2) = (V3::<W>::gather(|l| &b.vel[i1[l]]), V3::<W>::gather(|l| &b.vel[i2[l]]));
    let alpha = (r1 + r2) / (r1 + r2 - un);
    let vrel = v2.sub(v1).times(alpha).add(w2.cross(n.scaled_by(-r2))).sub(w1.cross(n.scaled_by(r1)));
    let vrel = vrel.sub(n.scaled_by(n.dot(vrel)));
    let shear = vrel.times(W::splat(dt));

    let g = Geometry4 { x1, x2, n, un, contact_point, shear, ortho_axis, twist_axis };
    let (cp, n, un) = (contact_point.lane_vectors(), n.lane_vectors(), un.to_lanes());
    for l in 0..4 {
        let k = ks[l];
        ix.contact_point[k] = cp[l];
        ix.normal[k] = n[l];
        ix.un[k] = un[l];
    }
    let done = law4(ix, ks, js, &g, iter, laws);
    // The increments only of the lanes whose law is still to apply (usually none).
    if done != 0xf {
        let (shear, ortho_axis, twist_axis) =
            (shear.lane_vectors(), ortho_axis.lane_vectors(), twist_axis.lane_vectors());
        for l in 0..4 {
            if done & (1 << l) == 0 {
                incs[js[l]] = ShearIncrement { shear: shear[l], ortho_axis: ortho_axis[l], twist_axis: twist_axis[l] };
            }
        }
    }
    done
}

/// What `law4` reads of the four lanes' geometry: centres, then the new normal, overlap and
/// contact point, and the increment.
struct Geometry4<W> {
    x1: V3<W>,
    x2: V3<W>,
    n: V3<W>,
    un: W,
    contact_point: V3<W>,
    shear: V3<W>,
    ortho_axis: V3<W>,
    twist_axis: V3<W>,
}

/// `contact::apply_law` of four slots whose geometry `g` was just computed, for the lanes on
/// its common path: not made in this step, no moment law, in compression or within the normal
/// adhesion, and a shear force well inside a positive Mohr–Coulomb cap (`mohr_coulomb_cap`'s
/// shortcut). There the law changes nothing but the two forces, and each lane takes
/// `apply_law`'s operations in its order (the same functions: `contact::trial_normal_force`,
/// `trial_shear_force`, `contact_forces`), so the same bits. Those lanes' forces are stored and
/// their bits returned; the others are left untouched, for `apply_law` one by one.
#[inline(always)]
fn law4<W: Wide>(
    ix: &mut Slots<'_>,
    ks: [usize; 4],
    js: [usize; 4],
    g: &Geometry4<W>,
    iter: u64,
    laws: &mut [ContactForces],
) -> u32 {
    // The lanes not made in this step and without the moment law, and those whose cap is the
    // adhesion alone (cohesion disables friction, and there is adhesion).
    let (mut ok, mut adhesion_only) = (0xf, 0);
    for (l, &k) in ks.iter().enumerate() {
        ok &= !((((ix.iter_made_real[k] == iter) | ix.moment_rotation_law[k]) as u32) << l);
        adhesion_only |= ((ix.cohesion_disables_friction[k] & (ix.shear_adhesion[k] != 0.0)) as u32) << l;
    }
    if ok == 0 {
        return 0;
    }
    let fn_ = contact::trial_normal_force(W::gather(|l| ix.kn[ks[l]]), g.un, W::gather(|l| ix.unp[ks[l]]));
    ok &= (-fn_).le_mask(W::gather(|l| ix.normal_adhesion[ks[l]]));
    let s0 = V3::<W>::gather(|l| &ix.shear_force[ks[l]]);
    let inc = contact::Increment { shear: g.shear, ortho_axis: g.ortho_axis, twist_axis: g.twist_axis };
    let s = contact::trial_shear_force(s0, &inc, W::gather(|l| ix.ks[ks[l]]));
    let fs_squared = s.dot(s);
    // The cap before `max(0, .)`: where it is positive the max is the cap itself.
    let adhesion = W::gather(|l| ix.shear_adhesion[ks[l]]);
    let max_fs = W::select(adhesion_only, adhesion, adhesion + fn_ * W::gather(|l| ix.tan_friction[ks[l]]));
    let m2 = max_fs * max_fs;
    ok &= W::splat(0.0).lt_mask(max_fs)
        & W::splat(contact::CAP_SQUARED_MIN).lt_mask(m2)
        & fs_squared.lt_mask(m2 * W::splat(contact::INSIDE_CAP));
    if ok == 0 {
        return 0;
    }
    let nf = g.n.scaled_by(fn_);
    let [f, t1, t2] = contact::contact_forces(nf, s, g.contact_point, g.x1, g.x2);
    let (s, nf, f) = (s.lane_vectors(), nf.lane_vectors(), f.lane_vectors());
    let (t1, t2) = (t1.lane_vectors(), t2.lane_vectors());
    for l in 0..4 {
        if ok & (1 << l) != 0 {
            let k = ks[l];
            ix.shear_force[k] = s[l];
            ix.normal_force[k] = nf[l];
            laws[js[l]] = ContactForces { force: f[l], torque1: t1[l], torque2: t2[l] };
        }
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{update_geometry, PairState};
    use crate::interactions::Interactions;
    use crate::math::{Quat, Vec3};
    use crate::scene::Bodies;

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

    /// `n` spheres at random in a few millimetres, most of them touching some others (only
    /// the columns the contact pass reads).
    fn random_bodies(rng: &mut Noise, n: usize) -> Bodies {
        let pos = (0..n).map(|_| rng.vec(3e-3)).collect();
        let vel = (0..n).map(|_| rng.vec(0.2)).collect();
        let ang_vel = (0..n).map(|_| rng.vec(50.0)).collect();
        let radius = (0..n).map(|_| 1e-3 * (1.5 + rng.next())).collect();
        let (ori, material) = (vec![Quat::IDENTITY; n], vec![0; n]);
        Bodies { pos, vel, ang_vel, radius, ori, material, ..Default::default() }
    }

    /// Four lanes of every kind give `update_geometry`'s bits in every field it writes and
    /// returns, on random touching pairs with random old normals.
    fn same_as_scalar<W: Wide>() {
        let mut rng = Noise(0x9e37_79b9_7f4a_7c15);
        let n = 40;
        let bodies = random_bodies(&mut rng, n);
        let b = bodies.kinematics();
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
            // (At iter 0, every slot's `iter_made_real`, each lane counts as made in this step:
            // no lane's law is applied, so every increment is handed on.)
            let mut laws = [ContactForces::default(); 8];
            let done = geometry4::<W>(&mut c.slots(), base, [0, 2, 3, 7], &b, dt, 0, &mut incs[base..], &mut laws);
            assert_eq!(done, 0);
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

    /// `law4` on random slots, on and off its common path (made in this step, moment law, in
    /// tension beyond the adhesion, at the cap, adhesion-only caps): the lanes it reports done
    /// have `apply_law`'s bits in both forces and the returned forces; the others are left
    /// untouched. Both kinds occur.
    fn law_same_as_scalar<W: Wide>() {
        use crate::contact::{apply_law, LawOutcome};
        use crate::settings::LawSettings;
        let mut rng = Noise(0x2545_f491_4f6c_dd1d);
        let n = 200;
        let bodies = random_bodies(&mut rng, n);
        let b = bodies.kinematics();
        let iter = 5;
        let mut c = Interactions::default();
        for i in 0..n as u32 {
            for j in [(i + 1) % n as u32, (i + 7) % n as u32, (i + 13) % n as u32] {
                let k = c.push_potential(i, j);
                c.normal[k] = rng.vec(1.0).normalized();
                c.real[k] = true;
                c.kn[k] = 1e7 * (1.5 + rng.next());
                c.ks[k] = 0.3 * c.kn[k];
                c.tan_friction[k] = 0.5 + 0.4 * rng.next();
                c.unp[k] = 2e-4 * rng.next();
                // Forces of order kn * 1e-4 = 1e3: some adhesions and shear forces below, some above.
                c.normal_adhesion[k] = 2e3 * (1.0 + rng.next());
                c.shear_adhesion[k] = if rng.next() < -0.6 { 0.0 } else { 2e3 * (1.0 + rng.next()) };
                c.cohesion_disables_friction[k] = rng.next() < 0.0;
                c.cohesion_broken[k] = rng.next() < -0.5;
                c.fragile[k] = rng.next() < 0.5;
                c.shear_force[k] = rng.vec(1.5e3);
                c.iter_made_real[k] = if rng.next() < -0.8 { iter } else { 3 };
                c.moment_rotation_law[k] = rng.next() < -0.8;
            }
        }
        let before = c.clone();
        let mut scalar = c.clone();
        let dt = 1.3e-7;
        let slots = c.len();
        let mut incs = vec![ShearIncrement::default(); slots];
        let mut laws = vec![ContactForces::default(); slots];
        let js = [0, 2, 3, 7];
        let mut done = vec![false; slots];
        for base in (0..slots - 8).step_by(8) {
            let bits = geometry4::<W>(&mut c.slots(), base, js, &b, dt, iter, &mut incs[base..], &mut laws[base..]);
            for (l, j) in js.into_iter().enumerate() {
                done[base + j] = bits >> l & 1 != 0;
            }
        }
        let mut ix = scalar.slots();
        let bits = |v: Vec3| v.to_array().map(f64::to_bits);
        let (mut on, mut off) = (0, 0);
        for base in (0..slots - 8).step_by(8) {
            for j in js {
                let k = base + j;
                let p = PairState::gather(&b, ix.id1[k] as usize, ix.id2[k] as usize, false);
                let inc = update_geometry(&mut ix, k, &p, dt, false, false);
                if !done[k] {
                    off += 1;
                    // Its increment is handed on to `apply_law`.
                    for (g, w) in [
                        (incs[k].shear, inc.shear),
                        (incs[k].ortho_axis, inc.ortho_axis),
                        (incs[k].twist_axis, inc.twist_axis),
                    ] {
                        assert_eq!(bits(g), bits(w), "slot {k}");
                    }
                    assert_eq!(bits(c.shear_force[k]), bits(before.shear_force[k]), "slot {k}");
                    assert_eq!(bits(c.normal_force[k]), bits(before.normal_force[k]), "slot {k}");
                    continue;
                }
                on += 1;
                let LawOutcome::Keep(f, None) = apply_law(&mut ix, k, &p, &inc, dt, &LawSettings::default()) else {
                    panic!("slot {k}: done in lanes, but the scalar law erased it or made a moment");
                };
                for (g, w) in [(laws[k].force, f.force), (laws[k].torque1, f.torque1), (laws[k].torque2, f.torque2)] {
                    assert_eq!(bits(g), bits(w), "slot {k}");
                }
                assert_eq!(bits(c.shear_force[k]), bits(ix.shear_force[k]), "slot {k}");
                assert_eq!(bits(c.normal_force[k]), bits(ix.normal_force[k]), "slot {k}");
                let same = |a: &Interactions, s: &crate::interactions::Slots<'_>| {
                    (
                        a.unp[k].to_bits(),
                        a.normal_adhesion[k].to_bits(),
                        a.shear_adhesion[k].to_bits(),
                        a.cohesion_broken[k],
                    ) == (
                        s.unp[k].to_bits(),
                        s.normal_adhesion[k].to_bits(),
                        s.shear_adhesion[k].to_bits(),
                        s.cohesion_broken[k],
                    )
                };
                assert!(same(&c, &ix), "slot {k}: the scalar law changed more than the forces");
            }
        }
        assert!(on > 20 && off > 20, "{on} lanes on the common path, {off} off it: the draw must give both");
    }

    /// Runs `check` with the AVX lanes where the CPU has them (the only place they run).
    #[cfg(target_arch = "x86_64")]
    fn where_avx(check: fn()) {
        if crate::isa::skip_without_v3("geometry4 with the AVX lanes") {
            return;
        }
        check();
    }

    #[test]
    fn four_lanes_give_the_scalar_law_on_its_common_path() {
        law_same_as_scalar::<crate::lanes::F4>();
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_lanes_give_the_scalar_law_on_its_common_path() {
        where_avx(law_same_as_scalar::<crate::lanes::F4x>);
    }

    #[test]
    fn four_lanes_give_the_scalar_geometry() {
        same_as_scalar::<crate::lanes::F4>();
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_lanes_give_the_scalar_geometry() {
        where_avx(same_as_scalar::<crate::lanes::F4x>);
    }
}
