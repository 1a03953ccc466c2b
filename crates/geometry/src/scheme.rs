//! Control schemes: the 18 x 21 maps from sensor channels to the control
//! coordinates that drive each command, in the paper's row/column layout.
//!
//! - **simple**: each control coordinate is one sensor channel (paper
//!   appendix, table "simple scheme").
//! - **optimal**: every suspension coordinate is its own channel minus what
//!   that channel would read if the S/C alone had moved, the S/C motion being
//!   estimated from the best channels: x1, x2 (IFO) for the in-plane
//!   translation, the other TM's z (GRS) for Z, Theta, H, Phi (LDWS) for the
//!   rotation. With `G` the rigid S/C-motion sensitivity (21 x 6) and `E`
//!   those six estimation channels, a row with own channel `c` is
//!   `e_c - G_c G_E^-1 P_E` (projection principle). By construction it reads
//!   zero for any S/C translation and rotation, for any opening angle and
//!   lever vector, and has unit weight on its own channel.
//! - **optimal-no-lever**: the optimal scheme with the LDWS (lever-arm)
//!   terms dropped from the translational suspension rows.
//!
//! Drag-free rows are the common-mode coordinates of the TMs in their
//! housings, `-d_hat` with `d_hat` the least-squares S/C translation from
//! x1, x2 (IFO) and z1, z2 (GRS): `(x1 + x2)/(2 cos(phi_m/2))`,
//! `(x1 - x2)/(2 sin(phi_m/2))`, `(z1 + z2)/2`. Attitude rows are the LDWS
//! attitude channels. The simple scheme uses x1, x2, z1 for drag-free.

use std::fmt;
use std::str::FromStr;

use nalgebra::{SMatrix, SVector};

use crate::channels::{Command, SensorChannel, TestMass, TmAxis, N_COMMANDS, N_SENSORS};
use crate::frames::Geometry;
use crate::sensors::Sensitivity;

/// An 18 x 21 scheme matrix: rows are commands, columns sensor channels.
pub type SchemeMatrix = SMatrix<f64, N_COMMANDS, N_SENSORS>;

/// A row of a scheme matrix as a column vector over the 21 channels.
pub type SchemeRow = SVector<f64, N_SENSORS>;

/// Which control scheme. Serialised as its [`name`](SchemeKind::name)
/// (`simple`, `optimal`, `optimal-no-lever`), ordered as [`SchemeKind::ALL`].
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum SchemeKind {
    /// One sensor channel per control coordinate.
    Simple,
    /// Common-mode-isolating suspension with lever-arm correction.
    Optimal,
    /// Common-mode-isolating suspension without the lever-arm correction.
    OptimalNoLever,
}

impl SchemeKind {
    /// All three schemes, in the order the paper compares them.
    pub const ALL: [SchemeKind; 3] = [
        SchemeKind::Simple,
        SchemeKind::Optimal,
        SchemeKind::OptimalNoLever,
    ];

    /// The name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            SchemeKind::Simple => "simple",
            SchemeKind::Optimal => "optimal",
            SchemeKind::OptimalNoLever => "optimal-no-lever",
        }
    }
}

impl fmt::Display for SchemeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl FromStr for SchemeKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        SchemeKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!("unknown scheme `{s}`; expected one of: simple, optimal, optimal-no-lever")
            })
    }
}

/// A control scheme built for a design geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct Scheme {
    kind: SchemeKind,
    design: Geometry,
    matrix: SchemeMatrix,
}

impl Scheme {
    /// Builds `kind` for the geometry the on-board software assumes.
    pub fn build(kind: SchemeKind, design: &Geometry) -> Scheme {
        let mut matrix = SchemeMatrix::zeros();
        set_attitude_rows(&mut matrix);
        match kind {
            SchemeKind::Simple => set_simple_rows(&mut matrix),
            SchemeKind::Optimal | SchemeKind::OptimalNoLever => {
                let sensitivity = Sensitivity::matched(design);
                set_drag_free_rows(&mut matrix, &sensitivity);
                for tm in TestMass::BOTH {
                    for axis in [
                        TmAxis::Y,
                        TmAxis::Z,
                        TmAxis::Theta,
                        TmAxis::Eta,
                        TmAxis::Phi,
                    ] {
                        let command = Command::suspension(tm, axis);
                        let mut row = isolated_row(&sensitivity, tm, axis);
                        if kind == SchemeKind::OptimalNoLever
                            && command.is_translational_suspension()
                        {
                            for ch in [
                                SensorChannel::ThetaLdws,
                                SensorChannel::HLdws,
                                SensorChannel::PhiLdws,
                            ] {
                                row[ch.index()] = 0.0;
                            }
                        }
                        matrix.set_row(command.index(), &row.transpose());
                    }
                }
            }
        }
        Scheme {
            kind,
            design: design.clone(),
            matrix,
        }
    }

