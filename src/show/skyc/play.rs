//! Playing a `.skyc`'s curves and lights back (DESIGN §11): a drone's Bézier trajectory at a
//! time, and its light bytecode decoded into pieces of held or faded colour. Every opcode of
//! Skybrush's light program format version 1 is known; anything else is an error naming its
//! byte offset.

use super::bezier::bezier;
use glam::DVec3;

/// One Bézier segment of a trajectory: from the previous point's time and position to
/// `t1`, `p1`, through `controls` (none: a line; one: quadratic; two: cubic; more: the
/// Bézier of that degree).
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// End time, s (absolute: `takeoffTime` added).
    pub t1: f64,
    /// End point, m.
    pub p1: DVec3,
    /// Control points, m.
    pub controls: Vec<DVec3>,
}

/// A drone's trajectory: where it is at `t0`, then its pieces in time order.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Start time, s.
    pub t0: f64,
    /// Start point, m.
    pub p0: DVec3,
    /// The pieces, times non-decreasing.
    pub pieces: Vec<Piece>,
}

impl Trajectory {
    /// End time, s.
    pub fn t_end(&self) -> f64 {
        self.pieces.last().map_or(self.t0, |p| p.t1)
    }

    /// End point, m.
    pub fn p_end(&self) -> DVec3 {
        self.pieces.last().map_or(self.p0, |p| p.p1)
    }

    /// Position at each of `times` (non-decreasing), m: the start point before `t0`, the
    /// end point after the last piece, as Skybrush's player holds them.
    pub fn positions(&self, times: &[f64], out: &mut Vec<DVec3>) {
        let mut k = 0usize;
        let mut start = (self.t0, self.p0);
        for &t in times {
            while k < self.pieces.len() && self.pieces[k].t1 < t {
                start = (self.pieces[k].t1, self.pieces[k].p1);
                k += 1;
            }
            out.push(match self.pieces.get(k) {
                Some(pc) if t >= start.0 && pc.t1 > start.0 => {
                    let u = ((t - start.0) / (pc.t1 - start.0)).clamp(0.0, 1.0);
                    bezier(start.1, &pc.controls, pc.p1, u)
                }
                Some(_) if t < self.t0 => self.p0,
                Some(pc) => pc.p1,
                None => self.p_end(),
            });
        }
    }
}

/// The bytecode's time unit, s (frames at 50 fps).
const FRAME_S: f64 = 0.02;
/// Most commands one program may run (loops unrolled) before it is refused.
const MAX_COMMANDS: usize = 2_000_000;

/// A piece of light: from `t0` to `t1` the colour goes linearly from `c0` to `c1` (equal for
/// a held colour), 8-bit sRGB levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Start, s.
    pub t0: f64,
    /// End, s.
    pub t1: f64,
    /// Colour at the start.
    pub c0: [f64; 3],
    /// Colour at the end.
    pub c1: [f64; 3],
}

/// A decoded light program: its pieces in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Lights {
    /// The pieces.
    pub pieces: Vec<Light>,
}

impl Lights {
    /// Constant white, what Skybrush plays for a drone without a program.
    pub fn white() -> Self {
        Self {
            pieces: vec![Light {
                t0: 0.0,
                t1: 0.0,
                c0: [255.0; 3],
                c1: [255.0; 3],
            }],
        }
    }

    /// Colour (8-bit sRGB levels) at each of `times` (non-decreasing): black before the
    /// program starts, its last colour after it ends.
    pub fn colors(&self, times: &[f64], out: &mut Vec<[f64; 3]>) {
        let mut k = 0usize;
        for &t in times {
            while k + 1 < self.pieces.len() && self.pieces[k].t1 <= t {
                k += 1;
            }
            out.push(match self.pieces.get(k) {
                None => [0.0; 3],
                Some(p) if t <= p.t0 => p.c0,
                Some(p) if t >= p.t1 => p.c1,
                Some(p) => {
                    let u = (t - p.t0) / (p.t1 - p.t0);
                    [0, 1, 2].map(|c| p.c0[c] + u * (p.c1[c] - p.c0[c]))
                }
            });
        }
    }
}

