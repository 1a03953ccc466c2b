//! The paper's claims E1-E8, each from its experiment's typed report: the
//! figures measured, the checks against the named thresholds and the
//! premises some checks rest on.

use dfacs_experiments::crosstalk::{Coefficient, CrosstalkReport, TmCrosstalk};
use dfacs_experiments::estimator_run::EstimatorReport;
use dfacs_experiments::jitter_requirement::{JitterAxis, JitterReport};
use dfacs_experiments::opening_angle::{OpeningAngleReport, ResidualRow};
use dfacs_experiments::premise::SourceShare;
use dfacs_experiments::{Axis, LineReport, Output, OutputReport, SineReport, SUSPENSION_OUTPUTS};
use dfacs_geometry::SchemeKind::{self, Optimal, OptimalNoLever, Simple};
use dfacs_geometry::{TestMass, TmAxis};
use dfacs_montecarlo::records::CampaignSummary;

use crate::check::{Check, Threshold};
use crate::claim::{Claim, Premise};
use crate::thresholds::*;

/// The largest of `values`; NaN if there is none or any is not finite (so
/// a check on missing data fails instead of passing on a default).
fn max_of(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut any = false;
    let mut m = f64::NEG_INFINITY;
    for v in values {
        if !v.is_finite() {
            return f64::NAN;
        }
        any = true;
        m = m.max(v);
    }
    if any {
        m
    } else {
        f64::NAN
    }
}

/// The largest of a check's figures, NaN if any is: below a bound exactly
/// when every figure is.
fn largest(values: impl IntoIterator<Item = f64>) -> f64 {
    values.into_iter().fold(f64::NEG_INFINITY, |m, v| {
        if m.is_nan() || v.is_nan() {
            f64::NAN
        } else {
            m.max(v)
        }
    })
}

/// The smallest of a check's figures, NaN if any is: at or above a bound
/// exactly when every figure is.
fn smallest(values: impl IntoIterator<Item = f64>) -> f64 {
    -largest(values.into_iter().map(|v| -v))
}

/// The injection lines of one output of one scheme in an E1-E4 report.
fn lines(s: &SineReport, scheme: SchemeKind, output: Output) -> Vec<&LineReport> {
    s.output(scheme, output)
        .map(|o| o.injections.iter().collect())
        .unwrap_or_default()
}

/// Largest peak-to-floor over `outputs` and every line of `scheme`
/// (NaN if an output has no lines).
fn max_peak(s: &SineReport, scheme: SchemeKind, outputs: &[Output]) -> f64 {
    if outputs.iter().any(|&o| lines(s, scheme, o).is_empty()) {
        return f64::NAN;
    }
    max_of(
        outputs
            .iter()
            .flat_map(|&o| lines(s, scheme, o))
            .map(|l| l.peak_to_floor),
    )
}

/// Largest analytic line amplitude (`|H| x amplitude`) over `outputs`, per
/// line axis (X, Y, Z order of the summary).
fn analytic_per_line(s: &SineReport, scheme: SchemeKind, outputs: &[Output], axis: Axis) -> f64 {
    max_of(outputs.iter().map(|&o| {
        lines(s, scheme, o)
            .into_iter()
            .find(|l| l.axis == axis)
            .map(|l| l.analytic_amplitude)
            .unwrap_or(f64::NAN)
    }))
}

/// Largest, over the lines, of the optimal scheme's analytic amplitude in
/// any of `outputs` over the simple scheme's: the isolation the exact
/// response shows, free of noise.
fn analytic_isolation(
    s: &SineReport,
    scheme: SchemeKind,
    outputs: &[Output],
    axes: &[Axis],
) -> f64 {
    max_of(axes.iter().map(|&a| {
        analytic_per_line(s, scheme, outputs, a) / analytic_per_line(s, Simple, outputs, a)
    }))
}

/// Peak-to-floor of `output` at the line on `axis`.
fn peak_at(s: &SineReport, scheme: SchemeKind, output: Output, axis: Axis) -> f64 {
    lines(s, scheme, output)
        .into_iter()
        .find(|l| l.axis == axis)
        .map(|l| l.peak_to_floor)
        .unwrap_or(f64::NAN)
}

