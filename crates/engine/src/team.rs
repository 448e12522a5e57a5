//! A team of threads kept spinning between a step's parallel regions.
//!
//! A step on several threads forks and joins up to four times (the collider's boxes and sorts,
//! the contact pass, the bodies' pass), with serial work between. In a rayon pool each fork
//! costs 3-5 µs while the other thread is still spinning and 12-17 µs once it has gone to sleep
//! (a gap of 50 µs or more between regions; measured on this 2-core VM, 2026-12-25, with a
//! probe of `run_parts` around spinning parts): 5-10% of a 0.3 ms step. Here each worker spins
//! on the team's state word for `SPIN` after its last part, so that a fork costs a few cache
//! lines' round trips, and then parks, so that an idle simulation costs no CPU.
//!
//! With more threads than cores (three on two, or another process beside), a worker may not be
//! running when a fork comes. The caller then does not wait for it: the parts go to whoever
//! takes them, this thread too, and only a worker that entered the job is waited for (see the
//! state word below). Past `SPIN_ALONE` a waiting thread also yields its core now and then.
//! (A first team waited for every worker to take note of each job: with a process on the other
//! core its steps took twice rayon's.)

use std::any::Any;
use std::cell::Cell;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long a worker waits for the next part before it parks: longer than the serial work
/// between two regions of a step (the collider's, at most tens of µs), short enough that the
/// records between runs of steps find it parked.
const SPIN: Duration = Duration::from_micros(200);

/// How long the calling thread waits for the workers in a job before it parks: a worker still
/// in a part this long past the caller's own is not running (more threads than cores), and the
/// core is better given to it or to whatever else waits.
const CALLER_SPIN: Duration = Duration::from_micros(200);

/// How long a waiting thread spins before it yields its core at every 64th round: with more
/// threads than cores (three on two, or other processes), the thread it waits for may need
/// that core.
const SPIN_ALONE: Duration = Duration::from_micros(20);

/// Waiting by rounds: a spin, and every 64th round past `SPIN_ALONE` a yield. Returns how long
/// it has waited, read every 64th round (zero between).
struct Wait {
    since: Instant,
    rounds: u32,
}

impl Wait {
    fn new() -> Wait {
        Wait { since: Instant::now(), rounds: 0 }
    }

    fn round(&mut self) -> Duration {
        self.rounds = self.rounds.wrapping_add(1);
        if !self.rounds.is_multiple_of(64) {
            std::hint::spin_loop();
            return Duration::ZERO;
        }
        let waited = self.since.elapsed();
        if waited >= SPIN_ALONE {
            std::thread::yield_now();
        }
        waited
    }
}

/// One fork: `run(i)` for each part i, taken from `next` by whoever is free.
struct Job<'a> {
    run: &'a (dyn Fn(usize) + Sync),
    parts: usize,
    next: AtomicUsize,
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

impl Job<'_> {
    /// Runs parts until none is left (the caller's first part is the last one, taken before).
    fn work(&self) {
        loop {
            let i = self.next.fetch_add(1, Ordering::Relaxed);
            if i >= self.parts {
                return;
            }
            if let Err(p) = catch_unwind(AssertUnwindSafe(|| (self.run)(i))) {
                self.panic.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(p);
            }
        }
    }
}

// The team's state, one word: the fork's number (from bit 17), whether its job still takes
// workers (`OPEN`), and how many workers are in it (the low 16 bits). A worker enters a job by
// one compare-and-swap on the word as it read it, so it enters only the fork it saw, and only
// while that is open; the caller closes the job once every part is taken and then waits for
// the workers in it alone. A worker that was not running meanwhile (more threads than cores)
// is never waited for: the caller has run its parts (as rayon's join runs a job nobody stole).
const IN_JOB: u64 = (1 << 16) - 1;
const OPEN: u64 = 1 << 16;
const FORK: u64 = 1 << 17;

fn fork_of(state: u64) -> u64 {
    state / FORK
}

struct Shared {
    state: AtomicU64,
    /// The open fork's job (valid while a worker is in it: the caller waits for them).
    job: AtomicPtr<Job<'static>>,
    /// Per worker: parked or about to park (the caller then unparks it).
    sleeping: Vec<AtomicBool>,
    stop: AtomicBool,
    /// The calling thread, parked while it waits for the workers in a job.
    caller_sleeping: AtomicBool,
    caller: Mutex<Option<Thread>>,
}

/// `threads - 1` workers and the calling thread, which runs a part of each fork itself.
pub struct Team {
    shared: Arc<Shared>,
    workers: Vec<(Thread, JoinHandle<()>)>,
}

thread_local! {
    /// The team that this thread's `run_parts` forks to (set by `Team::install`).
    static CURRENT: Cell<*const Team> = const { Cell::new(std::ptr::null()) };
    /// 0 on a calling thread, w + 1 on worker w.
    static INDEX: Cell<usize> = const { Cell::new(0) };
}

