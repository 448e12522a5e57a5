//! A team of threads kept spinning between a step's parallel regions.
//!
//! A step on several threads forks and joins up to four times (the collider's boxes and sorts,
//! the contact pass, the bodies' pass), with serial work between. In a rayon pool each fork
//! costs 3-5 µs while the other thread is still spinning and 12-17 µs once it has gone to sleep
//! (a gap of 50 µs or more between regions; measured on this 2-core VM, 2026-12-25, with a
//! probe of `run_parts` around spinning parts): 5-10% of a 0.3 ms step. Here each worker spins
//! on a counter for `SPIN` after its last part, so that a fork costs a cache line's round trip,
//! and then parks, so that an idle simulation costs no CPU.

use std::any::Any;
use std::cell::Cell;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long a worker spins for the next part before it parks: longer than the serial work
/// between two regions of a step (the collider's, at most tens of µs), short enough that the
/// records between runs of steps find it parked.
const SPIN: Duration = Duration::from_micros(200);

/// One fork: `run(i)` for each part i, taken from `next` by whoever is free.
struct Job<'a> {
    run: &'a (dyn Fn(usize) + Sync),
    parts: usize,
    next: AtomicUsize,
    /// Workers that have not yet let go of this job (each reads it once woken).
    holding: AtomicUsize,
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

struct Shared {
    /// Counts the forks: a worker that sees it change takes `job`.
    epoch: AtomicU64,
    job: AtomicPtr<Job<'static>>,
    /// Per worker: parked or about to park (the caller then unparks it).
    sleeping: Vec<AtomicBool>,
    stop: AtomicBool,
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
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            sleeping: (0..n).map(|_| AtomicBool::new(false)).collect(),
            stop: AtomicBool::new(false),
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
    /// whichever thread is free; returns once every worker has let go of the job. A panic in a
    /// part is raised here after that.
    pub(crate) fn fork(&self, parts: usize, run: &(dyn Fn(usize) + Sync)) {
        if parts == 0 {
            return;
        }
        if parts == 1 || self.workers.is_empty() {
            (0..parts).rev().for_each(run);
            return;
        }
        let job = Job {
            run,
            parts: parts - 1,
            next: AtomicUsize::new(0),
            holding: AtomicUsize::new(self.workers.len()),
            panic: Mutex::new(None),
        };
        // Waits for the workers even when this thread's part panics: they read `job`.
        struct Join<'a, 'j>(&'a Job<'j>);
        impl Drop for Join<'_, '_> {
            fn drop(&mut self) {
                while self.0.holding.load(Ordering::Acquire) != 0 {
                    std::hint::spin_loop();
                }
            }
        }
        let sh = &*self.shared;
        // SAFETY: the workers only read `job` between taking it and releasing `holding`, and
        // `Join` does not let this frame go before every worker has released it.
        let erased = (&job as *const Job<'_>).cast::<Job<'static>>().cast_mut();
        sh.job.store(erased, Ordering::Relaxed);
        sh.epoch.fetch_add(1, Ordering::SeqCst);
        for (w, (t, _)) in self.workers.iter().enumerate() {
            if sh.sleeping[w].load(Ordering::SeqCst) {
                t.unpark();
            }
        }
        {
            let _join = Join(&job);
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

fn worker(sh: &Shared, w: usize) {
    INDEX.with(|i| i.set(w + 1));
    let mut seen = 0u64;
    loop {
        let since = Instant::now();
        let mut spins = 0u32;
        loop {
            let e = sh.epoch.load(Ordering::Acquire);
            if e != seen {
                seen = e;
                break;
            }
            if sh.stop.load(Ordering::Relaxed) {
                return;
            }
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(256) || since.elapsed() < SPIN {
                std::hint::spin_loop();
                continue;
            }
            // Park unless a fork came meanwhile: either the caller sees `sleeping` and unparks,
            // or this thread sees the new epoch (both sequentially consistent).
            sh.sleeping[w].store(true, Ordering::SeqCst);
            while sh.epoch.load(Ordering::SeqCst) == seen && !sh.stop.load(Ordering::SeqCst) {
                std::thread::park();
            }
            sh.sleeping[w].store(false, Ordering::SeqCst);
        }
        // SAFETY: the caller published the job before the epoch and keeps it alive until
        // `holding` is released below.
        let job = unsafe { &*sh.job.load(Ordering::Acquire) };
        job.work();
        job.holding.fetch_sub(1, Ordering::Release);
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
