//! The experiments E1-E8, the regime map and the premise figures: the
//! library's runs ([`dfacs::experiments`]) with a [`RunConfig`] made of the
//! call's arguments, their typed reports handed to Python as the report's
//! serialisation (what `summary.json` holds, every number the same f64),
//! with E1-E4's spectra (`asd.csv`) beside it. With `out` the library
//! writes the CLI's files; without, nothing.

use std::path::PathBuf;

use dfacs::experiments::premise::{self, SourceShare as RustShare};
use dfacs::experiments::regime::{self, RegimeConfig};
use dfacs::experiments::run::LogCompression;
use dfacs::experiments::{
    control_performance, crosstalk, estimator_run, force_injection, guidance, jitter_requirement,
    opening_angle, torque_injection, Cancel, ExperimentError, RunConfig,
};
use dfacs::geometry::SchemeKind;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

use crate::errors::{self, fail, run_watched, Failure, Progress};
use crate::{names, scheme_kind, Scenario};

/// A JSON value (a report's serialisation) as Python: objects as dicts,
/// arrays of floats (and nulls, which are NaN) as float64 arrays, other
/// arrays as lists, integers as int, floats as float (a NaN, null in JSON,
/// as None).
pub fn to_python<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if n.is_f64() {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                n.as_u64().unwrap_or(0).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let floats = items
                .iter()
                .all(|v| v.is_null() || v.as_number().is_some_and(|n| n.is_f64()));
            if floats && items.iter().any(|v| !v.is_null()) {
                let values: Vec<f64> = items
                    .iter()
                    .map(|v| v.as_f64().unwrap_or(f64::NAN))
                    .collect();
                values.into_pyarray(py).into_any()
            } else {
                let list = PyList::empty(py);
                for v in items {
                    list.append(to_python(py, v)?)?;
                }
                list.into_any()
            }
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, to_python(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// `report` serialised (as `summary.json`), as a Python dict.
fn report_dict<'py>(
    py: Python<'py>,
    report: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyDict>> {
    let value = serde_json::to_value(report)
        .map_err(|e| errors::raise(py, Failure::Panic(format!("a report to JSON: {e}"))))?;
    let any = to_python(py, &value)?;
    Ok(any.cast_into::<PyDict>()?)
}

/// What a report is: its fields, and the name of its Rust type.
pub enum Report {
    /// E1-E4.
    Sine(Box<dfacs::experiments::SineReport>),
    /// E5.
    Jitter(Box<jitter_requirement::JitterReport>),
    /// E6.
    Crosstalk(Box<crosstalk::CrosstalkReport>),
    /// E7.
    Estimator(Box<estimator_run::EstimatorReport>),
    /// E8.
    OpeningAngle(Box<opening_angle::OpeningAngleReport>),
    /// The regime map.
    Regime(Box<regime::RegimeReport>),
}

impl Report {
    /// The report's fields as a dict, with `"__type__"` its Rust type's name.
    fn into_py(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let (kind, dict) = match &self {
            Report::Sine(r) => {
                let dict = report_dict(py, r)?;
                // The spectra of asd.csv ride along (not in summary.json).
                let asd = PyDict::new(py);
                asd.set_item("freq_hz", PyArray1::from_slice(py, &r.asd.freq_hz))?;
                let columns = PyDict::new(py);
                for (name, values) in &r.asd.columns {
                    columns.set_item(name, PyArray1::from_slice(py, values))?;
                }
                asd.set_item("columns", columns)?;
                dict.set_item("asd", asd)?;
                ("SineReport", dict)
            }
            Report::Jitter(r) => ("JitterReport", report_dict(py, r)?),
            Report::Crosstalk(r) => ("CrosstalkReport", report_dict(py, r)?),
            Report::Estimator(r) => ("EstimatorReport", report_dict(py, r)?),
            Report::OpeningAngle(r) => ("OpeningAngleReport", report_dict(py, r)?),
            Report::Regime(r) => ("RegimeReport", report_dict(py, r)?),
        };
        dict.set_item("__type__", kind)?;
        Ok(dict)
    }
}

/// The scheme names of `schemes` (a str or a sequence of str), checked.
fn schemes_of(value: Option<&Bound<'_, PyAny>>) -> Result<Option<Vec<SchemeKind>>, Failure> {
    let Some(value) = value else {
        return Ok(None);
    };
    if value.is_none() {
        return Ok(None);
    }
    names("schemes", value)?
        .iter()
        .map(|n| scheme_kind("schemes", n))
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// Runs the experiment `name` (`force-injection`, ..., `opening-angle`)
/// on `scenario`: the library's run with these settings, what the
/// subcommand of that name runs. Returns the report's fields (a dict with
/// `__type__`); `dfacs.experiments` wraps it.
#[pyfunction]
#[pyo3(signature = (name, scenario, out = None, schemes = None, threads = None, log_rate_hz = None, log_compression = "zstd", overwrite = false, points = None, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn run_experiment<'py>(
    py: Python<'py>,
    name: &str,
    scenario: &Scenario,
    out: Option<PathBuf>,
    schemes: Option<&Bound<'py, PyAny>>,
    threads: Option<usize>,
    log_rate_hz: Option<f64>,
    log_compression: &str,
    overwrite: bool,
    points: Option<usize>,
    progress: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let checked = (|| {
        let schemes = schemes_of(schemes)?;
        let log_compression: LogCompression = log_compression
            .parse()
            .map_err(|e| Failure::setting("log_compression", log_compression, format!("{e}")))?;
        if let Some(p) = progress {
            if !p.is_callable() {
                return Err(Failure::setting(
                    "progress",
                    p.repr().map_or("?".into(), |r| r.to_string()),
                    "expected a callable progress(done, total)",
                ));
            }
        }
        Ok(RunConfig {
            out,
            schemes,
            threads,
            log_rate_hz,
            log_compression,
            cancel: Cancel::new(),
            overwrite,
            skip_logs: false,
        })
    })();
    let config = match checked {
        Ok(c) => c,
        Err(f) => return fail(py, f),
    };
    let sine = match name {
        "force-injection" => Some(&force_injection::EXPERIMENT),
        "torque-injection" => Some(&torque_injection::EXPERIMENT),
        "guidance" => Some(&guidance::EXPERIMENT),
        "control-performance" => Some(&control_performance::EXPERIMENT),
        _ => None,
    };
    let known = [
        "force-injection",
        "torque-injection",
        "guidance",
        "control-performance",
        "jitter-requirement",
        "crosstalk",
        "estimator-run",
        "opening-angle",
    ];
    if !known.contains(&name) {
        return fail(
            py,
            Failure::setting(
                "name",
                name,
                format!("not an experiment: expected one of {}", known.join(", ")),
            ),
        );
    }
    let s = &scenario.inner;
    let observer = Progress::default();
    let cancel = config.cancel.clone();
    let watch = progress.map(|p| (p, &observer));
    let report = run_watched(py, &cancel, watch, || {
        let c = &config;
        let o = &observer;
        Ok(match (sine, name) {
            (Some(e), _) => Report::Sine(Box::new(e.run(s, c, o)?)),
            (None, "jitter-requirement") => {
                Report::Jitter(Box::new(jitter_requirement::run(s, c, o)?))
            }
            (None, "crosstalk") => Report::Crosstalk(Box::new(crosstalk::run(
                s,
                c,
                points.unwrap_or(crosstalk::POINTS),
            )?)),
            (None, "estimator-run") => Report::Estimator(Box::new(estimator_run::run(s, c, o)?)),
            _ => Report::OpeningAngle(Box::new(opening_angle::run(s, c)?)),
        })
    })?;
    report.into_py(py)
}

/// The regime map of `scenario` (what `dfacs regime` computes): a
/// `points` x `points` log grid over S/C mass `mass_kg` (kg) and loop
/// crossover `crossover_hz` (Hz), `marks` (scenarios) marked at their own
/// mass and crossover; written to `out` if given. Ctrl-C stops it between
/// points (KeyboardInterrupt, nothing written). Returns the report's
/// fields (a dict with `__type__`).
#[pyfunction]
#[pyo3(signature = (scenario, points = regime::DEFAULT_POINTS, mass_kg = (200.0, 5000.0), crossover_hz = (0.02, 1.0), marks = Vec::new(), threads = None, out = None, overwrite = false))]
#[allow(clippy::too_many_arguments)]
pub fn run_regime<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    points: usize,
    mass_kg: (f64, f64),
    crossover_hz: (f64, f64),
    marks: Vec<PyRef<'py, Scenario>>,
    threads: Option<usize>,
    out: Option<PathBuf>,
    overwrite: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let config = RegimeConfig {
        out,
        points,
        mass_kg: [mass_kg.0, mass_kg.1],
        crossover_hz: [crossover_hz.0, crossover_hz.1],
        marks: marks.iter().map(|m| m.inner.clone()).collect(),
        threads,
        overwrite,
        cancel: Cancel::new(),
    };
    let s = &scenario.inner;
    let cancel = config.cancel.clone();
    let report = errors::run_interruptible(py, &cancel, || {
        Ok(Report::Regime(Box::new(regime::run(s, &config)?)))
    })?;
    report.into_py(py)
}

/// Who sets a closed-loop output's power in a band: the thrust share, the
/// output's own suspension loop's share, the dominant source.
#[pyclass(frozen, get_all, module = "dfacs._native", name = "SourceShare")]
pub struct SourceShare {
    /// The closed-loop output (`F_y1`).
    output: String,
    /// The band, Hz (equal edges: one frequency).
    band_hz: (f64, f64),
    /// The output's power over the band, unit^2 (at one frequency: its
    /// PSD, unit^2/Hz).
    power: f64,
    /// Fraction of the band power from the thrust channels (0..1).
    thrust: f64,
    /// Fraction from the output's own suspension loop (NaN for an output
    /// that is no suspension command).
    own_loop: f64,
    /// The S/C-jitter share, `1 - own_loop`.
    jitter: f64,
    /// The source with the most power in the band (None: no source on).
    dominant: Option<String>,
    /// Its fraction of the band power.
    dominant_share: f64,
}

impl From<&RustShare> for SourceShare {
    fn from(s: &RustShare) -> SourceShare {
        SourceShare {
            output: s.output.to_string(),
            band_hz: (s.band_hz[0], s.band_hz[1]),
            power: s.power,
            thrust: s.thrust,
            own_loop: s.own_loop,
            jitter: s.jitter(),
            dominant: s.dominant.map(|d| d.label().to_string()),
            dominant_share: s.dominant_share,
        }
    }
}

#[pymethods]
impl SourceShare {
    /// `F_y1 jitter 0.10, thrust 0.10 (y1_grs 0.90)`, as `dfacs reproduce` prints it.
    fn describe(&self) -> String {
        format!(
            "{} jitter {:.2}, thrust {:.2} ({} {:.2})",
            self.output,
            self.jitter,
            self.thrust,
            self.dominant.as_deref().unwrap_or("-"),
            self.dominant_share
        )
    }

    fn __repr__(&self) -> String {
        format!("SourceShare({})", self.describe())
    }
}

/// The premise figures of `outputs` (a name or names) of the `scheme` loop
/// over `band_hz` (Hz; equal edges: at that frequency), with the degraded
/// thrust noise if `degraded` (the paper's floor claims use the simple
/// scheme, degraded).
#[pyfunction]
#[pyo3(signature = (scenario, outputs, band_hz, scheme = "simple", degraded = true))]
pub fn thrust_share(
    py: Python<'_>,
    scenario: &Scenario,
    outputs: &Bound<'_, PyAny>,
    band_hz: (f64, f64),
    scheme: &str,
    degraded: bool,
) -> PyResult<Vec<SourceShare>> {
    let s = &scenario.inner;
    let outputs = match names("outputs", outputs) {
        Ok(o) => o,
        Err(f) => return fail(py, f),
    };
    errors::run(py, || {
        let kind = scheme_kind("scheme", scheme)?;
        let outputs = outputs
            .iter()
            .map(|o| o.parse().map_err(ExperimentError::from))
            .collect::<Result<Vec<dfacs::dynamics::LoopOutput>, _>>()?;
        let shares = premise::thrust_share(s, kind, &outputs, [band_hz.0, band_hz.1], degraded)?;
        Ok(shares.iter().map(SourceShare::from).collect())
    })
}

/// The premises of `dfacs reproduce`'s floor claims on `scenario`: E1's
/// (F_y1, F_z2 at 1-100 mHz) and E2's (N_y2, N_z1 at 15-25 mHz), simple
/// scheme, degraded thrust noise: `{"e1_floor": [...], "e2_floor": [...]}`.
#[pyfunction]
pub fn premises<'py>(py: Python<'py>, scenario: &Scenario) -> PyResult<Bound<'py, PyDict>> {
    let s = &scenario.inner;
    let p = errors::run(py, || {
        dfacs::reproduce::Premises::of(s).map_err(|e| match e {
            dfacs::reproduce::ClaimsError::Scenario(x) => Failure::Scenario(x),
            dfacs::reproduce::ClaimsError::Experiment(x) => Failure::Experiment(x),
            other => Failure::Experiment(ExperimentError::Analysis(
                dfacs::experiments::full_message(&other),
            )),
        })
    })?;
    let out = PyDict::new(py);
    let list = |shares: &[RustShare]| -> Vec<SourceShare> {
        shares.iter().map(SourceShare::from).collect()
    };
    out.set_item("e1_floor", list(&p.e1_floor))?;
    out.set_item("e2_floor", list(&p.e2_floor))?;
    Ok(out)
}
