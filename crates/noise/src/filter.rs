//! Time-domain filters and trend removal of sampled series.
//!
//! * [`Butterworth3`]: third-order Butterworth low-pass, bilinear transform
//!   with the corner prewarped, applied forward from rest; its exact
//!   magnitude response [`Butterworth3::gain`] and a settling length
//!   [`Butterworth3::settle_samples`].
//! * [`cascaded_mean_taps`]: the FIR taps of cascaded block means (an
//!   anti-alias filter before decimating by the block).
//! * [`remove_linear_trend`]: a series minus its least-squares line.
//! * [`band_pass`]: a series with only the Fourier bins in given bands
//!   kept (to show a weak line by eye under broadband noise).

use std::f64::consts::{PI, TAU};

use crate::error::{positive, NoiseError};
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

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

/// `x` (sampled at `fs_hz`) with every discrete Fourier component outside
/// the `bands_hz` (inclusive `(low, high)` pairs) set to zero, the mean
/// included: an ideal, zero-phase band-pass over the whole series (so
/// circular: a line that does not fit a whole number of periods leaks into
/// its neighbouring bins, which a band a few bins wide keeps). The bin
/// width is `fs_hz / x.len()`.
pub fn band_pass(x: &[f64], fs_hz: f64, bands_hz: &[(f64, f64)]) -> Result<Vec<f64>, NoiseError> {
    let fs_hz = positive("fs_hz", fs_hz)?;
    for &(lo, hi) in bands_hz {
        if !(lo.is_finite() && 0.0 <= lo) {
            return Err(NoiseError::OutOfRange {
                name: "band low edge (Hz)",
                value: lo,
                expected: "finite and >= 0",
            });
        }
        if !(hi.is_finite() && lo <= hi) {
            return Err(NoiseError::OutOfRange {
                name: "band high edge (Hz)",
                value: hi,
                expected: "finite and >= the low edge",
            });
        }
    }
    let n = x.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    let mut spectrum: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(n).process(&mut spectrum);
    let df = fs_hz / n as f64;
    for (k, c) in spectrum.iter_mut().enumerate() {
        // Bin k and its mirror n - k stand for the same frequency.
        let f = df * k.min(n - k) as f64;
        if !bands_hz.iter().any(|&(lo, hi)| (lo..=hi).contains(&f)) {
            *c = Complex64::new(0.0, 0.0);
        }
    }
    planner.plan_fft_inverse(n).process(&mut spectrum);
    Ok(spectrum.iter().map(|c| c.re / n as f64).collect())
}

#[cfg(test)]
mod band_pass_tests {
    use super::*;
    use crate::{fill_standard_normal, stream_rng};

    #[test]
    fn a_line_under_noise_comes_back_and_the_noise_goes() {
        // A 1 mHz sine 20x below unit white noise, 2^16 samples at 1 Hz.
        let (fs, n, f0, a) = (1.0, 1 << 16, 1e-3, 0.05);
        let mut noise = vec![0.0; n];
        fill_standard_normal(&mut stream_rng(3, 0, "band_pass"), &mut noise);
        let sine: Vec<f64> = (0..n)
            .map(|i| a * (TAU * f0 * i as f64 / fs).sin())
            .collect();
        let x: Vec<f64> = noise.iter().zip(&sine).map(|(w, s)| w + s).collect();
        let df = fs / n as f64;
        let kept = band_pass(&x, fs, &[(f0 - 3.0 * df, f0 + 3.0 * df)]).unwrap();
        // Seven of the n/2 bins of white noise stay: rms sqrt(7 * 2 / n).
        let residual: f64 = kept
            .iter()
            .zip(&sine)
            .map(|(k, s)| (k - s).powi(2))
            .sum::<f64>();
        let rms = (residual / n as f64).sqrt();
        let expected = (14.0 / n as f64).sqrt();
        assert!(
            rms < 2.0 * expected,
            "residual rms {rms:e}, expected about {expected:e}"
        );
        assert!(rms < 0.1 * a / 2f64.sqrt());
        // Nothing kept: all zero; the whole band: the series itself.
        assert!(band_pass(&x, fs, &[]).unwrap().iter().all(|v| *v == 0.0));
        let all = band_pass(&x, fs, &[(0.0, fs)]).unwrap();
        let worst = all
            .iter()
            .zip(&x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst:e}");
    }
}
