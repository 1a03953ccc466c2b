//! The scenario keys, declared once: each key's dotted path, type, SI unit,
//! whether the file must give it, the values it allows, and how its
//! applied value is read back from a validated [`Scenario`].
//!
//! The validator takes each key's range from here ([`Allowed`]), an edit
//! ([`Scenario::with_overrides`]) is type-checked against it, a campaign's
//! dispersions read their applied values back through it
//! ([`read_back`](crate::montecarlo::read_back)), [`key_unit`](crate::key_unit)
//! is its unit column, and the scenario's identity ([`Scenario::hash`]) is
//! the canonical list of its read-back values. GUIDE.md's scenario
//! reference is tested against it.
//!
//! ```
//! use dfacs_scenario::keys::{key, KeyType};
//!
//! let mass = key("spacecraft.mass_kg").unwrap();
//! assert_eq!((mass.unit, mass.ty), ("kg", KeyType::Float));
//! assert_eq!(dfacs_scenario::key_unit("noise.grs.position_floor_m_per_sqrt_hz[2]"), "m/sqrt(Hz)");
//! assert!(key("spacecraft.mas_kg").is_none());
//! ```

use dfacs_geometry::TestMass;
use toml::Value;

use crate::locate::base_key;
use crate::{file::AngularCrosstalk, shown, LoopDesign, NoiseShape, Scenario};

/// The type of a key's value in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyType {
    /// A number (an integer is read as a float).
    Float,
    /// An integer.
    Integer,
    /// `true` or `false`.
    Bool,
    /// A string.
    String,
    /// Exactly this many numbers.
    FloatArray(usize),
    /// Exactly this many rows of exactly this many numbers.
    FloatMatrix(usize, usize),
    /// Any number of numbers.
    FloatList,
}

impl KeyType {
    /// The type as GUIDE.md's reference writes it (`float[3]`, `float[3][3]`).
    pub fn name(self) -> String {
        match self {
            KeyType::Float => "float".into(),
            KeyType::Integer => "integer".into(),
            KeyType::Bool => "bool".into(),
            KeyType::String => "string".into(),
            KeyType::FloatArray(n) => format!("float[{n}]"),
            KeyType::FloatMatrix(r, c) => format!("float[{r}][{c}]"),
            KeyType::FloatList => "float[]".into(),
        }
    }

    /// Whether `value` has this type at `depth` array indices into the key
    /// (`noise.grs.corner_hz` is depth 0, `...floor_m_per_sqrt_hz[1]` depth 1).
    pub(crate) fn accepts(self, value: &Value, depth: usize) -> bool {
        let number = |v: &Value| matches!(v, Value::Float(_) | Value::Integer(_));
        let numbers = |v: &Value, n: Option<usize>| match v {
            Value::Array(a) => n.is_none_or(|n| a.len() == n) && a.iter().all(number),
            _ => false,
        };
        match (self, depth) {
            (KeyType::Float, 0) => number(value),
            // An integral float (`2.0`) is an integer's value too.
            (KeyType::Integer, 0) => match value {
                Value::Integer(_) => true,
                Value::Float(f) => f.is_finite() && f.fract() == 0.0 && f.abs() < 9.0e18,
                _ => false,
            },
            (KeyType::Bool, 0) => matches!(value, Value::Boolean(_)),
            (KeyType::String, 0) => matches!(value, Value::String(_)),
            (KeyType::FloatArray(n), 0) => numbers(value, Some(n)),
            (KeyType::FloatList, 0) => numbers(value, None),
            (KeyType::FloatArray(_) | KeyType::FloatList, 1) => number(value),
            (KeyType::FloatMatrix(r, c), 0) => match value {
                Value::Array(rows) => rows.len() == r && rows.iter().all(|v| numbers(v, Some(c))),
                _ => false,
            },
            (KeyType::FloatMatrix(_, c), 1) => numbers(value, Some(c)),
            (KeyType::FloatMatrix(..), 2) => number(value),
            _ => false,
        }
    }

    /// Array indices the type takes (0 for a scalar).
    pub(crate) fn depth(self) -> usize {
        match self {
            KeyType::FloatArray(_) | KeyType::FloatList => 1,
            KeyType::FloatMatrix(..) => 2,
            _ => 0,
        }
    }
}

