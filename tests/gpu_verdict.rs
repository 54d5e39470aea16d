//! CPU = GPU in distribution: a windy show with the safety filter acting, flown on 20 seeds on
//! each backend (`show --seeds`' machinery), gives the same verdict. A single flight is
//! chaotic once the filter's decisions part (f64 on the CPU, f32 on the GPU), so the seeds'
//! closest approaches and worst tracking errors are compared as samples, by the two-sample
//! Kolmogorov–Smirnov test with its exact p-value, and the breach probability by the pooled
//! two-proportion test; each fails below p = 0.01. The seeds are fixed, so the test gives the
//! same answer every run: 0.01 is the chance that two backends flying the same distribution
//! would be told apart by these 20 seeds.

mod common;
use std::path::Path;
use swarmlight::show::{file::Show, plan, verdict};

/// 24 drones cross 60 m along an 8 m/s wind in a 4 m grid: the filter's distance with RTK
/// float (4.27 m) is above the spacing, so it acts on every flight, and the closest pair
/// comes below the 3 m limit on about half the seeds.
const SHOW: &str = r#"
name = "windy_small"
[drones]
count = 24
[takeoff]
spacing_m = 5.0
[limits]
min_distance_m = 3.0
ceiling_m = 80.0
[sim]
land = false
[wind]
mean_mps = [8.0, 0.0, 0.0]
turbulence = "light"
[position_error]
kind = "rtk_float"
[[scene]]
name = "west"
formation = { kind = "grid", spacing_m = 4.0 }
center = [-30.0, 0.0, 20.0]
plane = "vertical"
hold_s = 2.0
[[scene]]
name = "east"
formation = { kind = "grid", spacing_m = 4.0 }
center = [30.0, 0.0, 20.0]
plane = "vertical"
hold_s = 2.0
"#;

/// On `backend`, two CPU threads, on the GPU every seed as one swarm.
fn on(backend: &str) -> verdict::FlyOn<'_> {
    verdict::FlyOn {
        threads: 2,
        backend,
        worlds: 0,
    }
}

/// Seeds per backend.
const SEEDS: usize = 20;

/// Smallest p-value that passes.
const ALPHA: f64 = 0.01;

/// Two-sample Kolmogorov–Smirnov statistic `D = max |F_a - F_b|` of samples of one size.
fn ks_statistic(a: &[f64], b: &[f64]) -> f64 {
    let ecdf = |s: &[f64], x: f64| s.iter().filter(|&&v| v <= x).count() as f64 / s.len() as f64;
    a.iter()
        .chain(b)
        .map(|&x| (ecdf(a, x) - ecdf(b, x)).abs())
        .fold(0.0, f64::max)
}

/// Exact `P(D >= d)` for two samples of `n` each from one continuous distribution: one minus
/// the share of the C(2n, n) lattice paths from (0, 0) to (n, n) that keep `|i - j| < k`,
/// `k = ceil(d n)` (the counting of Hodges 1957). Ties make it conservative.
fn ks_p_value(d: f64, n: usize) -> f64 {
    let k = (d * n as f64 - 1e-9).ceil() as i64;
    let mut paths = vec![vec![0.0f64; n + 1]; n + 1];
    for i in 0..=n {
        for j in 0..=n {
            if (i as i64 - j as i64).abs() >= k {
                continue;
            }
            paths[i][j] = if i == 0 && j == 0 {
                1.0
            } else {
                let up = if i > 0 { paths[i - 1][j] } else { 0.0 };
                let left = if j > 0 { paths[i][j - 1] } else { 0.0 };
                up + left
            };
        }
    }
    let all: f64 = (1..=n).map(|m| (n + m) as f64 / m as f64).product();
    // Path counts below 2^53 are exact, so the difference is too (up to n = 26).
    ((all.round() - paths[n][n]) / all).clamp(0.0, 1.0)
}

/// Two-sided p-value of the pooled two-proportion z-test of `x1` and `x2` successes in `n`
/// each (1 when both are 0 or both `n`: no spread to judge by).
fn proportion_p_value(x1: usize, x2: usize, n: usize) -> f64 {
    let (p1, p2) = (x1 as f64 / n as f64, x2 as f64 / n as f64);
    let p = (p1 + p2) / 2.0;
    let se = (p * (1.0 - p) * 2.0 / n as f64).sqrt();
    if se == 0.0 {
        return 1.0;
    }
    let z = (p1 - p2).abs() / se;
    // erfc by Abramowitz–Stegun 7.1.26 (error below 1.5e-7).
    let x = z / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    poly * (-x * x).exp()
}

