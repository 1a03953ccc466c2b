//! E3 `dfacs guidance`: attitude guidance sines about X, Y, Z (1 nrad at
//! 0.1, 0.2, 0.3 mHz by default), all three schemes. The suspension still
//! responds in every scheme: the TMs follow the S/C as it turns.

use dfacs_geometry::SchemeKind;

use crate::ids::{Axis, Output};
use crate::injection::Experiment;

/// The experiment.
pub const EXPERIMENT: Experiment = Experiment {
    name: "guidance",
    table: "experiments.guidance",
    amplitude_key: "amplitude_rad",
    inputs: [
        ("guidance_Theta", Axis::Theta),
        ("guidance_H", Axis::H),
        ("guidance_Phi", Axis::Phi),
    ],
    sines: |s| &s.experiments().guidance,
    extra_outputs: &[],
    default_schemes: &SchemeKind::ALL,
    time_series: &[Output::F_y1, Output::N_z2],
};
