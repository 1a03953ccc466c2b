//! The closed loop as one discrete state space with named inputs and outputs.
//!
//! Sampled-data semantics at step n (period `dt_s`): sensors read
//! `y[n] = C x[n] + noise[n]`; the controller computes its actuation from
//! `y[n]` (or, with a one-sample computation delay, applies the one computed
//! at n-1); commands, noises and injections are held over `[n, n+1)` (ZOH)
//! and the plant advances exactly.
//!
//! The MIMO controller is `K = [S B]^-1 K_SISO S` per group (attitude,
//! drag-free, suspension): `S` selects the 15 control coordinates from the
//! scheme's rows, `B` maps the 15 actuation channels to the coordinates'
//! accelerations (from the plant model, cross-talk and stiffness excluded),
//! and the inverse is taken block by block, so groups are not decoupled from
//! each other (the coupling the schemes differ in is kept).

use dfacs_geometry::{
    Command, Geometry, Scheme, SchemeKind, Sensitivity, SensorChannel, TestMass, TmAxis,
    N_COMMANDS, N_LDWS_ANGLES, N_SENSORS,
};
use dfacs_scenario::Scenario;
use nalgebra::{Complex, DMatrix, DVector};

use crate::control::{designed_stabiliser, DiscreteSiso};
use crate::discrete::zoh;
use crate::plant::{tm_offset, Plant, N_PLANT_STATES, N_POSITIONS, N_STRAY, SC_ATTITUDE_OFFSET};
use crate::DynamicsError;

/// A loop group of the DFACS.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LoopGroup {
    /// Theta, H, Phi on micro-thrust torques.
    Attitude,
    /// x1, x2, z common mode on micro-thrust forces.
    DragFree,
    /// y1, y2, z differential and the six TM angles on electrostatic actuation.
    Suspension,
}

impl LoopGroup {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            LoopGroup::Attitude => "attitude",
            LoopGroup::DragFree => "drag-free",
            LoopGroup::Suspension => "suspension",
        }
    }
}

/// The 15 control coordinates, named by the command that drives them.
pub const LOOPS: [(Command, LoopGroup); 15] = [
    (Command::NX, LoopGroup::Attitude),
    (Command::NY, LoopGroup::Attitude),
    (Command::NZ, LoopGroup::Attitude),
    (Command::FX, LoopGroup::DragFree),
    (Command::FY, LoopGroup::DragFree),
    (Command::FZ, LoopGroup::DragFree),
    (Command::Fy1, LoopGroup::Suspension),
    (Command::Fy2, LoopGroup::Suspension),
    (Command::Fz2, LoopGroup::Suspension),
    (Command::Nx1, LoopGroup::Suspension),
    (Command::Ny1, LoopGroup::Suspension),
    (Command::Nz1, LoopGroup::Suspension),
    (Command::Nx2, LoopGroup::Suspension),
    (Command::Ny2, LoopGroup::Suspension),
    (Command::Nz2, LoopGroup::Suspension),
];
const N_LOOPS: usize = LOOPS.len();

/// Sensor-noise input names: the 18 TM channels then the four raw LDWS angles.
fn sensor_noise_channels() -> Vec<String> {
    let mut v: Vec<String> = SensorChannel::ALL[3..]
        .iter()
        .map(|c| c.label().to_string())
        .collect();
    v.extend(
        dfacs_geometry::LdwsAngle::ALL
            .iter()
            .map(|a| a.label().to_string()),
    );
    v
}

/// Thrust-noise inputs: forces along X, Y, Z then torques about X, Y, Z.
const THRUST_NOISE: [Command; 6] = [
    Command::FX,
    Command::FY,
    Command::FZ,
    Command::NX,
    Command::NY,
    Command::NZ,
];

/// The suspension axes that carry actuation noise (x is never actuated).
const ACTUATED_AXES: [TmAxis; 5] = [
    TmAxis::Y,
    TmAxis::Z,
    TmAxis::Theta,
    TmAxis::Eta,
    TmAxis::Phi,
];

/// A signal linear in the closed-loop state and inputs.
#[derive(Clone, Debug)]
struct Lin {
    x: DMatrix<f64>,
    w: DMatrix<f64>,
}

impl Lin {
    fn zeros(rows: usize, nx: usize, nw: usize) -> Lin {
        Lin {
            x: DMatrix::zeros(rows, nx),
            w: DMatrix::zeros(rows, nw),
        }
    }
    fn map(&self, m: &DMatrix<f64>) -> Lin {
        Lin {
            x: m * &self.x,
            w: m * &self.w,
        }
    }
    fn add(&self, other: &Lin) -> Lin {
        Lin {
            x: &self.x + &other.x,
            w: &self.w + &other.w,
        }
    }
    /// `k` times the signal (the signal itself, bit for bit, for `k = 1`).
    fn scaled(&self, k: f64) -> Lin {
        if k == 1.0 {
            return self.clone();
        }
        Lin {
            x: &self.x * k,
            w: &self.w * k,
        }
    }
    fn rows(&self, start: usize, n: usize) -> Lin {
        Lin {
            x: self.x.rows(start, n).into_owned(),
            w: self.w.rows(start, n).into_owned(),
        }
    }
}

fn vstack(parts: &[&DMatrix<f64>]) -> DMatrix<f64> {
    let cols = parts[0].ncols();
    let rows: usize = parts.iter().map(|p| p.nrows()).sum();
    let mut out = DMatrix::zeros(rows, cols);
    let mut r = 0;
    for p in parts {
        out.view_mut((r, 0), (p.nrows(), cols)).copy_from(p);
        r += p.nrows();
    }
    out
}

