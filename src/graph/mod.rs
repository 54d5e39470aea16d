//! Communication graphs: topologies, the symmetric CSR Laplacian, connected components.
//!
//! The graph is undirected with positive weights `a_ij`; it is stored as a symmetric CSR
//! adjacency (both directions), which is exactly what the coupling kernel walks.

mod amg;
mod job;
mod lobpcg;
mod spectrum;

pub use job::Lambda2Job;
pub use lobpcg::{lambda2_lobpcg, lambda2_lobpcg_within, Lambda2Estimate, LIVE_TOLERANCE};
pub use spectrum::{lambda2, lambda2_estimate, EXACT_MAX_NODES};

use crate::error::{Error, Result};
use crate::spatial::{bounds, Grid};
use glam::DVec3;

/// Largest number of drones for which a `complete` graph is built (N(N-1)/2 edges).
pub const COMPLETE_MAX_NODES: usize = 2000;

/// How the communication graph is built.
#[derive(Clone, Debug, PartialEq)]
pub enum Topology {
    /// Drone i talks to i-1 and i+1 (mod N).
    Ring,
    /// Each drone to its `k` nearest drones in the reference formation (symmetrised: an
    /// edge when either is among the other's k nearest).
    KNearest(usize),
    /// Every pair closer than the radius (m) in the reference formation.
    Radius(f64),
    /// Every pair.
    Complete,
    /// An explicit list of undirected edges `(i, j, weight)`.
    Edges(Vec<(usize, usize, f64)>),
}

/// Symmetric weighted adjacency in CSR form: the neighbours of `i` are
/// `col[row_ptr[i]..row_ptr[i+1]]` with weights `weight[..]`, sorted by index.
#[derive(Clone, Debug, PartialEq)]
pub struct Csr {
    /// Row offsets, length N + 1.
    pub row_ptr: Vec<u32>,
    /// Neighbour indices.
    pub col: Vec<u32>,
    /// Edge weights `a_ij` (> 0).
    pub weight: Vec<f64>,
}

impl Csr {
    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.row_ptr.len() - 1
    }

    /// Number of undirected edges.
    pub fn edges(&self) -> usize {
        self.col.len() / 2
    }

    /// Neighbours of `i` with weights.
    pub fn neighbours(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize;
        self.col[r.clone()]
            .iter()
            .zip(&self.weight[r])
            .map(|(&j, &w)| (j as usize, w))
    }

    /// Weighted degree `d_i = sum_j a_ij`.
    pub fn degree(&self, i: usize) -> f64 {
        self.neighbours(i).map(|(_, w)| w).sum()
    }

    /// y = L x with the Laplacian `L = D - A`.
    pub fn laplacian_apply(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (j, w) in self.neighbours(i) {
                acc += w * (x[i] - x[j]);
            }
            *yi = acc;
        }
    }

    /// Builds the CSR from undirected edges; rejects self-loops, duplicates, bad weights.
    pub fn from_edges(n: usize, edges: &[(usize, usize, f64)]) -> Result<Self> {
        let mut adj: Vec<(u32, u32, f64)> = Vec::with_capacity(2 * edges.len());
        for (k, &(i, j, w)) in edges.iter().enumerate() {
            if i >= n || j >= n {
                return Err(Error::Graph(format!(
                    "edge {k} = [{i}, {j}] names a drone outside 0..{n}"
                )));
            }
            if i == j {
                return Err(Error::Graph(format!(
                    "edge {k} = [{i}, {j}] is a self-loop"
                )));
            }
            if !(w.is_finite() && w > 0.0) {
                return Err(Error::Graph(format!(
                    "edge {k} = [{i}, {j}] has weight {w}; weights must be finite and > 0"
                )));
            }
            adj.push((i as u32, j as u32, w));
            adj.push((j as u32, i as u32, w));
        }
        adj.sort_by_key(|a| (a.0, a.1));
        if let Some(w) = adj
            .windows(2)
            .find(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
        {
            return Err(Error::Graph(format!(
                "edge [{}, {}] is listed twice",
                w[0].0.min(w[0].1),
                w[0].0.max(w[0].1)
            )));
        }
        let mut row_ptr = vec![0u32; n + 1];
        for &(i, _, _) in &adj {
            row_ptr[i as usize + 1] += 1;
        }
        for i in 0..n {
            row_ptr[i + 1] += row_ptr[i];
        }
        Ok(Self {
            row_ptr,
            col: adj.iter().map(|e| e.1).collect(),
            weight: adj.iter().map(|e| e.2).collect(),
        })
    }

    /// Builds the graph of `topology` over the reference positions `points`, all edges of
    /// weight `weight` (explicit edges keep their own).
    pub fn build(topology: &Topology, points: &[DVec3], weight: f64) -> Result<Self> {
        let n = points.len();
        let edges: Vec<(usize, usize, f64)> = match topology {
            Topology::Ring => match n {
                0 | 1 => vec![],
                2 => vec![(0, 1, weight)],
                _ => (0..n).map(|i| (i, (i + 1) % n, weight)).collect(),
            },
            Topology::Complete => {
                if n > COMPLETE_MAX_NODES {
                    return Err(Error::Graph(format!(
                        "a complete graph of {n} drones has {} edges; use it up to {COMPLETE_MAX_NODES} drones, or k_nearest / radius",
                        n * (n - 1) / 2
                    )));
                }
                (0..n)
                    .flat_map(|i| (i + 1..n).map(move |j| (i, j, weight)))
                    .collect()
            }
            Topology::KNearest(k) => knn_edges(points, *k, weight),
            Topology::Radius(r) => radius_edges(points, *r, weight),
            Topology::Edges(e) => e.clone(),
        };
        Self::from_edges(n, &edges)
    }

    /// Connected components: a label per node (0-based, in order of first node) and the count.
    pub fn components(&self) -> (Vec<u32>, usize) {
        let n = self.nodes();
        let mut label = vec![u32::MAX; n];
        let mut count = 0u32;
        let mut stack = Vec::new();
        for s in 0..n {
            if label[s] != u32::MAX {
                continue;
            }
            label[s] = count;
            stack.push(s);
            while let Some(i) = stack.pop() {
                for (j, _) in self.neighbours(i) {
                    if label[j] == u32::MAX {
                        label[j] = count;
                        stack.push(j);
                    }
                }
            }
            count += 1;
        }
        (label, count as usize)
    }
}

