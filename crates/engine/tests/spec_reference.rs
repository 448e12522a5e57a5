//! Each branch of the contact law, the geometry and the integrator against the reference values
//! measured from YADE 2023.02a (docs/model.md 10). Every comparison is exact. The
//! two-sphere scenes of p01-p03 are planar, so each runs twice: on the planar kernel and on the
//! 3D path (`planar_kernel` off), which must give the same numbers.

use dempar_engine::*;

thread_local! {
    /// Whether this thread's scenes run on the planar kernel (the default: every scene of
    /// p01-p03 is planar) or on the 3D path, which must give YADE's numbers too.
    static PLANAR: std::cell::Cell<bool> = const { std::cell::Cell::new(true) };
}

fn new_sim(materials: Vec<CohFrictMaterial>, spheres: &[SphereSpec]) -> Simulation {
    let mut sim = Simulation::new(materials, spheres, Default::default());
    sim.settings.planar_kernel = PLANAR.get();
    sim
}

/// Runs `test` on the planar kernel, then on the 3D path (geometry, law and integrator in 3D).
fn on_both_paths(test: fn()) {
    for planar in [true, false] {
        PLANAR.set(planar);
        test();
    }
    PLANAR.set(true);
}

/// The scenes do run on the path `on_both_paths` asks for.
#[test]
fn the_scenes_run_on_the_path_asked_for() {
    for planar in [true, false] {
        PLANAR.set(planar);
        for mut sim in [p02(), p03(true, 2e5)] {
            sim.step();
            sim.step();
            assert_eq!(sim.last_step_was_planar(), planar);
        }
    }
    PLANAR.set(true);
}

fn mat(young: f64, poisson: f64, phi_deg: f64, cn: f64, cs: f64) -> CohFrictMaterial {
    CohFrictMaterial {
        young,
        poisson,
        friction_angle: phi_deg.to_radians(),
        density: 2600.0,
        normal_cohesion: cn,
        shear_cohesion: cs,
        ..Default::default()
    }
}

fn sphere(pos: [f64; 3], r: f64, material: usize, blocked: &str, vel: [f64; 3]) -> SphereSpec {
    SphereSpec {
        pos: Vec3::from_array(pos),
        radius: r,
        material,
        blocked: BlockedDofs::parse(blocked).unwrap(),
        vel: Vec3::from_array(vel),
        ang_vel: Vec3::ZERO,
        mass: None,
    }
}

/// Two fixed spheres bonded by setCohesionNow in step 0.
fn bonded_pair(m: CohFrictMaterial, x1: f64, v1: [f64; 3], dt: f64) -> Simulation {
    let mut sim = new_sim(
        vec![m],
        &[sphere([0.0; 3], 0.01, 0, "xyzXYZ", [0.0; 3]), sphere([x1, 0.0, 0.0], 0.01, 0, "xyzXYZ", v1)],
    );
    sim.settings.dt = dt;
    sim.set_cohesion_now();
    sim
}

fn p02() -> Simulation {
    bonded_pair(mat(1e8, 0.25, 30.0, 1e6, 1e6), 0.02, [0.1, 0.0, 0.0], 1e-4)
}

#[test]
fn p02_tension_of_a_fragile_bond() {
    on_both_paths(p02_tension_of_a_fragile_bond_on_one_path)
}

fn p02_tension_of_a_fragile_bond_on_one_path() {
    let mut sim = p02();
    let mut fn_x = Vec::new();
    for _ in 0..11 {
        sim.step();
        fn_x.push((sim.interactions().un[0], sim.interactions().normal_force[0].x, sim.bodies().force[0].x));
    }
    assert_eq!(fn_x[0], (0.0, 0.0, 0.0));
    assert_eq!(fn_x[1], (-9.999999999999593e-06, -9.999999999999593, 9.999999999999593));
    assert_eq!(fn_x[10], (-9.999999999999593e-05, -99.99999999999592, 99.99999999999592));
    assert!(sim.interactions().real[0]);
    sim.step();
    assert!(!sim.interactions().real[0], "erased in step 12");
    assert_eq!(sim.bodies().force[0].x, 0.0);
    assert_eq!(sim.breaks().len(), 1);
    assert_eq!(sim.breaks()[0].mode, BreakMode::Tension);
    assert_eq!(sim.breaks()[0].step, 11);
}

