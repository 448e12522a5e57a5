//! Our engine alone from a loading run's saved state (`dempar run --save-state-at`), for
//! profiling a run past its first breaks, where the collider runs often:
//! `cargo run --release --example step_from_state -- CASE STATE.cbor STEPS [THREADS] [split|threads]`.
//! Prints the wall and CPU time of the steps, the collider runs and a digest of positions and
//! velocities (two builds that step alike print the same digest); with `split`, then what a
//! collider run costs, and the collider's z-sort skip against sorting z at every run, timed in alternating
//! blocks of 50 steps from the same states (the machine's speed wanders more than that); with
//! `threads`, one thread against THREADS in alternating blocks of 100 steps (wall time).
use dempar_engine::simulation::checkpoint::State;
use dempar_engine::Simulation;

/// The simulation's whole state, to start a copy from (a `Simulation` holds a thread pool and
/// is not `Clone`).
fn save(sim: &Simulation) -> Vec<u8> {
    let mut bytes = Vec::new();
    ciborium::into_writer(&sim.state(), &mut bytes).expect("state");
    bytes
}

fn load(sim: &mut Simulation, bytes: &[u8]) {
    let state: State = ciborium::from_reader(bytes).expect("state");
    sim.resume(state).expect("resume");
}

fn cpu_ms(f: impl FnOnce()) -> f64 {
    let c0 = dempar::runs::bench::process_cpu_s();
    f();
    (dempar::runs::bench::process_cpu_s() - c0) * 1e3
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = dempar::case::load(std::path::Path::new(&args[1])).expect("case");
    let steps: u64 = args[3].parse().expect("STEPS");
    let threads: usize = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(1);
    let mut sim = dempar::case::build::build(&case);
    dempar::runs::checkpoint::read_into::<serde::de::IgnoredAny>(std::path::Path::new(&args[2]), &case, &mut sim)
        .expect("state");
    sim.set_threads(threads).expect("threads");
    let start = save(&sim);
    let (at, runs0) = (sim.iter(), sim.collider().runs);
    let t = std::time::Instant::now();
    let cpu = cpu_ms(|| sim.run(steps));
    let wall = t.elapsed().as_secs_f64();
    let n = sim.interactions().len();
    println!(
        "from step {at}: {steps} steps in {wall:.3} s = {:.3} ms/step, cpu {:.3} ms/step ({} bodies, {n} slots), collider runs {}, digest {:016x}",
        wall * 1e3 / steps as f64,
        cpu / steps as f64,
        sim.bodies().len(),
        sim.collider().runs - runs0,
        dempar::runs::bench::state_digest(&sim)
    );
    if threads > 1 {
        let (made, followed) = sim.thread_splits();
        println!("threads' split: made {made} times, followed the container {followed} times");
    }

    match args.get(5).map(String::as_str) {
        Some("split") => {}
        Some("threads") => return against_one_thread(&case, &start, steps, threads),
        _ => return,
    }
    // Steps one by one, split by whether the collider runs in them.
    let mut one = dempar::case::build::build(&case);
    load(&mut one, &start);
    let (mut with, mut without) = (Vec::new(), Vec::new());
    for _ in 0..steps {
        let runs = one.collider().must_run(one.bodies().len() + one.walls().len());
        let ms = cpu_ms(|| one.step());
        if runs {
            with.push(ms)
        } else {
            without.push(ms)
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    println!(
        "steps with a collider run {}: median {:.3} ms; without {}: median {:.3} ms",
        with.len(),
        median(&mut with),
        without.len(),
        median(&mut without)
    );

    // Blocks from the same state, the skip and the control in turn; each block's faster time of
    // three tries.
    let (mut skip, mut always) = (0.0, 0.0);
    let (mut a, mut b) = (one, dempar::case::build::build(&case));
    let mut state = start;
    let mut done = 0;
    while done < steps {
        let k = (steps - done).min(50);
        let (mut best_skip, mut best_always) = (f64::INFINITY, f64::INFINITY);
        let mut next = None;
        for _ in 0..3 {
            load(&mut a, &state);
            a.set_collider_sorts_z_always(false);
            best_skip = best_skip.min(cpu_ms(|| a.run(k)));
            load(&mut b, &state);
            b.set_collider_sorts_z_always(true);
            best_always = best_always.min(cpu_ms(|| b.run(k)));
            assert_eq!(dempar::runs::bench::state_digest(&a), dempar::runs::bench::state_digest(&b));
            next = Some(save(&a));
        }
        skip += best_skip;
        always += best_always;
        state = next.unwrap();
        done += k;
    }
    println!(
        "z sort skipped {:.3} ms/step, z sorted at every run {:.3} ms/step",
        skip / steps as f64,
        always / steps as f64
    );
}

/// One thread against `threads`, in blocks of 100 steps in turn, each simulation going on from
/// where its last block ended (both step alike, so they stay in the same state; no reload, so
/// the threads' split and its balancing carry on as in a run). The first in each pair of blocks
/// alternates. Wall time: a VM's speed moves by a quarter over seconds, and blocks 50 ms apart
/// share it.
fn against_one_thread(case: &dempar::case::ResolvedCase, start: &[u8], steps: u64, threads: usize) {
    let (mut one, mut many) = (dempar::case::build::build(case), dempar::case::build::build(case));
    load(&mut one, start);
    load(&mut many, start);
    one.set_threads(1).expect("threads");
    many.set_threads(threads).expect("threads");
    let wall_ms = |sim: &mut Simulation, k: u64| {
        let t = std::time::Instant::now();
        sim.run(k);
        t.elapsed().as_secs_f64() * 1e3
    };
    let (mut t1, mut tn, mut ratios) = (0.0, 0.0, Vec::new());
    let mut done = 0;
    while done < steps {
        let k = (steps - done).min(100);
        let (a, b) = if ratios.len() % 2 == 0 {
            let a = wall_ms(&mut one, k);
            (a, wall_ms(&mut many, k))
        } else {
            let b = wall_ms(&mut many, k);
            (wall_ms(&mut one, k), b)
        };
        let (d1, dn) = (dempar::runs::bench::state_digest(&one), dempar::runs::bench::state_digest(&many));
        assert_eq!(d1, dn, "one thread and {threads} stepped apart");
        (t1, tn) = (t1 + a, tn + b);
        ratios.push(a / b);
        done += k;
    }
    ratios.sort_by(f64::total_cmp);
    println!(
        "one thread {:.3} ms/step, {threads} threads {:.3} ms/step: {:.2}x (blocks {:.2}-{:.2}x, median {:.2}x)",
        t1 / steps as f64,
        tn / steps as f64,
        t1 / tn,
        ratios[0],
        ratios[ratios.len() - 1],
        ratios[ratios.len() / 2]
    );
}
