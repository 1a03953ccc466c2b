//! `dfacs._native`: the `dfacs` library for Python (PyO3), the extension
//! module of the `dfacs` Python package that maturin builds from this
//! crate (`pip install ./crates/python`).
//!
//! A binding only: every number comes from the library crates through
//! the facade `dfacs` (scenarios and their one edit path, the control
//! schemes, the closed loop, its margins and frequency responses, the
//! exact noise budget); this crate converts arguments and results
//! ([`convert`]) and errors ([`errors`]). Work runs with the GIL released
//! and panics caught at the boundary. Arrays leave as C-contiguous
//! float64 or complex128 numpy arrays; arguments are checked for shape and
//! finiteness before any work, naming the argument.

mod convert;
mod errors;
mod experiments;
mod logs;
mod simulate;

use std::path::PathBuf;

use dfacs::dynamics::{loop_margins, ClosedLoop as RustLoop, ResponseMap};
use dfacs::experiments::budget::{self as budgets, BudgetConfig, BudgetReport};
use dfacs::geometry::{Command, Scheme as RustScheme, SchemeKind, SensorChannel};
use dfacs::montecarlo::{self as campaigns, CampaignConfig, Outcome};
use dfacs::scenario::{
    keys as registry, ErrorKind, Override, Scenario as RustScenario, ScenarioError,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyComplex, PyDict};

use convert::{finite_vector, from_toml, matrix, names, to_toml};
use errors::{fail, run, Failure};

/// The labels of the library's ids (signal, source and output names), made
/// in this one place: strings today, typed ids with a `Display` later.
fn label(id: &impl ToString) -> String {
    id.to_string()
}

/// A number for printed summaries: four significant digits without
/// trailing zeros, plain from 1e-3 to 1e4 (`0.001`, `4.5`), else in
/// exponent form (`5e-6`).
fn short_number(v: f64) -> String {
    let text = format!("{v:.3e}");
    let Some((mantissa, exponent)) = text.split_once('e') else {
        return text; // inf, NaN
    };
    let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
    match exponent.parse::<i32>() {
        Ok(e) if (-3..4).contains(&e) => format!("{mantissa}e{e}")
            .parse::<f64>()
            .map_or(text.clone(), |x| x.to_string()),
        _ => format!("{mantissa}e{exponent}"),
    }
}

/// A scheme name (`simple`, `optimal`, `optimal-no-lever`) for the argument `field`.
fn scheme_kind(field: &str, name: &str) -> Result<SchemeKind, Failure> {
    name.parse::<SchemeKind>()
        .map_err(|message| Failure::setting(field, name, message))
}

/// A validated LISA DFACS scenario: every physical parameter of a run, in
/// SI units. Immutable: `with_overrides` returns an edited copy.
#[pyclass(frozen, module = "dfacs._native", name = "Scenario")]
struct Scenario {
    inner: RustScenario,
}

#[pymethods]
impl Scenario {
    /// The embedded nominal LISA scenario (`scenarios/nominal.toml`).
    #[staticmethod]
    fn nominal() -> Scenario {
        Scenario {
            inner: RustScenario::nominal(),
        }
    }

