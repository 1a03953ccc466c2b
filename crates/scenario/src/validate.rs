//! Parsing (TOML -> [`ScenarioFile`]) and validation ([`ScenarioFile`] -> [`Scenario`]).

use dfacs_geometry::Geometry;
use nalgebra::{Matrix3, Matrix6, Vector3};

use crate::file::{ScenarioFile, TmStiffnessFile};
use crate::*;

/// Parses `text` into the raw file structure, with key paths in errors.
pub(crate) fn parse(source: &str, text: &str) -> Result<ScenarioFile, ScenarioError> {
    let error = |key: Option<String>, span: Option<std::ops::Range<usize>>, message: String| {
        ScenarioError {
            file: source.to_string(),
            line: span.map(|s| line_of(text, s.start)),
            key,
            message,
        }
    };
    let deserializer = toml::Deserializer::parse(text).map_err(|e| {
        error(
            None,
            e.span(),
            format!("invalid TOML: {}", first_line(e.message())),
        )
    })?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = first_line(inner.message()).to_string();
        let mut key = (path != ".").then_some(path);
        let message = if let Some(field) = backticked(&message, "missing field `") {
            key = Some(join_key(key.as_deref(), field));
            "missing key: expected a value".to_string()
        } else if let Some(field) = backticked(&message, "unknown field `") {
            let expected = message
                .split_once(", expected ")
                .map(|(_, rest)| format!(": expected {rest}"))
                .unwrap_or_default();
            if !key.as_deref().is_some_and(|k| k.ends_with(field)) {
                key = Some(join_key(key.as_deref(), field));
            }
            format!("unknown key{expected}")
        } else {
            message
        };
        let line = inner
            .span()
            .map(|s| line_of(text, s.start))
            .or_else(|| key.as_deref().and_then(|k| find_line(text, k)));
        ScenarioError {
            file: source.to_string(),
            key,
            line,
            message,
        }
    })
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

/// 1-based line of byte offset `offset`.
fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The line where the (non-inline) key `key` is set, if it can be found.
pub(crate) fn find_line(text: &str, key: &str) -> Option<usize> {
    let key = key.split('[').next().unwrap_or(key);
    let (table, leaf) = key.rsplit_once('.').unwrap_or(("", key));
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(header) = line.strip_prefix('[').and_then(|l| l.split(']').next()) {
            current = header.trim().to_string();
        } else if let Some((k, _)) = line.split_once('=') {
            if current == table && k.trim() == leaf {
                return Some(i + 1);
            }
        }
    }
    None
}

/// Builds errors that name the file, key and line.
struct Checker<'a> {
    source: &'a str,
    text: &'a str,
}

type Check<T> = Result<T, ScenarioError>;

