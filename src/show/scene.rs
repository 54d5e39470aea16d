//! One `[[scene]]` of a show file: its formation source, placement, timing and lights,
//! validated with errors that name the key's own line inside that scene.

use super::file::{Scene, SceneLights, Timing};
use super::formation::{Placement, Source};
use crate::config::Check;
use crate::error::{Error, Result};
use crate::reference::shapes::Plane;
use glam::{DVec3, Vec3};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileScene {
    pub(super) name: Option<String>,
    pub(super) formation: FileFormation,
    pub(super) center: Option<Vec<f64>>,
    pub(super) plane: Option<String>,
    pub(super) transition_s: Option<toml::Value>,
    pub(super) hold_s: Option<f64>,
    pub(super) lights: Option<FileSceneLights>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileFormation {
    pub(super) kind: String,
    pub(super) spacing_m: Option<f64>,
    pub(super) radius_m: Option<f64>,
    pub(super) height_m: Option<f64>,
    pub(super) turns: Option<f64>,
    pub(super) text: Option<String>,
    pub(super) path: Option<String>,
    pub(super) width_m: Option<f64>,
    pub(super) threshold: Option<f64>,
    pub(super) scale: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileSceneLights {
    pub(super) kind: String,
    pub(super) color: Option<Vec<f64>>,
    pub(super) from: Option<Vec<f64>>,
    pub(super) to: Option<Vec<f64>>,
    pub(super) axis: Option<String>,
}

/// Line of `key` inside the `k`-th `[[scene]]` (or of its header).
pub(super) fn scene_line(text: &str, k: usize, key: &str) -> Option<usize> {
    let mut seen = 0;
    let mut header = None;
    for (n, l) in text.lines().enumerate() {
        let t = l.trim();
        if t.starts_with("[[scene]]") {
            if header.is_some() {
                break;
            }
            if seen == k {
                header = Some(n + 1);
            }
            seen += 1;
            continue;
        }
        if header.is_some() {
            if t.starts_with('[') {
                break;
            }
            if !key.is_empty()
                && (t.starts_with(key)
                    || t.contains(&format!(" {key} "))
                    || t.contains(&format!("{{ {key} "))
                    || t.contains(&format!(", {key} ")))
            {
                return Some(n + 1);
            }
        }
    }
    header
}

/// Where a scene's keys are, for its errors: the file, its text, the scene's index and its
/// formation's kind.
struct At<'a> {
    ck: &'a Check<'a>,
    text: &'a str,
    k: usize,
    kind: &'a str,
}

impl At<'_> {
    /// `scene[k].key` is wrong: `message` says what is allowed.
    fn at(&self, key: &str, message: String) -> Error {
        Error::invalid(
            self.ck.path,
            scene_line(self.text, self.k, key),
            format!("scene[{}].{key}", self.k),
            message,
        )
    }

    /// `v` (else `def`), a finite number > 0; required for this kind when both are None.
    fn pos(&self, key: &str, v: Option<f64>, def: Option<f64>) -> Result<f64> {
        match v.or(def) {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            Some(x) => Err(self.at(key, format!("= {x}: must be a finite number > 0"))),
            None => Err(self.at(
                key,
                format!("is required for formation kind = {:?}", self.kind),
            )),
        }
    }
}

pub(super) fn scene(ck: &Check, text: &str, base: &Path, k: usize, s: &FileScene) -> Result<Scene> {
    let a = At {
        ck,
        text,
        k,
        kind: &s.formation.kind,
    };
    let source = formation_source(&a, base, &s.formation)?;
    let placement = placement(&a, s)?;
    let (transition, hold_s) = timing(&a, s)?;
    let lights = lights(&a, s, &source)?;
    Ok(Scene {
        name: s.name.clone().unwrap_or_else(|| format!("scene {}", k + 1)),
        source,
        placement,
        transition,
        hold_s,
        lights,
        line: scene_line(text, k, "formation").unwrap_or(0),
        transition_line: scene_line(text, k, "transition_s").unwrap_or(0),
    })
}

