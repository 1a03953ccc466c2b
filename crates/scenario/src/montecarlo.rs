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

use crate::file::MonteCarloFile;
use crate::locate::{dispersion_line, find_line, parse_path, KeyPath};
use crate::{shown, ErrorKind, Override, Scenario, ScenarioError, SEED_RANGE};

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

/// One validated dispersed parameter. Made only by the validation of a
/// scenario's `[montecarlo]` section (`non_exhaustive`: no other crate
/// can build one), so a campaign's dispersions are the checked ones.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Dispersion {
    /// Key path as written (`geometry.opening_angle_deg`).
    pub path: String,
    /// Its distribution.
    pub distribution: Distribution,
    /// Whether the key is an integer ([`KeyType::Integer`](crate::keys::KeyType::Integer)
    /// in the registry): its draws are rounded to the nearest integer.
    pub integer: bool,
}

/// A validated `[montecarlo]` section and the file's value tree to patch,
/// read from a scenario ([`Scenario::montecarlo`](crate::Scenario::montecarlo)).
/// Made only by that validation (`non_exhaustive`: no other crate can
/// build one); to change a campaign, edit the scenario's `montecarlo`
/// keys with [`Scenario::with_overrides`](crate::Scenario::with_overrides).
/// This does not compile:
///
/// ```compile_fail,E0639
/// let text = std::fs::read_to_string("scenarios/montecarlo.toml").unwrap();
/// let s = dfacs_scenario::Scenario::from_toml("montecarlo.toml", &text).unwrap();
/// let c = dfacs_scenario::montecarlo::Campaign {
///     seed: 1,
///     ..s.montecarlo().unwrap().clone()
/// };
/// ```
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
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
    /// The file's text without `[montecarlo]`, comments kept: what every
    /// realisation edits.
    base: String,
    /// The file name errors report.
    source: String,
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
fn lookup<'a>(table: &'a mut toml::Table, path: &KeyPath) -> Option<&'a mut toml::Value> {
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

