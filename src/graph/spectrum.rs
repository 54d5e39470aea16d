//! Algebraic connectivity `lambda_2(L)`: dense and exact for small graphs, block inverse
//! iteration with conjugate gradients for large ones (never an N×N matrix for large N).

use super::Csr;
use crate::rng::SplitMix64;
use nalgebra::{DMatrix, SymmetricEigen};

/// Graphs up to this many nodes get the dense symmetric eigen-decomposition.
pub const EXACT_MAX_NODES: usize = 400;

/// Block size of the inverse iteration: handles lambda_2 of multiplicity up to 3 and
/// converges at the rate lambda_2 / lambda_5.
const BLOCK: usize = 4;

/// The second-smallest eigenvalue of the Laplacian; 0 for a disconnected graph (and for
/// fewer than two nodes).
pub fn lambda2(g: &Csr) -> f64 {
    let n = g.nodes();
    if n < 2 || g.components().1 > 1 {
        return 0.0;
    }
    if n <= EXACT_MAX_NODES {
        lambda2_dense(g)
    } else {
        lambda2_sparse(g)
    }
}

fn lambda2_dense(g: &Csr) -> f64 {
    let n = g.nodes();
    let mut l = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        for (j, w) in g.neighbours(i) {
            l[(i, j)] -= w;
            l[(i, i)] += w;
        }
    }
    let mut ev: Vec<f64> = SymmetricEigen::new(l).eigenvalues.iter().copied().collect();
    ev.sort_by(|a, b| a.total_cmp(b));
    ev[1].max(0.0)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn remove_mean(x: &mut [f64]) {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    x.iter_mut().for_each(|v| *v -= m);
}

/// Orthonormalises the block against the constant vector and itself (modified Gram-Schmidt, twice).
fn orthonormalise(block: &mut [Vec<f64>]) {
    for _ in 0..2 {
        for k in 0..block.len() {
            remove_mean(&mut block[k]);
            for m in 0..k {
                let (done, rest) = block.split_at_mut(k);
                let c = dot(&done[m], &rest[0]);
                rest[0]
                    .iter_mut()
                    .zip(&done[m])
                    .for_each(|(x, q)| *x -= c * q);
            }
            let nrm = dot(&block[k], &block[k]).sqrt().max(1e-300);
            block[k].iter_mut().for_each(|x| *x /= nrm);
        }
    }
}

/// Solves L y = b for b orthogonal to the constant vector (CG on the complement).
fn cg_solve(g: &Csr, b: &[f64], tol: f64) -> Vec<f64> {
    let n = b.len();
    let mut x = vec![0.0; n];
    let mut r = b.to_vec();
    let mut p = r.clone();
    let mut ap = vec![0.0; n];
    let b2 = dot(b, b).max(1e-300);
    let mut rr = dot(&r, &r);
    for it in 0..20 * n.max(50) {
        if rr <= tol * tol * b2 {
            break;
        }
        g.laplacian_apply(&p, &mut ap);
        let alpha = rr / dot(&p, &ap);
        x.iter_mut().zip(&p).for_each(|(xi, pi)| *xi += alpha * pi);
        r.iter_mut().zip(&ap).for_each(|(ri, a)| *ri -= alpha * a);
        if it % 64 == 63 {
            remove_mean(&mut r);
        }
        let rr_new = dot(&r, &r);
        let beta = rr_new / rr;
        rr = rr_new;
        p.iter_mut()
            .zip(&r)
            .for_each(|(pi, ri)| *pi = ri + beta * *pi);
    }
    remove_mean(&mut x);
    x
}

fn lambda2_sparse(g: &Csr) -> f64 {
    let n = g.nodes();
    let mut rng = SplitMix64::new(0x1a2b);
    let mut block: Vec<Vec<f64>> = (0..BLOCK)
        .map(|_| (0..n).map(|_| rng.symmetric()).collect())
        .collect();
    orthonormalise(&mut block);
    let mut lx = vec![0.0; n];
    let mut last = f64::INFINITY;
    let mut lambda = f64::INFINITY;
    for _ in 0..200 {
        let mut next: Vec<Vec<f64>> = block.iter().map(|x| cg_solve(g, x, 1e-9)).collect();
        orthonormalise(&mut next);
        // Rayleigh-Ritz with the exact operator on the new subspace.
        let lq: Vec<Vec<f64>> = next
            .iter()
            .map(|q| {
                g.laplacian_apply(q, &mut lx);
                lx.clone()
            })
            .collect();
        let t = DMatrix::from_fn(BLOCK, BLOCK, |a, b| {
            0.5 * (dot(&next[a], &lq[b]) + dot(&next[b], &lq[a]))
        });
        let eig = SymmetricEigen::new(t);
        let mut order: Vec<usize> = (0..BLOCK).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        lambda = eig.eigenvalues[order[0]];
        block = order
            .iter()
            .map(|&c| {
                let mut v = vec![0.0; n];
                for (k, q) in next.iter().enumerate() {
                    let w = eig.eigenvectors[(k, c)];
                    v.iter_mut().zip(q).for_each(|(vi, qi)| *vi += w * qi);
                }
                v
            })
            .collect();
        if (last - lambda).abs() <= 1e-12 * lambda.abs() {
            break;
        }
        last = lambda;
    }
    lambda.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::super::{Csr, Topology};
    use super::*;
    use glam::DVec3;

    fn path(n: usize) -> Csr {
        let e: Vec<_> = (0..n - 1).map(|i| (i, i + 1, 1.0)).collect();
        Csr::from_edges(n, &e).unwrap()
    }

    fn ring(n: usize) -> Csr {
        Csr::build(&Topology::Ring, &vec![DVec3::ZERO; n], 1.0).unwrap()
    }

    #[test]
    fn closed_forms_dense_and_sparse() {
        use std::f64::consts::PI;
        for n in [5usize, 64, 300, 1200, 3000] {
            let lr = 2.0 * (1.0 - (2.0 * PI / n as f64).cos());
            let lp = 2.0 * (1.0 - (PI / n as f64).cos());
            let (gr, gp) = (lambda2(&ring(n)), lambda2(&path(n)));
            assert!((gr - lr).abs() <= 1e-8 * lr, "ring {n}: {gr} vs {lr}");
            assert!((gp - lp).abs() <= 1e-8 * lp, "path {n}: {gp} vs {lp}");
        }
        for n in [4usize, 50, 600] {
            let g = Csr::build(&Topology::Complete, &vec![DVec3::ZERO; n], 1.0).unwrap();
            assert!(
                (lambda2(&g) - n as f64).abs() < 1e-8 * n as f64,
                "complete {n}"
            );
        }
    }

    #[test]
    fn disconnected_graph_gives_zero_and_components() {
        for n in [10usize, 1000] {
            let e: Vec<_> = (0..n - 1)
                .filter(|&i| i != n / 2)
                .map(|i| (i, i + 1, 1.0))
                .collect();
            let g = Csr::from_edges(n + 1, &e).unwrap(); // node n isolated too
            assert_eq!(g.components().1, 3);
            assert_eq!(lambda2(&g), 0.0);
        }
    }
}
