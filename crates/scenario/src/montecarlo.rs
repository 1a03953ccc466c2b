//! Monte Carlo campaigns: the `[montecarlo]` section of a scenario file.
//!
//! ```toml
//! [montecarlo]
//! seed = 42                                # campaign seed of every draw and noise stream
//! work = ["budget_rms", "isolation_residual"]
//! outputs = ["tm1_x"]                      # outputs of the band-RMS works
//! band_hz = [1.0e-3, 0.1]
//!
//! [[montecarlo.dispersion]]
//! path = "geometry.opening_angle_deg"      # any numeric scenario value, `a.b[i][j]`
//! distribution = "uniform"                 # fixed | uniform | normal | truncated_normal | log_uniform
//! low = 59.0
//! high = 61.0
//! ```
//!
//! Parameters of each distribution: `fixed` takes `value`; `uniform` and
//! `log_uniform` take `low < high` (`low > 0` for `log_uniform`); `normal`
//! takes `mean` and `sigma > 0`; `truncated_normal` takes `mean`,
//! `sigma > 0` and the interval `low < high`. Every path must name a
//! numeric key of the file (integer keys get the draw rounded to the
//! nearest integer) that the validated [`Scenario`] carries, so the applied
//! value can be read back ([`read_back`]).
//!
//! A draw is applied by patching the file's value tree and validating it
//! again ([`Campaign::apply`]): every consumer sees the dispersed scenario,
//! and a draw outside a key's valid range is a [`ScenarioError`] naming the
//! key. What the work (`work`, `outputs`, ...) means is up to the program
//! running the campaign; this module only checks the values' types and
//! ranges.

use serde::Deserialize;

use crate::{Scenario, ScenarioError};
use dfacs_geometry::TestMass;

/// `[montecarlo]` as written in the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloFile {
    /// Campaign seed (default: `simulation.seed`).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Per-realisation work: names of metric sets.
    pub work: Vec<String>,
    /// Scheme of the controller (default `optimal`).
    #[serde(default)]
    pub scheme: Option<String>,
    /// Outputs whose band RMS (and ASD) the band-RMS works report.
    #[serde(default)]
    pub outputs: Vec<String>,
    /// Band of the band-RMS metrics, Hz (default: 1e-3 to 0.1 Hz).
    #[serde(default, deserialize_with = "crate::file::exact::option_array")]
    pub band_hz: Option<[f64; 2]>,
    /// "Degraded stability" thrust noise.
    #[serde(default)]
    pub degraded: bool,
    /// Log-spaced frequencies of the frequency-domain band RMS (default 200).
    #[serde(default)]
    pub frequency_points: Option<usize>,
    /// Analysed length of a time-domain run (default `simulation.duration_s`).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Simulated time before the analysis starts (default: three slowest
    /// loop time constants, chosen by the program).
    #[serde(default)]
    pub settle_s: Option<f64>,
    /// Welch segment length of time-domain spectra, samples (default 1024).
    #[serde(default)]
    pub segment_len: Option<usize>,
    /// Realisations stepped together in the batched engine (default 8).
    #[serde(default)]
    pub batch: Option<usize>,
    /// The dispersed parameters.
    #[serde(default)]
    pub dispersion: Vec<DispersionFile>,
}

/// One `[[montecarlo.dispersion]]` entry as written in the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DispersionFile {
    /// Dotted key path with indices, `noise.grs.position_floor_m_per_sqrt_hz[2]`.
    pub path: String,
    /// `fixed`, `uniform`, `normal`, `truncated_normal` or `log_uniform`.
    pub distribution: String,
    /// `fixed`: the value.
    #[serde(default)]
    pub value: Option<f64>,
    /// Lower bound (`uniform`, `log_uniform`, `truncated_normal`).
    #[serde(default)]
    pub low: Option<f64>,
    /// Upper bound (`uniform`, `log_uniform`, `truncated_normal`).
    #[serde(default)]
    pub high: Option<f64>,
    /// Mean (`normal`, `truncated_normal`).
    #[serde(default)]
    pub mean: Option<f64>,
    /// Standard deviation (`normal`, `truncated_normal`).
    #[serde(default)]
    pub sigma: Option<f64>,
}

