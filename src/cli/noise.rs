//! `dfacs noise`: one scenario noise channel as a time series, or its model ASD.

use std::path::PathBuf;

use anyhow::{bail, Result};
use dfacs_noise::stream_rng;

use dfacs::scenario::Override;

use dfacs::scenario::Scenario;

/// Arguments of `dfacs noise`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Channel name, as the closed loop's `noise_<name>` inputs: x1_ifo, y1_grs,
    /// eta1_ldws, thrust_F_X, sus_F_y1, acc_x1, ...
    #[arg(long)]
    pub channel: String,
    /// Scenario file (TOML); the embedded nominal scenario when omitted. (No
    /// --opening-angle-deg: no noise channel depends on the geometry.)
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Set any scenario key for this run, `KEY=VALUE` with a TOML value
    /// (`spacecraft.mass_kg=600`, `crosstalk.enabled=true`); repeatable,
    /// applied before the other flags' edits and recorded with them.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<Override>,
    /// Length of the series (default: the scenario's simulation.duration_s).
    #[arg(long, value_name = "S")]
    pub duration_s: Option<f64>,
    /// Master seed (default: the scenario's simulation.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Realisation index.
    #[arg(long, default_value_t = 0)]
    pub realization: u64,
    /// Use the "degraded stability" thrust noise (x4.5 forces, x2.5 torques by
    /// default): thrust channels only, refused for the others.
    #[arg(long)]
    pub degraded: bool,
    /// Write `freq_hz,target_asd,exact_asd` (the scenario shape and the generator's
    /// exact discrete ASD) instead of a time series.
    #[arg(long)]
    pub model_asd: bool,
    /// Output CSV file (written whole, then renamed into place).
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
    /// No closing summary on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    // --seed and --duration-s are scenario edits (validated, recorded).
    let mut edits = super::set_flags(&args.set);
    if let Some(seed) = args.seed {
        edits.push(Override::integer("simulation.seed", seed)?.by("--seed"));
    }
    if let Some(d) = args.duration_s {
        edits.push(Override::new("simulation.duration_s", d).by("--duration-s"));
    }
    let scenario = Scenario::load_or_nominal(args.scenario.as_deref())?.with_overrides(&edits)?;
    let channels = scenario.noise().channels(args.degraded);
    let Some(channel) = channels.iter().find(|c| c.name() == args.channel) else {
        let names: Vec<&str> = channels.iter().map(|c| c.name()).collect();
        bail!(
            "unknown noise channel `{}`; expected one of: {}",
            args.channel,
            names.join(", ")
        );
    };
    if args.degraded && !channel.source.is_thrust() {
        bail!(
            "--degraded: changes the thrust channels only (thrust_F_X ... thrust_N_Z), not `{}`",
            channel.name()
        );
    }
    let fs = scenario.simulation().dfacs_rate_hz;
    let f_low = scenario.simulation().noise_low_freq_limit_hz;
    let source = dfacs_dynamics::generator(channel, fs, f_low)?;
    let mut csv = String::new();
    let unit = channel.unit;
    let summary = if args.model_asd {
        csv.push_str("freq_hz,target_asd,exact_asd\n");
        let (lo, hi, n) = (f_low, 0.5 * fs, 1000);
        for f in dfacs::experiments::run::log_grid(lo, hi, n) {
            let target = channel.shape.asd(f);
            let exact = source.as_ref().map_or(0.0, |s| s.asd(f));
            csv.push_str(&format!("{f:e},{target:e},{exact:e}\n"));
        }
        format!(
            "noise {}: target and exact ASD ({unit}/sqrt(Hz)) on {n} frequencies, {lo:e} to {hi:e} Hz",
            channel.name()
        )
    } else {
        let duration = scenario.simulation().duration_s;
        let steps = (duration * fs).round() as usize;
        // The series and its CSV text (about 28 bytes a line).
        dfacs::experiments::run::check_memory(
            36.0 * steps as f64,
            &format!("noise: a {duration} s series"),
        )?;
        let mut values = vec![0.0; steps];
        if let Some(mut s) = source {
            let seed = scenario.simulation().seed;
            s.fill(
                &mut stream_rng(seed, args.realization, channel.name()),
                &mut values,
            );
        }
        csv.reserve(steps * 28);
        csv.push_str("t_s,value\n");
        for (n, v) in values.iter().enumerate() {
            csv.push_str(&format!("{},{v:e}\n", n as f64 / fs));
        }
        let rms = (values.iter().map(|v| v * v).sum::<f64>() / steps.max(1) as f64).sqrt();
        format!(
            "noise {}: {steps} samples at {fs} Hz ({duration} s, seed {}, realisation {}), \
             RMS {rms:.3e} {unit}",
            channel.name(),
            scenario.simulation().seed,
            args.realization
        )
    };
    dfacs::output::write_whole(&args.out, csv.as_bytes())?;
    if !args.quiet {
        eprintln!("{summary}");
        eprintln!("{}: {:.1} MB", args.out.display(), csv.len() as f64 / 1e6);
    }
    Ok(())
}
