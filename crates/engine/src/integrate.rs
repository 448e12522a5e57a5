//! NewtonIntegrator: leapfrog with Cundall's non-viscous damping and blocked DOFs (spec 5.1).

use crate::collide::Collider;
use crate::math::{sign, Quat, Vec3};
use crate::scene::Bodies;

/// Damps one acceleration component: `1 - c` when it agrees in sign with the predicted mid-step
/// velocity, `1 + c` when it opposes it, `1` when either is zero.
#[inline]
fn damped(a: f64, v: f64, dt: f64, c: f64) -> f64 {
    a * (1.0 - c * sign(a * (v + (0.5 * dt) * a)))
}

/// Moves every body one step and tells the collider which bodies left their sweep margin.
/// `orientations`: update the orientation quaternions too.
pub fn leapfrog(
    bodies: &mut Bodies,
    dt: f64,
    gravity: Vec3,
    damping: f64,
    orientations: bool,
    collider: &mut Collider,
) {
    for b in 0..bodies.len() {
        let blocked = bodies.blocked[b];
        if !blocked.is_all() {
            let (f, t) = (bodies.force[b], bodies.torque[b]);
            let (m, inertia) = (bodies.mass[b], bodies.inertia[b]);
            let mut v = bodies.vel[b];
            let mut acc = Vec3::ZERO;
            for i in 0..3 {
                let a = if blocked.translation(i) { 0.0 } else { f.get(i) / m + gravity.get(i) };
                acc.set(i, damped(a, v.get(i), dt, damping));
            }
            v = v + dt * acc;
            bodies.vel[b] = v;
            let mut w = bodies.ang_vel[b];
            let mut ang = Vec3::ZERO;
            for i in 0..3 {
                let a = if blocked.rotation(i) { 0.0 } else { t.get(i) / inertia };
                ang.set(i, damped(a, w.get(i), dt, damping));
            }
            w = w + dt * ang;
            bodies.ang_vel[b] = w;
        }
        bodies.pos[b] = bodies.pos[b] + bodies.vel[b] * dt;
        if orientations {
            let w = bodies.ang_vel[b];
            let ww = w.dot(w);
            let mut q = bodies.ori[b];
            if ww != 0.0 {
                let a = ww.sqrt();
                q = Quat::from_angle_axis(a * dt, w / a) * q;
            }
            bodies.ori[b] = q.normalized();
        }
        collider.note_motion(b, bodies.pos[b]);
    }
}
