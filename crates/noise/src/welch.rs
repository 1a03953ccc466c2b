//! Welch's averaged, windowed periodogram (density scaling, one-sided).
//!
//! `psd[k] = 2 / (fs sum w^2) * avg_segments |sum_n w_n x_n e^{-2 pi j k n / L}|^2`
//! (the factor 2 omitted at DC and, for even `L`, at Nyquist), as
//! `scipy.signal.welch(..., scaling='density')`. Segments start every
//! `L - overlap` samples; trailing samples that do not fill a segment are
//! dropped, as scipy does.
//!
//! Confidence: each bin's estimate is treated as `psd chi2(nu) / nu` with
//! the equivalent degrees of freedom of `K` overlapped windowed segments
//! ([`overlapped_dof`]: Welch 1967, exact window autocorrelation at the
//! actual shift; Hann at 50 % gives `nu = 1.89 K`), halved at DC and
//! Nyquist (real-valued bins), times `(ln 2)^2` for median averaging.
//! Leakage: bins below [`Window::min_bin`] are flagged `valid = false`;
//! for steep spectra see also [`Window::min_bin_for_slope`].

use std::sync::Arc;

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use crate::error::NoiseError;
use crate::stats::chi2_interval_factors;
use crate::window::Window;

/// Per-segment trend removal before windowing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Detrend {
    /// Use the segment as it is.
    None,
    /// Subtract the segment mean (scipy `'constant'`).
    Mean,
    /// Subtract the least-squares straight line (scipy `'linear'`).
    Linear,
}

/// How the segment periodograms are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Average {
    /// Arithmetic mean.
    Mean,
    /// Median divided by the bias of the median of `K` chi-square(2)
    /// variables, `sum_{i=1}^{K} (-1)^{i+1} / i` over odd `K` terms (scipy's
    /// `_median_bias`). Robust to glitches; fewer degrees of freedom.
    Median,
}

/// Parameters of a Welch estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WelchConfig {
    /// Window applied to every segment.
    pub window: Window,
    /// Segment (and FFT) length `L`, samples.
    pub segment_len: usize,
    /// Samples shared by consecutive segments, `< segment_len`.
    pub overlap_len: usize,
    /// Per-segment detrending.
    pub detrend: Detrend,
    /// Segment averaging.
    pub average: Average,
}

impl WelchConfig {
    /// Segments of `segment_len` with the window's recommended overlap,
    /// mean detrend and mean averaging.
    pub fn new(window: Window, segment_len: usize) -> Self {
        let overlap_len = (window.recommended_overlap() * segment_len as f64).round() as usize;
        Self {
            window,
            segment_len,
            overlap_len,
            detrend: Detrend::Mean,
            average: Average::Mean,
        }
    }
}

/// A one-sided spectral estimate on a frequency grid, with per-bin degrees
/// of freedom and leakage flags.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// Frequencies, Hz.
    pub freq_hz: Vec<f64>,
    /// One-sided PSD, signal unit^2 / Hz.
    pub psd: Vec<f64>,
    /// Equivalent degrees of freedom of each bin's estimate.
    pub dof: Vec<f64>,
    /// `false` for bins biased by window leakage (below the window's
    /// minimum bin) or at DC.
    pub valid: Vec<bool>,
    /// Number of averaged segments.
    pub segments: usize,
}

impl Spectrum {
    /// One-sided ASD, signal unit / sqrt(Hz).
    pub fn asd(&self) -> Vec<f64> {
        self.psd.iter().map(|p| p.sqrt()).collect()
    }

    /// Per-bin two-sided confidence interval `(lo, hi)` for the true PSD at
    /// probability `level` (e.g. 0.99), from `dof psd_hat / psd ~ chi2(dof)`.
    ///
    /// # Panics
    /// Unless `0 < level < 1`.
    pub fn confidence_interval(&self, level: f64) -> (Vec<f64>, Vec<f64>) {
        let mut lo = Vec::with_capacity(self.psd.len());
        let mut hi = Vec::with_capacity(self.psd.len());
        let mut cache: Option<(f64, (f64, f64))> = None;
        for (p, &nu) in self.psd.iter().zip(&self.dof) {
            let (fl, fh) = match cache {
                Some((c, f)) if c == nu => f,
                _ => {
                    let f = chi2_interval_factors(level, nu);
                    cache = Some((nu, f));
                    f
                }
            };
            lo.push(fl * p);
            hi.push(fh * p);
        }
        (lo, hi)
    }
}

