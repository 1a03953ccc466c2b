//! A campaign's metrics as a typed id, [`Metric`]: what a realisation
//! records, named by its work and its parts, so a study reads
//! `outcome.metric(Metric::BudgetRms(output))` instead of a string a typo
//! turns into `None`. Its label is the record's column name without the
//! `metric__` prefix (`budget_rms:F_y1`, `force_injection:F_y1@F_X`,
//! `crosstalk:tm1_at_30_mhz`), the key of summary.json; it parses back from
//! it.
//!
//! ```
//! use dfacs_dynamics::LoopOutput;
//! use dfacs_geometry::{Command, TestMass};
//! use dfacs_montecarlo::metric::{CrosstalkFigure, Metric, SineAxis};
//!
//! let f_y1 = LoopOutput::Command(Command::Fy1);
//! assert_eq!(Metric::BudgetRms(f_y1).label(), "budget_rms:F_y1");
//! let line = Metric::ForceLine { output: f_y1, axis: SineAxis::X };
//! assert_eq!(line.label(), "force_injection:F_y1@F_X");
//! let at_30 = Metric::Crosstalk(TestMass::Two, CrosstalkFigure::At30MHz);
//! assert_eq!(at_30.label(), "crosstalk:tm2_at_30_mhz");
//! assert_eq!("guidance:tm1_x@Phi".parse::<Metric>().unwrap().label(), "guidance:tm1_x@Phi");
//! assert!("budget_rms:nope".parse::<Metric>().is_err());
//! ```

use std::fmt;
use std::str::FromStr;

use dfacs_dynamics::LoopOutput;
use dfacs_geometry::TestMass;

/// The axis of a campaign's injection sines: forces along and torques
/// about X, Y, Z of the body frame; for guidance, the attitude about
/// them (Theta, H, Phi).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SineAxis {
    /// e_X (guidance: Theta).
    X,
    /// e_Y (guidance: H).
    Y,
    /// e_Z (guidance: Phi).
    Z,
}

impl SineAxis {
    /// X, Y, Z.
    pub const ALL: [SineAxis; 3] = [SineAxis::X, SineAxis::Y, SineAxis::Z];

    fn index(self) -> usize {
        self as usize
    }
}

/// One of E7's figures per TM in a campaign.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EstimatorFigure {
    /// Recovered over injected amplitude of the sine on TM1 (1).
    AmplitudeRatio,
    /// Lowest frequency the estimate tracks, Hz.
    TrackingLimitHz,
    /// The estimate's noise over the TM acceleration requirement (1).
    NoiseOverRequirement,
}

impl EstimatorFigure {
    /// In the order of the records.
    pub const ALL: [EstimatorFigure; 3] = [
        EstimatorFigure::AmplitudeRatio,
        EstimatorFigure::TrackingLimitHz,
        EstimatorFigure::NoiseOverRequirement,
    ];

    fn suffix(self) -> &'static str {
        match self {
            EstimatorFigure::AmplitudeRatio => "amplitude_ratio",
            EstimatorFigure::TrackingLimitHz => "tracking_limit_hz",
            EstimatorFigure::NoiseOverRequirement => "noise_over_requirement",
        }
    }
}

/// One of E6's figures per TM in a campaign (ratios to the requirement).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CrosstalkFigure {
    /// The largest ratio over 10-100 mHz.
    Max10To100MHz,
    /// The ratio at 30 mHz.
    At30MHz,
}

impl CrosstalkFigure {
    /// In the order of the records.
    pub const ALL: [CrosstalkFigure; 2] =
        [CrosstalkFigure::Max10To100MHz, CrosstalkFigure::At30MHz];

    fn suffix(self) -> &'static str {
        match self {
            CrosstalkFigure::Max10To100MHz => "max_10_100_mhz",
            CrosstalkFigure::At30MHz => "at_30_mhz",
        }
    }
}

