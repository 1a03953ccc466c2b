//! E3 `dfacs guidance`: attitude guidance sines about X, Y, Z (1 nrad at
//! 0.1, 0.2, 0.3 mHz by default), all three schemes. The suspension still
//! responds in every scheme: the TMs follow the S/C as it turns.

use dfacs_geometry::SchemeKind;

use crate::injection::Experiment;

/// The experiment.
pub const EXPERIMENT: Experiment = Experiment {
    name: "guidance",
    table: "experiments.guidance",
    amplitude_key: "amplitude_rad",
    inputs: [
        ("guidance_Theta", "Theta"),
        ("guidance_H", "H"),
        ("guidance_Phi", "Phi"),
    ],
    sines: |s| &s.experiments().guidance,
    extra_outputs: &[],
    default_schemes: &SchemeKind::ALL,
    time_series: &["F_y1", "N_z2"],
};
