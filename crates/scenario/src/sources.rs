//! The closed loop's noise sources as a typed id: one of the 44 channels a
//! scenario's `[noise]` section shapes (the dynamics input of source `s`
//! is `noise_<s>`). A budget, a premise figure or a campaign names its
//! sources by [`NoiseSource`], so a misspelt source is a compile error;
//! each serialises as its label, so files keep their keys.
//!
//! ```
//! use dfacs_scenario::NoiseSource;
//!
//! assert_eq!(NoiseSource::thrust_F_X.label(), "thrust_F_X");
//! assert_eq!(NoiseSource::thrust_F_X.unit(), "N");
//! assert_eq!("acc_x2".parse::<NoiseSource>(), Ok(NoiseSource::acc_x2));
//! assert_eq!(NoiseSource::ALL.len(), 44);
//! assert!(NoiseSource::thrust_F_X.is_thrust());
//! ```

use std::fmt;
use std::str::FromStr;

/// What kind of noise a source is, as the `[noise]` section groups them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SourceKind {
    /// IFO readout of a TM's x, eta or phi (m, rad).
    Ifo,
    /// GRS readout of a TM coordinate (m, rad).
    Grs,
    /// A raw LDWS angle (rad).
    Ldws,
    /// Micro-thruster force along X, Y or Z (N).
    ThrustForce,
    /// Micro-thruster torque about X, Y or Z (N m).
    ThrustTorque,
    /// Electrostatic suspension force along y or z of a TM (N).
    SuspensionForce,
    /// Electrostatic suspension torque about x, y or z of a TM (N m).
    SuspensionTorque,
    /// Stray acceleration of a TM along x, y or z (m/s^2).
    Acceleration,
}

impl SourceKind {
    /// The unit of the source's ASD, per sqrt(Hz): `m`, `rad`, `N`, `N m`
    /// or `m/s^2` (IFO and GRS sources are `m` along an axis, `rad` about one).
    fn unit(self, label: &str) -> &'static str {
        match self {
            SourceKind::Ifo | SourceKind::Grs => {
                if ["x", "y", "z"].iter().any(|a| label.starts_with(a)) {
                    "m"
                } else {
                    "rad"
                }
            }
            SourceKind::Ldws => "rad",
            SourceKind::ThrustForce | SourceKind::SuspensionForce => "N",
            SourceKind::ThrustTorque | SourceKind::SuspensionTorque => "N m",
            SourceKind::Acceleration => "m/s^2",
        }
    }
}

/// One noise source of the closed loop (see the [module](self) doc).
/// Ordered as [`NoiseSource::ALL`], the dynamics' input order.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NoiseSource(u8);

macro_rules! sources {
    ($($name:ident: $kind:ident),* $(,)?) => {
        /// Label and kind of every source, in [`NoiseSource::ALL`] order.
        const TABLE: &[(&str, SourceKind)] = &[$((stringify!($name), SourceKind::$kind)),*];

        #[allow(non_upper_case_globals)]
        impl NoiseSource {
            sources!(@consts 0u8; $($name),*);
        }
    };
    (@consts $i:expr; $name:ident $(, $rest:ident)*) => {
        #[doc = concat!("The `", stringify!($name), "` noise channel.")]
        pub const $name: NoiseSource = NoiseSource($i);
        sources!(@consts $i + 1u8; $($rest),*);
    };
    (@consts $i:expr;) => {};
}

sources! {
    x1_ifo: Ifo, eta1_ifo: Ifo, phi1_ifo: Ifo,
    x2_ifo: Ifo, eta2_ifo: Ifo, phi2_ifo: Ifo,
    x1_grs: Grs, y1_grs: Grs, z1_grs: Grs, theta1_grs: Grs, eta1_grs: Grs, phi1_grs: Grs,
    x2_grs: Grs, y2_grs: Grs, z2_grs: Grs, theta2_grs: Grs, eta2_grs: Grs, phi2_grs: Grs,
    eta1_ldws: Ldws, phi1_ldws: Ldws, eta2_ldws: Ldws, phi2_ldws: Ldws,
    thrust_F_X: ThrustForce, thrust_F_Y: ThrustForce, thrust_F_Z: ThrustForce,
    thrust_N_X: ThrustTorque, thrust_N_Y: ThrustTorque, thrust_N_Z: ThrustTorque,
    sus_F_y1: SuspensionForce, sus_F_z1: SuspensionForce,
    sus_N_x1: SuspensionTorque, sus_N_y1: SuspensionTorque, sus_N_z1: SuspensionTorque,
    sus_F_y2: SuspensionForce, sus_F_z2: SuspensionForce,
    sus_N_x2: SuspensionTorque, sus_N_y2: SuspensionTorque, sus_N_z2: SuspensionTorque,
    acc_x1: Acceleration, acc_y1: Acceleration, acc_z1: Acceleration,
    acc_x2: Acceleration, acc_y2: Acceleration, acc_z2: Acceleration,
}

impl NoiseSource {
    /// Every source, in the dynamics' input order: the IFO x, eta, phi and
    /// GRS x..phi of each TM, the 4 raw LDWS angles, the 6 thrust channels,
    /// the 10 suspension channels (y, z, theta, eta, phi per TM) and the 6
    /// TM stray accelerations.
    pub const ALL: [NoiseSource; 44] = {
        let mut all = [NoiseSource(0); 44];
        let mut i = 0;
        while i < 44 {
            all[i] = NoiseSource(i as u8);
            i += 1;
        }
        all
    };

