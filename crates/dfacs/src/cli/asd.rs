//! `dfacs asd`: the ASD of any field of a dfacs MCAP log.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::ValueEnum;
use dfacs::noise::{lpsd, LpsdConfig, Welch, WelchConfig, Window};
use dfacs::output::mcap::{read_field, read_metadata, verify};
use dfacs::output::write_whole;

/// Spectral estimators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Welch, Hann window, segments of 1/8 of the log (a power of two).
    Welch,
    /// LPSD (log-spaced frequencies, Troebs and Heinzel 2006), Hann window.
    Lpsd,
}

/// Arguments of `dfacs asd`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MCAP log.
    pub file: PathBuf,
    /// Topic, e.g. /dfacs/commands.
    #[arg(long)]
    pub topic: String,
    /// Field of the topic's messages, e.g. F_y1.
    #[arg(long)]
    pub field: String,
    /// Estimator.
    #[arg(long, value_enum, default_value = "welch")]
    pub method: Method,
    /// Output CSV `freq_hz,asd` (stdout when omitted).
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    verify(&args.file)?;
    let (times_ns, values) = read_field(&args.file, &args.topic, &args.field)?;
    let status = read_metadata(&args.file)?.get("status").cloned();
    if status.as_deref() != Some("complete") {
        eprintln!(
            "warning: {} is marked {}: the spectrum covers the run so far",
            args.file.display(),
            status.as_deref().unwrap_or("without a status")
        );
    }
    if values.len() < 64 {
        bail!(
            "{}: {} on {} has {} samples: too few for a spectrum",
            args.file.display(),
            args.field,
            args.topic,
            values.len()
        );
    }
    let mut steps: Vec<u64> = times_ns.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_unstable();
    let dt_s = steps[steps.len() / 2] as f64 * 1e-9;
    if dt_s <= 0.0 {
        bail!("{}: the log times do not advance", args.file.display());
    }
    let fs = 1.0 / dt_s;
    let (freqs, asd) = match args.method {
        Method::Welch => {
            let segment = (values.len() / 8).max(16).next_power_of_two() / 2;
            let s = Welch::new(WelchConfig::new(Window::Hann, segment.max(16)), fs)?
                .estimate(&values)?;
            let asd = s.asd();
            (s.freq_hz, asd)
        }
        Method::Lpsd => {
            let s = lpsd(&values, fs, &LpsdConfig::new(Window::Hann))?;
            let asd = s.asd();
            (s.freq_hz, asd)
        }
    };
    let mut csv = String::from("freq_hz,asd\n");
    for (f, a) in freqs.iter().zip(&asd).skip(1) {
        csv.push_str(&format!("{f:e},{a:e}\n"));
    }
    match &args.out {
        Some(path) => write_whole(path, csv.as_bytes()),
        None => {
            print!("{csv}");
            Ok(())
        }
    }
}
