//! The paper's claims as library code: a claim's checks, each a figure
//! compared with a typed threshold, its premises and its verdict; and every
//! threshold of the claims, named once.
//!
//! | item | owns |
//! | --- | --- |
//! | [`Claim`], [`Premise`], [`Verdict`] | a claim's figures, checks, premises and verdict |
//! | [`Check`], [`Threshold`], [`State`] | one check: its text, the figure compared, the threshold, pass / fail / undecided |
//! | [`VISIBLE`], [`GONE`], [`SIGNIFICANT`], ... | every threshold, named once |
//!
//! A check fails on a NaN figure (missing data never passes).

#![warn(missing_docs)]

mod check;
mod claim;
mod thresholds;

pub use check::{Check, State, Threshold};
pub use claim::{Claim, Premise, Verdict};
pub use thresholds::*;
