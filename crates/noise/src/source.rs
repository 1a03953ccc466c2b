//! Coloured Gaussian noise sources realised as small state-space filters.
//!
//! One-sided target: `asd(f) = floor * sqrt(1 + (corner_hz / f)^(2 a))`,
//! `a` in {1/2, 1, 2}, or white. Below `f_low_hz` the red part is flattened
//! so the process is stationary; the shape actually designed is
//! `psd(f) = floor^2 * (1 + (corner^2 / (f^2 + f_low^2))^a)`.
//!
//! # Discretisation
//!
//! With `w = 2 pi f / fs` (rad/sample) the discrete "frequency squared"
//! `u = 4 sin^2(w / 2)` obeys, for a real first-order section,
//! `|1 - z e^{-jw}|^2 = z (u + q_z)` with `q_z = (1 - z)^2 / z`. A cascade of
//! such sections (or a complex zero pair) therefore has a squared magnitude
//! that is a rational function of `u` with exactly the analog form. Each
//! design is done in `u`, with the analog squared corners `q = (2 pi f /
//! fs)^2`, so the realised PSD is the flattened target with `w^2` replaced
//! by `u = w^2 (1 - w^2/12 + ...)`: exact at low frequency, and within
//! 0.1 dB up to 0.4 x Nyquist whenever `corner_hz <= 0.1 x Nyquist`.
//!
//! * `a = 1`: one section, `(u + q_l + q_c) / (u + q_l)`.
//! * `a = 2`: a double real pole at `q_l` and the complex zero pair whose
//!   `u`-roots are `-q_l +/- j q_c`: `1 + q_c^2 / (u + q_l)^2`.
//! * `a = 1/2`: a ladder of real pole/zero sections whose positions (and
//!   gain) are fitted at construction by Levenberg-Marquardt to
//!   `ln(1 + sqrt(q_c / (u + q_l)))` on a log grid of `u` from `q_l / 100`
//!   to Nyquist; the ladder has about two sections per decade between
//!   `f_low_hz` and `30 x corner_hz` (residual ~0.01 dB).
//!
//! # State space
//!
//! Sections are parameterised by their leaks `delta = 1 - pole` (leaky
//! integrator form), which keeps poles next to `z = 1` exact.
//! `x[n+1] = A x[n] + B w[n]`, `y[n] = C x[n] + D w[n]`, `w ~ N(0, 1)`,
//! `A` lower triangular. The source starts from a draw of its stationary
//! covariance `P = A P A^T + B B^T`, solved by triangular substitution
//! (`A` is already in Schur form) with `1 - p_i p_j` formed from the leaks,
//! so there is no warm-up transient even for huge red variances.

use nalgebra::{DMatrix, DVector, RowDVector};
use rand::Rng;
use rustfft::num_complex::Complex64;

use crate::error::{positive, NoiseError};
use crate::stream::standard_normal;

/// The spectral shape below the corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Slope {
    /// Flat: `asd = floor` at every frequency.
    White,
    /// `asd ~ f^-1/2` below the corner (`a = 1/2`).
    InvSqrtF,
    /// `asd ~ f^-1` below the corner (`a = 1`).
    InvF,
    /// `asd ~ f^-2` below the corner (`a = 2`).
    InvF2,
}

impl Slope {
    /// The shape with ASD exponent `a` (0 for white, 0.5, 1 or 2).
    pub fn from_exponent(a: f64) -> Result<Self, NoiseError> {
        if a == 0.0 {
            Ok(Self::White)
        } else if a == 0.5 {
            Ok(Self::InvSqrtF)
        } else if a == 1.0 {
            Ok(Self::InvF)
        } else if a == 2.0 {
            Ok(Self::InvF2)
        } else {
            Err(NoiseError::UnsupportedSlope { value: a })
        }
    }

    /// The ASD exponent `a` of this shape.
    pub fn exponent(self) -> f64 {
        match self {
            Self::White => 0.0,
            Self::InvSqrtF => 0.5,
            Self::InvF => 1.0,
            Self::InvF2 => 2.0,
        }
    }
}

/// A single-input single-output discrete state-space filter
/// `x[n+1] = a x[n] + b w[n]`, `y[n] = c x[n] + d w[n]` with lower
/// triangular `a`. `leak[i] = 1 - a[(i, i)]`, stored separately because it
/// is the accurate quantity when a pole sits next to `z = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix (lower triangular).
    pub a: DMatrix<f64>,
    /// Input vector.
    pub b: DVector<f64>,
    /// Output row.
    pub c: RowDVector<f64>,
    /// Feed-through.
    pub d: f64,
    /// `1 - a[(i, i)]`, exact.
    pub leak: DVector<f64>,
}

