//! What can go wrong running an experiment, as one enum a caller can
//! match: a run setting refused (naming the field of [`RunConfig`](crate::RunConfig),
//! [`BudgetConfig`](crate::budget::BudgetConfig) or
//! [`RegimeConfig`](crate::regime::RegimeConfig) and what was expected),
//! the scenario, the loop, the noise or the files refusing, a run that
//! would not fit in memory, a cancelled run, a run that cannot be analysed.
//!
//! Messages name settings by their field (`points`, `log_rate_hz`); the
//! command line shows its own flags (`--points`, `--log-rate-hz`).

use dfacs_dynamics::DynamicsError;
use dfacs_geometry::GeometryError;
use dfacs_noise::NoiseError;
use dfacs_output::error::Setting;
use dfacs_output::OutputError;
use dfacs_scenario::ScenarioError;

/// An error of an experiment, the budget or the regime map.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A run setting refused, naming the config field (`schemes`,
    /// `points`, `threads`, `log_rate_hz`, `freq_min_hz`).
    #[error(transparent)]
    Setting(#[from] Setting),
    /// The scenario: refused by its validation, or it cannot run this
    /// experiment (a run too short for its line), naming the key.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The closed loop: not buildable, unstable (with its worst
    /// eigenvalue), or a run that stopped on a non-finite output.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A noise generator or a spectral estimate.
    #[error(transparent)]
    Noise(#[from] NoiseError),
    /// The geometry.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A file or the output folder.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The run's series would not fit in memory.
    #[error(
        "{what} would need {:.1} GB in memory, {:.1} GB are available: expected a shorter run",
        needed_bytes / 1e9,
        available_bytes / 1e9
    )]
    Memory {
        /// The run (`force-injection: a 1e9 s run`).
        what: String,
        /// What it would need.
        needed_bytes: f64,
        /// What the machine has free.
        available_bytes: f64,
    },
    /// The run was cancelled: what the files (if any) hold.
    #[error("{0}")]
    Interrupted(String),
    /// What the run produced cannot be analysed as asked (too few samples
    /// for a spectrum, a log whose times do not advance, ...).
    #[error("{0}")]
    Analysis(String),
    /// The worker threads could not be started.
    #[error("cannot start the worker threads: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    /// A report that cannot be serialised.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Another error, with what was being done.
    #[error("{message}")]
    Context {
        /// What was being done (`writing simple.mcap`).
        message: String,
        /// Why it failed.
        #[source]
        source: Box<ExperimentError>,
    },
}

impl ExperimentError {
    /// A refused setting `field` = `value`: `message`.
    pub fn setting(field: &'static str, value: impl ToString, message: impl Into<String>) -> Self {
        Setting::new(field, value, message).into()
    }

    /// Whether this is (or wraps) a cancelled run.
    pub fn is_interrupted(&self) -> bool {
        match self {
            ExperimentError::Interrupted(_) => true,
            ExperimentError::Context { source, .. } => source.is_interrupted(),
            _ => false,
        }
    }
}

pub use dfacs_output::error::full_message;

/// This crate's results.
pub type Result<T, E = ExperimentError> = std::result::Result<T, E>;

/// Adds what was being done to an error (this crate's `with_context`).
pub trait Context<T> {
    /// The error wrapped with `message`.
    fn context(self, message: impl Into<String>) -> Result<T>;
    /// The error wrapped with `message()`, made only on failure.
    fn with_context(self, message: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: Into<ExperimentError>> Context<T> for std::result::Result<T, E> {
    fn context(self, message: impl Into<String>) -> Result<T> {
        self.map_err(|e| ExperimentError::Context {
            message: message.into(),
            source: Box::new(e.into()),
        })
    }

    fn with_context(self, message: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| ExperimentError::Context {
            message: message(),
            source: Box::new(e.into()),
        })
    }
}
