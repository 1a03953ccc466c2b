//! LPSD: spectral density on a logarithmic frequency axis (Trobs and
//! Heinzel 2006, Measurement 39, 120), the estimator behind LTPDA's `lpsd`.
//!
//! Each frequency `f_j` gets its own segment length `L_j`, chosen so the
//! resolution `r_j = fs / L_j` follows the log spacing where possible while
//! keeping at least `Kdes` averages at the low end (resolution not below
//! `r_lim = fs/N (1 + xi (Kdes - 1))`, geometric-mean blend in between), at
//! least `bmin` bins above DC (leakage) and at least `Lmin` samples. The
//! estimate is a single-bin windowed DFT at the non-integer bin
//! `b_j = f_j / r_j` of `K_j` evenly spread, overlapped, detrended segments:
//! `psd_j = 2 / (fs sum w^2) mean_k |sum_n w_n x_n e^{-2 pi j b_j n / L_j}|^2`.
//!
//! Plan (per frequency, starting at `f_0 = bmin fs / N`, stepping
//! `f_{j+1} = f_j + r_j` up to Nyquist), with `g = (N/2)^(1/Jdes) - 1`:
//! `r = f g`; if `r <= r_lim`, `r = sqrt(r r_lim)`; `r >= fs/N`; `b = f/r >= bmin`;
//! `L = round(fs / r)` clamped to `[Lmin, N]`;
//! `K = round((N - L) / (xi L) + 1)` with `xi = 1 - overlap`; `K = 1 => L = N`.

use crate::error::NoiseError;
use crate::stats::chi2_interval_factors;
use crate::welch::{overlapped_dof, Detrend};
use crate::window::Window;

/// Parameters of an LPSD estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LpsdConfig {
    /// Window applied to every segment.
    pub window: Window,
    /// Nominal overlap fraction `0 <= overlap < 1`.
    pub overlap: f64,
    /// Desired number of frequencies `Jdes`.
    pub jdes: usize,
    /// Desired number of averages `Kdes` at the low end.
    pub kdes: usize,
    /// Minimum segment length `Lmin`, samples.
    pub lmin: usize,
    /// Minimum bin number `bmin` (leakage guard), >= 1.
    pub bmin: f64,
    /// Per-segment detrending.
    pub detrend: Detrend,
}

impl LpsdConfig {
    /// Defaults: the window's recommended overlap and minimum bin,
    /// `Jdes = 1000`, `Kdes = 100`, `Lmin = 1`, mean detrend.
    pub fn new(window: Window) -> Self {
        Self {
            window,
            overlap: window.recommended_overlap(),
            jdes: 1000,
            kdes: 100,
            lmin: 1,
            bmin: window.min_bin() as f64,
            detrend: Detrend::Mean,
        }
    }
}

/// One planned frequency of an LPSD estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LpsdBin {
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// Resolution `fs / L`, Hz.
    pub resolution_hz: f64,
    /// Bin number `f / resolution` (non-integer).
    pub bin: f64,
    /// Segment length, samples.
    pub segment_len: usize,
    /// Number of averaged segments.
    pub segments: usize,
}

/// An LPSD estimate: the plan, the PSD and per-frequency degrees of freedom.
#[derive(Debug, Clone, PartialEq)]
pub struct LpsdSpectrum {
    /// Planned frequencies.
    pub bins: Vec<LpsdBin>,
    /// Frequencies, Hz (copy of `bins[j].freq_hz`).
    pub freq_hz: Vec<f64>,
    /// One-sided PSD, signal unit^2 / Hz.
    pub psd: Vec<f64>,
    /// Equivalent degrees of freedom per frequency (overlap-corrected).
    pub dof: Vec<f64>,
}

