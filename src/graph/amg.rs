//! Smoothed-aggregation algebraic multigrid for graph Laplacians: the preconditioner that
//! makes `lambda_2` cost near-linear in the number of drones.
//!
//! Each level groups strongly connected nodes into aggregates (about a node and its
//! neighbours), smooths the piecewise-constant prolongator once with damped Jacobi, and takes
//! the Galerkin operator `A_c = P^T A P`. Because `P 1 = 1` and `A 1 = 0`, every level is
//! again a matrix with zero row sums whose null space is the constant vector, so a V-cycle
//! applied to a mean-zero vector stays consistent. The coarsest level is solved exactly with
//! a dense pseudo-inverse.

use nalgebra::{DMatrix, SymmetricEigen};

/// Levels stop coarsening at or below this many nodes (then a dense pseudo-inverse).
const COARSEST_MAX: usize = 300;
/// At most this many levels.
const MAX_LEVELS: usize = 30;
/// An off-diagonal `a_ij < 0` is strong when `-a_ij >= STRENGTH * sqrt(a_ii a_jj)`.
const STRENGTH: f64 = 0.08;

/// A square or rectangular sparse matrix in CSR form (f64 values).
#[derive(Clone, Debug)]
pub(crate) struct Sparse {
    pub(crate) cols: usize,
    pub(crate) ptr: Vec<usize>,
    pub(crate) idx: Vec<u32>,
    pub(crate) val: Vec<f64>,
}

impl Sparse {
    pub(crate) fn rows(&self) -> usize {
        self.ptr.len() - 1
    }

    /// The Laplacian `L = D - A` of a graph, diagonal included.
    pub(crate) fn laplacian(g: &super::Csr) -> Self {
        let n = g.nodes();
        let mut ptr = Vec::with_capacity(n + 1);
        let mut idx = Vec::with_capacity(g.col.len() + n);
        let mut val = Vec::with_capacity(g.col.len() + n);
        ptr.push(0);
        for i in 0..n {
            idx.push(i as u32);
            val.push(g.degree(i));
            for (j, w) in g.neighbours(i) {
                idx.push(j as u32);
                val.push(-w);
            }
            ptr.push(idx.len());
        }
        Self {
            cols: n,
            ptr,
            idx,
            val,
        }
    }

    fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.ptr[i]..self.ptr[i + 1];
        self.idx[r.clone()]
            .iter()
            .zip(&self.val[r])
            .map(|(&j, &v)| (j as usize, v))
    }

    /// `y = A x`.
    pub(crate) fn apply(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = self.row(i).map(|(j, v)| v * x[j]).sum();
        }
    }

    fn diagonal(&self) -> Vec<f64> {
        (0..self.rows())
            .map(|i| self.row(i).find(|&(j, _)| j == i).map_or(0.0, |e| e.1))
            .collect()
    }

    fn transpose(&self) -> Self {
        let mut ptr = vec![0usize; self.cols + 1];
        for &j in &self.idx {
            ptr[j as usize + 1] += 1;
        }
        for j in 0..self.cols {
            ptr[j + 1] += ptr[j];
        }
        let mut next = ptr.clone();
        let mut idx = vec![0u32; self.idx.len()];
        let mut val = vec![0.0; self.val.len()];
        for i in 0..self.rows() {
            for (j, v) in self.row(i) {
                idx[next[j]] = i as u32;
                val[next[j]] = v;
                next[j] += 1;
            }
        }
        Self {
            cols: self.rows(),
            ptr,
            idx,
            val,
        }
    }

    /// `A B` (Gustavson's row-by-row product with a dense accumulator).
    fn mul(&self, b: &Sparse) -> Self {
        let mut acc = vec![0.0; b.cols];
        let mut seen = vec![usize::MAX; b.cols];
        let mut touched: Vec<u32> = Vec::new();
        let mut out = Self {
            cols: b.cols,
            ptr: vec![0],
            idx: Vec::with_capacity(self.idx.len()),
            val: Vec::with_capacity(self.idx.len()),
        };
        for i in 0..self.rows() {
            touched.clear();
            for (k, a) in self.row(i) {
                for (j, v) in b.row(k) {
                    if seen[j] != i {
                        seen[j] = i;
                        acc[j] = 0.0;
                        touched.push(j as u32);
                    }
                    acc[j] += a * v;
                }
            }
            touched.sort_unstable();
            for &j in &touched {
                out.idx.push(j);
                out.val.push(acc[j as usize]);
            }
            out.ptr.push(out.idx.len());
        }
        out
    }
}

