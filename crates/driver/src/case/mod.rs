//! A case: the file (`schema`), checked and resolved once (`resolve`) into [`ResolvedCase`],
//! which both engines read: ours through `build`, YADE's as the JSON its script loads.
//!
//! Every value is checked with an error that names the file, the field and the value.

pub mod build;
mod checker;
mod closed_form_scope;
pub mod fields;
mod loading;
mod pair_table;
mod resolve;
pub mod schema;
pub mod specimen;
pub mod specimen_cache;
mod steps;
pub mod tolerances;

use crate::error::DemparError;
use dempar_engine::material::BondPhysics;
use dempar_engine::{BlockedDofs, BondSettings, CohFrictMaterial, LawSettings};
use schema::{Axis, CaseFile, LoadingTest, PlatenKind, Reference, SpecimenEntry};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
    pub specimen: Option<specimen::BuiltSpecimen>,
    #[serde(skip)]
    pub specimen_entry: Option<SpecimenEntry>,
    #[serde(skip)]
    pub reference: Option<Reference>,
    #[serde(skip)]
    pub description: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loading: Option<ResolvedLoading>,
    /// Steps to time, for `dempar bench` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bench_steps: Option<u64>,
    /// Written with YADE's attribute names: the script makes each with `CohFrictMat(**m)`.
    pub materials: Vec<CohFrictMaterial>,
    pub spheres: Vec<ResolvedSphere>,
    /// Rigid walls (YADE's `utils.wall`), appended after the spheres: body ids from
    /// `spheres.len()` on.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<ResolvedWall>,
    pub loads: Vec<ResolvedLoad>,
    pub gravity: [f64; 3],
    pub time_step: ResolvedTimeStep,
    pub damping: f64,
    /// Density scaling's stepper, when the case has it (YADE's script adds it before Newton).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_scaling: Option<ResolvedDensityScaling>,
    pub steps: u64,
    pub output_interval: u64,
    /// Further steps to record at (sorted, no repeats).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub output_steps: Vec<u64>,
    pub bonds: ResolvedBonds,
    pub bond_settings: BondSettings,
    pub law: LawSettings,
    pub verlet_dist: f64,
    #[serde(skip_serializing_if = "is_zero")]
    pub avoid_self_interaction_mask: u32,
}

/// What kind of run a case makes: decided here once, for every runner.
#[derive(Debug, Clone, Copy)]
pub enum CaseKind<'a> {
    /// A per-step trace, compared step by step.
    Parity,
    /// A uniaxial loading test, compared by its curve and cracks.
    Loading(&'a ResolvedLoading),
}

impl ResolvedCase {
    /// About how many bytes one engine's run writes: for a trace, a row per body and per
    /// contact at each record; for a loading test, its curve and three snapshots.
    pub fn output_estimate(&self) -> f64 {
        let bodies = (self.spheres.len() + self.walls.len()) as f64;
        let contacts = (self.bonds.pairs.len() as f64).max(3.0 * self.spheres.len() as f64);
        match &self.loading {
            None => {
                let records = (self.steps / self.output_interval) as f64 + 2.0 + self.output_steps.len() as f64;
                records * (bodies * 21.0 + contacts * 24.0) * 24.0
            }
            Some(l) => {
                let records = (self.steps / l.record_interval) as f64 + 2.0;
                records * 12.0 * 24.0 + 3.0 * (bodies * 8.0 + contacts * 7.0) * 24.0
            }
        }
    }

