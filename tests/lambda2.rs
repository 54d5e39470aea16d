//! lambda_2 at scale: closed forms at a million nodes (path, ring, square grid: a simple
//! value, a double one and a tiny one), the iterative solver against the dense one below
//! 400 nodes, and disconnected graphs.

use std::f64::consts::PI;
use std::time::Instant;
use swarmlight::graph::{
    lambda2, lambda2_estimate, lambda2_lobpcg, Csr, Lambda2Estimate, Topology,
};
use swarmlight::rng::SplitMix64;

fn path(n: usize) -> Csr {
    let e: Vec<_> = (0..n - 1).map(|i| (i, i + 1, 1.0)).collect();
    Csr::from_edges(n, &e).unwrap()
}

fn ring(n: usize) -> Csr {
    let mut e: Vec<_> = (0..n - 1).map(|i| (i, i + 1, 1.0)).collect();
    e.push((0, n - 1, 1.0));
    Csr::from_edges(n, &e).unwrap()
}

/// The `a` x `b` grid graph (4-neighbour).
fn grid(a: usize, b: usize) -> Csr {
    let mut e = Vec::with_capacity(2 * a * b);
    for i in 0..a {
        for j in 0..b {
            let k = i * b + j;
            if i + 1 < a {
                e.push((k, k + b, 1.0));
            }
            if j + 1 < b {
                e.push((k, k + 1, 1.0));
            }
        }
    }
    Csr::from_edges(a * b, &e).unwrap()
}

/// `4 sin^2(pi / (2 m))`: `2 (1 - cos(pi / m))` without its cancellation (at m = 1e6 the
/// cosine form loses 7 of its 16 digits).
fn path_lambda2(m: usize) -> f64 {
    4.0 * (PI / (2.0 * m as f64)).sin().powi(2)
}

/// The estimate is within 1e-6 of the truth, and its own certificate brackets the truth.
fn check(name: &str, g: &Csr, exact: f64) {
    let t = Instant::now();
    let e: Lambda2Estimate = lambda2_estimate(g);
    let rel = (e.value - exact) / exact;
    eprintln!(
        "{name}: {} nodes, lambda2 {:.10e} (exact {exact:.10e}, rel {rel:.1e}, bound {:.1e}), {} iterations, {} levels, {:.2} s",
        g.nodes(),
        e.value,
        e.bound,
        e.iterations,
        e.levels,
        t.elapsed().as_secs_f64()
    );
    assert!(rel.abs() <= 1e-6, "{name}: relative error {rel:.2e}");
    assert!(e.bound <= 1e-6, "{name}: bound {:.2e} above 1e-6", e.bound);
    // Rounding in the Ritz values is about 1e-12 relative here (16 digits, sums over 1e6).
    assert!(
        exact <= e.value * (1.0 + 1e-10) && exact >= e.value * (1.0 - e.bound - 1e-10),
        "{name}: exact {exact:e} outside the certified [{:e}, {:e}]",
        e.value * (1.0 - e.bound),
        e.value
    );
}

#[test]
fn path_of_a_million_nodes() {
    let n = 1_000_000;
    check("path", &path(n), path_lambda2(n));
}

#[test]
fn ring_of_a_million_nodes_double_eigenvalue() {
    let n = 1_000_000;
    check("ring", &ring(n), 4.0 * (PI / n as f64).sin().powi(2));
}

#[test]
fn square_grid_of_a_million_nodes_double_eigenvalue() {
    check("grid", &grid(1000, 1000), path_lambda2(1000));
}

#[test]
fn iterative_equals_dense_below_400_nodes() {
    let mut rng = SplitMix64::new(5);
    let mut graphs: Vec<(String, Csr)> = Vec::new();
    for &(n, k, dim) in &[
        (150usize, 4usize, 2usize),
        (260, 6, 3),
        (399, 5, 2),
        (333, 8, 3),
    ] {
        let pts: Vec<glam::DVec3> = (0..n)
            .map(|_| {
                let z = if dim == 3 {
                    rng.symmetric() * 20.0
                } else {
                    0.0
                };
                glam::DVec3::new(rng.symmetric() * 60.0, rng.symmetric() * 15.0, z)
            })
            .collect();
        let g = Csr::build(&Topology::KNearest(k), &pts, 1.0).unwrap();
        if g.components().1 == 1 {
            graphs.push((format!("{k}-nearest over {n} points in {dim}D"), g));
        }
    }
    // Random positive weights on a ring with chords.
    let n = 397;
    let mut e: Vec<_> = (0..n)
        .map(|i| (i, (i + 1) % n, 0.1 + rng.symmetric().abs()))
        .collect();
    e.extend((0..n / 3).map(|i| (i, i + n / 2, 0.01 + rng.symmetric().abs())));
    let e: Vec<_> = e
        .into_iter()
        .map(|(i, j, w)| (i.min(j), i.max(j), w))
        .collect();
    graphs.push((
        "weighted ring with chords".into(),
        Csr::from_edges(n, &e).unwrap(),
    ));
    // Two 60-cliques joined by a 200-node path: a tiny lambda_2 next to large ones.
    let mut e = Vec::new();
    for base in [0usize, 260] {
        for i in 0..60 {
            for j in i + 1..60 {
                e.push((base + i, base + j, 1.0));
            }
        }
    }
    e.extend((59..260).map(|i| (i, i + 1, 1.0)));
    graphs.push(("barbell".into(), Csr::from_edges(320, &e).unwrap()));
    graphs.push(("grid 19x21".into(), grid(19, 21)));
    // The smallest: two nodes (a subspace of one vector), three, a triangle.
    graphs.push(("path 2".into(), path(2)));
    graphs.push(("path 3".into(), path(3)));
    graphs.push(("ring 3".into(), ring(3)));
    assert!(graphs.len() >= 6, "random graphs came out disconnected");
    for (name, g) in &graphs {
        let dense = lambda2(g);
        let it = lambda2_lobpcg(g);
        let rel = (it.value - dense) / dense;
        assert!(
            rel.abs() <= 1e-6 && it.bound <= 1e-6,
            "{name}: iterative {:e} (bound {:e}) vs dense {dense:e}",
            it.value,
            it.bound
        );
    }
}

#[test]
fn disconnected_graphs_have_zero_lambda2() {
    let n = 1_000_000;
    let e: Vec<_> = (0..n - 1)
        .filter(|&i| i != n / 3)
        .map(|i| (i, i + 1, 1.0))
        .collect();
    let split = Csr::from_edges(n, &e).unwrap();
    let isolated = Csr::from_edges(
        n + 1,
        &(0..n - 1).map(|i| (i, i + 1, 1.0)).collect::<Vec<_>>(),
    )
    .unwrap();
    for g in [&split, &isolated] {
        assert_eq!(g.components().1, 2);
        assert_eq!(lambda2(g), 0.0);
        let e = lambda2_lobpcg(g);
        assert_eq!((e.value, e.bound), (0.0, 0.0));
    }
}

/// A complete graph's lambda_2 (= N) has multiplicity N - 1, so the block is one cluster with
/// no gap to the rest: the value is still right and certified, in a few iterations.
#[test]
fn complete_graph_many_fold_eigenvalue() {
    let n = 600;
    let g = Csr::build(&Topology::Complete, &vec![glam::DVec3::ZERO; n], 1.0).unwrap();
    let e = lambda2_lobpcg(&g);
    assert!((e.value - n as f64).abs() <= 1e-6 * n as f64, "{e:?}");
    assert!(e.bound <= 1e-6 && e.iterations < 50, "{e:?}");
}
