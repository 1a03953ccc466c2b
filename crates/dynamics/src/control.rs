//! SISO stabilisers for double integrators, discretised for the DFACS rate.
//!
//! Each of the 15 control coordinates is, once the MIMO controller has
//! decoupled its group, a double integrator from commanded coordinate
//! acceleration to coordinate. Its stabiliser is a lead with integral action
//! (a PID whose derivative is rolled off by the lead pole):
//!
//! `C(s) = k (1 + w_i/s) (1 + s/w_z) / (1 + s/w_p)`,
//!
//! with `w_z = w_c / sqrt(r)`, `w_p = w_c sqrt(r)` (lead ratio `r`, maximum
//! phase lead at the crossover `w_c`), `w_i = f_i w_c`, and `k` set so that
//! `|C(j w_c)| / w_c^2 = 1`. The paper's loops use `r = 12`, `f_i = 0.1`
//! ([`LEAD_RATIO`], [`INTEGRAL_FRACTION`]); a scenario can set both per
//! group (`[control.drag_free]`, `[control.attitude]`,
//! `[control.suspension]`). Every loop has integral action: drag-free and
//! attitude reject the DC solar-pressure force and torque, suspension the DC
//! self-gravity forces on the TMs. The commanded acceleration is
//! `-C(z) e`.
//!
//! Discretisation: the partial fractions `C(s) = K + R0/s + R1/(s + w_p)`
//! are mapped with the bilinear (Tustin) transform prewarped at `w_c`, each
//! first-order section in pole form `x+ = p x + e`, `y = g ((1 + p) x + e)`
//! (the integrator's pole is exactly 1: no cancellation near z = 1).

use std::f64::consts::PI;

/// Lead ratio `w_p / w_z` of the paper's loops (12 gives 57.8 deg of lead
/// at crossover).
pub const LEAD_RATIO: f64 = dfacs_scenario::LoopDesign::DEFAULT.lead_ratio;
/// Integral corner of the paper's loops, as a fraction of the crossover.
pub const INTEGRAL_FRACTION: f64 = dfacs_scenario::LoopDesign::DEFAULT.integral_fraction;

/// A discrete SISO controller in diagonal (parallel) form:
/// `x+ = diag(p) x + 1 e`, `y = c . x + d e`.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteSiso {
    /// Section poles.
    pub poles: Vec<f64>,
    /// Output weights of the sections.
    pub c: Vec<f64>,
    /// Direct feedthrough.
    pub d: f64,
}

impl DiscreteSiso {
    /// Frequency response at `freq_hz` for sample period `dt_s`.
    pub fn response(&self, freq_hz: f64, dt_s: f64) -> nalgebra::Complex<f64> {
        let z = nalgebra::Complex::from_polar(1.0, 2.0 * PI * freq_hz * dt_s);
        let mut h = nalgebra::Complex::new(self.d, 0.0);
        for (p, c) in self.poles.iter().zip(&self.c) {
            h += *c / (z - p);
        }
        h
    }
}

/// The continuous stabiliser for crossover `crossover_hz`, lead ratio
/// `lead_ratio` and integral corner `integral_fraction` of the crossover,
/// as `(K, R0, R1, w_p)` of `K + R0/s + R1/(s + w_p)`.
fn continuous(crossover_hz: f64, lead_ratio: f64, integral_fraction: f64) -> (f64, f64, f64, f64) {
    let wc = 2.0 * PI * crossover_hz;
    let wz = wc / lead_ratio.sqrt();
    let wp = wc * lead_ratio.sqrt();
    let wi = wc * integral_fraction;
    // Unit-gain shape (1 + wi/s)(1 + s/wz)/(1 + s/wp) = K1 (s+wi)(s+wz) / (s (s+wp)).
    let k1 = wp / wz;
    let s = nalgebra::Complex::new(0.0, wc);
    let shape = (1.0 + wi / s) * (1.0 + s / wz) / (1.0 + s / wp);
    let k = wc * wc / shape.norm();
    let big_k = k * k1;
    let r0 = big_k * wi * wz / wp;
    let r1 = -big_k * (wi - wp) * (wz - wp) / wp;
    (big_k, r0, r1, wp)
}

