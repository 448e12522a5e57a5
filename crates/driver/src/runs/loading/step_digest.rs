//! A window's per-step check (`trace.csv`): after every step, one digest per body quantity
//! (positions, velocities, angular velocities, forces, torques) over all spheres in id order.
//! The digest is SHA-256 of the doubles' little-endian bytes (zero's sign dropped: `x + 0.0`),
//! cut to 64 bits; yade-scripts/loading.py.tmpl (`trace_step`) computes the same bytes. One
//! last bit anywhere changes the digest, which a written state of 28k spheres a step could not
//! afford. Orientations are left out: a loading run of ours does not integrate them (nothing in
//! it reads them), and YADE's integrated ones reach no force without the moment law.

use dempar_engine::{Simulation, Vec3};
use sha2::{Digest, Sha256};

pub const TRACE_HEADER: &str = "step,pos,vel,ang_vel,force,torque";

/// The quantities of `TRACE_HEADER`'s columns after `step`, as a divergence names them.
pub const TRACE_QUANTITIES: [&str; 5] = ["position", "velocity", "angular velocity", "force", "torque"];

fn digest(column: &[Vec3]) -> String {
    let mut h = Sha256::new();
    for a in column {
        for x in [a.x, a.y, a.z] {
            h.update((x + 0.0).to_le_bytes());
        }
    }
    h.finalize()[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// The row of `sim` after its last step.
pub fn row(sim: &Simulation) -> String {
    let b = sim.bodies();
    let d = [&b.pos, &b.vel, &b.ang_vel, &b.force, &b.torque].map(|c| digest(c));
    format!("{},{}\n", sim.iter(), d.join(","))
}

/// dump.csv: every sphere's force, torque, velocity, angular velocity and position after the
/// last step, each double as its shortest round-trip text (the YADE side writes repr()).
pub fn dump(sim: &Simulation) -> String {
    let b = sim.bodies();
    let mut s = String::from(DUMP_HEADER);
    s.push('\n');
    for i in 0..b.len() {
        let v: Vec<String> = [b.force[i], b.torque[i], b.vel[i], b.ang_vel[i], b.pos[i]]
            .iter()
            .flat_map(|a| [a.x, a.y, a.z])
            .map(|x| crate::results::float::repr(x + 0.0))
            .collect();
        s.push_str(&format!("{i},{}\n", v.join(",")));
    }
    s
}

/// dump_slots.csv: the interaction container after the last step, slot by slot (real or
/// potential), the order force sums follow.
pub fn dump_slots(sim: &Simulation) -> String {
    let ix = sim.interactions();
    let mut s = String::from("slot,id1,id2,real\n");
    for k in 0..ix.len() {
        s.push_str(&format!("{k},{},{},{}\n", ix.id1[k], ix.id2[k], ix.real[k] as u8));
    }
    s
}

pub const DUMP_HEADER: &str = "id,fx,fy,fz,tx,ty,tz,vx,vy,vz,wx,wy,wz,x,y,z";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_ulp_or_one_body_moved_changes_the_digest_and_zeros_sign_does_not() {
        let a = vec![Vec3::new(1.0, -2.5, 0.0), Vec3::new(3.0, 4.0, 5.0)];
        let mut b = a.clone();
        b[1].y = f64::from_bits(b[1].y.to_bits() + 1);
        let mut c = a.clone();
        c[0].z = -0.0;
        let swapped = vec![a[1], a[0]];
        assert_ne!(digest(&a), digest(&b));
        assert_ne!(digest(&a), digest(&swapped));
        assert_eq!(digest(&a), digest(&c));
        // What the YADE script computes for the same doubles (python3: hashlib.sha256(
        // array('d', [1.0, -2.5, 0.0, 3.0, 4.0, 5.0]).tobytes()).hexdigest()[:16]).
        assert_eq!(digest(&a), "a67acfecf796e92a");
    }
}
