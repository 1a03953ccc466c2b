//! Spectral windows and their leakage properties.

use std::f64::consts::TAU;

/// A window for Welch and LPSD estimates. Coefficients are DFT-even
/// ("periodic", as `scipy.signal.get_window` returns for spectral analysis).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Window {
    /// `0.5 - 0.5 cos(2 pi n / N)`: first sidelobe -31.5 dB, falling
    /// 18 dB/octave, main lobe +/- 2 bins.
    Hann,
    /// Four-term Blackman-Harris (Harris 1978, "-92 dB"): sidelobes below
    /// -92 dB, main lobe +/- 4 bins.
    BlackmanHarris92,
}

impl Window {
    /// Coefficients for a segment of `len` samples.
    pub fn coefficients(self, len: usize) -> Vec<f64> {
        let n = len as f64;
        (0..len)
            .map(|i| {
                let x = TAU * i as f64 / n;
                match self {
                    Window::Hann => 0.5 - 0.5 * x.cos(),
                    Window::BlackmanHarris92 => {
                        0.35875 - 0.48829 * x.cos() + 0.14128 * (2.0 * x).cos()
                            - 0.01168 * (3.0 * x).cos()
                    }
                }
            })
            .collect()
    }

    /// Lowest frequency bin (in units of `fs / segment_len`) whose estimate
    /// is not dominated by leakage from a steep red spectrum.
    ///
    /// Hann: 4. The main lobe spans +/- 2 bins, so bins 0..=2 see DC power
    /// directly; from bin 4 the sidelobe envelope is below about -57 dB,
    /// which keeps the leakage of an `f^-4` PSD (36 dB higher at half a bin
    /// than at bin 4) to about 1 %. Blackman-Harris-92: 8, twice its
    /// +/- 4-bin main lobe; beyond it the -92 dB sidelobes make sidelobe
    /// leakage negligible for any spectrum simulated here. Main-lobe
    /// curvature bias is separate: see [`Window::min_bin_for_slope`].
    pub fn min_bin(self) -> usize {
        match self {
            Window::Hann => 4,
            Window::BlackmanHarris92 => 8,
        }
    }

    /// Overlap fraction that makes overlapped segments nearly independent
    /// while using the data well (Heinzel, Rudiger and Schilling 2002):
    /// 50 % for Hann, 66.1 % for Blackman-Harris-92.
    pub fn recommended_overlap(self) -> f64 {
        match self {
            Window::Hann => 0.5,
            Window::BlackmanHarris92 => 0.661,
        }
    }

    /// Second moment of the normalised spectral window `|W|^2`, in bins^2
    /// (Hann: 1/3). Computed from the continuous-window identity
    /// `int f^2 |W|^2 / int |W|^2 = int w'^2 / (4 pi^2 int w^2)`.
    pub fn spectral_second_moment_bins2(self) -> f64 {
        match self {
            // w = sum_k c_k cos(2 pi k t): int w'^2 = sum (2 pi k c_k)^2 / 2,
            // int w^2 = c_0^2 + sum c_k^2 / 2 (t in [0, 1)).
            Window::Hann => second_moment(&[0.5, 0.5]),
            Window::BlackmanHarris92 => second_moment(&[0.35875, 0.48829, 0.14128, 0.01168]),
        }
    }

    /// Lowest bin at which the main-lobe curvature bias of a local power
    /// law `psd ~ f^-beta` stays below `max_bias` (fractional), never below
    /// [`Window::min_bin`].
    ///
    /// Second-order expansion of the window convolution:
    /// `bias = psd''/psd * sigma^2 / 2 = beta (beta + 1) sigma^2 / (2 k^2)`
    /// with `sigma^2` = [`Window::spectral_second_moment_bins2`].
    pub fn min_bin_for_slope(self, beta: f64, max_bias: f64) -> usize {
        let s2 = self.spectral_second_moment_bins2();
        let k = (beta * (beta + 1.0) * s2 / (2.0 * max_bias)).sqrt().ceil();
        (k as usize).max(self.min_bin())
    }
}

fn second_moment(c: &[f64]) -> f64 {
    let num: f64 = c
        .iter()
        .enumerate()
        .map(|(k, ck)| (TAU * k as f64 * ck).powi(2) / 2.0)
        .sum();
    let den: f64 = c[0] * c[0] + c[1..].iter().map(|ck| ck * ck / 2.0).sum::<f64>();
    num / (TAU * TAU * den)
}
