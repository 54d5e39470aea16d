//! The plant's RK4 for [`LANES`] drones at once: each state component is an array across
//! drones (structure of arrays within a group), so the compiler emits packed f64 arithmetic.
//! Every lane does the scalar path's operations in the scalar path's order (Rust never fuses
//! a multiply and an add on its own), so a lane's result is the scalar [`super::rk4`]'s bit
//! for bit; `tests/lanes.rs` checks it.
//!
//! The groups run in code compiled for AVX2 where the processor has it (checked once at run
//! time), else in the baseline x86-64 code (SSE2, two lanes a register); other targets get
//! the portable loops.

/// Drones per group (one AVX2 register of f64).
pub const LANES: usize = 4;

/// One state component across a group's drones.
pub type Lane = [f64; LANES];

/// The right-hand side `f(y)` of a group's ODE. A trait, not a closure, so that its
/// `#[inline(always)]` body is compiled inside the caller's AVX2 code.
pub trait Rates<const N: usize> {
    /// `y'` at `y`.
    fn rates(&self, y: &[Lane; N]) -> [Lane; N];
}

/// Classic RK4 step of `y' = f.rates(y)` over `dt` for a group: [`super::rk4`] lane by
/// lane, in the same order of operations.
#[inline(always)]
pub fn rk4_lanes<const N: usize>(y: &[Lane; N], dt: f64, f: &impl Rates<N>) -> [Lane; N] {
    #[inline(always)]
    fn axpy<const N: usize>(a: &[Lane; N], k: &[Lane; N], h: f64) -> [Lane; N] {
        let mut out = *a;
        for i in 0..N {
            for l in 0..LANES {
                out[i][l] = a[i][l] + h * k[i][l];
            }
        }
        out
    }
    let k1 = f.rates(y);
    let k2 = f.rates(&axpy(y, &k1, 0.5 * dt));
    let k3 = f.rates(&axpy(y, &k2, 0.5 * dt));
    let k4 = f.rates(&axpy(y, &k3, dt));
    let w = dt / 6.0;
    let mut out = *y;
    for i in 0..N {
        for l in 0..LANES {
            out[i][l] = y[i][l] + w * (k1[i][l] + 2.0 * (k2[i][l] + k3[i][l]) + k4[i][l]);
        }
    }
    out
}

/// Which code the groups run in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    /// Compiled for AVX2 (four f64 a register); only where the processor has it.
    Avx2,
    /// The target's baseline (on x86-64 SSE2, two f64 a register).
    Baseline,
}

impl Simd {
    /// AVX2 where the processor has it (detected once) and `SWARMLIGHT_SIMD` is not
    /// `baseline`, else the baseline.
    pub fn detect() -> Simd {
        use std::sync::OnceLock;
        static ON: OnceLock<Simd> = OnceLock::new();
        *ON.get_or_init(|| {
            let asked_baseline = std::env::var("SWARMLIGHT_SIMD").is_ok_and(|v| v == "baseline");
            if !asked_baseline && Simd::Avx2.available() {
                Simd::Avx2
            } else {
                Simd::Baseline
            }
        })
    }

    /// Whether this processor can run it.
    pub fn available(self) -> bool {
        match self {
            Simd::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Simd::Avx2 => false,
        }
    }
}
