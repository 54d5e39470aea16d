//! The decentralised safety filter (DESIGN §10; Wang, Ames & Egerstedt 2017): for each
//! neighbour `j` within the sensing radius, the braking-distance barrier of the double
//! integrator
//!
//! `h_ij = sqrt(2 a_s (|dp| - D_s)) + dpᵀdv / |dp|`, `dp = p_i - p_j`, `dv = v_i - v_j`,
//!
//! (`a_s` the relative braking acceleration, `D_s` the safety distance) must satisfy
//! `ḣ >= -γ h`. With `n = dp / |dp|`, `ṙ = nᵀdv`, `x = |dp| - D_s` (held at >= 1 mm):
//!
//! `ḣ = a_s ṙ / sqrt(2 a_s x) + (|dv|² - ṙ²) / |dp| + nᵀ(a_i - a_j)`,
//!
//! so the pair needs `nᵀ(a_i - a_j) >= b = -γ h - a_s ṙ / sqrt(2 a_s x) - (|dv|² - ṙ²)/|dp|`.
//! Each healthy drone takes half (`nᵀ a_i >= b / 2`); next to a failed drone (assumed
//! still) it takes all of `b`. The acceleration is the command plus the disturbance the
//! drone measures (its accelerometer less its command: the wind's force `c_d w`), so a
//! steady wind, which pushes neighbours alike, splits no pair unevenly. Each drone then solves `min |a - a_nom|²` over its half-spaces
//! by Hildreth's dual coordinate ascent: the [`CBF_MAX_CONSTRAINTS`] most threatened ones
//! (ties by neighbour index), in neighbour order, [`CBF_SWEEPS`] sweeps — exact with one
//! active constraint (the closed form), a fixed loop for the GPU otherwise.
//! Neighbours come from a uniform grid of cells, hashed into a power-of-two table
//! ([`CellGrid`]): the GPU builds one as wide as the sensing radius each step and scans it;
//! the CPU keeps Verlet lists ([`Neighbours`]) built from one as wide as radius + skin.
//! Mirrored by `cbf` in `shaders/control.wgsl` and `shaders/grid_*.wgsl`.

use super::verlet::{Listed, Reach};
pub use super::verlet::{Neighbours, VERLET_SKIN_M};
use glam::DVec3;

/// Most half-spaces one drone's filter keeps.
pub const CBF_MAX_CONSTRAINTS: usize = 16;
/// Hildreth sweeps over them.
pub const CBF_SWEEPS: usize = 10;
/// Constraints satisfied by the nominal command with more slack than this (m/s²) are left
/// out (they cannot become active within a few projections).
pub const CBF_SLACK: f64 = 4.0;

/// The filter's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CbfParams {
    /// Safety distance `D_s`: the minimum distance + margin + the position error's bound, m.
    pub d_s: f64,
    /// Sensing radius (and grid cell size), m.
    pub radius: f64,
    /// Relative braking acceleration `a_s`, m/s² (the vehicle's acceleration limit: each
    /// drone of a healthy pair spends half).
    pub a_s: f64,
    /// Class-K gain `γ`, 1/s (default 3: γ = 1 braked planned arrivals into a crush, see docs/theory.md, "Staying apart").
    pub gamma: f64,
    /// The kept volume's vertical scale `min_distance_m / min_vertical_m` (default 1, a
    /// sphere): the filter works in coordinates whose z is multiplied by it ([`to_kept`]),
    /// where the ellipsoid of `limits.min_vertical_m` is a sphere; `d_s`, `radius` and `a_s`
    /// are in them.
    pub z_scale: f64,
}

/// `v` in the filter's coordinates, z multiplied by `z_scale` (the identity at 1). Named like
/// the shader's `zs` factor in `errors.wgsl` and `control.wgsl`.
#[inline(always)]
pub fn to_kept(v: DVec3, z_scale: f64) -> DVec3 {
    DVec3::new(v.x, v.y, v.z * z_scale)
}

/// What a drone knows of itself and broadcasts: estimated position and velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sensed {
    /// Position estimate (true position + own position error), m.
    pub p: DVec3,
    /// Velocity, m/s.
    pub v: DVec3,
}