/// This thread's place in its team: 0 for the calling thread, 1.. for the workers.
pub(crate) fn thread_index() -> usize {
    INDEX.with(|i| i.get())
}

impl Team {
    pub fn new(threads: usize) -> std::io::Result<Team> {
        let n = threads.saturating_sub(1);
        assert!((n as u64) < IN_JOB, "{threads} threads: more than a team counts");
        let shared = Arc::new(Shared {
            state: AtomicU64::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            sleeping: (0..n).map(|_| AtomicBool::new(false)).collect(),
            stop: AtomicBool::new(false),
            caller_sleeping: AtomicBool::new(false),
            caller: Mutex::new(None),
        });
        // Built as it goes: should a spawn fail, dropping it stops the workers started.
        let mut team = Team { shared, workers: Vec::with_capacity(n) };
        for w in 0..n {
            let sh = Arc::clone(&team.shared);
            let h = std::thread::Builder::new().name(format!("dempar-{}", w + 1)).spawn(move || worker(&sh, w))?;
            team.workers.push((h.thread().clone(), h));
        }
        Ok(team)
    }

    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Runs `f` with this team as the one `run_parts` and `join` fork to on this thread.
    pub fn install<R>(&self, f: impl FnOnce() -> R) -> R {
        struct Restore(*const Team);
        impl Drop for Restore {
            fn drop(&mut self) {
                CURRENT.with(|c| c.set(self.0));
            }
        }
        let _restore = Restore(CURRENT.with(|c| c.replace(self)));
        f()
    }

    /// The team installed on this thread, if any.
    pub(crate) fn with_current<R>(f: impl FnOnce(Option<&Team>) -> R) -> R {
        let p = CURRENT.with(|c| c.get());
        // SAFETY: `install` keeps the team borrowed while the pointer is set.
        f(unsafe { p.as_ref() })
    }

    /// Runs `run(i)` for i in 0..parts, part `parts - 1` on this thread first, the others on
    /// whichever thread is free (this one too); returns once every part has run and no worker
    /// is in the job. A panic in a part is raised here after that.
    pub(crate) fn fork(&self, parts: usize, run: &(dyn Fn(usize) + Sync)) {
        if parts == 0 {
            return;
        }
        if parts == 1 || self.workers.is_empty() {
            (0..parts).rev().for_each(run);
            return;
        }
        let job = Job { run, parts: parts - 1, next: AtomicUsize::new(0), panic: Mutex::new(None) };
        // Closes the job and waits for the workers in it, also when this thread's part panics.
        struct Join<'a>(&'a Shared);
        impl Drop for Join<'_> {
            fn drop(&mut self) {
                let sh = self.0;
                let in_job = || sh.state.load(Ordering::SeqCst) & IN_JOB != 0;
                if sh.state.fetch_and(!OPEN, Ordering::SeqCst) & IN_JOB == 0 {
                    return;
                }
                let mut wait = Wait::new();
                while in_job() {
                    if wait.round() < CALLER_SPIN {
                        continue;
                    }
                    // Park; the last worker to leave unparks (`worker`).
                    *sh.caller.lock().unwrap_or_else(|e| e.into_inner()) = Some(std::thread::current());
                    sh.caller_sleeping.store(true, Ordering::SeqCst);
                    while in_job() {
                        std::thread::park();
                    }
                    sh.caller_sleeping.store(false, Ordering::SeqCst);
                }
            }
        }
        let sh = &*self.shared;
        // SAFETY: a worker reads `job` only while it is in it, and `Join` does not let this
        // frame go while one is.
        let erased = (&job as *const Job<'_>).cast::<Job<'static>>().cast_mut();
        sh.job.store(erased, Ordering::Relaxed);
        // The last fork is closed and empty (its `Join`): no worker writes the word meanwhile.
        let next = ((fork_of(sh.state.load(Ordering::Relaxed)) + 1) * FORK) | OPEN;
        sh.state.store(next, Ordering::SeqCst);
        for (w, (t, _)) in self.workers.iter().enumerate() {
            if sh.sleeping[w].load(Ordering::SeqCst) {
                t.unpark();
            }
        }
        {
            let _join = Join(sh);
            if let Err(p) = catch_unwind(AssertUnwindSafe(|| run(parts - 1))) {
                job.panic.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(p);
            }
            job.work();
        }
        if let Some(p) = job.panic.into_inner().unwrap_or_else(|e| e.into_inner()) {
            resume_unwind(p);
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for (t, h) in self.workers.drain(..) {
            t.unpark();
            let _ = h.join();
        }
    }
}

/// Enters the open job of fork `seen` (false when it closed or another fork began meanwhile).
fn enter(sh: &Shared, seen: u64) -> bool {
    let mut s = sh.state.load(Ordering::Acquire);
    while fork_of(s) == seen && s & OPEN != 0 {
        match sh.state.compare_exchange_weak(s, s + 1, Ordering::AcqRel, Ordering::Acquire) {
            Ok(_) => return true,
            Err(now) => s = now,
        }
    }
    false
}