/// The values a key allows. Most ranges are fixed; the frequency-like ones
/// depend on the scenario's rate and lowest noise frequency ([`Bounds`]);
/// `Checked` keys are checked with the keys they depend on, in code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Allowed {
    /// A finite value in `[lo, hi]`.
    Range {
        /// Lowest allowed value.
        lo: f64,
        /// Highest allowed value.
        hi: f64,
        /// What the error says was expected.
        expected: &'static str,
    },
    /// A run length: from one sample to 1e9 s (32 years).
    Duration,
    /// The lowest noise frequency: 1e-9 Hz to half the Nyquist frequency
    /// (below 1e-9 Hz a 1/f^2 generator's gain overflows before its first
    /// sample).
    LowFrequencyLimit,
    /// A loop crossover: 1e-6 Hz to Nyquist.
    Bandwidth,
    /// A noise floor: 0 to 1 in its unit (no sensor or actuator of the
    /// model is within orders of magnitude of it; the PSD, its square, must
    /// stay far from overflow).
    Floor,
    /// A noise corner: strictly above the lowest noise frequency (below it
    /// the generators are flat) and below Nyquist.
    Corner,
    /// A noise slope: 0, 0.5, 1 or 2.
    Slope,
    /// A requirement level: above 0, at most 1 in its unit.
    Requirement,
    /// A sine amplitude: 0 to 1 in its unit (the loop is linearised about rest).
    Amplitude,
    /// A frequency strictly between 0 and Nyquist.
    Frequency,
    /// A non-empty string.
    NonEmpty,
    /// One of these strings.
    OneOf(&'static [&'static str]),
    /// Anything of the key's type.
    Any,
    /// Checked in code with the keys it depends on; the text says how.
    Checked(&'static str),
}

/// What the frequency-like ranges of [`Allowed`] depend on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// The loop period, s.
    pub dt_s: f64,
    /// Half the loop rate, Hz.
    pub nyquist_hz: f64,
    /// `simulation.noise_low_freq_limit_hz`.
    pub noise_low_freq_limit_hz: f64,
}

impl Allowed {
    /// `Ok` if `value` (of a key in `unit`) is allowed, else what was expected.
    pub fn check(&self, value: f64, unit: &str, b: &Bounds) -> Result<(), String> {
        let within = |lo: f64, hi: f64| value.is_finite() && value >= lo && value <= hi;
        let (ok, expected) = match *self {
            Allowed::Range { lo, hi, expected } => (within(lo, hi), expected.to_string()),
            Allowed::Duration => (
                within(b.dt_s, 1e9),
                format!(
                    "a duration between one sample ({} s) and 1e9 s",
                    shown(b.dt_s)
                ),
            ),
            Allowed::LowFrequencyLimit => (
                within(1e-9, 0.5 * b.nyquist_hz),
                format!(
                    "a frequency between 1e-9 Hz and half the Nyquist frequency, {} Hz",
                    shown(0.5 * b.nyquist_hz)
                ),
            ),
            Allowed::Bandwidth => (
                within(1e-6, b.nyquist_hz),
                format!(
                    "a bandwidth between 1e-6 Hz and the Nyquist frequency, {} Hz",
                    shown(b.nyquist_hz)
                ),
            ),
            Allowed::Floor => (within(0.0, 1.0), format!("a floor between 0 and 1 {unit}")),
            Allowed::Corner => (
                value.is_finite() && value > b.noise_low_freq_limit_hz && value < b.nyquist_hz,
                format!(
                    "a corner in Hz above simulation.noise_low_freq_limit_hz = {} Hz and below \
                     the Nyquist frequency {} Hz",
                    shown(b.noise_low_freq_limit_hz),
                    shown(b.nyquist_hz)
                ),
            ),
            Allowed::Slope => (
                [0.0, 0.5, 1.0, 2.0].contains(&value),
                "one of 0 (white), 0.5 (1/sqrt(f)), 1 (1/f), 2 (1/f^2)".to_string(),
            ),
            Allowed::Requirement => (
                value.is_finite() && value > 0.0 && value <= 1.0,
                format!("a level above 0 and at most 1 {unit}"),
            ),
            Allowed::Amplitude => (
                within(0.0, 1.0),
                format!("an amplitude between 0 and 1 {unit} (the loop is linearised)"),
            ),
            Allowed::Frequency => (
                value.is_finite() && value > 0.0 && value < b.nyquist_hz,
                format!(
                    "a frequency in Hz between 0 and the Nyquist frequency {} Hz",
                    shown(b.nyquist_hz)
                ),
            ),
            Allowed::NonEmpty | Allowed::OneOf(_) | Allowed::Any | Allowed::Checked(_) => {
                (true, String::new())
            }
        };
        if ok {
            Ok(())
        } else {
            Err(expected)
        }
    }
}

