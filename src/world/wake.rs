//! Rotor downwash: the air a multirotor pushes down below it, felt by the drones under it as
//! a downward wind (DESIGN §15). Mirrors `wake_speed` and `wake_at` in
//! `shaders/control.wgsl` (same names, same order).
//!
//! # The model
//! - **At the rotor, momentum theory.** A hovering drone of mass `m` on rotors of total disc
//!   area `A` induces `v_h = sqrt(m g / (2 ρ A))` through its discs; the far wake moves at
//!   `U0 = 2 v_h` through a stream tube contracted to half the area (Leishman, *Principles
//!   of Helicopter Aerodynamics*, 2nd ed. 2006, §2.2). The default show drone (0.28 kg,
//!   four 6-inch rotors): `v_h` = 3.92 m/s, `U0` = 7.84 m/s.
//! - **Below it, a round turbulent jet.** The contracted tube (diameter
//!   `D = √2 · sqrt(A/π)`, the four rotors' wakes taken as one) keeps its speed over a
//!   potential core `z_c = B D`, then its centreline speed decays as `U0 z_c / z` and its
//!   half-width grows as `S z`, with a Gaussian profile across it: the self-similar round
//!   jet with Pope's constants `B = 5.8`, `S = 0.094` (Pope, *Turbulent Flows*, 2000,
//!   §5.1, Table 5.1). Jain et al. (2019, "Modeling of aerodynamic disturbances for
//!   proximity flight of multirotors", ICUAS) measured this shape below small multirotors:
//!   a Gaussian across the wake, a linearly growing width and a centreline decay with
//!   depth; gym-pybullet-drones' `PYB_DW` fits their form.
//! - **Carried by the air.** The wake's air leaves the drone and moves with the air around
//!   it: at depth `z` (reached after `τ(z) = ∫ dz / U_c`) its centre has moved by
//!   `(w - v)_xy τ(z)` from the drone, `w` the wind at the drone and `v` its velocity. A
//!   wind leans the wake downwind; a moving drone leaves its wake behind.
//! - **Where it ends.** Where the air beside the wake moves faster than a quarter of the
//!   wake's own speed the column tapers off, and beyond half of it (a skew of 27° from the
//!   vertical) it is swept aside before it reaches a drone below (our estimate: the
//!   measurements above are in still air). Below the depth where the wake's drag on a
//!   drone (`k U_c²`, the plant's drag coefficient) falls to 2 % of its weight it tapers off
//!   over the last quarter; across it, it ends at three half-widths (0.2 % of the centre).
//!
//! A drone below several others sums their wakes. The wake enters the plant as the wind
//! does: the drag `k |v - w| (v - w)` of the air it flies in, and the autopilot's integrator
//! fights it. What the model leaves out: the lower rotors' thrust lost to the inflow beyond
//! that drag, the wake's tilt with the upper drone's thrust, and the time the air takes to
//! come down (the wake is where the drone is now).

use super::GRAVITY;
use crate::control::cbf::{cell_of, slot_of, CellGrid, Sensed};
use crate::model::multirotor::{Envelope, RHO_AIR};
use glam::{DVec2, DVec3};

/// Decay constant of the round jet's centreline speed, `U_c / U0 = B D / z` (Pope 2000,
/// Table 5.1).
pub const JET_DECAY_B: f64 = 5.8;
/// Spreading rate of the round jet's half-width, `r_½ = S z` (Pope 2000, Table 5.1).
pub const JET_SPREAD_S: f64 = 0.094;
/// The wake ends where its drag on a drone below falls under this share of the drone's
/// weight (our estimate: a push the autopilot absorbs within its position tolerance).
pub const WAKE_END_SHARE: f64 = 0.02;

/// A multirotor's rotor wake, worked out once from its envelope and rotors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wake {
    /// Far-wake speed `U0 = 2 v_h`, m/s.
    pub u0: f64,
    /// Length of the potential core `z_c = B D`, m.
    pub zc: f64,
    /// Half-width of the contracted tube `D / 2`, m.
    pub r0: f64,
    /// Depth below the drone where the wake ends, m.
    pub z_end: f64,
    /// The side of the grid cells the wake is searched through, m: twice as wide as the
    /// wake reaches sideways ([`Wake::reach_xy`]) and at least as deep as it reaches down,
    /// so a drone's search covers at most 2 × 2 × 2 cells.
    pub cell: f64,
}