impl LpsdSpectrum {
    /// One-sided ASD.
    pub fn asd(&self) -> Vec<f64> {
        self.psd.iter().map(|p| p.sqrt()).collect()
    }
    /// Per-frequency confidence interval `(lo, hi)` for the true PSD at
    /// probability `level`.
    pub fn confidence_interval(&self, level: f64) -> (Vec<f64>, Vec<f64>) {
        self.psd
            .iter()
            .zip(&self.dof)
            .map(|(p, &nu)| {
                let (a, b) = chi2_interval_factors(level, nu);
                (a * p, b * p)
            })
            .unzip()
    }
    /// Per-frequency relative variance of the estimate, `2 / dof`.
    pub fn relative_variance(&self) -> Vec<f64> {
        self.dof.iter().map(|nu| 2.0 / nu).collect()
    }
}

fn validate(n: usize, fs_hz: f64, cfg: &LpsdConfig) -> Result<(), NoiseError> {
    crate::error::positive("fs_hz", fs_hz)?;
    if !(0.0..1.0).contains(&cfg.overlap) {
        return Err(NoiseError::OutOfRange {
            name: "overlap",
            value: cfg.overlap,
            expected: "0 <= overlap < 1",
        });
    }
    if !(cfg.bmin.is_finite() && cfg.bmin >= 1.0) {
        return Err(NoiseError::OutOfRange {
            name: "bmin",
            value: cfg.bmin,
            expected: ">= 1",
        });
    }
    for (name, value) in [("jdes", cfg.jdes), ("kdes", cfg.kdes), ("lmin", cfg.lmin)] {
        if value == 0 {
            return Err(NoiseError::BadLength {
                name,
                value,
                expected: ">= 1".into(),
            });
        }
    }
    let need = (4.0 * cfg.bmin).ceil() as usize;
    if n < need.max(cfg.lmin) {
        return Err(NoiseError::BadLength {
            name: "series length",
            value: n,
            expected: format!(">= max(4 bmin, Lmin) = {}", need.max(cfg.lmin)),
        });
    }
    Ok(())
}

/// The LPSD frequency plan for `n` samples at `fs_hz`.
pub fn lpsd_plan(n: usize, fs_hz: f64, cfg: &LpsdConfig) -> Result<Vec<LpsdBin>, NoiseError> {
    validate(n, fs_hz, cfg)?;
    let nf = n as f64;
    let xi = 1.0 - cfg.overlap;
    let fmin = fs_hz / nf * cfg.bmin;
    let fmax = 0.5 * fs_hz;
    let res_min = fs_hz / nf;
    let res_lim = res_min * (1.0 + xi * (cfg.kdes as f64 - 1.0));
    let g = (0.5 * nf).powf(1.0 / cfg.jdes as f64) - 1.0;
    let mut out = Vec::new();
    let mut f = fmin;
    while f < fmax {
        let mut r = f * g;
        if r <= res_lim {
            r = (r * res_lim).sqrt();
        }
        r = r.max(res_min);
        if f / r < cfg.bmin {
            r = f / cfg.bmin;
        }
        let mut l = ((fs_hz / r).round() as usize).clamp(cfg.lmin.max(1), n);
        let mut k = (((nf - l as f64) / (xi * l as f64)) + 1.0).round().max(1.0) as usize;
        if k == 1 {
            l = n;
        }
        if l == n {
            k = 1;
        }
        let r = fs_hz / l as f64;
        out.push(LpsdBin {
            freq_hz: f,
            resolution_hz: r,
            bin: f / r,
            segment_len: l,
            segments: k,
        });
        f += r;
    }
    Ok(out)
}

