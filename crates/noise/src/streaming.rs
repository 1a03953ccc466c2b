//! Estimates updated one sample at a time, keeping no series: a Welch PSD
//! ([`StreamingWelch`]) and lock-in line amplitudes ([`LockIn`]).
//!
//! Both take a frame per time step (one sample of every channel), so a
//! batched simulation can feed its outputs as they are produced; memory is
//! one segment per channel (Welch) and two sums per channel and line
//! (lock-in), whatever the run length.

use rustfft::num_complex::Complex64;

use crate::error::NoiseError;
use crate::welch::{Average, Spectrum, Welch, WelchConfig};

/// Welch's mean-averaged periodogram of one or many channels, fed a frame
/// at a time: a ring of the last segment per channel and the running sum
/// of segment periodograms. A segment is taken every `L - overlap` samples
/// once `L` have arrived, so after `n` samples the estimate covers exactly
/// the segments [`Welch::estimate`] takes from those `n` samples, and
/// equals it bit for bit (the same per-segment arithmetic, summed in the
/// same order, divided by the same count).
pub struct StreamingWelch {
    welch: Welch,
    channels: usize,
    /// Ring of channel `c` at `c * L ..`; sample `n` in slot `n % L`.
    rings: Vec<f64>,
    /// Sum of periodograms of channel `c` at `c * (L/2 + 1) ..`.
    sums: Vec<f64>,
    seg: Vec<f64>,
    buf: Vec<Complex64>,
    scratch: Vec<Complex64>,
    samples: usize,
    segments: usize,
}

impl std::fmt::Debug for StreamingWelch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamingWelch")
            .field("welch", &self.welch)
            .field("channels", &self.channels)
            .field("samples", &self.samples)
            .field("segments", &self.segments)
            .finish()
    }
}

impl StreamingWelch {
    /// An estimator of `channels` series sampled at `fs_hz`. The average
    /// must be [`Average::Mean`] (a median needs every segment kept).
    pub fn new(config: WelchConfig, fs_hz: f64, channels: usize) -> Result<Self, NoiseError> {
        if config.average != Average::Mean {
            return Err(NoiseError::Unsupported {
                name: "average",
                reason: "a streaming Welch estimate averages by the mean",
            });
        }
        let welch = Welch::new(config, fs_hz)?;
        let l = config.segment_len;
        let (buf, scratch) = welch.buffers();
        Ok(StreamingWelch {
            welch,
            channels,
            rings: vec![0.0; channels * l],
            sums: vec![0.0; channels * (l / 2 + 1)],
            seg: vec![0.0; l],
            buf,
            scratch,
            samples: 0,
            segments: 0,
        })
    }

    /// The planned batch estimator behind it (configuration, frequencies).
    pub fn welch(&self) -> &Welch {
        &self.welch
    }

    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Frames received.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Segments averaged so far.
    pub fn segments(&self) -> usize {
        self.segments
    }

    /// Adds one frame, `frame[c]` the next sample of channel `c`.
    ///
    /// # Panics
    /// If `frame.len()` is not the number of channels.
    pub fn push(&mut self, frame: &[f64]) {
        assert_eq!(frame.len(), self.channels, "one sample per channel");
        self.push_with(|c| frame[c]);
    }

    /// Adds one frame, `sample(c)` the next sample of channel `c`.
    pub fn push_with(&mut self, mut sample: impl FnMut(usize) -> f64) {
        let l = self.seg.len();
        let pos = self.samples % l;
        for c in 0..self.channels {
            self.rings[c * l + pos] = sample(c);
        }
        self.samples += 1;
        if self.samples >= l && (self.samples - l).is_multiple_of(self.welch.shift()) {
            // The oldest sample sits in the slot written next.
            let start = self.samples % l;
            let nb = l / 2 + 1;
            for c in 0..self.channels {
                let ring = &self.rings[c * l..(c + 1) * l];
                self.seg[..l - start].copy_from_slice(&ring[start..]);
                self.seg[l - start..].copy_from_slice(&ring[..start]);
                let sum = &mut self.sums[c * nb..(c + 1) * nb];
                self.welch.periodogram_each(
                    &mut self.seg,
                    &mut self.buf,
                    &mut self.scratch,
                    |i, p| sum[i] += p,
                );
            }
            self.segments += 1;
        }
    }

    /// The one-sided PSD of `channel` on [`Welch::freq_hz`], signal
    /// unit^2 / Hz: the mean of the segment periodograms so far (zeros
    /// before the first segment).
    pub fn psd(&self, channel: usize) -> Vec<f64> {
        let nb = self.seg.len() / 2 + 1;
        let k = self.segments.max(1) as f64;
        self.sums[channel * nb..(channel + 1) * nb]
            .iter()
            .map(|s| s / k)
            .collect()
    }

