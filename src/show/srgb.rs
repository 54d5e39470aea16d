//! Linear light to 8-bit sRGB: the formula, and a table of the 255 levels where its byte
//! steps up, so the export's colour blends read a byte by comparison instead of a power.

use std::sync::OnceLock;

/// A linear light level in 0..1 as an 8-bit sRGB value (IEC 61966-2-1's transfer curve,
/// `render::srgb_encode_f32`: the frames' curve in f32).
pub fn srgb8(x: f32) -> u8 {
    (crate::render::srgb_encode_f32(x) * 255.0).round() as u8
}

/// Where [`srgb8`] steps up: `steps[v - 1]` is the least `x` in `0..=1` with
/// `srgb8(x) >= v`, found by bisection over the floats' bits (positive floats order as
/// their bits). The table equals the formula wherever the formula never steps down, which
/// `tests::the_table_is_the_formula_everywhere` checks on every float in `0..=1`.
pub struct Srgb8Steps {
    steps: [f32; 255],
}

impl Srgb8Steps {
    /// The table, built once (255 bisections of 30 halvings: well under a millisecond).
    pub fn get() -> &'static Self {
        static STEPS: OnceLock<Srgb8Steps> = OnceLock::new();
        STEPS.get_or_init(|| {
            let mut steps = [0f32; 255];
            for (k, s) in steps.iter_mut().enumerate() {
                let v = k as u8 + 1;
                let (mut lo, mut hi) = (0u32, 1f32.to_bits());
                while hi - lo > 1 {
                    let mid = lo + (hi - lo) / 2;
                    if srgb8(f32::from_bits(mid)) >= v {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                *s = f32::from_bits(hi);
            }
            Srgb8Steps { steps }
        })
    }

    /// [`srgb8`]`(x)`, with the byte `last` and its range `[lo, hi)` remembered between calls
    /// (a colour blend moves little from one row to the next: the search walks from there).
    #[inline(always)]
    pub fn byte(&self, x: f32, last: &mut LastByte) -> u8 {
        if x >= last.lo && x < last.hi {
            return last.v;
        }
        if x.is_nan() {
            return srgb8(x);
        }
        let x = x.clamp(0.0, 1.0);
        let st = &self.steps;
        // v: how many steps are at or below x.
        let v = if last.lo <= last.hi {
            let mut v = last.v as usize;
            while v < st.len() && st[v] <= x {
                v += 1;
            }
            while v > 0 && st[v - 1] > x {
                v -= 1;
            }
            v
        } else {
            st.partition_point(|&s| s <= x)
        };
        let lo = if v == 0 { f32::NEG_INFINITY } else { st[v - 1] };
        let hi = st.get(v).copied().unwrap_or(f32::INFINITY);
        *last = LastByte { v: v as u8, lo, hi };
        v as u8
    }
}

/// A byte [`Srgb8Steps::byte`] gave and the inputs that give it.
#[derive(Clone, Copy, Debug)]
pub struct LastByte {
    v: u8,
    lo: f32,
    hi: f32,
}

impl Default for LastByte {
    /// Remembers nothing (an empty range).
    fn default() -> Self {
        LastByte {
            v: 0,
            lo: f32::INFINITY,
            hi: f32::NEG_INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn check(t: &Srgb8Steps, x: f32, last: &mut LastByte) {
        assert_eq!(t.byte(x, last), srgb8(x), "x = {x:e} ({:#x})", x.to_bits());
    }

    /// The table gives the formula's byte 4,096 floats either side of every step, at the
    /// ends, outside `0..=1`, for NaN, and at a million draws, both with the byte remembered
    /// from the previous call and from none.
    #[test]
    fn the_table_is_the_formula() {
        let t = Srgb8Steps::get();
        let mut last = LastByte::default();
        for &s in &t.steps {
            let b = s.to_bits();
            for x in (b - 4096..b + 4096).map(f32::from_bits) {
                check(t, x, &mut last);
                check(t, x, &mut LastByte::default());
            }
        }
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            2.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ] {
            check(t, x, &mut last);
            check(t, x, &mut LastByte::default());
        }
        let mut rng = SplitMix64::new(11);
        for _ in 0..1_000_000 {
            let x = (rng.uniform() * 1.2 - 0.1) as f32;
            check(t, x, &mut last);
        }
        assert!(t.steps.windows(2).all(|w| w[0] < w[1]), "steps rise");
    }

    /// Every float in `0..=1` (about a billion; 2.8 s on two cores in a release build, every
    /// 61st in a debug build).
    #[test]
    fn the_table_is_the_formula_everywhere() {
        let t = Srgb8Steps::get();
        let end = 1f32.to_bits();
        let stride = if cfg!(debug_assertions) { 61 } else { 1 };
        std::thread::scope(|sc| {
            for part in 0..2u32 {
                sc.spawn(move || {
                    let mut last = LastByte::default();
                    for b in (part * stride..=end).step_by(2 * stride as usize) {
                        let x = f32::from_bits(b);
                        assert_eq!(t.byte(x, &mut last), srgb8(x), "{x:e}");
                    }
                });
            }
        });
    }
}
