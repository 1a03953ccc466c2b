//! Every threshold of the claims' checks, named once: the checks compare
//! with these, their texts print them, and the tests of the physics
//! (`crates/experiments/tests/claims.rs`) assert with them.

/// A line is visible at or above this peak-to-floor ratio (E1, E2).
pub const VISIBLE: f64 = 3.0;

/// A line is gone below this peak-to-floor ratio (E1, E2).
pub const GONE: f64 = 2.0;

/// A floor the paper calls "significantly" lower: below this fraction of
/// the simple scheme's (the band RMS's own sampling error is about 1 %;
/// E1, E2).
pub const SIGNIFICANT: f64 = 0.9;

/// The isolation the paper means by "zero": the optimal scheme's exact line
/// amplitude at most this fraction of the simple scheme's (E1, E2).
pub const ISOLATED: f64 = 1e-9;

/// The S/C-jitter share (the part of an output's power that does not come
/// from its own suspension loop) at or above which S/C jitter sets it: the
/// premise of the floor claims (E1, E2).
pub const JITTER_DOMINATES: f64 = 0.5;

/// How close a measured optimal/simple floor ratio must be to the premise's
/// prediction, `sqrt(own-loop share)`, for an unmet premise to explain a
/// failed floor check (the schemes share the y and angular loops, so the
/// isolating scheme leaves the own-loop part: 3 % in the exact budgets).
pub const PREDICTION_TOLERANCE: f64 = 0.05;

/// Below this signal-to-noise ratio a fitted line amplitude cannot be
/// compared with the analytic one: the check is left undecided (E3).
pub const RESOLVED_SNR: f64 = 3.0;

/// E3: the optimal scheme's exact 0.3 mHz response within this fraction
/// of the simple scheme's.
pub const E3_RESPONSE_TOLERANCE: f64 = 0.01;

/// E3: a fitted line amplitude within this many standard errors of the
/// analytic one.
pub const E3_FIT_SIGMAS: f64 = 3.0;

/// E4's bands, Hz: the median optimal/simple ASD ratio is checked in each.
pub const E4_BANDS_HZ: [(f64, f64); 5] = [
    (1e-3, 3e-3),
    (3e-3, 1e-2),
    (1e-2, 3e-2),
    (3e-2, 1e-1),
    (1e-1, 1.0),
];

/// E4: each band's median optimal/simple ASD ratio within this of 1.
pub const E4_TOLERANCE: f64 = 0.1;

/// E5: the paper's factor on the force thrust noise that brings the S/C
/// jitter to the requirement at 20 mHz.
pub const E5_FORCE_FACTOR: f64 = 4.5;

/// E5: the paper's factor on the torque thrust noise.
pub const E5_TORQUE_FACTOR: f64 = 2.5;

/// E5: a measured factor agrees within this factor of the paper's (either way).
pub const E5_FACTOR_TOLERANCE: f64 = 1.5;

/// E6: the optimal scheme's cross-talk at 30 mHz at most this fraction of
/// the simple scheme's.
pub const E6_SUPPRESSION: f64 = 1e-6;

/// E6: the simple scheme's cross-talk at 30 mHz, as a fraction of the
/// requirement, strictly inside this range (the paper's "up to ~10 %").
pub const E6_AT_30_MHZ: (f64, f64) = (0.05, 0.2);

/// E6: the coefficients the paper finds dominating the simple scheme's cross-talk.
pub const E6_DOMINANT: [&str; 2] = ["C_xz", "C_xphi"];

/// E7: the median amplitude ratio of the estimate within this of 1.
pub const E7_AMPLITUDE_TOLERANCE: f64 = 0.1;

/// E7: the paper's tracking limit, Hz (0.6 mHz).
pub const E7_TRACKING_LIMIT_HZ: f64 = 6e-4;

/// E7: the median tracking limit within this factor of the paper's (either way).
pub const E7_TRACKING_FACTOR: f64 = 1.5;

/// E7: the median estimator noise over the requirement within this range
/// (inclusive; the paper's 5-6 with a margin).
pub const E7_NOISE_OVER_REQUIREMENT: (f64, f64) = (4.0, 7.0);

/// E8: the worst isolation residual at +/-1 deg, every suspension output,
/// at most this (the paper's "about 2 % at most").
pub const E8_RESIDUAL: f64 = 0.025;

/// E8: the worst force residual at +/-1 deg within this range (inclusive).
pub const E8_FORCE_RESIDUAL: (f64, f64) = (0.015, 0.025);

/// E8: the residual at +/-0.5 deg over the one at +/-1 deg, for a residual
/// linear in the angle error.
pub const E8_LINEAR_RATIO: f64 = 0.5;

/// E8: the +/-0.5 deg over +/-1 deg ratio within this of
/// [`E8_LINEAR_RATIO`] (10 % of it).
pub const E8_LINEAR_TOLERANCE: f64 = 0.05;

/// E8: the scheme rebuilt for the plant's true angle leaves at most this residual.
pub const E8_REBUILT: f64 = 1e-9;
