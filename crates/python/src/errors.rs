//! The boundary between the library's errors and Python's exceptions.
//!
//! Every call runs its Rust work through [`run`]: the GIL released, panics
//! caught, and a failure turned into one of the exceptions of
//! `dfacs/_errors.py` (`dfacs.Error` and its subclasses) with the fields
//! of the Rust error as attributes. No panic and no bare Rust error reaches
//! Python any other way.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use dfacs::dynamics::DynamicsError;
use dfacs::experiments::ExperimentError;
use dfacs::montecarlo::MonteCarloError;
use dfacs::scenario::{ErrorKind, ScenarioError};
use pyo3::prelude::*;
use pyo3::types::PyComplex;

/// What a call into the library can fail with.
#[derive(Debug)]
pub enum Failure {
    /// A scenario refused (read, parsed, edited or validated).
    Scenario(ScenarioError),
    /// The closed loop: unstable, or a signal it does not have.
    Dynamics(DynamicsError),
    /// An experiment or the budget.
    Experiment(ExperimentError),
    /// A Monte Carlo campaign.
    Campaign(MonteCarloError),
    /// An argument of a call refused: the argument, its value, what was expected.
    Setting {
        /// The argument's name (`freq_hz`, `scheme`, `points`).
        field: String,
        /// The refused value, as shown.
        value: Option<String>,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A panic inside the library (a bug): its message.
    Panic(String),
}

impl From<ScenarioError> for Failure {
    fn from(e: ScenarioError) -> Self {
        Failure::Scenario(e)
    }
}

impl From<DynamicsError> for Failure {
    fn from(e: DynamicsError) -> Self {
        Failure::Dynamics(e)
    }
}

impl From<ExperimentError> for Failure {
    fn from(e: ExperimentError) -> Self {
        Failure::Experiment(e)
    }
}

impl From<MonteCarloError> for Failure {
    fn from(e: MonteCarloError) -> Self {
        Failure::Campaign(e)
    }
}

impl Failure {
    /// An argument `field` = `value` refused: `message`.
    pub fn setting(field: &str, value: impl ToString, message: impl Into<String>) -> Failure {
        Failure::Setting {
            field: field.to_string(),
            value: Some(value.to_string()),
            message: message.into(),
        }
    }
}

/// Runs `work` with the GIL released (other Python threads run meanwhile),
/// a panic caught and reported as `dfacs.Error`, a failure raised as its
/// exception.
pub fn run<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> Result<T, Failure> + Send,
) -> PyResult<T> {
    let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(work)));
    match outcome {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(failure)) => Err(raise(py, failure)),
        Err(payload) => Err(raise(py, Failure::Panic(panic_text(&*payload)))),
    }
}

/// As [`run`], for work that stops when `cancel` is set (a campaign): the
/// work runs on a thread of its own while this one waits with the GIL
/// released, looking at Python's signals every 50 ms; Ctrl-C (or any
/// signal handler that raises) sets `cancel`, waits for the work to stop
/// at its next unit, and raises what the handler raised (KeyboardInterrupt).
pub fn run_interruptible<T: Send>(
    py: Python<'_>,
    cancel: &dfacs::experiments::Cancel,
    work: impl FnOnce() -> Result<T, Failure> + Send,
) -> PyResult<T> {
    run_watched(py, cancel, None, work)
}

/// Progress of a long call: its observer (on the library's worker threads)
/// counts units (steps, realisations) per task; the waiting Python thread
/// reads the sums ([`run_watched`]).
#[derive(Default)]
pub struct Progress {
    /// `(task, done, total)`, in the order the tasks started.
    tasks: Mutex<Vec<(String, u64, u64)>>,
}

impl Progress {
    /// Units done and in all over the tasks started so far.
    pub fn counts(&self) -> (u64, u64) {
        let tasks = self.tasks.lock().unwrap_or_else(|e| e.into_inner());
        tasks
            .iter()
            .fold((0, 0), |(d, t), (_, done, total)| (d + done, t + total))
    }
}

impl dfacs::experiments::Observer for Progress {
    fn started(&self, task: &str, total: u64) {
        let mut tasks = self.tasks.lock().unwrap_or_else(|e| e.into_inner());
        tasks.push((task.to_string(), 0, total));
    }

    fn advanced(&self, task: &str, done: u64) {
        let mut tasks = self.tasks.lock().unwrap_or_else(|e| e.into_inner());
        // The latest task of that name (a name may run twice in turn).
        if let Some(t) = tasks.iter_mut().rev().find(|t| t.0 == task) {
            t.1 = done.min(t.2);
        }
    }
}

