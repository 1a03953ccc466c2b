//! What can go wrong reproducing the paper: an experiment's, a campaign's
//! or the files' error (with the step it happened in), a scenario
//! `reproduce` cannot take, a report that cannot be rendered.

use dfacs_experiments::ExperimentError;
use dfacs_montecarlo::MonteCarloError;
use dfacs_output::OutputError;
use dfacs_scenario::ScenarioError;

/// An error of `reproduce` or of its report.
#[derive(Debug, thiserror::Error)]
pub enum ClaimsError {
    /// The scenario: refused, or one reproduce cannot take (one with its
    /// own `[montecarlo]` section).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// An experiment or the premises' budgets.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// One of the report's campaigns.
    #[error(transparent)]
    MonteCarlo(#[from] MonteCarloError),
    /// A file or the output folder.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A refused setting of the run (`out`: a folder holding another
    /// scenario's report).
    #[error(transparent)]
    Setting(#[from] dfacs_output::error::Setting),
    /// The report's template.
    #[error(transparent)]
    Template(#[from] minijinja::Error),
    /// A file of the report's folder that cannot be read (a figure).
    #[error("{what} {}", path.display())]
    Io {
        /// What was being done (`reading`, `listing`).
        what: &'static str,
        /// The file or folder.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A failure inside one step of the run (`E1 force-injection`, `the
    /// report's campaign`), with the step's name.
    #[error("{step}")]
    Step {
        /// The step.
        step: String,
        /// Its error.
        #[source]
        source: Box<ClaimsError>,
    },
    /// Something that cannot happen unless the code is wrong.
    #[error("internal: {0}")]
    Internal(String),
}

/// This crate's results.
pub type Result<T, E = ClaimsError> = std::result::Result<T, E>;

/// Names the step an error happened in.
pub(crate) trait InStep<T> {
    /// The error, inside `step`.
    fn in_step(self, step: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: Into<ClaimsError>> InStep<T> for std::result::Result<T, E> {
    fn in_step(self, step: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| ClaimsError::Step {
            step: step(),
            source: Box::new(e.into()),
        })
    }
}
