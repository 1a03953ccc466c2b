//! Anti-alias decimation of many channels at once, a sample frame at a time.
//!
//! [`Decimator`] lowers the rate of `channels` series by an integer
//! `factor` through a cascade of linear-phase FIR low-passes
//! (Kaiser-windowed sinc, odd length, unit DC gain), each evaluated only at
//! the samples it keeps (polyphase). The cascade is designed so that, at the
//! output rate `f_out = f_in / factor`:
//!
//! * the passband `0 .. PASSBAND_FRACTION * f_out` is flat to
//!   [`PASSBAND_RIPPLE_DB`];
//! * everything at or above the output Nyquist frequency
//!   `STOPBAND_FRACTION * f_out`, up to the input Nyquist frequency, is
//!   attenuated by at least [`STOPBAND_ATTENUATION_DB`], so nothing folds
//!   into the output band above that level.
//!
//! The delay is compensated: output `q` is the filtered value *at* input
//! sample `q * factor` (it is emitted [`Decimator::delay_samples`] input
//! samples later), so an output's time is `q * factor * dt` and a sine keeps
//! its phase. Samples before the first are zero (a series that starts from
//! rest). A factor of 1 passes samples through unchanged, with no filter.
//!
//! ```
//! use dfacs_noise::Decimator;
//! // 10 Hz to 1 Hz, one channel: a 0.1 Hz sine keeps amplitude and phase.
//! let mut d = Decimator::new(10, 1)?;
//! let mut out = Vec::new();
//! for n in 0..2000 {
//!     let x = (std::f64::consts::TAU * 0.1 * n as f64 / 10.0).sin();
//!     if let Some(y) = d.push(&[x]) {
//!         out.push(y[0]);
//!     }
//! }
//! let q = 150; // t = 150 s, well after the start
//! let expected = (std::f64::consts::TAU * 0.1 * (q * 10) as f64 / 10.0).sin();
//! assert!((out[q] - expected).abs() < 2e-3);
//! # Ok::<(), dfacs_noise::NoiseError>(())
//! ```

use std::f64::consts::TAU;

use crate::error::NoiseError;

/// Upper edge of the flat passband, as a fraction of the output rate.
pub const PASSBAND_FRACTION: f64 = 0.3;
/// Lower edge of the stopband, as a fraction of the output rate (the output
/// Nyquist frequency).
pub const STOPBAND_FRACTION: f64 = 0.5;
/// Guaranteed stopband attenuation, dB.
pub const STOPBAND_ATTENUATION_DB: f64 = 80.0;
/// Guaranteed peak passband deviation, dB.
pub const PASSBAND_RIPPLE_DB: f64 = 0.1;
/// Attenuation each stage is designed for (Kaiser's formula, with margin
/// over [`STOPBAND_ATTENUATION_DB`] for its approximation and the cascade).
const DESIGN_ATTENUATION_DB: f64 = 86.0;
/// Largest factor of one stage: larger factors are split into a cascade
/// (prime factors, largest first), which keeps the filters short.
const MAX_STAGE_FACTOR: u64 = 16;

/// One FIR stage: symmetric taps, decimation, and a frame-major ring of the
/// last `taps.len()` input frames.
#[derive(Clone, Debug)]
struct Stage {
    taps: Vec<f64>,
    factor: u64,
    /// `(taps.len() - 1) / 2`: the stage's delay, in its input samples.
    half: u64,
    channels: usize,
    ring: Vec<f64>,
    /// Ring slot of the next input frame.
    head: usize,
    /// Input frames received.
    count: u64,
    out: Vec<f64>,
}

