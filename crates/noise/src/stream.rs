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
//! (Marsaglia and Tsang 2000) written here. A sample's first try takes 32
//! bits, half a word (8 for the layer, 24 for the abscissa), so two
//! samples share one `u64`, and 98.5 % of samples need nothing more; the
//! rare tail, wedge and later tries take whole words (52-bit abscissae).
//! The distribution is the normal one exactly, except that a first try's
//! abscissa lies on a grid of 2^-23 of its layer's width (at most 4.7e-7
//! in x, in the base layer), far below anything a spectrum or a moment of
//! a simulation can see.
//!
//! The normal sampler changed in the throughput round (issue 16): before,
//! every try took a whole word (one sample per `u64`). Results of a seed
//! from before that change differ in their digits, not in their
//! statistics.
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
    /// The high half of the last word [`rand::RngCore::next_u32`] split,
    /// not yet handed out.
    spare: Option<u32>,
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
        StreamRng {
            state: base,
            gamma,
            spare: None,
        }
    }

    /// Next 64 random bits (a fresh word: a spare half from
    /// [`rand::RngCore::next_u32`] stays for the next `next_u32`).
    #[inline(always)]
    pub fn next_bits(&mut self) -> u64 {
        self.state = self.state.wrapping_add(self.gamma);
        mix64(self.state)
    }
}