/// Groups nodes into aggregates (Vaněk, Mandel and Brezina's three passes): a node whose
/// strong neighbours are all free starts an aggregate with them; a node left over joins the
/// aggregate of its strongest neighbour; what is still left starts aggregates of its own.
/// Returns the aggregate of each node and the number of aggregates.
fn aggregate(a: &Sparse, diag: &[f64]) -> (Vec<u32>, usize) {
    const FREE: u32 = u32::MAX;
    let n = a.rows();
    let strong = |i: usize| {
        a.row(i)
            .filter(move |&(j, v)| j != i && -v >= STRENGTH * (diag[i] * diag[j]).sqrt())
    };
    let mut agg = vec![FREE; n];
    let mut count = 0u32;
    for i in 0..n {
        if agg[i] == FREE && strong(i).all(|(j, _)| agg[j] == FREE) {
            agg[i] = count;
            strong(i).for_each(|(j, _)| agg[j] = count);
            count += 1;
        }
    }
    let first = agg.clone();
    for (i, slot) in agg.iter_mut().enumerate() {
        if *slot == FREE {
            let best = strong(i)
                .filter(|&(j, _)| first[j] != FREE)
                .min_by(|x, y| x.1.total_cmp(&y.1));
            if let Some((j, _)) = best {
                *slot = first[j];
            }
        }
    }
    for i in 0..n {
        if agg[i] == FREE {
            agg[i] = count;
            strong(i).for_each(|(j, _)| {
                if agg[j] == FREE {
                    agg[j] = count;
                }
            });
            count += 1;
        }
    }
    (agg, count as usize)
}

/// The smoothed prolongator `P = (I - omega D^-1 A) P_hat`, with `P_hat` the aggregates'
/// indicator and `omega = 4 / (3 rho)`, `rho` Gershgorin's bound on `D^-1 A`.
fn prolongator(a: &Sparse, diag: &[f64], agg: &[u32], coarse: usize) -> Sparse {
    let rho = (0..a.rows())
        .map(|i| a.row(i).map(|(_, v)| v.abs()).sum::<f64>() / diag[i])
        .fold(0.0, f64::max);
    let omega = 4.0 / (3.0 * rho);
    let mut acc = vec![0.0; coarse];
    let mut touched: Vec<u32> = Vec::new();
    let mut p = Sparse {
        cols: coarse,
        ptr: vec![0],
        idx: Vec::new(),
        val: Vec::new(),
    };
    for i in 0..a.rows() {
        touched.clear();
        let mut add = |c: u32, v: f64, touched: &mut Vec<u32>| {
            if !touched.contains(&c) {
                touched.push(c);
                acc[c as usize] = 0.0;
            }
            acc[c as usize] += v;
        };
        add(agg[i], 1.0, &mut touched);
        for (j, v) in a.row(i) {
            add(agg[j], -omega * v / diag[i], &mut touched);
        }
        touched.sort_unstable();
        for &c in &touched {
            p.idx.push(c);
            p.val.push(acc[c as usize]);
        }
        p.ptr.push(p.idx.len());
    }
    p
}

/// One level above the coarsest: its operator, diagonal, and the prolongator from the next
/// coarser level to it (with its transpose, the restriction).
struct Level {
    a: Sparse,
    diag: Vec<f64>,
    p: Sparse,
    pt: Sparse,
}

/// A multigrid hierarchy for one connected graph's Laplacian.
pub(crate) struct Hierarchy {
    /// The levels that coarsen, finest first (none for a graph already small enough).
    levels: Vec<Level>,
    /// The coarsest operator (the graph's own when `levels` is empty).
    coarsest: Sparse,
    /// Its eigenvectors (columns) and eigenvalues, for the pseudo-inverse.
    coarse_vectors: DMatrix<f64>,
    coarse_values: Vec<f64>,
}

impl Hierarchy {
    /// Builds the levels down to [`COARSEST_MAX`] nodes (or until coarsening stalls).
    pub(crate) fn new(l: Sparse) -> Self {
        let mut levels = Vec::new();
        let mut a = l;
        while a.rows() > COARSEST_MAX && levels.len() < MAX_LEVELS {
            let diag = a.diagonal();
            let (agg, coarse) = aggregate(&a, &diag);
            if coarse as f64 > 0.85 * a.rows() as f64 {
                break;
            }
            let p = prolongator(&a, &diag, &agg, coarse);
            let pt = p.transpose();
            let next = pt.mul(&a.mul(&p));
            levels.push(Level { a, diag, p, pt });
            a = next;
        }
        let m = a.rows();
        let mut dense = DMatrix::zeros(m, m);
        for i in 0..m {
            for (j, v) in a.row(i) {
                dense[(i, j)] = v;
            }
        }
        let eig = SymmetricEigen::new((&dense + dense.transpose()) * 0.5);
        Self {
            levels,
            coarsest: a,
            coarse_values: eig.eigenvalues.iter().copied().collect(),
            coarse_vectors: eig.eigenvectors,
        }
    }

