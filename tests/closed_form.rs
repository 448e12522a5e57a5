//! Closed-form checks (fixtures/cases/closed-form): a head-on impact, a free fall, a bonded
//! pair's tensile and shear breaks, YADE's local damping on an oscillator, the friction onset
//! with the ratchetting factor and a static bonded chain, in both engines, each against its
//! closed form computed here from the case's numbers; physics the closed form leaves out (a
//! spin, friction switched off while bonded) fails it; a scene it does not hold for is rejected
//! at input.

use crate::common;
use common::*;
use predicates::prelude::*;
use serde_json::Value;
use std::f64::consts::PI;

fn validate(case: &str, out: &std::path::Path, yade: &str) -> (i32, Value) {
    let o = dempar()
        .current_dir(repo())
        .args(["validate", case, "--yade", yade, "--json", "--out"])
        .arg(out)
        .output()
        .unwrap();
    let v = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stderr)));
    (o.status.code().unwrap(), v)
}

fn closed_form_case(name: &str) -> Value {
    let path = repo().join("fixtures/cases/closed-form").join(format!("{name}.json"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn figure<'a>(case: &'a Value, engine: &str, name: &str) -> &'a Value {
    &case["metrics"]["closed_form"][engine]["figures"][name]
}

#[test]
fn both_engines_meet_the_closed_forms() {
    if !need_yade("both_engines_meet_the_closed_forms") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let (code, v) = validate("fixtures/cases/closed-form", d.path(), "live");
    assert_eq!(code, 0, "{v}");
    let case = |n: &str| v["cases"].as_array().unwrap().iter().find(|c| c["name"] == n).unwrap().clone();
    let value = |c: &Value, e: &str, f: &str| figure(c, e, f)["value"].as_f64().unwrap();
    // Each engine's run keeps its derived outputs and verdict in summary.json, as in the verdict.
    for c in v["cases"].as_array().unwrap() {
        for engine in ["rust", "yade"] {
            let path = d.path().join(c["name"].as_str().unwrap()).join(engine).join("summary.json");
            let s: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            assert_eq!(s["closed_form"], c["metrics"]["closed_form"][engine], "{}", path.display());
            assert_eq!(s["engine"], engine);
        }
    }
    for engine in ["rust", "yade"] {
        // Head-on: r = 0.01 m, rho = 2600, E = 1e9 Pa; kn = E r = 1e7 N/m, m* = m / 2,
        // v0 = 1 m/s, dt = 1e-7 s.
        let c = case("head-on-impact");
        let m = 2600.0 * 4.0 / 3.0 * PI * 1e-6;
        let omega = (1e7 / (m / 2.0)).sqrt();
        assert!((value(&c, engine, "contact_time") - PI / omega).abs() <= 1e-7, "{c}");
        assert!((value(&c, engine, "max_overlap") - 1.0 / omega).abs() <= 1e-7, "{c}");
        assert!((value(&c, engine, "restitution") - 1.0).abs() <= 1e-7 * omega, "{c}");
        // Free fall: the integrator's own recurrence to rounding.
        let c = case("free-fall");
        assert!(value(&c, engine, "discrete_path_error") < 1e-13, "{c}");
        // Tensile break: T r^2 = 1e6 * 1e-4 = 100 N at kn = E r = 1e6 N/m, pulled at 0.05 m/s:
        // 2 ms, at most two steps of 10 us late; the bond held 100 N less at most one step's
        // increment kn v dt = 0.5 N.
        let c = case("bonded-tensile-break");
        let t = value(&c, engine, "break_time");
        assert!((2e-3..=2e-3 + 2e-5).contains(&t), "{c}");
        let f = value(&c, engine, "largest_bond_force");
        assert!((99.5..=100.0).contains(&f), "{c}");
        // Local damping 0.2 on kn = 1e6 N/m, m as above, v0 = 0.01 m/s, dt = 1e-6 s: half
        // cycles shrink by sqrt(0.8 / 1.2); the first excursion is v0 sqrt(m / (1.2 kn)).
        let c = case("local-damping");
        let w = (1e6 / m).sqrt() * 1e-6;
        assert!((value(&c, engine, "decay_per_half_cycle") - (0.8f64 / 1.2).sqrt()).abs() <= w, "{c}");
        let first = 0.01 * (m / 1.2e6).sqrt();
        assert!((value(&c, engine, "first_amplitude") - first).abs() <= w * first, "{c}");
        assert!(value(&c, engine, "half_cycles") >= 4.0, "{c}");
        // Friction onset: ks = kn = 1e6 N/m, overlap 1e-5 m (Fn = 10 N), v = 0.01 m/s, dt = 1e-6 s.
        // The first increment is ks v dt times the ratchetting factor 0.02 / (0.02 - 1e-5).
        let c = case("friction-onset");
        let alpha = 0.02 / (0.02 - 1e-5);
        assert!((value(&c, engine, "ratchetting_factor") - alpha).abs() <= 1e-12, "{c}");
        let onset = 10.0 * (PI / 6.0).tan() / (1e6 * 0.01 * alpha);
        assert!((value(&c, engine, "onset_time") - onset).abs() <= 2e-6, "{c}");
        assert!(value(&c, engine, "sliding_force_error") <= 1e-12, "{c}");
        // Shear break: C r^2 = 1e5 * 1e-4 = 10 N, plus Fn tan(30 deg) = 5.77 N, grown by 0.01 N a step.
        let c = case("bonded-shear-break");
        let cap = 10.0 + 10.0 * (PI / 6.0).tan();
        assert!((value(&c, engine, "largest_bond_shear") - cap).abs() <= 0.02, "{c}");
        assert!((value(&c, engine, "break_time") - cap / (1e6 * 0.01 * alpha)).abs() <= 3e-6, "{c}");
        assert!(value(&c, engine, "sliding_after_break_error") <= 1e-12, "{c}");
        // Static chain: four bonds of kn = 1e6 N/m in series under 5 N: 20 um, each bond 5 N.
        let c = case("static-chain");
        assert!((value(&c, engine, "end_displacement") - 2e-5).abs() <= 2e-14, "{c}");
        assert!(value(&c, engine, "bond_force_error") <= 1e-9, "{c}");
    }
}

#[test]
fn friction_the_bond_switches_off_fails_the_shear_break() {
    if !need_yade("friction_the_bond_switches_off_fails_the_shear_break") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let mut c = closed_form_case("bonded-shear-break");
    // cohesionDisablesFriction: the intact bond holds C r^2 alone, not C r^2 + Fn tan(phi).
    c["bond_settings"] = serde_json::json!({"cohesion_disables_friction": true});
    let p = d.path().join("no-friction-while-bonded.json");
    std::fs::write(&p, c.to_string()).unwrap();
    let (code, v) = validate(p.to_str().unwrap(), &d.path().join("out"), "live");
    assert_eq!(code, 1, "{v}");
    let failures = v["cases"][0]["failures"].as_array().unwrap();
    assert!(failures.iter().any(|f| f.as_str().unwrap().contains("largest_bond_shear")), "{failures:?}");
    assert_eq!(v["cases"][0]["metrics"]["max_rel_force_diff"], 0.0);
}

#[test]
fn a_spin_the_closed_form_leaves_out_fails_it() {
    if !need_yade("a_spin_the_closed_form_leaves_out_fails_it") {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let mut c = closed_form_case("head-on-impact");
    // Friction turns the spin into sliding: the spheres leave faster than they came.
    c["spheres"][0]["angular_velocity"] = serde_json::json!([0.0, 0.0, 50.0]);
    let p = d.path().join("spinning.json");
    std::fs::write(&p, c.to_string()).unwrap();
    let (code, v) = validate(p.to_str().unwrap(), &d.path().join("out"), "live");
    assert_eq!(code, 1, "{v}");
    let failures = v["cases"][0]["failures"].as_array().unwrap();
    assert!(failures.iter().any(|f| f.as_str().unwrap().contains("restitution")), "{failures:?}");
    // The engines still agree bit for bit: the closed form is what fails.
    assert_eq!(v["cases"][0]["metrics"]["max_rel_force_diff"], 0.0);
}

/// `dempar run` of `c` (written to `dir/name`) is refused at input, naming `message`.
fn rejected(dir: &std::path::Path, c: &Value, name: &str, message: &str) {
    let p = dir.join(name);
    std::fs::write(&p, c.to_string()).unwrap();
    dempar()
        .current_dir(repo())
        .args(["run"])
        .arg(&p)
        .args(["--engine", "rust", "--out"])
        .arg(dir.join("never"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains(message));
}

#[test]
fn a_scene_the_closed_form_does_not_hold_for_exits_2() {
    let d = tempfile::tempdir().unwrap();
    let mut c = closed_form_case("head-on-impact");
    c["damping"] = serde_json::json!(0.2);
    rejected(
        d.path(),
        &c,
        "damped.json",
        "compare.closed_form.check = head_on_impact: expected a scene it holds for: damping 0",
    );
    // A chain without damping never comes to rest: the static closed form is refused.
    let mut c = closed_form_case("static-chain");
    c["damping"] = serde_json::json!(0.0);
    rejected(d.path(), &c, "undamped-chain.json", "static_chain: expected a scene it holds for: damping above 0");
}
