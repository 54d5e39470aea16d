//! The turbulence field against the Dryden figures: standard deviations and correlation
//! lengths of the sampled field within 10 % of the model at the altitude.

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
        let sh = t.shifts(0.0);
        let mut rng = SplitMix64::new(seed * 77);
        let boxes = [t.dx[0] * 64.0, t.dx[1] * 64.0];
        for _ in 0..20_000 {
            let p = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * boxes[0];
            let a = t.at(p, &sh);
            var[0] += a.x * a.x;
            var[1] += a.y * a.y;
            var[2] += a.z * a.z;
            count += 1.0;
            let [ch, cv] = &mut cov;
            for (k, (h, v)) in ch.iter_mut().zip(cv.iter_mut()).enumerate() {
                let r_u = d.l_u * (k + 1) as f64 / 4.0;
                let r_w = d.l_w * (k + 1) as f64 / 4.0;
                let bx = t.at(p + DVec3::X * r_u, &sh);
                let by = t.at(p + DVec3::Y * r_u, &sh);
                let bz = t.at(p + DVec3::Z * r_w, &sh);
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
    // e-folding length of the correlation beyond a grid cell (the intercept a takes the
    // sub-cell variance that trilinear interpolation removes, see `wind.rs`).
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
    let sh = t.shifts(12.5);
    let mut rng = SplitMix64::new(5);
    let (mut diff, mut total) = (0.0, 0.0);
    for _ in 0..5000 {
        let p = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 500.0;
        let a = t.at(p, &sh);
        let b = t.at(p + DVec3::new(3.0, 0.0, 0.0), &sh);
        diff += (a - b).length_squared();
        total += a.length_squared();
    }
    // Independent noise per drone would give a ratio near 2; the field gives a few percent.
    let ratio = diff / total;
    assert!(ratio < 0.1, "relative turbulence of neighbours: {ratio}");
}