impl Stage {
    /// Kaiser-windowed sinc low-pass at input rate 1, passband edge
    /// `pass` and stopband edge `stop` (cycles per input sample).
    fn design(factor: u64, pass: f64, stop: f64, channels: usize) -> Stage {
        let a = DESIGN_ATTENUATION_DB;
        let beta = 0.1102 * (a - 8.7);
        let width = TAU * (stop - pass);
        let mut len = ((a - 7.95) / (2.285 * width)).ceil() as usize + 1;
        if len.is_multiple_of(2) {
            len += 1;
        }
        let half = (len - 1) / 2;
        let cutoff = 0.5 * (pass + stop);
        let i0_beta = bessel_i0(beta);
        let mut taps: Vec<f64> = (0..len)
            .map(|n| {
                let k = n as f64 - half as f64;
                let r = k / half.max(1) as f64;
                let window = bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / i0_beta;
                let x = TAU * cutoff * k;
                let sinc = if k == 0.0 { 1.0 } else { x.sin() / x };
                2.0 * cutoff * sinc * window
            })
            .collect();
        let sum: f64 = taps.iter().sum();
        taps.iter_mut().for_each(|t| *t /= sum);
        Stage {
            factor,
            half: half as u64,
            channels,
            ring: vec![0.0; len * channels],
            head: 0,
            count: 0,
            out: vec![0.0; channels],
            taps,
        }
    }

    /// Takes one input frame; true when it completes an output (in `out`).
    fn push(&mut self, x: &[f64]) -> bool {
        let len = self.taps.len();
        let c = self.channels;
        let slot = self.head;
        self.ring[slot * c..(slot + 1) * c].copy_from_slice(x);
        self.head = (slot + 1) % len;
        let m = self.count;
        self.count += 1;
        if m < self.half || !(m - self.half).is_multiple_of(self.factor) {
            return false;
        }
        self.out.iter_mut().for_each(|v| *v = 0.0);
        // Tap k weighs input m - k, in slot (slot - k) mod len; slots never
        // written hold zeros (the series before its first sample).
        for (k, &h) in self.taps.iter().enumerate() {
            let s = (slot + len - k) % len;
            let frame = &self.ring[s * c..(s + 1) * c];
            for (o, &v) in self.out.iter_mut().zip(frame) {
                *o += h * v;
            }
        }
        true
    }

    /// Magnitude response at `f` cycles per input sample.
    fn gain(&self, f: f64) -> f64 {
        // Symmetric taps: H = e^{-i w half} (h_half + 2 sum h_{half+k} cos(w k)).
        let w = TAU * f;
        let half = self.half as usize;
        let mut a = self.taps[half];
        for k in 1..=half {
            a += 2.0 * self.taps[half + k] * (w * k as f64).cos();
        }
        a.abs()
    }
}

