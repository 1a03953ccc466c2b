//! dfacs MCAP logs into numpy ([`dfacs::output::mcap`]) and the spectral
//! estimators ([`dfacs::noise`]): the library's reader, the estimator of
//! `dfacs asd` ([`dfacs::experiments::log::field_asd`]), Welch and LPSD.

use std::path::PathBuf;

use dfacs::experiments::log::{field_asd, AsdMethod};
use dfacs::experiments::ExperimentError;
use dfacs::noise::{lpsd as rust_lpsd, LpsdConfig, Welch, WelchConfig, Window};
use dfacs::output::mcap::{read_metadata, read_topic, verify};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::finite_array;
use crate::errors::{self, fail, Failure};

/// One topic of a dfacs MCAP log, in numpy.
#[pyclass(frozen, module = "dfacs._native", name = "Log")]
pub struct Log {
    /// The file read.
    #[pyo3(get)]
    path: String,
    /// The topic read (`/dfacs/commands`).
    #[pyo3(get)]
    topic: String,
    times_ns: Vec<u64>,
    fields: Vec<(String, Vec<f64>)>,
    settling_s: Option<f64>,
    /// The `dfacs` metadata record (experiment, scheme, seed, scenario_hash,
    /// status, settling_s, ...), as the file holds it (str values).
    #[pyo3(get)]
    metadata: std::collections::BTreeMap<String, String>,
    /// The channel's metadata (`unit.<field>` = the field's SI unit).
    #[pyo3(get)]
    channel_metadata: std::collections::BTreeMap<String, String>,
}

#[pymethods]
impl Log {
    /// Simulation time of each sample, s (float64: the ns times times 1e-9).
    #[getter]
    fn time_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let t: Vec<f64> = self.times_ns.iter().map(|&t| t as f64 * 1e-9).collect();
        t.into_pyarray(py)
    }

    /// Log time of each sample, ns (uint64, exact).
    #[getter]
    fn time_ns<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_slice(py, &self.times_ns)
    }

    /// Every numeric field: name to float64 array, in the field's unit
    /// (`units`), in the schema's order.
    #[getter]
    fn fields<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (name, values) in &self.fields {
            out.set_item(name, PyArray1::from_slice(py, values))?;
        }
        Ok(out)
    }

    /// The field names, in the schema's order.
    #[getter]
    fn field_names(&self) -> Vec<String> {
        self.fields.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Each field's SI unit, from the channel metadata `unit.<field>`
    /// (`N`, `N m`, `m`, `rad`).
    #[getter]
    fn units(&self) -> std::collections::BTreeMap<String, String> {
        self.channel_metadata
            .iter()
            .filter_map(|(k, v)| k.strip_prefix("unit.").map(|f| (f.to_string(), v.clone())))
            .collect()
    }

    /// The start transient the run's own spectra leave out, s (the
    /// metadata's `settling_s`; None where the log has none).
    #[getter]
    fn settling_s(&self) -> Option<f64> {
        self.settling_s
    }

    /// True for each sample before `settling_s` (the start transient; all
    /// False where the log has no settling time): `~log.settling` selects
    /// what `dfacs asd` analyses.
    #[getter]
    fn settling<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let mask: Vec<bool> = match self.settling_s {
            Some(s) => self
                .times_ns
                .iter()
                .map(|&t| (t as f64) < s * 1e9)
                .collect(),
            None => vec![false; self.times_ns.len()],
        };
        mask.into_pyarray(py)
    }

    /// The log's `status`: `complete`, `interrupted` (or `unknown`).
    #[getter]
    fn status(&self) -> String {
        self.metadata
            .get("status")
            .cloned()
            .unwrap_or_else(|| "unknown".into())
    }

    /// The values of `field`, float64, in its unit.
    fn __getitem__<'py>(
        &self,
        py: Python<'py>,
        field: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        match self.fields.iter().find(|(n, _)| n == field) {
            Some((_, v)) => Ok(PyArray1::from_slice(py, v)),
            None => Err(pyo3::exceptions::PyKeyError::new_err(format!(
                "{field}: not a field of {} (fields: {})",
                self.topic,
                self.field_names().join(", ")
            ))),
        }
    }

    fn __len__(&self) -> usize {
        self.times_ns.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Log({:?}, topic={:?}, {} samples, {} fields, status={:?})",
            self.path,
            self.topic,
            self.times_ns.len(),
            self.fields.len(),
            self.status()
        )
    }
}

