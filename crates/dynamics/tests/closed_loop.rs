//! Physics of the assembled closed loop: isolation of the optimal scheme
//! from S/C injections (noiseless, time domain), guidance, integral action,
//! frequency response against time-domain steady state, batched stepping,
//! and refusal of unstable scenarios.

use std::f64::consts::PI;

use dfacs_dynamics::{ClosedLoop, DynamicsError, Recorder, Stepper};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::{Scenario, NOMINAL_TOML};
use nalgebra::{Complex, DMatrix};

const SUSPENSION: [&str; 10] = [
    "F_y1", "F_z1", "N_x1", "N_y1", "N_z1", "F_y2", "F_z2", "N_x2", "N_y2", "N_z2",
];

/// Least-squares amplitude and phase of `a cos(w t) + b sin(w t)` in `x`
/// (the phasor `a - j b`, so `x = Re(phasor e^{j w t})`).
fn sine_fit(x: &[f64], freq_hz: f64, dt_s: f64) -> Complex<f64> {
    let w = 2.0 * PI * freq_hz * dt_s;
    let (mut cc, mut ss, mut cs, mut xc, mut xs) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (n, v) in x.iter().enumerate() {
        let (s, c) = (w * n as f64).sin_cos();
        cc += c * c;
        ss += s * s;
        cs += c * s;
        xc += v * c;
        xs += v * s;
    }
    let det = cc * ss - cs * cs;
    let a = (xc * ss - xs * cs) / det;
    let b = (xs * cc - xc * cs) / det;
    Complex::new(a, -b)
}

/// Runs `steps` noiseless steps with sines of `amplitude` on `inputs` at `freqs`,
/// recording `outputs`.
fn run_sines(
    cl: &ClosedLoop,
    inputs: &[&str],
    freqs: &[f64],
    amplitude: f64,
    outputs: &[&str],
    steps: u64,
) -> Recorder {
    let idx: Vec<usize> = inputs.iter().map(|n| cl.input(n).unwrap()).collect();
    let dt = cl.dt_s;
    let freqs = freqs.to_vec();
    let mut source = move |step: u64, w: &mut DMatrix<f64>| {
        let t = step as f64 * dt;
        for (i, f) in idx.iter().zip(&freqs) {
            w[(*i, 0)] = amplitude * (2.0 * PI * f * t).sin();
        }
    };
    let mut stepper = Stepper::new(cl, outputs, 1).unwrap();
    let mut rec = Recorder::default();
    stepper.run(steps, &mut source, &mut rec).unwrap();
    rec
}

fn sci(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.2e}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Largest suspension response of each scheme to three simultaneous S/C sines.
fn injection_response(kind: SchemeKind, inputs: [&str; 3]) -> Vec<f64> {
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, kind).unwrap();
    let rec = run_sines(&cl, &inputs, &[0.01, 0.02, 0.03], 1e-6, &SUSPENSION, 30_000);
    (0..SUSPENSION.len())
        .map(|i| max_abs(&rec.series(i, 0)))
        .collect()
}

#[test]
fn optimal_suspension_ignores_sc_force_injection() {
    let inputs = ["inj_F_X", "inj_F_Y", "inj_F_Z"];
    let simple = injection_response(SchemeKind::Simple, inputs);
    let optimal = injection_response(SchemeKind::Optimal, inputs);
    let no_lever = injection_response(SchemeKind::OptimalNoLever, inputs);
    let scale = simple.iter().cloned().fold(0.0, f64::max);
    println!(
        "force injection (max |.|, N or N m): simple {}\n optimal {}\n no-lever {}",
        sci(&simple),
        sci(&optimal),
        sci(&no_lever)
    );
    assert!(
        simple[0] > 1e-3 * scale && simple[6] > 1e-3 * scale,
        "simple responds on F_y1 and F_z2"
    );
    for (i, name) in SUSPENSION.iter().enumerate() {
        assert!(optimal[i] <= 1e-9 * scale, "optimal {name}: {}", optimal[i]);
        assert!(
            no_lever[i] <= 1e-9 * scale,
            "no-lever {name}: {}",
            no_lever[i]
        );
    }
}

