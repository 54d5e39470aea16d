//! `swarmlight._swarmlight`: the Python extension over the swarmlight crate. It takes file
//! texts and paths, runs the crate's own code with the GIL released, and hands back JSON
//! for the records and NumPy arrays for the series; `swarmlight/__init__.py` makes the
//! Pythonic objects of them.

use numpy::{IntoPyArray, PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use swarmlight::sim::{Backend, BackendChoice, FrameSink, RunOptions, Scenario};

pyo3::create_exception!(_swarmlight, SwarmlightError, pyo3::exceptions::PyException);
pyo3::create_exception!(_swarmlight, ConfigError, SwarmlightError);
pyo3::create_exception!(_swarmlight, BackendError, SwarmlightError);
pyo3::create_exception!(_swarmlight, UnsafeShow, SwarmlightError);

/// What stopped a run from Python: the crate's error, or Ctrl-C.
enum Stop {
    Error(swarmlight::Error),
    Interrupted,
}

impl From<swarmlight::Error> for Stop {
    fn from(e: swarmlight::Error) -> Self {
        Stop::Error(e)
    }
}

/// The Python exception of a crate error: the CLI's message, classed by what to fix.
fn py_err(e: swarmlight::Error) -> PyErr {
    use swarmlight::Error as E;
    let msg = e.to_string();
    match e {
        E::Parse { .. } | E::Invalid { .. } | E::Io { .. } | E::Graph(_) => {
            ConfigError::new_err(msg)
        }
        E::Safety(_) => UnsafeShow::new_err(msg),
        _ => BackendError::new_err(msg),
    }
}

fn stop_err(s: Stop) -> PyErr {
    match s {
        Stop::Error(e) => py_err(e),
        Stop::Interrupted => PyKeyboardInterrupt::new_err("swarmlight: run interrupted"),
    }
}

/// Checks for Ctrl-C from Python (briefly taking the GIL).
fn interrupted() -> bool {
    Python::with_gil(|py| py.check_signals().is_err())
}

/// Samples positions (when asked) at the telemetry instants and checks for Ctrl-C there.
struct Tap {
    fps: f64,
    keep: bool,
    positions: Vec<f64>,
    times: Vec<f64>,
    stopped: bool,
}

impl Tap {
    /// A tap at `sc`'s telemetry instants, keeping positions when `keep`.
    fn new(sc: &Scenario, keep: bool) -> Self {
        Tap {
            fps: sc.control_rate / sc.telemetry_every as f64,
            keep,
            positions: Vec::new(),
            times: Vec::new(),
            stopped: false,
        }
    }
}

/// Flies `sc` on `be` with a [`Tap`] (Ctrl-C checked at every telemetry instant).
fn fly_tapped(
    sc: &Scenario,
    be: &mut dyn Backend,
    opts: &RunOptions,
    keep: bool,
    monitor: &mut dyn FnMut(&swarmlight::sim::Sample),
) -> Result<(swarmlight::sim::RunOutput, Tap), Stop> {
    let mut tap = Tap::new(sc, keep);
    let out = swarmlight::sim::run::run_recorded(sc, be, opts, Some(&mut tap), monitor);
    if tap.stopped {
        return Err(Stop::Interrupted);
    }
    Ok((out?, tap))
}

impl FrameSink for Tap {
    fn fps(&self) -> f64 {
        self.fps
    }

    fn frame(
        &mut self,
        _sc: &Scenario,
        backend: &mut dyn Backend,
        t: f64,
    ) -> swarmlight::Result<()> {
        if interrupted() {
            self.stopped = true;
            return Err(swarmlight::Error::Backend("interrupted".into()));
        }
        if self.keep {
            for p in backend.positions()? {
                self.positions.extend_from_slice(&[p.x, p.y, p.z]);
            }
            self.times.push(t);
        }
        Ok(())
    }
}

fn choice(backend: &str) -> PyResult<BackendChoice> {
    BackendChoice::parse(backend).ok_or_else(|| {
        PyValueError::new_err(format!(
            "backend = {backend:?}: allowed: auto, cpu, cpu-serial, gpu"
        ))
    })
}

/// The text of `text` with each dotted key of `overrides_json` (an object of key to value)
/// set; the result is not checked here (the scenario or show parser checks it).
#[pyfunction]
fn with_overrides(text: &str, path: &str, overrides_json: &str) -> PyResult<String> {
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e| ConfigError::new_err(format!("{path}: {e}")))?;
    let set: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(overrides_json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    for (key, v) in set {
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(ConfigError::new_err(format!(
                "{path}: `{key}`: a dotted key such as \"controller.k1\""
            )));
        }
        let mut item = doc.as_item_mut();
        for p in &parts[..parts.len() - 1] {
            if item.get(p).is_none_or(|t| !t.is_table_like()) {
                item[p] = toml_edit::table();
            }
            item = &mut item[p];
        }
        item[parts[parts.len() - 1]] = toml_edit::value(edit_value(&key, &v)?);
    }
    Ok(doc.to_string())
}

