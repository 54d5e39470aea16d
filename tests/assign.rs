//! The show assignment is exactly optimal: equal to brute force over every permutation on
//! small swarms, and to an independent O(N³) Hungarian method on a few hundred drones, on
//! costs quantised to 1e-6 m².

use glam::DVec3;
use swarmlight::rng::SplitMix64;
use swarmlight::show::assign::{assign, cost, hungarian};

fn cloud(rng: &mut SplitMix64, n: usize, scale: f64, z: f64) -> Vec<DVec3> {
    (0..n)
        .map(|_| {
            DVec3::new(
                rng.symmetric() * scale,
                rng.symmetric() * scale,
                z + rng.symmetric() * scale * 0.3,
            )
        })
        .collect()
}

fn total(from: &[DVec3], to: &[DVec3], target_of: &[usize]) -> i64 {
    target_of
        .iter()
        .enumerate()
        .map(|(i, &j)| cost(from[i], to[j]))
        .sum()
}

fn permutations(n: usize) -> Vec<Vec<usize>> {
    if n == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for p in permutations(n - 1) {
        for k in 0..=p.len() {
            let mut q = p.clone();
            q.insert(k, n - 1);
            out.push(q);
        }
    }
    out
}

#[test]
fn equals_brute_force_on_small_swarms() {
    let mut rng = SplitMix64::new(5);
    for n in 1..=7 {
        for _ in 0..20 {
            let a = cloud(&mut rng, n, 10.0, 0.0);
            let b = cloud(&mut rng, n, 10.0, 5.0);
            let best = permutations(n)
                .iter()
                .map(|p| total(&a, &b, p))
                .min()
                .unwrap();
            let got = assign(&a, &b);
            let mut seen = got.target_of.clone();
            seen.sort_unstable();
            assert_eq!(seen, (0..n).collect::<Vec<_>>(), "not a permutation");
            assert_eq!(got.cost_quanta, best, "n = {n}");
            assert_eq!(total(&a, &b, &got.target_of), got.cost_quanta);
        }
    }
}

/// Random clouds and the structured takeoff grid → sphere, both above the coarse-level
/// threshold (400), so the coarse-to-fine path and the N² pricing are exercised.
#[test]
fn equals_an_independent_exact_method_on_hundreds() {
    let mut rng = SplitMix64::new(9);
    let a = cloud(&mut rng, 600, 60.0, 0.0);
    let b = cloud(&mut rng, 600, 30.0, 80.0);
    let h = hungarian(&a, &b);
    assert_eq!(assign(&a, &b).cost_quanta, total(&a, &b, &h));

    let n = 900;
    let grid: Vec<DVec3> = (0..n)
        .map(|k| DVec3::new((k % 30) as f64 * 3.0, (k / 30) as f64 * 3.0, 0.0))
        .collect();
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let sphere: Vec<DVec3> = (0..n)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let th = golden * k as f64;
            DVec3::new(
                45.0 + 30.0 * r * th.cos(),
                45.0 + 30.0 * r * th.sin(),
                100.0 + 30.0 * z,
            )
        })
        .collect();
    let got = assign(&grid, &sphere);
    let h = hungarian(&grid, &sphere);
    assert_eq!(got.cost_quanta, total(&grid, &sphere, &h));
    assert!((got.cost_m2 - got.cost_quanta as f64 * 1e-6).abs() < 1e-6 * n as f64);
}

#[test]
fn identical_sets_map_onto_themselves() {
    let mut rng = SplitMix64::new(2);
    let a = cloud(&mut rng, 700, 50.0, 10.0);
    let got = assign(&a, &a);
    assert_eq!(got.cost_quanta, 0);
    assert!(got.target_of.iter().enumerate().all(|(i, &j)| i == j));
}