#[test]
fn only_full_optimal_ignores_sc_torque_injection() {
    let inputs = ["inj_N_X", "inj_N_Y", "inj_N_Z"];
    let simple = injection_response(SchemeKind::Simple, inputs);
    let optimal = injection_response(SchemeKind::Optimal, inputs);
    let no_lever = injection_response(SchemeKind::OptimalNoLever, inputs);
    let scale = simple.iter().cloned().fold(0.0, f64::max);
    println!(
        "torque injection (max |.|, N or N m): simple {}\n optimal {}\n no-lever {}",
        sci(&simple),
        sci(&optimal),
        sci(&no_lever)
    );
    for (i, name) in SUSPENSION.iter().enumerate() {
        assert!(optimal[i] <= 1e-9 * scale, "optimal {name}: {}", optimal[i]);
    }
    // The lever-arm terms are what the no-lever scheme misses: F_y1 and F_z2 respond.
    assert!(
        no_lever[0] > 1e-3 * simple[0],
        "no-lever F_y1 {} vs simple {}",
        no_lever[0],
        simple[0]
    );
    assert!(
        no_lever[6] > 1e-3 * simple[6],
        "no-lever F_z2 {} vs simple {}",
        no_lever[6],
        simple[6]
    );
    // Its angular rows are isolated like the optimal ones.
    for i in [2, 3, 4, 7, 8, 9] {
        assert!(
            no_lever[i] <= 1e-9 * scale,
            "no-lever {}: {}",
            SUSPENSION[i],
            no_lever[i]
        );
    }
}

#[test]
fn test_masses_follow_attitude_guidance() {
    let s = Scenario::nominal();
    let f = 3e-4;
    let mut n_z2 = Vec::new();
    for kind in [SchemeKind::Simple, SchemeKind::Optimal] {
        let cl = ClosedLoop::new(&s, kind).unwrap();
        let g = cl.input("guidance_Phi").unwrap();
        let outs: Vec<usize> = ["sc_Phi", "tm2_phi", "tm1_phi", "N_z2"]
            .iter()
            .map(|n| cl.output(n).unwrap())
            .collect();
        let h = cl.frequency_response(&[g], &outs, f);
        // The S/C follows the guidance; TM2's inertial attitude (S/C attitude plus its
        // attitude in the housing, both about e_Z) turns with it.
        let sc = h[(0, 0)];
        let tm2_inertial = h[(0, 0)] + h[(1, 0)];
        println!(
            "{kind}: S/C {:.4} TM2 inertial {:.4} |N_z2| {:.3e} N m/rad",
            sc.norm(),
            tm2_inertial.norm(),
            h[(3, 0)].norm()
        );
        assert!(
            (sc - 1.0).norm() < 1e-3,
            "{kind}: S/C follows guidance: {sc}"
        );
        assert!(
            (tm2_inertial - 1.0).norm() < 0.2,
            "{kind}: TM2 follows: {tm2_inertial}"
        );
        n_z2.push(h[(3, 0)].norm());
    }
    let ratio = n_z2[1] / n_z2[0];
    println!("guidance 0.3 mHz: N_z2 optimal / simple = {ratio:.4}");
    assert!(
        n_z2[0] > 0.0 && (0.1..10.0).contains(&ratio),
        "same order in both schemes: {ratio}"
    );
}