/// A JSON value as a TOML value (numbers, strings, booleans, arrays of them).
fn edit_value(key: &str, v: &serde_json::Value) -> PyResult<toml_edit::Value> {
    use serde_json::Value as J;
    Ok(match v {
        J::Bool(b) => (*b).into(),
        J::Number(n) if n.is_i64() => n.as_i64().unwrap_or_default().into(),
        J::Number(n) => n.as_f64().unwrap_or(f64::NAN).into(),
        J::String(s) => s.as_str().into(),
        J::Array(a) => {
            let mut arr = toml_edit::Array::new();
            for x in a {
                arr.push(edit_value(key, x)?);
            }
            toml_edit::Value::Array(arr)
        }
        _ => {
            return Err(ConfigError::new_err(format!(
                "`{key}` = {v}: a number, string, boolean or list of them"
            )))
        }
    })
}

/// A dict (as JSON) as the TOML text of a file.
#[pyfunction]
fn toml_of_json(json: &str) -> PyResult<String> {
    let v: serde_json::Value =
        serde_json::from_str(json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    toml::to_string(&v).map_err(|e| ConfigError::new_err(format!("not a TOML document: {e}")))
}

/// Parses and checks a scenario; returns its description (JSON: name, drones, duration,
/// text of `check`).
#[pyfunction]
fn describe(py: Python<'_>, text: &str, path: &str) -> PyResult<String> {
    let sc = py
        .allow_threads(|| Scenario::from_toml(text, Path::new(path)))
        .map_err(py_err)?;
    Ok(serde_json::json!({
        "name": sc.name,
        "drones": sc.initial.len(),
        "duration_s": sc.duration,
        "backend": sc.backend,
        "warnings": sc.warnings,
        "describe": sc.describe(),
    })
    .to_string())
}

/// Telemetry CSV text as columns.
fn columns(csv: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = csv.lines();
    let names: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(String::from)
        .collect();
    let mut cols = vec![Vec::new(); names.len()];
    for l in lines {
        for (c, x) in cols.iter_mut().zip(l.split(',')) {
            c.push(x.parse().unwrap_or(f64::NAN));
        }
    }
    (names, cols)
}

/// Flies a scenario as `swarmlight run` does (no files written): returns (metrics JSON,
/// telemetry columns, positions (samples, N, 3) or None, their times or None, backend
/// notice or None).
#[pyfunction]
#[pyo3(signature = (text, path, backend=None, duration=None, progress=true, keep_positions=false))]
#[allow(clippy::type_complexity)]
fn run<'py>(
    py: Python<'py>,
    text: &str,
    path: &str,
    backend: Option<&str>,
    duration: Option<f64>,
    progress: bool,
    keep_positions: bool,
) -> PyResult<(
    String,
    Bound<'py, PyDict>,
    Option<Bound<'py, PyArray3<f64>>>,
    Option<Bound<'py, PyArray1<f64>>>,
    Option<String>,
)> {
    // None: the file's `[sim] backend`, else `auto` (as the command line's `run`).
    let asked = backend.map(choice).transpose()?;
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(PyValueError::new_err(format!(
                "duration = {d}: must be a finite number of seconds > 0"
            )));
        }
    }
    let path = PathBuf::from(path);
    let result = py.allow_threads(|| -> Result<_, Stop> {
        let sc = Scenario::from_toml(text, &path)?;
        let choice =
            asked.unwrap_or(BackendChoice::parse(&sc.backend).unwrap_or(BackendChoice::Auto));
        let (mut be, notice) = sc.backend(choice)?;
        let opts = RunOptions {
            duration,
            progress,
            kinematics: false,
            sample_every: None,
        };
        let (out, tap) = fly_tapped(&sc, be.as_mut(), &opts, keep_positions, &mut |_| {})?;
        let n = sc.initial.len();
        Ok((out, tap, n, notice))
    });
    let (out, tap, n, notice) = result.map_err(stop_err)?;
    let metrics =
        serde_json::to_string(&out.metrics).map_err(|e| BackendError::new_err(e.to_string()))?;
    let (names, cols) = columns(&swarmlight::sim::telemetry::to_csv(&out.telemetry));
    let tel = PyDict::new(py);
    for (name, c) in names.into_iter().zip(cols) {
        tel.set_item(name, c.into_pyarray(py))?;
    }
    let (pos, times) = if keep_positions {
        let samples = tap.times.len();
        let arr = tap.positions.into_pyarray(py).reshape([samples, n, 3])?;
        (Some(arr), Some(tap.times.into_pyarray(py)))
    } else {
        (None, None)
    };
    Ok((metrics, tel, pos, times, notice))
}

