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
}

impl SpinBarrier {
    /// A barrier for `n` threads.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            count: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
        }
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