/// Decodes a light program (Skybrush's version 1 bytecode) up to `horizon_s` seconds; the
/// error says what is wrong and at which byte.
pub fn decode(bytes: &[u8], horizon_s: f64) -> Result<Lights, String> {
    let mut at = 0usize;
    let byte = |at: &mut usize, what: &str| -> Result<u8, String> {
        let b = *bytes
            .get(*at)
            .ok_or_else(|| format!("ends at byte {} inside {what}", *at))?;
        *at += 1;
        Ok(b)
    };
    let varuint = |at: &mut usize, what: &str| -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = byte(at, what)?;
            v |= u64::from(b & 0x7f) << shift;
            if b < 0x80 {
                return Ok(v);
            }
        }
        Err(format!(
            "a varint longer than 64 bits in {what} (byte {})",
            *at
        ))
    };
    let mut out = Lights::default();
    let (mut t, mut color) = (0.0f64, [0.0f64; 3]);
    let mut push = |t: &mut f64, color: &mut [f64; 3], to: [f64; 3], frames: u64, fade: bool| {
        let t1 = *t + frames as f64 * FRAME_S;
        let c0 = if fade { *color } else { to };
        out.pieces.push(Light {
            t0: *t,
            t1,
            c0,
            c1: to,
        });
        *t = t1;
        *color = to;
    };
    let mut loops: Vec<(usize, Option<u32>)> = Vec::new();
    let mut commands = 0usize;
    while at < bytes.len() && t <= horizon_s {
        commands += 1;
        if commands > MAX_COMMANDS {
            return Err(format!(
                "runs more than {MAX_COMMANDS} commands before {horizon_s:.1} s (a loop without duration?)"
            ));
        }
        let start = at;
        let op = byte(&mut at, "a command")?;
        let rgb = |at: &mut usize| -> Result<[f64; 3], String> {
            Ok([
                byte(at, "a colour")? as f64,
                byte(at, "a colour")? as f64,
                byte(at, "a colour")? as f64,
            ])
        };
        match op {
            0 => break,
            1 => {}
            2 => {
                let d = varuint(&mut at, "SLEEP")?;
                let c = color;
                push(&mut t, &mut color, c, d, false);
            }
            3 => {
                let until = varuint(&mut at, "WAIT_UNTIL")? as f64 * FRAME_S;
                if until > t {
                    let frames = ((until - t) / FRAME_S).round() as u64;
                    let c = color;
                    push(&mut t, &mut color, c, frames, false);
                }
            }
            4 | 8 => {
                let c = rgb(&mut at)?;
                let d = varuint(&mut at, "a colour's duration")?;
                push(&mut t, &mut color, c, d, op == 8);
            }
            5 | 9 => {
                let g = byte(&mut at, "a grey level")? as f64;
                let d = varuint(&mut at, "a grey's duration")?;
                push(&mut t, &mut color, [g; 3], d, op == 9);
            }
            6 | 7 | 10 | 11 => {
                let g = if op == 6 || op == 10 { 0.0 } else { 255.0 };
                let d = varuint(&mut at, "a duration")?;
                push(&mut t, &mut color, [g; 3], d, op >= 10);
            }
            12 => {
                let n = byte(&mut at, "LOOP_BEGIN")?;
                loops.push((at, (n > 0).then_some(u32::from(n))));
            }
            13 => match loops.last_mut() {
                None => return Err(format!("LOOP_END at byte {start} without LOOP_BEGIN")),
                Some((back, left)) => match left {
                    Some(1) => {
                        loops.pop();
                    }
                    Some(n) => {
                        *n -= 1;
                        at = *back;
                    }
                    None => at = *back,
                },
            },
            20 | 21 => {
                byte(&mut at, "a pyro channel")?;
            }
            op => {
                return Err(format!(
                    "unknown command {op} at byte {start} (Skybrush's light bytecode version 1 has 0-13, 20 and 21)"
                ))
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::show::skyc::lights::varuint;

    /// A program of every colour command, a loop and a pyro byte decodes to the pieces it
    /// says, and plays them back at the right colours.
    #[test]
    fn every_opcode_plays_as_written() {
        let mut p = vec![4, 255, 0, 0];
        varuint(&mut p, 50); // red for 1 s
        p.extend([8, 0, 0, 255]);
        varuint(&mut p, 100); // fade to blue over 2 s
        p.extend([12, 2, 6, 25, 7, 25, 13]); // twice: black 0.5 s, white 0.5 s
        p.extend([20, 3, 10, 50, 2, 50, 0, 4, 1, 2, 3, 4]);
        let l = decode(&p, 100.0).unwrap();
        let mut c = Vec::new();
        l.colors(&[0.5, 2.0, 2.99, 3.25, 3.75, 4.25, 4.75, 5.5, 7.0], &mut c);
        assert_eq!(c[0], [255.0, 0.0, 0.0]);
        assert_eq!(c[1], [127.5, 0.0, 127.5]);
        assert!((c[2][2] - 255.0 * 0.995).abs() < 1e-9, "{:?}", c[2]);
        assert_eq!(
            [c[3], c[4], c[5], c[6]],
            [[0.0; 3], [255.0; 3], [0.0; 3], [255.0; 3]]
        );
        assert_eq!(c[7], [127.5; 3], "fade to black from white over 1 s");
        assert_eq!(
            c[8], [0.0; 3],
            "SLEEP holds black; END stops before the last SET"
        );
        assert!(decode(&[4, 1, 2], 10.0).unwrap_err().contains("byte 3"));
        assert!(decode(&[99], 10.0)
            .unwrap_err()
            .contains("unknown command 99"));
        assert!(decode(&[12, 0, 1, 13], 10.0).unwrap_err().contains("loop"));
        assert!(decode(&[13], 10.0).unwrap_err().contains("LOOP_END"));
    }

    /// Quadratic and cubic pieces pass through their ends and their midpoints.
    #[test]
    fn bezier_pieces_pass_their_ends() {
        let (a, b) = (DVec3::ZERO, DVec3::new(4.0, 0.0, 0.0));
        let c = DVec3::new(2.0, 2.0, 0.0);
        assert_eq!(bezier(a, &[c], b, 0.5), DVec3::new(2.0, 1.0, 0.0));
        assert_eq!(bezier(a, &[c, c], b, 0.5), DVec3::new(2.0, 1.5, 0.0));
        let general = bezier(a, &[c, c, c], b, 0.5);
        assert!((general - DVec3::new(2.0, 1.75, 0.0)).length() < 1e-12);
        let tr = Trajectory {
            t0: 1.0,
            p0: a,
            pieces: vec![Piece {
                t1: 3.0,
                p1: b,
                controls: vec![],
            }],
        };
        let mut p = Vec::new();
        tr.positions(&[0.0, 1.0, 2.0, 3.0, 9.0], &mut p);
        assert_eq!(p, [a, a, DVec3::new(2.0, 0.0, 0.0), b, b]);
    }
}