/// A validated distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Always `value`.
    Fixed {
        /// The value.
        value: f64,
    },
    /// Uniform on `[low, high)`.
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Normal.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sigma: f64,
    },
    /// Normal restricted to `[low, high]` (rejection from the normal).
    TruncatedNormal {
        /// Mean of the untruncated normal.
        mean: f64,
        /// Its standard deviation.
        sigma: f64,
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// `exp` of a uniform on `[ln low, ln high)`.
    LogUniform {
        /// Lower bound, > 0.
        low: f64,
        /// Upper bound.
        high: f64,
    },
}

/// Draws tried by a truncated normal before the draw is declared failed.
pub const TRUNCATED_NORMAL_TRIES: usize = 1_000_000;

impl Distribution {
    /// One draw from `uniform` (values in `[0, 1)`) and `normal` (standard
    /// normal) sample sources; `None` when a truncated normal finds no
    /// value in its interval within [`TRUNCATED_NORMAL_TRIES`] draws.
    pub fn sample(
        &self,
        uniform: &mut dyn FnMut() -> f64,
        normal: &mut dyn FnMut() -> f64,
    ) -> Option<f64> {
        match *self {
            Distribution::Fixed { value } => Some(value),
            Distribution::Uniform { low, high } => Some(low + (high - low) * uniform()),
            Distribution::Normal { mean, sigma } => Some(mean + sigma * normal()),
            Distribution::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } => (0..TRUNCATED_NORMAL_TRIES)
                .map(|_| mean + sigma * normal())
                .find(|v| (low..=high).contains(v)),
            Distribution::LogUniform { low, high } => {
                let (a, b) = (low.ln(), high.ln());
                Some((a + (b - a) * uniform()).exp())
            }
        }
    }

    /// The value below which a fraction `q` of draws falls (the truncated
    /// normal: the normal's quantile clamped to the interval, a probe).
    pub fn quantile(&self, q: f64) -> f64 {
        let z = normal_quantile(q);
        match *self {
            Distribution::Fixed { value } => value,
            Distribution::Uniform { low, high } => low + (high - low) * q,
            Distribution::Normal { mean, sigma } => mean + sigma * z,
            Distribution::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } => (mean + sigma * z).clamp(low, high),
            Distribution::LogUniform { low, high } => {
                let (a, b) = (low.ln(), high.ln());
                (a + (b - a) * q).exp()
            }
        }
    }

    /// Its parameters by their key names (`low`, `high`, `mean`, `sigma`,
    /// `value`).
    pub fn parameters(&self) -> Vec<(&'static str, f64)> {
        match *self {
            Distribution::Fixed { value } => vec![("value", value)],
            Distribution::Uniform { low, high } | Distribution::LogUniform { low, high } => {
                vec![("low", low), ("high", high)]
            }
            Distribution::Normal { mean, sigma } => vec![("mean", mean), ("sigma", sigma)],
            Distribution::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } => vec![
                ("mean", mean),
                ("sigma", sigma),
                ("low", low),
                ("high", high),
            ],
        }
    }

    /// The name used in the file.
    pub fn name(&self) -> &'static str {
        match self {
            Distribution::Fixed { .. } => "fixed",
            Distribution::Uniform { .. } => "uniform",
            Distribution::Normal { .. } => "normal",
            Distribution::TruncatedNormal { .. } => "truncated_normal",
            Distribution::LogUniform { .. } => "log_uniform",
        }
    }
}

/// One validated dispersed parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Dispersion {
    /// Key path as written (`geometry.opening_angle_deg`).
    pub path: String,
    /// Its distribution.
    pub distribution: Distribution,
    /// Whether the key holds an integer in the file (draws are rounded).
    pub integer: bool,
}

/// A validated `[montecarlo]` section and the file's value tree to patch.
#[derive(Debug, Clone, PartialEq)]
pub struct Campaign {
    /// Campaign seed.
    pub seed: u64,
    /// Per-realisation work names, as written (checked by the program).
    pub work: Vec<String>,
    /// Controller scheme name, as written (default `optimal`).
    pub scheme: String,
    /// Outputs of the band-RMS works, as written.
    pub outputs: Vec<String>,
    /// Band of the band-RMS metrics, Hz.
    pub band_hz: [f64; 2],
    /// "Degraded stability" thrust noise.
    pub degraded: bool,
    /// Frequencies of the frequency-domain band RMS.
    pub frequency_points: usize,
    /// Analysed length of a time-domain run, s.
    pub duration_s: f64,
    /// Simulated time before the analysis, s (`None`: the program's default).
    pub settle_s: Option<f64>,
    /// Welch segment length, samples.
    pub segment_len: usize,
    /// Realisations per batch of the time-domain engine.
    pub batch: usize,
    /// The dispersed parameters, in file order.
    pub dispersions: Vec<Dispersion>,
    /// The file's value tree without `[montecarlo]`.
    base: toml::Table,
    /// The file name errors report.
    source: String,
}

