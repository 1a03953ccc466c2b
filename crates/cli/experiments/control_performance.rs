//! E4 `dfacs control-performance`: TM-to-S/C jitter of y1, theta2 and phi1
//! (the TMs' true coordinates in their housings) under the torque
//! injections, simple and optimal. The two schemes' jitter spectra match.

use dfacs_geometry::SchemeKind;

use super::Experiment;

/// The jitter outputs (true TM coordinates in their housings), then the
/// suspension commands.
const OUTPUTS: [(&str, &str, &str); 13] = [
    ("y1", "tm1_y", "m"),
    ("theta2", "tm2_theta", "rad"),
    ("phi1", "tm1_phi", "rad"),
    ("F_y1", "F_y1", "N"),
    ("F_z1", "F_z1", "N"),
    ("N_x1", "N_x1", "N m"),
    ("N_y1", "N_y1", "N m"),
    ("N_z1", "N_z1", "N m"),
    ("F_y2", "F_y2", "N"),
    ("F_z2", "F_z2", "N"),
    ("N_x2", "N_x2", "N m"),
    ("N_y2", "N_y2", "N m"),
    ("N_z2", "N_z2", "N m"),
];

/// The experiment.
pub const EXPERIMENT: Experiment = Experiment {
    name: "control-performance",
    inputs: [("inj_N_X", "X"), ("inj_N_Y", "Y"), ("inj_N_Z", "Z")],
    sines: |s| &s.experiments.torque_injection,
    outputs: &OUTPUTS,
    default_schemes: &[SchemeKind::Simple, SchemeKind::Optimal],
    time_series: &[],
};