/// The DFACS closed loop: `x[n+1] = A x[n] + B w[n]`, `y[n] = C x[n] + D w[n]`.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// Sample period.
    pub dt_s: f64,
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input matrix.
    pub b: DMatrix<f64>,
    /// Output matrix.
    pub c: DMatrix<f64>,
    /// Feedthrough matrix.
    pub d: DMatrix<f64>,
    /// State names.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Output names.
    pub outputs: Vec<String>,
    /// Loop group of each state (`None` for plant states).
    pub state_groups: Vec<Option<LoopGroup>>,
    /// The scheme the controller uses.
    pub scheme: SchemeKind,
    /// The geometry the plant was built from (the true S/C).
    pub plant_geometry: Geometry,
    /// The geometry the scheme and the on-board attitude determination
    /// were designed for (the plant's own unless built with another).
    pub design_geometry: Geometry,
    /// The MIMO controller, sensors to commands, as its pieces.
    pub controller: Controller,
    /// The same loop as a chain of sparse factors, for structured stepping
    /// (`None` for a loop known only by its dense matrices).
    pub structure: Option<LoopStructure>,
}

/// The MIMO controller of a closed loop as its pieces:
/// `commands = A_act z^-d (-M) diag(K_i(z)) S y`, with `S` the 15 scheme
/// rows (control coordinates from the 21 sensors), `K_i` the SISO
/// stabilisers, `M = [S B]^-1` per group and `A_act` the map from the 15
/// actuation channels to the 18 commands (F_z1 driven by the z-suspension
/// coordinate as the scheme says), `d` the computation delay (0 or 1).
#[derive(Clone, Debug)]
pub struct Controller {
    /// Control coordinates from sensors (15 x 21).
    pub coordinates_from_sensors: DMatrix<f64>,
    /// `[S B]^-1`, block diagonal by group (15 x 15).
    pub decouple: DMatrix<f64>,
    /// One stabiliser per control coordinate, in [`LOOPS`] order.
    pub sisos: Vec<DiscreteSiso>,
    /// Commands from actuation channels (18 x 15).
    pub commands_from_actuation: DMatrix<f64>,
    /// One-sample computation delay.
    pub delay: bool,
    /// Sample period.
    pub dt_s: f64,
}

impl Controller {
    /// Complex response from the 21 sensor readings to the 18 commands at
    /// `freq_hz` (rows: commands in [`Command::ALL`] order, columns:
    /// sensors in [`SensorChannel::ALL`] order): the open-loop map a sensed
    /// motion takes to the actuators.
    pub fn response(&self, freq_hz: f64) -> DMatrix<Complex<f64>> {
        let real = |m: &DMatrix<f64>| m.map(|v| Complex::new(v, 0.0));
        let mut k = DMatrix::<Complex<f64>>::zeros(N_LOOPS, N_LOOPS);
        let z_inv = Complex::from_polar(1.0, -2.0 * std::f64::consts::PI * freq_hz * self.dt_s);
        for (i, siso) in self.sisos.iter().enumerate() {
            let delay = if self.delay {
                z_inv
            } else {
                Complex::new(1.0, 0.0)
            };
            k[(i, i)] = -siso.response(freq_hz, self.dt_s) * delay;
        }
        real(&self.commands_from_actuation)
            * real(&self.decouple)
            * k
            * real(&self.coordinates_from_sensors)
    }
}

/// The closed loop as a chain of intermediate signals, the factors the
/// dense `a, b, c, d` are products of.
///
/// Columns of every matrix index the extended vector
/// `z = [x; w; s_1; ...; s_k]` (state, inputs, then every stage's signal in
/// order); stage `j` reads only `x`, `w` and stages before it. Composing
/// the chain ([`LoopStructure::compose`]) gives the dense matrices to
/// rounding. The factors are sparse (sensor maps, per-loop SISO filters,
/// per-group decoupling blocks, the ZOH plant), so stepping them costs far
/// fewer operations than the dense product, whose state-feedback block
/// has rank 15 but no zeros.
#[derive(Clone, Debug)]
pub struct LoopStructure {
    /// Number of states.
    pub n_states: usize,
    /// Number of inputs.
    pub n_inputs: usize,
    /// Intermediate signals in evaluation order: name and coefficients
    /// (rows x length of `z` up to the end of this stage, exclusive).
    pub stages: Vec<(String, DMatrix<f64>)>,
    /// Next state, `n_states x len(z)`.
    pub next_state: DMatrix<f64>,
    /// Every output of the loop, in [`ClosedLoop::outputs`] order, `n_outputs x len(z)`.
    pub outputs: DMatrix<f64>,
}

impl LoopStructure {
    /// Length of the extended vector `z`.
    pub fn len_z(&self) -> usize {
        self.n_states + self.n_inputs + self.stages.iter().map(|(_, m)| m.nrows()).sum::<usize>()
    }

    /// The dense `(a, b, c, d)` the chain stands for, by substituting every
    /// stage into its consumers.
    pub fn compose(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (nx, nw) = (self.n_states, self.n_inputs);
        // Row i of `lin` is z_i as a function of [x; w].
        let mut lin = DMatrix::<f64>::zeros(self.len_z(), nx + nw);
        for i in 0..nx + nw {
            lin[(i, i)] = 1.0;
        }
        let mut at = nx + nw;
        for (_, m) in &self.stages {
            let rows = m * lin.rows(0, m.ncols());
            lin.rows_mut(at, m.nrows()).copy_from(&rows);
            at += m.nrows();
        }
        let next = &self.next_state * &lin;
        let out = &self.outputs * &lin;
        (
            next.columns(0, nx).into_owned(),
            next.columns(nx, nw).into_owned(),
            out.columns(0, nx).into_owned(),
            out.columns(nx, nw).into_owned(),
        )
    }
}

/// A sum of blocks, each placed at a column offset of `z`.
type Placed = Vec<(usize, DMatrix<f64>)>;

/// Builds a [`LoopStructure`]: stages as sums of blocks placed at column
/// offsets of `z`.
struct Chain {
    n_states: usize,
    n_inputs: usize,
    stages: Vec<(String, usize, Placed)>,
    len: usize,
}

impl Chain {
    fn new(n_states: usize, n_inputs: usize) -> Chain {
        Chain {
            n_states,
            n_inputs,
            stages: Vec::new(),
            len: n_states + n_inputs,
        }
    }