    /// Reads, parses and validates a scenario file (TOML).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Scenario> {
        run(py, || Ok(RustScenario::load(&path)?)).map(|inner| Scenario { inner })
    }

    /// Parses and validates scenario text; errors name `source`.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, source: &str) -> PyResult<Scenario> {
        run(py, || Ok(RustScenario::from_toml(source, text)?)).map(|inner| Scenario { inner })
    }

    /// The scenario with each `key = value` of `edits` written into its
    /// file (in order), parsed and validated again: the library's one edit
    /// path, as `--set KEY=VALUE` on the command line. A value is a float,
    /// int, bool, str, list (nested for a matrix), dict or numpy value.
    #[pyo3(signature = (edits, origin = None))]
    fn with_overrides(
        &self,
        py: Python<'_>,
        edits: &Bound<'_, PyDict>,
        origin: Option<&str>,
    ) -> PyResult<Scenario> {
        let mut overrides = Vec::with_capacity(edits.len());
        for (key, value) in edits.iter() {
            let key: String = key.extract().map_err(|_| {
                errors::raise(
                    py,
                    Failure::setting("edits", key.to_string(), "expected str keys"),
                )
            })?;
            let value = match to_toml(&key, &value) {
                Ok(v) => v,
                Err(message) => {
                    return fail(
                        py,
                        Failure::Scenario(ScenarioError {
                            kind: ErrorKind::WrongType,
                            file: self.inner.source().to_string(),
                            key: Some(key),
                            value: value.repr().ok().map(|r| r.to_string()),
                            line: None,
                            origin: origin.map(str::to_string),
                            message,
                        }),
                    )
                }
            };
            let edit = Override::new(key, value);
            let by = match origin {
                Some(o) => o.to_string(),
                None => format!("with_overrides {edit}"),
            };
            overrides.push(edit.by(by));
        }
        let base = &self.inner;
        run(py, || Ok(base.with_overrides(&overrides)?)).map(|inner| Scenario { inner })
    }

    /// The value a run uses for `key` (a dotted key path of the scenario
    /// reference, optionally indexed: `noise.grs.position_floor_m_per_sqrt_hz[2]`),
    /// in the key's SI unit; None where the scenario has none (an absent roll-off).
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let unknown = |message: String| {
            fail(
                py,
                Failure::Scenario(ScenarioError {
                    kind: ErrorKind::UnknownKey,
                    file: self.inner.source().to_string(),
                    key: Some(key.to_string()),
                    value: None,
                    line: None,
                    origin: None,
                    message,
                }),
            )
        };
        let Some(entry) = registry::key(key) else {
            return unknown(
                "no such key: expected a key of the scenario reference (dfacs.keys() lists them)"
                    .into(),
            );
        };
        let Some(mut value) = entry.read(&self.inner) else {
            return Ok(py.None().into_bound(py));
        };
        // The indices after the key's path, `[i][j]`.
        let mut rest = key[entry.path.len()..].trim();
        while let Some(inner) = rest.strip_prefix('[') {
            let Some((index, after)) = inner.split_once(']') else {
                return unknown("expected `[index]` after the key".into());
            };
            let item = index
                .trim()
                .parse::<usize>()
                .ok()
                .and_then(|i| value.as_array().and_then(|a| a.get(i)).cloned());
            let Some(item) = item else {
                return unknown(format!(
                    "index [{index}]: expected an index into the key's array"
                ));
            };
            value = item;
            rest = after;
        }
        if !rest.is_empty() {
            return unknown("expected a key path, optionally with `[index]`".into());
        }
        from_toml(py, &value)
    }

    /// The scenario file's text: as read, or the edited file (what logs
    /// attach and a re-run reads).
    fn to_toml(&self) -> &str {
        self.inner.text()
    }

    /// The scenario's canonical form, one `key = value` line per key (what
    /// the hash is of).
    fn canonical_toml(&self) -> String {
        self.inner.canonical_toml()
    }

    /// The scenario's identity in logs and summaries, `fnv1a64:<16 hex digits>`.
    #[getter]
    fn hash(&self) -> String {
        self.inner.hash()
    }

    /// Short name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Where it came from (a path, or the embedded nominal scenario).
    #[getter]
    fn source(&self) -> &str {
        self.inner.source()
    }

    /// The edits applied so far, as `key = value`.
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.inner
            .overrides()
            .iter()
            .map(|o| o.to_string())
            .collect()
    }

    fn __eq__(&self, other: &Scenario) -> bool {
        self.inner.hash() == other.inner.hash()
    }

    fn __hash__(&self) -> u64 {
        let hex = self.inner.hash();
        u64::from_str_radix(hex.trim_start_matches("fnv1a64:"), 16).unwrap_or(0)
    }

    fn __repr__(&self) -> String {
        let edits = self.inner.overrides().len();
        format!(
            "Scenario(name={:?}, source={:?}, {} edit{}, hash={:?})",
            self.inner.name(),
            self.inner.source(),
            edits,
            if edits == 1 { "" } else { "s" },
            self.inner.hash()
        )
    }
}

/// Every key of the scenario reference: (path, SI unit, type), in the
/// registry's order.
#[pyfunction]
fn keys() -> Vec<(&'static str, &'static str, String)> {
    registry::KEYS
        .iter()
        .map(|k| (k.path, k.unit, k.ty.name()))
        .collect()
}

/// A control scheme: the 18 x 21 map from sensor channels (columns) to the
/// control coordinate of each command (rows), for a design geometry.
#[pyclass(frozen, module = "dfacs._native", name = "Scheme")]
struct Scheme {
    /// `simple`, `optimal` or `optimal-no-lever`.
    #[pyo3(get)]
    kind: &'static str,
    /// The MOSA opening angle it was built for, deg.
    #[pyo3(get)]
    opening_angle_deg: f64,
    /// The 18 x 21 matrix (float64, C-contiguous), dimensionless.
    #[pyo3(get)]
    matrix: Py<PyArray2<f64>>,
    /// Row labels: the commands (`F_x1`, ..., `N_Z`).
    #[pyo3(get)]
    rows: Vec<&'static str>,
    /// Column labels: the sensor channels (`x1_ifo`, ...).
    #[pyo3(get)]
    cols: Vec<&'static str>,
}

#[pymethods]
impl Scheme {
    fn __repr__(&self) -> String {
        format!(
            "Scheme(kind={:?}, opening_angle_deg={}, 18 x 21)",
            self.kind, self.opening_angle_deg
        )
    }
}

