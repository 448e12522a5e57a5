//! The case file: JSON, unknown fields rejected, every value checked with an error that names the
//! file, the field and the value. A validated case is resolved once into [`ResolvedCase`], which
//! both engines read: ours through [`build_simulation`], YADE's as the JSON its script loads.

use crate::error::DemparError;
use dempar_engine::material::{BondPhysics, PairParameters};
use dempar_engine::{
    BlockedDofs, BondSettings, BondStart, CohFrictMaterial, ExternalLoad, LawSettings, Settings, Simulation,
    SphereSpec, Vec3,
};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn default_true() -> bool {
    true
}
fn default_damping() -> f64 {
    0.2
}
fn default_interval() -> u64 {
    1
}
fn default_minus_one() -> f64 {
    -1.0
}
fn default_two() -> f64 {
    2.0
}
fn default_verlet() -> f64 {
    -0.5
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Defaults to the file name without `.json`.
    pub name: Option<String>,
    #[serde(default)]
    pub description: String,
    pub materials: Vec<MaterialEntry>,
    /// An explicit sphere list, or else `specimen`.
    #[serde(default)]
    pub spheres: Vec<SphereEntry>,
    /// A generated or imported specimen, bonded by its own bond list (stress-free).
    pub specimen: Option<crate::specimen::SpecimenEntry>,
    /// Per-phase-pair bond parameters, set on each initial bond (YADE's averaging of two
    /// materials cannot express them).
    pub pair_table: Option<Vec<PairEntry>>,
    #[serde(default)]
    pub gravity: [f64; 3],
    pub time_step: TimeStep,
    #[serde(default = "default_damping")]
    pub damping: f64,
    pub steps: u64,
    #[serde(default = "default_interval")]
    pub output_interval: u64,
    #[serde(default)]
    pub bonds: Bonds,
    #[serde(default)]
    pub bond_settings: BondSettingsEntry,
    #[serde(default)]
    pub law: LawEntry,
    /// InsertionSortCollider.verletDist (negative: that factor of the smallest radius).
    #[serde(default = "default_verlet")]
    pub verlet_dist: f64,
    #[serde(default)]
    pub compare: CompareEntry,
    /// What the paper reports for this specimen, for the specimen table.
    pub reference: Option<Reference>,
    /// A uniaxial compression or tension test of the specimen.
    pub loading: Option<LoadingEntry>,
}

fn default_post_peak() -> f64 {
    0.5
}
fn default_record_interval() -> u64 {
    10
}

/// Displacement control by boundary layers: the spheres within `layer` of the top and of the
/// bottom are held in y and moved apart (tension) or together (compression) at equal and
/// opposite speeds, free in x: smooth boundaries, no friction between them and the specimen.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadingEntry {
    /// "compression" or "tension".
    pub test: String,
    /// Nominal strain rate (1/s): the two layers approach or separate at rate * height.
    pub strain_rate: f64,
    /// Thickness (m) of each boundary layer, measured from the specimen's top and bottom.
    pub layer: f64,
    /// For a one-layer specimen, the layer depth (m) in the loaded cross-section.
    pub depth: Option<f64>,
    #[serde(default = "default_post_peak")]
    pub post_peak_fraction: f64,
    pub max_strain: f64,
    #[serde(default = "default_record_interval")]
    pub record_interval: u64,
}

/// The loading test as both engines run it.
#[derive(Debug, Clone, Serialize)]
pub struct ResolvedLoading {
    pub test: &'static str,
    pub top: Vec<usize>,
    pub bottom: Vec<usize>,
    /// Velocity (m/s, along y) of the top layer; the bottom one moves at minus this.
    pub top_velocity: f64,
    pub height: f64,
    /// Loaded cross-section (m^2): the narrowest section width times the depth.
    pub area: f64,
    pub post_peak_fraction: f64,
    pub max_strain: f64,
    pub record_interval: u64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    pub source: String,
    pub spheres: Option<u64>,
    pub coordination: Option<f64>,
}

