//! The unstable sort of GCC's C++ standard library (`std::sort`, libstdc++), step for step, so
//! that elements that compare equal end in the same order as in YADE's full collider sort
//! (docs/model.md 1.4). Written from the published algorithm, not from its source: introsort with a
//! depth limit of `2 floor(log2 n)`, the median of three (second, middle and last elements)
//! moved to the first place as the pivot, an unguarded Hoare partition, heap sort for a range
//! that reaches the depth limit, ranges of at most 16 left for a final insertion sort (guarded
//! over the first 16 elements, unguarded after them).
//!
//! Only the comparison `less(a, b)` is used, as libstdc++ uses `operator<`; which pairs are
//! compared, and in which order elements move, is what decides ties.

const THRESHOLD: usize = 16;

#[cfg(test)]
thread_local! {
    /// How many ranges reached the depth limit (the heap-sort fallback), for the tests.
    static HEAP_FALLBACKS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Sorts `v` by `less` exactly as libstdc++'s `std::sort(v.begin(), v.end(), less)` does.
pub fn std_sort<T: Copy>(v: &mut [T], less: &impl Fn(&T, &T) -> bool) {
    let n = v.len();
    if n < 2 {
        return;
    }
    let depth = 2 * (usize::BITS - 1 - n.leading_zeros()) as usize;
    introsort_loop(v, 0, n, depth, less);
    final_insertion_sort(v, less);
}

fn introsort_loop<T: Copy>(
    v: &mut [T],
    first: usize,
    mut last: usize,
    mut depth: usize,
    less: &impl Fn(&T, &T) -> bool,
) {
    while last - first > THRESHOLD {
        if depth == 0 {
            #[cfg(test)]
            HEAP_FALLBACKS.with(|c| c.set(c.get() + 1));
            // partial_sort(first, last, last): a heap of the whole range, then sort_heap.
            make_heap(&mut v[first..last], less);
            sort_heap(&mut v[first..last], less);
            return;
        }
        depth -= 1;
        let mid = first + (last - first) / 2;
        move_median_to_first(v, first, first + 1, mid, last - 1, less);
        let cut = unguarded_partition(v, first + 1, last, first, less);
        introsort_loop(v, cut, last, depth, less);
        last = cut;
    }
}

fn move_median_to_first<T: Copy>(
    v: &mut [T],
    result: usize,
    a: usize,
    b: usize,
    c: usize,
    less: &impl Fn(&T, &T) -> bool,
) {
    let pick = if less(&v[a], &v[b]) {
        if less(&v[b], &v[c]) {
            b
        } else if less(&v[a], &v[c]) {
            c
        } else {
            a
        }
    } else if less(&v[a], &v[c]) {
        a
    } else if less(&v[b], &v[c]) {
        c
    } else {
        b
    };
    v.swap(result, pick);
}

/// Partitions `first..last` around the element at `pivot` (outside the range, before it); the
/// scans rely on the median-of-three having put sentinels at both ends.
fn unguarded_partition<T: Copy>(
    v: &mut [T],
    mut first: usize,
    mut last: usize,
    pivot: usize,
    less: &impl Fn(&T, &T) -> bool,
) -> usize {
    loop {
        while less(&v[first], &v[pivot]) {
            first += 1;
        }
        last -= 1;
        while less(&v[pivot], &v[last]) {
            last -= 1;
        }
        if first >= last {
            return first;
        }
        v.swap(first, last);
        first += 1;
    }
}

fn final_insertion_sort<T: Copy>(v: &mut [T], less: &impl Fn(&T, &T) -> bool) {
    let n = v.len();
    if n > THRESHOLD {
        insertion_sort(v, 0, THRESHOLD, less);
        for i in THRESHOLD..n {
            unguarded_linear_insert(v, i, less);
        }
    } else {
        insertion_sort(v, 0, n, less);
    }
}

fn insertion_sort<T: Copy>(v: &mut [T], first: usize, last: usize, less: &impl Fn(&T, &T) -> bool) {
    if first == last {
        return;
    }
    for i in first + 1..last {
        if less(&v[i], &v[first]) {
            // Before everything so far: shift the whole prefix up by one.
            let val = v[i];
            v.copy_within(first..i, first + 1);
            v[first] = val;
        } else {
            unguarded_linear_insert(v, i, less);
        }
    }
}

/// Moves the element at `last` down while it is less than its left neighbour (some element to
/// its left is known not to be greater).
fn unguarded_linear_insert<T: Copy>(v: &mut [T], mut last: usize, less: &impl Fn(&T, &T) -> bool) {
    let val = v[last];
    let mut next = last - 1;
    while less(&val, &v[next]) {
        v[last] = v[next];
        last = next;
        next -= 1;
    }
    v[last] = val;
}

/// `make_heap`: a max-heap (by `less`), built from the last parent down.
fn make_heap<T: Copy>(v: &mut [T], less: &impl Fn(&T, &T) -> bool) {
    let len = v.len();
    if len < 2 {
        return;
    }
    let mut parent = (len - 2) / 2;
    loop {
        let value = v[parent];
        adjust_heap(v, parent, len, value, less);
        if parent == 0 {
            return;
        }
        parent -= 1;
    }
}

/// `sort_heap`: pops the largest element to the end, one at a time.
fn sort_heap<T: Copy>(v: &mut [T], less: &impl Fn(&T, &T) -> bool) {
    let mut last = v.len();
    while last > 1 {
        last -= 1;
        // pop_heap(first, last, result = last)
        let value = v[last];
        v[last] = v[0];
        adjust_heap(v, 0, last, value, less);
    }
}

/// Sifts the hole at `hole` down to a leaf (always to the larger child), then pushes `value`
/// up from there, no higher than `hole`'s starting place.
fn adjust_heap<T: Copy>(v: &mut [T], mut hole: usize, len: usize, value: T, less: &impl Fn(&T, &T) -> bool) {
    let top = hole;
    let mut child = hole;
    while child < (len - 1) / 2 {
        child = 2 * (child + 1);
        if less(&v[child], &v[child - 1]) {
            child -= 1;
        }
        v[hole] = v[child];
        hole = child;
    }
    if len & 1 == 0 && child == (len - 2) / 2 {
        child = 2 * (child + 1);
        v[hole] = v[child - 1];
        hole = child - 1;
    }
    // push_heap(first, hole, top, value)
    let mut parent = hole.wrapping_sub(1) / 2;
    while hole > top && less(&v[parent], &value) {
        v[hole] = v[parent];
        hole = parent;
        parent = (hole.wrapping_sub(1)) / 2;
    }
    v[hole] = value;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn xorshift(seed: u64) -> impl FnMut() -> u64 {
        let mut x = seed;
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        }
    }

    /// Sorted by key whatever the input, ties included, for every length up to 300 and for
    /// inputs that reach the heap-sort fallback (many equal keys, organ-pipe patterns).
    #[test]
    fn sorts_by_key() {
        let mut next = xorshift(0x1234_5678_9abc_def1);
        for n in 0..300 {
            for keys in [4, 1000] {
                let mut v: Vec<(u64, usize)> = (0..n).map(|i| (next() % keys, i)).collect();
                std_sort(&mut v, &|a: &(u64, usize), b: &(u64, usize)| a.0 < b.0);
                assert!(v.windows(2).all(|w| w[0].0 <= w[1].0), "n {n}");
                let mut ids: Vec<usize> = v.iter().map(|e| e.1).collect();
                ids.sort();
                assert_eq!(ids, (0..n).collect::<Vec<_>>());
            }
        }
        // An organ-pipe input with many equal keys.
        let n = 2000;
        let mut v: Vec<(u64, usize)> = (0..n).map(|i| ((if i % 2 == 0 { i } else { n - i }) as u64 % 97, i)).collect();
        std_sort(&mut v, &|a: &(u64, usize), b: &(u64, usize)| a.0 < b.0);
        assert!(v.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    /// The heap fallback sorts on its own (its tie order is libstdc++'s `partial_sort`).
    #[test]
    fn heap_sort_sorts() {
        let mut next = xorshift(99);
        for n in 0..100 {
            let mut v: Vec<u64> = (0..n).map(|_| next() % 10).collect();
            make_heap(&mut v, &|a: &u64, b: &u64| a < b);
            sort_heap(&mut v, &|a: &u64, b: &u64| a < b);
            assert!(v.windows(2).all(|w| w[0] <= w[1]), "{v:?}");
        }
    }

    /// The tie orders of libstdc++ itself (GCC 12, the compiler of the Debian YADE build):
    /// `tests/fixtures/stdsort-ties.txt`, made by `stdsort-ties.cpp` beside it, which sorts
    /// (key, id) pairs by key alone. The keys are remade here from the same generator.
    #[test]
    fn tie_orders_are_those_of_libstdcxx() {
        let text = include_str!("../tests/fixtures/stdsort-ties.txt");
        let mut lines = text.lines();
        let mut next = xorshift(0x9e37_79b9_7f4a_7c15);
        let mut checked = 0;
        for pattern in 0..4u64 {
            for n in [2usize, 3, 5, 16, 17, 18, 31, 33, 40, 64, 100, 257, 1000] {
                for k in [1u64, 2, 3, 7, 50, 1_000_000] {
                    let mut v: Vec<(u64, usize)> = (0..n)
                        .map(|i| {
                            let key = match pattern {
                                0 | 3 => next() % k,
                                1 => (if i % 2 == 0 { i } else { n - i }) as u64 % k,
                                _ => ((n - i) / 3) as u64 % k,
                            };
                            (key, i)
                        })
                        .collect();
                    let less = |a: &(u64, usize), b: &(u64, usize)| a.0 < b.0;
                    if pattern < 3 {
                        std_sort(&mut v, &less);
                    } else {
                        make_heap(&mut v, &less);
                        sort_heap(&mut v, &less);
                    }
                    let want: Vec<usize> =
                        lines.next().unwrap().split(' ').skip(3).map(|t| t.parse().unwrap()).collect();
                    let got: Vec<usize> = v.iter().map(|e| e.1).collect();
                    assert_eq!(got, want, "n {n} keys {k} pattern {pattern}");
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 312);
    }

    /// McIlroy's adversary against our sort (see `stdsort-killer.cpp`): the keys it leaves must
    /// be those it left against libstdc++'s std::sort, which holds only if every comparison of
    /// the two sorts is the same pair in the same order, through the depth limit and the heap
    /// sort after it. Sorted again, those keys reach the heap-sort fallback, and the ids end in
    /// libstdc++'s order, with pairs of equal keys too.
    #[test]
    fn the_killer_inputs_reach_the_heap_fallback_in_libstdcxx_order() {
        use std::cell::Cell;
        let text = include_str!("../tests/fixtures/stdsort-killer.txt");
        let line = |tag: &str, n: usize| -> Vec<usize> {
            let head = format!("{tag} {n} ");
            let l = text.lines().find(|l| l.starts_with(&head)).unwrap_or_else(|| panic!("no {head}"));
            l[head.len()..].split(' ').map(|t| t.parse().unwrap()).collect()
        };
        let ids = |v: &[(usize, usize)]| v.iter().map(|e| e.1).collect::<Vec<_>>();
        let by_key = |a: &(usize, usize), b: &(usize, usize)| a.0 < b.0;
        for n in [64, 100, 257, 1000, 4096] {
            let gas = n - 1;
            let val: Vec<Cell<usize>> = (0..n).map(|_| Cell::new(gas)).collect();
            let (solid, candidate) = (Cell::new(0), Cell::new(0));
            let adversary = |&x: &usize, &y: &usize| {
                if val[x].get() == gas && val[y].get() == gas {
                    let frozen = if x == candidate.get() { x } else { y };
                    val[frozen].set(solid.get());
                    solid.set(solid.get() + 1);
                }
                if val[x].get() == gas {
                    candidate.set(x);
                } else if val[y].get() == gas {
                    candidate.set(y);
                }
                val[x].get() < val[y].get()
            };
            let mut ptr: Vec<usize> = (0..n).collect();
            std_sort(&mut ptr, &adversary);
            let keys: Vec<usize> = val.iter().map(Cell::get).collect();
            assert_eq!(keys, line("keys", n), "n {n}: the adversary's keys differ: another comparison was made");
            HEAP_FALLBACKS.with(|c| c.set(0));
            let mut v: Vec<(usize, usize)> = keys.iter().copied().zip(0..).collect();
            std_sort(&mut v, &by_key);
            assert!(HEAP_FALLBACKS.with(Cell::get) > 0, "n {n}: the depth limit was not reached");
            assert_eq!(ids(&v), line("ids", n), "n {n}");
            let mut v: Vec<(usize, usize)> = keys.iter().map(|k| k / 2).zip(0..).collect();
            std_sort(&mut v, &by_key);
            assert_eq!(ids(&v), line("halves", n), "n {n}, keys halved");
        }
    }
}
