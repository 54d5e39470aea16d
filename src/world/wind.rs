//! Wind: a steady mean that grows with height (a power-law profile), 1-cosine gusts and
//! Dryden low-altitude turbulence as a spatially correlated frozen field advected by the mean
//! wind (DESIGN §9, §14).
//!
//! # The turbulence field
//! Each component (u, v, w) is a Gaussian field with the exponential correlation
//! `rho(r) = exp(-r / L)` (L_u = L_v, L_w from the Dryden low-altitude model at the reference
//! altitude), built as a sum of [`MODES`] random Fourier modes (Kraichnan 1970, "Diffusion
//! by a random velocity field", Phys. Fluids 13; the "randomization method"):
//! `u(q) = sigma sqrt(2 / N) sum_n cos(2 pi k_n.q + phi_n)`. The wave vectors are drawn from
//! the field's own spectrum: the 3D spectrum of `exp(-r/L)` is
//! `Phi(k) = L³ / (pi² (1 + k² L²)²)` (k in rad/m), so `s = |k| L` has the density
//! `(4/pi) s² / (1 + s²)²` and the distribution `F(s) = (2/pi) (atan s - s / (1 + s²))`.
//! Mode n takes `s_n = F⁻¹(F(S_MAX) (n + U_n) / N)` (one mode per equal-energy stratum, U_n
//! uniform) in a direction uniform on the sphere; every mode carries `sigma² / N`, so the
//! variance is Dryden's exactly and the expected correlation is `exp(-r/L)` at every lag,
//! truncated at `S_MAX` ([`S_MAX`]: scales below `2 pi L / S_MAX` = L/16, 1.3 % of the
//! variance, are left out and their share given to the rest). u and v share the wave vectors
//! with independent phases (uncorrelated; one sine and cosine per mode serve both); w has its
//! own, scaled by L_w.
//!
//! The field is not periodic: the grid of the previous model (64³ nodes, an 8 L box)
//! repeated the gust sequence a drone meets every 8 L / V (263 s at 8 m/s at 100 m), and its
//! line means over the box took the low frequencies away. A drone at `p` feels
//! `field(p - a t)`, `a` the mean wind at the reference altitude (1 m/s along x when the
//! mean is below 0.5 m/s, so a calm field still evolves): Taylor's frozen turbulence, whose
//! time correlation at a point is `exp(-|a| tau / L)`, the Dryden longitudinal form. (The
//! Dryden transverse components have the form `(1 - r/2L) exp(-r/L)`; ours use the
//! exponential for all three.)
//!
//! The mode table is drawn once on the CPU, stored as f32 (as the GPU reads it) and read by
//! both backends; the CPU sums in f64 with a polynomial sine and cosine (error below 2e-8).
//!
//! # The wind profile
//! With a reference height (`wind.measured_at_m`), the mean wind is the wind measured there
//! and grows with height as the power law `u(z) = u_ref (z / z_ref)^alpha` ([`WindProfile`]),
//! `z` the height above the ground, floored at [`PROFILE_FLOOR_M`].

use glam::DVec3;
use std::sync::Arc;

/// Random Fourier modes per field: the (u, v) pair shares one set, w has its own.
pub const MODES: usize = 64;
/// Largest `|k| L` of a mode: scales below `2 pi L / S_MAX` (L/16) are left out.
pub const S_MAX: f64 = 100.0;
/// f32 per mode in the table: `(kx, ky, kz, 0)` in cycles/m, then the coefficients
/// `(cu, su, cv, sv)` (u/v set) or `(cw, sw, 0, 0)` (w set), m/s.
pub const MODE_F32: usize = 8;
/// Lowest height the wind profile is evaluated at, m (a drone on the ground meets the wind
/// of 1 m; the power law goes to zero at the ground).
pub const PROFILE_FLOOR_M: f64 = 1.0;

/// The mean wind's growth with height: `u(z) = u_ref (z / z_ref)^alpha`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindProfile {
    /// Height the mean wind is measured at (the anemometer), m above the ground.
    pub measured_at_m: f64,
    /// Power-law exponent (1/7 over open terrain: see `wind.terrain`).
    pub alpha: f64,
}

/// Terrains of `wind.terrain` and their power-law exponents: `water` 0.11 (Hsu, Meindl &
/// Gilhousen 1994, J. Appl. Meteor. 33, near-neutral at sea), `open` 1/7 (the one-seventh
/// law of open level country; ASCE 7-16 Table 26.11-1 gives 1/6.5 for exposure C),
/// `suburban` 1/4 (ASCE 7-16 Table 26.11-1, exposure B: towns, suburbs, wooded land).
pub const TERRAINS: [(&str, f64); 3] = [("water", 0.11), ("open", 1.0 / 7.0), ("suburban", 0.25)];