#[test]
fn p02_non_fragile_with_default_unp_max_breaks_at_first_yield() {
    on_both_paths(p02_non_fragile_with_default_unp_max_breaks_at_first_yield_on_one_path)
}

fn p02_non_fragile_with_default_unp_max_breaks_at_first_yield_on_one_path() {
    let mut m = mat(1e8, 0.25, 30.0, 1e6, 1e6);
    m.fragile = false;
    let mut sim = bonded_pair(m, 0.02, [0.1, 0.0, 0.0], 1e-4);
    for _ in 0..11 {
        sim.step();
    }
    assert!(sim.interactions().is_bond(0), "still a bond at step 11");
    sim.step();
    assert!(!sim.interactions().real[0], "erased at its first yield, in step 12");
    assert_eq!(sim.breaks().len(), 1);
    assert_eq!((sim.breaks()[0].mode, sim.breaks()[0].step), (BreakMode::Tension, 11));
}

#[test]
fn p02_non_fragile_plastic_tension_and_unloading() {
    on_both_paths(p02_non_fragile_plastic_tension_and_unloading_on_one_path)
}

fn p02_non_fragile_plastic_tension_and_unloading_on_one_path() {
    let mut m = mat(1e8, 0.25, 30.0, 1e6, 1e6);
    m.fragile = false;
    let mut sim = bonded_pair(m, 0.02, [0.1, 0.0, 0.0], 1e-4);
    sim.step();
    sim.apply_bond_settings(BondSettings { unp_max: -1.0, cohesion_disables_friction: false });
    for _ in 1..12 {
        sim.step();
    }
    let ix = sim.interactions();
    assert_eq!(ix.un[0], -0.00010999999999999552);
    assert_eq!(ix.normal_force[0].x, -100.0);
    assert_eq!(sim.bodies().force[0].x, 100.0);
    assert_eq!(ix.unp[0], -9.999999999995513e-06);
    for _ in 12..16 {
        sim.step();
    }
    let v = sim.bodies().vel[1];
    sim.set_velocity(1, Vec3::new(-0.1, v.y, v.z));
    for _ in 16..18 {
        sim.step();
    }
    let ix = sim.interactions();
    assert_eq!(ix.un[0], -0.0001499999999999939);
    assert_eq!(ix.normal_force[0].x, -90.00000000000041);
    assert_eq!(sim.bodies().force[0].x, 90.00000000000041);
    assert_eq!(ix.unp[0], -5.9999999999993476e-05);
}

#[test]
fn p02_non_fragile_with_positive_unp_max() {
    on_both_paths(p02_non_fragile_with_positive_unp_max_on_one_path)
}

fn p02_non_fragile_with_positive_unp_max_on_one_path() {
    let mut m = mat(1e8, 0.25, 30.0, 1e6, 1e6);
    m.fragile = false;
    let mut sim = bonded_pair(m, 0.02, [0.1, 0.0, 0.0], 1e-4);
    sim.step();
    sim.apply_bond_settings(BondSettings { unp_max: 2.5e-5, cohesion_disables_friction: false });
    for _ in 1..13 {
        sim.step();
    }
    assert_eq!(sim.interactions().unp[0], -1.9999999999995106e-05);
    sim.step();
    assert!(!sim.interactions().real[0], "erased in step 14");
}

#[test]
fn p02_non_cohesive_pair_opens() {
    on_both_paths(p02_non_cohesive_pair_opens_on_one_path)
}

