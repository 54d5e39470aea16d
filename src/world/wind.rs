//! Wind: a steady mean, 1-cosine gusts and Dryden low-altitude turbulence as a spatially
//! correlated frozen field advected by the mean wind (DESIGN §9).
//!
//! # The turbulence field
//! Each component (u, v, w) is an independent Gaussian field with the exponential
//! correlation `rho(r) = exp(-r / L)` (L_u = L_v, L_w from the Dryden low-altitude model at
//! the reference altitude), sampled on a periodic grid of `GRID`³ nodes spaced `L / 8`
//! (so the box is 8 L: the periodic image adds at most exp(-7) = 0.1 % of correlation at
//! one L). The grid values are drawn exactly with the lattice correlation by circulant
//! embedding: `X = IFFT(sqrt(FFT(c)) * FFT(W))`, `W` white noise, `c` the correlation at the
//! minimum-image distances. Between nodes the field is interpolated trilinearly, which
//! keeps the lattice's covariance `sigma² exp(-r/L)` at lags beyond a cell but removes the
//! sub-cell part of the variance: averaged over a cell the interpolant's variance is
//! `F sigma²`, `F = 8 sum_d C(3,d) (1/3)^(3-d) (1/6)^d rho(sqrt(d) dx)` = 0.905 at
//! dx = L/8, so its standard deviation is 0.95 sigma ([`interpolation_variance`]). We do
//! not rescale: that would put 10 % too much energy into the large scales, which are what
//! moves a formation (scales below a cell, 12 m and more, are filtered by the formation's
//! own seconds-long time constants). The grid is built once on the CPU
//! (f32) and read by both backends. A drone at `p` feels `field(p - a t)`, `a` the mean wind
//! (1 m/s along x when the mean is below 0.5 m/s, so a calm field still evolves): Taylor's
//! frozen turbulence, whose time correlation at a point is `exp(-|a| tau / L)`, the Dryden
//! longitudinal form. (The Dryden transverse components have the form
//! `(1 - r/2L) exp(-r/L)`; ours use the exponential for all three.)

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::sync::Arc;

/// Nodes per axis of the turbulence grid.
pub const GRID: usize = 64;
/// Grid spacing in correlation lengths.
pub const CELLS_PER_L: f64 = 8.0;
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

/// The turbulence grid and what it was built from.
#[derive(Clone, Debug)]
pub struct Turbulence {
    /// Intensity.
    pub intensity: Intensity,
    /// Figures at the reference altitude.
    pub dryden: Dryden,
    /// Reference altitude, m.
    pub altitude_m: f64,
    /// Spacing of the u/v grid and of the w grid, m.
    pub dx: [f64; 2],
    /// Advection velocity of the frozen field, m/s.
    pub advect: glam::DVec3,
    /// `GRID`³ (u, v) pairs, then `GRID`³ w values (f32, as on the GPU).
    pub grid: Arc<Vec<f32>>,
}

/// Index of node (x, y, z) of the periodic grid.
#[inline(always)]
fn node(x: usize, y: usize, z: usize) -> usize {
    (z * GRID + y) * GRID + x
}

/// In-place 3D FFT of a `GRID`³ array (x fastest).
fn fft3(data: &mut [Complex<f64>], inverse: bool) {
    let mut planner = FftPlanner::<f64>::new();
    let fft = if inverse {
        planner.plan_fft_inverse(GRID)
    } else {
        planner.plan_fft_forward(GRID)
    };
    fft.process(data);
    let mut line = vec![Complex::default(); GRID];
    for axis in [GRID, GRID * GRID] {
        for z in 0..GRID {
            for y in 0..GRID {
                // lines along the axis of stride `axis`
                let base = if axis == GRID {
                    z * GRID * GRID + y
                } else {
                    z * GRID + y
                };
                for (k, l) in line.iter_mut().enumerate() {
                    *l = data[base + k * axis];
                }
                fft.process(&mut line);
                for (k, l) in line.iter().enumerate() {
                    data[base + k * axis] = *l;
                }
            }
        }
    }
}

/// Mean variance of the trilinear interpolant of a unit field with correlation
/// `exp(-r/L)` at spacing `dx = L / CELLS_PER_L`, over a cell.
pub fn interpolation_variance() -> f64 {
    let rho = |d: f64| (-(d.sqrt()) / CELLS_PER_L).exp();
    let choose = [1.0, 3.0, 3.0, 1.0];
    8.0 * (0..4)
        .map(|d| {
            choose[d]
                * (1.0f64 / 3.0).powi(3 - d as i32)
                * (1.0f64 / 6.0).powi(d as i32)
                * rho(d as f64)
        })
        .sum::<f64>()
}

/// `count` independent unit-variance fields of correlation `exp(-r/L)` on the grid
/// (spacing L / CELLS_PER_L) from `rng`.
fn unit_fields(count: usize, rng: &mut crate::rng::SplitMix64) -> Vec<Vec<f64>> {
    let n3 = GRID * GRID * GRID;
    let mut c = vec![Complex::default(); n3];
    let img = |k: usize| k.min(GRID - k) as f64;
    for z in 0..GRID {
        for y in 0..GRID {
            for x in 0..GRID {
                let r = (img(x).powi(2) + img(y).powi(2) + img(z).powi(2)).sqrt();
                c[node(x, y, z)] = Complex::new((-r / CELLS_PER_L).exp(), 0.0);
            }
        }
    }
    fft3(&mut c, false);
    let amp: Vec<f64> = c.iter().map(|l| l.re.max(0.0).sqrt()).collect();
    let scale = 1.0 / n3 as f64;
    (0..count)
        .map(|_| {
            let mut w: Vec<Complex<f64>> = (0..n3 / 2)
                .flat_map(|_| {
                    let (a, b) = (rng.uniform().max(1e-300), rng.uniform());
                    let r = (-2.0 * a.ln()).sqrt();
                    let t = std::f64::consts::TAU * b;
                    [
                        Complex::new(r * t.cos(), 0.0),
                        Complex::new(r * t.sin(), 0.0),
                    ]
                })
                .collect();
            fft3(&mut w, false);
            for (x, a) in w.iter_mut().zip(&amp) {
                *x *= *a;
            }
            fft3(&mut w, true);
            w.iter().map(|x| x.re * scale).collect()
        })
        .collect()
}