/// The applied value of `path` (a numeric key, with its array indices)
/// read back from a validated scenario through the key registry
/// ([`Key::read`](crate::keys::Key::read)), in the file's unit; `None` if
/// the scenario carries no such value.
pub fn read_back(s: &Scenario, path: &str) -> Option<f64> {
    let parsed = parse_path(path)?;
    let (last, parents) = parsed.split_last()?;
    if parents.iter().any(|(_, indices)| !indices.is_empty()) {
        return None;
    }
    let mut v = crate::keys::key(path)?.read(s)?;
    for &i in &last.1 {
        v = match v {
            toml::Value::Array(mut a) if i < a.len() => a.swap_remove(i),
            _ => return None,
        };
    }
    match v {
        toml::Value::Float(f) => Some(f),
        toml::Value::Integer(i) => Some(i as f64),
        _ => None,
    }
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
        let error =
            |kind: ErrorKind, key: String, line: Option<usize>, message: String| ScenarioError {
                line: line.or_else(|| find_line(text, &key)),
                ..ScenarioError::at(kind, source, Some(&key), message)
            };
        // `key = value: expected ...`.
        let refuse = |key: &str, value: String, expected: String| {
            Err(ScenarioError {
                value: Some(value),
                ..error(ErrorKind::OutOfRange, key.to_string(), None, expected)
            })
        };
        // First: a seed TOML cannot hold fails the table's parse below.
        let seed = raw.seed.unwrap_or(base.simulation.seed);
        if i64::try_from(seed).is_err() {
            return refuse("montecarlo.seed", seed.to_string(), SEED_RANGE.into());
        }
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            error(
                ErrorKind::Syntax,
                "montecarlo".into(),
                None,
                crate::validate::syntax_message(text, e.message(), e.span()),
            )
        })?;
        table.remove("montecarlo");
        if raw.work.is_empty() {
            return Err(error(
                ErrorKind::OutOfRange,
                "montecarlo.work".into(),
                None,
                "empty: expected at least one per-realisation work".into(),
            ));
        }
        let nyquist = 0.5 * base.simulation.dfacs_rate_hz;
        let band_hz = raw.band_hz.unwrap_or([1e-3, 0.1]);
        if !(band_hz[0] > 0.0 && band_hz[1] > band_hz[0] && band_hz[1] < nyquist) {
            return refuse(
                "montecarlo.band_hz",
                format!("[{}, {}]", shown(band_hz[0]), shown(band_hz[1])),
                format!("expected 0 < low < high < {} Hz (Nyquist)", shown(nyquist)),
            );
        }
        let frequency_points = raw.frequency_points.unwrap_or(200);
        if !(2..=crate::MAX_FREQUENCY_POINTS).contains(&frequency_points) {
            return refuse(
                "montecarlo.frequency_points",
                frequency_points.to_string(),
                format!("expected between 2 and {}", crate::MAX_FREQUENCY_POINTS),
            );
        }
        let segment_len = raw.segment_len.unwrap_or(1024);
        if !(16..=1 << 24).contains(&segment_len) {
            return refuse(
                "montecarlo.segment_len",
                segment_len.to_string(),
                "expected 16 to 2^24 samples".into(),
            );
        }
        let duration_s = raw.duration_s.unwrap_or(base.simulation.duration_s);
        let min_s = segment_len as f64 * base.simulation.dt_s;
        if !(duration_s.is_finite() && duration_s >= min_s) {
            return refuse(
                "montecarlo.duration_s",
                shown(duration_s),
                format!("expected at least one Welch segment, {} s", shown(min_s)),
            );
        }
        if let Some(settle) = raw.settle_s {
            if !(settle.is_finite() && settle >= 0.0) {
                return refuse(
                    "montecarlo.settle_s",
                    shown(settle),
                    "expected a non-negative time in s".into(),
                );
            }
        }
        let batch = raw.batch.unwrap_or(8);
        if !(1..=1024).contains(&batch) {
            return refuse(
                "montecarlo.batch",
                batch.to_string(),
                "expected 1 to 1024 realisations".into(),
            );
        }
        let scheme = raw.scheme.clone().unwrap_or_else(|| "optimal".into());
        if let Err(e) = scheme.parse::<dfacs_geometry::SchemeKind>() {
            return refuse("montecarlo.scheme", format!("\"{scheme}\""), e.to_string());
        }

        let mut dispersions: Vec<Dispersion> = Vec::new();
        for (k, d) in raw.dispersion.iter().enumerate() {
            let prefix = format!("montecarlo.dispersion[{k}]");
            let fail = |kind: ErrorKind, leaf: &str, value: Option<String>, message: String| {
                ScenarioError {
                    value,
                    ..error(
                        kind,
                        format!("{prefix}.{leaf}"),
                        dispersion_line(text, k, Some(leaf)),
                        message,
                    )
                }
            };
            let quoted = |v: &str| Some(format!("\"{v}\""));
            let bad_path = |what: &str| {
                fail(
                    ErrorKind::InvalidPath,
                    "path",
                    quoted(&d.path),
                    format!(
                        "{what}: expected the dotted path of a numeric scenario value, \
                         e.g. \"geometry.opening_angle_deg\" or \
                         \"noise.grs.position_floor_m_per_sqrt_hz[2]\""
                    ),
                )
            };
            let Some(parsed) = parse_path(&d.path) else {
                return Err(bad_path("not a key path"));
            };
            if parsed[0].0 == "montecarlo" {
                return Err(bad_path("the campaign itself cannot be dispersed"));
            }
            match lookup(&mut table, &parsed) {
                None => return Err(bad_path("no such key in the file")),
                Some(toml::Value::Float(_) | toml::Value::Integer(_)) => {}
                Some(_) => return Err(bad_path("not a number")),
            }
            // Rounded where the key is an integer, whatever the file's
            // spelling of its value (`2000` is a float key's 2000.0).
            let integer =
                crate::keys::key(&d.path).is_some_and(|k| k.ty == crate::keys::KeyType::Integer);
            if read_back(base, &d.path).is_none() {
                return Err(bad_path("not a value the validated scenario carries"));
            }
            if let Some(why) = not_applied_by_a_campaign(&d.path) {
                return Err(fail(
                    ErrorKind::Inconsistent,
                    "path",
                    quoted(&d.path),
                    why.to_string(),
                ));
            }
            if dispersions.iter().any(|e| e.path == d.path) {
                return Err(fail(
                    ErrorKind::Inconsistent,
                    "path",
                    quoted(&d.path),
                    "dispersed twice".to_string(),
                ));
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
                        ErrorKind::OutOfRange,
                        "distribution",
                        quoted(other),
                        "expected one of fixed, uniform, normal, truncated_normal, log_uniform"
                            .to_string(),
                    ))
                }
            };
            for (name, v) in given {
                match (needs.contains(&name), v) {
                    (true, None) => {
                        return Err(fail(
                            ErrorKind::MissingKey,
                            name,
                            None,
                            format!(
                                "missing key: a {} distribution needs {}",
                                d.distribution,
                                needs.join(", ")
                            ),
                        ))
                    }
                    (false, Some(_)) => {
                        return Err(fail(
                            ErrorKind::Inconsistent,
                            name,
                            None,
                            format!(
                                "does not apply to a {} distribution: expected only {}",
                                d.distribution,
                                needs.join(", ")
                            ),
                        ))
                    }
                    (true, Some(x)) if !x.is_finite() => {
                        return Err(fail(
                            ErrorKind::OutOfRange,
                            name,
                            Some(shown(x)),
                            "expected a finite number".to_string(),
                        ))
                    }
                    _ => {}
                }
            }
            let get = |name: &str| given.iter().find(|(n, _)| *n == name).unwrap().1.unwrap();
            let interval = |what: &str| -> Result<(f64, f64), ScenarioError> {
                let (low, high) = (get("low"), get("high"));
                if low >= high {
                    return Err(fail(
                        ErrorKind::OutOfRange,
                        "high",
                        Some(shown(high)),
                        format!("expected above low = {} ({what})", shown(low)),
                    ));
                }
                Ok((low, high))
            };
            let sigma = || -> Result<f64, ScenarioError> {
                let sigma = get("sigma");
                if sigma <= 0.0 {
                    return Err(fail(
                        ErrorKind::OutOfRange,
                        "sigma",
                        Some(shown(sigma)),
                        "expected a positive standard deviation".to_string(),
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
                            ErrorKind::OutOfRange,
                            "low",
                            Some(shown(low)),
                            "expected a positive lower bound for log_uniform".to_string(),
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
            seed,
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
            base: {
                let mut doc = crate::edit::document(source, text)?;
                doc.remove("montecarlo");
                doc.to_string()
            },
            source: source.to_string(),
        };
        campaign.check_support(base, &|k| {
            error(
                ErrorKind::OutOfRange,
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
                        "the interval [{}, {}] holds a fraction {mass:.1e} of N({}, {}): expected an \
                         interval where the normal has mass",
                        shown(low),
                        shown(high),
                        shown(mean),
                        shown(sigma)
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
                    "no draw of this {} distribution is a valid {}: at its 95 % quantile {}, {}",
                    d.distribution.name(),
                    d.path,
                    shown(v),
                    e.to_string()
                        .split_once(": ")
                        .map_or(e.to_string(), |(_, rest)| rest.to_string())
                )));
            }
        }
        Ok(())
    }

    /// The campaign's validated settings with their defaults, in a fixed
    /// order, as the scenario's canonical form holds them
    /// ([`Scenario::canonical_toml`]).
    pub(crate) fn canonical(&self) -> Vec<(String, toml::Value)> {
        let count = |n: usize| toml::Value::Integer(n as i64);
        let mut out: Vec<(String, toml::Value)> = vec![
            ("seed".into(), toml::Value::Integer(self.seed as i64)),
            ("work".into(), self.work.clone().into()),
            ("scheme".into(), self.scheme.clone().into()),
            ("outputs".into(), self.outputs.clone().into()),
            ("band_hz".into(), self.band_hz.to_vec().into()),
            ("degraded".into(), self.degraded.into()),
            ("frequency_points".into(), count(self.frequency_points)),
            ("duration_s".into(), self.duration_s.into()),
            (
                "settle_s".into(),
                self.settle_s.map_or("default".into(), toml::Value::Float),
            ),
            ("segment_len".into(), count(self.segment_len)),
            ("batch".into(), count(self.batch)),
        ];
        for (k, d) in self.dispersions.iter().enumerate() {
            let mut entry = vec![
                ("path".to_string(), toml::Value::from(d.path.clone())),
                ("distribution".into(), d.distribution.name().into()),
                ("integer".into(), d.integer.into()),
            ];
            for (name, value) in d.distribution.parameters() {
                entry.push((name.into(), value.into()));
            }
            for (name, value) in entry {
                out.push((format!("dispersion[{k}].{name}"), value));
            }
        }
        out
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
        let mut edits = Vec::with_capacity(values.len());
        for (k, (d, &v)) in self.dispersions.iter().zip(values).enumerate() {
            let value = if d.integer {
                if !(v.is_finite() && v.abs() < 9.0e18) {
                    return Err(ScenarioError {
                        value: Some(v.to_string()),
                        ..ScenarioError::at(
                            ErrorKind::OutOfRange,
                            &self.source,
                            Some(&d.path),
                            "expected a value that rounds to a 64-bit integer".into(),
                        )
                    });
                }
                toml::Value::Integer(v.round() as i64)
            } else {
                toml::Value::Float(v)
            };
            edits.push(Override::new(&d.path, value).by(format!("montecarlo.dispersion[{k}]")));
        }
        let doc = crate::edit::document(&self.source, &self.base)?;
        crate::edit::edited(&self.source, doc, &edits)
    }
}
