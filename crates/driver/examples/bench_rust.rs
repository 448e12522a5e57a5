//! Our engine alone on a bench case, for profiling: `cargo run --release --example bench_rust -- CASE STEPS`.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = dempar::case::load(std::path::Path::new(&args[1])).expect("case");
    let steps: u64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(2000);
    let threads: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(1);
    let b = dempar::bench::bench_rust(&case, steps, threads).expect("bench");
    println!("state digest {:016x}", b.state_digest);
    println!(
        "{} bodies, {} interactions: {:.1} steps/s, {:.1} ns per interaction-step ({:.2} s)",
        b.bodies, b.interactions, b.steps_per_s, b.ns_per_interaction_step, b.wall_s
    );
}
