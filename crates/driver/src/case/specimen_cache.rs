//! A cache of generated packings, for commands that build the same specimens again: `dempar
//! paper` into a new directory, `specimen-table`, the tests (which build the paper's 20 in
//! several commands). `DEMPAR_SPECIMEN_CACHE=DIR` names it; `matrix`, `sweep` and `paper` keep
//! one in their output directory when it is not set (`keep_in`).
//!
//! An entry is keyed by everything a packing is a function of: the generator's parameters and
//! this executable (another build may pack differently, so it never reads this build's
//! entries): its size and modification time, which every build changes. (Its bytes' hash
//! would cost 0.3 s of a 75 MB debug binary in every process that packs.) An entry holds every
//! number's bits, so a cached specimen is the generated one bit for bit. An entry that cannot be
//! read is packed again; one that cannot be written is left out.

use dempar_engine::specimen::{PackingStats, Phase, Point, Specimen, SpecimenParams};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The environment variable naming the cache's directory.
pub const ENV: &str = "DEMPAR_SPECIMEN_CACHE";

const HEADER: &str = "dempar specimen cache 1";

/// Keeps this process's packings, and those of the jobs it starts (which inherit the
/// environment, locally and through Slurm), in `OUT/specimen-cache`, unless the environment names a cache
/// already. For the commands that run a matrix: every job of one resolves its case again in a
/// process of its own, and would pack the specimen this process packed to plan it. To be called
/// before any thread is started (it sets the process's environment).
/// The directory is then this command's own, and the entries of other builds (which this build
/// never reads) are removed from it: a second `paper` into one directory after a rebuild would
/// otherwise keep every earlier build's packings (some 2 MB each at paper scale).
pub fn keep_in(out: &Path) {
    let dir = &out.join(crate::fsutil::SPECIMEN_CACHE_DIR);
    if std::env::var_os(ENV).is_none_or(|d| d.is_empty()) {
        std::env::set_var(ENV, dir);
        remove_other_builds(dir);
    }
}

/// Removes the entries of `dir` that another build made (their names do not start with this
/// build's tag), and leftover temporary files of a store.
fn remove_other_builds(dir: &Path) {
    let (Some(tag), Ok(entries)) = (build_tag(), std::fs::read_dir(dir)) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.ends_with(".txt") && !name.starts_with(&format!("{tag}-")) || name.ends_with(".tmp") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The first hex digits of this executable's identity's hash: the start of its entries' names.
fn build_tag() -> Option<String> {
    let h = Sha256::digest(executable_identity()?.as_bytes());
    Some(h.iter().take(6).map(|b| format!("{b:02x}")).collect())
}

/// The packing of `params` (after the overlap removal when `remove_overlaps`): from the cache
/// when it holds it, else from `generate`, then stored.
pub fn packing<E>(
    params: &SpecimenParams,
    remove_overlaps: bool,
    generate: impl FnOnce() -> Result<(Specimen, PackingStats), E>,
) -> Result<(Specimen, PackingStats), E> {
    let Some(file) = entry(params, remove_overlaps) else {
        return generate();
    };
    if let Some(hit) = std::fs::read_to_string(&file).ok().and_then(|t| decode(&t)) {
        return Ok(hit);
    }
    let made = generate()?;
    store(&file, &encode(&made.0, &made.1));
    Ok(made)
}

/// The entry's file, or None without a cache (or when this executable cannot be read).
fn entry(params: &SpecimenParams, remove_overlaps: bool) -> Option<PathBuf> {
    let dir = std::env::var_os(ENV).filter(|d| !d.is_empty())?;
    let mut h = Sha256::new();
    // Debug writes each f64 in its shortest exact form, so equal texts are equal parameters.
    h.update(format!("{params:?} remove_overlaps={remove_overlaps}\n").as_bytes());
    h.update(executable_identity()?.as_bytes());
    let key: String = h.finalize().iter().take(16).map(|b| format!("{b:02x}")).collect();
    Some(Path::new(&dir).join(format!("{}-{key}.txt", build_tag()?)))
}

/// The name an entry is written under before it is renamed to `file`.
fn tmp_of(file: &Path) -> PathBuf {
    file.with_extension(format!("{}.tmp", std::process::id()))
}

/// The size and modification time (ns) of the file that is running, once per process. Not its
/// path: the path of a binary deleted while it runs reads differently afterwards (" (deleted)"),
/// so a matrix's jobs started from it would not find what it packed; and a Slurm task's copy of
/// the binary (`OUT/bin`) keeps the original's time, so that its tasks find it too.
fn executable_identity() -> Option<&'static str> {
    static ID: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    ID.get_or_init(|| {
        let m = std::fs::metadata(crate::fsutil::running_exe().ok()?).ok()?;
        let t = m.modified().ok()?.duration_since(std::time::UNIX_EPOCH).ok()?;
        Some(format!("{} {}", m.len(), t.as_nanos()))
    })
    .as_deref()
}

/// Written under a name of its own, then renamed: a reader sees a whole entry or none, and
/// two processes storing the same entry do not write into one file.
fn store(file: &Path, text: &str) {
    let Some(dir) = file.parent() else { return };
    let tmp = tmp_of(file);
    let ok = std::fs::create_dir_all(dir).is_ok() && std::fs::write(&tmp, text).is_ok();
    if !(ok && std::fs::rename(&tmp, file).is_ok()) {
        let _ = std::fs::remove_file(&tmp);
    }
}