    /// Its label: the channel name of files and flags (`x1_ifo`,
    /// `thrust_F_X`, `sus_N_z2`, `acc_x1`).
    pub fn label(self) -> &'static str {
        TABLE[self.0 as usize].0
    }

    /// Its kind.
    pub fn kind(self) -> SourceKind {
        TABLE[self.0 as usize].1
    }

    /// Its position in [`NoiseSource::ALL`].
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The unit of its ASD, per sqrt(Hz): `m`, `rad`, `N`, `N m` or `m/s^2`.
    pub fn unit(self) -> &'static str {
        self.kind().unit(self.label())
    }

    /// Whether it is a micro-thruster force or torque (the channels
    /// "degraded stability" scales).
    pub fn is_thrust(self) -> bool {
        matches!(
            self.kind(),
            SourceKind::ThrustForce | SourceKind::ThrustTorque
        )
    }

    /// The closed-loop input it drives: `noise_<label>`.
    pub fn input_name(self) -> String {
        format!("noise_{}", self.label())
    }

    /// The source labelled `label`, if there is one.
    pub fn from_label(label: &str) -> Option<NoiseSource> {
        NoiseSource::ALL.into_iter().find(|s| s.label() == label)
    }
}

impl fmt::Debug for NoiseSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "NoiseSource::{}", self.label())
    }
}

impl fmt::Display for NoiseSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.label())
    }
}

impl FromStr for NoiseSource {
    type Err = String;
    fn from_str(s: &str) -> Result<NoiseSource, String> {
        NoiseSource::from_label(s).ok_or_else(|| {
            format!(
                "unknown noise source `{s}`: expected one of x1_ifo, ..., thrust_F_X, ..., \
                 sus_F_y1, ..., acc_z2 (`dfacs noise --help` lists them)"
            )
        })
    }
}

impl serde::Serialize for NoiseSource {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_distinct_and_parse_back() {
        for s in NoiseSource::ALL {
            assert_eq!(NoiseSource::from_label(s.label()), Some(s));
            assert_eq!(s.label().parse::<NoiseSource>(), Ok(s));
        }
        let mut labels: Vec<&str> = NoiseSource::ALL.iter().map(|s| s.label()).collect();
        labels.sort();
        labels.dedup();
        assert_eq!(labels.len(), 44);
        assert!("thrust_F_W".parse::<NoiseSource>().is_err());
    }

    #[test]
    fn each_source_takes_its_own_shape() {
        // Floors that differ entry by entry, so a source reading its
        // neighbour's fails.
        let s = crate::Scenario::nominal()
            .with_overrides(&[
                crate::Override::new(
                    "noise.grs.position_floor_m_per_sqrt_hz",
                    vec![1e-9, 2e-9, 3e-9],
                ),
                crate::Override::new(
                    "noise.grs.angle_floor_rad_per_sqrt_hz",
                    vec![4e-8, 5e-8, 6e-8],
                ),
                crate::Override::new(
                    "noise.suspension.torque_floor_n_m_per_sqrt_hz",
                    vec![1e-15, 2e-15, 3e-15],
                ),
            ])
            .unwrap();
        let n = s.noise();
        let mut grs: Vec<f64> = n.grs.iter().map(|g| g.floor).collect();
        grs.dedup();
        assert_eq!(grs.len(), 6);
        let floor = |src: NoiseSource, degraded: bool| n.shape(src, degraded).floor;
        assert_eq!(floor(NoiseSource::x2_ifo, false), n.ifo_x.floor);
        assert_eq!(floor(NoiseSource::phi2_ifo, false), n.ifo_angle.floor);
        for (src, k) in [
            NoiseSource::x2_grs,
            NoiseSource::eta2_grs,
            NoiseSource::phi1_grs,
        ]
        .into_iter()
        .zip([0, 4, 5])
        {
            assert_eq!(floor(src, false), n.grs[k].floor, "{src}");
        }
        assert_eq!(
            floor(NoiseSource::sus_F_z2, false),
            n.suspension_force[1].floor
        );
        assert_eq!(
            floor(NoiseSource::sus_N_y2, false),
            n.suspension_torque[1].floor
        );
        assert_eq!(
            floor(NoiseSource::thrust_F_Z, false),
            n.thrust_force[2].floor
        );
        assert_eq!(
            floor(NoiseSource::thrust_N_Y, true),
            n.thrust_torque[1].floor * n.degraded_torque_factor
        );
        assert_eq!(
            floor(NoiseSource::sus_N_x1, true),
            n.suspension_torque[0].floor
        );
        // channels() is ALL with these shapes.
        let channels = n.channels(true);
        assert_eq!(channels.len(), 44);
        for (c, src) in channels.iter().zip(NoiseSource::ALL) {
            assert_eq!((c.source, c.shape), (src, n.shape(src, true)));
        }
    }

    #[test]
    fn units_follow_the_coordinate() {
        assert_eq!(NoiseSource::x1_ifo.unit(), "m");
        assert_eq!(NoiseSource::eta2_ifo.unit(), "rad");
        assert_eq!(NoiseSource::z2_grs.unit(), "m");
        assert_eq!(NoiseSource::theta1_grs.unit(), "rad");
        assert_eq!(NoiseSource::phi2_ldws.unit(), "rad");
        assert_eq!(NoiseSource::thrust_N_Z.unit(), "N m");
        assert_eq!(NoiseSource::sus_F_z2.unit(), "N");
        assert_eq!(NoiseSource::sus_N_y1.unit(), "N m");
        assert_eq!(NoiseSource::acc_y1.unit(), "m/s^2");
    }
}
