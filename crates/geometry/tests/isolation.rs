//! Properties that hold for every opening angle and housing position: the
//! optimal scheme's suspension rows are blind to any rigid S/C motion, the
//! no-lever variant only to translations, the simple scheme to neither; the
//! estimator cancels S/C motion and reduces to the paper's coefficients at
//! 60 deg; a scheme built for 60 deg leaks a small residual on a 61-deg plant.

use dfacs_geometry::{
    isolation_residuals, AccelerationEstimator, Command, Geometry, Scheme, SchemeKind, Sensitivity,
    SensorChannel as S, TestMass,
};
use nalgebra::{SMatrix, Vector3};
use proptest::prelude::*;

/// Response of `row` to each column of `map`, and the rounding scale of each
/// (sum of the magnitudes of the terms that should cancel).
fn response(row: &SMatrix<f64, 1, 21>, map: &SMatrix<f64, 21, 3>) -> [(f64, f64); 3] {
    std::array::from_fn(|c| {
        let value: f64 = (0..21).map(|i| row[i] * map[(i, c)]).sum();
        let scale: f64 = (0..21).map(|i| (row[i] * map[(i, c)]).abs()).sum();
        (value, scale)
    })
}

/// Zero response to rounding: |sum| <= 1e-12 of the sum of magnitudes.
fn blind(row: &SMatrix<f64, 1, 21>, map: &SMatrix<f64, 21, 3>) -> bool {
    response(row, map)
        .iter()
        .all(|&(v, scale)| v.abs() <= 1e-12 * scale.max(f64::MIN_POSITIVE))
}

/// A response of at least 1e-3 per unit motion on some axis.
fn responds(row: &SMatrix<f64, 1, 21>, map: &SMatrix<f64, 21, 3>) -> bool {
    response(row, map).iter().any(|&(v, _)| v.abs() > 1e-3)
}

fn geometry() -> impl Strategy<Value = Geometry> {
    (
        55.0f64..65.0,
        prop::array::uniform3(-0.8f64..0.8),
        prop::array::uniform3(-0.8f64..0.8),
    )
        .prop_filter_map("lever components too small", |(angle, h1, h2)| {
            let (h1, h2) = (Vector3::from(h1), Vector3::from(h2));
            // Keep every lever component large enough for the lever terms to matter.
            let lever = h2 - h1;
            (lever.iter().all(|v| v.abs() > 0.05))
                .then(|| Geometry::new(angle.to_radians(), h1, h2).unwrap())
        })
}

/// Distance of `cmd`'s housing from the line through the S/C centre of
/// mass along the TM axis the (force) command acts on: `|r x e|`.
fn housing_off_axis_m(g: &Geometry, cmd: Command) -> f64 {
    let (tm, axis) = cmd.tm_axis().expect("a suspension command");
    let e = g.housing_axes(tm)[axis.index()];
    g.housing_from_com_m(tm).cross(&e).norm()
}

const SUSPENSION_ROWS: [Command; 10] = [
    Command::Fy1,
    Command::Fz1,
    Command::Nx1,
    Command::Ny1,
    Command::Nz1,
    Command::Fy2,
    Command::Fz2,
    Command::Nx2,
    Command::Ny2,
    Command::Nz2,
];

fn row_of(scheme: &Scheme, cmd: Command) -> SMatrix<f64, 1, 21> {
    scheme.matrix().row(cmd.index()).into_owned()
}

