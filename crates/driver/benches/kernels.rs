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
        g.throughput(Throughput::Elements(sim.interactions().count_real() as u64));
        g.sample_size(20).measurement_time(Duration::from_secs(5));
        let backup = sim.interactions().clone();
        // The loop changes shear forces and may break bonds: each sample starts from the same
        // state, and only the loop itself is timed.
        g.bench_function("interaction_loop", |b| {
            b.iter_custom(|iters| {
                let mut t = Duration::ZERO;
                for _ in 0..iters {
                    sim.set_interactions(&backup);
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
    g.throughput(Throughput::Elements(sim.interactions().count_real() as u64));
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
            |(mut c, mut ix)| c.run(sim.bodies(), sim.walls(), &mut ix, &sim.settings, 0),
            BatchSize::LargeInput,
        )
    });
    let mut c = Collider::default();
    let mut ix = dempar_engine::interactions::Interactions::default();
    c.run(sim.bodies(), sim.walls(), &mut ix, &sim.settings, 0);
    g.bench_function("incremental_insertion_sort", |b| {
        b.iter(|| c.run(sim.bodies(), sim.walls(), &mut ix, &sim.settings, 1))
    });
    g.finish();
}

/// What nalgebra would cost in the kernels (issue 15 asked, keeping the columns if slower): the
/// 3D contact geometry's vector part (branch vector, distance, normal, overlap, relative
/// velocity at the contact point) over the bench cube's real contacts, from Vec3 columns in
/// Eigen's association and from nalgebra `Vector3` columns with its own `norm` and `cross`.
fn vector_types(cr: &mut Criterion) {
    use dempar_engine::nalgebra::Vector3;
    use dempar_engine::Vec3;
    let (_, sim) = bonded("fixtures/cases/bench/compression-3d.json");
    let ix = sim.interactions();
    let pairs: Vec<(usize, usize)> =
        (0..ix.len()).filter(|&k| ix.real[k]).map(|k| (ix.id1[k] as usize, ix.id2[k] as usize)).collect();
    let b = sim.bodies();
    let na = |c: &[Vec3]| c.iter().map(|&v| Vector3::from(v)).collect::<Vec<Vector3<f64>>>();
    let (npos, nvel, nang) = (na(&b.pos), na(&b.vel), na(&b.ang_vel));
    let mut g = cr.benchmark_group("vector_types/contact_geometry-3d");
    g.throughput(Throughput::Elements(pairs.len() as u64));
    g.bench_function("vec3_eigen_order", |bench| {
        bench.iter(|| {
            let mut acc = Vec3::ZERO;
            for &(i, j) in &pairs {
                let d = b.pos[j] - b.pos[i];
                let dist = d.norm();
                let n = d / dist;
                let un = b.radius[i] + b.radius[j] - dist;
                let c = b.pos[i] + n * (b.radius[i] - 0.5 * un);
                let rel = (b.vel[j] + b.ang_vel[j].cross(c - b.pos[j])) - (b.vel[i] + b.ang_vel[i].cross(c - b.pos[i]));
                acc += rel - n * n.dot(rel);
            }
            std::hint::black_box(acc)
        })
    });
    g.bench_function("nalgebra", |bench| {
        bench.iter(|| {
            let mut acc = Vector3::zeros();
            for &(i, j) in &pairs {
                let d = npos[j] - npos[i];
                let dist = d.norm();
                let n = d / dist;
                let un = b.radius[i] + b.radius[j] - dist;
                let c = npos[i] + n * (b.radius[i] - 0.5 * un);
                let rel = (nvel[j] + nang[j].cross(&(c - npos[j]))) - (nvel[i] + nang[i].cross(&(c - npos[i])));
                acc += rel - n * n.dot(&rel);
            }
            std::hint::black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, contact_kernel, whole_step, collider, vector_types);
criterion_main!(benches);