/// A parsed key path: table keys, each with its array indices.
pub(crate) type Path = Vec<(String, Vec<usize>)>;

pub(crate) fn parse_path(path: &str) -> Option<Path> {
    let mut out = Vec::new();
    for segment in path.split('.') {
        let (name, mut rest) = match segment.find('[') {
            Some(i) => (&segment[..i], &segment[i..]),
            None => (segment, ""),
        };
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return None;
        }
        let mut indices = Vec::new();
        while !rest.is_empty() {
            let close = rest.find(']')?;
            indices.push(rest.get(1..close)?.parse().ok()?);
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return None;
            }
        }
        out.push((name.to_string(), indices));
    }
    Some(out)
}

/// The standard normal CDF (Abramowitz and Stegun 7.1.26 for erf,
/// absolute error below 1.5e-7: enough to tell an empty interval).
fn normal_cdf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    if x >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

/// The standard normal quantile at the probes' levels (5, 25, 75, 95 %;
/// the median 0), by bisection of [`normal_cdf`] elsewhere.
fn normal_quantile(q: f64) -> f64 {
    let (mut lo, mut hi) = (-10.0, 10.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if normal_cdf(mid) < q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The value at `path` in `table`, mutable.
fn lookup<'a>(table: &'a mut toml::Table, path: &Path) -> Option<&'a mut toml::Value> {
    let ((first, first_indices), rest) = path.split_first()?;
    let mut v = index(table.get_mut(first)?, first_indices)?;
    for (name, indices) in rest {
        v = match v {
            toml::Value::Table(t) => index(t.get_mut(name)?, indices)?,
            _ => return None,
        };
    }
    Some(v)
}

fn index<'a>(mut v: &'a mut toml::Value, indices: &[usize]) -> Option<&'a mut toml::Value> {
    for &i in indices {
        v = match v {
            toml::Value::Array(a) => a.get_mut(i)?,
            _ => return None,
        };
    }
    Some(v)
}

/// Why a campaign would draw `path` and never apply it, if it would: the
/// run length, seed and rate of every realisation are the base scenario's
/// (`[montecarlo]` or `[simulation]`), and the isolation residual's plant
/// is the realisation's own geometry, not `plant_angles_deg`.
fn not_applied_by_a_campaign(path: &str) -> Option<&'static str> {
    let key = path.split('[').next().unwrap_or(path);
    match key {
        "simulation.duration_s" | "simulation.seed" | "simulation.dfacs_rate_hz" => Some(
            "a campaign runs every realisation at the base scenario's rate, seed and \
             length (montecarlo.seed, montecarlo.duration_s): not dispersable",
        ),
        "experiments.opening_angle.plant_angles_deg" => Some(
            "a campaign's isolation residual uses the realisation's own plant: disperse \
             geometry.opening_angle_deg instead",
        ),
        k if k.starts_with("experiments.") && k.ends_with(".duration_s") => {
            Some("a campaign's run length is montecarlo.duration_s for every work: not dispersable")
        }
        _ => None,
    }
}

