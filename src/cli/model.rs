//! `dfacs model`: export the discrete closed loop for other tools, as one
//! JSON document `{"dt_s", "a", "b", "c", "d", "states", "inputs",
//! "outputs", "loops"}` (matrices row-major, `loops` each loop's design).

use std::path::PathBuf;

use anyhow::Result;
use dfacs_dynamics::ClosedLoop;
use dfacs_geometry::SchemeKind;
use serde::Serialize;

use super::ScenarioArgs;

/// Arguments of `dfacs model`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Which scheme the controller uses: simple, optimal or optimal-no-lever.
    #[arg(long, value_parser = parse_kind, default_value = "optimal")]
    pub scheme: SchemeKind,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Write to this file instead of stdout (written whole, then renamed into place).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

fn parse_kind(s: &str) -> Result<SchemeKind, String> {
    s.parse()
}

#[derive(Serialize)]
struct ModelJson<'a> {
    dt_s: f64,
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    d: Vec<Vec<f64>>,
    states: &'a [String],
    inputs: &'a [String],
    outputs: &'a [String],
    /// Each loop's design (crossover, lead ratio, integral corner, roll-off).
    loops: Vec<serde_json::Value>,
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter()
        .map(|r| r.iter().map(|&v| v + 0.0).collect())
        .collect()
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let scenario = args.scenario.load(Vec::new())?;
    let cl = ClosedLoop::new(&scenario, args.scheme)?;
    let doc = ModelJson {
        dt_s: cl.dt_s,
        a: rows(&cl.a),
        b: rows(&cl.b),
        c: rows(&cl.c),
        d: rows(&cl.d),
        states: &cl.states,
        inputs: &cl.inputs,
        outputs: &cl.outputs,
        loops: super::margins::designs_json(scenario.control()),
    };
    let text = dfacs::output::json::json_document(&doc)?;
    match &args.out {
        None => print!("{text}"),
        Some(path) => dfacs::output::write_whole(path, text.as_bytes())?,
    }
    Ok(())
}
