//! Walls (docs/model.md 7) against YADE 2023.02a: the reference values of docs/model.md 10.8, and small
//! wall scenes run in YADE whose every recorded number must come out bit for bit.

use dempar_engine::*;

fn sphere_mat(young: f64, poisson: f64, phi_deg: f64) -> CohFrictMaterial {
    CohFrictMaterial { young, poisson, friction_angle: phi_deg.to_radians(), density: 2600.0, ..Default::default() }
}

/// docs/model.md 10.8 (probe p10): a wall (axis z, FrictMat E 2e8, nu 0.3, phi 20 deg) moving at
/// (0.05, 0, 0.001) under a fixed sphere of r = 0.01 (CohFrictMat E 1e8, nu 0.25, phi 30 deg).
#[test]
fn spec_10_8_wall_reference_values() {
    let spheres = [SphereSpec {
        pos: Vec3::new(0.0, 0.0, 0.0099),
        radius: 0.01,
        material: 0,
        blocked: BlockedDofs::ALL,
        vel: Vec3::ZERO,
        ang_vel: Vec3::ZERO,
        mass: None,
    }];
    let mut sim =
        Simulation::new(vec![sphere_mat(1e8, 0.25, 30.0)], &spheres, Settings { dt: 1e-4, ..Default::default() });
    let wall = sim.add_wall(&WallSpec {
        position: 0.0,
        axis: 2,
        sense: 0,
        vel: Vec3::new(0.05, 0.0, 0.001),
        material: FrictMaterial { young: 2e8, poisson: 0.3, friction_angle: 20f64.to_radians() },
    });
    assert_eq!(wall, 1);
    sim.step();
    let ix = sim.interactions();
    assert_eq!((ix.len(), ix.id1[0], ix.id2[0], ix.real[0]), (1, 1, 0, true), "the wall is body 1");
    assert_eq!(ix.kn[0], 1333333.3333333333);
    assert_eq!(ix.ks[0], 352941.17647058825);
    assert_eq!(ix.tan_friction[0], 0.36397023426620234);
    assert_eq!(ix.un[0], 9.99999999999994e-05);
    assert_eq!(ix.normal_force[0], Vec3::new(0.0, 0.0, 133.33333333333252));
    assert_eq!(ix.shear_force[0], Vec3::new(1.7735737511084835, 0.0, 0.0));
    let (f_sphere, t_sphere) = sim.force_on(0);
    assert_eq!(t_sphere, Vec3::new(0.0, -0.01764705882352941, 0.0));
    // Newton's third law on the wall, and the same torque (the sphericalBodies rule).
    let (f_wall, t_wall) = sim.force_on(wall);
    assert_eq!(f_wall, -f_sphere);
    assert_eq!(t_wall, t_sphere);
    let cap = |sim: &Simulation| sim.interactions().normal_force[0].norm() * sim.interactions().tan_friction[0];
    let mut sliding_from = None;
    for step in 2..=32u64 {
        sim.step();
        let s = sim.interactions().shear_force[0].norm();
        if sliding_from.is_none() && s >= cap(&sim) * (1.0 - 1e-12) {
            sliding_from = Some(step);
        }
    }
    assert_eq!(sliding_from, Some(29), "sliding from iter 29 on");
    assert_eq!(sim.interactions().shear_force[0].x, 50.03377487046065);
    assert_eq!(sim.interactions().normal_force[0].z, 137.46666666666675);
}

/// The interaction container as (id1, id2, real) per slot, in order.
type Container = Vec<(u32, u32, bool)>;

/// A scene recorded by `fixtures/walls_common.py` (see there for the format): the inputs to
/// build it here, and YADE's record of the run.
struct Recorded {
    dt: f64,
    gravity: Vec3,
    damping: f64,
    materials: Vec<CohFrictMaterial>,
    /// Each sphere and YADE's mass and inertia for it.
    spheres: Vec<(SphereSpec, f64, f64)>,
    walls: Vec<(usize, WallSpec)>,
    bonds: Vec<[usize; 2]>,
    /// The iterations at whose step the collider ran.
    runs: Vec<u64>,
    /// The container after the step ending at each iteration where it changed.
    containers: Vec<(u64, Container)>,
    /// Per recorded iteration, per body: pos, vel, angVel, force, torque.
    steps: Vec<(u64, Vec<[f64; 15]>)>,
    last_iter: u64,
}

fn floats<'a>(it: impl Iterator<Item = &'a str>) -> Vec<f64> {
    it.map(|t| t.parse::<f64>().unwrap_or_else(|e| panic!("{t}: {e}"))).collect()
}

