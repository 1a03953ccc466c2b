//! The paper's two scheme tables ("Coupling Matrix" for the optimal scheme,
//! "simple scheme" in its appendix), entry for entry at 60 deg with the
//! nominal scenario's lever vector.
//!
//! The expected matrices are transcribed from the paper here, in the test
//! only; the implementation derives them. One deliberate departure: the
//! tables put the unit weights of N_y and N_z in the GRS eta/phi columns
//! while the paper's equations (and table DFACS) read those angles from the
//! IFO; we follow the equations (see the dfacs-geometry crate docs).

use dfacs_geometry::{Command, Scheme, SchemeKind, SchemeMatrix, SensorChannel as S};
use dfacs_scenario::Scenario;

fn set(m: &mut SchemeMatrix, row: Command, entries: &[(S, f64)]) {
    for &(ch, v) in entries {
        m[(row.index(), ch.index())] = v;
    }
}

fn assert_matches(kind: SchemeKind, expected: &SchemeMatrix) {
    let scenario = Scenario::nominal();
    let got = Scheme::build(kind, scenario.geometry());
    for cmd in Command::ALL {
        for ch in S::ALL {
            let (g, e) = (
                got.coefficient(cmd, ch),
                expected[(cmd.index(), ch.index())],
            );
            assert!(
                (g - e).abs() <= 1e-12,
                "{kind} {cmd} / {ch}: derived {g}, paper {e}"
            );
        }
    }
}

#[test]
#[rustfmt::skip]
fn optimal_scheme_equals_the_coupling_matrix_table() {
    let lever = Scenario::nominal().geometry().lever_m();
    let (dx, dy, dz) = (lever.x, lever.y, lever.z);
    let r3 = 3f64.sqrt();
    let mut m = SchemeMatrix::zeros();
    use Command as C;
    set(&mut m, C::NX, &[(S::ThetaLdws, 1.0)]);
    set(&mut m, C::NY, &[(S::HLdws, 1.0)]);
    set(&mut m, C::NZ, &[(S::PhiLdws, 1.0)]);
    set(&mut m, C::FX, &[(S::X1Ifo, 1.0 / r3), (S::X2Ifo, 1.0 / r3)]);
    set(&mut m, C::FY, &[(S::X1Ifo, 1.0), (S::X2Ifo, -1.0)]);
    set(&mut m, C::FZ, &[(S::Z1Grs, 0.5), (S::Z2Grs, 0.5)]);
    set(&mut m, C::Fy1, &[
        (S::ThetaLdws, dz / r3), (S::HLdws, dz), (S::PhiLdws, -dx / r3 - dy),
        (S::X1Ifo, -1.0 / r3), (S::X2Ifo, 2.0 / r3), (S::Y1Grs, 1.0),
    ]);
    set(&mut m, C::Fz1, &[(S::ThetaLdws, -dy), (S::HLdws, dx), (S::Z1Grs, 1.0), (S::Z2Grs, -1.0)]);
    set(&mut m, C::Nx1, &[(S::ThetaLdws, r3 / 2.0), (S::HLdws, 0.5), (S::Theta1Grs, 1.0)]);
    set(&mut m, C::Ny1, &[(S::ThetaLdws, -0.5), (S::HLdws, r3 / 2.0), (S::Eta1Ifo, 1.0)]);
    set(&mut m, C::Nz1, &[(S::PhiLdws, 1.0), (S::Phi1Ifo, 1.0)]);
    set(&mut m, C::Fy2, &[
        (S::ThetaLdws, -dz / r3), (S::HLdws, dz), (S::PhiLdws, dx / r3 - dy),
        (S::X1Ifo, -2.0 / r3), (S::X2Ifo, 1.0 / r3), (S::Y2Grs, 1.0),
    ]);
    set(&mut m, C::Fz2, &[(S::ThetaLdws, dy), (S::HLdws, -dx), (S::Z1Grs, -1.0), (S::Z2Grs, 1.0)]);
    set(&mut m, C::Nx2, &[(S::ThetaLdws, r3 / 2.0), (S::HLdws, -0.5), (S::Theta2Grs, 1.0)]);
    set(&mut m, C::Ny2, &[(S::ThetaLdws, 0.5), (S::HLdws, r3 / 2.0), (S::Eta2Ifo, 1.0)]);
    set(&mut m, C::Nz2, &[(S::PhiLdws, 1.0), (S::Phi2Ifo, 1.0)]);
    assert_matches(SchemeKind::Optimal, &m);

    // optimal-no-lever: the same without the LDWS terms of the translational rows.
    for row in [C::Fy1, C::Fz1, C::Fy2, C::Fz2] {
        for ch in [S::ThetaLdws, S::HLdws, S::PhiLdws] {
            m[(row.index(), ch.index())] = 0.0;
        }
    }
    assert_matches(SchemeKind::OptimalNoLever, &m);
}

#[test]
#[rustfmt::skip]
fn simple_scheme_equals_the_appendix_table() {
    let mut m = SchemeMatrix::zeros();
    use Command as C;
    let pairs = [
        (C::NX, S::ThetaLdws), (C::NY, S::HLdws), (C::NZ, S::PhiLdws),
        (C::FX, S::X1Ifo), (C::FY, S::X2Ifo), (C::FZ, S::Z1Grs),
        (C::Fy1, S::Y1Grs), (C::Nx1, S::Theta1Grs), (C::Ny1, S::Eta1Ifo), (C::Nz1, S::Phi1Ifo),
        (C::Fy2, S::Y2Grs), (C::Fz2, S::Z2Grs), (C::Nx2, S::Theta2Grs), (C::Ny2, S::Eta2Ifo),
        (C::Nz2, S::Phi2Ifo),
    ];
    for (row, ch) in pairs {
        set(&mut m, row, &[(ch, 1.0)]);
    }
    assert_matches(SchemeKind::Simple, &m);
}
