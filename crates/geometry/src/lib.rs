//! Frames, lever arms, sensor sensitivities, control schemes and the
//! differential-acceleration estimator of the LISA drag-free and attitude
//! control system (DFACS), for any MOSA opening angle and housing positions.
//!
//! Everything here is linear algebra on the small-motion geometry; nothing
//! integrates in time. The dynamics crate builds its plant from
//! [`Geometry::kinematics`] and [`Sensitivity`], its controllers from
//! [`Scheme`].
//!
//! ```
//! use dfacs_geometry::{Geometry, Scheme, SchemeKind, Sensitivity, Command};
//! use nalgebra::Vector3;
//!
//! let g = Geometry::new(
//!     60f64.to_radians(),
//!     Vector3::new(0.43, 0.25, 0.012),
//!     Vector3::new(0.438, -0.252, -0.004),
//! )?;
//! let optimal = Scheme::build(SchemeKind::Optimal, &g);
//! // A pure S/C rotation leaves every optimal suspension coordinate at zero.
//! let readings = Sensitivity::matched(&g)
//!     .read_sc_motion(&Vector3::zeros(), &Vector3::new(1e-8, -2e-8, 3e-8));
//! let coords = optimal.apply(&readings);
//! assert!(coords[Command::Fy1.index()].abs() < 1e-22);
//! # Ok::<(), dfacs_geometry::GeometryError>(())
//! ```
//!
//! # Frames and sign conventions
//!
//! - B: S/C body frame at the centre of mass; e_X bisects the telescope
//!   axes, e_Z is normal to the solar panels. S/C translation `d`, attitude
//!   `alpha = [Theta, H, Phi]` (small rotations about e_X, e_Y, e_Z of B
//!   relative to the target frame B*).
//! - H1 is B turned by `+phi_m/2` about e_Z, H2 by `-phi_m/2`; `R_k` has
//!   e_xk, e_yk, e_zk (in B) as columns. x is each TM's free-fall axis.
//! - TM k in its housing: `r_k = R_k^T (q_k - d - alpha x r_Hk)`, attitude
//!   `R_k^T (beta_k - alpha)`, with `q_k`, `beta_k` the TM's inertial
//!   displacement and rotation ([`Kinematics`]).
//! - Lever vector `Delta = r_H2 - r_H1` in B.
//! - LDWS: each raw angle is the telescope's pointing error against the
//!   received beam, `eta_k = e_yk . (alpha - alpha_ref)`,
//!   `phi_k = e_zk . (alpha - alpha_ref)`; attitude determination is its
//!   exact least-squares inverse, so `Theta_ldws = Theta - Theta_ref` etc.
//!   Guidance `alpha_ref` rotates B*: the LDWS reads `alpha - alpha_ref`,
//!   the TM channels do not see it.
//! - Scheme rows carry the paper's normalisation: unit weight on each
//!   coordinate's own channel, the sign such that the coordinate is the TM
//!   displacement (or rotation) relative to its housing.
//!
//! # Where the paper is inconsistent
//!
//! With the conventions above, which reproduce the paper's Coupling Matrix
//! (optimal scheme) and simple-scheme tables entry for entry at 60 deg:
//!
//! 1. **General-angle Y drag-free row.** The paper writes
//!    `(x1 - x2)/sqrt(2 cos phi_m)`. With `x_k = -e_xk . d`,
//!    `x1 - x2 = -(e_x1 - e_x2) . d = -2 sin(phi_m/2) d_Y`, so the common-mode
//!    coordinate is `(x1 - x2)/(2 sin(phi_m/2))`. The two agree only at 60 deg
//!    (both equal 1); at 61 deg they are 0.9847 and 1.0151. The same slip is
//!    in its `e_Y = (e_x1 - e_x2)/sqrt(2 cos phi_m)` and
//!    `e_X = (e_y2 - e_y1)/sqrt(2 cos phi_m)`; the X row
//!    `(x1 + x2)/sqrt(2 + 2 cos phi_m) = (x1 + x2)/(2 cos(phi_m/2))` is right.
//! 2. **LDWS attitude-determination signs** (its eq. AttDetMatrix:
//!    `Theta = eta2 - eta1`, `H = -(eta1 + eta2)/sqrt(3)`,
//!    `Phi = -(phi1 + phi2)/2`). With `eta_k = s e_yk . alpha`,
//!    `phi_k = s Phi` for either sign `s` of the LDWS convention,
//!    `e_y2 - e_y1 = 2 sin(phi_m/2) e_X` and `e_y1 + e_y2 = 2 cos(phi_m/2) e_Y`
//!    give `Theta = s (eta2 - eta1)`, `H = s (eta1 + eta2)/sqrt(3)`,
//!    `Phi = s (phi1 + phi2)/2` at 60 deg: no single sign makes all three
//!    rows right. Under the pointing-error convention (`s = +1`, used here)
//!    the H and Phi rows have the wrong sign; the magnitudes (and so the
//!    noise propagation) are right. Only the resulting Theta, H, Phi enter
//!    the schemes, and those are consistent with the suspension tables.
//! 3. **Estimator lever terms** (its eq. diff_acc_est_tm1/2). The paper's
//!    `Dz Theta'' -/+ Dz/2 H'' - (Dx -/+ Dy/sqrt(3)) Phi''` do not cancel a
//!    S/C rotation. The x/y combination reads `-(a e_x2 + b2 e_y2) . (alpha x
//!    Delta)` of a rotation (the r_H1 terms cancel with the translation
//!    constraint), so the LDWS weights must be
//!    `Delta x (a e_x2 + b2 e_y2) = Delta x (-3 sqrt(3)/5, -1/5, 0)` for TM1:
//!    `Dz/5 Theta - 3 sqrt(3)/5 Dz H + (-Dx/5 + 3 sqrt(3)/5 Dy) Phi`, and
//!    `Dz/5 Theta + 3 sqrt(3)/5 Dz H + (-Dx/5 - 3 sqrt(3)/5 Dy) Phi` for TM2.
//! 4. **TM2 estimator typo.** Its Delta a_x2 reads `x2'' - 4/5 x2''`; the
//!    translation constraint `e_x2 + a e_x1 + b1 e_y1 + b2 e_y2 = 0` needs
//!    `x2'' - 4/5 x1''` (with `b1 = 2 sqrt(3)/5`, `b2 = sqrt(3)/5`). Its
//!    eq. "sc motion estimator" also lists `alpha_21` twice (the second is
//!    `alpha_12`) and drops the dots on `y2` of TM2.
//! 5. **IFO or GRS angles.** Its scheme equations (and table DFACS) read
//!    the TM angles eta_k, phi_k from the IFO, but both matrix tables put
//!    those unit entries in the GRS columns. We follow the equations.
//! 6. Minor: table DFACS lists `F_z1 / F_z1` for row 9 (meant `F_z1 / F_z2`)
//!    and the bandwidth table labels y1, y2 as IFO channels (they are GRS).

