//! The closed loop's outputs as a typed id, [`LoopOutput`]: what a budget,
//! a frequency response or a probe reads, named by its parts so that a
//! misspelt output is a compile error. Each has the label the loop's
//! signal names, files and flags use (`tm1_acc_x`, `F_y1`, `ctrl_F_y1`),
//! parses back from it and serialises as it.
//!
//! ```
//! use dfacs_dynamics::LoopOutput;
//! use dfacs_geometry::{Command, TestMass, TmAxis};
//!
//! let acc = LoopOutput::AccelerationX(TestMass::One);
//! assert_eq!((acc.label().as_str(), acc.unit()), ("tm1_acc_x", "m/s^2"));
//! assert_eq!("F_y1".parse::<LoopOutput>().unwrap(), LoopOutput::Command(Command::Fy1));
//! assert_eq!(LoopOutput::Coordinate(TestMass::Two, TmAxis::Eta).label(), "tm2_eta");
//! assert!("tm3_acc_x".parse::<LoopOutput>().is_err());
//! ```

use std::fmt;
use std::str::FromStr;

use dfacs_geometry::{Command, SensorChannel, TestMass, TmAxis};

use crate::closed_loop::{output_unit, LOOPS};
use crate::DynamicsError;

/// A spacecraft attitude angle about e_X, e_Y, e_Z of the body frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Attitude {
    /// About e_X.
    Theta,
    /// About e_Y.
    H,
    /// About e_Z.
    Phi,
}

impl Attitude {
    /// Theta, H, Phi.
    pub const ALL: [Attitude; 3] = [Attitude::Theta, Attitude::H, Attitude::Phi];

    /// `Theta`, `H` or `Phi`.
    pub fn label(self) -> &'static str {
        match self {
            Attitude::Theta => "Theta",
            Attitude::H => "H",
            Attitude::Phi => "Phi",
        }
    }

    /// Its position in [`Attitude::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One output of the closed loop (see the [module](self) doc), in the
/// loop's output order as [`LoopOutput::all`] lists them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LoopOutput {
    /// A sensor reading with its noise (`x1_ifo`, `eta2_grs`, `Phi_ldws`), m or rad.
    Sensor(SensorChannel),
    /// A loop's control coordinate, the input of its controller
    /// (`ctrl_F_y1`), m or rad.
    Control(Command),
    /// A command as applied (`F_y1`, `N_X`), N or N m.
    Command(Command),
    /// A TM's true coordinate in its housing (`tm1_y`), m or rad.
    Coordinate(TestMass, TmAxis),
    /// The spacecraft's true attitude (`sc_Phi`), rad.
    Attitude(Attitude),
    /// A TM's true acceleration along its x axis, every force on it over
    /// its mass plus the stray acceleration (`tm1_acc_x`), m/s^2.
    AccelerationX(TestMass),
    /// The same along y (`tm1_acc_y`), m/s^2.
    AccelerationY(TestMass),
    /// The cross-talk force into a TM's x axis from its actuation
    /// (`xtalk_F_x1`), N.
    Crosstalk(TestMass),
    /// A loop's actuation before the delay (`act_F_y1`), N or N m.
    Actuation(Command),
}

impl LoopOutput {
    /// Every output, in the closed loop's order: the 21 sensors, the 15
    /// control coordinates, the 18 commands, the 12 TM coordinates, the 3
    /// S/C angles, the TM x and y accelerations, the 2 cross-talk forces
    /// and the 15 actuations.
    pub fn all() -> Vec<LoopOutput> {
        let mut all: Vec<LoopOutput> = SensorChannel::ALL.map(LoopOutput::Sensor).to_vec();
        all.extend(LOOPS.iter().map(|&(c, _)| LoopOutput::Control(c)));
        all.extend(Command::ALL.map(LoopOutput::Command));
        for tm in TestMass::BOTH {
            all.extend(TmAxis::ALL.map(|axis| LoopOutput::Coordinate(tm, axis)));
        }
        all.extend(Attitude::ALL.map(LoopOutput::Attitude));
        all.extend(TestMass::BOTH.map(LoopOutput::AccelerationX));
        all.extend(TestMass::BOTH.map(LoopOutput::AccelerationY));
        all.extend(TestMass::BOTH.map(LoopOutput::Crosstalk));
        all.extend(LOOPS.iter().map(|&(c, _)| LoopOutput::Actuation(c)));
        all
    }

    /// Its signal name (`x1_ifo`, `ctrl_F_y1`, `F_y1`, `tm1_y`, `sc_Phi`,
    /// `tm1_acc_x`, `tm2_acc_y`, `xtalk_F_x1`, `act_N_Z`).
    pub fn label(self) -> String {
        match self {
            LoopOutput::Sensor(ch) => ch.label().to_string(),
            LoopOutput::Control(c) => format!("ctrl_{c}"),
            LoopOutput::Command(c) => c.label().to_string(),
            LoopOutput::Coordinate(tm, axis) => format!("tm{}_{}", tm.number(), axis.label()),
            LoopOutput::Attitude(a) => format!("sc_{}", a.label()),
            LoopOutput::AccelerationX(tm) => format!("tm{}_acc_x", tm.number()),
            LoopOutput::AccelerationY(tm) => format!("tm{}_acc_y", tm.number()),
            LoopOutput::Crosstalk(tm) => format!("xtalk_F_x{}", tm.number()),
            LoopOutput::Actuation(c) => format!("act_{c}"),
        }
    }

    /// Its SI unit: `m` or `rad` for readings and coordinates, `N` or
    /// `N m` for commands, actuations and cross-talk forces, `m/s^2` for
    /// accelerations.
    pub fn unit(self) -> &'static str {
        output_unit(&self.label()).expect("every closed-loop output has a unit")
    }

    /// The output named `label`, if the loop has one.
    pub fn from_label(label: &str) -> Option<LoopOutput> {
        LoopOutput::all().into_iter().find(|o| o.label() == label)
    }
}

impl From<Command> for LoopOutput {
    fn from(c: Command) -> LoopOutput {
        LoopOutput::Command(c)
    }
}

impl fmt::Display for LoopOutput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(&self.label())
    }
}

impl FromStr for LoopOutput {
    type Err = DynamicsError;
    /// The output of that name; else [`DynamicsError::UnknownSignal`].
    fn from_str(s: &str) -> Result<LoopOutput, DynamicsError> {
        LoopOutput::from_label(s).ok_or_else(|| DynamicsError::UnknownSignal {
            kind: "output",
            name: s.to_string(),
        })
    }
}

impl serde::Serialize for LoopOutput {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.label())
    }
}
