//! Algebraic connectivity `lambda_2(L)`: dense and exact for small graphs, preconditioned
//! LOBPCG with a certified error bound for large ones (never an N×N matrix for large N).

use super::{lambda2_lobpcg, Csr, Lambda2Estimate};
use nalgebra::{DMatrix, SymmetricEigen};

/// Graphs up to this many nodes get the dense symmetric eigen-decomposition.
pub const EXACT_MAX_NODES: usize = 400;

/// The second-smallest eigenvalue of the Laplacian; 0 for a disconnected graph (and for
/// fewer than two nodes).
pub fn lambda2(g: &Csr) -> f64 {
    lambda2_estimate(g).value
}

/// [`lambda2`] with its relative error bound: 0 where it is exact (disconnected graphs, and
/// the dense decomposition up to [`EXACT_MAX_NODES`], good to rounding), the LOBPCG
/// certificate above.
pub fn lambda2_estimate(g: &Csr) -> Lambda2Estimate {
    let n = g.nodes();
    if n > EXACT_MAX_NODES {
        lambda2_lobpcg(g)
    } else if n < 2 || g.components().1 > 1 {
        Lambda2Estimate::exact(0.0)
    } else {
        Lambda2Estimate::exact(lambda2_dense(g))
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

pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(super) fn remove_mean(x: &mut [f64]) {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    x.iter_mut().for_each(|v| *v -= m);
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