impl Checker<'_> {
    fn error(&self, key: &str, message: String) -> ScenarioError {
        ScenarioError {
            file: self.source.to_string(),
            key: Some(key.to_string()),
            line: find_line(self.text, key),
            message,
        }
    }

    fn fail<T>(&self, key: &str, value: f64, expected: &str) -> Check<T> {
        Err(self
            .error(key, format!("{value}: expected {expected}"))
            .with_value_in_key())
    }

    /// A finite value in `[lo, hi]`.
    fn range(&self, key: &str, value: f64, lo: f64, hi: f64, expected: &str) -> Check<f64> {
        if value.is_finite() && value >= lo && value <= hi {
            Ok(value)
        } else {
            self.fail(key, value, expected)
        }
    }

    fn finite(&self, key: &str, value: f64, unit: &str) -> Check<f64> {
        if value.is_finite() {
            Ok(value)
        } else {
            self.fail(key, value, &format!("a finite value in {unit}"))
        }
    }

    /// A noise floor: non-negative, at most 1 in its SI unit per sqrt(Hz)
    /// (no sensor or actuator of the model is within orders of magnitude
    /// of it; the PSD, its square, must stay far from overflow).
    fn floor(&self, key: &str, value: f64, unit: &str) -> Check<f64> {
        self.range(
            key,
            value,
            0.0,
            1.0,
            &format!("a floor between 0 and 1 {unit}"),
        )
    }

    /// A noise corner: above the noise low-frequency limit (below it the
    /// generators are flat) and below the Nyquist frequency.
    fn corner(&self, key: &str, value: f64, (f_low_hz, nyquist_hz): (f64, f64)) -> Check<f64> {
        if value.is_finite() && value > f_low_hz && value < nyquist_hz {
            Ok(value)
        } else {
            self.fail(
                key,
                value,
                &format!(
                    "a corner in Hz above simulation.noise_low_freq_limit_hz = {f_low_hz} Hz \
                     and below the Nyquist frequency {nyquist_hz} Hz"
                ),
            )
        }
    }

    /// A requirement level: positive, at most 1 in its SI unit per sqrt(Hz).
    fn requirement(&self, key: &str, value: f64, unit: &str) -> Check<f64> {
        if value.is_finite() && value > 0.0 && value <= 1.0 {
            Ok(value)
        } else {
            self.fail(key, value, &format!("a level above 0 and at most 1 {unit}"))
        }
    }

    /// A sine amplitude: non-negative, at most 1 in its SI unit (the model
    /// is linearised about rest).
    fn amplitude(&self, key: &str, value: f64, unit: &str) -> Check<f64> {
        self.range(
            key,
            value,
            0.0,
            1.0,
            &format!("an amplitude between 0 and 1 {unit} (the loop is linearised)"),
        )
    }

    /// A run length: at least one sample, at most 1e9 s (32 years).
    fn duration(&self, key: &str, value: f64, dt_s: f64) -> Check<f64> {
        self.range(
            key,
            value,
            dt_s,
            1e9,
            &format!("a duration between one sample ({dt_s} s) and 1e9 s"),
        )
    }

    fn slope(&self, key: &str, value: f64) -> Check<f64> {
        if [0.0, 0.5, 1.0, 2.0].contains(&value) {
            Ok(value)
        } else {
            self.fail(
                key,
                value,
                "one of 0 (white), 0.5 (1/sqrt(f)), 1 (1/f), 2 (1/f^2)",
            )
        }
    }

    /// A frequency in (0, Nyquist).
    fn frequency(&self, key: &str, value: f64, nyquist_hz: f64) -> Check<f64> {
        if value.is_finite() && value > 0.0 && value < nyquist_hz {
            Ok(value)
        } else {
            self.fail(
                key,
                value,
                &format!("a frequency in Hz between 0 and the Nyquist frequency {nyquist_hz} Hz"),
            )
        }
    }

    fn shape(
        &self,
        prefix: &str,
        floor: (&str, f64),
        corner: (&str, f64),
        slope: (&str, f64),
        (unit, band): (&str, (f64, f64)),
    ) -> Check<NoiseShape> {
        Ok(NoiseShape {
            floor: self.floor(&format!("{prefix}.{}", floor.0), floor.1, unit)?,
            corner_hz: self.corner(&format!("{prefix}.{}", corner.0), corner.1, band)?,
            slope: self.slope(&format!("{prefix}.{}", slope.0), slope.1)?,
        })
    }
}

impl ScenarioError {
    /// Moves a leading `value: ` of the message into the key (`key = value: expected ...`).
    fn with_value_in_key(mut self) -> Self {
        if let (Some(key), Some((value, rest))) = (self.key.as_mut(), self.message.split_once(": "))
        {
            key.push_str(&format!(" = {value}"));
            self.message = rest.to_string();
        }
        self
    }
}

fn indexed(key: &str, i: usize) -> String {
    format!("{key}[{i}]")
}

