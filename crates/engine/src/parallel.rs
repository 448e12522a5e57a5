//! Splitting a step's work into ranges and running them side by side on a `Team` (one after
//! another on this thread when none is installed).

use crate::team::Team;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Runs `f` on each part, on the `Team` installed on this thread (a step on several threads
/// runs inside `Simulation::with_team`), or else one part after another on this thread. On a
/// team the last part runs on this thread, which starts at once and finds its caches warm from
/// the serial work before. (The last range of slots also holds most potential pairs: measured
/// here, this order balances the parts, the other order left the other thread 20% behind.)
/// Returns when each part finished, in seconds from the start, and which threads ran a part
/// (bit i: thread i; a free thread may take a part meant for another, so this is what ran, not
/// what was asked).
pub fn run_parts<T: Send>(mut parts: Vec<T>, f: impl Fn(T) + Sync) -> (Vec<f64>, u64) {
    let start = std::time::Instant::now();
    let n = parts.len();
    let finished: Vec<AtomicU64> = (0..n).map(|_| AtomicU64::new(0)).collect();
    let workers = AtomicU64::new(0);
    let done = |i: usize, thread: usize| {
        finished[i].store(start.elapsed().as_secs_f64().to_bits(), Ordering::Relaxed);
        workers.fetch_or(1u64 << thread.min(63), Ordering::Relaxed);
    };
    Team::with_current(|team| match team {
        Some(team) => {
            let slots: Vec<Mutex<Option<T>>> = parts.drain(..).map(|p| Mutex::new(Some(p))).collect();
            team.fork(n, &|i| {
                let p = lock(&slots[i]).take();
                if let Some(p) = p {
                    f(p);
                    done(i, crate::team::thread_index());
                }
            });
        }
        None => {
            for (i, p) in parts.drain(..).enumerate() {
                f(p);
                done(i, 0);
            }
        }
    });
    let finished = finished.into_iter().map(|t| f64::from_bits(t.into_inner())).collect();
    (finished, workers.into_inner())
}

/// `a` and `b` side by side on the installed `Team` (`b` on this thread), or else one after
/// the other here.
pub fn join<A: FnOnce() -> RA + Send, B: FnOnce() -> RB + Send, RA: Send, RB: Send>(a: A, b: B) -> (RA, RB) {
    Team::with_current(|team| match team {
        Some(team) => {
            let (a, b) = (Mutex::new(Some(a)), Mutex::new(Some(b)));
            let (ra, rb) = (Mutex::new(None), Mutex::new(None));
            team.fork(2, &|i| {
                if i == 0 {
                    let a = lock(&a).take();
                    *lock(&ra) = a.map(|a| a());
                } else {
                    let b = lock(&b).take();
                    *lock(&rb) = b.map(|b| b());
                }
            });
            (take(ra), take(rb))
        }
        None => (a(), b()),
    })
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn take<R>(m: Mutex<Option<R>>) -> R {
    m.into_inner().unwrap_or_else(|e| e.into_inner()).expect("each part ran")
}

/// Splits `whole` into `parts` ranges; `cut(rest, i)` says where to cut `rest` when `i + 1`
/// parts are still to be made of it.
pub fn split_where<T>(
    whole: T,
    parts: usize,
    split: impl Fn(T, usize) -> (T, T),
    cut: impl Fn(&T, usize) -> usize,
) -> Vec<T> {
    let mut out = Vec::with_capacity(parts);
    let mut rest = whole;
    for i in (1..parts.max(1)).rev() {
        let mid = cut(&rest, i);
        let (a, b) = split(rest, mid);
        out.push(a);
        rest = b;
    }
    out.push(rest);
    out
}

/// Splits `whole` at the ascending positions `cuts` (one part more than cuts).
pub fn split_at_cuts<T>(whole: T, cuts: &[usize], split: impl Fn(T, usize) -> (T, T)) -> Vec<T> {
    let parts = cuts.len() + 1;
    split_where(whole, parts, split, |_, i| {
        let part = parts - 1 - i;
        cuts[part] - if part > 0 { cuts[part - 1] } else { 0 }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Without a team the parts run on this thread, one after another, and it says so.
    #[test]
    fn run_parts_says_which_threads_ran() {
        let (finished, workers) =
            run_parts(vec![0u64, 50], |ms| std::thread::sleep(std::time::Duration::from_millis(ms)));
        assert_eq!(finished.len(), 2);
        assert!(finished[0] < finished[1] && finished[1] >= 0.05, "in order, here: {finished:?}");
        assert_eq!(workers, 0b1, "no team: this thread alone");
        assert_eq!(join(|| 1, || 2), (1, 2));
    }

    /// On a team of two both threads run a part when the calling thread is kept busy with its
    /// own (the last) part, and `join` gives both results, `b`'s from this thread.
    #[test]
    fn run_parts_and_join_on_a_team() {
        let team = Team::new(2).unwrap();
        let (finished, workers) =
            team.install(|| run_parts(vec![0u64, 50], |ms| std::thread::sleep(std::time::Duration::from_millis(ms))));
        assert!(finished[1] >= 0.05 && finished[0] < finished[1], "{finished:?}");
        assert_eq!(workers, 0b11);
        let here = std::thread::current().id();
        let id_after = |ms| {
            std::thread::sleep(std::time::Duration::from_millis(ms));
            std::thread::current().id()
        };
        let (a, b) = team.install(|| join(|| id_after(0), || id_after(50)));
        assert_eq!(b, here);
        assert_ne!(a, here, "the worker took `a` while this thread ran `b`");
    }

    #[test]
    fn splits_at_the_cuts() {
        let v: Vec<u32> = (0..10).collect();
        let parts = split_at_cuts(&v[..], &[3, 7], |s, m| s.split_at(m));
        assert_eq!(parts, vec![&v[..3], &v[3..7], &v[7..]]);
        assert_eq!(split_at_cuts(&v[..], &[], |s, m| s.split_at(m)), vec![&v[..]]);
        assert_eq!(split_at_cuts(&v[..], &[0, 10], |s, m| s.split_at(m)), vec![&v[..0], &v[..], &v[10..]]);
    }
}