/// The suspension commands, whose lines and floors E1 and E2 read.
const SUSPENSION: [Output; 10] = SUSPENSION_OUTPUTS;

/// The axes of E1's and E2's sines.
const XYZ: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

/// The noise floor's RMS of `output` over a band, injection lines left out
/// (`band`: the report's 1-100 mHz or 15-25 mHz figure).
fn floor_rms(
    s: &SineReport,
    scheme: SchemeKind,
    output: Output,
    band: fn(&OutputReport) -> f64,
) -> f64 {
    s.output(scheme, output).map_or(f64::NAN, band)
}

/// [`OutputReport::floor_rms_1_100_mhz`].
fn band_1_100(o: &OutputReport) -> f64 {
    o.floor_rms_1_100_mhz
}

/// [`OutputReport::floor_rms_15_25_mhz`].
fn band_15_25(o: &OutputReport) -> f64 {
    o.floor_rms_15_25_mhz
}

/// "at least 10 % below": how far under the simple scheme's a
/// [`SIGNIFICANT`]ly lower floor is, in percent.
fn significant_pct() -> String {
    format!("{:.0}", 100.0 * (1.0 - SIGNIFICANT))
}

/// The premise of the floor check `check` of one output: S/C jitter sets
/// the simple scheme's floor (its jitter share at least
/// [`JITTER_DOMINATES`]; the thrust share, the paper's stated cause, is
/// printed beside it). It explains the check's failure only when every
/// measured optimal/simple floor ratio in `ratios` is finite and what the
/// regime predicts, `sqrt(own-loop share)`, within
/// [`PREDICTION_TOLERANCE`]: missing data, or a floor the premise does not
/// account for (one raised by isolation), fails whatever the regime.
fn floor_premise(share: Option<&SourceShare>, ratios: &[f64], check: usize) -> Premise {
    let Some(share) = share else {
        return Premise {
            text: "no exact-budget share: not evaluated".into(),
            met: true,
            checks: Vec::new(),
        };
    };
    let met = share.jitter() >= JITTER_DOMINATES;
    let predicted = share.own_loop.sqrt();
    let consistent = !ratios.is_empty()
        && ratios
            .iter()
            .all(|r| r.is_finite() && (r / predicted - 1.0).abs() < PREDICTION_TOLERANCE);
    let measured: Vec<String> = ratios.iter().map(|r| format!("{r:.3}")).collect();
    let [lo, hi] = share.band_hz;
    Premise {
        text: format!(
            "S/C jitter sets the simple scheme's {} floor: exact-budget shares at {}-{} mHz, \
             degraded: {} (jitter needed >= {JITTER_DOMINATES}): {}; isolation leaves \
             sqrt(own loop) = {predicted:.3} of it, measured {}",
            share.output,
            1e3 * lo,
            1e3 * hi,
            share.describe(),
            if met { "met" } else { "not met" },
            measured.join(", ")
        ),
        met,
        checks: if consistent { vec![check] } else { Vec::new() },
    }
}

/// The premise of an E5 factor: the non-thrust jitter along `axis` at
/// 20 mHz is below the curve (`ratio` < 1), so some factor on the `kind`
/// thrust noise can bring the jitter to it; rests check `check`.
fn reach_premise(axis: &str, kind: &str, ratio: f64, check: usize) -> Premise {
    // A missing figure (NaN) is not an unmet premise: it excuses nothing.
    let met = ratio < 1.0 || ratio.is_nan();
    Premise {
        text: format!(
            "a {kind} factor can reach the curve: non-thrust {axis} jitter at 20 mHz \
             {ratio:.2} x the curve (needed < 1): {}",
            if met { "met" } else { "not met" }
        ),
        met,
        checks: if ratio.is_finite() {
            vec![check]
        } else {
            Vec::new()
        },
    }
}

