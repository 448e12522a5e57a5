//! What a fork and join of two parts costs, in a rayon pool and on a `Team`, after serial gaps
//! of several lengths (each part and gap a timed spin): `cargo run --release -p dempar-engine
//! --example fork_cost`. The figures behind `team.rs`'s choice (docs/speed.md).

use dempar_engine::parallel::run_parts;
use dempar_engine::team::Team;
use std::time::{Duration, Instant};

fn spin(us: f64) {
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs_f64(us * 1e-6) {
        std::hint::spin_loop();
    }
}

/// Microseconds per round beyond the gap and the part, `fork` running two parts side by side.
fn overhead(gap: f64, part: f64, rounds: u32, fork: &dyn Fn(&(dyn Fn() + Sync))) -> f64 {
    let t = Instant::now();
    for _ in 0..rounds {
        spin(gap);
        fork(&|| spin(part));
    }
    t.elapsed().as_secs_f64() / rounds as f64 * 1e6 - gap - part
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("a rayon pool");
    let team = Team::new(2).expect("a team");
    let part = 50.0;
    println!("serial gap (us), then two parts of {part} us: overhead per round (us)");
    println!("{:>8} {:>10} {:>10}", "gap", "rayon", "team");
    for gap in [0.0, 5.0, 20.0, 50.0, 100.0, 300.0] {
        let rounds = 3000;
        // Each loop runs on the pool's thread or the team's caller, as a step's does; in the
        // pool a fork as `run_parts` made it before the team: one part spawned, one here.
        let in_pool = |p: &(dyn Fn() + Sync)| {
            rayon::scope(|s| {
                s.spawn(|_| p());
                p();
            })
        };
        let on_team = |p: &(dyn Fn() + Sync)| {
            let _ = run_parts(vec![0, 1], |_| p());
        };
        let r = pool.install(|| overhead(gap, part, rounds, &in_pool));
        let t = team.install(|| overhead(gap, part, rounds, &on_team));
        println!("{gap:>8.0} {r:>10.1} {t:>10.1}");
    }
}
