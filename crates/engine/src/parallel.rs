//! Splitting a step's work into ranges and running them on the current rayon pool.

/// Runs `f` on each part, in the current thread pool: the last part on this thread, which starts
/// at once and finds its caches warm from the serial work before. (The last range of slots also
/// holds most potential pairs: measured here, this order balances the parts, the other order left
/// the spawned thread 20% behind.) Returns when each part finished, in seconds from the start,
/// and which of the pool's threads ran a part (bit i: thread i; rayon may run a spawned part on
/// the calling thread, so this is what ran, not what was asked).
pub fn run_parts<T: Send>(mut parts: Vec<T>, f: impl Fn(T) + Sync) -> (Vec<f64>, u64) {
    let start = std::time::Instant::now();
    let finished: Vec<std::sync::Mutex<f64>> = parts.iter().map(|_| std::sync::Mutex::new(0.0)).collect();
    let workers = std::sync::atomic::AtomicU64::new(0);
    let last = parts.pop();
    let (f, finished_ref, workers_ref) = (&f, &finished, &workers);
    let done = move |i: usize| {
        *finished_ref[i].lock().unwrap_or_else(|e| e.into_inner()) = start.elapsed().as_secs_f64();
        let bit = rayon::current_thread_index().map_or(0, |t| 1u64 << t.min(63));
        workers_ref.fetch_or(bit, std::sync::atomic::Ordering::Relaxed);
    };
    let n = parts.len();
    rayon::scope(|s| {
        for (i, p) in parts.into_iter().enumerate() {
            s.spawn(move |_| {
                f(p);
                done(i);
            });
        }
        if let Some(p) = last {
            f(p);
            done(n);
        }
    });
    let finished = finished.into_iter().map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner())).collect();
    (finished, workers.into_inner())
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

    /// Both threads of a two-thread pool run a part when the calling thread is kept busy with
    /// its own (the last) part; one part runs on one thread.
    #[test]
    fn run_parts_says_which_threads_ran() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let (finished, workers) =
            pool.install(|| run_parts(vec![0u64, 50], |ms| std::thread::sleep(std::time::Duration::from_millis(ms))));
        assert_eq!(finished.len(), 2);
        assert_eq!(workers, 0b11);
        let (_, alone) = pool.install(|| run_parts(vec![0u64], |_| {}));
        assert_eq!(alone.count_ones(), 1);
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