/// E1's claim from a force-injection report and the premise shares of
/// F_y1 and F_z2 (1-100 mHz).
pub fn e1(s: &SineReport, floor: &[SourceShare]) -> Claim {
    // Simple never commands F_z1 (identically zero, no peak/floor): the
    // largest over the commands it does use, NaN if it uses none.
    let simple: Vec<f64> = XYZ
        .iter()
        .map(|&a| {
            max_of(
                SUSPENSION
                    .iter()
                    .map(|&o| peak_at(s, Simple, o, a))
                    .filter(|v| v.is_finite()),
            )
        })
        .collect();
    let opt = max_peak(s, Optimal, &SUSPENSION);
    let nl = max_peak(s, OptimalNoLever, &SUSPENSION);
    let exact =
        max_of([Optimal, OptimalNoLever].map(|k| analytic_isolation(s, k, &SUSPENSION, &XYZ)));
    let rms = |scheme: SchemeKind, o: Output| floor_rms(s, scheme, o, band_1_100);
    let ratios = |o: Output| [Optimal, OptimalNoLever].map(|k| rms(k, o) / rms(Simple, o));
    let lower = |o: Output| {
        Check::new(
            format!(
                "optimal and no-lever: 1-100 mHz floor RMS (lines left out) of {o} at least {} % \
                 below simple's",
                significant_pct()
            ),
            largest(ratios(o)),
            Threshold::Below(SIGNIFICANT),
        )
    };
    let share = |o: Output| {
        floor
            .iter()
            .find(|f| f.output == dfacs_dynamics::LoopOutput::from(o))
    };
    Claim {
        premises: vec![
            floor_premise(share(Output::F_y1), &ratios(Output::F_y1), 3),
            floor_premise(share(Output::F_z2), &ratios(Output::F_z2), 4),
        ],
        label: "E1",
        experiment: "force injection (1 uN at 10/20/30 mHz along X/Y/Z, degraded thrust noise)",
        paper: "simple: lines in the suspension commands (F_y1, F_z2); both optimal: lines gone and, besides the injections, the 1-100 mHz force level significantly lower",
        measured: format!(
            "simple peak/floor per axis {:.1}/{:.1}/{:.1}; optimal max {opt:.2}, no-lever max {nl:.2}; \
             exact line amplitude optimal/simple {exact:.1e}; 1-100 mHz floor RMS (lines left out) \
             F_y1 {:.2e} -> {:.2e} N, F_z2 {:.2e} -> {:.2e} N (simple -> optimal; no-lever {:.2e}, {:.2e} N)",
            simple[0], simple[1], simple[2],
            rms(Simple, Output::F_y1), rms(Optimal, Output::F_y1),
            rms(Simple, Output::F_z2), rms(Optimal, Output::F_z2),
            rms(OptimalNoLever, Output::F_y1), rms(OptimalNoLever, Output::F_z2),
        ),
        checks: vec![
            Check::new(
                format!("simple: every line >= {VISIBLE} x floor in some suspension command"),
                smallest(simple.iter().copied()),
                Threshold::AtLeast(VISIBLE),
            ),
            Check::new(
                format!("optimal and no-lever: every line < {GONE} x floor"),
                largest([opt, nl]),
                Threshold::Below(GONE),
            ),
            Check::new(
                format!("optimal and no-lever: exact line amplitudes <= {ISOLATED:.0e} of simple's in every suspension command"),
                exact,
                Threshold::AtMost(ISOLATED),
            ),
            lower(Output::F_y1),
            lower(Output::F_z2),
        ],
    }
}

