//! Plane geometry of a site's polygons (x north, y west, m): validity (no zero area, no
//! crossing edges), inside tests and exact distances from points and straight segments.

use glam::DVec2;

/// A simple polygon: its vertices in order (either sense), closed implicitly.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    /// The vertices, m.
    pub vertices: Vec<DVec2>,
}

/// Why a vertex list is not a simple polygon.
#[derive(Clone, Debug, PartialEq)]
pub enum Invalid {
    /// Fewer than 3 vertices.
    TooFew(usize),
    /// A vertex that is not a finite [x, y].
    NotFinite(usize),
    /// Area below [`MIN_AREA_M2`].
    ZeroArea(f64),
    /// Edges `a` and `b` (edge k runs from vertex k to vertex k + 1) cross or touch.
    Crossing(usize, usize),
}

/// The least area a polygon may have, m²: a site's fence or audience area is metres across.
pub const MIN_AREA_M2: f64 = 1e-3;

/// The most vertices a polygon may have (its crossing test is quadratic).
pub const MAX_VERTICES: usize = 4096;

impl Invalid {
    /// What is wrong and what is allowed.
    pub fn message(&self) -> String {
        match self {
            Invalid::TooFew(n) => format!("has {n} vertices: a polygon needs 3 or more [x, y]"),
            Invalid::NotFinite(k) => format!("vertex {k} is not a finite [x, y] in metres"),
            Invalid::ZeroArea(a) => format!(
                "has area {a:.2e} m²: its vertices lie on a line or repeat (at least {MIN_AREA_M2} m²)"
            ),
            Invalid::Crossing(a, b) => format!(
                "crosses itself: edge {a} (vertex {a} to the next) meets edge {b}; list the vertices in order around the area"
            ),
        }
    }
}

