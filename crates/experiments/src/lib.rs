//! The paper's experiments on a dfacs scenario, as library calls.
//!
//! | | module | what it runs |
//! | --- | --- | --- |
//! | E1 | [`force_injection`] | sines of force on the S/C; the suspension commands of every scheme |
//! | E2 | [`torque_injection`] | sines of torque on the S/C |
//! | E3 | [`guidance`] | attitude-guidance sines: the TMs must still follow |
//! | E4 | [`control_performance`] | TM-to-S/C jitter of the simple and optimal schemes |
//! | E5 | [`jitter_requirement`] | S/C jitter against the requirement, exact budget and time domain |
//! | E6 | [`crosstalk`] | actuation cross-talk into the TM x axes, open and closed loop |
//! | E7 | [`estimator_run`] | the differential-acceleration estimator on a 0.1 pN sine |
//! | E8 | [`opening_angle`] | the 60-deg optimal scheme on plants at other opening angles |
//! | | [`budget`] | the exact noise budget of any closed-loop output |
//! | | [`premise`] | the regime a claim rests on: the thrust share of an output in a band |
//! | | [`regime`] | where isolation pays: a map over S/C mass and loop crossover |
//! | | [`identify`] | system identification: the Cramer-Rao bounds of an injection design |
//!
//! Every experiment takes a validated [`Scenario`](dfacs_scenario::Scenario)
//! (the run length, seed, sines and geometry are the scenario's: change
//! them with `Scenario::with_overrides`, so the files record the run that
//! happened), a [`RunConfig`] (output directory, schemes, threads, log
//! rate, a [`Cancel`] token) and an [`Observer`] that hears its progress,
//! and returns its typed report (`summary.json` is the report's
//! serialisation). With `config.out` it also writes its files there
//! through `dfacs-output`: MCAP logs, `asd.csv`, `summary.json`, SVG
//! figures; without (`RunConfig::default()`) it writes nothing, so a study
//! can loop over many scenarios without touching the disk, and the report
//! is the same bits either way (`tests/memory.rs`). The noise streams
//! depend only on (seed, channel), so the results are the same bytes for
//! any thread count. [`budget::compute`] and [`regime::run`] without `out`
//! are the frequency-domain analogues.
//!
//! E1 on the nominal scenario, then a physical fact read off its report:
//!
//! ```
//! use dfacs_experiments::{force_injection, Axis, Output, RunConfig, Silent};
//! use dfacs_geometry::SchemeKind;
//! use dfacs_scenario::{Override, Scenario};
//!
//! # fn main() -> anyhow::Result<()> {
//! // 1000 s analysed (the scenario says 20 000 s): an edit of the scenario,
//! // so the logs and summary.json record it.
//! let scenario = Scenario::nominal().with_overrides(&[Override::new(
//!     "experiments.force_injection.duration_s",
//!     1000.0,
//! )])?;
//! let out = std::env::temp_dir().join(format!("dfacs-doc-e1-{}", std::process::id()));
//! let config = RunConfig {
//!     schemes: Some(vec![SchemeKind::Simple, SchemeKind::Optimal]),
//!     ..RunConfig::new(&out)
//! };
//! let report = force_injection::EXPERIMENT.run(&scenario, &config, &Silent)?;
//!
//! // The simple scheme's F_y1 responds to the S/C force along Y; the
//! // optimal scheme's exact response is rounding next to it. The report is
//! // keyed by types: a misspelt scheme, output or axis does not compile.
//! let exact = |scheme: SchemeKind| {
//!     let line = report.output(scheme, Output::F_y1).and_then(|o| o.line(Axis::Y));
//!     line.expect("F_y1 is analysed").analytic_amplitude
//! };
//! assert!(exact(SchemeKind::Simple) > 1e-14); // N, from a 1 uN force on 2000 kg
//! assert!(exact(SchemeKind::Optimal) < 1e-9 * exact(SchemeKind::Simple));
//! assert_eq!(report.scenario.overrides.len(), 1);
//! assert!(out.join("optimal.mcap").exists() && out.join("summary.json").exists());
//! # std::fs::remove_dir_all(&out).ok();
//! # Ok(())
//! # }
//! ```

#![warn(missing_docs)]

pub mod budget;
pub mod control_performance;
pub mod crosstalk;
pub mod error;
pub mod estimator_run;
pub mod force_injection;
pub mod guidance;
pub mod identify;
pub mod ids;
pub mod injection;
pub mod jitter_requirement;
pub mod log;
pub mod opening_angle;
pub mod premise;
pub mod record;
pub mod regime;
pub mod run;
pub mod torque_injection;

pub use error::{full_message, ExperimentError, Result};
pub use ids::{Axis, Output};
pub use injection::{
    settle_steps, AsdTable, Experiment, Injection, LineReport, OutputReport, RunStatus,
    SchemeReport, SineReport, Spec, WelchRecord, SUSPENSION_OUTPUTS,
};
pub use record::{summary_json, ScenarioRecord};
pub use run::{step_in_chunks, Cancel, Observer, RunConfig, Silent};