/// Least time between two calls of a progress callback.
const PROGRESS_EVERY: Duration = Duration::from_millis(250);

/// As [`run_interruptible`], and with `watch = (callback, progress)` the
/// callback `callback(done, total)` is called from this (the Python)
/// thread when the counts changed, at most every [`PROGRESS_EVERY`], and
/// once at the end of a work that succeeded; an exception it raises stops
/// the work as Ctrl-C does and is raised.
pub fn run_watched<T: Send>(
    py: Python<'_>,
    cancel: &dfacs::experiments::Cancel,
    watch: Option<(&Bound<'_, PyAny>, &Progress)>,
    work: impl FnOnce() -> Result<T, Failure> + Send,
) -> PyResult<T> {
    let mut interrupted: Option<PyErr> = None;
    let mut reported: Option<(u64, u64)> = None;
    let mut last_call = Instant::now();
    let mut report = |interrupted: &mut Option<PyErr>, last: bool| {
        let Some((callback, progress)) = watch else {
            return;
        };
        let counts = progress.counts();
        if interrupted.is_some()
            || reported == Some(counts)
            || (!last && last_call.elapsed() < PROGRESS_EVERY)
        {
            return;
        }
        reported = Some(counts);
        last_call = Instant::now();
        if let Err(e) = callback.call1(counts) {
            cancel.cancel();
            *interrupted = Some(e);
        }
    };
    let outcome = std::thread::scope(|scope| {
        let worker = scope.spawn(|| catch_unwind(AssertUnwindSafe(work)));
        loop {
            py.detach(|| {
                let start = Instant::now();
                while !worker.is_finished() && start.elapsed() < Duration::from_millis(50) {
                    std::thread::sleep(Duration::from_millis(2));
                }
            });
            if worker.is_finished() {
                break;
            }
            if interrupted.is_none() {
                if let Err(e) = py.check_signals() {
                    cancel.cancel();
                    interrupted = Some(e);
                }
            }
            report(&mut interrupted, false);
        }
        py.detach(|| worker.join())
    });
    if interrupted.is_none() && matches!(outcome, Ok(Ok(Ok(_)))) {
        report(&mut interrupted, true);
    }
    if let Some(e) = interrupted {
        return Err(e);
    }
    match outcome {
        Ok(Ok(Ok(value))) => Ok(value),
        Ok(Ok(Err(failure))) => Err(raise(py, failure)),
        Ok(Err(payload)) | Err(payload) => Err(raise(py, Failure::Panic(panic_text(&*payload)))),
    }
}

/// The message of a caught panic.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// `failure` raised with the GIL held (for checks made before any work).
pub fn fail<T>(py: Python<'_>, failure: Failure) -> PyResult<T> {
    Err(raise(py, failure))
}

/// The snake-case name of a scenario error's kind (`out_of_range`), the
/// `kind` attribute of `dfacs.ScenarioError`.
fn kind_name(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::Io => "io",
        ErrorKind::Syntax => "syntax",
        ErrorKind::UnknownKey => "unknown_key",
        ErrorKind::MissingKey => "missing_key",
        ErrorKind::WrongType => "wrong_type",
        ErrorKind::OutOfRange => "out_of_range",
        ErrorKind::Inconsistent => "inconsistent",
        ErrorKind::InvalidPath => "invalid_path",
    }
}

