//! A uniaxial loading test in our engine: the same stages, records, stop criteria and files as
//! `yade-scripts/loading.py.tmpl` (this kind's YADE template), each quantity measured with the
//! same formula in the same summation order, so that the two engines' curves can be compared
//! number for number. Between records the engine runs `run(n)` (on `--threads`), with the
//! platens' stress tracked at every step for the peak.

use super::checkpoint;
use super::{Comparison, RunKind, RunOptions, YadeSide};
use crate::case::{build, ResolvedCase, ResolvedLoading};
use crate::compare::verdict::WallTimes;
use crate::error::DemparError;
use crate::fsutil::write_atomic;
use crate::results::float::repr;
use crate::results::loading::{summarize, CurveRow, LoadMeta, Peak, StopReason, CURVE_HEADER, EVENTS_HEADER};
use crate::results::references;
use crate::yade::template::py_str;
use crate::yade::Template;
use dempar_engine::{Simulation, Vec3};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// A uniaxial loading test, compared by its curve, its breaks and its cracks.
pub struct Loading<'a>(pub &'a ResolvedLoading);

impl RunKind for Loading<'_> {
    fn name(&self) -> &'static str {
        "loading"
    }

    fn template(&self) -> &'static Template {
        &TEMPLATE
    }

    fn run_ours(&self, case: &ResolvedCase, dir: &Path, opts: &RunOptions) -> Result<(), DemparError> {
        run_rust(case, self.0, dir, opts)?;
        summarize(dir).map(drop)
    }

    fn check_yade(&self, case: &ResolvedCase, dir: &Path) -> Result<(), DemparError> {
        let s = summarize(dir)?;
        if s.meta.stop_reason == StopReason::Unstable {
            return Err(DemparError::Unstable(format!(
                "{}: YADE went {}; the results so far are in {} (marked incomplete)",
                case.name,
                s.meta.detail.as_deref().unwrap_or("unstable"),
                dir.display()
            )));
        }
        Ok(())
    }

    fn compare(&self, case: &ResolvedCase, rust: &Path, yade: YadeSide<'_>) -> Result<Comparison, DemparError> {
        let yade_dir = match yade {
            YadeSide::Live(d) | YadeSide::Recorded(d) => d,
        };
        let v = crate::compare::loading::compare(rust, yade_dir, self.0, &case.compare.tolerances)?;
        Ok(Comparison {
            pass: v.pass,
            failures: v.failures,
            metrics: serde_json::to_value(&v.metrics).unwrap(),
            wall_s: WallTimes { rust: super::wall_s(rust), yade: super::wall_s(yade_dir) },
        })
    }

    fn record(&self, case: &ResolvedCase, yade_dir: &Path, into: &Path) -> Result<(), DemparError> {
        // A paper case's snapshots are megabytes (tens in 3D) and drawn only for the map cases.
        let snapshots = case.reference.is_none() || crate::report::paper::draws_maps(&case.name);
        references::copy_loading_files(yade_dir, into, snapshots)
    }
}

/// The YADE side of a loading test.
pub const TEMPLATE: Template = Template {
    name: "loading",
    file: "loading.py.tmpl",
    text: include_str!("../../../../yade-scripts/loading.py.tmpl"),
    constants: || vec![("CURVE_HEADER", py_str(CURVE_HEADER)), ("EVENTS_HEADER", py_str(EVENTS_HEADER))],
};

/// What a loading test measures on the bodies, with the script's formulas and summation order.
struct Probe<'a> {
    lt: &'a ResolvedLoading,
    sign: f64,
    y0_top: f64,
    y0_bottom: f64,
    free: Vec<usize>,
    /// Bodies not in a boundary layer: the kinetic energy is theirs (the layers' motion is
    /// prescribed).
    specimen: Vec<usize>,
    gravity: Vec3,
}

