//! Writers of dfacs runs, usable without the `dfacs` binary.
//!
//! This crate owns every file format dfacs writes:
//!
//! - [`mcap`]: the MCAP step log (seven protobuf topics per step, the
//!   scenario attached, a `dfacs` metadata record) and its generic reader
//!   ([`mcap::read_field`], [`mcap::read_topic`], [`mcap::read_metadata`]);
//! - [`foxglove`]: the Foxglove layout written next to the logs;
//! - [`plot`]: SVG figures (log-log ASDs, linear time series, heat maps), the same
//!   bytes for the same input;
//! - [`files`]: whole-or-absent writes (`<path>.partial`, then a rename)
//!   and output-directory checks;
//! - [`json`]: JSON documents laid out one key per line;
//! - [`csv`]: CSV column names numpy and pandas read as identifiers.
//!
//! Every writer either leaves a complete file under its final name or
//! none: a reader never sees half a file. Every error is an
//! [`OutputError`].

#![warn(missing_docs)]

pub mod csv;
pub mod error;
pub mod files;
pub mod foxglove;
pub mod json;
pub mod mcap;
pub mod plot;

pub use csv::column_name;
pub use error::OutputError;
pub use files::{
    check_owner, open_run_dir, partial_path, prepare_out_dir, record_output, write_whole, RunDir,
    FILES_LIST,
};