/// The show source of a Python call: its text when given (a `Scenario`), else the file at
/// `path` (a show file, a `.skyc`, a CSV zip or folder).
fn source(text: Option<&str>, path: &Path) -> swarmlight::Result<swarmlight::show::open::Source> {
    match text {
        Some(t) => Ok(swarmlight::show::open::Source::text(t, path)),
        None => swarmlight::show::open::Source::read(path),
    }
}

/// The world flags of a Python call, from a JSON object of the CLI's flags (`wind`,
/// `wind_at`, `turbulence`, `position_error`, `site`, `keep_plan`).
fn world_flags(world: &str) -> PyResult<swarmlight::show::open::WorldFlags> {
    serde_json::from_str(world).map_err(|e| PyValueError::new_err(format!("world flags: {e}")))
}

/// Plans a show and checks the plan as `swarmlight validate` does (the same pipeline):
/// returns (plan summary, plan report) as JSON.
#[pyfunction]
#[pyo3(signature = (text, path, world="{}"))]
fn validate(
    py: Python<'_>,
    text: Option<&str>,
    path: &str,
    world: &str,
) -> PyResult<(String, String)> {
    let (path, flags) = (PathBuf::from(path), world_flags(world)?);
    let r = py.allow_threads(|| -> swarmlight::Result<_> {
        let c = swarmlight::show::pipeline::check(source(text, &path)?, &flags)?;
        Ok((summary(&c).to_string(), serde_json::to_string(&c.report)?))
    });
    r.map_err(py_err)
}

/// Plans, checks and flies a show as `swarmlight show` does (the same pipeline, no files
/// written): returns (plan summary, plan report, flight report, metrics, impacts) as JSON.
#[pyfunction]
#[pyo3(signature = (text, path, world="{}", backend="auto", progress=true))]
fn fly_show(
    py: Python<'_>,
    text: Option<&str>,
    path: &str,
    world: &str,
    backend: &str,
    progress: bool,
) -> PyResult<(String, String, String, String, String)> {
    let choice = choice(backend)?;
    let (path, flags) = (PathBuf::from(path), world_flags(world)?);
    let r = py.allow_threads(|| -> Result<_, Stop> {
        let c = swarmlight::show::pipeline::check(source(text, &path)?, &flags)?;
        let (mut be, _) = c.scenario.backend(choice)?;
        let mut tap = Tap::new(&c.scenario, false);
        let f = c.fly(be.as_mut(), progress, Some(&mut tap));
        if tap.stopped {
            return Err(Stop::Interrupted);
        }
        let f = f?;
        Ok((
            summary(&c).to_string(),
            json(&c.report)?,
            json(&f.report)?,
            json(&f.output.metrics)?,
            json(&f.impacts)?,
        ))
    });
    r.map_err(stop_err)
}

/// JSON of a record, as the crate's error.
fn json<T: serde::Serialize>(v: &T) -> Result<String, Stop> {
    serde_json::to_string(v).map_err(|e| Stop::Error(e.into()))
}