    /// The estimate of `channel` with its degrees of freedom and leakage
    /// flags, as [`Welch::estimate`] gives it; `None` before the first
    /// segment.
    pub fn spectrum(&self, channel: usize) -> Option<Spectrum> {
        (self.segments > 0).then(|| self.welch.spectrum_of(self.psd(channel), self.segments))
    }
}

/// Lock-in amplitudes of known sinusoidal lines: for every channel and
/// line the running sums of `y cos(w t)` and `y sin(w t)`, and the
/// amplitude `2/N |sum y e^{-j w t}|` over the `N` samples received.
///
/// Channels come in `groups` (e.g. the realisations of a batched run),
/// each group with its own line frequencies (the same number of lines per
/// group) and `channels` signals. Channel `c` of group `g` is at `c *
/// groups + g` in a frame. Each step evaluates `sin_cos(w t)` of a line
/// once for consecutive groups sharing its frequency.
///
/// For a sine of amplitude `A` in white noise of variance `sigma^2`, the
/// amplitude's standard error is `sigma sqrt(2 / N)`; off an integer
/// number of periods the negative-frequency image adds a bias of order
/// `A / (N |sin(w dt)|)`.
#[derive(Clone, Debug)]
pub struct LockIn {
    channels: usize,
    groups: usize,
    lines: usize,
    /// Angular frequency of (group, line) at `g * lines + l`, rad/s.
    omega_rad_per_s: Vec<f64>,
    /// Per line, the angular frequency last evaluated this step and its
    /// `sin_cos(w t)`.
    phases: Vec<(f64, (f64, f64))>,
    /// `(sum y cos, sum y sin)` of (channel, group, line) at
    /// `(c * groups + g) * lines + l`.
    sums: Vec<(f64, f64)>,
    samples: usize,
}

impl LockIn {
    /// A lock-in on `channels` signals of each group `g`, whose lines are
    /// at `freq_hz[g]` (Hz, finite, the same count for every group).
    pub fn new(channels: usize, freq_hz: &[Vec<f64>]) -> Result<Self, NoiseError> {
        let groups = freq_hz.len();
        let lines = freq_hz.first().map_or(0, Vec::len);
        if let Some(g) = freq_hz.iter().find(|g| g.len() != lines) {
            return Err(NoiseError::BadLength {
                name: "lines of a group",
                value: g.len(),
                expected: format!("{lines}, as the first group"),
            });
        }
        if let Some(&f) = freq_hz.iter().flatten().find(|f| !f.is_finite()) {
            return Err(NoiseError::NonFinite {
                name: "freq_hz",
                value: f,
            });
        }
        Ok(LockIn {
            channels,
            groups,
            lines,
            omega_rad_per_s: freq_hz
                .iter()
                .flatten()
                .map(|f| std::f64::consts::TAU * f)
                .collect(),
            phases: vec![(f64::NAN, (0.0, 0.0)); lines],
            sums: vec![(0.0, 0.0); channels * groups * lines],
            samples: 0,
        })
    }

    /// Samples received.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Adds the frame at time `t_s`, `frame[c * groups + g]` the sample of
    /// channel `c` of group `g`.
    ///
    /// # Panics
    /// If `frame.len()` is not `channels * groups`.
    pub fn push(&mut self, t_s: f64, frame: &[f64]) {
        assert_eq!(
            frame.len(),
            self.channels * self.groups,
            "one sample per channel"
        );
        let groups = self.groups;
        self.push_with(t_s, |c, g| frame[c * groups + g]);
    }

    /// Adds the frame at time `t_s`, `sample(c, g)` the sample of channel
    /// `c` of group `g`.
    pub fn push_with(&mut self, t_s: f64, mut sample: impl FnMut(usize, usize) -> f64) {
        let (groups, lines) = (self.groups, self.lines);
        if lines > 0 {
            // Line l's sin_cos is reused from the previous group when its
            // frequency is the same.
            self.phases.iter_mut().for_each(|p| p.0 = f64::NAN);
            for g in 0..groups {
                for l in 0..lines {
                    let w = self.omega_rad_per_s[g * lines + l];
                    if self.phases[l].0 != w {
                        self.phases[l] = (w, (w * t_s).sin_cos());
                    }
                    let (s, c) = self.phases[l].1;
                    for ch in 0..self.channels {
                        let y = sample(ch, g);
                        let acc = &mut self.sums[(ch * groups + g) * lines + l];
                        acc.0 += y * c;
                        acc.1 += y * s;
                    }
                }
            }
        }
        self.samples += 1;
    }

    /// Amplitude of line `line` in channel `channel` of group `group`,
    /// `2/N |sum y e^{-j w t}|` (0 before any sample).
    pub fn amplitude(&self, channel: usize, group: usize, line: usize) -> f64 {
        let (re, im) = self.sums[(channel * self.groups + group) * self.lines + line];
        2.0 / self.samples.max(1) as f64 * re.hypot(im)
    }
}
