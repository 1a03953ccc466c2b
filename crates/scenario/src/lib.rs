//! Scenario files of dfacs: TOML on disk ([`ScenarioFile`], serde only,
//! unknown keys rejected) checked once into a [`Scenario`] of validated
//! physical parameters in SI units that every experiment reads.
//!
//! Every error names the file, the key path (and line where it can) and
//! what was expected, and says what kind of error it is
//! ([`ErrorKind`]), so a caller can match it:
//!
//! ```
//! use dfacs_scenario::{ErrorKind, Scenario};
//!
//! let text = dfacs_scenario::NOMINAL_TOML.replace(
//!     "opening_angle_deg = 60.0",
//!     "opening_angle_deg = 160.0",
//! );
//! let err = Scenario::from_toml("x.toml", &text).unwrap_err();
//! assert_eq!(err.kind, ErrorKind::OutOfRange);
//! assert_eq!(err.key.as_deref(), Some("geometry.opening_angle_deg"));
//! assert_eq!(err.value.as_deref(), Some("160"));
//! assert!(err.to_string().starts_with("x.toml: geometry.opening_angle_deg = 160"));
//! assert!(err.to_string().contains("expected 50..70 deg"));
//! ```
//!
//! A `Scenario` is valid by construction: its fields are read through
//! accessors, and the one way to change it is an edit of its file's value
//! tree, validated again ([`Scenario::with_overrides`]). The edited
//! scenario's text, hash and [`Scenario::overrides`] describe the run, so
//! logs that attach it can be re-run. Any TOML value can be set (a float,
//! an integer, a bool, a string, an array or a table); the key registry
//! ([`keys`]) checks its type first.
//!
//! ```
//! use dfacs_scenario::{Override, Scenario};
//!
//! let nominal = Scenario::nominal();
//! let s = nominal
//!     .with_overrides(&[
//!         Override::new("geometry.opening_angle_deg", 61.0),
//!         Override::new("crosstalk.enabled", true),
//!     ])
//!     .unwrap();
//! assert!((s.geometry().opening_angle_deg() - 61.0).abs() < 1e-12);
//! assert!(s.crosstalk().enabled);
//! assert_ne!(s.hash(), nominal.hash());
//! assert_eq!(s.overrides()[0].to_string(), "geometry.opening_angle_deg = 61.0");
//! ```
//!
//! Fields cannot be assigned: this does not compile.
//!
//! ```compile_fail,E0616
//! let mut s = dfacs_scenario::Scenario::nominal();
//! s.spacecraft.mass_kg = 600.0; // private field: use with_overrides
//! ```
//!
//! ```compile_fail,E0594
//! let s = dfacs_scenario::Scenario::nominal();
//! s.spacecraft().mass_kg = 600.0; // a shared reference: read-only
//! ```
//!
//! The nominal LISA scenario is embedded ([`NOMINAL_TOML`],
//! [`Scenario::nominal`]); `scenarios/lpf.toml` carries LISA Pathfinder mass
//! properties.

mod edit;
pub mod file;
pub mod keys;
mod locate;
pub mod montecarlo;
mod sources;
mod validate;

pub use edit::Override;
pub use sources::{NoiseSource, SourceKind};

use std::fmt;
use std::path::Path;

use dfacs_geometry::Geometry;
use nalgebra::{Matrix3, Matrix6};

pub use file::{AngularCrosstalk, ScenarioFile};

/// The TOML crate of [`Override`]'s values and [`keys::Key::read`]'s, so a
/// program builds them without a `toml` dependency of its own
/// (`dfacs_scenario::toml::Value`).
pub use dfacs_geometry::{echoed, shown};
pub use toml;

/// What a seed key (`simulation.seed`, `montecarlo.seed`) accepts.
pub const SEED_RANGE: &str = "expected an integer from 0 to 2^63-1 = 9223372036854775807";

/// Most frequencies of a frequency-domain grid (`montecarlo.frequency_points`,
/// the subcommands' `--points`): more is no finer a picture, and a grid is
/// allocated, and evaluated, whole.
pub const MAX_FREQUENCY_POINTS: usize = 100_000;