/// Runs the sweep file at `path` into `out` as `swarmlight sweep` does (manifest, run
/// folders, summary), `jobs` at a time: returns (every run's result, the summary points,
/// failed runs as (index, message)) as JSON.
#[pyfunction]
#[pyo3(signature = (path, out, jobs=None))]
fn sweep(py: Python<'_>, path: &str, out: &str, jobs: Option<usize>) -> PyResult<String> {
    let (path, out) = (PathBuf::from(path), PathBuf::from(out));
    let r = py.allow_threads(|| -> Result<_, Stop> {
        let sw = swarmlight::sweep::Sweep::from_file(&path)?;
        sw.write_manifest(&out)?;
        let cores = swarmlight::par::cores();
        let log = |_: &str| {};
        let rep = swarmlight::sweep::run::run_slice(
            &sw,
            &out,
            0..sw.runs(),
            jobs.unwrap_or(cores),
            &log,
        )?;
        let points = swarmlight::sweep::collect::collect(&out)?;
        let mut results = Vec::new();
        for i in 0..sw.runs() {
            let f = out.join(sw.entry(i).dir).join("result.json");
            if let Ok(t) = std::fs::read_to_string(&f) {
                let v: serde_json::Value =
                    serde_json::from_str(&t).map_err(|e| Stop::Error(e.into()))?;
                results.push(v);
            }
        }
        if interrupted() {
            return Err(Stop::Interrupted);
        }
        Ok(serde_json::json!({
            "results": results,
            "points": points,
            "failed": rep.failed,
        })
        .to_string())
    });
    r.map_err(stop_err)
}

/// The verdict over seeds, as `swarmlight show --seeds N` (the same pipeline): plans and
/// checks the show, then flies `seeds` seeds of its world (the show's seed and the next) on
/// `backend`, on the CPU `workers` at a time, on the GPU one at a time; returns (plan
/// summary, plan report, verdict) as JSON.
#[pyfunction]
#[pyo3(signature = (text, path, seeds, world="{}", backend="auto", workers=None))]
fn verdict(
    py: Python<'_>,
    text: Option<&str>,
    path: &str,
    seeds: usize,
    world: &str,
    backend: &str,
    workers: Option<usize>,
) -> PyResult<(String, String, String)> {
    if seeds == 0 {
        return Err(PyValueError::new_err("seeds = 0: fly at least one seed"));
    }
    choice(backend)?;
    let (path, flags) = (PathBuf::from(path), world_flags(world)?);
    let r = py.allow_threads(|| -> Result<_, Stop> {
        let c = swarmlight::show::pipeline::check(source(text, &path)?, &flags)?;
        let cores = swarmlight::par::cores();
        let v = c.verdict(seeds, workers.unwrap_or(cores), backend, 0, &|_| {})?;
        Ok((summary(&c).to_string(), json(&c.report)?, json(&v)?))
    });
    r.map_err(stop_err)
}

/// The wind envelope, as `swarmlight envelope` (the same pipeline): plans the show once for
/// its file's wind, flies the grid of `from_deg` (None: 8 directions) × speeds
/// `lo..=hi` by `step` at the reference height over up to `seeds` seeds a cell, keeping each
/// cell in `out/cells` (a rerun reads them back), and writes `envelope.json`, `.md`, `.png`
/// (and `site.png`) into `out`; returns `envelope.json`'s text.
#[pyfunction]
#[pyo3(signature = (text, path, out, seeds, speeds, from_deg=None, world="{}", backend="auto", workers=None))]
#[allow(clippy::too_many_arguments)]
fn envelope(
    py: Python<'_>,
    text: Option<&str>,
    path: &str,
    out: &str,
    seeds: usize,
    speeds: (f64, f64, f64),
    from_deg: Option<f64>,
    world: &str,
    backend: &str,
    workers: Option<usize>,
) -> PyResult<String> {
    choice(backend)?;
    let (path, out, flags) = (PathBuf::from(path), PathBuf::from(out), world_flags(world)?);
    let r = py.allow_threads(|| -> Result<_, Stop> {
        use swarmlight::show::envelope as env;
        let grid = env::Grid::new(from_deg, speeds.0, speeds.1, speeds.2, seeds)?;
        let c = env::prepare(source(text, &path)?, &flags)?;
        let _lock = swarmlight::lock::lock_dir(&out)?;
        let cores = swarmlight::par::cores();
        let dirs = 0..grid.from_deg.len();
        let (e, info, _) = env::run(
            &c,
            &grid,
            dirs,
            workers.unwrap_or(cores),
            backend,
            &out,
            &|_| {},
        )?;
        env::write(&e, info.picture.as_ref(), &out)?;
        if interrupted() {
            return Err(Stop::Interrupted);
        }
        json(&e)
    });
    r.map_err(stop_err)
}

