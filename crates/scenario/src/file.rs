//! The scenario file exactly as it is on disk: serde only, unknown keys rejected.
//!
//! Every key carries its unit in its name; `scenarios/nominal.toml` documents
//! each value and its source.

use serde::Deserialize;

/// The top level of a scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name of the scenario.
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// Run-wide settings.
    pub simulation: SimulationFile,
    /// Spacecraft mass properties.
    pub spacecraft: SpacecraftFile,
    /// Test-mass properties (both TMs alike).
    pub test_masses: TestMassFile,
    /// Opening angle and housing positions.
    pub geometry: GeometryFile,
    /// Loop bandwidths.
    pub control: ControlFile,
    /// Sensing and actuation noise.
    pub noise: NoiseFile,
    /// TM-to-housing stiffness.
    pub stiffness: StiffnessFile,
    /// Actuation cross-talk into the sensitive axes.
    pub crosstalk: CrosstalkFile,
    /// Actuation gain errors of the plant (optional: unit gains).
    #[serde(default)]
    pub actuation: ActuationFile,
    /// Sensing cross-talk of the plant (optional: none).
    #[serde(default)]
    pub sensing: SensingFile,
    /// Requirement curves the results are compared against.
    pub requirements: RequirementsFile,
    /// Parameters of the paper's experiments.
    pub experiments: ExperimentsFile,
    /// A Monte Carlo campaign over this scenario (optional).
    #[serde(default)]
    pub montecarlo: Option<MonteCarloFile>,
}

/// `[simulation]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationFile {
    /// DFACS (and simulation) sample rate.
    pub dfacs_rate_hz: f64,
    /// Default length of a time-domain run.
    pub duration_s: f64,
    /// Master seed of every random stream.
    pub seed: u64,
    /// Below this frequency every red noise spectrum is flattened.
    pub noise_low_freq_limit_hz: f64,
}

/// `[spacecraft]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpacecraftFile {
    /// Total mass.
    pub mass_kg: f64,
    /// Inertia tensor about the centre of mass, B axes (rows).
    #[serde(deserialize_with = "exact::matrix")]
    pub inertia_kg_m2: [[f64; 3]; 3],
}

/// `[test_masses]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestMassFile {
    /// Mass of each TM.
    pub mass_kg: f64,
    /// Side of the cubic TM; the inertia is `m side^2 / 6` about each axis.
    pub side_m: f64,
}

/// `[geometry]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryFile {
    /// MOSA opening angle phi_m.
    pub opening_angle_deg: f64,
    /// Housing 1 centre in B, from the S/C centre of mass.
    #[serde(deserialize_with = "exact::array")]
    pub housing1_from_com_m: [f64; 3],
    /// Housing 2 centre in B, from the S/C centre of mass.
    #[serde(deserialize_with = "exact::array")]
    pub housing2_from_com_m: [f64; 3],
}

/// `[control]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlFile {
    /// Crossover of the drag-free loops (x1, x2, z).
    pub drag_free_bandwidth_hz: f64,
    /// Crossover of the attitude loops (Theta, H, Phi).
    pub attitude_bandwidth_hz: f64,
    /// Crossover of the suspension loops (y1, y2, z differential, six TM angles).
    pub suspension_bandwidth_hz: f64,
    /// Computation delay of the controllers, in DFACS samples (0 or 1).
    #[serde(default)]
    pub computation_delay_samples: u32,
    /// `[control.drag_free]`: the drag-free stabilisers' shape.
    #[serde(default)]
    pub drag_free: Option<DragFreeDesignFile>,
    /// `[control.attitude]`: the attitude stabilisers' shape.
    #[serde(default)]
    pub attitude: Option<LoopDesignFile>,
    /// `[control.suspension]`: the suspension stabilisers' shape.
    #[serde(default)]
    pub suspension: Option<LoopDesignFile>,
}

/// The shape of a group's stabilisers (each key optional).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopDesignFile {
    /// Lead ratio `w_p / w_z`.
    pub lead_ratio: Option<f64>,
    /// Integral corner over the crossover.
    pub integral_fraction: Option<f64>,
    /// Corner of the optional low-pass roll-off, Hz.
    pub roll_off_hz: Option<f64>,
    /// Order of the roll-off (1 or 2; 2 when only the corner is given).
    pub roll_off_order: Option<f64>,
}

