//! Time-domain filters and trend removal of sampled series.
//!
//! * [`Butterworth3`]: third-order Butterworth low-pass, bilinear transform
//!   with the corner prewarped, applied forward from rest; its exact
//!   magnitude response [`Butterworth3::gain`] and a settling length
//!   [`Butterworth3::settle_samples`].
//! * [`cascaded_mean_taps`]: the FIR taps of cascaded block means (an
//!   anti-alias filter before decimating by the block).
//! * [`remove_linear_trend`]: a series minus its least-squares line.

use std::f64::consts::{PI, TAU};

use crate::error::{positive, NoiseError};

/// Third-order Butterworth low-pass with corner `corner_hz` at sample rate
/// `fs_hz`: a first-order section `1/(s+1)` and a biquad `1/(s^2+s+1)`
/// through the bilinear transform `s = (z-1)/(k (z+1))`, `k = tan(pi f_c /
/// f_s)` (the corner prewarped, so `|H(f_c)| = 1/sqrt(2)` exactly).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Butterworth3 {
    corner_hz: f64,
    fs_hz: f64,
    /// `tan(pi f_c / f_s)`.
    k: f64,
    /// First-order section: numerator and the feedback coefficient.
    first: ([f64; 2], f64),
    /// Biquad: numerator and the two feedback coefficients.
    second: ([f64; 3], [f64; 2]),
}

impl Butterworth3 {
    /// The filter of corner `corner_hz` (below the Nyquist frequency) at
    /// sample rate `fs_hz`.
    pub fn new(corner_hz: f64, fs_hz: f64) -> Result<Self, NoiseError> {
        let fs_hz = positive("fs_hz", fs_hz)?;
        let corner_hz = positive("corner_hz", corner_hz)?;
        if corner_hz >= 0.5 * fs_hz {
            return Err(NoiseError::AboveNyquist {
                name: "corner_hz",
                value_hz: corner_hz,
                nyquist_hz: 0.5 * fs_hz,
            });
        }
        let k = (PI * corner_hz / fs_hz).tan();
        let first = {
            let n = k / (1.0 + k);
            ([n, n], (k - 1.0) / (k + 1.0))
        };
        let second = {
            let d = 1.0 + k + k * k;
            let n = k * k / d;
            (
                [n, 2.0 * n, n],
                [2.0 * (k * k - 1.0) / d, (1.0 - k + k * k) / d],
            )
        };
        Ok(Butterworth3 {
            corner_hz,
            fs_hz,
            k,
            first,
            second,
        })
    }

    /// The corner frequency, Hz.
    pub fn corner_hz(&self) -> f64 {
        self.corner_hz
    }

    /// The sample rate, Hz.
    pub fn fs_hz(&self) -> f64 {
        self.fs_hz
    }

    /// `x` filtered forward, the filter starting at rest (zero state: a
    /// steady start on a noisy first sample would ring through the series).
    pub fn filter(&self, x: &[f64]) -> Vec<f64> {
        let (b1, a1) = self.first;
        let (b2, a2) = self.second;
        let mut out = Vec::with_capacity(x.len());
        let (mut x1, mut y1) = (0.0, 0.0);
        let (mut u1, mut u2, mut v1, mut v2) = (0.0, 0.0, 0.0, 0.0);
        for &xn in x {
            let yn = b1[0] * xn + b1[1] * x1 - a1 * y1;
            x1 = xn;
            y1 = yn;
            let vn = b2[0] * yn + b2[1] * u1 + b2[2] * u2 - a2[0] * v1 - a2[1] * v2;
            u2 = u1;
            u1 = yn;
            v2 = v1;
            v1 = vn;
            out.push(vn);
        }
        out
    }

    /// `|H|` at `freq_hz`: `1 / sqrt(1 + (W / W_c)^6)` with the bilinear
    /// warping `W = tan(pi f / f_s)` (0 at the Nyquist frequency).
    pub fn gain(&self, freq_hz: f64) -> f64 {
        let w = (PI * freq_hz / self.fs_hz).tan() / self.k;
        1.0 / (1.0 + w.powi(6)).sqrt()
    }

    /// Samples to leave out after the start from rest: ten time constants
    /// of the corner, `10 / (2 pi f_c)` seconds, rounded up (800 s at
    /// 2 mHz).
    pub fn settle_samples(&self) -> usize {
        (10.0 / (TAU * self.corner_hz) * self.fs_hz).ceil() as usize
    }
}

/// The taps of `stages` cascaded `block`-sample moving averages (the
/// `block` boxcar convolved with itself; `stages (block - 1) + 1` taps,
/// sum 1, response `(sin(pi f B / f_s) / (B sin(pi f / f_s)))^stages`
/// with nulls at every multiple of `f_s / block`).
pub fn cascaded_mean_taps(block: usize, stages: usize) -> Result<Vec<f64>, NoiseError> {
    if block == 0 {
        return Err(NoiseError::BadLength {
            name: "block",
            value: block,
            expected: ">= 1".into(),
        });
    }
    let boxcar = vec![1.0 / block as f64; block];
    let convolve = |a: &[f64], b: &[f64]| {
        let mut out = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                out[i + j] += x * y;
            }
        }
        out
    };
    Ok((0..stages).fold(vec![1.0], |taps, _| convolve(&taps, &boxcar)))
}

/// `x` minus its least-squares straight line against the sample index (a
/// single sample comes back as zero, an empty series as empty).
pub fn remove_linear_trend(x: &[f64]) -> Vec<f64> {
    let n = x.len() as f64;
    let mean_t = (n - 1.0) / 2.0;
    let mean_x = x.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let t = i as f64 - mean_t;
        sxy += t * (v - mean_x);
        sxx += t * t;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    x.iter()
        .enumerate()
        .map(|(i, v)| v - mean_x - slope * (i as f64 - mean_t))
        .collect()
}