    /// Appends a stage of `rows` signals; returns its offset in `z`.
    fn stage(&mut self, name: &str, rows: usize, blocks: Placed) -> usize {
        let at = self.len;
        for (off, m) in &blocks {
            assert!(
                m.nrows() == rows && off + m.ncols() <= at,
                "stage `{name}` reads ahead"
            );
        }
        self.stages.push((name.to_string(), rows, blocks));
        self.len += rows;
        at
    }

    fn place(rows: usize, cols: usize, blocks: &[(usize, DMatrix<f64>)]) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(rows, cols);
        for (off, b) in blocks {
            let mut v = m.view_mut((0, *off), (rows, b.ncols()));
            v += b;
        }
        m
    }

    fn finish(self, next_state: Placed, outputs: Vec<Placed>) -> LoopStructure {
        let mut width = self.n_states + self.n_inputs;
        let stages = self
            .stages
            .into_iter()
            .map(|(name, rows, blocks)| {
                let m = Chain::place(rows, width, &blocks);
                width += rows;
                (name, m)
            })
            .collect();
        let next_state = Chain::place(self.n_states, self.len, &next_state);
        let mut out = DMatrix::zeros(outputs.len(), self.len);
        for (i, blocks) in outputs.iter().enumerate() {
            out.row_mut(i).copy_from(&Chain::place(1, self.len, blocks));
        }
        LoopStructure {
            n_states: self.n_states,
            n_inputs: self.n_inputs,
            stages,
            next_state,
            outputs: out,
        }
    }
}

fn eye(n: usize) -> DMatrix<f64> {
    DMatrix::identity(n, n)
}

/// Row `i` of the identity of size `n` scaled by `v` (a 1 x n block).
fn unit_row(n: usize, i: usize, v: f64) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(1, n);
    m[(0, i)] = v;
    m
}

impl ClosedLoop {
    /// The closed loop of `scenario` with `kind` built for the scenario's own geometry.
    pub fn new(scenario: &Scenario, kind: SchemeKind) -> Result<ClosedLoop, DynamicsError> {
        let scheme = Scheme::build(kind, scenario.geometry());
        ClosedLoop::with_scheme(scenario, &scheme, scenario.geometry())
    }

    /// The closed loop of the true plant `plant` (its geometry, mass
    /// properties, couplings and noise: everything physical) controlled as
    /// the `model` scenario believes it is: `kind` built for the model's
    /// geometry (E8 runs a 60-deg model on 59-61 deg plants). The loops'
    /// settings are the plant scenario's. The controller's model of the
    /// actuation and sensing is ideal whichever scenario it comes from
    /// (unit `[actuation]` gains, no `[crosstalk]`, no `[sensing]`
    /// cross-talk, no stiffness): the plant's gains and cross-talk act on
    /// the physics alone, and the model's are not used.
    pub fn with_model(
        plant: &Scenario,
        model: &Scenario,
        kind: SchemeKind,
    ) -> Result<ClosedLoop, DynamicsError> {
        let scheme = Scheme::build(kind, model.geometry());
        ClosedLoop::with_scheme(plant, &scheme, plant.geometry())
    }

    /// The closed loop of a plant built as `plant_geometry`, controlled by
    /// `scheme` (whose design geometry the on-board attitude determination
    /// also assumes). Checks stability before returning.
    pub fn with_scheme(
        scenario: &Scenario,
        scheme: &Scheme,
        plant_geometry: &Geometry,
    ) -> Result<ClosedLoop, DynamicsError> {
        let cl = ClosedLoop::assemble(scenario, scheme, plant_geometry)?;
        cl.check_stability()?;
        Ok(cl)
    }

    /// Assembles without the stability check.
    pub fn assemble(
        scenario: &Scenario,
        scheme: &Scheme,
        plant_geometry: &Geometry,
    ) -> Result<ClosedLoop, DynamicsError> {
        ClosedLoop::build(scenario, scheme, plant_geometry, None)
    }

    /// The true plant `plant` under a controller built wholly from the
    /// `model` scenario, without the stability check: `scheme` (built for
    /// the model's geometry, as in [`ClosedLoop::with_model`]) and the
    /// decoupling `[S B]^-1` of the model's plant (its geometry and mass
    /// properties), where [`ClosedLoop::with_model`] decouples with the true
    /// plant's. The controller is then the same whatever the true plant
    /// (what an identification differentiates the loop against); the
    /// loops' settings and on-board attitude determination are as in
    /// `with_model`.
    pub fn assemble_with_model(
        plant: &Scenario,
        model: &Scenario,
        scheme: &Scheme,
    ) -> Result<ClosedLoop, DynamicsError> {
        ClosedLoop::build(plant, scheme, plant.geometry(), Some(model))
    }

