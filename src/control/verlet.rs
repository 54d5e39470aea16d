//! Verlet neighbour lists for the CPU safety filter, with its broad phase: each drone's
//! list sorted by distance at the build, so a step reads a drone's neighbours nearest first
//! and stops where none left can matter.
//!
//! **Validity.** The lists hold while no unlisted pair can have come within the sensing
//! radius: each unlisted pair was at least `radius + skin` apart at the build, so they hold
//! while no two drones' relative position can have changed by the skin. That is bounded
//! first by twice the largest move of any drone since the build (both sensed), and where
//! that exceeds the skin, region by region (`spatial/regions.rs`: drones in neighbouring
//! cells of `radius + skin` by the box of both cells' displacements, drones farther apart
//! by the wider levels'), so a swarm that drifts or flies a smooth transition, neighbours
//! moving alike, keeps its lists. They are rebuilt too when a drone's velocity has changed
//! by more than [`VERLET_DV_MPS`]. Until then every pair within the sensing radius is
//! listed, each listed pair is at least `r0 - nearer` apart (`r0`: its distance at the
//! build; `nearer`: the bound for neighbouring cells, at most the skin), and its relative
//! speed is at most `w_i + 2 VERLET_DV_MPS`, with `w_i` the largest relative speed over
//! drone `i`'s list at the build.
//!
//! **The broad phase** (`cbf.rs`, [`reach`]): a neighbour at `|dp| >= R` with `|dv| <= W`
//! provably cannot bring its half-space within `CBF_SLACK` of binding, so the filter's
//! command is the full scan's; the scan of drone `i`'s sorted list stops at the first entry
//! with `r0 - skin >= R(W, |a_nom|)`.

use super::cbf::{CbfParams, CellGrid, Sensed, CBF_SLACK};
use crate::spatial::regions::{Drift, Regions};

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
    Reach::new(k).at(w, a)
}

/// [`reach`] with its constants worked out once per filter pass: the per-drone reach then
/// costs one square root and no division (a division's latency is several
/// multiplications', and each drone waits on it before it scans its list). The products by
/// reciprocals round differently from the quotients by at most a few ulps of `R`, far
/// inside what `BROAD_MARGIN` adds to it (about `1e-6 / a_s` m).
#[derive(Clone, Copy, Debug)]
pub struct Reach {
    /// The filter's constants.
    k: CbfParams,
    /// `1 / (2 γ)`, s.
    inv_2g: f64,
    /// `1 / (2 a_s)`, s²/m.
    pub inv_2as: f64,
    /// `4 γ a_s`, m/s³.
    c4: f64,
    /// `γ > 0` and `a_s > 0`: some distance is enough.
    some: bool,
}

impl Reach {
    /// The constants of `k`.
    pub fn new(k: &CbfParams) -> Reach {
        Reach {
            k: *k,
            inv_2g: 1.0 / (2.0 * k.gamma),
            inv_2as: 1.0 / (2.0 * k.a_s),
            c4: 4.0 * k.gamma * k.a_s,
            some: k.gamma > 0.0 && k.a_s > 0.0,
        }
    }

    /// The filter's constants.
    #[inline(always)]
    pub fn params(&self) -> &CbfParams {
        &self.k
    }

    /// [`reach`]`(w, a, k)`.
    #[inline(always)]
    pub fn at(&self, w: f64, a: f64) -> Option<(f64, f64)> {
        let kk = CBF_SLACK + a + BROAD_MARGIN;
        if !(self.some && kk.is_finite() && w.is_finite()) {
            return None;
        }
        let p = self.k.gamma * w + 2.0 * kk;
        let s = (p + (p * p + self.c4 * w).sqrt()) * self.inv_2g;
        Some((self.k.d_s + s * s * self.inv_2as, s - w))
    }
}

/// Drone `i`'s part of the lists for one step.
pub struct Listed<'a> {
    /// Its neighbours, nearest first at the build.
    pub list: &'a [u32],
    /// Their distances at the build, m.
    pub r0: &'a [f64],
    /// The largest relative speed it can have to any of them until the next build, m/s.
    pub w_max: f64,
    /// How much nearer than at the build any of them can be now, m (at most the skin).
    pub nearer: f64,
}

/// Drones per block of lists: a block is built by one thread, so the lists of a parallel
/// rebuild are the serial ones (each drone's list depends on the grid alone). Equal to the
/// CPU backend's chunk, so a thread's chunks are whole blocks.
pub const VERLET_BLOCK: usize = 512;

