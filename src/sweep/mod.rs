//! Sweeps (DESIGN §12): a sweep file names a base scenario or show and lists of parameter
//! values; their product is an indexed manifest of runs (`DIR/manifest.jsonl`), each a pure
//! function of (base, overrides). Runs go on every core here, or one slice per cluster
//! task (`--index`, `--chunk`, or `SLURM_ARRAY_TASK_ID` / `JOB_COMPLETION_INDEX`); a run
//! that finished (its `done` marker) is skipped, every output is written atomically, and
//! `collect.rs` turns the folders into one table. We write no scheduler.

pub mod collect;
pub mod run;

use crate::config::{parse_error, Check};
use crate::error::{Error, Result};
use crate::io::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Most runs one sweep may expand to.
pub const MAX_RUNS: usize = 1_000_000;

/// The named parameters and the key each sets in the base file (`wind_mps` sets the mean
/// wind's speed along the base's wind direction, +x when it has none). A dotted key
/// (`controller.k1`) sets that key as it is.
pub const PARAMETERS: [(&str, &str); 11] = [
    ("seed", "sim.seed"),
    ("wind_mps", "wind.mean_mps"),
    ("turbulence", "wind.turbulence"),
    ("failure_rate_per_hour", "faults.failure_rate_per_hour"),
    ("link_drop", "faults.link_drop"),
    ("link_burst_s", "faults.link_burst_s"),
    ("position_error", "position_error.kind"),
    ("sigma_m", "position_error.sigma_m"),
    ("k1", "controller.k1"),
    ("r", "controller.r"),
    ("ki", "controller.ki"),
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepToml {
    name: String,
    base: String,
    #[serde(default)]
    min_distance_m: Option<f64>,
    parameters: toml::Table,
}

/// A parsed sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Name.
    pub name: String,
    /// The base scenario or show file.
    pub base: PathBuf,
    /// Its text.
    pub base_text: String,
    /// Whether the base is a show (else a scenario).
    pub show: bool,
    /// The distance below which a run counts as too close, m (a show's `limits`, else this;
    /// default 3).
    pub min_distance_m: f64,
    /// Parameters in file order, each with its values.
    pub parameters: Vec<(String, Vec<toml::Value>)>,
}

/// One run of the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Index, from 0.
    pub index: usize,
    /// Its parameter values, in the sweep's order.
    pub params: Vec<(String, serde_json::Value)>,
    /// Its folder under the sweep's output, e.g. `runs/00012`.
    pub dir: String,
}

impl Sweep {
    /// Reads and checks a sweep file: the base must parse, every parameter be known (or a
    /// dotted key) with a non-empty list of values, and the first run must build.
    pub fn from_file(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let file: SweepToml = toml::from_str(&text).map_err(|e| parse_error(&text, path, &e))?;
        let ck = Check { path, text: &text };
        let base = path.parent().unwrap_or(Path::new(".")).join(&file.base);
        let base_text = std::fs::read_to_string(&base).map_err(|e| Error::io(&base, e))?;
        let doc: toml::Table =
            toml::from_str(&base_text).map_err(|e| parse_error(&base_text, &base, &e))?;
        let show = doc.contains_key("scene") || doc.contains_key("timeline");
        let mut parameters = Vec::new();
        for (name, values) in &file.parameters {
            let key = format!("parameters.{name}");
            if !name.contains('.') && !PARAMETERS.iter().any(|p| p.0 == name) {
                return Err(ck.fail(
                    &key,
                    format!(
                        "is not a parameter; allowed: {}, or a dotted key of the base file (controller.k1)",
                        PARAMETERS.map(|p| p.0).join(", ")
                    ),
                ));
            }
            let list = match values {
                toml::Value::Array(a) => a.clone(),
                v => vec![v.clone()],
            };
            if list.is_empty() {
                return Err(ck.fail(&key, "is an empty list: give at least one value"));
            }
            parameters.push((name.clone(), list));
        }
        if parameters.is_empty() {
            return Err(ck.fail("parameters", "lists no parameter"));
        }
        let runs: usize = parameters.iter().map(|p| p.1.len()).product();
        if runs > MAX_RUNS {
            return Err(ck.fail(
                "parameters",
                format!("expand to {runs} runs; at most {MAX_RUNS}"),
            ));
        }
        let min_distance_m = ck.positive("min_distance_m", file.min_distance_m, 3.0)?;
        let sw = Sweep {
            name: file.name,
            base,
            base_text,
            show,
            min_distance_m,
            parameters,
        };
        // Every value must build: each parameter's values, one at a time, on the base alone.
        for (k, (name, values)) in sw.parameters.iter().enumerate() {
            for v in values {
                let text = sw.edited_with(&[(k, v.clone())])?;
                run::check(&sw, &text).map_err(|e| {
                    ck.fail(
                        &format!("parameters.{name}"),
                        format!("= {v}: the base does not take it: {e}"),
                    )
                })?;
            }
        }
        Ok(sw)
    }

    /// Sets the base's `sim.backend` to `backend` (`sweep --backend`); a `sim.backend`
    /// parameter still sets its own runs'.
    pub fn with_backend(&mut self, backend: &str) -> Result<()> {
        let mut doc: toml_edit::DocumentMut = self
            .base_text
            .parse()
            .map_err(|e| Error::Backend(format!("{}: {e}", self.base.display())))?;
        if doc.get("sim").is_none() {
            doc["sim"] = toml_edit::table();
        }
        doc["sim"]["backend"] = toml_edit::value(backend);
        self.base_text = doc.to_string();
        Ok(())
    }

