//! E2 `dfacs torque-injection`: sines of torque on the S/C about X, Y, Z
//! (1 uN m at 10, 20, 30 mHz by default), all three schemes. The no-lever
//! variant leaves lever-arm lines in F_y1 and F_z2; the full optimal scheme
//! removes them.

use dfacs_geometry::SchemeKind;

use crate::ids::Axis;
use crate::injection::Experiment;

/// The experiment.
pub const EXPERIMENT: Experiment = Experiment {
    name: "torque-injection",
    table: "experiments.torque_injection",
    amplitude_key: "amplitude_n_m",
    inputs: [
        ("inj_N_X", Axis::X),
        ("inj_N_Y", Axis::Y),
        ("inj_N_Z", Axis::Z),
    ],
    sines: |s| &s.experiments().torque_injection,
    extra_outputs: &[],
    default_schemes: &SchemeKind::ALL,
    time_series: &[],
};
