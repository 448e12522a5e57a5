//! The case file as written: serde types, unknown fields rejected, an enum for every choice.
//! Defaults are the engine's (YADE's), read from its `Default`s, so that each is defined once.
//! `resolve` checks the values; these types only say what may be written.

use dempar_engine::{BlockedDofs, BondSettings, CohFrictMaterial, LawSettings, Settings};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

mod bonds;
mod compare;
pub use bonds::*;
pub use compare::*;

pub(super) fn default_true() -> bool {
    true
}
fn default_damping() -> f64 {
    Settings::default().damping
}
fn default_verlet() -> f64 {
    Settings::default().verlet_dist
}
fn default_interval() -> u64 {
    1
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Defaults to the file name without `.json`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Free text, shown in reports.
    #[serde(default)]
    pub description: String,
    /// CohFrictMat, with YADE's defaults (cohesions of -1 included: docs/model.md, trap 2).
    pub materials: Vec<CohFrictMaterial>,
    /// An explicit sphere list, or else `specimen`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spheres: Vec<SphereEntry>,
    /// A generated or imported specimen, bonded by its own bond list (stress-free).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub specimen: Option<SpecimenEntry>,
    /// Per-phase-pair bond parameters, set on each initial bond (YADE's averaging of two
    /// materials cannot express them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pair_table: Option<Vec<PairEntry>>,
    /// m/s^2: NewtonIntegrator.gravity.
    #[serde(default)]
    pub gravity: [f64; 3],
    /// O.dt: `{"absolute": seconds}` or `{"p_wave_factor": f}` (f times utils.PWaveTimeStep()).
    pub time_step: TimeStep,
    /// NewtonIntegrator.damping.
    #[serde(default = "default_damping")]
    pub damping: f64,
    /// Density scaling: GlobalStiffnessTimeStepper(densityScaling=True) placed before
    /// NewtonIntegrator, whose densityScaling is then set. Absent: off, as in YADE.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_scaling: Option<DensityScalingEntry>,
    /// Steps to run (O.run(steps)); a loading test's upper bound.
    pub steps: u64,
    /// A parity trace records every this many steps.
    #[serde(default = "default_interval")]
    pub output_interval: u64,
    /// And at each of these steps (give an `output_interval` above `steps` to record at these
    /// only); the start and the last step are always recorded.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub output_steps: Vec<u64>,
    /// How an explicit sphere list is bonded before step 0 (`method`: none, detection_factor,
    /// explicit).
    #[serde(default)]
    pub bonds: Bonds,
    #[serde(default)]
    pub bond_settings: BondSettings,
    #[serde(default)]
    pub law: LawSettings,
    /// InsertionSortCollider.verletDist (negative: that factor of the smallest radius).
    #[serde(default = "default_verlet")]
    pub verlet_dist: f64,
    /// InsertionSortCollider.avoidSelfInteractionMask: spheres of equal `group_mask` sharing a
    /// bit with it never meet (0: none avoided).
    #[serde(default)]
    pub avoid_self_interaction_mask: u32,
    #[serde(default)]
    pub compare: CompareEntry,
    /// What the paper reports for this specimen, for the specimen table.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Reference>,
    /// A uniaxial compression or tension test of the specimen.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loading: Option<LoadingEntry>,
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SphereEntry {
    /// Centre (m): `utils.sphere(center, ...)`, state.pos.
    pub pos: [f64; 3],
    /// m: `utils.sphere(..., radius)`, shape.radius.
    pub radius: f64,
    /// A material's `name` (YADE: the sphere's material, by label).
    pub material: String,
    /// YADE's blockedDOFs letters, e.g. "xyzXYZ" (moved only by its prescribed velocity: what a
    /// script's `b.dynamic = False` does) or "zXY".
    #[serde(default)]
    pub blocked: BlockedDofs,
    /// m/s: state.vel at the start (kept for a blocked sphere: prescribed motion).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// rad/s: state.angVel at the start.
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// Constant external force (N) on the sphere (ForceEngine).
    #[serde(default)]
    pub force: [f64; 3],
    /// Constant external torque (N m) on the sphere (TorqueEngine).
    #[serde(default)]
    pub torque: [f64; 3],
    /// Body.groupMask (0 to 2^31 - 1): the collider pairs two spheres only if their masks
    /// share a bit (and see `avoid_self_interaction_mask`); explicit bonds ignore it, as
    /// `createInteraction` does.
    #[serde(default = "default_group_mask")]
    pub group_mask: u32,
}

fn default_group_mask() -> u32 {
    1
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TimeStep {
    /// Seconds.
    Absolute(f64),
    /// A factor of PWaveTimeStep().
    PWaveFactor(f64),
}

/// `{"absolute": s}` or `{"p_wave_factor": f}`: exactly one key, with the allowed ones named.
impl<'de> Deserialize<'de> for TimeStep {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Keys {
            absolute: Option<f64>,
            p_wave_factor: Option<f64>,
        }
        let k = Keys::deserialize(d)?;
        match (k.absolute, k.p_wave_factor) {
            (Some(v), None) => Ok(TimeStep::Absolute(v)),
            (None, Some(v)) => Ok(TimeStep::PWaveFactor(v)),
            _ => Err(serde::de::Error::custom(
                "give exactly one of `absolute` (seconds) or `p_wave_factor` (a factor of PWaveTimeStep)",
            )),
        }
    }
}

fn default_safety() -> f64 {
    dempar_engine::density_scaling::DensityScaling::with_target(1.0).safety_coefficient
}
fn default_update_interval() -> u64 {
    dempar_engine::density_scaling::DensityScaling::with_target(1.0).update_interval
}

/// GlobalStiffnessTimeStepper's attributes with `densityScaling=True` (YADE's defaults).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DensityScalingEntry {
    /// targetDt, the scene's time step from the first step's integration on: `{"absolute": s}` or
    /// `{"p_wave_factor": f}`, as `time_step`.
    pub target_dt: TimeStep,
    /// timestepSafetyCoefficient.
    #[serde(default = "default_safety")]
    pub safety_coefficient: f64,
    /// timeStepUpdateInterval: the stepper runs at steps 0 and 1 and every this many steps.
    #[serde(default = "default_update_interval")]
    pub update_interval: u64,
    /// maxDt (s); absent: no bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_dt: Option<f64>,
}