fn read_recorded(name: &str) -> Recorded {
    let path = format!("{}/tests/fixtures/{name}.out", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut r = Recorded {
        dt: 0.0,
        gravity: Vec3::ZERO,
        damping: 0.0,
        materials: vec![],
        spheres: vec![],
        walls: vec![],
        bonds: vec![],
        runs: vec![],
        containers: vec![],
        steps: vec![],
        last_iter: 0,
    };
    for line in text.lines() {
        let mut t = line.split(' ');
        let tag = t.next().unwrap();
        let v: Vec<&str> = t.collect();
        let f = |i: usize| v[i].parse::<f64>().unwrap();
        let u = |i: usize| v[i].parse::<usize>().unwrap();
        match tag {
            "DT" => r.dt = f(0),
            "GRAVITY" => r.gravity = Vec3::new(f(0), f(1), f(2)),
            "DAMPING" => r.damping = f(0),
            "MAT" => r.materials.push(CohFrictMaterial {
                young: f(1),
                poisson: f(2),
                friction_angle: f(3),
                density: f(4),
                normal_cohesion: f(5),
                shear_cohesion: f(6),
                ..Default::default()
            }),
            "SPHERE" => {
                assert_eq!(u(0), r.spheres.len());
                let blocked = if v[6] == "-" { BlockedDofs::NONE } else { BlockedDofs::parse(v[6]).unwrap() };
                let s = SphereSpec {
                    pos: Vec3::new(f(1), f(2), f(3)),
                    radius: f(4),
                    material: u(5),
                    blocked,
                    vel: Vec3::new(f(7), f(8), f(9)),
                    ang_vel: Vec3::ZERO,
                    mass: None,
                };
                r.spheres.push((s, f(10), f(11)));
            }
            "WALL" => r.walls.push((
                u(0),
                WallSpec {
                    position: f(1),
                    axis: u(2),
                    sense: v[3].parse().unwrap(),
                    vel: Vec3::new(f(4), f(5), f(6)),
                    material: FrictMaterial { young: f(7), poisson: f(8), friction_angle: f(9) },
                },
            )),
            "BOND" => r.bonds.push([u(0), u(1)]),
            "RUN" => r.runs.push(v[0].parse().unwrap()),
            "C" => {
                // The slots that changed since the last C line, and the new length.
                let mut pairs = r.containers.last().map_or(vec![], |c| c.1.clone());
                pairs.resize(u(1), (u32::MAX, u32::MAX, false));
                for p in &v[2..] {
                    let (k, q) = p.split_once(':').unwrap();
                    let q: Vec<u32> = q.split(',').map(|x| x.parse().unwrap()).collect();
                    pairs[k.parse::<usize>().unwrap()] = (q[0], q[1], q[2] != 0);
                }
                assert!(!pairs.contains(&(u32::MAX, u32::MAX, false)), "{path}: {line}");
                r.containers.push((v[0].parse().unwrap(), pairs));
            }
            "STEP" => {
                let it = v[0].parse().unwrap();
                r.steps.push((it, vec![]));
                r.last_iter = it;
            }
            "B" => {
                let x = floats(v[1..].iter().copied());
                assert_eq!((u(0), x.len()), (r.steps.last().unwrap().1.len(), 15));
                r.steps.last_mut().unwrap().1.push(x.try_into().unwrap());
            }
            _ => panic!("{path}: unknown line {line}"),
        }
    }
    r.last_iter = r.last_iter.max(r.containers.last().map_or(0, |c| c.0)).max(r.runs.last().copied().unwrap_or(0));
    r
}

fn build(r: &Recorded, threads: usize) -> Simulation {
    let specs: Vec<SphereSpec> = r.spheres.iter().map(|s| s.0.clone()).collect();
    let settings = Settings { dt: r.dt, gravity: r.gravity, damping: r.damping, ..Default::default() };
    let mut sim = Simulation::new(r.materials.clone(), &specs, settings);
    for (i, (_, mass, inertia)) in r.spheres.iter().enumerate() {
        assert_eq!((sim.bodies().mass[i], sim.bodies().inertia[i]), (*mass, *inertia), "sphere {i}'s mass, inertia");
    }
    // PWaveTimeStep ignores the walls (they are added after it here, and it reads spheres only).
    assert_eq!(0.5 * stability::p_wave_time_step(sim.bodies(), sim.materials()), r.dt);
    for (id, w) in &r.walls {
        assert_eq!(sim.add_wall(w), *id);
    }
    if !r.bonds.is_empty() {
        sim.bond(&r.bonds, BondCohesion::InitCohesion, BondStart::StressFree, BondSettings::default(), None);
    }
    sim.set_threads(threads).unwrap();
    sim
}

fn container(sim: &Simulation) -> Container {
    let ix = sim.interactions();
    (0..ix.len()).map(|k| (ix.id1[k], ix.id2[k], ix.real[k])).collect()
}

/// Every body's state after the step: pos, vel, angVel, force, torque.
fn body_values(sim: &Simulation, id: usize) -> [f64; 15] {
    let (pos, vel, ang_vel) = if sim.walls().is_wall(id) {
        let w = id - sim.walls().first;
        (sim.walls().pos[w], sim.walls().vel[w], Vec3::ZERO)
    } else {
        (sim.bodies().pos[id], sim.bodies().vel[id], sim.bodies().ang_vel[id])
    };
    let (f, t) = sim.force_on(id);
    let mut out = [0.0; 15];
    for (i, v) in [pos, vel, ang_vel, f, t].iter().enumerate() {
        out[3 * i..3 * i + 3].copy_from_slice(&v.to_array());
    }
    out
}

const QUANTITIES: [&str; 5] = ["pos", "vel", "angVel", "force", "torque"];

/// Runs the recorded scene here and compares, at every step, the collider's runs and the
/// container (order and real flags), and at every recorded step every number of every body
/// (zeros of either sign are equal). Returns the state bits at the end (for the thread test).
fn replay(name: &str, threads: usize) -> Vec<u64> {
    replay_with(name, threads, |_| {})
}

/// `replay`, with `each_step` called after every step.
fn replay_with(name: &str, threads: usize, mut each_step: impl FnMut(&Simulation)) -> Vec<u64> {
    let r = read_recorded(name);
    let mut sim = build(&r, threads);
    let (mut runs, mut containers, mut steps) = (r.runs.iter().peekable(), r.containers.iter(), r.steps.iter());
    let mut want_container: &[(u32, u32, bool)] = &[];
    let mut next_container = containers.next();
    let mut next_step = steps.next();
    let mut checked = 0;
    for iter in 1..=r.last_iter {
        let runs_before = sim.collider().runs;
        sim.step();
        each_step(&sim);
        assert_eq!(sim.iter(), iter);
        let ran = sim.collider().runs != runs_before;
        let yade_ran = runs.next_if(|&&it| it == iter).is_some();
        assert_eq!(ran, yade_ran, "{name}: did the collider run in the step ending at iter {iter}?");
        if let Some((it, c)) = next_container.filter(|c| c.0 == iter) {
            want_container = c;
            next_container = containers.next();
            let _ = it;
        }
        assert_eq!(container(&sim), want_container, "{name}: container (id1, id2, real) at iter {iter}");
        if let Some((_, bodies)) = next_step.filter(|s| s.0 == iter) {
            assert_eq!(bodies.len(), sim.bodies().len() + sim.walls().len());
            for (id, want) in bodies.iter().enumerate() {
                let got = body_values(&sim, id);
                for c in 0..15 {
                    assert!(
                        got[c] == want[c],
                        "{name}: iter {iter}, body {id}: {}[{}] = {:e}, YADE {:e} ({} threads)",
                        QUANTITIES[c / 3],
                        c % 3,
                        got[c],
                        want[c],
                        threads
                    );
                    checked += 1;
                }
            }
            next_step = steps.next();
        }
    }
    assert!(next_step.is_none() && next_container.is_none() && runs.next().is_none());
    assert!(checked > 1000, "{checked} numbers compared");
    let mut bits = vec![];
    for id in 0..sim.bodies().len() + sim.walls().len() {
        bits.extend(body_values(&sim, id).iter().map(|x| x.to_bits()));
    }
    bits
}

/// `walls-block.py`: 12 bonded spheres compressed between a fixed bottom wall and a top wall
/// moving down (2D). Regenerate the record with
/// `cd crates/engine/tests/fixtures && yade -n -x walls-block.py`.
#[test]
fn yade_block_compressed_between_walls() {
    // A one-layer scene whose walls lie along the plane keeps the planar kernel.
    let mut planar = 0;
    replay_with("walls-block", 1, |sim| planar += sim.last_step_was_planar() as u32);
    assert_eq!(planar, 3000);
}

/// `walls-friction.py`: frictional walls (30 deg), 3D with gravity: a sphere sliding along the
/// floor until it rolls (the Coulomb cap of the wall law), another one thrown against a side
/// wall. Regenerate with `cd crates/engine/tests/fixtures && yade -n -x walls-friction.py`.
#[test]
fn yade_spheres_sliding_on_frictional_walls() {
    let (mut capped, mut stuck) = (0, 0);
    replay_with("walls-friction", 1, |sim| {
        let ix = sim.interactions();
        for k in (0..ix.len()).filter(|&k| ix.real[k] && sim.walls().is_wall(ix.id1[k] as usize)) {
            let (s, cap) = (ix.shear_force[k].norm(), ix.normal_force[k].norm() * ix.tan_friction[k]);
            if s > 0.0 && (s - cap).abs() <= 1e-12 * cap {
                capped += 1;
            } else if s > 0.0 {
                stuck += 1;
            }
        }
    });
    assert!(
        capped > 100 && stuck > 100,
        "the run must slide and stick on the walls: {capped} capped, {stuck} below the cap"
    );
}

/// `walls-2d-70.py`: 72 spheres in 2D with random velocities and gravity, the two walls
/// appended after them; new wall contacts appear as the top wall comes down and the spheres
/// fall. Regenerate with `cd crates/engine/tests/fixtures && yade -n -x walls-2d-70.py`.
#[test]
fn yade_2d_spheres_between_walls_with_new_wall_contacts() {
    let mut planar = 0;
    replay_with("walls-2d-70", 1, |sim| planar += sim.last_step_was_planar() as u32);
    assert_eq!(planar, 3000);
}

/// `walls-3d.py`: 27 spheres in a box of four walls (floor and top along z, two side walls
/// along x, two of them moving in), with wall–wall pairs that stay potential. Regenerate with
/// `cd crates/engine/tests/fixtures && yade -n -x walls-3d.py`.
#[test]
fn yade_3d_spheres_in_a_box_of_walls() {
    let mut planar = 0;
    replay_with("walls-3d", 1, |sim| planar += sim.last_step_was_planar() as u32);
    assert_eq!(planar, 0);
}

/// The same scenes on two and three threads give the same numbers as on one, bit for bit
/// (and YADE's at every recorded step).
#[test]
fn wall_scenes_are_the_same_on_several_threads() {
    for name in ["walls-block", "walls-2d-70", "walls-3d"] {
        let one = replay(name, 1);
        assert_eq!(replay(name, 2), one, "{name}: two threads");
        assert_eq!(replay(name, 3), one, "{name}: three threads");
    }
}

/// The baseline x86-64 copies of the hot passes give YADE's numbers too (the others take the
/// x86-64-v3 copies where the CPU has them; results must not depend on it, see `isa`).
#[test]
fn wall_scenes_match_yade_with_the_baseline_copies() {
    isa::set_baseline_only(true);
    let bits = replay("walls-2d-70", 1);
    let bits3 = replay("walls-3d", 2);
    isa::set_baseline_only(false);
    assert_eq!(bits, replay("walls-2d-70", 1));
    assert_eq!(bits3, replay("walls-3d", 2));
}

/// Which wall's pairs come first in the container after the initial full sort, for N spheres in
/// a row (r = 0.01 at x = 0.04 k, y = 0.015) between a bottom wall (y = 0) and a top wall
/// (y = 0.03) appended after them in that order: measured on YADE 2023.02a, the lower-id
/// (bottom) wall for N = 1..6 and N >= 12, the top one for N = 7..11. Both walls' lower x
/// bounds are -inf, and libstdc++'s unstable sort decides the tie. (YADE also lists each wall's
/// spheres in increasing id order.)
#[test]
fn the_first_wall_in_the_container_is_yades() {
    for n in (1..=20).chain([25, 30, 40]) {
        let m = sphere_mat(1e8, 0.25, 28.6);
        let spheres: Vec<SphereSpec> = (0..n)
            .map(|k| SphereSpec {
                pos: Vec3::new(0.04 * k as f64, 0.015, 0.0),
                radius: 0.01,
                material: 0,
                blocked: BlockedDofs::parse("zXY").unwrap(),
                vel: Vec3::ZERO,
                ang_vel: Vec3::ZERO,
                mass: None,
            })
            .collect();
        let mut sim = Simulation::new(vec![m], &spheres, Settings { dt: 1e-6, ..Default::default() });
        let wall = |position, sense| WallSpec {
            position,
            axis: 1,
            sense,
            vel: Vec3::ZERO,
            material: FrictMaterial { young: 1e8, poisson: 0.25, friction_angle: 0.0 },
        };
        let bottom = sim.add_wall(&wall(0.0, 1));
        let top = sim.add_wall(&wall(0.03, -1));
        sim.step();
        let first = sim.interactions().id1[0] as usize;
        let want = if (7..=11).contains(&n) { top } else { bottom };
        assert_eq!(first, want, "N = {n}");
        // Every sphere is in a pair with each wall (within the wall's box), the wall first.
        let ix = sim.interactions();
        for w in [bottom, top] {
            let with: Vec<u32> = (0..ix.len()).filter(|&k| ix.id1[k] as usize == w).map(|k| ix.id2[k]).collect();
            assert_eq!(with, (0..n as u32).collect::<Vec<_>>(), "N = {n}, wall {w}");
        }
    }
}
