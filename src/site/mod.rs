//! The venue a show flies over, apart from its choreography: where the show is placed
//! (origin and heading), the geofence (a polygon and a ceiling) and the audience areas with
//! the horizontal distance drones keep from them. Read from `--site SITE.toml` or a show
//! file's `[site]`; the plan check that uses it is `show/site_fit.rs`.
//!
//! Site coordinates are metres on a flat site, x north and y west (the show's own axes),
//! z up from the ground.

pub mod polygon;

use crate::config::line_of;
use crate::error::{Error, Result};
use glam::{DVec2, DVec3};
use polygon::Polygon;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A site file (or a show's `[site]`) as written.
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct FileSite {
    name: Option<String>,
    audience_distance_m: Option<f64>,
    placement: Option<FilePlacement>,
    fence: Option<FileFence>,
    #[serde(default)]
    audience: Vec<FileAudience>,
}

#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
struct FilePlacement {
    origin_m: Option<Vec<f64>>,
    heading_deg: Option<f64>,
}

#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
struct FileFence {
    polygon: Vec<Vec<f64>>,
    ceiling_m: Option<f64>,
}

#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
struct FileAudience {
    name: Option<String>,
    polygon: Vec<Vec<f64>>,
}

/// The geofence: drones stay inside the polygon and below the ceiling.
#[derive(Clone, Debug)]
pub struct Fence {
    /// The fence, site coordinates, m.
    pub polygon: Polygon,
    /// Its ceiling, m above the ground (None: none beyond the show's `limits.ceiling_m`).
    pub ceiling_m: Option<f64>,
}

/// An audience area.
#[derive(Clone, Debug)]
pub struct Audience {
    /// Its name (default `audience 1`, ...).
    pub name: String,
    /// Its outline, site coordinates, m.
    pub polygon: Polygon,
}

/// A site, checked.
#[derive(Clone, Debug)]
pub struct Site {
    /// Its name (default: the file's stem).
    pub name: String,
    /// Where the show's origin lies on the site, m (x north, y west; default [0, 0]).
    pub origin_m: DVec2,
    /// Compass heading of the show's +x axis, degrees clockwise from north, in [0, 360)
    /// (default 0: the show flies as drawn).
    pub heading_deg: f64,
    /// The geofence, when the site has one.
    pub fence: Option<Fence>,
    /// Audience areas.
    pub audience: Vec<Audience>,
    /// Horizontal distance every drone keeps from every audience area, m (required with an
    /// audience area: local rules set it, e.g. the show's permit).
    pub audience_distance_m: f64,
    /// Where it was read, for messages.
    source: Source,
}

/// The file a site was read from and where its keys sit.
#[derive(Clone, Debug)]
struct Source {
    path: PathBuf,
    text: String,
    /// `""` in a site file, `"site."` in a show file.
    prefix: String,
}

impl Source {
    /// An error at `section.key` (`nth` table of an array of tables).
    fn fail(&self, section: &str, nth: usize, key: &str, message: String) -> Error {
        let full = format!("{}{section}", self.prefix);
        let line = nth_line(&self.text, full.trim_end_matches('.'), nth, key);
        let key = if section.is_empty() {
            format!("{}{key}", self.prefix)
        } else if section == "audience" {
            format!("{full}[{nth}].{key}")
        } else {
            format!("{full}.{key}")
        };
        Error::invalid(self.path.clone(), line, key, message)
    }
}

/// The 1-based line of `key` in the `nth` `[section]` or `[[section]]` table, else of that
/// table's header, else [`line_of`]'s answer.
fn nth_line(text: &str, section: &str, nth: usize, key: &str) -> Option<usize> {
    let mut seen = 0;
    let mut inside = false;
    let mut header = None;
    for (n, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if l.starts_with('[') {
            let name = l.trim_matches(|c| c == '[' || c == ']').trim();
            inside = name == section && {
                seen += 1;
                seen == nth + 1
            };
            if inside {
                header = Some(n + 1);
            }
            continue;
        }
        if inside
            && l.strip_prefix(key)
                .is_some_and(|r| r.trim_start().starts_with('='))
        {
            return Some(n + 1);
        }
    }
    header.or_else(|| line_of(text, section, key))
}

impl Site {
    /// Reads a site file.
    pub fn read(path: &Path) -> Result<Site> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let file: FileSite =
            toml::from_str(&text).map_err(|e| crate::config::parse_error(&text, path, &e))?;
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("site")
            .to_string();
        Site::of(
            &file,
            stem,
            Source {
                path: path.to_path_buf(),
                text,
                prefix: String::new(),
            },
        )
    }

    /// A show file's `[site]` (`text` is the show file's).
    pub fn of_show(file: &FileSite, path: &Path, text: &str) -> Result<Site> {
        Site::of(
            file,
            "site".into(),
            Source {
                path: path.to_path_buf(),
                text: text.to_string(),
                prefix: "site.".into(),
            },
        )
    }

    fn of(f: &FileSite, stem: String, source: Source) -> Result<Site> {
        let fail =
            |section: &str, nth: usize, key: &str, m: String| source.fail(section, nth, key, m);
        let poly = |section: &str, nth: usize, v: &[Vec<f64>]| -> Result<Polygon> {
            let mut pts = Vec::with_capacity(v.len());
            for (k, p) in v.iter().enumerate() {
                if p.len() != 2 {
                    return Err(fail(
                        section,
                        nth,
                        "polygon",
                        format!(
                            "vertex {k} = {p:?}: each vertex is [x, y] in metres (x north, y west)"
                        ),
                    ));
                }
                pts.push(DVec2::new(p[0], p[1]));
            }
            if pts.len() > polygon::MAX_VERTICES {
                return Err(fail(
                    section,
                    nth,
                    "polygon",
                    format!(
                        "has {} vertices: at most {}",
                        pts.len(),
                        polygon::MAX_VERTICES
                    ),
                ));
            }
            Polygon::new(pts).map_err(|e| fail(section, nth, "polygon", e.message()))
        };
        let pl = f.placement.clone().unwrap_or_default();
        let origin_m = match &pl.origin_m {
            None => DVec2::ZERO,
            Some(o) if o.len() == 2 && o.iter().all(|x| x.is_finite()) => DVec2::new(o[0], o[1]),
            Some(o) => {
                return Err(fail(
                    "placement",
                    0,
                    "origin_m",
                    format!("= {o:?}: must be [x, y], finite metres (x north, y west)"),
                ))
            }
        };
        let heading_deg = pl.heading_deg.unwrap_or(0.0);
        if !(heading_deg.is_finite() && (0.0..360.0).contains(&heading_deg)) {
            return Err(fail(
                "placement",
                0,
                "heading_deg",
                format!("= {heading_deg}: must be in [0, 360) degrees, clockwise from north"),
            ));
        }
        let fence = match &f.fence {
            None => None,
            Some(fe) => {
                let ceiling_m = fe.ceiling_m;
                if let Some(c) = ceiling_m {
                    if !(c.is_finite() && c > 0.0) {
                        return Err(fail(
                            "fence",
                            0,
                            "ceiling_m",
                            format!("= {c}: must be a finite height > 0, m above the ground"),
                        ));
                    }
                }
                Some(Fence {
                    polygon: poly("fence", 0, &fe.polygon)?,
                    ceiling_m,
                })
            }
        };
        let mut audience = Vec::new();
        for (k, a) in f.audience.iter().enumerate() {
            audience.push(Audience {
                name: a
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("audience {}", k + 1)),
                polygon: poly("audience", k, &a.polygon)?,
            });
        }
        let audience_distance_m = match f.audience_distance_m {
            Some(d) if d.is_finite() && d >= 0.0 => d,
            Some(d) => {
                return Err(fail(
                    "",
                    0,
                    "audience_distance_m",
                    format!("= {d}: must be a finite distance >= 0, m"),
                ))
            }
            None if !audience.is_empty() => {
                return Err(fail(
                    "",
                    0,
                    "audience_distance_m",
                    "is missing: a site with audience areas must say how far (m, horizontally) drones keep from them".into(),
                ))
            }
            None => 0.0,
        };
        Ok(Site {
            name: f.name.clone().unwrap_or(stem),
            origin_m,
            heading_deg,
            fence,
            audience,
            audience_distance_m,
            source,
        })
    }

    /// A show-frame point's place on the site, horizontal, m: rotated by the heading
    /// (clockwise from north, the show's +x axis to the heading) and moved to the origin.
    pub fn to_site(&self, p: DVec3) -> DVec2 {
        let (s, c) = self.heading_deg.to_radians().sin_cos();
        self.origin_m + DVec2::new(p.x * c + p.y * s, -p.x * s + p.y * c)
    }

    /// A site point in the show's frame, horizontal, m (the inverse of [`Site::to_site`]).
    pub fn to_show(&self, q: DVec2) -> DVec2 {
        let (s, c) = self.heading_deg.to_radians().sin_cos();
        let d = q - self.origin_m;
        DVec2::new(d.x * c - d.y * s, d.x * s + d.y * c)
    }

    /// The file the site was read from.
    pub fn path(&self) -> &Path {
        &self.source.path
    }

    /// Refuses a show whose takeoff grid (`grid`, show frame) stands outside the fence or
    /// within the audience distance of an audience area: no plan from there can keep them.
    pub fn check_takeoff(&self, grid: &[DVec3]) -> Result<()> {
        if let Some(f) = &self.fence {
            let out = grid
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let q = self.to_site(*p);
                    (i, q, f.polygon.distance(q))
                })
                .filter(|x| x.2 > 0.0)
                .max_by(|a, b| a.2.total_cmp(&b.2));
            if let Some((i, q, d)) = out {
                return Err(self.source.fail(
                    "fence",
                    0,
                    "polygon",
                    format!(
                        "leaves out the show's takeoff grid: drone {i} stands at [{:.1}, {:.1}] on the site, {d:.1} m outside the fence (move the show with placement.origin_m or heading_deg, or widen the fence)",
                        q.x, q.y
                    ),
                ));
            }
        }
        for (k, a) in self.audience.iter().enumerate() {
            let near = grid
                .iter()
                .enumerate()
                .map(|(i, p)| (i, a.polygon.distance(self.to_site(*p))))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, d)) = near {
                if d < self.audience_distance_m {
                    return Err(self.source.fail(
                        "audience",
                        k,
                        "polygon",
                        format!(
                            "\"{}\" is {d:.1} m from drone {i} of the show's takeoff grid, inside the {} m audience_distance_m: no flight from there keeps it (move the show with placement.origin_m or heading_deg)",
                            a.name, self.audience_distance_m
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn site(text: &str) -> Result<Site> {
        let f: FileSite = toml::from_str(text).unwrap();
        Site::of(
            &f,
            "t".into(),
            Source {
                path: "t.toml".into(),
                text: text.into(),
                prefix: String::new(),
            },
        )
    }

    #[test]
    fn the_heading_turns_the_show_clockwise_from_north() {
        let s = site("[placement]\norigin_m = [100.0, 0.0]\nheading_deg = 90.0\n").unwrap();
        // The show's +x (north as drawn) points east: -y on the site.
        let q = s.to_site(DVec3::new(10.0, 0.0, 5.0));
        assert!((q - DVec2::new(100.0, -10.0)).length() < 1e-12, "{q}");
        // Its +y (west as drawn) points north.
        let q = s.to_site(DVec3::new(0.0, 10.0, 5.0));
        assert!((q - DVec2::new(110.0, 0.0)).length() < 1e-12, "{q}");
    }

    #[test]
    fn bad_sites_name_the_line_and_key() {
        let e = site("audience_distance_m = 50.0\n[[audience]]\npolygon = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]\n[[audience]]\npolygon = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]\n").unwrap_err().to_string();
        assert!(
            e.contains("t.toml:5") && e.contains("audience[1].polygon") && e.contains("area"),
            "{e}"
        );
        let e = site("[[audience]]\npolygon = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("audience_distance_m") && e.contains("missing"),
            "{e}"
        );
        let e = site("[placement]\nheading_deg = 360.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("t.toml:2") && e.contains("placement.heading_deg"),
            "{e}"
        );
    }
}
