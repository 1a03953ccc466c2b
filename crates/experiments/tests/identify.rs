//! The design comparison of `identify`: Cramer-Rao bounds from the exact
//! closed loop, scaling as 1/(A sqrt(T)), degenerate parameters reported
//! as such with the combination that is measured, set-points on x1 and
//! x12 together separating what one alone does not, in well under a second.

use std::time::Instant;

use dfacs_experiments::identify::{self, DesignConfig, DesignReport, Line, Parameter};
use dfacs_experiments::ExperimentError;
use dfacs_scenario::{Override, Scenario};

fn run(
    truth: &Scenario,
    lines: Vec<Line>,
    outputs: &[&str],
    parameters: Vec<Parameter>,
    duration_s: f64,
) -> DesignReport {
    let config = DesignConfig {
        lines,
        outputs: outputs.iter().map(|s| s.to_string()).collect(),
        parameters,
        ..DesignConfig::new(duration_s)
    };
    identify::design(truth, &Scenario::nominal(), &config).unwrap()
}

fn sigma(r: &DesignReport, name: &str) -> f64 {
    r.parameter(name)
        .unwrap()
        .crb_sigma
        .unwrap_or_else(|| panic!("{name} identifiable"))
}

fn gains() -> Vec<Parameter> {
    vec![
        Parameter::new("thrust_gain_F_X", "actuation.thrust_force_gain[0]", 1e-4),
        Parameter::new("es_gain_tm1_x", "actuation.tm1_gain[0]", 1e-4),
        Parameter::new("ifo_x1_to_x12", "sensing.ifo_x1_to_x12", 1e-3),
    ]
}

fn x_design(amplitude_scale: f64) -> Vec<Line> {
    vec![
        Line::new("setpoint_x1", 1e-9 * amplitude_scale, 0.005),
        Line::new("setpoint_x12", 1e-9 * amplitude_scale, 0.007),
        Line::new("inj_F_x1", 1e-11 * amplitude_scale, 0.003),
    ]
}

#[test]
fn the_bound_scales_as_one_over_amplitude_times_root_duration() {
    let s = Scenario::nominal();
    let outs = ["x1_ifo", "x2_ifo", "F_X"];
    let base = run(&s, x_design(1.0), &outs, gains(), 3600.0);
    let louder = run(&s, x_design(2.0), &outs, gains(), 3600.0);
    let longer = run(&s, x_design(1.0), &outs, gains(), 4.0 * 3600.0);
    assert!(base.unidentified.is_empty(), "{:?}", base.unidentified);
    for p in gains() {
        let b = sigma(&base, &p.name);
        assert!(b.is_finite() && b > 0.0);
        for other in [&louder, &longer] {
            let ratio = sigma(other, &p.name) / b;
            assert!((ratio - 0.5).abs() < 1e-6, "{}: {ratio}", p.name);
        }
    }
    // The correlation matrix is one, symmetric, with unit diagonal.
    for i in 0..3 {
        assert!((base.correlation[i][i].unwrap() - 1.0).abs() < 1e-12);
        for j in 0..3 {
            let (a, b) = (
                base.correlation[i][j].unwrap(),
                base.correlation[j][i].unwrap(),
            );
            assert!((a - b).abs() < 1e-9 && a.abs() <= 1.0 + 1e-12);
        }
    }
    assert!(base.condition.is_finite() && base.condition >= 1.0);
}

#[test]
fn the_finite_differences_are_stable_in_their_step() {
    let s = Scenario::nominal();
    let outs = ["x1_ifo", "x2_ifo", "F_X"];
    let coarse: Vec<Parameter> = gains()
        .into_iter()
        .map(|p| Parameter {
            step: p.step * 10.0,
            ..p
        })
        .collect();
    let (a, b) = (
        run(&s, x_design(1.0), &outs, gains(), 3600.0),
        run(&s, x_design(1.0), &outs, coarse, 3600.0),
    );
    for i in 0..3 {
        let (fa, fb) = (a.fisher[i][i], b.fisher[i][i]);
        assert!((fa - fb).abs() < 1e-4 * fa, "{i}: {fa} against {fb}");
    }
}

