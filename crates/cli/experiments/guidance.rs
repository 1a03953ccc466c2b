//! E3 `dfacs guidance`: attitude guidance sines about X, Y, Z (1 nrad at
//! 0.1, 0.2, 0.3 mHz by default), all three schemes. The suspension still
//! responds in every scheme: the TMs follow the S/C as it turns.

use anyhow::Result;
use dfacs_geometry::SchemeKind;

use super::{CommonArgs, InjectionArgs, Spec, SUSPENSION_OUTPUTS};

/// Arguments of `dfacs guidance`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(flatten)]
    pub injection: InjectionArgs,
}

/// Runs the experiment.
pub fn run(args: &Args) -> Result<()> {
    super::run(&args.common, |scenario| {
        let sines = &scenario.experiments.guidance;
        Ok(Spec {
            name: "guidance",
            injections: args.injection.injections(
                [
                    ("guidance_Theta", "Theta"),
                    ("guidance_H", "H"),
                    ("guidance_Phi", "Phi"),
                ],
                sines,
                0.5 * scenario.simulation.dfacs_rate_hz,
            )?,
            outputs: SUSPENSION_OUTPUTS.to_vec(),
            default_schemes: SchemeKind::ALL.to_vec(),
            duration_s: sines.duration_s,
            time_series: vec!["F_y1", "N_z2"],
        })
    })
}