/// What the comparison says; `Err` names the statistic that differs.
fn compare(cpu: &verdict::Verdict, gpu: &verdict::Verdict) -> Result<String, String> {
    let col = |v: &verdict::Verdict, f: fn(&verdict::SeedFlight) -> f64| -> Vec<f64> {
        v.flights.iter().map(f).collect()
    };
    let mut lines = Vec::new();
    let mut bad = Vec::new();
    for (name, f) in [
        (
            "closest approach (m)",
            (|s| s.closest_m) as fn(&verdict::SeedFlight) -> f64,
        ),
        ("worst tracking error (m)", |s| s.worst_error_m),
    ] {
        let (a, b) = (col(cpu, f), col(gpu, f));
        let med = |v: &[f64]| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            (s[s.len() / 2 - 1] + s[s.len() / 2]) / 2.0
        };
        let d = ks_statistic(&a, &b);
        let p = ks_p_value(d, SEEDS);
        let line = format!(
            "{name}: median cpu {:.3} gpu {:.3}, min cpu {:.3} gpu {:.3}, max cpu {:.3} gpu {:.3}; KS D = {d:.2}, p = {p:.3}",
            med(&a),
            med(&b),
            a.iter().copied().fold(f64::INFINITY, f64::min),
            b.iter().copied().fold(f64::INFINITY, f64::min),
            a.iter().copied().fold(0.0, f64::max),
            b.iter().copied().fold(0.0, f64::max),
        );
        if p < ALPHA {
            bad.push(line.clone());
        }
        lines.push(line);
    }
    let p = proportion_p_value(cpu.below_min, gpu.below_min, SEEDS);
    let (b1, b2) = (
        cpu.below_min as f64 / SEEDS as f64,
        gpu.below_min as f64 / SEEDS as f64,
    );
    let se = |b: f64| (b * (1.0 - b) / SEEDS as f64).sqrt();
    let line = format!(
        "P(closest < {} m): cpu {b1:.2} ± {:.2}, gpu {b2:.2} ± {:.2}; two-proportion p = {p:.3}",
        cpu.min_distance_m,
        se(b1),
        se(b2)
    );
    if p < ALPHA {
        bad.push(line.clone());
    }
    lines.push(line);
    let all = lines.join("\n");
    if bad.is_empty() {
        Ok(all)
    } else {
        Err(format!("{all}\ndiffers: {}", bad.join("; ")))
    }
}

#[test]
fn statistics_are_right() {
    // Identical samples: D = 0, p = 1; disjoint samples of 20: D = 1 and p = 2 / C(40, 20).
    let a: Vec<f64> = (0..20).map(f64::from).collect();
    assert_eq!(ks_statistic(&a, &a), 0.0);
    assert!((ks_p_value(0.0, 20) - 1.0).abs() < 1e-12);
    let b: Vec<f64> = a.iter().map(|x| x + 100.0).collect();
    assert_eq!(ks_statistic(&a, &b), 1.0);
    let c40_20 = 137_846_528_820.0;
    assert!((ks_p_value(1.0, 20) / (2.0 / c40_20) - 1.0).abs() < 1e-9);
    // Against 200,000 random draws of two samples of 20 (Python, seed 1): P(D >= 9/20) =
    // 0.0336 and P(D >= 11/20) = 0.0040, each within 3 standard errors.
    assert!(
        (ks_p_value(0.45, 20) - 0.0336).abs() < 0.0012,
        "{}",
        ks_p_value(0.45, 20)
    );
    assert!(
        (ks_p_value(0.55, 20) - 0.0040).abs() < 0.0005,
        "{}",
        ks_p_value(0.55, 20)
    );
    // 10 of 20 against 10 of 20: p = 1; 2 of 20 against 12 of 20: z = 3.27, p = 0.0011.
    assert!((proportion_p_value(10, 10, 20) - 1.0).abs() < 1e-6);
    assert!((proportion_p_value(2, 12, 20) - 0.0011).abs() < 2e-4);
}

#[test]
fn cpu_and_gpu_give_the_same_verdict_over_20_seeds() {
    if common::gpu("cpu_and_gpu_give_the_same_verdict_over_20_seeds").is_none() {
        return;
    }
    let sh = Show::from_toml(SHOW, Path::new("windy_small.toml")).unwrap();
    let p = plan::plan(&sh).unwrap();
    let fly = |backend: &str| {
        let t0 = std::time::Instant::now();
        let v = verdict::fly_seeds(&sh, &p, 1, SEEDS, on(backend), &|_| {}).unwrap();
        eprintln!(
            "{SEEDS} seeds on {backend} ({}): {:.1} s",
            v.backend,
            t0.elapsed().as_secs_f64()
        );
        v
    };
    let (cpu, gpu) = (fly("cpu"), fly("gpu"));
    assert_eq!(cpu.backend, "cpu-serial");
    assert_eq!(gpu.backend, "gpu");
    // The flights do part: were every seed the same on both, this would test nothing.
    let parted = cpu
        .flights
        .iter()
        .zip(&gpu.flights)
        .filter(|(a, b)| (a.worst_error_m - b.worst_error_m).abs() > 1e-3)
        .count();
    eprintln!("{parted} of {SEEDS} seeds' worst errors differ by more than 1 mm");
    // The filter acts on every flight, and the limit is breached on some seeds, not all.
    assert!(cpu.flights.iter().all(|f| f.filtered > 0));
    assert!(
        cpu.below_min > 0 && cpu.below_min < SEEDS,
        "{}",
        cpu.below_min
    );
    match compare(&cpu, &gpu) {
        Ok(s) => eprintln!("{s}"),
        Err(s) => panic!("the backends' verdicts differ:\n{s}"),
    }
}
