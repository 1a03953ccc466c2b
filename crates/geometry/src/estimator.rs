//! The differential-acceleration estimator of the paper's section 6.
//!
//! `Delta a_xk` estimates TM k's acceleration along its sensitive axis minus
//! the S/C acceleration along that axis as measured through the other TM:
//!
//! `Delta a_x1 = x1'' + a x2'' + b1 y1'' + b2 y2'' + w . [Theta'', H'', Phi'']
//!              - b1 F_y1/m1 - b2 F_y2/m2`
//!
//! (accelerations of the sensor channels, IFO for x, GRS for y, LDWS for the
//! attitude; symmetric for TM2). The coefficients `a, b1, b2` are the
//! weighted least-norm solution of "cancel any in-plane S/C translation":
//! minimise `b1^2 S_y1 + b2^2 S_y2` (GRS y noise PSDs; the IFO x noise is
//! three orders of magnitude lower and is not penalised, as in the paper)
//! subject to `e_x1 + a e_x2 + b1 e_y1 + b2 e_y2 = 0`. The LDWS weights `w`
//! then cancel the S/C rotation seen through the lever arms, which only
//! involves the lever vector Delta: `w = Delta x (a e_x2 + b2 e_y2)` for TM1.
//! At 60 deg with equal GRS noise, `a = -4/5`, `b1 = -sqrt(3)/5`,
//! `b2 = -2 sqrt(3)/5` and `w = [Dz/5, -3 sqrt(3)/5 Dz, -Dx/5 + 3 sqrt(3)/5 Dy]`.

use nalgebra::{SMatrix, SVector, Vector3};

use crate::channels::{Command, SensorChannel, TestMass, TmAxis, N_COMMANDS, N_SENSORS};
use crate::frames::Geometry;
use crate::sensors::Sensitivity;
use crate::GeometryError;

/// Linear weights of the differential-acceleration estimator of one TM.
#[derive(Clone, Debug, PartialEq)]
pub struct AccelerationEstimator {
    /// The test mass whose sensitive axis is estimated.
    pub tm: TestMass,
    /// Weights on the second time derivative of each sensor channel
    /// (1 on the TM's own IFO x channel).
    pub channel_weights: SVector<f64, N_SENSORS>,
    /// Weights on each commanded acceleration `F / m` (N/kg = m s^-2),
    /// nonzero for F_y1 and F_y2 only.
    pub command_weights: SVector<f64, N_COMMANDS>,
}

impl AccelerationEstimator {
    /// The estimator for `tm` on `geometry`, weighted by the GRS y noise
    /// levels of TM1 and TM2 (any common unit: only their ratio matters).
    pub fn build(
        tm: TestMass,
        geometry: &Geometry,
        grs_y_noise: [f64; 2],
    ) -> Result<Self, GeometryError> {
        for (k, v) in grs_y_noise.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                return Err(GeometryError::NoiseWeight {
                    tm: k as u8 + 1,
                    value: *v,
                });
            }
        }
        let s = Sensitivity::matched(geometry);
        let own = SensorChannel::X1Ifo;
        let own = if tm == TestMass::One {
            own
        } else {
            SensorChannel::X2Ifo
        };
        let free = [
            SensorChannel::ifo(tm.other(), TmAxis::X).expect("IFO senses x"),
            SensorChannel::Y1Grs,
            SensorChannel::Y2Grs,
        ];

        // KKT system of: minimise u^T W u subject to A u = b, with u the
        // weights on `free`, A their in-plane translation responses and b
        // minus the own channel's.
        let in_plane = |ch: SensorChannel| {
            let r = s.sc_translation.row(ch.index());
            debug_assert!(r[2] == 0.0, "x and y axes lie in the XY plane");
            [r[0], r[1]]
        };
        let mut kkt = SMatrix::<f64, 5, 5>::zeros();
        kkt[(1, 1)] = grs_y_noise[0].powi(2);
        kkt[(2, 2)] = grs_y_noise[1].powi(2);
        for (j, ch) in free.iter().enumerate() {
            let [ax, ay] = in_plane(*ch);
            kkt[(3, j)] = ax;
            kkt[(4, j)] = ay;
            kkt[(j, 3)] = ax;
            kkt[(j, 4)] = ay;
        }
        let [ox, oy] = in_plane(own);
        let rhs = SVector::<f64, 5>::new(0.0, 0.0, 0.0, -ox, -oy);
        let solution = kkt
            .lu()
            .solve(&rhs)
            .expect("the constraints have full rank for any opening angle in (0, 180) deg");

        let mut channel_weights = SVector::<f64, N_SENSORS>::zeros();
        channel_weights[own.index()] = 1.0;
        for (j, ch) in free.iter().enumerate() {
            channel_weights[ch.index()] = solution[j];
        }
        // LDWS weights cancel what the combination reads of a S/C rotation.
        let mut seen_rotation = Vector3::zeros();
        for ch in SensorChannel::ALL {
            seen_rotation +=
                s.sc_rotation.row(ch.index()).transpose() * channel_weights[ch.index()];
        }
        for (i, ch) in [
            SensorChannel::ThetaLdws,
            SensorChannel::HLdws,
            SensorChannel::PhiLdws,
        ]
        .into_iter()
        .enumerate()
        {
            channel_weights[ch.index()] = -seen_rotation[i];
        }

        let mut command_weights = SVector::<f64, N_COMMANDS>::zeros();
        command_weights[Command::Fy1.index()] = -channel_weights[SensorChannel::Y1Grs.index()];
        command_weights[Command::Fy2.index()] = -channel_weights[SensorChannel::Y2Grs.index()];
        Ok(Self {
            tm,
            channel_weights,
            command_weights,
        })
    }

    /// The weight on one sensor channel's acceleration.
    pub fn channel_weight(&self, channel: SensorChannel) -> f64 {
        self.channel_weights[channel.index()]
    }

    /// The weight on one command's acceleration `F / m`.
    pub fn command_weight(&self, command: Command) -> f64 {
        self.command_weights[command.index()]
    }

    /// The estimate from channel accelerations (m s^-2, rad s^-2) and
    /// commanded accelerations `F / m` (m s^-2; torques are ignored).
    pub fn estimate(
        &self,
        channel_accelerations: &SVector<f64, N_SENSORS>,
        command_accelerations: &SVector<f64, N_COMMANDS>,
    ) -> f64 {
        self.channel_weights.dot(channel_accelerations)
            + self.command_weights.dot(command_accelerations)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unequal_noise_shifts_weight_to_the_quieter_channel() {
        let g = Geometry::symmetric(60f64.to_radians(), 0.5).unwrap();
        let equal = AccelerationEstimator::build(TestMass::One, &g, [1.0, 1.0]).unwrap();
        let noisy_y2 = AccelerationEstimator::build(TestMass::One, &g, [1.0, 3.0]).unwrap();
        let w = |e: &AccelerationEstimator, ch| e.channel_weight(ch).abs();
        assert!(w(&noisy_y2, SensorChannel::Y2Grs) < w(&equal, SensorChannel::Y2Grs));
        assert!(w(&noisy_y2, SensorChannel::Y1Grs) > w(&equal, SensorChannel::Y1Grs));
    }

    #[test]
    fn rejects_bad_weights() {
        let g = Geometry::symmetric(60f64.to_radians(), 0.5).unwrap();
        assert!(AccelerationEstimator::build(TestMass::Two, &g, [0.0, 1.0]).is_err());
        assert!(AccelerationEstimator::build(TestMass::Two, &g, [1.0, f64::NAN]).is_err());
    }
}