/// The embedded nominal scenario (`scenarios/nominal.toml`).
pub const NOMINAL_TOML: &str = include_str!("../../../scenarios/nominal.toml");

/// Name under which the embedded nominal scenario reports errors.
pub const NOMINAL_SOURCE: &str = "<embedded scenarios/nominal.toml>";

/// What is wrong with a scenario, for a caller to match on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file could not be read.
    Io,
    /// Not valid TOML.
    Syntax,
    /// A key the scenario does not have (misspelt, or in the wrong table).
    UnknownKey,
    /// A required key is missing.
    MissingKey,
    /// A value of the wrong type or shape (a string for a number, two
    /// numbers for three).
    WrongType,
    /// A value outside the key's allowed range.
    OutOfRange,
    /// Values that do not fit together (two housings at one place, a
    /// stiffness given twice, an order without a roll-off corner).
    Inconsistent,
    /// An edit's or a dispersion's path is not a key path.
    InvalidPath,
}

/// A scenario that could not be read, parsed, edited or validated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {}{message}", describe(self))]
pub struct ScenarioError {
    /// What kind of error.
    pub kind: ErrorKind,
    /// The file, as given.
    pub file: String,
    /// Dotted key path (`geometry.opening_angle_deg`,
    /// `noise.grs.position_floor_m_per_sqrt_hz[2]`), `None` for an error
    /// outside any key (a syntax error, an unreadable file).
    pub key: Option<String>,
    /// The refused value, as the message shows it, where there is one.
    pub value: Option<String>,
    /// 1-based line in the file, where known (not for an edited value).
    pub line: Option<usize>,
    /// Who set the refused value, for an edit ([`Override::origin`]).
    pub origin: Option<String>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl ScenarioError {
    /// An error of `kind` at `key` of `file`.
    pub(crate) fn at(kind: ErrorKind, file: &str, key: Option<&str>, message: String) -> Self {
        ScenarioError {
            kind,
            file: file.to_string(),
            key: key.map(str::to_string),
            value: None,
            line: None,
            origin: None,
            message,
        }
    }
}

fn describe(e: &ScenarioError) -> String {
    let mut out = String::new();
    if let Some(k) = &e.key {
        out.push_str(&echoed(k));
        if let Some(v) = &e.value {
            out.push_str(&format!(" = {}", echoed(v)));
        }
    }
    let mut notes = Vec::new();
    if let Some(l) = e.line {
        notes.push(format!("line {l}"));
    }
    if let Some(o) = &e.origin {
        notes.push(format!("set by {}", echoed(o)));
    }
    match (out.is_empty(), notes.is_empty()) {
        (true, true) => {}
        (true, false) => out = format!("{}: ", notes.join(", ")),
        (false, true) => out.push_str(": "),
        (false, false) => out.push_str(&format!(" ({}): ", notes.join(", "))),
    }
    out
}

/// Amplitude spectral density `floor * sqrt(1 + (corner_hz/f)^(2 slope))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseShape {
    /// High-frequency floor, in the channel's unit per sqrt(Hz).
    pub floor: f64,
    /// Corner below which the ASD rises as f^-slope.
    pub corner_hz: f64,
    /// 0 (white), 0.5, 1 or 2.
    pub slope: f64,
}

impl NoiseShape {
    /// The ASD at `freq_hz`.
    pub fn asd(&self, freq_hz: f64) -> f64 {
        self.floor * (1.0 + (self.corner_hz / freq_hz).powf(2.0 * self.slope)).sqrt()
    }

    /// The same shape with its floor multiplied by `factor`.
    pub fn scaled(&self, factor: f64) -> NoiseShape {
        NoiseShape {
            floor: self.floor * factor,
            ..*self
        }
    }
}