impl DensityScalingEntry {
    /// The stepper at `target_dt` with YADE's defaults for the rest.
    pub fn with_target(target_dt: TimeStep) -> Self {
        DensityScalingEntry {
            target_dt,
            safety_coefficient: default_safety(),
            update_interval: default_update_interval(),
            max_dt: None,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    pub source: String,
    pub spheres: Option<u64>,
    pub coordination: Option<f64>,
}

fn default_post_peak() -> f64 {
    0.5
}
fn default_record_interval() -> u64 {
    10
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LoadingTest {
    Compression,
    Tension,
}

impl LoadingTest {
    /// +1 in compression, -1 in tension: stresses and strains are positive in the test's sense.
    pub fn sign(self) -> f64 {
        match self {
            LoadingTest::Compression => 1.0,
            LoadingTest::Tension => -1.0,
        }
    }
}

/// What moves the specimen's top and bottom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlatenKind {
    /// The spheres within `layer` of the top and of the bottom, held in y and moved.
    #[default]
    Layers,
    /// Two rigid walls (YADE's `utils.wall`, FrictMat), touching the specimen's top and bottom
    /// and moved towards each other: compression only (a wall cannot pull).
    Walls,
}

/// Which spheres a boundary layer of thickness `layer` takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LayerRule {
    /// Every sphere whose surface (at its contact radius) comes within `layer` of the face.
    #[default]
    Surface,
    /// Every sphere whose centre lies within `layer` of the face, as a YADE script that picks
    /// `b.state.pos[1] < ymin + layer` does.
    Centre,
}

/// The spheres of each boundary layer, listed by id (0-based, in the specimen's order).
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LayerIds {
    pub top: Vec<usize>,
    pub bottom: Vec<usize>,
}

fn is_default<T: Default + PartialEq>(t: &T) -> bool {
    *t == T::default()
}

fn default_wall_friction() -> f64 {
    0.0
}

/// The walls' FrictMat; young and poisson default to the specimen's first material's.
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WallEntry {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub young: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub poisson: Option<f64>,
    /// 0: smooth walls (no friction between them and the specimen).
    #[serde(default = "default_wall_friction")]
    pub friction_angle_deg: f64,
}

/// Displacement control, by boundary layers or by rigid walls, moved apart (tension) or
/// together (compression) at equal and opposite speeds. Layers are held in y and free in x
/// (smooth boundaries) and, unless `clamp_rotation`, in rotation.
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LoadingEntry {
    pub test: LoadingTest,
    /// Nominal strain rate (1/s): the two platens approach or separate at rate * height.
    pub strain_rate: f64,
    #[serde(default)]
    pub platens: PlatenKind,
    /// Layers: thickness (m) of each boundary layer, measured from the specimen's top and bottom.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layer: Option<f64>,
    /// Layers: which spheres `layer` takes, by `surface` (the default) or by `centre`.
    #[serde(default, skip_serializing_if = "is_default")]
    pub layer_by: LayerRule,
    /// Layers: each layer's spheres listed by id, instead of `layer` (an imported YADE
    /// specimen's layers as its own script chose them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layer_ids: Option<LayerIds>,
    /// Layers: also block the layers' rotations.
    #[serde(default)]
    pub clamp_rotation: bool,
    /// Layers: keep the bonds between two spheres of the same layer (the default). Without
    /// them a layer pushes each of its spheres along y but does not hold the specimen's end
    /// together across: a bonded layer is a stiff slab that restrains the end's lateral
    /// expansion, like a rough platen.
    #[serde(default = "default_true")]
    pub bonds_within_layers: bool,
    /// Walls: their material.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall: Option<WallEntry>,
    /// For a one-layer specimen, the layer depth (m) in the loaded cross-section.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth: Option<f64>,
    #[serde(default = "default_post_peak")]
    pub post_peak_fraction: f64,
    pub max_strain: f64,
    #[serde(default = "default_record_interval")]
    pub record_interval: u64,
}

// --- the specimen section ---

fn default_seed() -> u64 {
    1
}
fn default_aggregate_fraction() -> f64 {
    0.75
}
fn default_d_max() -> f64 {
    0.012
}
fn default_d_split() -> f64 {
    0.002
}
fn default_q_aggregate() -> f64 {
    2.6
}
fn default_q_matrix() -> f64 {
    3.25
}
/// 0.115 mm: fitted to the paper's coordination numbers (see `bond_pairs`).
fn default_gap() -> f64 {
    1.15e-4
}
fn default_factor() -> f64 {
    1.0
}
fn default_relax_sweeps() -> usize {
    300
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum ShapeEntry {
    /// Width x height (m); with `depth` a 3D box, without it one layer (2D).
    Prism { width: f64, height: f64, depth: Option<f64> },
    /// van Vliet & van Mier's dog-bone of end width `width` (height 1.5 width, neck 0.6 width,
    /// arcs of 0.725 width); with `depth` extruded in 3D.
    DogBone { width: f64, depth: Option<f64> },
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ItzEntry {
    /// Spheres larger than this (m) are aggregate, the rest matrix (1 mm in the paper).
    pub phase_split: f64,
    /// Aggregate diameters (m) that carry an ITZ (5-12 mm in the paper).
    pub range: [f64; 2],
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GenerateEntry {
    pub shape: ShapeEntry,
    pub d_min: f64,
    #[serde(default = "default_d_max")]
    pub d_max: f64,
    /// Split between matrix and aggregate, the paper's d50.
    #[serde(default = "default_d_split")]
    pub d_split: f64,
    #[serde(default = "default_q_aggregate")]
    pub q_aggregate: f64,
    #[serde(default = "default_q_matrix")]
    pub q_matrix: f64,
    #[serde(default = "default_aggregate_fraction")]
    pub aggregate_fraction: f64,
    /// p as a fraction (0.9 for 90%).
    pub fill: f64,
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub itz: Option<ItzEntry>,
    /// Relaxation sweeps (more can remove all overlaps below jamming).
    #[serde(default = "default_relax_sweeps")]
    pub relax_sweeps: usize,
    /// After packing, shrink radii until no two spheres overlap (the sidecar reports by how
    /// much, and the fill actually reached).
    #[serde(default)]
    pub remove_overlaps: bool,
    /// How the packing is relaxed after sequential addition.
    #[serde(default)]
    pub relaxation: RelaxationEntry,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, clap::ValueEnum, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RelaxationEntry {
    /// Overlapping pairs pushed apart for `relax_sweeps` sweeps (the first specimens').
    #[default]
    Legacy,
    /// All radii grown together to jamming, pushes split by radius: the smallest overlaps the
    /// grading allows at the same spheres (see docs/cases.md, Specimens).
    Jam,
}

/// The spheres' contact radii.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ContactRadii {
    /// The packing's radii.
    #[default]
    Nominal,
    /// Each sphere's contact radius shrunk just enough that no two spheres overlap (each
    /// overlap split between its two spheres in proportion to their radii, each sphere taking
    /// the largest share any pair asks of it); the bonds made across the gaps stress-free; the
    /// masses, the bonds' stiffness and strength and the time step those of the nominal
    /// spheres. A broken bond re-contacts only once its gap has closed.
    OverlapFree,
}

/// Which pairs of a specimen are bonded: those whose centres are closer than
/// `factor (ri + rj) + gap` (on the nominal radii). With the defaults, surfaces closer than
/// 0.115 mm; `{"factor": 1.05, "gap": 0}` is YADE's interactionDetectionFactor 1.05.
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BondRule {
    #[serde(default = "default_factor")]
    pub factor: f64,
    /// Added to the reach (m), after the factor.
    #[serde(default = "default_gap")]
    pub gap: f64,
}

impl Default for BondRule {
    fn default() -> Self {
        BondRule { factor: default_factor(), gap: default_gap() }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpecimenEntry {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generate: Option<GenerateEntry>,
    /// A specimen CSV (id,x,y,z,radius,phase), relative to the case file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
    /// A YADE sphere text file (`x y z r` per line), relative to the case file; phases by size
    /// (`phase_split`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yade_text: Option<PathBuf>,
    /// For `yade_text`: spheres larger than this diameter (m) are aggregate.
    #[serde(default = "default_d_split")]
    pub phase_split: f64,
    /// Material name for each phase present.
    pub phase_materials: BTreeMap<String, String>,
    #[serde(default)]
    pub bonds: BondRule,
    /// Blocked DOFs of every sphere; default "zXY" for a one-layer specimen, none in 3D.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blocked: Option<BlockedDofs>,
    #[serde(default)]
    pub contact: ContactRadii,
}

/// Material names to their index in `materials`.
pub fn material_index(materials: &[CohFrictMaterial]) -> HashMap<&str, usize> {
    materials.iter().enumerate().map(|(i, m)| (m.label.as_str(), i)).collect()
}
