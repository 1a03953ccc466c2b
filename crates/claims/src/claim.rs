//! A claim of the paper, its checks and premises, and its verdict.

use std::fmt;

use serde::Serialize;

use crate::check::Check;

/// A claim's verdict from its checks and premises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Verdict {
    /// Every decided check passes.
    #[serde(rename = "holds")]
    Holds,
    /// Some decided checks pass, some fail.
    #[serde(rename = "partly")]
    Partly,
    /// No decided check passes.
    #[serde(rename = "does not hold")]
    DoesNotHold,
    /// No check could be decided.
    #[serde(rename = "inconclusive")]
    Inconclusive,
    /// Every failed check rests on a premise of the paper that the
    /// scenario does not meet: a regime the paper assumed, not a disagreement.
    #[serde(rename = "premise not met")]
    PremiseNotMet,
}

impl Verdict {
    /// As the reports and `summary.json` write it (`holds`, `premise not met`).
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Partly => "partly",
            Verdict::DoesNotHold => "does not hold",
            Verdict::Inconclusive => "inconclusive",
            Verdict::PremiseNotMet => "premise not met",
        }
    }
}

impl fmt::Display for Verdict {
    /// [`Verdict::as_str`], padded to the formatter's width.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.as_str())
    }
}

/// A claim of the paper, its measured figures and the checks behind the verdict.
#[derive(Clone, Debug)]
pub struct Claim {
    /// The experiment's number (`E1`).
    pub label: &'static str,
    /// What was run.
    pub experiment: &'static str,
    /// The paper's statement.
    pub paper: &'static str,
    /// The figures measured here, `; `-separated (its premises not
    /// included: [`Claim::measured_and_premises`]).
    pub measured: String,
    /// The checks; an undecided one (e.g. a line below the noise's
    /// resolution) is left out of the verdict.
    pub checks: Vec<Check>,
    /// The paper's premises some checks rest on, met or not by the scenario.
    pub premises: Vec<Premise>,
}

/// A condition of the paper's regime that some of a claim's checks rest on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Premise {
    /// What it is, its figure and whether it is met.
    pub text: String,
    /// Whether the scenario meets it (false when its figure is not finite).
    pub met: bool,
    /// The indices in [`Claim::checks`] of the checks that rest on it.
    pub checks: Vec<usize>,
}

impl Claim {
    /// The claim as an experiment's subcommand prints it: label, verdict,
    /// figures.
    pub fn line(&self) -> String {
        format!("{} {:<16} {}", self.label, self.verdict(), self.measured)
    }

    /// [`Claim::line`] with the premises: what `dfacs reproduce` prints.
    pub fn line_with_premises(&self) -> String {
        format!(
            "{} {:<16} {}",
            self.label,
            self.verdict(),
            self.measured_and_premises()
        )
    }

    /// The figures, then each premise as `; premise: <text>`: what
    /// `dfacs reproduce` prints and `summary.json`'s `measured`.
    pub fn measured_and_premises(&self) -> String {
        let mut text = self.measured.clone();
        for p in &self.premises {
            text.push_str(&format!("; premise: {}", p.text));
        }
        text
    }

    /// The verdict of check `i` alone: [`Verdict::Holds`] when it passes,
    /// [`Verdict::PremiseNotMet`] when it fails resting on a premise the
    /// scenario does not meet, [`Verdict::DoesNotHold`] when it fails
    /// otherwise, [`Verdict::Inconclusive`] when it is undecided.
    pub fn check_verdict(&self, i: usize) -> Verdict {
        match self.checks[i].outcome() {
            None => Verdict::Inconclusive,
            Some(true) => Verdict::Holds,
            Some(false)
                if self
                    .premises
                    .iter()
                    .any(|p| !p.met && p.checks.contains(&i)) =>
            {
                Verdict::PremiseNotMet
            }
            Some(false) => Verdict::DoesNotHold,
        }
    }