/// CohFrictMat; defaults are YADE's, including cohesions of -1 (spec trap 2).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialEntry {
    pub name: String,
    pub young: f64,
    /// The ratio ks/kn, as YADE uses it.
    pub poisson: f64,
    pub friction_angle_deg: f64,
    pub density: f64,
    #[serde(default = "default_minus_one")]
    pub normal_cohesion: f64,
    #[serde(default = "default_minus_one")]
    pub shear_cohesion: f64,
    #[serde(default = "default_true")]
    pub is_cohesive: bool,
    #[serde(default = "default_true")]
    pub fragile: bool,
    #[serde(default)]
    pub moment_rotation_law: bool,
    #[serde(default = "default_two")]
    pub alpha_kr: f64,
    #[serde(default = "default_two")]
    pub alpha_ktw: f64,
    #[serde(default = "default_minus_one")]
    pub eta_roll: f64,
    #[serde(default = "default_minus_one")]
    pub eta_twist: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereEntry {
    pub pos: [f64; 3],
    pub radius: f64,
    pub material: String,
    /// YADE's blockedDOFs letters, e.g. "xyzXYZ" (moved only by its prescribed velocity) or "zXY".
    #[serde(default)]
    pub blocked: String,
    #[serde(default)]
    pub velocity: [f64; 3],
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// Constant external force and torque (ForceEngine / TorqueEngine).
    #[serde(default)]
    pub force: [f64; 3],
    #[serde(default)]
    pub torque: [f64; 3],
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum TimeStep {
    /// Seconds.
    Absolute(f64),
    /// A factor of PWaveTimeStep().
    PWaveFactor(f64),
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, tag = "method", rename_all = "snake_case")]
pub enum Bonds {
    /// No bonding step; contacts are frictional unless `law.cohesion_on_new_contacts`.
    #[default]
    None,
    /// Ig2.interactionDetectionFactor = Bo1.aabbEnlargeFactor = factor and setCohesionNow for
    /// step 0; both factors back to 1 afterwards (spec 1.6).
    DetectionFactor { factor: f64 },
    /// `createInteraction(a, b)` before step 0, at any distance, each made cohesive.
    /// `stress_free`: the bond's `unp` set to its initial overlap, so it starts unloaded.
    Explicit {
        pairs: Vec<[usize; 2]>,
        #[serde(default)]
        stress_free: bool,
        /// After the bonding step, the real interactions must be exactly these pairs.
        #[serde(default)]
        check_set: bool,
    },
}

/// Bond parameters of one pair of phases (the paper's E_c, nu_c, friction angle, C and T).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairEntry {
    /// Two phase names ("aggregate", "matrix", "itz") or "*" for any.
    pub phases: [String; 2],
    pub young: f64,
    pub poisson: f64,
    pub friction_angle_deg: f64,
    /// C: shear adhesion = C * min(r)^2.
    pub cohesion: f64,
    /// T: normal adhesion = T * min(r)^2.
    pub tension: f64,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BondSettingsEntry {
    /// unpMax: 0 (YADE's default) erases at the first tensile yield; negative means no limit.
    #[serde(default)]
    pub unp_max: f64,
    #[serde(default)]
    pub cohesion_disables_friction: bool,
}

impl Default for BondSettingsEntry {
    fn default() -> Self {
        BondSettingsEntry { unp_max: 0.0, cohesion_disables_friction: false }
    }
}

#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LawEntry {
    #[serde(default)]
    pub always_use_moment_law: bool,
    #[serde(default)]
    pub use_incremental_form: bool,
    #[serde(default)]
    pub cohesion_on_new_contacts: bool,
}

/// How the two engines' traces are judged.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareEntry {
    /// Largest relative difference allowed in any traced quantity (0: bit for bit).
    #[serde(default)]
    pub trajectory_rel_tol: f64,
    /// Whether the trajectory comparison decides the verdict (otherwise it is reported only).
    #[serde(default = "default_true")]
    pub require_trajectory: bool,
    /// A boundary stress `-sum(f[axis] over bodies)/area` compared step by step.
    pub boundary_stress: Option<BoundaryStressEntry>,
    /// Loading tests: tolerances that replace the defaults of `compare::default_tolerances`.
    #[serde(default)]
    pub tolerances: std::collections::BTreeMap<String, f64>,
}

