//! The library's one error type: every variant says what went wrong and where.

use std::path::PathBuf;

/// Everything swarmlight can refuse or fail at. User input never panics; it ends here.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A scenario file is not valid TOML, or has an unknown key or a value of the wrong type.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The scenario file.
        path: PathBuf,
        /// 1-based line of the problem, when known.
        line: Option<usize>,
        /// The parser's message, naming the key.
        message: String,
    },
    /// A value is syntactically fine but outside what the simulator allows.
    #[error("{}{}: `{key}` {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        /// The scenario file (or `<scenario>` when built in code).
        path: PathBuf,
        /// 1-based line of the key, when known.
        line: Option<usize>,
        /// Dotted key, e.g. `vehicle.v_min`.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A communication graph that cannot be built (bad edge, too many edges, ...).
    #[error("graph: {0}")]
    Graph(String),
    /// The simulation produced a NaN or infinity.
    #[error("non-finite state of drone {drone} at t = {time_s:.3} s (the run diverged; check gains, limits and the time step)")]
    NonFinite {
        /// Index of the first drone found non-finite.
        drone: usize,
        /// Simulation time of the step that produced it, s.
        time_s: f64,
    },
    /// A backend could not be used (e.g. no GPU adapter).
    #[error("backend: {0}")]
    Backend(String),
    /// An external program a flag asks for (ffmpeg for `--video`) is missing or failed.
    #[error("{0}")]
    Tool(String),
    /// A show breaks a safety limit (the report says which, where and when).
    #[error("safety: {0}")]
    Safety(String),
    /// An output folder another process is writing into (`lock.rs`).
    #[error("{0}")]
    Busy(String),
    /// JSON serialisation of results failed.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
}

/// Result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// [`Error::Invalid`]: `key` at `line` (1-based, when known) of `path` is wrong, and
    /// `message` says what is allowed.
    pub fn invalid(
        path: impl Into<PathBuf>,
        line: Option<usize>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            path: path.into(),
            line,
            key: key.into(),
            message: message.into(),
        }
    }
}
