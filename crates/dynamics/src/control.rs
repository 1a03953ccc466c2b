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
//! A scenario may add a low-pass roll-off `R(s)` in series (order 1
//! `w_r/(s + w_r)`, order 2 the Butterworth), which steepens the loop's
//! fall above the crossover at the cost of its phase lag there.
//!
//! Discretisation: the partial fractions `C(s) = K + R0/s + R1/(s + w_p)`
//! are mapped with the bilinear (Tustin) transform prewarped at `w_c`, each
//! first-order section in pole form `x+ = p x + e`, `y = g ((1 + p) x + e)`
//! (the integrator's pole is exactly 1: no cancellation near z = 1). The
//! roll-off goes through the same map, as a state-space filter in series.

use std::f64::consts::{PI, SQRT_2};

/// Lead ratio `w_p / w_z` of the paper's loops (12 gives 57.8 deg of lead
/// at crossover).
pub const LEAD_RATIO: f64 = dfacs_scenario::LoopDesign::DEFAULT.lead_ratio;
/// Integral corner of the paper's loops, as a fraction of the crossover.
pub const INTEGRAL_FRACTION: f64 = dfacs_scenario::LoopDesign::DEFAULT.integral_fraction;

/// A discrete SISO controller: the stabiliser in diagonal (parallel) form,
/// `x+ = diag(p) x + 1 e`, `v = c . x + d e`, then an optional roll-off
/// low-pass in series, `r+ = A r + b v`, `y = c_r . r + d_r v`.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteSiso {
    /// Section poles.
    pub poles: Vec<f64>,
    /// Output weights of the sections.
    pub c: Vec<f64>,
    /// Direct feedthrough.
    pub d: f64,
    /// The roll-off in series (none in the paper's loops).
    pub roll_off: Option<DiscreteFilter>,
}

/// A small discrete single-input single-output filter in state-space form:
/// `r+ = a r + b v`, `y = c . r + d v`.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteFilter {
    /// State matrix (order x order).
    pub a: nalgebra::DMatrix<f64>,
    /// Input column.
    pub b: nalgebra::DVector<f64>,
    /// Output row.
    pub c: nalgebra::DVector<f64>,
    /// Direct feedthrough.
    pub d: f64,
}

impl DiscreteFilter {
    /// Frequency response at `freq_hz` for sample period `dt_s`:
    /// `d + c (zI - a)^-1 b`.
    pub fn response(&self, freq_hz: f64, dt_s: f64) -> nalgebra::Complex<f64> {
        let z = nalgebra::Complex::from_polar(1.0, 2.0 * PI * freq_hz * dt_s);
        let n = self.a.nrows();
        let m = nalgebra::DMatrix::from_fn(n, n, |i, j| {
            let diagonal = if i == j { z } else { 0.0.into() };
            diagonal - self.a[(i, j)]
        });
        let b = self.b.map(nalgebra::Complex::from);
        // Singular only on a pole of the filter (none on the unit circle
        // for the stable roll-offs built here): no value rather than a wrong one.
        let Some(x) = m.lu().solve(&b) else {
            return nalgebra::Complex::new(f64::NAN, f64::NAN);
        };
        let mut h = nalgebra::Complex::new(self.d, 0.0);
        for (ci, xi) in self.c.iter().zip(x.iter()) {
            h += *xi * *ci;
        }
        h
    }
}

impl DiscreteSiso {
    /// Frequency response at `freq_hz` for sample period `dt_s`.
    pub fn response(&self, freq_hz: f64, dt_s: f64) -> nalgebra::Complex<f64> {
        let z = nalgebra::Complex::from_polar(1.0, 2.0 * PI * freq_hz * dt_s);
        let mut h = nalgebra::Complex::new(self.d, 0.0);
        for (p, c) in self.poles.iter().zip(&self.c) {
            h += *c / (z - p);
        }
        match &self.roll_off {
            Some(r) => h * r.response(freq_hz, dt_s),
            None => h,
        }
    }

    /// Number of states: the sections and the roll-off's.
    pub fn order(&self) -> usize {
        self.poles.len() + self.roll_off.as_ref().map_or(0, |r| r.a.nrows())
    }
}

/// The continuous roll-off as `(A, B, C)` of a state-space with no direct
/// feedthrough: order 1 `w_r/(s + w_r)`, order 2 the Butterworth
/// `w_r^2/(s^2 + sqrt(2) w_r s + w_r^2)` in controllable form.
fn continuous_roll_off(
    roll_off: &dfacs_scenario::RollOff,
) -> (
    nalgebra::DMatrix<f64>,
    nalgebra::DVector<f64>,
    nalgebra::DVector<f64>,
) {
    let wr = 2.0 * PI * roll_off.corner_hz;
    match roll_off.order {
        1 => (
            nalgebra::DMatrix::from_element(1, 1, -wr),
            nalgebra::DVector::from_element(1, 1.0),
            nalgebra::DVector::from_element(1, wr),
        ),
        _ => (
            nalgebra::DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -wr * wr, -SQRT_2 * wr]),
            nalgebra::DVector::from_column_slice(&[0.0, 1.0]),
            nalgebra::DVector::from_column_slice(&[wr * wr, 0.0]),
        ),
    }
}