#[test]
fn a_gain_and_the_mass_it_divides_are_one_parameter_to_a_single_injection() {
    // A force sine on TM1 along x seen in TM1's true x acceleration
    // (stiffness and cross-talk off): a = g F / m, so the electrostatic gain
    // and the TM mass enter only as g / m.
    let s = Scenario::nominal();
    let pair = vec![
        Parameter::new("es_gain_tm1_x", "actuation.tm1_gain[0]", 1e-4),
        Parameter::new("tm_mass_kg", "test_masses.mass_kg", 1e-4),
    ];
    let line = || vec![Line::new("inj_F_x1", 1e-11, 0.01)];
    let r = run(&s, line(), &["tm1_acc_x"], pair.clone(), 3600.0);
    assert!(
        r.parameters.iter().all(|p| p.crb_sigma.is_none()),
        "{:?}",
        r.parameters
    );
    assert!(r.correlation.iter().flatten().all(Option::is_none));
    assert_eq!(r.unidentified.len(), 1, "{:?}", r.unidentified);
    let u = &r.unidentified[0];
    assert_eq!(u.reason, "null direction");
    assert!(u.measure < identify::NULL_RATIO);
    assert_eq!(u.parameters, ["es_gain_tm1_x", "tm_mass_kg"]);
    let (g, m) = (1.0, s.test_mass().mass_kg);
    // Unseen: dg / g = dm / m.
    let unseen = &u.unseen[0];
    assert!(
        (unseen[1] / unseen[0] - m / g).abs() < 1e-6 * m,
        "{unseen:?}"
    );
    // Measured: g / m, to first order dg / g - dm / m.
    assert_eq!(u.identifiable.len(), 1);
    let w = &u.identifiable[0].weights;
    assert!((w[1] / w[0] + g / m).abs() < 1e-6, "{w:?}");
    // Its bound: the relative error of g / m is the force's amplitude
    // error, 1 / SNR = sqrt(S / T) / (g F / m).
    let stray = s.noise().tm_acceleration;
    let psd =
        (stray.floor_m_per_s2_per_sqrt_hz.powi(2)) * (1.0 + (stray.low_corner_hz / 0.01).powi(2));
    let rel = (psd / 3600.0).sqrt() / (g * 1e-11 / m);
    let combination_rel = u.identifiable[0].sigma / (w[0].abs() * g);
    assert!(
        (combination_rel / rel - 1.0).abs() < 1e-3,
        "{combination_rel} against {rel}"
    );

    // The degeneracy is the model's, not the line's: two lines, and the
    // TM1 reading beside (where g (1/m + 1/M) would tell them apart by
    // m / M = 1e-3 of a response buried in thrust noise), leave it.
    let two = run(
        &s,
        vec![
            Line::new("inj_F_x1", 1e-11, 0.01),
            Line::new("inj_F_x1", 1e-11, 0.03),
        ],
        &["tm1_acc_x", "x1_ifo"],
        pair,
        3600.0,
    );
    assert_eq!(two.unidentified.len(), 1, "{:?}", two.unidentified);
    assert_eq!(two.unidentified[0].reason, "null direction");
}

#[test]
fn set_points_on_x1_and_x12_separate_what_one_alone_cannot() {
    // With stiffness on, five parameters of the x loops; one sine on one
    // set-point gives four numbers (two complex responses) and leaves a
    // direction unseen; sines on both set-points separate all five.
    let s = Scenario::nominal()
        .with_overrides(&[Override::new("stiffness.enabled", true)])
        .unwrap();
    // The standard x-loop parameters (not TM1's electrostatic x gain: x1
    // is never commanded) and the TM mass.
    let mut params: Vec<Parameter> = Parameter::standard()
        .into_iter()
        .filter(|p| {
            [
                "thrust_gain_F_X",
                "ifo_x1_to_x12",
                "stiffness_tm1_x_per_s2",
                "stiffness_tm2_x_per_s2",
            ]
            .contains(&p.name.as_str())
        })
        .collect();
    assert_eq!(params.len(), 4);
    params.push(Parameter::new("tm_mass_kg", "test_masses.mass_kg", 1e-4));
    let outs = ["x1_ifo", "x2_ifo"];
    // x1's set-point alone: four numbers for five parameters.
    let x1 = run(
        &s,
        vec![Line::new("setpoint_x1", 1e-9, 0.005)],
        &outs,
        params.clone(),
        3600.0,
    );
    assert!(
        x1.unidentified.iter().any(|u| u.reason == "null direction"),
        "{:?}",
        x1.unidentified
    );
    // x12's alone moves x2, not x1: nothing of c x1 to see.
    let x12 = run(
        &s,
        vec![Line::new("setpoint_x12", 1e-9, 0.005)],
        &outs,
        params.clone(),
        3600.0,
    );
    assert!(
        x12.unidentified
            .iter()
            .any(|u| u.reason == "no effect" && u.parameters == ["ifo_x1_to_x12"]),
        "{:?}",
        x12.unidentified
    );
    for r in [&x1, &x12] {
        assert!(r.condition.is_infinite());
    }
    let both = run(
        &s,
        vec![
            Line::new("setpoint_x1", 1e-9, 0.005),
            Line::new("setpoint_x12", 1e-9, 0.007),
        ],
        &outs,
        params.clone(),
        3600.0,
    );
    assert!(both.unidentified.is_empty(), "{:?}", both.unidentified);
    for p in &params {
        assert!(sigma(&both, &p.name).is_finite());
    }
}