impl Default for CompareEntry {
    fn default() -> Self {
        CompareEntry {
            trajectory_rel_tol: 0.0,
            require_trajectory: true,
            boundary_stress: None,
            tolerances: Default::default(),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundaryStressEntry {
    pub bodies: Vec<usize>,
    /// "x", "y" or "z".
    pub axis: String,
    pub area: f64,
    pub rel_tol: f64,
    /// Compare only up to (excluding) the first bond failure.
    #[serde(default)]
    pub until_first_break: bool,
}

/// A validated case with every reference resolved, as both engines read it.
#[derive(Debug, Clone, Serialize)]
pub struct ResolvedCase {
    pub name: String,
    #[serde(skip)]
    pub source: PathBuf,
    #[serde(skip)]
    pub compare: ResolvedCompare,
    /// The specimen, when the case has one (for `dempar specimen`).
    #[serde(skip)]
    pub specimen: Option<crate::specimen::BuiltSpecimen>,
    #[serde(skip)]
    pub specimen_entry: Option<crate::specimen::SpecimenEntry>,
    #[serde(skip)]
    pub reference: Option<Reference>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loading: Option<ResolvedLoading>,
    /// Steps to time, for `dempar bench` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bench_steps: Option<u64>,
    pub materials: Vec<ResolvedMaterial>,
    pub spheres: Vec<ResolvedSphere>,
    pub loads: Vec<ResolvedLoad>,
    pub gravity: [f64; 3],
    pub time_step: ResolvedTimeStep,
    pub damping: f64,
    pub steps: u64,
    pub output_interval: u64,
    pub bonds: ResolvedBonds,
    pub bond_settings: BondSettingsEntry,
    pub law: LawEntry,
    pub verlet_dist: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ResolvedMaterial {
    pub name: String,
    /// The friction angle in radians, converted once here so that both engines get the same
    /// double.
    #[serde(flatten)]
    pub material: CohFrictMaterial,
}

#[derive(Debug, Clone, Serialize)]
pub struct ResolvedSphere {
    pub pos: [f64; 3],
    pub radius: f64,
    pub material: usize,
    pub blocked: String,
    pub velocity: [f64; 3],
    pub angular_velocity: [f64; 3],
}

#[derive(Debug, Clone, Serialize)]
pub struct ResolvedLoad {
    pub body: usize,
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct ResolvedTimeStep {
    /// "absolute" or "p_wave_factor".
    pub kind: &'static str,
    pub value: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ResolvedBonds {
    /// "none", "detection_factor" or "explicit".
    pub method: &'static str,
    pub factor: f64,
    pub pairs: Vec<[usize; 2]>,
    pub stress_free: bool,
    pub check_set: bool,
    /// Per-bond physics from the pair table, one per pair (empty: from the materials).
    pub overrides: Vec<BondPhysics>,
}

#[derive(Debug, Clone, Default)]
pub struct ResolvedCompare {
    pub trajectory_rel_tol: f64,
    pub require_trajectory: bool,
    pub boundary_stress: Option<BoundaryStress>,
    pub tolerances: std::collections::BTreeMap<String, f64>,
}

#[derive(Debug, Clone)]
pub struct BoundaryStress {
    pub bodies: Vec<usize>,
    pub axis: usize,
    pub area: f64,
    pub rel_tol: f64,
    pub until_first_break: bool,
}

/// Collects validation errors as `file: field = value: expected ...`.
struct Checker<'a> {
    file: &'a Path,
    errors: Vec<String>,
}

impl Checker<'_> {
    fn fail(&mut self, field: &str, value: impl std::fmt::Display, expected: &str) {
        self.errors.push(format!("{}: {} = {}: expected {}", self.file.display(), field, value, expected));
    }
    fn positive(&mut self, field: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.fail(field, v, "a positive finite number");
        }
    }
    fn finite(&mut self, field: &str, v: f64) {
        if !v.is_finite() {
            self.fail(field, v, "a finite number");
        }
    }
    fn finite3(&mut self, field: &str, v: [f64; 3]) {
        if !v.iter().all(|x| x.is_finite()) {
            self.fail(field, format!("{v:?}"), "three finite numbers");
        }
    }
}

/// Reads and validates a case file.
pub fn load(path: &Path) -> Result<ResolvedCase, DemparError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| DemparError::Input(format!("{}: cannot read case file: {e}", path.display())))?;
    let mut de = serde_json::Deserializer::from_str(&text);
    let file: CaseFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // serde_json's message already ends with "at line L column C".
        let field = e.path().to_string();
        let at = if field == "." || field.contains('?') { String::new() } else { format!(" at field `{field}`") };
        DemparError::Input(format!("{}: invalid case file{at}: {}", path.display(), e.into_inner()))
    })?;
    resolve(file, path)
}

/// Validates a case given as JSON (e.g. a case file with some fields changed); `path` names it
/// in messages and locates the files it refers to.
pub fn load_value(value: serde_json::Value, path: &Path) -> Result<ResolvedCase, DemparError> {
    let file: CaseFile = serde_path_to_error::deserialize(value).map_err(|e| {
        let field = e.path().to_string();
        DemparError::Input(format!("{}: invalid case at field `{field}`: {}", path.display(), e.into_inner()))
    })?;
    resolve(file, path)
}

