//! Our engine's checkpoints of a loading run: every `RunOptions::checkpoint_every` of wall time
//! the whole simulation state and what the run has recorded go to `checkpoint/ours.cbor`
//! (written whole, then renamed), so that a run stopped by a signal, a Slurm cancel or the
//! machine going down resumes at its last checkpoint, bit for bit, instead of at step 0. A
//! checkpoint belongs to one case and one dempar binary (their digest); any other is
//! discarded. The YADE side's are the loading script's own (yade-scripts/loading.py.tmpl).

use crate::case::ResolvedCase;
use crate::error::DemparError;
use crate::results::loading::Peak;
use dempar_engine::simulation::checkpoint::{State, StateRef};
use dempar_engine::Simulation;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a loading run has recorded up to its checkpoint (the rest it recomputes).
#[derive(Serialize, Deserialize)]
pub struct Recorded<S> {
    pub curve: String,
    pub events: String,
    /// gauge.csv so far (absent from checkpoints made before the gauge came).
    #[serde(default)]
    pub gauge: Option<String>,
    pub bonds_initial: usize,
    pub peak: Peak,
    pub best_record: f64,
    pub snap_start: S,
    pub snap_peak: S,
    /// Wall time of the work kept so far (earlier attempts included).
    pub elapsed_s: f64,
    pub resumed: Vec<u64>,
}

#[derive(Serialize)]
struct Out<'a, S> {
    digest: &'a str,
    /// The case's hash (`references::case_hash`), which a window started from this checkpoint
    /// checks (the digest also hashes the binary).
    case_hash: String,
    recorded: &'a Recorded<S>,
    sim: StateRef<'a>,
}

#[derive(Deserialize)]
struct In<S> {
    digest: String,
    /// Absent from checkpoints made before windows came.
    #[serde(default)]
    case_hash: Option<String>,
    recorded: Recorded<S>,
    sim: State,
}

pub fn file(dir: &Path) -> PathBuf {
    dir.join("checkpoint").join("ours.cbor")
}

/// The case, the binary and the emulated YADE resumes (`--as-yade-resumed-at`) a checkpoint
/// belongs to: a run told of other resumes takes other steps.
pub fn digest(case: &ResolvedCase, yade_resumes: &[u64]) -> Result<String, DemparError> {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(super::matrix::exe_sha256()?);
    h.update(serde_json::to_string(case).unwrap());
    if !yade_resumes.is_empty() {
        h.update(format!("as YADE resumed at {yade_resumes:?}"));
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// Writes the checkpoint of `sim` and `recorded` into `dir` (replacing the previous one whole).
pub fn save<S: Serialize>(
    dir: &Path,
    case: &ResolvedCase,
    digest: &str,
    sim: &Simulation,
    recorded: &Recorded<S>,
) -> Result<(), DemparError> {
    save_as(&file(dir), case, digest, sim, recorded)
}

/// `save` into the file `p` (a kept state, `--save-state-at`).
pub fn save_as<S: Serialize>(
    p: &Path,
    case: &ResolvedCase,
    digest: &str,
    sim: &Simulation,
    recorded: &Recorded<S>,
) -> Result<(), DemparError> {
    crate::fsutil::create_dir_all(p.parent().unwrap())?;
    let mut bytes = Vec::new();
    let case_hash = crate::results::references::case_hash(case);
    ciborium::into_writer(&Out { digest, case_hash, recorded, sim: sim.state() }, &mut bytes)
        .map_err(|e| DemparError::Output(format!("{}: cannot encode the checkpoint: {e}", p.display())))?;
    crate::fsutil::write_atomic(p, &bytes)
}

/// The checkpoint in `dir`, if there is one of this case and binary, given to `sim` (built
/// from the case); its recorded part is returned. Another's is removed, and said.
pub fn resume<S: for<'de> Deserialize<'de>>(
    dir: &Path,
    case: &ResolvedCase,
    yade_resumes: &[u64],
    sim: &mut Simulation,
    say: bool,
) -> Result<Option<Recorded<S>>, DemparError> {
    let p = file(dir);
    let Ok(bytes) = std::fs::read(&p) else {
        return Ok(None);
    };
    let digest = digest(case, yade_resumes)?;
    let discard = |why: String| {
        if say {
            eprintln!("checkpoint: {} {why}; starting from step 0", p.display());
        }
        let _ = std::fs::remove_dir_all(p.parent().unwrap());
        Ok(None)
    };
    let c: In<S> = match ciborium::from_reader(bytes.as_slice()) {
        Ok(c) => c,
        Err(e) => return discard(format!("cannot be read ({e})")),
    };
    if c.digest != digest {
        return discard("is of another case, dempar binary or --as-yade-resumed-at".into());
    }
    let at = c.sim.iter();
    if let Err(e) = sim.resume(c.sim) {
        return discard(format!("does not fit the scene: {e}"));
    }
    if say {
        eprintln!("checkpoint: resumed at step {at} ({:.0} s of earlier runs)", c.recorded.elapsed_s);
    }
    Ok(Some(c.recorded))
}

/// The step of the checkpoint `path`, checked to be of a loading run of `case` as `read_into`
/// checks it, without building its state (a window reads it whole once, when it starts).
pub fn step_of(path: &Path, case: &ResolvedCase) -> Result<u64, DemparError> {
    #[derive(Deserialize)]
    struct Head {
        #[serde(default)]
        case_hash: Option<String>,
        sim: Step,
    }
    #[derive(Deserialize)]
    struct Step {
        iter: u64,
    }
    let bad = |why: String| DemparError::Input(format!("{}: {why}", path.display()));
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read the checkpoint: {e}")))?;
    let c: Head = ciborium::from_reader(bytes.as_slice())
        .map_err(|e| bad(format!("not a checkpoint of a loading run of ours ({e})")))?;
    check_case(&c.case_hash, case).map_err(bad)?;
    Ok(c.sim.iter)
}

/// A checkpoint that names its case's hash must name `case`'s.
fn check_case(named: &Option<String>, case: &ResolvedCase) -> Result<(), String> {
    let hash = crate::results::references::case_hash(case);
    match named.as_ref().filter(|h| **h != hash) {
        Some(h) => Err(format!("the checkpoint is of another case (hash {h}; {} hashes to {hash})", case.name)),
        None => Ok(()),
    }
}

/// The checkpoint `path` (of a loading run of `case` by any dempar binary) given to `sim`,
/// built from the case; its recorded part is returned. For a window, which starts from it
/// without resuming the run it belongs to.
pub fn read_into<S: for<'de> Deserialize<'de>>(
    path: &Path,
    case: &ResolvedCase,
    sim: &mut Simulation,
) -> Result<Recorded<S>, DemparError> {
    let bad = |why: String| DemparError::Input(format!("{}: {why}", path.display()));
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read the checkpoint: {e}")))?;
    let c: In<S> = ciborium::from_reader(bytes.as_slice())
        .map_err(|e| bad(format!("not a checkpoint of a loading run of ours ({e})")))?;
    check_case(&c.case_hash, case).map_err(bad)?;
    sim.resume(c.sim).map_err(|e| bad(format!("does not fit {}: {e}", case.name)))?;
    Ok(c.recorded)
}
