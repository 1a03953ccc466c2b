//! The continuous-time plant: S/C and two TMs, linearised Newton-Euler, in
//! relative coordinates.
//!
//! State (30): positions `p = [r1, att1, r2, att2, alpha]` (TM k's
//! displacement and attitude in housing k, housing axes; S/C attitude
//! against B*, B axes) then their rates. The S/C translation `d` enters the
//! relative coordinates only through its acceleration and is eliminated, so
//! the common inertial drift of the three bodies is not a state.
//!
//! With `F_k`, `N_k` the force and torque the housing applies to TM k
//! (housing axes; suspension, stiffness, cross-talk, injections), `a_k` the
//! TM's stray acceleration (housing axes, no reaction on the S/C) and
//! `F_ext`, `N_ext` what acts on the S/C (thrust, its noise, disturbances;
//! B axes):
//!
//! ```text
//! d''     = (F_ext - sum_k R_k F_k) / M
//! alpha'' = I^-1 (N_ext - sum_k (r_Hk x R_k F_k + R_k N_k))
//! r_k''   = F_k / m + a_k - R_k^T d'' + R_k^T [r_Hk]x alpha''
//! att_k'' = J^-1 N_k - R_k^T alpha''
//! ```
//!
//! Gyroscopic and centrifugal terms are of second order in the small rates
//! (the S/C turns at about 2e-7 rad/s) and are neglected. Stiffness adds
//! `[F_k; N_k] += -diag(m, m, m, J) Omega_k [r_k; att_k]`; actuation
//! cross-talk adds to `F_k,x` the fraction `C_xj` of the actually applied
//! (commanded plus noise) suspension force or torque `j` (torques as the
//! scenario's `crosstalk.angular_convention` says). Each actuator applies
//! its gain (`[actuation]`) times what it is told, its command, its noise
//! and any injection on its channel (cross-talk follows the applied force);
//! the controller's model ([`Plant::b_ideal`]) has unit gains.

use dfacs_geometry::{skew, Command, Geometry, TestMass, N_COMMANDS};
use dfacs_scenario::Scenario;
use nalgebra::{DMatrix, Matrix3};

/// Number of position coordinates (and of rates).
pub const N_POSITIONS: usize = 15;
/// Number of plant states.
pub const N_PLANT_STATES: usize = 2 * N_POSITIONS;
/// Stray-acceleration inputs: x, y, z of TM1 then TM2 (housing axes).
pub const N_STRAY: usize = 6;

/// Offset of TM k's displacement in the position vector.
pub fn tm_offset(tm: TestMass) -> usize {
    6 * tm.index()
}

/// Offset of the S/C attitude in the position vector.
pub const SC_ATTITUDE_OFFSET: usize = 12;

/// Generalised forces, in this order: F_ext (3), N_ext (3), F_1, N_1, F_2, N_2
/// (3 each, housing axes), a_1, a_2 (3 each).
const N_GENERALISED: usize = 24;

/// Continuous-time plant matrices.
#[derive(Clone, Debug)]
pub struct Plant {
    /// State matrix (30 x 30).
    pub a: DMatrix<f64>,
    /// Input matrix of the actuated commands (30 x 18), cross-talk included.
    pub b_command: DMatrix<f64>,
    /// Input matrix of ideal forces and torques in the command layout
    /// (30 x 18), unit gains, cross-talk excluded: the controller's model.
    pub b_ideal: DMatrix<f64>,
    /// Input matrix of the injections on the actuators (30 x 18): the
    /// actuators' gains applied, cross-talk excluded ([`Plant::b_ideal`]
    /// at unit gains).
    pub b_injection: DMatrix<f64>,
    /// Input matrix of the TM stray accelerations (30 x 6).
    pub b_stray: DMatrix<f64>,
    /// Positions' accelerations from generalised forces (15 x 24).
    accel_from_generalised: DMatrix<f64>,
    /// TM x force from cross-talk per unit command, the actuators' gains
    /// applied (2 x 18).
    pub crosstalk: DMatrix<f64>,
    /// TM x force from stiffness per unit position (2 x 15).
    pub x_force_from_positions: DMatrix<f64>,
    /// TM y force from stiffness per unit position (2 x 15).
    pub y_force_from_positions: DMatrix<f64>,
    /// TM masses (both TMs alike).
    pub tm_mass_kg: f64,
}