/// Equivalent degrees of freedom of the mean of `k` overlapped windowed
/// periodograms with segment shift `shift` (Welch 1967; Percival and Walden
/// 1993 eq. 292b): `2 k / (1 + 2 sum_{m=1}^{k-1} (1 - m/k) rho(m shift)^2)`,
/// `rho(s) = sum_n w_n w_{n+s} / sum_n w_n^2`.
pub fn overlapped_dof(window: &[f64], k: usize, shift: usize) -> f64 {
    let l = window.len();
    let energy: f64 = window.iter().map(|w| w * w).sum();
    let mut denom = 1.0;
    for m in 1..k {
        let s = m * shift;
        if s >= l {
            break;
        }
        let rho: f64 = window[..l - s]
            .iter()
            .zip(&window[s..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / energy;
        denom += 2.0 * (1.0 - m as f64 / k as f64) * rho * rho;
    }
    2.0 * k as f64 / denom
}

/// Bias of the median of `k` chi-square(2) variables relative to their
/// mean: `1 + sum_{i=1}^{(k-1)/2} (1/(2i+1) - 1/(2i))`.
pub fn median_bias(k: usize) -> f64 {
    let m = (k.saturating_sub(1)) / 2;
    1.0 + (1..=m)
        .map(|i| 1.0 / (2 * i + 1) as f64 - 1.0 / (2 * i) as f64)
        .sum::<f64>()
}

/// Removes the trend of `seg` in place, as [`Welch`] does to each segment
/// (none, its mean, or its least-squares line).
pub fn detrend_in_place(seg: &mut [f64], detrend: Detrend) {
    let n = seg.len() as f64;
    match detrend {
        Detrend::None => {}
        Detrend::Mean => {
            let m = seg.iter().sum::<f64>() / n;
            seg.iter_mut().for_each(|v| *v -= m);
        }
        Detrend::Linear => {
            let tm = 0.5 * (n - 1.0);
            let xm = seg.iter().sum::<f64>() / n;
            let (mut sxt, mut stt) = (0.0, 0.0);
            for (i, v) in seg.iter().enumerate() {
                let t = i as f64 - tm;
                sxt += t * (v - xm);
                stt += t * t;
            }
            let slope = sxt / stt;
            for (i, v) in seg.iter_mut().enumerate() {
                *v -= xm + slope * (i as f64 - tm);
            }
        }
    }
}

/// A planned Welch estimator: window and FFT are built once and reused.
pub struct Welch {
    config: WelchConfig,
    fs_hz: f64,
    window: Vec<f64>,
    /// Density scale `1 / (fs sum w^2)`.
    scale: f64,
    fft: Arc<dyn Fft<f64>>,
}

impl std::fmt::Debug for Welch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Welch")
            .field("config", &self.config)
            .field("fs_hz", &self.fs_hz)
            .finish()
    }
}

impl Welch {
    /// Plan an estimator for `config` at sample rate `fs_hz`.
    pub fn new(config: WelchConfig, fs_hz: f64) -> Result<Self, NoiseError> {
        let fs_hz = crate::error::positive("fs_hz", fs_hz)?;
        if config.segment_len < 2 {
            return Err(NoiseError::BadLength {
                name: "segment_len",
                value: config.segment_len,
                expected: ">= 2".into(),
            });
        }
        if config.overlap_len >= config.segment_len {
            return Err(NoiseError::BadLength {
                name: "overlap_len",
                value: config.overlap_len,
                expected: format!("< segment_len = {}", config.segment_len),
            });
        }
        let window = config.window.coefficients(config.segment_len);
        let energy: f64 = window.iter().map(|w| w * w).sum();
        let scale = 1.0 / (fs_hz * energy);
        let fft = FftPlanner::new().plan_fft_forward(config.segment_len);
        Ok(Self {
            config,
            fs_hz,
            window,
            scale,
            fft,
        })
    }

    /// The sample rate, Hz.
    pub fn fs_hz(&self) -> f64 {
        self.fs_hz
    }

    /// Samples between consecutive segment starts, `L - overlap`.
    pub fn shift(&self) -> usize {
        self.config.segment_len - self.config.overlap_len
    }

