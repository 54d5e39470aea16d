//! Formation sources of a show scene: generators (grid, disc, ring, sphere, helix, hexagonal
//! lattice, text), images (the lit pixels, with their colours) and point files (CSV, OBJ,
//! ASCII PLY). Every formation comes out with exactly N points, evenly spread.

use super::font;
pub use super::points::{read_points, PointCloud};
use crate::reference::shapes::{self, Plane};
use glam::DVec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Where a scene's picture stands: its centre and its plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Centre of the formation, m (default `[0, 0, 60]`).
    pub center: DVec3,
    /// `Vertical`: the x-z plane, facing an audience on the -y side (default);
    /// `Horizontal`: the x-y plane, seen from below.
    pub plane: Plane,
}

/// What a scene's formation is made from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A square-ish grid, `spacing` m.
    Grid { spacing: f64 },
    /// A filled disc of `radius` m (sunflower spiral).
    Disc { radius: f64 },
    /// A ring of `radius` m.
    Ring { radius: f64 },
    /// A sphere surface of `radius` m (Fibonacci spiral).
    Sphere { radius: f64 },
    /// A helix of `radius` m, `height` m and `turns` turns about the vertical.
    Helix {
        radius: f64,
        height: f64,
        turns: f64,
    },
    /// A hexagonal lattice, `spacing` m between neighbours.
    HexLattice { spacing: f64 },
    /// `text` in the built-in 5×7 font, `height` m tall.
    Text { text: String, height: f64 },
    /// The lit pixels of an image (luminance ≥ `threshold`, alpha ≥ 0.5), `width` m wide.
    Image {
        path: PathBuf,
        width: f64,
        threshold: f64,
    },
    /// Points of a CSV (`x,y,z[,r,g,b]`), OBJ (`v x y z [r g b]`) or ASCII PLY file, in m,
    /// times `scale`, centred on the placement.
    Points { path: PathBuf, scale: f64 },
}

impl Source {
    /// Short name for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Source::Grid { .. } => "grid",
            Source::Disc { .. } => "disc",
            Source::Ring { .. } => "ring",
            Source::Sphere { .. } => "sphere",
            Source::Helix { .. } => "helix",
            Source::HexLattice { .. } => "hex_lattice",
            Source::Text { .. } => "text",
            Source::Image { .. } => "image",
            Source::Points { .. } => "points",
        }
    }
}

/// A formation: exactly N points and, for images and coloured point files, their colours.
#[derive(Clone, Debug, Default)]
pub struct Formation {
    /// Positions, m.
    pub points: Vec<DVec3>,
    /// Linear RGB colours in [0, 1] from the source, when it has them.
    pub colors: Option<Vec<[f32; 3]>>,
}

fn place(p: &Placement, x: f64, y: f64) -> DVec3 {
    match p.plane {
        Plane::Horizontal => p.center + DVec3::new(x, y, 0.0),
        Plane::Vertical => p.center + DVec3::new(x, 0.0, y),
    }
}

/// Builds `src` with exactly `n` points at `pl`. Errors say what is wrong with the source.
pub fn build(src: &Source, n: usize, pl: &Placement) -> Result<Formation, String> {
    let planar = |pts: Vec<DVec3>| Formation {
        points: pts.iter().map(|q| place(pl, q.x, q.y)).collect(),
        colors: None,
    };
    Ok(match src {
        Source::Grid { spacing } => planar(shapes::grid(n, *spacing, Plane::Horizontal)),
        Source::Disc { radius } => planar(shapes::disc(n, *radius, Plane::Horizontal)),
        Source::Ring { radius } => planar(shapes::ring(n, *radius, Plane::Horizontal)),
        Source::HexLattice { spacing } => {
            planar(shapes::hex_lattice(n, *spacing, Plane::Horizontal))
        }
        Source::Sphere { radius } => Formation {
            points: shapes::sphere(n, *radius)
                .into_iter()
                .map(|q| pl.center + q)
                .collect(),
            colors: None,
        },
        Source::Helix {
            radius,
            height,
            turns,
        } => Formation {
            points: (0..n)
                .map(|k| {
                    let f = (k as f64 + 0.5) / n as f64;
                    let a = std::f64::consts::TAU * turns * f;
                    pl.center + DVec3::new(radius * a.cos(), radius * a.sin(), height * (f - 0.5))
                })
                .collect(),
            colors: None,
        },
        Source::Text { text, height } => text_formation(text, *height, n, pl)?,
        Source::Image {
            path,
            width,
            threshold,
        } => image_formation(path, *width, *threshold, n, pl)?,
        Source::Points { path, scale } => points_formation(path, *scale, n, pl)?,
    })
}