/// The LISA-style acceleration shape
/// `floor * sqrt(1 + (low_corner/f)^2) * sqrt(1 + (f/high_corner)^4)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelerationShape {
    /// Floor, m s^-2 / sqrt(Hz).
    pub floor_m_per_s2_per_sqrt_hz: f64,
    /// Low corner.
    pub low_corner_hz: f64,
    /// High corner.
    pub high_corner_hz: f64,
}

impl AccelerationShape {
    /// The ASD at `freq_hz`.
    pub fn asd(&self, freq_hz: f64) -> f64 {
        self.floor_m_per_s2_per_sqrt_hz
            * (1.0 + (self.low_corner_hz / freq_hz).powi(2)).sqrt()
            * (1.0 + (freq_hz / self.high_corner_hz).powi(4)).sqrt()
    }
}

/// Run-wide settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulation {
    /// DFACS sample rate.
    pub dfacs_rate_hz: f64,
    /// Its period, `1 / dfacs_rate_hz`.
    pub dt_s: f64,
    /// Default run length.
    pub duration_s: f64,
    /// Master seed.
    pub seed: u64,
    /// Red noise spectra are flat below this frequency.
    pub noise_low_freq_limit_hz: f64,
}

/// Mass properties of a rigid body.
#[derive(Clone, Debug, PartialEq)]
pub struct MassProperties {
    /// Mass.
    pub mass_kg: f64,
    /// Inertia tensor about the centre of mass (B axes for the S/C, housing axes for a TM).
    pub inertia_kg_m2: Matrix3<f64>,
}

/// Loop bandwidths and controller settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Control {
    /// Drag-free crossover.
    pub drag_free_bandwidth_hz: f64,
    /// Attitude crossover.
    pub attitude_bandwidth_hz: f64,
    /// Suspension crossover.
    pub suspension_bandwidth_hz: f64,
    /// Controller computation delay in samples (0 or 1).
    pub computation_delay_samples: u32,
    /// Shape of the drag-free stabilisers.
    pub drag_free_design: LoopDesign,
    /// Shape of the attitude stabilisers.
    pub attitude_design: LoopDesign,
    /// Shape of the suspension stabilisers.
    pub suspension_design: LoopDesign,
    /// Crossover of the drag-free z loop (sensed by TM1's GRS z, where the
    /// x loops use the IFO), when it is not `drag_free_bandwidth_hz`.
    pub drag_free_z_bandwidth_hz: Option<f64>,
}

impl Control {
    /// The crossover of the drag-free z loop.
    pub fn drag_free_z_hz(&self) -> f64 {
        self.drag_free_z_bandwidth_hz
            .unwrap_or(self.drag_free_bandwidth_hz)
    }
}

/// The shape of a group's lead-integral stabilisers (the crossover is the
/// group's bandwidth): `C(s) = k (1 + w_i/s) (1 + s/w_z) / (1 + s/w_p)`
/// with `w_p / w_z` the lead ratio and `w_i` the integral fraction times
/// the crossover, followed by an optional low-pass roll-off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopDesign {
    /// Lead ratio `w_p / w_z` (maximum phase lead at the crossover).
    pub lead_ratio: f64,
    /// Integral corner over the crossover.
    pub integral_fraction: f64,
    /// Low-pass after the lead (none in the paper's loops).
    pub roll_off: Option<RollOff>,
}

/// A unit-DC-gain low-pass in series with a stabiliser, steepening the
/// loop's fall above the crossover (less sensing noise into the actuators)
/// at the cost of phase at the crossover: order 1 `w_r/(s + w_r)`, order 2
/// the Butterworth `w_r^2/(s^2 + sqrt(2) w_r s + w_r^2)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollOff {
    /// Corner `w_r / 2 pi`, Hz.
    pub corner_hz: f64,
    /// 1 or 2.
    pub order: u32,
}

impl RollOff {
    /// Phase lag at `freq_hz`, rad, of the continuous low-pass.
    pub fn phase_lag_rad(&self, freq_hz: f64) -> f64 {
        let u = freq_hz / self.corner_hz;
        match self.order {
            1 => u.atan(),
            _ => (std::f64::consts::SQRT_2 * u).atan2(1.0 - u * u),
        }
    }
}