/// The applied value of `path` read back from a validated scenario, in the
/// file's unit; `None` if the scenario carries no such value.
pub fn read_back(s: &Scenario, path: &str) -> Option<f64> {
    let parsed = parse_path(path)?;
    let key: Vec<&str> = parsed.iter().map(|(n, _)| n.as_str()).collect();
    let idx: Vec<usize> = parsed.iter().flat_map(|(_, i)| i.iter().copied()).collect();
    let last_has_all = parsed[..parsed.len() - 1].iter().all(|(_, i)| i.is_empty());
    if !last_has_all {
        return None;
    }
    let key = key.join(".");
    let n = &s.noise;
    let ex = &s.experiments;
    let one = |v: f64| idx.is_empty().then_some(v);
    let at = |v: &[f64]| match idx.as_slice() {
        [i] => v.get(*i).copied(),
        _ => None,
    };
    let tm = |k: usize| match k {
        1 => TestMass::One,
        _ => TestMass::Two,
    };
    let housing = |k: usize| -> Vec<f64> {
        let h = s.geometry.housing_from_com_m(tm(k));
        vec![h[0], h[1], h[2]]
    };
    let stiff = |k: usize, diagonal: bool| -> Option<f64> {
        let m = &s.stiffness.per_s2[k];
        match (diagonal, idx.as_slice()) {
            (true, [i]) if *i < 6 => Some(m[(*i, *i)]),
            (false, [i, j]) if *i < 6 && *j < 6 => Some(m[(*i, *j)]),
            _ => None,
        }
    };
    match key.as_str() {
        "simulation.dfacs_rate_hz" => one(s.simulation.dfacs_rate_hz),
        "simulation.duration_s" => one(s.simulation.duration_s),
        "simulation.seed" => one(s.simulation.seed as f64),
        "simulation.noise_low_freq_limit_hz" => one(s.simulation.noise_low_freq_limit_hz),
        "spacecraft.mass_kg" => one(s.spacecraft.mass_kg),
        "spacecraft.inertia_kg_m2" => match idx.as_slice() {
            [i, j] if *i < 3 && *j < 3 => Some(s.spacecraft.inertia_kg_m2[(*i, *j)]),
            _ => None,
        },
        "test_masses.mass_kg" => one(s.test_mass.mass_kg),
        "test_masses.side_m" => {
            one((6.0 * s.test_mass.inertia_kg_m2[(0, 0)] / s.test_mass.mass_kg).sqrt())
        }
        "geometry.opening_angle_deg" => one(s.geometry.opening_angle_deg()),
        "geometry.housing1_from_com_m" => at(&housing(1)),
        "geometry.housing2_from_com_m" => at(&housing(2)),
        "control.drag_free_bandwidth_hz" => one(s.control.drag_free_bandwidth_hz),
        "control.attitude_bandwidth_hz" => one(s.control.attitude_bandwidth_hz),
        "control.suspension_bandwidth_hz" => one(s.control.suspension_bandwidth_hz),
        "control.computation_delay_samples" => one(s.control.computation_delay_samples as f64),
        "control.drag_free.lead_ratio" => one(s.control.drag_free_design.lead_ratio),
        "control.drag_free.integral_fraction" => one(s.control.drag_free_design.integral_fraction),
        "control.drag_free.z_bandwidth_hz" => one(s.control.drag_free_z_hz()),
        "control.attitude.lead_ratio" => one(s.control.attitude_design.lead_ratio),
        "control.attitude.integral_fraction" => one(s.control.attitude_design.integral_fraction),
        "control.suspension.lead_ratio" => one(s.control.suspension_design.lead_ratio),
        "control.suspension.integral_fraction" => {
            one(s.control.suspension_design.integral_fraction)
        }
        "control.drag_free.roll_off_hz" => s
            .control
            .drag_free_design
            .roll_off
            .and_then(|r| one(r.corner_hz)),
        "control.attitude.roll_off_hz" => s
            .control
            .attitude_design
            .roll_off
            .and_then(|r| one(r.corner_hz)),
        "control.suspension.roll_off_hz" => s
            .control
            .suspension_design
            .roll_off
            .and_then(|r| one(r.corner_hz)),
        "noise.ifo.x_floor_m_per_sqrt_hz" => one(n.ifo_x.floor),
        "noise.ifo.x_corner_hz" => one(n.ifo_x.corner_hz),
        "noise.ifo.x_slope" => one(n.ifo_x.slope),
        "noise.ifo.angle_floor_rad_per_sqrt_hz" => one(n.ifo_angle.floor),
        "noise.ifo.angle_corner_hz" => one(n.ifo_angle.corner_hz),
        "noise.ifo.angle_slope" => one(n.ifo_angle.slope),
        "noise.grs.position_floor_m_per_sqrt_hz" => {
            at(&n.grs[..3].iter().map(|g| g.floor).collect::<Vec<_>>())
        }
        "noise.grs.angle_floor_rad_per_sqrt_hz" => {
            at(&n.grs[3..].iter().map(|g| g.floor).collect::<Vec<_>>())
        }
        "noise.grs.corner_hz" => one(n.grs[0].corner_hz),
        "noise.grs.slope" => one(n.grs[0].slope),
        "noise.ldws.angle_floor_rad_per_sqrt_hz" => one(n.ldws.floor),
        "noise.ldws.corner_hz" => one(n.ldws.corner_hz),
        "noise.ldws.slope" => one(n.ldws.slope),
        "noise.thrust.force_floor_n_per_sqrt_hz" => {
            at(&n.thrust_force.iter().map(|g| g.floor).collect::<Vec<_>>())
        }
        "noise.thrust.torque_floor_n_m_per_sqrt_hz" => {
            at(&n.thrust_torque.iter().map(|g| g.floor).collect::<Vec<_>>())
        }
        "noise.thrust.corner_hz" => one(n.thrust_force[0].corner_hz),
        "noise.thrust.slope" => one(n.thrust_force[0].slope),
        "noise.thrust.degraded_force_factor" => one(n.degraded_force_factor),
        "noise.thrust.degraded_torque_factor" => one(n.degraded_torque_factor),
        "noise.suspension.force_floor_n_per_sqrt_hz" => at(&n
            .suspension_force
            .iter()
            .map(|g| g.floor)
            .collect::<Vec<_>>()),
        "noise.suspension.torque_floor_n_m_per_sqrt_hz" => at(&n
            .suspension_torque
            .iter()
            .map(|g| g.floor)
            .collect::<Vec<_>>()),
        "noise.suspension.corner_hz" => one(n.suspension_force[0].corner_hz),
        "noise.suspension.slope" => one(n.suspension_force[0].slope),
        "noise.tm_acceleration.floor_m_per_s2_per_sqrt_hz" => {
            one(n.tm_acceleration.floor_m_per_s2_per_sqrt_hz)
        }
        "noise.tm_acceleration.low_corner_hz" => one(n.tm_acceleration.low_corner_hz),
        "noise.tm_acceleration.high_corner_hz" => one(n.tm_acceleration.high_corner_hz),
        "stiffness.tm1.diagonal_per_s2" => stiff(0, true),
        "stiffness.tm2.diagonal_per_s2" => stiff(1, true),
        "stiffness.tm1.matrix_per_s2" => stiff(0, false),
        "stiffness.tm2.matrix_per_s2" => stiff(1, false),
        "crosstalk.c_xy" => one(s.crosstalk.c_xy),
        "crosstalk.c_xz" => one(s.crosstalk.c_xz),
        "crosstalk.c_xtheta_m_per_rad" => one(s.crosstalk.c_xtheta_m_per_rad),
        "crosstalk.c_xeta_m_per_rad" => one(s.crosstalk.c_xeta_m_per_rad),
        "crosstalk.c_xphi_m_per_rad" => one(s.crosstalk.c_xphi_m_per_rad),
        "requirements.jitter_longitudinal_m_per_sqrt_hz" => {
            one(s.requirements.jitter_longitudinal_m_per_sqrt_hz)
        }
        "requirements.jitter_angular_rad_per_sqrt_hz" => {
            one(s.requirements.jitter_angular_rad_per_sqrt_hz)
        }
        "requirements.jitter_angular_corner_hz" => one(s.requirements.jitter_angular_corner_hz),
        "experiments.force_injection.amplitude_n" => one(ex.force_injection.amplitude),
        "experiments.force_injection.freq_hz" => at(&ex.force_injection.freq_hz),
        "experiments.force_injection.duration_s" => one(ex.force_injection.duration_s),
        "experiments.torque_injection.amplitude_n_m" => one(ex.torque_injection.amplitude),
        "experiments.torque_injection.freq_hz" => at(&ex.torque_injection.freq_hz),
        "experiments.torque_injection.duration_s" => one(ex.torque_injection.duration_s),
        "experiments.guidance.amplitude_rad" => one(ex.guidance.amplitude),
        "experiments.guidance.freq_hz" => at(&ex.guidance.freq_hz),
        "experiments.guidance.duration_s" => one(ex.guidance.duration_s),
        "experiments.estimator.force_amplitude_n" => one(ex.estimator_force_amplitude_n),
        "experiments.estimator.freq_hz" => one(ex.estimator_freq_hz),
        "experiments.estimator.duration_s" => one(ex.estimator_duration_s),
        "experiments.opening_angle.scheme_angle_deg" => one(ex.scheme_angle_deg),
        "experiments.opening_angle.plant_angles_deg" => at(&ex.plant_angles_deg),
        _ => None,
    }
}

