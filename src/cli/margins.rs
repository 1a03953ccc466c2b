//! `dfacs margins`: every loop's design and its stability margins with the
//! others closed.

use anyhow::Result;
use dfacs_dynamics::{loop_design, loop_margins, ClosedLoop, LoopGroup, LOOPS};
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

/// One loop's design as JSON: `loop`, `group`, `design_crossover_hz`,
/// `lead_ratio`, `integral_fraction`, `roll_off_hz` and `roll_off_order`
/// (null without a roll-off).
pub fn design_json(
    command: &str,
    group: LoopGroup,
    crossover_hz: f64,
    design: &dfacs_scenario::LoopDesign,
) -> serde_json::Value {
    json!({
        "loop": command,
        "group": group.name(),
        "design_crossover_hz": crossover_hz,
        "lead_ratio": design.lead_ratio,
        "integral_fraction": design.integral_fraction,
        "roll_off_hz": design.roll_off.map(|r| r.corner_hz),
        "roll_off_order": design.roll_off.map(|r| r.order),
    })
}

/// Every loop's design in `control`, in [`LOOPS`] order, as [`design_json`].
pub fn designs_json(control: &dfacs_scenario::Control) -> Vec<serde_json::Value> {
    LOOPS
        .iter()
        .map(|&(cmd, group)| {
            let (bw, design) = loop_design(control, cmd, group);
            design_json(cmd.label(), group, bw, &design)
        })
        .collect()
}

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
        .map(|(&(cmd, group), m)| (loop_design(scenario.control(), cmd, group), m))
        .collect();
    if args.format == Format::Json {
        let loops: Vec<_> = rows
            .iter()
            .map(|((bw, design), m)| {
                let mut row = design_json(m.command, m.group, *bw, design);
                for (key, value) in [
                    ("crossover_hz", m.crossover_hz),
                    ("phase_margin_deg", m.phase_margin_deg),
                    ("gain_margin_db", m.gain_margin_db),
                    ("lower_gain_margin_db", m.lower_gain_margin_db),
                ] {
                    row[key] = json!(value);
                }
                row
            })
            .collect();
        let doc =
            json!({ "scheme": args.scheme.name(), "scenario": scenario.name(), "loops": loops });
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
        "roll-off",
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
            match design.roll_off {
                Some(r) => format!("order {} at {:.4e} Hz", r.order, r.corner_hz),
                None => "none".into(),
            },
            format!("{:.4e}", m.crossover_hz),
            format!("{:.1}", m.phase_margin_deg),
            db(m.gain_margin_db),
            db(m.lower_gain_margin_db),
        ]);
    }
    println!(
        "{} scheme on `{}`: each loop broken at its actuator, the others closed",
        args.scheme.name(),
        scenario.name()
    );
    print!("{}", aligned(&table));
    Ok(())
}
