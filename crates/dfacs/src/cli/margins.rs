//! `dfacs margins`: every loop's design and its stability margins with the
//! others closed.

use anyhow::Result;
use dfacs_dynamics::{loop_design, loop_margins, ClosedLoop, LOOPS};
use dfacs_geometry::SchemeKind;
use serde_json::json;

use super::format::{aligned, Format};
use super::ScenarioArgs;

/// Arguments of `dfacs margins`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Which scheme the controller uses: simple, optimal or optimal-no-lever.
    #[arg(long, value_parser = super::experiments::parse_kind, default_value = "optimal")]
    pub scheme: SchemeKind,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output format (table or json).
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
}

/// Lowest frequency of the margin grid, Hz.
const F_MIN_HZ: f64 = 1e-5;
/// Points per decade of the margin grid.
const POINTS_PER_DECADE: usize = 200;

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    if args.format == Format::Csv {
        anyhow::bail!("--format csv: expected table or json");
    }
    let scenario = args.scenario.load(Vec::new())?;
    let cl = ClosedLoop::new(&scenario, args.scheme)?;
    let margins = loop_margins(&cl, F_MIN_HZ, POINTS_PER_DECADE)?;
    let rows: Vec<_> = LOOPS
        .iter()
        .zip(&margins)
        .map(|(&(cmd, group), m)| (loop_design(&scenario.control, cmd, group), m))
        .collect();
    if args.format == Format::Json {
        let loops: Vec<_> = rows
            .iter()
            .map(|((bw, design), m)| {
                json!({
                    "loop": m.command,
                    "group": m.group.name(),
                    "design_crossover_hz": bw,
                    "lead_ratio": design.lead_ratio,
                    "integral_fraction": design.integral_fraction,
                    "crossover_hz": m.crossover_hz,
                    "phase_margin_deg": m.phase_margin_deg,
                    "gain_margin_db": m.gain_margin_db,
                    "lower_gain_margin_db": m.lower_gain_margin_db,
                })
            })
            .collect();
        let doc =
            json!({ "scheme": args.scheme.name(), "scenario": scenario.name, "loops": loops });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    let db = |v: f64| {
        if v.is_finite() {
            format!("{v:.1}")
        } else {
            "inf".into()
        }
    };
    let mut table = vec![[
        "loop",
        "group",
        "design Hz",
        "lead ratio",
        "integral",
        "crossover Hz",
        "PM deg",
        "GM dB",
        "lower GM dB",
    ]
    .map(String::from)
    .to_vec()];
    for ((bw, design), m) in &rows {
        table.push(vec![
            m.command.to_string(),
            m.group.name().to_string(),
            format!("{bw:.4e}"),
            format!("{}", design.lead_ratio),
            format!("{}", design.integral_fraction),
            format!("{:.4e}", m.crossover_hz),
            format!("{:.1}", m.phase_margin_deg),
            db(m.gain_margin_db),
            db(m.lower_gain_margin_db),
        ]);
    }
    println!(
        "{} scheme on `{}`: each loop broken at its actuator, the others closed",
        args.scheme.name(),
        scenario.name
    );
    print!("{}", aligned(&table));
    Ok(())
}
