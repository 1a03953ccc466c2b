//! The typed keys of the reports: which output an experiment analysed and
//! which axis a sine drove. Reports are keyed by these (and by
//! [`SchemeKind`](dfacs_geometry::SchemeKind)), so a misspelt key is a
//! compile error, not a missing entry; each serialises as its label, so
//! the files keep their keys (`"F_y1"`, `"y1"`, `"Phi"`).
//!
//! ```
//! use dfacs_experiments::{Axis, Output};
//! use dfacs_geometry::{TestMass, TmAxis};
//!
//! assert_eq!(Output::F_y1.label(), "F_y1");
//! let y1 = Output::tm(TestMass::One, TmAxis::Y);
//! assert_eq!((y1.label(), y1.closed_loop_output().as_str(), y1.unit()), ("y1", "tm1_y", "m"));
//! assert_eq!("theta2".parse::<Output>(), Ok(Output::tm(TestMass::Two, TmAxis::Theta)));
//! assert_eq!(Axis::Phi.label(), "Phi");
//! ```

use std::fmt;
use std::str::FromStr;

/// `Ord`, `Serialize` and `Display` of a report key by its `label()`, so
/// that a map keyed by it keeps the order and the keys its string-keyed
/// summary had.
macro_rules! ordered_by_label {
    ($($t:ty),*) => {$(
        impl Ord for $t {
            fn cmp(&self, other: &Self) -> std::cmp::Ordering {
                self.label().cmp(&other.label())
            }
        }
        impl PartialOrd for $t {
            fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(other))
            }
        }
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(
                &self,
                s: S,
            ) -> std::result::Result<S::Ok, S::Error> {
                s.serialize_str(&self.label())
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.pad(&self.label())
            }
        }
    )*};
}
pub(crate) use ordered_by_label;

use dfacs_geometry::{Command, TestMass, TmAxis};

/// An axis of the spacecraft body frame B that an injection drives: a
/// force or torque along or about X, Y, Z, or an attitude guidance about
/// Theta, H, Phi (the rotations about e_X, e_Y, e_Z).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Axis {
    /// e_X (forces and torques).
    X,
    /// e_Y.
    Y,
    /// e_Z.
    Z,
    /// Attitude about e_X (guidance).
    Theta,
    /// Attitude about e_Y.
    H,
    /// Attitude about e_Z.
    Phi,
}

impl Axis {
    /// The label reports and summaries use: `X`, `Y`, `Z`, `Theta`, `H`, `Phi`.
    pub fn label(self) -> &'static str {
        match self {
            Axis::X => "X",
            Axis::Y => "Y",
            Axis::Z => "Z",
            Axis::Theta => "Theta",
            Axis::H => "H",
            Axis::Phi => "Phi",
        }
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.label())
    }
}

impl FromStr for Axis {
    type Err = String;
    fn from_str(s: &str) -> Result<Axis, String> {
        [Axis::X, Axis::Y, Axis::Z, Axis::Theta, Axis::H, Axis::Phi]
            .into_iter()
            .find(|a| a.label() == s)
            .ok_or_else(|| format!("unknown axis `{s}`: expected X, Y, Z, Theta, H or Phi"))
    }
}

impl serde::Serialize for Axis {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}

/// An output an injection experiment analyses: a suspension (or any)
/// command, or a test mass's true coordinate in its housing (the jitter of
/// E4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Output {
    /// A command (`F_y1`, `N_z2`), N or N m.
    Command(Command),
    /// TM k's coordinate along or about `axis` in its housing (`y1` is the
    /// closed-loop output `tm1_y`), m or rad.
    Coordinate(TestMass, TmAxis),
}

/// The labels of the TM coordinates: `[tm][axis]`.
const COORDINATE_LABELS: [[&str; 6]; 2] = [
    ["x1", "y1", "z1", "theta1", "eta1", "phi1"],
    ["x2", "y2", "z2", "theta2", "eta2", "phi2"],
];