/// One metric of a campaign (see the [module](self) doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    /// `budget_rms:<output>`: the band RMS from the exact budget, in the
    /// output's unit.
    BudgetRms(LoopOutput),
    /// `noise_rms:<output>`: the band RMS of a noise run.
    NoiseRms(LoopOutput),
    /// `isolation_residual`: E8's worst `|H_optimal| / |H_simple|` (1).
    IsolationResidual,
    /// `force_injection:<output>@F_<axis>`: the line amplitude in `output`
    /// of the force sine along `axis`.
    ForceLine {
        /// The output read.
        output: LoopOutput,
        /// The sine's axis.
        axis: SineAxis,
    },
    /// `torque_injection:<output>@N_<axis>`: the same for the torque sines.
    TorqueLine {
        /// The output read.
        output: LoopOutput,
        /// The sine's axis.
        axis: SineAxis,
    },
    /// `guidance:<output>@<Theta|H|Phi>`: the same for the guidance sines.
    GuidanceLine {
        /// The output read.
        output: LoopOutput,
        /// The sine's axis.
        axis: SineAxis,
    },
    /// `estimator:tm<k>_<figure>`.
    Estimator(TestMass, EstimatorFigure),
    /// `crosstalk:tm<k>_<figure>`.
    Crosstalk(TestMass, CrosstalkFigure),
}

/// TM k and the rest of `tm<k>_<rest>`.
fn per_tm(name: &str) -> Option<(TestMass, &str)> {
    let tm = TestMass::BOTH
        .into_iter()
        .find(|tm| name.starts_with(&format!("tm{}_", tm.number())))?;
    Some((tm, &name[4..]))
}

/// The line labels of the sine works, `[work][axis]`.
const LINES: [[&str; 3]; 3] = [
    ["F_X", "F_Y", "F_Z"],
    ["N_X", "N_Y", "N_Z"],
    ["Theta", "H", "Phi"],
];

/// A value drawn on a metric's histogram as a dashed line, with its label
/// and value in the legend: a paper's figure or a threshold, in the
/// metric's unit (a fraction for the metrics [`Metric::in_percent`]).
#[derive(Clone, Debug, PartialEq)]
pub struct HistogramMark {
    /// The metric whose histogram carries it.
    pub metric: Metric,
    /// Legend text (`paper: at most 2 %`).
    pub label: String,
    /// The value, in the metric's unit.
    pub value: f64,
}

impl Metric {
    /// Whether it is a fraction the reports quote in per cent (the
    /// isolation residual, cross-talk over the requirement): its histogram
    /// is drawn in %, so figures and report read alike.
    pub fn in_percent(self) -> bool {
        matches!(self, Metric::IsolationResidual | Metric::Crosstalk(..))
    }

    /// Its name: the records' column without `metric__`, summary.json's key.
    pub fn label(self) -> String {
        match self {
            Metric::BudgetRms(o) => format!("budget_rms:{o}"),
            Metric::NoiseRms(o) => format!("noise_rms:{o}"),
            Metric::IsolationResidual => "isolation_residual".to_string(),
            Metric::ForceLine { output, axis } => {
                format!("force_injection:{output}@{}", LINES[0][axis.index()])
            }
            Metric::TorqueLine { output, axis } => {
                format!("torque_injection:{output}@{}", LINES[1][axis.index()])
            }
            Metric::GuidanceLine { output, axis } => {
                format!("guidance:{output}@{}", LINES[2][axis.index()])
            }
            Metric::Estimator(tm, figure) => {
                format!("estimator:tm{}_{}", tm.number(), figure.suffix())
            }
            Metric::Crosstalk(tm, figure) => {
                format!("crosstalk:tm{}_{}", tm.number(), figure.suffix())
            }
        }
    }

    /// What it is, in words, for a figure's title: `F_y1 band RMS, exact
    /// budget`, `F_y1 at the F_X sine`, `TM1 estimator amplitude ratio`.
    pub fn describe(self) -> String {
        let tm = |tm: TestMass| format!("TM{}", tm.number());
        match self {
            Metric::BudgetRms(o) => format!("{o} band RMS, exact budget"),
            Metric::NoiseRms(o) => format!("{o} band RMS, noise run"),
            Metric::IsolationResidual => "isolation residual |H_optimal|/|H_simple|".to_string(),
            Metric::ForceLine { output, axis } => {
                format!("{output} at the {} force sine", LINES[0][axis.index()])
            }
            Metric::TorqueLine { output, axis } => {
                format!("{output} at the {} torque sine", LINES[1][axis.index()])
            }
            Metric::GuidanceLine { output, axis } => {
                format!("{output} at the {} guidance sine", LINES[2][axis.index()])
            }
            Metric::Estimator(t, f) => format!(
                "{} estimator {}",
                tm(t),
                match f {
                    EstimatorFigure::AmplitudeRatio => "amplitude ratio",
                    EstimatorFigure::TrackingLimitHz => "tracking limit",
                    EstimatorFigure::NoiseOverRequirement => "noise over requirement",
                }
            ),
            Metric::Crosstalk(t, f) => format!(
                "{} cross-talk over requirement, {}",
                tm(t),
                match f {
                    CrosstalkFigure::Max10To100MHz => "largest at 10-100 mHz",
                    CrosstalkFigure::At30MHz => "at 30 mHz",
                }
            ),
        }
    }

