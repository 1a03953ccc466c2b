//! Parsing (TOML -> [`ScenarioFile`]) and validation ([`ScenarioFile`] ->
//! [`Scenario`]). Each key's range is the key registry's ([`crate::keys`]);
//! what depends on several keys (inertia, housings, roll-offs, the
//! acceleration corners, the stiffness spellings) is checked here.

use dfacs_geometry::Geometry;
use nalgebra::{Matrix3, Matrix6, Vector3};

use crate::file::{ScenarioFile, TmStiffnessFile};
use crate::keys::Bounds;
use crate::locate::{find_line, line_of};
use crate::*;

/// Parses `text` into the raw file structure, with key paths in errors.
pub(crate) fn parse(source: &str, text: &str) -> Result<ScenarioFile, ScenarioError> {
    let deserializer = toml::Deserializer::parse(text).map_err(|e| ScenarioError {
        line: e.span().map(|s| line_of(text, s.start)),
        ..ScenarioError::at(
            ErrorKind::Syntax,
            source,
            None,
            syntax_message(text, e.message(), e.span()),
        )
    })?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = first_line(inner.message()).to_string();
        let mut key = (path != ".").then_some(path);
        let mut kind = ErrorKind::WrongType;
        let message = if let Some(field) = backticked(&message, "missing field `") {
            key = Some(join_key(key.as_deref(), field));
            kind = ErrorKind::MissingKey;
            "missing key: expected a value".to_string()
        } else if let Some(field) = backticked(&message, "unknown field `") {
            kind = ErrorKind::UnknownKey;
            let expected = message
                .split_once(", expected ")
                .map(|(_, rest)| format!(": expected {rest}"))
                .unwrap_or_default();
            if !key.as_deref().is_some_and(|k| k.ends_with(field)) {
                key = Some(join_key(key.as_deref(), field));
            }
            format!("unknown key{expected}")
        } else {
            echoed_words(&message)
        };
        let line = inner
            .span()
            .map(|s| line_of(text, s.start))
            .or_else(|| key.as_deref().and_then(|k| find_line(text, k)));
        ScenarioError {
            kind,
            file: source.to_string(),
            key,
            value: None,
            line,
            origin: None,
            message,
        }
    })
}

/// `invalid TOML: ...`, naming the key of a duplicate key or table (the
/// parser's message does not; its span does).
pub(crate) fn syntax_message(
    text: &str,
    message: &str,
    span: Option<std::ops::Range<usize>>,
) -> String {
    let message = first_line(message);
    let named = span
        .filter(|_| message.starts_with("duplicate key") && !message.contains('`'))
        .and_then(|s| text.get(s))
        .map(|k| k.trim().trim_matches(['[', ']']).trim())
        .filter(|k| !k.is_empty());
    match named {
        Some(k) => format!("invalid TOML: duplicate key `{}`", echoed(k)),
        None => format!("invalid TOML: {}", echoed_words(message)),
    }
}

/// `message` with every word longer than an echo cut ([`echoed`]): what
/// was expected stays, a pasted megabyte goes.
fn echoed_words(message: &str) -> String {
    message.split(' ').map(echoed).collect::<Vec<_>>().join(" ")
}

fn first_line(message: &str) -> &str {
    message.lines().next().unwrap_or(message).trim()
}

fn backticked<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?;
    rest.split('`').next()
}

fn join_key(parent: Option<&str>, leaf: &str) -> String {
    match parent {
        Some(p) if !p.is_empty() => format!("{p}.{leaf}"),
        _ => leaf.to_string(),
    }
}

/// Builds errors that name the file, key and line, and checks values
/// against the key registry's ranges.
struct Checker<'a> {
    source: &'a str,
    text: &'a str,
    /// What the frequency-like ranges depend on, known once
    /// `[simulation]` is checked (NaN before).
    bounds: Bounds,
}

type Check<T> = Result<T, ScenarioError>;