impl StateSpace {
    /// Number of states.
    pub fn order(&self) -> usize {
        self.b.len()
    }

    /// Frequency response `c (e^{jw} I - a)^-1 b + d` at `w` rad/sample
    /// (forward substitution; `a` lower triangular).
    pub fn response(&self, omega_rad_per_sample: f64) -> Complex64 {
        let n = self.order();
        let half = 0.5 * omega_rad_per_sample;
        // e^{jw} - 1 without cancellation.
        let zm1 = Complex64::new(-2.0 * half.sin().powi(2), omega_rad_per_sample.sin());
        let mut x = vec![Complex64::new(0.0, 0.0); n];
        let mut y = Complex64::new(self.d, 0.0);
        for i in 0..n {
            let mut rhs = Complex64::new(self.b[i], 0.0);
            for (j, xj) in x.iter().enumerate().take(i) {
                rhs += *xj * self.a[(i, j)];
            }
            x[i] = rhs / (zm1 + self.leak[i]);
            y += x[i] * self.c[i];
        }
        y
    }

    /// Stationary state covariance `P = a P a^T + b b^T` (unit input
    /// variance), by substitution in lexicographic order of `(i, j)`:
    /// `P_ij (1 - p_i p_j) = b_i b_j + sum' a_ik a_jl P_kl`, with
    /// `1 - p_i p_j = leak_i + leak_j - leak_i leak_j` (no cancellation).
    /// Requires `a` lower triangular with stable diagonal, as every filter
    /// built by this crate is.
    pub fn stationary_covariance(&self) -> DMatrix<f64> {
        let n = self.order();
        let a = &self.a;
        let mut p = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in 0..=i {
                let mut rhs = self.b[i] * self.b[j];
                for k in 0..=i {
                    let aik = a[(i, k)];
                    if aik == 0.0 {
                        continue;
                    }
                    for l in 0..=j {
                        if k == i && l == j {
                            continue;
                        }
                        let ajl = a[(j, l)];
                        if ajl != 0.0 {
                            rhs += aik * ajl * p[(k, l)];
                        }
                    }
                }
                let (di, dj) = (self.leak[i], self.leak[j]);
                let v = rhs / (di + dj - di * dj);
                p[(i, j)] = v;
                p[(j, i)] = v;
            }
        }
        p
    }
}

/// Fast per-sample kernels for the filters this crate builds.
#[derive(Debug, Clone)]
enum Kernel {
    White {
        d: f64,
    },
    /// First-order sections in cascade: section i has pole `p[i]`, output
    /// `v_out = v_in + c[i] x_i`; total output `g * v_last`.
    Cascade {
        p: Vec<f64>,
        c: Vec<f64>,
        g: f64,
    },
    /// Two leaky integrators in series with output `c1 x1 + c2 x2 + d w`.
    DoublePole {
        p: f64,
        c1: f64,
        c2: f64,
        d: f64,
    },
}

impl Kernel {
    /// One sample: same arithmetic, in the same order, as [`Kernel::run`].
    #[inline]
    fn step(&self, x: &mut [f64], w: f64) -> f64 {
        match self {
            Kernel::White { d } => d * w,
            Kernel::Cascade { p, c, g } => {
                let mut s = w;
                for ((xi, pi), ci) in x.iter_mut().zip(p).zip(c) {
                    let out = s + ci * *xi;
                    *xi = pi * *xi + s;
                    s = out;
                }
                g * s
            }
            Kernel::DoublePole { p, c1, c2, d } => {
                let (x1, x2) = (x[0], x[1]);
                let y = c1 * x1 + c2 * x2 + d * w;
                x[1] = p * x2 + x1;
                x[0] = p * x1 + w;
                y
            }
        }
    }

    /// Draw `out.len()` unit normals from `rng` and write the filter
    /// outputs; same arithmetic as [`Kernel::step`] per sample.
    #[inline]
    fn generate<R: Rng + ?Sized>(&self, x: &mut [f64], rng: &mut R, out: &mut [f64]) {
        match self {
            Kernel::White { d } => out.iter_mut().for_each(|v| *v = d * standard_normal(rng)),
            Kernel::Cascade { p, c, g } => {
                macro_rules! fixed {
                    ($($n:literal)*) => {
                        match p.len() {
                            $($n => cascade_fixed_fused::<$n, R>(p, c, *g, x, rng, out),)*
                            _ => out.iter_mut().for_each(|v| *v = self.step(x, standard_normal(rng))),
                        }
                    };
                }
                fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
            }
            Kernel::DoublePole { .. } => out
                .iter_mut()
                .for_each(|v| *v = self.step(x, standard_normal(rng))),
        }
    }

