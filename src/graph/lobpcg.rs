//! `lambda_2` of a large graph: LOBPCG (Knyazev 2001) on the complement of the constant
//! vector, preconditioned by the smoothed-aggregation V-cycle of [`super::amg`], started
//! from the coarsest level's eigenvectors prolonged to the graph, and stopped on an a
//! posteriori error bound.
//!
//! **Certificate.** The smallest Ritz value `theta_1` of a subspace orthogonal to the
//! constants is an upper bound on `lambda_2` (min-max). For a lower bound the cluster of the
//! `c` lowest Ritz pairs with residual block `R = L X - X Theta` satisfies the quadratic
//! residual bound `theta_1 - lambda_2 <= ||R||_F^2 / delta` (Kato-Temple for one vector,
//! Mathias 1998 for a cluster), `delta` the gap from the cluster to the rest of the spectrum,
//! estimated by the next Ritz value `theta_(c+1) - theta_c`; or the linear bound `||r_1||`
//! where that is smaller. The run stops when the best such bound is below [`TOLERANCE`] `* theta_1`; the bound is returned with the value.
//! Like every iterative eigensolver it assumes no eigenvalue below the block was missed; the
//! start from the coarse space (which contains the smooth vectors) makes that unlikely.

use super::amg::{Hierarchy, Sparse};
use super::spectrum::{dot, remove_mean};
use super::Csr;
use nalgebra::{DMatrix, SymmetricEigen};

/// Block size: handles `lambda_2` of multiplicity up to 3 (a cube lattice's is 3).
const BLOCK: usize = 4;
/// Relative error the bound must reach (ten times tighter than the 1e-6 asked of it).
pub const TOLERANCE: f64 = 1e-7;
/// Relative error the live graph's `lambda_2` is computed to at a flight's samples
/// (`lambda2_live_min`: a monitor of connectivity, read to three digits).
pub const LIVE_TOLERANCE: f64 = 1e-4;
/// Most LOBPCG iterations before giving up (the bound then says how far it got).
const MAX_ITERATIONS: usize = 300;

/// `lambda_2` with its certificate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lambda2Estimate {
    /// The smallest Ritz value: `lambda_2` from above.
    pub value: f64,
    /// Relative error bound `(value - lambda_2) / value` from the residuals (see the module).
    pub bound: f64,
    /// LOBPCG iterations taken.
    pub iterations: usize,
    /// Multigrid levels (1: the coarsest dense solve alone).
    pub levels: usize,
}

impl Lambda2Estimate {
    /// A value known exactly (to rounding): bound 0, no iterations.
    pub fn exact(value: f64) -> Self {
        Self {
            value,
            bound: 0.0,
            iterations: 0,
            levels: 0,
        }
    }
}

type Block = Vec<Vec<f64>>;

/// `lambda_2` by preconditioned LOBPCG, whatever the graph's size (0, with bound 0, for a
/// disconnected graph or fewer than 2 nodes); [`super::lambda2`] uses it above
/// [`super::EXACT_MAX_NODES`] nodes.
pub fn lambda2_lobpcg(g: &Csr) -> Lambda2Estimate {
    lambda2_lobpcg_within(g, TOLERANCE)
}

/// [`lambda2_lobpcg`] stopped once the relative error bound is below `tolerance` (the live
/// graph's monitoring asks [`LIVE_TOLERANCE`]).
pub fn lambda2_lobpcg_within(g: &Csr, tolerance: f64) -> Lambda2Estimate {
    let n = g.nodes();
    if n < 2 || g.components().1 > 1 {
        return Lambda2Estimate::exact(0.0);
    }
    let h = Hierarchy::new(Sparse::laplacian(g));
    let l = h.operator();
    let mut x = h.coarse_start(BLOCK.min(n - 1));
    orthonormalise(&mut x, &[], 1e-10);
    let m = x.len();
    let mut lx = apply_all(l, &x);
    let (mut theta, mut xs) = rayleigh_ritz(&x, &lx, m);
    x = combine(&x, &xs);
    lx = combine(&lx, &xs);
    let mut p: Block = Vec::new();
    let mut bound = f64::INFINITY;
    let mut iterations = 0;
    while iterations < MAX_ITERATIONS {
        let r: Block = (0..m)
            .map(|k| {
                lx[k]
                    .iter()
                    .zip(&x[k])
                    .map(|(a, b)| a - theta[k] * b)
                    .collect()
            })
            .collect();
        bound = cluster_bound(&theta, &r) / theta[0].max(1e-300);
        if bound <= tolerance {
            break;
        }
        iterations += 1;
        let mut w: Block = r
            .iter()
            .map(|ri| {
                let mut z = vec![0.0; n];
                h.precondition(ri, &mut z);
                z
            })
            .collect();
        let mut basis = std::mem::take(&mut x);
        orthonormalise(&mut w, &basis, 1e-10);
        basis.extend(w);
        orthonormalise(&mut p, &basis, 1e-10);
        basis.append(&mut p);
        let lb = apply_all(l, &basis);
        (theta, xs) = rayleigh_ritz(&basis, &lb, m);
        x = combine(&basis, &xs);
        lx = combine(&lb, &xs);
        let tail = xs.rows(m, basis.len() - m).into_owned();
        p = combine(&basis[m..], &tail);
    }
    Lambda2Estimate {
        value: theta[0],
        bound,
        iterations,
        levels: h.depth(),
    }
}

