//! The structured (compiled sparse-chain) stepper against the dense one:
//! the factor chain composes to the dense matrices, the two engines agree
//! to rounding over 10^4 noise-driven steps, and a batch of eight
//! realisations is bit-for-bit eight single runs.

use dfacs_dynamics::{ClosedLoop, DenseStepper, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::{Override, Scenario};
use nalgebra::DMatrix;

const OUTPUTS: [&str; 8] = [
    "x1_ifo",
    "F_y1",
    "N_z2",
    "tm1_acc_x",
    "sc_Theta",
    "ctrl_F_X",
    "act_N_Z",
    "xtalk_F_x1",
];

/// Keeps every output matrix.
#[derive(Default)]
struct Keep(Vec<DMatrix<f64>>);

impl OutputSink for Keep {
    fn accept(&mut self, _step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        self.0.push(y.clone());
        Ok(())
    }
}

/// Asserts that column `r` of every step of `batch` is, bit for bit,
/// column 0 of `alone` (the same number of steps); `what` names the
/// realisation.
fn assert_column_is_alone(batch: &Keep, r: usize, alone: &Keep, what: &str) {
    assert_eq!(batch.0.len(), alone.0.len(), "{what}: steps");
    for (k, (x, y)) in batch.0.iter().zip(&alone.0).enumerate() {
        for (i, name) in OUTPUTS.iter().enumerate() {
            assert_eq!(
                x[(i, r)].to_bits(),
                y[(i, 0)].to_bits(),
                "{what}, step {k}, {name}"
            );
        }
    }
}

/// Asserts that column `r` of the state `batch` is, bit for bit, the
/// one-realisation state `alone`.
fn assert_state_column_is_alone(batch: &DMatrix<f64>, r: usize, alone: &DMatrix<f64>) {
    for i in 0..alone.nrows() {
        assert_eq!(
            batch[(i, r)].to_bits(),
            alone[(i, 0)].to_bits(),
            "state {i}"
        );
    }
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(f64::MIN_POSITIVE)
}

#[test]
fn factor_chain_composes_to_the_dense_matrices() {
    let s = Scenario::nominal();
    for kind in SchemeKind::ALL {
        for delay in [false, true] {
            let s = s
                .with_overrides(&[Override::new(
                    "control.computation_delay_samples",
                    i64::from(delay),
                )])
                .unwrap();
            let cl = ClosedLoop::new(&s, kind).unwrap();
            let (a, b, c, d) = cl.structure.as_ref().unwrap().compose();
            for (name, x, y) in [
                ("a", &a, &cl.a),
                ("b", &b, &cl.b),
                ("c", &c, &cl.c),
                ("d", &d, &cl.d),
            ] {
                let e = rel(x, y);
                assert!(e < 1e-13, "{kind} delay {delay}: {name} differs by {e:.2e}");
                // Row by row too, so small rows are checked at their own scale.
                for i in 0..y.nrows() {
                    let (rx, ry) = (x.row(i).into_owned(), y.row(i).into_owned());
                    if ry.amax() > 0.0 {
                        let e = (&rx - &ry).amax() / ry.amax();
                        assert!(e < 1e-12, "{kind} delay {delay}: {name} row {i}: {e:.2e}");
                    } else {
                        assert_eq!(rx.amax(), 0.0, "{kind}: {name} row {i} should be zero");
                    }
                }
            }
        }
    }
}

/// Relative state difference `|x_a - x_b| / |x_b|` per realisation, worst.
fn state_difference(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (0..b.ncols())
        .map(|j| (a.column(j) - b.column(j)).norm() / b.column(j).norm())
        .fold(0.0, f64::max)
}

/// The structured engine against the dense one over 10^4 noise-driven
/// steps. The loop itself amplifies rounding (slow integrators, state
/// components spanning many decades): two *dense* runs whose matrices
/// differ only by the rounding of how they were multiplied out (the
/// assembled `a, b, c, d` against the composed factor chain) drift apart
/// to ~2e-11 of the state norm over 10^4 steps. The structured engine is
/// held to ten times that floor, measured in the same run, and to 1e-9;
/// at 10^3 steps, before the drift builds up, to 1e-12.
#[test]
fn structured_matches_dense_over_ten_thousand_noisy_steps() {
    let s = Scenario::nominal();
    for kind in [SchemeKind::Optimal, SchemeKind::Simple] {
        let cl = ClosedLoop::new(&s, kind).unwrap();
        let mut composed = cl.clone();
        let (a, b, c, d) = cl.structure.as_ref().unwrap().compose();
        (composed.a, composed.b, composed.c, composed.d) = (a, b, c, d);
        let r = 2;
        let mut structured = Stepper::new(&cl, &OUTPUTS, r).unwrap();
        let mut dense = DenseStepper::new(&cl, &OUTPUTS, r).unwrap();
        let mut dense_composed = DenseStepper::new(&composed, &OUTPUTS, r).unwrap();
        let drive = || {
            let mut d = ScenarioDrive::new(&cl, &s, 5, 0, r, true).unwrap();
            d.add_sine(&cl, "inj_F_X", 1e-6, 0.01).unwrap();
            d
        };
        let (mut drive_s, mut drive_d, mut drive_c) = (drive(), drive(), drive());
        let (mut worst, mut floor) = (0.0_f64, 0.0_f64);
        for block in 0..10 {
            let (mut ys, mut yd) = (Keep::default(), Keep::default());
            structured.run(1000, &mut drive_s, &mut ys).unwrap();
            dense.run(1000, &mut drive_d, &mut yd).unwrap();
            dense_composed
                .run(1000, &mut drive_c, &mut Keep::default())
                .unwrap();
            let e = state_difference(structured.state(), dense.state());
            if block == 0 {
                assert!(e <= 1e-12, "{kind}: {e:.2e} after 1000 steps");
            }
            worst = worst.max(e);
            floor = floor.max(state_difference(dense_composed.state(), dense.state()));
            // Outputs agree at their own scale too (1e-7: the optimal
            // suspension commands are small differences of large terms).
            for (a, b) in ys.0.iter().zip(&yd.0) {
                for (i, name) in OUTPUTS.iter().enumerate() {
                    let scale = b.row(i).amax();
                    let e = (a.row(i) - b.row(i)).amax();
                    assert!(e <= 1e-7 * scale, "{kind} {name}: {e:.2e} of {scale:.2e}");
                }
            }
        }
        println!(
            "{kind}: structured vs dense {worst:.2e}, dense vs dense (composed matrices) {floor:.2e}"
        );
        assert!(
            worst <= 1e-9 && worst <= 10.0 * floor.max(1e-13),
            "{kind}: {worst:.2e} (floor {floor:.2e})"
        );
    }
}

#[test]
fn batch_of_eight_with_noise_is_bit_for_bit_eight_single_runs() {
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    let (steps, batch) = (3000, 8);
    let mut drive = ScenarioDrive::new(&cl, &s, 9, 0, batch, true).unwrap();
    drive.add_sine(&cl, "guidance_H", 1e-7, 1e-3).unwrap();
    let mut all = Keep::default();
    let mut stepper = Stepper::new(&cl, &OUTPUTS, batch).unwrap();
    // Two runs, so the carried-over state is exercised too.
    stepper.run(steps / 2, &mut drive, &mut all).unwrap();
    stepper
        .run(steps - steps / 2, &mut drive, &mut all)
        .unwrap();
    for r in 0..batch {
        let mut one = ScenarioDrive::new(&cl, &s, 9, r as u64, 1, true).unwrap();
        one.add_sine(&cl, "guidance_H", 1e-7, 1e-3).unwrap();
        let mut single = Keep::default();
        Stepper::new(&cl, &OUTPUTS, 1)
            .unwrap()
            .run(steps, &mut one, &mut single)
            .unwrap();
        assert_column_is_alone(&all, r, &single, &format!("realisation {r}"));
    }
}

#[test]
fn a_batch_of_different_members_is_each_members_own_run() {
    // A campaign's batch: non-consecutive realisations, two noise levels
    // (the loop is the same), a sine on one column only. Each column is
    // bit for bit that realisation run alone with `ScenarioDrive::new`,
    // whether its channel shares lanes (four members of `a`) or not (`b`).
    let a = Scenario::nominal();
    let b = a
        .with_overrides(&[
            Override::new(
                "noise.grs.position_floor_m_per_sqrt_hz[1]",
                a.noise().grs[1].floor * 2.0,
            ),
            Override::new(
                "noise.thrust.force_floor_n_per_sqrt_hz[0]",
                a.noise().thrust_force[0].floor * 0.5,
            ),
        ])
        .unwrap();
    let cl = ClosedLoop::new(&a, SchemeKind::Optimal).unwrap();
    assert_eq!(ClosedLoop::new(&b, SchemeKind::Optimal).unwrap().a, cl.a);
    let members: Vec<(u64, &Scenario)> = vec![(5, &a), (2, &b), (9, &a), (3, &a), (4, &a)];
    let steps = 1500;
    let mut drive = ScenarioDrive::for_members(&cl, &members, 4, false, &mut |ch, fs, f_low| {
        dfacs_dynamics::generator(ch, fs, f_low)
    })
    .unwrap();
    drive.add_sine_to(&cl, 2, "inj_F_x1", 1e-12, 2e-3).unwrap();
    assert!(drive.add_sine_to(&cl, 5, "inj_F_x1", 1e-12, 2e-3).is_err());
    let mut all = Keep::default();
    Stepper::new(&cl, &OUTPUTS, members.len())
        .unwrap()
        .run(steps, &mut drive, &mut all)
        .unwrap();
    for (r, &(index, scenario)) in members.iter().enumerate() {
        // The same active inputs as the batch (a zero sine elsewhere): the
        // compiled program, so the rounding, depends on which inputs can
        // be nonzero.
        let mut one = ScenarioDrive::new(&cl, scenario, 4, index, 1, false).unwrap();
        let amplitude = if r == 2 { 1e-12 } else { 0.0 };
        one.add_sine(&cl, "inj_F_x1", amplitude, 2e-3).unwrap();
        let mut single = Keep::default();
        Stepper::new(&cl, &OUTPUTS, 1)
            .unwrap()
            .run(steps, &mut one, &mut single)
            .unwrap();
        assert_column_is_alone(
            &all,
            r,
            &single,
            &format!("member {r} (realisation {index})"),
        );
    }
}

#[test]
fn declared_inputs_drop_the_rest() {
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    let input = cl.input("inj_F_y1").unwrap();
    let other = cl.input("inj_F_X").unwrap();
    let mut source = |step: u64, w: &mut DMatrix<f64>| {
        w[(input, 0)] = 1e-9 * (0.01 * step as f64).sin();
        w[(other, 0)] = 1.0;
    };
    let mut only = Stepper::with_inputs(&cl, &OUTPUTS, &["inj_F_y1"], 1).unwrap();
    let mut ys = Keep::default();
    only.run(500, &mut source, &mut ys).unwrap();
    let mut clean = |step: u64, w: &mut DMatrix<f64>| {
        w[(input, 0)] = 1e-9 * (0.01 * step as f64).sin();
    };
    let mut all = Stepper::new(&cl, &OUTPUTS, 1).unwrap();
    let mut ya = Keep::default();
    all.run(500, &mut clean, &mut ya).unwrap();
    for (a, b) in ys.0.iter().zip(&ya.0) {
        assert!(rel(a, b) < 1e-12);
    }
    let p = only.program().unwrap();
    assert_eq!(p.active_inputs(), &[input]);
}

/// The nominal scenario with the opening angle, the drag-free bandwidth
/// and the S/C mass edited (a dispersed campaign's loop parameters).
fn dispersed(angle_deg: f64, bandwidth_hz: f64, mass_kg: f64) -> Scenario {
    use dfacs_scenario::Override;
    Scenario::nominal()
        .with_overrides(&[
            Override::new("geometry.opening_angle_deg", angle_deg).by("test"),
            Override::new("control.drag_free_bandwidth_hz", bandwidth_hz).by("test"),
            Override::new("spacecraft.mass_kg", mass_kg).by("test"),
        ])
        .unwrap()
}

#[test]
fn loops_of_one_structure_step_together_each_as_alone() {
    // Nine realisations (one block of 16 lanes, seven unused) on six
    // different loops, realisations 3, 5 and 8 sharing loops with others
    // by reference, so coefficient lanes are per realisation, not per loop.
    let params = [
        (59.1, 0.16, 1900.0),
        (60.2, 0.20, 2000.0),
        (60.9, 0.24, 2150.0),
        (59.6, 0.18, 2050.0),
        (60.4, 0.22, 1950.0),
        (59.9, 0.21, 2100.0),
    ];
    let scenarios: Vec<Scenario> = params
        .iter()
        .map(|&(a, bw, m)| dispersed(a, bw, m))
        .collect();
    for kind in [SchemeKind::Optimal, SchemeKind::Simple] {
        let loops: Vec<ClosedLoop> = scenarios
            .iter()
            .map(|s| ClosedLoop::new(s, kind).unwrap())
            .collect();
        let of_realization = [0, 1, 2, 0, 3, 1, 4, 5, 2];
        let batch: Vec<&ClosedLoop> = of_realization.iter().map(|&k| &loops[k]).collect();
        let members: Vec<(u64, &Scenario)> = of_realization
            .iter()
            .enumerate()
            .map(|(r, &k)| (r as u64 + 10, &scenarios[k]))
            .collect();
        let steps = 1200;
        let make_drive = |cl: &ClosedLoop, members: &[(u64, &Scenario)]| {
            let mut drive = ScenarioDrive::for_members(cl, members, 3, true, &mut |ch, fs, f| {
                dfacs_dynamics::generator(ch, fs, f)
            })
            .unwrap();
            for r in 0..members.len() {
                drive.add_sine_to(cl, r, "inj_F_Y", 1e-6, 3e-2).unwrap();
            }
            drive
        };
        let mut drive = make_drive(batch[0], &members);
        let mut stepper = Stepper::for_loops(&batch, &OUTPUTS).unwrap();
        let mut all = Keep::default();
        stepper.run(steps / 3, &mut drive, &mut all).unwrap();
        stepper
            .run(steps - steps / 3, &mut drive, &mut all)
            .unwrap();
        assert!(stepper.per_lane_coefficients(), "{kind}: the loops differ");
        let mut finals = Vec::new();
        for (r, &cl) in batch.iter().enumerate() {
            let mut one = make_drive(cl, &members[r..r + 1]);
            let mut single = Keep::default();
            let mut alone = Stepper::new(cl, &OUTPUTS, 1).unwrap();
            alone.run(steps, &mut one, &mut single).unwrap();
            assert!(!alone.per_lane_coefficients());
            let what = format!("{kind}: realisation {r} (loop {})", of_realization[r]);
            assert_column_is_alone(&all, r, &single, &what);
            assert_state_column_is_alone(stepper.state(), r, alone.state());
            finals.push(single.0.last().unwrap()[(1, 0)]);
        }
        // Same noise streams would not make realisations alike anyway, but
        // the loops do change the response: the S/C-force line in F_y1 of
        // two loops differs (a lane on another lane's coefficients would
        // have failed above).
        assert_ne!(finals[0].to_bits(), finals[1].to_bits());
    }
}

#[test]
fn loops_of_another_sparsity_step_in_their_own_group() {
    let s = Scenario::nominal();
    let nominal = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    // A computation delay adds states: refused.
    let delayed = s
        .with_overrides(&[Override::new("control.computation_delay_samples", 1)])
        .unwrap();
    let delayed = ClosedLoop::new(&delayed, SchemeKind::Optimal).unwrap();
    let err = Stepper::for_loops(&[&nominal, &delayed], &OUTPUTS)
        .err()
        .expect("another state count is refused");
    assert!(
        err.to_string().contains("realisation 1") && err.to_string().contains("states"),
        "{err}"
    );
    // Off the nominal angle, stiffness switched off, and exactly 60 deg
    // (where two terms of the nominal geometry vanish): three shapes.
    let off = dispersed(60.3, 0.2, 2000.0);
    let loose = off
        .with_overrides(&[Override::new("stiffness.enabled", !off.stiffness().enabled)])
        .unwrap();
    let scenarios = [off.clone(), loose, s.clone(), dispersed(59.4, 0.19, 2030.0)];
    let loops: Vec<ClosedLoop> = scenarios
        .iter()
        .map(|s| ClosedLoop::new(s, SchemeKind::Optimal).unwrap())
        .collect();
    let of_realization = [0, 1, 2, 3, 1, 0];
    let batch: Vec<&ClosedLoop> = of_realization.iter().map(|&k| &loops[k]).collect();
    let members: Vec<(u64, &Scenario)> = of_realization
        .iter()
        .enumerate()
        .map(|(r, &k)| (r as u64, &scenarios[k]))
        .collect();
    let generator = &mut |ch: &_, fs, f| dfacs_dynamics::generator(ch, fs, f);
    let mut drive = ScenarioDrive::for_members(batch[0], &members, 8, false, generator).unwrap();
    let mut stepper = Stepper::for_loops(&batch, &OUTPUTS).unwrap();
    let mut all = Keep::default();
    stepper.run(800, &mut drive, &mut all).unwrap();
    assert_eq!(
        stepper.shape_groups(),
        [&[0, 3, 5][..], &[1, 4][..], &[2][..]],
        "60.3 and 59.4 deg share a shape, stiffness off and 60 deg have their own"
    );
    assert!(stepper.per_lane_coefficients());
    for (r, &cl) in batch.iter().enumerate() {
        let mut one =
            ScenarioDrive::for_members(cl, &members[r..r + 1], 8, false, generator).unwrap();
        let mut single = Keep::default();
        Stepper::new(cl, &OUTPUTS, 1)
            .unwrap()
            .run(800, &mut one, &mut single)
            .unwrap();
        assert_column_is_alone(&all, r, &single, &format!("realisation {r}"));
    }
    // The same loop by reference is one loop: one group, no coefficient lanes.
    let mut same = Stepper::for_loops(&[&nominal, &nominal], &OUTPUTS).unwrap();
    let mut zero = |_: u64, _: &mut DMatrix<f64>| {};
    same.run(1, &mut zero, &mut Keep::default()).unwrap();
    assert!(!same.per_lane_coefficients());
    assert_eq!(same.shape_groups(), [&[0, 1][..]]);
}

#[test]
fn many_blocks_a_set_state_and_new_inputs_keep_each_lane_its_own_run() {
    // 37 realisations on three loops (two blocks of 32 lanes, the second
    // with five), three runs: the noise drive's inputs, then a state set
    // from outside, then a source driving every input (a recompilation
    // with other active inputs). Each column is its loop's own run of the
    // same sequence.
    let scenarios = [
        dispersed(59.3, 0.17, 1950.0),
        dispersed(60.6, 0.23, 2080.0),
        dispersed(60.1, 0.19, 2010.0),
    ];
    let loops: Vec<ClosedLoop> = scenarios
        .iter()
        .map(|s| ClosedLoop::new(s, SchemeKind::Optimal).unwrap())
        .collect();
    let r_count = 37;
    let of = |r: usize| (r * 7 + r / 5) % 3;
    let batch: Vec<&ClosedLoop> = (0..r_count).map(|r| &loops[of(r)]).collect();
    let members: Vec<(u64, &Scenario)> = (0..r_count)
        .map(|r| (r as u64, &scenarios[of(r)]))
        .collect();
    let generator = &mut |ch: &_, fs, f| dfacs_dynamics::generator(ch, fs, f);
    let push = batch[0].input("inj_F_x1").unwrap();
    let value = |step: u64, r: usize| 1e-9 * (0.013 * step as f64 + r as f64).sin();
    let shift = |x: &DMatrix<f64>, r: usize| x.map(|v| v * (1.0 + 1e-3 * r as f64));
    let (first, second) = (400, 300);

    let mut drive = ScenarioDrive::for_members(batch[0], &members, 6, false, generator).unwrap();
    let mut stepper = Stepper::for_loops(&batch, &OUTPUTS).unwrap();
    let mut all = Keep::default();
    stepper.run(first, &mut drive, &mut all).unwrap();
    let noise_inputs = stepper.program().unwrap().active_inputs().len();
    let moved = DMatrix::from_fn(stepper.state().nrows(), r_count, |i, r| {
        stepper.state()[(i, r)] * (1.0 + 1e-3 * r as f64)
    });
    stepper.set_state(&moved);
    let mut every = |step: u64, w: &mut DMatrix<f64>| {
        for r in 0..w.ncols() {
            w[(push, r)] = value(step, r);
        }
    };
    stepper.run(second, &mut every, &mut all).unwrap();
    // Recompiled for every input (the closure declares none).
    let active = stepper.program().unwrap().active_inputs().len();
    assert!(active == batch[0].inputs.len() && active > noise_inputs);
    assert_eq!(stepper.shape_groups().len(), 1);
    assert!(stepper.per_lane_coefficients());

    for (r, &cl) in batch.iter().enumerate() {
        let mut one =
            ScenarioDrive::for_members(cl, &members[r..r + 1], 6, false, generator).unwrap();
        let mut alone = Stepper::new(cl, &OUTPUTS, 1).unwrap();
        let mut single = Keep::default();
        alone.run(first, &mut one, &mut single).unwrap();
        let moved = shift(alone.state(), r);
        alone.set_state(&moved);
        let mut mine = |step: u64, w: &mut DMatrix<f64>| w[(push, 0)] = value(step, r);
        alone.run(second, &mut mine, &mut single).unwrap();
        assert_column_is_alone(&all, r, &single, &format!("realisation {r}"));
        assert_state_column_is_alone(stepper.state(), r, alone.state());
    }
}