impl Checker<'_> {
    fn error(&self, kind: ErrorKind, key: &str, message: String) -> ScenarioError {
        ScenarioError {
            line: find_line(self.text, key),
            ..ScenarioError::at(kind, self.source, Some(key), message)
        }
    }

    /// `value` of `key` refused: `key = value: expected ...`.
    fn fail<T>(&self, key: &str, value: f64, expected: &str) -> Check<T> {
        Err(ScenarioError {
            value: Some(shown(value)),
            ..self.error(ErrorKind::OutOfRange, key, format!("expected {expected}"))
        })
    }

    /// A seed `key` within 0..=2^63-1, what TOML and the canonical form
    /// can write.
    pub(crate) fn seed(&self, key: &str, seed: u64) -> Check<u64> {
        if i64::try_from(seed).is_ok() {
            return Ok(seed);
        }
        Err(ScenarioError {
            value: Some(seed.to_string()),
            ..self.error(ErrorKind::OutOfRange, key, SEED_RANGE.to_string())
        })
    }

    /// `value` of the registered `key` (array indices allowed) within the
    /// registry's range for it.
    fn check(&self, key: &str, value: f64) -> Check<f64> {
        let k = keys::key(key).unwrap_or_else(|| panic!("`{key}` is in the key registry"));
        match k.allowed.check(value, k.unit, &self.bounds) {
            Ok(()) => Ok(value),
            Err(expected) => self.fail(key, value, &expected),
        }
    }

    /// `[prefix.floor, prefix.corner, prefix.slope]` as a noise shape.
    fn shape(
        &self,
        prefix: &str,
        floor: (&str, f64),
        corner: (&str, f64),
        slope: (&str, f64),
    ) -> Check<NoiseShape> {
        Ok(NoiseShape {
            floor: self.check(&format!("{prefix}.{}", floor.0), floor.1)?,
            corner_hz: self.check(&format!("{prefix}.{}", corner.0), corner.1)?,
            slope: self.check(&format!("{prefix}.{}", slope.0), slope.1)?,
        })
    }

    /// Every element of the array `key`, checked.
    fn each<const N: usize>(&self, key: &str, values: &[f64; N]) -> Check<[f64; N]> {
        let mut out = [0.0; N];
        for (i, v) in values.iter().enumerate() {
            out[i] = self.check(&indexed(key, i), *v)?;
        }
        Ok(out)
    }
}

fn indexed(key: &str, i: usize) -> String {
    format!("{key}[{i}]")
}