/// The cell of `p` for cells of size `cell` (m).
#[inline(always)]
pub fn cell_of(p: DVec3, cell: f64) -> [i32; 3] {
    let c = (p / cell).floor();
    [c.x as i32, c.y as i32, c.z as i32]
}

/// The table slot of cell `c` (`mask` = table size - 1), the same bits as the shader's:
/// the classic spatial hash of Teschner et al. (2003), three multiplications (the
/// counter-based `hash4` cost a fifth of the filter's time).
#[inline(always)]
pub fn slot_of(c: [i32; 3], mask: u32) -> u32 {
    ((c[0] as u32).wrapping_mul(73_856_093)
        ^ (c[1] as u32).wrapping_mul(19_349_663)
        ^ (c[2] as u32).wrapping_mul(83_492_791))
        & mask
}

/// Drones sorted by the table slot of their cell: `start[s]..start[s] + count[s]` index
/// `sorted` for slot `s` (cells that share a slot share the list; distances sort them out).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    /// Table size - 1 (a power of two minus one).
    pub mask: u32,
    /// Cell size, m.
    pub cell: f64,
    /// First entry of each slot, and the end of the last (`start[s + 1] - start[s]` is
    /// `count[s]`).
    pub start: Vec<u32>,
    /// Entries per slot.
    pub count: Vec<u32>,
    /// Drone indices, slot by slot.
    pub sorted: Vec<u32>,
    /// What they sense, in the same order (read contiguously, as the GPU's `sorted`
    /// buffer).
    pub packed: Vec<Sensed>,
    /// Each drone's slot, and each slot's entries placed so far (kept between builds).
    slots: Vec<u32>,
    fill: Vec<u32>,
}

/// The table size for `n` drones: the power of two >= 2n (at least 64).
pub fn table_size(n: usize) -> usize {
    (2 * n).next_power_of_two().max(64)
}

impl CellGrid {
    /// Builds the grid of `sense` (counting sort by slot).
    pub fn build(&mut self, sense: &[Sensed], cell: f64) {
        let size = table_size(sense.len());
        self.mask = size as u32 - 1;
        self.cell = cell;
        self.count.clear();
        self.count.resize(size, 0);
        self.start.resize(size + 1, 0);
        self.sorted.resize(sense.len(), 0);
        let mask = self.mask;
        self.slots.clear();
        self.slots
            .extend(sense.iter().map(|s| slot_of(cell_of(s.p, cell), mask)));
        for &s in &self.slots {
            self.count[s as usize] += 1;
        }
        let mut acc = 0u32;
        for (st, c) in self.start.iter_mut().zip(&self.count) {
            *st = acc;
            acc += c;
        }
        self.start[size] = acc;
        self.fill.clear();
        self.fill.extend_from_slice(&self.start[..size]);
        for (i, &s) in self.slots.iter().enumerate() {
            let k = &mut self.fill[s as usize];
            self.sorted[*k as usize] = i as u32;
            *k += 1;
        }
        self.packed.clear();
        self.packed
            .extend(self.sorted.iter().map(|&j| sense[j as usize]));
    }

    /// Calls `f(q)` for every entry `q` of `sorted` in the 27 cells around `p`, each slot
    /// once (two neighbouring cells may share a slot; the list of visited slots is searched
    /// only when the slot's bit of a 32-bit mask is taken).
    #[inline(always)]
    pub fn near(&self, p: DVec3, mut f: impl FnMut(usize)) {
        let c = cell_of(p, self.cell);
        let mut seen = [u32::MAX; 27];
        let mut m = 0;
        let mut bits = 0u32;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let s = slot_of([c[0] + dx, c[1] + dy, c[2] + dz], self.mask);
                    let bit = 1u32 << (s & 31);
                    if bits & bit != 0 && seen[..m].contains(&s) {
                        continue;
                    }
                    bits |= bit;
                    seen[m] = s;
                    m += 1;
                    let st = self.start[s as usize] as usize;
                    (st..st + self.count[s as usize] as usize).for_each(&mut f);
                }
            }
        }
    }
}

