//! Counter-based random numbers: pure functions of (seed, drone, step, stream), computed in
//! u32 arithmetic so that `shaders/common.wgsl` (`pcg`, `hash4`, `uniform01`) gives the very
//! same bits on the GPU (DESIGN §9). Decisions (a link down, a failure) compare the raw
//! bits with a u32 threshold, so both backends take them identically; Gaussians go through
//! Box-Muller and agree to f32 rounding.

/// Stream of the position-error innovations (4 uniforms per drone and step: 4j .. 4j+3).
pub const STREAM_NOISE: u32 = 0x1000;
/// Stream of the common position-error part (drone index `u32::MAX`).
pub const STREAM_COMMON: u32 = 0x2000;
/// Salt of the link-drop draws (the seed is xored with it; the drone pair and step follow).
pub const SALT_LINK: u32 = 0x9e37_79b9;
/// Stream of the random failure times.
pub const STREAM_FAIL: u32 = 0x3000;

/// PCG hash (O'Neill; the "pcg" of Jarzynski & Olano 2020): one 32-bit permutation.
#[inline(always)]
pub fn pcg(v: u32) -> u32 {
    let s = v.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let w = ((s >> ((s >> 28) + 4)) ^ s).wrapping_mul(277_803_737);
    (w >> 22) ^ w
}

/// Hash of four words, chained through [`pcg`].
#[inline(always)]
pub fn hash4(a: u32, b: u32, c: u32, d: u32) -> u32 {
    pcg(d ^ pcg(c ^ pcg(b ^ pcg(a))))
}

/// The scenario seed folded to 32 bits.
pub fn seed32(seed: u64) -> u32 {
    (seed ^ (seed >> 32)) as u32
}

/// A uniform in (0, 1) from the top 24 bits (exact in f32 as in f64).
#[inline(always)]
pub fn uniform01(h: u32) -> f64 {
    ((h >> 8) as f64 + 0.5) * (1.0 / 16_777_216.0)
}

/// The u32 threshold of probability `p` (a draw `h < threshold` has probability ~p).
pub fn threshold(p: f64) -> u32 {
    (p.clamp(0.0, 1.0) * 4_294_967_296.0).min(4_294_967_295.0) as u32
}

/// Three unit-variance, near-normal draws for `drone` at `step` in `stream`: each the
/// Irwin-Hall sum of four 16-bit uniforms, `sqrt(3) (u1 + u2 + u3 + u4 - 2)` (bounded at
/// ±3.46, kurtosis 2.7 instead of 3), from one [`hash4`] and five [`pcg`] steps. A tenth of
/// the cost of Box-Muller, whose logs and cosines cost more than the rest of the world
/// per drone and step; the position error is a Gauss-Markov process, whose spectrum and
/// variance these draws give exactly.
#[inline(always)]
pub fn gauss3(seed: u32, drone: u32, step: u32, stream: u32) -> [f64; 3] {
    let mut h = hash4(seed, drone, step, stream);
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let h2 = pcg(h);
        let s = (h & 0xffff) + (h >> 16) + (h2 & 0xffff) + (h2 >> 16);
        *o = 1.732_050_807_568_877_2 * ((s as f64 + 2.0) * (1.0 / 65_536.0) - 2.0);
        h = if k < 2 { pcg(h2) } else { h2 };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_and_gaussians_have_the_right_moments() {
        let n = 200_000u32;
        let (mut s, mut s2) = (0.0, 0.0);
        let mut below = 0u32;
        for k in 0..n {
            let g = gauss3(7, k, 3, STREAM_NOISE);
            s += g[0] + g[1] + g[2];
            s2 += g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
            below += (hash4(7, k, 1, 2) < threshold(0.3)) as u32;
        }
        let m = 3.0 * n as f64;
        // 600k normals: the mean's standard error is 1.3e-3, the variance's 1.8e-3.
        assert!((s / m).abs() < 0.006, "mean {}", s / m);
        assert!((s2 / m - 1.0).abs() < 0.01, "variance {}", s2 / m);
        // 200k Bernoulli(0.3): standard error 1.0e-3.
        assert!((below as f64 / n as f64 - 0.3).abs() < 0.005);
    }
}
