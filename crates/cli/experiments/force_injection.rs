//! E1 `dfacs force-injection`: sines of force on the S/C along X, Y, Z
//! (1 uN at 10, 20, 30 mHz by default), all three schemes. The simple
//! scheme's suspension commands show the lines; both optimal schemes do not.

use anyhow::Result;
use dfacs_geometry::SchemeKind;

use super::{CommonArgs, InjectionArgs, Spec, SUSPENSION_OUTPUTS};

/// Arguments of `dfacs force-injection`.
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
        let sines = &scenario.experiments.force_injection;
        Ok(Spec {
            name: "force-injection",
            injections: args.injection.injections(
                [("inj_F_X", "X"), ("inj_F_Y", "Y"), ("inj_F_Z", "Z")],
                sines,
                0.5 * scenario.simulation.dfacs_rate_hz,
            )?,
            outputs: SUSPENSION_OUTPUTS.to_vec(),
            default_schemes: SchemeKind::ALL.to_vec(),
            duration_s: sines.duration_s,
            time_series: vec![],
        })
    })
}