impl Wake {
    /// The wake of a drone with `envelope` on `rotors` rotors of diameter `rotor_d_m` (m);
    /// None where the wake ends within its own tube (no drone below can feel it).
    pub fn of(envelope: &Envelope, rotors: f64, rotor_d_m: f64) -> Option<Wake> {
        let area = rotors * std::f64::consts::PI * (0.5 * rotor_d_m).powi(2);
        let v_h = (envelope.mass_kg * GRAVITY / (2.0 * RHO_AIR * area)).sqrt();
        let u0 = 2.0 * v_h;
        let d = std::f64::consts::SQRT_2 * (area / std::f64::consts::PI).sqrt();
        let zc = JET_DECAY_B * d;
        let k = envelope.drag_k();
        // k U_end² = share · g; past the core U_c = U0 z_c / z.
        let u_end = (WAKE_END_SHARE * GRAVITY / k.max(1e-12)).sqrt();
        let z_end = if u_end >= u0 { zc } else { zc * u0 / u_end };
        let mut w = Wake {
            u0,
            zc,
            r0: 0.5 * d,
            z_end,
            cell: 0.0,
        };
        w.cell = (2.0 * w.reach_xy()).max(z_end);
        (z_end > w.r0).then_some(w)
    }

    /// Hover induced velocity at the rotor `v_h = U0 / 2`, m/s.
    pub fn v_hover(&self) -> f64 {
        0.5 * self.u0
    }

    /// The centreline speed at depth `dz` (m) below the drone, m/s.
    pub fn centreline(&self, dz: f64) -> f64 {
        self.u0 * (self.zc / dz).min(1.0)
    }

    /// The half-width at depth `dz`, m.
    pub fn half_width(&self, dz: f64) -> f64 {
        self.r0.max(JET_SPREAD_S * dz)
    }

    /// How far sideways from a drone its wake reaches, m: the lean at most half the depth
    /// (the skew cut) plus three half-widths at the end.
    pub fn reach_xy(&self) -> f64 {
        0.5 * self.z_end + 3.0 * self.half_width(self.z_end)
    }

    /// The wake's downward speed at offset `d = p_below - p_source` (m) from a drone whose
    /// air moves at `rel = (w - v)_xy` (m/s) past it; 0 outside the wake.
    #[inline(always)]
    pub fn wake_speed(&self, d: DVec3, rel: DVec2) -> f64 {
        let dz = -d.z;
        if dz <= 0.0 || dz >= self.z_end {
            return 0.0;
        }
        // Beyond the lean's bound (half the depth, the skew cut) and three half-widths.
        let b = self.half_width(dz);
        let reach = 0.5 * dz + 3.0 * b;
        if d.x * d.x + d.y * d.y >= reach * reach {
            return 0.0;
        }
        let uc = self.centreline(dz);
        let skew = (2.0 - 4.0 * rel.length() / uc).clamp(0.0, 1.0);
        if skew <= 0.0 {
            return 0.0;
        }
        // Time for the air to come down to dz: dz / U0 in the core, then dz' = U0 z_c / z.
        let tau = if dz <= self.zc {
            dz / self.u0
        } else {
            (self.zc + (dz * dz - self.zc * self.zc) / (2.0 * self.zc)) / self.u0
        };
        let off = d.truncate() - rel * tau;
        let q = off.length_squared() / (b * b);
        if q >= 9.0 {
            return 0.0;
        }
        let depth = (4.0 * (1.0 - dz / self.z_end)).min(1.0);
        uc * (-std::f64::consts::LN_2 * q).exp() * skew * depth
    }

    /// The downward wind at drone `i` (at `me`, m) from every other drone of `grid` above it
    /// that has not failed, m/s; the grid holds each drone's position and its velocity
    /// relative to its air (`v - w`).
    #[inline(always)]
    pub fn wake_at(
        &self,
        i: usize,
        me: DVec3,
        grid: &CellGrid,
        failed: impl Fn(usize) -> bool,
    ) -> f64 {
        let mut sum = 0.0;
        grid.above(me, self.reach_xy(), self.z_end, |q| {
            let j = grid.sorted[q] as usize;
            let src = &grid.packed[q];
            if j != i && !failed(j) {
                sum += self.wake_speed(me - src.p, -src.v.truncate());
            }
        });
        sum
    }
}

