//! System identification, first step: how well an injection design can
//! measure named parameters of the true plant, without a time-domain run
//! (issue 30's design comparison).
//!
//! The data model is dfacs's exact closed loop: the true plant (a
//! scenario, parameters `theta`) controlled by a controller and scheme
//! built wholly from a fixed model scenario
//! ([`ClosedLoop::assemble_with_model`]: its decoupling too, so the
//! controller does not move with the truth). A design
//! injects sines `u_l(t) = A_l cos(2 pi f_l t)` on named inputs for
//! `duration_s` seconds; the outputs carry the steady-state response
//! `Re(sum_l A_l H(f_l; theta)[:, l] e^{j 2 pi f_l t})` in the loop's
//! stationary noise, whose one-sided cross-spectral matrix `S(f)` between
//! the observed outputs is the exact noise budget of the same loop
//! (`S = H_n diag(psd) H_n^H` over every noise source). For a sine of
//! amplitude `B` observed for `T` seconds in noise of one-sided PSD `S`
//! the inner product `(a|b) = 4 Re int a~* S^-1 b~ df` is `T Re(X^H S^-1
//! Y)` for the complex amplitudes `X`, `Y` (`(s|s) = B^2 T / S`, the
//! familiar SNR^2), so the Fisher matrix of the design is
//!
//! ```text
//! F_ab = T sum_f Re( X_a(f)^H S(f)^-1 X_b(f) ),   X_a(f) = sum_{l at f} A_l dH(f)[:, l]/dtheta_a
//! ```
//!
//! (lines at one frequency add in phase; distinct frequencies must be
//! resolved by the run, at least `2 / duration_s` apart). The derivatives
//! are exact in the loop's matrices, `dH = dC X B + C X dA X B + C X dB +
//! dD` with `X = (z I - A)^-1`, whose derivatives are central differences
//! over validated scenario edits of the true plant
//! ([`Scenario::with_overrides`]), the controller held fixed. The
//! Cramer-Rao bound of parameter `a` is `sqrt((F^-1)_aa)` (the
//! pseudo-inverse on the identifiable subspace); a direction the Fisher
//! matrix cannot see (smallest eigenvalue of the diagonal-normalised matrix
//! below [`NULL_RATIO`] of the largest, or a correlation beyond
//! [`MAX_CORRELATION`]) is reported as unidentifiable, with the
//! combination of its parameters that the design does measure.
//!
//! ```
//! use dfacs_experiments::identify::{self, DesignConfig, Line, Parameter};
//! use dfacs_scenario::Scenario;
//!
//! # fn main() -> anyhow::Result<()> {
//! let nominal = Scenario::nominal();
//! let config = DesignConfig {
//!     lines: vec![Line::new("inj_F_x1", 1e-9, 0.01)],
//!     outputs: vec!["x1_ifo".into()],
//!     parameters: vec![Parameter::new("es_gain_tm1_x", "actuation.tm1_gain[0]", 1e-4)],
//!     ..DesignConfig::new(3600.0)
//! };
//! let report = identify::design(&nominal, &nominal, &config)?;
//! let sigma = report.parameters[0].crb_sigma.unwrap();
//! // A 1 nN sine for an hour, seen in x1 through the thrust noise's jitter:
//! // the gain to better than 1 %.
//! assert!(sigma > 0.0 && sigma < 0.01, "{sigma}");
//! # Ok(())
//! # }
//! ```

use dfacs_dynamics::{ClosedLoop, ResponseMap};
use dfacs_geometry::{Scheme, SchemeKind};
use dfacs_scenario::toml::Value;
use dfacs_scenario::{keys, Override, Scenario};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

use crate::budget::Sources;
use crate::error::{ExperimentError, Result};

/// Smallest eigenvalue over the largest of the diagonal-normalised Fisher
/// matrix below which its eigenvector is a direction the design cannot see.
pub const NULL_RATIO: f64 = 1e-10;

