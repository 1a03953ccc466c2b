//! Sensor models: the LDWS and attitude determination, and the linear maps
//! (sensitivities) from every motion of the system to the 21 sensor channels.
//!
//! Every sensor channel is linear in the TM coordinates in their housings
//! and in the S/C attitude error against the target frame B*:
//!
//! - IFO x_k, eta_k, phi_k and GRS (all six) read the TM coordinates in
//!   housing k directly (the local interferometer and the capacitive sensor
//!   are fixed to the housing);
//! - the LDWS reads the pointing error of each MOSA against the received
//!   beam: `eta_k = e_yk . (alpha - alpha_ref)`, `phi_k = e_zk . (alpha -
//!   alpha_ref)`; the roll about the line of sight e_xk is unobservable by
//!   that MOSA;
//! - `Theta_ldws`, `H_ldws`, `Phi_ldws` are the output of on-board attitude
//!   determination: the least-squares (minimum-variance for equal LDWS
//!   noise) left inverse of that model, built for the geometry the on-board
//!   software assumes. When that geometry is the plant's, attitude
//!   determination is exact: `Theta_ldws = Theta - Theta_ref`, etc.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::channels::{LdwsAngle, SensorChannel, TestMass, TmAxis, N_LDWS_ANGLES, N_SENSORS};
use crate::frames::Geometry;

/// A map from a 3-vector (a translation or a rotation) to the 21 channels.
pub type SensorMap3 = SMatrix<f64, N_SENSORS, 3>;
/// A map from a TM's six housing coordinates (x, y, z, theta, eta, phi) to the 21 channels.
pub type SensorMap6 = SMatrix<f64, N_SENSORS, 6>;
/// The LDWS model: raw angles (eta1, phi1, eta2, phi2) from the attitude error.
pub type LdwsMatrix = SMatrix<f64, N_LDWS_ANGLES, 3>;
/// Attitude determination: attitude error (Theta, H, Phi) from the raw LDWS angles.
pub type AttitudeDetermination = SMatrix<f64, 3, N_LDWS_ANGLES>;

/// The LDWS model of `g`: `[eta1, phi1, eta2, phi2] = M (alpha - alpha_ref)`.
pub fn ldws_from_attitude(g: &Geometry) -> LdwsMatrix {
    let mut m = LdwsMatrix::zeros();
    for tm in TestMass::BOTH {
        let [_, e_y, e_z] = g.housing_axes(tm);
        let (eta, phi) = match tm {
            TestMass::One => (LdwsAngle::Eta1, LdwsAngle::Phi1),
            TestMass::Two => (LdwsAngle::Eta2, LdwsAngle::Phi2),
        };
        m.set_row(eta.index(), &e_y.transpose());
        m.set_row(phi.index(), &e_z.transpose());
    }
    m
}

/// Attitude determination for `g`: the least-squares left inverse
/// `(M^T M)^-1 M^T` of [`ldws_from_attitude`], so that `A M = I` exactly.
///
/// At 60 deg it reads `Theta = eta2 - eta1`, `H = (eta1 + eta2)/sqrt(3)`,
/// `Phi = (phi1 + phi2)/2`.
pub fn attitude_determination(g: &Geometry) -> AttitudeDetermination {
    let m = ldws_from_attitude(g);
    let normal: Matrix3<f64> = m.transpose() * m;
    let inv = normal
        .try_inverse()
        .expect("LDWS normal matrix is invertible for any opening angle in (0, 180) deg");
    inv * m.transpose()
}

/// How the 21 sensor channels respond to every motion of the system.
///
/// All maps are exact for small motions; translations in m, rotations in
/// rad, channels in m or rad.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensitivity {
    /// Response to a S/C translation d (B axes), TMs inertial.
    pub sc_translation: SensorMap3,
    /// Response to a S/C rotation alpha about the B axes, TMs inertial.
    pub sc_rotation: SensorMap3,
    /// Response to an attitude-guidance rotation alpha_ref of the target frame B*.
    pub guidance: SensorMap3,
    /// Response to an inertial displacement of each TM (B axes at rest).
    pub tm_displacement: [SensorMap3; 2],
    /// Response to an inertial rotation of each TM (B axes at rest).
    pub tm_rotation: [SensorMap3; 2],
    /// Response to each TM's coordinates in its housing (x, y, z, theta, eta, phi).
    pub tm_in_housing: [SensorMap6; 2],
    /// Response to the S/C attitude error alpha - alpha_ref (nonzero on the LDWS rows only).
    pub sc_attitude_error: SensorMap3,
    /// How the four raw LDWS angles (and so their noise) enter the channels.
    pub ldws_angles: SMatrix<f64, N_SENSORS, N_LDWS_ANGLES>,
}