fn p02_non_cohesive_pair_opens_on_one_path() {
    let m = mat(1e8, 0.25, 30.0, 1e6, 1e6);
    let mut sim = new_sim(
        vec![m],
        &[
            sphere([0.0; 3], 0.01, 0, "xyzXYZ", [0.0; 3]),
            sphere([0.02 - 2.5e-5, 0.0, 0.0], 0.01, 0, "xyzXYZ", [0.1, 0.0, 0.0]),
        ],
    );
    sim.settings.dt = 1e-4;
    let mut fns = Vec::new();
    for _ in 0..3 {
        sim.step();
        fns.push(sim.interactions().normal_force[0].x);
    }
    assert_eq!(fns, vec![25.000000000000718, 15.000000000001123, 5.000000000001531]);
    sim.step();
    assert!(!sim.interactions().real[0]);
    assert!(sim.breaks().is_empty(), "never was a bond");
}

/// The spec's `Fn` column in 10.3 is `norm(normalForce)`: at iter 10, 11 and 16 it equals the
/// norm, while `normalForce.x` is smaller once the normal tilts. At iter 2 the spec prints
/// 9.997498749532433; YADE 2023.02a, running this scene (fixtures/yade-records/p03-shear/p03.py,
/// its output beside it), prints a norm of 9.997498749532431, 2 ulp less, and that recorded run
/// is what we test against (the spec's figure is likely `kn*un`, rounded once less).
fn scalar_fn(ix: &dempar_engine::interactions::Interactions) -> f64 {
    ix.normal_force[0].norm()
}

fn p03(fragile: bool, cs: f64) -> Simulation {
    let mut m = mat(1e8, 0.25, 30.0, 1e6, cs);
    m.fragile = fragile;
    bonded_pair(m, 0.02 - 1e-5, [0.0, 0.1, 0.0], 1e-4)
}

/// docs/model.md 4.1: a contact whose `iterMadeReal` is the step's own starts its law with no shear
/// force, whatever its slot held. (Ip2 leaves a new contact's shear force zero anyway, so only
/// a slot loaded as made in this step shows it; the contact pass zeroes those ahead of the law.)
#[test]
fn p41_a_contact_made_in_this_step_starts_without_shear_force() {
    on_both_paths(p41_a_contact_made_in_this_step_starts_without_shear_force_on_one_path)
}

fn p41_a_contact_made_in_this_step_starts_without_shear_force_on_one_path() {
    let sheared = || {
        let mut sim = p03(true, 2e5);
        for _ in 0..5 {
            sim.step();
        }
        assert!(sim.interactions().real[0] && sim.interactions().shear_force[0] != Vec3::ZERO);
        sim
    };
    let junk = Vec3::new(3.0, -7.0, 0.0);
    let (mut made_now, mut zeroed, mut kept) = (sheared(), sheared(), sheared());
    let edit = |s: &mut Simulation, shear: Vec3, made_now: bool| {
        let mut ix = s.interactions().clone();
        ix.shear_force[0] = shear;
        if made_now {
            ix.iter_made_real[0] = s.iter();
        }
        s.set_interactions(&ix);
    };
    edit(&mut made_now, junk, true);
    edit(&mut zeroed, Vec3::ZERO, false);
    edit(&mut kept, junk, false);
    for s in [&mut made_now, &mut zeroed, &mut kept] {
        s.step();
    }
    let state = |s: &Simulation| {
        let (f, t) = (s.bodies().force[1], s.bodies().torque[1]);
        [s.interactions().shear_force[0], f, t].map(|v| v.to_array().map(f64::to_bits))
    };
    assert_eq!(state(&made_now), state(&zeroed));
    // The junk does reach the law of a slot not made in this step.
    assert_ne!(state(&kept), state(&zeroed));
}

#[test]
fn p03_shear_of_a_fragile_bond() {
    on_both_paths(p03_shear_of_a_fragile_bond_on_one_path)
}