    /// Number of levels, the finest and the coarsest included.
    pub(crate) fn depth(&self) -> usize {
        self.levels.len() + 1
    }

    /// The finest operator.
    pub(crate) fn operator(&self) -> &Sparse {
        self.levels.first().map_or(&self.coarsest, |l| &l.a)
    }

    /// `m` start vectors: the coarsest operator's lowest non-constant eigenvectors, prolonged
    /// level by level to the finest (pseudo-random vectors where the coarsest is too small).
    pub(crate) fn coarse_start(&self, m: usize) -> Vec<Vec<f64>> {
        let mut order: Vec<usize> = (0..self.coarse_values.len()).collect();
        order.sort_by(|&a, &b| self.coarse_values[a].total_cmp(&self.coarse_values[b]));
        let mut rng = crate::rng::SplitMix64::new(0x1a2b);
        let n = self.operator().rows();
        (0..m)
            .map(|k| {
                let Some(&c) = order.get(k + 1) else {
                    return (0..n).map(|_| rng.symmetric()).collect();
                };
                let mut v: Vec<f64> = self.coarse_vectors.column(c).iter().copied().collect();
                for lv in self.levels.iter().rev() {
                    let mut up = vec![0.0; lv.p.rows()];
                    lv.p.apply(&v, &mut up);
                    v = up;
                }
                v
            })
            .collect()
    }

    /// `z ~ A^+ r` by one symmetric V(1,1)-cycle (forward Gauss-Seidel before, backward
    /// after), for `r` orthogonal to the constant vector; `z` comes back mean-zero.
    pub(crate) fn precondition(&self, r: &[f64], z: &mut [f64]) {
        self.cycle(0, r, z);
        super::spectrum::remove_mean(z);
    }

    fn cycle(&self, k: usize, b: &[f64], x: &mut [f64]) {
        let Some(lv) = self.levels.get(k) else {
            self.coarse_solve(b, x);
            return;
        };
        x.iter_mut().for_each(|v| *v = 0.0);
        gauss_seidel(&lv.a, &lv.diag, b, x, false);
        let mut r = vec![0.0; b.len()];
        lv.a.apply(x, &mut r);
        r.iter_mut().zip(b).for_each(|(ri, bi)| *ri = bi - *ri);
        let mut rc = vec![0.0; lv.p.cols];
        lv.pt.apply(&r, &mut rc);
        let mut xc = vec![0.0; rc.len()];
        self.cycle(k + 1, &rc, &mut xc);
        lv.p.apply(&xc, &mut r);
        x.iter_mut().zip(&r).for_each(|(xi, ci)| *xi += ci);
        gauss_seidel(&lv.a, &lv.diag, b, x, true);
    }

    /// Pseudo-inverse of the coarsest operator (its null space, the constants, dropped).
    fn coarse_solve(&self, b: &[f64], x: &mut [f64]) {
        let v = &self.coarse_vectors;
        let top = self.coarse_values.iter().fold(0.0f64, |m, &e| m.max(e));
        x.iter_mut().for_each(|e| *e = 0.0);
        for (c, &e) in self.coarse_values.iter().enumerate() {
            if e <= 1e-12 * top {
                continue;
            }
            let col = v.column(c);
            let proj: f64 = col.iter().zip(b).map(|(a, b)| a * b).sum::<f64>() / e;
            x.iter_mut()
                .zip(col.iter())
                .for_each(|(xi, a)| *xi += proj * a);
        }
    }
}

/// One Gauss-Seidel sweep on `A x = b`, forward or backward.
fn gauss_seidel(a: &Sparse, diag: &[f64], b: &[f64], x: &mut [f64], backward: bool) {
    let n = b.len();
    for t in 0..n {
        let i = if backward { n - 1 - t } else { t };
        let mut s = b[i];
        for (j, v) in a.row(i) {
            if j != i {
                s -= v * x[j];
            }
        }
        x[i] = s / diag[i];
    }
}
