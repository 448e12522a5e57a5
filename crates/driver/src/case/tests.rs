//! The case file's checks: every bad value named with its file and field.

use super::build::build;
use super::*;

const GOOD: &str = r#"{
  "materials": [{"name": "m", "young": 1e8, "poisson": 0.25, "friction_angle_deg": 30, "density": 2600}],
  "spheres": [{"pos": [0, 0, 0], "radius": 0.01, "material": "m", "blocked": "xyzXYZ"},
              {"pos": [0.02, 0, 0], "radius": 0.01, "material": "m"}],
  "time_step": {"p_wave_factor": 0.5},
  "steps": 10
}"#;

fn load_str(text: &str) -> Result<ResolvedCase, String> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.json");
    std::fs::write(&p, text).unwrap();
    load(&p).map_err(|e| e.to_string())
}

fn with(field: &str, replacement: &str) -> String {
    assert!(GOOD.contains(field), "{field}");
    GOOD.replacen(field, replacement, 1)
}

#[test]
fn good_case_resolves_with_yade_defaults() {
    let c = load_str(GOOD).unwrap();
    assert_eq!(c.name, "c");
    assert_eq!(c.damping, 0.2);
    assert_eq!(c.materials[0].normal_cohesion, -1.0, "YADE's default cohesion is -1");
    assert_eq!(c.materials[0].friction_angle, 30f64.to_radians());
    assert_eq!(c.bond_settings.unp_max, 0.0);
    assert_eq!(c.bonds.method, BondMethod::None);
}

/// The time step against the measured PWaveTimeStep values of docs/model.md 10.6: a sphere with
/// r = 0.01, E = 5e7, rho = 2000 gives 6.324555320336758e-05, one with E = 3e7, rho = 2600
/// 9.309493362512628e-05; the scene's is the smaller, times the factor (a halving is exact).
#[test]
fn p_wave_time_step_is_yades() {
    let text = |young2: &str| {
        format!(
            r#"{{
  "materials": [{{"name": "a", "young": 5e7, "poisson": 0.25, "friction_angle_deg": 30, "density": 2000}},
                {{"name": "b", "young": {young2}, "poisson": 0.25, "friction_angle_deg": 30, "density": 2600}}],
  "spheres": [{{"pos": [0, 0, 0], "radius": 0.01, "material": "a"}},
              {{"pos": [0.05, 0, 0], "radius": 0.01, "material": "b"}}],
  "time_step": {{"p_wave_factor": 0.5}},
  "steps": 10
}}"#
        )
    };
    assert_eq!(build(&load_str(&text("3e7")).unwrap()).settings.dt, 0.5 * 6.324555320336758e-05);
    // With a softened 100 times (its step 10 times longer), b's is the smaller.
    let b_alone = text("3e7").replace(r#""young": 5e7"#, r#""young": 5e5"#);
    assert_eq!(build(&load_str(&b_alone).unwrap()).settings.dt, 0.5 * 9.309493362512628e-05);
}