fn p03_shear_of_a_fragile_bond_on_one_path() {
    let mut sim = p03(true, 2e5);
    let mut rows = Vec::new();
    for _ in 0..16 {
        sim.step();
        let ix = sim.interactions();
        rows.push((scalar_fn(ix), ix.shear_force[0], ix.cohesion_broken[0], sim.bodies().torque[1]));
    }
    assert_eq!(sim.interactions().kn[0], 1e6);
    assert_eq!(sim.interactions().ks[0], 250000.0);
    assert_eq!(rows[0].0, 9.999999999999593);
    assert_eq!(rows[0].1, Vec3::new(0.0, -2.501250625312657, 0.0));
    assert_eq!(rows[0].3, Vec3::new(0.0, 0.0, 0.02500000000000001));
    // Iter 2 against YADE's recorded run (see scalar_fn), not the spec's table.
    let yade = p03_record(2);
    assert_eq!(rows[1].0, yade["norm_fn"]);
    assert_eq!(sim_fn_x_at_iter2(), yade["fn_x"]);
    assert_eq!(rows[1].1, Vec3::new(0.0025025012499993943, -5.0025003117179505, 0.0));
    assert_eq!(rows[1].1.norm(), 5.002500937656154);
    assert_eq!(rows[1].3, Vec3::new(0.0, 0.0, 0.05000000312812716));
    assert_eq!(rows[9].0, 9.797399726035884);
    assert_eq!(rows[9].1, Vec3::new(0.11261069631735973, -25.012088446857067, 0.0));
    assert_eq!(rows[9].1.norm(), 25.012341946373713);
    assert!(!rows[9].2);
    assert_eq!(rows[9].3, Vec3::new(0.0, 0.0, 0.2500008915076707));
    assert_eq!(rows[10].0, 9.749876502294224);
    assert_eq!(rows[10].1, Vec3::new(0.02815919478860827, -5.629023390406653, 0.0));
    assert_eq!(rows[10].1.norm(), 5.629093823165177);
    assert!(rows[10].2, "cohesion lost in iter 11");
    assert_eq!(rows[10].3, Vec3::new(0.0, 0.0, 0.05626349674685393));
    assert_eq!(rows[15].0, 9.43722653111434);
    assert_eq!(rows[15].1, Vec3::new(0.04088368011062532, -5.448431889809221, 0.0));
    assert_eq!(rows[15].1.norm(), 5.4485852781423425);
    assert!(sim.interactions().real[0], "a shear failure keeps the contact");
    assert_eq!(sim.breaks().len(), 1);
    assert_eq!((sim.breaks()[0].mode, sim.breaks()[0].step), (BreakMode::Shear, 10));
}

/// One line of YADE 2023.02a's output for the p03 scene: `iter N name value name value ...`.
fn p03_record(iter: u32) -> std::collections::HashMap<String, f64> {
    let text = include_str!("../../../fixtures/yade-records/p03-shear/p03.out");
    let line = text.lines().find(|l| l.starts_with(&format!("iter {iter} "))).expect("iter in p03.out");
    let words: Vec<&str> = line.split_whitespace().collect();
    let mut m = std::collections::HashMap::new();
    let mut k = 2;
    while k < words.len() {
        let n = match words[k] {
            "fs" => 3,
            _ => 1,
        };
        for j in 0..n {
            if let Ok(v) = words[k + 1 + j].parse::<f64>() {
                m.insert(if n == 1 { words[k].to_string() } else { format!("{}{j}", words[k]) }, v);
            }
        }
        k += 1 + n;
    }
    m
}

/// Every recorded iter of the p03 run, not only the spec's rows: the norm of the normal force,
/// the shear force and the torque, bit for bit.
#[test]
fn p03_every_iter_matches_yades_recorded_run() {
    on_both_paths(p03_every_iter_matches_yades_recorded_run_on_one_path)
}

fn p03_every_iter_matches_yades_recorded_run_on_one_path() {
    let mut sim = p03(true, 2e5);
    for it in 1..=16 {
        sim.step();
        let ix = sim.interactions();
        let y = p03_record(it);
        assert_eq!(ix.normal_force[0].norm(), y["norm_fn"], "iter {it}");
        assert_eq!(ix.normal_force[0].x, y["fn_x"], "iter {it}");
        assert_eq!(ix.shear_force[0], Vec3::new(y["fs0"], y["fs1"], y["fs2"]), "iter {it}");
        assert_eq!(sim.bodies().torque[1].z, y["torque_z"], "iter {it}");
    }
}

