//! dfacs: Monte Carlo studies of spacecraft jitter and actuation cross-talk
//! in the LISA drag-free and attitude control system, as a library.
//!
//! This facade re-exports the workspace's crates under one name, so a
//! Rust user depends on `dfacs` alone (this package, `crates/dfacs`) and
//! does from code everything the `dfacs` binary does:
//!
//! | module | crate | owns |
//! | --- | --- | --- |
//! | [`geometry`] | `dfacs-geometry` | frames, lever arms, the control schemes, the estimator |
//! | [`scenario`] | `dfacs-scenario` | scenario files: TOML, validation, overrides, campaigns |
//! | [`dynamics`] | `dfacs-dynamics` | the closed loop: plant, controllers, discretisation, stepping, frequency response |
//! | [`noise`] | `dfacs-noise` | coloured noise, random streams, spectral estimation |
//! | [`output`] | `dfacs-output` | MCAP logs, SVG plots, CSV/JSON, whole-or-absent files |
//! | [`experiments`] | `dfacs-experiments` | the paper's experiments E1-E8 and the noise budget |
//! | [`montecarlo`] | `dfacs-montecarlo` | campaigns: dispersions, works, shards, merge, resume |
//! | [`reproduce`] | `dfacs-claims` | the paper's claims E1-E8: checks, named thresholds, verdicts; `reproduce::run` and its reports |
//!
//! The binary is the repository's root package, `dfacs-cli` (`src/main.rs`,
//! `src/cli/`: flags onto these calls); this package builds none of its
//! command-line crates (clap, indicatif, ctrlc).
//!
//! ```no_run
//! use dfacs::experiments::{force_injection, RunConfig, Silent};
//! use dfacs::scenario::{Override, Scenario};
//!
//! # fn main() -> anyhow::Result<()> {
//! // E1 on the nominal scenario at a 62-deg opening angle, 1000 s.
//! let scenario = Scenario::nominal().with_overrides(&[
//!     Override::new("geometry.opening_angle_deg", 62.0).by("opening angle"),
//!     Override::new("experiments.force_injection.duration_s", 1000.0).by("duration"),
//! ])?;
//! force_injection::EXPERIMENT.run(&scenario, &RunConfig::new("out/e1"), &Silent)?;
//! # Ok(()) }
//! ```

pub use dfacs_claims as reproduce;
pub use dfacs_dynamics as dynamics;
pub use dfacs_experiments as experiments;
pub use dfacs_geometry as geometry;
pub use dfacs_montecarlo as montecarlo;
pub use dfacs_noise as noise;
pub use dfacs_output as output;
pub use dfacs_scenario as scenario;