fn resolve(f: CaseFile, path: &Path) -> Result<ResolvedCase, DemparError> {
    let mut c = Checker { file: path, errors: Vec::new() };
    let name = f
        .name
        .clone()
        .unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "case".into()));
    if name.is_empty() || !name.chars().all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch)) {
        c.fail("name", format!("{name:?}"), "a non-empty name of letters, digits, '-', '_' or '.'");
    }
    if f.materials.is_empty() {
        c.fail("materials", "[]", "at least one material");
    }
    let mut mat_index = HashMap::new();
    let mut materials = Vec::new();
    for (i, m) in f.materials.iter().enumerate() {
        let at = |field: &str| format!("materials[{i}].{field}");
        if mat_index.insert(m.name.clone(), i).is_some() {
            c.fail(&at("name"), format!("{:?}", m.name), "a name not used by another material");
        }
        c.positive(&at("young"), m.young);
        if !(m.poisson.is_finite() && m.poisson >= 0.0) {
            c.fail(&at("poisson"), m.poisson, "a finite number >= 0 (the ratio ks/kn)");
        }
        if !(m.friction_angle_deg.is_finite() && (0.0..90.0).contains(&m.friction_angle_deg)) {
            c.fail(&at("friction_angle_deg"), m.friction_angle_deg, "an angle in degrees in [0, 90)");
        }
        c.positive(&at("density"), m.density);
        for (field, v) in [
            ("normal_cohesion", m.normal_cohesion),
            ("shear_cohesion", m.shear_cohesion),
            ("alpha_kr", m.alpha_kr),
            ("alpha_ktw", m.alpha_ktw),
            ("eta_roll", m.eta_roll),
            ("eta_twist", m.eta_twist),
        ] {
            c.finite(&at(field), v);
        }
        materials.push(ResolvedMaterial {
            name: m.name.clone(),
            material: CohFrictMaterial {
                young: m.young,
                poisson: m.poisson,
                friction_angle: m.friction_angle_deg.to_radians(),
                density: m.density,
                normal_cohesion: m.normal_cohesion,
                shear_cohesion: m.shear_cohesion,
                is_cohesive: m.is_cohesive,
                fragile: m.fragile,
                moment_rotation_law: m.moment_rotation_law,
                alpha_kr: m.alpha_kr,
                alpha_ktw: m.alpha_ktw,
                eta_roll: m.eta_roll,
                eta_twist: m.eta_twist,
            },
        });
    }
    let built = match &f.specimen {
        Some(sp) => {
            if !f.spheres.is_empty() {
                c.fail("spheres", "[...]", "no explicit spheres when `specimen` is given");
            }
            Some(crate::specimen::build(sp, path)?)
        }
        None => {
            if f.spheres.is_empty() {
                c.fail("spheres", "[]", "at least one sphere (or a `specimen`)");
            }
            None
        }
    };
    let mut spheres = Vec::new();
    let mut loads = Vec::new();
    if let (Some(b), Some(sp)) = (&built, &f.specimen) {
        let blocked = sp.blocked.clone().unwrap_or_else(|| if b.is_2d { "zXY".into() } else { String::new() });
        if let Err(ch) = BlockedDofs::parse(&blocked) {
            c.fail("specimen.blocked", format!("{blocked:?}"), &format!("letters of \"xyzXYZ\" (found {ch:?})"));
        }
        for (name, m) in &sp.phase_materials {
            if dempar_engine::specimen::Phase::parse(name).is_none() {
                c.fail(
                    &format!("specimen.phase_materials.{name}"),
                    format!("{m:?}"),
                    "a phase: aggregate, matrix or itz",
                );
            } else if !mat_index.contains_key(m) {
                c.fail(
                    &format!("specimen.phase_materials.{name}"),
                    format!("{m:?}"),
                    "the name of a material in `materials`",
                );
            }
        }
        let s = &b.specimen;
        for i in 0..s.len() {
            let phase = s.phase[i].name();
            let material = match sp.phase_materials.get(phase).and_then(|m| mat_index.get(m)) {
                Some(&m) => m,
                None => {
                    c.fail(
                        "specimen.phase_materials",
                        format!("(no {phase:?})"),
                        &format!("a material for phase {phase:?}, which sphere {i} has"),
                    );
                    break;
                }
            };
            spheres.push(ResolvedSphere {
                pos: s.pos[i].to_array(),
                radius: s.radius[i],
                material,
                blocked: blocked.clone(),
                velocity: [0.0; 3],
                angular_velocity: [0.0; 3],
            });
        }
    }
    for (i, s) in f.spheres.iter().enumerate() {
        let at = |field: &str| format!("spheres[{i}].{field}");
        c.finite3(&at("pos"), s.pos);
        c.positive(&at("radius"), s.radius);
        c.finite3(&at("velocity"), s.velocity);
        c.finite3(&at("angular_velocity"), s.angular_velocity);
        c.finite3(&at("force"), s.force);
        c.finite3(&at("torque"), s.torque);
        let material = match mat_index.get(&s.material) {
            Some(&m) => m,
            None => {
                c.fail(&at("material"), format!("{:?}", s.material), "the name of a material in `materials`");
                0
            }
        };
        if let Err(ch) = BlockedDofs::parse(&s.blocked) {
            c.fail(&at("blocked"), format!("{:?}", s.blocked), &format!("letters of \"xyzXYZ\" (found {ch:?})"));
        }
        if s.force != [0.0; 3] || s.torque != [0.0; 3] {
            loads.push(ResolvedLoad { body: i, force: s.force, torque: s.torque });
        }
        spheres.push(ResolvedSphere {
            pos: s.pos,
            radius: s.radius,
            material,
            blocked: s.blocked.clone(),
            velocity: s.velocity,
            angular_velocity: s.angular_velocity,
        });
    }
    c.finite3("gravity", f.gravity);
    let time_step = match f.time_step {
        TimeStep::Absolute(v) => {
            c.positive("time_step.absolute", v);
            ResolvedTimeStep { kind: "absolute", value: v }
        }
        TimeStep::PWaveFactor(v) => {
            c.positive("time_step.p_wave_factor", v);
            ResolvedTimeStep { kind: "p_wave_factor", value: v }
        }
    };
    if !(f.damping.is_finite() && (0.0..1.0).contains(&f.damping)) {
        c.fail("damping", f.damping, "a number in [0, 1)");
    }
    if f.steps == 0 {
        c.fail("steps", 0, "at least 1");
    }
    if f.output_interval == 0 {
        c.fail("output_interval", 0, "at least 1");
    }
    let n = spheres.len();
    let none = |method, factor| ResolvedBonds {
        method,
        factor,
        pairs: vec![],
        stress_free: false,
        check_set: false,
        overrides: vec![],
    };
    let mut bonds = match f.bonds.clone() {
        Bonds::None => none("none", 1.0),
        Bonds::DetectionFactor { factor } => {
            if !(factor.is_finite() && factor >= 1.0) {
                c.fail("bonds.factor", factor, "a finite interaction detection factor >= 1");
            }
            none("detection_factor", factor)
        }
        Bonds::Explicit { pairs, stress_free, check_set } => {
            for (k, [a, b]) in pairs.iter().copied().enumerate() {
                if a >= n || b >= n || a == b {
                    c.fail(
                        &format!("bonds.pairs[{k}]"),
                        format!("[{a}, {b}]"),
                        &format!("two different sphere indices below {n}"),
                    );
                }
            }
            ResolvedBonds { method: "explicit", factor: 1.0, pairs, stress_free, check_set, overrides: vec![] }
        }
    };
    if let Some(b) = &built {
        if f.bonds.is_some_specified() {
            c.fail("bonds", "{...}", "no `bonds` when `specimen` is given: a specimen is bonded by its own list");
        }
        // A specimen is bonded by its list, stress-free, and the list must be the whole set.
        bonds = ResolvedBonds {
            method: "explicit",
            factor: 1.0,
            pairs: b.bonds.iter().map(|&(i, j)| [i as usize, j as usize]).collect(),
            stress_free: true,
            check_set: true,
            overrides: vec![],
        };
        if let Some(table) = &f.pair_table {
            if let Some(o) = pair_overrides(table, b, &materials, &spheres, &mut c) {
                bonds.overrides = o;
            }
        }
    } else if f.pair_table.is_some() {
        c.fail("pair_table", "[...]", "a `specimen` (the table is looked up by phase)");
    }
    c.finite("bond_settings.unp_max", f.bond_settings.unp_max);
    c.finite("verlet_dist", f.verlet_dist);
    if !(f.compare.trajectory_rel_tol.is_finite() && f.compare.trajectory_rel_tol >= 0.0) {
        c.fail("compare.trajectory_rel_tol", f.compare.trajectory_rel_tol, "a finite number >= 0");
    }
    let boundary_stress = f.compare.boundary_stress.as_ref().map(|b| {
        let axis = match b.axis.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            other => {
                c.fail("compare.boundary_stress.axis", format!("{other:?}"), "\"x\", \"y\" or \"z\"");
                0
            }
        };
        c.positive("compare.boundary_stress.area", b.area);
        if !(b.rel_tol.is_finite() && b.rel_tol >= 0.0) {
            c.fail("compare.boundary_stress.rel_tol", b.rel_tol, "a finite number >= 0");
        }
        for (k, &id) in b.bodies.iter().enumerate() {
            if id >= n {
                c.fail(&format!("compare.boundary_stress.bodies[{k}]"), id, &format!("a sphere index below {n}"));
            }
        }
        BoundaryStress {
            bodies: b.bodies.clone(),
            axis,
            area: b.area,
            rel_tol: b.rel_tol,
            until_first_break: b.until_first_break,
        }
    });
    let known = crate::compare::default_tolerances();
    for (k, v) in &f.compare.tolerances {
        if !known.contains_key(k) {
            let names: Vec<&str> = known.keys().map(String::as_str).collect();
            c.fail(&format!("compare.tolerances.{k}"), v, &format!("one of the metrics: {}", names.join(", ")));
        } else if !v.is_finite() {
            c.fail(&format!("compare.tolerances.{k}"), v, "a finite number");
        }
    }
    let loading = match (&f.loading, &built) {
        (None, _) => None,
        (Some(_), None) => {
            c.fail("loading", "{...}", "a `specimen` to load");
            None
        }
        (Some(l), Some(b)) => resolve_loading(l, b, &mut spheres, &mut c),
    };
    if !c.errors.is_empty() {
        return Err(DemparError::Input(c.errors.join("\n")));
    }
    Ok(ResolvedCase {
        name,
        source: path.to_path_buf(),
        compare: ResolvedCompare {
            trajectory_rel_tol: f.compare.trajectory_rel_tol,
            require_trajectory: f.compare.require_trajectory,
            boundary_stress,
            tolerances: f.compare.tolerances.clone(),
        },
        materials,
        spheres,
        loads,
        gravity: f.gravity,
        time_step,
        damping: f.damping,
        steps: f.steps,
        output_interval: f.output_interval,
        bonds,
        bond_settings: f.bond_settings,
        law: f.law,
        verlet_dist: f.verlet_dist,
        specimen: built,
        specimen_entry: f.specimen.clone(),
        reference: f.reference.clone(),
        loading,
        bench_steps: None,
    })
}