#[test]
fn constant_sc_force_is_taken_over_by_thrusters() {
    let s = Scenario::nominal();
    for kind in [SchemeKind::Simple, SchemeKind::Optimal] {
        let cl = ClosedLoop::new(&s, kind).unwrap();
        // DC gain C (I - A)^-1 B + D from a constant S/C force along X.
        let n = cl.a.nrows();
        let input = cl.input("inj_F_X").unwrap();
        let x = (DMatrix::identity(n, n) - &cl.a)
            .lu()
            .solve(&cl.b.columns(input, 1).into_owned())
            .unwrap();
        let dc = |name: &str| {
            let o = cl.output(name).unwrap();
            (cl.c.row(o) * &x)[(0, 0)] + cl.d[(o, input)]
        };
        assert!(
            (dc("F_X") + 1.0).abs() < 1e-9,
            "{kind}: thrust cancels the force: {}",
            dc("F_X")
        );
        for name in [
            "tm1_x", "tm1_y", "tm1_z", "tm2_x", "tm2_y", "tm2_z", "sc_Phi",
        ] {
            assert!(
                dc(name).abs() < 1e-12,
                "{kind}: {name} returns to its set point: {}",
                dc(name)
            );
        }
        for name in SUSPENSION {
            assert!(
                dc(name).abs() < 1e-12,
                "{kind}: {name} is zero in steady state: {}",
                dc(name)
            );
        }
        // And the time domain gets there: after 5e4 s of a 1 uN step, TM1 is back.
        let mut step = |_: u64, w: &mut DMatrix<f64>| w[(input, 0)] = 1e-6;
        let mut stepper = Stepper::new(&cl, &["tm1_y", "F_X"], 1).unwrap();
        let mut rec = Recorder::default();
        stepper.run(500_000, &mut step, &mut rec).unwrap();
        let y = rec.series(0, 0);
        let peak = max_abs(&y);
        assert!(
            y.last().unwrap().abs() < 1e-3 * peak,
            "{kind}: tm1_y {} after a peak of {peak}",
            y.last().unwrap()
        );
    }
}

#[test]
fn frequency_response_matches_time_domain_steady_state() {
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Simple).unwrap();
    let f = 0.02;
    let outputs = ["F_y1", "F_Y", "x1_ifo", "N_z1", "tm2_phi"];
    // 2e5 steps: the slowest mode (|z| = 0.99991) decays by e^-18.
    let rec = run_sines(&cl, &["inj_N_Z"], &[f], 1e-6, &outputs, 200_000);
    let input = cl.input("inj_N_Z").unwrap();
    let out_idx: Vec<usize> = outputs.iter().map(|n| cl.output(n).unwrap()).collect();
    let h = cl.frequency_response(&[input], &out_idx, f);
    // Fit the last 100 periods (50 000 steps = 100 / 0.02 Hz / 0.1 s).
    let keep = 50_000;
    for (i, name) in outputs.iter().enumerate() {
        let y = rec.series(i, 0);
        let tail = &y[y.len() - keep..];
        let measured = sine_fit(tail, f, cl.dt_s);
        // The fitted window starts at step len - keep: rotate the phasor to t = 0.
        let start = (y.len() - keep) as f64 * cl.dt_s;
        let measured = measured * Complex::from_polar(1.0, -2.0 * PI * f * start);
        // sin input: u = Re(-j e^{jwt}); predicted phasor = -j H.
        let predicted = h[(i, 0)] * Complex::new(0.0, -1e-6);
        let err = (measured - predicted).norm() / predicted.norm();
        println!(
            "{name}: |H| {:.4e}, relative error {err:.2e}",
            predicted.norm()
        );
        assert!(
            err < 1e-6,
            "{name}: time domain {measured} vs frequency response {predicted}"
        );
    }
}

#[test]
fn batched_stepping_equals_single_realisations_bit_for_bit() {
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    let outputs = ["F_y1", "N_z2", "x1_ifo", "tm1_acc_x"];
    let nw = cl.inputs.len();
    // A deterministic pseudo-random input per (realisation, input, step).
    let value = |r: usize, i: usize, step: u64| {
        let mut h = (r as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (i as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9)
            ^ step.wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 31;
        (h % 2001) as f64 / 1000.0 - 1.0
    };
    let steps = 2000;
    let batch = 4;
    let mut batched = Recorder::default();
    let mut source = |step: u64, w: &mut DMatrix<f64>| {
        for r in 0..w.ncols() {
            for i in 0..nw {
                w[(i, r)] = 1e-9 * value(r, i, step);
            }
        }
    };
    Stepper::new(&cl, &outputs, batch)
        .unwrap()
        .run(steps, &mut source, &mut batched)
        .unwrap();
    for r in 0..batch {
        let mut single = Recorder::default();
        let mut one = |step: u64, w: &mut DMatrix<f64>| {
            for i in 0..nw {
                w[(i, 0)] = 1e-9 * value(r, i, step);
            }
        };
        Stepper::new(&cl, &outputs, 1)
            .unwrap()
            .run(steps, &mut one, &mut single)
            .unwrap();
        for (o, name) in outputs.iter().enumerate() {
            let (a, b) = (batched.series(o, r), single.series(o, 0));
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "realisation {r} output {name}"
            );
        }
    }
}

