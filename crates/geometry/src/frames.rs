//! Spacecraft geometry: the body frame B, the housing frames H1 and H2, lever
//! arms, and the small-motion kinematics that map S/C and TM motion to the
//! TM coordinates in their housings.

use nalgebra::{Matrix3, Vector3};

use crate::channels::TestMass;
use crate::GeometryError;

/// Geometry of the spacecraft as the DFACS sees it: the MOSA opening angle
/// and the housing centres in the body frame B (origin at the S/C centre of
/// mass).
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    opening_angle_rad: f64,
    opening_angle_deg: f64,
    housing_from_com_m: [Vector3<f64>; 2],
}

impl Geometry {
    /// Geometry from an opening angle and the two housing centres in B.
    ///
    /// The angle must lie strictly between 0 and 180 deg (the telescope axes
    /// must span the XY plane); positions must be finite.
    pub fn new(
        opening_angle_rad: f64,
        housing1_from_com_m: Vector3<f64>,
        housing2_from_com_m: Vector3<f64>,
    ) -> Result<Self, GeometryError> {
        if !(opening_angle_rad.is_finite()
            && opening_angle_rad > 0.0
            && opening_angle_rad < std::f64::consts::PI)
        {
            return Err(GeometryError::OpeningAngle {
                angle_deg: opening_angle_rad.to_degrees(),
            });
        }
        for (tm, r) in TestMass::BOTH
            .iter()
            .zip([housing1_from_com_m, housing2_from_com_m])
        {
            if !r.iter().all(|v| v.is_finite()) {
                return Err(GeometryError::HousingPosition { tm: tm.number() });
            }
        }
        Ok(Self {
            opening_angle_rad,
            opening_angle_deg: opening_angle_rad.to_degrees(),
            housing_from_com_m: [housing1_from_com_m, housing2_from_com_m],
        })
    }

    /// As [`Geometry::new`] with the angle in degrees, which
    /// [`Geometry::opening_angle_deg`] then returns exactly as given.
    pub fn from_degrees(
        opening_angle_deg: f64,
        housing1_from_com_m: Vector3<f64>,
        housing2_from_com_m: Vector3<f64>,
    ) -> Result<Self, GeometryError> {
        let mut g = Self::new(
            opening_angle_deg.to_radians(),
            housing1_from_com_m,
            housing2_from_com_m,
        )?;
        g.opening_angle_deg = opening_angle_deg;
        Ok(g)
    }

    /// The same housings with another opening angle in degrees.
    pub fn with_opening_angle_deg(&self, opening_angle_deg: f64) -> Result<Self, GeometryError> {
        Self::from_degrees(
            opening_angle_deg,
            self.housing_from_com_m[0],
            self.housing_from_com_m[1],
        )
    }

    /// Same geometry with the housings at the nominal LISA-like positions
    /// used by tests: `distance_m` from the centre of mass along each
    /// telescope axis.
    pub fn symmetric(opening_angle_rad: f64, distance_m: f64) -> Result<Self, GeometryError> {
        let half = 0.5 * opening_angle_rad;
        let r1 = Vector3::new(half.cos(), half.sin(), 0.0) * distance_m;
        let r2 = Vector3::new(half.cos(), -half.sin(), 0.0) * distance_m;
        Self::new(opening_angle_rad, r1, r2)
    }

    /// The same housings with another opening angle (a plant at another
    /// point of the orbit, or a scheme designed for a fixed angle).
    pub fn with_opening_angle_rad(&self, opening_angle_rad: f64) -> Result<Self, GeometryError> {
        Self::new(
            opening_angle_rad,
            self.housing_from_com_m[0],
            self.housing_from_com_m[1],
        )
    }

    /// MOSA opening angle phi_m.
    pub fn opening_angle_rad(&self) -> f64 {
        self.opening_angle_rad
    }

    /// MOSA opening angle phi_m in degrees.
    pub fn opening_angle_deg(&self) -> f64 {
        self.opening_angle_deg
    }

    /// Housing centre of `tm` in B, from the S/C centre of mass.
    pub fn housing_from_com_m(&self, tm: TestMass) -> Vector3<f64> {
        self.housing_from_com_m[tm.index()]
    }

    /// Lever vector Delta = r_H2 - r_H1 in B.
    pub fn lever_m(&self) -> Vector3<f64> {
        self.housing_from_com_m[1] - self.housing_from_com_m[0]
    }

    /// Rotation R_k from housing k to B: its columns are e_xk, e_yk, e_zk
    /// expressed in B. H1 is B turned by +phi_m/2 about e_Z, H2 by -phi_m/2.
    pub fn body_from_housing(&self, tm: TestMass) -> Matrix3<f64> {
        let turn = tm.turn_sign() * 0.5 * self.opening_angle_rad;
        let (s, c) = turn.sin_cos();
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }

    /// The transpose of [`Self::body_from_housing`]: B components to housing k components.
    pub fn housing_from_body(&self, tm: TestMass) -> Matrix3<f64> {
        self.body_from_housing(tm).transpose()
    }

    /// Unit vectors e_xk, e_yk, e_zk of housing k, in B.
    pub fn housing_axes(&self, tm: TestMass) -> [Vector3<f64>; 3] {
        let r = self.body_from_housing(tm);
        [
            r.column(0).into_owned(),
            r.column(1).into_owned(),
            r.column(2).into_owned(),
        ]
    }

    /// Kinematics of test mass `tm` (see [`Kinematics`]).
    pub fn kinematics(&self, tm: TestMass) -> Kinematics {
        let r_t = self.housing_from_body(tm);
        let lever = skew(&self.housing_from_com_m(tm));
        Kinematics {
            position_from_sc_translation: -r_t,
            position_from_sc_rotation: r_t * lever,
            position_from_tm_displacement: r_t,
            attitude_from_sc_rotation: -r_t,
            attitude_from_tm_rotation: r_t,
        }
    }
}

/// Small-motion kinematics of one test mass in its housing.
///
/// With the S/C translated by `d` and turned by `alpha` (both in B), and the
/// TM displaced by `q` and turned by `beta` in inertial space (components on
/// the B axes at rest), the TM appears in its housing at
///
/// `r_k = R_k^T (q - d - alpha x r_Hk)`, attitude `R_k^T (beta - alpha)`.
///
/// Each field is one of those linear maps (3 x 3); `-alpha x r = [r]x alpha`.
#[derive(Clone, Debug, PartialEq)]
pub struct Kinematics {
    /// d(r_k)/d(d) = -R_k^T.
    pub position_from_sc_translation: Matrix3<f64>,
    /// d(r_k)/d(alpha) = R_k^T [r_Hk]x.
    pub position_from_sc_rotation: Matrix3<f64>,
    /// d(r_k)/d(q_k) = R_k^T.
    pub position_from_tm_displacement: Matrix3<f64>,
    /// d(attitude_k)/d(alpha) = -R_k^T.
    pub attitude_from_sc_rotation: Matrix3<f64>,
    /// d(attitude_k)/d(beta_k) = R_k^T.
    pub attitude_from_tm_rotation: Matrix3<f64>,
}

/// The cross-product matrix: `skew(a) * b == a.cross(&b)`.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nominal() -> Geometry {
        Geometry::new(
            60f64.to_radians(),
            Vector3::new(0.43, 0.25, 0.012),
            Vector3::new(0.438, -0.252, -0.004),
        )
        .unwrap()
    }

    #[test]
    fn housing_axes_match_physics_contract() {
        let g = nominal();
        let h = 30f64.to_radians();
        let [x1, y1, z1] = g.housing_axes(TestMass::One);
        let [x2, y2, z2] = g.housing_axes(TestMass::Two);
        let tol = 4.0 * f64::EPSILON;
        assert!((x1 - Vector3::new(h.cos(), h.sin(), 0.0)).norm() < tol);
        assert!((y1 - Vector3::new(-h.sin(), h.cos(), 0.0)).norm() < tol);
        assert!((x2 - Vector3::new(h.cos(), -h.sin(), 0.0)).norm() < tol);
        assert!((y2 - Vector3::new(h.sin(), h.cos(), 0.0)).norm() < tol);
        assert_eq!(z1, Vector3::z());
        assert_eq!(z2, Vector3::z());
        // Right-handed orthonormal frames.
        for tm in TestMass::BOTH {
            let r = g.body_from_housing(tm);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < tol);
            assert!((r.determinant() - 1.0).abs() < tol);
        }
    }

    #[test]
    fn kinematics_is_rigid_body_motion() {
        let g = nominal();
        let d = Vector3::new(1e-9, -2e-9, 3e-9);
        let alpha = Vector3::new(2e-8, 5e-9, -7e-9);
        for tm in TestMass::BOTH {
            let k = g.kinematics(tm);
            let r_h = g.housing_from_com_m(tm);
            let expected = -g.housing_from_body(tm) * (d + alpha.cross(&r_h));
            let got = k.position_from_sc_translation * d + k.position_from_sc_rotation * alpha;
            assert!((got - expected).norm() < 1e-12 * expected.norm());
        }
    }

    #[test]
    fn rejects_degenerate_angles() {
        assert!(Geometry::symmetric(0.0, 0.5).is_err());
        assert!(Geometry::symmetric(std::f64::consts::PI, 0.5).is_err());
        assert!(Geometry::symmetric(f64::NAN, 0.5).is_err());
        assert!(
            Geometry::new(1.0, Vector3::new(f64::INFINITY, 0.0, 0.0), Vector3::zeros()).is_err()
        );
    }
}