impl LoopDesign {
    /// The design of the paper's loops: lead ratio 12 (57.8 deg of lead),
    /// integral corner a tenth of the crossover.
    pub const DEFAULT: LoopDesign = LoopDesign {
        lead_ratio: 12.0,
        integral_fraction: 0.1,
        roll_off: None,
    };
}

impl Default for LoopDesign {
    fn default() -> Self {
        LoopDesign::DEFAULT
    }
}

/// Every sensing and actuation noise; TM-indexed arrays hold the same shapes
/// for both TMs.
#[derive(Clone, Debug, PartialEq)]
pub struct Noise {
    /// IFO x1, x2.
    pub ifo_x: NoiseShape,
    /// IFO eta and phi of each TM.
    pub ifo_angle: NoiseShape,
    /// GRS x, y, z, theta, eta, phi of each TM.
    pub grs: [NoiseShape; 6],
    /// Each raw LDWS angle.
    pub ldws: NoiseShape,
    /// Thrust forces along X, Y, Z (nominal, not degraded).
    pub thrust_force: [NoiseShape; 3],
    /// Thrust torques about X, Y, Z (nominal).
    pub thrust_torque: [NoiseShape; 3],
    /// "Degraded stability" factor on thrust forces.
    pub degraded_force_factor: f64,
    /// "Degraded stability" factor on thrust torques.
    pub degraded_torque_factor: f64,
    /// Suspension forces along y, z of each TM.
    pub suspension_force: [NoiseShape; 2],
    /// Suspension torques about x, y, z of each TM.
    pub suspension_torque: [NoiseShape; 3],
    /// Stray acceleration of each TM (per axis).
    pub tm_acceleration: AccelerationShape,
}

/// One noise input of the closed loop: its source (the dynamics input is
/// `noise_<source>`), its shape and the unit of its floor.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseChannel {
    /// The source: `x1_ifo`, `eta2_ldws`, `thrust_F_X`, `sus_N_z2`, `acc_x1`, ...
    pub source: NoiseSource,
    /// Its ASD shape.
    pub shape: NoiseShape,
    /// Unit of the ASD: `m`, `rad`, `N`, `N m` or `m/s^2`, per sqrt(Hz).
    pub unit: &'static str,
}

impl NoiseChannel {
    /// The channel's name, its source's label (`x1_ifo`, `thrust_F_X`).
    pub fn name(&self) -> &'static str {
        self.source.label()
    }
}

impl Noise {
    /// Every noise input of the closed loop, in the dynamics' input order
    /// ([`NoiseSource::ALL`]): the 18 TM sensor channels (IFO x, eta, phi
    /// then GRS x..phi, per TM, in scheme column order), the 4 raw LDWS
    /// angles, the 6 thrust channels, the 10 suspension actuation channels
    /// (y, z, theta, eta, phi per TM) and the 6 TM stray accelerations
    /// (x, y, z per TM).
    ///
    /// The stray acceleration realises `floor * sqrt(1 + (low_corner/f)^2)`:
    /// the `(f/high_corner)^4` relaxation of the LISA requirement is an
    /// allocation for other noise, not a force, and is not realised.
    pub fn channels(&self, degraded: bool) -> Vec<NoiseChannel> {
        NoiseSource::ALL
            .into_iter()
            .map(|source| NoiseChannel {
                source,
                shape: self.shape(source, degraded),
                unit: source.unit(),
            })
            .collect()
    }

