//! Criterion micro-benchmarks of the engine's hot parts on the bench specimens: the contact
//! kernel (the interaction loop alone, planar and 3D), a whole step, and the collider (a full
//! sort and sweep, and an incremental run). `cargo bench -p dempar --bench kernels`.
//! Engine-against-YADE figures come from `dempar bench`, not from here.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use dempar::case;
use dempar_engine::collide::Collider;
use dempar_engine::Simulation;
use std::path::Path;
use std::time::{Duration, Instant};

fn bonded(path: &str) -> (case::ResolvedCase, Simulation) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let c = case::load(&root.join(path)).expect("bench case");
    let mut sim = case::build::build(&c);
    sim.settings.integrate_orientations = false;
    case::build::bonding_step(&c, &mut sim).expect("bonding");
    for _ in 0..20 {
        sim.step();
    }
    (c, sim)
}

fn contact_kernel(cr: &mut Criterion) {
    for (name, path) in [
        ("planar-2d-p95", "fixtures/cases/bench/compression-2d-p95.json"),
        ("3d", "fixtures/cases/bench/compression-3d.json"),
    ] {
        let (_, mut sim) = bonded(path);
        let mut g = cr.benchmark_group(format!("contact_kernel/{name}"));
        g.throughput(Throughput::Elements(sim.interactions.count_real() as u64));
        g.sample_size(20).measurement_time(Duration::from_secs(5));
        let backup = sim.interactions.clone();
        // The loop changes shear forces and may break bonds: each sample starts from the same
        // state, and only the loop itself is timed.
        g.bench_function("interaction_loop", |b| {
            b.iter_custom(|iters| {
                let mut t = Duration::ZERO;
                for _ in 0..iters {
                    sim.interactions.clone_from(&backup);
                    let t0 = Instant::now();
                    sim.interaction_loop();
                    t += t0.elapsed();
                }
                t
            })
        });
        g.finish();
    }
}

fn whole_step(cr: &mut Criterion) {
    let (_, mut sim) = bonded("fixtures/cases/bench/compression-2d-p95.json");
    let mut g = cr.benchmark_group("step/planar-2d-p95");
    g.throughput(Throughput::Elements(sim.interactions.count_real() as u64));
    g.bench_function("one_thread", |b| b.iter(|| sim.step()));
    sim.set_threads(2).unwrap();
    g.bench_function("two_threads", |b| b.iter(|| sim.step()));
    g.finish();
}

fn collider(cr: &mut Criterion) {
    let (_, sim) = bonded("fixtures/cases/bench/compression-3d.json");
    let mut g = cr.benchmark_group("collider/3d");
    g.sample_size(10);
    g.bench_function("full_sort_and_sweep", |b| {
        b.iter_batched(
            || (Collider::default(), dempar_engine::interactions::Interactions::default()),
            |(mut c, mut ix)| c.run(&sim.bodies, &sim.walls, &mut ix, &sim.settings, 0),
            BatchSize::LargeInput,
        )
    });
    let mut c = Collider::default();
    let mut ix = dempar_engine::interactions::Interactions::default();
    c.run(&sim.bodies, &sim.walls, &mut ix, &sim.settings, 0);
    g.bench_function("incremental_insertion_sort", |b| b.iter(|| c.run(&sim.bodies, &sim.walls, &mut ix, &sim.settings, 1)));
    g.finish();
}

criterion_group!(benches, contact_kernel, whole_step, collider);
criterion_main!(benches);
