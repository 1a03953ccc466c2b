//! Every loop, with the others closed, crosses over near its bandwidth with
//! at least 30 deg of phase margin and 6 dB of gain margin, for the simple
//! and the optimal scheme, on both shipped scenarios.

use std::path::Path;

use dfacs_dynamics::control::designed_loop_gain;
use dfacs_dynamics::{loop_design, loop_margins, ClosedLoop, LoopGroup, LOOPS};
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
                LoopGroup::Attitude => scenario.control().attitude_bandwidth_hz,
                LoopGroup::DragFree => scenario.control().drag_free_bandwidth_hz,
                LoopGroup::Suspension => scenario.control().suspension_bandwidth_hz,
            };
            println!(
                "{} {kind} {:>5}: crossover {:.4e} Hz ({:+.1} %), PM {:.1} deg, GM {:.1} dB, lower GM {:.1} dB",
                scenario.name(),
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
        let expected_loss = 360.0 * d.crossover_hz * s.simulation().dt_s;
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
        let dt = s.simulation().dt_s;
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
        (
            "[control.drag_free]\nroll_off_hz = 0.15",
            "control.drag_free.roll_off_hz",
        ),
        (
            "[control.drag_free]\nz_bandwidth_hz = 0.5\nroll_off_hz = 0.4",
            "control.drag_free.roll_off_hz",
        ),
        (
            "[control.attitude]\nroll_off_hz = 5.0",
            "control.attitude.roll_off_hz",
        ),
        (
            "[control.suspension]\nroll_off_hz = 0.01\nroll_off_order = 3",
            "control.suspension.roll_off_order",
        ),
        (
            "[control.suspension]\nroll_off_order = 1",
            "control.suspension.roll_off_order",
        ),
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

/// Crossover of the continuous loop gain of `design` (where |L| = 1, by
/// bisection within a factor 2 of the design crossover) and its phase
/// margin, deg.
fn continuous_margin(crossover_hz: f64, design: &dfacs_scenario::LoopDesign) -> (f64, f64) {
    let (mut lo, mut hi) = (0.5 * crossover_hz, 2.0 * crossover_hz);
    for _ in 0..100 {
        let mid = (lo * hi).sqrt();
        if designed_loop_gain(crossover_hz, design, mid).norm() > 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let l = designed_loop_gain(crossover_hz, design, lo);
    (lo, 180.0 - l.arg().to_degrees().abs())
}

#[test]
fn roll_off_costs_its_phase_lag_and_steepens_the_fall() {
    // A low-pass in series lowers the phase margin by its lag at the
    // crossover (order 1 atan(f/f_r), order 2 the Butterworth's), shifts the
    // crossover slightly (|R| < 1 there), and above its corner steepens the
    // loop's fall by |R(j w)|: 1/sqrt(1 + u^2) or 1/sqrt(1 + u^4).
    let plain = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Optimal).unwrap();
    for order in [1u32, 2] {
        let s = with_control_tables(&format!(
            "[control.drag_free]\nroll_off_hz = 1.0\nroll_off_order = {order}\n\
             [control.suspension]\nroll_off_hz = 7.5e-3\nroll_off_order = {order}\n"
        ))
        .unwrap();
        let dt = s.simulation().dt_s;
        let cl = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
        assert_eq!(
            cl.a.nrows(),
            plain.a.nrows() + order as usize * 12,
            "the roll-off's states, on the 3 drag-free and 9 suspension loops"
        );
        for m in loop_margins(&cl, 1e-5, 200).unwrap() {
            let &(cmd, group) = LOOPS.iter().find(|(c, _)| c.label() == m.command).unwrap();
            let (bw, design) = loop_design(s.control(), cmd, group);
            let (crossover_hz, pm) = continuous_margin(bw, &design);
            let zoh_lag_deg = 180.0 * crossover_hz * dt;
            let lag_deg = design
                .roll_off
                .map_or(0.0, |r| r.phase_lag_rad(crossover_hz).to_degrees());
            println!(
                "order {order} {}: crossover {:.5} Hz (continuous {crossover_hz:.5}), PM {:.2} \
                 (predicted {:.2}, roll-off lag {lag_deg:.2}) deg",
                m.command,
                m.crossover_hz,
                m.phase_margin_deg,
                pm - zoh_lag_deg
            );
            assert!(
                (m.crossover_hz / crossover_hz - 1.0).abs() < 0.01,
                "{}: crossover {} against {crossover_hz}",
                m.command,
                m.crossover_hz
            );
            assert!(
                (m.phase_margin_deg - (pm - zoh_lag_deg)).abs() < 0.05,
                "{}: PM {} against {}",
                m.command,
                m.phase_margin_deg,
                pm - zoh_lag_deg
            );
            if group == LoopGroup::Suspension {
                assert!(
                    lag_deg > 5.0,
                    "{}: the corner at 5 x crossover costs {lag_deg} deg",
                    m.command
                );
            }
        }
        // The suspension loop F_y1 a decade above its corner.
        let loop_gain = |cl: &ClosedLoop, f: f64| {
            let t = cl.frequency_response(
                &[cl.input("loop_F_y1").unwrap()],
                &[cl.output("act_F_y1").unwrap()],
                f,
            )[(0, 0)];
            -t / (t + 1.0)
        };
        let f = 0.075;
        let u: f64 = f / 7.5e-3;
        let expected = 1.0 / (1.0 + u.powi(2 * order as i32)).sqrt();
        let measured = loop_gain(&cl, f).norm() / loop_gain(&plain, f).norm();
        println!("order {order}: |L| at {f} Hz x {measured:.4e} (|R| = {expected:.4e})");
        assert!(
            (measured / expected - 1.0).abs() < 1e-3,
            "order {order}: |L| fell by {measured}, |R| = {expected}"
        );
    }
}