/// Picks the boundary layers, blocks them in y and gives them their speeds.
fn resolve_loading(
    l: &LoadingEntry,
    b: &crate::specimen::BuiltSpecimen,
    spheres: &mut [ResolvedSphere],
    c: &mut Checker,
) -> Option<ResolvedLoading> {
    let test = match l.test.as_str() {
        "compression" => "compression",
        "tension" => "tension",
        other => {
            c.fail("loading.test", format!("{other:?}"), "\"compression\" or \"tension\"");
            return None;
        }
    };
    c.positive("loading.strain_rate", l.strain_rate);
    c.positive("loading.layer", l.layer);
    c.positive("loading.max_strain", l.max_strain);
    if !(l.post_peak_fraction.is_finite() && l.post_peak_fraction > 0.0 && l.post_peak_fraction < 1.0) {
        c.fail("loading.post_peak_fraction", l.post_peak_fraction, "a fraction of the peak in (0, 1)");
    }
    if l.record_interval == 0 {
        c.fail("loading.record_interval", 0, "at least 1");
    }
    let s = &b.specimen;
    let (height, section, depth) = match &b.shape {
        Some(shape) => {
            let neck = match shape {
                dempar_engine::specimen::Shape::DogBone { neck, .. } => *neck,
                _ => shape.width(),
            };
            (shape.height(), neck, shape.depth())
        }
        None => {
            let hi = (0..s.len()).map(|i| s.pos[i].y + s.radius[i]).fold(0.0, f64::max);
            let wide = (0..s.len()).map(|i| s.pos[i].x + s.radius[i]).fold(0.0, f64::max);
            let deep = if b.is_2d { 0.0 } else { (0..s.len()).map(|i| s.pos[i].z + s.radius[i]).fold(0.0, f64::max) };
            (hi, wide, deep)
        }
    };
    let depth = if b.is_2d {
        match l.depth {
            Some(d) => {
                c.positive("loading.depth", d);
                d
            }
            None => {
                c.fail("loading.depth", "(missing)", "the layer depth (m) of a one-layer specimen, for the stress");
                return None;
            }
        }
    } else {
        depth
    };
    let top: Vec<usize> = (0..s.len()).filter(|&i| s.pos[i].y + s.radius[i] >= height - l.layer).collect();
    let bottom: Vec<usize> = (0..s.len()).filter(|&i| s.pos[i].y - s.radius[i] <= l.layer).collect();
    if top.is_empty() || bottom.is_empty() || top.iter().any(|i| bottom.contains(i)) {
        c.fail("loading.layer", l.layer, "a thickness that gives separate, non-empty top and bottom layers");
        return None;
    }
    let speed = 0.5 * l.strain_rate * height;
    let top_velocity = if test == "compression" { -speed } else { speed };
    for (ids, v) in [(&top, top_velocity), (&bottom, -top_velocity)] {
        for &i in ids {
            if !spheres[i].blocked.contains('y') {
                spheres[i].blocked.push('y');
            }
            spheres[i].velocity = [0.0, v, 0.0];
        }
    }
    Some(ResolvedLoading {
        test,
        top,
        bottom,
        top_velocity,
        height,
        area: section * depth,
        post_peak_fraction: l.post_peak_fraction,
        max_strain: l.max_strain,
        record_interval: l.record_interval,
    })
}

