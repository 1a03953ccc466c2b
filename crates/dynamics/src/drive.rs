//! Drives a closed loop's inputs: every scenario noise channel from its
//! generator (one pinned stream per seed, realisation and channel), plus
//! sine injections. Generators run beside the loop, a block of samples at a
//! time; realisation `first + r` fills column `r`.

use dfacs_noise::{stream_rng, CornerNoise, StreamRng};
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

use crate::{ClosedLoop, DynamicsError, InputSource};

const BLOCK: usize = 4096;

/// The generator of one scenario noise channel at `fs_hz`, flattened below
/// `f_low_hz`; `None` for a channel switched off (zero floor).
pub fn generator(
    channel: &dfacs_scenario::NoiseChannel,
    fs_hz: f64,
    f_low_hz: f64,
) -> Result<Option<CornerNoise>, DynamicsError> {
    let s = channel.shape;
    if s.floor == 0.0 {
        return Ok(None);
    }
    let source = if s.slope == 0.0 {
        CornerNoise::white(s.floor, fs_hz)
    } else {
        CornerNoise::new(s.floor, s.corner_hz, s.slope, fs_hz, f_low_hz)
    };
    source
        .map(Some)
        .map_err(|e| DynamicsError::Noise(format!("channel `{}`: {e}", channel.name)))
}

/// A sine `amplitude * sin(2 pi f t + phase)` on one input.
#[derive(Clone, Debug, PartialEq)]
pub struct Sine {
    /// Input index in the closed loop.
    pub input: usize,
    /// Amplitude in the input's unit.
    pub amplitude: f64,
    /// Frequency.
    pub freq_hz: f64,
    /// Phase at t = 0.
    pub phase_rad: f64,
}

struct Channel {
    input: usize,
    /// One generator and stream per realisation.
    generators: Vec<(CornerNoise, StreamRng)>,
    /// `BLOCK` samples per realisation, realisation-major.
    buffer: Vec<f64>,
}

/// The input source of a run: scenario noise and sine injections.
pub struct ScenarioDrive {
    channels: Vec<Channel>,
    sines: Vec<Sine>,
    dt_s: f64,
    realizations: usize,
}

impl ScenarioDrive {
    /// Noise on every scenario channel with a nonzero floor, for
    /// realisations `first_realization .. first_realization + realizations`.
    /// `degraded` applies the scenario's "degraded stability" thrust factors.
    pub fn new(
        cl: &ClosedLoop,
        scenario: &Scenario,
        seed: u64,
        first_realization: u64,
        realizations: usize,
        degraded: bool,
    ) -> Result<Self, DynamicsError> {
        let fs = scenario.simulation.dfacs_rate_hz;
        let f_low = scenario.simulation.noise_low_freq_limit_hz;
        let mut channels = Vec::new();
        for ch in scenario.noise.channels(degraded) {
            let Some(template) = generator(&ch, fs, f_low)? else {
                continue;
            };
            let generators = (0..realizations as u64)
                .map(|r| {
                    (
                        template.clone(),
                        stream_rng(seed, first_realization + r, &ch.name),
                    )
                })
                .collect();
            channels.push(Channel {
                input: cl.input(&format!("noise_{}", ch.name))?,
                generators,
                buffer: vec![0.0; BLOCK * realizations],
            });
        }
        Ok(Self {
            channels,
            sines: Vec::new(),
            dt_s: scenario.simulation.dt_s,
            realizations,
        })
    }

    /// No noise at all: only the sines added later.
    pub fn noiseless(cl: &ClosedLoop, realizations: usize) -> Self {
        Self {
            channels: Vec::new(),
            sines: Vec::new(),
            dt_s: cl.dt_s,
            realizations,
        }
    }

    /// Adds a sine on a named input (same in every realisation).
    pub fn add_sine(
        &mut self,
        cl: &ClosedLoop,
        input: &str,
        amplitude: f64,
        freq_hz: f64,
    ) -> Result<(), DynamicsError> {
        self.sines.push(Sine {
            input: cl.input(input)?,
            amplitude,
            freq_hz,
            phase_rad: 0.0,
        });
        Ok(())
    }

    /// The sines, in the order they were added.
    pub fn sines(&self) -> &[Sine] {
        &self.sines
    }
}

impl InputSource for ScenarioDrive {
    fn fill(&mut self, step: u64, w: &mut DMatrix<f64>) {
        let k = step as usize % BLOCK;
        for ch in &mut self.channels {
            if k == 0 {
                for (r, (gen, rng)) in ch.generators.iter_mut().enumerate() {
                    gen.fill(rng, &mut ch.buffer[r * BLOCK..(r + 1) * BLOCK]);
                }
            }
            for r in 0..self.realizations {
                w[(ch.input, r)] = ch.buffer[r * BLOCK + k];
            }
        }
        let t = step as f64 * self.dt_s;
        for s in &self.sines {
            let v = s.amplitude * (std::f64::consts::TAU * s.freq_hz * t + s.phase_rad).sin();
            for r in 0..self.realizations {
                w[(s.input, r)] += v;
            }
        }
    }
}