/// Longest observation time, s (32 years, as a scenario's durations).
pub const MAX_DURATION_S: f64 = 1e9;

/// Correlation beyond which two parameters are reported as not separated.
pub const MAX_CORRELATION: f64 = 0.999;

/// A parameter of the true plant: a scenario key (an element of an array
/// or matrix key allowed: `actuation.tm1_gain[0]`) and the step of its
/// central difference, in the key's unit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameter {
    /// Name in the report (`thrust_gain_F_X`).
    pub name: String,
    /// Scenario key path.
    pub key: String,
    /// Central-difference step, in the key's unit (> 0).
    pub step: f64,
}

impl Parameter {
    /// `name` for the scenario key `key`, differentiated with step `step`.
    pub fn new(name: impl Into<String>, key: impl Into<String>, step: f64) -> Parameter {
        Parameter {
            name: name.into(),
            key: key.into(),
            step,
        }
    }

    /// The parameters issue 30 starts with: the micro-thrust gain along X,
    /// TM1's electrostatic gain along x, the IFO cross-talk x1 -> x12, the
    /// x stiffness of each TM (no effect unless `stiffness.enabled`) and
    /// the opening angle. Steps of 1e-4 of the gains, of the stiffness and
    /// of the angle, 1e-2 of the cross-talk's range (it enters the loop
    /// linearly: a larger step only rounds less).
    pub fn standard() -> Vec<Parameter> {
        vec![
            Parameter::new("thrust_gain_F_X", "actuation.thrust_force_gain[0]", 1e-4),
            Parameter::new("es_gain_tm1_x", "actuation.tm1_gain[0]", 1e-4),
            Parameter::new("ifo_x1_to_x12", "sensing.ifo_x1_to_x12", 1e-3),
            Parameter::new(
                "stiffness_tm1_x_per_s2",
                "stiffness.tm1.diagonal_per_s2[0]",
                2e-10,
            ),
            Parameter::new(
                "stiffness_tm2_x_per_s2",
                "stiffness.tm2.diagonal_per_s2[0]",
                2e-10,
            ),
            Parameter::new("opening_angle_deg", "geometry.opening_angle_deg", 6e-3),
        ]
    }
}

/// One sine of a design: `amplitude cos(2 pi freq_hz t)` on `input`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Line {
    /// A closed-loop input: an actuator injection `inj_<command>`
    /// (`inj_F_X`, N; `inj_N_z1`, N m), an attitude guidance `guidance_*`
    /// (rad), or a set-point `setpoint_x1` / `setpoint_x12` (m: the x1
    /// reading's, or the differential x12 = x2 - x1's, target).
    pub input: String,
    /// Amplitude, in the input's unit (N, N m, rad or m).
    pub amplitude: f64,
    /// Frequency, Hz (0 to Nyquist, exclusive).
    pub freq_hz: f64,
}

impl Line {
    /// `amplitude cos(2 pi freq_hz t)` on `input`.
    pub fn new(input: impl Into<String>, amplitude: f64, freq_hz: f64) -> Line {
        Line {
            input: input.into(),
            amplitude,
            freq_hz,
        }
    }
}

/// A design to evaluate and the parameters to bound.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignConfig {
    /// The sines injected together.
    pub lines: Vec<Line>,
    /// Observation time, s.
    pub duration_s: f64,
    /// The closed-loop outputs observed (`x1_ifo`, `x2_ifo`, `F_X`, ...).
    pub outputs: Vec<String>,
    /// The parameters of the true plant to bound.
    pub parameters: Vec<Parameter>,
    /// Scheme of the controller.
    pub scheme: SchemeKind,
    /// "Degraded stability" thrust noise.
    pub degraded: bool,
}