/// normalForce.x at iter 2 of the same scene.
fn sim_fn_x_at_iter2() -> f64 {
    let mut sim = p03(true, 2e5);
    sim.step();
    sim.step();
    sim.interactions().normal_force[0].x
}

#[test]
fn p03_non_fragile_bond_stays_plastic_in_shear() {
    on_both_paths(p03_non_fragile_bond_stays_plastic_in_shear_on_one_path)
}

fn p03_non_fragile_bond_stays_plastic_in_shear_on_one_path() {
    let mut sim = p03(false, 2e5);
    for _ in 0..11 {
        sim.step();
    }
    let ix = sim.interactions();
    assert_eq!(scalar_fn(ix), 9.749876502294224);
    assert_eq!(ix.shear_force[0], Vec3::new(0.12820796168862297, -25.62877314494713, 0.0));
    assert_eq!(ix.shear_force[0].norm(), 25.629093823165178);
    assert!(!ix.cohesion_broken[0]);
    assert_eq!(sim.bodies().torque[1], Vec3::new(0.0, 0.0, 0.256165997981831));
}

#[test]
fn p03_zero_shear_cohesion_loses_cohesion_at_iter_3() {
    on_both_paths(p03_zero_shear_cohesion_loses_cohesion_at_iter_3_on_one_path)
}

fn p03_zero_shear_cohesion_loses_cohesion_at_iter_3_on_one_path() {
    let mut sim = p03(true, 0.0);
    for _ in 0..2 {
        sim.step();
    }
    assert!(!sim.interactions().cohesion_broken[0]);
    sim.step();
    assert!(sim.interactions().cohesion_broken[0]);
    assert_eq!(sim.interactions().shear_force[0].norm(), 5.767726302453577);
}

#[test]
fn p03_cohesion_disables_friction() {
    on_both_paths(p03_cohesion_disables_friction_on_one_path)
}

fn p03_cohesion_disables_friction_on_one_path() {
    let mut sim = p03(true, 2e5);
    sim.step();
    sim.apply_bond_settings(BondSettings { unp_max: 0.0, cohesion_disables_friction: true });
    for _ in 1..7 {
        sim.step();
    }
    assert!(!sim.interactions().cohesion_broken[0]);
    assert_eq!(sim.interactions().shear_force[0].norm(), 17.508703989436935);
    sim.step();
    assert!(sim.interactions().cohesion_broken[0]);
    assert_eq!(sim.interactions().shear_force[0].norm(), 5.702742120447508);
}

fn p04(eta_roll: f64, eta_twist: f64, incremental: bool) -> Simulation {
    let m = CohFrictMaterial {
        young: 1e8,
        poisson: 0.3,
        friction_angle: 25f64.to_radians(),
        density: 2500.0,
        normal_cohesion: 1e9,
        shear_cohesion: 1e9,
        alpha_kr: 2.0,
        alpha_ktw: 1.5,
        eta_roll,
        eta_twist,
        moment_rotation_law: true,
        ..Default::default()
    };
    let mut s0 = sphere([0.0; 3], 0.01, 0, "xyzXYZ", [0.002, -0.001, 0.0]);
    s0.ang_vel = Vec3::new(1.0, -2.0, 3.0);
    let mut s1 = sphere([0.0215, 0.001, -0.0005], 0.012, 0, "xyzXYZ", [0.01, 0.05, -0.03]);
    s1.ang_vel = Vec3::new(-2.0, 0.5, 1.0);
    let mut sim = Simulation::new(vec![m], &[s0, s1], Default::default());
    sim.settings.dt = 1e-4;
    sim.settings.law.use_incremental_form = incremental;
    sim.set_cohesion_now();
    sim
}