/// `formation`: its kind, the keys that kind uses (and no other), and its source.
fn formation_source(a: &At, base: &Path, f: &FileFormation) -> Result<Source> {
    const KINDS: [&str; 9] = [
        "grid",
        "disc",
        "ring",
        "sphere",
        "helix",
        "hex_lattice",
        "text",
        "image",
        "points",
    ];
    if !KINDS.contains(&f.kind.as_str()) {
        return Err(a.at(
            "kind",
            format!(
                "= {:?} is an unknown formation kind; allowed: {}",
                f.kind,
                KINDS.join(", ")
            ),
        ));
    }
    let uses: [(&str, bool, &str); 9] = [
        ("spacing_m", f.spacing_m.is_some(), "grid|hex_lattice"),
        ("radius_m", f.radius_m.is_some(), "disc|ring|sphere|helix"),
        ("height_m", f.height_m.is_some(), "helix|text"),
        ("turns", f.turns.is_some(), "helix"),
        ("text", f.text.is_some(), "text"),
        ("path", f.path.is_some(), "image|points"),
        ("width_m", f.width_m.is_some(), "image"),
        ("threshold", f.threshold.is_some(), "image"),
        ("scale", f.scale.is_some(), "points"),
    ];
    for (key, present, kinds) in uses {
        if present && !kinds.split('|').any(|x| x == f.kind) {
            return Err(a.at(
                key,
                format!(
                    "is not used by formation kind = {:?} (it applies to: {})",
                    f.kind,
                    kinds.replace('|', ", ")
                ),
            ));
        }
    }
    let file_path = |key: &str| -> Result<PathBuf> {
        let p = f.path.as_ref().ok_or_else(|| {
            a.at(
                key,
                format!("is required for formation kind = {:?}", f.kind),
            )
        })?;
        let p = base.join(p);
        if !p.is_file() {
            return Err(a.at(
                key,
                format!(
                    "= {:?}: no such file (paths are relative to the show file)",
                    p.display().to_string()
                ),
            ));
        }
        Ok(p)
    };
    Ok(match f.kind.as_str() {
        "grid" => Source::Grid {
            spacing: a.pos("spacing_m", f.spacing_m, None)?,
        },
        "hex_lattice" => Source::HexLattice {
            spacing: a.pos("spacing_m", f.spacing_m, None)?,
        },
        "disc" => Source::Disc {
            radius: a.pos("radius_m", f.radius_m, None)?,
        },
        "ring" => Source::Ring {
            radius: a.pos("radius_m", f.radius_m, None)?,
        },
        "sphere" => Source::Sphere {
            radius: a.pos("radius_m", f.radius_m, None)?,
        },
        "helix" => Source::Helix {
            radius: a.pos("radius_m", f.radius_m, None)?,
            height: a.pos("height_m", f.height_m, None)?,
            turns: a.pos("turns", f.turns, Some(3.0))?,
        },
        "text" => Source::Text {
            text: f
                .text
                .clone()
                .filter(|t| !t.trim().is_empty())
                .ok_or_else(|| {
                    a.at(
                        "text",
                        "is required for formation kind = \"text\" (non-empty)".into(),
                    )
                })?,
            height: a.pos("height_m", f.height_m, None)?,
        },
        "image" => {
            let threshold = f.threshold.unwrap_or(0.2);
            if !(threshold.is_finite() && (0.0..=1.0).contains(&threshold)) {
                return Err(a.at(
                    "threshold",
                    format!("= {threshold}: must be in 0..1 (luminance)"),
                ));
            }
            Source::Image {
                path: file_path("path")?,
                width: a.pos("width_m", f.width_m, None)?,
                threshold,
            }
        }
        _ => Source::Points {
            path: file_path("path")?,
            scale: a.pos("scale", f.scale, Some(1.0))?,
        },
    })
}

/// `center` (default [0, 0, 60] m) and `plane` (default vertical).
fn placement(a: &At, s: &FileScene) -> Result<Placement> {
    let center = match &s.center {
        None => DVec3::new(0.0, 0.0, 60.0),
        Some(c) if c.len() == 3 && c.iter().all(|x| x.is_finite()) => DVec3::new(c[0], c[1], c[2]),
        Some(c) => {
            return Err(a.at(
                "center",
                format!("= {c:?}: must be three finite numbers [x, y, z] in m"),
            ))
        }
    };
    let plane = match s.plane.as_deref() {
        None | Some("vertical") => Plane::Vertical,
        Some("horizontal") => Plane::Horizontal,
        Some(p) => return Err(a.at("plane", format!("= {p:?}: allowed: vertical, horizontal"))),
    };
    Ok(Placement { center, plane })
}

/// `transition_s` (default `auto`) and `hold_s` (default 4 s).
fn timing(a: &At, s: &FileScene) -> Result<(Timing, f64)> {
    let transition = match &s.transition_s {
        None => Timing::Auto,
        Some(toml::Value::String(a)) if a == "auto" => Timing::Auto,
        Some(v) => match v.as_float().or(v.as_integer().map(|i| i as f64)) {
            Some(x) if x.is_finite() && x > 0.0 => Timing::Seconds(x),
            _ => {
                return Err(a.at(
                    "transition_s",
                    format!("= {v}: must be \"auto\" or a number of seconds > 0"),
                ))
            }
        },
    };
    let hold_s = match s.hold_s {
        None => 4.0,
        Some(x) if x.is_finite() && x >= 0.0 => x,
        Some(x) => return Err(a.at("hold_s", format!("= {x}: must be a number of seconds >= 0"))),
    };
    Ok((transition, hold_s))
}

/// `lights` (default: the source's colours where it has them, else warm white).
fn lights(a: &At, s: &FileScene, source: &Source) -> Result<SceneLights> {
    let color = |key: &str, v: &Option<Vec<f64>>, def: Vec3| -> Result<Vec3> {
        crate::config::rgb(v, def).map_err(|m| a.at(key, m))
    };
    let has_colors = matches!(source, Source::Image { .. } | Source::Points { .. });
    Ok(match &s.lights {
        None if has_colors => SceneLights::Source,
        None => SceneLights::Constant(Vec3::new(1.0, 0.85, 0.6)),
        Some(l) => match l.kind.as_str() {
            "constant" => {
                SceneLights::Constant(color("color", &l.color, Vec3::new(1.0, 0.85, 0.6))?)
            }
            "gradient" => SceneLights::Gradient {
                from: color("from", &l.from, Vec3::new(0.1, 0.4, 1.0))?,
                to: color("to", &l.to, Vec3::new(1.0, 0.2, 0.6))?,
                axis: match l.axis.as_deref() {
                    None | Some("z") => 2,
                    Some("x") => 0,
                    Some("y") => 1,
                    Some(x) => return Err(a.at("axis", format!("= {x:?}: allowed: x, y, z"))),
                },
            },
            "source" if has_colors => SceneLights::Source,
            "source" => {
                return Err(a.at(
                    "lights",
                    format!(
                    "kind = \"source\" needs a formation with colours (image or points), not {:?}",
                    s.formation.kind
                ),
                ))
            }
            other => {
                return Err(a.at(
                    "lights",
                    format!("kind = {other:?} is unknown; allowed: constant, gradient, source"),
                ))
            }
        },
    })
}