/// `[control.drag_free]`: the group's shape and the z loop's own crossover.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DragFreeDesignFile {
    /// Lead ratio `w_p / w_z`.
    pub lead_ratio: Option<f64>,
    /// Integral corner over the crossover.
    pub integral_fraction: Option<f64>,
    /// Corner of the optional low-pass roll-off, Hz.
    pub roll_off_hz: Option<f64>,
    /// Order of the roll-off (1 or 2; 2 when only the corner is given).
    pub roll_off_order: Option<f64>,
    /// Crossover of the drag-free z loop (GRS-sensed), if not the group's.
    pub z_bandwidth_hz: Option<f64>,
}

/// `[noise]`: every sensing and actuation noise of the loop.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseFile {
    /// Test-mass interferometer.
    pub ifo: IfoNoiseFile,
    /// Capacitive sensing.
    pub grs: GrsNoiseFile,
    /// Long-arm differential wavefront sensing.
    pub ldws: LdwsNoiseFile,
    /// Micro-thrusters.
    pub thrust: ThrustNoiseFile,
    /// Electrostatic suspension actuation.
    pub suspension: SuspensionNoiseFile,
    /// Stray acceleration of each TM along every axis.
    pub tm_acceleration: TmAccelerationFile,
}

/// `[noise.ifo]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IfoNoiseFile {
    /// Longitudinal floor, x1 and x2.
    pub x_floor_m_per_sqrt_hz: f64,
    /// Longitudinal corner.
    pub x_corner_hz: f64,
    /// Longitudinal slope: ASD ~ f^-slope below the corner.
    pub x_slope: f64,
    /// Angular (eta, phi) floor.
    pub angle_floor_rad_per_sqrt_hz: f64,
    /// Angular corner.
    pub angle_corner_hz: f64,
    /// Angular slope.
    pub angle_slope: f64,
}

/// `[noise.grs]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrsNoiseFile {
    /// Floors along x, y, z (both TMs).
    #[serde(deserialize_with = "exact::array")]
    pub position_floor_m_per_sqrt_hz: [f64; 3],
    /// Floors about theta, eta, phi (both TMs).
    #[serde(deserialize_with = "exact::array")]
    pub angle_floor_rad_per_sqrt_hz: [f64; 3],
    /// Corner of every GRS channel.
    pub corner_hz: f64,
    /// Slope of every GRS channel.
    pub slope: f64,
}

/// `[noise.ldws]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LdwsNoiseFile {
    /// Floor of each raw LDWS angle (eta1, phi1, eta2, phi2).
    pub angle_floor_rad_per_sqrt_hz: f64,
    /// Corner.
    pub corner_hz: f64,
    /// Slope.
    pub slope: f64,
}

/// `[noise.thrust]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustNoiseFile {
    /// Force floors along X, Y, Z.
    #[serde(deserialize_with = "exact::array")]
    pub force_floor_n_per_sqrt_hz: [f64; 3],
    /// Torque floors about X, Y, Z.
    #[serde(deserialize_with = "exact::array")]
    pub torque_floor_n_m_per_sqrt_hz: [f64; 3],
    /// Corner of every thrust channel.
    pub corner_hz: f64,
    /// Slope of every thrust channel.
    pub slope: f64,
    /// Factor on the force floors in the "degraded stability" case.
    pub degraded_force_factor: f64,
    /// Factor on the torque floors in the "degraded stability" case.
    pub degraded_torque_factor: f64,
}

/// `[noise.suspension]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuspensionNoiseFile {
    /// Force floors along y and z (both TMs).
    #[serde(deserialize_with = "exact::array")]
    pub force_floor_n_per_sqrt_hz: [f64; 2],
    /// Torque floors about x, y, z (both TMs).
    #[serde(deserialize_with = "exact::array")]
    pub torque_floor_n_m_per_sqrt_hz: [f64; 3],
    /// Corner of every suspension channel.
    pub corner_hz: f64,
    /// Slope of every suspension channel.
    pub slope: f64,
}

