//! E4 `dfacs control-performance`: TM-to-S/C jitter of y1, theta2 and phi1
//! (the TMs' true coordinates in their housings) under the torque
//! injections, simple and optimal. The two schemes' jitter spectra match.

use dfacs_geometry::SchemeKind;

use crate::injection::Experiment;

/// The jitter outputs: the true TM coordinates in their housings.
const JITTER: [(&str, &str, &str); 3] = [
    ("y1", "tm1_y", "m"),
    ("theta2", "tm2_theta", "rad"),
    ("phi1", "tm1_phi", "rad"),
];

/// The experiment.
pub const EXPERIMENT: Experiment = Experiment {
    name: "control-performance",
    table: "experiments.torque_injection",
    amplitude_key: "amplitude_n_m",
    inputs: [("inj_N_X", "X"), ("inj_N_Y", "Y"), ("inj_N_Z", "Z")],
    sines: |s| &s.experiments().torque_injection,
    extra_outputs: &JITTER,
    default_schemes: &[SchemeKind::Simple, SchemeKind::Optimal],
    time_series: &[],
};
