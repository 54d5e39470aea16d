//! Formation shapes generated at any N: the seed's hexagon, grid, ring, disc, sphere and
//! hexagonal lattice. Planar shapes lie in the leader frame's horizontal (x-y) plane or in
//! its vertical (x-z... here y-z, facing forward) plane.

use glam::DVec3;

/// Plane of a planar shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plane {
    /// The horizontal x-y plane (seen from above).
    Horizontal,
    /// The vertical y-z plane: a screen across the direction of flight, as audiences see shows.
    Vertical,
}

fn place(plane: Plane, a: f64, b: f64) -> DVec3 {
    match plane {
        Plane::Horizontal => DVec3::new(a, b, 0.0),
        Plane::Vertical => DVec3::new(0.0, a, b),
    }
}

/// The seed's formation: one drone at the centre and the rest evenly on a circle of
/// `radius` (m); with 7 drones, a hexagon.
pub fn hexagon(count: usize, radius: f64, plane: Plane) -> Vec<DVec3> {
    let mut v = vec![DVec3::ZERO];
    let m = count.saturating_sub(1);
    for k in 0..m {
        let a = std::f64::consts::TAU * k as f64 / m as f64;
        v.push(place(plane, radius * a.cos(), radius * a.sin()));
    }
    v.truncate(count);
    v
}

/// `count` drones evenly on a circle of `radius` (m).
pub fn ring(count: usize, radius: f64, plane: Plane) -> Vec<DVec3> {
    (0..count)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / count as f64;
            place(plane, radius * a.cos(), radius * a.sin())
        })
        .collect()
}

/// A square-ish grid with `spacing` (m), centred, row by row.
pub fn grid(count: usize, spacing: f64, plane: Plane) -> Vec<DVec3> {
    let cols = (count as f64).sqrt().ceil().max(1.0) as usize;
    let rows = count.div_ceil(cols);
    (0..count)
        .map(|k| {
            let (r, c) = (k / cols, k % cols);
            place(
                plane,
                (c as f64 - (cols - 1) as f64 / 2.0) * spacing,
                (r as f64 - (rows - 1) as f64 / 2.0) * spacing,
            )
        })
        .collect()
}

/// A hexagonal (triangular) lattice with nearest-neighbour `spacing` (m), centred.
pub fn hex_lattice(count: usize, spacing: f64, plane: Plane) -> Vec<DVec3> {
    let row_h = spacing * 3f64.sqrt() / 2.0;
    let cols = ((count as f64) * row_h / spacing).sqrt().ceil().max(1.0) as usize;
    let rows = count.div_ceil(cols);
    (0..count)
        .map(|k| {
            let (r, c) = (k / cols, k % cols);
            let shift = if r % 2 == 1 { 0.5 } else { 0.0 };
            place(
                plane,
                (c as f64 + shift - (cols - 1) as f64 / 2.0) * spacing,
                (r as f64 - (rows - 1) as f64 / 2.0) * row_h,
            )
        })
        .collect()
}

/// A filled disc of `radius` (m): the sunflower (Vogel) spiral, evenly spread.
pub fn disc(count: usize, radius: f64, plane: Plane) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|k| {
            let r = radius * ((k as f64 + 0.5) / count as f64).sqrt();
            let a = golden * k as f64;
            place(plane, r * a.cos(), r * a.sin())
        })
        .collect()
}

/// A sphere surface of `radius` (m): the Fibonacci spiral, evenly spread.
pub fn sphere(count: usize, radius: f64) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / count as f64;
            let rho = (1.0 - z * z).max(0.0).sqrt();
            let a = golden * k as f64;
            DVec3::new(radius * rho * a.cos(), radius * rho * a.sin(), radius * z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::closest_pair;

    #[test]
    fn shapes_have_the_count_and_spacing() {
        for n in [1usize, 7, 100, 1001] {
            for s in [
                grid(n, 3.0, Plane::Vertical),
                hex_lattice(n, 3.0, Plane::Horizontal),
                ring(n, 50.0, Plane::Horizontal),
                disc(n, 50.0, Plane::Vertical),
                sphere(n, 50.0),
                hexagon(n, 40.0, Plane::Horizontal),
            ] {
                assert_eq!(s.len(), n);
            }
        }
        let d = closest_pair(&hex_lattice(1000, 3.0, Plane::Horizontal), None)
            .unwrap()
            .0;
        assert!((d - 3.0).abs() < 1e-9);
        let h = hexagon(7, 40.0, Plane::Horizontal);
        assert!(
            (h[1].distance(h[2]) - 40.0).abs() < 1e-9,
            "regular hexagon side = radius"
        );
    }
}