    /// [`Kernel::run_lanes`] compiled for AVX-512F: wider vectors, the
    /// same IEEE multiplications and additions (no FMA), the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn run_lanes_avx512(&self, x: &mut [f64], lanes: usize, buf: &mut [f64]) {
        self.run_lanes(x, lanes, buf);
    }

    /// [`Kernel::run_lanes`] compiled for AVX (no FMA), the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn run_lanes_avx(&self, x: &mut [f64], lanes: usize, buf: &mut [f64]) {
        self.run_lanes(x, lanes, buf);
    }

    /// [`Kernel::step`] for `lanes` independent filters side by side:
    /// `x` is `order x lanes` and `buf` `steps x lanes`, lanes contiguous,
    /// filtered in place. Each lane runs exactly the arithmetic of `step`.
    #[inline(always)]
    fn run_lanes(&self, x: &mut [f64], lanes: usize, buf: &mut [f64]) {
        // Eight lanes at a time with the states in registers for the whole
        // block, then any remaining lanes one by one.
        let full = lanes / LANE_CHUNK * LANE_CHUNK;
        match self {
            Kernel::White { d } => buf.iter_mut().for_each(|v| *v *= d),
            Kernel::Cascade { p, c, g } => {
                macro_rules! fixed {
                    ($($n:literal)*) => {
                        match p.len() {
                            $($n => {
                                for lo in (0..full).step_by(LANE_CHUNK) {
                                    cascade_lanes::<$n, LANE_CHUNK>(p, c, *g, x, (lanes, lo), buf);
                                }
                                for lo in full..lanes {
                                    cascade_lanes::<$n, 1>(p, c, *g, x, (lanes, lo), buf);
                                }
                            })*
                            _ => cascade_lanes_generic(p, c, *g, x, lanes, buf),
                        }
                    };
                }
                fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
            }
            Kernel::DoublePole { p, c1, c2, d } => {
                let k = (*p, *c1, *c2, *d);
                for lo in (0..full).step_by(LANE_CHUNK) {
                    double_pole_lanes::<LANE_CHUNK>(k, x, (lanes, lo), buf);
                }
                for lo in full..lanes {
                    double_pole_lanes::<1>(k, x, (lanes, lo), buf);
                }
            }
        }
    }

    /// Replace each input sample `w` in `buf` by the filter output.
    #[inline]
    fn run(&self, x: &mut [f64], buf: &mut [f64]) {
        match self {
            Kernel::White { d } => buf.iter_mut().for_each(|v| *v *= d),
            Kernel::Cascade { p, c, g } => {
                // Fixed-size copies keep the states in registers (no
                // store-to-load forwarding on the recursion); the
                // arithmetic, and so every output bit, is the same as the
                // generic loop.
                macro_rules! fixed {
                    ($($n:literal)*) => {
                        match p.len() {
                            $($n => cascade_fixed::<$n>(p, c, *g, x, buf),)*
                            _ => cascade_generic(p, c, *g, x, buf),
                        }
                    };
                }
                fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
            }
            Kernel::DoublePole { p, c1, c2, d } => {
                let (mut x1, mut x2) = (x[0], x[1]);
                for v in buf.iter_mut() {
                    let w = *v;
                    *v = c1 * x1 + c2 * x2 + d * w;
                    x2 = p * x2 + x1;
                    x1 = p * x1 + w;
                }
                x[0] = x1;
                x[1] = x2;
            }
        }
    }
}

/// Lanes filtered together with their states in registers.
const LANE_CHUNK: usize = 8;

/// Lanes `lo .. lo + W` of a cascade over a `steps x lanes` block, the
/// states held in registers: per lane the arithmetic of [`Kernel::step`].
#[inline(always)]
fn cascade_lanes<const N: usize, const W: usize>(
    p: &[f64],
    c: &[f64],
    g: f64,
    x: &mut [f64],
    (lanes, lo): (usize, usize),
    buf: &mut [f64],
) {
    let p: [f64; N] = p.try_into().expect("cascade order");
    let c: [f64; N] = c.try_into().expect("cascade order");
    let mut xs = [[0.0; W]; N];
    for (i, xi) in xs.iter_mut().enumerate() {
        xi.copy_from_slice(&x[i * lanes + lo..i * lanes + lo + W]);
    }
    for row in buf.chunks_exact_mut(lanes) {
        let seg = &mut row[lo..lo + W];
        let mut s = [0.0; W];
        s.copy_from_slice(seg);
        for i in 0..N {
            for l in 0..W {
                let out = s[l] + c[i] * xs[i][l];
                xs[i][l] = p[i] * xs[i][l] + s[l];
                s[l] = out;
            }
        }
        for (v, sl) in seg.iter_mut().zip(s) {
            *v = g * sl;
        }
    }
    for (i, xi) in xs.iter().enumerate() {
        x[i * lanes + lo..i * lanes + lo + W].copy_from_slice(xi);
    }
}

