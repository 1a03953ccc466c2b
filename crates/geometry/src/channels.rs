//! Channel vocabularies: the 21 sensor channels, the 18 command channels and
//! the 4 raw LDWS angles, in the paper's order and with its labels.
//!
//! The labels (`x1_ifo`, `theta2_grs`, `Phi_ldws`, `F_y1`, `N_z2`, ...) are the
//! names users see in tables, CSV headers and logs; the enum order is the
//! column (sensor) and row (command) order of every scheme matrix.

use std::fmt;

/// Number of sensor channels (columns of a scheme matrix).
pub const N_SENSORS: usize = 21;
/// Number of command channels (rows of a scheme matrix).
pub const N_COMMANDS: usize = 18;
/// Number of raw LDWS angles (eta and phi of the beam received by each MOSA).
pub const N_LDWS_ANGLES: usize = 4;

/// One of the two test masses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TestMass {
    /// Test mass 1, in housing H1 (turned by +phi_m/2 about e_Z).
    One,
    /// Test mass 2, in housing H2 (turned by -phi_m/2 about e_Z).
    Two,
}

impl TestMass {
    /// Both test masses, in order.
    pub const BOTH: [TestMass; 2] = [TestMass::One, TestMass::Two];

    /// 0 for TM1, 1 for TM2.
    pub fn index(self) -> usize {
        match self {
            TestMass::One => 0,
            TestMass::Two => 1,
        }
    }

    /// The other test mass.
    pub fn other(self) -> TestMass {
        match self {
            TestMass::One => TestMass::Two,
            TestMass::Two => TestMass::One,
        }
    }

    /// +1 for TM1, -1 for TM2: the sign of the housing's turn about e_Z.
    pub fn turn_sign(self) -> f64 {
        match self {
            TestMass::One => 1.0,
            TestMass::Two => -1.0,
        }
    }

    /// 1 or 2, as in the paper's subscripts.
    pub fn number(self) -> u8 {
        self.index() as u8 + 1
    }

    /// `tm1` or `tm2`, as outputs and reports name it.
    pub fn label(self) -> &'static str {
        ["tm1", "tm2"][self.index()]
    }
}

impl fmt::Display for TestMass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.label())
    }
}

/// Serialised as its label, `tm1` or `tm2`.
impl serde::Serialize for TestMass {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}

/// Coordinates of a test mass in its housing, in the order used throughout:
/// displacement x, y, z then attitude theta, eta, phi.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TmAxis {
    /// Displacement along the sensitive axis e_xk.
    X,
    /// Displacement along e_yk.
    Y,
    /// Displacement along e_zk.
    Z,
    /// Rotation about e_xk.
    Theta,
    /// Rotation about e_yk.
    Eta,
    /// Rotation about e_zk.
    Phi,
}

impl TmAxis {
    /// All six axes, in order.
    pub const ALL: [TmAxis; 6] = [
        TmAxis::X,
        TmAxis::Y,
        TmAxis::Z,
        TmAxis::Theta,
        TmAxis::Eta,
        TmAxis::Phi,
    ];

    /// 0..6 in the order x, y, z, theta, eta, phi.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Lower-case label: `x`, `y`, `z`, `theta`, `eta`, `phi`.
    pub fn label(self) -> &'static str {
        ["x", "y", "z", "theta", "eta", "phi"][self as usize]
    }
}

macro_rules! channel_enum {
    (
        $(#[$meta:meta])*
        $name:ident, $count:expr, $what:literal {
            $($(#[$vmeta:meta])* $variant:ident => $label:literal, $symbol:literal;)*
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum $name {
            $($(#[$vmeta])* $variant,)*
        }

        impl $name {
            /// Every channel, in matrix order.
            pub const ALL: [$name; $count] = [$($name::$variant,)*];

            /// Position in matrix order.
            pub fn index(self) -> usize {
                self as usize
            }

            /// The label users see (CSV headers, JSON, logs).
            pub fn label(self) -> &'static str {
                match self {
                    $($name::$variant => $label,)*
                }
            }

            /// The paper's symbol, for human-readable tables.
            pub fn symbol(self) -> &'static str {
                match self {
                    $($name::$variant => $symbol,)*
                }
            }

            /// Every label, in matrix order.
            pub fn labels() -> [&'static str; $count] {
                Self::ALL.map(|c| c.label())
            }

            /// Looks a channel up by its label.
            pub fn from_label(label: &str) -> Option<$name> {
                Self::ALL.into_iter().find(|c| c.label() == label)
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.pad(self.label())
            }
        }

        /// Serialised as its label.
        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.label())
            }
        }

        impl std::str::FromStr for $name {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                $name::from_label(s).ok_or_else(|| {
                    format!(
                        "unknown {} `{}`; expected one of: {}",
                        $what,
                        s,
                        $name::labels().join(", ")
                    )
                })
            }
        }
    };
}

