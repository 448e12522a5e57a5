//! Our engine alone on a bench case, for profiling:
//! `cargo run --release --example bench_rust -- CASE STEPS [THREADS] [collider-every-step]`
//! (the last: `verletDist = 0`, to time the collider). Prints the wall time and,
//! as a load-independent figure, the process CPU time of the whole run (specimen included).
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = dempar::case::load(std::path::Path::new(&args[1])).expect("case");
    let steps: u64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(2000);
    let threads: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(1);
    let c0 = dempar::runs::bench::process_cpu_s();
    let mut stages = dempar::runs::bench::Stages::ALL_SAVINGS;
    stages.collider_skip = args.get(4).map(String::as_str) != Some("collider-every-step");
    let b = dempar::runs::bench::bench_rust_with(&case, steps, threads, stages).expect("bench");
    let cpu = dempar::runs::bench::process_cpu_s() - c0;
    println!(
        "digest {:016x}  {} bodies, {} interactions, {} threads: {:.1} steps/s, {:.1} ns/interaction-step (wall {:.2} s, stepping cpu {:.2} s = {:.1} ns/interaction-step; all cpu {:.2} s)",
        b.state_digest, b.bodies, b.interactions, b.threads, b.steps_per_s, b.ns_per_interaction_step, b.wall_s, b.cpu_s,
        b.cpu_s * 1e9 / (b.steps as f64 * b.interactions as f64), cpu
    );
}
