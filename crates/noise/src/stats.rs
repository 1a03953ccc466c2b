//! Small statistics kit: medians, chi-square quantiles and percentile bands.

use crate::error::NoiseError;

/// The median of `values`: the middle one, or the mean of the two middle
/// ones for an even count; NaN for none. Sorted in IEEE total order, so
/// NaNs sort last (to the top).
pub fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, n = 9; ~1e-15 relative).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (std::f64::consts::TAU).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma `P(a, x)`: series for `x < a + 1`,
/// Lentz continued fraction for the complement otherwise.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let lead = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..100_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() + lead).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..100_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        1.0 - (h.ln() + lead).exp()
    }
}

/// Cumulative distribution of chi-square with `nu` degrees of freedom.
pub fn chi2_cdf(x: f64, nu: f64) -> f64 {
    gamma_p(0.5 * nu, 0.5 * x)
}

/// The `p`-quantile of chi-square with `nu` (real, > 0) degrees of freedom,
/// by bisection on the CDF (relative accuracy ~1e-13).
///
/// # Panics
/// Unless `0 < p < 1` and `nu > 0`.
pub fn chi2_quantile(p: f64, nu: f64) -> f64 {
    assert!(
        p > 0.0 && p < 1.0 && nu > 0.0,
        "chi2_quantile: p in (0,1), nu > 0"
    );
    let mut lo = 0.0;
    let mut hi = nu.max(1.0);
    while chi2_cdf(hi, nu) < p {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if chi2_cdf(mid, nu) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Factors `(lo, hi)` such that a spectral estimate `psd_hat` with `nu`
/// equivalent degrees of freedom brackets the true PSD in
/// `[lo * psd_hat, hi * psd_hat]` with probability `level`
/// (`nu psd_hat / psd ~ chi2(nu)`).
pub fn chi2_interval_factors(level: f64, nu: f64) -> (f64, f64) {
    let alpha = 1.0 - level;
    (
        nu / chi2_quantile(1.0 - 0.5 * alpha, nu),
        nu / chi2_quantile(0.5 * alpha, nu),
    )
}

/// Per-bin `p`-th percentile (0..=100) across `spectra`, all on one grid.
///
/// Interpolation rule: linear between closest ranks, rank
/// `h = (R - 1) p / 100` on the sorted values (numpy's default "linear",
/// Hyndman and Fan type 7), so p = 0 and p = 100 are the min and max.
pub fn percentile_band<S: AsRef<[f64]>>(spectra: &[S], p: f64) -> Result<Vec<f64>, NoiseError> {
    if !(0.0..=100.0).contains(&p) {
        return Err(NoiseError::OutOfRange {
            name: "percentile",
            value: p,
            expected: "0..=100",
        });
    }
    let r = spectra.len();
    if r == 0 {
        return Err(NoiseError::BadLength {
            name: "spectra",
            value: 0,
            expected: "at least one spectrum".into(),
        });
    }
    let bins = spectra[0].as_ref().len();
    if let Some(bad) = spectra.iter().find(|s| s.as_ref().len() != bins) {
        return Err(NoiseError::BadLength {
            name: "spectrum length",
            value: bad.as_ref().len(),
            expected: format!("{bins} (same grid for every realisation)"),
        });
    }
    let h = (r - 1) as f64 * p / 100.0;
    let (k, frac) = (h.floor() as usize, h - h.floor());
    let mut column = vec![0.0; r];
    Ok((0..bins)
        .map(|b| {
            for (c, s) in column.iter_mut().zip(spectra) {
                *c = s.as_ref()[b];
            }
            column.sort_by(f64::total_cmp);
            let lo = column[k];
            if frac > 0.0 && k + 1 < r {
                lo + frac * (column[k + 1] - lo)
            } else {
                lo
            }
        })
        .collect())
}

/// Digamma `psi(x)` for `x > 0` (recurrence to `x >= 10`, then the
/// asymptotic series; ~1e-12 absolute). `E[ln(chi2_nu / nu)] =
/// psi(nu/2) - ln(nu/2)` is the log-bias of a spectral estimate.
pub fn digamma(mut x: f64) -> f64 {
    let mut acc = 0.0;
    while x < 10.0 {
        acc -= 1.0 / x;
        x += 1.0;
    }
    let x2 = 1.0 / (x * x);
    acc + x.ln()
        - 0.5 / x
        - x2 * (1.0 / 12.0
            - x2 * (1.0 / 120.0 - x2 * (1.0 / 252.0 - x2 * (1.0 / 240.0 - x2 / 132.0))))
}