/// One key of the scenario file.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    /// Dotted path (`noise.grs.position_floor_m_per_sqrt_hz`).
    pub path: &'static str,
    /// Its type.
    pub ty: KeyType,
    /// SI unit of its value (`1` when dimensionless), as its name's suffix says.
    pub unit: &'static str,
    /// Whether a file must give it (else it has a default, or is one of
    /// two spellings of one value).
    pub required: bool,
    /// The values it allows.
    pub allowed: Allowed,
    /// Part of the scenario's canonical form (not for the second spelling
    /// of a value: a stiffness diagonal is its matrix's).
    pub canonical: bool,
    /// A value the canonical form leaves the key out at (every element
    /// equal to it): the default of a key added after scenario hashes were
    /// published, so that older scenarios keep theirs.
    pub omitted_at: Option<f64>,
    read: fn(&Scenario) -> Option<Value>,
}

impl Key {
    const fn new(
        path: &'static str,
        ty: KeyType,
        unit: &'static str,
        allowed: Allowed,
        read: fn(&Scenario) -> Option<Value>,
    ) -> Key {
        Key {
            path,
            ty,
            unit,
            required: true,
            allowed,
            canonical: true,
            omitted_at: None,
            read,
        }
    }

    /// An optional key added after scenario hashes were published, with
    /// the default `default` the canonical form omits it at.
    const fn added(mut self, default: f64) -> Key {
        self.required = false;
        self.omitted_at = Some(default);
        self
    }

    /// Whether the canonical form leaves out `value` of this key (see
    /// [`Key::omitted_at`]).
    pub fn omitted_at_default(&self, value: &Value) -> bool {
        fn all(v: &Value, d: f64) -> bool {
            match v {
                Value::Float(f) => *f == d,
                Value::Array(a) => a.iter().all(|v| all(v, d)),
                _ => false,
            }
        }
        self.omitted_at.is_some_and(|d| all(value, d))
    }

    const fn optional(mut self) -> Key {
        self.required = false;
        self
    }

    const fn alias(mut self) -> Key {
        self.required = false;
        self.canonical = false;
        self
    }

    /// The key's value in the validated scenario `s` (what a run uses),
    /// `None` where `s` has none (an absent roll-off).
    pub fn read(&self, s: &Scenario) -> Option<Value> {
        (self.read)(s)
    }
}

/// The key at `path` (array indices ignored), if the scenario has one.
pub fn key(path: &str) -> Option<&'static Key> {
    let base = base_key(path);
    KEYS.iter().find(|k| k.path == base)
}

fn float(v: f64) -> Option<Value> {
    Some(Value::Float(v))
}

fn floats(v: impl IntoIterator<Item = f64>) -> Option<Value> {
    Some(Value::Array(v.into_iter().map(Value::Float).collect()))
}

fn floors(shapes: &[NoiseShape]) -> Option<Value> {
    floats(shapes.iter().map(|s| s.floor))
}

fn rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Option<Value> {
    Some(Value::Array(
        (0..R)
            .map(|i| Value::Array((0..C).map(|j| Value::Float(m[(i, j)])).collect()))
            .collect(),
    ))
}

fn housing(s: &Scenario, tm: TestMass) -> Option<Value> {
    let h = s.geometry.housing_from_com_m(tm);
    floats([h[0], h[1], h[2]])
}

fn roll_off_hz(d: &LoopDesign) -> Option<Value> {
    d.roll_off.and_then(|r| float(r.corner_hz))
}

fn roll_off_order(d: &LoopDesign) -> Option<Value> {
    d.roll_off.map(|r| Value::Integer(i64::from(r.order)))
}