/// Cell side that puts about `per_cell` points in a cell, for the dimension the points span.
fn cell_for(points: &[DVec3], per_cell: f64) -> f64 {
    let (lo, hi) = bounds(points);
    let ext = hi - lo;
    let scale = ext.max_element().max(1e-9);
    let dims: Vec<f64> = [ext.x, ext.y, ext.z]
        .into_iter()
        .filter(|&e| e > 1e-9 * scale)
        .collect();
    if dims.is_empty() {
        return 1.0;
    }
    let measure: f64 = dims.iter().product();
    (measure * per_cell / points.len() as f64).powf(1.0 / dims.len() as f64)
}

fn knn_edges(points: &[DVec3], k: usize, weight: f64) -> Vec<(usize, usize, f64)> {
    let n = points.len();
    let k = k.min(n.saturating_sub(1));
    if k == 0 {
        return vec![];
    }
    let grid = Grid::new(points, cell_for(points, k as f64));
    let mut pairs: Vec<(usize, usize)> = Vec::with_capacity(n * k);
    let mut cand: Vec<(f64, usize)> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let c = grid.coords(*p);
        cand.clear();
        let mut ring = 0i64;
        loop {
            grid.ring_points(c, ring, |j| {
                if j != i {
                    cand.push((p.distance_squared(points[j]), j));
                }
            });
            if cand.len() >= k {
                cand.sort_by(|a, b| a.partial_cmp(b).unwrap());
                let covered = ring as f64 * grid.cell;
                if cand[k - 1].0 <= covered * covered {
                    break;
                }
            }
            ring += 1;
        }
        for &(_, j) in &cand[..k] {
            pairs.push((i.min(j), i.max(j)));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs.into_iter().map(|(i, j)| (i, j, weight)).collect()
}

fn radius_edges(points: &[DVec3], r: f64, weight: f64) -> Vec<(usize, usize, f64)> {
    let grid = Grid::new(points, r);
    let mut edges = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let c = grid.coords(*p);
        for ring in 0..=1 {
            grid.ring_points(c, ring, |j| {
                if j > i && p.distance(points[j]) <= r {
                    edges.push((i, j, weight));
                }
            });
        }
    }
    edges.sort_by_key(|a| (a.0, a.1));
    edges
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn knn_matches_brute_force() {
        let mut rng = SplitMix64::new(11);
        let pts: Vec<DVec3> = (0..400)
            .map(|_| DVec3::new(rng.symmetric() * 40.0, rng.symmetric() * 10.0, 0.0))
            .collect();
        let g = Csr::build(&Topology::KNearest(5), &pts, 1.0).unwrap();
        let mut brute = std::collections::BTreeSet::new();
        for i in 0..pts.len() {
            let mut d: Vec<(f64, usize)> = (0..pts.len())
                .filter(|&j| j != i)
                .map(|j| (pts[i].distance_squared(pts[j]), j))
                .collect();
            d.sort_by(|a, b| a.partial_cmp(b).unwrap());
            for &(_, j) in &d[..5] {
                brute.insert((i.min(j), i.max(j)));
            }
        }
        assert_eq!(g.edges(), brute.len());
        for i in 0..pts.len() {
            for (j, _) in g.neighbours(i) {
                assert!(brute.contains(&(i.min(j), i.max(j))));
            }
        }
    }

    #[test]
    fn radius_graph_and_bad_edges() {
        let pts: Vec<DVec3> = (0..5).map(|i| DVec3::new(i as f64, 0.0, 0.0)).collect();
        let g = Csr::build(&Topology::Radius(1.5), &pts, 2.0).unwrap();
        assert_eq!(g.edges(), 4);
        assert_eq!(g.degree(2), 4.0);
        assert!(Csr::from_edges(3, &[(0, 3, 1.0)]).is_err());
        assert!(Csr::from_edges(3, &[(1, 1, 1.0)]).is_err());
        assert!(Csr::from_edges(3, &[(0, 1, 1.0), (1, 0, 1.0)]).is_err());
        assert!(Csr::from_edges(3, &[(0, 1, -1.0)]).is_err());
    }
}
