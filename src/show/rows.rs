//! The export's rows as text: numbers written straight into one row's bytes (what `{:.3}`
//! and `{}` write), and the row copied into its file once; the per-number writers beside
//! them are the reference and the path for values too large for a row.

/// Bytes one row can hold: a time (at most 24), six numbers of at most 18 bytes (a sign, 13
/// integer digits below [`ROW_LIMIT`], a point and three decimals), a colour (11) and their
/// separators fit with room.
const ROW_BYTES: usize = 256;

use glam::DVec3;

/// Largest magnitude a row writes itself, m (or m/s): its thousandths are below 1e15, exact
/// in an i64 and in the f64 they are rounded in. Larger values take [`push_milli`].
pub const ROW_LIMIT: f64 = 1e12;

/// One row being written: bytes and how many are used.
pub struct Row {
    buf: [u8; ROW_BYTES],
    len: usize,
}

impl Default for Row {
    fn default() -> Self {
        Self::new()
    }
}

impl Row {
    /// An empty row.
    pub fn new() -> Self {
        Self {
            buf: [0; ROW_BYTES],
            len: 0,
        }
    }

    /// Empties the row for the next (its bytes are written over, not cleared).
    #[inline(always)]
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Whether a row can write `x` with [`Row::milli`] (finite, below [`ROW_LIMIT`]).
    pub fn fits(x: f64) -> bool {
        x.abs() < ROW_LIMIT
    }

    /// The row's text so far.
    pub fn bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    /// Appends the row to `s`: short rows by a fixed-size copy of 64 bytes then cut back
    /// (inline, where a copy of the row's own length is a library call).
    #[inline(always)]
    pub fn end(&self, s: &mut Vec<u8>) {
        if self.len <= 64 {
            let at = s.len();
            s.extend_from_slice(&self.buf[..64]);
            s.truncate(at + self.len);
        } else {
            s.extend_from_slice(self.bytes());
        }
    }

    /// Appends one byte.
    #[inline(always)]
    pub fn byte(&mut self, b: u8) {
        self.buf[self.len] = b;
        self.len += 1;
    }

    /// Appends `b` (at most what is left of the row: the caller's own short text).
    #[inline(always)]
    pub fn text(&mut self, b: &[u8]) {
        self.buf[self.len..self.len + b.len()].copy_from_slice(b);
        self.len += b.len();
    }

    /// Appends `x` in decimal, as [`push_uint`] does: below a thousand (most of a show's
    /// numbers) from one table entry, else three digits at a time.
    #[inline(always)]
    pub fn uint(&mut self, mut x: u64) {
        if x < 1000 {
            let e = &LEFT[x as usize];
            self.buf[self.len..self.len + 3].copy_from_slice(&e[..3]);
            self.len += e[3] as usize;
            return;
        }
        let end = self.len + x.checked_ilog10().map_or(1, |l| l as usize + 1);
        let mut k = end;
        while x >= 1000 {
            let q = x / 1000;
            k -= 3;
            self.buf[k..k + 3].copy_from_slice(&TRIPLES[(x - 1000 * q) as usize]);
            x = q;
        }
        let t = &TRIPLES[x as usize];
        match k - self.len {
            1 => self.buf[self.len] = t[2],
            2 => self.buf[self.len..self.len + 2].copy_from_slice(&t[1..]),
            _ => self.buf[self.len..self.len + 3].copy_from_slice(t),
        }
        self.len = end;
    }

    /// Appends `x` with three decimals, as [`push_milli`] does; `x` must [`Row::fits`].
    #[inline(always)]
    pub fn milli(&mut self, x: f64) {
        debug_assert!(Self::fits(x));
        let m = round_half_away(x * 1000.0);
        if m < 0 {
            self.byte(b'-');
        }
        let a = m.unsigned_abs();
        let q = a / 1000;
        self.uint(q);
        let f = TRIPLES[(a - 1000 * q) as usize];
        self.text(&[b'.', f[0], f[1], f[2]]);
    }