impl Bonds {
    fn is_some_specified(&self) -> bool {
        !matches!(self, Bonds::None)
    }
}

/// The pair table's physics for each initial bond: kn = E 2 Ra Rb / (Ra + Rb) (the paper's
/// eq. 3), ks = nu kn, adhesions T min(R)^2 and C min(R)^2. `None` after reporting a problem.
fn pair_overrides(
    table: &[PairEntry],
    b: &crate::specimen::BuiltSpecimen,
    materials: &[ResolvedMaterial],
    spheres: &[ResolvedSphere],
    c: &mut Checker,
) -> Option<Vec<BondPhysics>> {
    use dempar_engine::specimen::Phase;
    let mut ok = true;
    for (k, e) in table.iter().enumerate() {
        for (j, ph) in e.phases.iter().enumerate() {
            if ph != "*" && Phase::parse(ph).is_none() {
                c.fail(
                    &format!("pair_table[{k}].phases[{j}]"),
                    format!("{ph:?}"),
                    "a phase: aggregate, matrix, itz, or *",
                );
                ok = false;
            }
        }
        c.positive(&format!("pair_table[{k}].young"), e.young);
        c.finite(&format!("pair_table[{k}].poisson"), e.poisson);
        c.finite(&format!("pair_table[{k}].cohesion"), e.cohesion);
        c.finite(&format!("pair_table[{k}].tension"), e.tension);
        if !(e.friction_angle_deg.is_finite() && (0.0..90.0).contains(&e.friction_angle_deg)) {
            c.fail(
                &format!("pair_table[{k}].friction_angle_deg"),
                e.friction_angle_deg,
                "an angle in degrees in [0, 90)",
            );
        }
    }
    if !ok || spheres.len() != b.specimen.len() {
        return None;
    }
    let matches = |e: &PairEntry, a: &str, bb: &str| {
        let m = |x: &str, y: &str| x == "*" || x == y;
        (m(&e.phases[0], a) && m(&e.phases[1], bb)) || (m(&e.phases[0], bb) && m(&e.phases[1], a))
    };
    let s = &b.specimen;
    let mut out = Vec::with_capacity(b.bonds.len());
    for &(i, j) in &b.bonds {
        let (i, j) = (i as usize, j as usize);
        let (pa, pb) = (s.phase[i].name(), s.phase[j].name());
        let Some(e) = table.iter().find(|e| matches(e, pa, pb)) else {
            c.fail(
                "pair_table",
                format!("(no entry for {pa}-{pb})"),
                &format!("an entry for the phases {pa} and {pb}, bonded at spheres {i} and {j}"),
            );
            return None;
        };
        let params = PairParameters {
            young: e.young,
            poisson: e.poisson,
            friction_angle_deg: e.friction_angle_deg,
            cohesion: e.cohesion,
            tension: e.tension,
        };
        let fragile =
            materials[spheres[i].material].material.fragile || materials[spheres[j].material].material.fragile;
        out.push(params.bond_physics(s.radius[i], s.radius[j], fragile));
    }
    Some(out)
}

