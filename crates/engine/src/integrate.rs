//! NewtonIntegrator: leapfrog with Cundall's non-viscous damping and blocked DOFs (docs/model.md 5.1).
//! Each body is moved on its own, so ranges of bodies can go to different threads.

use crate::collide::{beyond_margin, Collider};
use crate::math::{sign, Quat, Vec3};
use crate::scene::{BlockedDofs, Bodies};

/// Damps one acceleration component: `1 - c` when it agrees in sign with the predicted mid-step
/// velocity, `1 + c` when it opposes it, `1` when either is zero.
#[inline]
fn damped(a: f64, v: f64, dt: f64, c: f64) -> f64 {
    a * (1.0 - c * sign(a * (v + (0.5 * dt) * a)))
}

/// An acceleration times the body's density scaling, when the step has it.
#[inline(always)]
fn scaled<const SCALED: bool>(a: f64, s: f64) -> f64 {
    if SCALED {
        a * s
    } else {
        a
    }
}

/// The integrator's settings for one step.
#[derive(Clone, Copy, Debug)]
pub struct Leapfrog {
    pub dt: f64,
    pub gravity: Vec3,
    pub damping: f64,
    /// Update the orientation quaternions too.
    pub orientations: bool,
    /// Every force and torque of the step lies in the plane (a planar contact pass, no
    /// out-of-plane load or gravity, see `planar`): then the out-of-plane components would only
    /// add zeros, and are left as they are.
    pub planar: bool,
    /// NewtonIntegrator.densityScaling: each body's accelerations times its `scale` (before the
    /// damping, gravity included, as YADE's default `dampGravity`).
    pub scaled: bool,
}

/// The columns the integrator reads and writes, over one range of bodies.
pub struct BodyRange<'a> {
    /// Id of the range's first body.
    pub first: usize,
    pub pos: &'a mut [Vec3],
    pub vel: &'a mut [Vec3],
    pub ang_vel: &'a mut [Vec3],
    pub ori: &'a mut [Quat],
    /// Mutable so that a thread can first sum its bodies' forces, then move them.
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
    pub mass: &'a [f64],
    pub inertia: &'a [f64],
    pub blocked: &'a [BlockedDofs],
    /// Each body's `state.densityScaling` (read when the integrator is `scaled`).
    pub scale: &'a [f64],
}