pub(crate) fn validate(source: &str, text: &str, raw: ScenarioFile) -> Check<Scenario> {
    let c = Checker { source, text };

    let sim = &raw.simulation;
    let rate = c.range(
        "simulation.dfacs_rate_hz",
        sim.dfacs_rate_hz,
        0.01,
        1000.0,
        "a rate between 0.01 and 1000 Hz",
    )?;
    let nyquist = 0.5 * rate;
    let simulation = Simulation {
        dfacs_rate_hz: rate,
        dt_s: 1.0 / rate,
        duration_s: c.duration("simulation.duration_s", sim.duration_s, 1.0 / rate)?,
        seed: sim.seed,
        // Below 1e-9 Hz (32 years a cycle) a 1/f^2 generator's gain
        // overflows before the first sample.
        noise_low_freq_limit_hz: c.range(
            "simulation.noise_low_freq_limit_hz",
            sim.noise_low_freq_limit_hz,
            1e-9,
            0.5 * nyquist,
            &format!(
                "a frequency between 1e-9 Hz and half the Nyquist frequency, {} Hz",
                0.5 * nyquist
            ),
        )?,
    };
    let band = (simulation.noise_low_freq_limit_hz, nyquist);

    let sc = &raw.spacecraft;
    let spacecraft = MassProperties {
        mass_kg: c.range(
            "spacecraft.mass_kg",
            sc.mass_kg,
            10.0,
            1e5,
            "a spacecraft mass between 10 and 100 000 kg (LISA Pathfinder 423 kg, LISA about 2000 kg)",
        )?,
        inertia_kg_m2: inertia(&c, "spacecraft.inertia_kg_m2", &sc.inertia_kg_m2)?,
    };

    let tm = &raw.test_masses;
    let tm_mass = c.range(
        "test_masses.mass_kg",
        tm.mass_kg,
        1e-3,
        100.0,
        "a test-mass mass between 0.001 and 100 kg (LISA 1.93 kg)",
    )?;
    let side = c.range(
        "test_masses.side_m",
        tm.side_m,
        1e-3,
        1.0,
        "a cube side between 0.001 and 1 m",
    )?;
    let test_mass = MassProperties {
        mass_kg: tm_mass,
        inertia_kg_m2: Matrix3::identity() * (tm_mass * side * side / 6.0),
    };

    let g = &raw.geometry;
    let angle = c.range(
        "geometry.opening_angle_deg",
        g.opening_angle_deg,
        50.0,
        70.0,
        "50..70 deg",
    )?;
    let housing = |key: &str, r: &[f64; 3]| -> Check<Vector3<f64>> {
        for (i, v) in r.iter().enumerate() {
            c.range(
                &indexed(key, i),
                *v,
                -10.0,
                10.0,
                "a coordinate between -10 and 10 m",
            )?;
        }
        Ok(Vector3::from(*r))
    };
    let h1 = housing("geometry.housing1_from_com_m", &g.housing1_from_com_m)?;
    let h2 = housing("geometry.housing2_from_com_m", &g.housing2_from_com_m)?;
    if (h2 - h1).norm() < 1e-3 {
        return Err(c.error(
            "geometry.housing2_from_com_m",
            "the two housings coincide: expected them at least 1 mm apart".into(),
        ));
    }
    let geometry =
        Geometry::from_degrees(angle, h1, h2).map_err(|e| c.error("geometry", e.to_string()))?;

    let ctl = &raw.control;
    let control = Control {
        drag_free_bandwidth_hz: c.range(
            "control.drag_free_bandwidth_hz",
            ctl.drag_free_bandwidth_hz,
            1e-6,
            nyquist,
            &format!("a bandwidth between 1e-6 Hz and the Nyquist frequency, {nyquist} Hz"),
        )?,
        attitude_bandwidth_hz: c.range(
            "control.attitude_bandwidth_hz",
            ctl.attitude_bandwidth_hz,
            1e-6,
            nyquist,
            &format!("a bandwidth between 1e-6 Hz and the Nyquist frequency, {nyquist} Hz"),
        )?,
        suspension_bandwidth_hz: c.range(
            "control.suspension_bandwidth_hz",
            ctl.suspension_bandwidth_hz,
            1e-6,
            nyquist,
            &format!("a bandwidth between 1e-6 Hz and the Nyquist frequency, {nyquist} Hz"),
        )?,
        computation_delay_samples: if ctl.computation_delay_samples <= 1 {
            ctl.computation_delay_samples
        } else {
            return c.fail(
                "control.computation_delay_samples",
                ctl.computation_delay_samples as f64,
                "0 or 1 samples",
            );
        },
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
            Some(v) => Some(c.range(
                "control.drag_free.z_bandwidth_hz",
                v,
                1e-6,
                nyquist,
                &format!("a bandwidth between 1e-6 Hz and the Nyquist frequency, {nyquist} Hz"),
            )?),
            None => None,
        },
    };

    let mut control = control;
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
    let grs_corner = c.corner("noise.grs.corner_hz", grs.corner_hz, band)?;
    let grs_slope = c.slope("noise.grs.slope", grs.slope)?;
    let mut grs_shapes = [NoiseShape {
        floor: 0.0,
        corner_hz: grs_corner,
        slope: grs_slope,
    }; 6];
    for i in 0..3 {
        grs_shapes[i].floor = c.floor(
            &indexed("noise.grs.position_floor_m_per_sqrt_hz", i),
            grs.position_floor_m_per_sqrt_hz[i],
            "m/sqrt(Hz)",
        )?;
        grs_shapes[i + 3].floor = c.floor(
            &indexed("noise.grs.angle_floor_rad_per_sqrt_hz", i),
            grs.angle_floor_rad_per_sqrt_hz[i],
            "rad/sqrt(Hz)",
        )?;
    }
    let th = &n.thrust;
    let th_corner = c.corner("noise.thrust.corner_hz", th.corner_hz, band)?;
    let th_slope = c.slope("noise.thrust.slope", th.slope)?;
    let mut thrust_force = [NoiseShape {
        floor: 0.0,
        corner_hz: th_corner,
        slope: th_slope,
    }; 3];
    let mut thrust_torque = thrust_force;
    for i in 0..3 {
        thrust_force[i].floor = c.floor(
            &indexed("noise.thrust.force_floor_n_per_sqrt_hz", i),
            th.force_floor_n_per_sqrt_hz[i],
            "N/sqrt(Hz)",
        )?;
        thrust_torque[i].floor = c.floor(
            &indexed("noise.thrust.torque_floor_n_m_per_sqrt_hz", i),
            th.torque_floor_n_m_per_sqrt_hz[i],
            "N m/sqrt(Hz)",
        )?;
    }
    let su = &n.suspension;
    let su_corner = c.corner("noise.suspension.corner_hz", su.corner_hz, band)?;
    let su_slope = c.slope("noise.suspension.slope", su.slope)?;
    let mut suspension_force = [NoiseShape {
        floor: 0.0,
        corner_hz: su_corner,
        slope: su_slope,
    }; 2];
    let mut suspension_torque = [NoiseShape {
        floor: 0.0,
        corner_hz: su_corner,
        slope: su_slope,
    }; 3];
    for (i, shape) in suspension_force.iter_mut().enumerate() {
        shape.floor = c.floor(
            &indexed("noise.suspension.force_floor_n_per_sqrt_hz", i),
            su.force_floor_n_per_sqrt_hz[i],
            "N/sqrt(Hz)",
        )?;
    }
    for (i, shape) in suspension_torque.iter_mut().enumerate() {
        shape.floor = c.floor(
            &indexed("noise.suspension.torque_floor_n_m_per_sqrt_hz", i),
            su.torque_floor_n_m_per_sqrt_hz[i],
            "N m/sqrt(Hz)",
        )?;
    }
    let tm_acceleration =
        acceleration_shape(&c, "noise.tm_acceleration", &n.tm_acceleration, band)?;
    let noise = Noise {
        ifo_x: c.shape(
            "noise.ifo",
            ("x_floor_m_per_sqrt_hz", ifo.x_floor_m_per_sqrt_hz),
            ("x_corner_hz", ifo.x_corner_hz),
            ("x_slope", ifo.x_slope),
            ("m/sqrt(Hz)", band),
        )?,
        ifo_angle: c.shape(
            "noise.ifo",
            (
                "angle_floor_rad_per_sqrt_hz",
                ifo.angle_floor_rad_per_sqrt_hz,
            ),
            ("angle_corner_hz", ifo.angle_corner_hz),
            ("angle_slope", ifo.angle_slope),
            ("rad/sqrt(Hz)", band),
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
            ("rad/sqrt(Hz)", band),
        )?,
        thrust_force,
        thrust_torque,
        degraded_force_factor: c.range(
            "noise.thrust.degraded_force_factor",
            th.degraded_force_factor,
            0.0,
            1e3,
            "a factor between 0 and 1000",
        )?,
        degraded_torque_factor: c.range(
            "noise.thrust.degraded_torque_factor",
            th.degraded_torque_factor,
            0.0,
            1e3,
            "a factor between 0 and 1000",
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
    let coefficient = |key: &str, v: f64| {
        c.range(
            &format!("crosstalk.{key}"),
            v,
            -1.0,
            1.0,
            "a coefficient between -1 and 1",
        )
    };
    let crosstalk = Crosstalk {
        enabled: ct.enabled,
        angular_convention: ct.angular_convention,
        c_xy: coefficient("c_xy", ct.c_xy)?,
        c_xz: coefficient("c_xz", ct.c_xz)?,
        c_xtheta_m_per_rad: coefficient("c_xtheta_m_per_rad", ct.c_xtheta_m_per_rad)?,
        c_xeta_m_per_rad: coefficient("c_xeta_m_per_rad", ct.c_xeta_m_per_rad)?,
        c_xphi_m_per_rad: coefficient("c_xphi_m_per_rad", ct.c_xphi_m_per_rad)?,
    };

    let rq = &raw.requirements;
    let requirements = Requirements {
        tm_acceleration,
        jitter_longitudinal_m_per_sqrt_hz: c.requirement(
            "requirements.jitter_longitudinal_m_per_sqrt_hz",
            rq.jitter_longitudinal_m_per_sqrt_hz,
            "m/sqrt(Hz)",
        )?,
        jitter_angular_rad_per_sqrt_hz: c.requirement(
            "requirements.jitter_angular_rad_per_sqrt_hz",
            rq.jitter_angular_rad_per_sqrt_hz,
            "rad/sqrt(Hz)",
        )?,
        jitter_angular_corner_hz: c.corner(
            "requirements.jitter_angular_corner_hz",
            rq.jitter_angular_corner_hz,
            band,
        )?,
    };

    let ex = &raw.experiments;
    let sines = |prefix: &str,
                 amplitude: (&str, f64, &str),
                 freq_hz: &[f64; 3],
                 duration_s: f64|
     -> Check<SineInjection> {
        let mut freqs = [0.0; 3];
        for (i, f) in freq_hz.iter().enumerate() {
            freqs[i] = c.frequency(&indexed(&format!("{prefix}.freq_hz"), i), *f, nyquist)?;
        }
        Ok(SineInjection {
            amplitude: c.amplitude(
                &format!("{prefix}.{}", amplitude.0),
                amplitude.1,
                amplitude.2,
            )?,
            freq_hz: freqs,
            duration_s: c.duration(&format!("{prefix}.duration_s"), duration_s, 1.0 / rate)?,
        })
    };
    let fi = &ex.force_injection;
    let ti = &ex.torque_injection;
    let gu = &ex.guidance;
    let es = &ex.estimator;
    let oa = &ex.opening_angle;
    let mut plant_angles_deg = Vec::with_capacity(oa.plant_angles_deg.len());
    for (i, a) in oa.plant_angles_deg.iter().enumerate() {
        plant_angles_deg.push(c.range(
            &indexed("experiments.opening_angle.plant_angles_deg", i),
            *a,
            50.0,
            70.0,
            "50..70 deg",
        )?);
    }
    let experiments = Experiments {
        force_injection: sines(
            "experiments.force_injection",
            ("amplitude_n", fi.amplitude_n, "N"),
            &fi.freq_hz,
            fi.duration_s,
        )?,
        torque_injection: sines(
            "experiments.torque_injection",
            ("amplitude_n_m", ti.amplitude_n_m, "N m"),
            &ti.freq_hz,
            ti.duration_s,
        )?,
        guidance: sines(
            "experiments.guidance",
            ("amplitude_rad", gu.amplitude_rad, "rad"),
            &gu.freq_hz,
            gu.duration_s,
        )?,
        estimator_force_amplitude_n: c.amplitude(
            "experiments.estimator.force_amplitude_n",
            es.force_amplitude_n,
            "N",
        )?,
        estimator_freq_hz: c.frequency("experiments.estimator.freq_hz", es.freq_hz, nyquist)?,
        estimator_duration_s: c.duration(
            "experiments.estimator.duration_s",
            es.duration_s,
            1.0 / rate,
        )?,
        scheme_angle_deg: c.range(
            "experiments.opening_angle.scheme_angle_deg",
            oa.scheme_angle_deg,
            50.0,
            70.0,
            "50..70 deg",
        )?,
        plant_angles_deg,
    };

    let name = raw.name.trim();
    if name.is_empty() {
        return Err(c.error("name", "empty: expected a short scenario name".into()));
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
        geometry,
        control,
        noise,
        stiffness,
        crosstalk,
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

fn acceleration_shape(
    c: &Checker,
    prefix: &str,
    f: &crate::file::TmAccelerationFile,
    band: (f64, f64),
) -> Check<AccelerationShape> {
    let low = c.corner(&format!("{prefix}.low_corner_hz"), f.low_corner_hz, band)?;
    let high = c.corner(&format!("{prefix}.high_corner_hz"), f.high_corner_hz, band)?;
    if high <= low {
        return c.fail(
            &format!("{prefix}.high_corner_hz"),
            high,
            &format!("a corner above low_corner_hz = {low} Hz"),
        );
    }
    Ok(AccelerationShape {
        floor_m_per_s2_per_sqrt_hz: c.floor(
            &format!("{prefix}.floor_m_per_s2_per_sqrt_hz"),
            f.floor_m_per_s2_per_sqrt_hz,
            "m s^-2/sqrt(Hz)",
        )?,
        low_corner_hz: low,
        high_corner_hz: high,
    })
}

/// A symmetric positive-definite inertia tensor.
fn inertia(c: &Checker, key: &str, rows: &[[f64; 3]; 3]) -> Check<Matrix3<f64>> {
    for (i, row) in rows.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            c.finite(&format!("{key}[{i}][{j}]"), *v, "kg m^2")?;
        }
    }
    let m = Matrix3::from_fn(|i, j| rows[i][j]);
    if (m - m.transpose()).amax() > 1e-9 * m.amax() {
        return Err(c.error(
            key,
            "not symmetric: expected a symmetric inertia tensor".into(),
        ));
    }
    let eigen = m.symmetric_eigenvalues();
    if eigen.iter().any(|&l| !(1e-2..=1e7).contains(&l)) {
        return Err(c.error(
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
    let limit = 1e-2;
    let expected = "a stiffness between -0.01 and 0.01 s^-2";
    match (&f.diagonal_per_s2, &f.matrix_per_s2) {
        (Some(_), Some(_)) => Err(c.error(
            key,
            "both diagonal_per_s2 and matrix_per_s2 are given: expected one of them".into(),
        )),
        (None, None) => Err(c.error(
            key,
            "missing key: expected diagonal_per_s2 or matrix_per_s2".into(),
        )),
        (Some(d), None) => {
            for (i, v) in d.iter().enumerate() {
                c.range(
                    &indexed(&format!("{key}.diagonal_per_s2"), i),
                    *v,
                    -limit,
                    limit,
                    expected,
                )?;
            }
            Ok(Matrix6::from_diagonal(&d.to_owned().into()))
        }
        (None, Some(m)) => {
            for (i, row) in m.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    c.range(
                        &format!("{key}.matrix_per_s2[{i}][{j}]"),
                        *v,
                        -limit,
                        limit,
                        expected,
                    )?;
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
            Some(v) => c.fail(
                &format!("control.{group}.roll_off_order"),
                v,
                &format!("no order without a corner: set control.{group}.roll_off_hz too"),
            ),
            None => Ok(None),
        };
    };
    let key = format!("control.{group}.roll_off_hz");
    if !(corner_hz.is_finite() && corner_hz > crossover_hz && corner_hz < nyquist) {
        return c.fail(
            &key,
            corner_hz,
            &format!(
                "a roll-off corner above the group's crossover, {crossover_hz} Hz, and below the \
                 Nyquist frequency, {nyquist} Hz"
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
            Some(v) => c.range(
                &format!("control.{group}.lead_ratio"),
                v,
                1.5,
                1000.0,
                "a lead ratio w_p/w_z from 1.5 to 1000 (11.5 to 86 deg of lead)",
            )?,
            None => d.lead_ratio,
        },
        integral_fraction: match integral_fraction {
            Some(v) => c.range(
                &format!("control.{group}.integral_fraction"),
                v,
                1e-4,
                0.5,
                "an integral corner from 1e-4 to 0.5 of the crossover (every loop keeps integral \
                 action against its DC force)",
            )?,
            None => d.integral_fraction,
        },
        roll_off: None,
    })
}
