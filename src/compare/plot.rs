//! The comparison's plots as PNG: formation error against time for the three controllers
//! (both gain sets) and the speed commands Vc against time (seed gains), drawn with
//! plotters into a buffer and written atomically.

use super::Flight;
use crate::control::Law;
use crate::error::Result;
use crate::plot::{err, legend, png, tidy};
use plotters::prelude::*;
use std::path::Path;

fn colour(law: Law) -> RGBColor {
    match law {
        Law::Ph => RGBColor(31, 119, 180),
        Law::Cb => RGBColor(214, 39, 40),
        Law::Dmpc => RGBColor(44, 160, 44),
    }
}

/// `error.png` and `vc.png` from the first seed's flights of each (gain set, controller).
pub fn write(traces: &[(&str, Law, Flight)], out: &Path) -> Result<()> {
    let sets: Vec<&str> = {
        let mut v: Vec<&str> = traces.iter().map(|t| t.0).collect();
        v.dedup();
        v
    };
    png(
        &out.join("error.png"),
        1200,
        450 * sets.len() as u32,
        |root| {
            let panels = root.split_evenly((sets.len(), 1));
            for (set, area) in sets.iter().zip(panels) {
                let runs: Vec<_> = traces.iter().filter(|t| t.0 == *set).collect();
                let t_end = runs
                    .iter()
                    .filter_map(|r| r.2.records.last().map(|x| x.t))
                    .fold(1.0, f64::max);
                let (lo, hi) = runs
                    .iter()
                    .flat_map(|r| r.2.records.iter().map(|x| x.e_max))
                    .filter(|e| *e > 0.0)
                    .fold((f64::INFINITY, 0.0f64), |(a, b), e| (a.min(e), b.max(e)));
                // Down to the smallest error any curve reaches (none is cut at a floor;
                // f64 round-off on ~20 m positions sits near 1e-15 m).
                let lo = (lo * 0.5).max(1e-16).min(hi * 0.1);
                let mut chart = ChartBuilder::on(&area)
                    .caption(
                        format!("Formation error E(t) = max |p - r|, {set} gains"),
                        ("sans-serif", 22),
                    )
                    .margin(12)
                    .x_label_area_size(40)
                    .y_label_area_size(70)
                    .build_cartesian_2d(0.0..t_end, (lo..hi * 2.0).log_scale())
                    .map_err(err)?;
                chart
                    .configure_mesh()
                    .x_desc("t (s)")
                    .y_desc("E (m)")
                    .x_label_formatter(&|x| tidy(*x))
                    .y_label_formatter(&|y| tidy(*y))
                    .draw()
                    .map_err(err)?;
                for (_, law, f) in &runs {
                    let c = colour(*law);
                    chart
                        .draw_series(LineSeries::new(
                            f.records
                                .iter()
                                .step_by(5)
                                .filter(|r| r.e_max > 0.0)
                                .map(|r| (r.t, r.e_max)),
                            c.stroke_width(2),
                        ))
                        .map_err(err)?
                        .label(law.name().to_uppercase())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
                }
                // The errors fall from the upper left: the upper right is free.
                legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            }
            Ok(())
        },
    )?;
    let seed_runs: Vec<_> = traces.iter().filter(|t| t.0 == "seed").collect();
    png(
        &out.join("vc.png"),
        1200,
        330 * seed_runs.len() as u32,
        |root| {
            let panels = root.split_evenly((seed_runs.len(), 1));
            // One speed axis for every panel, so their swings compare by eye.
            let (lo, hi) = seed_runs
                .iter()
                .flat_map(|r| r.2.vc.iter().flat_map(|(_, v)| v.iter().copied()))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                });
            for ((_, law, f), area) in seed_runs.iter().zip(panels) {
                let t_end = f.vc.last().map_or(1.0, |v| v.0.max(1.0));
                let mut chart = ChartBuilder::on(&area)
                    .caption(
                        format!(
                            "{}: speed commands Vc(t), every drone",
                            law.name().to_uppercase()
                        ),
                        ("sans-serif", 20),
                    )
                    .margin(10)
                    .x_label_area_size(36)
                    .y_label_area_size(60)
                    .build_cartesian_2d(0.0..t_end, (lo - 1.0)..(hi + 1.0))
                    .map_err(err)?;
                chart
                    .configure_mesh()
                    .x_desc("t (s)")
                    .y_desc("Vc (m/s)")
                    .x_label_formatter(&|x| tidy(*x))
                    .y_label_formatter(&|y| tidy(*y))
                    .draw()
                    .map_err(err)?;
                let drones = f.vc.first().map_or(0, |v| v.1.len());
                for d in 0..drones {
                    let c = colour(*law).mix(if d == 0 { 1.0 } else { 0.55 });
                    chart
                        .draw_series(LineSeries::new(
                            f.vc.iter().map(|(t, v)| (*t, v[d])),
                            c.stroke_width(1),
                        ))
                        .map_err(err)?;
                }
            }
            Ok(())
        },
    )
}

#[cfg(test)]
mod tests {
    use super::tidy;

    /// Labels read as a person would write them.
    #[test]
    fn labels_carry_no_float_noise() {
        for (v, want) in [
            (9.999_999_999e-5, "1e-4"),
            (1e-6, "1e-6"),
            (2.5e-7, "2.5e-7"),
            (0.001, "0.001"),
            (0.1, "0.1"),
            (1.0, "1"),
            (20.0, "20"),
            (12.5, "12.5"),
            (1e5, "1e5"),
            (0.0, "0"),
        ] {
            assert_eq!(tidy(v), want, "{v}");
        }
    }
}