    fn build(
        scenario: &Scenario,
        scheme: &Scheme,
        plant_geometry: &Geometry,
        controller_model: Option<&Scenario>,
    ) -> Result<ClosedLoop, DynamicsError> {
        let dt = scenario.simulation().dt_s;
        let plant = Plant::new(scenario, plant_geometry);
        let sens = Sensitivity::new(plant_geometry, scheme.design());
        let delay = scenario.control().computation_delay_samples == 1;

        // Discrete plant.
        let b_all = {
            let mut b = DMatrix::zeros(N_PLANT_STATES, 2 * N_COMMANDS + N_STRAY);
            b.columns_mut(0, N_COMMANDS).copy_from(&plant.b_command);
            b.columns_mut(N_COMMANDS, N_COMMANDS)
                .copy_from(&plant.b_injection);
            b.columns_mut(2 * N_COMMANDS, N_STRAY)
                .copy_from(&plant.b_stray);
            b
        };
        let (ad, bd) = zoh(&plant.a, &b_all, dt);
        let bd_command = bd.columns(0, N_COMMANDS).into_owned();
        let bd_injection = bd.columns(N_COMMANDS, N_COMMANDS).into_owned();
        let bd_stray = bd.columns(2 * N_COMMANDS, N_STRAY).into_owned();

        // Sensors from plant positions.
        let mut cy_pos = DMatrix::<f64>::zeros(N_SENSORS, N_POSITIONS);
        for tm in TestMass::BOTH {
            cy_pos
                .view_mut((0, tm_offset(tm)), (N_SENSORS, 6))
                .copy_from(&sens.tm_in_housing[tm.index()]);
        }
        cy_pos
            .view_mut((0, SC_ATTITUDE_OFFSET), (N_SENSORS, 3))
            .copy_from(&sens.sc_attitude_error);
        // What the sensors read: the sensing cross-talk x1 -> x12 adds
        // `c x1` (TM1's true x) to x12 = x2 - x1, so to x2_ifo. The
        // controller's model (`sb` below) reads without it.
        let mut cy_read = cy_pos.clone();
        let x1_to_x12 = scenario.sensing().ifo_x1_to_x12;
        if x1_to_x12 != 0.0 {
            cy_read[(
                SensorChannel::X2Ifo.index(),
                tm_offset(TestMass::One) + TmAxis::X.index(),
            )] += x1_to_x12;
        }

        // Inputs.
        let mut inputs: Vec<String> = sensor_noise_channels()
            .into_iter()
            .map(|c| format!("noise_{c}"))
            .collect();
        let i_thrust = inputs.len();
        for cmd in THRUST_NOISE {
            inputs.push(format!("noise_thrust_{cmd}"));
        }
        let i_sus = inputs.len();
        for tm in TestMass::BOTH {
            for axis in ACTUATED_AXES {
                inputs.push(format!("noise_sus_{}", Command::suspension(tm, axis)));
            }
        }
        let i_stray = inputs.len();
        for tm in TestMass::BOTH {
            for axis in ["x", "y", "z"] {
                inputs.push(format!("noise_acc_{axis}{}", tm.number()));
            }
        }
        let i_inj = inputs.len();
        for cmd in Command::ALL {
            inputs.push(format!("inj_{cmd}"));
        }
        let i_guidance = inputs.len();
        for axis in ["Theta", "H", "Phi"] {
            inputs.push(format!("guidance_{axis}"));
        }
        let i_loop = inputs.len();
        for (cmd, _) in LOOPS {
            inputs.push(format!("loop_{cmd}"));
        }
        let nw = inputs.len();

        // Controller.
        let s_rows = DMatrix::from_fn(N_LOOPS, N_SENSORS, |i, j| {
            scheme.matrix()[(LOOPS[i].0.index(), j)]
        });
        let mut a_act = DMatrix::<f64>::zeros(N_COMMANDS, N_LOOPS);
        for (i, (cmd, _)) in LOOPS.iter().enumerate() {
            a_act[(cmd.index(), i)] = 1.0;
        }
        // The z-suspension coordinate drives F_z2 and, as the scheme says, F_z1.
        {
            let z2 = scheme.row(Command::Fz2);
            let z1 = scheme.row(Command::Fz1);
            let ratio = z1.dot(&z2) / z2.dot(&z2);
            if (z1 - z2 * ratio).amax() > 1e-12 * z2.amax() {
                return Err(DynamicsError::Scheme(
                    "the F_z1 row must be a multiple of the F_z2 row (one z-suspension coordinate)"
                        .into(),
                ));
            }
            let iz = LOOPS.iter().position(|(c, _)| *c == Command::Fz2).unwrap();
            a_act[(Command::Fz1.index(), iz)] = ratio;
        }
        // The controller's model of the plant: the true plant's unless a
        // model scenario is given.
        let sb = match controller_model {
            None => &s_rows * &cy_pos * plant.position_accel_per_command() * &a_act,
            Some(model) => {
                let model_plant = Plant::new(model, model.geometry());
                let model_sens = Sensitivity::new(model.geometry(), scheme.design());
                let mut model_cy = DMatrix::<f64>::zeros(N_SENSORS, N_POSITIONS);
                for tm in TestMass::BOTH {
                    model_cy
                        .view_mut((0, tm_offset(tm)), (N_SENSORS, 6))
                        .copy_from(&model_sens.tm_in_housing[tm.index()]);
                }
                model_cy
                    .view_mut((0, SC_ATTITUDE_OFFSET), (N_SENSORS, 3))
                    .copy_from(&model_sens.sc_attitude_error);
                &s_rows * &model_cy * model_plant.position_accel_per_command() * &a_act
            }
        };
        let mut decouple = DMatrix::<f64>::zeros(N_LOOPS, N_LOOPS);
        for group in [
            LoopGroup::Attitude,
            LoopGroup::DragFree,
            LoopGroup::Suspension,
        ] {
            let idx: Vec<usize> = (0..N_LOOPS).filter(|&i| LOOPS[i].1 == group).collect();
            let block = DMatrix::from_fn(idx.len(), idx.len(), |r, c| sb[(idx[r], idx[c])]);
            let inv = block.clone().try_inverse().ok_or_else(|| {
                DynamicsError::Scheme(format!(
                    "the {} group's S B matrix is singular: the scheme cannot actuate its coordinates",
                    group.name()
                ))
            })?;
            for (r, &ir) in idx.iter().enumerate() {
                for (c, &ic) in idx.iter().enumerate() {
                    decouple[(ir, ic)] = inv[(r, c)];
                }
            }
        }
        let sisos: Vec<DiscreteSiso> = LOOPS
            .iter()
            .map(|&(cmd, group)| {
                let (bw, design) = loop_design(scenario.control(), cmd, group);
                designed_stabiliser(bw, &design, dt)
            })
            .collect();
        let nc: usize = sisos.iter().map(DiscreteSiso::order).sum();
        let mut ac = DMatrix::<f64>::zeros(nc, nc);
        let mut bc_e = DMatrix::<f64>::zeros(nc, N_LOOPS);
        let mut cc_e = DMatrix::<f64>::zeros(N_LOOPS, nc);
        let mut dc_e = DMatrix::<f64>::zeros(N_LOOPS, N_LOOPS);
        let mut controller_states = Vec::new();
        let mut k = 0;
        for (i, siso) in sisos.iter().enumerate() {
            let first = k;
            for (j, (&p, &c)) in siso.poles.iter().zip(&siso.c).enumerate() {
                ac[(k, k)] = p;
                bc_e[(k, i)] = 1.0;
                cc_e[(i, k)] = c;
                controller_states.push((format!("ctrl_{}_{j}", LOOPS[i].0), LOOPS[i].1));
                k += 1;
            }
            dc_e[(i, i)] = siso.d;
            if let Some(r) = &siso.roll_off {
                // In series: r+ = A r + b v, y = c_r r + d_r v with
                // v = c x + d e the stabiliser's output.
                let sections = first..k;
                for (ri, row) in (k..k + r.a.nrows()).enumerate() {
                    for (rj, col) in (k..k + r.a.nrows()).enumerate() {
                        ac[(row, col)] = r.a[(ri, rj)];
                    }
                    for (j, col) in sections.clone().enumerate() {
                        ac[(row, col)] = r.b[ri] * siso.c[j];
                    }
                    bc_e[(row, i)] = r.b[ri] * siso.d;
                    cc_e[(i, row)] = r.c[ri];
                    controller_states
                        .push((format!("ctrl_{}_roll_off_{ri}", LOOPS[i].0), LOOPS[i].1));
                }
                for (j, col) in sections.enumerate() {
                    cc_e[(i, col)] = r.d * siso.c[j];
                }
                dc_e[(i, i)] = r.d * siso.d;
                k += r.a.nrows();
            }
        }

        // State layout.
        let n_delay = if delay { N_LOOPS } else { 0 };
        let nx = N_PLANT_STATES + nc + n_delay;
        let (o_c, o_u) = (N_PLANT_STATES, N_PLANT_STATES + nc);
        let select = |offset: usize, n: usize| {
            let mut l = Lin::zeros(n, nx, nw);
            for i in 0..n {
                l.x[(i, offset + i)] = 1.0;
            }
            l
        };
        let input = |offset: usize, n: usize| {
            let mut l = Lin::zeros(n, nx, nw);
            for i in 0..n {
                l.w[(i, offset + i)] = 1.0;
            }
            l
        };

        // y = C_pos p + noise + guidance.
        let positions = select(0, N_POSITIONS);
        let mut y = positions.map(&cy_read);
        for (i, ch) in SensorChannel::ALL[3..].iter().enumerate() {
            y.w[(ch.index(), i)] = 1.0;
        }
        for a in 0..N_LDWS_ANGLES {
            for r in 0..N_SENSORS {
                y.w[(r, N_SENSORS - 3 + a)] += sens.ldws_angles[(r, a)];
            }
        }
        for g in 0..3 {
            for r in 0..N_SENSORS {
                y.w[(r, i_guidance + g)] += sens.guidance[(r, g)];
            }
        }

        // Controller: actuation u = -M (Cc xc + Dc S y), xc+ = Ac xc + Bc S y.
        let e = y.map(&s_rows);
        let m_neg = -&decouple;
        let u_act = select(o_c, nc)
            .map(&(&m_neg * &cc_e))
            .add(&e.map(&(&m_neg * &dc_e)));
        // The loop-breaking perturbations enter where `act_*` is read, before
        // the delay, so that `loop_* -> act_*` gives the loop gain with the delay.
        let perturbed = u_act.add(&input(i_loop, N_LOOPS));
        let applied = if delay {
            select(o_u, N_LOOPS)
        } else {
            perturbed.clone()
        };
        let commands = applied.map(&a_act);
        let mut noise_to_commands = DMatrix::<f64>::zeros(N_COMMANDS, nw);
        for (i, cmd) in THRUST_NOISE.iter().enumerate() {
            noise_to_commands[(cmd.index(), i_thrust + i)] = 1.0;
        }
        for tm in TestMass::BOTH {
            for (j, axis) in ACTUATED_AXES.iter().enumerate() {
                noise_to_commands[(
                    Command::suspension(tm, *axis).index(),
                    i_sus + 5 * tm.index() + j,
                )] = 1.0;
            }
        }
        let actuated = commands.add(&Lin {
            x: DMatrix::zeros(N_COMMANDS, nx),
            w: noise_to_commands.clone(),
        });
        let injections = input(i_inj, N_COMMANDS);
        let stray = input(i_stray, N_STRAY);

        let xp_next = select(0, N_PLANT_STATES)
            .map(&ad)
            .add(&actuated.map(&bd_command))
            .add(&injections.map(&bd_injection))
            .add(&stray.map(&bd_stray));
        let xc_next = select(o_c, nc).map(&ac).add(&e.map(&bc_e));
        let mut next = vec![xp_next, xc_next];
        if delay {
            next.push(perturbed);
        }
        let a = vstack(&next.iter().map(|l| &l.x).collect::<Vec<_>>());
        let b = vstack(&next.iter().map(|l| &l.w).collect::<Vec<_>>());

        // Outputs.
        let mut out: Vec<(String, Lin)> = Vec::new();
        for ch in SensorChannel::ALL {
            out.push((ch.label().into(), y.rows(ch.index(), 1)));
        }
        for (i, (cmd, _)) in LOOPS.iter().enumerate() {
            out.push((format!("ctrl_{cmd}"), e.rows(i, 1)));
        }
        for cmd in Command::ALL {
            out.push((cmd.label().into(), commands.rows(cmd.index(), 1)));
        }
        for tm in TestMass::BOTH {
            for axis in TmAxis::ALL {
                out.push((
                    format!("tm{}_{}", tm.number(), axis.label()),
                    positions.rows(tm_offset(tm) + axis.index(), 1),
                ));
            }
        }
        for (i, axis) in ["Theta", "H", "Phi"].iter().enumerate() {
            out.push((
                format!("sc_{axis}"),
                positions.rows(SC_ATTITUDE_OFFSET + i, 1),
            ));
        }
        let crosstalk = actuated.map(&plant.crosstalk);
        let m = plant.tm_mass_kg;
        for tm in TestMass::BOTH {
            let k = tm.index();
            let stiffness = positions.map(&plant.x_force_from_positions.rows(k, 1).into_owned());
            let fx = Command::suspension(tm, TmAxis::X);
            let force = crosstalk.rows(k, 1).add(&stiffness).add(
                &injections
                    .rows(fx.index(), 1)
                    .scaled(scenario.actuation().gain(fx)),
            );
            let mut acc = force.map(&DMatrix::from_element(1, 1, 1.0 / m));
            acc.w[(0, i_stray + 3 * k)] += 1.0;
            out.push((format!("tm{}_acc_x", tm.number()), acc));
        }
        // TM k's true acceleration along y_k: every force on it (applied
        // suspension force with its noise, stiffness, injection) over m plus
        // the stray acceleration (the estimator's `a_yk^true`).
        for tm in TestMass::BOTH {
            let k = tm.index();
            let fy = Command::suspension(tm, TmAxis::Y).index();
            let stiffness = positions.map(&plant.y_force_from_positions.rows(k, 1).into_owned());
            let gain = scenario.actuation().gain(Command::ALL[fy]);
            let force = actuated
                .rows(fy, 1)
                .scaled(gain)
                .add(&stiffness)
                .add(&injections.rows(fy, 1).scaled(gain));
            let mut acc = force.map(&DMatrix::from_element(1, 1, 1.0 / m));
            acc.w[(0, i_stray + 3 * k + 1)] += 1.0;
            out.push((format!("tm{}_acc_y", tm.number()), acc));
        }
        for tm in TestMass::BOTH {
            out.push((
                format!("xtalk_F_x{}", tm.number()),
                crosstalk.rows(tm.index(), 1),
            ));
        }
        for (i, (cmd, _)) in LOOPS.iter().enumerate() {
            out.push((format!("act_{cmd}"), u_act.rows(i, 1)));
        }
        let c = vstack(&out.iter().map(|(_, l)| &l.x).collect::<Vec<_>>());
        let d = vstack(&out.iter().map(|(_, l)| &l.w).collect::<Vec<_>>());

        let mut states: Vec<String> = Vec::new();
        let mut state_groups = Vec::new();
        for (kind, _) in [("", 0), ("rate_", 1)] {
            for tm in TestMass::BOTH {
                for axis in TmAxis::ALL {
                    states.push(format!("{kind}tm{}_{}", tm.number(), axis.label()));
                }
            }
            for axis in ["Theta", "H", "Phi"] {
                states.push(format!("{kind}sc_{axis}"));
            }
        }
        state_groups.resize(N_PLANT_STATES, None);
        for (name, group) in controller_states {
            states.push(name);
            state_groups.push(Some(group));
        }
        if delay {
            for (cmd, group) in LOOPS {
                states.push(format!("delay_{cmd}"));
                state_groups.push(Some(group));
            }
        }

        // The same loop as a chain of factors (see `LoopStructure`).
        let structure = {
            let w0 = nx;
            let mut ch = Chain::new(nx, nw);
            let o_y = ch.stage(
                "sensors",
                N_SENSORS,
                vec![(0, cy_read.clone()), (w0, y.w.clone())],
            );
            let o_e = ch.stage("ctrl", N_LOOPS, vec![(o_y, s_rows.clone())]);
            let o_v = ch.stage(
                "siso",
                N_LOOPS,
                vec![(o_c, cc_e.clone()), (o_e, dc_e.clone())],
            );
            let o_act = ch.stage("act", N_LOOPS, vec![(o_v, m_neg.clone())]);
            let o_pert = ch.stage(
                "perturbed",
                N_LOOPS,
                vec![(o_act, eye(N_LOOPS)), (w0 + i_loop, eye(N_LOOPS))],
            );
            let o_applied = if delay { o_u } else { o_pert };
            let o_cmd = ch.stage("commands", N_COMMANDS, vec![(o_applied, a_act.clone())]);
            let o_actuated = ch.stage(
                "actuated",
                N_COMMANDS,
                vec![(o_cmd, eye(N_COMMANDS)), (w0, noise_to_commands.clone())],
            );
            let mut next = vec![
                (
                    0,
                    vstack(&[&ad, &DMatrix::zeros(nx - N_PLANT_STATES, N_PLANT_STATES)]),
                ),
                (
                    o_actuated,
                    vstack(&[
                        &bd_command,
                        &DMatrix::zeros(nx - N_PLANT_STATES, N_COMMANDS),
                    ]),
                ),
                (
                    w0 + i_inj,
                    vstack(&[
                        &bd_injection,
                        &DMatrix::zeros(nx - N_PLANT_STATES, N_COMMANDS),
                    ]),
                ),
                (
                    w0 + i_stray,
                    vstack(&[&bd_stray, &DMatrix::zeros(nx - N_PLANT_STATES, N_STRAY)]),
                ),
            ];
            let mut rows_c = DMatrix::zeros(nx, nc);
            rows_c.rows_mut(o_c, nc).copy_from(&ac);
            next.push((o_c, rows_c));
            let mut rows_e = DMatrix::zeros(nx, N_LOOPS);
            rows_e.rows_mut(o_c, nc).copy_from(&bc_e);
            next.push((o_e, rows_e));
            if delay {
                let mut rows_d = DMatrix::zeros(nx, N_LOOPS);
                rows_d.rows_mut(o_u, N_LOOPS).copy_from(&eye(N_LOOPS));
                next.push((o_pert, rows_d));
            }
            let mut outs: Vec<Placed> = Vec::new();
            for chn in SensorChannel::ALL {
                outs.push(vec![(o_y, unit_row(N_SENSORS, chn.index(), 1.0))]);
            }
            for i in 0..N_LOOPS {
                outs.push(vec![(o_e, unit_row(N_LOOPS, i, 1.0))]);
            }
            for cmd in Command::ALL {
                outs.push(vec![(o_cmd, unit_row(N_COMMANDS, cmd.index(), 1.0))]);
            }
            for tm in TestMass::BOTH {
                for axis in TmAxis::ALL {
                    outs.push(vec![(0, unit_row(nx, tm_offset(tm) + axis.index(), 1.0))]);
                }
            }
            for i in 0..3 {
                outs.push(vec![(0, unit_row(nx, SC_ATTITUDE_OFFSET + i, 1.0))]);
            }
            for tm in TestMass::BOTH {
                let k = tm.index();
                let inv_m = 1.0 / m;
                outs.push(vec![
                    (o_actuated, plant.crosstalk.rows(k, 1) * inv_m),
                    (0, plant.x_force_from_positions.rows(k, 1) * inv_m),
                    (
                        w0 + i_inj + Command::suspension(tm, TmAxis::X).index(),
                        DMatrix::from_element(
                            1,
                            1,
                            inv_m
                                * scenario
                                    .actuation()
                                    .gain(Command::suspension(tm, TmAxis::X)),
                        ),
                    ),
                    (w0 + i_stray + 3 * k, DMatrix::from_element(1, 1, 1.0)),
                ]);
            }
            for tm in TestMass::BOTH {
                let k = tm.index();
                let fy = Command::suspension(tm, TmAxis::Y).index();
                let inv_m = 1.0 / m;
                let gain = scenario.actuation().gain(Command::ALL[fy]);
                outs.push(vec![
                    (o_actuated, unit_row(N_COMMANDS, fy, inv_m * gain)),
                    (0, plant.y_force_from_positions.rows(k, 1) * inv_m),
                    (w0 + i_inj + fy, DMatrix::from_element(1, 1, inv_m * gain)),
                    (w0 + i_stray + 3 * k + 1, DMatrix::from_element(1, 1, 1.0)),
                ]);
            }
            for tm in TestMass::BOTH {
                outs.push(vec![(
                    o_actuated,
                    plant.crosstalk.rows(tm.index(), 1).into_owned(),
                )]);
            }
            for i in 0..N_LOOPS {
                outs.push(vec![(o_act, unit_row(N_LOOPS, i, 1.0))]);
            }
            ch.finish(next, outs)
        };

        Ok(ClosedLoop {
            structure: Some(structure),
            dt_s: dt,
            a,
            b,
            c,
            d,
            states,
            inputs,
            outputs: out.into_iter().map(|(n, _)| n).collect(),
            state_groups,
            scheme: scheme.kind(),
            plant_geometry: plant_geometry.clone(),
            design_geometry: scheme.design().clone(),
            controller: Controller {
                coordinates_from_sensors: s_rows,
                decouple,
                sisos,
                commands_from_actuation: a_act,
                delay,
                dt_s: dt,
            },
        })
    }

