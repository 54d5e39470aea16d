//! The envelope's pictures: the polar chart of the highest wind that holds per direction
//! (`envelope.png`) and the site seen from above with every impact (`site.png`).

use super::Envelope;
use crate::error::Result;

/// What `site.png` draws beside the impacts: the site and the show's footprint on it, in
/// site coordinates (x north, y west), m. Plain data: the cluster's collect draws it from
/// the envelope's run file without the show.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SitePicture {
    /// The site's name.
    pub site: String,
    /// The geofence's vertices, when the site has one.
    pub fence: Option<Vec<[f64; 2]>>,
    /// Each audience area: its name and vertices.
    pub audience: Vec<(String, Vec<[f64; 2]>)>,
    /// Every planned keyframe position.
    pub footprint: Vec<[f64; 2]>,
}

impl SitePicture {
    /// The picture of `plan` placed on `site`.
    pub fn of(site: &crate::site::Site, plan: &crate::show::plan::Plan) -> SitePicture {
        let xy = |p: &crate::site::polygon::Polygon| -> Vec<[f64; 2]> {
            p.vertices.iter().map(|v| [v.x, v.y]).collect()
        };
        SitePicture {
            site: site.name.clone(),
            fence: site.fence.as_ref().map(|f| xy(&f.polygon)),
            audience: site
                .audience
                .iter()
                .map(|a| (a.name.clone(), xy(&a.polygon)))
                .collect(),
            footprint: plan
                .keyframes
                .iter()
                .map(|&p| site.to_site(p).to_array())
                .collect(),
        }
    }
}

/// The top view: fence, audience areas, the show's footprint and every impact over all
/// seeds and cells (north up, east right: x north is drawn up, y west is drawn left).
pub(super) fn site_png(e: &Envelope, p: &SitePicture, path: &std::path::Path) -> Result<()> {
    use crate::plot::{err, png};
    use plotters::prelude::*;
    let impacts: Vec<[f64; 2]> = e
        .directions
        .iter()
        .flat_map(|d| d.impacts_m.iter().copied())
        .collect();
    let mut all: Vec<[f64; 2]> = p.footprint.clone();
    all.extend(impacts.iter().copied());
    all.extend(p.fence.iter().flatten().copied());
    for (_, a) in &p.audience {
        all.extend(a.iter().copied());
    }
    // Drawn as (east, north) = (-y, x).
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for q in &all {
        let d = [-q[1], q[0]];
        for k in 0..2 {
            lo[k] = lo[k].min(d[k]);
            hi[k] = hi[k].max(d[k]);
        }
    }
    let pad = 0.05 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(10.0);
    let (cx, cy) = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
    let half = 0.5 * (hi[0] - lo[0]).max(hi[1] - lo[1]) + pad;
    let draw = |v: &[f64; 2]| (-v[1], v[0]);
    png(path, 760, 800, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{} on {}: fence, audience, footprint and {} impact(s)",
                    e.show,
                    p.site,
                    impacts.len()
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("east (m)")
            .y_desc("north (m)")
            .draw()
            .map_err(err)?;
        if let Some(f) = &p.fence {
            let mut v: Vec<(f64, f64)> = f.iter().map(draw).collect();
            v.push(v[0]);
            chart
                .draw_series(LineSeries::new(v, BLACK.stroke_width(2)))
                .map_err(err)?
                .label("fence")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
        for (name, a) in &p.audience {
            let v: Vec<(f64, f64)> = a.iter().map(draw).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    v.clone(),
                    GREEN.mix(0.3).filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    name.clone(),
                    v[0],
                    ("sans-serif", 14),
                )))
                .map_err(err)?;
        }
        chart
            .draw_series(
                p.footprint
                    .iter()
                    .map(|q| Circle::new((-q[1], q[0]), 1, BLUE.mix(0.4).filled())),
            )
            .map_err(err)?
            .label("the show's keyframes")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
        chart
            .draw_series(
                impacts
                    .iter()
                    .map(|q| Cross::new((-q[1], q[0]), 4, RED.stroke_width(2))),
            )
            .map_err(err)?
            .label("impact points (all cells and seeds)")
            .legend(|(x, y)| Cross::new((x + 10, y), 4, RED.stroke_width(2)));
        crate::plot::legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    })
}

/// The polar chart: per direction the highest wind that holds (north up, east right), the
/// speeds' rings, and the drone's own limit.
pub(super) fn plot(e: &Envelope, path: &std::path::Path) -> Result<()> {
    use crate::plot::{err, png};
    use plotters::prelude::*;
    let top = e
        .directions
        .iter()
        .flat_map(|d| d.cells.iter().map(|c| c.speed_mps))
        .fold(e.drone_limit_mps, f64::max)
        .max(1.0)
        * 1.1;
    // North up, east right: a wind from bearing b is drawn at (sin b, cos b).
    let at = |b: f64, r: f64| (r * b.to_radians().sin(), r * b.to_radians().cos());
    let ring = |r: f64| (0..=72).map(move |k| at(5.0 * k as f64, r));
    png(path, 720, 760, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{}: highest mean wind that holds, by where it comes from",
                    e.show
                ),
                ("sans-serif", 18),
            )
            .margin(16)
            .build_cartesian_2d(-top..top, -top..top)
            .map_err(err)?;
        let step = if top > 20.0 { 5.0 } else { 4.0 };
        let mut r = step;
        while r < top {
            chart
                .draw_series(LineSeries::new(ring(r), BLACK.mix(0.25)))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{r:.0} m/s"),
                    at(8.0, r),
                    ("sans-serif", 12),
                )))
                .map_err(err)?;
            r += step;
        }
        for (b, name) in [(0.0, "N"), (90.0, "E"), (180.0, "S"), (270.0, "W")] {
            chart
                .draw_series(std::iter::once(Text::new(
                    name,
                    at(b, top * 0.95),
                    ("sans-serif", 16),
                )))
                .map_err(err)?;
        }
        chart
            .draw_series(LineSeries::new(
                ring(e.drone_limit_mps),
                BLUE.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!(
                "the drone's own limit {:.1} m/s",
                e.drone_limit_mps
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        let pts: Vec<(f64, f64)> = e
            .directions
            .iter()
            .map(|d| at(d.from_deg, d.highest_holding_mps.unwrap_or(0.0)))
            .collect();
        let mut closed = pts.clone();
        if pts.len() > 2 {
            closed.push(pts[0]);
        }
        chart
            .draw_series(LineSeries::new(closed, RED.stroke_width(3)))
            .map_err(err)?
            .label("highest that holds (every seed)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, RED.filled())))
            .map_err(err)?;
        crate::plot::legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        Ok(())
    })
}
