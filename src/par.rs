//! `f(i)` for `i` in `0..n` on every core, results in index order whatever the schedule.

use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

thread_local! {
    /// Whether this thread is a worker of a [`map`] (a nested map then runs serially on it).
    static IN_MAP: Cell<bool> = const { Cell::new(false) };
}

/// The cores this process may use (1 where the system cannot say).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `f(0), …, f(n - 1)` computed on [`cores`] threads, each taking the next
/// block of indices as it finishes one (so a few long items, such as a show's transitions,
/// spread over the cores as well as many short ones). A map inside a map's item runs
/// serially on that worker: the cores are already busy. The result equals the serial map.
pub fn map<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = cores().min(n);
    if threads <= 1 || IN_MAP.with(Cell::get) {
        return (0..n).map(f).collect();
    }
    // Blocks of about 1/8 of a thread's share: few atomic steps, little tail.
    let block = (n / (8 * threads)).max(1);
    let next = AtomicUsize::new(0);
    let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
    let parts: Vec<Vec<(usize, T)>> = std::thread::scope(|sc| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                let (f, next) = (&f, &next);
                sc.spawn(move || {
                    IN_MAP.with(|m| m.set(true));
                    let mut done = Vec::new();
                    loop {
                        let lo = next.fetch_add(block, Ordering::Relaxed);
                        if lo >= n {
                            return done;
                        }
                        done.extend((lo..(lo + block).min(n)).map(|i| (i, f(i))));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    for (i, v) in parts.into_iter().flatten() {
        out[i] = Some(v);
    }
    out.into_iter()
        .map(|v| v.expect("every index computed"))
        .collect()
}

#[cfg(test)]
mod tests {
    /// The parallel map equals the serial one, for few long and many short items.
    #[test]
    fn equals_the_serial_map() {
        for n in [0, 1, 3, 7, 1000, 16_001] {
            let f = |i: usize| (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 7;
            let want: Vec<u64> = (0..n).map(f).collect();
            assert_eq!(super::map(n, f), want, "n = {n}");
        }
    }
}