pub(crate) fn validate(source: &str, text: &str, raw: ScenarioFile) -> Check<Scenario> {
    let mut c = Checker {
        source,
        text,
        bounds: Bounds {
            dt_s: f64::NAN,
            nyquist_hz: f64::NAN,
            noise_low_freq_limit_hz: f64::NAN,
        },
    };

    let sim = &raw.simulation;
    let rate = c.check("simulation.dfacs_rate_hz", sim.dfacs_rate_hz)?;
    let nyquist = 0.5 * rate;
    c.bounds.dt_s = 1.0 / rate;
    c.bounds.nyquist_hz = nyquist;
    let simulation = Simulation {
        dfacs_rate_hz: rate,
        dt_s: 1.0 / rate,
        duration_s: c.check("simulation.duration_s", sim.duration_s)?,
        seed: c.seed("simulation.seed", sim.seed)?,
        noise_low_freq_limit_hz: c.check(
            "simulation.noise_low_freq_limit_hz",
            sim.noise_low_freq_limit_hz,
        )?,
    };
    c.bounds.noise_low_freq_limit_hz = simulation.noise_low_freq_limit_hz;

    let sc = &raw.spacecraft;
    let spacecraft = MassProperties {
        mass_kg: c.check("spacecraft.mass_kg", sc.mass_kg)?,
        inertia_kg_m2: inertia(&c, "spacecraft.inertia_kg_m2", &sc.inertia_kg_m2)?,
    };

    let tm = &raw.test_masses;
    let tm_mass = c.check("test_masses.mass_kg", tm.mass_kg)?;
    let side = c.check("test_masses.side_m", tm.side_m)?;
    let test_mass = MassProperties {
        mass_kg: tm_mass,
        inertia_kg_m2: Matrix3::identity() * (tm_mass * side * side / 6.0),
    };

    let g = &raw.geometry;
    let angle = c.check("geometry.opening_angle_deg", g.opening_angle_deg)?;
    let h1 = Vector3::from(c.each("geometry.housing1_from_com_m", &g.housing1_from_com_m)?);
    let h2 = Vector3::from(c.each("geometry.housing2_from_com_m", &g.housing2_from_com_m)?);
    if (h2 - h1).norm() < 1e-3 {
        return Err(c.error(
            ErrorKind::Inconsistent,
            "geometry.housing2_from_com_m",
            "the two housings coincide: expected them at least 1 mm apart".into(),
        ));
    }
    let geometry = Geometry::from_degrees(angle, h1, h2)
        .map_err(|e| c.error(ErrorKind::Inconsistent, "geometry", e.to_string()))?;

    let ctl = &raw.control;
    let mut control = Control {
        drag_free_bandwidth_hz: c
            .check("control.drag_free_bandwidth_hz", ctl.drag_free_bandwidth_hz)?,
        attitude_bandwidth_hz: c
            .check("control.attitude_bandwidth_hz", ctl.attitude_bandwidth_hz)?,
        suspension_bandwidth_hz: c.check(
            "control.suspension_bandwidth_hz",
            ctl.suspension_bandwidth_hz,
        )?,
        computation_delay_samples: c.check(
            "control.computation_delay_samples",
            f64::from(ctl.computation_delay_samples),
        )? as u32,
        drag_free_design: design(
            &c,
            "drag_free",
            ctl.drag_free.as_ref().map(|d| DesignKeys {
                lead_ratio: d.lead_ratio,
                integral_fraction: d.integral_fraction,
            }),
        )?,
        attitude_design: design(&c, "attitude", ctl.attitude.as_ref().map(shape))?,
        suspension_design: design(&c, "suspension", ctl.suspension.as_ref().map(shape))?,
        drag_free_z_bandwidth_hz: match ctl.drag_free.as_ref().and_then(|d| d.z_bandwidth_hz) {
            Some(v) => Some(c.check("control.drag_free.z_bandwidth_hz", v)?),
            None => None,
        },
    };
    for (group, crossover_hz, keys) in [
        (
            "drag_free",
            control.drag_free_bandwidth_hz.max(control.drag_free_z_hz()),
            ctl.drag_free
                .as_ref()
                .map(|d| (d.roll_off_hz, d.roll_off_order)),
        ),
        (
            "attitude",
            control.attitude_bandwidth_hz,
            ctl.attitude
                .as_ref()
                .map(|d| (d.roll_off_hz, d.roll_off_order)),
        ),
        (
            "suspension",
            control.suspension_bandwidth_hz,
            ctl.suspension
                .as_ref()
                .map(|d| (d.roll_off_hz, d.roll_off_order)),
        ),
    ] {
        let roll_off = roll_off(&c, group, keys.unwrap_or_default(), crossover_hz, nyquist)?;
        match group {
            "drag_free" => control.drag_free_design.roll_off = roll_off,
            "attitude" => control.attitude_design.roll_off = roll_off,
            _ => control.suspension_design.roll_off = roll_off,
        }
    }

    let n = &raw.noise;
    let ifo = &n.ifo;
    let grs = &n.grs;
    let grs_corner = c.check("noise.grs.corner_hz", grs.corner_hz)?;
    let grs_slope = c.check("noise.grs.slope", grs.slope)?;
    interleaved(
        &c,
        (
            "noise.grs.position_floor_m_per_sqrt_hz",
            &grs.position_floor_m_per_sqrt_hz,
        ),
        (
            "noise.grs.angle_floor_rad_per_sqrt_hz",
            &grs.angle_floor_rad_per_sqrt_hz,
        ),
    )?;
    let grs_shapes: [NoiseShape; 6] = std::array::from_fn(|i| NoiseShape {
        floor: if i < 3 {
            grs.position_floor_m_per_sqrt_hz[i]
        } else {
            grs.angle_floor_rad_per_sqrt_hz[i - 3]
        },
        corner_hz: grs_corner,
        slope: grs_slope,
    });
    // A table's corner and slope, checked, as the shape of a floor.
    let shape_of = |prefix: &str, corner_hz: f64, slope: f64| -> Check<_> {
        c.check(&format!("{prefix}.corner_hz"), corner_hz)?;
        c.check(&format!("{prefix}.slope"), slope)?;
        Ok(move |floor: f64| NoiseShape {
            floor,
            corner_hz,
            slope,
        })
    };
    let th = &n.thrust;
    let thrust_shape = shape_of("noise.thrust", th.corner_hz, th.slope)?;
    interleaved(
        &c,
        (
            "noise.thrust.force_floor_n_per_sqrt_hz",
            &th.force_floor_n_per_sqrt_hz,
        ),
        (
            "noise.thrust.torque_floor_n_m_per_sqrt_hz",
            &th.torque_floor_n_m_per_sqrt_hz,
        ),
    )?;
    let thrust_force = th.force_floor_n_per_sqrt_hz.map(thrust_shape);
    let thrust_torque = th.torque_floor_n_m_per_sqrt_hz.map(thrust_shape);
    let su = &n.suspension;
    let suspension_shape = shape_of("noise.suspension", su.corner_hz, su.slope)?;
    let suspension_force = c
        .each(
            "noise.suspension.force_floor_n_per_sqrt_hz",
            &su.force_floor_n_per_sqrt_hz,
        )?
        .map(suspension_shape);
    let suspension_torque = c
        .each(
            "noise.suspension.torque_floor_n_m_per_sqrt_hz",
            &su.torque_floor_n_m_per_sqrt_hz,
        )?
        .map(suspension_shape);
    let tm_acceleration = acceleration_shape(&c, "noise.tm_acceleration", &n.tm_acceleration)?;
    let noise = Noise {
        ifo_x: c.shape(
            "noise.ifo",
            ("x_floor_m_per_sqrt_hz", ifo.x_floor_m_per_sqrt_hz),
            ("x_corner_hz", ifo.x_corner_hz),
            ("x_slope", ifo.x_slope),
        )?,
        ifo_angle: c.shape(
            "noise.ifo",
            (
                "angle_floor_rad_per_sqrt_hz",
                ifo.angle_floor_rad_per_sqrt_hz,
            ),
            ("angle_corner_hz", ifo.angle_corner_hz),
            ("angle_slope", ifo.angle_slope),
        )?,
        grs: grs_shapes,
        ldws: c.shape(
            "noise.ldws",
            (
                "angle_floor_rad_per_sqrt_hz",
                n.ldws.angle_floor_rad_per_sqrt_hz,
            ),
            ("corner_hz", n.ldws.corner_hz),
            ("slope", n.ldws.slope),
        )?,
        thrust_force,
        thrust_torque,
        degraded_force_factor: c.check(
            "noise.thrust.degraded_force_factor",
            th.degraded_force_factor,
        )?,
        degraded_torque_factor: c.check(
            "noise.thrust.degraded_torque_factor",
            th.degraded_torque_factor,
        )?,
        suspension_force,
        suspension_torque,
        tm_acceleration,
    };

    let st = &raw.stiffness;
    let stiffness = Stiffness {
        enabled: st.enabled,
        per_s2: [
            stiffness_matrix(&c, "stiffness.tm1", &st.tm1)?,
            stiffness_matrix(&c, "stiffness.tm2", &st.tm2)?,
        ],
    };

    let ct = &raw.crosstalk;
    let crosstalk = Crosstalk {
        enabled: ct.enabled,
        angular_convention: ct.angular_convention,
        c_xy: c.check("crosstalk.c_xy", ct.c_xy)?,
        c_xz: c.check("crosstalk.c_xz", ct.c_xz)?,
        c_xtheta_m_per_rad: c.check("crosstalk.c_xtheta_m_per_rad", ct.c_xtheta_m_per_rad)?,
        c_xeta_m_per_rad: c.check("crosstalk.c_xeta_m_per_rad", ct.c_xeta_m_per_rad)?,
        c_xphi_m_per_rad: c.check("crosstalk.c_xphi_m_per_rad", ct.c_xphi_m_per_rad)?,
    };

    let ac = &raw.actuation;
    let actuation = Actuation {
        thrust_force_gain: c.each("actuation.thrust_force_gain", &ac.thrust_force_gain)?,
        thrust_torque_gain: c.each("actuation.thrust_torque_gain", &ac.thrust_torque_gain)?,
        tm_gain: [
            c.each("actuation.tm1_gain", &ac.tm1_gain)?,
            c.each("actuation.tm2_gain", &ac.tm2_gain)?,
        ],
    };
    let sensing = Sensing {
        ifo_x1_to_x12: c.check("sensing.ifo_x1_to_x12", raw.sensing.ifo_x1_to_x12)?,
    };

    let rq = &raw.requirements;
    let requirements = Requirements {
        tm_acceleration,
        jitter_longitudinal_m_per_sqrt_hz: c.check(
            "requirements.jitter_longitudinal_m_per_sqrt_hz",
            rq.jitter_longitudinal_m_per_sqrt_hz,
        )?,
        jitter_angular_rad_per_sqrt_hz: c.check(
            "requirements.jitter_angular_rad_per_sqrt_hz",
            rq.jitter_angular_rad_per_sqrt_hz,
        )?,
        jitter_angular_corner_hz: c.check(
            "requirements.jitter_angular_corner_hz",
            rq.jitter_angular_corner_hz,
        )?,
    };

    let ex = &raw.experiments;
    let sines = |prefix: &str,
                 amplitude: (&str, f64),
                 freq_hz: &[f64; 3],
                 duration_s: f64|
     -> Check<SineInjection> {
        Ok(SineInjection {
            freq_hz: c.each(&format!("{prefix}.freq_hz"), freq_hz)?,
            amplitude: c.check(&format!("{prefix}.{}", amplitude.0), amplitude.1)?,
            duration_s: c.check(&format!("{prefix}.duration_s"), duration_s)?,
        })
    };
    let fi = &ex.force_injection;
    let ti = &ex.torque_injection;
    let gu = &ex.guidance;
    let es = &ex.estimator;
    let oa = &ex.opening_angle;
    let mut plant_angles_deg = Vec::with_capacity(oa.plant_angles_deg.len());
    for (i, a) in oa.plant_angles_deg.iter().enumerate() {
        plant_angles_deg.push(c.check(
            &indexed("experiments.opening_angle.plant_angles_deg", i),
            *a,
        )?);
    }
    let experiments = Experiments {
        force_injection: sines(
            "experiments.force_injection",
            ("amplitude_n", fi.amplitude_n),
            &fi.freq_hz,
            fi.duration_s,
        )?,
        torque_injection: sines(
            "experiments.torque_injection",
            ("amplitude_n_m", ti.amplitude_n_m),
            &ti.freq_hz,
            ti.duration_s,
        )?,
        guidance: sines(
            "experiments.guidance",
            ("amplitude_rad", gu.amplitude_rad),
            &gu.freq_hz,
            gu.duration_s,
        )?,
        estimator_force_amplitude_n: c.check(
            "experiments.estimator.force_amplitude_n",
            es.force_amplitude_n,
        )?,
        estimator_freq_hz: c.check("experiments.estimator.freq_hz", es.freq_hz)?,
        estimator_duration_s: c.check("experiments.estimator.duration_s", es.duration_s)?,
        scheme_angle_deg: c.check(
            "experiments.opening_angle.scheme_angle_deg",
            oa.scheme_angle_deg,
        )?,
        plant_angles_deg,
    };

    let name = raw.name.trim();
    if name.is_empty() {
        return Err(c.error(
            ErrorKind::OutOfRange,
            "name",
            "empty: expected a short scenario name".into(),
        ));
    }

    let campaign = raw.montecarlo.clone();
    let mut scenario = Scenario {
        source: source.to_string(),
        text: text.to_string(),
        name: name.to_string(),
        description: raw.description,
        simulation,
        spacecraft,
        test_mass,
        test_mass_side_m: side,
        geometry,
        control,
        noise,
        stiffness,
        crosstalk,
        actuation,
        sensing,
        requirements,
        experiments,
        montecarlo: None,
        overrides: Vec::new(),
    };
    if let Some(mc) = campaign {
        scenario.montecarlo = Some(crate::montecarlo::Campaign::validate(
            source, text, &mc, &scenario,
        )?);
    }
    Ok(scenario)
}

