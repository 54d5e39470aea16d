//! The turbulence field against the Dryden figures: standard deviations and correlation
//! lengths of the sampled field within 10 % of the model at the altitude; the gusts a drone
//! meets over a show's length do not repeat, and their autocorrelation is Dryden's.

use glam::DVec3;
use swarmlight::rng::SplitMix64;
use swarmlight::world::wind::{Intensity, Turbulence};

/// Sample standard deviations (u, v, w) and correlation lengths (horizontal from u and v
/// along x and y, vertical from w along z) over `seeds` realisations at `altitude`.
fn measure(intensity: Intensity, altitude: f64, seeds: u64) -> ([f64; 3], [f64; 2], Turbulence) {
    let mut var = [0.0; 3];
    let mut count = 0.0;
    // lags k L / 4, k = 1..4: covariance sums for (u along x, v along y) and (w along z)
    let mut cov = [[0.0; 4]; 2];
    let mut last = None;
    for seed in 1..=seeds {
        let t = Turbulence::new(intensity, altitude, DVec3::new(5.0, 0.0, 0.0), seed);
        let d = t.dryden;
        let sh = t.shift(0.0);
        let mut rng = SplitMix64::new(seed * 77);
        // Points over a box of 8 L_u (as the periodic grid before the modes had).
        let boxes = [8.0 * d.l_u];
        for _ in 0..20_000 {
            let p = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * boxes[0];
            let a = t.at(p, sh);
            var[0] += a.x * a.x;
            var[1] += a.y * a.y;
            var[2] += a.z * a.z;
            count += 1.0;
            let [ch, cv] = &mut cov;
            for (k, (h, v)) in ch.iter_mut().zip(cv.iter_mut()).enumerate() {
                let r_u = d.l_u * (k + 1) as f64 / 4.0;
                let r_w = d.l_w * (k + 1) as f64 / 4.0;
                let bx = t.at(p + DVec3::X * r_u, sh);
                let by = t.at(p + DVec3::Y * r_u, sh);
                let bz = t.at(p + DVec3::Z * r_w, sh);
                *h += 0.5 * (a.x * bx.x + a.y * by.y);
                *v += a.z * bz.z;
            }
        }
        last = Some(t);
    }
    let t = last.unwrap();
    let sd = var.map(|v| (v / count).sqrt());
    let var_h = 0.5 * (var[0] + var[1]) / count;
    let var_w = var[2] / count;
    // ln rho(r) = a - r / L by least squares over the four lags (in units of L): the
    // e-folding length of the correlation.
    let fit = |c: &[f64; 4], v: f64| {
        let pts: Vec<(f64, f64)> = c
            .iter()
            .enumerate()
            .map(|(k, ck)| ((k + 1) as f64 / 4.0, (ck / count / v).ln()))
            .collect();
        let m = pts.len() as f64;
        let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (mx, my) = (sx / m, sy / m);
        let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + (p.0 - mx) * (p.1 - my), a.1 + (p.0 - mx).powi(2))
        });
        -sxx / sxy
    };
    let lengths = [
        fit(&cov[0], var_h) * t.dryden.l_u,
        fit(&cov[1], var_w) * t.dryden.l_w,
    ];
    (sd, lengths, t)
}

#[test]
fn turbulence_matches_dryden_at_the_altitude() {
    for (intensity, altitude) in [(Intensity::Light, 100.0), (Intensity::Moderate, 40.0)] {
        let (sd, l, t) = measure(intensity, altitude, 12);
        let d = t.dryden;
        println!(
            "{} at {altitude} m: sigma u {:.3} v {:.3} w {:.3} (Dryden {:.3} / {:.3}); L_u {:.1} (Dryden {:.1}), L_w {:.1} (Dryden {:.1})",
            intensity.name(), sd[0], sd[1], sd[2], d.sigma_u, d.sigma_w, l[0], d.l_u, l[1], d.l_w
        );
        for (got, want, what) in [
            (sd[0], d.sigma_u, "sigma_u"),
            (sd[1], d.sigma_u, "sigma_v"),
            (sd[2], d.sigma_w, "sigma_w"),
            (l[0], d.l_u, "L_u"),
            (l[1], d.l_w, "L_w"),
        ] {
            assert!(
                (got / want - 1.0).abs() < 0.10,
                "{what} = {got:.3}, Dryden {want:.3} ({} at {altitude} m)",
                intensity.name()
            );
        }
    }
}