const ANGLE: Allowed = Allowed::Range {
    lo: 50.0,
    hi: 70.0,
    expected: "50..70 deg",
};
const LEAD_RATIO: Allowed = Allowed::Range {
    lo: 1.5,
    hi: 1000.0,
    expected: "a lead ratio w_p/w_z from 1.5 to 1000 (11.5 to 86 deg of lead)",
};
const INTEGRAL_FRACTION: Allowed = Allowed::Range {
    lo: 1e-4,
    hi: 0.5,
    expected: "an integral corner from 1e-4 to 0.5 of the crossover (every loop keeps integral \
               action against its DC force)",
};
const ROLL_OFF_HZ: Allowed =
    Allowed::Checked("above the group's highest crossover and below Nyquist");
const ROLL_OFF_ORDER: Allowed = Allowed::Checked("1 or 2, only with roll_off_hz");
const FACTOR: Allowed = Allowed::Range {
    lo: 0.0,
    hi: 1e3,
    expected: "a factor between 0 and 1000",
};
const STIFFNESS: Allowed = Allowed::Range {
    lo: -1e-2,
    hi: 1e-2,
    expected: "a stiffness between -0.01 and 0.01 s^-2",
};
const COEFFICIENT: Allowed = Allowed::Range {
    lo: -1.0,
    hi: 1.0,
    expected: "a coefficient between -1 and 1",
};
const GAIN: Allowed = Allowed::Range {
    lo: 0.5,
    hi: 1.5,
    expected: "a gain between 0.5 and 1.5",
};
const SENSING_CROSSTALK: Allowed = Allowed::Range {
    lo: -0.1,
    hi: 0.1,
    expected: "a coefficient between -0.1 and 0.1",
};
const COORDINATE: Allowed = Allowed::Range {
    lo: -10.0,
    hi: 10.0,
    expected: "a coordinate between -10 and 10 m",
};

use Allowed as A;
use KeyType as T;