    /// Index of a named input.
    pub fn input(&self, name: &str) -> Result<usize, DynamicsError> {
        self.inputs
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| DynamicsError::UnknownSignal {
                kind: "input",
                name: name.to_string(),
            })
    }

    /// Index of an output ([`LoopOutput::all`] is the loop's output order).
    pub fn output_of(&self, output: crate::LoopOutput) -> usize {
        self.output(&output.label())
            .expect("every LoopOutput is an output of the loop")
    }

    /// Index of a named output.
    pub fn output(&self, name: &str) -> Result<usize, DynamicsError> {
        self.outputs
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| DynamicsError::UnknownSignal {
                kind: "output",
                name: name.to_string(),
            })
    }

    /// Eigenvalues of the state matrix (an error if the iteration does not
    /// converge, as on a matrix with non-finite or wildly scaled entries).
    pub fn eigenvalues(&self) -> Result<Vec<Complex<f64>>, DynamicsError> {
        eigenvalues(&self.a).map_err(|e| {
            DynamicsError::Numerical(format!(
                "the {} closed loop's eigenvalues: {e}",
                self.scheme.name()
            ))
        })
    }

    /// The eigenvalue of largest magnitude.
    pub fn worst_eigenvalue(&self) -> Result<Complex<f64>, DynamicsError> {
        Ok(self
            .eigenvalues()?
            .into_iter()
            .max_by(|a, b| a.norm().total_cmp(&b.norm()))
            .expect("the loop has states"))
    }

    /// Errors unless every eigenvalue is strictly inside the unit circle
    /// (margin 1e-10), naming the worst one and the loop group it lives in;
    /// a state matrix that is not finite, or whose eigenvalues do not
    /// converge, is an error too.
    pub fn check_stability(&self) -> Result<(), DynamicsError> {
        if let Some(k) = self.a.iter().position(|v| !v.is_finite()) {
            let n = self.a.nrows();
            return Err(DynamicsError::Numerical(format!(
                "the {} closed loop's state matrix is not finite (state `{}`): the scenario's \
                 masses, inertias or bandwidths are out of scale",
                self.scheme.name(),
                self.states[k % n]
            )));
        }
        let worst = self.worst_eigenvalue()?;
        if worst.norm() < 1.0 - 1e-10 {
            return Ok(());
        }
        Err(DynamicsError::Unstable {
            magnitude: worst.norm(),
            freq_hz: worst.arg().abs() / (2.0 * std::f64::consts::PI * self.dt_s),
            group: self.group_of(worst),
            scheme: self.scheme.name(),
            eigenvalue: worst,
        })
    }

    /// The loop group whose controller states dominate the eigenvector of `lambda`.
    fn group_of(&self, lambda: Complex<f64>) -> String {
        let n = self.a.nrows();
        let shifted = DMatrix::from_fn(n, n, |i, j| {
            Complex::new(self.a[(i, j)], 0.0)
                - if i == j {
                    lambda
                } else {
                    Complex::new(0.0, 0.0)
                }
        });
        let svd = shifted.svd(false, true);
        let Some(v_t) = svd.v_t else {
            return "unknown".into();
        };
        let smallest = (0..svd.singular_values.len())
            .min_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]))
            .unwrap_or(0);
        let v = v_t.row(smallest);
        let mut weight = [0.0f64; 3];
        for (i, g) in self.state_groups.iter().enumerate() {
            if let Some(g) = g {
                let k = match g {
                    LoopGroup::Attitude => 0,
                    LoopGroup::DragFree => 1,
                    LoopGroup::Suspension => 2,
                };
                weight[k] += v[i].norm_sqr();
            }
        }
        let best = (0..3)
            .max_by(|&a, &b| weight[a].total_cmp(&weight[b]))
            .unwrap();
        ["attitude", "drag-free", "suspension"][best].to_string()
    }

    /// Complex response from each of `inputs` to each of `outputs` at `freq_hz`
    /// (rows: outputs, columns: inputs): one complex LU of `z I - A` with
    /// `z = exp(j 2 pi f dt)`, solved from the smaller side (see
    /// [`ResponseMap`](crate::ResponseMap), which keeps the selection for
    /// many frequencies).
    pub fn frequency_response(
        &self,
        inputs: &[usize],
        outputs: &[usize],
        freq_hz: f64,
    ) -> DMatrix<Complex<f64>> {
        crate::ResponseMap::new(self, inputs, outputs).at(freq_hz)
    }

    /// Output values for state `x` and inputs `w` (one realisation).
    pub fn outputs_at(&self, x: &DVector<f64>, w: &DVector<f64>) -> DVector<f64> {
        &self.c * x + &self.d * w
    }
}