/// The half-space `nᵀ a_i >= c` that neighbour `j` imposes on drone `i`, and the barrier
/// value `h` (m/s; negative inside `D_s` when closing, signed square root), or `None` beyond
/// the sensing radius. Named like the shader's `cbf_pair`.
#[inline(always)]
pub fn cbf_pair(
    me: &Sensed,
    other: &Sensed,
    other_failed: bool,
    k: &CbfParams,
) -> Option<(DVec3, f64, f64)> {
    let dp = me.p - other.p;
    let r2 = dp.length_squared();
    if r2 >= k.radius * k.radius || r2 <= 0.0 {
        return None;
    }
    let r = r2.sqrt();
    let inv_r = 1.0 / r;
    let n = dp * inv_r;
    let dv = me.v - other.v;
    let rdot = n.dot(dv);
    let x = (r - k.d_s).max(1e-3);
    let sq = (2.0 * k.a_s * x).sqrt();
    let h = sq + rdot;
    let b = -k.gamma * h - k.a_s * rdot / sq - (dv.length_squared() - rdot * rdot) * inv_r;
    let share = if other_failed { b } else { 0.5 * b };
    let gap = r - k.d_s;
    let h_signed = if gap >= 1e-3 {
        h
    } else {
        gap.signum() * (2.0 * k.a_s * gap.abs()).sqrt() + rdot
    };
    Some((n, share, h_signed))
}

/// What the filter did for one drone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filtered {
    /// The command, m/s².
    pub u: DVec3,
    /// Whether it differs from the nominal one.
    pub acted: bool,
    /// Smallest barrier value over the neighbours seen, m/s (+inf with none).
    pub h_min: f64,
}

/// The filtered command of a drone at `me` with nominal command `u_nom` given its
/// neighbours' half-spaces `cands` (`(neighbour, n, c)`, any order): the
/// [`CBF_MAX_CONSTRAINTS`] most violated by `u_nom` (ties by index) within [`CBF_SLACK`],
/// projected in neighbour order by Hildreth's method.
pub fn project(
    u_nom: DVec3,
    dist: DVec3,
    a_max: f64,
    cands: &mut Vec<(u32, DVec3, f64)>,
) -> (DVec3, bool) {
    // The law's command as the vehicle would clip it, plus the disturbance.
    let un = u_nom.length();
    let a_nom = dist
        + if un > a_max {
            u_nom * (a_max / un)
        } else {
            u_nom
        };
    let viol = |c: &(u32, DVec3, f64)| c.2 - c.1.dot(a_nom);
    cands.retain(|c| viol(c) > -CBF_SLACK);
    cands.sort_by(|a, b| viol(b).total_cmp(&viol(a)).then(a.0.cmp(&b.0)));
    cands.truncate(CBF_MAX_CONSTRAINTS);
    cands.sort_by_key(|c| c.0);
    let mut a = a_nom;
    let mut lambda = [0.0f64; CBF_MAX_CONSTRAINTS];
    for _ in 0..CBF_SWEEPS {
        for (k, (_, n, c)) in cands.iter().enumerate() {
            let next = (lambda[k] + c - n.dot(a)).max(0.0);
            a += (next - lambda[k]) * *n;
            lambda[k] = next;
        }
        // Then the command onto the acceleration ball (alternating projections: a point
        // of the intersection when there is one).
        let l = (a - dist).length();
        if l > a_max {
            a = dist + (a - dist) * (a_max / l);
        }
    }
    (a - dist, lambda.iter().any(|&l| l > 0.0))
}

/// What [`cbf`] gathers over a drone's neighbours: the worst barrier and violation, and the
/// half-spaces within [`CBF_SLACK`] of binding (in `cands`).
struct Gather {
    u_clip: DVec3,
    a_nom: DVec3,
    /// The law's own (unclipped) command plus the disturbance, m/s².
    a_free: DVec3,
    h_min: f64,
    worst: f64,
    /// The worst violation of `a_free` over every neighbour the scan reads.
    worst_free: f64,
}

impl Gather {
    /// Starts on the law's command clipped to the braking bound `a_s`, plus the disturbance
    /// (the half-spaces are judged at it; see `finish` for where the law's own passes).
    fn new(u_nom: DVec3, dist: DVec3, k: &CbfParams, cands: &mut Vec<(u32, DVec3, f64)>) -> Self {
        cands.clear();
        let un = u_nom.length();
        let u_clip = if un > k.a_s {
            u_nom * (k.a_s / un)
        } else {
            u_nom
        };
        Gather {
            u_clip,
            a_nom: u_clip + dist,
            a_free: u_nom + dist,
            h_min: f64::INFINITY,
            worst: f64::NEG_INFINITY,
            worst_free: f64::NEG_INFINITY,
        }
    }