#[test]
fn unstable_scenario_is_refused_with_its_worst_eigenvalue() {
    let text = NOMINAL_TOML.replacen(
        "drag_free_bandwidth_hz = 0.2",
        "drag_free_bandwidth_hz = 4.0",
        1,
    );
    let s = Scenario::from_toml("fast.toml", &text).unwrap();
    let err = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    match err {
        DynamicsError::Unstable {
            magnitude,
            ref group,
            ..
        } => {
            assert!(magnitude >= 1.0, "{msg}");
            assert_eq!(group, "drag-free", "{msg}");
        }
        other => panic!("expected an instability, got {other}"),
    }
    assert!(
        msg.contains("worst eigenvalue |z| = ") && msg.contains(" Hz"),
        "{msg}"
    );
}

#[test]
fn every_shipped_loop_is_stable() {
    let lpf = Scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/lpf.toml"),
    )
    .unwrap();
    for s in [Scenario::nominal(), lpf] {
        for kind in SchemeKind::ALL {
            let cl = ClosedLoop::new(&s, kind).unwrap();
            let worst = cl.worst_eigenvalue().unwrap().norm();
            println!(
                "{} {kind}: {} states, worst |z| = {worst:.8}",
                s.name(),
                cl.a.nrows()
            );
            assert!(worst < 1.0);
        }
    }
}

#[test]
fn non_finite_input_stops_the_run_with_step_and_output() {
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Simple).unwrap();
    let input = cl.input("noise_y1_grs").unwrap();
    let mut source = |step: u64, w: &mut DMatrix<f64>| {
        if step == 7 {
            w[(input, 0)] = f64::NAN;
        }
    };
    let mut stepper = Stepper::new(&cl, &["y1_grs"], 1).unwrap();
    let err = stepper
        .run(20, &mut source, &mut Recorder::default())
        .unwrap_err();
    assert_eq!(
        err,
        DynamicsError::NonFinite {
            step: 7,
            output: "y1_grs".into()
        }
    );
}

#[test]
fn noise_inputs_are_the_scenario_noise_channels_in_order() {
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    let inputs: Vec<&str> = cl
        .inputs
        .iter()
        .filter_map(|n| n.strip_prefix("noise_"))
        .collect();
    let channels: Vec<&str> = s
        .noise()
        .channels(false)
        .into_iter()
        .map(|c| c.name())
        .collect();
    assert_eq!(inputs, channels);
}

#[test]
fn opening_angle_residual_in_time_domain_matches_the_frequency_response() {
    // E8 checked once in the time domain: the 60-deg optimal scheme on a
    // 61-deg plant, against the simple scheme on the same plant, F_y1's
    // response to E1's Y force sine.
    let s = Scenario::nominal();
    let design = s.geometry().clone();
    let plant = design.with_opening_angle_deg(61.0).unwrap();
    let f = 0.02;
    let response = |kind: SchemeKind| {
        let scheme = dfacs_geometry::Scheme::build(kind, &design);
        let cl = ClosedLoop::with_scheme(&s, &scheme, &plant).unwrap();
        let rec = run_sines(&cl, &["inj_F_Y"], &[f], 1e-6, &["F_y1"], 200_000);
        let y = rec.series(0, 0);
        let measured = sine_fit(&y[y.len() - 50_000..], f, cl.dt_s).norm();
        let h = cl.frequency_response(
            &[cl.input("inj_F_Y").unwrap()],
            &[cl.output("F_y1").unwrap()],
            f,
        );
        (measured, h[(0, 0)].norm() * 1e-6)
    };
    let (opt_t, opt_f) = response(SchemeKind::Optimal);
    let (sim_t, sim_f) = response(SchemeKind::Simple);
    let (residual_t, residual_f) = (opt_t / sim_t, opt_f / sim_f);
    println!("F_y1 residual at 61 deg: time domain {residual_t:.6e}, frequency response {residual_f:.6e}");
    assert!(
        residual_f > 1e-4,
        "a 1 deg error must leave a residual: {residual_f}"
    );
    assert!(
        (residual_t / residual_f - 1.0).abs() < 1e-6,
        "time domain {residual_t} vs frequency response {residual_f}"
    );
}