    /// The metric named `name`, if there is one.
    pub fn from_label(name: &str) -> Option<Metric> {
        if name == "isolation_residual" {
            return Some(Metric::IsolationResidual);
        }
        let (work, rest) = name.split_once(':')?;
        match work {
            "budget_rms" => LoopOutput::from_label(rest).map(Metric::BudgetRms),
            "noise_rms" => LoopOutput::from_label(rest).map(Metric::NoiseRms),
            "estimator" => {
                let (tm, suffix) = per_tm(rest)?;
                let figure = EstimatorFigure::ALL
                    .into_iter()
                    .find(|f| f.suffix() == suffix)?;
                Some(Metric::Estimator(tm, figure))
            }
            "crosstalk" => {
                let (tm, suffix) = per_tm(rest)?;
                let figure = CrosstalkFigure::ALL
                    .into_iter()
                    .find(|f| f.suffix() == suffix)?;
                Some(Metric::Crosstalk(tm, figure))
            }
            "force_injection" | "torque_injection" | "guidance" => {
                let (output, line) = rest.rsplit_once('@')?;
                let output = LoopOutput::from_label(output)?;
                let w = ["force_injection", "torque_injection", "guidance"]
                    .iter()
                    .position(|&w| w == work)?;
                let axis = SineAxis::ALL
                    .into_iter()
                    .find(|a| LINES[w][a.index()] == line)?;
                Some(match w {
                    0 => Metric::ForceLine { output, axis },
                    1 => Metric::TorqueLine { output, axis },
                    _ => Metric::GuidanceLine { output, axis },
                })
            }
            _ => None,
        }
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(&self.label())
    }
}

impl FromStr for Metric {
    type Err = String;
    fn from_str(s: &str) -> Result<Metric, String> {
        Metric::from_label(s).ok_or_else(|| {
            format!(
                "unknown metric `{s}`: expected <work>:<output> (budget_rms:F_y1), \
                 <work>:<output>@<line> (force_injection:F_y1@F_X), isolation_residual, \
                 estimator:tm<k>_<figure> or crosstalk:tm<k>_<figure>"
            )
        })
    }
}

impl serde::Serialize for Metric {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.label())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::work::Work;
    use dfacs_scenario::{Override, Scenario};

    #[test]
    fn every_work_names_typed_metrics_that_parse_back() {
        let campaign = toml::toml! {
            work = ["budget_rms", "isolation_residual", "noise_rms", "force_injection",
                    "torque_injection", "guidance", "estimator", "crosstalk"]
            outputs = ["F_y1", "tm1_x", "sc_Phi"]
        };
        let s = Scenario::nominal()
            .with_overrides(&[Override::serialized("montecarlo", &campaign).unwrap()])
            .unwrap();
        let c = s.montecarlo().unwrap();
        let mut all = Vec::new();
        for name in Work::NAMES {
            let work = Work::parse(name).unwrap();
            let metrics = work.metrics(c);
            assert_eq!(
                work.metric_names(c),
                metrics.iter().map(|m| m.label()).collect::<Vec<_>>()
            );
            assert_eq!(metrics.len(), work.metric_units(c).len(), "{name}");
            for m in &metrics {
                assert!(m.label().starts_with(name), "{m} of {name}");
                assert_eq!(m.label().parse::<Metric>(), Ok(*m));
            }
            all.extend(metrics);
        }
        // E7's campaign figures are the experiment's own names.
        let estimator: Vec<String> = Work::Estimator
            .metrics(c)
            .iter()
            .map(|m| m.label())
            .collect();
        assert_eq!(
            estimator,
            dfacs_experiments::estimator_run::campaign_metric_names()
        );
        // 3 outputs: 3 + 1 + 3 + 9 + 9 + 9 + 6 + 4, none twice.
        assert_eq!(all.len(), 44);
        let mut labels: Vec<String> = all.iter().map(|m| m.label()).collect();
        labels.sort();
        labels.dedup();
        assert_eq!(labels.len(), 44);
        for bad in [
            "budget_rms:",
            "force_injection:F_y1@F_W",
            "estimator:tm3_amplitude_ratio",
        ] {
            assert!(bad.parse::<Metric>().is_err(), "{bad}");
        }
    }
}