channel_enum! {
    /// The 21 sensor channels, in the column order of the paper's scheme tables.
    SensorChannel, N_SENSORS, "sensor channel" {
        /// S/C attitude about e_X from attitude determination on the LDWS angles.
        ThetaLdws => "Theta_ldws", "Θ";
        /// S/C attitude about e_Y from the LDWS.
        HLdws => "H_ldws", "H";
        /// S/C attitude about e_Z from the LDWS.
        PhiLdws => "Phi_ldws", "Φ";
        /// TM1 longitudinal displacement, interferometer.
        X1Ifo => "x1_ifo", "x1";
        /// TM1 rotation about e_y1, interferometer DWS.
        Eta1Ifo => "eta1_ifo", "η1";
        /// TM1 rotation about e_z1, interferometer DWS.
        Phi1Ifo => "phi1_ifo", "φ1";
        /// TM2 longitudinal displacement, interferometer.
        X2Ifo => "x2_ifo", "x2";
        /// TM2 rotation about e_y2, interferometer DWS.
        Eta2Ifo => "eta2_ifo", "η2";
        /// TM2 rotation about e_z2, interferometer DWS.
        Phi2Ifo => "phi2_ifo", "φ2";
        /// TM1 displacement along e_x1, capacitive sensing.
        X1Grs => "x1_grs", "x1";
        /// TM1 displacement along e_y1, capacitive sensing.
        Y1Grs => "y1_grs", "y1";
        /// TM1 displacement along e_z1, capacitive sensing.
        Z1Grs => "z1_grs", "z1";
        /// TM1 rotation about e_x1, capacitive sensing.
        Theta1Grs => "theta1_grs", "θ1";
        /// TM1 rotation about e_y1, capacitive sensing.
        Eta1Grs => "eta1_grs", "η1";
        /// TM1 rotation about e_z1, capacitive sensing.
        Phi1Grs => "phi1_grs", "φ1";
        /// TM2 displacement along e_x2, capacitive sensing.
        X2Grs => "x2_grs", "x2";
        /// TM2 displacement along e_y2, capacitive sensing.
        Y2Grs => "y2_grs", "y2";
        /// TM2 displacement along e_z2, capacitive sensing.
        Z2Grs => "z2_grs", "z2";
        /// TM2 rotation about e_x2, capacitive sensing.
        Theta2Grs => "theta2_grs", "θ2";
        /// TM2 rotation about e_y2, capacitive sensing.
        Eta2Grs => "eta2_grs", "η2";
        /// TM2 rotation about e_z2, capacitive sensing.
        Phi2Grs => "phi2_grs", "φ2";
    }
}

impl SensorChannel {
    /// The sensor subsystem: `ldws`, `ifo` or `grs`.
    pub fn subsystem(self) -> &'static str {
        self.label().rsplit('_').next().unwrap_or("")
    }

    /// The GRS channel of `tm` along `axis`.
    pub fn grs(tm: TestMass, axis: TmAxis) -> SensorChannel {
        let base = match tm {
            TestMass::One => SensorChannel::X1Grs.index(),
            TestMass::Two => SensorChannel::X2Grs.index(),
        };
        SensorChannel::ALL[base + axis.index()]
    }

    /// The interferometer channel of `tm` along `axis`, if the IFO senses it
    /// (x, eta and phi only).
    pub fn ifo(tm: TestMass, axis: TmAxis) -> Option<SensorChannel> {
        let base = match tm {
            TestMass::One => SensorChannel::X1Ifo.index(),
            TestMass::Two => SensorChannel::X2Ifo.index(),
        };
        let offset = match axis {
            TmAxis::X => 0,
            TmAxis::Eta => 1,
            TmAxis::Phi => 2,
            _ => return None,
        };
        Some(SensorChannel::ALL[base + offset])
    }

    /// The channel the paper uses as the "own" measurement of `tm`'s `axis`:
    /// the IFO where it senses the axis (x, eta, phi), the GRS otherwise.
    pub fn preferred(tm: TestMass, axis: TmAxis) -> SensorChannel {
        SensorChannel::ifo(tm, axis).unwrap_or_else(|| SensorChannel::grs(tm, axis))
    }
}