/// E2's claim from a torque-injection report and the premise shares of
/// N_y2 and N_z1 (15-25 mHz).
pub fn e2(s: &SineReport, shares: &[SourceShare]) -> Claim {
    let levers = [Output::F_y1, Output::F_z2];
    let angular = [Output::N_y2, Output::N_z1];
    let nl = max_peak(s, OptimalNoLever, &levers);
    let opt = max_peak(s, Optimal, &SUSPENSION);
    let simple_ang = max_peak(s, Simple, &angular);
    let opt_ang = max_peak(s, Optimal, &angular);
    let exact = analytic_isolation(s, Optimal, &SUSPENSION, &XYZ);
    let floor = |scheme: SchemeKind, o: Output| floor_rms(s, scheme, o, band_15_25);
    let ratio = |o: Output| floor(Optimal, o) / floor(Simple, o);
    let lower = |o: Output| {
        Check::new(
            format!(
                "{o}: optimal 15-25 mHz floor RMS (lines left out) at least {} % below simple's",
                significant_pct()
            ),
            ratio(o),
            Threshold::Below(SIGNIFICANT),
        )
    };
    let share = |o: Output| {
        shares
            .iter()
            .find(|f| f.output == dfacs_dynamics::LoopOutput::from(o))
    };
    Claim {
        premises: vec![
            floor_premise(share(Output::N_y2), &[ratio(Output::N_y2)], 4),
            floor_premise(share(Output::N_z1), &[ratio(Output::N_z1)], 5),
        ],
        label: "E2",
        experiment: "torque injection (1 uN m about X/Y/Z at 10/20/30 mHz)",
        paper: "no-lever leaves lever-arm lines in F_y1, F_z2; full optimal removes them; optimal angular rows remove the N_y2, N_z1 lines and significantly lower their floor around 20 mHz",
        measured: format!(
            "no-lever F_y1/F_z2 max peak/floor {nl:.1}; optimal max over all {opt:.2}; exact line amplitude optimal/simple {exact:.1e}; \
             N_y2/N_z1 max simple {simple_ang:.1} -> optimal {opt_ang:.2}; 15-25 mHz floor RMS (lines left out) optimal/simple {:.3} (N_y2), {:.3} (N_z1)",
            ratio(Output::N_y2),
            ratio(Output::N_z1),
        ),
        checks: vec![
            Check::new(
                format!("no-lever: a line >= {VISIBLE} x floor in F_y1 or F_z2"),
                nl,
                Threshold::AtLeast(VISIBLE),
            ),
            Check::new(
                format!("optimal: every line < {GONE} x floor"),
                opt,
                Threshold::Below(GONE),
            ),
            Check::new(
                format!("optimal: exact line amplitudes <= {ISOLATED:.0e} of simple's in every suspension command"),
                exact,
                Threshold::AtMost(ISOLATED),
            ),
            Check::all(
                format!("N_y2/N_z1: simple >= {VISIBLE}, optimal < {GONE}"),
                [
                    (simple_ang, Threshold::AtLeast(VISIBLE)),
                    (opt_ang, Threshold::Below(GONE)),
                ],
            ),
            lower(Output::N_y2),
            lower(Output::N_z1),
        ],
    }
}

/// E3's claim from a guidance report: the 0.3 mHz lines of F_y1 and N_z2.
pub fn e3(s: &SineReport) -> Claim {
    let duration_s = s.duration_s;
    let line = |scheme: SchemeKind, output: Output| -> (f64, f64, f64) {
        lines(s, scheme, output)
            .into_iter()
            .find(|l| l.axis == Axis::Phi)
            .map(|l| (l.amplitude, l.analytic_amplitude, l.floor_asd))
            .unwrap_or((f64::NAN, f64::NAN, f64::NAN))
    };
    let mut checks = Vec::new();
    let mut parts = Vec::new();
    for output in [Output::F_y1, Output::N_z2] {
        let (_, simple_exact, _) = line(Simple, output);
        let (_, optimal_exact, _) = line(Optimal, output);
        checks.push(Check::all(
            format!(
                "{output}: the optimal scheme's exact 0.3 mHz response within {} % of the simple scheme's, and nonzero",
                100.0 * E3_RESPONSE_TOLERANCE
            ),
            [
                (optimal_exact, Threshold::Above(0.0)),
                (
                    optimal_exact / simple_exact,
                    Threshold::Near {
                        target: 1.0,
                        tolerance: E3_RESPONSE_TOLERANCE,
                    },
                ),
            ],
        ));
        for scheme in [Simple, Optimal] {
            let (amp, analytic, floor) = line(scheme, output);
            // A least-squares sine over T seconds in noise of one-sided
            // PSD S has an amplitude error of about sqrt(S / T) (S from the
            // floor bins beside the line, an approximation for red noise).
            let sigma = floor / duration_s.sqrt();
            let snr = analytic / sigma;
            parts.push(format!(
                "{output} {scheme} fitted {amp:.2e} (exact {analytic:.2e}, SNR {snr:.1})"
            ));
            let text = format!(
                "{output} {scheme}: the fitted 0.3 mHz amplitude within {E3_FIT_SIGMAS} sigma of |H| x 1 nrad"
            );
            let within = Threshold::WithinSigmas {
                target: analytic,
                sigma,
                count: E3_FIT_SIGMAS,
            };
            checks.push(if snr >= RESOLVED_SNR {
                Check::new(text, amp, within)
            } else {
                Check::undecided(
                    format!("{text} (undecided: SNR {snr:.1} < {RESOLVED_SNR}, the line is below this run's resolution)"),
                    amp,
                    within,
                )
            });
        }
    }
    Claim {
        premises: Vec::new(),
        label: "E3",
        experiment: "attitude guidance (1 nrad about X/Y/Z at 0.1/0.2/0.3 mHz)",
        paper: "the suspension still responds (F_y1, N_z2 oscillate at 0.3 mHz): the TMs follow the S/C",
        measured: parts.join("; "),
        checks,
    }
}

