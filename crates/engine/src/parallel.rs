//! Splitting a step's work into ranges and running them on the current rayon pool.

/// Runs `f` on each part, in the current thread pool: the last part on this thread, which starts
/// at once and finds its caches warm from the serial work before. (The last range of slots also
/// holds most potential pairs: measured here, this order balances the parts, the other order left
/// the spawned thread 20% behind.) Returns when each part finished, in seconds from the start.
pub fn run_parts<T: Send>(mut parts: Vec<T>, f: impl Fn(T) + Sync) -> Vec<f64> {
    let start = std::time::Instant::now();
    let finished: Vec<std::sync::Mutex<f64>> = parts.iter().map(|_| std::sync::Mutex::new(0.0)).collect();
    let last = parts.pop();
    let (f, finished_ref) = (&f, &finished);
    let done = move |i: usize| {
        *finished_ref[i].lock().unwrap_or_else(|e| e.into_inner()) = start.elapsed().as_secs_f64();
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
    finished.into_iter().map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner())).collect()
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

    #[test]
    fn splits_at_the_cuts() {
        let v: Vec<u32> = (0..10).collect();
        let parts = split_at_cuts(&v[..], &[3, 7], |s, m| s.split_at(m));
        assert_eq!(parts, vec![&v[..3], &v[3..7], &v[7..]]);
        assert_eq!(split_at_cuts(&v[..], &[], |s, m| s.split_at(m)), vec![&v[..]]);
        assert_eq!(split_at_cuts(&v[..], &[0, 10], |s, m| s.split_at(m)), vec![&v[..0], &v[..], &v[10..]]);
    }
}