#[test]
fn p04_general_kinematics_with_moments() {
    let mut sim = p04(-1.0, -1.0, false);
    let start = sim.bodies().clone();
    sim.step();
    let ix = sim.interactions();
    // The increment is handed from geometry to law within the step, not stored: recompute it
    // from the start-of-step state with the function the step uses.
    let p = contact::PairState::gather(&start.kinematics(), 0, 1, false);
    let shear_inc = contact::shear_increment(&p, ix.normal[0], ix.un[0], sim.settings.dt);
    assert_eq!(ix.kn[0], 1090909.0909090908);
    assert_eq!(ix.ks[0], 327272.7272727273);
    assert_eq!(ix.kr[0], 78.54545454545455);
    assert_eq!(ix.ktw[0], 58.90909090909091);
    assert_eq!(ix.un[0], 0.0004709498583890144);
    assert_eq!(ix.normal[0], Vec3::new(0.9986506538179852, 0.046448867619441184, -0.023224433809720592));
    assert_eq!(shear_inc, Vec3::new(-1.4807017119979563e-07, 9.97272720851929e-07, -4.372471919887357e-06));
    assert_eq!(ix.shear_force[0], Vec3::new(0.04845932875629676, -0.326380163187904, 1.4309908101449533));
    assert_eq!(ix.normal_force[0], Vec3::new(513.0702370861928, 23.863731957497343, -11.931865978748672));
    assert_eq!(sim.bodies().torque[0], Vec3::new(-0.0005750124560672046, 0.013965080692615373, 0.003204625774340941));
    assert_eq!(sim.bodies().torque[1], Vec3::new(-0.0006927882724837974, 0.01682545138987923, 0.0038610070629551685));
    for _ in 1..30 {
        sim.step();
    }
    let ix = sim.interactions();
    assert_eq!(ix.un[0], 0.00043821942301607367);
    assert_eq!(ix.twist[0], 0.008156351918656927);
    assert_eq!(ix.bending[0], Vec3::new(0.0005728921951277353, -0.0076547549982087845, 0.006036763256779194));
    assert_eq!(ix.shear_force[0], Vec3::new(1.6854291286181917, -9.697457957220362, 42.834678186669166));
    assert_eq!(ix.moment_twist[0], Vec3::new(0.47962354608624796, 0.02557983332182963, -0.01308072319880997));
    assert_eq!(ix.moment_bending[0], Vec3::new(0.044998077871851214, -0.6012462107683991, 0.47416031398702035));
    assert_eq!(sim.bodies().torque[0], Vec3::new(-0.5443439675963411, 0.9943268054517503, -0.3655219098469188));
    assert_eq!(sim.bodies().torque[1], Vec3::new(0.5008664483267519, -0.07139811300593257, 0.5761769410485053));
    let q = sim.bodies().ori[0];
    assert_eq!(
        (q.w, q.x, q.y, q.z),
        (0.9999842500413438, 0.0014999921250124035, -0.002999984250024807, 0.004499976375037211)
    );
}

#[test]
fn p04_moment_plasticity() {
    let mut sim = p04(0.05, 0.02, false);
    for _ in 0..30 {
        sim.step();
    }
    let ix = sim.interactions();
    assert_eq!(ix.max_roll_pl[0], 0.0005);
    assert_eq!(ix.max_twist_pl[0], 0.0002);
    assert_eq!(ix.moment_twist[0], Vec3::new(0.09544043243250289, 0.005090138659180324, -0.0026029370092680937));
    assert_eq!(ix.moment_bending[0], Vec3::new(0.014022528532942747, -0.18736338405018044, 0.14776023435950708));
}

#[test]
fn p04_incremental_moment_form() {
    let mut sim = p04(-1.0, -1.0, true);
    for _ in 0..30 {
        sim.step();
    }
    let ix = sim.interactions();
    assert_eq!(ix.moment_twist[0], Vec3::new(0.497522301917166, 0.026534371328409807, -0.013568973943075184));
    assert_eq!(ix.moment_bending[0], Vec3::new(0.04647634697863358, -0.6216378310880185, 0.48848572612872093));
}