/// A cascade of any order over a `steps x lanes` block (states in memory).
fn cascade_lanes_generic(
    p: &[f64],
    c: &[f64],
    g: f64,
    x: &mut [f64],
    lanes: usize,
    buf: &mut [f64],
) {
    for row in buf.chunks_exact_mut(lanes) {
        for ((xi, &pi), &ci) in x.chunks_exact_mut(lanes).zip(p).zip(c) {
            for (s, xr) in row.iter_mut().zip(xi.iter_mut()) {
                let out = *s + ci * *xr;
                *xr = pi * *xr + *s;
                *s = out;
            }
        }
        row.iter_mut().for_each(|s| *s *= g);
    }
}

/// Lanes `lo .. lo + W` of the double-pole kernel `(p, c1, c2, d)`, states
/// in registers: per lane the arithmetic of [`Kernel::step`].
#[inline(always)]
fn double_pole_lanes<const W: usize>(
    (p, c1, c2, d): (f64, f64, f64, f64),
    x: &mut [f64],
    (lanes, lo): (usize, usize),
    buf: &mut [f64],
) {
    let mut a = [0.0; W];
    let mut b = [0.0; W];
    a.copy_from_slice(&x[lo..lo + W]);
    b.copy_from_slice(&x[lanes + lo..lanes + lo + W]);
    for row in buf.chunks_exact_mut(lanes) {
        for (l, v) in row[lo..lo + W].iter_mut().enumerate() {
            let w = *v;
            *v = c1 * a[l] + c2 * b[l] + d * w;
            b[l] = p * b[l] + a[l];
            a[l] = p * a[l] + w;
        }
    }
    x[lo..lo + W].copy_from_slice(&a);
    x[lanes + lo..lanes + lo + W].copy_from_slice(&b);
}

#[inline(always)]
fn cascade_fixed<const N: usize>(p: &[f64], c: &[f64], g: f64, x: &mut [f64], buf: &mut [f64]) {
    let p: [f64; N] = p.try_into().expect("cascade order");
    let c: [f64; N] = c.try_into().expect("cascade order");
    let mut xs: [f64; N] = (&*x).try_into().expect("cascade order");
    for v in buf.iter_mut() {
        let mut s = *v;
        for i in 0..N {
            let out = s + c[i] * xs[i];
            xs[i] = p[i] * xs[i] + s;
            s = out;
        }
        *v = g * s;
    }
    x.copy_from_slice(&xs);
}

#[inline(always)]
fn cascade_fixed_fused<const N: usize, R: Rng + ?Sized>(
    p: &[f64],
    c: &[f64],
    g: f64,
    x: &mut [f64],
    rng: &mut R,
    out: &mut [f64],
) {
    let p: [f64; N] = p.try_into().expect("cascade order");
    let c: [f64; N] = c.try_into().expect("cascade order");
    let mut xs: [f64; N] = (&*x).try_into().expect("cascade order");
    for v in out.iter_mut() {
        let mut s = standard_normal(rng);
        for i in 0..N {
            let o = s + c[i] * xs[i];
            xs[i] = p[i] * xs[i] + s;
            s = o;
        }
        *v = g * s;
    }
    x.copy_from_slice(&xs);
}

fn cascade_generic(p: &[f64], c: &[f64], g: f64, x: &mut [f64], buf: &mut [f64]) {
    for v in buf.iter_mut() {
        let mut s = *v;
        for ((xi, pi), ci) in x.iter_mut().zip(p).zip(c) {
            let out = s + ci * *xi;
            *xi = pi * *xi + s;
            s = out;
        }
        *v = g * s;
    }
}

/// A coloured-noise source with a corner-and-slope ASD.
///
/// Stateful and unbounded: each call to [`CornerNoise::next`] or
/// [`CornerNoise::fill`] continues the same realisation. The first call
/// (or [`CornerNoise::start_stationary`]) draws the initial state from the
/// stationary covariance using the same random stream.
#[derive(Debug, Clone)]
pub struct CornerNoise {
    floor: f64,
    corner_hz: f64,
    slope: Slope,
    fs_hz: f64,
    f_low_hz: f64,
    filter: StateSpace,
    covariance: DMatrix<f64>,
    init_factor: DMatrix<f64>,
    kernel: Kernel,
    state: Vec<f64>,
    started: bool,
}

/// `delta = 1 - z` of the real root in (0, 1) of `(1 - z)^2 / z = q`.
fn leak_from_q(q: f64) -> f64 {
    2.0 * q / (q + (q * q + 4.0 * q).sqrt())
}

