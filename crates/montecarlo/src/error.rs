//! What can go wrong running, resuming or merging a campaign, as one enum
//! a caller can match: a campaign setting refused (naming the field of
//! [`CampaignConfig`](crate::CampaignConfig) and what was expected), the
//! scenario or its `[montecarlo]` section refused (naming the key), a
//! campaign folder that is damaged or another campaign's, an interrupted
//! campaign, a merge that lacks realisations, or an experiment's, the loop's or the files' error.
//!
//! Messages name settings by their field (`realizations`, `resume`); the
//! command line shows its own flags (`--realizations`, `--resume`).

use dfacs_dynamics::DynamicsError;
use dfacs_experiments::ExperimentError;
use dfacs_noise::NoiseError;
use dfacs_output::error::Setting;
use dfacs_output::OutputError;
use dfacs_scenario::ScenarioError;

/// An error of a campaign.
#[derive(Debug, thiserror::Error)]
pub enum MonteCarloError {
    /// A campaign setting refused, naming the field of
    /// [`CampaignConfig`](crate::CampaignConfig) (`realizations`, `shard`,
    /// `resume`, `out`, `only`).
    #[error(transparent)]
    Setting(#[from] Setting),
    /// The scenario or its `[montecarlo]` section refused, naming the key.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A campaign folder's files that cannot be read back as a campaign:
    /// damaged (a checksum that does not match), incomplete, or written by
    /// another campaign.
    #[error("{0}")]
    Records(String),
    /// The campaign was stopped: what its files hold and how to go on.
    #[error("{0}")]
    Interrupted(String),
    /// A merge that lacks realisations: which shards and indices, and how
    /// to go on (nothing was written).
    #[error("{0}")]
    Incomplete(String),
    /// An experiment's error (the works run its code).
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// The closed loop.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A noise generator or a spectral estimate.
    #[error(transparent)]
    Noise(#[from] NoiseError),
    /// A file or the output folder.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A campaign file that cannot be (de)serialised.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Another error, with what was being done.
    #[error("{message}")]
    Context {
        /// What was being done (`cannot read campaign.json`).
        message: String,
        /// Why it failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
}

/// The geometry's errors reach a campaign through the loop it builds.
impl From<dfacs_geometry::GeometryError> for MonteCarloError {
    fn from(e: dfacs_geometry::GeometryError) -> Self {
        MonteCarloError::Experiment(e.into())
    }
}

/// This crate's results.
pub type Result<T, E = MonteCarloError> = std::result::Result<T, E>;

/// Adds what was being done to an error (this crate's `with_context`).
pub trait Context<T> {
    /// The error wrapped with `message`.
    fn context(self, message: impl Into<String>) -> Result<T>;
    /// The error wrapped with `message()`, made only on failure.
    fn with_context(self, message: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn context(self, message: impl Into<String>) -> Result<T> {
        self.map_err(|e| MonteCarloError::Context {
            message: message.into(),
            source: Box::new(e),
        })
    }

    fn with_context(self, message: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| MonteCarloError::Context {
            message: message(),
            source: Box::new(e),
        })
    }
}