/// E4's claim from a control-performance report: the jitter spectra of
/// y1, theta2 and phi1, band by band.
pub fn e4(s: &SineReport) -> Claim {
    let freq_hz = &s.asd.freq_hz;
    let within = Threshold::Near {
        target: 1.0,
        tolerance: E4_TOLERANCE,
    };
    let edges_mhz: Vec<String> = E4_BANDS_HZ
        .iter()
        .map(|b| b.0)
        .chain(E4_BANDS_HZ.last().map(|b| b.1))
        .map(|f| format!("{}", 1e3 * f))
        .collect();
    let mut checks = Vec::new();
    let mut parts = Vec::new();
    for output in [
        Output::tm(TestMass::One, TmAxis::Y),
        Output::tm(TestMass::Two, TmAxis::Theta),
        Output::tm(TestMass::One, TmAxis::Phi),
    ] {
        let (Some(o), Some(si)) = (s.asd.column(Optimal, output), s.asd.column(Simple, output))
        else {
            // No ratio to compare: a missing figure, which fails.
            checks.push(Check::new(
                format!("{output}: both schemes' spectra present"),
                f64::NAN,
                within,
            ));
            continue;
        };
        // Per log band: a median over linear bins 1 mHz-1 Hz would be
        // 90 % bins above 0.1 Hz, outside the drag-free band's interest.
        let band_median = |lo: f64, hi: f64| {
            let mut ratios: Vec<f64> = freq_hz
                .iter()
                .zip(o.iter().zip(si))
                .filter(|(f, _)| **f >= lo && **f < hi)
                .map(|(_, (a, b))| a / b)
                .collect();
            if ratios.is_empty() || ratios.iter().any(|v| !v.is_finite()) {
                return f64::NAN;
            }
            ratios.sort_by(f64::total_cmp);
            ratios[ratios.len() / 2]
        };
        // The band whose median deviates most from 1 (signed; NaN wins),
        // with that median.
        let (deviation, median, worst_band) = E4_BANDS_HZ
            .iter()
            .map(|&(lo, hi)| {
                let m = band_median(lo, hi);
                (m - 1.0, m, (lo, hi))
            })
            .fold((0.0, 1.0, (0.0, 0.0)), |a: (f64, f64, (f64, f64)), b| {
                if a.0.is_nan() || !(b.0.is_nan() || b.0.abs() > a.0.abs()) {
                    a
                } else {
                    b
                }
            });
        parts.push(format!(
            "{output} median optimal/simple, worst band {:+.1} % ({:.0}-{:.0} mHz)",
            100.0 * deviation,
            1e3 * worst_band.0,
            1e3 * worst_band.1
        ));
        checks.push(Check::new(
            format!(
                "{output}: median optimal/simple ASD ratio within {} % of 1 in every band {} mHz",
                100.0 * E4_TOLERANCE,
                edges_mhz.join("-")
            ),
            median,
            within,
        ));
    }
    Claim {
        premises: Vec::new(),
        label: "E4",
        experiment: "control performance (TM-to-S/C jitter y1, theta2, phi1)",
        paper: "the simple and optimal schemes' jitter spectra match",
        measured: parts.join("; "),
        checks,
    }
}