fn worker(sh: &Shared, w: usize) {
    INDEX.with(|i| i.set(w + 1));
    let mut seen = 0u64;
    loop {
        let mut wait = Wait::new();
        loop {
            let f = fork_of(sh.state.load(Ordering::Acquire));
            if f != seen {
                seen = f;
                break;
            }
            if sh.stop.load(Ordering::Relaxed) {
                return;
            }
            if wait.round() < SPIN {
                continue;
            }
            // Park unless a fork came meanwhile: either the caller sees `sleeping` and unparks,
            // or this thread sees the new fork (both sequentially consistent).
            sh.sleeping[w].store(true, Ordering::SeqCst);
            while fork_of(sh.state.load(Ordering::SeqCst)) == seen && !sh.stop.load(Ordering::SeqCst) {
                std::thread::park();
            }
            sh.sleeping[w].store(false, Ordering::SeqCst);
        }
        if !enter(sh, seen) {
            continue;
        }
        // SAFETY: the caller published the job before its fork and keeps it alive while this
        // thread is in it (until the count below).
        let job = unsafe { &*sh.job.load(Ordering::Acquire) };
        job.work();
        // (`job` may be gone once left: the flag and the handle are the team's.)
        if sh.state.fetch_sub(1, Ordering::SeqCst) & IN_JOB == 1 && sh.caller_sleeping.load(Ordering::SeqCst) {
            if let Some(t) = sh.caller.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
                t.unpark();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count_parts(team: &Team, parts: usize) -> Vec<usize> {
        let hits: Vec<AtomicUsize> = (0..parts).map(|_| AtomicUsize::new(0)).collect();
        team.fork(parts, &|i| {
            hits[i].fetch_add(1, Ordering::Relaxed);
        });
        hits.into_iter().map(|h| h.into_inner()).collect()
    }

    /// Every part runs once, whatever the count of parts against threads, also after the
    /// workers have parked.
    #[test]
    fn each_part_runs_once() {
        for threads in 1..=3 {
            let team = Team::new(threads).unwrap();
            assert_eq!(team.threads(), threads);
            for parts in 0..=5 {
                assert_eq!(count_parts(&team, parts), vec![1; parts], "{threads} threads, {parts} parts");
            }
            std::thread::sleep(SPIN * 10);
            assert_eq!(count_parts(&team, 4), vec![1; 4]);
        }
    }

    /// A panicking part is raised on the calling thread, once the others are done, and the team
    /// forks again afterwards.
    #[test]
    fn a_panic_in_a_part_reaches_the_caller() {
        let team = Team::new(2).unwrap();
        for bad in [0, 1] {
            let done = AtomicUsize::new(0);
            let r = catch_unwind(AssertUnwindSafe(|| {
                team.fork(2, &|i| {
                    if i == bad {
                        panic!("part {i}");
                    }
                    std::thread::sleep(Duration::from_millis(5));
                    done.fetch_add(1, Ordering::Relaxed);
                })
            }));
            let msg = r.expect_err("the panic").downcast::<String>().expect("panic!'s message");
            assert_eq!(*msg, format!("part {bad}"));
            assert_eq!(done.load(Ordering::Relaxed), 1, "the other part finished first");
        }
        assert_eq!(count_parts(&team, 2), vec![1, 1]);
    }

    /// A worker enters only the fork it saw, only while it is open, and is counted: so a late
    /// worker (one not running while the caller took every part) neither is waited for nor
    /// reads a job that is gone.
    #[test]
    fn a_worker_enters_only_the_open_fork_it_saw() {
        let team = Team::new(1).unwrap();
        let sh = &*team.shared;
        sh.state.store((3 * FORK) | OPEN, Ordering::SeqCst);
        assert!(!enter(sh, 2), "an earlier fork");
        assert!(enter(sh, 3) && enter(sh, 3));
        assert_eq!(sh.state.load(Ordering::SeqCst) & IN_JOB, 2, "both counted");
        sh.state.fetch_and(!OPEN, Ordering::SeqCst);
        assert!(!enter(sh, 3), "closed");
        assert_eq!(sh.state.load(Ordering::SeqCst), (3 * FORK) | 2);
    }

    /// Both threads take a part when the calling thread's own part keeps it busy.
    #[test]
    fn the_worker_takes_a_part() {
        let team = Team::new(2).unwrap();
        let on: Vec<Mutex<Option<std::thread::ThreadId>>> = (0..2).map(|_| Mutex::new(None)).collect();
        team.fork(2, &|i| {
            *on[i].lock().unwrap() = Some(std::thread::current().id());
            if i == 1 {
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        let ids: Vec<_> = on.iter().map(|m| m.lock().unwrap().unwrap()).collect();
        assert_eq!(ids[1], std::thread::current().id());
        assert_ne!(ids[0], ids[1]);
    }
}
