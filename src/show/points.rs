//! Point files of a `points` formation: CSV (`x,y,z[,r,g,b]`, header and `#` comments
//! allowed, colours 0..1 or 0..255; or Skybrush Studio's static formation
//! `Name,x_m,y_m,z_m,Red,Green,Blue`, header optional, colours 0..255), OBJ (`v x y z [r g b]`) and ASCII PLY (x, y, z and
//! optional red, green, blue). Every bad row is an error naming the file and line.

use glam::DVec3;
use std::path::Path;

/// Positions (m) and, when the file has them, colours (linear RGB in [0, 1]).
pub type PointCloud = (Vec<DVec3>, Option<Vec<[f32; 3]>>);

/// Points (and colours) of a CSV, OBJ or ASCII PLY file; errors name the file and line.
pub fn read_points(path: &Path) -> Result<PointCloud, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let text = String::from_utf8(bytes).map_err(|_| {
        format!(
            "{}: not a text file (binary PLY is not read: save it as ASCII)",
            path.display()
        )
    })?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let mut r = Rows {
        path,
        pts: Vec::new(),
        cols: Vec::new(),
    };
    match ext.as_str() {
        "csv" | "txt" | "xyz" => read_csv(&mut r, &text)?,
        "obj" => read_obj(&mut r, &text)?,
        "ply" => read_ply(&mut r, &text)?,
        other => {
            return Err(format!(
                "{}: unknown point file type {other:?}; allowed: csv, obj, ply",
                path.display()
            ))
        }
    }
    let Rows { pts, cols, .. } = r;
    if !cols.is_empty() && cols.len() != pts.len() {
        return Err(format!(
            "{}: some rows have colours and some do not",
            path.display()
        ));
    }
    Ok((pts, (!cols.is_empty()).then_some(cols)))
}

/// The points and colours read so far from the file at `path`.
struct Rows<'a> {
    path: &'a Path,
    pts: Vec<DVec3>,
    cols: Vec<[f32; 3]>,
}

impl Rows<'_> {
    /// `msg` at `line` of the file.
    fn at(&self, line: usize, msg: String) -> String {
        format!("{}:{line}: {msg}", self.path.display())
    }

    /// `fields` as finite numbers.
    fn nums(&self, line: usize, fields: &[&str]) -> Result<Vec<f64>, String> {
        fields
            .iter()
            .map(|f| {
                f.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| self.at(line, format!("{:?} is not a finite number", f.trim())))
            })
            .collect()
    }

    /// A point `v[0..3]`, and its colour `v[3..6] / rgb_scale` when it has one (in 0..1).
    fn push(&mut self, line: usize, v: &[f64], rgb_scale: f64) -> Result<(), String> {
        self.pts.push(DVec3::new(v[0], v[1], v[2]));
        if v.len() >= 6 {
            let c = [v[3] / rgb_scale, v[4] / rgb_scale, v[5] / rgb_scale];
            if c.iter().any(|x| !(0.0..=1.0).contains(x)) {
                return Err(self.at(
                    line,
                    format!("colour {:?} is outside 0..{rgb_scale}", &v[3..6]),
                ));
            }
            self.cols.push(c.map(|x| x as f32));
        }
        Ok(())
    }
}

/// CSV rows `x,y,z[,r,g,b]` (colours in 0..1, or 0..255 when any exceeds 1), or Skybrush's
/// `Name,x_m,y_m,z_m,Red,Green,Blue`; a header row is skipped.
fn read_csv(r: &mut Rows, text: &str) -> Result<(), String> {
    let mut first = true;
    for (k, l) in text.lines().enumerate() {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = l.split([',', ';']).collect();
        let number = |j: usize| f.get(j).is_some_and(|x| x.trim().parse::<f64>().is_ok());
        // Skybrush's rows start with the drone's name; a header has words after it.
        let named = f.len() == 7 && !number(0);
        if std::mem::take(&mut first) && !number(0) && !(named && number(1)) {
            continue; // a header row
        }
        if named {
            let v = r.nums(k + 1, &f[1..])?;
            r.push(k + 1, &v, 255.0)?;
            continue;
        }
        if f.len() != 3 && f.len() != 6 {
            return Err(r.at(
                k + 1,
                format!(
                    "{} fields; rows are x,y,z or x,y,z,r,g,b (or Skybrush's Name,x_m,y_m,z_m,Red,Green,Blue)",
                    f.len()
                ),
            ));
        }
        let v = r.nums(k + 1, &f)?;
        // Colours as 0..1, or 0..255 when any exceeds 1.
        let scale = if v.len() == 6 && v[3..].iter().any(|x| *x > 1.0) {
            255.0
        } else {
            1.0
        };
        r.push(k + 1, &v, scale)?;
    }
    Ok(())
}

/// OBJ vertices `v x y z [r g b]`.
fn read_obj(r: &mut Rows, text: &str) -> Result<(), String> {
    for (k, l) in text.lines().enumerate() {
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.first() != Some(&"v") {
            continue;
        }
        if f.len() != 4 && f.len() != 7 {
            return Err(r.at(k + 1, "a vertex is `v x y z` or `v x y z r g b`".into()));
        }
        let v = r.nums(k + 1, &f[1..])?;
        r.push(k + 1, &v, 1.0)?;
    }
    Ok(())
}

/// ASCII PLY: the vertex element's x, y, z (and red, green, blue in 0..255).
fn read_ply(r: &mut Rows, text: &str) -> Result<(), String> {
    let mut lines = text.lines().enumerate();
    let mut count = None;
    let mut props: Vec<String> = Vec::new();
    let mut in_vertex = false;
    for (k, l) in lines.by_ref() {
        let f: Vec<&str> = l.split_whitespace().collect();
        match f.as_slice() {
            ["format", fmt, ..] if *fmt != "ascii" => {
                return Err(r.at(k + 1, format!("PLY format {fmt}: only ascii is read")))
            }
            ["element", "vertex", c] => {
                count = Some(
                    c.parse::<usize>()
                        .map_err(|_| r.at(k + 1, "bad vertex count".into()))?,
                );
                in_vertex = true;
            }
            ["element", ..] => in_vertex = false,
            ["property", _, name] if in_vertex => props.push(name.to_string()),
            ["end_header"] => break,
            _ => {}
        }
    }
    let count = count.ok_or_else(|| r.at(1, "no `element vertex` in the header".into()))?;
    let idx = |name: &str| props.iter().position(|p| p == name);
    let (ix, iy, iz) = match (idx("x"), idx("y"), idx("z")) {
        (Some(a), Some(b), Some(c)) => (a, b, c),
        _ => return Err(r.at(1, "vertex properties x, y, z are required".into())),
    };
    let rgb = [idx("red"), idx("green"), idx("blue")];
    for _ in 0..count {
        let (k, l) = lines.next().ok_or_else(|| {
            r.at(
                text.lines().count(),
                format!("fewer than the {count} vertices the header declares"),
            )
        })?;
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() < props.len() {
            return Err(r.at(
                k + 1,
                format!("{} values, the header declares {}", f.len(), props.len()),
            ));
        }
        let v = r.nums(k + 1, &f[..props.len()])?;
        let mut row = vec![v[ix], v[iy], v[iz]];
        if let [Some(r), Some(g), Some(b)] = rgb {
            row.extend([v[r], v[g], v[b]]);
        }
        r.push(k + 1, &row, 255.0)?;
    }
    Ok(())
}