/// The control scheme `kind` built for `scenario`'s geometry (the nominal
/// scenario when omitted), at `opening_angle_deg` if given (an edit of
/// `geometry.opening_angle_deg`, validated as any edit).
#[pyfunction]
#[pyo3(signature = (kind = "optimal", scenario = None, opening_angle_deg = None))]
fn scheme(
    py: Python<'_>,
    kind: &str,
    scenario: Option<&Scenario>,
    opening_angle_deg: Option<f64>,
) -> PyResult<Scheme> {
    let base = scenario.map_or_else(RustScenario::nominal, |s| s.inner.clone());
    let (kind, angle, rows) = run(py, || {
        let kind = scheme_kind("kind", kind)?;
        let s = match opening_angle_deg {
            Some(deg) => {
                base.with_overrides(&[Override::new("geometry.opening_angle_deg", deg)
                    .by("scheme(opening_angle_deg=...)")])?
            }
            None => base,
        };
        let built = RustScheme::build(kind, s.geometry());
        let rows: Vec<Vec<f64>> = Command::ALL
            .iter()
            .map(|&c| built.row(c).iter().copied().collect())
            .collect();
        Ok((kind, s.geometry().opening_angle_deg(), rows))
    })?;
    let m = Array2::from_shape_fn((rows.len(), rows[0].len()), |(i, j)| rows[i][j]);
    Ok(Scheme {
        kind: kind.name(),
        opening_angle_deg: angle,
        matrix: m.into_pyarray(py).unbind(),
        rows: Command::labels().to_vec(),
        cols: SensorChannel::labels().to_vec(),
    })
}

/// The discrete closed loop `x[n+1] = A x[n] + B w[n]`, `y[n] = C x[n] + D w[n]`
/// of a scenario under a scheme, checked stable.
#[pyclass(frozen, module = "dfacs._native", name = "ClosedLoop")]
struct ClosedLoop {
    inner: RustLoop,
    /// The scenario it was built from (its noise drives `simulate`).
    scenario: RustScenario,
}

/// The closed loop's state space: matrices (float64, C-contiguous) and signal names.
#[pyclass(frozen, module = "dfacs._native", name = "Model")]
struct Model {
    /// State matrix (n x n).
    #[pyo3(get)]
    a: Py<PyArray2<f64>>,
    /// Input matrix (n x inputs).
    #[pyo3(get)]
    b: Py<PyArray2<f64>>,
    /// Output matrix (outputs x n).
    #[pyo3(get)]
    c: Py<PyArray2<f64>>,
    /// Feedthrough (outputs x inputs).
    #[pyo3(get)]
    d: Py<PyArray2<f64>>,
    /// Sample period, s.
    #[pyo3(get)]
    dt_s: f64,
    /// State names.
    #[pyo3(get)]
    states: Vec<String>,
    /// Input names (noise sources `noise_*`, injections `inj_*`, ...).
    #[pyo3(get)]
    inputs: Vec<String>,
    /// Output names (commands, sensors, `tm1_y`, `tm1_acc_x`, ...).
    #[pyo3(get)]
    outputs: Vec<String>,
}

#[pymethods]
impl Model {
    fn __repr__(&self) -> String {
        format!(
            "Model({} states, {} inputs, {} outputs, dt_s={})",
            self.states.len(),
            self.inputs.len(),
            self.outputs.len(),
            self.dt_s
        )
    }
}

/// One loop's stability margins with every other loop closed.
#[pyclass(frozen, get_all, module = "dfacs._native", name = "LoopMargins")]
struct LoopMargins {
    /// The command that names the loop (`F_y1`, `N_X`, ...).
    command: &'static str,
    /// `attitude`, `drag-free` or `suspension`.
    group: &'static str,
    /// Highest frequency where |L| falls through 1, Hz.
    crossover_hz: f64,
    /// 180 deg minus |arg L| at the crossover, deg.
    phase_margin_deg: f64,
    /// Gain increase that destabilises, dB (inf if none).
    gain_margin_db: f64,
    /// Gain decrease that destabilises, dB (inf if none).
    lower_gain_margin_db: f64,
}

#[pymethods]
impl LoopMargins {
    fn __repr__(&self) -> String {
        format!(
            "LoopMargins({} {}: crossover {:.4e} Hz, phase margin {:.1} deg, gain margin {:.1} dB)",
            self.group, self.command, self.crossover_hz, self.phase_margin_deg, self.gain_margin_db
        )
    }
}

/// The thread pool of `threads` workers (None: one per core).
fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Failure> {
    Ok(dfacs::experiments::run::pool(threads)?)
}

#[pymethods]
impl ClosedLoop {
    /// The closed loop of `scenario` with the `scheme` controller built for
    /// its geometry; raises UnstableLoopError if any eigenvalue is on or
    /// outside the unit circle.
    #[new]
    #[pyo3(signature = (scenario, scheme = "optimal"))]
    fn new(py: Python<'_>, scenario: &Scenario, scheme: &str) -> PyResult<ClosedLoop> {
        let s = &scenario.inner;
        run(py, || {
            let kind = scheme_kind("scheme", scheme)?;
            Ok(RustLoop::new(s, kind)?)
        })
        .map(|inner| ClosedLoop {
            inner,
            scenario: s.clone(),
        })
    }