impl Sensitivity {
    /// Sensitivities of a spacecraft built as `plant` whose on-board attitude
    /// determination assumes `onboard` (the same geometry unless a fixed-angle
    /// approximation is studied).
    pub fn new(plant: &Geometry, onboard: &Geometry) -> Self {
        let determination = attitude_determination(onboard);
        let attitude_rows = determination * ldws_from_attitude(plant);

        let mut ldws_angles = SMatrix::<f64, N_SENSORS, N_LDWS_ANGLES>::zeros();
        let mut sc_attitude_error = SensorMap3::zeros();
        for (row, channel) in [
            SensorChannel::ThetaLdws,
            SensorChannel::HLdws,
            SensorChannel::PhiLdws,
        ]
        .into_iter()
        .enumerate()
        {
            ldws_angles.set_row(channel.index(), &determination.row(row));
            sc_attitude_error.set_row(channel.index(), &attitude_rows.row(row));
        }

        let tm_in_housing = TestMass::BOTH.map(local_readout);

        let mut sc_translation = SensorMap3::zeros();
        let mut sc_rotation = sc_attitude_error;
        let mut tm_displacement = [SensorMap3::zeros(); 2];
        let mut tm_rotation = [SensorMap3::zeros(); 2];
        for tm in TestMass::BOTH {
            let k = plant.kinematics(tm);
            let readout = &tm_in_housing[tm.index()];
            let position = readout.fixed_columns::<3>(0);
            let attitude = readout.fixed_columns::<3>(3);
            sc_translation += position * k.position_from_sc_translation;
            sc_rotation +=
                position * k.position_from_sc_rotation + attitude * k.attitude_from_sc_rotation;
            tm_displacement[tm.index()] = position * k.position_from_tm_displacement;
            tm_rotation[tm.index()] = attitude * k.attitude_from_tm_rotation;
        }

        Self {
            sc_translation,
            sc_rotation,
            guidance: -sc_attitude_error,
            tm_displacement,
            tm_rotation,
            tm_in_housing,
            sc_attitude_error,
            ldws_angles,
        }
    }

    /// Sensitivities with on-board attitude determination matched to the plant.
    pub fn matched(geometry: &Geometry) -> Self {
        Self::new(geometry, geometry)
    }

    /// Response to a rigid S/C motion `[d; alpha]` (21 x 6).
    pub fn sc_motion(&self) -> SMatrix<f64, N_SENSORS, 6> {
        let mut m = SMatrix::<f64, N_SENSORS, 6>::zeros();
        m.fixed_columns_mut::<3>(0).copy_from(&self.sc_translation);
        m.fixed_columns_mut::<3>(3).copy_from(&self.sc_rotation);
        m
    }

    /// Channel readings for a S/C translation and rotation, TMs inertial.
    pub fn read_sc_motion(
        &self,
        translation_m: &Vector3<f64>,
        rotation_rad: &Vector3<f64>,
    ) -> SMatrix<f64, N_SENSORS, 1> {
        self.sc_translation * translation_m + self.sc_rotation * rotation_rad
    }
}

/// Which channels read which coordinate of `tm` in its housing (0/1 entries).
fn local_readout(tm: TestMass) -> SensorMap6 {
    let mut m = SensorMap6::zeros();
    for axis in TmAxis::ALL {
        m[(SensorChannel::grs(tm, axis).index(), axis.index())] = 1.0;
        if let Some(ifo) = SensorChannel::ifo(tm, axis) {
            m[(ifo.index(), axis.index())] = 1.0;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels::SensorChannel as S;

    fn nominal() -> Geometry {
        Geometry::new(
            60f64.to_radians(),
            Vector3::new(0.43, 0.25, 0.012),
            Vector3::new(0.438, -0.252, -0.004),
        )
        .unwrap()
    }

    #[test]
    fn attitude_determination_is_exact_inverse_of_ldws_model() {
        for angle_deg in [50.0, 55.5, 60.0, 63.2, 70.0] {
            let g = Geometry::symmetric(f64::to_radians(angle_deg), 0.5).unwrap();
            let a = attitude_determination(&g) * ldws_from_attitude(&g);
            assert!(
                (a - Matrix3::identity()).norm() < 8.0 * f64::EPSILON,
                "{angle_deg}: {a}"
            );
        }
    }

    #[test]
    fn attitude_determination_at_60_deg_in_closed_form() {
        let a = attitude_determination(&nominal());
        let s3 = 3f64.sqrt();
        // Columns: eta1, phi1, eta2, phi2.
        #[rustfmt::skip]
        let expected = SMatrix::<f64, 3, 4>::new(
            -1.0,      0.0, 1.0,      0.0,
            1.0 / s3,  0.0, 1.0 / s3, 0.0,
            0.0,       0.5, 0.0,      0.5,
        );
        assert!((a - expected).norm() < 1e-15);
    }

    #[test]
    fn ldws_channels_read_attitude_error_and_not_translation() {
        let s = Sensitivity::matched(&nominal());
        for (row, ch) in [S::ThetaLdws, S::HLdws, S::PhiLdws].into_iter().enumerate() {
            for col in 0..3 {
                let expected = if row == col { 1.0 } else { 0.0 };
                assert!((s.sc_rotation[(ch.index(), col)] - expected).abs() < 1e-15);
                assert!((s.guidance[(ch.index(), col)] + expected).abs() < 1e-15);
                assert_eq!(s.sc_translation[(ch.index(), col)], 0.0);
            }
        }
    }

    #[test]
    fn tm_channels_see_sc_motion_as_opposite_tm_motion() {
        // Moving the S/C by d reads as moving both TMs by -d; same for rotations
        // once the lever-arm term of the S/C rotation is accounted for.
        let g = nominal();
        let s = Sensitivity::matched(&g);
        let tm_rows: Vec<usize> = (3..N_SENSORS).collect();
        let moved_tms = s.tm_displacement[0] + s.tm_displacement[1];
        for &r in &tm_rows {
            for c in 0..3 {
                assert!((s.sc_translation[(r, c)] + moved_tms[(r, c)]).abs() < 1e-15);
            }
        }
        // theta1 responds to S/C rotation as -e_x1 . alpha.
        let [e_x1, _, _] = g.housing_axes(TestMass::One);
        let row = s.sc_rotation.row(S::Theta1Grs.index()).transpose();
        assert!((row + e_x1).norm() < 1e-15);
    }
}