    /// The ASD shape of `source` (thrust channels scaled by the
    /// "degraded stability" factors when `degraded`).
    pub fn shape(&self, source: NoiseSource, degraded: bool) -> NoiseShape {
        // Its position among the sources of its kind, in [`NoiseSource::ALL`]
        // order (per TM where the kind has both: x1..phi1 then x2..phi2).
        let kind = source.kind();
        let k = NoiseSource::ALL[..source.index()]
            .iter()
            .filter(|s| s.kind() == kind)
            .count();
        let (kf, kt) = if degraded {
            (self.degraded_force_factor, self.degraded_torque_factor)
        } else {
            (1.0, 1.0)
        };
        match kind {
            SourceKind::Ifo if k.is_multiple_of(3) => self.ifo_x,
            SourceKind::Ifo => self.ifo_angle,
            SourceKind::Grs => self.grs[k % 6],
            SourceKind::Ldws => self.ldws,
            SourceKind::ThrustForce => self.thrust_force[k].scaled(kf),
            SourceKind::ThrustTorque => self.thrust_torque[k].scaled(kt),
            SourceKind::SuspensionForce => self.suspension_force[k % 2],
            SourceKind::SuspensionTorque => self.suspension_torque[k % 3],
            SourceKind::Acceleration => NoiseShape {
                floor: self.tm_acceleration.floor_m_per_s2_per_sqrt_hz,
                corner_hz: self.tm_acceleration.low_corner_hz,
                slope: 1.0,
            },
        }
    }
}

/// TM-to-housing stiffness: the force on TM k is `-m_k * omega_k * r_k`
/// (torque `-I_k * omega_k * attitude_k`), so a positive diagonal entry is a
/// restoring spring and a negative one destabilising.
#[derive(Clone, Debug, PartialEq)]
pub struct Stiffness {
    /// Whether the coupling is applied.
    pub enabled: bool,
    /// `omega_k` (s^-2) over (x, y, z, theta, eta, phi), one per TM.
    pub per_s2: [Matrix6<f64>; 2],
}

/// Actuation cross-talk into each TM's x axis (see [`file::CrosstalkFile`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Crosstalk {
    /// Whether the coupling is applied.
    pub enabled: bool,
    /// Reading of the m/rad (torque) coefficients.
    pub angular_convention: file::AngularCrosstalk,
    /// C_xy.
    pub c_xy: f64,
    /// C_xz.
    pub c_xz: f64,
    /// C_xtheta, m/rad.
    pub c_xtheta_m_per_rad: f64,
    /// C_xeta, m/rad.
    pub c_xeta_m_per_rad: f64,
    /// C_xphi, m/rad.
    pub c_xphi_m_per_rad: f64,
}

impl Crosstalk {
    /// The x force (N) per unit command on `axis` (0..5 = x, y, z, theta,
    /// eta, phi: N per N for forces, N per N m for torques) of a TM with
    /// mass properties `tm` (inertia about the axis from its diagonal).
    pub fn x_force_per_command(&self, axis: usize, tm: &MassProperties) -> f64 {
        let (mass_kg, inertia_kg_m2) = (
            tm.mass_kg,
            if axis >= 3 {
                tm.inertia_kg_m2[(axis - 3, axis - 3)]
            } else {
                1.0
            },
        );
        let angular = |c: f64| match self.angular_convention {
            file::AngularCrosstalk::ForcePerTorque => c,
            file::AngularCrosstalk::AccelerationPerAngularAcceleration => {
                c * mass_kg / inertia_kg_m2
            }
        };
        match axis {
            1 => self.c_xy,
            2 => self.c_xz,
            3 => angular(self.c_xtheta_m_per_rad),
            4 => angular(self.c_xeta_m_per_rad),
            5 => angular(self.c_xphi_m_per_rad),
            _ => 0.0,
        }
    }
}

/// Actuation gain errors: an actuator applies `gain` times what it is told
/// (its command, its noise and any injection on its channel); the
/// controller commands as if every gain were 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuation {
    /// Micro-thrust force gains along X, Y, Z.
    pub thrust_force_gain: [f64; 3],
    /// Micro-thrust torque gains about X, Y, Z.
    pub thrust_torque_gain: [f64; 3],
    /// Electrostatic gains per TM over (x, y, z, theta, eta, phi).
    pub tm_gain: [[f64; 6]; 2],
}