impl CornerNoise {
    /// A source with ASD `floor * sqrt(1 + (corner_hz / f)^(2 slope))` at
    /// sample rate `fs_hz`, flattened below `f_low_hz`.
    ///
    /// `slope` is the ASD exponent `a`: 0 (white; corner and `f_low_hz`
    /// still validated), 0.5, 1 or 2. `f_low_hz` must lie below the corner;
    /// put it at least a decade below the longest period simulated.
    ///
    /// For `a = 1/2` construction runs the ladder fit (about 10-50 ms,
    /// growing with `log(corner / f_low)`): build once and clone the source
    /// for each realisation.
    pub fn new(
        floor: f64,
        corner_hz: f64,
        slope: f64,
        fs_hz: f64,
        f_low_hz: f64,
    ) -> Result<Self, NoiseError> {
        if !slope.is_finite() {
            return Err(NoiseError::NonFinite {
                name: "slope",
                value: slope,
            });
        }
        Self::with_slope(
            floor,
            corner_hz,
            Slope::from_exponent(slope)?,
            fs_hz,
            f_low_hz,
        )
    }

    /// White noise of one-sided ASD `floor` at sample rate `fs_hz`
    /// (no states; `corner_hz` and `f_low_hz` report placeholders fs/4 and
    /// fs/8 that play no role).
    pub fn white(floor: f64, fs_hz: f64) -> Result<Self, NoiseError> {
        let fs_hz = positive("fs_hz", fs_hz)?;
        Self::with_slope(floor, 0.25 * fs_hz, Slope::White, fs_hz, 0.125 * fs_hz)
    }

    /// As [`CornerNoise::new`] with the shape given as a [`Slope`].
    pub fn with_slope(
        floor: f64,
        corner_hz: f64,
        slope: Slope,
        fs_hz: f64,
        f_low_hz: f64,
    ) -> Result<Self, NoiseError> {
        let floor = positive("floor", floor)?;
        let fs_hz = positive("fs_hz", fs_hz)?;
        let corner_hz = positive("corner_hz", corner_hz)?;
        let f_low_hz = positive("f_low_hz", f_low_hz)?;
        let nyquist_hz = 0.5 * fs_hz;
        if corner_hz >= nyquist_hz {
            return Err(NoiseError::AboveNyquist {
                name: "corner_hz",
                value_hz: corner_hz,
                nyquist_hz,
            });
        }
        if f_low_hz >= corner_hz {
            return Err(NoiseError::LowLimitAboveCorner {
                f_low_hz,
                corner_hz,
            });
        }
        let wc = std::f64::consts::TAU * corner_hz / fs_hz;
        let wl = std::f64::consts::TAU * f_low_hz / fs_hz;
        let (qc, ql) = (wc * wc, wl * wl);
        let scale = floor * (0.5 * fs_hz).sqrt();
        let (filter, kernel) = match slope {
            Slope::White => white_filter(scale),
            Slope::InvF => cascade_filter(&[(ql, ql + qc)], 1.0, scale),
            Slope::InvSqrtF => {
                let (sections, k) = sqrt_ladder(qc, ql);
                cascade_filter(&sections, k, scale)
            }
            Slope::InvF2 => double_pole_filter(qc, ql, scale),
        };
        let covariance = filter.stationary_covariance();
        let init_factor = sqrt_factor(&covariance);
        let n = filter.order();
        Ok(Self {
            floor,
            corner_hz,
            slope,
            fs_hz,
            f_low_hz,
            filter,
            covariance,
            init_factor,
            kernel,
            state: vec![0.0; n],
            started: false,
        })
    }

    /// The white floor, in the signal unit per sqrt(Hz).
    pub fn floor(&self) -> f64 {
        self.floor
    }
    /// Corner frequency, Hz.
    pub fn corner_hz(&self) -> f64 {
        self.corner_hz
    }
    /// Spectral shape.
    pub fn slope(&self) -> Slope {
        self.slope
    }
    /// Sample rate, Hz.
    pub fn fs_hz(&self) -> f64 {
        self.fs_hz
    }
    /// Low-frequency flattening limit, Hz.
    pub fn f_low_hz(&self) -> f64 {
        self.f_low_hz
    }
    /// The shaping filter (unit-variance white input, output in signal units).
    pub fn filter(&self) -> &StateSpace {
        &self.filter
    }
    /// Stationary covariance of the filter state.
    pub fn stationary_covariance(&self) -> &DMatrix<f64> {
        &self.covariance
    }
    /// Stationary variance of the output `c P c^T + d^2`.
    pub fn stationary_variance(&self) -> f64 {
        let f = &self.filter;
        (&f.c * &self.covariance * f.c.transpose())[(0, 0)] + f.d * f.d
    }
    /// Current filter state.
    pub fn state(&self) -> &[f64] {
        &self.state
    }
    /// Overwrite the filter state (marks the source as started).
    ///
    /// # Panics
    /// If `state.len()` differs from the filter order.
    pub fn set_state(&mut self, state: &[f64]) {
        self.state.copy_from_slice(state);
        self.started = true;
    }