impl CellGrid {
    /// Calls `f(q)` for every entry `q` of `sorted` higher than `p` in the slots of the cells
    /// that meet the box `reach` (m) around `p` sideways and `depth` (m) above it, each slot
    /// once (two cells may share one): every drone in the box is among them, and the
    /// others a shared slot brings lie outside it. Cells twice as wide as `reach` and as
    /// deep as `depth` make it at most 2 × 2 × 2 cells.
    #[inline(always)]
    pub fn above(&self, p: DVec3, reach: f64, depth: f64, mut f: impl FnMut(usize)) {
        let lo = cell_of(p - DVec3::new(reach, reach, 0.0), self.cell);
        let hi = cell_of(p + DVec3::new(reach, reach, depth), self.cell);
        let mut seen = [u32::MAX; 27];
        let mut m = 0;
        let mut bits = 0u32;
        for cz in lo[2]..=hi[2].min(lo[2] + 2) {
            for cy in lo[1]..=hi[1].min(lo[1] + 2) {
                for cx in lo[0]..=hi[0].min(lo[0] + 2) {
                    let s = slot_of([cx, cy, cz], self.mask);
                    let bit = 1u32 << (s & 31);
                    if bits & bit != 0 && seen[..m].contains(&s) {
                        continue;
                    }
                    bits |= bit;
                    seen[m] = s;
                    m += 1;
                    let (st, end) = (self.start[s as usize], self.start[s as usize + 1]);
                    for q in st as usize..end as usize {
                        if self.packed[q].p.z > p.z {
                            f(q);
                        }
                    }
                }
            }
        }
    }
}