impl Probe<'_> {
    fn new<'a>(lt: &'a ResolvedLoading, sim: &Simulation, gravity: Vec3) -> Probe<'a> {
        Probe {
            lt,
            sign: lt.test.sign(),
            y0_top: y_of(sim, lt.top[0]),
            y0_bottom: y_of(sim, lt.bottom[0]),
            free: (0..sim.bodies.len()).filter(|&i| !sim.bodies.blocked[i].is_all()).collect(),
            specimen: (0..sim.bodies.len()).filter(|i| !lt.top.contains(i) && !lt.bottom.contains(i)).collect(),
            gravity,
        }
    }

    /// The strain and the two reactions' stresses: what the peak is tracked on at every step.
    fn platens(&self, sim: &Simulation) -> (f64, f64, f64) {
        let mut s = 0.0;
        for &i in &self.lt.top {
            s += sim.force_on(i).0.y;
        }
        let mut sb = 0.0;
        for &i in &self.lt.bottom {
            sb += sim.force_on(i).0.y;
        }
        let dy_top = y_of(sim, self.lt.top[0]) - self.y0_top;
        let dy_bottom = y_of(sim, self.lt.bottom[0]) - self.y0_bottom;
        let strain = -self.sign * (dy_top - dy_bottom) / self.lt.height;
        (strain, self.sign * s / self.lt.area, -self.sign * sb / self.lt.area)
    }

    /// The mean of the two reactions.
    fn stress(top: f64, bottom: f64) -> f64 {
        0.5 * (top + bottom)
    }

    /// One curve row.
    fn measure(&self, sim: &Simulation, bonds_initial: usize) -> CurveRow {
        let b = &sim.bodies;
        let (strain, stress_top, stress_bottom) = self.platens(sim);
        let mut ke = 0.0;
        for &i in &self.specimen {
            ke += 0.5 * b.mass[i] * b.vel[i].squared_norm() + 0.5 * b.inertia[i] * b.ang_vel[i].squared_norm();
        }
        let ix = &sim.interactions;
        let (mut elastic, mut real, mut intact, mut fsum) = (0.0, 0usize, 0usize, 0.0);
        for k in 0..ix.len() {
            if !ix.real[k] {
                continue;
            }
            real += 1;
            if !ix.cohesion_broken[k] {
                intact += 1;
            }
            elastic += 0.5 * ix.normal_force[k].squared_norm() / ix.kn[k];
            if ix.ks[k] > 0.0 {
                elastic += 0.5 * ix.shear_force[k].squared_norm() / ix.ks[k];
            }
            fsum += (ix.normal_force[k] + ix.shear_force[k]).norm();
        }
        let mut usum = 0.0;
        for &i in &self.free {
            usum += (b.force[i] + b.mass[i] * self.gravity).norm();
        }
        let mut unbalanced = 0.0;
        if real > 0 && !self.free.is_empty() && fsum > 0.0 {
            unbalanced = (usum / self.free.len() as f64) / (fsum / real as f64);
        }
        CurveRow {
            step: sim.iter(),
            time: sim.iter() as f64 * sim.settings.dt,
            strain,
            stress: Probe::stress(stress_top, stress_bottom),
            stress_top,
            stress_bottom,
            // Over all bodies, walls included (spec 6.4).
            coordination: 2.0 * real as f64 / (b.len() + sim.walls.len()) as f64,
            bonds_intact: intact as u64,
            bonds_broken: bonds_initial as i64 - intact as i64,
            kinetic_energy: ke,
            elastic_energy: elastic,
            unbalanced_force: unbalanced,
        }
    }
}

/// The y coordinate of a platen body: a sphere's centre or a wall's plane.
fn y_of(sim: &Simulation, id: usize) -> f64 {
    if sim.walls.is_wall(id) {
        sim.walls.pos[id - sim.walls.first].y
    } else {
        sim.bodies.pos[id].y
    }
}

/// The largest stress seen at any step.
fn track(peak: &mut Peak, probe: &Probe, sim: &Simulation) {
    let (strain, top, bottom) = probe.platens(sim);
    let stress = Probe::stress(top, bottom);
    if stress > peak.stress {
        *peak = Peak { step: sim.iter(), strain, stress };
    }
}

/// Cohesive interactions: (id1, id2) -> (contact point, normal).
fn bond_state(sim: &Simulation) -> BTreeMap<(u32, u32), (Vec3, Vec3)> {
    let ix = &sim.interactions;
    (0..ix.len())
        .filter(|&k| ix.is_bond(k))
        .map(|k| ((ix.id1[k], ix.id2[k]), (ix.contact_point[k], ix.normal[k])))
        .collect()
}