/// The best quadratic residual bound over the leading clusters (absolute), or the linear
/// one, `||r_1||` (Krylov-Bogoliubov: an eigenvalue lies that close to `theta_1`), where it
/// is smaller, as when the whole block is one cluster (a complete graph's `lambda_2` has
/// multiplicity N - 1, and no gap shows in the block).
fn cluster_bound(theta: &[f64], r: &Block) -> f64 {
    let mut best = dot(&r[0], &r[0]).sqrt();
    let mut frob2 = 0.0;
    for c in 1..theta.len() {
        frob2 += dot(&r[c - 1], &r[c - 1]);
        let gap = theta[c] - theta[c - 1];
        if gap > 0.0 {
            best = best.min(frob2 / gap);
        }
    }
    best
}

fn apply_all(l: &Sparse, v: &[Vec<f64>]) -> Block {
    v.iter()
        .map(|q| {
            let mut y = vec![0.0; q.len()];
            l.apply(q, &mut y);
            y
        })
        .collect()
}

/// `sum_k v_k c_kj` for each column `j` of `c`, in one pass over the nodes.
fn combine(v: &[Vec<f64>], c: &DMatrix<f64>) -> Block {
    let n = v.first().map_or(0, |q| q.len());
    let (s, m) = (c.nrows(), c.ncols());
    let mut out: Block = vec![vec![0.0; n]; m];
    const CHUNK: usize = 4096;
    let mut start = 0;
    while start < n {
        let end = (start + CHUNK).min(n);
        for (k, q) in v.iter().enumerate().take(s) {
            for (j, y) in out.iter_mut().enumerate() {
                let w = c[(k, j)];
                y[start..end]
                    .iter_mut()
                    .zip(&q[start..end])
                    .for_each(|(yi, qi)| *yi += w * qi);
            }
        }
        start = end;
    }
    out
}

/// The `m` lowest Ritz values of the orthonormal basis `v` (with `lv = L v`) and their
/// coefficient vectors (columns).
fn rayleigh_ritz(v: &[Vec<f64>], lv: &[Vec<f64>], m: usize) -> (Vec<f64>, DMatrix<f64>) {
    let s = v.len();
    let mut g = DMatrix::zeros(s, s);
    for a in 0..s {
        for b in a..s {
            g[(a, b)] = dot(&v[a], &lv[b]);
            g[(b, a)] = g[(a, b)];
        }
    }
    let eig = SymmetricEigen::new(g);
    let mut order: Vec<usize> = (0..s).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let m = m.min(s);
    let theta = order[..m].iter().map(|&c| eig.eigenvalues[c]).collect();
    let c = DMatrix::from_fn(s, m, |k, j| eig.eigenvectors[(k, order[j])]);
    (theta, c)
}

/// Makes `block` mean-zero, orthogonal to the orthonormal `against` and orthonormal itself
/// (modified Gram-Schmidt, a second pass when the first cancelled more than 30 % of the
/// norm: Kahan's "twice is enough"); drops a vector that keeps less than `drop` of its norm.
fn orthonormalise(block: &mut Block, against: &[Vec<f64>], drop: f64) {
    let mut kept: Block = Vec::with_capacity(block.len());
    for mut v in block.drain(..) {
        let start = dot(&v, &v).sqrt();
        let mut nrm = start;
        for _ in 0..2 {
            let before = nrm;
            remove_mean(&mut v);
            for q in against.iter().chain(kept.iter()) {
                let c = dot(q, &v);
                v.iter_mut().zip(q).for_each(|(x, qi)| *x -= c * qi);
            }
            nrm = dot(&v, &v).sqrt();
            if nrm > 0.7 * before {
                break;
            }
        }
        if nrm > drop * start && nrm > 0.0 {
            v.iter_mut().for_each(|x| *x /= nrm);
            kept.push(v);
        }
    }
    *block = kept;
}