/// The crossover and stabiliser shape of the loop of `cmd` (one of
/// [`LOOPS`]) in `control`: its group's, the drag-free z loop's own
/// crossover if the scenario sets one.
pub fn loop_design(
    control: &dfacs_scenario::Control,
    cmd: Command,
    group: LoopGroup,
) -> (f64, dfacs_scenario::LoopDesign) {
    match group {
        LoopGroup::Attitude => (control.attitude_bandwidth_hz, control.attitude_design),
        LoopGroup::DragFree if cmd == Command::FZ => {
            (control.drag_free_z_hz(), control.drag_free_design)
        }
        LoopGroup::DragFree => (control.drag_free_bandwidth_hz, control.drag_free_design),
        LoopGroup::Suspension => (control.suspension_bandwidth_hz, control.suspension_design),
    }
}

/// The lowest corner of any loop's design, Hz: per loop the smaller of its
/// integral corner and its lead zero `w_c / sqrt(r)`, below the crossover
/// (a closed-loop pole sits near each, the slowest modes of the loop; the
/// suspension integral corner, 0.15 mHz, in the paper's design).
pub fn slowest_design_corner_hz(control: &dfacs_scenario::Control) -> f64 {
    LOOPS
        .iter()
        .map(|&(cmd, group)| {
            let (bw, design) = loop_design(control, cmd, group);
            design.integral_fraction.min(1.0 / design.lead_ratio.sqrt()) * bw
        })
        .fold(f64::INFINITY, f64::min)
}

