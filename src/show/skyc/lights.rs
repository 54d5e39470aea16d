//! A drone's planned lights as Skybrush light bytecode (DESIGN §11): on the 20 ms grid the
//! players run on, `SET_COLOR` where the colour holds and `FADE_TO_COLOR` pieces, split in
//! half until the linear fade stays within [`LIGHT_TOL`] levels of the plan at every tick
//! inside, then `END`.

use crate::show::export::light8;
use crate::show::plan::Plan;

/// The bytecode's time unit, s.
pub const TICK_S: f64 = 0.02;
/// Largest difference from the plan a fade may have at a tick inside it, in 8-bit levels.
pub const LIGHT_TOL: f64 = 1.0;
/// Ticks checked inside a piece (all of them when fewer).
const CHECKS: i64 = 32;

/// Opcodes (Skybrush's: 0 END, 4 SET_COLOR, 8 FADE_TO_COLOR).
pub mod op {
    /// End of program.
    pub const END: u8 = 0;
    /// `SET_COLOR r g b duration`.
    pub const SET_COLOR: u8 = 4;
    /// `FADE_TO_COLOR r g b duration`.
    pub const FADE_TO_COLOR: u8 = 8;
}

/// Appends `v` as an unsigned LEB128 varint.
pub fn varuint(out: &mut Vec<u8>, mut v: u64) {
    loop {
        let b = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(b);
            return;
        }
        out.push(b | 0x80);
    }
}

/// One command before encoding: hold `rgb` (`fade` false) or fade to it, for `ticks`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cmd {
    fade: bool,
    rgb: [u8; 3],
    ticks: u64,
}

/// Drone `i`'s light program, and the largest difference from the plan at the ticks it
/// checked, in levels.
pub fn program(plan: &Plan, i: usize) -> (Vec<u8>, f64) {
    let col = |k: i64| light8(plan, i, k as f64 * TICK_S);
    let mut knots: Vec<i64> = plan
        .knots(i)
        .into_iter()
        .map(|t| (t / TICK_S).round() as i64)
        .collect();
    knots.dedup();
    let mut cmds = vec![Cmd {
        fade: false,
        rgb: col(0),
        ticks: 0,
    }];
    let mut worst = 0.0f64;
    for w in knots.windows(2) {
        split(&col, w[0], w[1], &mut cmds, &mut worst);
    }
    let mut out = Vec::with_capacity(6 * cmds.len() + 1);
    for c in cmds {
        out.push(if c.fade {
            op::FADE_TO_COLOR
        } else {
            op::SET_COLOR
        });
        out.extend(c.rgb);
        varuint(&mut out, c.ticks);
    }
    out.push(op::END);
    (out, worst)
}

/// Pieces of ticks `a..b`.
fn split(col: &dyn Fn(i64) -> [u8; 3], a: i64, b: i64, cmds: &mut Vec<Cmd>, worst: &mut f64) {
    if b <= a {
        return;
    }
    let (ca, cb) = (col(a), col(b));
    let step = ((b - a) / CHECKS).max(1);
    let mut err = 0.0f64;
    let mut k = a + step;
    while k < b {
        let u = (k - a) as f64 / (b - a) as f64;
        let c = col(k);
        for ch in 0..3 {
            let lin = ca[ch] as f64 + u * (cb[ch] as f64 - ca[ch] as f64);
            err = err.max((lin - c[ch] as f64).abs());
        }
        k += step;
    }
    if err > LIGHT_TOL && b - a >= 2 {
        let m = a + (b - a) / 2;
        split(col, a, m, cmds, worst);
        split(col, m, b, cmds, worst);
        return;
    }
    *worst = worst.max(err);
    let held = ca == cb && err == 0.0;
    let last = cmds.last_mut().expect("the program starts with its colour");
    if held && !last.fade && last.rgb == ca {
        last.ticks += (b - a) as u64;
    } else {
        cmds.push(Cmd {
            fade: !held,
            rgb: cb,
            ticks: (b - a) as u64,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::varuint;

    /// LEB128 as Skybrush's players read it.
    #[test]
    fn varuints_are_leb128() {
        for (v, want) in [
            (0u64, vec![0u8]),
            (127, vec![0x7f]),
            (128, vec![0x80, 0x01]),
            (300, vec![0xac, 0x02]),
            (45_000, vec![0xc8, 0xdf, 0x02]),
        ] {
            let mut out = Vec::new();
            varuint(&mut out, v);
            assert_eq!(out, want, "{v}");
        }
    }
}
