//! E4 `dfacs control-performance`: TM-to-S/C jitter of y1, theta2 and phi1
//! (the TMs' true coordinates in their housings) under the torque
//! injections, simple and optimal. The two schemes' jitter spectra match.

use dfacs_geometry::{SchemeKind, TestMass, TmAxis};

use crate::ids::{Axis, Output};
use crate::injection::Experiment;

/// The jitter outputs: the true TM coordinates in their housings (y1,
/// theta2, phi1).
const JITTER: [Output; 3] = [
    Output::tm(TestMass::One, TmAxis::Y),
    Output::tm(TestMass::Two, TmAxis::Theta),
    Output::tm(TestMass::One, TmAxis::Phi),
];

/// The experiment.
pub const EXPERIMENT: Experiment = Experiment {
    name: "control-performance",
    table: "experiments.torque_injection",
    amplitude_key: "amplitude_n_m",
    inputs: [
        ("inj_N_X", Axis::X),
        ("inj_N_Y", Axis::Y),
        ("inj_N_Z", Axis::Z),
    ],
    sines: |s| &s.experiments().torque_injection,
    extra_outputs: &JITTER,
    default_schemes: &[SchemeKind::Simple, SchemeKind::Optimal],
    time_series: &[],
};