/// E5's claim from a `dfacs jitter-requirement` report (its verdict and
/// figures, as `dfacs reproduce` and the subcommand's summary print them).
pub fn e5(s: &JitterReport) -> Claim {
    let cal = &s.calibration;
    let (f, t) = (cal.force_factor, cal.torque_factor);
    // Non-thrust jitter at 20 mHz over the curve: below 1, some factor on
    // the thrust noise brings the jitter to the curve.
    let reach = |axis: JitterAxis, thrust_fraction: f64| {
        s.jitter_at(axis, false).map_or(f64::NAN, |a| {
            a.budget_asd * (1.0 - thrust_fraction).max(0.0).sqrt() / a.requirement
        })
    };
    let near = |kind: &str, factor: f64, paper: f64| {
        Check::new(
            format!("{kind} factor within x{E5_FACTOR_TOLERANCE} of {paper}"),
            factor,
            Threshold::WithinFactor {
                target: paper,
                factor: E5_FACTOR_TOLERANCE,
            },
        )
    };
    let z = s
        .jitter_at(JitterAxis::Z, false)
        .map_or(f64::NAN, |a| a.budget_asd);
    Claim {
        premises: vec![
            reach_premise("Z", "force", reach(JitterAxis::Z, cal.force_factor_thrust_fraction_at_20_mhz), 0),
            reach_premise("Phi", "torque", reach(JitterAxis::Phi, cal.torque_factor_thrust_fraction_at_20_mhz), 1),
        ],
        label: "E5",
        experiment: "S/C jitter vs requirement (nominal and degraded thrust noise)",
        paper: "the degraded case (thrust noise x4.5 forces, x2.5 torques) meets the jitter requirement at ~20 mHz",
        measured: format!(
            "factors bringing the jitter to the stand-in curve at 20 mHz: forces {}, torques {t:.1}; nominal Z jitter at 20 mHz {z:.2e} m/sqrt(Hz) (curve 2e-9)",
            if f.is_finite() { format!("{f:.2}") } else { "none (non-thrust noise alone exceeds the curve)".into() }
        ),
        checks: vec![
            near("force", f, E5_FORCE_FACTOR),
            near("torque", t, E5_TORQUE_FACTOR),
        ],
    }
}

/// E6's claim from a `dfacs crosstalk` report.
pub fn e6(s: &CrosstalkReport) -> Claim {
    const TMS: [TestMass; 2] = TestMass::BOTH;
    let tm = |scheme: SchemeKind, k: TestMass| s.tm(scheme, k);
    let total = |t: Option<&TmCrosstalk>, pick: fn(&TmCrosstalk) -> Option<f64>| {
        t.and_then(pick).unwrap_or(f64::NAN)
    };
    let at_30_mhz =
        |scheme: SchemeKind| TMS.map(|k| total(tm(scheme, k), |t| t.total_ratio_at_30_mhz));
    let (simple, optimal) = (at_30_mhz(Simple), at_30_mhz(Optimal));
    let parts: Vec<String> = TMS
        .iter()
        .zip(simple)
        .map(|(&k, at30)| {
            let simple = tm(Simple, k);
            format!(
                "{k}: simple, all coefficients together, max {:.1} % over 10-100 mHz (at {:.0} mHz; \
                 largest single coefficient {}, {:.1} %), {:.1} % at 30 mHz, peak over 1-100 mHz {:.1} % at {:.1} mHz; \
                 optimal max {:.1e}",
                100.0 * total(simple, |t| t.total_max_ratio_10_100_mhz),
                1e3 * total(simple, |t| t.total_freq_of_max_hz),
                simple.and_then(|t| t.dominant.map(Coefficient::label)).unwrap_or("-"),
                100.0 * simple.map_or(f64::NAN, |t| t.max_ratio_10_100_mhz),
                100.0 * at30,
                100.0 * total(simple, |t| t.total_peak_ratio_1_100_mhz),
                1e3 * total(simple, |t| t.total_peak_freq_hz),
                total(tm(Optimal, k), |t| t.total_max_ratio_10_100_mhz),
            )
        })
        .collect();
    let suppressed = |i: usize| {
        let bound = Threshold::AtMostFractionOf {
            fraction: E6_SUPPRESSION,
            reference: simple[i],
        };
        (optimal[i], bound)
    };
    let (low, high) = E6_AT_30_MHZ;
    let near_paper = |i: usize| (simple[i], Threshold::StrictlyBetween { low, high });
    Claim {
        premises: Vec::new(),
        label: "E6",
        experiment: "cross-talk budget (paper coefficients, S/C jitter at the requirement curves)",
        paper: "simple: up to ~10 % of the TM acceleration budget near 30 mHz, C_xz and C_xphi dominating; optimal: numerical noise",
        measured: parts.join("; "),
        checks: vec![
            Check::all(
                format!("optimal <= {E6_SUPPRESSION:.0e} of simple at 30 mHz"),
                [suppressed(0), suppressed(1)],
            ),
            Check::all(
                format!(
                    "simple at 30 mHz between {} % and {} % of the requirement",
                    100.0 * low,
                    100.0 * high
                ),
                [near_paper(0), near_paper(1)],
            ),
            Check::one_of(
                format!("simple dominated by {}", E6_DOMINANT.join(" or ")),
                &E6_DOMINANT,
                TMS.map(|k| tm(Simple, k).and_then(|t| t.dominant.map(Coefficient::label))),
            ),
        ],
    }
}

