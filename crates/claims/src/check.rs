//! A check of a claim: the figure it compared, the threshold it compared
//! it with, and the state that follows.

use serde::Serialize;

/// What a check's figure must satisfy. A NaN figure satisfies none.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Threshold {
    /// At least the value (`x >= value`).
    AtLeast(f64),
    /// Greater than the value (`x > value`).
    Above(f64),
    /// Less than the value (`x < value`).
    Below(f64),
    /// At most the value (`x <= value`).
    AtMost(f64),
    /// At most a fraction of a measured reference (`x <= fraction * reference`).
    AtMostFractionOf {
        /// The fraction.
        fraction: f64,
        /// The figure it is a fraction of.
        reference: f64,
    },
    /// Between the bounds, both included (`low <= x <= high`).
    Between {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Strictly between the bounds (`low < x < high`).
    StrictlyBetween {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Closer to the target than the tolerance (`|x - target| < tolerance`).
    Near {
        /// The value aimed at.
        target: f64,
        /// The largest distance allowed (excluded).
        tolerance: f64,
    },
    /// Within `count` standard errors of the target (`|x - target| <= count * sigma`).
    WithinSigmas {
        /// The value aimed at.
        target: f64,
        /// One standard error.
        sigma: f64,
        /// Standard errors allowed.
        count: f64,
    },
    /// Finite and within a factor of the target either way
    /// (`x / target < factor` and `target / x < factor`).
    WithinFactor {
        /// The value aimed at.
        target: f64,
        /// The factor allowed (excluded).
        factor: f64,
    },
    /// One of these names: a categorical check, which compares no figure.
    OneOf(&'static [&'static str]),
}

impl Threshold {
    /// What a figure must be, as the report's check tables print it:
    /// `>= 3`, `< 2`, `<= 1e-9 x 4.2e-12`, `0.015 .. 0.025`, `4.5 / 1.5 .. x 1.5`.
    pub fn describe(&self) -> String {
        let n = dfacs_geometry::shown;
        match *self {
            Threshold::AtLeast(v) => format!(">= {}", n(v)),
            Threshold::Above(v) => format!("> {}", n(v)),
            Threshold::Below(v) => format!("< {}", n(v)),
            Threshold::AtMost(v) => format!("<= {}", n(v)),
            Threshold::AtMostFractionOf {
                fraction,
                reference,
            } => format!("<= {} x {reference:.3e}", n(fraction)),
            Threshold::Between { low, high } => format!("{} ..= {}", n(low), n(high)),
            Threshold::StrictlyBetween { low, high } => {
                format!("{} .. {} (excluded)", n(low), n(high))
            }
            Threshold::Near { target, tolerance } => format!("{} +/- {}", n(target), n(tolerance)),
            Threshold::WithinSigmas {
                target,
                sigma,
                count,
            } => format!("{target:.3e} +/- {} x {sigma:.2e}", n(count)),
            Threshold::WithinFactor { target, factor } => {
                format!(
                    "{} / {} .. {} x {}",
                    n(target),
                    n(factor),
                    n(target),
                    n(factor)
                )
            }
            Threshold::OneOf(names) => format!("one of {}", names.join(", ")),
        }
    }

    /// Whether `x` satisfies the threshold: false for a NaN `x`, and for
    /// every `x` under [`Threshold::OneOf`].
    pub fn admits(&self, x: f64) -> bool {
        match *self {
            Threshold::AtLeast(v) => x >= v,
            Threshold::Above(v) => x > v,
            Threshold::Below(v) => x < v,
            Threshold::AtMost(v) => x <= v,
            Threshold::AtMostFractionOf {
                fraction,
                reference,
            } => x <= fraction * reference,
            Threshold::Between { low, high } => low <= x && x <= high,
            Threshold::StrictlyBetween { low, high } => low < x && x < high,
            Threshold::Near { target, tolerance } => (x - target).abs() < tolerance,
            Threshold::WithinSigmas {
                target,
                sigma,
                count,
            } => (x - target).abs() <= count * sigma,
            Threshold::WithinFactor { target, factor } => {
                x.is_finite() && x / target < factor && target / x < factor
            }
            Threshold::OneOf(_) => false,
        }
    }
}