channel_enum! {
    /// The 18 command channels, in the row order of the paper's scheme tables.
    Command, N_COMMANDS, "command" {
        /// Attitude torque about e_X (micro-thrust).
        NX => "N_X", "N_X";
        /// Attitude torque about e_Y (micro-thrust).
        NY => "N_Y", "N_Y";
        /// Attitude torque about e_Z (micro-thrust).
        NZ => "N_Z", "N_Z";
        /// Drag-free force along e_X (micro-thrust).
        FX => "F_X", "F_X";
        /// Drag-free force along e_Y (micro-thrust).
        FY => "F_Y", "F_Y";
        /// Drag-free force along e_Z (micro-thrust).
        FZ => "F_Z", "F_Z";
        /// Suspension force on TM1 along e_x1 (never commanded: x1 is free-falling).
        Fx1 => "F_x1", "F_x1";
        /// Suspension force on TM1 along e_y1.
        Fy1 => "F_y1", "F_y1";
        /// Suspension force on TM1 along e_z1.
        Fz1 => "F_z1", "F_z1";
        /// Suspension torque on TM1 about e_x1.
        Nx1 => "N_x1", "N_x1";
        /// Suspension torque on TM1 about e_y1.
        Ny1 => "N_y1", "N_y1";
        /// Suspension torque on TM1 about e_z1.
        Nz1 => "N_z1", "N_z1";
        /// Suspension force on TM2 along e_x2 (never commanded).
        Fx2 => "F_x2", "F_x2";
        /// Suspension force on TM2 along e_y2.
        Fy2 => "F_y2", "F_y2";
        /// Suspension force on TM2 along e_z2.
        Fz2 => "F_z2", "F_z2";
        /// Suspension torque on TM2 about e_x2.
        Nx2 => "N_x2", "N_x2";
        /// Suspension torque on TM2 about e_y2.
        Ny2 => "N_y2", "N_y2";
        /// Suspension torque on TM2 about e_z2.
        Nz2 => "N_z2", "N_z2";
    }
}

impl Command {
    /// The suspension command on `tm` along `axis`.
    pub fn suspension(tm: TestMass, axis: TmAxis) -> Command {
        let base = match tm {
            TestMass::One => Command::Fx1.index(),
            TestMass::Two => Command::Fx2.index(),
        };
        Command::ALL[base + axis.index()]
    }

    /// The test mass and axis of a suspension command, `None` for S/C commands.
    pub fn tm_axis(self) -> Option<(TestMass, TmAxis)> {
        let i = self.index();
        match i {
            6..=11 => Some((TestMass::One, TmAxis::ALL[i - 6])),
            12..=17 => Some((TestMass::Two, TmAxis::ALL[i - 12])),
            _ => None,
        }
    }

    /// True for the twelve test-mass suspension rows.
    pub fn is_suspension(self) -> bool {
        self.tm_axis().is_some()
    }

    /// True for the suspension rows that act on translation (F_yk, F_zk; F_xk included).
    pub fn is_translational_suspension(self) -> bool {
        matches!(self.tm_axis(), Some((_, TmAxis::X | TmAxis::Y | TmAxis::Z)))
    }
}

channel_enum! {
    /// The four raw LDWS angles: the telescope pointing error of each MOSA
    /// about its own e_y (eta) and e_z (phi) axes.
    LdwsAngle, N_LDWS_ANGLES, "LDWS angle" {
        /// MOSA 1 pointing error about e_y1.
        Eta1 => "eta1_ldws", "η1";
        /// MOSA 1 pointing error about e_z1.
        Phi1 => "phi1_ldws", "φ1";
        /// MOSA 2 pointing error about e_y2.
        Eta2 => "eta2_ldws", "η2";
        /// MOSA 2 pointing error about e_z2.
        Phi2 => "phi2_ldws", "φ2";
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_round_trip_and_are_unique() {
        for c in SensorChannel::ALL {
            assert_eq!(SensorChannel::from_label(c.label()), Some(c));
        }
        for c in Command::ALL {
            assert_eq!(c.label().parse::<Command>(), Ok(c));
        }
        let mut labels: Vec<_> = SensorChannel::labels().to_vec();
        labels.sort();
        labels.dedup();
        assert_eq!(labels.len(), N_SENSORS);
        assert!("nope".parse::<Command>().unwrap_err().contains("N_z2"));
    }

    #[test]
    fn channel_helpers_agree_with_labels() {
        for tm in TestMass::BOTH {
            for axis in TmAxis::ALL {
                let grs = SensorChannel::grs(tm, axis);
                assert_eq!(grs.label(), format!("{}{}_grs", axis.label(), tm.number()));
                let cmd = Command::suspension(tm, axis);
                assert_eq!(cmd.tm_axis(), Some((tm, axis)));
                if let Some(ifo) = SensorChannel::ifo(tm, axis) {
                    assert_eq!(ifo.label(), format!("{}{}_ifo", axis.label(), tm.number()));
                }
            }
        }
        assert_eq!(SensorChannel::PhiLdws.subsystem(), "ldws");
        assert_eq!(Command::NX.tm_axis(), None);
    }
}
