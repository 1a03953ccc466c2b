//! Drives a closed loop's inputs: every scenario noise channel from its
//! generator (one pinned stream per seed, realisation and channel), plus
//! sine injections. Generators run beside the loop, a block of samples at a
//! time; realisation `first + r` fills column `r`.
//!
//! A block is generated channel by channel: each realisation's stream draws
//! its white samples, then the channel's filter runs over all realisations
//! at once ([`CornerNoise::filter_lanes`], realisations contiguous), which
//! is bit-for-bit each realisation's own [`CornerNoise::fill`].

use dfacs_noise::{fill_normal_lanes, stream_rng, CornerNoise, StreamRng};
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

use crate::{ClosedLoop, DynamicsError, InputSource};

/// Steps per generated block (small, so a block of every channel and
/// realisation stays in cache).
const BLOCK: usize = 64;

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
        .map_err(|e| DynamicsError::Noise(format!("channel `{}`: {e}", channel.name())))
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

/// Below this many realisations a channel filters each realisation on
/// its own (the scalar kernels keep the filter state in registers); from
/// it up, all realisations at once in vector lanes. Both give the same bits.
const LANES_FROM: usize = 4;

struct Channel {
    input: usize,
    /// The stepper column of each lane (`None`: lane `j` is column `j`).
    columns: Option<Vec<usize>>,
    /// The channel's source (its filter; the per-realisation states are
    /// in `states` or `singles`).
    template: CornerNoise,
    /// One stream per realisation.
    rngs: Vec<StreamRng>,
    /// Filter states, `order x R`, realisations contiguous (`None` until
    /// the first block draws them from the stationary distribution).
    states: Option<Vec<f64>>,
    /// Below [`LANES_FROM`] realisations: one started source each.
    singles: Vec<CornerNoise>,
    /// `BLOCK x R` samples, realisations contiguous.
    buffer: Vec<f64>,
}

impl Channel {
    /// Generates the next block: each stream draws its white samples (after
    /// its stationary start, the first time), then the filter runs over
    /// them, one realisation at a time or all at once.
    fn generate(&mut self) {
        let r = self.rngs.len();
        let mut white = [0.0; BLOCK];
        if r < LANES_FROM {
            if self.singles.is_empty() {
                for rng in &mut self.rngs {
                    let mut one = self.template.clone();
                    one.start_stationary(rng);
                    self.singles.push(one);
                }
            }
            for (j, (rng, one)) in self.rngs.iter_mut().zip(&mut self.singles).enumerate() {
                rng.fill_normal(&mut white);
                one.filter_in_place(&mut white);
                for (k, &v) in white.iter().enumerate() {
                    self.buffer[k * r + j] = v;
                }
            }
            return;
        }
        let states = self.states.get_or_insert_with(|| {
            let order = self.template.state().len();
            let mut st = vec![0.0; order * r];
            for (j, rng) in self.rngs.iter_mut().enumerate() {
                let mut one = self.template.clone();
                one.start_stationary(rng);
                for (i, &v) in one.state().iter().enumerate() {
                    st[i * r + j] = v;
                }
            }
            st
        });
        fill_normal_lanes(&mut self.rngs, &mut self.buffer);
        self.template.filter_lanes(states, r, &mut self.buffer);
    }
}

/// `dst.copy_from_slice(src)` for one row of lanes: for a batch of 8 a
/// fixed-size copy (two vector moves) instead of a call to memmove, which
/// is slow for 64 bytes (an element loop of unknown length becomes one
/// too).
#[inline(always)]
pub(crate) fn copy_lanes(dst: &mut [f64], src: &[f64]) {
    if dst.len() == 8 && src.len() == 8 {
        let d: &mut [f64; 8] = dst.try_into().expect("8 lanes");
        let s: &[f64; 8] = src.try_into().expect("8 lanes");
        *d = *s;
    } else {
        dst.copy_from_slice(src);
    }
}

/// The input source of a run: scenario noise and sine injections.
pub struct ScenarioDrive {
    channels: Vec<Channel>,
    /// The `inputs` of the last `fill_rows`, each channel's slot in it and
    /// the slots no channel writes in full (zeroed every step).
    slots: (Vec<usize>, Vec<Option<usize>>, Vec<usize>),
    /// Sines on every realisation.
    sines: Vec<Sine>,
    /// Sines on one realisation: (column, sine).
    column_sines: Vec<(usize, Sine)>,
    dt_s: f64,
    realizations: usize,
}

