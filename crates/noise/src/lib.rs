//! Coloured-noise sources, deterministic random streams and spectral
//! estimation for the dfacs closed-loop simulator.
//!
//! This crate owns every random number the simulator draws and every
//! spectrum it reports:
//!
//! * [`CornerNoise`]: one-sided ASD
//!   `asd(f) = floor * sqrt(1 + (corner_hz / f)^(2 a))`, a = 1/2, 1, 2 or
//!   white, as white Gaussian noise through a small state-space filter
//!   ([`StateSpace`], public so the dynamics can embed it) started from its
//!   stationary covariance (no warm-up), flattened below `f_low_hz`.
//! * [`stream_rng`]: one pinned generator per (seed, realisation, channel
//!   name); [`NoiseBank`] fills blocks of many named channels.
//! * [`Welch`], [`lpsd()`], [`fit_sinusoid`], [`percentile_band`]: spectra with
//!   per-bin confidence intervals, injection amplitudes, Monte Carlo bands.
//! * [`StreamingWelch`], [`LockIn`]: the Welch PSD and line amplitudes of
//!   series fed a sample at a time, none kept.
//! * [`Butterworth3`], [`cascaded_mean_taps`], [`remove_linear_trend`], [`band_pass`],
//!   [`fit_sinusoid_with_quadratic_trend`]: low-pass and anti-alias
//!   filters, detrending, a line's amplitude under a drifting trend.
//! * [`Decimator`]: anti-alias decimation of many channels (a cascade of
//!   linear-phase FIR low-passes, delay compensated), as the logs use.
//!
//! ```
//! use dfacs_noise::{stream_rng, CornerNoise, Welch, WelchConfig, Window};
//! // IFO x noise: 1 pm/sqrt(Hz), 1 mHz corner, 1/f^2 below, at 10 Hz.
//! let mut n = CornerNoise::new(1e-12, 1e-3, 2.0, 10.0, 1e-5)?;
//! let mut x = vec![0.0; 1 << 14];
//! n.fill(&mut stream_rng(7, 0, "x1_ifo"), &mut x);
//! // The exact discrete PSD tracks the target to well under 0.5 dB.
//! let ratio_db = 10.0 * (n.psd(1e-2) / n.target_psd(1e-2)).log10();
//! assert!(ratio_db.abs() < 0.5);
//! let s = Welch::new(WelchConfig::new(Window::Hann, 1024), 10.0)?.estimate(&x)?;
//! assert_eq!(s.psd.len(), 513);
//! # Ok::<(), dfacs_noise::NoiseError>(())
//! ```

#![warn(missing_docs)]

pub mod bank;
pub mod decimate;
pub mod error;
pub mod filter;
pub mod lpsd;
pub mod sine;
pub mod source;
pub mod stats;
pub mod stream;
pub mod streaming;
pub mod welch;
pub mod window;

pub use bank::NoiseBank;
pub use decimate::Decimator;
pub use error::NoiseError;
pub use filter::{band_pass, cascaded_mean_taps, remove_linear_trend, Butterworth3};
pub use lpsd::{lpsd, lpsd_plan, LpsdBin, LpsdConfig, LpsdSpectrum};
pub use sine::{fit_sinusoid, fit_sinusoid_with_quadratic_trend, SineFit, SineTrendFit};
pub use source::{CornerNoise, Slope, StateSpace};
pub use stats::{chi2_interval_factors, chi2_quantile, digamma, median, percentile_band};
pub use stream::{
    fill_normal_lanes, fill_standard_normal, standard_normal, stream_key, stream_rng, StreamRng,
};
pub use streaming::{LockIn, StreamingWelch};
pub use welch::{Average, Detrend, Spectrum, Welch, WelchConfig};
pub use window::Window;