/// The stabiliser of a double integrator with crossover `crossover_hz`,
/// discretised at `dt_s`, with the paper's lead ratio and integral corner.
pub fn stabiliser(crossover_hz: f64, dt_s: f64) -> DiscreteSiso {
    designed_stabiliser(crossover_hz, LEAD_RATIO, INTEGRAL_FRACTION, dt_s)
}

/// The stabiliser of a double integrator with crossover `crossover_hz`,
/// lead ratio `lead_ratio` (`w_p / w_z`) and integral corner
/// `integral_fraction` of the crossover, discretised at `dt_s`.
pub fn designed_stabiliser(
    crossover_hz: f64,
    lead_ratio: f64,
    integral_fraction: f64,
    dt_s: f64,
) -> DiscreteSiso {
    let (k, r0, r1, wp) = continuous(crossover_hz, lead_ratio, integral_fraction);
    let wc = 2.0 * PI * crossover_hz;
    // Prewarped bilinear constant: s = c (z - 1)/(z + 1).
    let c = wc / (0.5 * wc * dt_s).tan();
    let mut poles = Vec::new();
    let mut out = Vec::new();
    let mut d = k;
    for (residue, a) in [(r0, 0.0), (r1, wp)] {
        // 1/(s + a) -> g (1 + z^-1) / (1 - p z^-1).
        let p = (c - a) / (c + a);
        let g = 1.0 / (c + a);
        poles.push(p);
        out.push(residue * g * (1.0 + p));
        d += residue * g;
    }
    // In x+ = p x + e, y = c x + d e form: the section output g((1+p) x + e)
    // with x[n] = w[n-1] is already that form.
    DiscreteSiso { poles, c: out, d }
}

/// Continuous-time loop gain `C(j w) / (j w)^2` (for tests and plots).
pub fn continuous_loop_gain(crossover_hz: f64, freq_hz: f64) -> nalgebra::Complex<f64> {
    let (k, r0, r1, wp) = continuous(crossover_hz, LEAD_RATIO, INTEGRAL_FRACTION);
    let s = nalgebra::Complex::new(0.0, 2.0 * PI * freq_hz);
    (k + r0 / s + r1 / (s + wp)) / (s * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuous_design_crosses_over_with_lead() {
        for fc in [1.5e-3, 0.2] {
            let l = continuous_loop_gain(fc, fc);
            assert!((l.norm() - 1.0).abs() < 1e-12);
            let pm = 180.0 + l.arg().to_degrees();
            // Lead asin((r-1)/(r+1)) minus the integral's atan(0.1).
            let expected = ((LEAD_RATIO - 1.0) / (LEAD_RATIO + 1.0))
                .asin()
                .to_degrees()
                - INTEGRAL_FRACTION.atan().to_degrees();
            assert!((pm - expected).abs() < 1e-9, "{pm} vs {expected}");
        }
    }

    #[test]
    fn tustin_matches_continuous_at_crossover() {
        // Prewarping makes the discrete response equal the continuous one at w_c.
        for (fc, dt) in [(0.2, 0.1), (1.5e-3, 0.1)] {
            let c = stabiliser(fc, dt);
            let s = nalgebra::Complex::new(0.0, 2.0 * PI * fc);
            let continuous = continuous_loop_gain(fc, fc) * s * s;
            let discrete = c.response(fc, dt);
            assert!(
                (discrete - continuous).norm() < 1e-9 * continuous.norm(),
                "{discrete} vs {continuous}"
            );
            assert_eq!(c.poles[0], 1.0, "integrator pole exactly at z = 1");
        }
    }
}