#[test]
fn each_bad_value_names_file_field_and_value() {
    let cases = [
        (
            with(r#""radius": 0.01, "material": "m", "b"#, r#""radius": -0.01, "material": "m", "b"#),
            "spheres[0].radius = -0.01",
        ),
        (with(r#""young": 1e8"#, r#""young": 0"#), "materials[0].young = 0"),
        (with(r#""poisson": 0.25"#, r#""poisson": -1"#), "materials[0].poisson = -1"),
        (with(r#""friction_angle_deg": 30"#, r#""friction_angle_deg": 95"#), "materials[0].friction_angle_deg = 95"),
        (with(r#""material": "m", "b"#, r#""material": "rock", "b"#), "spheres[0].material = \"rock\""),
        (
            with(r#""blocked": "xyzXYZ""#, r#""blocked": "xq""#),
            "at field `spheres[0].blocked`: \"xq\": 'q' is not one of",
        ),
        (
            with(r#""blocked": "xyzXYZ""#, r#""blocked": "xxyz""#),
            "at field `spheres[0].blocked`: \"xxyz\": the letter 'x' is given twice",
        ),
        (with(r#""p_wave_factor": 0.5"#, r#""p_wave_factor": -0.5"#), "time_step.p_wave_factor = -0.5"),
        (with(r#""steps": 10"#, r#""steps": 0"#), "steps = 0"),
        (with(r#""steps": 10"#, r#""steps": 10, "damping": 1.5"#), "damping = 1.5"),
        (
            with(r#""steps": 10"#, r#""steps": 10, "bonds": {"method": "explicit", "pairs": [[0, 5]]}"#),
            "bonds.pairs[0] = [0, 5]",
        ),
        (
            with(r#""steps": 10"#, r#""steps": 10, "bonds": {"method": "detection_factor", "factor": 0.5}"#),
            "bonds.factor = 0.5",
        ),
        (
            with(r#""steps": 10"#, r#""steps": 10, "density_scaling": {"target_dt": {"absolute": 0}}"#),
            "density_scaling.target_dt.absolute = 0",
        ),
        (
            with(
                r#""steps": 10"#,
                r#""steps": 10, "density_scaling": {"target_dt": {"p_wave_factor": 2}, "update_interval": 0}"#,
            ),
            "density_scaling.update_interval = 0",
        ),
        (
            with(
                r#""steps": 10"#,
                r#""steps": 10, "density_scaling": {"target_dt": {"p_wave_factor": 2}, "safety_coefficient": -1}"#,
            ),
            "density_scaling.safety_coefficient = -1",
        ),
    ];
    for (text, expected) in cases {
        let e = load_str(&text).unwrap_err();
        assert!(e.contains("c.json: ") && e.contains(expected), "expected {expected:?} in {e:?}");
    }
}

#[test]
fn syntax_errors_give_field_line_and_column() {
    let e =
        load_str(&with(r#""radius": 0.01, "material": "m", "b"#, r#""radius": NaN, "material": "m", "b"#)).unwrap_err();
    assert!(e.contains("spheres[0].radius") && e.contains("line 3 column"), "{e}");
    let e = load_str(&with(r#""steps": 10"#, r#""steps": 10, "stpes": 3"#)).unwrap_err();
    assert!(e.contains("unknown field `stpes`"), "{e}");
    let e = load_str("{\"materials\": [").unwrap_err();
    assert!(e.contains("line 1 column"), "{e}");
}

#[test]
fn explicit_stress_free_bonds_start_unloaded() {
    let text = with(
        r#""steps": 10"#,
        r#""steps": 10, "bonds": {"method": "explicit", "pairs": [[0, 1]], "stress_free": true}"#,
    )
    .replace("[0.02, 0, 0]", "[0.021, 0, 0]");
    // YADE's default cohesion of -1 gives a negative adhesion (docs/model.md, trap 2): even an unloaded
    // bond fails at once.
    let mut sim = build(&load_str(&text).unwrap());
    assert_eq!(sim.interactions().un[0], -0.0010000000000000009);
    sim.step();
    assert!(!sim.interactions().real[0]);

    let text = text.replace(r#""density": 2600"#, r#""density": 2600, "normal_cohesion": 1e6"#);
    let mut sim = build(&load_str(&text).unwrap());
    sim.step();
    assert!(sim.interactions().is_bond(0), "a stress-free bond across a gap holds");
    assert_eq!(sim.interactions().normal_force[0], dempar_engine::Vec3::ZERO);
}

#[test]
fn a_bond_list_starts_unloaded_by_either_rule_or_by_given_unp() {
    let bonds = |b: &str| {
        with(r#""steps": 10"#, &format!(r#""steps": 10, "bonds": {{"method": "explicit", "pairs": [[0, 1]]{b}}}"#))
    };
    let c = load_str(&bonds(r#", "stress_free": "radii_minus_distance""#)).unwrap();
    assert_eq!(c.bonds.start, super::BondStart::RadiiMinusDistance);
    let c = load_str(&bonds(r#", "stress_free": "penetration_depth""#)).unwrap();
    assert_eq!(c.bonds.start, super::BondStart::StressFree);
    let c = load_str(&bonds(r#", "unp": [-1e-4]"#)).unwrap();
    let sim = build(&c);
    assert_eq!(sim.interactions().unp[0], -1e-4);
    // The radii rule: -(x2 - x1).norm() + r1 + r2, here -0.02 + 0.01 + 0.01.
    let sim = build(&load_str(&bonds(r#", "stress_free": "radii_minus_distance""#)).unwrap());
    assert_eq!(sim.interactions().unp[0], -0.02 + 0.01 + 0.01);
    let e = load_str(&bonds(r#", "stress_free": true, "unp": [0.0]"#)).unwrap_err();
    assert!(e.contains("bonds.unp") && e.contains("one or the other"), "{e}");
    let e = load_str(&bonds(r#", "unp": [0.0, 1.0]"#)).unwrap_err();
    assert!(e.contains("bonds.unp = 2 values: expected one per pair (1)"), "{e}");
    // Per-bond physics, set as a script sets i.phys: cohesive at once.
    let phys = r#"{"kn": 1e6, "ks": 2e5, "tan_friction": 0.5, "normal_adhesion": 10.0, "shear_adhesion": 20.0, "fragile": true}"#;
    let sim = build(&load_str(&bonds(&format!(r#", "physics": [{phys}]"#))).unwrap());
    assert!(
        sim.interactions().is_bond(0)
            && sim.interactions().kn[0] == 1e6
            && sim.interactions().shear_adhesion[0] == 20.0
    );
    let e = load_str(&bonds(&format!(r#", "physics": [{phys}, {phys}]"#))).unwrap_err();
    assert!(e.contains("bonds.physics = 2 entries: expected one per pair (1)"), "{e}");
    let e = load_str(&bonds(r#", "stress_free": "halfway""#)).unwrap_err();
    assert!(e.contains("stress_free = \"halfway\": expected true, false, \"penetration_depth\""), "{e}");
}

#[test]
fn listed_output_steps_are_checked_and_sorted() {
    let c = load_str(&with(r#""steps": 10"#, r#""steps": 10, "output_steps": [7, 2, 7]"#)).unwrap();
    assert_eq!(c.output_steps, vec![2, 7]);
    let e = load_str(&with(r#""steps": 10"#, r#""steps": 10, "output_steps": [3, 11]"#)).unwrap_err();
    assert!(e.contains("output_steps[1] = 11: expected a step in 1..=10"), "{e}");
}

#[test]
fn with_walls_each_layer_only_field_is_named_by_itself() {
    let walls = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/cases/small/compression-2d-walls.json"
    ))
    .unwrap();
    assert!(load_str(&walls).is_ok());
    for (field, text) in [
        ("loading.layer", r#""layer": 0.004"#),
        ("loading.clamp_rotation", r#""clamp_rotation": true"#),
        ("loading.bonds_within_layers", r#""bonds_within_layers": false"#),
    ] {
        let e = load_str(&walls.replacen(r#""platens": "walls","#, &format!(r#""platens": "walls", {text},"#), 1))
            .unwrap_err();
        assert!(
            e.contains(&format!("{field} = (given): expected nothing: it is for `platens: layers`, not `walls`")),
            "{e}"
        );
        // Only that field: the others were not given.
        for other in ["loading.layer", "loading.clamp_rotation", "loading.bonds_within_layers"] {
            assert!(other == field || !e.contains(&format!("{other} = ")), "{field}: {e}");
        }
    }
}

/// The boundary layers picked by surface (the default), by centre, or listed: each against the
/// specimen's own spheres; and the three ways refused together with what they mean.
#[test]
fn layers_by_surface_by_centre_or_listed() {
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/cases/small/compression-2d.json"))
            .unwrap();
    let layer_field =
        base.find(r#""layer":"#).map(|i| &base[i..]).and_then(|t| t.split_once(',')).unwrap().0.to_string();
    let layer: f64 = layer_field.split(':').nth(1).unwrap().trim().parse().unwrap();
    let surface = load_str(&base).unwrap();
    let centre = load_str(&base.replacen(&layer_field, &format!(r#"{layer_field}, "layer_by": "centre""#), 1)).unwrap();
    let b = surface.specimen.as_ref().unwrap();
    let (lo, hi) = b.extent();
    let s = &b.specimen;
    let want_top: Vec<usize> = (0..s.len()).filter(|&i| s.pos[i].y >= hi.y - layer).collect();
    let want_bottom: Vec<usize> = (0..s.len()).filter(|&i| s.pos[i].y <= lo.y + layer).collect();
    let (lt_s, lt_c) = (surface.loading.as_ref().unwrap(), centre.loading.as_ref().unwrap());
    assert_eq!((&lt_c.top, &lt_c.bottom), (&want_top, &want_bottom));
    // By surface takes more: every sphere by centre, and the ones reaching into the band.
    assert!(lt_c.top.iter().all(|i| lt_s.top.contains(i)) && lt_s.top.len() > lt_c.top.len(), "{lt_s:?}");
    // Listed: exactly those, held in y and moved like any layer.
    let listed = base.replacen(&layer_field, r#""layer_ids": {"top": [3, 1], "bottom": [0]}"#, 1);
    let c = load_str(&listed).unwrap();
    let lt = c.loading.as_ref().unwrap();
    assert_eq!((lt.top.clone(), lt.bottom.clone()), (vec![3, 1], vec![0]));
    let sim = build(&c);
    assert_eq!(sim.bodies().vel[3].y, lt.top_velocity);
    assert_eq!(sim.bodies().vel[0].y, -lt.top_velocity);
    for (text, want) in [
        (
            format!(r#"{layer_field}, "layer_ids": {{"top": [1], "bottom": [0]}}"#),
            "loading.layer_ids = (given): expected either `layer` or `layer_ids`, not both",
        ),
        (
            r#""layer_ids": {"top": [1], "bottom": [100000]}"#.to_string(),
            "loading.layer_ids.bottom = 100000: expected sphere ids below",
        ),
        (
            r#""layer_ids": {"top": [1, 2, 1], "bottom": [0]}"#.to_string(),
            "loading.layer_ids.top = 1: expected each sphere once",
        ),
        (
            r#""layer_ids": {"top": [1], "bottom": [1]}"#.to_string(),
            "loading.layer_ids = (given): expected separate, non-empty top and bottom lists",
        ),
        (
            r#""layer_ids": {"top": [1], "bottom": [0]}, "layer_by": "centre""#.to_string(),
            "loading.layer_by = (given): expected nothing",
        ),
    ] {
        let e = load_str(&base.replacen(&layer_field, &text, 1)).unwrap_err();
        assert!(e.contains(want), "{text}: {e}");
    }
}

/// A tolerance the metric can never meet is the user's mistake, named (exit 2), not a failed
/// comparison later: a negative error or distance, a correlation outside [-1, 1].
#[test]
fn an_impossible_tolerance_is_refused_naming_it() {
    let case = |tol: &str| {
        GOOD.replacen("\"steps\": 10", &format!("\"steps\": 10, \"compare\": {{\"tolerances\": {{{tol}}}}}"), 1)
    };
    for (tol, what) in [
        ("\"peak_stress_rel_err\": -1", "compare.tolerances.peak_stress_rel_err"),
        ("\"crack_map_correlation\": 1.5", "a correlation from -1 to 1"),
    ] {
        let e = load_str(&case(tol)).unwrap_err();
        assert!(e.contains(what), "{tol}: {e}");
    }
    for tol in ["\"peak_stress_rel_err\": 0", "\"crack_map_correlation\": -0.2"] {
        load_str(&case(tol)).unwrap_or_else(|e| panic!("{tol}: {e}"));
    }
}

/// A radius or density that makes no usable mass is named at input (exit 2), not found later
/// as "our engine went unstable": r = 1e300 gives an infinite mass, density 5e-324 a zero one.
#[test]
fn a_radius_or_density_without_a_usable_mass_is_named() {
    let e = load_str(&GOOD.replacen(
        "\"radius\": 0.01, \"material\": \"m\"}]",
        "\"radius\": 1e300, \"material\": \"m\"}]",
        1,
    ))
    .unwrap_err();
    assert!(e.contains("spheres[1].radius") && e.contains("inf kg"), "{e}");
    let e = load_str(&GOOD.replacen("\"density\": 2600", "\"density\": 5e-324", 1)).unwrap_err();
    assert!(e.contains("spheres[0].radius") && e.contains("density 5e-324 of material"), "{e}");
}