fn p05(blocked: &str, v0: [f64; 3], w0: [f64; 3], force: [f64; 3], torque: [f64; 3]) -> Simulation {
    let m = CohFrictMaterial { density: 2600.0, ..Default::default() };
    let mut s = sphere([0.0; 3], 0.01, 0, blocked, v0);
    s.ang_vel = Vec3::from_array(w0);
    let mut sim = Simulation::new(vec![m], &[s], Default::default());
    sim.settings.dt = 1e-5;
    sim.settings.damping = 0.2;
    sim.set_loads(vec![ExternalLoad { body: 0, force: Vec3::from_array(force), torque: Vec3::from_array(torque) }]);
    sim
}

#[test]
fn p05_newton_damping_cases() {
    let mut sim = p05("", [0.0; 3], [0.0; 3], [1.0, -2.0, 0.0], [1e-4, 0.0, -3e-4]);
    sim.step();
    assert_eq!(sim.bodies().vel[0], Vec3::new(0.0007345612758087477, -0.0014691225516174954, 0.0));
    assert_eq!(sim.bodies().ang_vel[0], Vec3::new(0.0018364031895218695, 0.0, -0.005509209568565607));
    for _ in 1..5 {
        sim.step();
    }
    assert_eq!(sim.bodies().vel[0], Vec3::new(0.0036728063790437385, -0.007345612758087477, 0.0));
    assert_eq!(sim.bodies().ang_vel[0], Vec3::new(0.009182015947609347, 0.0, -0.027546047842828034));

    // N2: load reversed before step 4.
    let mut sim = p05("", [0.0; 3], [0.0; 3], [1.0, -2.0, 0.0], [1e-4, 0.0, -3e-4]);
    for _ in 0..3 {
        sim.step();
    }
    sim.set_loads(vec![ExternalLoad {
        body: 0,
        force: Vec3::new(-1.0, 2.0, 0.0),
        torque: Vec3::new(-1e-4, 0.0, 3e-4),
    }]);
    sim.step();
    assert_eq!(sim.bodies().vel[0], Vec3::new(0.0011018419137131215, -0.002203683827426243, 0.0));
    assert_eq!(sim.bodies().ang_vel[0], Vec3::new(0.0027546047842828053, 0.0, -0.008263814352848411));
    sim.step();
    assert_eq!(sim.bodies().vel[0], Vec3::new(0.0, 0.0, 0.0));
    assert_eq!(sim.bodies().ang_vel[0], Vec3::new(1.734723475976807e-18, 0.0, 0.0));

    let mut sim = p05("", [-0.01, 0.01, 0.0], [0.0; 3], [1.0, -2.0, 0.5], [0.0; 3]);
    sim.step();
    assert_eq!(sim.bodies().vel[0], Vec3::new(-0.008898158086286878, 0.007796316172573757, 0.00036728063790437385));
}