    /// The scheme's name.
    #[getter]
    fn scheme(&self) -> &'static str {
        self.inner.scheme.name()
    }

    /// Sample period, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.inner.dt_s
    }

    /// Input names.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.inner.inputs.iter().map(label).collect()
    }

    /// Output names.
    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.inner.outputs.iter().map(label).collect()
    }

    /// State names.
    #[getter]
    fn states(&self) -> Vec<String> {
        self.inner.states.clone()
    }

    /// The state space: A, B, C, D, dt_s and the signal names.
    fn model(&self, py: Python<'_>) -> Model {
        let cl = &self.inner;
        Model {
            a: matrix(py, &cl.a).unbind(),
            b: matrix(py, &cl.b).unbind(),
            c: matrix(py, &cl.c).unbind(),
            d: matrix(py, &cl.d).unbind(),
            dt_s: cl.dt_s,
            states: cl.states.clone(),
            inputs: cl.inputs.iter().map(label).collect(),
            outputs: cl.outputs.iter().map(label).collect(),
        }
    }

    /// The eigenvalues of A (complex128).
    fn eigenvalues<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<nalgebra::Complex<f64>>>> {
        let cl = &self.inner;
        let values = run(py, || Ok(cl.eigenvalues()?))?;
        Ok(values.into_pyarray(py))
    }

    /// The eigenvalue of largest modulus.
    fn worst_eigenvalue<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyComplex>> {
        let cl = &self.inner;
        let z = run(py, || Ok(cl.worst_eigenvalue()?))?;
        Ok(PyComplex::from_doubles(py, z.re, z.im))
    }

    /// Every loop's margins with the others closed, on `points_per_decade`
    /// log-spaced frequencies from `f_min_hz` to 0.49 times the sample
    /// rate (the defaults are `dfacs margins`').
    #[pyo3(signature = (f_min_hz = 1e-5, points_per_decade = 200))]
    fn margins(
        &self,
        py: Python<'_>,
        f_min_hz: f64,
        points_per_decade: usize,
    ) -> PyResult<Vec<LoopMargins>> {
        let cl = &self.inner;
        let f_max = 0.49 / cl.dt_s;
        if !(f_min_hz.is_finite() && f_min_hz > 0.0 && f_min_hz < f_max) {
            return fail(
                py,
                Failure::setting(
                    "f_min_hz",
                    f_min_hz,
                    format!("expected a frequency above 0 and below {f_max} Hz"),
                ),
            );
        }
        if !(1..=10_000).contains(&points_per_decade) {
            return fail(
                py,
                Failure::setting(
                    "points_per_decade",
                    points_per_decade,
                    "expected 1 to 10000",
                ),
            );
        }
        let margins = run(py, || Ok(loop_margins(cl, f_min_hz, points_per_decade)?))?;
        Ok(margins
            .into_iter()
            .map(|m| LoopMargins {
                command: m.command,
                group: m.group.name(),
                crossover_hz: m.crossover_hz,
                phase_margin_deg: m.phase_margin_deg,
                gain_margin_db: m.gain_margin_db,
                lower_gain_margin_db: m.lower_gain_margin_db,
            })
            .collect())
    }

    /// The complex response from each of `inputs` to each of `outputs`
    /// (names, or one name each) at each of `freq_hz` (Hz, finite, above 0,
    /// at most the Nyquist frequency): a complex128 array of shape
    /// (frequencies, outputs, inputs), in output unit per input unit.
    /// Frequencies are evaluated on `threads` workers (None: one per core).
    #[pyo3(signature = (inputs, outputs, freq_hz, threads = None))]
    fn frequency_response<'py>(
        &self,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
        outputs: &Bound<'py, PyAny>,
        freq_hz: &Bound<'py, PyAny>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray3<nalgebra::Complex<f64>>>> {
        let cl = &self.inner;
        let checked = (|| {
            let inputs = names("inputs", inputs)?;
            let outputs = names("outputs", outputs)?;
            let freqs = finite_vector("freq_hz", freq_hz)?;
            let nyquist = 0.5 / cl.dt_s;
            if let Some(k) = freqs.iter().position(|&f| !(f > 0.0 && f <= nyquist)) {
                return Err(Failure::setting(
                    "freq_hz",
                    freqs[k],
                    format!("element {k}: expected a frequency above 0 and at most the Nyquist frequency {nyquist} Hz"),
                ));
            }
            Ok((inputs, outputs, freqs))
        })();
        let (inputs, outputs, freqs) = match checked {
            Ok(v) => v,
            Err(f) => return fail(py, f),
        };
        let (n_out, n_in) = (outputs.len(), inputs.len());
        let stack = run(py, || {
            let ins = inputs
                .iter()
                .map(|n| cl.input(n))
                .collect::<Result<Vec<_>, _>>()?;
            let outs = outputs
                .iter()
                .map(|n| cl.output(n))
                .collect::<Result<Vec<_>, _>>()?;
            let map = ResponseMap::new(cl, &ins, &outs);
            Ok(pool(threads)?.install(|| map.at_each(&freqs)))
        })?;
        Ok(convert::complex_stack(py, &stack, n_out, n_in))
    }

    /// Steps the loop `steps` times from rest (t = dt_s * arange(steps))
    /// for `realizations` realisations at once and returns each of
    /// `outputs` as float64 of shape (realizations, steps). The drive is
    /// the scenario's noise if `noise` (realisation r: the streams of
    /// `seed`, the scenario's simulation.seed by default, and r, as the
    /// CLI's runs draw them; "degraded" thrust noise if asked) plus
    /// `inputs`, a dict of input name to float64 array of shape (steps,)
    /// (every realisation) or (steps, realizations). Ctrl-C stops it
    /// (KeyboardInterrupt).
    #[pyo3(signature = (outputs, steps, realizations = 1, noise = true, seed = None, degraded = false, inputs = None))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        outputs: &Bound<'py, PyAny>,
        steps: usize,
        realizations: usize,
        noise: bool,
        seed: Option<u64>,
        degraded: bool,
        inputs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let cl = &self.inner;
        let checked = (|| {
            let outputs = names("outputs", outputs)?;
            if steps == 0 {
                return Err(Failure::setting("steps", 0, "expected at least one step"));
            }
            if !(1..=4096).contains(&realizations) {
                return Err(Failure::setting(
                    "realizations",
                    realizations,
                    "expected 1 to 4096 realisations at once",
                ));
            }
            let values = (outputs.len() as u64)
                .saturating_mul(realizations as u64)
                .saturating_mul(steps as u64);
            if values > simulate::MAX_VALUES {
                return Err(Failure::setting(
                    "steps",
                    steps,
                    format!(
                        "{values} values to return ({} outputs x {realizations} realisations x \
                         {steps} steps): expected at most {}",
                        outputs.len(),
                        simulate::MAX_VALUES
                    ),
                ));
            }
            for name in &outputs {
                cl.output(name)?;
            }
            let mut series = Vec::new();
            if let Some(inputs) = inputs {
                for (name, value) in inputs.iter() {
                    let name: String = name.extract().map_err(|_| {
                        Failure::setting("inputs", name.to_string(), "expected str keys")
                    })?;
                    let input = cl.input(&name)?;
                    let field = format!("inputs[{name:?}]");
                    let (values, shape) = convert::finite_array(&field, &value)?;
                    let per_realization = match shape.as_slice() {
                        [n] if *n == steps => false,
                        [n, r] if *n == steps && *r == realizations => true,
                        _ => {
                            return Err(Failure::setting(
                                &field,
                                format!("an array of shape {shape:?}"),
                                format!(
                                    "expected shape ({steps},) or ({steps}, {realizations}): \
                                     (steps,) or (steps, realizations)"
                                ),
                            ))
                        }
                    };
                    series.push(simulate::Series {
                        input,
                        values,
                        per_realization,
                    });
                }
            }
            Ok(simulate::Request {
                outputs,
                steps,
                realizations,
                noise_seed: noise.then(|| seed.unwrap_or(self.scenario.simulation().seed)),
                degraded,
                series,
            })
        })();
        let request = match checked {
            Ok(r) => r,
            Err(f) => return fail(py, f),
        };
        let outputs = request.outputs.clone();
        let cancel = dfacs::experiments::Cancel::new();
        let scenario = &self.scenario;
        let values = errors::run_interruptible(py, &cancel, || {
            simulate::run(cl, scenario, request, &cancel)
        })?;
        let out = PyDict::new(py);
        let block = realizations * steps;
        for (o, name) in outputs.iter().enumerate() {
            let part = values[o * block..(o + 1) * block].to_vec();
            let array = Array2::from_shape_vec((realizations, steps), part)
                .expect("the block has realizations x steps values");
            out.set_item(name, array.into_pyarray(py))?;
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "ClosedLoop(scheme={:?}, {} states, {} inputs, {} outputs, dt_s={})",
            self.inner.scheme.name(),
            self.inner.states.len(),
            self.inner.inputs.len(),
            self.inner.outputs.len(),
            self.inner.dt_s
        )
    }
}

