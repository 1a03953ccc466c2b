//! Deterministic random streams keyed by (seed, realisation, channel name).
//!
//! Every stream is a [`StreamRng`] whose state is derived from
//! `(seed, realization, name)` by a SplitMix64 chain written here (so it is
//! pinned: unlike `std`'s `DefaultHasher` it never changes between Rust
//! releases). The numbers a channel sees depend only on those three keys:
//! not on thread count, generation order or which other channels exist.
//!
//! [`StreamRng`] is a SplitMix64-style Weyl-sequence generator: output `n`
//! is the SplitMix64 finaliser of `base + n * gamma`, with `base` and the
//! odd increment `gamma` both taken from the 128-bit stream key (the
//! increment conditioned as in Steele, Lea and Flood 2014, so it has
//! enough bit transitions). Each step is an addition and a mix with no
//! long dependency chain, about twice as fast as the PCG64 it replaced.
//! Normal samples come from [`standard_normal`], a 256-layer ziggurat
//! (Marsaglia and Tsang 2000) written here: exact, one `u64` per sample
//! 99 % of the time.
//!
//! ```
//! use dfacs_noise::{fill_standard_normal, stream_rng};
//! let mut a = [0.0; 4];
//! let mut b = [0.0; 4];
//! fill_standard_normal(&mut stream_rng(7, 0, "x1_ifo"), &mut a);
//! fill_standard_normal(&mut stream_rng(7, 0, "x1_ifo"), &mut b);
//! assert_eq!(a, b);
//! ```

use rand::Rng;

/// The pinned generator behind every stream (see the module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StreamRng {
    state: u64,
    gamma: u64,
}

/// The SplitMix64 finaliser (Stafford's "Mix13" variant).
#[inline(always)]
fn mix64(z: u64) -> u64 {
    let z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl StreamRng {
    /// The stream of a 128-bit key: `base` from the high word, the
    /// increment from the low word, made odd and, when it has fewer than
    /// 24 bit transitions, flipped in alternate bits.
    pub fn new(key: u128) -> Self {
        let base = (key >> 64) as u64;
        let mut gamma = mix64(key as u64) | 1;
        if (gamma ^ (gamma >> 1)).count_ones() < 24 {
            gamma ^= 0xAAAA_AAAA_AAAA_AAAA;
        }
        StreamRng { state: base, gamma }
    }

    /// Next 64 random bits.
    #[inline(always)]
    pub fn next_bits(&mut self) -> u64 {
        self.state = self.state.wrapping_add(self.gamma);
        mix64(self.state)
    }
}

impl rand::RngCore for StreamRng {
    #[inline]
    fn next_u32(&mut self) -> u32 {
        (self.next_bits() >> 32) as u32
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.next_bits()
    }

    fn fill_bytes(&mut self, dst: &mut [u8]) {
        for chunk in dst.chunks_mut(8) {
            let b = self.next_bits().to_le_bytes();
            chunk.copy_from_slice(&b[..chunk.len()]);
        }
    }
}

/// One SplitMix64 step: advance `state` by the golden-ratio increment and
/// return the mixed output (Steele, Lea and Flood 2014 finaliser).
#[inline]
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Stable 128-bit key of `(seed, realization, name)`.
///
/// The name is absorbed in little-endian 8-byte words, then its length, so
/// `"ab"` and `"ab\0"` differ. Any change to this function changes every
/// simulated number: it is covered by a pinned-value test.
pub fn stream_key(seed: u64, realization: u64, name: &str) -> u128 {
    let mut s = seed;
    let mut h = splitmix64(&mut s);
    let mut absorb = |word: u64, h: &mut u64| {
        s ^= word.wrapping_add(*h);
        *h = splitmix64(&mut s);
    };
    absorb(realization, &mut h);
    for chunk in name.as_bytes().chunks(8) {
        let mut w = [0u8; 8];
        w[..chunk.len()].copy_from_slice(chunk);
        absorb(u64::from_le_bytes(w), &mut h);
    }
    absorb(name.len() as u64 ^ 0xA5A5_A5A5_0000_0000, &mut h);
    let hi = splitmix64(&mut s);
    let lo = splitmix64(&mut s);
    (u128::from(hi) << 64) | u128::from(lo)
}

/// The random stream of channel `name` in realisation `realization` of the
/// Monte Carlo run with master seed `seed`.
pub fn stream_rng(seed: u64, realization: u64, name: &str) -> StreamRng {
    StreamRng::new(stream_key(seed, realization, name))
}

/// Number of ziggurat layers.
const LAYERS: usize = 256;
/// Start of the tail (right edge of the base layer) for 256 layers.
const ZIG_R: f64 = 3.654_152_885_361_009;
/// Area of every layer (base layer including the tail), for 256 layers.
const ZIG_V: f64 = 0.004_928_673_233_99;

/// Ziggurat tables: layer `i` is `[0, x[i]] x [f[i], f[i + 1]]`, with
/// `x[0] = v / f(r)` (the base layer stands for the tail too),
/// `x[1] = r`, `x[256] = 0` and `f = exp(-x^2 / 2)`.
struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

fn density(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

fn ziggurat() -> &'static Ziggurat {
    static TABLES: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let mut x = [0.0; LAYERS + 1];
        x[0] = ZIG_V / density(ZIG_R);
        x[1] = ZIG_R;
        for i in 1..LAYERS - 1 {
            // Layer i has area v: x_i (f(x_{i+1}) - f(x_i)) = v.
            x[i + 1] = (-2.0 * (ZIG_V / x[i] + density(x[i])).ln()).sqrt();
        }
        x[LAYERS] = 0.0;
        let mut f = [0.0; LAYERS + 1];
        for i in 0..=LAYERS {
            f[i] = density(x[i]);
        }
        Ziggurat { x, f }
    })
}

