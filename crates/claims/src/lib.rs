//! The paper's claims E1-E8 as library code: what each experiment's typed
//! report must show, checked against named thresholds, with a verdict; and
//! `dfacs reproduce`, which runs every experiment and two campaigns and
//! writes the claims into `report.md`, `report.html` and `summary.json`.
//! The `dfacs` facade re-exports this crate as `dfacs::reproduce`.
//!
//! | item | owns |
//! | --- | --- |
//! | [`e1`] ... [`e8`] | one claim per experiment, from its report (E1 and E2 with their premise shares, E7 with its campaign) |
//! | [`Claim`], [`Premise`], [`Verdict`] | a claim's figures, checks, premises and verdict |
//! | [`Check`], [`Threshold`], [`State`] | one check: its text, the figure compared, the threshold, pass / fail / undecided |
//! | [`VISIBLE`], [`GONE`], [`SIGNIFICANT`], ... | every threshold, named once (the physics tests assert with them too) |
//! | [`run`], [`ReproduceConfig`], [`Logs`], [`Reports`], [`Premises`], [`claims`] | the reproduce run: experiments, campaigns, premises, then the claims and the folder's files |
//!
//! A check fails on a NaN figure (missing data never passes). A verdict is
//! [`Verdict::Holds`] when every decided check passes, [`Verdict::Partly`]
//! when some do, [`Verdict::DoesNotHold`] when none does,
//! [`Verdict::Inconclusive`] when none is decided (a check is left
//! undecided when the run cannot resolve what it tests, e.g. a line below
//! the noise), and [`Verdict::PremiseNotMet`] when every failed check rests
//! on a premise of the paper that the scenario does not meet (E1's and
//! E2's floors need S/C jitter to set the suspension commands, E5's factors
//! a jitter the thrust noise can reach: [`dfacs_experiments::premise`]), so
//! a regime the paper assumed is kept apart from a disagreement.
//!
//! The report's text (`report.md`, `report.html`) is rendered by the
//! templates in `templates/` from the typed claims; `summary.json` lists
//! every check with its figure, threshold and state. `--quick`
//! ([`ReproduceConfig::quick`]) shortens every run (for tests and a first
//! look; the figures are then noisier and the verdicts indicative).
//!
//! E8's claim from its report, in memory (nothing written):
//!
//! ```
//! use dfacs_claims::{e8, State, Threshold, Verdict, E8_REBUILT};
//! use dfacs_experiments::{opening_angle, RunConfig};
//! use dfacs_scenario::Scenario;
//!
//! # fn main() -> anyhow::Result<()> {
//! let claim = e8(&opening_angle::run(&Scenario::nominal(), &RunConfig::default())?);
//! // The scheme rebuilt for the plant's true angle isolates to rounding.
//! let rebuilt = &claim.checks[3];
//! assert_eq!(rebuilt.threshold(), Threshold::AtMost(E8_REBUILT));
//! assert_eq!(rebuilt.state(), State::Pass);
//! // N_x1's 3.2 % at +/-1 deg is above the paper's "about 2 % at most".
//! assert_eq!(claim.verdict(), Verdict::Partly);
//! # Ok(())
//! # }
//! ```

#![warn(missing_docs)]

mod check;
mod claim;
pub mod error;
mod paper;
mod report;
mod reproduce;
mod thresholds;

pub use check::{Check, State, Threshold};
pub use claim::{Claim, Premise, Verdict};
pub use error::ClaimsError;
pub use paper::{e1, e2, e3, e4, e5, e6, e7, e8};
pub use reproduce::{claims, default_out, run, Logs, Premises, Reports, ReproduceConfig};
pub use thresholds::*;
