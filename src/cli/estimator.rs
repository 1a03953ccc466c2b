//! `dfacs estimator`: weights of the differential-acceleration estimator.

use anyhow::{bail, Result};
use dfacs_geometry::{AccelerationEstimator, Command, SensorChannel, TestMass};
use serde::Serialize;

use super::format::{aligned, number, Format};
use super::ScenarioArgs;

/// Arguments of `dfacs estimator`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output format (table or json).
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
}

#[derive(Serialize)]
struct TmJson {
    /// Weights on the channel accelerations, aligned with `cols`.
    channel_weights: Vec<f64>,
    /// Weights on the commanded accelerations F/m, aligned with `rows`.
    command_weights: Vec<f64>,
}

#[derive(Serialize)]
struct EstimatorJson {
    opening_angle_deg: f64,
    lever_m: [f64; 3],
    grs_y_noise_m_per_sqrt_hz: [f64; 2],
    cols: Vec<&'static str>,
    rows: Vec<&'static str>,
    tm1: TmJson,
    tm2: TmJson,
}

/// Runs the subcommand, printing to stdout.
pub fn run(args: &Args) -> Result<()> {
    let scenario = args.scenario.load(Vec::new())?;
    let geometry = scenario.geometry();
    let noise = scenario.grs_y_noise_floors();
    let [tm1, tm2] = TestMass::BOTH.map(|tm| AccelerationEstimator::build(tm, geometry, noise));
    let (tm1, tm2) = (tm1?, tm2?);
    let to_json = |e: &AccelerationEstimator| TmJson {
        channel_weights: e.channel_weights.iter().map(|&v| v + 0.0).collect(),
        command_weights: e.command_weights.iter().map(|&v| v + 0.0).collect(),
    };
    match args.format {
        Format::Json => {
            let doc = EstimatorJson {
                opening_angle_deg: geometry.opening_angle_deg(),
                lever_m: geometry.lever_m().into(),
                grs_y_noise_m_per_sqrt_hz: noise,
                cols: SensorChannel::labels().to_vec(),
                rows: Command::labels().to_vec(),
                tm1: to_json(&tm1),
                tm2: to_json(&tm2),
            };
            print!("{}", dfacs::output::json::json_document(&doc)?);
        }
        Format::Table => {
            println!(
                "Differential-acceleration estimator, opening angle {} deg\n\
                 Delta a_xk = sum_c w_c * (channel c)'' + sum_j v_j * F_j / m\n",
                geometry.opening_angle_deg()
            );
            let mut rows = vec![vec!["term".to_string(), "TM1".into(), "TM2".into()]];
            for ch in SensorChannel::ALL {
                let (a, b) = (tm1.channel_weight(ch), tm2.channel_weight(ch));
                if a != 0.0 || b != 0.0 {
                    rows.push(vec![format!("{ch}''"), number(a), number(b)]);
                }
            }
            for cmd in Command::ALL {
                let (a, b) = (tm1.command_weight(cmd), tm2.command_weight(cmd));
                if a != 0.0 || b != 0.0 {
                    let (tm, _) = cmd.tm_axis().expect("only suspension forces are weighted");
                    rows.push(vec![
                        format!("{cmd}/m{}", tm.number()),
                        number(a),
                        number(b),
                    ]);
                }
            }
            print!("{}", aligned(&rows));
        }
        Format::Csv => {
            bail!("--format csv is not available for `dfacs estimator`: use table or json")
        }
    }
    Ok(())
}