    /// Nominal target one-sided ASD `floor * sqrt(1 + (corner/f)^(2a))`.
    pub fn target_asd(&self, freq_hz: f64) -> f64 {
        self.target_psd(freq_hz).sqrt()
    }
    /// Nominal target one-sided PSD (square of [`CornerNoise::target_asd`]).
    pub fn target_psd(&self, freq_hz: f64) -> f64 {
        let a = self.slope.exponent();
        let red = if a == 0.0 {
            0.0
        } else {
            (self.corner_hz / freq_hz).powf(2.0 * a)
        };
        self.floor * self.floor * (1.0 + red)
    }
    /// The target with the low-frequency flattening actually designed:
    /// `floor^2 (1 + (corner^2 / (f^2 + f_low^2))^a)`.
    pub fn flattened_target_psd(&self, freq_hz: f64) -> f64 {
        let a = self.slope.exponent();
        let red = if a == 0.0 {
            0.0
        } else {
            (self.corner_hz.powi(2) / (freq_hz.powi(2) + self.f_low_hz.powi(2))).powf(a)
        };
        self.floor * self.floor * (1.0 + red)
    }
    /// Exact one-sided PSD of the discrete process at `freq_hz`:
    /// `|c (e^{jw} I - a)^-1 b + d|^2 * 2 / fs`.
    pub fn psd(&self, freq_hz: f64) -> f64 {
        let w = std::f64::consts::TAU * freq_hz / self.fs_hz;
        self.filter.response(w).norm_sqr() * 2.0 / self.fs_hz
    }
    /// Exact one-sided ASD of the discrete process at `freq_hz`.
    pub fn asd(&self, freq_hz: f64) -> f64 {
        self.psd(freq_hz).sqrt()
    }

    /// Draw the state from its stationary distribution, using `order()`
    /// normal draws of `rng`.
    pub fn start_stationary<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        let n = self.state.len();
        let z = DVector::from_iterator(n, (0..n).map(|_| standard_normal(rng)));
        let x = &self.init_factor * z;
        self.state.copy_from_slice(x.as_slice());
        self.started = true;
    }

    /// Next output sample (bit-identical to the same sample from
    /// [`CornerNoise::fill`]).
    #[inline]
    pub fn next<R: Rng + ?Sized>(&mut self, rng: &mut R) -> f64 {
        if !self.started {
            self.start_stationary(rng);
        }
        let w = standard_normal(rng);
        self.kernel.step(&mut self.state, w)
    }

    /// Fill `out` with the next `out.len()` samples (Gaussian draw and
    /// filter fused per sample, so the filter recursion overlaps the draw).
    pub fn fill<R: Rng + ?Sized>(&mut self, rng: &mut R, out: &mut [f64]) {
        if !self.started {
            self.start_stationary(rng);
        }
        self.kernel.generate(&mut self.state, rng, out);
    }

    /// Filter `white` (`steps x lanes`, lanes contiguous: sample `k` of
    /// lane `l` at `k * lanes + l`) in place through `lanes` independent
    /// copies of this source's filter, whose states are `states`
    /// (`order x lanes`, lanes contiguous; see [`CornerNoise::state`]).
    /// Each lane's output is bit-for-bit what [`CornerNoise::filter_in_place`]
    /// gives a source in that state: the same operations in the same order,
    /// only interleaved with the other lanes.
    ///
    /// # Panics
    /// If the lengths are not multiples of `lanes` or `states` is not
    /// `order * lanes` long.
    pub fn filter_lanes(&self, states: &mut [f64], lanes: usize, white: &mut [f64]) {
        assert!(
            lanes > 0 && white.len().is_multiple_of(lanes),
            "white is steps x lanes"
        );
        assert_eq!(
            states.len(),
            self.state.len() * lanes,
            "states is order x lanes"
        );
        #[cfg(target_arch = "x86_64")]
        if lanes >= 4 {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F (checked just above).
                unsafe { self.kernel.run_lanes_avx512(states, lanes, white) };
                return;
            }
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU supports AVX (checked just above).
                unsafe { self.kernel.run_lanes_avx(states, lanes, white) };
                return;
            }
        }
        self.kernel.run_lanes(states, lanes, white);
    }

    /// Filter a caller-supplied block of unit-variance white samples in place
    /// (for callers that draw the input themselves). Does not start the
    /// source: call [`CornerNoise::start_stationary`] first.
    pub fn filter_in_place(&mut self, white: &mut [f64]) {
        self.kernel.run(&mut self.state, white);
    }
}

