//! E1 `dfacs force-injection`: sines of force on the S/C along X, Y, Z
//! (1 uN at 10, 20, 30 mHz by default), all three schemes. The simple
//! scheme's suspension commands show the lines; both optimal schemes do not.

use dfacs_geometry::SchemeKind;

use crate::ids::Axis;
use crate::injection::Experiment;

/// The experiment.
pub const EXPERIMENT: Experiment = Experiment {
    name: "force-injection",
    table: "experiments.force_injection",
    amplitude_key: "amplitude_n",
    inputs: [
        ("inj_F_X", Axis::X),
        ("inj_F_Y", Axis::Y),
        ("inj_F_Z", Axis::Z),
    ],
    sines: |s| &s.experiments().force_injection,
    extra_outputs: &[],
    default_schemes: &SchemeKind::ALL,
    time_series: &[],
};
