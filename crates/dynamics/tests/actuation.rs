//! Actuation gains and sensing cross-talk act on the plant alone: a gain
//! scales its actuator's path exactly, the controller still commands as
//! if it were 1, unit gains change nothing bit for bit, and the x1 -> x12
//! cross-talk adds `c x1` to the x2 reading.

use dfacs_dynamics::plant::Plant;
use dfacs_dynamics::{ClosedLoop, ResponseMap};
use dfacs_geometry::{Command, SchemeKind};
use dfacs_scenario::{Override, Scenario};
use nalgebra::DMatrix;

fn edited(edits: &[Override]) -> Scenario {
    Scenario::nominal().with_overrides(edits).unwrap()
}

/// Largest |a - b| over the largest |b| (0 for two zero matrices).
fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(f64::MIN_POSITIVE)
}

#[test]
fn a_thrust_gain_scales_its_force_path_by_exactly_g() {
    let g = 1.1;
    let nominal = Scenario::nominal();
    let s = edited(&[Override::new(
        "actuation.thrust_force_gain",
        vec![1.0, g, 1.0],
    )]);
    assert_eq!(s.actuation().gain(Command::FY), g);
    let (p0, p) = (
        Plant::new(&nominal, nominal.geometry()),
        Plant::new(&s, s.geometry()),
    );
    let fy = Command::FY.index();
    for c in 0..18 {
        let (b0, b) = (p0.b_command.column(c), p.b_command.column(c));
        let (i0, i) = (p0.b_injection.column(c), p.b_injection.column(c));
        if c == fy {
            // The S/C (and TM) accelerations per unit command: g times.
            assert!(b.iter().zip(b0.iter()).all(|(x, y)| *x == g * *y));
            assert!(i.iter().zip(i0.iter()).all(|(x, y)| *x == g * *y));
            assert!(b0.amax() > 0.0);
        } else {
            assert_eq!(b, b0, "column {c}");
            assert_eq!(i, i0, "column {c}");
        }
    }
    // The controller's model keeps unit gains.
    assert_eq!(p.b_ideal, p0.b_ideal);

    // In the closed loop built with a nominal model: the discrete
    // injection path of F_Y is g times the nominal's (to rounding), and
    // the controller is the nominal's, bit for bit.
    let cl0 = ClosedLoop::new(&nominal, SchemeKind::Optimal).unwrap();
    let cl = ClosedLoop::with_model(&s, &nominal, SchemeKind::Optimal).unwrap();
    let inj = cl.input("inj_F_Y").unwrap();
    let col = |l: &ClosedLoop| l.b.columns(inj, 1).rows(0, 30).into_owned();
    assert!(rel(&col(&cl), &(col(&cl0) * g)) < 1e-13);
    assert_eq!(cl.controller.decouple, cl0.controller.decouple);
    assert_eq!(
        cl.controller.coordinates_from_sensors,
        cl0.controller.coordinates_from_sensors
    );
    // ... and the loop is not the nominal's: the drag-free loop gain is g.
    assert!(rel(&cl.a, &cl0.a) > 1e-3);
}

#[test]
fn an_electrostatic_gain_scales_the_true_tm_acceleration_of_its_injection() {
    // tm1_acc_y's feedthrough from inj_F_y1 is the applied force over m.
    let g = 0.8;
    let nominal = Scenario::nominal();
    let s = edited(&[Override::new(
        "actuation.tm1_gain",
        vec![1.0, g, 1.0, 1.0, 1.0, 1.0],
    )]);
    let cl0 = ClosedLoop::new(&nominal, SchemeKind::Optimal).unwrap();
    let cl = ClosedLoop::with_model(&s, &nominal, SchemeKind::Optimal).unwrap();
    let (i, o) = (
        cl.input("inj_F_y1").unwrap(),
        cl.output("tm1_acc_y").unwrap(),
    );
    let d0 = cl0.d[(o, i)];
    assert!((cl.d[(o, i)] - g * d0).abs() <= 1e-15 * d0.abs());
    assert!((d0 - 1.0 / nominal.test_mass().mass_kg).abs() < 1e-15);
    // The dense loop and its factor chain agree.
    let (a, b, c, d) = cl.structure.as_ref().unwrap().compose();
    for (x, y) in [(&a, &cl.a), (&b, &cl.b), (&c, &cl.c), (&d, &cl.d)] {
        assert!((x - y).amax() <= 1e-12 * y.amax());
    }
}

#[test]
fn unit_gains_and_no_sensing_crosstalk_are_the_nominal_loop_bit_for_bit() {
    let nominal = Scenario::nominal();
    let s = edited(&[
        Override::new("actuation.thrust_force_gain", vec![1.0; 3]),
        Override::new("actuation.thrust_torque_gain", vec![1.0; 3]),
        Override::new("actuation.tm1_gain", vec![1.0; 6]),
        Override::new("actuation.tm2_gain", vec![1.0; 6]),
        Override::new("sensing.ifo_x1_to_x12", 0.0),
    ]);
    assert!(s.text().contains("[actuation]"));
    assert_eq!(s.hash(), nominal.hash());
    for kind in [SchemeKind::Simple, SchemeKind::Optimal] {
        let (cl0, cl) = (
            ClosedLoop::new(&nominal, kind).unwrap(),
            ClosedLoop::new(&s, kind).unwrap(),
        );
        assert_eq!(
            (&cl.a, &cl.b, &cl.c, &cl.d),
            (&cl0.a, &cl0.b, &cl0.c, &cl0.d)
        );
    }
    // Any other gain is another scenario.
    let other = edited(&[Override::new(
        "actuation.tm2_gain",
        vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.01],
    )]);
    assert_ne!(other.hash(), nominal.hash());
}