/// After the bonding step: the real interactions must be exactly the bond list. Returns the
/// first differing pair, described.
pub fn check_bond_set(case: &ResolvedCase, sim: &Simulation) -> Result<(), String> {
    if !case.bonds.check_set {
        return Ok(());
    }
    let ix = &sim.interactions;
    let mut real: Vec<(u32, u32)> = (0..ix.len()).filter(|&k| ix.real[k]).map(|k| (ix.id1[k], ix.id2[k])).collect();
    real.sort_unstable();
    let mut listed: Vec<(u32, u32)> =
        case.bonds.pairs.iter().map(|&[a, b]| (a.min(b) as u32, a.max(b) as u32)).collect();
    listed.sort_unstable();
    let (mut i, mut j) = (0, 0);
    while i < real.len() || j < listed.len() {
        match (real.get(i), listed.get(j)) {
            (Some(r), Some(l)) if r == l => {
                i += 1;
                j += 1;
            }
            (Some(r), l) if l.is_none() || r < l.unwrap() => {
                return Err(format!("pair ({}, {}) is in contact but not in the bond list", r.0, r.1));
            }
            (_, Some(l)) => {
                return Err(format!("pair ({}, {}) is in the bond list but not bonded (broken at once?)", l.0, l.1))
            }
            _ => unreachable!(),
        }
    }
    Ok(())
}