/// An instance of `dfacs._errors.<class>` with `message`, its attributes set.
fn exception(
    py: Python<'_>,
    class: &str,
    message: String,
    attributes: &[(&str, Bound<'_, PyAny>)],
) -> PyResult<PyErr> {
    let module = py.import("dfacs._errors")?;
    let instance = module.getattr(class)?.call1((message,))?;
    for (name, value) in attributes {
        instance.setattr(*name, value)?;
    }
    Ok(PyErr::from_value(instance))
}

fn scenario_exception(py: Python<'_>, e: &ScenarioError, message: String) -> PyResult<PyErr> {
    // `message` is what is wrong and what was expected: the text from
    // "expected" on where it says so, else all of it.
    let expected = e
        .message
        .find("expected")
        .map_or(e.message.as_str(), |at| &e.message[at..]);
    exception(
        py,
        "ScenarioError",
        message,
        &[
            ("kind", kind_name(e.kind).into_pyobject(py)?.into_any()),
            ("file", e.file.clone().into_pyobject(py)?.into_any()),
            ("key", e.key.clone().into_pyobject(py)?.into_any()),
            ("value", e.value.clone().into_pyobject(py)?.into_any()),
            ("line", e.line.into_pyobject(py)?.into_any()),
            ("origin", e.origin.clone().into_pyobject(py)?.into_any()),
            ("expected", expected.into_pyobject(py)?.into_any()),
        ],
    )
}

fn dynamics_exception(py: Python<'_>, e: &DynamicsError, message: String) -> PyResult<PyErr> {
    match e {
        DynamicsError::Unstable {
            magnitude,
            freq_hz,
            group,
            scheme,
            eigenvalue,
        } => exception(
            py,
            "UnstableLoopError",
            message,
            &[
                (
                    "eigenvalue",
                    PyComplex::from_doubles(py, eigenvalue.re, eigenvalue.im).into_any(),
                ),
                ("magnitude", magnitude.into_pyobject(py)?.into_any()),
                ("freq_hz", freq_hz.into_pyobject(py)?.into_any()),
                ("group", group.clone().into_pyobject(py)?.into_any()),
                ("scheme", scheme.into_pyobject(py)?.into_any()),
            ],
        ),
        DynamicsError::UnknownSignal { kind, name } => exception(
            py,
            "SettingError",
            message,
            &[
                ("field", format!("{kind}s").into_pyobject(py)?.into_any()),
                ("value", name.clone().into_pyobject(py)?.into_any()),
            ],
        ),
        _ => exception(py, "Error", message, &[]),
    }
}

fn setting_exception(
    py: Python<'_>,
    field: &str,
    value: Option<&str>,
    message: String,
) -> PyResult<PyErr> {
    exception(
        py,
        "SettingError",
        message,
        &[
            ("field", field.into_pyobject(py)?.into_any()),
            ("value", value.into_pyobject(py)?.into_any()),
        ],
    )
}

/// The innermost error that says what kind of failure an experiment's is
/// (past its `Context` wrappers).
fn innermost(e: &ExperimentError) -> &ExperimentError {
    match e {
        ExperimentError::Context { source, .. } => innermost(source),
        other => other,
    }
}

/// The innermost error of a campaign's (past its `Context` wrappers).
fn innermost_campaign(e: &MonteCarloError) -> &MonteCarloError {
    match e {
        MonteCarloError::Context { source, .. } => source
            .downcast_ref::<MonteCarloError>()
            .map_or(e, innermost_campaign),
        other => other,
    }
}

fn build(py: Python<'_>, failure: &Failure) -> PyResult<PyErr> {
    match failure {
        Failure::Scenario(e) => scenario_exception(py, e, e.to_string()),
        Failure::Dynamics(e) => dynamics_exception(py, e, e.to_string()),
        Failure::Setting {
            field,
            value,
            message,
        } => {
            let text = match value {
                Some(v) => format!("{field} = {v}: {message}"),
                None => format!("{field}: {message}"),
            };
            setting_exception(py, field, value.as_deref(), text)
        }
        Failure::Panic(text) => exception(
            py,
            "Error",
            format!("internal error (a bug in dfacs, please report it): {text}"),
            &[],
        ),
        Failure::Campaign(e) => {
            let message = dfacs::experiments::full_message(e);
            match innermost_campaign(e) {
                MonteCarloError::Scenario(s) => scenario_exception(py, s, message),
                MonteCarloError::Dynamics(d) => dynamics_exception(py, d, message),
                MonteCarloError::Setting(s) => {
                    setting_exception(py, s.field, s.value.as_deref(), message)
                }
                MonteCarloError::Experiment(x) => match innermost(x) {
                    ExperimentError::Scenario(s) => scenario_exception(py, s, message),
                    ExperimentError::Dynamics(d) => dynamics_exception(py, d, message),
                    ExperimentError::Setting(s) => {
                        setting_exception(py, s.field, s.value.as_deref(), message)
                    }
                    _ => exception(py, "Error", message, &[]),
                },
                _ => exception(py, "Error", message, &[]),
            }
        }
        Failure::Experiment(e) => {
            // The whole chain of causes on one line, as the CLI prints it.
            let message = dfacs::experiments::full_message(e);
            match innermost(e) {
                ExperimentError::Scenario(s) => scenario_exception(py, s, message),
                ExperimentError::Dynamics(d) => dynamics_exception(py, d, message),
                ExperimentError::Setting(s) => {
                    setting_exception(py, s.field, s.value.as_deref(), message)
                }
                _ => exception(py, "Error", message, &[]),
            }
        }
    }
}

/// The Python exception of `failure` (a `dfacs.Error`; a `RuntimeError`
/// only if the package's own `_errors` module cannot be imported).
pub fn raise(py: Python<'_>, failure: Failure) -> PyErr {
    build(py, &failure).unwrap_or_else(|e| e)
}
