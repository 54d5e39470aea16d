//! Parsing helpers the scenario, show and look files share: errors that name the file, the
//! line and the key, and say what is allowed.

use crate::error::{Error, Result};
use glam::DVec3;
use std::path::{Path, PathBuf};

/// Finds the 1-based line of `key` in `[section]` (or of the section header when the key
/// is absent), for error messages.
pub(crate) fn line_of(text: &str, section: &str, key: &str) -> Option<usize> {
    let mut cur = String::new();
    let mut header = None;
    for (n, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if l.starts_with('[') {
            cur = l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if cur == section {
                header = Some(n + 1);
            }
            continue;
        }
        if cur == section && !key.is_empty() {
            if let Some(rest) = l.strip_prefix(key) {
                if rest.trim_start().starts_with('=') {
                    return Some(n + 1);
                }
            }
        }
    }
    header
}

/// A TOML error with the line it concerns. For an unknown key the parser's span covers the
/// whole table, so the key's own line is searched from there.
pub(crate) fn parse_error(text: &str, path: &Path, e: &toml::de::Error) -> Error {
    let message = e.message().trim().to_string();
    let mut line = e.span().map(|s| {
        text.as_bytes()[..s.start.min(text.len())]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    });
    let unknown = message
        .strip_prefix("unknown field `")
        .and_then(|m| m.split('`').next());
    if let (Some(start), Some(name)) = (line, unknown) {
        let found = text.lines().enumerate().skip(start - 1).find(|(_, l)| {
            l.trim_start()
                .strip_prefix(name)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        });
        if let Some((n, _)) = found {
            line = Some(n + 1);
        }
    }
    // A value of the wrong type: name the dotted key of its line (`controller.k1`).
    let message = match (line, unknown) {
        (Some(n), None)
            if message.starts_with("invalid type") || message.starts_with("invalid value") =>
        {
            match dotted_key_at(text, n) {
                Some(key) => format!("`{key}`: {message}"),
                None => message,
            }
        }
        _ => message,
    };
    Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// The dotted key set on line `n` (1-based) of `text`: its `key =` under the nearest
/// `[section]` or `[[section]]` header above it (`None` when the line sets no key).
pub(crate) fn dotted_key_at(text: &str, n: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(n.checked_sub(1)?)?.trim();
    let (key, _) = here.split_once('=')?;
    let key = key.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let section = lines[..n - 1].iter().rev().find_map(|l| {
        let l = l.trim();
        l.starts_with('[').then(|| {
            l.trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        })
    });
    Some(match section {
        Some(s) if !s.is_empty() => format!("{s}.{key}"),
        _ => key.to_string(),
    })
}

/// An `[r, g, b]` colour, each in 0..1 (linear), or `def` when absent; the message says
/// what is allowed.
pub(crate) fn rgb(
    v: &Option<Vec<f64>>,
    def: glam::Vec3,
) -> std::result::Result<glam::Vec3, String> {
    match v {
        None => Ok(def),
        Some(a) if a.len() == 3 && a.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)) => {
            Ok(glam::Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32))
        }
        Some(a) => Err(format!("= {a:?}: must be [r, g, b], each in 0..1 (linear)")),
    }
}

/// Validation context: knows the file to point into.
pub(crate) struct Check<'a> {
    pub(crate) path: &'a Path,
    pub(crate) text: &'a str,
}

/// Where a key sits in its file, found when the file is parsed: a check that needs the
/// flight (the plan's duration, the drone count, the seed) comes after the parse, and
/// names the key with this.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct At {
    /// The file.
    pub path: PathBuf,
    /// The key's line (1-based; its section's header when the key is absent), when found.
    pub line: Option<usize>,
    /// The dotted key (`wind.gusts[0].start_s`).
    pub key: String,
}

impl At {
    /// The error: this key is wrong, and `message` says what is allowed.
    pub fn fail(&self, message: impl Into<String>) -> Error {
        Error::invalid(&self.path, self.line, self.key.clone(), message)
    }
}

impl Check<'_> {
    /// Where `key` (dotted, `section.key` or `section.list[k].key`) sits in the file.
    pub(crate) fn at(&self, key: &str) -> At {
        let (section, k) = key.split_once('.').unwrap_or(("", key));
        At {
            path: self.path.to_path_buf(),
            line: line_of(self.text, section, k.split('[').next().unwrap_or(k)),
            key: key.to_string(),
        }
    }

    pub(crate) fn fail(&self, key: &str, message: impl Into<String>) -> Error {
        self.at(key).fail(message)
    }

    /// A finite number > 0.
    pub(crate) fn positive(&self, key: &str, v: Option<f64>, default: f64) -> Result<f64> {
        let x = v.unwrap_or(default);
        if !(x.is_finite() && x > 0.0) {
            return Err(self.fail(key, format!("= {x}: must be a finite number > 0")));
        }
        Ok(x)
    }

    /// A finite number >= 0.
    pub(crate) fn non_negative(&self, key: &str, v: Option<f64>, default: f64) -> Result<f64> {
        let x = v.unwrap_or(default);
        if !(x.is_finite() && x >= 0.0) {
            return Err(self.fail(key, format!("= {x}: must be a finite number >= 0")));
        }
        Ok(x)
    }

    /// Any finite number.
    pub(crate) fn finite(&self, key: &str, v: Option<f64>, default: f64) -> Result<f64> {
        let x = v.unwrap_or(default);
        if !x.is_finite() {
            return Err(self.fail(key, format!("= {x}: must be finite")));
        }
        Ok(x)
    }

    /// A finite 3-vector.
    pub(crate) fn vec3(
        &self,
        key: &str,
        v: &Option<Vec<f64>>,
        default: Option<DVec3>,
    ) -> Result<DVec3> {
        match (v, default) {
            (None, Some(d)) => Ok(d),
            (None, None) => Err(self.fail(key, "is required: give [x, y, z] in m")),
            (Some(a), _) if a.len() == 3 && a.iter().all(|x| x.is_finite()) => {
                Ok(DVec3::new(a[0], a[1], a[2]))
            }
            (Some(a), _) => Err(self.fail(
                key,
                format!("= {a:?}: must be three finite numbers [x, y, z]"),
            )),
        }
    }

    /// Keys of `section` that only some kinds use: refuse them elsewhere rather than ignore
    /// them. `kind_key` names the key that chose `kind` (`vehicle.kind` for the controller's
    /// per-vehicle gains).
    pub(crate) fn only_for(
        &self,
        section: &str,
        kind_key: &str,
        kind: &str,
        keys: &[(&str, bool, &str)],
    ) -> Result<()> {
        for (key, present, kinds) in keys {
            if *present && !kinds.split('|').any(|k| k == kind) {
                return Err(self.fail(
                    &format!("{section}.{key}"),
                    format!(
                        "is not used by {kind_key} = \"{kind}\" (it applies to: {})",
                        kinds.replace('|', ", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    pub(crate) fn kind<'k>(&self, key: &str, kind: &'k str, allowed: &[&str]) -> Result<&'k str> {
        if allowed.contains(&kind) {
            Ok(kind)
        } else {
            Err(self.fail(
                key,
                format!("= \"{kind}\" is unknown; allowed: {}", allowed.join(", ")),
            ))
        }
    }
}
