//! A batch of named sources, each on its own deterministic stream.

use crate::source::CornerNoise;
use crate::stream::{stream_rng, StreamRng};

/// Named noise channels of one realisation, each with its own stream
/// `stream_rng(seed, realization, name)`; generating one channel never
/// changes the numbers of another.
#[derive(Debug, Clone)]
pub struct NoiseBank {
    seed: u64,
    realization: u64,
    names: Vec<String>,
    sources: Vec<CornerNoise>,
    rngs: Vec<StreamRng>,
}

impl NoiseBank {
    /// An empty bank for realisation `realization` of master seed `seed`.
    pub fn new(seed: u64, realization: u64) -> Self {
        Self {
            seed,
            realization,
            names: Vec::new(),
            sources: Vec::new(),
            rngs: Vec::new(),
        }
    }

    /// Add channel `name` driven by `source` (a fresh, unstarted copy is
    /// fine: it starts from its stationary state on first use).
    pub fn push(&mut self, name: &str, source: CornerNoise) {
        self.rngs
            .push(stream_rng(self.seed, self.realization, name));
        self.names.push(name.to_owned());
        self.sources.push(source);
    }

    /// Number of channels.
    pub fn len(&self) -> usize {
        self.sources.len()
    }

    /// Whether the bank has no channel.
    pub fn is_empty(&self) -> bool {
        self.sources.is_empty()
    }

    /// Channel names, in insertion order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The sources, in insertion order.
    pub fn sources(&self) -> &[CornerNoise] {
        &self.sources
    }

    /// Fill the next `block = out.len() / len()` samples of every channel,
    /// channel-major: channel `c` occupies `out[c * block..(c + 1) * block]`.
    ///
    /// # Panics
    /// If `out.len()` is not a multiple of the channel count.
    pub fn fill_block(&mut self, out: &mut [f64]) {
        if self.is_empty() {
            return;
        }
        assert_eq!(
            out.len() % self.len(),
            0,
            "NoiseBank::fill_block: out.len() must be a multiple of len()"
        );
        let block = out.len() / self.len();
        for ((chunk, src), rng) in out
            .chunks_mut(block)
            .zip(&mut self.sources)
            .zip(&mut self.rngs)
        {
            src.fill(rng, chunk);
        }
    }

    /// The next sample of every channel, in insertion order.
    pub fn next_sample(&mut self, out: &mut [f64]) {
        for ((o, src), rng) in out.iter_mut().zip(&mut self.sources).zip(&mut self.rngs) {
            *o = src.next(rng);
        }
    }
}