/// Checks `a[i]` then `b[i]` for each `i` (the order errors are found in).
fn interleaved(c: &Checker, a: (&str, &[f64; 3]), b: (&str, &[f64; 3])) -> Check<()> {
    for i in 0..3 {
        c.check(&indexed(a.0, i), a.1[i])?;
        c.check(&indexed(b.0, i), b.1[i])?;
    }
    Ok(())
}

fn acceleration_shape(
    c: &Checker,
    prefix: &str,
    f: &crate::file::TmAccelerationFile,
) -> Check<AccelerationShape> {
    let low = c.check(&format!("{prefix}.low_corner_hz"), f.low_corner_hz)?;
    let high = c.check(&format!("{prefix}.high_corner_hz"), f.high_corner_hz)?;
    if high <= low {
        return c.fail(
            &format!("{prefix}.high_corner_hz"),
            high,
            &format!("a corner above low_corner_hz = {} Hz", shown(low)),
        );
    }
    Ok(AccelerationShape {
        floor_m_per_s2_per_sqrt_hz: c.check(
            &format!("{prefix}.floor_m_per_s2_per_sqrt_hz"),
            f.floor_m_per_s2_per_sqrt_hz,
        )?,
        low_corner_hz: low,
        high_corner_hz: high,
    })
}