/// The line of entry `k`'s key `leaf` (or of the entry's header) in `text`.
fn dispersion_line(text: &str, k: usize, leaf: Option<&str>) -> Option<usize> {
    let mut seen = 0usize;
    let mut header = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            if header.is_some() {
                break;
            }
            let name: String = t.chars().filter(|c| !c.is_whitespace()).collect();
            if name.starts_with("[[montecarlo.dispersion]]") {
                if seen == k {
                    header = Some(i + 1);
                    if leaf.is_none() {
                        return header;
                    }
                }
                seen += 1;
            }
        } else if let (Some(_), Some(leaf), Some((key, _))) = (header, leaf, t.split_once('=')) {
            if key.trim() == leaf {
                return Some(i + 1);
            }
        }
    }
    header
}

impl Campaign {
    /// Validates the `[montecarlo]` section of `text` (`raw`, already
    /// deserialised) against the base scenario `base`.
    pub(crate) fn validate(
        source: &str,
        text: &str,
        raw: &MonteCarloFile,
        base: &Scenario,
    ) -> Result<Campaign, ScenarioError> {
        let error = |key: String, line: Option<usize>, message: String| ScenarioError {
            file: source.to_string(),
            line: line.or_else(|| crate::validate::find_line(text, &key)),
            key: Some(key),
            message,
        };
        let mut table: toml::Table = text
            .parse()
            .map_err(|e| error("montecarlo".into(), None, format!("invalid TOML: {e}")))?;
        table.remove("montecarlo");
        if raw.work.is_empty() {
            return Err(error(
                "montecarlo.work".into(),
                None,
                "empty: expected at least one per-realisation work".into(),
            ));
        }
        let nyquist = 0.5 * base.simulation.dfacs_rate_hz;
        let band_hz = raw.band_hz.unwrap_or([1e-3, 0.1]);
        if !(band_hz[0] > 0.0 && band_hz[1] > band_hz[0] && band_hz[1] < nyquist) {
            return Err(error(
                "montecarlo.band_hz".into(),
                None,
                format!(
                    "[{}, {}]: expected 0 < low < high < {nyquist} Hz (Nyquist)",
                    band_hz[0], band_hz[1]
                ),
            ));
        }
        let frequency_points = raw.frequency_points.unwrap_or(200);
        if !(2..=crate::MAX_FREQUENCY_POINTS).contains(&frequency_points) {
            return Err(error(
                "montecarlo.frequency_points".into(),
                None,
                format!(
                    "{frequency_points}: expected between 2 and {}",
                    crate::MAX_FREQUENCY_POINTS
                ),
            ));
        }
        let segment_len = raw.segment_len.unwrap_or(1024);
        if !(16..=1 << 24).contains(&segment_len) {
            return Err(error(
                "montecarlo.segment_len".into(),
                None,
                format!("{segment_len}: expected 16 to 2^24 samples"),
            ));
        }
        let duration_s = raw.duration_s.unwrap_or(base.simulation.duration_s);
        let min_s = segment_len as f64 * base.simulation.dt_s;
        if !(duration_s.is_finite() && duration_s >= min_s) {
            return Err(error(
                "montecarlo.duration_s".into(),
                None,
                format!("{duration_s}: expected at least one Welch segment, {min_s} s"),
            ));
        }
        if let Some(settle) = raw.settle_s {
            if !(settle.is_finite() && settle >= 0.0) {
                return Err(error(
                    "montecarlo.settle_s".into(),
                    None,
                    format!("{settle}: expected a non-negative time in s"),
                ));
            }
        }
        let batch = raw.batch.unwrap_or(8);
        if !(1..=1024).contains(&batch) {
            return Err(error(
                "montecarlo.batch".into(),
                None,
                format!("{batch}: expected 1 to 1024 realisations"),
            ));
        }
        let scheme = raw.scheme.clone().unwrap_or_else(|| "optimal".into());
        if let Err(e) = scheme.parse::<dfacs_geometry::SchemeKind>() {
            return Err(error(
                "montecarlo.scheme".into(),
                None,
                format!("\"{scheme}\": {e}"),
            ));
        }

        let mut dispersions: Vec<Dispersion> = Vec::new();
        for (k, d) in raw.dispersion.iter().enumerate() {
            let prefix = format!("montecarlo.dispersion[{k}]");
            let fail = |leaf: &str, message: String| {
                error(
                    format!("{prefix}.{leaf}"),
                    dispersion_line(text, k, Some(leaf)),
                    message,
                )
            };
            let bad_path = |what: &str| {
                fail(
                    "path",
                    format!(
                        "\"{}\": {what}: expected the dotted path of a numeric scenario value, \
                         e.g. \"geometry.opening_angle_deg\" or \
                         \"noise.grs.position_floor_m_per_sqrt_hz[2]\"",
                        d.path
                    ),
                )
            };
            let Some(parsed) = parse_path(&d.path) else {
                return Err(bad_path("not a key path"));
            };
            if parsed[0].0 == "montecarlo" {
                return Err(bad_path("the campaign itself cannot be dispersed"));
            }
            let integer = match lookup(&mut table, &parsed) {
                None => return Err(bad_path("no such key in the file")),
                Some(toml::Value::Float(_)) => false,
                Some(toml::Value::Integer(_)) => true,
                Some(_) => return Err(bad_path("not a number")),
            };
            if read_back(base, &d.path).is_none() {
                return Err(bad_path("not a value the validated scenario carries"));
            }
            if let Some(why) = not_applied_by_a_campaign(&d.path) {
                return Err(fail("path", format!("\"{}\": {why}", d.path)));
            }
            if dispersions.iter().any(|e| e.path == d.path) {
                return Err(fail("path", format!("\"{}\": dispersed twice", d.path)));
            }
            let given = [
                ("value", d.value),
                ("low", d.low),
                ("high", d.high),
                ("mean", d.mean),
                ("sigma", d.sigma),
            ];
            let needs: &[&str] = match d.distribution.as_str() {
                "fixed" => &["value"],
                "uniform" | "log_uniform" => &["low", "high"],
                "normal" => &["mean", "sigma"],
                "truncated_normal" => &["mean", "sigma", "low", "high"],
                other => {
                    return Err(fail(
                        "distribution",
                        format!(
                            "\"{other}\": expected one of fixed, uniform, normal, \
                             truncated_normal, log_uniform"
                        ),
                    ))
                }
            };
            for (name, v) in given {
                match (needs.contains(&name), v) {
                    (true, None) => {
                        return Err(fail(
                            name,
                            format!(
                                "missing key: a {} distribution needs {}",
                                d.distribution,
                                needs.join(", ")
                            ),
                        ))
                    }
                    (false, Some(_)) => {
                        return Err(fail(
                            name,
                            format!(
                                "does not apply to a {} distribution: expected only {}",
                                d.distribution,
                                needs.join(", ")
                            ),
                        ))
                    }
                    (true, Some(x)) if !x.is_finite() => {
                        return Err(fail(name, format!("{x}: expected a finite number")))
                    }
                    _ => {}
                }
            }
            let get = |name: &str| given.iter().find(|(n, _)| *n == name).unwrap().1.unwrap();
            let interval = |what: &str| -> Result<(f64, f64), ScenarioError> {
                let (low, high) = (get("low"), get("high"));
                if low >= high {
                    return Err(fail(
                        "high",
                        format!("{high}: expected above low = {low} ({what})"),
                    ));
                }
                Ok((low, high))
            };
            let sigma = || -> Result<f64, ScenarioError> {
                let sigma = get("sigma");
                if sigma <= 0.0 {
                    return Err(fail(
                        "sigma",
                        format!("{sigma}: expected a positive standard deviation"),
                    ));
                }
                Ok(sigma)
            };
            let distribution = match d.distribution.as_str() {
                "fixed" => Distribution::Fixed {
                    value: get("value"),
                },
                "uniform" => {
                    let (low, high) = interval("a non-empty interval")?;
                    Distribution::Uniform { low, high }
                }
                "log_uniform" => {
                    let (low, high) = interval("a non-empty interval")?;
                    if low <= 0.0 {
                        return Err(fail(
                            "low",
                            format!("{low}: expected a positive lower bound for log_uniform"),
                        ));
                    }
                    Distribution::LogUniform { low, high }
                }
                "normal" => Distribution::Normal {
                    mean: get("mean"),
                    sigma: sigma()?,
                },
                _ => {
                    let sigma = sigma()?;
                    let (low, high) = interval("a non-empty truncation interval")?;
                    Distribution::TruncatedNormal {
                        mean: get("mean"),
                        sigma,
                        low,
                        high,
                    }
                }
            };
            dispersions.push(Dispersion {
                path: d.path.clone(),
                distribution,
                integer,
            });
        }
        let campaign = Campaign {
            seed: raw.seed.unwrap_or(base.simulation.seed),
            work: raw.work.clone(),
            scheme,
            outputs: raw.outputs.clone(),
            band_hz,
            degraded: raw.degraded,
            frequency_points,
            duration_s,
            settle_s: raw.settle_s,
            segment_len,
            batch,
            dispersions,
            base: table,
            source: source.to_string(),
        };
        campaign.check_support(base, &|k| {
            error(
                format!("montecarlo.dispersion[{k}]"),
                dispersion_line(text, k, None),
                String::new(),
            )
        })?;
        Ok(campaign)
    }