/// E7 from the single run (`dfacs estimator-run`, the figures) and the
/// verdict from the campaign's medians over independent noise.
pub fn e7(s: &EstimatorReport, campaign: &CampaignSummary) -> Claim {
    let ratio = s.amplitude_ratio;
    let limit = s.tracking_limit_hz;
    let noise = s.noise_over_requirement;
    let q = |metric: &str, p: &str| {
        campaign
            .metrics
            .get(&format!("estimator:tm1_{metric}"))
            .and_then(|m| match p {
                "p5" => m.p5,
                "p50" => m.p50,
                "p95" => m.p95,
                _ => None,
            })
            .unwrap_or(f64::NAN)
    };
    let n = campaign.recorded;
    let (m_ratio, m_limit, m_noise) = (
        q("amplitude_ratio", "p50"),
        q("tracking_limit_hz", "p50"),
        q("noise_over_requirement", "p50"),
    );
    let (noise_low, noise_high) = E7_NOISE_OVER_REQUIREMENT;
    Claim {
        premises: Vec::new(),
        label: "E7",
        experiment: "acceleration estimator (0.1 pN sine on TM1 at 0.1 mHz)",
        paper: "the estimator recovers the sine and matches the true differential acceleration below 0.6 mHz, where its noise is 5-6 x the requirement; GRS then LDWS sensing noise dominate above",
        measured: format!(
            "seed {}: amplitude ratio {ratio:.3}, tracking limit {:.2} mHz, noise / requirement {noise:.1}; \
             median (5-95 %) over {n} noise realisations: {m_ratio:.3} ({:.3}-{:.3}), {:.2} ({:.2}-{:.2}) mHz, \
             {m_noise:.1} ({:.1}-{:.1})",
            s.seed,
            limit * 1e3,
            q("amplitude_ratio", "p5"),
            q("amplitude_ratio", "p95"),
            m_limit * 1e3,
            q("tracking_limit_hz", "p5") * 1e3,
            q("tracking_limit_hz", "p95") * 1e3,
            q("noise_over_requirement", "p5"),
            q("noise_over_requirement", "p95"),
        ),
        checks: vec![
            Check::new(
                format!("median amplitude within {} %", 100.0 * E7_AMPLITUDE_TOLERANCE),
                m_ratio,
                Threshold::Near {
                    target: 1.0,
                    tolerance: E7_AMPLITUDE_TOLERANCE,
                },
            ),
            Check::new(
                format!(
                    "median tracking limit within x{E7_TRACKING_FACTOR} of {} mHz",
                    1e3 * E7_TRACKING_LIMIT_HZ
                ),
                m_limit,
                Threshold::WithinFactor {
                    target: E7_TRACKING_LIMIT_HZ,
                    factor: E7_TRACKING_FACTOR,
                },
            ),
            Check::new(
                format!("median noise / requirement between {noise_low} and {noise_high}"),
                m_noise,
                Threshold::Between {
                    low: noise_low,
                    high: noise_high,
                },
            ),
        ],
    }
}