/// The lists of drones `b * VERLET_BLOCK ..` (at most [`VERLET_BLOCK`] of them).
#[derive(Clone, Debug, Default)]
pub struct Block {
    /// `list[start[k]..start[k + 1]]`: the block's drone `k`'s neighbours, nearest first.
    start: Vec<u32>,
    /// The lists.
    list: Vec<u32>,
    /// Each entry's distance at the build, m.
    r0: Vec<f64>,
    /// Each drone's largest relative speed over its list at the build, m/s.
    w0: Vec<f64>,
}

/// One thread's look at its drones since the last build ([`Neighbours::moves`]).
#[derive(Clone, Debug, Default)]
pub struct Moves {
    /// A velocity changed by more than [`VERLET_DV_MPS`], or no lists of this size exist.
    pub due: bool,
    /// The largest squared move, m².
    pub most2: f64,
    /// Each region's box of displacements (over this thread's drones).
    pub boxes: Vec<Drift>,
}

/// The lists (see the module header).
pub struct Neighbours {
    /// Skin, m (default [`VERLET_SKIN_M`]).
    pub skin: f64,
    /// Positions and velocities at the last build.
    at: Vec<Sensed>,
    /// The lists, block by block.
    blocks: Vec<Block>,
    /// The grid they were built from (cells of radius + skin).
    grid: CellGrid,
    /// Builds so far.
    pub builds: u64,
    /// The build's regions (cells of radius + skin).
    regions: Option<Regions>,
    /// The bound of the last [`Neighbours::update`], m.
    nearer: f64,
}

impl Default for Neighbours {
    fn default() -> Self {
        Self {
            skin: VERLET_SKIN_M,
            at: Vec::new(),
            blocks: Vec::new(),
            grid: CellGrid::default(),
            builds: 0,
            regions: None,
            nearer: 0.0,
        }
    }
}

impl Neighbours {
    /// Drones `d0..d0 + mine.len()` (`mine`, of `n` in all) since the last build, into `m`.
    pub fn moves(&self, n: usize, d0: usize, mine: &[Sensed], m: &mut Moves) {
        m.boxes.clear();
        m.most2 = 0.0;
        let Some(regions) = self.regions.as_ref().filter(|_| self.at.len() == n) else {
            m.due = true;
            return;
        };
        m.boxes.resize(regions.cells(), Drift::default());
        let dv2 = VERLET_DV_MPS * VERLET_DV_MPS;
        let (mut due, mut most2) = (false, 0.0f64);
        let cells = &regions.cell_of()[d0..];
        for ((s, a), &c) in mine.iter().zip(&self.at[d0..]).zip(cells) {
            let d = s.p - a.p;
            let d2 = d.length_squared();
            most2 = most2.max(d2);
            // A non-finite state rebuilds (and the step's own check names the drone).
            due |= !(s.v.distance_squared(a.v) <= dv2 && d2 < f64::INFINITY);
            m.boxes[c as usize].add(d);
        }
        m.due = due;
        m.most2 = most2;
    }