/// An exact noise budget of one closed-loop output: every noise source's
/// contribution at every frequency, what `dfacs budget` writes.
#[pyclass(frozen, module = "dfacs._native", name = "Budget")]
struct Budget {
    report: BudgetReport,
}

/// The source that dominates one decade of a budget.
#[pyclass(frozen, get_all, module = "dfacs._native", name = "Decade")]
struct Decade {
    /// Lower edge, Hz.
    freq_min_hz: f64,
    /// Upper edge, Hz.
    freq_max_hz: f64,
    /// The source with the largest power in the decade.
    dominant: String,
    /// Its fraction of the decade's power (0..1).
    fraction_of_power: f64,
    /// RMS of the output over the decade, in the budget's unit.
    rms: f64,
}

#[pymethods]
impl Decade {
    fn __repr__(&self) -> String {
        format!(
            "Decade({}-{} Hz: RMS {:.3e}, {:.0} % {})",
            short_number(self.freq_min_hz),
            short_number(self.freq_max_hz),
            self.rms,
            100.0 * self.fraction_of_power,
            self.dominant
        )
    }
}

#[pymethods]
impl Budget {
    /// The output budgeted (`F_y1`, `tm1_acc_x`, ...).
    #[getter]
    fn output(&self) -> String {
        label(&self.report.output)
    }