impl DesignConfig {
    /// No lines yet, `duration_s` of data, the IFO x readings observed,
    /// [`Parameter::standard`], the optimal scheme, nominal noise.
    pub fn new(duration_s: f64) -> DesignConfig {
        DesignConfig {
            lines: Vec::new(),
            duration_s,
            outputs: vec!["x1_ifo".into(), "x2_ifo".into()],
            parameters: Parameter::standard(),
            scheme: SchemeKind::Optimal,
            degraded: false,
        }
    }
}

/// The bound of one parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParameterBound {
    /// Its name.
    pub name: String,
    /// Its scenario key.
    pub key: String,
    /// Its unit (the key's).
    pub unit: &'static str,
    /// Its value in the true plant.
    pub value: f64,
    /// Cramer-Rao standard deviation, in its unit; `None` when the design
    /// cannot identify it (it is part of an [`Unidentified`] direction).
    pub crb_sigma: Option<f64>,
}

/// A linear combination `sum_i weights[i] theta_i` of the parameters and
/// its Cramer-Rao standard deviation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Combination {
    /// One weight per parameter (config order), in 1 per its unit.
    pub weights: Vec<f64>,
    /// CRB standard deviation of the combination.
    pub sigma: f64,
}

/// Parameters the design cannot measure, and what it measures of them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unidentified {
    /// Why: `no effect` (the data do not depend on the parameter), `null
    /// direction` (eigenvalues of the diagonal-normalised Fisher matrix
    /// below [`NULL_RATIO`] of the largest) or `correlated` (|rho| >
    /// [`MAX_CORRELATION`]).
    pub reason: &'static str,
    /// The largest such eigenvalue over the largest eigenvalue, or |rho|
    /// (0 for `no effect`).
    pub measure: f64,
    /// The parameters involved.
    pub parameters: Vec<String>,
    /// A basis of the directions the data do not see: changes of the
    /// parameters (each in its unit, config order) that leave the data
    /// alone to first order, scaled so that the largest `|d theta_i|
    /// sqrt(F_ii)` is 1.
    pub unseen: Vec<Vec<f64>>,
    /// The combinations of the involved parameters the design does
    /// measure (eigenvectors of the Fisher matrix), best measured first;
    /// empty for `no effect`.
    pub identifiable: Vec<Combination>,
}

/// The design comparison's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DesignReport {
    /// Per parameter, in the config's order.
    pub parameters: Vec<ParameterBound>,
    /// The Fisher matrix, in the parameters' units (row-major).
    pub fisher: Vec<Vec<f64>>,
    /// The correlation matrix of the CRB covariance (identifiable
    /// parameters; `None` where a parameter is not).
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Condition number of the diagonal-normalised Fisher matrix
    /// (largest over smallest eigenvalue; infinite when a direction is
    /// unseen, the ratio then being rounding).
    pub condition: f64,
    /// The directions the design cannot measure.
    pub unidentified: Vec<Unidentified>,
    /// The design's lines.
    pub lines: Vec<Line>,
    /// Its observation time, s.
    pub duration_s: f64,
    /// The outputs observed.
    pub outputs: Vec<String>,
}

impl DesignReport {
    /// The bound of the parameter named `name`.
    pub fn parameter(&self, name: &str) -> Option<&ParameterBound> {
        self.parameters.iter().find(|p| p.name == name)
    }
}

/// The closed-loop input of a line and the sign of its amplitude there: a
/// set-point `r` on a reading is a sensor offset of `-r`.
fn line_input(cl: &ClosedLoop, i: usize, line: &Line) -> Result<(usize, f64)> {
    let (name, sign) = match line.input.as_str() {
        "setpoint_x1" => ("noise_x1_ifo", -1.0),
        "setpoint_x12" => ("noise_x2_ifo", -1.0),
        other if other.starts_with("inj_") || other.starts_with("guidance_") => (other, 1.0),
        other => {
            return Err(ExperimentError::setting(
                "lines",
                other,
                format!(
                    "lines[{i}].input: expected an actuator injection `inj_<command>` \
                     (`inj_F_X`, `inj_N_z1`), a guidance `guidance_Theta`/`_H`/`_Phi`, or a \
                     set-point `setpoint_x1`/`setpoint_x12`"
                ),
            ))
        }
    };
    let index = cl.input(name).map_err(|_| {
        ExperimentError::setting(
            "lines",
            &line.input,
            format!("lines[{i}].input: the closed loop has no input `{name}`"),
        )
    })?;
    Ok((index, sign))
}