/// A symmetric positive-definite inertia tensor.
fn inertia(c: &Checker, key: &str, rows: &[[f64; 3]; 3]) -> Check<Matrix3<f64>> {
    for (i, row) in rows.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            if !v.is_finite() {
                return c.fail(&format!("{key}[{i}][{j}]"), *v, "a finite value in kg m^2");
            }
        }
    }
    let m = Matrix3::from_fn(|i, j| rows[i][j]);
    if (m - m.transpose()).amax() > 1e-9 * m.amax() {
        return Err(c.error(
            ErrorKind::Inconsistent,
            key,
            "not symmetric: expected a symmetric inertia tensor".into(),
        ));
    }
    let eigen = m.symmetric_eigenvalues();
    if eigen.iter().any(|&l| !(1e-2..=1e7).contains(&l)) {
        return Err(c.error(
            ErrorKind::OutOfRange,
            key,
            format!(
                "eigenvalues {:?}: expected a positive-definite inertia tensor with principal \
                 moments between 0.01 and 1e7 kg m^2",
                eigen.as_slice()
            ),
        ));
    }
    Ok(m)
}

fn stiffness_matrix(c: &Checker, key: &str, f: &TmStiffnessFile) -> Check<Matrix6<f64>> {
    match (&f.diagonal_per_s2, &f.matrix_per_s2) {
        (Some(_), Some(_)) => Err(c.error(
            ErrorKind::Inconsistent,
            key,
            "both diagonal_per_s2 and matrix_per_s2 are given: expected one of them".into(),
        )),
        (None, None) => Err(c.error(
            ErrorKind::MissingKey,
            key,
            "missing key: expected diagonal_per_s2 or matrix_per_s2".into(),
        )),
        (Some(d), None) => {
            c.each(&format!("{key}.diagonal_per_s2"), d)?;
            Ok(Matrix6::from_diagonal(&d.to_owned().into()))
        }
        (None, Some(m)) => {
            for (i, row) in m.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    c.check(&format!("{key}.matrix_per_s2[{i}][{j}]"), *v)?;
                }
            }
            Ok(Matrix6::from_fn(|i, j| m[i][j]))
        }
    }
}