impl Actuation {
    /// The gain of the actuator of `command`.
    pub fn gain(&self, command: dfacs_geometry::Command) -> f64 {
        use dfacs_geometry::Command as C;
        match command.tm_axis() {
            Some((tm, axis)) => self.tm_gain[tm.index()][axis.index()],
            None => match command {
                C::FX => self.thrust_force_gain[0],
                C::FY => self.thrust_force_gain[1],
                C::FZ => self.thrust_force_gain[2],
                C::NX => self.thrust_torque_gain[0],
                C::NY => self.thrust_torque_gain[1],
                _ => self.thrust_torque_gain[2],
            },
        }
    }
}

/// Cross-talk between sensor channels.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensing {
    /// `x12 = x2 - x1` reads `x2 - x1 + c x1` with `x1` TM1's true x
    /// displacement in its housing: `x2_ifo` reads `x2 + c x1`.
    pub ifo_x1_to_x12: f64,
}

/// Requirement curves.
#[derive(Clone, Debug, PartialEq)]
pub struct Requirements {
    /// TM acceleration noise requirement (same shape as the stray acceleration default).
    pub tm_acceleration: AccelerationShape,
    /// S/C-to-TM longitudinal jitter.
    pub jitter_longitudinal_m_per_sqrt_hz: f64,
    /// S/C-to-TM angular jitter floor.
    pub jitter_angular_rad_per_sqrt_hz: f64,
    /// Angular jitter corner.
    pub jitter_angular_corner_hz: f64,
}

impl Requirements {
    /// Angular jitter requirement `floor * sqrt(1 + (f_c/f)^4)` at `freq_hz`.
    pub fn jitter_angular_asd(&self, freq_hz: f64) -> f64 {
        self.jitter_angular_rad_per_sqrt_hz
            * (1.0 + (self.jitter_angular_corner_hz / freq_hz).powi(4)).sqrt()
    }
}

/// A set of simultaneous sine injections on three axes.
#[derive(Clone, Debug, PartialEq)]
pub struct SineInjection {
    /// Amplitude (N, N m or rad).
    pub amplitude: f64,
    /// Frequency on each axis.
    pub freq_hz: [f64; 3],
    /// Length of the run.
    pub duration_s: f64,
}

/// Parameters of the paper's experiments.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiments {
    /// E1: forces on the S/C (amplitude in N).
    pub force_injection: SineInjection,
    /// E2: torques on the S/C (amplitude in N m).
    pub torque_injection: SineInjection,
    /// E3: attitude guidance (amplitude in rad).
    pub guidance: SineInjection,
    /// E7: force amplitude on TM1 along x1.
    pub estimator_force_amplitude_n: f64,
    /// E7: its frequency.
    pub estimator_freq_hz: f64,
    /// E7: run length.
    pub estimator_duration_s: f64,
    /// E8: the scheme's design angle.
    pub scheme_angle_deg: f64,
    /// E8: plant angles.
    pub plant_angles_deg: Vec<f64>,
}

/// A validated scenario: every physical parameter of a run, in SI units.
///
/// Valid by construction: it is read from a file ([`Scenario::load`],
/// [`Scenario::from_toml`], [`Scenario::nominal`]) or edited from another
/// ([`Scenario::with_overrides`]), both validated; its parts are read
/// through accessors of the same names.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub(crate) source: String,
    pub(crate) text: String,
    pub(crate) name: String,
    pub(crate) description: String,
    pub(crate) simulation: Simulation,
    pub(crate) spacecraft: MassProperties,
    pub(crate) test_mass: MassProperties,
    pub(crate) test_mass_side_m: f64,
    pub(crate) geometry: Geometry,
    pub(crate) control: Control,
    pub(crate) noise: Noise,
    pub(crate) stiffness: Stiffness,
    pub(crate) crosstalk: Crosstalk,
    pub(crate) actuation: Actuation,
    pub(crate) sensing: Sensing,
    pub(crate) requirements: Requirements,
    pub(crate) experiments: Experiments,
    pub(crate) montecarlo: Option<montecarlo::Campaign>,
    pub(crate) overrides: Vec<Override>,
}