impl Plant {
    /// The plant of `scenario` with the given (plant) geometry.
    pub fn new(scenario: &Scenario, geometry: &Geometry) -> Plant {
        let m_sc = scenario.spacecraft().mass_kg;
        let i_sc_inv = scenario
            .spacecraft()
            .inertia_kg_m2
            .try_inverse()
            .expect("validated inertia is positive definite");
        let m = scenario.test_mass().mass_kg;
        let j = scenario.test_mass().inertia_kg_m2;
        let j_inv = j
            .try_inverse()
            .expect("validated TM inertia is positive definite");

        // d'' and alpha'' rows (3 x 24 each) of the generalised forces.
        let mut d_acc = DMatrix::<f64>::zeros(3, N_GENERALISED);
        let mut alpha_acc = DMatrix::<f64>::zeros(3, N_GENERALISED);
        d_acc
            .view_mut((0, 0), (3, 3))
            .copy_from(&(Matrix3::identity() / m_sc));
        alpha_acc.view_mut((0, 3), (3, 3)).copy_from(&i_sc_inv);
        for tm in TestMass::BOTH {
            let r = geometry.body_from_housing(tm);
            let lever = skew(&geometry.housing_from_com_m(tm));
            let f = 6 + 6 * tm.index();
            d_acc.view_mut((0, f), (3, 3)).copy_from(&(-r / m_sc));
            alpha_acc
                .view_mut((0, f), (3, 3))
                .copy_from(&(-i_sc_inv * lever * r));
            alpha_acc
                .view_mut((0, f + 3), (3, 3))
                .copy_from(&(-i_sc_inv * r));
        }

        let mut acc = DMatrix::<f64>::zeros(N_POSITIONS, N_GENERALISED);
        acc.view_mut((SC_ATTITUDE_OFFSET, 0), (3, N_GENERALISED))
            .copy_from(&alpha_acc);
        for tm in TestMass::BOTH {
            let rt = geometry.housing_from_body(tm);
            let lever = skew(&geometry.housing_from_com_m(tm));
            let p = tm_offset(tm);
            let f = 6 + 6 * tm.index();
            let a = 18 + 3 * tm.index();
            let mut pos = -rt * &d_acc + rt * lever * &alpha_acc;
            for i in 0..3 {
                pos[(i, f + i)] += 1.0 / m;
                pos[(i, a + i)] += 1.0;
            }
            acc.view_mut((p, 0), (3, N_GENERALISED)).copy_from(&pos);
            let mut att = -rt * &alpha_acc;
            let mut block = att.view_mut((0, f + 3), (3, 3));
            block += j_inv;
            acc.view_mut((p + 3, 0), (3, N_GENERALISED)).copy_from(&att);
        }

        // Generalised forces from commands (ideal), from stray accelerations,
        // from positions (stiffness), and the cross-talk map.
        let mut g_ideal = DMatrix::<f64>::zeros(N_GENERALISED, N_COMMANDS);
        for cmd in Command::ALL {
            let row = match cmd.tm_axis() {
                None => match cmd {
                    Command::NX | Command::NY | Command::NZ => 3 + cmd.index(),
                    _ => cmd.index() - 3,
                },
                Some((tm, axis)) => 6 + 6 * tm.index() + axis.index(),
            };
            g_ideal[(row, cmd.index())] = 1.0;
        }
        let mut g_stray = DMatrix::<f64>::zeros(N_GENERALISED, N_STRAY);
        for i in 0..N_STRAY {
            g_stray[(18 + i, i)] = 1.0;
        }
        let ct = scenario.crosstalk();
        let mut crosstalk = DMatrix::<f64>::zeros(2, N_COMMANDS);
        if ct.enabled {
            for tm in TestMass::BOTH {
                use dfacs_geometry::TmAxis as X;
                for axis in [X::Y, X::Z, X::Theta, X::Eta, X::Phi] {
                    crosstalk[(tm.index(), Command::suspension(tm, axis).index())] =
                        ct.x_force_per_command(axis.index(), scenario.test_mass());
                }
            }
        }
        let mut g_command = g_ideal.clone();
        for tm in TestMass::BOTH {
            let fx = 6 + 6 * tm.index();
            for c in 0..N_COMMANDS {
                g_command[(fx, c)] += crosstalk[(tm.index(), c)];
            }
        }
        // Each actuator applies its gain times what it is told (a unit gain
        // leaves the column untouched, bit for bit).
        let mut g_injection = g_ideal.clone();
        for cmd in Command::ALL {
            let gain = scenario.actuation().gain(cmd);
            if gain != 1.0 {
                let c = cmd.index();
                g_command.column_mut(c).scale_mut(gain);
                g_injection.column_mut(c).scale_mut(gain);
                crosstalk.column_mut(c).scale_mut(gain);
            }
        }
        let mut g_stiffness = DMatrix::<f64>::zeros(N_GENERALISED, N_POSITIONS);
        if scenario.stiffness().enabled {
            let mut mass = nalgebra::Matrix6::<f64>::zeros();
            mass.view_mut((0, 0), (3, 3))
                .copy_from(&(Matrix3::identity() * m));
            mass.view_mut((3, 3), (3, 3)).copy_from(&j);
            for tm in TestMass::BOTH {
                let k = -mass * scenario.stiffness().per_s2[tm.index()];
                let f = 6 + 6 * tm.index();
                g_stiffness
                    .view_mut((f, tm_offset(tm)), (6, 6))
                    .copy_from(&k);
            }
        }

        let mut a = DMatrix::<f64>::zeros(N_PLANT_STATES, N_PLANT_STATES);
        for i in 0..N_POSITIONS {
            a[(i, N_POSITIONS + i)] = 1.0;
        }
        a.view_mut((N_POSITIONS, 0), (N_POSITIONS, N_POSITIONS))
            .copy_from(&(&acc * &g_stiffness));
        let lift = |g: &DMatrix<f64>| {
            let mut b = DMatrix::<f64>::zeros(N_PLANT_STATES, g.ncols());
            b.view_mut((N_POSITIONS, 0), (N_POSITIONS, g.ncols()))
                .copy_from(&(&acc * g));
            b
        };
        let mut x_force_from_positions = DMatrix::<f64>::zeros(2, N_POSITIONS);
        let mut y_force_from_positions = DMatrix::<f64>::zeros(2, N_POSITIONS);
        for tm in TestMass::BOTH {
            x_force_from_positions
                .row_mut(tm.index())
                .copy_from(&g_stiffness.row(6 + 6 * tm.index()));
            y_force_from_positions
                .row_mut(tm.index())
                .copy_from(&g_stiffness.row(7 + 6 * tm.index()));
        }
        Plant {
            x_force_from_positions,
            y_force_from_positions,
            b_command: lift(&g_command),
            b_ideal: lift(&g_ideal),
            b_injection: lift(&g_injection),
            b_stray: lift(&g_stray),
            a,
            accel_from_generalised: acc,
            crosstalk,
            tm_mass_kg: m,
        }
    }