    /// The output's SI unit (ASDs are in unit/sqrt(Hz)).
    #[getter]
    fn unit(&self) -> &'static str {
        self.report.unit
    }

    /// The ASDs' unit, `unit/sqrt(Hz)`.
    #[getter]
    fn asd_unit(&self) -> String {
        format!("{}/sqrt(Hz)", self.report.unit)
    }

    /// The controller's scheme.
    #[getter]
    fn scheme(&self) -> &'static str {
        self.report.scheme.name()
    }

    /// Whether the thrust noise is "degraded".
    #[getter]
    fn degraded(&self) -> bool {
        self.report.degraded
    }

    /// The band's lower end, Hz.
    #[getter]
    fn freq_min_hz(&self) -> f64 {
        self.report.freq_min_hz
    }

    /// The band's upper end, Hz.
    #[getter]
    fn freq_max_hz(&self) -> f64 {
        self.report.freq_max_hz
    }

    /// RMS over the whole band, in `unit`.
    #[getter]
    fn rms(&self) -> f64 {
        self.report.rms
    }

    /// The log-spaced frequencies, Hz (float64).
    #[getter]
    fn freq_hz<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.report.freq_hz)
    }

    /// The total ASD at each frequency, unit/sqrt(Hz) (float64).
    #[getter]
    fn total_asd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.report.total_asd().into_pyarray(py)
    }

    /// The noise sources, in the columns' order.
    #[getter]
    fn sources(&self) -> Vec<String> {
        self.report.sources.iter().map(label).collect()
    }

    /// Each source's ASD contribution, unit/sqrt(Hz): float64 of shape
    /// (frequencies, sources); the total's square is the sum of the squares.
    #[getter]
    fn contributions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let psd = &self.report.psd;
        let n = self.report.sources.len();
        Array2::from_shape_fn((psd.len(), n), |(k, j)| psd[k][j].sqrt()).into_pyarray(py)
    }

    /// Each source's PSD contribution, unit^2/Hz: float64 of shape
    /// (frequencies, sources).
    #[getter]
    fn psd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let psd = &self.report.psd;
        let n = self.report.sources.len();
        Array2::from_shape_fn((psd.len(), n), |(k, j)| psd[k][j]).into_pyarray(py)
    }

    /// Per decade, the dominant source.
    #[getter]
    fn decades(&self) -> Vec<Decade> {
        self.report
            .decades
            .iter()
            .map(|d| Decade {
                freq_min_hz: d.freq_min_hz,
                freq_max_hz: d.freq_max_hz,
                dominant: label(&d.dominant),
                fraction_of_power: d.fraction_of_power,
                rms: d.rms,
            })
            .collect()
    }

    /// Source `name`'s ASD contribution, unit/sqrt(Hz).
    fn source_asd<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let source = dfacs::scenario::NoiseSource::from_label(name);
        match source.and_then(|source| self.report.source_asd(source)) {
            Some(v) => Ok(v.into_pyarray(py)),
            None => fail(
                py,
                Failure::setting(
                    "name",
                    name,
                    format!(
                        "not a source of this budget: expected one of {}",
                        self.sources().join(", ")
                    ),
                ),
            ),
        }
    }

    /// The RMS over `[lo_hz, hi_hz]` (trapezoid of the total PSD over the
    /// grid intervals inside the band), in `unit`; NaN if no interval of
    /// the grid lies inside it.
    fn band_rms(&self, lo_hz: f64, hi_hz: f64) -> f64 {
        self.report.band_rms(lo_hz, hi_hz)
    }

    fn __str__(&self) -> String {
        let r = &self.report;
        let mut out = format!(
            "budget of {} ({} scheme{}): RMS {:.3e} {} over {}-{} Hz, {} frequencies, {} sources",
            label(&r.output),
            r.scheme.name(),
            if r.degraded { ", degraded thrust" } else { "" },
            r.rms,
            r.unit,
            short_number(r.freq_min_hz),
            short_number(r.freq_max_hz),
            r.freq_hz.len(),
            r.sources.len()
        );
        for d in &r.decades {
            out.push_str(&format!(
                "\n  {}-{} Hz: RMS {:.3e} {}, {:.0} % {}",
                short_number(d.freq_min_hz),
                short_number(d.freq_max_hz),
                d.rms,
                r.unit,
                100.0 * d.fraction_of_power,
                label(&d.dominant)
            ));
        }
        out
    }

    fn __repr__(&self) -> String {
        format!(
            "Budget(output={:?}, scheme={:?}, degraded={}, rms={:e} {}, {} frequencies)",
            label(&self.report.output),
            self.report.scheme.name(),
            if self.report.degraded {
                "True"
            } else {
                "False"
            },
            self.report.rms,
            self.report.unit,
            self.report.freq_hz.len()
        )
    }
}

