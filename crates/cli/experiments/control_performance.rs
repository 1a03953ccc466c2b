//! E4 `dfacs control-performance`: TM-to-S/C jitter of y1, theta2 and phi1
//! (the TMs' true coordinates in their housings) under the torque
//! injections, simple and optimal. The two schemes' jitter spectra match.

use anyhow::Result;
use dfacs_geometry::SchemeKind;

use super::{CommonArgs, InjectionArgs, Spec, SUSPENSION_OUTPUTS};

/// Arguments of `dfacs control-performance`.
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
            name: "control-performance",
            injections: args.injection.injections(
                [("inj_N_X", "X"), ("inj_N_Y", "Y"), ("inj_N_Z", "Z")],
                sines,
                0.5 * scenario.simulation.dfacs_rate_hz,
            )?,
            outputs: {
                let mut o = vec![
                    ("y1", "tm1_y", "m"),
                    ("theta2", "tm2_theta", "rad"),
                    ("phi1", "tm1_phi", "rad"),
                ];
                o.extend(SUSPENSION_OUTPUTS);
                o
            },
            default_schemes: vec![SchemeKind::Simple, SchemeKind::Optimal],
            duration_s: sines.duration_s,
            time_series: vec![],
        })
    })
}
