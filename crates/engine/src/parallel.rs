//! Splitting a step's work into ranges and running them on the current rayon pool.

/// Runs `f` on each part, in the current thread pool: the last part on this thread, which starts
/// at once and finds its caches warm from the serial work before. (The last range of slots also
/// holds most potential pairs: measured here, this order balances the parts, the other order left
/// the spawned thread 20% behind.)
pub fn run_parts<T: Send>(mut parts: Vec<T>, f: impl Fn(T) + Sync) {
    let last = parts.pop();
    let f = &f;
    rayon::scope(|s| {
        for p in parts {
            s.spawn(move |_| f(p));
        }
        if let Some(p) = last {
            f(p);
        }
    });
}

/// Splits `whole` into `parts` ranges of nearly equal length.
pub fn split_evenly<T>(
    whole: T,
    parts: usize,
    split: impl Fn(T, usize) -> (T, T),
    len: impl Fn(&T) -> usize,
) -> Vec<T> {
    split_where(whole, parts, split, |rest, i| len(rest) / (i + 1))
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