fn bits(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

fn phase_code(p: Phase) -> usize {
    Phase::ALL.iter().position(|q| *q == p).unwrap_or(0)
}

fn encode(s: &Specimen, st: &PackingStats) -> String {
    let mut out = format!(
        "{HEADER}\n{} {} {} {} {} {} {} {} {} {}\n",
        st.spheres,
        st.aggregate,
        st.matrix,
        st.itz,
        bits(st.fill),
        bits(st.aggregate_fraction),
        st.sweeps,
        bits(st.max_overlap_ratio),
        st.jam_scale.map_or("-".to_string(), bits),
        s.len(),
    );
    for i in 0..s.len() {
        let p = s.pos[i];
        out.push_str(&format!(
            "{} {} {} {} {}\n",
            bits(p.x),
            bits(p.y),
            bits(p.z),
            bits(s.radius[i]),
            phase_code(s.phase[i])
        ));
    }
    out
}

fn decode(text: &str) -> Option<(Specimen, PackingStats)> {
    let mut lines = text.lines();
    if lines.next()? != HEADER {
        return None;
    }
    let f = |t: &str| u64::from_str_radix(t, 16).ok().map(f64::from_bits);
    let n = |t: &str| t.parse::<usize>().ok();
    let head: Vec<&str> = lines.next()?.split(' ').collect();
    let [spheres, aggregate, matrix, itz, fill, aggregate_fraction, sweeps, max_overlap_ratio, jam, len] =
        head.as_slice()
    else {
        return None;
    };
    let stats = PackingStats {
        spheres: n(spheres)?,
        aggregate: n(aggregate)?,
        matrix: n(matrix)?,
        itz: n(itz)?,
        fill: f(fill)?,
        aggregate_fraction: f(aggregate_fraction)?,
        sweeps: n(sweeps)?,
        max_overlap_ratio: f(max_overlap_ratio)?,
        jam_scale: if *jam == "-" { None } else { Some(f(jam)?) },
    };
    let len = n(len)?;
    let mut s =
        Specimen { pos: Vec::with_capacity(len), radius: Vec::with_capacity(len), phase: Vec::with_capacity(len) };
    for line in lines {
        let v: Vec<&str> = line.split(' ').collect();
        let [x, y, z, r, phase] = v.as_slice() else { return None };
        s.pos.push(Point::new(f(x)?, f(y)?, f(z)?));
        s.radius.push(f(r)?);
        s.phase.push(*Phase::ALL.get(n(phase)?)?);
    }
    // A file cut short is not the packing.
    (s.len() == len).then_some((s, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The output directory's check (`fsutil::refuse_foreign`) knows an entry's names, and
    /// only those, for this cache's own.
    #[test]
    fn entry_names_are_the_ones_the_output_check_takes_for_the_cache() {
        let key: String = (0..16).map(|b| format!("{:02x}", b * 17)).collect();
        let file = PathBuf::from(format!("{}-{key}.txt", build_tag().expect("this test's executable")));
        let name = |p: &Path| p.file_name().unwrap().to_string_lossy().into_owned();
        assert!(crate::fsutil::is_specimen_cache_entry(&name(&file)), "{file:?}");
        assert!(crate::fsutil::is_specimen_cache_entry(&name(&tmp_of(&file))), "{:?}", tmp_of(&file));
        for other in ["thesis.txt", "photo.jpg", "0123456789ab-.txt", &name(&file).replace(".txt", ".csv"), "x.1.tmp"] {
            assert!(!crate::fsutil::is_specimen_cache_entry(other), "{other}");
        }
    }

    #[test]
    fn an_entry_reads_back_bit_for_bit_and_a_cut_one_not_at_all() {
        let s = Specimen {
            pos: vec![Point::new(0.1, -0.0, 1e-300), Point::new(f64::MIN_POSITIVE, 2.5, 3.0)],
            radius: vec![0.2 + 0.1, 1.0 / 3.0],
            phase: vec![Phase::Itz, Phase::Matrix],
        };
        let st = PackingStats { spheres: 2, fill: 0.9, jam_scale: Some(0.7), ..Default::default() };
        let text = encode(&s, &st);
        let (s2, st2) = decode(&text).unwrap();
        let b = |s: &Specimen| -> Vec<u64> {
            s.pos.iter().flat_map(|p| [p.x, p.y, p.z]).chain(s.radius.iter().copied()).map(f64::to_bits).collect()
        };
        assert_eq!((b(&s2), &s2.phase, st2), (b(&s), &s.phase, st));
        let cut = &text[..text.len() - 3];
        assert!(decode(cut).is_none() && decode(&text.replacen(HEADER, "other", 1)).is_none());
        let short: String = text.lines().take(3).map(|l| format!("{l}\n")).collect();
        assert!(decode(&short).is_none(), "one sphere of two");
    }

    /// Another build's entries (and an entry of the old unprefixed name, and a store's leftover
    /// temporary file) go; this build's entries and files that are not entries stay.
    #[test]
    fn only_this_builds_entries_stay_in_a_commands_own_cache() {
        let d = tempfile::tempdir().unwrap();
        let tag = build_tag().unwrap();
        let names = [format!("{tag}-00aa.txt"), "000000000000-00aa.txt".into(), "00aa.txt".into()];
        for n in names.iter().chain([&"00aa.txt.123.tmp".to_string(), &"README".to_string()]) {
            std::fs::write(d.path().join(n), "x").unwrap();
        }
        remove_other_builds(d.path());
        let mut left: Vec<String> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let mut want = vec!["README".to_string(), format!("{tag}-00aa.txt")];
        want.sort();
        assert_eq!(left, want);
    }
}
