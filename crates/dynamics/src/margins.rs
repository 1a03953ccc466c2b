//! Stability margins of each loop with all the others closed.
//!
//! Breaking loop i at its actuation channel: with a perturbation `d` added
//! to the applied actuation `u_i`, the closed-loop response is
//! `T = u_i / d = -L_i / (1 + L_i)`, so the loop gain with the others
//! closed is `L_i = -T / (1 + T)`, computed from the closed loop's
//! `loop_<cmd>` input and `act_<cmd>` output on a log frequency grid.

use nalgebra::Complex;

use crate::closed_loop::LOOPS;
use crate::{ClosedLoop, DynamicsError, LoopGroup};

/// Margins of one loop.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopMargins {
    /// The command that names the loop (`F_y1`, `N_X`, ...).
    pub command: &'static str,
    /// Its group.
    pub group: LoopGroup,
    /// Highest frequency where |L| falls through 1.
    pub crossover_hz: f64,
    /// 180 deg minus |arg L| at the crossover.
    pub phase_margin_deg: f64,
    /// Gain increase that destabilises: -20 log10 |L| at the first phase
    /// crossing of -180 deg above the crossover (infinite if none).
    pub gain_margin_db: f64,
    /// Gain decrease that destabilises (conditionally stable loops): 20 log10 |L|
    /// at the highest phase crossing below the crossover (infinite if none).
    pub lower_gain_margin_db: f64,
}

/// Margins of every loop of `cl` on `points_per_decade` log-spaced
/// frequencies from `f_min_hz` to 0.49 times the sample rate.
pub fn loop_margins(
    cl: &ClosedLoop,
    f_min_hz: f64,
    points_per_decade: usize,
) -> Result<Vec<LoopMargins>, DynamicsError> {
    let inputs = LOOPS
        .iter()
        .map(|(c, _)| cl.input(&format!("loop_{c}")))
        .collect::<Result<Vec<_>, _>>()?;
    let outputs = LOOPS
        .iter()
        .map(|(c, _)| cl.output(&format!("act_{c}")))
        .collect::<Result<Vec<_>, _>>()?;
    let f_max = 0.49 / cl.dt_s;
    let decades = (f_max / f_min_hz).log10();
    let n = (decades * points_per_decade as f64).ceil() as usize + 1;
    let freqs: Vec<f64> = (0..n)
        .map(|k| f_min_hz * 10f64.powf(decades * k as f64 / (n - 1) as f64))
        .collect();
    let mut gains: Vec<Vec<Complex<f64>>> = vec![Vec::with_capacity(n); LOOPS.len()];
    for &f in &freqs {
        let h = cl.frequency_response(&inputs, &outputs, f);
        for (i, g) in gains.iter_mut().enumerate() {
            let t = h[(i, i)];
            g.push(-t / (t + 1.0));
        }
    }
    Ok(LOOPS
        .iter()
        .zip(gains)
        .map(|((cmd, group), l)| margins_of(cmd.label(), *group, &freqs, &l))
        .collect())
}

fn margins_of(
    command: &'static str,
    group: LoopGroup,
    freqs: &[f64],
    l: &[Complex<f64>],
) -> LoopMargins {
    let lerp = |k: usize, t: f64| l[k] + (l[k + 1] - l[k]) * t;
    let flerp = |k: usize, t: f64| freqs[k] * (freqs[k + 1] / freqs[k]).powf(t);
    // Crossover: the last downward crossing of |L| = 1.
    let mut crossover = None;
    for k in 0..l.len() - 1 {
        let (a, b) = (l[k].norm().ln(), l[k + 1].norm().ln());
        if a >= 0.0 && b < 0.0 {
            crossover = Some((k, a / (a - b)));
        }
    }
    let (kc, tc) = crossover.unwrap_or((0, 0.0));
    let crossover_hz = flerp(kc, tc);
    let phase_margin_deg = 180.0 - lerp(kc, tc).arg().to_degrees().abs();
    // Crossings of the negative real axis.
    let mut gain_margin_db = f64::INFINITY;
    let mut lower_gain_margin_db = f64::INFINITY;
    for k in 0..l.len() - 1 {
        let (a, b) = (l[k].im, l[k + 1].im);
        if a == 0.0 || a.signum() == b.signum() {
            continue;
        }
        let t = a / (a - b);
        let at = lerp(k, t);
        if at.re >= 0.0 {
            continue;
        }
        let f = flerp(k, t);
        let db = 20.0 * at.norm().log10();
        if f > crossover_hz {
            gain_margin_db = gain_margin_db.min(-db);
        } else {
            lower_gain_margin_db = db;
        }
    }
    LoopMargins {
        command,
        group,
        crossover_hz,
        phase_margin_deg,
        gain_margin_db,
        lower_gain_margin_db,
    }
}
