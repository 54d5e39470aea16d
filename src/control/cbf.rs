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
    /// Class-K gain `γ`, 1/s (default 3: γ = 1 braked planned arrivals into a crush, see the README).
    pub gamma: f64,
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
    /// First entry of each slot.
    pub start: Vec<u32>,
    /// Entries per slot.
    pub count: Vec<u32>,
    /// Drone indices, slot by slot.
    pub sorted: Vec<u32>,
    /// What they sense, in the same order (read contiguously, as the GPU's `sorted`
    /// buffer).
    pub packed: Vec<Sensed>,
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
        self.start.resize(size, 0);
        self.sorted.resize(sense.len(), 0);
        let slots: Vec<u32> = sense
            .iter()
            .map(|s| slot_of(cell_of(s.p, cell), self.mask))
            .collect();
        for &s in &slots {
            self.count[s as usize] += 1;
        }
        let mut acc = 0u32;
        for (st, c) in self.start.iter_mut().zip(&self.count) {
            *st = acc;
            acc += c;
        }
        let mut fill = vec![0u32; size];
        for (i, &s) in slots.iter().enumerate() {
            let k = self.start[s as usize] + fill[s as usize];
            fill[s as usize] += 1;
            self.sorted[k as usize] = i as u32;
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
    h_min: f64,
    worst: f64,
}

impl Gather {
    /// Starts on the law's command as the vehicle would clip it, plus the disturbance.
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
            h_min: f64::INFINITY,
            worst: f64::NEG_INFINITY,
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
            return Filtered {
                u: self.u_clip,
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

/// Verlet neighbour lists for the CPU backend: for each drone, the drones within
/// `radius + skin` when the lists were built, from the grid; valid while no drone has moved
/// more than `skin / 2` since (then every pair within `radius` is listed). The filter's
/// decisions do not depend on how its neighbours were found, so these lists give exactly
/// the grid scan's results (the GPU scans its grid every step).
#[derive(Clone, Debug, Default)]
pub struct Neighbours {
    /// Skin, m (default [`VERLET_SKIN_M`]).
    pub skin: f64,
    /// Positions at the last build.
    at: Vec<DVec3>,
    /// `list[start[i]..start[i + 1]]`: drone `i`'s listed neighbours.
    pub start: Vec<u32>,
    /// The lists.
    pub list: Vec<u32>,
    /// The grid they were built from.
    grid: CellGrid,
    /// Builds so far.
    pub builds: u64,
}

/// Skin of the Verlet lists, m: rebuilt when a drone has moved 1 m (at 8 m/s, every 6
/// control steps at 50 Hz; a hold, far less often).
pub const VERLET_SKIN_M: f64 = 2.0;

impl Neighbours {
    /// Rebuilds the lists when a drone has moved more than half the skin since the last
    /// build; returns whether it rebuilt.
    pub fn update(&mut self, sense: &[Sensed], radius: f64) -> bool {
        if self.skin <= 0.0 {
            self.skin = VERLET_SKIN_M;
        }
        let half2 = 0.25 * self.skin * self.skin;
        if self.at.len() == sense.len()
            && sense
                .iter()
                .zip(&self.at)
                .all(|(s, a)| s.p.distance_squared(*a) <= half2)
        {
            return false;
        }
        let reach = radius + self.skin;
        self.grid.build(sense, reach);
        self.start.clear();
        self.list.clear();
        self.start.push(0);
        for (i, me) in sense.iter().enumerate() {
            let (grid, list) = (&self.grid, &mut self.list);
            grid.near(me.p, |q| {
                let j = grid.sorted[q];
                if j as usize != i && grid.packed[q].p.distance_squared(me.p) < reach * reach {
                    list.push(j);
                }
            });
            self.start.push(self.list.len() as u32);
        }
        self.at.clear();
        self.at.extend(sense.iter().map(|s| s.p));
        self.builds += 1;
        true
    }

    /// Drone `i`'s listed neighbours.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.list[self.start[i] as usize..self.start[i + 1] as usize]
    }
}

/// Drone `i`'s filtered command under its measured disturbance `dist` (m/s²), over its
/// Verlet list `nbrs`. Named like the shader's `cbf`, which scans its grid's 27 cells each
/// step instead: the same neighbours within the radius, so the same decisions.
#[allow(clippy::too_many_arguments)]
pub fn cbf(
    i: usize,
    u_nom: DVec3,
    dist: DVec3,
    sense: &[Sensed],
    nbrs: &[u32],
    failed: impl Fn(usize) -> bool,
    k: &CbfParams,
    cands: &mut Vec<(u32, DVec3, f64)>,
) -> Filtered {
    let me = &sense[i];
    let mut g = Gather::new(u_nom, dist, k, cands);
    for &j in nbrs {
        g.add(me, j, &sense[j as usize], failed(j as usize), k, cands);
    }
    g.finish(u_nom, dist, k, cands)
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: CbfParams = CbfParams {
        d_s: 3.5,
        radius: 12.0,
        a_s: 4.0,
        gamma: 1.0,
    };

    /// Head-on at the stopping distance: h = 0 and each drone must brake by a_s / 2.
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
}