#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct Snapshot {
    pos: Vec<Vec3>,
    contacts: Vec<(u32, u32, Vec3, f64, bool)>,
}

fn snapshot(sim: &Simulation) -> Snapshot {
    let ix = &sim.interactions;
    Snapshot {
        pos: sim.bodies.pos.clone(),
        contacts: (0..ix.len())
            .filter(|&k| ix.real[k])
            .map(|k| {
                (
                    ix.id1[k],
                    ix.id2[k],
                    ix.contact_point[k],
                    ix.normal_force[k].dot(ix.normal[k]),
                    !ix.cohesion_broken[k],
                )
            })
            .collect(),
    }
}

fn write_snapshot(dir: &Path, label: &str, s: &Snapshot, start: &[Vec3], radius: &[f64]) -> Result<(), DemparError> {
    let d = dir.join("snapshots").join(label);
    crate::fsutil::create_dir_all(&d)?;
    let mut b = String::from("id,x,y,z,radius,dx,dy,dz\n");
    for (i, p) in s.pos.iter().enumerate() {
        let u = *p - start[i];
        let v = [p.x, p.y, p.z, radius[i], u.x, u.y, u.z].map(repr);
        let _ = writeln!(b, "{i},{}", v.join(","));
    }
    write_atomic(&d.join("bodies.csv"), b.as_bytes())?;
    let mut c = String::from("id1,id2,cpx,cpy,cpz,fn,cohesive\n");
    for (a, bb, cp, f, coh) in &s.contacts {
        let v = [cp.x, cp.y, cp.z, *f].map(repr);
        let _ = writeln!(c, "{a},{bb},{},{}", v.join(","), *coh as u8);
    }
    write_atomic(&d.join("contacts.csv"), c.as_bytes())
}