/// Every key of a scenario file but the `[montecarlo]` section (its own
/// validation, [`crate::montecarlo`]), in the order of GUIDE.md's reference.
pub static KEYS: &[Key] = &[
    Key::new("name", T::String, "1", A::NonEmpty, |s| {
        Some(Value::String(s.name.clone()))
    }),
    Key::new("description", T::String, "1", A::Any, |s| {
        Some(Value::String(s.description.clone()))
    })
    .optional(),
    Key::new(
        "simulation.dfacs_rate_hz",
        T::Float,
        "Hz",
        A::Range {
            lo: 0.01,
            hi: 1000.0,
            expected: "a rate between 0.01 and 1000 Hz",
        },
        |s| float(s.simulation.dfacs_rate_hz),
    ),
    Key::new("simulation.duration_s", T::Float, "s", A::Duration, |s| {
        float(s.simulation.duration_s)
    }),
    Key::new("simulation.seed", T::Integer, "1", A::Any, |s| {
        // Seeds above 2^63 - 1 cannot be written in TOML.
        Some(Value::Integer(s.simulation.seed as i64))
    }),
    Key::new(
        "simulation.noise_low_freq_limit_hz",
        T::Float,
        "Hz",
        A::LowFrequencyLimit,
        |s| float(s.simulation.noise_low_freq_limit_hz),
    ),
    Key::new(
        "spacecraft.mass_kg",
        T::Float,
        "kg",
        A::Range {
            lo: 10.0,
            hi: 1e5,
            expected: "a spacecraft mass between 10 and 100 000 kg (LISA Pathfinder 423 kg, LISA \
                       about 2000 kg)",
        },
        |s| float(s.spacecraft.mass_kg),
    ),
    Key::new(
        "spacecraft.inertia_kg_m2",
        T::FloatMatrix(3, 3),
        "kg m^2",
        A::Checked("finite, symmetric, principal moments 0.01 to 1e7 kg m^2"),
        |s| rows(&s.spacecraft.inertia_kg_m2),
    ),
    Key::new(
        "test_masses.mass_kg",
        T::Float,
        "kg",
        A::Range {
            lo: 1e-3,
            hi: 100.0,
            expected: "a test-mass mass between 0.001 and 100 kg (LISA 1.93 kg)",
        },
        |s| float(s.test_mass.mass_kg),
    ),
    Key::new(
        "test_masses.side_m",
        T::Float,
        "m",
        A::Range {
            lo: 1e-3,
            hi: 1.0,
            expected: "a cube side between 0.001 and 1 m",
        },
        |s| float(s.test_mass_side_m),
    ),
    Key::new("geometry.opening_angle_deg", T::Float, "deg", ANGLE, |s| {
        float(s.geometry.opening_angle_deg())
    }),
    Key::new(
        "geometry.housing1_from_com_m",
        T::FloatArray(3),
        "m",
        COORDINATE,
        |s| housing(s, TestMass::One),
    ),
    Key::new(
        "geometry.housing2_from_com_m",
        T::FloatArray(3),
        "m",
        COORDINATE,
        |s| housing(s, TestMass::Two),
    ),
    Key::new(
        "control.drag_free_bandwidth_hz",
        T::Float,
        "Hz",
        A::Bandwidth,
        |s| float(s.control.drag_free_bandwidth_hz),
    ),
    Key::new(
        "control.attitude_bandwidth_hz",
        T::Float,
        "Hz",
        A::Bandwidth,
        |s| float(s.control.attitude_bandwidth_hz),
    ),
    Key::new(
        "control.suspension_bandwidth_hz",
        T::Float,
        "Hz",
        A::Bandwidth,
        |s| float(s.control.suspension_bandwidth_hz),
    ),
    Key::new(
        "control.computation_delay_samples",
        T::Integer,
        "samples",
        A::Range {
            lo: 0.0,
            hi: 1.0,
            expected: "0 or 1 samples",
        },
        |s| {
            Some(Value::Integer(i64::from(
                s.control.computation_delay_samples,
            )))
        },
    )
    .optional(),
    Key::new(
        "control.drag_free.lead_ratio",
        T::Float,
        "1",
        LEAD_RATIO,
        |s| float(s.control.drag_free_design.lead_ratio),
    )
    .optional(),
    Key::new(
        "control.drag_free.integral_fraction",
        T::Float,
        "1",
        INTEGRAL_FRACTION,
        |s| float(s.control.drag_free_design.integral_fraction),
    )
    .optional(),
    Key::new(
        "control.drag_free.roll_off_hz",
        T::Float,
        "Hz",
        ROLL_OFF_HZ,
        |s| roll_off_hz(&s.control.drag_free_design),
    )
    .optional(),
    Key::new(
        "control.drag_free.roll_off_order",
        T::Integer,
        "1",
        ROLL_OFF_ORDER,
        |s| roll_off_order(&s.control.drag_free_design),
    )
    .optional(),
    Key::new(
        "control.drag_free.z_bandwidth_hz",
        T::Float,
        "Hz",
        A::Bandwidth,
        |s| float(s.control.drag_free_z_hz()),
    )
    .optional(),
    Key::new(
        "control.attitude.lead_ratio",
        T::Float,
        "1",
        LEAD_RATIO,
        |s| float(s.control.attitude_design.lead_ratio),
    )
    .optional(),
    Key::new(
        "control.attitude.integral_fraction",
        T::Float,
        "1",
        INTEGRAL_FRACTION,
        |s| float(s.control.attitude_design.integral_fraction),
    )
    .optional(),
    Key::new(
        "control.attitude.roll_off_hz",
        T::Float,
        "Hz",
        ROLL_OFF_HZ,
        |s| roll_off_hz(&s.control.attitude_design),
    )
    .optional(),
    Key::new(
        "control.attitude.roll_off_order",
        T::Integer,
        "1",
        ROLL_OFF_ORDER,
        |s| roll_off_order(&s.control.attitude_design),
    )
    .optional(),
    Key::new(
        "control.suspension.lead_ratio",
        T::Float,
        "1",
        LEAD_RATIO,
        |s| float(s.control.suspension_design.lead_ratio),
    )
    .optional(),
    Key::new(
        "control.suspension.integral_fraction",
        T::Float,
        "1",
        INTEGRAL_FRACTION,
        |s| float(s.control.suspension_design.integral_fraction),
    )
    .optional(),
    Key::new(
        "control.suspension.roll_off_hz",
        T::Float,
        "Hz",
        ROLL_OFF_HZ,
        |s| roll_off_hz(&s.control.suspension_design),
    )
    .optional(),
    Key::new(
        "control.suspension.roll_off_order",
        T::Integer,
        "1",
        ROLL_OFF_ORDER,
        |s| roll_off_order(&s.control.suspension_design),
    )
    .optional(),
    Key::new(
        "noise.ifo.x_floor_m_per_sqrt_hz",
        T::Float,
        "m/sqrt(Hz)",
        A::Floor,
        |s| float(s.noise.ifo_x.floor),
    ),
    Key::new("noise.ifo.x_corner_hz", T::Float, "Hz", A::Corner, |s| {
        float(s.noise.ifo_x.corner_hz)
    }),
    Key::new("noise.ifo.x_slope", T::Float, "1", A::Slope, |s| {
        float(s.noise.ifo_x.slope)
    }),
    Key::new(
        "noise.ifo.angle_floor_rad_per_sqrt_hz",
        T::Float,
        "rad/sqrt(Hz)",
        A::Floor,
        |s| float(s.noise.ifo_angle.floor),
    ),
    Key::new(
        "noise.ifo.angle_corner_hz",
        T::Float,
        "Hz",
        A::Corner,
        |s| float(s.noise.ifo_angle.corner_hz),
    ),
    Key::new("noise.ifo.angle_slope", T::Float, "1", A::Slope, |s| {
        float(s.noise.ifo_angle.slope)
    }),
    Key::new(
        "noise.grs.position_floor_m_per_sqrt_hz",
        T::FloatArray(3),
        "m/sqrt(Hz)",
        A::Floor,
        |s| floors(&s.noise.grs[..3]),
    ),
    Key::new(
        "noise.grs.angle_floor_rad_per_sqrt_hz",
        T::FloatArray(3),
        "rad/sqrt(Hz)",
        A::Floor,
        |s| floors(&s.noise.grs[3..]),
    ),
    Key::new("noise.grs.corner_hz", T::Float, "Hz", A::Corner, |s| {
        float(s.noise.grs[0].corner_hz)
    }),
    Key::new("noise.grs.slope", T::Float, "1", A::Slope, |s| {
        float(s.noise.grs[0].slope)
    }),
    Key::new(
        "noise.ldws.angle_floor_rad_per_sqrt_hz",
        T::Float,
        "rad/sqrt(Hz)",
        A::Floor,
        |s| float(s.noise.ldws.floor),
    ),
    Key::new("noise.ldws.corner_hz", T::Float, "Hz", A::Corner, |s| {
        float(s.noise.ldws.corner_hz)
    }),
    Key::new("noise.ldws.slope", T::Float, "1", A::Slope, |s| {
        float(s.noise.ldws.slope)
    }),
    Key::new(
        "noise.thrust.force_floor_n_per_sqrt_hz",
        T::FloatArray(3),
        "N/sqrt(Hz)",
        A::Floor,
        |s| floors(&s.noise.thrust_force),
    ),
    Key::new(
        "noise.thrust.torque_floor_n_m_per_sqrt_hz",
        T::FloatArray(3),
        "N m/sqrt(Hz)",
        A::Floor,
        |s| floors(&s.noise.thrust_torque),
    ),
    Key::new("noise.thrust.corner_hz", T::Float, "Hz", A::Corner, |s| {
        float(s.noise.thrust_force[0].corner_hz)
    }),
    Key::new("noise.thrust.slope", T::Float, "1", A::Slope, |s| {
        float(s.noise.thrust_force[0].slope)
    }),
    Key::new(
        "noise.thrust.degraded_force_factor",
        T::Float,
        "1",
        FACTOR,
        |s| float(s.noise.degraded_force_factor),
    ),
    Key::new(
        "noise.thrust.degraded_torque_factor",
        T::Float,
        "1",
        FACTOR,
        |s| float(s.noise.degraded_torque_factor),
    ),
    Key::new(
        "noise.suspension.force_floor_n_per_sqrt_hz",
        T::FloatArray(2),
        "N/sqrt(Hz)",
        A::Floor,
        |s| floors(&s.noise.suspension_force),
    ),
    Key::new(
        "noise.suspension.torque_floor_n_m_per_sqrt_hz",
        T::FloatArray(3),
        "N m/sqrt(Hz)",
        A::Floor,
        |s| floors(&s.noise.suspension_torque),
    ),
    Key::new(
        "noise.suspension.corner_hz",
        T::Float,
        "Hz",
        A::Corner,
        |s| float(s.noise.suspension_force[0].corner_hz),
    ),
    Key::new("noise.suspension.slope", T::Float, "1", A::Slope, |s| {
        float(s.noise.suspension_force[0].slope)
    }),
    Key::new(
        "noise.tm_acceleration.floor_m_per_s2_per_sqrt_hz",
        T::Float,
        "m s^-2/sqrt(Hz)",
        A::Floor,
        |s| float(s.noise.tm_acceleration.floor_m_per_s2_per_sqrt_hz),
    ),
    Key::new(
        "noise.tm_acceleration.low_corner_hz",
        T::Float,
        "Hz",
        A::Corner,
        |s| float(s.noise.tm_acceleration.low_corner_hz),
    ),
    Key::new(
        "noise.tm_acceleration.high_corner_hz",
        T::Float,
        "Hz",
        A::Corner,
        |s| float(s.noise.tm_acceleration.high_corner_hz),
    ),
    Key::new("stiffness.enabled", T::Bool, "1", A::Any, |s| {
        Some(Value::Boolean(s.stiffness.enabled))
    }),
    Key::new(
        "stiffness.tm1.diagonal_per_s2",
        T::FloatArray(6),
        "s^-2",
        STIFFNESS,
        |s| floats((0..6).map(|i| s.stiffness.per_s2[0][(i, i)])),
    )
    .alias(),
    Key::new(
        "stiffness.tm1.matrix_per_s2",
        T::FloatMatrix(6, 6),
        "s^-2",
        STIFFNESS,
        |s| rows(&s.stiffness.per_s2[0]),
    )
    .optional(),
    Key::new(
        "stiffness.tm2.diagonal_per_s2",
        T::FloatArray(6),
        "s^-2",
        STIFFNESS,
        |s| floats((0..6).map(|i| s.stiffness.per_s2[1][(i, i)])),
    )
    .alias(),
    Key::new(
        "stiffness.tm2.matrix_per_s2",
        T::FloatMatrix(6, 6),
        "s^-2",
        STIFFNESS,
        |s| rows(&s.stiffness.per_s2[1]),
    )
    .optional(),
    Key::new("crosstalk.enabled", T::Bool, "1", A::Any, |s| {
        Some(Value::Boolean(s.crosstalk.enabled))
    }),
    Key::new(
        "crosstalk.angular_convention",
        T::String,
        "1",
        A::OneOf(&["force_per_torque", "acceleration_per_angular_acceleration"]),
        |s| {
            Some(Value::String(
                match s.crosstalk.angular_convention {
                    AngularCrosstalk::ForcePerTorque => "force_per_torque",
                    AngularCrosstalk::AccelerationPerAngularAcceleration => {
                        "acceleration_per_angular_acceleration"
                    }
                }
                .to_string(),
            ))
        },
    )
    .optional(),
    Key::new("crosstalk.c_xy", T::Float, "1", COEFFICIENT, |s| {
        float(s.crosstalk.c_xy)
    }),
    Key::new("crosstalk.c_xz", T::Float, "1", COEFFICIENT, |s| {
        float(s.crosstalk.c_xz)
    }),
    Key::new(
        "crosstalk.c_xtheta_m_per_rad",
        T::Float,
        "m/rad",
        COEFFICIENT,
        |s| float(s.crosstalk.c_xtheta_m_per_rad),
    ),
    Key::new(
        "crosstalk.c_xeta_m_per_rad",
        T::Float,
        "m/rad",
        COEFFICIENT,
        |s| float(s.crosstalk.c_xeta_m_per_rad),
    ),
    Key::new(
        "crosstalk.c_xphi_m_per_rad",
        T::Float,
        "m/rad",
        COEFFICIENT,
        |s| float(s.crosstalk.c_xphi_m_per_rad),
    ),
    Key::new(
        "actuation.thrust_force_gain",
        T::FloatArray(3),
        "1",
        GAIN,
        |s| floats(s.actuation.thrust_force_gain),
    )
    .added(1.0),
    Key::new(
        "actuation.thrust_torque_gain",
        T::FloatArray(3),
        "1",
        GAIN,
        |s| floats(s.actuation.thrust_torque_gain),
    )
    .added(1.0),
    Key::new("actuation.tm1_gain", T::FloatArray(6), "1", GAIN, |s| {
        floats(s.actuation.tm_gain[0])
    })
    .added(1.0),
    Key::new("actuation.tm2_gain", T::FloatArray(6), "1", GAIN, |s| {
        floats(s.actuation.tm_gain[1])
    })
    .added(1.0),
    Key::new(
        "sensing.ifo_x1_to_x12",
        T::Float,
        "1",
        SENSING_CROSSTALK,
        |s| float(s.sensing.ifo_x1_to_x12),
    )
    .added(0.0),
    Key::new(
        "requirements.jitter_longitudinal_m_per_sqrt_hz",
        T::Float,
        "m/sqrt(Hz)",
        A::Requirement,
        |s| float(s.requirements.jitter_longitudinal_m_per_sqrt_hz),
    ),
    Key::new(
        "requirements.jitter_angular_rad_per_sqrt_hz",
        T::Float,
        "rad/sqrt(Hz)",
        A::Requirement,
        |s| float(s.requirements.jitter_angular_rad_per_sqrt_hz),
    ),
    Key::new(
        "requirements.jitter_angular_corner_hz",
        T::Float,
        "Hz",
        A::Corner,
        |s| float(s.requirements.jitter_angular_corner_hz),
    ),
    Key::new(
        "experiments.force_injection.amplitude_n",
        T::Float,
        "N",
        A::Amplitude,
        |s| float(s.experiments.force_injection.amplitude),
    ),
    Key::new(
        "experiments.force_injection.freq_hz",
        T::FloatArray(3),
        "Hz",
        A::Frequency,
        |s| floats(s.experiments.force_injection.freq_hz),
    ),
    Key::new(
        "experiments.force_injection.duration_s",
        T::Float,
        "s",
        A::Duration,
        |s| float(s.experiments.force_injection.duration_s),
    ),
    Key::new(
        "experiments.torque_injection.amplitude_n_m",
        T::Float,
        "N m",
        A::Amplitude,
        |s| float(s.experiments.torque_injection.amplitude),
    ),
    Key::new(
        "experiments.torque_injection.freq_hz",
        T::FloatArray(3),
        "Hz",
        A::Frequency,
        |s| floats(s.experiments.torque_injection.freq_hz),
    ),
    Key::new(
        "experiments.torque_injection.duration_s",
        T::Float,
        "s",
        A::Duration,
        |s| float(s.experiments.torque_injection.duration_s),
    ),
    Key::new(
        "experiments.guidance.amplitude_rad",
        T::Float,
        "rad",
        A::Amplitude,
        |s| float(s.experiments.guidance.amplitude),
    ),
    Key::new(
        "experiments.guidance.freq_hz",
        T::FloatArray(3),
        "Hz",
        A::Frequency,
        |s| floats(s.experiments.guidance.freq_hz),
    ),
    Key::new(
        "experiments.guidance.duration_s",
        T::Float,
        "s",
        A::Duration,
        |s| float(s.experiments.guidance.duration_s),
    ),
    Key::new(
        "experiments.estimator.force_amplitude_n",
        T::Float,
        "N",
        A::Amplitude,
        |s| float(s.experiments.estimator_force_amplitude_n),
    ),
    Key::new(
        "experiments.estimator.freq_hz",
        T::Float,
        "Hz",
        A::Frequency,
        |s| float(s.experiments.estimator_freq_hz),
    ),
    Key::new(
        "experiments.estimator.duration_s",
        T::Float,
        "s",
        A::Duration,
        |s| float(s.experiments.estimator_duration_s),
    ),
    Key::new(
        "experiments.opening_angle.scheme_angle_deg",
        T::Float,
        "deg",
        ANGLE,
        |s| float(s.experiments.scheme_angle_deg),
    ),
    Key::new(
        "experiments.opening_angle.plant_angles_deg",
        T::FloatList,
        "deg",
        ANGLE,
        |s| floats(s.experiments.plant_angles_deg.iter().copied()),
    ),
];
