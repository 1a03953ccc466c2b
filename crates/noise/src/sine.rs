//! Amplitude and phase of a sinusoid at a known frequency.
//!
//! Least squares on `x[n] ~ a cos(w t_n) + b sin(w t_n) (+ c)`,
//! `t_n = n / fs`, `w = 2 pi freq`. With `A = hypot(a, b)` and
//! `phi = atan2(-b, a)`, the fit is `A cos(w t + phi) (+ c)`;
//! [`fit_sinusoid_with_quadratic_trend`] fits a quadratic trend in place of
//! the constant.

use crate::error::{positive, NoiseError};

/// The result of [`fit_sinusoid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineFit {
    /// Coefficient of `cos(w t)`.
    pub cos_coeff: f64,
    /// Coefficient of `sin(w t)`.
    pub sin_coeff: f64,
    /// Fitted constant (0 when the mean is not removed).
    pub offset: f64,
    /// Amplitude `hypot(cos_coeff, sin_coeff)`.
    pub amplitude: f64,
    /// Phase `phi` of `amplitude cos(w t + phi)`, rad.
    pub phase_rad: f64,
}

/// The sample rate and line frequency of a fit: both positive, the line
/// below the Nyquist frequency.
fn fit_rates(fs_hz: f64, freq_hz: f64) -> Result<(f64, f64), NoiseError> {
    let fs_hz = positive("fs_hz", fs_hz)?;
    let freq_hz = positive("freq_hz", freq_hz)?;
    if freq_hz >= 0.5 * fs_hz {
        return Err(NoiseError::AboveNyquist {
            name: "freq_hz",
            value_hz: freq_hz,
            nyquist_hz: 0.5 * fs_hz,
        });
    }
    Ok((fs_hz, freq_hz))
}

/// Fit a sinusoid of frequency `freq_hz` to `x` sampled at `fs_hz`
/// (first sample at `t = 0`), optionally with a constant offset.
pub fn fit_sinusoid(
    x: &[f64],
    fs_hz: f64,
    freq_hz: f64,
    remove_mean: bool,
) -> Result<SineFit, NoiseError> {
    let (fs_hz, freq_hz) = fit_rates(fs_hz, freq_hz)?;
    if x.len() < 3 {
        return Err(NoiseError::BadLength {
            name: "series length",
            value: x.len(),
            expected: ">= 3".into(),
        });
    }
    let dphi = std::f64::consts::TAU * freq_hz / fs_hz;
    // Normal equations of the 2- or 3-column design matrix.
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    for (i, &v) in x.iter().enumerate() {
        let (s, c) = (dphi * i as f64).sin_cos();
        let row = nalgebra::Vector3::new(c, s, if remove_mean { 1.0 } else { 0.0 });
        m += row * row.transpose();
        r += row * v;
    }
    if !remove_mean {
        m[(2, 2)] = 1.0;
    }
    let sol = m.lu().solve(&r).ok_or(NoiseError::BadLength {
        name: "series length",
        value: x.len(),
        expected: "enough samples to separate cos and sin".into(),
    })?;
    let (a, b) = (sol[0], sol[1]);
    Ok(SineFit {
        cos_coeff: a,
        sin_coeff: b,
        offset: if remove_mean { sol[2] } else { 0.0 },
        amplitude: a.hypot(b),
        phase_rad: (-b).atan2(a),
    })
}

/// The result of [`fit_sinusoid_with_quadratic_trend`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineTrendFit {
    /// Coefficient of `cos(w t)`.
    pub cos_coeff: f64,
    /// Coefficient of `sin(w t)`.
    pub sin_coeff: f64,
    /// Amplitude `hypot(cos_coeff, sin_coeff)`.
    pub amplitude: f64,
    /// Phase `phi` of `amplitude cos(w t + phi)`, rad.
    pub phase_rad: f64,
    /// Coefficients of `1, u, u^2`, `u` the time scaled to `[-1, 1]` over
    /// the series.
    pub trend: [f64; 3],
}

/// Fit a sinusoid of frequency `freq_hz` to `x` sampled at `fs_hz` (first
/// sample at `t = 0`) together with a quadratic trend, by least squares:
/// `x[n] ~ a cos(w t_n) + b sin(w t_n) + c0 + c1 u_n + c2 u_n^2`, `u_n`
/// from -1 at the first sample to 1 at the last. The trend absorbs red
/// noise drifting over a run of a few periods, which would otherwise leak
/// onto the line. At least five samples.
pub fn fit_sinusoid_with_quadratic_trend(
    x: &[f64],
    fs_hz: f64,
    freq_hz: f64,
) -> Result<SineTrendFit, NoiseError> {
    let (fs_hz, freq_hz) = fit_rates(fs_hz, freq_hz)?;
    let n = x.len();
    if n < 5 {
        return Err(NoiseError::BadLength {
            name: "series length",
            value: n,
            expected: ">= 5".into(),
        });
    }
    let w = std::f64::consts::TAU * freq_hz / fs_hz;
    let half = (n as f64 - 1.0) / 2.0;
    let basis = |i: usize| {
        let u = (i as f64 - half) / half.max(1.0);
        let (sn, cs) = (w * i as f64).sin_cos();
        nalgebra::Vector5::new(cs, sn, 1.0, u, u * u)
    };
    let mut normal = nalgebra::Matrix5::<f64>::zeros();
    let mut rhs = nalgebra::Vector5::<f64>::zeros();
    for (i, v) in x.iter().enumerate() {
        let b = basis(i);
        normal += b * b.transpose();
        rhs += b * *v;
    }
    let c = normal.lu().solve(&rhs).ok_or(NoiseError::BadLength {
        name: "series length",
        value: n,
        expected: "enough samples to separate the sine from the trend".into(),
    })?;
    Ok(SineTrendFit {
        cos_coeff: c[0],
        sin_coeff: c[1],
        amplitude: c[0].hypot(c[1]),
        phase_rad: (-c[1]).atan2(c[0]),
        trend: [c[2], c[3], c[4]],
    })
}