    /// Which scheme this is.
    pub fn kind(&self) -> SchemeKind {
        self.kind
    }

    /// The geometry the scheme was built for.
    pub fn design(&self) -> &Geometry {
        &self.design
    }

    /// The 18 x 21 matrix.
    pub fn matrix(&self) -> &SchemeMatrix {
        &self.matrix
    }

    /// One entry, by command and channel.
    pub fn coefficient(&self, command: Command, channel: SensorChannel) -> f64 {
        self.matrix[(command.index(), channel.index())]
    }

    /// The row of one command as a vector over the 21 channels.
    pub fn row(&self, command: Command) -> SchemeRow {
        self.matrix.row(command.index()).transpose()
    }

    /// The control coordinates (one per command) for given channel readings.
    pub fn apply(&self, channels: &SVector<f64, N_SENSORS>) -> SVector<f64, N_COMMANDS> {
        self.matrix * channels
    }
}

fn set_attitude_rows(m: &mut SchemeMatrix) {
    m[(Command::NX.index(), SensorChannel::ThetaLdws.index())] = 1.0;
    m[(Command::NY.index(), SensorChannel::HLdws.index())] = 1.0;
    m[(Command::NZ.index(), SensorChannel::PhiLdws.index())] = 1.0;
}

fn set_simple_rows(m: &mut SchemeMatrix) {
    use SensorChannel as S;
    let pairs = [
        (Command::FX, S::X1Ifo),
        (Command::FY, S::X2Ifo),
        (Command::FZ, S::Z1Grs),
        (Command::Fy1, S::Y1Grs),
        (Command::Nx1, S::Theta1Grs),
        (Command::Ny1, S::Eta1Ifo),
        (Command::Nz1, S::Phi1Ifo),
        (Command::Fy2, S::Y2Grs),
        (Command::Fz2, S::Z2Grs),
        (Command::Nx2, S::Theta2Grs),
        (Command::Ny2, S::Eta2Ifo),
        (Command::Nz2, S::Phi2Ifo),
    ];
    for (command, channel) in pairs {
        m[(command.index(), channel.index())] = 1.0;
    }
}

/// Drag-free rows: `-(T^T T)^-1 T^T` over x1_ifo, x2_ifo, z1_grs, z2_grs, with
/// `T` their S/C-translation sensitivity.
fn set_drag_free_rows(m: &mut SchemeMatrix, s: &Sensitivity) {
    use SensorChannel as S;
    let channels = [S::X1Ifo, S::X2Ifo, S::Z1Grs, S::Z2Grs];
    let t = SMatrix::<f64, 4, 3>::from_fn(|r, c| s.sc_translation[(channels[r].index(), c)]);
    let normal = t.transpose() * t;
    let inv = normal
        .try_inverse()
        .expect("x1, x2, z1, z2 span all translations for any opening angle in (0, 180) deg");
    let rows = -(inv * t.transpose());
    for (i, command) in [Command::FX, Command::FY, Command::FZ]
        .into_iter()
        .enumerate()
    {
        let mut row = SchemeRow::zeros();
        for (j, ch) in channels.iter().enumerate() {
            row[ch.index()] = rows[(i, j)];
        }
        snap_rounding(&mut row);
        m.set_row(command.index(), &row.transpose());
    }
}

/// The isolated suspension coordinate of `tm` along `axis`: own channel minus
/// its prediction from the S/C motion estimated on the six estimation channels.
fn isolated_row(s: &Sensitivity, tm: TestMass, axis: TmAxis) -> SchemeRow {
    use SensorChannel as S;
    let own = SensorChannel::preferred(tm, axis);
    let estimators = [
        S::X1Ifo,
        S::X2Ifo,
        SensorChannel::grs(tm.other(), TmAxis::Z),
        S::ThetaLdws,
        S::HLdws,
        S::PhiLdws,
    ];
    let g = s.sc_motion();
    let g_e = SMatrix::<f64, 6, 6>::from_fn(|r, c| g[(estimators[r].index(), c)]);
    let g_e_inv = g_e
        .try_inverse()
        .expect("the estimation channels determine any rigid S/C motion");
    // Prediction weights on the estimation channels: G_own G_E^-1.
    let weights = g.row(own.index()) * g_e_inv;
    let mut row = SchemeRow::zeros();
    row[own.index()] = 1.0;
    for (j, ch) in estimators.iter().enumerate() {
        row[ch.index()] -= weights[j];
    }
    snap_rounding(&mut row);
    row
}