/// The distinct frequencies of the design and, per frequency, its lines.
fn frequencies(config: &DesignConfig, nyquist_hz: f64) -> Result<Vec<(f64, Vec<usize>)>> {
    let t = config.duration_s;
    if !(t.is_finite() && t > 0.0 && t <= MAX_DURATION_S) {
        return Err(ExperimentError::setting(
            "duration_s",
            t,
            format!("expected an observation time above 0 s and at most {MAX_DURATION_S:e} s"),
        ));
    }
    if config.lines.is_empty() {
        return Err(ExperimentError::setting(
            "lines",
            "[]",
            "expected at least one line",
        ));
    }
    let mut out: Vec<(f64, Vec<usize>)> = Vec::new();
    for (i, l) in config.lines.iter().enumerate() {
        if !(l.freq_hz.is_finite() && l.freq_hz > 0.0 && l.freq_hz < nyquist_hz) {
            return Err(ExperimentError::setting(
                "lines",
                l.freq_hz,
                format!("lines[{i}].freq_hz: expected a frequency between 0 and {nyquist_hz} Hz (Nyquist)"),
            ));
        }
        if !(l.amplitude.is_finite() && l.amplitude > 0.0 && l.amplitude <= 1.0) {
            return Err(ExperimentError::setting(
                "lines",
                l.amplitude,
                format!(
                    "lines[{i}].amplitude: expected an amplitude above 0 and at most 1 in the \
                     input's unit (the loop is linearised)"
                ),
            ));
        }
        match out.iter_mut().find(|(f, _)| *f == l.freq_hz) {
            Some((_, members)) => members.push(i),
            None => {
                if let Some((f, _)) = out.iter().find(|(f, _)| (f - l.freq_hz).abs() < 2.0 / t) {
                    return Err(ExperimentError::setting(
                        "lines",
                        l.freq_hz,
                        format!(
                            "lines[{i}].freq_hz: {f} Hz and {} Hz are closer than 2 / duration_s \
                             = {} Hz: expected lines the run resolves (or equal frequencies)",
                            l.freq_hz,
                            2.0 / t
                        ),
                    ));
                }
                out.push((l.freq_hz, vec![i]));
            }
        }
    }
    let slowest = out.iter().map(|(f, _)| *f).fold(f64::INFINITY, f64::min);
    if t * slowest < 1.0 {
        return Err(ExperimentError::setting(
            "duration_s",
            t,
            format!(
                "expected at least one period of the slowest line, {} s",
                1.0 / slowest
            ),
        ));
    }
    Ok(out)
}

/// A parameter's base key and array indices.
fn split_key(path: &str) -> (&str, Vec<usize>) {
    match path.find('[') {
        None => (path, Vec::new()),
        Some(i) => {
            let indices = path[i..]
                .split(['[', ']'])
                .filter(|s| !s.is_empty())
                .filter_map(|s| s.parse().ok())
                .collect();
            (&path[..i], indices)
        }
    }
}