    /// Neighbour `j`.
    #[inline(always)]
    fn add(
        &mut self,
        me: &Sensed,
        j: u32,
        other: &Sensed,
        other_failed: bool,
        k: &CbfParams,
        cands: &mut Vec<(u32, DVec3, f64)>,
    ) {
        if let Some((n, share, h)) = cbf_pair(me, other, other_failed, k) {
            self.h_min = self.h_min.min(h);
            let v = share - n.dot(self.a_nom);
            self.worst = self.worst.max(v);
            self.worst_free = self.worst_free.max(share - n.dot(self.a_free));
            if v > -CBF_SLACK {
                cands.push((j, n, share));
            }
        }
    }

    /// The filtered command: with no half-space violated the projection would return the
    /// command as it is (exact early exit).
    fn finish(
        self,
        u_nom: DVec3,
        dist: DVec3,
        k: &CbfParams,
        cands: &mut Vec<(u32, DVec3, f64)>,
    ) -> Filtered {
        if self.worst <= 0.0 {
            // No half-space binds the command clipped to the braking bound. The law's own
            // command passes when it binds none either, however large: a filter that does
            // not act changes nothing, and a command that meets every pair's `ḣ >= -γ h`
            // keeps the barrier whatever its size (the vehicle's own limits clip it later).
            // With the clip, a filter that never acted cost dense_500 on RTK float in 8 m/s
            // 6.6 m of tracking in its takeoff, against 1.9 m with no filter. The scan read
            // every neighbour that `a_free` could bind (its reach is taken at the larger of
            // the two accelerations), so `worst_free` is the full scan's in sign.
            let free = u_nom.length() <= k.a_s || self.worst_free <= 0.0;
            return Filtered {
                u: if free { u_nom } else { self.u_clip },
                acted: false,
                h_min: self.h_min,
            };
        }
        let (u, acted) = project(u_nom, dist, k.a_s, cands);
        Filtered {
            u,
            acted,
            h_min: self.h_min,
        }
    }
}

/// Relative speed below which a listed neighbour is tested for the quiet skip, m/s: in a
/// hold or a lockstep transition neighbours move this slowly relative to each other.
pub const CBF_QUIET_MPS: f64 = 0.25;

/// Drone `i`'s filtered command under its measured disturbance `dist` (m/s²), over its
/// Verlet list `nb` (nearest first). Named like the shader's `cbf`, which scans its grid's
/// 27 cells each step instead: the same decisions, since the neighbours this scan stops
/// before or skips provably cannot come within [`CBF_SLACK`] of binding (`verlet.rs`).
///
/// The smallest barrier is exact wherever it is below `h_floor` (m/s; the smallest the
/// caller has already seen, `+inf` for none): `min(h_min, h_floor)` is the full scan's
/// `min(h_min, h_floor)`, so a running minimum over drones stays exact.
#[allow(clippy::too_many_arguments)]
pub fn cbf(
    i: usize,
    u_nom: DVec3,
    dist: DVec3,
    sense: &[Sensed],
    nb: Listed,
    failed: impl Fn(usize) -> bool,
    rc: &Reach,
    h_floor: f64,
    cands: &mut Vec<(u32, DVec3, f64)>,
) -> Filtered {
    // The command in the filter's coordinates, and back: a command the filter passes as it
    // is comes back bit for bit.
    let zs = rc.params().z_scale;
    let (un, dn) = (to_kept(u_nom, zs), to_kept(dist, zs));
    let mut f = gather_listed(i, un, dn, sense, nb, failed, rc, h_floor, cands).finish(
        un,
        dn,
        rc.params(),
        cands,
    );
    f.u = if f.u == un {
        u_nom
    } else {
        DVec3::new(f.u.x, f.u.y, f.u.z / zs)
    };
    f
}