#[allow(non_upper_case_globals)]
impl Output {
    /// The suspension force on TM1 along y1.
    pub const F_y1: Output = Output::Command(Command::Fy1);
    /// The suspension force on TM1 along z1.
    pub const F_z1: Output = Output::Command(Command::Fz1);
    /// The suspension torque on TM1 about x1.
    pub const N_x1: Output = Output::Command(Command::Nx1);
    /// The suspension torque on TM1 about y1.
    pub const N_y1: Output = Output::Command(Command::Ny1);
    /// The suspension torque on TM1 about z1.
    pub const N_z1: Output = Output::Command(Command::Nz1);
    /// The suspension force on TM2 along y2.
    pub const F_y2: Output = Output::Command(Command::Fy2);
    /// The suspension force on TM2 along z2.
    pub const F_z2: Output = Output::Command(Command::Fz2);
    /// The suspension torque on TM2 about x2.
    pub const N_x2: Output = Output::Command(Command::Nx2);
    /// The suspension torque on TM2 about y2.
    pub const N_y2: Output = Output::Command(Command::Ny2);
    /// The suspension torque on TM2 about z2.
    pub const N_z2: Output = Output::Command(Command::Nz2);

    /// TM `tm`'s coordinate `axis` in its housing.
    pub const fn tm(tm: TestMass, axis: TmAxis) -> Output {
        Output::Coordinate(tm, axis)
    }

    /// The label of reports, CSV columns and figures: the command's
    /// (`F_y1`) or the coordinate's with its TM number (`y1`, `theta2`).
    pub fn label(self) -> &'static str {
        match self {
            Output::Command(c) => c.label(),
            Output::Coordinate(tm, axis) => COORDINATE_LABELS[tm.index()][axis.index()],
        }
    }

    /// The closed-loop output it is (`F_y1`, `tm1_y`).
    pub fn closed_loop_output(self) -> String {
        match self {
            Output::Command(c) => c.label().to_string(),
            Output::Coordinate(tm, axis) => format!("tm{}_{}", tm.number(), axis.label()),
        }
    }

    /// Its SI unit: `N` for a force, `N m` for a torque, `m` for a
    /// displacement, `rad` for an angle.
    pub fn unit(self) -> &'static str {
        match self {
            Output::Command(c) if c.label().starts_with('F') => "N",
            Output::Command(_) => "N m",
            Output::Coordinate(_, axis) if axis.index() < 3 => "m",
            Output::Coordinate(..) => "rad",
        }
    }

    /// The output labelled `label`, if there is one.
    pub fn from_label(label: &str) -> Option<Output> {
        if let Some(c) = Command::from_label(label) {
            return Some(Output::Command(c));
        }
        TestMass::BOTH.into_iter().find_map(|tm| {
            TmAxis::ALL
                .into_iter()
                .find(|a| COORDINATE_LABELS[tm.index()][a.index()] == label)
                .map(|a| Output::Coordinate(tm, a))
        })
    }
}

impl From<Output> for dfacs_dynamics::LoopOutput {
    /// The closed-loop output it is: the command, or the TM coordinate
    /// (`y1` is `tm1_y`).
    fn from(o: Output) -> dfacs_dynamics::LoopOutput {
        match o {
            Output::Command(c) => dfacs_dynamics::LoopOutput::Command(c),
            Output::Coordinate(tm, axis) => dfacs_dynamics::LoopOutput::Coordinate(tm, axis),
        }
    }
}

impl fmt::Display for Output {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.label())
    }
}

impl FromStr for Output {
    type Err = String;
    fn from_str(s: &str) -> Result<Output, String> {
        Output::from_label(s).ok_or_else(|| {
            format!(
                "unknown output `{s}`: expected a command (F_y1) or a TM coordinate (y1, theta2)"
            )
        })
    }
}

impl serde::Serialize for Output {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}