/// `[noise.tm_acceleration]` (also the TM acceleration requirement):
/// `floor * sqrt(1 + (f_low/f)^2) * sqrt(1 + (f/f_high)^4)`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TmAccelerationFile {
    /// Floor.
    pub floor_m_per_s2_per_sqrt_hz: f64,
    /// Low-frequency corner (1/f rise of the ASD below it).
    pub low_corner_hz: f64,
    /// High-frequency corner (f^2 rise of the ASD above it).
    pub high_corner_hz: f64,
}

/// `[stiffness]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessFile {
    /// Whether stiffness couples the TMs to their housings.
    pub enabled: bool,
    /// TM1.
    pub tm1: TmStiffnessFile,
    /// TM2.
    pub tm2: TmStiffnessFile,
}

/// `[stiffness.tmK]`: give the diagonal, or the full 6 x 6 matrix.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TmStiffnessFile {
    /// Diagonal (x, y, z, theta, eta, phi).
    #[serde(default, deserialize_with = "exact::option_array")]
    pub diagonal_per_s2: Option<[f64; 6]>,
    /// Full matrix (rows x, y, z, theta, eta, phi), instead of the diagonal.
    #[serde(default, deserialize_with = "exact::option_matrix")]
    pub matrix_per_s2: Option<[[f64; 6]; 6]>,
}

/// How an angular cross-talk coefficient quoted in m/rad is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AngularCrosstalk {
    /// A force along x of `C * N / (1 m)`: the torque's number, in newtons.
    #[default]
    ForcePerTorque,
    /// An acceleration along x of `C` times the commanded angular
    /// acceleration `N / I` (m s^-2 per rad s^-2 = m/rad): a force `m C N / I`.
    AccelerationPerAngularAcceleration,
}

/// `[crosstalk]`: a commanded force or torque on axis j leaks into a force
/// along x of `C_xj * F_j` (forces) or, for torques, as
/// `angular_convention` says.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrosstalkFile {
    /// Whether cross-talk is applied.
    pub enabled: bool,
    /// Reading of the m/rad coefficients (default `force_per_torque`).
    #[serde(default)]
    pub angular_convention: AngularCrosstalk,
    /// From F_y.
    pub c_xy: f64,
    /// From F_z.
    pub c_xz: f64,
    /// From N_x (theta).
    pub c_xtheta_m_per_rad: f64,
    /// From N_y (eta).
    pub c_xeta_m_per_rad: f64,
    /// From N_z (phi).
    pub c_xphi_m_per_rad: f64,
}

/// `[actuation]`: what each actuator applies per unit command (command,
/// its noise and injections alike); the controller commands as if every
/// gain were 1.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuationFile {
    /// Micro-thrust force gains along X, Y, Z.
    #[serde(default = "unit_gains", deserialize_with = "exact::array")]
    pub thrust_force_gain: [f64; 3],
    /// Micro-thrust torque gains about X, Y, Z.
    #[serde(default = "unit_gains", deserialize_with = "exact::array")]
    pub thrust_torque_gain: [f64; 3],
    /// Electrostatic gains of TM1 (x, y, z, theta, eta, phi).
    #[serde(default = "unit_gains", deserialize_with = "exact::array")]
    pub tm1_gain: [f64; 6],
    /// Electrostatic gains of TM2.
    #[serde(default = "unit_gains", deserialize_with = "exact::array")]
    pub tm2_gain: [f64; 6],
}

fn unit_gains<const N: usize>() -> [f64; N] {
    [1.0; N]
}

impl Default for ActuationFile {
    fn default() -> Self {
        ActuationFile {
            thrust_force_gain: unit_gains(),
            thrust_torque_gain: unit_gains(),
            tm1_gain: unit_gains(),
            tm2_gain: unit_gains(),
        }
    }
}

/// `[sensing]`: cross-talk between the sensor channels.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensingFile {
    /// Fraction of TM1's true x displacement read by the differential IFO
    /// channel `x12 = x2 - x1` (so by `x2_ifo`).
    #[serde(default)]
    pub ifo_x1_to_x12: f64,
}