/// A loop remembers what it was built from: the plant's geometry and the
/// geometry its scheme was designed for (E8 runs a 60-deg scheme on a
/// 61-deg plant), so no caller has to carry them beside it.
#[test]
fn a_loop_keeps_its_plant_and_design_geometry() {
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    assert_eq!(cl.plant_geometry, *s.geometry());
    assert_eq!(cl.design_geometry, *s.geometry());
    let plant = s.geometry().with_opening_angle_deg(61.0).unwrap();
    let scheme = dfacs_geometry::Scheme::build(SchemeKind::Optimal, s.geometry());
    let cl = ClosedLoop::with_scheme(&s, &scheme, &plant).unwrap();
    assert!((cl.plant_geometry.opening_angle_deg() - 61.0).abs() < 1e-12);
    assert!((cl.design_geometry.opening_angle_deg() - 60.0).abs() < 1e-12);
    // The same loop from a true plant scenario and a model scenario (the
    // edit path E8 takes), bit for bit.
    let at = |deg: f64| {
        s.with_overrides(&[dfacs_scenario::Override::new(
            "geometry.opening_angle_deg",
            deg,
        )])
        .unwrap()
    };
    let (true_plant, model) = (at(61.0), at(60.0));
    let from_model = ClosedLoop::with_model(&true_plant, &model, SchemeKind::Optimal).unwrap();
    assert_eq!((&from_model.a, &from_model.b), (&cl.a, &cl.b));
    assert_eq!((&from_model.c, &from_model.d), (&cl.c, &cl.d));
    assert_eq!(from_model.design_geometry, *model.geometry());
    // A plant that is its own model is the loop built for its geometry.
    let own = ClosedLoop::with_model(&true_plant, &true_plant, SchemeKind::Optimal).unwrap();
    assert_eq!(
        own.a,
        ClosedLoop::new(&true_plant, SchemeKind::Optimal).unwrap().a
    );
    assert_ne!(own.a, cl.a, "the rebuilt scheme differs");
}

/// A sink that fails stops the run at that step, with the step named and
/// the sink's message kept; the steps before it were delivered.
#[test]
fn a_failing_sink_stops_the_run_at_its_step() {
    struct FailAt(u64, Vec<u64>);
    impl dfacs_dynamics::OutputSink for FailAt {
        fn accept(
            &mut self,
            step: u64,
            _y: &DMatrix<f64>,
        ) -> Result<(), dfacs_dynamics::SinkError> {
            if step == self.0 {
                return Err(dfacs_dynamics::SinkError::new("disk full"));
            }
            self.1.push(step);
            Ok(())
        }
    }
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Simple).unwrap();
    let mut source = |_: u64, _: &mut DMatrix<f64>| {};
    for dense in [false, true] {
        let mut sink = FailAt(7, Vec::new());
        let e = if dense {
            dfacs_dynamics::DenseStepper::new(&cl, &["F_y1"], 1)
                .unwrap()
                .run(20, &mut source, &mut sink)
                .unwrap_err()
        } else {
            Stepper::new(&cl, &["F_y1"], 1)
                .unwrap()
                .run(20, &mut source, &mut sink)
                .unwrap_err()
        };
        assert_eq!(
            e,
            DynamicsError::Sink {
                step: 7,
                message: "disk full".into()
            }
        );
        assert_eq!(e.to_string(), "step 7: disk full");
        assert_eq!(sink.1, (0..7).collect::<Vec<u64>>());
    }
}