    /// Whether the lists still hold, from every thread's [`Moves`] (any order): None when
    /// they must be rebuilt, else how much nearer than at the build a listed pair can be
    /// now, m ([`Listed::nearer`]).
    pub fn verdict<'m>(&self, parts: impl Iterator<Item = &'m Moves> + Clone) -> Option<f64> {
        if parts.clone().any(|m| m.due) {
            return None;
        }
        let regions = self.regions.as_ref()?;
        // Rounding: moves measured in f64 from positions of this size.
        let margin = |x: f64| x * (1.0 + 1e-12) + 1e-9;
        let most = margin(parts.clone().map(|m| m.most2).fold(0.0, f64::max).sqrt());
        if 2.0 * most <= self.skin {
            return Some(2.0 * most);
        }
        let mut fine = vec![Drift::default(); regions.cells()];
        for m in parts {
            for (f, b) in fine.iter_mut().zip(&m.boxes) {
                *f = f.then(*b);
            }
        }
        let (near, excess) = regions.bound(&fine, self.grid.cell);
        (margin(excess) <= self.skin).then(|| margin(near).min(2.0 * most))
    }

    /// The first half of a rebuild: the grid of `sense` and the positions it is taken at
    /// (one thread). The lists of every block must then be filled ([`Neighbours::fill`]).
    pub fn regrid(&mut self, sense: &[Sensed], radius: f64) {
        self.grid.build(sense, radius + self.skin);
        self.size_for(sense.len());
        self.at.clear();
        self.at.extend_from_slice(sense);
        // Pairs closer than the lists' reach lie in neighbouring regions, rounding aside.
        let at: Vec<glam::DVec3> = sense.iter().map(|s| s.p).collect();
        self.regions = Some(Regions::new(&at, self.grid.cell * (1.0 + 1e-9)));
        self.builds += 1;
    }

    /// The blocks, to be filled in parallel after [`Neighbours::regrid`] (their count is
    /// `n.div_ceil(VERLET_BLOCK)` after [`Neighbours::size_for`] or a regrid).
    pub fn blocks_mut(&mut self) -> &mut [Block] {
        &mut self.blocks
    }

    /// Makes room for `n` drones' blocks, so that a team can share them before the first
    /// rebuild.
    pub fn size_for(&mut self, n: usize) {
        self.blocks
            .resize_with(n.div_ceil(VERLET_BLOCK), Block::default);
    }

    /// The second half of a rebuild: block `b`'s lists from the grid (any thread, any
    /// order). Every pair within the grid's reach, nearest first, ties by index.
    pub fn fill(&self, block: &mut Block, b: usize) {
        let (grid, sense) = (&self.grid, &self.at);
        let reach = grid.cell;
        let (d0, d1) = (b * VERLET_BLOCK, ((b + 1) * VERLET_BLOCK).min(sense.len()));
        block.start.clear();
        block.list.clear();
        block.r0.clear();
        block.w0.clear();
        block.start.push(0);
        let mut mine: Vec<(f64, u32)> = Vec::new();
        for (i, me) in sense.iter().enumerate().take(d1).skip(d0) {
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
            block.list.extend(mine.iter().map(|m| m.1));
            block.r0.extend(mine.iter().map(|m| m.0.sqrt()));
            block.w0.push(w2.sqrt());
            block.start.push(block.list.len() as u32);
        }
    }

    /// Rebuilds the lists on this thread when they no longer hold ([`Neighbours::verdict`]
    /// over all drones); returns whether it rebuilt.
    pub fn update(&mut self, sense: &[Sensed], radius: f64) -> bool {
        let mut m = Moves::default();
        self.moves(sense.len(), 0, sense, &mut m);
        if let Some(nearer) = self.verdict(std::iter::once(&m)) {
            self.nearer = nearer;
            return false;
        }
        self.nearer = 0.0;
        self.regrid(sense, radius);
        let mut blocks = std::mem::take(&mut self.blocks);
        for (b, block) in blocks.iter_mut().enumerate() {
            self.fill(block, b);
        }
        self.blocks = blocks;
        true
    }

    /// Drone `i`'s listed neighbours, nearest first.
    pub fn of(&self, i: usize) -> &[u32] {
        let (block, k) = (&self.blocks[i / VERLET_BLOCK], i % VERLET_BLOCK);
        &block.list[block.start[k] as usize..block.start[k + 1] as usize]
    }

    /// The bound of the last [`Neighbours::update`]: how much nearer than at the build a
    /// listed pair can be now, m.
    pub fn nearer(&self) -> f64 {
        self.nearer
    }

    /// Drone `i`'s part of the lists for the filter, after [`Neighbours::update`].
    #[inline(always)]
    pub fn listed(&self, i: usize) -> Listed<'_> {
        self.listed_at(i, self.nearer)
    }

    /// The same where [`Neighbours::verdict`] gave `nearer` (0 right after a build).
    #[inline(always)]
    pub fn listed_at(&self, i: usize, nearer: f64) -> Listed<'_> {
        let (block, k) = (&self.blocks[i / VERLET_BLOCK], i % VERLET_BLOCK);
        let (a, b) = (block.start[k] as usize, block.start[k + 1] as usize);
        Listed {
            list: &block.list[a..b],
            r0: &block.r0[a..b],
            w_max: block.w0[k] + 2.0 * VERLET_DV_MPS,
            nearer,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The verdict, from the moves of three ranges (as three threads would report them):
    /// the lists hold while drones move by less than half the skin, while the whole swarm
    /// moves in lockstep however far, and while one drone moves by less than the skin
    /// relative to its neighbours; they do not once it moves by more, or once a velocity
    /// changes. The bound on listed pairs is never below the true change of any listed pair's
    /// distance. A rebuild lists the pairs a drone brought in range.
    #[test]
    fn the_lists_hold_while_no_pair_can_have_come_within_the_radius() {
        let n = 3 * VERLET_BLOCK;
        let mut sense: Vec<Sensed> = (0..n)
            .map(|i| Sensed {
                p: DVec3::new(4.0 * (i % 40) as f64, 4.0 * (i / 40) as f64, 50.0),
                v: DVec3::ZERO,
            })
            .collect();
        let mut nb = Neighbours::default();
        assert!(nb.update(&sense, 12.0), "the first call builds");
        assert!(!nb.update(&sense, 12.0), "nothing moved");
        let at = sense.clone();
        let ranges = [
            0..VERLET_BLOCK,
            VERLET_BLOCK..2 * VERLET_BLOCK,
            2 * VERLET_BLOCK..n,
        ];
        let verdict = |nb: &Neighbours, sense: &[Sensed]| {
            let parts: Vec<Moves> = ranges
                .iter()
                .map(|r| {
                    let mut m = Moves::default();
                    nb.moves(n, r.start, &sense[r.clone()], &mut m);
                    m
                })
                .collect();
            let got = nb.verdict(parts.iter());
            // The bound covers every listed pair's change of distance.
            if let Some(nearer) = got {
                for i in 0..n {
                    for &j in nb.of(i) {
                        let (j, was) = (j as usize, at[i].p.distance(at[j as usize].p));
                        let now = sense[i].p.distance(sense[j].p);
                        assert!(
                            was - now <= nearer,
                            "pair {i} {j}: {was} -> {now}, {nearer}"
                        );
                    }
                }
            }
            got
        };
        let moved = VERLET_BLOCK + 7;
        // Towards its neighbour 4 m away in x (the last of its row).
        sense[moved].p.x -= 0.49 * VERLET_SKIN_M;
        let small = verdict(&nb, &sense).expect("moved less than half the skin");
        assert!(
            (0.98 * VERLET_SKIN_M..VERLET_SKIN_M).contains(&small),
            "{small}"
        );
        sense[moved].p.x -= 0.4 * VERLET_SKIN_M;
        assert!(
            verdict(&nb, &sense).is_some(),
            "0.89 skins from its neighbours"
        );
        sense[moved].p.x -= 0.2 * VERLET_SKIN_M;
        assert!(
            verdict(&nb, &sense).is_none(),
            "1.09 skins from its neighbours"
        );
        sense[moved].p.x = at[moved].p.x;
        let lockstep: Vec<Sensed> = sense
            .iter()
            .map(|s| Sensed {
                p: s.p + DVec3::new(35.0, -12.0, 3.0),
                ..*s
            })
            .collect();
        let far = verdict(&nb, &lockstep).expect("the whole swarm moved alike");
        assert!(far < 1e-6, "{far}");
        sense[moved].v.x = 1.01 * VERLET_DV_MPS;
        assert!(verdict(&nb, &sense).is_none(), "a new velocity");
        sense[moved].v.x = 0.0;
        sense[3].p.x = f64::NAN;
        assert!(
            verdict(&nb, &sense).is_none(),
            "a position that is not a number"
        );
        sense[3].p.x = at[3].p.x;
        // Moved 10 m: some old neighbours leave its list, new ones come in, some of them
        // beyond the 12 m radius but within the skin.
        let before = nb.of(moved).to_vec();
        sense[moved].p += DVec3::new(-10.0, 1.0, 0.0);
        assert!(nb.update(&sense, 12.0));
        let mine = nb.of(moved);
        for j in 0..n {
            let d = sense[j].p.distance(sense[moved].p);
            let listed = mine.contains(&(j as u32));
            assert_eq!(listed, j != moved && d < 14.0, "drone {j} at {d} m");
            assert_eq!(
                nb.of(j).contains(&(moved as u32)),
                listed,
                "symmetric for {j}"
            );
        }
        assert!(mine.len() > 20 && before.iter().any(|j| !mine.contains(j)));
        let far = |&j: &u32| sense[j as usize].p.distance(sense[moved].p) > 12.0;
        assert!(
            mine.iter().any(far),
            "the skin lists neighbours beyond the radius"
        );
    }

    /// The reach's promise, checked on pairs just beyond it: the violation is at most
    /// `-CBF_SLACK` and the barrier at least the bound, whatever the direction of `dv`.
    #[test]
    fn beyond_the_reach_no_half_space_comes_near_binding() {
        let k = CbfParams {
            d_s: 3.5,
            radius: 12.0,
            a_s: 4.0,
            gamma: 3.0,
            z_scale: 1.0,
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