/// Reads every numeric field of `topic` of the dfacs MCAP log at `path`
/// (every CRC checked first) with its times, units and metadata.
#[pyfunction]
pub fn read_log(py: Python<'_>, path: PathBuf, topic: &str) -> PyResult<Log> {
    errors::run(py, || {
        let e = |e: dfacs::output::OutputError| Failure::Experiment(ExperimentError::from(e));
        verify(&path).map_err(e)?;
        let data = read_topic(&path, topic).map_err(e)?;
        let metadata = read_metadata(&path).map_err(e)?;
        let settling_s = match metadata.get("settling_s") {
            Some(text) => Some(text.parse::<f64>().map_err(|_| {
                Failure::Experiment(ExperimentError::Analysis(format!(
                    "{}: metadata settling_s = {text:?}: expected a number",
                    path.display()
                )))
            })?),
            None => None,
        };
        Ok(Log {
            path: path.display().to_string(),
            topic: topic.to_string(),
            times_ns: data.times_ns,
            fields: data.fields,
            settling_s,
            metadata,
            channel_metadata: data.channel_metadata,
        })
    })
}

/// A one-sided spectral estimate.
#[pyclass(frozen, get_all, module = "dfacs._native", name = "Spectrum")]
pub struct Spectrum {
    /// Frequencies, Hz (float64).
    freq_hz: Py<PyArray1<f64>>,
    /// ASD, the series' unit per sqrt(Hz) (float64).
    asd: Py<PyArray1<f64>>,
    /// PSD, the series' unit^2 per Hz (float64).
    psd: Py<PyArray1<f64>>,
    /// Degrees of freedom of each bin (float64).
    dof: Py<PyArray1<f64>>,
    /// `welch` or `lpsd`.
    method: &'static str,
}

#[pymethods]
impl Spectrum {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Spectrum({}, {} frequencies)",
            self.method,
            self.freq_hz.bind(py).len().unwrap_or(0)
        )
    }
}

/// The ASD of one field of a log ([`log_asd`]), as `dfacs asd` writes it.
#[pyclass(frozen, get_all, module = "dfacs._native", name = "FieldAsd")]
pub struct FieldAsdResult {
    /// Frequencies, Hz (the zero bin left out; float64).
    freq_hz: Py<PyArray1<f64>>,
    /// One-sided ASD, the field's unit per sqrt(Hz) (float64).
    asd: Py<PyArray1<f64>>,
    /// Samples analysed.
    samples: usize,
    /// Their rate, Hz.
    rate_hz: f64,
    /// Simulation time of the first analysed sample, s.
    start_s: f64,
    /// The settling time left out, s (None: the whole log was used).
    settling_skipped_s: Option<f64>,
    /// The log's status (`complete`, `interrupted`, `unknown`).
    status: String,
}

#[pymethods]
impl FieldAsdResult {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "FieldAsd({} samples at {} Hz, {} frequencies, status={:?})",
            self.samples,
            self.rate_hz,
            self.freq_hz.bind(py).len().unwrap_or(0),
            self.status
        )
    }
}

fn method_of(method: &str) -> Result<AsdMethod, Failure> {
    match method {
        "welch" => Ok(AsdMethod::Welch),
        "lpsd" => Ok(AsdMethod::Lpsd),
        _ => Err(Failure::setting("method", method, "expected welch or lpsd")),
    }
}

fn window_of(window: &str) -> Result<Window, Failure> {
    match window {
        "hann" => Ok(Window::Hann),
        "blackman-harris-92" => Ok(Window::BlackmanHarris92),
        _ => Err(Failure::setting(
            "window",
            window,
            "expected hann or blackman-harris-92",
        )),
    }
}

