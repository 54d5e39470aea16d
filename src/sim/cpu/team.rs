//! A persistent team of threads for the parallel CPU path: each thread owns a fixed range of
//! drones for a whole batch of steps' `errors` passes, draws the `control` pass's chunks
//! from a [`Dealer`], and meets the others at a spinning barrier twice a step (after
//! `errors`, after `control`), instead of forking and joining a pool twice a step.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A reusable barrier that spins (then yields) instead of sleeping: a step at 10k drones
/// lasts well under a millisecond, less than a sleeping thread takes to wake.
pub struct SpinBarrier {
    n: usize,
    count: AtomicUsize,
    generation: AtomicUsize,
    /// Set when a thread of the team panicked: it will never arrive, so the others stop
    /// waiting and panic too (instead of spinning for ever).
    poisoned: AtomicBool,
}

/// Poisons its barrier when dropped during a panic (see [`SpinBarrier::poison_on_panic`]).
pub struct PoisonOnPanic<'a>(&'a SpinBarrier);

impl Drop for PoisonOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.poisoned.store(true, Ordering::Release);
        }
    }
}

impl SpinBarrier {
    /// A barrier for `n` threads.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            count: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
        }
    }

    /// A guard for a team thread's work: if the thread panics, the barrier is poisoned and
    /// every thread waiting at it panics in turn, so the team unwinds instead of hanging.
    pub fn poison_on_panic(&self) -> PoisonOnPanic<'_> {
        PoisonOnPanic(self)
    }

    /// Blocks until all `n` threads have called `wait` (Acquire/Release: what one thread
    /// wrote before the barrier is visible to all after it).
    pub fn wait(&self) {
        let g = self.generation.load(Ordering::Acquire);
        if self.count.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.count.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == g {
            if self.poisoned.load(Ordering::Acquire) {
                panic!("another thread of the CPU backend's team panicked");
            }
            if spins < 1 << 16 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// Hands out a step's chunks, so a thread that fell behind (a busier part of the swarm, or
/// its core taken away for a moment) does not hold up the others at the barrier. Each
/// thread first takes its own range of chunks (`chunks * t / threads ..`, the drones its
/// `errors` pass wrote, still in its cache), then helps the others with theirs. Which thread
/// runs a chunk does not change what it computes: each chunk writes only its own drones and
/// partial, and partials combine in chunk order.
///
/// Two sets of counters in turn: step `k` draws from set `k % 2` while each thread resets
/// its own counter in set `(k + 1) % 2`, last drawn from in step `k - 1`, before the barrier
/// that ended it; step `k + 1` draws from it only after the barrier that ends step `k`.
pub struct Dealer {
    chunks: usize,
    threads: usize,
    next: [Vec<AtomicUsize>; 2],
}

impl Dealer {
    /// A dealer of `chunks` chunks a step to `threads` threads.
    pub fn new(chunks: usize, threads: usize) -> Self {
        let set = || (0..threads).map(|_| AtomicUsize::new(0)).collect();
        Self {
            chunks,
            threads,
            next: [set(), set()],
        }
    }

    /// Thread `t`'s own chunks.
    pub fn range(&self, t: usize) -> std::ops::Range<usize> {
        self.chunks * t / self.threads..self.chunks * (t + 1) / self.threads
    }

    /// The next chunk of step `k` for thread `t`: its own first, then the others' in turn;
    /// `None` when all are taken.
    pub fn deal(&self, k: u64, t: usize) -> Option<usize> {
        self.next[((k + 1) % 2) as usize][t].store(0, Ordering::Relaxed);
        let set = &self.next[(k % 2) as usize];
        (0..self.threads).find_map(|o| {
            let u = (t + o) % self.threads;
            let r = self.range(u);
            let c = r.start + set[u].fetch_add(1, Ordering::Relaxed);
            (c < r.end).then_some(c)
        })
    }
}

/// A slice shared by the team: threads write disjoint parts of it between barriers.
pub struct Shared<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: access is coordinated by the barrier protocol of `CpuBackend::advance_team`:
// between two barriers each element is written by at most one thread and no thread reads
// an element another thread writes.
unsafe impl<T: Send> Sync for Shared<T> {}
unsafe impl<T: Send> Send for Shared<T> {}

impl<T> Shared<T> {
    /// Shares `v` for the lifetime of the team.
    pub fn new(v: &mut [T]) -> Self {
        Self {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }

    /// The elements `range`, mutably.
    ///
    /// # Safety
    /// No other thread may access `range` until the next barrier.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn part(&self, range: std::ops::Range<usize>) -> &mut [T] {
        assert!(range.start <= range.end && range.end <= self.len);
        // SAFETY: in bounds (asserted); exclusivity is the caller's contract.
        unsafe {
            std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.end - range.start)
        }
    }

    /// The whole slice, read-only.
    ///
    /// # Safety
    /// No thread may write it until the next barrier.
    pub unsafe fn all(&self) -> &[T] {
        // SAFETY: the pointer and length come from a live slice; no writer by contract.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// Set by the reducing thread when the run must stop (a non-finite state).
pub type StopFlag = AtomicBool;

/// A job handed to the pool's workers: `f(t)` on worker `t` (1..threads).
#[derive(Clone, Copy)]
struct Job(*const (dyn Fn(usize) + Sync + 'static));

// SAFETY: the closure is Sync, and `Pool::scope` keeps it alive until every worker is done.
unsafe impl Send for Job {}

/// What the workers and the caller share.
struct Slot {
    generation: u64,
    job: Option<Job>,
    running: usize,
    panicked: bool,
    quit: bool,
}

struct PoolState {
    slot: std::sync::Mutex<Slot>,
    start: std::sync::Condvar,
    finished: std::sync::Condvar,
}

/// Threads that live as long as the backend (a whole run, not one batch): `scope` hands
/// them a job and runs the caller's share as thread 0. Between jobs they sleep on a
/// condition variable; within a job they meet at [`SpinBarrier`]s.
pub struct Pool {
    threads: usize,
    state: std::sync::Arc<PoolState>,
    handles: Vec<std::thread::JoinHandle<()>>,
}

impl Pool {
    /// A pool of `threads` threads in all (the caller and `threads - 1` workers).
    pub fn new(threads: usize) -> Self {
        let state = std::sync::Arc::new(PoolState {
            slot: std::sync::Mutex::new(Slot {
                generation: 0,
                job: None,
                running: 0,
                panicked: false,
                quit: false,
            }),
            start: std::sync::Condvar::new(),
            finished: std::sync::Condvar::new(),
        });
        let handles = (1..threads.max(1))
            .map(|t| {
                let state = state.clone();
                std::thread::Builder::new()
                    .name(format!("swarmlight-cpu-{t}"))
                    .spawn(move || worker(&state, t))
                    .expect("spawning a CPU backend thread")
            })
            .collect();
        Self {
            threads: threads.max(1),
            state,
            handles,
        }
    }

    /// Threads in all, the caller included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `work(t)` on workers `t = 1..threads` while the caller runs `main` (thread 0's
    /// share, which may hold mutable state); returns when all are done.
    pub fn scope<R>(&self, work: &(dyn Fn(usize) + Sync), main: impl FnOnce() -> R) -> R {
        if self.threads == 1 {
            return main();
        }
        // SAFETY: the lifetime is erased only while `Wait` below holds the caller here until
        // every worker has finished with the closure (also when `main` unwinds).
        let job = Job(unsafe {
            std::mem::transmute::<
                *const (dyn Fn(usize) + Sync + '_),
                *const (dyn Fn(usize) + Sync + 'static),
            >(work as *const _)
        });
        {
            let mut s = lock(&self.state.slot);
            s.generation += 1;
            s.job = Some(job);
            s.running = self.threads - 1;
            self.state.start.notify_all();
        }
        struct Wait<'a>(&'a PoolState);
        impl Drop for Wait<'_> {
            fn drop(&mut self) {
                let mut s = lock(&self.0.slot);
                while s.running > 0 {
                    s = self.0.finished.wait(s).unwrap_or_else(|e| e.into_inner());
                }
                s.job = None;
            }
        }
        let wait = Wait(&self.state);
        let r = main();
        drop(wait);
        let panicked = std::mem::take(&mut lock(&self.state.slot).panicked);
        assert!(!panicked, "a CPU backend thread panicked");
        r
    }
}

fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn worker(state: &PoolState, t: usize) {
    let mut seen = 0u64;
    loop {
        let job = {
            let mut s = lock(&state.slot);
            while s.generation == seen && !s.quit {
                s = state.start.wait(s).unwrap_or_else(|e| e.into_inner());
            }
            if s.quit {
                return;
            }
            seen = s.generation;
            s.job
        };
        let ok = job.is_none_or(|j| {
            // SAFETY: `scope` keeps the closure alive until `running` drops to zero.
            let f = unsafe { &*j.0 };
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(t))).is_ok()
        });
        let mut s = lock(&state.slot);
        s.running -= 1;
        s.panicked |= !ok;
        state.finished.notify_all();
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        lock(&self.state.slot).quit = true;
        self.state.start.notify_all();
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Over many steps, three threads that meet at a barrier after each step draw every
    /// chunk of the step exactly once, and the fast ones help the slow one.
    #[test]
    fn the_dealer_deals_each_chunk_of_a_step_once() {
        let (chunks, threads, steps) = (11, 3, 50u64);
        let dealer = Dealer::new(chunks, threads);
        let barrier = SpinBarrier::new(threads);
        let drawn: Vec<Vec<(u64, usize)>> = std::thread::scope(|sc| {
            let hs: Vec<_> = (0..threads)
                .map(|t| {
                    let (dealer, barrier) = (&dealer, &barrier);
                    sc.spawn(move || {
                        let _poison = barrier.poison_on_panic();
                        let mut mine = Vec::new();
                        for k in 0..steps {
                            let before = mine.len();
                            while let Some(c) = dealer.deal(k, t) {
                                mine.push((k, c));
                                let drawn = mine.len() - before;
                                assert!(drawn <= chunks, "thread {t} drew {drawn} in step {k}");
                                // Uneven work: thread 0 is slow, so the others help it.
                                if t == 0 {
                                    std::thread::sleep(std::time::Duration::from_micros(50));
                                }
                            }
                            barrier.wait();
                        }
                        mine
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let mut helped = 0;
        for k in 0..steps {
            let mut got: Vec<usize> = Vec::new();
            for (t, mine) in drawn.iter().enumerate() {
                for &(_, c) in mine.iter().filter(|(s, _)| *s == k) {
                    got.push(c);
                    helped += !dealer.range(t).contains(&c) as usize;
                }
            }
            got.sort_unstable();
            assert_eq!(got, (0..chunks).collect::<Vec<_>>(), "step {k}");
        }
        assert!(helped > 0, "no thread ever helped the slow one");
    }
}