/// SI unit of a closed-loop output, by its name ([`ClosedLoop::outputs`]):
/// `m` or `rad` for sensor readings, control coordinates (`ctrl_F_*` are
/// positions, `ctrl_N_*` angles) and true coordinates, `N` or `N m` for
/// commands, loop actuations and cross-talk forces, `m/s^2` for TM
/// accelerations. `None` for a name that is no output.
pub fn output_unit(name: &str) -> Option<&'static str> {
    let angle_or_length = |coordinate: &str| match coordinate {
        "x" | "y" | "z" => Some("m"),
        "theta" | "eta" | "phi" | "Theta" | "H" | "Phi" => Some("rad"),
        _ => None,
    };
    let command = |cmd: &str| {
        let (kind, axis) = cmd.split_once('_')?;
        let valid_axis = matches!(axis, "X" | "Y" | "Z")
            || (axis.len() == 2
                && matches!(&axis[..1], "x" | "y" | "z")
                && matches!(&axis[1..], "1" | "2"));
        match (kind, valid_axis) {
            ("F", true) => Some(("N", "m")),
            ("N", true) => Some(("N m", "rad")),
            _ => None,
        }
    };
    if let Some(sensor) = name
        .strip_suffix("_ifo")
        .or_else(|| name.strip_suffix("_grs"))
    {
        let coordinate = sensor.strip_suffix(['1', '2'])?;
        return angle_or_length(coordinate);
    }
    if let Some(angle) = name.strip_suffix("_ldws") {
        return matches!(angle, "Theta" | "H" | "Phi").then_some("rad");
    }
    if let Some(cmd) = name.strip_prefix("ctrl_") {
        return command(cmd).map(|(_, coordinate)| coordinate);
    }
    if let Some(cmd) = name.strip_prefix("act_") {
        return command(cmd).map(|(effort, _)| effort);
    }
    if let Some(force) = name.strip_prefix("xtalk_") {
        return matches!(force, "F_x1" | "F_x2").then_some("N");
    }
    if let Some(rest) = name
        .strip_prefix("tm1_")
        .or_else(|| name.strip_prefix("tm2_"))
    {
        if let Some(axis) = rest.strip_prefix("acc_") {
            return matches!(axis, "x" | "y").then_some("m/s^2");
        }
        return angle_or_length(rest);
    }
    if let Some(angle) = name.strip_prefix("sc_") {
        return matches!(angle, "Theta" | "H" | "Phi").then_some("rad");
    }
    command(name).map(|(effort, _)| effort)
}

/// Eigenvalues of a real square matrix, by faer's Hessenberg-QR
/// eigenvalue solver (nalgebra's real Schur iteration does not converge on
/// the closed loop, whose states mix m, rad and controller units).
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, String> {
    let n = a.nrows();
    let m = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    Ok(m.eigenvalues()
        .map_err(|e| format!("the Hessenberg QR iteration does not converge ({e:?})"))?
        .into_iter()
        .map(|z| Complex::new(z.re, z.im))
        .collect())
}