/// `[requirements]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RequirementsFile {
    /// S/C-to-TM longitudinal jitter (flat).
    pub jitter_longitudinal_m_per_sqrt_hz: f64,
    /// S/C-to-TM angular jitter floor.
    pub jitter_angular_rad_per_sqrt_hz: f64,
    /// Corner of the angular jitter curve: `floor * sqrt(1 + (f_c/f)^4)`.
    pub jitter_angular_corner_hz: f64,
}

/// `[experiments]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentsFile {
    /// Sines of force on the S/C along X, Y, Z.
    pub force_injection: ForceInjectionFile,
    /// Sines of torque on the S/C about X, Y, Z.
    pub torque_injection: TorqueInjectionFile,
    /// Sines of attitude guidance about X, Y, Z.
    pub guidance: GuidanceFile,
    /// A sine of force on TM1 along x1 for the acceleration estimator.
    pub estimator: EstimatorRunFile,
    /// Plant opening angles for the fixed-60-deg approximation study.
    pub opening_angle: OpeningAngleFile,
}

/// `[experiments.force_injection]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceInjectionFile {
    /// Amplitude of each sine.
    pub amplitude_n: f64,
    /// Frequency of the sine along X, Y, Z.
    #[serde(deserialize_with = "exact::array")]
    pub freq_hz: [f64; 3],
    /// Length of the run.
    pub duration_s: f64,
}

/// `[experiments.torque_injection]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueInjectionFile {
    /// Amplitude of each sine.
    pub amplitude_n_m: f64,
    /// Frequency of the sine about X, Y, Z.
    #[serde(deserialize_with = "exact::array")]
    pub freq_hz: [f64; 3],
    /// Length of the run.
    pub duration_s: f64,
}

/// `[experiments.guidance]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuidanceFile {
    /// Amplitude of each sine.
    pub amplitude_rad: f64,
    /// Frequency of the sine about X, Y, Z.
    #[serde(deserialize_with = "exact::array")]
    pub freq_hz: [f64; 3],
    /// Length of the run.
    pub duration_s: f64,
}

/// `[experiments.estimator]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorRunFile {
    /// Amplitude of the force on TM1 along x1.
    pub force_amplitude_n: f64,
    /// Its frequency.
    pub freq_hz: f64,
    /// Length of the run.
    pub duration_s: f64,
}

/// `[experiments.opening_angle]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpeningAngleFile {
    /// Opening angle the scheme is built for.
    pub scheme_angle_deg: f64,
    /// Plant opening angles to test it on.
    pub plant_angles_deg: Vec<f64>,
}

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
    #[serde(default, deserialize_with = "exact::option_array")]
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

/// Fixed-size arrays that refuse a wrong number of elements: serde's own
/// array impls stop reading after `N` and drop the rest silently.
pub(crate) mod exact {
    use serde::de::Error;
    use serde::{Deserialize, Deserializer};

    fn sized<'de, D: Deserializer<'de>, T, const N: usize>(v: Vec<T>) -> Result<[T; N], D::Error> {
        let len = v.len();
        v.try_into()
            .map_err(|_| D::Error::invalid_length(len, &format!("exactly {N} values").as_str()))
    }

    /// `[f64; N]` from an array of exactly `N` numbers.
    pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
        sized::<D, f64, N>(Vec::deserialize(d)?)
    }

    /// `[[f64; C]; R]` from exactly `R` rows of exactly `C` numbers.
    pub fn matrix<'de, D: Deserializer<'de>, const R: usize, const C: usize>(
        d: D,
    ) -> Result<[[f64; C]; R], D::Error> {
        let rows: Vec<Vec<f64>> = Vec::deserialize(d)?;
        let rows = rows
            .into_iter()
            .map(|r| sized::<D, f64, C>(r))
            .collect::<Result<Vec<_>, _>>()?;
        sized::<D, [f64; C], R>(rows)
    }

    /// [`array`], optional.
    pub fn option_array<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<Option<[f64; N]>, D::Error> {
        array(d).map(Some)
    }

    /// [`matrix`], optional.
    pub fn option_matrix<'de, D: Deserializer<'de>, const R: usize, const C: usize>(
        d: D,
    ) -> Result<Option<[[f64; C]; R]>, D::Error> {
        matrix(d).map(Some)
    }
}
