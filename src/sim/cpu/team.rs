//! A persistent team of threads for the parallel CPU path: each thread owns a fixed range of
//! chunks for a whole batch of steps and meets the others at a spinning barrier twice a step
//! (after `errors`, after `control`), instead of forking and joining a pool twice a step.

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