/// Modified Bessel function of the first kind, order 0 (power series; exact
/// to rounding for the Kaiser betas used here).
fn bessel_i0(x: f64) -> f64 {
    let q = 0.25 * x * x;
    let mut term = 1.0;
    let mut sum = 1.0;
    for k in 1..200 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

/// Prime factors of `n`, largest first, grouped into stage factors of at
/// most [`MAX_STAGE_FACTOR`] (a prime above it is a stage of its own).
fn stage_factors(n: u64) -> Vec<u64> {
    let mut primes = Vec::new();
    let mut rest = n;
    let mut p = 2;
    while p * p <= rest {
        while rest.is_multiple_of(p) {
            primes.push(p);
            rest /= p;
        }
        p += 1;
    }
    if rest > 1 {
        primes.push(rest);
    }
    primes.sort_unstable_by(|a, b| b.cmp(a));
    let mut stages: Vec<u64> = Vec::new();
    for p in primes {
        match stages.iter_mut().find(|s| **s * p <= MAX_STAGE_FACTOR) {
            Some(s) => *s *= p,
            None => stages.push(p),
        }
    }
    stages
}

/// Anti-alias decimation of `channels` series by `factor` (see the module
/// documentation for the guarantees).
#[derive(Clone, Debug)]
pub struct Decimator {
    factor: u64,
    channels: usize,
    stages: Vec<Stage>,
    /// The output of a factor-1 decimator (a copy of the input).
    through: Vec<f64>,
}

impl Decimator {
    /// A decimator by `factor` (>= 1) of frames of `channels` (>= 1) values.
    pub fn new(factor: u64, channels: usize) -> Result<Decimator, NoiseError> {
        if factor == 0 {
            return Err(NoiseError::BadLength {
                name: "factor",
                value: 0,
                expected: "a decimation factor of at least 1".into(),
            });
        }
        if channels == 0 {
            return Err(NoiseError::BadLength {
                name: "channels",
                value: 0,
                expected: "at least one channel".into(),
            });
        }
        let factors = stage_factors(factor);
        // In cycles per input sample of the whole cascade.
        let f_out = 1.0 / factor as f64;
        let mut rate_in = 1.0; // the stage's input rate
        let mut stages = Vec::with_capacity(factors.len());
        for (i, &r) in factors.iter().enumerate() {
            let last = i + 1 == factors.len();
            let stage_out = rate_in / r as f64;
            // The last stage sets the band edges; an earlier one keeps the
            // whole output band and stops what would alias into it at its
            // own output rate.
            let (pass, stop) = if last {
                (PASSBAND_FRACTION * f_out, STOPBAND_FRACTION * f_out)
            } else {
                (
                    STOPBAND_FRACTION * f_out,
                    stage_out - STOPBAND_FRACTION * f_out,
                )
            };
            stages.push(Stage::design(r, pass / rate_in, stop / rate_in, channels));
            rate_in = stage_out;
        }
        Ok(Decimator {
            factor,
            channels,
            stages,
            through: vec![0.0; channels],
        })
    }

    /// The decimation factor.
    pub fn factor(&self) -> u64 {
        self.factor
    }

    /// Values per frame.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Takes the next input frame (`channels` values); returns the next
    /// output frame when this input completes one. Output `q` is the
    /// filtered series at input sample `q * factor`.
    ///
    /// # Panics
    ///
    /// If `x.len()` is not `channels`.
    pub fn push(&mut self, x: &[f64]) -> Option<&[f64]> {
        assert_eq!(x.len(), self.channels, "Decimator::push: frame length");
        let Some((first, rest)) = self.stages.split_first_mut() else {
            self.through.copy_from_slice(x);
            return Some(&self.through);
        };
        if !first.push(x) {
            return None;
        }
        let mut previous = &first.out;
        for stage in rest {
            if !stage.push(previous) {
                return None;
            }
            previous = &stage.out;
        }
        Some(previous)
    }

    /// Input samples between an input and the output that represents it:
    /// output `q` is emitted with input `q * factor + delay_samples()`.
    pub fn delay_samples(&self) -> u64 {
        let mut delay = 0;
        let mut scale = 1;
        for s in &self.stages {
            delay += s.half * scale;
            scale *= s.factor;
        }
        delay
    }

    /// Magnitude response of the cascade at `freq` cycles per input sample
    /// (`freq_hz / fs_hz`): the gain a component at that frequency has in
    /// the output, at its alias.
    pub fn gain(&self, freq: f64) -> f64 {
        let mut g = 1.0;
        let mut rate = 1.0;
        for s in &self.stages {
            g *= s.gain(freq / rate);
            rate /= s.factor as f64;
        }
        g
    }

    /// `(factor, taps)` of each stage, in order (empty for a factor of 1).
    pub fn stages(&self) -> Vec<(u64, usize)> {
        self.stages
            .iter()
            .map(|s| (s.factor, s.taps.len()))
            .collect()
    }

    /// One-line description for logs and metadata, e.g. `Kaiser FIR
    /// cascade x10 (269 taps); passband 0.3, stopband 0.5 of the output
    /// rate; >= 80 dB`.
    pub fn describe(&self) -> String {
        if self.stages.is_empty() {
            return "none (raw samples)".to_string();
        }
        let stages: Vec<String> = self
            .stages
            .iter()
            .map(|s| format!("x{} ({} taps)", s.factor, s.taps.len()))
            .collect();
        format!(
            "linear-phase Kaiser FIR cascade {}, delay compensated; flat to {PASSBAND_RIPPLE_DB} dB \
             below {PASSBAND_FRACTION} x the output rate, >= {STOPBAND_ATTENUATION_DB} dB from \
             {STOPBAND_FRACTION} x the output rate",
            stages.join(" then ")
        )
    }
}