    /// Accelerations of the 15 positions per unit ideal command (15 x 18).
    pub fn position_accel_per_command(&self) -> DMatrix<f64> {
        self.b_ideal.rows(N_POSITIONS, N_POSITIONS).into_owned()
    }

    /// Accelerations of the 15 positions from generalised forces (15 x 24).
    pub fn accel_from_generalised(&self) -> &DMatrix<f64> {
        &self.accel_from_generalised
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pure S/C force moves every TM coordinate as a rigid S/C translation:
    /// the accelerations equal the sensitivity to S/C translation times d''.
    #[test]
    fn sc_force_moves_tms_rigidly() {
        let s = Scenario::nominal();
        let plant = Plant::new(&s, s.geometry());
        let acc = plant.position_accel_per_command();
        for (c, cmd) in [Command::FX, Command::FY, Command::FZ]
            .into_iter()
            .enumerate()
        {
            let col = acc.column(cmd.index());
            for tm in TestMass::BOTH {
                let k = s.geometry().kinematics(tm);
                let expected = k.position_from_sc_translation.column(c) / s.spacecraft().mass_kg;
                for i in 0..3 {
                    assert!((col[tm_offset(tm) + i] - expected[i]).abs() < 1e-18);
                }
            }
            assert!(col.rows(SC_ATTITUDE_OFFSET, 3).amax() == 0.0);
        }
    }

    #[test]
    fn suspension_force_reaction_conserves_momentum() {
        // A force F on TM1 along y1 pushes the S/C back by -R1 F / M: once the
        // lever term of the S/C rotation is removed, TM1 moves against its
        // housing at F (1/m + 1/M).
        let s = Scenario::nominal();
        let g = s.geometry();
        let plant = Plant::new(&s, g);
        let acc = plant.position_accel_per_command();
        let col = acc.column(Command::Fy1.index());
        let alpha_acc = col.rows(SC_ATTITUDE_OFFSET, 3).into_owned();
        let lever = g.housing_from_body(TestMass::One) * skew(&g.housing_from_com_m(TestMass::One));
        let translational = col.rows(0, 3) - lever * alpha_acc;
        let expected = 1.0 / s.test_mass().mass_kg + 1.0 / s.spacecraft().mass_kg;
        assert!((translational[1] - expected).abs() < 1e-12 * expected);
        assert!(translational[0].abs() < 1e-15 && translational[2].abs() < 1e-15);
    }
}
