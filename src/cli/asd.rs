//! `dfacs asd`: the ASD of any field of a dfacs MCAP log
//! ([`dfacs::experiments::log::field_asd`]).

use std::path::PathBuf;

use anyhow::Result;
use clap::ValueEnum;
use dfacs::experiments::log::{field_asd, AsdMethod};
use dfacs::output::write_whole;

/// Spectral estimators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Welch, Hann window, segments of 1/8 of the series (a power of two).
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
    /// Keep the start transient: by default the samples before the log's
    /// `settling_s` (its metadata) are left out, as the run's own spectra
    /// leave them out.
    #[arg(long)]
    pub include_settling: bool,
    /// Output CSV `freq_hz,asd` (stdout when omitted).
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let method = match args.method {
        Method::Welch => AsdMethod::Welch,
        Method::Lpsd => AsdMethod::Lpsd,
    };
    let s = field_asd(
        &args.file,
        (&args.topic, &args.field),
        method,
        args.include_settling,
    )?;
    if s.status != "complete" {
        eprintln!(
            "warning: {} is marked {}: the spectrum covers the run so far",
            args.file.display(),
            s.status
        );
    }
    let mut csv = String::from("freq_hz,asd\n");
    for (f, a) in s.freq_hz.iter().zip(&s.asd) {
        csv.push_str(&format!("{f:e},{a:e}\n"));
    }
    let skipped = match s.settling_skipped_s {
        Some(t) => format!("the first {t} s (settling) left out"),
        None => "settling included".to_string(),
    };
    let target = match &args.out {
        Some(path) => {
            write_whole(path, csv.as_bytes())?;
            path.display().to_string()
        }
        None => {
            print!("{csv}");
            "stdout".to_string()
        }
    };
    eprintln!(
        "{} {}: {} samples at {} Hz from t = {} s ({skipped}); {} frequencies, {:.3e} to {:.3e} Hz, \
         written to {target}",
        args.topic,
        args.field,
        s.samples,
        s.rate_hz,
        s.start_s,
        s.freq_hz.len(),
        s.freq_hz.first().copied().unwrap_or(0.0),
        s.freq_hz.last().copied().unwrap_or(0.0),
    );
    Ok(())
}