    /// FFT buffer and scratch for [`Welch::periodogram_each`].
    pub(crate) fn buffers(&self) -> (Vec<Complex64>, Vec<Complex64>) {
        (
            vec![Complex64::new(0.0, 0.0); self.config.segment_len],
            vec![Complex64::new(0.0, 0.0); self.fft.get_inplace_scratch_len()],
        )
    }

    /// The one-sided, density-scaled periodogram of one segment `seg`
    /// (detrended in place first), handed bin by bin to `each(bin, psd)`.
    pub(crate) fn periodogram_each(
        &self,
        seg: &mut [f64],
        buf: &mut [Complex64],
        scratch: &mut [Complex64],
        mut each: impl FnMut(usize, f64),
    ) {
        let l = self.config.segment_len;
        let nb = l / 2 + 1;
        detrend_in_place(seg, self.config.detrend);
        for ((b, v), w) in buf.iter_mut().zip(&*seg).zip(&self.window) {
            *b = Complex64::new(v * w, 0.0);
        }
        self.fft.process_with_scratch(buf, scratch);
        for (i, b) in buf[..nb].iter().enumerate() {
            let one_sided = if i == 0 || (l.is_multiple_of(2) && i == l / 2) {
                1.0
            } else {
                2.0
            };
            each(i, b.norm_sqr() * self.scale * one_sided);
        }
    }

    /// The [`Spectrum`] of the per-bin `psd` averaged over `k` segments:
    /// its frequencies, degrees of freedom and leakage flags.
    pub(crate) fn spectrum_of(&self, psd: Vec<f64>, k: usize) -> Spectrum {
        let l = self.config.segment_len;
        let nb = l / 2 + 1;
        // DOF: mean of k overlapped segments; a median keeps (ln 2)^2 of it
        // (asymptotic variance of the sample median of exponentials,
        // 1 / (k (ln 2)^2) relative, against 1 / k for the mean). DC and
        // Nyquist are real-valued: half the degrees of freedom.
        let mut nu = overlapped_dof(&self.window, k, self.shift());
        if self.config.average == Average::Median {
            nu *= std::f64::consts::LN_2.powi(2);
        }
        let min_bin = self.config.window.min_bin();
        let dof = (0..nb)
            .map(|i| {
                if i == 0 || (l.is_multiple_of(2) && i == l / 2) {
                    0.5 * nu
                } else {
                    nu
                }
            })
            .collect();
        let valid = (0..nb).map(|i| i >= min_bin).collect();
        Spectrum {
            freq_hz: self.freq_hz(),
            psd,
            dof,
            valid,
            segments: k,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &WelchConfig {
        &self.config
    }

    /// Frequency grid `k fs / L`, `k = 0 ..= L/2`.
    pub fn freq_hz(&self) -> Vec<f64> {
        let l = self.config.segment_len;
        (0..=l / 2)
            .map(|k| k as f64 * self.fs_hz / l as f64)
            .collect()
    }

    /// Estimate the one-sided PSD of `x` (at least one full segment).
    pub fn estimate(&self, x: &[f64]) -> Result<Spectrum, NoiseError> {
        let l = self.config.segment_len;
        if x.len() < l {
            return Err(NoiseError::BadLength {
                name: "series length",
                value: x.len(),
                expected: format!(">= segment_len = {l}"),
            });
        }
        let step = self.shift();
        let k = (x.len() - l) / step + 1;
        let nb = l / 2 + 1;
        let median = self.config.average == Average::Median;
        let mut all = if median {
            vec![0.0; k * nb]
        } else {
            Vec::new()
        };
        let mut acc = vec![0.0; nb];
        let mut seg = vec![0.0; l];
        let (mut buf, mut scratch) = self.buffers();
        for s in 0..k {
            seg.copy_from_slice(&x[s * step..s * step + l]);
            self.periodogram_each(&mut seg, &mut buf, &mut scratch, |i, p| {
                if median {
                    all[i * k + s] = p;
                } else {
                    acc[i] += p;
                }
            });
        }
        let psd: Vec<f64> = if median {
            let bias = median_bias(k);
            all.chunks_mut(k)
                .map(|col| {
                    col.sort_by(f64::total_cmp);
                    let m = if k % 2 == 1 {
                        col[k / 2]
                    } else {
                        0.5 * (col[k / 2 - 1] + col[k / 2])
                    };
                    m / bias
                })
                .collect()
        } else {
            acc.iter().map(|a| a / k as f64).collect()
        };
        Ok(self.spectrum_of(psd, k))
    }
}