/// Runs the loading test of `case` in our engine, writing its files into `dir`.
pub fn run_rust(
    case: &ResolvedCase,
    lt: &ResolvedLoading,
    dir: &Path,
    opts: &RunOptions,
) -> Result<LoadMeta, DemparError> {
    let mut sim = build::build(case);
    sim.set_threads(opts.threads).map_err(|e| DemparError::Engine(format!("--threads {}: {e}", opts.threads)))?;
    // A loading run records no orientation, and without the moment law nothing else reads them.
    sim.settings.integrate_orientations = false;
    let probe = Probe::new(lt, &sim, Vec3::from_array(case.gravity));
    let start_pos = sim.bodies.pos.clone();
    let mut run = Recorder::new(lt, dir, opts);
    let t0 = Instant::now();
    // The checkpoints' digest, computed when one is first saved (it hashes our binary).
    let mut digest = None;
    let (snap_start, mut snap_peak, mut best_record);
    // From the checkpoint of a stopped attempt, straight to the next steps; else the bonding step.
    let mut resumed = match checkpoint::resume::<Snapshot>(dir, case, &mut sim, !opts.quiet)? {
        Some(r) => {
            (run.curve, run.events, run.bonds_initial, run.peak) = (r.curve, r.events, r.bonds_initial, r.peak);
            (run.elapsed_before, run.resumed) = (r.elapsed_s, r.resumed);
            run.resumed.push(sim.iter());
            (snap_start, snap_peak, best_record) = (r.snap_start, r.snap_peak, r.best_record);
            true
        }
        None => {
            build::bonding_step(case, &mut sim)?;
            track(&mut run.peak, &probe, &sim);
            snap_start = snapshot(&sim);
            (snap_peak, best_record) = (snap_start.clone(), f64::NEG_INFINITY);
            false
        }
    };
    let mut previous = bond_state(&sim);
    if !resumed {
        run.bonds_initial = previous.len();
    }
    let mut last_checkpoint = Instant::now();
    // The bonding step is recorded, then every record_interval-th step and the last.
    let stop = loop {
        if std::mem::take(&mut resumed) {
            // The checkpoint was made after this step's record.
            let next = ((sim.iter() / lt.record_interval + 1) * lt.record_interval).min(case.steps);
            let peak = &mut run.peak;
            sim.run_observed(next - sim.iter(), |s| track(peak, &probe, s));
            continue;
        }
        if let Some(blow) = dempar_engine::stability::check_blow_up(&sim) {
            // Keep what was recorded, marked incomplete, and stop with the place it broke.
            run.write_curves()?;
            run.write_meta(&sim, t0, StopReason::Unstable, Some(blow.to_string()))?;
            return Err(DemparError::Unstable(format!(
                "{}: our engine went {blow}; the results so far are in {} (marked incomplete)",
                case.name,
                dir.display()
            )));
        }
        if let Err(e) = crate::interrupt::check("our engine ran the loading test") {
            run.write_curves()?;
            run.write_meta(&sim, t0, StopReason::Interrupted, Some(e.to_string()))?;
            return Err(e);
        }
        let row = probe.measure(&sim, run.bonds_initial);
        run.curve.push_str(&row.to_csv());
        let now = bond_state(&sim);
        log_breaks(&sim, &previous, &now, &mut run.events);
        previous = now;
        if row.stress > best_record {
            best_record = row.stress;
            snap_peak = snapshot(&sim);
        }
        run.progress(&row, t0);
        if let Some(stop) = run.stop_reason(&row) {
            break stop;
        }
        if sim.iter() >= case.steps {
            break StopReason::MaxSteps;
        }
        if opts.checkpoint_every.is_some_and(|every| last_checkpoint.elapsed() >= every) {
            let t = Instant::now();
            let recorded = checkpoint::Recorded {
                curve: run.curve.clone(),
                events: run.events.clone(),
                bonds_initial: run.bonds_initial,
                peak: run.peak,
                best_record,
                snap_start: snap_start.clone(),
                snap_peak: snap_peak.clone(),
                elapsed_s: run.elapsed(t0),
                resumed: run.resumed.clone(),
            };
            if digest.is_none() {
                digest = Some(checkpoint::digest(case)?);
            }
            checkpoint::save(dir, digest.as_deref().unwrap(), &sim, &recorded)?;
            last_checkpoint = Instant::now();
            if !opts.quiet {
                eprintln!("checkpoint: step {}, saved in {:.2} s", sim.iter(), t.elapsed().as_secs_f64());
            }
        }
        if opts.as_yade_resumed_at.contains(&sim.iter()) {
            sim.reload_as_yade();
        }
        let next = ((sim.iter() / lt.record_interval + 1) * lt.record_interval).min(case.steps);
        let peak = &mut run.peak;
        sim.run_observed(next - sim.iter(), |s| track(peak, &probe, s));
    };
    run.write_curves()?;
    let radius = &sim.bodies.radius;
    write_snapshot(dir, "start", &snap_start, &start_pos, radius)?;
    write_snapshot(dir, "peak", &snap_peak, &start_pos, radius)?;
    write_snapshot(dir, "post-peak", &snapshot(&sim), &start_pos, radius)?;
    let meta = run.write_meta(&sim, t0, stop, None)?;
    // Finished: the checkpoint is of no more use.
    let _ = std::fs::remove_dir_all(dir.join("checkpoint"));
    if !opts.quiet {
        eprintln!(
            "{}: {} steps in {:.1} s: {:.0} steps/s on {} thread(s)",
            case.name,
            meta.steps,
            meta.wall_s,
            meta.steps as f64 / meta.wall_s.max(1e-9),
            meta.threads
        );
    }
    Ok(meta)
}

/// What a loading run has written so far, and its stop criteria.
struct Recorder<'a> {
    lt: &'a ResolvedLoading,
    dir: &'a Path,
    quiet: bool,
    progress_every: std::time::Duration,
    curve: String,
    events: String,
    bonds_initial: usize,
    peak: Peak,
    last_progress: Instant,
    /// The wall time of the earlier attempts' kept work, and the steps they resumed at.
    elapsed_before: f64,
    resumed: Vec<u64>,
}