/// The quiet skip's distance for a drone whose command plus disturbance is `a` (m/s²): a
/// neighbour at least this far (m) and slower than [`CBF_QUIET_MPS`] relative to it can
/// neither come within [`CBF_SLACK`] of binding (beyond the reach at that speed) nor have a
/// barrier below `h_floor` (`h >= sqrt(2 a_s (r - D_s)) - w`); `+inf` when `h_floor` is.
fn quiet_reach(a: f64, h_floor: f64, rc: &Reach) -> f64 {
    if !h_floor.is_finite() {
        return f64::INFINITY;
    }
    let r_slack = rc.at(CBF_QUIET_MPS, a).map_or(f64::INFINITY, |r| r.0);
    let s = h_floor.max(0.0) + CBF_QUIET_MPS + 1e-9;
    r_slack.max(rc.params().d_s + s * s * rc.inv_2as) * (1.0 + 1e-12)
}

/// What [`cbf`] gathers over drone `i`'s list before its projection.
#[allow(clippy::too_many_arguments)]
fn gather_listed(
    i: usize,
    u_nom: DVec3,
    dist: DVec3,
    sense: &[Sensed],
    nb: Listed,
    failed: impl Fn(usize) -> bool,
    rc: &Reach,
    h_floor: f64,
    cands: &mut Vec<(u32, DVec3, f64)>,
) -> Gather {
    let (me, k) = (&sense[i], rc.params());
    let mut g = Gather::new(u_nom, dist, k, cands);
    // The reach at the larger of the clipped and the law's own acceleration: what is left
    // out is slack by more than CBF_SLACK at both (`finish` judges the law's own).
    let a = g.a_nom.length().max(g.a_free.length());
    // Entries from `stop` on are at least R apart all period, at relative speed <= w_max.
    let (stop_r0, h_least) = rc
        .at(nb.w_max, a)
        .map_or((f64::INFINITY, f64::NEG_INFINITY), |(r, h)| {
            (r + nb.nearer, h)
        });
    // Before it, the quiet skip on the pair's own distance and relative speed (squares: no
    // square root for a skipped pair).
    let quiet = quiet_reach(a, h_floor, rc);
    let (quiet2, w2) = (quiet * quiet, CBF_QUIET_MPS * CBF_QUIET_MPS);
    // A forward scan, not a binary search: the few entries before the stop are read anyway.
    let mut stop = 0;
    while stop < nb.r0.len() && nb.r0[stop] < stop_r0 {
        let j = nb.list[stop];
        let other = &sense[j as usize];
        stop += 1;
        if me.p.distance_squared(other.p) >= quiet2 && me.v.distance_squared(other.v) <= w2 {
            continue;
        }
        g.add(me, j, other, failed(j as usize), k, cands);
    }
    if g.h_min.min(h_floor) > h_least - 1e-9 {
        // The smallest barrier may lie beyond: entry e's barrier is at least
        // sqrt(2 a_s (r0 - nearer - D_s)) - w_max, increasing along the list.
        for (&j, &r0) in nb.list[stop..].iter().zip(&nb.r0[stop..]) {
            let need = g.h_min.min(h_floor) + nb.w_max;
            if need <= 0.0 || r0 - nb.nearer >= k.d_s + need * need * rc.inv_2as + 1e-9 {
                break;
            }
            if let Some((_, _, h)) = cbf_pair(me, &sense[j as usize], false, k) {
                g.h_min = g.h_min.min(h);
            }
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: CbfParams = CbfParams {
        d_s: 3.5,
        radius: 12.0,
        a_s: 4.0,
        gamma: 1.0,
        z_scale: 1.0,
    };

    /// Head-on at the stopping distance: h = 0 and each drone must brake by a_s / 2.
    #[test]
    fn a_filter_that_does_not_act_passes_the_command_unclipped() {
        // Beyond the 4 m/s² braking bound, a command that binds no pair is the output, not
        // the bound (an idle filter changes nothing), however large.
        let k = CbfParams {
            d_s: 3.5,
            radius: 12.0,
            a_s: 4.0,
            gamma: 3.0,
            z_scale: 1.0,
        };
        let rc = Reach::new(&k);
        let filter = |sense: &[Sensed], u: DVec3| {
            let mut nb = Neighbours::default();
            nb.update(sense, 12.0);
            let l = nb.listed_at(0, 0.0);
            cbf(
                0,
                u,
                DVec3::ZERO,
                sense,
                l,
                |_| false,
                &rc,
                f64::INFINITY,
                &mut Vec::new(),
            )
        };
        let alone = [Sensed::default()];
        for a in [7.0, 12.0] {
            let f = filter(&alone, DVec3::new(a, 0.0, 0.0));
            assert!(!f.acted && f.u == DVec3::new(a, 0.0, 0.0), "{a}: {f:?}");
        }
        // A neighbour at rest 2 m beyond D_s straight ahead: h = sqrt(2 a_s 2) = 4 m/s, so
        // my share of ḣ >= -γ h lets me accelerate towards it by γ h / 2 = 6 m/s² at most.
        // 5.5 m/s² passes; 12 m/s² would bind it, 4 m/s² does not: the clip is the output.
        let pair = [
            Sensed::default(),
            Sensed {
                p: DVec3::new(k.d_s + 2.0, 0.0, 0.0),
                v: DVec3::ZERO,
            },
        ];
        let f = filter(&pair, DVec3::new(5.5, 0.0, 0.0));
        assert!(!f.acted && f.u == DVec3::new(5.5, 0.0, 0.0), "{f:?}");
        let f = filter(&pair, DVec3::new(12.0, 0.0, 0.0));
        assert!(
            !f.acted && (f.u - DVec3::new(4.0, 0.0, 0.0)).length() < 1e-12,
            "{f:?}"
        );
    }

    /// A drone told to descend onto one hovering straight below it, both filtered, as
    /// double integrators (0.01 s Euler steps, 20 s): with the ellipsoid of a 6 m vertical
    /// minimum (`z_scale = 3 / 6`, `D_s` = 3.5 m, braking `a_s · 0.5`) the filter holds them
    /// `D_s / z_scale` = 7 m apart vertically (at least the 6 m asked: the barrier's own
    /// margin), and no command it returns asks more than the 4 m/s² acceleration limit; the
    /// sphere lets the upper drone down to `D_s` = 3.5 m (so a filter that ignored the scale
    /// fails the first assertion).
    #[test]
    fn the_ellipsoid_keeps_a_drone_above_another_at_its_height() {
        let gap = |z_scale: f64| {
            let k = CbfParams {
                d_s: 3.5,
                radius: 12.0,
                a_s: 4.0 * z_scale.min(1.0),
                gamma: 3.0,
                z_scale,
            };
            let rc = Reach::new(&k);
            let (mut p, mut v) = ([DVec3::ZERO, DVec3::new(0.5, 0.0, 12.0)], [DVec3::ZERO; 2]);
            let (mut least, mut most_u) = (f64::INFINITY, 0.0f64);
            let mut nb = Neighbours::default();
            for _ in 0..2000 {
                let sense: Vec<Sensed> = (0..2)
                    .map(|i| Sensed {
                        p: to_kept(p[i], z_scale),
                        v: to_kept(v[i], z_scale),
                    })
                    .collect();
                nb.update(&sense, k.radius);
                // Both steer for the lower drone's point (the upper one onto its head).
                let u: Vec<DVec3> = (0..2)
                    .map(|i| {
                        let u_nom = (-2.0 * p[i] - 2.0 * v[i]).clamp_length_max(4.0);
                        let l = nb.listed_at(i, 0.0);
                        let f = cbf(
                            i,
                            u_nom,
                            DVec3::ZERO,
                            &sense,
                            l,
                            |_| false,
                            &rc,
                            f64::INFINITY,
                            &mut Vec::new(),
                        );
                        f.u
                    })
                    .collect();
                for i in 0..2 {
                    most_u = most_u.max(u[i].length());
                    v[i] += 0.01 * u[i];
                    p[i] += 0.01 * v[i];
                }
                least = least.min(p[1].z - p[0].z);
            }
            (least, most_u)
        };
        let (tall, u_tall) = gap(0.5);
        let (round, _) = gap(1.0);
        eprintln!("ellipsoid {tall:.3} m (largest command {u_tall:.3} m/s²), sphere {round:.3} m");
        assert!((6.0..7.2).contains(&tall), "{tall}");
        assert!(u_tall <= 4.0 + 1e-9, "{u_tall}");
        assert!(round < 4.0, "{round}");
    }

    #[test]
    fn head_on_pair_brakes_at_the_stopping_distance() {
        let w = 4.0; // closing speed
        let x = w * w / (2.0 * K.a_s);
        let me = Sensed {
            p: DVec3::new(0.0, 0.0, 0.0),
            v: DVec3::new(2.0, 0.0, 0.0),
        };
        let other = Sensed {
            p: DVec3::new(K.d_s + x, 0.0, 0.0),
            v: DVec3::new(-2.0, 0.0, 0.0),
        };
        let (n, c, h) = cbf_pair(&me, &other, false, &K).unwrap();
        assert!(h.abs() < 1e-12 && (n + DVec3::X).length() < 1e-12);
        assert!((c - 0.5 * K.a_s).abs() < 1e-12, "{c}");
        // The nominal command (none) is projected onto n·a >= c: braking -2 m/s² in x.
        let (u, acted) = project(DVec3::ZERO, DVec3::ZERO, 4.0, &mut vec![(1, n, c)]);
        assert!(
            acted && (u - DVec3::new(-2.0, 0.0, 0.0)).length() < 1e-12,
            "{u}"
        );
        // Next to a failed drone it brakes alone: all of b.
        let (_, c_f, _) = cbf_pair(&me, &other, true, &K).unwrap();
        assert!((c_f - K.a_s).abs() < 1e-12);
        // Moving apart: no action.
        let away = Sensed { v: -me.v, ..me };
        let (n, c, _) = cbf_pair(
            &away,
            &Sensed {
                v: -other.v,
                ..other
            },
            false,
            &K,
        )
        .unwrap();
        assert!(!project(DVec3::ZERO, DVec3::ZERO, 4.0, &mut vec![(1, n, c)]).1);
    }

    /// Hildreth with two active half-spaces reaches the QP's optimum (their corner).
    #[test]
    fn two_constraints_meet_at_the_corner() {
        let n1 = DVec3::new(1.0, 0.0, 0.0);
        let n2 = DVec3::new(0.0, 1.0, 0.0);
        let (u, acted) = project(
            DVec3::new(-1.0, -1.0, 0.5),
            DVec3::ZERO,
            4.0,
            &mut vec![(3, n1, 0.5), (1, n2, 0.25)],
        );
        assert!(
            acted && (u - DVec3::new(0.5, 0.25, 0.5)).length() < 1e-9,
            "{u}"
        );
    }

    /// The grid finds every pair within the radius (against brute force).
    #[test]
    fn grid_finds_every_neighbour() {
        let mut rng = crate::rng::SplitMix64::new(5);
        let sense: Vec<Sensed> = (0..2000)
            .map(|_| Sensed {
                p: DVec3::new(
                    120.0 * rng.uniform() - 60.0,
                    120.0 * rng.uniform() - 60.0,
                    30.0 * rng.uniform(),
                ),
                v: DVec3::ZERO,
            })
            .collect();
        let mut g = CellGrid::default();
        g.build(&sense, K.radius);
        let mut nb = Neighbours::default();
        nb.update(&sense, K.radius);
        for i in (0..2000).step_by(37) {
            let mut found = 0;
            g.near(sense[i].p, |q| {
                let j = g.sorted[q] as usize;
                found += (j != i && sense[j].p.distance(sense[i].p) < K.radius) as usize;
            });
            let listed = nb
                .of(i)
                .iter()
                .filter(|&&j| sense[j as usize].p.distance(sense[i].p) < K.radius)
                .count();
            let brute = (0..2000)
                .filter(|&j| j != i && sense[j].p.distance(sense[i].p) < K.radius)
                .count();
            assert_eq!(found, brute, "drone {i}");
            assert_eq!(listed, brute, "drone {i}'s Verlet list");
        }
    }

    /// The Verlet scan, which stops where no neighbour left can matter, gathers the full
    /// scan's half-spaces and smallest barrier, and so gives its command, bit for bit, on a
    /// crowd with closing and parting neighbours, nominal commands of every size, and failed
    /// drones.
    #[test]
    fn the_broad_phase_keeps_the_full_scans_results() {
        let k = CbfParams { gamma: 3.0, ..K };
        let mut rng = crate::rng::SplitMix64::new(11);
        let mut r3 = |s: f64| DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * s;
        // In near-lockstep, as in a formation, but one drone in 40 crossing at up to 3 m/s.
        // And a sparse line, 9 m apart: nothing near, the smallest barrier only beyond.
        let mut sense: Vec<Sensed> = (0..3000)
            .map(|i| Sensed {
                p: r3(60.0) * DVec3::new(1.0, 1.0, 0.3),
                v: DVec3::new(2.0, 0.0, 0.0) + r3(if i % 40 == 0 { 3.0 } else { 0.15 }),
            })
            .collect();
        // Every ninth command far beyond the braking bound (the law's own is then judged).
        let mut u: Vec<DVec3> = (0..sense.len())
            .map(|i| r3(if i % 9 == 0 { 14.0 } else { 3.0 }))
            .collect();
        for m in 0..20 {
            sense.push(Sensed {
                p: DVec3::new(500.0 + 9.0 * m as f64, 0.0, 0.0),
                v: DVec3::new(2.0, 0.0, 0.0),
            });
            u.push(DVec3::new(0.0, 0.1, 0.0));
        }
        let failed = |j: usize| j % 17 == 0;
        let mut nb = Neighbours::default();
        nb.update(&sense, k.radius);
        let (mut cands, mut acted, mut stopped, mut quiet) = (Vec::new(), 0, 0, 0);
        // The caller's running minimum, restarted every 50 drones (as at a chunk's start).
        let mut running = f64::INFINITY;
        for i in 0..sense.len() {
            let dist = DVec3::new(0.3, -0.2, 0.0);
            if i % 50 == 0 {
                running = f64::INFINITY;
            }
            let mut c2 = Vec::new();
            let mut g2 = Gather::new(u[i], dist, &k, &mut c2);
            for j in (0..sense.len()).filter(|&j| j != i) {
                g2.add(&sense[i], j as u32, &sense[j], failed(j), &k, &mut c2);
            }
            c2.sort_by_key(|c| c.0);
            let want = Gather { ..g2 }.finish(u[i], dist, &k, &mut c2.clone());
            for floor in [f64::INFINITY, running] {
                let l = nb.listed(i);
                let g1 = gather_listed(
                    i,
                    u[i],
                    dist,
                    &sense,
                    l,
                    failed,
                    &Reach::new(&k),
                    floor,
                    &mut cands,
                );
                let mut c1 = cands.clone();
                c1.sort_by_key(|c| c.0);
                assert_eq!(c1, c2, "drone {i}'s half-spaces (floor {floor})");
                assert_eq!(
                    g1.h_min.min(floor),
                    g2.h_min.min(floor),
                    "drone {i}'s smallest barrier (floor {floor})"
                );
                assert_eq!(
                    (g1.worst <= 0.0, g1.worst_free <= 0.0),
                    (g2.worst <= 0.0, g2.worst_free <= 0.0),
                    "drone {i}: whether one binds (clipped, the law's own)"
                );
                let got = g1.finish(u[i], dist, &k, &mut cands);
                assert_eq!((got.u, got.acted), (want.u, want.acted), "drone {i}");
                if floor.is_infinite() {
                    assert_eq!(got.h_min, want.h_min, "drone {i}: exact with no floor");
                }
            }
            acted += want.acted as usize;
            let l = nb.listed(i);
            let a = (u[i].clamp_length_max(k.a_s) + dist).length();
            let r = crate::control::verlet::reach(l.w_max, a, &k)
                .map_or(f64::INFINITY, |r| r.0 + l.nearer);
            stopped += l.r0.iter().any(|&r0| r0 >= r) as usize;
            let q = quiet_reach(a, running, &Reach::new(&k));
            quiet += l
                .list
                .iter()
                .zip(l.r0)
                .filter(|&(&j, &r0)| {
                    let o = &sense[j as usize];
                    r0 < r
                        && o.p.distance(sense[i].p) >= q
                        && o.v.distance(sense[i].v) <= CBF_QUIET_MPS
                })
                .count();
            running = running.min(want.h_min);
        }
        assert!(quiet > 1000, "and pairs the quiet skip drops: {quiet}");
        assert!(
            acted > 100,
            "the test needs drones the filter acts on: {acted}"
        );
        assert!(
            stopped > sense.len() / 4,
            "and scans that stop early: {stopped}"
        );
    }
}