/// `C (z I - A)^-1 B + D` by an independent route (nalgebra's complex LU of
/// `z I - A` solved against every column of `B`), the 2-norm condition
/// number of `z I - A` and the state responses `X = (z I - A)^-1 B`.
fn reference_response(
    cl: &ClosedLoop,
    freq_hz: f64,
) -> (DMatrix<Complex<f64>>, f64, DMatrix<Complex<f64>>) {
    let n = cl.a.nrows();
    let z = Complex::from_polar(1.0, 2.0 * PI * freq_hz * cl.dt_s);
    let m = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(if i == j { 1.0 } else { 0.0 }, 0.0) * z - Complex::new(cl.a[(i, j)], 0.0)
    });
    let sv = m.clone().singular_values();
    let cond = sv.max() / sv.min();
    let x = m
        .lu()
        .solve(&cl.b.map(|v| Complex::new(v, 0.0)))
        .expect("zI - A is invertible on the unit circle of a stable loop");
    let h = cl.c.map(|v| Complex::new(v, 0.0)) * &x + cl.d.map(|v| Complex::new(v, 0.0));
    (h, cond, x)
}

#[test]
fn response_map_matches_a_direct_solve_from_either_side() {
    // ResponseMap solves from the inputs when there are fewer of them and
    // through the transposed system from the outputs otherwise: the full
    // map (80 inputs < 90 outputs) takes the first route, one output at a
    // time the second. Both must agree with an independent direct solve
    // within the forward-error bound of a backward-stable solve, a few
    // rounding units times cond(z I - A) |c_o| |x_j| (the condition number
    // is 1e10 at 0.1 mHz, integrators near z = 1, and 5 at Nyquist), and
    // within 1e-12 |c_o| |x_j| (4500 rounding units; the bound that binds
    // below 0.1 Hz, where the normwise one is far from sharp), and
    // keep the optimal scheme's isolation zeros at rounding level. (On the
    // worst entry at 0.1 mHz, a 50-digit solve puts ResponseMap 7e-5 and
    // nalgebra's LU 1e-3 from the exact response.)
    let mut worst = Vec::new();
    for kind in [SchemeKind::Simple, SchemeKind::Optimal] {
        let cl = ClosedLoop::new(&Scenario::nominal(), kind).unwrap();
        let inputs: Vec<usize> = (0..cl.inputs.len()).collect();
        let outputs: Vec<usize> = (0..cl.outputs.len()).collect();
        let all = dfacs_dynamics::ResponseMap::new(&cl, &inputs, &outputs);
        let rows: Vec<_> = outputs
            .iter()
            .map(|&o| dfacs_dynamics::ResponseMap::new(&cl, &inputs, &[o]))
            .collect();
        for freq_hz in [1e-4, 1e-3, 1e-2, 2e-2, 0.1, 1.0, 4.9] {
            let (reference, cond, x) = reference_response(&cl, freq_hz);
            let h_all = all.at(freq_hz);
            let mut worst_ratio: f64 = 0.0;
            for (o, row_map) in rows.iter().enumerate() {
                let h_row = row_map.at(freq_hz);
                let c_norm = cl.c.row(o).norm();
                for j in 0..inputs.len() {
                    let r = reference[(o, j)];
                    let scale = c_norm * x.column(j).norm();
                    let bound = (8.0 * f64::EPSILON * cond).min(1e-12) * scale
                        + 4.0 * f64::EPSILON * r.norm();
                    for (route, h) in [("inputs", h_all[(o, j)]), ("outputs", h_row[(0, j)])] {
                        worst_ratio = worst_ratio.max((h - r).norm() / bound.max(1e-300));
                        assert!(
                            (h - r).norm() <= bound,
                            "{kind:?} {} -> {} at {freq_hz} Hz from the {route}: {h} against {r} \
                             (condition number {cond:.1e}, bound {bound:.1e})",
                            cl.inputs[j],
                            cl.outputs[o]
                        );
                    }
                }
            }
            worst.push(format!(
                "{kind:?} {freq_hz} Hz: cond {cond:.1e}, worst error / bound {worst_ratio:.1e}"
            ));
            if kind == SchemeKind::Optimal && freq_hz <= 0.1 {
                let (inj, fy1) = (cl.input("inj_F_X").unwrap(), cl.output("F_y1").unwrap());
                for h in [h_all[(fy1, inj)], rows[fy1].at(freq_hz)[(0, inj)]] {
                    assert!(h.norm() < 1e-15, "isolation at {freq_hz} Hz: {h}");
                }
            }
        }
    }
    println!("{}", worst.join("\n"));
}