/// Cross product z of `a` and `b`.
fn cross(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Whether segments `p1 p2` and `q1 q2` share a point.
fn segments_meet(p1: DVec2, p2: DVec2, q1: DVec2, q2: DVec2) -> bool {
    let d1 = cross(p2 - p1, q1 - p1);
    let d2 = cross(p2 - p1, q2 - p1);
    let d3 = cross(q2 - q1, p1 - q1);
    let d4 = cross(q2 - q1, p2 - q1);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: DVec2, b: DVec2, c: DVec2, d: f64| {
        d == 0.0
            && c.x >= a.x.min(b.x)
            && c.x <= a.x.max(b.x)
            && c.y >= a.y.min(b.y)
            && c.y <= a.y.max(b.y)
    };
    on(p1, p2, q1, d1) || on(p1, p2, q2, d2) || on(q1, q2, p1, d3) || on(q1, q2, p2, d4)
}

/// Distance from `p` to segment `a b`, m.
pub fn point_segment(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// Distance between segments `p1 p2` and `q1 q2`, m, and the parameter along `p1 p2`
/// (0 at `p1`) of a closest point.
pub fn segment_segment(p1: DVec2, p2: DVec2, q1: DVec2, q2: DVec2) -> (f64, f64) {
    if segments_meet(p1, p2, q1, q2) {
        let r = p2 - p1;
        let s = q2 - q1;
        let den = cross(r, s);
        let t = if den != 0.0 {
            (cross(q1 - p1, s) / den).clamp(0.0, 1.0)
        } else {
            0.0
        };
        return (0.0, t);
    }
    let along = |q: DVec2| {
        let r = p2 - p1;
        let l2 = r.length_squared();
        if l2 > 0.0 {
            ((q - p1).dot(r) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    [
        (point_segment(p1, q1, q2), 0.0),
        (point_segment(p2, q1, q2), 1.0),
        (point_segment(q1, p1, p2), along(q1)),
        (point_segment(q2, p1, p2), along(q2)),
    ]
    .into_iter()
    .min_by(|a, b| a.0.total_cmp(&b.0))
    .unwrap()
}

impl Polygon {
    /// The polygon of `vertices`, or why it is not a simple one.
    pub fn new(vertices: Vec<DVec2>) -> Result<Polygon, Invalid> {
        let n = vertices.len();
        if n < 3 {
            return Err(Invalid::TooFew(n));
        }
        if let Some(k) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(Invalid::NotFinite(k));
        }
        let p = Polygon { vertices };
        // All on one line (or repeated): no area, whatever else its edges do.
        let v0 = p.vertices[0];
        let far = p
            .vertices
            .iter()
            .copied()
            .max_by(|a, b| a.distance_squared(v0).total_cmp(&b.distance_squared(v0)))
            .unwrap();
        if p.vertices.iter().all(|&v| cross(far - v0, v - v0) == 0.0) {
            return Err(Invalid::ZeroArea(0.0));
        }
        // Every pair of edges that are not neighbours must not meet; neighbours share only
        // their common vertex (unless one folds back onto the other).
        for i in 0..n {
            let (a1, a2) = p.edge(i);
            for j in i + 1..n {
                let (b1, b2) = p.edge(j);
                let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                if adjacent {
                    // Folded back: collinear with overlap beyond the shared vertex.
                    let (shared, x, y) = if j == i + 1 {
                        (a2, a1, b2)
                    } else {
                        (a1, a2, b1)
                    };
                    if cross(x - shared, y - shared) == 0.0 && (x - shared).dot(y - shared) > 0.0 {
                        return Err(Invalid::Crossing(i, j));
                    }
                    continue;
                }
                if segments_meet(a1, a2, b1, b2) {
                    return Err(Invalid::Crossing(i, j));
                }
            }
        }
        // After the crossings: a bow tie's two lobes cancel in the shoelace sum.
        let a = p.area();
        if a < MIN_AREA_M2 {
            return Err(Invalid::ZeroArea(a));
        }
        Ok(p)
    }

    /// Edge `k`: vertex k to vertex k + 1 (the last back to the first).
    pub fn edge(&self, k: usize) -> (DVec2, DVec2) {
        let n = self.vertices.len();
        (self.vertices[k], self.vertices[(k + 1) % n])
    }

    /// Edges, in order.
    pub fn edges(&self) -> impl Iterator<Item = (DVec2, DVec2)> + '_ {
        (0..self.vertices.len()).map(|k| self.edge(k))
    }

    /// Area, m² (shoelace).
    pub fn area(&self) -> f64 {
        0.5 * (0..self.vertices.len())
            .map(|k| {
                let (a, b) = self.edge(k);
                cross(a, b)
            })
            .sum::<f64>()
            .abs()
    }

    /// Whether `p` is inside or on the boundary (crossing number, boundary by distance 0).
    pub fn contains(&self, p: DVec2) -> bool {
        let mut inside = false;
        for (a, b) in self.edges() {
            if point_segment(p, a, b) == 0.0 {
                return true;
            }
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Distance from `p` to the boundary, m.
    pub fn boundary_distance(&self, p: DVec2) -> f64 {
        self.edges()
            .map(|(a, b)| point_segment(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Distance from `p` to the area (0 inside), m.
    pub fn distance(&self, p: DVec2) -> f64 {
        if self.contains(p) {
            0.0
        } else {
            self.boundary_distance(p)
        }
    }

    /// Distance from segment `a b` to the area (0 where it enters it), m, and the parameter
    /// along `a b` of a closest point.
    pub fn segment_distance(&self, a: DVec2, b: DVec2) -> (f64, f64) {
        if self.contains(a) {
            return (0.0, 0.0);
        }
        if self.contains(b) {
            return (0.0, 1.0);
        }
        self.edges()
            .map(|(p, q)| segment_segment(a, b, p, q))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .unwrap_or((f64::INFINITY, 0.0))
    }

    /// The signed margin of segment `a b` inside the area, m, and the parameter along
    /// `a b` of the worst point: its distance to the boundary where it stays inside; else
    /// minus the farthest it goes outside, sampled every 0.25 m and at the ends (0 where
    /// it only touches the boundary, or leaves it by less than the sampling shows).
    pub fn inside_margin(&self, a: DVec2, b: DVec2) -> (f64, f64) {
        let meets = self
            .edges()
            .map(|(p, q)| segment_segment(a, b, p, q))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .unwrap_or((f64::INFINITY, 0.0));
        if meets.0 > 0.0 && self.contains(a) {
            return meets;
        }
        let steps = ((4.0 * a.distance(b)).ceil() as usize).clamp(1, 1 << 20);
        let mut worst = (0.0, meets.1);
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let p = a.lerp(b, t);
            if !self.contains(p) {
                let d = -self.boundary_distance(p);
                if d < worst.0 {
                    worst = (d, t);
                }
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(s: f64) -> Vec<DVec2> {
        vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(s, 0.0),
            DVec2::new(s, s),
            DVec2::new(0.0, s),
        ]
    }

    #[test]
    fn simple_polygons_pass_and_bad_ones_say_why() {
        let p = Polygon::new(square(10.0)).unwrap();
        assert!((p.area() - 100.0).abs() < 1e-12);
        let bow = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(10.0, 10.0),
            DVec2::new(10.0, 0.0),
            DVec2::new(0.0, 10.0),
        ];
        assert_eq!(Polygon::new(bow), Err(Invalid::Crossing(0, 2)));
        let line = vec![DVec2::ZERO, DVec2::new(1.0, 1.0), DVec2::new(2.0, 2.0)];
        assert!(matches!(Polygon::new(line), Err(Invalid::ZeroArea(_))));
        assert_eq!(
            Polygon::new(vec![DVec2::ZERO, DVec2::X]),
            Err(Invalid::TooFew(2))
        );
        let mut nan = square(1.0);
        nan[2].x = f64::NAN;
        assert_eq!(Polygon::new(nan), Err(Invalid::NotFinite(2)));
    }

    #[test]
    fn distances_and_margins_are_exact_on_a_square() {
        let p = Polygon::new(square(10.0)).unwrap();
        assert!(p.contains(DVec2::new(5.0, 5.0)) && !p.contains(DVec2::new(11.0, 5.0)));
        assert_eq!(p.distance(DVec2::new(13.0, 14.0)), 5.0);
        // A segment passing 2 m beside the square, closest at its middle.
        let (d, t) = p.segment_distance(DVec2::new(12.0, -5.0), DVec2::new(12.0, 15.0));
        assert!(
            (d - 2.0).abs() < 1e-12 && (0.0..=1.0).contains(&t),
            "{d} {t}"
        );
        // One that enters it.
        let (d, _) = p.segment_distance(DVec2::new(-5.0, 5.0), DVec2::new(15.0, 5.0));
        assert_eq!(d, 0.0);
        // Inside, 3 m from the nearest side.
        let (m, _) = p.inside_margin(DVec2::new(3.0, 4.0), DVec2::new(3.0, 6.0));
        assert!((m - 3.0).abs() < 1e-12, "{m}");
        // Leaving it by 4 m.
        let (m, t) = p.inside_margin(DVec2::new(5.0, 5.0), DVec2::new(14.0, 5.0));
        assert!((m + 4.0).abs() < 1e-12 && t == 1.0, "{m} {t}");
    }
}