impl Turbulence {
    /// Builds the field for `intensity` at `altitude_m`, advected by `mean` (m/s), from `seed`.
    pub fn new(intensity: Intensity, altitude_m: f64, mean: glam::DVec3, seed: u64) -> Self {
        let dryden = Dryden::at(intensity, altitude_m);
        let mut rng = crate::rng::SplitMix64::new(seed ^ 0x7475_7262);
        let f = unit_fields(3, &mut rng);
        let n3 = GRID * GRID * GRID;
        let mut grid = vec![0f32; 3 * n3];
        for k in 0..n3 {
            grid[2 * k] = (f[0][k] * dryden.sigma_u) as f32;
            grid[2 * k + 1] = (f[1][k] * dryden.sigma_u) as f32;
            grid[2 * n3 + k] = (f[2][k] * dryden.sigma_w) as f32;
        }
        let advect = if mean.length() < 0.5 {
            glam::DVec3::X
        } else {
            mean
        };
        Self {
            intensity,
            dryden,
            altitude_m,
            dx: [dryden.l_u / CELLS_PER_L, dryden.l_w / CELLS_PER_L],
            advect,
            grid: Arc::new(grid),
        }
    }

    /// Control steps between samples of the field at period `dt`: at [`SAMPLE_HZ`], held in
    /// between. The field is linear within a cell of L/8 >= 1.25 m (L_w at the 10 ft floor
    /// of the model: 3 m; 12.5 m at 100 m altitude); a drone moving at 8 m/s through a field
    /// advected at 10 m/s crosses 1.8 m in a 0.1 s hold, so holding changes the sampled
    /// wind by at most that fraction of a cell's difference — a few percent of sigma at
    /// show altitudes — at a tenth of the cost of sampling every step.
    pub fn every(&self, dt: f64) -> u32 {
        ((1.0 / (SAMPLE_HZ * dt)).floor() as u32).max(1)
    }

    /// The frozen field's shifts at time `t` for the u/v and the w grid, each reduced
    /// modulo its box (so f32 positions stay exact to the centimetre on the GPU).
    pub fn shifts(&self, t: f64) -> [glam::DVec3; 2] {
        let s = self.advect * t;
        self.dx.map(|dx| {
            let b = dx * GRID as f64;
            glam::DVec3::new(s.x.rem_euclid(b), s.y.rem_euclid(b), s.z.rem_euclid(b))
        })
    }

    /// The turbulent velocity at position `p` (m, relative to the show origin) given the
    /// shifts of [`Turbulence::shifts`].
    #[inline(always)]
    pub fn at(&self, p: glam::DVec3, shifts: &[glam::DVec3; 2]) -> glam::DVec3 {
        let g = &self.grid[..];
        let uv = trilinear::<2>(g, 0, p - shifts[0], self.dx[0]);
        let w = trilinear::<1>(g, 2 * GRID * GRID * GRID, p - shifts[1], self.dx[1]);
        glam::DVec3::new(uv[0], uv[1], w[0])
    }
}

/// Cells added to every grid coordinate so that it is positive and truncation is the floor
/// (a multiple of `GRID`, so the periodic index is unchanged; positions to ±6e7 cells).
const POSITIVE: f64 = (GRID << 20) as f64;

/// Trilinear interpolation of a periodic grid of spacing `dx` at `q`: `C` channels
/// interleaved from `base` in `g` (stride `C` per node).
#[inline(always)]
fn trilinear<const C: usize>(g: &[f32], base: usize, q: glam::DVec3, dx: f64) -> [f64; C] {
    let m = GRID - 1;
    let cell = |v: f64| {
        let c = v / dx + POSITIVE;
        let i = c as u64;
        ((i as usize) & m, c - i as f64)
    };
    let ((x0, tx), (y0, ty), (z0, tz)) = (cell(q.x), cell(q.y), cell(q.z));
    let (x1, y1, z1) = ((x0 + 1) & m, (y0 + 1) & m, (z0 + 1) & m);
    let mut out = [0.0; C];
    for (z, wz) in [(z0, 1.0 - tz), (z1, tz)] {
        for (y, wy) in [(y0, 1.0 - ty), (y1, ty)] {
            let w = wz * wy;
            let a = base + C * node(x0, y, z);
            let b = base + C * node(x1, y, z);
            for (c, o) in out.iter_mut().enumerate() {
                *o += w * ((1.0 - tx) * g[a + c] as f64 + tx * g[b + c] as f64);
            }
        }
    }
    out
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
    fn trilinear_interpolation_keeps_0_905_of_the_variance_at_l_over_8() {
        // The figure wind.rs and the README quote (standard deviation 0.95 of Dryden's).
        let f = interpolation_variance();
        assert!((f - 0.9046).abs() < 1e-3, "{f}");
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