/// The stabiliser-shape keys of a `[control.<group>]` table.
#[derive(Default)]
struct DesignKeys {
    lead_ratio: Option<f64>,
    integral_fraction: Option<f64>,
}

/// The keys of an attitude or suspension `[control.<group>]` table.
fn shape(d: &crate::file::LoopDesignFile) -> DesignKeys {
    DesignKeys {
        lead_ratio: d.lead_ratio,
        integral_fraction: d.integral_fraction,
    }
}

/// A group's roll-off from its `(roll_off_hz, roll_off_order)` keys: the
/// corner strictly above the group's highest crossover `crossover_hz` (a
/// low-pass at or below it removes the crossover's phase lead and more)
/// and below Nyquist; the order 1 or 2, 2 by default.
fn roll_off(
    c: &Checker,
    group: &str,
    (corner_hz, order): (Option<f64>, Option<f64>),
    crossover_hz: f64,
    nyquist: f64,
) -> Result<Option<RollOff>, ScenarioError> {
    let Some(corner_hz) = corner_hz else {
        return match order {
            Some(v) => Err(ScenarioError {
                value: Some(shown(v)),
                ..c.error(
                    ErrorKind::Inconsistent,
                    &format!("control.{group}.roll_off_order"),
                    format!(
                        "expected no order without a corner: set control.{group}.roll_off_hz too"
                    ),
                )
            }),
            None => Ok(None),
        };
    };
    let key = format!("control.{group}.roll_off_hz");
    if !(corner_hz.is_finite() && corner_hz > crossover_hz && corner_hz < nyquist) {
        return c.fail(
            &key,
            corner_hz,
            &format!(
                "a roll-off corner above the group's crossover, {} Hz, and below the Nyquist \
                 frequency, {} Hz",
                shown(crossover_hz),
                shown(nyquist)
            ),
        );
    }
    let order = match order {
        None => 2,
        Some(v) if v == 1.0 || v == 2.0 => v as u32,
        Some(v) => {
            return c.fail(
                &format!("control.{group}.roll_off_order"),
                v,
                "1 or 2 (a first-order or a second-order Butterworth low-pass)",
            )
        }
    };
    Ok(Some(RollOff { corner_hz, order }))
}

/// A group's stabiliser shape from its `control.<group>.*` keys, the
/// paper's where a key or the table is absent (the roll-off, which needs
/// the crossover, is [`roll_off`]'s).
fn design(c: &Checker, group: &str, keys: Option<DesignKeys>) -> Result<LoopDesign, ScenarioError> {
    let d = LoopDesign::DEFAULT;
    let DesignKeys {
        lead_ratio,
        integral_fraction,
    } = keys.unwrap_or_default();
    Ok(LoopDesign {
        lead_ratio: match lead_ratio {
            Some(v) => c.check(&format!("control.{group}.lead_ratio"), v)?,
            None => d.lead_ratio,
        },
        integral_fraction: match integral_fraction {
            Some(v) => c.check(&format!("control.{group}.integral_fraction"), v)?,
            None => d.integral_fraction,
        },
        roll_off: None,
    })
}
