//! Times the interaction loop and the whole step separately on 1 and 2 threads.
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let c = dempar::case::load(std::path::Path::new(&args[1])).unwrap();
    let n: usize = args[2].parse().unwrap();
    for threads in [1, 2] {
        let mut sim = dempar::case::build_simulation(&c);
        sim.integrate_orientations = false;
        sim.set_threads(threads).unwrap();
        sim.step();
        dempar::case::finish_bonding_step(&c, &mut sim).unwrap();
        let t = Instant::now();
        for _ in 0..n {
            sim.interaction_loop();
        }
        let il = t.elapsed().as_secs_f64() / n as f64;
        let t = Instant::now();
        for _ in 0..n {
            sim.step();
        }
        let st = t.elapsed().as_secs_f64() / n as f64;
        println!("threads {threads}: interaction_loop {:.1} us, step {:.1} us", il * 1e6, st * 1e6);
    }
}