    pub fn kind(&self) -> CaseKind<'_> {
        match &self.loading {
            Some(l) => CaseKind::Loading(l),
            None => CaseKind::Parity,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct ResolvedSphere {
    pub pos: [f64; 3],
    pub radius: f64,
    pub material: usize,
    pub blocked: BlockedDofs,
    pub velocity: [f64; 3],
    pub angular_velocity: [f64; 3],
    /// Set when the contact radius is not the nominal one: the nominal sphere's mass and
    /// inertia (YADE: `state.mass`, `state.inertia` after `utils.sphere`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia: Option<f64>,
    /// Body.groupMask (written when not YADE's default 1).
    #[serde(skip_serializing_if = "is_one")]
    pub group_mask: u32,
}

fn is_one(m: &u32) -> bool {
    *m == 1
}

fn is_zero(m: &u32) -> bool {
    *m == 0
}

/// A rigid wall: `utils.wall(position, axis, sense, material=FrictMat(...))`, fixed, moved at
/// `velocity`.
#[derive(Debug, Clone, Serialize)]
pub struct ResolvedWall {
    pub position: f64,
    pub axis: usize,
    pub sense: i8,
    pub velocity: [f64; 3],
    /// Written with FrictMat's attribute names.
    pub material: WallMaterial,
}

/// FrictMat of a wall, as the script makes it: `FrictMat(**material)`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct WallMaterial {
    pub young: f64,
    pub poisson: f64,
    #[serde(rename = "frictionAngle")]
    pub friction_angle: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ResolvedLoad {
    pub body: usize,
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStepKind {
    /// Seconds.
    Absolute,
    /// A factor of PWaveTimeStep().
    PWaveFactor,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct ResolvedTimeStep {
    pub kind: TimeStepKind,
    pub value: f64,
}

/// GlobalStiffnessTimeStepper with density scaling, as both engines set it.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ResolvedDensityScaling {
    pub target_dt: ResolvedTimeStep,
    pub safety_coefficient: f64,
    pub update_interval: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_dt: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BondMethod {
    None,
    DetectionFactor,
    Explicit,
}

/// The bonds as both engines make them: how, between which pairs, starting where, cohesive how.
#[derive(Debug, Clone)]
pub struct ResolvedBonds {
    pub method: BondMethod,
    pub factor: f64,
    pub pairs: Vec<[usize; 2]>,
    /// Where each bond of the list starts (its unp).
    pub start: BondStart,
    /// Whether the interactions after the bonding step must be exactly `pairs`.
    pub check_set: bool,
    /// How each bond of the list is made cohesive.
    pub cohesion: BondCohesion,
    /// One unpMax per bond, after the bond settings (empty: the settings' one).
    pub unp_max: Vec<f64>,
    /// The specimen's pairs left out of `pairs` (`bonds_within_layers: false`), sorted, each
    /// (low, high): they may touch at the bonding step, as frictional contacts, not bonds.
    pub cut: Vec<(u32, u32)>,
}

/// Where a listed bond starts: its unp.
#[derive(Debug, Clone, PartialEq)]
pub enum BondStart {
    /// unp = 0: a bond made across a gap starts in tension (YADE's default).
    AsLaid,
    /// unp = penetrationDepth, the initial overlap.
    StressFree,
    /// unp = -(x2 - x1).norm() + r1 + r2.
    RadiiMinusDistance,
    /// One unp per bond.
    Given(Vec<f64>),
}

/// How a listed bond is made cohesive.
#[derive(Debug, Clone, PartialEq)]
pub enum BondCohesion {
    /// Ip2's initCohesion on each pair, the physics from the two materials.
    InitCohesion,
    /// Ip2.setCohesionNow once the list is made.
    SetCohesionNow,
    /// The physics given per bond (a pair table, or the nominal spheres' where the contact
    /// radii differ), one per pair.
    Physics(Vec<BondPhysics>),
}

impl ResolvedBonds {
    /// No bond list: none at all, or those a detection factor makes at the first step.
    pub fn unlisted(method: BondMethod, factor: f64) -> Self {
        ResolvedBonds {
            method,
            factor,
            pairs: vec![],
            start: BondStart::AsLaid,
            check_set: false,
            cohesion: BondCohesion::InitCohesion,
            unp_max: vec![],
            cut: vec![],
        }
    }

    /// The physics given per bond (empty: each from its two materials).
    pub fn overrides(&self) -> &[BondPhysics] {
        match &self.cohesion {
            BondCohesion::Physics(p) => p,
            _ => &[],
        }
    }
}

/// The bonds as YADE's script reads them (case.json): flags and lists, in this order, which
/// the references' stamps hash.
#[derive(Serialize)]
struct BondsJson<'a> {
    method: BondMethod,
    factor: f64,
    pairs: &'a [[usize; 2]],
    stress_free: bool,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    stress_free_radii: bool,
    #[serde(skip_serializing_if = "<[f64]>::is_empty")]
    unp: &'a [f64],
    check_set: bool,
    overrides: &'a [BondPhysics],
    #[serde(skip_serializing_if = "<[f64]>::is_empty")]
    unp_max: &'a [f64],
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    set_cohesion_now: bool,
    #[serde(skip_serializing_if = "<[(u32, u32)]>::is_empty")]
    cut: &'a [(u32, u32)],
}

impl Serialize for ResolvedBonds {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        BondsJson {
            method: self.method,
            factor: self.factor,
            pairs: &self.pairs,
            stress_free: self.start == BondStart::StressFree,
            stress_free_radii: self.start == BondStart::RadiiMinusDistance,
            unp: match &self.start {
                BondStart::Given(u) => u,
                _ => &[],
            },
            check_set: self.check_set,
            overrides: self.overrides(),
            unp_max: &self.unp_max,
            set_cohesion_now: self.cohesion == BondCohesion::SetCohesionNow,
            cut: &self.cut,
        }
        .serialize(s)
    }
}

/// The loading test as both engines run it.
#[derive(Debug, Clone, Serialize)]
pub struct ResolvedLoading {
    pub test: LoadingTest,
    pub platens: PlatenKind,
    /// The bodies that make the top platen and the bottom one: the layers' spheres, or one wall
    /// each. Their y-forces are the reactions; the first one's y displacement is the platen's.
    pub top: Vec<usize>,
    pub bottom: Vec<usize>,
    /// Velocity (m/s, along y) of the top platen; the bottom one moves at minus this.
    pub top_velocity: f64,
    /// The spheres' extent in y (at their contact radii): from `y_bottom` up `height`.
    pub height: f64,
    pub y_bottom: f64,
    /// Loaded cross-section (m^2): the narrowest section width times the depth.
    pub area: f64,
    pub post_peak_fraction: f64,
    pub max_strain: f64,
    pub record_interval: u64,
}

#[derive(Debug, Clone, Default)]
pub struct ResolvedCompare {
    pub trajectory_rel_tol: f64,
    pub require_trajectory: bool,
    pub boundary_stress: Option<BoundaryStress>,
    /// Every loading metric's tolerance: the defaults with the case's overrides.
    pub tolerances: BTreeMap<String, f64>,
    pub closed_form: Option<schema::ClosedFormEntry>,
}

#[derive(Debug, Clone)]
pub struct BoundaryStress {
    pub bodies: Vec<usize>,
    pub axis: Axis,
    pub area: f64,
    pub rel_tol: f64,
    pub until_first_break: bool,
}

/// Reads a case file as written (serde errors give the field, line and column).
pub fn read_file(path: &Path) -> Result<CaseFile, DemparError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| DemparError::Input(format!("{}: cannot read case file: {e}", path.display())))?;
    // A UTF-8 byte order mark (some editors write one) is not JSON: skip it.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // serde_json's message already ends with "at line L column C".
        let field = e.path().to_string();
        let at = if field == "." || field.contains('?') { String::new() } else { format!(" at field `{field}`") };
        DemparError::Input(format!("{}: invalid case file{at}: {}", path.display(), e.into_inner()))
    })
}

/// The case's name, before it is resolved: its `name`, else its file's stem.
pub fn name_of(file: &CaseFile, path: &Path) -> String {
    file.name
        .clone()
        .unwrap_or_else(|| path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "case".into()))
}

/// Reads and validates a case file.
pub fn load(path: &Path) -> Result<ResolvedCase, DemparError> {
    resolve::resolve(read_file(path)?, path)
}

/// Validates a case given as a file's contents (e.g. a case file with some settings changed);
/// `path` names it in messages and locates the files it refers to.
pub fn load_file(file: CaseFile, path: &Path) -> Result<ResolvedCase, DemparError> {
    resolve::resolve(file, path)
}

#[cfg(test)]
mod tests;