/// LPSD of `x` sampled at `fs_hz`.
pub fn lpsd(x: &[f64], fs_hz: f64, cfg: &LpsdConfig) -> Result<LpsdSpectrum, NoiseError> {
    let plan = lpsd_plan(x.len(), fs_hz, cfg)?;
    let n = x.len();
    let mut psd = Vec::with_capacity(plan.len());
    let mut dof = Vec::with_capacity(plan.len());
    let mut kre = Vec::new();
    let mut kim = Vec::new();
    let mut ramp = Vec::new();
    let mut cached_len = 0;
    let mut window = Vec::new();
    for bin in &plan {
        let l = bin.segment_len;
        if l != cached_len {
            window = cfg.window.coefficients(l);
            cached_len = l;
        }
        // Kernel w_n e^{-2 pi j b n / L}: phasor recurrence re-anchored
        // with an exact sin/cos every 256 samples (error ~256 eps).
        kre.resize(l, 0.0);
        kim.resize(l, 0.0);
        let dphi = -std::f64::consts::TAU * bin.bin / l as f64;
        let (ds, dc) = dphi.sin_cos();
        let (mut c, mut s) = (1.0, 0.0);
        for i in 0..l {
            if i % 256 == 0 {
                let (si, ci) = (dphi * i as f64).sin_cos();
                c = ci;
                s = si;
            }
            kre[i] = window[i] * c;
            kim[i] = window[i] * s;
            let cn = c * dc - s * ds;
            s = s * dc + c * ds;
            c = cn;
        }
        // Sums of the kernel (for mean removal) and of n * kernel (linear).
        let tm = 0.5 * (l as f64 - 1.0);
        let (mut k0r, mut k0i, mut k1r, mut k1i) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..l {
            let t = i as f64 - tm;
            k0r += kre[i];
            k0i += kim[i];
            k1r += t * kre[i];
            k1i += t * kim[i];
        }
        let stt = (l as f64) * ((l as f64).powi(2) - 1.0) / 12.0;
        ramp.clear();
        ramp.extend((0..l).map(|i| i as f64 - tm));
        let k = bin.segments;
        let shift = if k > 1 {
            (n - l) as f64 / (k - 1) as f64
        } else {
            0.0
        };
        let mut acc = 0.0;
        for seg in 0..k {
            let start = (seg as f64 * shift).round() as usize;
            let xs = &x[start..start + l];
            let (mut re, mut im, sx, stx) = segment_sums(xs, &kre, &kim, &ramp);
            let mean = sx / l as f64;
            match cfg.detrend {
                Detrend::None => {}
                Detrend::Mean => {
                    re -= mean * k0r;
                    im -= mean * k0i;
                }
                Detrend::Linear => {
                    let slope = if l > 1 { stx / stt } else { 0.0 };
                    re -= mean * k0r + slope * k1r;
                    im -= mean * k0i + slope * k1i;
                }
            }
            acc += re * re + im * im;
        }
        let energy: f64 = window.iter().map(|w| w * w).sum();
        psd.push(2.0 * acc / (k as f64 * fs_hz * energy));
        let shift_samples = shift.round().max(1.0) as usize;
        dof.push(if k > 1 {
            overlapped_dof(&window, k, shift_samples)
        } else {
            2.0
        });
    }
    let freq_hz = plan.iter().map(|b| b.freq_hz).collect();
    Ok(LpsdSpectrum {
        bins: plan,
        freq_hz,
        psd,
        dof,
    })
}

/// `(sum x k_re, sum x k_im, sum x, sum ramp x)` over one segment, with
/// four independent partial sums per quantity so the loop is not bound by
/// the latency of one floating-point add chain.
#[inline]
fn segment_sums(x: &[f64], kre: &[f64], kim: &[f64], ramp: &[f64]) -> (f64, f64, f64, f64) {
    let mut acc = [[0.0f64; 4]; 4];
    let n4 = x.len() / 4 * 4;
    for (((xc, ac), bc), tc) in x[..n4]
        .chunks_exact(4)
        .zip(kre[..n4].chunks_exact(4))
        .zip(kim[..n4].chunks_exact(4))
        .zip(ramp[..n4].chunks_exact(4))
    {
        for j in 0..4 {
            acc[0][j] += xc[j] * ac[j];
            acc[1][j] += xc[j] * bc[j];
            acc[2][j] += xc[j];
            acc[3][j] += xc[j] * tc[j];
        }
    }
    let mut out = [0.0; 4];
    for (o, a) in out.iter_mut().zip(&acc) {
        *o = (a[0] + a[1]) + (a[2] + a[3]);
    }
    for i in n4..x.len() {
        out[0] += x[i] * kre[i];
        out[1] += x[i] * kim[i];
        out[2] += x[i];
        out[3] += x[i] * ramp[i];
    }
    (out[0], out[1], out[2], out[3])
}