impl<'a> Recorder<'a> {
    fn new(lt: &'a ResolvedLoading, dir: &'a Path, opts: &RunOptions) -> Self {
        Recorder {
            lt,
            dir,
            quiet: opts.quiet,
            progress_every: opts.progress_every,
            curve: format!("{CURVE_HEADER}\n"),
            events: format!("{EVENTS_HEADER}\n"),
            bonds_initial: 0,
            peak: Peak::default(),
            last_progress: Instant::now(),
            elapsed_before: 0.0,
            resumed: Vec::new(),
        }
    }

    /// The run's wall time so far, earlier attempts included.
    fn elapsed(&self, t0: Instant) -> f64 {
        self.elapsed_before + t0.elapsed().as_secs_f64()
    }

    /// Past the peak: some bonds broken (so not a start-up oscillation) and the stress fallen
    /// below its fraction of the peak; or the strain limit.
    fn stop_reason(&self, row: &CurveRow) -> Option<StopReason> {
        let p = &self.peak;
        if p.stress > 0.0
            && row.bonds_broken > 0
            && row.step > p.step
            && row.stress < self.lt.post_peak_fraction * p.stress
        {
            Some(StopReason::PostPeak)
        } else if row.strain >= self.lt.max_strain {
            Some(StopReason::MaxStrain)
        } else {
            None
        }
    }

    /// A progress line every 2 s: the remaining time is bounded by the strain still to go to
    /// the strain limit (a run past its peak stops sooner).
    fn progress(&mut self, row: &CurveRow, t0: Instant) {
        if self.quiet || self.last_progress.elapsed() <= self.progress_every {
            return;
        }
        self.last_progress = Instant::now();
        let el = self.elapsed(t0);
        let eta = if row.strain > 0.0 { el * (self.lt.max_strain / row.strain - 1.0).max(0.0) } else { f64::NAN };
        eprintln!(
            "progress: step {} strain {:.4e} stress {:.4e} Pa (peak so far {:.4e}) elapsed {el:.0} s remaining <= {eta:.0} s",
            row.step, row.strain, row.stress, self.peak.stress
        );
    }

    fn write_curves(&self) -> Result<(), DemparError> {
        write_atomic(&self.dir.join("curve.csv"), self.curve.as_bytes())?;
        write_atomic(&self.dir.join("events.csv"), self.events.as_bytes())
    }

    /// Our engine's meta.json for a run that has reached `sim`.
    fn write_meta(
        &self,
        sim: &Simulation,
        t0: Instant,
        stop: StopReason,
        detail: Option<String>,
    ) -> Result<LoadMeta, DemparError> {
        let meta = LoadMeta {
            engine: "rust".into(),
            engine_version: format!("dempar-engine {}", crate::ENGINE_VERSION),
            threads: sim.threads() as u32,
            dt: sim.settings.dt,
            spheres: sim.bodies.len(),
            bonds_initial: self.bonds_initial,
            steps: sim.iter(),
            wall_s: self.elapsed(t0),
            stop_reason: stop,
            peak: self.peak,
            complete: detail.is_none(),
            detail,
            resumed: self.resumed.clone(),
        };
        write_atomic(&self.dir.join("meta.json"), serde_json::to_string_pretty(&meta).unwrap().as_bytes())?;
        Ok(meta)
    }
}

/// Appends to `events` each bond of `previous` that is not in `now`: in shear if the pair is
/// still in contact (cohesion lost at the Mohr-Coulomb cap), else in tension (erased).
fn log_breaks(
    sim: &Simulation,
    previous: &BTreeMap<(u32, u32), (Vec3, Vec3)>,
    now: &BTreeMap<(u32, u32), (Vec3, Vec3)>,
    events: &mut String,
) {
    for (pair, (cp0, n0)) in previous {
        if now.contains_key(pair) {
            continue;
        }
        let slot = sim.interactions.find(pair.0, pair.1).filter(|&k| sim.interactions.real[k]);
        let (mode, cp, n) = match slot {
            Some(k) => ("shear", sim.interactions.contact_point[k], sim.interactions.normal[k]),
            None => ("tension", *cp0, *n0),
        };
        let v = [cp.x, cp.y, cp.z, n.x, n.y, n.z].map(repr);
        let _ = writeln!(events, "{},{},{},{},{mode}", sim.iter(), pair.0, pair.1, v.join(","));
    }
}