#[test]
fn a_parameter_the_design_does_not_reach_has_no_effect() {
    // x1 is never commanded: a set-point design never uses TM1's x gain.
    let r = run(
        &Scenario::nominal(),
        vec![Line::new("setpoint_x1", 1e-9, 0.005)],
        &["x1_ifo", "x2_ifo"],
        gains(),
        3600.0,
    );
    let u: Vec<_> = r
        .unidentified
        .iter()
        .filter(|u| u.reason == "no effect")
        .collect();
    assert_eq!(u.len(), 1);
    assert_eq!(u[0].parameters, ["es_gain_tm1_x"]);
    assert!(r.parameter("es_gain_tm1_x").unwrap().crb_sigma.is_none());
    assert!(r.parameter("thrust_gain_F_X").unwrap().crb_sigma.is_some());
}

#[test]
fn the_standard_comparison_takes_well_under_a_second() {
    let s = Scenario::nominal()
        .with_overrides(&[Override::new("stiffness.enabled", true)])
        .unwrap();
    let config = DesignConfig {
        lines: x_design(1.0),
        outputs: vec!["x1_ifo".into(), "x2_ifo".into(), "F_X".into()],
        ..DesignConfig::new(3600.0)
    };
    assert_eq!(config.parameters.len(), 6);
    let t = Instant::now();
    let r = identify::design(&s, &Scenario::nominal(), &config).unwrap();
    let elapsed = t.elapsed().as_secs_f64();
    eprintln!("design comparison, 6 parameters, 3 lines, 3 outputs: {elapsed:.3} s");
    assert!(elapsed < 1.0, "{elapsed} s");
    assert_eq!(r.parameters.len(), 6);
}

#[test]
fn bad_designs_are_refused_naming_the_field() {
    let s = Scenario::nominal();
    let try_config = |lines: Vec<Line>, outputs: Vec<&str>, parameters: Vec<Parameter>, t: f64| {
        let config = DesignConfig {
            lines,
            outputs: outputs.into_iter().map(String::from).collect(),
            parameters,
            ..DesignConfig::new(t)
        };
        match identify::design(&s, &s, &config) {
            Err(ExperimentError::Setting(e)) => (e.field, e.message),
            other => panic!("{other:?}"),
        }
    };
    let ok = || vec![Line::new("setpoint_x1", 1e-9, 0.005)];
    let (field, msg) = try_config(
        vec![Line::new("F_X", 1e-9, 0.005)],
        vec!["x1_ifo"],
        gains(),
        1000.0,
    );
    assert_eq!(field, "lines");
    assert!(msg.contains("lines[0].input"), "{msg}");
    let (field, msg) = try_config(
        vec![Line::new("setpoint_x1", 1e-9, 5.0)],
        vec!["x1_ifo"],
        gains(),
        1000.0,
    );
    assert_eq!(field, "lines");
    assert!(msg.contains("lines[0].freq_hz"), "{msg}");
    let (field, msg) = try_config(
        vec![
            Line::new("setpoint_x1", 1e-9, 0.005),
            Line::new("setpoint_x12", 1e-9, 0.0051),
        ],
        vec!["x1_ifo"],
        gains(),
        100.0,
    );
    assert_eq!(field, "lines");
    assert!(msg.contains("2 / duration_s"), "{msg}");
    let (field, _) = try_config(ok(), vec!["x1_ifo"], gains(), 0.0);
    assert_eq!(field, "duration_s");
    let (field, msg) = try_config(ok(), vec!["x1_ifo"], gains(), 100.0);
    assert_eq!(field, "duration_s");
    assert!(
        msg.contains("one period of the slowest line, 200 s"),
        "{msg}"
    );
    let (field, msg) = try_config(ok(), vec!["x3_ifo"], gains(), 1000.0);
    assert_eq!(field, "outputs");
    assert!(msg.contains("outputs[0]"), "{msg}");
    let (field, msg) = try_config(
        ok(),
        vec!["x1_ifo"],
        vec![Parameter::new("p", "spacecraft.mas_kg", 1.0)],
        1000.0,
    );
    assert_eq!(field, "parameters");
    assert!(msg.contains("parameters[0].key"), "{msg}");
    // A step the scenario refuses names the key.
    let far = vec![Parameter::new("g", "actuation.thrust_force_gain[0]", 0.6)];
    let config = DesignConfig {
        lines: ok(),
        outputs: vec!["x1_ifo".into()],
        parameters: far,
        ..DesignConfig::new(1000.0)
    };
    match identify::design(&s, &s, &config) {
        Err(ExperimentError::Scenario(e)) => {
            assert_eq!(e.key.as_deref(), Some("actuation.thrust_force_gain[0]"))
        }
        other => panic!("{other:?}"),
    }
}