/// The exact closed-loop noise budget of `output` on `scenario` (what
/// `dfacs budget` computes): `points` log-spaced frequencies over
/// [`freq_min_hz`, `freq_max_hz`] (defaults: ten times the noise
/// low-frequency limit, 0.45 times the sample rate), the `scheme`
/// controller, "degraded" thrust noise if asked, on `threads` workers.
#[pyfunction]
#[pyo3(signature = (scenario, output, scheme = "optimal", degraded = false, freq_min_hz = None, freq_max_hz = None, points = 400, threads = None))]
#[allow(clippy::too_many_arguments)]
fn budget(
    py: Python<'_>,
    scenario: &Scenario,
    output: &str,
    scheme: &str,
    degraded: bool,
    freq_min_hz: Option<f64>,
    freq_max_hz: Option<f64>,
    points: usize,
    threads: Option<usize>,
) -> PyResult<Budget> {
    let s = &scenario.inner;
    run(py, || {
        let output: dfacs::dynamics::LoopOutput = output
            .parse()
            .map_err(dfacs::experiments::ExperimentError::from)?;
        let config = BudgetConfig {
            output,
            scheme: scheme_kind("scheme", scheme)?,
            degraded,
            freq_min_hz,
            freq_max_hz,
            points,
            out: None,
            overwrite: false,
            threads,
        };
        Ok(budgets::compute(s, &config)?)
    })
    .map(|report| Budget { report })
}

/// A Monte Carlo campaign's records, in memory: per realisation (in index
/// order) its dispersed parameters as applied and its metrics, as named
/// float64 columns (NaN where a realisation failed).
#[pyclass(frozen, module = "dfacs._native", name = "Campaign")]
struct Campaign {
    outcome: Outcome,
}

/// A column of optional values as float64, NaN for a missing one.
fn nan_column<'py>(py: Python<'py>, values: &[Option<f64>]) -> Bound<'py, PyArray1<f64>> {
    let values: Vec<f64> = values.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
    values.into_pyarray(py)
}

#[pymethods]
impl Campaign {
    /// The realisation indices, in order (int64).
    #[getter]
    fn index<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let indices: Vec<i64> = self.outcome.indices().iter().map(|&i| i as i64).collect();
        indices.into_pyarray(py)
    }

    /// Whether each realisation succeeded (bool), in index order.
    #[getter]
    fn ok<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let ok: Vec<bool> = self
            .outcome
            .records
            .values()
            .map(|r| r.failure.is_none())
            .collect();
        ok.into_pyarray(py)
    }

    /// The failed realisations: index to reason.
    #[getter]
    fn failures(&self) -> Vec<(u64, String)> {
        self.outcome
            .failures()
            .map(|(i, why)| (i, why.to_string()))
            .collect()
    }

    /// The metric names (`budget_rms:F_y1`, `isolation_residual`), in column order.
    #[getter]
    fn metric_names(&self) -> Vec<String> {
        self.outcome.header.metrics.iter().map(label).collect()
    }

    /// The dispersed key paths, in column order.
    #[getter]
    fn param_names(&self) -> Vec<String> {
        self.outcome.header.params.iter().map(label).collect()
    }

    /// The metric `name` of each realisation (float64, NaN where it failed).
    fn metric<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        match self.outcome.metric_named(name) {
            Some(values) => Ok(nan_column(py, &values)),
            None => fail(
                py,
                Failure::setting(
                    "name",
                    name,
                    format!(
                        "not a metric of this campaign: expected one of {}",
                        self.metric_names().join(", ")
                    ),
                ),
            ),
        }
    }

    /// The unit of the metric `name` (`N`, `m`, `1`).
    fn metric_unit(&self, name: &str) -> Option<String> {
        let metric = dfacs::montecarlo::Metric::from_label(name)?;
        self.outcome.metric_unit(metric).map(str::to_string)
    }

    /// The applied value of the dispersed key `path` in each realisation,
    /// in the key's SI unit (float64, NaN where the draw was not applied).
    fn param<'py>(&self, py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        match self.outcome.param(path) {
            Some(values) => Ok(nan_column(py, &values)),
            None => fail(
                py,
                Failure::setting(
                    "path",
                    path,
                    format!(
                        "not a dispersed key of this campaign: expected one of {}",
                        self.param_names().join(", ")
                    ),
                ),
            ),
        }
    }

    /// Every column by name, as `realizations.csv` has them: `index`,
    /// `param__<path>` for each dispersed key, `metric__<name>` for each metric.
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        out.set_item("index", self.index(py))?;
        for p in &self.outcome.header.params {
            let values = self.outcome.param(p).unwrap_or_default();
            out.set_item(
                dfacs::output::column_name(&["param", p]),
                nan_column(py, &values),
            )?;
        }
        for m in &self.outcome.header.metrics {
            let values = self.outcome.metric_named(m).unwrap_or_default();
            out.set_item(
                dfacs::output::column_name(&["metric", m]),
                nan_column(py, &values),
            )?;
        }
        Ok(out)
    }

    /// The campaign's summary (what `summary.json` holds) as a dict, or None.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.outcome.summary {
            None => Ok(py.None().into_bound(py)),
            Some(s) => {
                let text = serde_json::to_string(s).map_err(|e| {
                    errors::raise(py, Failure::Panic(format!("summary to JSON: {e}")))
                })?;
                py.import("json")?.call_method1("loads", (text,))
            }
        }
    }

    /// The records as a pandas DataFrame, the columns of
    /// `realizations.csv` in its order: `index`, `status` (`ok` or
    /// `failed`), `param__<path>`..., `metric__<name>`... (float64, NaN
    /// where missing), `reason` (None where it succeeded). Needs pandas.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = py.import("pandas").map_err(|_| {
            pyo3::exceptions::PyImportError::new_err(
                "Campaign.to_pandas needs pandas, which is not installed (pip install pandas)",
            )
        })?;
        let columns = self.columns(py)?;
        let table = PyDict::new(py);
        table.set_item("index", columns.get_item("index")?)?;
        let status: Vec<&str> = self
            .outcome
            .records
            .values()
            .map(|r| if r.failure.is_none() { "ok" } else { "failed" })
            .collect();
        table.set_item("status", status)?;
        for (name, values) in columns.iter() {
            if name.extract::<String>()? != "index" {
                table.set_item(name, values)?;
            }
        }
        let reasons: Vec<Option<String>> = self
            .outcome
            .records
            .values()
            .map(|r| r.failure.as_ref().map(|f| f.to_string()))
            .collect();
        table.set_item("reason", reasons)?;
        pandas.call_method1("DataFrame", (table,))
    }

    fn __len__(&self) -> usize {
        self.outcome.records.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Campaign({} realisations, {} failed, params {:?}, metrics {:?})",
            self.outcome.records.len(),
            self.outcome.failures().count(),
            self.outcome.header.params,
            self.outcome.header.metrics
        )
    }
}