pub mod channels;
pub mod estimator;
pub mod frames;
pub mod scheme;
pub mod sensors;
pub mod shown;

pub use channels::{
    Command, LdwsAngle, SensorChannel, TestMass, TmAxis, N_COMMANDS, N_LDWS_ANGLES, N_SENSORS,
};
pub use estimator::AccelerationEstimator;
pub use frames::{skew, Geometry, Kinematics};
pub use scheme::{isolation_residuals, RowResidual, Scheme, SchemeKind, SchemeMatrix};
pub use sensors::{attitude_determination, ldws_from_attitude, Sensitivity};
pub use shown::{echoed, shown};

/// Invalid geometry or estimator input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// The opening angle is not strictly between 0 and 180 deg.
    #[error(
        "opening angle {angle_deg} deg: expected a finite angle strictly between 0 and 180 deg"
    )]
    OpeningAngle {
        /// The rejected angle.
        angle_deg: f64,
    },
    /// A housing position has a non-finite component.
    #[error("housing {tm} position: expected three finite coordinates in m")]
    HousingPosition {
        /// 1 or 2.
        tm: u8,
    },
    /// An estimator noise weight is not a positive finite number.
    #[error("GRS y noise of TM{tm} = {value}: expected a positive finite level")]
    NoiseWeight {
        /// 1 or 2.
        tm: u8,
        /// The rejected value.
        value: f64,
    },
}