/// A generator for a noise channel at a rate and low-frequency limit (see
/// [`generator`]); [`ScenarioDrive::for_members`] takes one so a caller can
/// cache the filters it fits.
pub type GeneratorFn<'a> = dyn FnMut(&dfacs_scenario::NoiseChannel, f64, f64) -> Result<Option<CornerNoise>, DynamicsError>
    + 'a;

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
        let members: Vec<(u64, &Scenario)> = (0..realizations as u64)
            .map(|r| (first_realization + r, scenario))
            .collect();
        Self::for_members(cl, &members, seed, degraded, &mut |ch, fs, f_low| {
            generator(ch, fs, f_low)
        })
    }

    /// Noise for realisations of different scenarios stepping together on
    /// `cl` (a campaign's batch): column `r` is realisation `members[r].0`
    /// of scenario `members[r].1`, its channel `c` the stream
    /// `stream_rng(seed, members[r].0, c)` through that scenario's
    /// generator, exactly as [`ScenarioDrive::new`] makes it. The members
    /// whose channel has the same generator share vector lanes; `generator`
    /// supplies the generators (e.g. from a cache).
    pub fn for_members(
        cl: &ClosedLoop,
        members: &[(u64, &Scenario)],
        seed: u64,
        degraded: bool,
        generator: &mut GeneratorFn<'_>,
    ) -> Result<Self, DynamicsError> {
        // (channel name, generator shape) -> channel index.
        let mut groups: Vec<((dfacs_scenario::NoiseSource, [u64; 5]), usize)> = Vec::new();
        let mut channels: Vec<Channel> = Vec::new();
        for (column, &(index, scenario)) in members.iter().enumerate() {
            let fs = scenario.simulation().dfacs_rate_hz;
            let f_low = scenario.simulation().noise_low_freq_limit_hz;
            for ch in scenario.noise().channels(degraded) {
                let Some(template) = generator(&ch, fs, f_low)? else {
                    continue;
                };
                let sh = ch.shape;
                let key = (
                    ch.source,
                    [sh.floor, sh.corner_hz, sh.slope, fs, f_low].map(f64::to_bits),
                );
                let rng = stream_rng(seed, index, ch.name());
                match groups.iter().find(|(k, _)| *k == key) {
                    Some(&(_, c)) => {
                        let c = &mut channels[c];
                        c.rngs.push(rng);
                        c.columns.as_mut().expect("set below").push(column);
                    }
                    None => {
                        groups.push((key, channels.len()));
                        channels.push(Channel {
                            input: cl.input(&ch.source.input_name())?,
                            columns: Some(vec![column]),
                            template,
                            rngs: vec![rng],
                            states: None,
                            singles: Vec::new(),
                            buffer: Vec::new(),
                        });
                    }
                }
            }
        }
        // Lanes in column order (every member has the channel, as for one
        // scenario) need no column map.
        for c in &mut channels {
            c.buffer = vec![0.0; BLOCK * c.rngs.len()];
            if c.columns
                .as_ref()
                .is_some_and(|cols| cols.iter().copied().eq(0..members.len()))
            {
                c.columns = None;
            }
        }
        Ok(Self {
            channels,
            slots: (Vec::new(), Vec::new(), Vec::new()),
            sines: Vec::new(),
            column_sines: Vec::new(),
            dt_s: cl.dt_s,
            realizations: members.len(),
        })
    }

    /// No noise at all: only the sines added later.
    pub fn noiseless(cl: &ClosedLoop, realizations: usize) -> Self {
        Self {
            channels: Vec::new(),
            slots: (Vec::new(), Vec::new(), Vec::new()),
            sines: Vec::new(),
            column_sines: Vec::new(),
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

    /// Adds a sine on a named input of realisation (column) `column` only.
    pub fn add_sine_to(
        &mut self,
        cl: &ClosedLoop,
        column: usize,
        input: &str,
        amplitude: f64,
        freq_hz: f64,
    ) -> Result<(), DynamicsError> {
        if column >= self.realizations {
            return Err(DynamicsError::Noise(format!(
                "sine on column {column}: the drive has {} realisations",
                self.realizations
            )));
        }
        self.column_sines.push((
            column,
            Sine {
                input: cl.input(input)?,
                amplitude,
                freq_hz,
                phase_rad: 0.0,
            },
        ));
        Ok(())
    }

    /// The sines on every realisation, in the order they were added.
    pub fn sines(&self) -> &[Sine] {
        &self.sines
    }
}

impl ScenarioDrive {
    /// Generates the next block of every channel when `step` starts one.
    fn advance(&mut self, step: u64) -> usize {
        let k = step as usize % BLOCK;
        if k == 0 {
            self.channels.iter_mut().for_each(Channel::generate);
        }
        k
    }

    fn sine_value(&self, s: &Sine, step: u64) -> f64 {
        let t = step as f64 * self.dt_s;
        s.amplitude * (std::f64::consts::TAU * s.freq_hz * t + s.phase_rad).sin()
    }
}

impl InputSource for ScenarioDrive {
    fn fill(&mut self, step: u64, w: &mut DMatrix<f64>) {
        let k = self.advance(step);
        let r = self.realizations;
        for ch in &self.channels {
            let lanes = ch.rngs.len();
            let row = &ch.buffer[k * lanes..(k + 1) * lanes];
            match &ch.columns {
                None => (0..r).for_each(|j| w[(ch.input, j)] = row[j]),
                Some(cols) => {
                    for (&c, &v) in cols.iter().zip(row) {
                        w[(ch.input, c)] = v;
                    }
                }
            }
        }
        for s in &self.sines {
            let v = self.sine_value(s, step);
            for j in 0..r {
                w[(s.input, j)] += v;
            }
        }
        for (c, s) in &self.column_sines {
            w[(s.input, *c)] += self.sine_value(s, step);
        }
    }

    fn active_inputs(&self) -> Option<Vec<usize>> {
        let mut v: Vec<usize> = self
            .channels
            .iter()
            .map(|c| c.input)
            .chain(self.sines.iter().map(|s| s.input))
            .chain(self.column_sines.iter().map(|(_, s)| s.input))
            .collect();
        v.sort_unstable();
        v.dedup();
        Some(v)
    }

    fn fill_rows(&mut self, step: u64, inputs: &[usize], w: &mut [f64]) -> bool {
        let k = self.advance(step);
        let r = self.realizations;
        if self.slots.0 != inputs {
            let slots: Vec<Option<usize>> = self
                .channels
                .iter()
                .map(|ch| inputs.iter().position(|&i| i == ch.input))
                .collect();
            let full: Vec<usize> = self
                .channels
                .iter()
                .zip(&slots)
                .filter_map(|(ch, slot)| slot.filter(|_| ch.columns.is_none()))
                .collect();
            let zeroed = (0..inputs.len()).filter(|s| !full.contains(s)).collect();
            self.slots = (inputs.to_vec(), slots, zeroed);
        }
        for &slot in &self.slots.2 {
            w[slot * r..(slot + 1) * r].fill(0.0);
        }
        for (ch, slot) in self.channels.iter().zip(&self.slots.1) {
            if let Some(slot) = *slot {
                let lanes = ch.rngs.len();
                let (dst, src) = (
                    &mut w[slot * r..(slot + 1) * r],
                    &ch.buffer[k * lanes..(k + 1) * lanes],
                );
                match &ch.columns {
                    None => copy_lanes(dst, src),
                    Some(cols) => {
                        for (&c, &x) in cols.iter().zip(src) {
                            dst[c] = x;
                        }
                    }
                }
            }
        }
        for s in &self.sines {
            if let Some(slot) = inputs.iter().position(|&i| i == s.input) {
                let v = self.sine_value(s, step);
                w[slot * r..(slot + 1) * r].iter_mut().for_each(|x| *x += v);
            }
        }
        for (c, s) in &self.column_sines {
            if let Some(slot) = inputs.iter().position(|&i| i == s.input) {
                w[slot * r + c] += self.sine_value(s, step);
            }
        }
        true
    }
}
