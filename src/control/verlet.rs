//! Verlet neighbour lists for the CPU safety filter, with its broad phase: each drone's
//! list sorted by distance at the build, so a step reads a drone's neighbours nearest first
//! and stops where none left can matter.
//!
//! **Validity.** The lists are rebuilt when a drone has moved more than `skin / 2` or its
//! velocity has changed by more than [`VERLET_DV_MPS`] since the build (both sensed). Until
//! then every pair within the sensing radius is listed, each pair is at least
//! `r0 - skin` apart (`r0`: its distance at the build), and its relative speed is at most
//! `w_i + 2 VERLET_DV_MPS`, with `w_i` the largest relative speed over drone `i`'s list at
//! the build.
//!
//! **The broad phase** (`cbf.rs`, [`reach`]): a neighbour at `|dp| >= R` with `|dv| <= W`
//! provably cannot bring its half-space within `CBF_SLACK` of binding, so the filter's
//! command is the full scan's; the scan of drone `i`'s sorted list stops at the first entry
//! with `r0 - skin >= R(W, |a_nom|)`.

use super::cbf::{CbfParams, CellGrid, Sensed, CBF_SLACK};

/// Skin of the Verlet lists, m: rebuilt when a drone has moved 1 m (at 8 m/s, every 6
/// control steps at 50 Hz; a hold, far less often).
pub const VERLET_SKIN_M: f64 = 2.0;
/// Velocity change that rebuilds the lists, m/s (at the 4 m/s² acceleration limit, every
/// 6 control steps at 50 Hz).
pub const VERLET_DV_MPS: f64 = 0.5;
/// Margin of the broad phase's bound on the violation, m/s² (covers rounding).
const BROAD_MARGIN: f64 = 1e-6;

/// The broad phase's reach: the distance `R` (m) beyond which a neighbour whose relative
/// speed is at most `w` (m/s) cannot bring its half-space within [`CBF_SLACK`] of binding for
/// a drone whose command plus disturbance is `a` (m/s²), and the least barrier such a
/// neighbour can have (m/s). `None` where no distance is enough (`γ <= 0`).
///
/// With `|dp| = r >= R > D_s`: `x = r - D_s`, so `sq >= S = sqrt(2 a_s (R - D_s))`;
/// `|ṙ| <= w`, so `h = sq + ṙ >= S - w`; and `b = -γ h - a_s ṙ / sq - (|dv|² - ṙ²) / r
/// <= -γ (S - w) + a_s w / S` (the last term is never positive). For `b <= 0` the drone's
/// share (`b / 2`, or `b` next to a failed drone) is at most `b / 2`, and its violation
/// `share - nᵀa_nom <= b / 2 + a`. Asking that to be at most `-(CBF_SLACK + margin)` is the
/// quadratic `γ S² - (γ w + 2 K) S - a_s w >= 0`, `K = CBF_SLACK + a + margin`, whose root
/// is `S* = ((γ w + 2 K) + sqrt((γ w + 2 K)² + 4 γ a_s w)) / 2γ`: `R = D_s + S*² / 2 a_s`.
pub fn reach(w: f64, a: f64, k: &CbfParams) -> Option<(f64, f64)> {
    let kk = CBF_SLACK + a + BROAD_MARGIN;
    if !(k.gamma > 0.0 && k.a_s > 0.0 && kk.is_finite() && w.is_finite()) {
        return None;
    }
    let p = k.gamma * w + 2.0 * kk;
    let s = (p + (p * p + 4.0 * k.gamma * k.a_s * w).sqrt()) / (2.0 * k.gamma);
    Some((k.d_s + s * s / (2.0 * k.a_s), s - w))
}

/// Drone `i`'s part of the lists for one step.
pub struct Listed<'a> {
    /// Its neighbours, nearest first at the build.
    pub list: &'a [u32],
    /// Their distances at the build, m.
    pub r0: &'a [f64],
    /// The largest relative speed it can have to any of them until the next build, m/s.
    pub w_max: f64,
    /// The lists' skin, m.
    pub skin: f64,
}