fn text_formation(text: &str, height: f64, n: usize, pl: &Placement) -> Result<Formation, String> {
    let rows = font::render(text).map_err(|c| {
        format!(
            "the built-in font has no {c:?}; it draws: {}",
            font::charset().trim()
        )
    })?;
    let lit: usize = rows.iter().flatten().filter(|b| **b).count();
    if lit == 0 {
        return Err("the text has no visible character".into());
    }
    // Each font pixel becomes q × q samples, enough to pick n evenly spread ones.
    let q = ((4.0 * n as f64 / lit as f64).sqrt().ceil() as usize).max(1);
    let px = height / font::H as f64;
    let (w, h) = (rows[0].len() as f64 * px, height);
    let mut pts = Vec::with_capacity(lit * q * q);
    for (r, row) in rows.iter().enumerate() {
        for (c, on) in row.iter().enumerate() {
            if !on {
                continue;
            }
            for a in 0..q {
                for b in 0..q {
                    let x = (c as f64 + (a as f64 + 0.5) / q as f64) * px - w / 2.0;
                    let y = h / 2.0 - (r as f64 + (b as f64 + 0.5) / q as f64) * px;
                    pts.push(DVec3::new(x, y, 0.0));
                }
            }
        }
    }
    let keep = even_subset(&pts, n)
        .map_err(|m| format!("the text gives {m} sample points, fewer than the {n} drones"))?;
    Ok(Formation {
        points: keep
            .iter()
            .map(|&k| place(pl, pts[k].x, pts[k].y))
            .collect(),
        colors: None,
    })
}

/// An 8-bit sRGB level (0..255, fractional where interpolated) as linear light in 0..1.
pub(crate) fn srgb_to_linear(c: f32) -> f32 {
    let x = c / 255.0;
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

fn image_formation(
    path: &Path,
    width: f64,
    threshold: f64,
    n: usize,
    pl: &Placement,
) -> Result<Formation, String> {
    let img = image::open(path)
        .map_err(|e| format!("{}: cannot read the image: {e}", path.display()))?
        .to_rgba8();
    let (w, h) = img.dimensions();
    let px = width / w as f64;
    let mut pts = Vec::new();
    let mut cols = Vec::new();
    for (x, y, p) in img.enumerate_pixels() {
        let [r, g, b, a] = p.0;
        let lum = (0.2126 * r as f64 + 0.7152 * g as f64 + 0.0722 * b as f64) / 255.0;
        if a >= 128 && lum >= threshold {
            pts.push(DVec3::new(
                (x as f64 + 0.5) * px - width / 2.0,
                (h as f64 / 2.0 - (y as f64 + 0.5)) * px,
                0.0,
            ));
            cols.push([r, g, b].map(|c| srgb_to_linear(c as f32)));
        }
    }
    let keep = even_subset(&pts, n).map_err(|m| {
        format!(
            "{}: {m} lit pixels (luminance >= {threshold}), fewer than the {n} drones: use a larger image, a lower threshold or fewer drones",
            path.display()
        )
    })?;
    Ok(Formation {
        points: keep
            .iter()
            .map(|&k| place(pl, pts[k].x, pts[k].y))
            .collect(),
        colors: Some(keep.iter().map(|&k| cols[k]).collect()),
    })
}

fn points_formation(
    path: &Path,
    scale: f64,
    n: usize,
    pl: &Placement,
) -> Result<Formation, String> {
    let (pts, cols) = read_points(path)?;
    let keep = even_subset(&pts, n)
        .map_err(|m| format!("{}: {m} points, fewer than the {n} drones", path.display()))?;
    let centroid = keep.iter().map(|&k| pts[k]).sum::<DVec3>() / keep.len().max(1) as f64;
    Ok(Formation {
        points: keep
            .iter()
            .map(|&k| pl.center + (pts[k] - centroid) * scale)
            .collect(),
        colors: cols.map(|c| keep.iter().map(|&k| c[k]).collect()),
    })
}

/// A multiply-rotate hasher for integer cell keys (the default SipHash, built against
/// collision attacks, was most of the Poisson-disk selection's time; cell keys come from
/// our own coordinates).
#[derive(Clone, Copy, Default)]
struct CellHash;

/// The hasher state of [`CellHash`].
#[derive(Default)]
struct CellHasher(u64);

impl std::hash::BuildHasher for CellHash {
    type Hasher = CellHasher;
    fn build_hasher(&self) -> CellHasher {
        CellHasher(0)
    }
}

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_i64(&mut self, x: i64) {
        self.write_u64(x as u64);
    }
}