#[test]
fn p05_gravity_and_blocked_dofs() {
    let mut sim = p05("", [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
    sim.settings.gravity = Vec3::new(0.0, 0.0, -9.81);
    sim.step();
    assert_eq!(sim.bodies().vel[0], Vec3::new(0.0, 0.0, -7.848000000000001e-05));

    let mut sim = p05("zXY", [0.0, 0.0, 0.5], [1.0, 2.0, 3.0], [1.0, -2.0, 3.0], [1e-4, 2e-4, -3e-4]);
    sim.step();
    assert_eq!(sim.bodies().vel[0], Vec3::new(0.0007345612758087477, -0.0014691225516174954, 0.5));
    assert_eq!(sim.bodies().ang_vel[0], Vec3::new(1.0, 2.0, 2.9917361856471514));
}

#[test]
fn p05_free_spin_orientation() {
    let mut sim = p05("", [0.0; 3], [3.0, -4.0, 12.0], [0.0; 3], [0.0; 3]);
    sim.settings.dt = 1e-3;
    sim.step();
    let q = sim.bodies().ori[0];
    assert_eq!(
        (q.w, q.x, q.y, q.z),
        (0.9999788750743775, 0.0014999894375223135, -0.001999985916696418, 0.005999957750089254)
    );
}

#[test]
fn p01_bonds_at_a_distance_start_in_tension() {
    on_both_paths(p01_bonds_at_a_distance_start_in_tension_on_one_path)
}

fn p01_bonds_at_a_distance_start_in_tension_on_one_path() {
    let mut m1 = mat(3e7, 0.3, 30.0, 1e7, 2e7);
    let mut m2 = mat(5e7, 0.2, 20.0, 3e7, 1e7);
    m1.density = 2600.0;
    m2.density = 2000.0;
    let mut sim = new_sim(
        vec![m1.clone(), m2.clone()],
        &[sphere([0.0; 3], 0.01, 0, "xyzXYZ", [0.0; 3]), sphere([0.026, 0.0, 0.0], 0.015, 1, "xyzXYZ", [0.0; 3])],
    );
    sim.settings.dt = 1e-5;
    sim.settings.detection_factor = 1.2;
    sim.settings.aabb_enlarge_factor = 1.2;
    sim.set_cohesion_now();
    sim.step();
    let ix = sim.interactions();
    assert_eq!(ix.normal_adhesion[0], 1000.0);
    assert_eq!(ix.un[0], -0.0009999999999999974);
    assert_eq!(ix.normal_force[0].x, -428.5714285714275);
    assert_eq!(ix.contact_point[0].x, 0.010499999999999999);

    // A0: weak bond breaks in the step it is created.
    m1.normal_cohesion = 1e5;
    m2.normal_cohesion = 3e5;
    let mut sim = new_sim(
        vec![m1, m2],
        &[sphere([0.0; 3], 0.01, 0, "xyzXYZ", [0.0; 3]), sphere([0.026, 0.0, 0.0], 0.015, 1, "xyzXYZ", [0.0; 3])],
    );
    sim.settings.detection_factor = 1.2;
    sim.settings.aabb_enlarge_factor = 1.2;
    sim.set_cohesion_now();
    sim.step();
    assert_eq!(sim.interactions().count_real(), 0);
    // It was a bond that broke (a pair never bonded is erased too, but logs no break).
    assert_eq!(sim.breaks().len(), 1);
    assert_eq!((sim.breaks()[0].mode, sim.breaks()[0].step), (BreakMode::Tension, 0));
}

#[test]
fn set_cohesion_now_lasts_one_iteration_from_the_first_physics_call() {
    on_both_paths(set_cohesion_now_lasts_one_iteration_from_the_first_physics_call_on_one_path)
}

fn set_cohesion_now_lasts_one_iteration_from_the_first_physics_call_on_one_path() {
    let m = mat(1e8, 0.25, 30.0, 1e6, 1e6);
    // (0,1) touch in step 0 and start the latch; body 2 arrives later: frictional only.
    let mut sim = new_sim(
        vec![m.clone()],
        &[
            sphere([0.0; 3], 0.01, 0, "xyzXYZ", [0.0; 3]),
            sphere([0.02, 0.0, 0.0], 0.01, 0, "xyzXYZ", [0.0; 3]),
            sphere([0.0401, 0.0, 0.0], 0.01, 0, "xyzXYZ", [-0.1, 0.0, 0.0]),
        ],
    );
    sim.settings.dt = 1e-4;
    sim.set_cohesion_now();
    for _ in 0..15 {
        sim.step();
    }
    let ix = sim.interactions();
    let k01 = ix.find(0, 1).unwrap();
    let k12 = ix.find(1, 2).unwrap();
    assert!(ix.is_bond(k01));
    assert!(ix.real[k12] && ix.cohesion_broken[k12]);

    // With no contact at all in step 0 the flag stays armed and bonds the first contact.
    let mut sim = new_sim(
        vec![m],
        &[
            sphere([0.0; 3], 0.01, 0, "xyzXYZ", [0.0; 3]),
            sphere([0.0201, 0.0, 0.0], 0.01, 0, "xyzXYZ", [-0.1, 0.0, 0.0]),
        ],
    );
    sim.settings.dt = 1e-4;
    sim.set_cohesion_now();
    for _ in 0..15 {
        sim.step();
    }
    assert!(sim.interactions().is_bond(0));
}