#[test]
fn responses_in_parallel_are_each_frequency_alone() {
    // `at_each` on pools of one and three threads, every frequency's bits
    // against `at` (the budget's and the regime map's bytes do not depend
    // on --threads).
    let cl = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Optimal).unwrap();
    let sources: Vec<usize> = (0..cl.inputs.len())
        .filter(|&i| cl.inputs[i].starts_with("noise_"))
        .collect();
    let outputs = [cl.output("F_y1").unwrap(), cl.output("tm1_acc_x").unwrap()];
    let map = dfacs_dynamics::ResponseMap::new(&cl, &sources, &outputs);
    let freqs: Vec<f64> = (0..37).map(|k| 1e-5 * 1.35f64.powi(k)).collect();
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let each = pool.install(|| map.at_each(&freqs));
        assert_eq!(each.len(), freqs.len());
        for (h, &f) in each.iter().zip(&freqs) {
            let alone = map.at(f);
            assert!(
                h.iter()
                    .zip(alone.iter())
                    .all(|(a, b)| a.re.to_bits() == b.re.to_bits()
                        && a.im.to_bits() == b.im.to_bits()),
                "{threads} threads, {f} Hz"
            );
        }
    }
}

#[test]
fn every_output_has_its_si_unit() {
    let cl = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Optimal).unwrap();
    for name in &cl.outputs {
        assert!(
            dfacs_dynamics::output_unit(name).is_some(),
            "{name} has no unit"
        );
    }
    for (name, unit) in [
        ("x1_ifo", "m"),
        ("phi2_ifo", "rad"),
        ("theta2_grs", "rad"),
        ("H_ldws", "rad"),
        ("ctrl_F_y1", "m"),
        ("ctrl_N_X", "rad"),
        ("F_X", "N"),
        ("F_y1", "N"),
        ("N_z2", "N m"),
        ("act_N_y2", "N m"),
        ("tm2_eta", "rad"),
        ("tm1_z", "m"),
        ("sc_Phi", "rad"),
        ("tm1_acc_y", "m/s^2"),
        ("xtalk_F_x2", "N"),
    ] {
        assert_eq!(dfacs_dynamics::output_unit(name), Some(unit), "{name}");
    }
    for name in ["F_q1", "x3_ifo", "tm1_acc_z", "ctrl_", "noise_x1_ifo", ""] {
        assert_eq!(dfacs_dynamics::output_unit(name), None, "{name}");
    }
}

#[test]
fn every_loop_output_is_typed_in_the_loop_order() {
    let s = Scenario::nominal();
    for kind in [SchemeKind::Simple, SchemeKind::Optimal] {
        let cl = ClosedLoop::new(&s, kind).unwrap();
        let typed: Vec<String> = dfacs_dynamics::LoopOutput::all()
            .into_iter()
            .map(|o| o.label())
            .collect();
        assert_eq!(typed, cl.outputs, "{kind:?}");
        for (i, o) in dfacs_dynamics::LoopOutput::all().into_iter().enumerate() {
            assert_eq!(cl.output_of(o), i);
            assert_eq!(o.label().parse::<dfacs_dynamics::LoopOutput>().unwrap(), o);
            assert!(["m", "rad", "N", "N m", "m/s^2"].contains(&o.unit()), "{o}");
        }
    }
}