#[test]
fn simple_force_row_is_blind_to_rotation_on_its_axis() {
    // Housing 1 on TM1's own y axis (the geometry proptest once shrank
    // to): the simple scheme's F_y1, the y1 GRS reading, cannot see any S/C
    // rotation, while it still sees translation; off the axis it does.
    let angle = 57.0f64.to_radians();
    let probe = Geometry::new(
        angle,
        Vector3::new(0.3, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 0.77),
    )
    .unwrap();
    let e_y1 = probe.housing_axes(TestMass::One)[1];
    for (h1, blind_expected) in [
        (0.6 * e_y1, true),
        (0.6 * e_y1 + Vector3::new(0.0, 0.0, 0.1), false),
    ] {
        let g = Geometry::new(angle, h1, Vector3::new(0.0, 0.0, 0.77)).unwrap();
        let s = Sensitivity::matched(&g);
        let row = row_of(&Scheme::build(SchemeKind::Simple, &g), Command::Fy1);
        assert!(responds(&row, &s.sc_translation));
        // On the axis r x e is zero but for the rounding of its terms
        // (|r| = 0.6 m): 1e-15 m per rad; off it by 0.1 m, about 0.1.
        let worst = response(&row, &s.sc_rotation)
            .iter()
            .fold(0.0f64, |m, &(v, _)| m.max(v.abs()));
        if blind_expected {
            assert!(worst < 1e-15, "h1 = {h1:?}: {worst:e}");
        } else {
            assert!(responds(&row, &s.sc_rotation), "h1 = {h1:?}: {worst:e}");
        }
        assert_eq!(housing_off_axis_m(&g, Command::Fy1) < 1e-12, blind_expected);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn optimal_suspension_is_blind_to_sc_motion(g in geometry()) {
        let s = Sensitivity::matched(&g);
        let scheme = Scheme::build(SchemeKind::Optimal, &g);
        for cmd in SUSPENSION_ROWS {
            let row = row_of(&scheme, cmd);
            prop_assert!(blind(&row, &s.sc_translation), "{} sees translation: {:?}", cmd, response(&row, &s.sc_translation));
            prop_assert!(blind(&row, &s.sc_rotation), "{} sees rotation: {:?}", cmd, response(&row, &s.sc_rotation));
        }
        // Guidance still reaches the suspension: the TMs must follow the S/C.
        for cmd in [Command::Fy1, Command::Nx1, Command::Nz2] {
            prop_assert!(responds(&row_of(&scheme, cmd), &s.guidance), "{} ignores guidance", cmd);
        }
    }

    #[test]
    fn no_lever_is_blind_to_translation_only(g in geometry()) {
        let s = Sensitivity::matched(&g);
        let scheme = Scheme::build(SchemeKind::OptimalNoLever, &g);
        for cmd in SUSPENSION_ROWS {
            prop_assert!(blind(&row_of(&scheme, cmd), &s.sc_translation), "{}", cmd);
        }
        // With every lever component nonzero, the translational rows see S/C rotation.
        for cmd in [Command::Fy1, Command::Fy2, Command::Fz1, Command::Fz2] {
            prop_assert!(!blind(&row_of(&scheme, cmd), &s.sc_rotation), "{} unexpectedly blind to rotation", cmd);
        }
    }

    #[test]
    fn simple_sees_both(g in geometry()) {
        let s = Sensitivity::matched(&g);
        let scheme = Scheme::build(SchemeKind::Simple, &g);
        for cmd in [Command::Fy1, Command::Fy2, Command::Fz2] {
            prop_assert!(responds(&row_of(&scheme, cmd), &s.sc_translation), "{}", cmd);
            // A rotation moves the housing by theta x r: the TM's own axis e
            // sees (r x e) . theta, nothing when the housing sits on that
            // axis (see `simple_force_row_is_blind_to_rotation_on_its_axis`).
            if housing_off_axis_m(&g, cmd) > 0.05 {
                prop_assert!(responds(&row_of(&scheme, cmd), &s.sc_rotation), "{}", cmd);
            }
        }
        for cmd in [Command::Nx1, Command::Ny1, Command::Nz1, Command::Nx2, Command::Ny2, Command::Nz2] {
            prop_assert!(responds(&row_of(&scheme, cmd), &s.sc_rotation), "{}", cmd);
        }
    }

    #[test]
    fn suspension_rows_have_unit_weight_on_their_own_channel(g in geometry()) {
        for kind in SchemeKind::ALL {
            let scheme = Scheme::build(kind, &g);
            for cmd in SUSPENSION_ROWS {
                let (tm, axis) = cmd.tm_axis().unwrap();
                if kind == SchemeKind::Simple && cmd == Command::Fz1 {
                    // z1 is a drag-free coordinate in the simple scheme: its row is empty.
                    prop_assert!(scheme.row(cmd).iter().all(|&v| v == 0.0));
                    continue;
                }
                prop_assert_eq!(scheme.coefficient(cmd, S::preferred(tm, axis)), 1.0, "{} {}", kind, cmd);
            }
            for cmd in [Command::Fx1, Command::Fx2] {
                prop_assert!(scheme.row(cmd).iter().all(|&v| v == 0.0), "x is free-falling");
            }
        }
    }

    #[test]
    fn estimator_cancels_sc_motion_at_any_angle(g in geometry(), noise in (0.5f64..3.0, 0.5f64..3.0)) {
        let s = Sensitivity::matched(&g);
        for tm in TestMass::BOTH {
            let est = AccelerationEstimator::build(tm, &g, [noise.0, noise.1]).unwrap();
            let row = est.channel_weights.transpose();
            prop_assert!(blind(&row, &s.sc_translation), "{:?} translation", tm);
            prop_assert!(blind(&row, &s.sc_rotation), "{:?} rotation", tm);
            // It keeps its own TM's acceleration along its x axis with unit weight.
            let own = if tm == TestMass::One { S::X1Ifo } else { S::X2Ifo };
            prop_assert_eq!(est.channel_weight(own), 1.0);
        }
    }
}

fn nominal_like() -> Geometry {
    Geometry::new(
        60f64.to_radians(),
        Vector3::new(0.433, 0.250, 0.012),
        Vector3::new(0.441, -0.250, -0.006),
    )
    .unwrap()
}

#[test]
fn estimator_reduces_to_paper_coefficients_at_60_deg() {
    let g = nominal_like();
    let d = g.lever_m();
    let r3 = 3f64.sqrt();
    let tm1 = AccelerationEstimator::build(TestMass::One, &g, [1.8e-9, 1.8e-9]).unwrap();
    let tm2 = AccelerationEstimator::build(TestMass::Two, &g, [1.8e-9, 1.8e-9]).unwrap();
    let expect = |e: &AccelerationEstimator, ch: S, v: f64| {
        let got = e.channel_weight(ch);
        assert!((got - v).abs() < 1e-12, "{:?} {ch}: {got} vs {v}", e.tm);
    };
    // TM1: x1 - 4/5 x2 - sqrt(3)/5 y1 - 2 sqrt(3)/5 y2, plus the lever-arm terms of the estimator.
    expect(&tm1, S::X1Ifo, 1.0);
    expect(&tm1, S::X2Ifo, -0.8);
    expect(&tm1, S::Y1Grs, -r3 / 5.0);
    expect(&tm1, S::Y2Grs, -2.0 * r3 / 5.0);
    expect(&tm1, S::ThetaLdws, d.z / 5.0);
    expect(&tm1, S::HLdws, -3.0 * r3 / 5.0 * d.z);
    expect(&tm1, S::PhiLdws, -d.x / 5.0 + 3.0 * r3 / 5.0 * d.y);
    assert!((tm1.command_weight(Command::Fy1) - r3 / 5.0).abs() < 1e-12);
    assert!((tm1.command_weight(Command::Fy2) - 2.0 * r3 / 5.0).abs() < 1e-12);
    // TM2: x2 - 4/5 x1 + 2 sqrt(3)/5 y1 + sqrt(3)/5 y2 (the paper's "x2 - 4/5 x2" is a typo).
    expect(&tm2, S::X2Ifo, 1.0);
    expect(&tm2, S::X1Ifo, -0.8);
    expect(&tm2, S::Y1Grs, 2.0 * r3 / 5.0);
    expect(&tm2, S::Y2Grs, r3 / 5.0);
    expect(&tm2, S::ThetaLdws, d.z / 5.0);
    expect(&tm2, S::HLdws, 3.0 * r3 / 5.0 * d.z);
    expect(&tm2, S::PhiLdws, -d.x / 5.0 - 3.0 * r3 / 5.0 * d.y);
    assert!((tm2.command_weight(Command::Fy1) + 2.0 * r3 / 5.0).abs() < 1e-12);
    assert!((tm2.command_weight(Command::Fy2) + r3 / 5.0).abs() < 1e-12);
    // Every other weight is zero.
    let used = [
        S::X1Ifo,
        S::X2Ifo,
        S::Y1Grs,
        S::Y2Grs,
        S::ThetaLdws,
        S::HLdws,
        S::PhiLdws,
    ];
    for ch in S::ALL.into_iter().filter(|c| !used.contains(c)) {
        assert_eq!(tm1.channel_weight(ch), 0.0, "{ch}");
        assert_eq!(tm2.channel_weight(ch), 0.0, "{ch}");
    }
}

/// Worst residual of a scheme's suspension rows over translation and rotation.
fn worst_residual(scheme: &Scheme, plant: &Geometry) -> f64 {
    isolation_residuals(scheme, plant)
        .into_iter()
        .flat_map(|r| [r.translation, r.rotation])
        .flatten()
        .fold(0.0, f64::max)
}

#[test]
fn sixty_degree_scheme_on_sixty_one_degree_plant_leaves_percent_residual() {
    let design = nominal_like();
    let scheme = Scheme::build(SchemeKind::Optimal, &design);
    let plant = design.with_opening_angle_rad(61f64.to_radians()).unwrap();
    let residual = worst_residual(&scheme, &plant);
    for r in isolation_residuals(&scheme, &plant) {
        println!(
            "60-on-61 {:>5}: translation {:?} rotation {:?}",
            r.command.label(),
            r.translation,
            r.rotation
        );
    }
    println!("60-on-61 worst residual: {residual:.5}");
    assert!(
        (0.005..0.03).contains(&residual),
        "worst residual {residual}"
    );
    // Rebuilt for the true angle it is exact again.
    let exact = Scheme::build(SchemeKind::Optimal, &plant);
    assert!(worst_residual(&exact, &plant) < 1e-12);
    // And the residual is linear in the angle error near 60 deg.
    let at = |deg: f64| {
        worst_residual(
            &scheme,
            &design.with_opening_angle_rad(deg.to_radians()).unwrap(),
        )
    };
    let (half, one) = (at(60.5), at(61.0));
    assert!(
        (one / half - 2.0).abs() < 0.05,
        "0.5 deg: {half}, 1 deg: {one}"
    );
}
