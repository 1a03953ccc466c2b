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
