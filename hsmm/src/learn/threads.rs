//! Per-demonstration (or per-state) work of the fit on scoped threads
//! (`std::thread::scope`, no pool): the E-steps of Baum-Welch and of the
//! semi-Markov EM, the M-steps' per-state fits. The results come back in
//! the order of the items and every reduction over them runs afterwards in
//! that order, as the sequential code does; so the fitted model has the
//! same bits for any number of threads.
use std::num::NonZeroUsize;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Threads by default: the machine's ([`std::thread::available_parallelism`],
/// 1 where unknown).
pub(crate) fn default_threads() -> NonZeroUsize {
    std::thread::available_parallelism().unwrap_or(NonZeroUsize::MIN)
}

/// `f(n, &items[n])` for every item, in the order of `items`, on at most
/// `threads` threads (the caller's among them; never more than the items).
/// Each thread takes the next item not yet taken, so that items of
/// different costs (demonstrations of different lengths) spread evenly;
/// where an item is computed does not change what it gives.
pub(crate) fn map_items<T, R, F>(items: &[T], threads: usize, f: F) -> Vec<R>
where
    T: Sync,
    R: Send,
    F: Fn(usize, &T) -> R + Sync,
{
    let threads = threads.min(items.len());
    if threads <= 1 {
        return items.iter().enumerate().map(|(n, x)| f(n, x)).collect();
    }
    let next = AtomicUsize::new(0);
    let work = || {
        let mut done = Vec::new();
        loop {
            let n = next.fetch_add(1, Ordering::Relaxed);
            let Some(x) = items.get(n) else {
                return done;
            };
            done.push((n, f(n, x)));
        }
    };
    let mut slots: Vec<Option<R>> = std::iter::repeat_with(|| None).take(items.len()).collect();
    std::thread::scope(|scope| {
        let helpers: Vec<_> = (1..threads).map(|_| scope.spawn(work)).collect();
        let mut place = |done: Vec<(usize, R)>| {
            for (n, r) in done {
                slots[n] = Some(r);
            }
        };
        place(work());
        for h in helpers {
            match h.join() {
                Ok(done) => place(done),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        }
    });
    slots
        .into_iter()
        .map(|r| r.expect("every item is taken by exactly one thread"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_item_order_for_any_thread_count() {
        let items: Vec<u64> = (0..37).map(|n| (n * 7919) % 101).collect();
        let expected: Vec<(usize, u64)> =
            items.iter().enumerate().map(|(n, &x)| (n, x * x)).collect();
        for threads in [0, 1, 2, 3, 8, 100] {
            let got = map_items(&items, threads, |n, &x| (n, x * x));
            assert_eq!(got, expected, "{threads} threads");
        }
        assert!(map_items(&[] as &[u64], 4, |_, &x| x).is_empty());
    }
}