    /// How many checks have each verdict, in words: `4 hold, 1 premise not
    /// met` (the verdicts in the order of [`Verdict`]'s variants).
    pub fn tally(&self) -> String {
        let all = [
            (Verdict::Holds, "hold", "holds"),
            (Verdict::DoesNotHold, "do not hold", "does not hold"),
            (Verdict::PremiseNotMet, "premise not met", "premise not met"),
            (Verdict::Inconclusive, "undecided", "undecided"),
        ];
        let verdicts: Vec<Verdict> = (0..self.checks.len())
            .map(|i| self.check_verdict(i))
            .collect();
        if verdicts.is_empty() {
            return "no checks".to_string();
        }
        all.iter()
            .filter_map(|&(v, many, one)| {
                let n = verdicts.iter().filter(|&&x| x == v).count();
                (n > 0).then(|| format!("{n} {}", if n == 1 { one } else { many }))
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// [`Verdict::PremiseNotMet`] when every failed check rests on a
    /// premise the scenario does not meet; otherwise, over the decided
    /// checks: [`Verdict::Holds`] when all pass, [`Verdict::Partly`] when
    /// some do, [`Verdict::DoesNotHold`] when none does,
    /// [`Verdict::Inconclusive`] when no check is decided.
    pub fn verdict(&self) -> Verdict {
        let failed: Vec<usize> = (0..self.checks.len())
            .filter(|&i| self.checks[i].outcome() == Some(false))
            .collect();
        let excused = |i: &usize| self.premises.iter().any(|p| !p.met && p.checks.contains(i));
        if !failed.is_empty() && failed.iter().all(excused) {
            return Verdict::PremiseNotMet;
        }
        let decided: Vec<bool> = self.checks.iter().filter_map(Check::outcome).collect();
        let passed = decided.iter().filter(|ok| **ok).count();
        if decided.is_empty() {
            Verdict::Inconclusive
        } else if passed == decided.len() {
            Verdict::Holds
        } else if passed > 0 {
            Verdict::Partly
        } else {
            Verdict::DoesNotHold
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::Threshold;

    /// A claim of checks passing (`Some(true)`), failing or undecided,
    /// whose check 2 rests on a premise.
    fn claim(outcomes: &[Option<bool>], premise_met: bool) -> Claim {
        let positive = Threshold::Above(0.0);
        Claim {
            label: "E0",
            experiment: "test",
            paper: "test",
            measured: String::new(),
            checks: outcomes
                .iter()
                .enumerate()
                .map(|(i, ok)| {
                    let text = format!("check {i}");
                    match ok {
                        Some(true) => Check::new(text, 1.0, positive),
                        Some(false) => Check::new(text, -1.0, positive),
                        None => Check::undecided(text, f64::NAN, positive),
                    }
                })
                .collect(),
            premises: vec![Premise {
                text: "regime".into(),
                met: premise_met,
                checks: vec![2],
            }],
        }
    }

    #[test]
    fn verdicts_keep_an_unmet_premise_apart_from_a_failure() {
        let (pass, fail) = (Some(true), Some(false));
        // Only the premise's check fails: its regime, not a disagreement.
        let excused = claim(&[pass, pass, fail], false).verdict();
        assert_eq!(excused, Verdict::PremiseNotMet);
        // The same failure with the premise met is a failure.
        assert_eq!(claim(&[pass, pass, fail], true).verdict(), Verdict::Partly);
        // Another check fails too: the premise excuses nothing.
        assert_eq!(claim(&[fail, pass, fail], false).verdict(), Verdict::Partly);
        let none = claim(&[fail, fail, fail], false).verdict();
        assert_eq!(none, Verdict::DoesNotHold);
        // An unmet premise whose checks pass anyway changes nothing.
        assert_eq!(claim(&[pass, pass, pass], false).verdict(), Verdict::Holds);
        let undecided = claim(&[None, None, None], false).verdict();
        assert_eq!(undecided, Verdict::Inconclusive);
        // Undecided checks are left out: the decided ones set the verdict.
        assert_eq!(claim(&[None, pass, None], true).verdict(), Verdict::Holds);
        assert_eq!(claim(&[None, fail, pass], true).verdict(), Verdict::Partly);
    }

    #[test]
    fn each_check_has_its_own_verdict() {
        let (pass, fail) = (Some(true), Some(false));
        // E1's shape: the headline checks pass, the premise's check fails.
        let c = claim(&[pass, fail, fail, None], false);
        assert_eq!(c.check_verdict(0), Verdict::Holds);
        assert_eq!(c.check_verdict(1), Verdict::DoesNotHold);
        assert_eq!(c.check_verdict(2), Verdict::PremiseNotMet);
        assert_eq!(c.check_verdict(3), Verdict::Inconclusive);
        assert_eq!(
            c.tally(),
            "1 holds, 1 does not hold, 1 premise not met, 1 undecided"
        );
        let met = claim(&[pass, pass, fail], true);
        assert_eq!(met.check_verdict(2), Verdict::DoesNotHold);
        assert_eq!(claim(&[pass, pass], true).tally(), "2 hold");
        assert_eq!(claim(&[], true).tally(), "no checks");
    }

    #[test]
    fn verdicts_read_and_pad_as_the_reports_print_them() {
        let all = [
            (Verdict::Holds, "holds"),
            (Verdict::Partly, "partly"),
            (Verdict::DoesNotHold, "does not hold"),
            (Verdict::Inconclusive, "inconclusive"),
            (Verdict::PremiseNotMet, "premise not met"),
        ];
        for (verdict, text) in all {
            assert_eq!(verdict.to_string(), text);
            assert_eq!(serde_json::to_value(verdict).unwrap(), text);
        }
        let mut line = claim(&[Some(true)], true);
        line.measured = "figures".into();
        assert_eq!(line.line(), "E0 holds            figures");
    }
}