impl<'a> BodyRange<'a> {
    pub fn all(b: &'a mut Bodies) -> Self {
        BodyRange {
            first: 0,
            pos: &mut b.pos,
            vel: &mut b.vel,
            ang_vel: &mut b.ang_vel,
            ori: &mut b.ori,
            force: &mut b.force,
            torque: &mut b.torque,
            mass: &b.mass,
            inertia: &b.inertia,
            blocked: &b.blocked,
            scale: &b.density_scaling,
        }
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Every column holds the range's bodies (then no index of a loop over them needs a check).
    #[inline(always)]
    fn assert_lengths(&self) {
        let n = self.len();
        // One assertion per column: the optimiser takes each length from its own test (from
        // the two arrays compared whole it took none, and checked every index in the loop).
        assert!(self.vel.len() == n && self.ang_vel.len() == n && self.ori.len() == n);
        assert!(self.force.len() == n && self.torque.len() == n);
        assert!(self.mass.len() == n && self.inertia.len() == n && self.blocked.len() == n);
        assert!(self.scale.len() == n);
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Bodies `..mid` and `mid..` of this range.
    pub fn split_at(self, mid: usize) -> (BodyRange<'a>, BodyRange<'a>) {
        let (pos, pos2) = self.pos.split_at_mut(mid);
        let (vel, vel2) = self.vel.split_at_mut(mid);
        let (ang_vel, ang_vel2) = self.ang_vel.split_at_mut(mid);
        let (ori, ori2) = self.ori.split_at_mut(mid);
        let (force, force2) = self.force.split_at_mut(mid);
        let (torque, torque2) = self.torque.split_at_mut(mid);
        let (mass, mass2) = self.mass.split_at(mid);
        let (inertia, inertia2) = self.inertia.split_at(mid);
        let (blocked, blocked2) = self.blocked.split_at(mid);
        let (scale, scale2) = self.scale.split_at(mid);
        (
            BodyRange { first: self.first, pos, vel, ang_vel, ori, force, torque, mass, inertia, blocked, scale },
            BodyRange {
                first: self.first + mid,
                pos: pos2,
                vel: vel2,
                ang_vel: ang_vel2,
                ori: ori2,
                force: force2,
                torque: torque2,
                mass: mass2,
                inertia: inertia2,
                blocked: blocked2,
                scale: scale2,
            },
        )
    }
}

crate::isa::two_isa_copies! {
    fn move_bodies(lf: &Leapfrog, r: &mut BodyRange<'_>, collider: &Collider) -> bool = Leapfrog::run_here;
}

impl Leapfrog {
    /// Moves every body of the range one step. Returns whether some body left its collider
    /// sweep margin (then the collider runs at the next step).
    ///
    /// Each body's state is read once, before anything of it is written: a load that follows a
    /// store to another column at an address 4096 bytes apart waits for that store on this CPU
    /// (measured: columns allocated back to back made this pass 2.5x slower).
    pub fn run(&self, r: &mut BodyRange<'_>, collider: &Collider) -> bool {
        move_bodies(self, r, collider)
    }

    #[inline(always)]
    fn run_here(&self, r: &mut BodyRange<'_>, collider: &Collider) -> bool {
        if self.scaled {
            self.run_with::<true>(r, collider)
        } else {
            self.run_with::<false>(r, collider)
        }
    }

    #[inline(always)]
    fn run_with<const SCALED: bool>(&self, r: &mut BodyRange<'_>, collider: &Collider) -> bool {
        let (refs, sweeps) = collider.margins(r.first, r.len());
        // One loop per setting, so that none tests per body whether orientations are moved or
        // margins kept (the margin test is a tenth of the planar loop's instructions).
        let none: (&[Vec3], &[f64]) = (&[], &[]);
        match (self.planar, self.orientations, refs.is_empty()) {
            (true, true, false) => self.run_planar::<true, true, SCALED>(r, refs, sweeps),
            (true, true, true) => self.run_planar::<true, false, SCALED>(r, none.0, none.1),
            (true, false, false) => self.run_planar::<false, true, SCALED>(r, refs, sweeps),
            (true, false, true) => self.run_planar::<false, false, SCALED>(r, none.0, none.1),
            (false, true, false) => self.run_3d::<true, true, SCALED>(r, refs, sweeps),
            (false, true, true) => self.run_3d::<true, false, SCALED>(r, none.0, none.1),
            (false, false, false) => self.run_3d::<false, true, SCALED>(r, refs, sweeps),
            (false, false, true) => self.run_3d::<false, false, SCALED>(r, none.0, none.1),
        }
    }

    /// The range's bodies in 3D; `refs` and `sweeps`: the collider margins when `MARGINS`,
    /// each the range's length.
    #[inline(always)]
    fn run_3d<const ORIENTATIONS: bool, const MARGINS: bool, const SCALED: bool>(
        &self,
        r: &mut BodyRange<'_>,
        refs: &[Vec3],
        sweeps: &[f64],
    ) -> bool {
        let (dt, damping, gravity) = (self.dt, self.damping, self.gravity);
        let n = r.len();
        assert!(!MARGINS || (refs.len() == n && sweeps.len() == n));
        r.assert_lengths();
        let mut moved = false;
        for b in 0..n {
            let blocked = r.blocked[b];
            let (x, mut v, mut w) = (r.pos[b], r.vel[b], r.ang_vel[b]);
            if !blocked.is_all() {
                let (f, t) = (r.force[b], r.torque[b]);
                let (m, inertia) = (r.mass[b], r.inertia[b]);
                let s = if SCALED { r.scale[b] } else { 1.0 };
                let mut acc = Vec3::ZERO;
                for i in 0..3 {
                    let a = if blocked.translation(i) { 0.0 } else { f.get(i) / m + gravity.get(i) };
                    acc.set(i, damped(scaled::<SCALED>(a, s), v.get(i), dt, damping));
                }
                v += dt * acc;
                let mut ang = Vec3::ZERO;
                for i in 0..3 {
                    let a = if blocked.rotation(i) { 0.0 } else { t.get(i) / inertia };
                    ang.set(i, damped(scaled::<SCALED>(a, s), w.get(i), dt, damping));
                }
                w += dt * ang;
            }
            let x = x + v * dt;
            (r.pos[b], r.vel[b], r.ang_vel[b]) = (x, v, w);
            moved |= self.moved::<ORIENTATIONS>(r, b, x, w, refs, sweeps);
        }
        moved
    }

    /// `run` for in-plane forces and torques: the x, y and spin components with the same
    /// operations as `run`; the out-of-plane velocity and spin stay the zeros they are (`run`
    /// would add zeros to them), and so does the out-of-plane position.
    ///
    /// (Four bodies at a time in lanes, their three divisions one instruction each, measured no
    /// faster on the 2D bench, same bits: this pass waits on its loads and stores, not on its
    /// divisions; it took 10% of the run's samples against 8.4% one body at a time.) `refs` and
    /// `sweeps` as for `run_3d`.
    #[inline(always)]
    fn run_planar<const ORIENTATIONS: bool, const MARGINS: bool, const SCALED: bool>(
        &self,
        r: &mut BodyRange<'_>,
        refs: &[Vec3],
        sweeps: &[f64],
    ) -> bool {
        let (dt, damping, gravity) = (self.dt, self.damping, self.gravity);
        let n = r.len();
        assert!(!MARGINS || (refs.len() == n && sweeps.len() == n));
        r.assert_lengths();
        let mut moved = false;
        for b in 0..n {
            let blocked = r.blocked[b];
            let (mut x, mut v, mut w) = (r.pos[b], r.vel[b], r.ang_vel[b]);
            // The same operations either way; the first without a test per component, for
            // the bodies free in the plane (nearly all; 5% of this pass's instructions).
            let (f, m) = (r.force[b], r.mass[b]);
            let s = if SCALED { r.scale[b] } else { 1.0 };
            if blocked.free_in_plane() {
                let (ax, ay) = (f.x / m + gravity.x, f.y / m + gravity.y);
                let (ax, ay) = (scaled::<SCALED>(ax, s), scaled::<SCALED>(ay, s));
                v.x = v.x + dt * damped(ax, v.x, dt, damping);
                v.y = v.y + dt * damped(ay, v.y, dt, damping);
                let a = scaled::<SCALED>(r.torque[b].z / r.inertia[b], s);
                w.z = w.z + dt * damped(a, w.z, dt, damping);
                r.vel[b] = v;
                r.ang_vel[b].z = w.z;
            } else if !blocked.is_all() {
                let ax = if blocked.translation(0) { 0.0 } else { f.x / m + gravity.x };
                let ay = if blocked.translation(1) { 0.0 } else { f.y / m + gravity.y };
                let (ax, ay) = (scaled::<SCALED>(ax, s), scaled::<SCALED>(ay, s));
                v.x = v.x + dt * damped(ax, v.x, dt, damping);
                v.y = v.y + dt * damped(ay, v.y, dt, damping);
                let a = if blocked.rotation(2) { 0.0 } else { r.torque[b].z / r.inertia[b] };
                let a = scaled::<SCALED>(a, s);
                w.z = w.z + dt * damped(a, w.z, dt, damping);
                r.vel[b] = v;
                r.ang_vel[b].z = w.z;
            }
            x.x += v.x * dt;
            x.y += v.y * dt;
            (r.pos[b].x, r.pos[b].y) = (x.x, x.y);
            moved |= self.moved::<ORIENTATIONS>(r, b, x, w, refs, sweeps);
        }
        moved
    }

    /// The end of body b's move, at its new position `x` and spin `w`: its orientation (when
    /// asked for), then whether it has left its collider margin.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn moved<const ORIENTATIONS: bool>(
        &self,
        r: &mut BodyRange<'_>,
        b: usize,
        x: Vec3,
        w: Vec3,
        refs: &[Vec3],
        sweeps: &[f64],
    ) -> bool {
        // (`refs` and `sweeps` are both `r`'s length, or both empty: no margins kept.)
        if ORIENTATIONS {
            let ww = w.dot(w);
            let mut q = r.ori[b];
            if ww != 0.0 {
                let a = ww.sqrt();
                q = Quat::from_angle_axis(a * self.dt, w / a) * q;
            }
            r.ori[b] = q.normalized();
        }
        !refs.is_empty() && beyond_margin(x, refs[b], sweeps[b])
    }
}