impl Scenario {
    /// The embedded nominal scenario.
    pub fn nominal() -> Scenario {
        Scenario::from_toml(NOMINAL_SOURCE, NOMINAL_TOML)
            .expect("the embedded nominal scenario is valid (tested)")
    }

    /// Parses and validates `text`, reporting errors against `source`.
    pub fn from_toml(source: &str, text: &str) -> Result<Scenario, ScenarioError> {
        let raw = validate::parse(source, text)?;
        validate::validate(source, text, raw)
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::at(
                ErrorKind::Io,
                &source,
                None,
                format!("cannot read the file: {e}"),
            )
        })?;
        Scenario::from_toml(&source, &text)
    }

    /// The file if one is given, else the embedded nominal scenario.
    pub fn load_or_nominal(path: Option<&Path>) -> Result<Scenario, ScenarioError> {
        match path {
            Some(p) => Scenario::load(p),
            None => Ok(Scenario::nominal()),
        }
    }

    /// Where it came from (a path, or [`NOMINAL_SOURCE`]); an edited
    /// scenario keeps its original's.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The scenario file's text: verbatim as read, or the edited file
    /// (what logs attach, and what a re-run reads).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Short name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// One-line description.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Run-wide settings.
    pub fn simulation(&self) -> &Simulation {
        &self.simulation
    }

    /// Spacecraft mass properties (B axes).
    pub fn spacecraft(&self) -> &MassProperties {
        &self.spacecraft
    }

    /// Test-mass mass properties (housing axes), the same for both TMs.
    pub fn test_mass(&self) -> &MassProperties {
        &self.test_mass
    }

    /// Side of the cubic TMs, m.
    pub fn test_mass_side_m(&self) -> f64 {
        self.test_mass_side_m
    }

    /// Opening angle and housing positions.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// Controller settings.
    pub fn control(&self) -> &Control {
        &self.control
    }

    /// Noise of every channel.
    pub fn noise(&self) -> &Noise {
        &self.noise
    }

    /// Stiffness coupling.
    pub fn stiffness(&self) -> &Stiffness {
        &self.stiffness
    }

    /// Cross-talk coupling.
    pub fn crosstalk(&self) -> &Crosstalk {
        &self.crosstalk
    }

    /// Actuation gain errors.
    pub fn actuation(&self) -> &Actuation {
        &self.actuation
    }

    /// Sensing cross-talk.
    pub fn sensing(&self) -> &Sensing {
        &self.sensing
    }

    /// Requirement curves.
    pub fn requirements(&self) -> &Requirements {
        &self.requirements
    }

    /// Parameters of the paper's experiments.
    pub fn experiments(&self) -> &Experiments {
        &self.experiments
    }

    /// The file's `[montecarlo]` campaign, if it has one.
    pub fn montecarlo(&self) -> Option<&montecarlo::Campaign> {
        self.montecarlo.as_ref()
    }

    /// The edits applied to the file by [`Scenario::with_overrides`], in
    /// order; empty for a scenario as read. [`text`](Self::text) already
    /// holds them.
    pub fn overrides(&self) -> &[Override] {
        &self.overrides
    }

    /// The scenario's identity in logs and summaries: a 64-bit FNV-1a hash
    /// of its canonical form ([`canonical_toml`](Self::canonical_toml)), as
    /// `fnv1a64:<16 hex digits>`. Two scenarios that run the same have the
    /// same hash whatever their comments, layout or number spelling, and an
    /// edit that sets a value to what it was keeps it.
    pub fn hash(&self) -> String {
        text_hash(&self.canonical_toml())
    }

    /// The scenario's canonical form: one `key = value` line per key of
    /// the registry, in its order, with the validated value (the key
    /// registry's read-back, [`keys::Key::read`]; a stiffness given as its
    /// diagonal is its matrix; a key added after hashes were published,
    /// such as the actuation gains, is left out at its default, so a
    /// scenario that does not use it keeps its hash), then the campaign's
    /// validated settings in a fixed order. Written by this crate alone (floats as their shortest
    /// round-trip form), so it depends on no map type's order or
    /// serialiser: the same scenario gives the same text in every build.
    pub fn canonical_toml(&self) -> String {
        let mut out = String::new();
        for key in keys::KEYS.iter().filter(|k| k.canonical) {
            if let Some(value) = key.read(self) {
                if key.omitted_at_default(&value) {
                    continue;
                }
                out.push_str(&format!("{} = {}\n", key.path, canonical_value(&value)));
            }
        }
        if let Some(c) = &self.montecarlo {
            for (key, value) in c.canonical() {
                out.push_str(&format!("montecarlo.{key} = {}\n", canonical_value(&value)));
            }
        }
        out
    }

    /// The file name the scenario text is attached to a log under: the
    /// source's file name (`nominal.toml` for the embedded scenario), or
    /// `<stem>.effective.toml` for an edited scenario, whose text is not
    /// the file's.
    pub fn attachment_name(&self) -> String {
        let file = if self.source == NOMINAL_SOURCE {
            "nominal.toml".to_string()
        } else {
            Path::new(&self.source)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario.toml".into())
        };
        if self.overrides.is_empty() {
            return file;
        }
        let stem = file.strip_suffix(".toml").unwrap_or(&file);
        format!("{stem}.effective.toml")
    }

    /// A refusal of this scenario's `key` = `value` by a program that
    /// cannot run with it (an experiment whose run is too short for its
    /// line): an [`ErrorKind::OutOfRange`] error naming the file, the key,
    /// and the origin of the edit that set it, if an edit did.
    pub fn refuse(
        &self,
        key: &str,
        value: impl fmt::Display,
        expected: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError {
            value: Some(value.to_string()),
            origin: self
                .overrides
                .iter()
                .rev()
                .find(|o| o.path == key)
                .and_then(|o| o.origin.clone()),
            ..ScenarioError::at(
                ErrorKind::OutOfRange,
                &self.source,
                Some(key),
                expected.into(),
            )
        }
    }

    /// The GRS y noise floors of TM1 and TM2 (the estimator's weights).
    pub fn grs_y_noise_floors(&self) -> [f64; 2] {
        let y = self.noise.grs[1].floor;
        [y, y]
    }
}

