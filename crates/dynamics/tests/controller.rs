//! The controller's open-loop response (`Controller::response`) against the
//! assembled closed loop: for any disturbance that does not pass through the
//! sensor noise, the commands are the controller applied to the sensor
//! readings, `H(commands <- inj) = K(f) H(sensors <- inj)`, exactly.

use dfacs_dynamics::ClosedLoop;
use dfacs_geometry::{Command, SchemeKind, SensorChannel};
use dfacs_scenario::{Override, Scenario};
use nalgebra::Complex;

fn check(scenario: &Scenario, kind: SchemeKind) {
    let cl = ClosedLoop::new(scenario, kind).unwrap();
    let sensors: Vec<usize> = SensorChannel::ALL
        .iter()
        .map(|c| cl.output(c.label()).unwrap())
        .collect();
    let commands: Vec<usize> = Command::ALL
        .iter()
        .map(|c| cl.output(c.label()).unwrap())
        .collect();
    let inputs: Vec<usize> = ["inj_F_X", "inj_N_Z", "inj_F_y1", "inj_N_z2", "guidance_H"]
        .iter()
        .map(|n| cl.input(n).unwrap())
        .collect();
    for freq_hz in [3e-4, 0.01, 0.03, 0.7] {
        let k = cl.controller.response(freq_hz);
        assert_eq!((k.nrows(), k.ncols()), (18, 21));
        let h_y = cl.frequency_response(&inputs, &sensors, freq_hz);
        let h_u = cl.frequency_response(&inputs, &commands, freq_hz);
        let predicted = &k * &h_y;
        for j in 0..inputs.len() {
            let scale = (0..18).map(|i| h_u[(i, j)].norm()).fold(0.0, f64::max);
            for i in 0..18 {
                let err: Complex<f64> = predicted[(i, j)] - h_u[(i, j)];
                assert!(
                    err.norm() <= 1e-9 * scale,
                    "{kind:?} {freq_hz} Hz, {} <- {}: K H_y {} vs H_u {}",
                    cl.outputs[commands[i]],
                    cl.inputs[inputs[j]],
                    predicted[(i, j)],
                    h_u[(i, j)]
                );
            }
        }
    }
}

#[test]
fn commands_are_the_controller_applied_to_the_sensors() {
    let nominal = Scenario::nominal();
    for kind in [SchemeKind::Simple, SchemeKind::Optimal] {
        check(&nominal, kind);
    }
    let delayed = nominal
        .with_overrides(&[Override::new("control.computation_delay_samples", 1)])
        .unwrap();
    check(&delayed, SchemeKind::Optimal);
}

#[test]
fn optimal_suspension_rows_are_blind_to_sensed_sc_motion() {
    // Open loop: the optimal scheme's suspension commands do not see S/C
    // translation or rotation at all (the isolation identity through K).
    let s = Scenario::nominal();
    let sens = dfacs_geometry::Sensitivity::matched(s.geometry());
    let motion = sens.sc_motion();
    let motion = nalgebra::DMatrix::from_fn(21, 6, |i, j| Complex::new(motion[(i, j)], 0.0));
    let simple = ClosedLoop::new(&s, SchemeKind::Simple).unwrap();
    let optimal = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    let t_simple = simple.controller.response(0.03) * &motion;
    let t_optimal = optimal.controller.response(0.03) * &motion;
    let scale = (0..18)
        .flat_map(|i| (0..6).map(move |j| (i, j)))
        .filter(|&(i, _)| Command::ALL[i].is_suspension())
        .map(|(i, j)| t_simple[(i, j)].norm())
        .fold(0.0, f64::max);
    assert!(scale > 0.0);
    for (i, cmd) in Command::ALL.iter().enumerate() {
        if cmd.is_suspension() {
            for j in 0..6 {
                assert!(
                    t_optimal[(i, j)].norm() <= 1e-12 * scale,
                    "{cmd}: {}",
                    t_optimal[(i, j)]
                );
            }
        }
    }
}

#[test]
fn angular_crosstalk_convention_scales_torque_terms_by_mass_over_inertia() {
    use dfacs_dynamics::plant::Plant;
    let s = Scenario::nominal()
        .with_overrides(&[Override::new("crosstalk.enabled", true)])
        .unwrap();
    let per_torque = Plant::new(&s, s.geometry());
    let per_inertia = s
        .with_overrides(&[Override::new(
            "crosstalk.angular_convention",
            "acceleration_per_angular_acceleration",
        )])
        .unwrap();
    let per_acceleration = Plant::new(&per_inertia, per_inertia.geometry());
    let m = s.test_mass().mass_kg;
    for (k, tm) in dfacs_geometry::TestMass::BOTH.iter().enumerate() {
        for (axis, c, inertia) in [
            (dfacs_geometry::TmAxis::Y, s.crosstalk().c_xy, None),
            (
                dfacs_geometry::TmAxis::Phi,
                s.crosstalk().c_xphi_m_per_rad,
                Some(2),
            ),
            (
                dfacs_geometry::TmAxis::Theta,
                s.crosstalk().c_xtheta_m_per_rad,
                Some(0),
            ),
        ] {
            let j = Command::suspension(*tm, axis).index();
            assert_eq!(per_torque.crosstalk[(k, j)], c);
            let expected = match inertia {
                None => c,
                Some(i) => c * m / s.test_mass().inertia_kg_m2[(i, i)],
            };
            assert!(
                (per_acceleration.crosstalk[(k, j)] - expected).abs() <= 1e-15 * expected.abs()
            );
        }
    }
}