/// The ASD of `field` on `topic` of the log at `path`, what `dfacs asd`
/// computes (`method` welch or lpsd, Hann window; the settling left out
/// unless `include_settling`).
#[pyfunction]
#[pyo3(signature = (path, topic, field, method = "welch", include_settling = false))]
pub fn log_asd(
    py: Python<'_>,
    path: PathBuf,
    topic: &str,
    field: &str,
    method: &str,
    include_settling: bool,
) -> PyResult<FieldAsdResult> {
    let s = errors::run(py, || {
        let method = method_of(method)?;
        Ok(field_asd(&path, (topic, field), method, include_settling)?)
    })?;
    Ok(FieldAsdResult {
        freq_hz: s.freq_hz.into_pyarray(py).unbind(),
        asd: s.asd.into_pyarray(py).unbind(),
        samples: s.samples,
        rate_hz: s.rate_hz,
        start_s: s.start_s,
        settling_skipped_s: s.settling_skipped_s,
        status: s.status,
    })
}

fn spectrum(
    py: Python<'_>,
    method: &'static str,
    (freq_hz, psd, dof): (Vec<f64>, Vec<f64>, Vec<f64>),
) -> Spectrum {
    let asd: Vec<f64> = psd.iter().map(|p| p.sqrt()).collect();
    Spectrum {
        freq_hz: freq_hz.into_pyarray(py).unbind(),
        asd: asd.into_pyarray(py).unbind(),
        psd: psd.into_pyarray(py).unbind(),
        dof: dof.into_pyarray(py).unbind(),
        method,
    }
}

fn series(py: Python<'_>, x: &Bound<'_, PyAny>, fs_hz: f64) -> PyResult<Vec<f64>> {
    let (values, shape) = match finite_array("x", x) {
        Ok(v) => v,
        Err(f) => return fail(py, f),
    };
    if shape.len() != 1 {
        return fail(
            py,
            Failure::setting(
                "x",
                format!("an array of shape {shape:?}"),
                "expected a 1-D series",
            ),
        );
    }
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return fail(
            py,
            Failure::setting("fs_hz", fs_hz, "expected a positive sample rate, Hz"),
        );
    }
    Ok(values)
}

/// The Welch estimate of the series `x` sampled at `fs_hz` (Hz):
/// segments of `segment_len` samples, the `window`'s recommended overlap,
/// mean detrend, mean average (the library's estimator, the one of
/// `dfacs asd --method welch`, which takes 1/8 of the series rounded to a
/// power of two). Frequencies from 0 Hz.
#[pyfunction]
#[pyo3(signature = (x, fs_hz, segment_len, window = "hann"))]
pub fn welch(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    fs_hz: f64,
    segment_len: usize,
    window: &str,
) -> PyResult<Spectrum> {
    let values = series(py, x, fs_hz)?;
    let s = errors::run(py, || {
        let w = window_of(window)?;
        let s = Welch::new(WelchConfig::new(w, segment_len), fs_hz)
            .and_then(|e| e.estimate(&values))
            .map_err(|e| Failure::setting("segment_len", segment_len, e.to_string()))?;
        Ok((s.freq_hz, s.psd, s.dof))
    })?;
    Ok(spectrum(py, "welch", s))
}

/// The LPSD estimate (log-spaced frequencies, Troebs and Heinzel 2006) of
/// the series `x` sampled at `fs_hz` (Hz), with the library's defaults
/// (the `window`'s recommended overlap, 1000 frequencies, mean detrend),
/// the estimator of `dfacs asd --method lpsd`.
#[pyfunction]
#[pyo3(signature = (x, fs_hz, window = "hann"))]
pub fn lpsd(py: Python<'_>, x: &Bound<'_, PyAny>, fs_hz: f64, window: &str) -> PyResult<Spectrum> {
    let values = series(py, x, fs_hz)?;
    let s = errors::run(py, || {
        let w = window_of(window)?;
        let s = rust_lpsd(&values, fs_hz, &LpsdConfig::new(w)).map_err(|e| {
            Failure::setting("x", format!("{} samples", values.len()), e.to_string())
        })?;
        Ok((s.freq_hz, s.psd, s.dof))
    })?;
    Ok(spectrum(py, "lpsd", s))
}
