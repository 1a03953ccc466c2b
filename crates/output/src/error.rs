//! What can go wrong writing or reading dfacs's files, as one enum a caller
//! can match: a file that cannot be written, an output folder that cannot
//! be used (and why: locked by another run, holding another experiment's
//! results), an MCAP log or a figure that cannot be made or read.
//!
//! Messages name the output folder as the `out` setting the library
//! takes; the command line shows its own flags (`--out`, `--overwrite`).

use std::path::PathBuf;

pub use dfacs_geometry::{echoed, shown};

/// Any error's source, boxed (an `std::io::Error`, the mcap crate's,
/// plotters').
pub type Source = Box<dyn std::error::Error + Send + Sync + 'static>;

/// A run setting refused: the config field (`points`, `log_rate_hz`,
/// `realizations`: as the library's config structs name it, which the
/// command line shows as its flag), the value given (if one is to blame)
/// and what was expected. The experiments' and campaigns' errors carry it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}{}: {message}", value.as_ref().map(|v| format!(" {v}")).unwrap_or_default())]
pub struct Setting {
    /// The config field.
    pub field: &'static str,
    /// The value refused.
    pub value: Option<String>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl Setting {
    /// `field` = `value` refused: `message`.
    pub fn new(field: &'static str, value: impl ToString, message: impl Into<String>) -> Setting {
        Setting {
            field,
            value: Some(value.to_string()),
            message: message.into(),
        }
    }

    /// `field` refused as a whole (no one value to blame): `message`.
    pub fn field(field: &'static str, message: impl Into<String>) -> Setting {
        Setting {
            field,
            value: None,
            message: message.into(),
        }
    }
}

/// An error of this crate.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file could not be created, written or removed.
    #[error("cannot {action} {}", path.display())]
    Io {
        /// What was being done (`create`, `write`, `remove`).
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A finished file could not be renamed into place.
    #[error("cannot rename {} to {}", from.display(), to.display())]
    Rename {
        /// The `.partial` file.
        from: PathBuf,
        /// Its final name.
        to: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The output folder (`out`) cannot be created, written or locked.
    #[error("output folder {}: {what}", dir.display())]
    Folder {
        /// The folder.
        dir: PathBuf,
        /// What failed (`cannot create the directory`, ...).
        what: String,
        /// The I/O error, if any.
        #[source]
        source: Option<std::io::Error>,
    },
    /// Another dfacs run holds the output folder's lock.
    #[error(
        "output folder {}: another dfacs run ({owner}) is writing there: wait for it or choose \
         another folder",
        dir.display()
    )]
    Locked {
        /// The folder.
        dir: PathBuf,
        /// Who holds it (`process 123 on host`, or `starting`).
        owner: String,
    },
    /// The output folder holds another experiment's results (or a
    /// `summary.json` that is no experiment's) and `overwrite` is off.
    #[error("output folder {}: {}", dir.display(), foreign(holder.as_deref(), kind))]
    Foreign {
        /// The folder.
        dir: PathBuf,
        /// The experiment whose results it holds (`None`: not an
        /// experiment's `summary.json`).
        holder: Option<String>,
        /// The run that was to write there.
        kind: String,
    },
    /// An MCAP log that cannot be written, or read as a dfacs log.
    #[error("{message}")]
    Log {
        /// What failed, naming the file (and topic or field).
        message: String,
        /// The underlying error, if any.
        #[source]
        source: Option<Source>,
    },
    /// A figure that cannot be drawn or written.
    #[error("{message}")]
    Plot {
        /// What failed, naming the file.
        message: String,
        /// The underlying error, if any.
        #[source]
        source: Option<Source>,
    },
    /// A document that cannot be serialised as JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A value no format of this crate can hold (a JSON document that is
    /// not an object, a step record of the wrong width).
    #[error("{0}")]
    Invalid(String),
}

/// Why a folder is someone else's, for [`OutputError::Foreign`].
fn foreign(holder: Option<&str>, kind: &str) -> String {
    match holder {
        Some(o) => format!(
            "the folder holds the results of `{o}`: expected an empty folder or one of `{kind}` \
             (with `overwrite`, the files dfacs wrote there are removed first)"
        ),
        None => format!(
            "the folder holds a summary.json that is not an experiment's: expected an empty \
             folder or one of `{kind}` (or `overwrite`)"
        ),
    }
}

impl OutputError {
    /// An MCAP error without a source.
    pub fn log(message: impl Into<String>) -> OutputError {
        OutputError::Log {
            message: message.into(),
            source: None,
        }
    }

    /// A plotting error without a source.
    pub fn plot(message: impl Into<String>) -> OutputError {
        OutputError::Plot {
            message: message.into(),
            source: None,
        }
    }
}

/// A drawing error of plotters, as a plotting error (the figure's path is
/// added where it is written).
impl From<plotters::drawing::DrawingAreaErrorKind<std::io::Error>> for OutputError {
    fn from(e: plotters::drawing::DrawingAreaErrorKind<std::io::Error>) -> OutputError {
        OutputError::Plot {
            message: "drawing failed".to_string(),
            source: Some(Box::new(e)),
        }
    }
}

/// `e` and its sources, `outer: inner: ...` (as `anyhow` shows an error
/// with `{:#}`): the one-line text of a failed realisation or map point.
pub fn full_message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// This crate's results.
pub type Result<T, E = OutputError> = std::result::Result<T, E>;

/// Turns another library's error into an [`OutputError`] that says what
/// was being done (`with_context` for this crate's enum).
pub(crate) trait Context<T> {
    /// As an MCAP error with `message`.
    fn or_log(self, message: impl FnOnce() -> String) -> Result<T>;
    /// As a plotting error with `message`.
    fn or_plot(self, message: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn or_log(self, message: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| OutputError::Log {
            message: message(),
            source: Some(Box::new(e)),
        })
    }

    fn or_plot(self, message: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| OutputError::Plot {
            message: message(),
            source: Some(Box::new(e)),
        })
    }
}