/// The value of parameter `p` in `s`, and its key's unit.
fn value_of(s: &Scenario, i: usize, p: &Parameter) -> Result<(f64, &'static str)> {
    let (base, indices) = split_key(&p.key);
    let refuse = |why: &str| {
        ExperimentError::setting("parameters", &p.key, format!("parameters[{i}].key: {why}"))
    };
    let key = keys::key(base).ok_or_else(|| refuse("not a scenario key"))?;
    let mut v = key
        .read(s)
        .ok_or_else(|| refuse("the scenario has no value for it"))?;
    for k in &indices {
        v = match v {
            Value::Array(mut a) if *k < a.len() => a.swap_remove(*k),
            _ => return Err(refuse("an index outside the key's array")),
        };
    }
    let value = v
        .as_float()
        .ok_or_else(|| refuse("expected a key (or element) holding one number"))?;
    if !(p.step.is_finite() && p.step > 0.0) {
        return Err(ExperimentError::setting(
            "parameters",
            p.step,
            format!(
                "parameters[{i}].step: expected a step above 0 in {}",
                key.unit
            ),
        ));
    }
    Ok((value, key.unit))
}

/// `s` with parameter `p` set to `value`: the whole key written (an
/// element of an array that the file does not hold is set with the rest
/// at their read-back values), validated again.
fn with_value(s: &Scenario, p: &Parameter, value: f64) -> Result<Scenario> {
    let (base, indices) = split_key(&p.key);
    let key = keys::key(base).expect("checked by value_of");
    let mut whole = key.read(s).expect("checked by value_of");
    let mut slot = &mut whole;
    for k in &indices {
        slot = match slot {
            Value::Array(a) => &mut a[*k],
            _ => unreachable!("checked by value_of"),
        };
    }
    *slot = Value::Float(value);
    Ok(s.with_overrides(&[Override::new(base, whole).by(format!("parameter {}", p.name))])?)
}

/// The response of the nominal loop at one frequency, ready for the
/// derivatives: the LU of `z I - A` and `(z I - A)^-1 B` on the lines' inputs.
struct Point {
    lu: nalgebra::LU<Complex<f64>, nalgebra::Dyn, nalgebra::Dyn>,
    x_b: DMatrix<Complex<f64>>,
}

fn complex(m: &DMatrix<f64>) -> DMatrix<Complex<f64>> {
    m.map(|v| Complex::new(v, 0.0))
}

/// The selected columns and rows of the loop's matrices:
/// `(A, B[:, inputs], C[outputs, :], D[outputs, inputs])`.
type Selected = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

fn selected(cl: &ClosedLoop, inputs: &[usize], outputs: &[usize]) -> Selected {
    (
        cl.a.clone(),
        cl.b.select_columns(inputs),
        cl.c.select_rows(outputs),
        cl.d.select_rows(outputs).select_columns(inputs),
    )
}

/// `dH(f) = dC X B + C X dA X B + C X dB + dD` with `X = (z I - A)^-1`:
/// the derivative of the response from the derivatives of the loop's
/// matrices, which central differences give to the rounding of their
/// entries (a difference of two responses would lose the digits the loop's
/// feedback cancels).
fn response_derivative(nominal: &Selected, point: &Point, d: &Selected) -> DMatrix<Complex<f64>> {
    let (_, _, c, _) = nominal;
    let (da, db, dc, dd) = d;
    let rhs = complex(da) * &point.x_b + complex(db);
    let y = point
        .lu
        .solve(&rhs)
        .expect("z I - A is regular off the loop's poles");
    complex(dc) * &point.x_b + complex(c) * y + complex(dd)
}

