//! `dfacs identify --design`: the Cramer-Rao bounds an injection design
//! gives the plant's parameters, from the exact closed loop (no
//! time-domain run); `dfacs::experiments::identify::design` does the work.

use anyhow::{bail, Context, Result};
use dfacs::experiments::identify::{self, DesignConfig, Line, Parameter};
use dfacs::geometry::SchemeKind;
use dfacs::scenario::Scenario;

use super::format::{aligned, number, Format};
use super::ScenarioArgs;

/// Arguments of `dfacs identify`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Compare a design without a run: the Cramer-Rao bound of each
    /// parameter (the one mode so far).
    #[arg(long)]
    pub design: bool,
    /// The sines, comma-separated `INPUT:AMPLITUDE:FREQ_HZ`: INPUT an
    /// actuator injection (`inj_F_X`, N; `inj_N_z1`, N m), a guidance
    /// (`guidance_Phi`, rad) or a set-point (`setpoint_x1`, `setpoint_x12`, m).
    #[arg(
        long,
        value_name = "LINE",
        value_delimiter = ',',
        value_parser = parse_line,
        required = true
    )]
    pub lines: Vec<Line>,
    /// Observation time, s.
    #[arg(long, value_name = "S", default_value_t = 3600.0)]
    pub duration_s: f64,
    /// Observed closed-loop outputs, comma-separated.
    #[arg(
        long,
        value_name = "OUTPUT",
        value_delimiter = ',',
        default_value = "x1_ifo,x2_ifo"
    )]
    pub outputs: Vec<String>,
    /// Parameters, comma-separated `NAME=KEY:STEP` (KEY a scenario key, an
    /// array element allowed; STEP the central difference's, in its unit);
    /// default the standard set (thrust gain F_X, TM1 x gain, x1 -> x12
    /// cross-talk, TM x stiffnesses, opening angle).
    #[arg(
        long,
        value_name = "PARAMETER",
        value_delimiter = ',',
        value_parser = parse_parameter
    )]
    pub parameters: Vec<Parameter>,
    /// Scheme of the controller: simple, optimal or optimal-no-lever.
    #[arg(long, value_parser = super::experiments::parse_kind, default_value = "optimal")]
    pub scheme: SchemeKind,
    /// "Degraded stability" thrust noise.
    #[arg(long)]
    pub degraded: bool,
    /// The model scenario the controller and scheme are built from
    /// (default: the scenario file as read, before `--set` and
    /// `--opening-angle-deg`, which make the true plant).
    #[arg(long, value_name = "FILE")]
    pub model: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output format (table or json).
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
}

fn parse_line(s: &str) -> Result<Line, String> {
    let parts: Vec<&str> = s.split(':').collect();
    let [input, amplitude, freq] = parts[..] else {
        return Err(format!("`{s}`: expected INPUT:AMPLITUDE:FREQ_HZ"));
    };
    let number = |what: &str, v: &str| {
        v.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{s}`: the {what} `{v}` is not a number"))
    };
    Ok(Line::new(
        input.trim(),
        number("amplitude", amplitude)?,
        number("frequency", freq)?,
    ))
}

fn parse_parameter(s: &str) -> Result<Parameter, String> {
    let (name, rest) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected NAME=KEY:STEP"))?;
    let (key, step) = rest
        .rsplit_once(':')
        .ok_or_else(|| format!("`{s}`: expected NAME=KEY:STEP"))?;
    let step = step
        .trim()
        .parse::<f64>()
        .map_err(|_| format!("`{s}`: the step `{step}` is not a number"))?;
    Ok(Parameter::new(name.trim(), key.trim(), step))
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    if !args.design {
        bail!("expected --design: the design comparison is the one mode of `identify` so far");
    }
    if args.format == Format::Csv {
        bail!("--format csv: expected table or json");
    }
    let truth = args.scenario.load(Vec::new())?;
    let model = match &args.model {
        Some(path) => Scenario::load(path)?,
        None => Scenario::load_or_nominal(args.scenario.scenario.as_deref())?,
    };
    let config = DesignConfig {
        lines: args.lines.clone(),
        outputs: args.outputs.clone(),
        parameters: if args.parameters.is_empty() {
            Parameter::standard()
        } else {
            args.parameters.clone()
        },
        scheme: args.scheme,
        degraded: args.degraded,
        ..DesignConfig::new(args.duration_s)
    };
    let report = identify::design(&truth, &model, &config).context("the design comparison")?;
    if args.format == Format::Json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{} scheme of the model `{}` on the plant `{}`, {} line(s) for {} s, observed in {}: \
         Cramer-Rao bounds",
        args.scheme.name(),
        model.name(),
        truth.name(),
        report.lines.len(),
        report.duration_s,
        report.outputs.join(", ")
    );
    let mut table = vec![["parameter", "key", "unit", "value", "CRB sigma"]
        .map(String::from)
        .to_vec()];
    for p in &report.parameters {
        table.push(vec![
            p.name.clone(),
            p.key.clone(),
            p.unit.to_string(),
            number(p.value),
            p.crb_sigma
                .map_or_else(|| "unidentifiable".to_string(), |s| format!("{s:.3e}")),
        ]);
    }
    print!("{}", aligned(&table));
    println!(
        "condition of the normalised Fisher matrix: {:.3e}",
        report.condition
    );
    let names: Vec<&str> = report.parameters.iter().map(|p| p.name.as_str()).collect();
    let combination = |w: &[f64]| {
        w.iter()
            .zip(&names)
            .filter(|(w, _)| **w != 0.0)
            .map(|(w, n)| format!("{w:+.3e} {n}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    for u in &report.unidentified {
        println!("unidentifiable ({}): {}", u.reason, u.parameters.join(", "));
        for c in &u.identifiable {
            println!(
                "  measured: {} (sigma {:.3e})",
                combination(&c.weights),
                c.sigma
            );
        }
    }
    Ok(())
}
