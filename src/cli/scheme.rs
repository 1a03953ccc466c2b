//! `dfacs scheme`: a control scheme's sensor-to-command matrix.

use anyhow::Result;
use dfacs_geometry::{Command, Geometry, Scheme, SchemeKind, SensorChannel};
use serde::Serialize;

use super::format::{aligned, number, Format};
use super::ScenarioArgs;

/// Arguments of `dfacs scheme`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Which scheme: simple, optimal or optimal-no-lever.
    #[arg(value_parser = parse_kind)]
    pub kind: SchemeKind,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
}

fn parse_kind(s: &str) -> Result<SchemeKind, String> {
    s.parse()
}

/// The JSON document of `dfacs scheme --format json` (field order is the contract).
#[derive(Serialize)]
struct SchemeJson {
    scheme: &'static str,
    opening_angle_deg: f64,
    housing1_m: [f64; 3],
    housing2_m: [f64; 3],
    lever_m: [f64; 3],
    rows: Vec<&'static str>,
    cols: Vec<&'static str>,
    matrix: Vec<Vec<f64>>,
}

/// Runs the subcommand, printing to stdout.
pub fn run(args: &Args) -> Result<()> {
    let scenario = args.scenario.load(Vec::new())?;
    let geometry = scenario.geometry();
    let scheme = Scheme::build(args.kind, geometry);
    print!("{}", render(&scheme, geometry, args.format)?);
    Ok(())
}

fn matrix_rows(scheme: &Scheme) -> Vec<Vec<f64>> {
    Command::ALL
        .iter()
        .map(|&c| scheme.row(c).iter().map(|&v| v + 0.0).collect())
        .collect()
}

/// Renders a scheme in one of the output formats.
pub fn render(scheme: &Scheme, geometry: &Geometry, format: Format) -> Result<String> {
    Ok(match format {
        Format::Json => {
            let doc = SchemeJson {
                scheme: scheme.kind().name(),
                opening_angle_deg: geometry.opening_angle_deg(),
                housing1_m: geometry
                    .housing_from_com_m(dfacs_geometry::TestMass::One)
                    .into(),
                housing2_m: geometry
                    .housing_from_com_m(dfacs_geometry::TestMass::Two)
                    .into(),
                lever_m: geometry.lever_m().into(),
                rows: Command::labels().to_vec(),
                cols: SensorChannel::labels().to_vec(),
                matrix: matrix_rows(scheme),
            };
            dfacs::output::json::json_document(&doc)?
        }
        Format::Csv => {
            let mut out = String::from("command");
            for label in SensorChannel::labels() {
                out.push(',');
                out.push_str(label);
            }
            out.push('\n');
            for (cmd, row) in Command::ALL.iter().zip(matrix_rows(scheme)) {
                out.push_str(cmd.label());
                for v in row {
                    out.push_str(&format!(",{v}"));
                }
                out.push('\n');
            }
            out
        }
        Format::Table => {
            let lever = geometry.lever_m();
            let mut out = format!(
                "{} scheme, opening angle {} deg, lever Delta = [{}, {}, {}] m\n\n",
                scheme.kind(),
                geometry.opening_angle_deg(),
                number(lever.x),
                number(lever.y),
                number(lever.z)
            );
            let mut rows = vec![
                std::iter::once(String::new())
                    .chain(SensorChannel::ALL.iter().map(|c| c.symbol().to_string()))
                    .collect::<Vec<_>>(),
                std::iter::once(String::new())
                    .chain(SensorChannel::ALL.iter().map(|c| c.subsystem().to_string()))
                    .collect(),
            ];
            for cmd in Command::ALL {
                rows.push(
                    std::iter::once(cmd.label().to_string())
                        .chain(scheme.row(cmd).iter().map(|&v| number(v)))
                        .collect(),
                );
            }
            out.push_str(&aligned(&rows));
            out
        }
    })
}