/// Uniform in (-1, 1) from the top 52 bits: `(2k + 1) / 2^52 - 1`, exact,
/// symmetric (`k` and `2^52 - 1 - k` give opposite values), never 0 or +-1.
#[inline(always)]
fn signed_unit(bits: u64) -> f64 {
    ((bits >> 12) as f64 + 0.5) * (1.0 / (1u64 << 51) as f64) - 1.0
}

/// Uniform in (0, 1] from the top 53 bits.
#[inline(always)]
fn open_unit(bits: u64) -> f64 {
    ((bits >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
}

/// One sample from the ziggurat: layer from the low 8 bits, abscissa from
/// the top 52; outside the fast path, the tail (Marsaglia 1964) or the
/// wedge test, each drawing further words from `next`.
#[inline(always)]
fn ziggurat_sample(z: &Ziggurat, mut next: impl FnMut() -> u64) -> f64 {
    loop {
        let bits = next();
        if let Some(x) = ziggurat_word(z, bits, &mut next) {
            return x;
        }
    }
}

/// The ziggurat's verdict on one word `bits`: the fast path, else the
/// tail or the wedge test (drawing further words from `next`); `None` if
/// the wedge test rejects and the sampler must start again.
#[inline(always)]
fn ziggurat_word(z: &Ziggurat, bits: u64, next: &mut impl FnMut() -> u64) -> Option<f64> {
    let i = (bits & 0xff) as usize;
    let x = signed_unit(bits) * z.x[i];
    if x.abs() < z.x[i + 1] {
        return Some(x);
    }
    if i == 0 {
        // Tail beyond r: exponential proposals accepted with
        // probability exp(-t^2 / 2), the normal tail conditioned on |x| > r.
        loop {
            let t = -open_unit(next()).ln() / ZIG_R;
            let y = -open_unit(next()).ln();
            if 2.0 * y >= t * t {
                return Some(if x > 0.0 { ZIG_R + t } else { -(ZIG_R + t) });
            }
        }
    }
    // Wedge: accept under the density between the layer's heights.
    let u = open_unit(next());
    if z.f[i] + u * (z.f[i + 1] - z.f[i]) < density(x) {
        Some(x)
    } else {
        None
    }
}

/// Words per block of [`StreamRng::fill_normal`].
const WORDS: usize = 64;

/// The next `n <= WORDS` words after `state` and their fast-path
/// candidates: `x[j]` is word `j`'s abscissa, `ok[j]` whether the fast
/// path accepts it.
#[inline(always)]
fn candidates(
    z: &Ziggurat,
    (state, gamma, n): (u64, u64, usize),
    words: &mut [u64; WORDS],
    x: &mut [f64; WORDS],
    ok: &mut [bool; WORDS],
) {
    for j in 0..n.min(WORDS) {
        let w = mix64(state.wrapping_add(gamma.wrapping_mul(j as u64 + 1)));
        words[j] = w;
        let i = (w & 0xff) as usize;
        let v = signed_unit(w) * z.x[i];
        x[j] = v;
        ok[j] = v.abs() < z.x[i + 1];
    }
}

/// [`candidates`] compiled for AVX-512 (64-bit multiplies, conversions
/// and gathers in vectors). Integer arithmetic is exact and the one
/// floating-point multiplication is IEEE, so the results are the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq")]
fn candidates_avx512(
    z: &Ziggurat,
    key: (u64, u64, usize),
    words: &mut [u64; WORDS],
    x: &mut [f64; WORDS],
    ok: &mut [bool; WORDS],
) {
    candidates(z, key, words, x, ok);
}

/// Draw one standard normal sample (256-layer ziggurat over `rng`'s
/// 64-bit words).
#[inline]
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    ziggurat_sample(ziggurat(), || rng.next_u64())
}

/// Fill `out` with independent standard normal samples from `rng`
/// (the same numbers as as many [`standard_normal`] calls).
pub fn fill_standard_normal<R: Rng + ?Sized>(rng: &mut R, out: &mut [f64]) {
    let z = ziggurat();
    for v in out.iter_mut() {
        *v = ziggurat_sample(z, || rng.next_u64());
    }
}

impl StreamRng {
    /// [`fill_standard_normal`] for this generator (the same numbers),
    /// faster: the words of a block and their fast-path candidates are
    /// computed first, as independent vector operations (the generator is
    /// a counter, so word `k` ahead is `mix(state + k gamma)`), then the
    /// sequential sampler walks them, taking the rare slow path's extra
    /// words from the same sequence.
    pub fn fill_normal(&mut self, out: &mut [f64]) {
        let n = out.len();
        self.fill_normal_strided(out, (0, 1, n));
    }

    /// [`StreamRng::fill_normal`] of `count` samples written to
    /// `out[start + k * stride]`, `k = 0 .. count` (a column of a
    /// row-major block, without a separate scatter pass).
    ///
    /// # Panics
    /// If `out` is too short for the last sample.
    pub fn fill_normal_strided(
        &mut self,
        out: &mut [f64],
        (start, stride, count): (usize, usize, usize),
    ) {
        if count == 0 {
            return;
        }
        assert!(start + (count - 1) * stride < out.len(), "out too short");
        let z = ziggurat();
        let mut words = [0u64; WORDS];
        let mut x = [0.0; WORDS];
        let mut ok = [false; WORDS];
        #[cfg(target_arch = "x86_64")]
        let wide = std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq");
        let mut done = 0;
        while done < count {
            let n = (count - done).min(WORDS);
            let key = (self.state, self.gamma, n);
            #[cfg(target_arch = "x86_64")]
            if wide {
                // SAFETY: the CPU supports AVX-512F and DQ (checked above).
                unsafe { candidates_avx512(z, key, &mut words, &mut x, &mut ok) };
            } else {
                candidates(z, key, &mut words, &mut x, &mut ok);
            }
            #[cfg(not(target_arch = "x86_64"))]
            candidates(z, key, &mut words, &mut x, &mut ok);
            // Words consumed from this block (may run past its end).
            let mut used = 0usize;
            while used < n && done < count {
                // The run of accepted candidates, written at once.
                let end = ok[used..n].iter().position(|&o| !o).map_or(n, |p| used + p);
                let take = (end - used).min(count - done);
                for (t, &v) in x[used..used + take].iter().enumerate() {
                    out[start + (done + t) * stride] = v;
                }
                done += take;
                used += take;
                if used == n || done == count {
                    break;
                }
                let (state, gamma) = (self.state, self.gamma);
                let mut m = used as u64 + 1;
                let mut next = || {
                    m += 1;
                    mix64(state.wrapping_add(gamma.wrapping_mul(m)))
                };
                let v = match ziggurat_word(z, words[used], &mut next) {
                    Some(v) => v,
                    None => ziggurat_sample(z, &mut next),
                };
                out[start + done * stride] = v;
                done += 1;
                used = m as usize;
            }
            self.state = self
                .state
                .wrapping_add(self.gamma.wrapping_mul(used as u64));
        }
    }
}

/// Streams sampled side by side by [`fill_normal_lanes`] (at most).
const LANE_CHUNK: usize = 64;

/// One step of `n <= LANE_CHUNK` streams: each counter advances once,
/// `x[l]` is its word's fast-path candidate; returns the mask of the lanes
/// whose candidate the fast path rejects.
#[inline(always)]
fn lane_candidates(
    z: &Ziggurat,
    state: &mut [u64; LANE_CHUNK],
    gamma: &[u64; LANE_CHUNK],
    words: &mut [u64; LANE_CHUNK],
    x: &mut [f64],
) -> u64 {
    let n = x.len().min(LANE_CHUNK);
    for l in 0..n {
        let s = state[l].wrapping_add(gamma[l]);
        state[l] = s;
        words[l] = mix64(s);
    }
    lane_fast(z, words, x)
}

/// The fast-path half of [`lane_candidates`], compiled without wide
/// vectors on purpose: its two table look-ups per word are no slower as
/// scalar loads than as AVX-512 gathers.
#[inline(never)]
fn lane_fast(z: &Ziggurat, words: &[u64; LANE_CHUNK], x: &mut [f64]) -> u64 {
    let mut miss = 0u64;
    for (l, (x, &w)) in x.iter_mut().zip(words).enumerate() {
        let i = (w & 0xff) as usize;
        let v = signed_unit(w) * z.x[i];
        *x = v;
        miss |= u64::from(v.abs() >= z.x[i + 1]) << l;
    }
    miss
}

/// Lanes `lo .. lo + n` (`n <= LANE_CHUNK`) of [`fill_normal_lanes`]:
/// every step, one fast-path candidate per stream from its counter, all
/// lanes in one vector loop; the rare lanes that miss it finish on their
/// own stream with the scalar sampler.
#[inline(always)]
fn normal_lanes(
    z: &Ziggurat,
    rngs: &mut [StreamRng],
    out: &mut [f64],
    (lanes, lo): (usize, usize),
) {
    let n = (lanes - lo).min(LANE_CHUNK);
    let mut state = [0u64; LANE_CHUNK];
    let mut gamma = [0u64; LANE_CHUNK];
    let mut words = [0u64; LANE_CHUNK];
    for (l, rng) in rngs[lo..lo + n].iter().enumerate() {
        state[l] = rng.state;
        gamma[l] = rng.gamma;
    }
    for row in out.chunks_exact_mut(lanes) {
        let row = &mut row[lo..lo + n];
        let mut miss = lane_candidates(z, &mut state, &gamma, &mut words, row);
        while miss != 0 {
            let l = miss.trailing_zeros() as usize;
            miss &= miss - 1;
            let (s, g) = (&mut state[l], gamma[l]);
            let mut next = || {
                *s = s.wrapping_add(g);
                mix64(*s)
            };
            row[l] = match ziggurat_word(z, words[l], &mut next) {
                Some(v) => v,
                None => ziggurat_sample(z, &mut next),
            };
        }
    }
    for (l, rng) in rngs[lo..lo + n].iter_mut().enumerate() {
        rng.state = state[l];
    }
}

/// [`fill_normal_lanes`] compiled for AVX-512 (the same integer arithmetic
/// and IEEE multiplication, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq")]
fn fill_normal_lanes_avx512(z: &Ziggurat, rngs: &mut [StreamRng], out: &mut [f64]) {
    fill_normal_lanes_body(z, rngs, out);
}

#[inline(always)]
fn fill_normal_lanes_body(z: &Ziggurat, rngs: &mut [StreamRng], out: &mut [f64]) {
    let lanes = rngs.len();
    for lo in (0..lanes).step_by(LANE_CHUNK) {
        normal_lanes(z, rngs, out, (lanes, lo));
    }
}

/// Standard normal samples from several streams at once, in lane layout:
/// `out` is `steps x lanes` (sample `k` of stream `l` at `k * lanes + l`,
/// `lanes = rngs.len()`). Each stream draws exactly the numbers, and ends
/// in exactly the state, of [`StreamRng::fill_normal`] of `steps` samples
/// (the streams' counters advance side by side in vector lanes).
///
/// # Panics
/// If `rngs` is empty or `out.len()` is not a multiple of `rngs.len()`.
pub fn fill_normal_lanes(rngs: &mut [StreamRng], out: &mut [f64]) {
    assert!(
        !rngs.is_empty() && out.len().is_multiple_of(rngs.len()),
        "out is steps x lanes"
    );
    let z = ziggurat();
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512dq")
    {
        // SAFETY: the CPU supports AVX-512F and DQ (checked just above).
        unsafe { fill_normal_lanes_avx512(z, rngs, out) };
        return;
    }
    fill_normal_lanes_body(z, rngs, out);
}