/// The bilinear image of `roll_off` under `s = k (z - 1)/(z + 1)`:
/// with `P = (I - A/k)^-1`, `a = P (I + A/k)`, `b = (2/k) P B`,
/// `c = C P`, `d = C P B / k`.
fn discrete_roll_off(roll_off: &dfacs_scenario::RollOff, k: f64) -> DiscreteFilter {
    let (a, b, c) = continuous_roll_off(roll_off);
    let n = a.nrows();
    let eye = nalgebra::DMatrix::<f64>::identity(n, n);
    let p = (&eye - &a / k)
        .try_inverse()
        .expect("I - A/k is invertible: the roll-off's poles are in the left half-plane");
    let pb = &p * &b;
    DiscreteFilter {
        a: &p * (&eye + &a / k),
        b: &pb * (2.0 / k),
        c: (c.transpose() * &p).transpose(),
        d: c.dot(&pb) / k,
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
    designed_stabiliser(crossover_hz, &dfacs_scenario::LoopDesign::DEFAULT, dt_s)
}

/// The stabiliser of a double integrator with crossover `crossover_hz` and
/// shape `design` (lead ratio `w_p / w_z`, integral corner as a fraction of
/// the crossover, optional roll-off), discretised at `dt_s`.
pub fn designed_stabiliser(
    crossover_hz: f64,
    design: &dfacs_scenario::LoopDesign,
    dt_s: f64,
) -> DiscreteSiso {
    let (k, r0, r1, wp) = continuous(crossover_hz, design.lead_ratio, design.integral_fraction);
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
    DiscreteSiso {
        poles,
        c: out,
        d,
        roll_off: design.roll_off.as_ref().map(|r| discrete_roll_off(r, c)),
    }
}

/// Continuous-time loop gain `C(j w) / (j w)^2` (for tests and plots).
pub fn continuous_loop_gain(crossover_hz: f64, freq_hz: f64) -> nalgebra::Complex<f64> {
    designed_loop_gain(crossover_hz, &dfacs_scenario::LoopDesign::DEFAULT, freq_hz)
}

/// Continuous-time loop gain `C(j w) R(j w) / (j w)^2` of the stabiliser of
/// shape `design` with crossover `crossover_hz` on a double integrator,
/// roll-off `R` included (for tests and plots).
pub fn designed_loop_gain(
    crossover_hz: f64,
    design: &dfacs_scenario::LoopDesign,
    freq_hz: f64,
) -> nalgebra::Complex<f64> {
    let (k, r0, r1, wp) = continuous(crossover_hz, design.lead_ratio, design.integral_fraction);
    let s = nalgebra::Complex::new(0.0, 2.0 * PI * freq_hz);
    let roll_off = match design.roll_off {
        Some(r) => {
            let u = s / (2.0 * PI * r.corner_hz);
            match r.order {
                1 => 1.0 / (1.0 + u),
                _ => 1.0 / (1.0 + u * SQRT_2 + u * u),
            }
        }
        None => 1.0.into(),
    };
    (k + r0 / s + r1 / (s + wp)) * roll_off / (s * s)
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

    #[test]
    fn roll_off_is_the_bilinear_image_of_the_low_pass() {
        // Every section shares the bilinear map prewarped at the crossover, so
        // the discrete controller with its roll-off equals the continuous
        // C(s) R(s) at w_c exactly, and at any f its value at the warped
        // frequency tan(w dt / 2) k / (2 pi).
        let (fc, dt) = (0.2, 0.1);
        for order in [1, 2] {
            let design = dfacs_scenario::LoopDesign {
                roll_off: Some(dfacs_scenario::RollOff {
                    corner_hz: 1.0,
                    order,
                }),
                ..dfacs_scenario::LoopDesign::DEFAULT
            };
            let siso = designed_stabiliser(fc, &design, dt);
            assert_eq!(siso.order(), 2 + order as usize);
            let wc = 2.0 * PI * fc;
            let k = wc / (0.5 * wc * dt).tan();
            for f in [1e-4, fc, 0.7, 1.0, 3.0, 4.5] {
                let warped = k * (PI * f * dt).tan() / (2.0 * PI);
                let s = nalgebra::Complex::new(0.0, 2.0 * PI * warped);
                let continuous = designed_loop_gain(fc, &design, warped) * s * s;
                let discrete = siso.response(f, dt);
                assert!(
                    (discrete - continuous).norm() < 1e-9 * continuous.norm(),
                    "order {order} at {f} Hz: {discrete} vs {continuous}"
                );
            }
            // Unit gain at DC: at u = 1e-4 of the corner the roll-off changes
            // the controller by its phase lag, u (order 1) or sqrt(2) u (less
            // 0.1 %: the map prewarped at w_c compresses low frequencies).
            let plain = stabiliser(fc, dt).response(1e-4, dt);
            let change = (siso.response(1e-4, dt) / plain - 1.0).norm();
            let lag = 1e-4 * f64::from(order).sqrt();
            assert!((change / lag - 1.0).abs() < 3e-3, "order {order}: {change}");
        }
    }
}