/// Where a check stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum State {
    /// The figure satisfies the threshold.
    Pass,
    /// It does not, or it is missing (NaN).
    Fail,
    /// The run cannot resolve what the check tests (e.g. a line below the
    /// noise): left out of the verdict.
    Undecided,
}

/// One check of a claim, as the reports print it and `summary.json` lists it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    text: String,
    figure: Option<f64>,
    threshold: Threshold,
    state: State,
}

impl Check {
    /// `figure` against `threshold`: passes when the threshold admits it,
    /// fails otherwise (a NaN figure, i.e. missing data, fails).
    pub fn new(text: impl Into<String>, figure: f64, threshold: Threshold) -> Check {
        let state = if threshold.admits(figure) {
            State::Pass
        } else {
            State::Fail
        };
        Check {
            text: text.into(),
            figure: Some(figure),
            threshold,
            state,
        }
    }

    /// Passes when every part (a figure and its threshold) does. The
    /// decisive part is the check's figure and threshold: the first that
    /// fails, or the last when all pass.
    pub fn all<const N: usize>(text: impl Into<String>, parts: [(f64, Threshold); N]) -> Check {
        const { assert!(N > 0, "a check of no parts") };
        let (figure, threshold) = parts
            .iter()
            .find(|(x, t)| !t.admits(*x))
            .unwrap_or(&parts[N - 1]);
        Check::new(text, *figure, *threshold)
    }