/// The spacing of `n` points spread evenly over a box of extent `e` (m), counting only the
/// dimensions it spans (a plane's thickness, under 1e-6 of the largest extent, is none).
fn spacing_per_drone(e: DVec3, n: usize) -> f64 {
    let big = e.max_element();
    let dims: Vec<f64> = [e.x, e.y, e.z]
        .into_iter()
        .filter(|&x| x > 1e-6 * big)
        .collect();
    let room: f64 = dims.iter().product::<f64>() / n.max(1) as f64;
    room.powf(1.0 / dims.len().max(1) as f64)
}

/// Indices of `n` evenly spread points of `pts`: a Poisson-disk selection (points taken in a
/// fixed pseudo-random order, each kept when no kept point is within `r`) with the largest
/// `r` that still keeps `n` (bisection), thinned evenly to exactly `n` — so the kept points
/// are at least `r` apart. `Err(len)` when there are fewer than `n` points.
pub fn even_subset(pts: &[DVec3], n: usize) -> Result<Vec<usize>, usize> {
    if pts.len() < n {
        return Err(pts.len());
    }
    if pts.len() == n || n == 0 {
        return Ok((0..n).collect());
    }
    let mut order: Vec<usize> = (0..pts.len()).collect();
    let mut rng = crate::rng::SplitMix64::new(pts.len() as u64);
    for k in (1..order.len()).rev() {
        let j = ((rng.uniform() * (k + 1) as f64) as usize).min(k);
        order.swap(k, j);
    }
    let (lo, hi) = crate::spatial::bounds(pts);
    let select = |r: f64| -> Vec<usize> {
        let mut cells: HashMap<(i64, i64, i64), Vec<usize>, CellHash> = HashMap::default();
        let key = |p: DVec3| {
            let c = ((p - lo) / r).floor();
            (c.x as i64, c.y as i64, c.z as i64)
        };
        let mut kept = Vec::new();
        for &k in &order {
            let p = pts[k];
            let c = key(p);
            let mut free = true;
            'near: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(v) = cells.get(&(c.0 + dx, c.1 + dy, c.2 + dz)) {
                            if v.iter().any(|&j| pts[j].distance_squared(p) < r * r) {
                                free = false;
                                break 'near;
                            }
                        }
                    }
                }
            }
            if free {
                cells.entry(c).or_default().push(k);
                kept.push(k);
            }
        }
        kept
    };
    // Bracketed from the room per drone: the points' extent over n, in as many dimensions
    // as the points span (a Poisson-disk set at least r apart holds at most ~1.15 A / r² in
    // an area A, so twice that spacing keeps fewer than n); then widened until it holds.
    let diag = (hi - lo).length().max(1e-9);
    let mut b = 2.0 * spacing_per_drone(hi - lo, n).clamp(1e-9, diag);
    let (mut a, mut best) = (0.0, Vec::new());
    while b < diag {
        let kept = select(b);
        if kept.len() < n {
            break;
        }
        (a, best) = (b, kept);
        b *= 2.0;
    }
    b = b.min(diag);
    if best.is_empty() {
        // Halved until it holds; r = 0 keeps every point.
        a = 0.5 * b;
        loop {
            let kept = select(a);
            if kept.len() >= n {
                best = kept;
                break;
            }
            if a < 1e-12 * diag {
                (a, best) = (0.0, (0..pts.len()).collect());
                break;
            }
            b = a;
            a *= 0.5;
        }
    }
    // Bisection to 1e-4 of the spacing (0.5 mm at 5 m; about 13 steps from the bracket,
    // where the search from [0, diagonal] took 40).
    while b - a > 1e-4 * b {
        let mid = 0.5 * (a + b);
        let kept = select(mid);
        if kept.len() >= n {
            a = mid;
            best = kept;
        } else {
            b = mid;
        }
    }
    best.sort_unstable();
    let m = best.len();
    Ok(best
        .iter()
        .enumerate()
        .filter(|(k, _)| (k + 1) * n / m > k * n / m)
        .map(|(_, &c)| c)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::closest_pair;

    #[test]
    fn every_generator_gives_exactly_n() {
        let pl = Placement {
            center: DVec3::new(0.0, 0.0, 60.0),
            plane: Plane::Vertical,
        };
        let sources = [
            Source::Grid { spacing: 4.0 },
            Source::Disc { radius: 50.0 },
            Source::Ring { radius: 50.0 },
            Source::Sphere { radius: 50.0 },
            Source::Helix {
                radius: 20.0,
                height: 40.0,
                turns: 3.0,
            },
            Source::HexLattice { spacing: 4.0 },
            Source::Text {
                text: "Hi 10".into(),
                height: 30.0,
            },
        ];
        for s in &sources {
            for n in [1usize, 7, 100, 1000] {
                let f = build(s, n, &pl).unwrap();
                assert_eq!(f.points.len(), n, "{} n = {n}", s.kind());
            }
        }
    }

    /// The selection is exact in count and evenly spread: on 40,000 random points of a unit
    /// square, 500 kept points are at least 0.6 / sqrt(500) apart (a random choice of 500
    /// has pairs ~100× closer).
    #[test]
    fn even_subset_is_exact_and_spread() {
        let mut rng = crate::rng::SplitMix64::new(8);
        let pts: Vec<DVec3> = (0..40_000)
            .map(|_| DVec3::new(rng.uniform(), rng.uniform(), 0.0))
            .collect();
        let keep = even_subset(&pts, 500).unwrap();
        assert_eq!(keep.len(), 500);
        let sel: Vec<DVec3> = keep.iter().map(|&k| pts[k]).collect();
        let d = closest_pair(&sel, None).unwrap().0;
        assert!(d >= 0.6 / 500f64.sqrt(), "min spacing {d}");
        assert_eq!(even_subset(&pts[..10], 11), Err(10));
    }

    /// The search bracketed from the box's room per drone still finds a wide spacing where
    /// the shape fills a sliver of its box (a thin ring, as text fills its box), in 3-D, on
    /// a line, and for two drones (which go to opposite sides of the ring).
    #[test]
    fn the_bracketed_search_spreads_every_shape() {
        let mut rng = crate::rng::SplitMix64::new(9);
        let mut ring = |k: usize| -> Vec<DVec3> {
            (0..k)
                .map(|_| {
                    let (a, r) = (
                        std::f64::consts::TAU * rng.uniform(),
                        0.45 + 0.05 * rng.uniform(),
                    );
                    DVec3::new(r * a.cos(), r * a.sin(), 0.0)
                })
                .collect()
        };
        let ring_pts = ring(40_000);
        let ring_area = std::f64::consts::PI * (0.25 - 0.2025);
        let mut cube = crate::rng::SplitMix64::new(10);
        let cube_pts: Vec<DVec3> = (0..30_000)
            .map(|_| DVec3::new(cube.uniform(), cube.uniform(), cube.uniform()))
            .collect();
        let line_pts: Vec<DVec3> = (0..10_000)
            .map(|i| DVec3::new(i as f64 * 1e-4, 0.0, 5.0))
            .collect();
        for (name, pts, n, least) in [
            ("ring", &ring_pts, 300, 0.6 * (ring_area / 300.0f64).sqrt()),
            ("cube", &cube_pts, 400, 0.6 * (1.0 / 400.0f64).cbrt()),
            ("line", &line_pts, 100, 0.6 / 100.0),
            ("two on the ring", &ring_pts, 2, 0.9),
        ] {
            let keep = even_subset(pts, n).unwrap();
            assert_eq!(keep.len(), n, "{name}");
            let sel: Vec<DVec3> = keep.iter().map(|&k| pts[k]).collect();
            let d = closest_pair(&sel, None).unwrap().0;
            assert!(d >= least, "{name}: min spacing {d} < {least}");
        }
    }
}