/// `v` in the canonical form: floats as Rust's shortest round-trip text
/// (`2000.0`, `2e-9`), strings quoted and escaped, arrays in order,
/// tables with their keys sorted.
fn canonical_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f:?}"),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::String(s) => format!("{s:?}"),
        toml::Value::Datetime(d) => d.to_string(),
        toml::Value::Array(a) => format!(
            "[{}]",
            a.iter().map(canonical_value).collect::<Vec<_>>().join(", ")
        ),
        toml::Value::Table(t) => {
            let mut entries: Vec<(&String, &toml::Value)> = t.iter().collect();
            entries.sort_by(|a, b| a.0.cmp(b.0));
            let fields: Vec<String> = entries
                .into_iter()
                .map(|(k, v)| format!("{k:?} = {}", canonical_value(v)))
                .collect();
            format!("{{{}}}", fields.join(", "))
        }
    }
}

/// A stable 64-bit FNV-1a hash of a scenario text, as
/// `fnv1a64:<16 hex digits>`: equal texts, equal hashes, on every machine.
pub fn text_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.as_bytes() {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.name, self.source)
    }
}

/// The SI unit of the scenario key `path` (`noise.grs.corner_hz`,
/// `spacecraft.inertia_kg_m2[0][1]`) as the key registry declares it
/// ([`keys::Key::unit`]: `Hz`, `N m/sqrt(Hz)`, `s^-2`, ...); `1` for a
/// dimensionless key (ratios, slopes, factors, counts, the seed) and for a
/// path that is no scenario key.
pub fn key_unit(path: &str) -> &'static str {
    keys::key(path).map_or("1", |k| k.unit)
}
