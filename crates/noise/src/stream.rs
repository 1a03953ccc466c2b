//! Deterministic random streams keyed by (seed, realisation, channel name).
//!
//! Every stream is a [`StreamRng`] (PCG64-MCG, `rand_pcg::Pcg64Mcg`) whose
//! 128-bit state is derived from `(seed, realization, name)` by a SplitMix64
//! chain written here (so it is pinned: unlike `std`'s `DefaultHasher` it
//! never changes between Rust releases). The numbers a channel sees depend
//! only on those three keys: not on thread count, generation order or which
//! other channels exist.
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
use rand_distr::StandardNormal;

/// The pinned generator behind every stream.
pub type StreamRng = rand_pcg::Pcg64Mcg;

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

/// Draw one standard normal sample (ziggurat, `rand_distr::StandardNormal`).
#[inline]
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.sample(StandardNormal)
}

/// Fill `out` with independent standard normal samples from `rng`.
pub fn fill_standard_normal<R: Rng + ?Sized>(rng: &mut R, out: &mut [f64]) {
    for v in out.iter_mut() {
        *v = rng.sample(StandardNormal);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    #[test]
    fn splitmix64_reference_values() {
        // First outputs of SplitMix64 seeded with 0 (reference sequence of
        // the published algorithm).
        let mut s = 0u64;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(&mut s), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn stream_key_is_pinned() {
        // Pinned so an accidental change of the derivation is caught: every
        // stored Monte Carlo result depends on it.
        let mut r = stream_rng(1, 2, "x1_ifo");
        let first = r.next_u64();
        let again = stream_rng(1, 2, "x1_ifo").next_u64();
        assert_eq!(first, again);
        assert_eq!(stream_key(1, 2, "x1_ifo"), PINNED_KEY);
    }

    const PINNED_KEY: u128 = 69_314_140_455_965_819_695_639_019_621_385_801_436;

    #[test]
    fn keys_differ_for_near_names() {
        let k = |n: &str| stream_key(3, 0, n);
        assert_ne!(k("ab"), k("ab\0"));
        assert_ne!(k(""), k("\0"));
        assert_ne!(k("x1_ifo"), k("x2_ifo"));
        assert_ne!(stream_key(3, 0, "a"), stream_key(3, 1, "a"));
        assert_ne!(stream_key(3, 0, "a"), stream_key(4, 0, "a"));
    }
}