    /// Refuses a dispersion no realisation could use: a truncated normal
    /// whose interval holds (almost) no probability mass, or a
    /// distribution whose bulk (its 5, 25, 75 and 95 % quantiles) lies
    /// wholly where the key does not validate. A distribution that only
    /// partly leaves the valid range is accepted: those draws become
    /// `failed` rows.
    fn check_support(
        &self,
        base: &Scenario,
        at: &dyn Fn(usize) -> ScenarioError,
    ) -> Result<(), ScenarioError> {
        let base_values: Vec<f64> = self
            .dispersions
            .iter()
            .map(|d| read_back(base, &d.path).unwrap_or(f64::NAN))
            .collect();
        for (k, d) in self.dispersions.iter().enumerate() {
            let refuse = |message: String| {
                let mut e = at(k);
                e.message = message;
                e
            };
            if let Distribution::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } = d.distribution
            {
                let mass = normal_cdf((high - mean) / sigma) - normal_cdf((low - mean) / sigma);
                if mass.is_nan() || mass < 10.0 / TRUNCATED_NORMAL_TRIES as f64 {
                    return Err(refuse(format!(
                        "the interval [{low}, {high}] holds a fraction {mass:.1e} of N({mean}, \
                         {sigma}): expected an interval where the normal has mass"
                    )));
                }
            }
            let mut last_error = None;
            let mut any_valid = false;
            for q in [0.05, 0.25, 0.75, 0.95] {
                let mut values = base_values.clone();
                values[k] = d.distribution.quantile(q);
                match self.apply(&values) {
                    Ok(_) => {
                        any_valid = true;
                        break;
                    }
                    Err(e) => last_error = Some((values[k], e)),
                }
            }
            if let (false, Some((v, e))) = (any_valid, last_error) {
                return Err(refuse(format!(
                    "no draw of this {} distribution is a valid {}: at its 95 % quantile {v}, {}",
                    d.distribution.name(),
                    d.path,
                    e.to_string()
                        .split_once(": ")
                        .map_or(e.to_string(), |(_, rest)| rest.to_string())
                )));
            }
        }
        Ok(())
    }

    /// The scenario with `values[k]` written at `dispersions[k].path`,
    /// parsed and validated again (the result carries no campaign). A value
    /// that makes the scenario invalid gives the validation error, naming
    /// the key.
    pub fn apply(&self, values: &[f64]) -> Result<Scenario, ScenarioError> {
        assert_eq!(
            values.len(),
            self.dispersions.len(),
            "one value per dispersion"
        );
        let mut table = self.base.clone();
        for (d, &v) in self.dispersions.iter().zip(values) {
            let parsed = parse_path(&d.path).expect("validated path");
            let slot = lookup(&mut table, &parsed).expect("validated path");
            *slot = if d.integer {
                if !(v.is_finite() && v.abs() < 9.0e18) {
                    return Err(ScenarioError {
                        file: self.source.clone(),
                        key: Some(format!("{} = {v}", d.path)),
                        line: None,
                        message: "expected a value that rounds to a 64-bit integer".into(),
                    });
                }
                toml::Value::Integer(v.round() as i64)
            } else {
                toml::Value::Float(v)
            };
        }
        let text = toml::to_string(&table).map_err(|e| ScenarioError {
            file: self.source.clone(),
            key: None,
            line: None,
            message: format!("cannot write the dispersed scenario: {e}"),
        })?;
        Scenario::from_toml(&self.source, &text).map_err(|mut e| {
            // Lines of the regenerated text mean nothing in the user's file.
            e.line = None;
            e
        })
    }
}