/// Range of `wind.exponent` accepted: from smooth sea under unstable air to city centres
/// (about 0.4 in the tables above's sources) with room either side.
pub const ALPHA_RANGE: (f64, f64) = (0.05, 0.6);

/// The steady wind `mean` (m/s, as measured) at height `z` m above the ground under
/// `profile` (None: the same at every height).
pub fn mean_at(mean: DVec3, profile: Option<WindProfile>, z: f64) -> DVec3 {
    profile.map_or(mean, |p| mean * p.factor(z))
}

impl WindProfile {
    /// The factor on the measured mean at height `z` m above the ground.
    #[inline(always)]
    pub fn factor(&self, z: f64) -> f64 {
        (z.max(PROFILE_FLOOR_M) / self.measured_at_m).powf(self.alpha)
    }
}

/// How often a drone samples the field, Hz (see [`Turbulence::every`]).
pub const SAMPLE_HZ: f64 = 10.0;

/// Turbulence intensity (MIL-F-8785C low altitude: the wind at 20 ft).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Intensity {
    /// No turbulence.
    None,
    /// W20 = 15 kt.
    Light,
    /// W20 = 30 kt.
    Moderate,
    /// W20 = 45 kt.
    Severe,
}

impl Intensity {
    /// Parses `none | light | moderate | severe`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "none" => Self::None,
            "light" => Self::Light,
            "moderate" => Self::Moderate,
            "severe" => Self::Severe,
            _ => return None,
        })
    }

    /// Name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Light => "light",
            Self::Moderate => "moderate",
            Self::Severe => "severe",
        }
    }

    /// The wind at 20 ft, m/s.
    pub fn w20(self) -> f64 {
        const KT: f64 = 0.514_444;
        match self {
            Self::None => 0.0,
            Self::Light => 15.0 * KT,
            Self::Moderate => 30.0 * KT,
            Self::Severe => 45.0 * KT,
        }
    }
}

/// Dryden low-altitude figures at one altitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dryden {
    /// Horizontal standard deviation sigma_u = sigma_v, m/s.
    pub sigma_u: f64,
    /// Vertical standard deviation sigma_w, m/s.
    pub sigma_w: f64,
    /// Horizontal correlation length L_u = L_v, m.
    pub l_u: f64,
    /// Vertical correlation length L_w, m.
    pub l_w: f64,
}

impl Dryden {
    /// MIL-F-8785C / MIL-HDBK-1797 below 1000 ft, with `h` clamped to 10..1000 ft:
    /// `L_w = h`, `L_u = h / (0.177 + 0.000823 h)^1.2`, `sigma_w = 0.1 W20`,
    /// `sigma_u = sigma_w / (0.177 + 0.000823 h)^0.4` (h in ft inside the formulas).
    pub fn at(intensity: Intensity, altitude_m: f64) -> Self {
        const FT: f64 = 0.3048;
        let h = (altitude_m / FT).clamp(10.0, 1000.0);
        let q = 0.177 + 0.000823 * h;
        let sigma_w = 0.1 * intensity.w20();
        Self {
            sigma_u: sigma_w / q.powf(0.4),
            sigma_w,
            l_u: h / q.powf(1.2) * FT,
            l_w: h * FT,
        }
    }
}

/// A 1-cosine gust, uniform over the swarm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gust {
    /// Start, s.
    pub start_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Peak velocity (reached at mid-gust), m/s.
    pub peak: glam::DVec3,
}

impl Gust {
    /// `peak (1 - cos(2 pi (t - t0) / d)) / 2` inside the gust, zero outside.
    pub fn at(&self, t: f64) -> glam::DVec3 {
        let x = (t - self.start_s) / self.duration_s;
        if !(0.0..=1.0).contains(&x) {
            return glam::DVec3::ZERO;
        }
        self.peak * (0.5 * (1.0 - (std::f64::consts::TAU * x).cos()))
    }
}

/// The turbulence field's modes and what they were drawn from.
#[derive(Clone, Debug)]
pub struct Turbulence {
    /// Intensity.
    pub intensity: Intensity,
    /// Figures at the reference altitude.
    pub dryden: Dryden,
    /// Reference altitude, m.
    pub altitude_m: f64,
    /// Advection velocity of the frozen field, m/s.
    pub advect: DVec3,
    /// The mode table as the GPU reads it: [`MODES`] u/v modes, then [`MODES`] w modes,
    /// [`MODE_F32`] f32 each.
    pub modes: Arc<Vec<f32>>,
    /// The same in f64 lanes for the CPU sum.
    lanes: Arc<ModeLanes>,
}