impl rand::RngCore for StreamRng {
    /// Half a word: the low half of a fresh word, then its high half.
    #[inline]
    fn next_u32(&mut self) -> u32 {
        match self.spare.take() {
            Some(half) => half,
            None => {
                let w = self.next_bits();
                self.spare = Some((w >> 32) as u32);
                w as u32
            }
        }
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

/// Uniform in (-1, 1) from the top 52 bits of a word: `(2k + 1) / 2^52 - 1`,
/// exact, symmetric (`k` and `2^52 - 1 - k` give opposite values), never
/// 0 or +-1.
#[inline(always)]
fn signed_unit(bits: u64) -> f64 {
    ((bits >> 12) as f64 + 0.5) * (1.0 / (1u64 << 51) as f64) - 1.0
}

/// [`signed_unit`] of a half word: `(2k + 1) / 2^24 - 1` from its top 24
/// bits (an `i32` conversion, which every vector level has).
#[inline(always)]
fn signed_unit_half(half: u32) -> f64 {
    (f64::from((half >> 8) as i32) + 0.5) * (1.0 / (1u32 << 23) as f64) - 1.0
}

/// Uniform in (0, 1] from the top 53 bits.
#[inline(always)]
fn open_unit(bits: u64) -> f64 {
    ((bits >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
}

/// A full-word try: layer from the low 8 bits, abscissa from the top 52.
#[inline(always)]
fn ziggurat_sample(z: &Ziggurat, mut next: impl FnMut() -> u64) -> f64 {
    loop {
        let bits = next();
        let i = (bits & 0xff) as usize;
        let x = signed_unit(bits) * z.x[i];
        if x.abs() < z.x[i + 1] {
            return x;
        }
        if let Some(x) = ziggurat_slow(z, (i, x), &mut next) {
            return x;
        }
    }
}

/// The first try of a sample, from a half word: layer from its low 8
/// bits, abscissa from its top 24.
#[inline(always)]
fn half_candidate(z: &Ziggurat, half: u32) -> (usize, f64) {
    let i = (half & 0xff) as usize;
    (i, signed_unit_half(half) * z.x[i])
}

/// A sample whose first try `(layer, x)` (from a half word) left the fast
/// path: the tail or the wedge test, then, if the wedge rejects, full-word
/// tries ([`ziggurat_sample`]), all drawing words from `next`.
#[inline(always)]
fn finish_slow(z: &Ziggurat, candidate: (usize, f64), mut next: impl FnMut() -> u64) -> f64 {
    match ziggurat_slow(z, candidate, &mut next) {
        Some(x) => x,
        None => ziggurat_sample(z, next),
    }
}

/// The verdict on a try `(layer i, abscissa x)` outside the fast path:
/// the tail (Marsaglia 1964) in the base layer, else the wedge test, each
/// drawing further words from `next`; `None` if the wedge rejects.
#[inline(always)]
fn ziggurat_slow(
    z: &Ziggurat,
    (i, x): (usize, f64),
    next: &mut impl FnMut() -> u64,
) -> Option<f64> {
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

/// Draw one standard normal sample: a 256-layer ziggurat whose first try
/// takes 32 bits (`rng.next_u32()`, half a [`StreamRng`] word) and whose
/// rare slow path and later tries take whole 64-bit words
/// (`rng.next_u64()`).
#[inline]
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let z = ziggurat();
    let (i, x) = half_candidate(z, rng.next_u32());
    if x.abs() < z.x[i + 1] {
        return x;
    }
    finish_slow(z, (i, x), || rng.next_u64())
}

/// Fill `out` with independent standard normal samples from `rng`
/// (the same numbers as as many [`standard_normal`] calls).
pub fn fill_standard_normal<R: Rng + ?Sized>(rng: &mut R, out: &mut [f64]) {
    for v in out.iter_mut() {
        *v = standard_normal(rng);
    }
}

/// Words per block of [`StreamRng::fill_normal`].
const WORDS: usize = 32;

/// A block's first tries: the next `n <= WORDS` words after `state`, each
/// split into its low half (`lo`, the earlier sample) and its high half
/// (`hi`); `x` is a half's fast-path candidate, `ok_lo` and `ok_hi`
/// whether the fast path accepts it.
struct HalfBlock {
    lo: [u32; WORDS],
    hi: [u32; WORDS],
    x_lo: [f64; WORDS],
    x_hi: [f64; WORDS],
    ok_lo: [bool; WORDS],
    ok_hi: [bool; WORDS],
}

impl HalfBlock {
    const EMPTY: HalfBlock = HalfBlock {
        lo: [0; WORDS],
        hi: [0; WORDS],
        x_lo: [0.0; WORDS],
        x_hi: [0.0; WORDS],
        ok_lo: [false; WORDS],
        ok_hi: [false; WORDS],
    };
}

/// Fill `b` with the fast-path tries of the `n` words after `state`
/// (independent vector operations: word `j` ahead is
/// `mix(state + (j + 1) gamma)`).
#[inline(always)]
fn half_block(z: &Ziggurat, (state, gamma, n): (u64, u64, usize), b: &mut HalfBlock) {
    let n = n.min(WORDS);
    for j in 0..n {
        let w = mix64(state.wrapping_add(gamma.wrapping_mul(j as u64 + 1)));
        b.lo[j] = w as u32;
        b.hi[j] = (w >> 32) as u32;
    }
    for j in 0..n {
        let (i, v) = half_candidate(z, b.lo[j]);
        b.x_lo[j] = v;
        b.ok_lo[j] = v.abs() < z.x[i + 1];
        let (i, v) = half_candidate(z, b.hi[j]);
        b.x_hi[j] = v;
        b.ok_hi[j] = v.abs() < z.x[i + 1];
    }
}

/// [`half_block`] compiled for AVX2 (integer arithmetic is exact and the
/// one floating-point multiplication is IEEE: the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn half_block_avx2(z: &Ziggurat, key: (u64, u64, usize), b: &mut HalfBlock) {
    half_block(z, key, b);
}

/// Whether [`half_block`] and the lane sampler run their AVX2 builds.
#[inline]
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl StreamRng {
    /// [`fill_standard_normal`] for this generator (the same numbers),
    /// faster: a block's words and the fast-path tries of their halves are
    /// computed first, as independent vector operations (the generator is
    /// a counter, so word `k` ahead is `mix(state + k gamma)`), then the
    /// sequential sampler walks them, taking the rare slow path's whole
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
    pub fn fill_normal_strided(&mut self, out: &mut [f64], column: (usize, usize, usize)) {
        self.fill_strided_at(out, column, has_avx2());
    }

    /// [`StreamRng::fill_normal_strided`] with the AVX2 build of the block
    /// step if `avx2` (the CPU must have it) or the portable one.
    fn fill_strided_at(
        &mut self,
        out: &mut [f64],
        (start, stride, count): (usize, usize, usize),
        avx2: bool,
    ) {
        if count == 0 {
            return;
        }
        assert!(start + (count - 1) * stride < out.len(), "out too short");
        let z = ziggurat();
        let mut done = 0;
        // The half word the last call left comes first.
        if self.spare.is_some() {
            out[start] = standard_normal(self);
            done = 1;
        }
        let mut b = HalfBlock::EMPTY;
        while done < count {
            let n = (count - done).div_ceil(2).min(WORDS);
            let key = (self.state, self.gamma, n);
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the callers pass avx2 only when has_avx2() holds.
                unsafe { half_block_avx2(z, key, &mut b) };
            } else {
                half_block(z, key, &mut b);
            }
            #[cfg(not(target_arch = "x86_64"))]
            {
                let _ = avx2;
                half_block(z, key, &mut b);
            }
            let (state, gamma) = (self.state, self.gamma);
            // Words consumed from the counter since `state` (slow paths
            // may take words past the block's end).
            let mut used = 0usize;
            // A half's sample: its fast-path candidate, or the slow path
            // drawing the words after the `used` ones.
            let sample = |(ok, x, half): (bool, f64, u32), used: &mut usize| {
                if ok {
                    return x;
                }
                finish_slow(z, half_candidate(z, half), || {
                    *used += 1;
                    mix64(state.wrapping_add(gamma.wrapping_mul(*used as u64)))
                })
            };
            while used < n && done < count {
                // The run of words whose two halves both pass, in pairs.
                let pairs = (count - done) / 2;
                let end = (used..n)
                    .position(|j| !(b.ok_lo[j] && b.ok_hi[j]))
                    .map_or(n, |p| used + p)
                    .min(used + pairs);
                for j in used..end {
                    out[start + done * stride] = b.x_lo[j];
                    out[start + (done + 1) * stride] = b.x_hi[j];
                    done += 2;
                }
                used = end;
                if used == n || done == count {
                    break;
                }
                // A word with a slow half, or the last sample of the call.
                let j = used;
                used += 1;
                out[start + done * stride] = sample((b.ok_lo[j], b.x_lo[j], b.lo[j]), &mut used);
                done += 1;
                if done == count {
                    self.spare = Some(b.hi[j]);
                    break;
                }
                out[start + done * stride] = sample((b.ok_hi[j], b.x_hi[j], b.hi[j]), &mut used);
                done += 1;
            }
            self.state = state.wrapping_add(gamma.wrapping_mul(used as u64));
        }
    }
}

/// The fast-path tries of one row of `N` lanes from their half words
/// `halves` into `row`; returns the mask of the lanes the fast path
/// rejects.
#[inline(always)]
fn lane_fast<const N: usize>(z: &Ziggurat, halves: &[u32; N], row: &mut [f64; N]) -> u64 {
    let mut u = [0.0; N];
    for l in 0..N {
        u[l] = signed_unit_half(halves[l]);
    }
    let mut miss = 0u64;
    for l in 0..N {
        let i = (halves[l] & 0xff) as usize;
        let v = u[l] * z.x[i];
        row[l] = v;
        miss |= u64::from(v.abs() >= z.x[i + 1]) << l;
    }
    miss
}

/// Finish the lanes of `row` in `miss` on their own streams (the slow
/// path's whole words from each lane's counter).
#[inline(always)]
fn lane_slow<const N: usize>(
    z: &Ziggurat,
    mut miss: u64,
    halves: &[u32; N],
    row: &mut [f64; N],
    (state, gamma): (&mut [u64; N], &[u64; N]),
) {
    while miss != 0 {
        let l = miss.trailing_zeros() as usize;
        miss &= miss - 1;
        let (s, g) = (&mut state[l], gamma[l]);
        row[l] = finish_slow(z, half_candidate(z, halves[l]), || {
            *s = s.wrapping_add(g);
            mix64(*s)
        });
    }
}

/// Lanes `lo .. lo + N` (`N` of 1, 2, 4 or 8) of [`fill_normal_lanes`]
/// over pairs of rows, no stream holding a spare half: each pair, one word
/// per stream from its counter, its low half the first row's try and its
/// high half the second's, all `N` lanes in fixed-length vector loops; the
/// rare lanes that miss the fast path finish on their own stream, the
/// first row's before the second's (the sequential order of each stream).
#[inline(always)]
fn normal_lane_pairs<const N: usize>(
    z: &Ziggurat,
    rngs: &mut [StreamRng],
    out: &mut [f64],
    (lanes, lo): (usize, usize),
) {
    let mut state = [0u64; N];
    let mut gamma = [0u64; N];
    let mut low = [0u32; N];
    let mut high = [0u32; N];
    for (l, rng) in rngs[lo..lo + N].iter().enumerate() {
        state[l] = rng.state;
        gamma[l] = rng.gamma;
    }
    for pair in out.chunks_exact_mut(2 * lanes) {
        let (first, second) = pair.split_at_mut(lanes);
        let first: &mut [f64; N] = (&mut first[lo..lo + N]).try_into().expect("N lanes");
        let second: &mut [f64; N] = (&mut second[lo..lo + N]).try_into().expect("N lanes");
        for l in 0..N {
            let s = state[l].wrapping_add(gamma[l]);
            state[l] = s;
            let w = mix64(s);
            low[l] = w as u32;
            high[l] = (w >> 32) as u32;
        }
        let miss_first = lane_fast(z, &low, first);
        let miss_second = lane_fast(z, &high, second);
        if (miss_first | miss_second) != 0 {
            lane_slow(z, miss_first, &low, first, (&mut state, &gamma));
            lane_slow(z, miss_second, &high, second, (&mut state, &gamma));
        }
    }
    for (l, rng) in rngs[lo..lo + N].iter_mut().enumerate() {
        rng.state = state[l];
    }
}

/// [`normal_lane_pairs`] over every lane, in fixed-width groups of 8
/// (then 4, 2, 1 for the rest), whose loops the compiler unrolls.
#[inline(always)]
fn lane_pairs_body(z: &Ziggurat, rngs: &mut [StreamRng], out: &mut [f64]) {
    let lanes = rngs.len();
    let mut lo = 0;
    while lo < lanes {
        let key = (lanes, lo);
        lo += match lanes - lo {
            8.. => {
                normal_lane_pairs::<8>(z, rngs, out, key);
                8
            }
            4.. => {
                normal_lane_pairs::<4>(z, rngs, out, key);
                4
            }
            2.. => {
                normal_lane_pairs::<2>(z, rngs, out, key);
                2
            }
            _ => {
                normal_lane_pairs::<1>(z, rngs, out, key);
                1
            }
        };
    }
}

/// [`lane_pairs_body`] compiled for AVX2 (the same integer arithmetic and
/// IEEE multiplication, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn lane_pairs_body_avx2(z: &Ziggurat, rngs: &mut [StreamRng], out: &mut [f64]) {
    lane_pairs_body(z, rngs, out);
}

/// Standard normal samples from several streams at once, in lane layout:
/// `out` is `steps x lanes` (sample `k` of stream `l` at `k * lanes + l`,
/// `lanes = rngs.len()`). Each stream draws exactly the numbers, and ends
/// in exactly the state, of [`StreamRng::fill_normal`] of `steps` samples
/// (the streams' counters advance side by side in vector lanes, two rows
/// per word).
///
/// # Panics
/// If `rngs` is empty or `out.len()` is not a multiple of `rngs.len()`.
pub fn fill_normal_lanes(rngs: &mut [StreamRng], out: &mut [f64]) {
    fill_lanes_at(rngs, out, has_avx2());
}

/// [`fill_normal_lanes`] with the AVX2 builds if `avx2` (the CPU must have
/// it) or the portable ones.
fn fill_lanes_at(rngs: &mut [StreamRng], out: &mut [f64], avx2: bool) {
    assert!(
        !rngs.is_empty() && out.len().is_multiple_of(rngs.len()),
        "out is steps x lanes"
    );
    let lanes = rngs.len();
    let steps = out.len() / lanes;
    if steps == 0 {
        return;
    }
    let spare = rngs[0].spare.is_some();
    if rngs.iter().any(|r| r.spare.is_some() != spare) {
        // Streams half a word apart: each on its own.
        for (l, rng) in rngs.iter_mut().enumerate() {
            rng.fill_strided_at(out, (l, lanes, steps), avx2);
        }
        return;
    }
    let mut rows = out;
    if spare {
        // Every stream's spare half is its first row.
        for (v, rng) in rows.iter_mut().zip(rngs.iter_mut()) {
            *v = standard_normal(rng);
        }
        rows = &mut rows[lanes..];
    }
    let whole = rows.len() / (2 * lanes) * (2 * lanes);
    let (pairs, last) = rows.split_at_mut(whole);
    let z = ziggurat();
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: the callers pass avx2 only when has_avx2() holds.
        unsafe { lane_pairs_body_avx2(z, rngs, pairs) };
    } else {
        lane_pairs_body(z, rngs, pairs);
    }
    #[cfg(not(target_arch = "x86_64"))]
    lane_pairs_body(z, rngs, pairs);
    // An odd last row: each stream keeps its word's high half.
    for (v, rng) in last.iter_mut().zip(rngs.iter_mut()) {
        *v = standard_normal(rng);
    }
}

/// The portable builds of [`StreamRng::fill_normal`] and
/// [`fill_normal_lanes`], whatever the CPU: for tests that compare them
/// with the dispatched (AVX2) builds, which must give the same bits.
#[doc(hidden)]
pub mod portable {
    use super::{fill_lanes_at, StreamRng};

    /// [`StreamRng::fill_normal`], portable build.
    pub fn fill_normal(rng: &mut StreamRng, out: &mut [f64]) {
        let n = out.len();
        rng.fill_strided_at(out, (0, 1, n), false);
    }

    /// [`super::fill_normal_lanes`], portable build.
    pub fn fill_normal_lanes(rngs: &mut [StreamRng], out: &mut [f64]) {
        fill_lanes_at(rngs, out, false);
    }
}