/// What `validate` and `show` say of a plan.
fn summary(c: &swarmlight::show::pipeline::Checked) -> serde_json::Value {
    let (sh, plan) = (&c.show, &c.plan);
    serde_json::json!({
        "name": sh.name,
        "drones": plan.n,
        "duration_s": plan.duration_s,
        "scenes": plan.scenes.iter().map(|s| &s.name).collect::<Vec<_>>(),
        "site": sh.site.as_ref().map(|s| &s.name),
        "advice": c.advice,
        "warnings": c.scenario.warnings,
        "describe": swarmlight::show::describe(plan),
    })
}

/// Flies a scenario as `swarmlight run --frames` does, writing `out/frames/frame_00000.png`,
/// ... (and `preview.gif`); returns how many frames. Needs a GPU adapter (lavapipe works).
#[pyfunction]
#[pyo3(signature = (text, path, out, backend="auto", duration=None, fps=None, size=None, progress=true))]
#[allow(clippy::too_many_arguments)]
fn frames(
    py: Python<'_>,
    text: &str,
    path: &str,
    out: &str,
    backend: &str,
    duration: Option<f64>,
    fps: Option<f64>,
    size: Option<String>,
    progress: bool,
) -> PyResult<usize> {
    let choice = choice(backend)?;
    let (path, out) = (PathBuf::from(path), PathBuf::from(out));
    py.allow_threads(|| -> swarmlight::Result<usize> {
        let sc = Scenario::from_toml(text, &path)?;
        let look = swarmlight::look::Look::of_scenario(text, &path, &sc)?;
        let (mut be, _) = sc.backend(choice)?;
        let opts = RunOptions {
            duration,
            progress,
            kinematics: false,
            sample_every: None,
        };
        let f = look.frames(&sc, &out, fps, size.as_deref(), false)?;
        let (_, written) = swarmlight::look::fly(&sc, be.as_mut(), &opts, Some(f), &mut |_| {})?;
        Ok(written)
    })
    .map_err(py_err)
}

/// A PNG as an (H, W, 3) array of 8-bit sRGB.
#[pyfunction]
fn read_png<'py>(py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let img = image::open(path)
        .map_err(|e| ConfigError::new_err(format!("{path}: {e}")))?
        .to_rgb8();
    let (w, h) = (img.width() as usize, img.height() as usize);
    img.into_raw().into_pyarray(py).reshape([h, w, 3])
}

/// Runs `swarmlight compare` (PH, CB and DMPC on the seed's hexagon) into `out`: returns
/// `comparison.json`'s text.
#[pyfunction]
#[pyo3(signature = (out, quick=false, seeds=None, sizes=None))]
fn compare(
    py: Python<'_>,
    out: &str,
    quick: bool,
    seeds: Option<Vec<u64>>,
    sizes: Option<Vec<usize>>,
) -> PyResult<String> {
    let mut opts = if quick {
        swarmlight::compare::Options::quick()
    } else {
        swarmlight::compare::Options::full()
    };
    if let Some(s) = seeds {
        if s.is_empty() || s.contains(&opts.tuning_seed) {
            return Err(PyValueError::new_err(format!(
                "seeds = {s:?}: give one or more seeds other than the tuning seed {}",
                opts.tuning_seed
            )));
        }
        opts.seeds = s;
    }
    if let Some(n) = sizes {
        if n.is_empty() || n.iter().any(|&k| !(2..=100_000).contains(&k)) {
            return Err(PyValueError::new_err(format!(
                "sizes = {n:?}: give swarm sizes from 2 to 100000"
            )));
        }
        opts.scaling_sizes = n;
    }
    let out = PathBuf::from(out);
    py.allow_threads(|| -> swarmlight::Result<String> {
        swarmlight::compare::compare(&opts, &out, &mut |_| {})?;
        let p = out.join("comparison.json");
        std::fs::read_to_string(&p).map_err(|e| swarmlight::Error::io(&p, e))
    })
    .map_err(py_err)
}

/// The extension module.
#[pymodule]
fn _swarmlight(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SwarmlightError", m.py().get_type::<SwarmlightError>())?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("BackendError", m.py().get_type::<BackendError>())?;
    m.add("UnsafeShow", m.py().get_type::<UnsafeShow>())?;
    m.add_function(wrap_pyfunction!(with_overrides, m)?)?;
    m.add_function(wrap_pyfunction!(toml_of_json, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(fly_show, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(verdict, m)?)?;
    m.add_function(wrap_pyfunction!(envelope, m)?)?;
    m.add_function(wrap_pyfunction!(frames, m)?)?;
    m.add_function(wrap_pyfunction!(read_png, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
