//! `lambda_2` on a thread of its own: a scenario starts it when it is read and a run flies
//! meanwhile (it is a diagnostic; no step needs it), waiting for it only to write the
//! metrics at the end.

use super::{Csr, Lambda2Estimate};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

/// `(lambda_2 with its bound, seconds it took)` once known, and the signal that it is.
type Slot = (Mutex<Option<(Lambda2Estimate, f64)>>, Condvar);

/// A `lambda_2` being computed: its value and how long it took (s), once known.
#[derive(Clone, Debug)]
pub struct Lambda2Job(Arc<Slot>);

impl Lambda2Job {
    /// Starts computing `lambda_2` of `g` on a new thread.
    pub fn spawn(g: Csr) -> Self {
        let cell = Arc::new((Mutex::new(None), Condvar::new()));
        let out = cell.clone();
        std::thread::spawn(move || {
            let t0 = Instant::now();
            let l = super::lambda2_estimate(&g);
            let (m, cv) = &*out;
            *m.lock().unwrap_or_else(|e| e.into_inner()) = Some((l, t0.elapsed().as_secs_f64()));
            cv.notify_all();
        });
        Self(cell)
    }

    /// The estimate and its computing time (s), waiting for them.
    pub fn wait(&self) -> (Lambda2Estimate, f64) {
        let (m, cv) = &*self.0;
        let mut g = m.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(v) = *g {
                return v;
            }
            g = cv.wait(g).unwrap_or_else(|e| e.into_inner());
        }
    }
}
