//! The regime a claim of the paper rests on, from exact noise budgets.
//!
//! The paper's floor claims (E1's "the overall force level is significantly
//! decreased", E2's N_y2/N_z1 floor near 20 mHz) follow only where S/C
//! jitter, driven by thrust noise, sets the suspension commands: the
//! optimal scheme removes the S/C motion from the suspension, not the
//! suspension's own sensing noise. [`thrust_share`] is that premise as a
//! number: the fraction of an output's power in a band that comes from the
//! thrust channels (`thrust_F_*`, `thrust_N_*`), with the dominant source
//! named. Thrust noise `F_n` dominates a loop sensed with noise `n` where
//! `|1 + L(f)| < (f_c / f)^2`, `f_c = sqrt(F_n / (M n)) / (2 pi)`: heavy S/C,
//! quiet thrusters or high crossovers put the loops in the sensor regime.
//!
//! Thrust is not the only source of S/C jitter: the drag-free and attitude
//! loops move the S/C with their own sensing noise too (drag-free z follows
//! TM1's GRS z), and the optimal scheme removes that jitter from the
//! suspension as well. What it cannot remove is the suspension loop's own
//! noise: its sensors, its actuator, the TM's stray acceleration on that
//! axis. [`SourceShare::own_loop`] is that part, so `1 - own_loop` is the
//! S/C-jitter share, the part an isolating scheme can take away (on the
//! nominal scenario F_z2's thrust share is 0.07 but TM1's GRS z, through
//! drag-free jitter, brings 0.54, and the optimal scheme lowers its floor
//! by 56 %).

use crate::error::{ExperimentError, Result};
use dfacs_dynamics::{ClosedLoop, LoopOutput, ResponseMap};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::{NoiseSource, Scenario};
use rayon::prelude::*;

use crate::budget::Sources;

/// Log-spaced frequencies per band when integrating a share.
pub const BAND_POINTS: usize = 200;

/// Who sets an output's power in a band.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceShare {
    /// The closed-loop output.
    pub output: LoopOutput,
    /// The band, Hz (equal edges: one frequency).
    pub band_hz: [f64; 2],
    /// The output's power over the band, unit^2 (at one frequency: its
    /// PSD, unit^2/Hz).
    pub power: f64,
    /// Fraction of the band power from the thrust channels (0..1).
    pub thrust: f64,
    /// Fraction from the output's own suspension loop (its sensors, its
    /// actuation noise, the TM's stray acceleration on that axis; see
    /// [`own_loop_sources`]); NaN for an output that is no suspension
    /// command. `1 - own_loop` is the S/C-jitter share.
    pub own_loop: f64,
    /// The single source with the most power in the band (`None`: the
    /// scenario has no noise source switched on).
    pub dominant: Option<NoiseSource>,
    /// Its fraction of the band power.
    pub dominant_share: f64,
}

impl SourceShare {
    /// The S/C-jitter share, `1 - own_loop`.
    pub fn jitter(&self) -> f64 {
        1.0 - self.own_loop
    }

    /// `F_y1 jitter 0.10, thrust 0.10 (y1_grs 0.90)`.
    pub fn describe(&self) -> String {
        format!(
            "{} jitter {:.2}, thrust {:.2} ({} {:.2})",
            self.output,
            self.jitter(),
            self.thrust,
            self.dominant.map_or("-", NoiseSource::label),
            self.dominant_share
        )
    }
}

/// The noise channels of the suspension loop that commands `output`
/// (`F_y1`, `N_z2`, ...): the GRS and IFO readings of that TM coordinate,
/// its actuation noise `sus_<output>` and, for a force, the TM's stray
/// acceleration on that axis. `None` for an output that is no suspension
/// command.
pub fn own_loop_sources(output: LoopOutput) -> Option<Vec<NoiseSource>> {
    let LoopOutput::Command(command) = output else {
        return None;
    };
    let output = command.label();
    let (kind, axis) = output.split_once('_')?;
    let (letter, tm) = (axis.get(..1)?, axis.get(1..)?);
    if !matches!(tm, "1" | "2") {
        return None;
    }
    let coordinate = match (kind, letter) {
        ("F", "x" | "y" | "z") => letter,
        ("N", "x") => "theta",
        ("N", "y") => "eta",
        ("N", "z") => "phi",
        _ => return None,
    };
    let mut names = vec![
        format!("{coordinate}{tm}_grs"),
        format!("{coordinate}{tm}_ifo"),
        format!("sus_{output}"),
    ];
    if kind == "F" {
        names.push(format!("acc_{letter}{tm}"));
    }
    Some(
        names
            .iter()
            .filter_map(|n| NoiseSource::from_label(n))
            .collect(),
    )
}