/// `realizations` of the campaign in `scenario`'s `[montecarlo]` section
/// (what `dfacs montecarlo` runs), in memory: nothing is written. `seed`
/// overrides the campaign's; `shard=(k, m)` runs the indices i with
/// i % m == k; on `threads` workers (None: one per core). Ctrl-C stops it
/// at the realisations in flight and raises KeyboardInterrupt.
/// `progress(done, total)` (realisations) is called from this thread a few
/// times a second at most, and once at the end.
#[pyfunction]
#[pyo3(signature = (scenario, realizations, seed = None, shard = None, threads = None, progress = None))]
fn montecarlo(
    py: Python<'_>,
    scenario: &Scenario,
    realizations: u64,
    seed: Option<u64>,
    shard: Option<(u64, u64)>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Campaign> {
    if let Some(p) = progress {
        if !p.is_callable() {
            return fail(
                py,
                Failure::setting(
                    "progress",
                    p.repr().map_or("?".into(), |r| r.to_string()),
                    "expected a callable progress(done, total)",
                ),
            );
        }
    }
    let config = CampaignConfig {
        seed,
        shard,
        threads,
        ..CampaignConfig::of(scenario.inner.clone(), realizations)
    };
    let cancel = config.cancel.clone();
    let observer = errors::Progress::default();
    let watch = progress.map(|p| (p, &observer));
    errors::run_watched(py, &cancel, watch, || {
        Ok(campaigns::run(&config, &observer)?)
    })
    .map(|outcome| Campaign { outcome })
}

/// The extension module `dfacs._native`.
#[pymodule(name = "_native")]
fn dfacs_native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Scheme>()?;
    m.add_class::<ClosedLoop>()?;
    m.add_class::<Model>()?;
    m.add_class::<LoopMargins>()?;
    m.add_class::<Budget>()?;
    m.add_class::<Decade>()?;
    m.add_class::<Campaign>()?;
    m.add_function(wrap_pyfunction!(montecarlo, m)?)?;
    m.add_function(wrap_pyfunction!(keys, m)?)?;
    m.add_function(wrap_pyfunction!(scheme, m)?)?;
    m.add_function(wrap_pyfunction!(budget, m)?)?;
    m.add_class::<experiments::SourceShare>()?;
    m.add_function(wrap_pyfunction!(experiments::run_experiment, m)?)?;
    m.add_function(wrap_pyfunction!(experiments::run_regime, m)?)?;
    m.add_function(wrap_pyfunction!(experiments::thrust_share, m)?)?;
    m.add_function(wrap_pyfunction!(experiments::premises, m)?)?;
    m.add_class::<logs::Log>()?;
    m.add_class::<logs::Spectrum>()?;
    m.add_class::<logs::FieldAsdResult>()?;
    m.add_function(wrap_pyfunction!(logs::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::log_asd, m)?)?;
    m.add_function(wrap_pyfunction!(logs::welch, m)?)?;
    m.add_function(wrap_pyfunction!(logs::lpsd, m)?)?;
    Ok(())
}