    /// Appends the 8-bit colour `c` as `r,g,b`, as [`push_rgb`] does.
    #[inline(always)]
    pub fn rgb(&mut self, c: [u8; 3]) {
        self.uint(c[0] as u64);
        self.byte(b',');
        self.uint(c[1] as u64);
        self.byte(b',');
        self.uint(c[2] as u64);
    }
}

/// `"000"` to `"999"`: the digits of every number below a thousand.
static TRIPLES: [[u8; 3]; 1000] = {
    let mut t = [[0u8; 3]; 1000];
    let mut k = 0;
    while k < 1000 {
        t[k] = [
            b'0' + (k / 100) as u8,
            b'0' + (k / 10 % 10) as u8,
            b'0' + (k % 10) as u8,
        ];
        k += 1;
    }
    t
};

/// Every number below a thousand as its digits from the left, then how many there are:
/// `"7\0\0", 1`, `"42\0", 2`, `"123", 3`.
static LEFT: [[u8; 4]; 1000] = {
    let mut t = [[0u8; 4]; 1000];
    let mut k = 0;
    while k < 1000 {
        let d = TRIPLES[k];
        t[k] = if k >= 100 {
            [d[0], d[1], d[2], 3]
        } else if k >= 10 {
            [d[1], d[2], 0, 2]
        } else {
            [d[2], 0, 0, 1]
        };
        k += 1;
    }
    t
};

/// `y.round() as i64` (halves away from zero) for `|y| < 2^62`, without the library call
/// `round` is on x86-64's baseline: the fraction `y - trunc(y)` is exact (it is `y`'s own
/// low bits), so comparing it with one half decides as `round` does.
#[inline(always)]
fn round_half_away(y: f64) -> i64 {
    let i = y as i64;
    let f = y - i as f64;
    i + (f >= 0.5) as i64 - (f <= -0.5) as i64
}

/// A drone's rows after their time: `,x,y,z,r,g,b`, and in wind `,wind_x,wind_y,wind_z`,
/// written once while the drone holds (the same position, light and wind as the row
/// before: the same text) and copied after each instant's time.
#[derive(Default)]
pub struct Rows {
    rest: Row,
    last: Option<(DVec3, [u8; 3], Option<DVec3>)>,
}

impl Rows {
    /// Appends the row `time` (its text in [`TimeColumn::padded`]'s form), position `p` (m),
    /// light `c`, wind `w` (m/s) to `s`; false, with nothing written, where a value does
    /// not fit a row (the caller then writes it number by number).
    #[inline(always)]
    pub fn push(
        &mut self,
        s: &mut Vec<u8>,
        time: (&[u8; 24], usize),
        p: DVec3,
        c: [u8; 3],
        w: Option<DVec3>,
    ) -> bool {
        if self.last != Some((p, c, w)) {
            let fits = |v: DVec3| v.to_array().into_iter().all(Row::fits);
            if !(fits(p) && w.is_none_or(fits)) {
                self.last = None;
                return false;
            }
            let r = &mut self.rest;
            r.clear();
            for x in p.to_array() {
                r.byte(b',');
                r.milli(x);
            }
            r.byte(b',');
            r.rgb(c);
            for x in w.iter().flat_map(|w| w.to_array()) {
                r.byte(b',');
                r.milli(x);
            }
            r.byte(b'\n');
            self.last = Some((p, c, w));
        }
        let at = s.len();
        s.extend_from_slice(time.0);
        s.truncate(at + time.1.min(24));
        self.rest.end(s);
        true
    }
}

/// Each instant's time column, written once for every drone's file.
pub struct TimeColumn {
    /// Each time's text: its bytes and how many are used.
    text: Vec<([u8; 24], u8)>,
}

impl TimeColumn {
    /// Seconds with three decimals (`t` of the plain CSV); None where a time does not fit
    /// a row (every row then takes the per-number path).
    pub fn seconds(ts: &[f64]) -> Option<Self> {
        if !ts.iter().all(|&t| Row::fits(t)) {
            return None;
        }
        Some(Self::from_rows(ts.iter().map(|&t| {
            let mut r = Row::new();
            r.milli(t);
            r
        })))
    }