    /// A categorical check: passes when every name `found` is one of
    /// `names` (a missing one, `None`, fails). It has no figure.
    pub fn one_of<'a>(
        text: impl Into<String>,
        names: &'static [&'static str],
        found: impl IntoIterator<Item = Option<&'a str>>,
    ) -> Check {
        let ok = found
            .into_iter()
            .all(|name| name.is_some_and(|n| names.contains(&n)));
        Check {
            text: text.into(),
            figure: None,
            threshold: Threshold::OneOf(names),
            state: if ok { State::Pass } else { State::Fail },
        }
    }

    /// A check the run cannot decide: `figure` and `threshold` say what it
    /// would compare.
    pub fn undecided(text: impl Into<String>, figure: f64, threshold: Threshold) -> Check {
        Check {
            text: text.into(),
            figure: Some(figure),
            threshold,
            state: State::Undecided,
        }
    }

    /// What is checked, with its threshold, as the reports print it.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The figure compared (the decisive one of several); `None` for a
    /// categorical check.
    pub fn figure(&self) -> Option<f64> {
        self.figure
    }

    /// What the figure must satisfy.
    pub fn threshold(&self) -> Threshold {
        self.threshold
    }

    /// Pass, fail or undecided.
    pub fn state(&self) -> State {
        self.state
    }

    /// `Some(passed)` when decided, `None` when undecided.
    pub fn outcome(&self) -> Option<bool> {
        match self.state {
            State::Pass => Some(true),
            State::Fail => Some(false),
            State::Undecided => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One of each numeric threshold, with a figure it admits and one it does not.
    fn cases() -> Vec<(Threshold, f64, f64)> {
        vec![
            (Threshold::AtLeast(3.0), 3.0, 2.999),
            (Threshold::Above(0.0), 1e-300, 0.0),
            (Threshold::Below(2.0), 1.999, 2.0),
            (Threshold::AtMost(1e-9), 1e-9, 1.1e-9),
            (
                Threshold::AtMostFractionOf {
                    fraction: 1e-6,
                    reference: 0.02,
                },
                2e-8,
                3e-8,
            ),
            (
                Threshold::Between {
                    low: 4.0,
                    high: 7.0,
                },
                7.0,
                7.001,
            ),
            (
                Threshold::StrictlyBetween {
                    low: 0.05,
                    high: 0.2,
                },
                0.1,
                0.05,
            ),
            (
                Threshold::Near {
                    target: 1.0,
                    tolerance: 0.1,
                },
                1.09,
                1.1,
            ),
            (
                Threshold::WithinSigmas {
                    target: 1.0,
                    sigma: 0.5,
                    count: 3.0,
                },
                2.5,
                2.51,
            ),
            (
                Threshold::WithinFactor {
                    target: 4.5,
                    factor: 1.5,
                },
                3.01,
                3.0,
            ),
        ]
    }

    #[test]
    fn the_state_follows_the_figure_and_the_threshold() {
        for (threshold, pass, fail) in cases() {
            let ok = Check::new("ok", pass, threshold);
            let not = Check::new("not", fail, threshold);
            assert_eq!(ok.state(), State::Pass, "{threshold:?} at {pass}");
            assert_eq!(not.state(), State::Fail, "{threshold:?} at {fail}");
            assert_eq!((ok.figure(), ok.threshold()), (Some(pass), threshold));
            assert_eq!((ok.outcome(), not.outcome()), (Some(true), Some(false)));
        }
    }

    #[test]
    fn thresholds_print_tiny_and_huge_numbers_in_exponent_form() {
        assert_eq!(Threshold::AtMost(1e-9).describe(), "<= 1e-9");
        assert_eq!(Threshold::AtLeast(3.0).describe(), ">= 3");
        assert_eq!(
            Threshold::Between {
                low: 0.015,
                high: 0.025
            }
            .describe(),
            "0.015 ..= 0.025"
        );
        assert_eq!(Threshold::Below(2e6).describe(), "< 2e6");
    }

    #[test]
    fn a_nan_figure_fails_every_threshold() {
        for (threshold, _, _) in cases() {
            let check = Check::new("missing", f64::NAN, threshold);
            assert_eq!(check.state(), State::Fail, "{threshold:?}");
        }
        // Neither does a NaN bound let anything through.
        assert!(!Threshold::AtMostFractionOf {
            fraction: 1e-6,
            reference: f64::NAN
        }
        .admits(0.0));
        // Infinite figures fail a factor either way.
        let factor = Threshold::WithinFactor {
            target: 4.5,
            factor: 1.5,
        };
        assert!(!factor.admits(f64::INFINITY) && !factor.admits(f64::NEG_INFINITY));
        assert!(!Threshold::OneOf(&["C_xz"]).admits(0.0));
    }

    #[test]
    fn the_first_failing_part_decides_a_combined_check() {
        let (visible, gone) = (Threshold::AtLeast(3.0), Threshold::Below(2.0));
        let both = Check::all("both", [(24.0, visible), (1.4, gone)]);
        assert_eq!((both.state(), both.figure()), (State::Pass, Some(1.4)));
        let first = Check::all("first", [(2.0, visible), (2.5, gone)]);
        assert_eq!(
            (first.state(), first.figure(), first.threshold()),
            (State::Fail, Some(2.0), visible)
        );
        let second = Check::all("second", [(24.0, visible), (f64::NAN, gone)]);
        assert_eq!(second.state(), State::Fail);
        assert_eq!(second.threshold(), gone);
    }

    #[test]
    fn a_categorical_check_needs_every_name_and_has_no_figure() {
        const NAMES: &[&str] = &["C_xz", "C_xphi"];
        let ok = Check::one_of("dominant", NAMES, [Some("C_xz"), Some("C_xphi")]);
        assert_eq!((ok.state(), ok.figure()), (State::Pass, None));
        let other = Check::one_of("dominant", NAMES, [Some("C_xz"), Some("C_xy")]);
        let missing = Check::one_of("dominant", NAMES, [Some("C_xz"), None]);
        assert_eq!((other.state(), missing.state()), (State::Fail, State::Fail));
        assert_eq!(ok.threshold(), Threshold::OneOf(NAMES));
    }

    #[test]
    fn checks_serialise_with_their_figure_threshold_and_state() {
        let json = |c: &Check| serde_json::to_value(c).unwrap();
        let check = Check::new(
            "between",
            f64::NAN,
            Threshold::Between {
                low: 4.0,
                high: 7.0,
            },
        );
        assert_eq!(
            json(&check),
            serde_json::json!({
                "text": "between",
                "figure": null,
                "threshold": {"between": {"low": 4.0, "high": 7.0}},
                "state": "fail",
            })
        );
        let undecided = Check::undecided("line", 3.3e-17, Threshold::AtLeast(3.0));
        assert_eq!(json(&undecided)["state"], "undecided");
        assert_eq!(
            json(&undecided)["threshold"],
            serde_json::json!({"at_least": 3.0})
        );
        let names = Check::one_of("names", &["C_xz", "C_xphi"], [None]);
        assert_eq!(
            json(&names)["threshold"],
            serde_json::json!({"one_of": ["C_xz", "C_xphi"]})
        );
    }
}
