//! What `show PATH` and `validate PATH` open: a show file (TOML), or a show designed elsewhere
//! straight in — a `.skyc`, a zip of per-drone CSVs or a folder of them — with a show's
//! defaults; and the world flags (`--wind`, `--wind-at`, `--turbulence`, `--position-error`)
//! written into
//! the file's `[wind]` and `[position_error]` before it is read, so they are checked as the
//! file's own keys.

use super::file::Show;
use crate::error::{Error, Result};
use std::path::Path;

/// The world the command line asks for; `None` keeps the file's.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorldFlags {
    /// `wind.mean_mps`, m/s (x north, y west, z up).
    pub wind: Option<Vec<f64>>,
    /// `wind.measured_at_m`: the height the mean wind is measured at, m above the ground.
    pub wind_at: Option<f64>,
    /// `wind.turbulence`: `none`, `light`, `moderate` or `severe`.
    pub turbulence: Option<String>,
    /// `position_error.kind`: `rtk_fixed`, `rtk_float` or `gnss`.
    pub position_error: Option<String>,
    /// `--site SITE.toml`: the venue, replacing the file's `[site]`.
    pub site: Option<std::path::PathBuf>,
    /// `--keep-plan`: plan for the file's own world; the flags change only the world flown
    /// (the plan loaded in the drones, and tonight's weather).
    pub keep_plan: bool,
}

/// What a path that is not a TOML file holds, by its form: `timeline.skyc` for a `.skyc`,
/// `timeline.csv` for a zip or a folder; None for anything else (read as TOML).
pub fn imported_key(path: &Path) -> Option<&'static str> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("skyc") => Some("timeline.skyc"),
        Some("zip") => Some("timeline.csv"),
        _ if path.is_dir() => Some("timeline.csv"),
        _ => None,
    }
}

/// The show file's text for `path`: the file itself, or for an imported show a file of
/// defaults naming it.
fn text_of(path: &Path) -> Result<String> {
    let Some(key) = imported_key(path) else {
        return std::fs::read_to_string(path).map_err(|e| Error::io(path, e));
    };
    if !path.exists() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or folder"),
        ));
    }
    let abs = std::path::absolute(path).map_err(|e| Error::io(path, e))?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("imported show");
    let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
    let field = key.trim_start_matches("timeline.");
    Ok(format!(
        "# {} flown with a show's defaults (swarmlight show PATH)\nname = {}\n\n[timeline]\n{field} = {}\n",
        path.display(),
        quote(name),
        quote(&abs.to_string_lossy())
    ))
}

/// `text` with the flags written into its `[wind]` and `[position_error]` tables.
fn with_flags(text: &str, path: &Path, flags: &WorldFlags) -> Result<String> {
    let writes = flags.wind.is_some()
        || flags.wind_at.is_some()
        || flags.turbulence.is_some()
        || flags.position_error.is_some();
    if !writes {
        return Ok(text.to_string());
    }
    let mut doc: toml_edit::DocumentMut =
        text.parse()
            .map_err(|e: toml_edit::TomlError| Error::Parse {
                path: path.to_path_buf(),
                line: None,
                message: e.to_string(),
            })?;
    fn table<'a>(doc: &'a mut toml_edit::DocumentMut, name: &str) -> &'a mut toml_edit::Item {
        if doc.get(name).is_none_or(|t| !t.is_table()) {
            doc[name] = toml_edit::table();
        }
        &mut doc[name]
    }
    if let Some(w) = &flags.wind {
        let arr: toml_edit::Array = w.iter().copied().collect();
        table(&mut doc, "wind")["mean_mps"] = toml_edit::value(arr);
    }
    if let Some(z) = flags.wind_at {
        table(&mut doc, "wind")["measured_at_m"] = toml_edit::value(z);
    }
    if let Some(t) = &flags.turbulence {
        table(&mut doc, "wind")["turbulence"] = toml_edit::value(t.as_str());
    }
    if let Some(k) = &flags.position_error {
        table(&mut doc, "position_error")["kind"] = toml_edit::value(k.as_str());
    }
    Ok(doc.to_string())
}

/// `show` flown against the plan `planned` was made for (`--keep-plan`): the planner's wind
/// and position allowance are `planned`'s; the world flown stays `show`'s.
pub fn keep_plan_of(show: &mut Show, planned: &Show) {
    show.wind_plan = planned.wind_plan;
    show.world_allowance_m = planned.world_allowance_m;
}

/// A show's source: the text of its file (for an imported show, a file of defaults naming
/// it) and the path its relative paths resolve from. Read once; [`Source::open`] applies
/// world flags to it as often as needed (the envelope opens one show per wind).
#[derive(Clone, Debug)]
pub struct Source {
    /// The show file's text.
    pub text: String,
    /// Where it lives (errors name it; relative paths resolve from its folder).
    pub path: std::path::PathBuf,
}

impl Source {
    /// The source at `path`: a TOML show file, a `.skyc`, a CSV zip or a CSV folder.
    pub fn read(path: &Path) -> Result<Source> {
        Ok(Source {
            text: text_of(path)?,
            path: path.to_path_buf(),
        })
    }

    /// A show file's text given directly (Python's `Scenario`), read as if at `path`.
    pub fn text(text: &str, path: &Path) -> Source {
        Source {
            text: text.to_string(),
            path: path.to_path_buf(),
        }
    }

    /// The show with the world flags applied: written into the text's `[wind]` and
    /// `[position_error]` (so they are checked as its own keys), the plan's world kept with
    /// `keep_plan`, the site of `--site` replacing the file's `[site]`.
    pub fn open(&self, flags: &WorldFlags) -> Result<Show> {
        let text = with_flags(&self.text, &self.path, flags)?;
        let mut show = Show::from_toml(&text, &self.path)?;
        if flags.keep_plan {
            keep_plan_of(&mut show, &Show::from_toml(&self.text, &self.path)?);
        }
        if let Some(site) = &flags.site {
            show.site = Some(crate::site::Site::read(site)?);
            show.check_site()?;
        }
        Ok(show)
    }
}

/// Opens the show at `path` (a TOML show file, a `.skyc`, a CSV zip or a CSV folder) with
/// the world flags applied.
pub fn open(path: &Path, flags: &WorldFlags) -> Result<Show> {
    Source::read(path)?.open(flags)
}