/// The Fisher matrix, Cramer-Rao bounds and unidentifiable directions of
/// `config`'s design on the true plant `truth` controlled as the `model`
/// scenario believes ([`ClosedLoop::assemble_with_model`]); the noise is
/// `truth`'s.
///
/// Errors name the config field (`lines`, `duration_s`, `outputs`,
/// `parameters`) or the scenario key a step refuses.
pub fn design(truth: &Scenario, model: &Scenario, config: &DesignConfig) -> Result<DesignReport> {
    let nyquist = 0.5 * truth.simulation().dfacs_rate_hz;
    let freqs = frequencies(config, nyquist)?;
    if config.parameters.is_empty() {
        return Err(ExperimentError::setting(
            "parameters",
            "[]",
            "expected at least one parameter",
        ));
    }
    let scheme = Scheme::build(config.scheme, model.geometry());
    let cl0 = ClosedLoop::assemble_with_model(truth, model, &scheme)?;
    cl0.check_stability()?;
    let mut line_inputs = Vec::with_capacity(config.lines.len());
    for (i, l) in config.lines.iter().enumerate() {
        line_inputs.push(line_input(&cl0, i, l)?);
    }
    let inputs: Vec<usize> = line_inputs.iter().map(|(k, _)| *k).collect();
    if config.outputs.is_empty() {
        return Err(ExperimentError::setting(
            "outputs",
            "[]",
            "expected at least one observed output",
        ));
    }
    let mut outputs = Vec::with_capacity(config.outputs.len());
    for (i, o) in config.outputs.iter().enumerate() {
        outputs.push(cl0.output(o).map_err(|_| {
            ExperimentError::setting(
                "outputs",
                o,
                format!("outputs[{i}]: not an output of the closed loop (`x1_ifo`, `F_X`, ...)"),
            )
        })?);
    }

    // Noise: the whole cross-spectral matrix of the observed outputs, and
    // its Cholesky factor per frequency.
    let sources = Sources::new(&cl0, truth, config.degraded)?;
    let noise_map = ResponseMap::new(&cl0, &sources.inputs, &outputs);
    let mut factors = Vec::with_capacity(freqs.len());
    for (f, _) in &freqs {
        let h = noise_map.at(*f);
        let psd = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            sources.inputs.len(),
            (0..sources.inputs.len()).map(|j| Complex::new(sources.psd(j, *f), 0.0)),
        ));
        let s = &h * psd * h.adjoint();
        let chol = s.clone().cholesky().ok_or_else(|| {
            ExperimentError::setting(
                "outputs",
                config.outputs.join(", "),
                format!(
                    "their noise cross-spectral matrix at {f} Hz is singular: expected outputs \
                     whose noises are not linear combinations of each other"
                ),
            )
        })?;
        factors.push(chol);
    }

    // The nominal loop at each frequency.
    let nominal = selected(&cl0, &inputs, &outputs);
    let points: Vec<Point> = freqs
        .iter()
        .map(|(f, _)| {
            let z = Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * f * cl0.dt_s);
            let m = DMatrix::from_fn(cl0.a.nrows(), cl0.a.ncols(), |i, j| {
                let diagonal = if i == j { z } else { Complex::new(0.0, 0.0) };
                diagonal - Complex::new(cl0.a[(i, j)], 0.0)
            });
            let lu = m.lu();
            let x_b = lu
                .solve(&complex(&nominal.1))
                .expect("z I - A is regular off the loop's poles");
            Point { lu, x_b }
        })
        .collect();

    // Central differences of the loop's matrices over edits of the true
    // plant, the controller held fixed.
    let n = config.parameters.len();
    let mut values = Vec::with_capacity(n);
    let mut units = Vec::with_capacity(n);
    // whitened[a][k]: L^-1 X_a at frequency k (S = L L^H).
    let mut whitened: Vec<Vec<DMatrix<Complex<f64>>>> = Vec::with_capacity(n);
    for (i, p) in config.parameters.iter().enumerate() {
        let (v, unit) = value_of(truth, i, p)?;
        values.push(v);
        units.push(unit);
        let side = |value: f64| -> Result<Selected> {
            let s = with_value(truth, p, value)?;
            let cl = ClosedLoop::assemble_with_model(&s, model, &scheme)?;
            if cl.a.shape() != cl0.a.shape() {
                return Err(ExperimentError::Analysis(format!(
                    "parameter {}: the loop's states change with it; expected a parameter of \
                     the plant's values, not of its structure",
                    p.name
                )));
            }
            Ok(selected(&cl, &inputs, &outputs))
        };
        let (plus, minus) = (side(v + p.step)?, side(v - p.step)?);
        let h2 = 2.0 * p.step;
        let d: Selected = (
            (&plus.0 - &minus.0) / h2,
            (&plus.1 - &minus.1) / h2,
            (&plus.2 - &minus.2) / h2,
            (&plus.3 - &minus.3) / h2,
        );
        let per_freq = freqs
            .iter()
            .enumerate()
            .map(|(k, (_, members))| {
                let dh = response_derivative(&nominal, &points[k], &d);
                let mut x = DMatrix::<Complex<f64>>::zeros(outputs.len(), 1);
                for &l in members {
                    let a = config.lines[l].amplitude * line_inputs[l].1;
                    x += dh.column(l) * Complex::new(a, 0.0);
                }
                factors[k]
                    .l()
                    .solve_lower_triangular(&x)
                    .expect("a Cholesky factor is regular")
            })
            .collect();
        whitened.push(per_freq);
    }
    let fisher = DMatrix::from_fn(n, n, |a, b| {
        config.duration_s
            * (0..freqs.len())
                .map(|k| (whitened[a][k].adjoint() * &whitened[b][k])[(0, 0)].re)
                .sum::<f64>()
    });
    Ok(analyse(config, fisher, values, units))
}