#[test]
fn the_x1_to_x12_crosstalk_reads_c_times_x1_in_x2() {
    // x2_ifo = x2 + c x1 + noise: from an input that carries no sensor
    // noise, the x2 reading's response is TM2's true x plus c times TM1's.
    let c = 3e-3;
    let nominal = Scenario::nominal();
    let s = edited(&[Override::new("sensing.ifo_x1_to_x12", c)]);
    let cl = ClosedLoop::with_model(&s, &nominal, SchemeKind::Optimal).unwrap();
    let cl0 = ClosedLoop::new(&nominal, SchemeKind::Optimal).unwrap();
    for (l, coefficient) in [(&cl, c), (&cl0, 0.0)] {
        let inputs = [l.input("inj_F_x1").unwrap(), l.input("inj_F_X").unwrap()];
        let outputs = [
            l.output("x2_ifo").unwrap(),
            l.output("tm2_x").unwrap(),
            l.output("tm1_x").unwrap(),
        ];
        let map = ResponseMap::new(l, &inputs, &outputs);
        for f in [1e-3, 1e-2, 0.1] {
            let h = map.at(f);
            for j in 0..2 {
                let expected = h[(1, j)] + h[(2, j)] * coefficient;
                assert!(
                    (h[(0, j)] - expected).norm() <= 1e-9 * h[(2, j)].norm().max(h[(1, j)].norm()),
                    "f = {f}, input {j}"
                );
                assert!(h[(2, j)].norm() > 0.0);
            }
        }
    }
    // The controller does not know it: its sensor map is the nominal's.
    assert_eq!(cl.controller.decouple, cl0.controller.decouple);
    // An x1 set-point (a shift of the x1 reading) moves x1 and shows in x2
    // with the coefficient c.
    let sp = cl.input("noise_x1_ifo").unwrap();
    let outs = [
        cl.output("x2_ifo").unwrap(),
        cl.output("tm1_x").unwrap(),
        cl.output("tm2_x").unwrap(),
    ];
    let h = ResponseMap::new(&cl, &[sp], &outs).at(1e-3);
    assert!((h[(0, 0)] - h[(2, 0)] - h[(1, 0)] * c).norm() <= 1e-9 * h[(1, 0)].norm());
    assert!(h[(1, 0)].norm() > 0.5);
}

#[test]
fn a_gain_out_of_range_is_refused_naming_the_key() {
    let e = Scenario::nominal()
        .with_overrides(&[Override::new(
            "actuation.thrust_force_gain",
            vec![1.0, 1.7, 1.0],
        )])
        .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("actuation.thrust_force_gain[1]"));
    assert!(e.to_string().contains("a gain between 0.5 and 1.5"), "{e}");
    let e = Scenario::nominal()
        .with_overrides(&[Override::new("sensing.ifo_x1_to_x12", 0.5)])
        .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("sensing.ifo_x1_to_x12"));
}

#[test]
fn a_controller_built_from_the_model_does_not_move_with_the_truth() {
    // with_model decouples with the true plant's B (E8's loops); the
    // identification's loop keeps the model's whole controller.
    let nominal = Scenario::nominal();
    let truth = edited(&[
        Override::new("geometry.opening_angle_deg", 61.0),
        Override::new("test_masses.mass_kg", 2.0),
    ]);
    let scheme = dfacs_geometry::Scheme::build(SchemeKind::Optimal, nominal.geometry());
    let fixed = ClosedLoop::assemble_with_model(&truth, &nominal, &scheme).unwrap();
    let cl0 = ClosedLoop::new(&nominal, SchemeKind::Optimal).unwrap();
    assert_eq!(fixed.controller.decouple, cl0.controller.decouple);
    let e8 = ClosedLoop::with_model(&truth, &nominal, SchemeKind::Optimal).unwrap();
    assert!(rel(&e8.controller.decouple, &cl0.controller.decouple) > 1e-6);
    // The physics is the truth's either way.
    assert_eq!(fixed.plant_geometry, e8.plant_geometry);
    fixed.check_stability().unwrap();
    // With the model as the truth, it is the plant's own loop, bit for bit.
    let same = ClosedLoop::assemble_with_model(&nominal, &nominal, &scheme).unwrap();
    assert_eq!(
        (&same.a, &same.b, &same.c, &same.d),
        (&cl0.a, &cl0.b, &cl0.c, &cl0.d)
    );
}

#[test]
fn an_element_of_a_gain_the_file_leaves_out_can_be_edited() {
    // The nominal file has no [actuation]: the element edit writes the
    // whole array with its defaults first.
    let s = edited(&[Override::new("actuation.thrust_force_gain[1]", 1.1)]);
    assert_eq!(s.actuation().thrust_force_gain, [1.0, 1.1, 1.0]);
    assert_eq!(
        s.hash(),
        edited(&[Override::new(
            "actuation.thrust_force_gain",
            vec![1.0, 1.1, 1.0]
        )])
        .hash()
    );
    // An index outside it is still refused, naming the key.
    let e = Scenario::nominal()
        .with_overrides(&[Override::new("actuation.tm1_gain[6]", 1.1)])
        .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("actuation.tm1_gain[6]"));
}