    /// Runs in the manifest.
    pub fn runs(&self) -> usize {
        self.parameters.iter().map(|p| p.1.len()).product()
    }

    /// The values of run `index` (the last parameter varies fastest).
    pub fn pick(&self, index: usize) -> Vec<toml::Value> {
        let mut rest = index;
        let mut out = vec![toml::Value::Integer(0); self.parameters.len()];
        for (k, (_, values)) in self.parameters.iter().enumerate().rev() {
            out[k] = values[rest % values.len()].clone();
            rest /= values.len();
        }
        out
    }

    /// The manifest entry of run `index`.
    pub fn entry(&self, index: usize) -> Entry {
        let params = self
            .parameters
            .iter()
            .zip(self.pick(index))
            .map(|((n, _), v)| {
                (
                    n.clone(),
                    serde_json::to_value(&v).unwrap_or(serde_json::Value::Null),
                )
            })
            .collect();
        Entry {
            index,
            params,
            dir: format!("runs/{index:05}"),
        }
    }

    /// The base file's text with the values `pick` set (one per parameter).
    pub fn edited(&self, pick: &[toml::Value]) -> Result<String> {
        let all: Vec<(usize, toml::Value)> = pick.iter().cloned().enumerate().collect();
        self.edited_with(&all)
    }

    /// The base file's text with parameter `k` set to `v` for each `(k, v)`.
    fn edited_with(&self, set: &[(usize, toml::Value)]) -> Result<String> {
        let mut doc: toml_edit::DocumentMut = self
            .base_text
            .parse()
            .map_err(|e| Error::Backend(format!("{}: {e}", self.base.display())))?;
        for (k, v) in set {
            let name = &self.parameters[*k].0;
            let key = PARAMETERS
                .iter()
                .find(|p| p.0 == name)
                .map_or(name.as_str(), |p| p.1);
            let (section, field) = key.split_once('.').unwrap_or(("sim", key));
            if doc.get(section).is_none() {
                doc[section] = toml_edit::table();
            }
            let value = if name == "wind_mps" {
                let speed = v
                    .as_float()
                    .or(v.as_integer().map(|i| i as f64))
                    .unwrap_or(f64::NAN);
                let dir = doc[section]
                    .get(field)
                    .and_then(|a| a.as_array())
                    .map(|a| {
                        a.iter()
                            .filter_map(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
                            .collect::<Vec<f64>>()
                    })
                    .filter(|a| a.len() == 3 && a.iter().any(|x| *x != 0.0))
                    .map_or([1.0, 0.0, 0.0], |a| {
                        let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                        [a[0] / l, a[1] / l, a[2] / l]
                    });
                let arr: toml_edit::Array = dir.iter().map(|d| d * speed).collect();
                toml_edit::value(arr)
            } else {
                toml_edit::value(to_edit(v))
            };
            doc[section][field] = value;
        }
        Ok(doc.to_string())
    }

    /// Writes `DIR/manifest.jsonl` (one entry a line) and `DIR/sweep.json`, atomically.
    pub fn write_manifest(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let mut s = String::new();
        for i in 0..self.runs() {
            s.push_str(&serde_json::to_string(&self.entry(i))?);
            s.push('\n');
        }
        write_atomic(&dir.join("manifest.jsonl"), s.as_bytes())?;
        let meta = serde_json::json!({
            "name": self.name,
            "base": self.base,
            "show": self.show,
            "min_distance_m": self.min_distance_m,
            "runs": self.runs(),
            "parameters": self.parameters.iter().map(|p| &p.0).collect::<Vec<_>>(),
        });
        write_atomic(&dir.join("sweep.json"), format!("{meta:#}\n").as_bytes())
    }
}

/// A TOML value as a `toml_edit` value.
fn to_edit(v: &toml::Value) -> toml_edit::Value {
    match v {
        toml::Value::String(s) => s.as_str().into(),
        toml::Value::Integer(i) => (*i).into(),
        toml::Value::Float(f) => (*f).into(),
        toml::Value::Boolean(b) => (*b).into(),
        other => other
            .to_string()
            .parse::<toml_edit::Value>()
            .unwrap_or_else(|_| other.to_string().into()),
    }
}

/// The slice of runs a task does: `index` (or the scheduler's variable) times `chunk`.
/// None: every run (locally). Returns the range and where the index came from.
pub fn slice(
    index: Option<usize>,
    chunk: usize,
    runs: usize,
) -> Result<Option<(std::ops::Range<usize>, String)>> {
    let from_env = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"]
        .iter()
        .find_map(|v| std::env::var(v).ok().map(|x| (v.to_string(), x)));
    let (i, what) = match (index, from_env) {
        (Some(i), _) => (i, "--index".to_string()),
        (None, Some((var, x))) => (
            x.trim().parse::<usize>().map_err(|_| {
                Error::invalid(
                    var.clone(),
                    None,
                    var.clone(),
                    format!("= {x:?}: must be a task index (0, 1, ...)"),
                )
            })?,
            var,
        ),
        (None, None) => return Ok(None),
    };
    let chunk = chunk.max(1);
    let start = i.saturating_mul(chunk);
    if start >= runs {
        return Err(Error::Invalid {
            path: what.clone().into(),
            line: None,
            key: what,
            message: format!(
                "= {i}: with --chunk {chunk} the {runs} runs need indices 0..={}",
                (runs - 1) / chunk
            ),
        });
    }
    Ok(Some((start..(start + chunk).min(runs), what)))
}