/// Bounds, correlations and unidentifiable directions of a Fisher matrix.
fn analyse(
    config: &DesignConfig,
    fisher: DMatrix<f64>,
    values: Vec<f64>,
    units: Vec<&'static str>,
) -> DesignReport {
    let n = fisher.nrows();
    let params = &config.parameters;
    let diag: Vec<f64> = (0..n).map(|i| fisher[(i, i)]).collect();
    let largest = diag.iter().cloned().fold(0.0, f64::max);
    // A parameter the data does not depend on at all is left out of the
    // normalised analysis.
    let seen: Vec<usize> = (0..n)
        .filter(|&i| diag[i] > NULL_RATIO * NULL_RATIO * largest && diag[i] > 0.0)
        .collect();
    let mut unidentified = Vec::new();
    for i in (0..n).filter(|i| !seen.contains(i)) {
        let mut unseen = vec![0.0; n];
        unseen[i] = 1.0;
        unidentified.push(Unidentified {
            reason: "no effect",
            measure: 0.0,
            parameters: vec![params[i].name.clone()],
            unseen: vec![unseen],
            identifiable: Vec::new(),
        });
    }
    let m = seen.len();
    let scale: Vec<f64> = seen.iter().map(|&i| 1.0 / diag[i].sqrt()).collect();
    let normalised = DMatrix::from_fn(m, m, |a, b| {
        fisher[(seen[a], seen[b])] * scale[a] * scale[b]
    });
    let mut covariance = DMatrix::<f64>::zeros(n, n);
    let mut blind = vec![false; n];
    let mut condition = f64::INFINITY;
    let mut pseudo = DMatrix::<f64>::zeros(m, m);
    let mut nulls: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut measured: Vec<(f64, Vec<f64>)> = Vec::new();
    if m > 0 {
        let eig = normalised.clone().symmetric_eigen();
        let lmax = eig.eigenvalues.max();
        let lmin = eig.eigenvalues.min();
        if unidentified.is_empty() && lmin > NULL_RATIO * lmax {
            condition = lmax / lmin;
        }
        for k in 0..m {
            let l = eig.eigenvalues[k];
            let v = eig.eigenvectors.column(k);
            if l > NULL_RATIO * lmax {
                pseudo += v * v.transpose() / l;
                measured.push((l, v.iter().copied().collect()));
            } else {
                nulls.push((l / lmax, v.iter().copied().collect()));
            }
        }
    }
    let to_units = |v: &[f64]| -> Vec<f64> {
        let biggest = v.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let mut out = vec![0.0; n];
        for a in 0..m {
            out[seen[a]] = scale[a] * v[a] / biggest;
        }
        out
    };
    // A combination u . (theta / scale) of variance `var`, written in the
    // parameters' units with its largest |u_a| 1.
    let combination = |u: &[f64], var: f64| -> Combination {
        let biggest = u.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let mut weights = vec![0.0; n];
        for a in 0..m {
            weights[seen[a]] = u[a] / biggest / scale[a];
        }
        Combination {
            weights,
            sigma: var.sqrt() / biggest,
        }
    };
    if !nulls.is_empty() {
        let involved: Vec<usize> = (0..m)
            .filter(|&a| nulls.iter().any(|(_, v)| v[a].abs() > 1e-6))
            .collect();
        for &a in &involved {
            blind[seen[a]] = true;
        }
        let mut identifiable: Vec<Combination> = measured
            .iter()
            .filter(|(_, u)| involved.iter().any(|&a| u[a].abs() > 1e-6))
            .map(|(l, u)| combination(u, 1.0 / l))
            .collect();
        identifiable.sort_by(|a, b| a.sigma.total_cmp(&b.sigma));
        unidentified.push(Unidentified {
            reason: "null direction",
            measure: nulls.iter().map(|(r, _)| *r).fold(f64::MIN, f64::max),
            parameters: involved
                .iter()
                .map(|&a| params[seen[a]].name.clone())
                .collect(),
            unseen: nulls.iter().map(|(_, v)| to_units(v)).collect(),
            identifiable,
        });
    }
    for a in 0..m {
        for b in 0..m {
            covariance[(seen[a], seen[b])] = pseudo[(a, b)] * scale[a] * scale[b];
        }
    }
    for i in (0..n).filter(|i| !seen.contains(i)) {
        blind[i] = true;
    }
    let sigma = |i: usize| (!blind[i]).then(|| covariance[(i, i)].sqrt());
    let correlation: Vec<Vec<Option<f64>>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    (!blind[i] && !blind[j]).then(|| {
                        covariance[(i, j)] / (covariance[(i, i)] * covariance[(j, j)]).sqrt()
                    })
                })
                .collect()
        })
        .collect();
    // Pairs measured only together: the pair's worst-measured direction is
    // unseen, its best-measured one identifiable.
    for i in 0..n {
        for j in i + 1..n {
            let Some(rho) = correlation[i][j] else {
                continue;
            };
            if rho.abs() <= MAX_CORRELATION {
                continue;
            }
            let a = seen.iter().position(|&s| s == i).expect("identifiable");
            let b = seen.iter().position(|&s| s == j).expect("identifiable");
            let pair = DMatrix::from_fn(2, 2, |r, c| pseudo[([a, b][r], [a, b][c])]);
            let e = pair.symmetric_eigen();
            let (worst, best) = if e.eigenvalues[0] > e.eigenvalues[1] {
                (0, 1)
            } else {
                (1, 0)
            };
            let along = |k: usize| {
                let mut v = vec![0.0; m];
                v[a] = e.eigenvectors[(0, k)];
                v[b] = e.eigenvectors[(1, k)];
                v
            };
            unidentified.push(Unidentified {
                reason: "correlated",
                measure: rho.abs(),
                parameters: vec![params[i].name.clone(), params[j].name.clone()],
                unseen: vec![to_units(&along(worst))],
                identifiable: vec![combination(&along(best), e.eigenvalues[best])],
            });
        }
    }
    DesignReport {
        parameters: (0..n)
            .map(|i| ParameterBound {
                name: params[i].name.clone(),
                key: params[i].key.clone(),
                unit: units[i],
                value: values[i],
                crb_sigma: sigma(i),
            })
            .collect(),
        fisher: (0..n)
            .map(|i| (0..n).map(|j| fisher[(i, j)]).collect())
            .collect(),
        correlation,
        condition,
        unidentified,
        lines: config.lines.clone(),
        duration_s: config.duration_s,
        outputs: config.outputs.clone(),
    }
}