/// The mode table in structure-of-arrays form (f64 of the f32 values).
#[derive(Debug)]
struct ModeLanes {
    /// Wave vectors, cycles/m, per set (0: u/v, 1: w) and axis.
    k: [[[f64; MODES]; 3]; 2],
    /// Coefficients: u/v set (cu, su, cv, sv), w set (cw, sw, -, -).
    c: [[[f64; MODES]; 4]; 2],
}

/// `F(s) = (2/pi) (atan s - s / (1 + s²))`: the share of the variance at `|k| L < s`.
pub fn spectrum_cdf(s: f64) -> f64 {
    std::f64::consts::FRAC_2_PI * (s.atan() - s / (1.0 + s * s))
}

/// `F⁻¹(p)` by bisection on `ln s` (p below `F(S_MAX)`).
fn spectrum_quantile(p: f64) -> f64 {
    let (mut lo, mut hi) = ((1e-8f64).ln(), S_MAX.ln());
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if spectrum_cdf(mid.exp()) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// Draws one set of [`MODES`] modes of correlation length `l` (m) into `out` (f32 table):
/// wave vectors, and `pairs` cosine/sine coefficient pairs of standard deviation `sigma`.
fn draw_set(out: &mut [f32], l: f64, sigma: &[f64], rng: &mut crate::rng::SplitMix64) {
    let top = spectrum_cdf(S_MAX);
    for (n, m) in out.chunks_exact_mut(MODE_F32).enumerate() {
        let s = spectrum_quantile(top * (n as f64 + rng.uniform()) / MODES as f64);
        let z = rng.symmetric();
        let phi = std::f64::consts::TAU * rng.uniform();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let k = s / (std::f64::consts::TAU * l);
        m[..4].copy_from_slice(&[
            (k * r * phi.cos()) as f32,
            (k * r * phi.sin()) as f32,
            (k * z) as f32,
            0.0,
        ]);
        for (c, &sd) in sigma.iter().enumerate() {
            let a = sd * (2.0 / MODES as f64).sqrt();
            let ph = std::f64::consts::TAU * rng.uniform();
            m[4 + 2 * c] = (a * ph.cos()) as f32;
            m[5 + 2 * c] = (-a * ph.sin()) as f32;
        }
    }
}

impl Turbulence {
    /// Draws the field for `intensity` at `altitude_m`, advected by `advect` (m/s: the mean
    /// wind at that altitude), from `seed`.
    pub fn new(intensity: Intensity, altitude_m: f64, advect: DVec3, seed: u64) -> Self {
        let dryden = Dryden::at(intensity, altitude_m);
        let mut rng = crate::rng::SplitMix64::new(seed ^ 0x7475_7262);
        let mut modes = vec![0f32; 2 * MODES * MODE_F32];
        let (uv, w) = modes.split_at_mut(MODES * MODE_F32);
        draw_set(uv, dryden.l_u, &[dryden.sigma_u, dryden.sigma_u], &mut rng);
        draw_set(w, dryden.l_w, &[dryden.sigma_w], &mut rng);
        let mut lanes = ModeLanes {
            k: [[[0.0; MODES]; 3]; 2],
            c: [[[0.0; MODES]; 4]; 2],
        };
        for (set, table) in modes.chunks_exact(MODES * MODE_F32).enumerate() {
            for (n, m) in table.chunks_exact(MODE_F32).enumerate() {
                for (a, &x) in m[..3].iter().enumerate() {
                    lanes.k[set][a][n] = x as f64;
                }
                for (c, &x) in m[4..].iter().enumerate() {
                    lanes.c[set][c][n] = x as f64;
                }
            }
        }
        let advect = if advect.length() < 0.5 {
            DVec3::X
        } else {
            advect
        };
        Self {
            intensity,
            dryden,
            altitude_m,
            advect,
            modes: Arc::new(modes),
            lanes: Arc::new(lanes),
        }
    }

    /// Control steps between samples of the field at period `dt`: at [`SAMPLE_HZ`], held in
    /// between. A mode of the shortest scale kept (L/16: 6 m for L_w at 100 m) moves past a
    /// drone in 0.75 s at 8 m/s, so a 0.1 s hold follows it; the modes that move a formation
    /// (scales of L and more) change by under 1 % of a period in a hold, at a fifth of the
    /// cost of sampling every step at 50 Hz.
    pub fn every(&self, dt: f64) -> u32 {
        ((1.0 / (SAMPLE_HZ * dt)).floor() as u32).max(1)
    }

    /// The frozen field's shift at time `t`, m: a drone at `p` meets `field(p - shift)`.
    pub fn shift(&self, t: f64) -> DVec3 {
        self.advect * t
    }

    /// The turbulent velocity at position `p` (m, relative to the show origin) given the
    /// shift of [`Turbulence::shift`].
    #[inline(always)]
    pub fn at(&self, p: DVec3, shift: DVec3) -> DVec3 {
        let q = p - shift;
        let l = &*self.lanes;
        let uv = sum_modes::<2>(&l.k[0], &l.c[0], q);
        let w = sum_modes::<1>(&l.k[1], &l.c[1], q);
        DVec3::new(uv[0], uv[1], w[0])
    }
}

/// Lanes of the mode sums (independent accumulators, so the loop vectorises; the order of
/// the sum is fixed: lane by lane, then the lanes in order).
const LANES: usize = 4;

/// `sum_n c[2j][n] cos(2 pi k_n.q) + c[2j+1][n] sin(2 pi k_n.q)` for the `C` pairs j, in
/// code compiled for AVX2 where the processor has it (the same operations in the same order
/// in every lane and on every path, so the sums are the same bit for bit).
#[inline(always)]
fn sum_modes<const C: usize>(k: &[[f64; MODES]; 3], c: &[[f64; MODES]; 4], q: DVec3) -> [f64; C] {
    #[cfg(target_arch = "x86_64")]
    if crate::model::lanes::Simd::detect() == crate::model::lanes::Simd::Avx2 {
        // SAFETY: detect() says the processor has AVX2.
        return unsafe { sum_modes_avx2::<C>(k, c, q) };
    }
    sum_modes_body::<C>(k, c, q)
}

/// [`sum_modes_body`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sum_modes_avx2<const C: usize>(
    k: &[[f64; MODES]; 3],
    c: &[[f64; MODES]; 4],
    q: DVec3,
) -> [f64; C] {
    sum_modes_body::<C>(k, c, q)
}