/// Builds our engine's scene from a resolved case, exactly as the YADE script builds its own.
/// Returns the simulation with its bonds created (explicit method) or armed (detection factor).
pub fn build_simulation(case: &ResolvedCase) -> Simulation {
    let materials: Vec<CohFrictMaterial> = case.materials.iter().map(|m| m.material.clone()).collect();
    let spheres: Vec<SphereSpec> = case
        .spheres
        .iter()
        .map(|s| SphereSpec {
            pos: Vec3::from_array(s.pos),
            radius: s.radius,
            material: s.material,
            blocked: BlockedDofs::parse(&s.blocked).expect("validated"),
            vel: Vec3::from_array(s.velocity),
            ang_vel: Vec3::from_array(s.angular_velocity),
            mass: None,
        })
        .collect();
    let settings = Settings {
        gravity: Vec3::from_array(case.gravity),
        damping: case.damping,
        verlet_dist: case.verlet_dist,
        law: LawSettings {
            always_use_moment_law: case.law.always_use_moment_law,
            use_incremental_form: case.law.use_incremental_form,
            cohesion_on_new_contacts: case.law.cohesion_on_new_contacts,
        },
        ..Settings::default()
    };
    let mut sim = Simulation::new(materials, &spheres, settings);
    sim.loads = case
        .loads
        .iter()
        .map(|l| ExternalLoad { body: l.body, force: Vec3::from_array(l.force), torque: Vec3::from_array(l.torque) })
        .collect();
    sim.settings.dt = match case.time_step.kind {
        "absolute" => case.time_step.value,
        _ => case.time_step.value * dempar_engine::stability::p_wave_time_step(&sim.bodies, sim.materials()),
    };
    match case.bonds.method {
        "explicit" => {
            let physics = (!case.bonds.overrides.is_empty()).then_some(&case.bonds.overrides[..]);
            let start = if case.bonds.stress_free { BondStart::StressFree } else { BondStart::AsLaid };
            sim.bond(&case.bonds.pairs, physics, start, bond_settings(case));
        }
        "detection_factor" => sim.begin_detection_bonding(case.bonds.factor),
        _ => {}
    }
    sim
}

pub fn bond_settings(case: &ResolvedCase) -> BondSettings {
    BondSettings {
        unp_max: case.bond_settings.unp_max,
        cohesion_disables_friction: case.bond_settings.cohesion_disables_friction,
    }
}

/// Everything that follows the bonding step (step 0) in our engine, as in the YADE script:
/// [`after_first_step`], then the check that the interactions are exactly the bond list.
pub fn finish_bonding_step(case: &ResolvedCase, sim: &mut Simulation) -> Result<(), DemparError> {
    after_first_step(case, sim);
    check_bond_set(case, sim).map_err(|e| {
        DemparError::Engine(format!(
            "{}: our engine's interactions after the bonding step differ from the bond list: {e}",
            case.name
        ))
    })
}

/// What a script does right after step 0 of a detection-factor bonding.
pub fn after_first_step(case: &ResolvedCase, sim: &mut Simulation) {
    if case.bonds.method == "detection_factor" {
        sim.end_detection_bonding(bond_settings(case));
    }
}

#[cfg(test)]
mod tests {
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
        assert_eq!(c.materials[0].material.normal_cohesion, -1.0, "YADE's default cohesion is -1");
        assert_eq!(c.materials[0].material.friction_angle, 30f64.to_radians());
        assert_eq!(c.bond_settings.unp_max, 0.0);
        assert_eq!(c.bonds.method, "none");
        let sim = build_simulation(&c);
        assert_eq!(sim.settings.dt, 0.5 * dempar_engine::stability::p_wave_time_step(&sim.bodies, &sim.materials()));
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
            (
                with(r#""friction_angle_deg": 30"#, r#""friction_angle_deg": 95"#),
                "materials[0].friction_angle_deg = 95",
            ),
            (with(r#""material": "m", "b"#, r#""material": "rock", "b"#), "spheres[0].material = \"rock\""),
            (with(r#""blocked": "xyzXYZ""#, r#""blocked": "xq""#), "spheres[0].blocked = \"xq\""),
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
        ];
        for (text, expected) in cases {
            let e = load_str(&text).unwrap_err();
            assert!(e.contains("c.json: ") && e.contains(expected), "expected {expected:?} in {e:?}");
        }
    }

    #[test]
    fn syntax_errors_give_field_line_and_column() {
        let e = load_str(&with(r#""radius": 0.01, "material": "m", "b"#, r#""radius": NaN, "material": "m", "b"#))
            .unwrap_err();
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
        // YADE's default cohesion of -1 gives a negative adhesion (spec trap 2): even an unloaded
        // bond fails at once.
        let mut sim = build_simulation(&load_str(&text).unwrap());
        assert_eq!(sim.interactions.un[0], -0.0010000000000000009);
        sim.step();
        assert!(!sim.interactions.real[0]);

        let text = text.replace(r#""density": 2600"#, r#""density": 2600, "normal_cohesion": 1e6"#);
        let mut sim = build_simulation(&load_str(&text).unwrap());
        sim.step();
        assert!(sim.interactions.is_bond(0), "a stress-free bond across a gap holds");
        assert_eq!(sim.interactions.normal_force[0], dempar_engine::Vec3::ZERO);
    }
}