#[test]
fn neighbours_three_metres_apart_feel_nearly_the_same_wind() {
    let t = Turbulence::new(Intensity::Moderate, 60.0, DVec3::new(6.0, 0.0, 0.0), 3);
    let sh = t.shift(12.5);
    let mut rng = SplitMix64::new(5);
    let (mut diff, mut total) = (0.0, 0.0);
    for _ in 0..5000 {
        let p = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 500.0;
        let a = t.at(p, sh);
        let b = t.at(p + DVec3::new(3.0, 0.0, 0.0), sh);
        diff += (a - b).length_squared();
        total += a.length_squared();
    }
    // Independent noise per drone would give a ratio near 2; the field gives a few percent.
    let ratio = diff / total;
    assert!(ratio < 0.1, "relative turbulence of neighbours: {ratio}");
}

/// Samples per second of the held drones' series (the field is smooth between: the
/// correlation times are 6 s and more).
const HZ: f64 = 2.0;
/// Show length, s.
const T_SHOW: f64 = 900.0;

/// The biased sample autocorrelation (divided by the record's length, as the standard
/// estimator does: its variance at long lags stays small) of `x` at lags 0..`lags`, the
/// record's mean removed.
fn autocorrelation(x: &[f64], lags: usize) -> Vec<f64> {
    let n = x.len();
    let m = x.iter().sum::<f64>() / n as f64;
    let y: Vec<f64> = x.iter().map(|v| v - m).collect();
    let c0 = y.iter().map(|v| v * v).sum::<f64>();
    (0..=lags)
        .map(|k| {
            y[..n - k]
                .iter()
                .zip(&y[k..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / c0
        })
        .collect()
}

/// What [`autocorrelation`] gives on average for a record of `n` samples of a process whose
/// correlation at lag k is `rho(k)`: the estimator's own bias (the record's mean removed,
/// the sum divided by n), as the ratio of the expected sums. At 8 m/s a 900 s record is 27
/// L_u long, and the estimator alone takes exp(-1) = 0.37 at L/V down to about 0.29.
fn expected_autocorrelation(rho: impl Fn(usize) -> f64, n: usize, lags: usize) -> Vec<f64> {
    let g: Vec<f64> = (0..n).map(&rho).collect();
    // c[t] = cov(x_t, mean), their mean the variance of the mean.
    let c: Vec<f64> = (0..n)
        .map(|t| (0..n).map(|s| g[t.abs_diff(s)]).sum::<f64>() / n as f64)
        .collect();
    let var_mean = c.iter().sum::<f64>() / n as f64;
    let mut prefix = vec![0.0; n + 1];
    for t in 0..n {
        prefix[t + 1] = prefix[t] + c[t];
    }
    let sum =
        |k: usize| (n - k) as f64 * (g[k] + var_mean) - prefix[n - k] - (prefix[n] - prefix[k]);
    let s0 = sum(0);
    (0..=lags).map(|k| sum(k) / s0).collect()
}

/// What 36 drones held 3 m apart at 100 m meet over 900 s in `wind` m/s of light
/// turbulence: per component, the autocorrelation averaged over drones and `seeds`, and the
/// standard deviation over all of them.
fn held(wind: f64, seeds: u64) -> ([Vec<f64>; 3], [f64; 3], Turbulence) {
    let samples = (T_SHOW * HZ) as usize;
    let lags = samples - 1;
    let mut acf = [
        vec![0.0; lags + 1],
        vec![0.0; lags + 1],
        vec![0.0; lags + 1],
    ];
    let mut var = [0.0; 3];
    let mut last = None;
    let mut count = 0.0;
    for seed in 1..=seeds {
        let t = Turbulence::new(Intensity::Light, 100.0, DVec3::new(wind, 0.0, 0.0), seed);
        for d in 0..36 {
            let p = DVec3::new((d % 6) as f64 * 3.0, (d / 6) as f64 * 3.0, 0.0);
            let series: Vec<DVec3> = (0..samples)
                .map(|k| t.at(p, t.shift(k as f64 / HZ)))
                .collect();
            for c in 0..3 {
                let x: Vec<f64> = series.iter().map(|v| v[c]).collect();
                var[c] += x.iter().map(|v| v * v).sum::<f64>() / samples as f64;
                for (a, r) in acf[c].iter_mut().zip(autocorrelation(&x, lags)) {
                    *a += r;
                }
            }
            count += 1.0;
        }
        last = Some(t);
    }
    for a in acf.iter_mut() {
        a.iter_mut().for_each(|r| *r /= count);
    }
    (acf, var.map(|v| (v / count).sqrt()), last.unwrap())
}

#[test]
fn the_gusts_a_drone_meets_do_not_repeat_within_a_show_and_decay_as_dryden_s() {
    for wind in [8.0, 16.0] {
        let (acf, sd, t) = held(wind, 8);
        let d = t.dryden;
        let names = ["u", "v", "w"];
        for c in 0..3 {
            let (l, sigma) = if c < 2 {
                (d.l_u, d.sigma_u)
            } else {
                (d.l_w, d.sigma_w)
            };
            let tl = l / wind;
            let n = acf[c].len();
            let want = expected_autocorrelation(|k| (-(k as f64) / HZ / tl).exp(), n, n - 1);
            // Beyond two correlation times Dryden's exp(-V tau / L) is under 0.14: no lag
            // there may correlate above 0.5 (the periodic grid gave 0.71 through this
            // estimator at 263 s at 8 m/s: a whole repeat).
            let from = (2.0 * tl * HZ) as usize;
            let (worst_lag, worst) =
                acf[c][from..]
                    .iter()
                    .enumerate()
                    .fold((0, f64::NEG_INFINITY), |a, (k, &r)| {
                        if r > a.1 {
                            (k + from, r)
                        } else {
                            a
                        }
                    });
            // The integral time scale: the autocorrelation summed to its first zero, against
            // the same of the estimator's expectation.
            let integral = |a: &[f64]| {
                let z = a.iter().position(|&r| r <= 0.0).unwrap_or(a.len());
                a[..z].iter().sum::<f64>() / HZ / tl
            };
            let (got_i, want_i) = (integral(&acf[c]), integral(&want));
            let at = |a: &[f64], tau: f64| a[(tau * HZ).round() as usize];
            println!(
                "{wind} m/s, {}: sigma {:.3} (Dryden {sigma:.3}); acf at L/V {:.3} (expected {:.3}), at 2 L/V {:.3} ({:.3}); worst beyond 2 L/V {worst:.3} at {:.1} s; integral time {got_i:.2} L/V (expected {want_i:.2})",
                names[c], sd[c], at(&acf[c], tl), at(&want, tl), at(&acf[c], 2.0 * tl), at(&want, 2.0 * tl), worst_lag as f64 / HZ
            );
            assert!(
                worst < 0.5,
                "{wind} m/s {}: {worst:.3} at lag {} s",
                names[c],
                worst_lag as f64 / HZ
            );
            assert!(
                (sd[c] / sigma - 1.0).abs() < 0.15,
                "{wind} m/s {}: sigma {:.3} vs {sigma:.3}",
                names[c],
                sd[c]
            );
            for tau in [0.5 * tl, tl, 2.0 * tl] {
                let (g, w) = (at(&acf[c], tau), at(&want, tau));
                assert!(
                    (g - w).abs() < 0.15,
                    "{wind} m/s {}: acf {g:.3} at {tau:.1} s, expected {w:.3}",
                    names[c]
                );
            }
            assert!(
                (got_i / want_i - 1.0).abs() < 0.25,
                "{wind} m/s {}: integral time {got_i:.2} L/V, expected {want_i:.2}",
                names[c]
            );
        }
    }
}