/// The thrust share of each of `outputs` of the `scheme` loop over
/// `band_hz` (trapezoid in f over [`BAND_POINTS`] log-spaced frequencies;
/// equal edges: at that frequency), with the degraded thrust noise if
/// `degraded`.
pub fn thrust_share(
    scenario: &Scenario,
    scheme: SchemeKind,
    outputs: &[LoopOutput],
    band_hz: [f64; 2],
    degraded: bool,
) -> Result<Vec<SourceShare>> {
    let cl = ClosedLoop::new(scenario, scheme)?;
    thrust_share_of(&cl, scenario, outputs, band_hz, degraded)
}

/// [`thrust_share`] on a loop already built.
pub fn thrust_share_of(
    cl: &ClosedLoop,
    scenario: &Scenario,
    outputs: &[LoopOutput],
    band_hz: [f64; 2],
    degraded: bool,
) -> Result<Vec<SourceShare>> {
    let [lo, hi] = band_hz;
    if !(lo > 0.0 && hi >= lo && hi < 0.5 * scenario.simulation().dfacs_rate_hz) {
        return Err(ExperimentError::Analysis(format!(
            "band {lo}..{hi} Hz: expected 0 < low <= high < Nyquist"
        )));
    }
    let sources = Sources::new(cl, scenario, degraded)?;
    let indices: Vec<usize> = outputs.iter().map(|&o| cl.output_of(o)).collect();
    let map = ResponseMap::new(cl, &sources.inputs, &indices);
    let freqs: Vec<f64> = if hi > lo {
        crate::run::log_grid(lo, hi, BAND_POINTS)
    } else {
        vec![lo]
    };
    // Power per output and source, integrated over the band.
    let n_src = sources.sources.len();
    let mut power = vec![vec![0.0; n_src]; outputs.len()];
    let mut previous: Option<(f64, Vec<Vec<f64>>)> = None;
    // Each frequency's contributions (in parallel: each is independent),
    // then the trapezoid in frequency order.
    let per_freq: Vec<Vec<Vec<f64>>> = freqs
        .par_iter()
        .map(|&f| {
            let h = map.at(f);
            // Each source's PSD once, for every output.
            let source_psd: Vec<f64> = (0..n_src).map(|j| sources.psd(j, f)).collect();
            (0..outputs.len())
                .map(|o| {
                    (0..n_src)
                        .map(|j| h[(o, j)].norm_sqr() * source_psd[j])
                        .collect()
                })
                .collect()
        })
        .collect();
    for (&f, psd) in freqs.iter().zip(per_freq) {
        match &previous {
            None if freqs.len() == 1 => power = psd.clone(),
            Some((f0, p0)) => {
                for o in 0..outputs.len() {
                    for j in 0..n_src {
                        power[o][j] += 0.5 * (psd[o][j] + p0[o][j]) * (f - f0);
                    }
                }
            }
            None => {}
        }
        previous = Some((f, psd));
    }
    Ok(outputs
        .iter()
        .zip(&power)
        .map(|(output, p)| {
            let total: f64 = p.iter().sum();
            let thrust: f64 = sources
                .sources
                .iter()
                .zip(p)
                .filter(|(n, _)| n.is_thrust())
                .map(|(_, v)| v)
                .sum();
            let best = (0..n_src)
                .max_by(|&a, &b| p[a].total_cmp(&p[b]))
                .unwrap_or(0);
            let own_loop = own_loop_sources(*output).map_or(f64::NAN, |own| {
                sources
                    .sources
                    .iter()
                    .zip(p)
                    .filter(|(n, _)| own.contains(n))
                    .map(|(_, v)| v)
                    .sum::<f64>()
                    / total
            });
            SourceShare {
                output: *output,
                band_hz,
                power: total,
                thrust: thrust / total,
                own_loop,
                dominant: sources.sources.get(best).copied(),
                dominant_share: p.get(best).map_or(f64::NAN, |v| v / total),
            }
        })
        .collect())
}
