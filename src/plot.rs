//! Plot helpers every chart shares (the comparison's, the verdict's, the envelope's, the
//! sweep summary's): the shipped font, tidy axis labels, the legend box, and drawing into a
//! buffer written atomically as PNG (plotters).

use crate::error::{Error, Result};
use crate::io::write_atomic;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans (shipped; its licence is beside it), so no system font lookup is needed.
const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// An axis label without float noise: three significant digits at most, trailing zeros
/// dropped, plain between 0.001 and 9999 and `1e-5` style outside (`9.999999999e-5` reads
/// `1e-4`, `20.0` reads `20`).
pub fn tidy(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mut e = v.abs().log10().floor() as i32;
    let mut m = v / 10f64.powi(e);
    m = (m * 100.0).round() / 100.0;
    if m.abs() >= 10.0 {
        m /= 10.0;
        e += 1;
    }
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if (-3..=3).contains(&e) {
        let decimals = (2 - e).max(0) as usize;
        trim(format!("{:.*}", decimals, m * 10f64.powi(e)))
    } else {
        format!("{}e{e}", trim(format!("{m:.2}")))
    }
}

pub fn err(e: impl std::fmt::Display) -> Error {
    Error::Backend(format!("plot: {e}"))
}

/// The chart's series legend at `pos`, on a white box with a black border (every plot's).
pub fn legend<'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, CT>,
    pos: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

/// Draws into an RGB buffer of `w × h` and writes it as PNG at `path`.
pub fn png(
    path: &Path,
    w: u32,
    h: u32,
    draw: impl FnOnce(DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    REGISTER.call_once(|| {
        // A font that does not parse leaves plotters without text; the plots still draw.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw(root.clone())?;
        root.present().map_err(err)?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| err("buffer size"))?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(err)?;
    write_atomic(path, &bytes)
}