    /// Whole milliseconds (Skybrush's `Time_msec`).
    pub fn millis(ms: &[u64]) -> Self {
        Self::from_rows(ms.iter().map(|&m| {
            let mut r = Row::new();
            r.uint(m);
            r
        }))
    }

    fn from_rows(rows: impl Iterator<Item = Row>) -> Self {
        let text = rows
            .map(|r| {
                let mut b = [0; 24];
                b[..r.len].copy_from_slice(r.bytes());
                (b, r.len as u8)
            })
            .collect();
        Self { text }
    }

    /// Instant `k`'s text as 24 bytes and how many of them are its own.
    #[inline(always)]
    pub fn padded(&self, k: usize) -> (&[u8; 24], usize) {
        let (b, n) = &self.text[k];
        (b, *n as usize)
    }
}

/// `x` rounded to thousandths, negative zero as zero: what `{}` writes of it is the shortest
/// text with at most three decimals (`3`, `3.085`). The `.skyc` JSON's numbers and the
/// safety verdict's limits are written so.
pub fn thousandths(x: f64) -> f64 {
    let r = (x * 1000.0).round() / 1000.0;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// Appends `x` with three decimals (what `{:.3}` writes, without its exact-decimal
/// slow path: the value is rounded to an integer of thousandths first).
pub fn push_milli(s: &mut Vec<u8>, x: f64) {
    let m = (x * 1000.0).round();
    if !m.is_finite() || m.abs() >= 9e15 {
        s.extend_from_slice(format!("{x:.3}").as_bytes());
        return;
    }
    let m = m as i64;
    if m < 0 {
        s.push(b'-');
    }
    let a = m.unsigned_abs();
    push_uint(s, a / 1000);
    let f = a % 1000;
    let digit = |d: u64| b'0' + d as u8;
    let digits = [b'.', digit(f / 100), digit(f / 10 % 10), digit(f % 10)];
    s.extend_from_slice(&digits);
}

/// Appends `x` in decimal (what `{}` writes, without the formatter's machinery).
pub fn push_uint(s: &mut Vec<u8>, mut x: u64) {
    let mut buf = [0u8; 20];
    let mut k = buf.len();
    loop {
        k -= 1;
        buf[k] = b'0' + (x % 10) as u8;
        x /= 10;
        if x == 0 {
            break;
        }
    }
    s.extend_from_slice(&buf[k..]);
}

/// Appends the 8-bit colour `c` as `r,g,b`.
pub fn push_rgb(s: &mut Vec<u8>, c: [u8; 3]) {
    for (k, x) in c.into_iter().enumerate() {
        if k > 0 {
            s.push(b',');
        }
        push_uint(s, x as u64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn thousandths_read_as_the_formatter_writes_them() {
        for x in [
            0.0,
            1.0,
            -1.0,
            0.0004,
            -0.0004,
            12.3456,
            -987.654321,
            1e6 + 0.25,
            150.0,
        ] {
            let mut s = Vec::new();
            push_milli(&mut s, x);
            let want = format!("{x:.3}");
            let s = String::from_utf8(s).unwrap();
            let same = s == want || (s.parse::<f64>().unwrap() - x).abs() <= 5e-4;
            assert!(same, "{x}: {s} vs {want}");
        }
        let mut s = Vec::new();
        push_milli(&mut s, -0.0004);
        assert_eq!(s, b"0.000", "no negative zero");
    }

    /// The rounding is `round`'s on halves, near halves, both signs and large values.
    #[test]
    fn rounding_halves_away_from_zero_as_round_does() {
        let mut ys = vec![0.0, -0.0, 0.5, -0.5, 1.5, -1.5, 2.5, 0.49999999999999994];
        for k in [1.0, 7.0, 1e3, 123456.0, 2f64.powi(52), 2f64.powi(53), 1e15] {
            for d in [-0.5, 0.5, -0.25, 0.75] {
                ys.extend([k + d, -(k + d), f64::from_bits((k + d).to_bits() + 1)]);
                ys.push(f64::from_bits((k + d).to_bits() - 1));
            }
        }
        for y in ys {
            assert_eq!(round_half_away(y), y.round() as i64, "{y}");
        }
    }

    #[test]
    fn integers_and_colours_read_as_the_formatter_writes_them() {
        let every = (0u64..2000).chain((0..64).map(|k| 1u64 << k));
        for x in every.chain([999_999, 1_000_000, 123_456_789, u64::MAX]) {
            let mut s = Vec::new();
            push_uint(&mut s, x);
            assert_eq!(s, x.to_string().as_bytes());
            let mut r = Row::new();
            r.uint(x);
            assert_eq!(r.bytes(), x.to_string().as_bytes());
        }
        let mut s = Vec::new();
        push_rgb(&mut s, [0, 128, 255]);
        assert_eq!(s, b"0,128,255");
        let mut r = Row::new();
        r.rgb([0, 128, 255]);
        assert_eq!(r.bytes(), b"0,128,255");
    }

    /// A row writes what the per-number writers write, byte for byte: values of every
    /// magnitude up to the row's limit, both signs, halves of a thousandth and powers of ten
    /// (where the digit count changes), and a row of the longest numbers fits.
    #[test]
    fn a_row_writes_what_the_number_writers_write() {
        let mut rng = SplitMix64::new(7);
        let mut xs = vec![0.0, -0.0, 0.0005, -0.0005, 0.0015, 999.9995, -999.9995];
        for e in -4..12 {
            let p = 10f64.powi(e);
            xs.extend([p, -p, p - 0.0005, p + 0.0005, p * (1.0 - 1e-16)]);
        }
        for _ in 0..20_000 {
            let e = -4.0 + 15.99 * rng.uniform();
            let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            xs.push(sign * 10f64.powf(e));
        }
        for &x in xs.iter().filter(|x| Row::fits(**x)) {
            let mut s = Vec::new();
            push_milli(&mut s, x);
            let mut r = Row::new();
            r.milli(x);
            assert_eq!(r.bytes(), &s[..], "{x}");
        }
        // The longest row (the time and six numbers near the limit, a white light), a short
        // one, a held one (the same text again) and one too large for a row.
        let big = -(ROW_LIMIT - 1.0);
        let col = TimeColumn::seconds(&[big, 12.5]).unwrap();
        let b = "-999999999999.000";
        let want = format!("{b},{b},{b},{b},255,255,255,{b},{b},{b}\n");
        let (mut got, mut rows) = (Vec::new(), Rows::default());
        let far = DVec3::splat(big);
        assert!(rows.push(&mut got, col.padded(0), far, [255; 3], Some(far)));
        assert_eq!(String::from_utf8_lossy(&got), want, "the longest row");
        let p = DVec3::new(1.25, -0.0004, 150.0);
        for _ in 0..2 {
            got.clear();
            assert!(rows.push(&mut got, col.padded(1), p, [0, 128, 255], None));
            assert_eq!(
                got, b"12.500,1.250,0.000,150.000,0,128,255\n",
                "a short row"
            );
        }
        let too_far = DVec3::new(0.0, ROW_LIMIT, 0.0);
        assert!(!rows.push(&mut got, col.padded(1), too_far, [0; 3], None));
        assert!(!rows.push(&mut got, col.padded(1), p, [0; 3], Some(DVec3::NAN)));
        assert_eq!(
            got, b"12.500,1.250,0.000,150.000,0,128,255\n",
            "nothing written"
        );
        assert!(TimeColumn::seconds(&[1.0, ROW_LIMIT]).is_none());
        let col = TimeColumn::millis(&[0, 1500, u64::MAX]);
        let (b, n) = col.padded(2);
        assert_eq!(b[..n], b"18446744073709551615"[..]);
    }
}