/// The mode sum, four modes a step as arrays across lanes.
#[inline(always)]
fn sum_modes_body<const C: usize>(
    k: &[[f64; MODES]; 3],
    c: &[[f64; MODES]; 4],
    q: DVec3,
) -> [f64; C] {
    let mut acc = [[0.0f64; LANES]; C];
    for b in (0..MODES).step_by(LANES) {
        let lane = |a: &[f64; MODES]| -> [f64; LANES] { std::array::from_fn(|l| a[b + l]) };
        let (kx, ky, kz) = (lane(&k[0]), lane(&k[1]), lane(&k[2]));
        let cs_sn: [(f64, f64); LANES] = std::array::from_fn(|l| {
            let turns = kx[l] * q.x + ky[l] * q.y + kz[l] * q.z;
            cos_sin_turns(turns - round_even(turns))
        });
        for (j, a) in acc.iter_mut().enumerate() {
            let (cc, cn) = (lane(&c[2 * j]), lane(&c[2 * j + 1]));
            for l in 0..LANES {
                a[l] += cc[l] * cs_sn[l].0 + cn[l] * cs_sn[l].1;
            }
        }
    }
    acc.map(|a| a.iter().sum())
}

/// `x` rounded to the nearest integer (ties to even) without a library call, for
/// `|x| < 2^51` (a drone's phase: under 1e6 turns).
#[inline(always)]
fn round_even(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    (x + MAGIC) - MAGIC
}

/// cos and sin of `2 pi r` for `|r| <= 1/2`: Taylor polynomials of the half angle
/// `h = pi r` (`|h| <= pi/2`; sine to h^13, cosine to h^12: error below 2e-8, under the
/// f32 rounding of the mode table), doubled.
#[inline(always)]
pub fn cos_sin_turns(r: f64) -> (f64, f64) {
    let h = std::f64::consts::PI * r;
    let h2 = h * h;
    let s = h * horner(&SIN_TAYLOR, h2);
    let c = horner(&COS_TAYLOR, h2);
    (1.0 - 2.0 * s * s, 2.0 * s * c)
}

/// `sin(h) / h` in powers of `h²`: `(-1)^k / (2k + 1)!`.
const SIN_TAYLOR: [f64; 7] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
];

/// `cos(h)` in powers of `h²`: `(-1)^k / (2k)!`.
const COS_TAYLOR: [f64; 7] = [
    1.0,
    -0.5,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
];