/// E8's claim from a `dfacs opening-angle` report.
pub fn e8(s: &OpeningAngleReport) -> Claim {
    // The largest residual over the rows at `angles` whose output is one
    // of `outputs` (NaN if none).
    let worst = |rows: &[ResidualRow], angles: &[f64], outputs: &[Output]| {
        OpeningAngleReport::worst(rows, angles, outputs).map_or(f64::NAN, |r| r.residual)
    };
    let all = SUSPENSION_OUTPUTS;
    let force_outputs: Vec<Output> = all.into_iter().filter(|o| o.unit() == "N").collect();
    let one_deg = worst(&s.residuals, &[59.0, 61.0], &all);
    let half_deg = worst(&s.residuals, &[59.5, 60.5], &all);
    let forces = worst(&s.residuals, &[59.0, 61.0], &force_outputs);
    let rebuilt = worst(&s.rebuilt_for_plant_angle, &[59.0, 59.5, 60.5, 61.0], &all);
    let worst_output = s
        .residuals
        .iter()
        .find(|r| r.residual == one_deg)
        .map(|r| format!("{} at {} deg", r.output, r.plant_angle_deg))
        .unwrap_or_else(|| "-".into());
    let (force_low, force_high) = E8_FORCE_RESIDUAL;
    Claim {
        premises: Vec::new(),
        label: "E8",
        experiment: "opening angle (60-deg scheme on 59-61 deg plants)",
        paper: "about 2 % residual in the suspension isolation at most: 98 % rejection of S/C jitter",
        measured: format!(
            "worst residual {:.2} % at +/-1 deg ({worst_output}), forces {:.2} %; {:.2} % at +/-0.5 deg; rebuilt scheme {rebuilt:.1e}",
            100.0 * one_deg,
            100.0 * forces,
            100.0 * half_deg
        ),
        checks: vec![
            Check::new(
                format!(
                    "worst residual at +/-1 deg, every suspension output, <= {} % (about 2 % at most)",
                    100.0 * E8_RESIDUAL
                ),
                one_deg,
                Threshold::AtMost(E8_RESIDUAL),
            ),
            Check::new(
                format!(
                    "worst force residual at +/-1 deg between {} % and {} %",
                    100.0 * force_low,
                    100.0 * force_high
                ),
                forces,
                Threshold::Between {
                    low: force_low,
                    high: force_high,
                },
            ),
            Check::new(
                format!(
                    "linear: half the angle error, half the residual ({} %)",
                    100.0 * E8_LINEAR_TOLERANCE / E8_LINEAR_RATIO
                ),
                half_deg / one_deg,
                Threshold::Near {
                    target: E8_LINEAR_RATIO,
                    tolerance: E8_LINEAR_TOLERANCE,
                },
            ),
            Check::new(
                format!("rebuilt for the true angle: <= {E8_REBUILT:.0e}"),
                rebuilt,
                Threshold::AtMost(E8_REBUILT),
            ),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combined_figures_keep_every_figures_verdict() {
        let nan = f64::NAN;
        assert_eq!(largest([1.0, 3.0]), 3.0);
        assert!(largest([1.0, nan]).is_nan() && largest([nan, 1.0]).is_nan());
        assert_eq!(smallest([5.5, 14.6, 8.1]), 5.5);
        assert!(smallest([5.5, nan, 8.1]).is_nan());
        // An infinite figure is a figure: +inf is above every bound.
        assert_eq!(largest([0.5, f64::INFINITY]), f64::INFINITY);
        assert!(max_of([1.0, f64::INFINITY]).is_nan() && max_of([]).is_nan());
    }
}
