//! E2 `dfacs torque-injection`: sines of torque on the S/C about X, Y, Z
//! (1 uN m at 10, 20, 30 mHz by default), all three schemes. The no-lever
//! variant leaves lever-arm lines in F_y1 and F_z2; the full optimal scheme
//! removes them.

use anyhow::Result;
use dfacs_geometry::SchemeKind;

use super::{CommonArgs, InjectionArgs, Spec, SUSPENSION_OUTPUTS};

/// Arguments of `dfacs torque-injection`.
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
        let sines = &scenario.experiments.torque_injection;
        Ok(Spec {
            name: "torque-injection",
            injections: args.injection.injections(
                [("inj_N_X", "X"), ("inj_N_Y", "Y"), ("inj_N_Z", "Z")],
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