/// `sum_k c[k] x^k` by Horner's rule.
#[inline(always)]
fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn dryden_figures_at_100_m_light() {
        // DESIGN §9: sigma_u ~ 1.06 m/s, sigma_w ~ 0.77 m/s, L_u ~ 263 m, L_w = 100 m.
        let d = Dryden::at(Intensity::Light, 100.0);
        assert!((d.sigma_u - 1.065).abs() < 0.01, "{d:?}");
        assert!((d.sigma_w - 0.772).abs() < 0.01);
        assert!((d.l_u - 262.7).abs() < 1.0);
        assert!((d.l_w - 100.0).abs() < 1e-9);
    }

    #[test]
    fn the_polynomial_sine_and_cosine_hold_to_2e_8() {
        for k in -500..=500 {
            let r = k as f64 / 1000.0;
            let (c, s) = cos_sin_turns(r);
            let a = std::f64::consts::TAU * r;
            assert!(
                (c - a.cos()).abs() < 2e-8 && (s - a.sin()).abs() < 2e-8,
                "{r}"
            );
        }
        assert_eq!(round_even(2.5), 2.0);
        assert_eq!(round_even(-3.7), -4.0);
    }

    #[test]
    fn the_lane_sum_is_the_modes_one_by_one() {
        // sum_modes does cos_sin_turns lane by lane: the same value as the plain sum of the
        // table's modes, on whichever path (AVX2 or baseline) this machine takes.
        let t = Turbulence::new(Intensity::Moderate, 60.0, DVec3::new(5.0, 2.0, 0.0), 3);
        for p in [
            DVec3::new(12.0, -40.0, 60.0),
            DVec3::new(-3000.0, 250.0, 5.0),
        ] {
            let shift = t.shift(37.3);
            let q = p - shift;
            let mut want = DVec3::ZERO;
            for (n, m) in t.modes.chunks_exact(MODE_F32).enumerate() {
                let k = DVec3::new(m[0] as f64, m[1] as f64, m[2] as f64);
                let turns = k.dot(q);
                let (cs, sn) = cos_sin_turns(turns - turns.round());
                let pair = |c: usize| m[4 + 2 * c] as f64 * cs + m[5 + 2 * c] as f64 * sn;
                if n < MODES {
                    want += DVec3::new(pair(0), pair(1), 0.0);
                } else {
                    want.z += pair(0);
                }
            }
            let got = t.at(p, shift);
            assert!((got - want).length() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn every_mode_carries_an_equal_share_of_dryden_variance() {
        // The amplitudes square to sigma² / MODES each (cos² + sin² of the coefficient
        // pair: A² = 2 sigma² / MODES), so the variance is Dryden's.
        let t = Turbulence::new(Intensity::Light, 100.0, DVec3::new(8.0, 0.0, 0.0), 7);
        let d = t.dryden;
        let table = &t.modes[..];
        let var = |set: usize, c: usize| -> f64 {
            table[set * MODES * MODE_F32..(set + 1) * MODES * MODE_F32]
                .chunks_exact(MODE_F32)
                .map(|m| 0.5 * ((m[4 + 2 * c] as f64).powi(2) + (m[5 + 2 * c] as f64).powi(2)))
                .sum()
        };
        for (got, want) in [
            (var(0, 0), d.sigma_u),
            (var(0, 1), d.sigma_u),
            (var(1, 0), d.sigma_w),
        ] {
            assert!((got / (want * want) - 1.0).abs() < 1e-5, "{got} vs {want}²");
        }
        // The spectrum's distribution ends at 1; the truncation leaves out 1.3 %.
        assert!((spectrum_cdf(1e9) - 1.0).abs() < 1e-8);
        assert!((1.0 - spectrum_cdf(S_MAX) - 0.0127).abs() < 5e-4);
    }

    #[test]
    fn the_power_law_gives_8_4_m_s_at_110_m_from_6_at_10() {
        // DESIGN §14: 6 m/s at 10 m with alpha = 0.14 is about 8.4 m/s at 110 m.
        let p = WindProfile {
            measured_at_m: 10.0,
            alpha: 0.14,
        };
        assert!((6.0 * p.factor(110.0) - 8.39).abs() < 0.01);
        assert_eq!(p.factor(10.0), 1.0);
        assert_eq!(p.factor(-3.0), p.factor(PROFILE_FLOOR_M));
    }

    #[test]
    fn gust_is_one_minus_cosine() {
        let g = Gust {
            start_s: 10.0,
            duration_s: 4.0,
            peak: DVec3::new(6.0, 0.0, 0.0),
        };
        assert_eq!(g.at(9.9), DVec3::ZERO);
        assert!((g.at(12.0).x - 6.0).abs() < 1e-12);
        assert!((g.at(11.0).x - 3.0).abs() < 1e-12);
        assert_eq!(g.at(14.1), DVec3::ZERO);
    }
}