/// Sets entries that are rounding noise of the solve (below 16 ulp of the
/// row's largest entry) to exact zero, so structural zeros print as zeros and
/// `-0.0` never appears.
fn snap_rounding(row: &mut SchemeRow) {
    let scale = row.amax();
    for v in row.iter_mut() {
        if v.abs() <= 16.0 * f64::EPSILON * scale {
            *v = 0.0;
        }
    }
}

/// How much of a rigid S/C motion one suspension row lets through, relative to
/// the simple scheme on the same plant.
#[derive(Clone, Debug, PartialEq)]
pub struct RowResidual {
    /// The suspension command.
    pub command: Command,
    /// `|row . T| / |simple_row . T|` over S/C translations (worst direction
    /// of each, 2-norm), `None` where the simple scheme does not respond.
    pub translation: Option<f64>,
    /// The same over S/C rotations.
    pub rotation: Option<f64>,
}

/// Isolation residual of `scheme` on a spacecraft built as `plant`, with the
/// on-board attitude determination built for the scheme's design geometry.
///
/// Zero (to rounding) for the optimal scheme when the plant is the design;
/// the fixed-angle approximation shows up as a residual that grows with the
/// angle error.
pub fn isolation_residuals(scheme: &Scheme, plant: &Geometry) -> Vec<RowResidual> {
    let s = Sensitivity::new(plant, scheme.design());
    let simple = Scheme::build(SchemeKind::Simple, scheme.design());
    let ratio = |num: f64, den: f64| (den > 0.0).then(|| num / den);
    Command::ALL
        .into_iter()
        .filter(|c| c.is_suspension())
        .map(|command| {
            let row = scheme.row(command).transpose();
            let base = simple.row(command).transpose();
            RowResidual {
                command,
                translation: ratio(
                    (row * s.sc_translation).norm(),
                    (base * s.sc_translation).norm(),
                ),
                rotation: ratio((row * s.sc_rotation).norm(), (base * s.sc_rotation).norm()),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn nominal() -> Geometry {
        Geometry::new(
            60f64.to_radians(),
            Vector3::new(0.43, 0.25, 0.012),
            Vector3::new(0.438, -0.252, -0.004),
        )
        .unwrap()
    }

    #[test]
    fn scheme_names_round_trip() {
        for k in SchemeKind::ALL {
            assert_eq!(k.name().parse::<SchemeKind>(), Ok(k));
        }
        assert!("best".parse::<SchemeKind>().is_err());
    }

    #[test]
    fn drag_free_rows_follow_general_angle_formula() {
        for angle_deg in [52.0, 60.0, 67.5] {
            let g = nominal()
                .with_opening_angle_rad(f64::to_radians(angle_deg))
                .unwrap();
            let s = Scheme::build(SchemeKind::Optimal, &g);
            let half = 0.5 * g.opening_angle_rad();
            let tol = 1e-14;
            let c = |cmd, ch| s.coefficient(cmd, ch);
            use SensorChannel as S;
            assert!((c(Command::FX, S::X1Ifo) - 0.5 / half.cos()).abs() < tol);
            assert!((c(Command::FX, S::X2Ifo) - 0.5 / half.cos()).abs() < tol);
            assert!((c(Command::FY, S::X1Ifo) - 0.5 / half.sin()).abs() < tol);
            assert!((c(Command::FY, S::X2Ifo) + 0.5 / half.sin()).abs() < tol);
            assert!((c(Command::FZ, S::Z1Grs) - 0.5).abs() < tol);
            assert!((c(Command::FZ, S::Z2Grs) - 0.5).abs() < tol);
        }
    }

    #[test]
    fn matched_optimal_residual_is_rounding() {
        let g = nominal();
        let scheme = Scheme::build(SchemeKind::Optimal, &g);
        for r in isolation_residuals(&scheme, &g) {
            for v in [r.translation, r.rotation].into_iter().flatten() {
                assert!(v < 1e-13, "{:?}", r);
            }
        }
    }
}
