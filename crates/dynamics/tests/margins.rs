//! Every loop, with the others closed, crosses over near its bandwidth with
//! at least 30 deg of phase margin and 6 dB of gain margin, for the simple
//! and the optimal scheme, on both shipped scenarios.

use std::path::Path;

use dfacs_dynamics::{loop_margins, ClosedLoop, LoopGroup};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::Scenario;

fn check(scenario: &Scenario) {
    for kind in [
        SchemeKind::Simple,
        SchemeKind::Optimal,
        SchemeKind::OptimalNoLever,
    ] {
        let cl = ClosedLoop::new(scenario, kind).unwrap();
        for m in loop_margins(&cl, 1e-5, 200).unwrap() {
            let bw = match m.group {
                LoopGroup::Attitude => scenario.control.attitude_bandwidth_hz,
                LoopGroup::DragFree => scenario.control.drag_free_bandwidth_hz,
                LoopGroup::Suspension => scenario.control.suspension_bandwidth_hz,
            };
            println!(
                "{} {kind} {:>5}: crossover {:.4e} Hz ({:+.1} %), PM {:.1} deg, GM {:.1} dB, lower GM {:.1} dB",
                scenario.name,
                m.command,
                m.crossover_hz,
                100.0 * (m.crossover_hz / bw - 1.0),
                m.phase_margin_deg,
                m.gain_margin_db,
                m.lower_gain_margin_db
            );
            assert!(
                (m.crossover_hz / bw - 1.0).abs() < 0.2,
                "{kind} {}: crossover {} vs {bw}",
                m.command,
                m.crossover_hz
            );
            assert!(
                m.phase_margin_deg >= 30.0,
                "{kind} {}: PM {}",
                m.command,
                m.phase_margin_deg
            );
            assert!(
                m.gain_margin_db >= 6.0,
                "{kind} {}: GM {}",
                m.command,
                m.gain_margin_db
            );
            assert!(
                m.lower_gain_margin_db >= 6.0,
                "{kind} {}: lower GM {}",
                m.command,
                m.lower_gain_margin_db
            );
        }
    }
}

#[test]
fn nominal_margins() {
    check(&Scenario::nominal());
}

#[test]
fn lpf_margins() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/lpf.toml");
    check(&Scenario::load(&path).unwrap());
}

#[test]
fn one_sample_computation_delay_keeps_the_margins() {
    let text = dfacs_scenario::NOMINAL_TOML.replacen(
        "computation_delay_samples = 0",
        "computation_delay_samples = 1",
        1,
    );
    let s = Scenario::from_toml("delay.toml", &text).unwrap();
    let delayed = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    let prompt = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Optimal).unwrap();
    assert_eq!(
        delayed.a.nrows(),
        prompt.a.nrows() + 15,
        "one delay state per actuation channel"
    );
    let with = loop_margins(&delayed, 1e-5, 200).unwrap();
    let without = loop_margins(&prompt, 1e-5, 200).unwrap();
    for (d, p) in with.iter().zip(&without) {
        println!(
            "delay {:>5}: PM {:.1} -> {:.1} deg",
            d.command, p.phase_margin_deg, d.phase_margin_deg
        );
        // A sample of delay costs 360 f_c dt degrees of phase at crossover.
        let expected_loss = 360.0 * d.crossover_hz * s.simulation.dt_s;
        let loss = p.phase_margin_deg - d.phase_margin_deg;
        assert!(
            (loss - expected_loss).abs() < 0.2 * expected_loss + 0.05,
            "{}: lost {loss} deg, expected {expected_loss}",
            d.command
        );
        assert!(d.phase_margin_deg >= 30.0 && d.gain_margin_db >= 6.0);
    }
}

/// The nominal scenario with `tables` (TOML) added after `[control]`.
fn with_control_tables(tables: &str) -> Result<Scenario, dfacs_scenario::ScenarioError> {
    let text = dfacs_scenario::NOMINAL_TOML.replacen(
        "computation_delay_samples = 0",
        &format!("computation_delay_samples = 0\n{tables}\n"),
        1,
    );
    Scenario::from_toml("design.toml", &text)
}

#[test]
fn phase_margin_follows_the_lead_ratio_and_the_integral_corner() {
    // A lead-integral stabiliser on a double integrator crosses over at its
    // design frequency with phase margin asin((r - 1)/(r + 1)) - atan(f_i)
    // (lead ratio r, integral corner f_i of the crossover), less the ZOH's
    // half-sample lag w_c dt / 2 (3.6 deg at 0.2 Hz, nothing at 1.5 mHz).
    // Drag-free z gets its own crossover.
    for (r, fi) in [(6.0, 0.1), (12.0, 0.05), (24.0, 0.2)] {
        let s = with_control_tables(&format!(
            "[control.drag_free]\nlead_ratio = {r:?}\nintegral_fraction = {fi:?}\n\
             z_bandwidth_hz = 0.1\n[control.suspension]\nlead_ratio = {r:?}\n"
        ))
        .unwrap();
        let cl = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
        let dt = s.simulation.dt_s;
        let predicted = |r: f64, fi: f64, crossover_hz: f64| {
            (((r - 1.0) / (r + 1.0)).asin() - fi.atan()).to_degrees()
                - (std::f64::consts::PI * crossover_hz * dt).to_degrees()
        };
        for m in loop_margins(&cl, 1e-5, 200).unwrap() {
            let (crossover_hz, pm) = match (m.group, m.command) {
                (LoopGroup::DragFree, "F_Z") => (0.1, predicted(r, fi, 0.1)),
                (LoopGroup::DragFree, _) => (0.2, predicted(r, fi, 0.2)),
                (LoopGroup::Attitude, _) => (0.2, predicted(12.0, 0.1, 0.2)),
                (LoopGroup::Suspension, _) => (1.5e-3, predicted(r, 0.1, 1.5e-3)),
            };
            println!(
                "r {r} f_i {fi} {}: crossover {:.4} Hz (design {crossover_hz}), PM {:.2} (predicted {pm:.2}) deg",
                m.command, m.crossover_hz, m.phase_margin_deg
            );
            assert!(
                (m.crossover_hz / crossover_hz - 1.0).abs() < 0.01,
                "{}: crossover {}",
                m.command,
                m.crossover_hz
            );
            assert!(
                (m.phase_margin_deg - pm).abs() < 0.5,
                "{}: PM {} against {pm}",
                m.command,
                m.phase_margin_deg
            );
        }
    }
}

#[test]
fn bad_loop_designs_are_refused_with_the_key() {
    for (tables, key) in [
        (
            "[control.drag_free]\nlead_ratio = 1.0",
            "control.drag_free.lead_ratio",
        ),
        (
            "[control.attitude]\nintegral_fraction = 0.0",
            "control.attitude.integral_fraction",
        ),
        (
            "[control.suspension]\nintegral_fraction = 0.9",
            "control.suspension.integral_fraction",
        ),
        (
            "[control.drag_free]\nz_bandwidth_hz = 7.0",
            "control.drag_free.z_bandwidth_hz",
        ),
        ("[control.attitude]\nz_bandwidth_hz = 0.1", "z_bandwidth_hz"),
    ] {
        let err = with_control_tables(tables).unwrap_err().to_string();
        assert!(
            err.contains(key) && err.contains("design.toml"),
            "{tables}: {err}"
        );
    }
    // A design that validates but cannot close the loop: unstable, named.
    let err = ClosedLoop::new(
        &with_control_tables("[control.drag_free]\nz_bandwidth_hz = 4.0").unwrap(),
        SchemeKind::Optimal,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("unstable") && err.contains("drag-free"),
        "{err}"
    );
}