fn white_filter(scale: f64) -> (StateSpace, Kernel) {
    let ss = StateSpace {
        a: DMatrix::zeros(0, 0),
        b: DVector::zeros(0),
        c: RowDVector::zeros(0),
        d: scale,
        leak: DVector::zeros(0),
    };
    (ss, Kernel::White { d: scale })
}

/// Build a cascade of real first-order sections from `(q_pole, q_zero)`
/// pairs and the squared-magnitude gain `k` of the rational form.
fn cascade_filter(sections: &[(f64, f64)], k: f64, scale: f64) -> (StateSpace, Kernel) {
    let n = sections.len();
    let mut leak = Vec::with_capacity(n);
    let mut p = Vec::with_capacity(n);
    let mut c = Vec::with_capacity(n);
    let mut g2 = k;
    for &(qp, qz) in sections {
        let dp = leak_from_q(qp);
        let dz = leak_from_q(qz);
        // |H_i|^2 = (z/p) (u + qz)/(u + qp): compensate z/p in the gain.
        g2 *= (1.0 - dp) / (1.0 - dz);
        leak.push(dp);
        p.push(1.0 - dp);
        c.push(dz - dp); // pole - zero
    }
    let g = g2.sqrt() * scale;
    let mut a = DMatrix::zeros(n, n);
    for i in 0..n {
        a[(i, i)] = p[i];
        for j in 0..i {
            a[(i, j)] = c[j];
        }
    }
    let ss = StateSpace {
        a,
        b: DVector::from_element(n, 1.0),
        c: RowDVector::from_iterator(n, c.iter().map(|ci| g * ci)),
        d: g,
        leak: DVector::from_vec(leak),
    };
    (ss, Kernel::Cascade { p, c, g })
}

/// `a = 2`: double pole at `q_l`, zeros at the `u`-roots `-q_l +/- j q_c`.
fn double_pole_filter(qc: f64, ql: f64, scale: f64) -> (StateSpace, Kernel) {
    let dp = leak_from_q(ql);
    let p = 1.0 - dp;
    let u0 = Complex64::new(-ql, qc);
    // eps = 1 - z0 solves eps^2 - u0 eps + u0 = 0; keep |z0| < 1.
    let s = (u0 * (u0 - 4.0)).sqrt();
    let e1 = 0.5 * (u0 + s);
    let e2 = 0.5 * (u0 - s);
    let eps = if (Complex64::new(1.0, 0.0) - e1).norm() < 1.0 {
        e1
    } else {
        e2
    };
    let z0 = Complex64::new(1.0, 0.0) - eps;
    let g = p / z0.norm() * scale;
    let c1 = 2.0 * g * (eps.re - dp);
    let c2 = g * (Complex64::new(dp, 0.0) - eps).norm_sqr();
    let ss = StateSpace {
        a: DMatrix::from_row_slice(2, 2, &[p, 0.0, 1.0, p]),
        b: DVector::from_vec(vec![1.0, 0.0]),
        c: RowDVector::from_vec(vec![c1, c2]),
        d: g,
        leak: DVector::from_vec(vec![dp, dp]),
    };
    (ss, Kernel::DoublePole { p, c1, c2, d: g })
}

/// A factor `F` with `F F^T = P`: Cholesky of the correlation matrix
/// (robust to the huge dynamic range of red-noise states), falling back to
/// a clamped symmetric eigen-decomposition if rounding made it indefinite.
fn sqrt_factor(p: &DMatrix<f64>) -> DMatrix<f64> {
    let n = p.nrows();
    let sd = DVector::from_iterator(n, (0..n).map(|i| p[(i, i)].max(0.0).sqrt()));
    let mut r = p.clone();
    for i in 0..n {
        for j in 0..n {
            let s = sd[i] * sd[j];
            r[(i, j)] = if s > 0.0 { p[(i, j)] / s } else { 0.0 };
        }
    }
    let l = match nalgebra::Cholesky::new(r.clone()) {
        Some(ch) => ch.l(),
        None => {
            let eig = nalgebra::SymmetricEigen::new(r);
            let lam = eig.eigenvalues.map(|v| v.max(0.0).sqrt());
            eig.eigenvectors * DMatrix::from_diagonal(&lam)
        }
    };
    DMatrix::from_diagonal(&sd) * l
}