/// What the wake grid holds of a drone at `p` (m) moving at `v` (m/s) in wind `w` (m/s).
pub fn source(p: DVec3, v: DVec3, w: DVec3) -> Sensed {
    Sensed { p, v: v - w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_drone_pushes_about_four_metres_a_second() {
        let w = Wake::of(&Envelope::default(), 4.0, 0.1524).unwrap();
        // m g = 2.747 N over 4 π 0.0762² = 0.07297 m²: v_h = sqrt(2.747 / (2.45 · 0.07297)).
        assert!((w.v_hover() - 3.919).abs() < 2e-3, "{}", w.v_hover());
        // D = √2 · 0.1524 = 0.2155 m, z_c = 5.8 D = 1.250 m.
        assert!((w.zc - 1.250).abs() < 2e-3, "{}", w.zc);
        // U_end = sqrt(0.02 g / k) = 2.445 m/s, k = 0.03281 1/m: z_end = 1.250 · 7.838 / 2.445.
        assert!((w.z_end - 4.007).abs() < 5e-3, "{}", w.z_end);
        // 2 m straight below a hovering drone: U0 z_c / 2.
        let u = w.wake_speed(DVec3::new(0.0, 0.0, -2.0), DVec2::ZERO);
        assert!((u - 7.838 * 1.250 / 2.0).abs() < 0.01, "{u}");
        // None above it, none beside it at three half-widths, none past the end.
        assert_eq!(w.wake_speed(DVec3::new(0.0, 0.0, 2.0), DVec2::ZERO), 0.0);
        let b = w.half_width(2.0);
        assert_eq!(
            w.wake_speed(DVec3::new(3.0 * b, 0.0, -2.0), DVec2::ZERO),
            0.0
        );
        assert_eq!(w.wake_speed(DVec3::new(0.0, 0.0, -4.1), DVec2::ZERO), 0.0);
    }

    #[test]
    fn wind_leans_the_wake_downwind() {
        let w = Wake::of(&Envelope::default(), 4.0, 0.1524).unwrap();
        let rel = DVec2::new(1.0, 0.0);
        // At 2 m the air took z_c/U0 + (4 - z_c²)/(2 z_c U0) = 0.3064 s: 0.306 m downwind.
        let tau = (w.zc + (4.0 - w.zc * w.zc) / (2.0 * w.zc)) / w.u0;
        let down = w.wake_speed(DVec3::new(rel.x * tau, 0.0, -2.0), rel);
        let straight = w.wake_speed(DVec3::new(0.0, 0.0, -2.0), rel);
        assert!(down > straight, "{down} {straight}");
        assert!((down - w.centreline(2.0)).abs() < 1e-9);
        // Swept aside in a crosswind of half the wake's speed.
        let strong = DVec2::new(0.5 * w.centreline(2.0), 0.0);
        assert_eq!(w.wake_speed(DVec3::new(0.0, 0.0, -2.0), strong), 0.0);
    }
}

/// Sources a drone's list holds at most; beyond, it searches the grid each step.
pub const WAKE_LIST: usize = 15;

/// Each drone's possible wake sources, kept between steps (the CPU's Verlet lists of the
/// wake, as the safety filter keeps its own): the drones that at the last build were above
/// it within the wake's reach widened by `skin` on every side. Built again once any drone
/// has moved more than half the skin since, so between builds no drone has moved more than
/// half a skin and a source that can reach a drone now is on its list. The GPU searches its
/// grid every step instead; the sums are the same sources.
#[derive(Clone, Debug, Default)]
pub struct WakeLists {
    /// The widening, m.
    pub skin: f64,
    /// The grid of the last build.
    pub grid: CellGrid,
    /// Each drone's position at the last build, m.
    pub at_build: Vec<DVec3>,
    /// Each drone's sources (`len` 255: more than [`WAKE_LIST`], search the grid).
    pub lists: Vec<WakeList>,
}

/// One drone's wake sources.
#[derive(Clone, Copy, Debug, Default)]
pub struct WakeList {
    len: u8,
    ids: [u32; WAKE_LIST],
}

/// The skin of the wake's lists, m (our choice: at hover nothing is rebuilt; a show drone at
/// 8 m/s rebuilds every 3 control periods).
pub const WAKE_SKIN_M: f64 = 1.0;

impl WakeLists {
    /// Lists for `n` drones, none built (every drone's position at the build is at
    /// infinity, so the first step builds them).
    pub fn size_for(&mut self, n: usize) {
        self.skin = WAKE_SKIN_M;
        if self.at_build.len() != n {
            self.at_build = vec![DVec3::INFINITY; n];
            self.lists = vec![WakeList::default(); n];
        }
    }

    /// How far the drones `first..first + air.len()` (at `air`) moved since the build, the
    /// most, m (infinite before the first build).
    pub fn moved(at_build: &[DVec3], air: &[Sensed]) -> f64 {
        air.iter()
            .zip(at_build)
            .map(|(a, b)| a.p.distance_squared(*b))
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// Whether a build is due, from each part's [`WakeLists::moved`].
    pub fn due(skin: f64, moved: impl Iterator<Item = f64>) -> bool {
        moved.fold(0.0, f64::max) > 0.5 * skin
    }

    /// The grid of `air` (every drone) for the lists' build, cells widened by the skin.
    pub fn regrid(grid: &mut CellGrid, wake: &Wake, air: &[Sensed]) {
        grid.build(air, wake.cell + 2.0 * WAKE_SKIN_M);
    }

    /// Fills the lists of drones `first..first + lists.len()` (and their positions at the
    /// build) from the grid of [`WakeLists::regrid`].
    pub fn fill(
        grid: &CellGrid,
        skin: f64,
        wake: &Wake,
        first: usize,
        air: &[Sensed],
        lists: &mut [WakeList],
        at_build: &mut [DVec3],
    ) {
        let (reach, depth) = list_box(wake, skin);
        for (k, (l, b)) in lists.iter_mut().zip(at_build.iter_mut()).enumerate() {
            let i = first + k;
            let me = air[i].p;
            *b = me;
            *l = WakeList::default();
            grid.above(me - DVec3::new(0.0, 0.0, skin), reach, depth, |q| {
                let j = grid.sorted[q] as usize;
                let d = grid.packed[q].p - me;
                // In the box: the cells hold drones beyond it too.
                let inside = d.x * d.x + d.y * d.y < reach * reach && d.z < depth - skin;
                if j == i || !inside || l.len == u8::MAX {
                    return;
                }
                if l.len as usize == WAKE_LIST {
                    l.len = u8::MAX;
                    return;
                }
                l.ids[l.len as usize] = j as u32;
                l.len += 1;
            });
        }
    }
}

/// The box a list covers around its drone: sideways, and from a skin below it to the wake's
/// depth and a skin above, m.
fn list_box(wake: &Wake, skin: f64) -> (f64, f64) {
    (wake.reach_xy() + skin, wake.z_end + 2.0 * skin)
}

/// What the control pass reads of the wake: the lists, their grid and every drone's
/// position and air now.
#[derive(Clone, Copy)]
pub struct WakeView<'a> {
    /// The wake.
    pub wake: Wake,
    /// The lists' skin, m.
    pub skin: f64,
    /// The grid of the lists' build.
    pub grid: &'a CellGrid,
    /// Each drone's sources.
    pub lists: &'a [WakeList],
    /// Each drone's position and its velocity relative to its air now.
    pub air: &'a [Sensed],
}

impl WakeView<'_> {
    /// The downward wind at drone `i` from its sources that have not failed, at their
    /// positions now, m/s.
    #[inline(always)]
    pub fn wake_at(&self, i: usize, failed: impl Fn(usize) -> bool) -> f64 {
        let me = self.air[i].p;
        let mut sum = 0.0;
        let mut add = |j: usize| {
            let src = &self.air[j];
            if src.p.z > me.z && !failed(j) {
                sum += self.wake.wake_speed(me - src.p, -src.v.truncate());
            }
        };
        let l = &self.lists[i];
        if l.len == u8::MAX {
            let (reach, depth) = list_box(&self.wake, self.skin);
            let g = self.grid;
            g.above(me - DVec3::new(0.0, 0.0, self.skin), reach, depth, |q| {
                let j = g.sorted[q] as usize;
                if j != i {
                    add(j);
                }
            });
        } else {
            l.ids[..l.len as usize]
                .iter()
                .for_each(|&j| add(j as usize));
        }
        sum
    }
}