/// The lists (see the module header).
#[derive(Clone, Debug, Default)]
pub struct Neighbours {
    /// Skin, m (default [`VERLET_SKIN_M`]).
    pub skin: f64,
    /// Positions and velocities at the last build.
    at: Vec<Sensed>,
    /// `list[start[i]..start[i + 1]]`: drone `i`'s listed neighbours, nearest first.
    pub start: Vec<u32>,
    /// The lists.
    pub list: Vec<u32>,
    /// Each entry's distance at the build, m.
    r0: Vec<f64>,
    /// Each drone's largest relative speed over its list at the build, m/s.
    w0: Vec<f64>,
    /// The grid they were built from.
    grid: CellGrid,
    /// Builds so far.
    pub builds: u64,
}

impl Neighbours {
    /// Rebuilds the lists when a drone has moved more than half the skin or changed its
    /// velocity by more than [`VERLET_DV_MPS`] since the last build; returns whether it
    /// rebuilt.
    pub fn update(&mut self, sense: &[Sensed], radius: f64) -> bool {
        if self.skin <= 0.0 {
            self.skin = VERLET_SKIN_M;
        }
        let half2 = 0.25 * self.skin * self.skin;
        let dv2 = VERLET_DV_MPS * VERLET_DV_MPS;
        if self.at.len() == sense.len()
            && sense.iter().zip(&self.at).all(|(s, a)| {
                s.p.distance_squared(a.p) <= half2 && s.v.distance_squared(a.v) <= dv2
            })
        {
            return false;
        }
        let reach = radius + self.skin;
        self.grid.build(sense, reach);
        self.start.clear();
        self.list.clear();
        self.r0.clear();
        self.w0.clear();
        self.start.push(0);
        let mut mine: Vec<(f64, u32)> = Vec::new();
        for (i, me) in sense.iter().enumerate() {
            let grid = &self.grid;
            let mut w2 = 0.0f64;
            mine.clear();
            grid.near(me.p, |q| {
                let (j, other) = (grid.sorted[q], &grid.packed[q]);
                let d2 = other.p.distance_squared(me.p);
                if j as usize != i && d2 < reach * reach {
                    mine.push((d2, j));
                    w2 = w2.max(other.v.distance_squared(me.v));
                }
            });
            mine.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            self.list.extend(mine.iter().map(|m| m.1));
            self.r0.extend(mine.iter().map(|m| m.0.sqrt()));
            self.w0.push(w2.sqrt());
            self.start.push(self.list.len() as u32);
        }
        self.at.clear();
        self.at.extend_from_slice(sense);
        self.builds += 1;
        true
    }

    /// Drone `i`'s listed neighbours, nearest first.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.list[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// Drone `i`'s part of the lists for the filter.
    pub fn listed(&self, i: usize) -> Listed<'_> {
        let (a, b) = (self.start[i] as usize, self.start[i + 1] as usize);
        Listed {
            list: &self.list[a..b],
            r0: &self.r0[a..b],
            w_max: self.w0[i] + 2.0 * VERLET_DV_MPS,
            skin: self.skin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The reach's promise, checked on pairs just beyond it: the violation is at most
    /// `-CBF_SLACK` and the barrier at least the bound, whatever the direction of `dv`.
    #[test]
    fn beyond_the_reach_no_half_space_comes_near_binding() {
        let k = CbfParams {
            d_s: 3.5,
            radius: 12.0,
            a_s: 4.0,
            gamma: 3.0,
        };
        let mut rng = crate::rng::SplitMix64::new(3);
        let mut unit = || {
            let v = DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric());
            v / v.length().max(1e-9)
        };
        for &(w, a) in &[(0.0, 0.0), (0.5, 1.0), (2.0, 4.0), (1.0, 0.2)] {
            let (r, h_least) = reach(w, a, &k).unwrap();
            for _ in 0..2000 {
                let me = Sensed::default();
                let other = Sensed {
                    p: unit() * r * (1.0 + 1e-9),
                    v: unit() * w,
                };
                let a_nom = unit() * a;
                for failed in [false, true] {
                    let (n, share, h) = super::super::cbf::cbf_pair(&me, &other, failed, &k)
                        .expect("within the radius");
                    assert!(share - n.dot(a_nom) <= -CBF_SLACK, "w {w} a {a}");
                    assert!(h >= h_least - 1e-9, "w {w} a {a}: h {h} < {h_least}");
                }
            }
        }
    }
}