/// The fitted 1/sqrt(f) ladder for `(qc, ql)`, fitted once per process:
/// the fit is a deterministic function of its two arguments and costs
/// milliseconds, while a scenario holds many channels of one shape (the 12
/// GRS channels share a corner) and a campaign builds them per loop.
fn sqrt_ladder(qc: f64, ql: f64) -> (Vec<(f64, f64)>, f64) {
    type Fits = std::collections::HashMap<(u64, u64), (Vec<(f64, f64)>, f64)>;
    static FITS: std::sync::Mutex<Option<Fits>> = std::sync::Mutex::new(None);
    let key = (qc.to_bits(), ql.to_bits());
    let cached = |fits: &Option<Fits>| fits.as_ref().and_then(|m| m.get(&key).cloned());
    if let Some(fit) = cached(&FITS.lock().unwrap_or_else(|e| e.into_inner())) {
        return fit;
    }
    // Fit outside the lock (two threads may fit the same key once each:
    // same result, either is kept).
    let fit = fit_sqrt_ladder(qc, ql);
    let mut fits = FITS.lock().unwrap_or_else(|e| e.into_inner());
    let map = fits.get_or_insert_with(Default::default);
    if map.len() < 4096 {
        map.insert(key, fit.clone());
    }
    fit
}

/// Fit `k prod (u + zeta_i)/(u + pi_i)` to `1 + sqrt(qc / (u + ql))` in
/// log magnitude (Levenberg-Marquardt on log parameters). Returns the
/// `(q_pole, q_zero)` pairs and `k`.
fn fit_sqrt_ladder(qc: f64, ql: f64) -> (Vec<(f64, f64)>, f64) {
    let target = |u: f64| (1.0 + (qc / (u + ql)).sqrt()).ln();
    // The red region spans f_low .. ~30 corner (where the target is 0.14 dB).
    let u_top = (900.0 * qc).min(4.0);
    let decades_u = (u_top / ql).log10().max(0.5);
    let n = ((decades_u).ceil() as usize + 1).clamp(2, 40);
    // Grid: log u from ql/100 to Nyquist (u = 4), ~25 points per decade.
    let (lo, hi) = ((ql / 100.0).ln(), 4f64.ln());
    let m = (((hi - lo) / std::f64::consts::LN_10) * 25.0).ceil() as usize + 2;
    let us: Vec<f64> = (0..m)
        .map(|k| (lo + (hi - lo) * k as f64 / (m - 1) as f64).exp())
        .collect();
    let ts: Vec<f64> = us.iter().map(|&u| target(u)).collect();
    // Initial ladder: poles/zeros alternating, evenly spaced in log u.
    let step = (u_top / ql).ln() / n as f64;
    let mut theta = vec![0.0; 1 + 2 * n];
    for i in 0..n {
        theta[1 + 2 * i] = ql.ln() + step * i as f64;
        theta[2 + 2 * i] = ql.ln() + step * (i as f64 + 0.5);
    }
    let residuals = |th: &[f64], r: &mut [f64]| {
        for (k, &u) in us.iter().enumerate() {
            let mut v = th[0];
            for i in 0..n {
                v += (u + th[2 + 2 * i].exp()).ln() - (u + th[1 + 2 * i].exp()).ln();
            }
            r[k] = v - ts[k];
        }
    };
    let np = theta.len();
    let mut r = vec![0.0; m];
    residuals(&theta, &mut r);
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let mut jac = DMatrix::<f64>::zeros(m, np);
    for _ in 0..300 {
        for (k, &u) in us.iter().enumerate() {
            jac[(k, 0)] = 1.0;
            for i in 0..n {
                let pi = theta[1 + 2 * i].exp();
                let zi = theta[2 + 2 * i].exp();
                jac[(k, 1 + 2 * i)] = -pi / (u + pi);
                jac[(k, 2 + 2 * i)] = zi / (u + zi);
            }
        }
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * DVector::from_column_slice(&r);
        let mut improved = false;
        for _ in 0..20 {
            let mut h = jtj.clone();
            for i in 0..np {
                h[(i, i)] += lambda * (jtj[(i, i)] + 1e-12);
            }
            let Some(step) = h.lu().solve(&(-&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = theta.iter().zip(step.iter()).map(|(t, s)| t + s).collect();
            let mut rt = vec![0.0; m];
            residuals(&trial, &mut rt);
            let ct: f64 = rt.iter().map(|v| v * v).sum();
            if ct.is_finite() && ct < cost {
                let rel = (cost - ct) / cost.max(1e-300);
                theta = trial;
                r = rt;
                cost = ct;
                lambda = (lambda / 3.0).max(1e-12);
                improved = rel > 1e-10;
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    let k = theta[0].exp();
    let sections = (0..n)
        .map(|i| (theta[1 + 2 * i].exp(), theta[2 + 2 * i].exp()))
        .collect();
    (sections, k)
}
