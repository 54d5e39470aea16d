//! The heat-map legend: a colour bar with its scale (`0` and the maximum in metres), drawn
//! into a finished RGBA8 frame with a tiny built-in 3×5 bitmap font.

use super::lights::heat;

/// 3×5 glyphs, one row per `u8` (3 low bits, MSB = left column).
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        'm' => [0, 0, 7, 7, 5],
        _ => [0; 5],
    }
}

fn put(img: &mut [u8], w: u32, h: u32, x: i64, y: i64, rgb: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
        let i = 4 * (y as usize * w as usize + x as usize);
        img[i..i + 3].copy_from_slice(&rgb);
        img[i + 3] = 255;
    }
}

/// Draws `text` with its top-left corner at `(x, y)`, each font pixel `scale` px wide.
pub fn text(img: &mut [u8], w: u32, h: u32, x: i64, y: i64, scale: i64, text: &str) {
    for (k, c) in text.chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(
                                img,
                                w,
                                h,
                                x + (k as i64 * 4 + col) * scale + dx,
                                y + row as i64 * scale + dy,
                                [230, 230, 230],
                            );
                        }
                    }
                }
            }
        }
    }
}

/// A vertical colour bar at the right edge, `0` at the bottom and `max_m` at the top.
pub fn draw(img: &mut [u8], w: u32, h: u32, max_m: f64) {
    let scale = (h as i64 / 240).max(1);
    let bar_h = (h as i64 * 2 / 5).max(10);
    let bar_w = (6 * scale).max(4);
    let label = format!("{max_m:.2}m");
    // Room for the bar, a gap and the longest label (4 font columns per glyph), and a margin.
    let x0 = w as i64 - bar_w - (2 + 4 * label.len() as i64 + 4) * scale;
    let y0 = (h as i64 - bar_h) / 2;
    for y in 0..bar_h {
        let c = heat(1.0 - y as f32 / (bar_h - 1).max(1) as f32);
        let srgb = c
            .to_array()
            .map(|v| (super::srgb_encode(v as f64) * 255.0).round() as u8);
        for x in 0..bar_w {
            put(img, w, h, x0 + x, y0 + y, srgb);
        }
    }
    text(img, w, h, x0 + bar_w + 2 * scale, y0, scale, &label);
    text(
        img,
        w,
        h,
        x0 + bar_w + 2 * scale,
        y0 + bar_h - 5 * scale,
        scale,
        "0m",
    );
}
