//! The linearised 18-degree-of-freedom LISA DFACS closed loop: the plant in
//! relative coordinates ([`plant`]), exact ZOH discretisation
//! ([`discrete`]), SISO stabilisers and the MIMO controller of a scheme
//! ([`control`], [`closed_loop`]), and the closed loop as one discrete state
//! space with named inputs and outputs, its stability and its frequency
//! response ([`response`]). Time-domain stepping ([`stepping`]) runs the
//! loop's factor chain compiled to a straight-line program ([`program`])
//! for many realisations at once in SIMD lanes, on one loop or on one loop
//! per realisation (dispersed campaigns); the noise and sines that drive it
//! come from [`drive`]; a run stops promptly when the [`Cancel`] token its
//! caller watches is set ([`cancel`]).
//!
//! ```
//! use dfacs_dynamics::ClosedLoop;
//! use dfacs_geometry::SchemeKind;
//! use dfacs_scenario::Scenario;
//!
//! let cl = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Optimal)?;
//! assert!(cl.worst_eigenvalue().unwrap().norm() < 1.0);
//! let (inj, fy1) = (cl.input("inj_F_X")?, cl.output("F_y1")?);
//! // The optimal suspension does not respond to a S/C force.
//! let h = cl.frequency_response(&[inj], &[fy1], 0.01)[(0, 0)];
//! assert!(h.norm() < 1e-12);
//! # Ok::<(), dfacs_dynamics::DynamicsError>(())
//! ```

pub mod cancel;
pub mod closed_loop;
pub mod control;
pub mod discrete;
pub mod drive;
pub mod margins;
pub mod plant;
pub mod program;
pub mod response;
pub mod signal;
pub mod stepping;

pub use cancel::{Cancel, CANCEL_CHECK_STEPS};
pub use closed_loop::{
    eigenvalues, loop_design, output_unit, slowest_design_corner_hz, ClosedLoop, Controller,
    LoopGroup, LoopStructure, LOOPS,
};
pub use drive::{generator, GeneratorFn, ScenarioDrive, Sine};
pub use margins::{loop_margins, LoopMargins};
pub use program::Program;
pub use response::ResponseMap;
pub use signal::{Attitude, LoopOutput};
pub use stepping::{DenseStepper, InputSource, OutputSink, Recorder, SinkError, Stepper};

/// Errors of model assembly and analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// The closed loop has an eigenvalue on or outside the unit circle.
    #[error(
        "the {scheme} closed loop is unstable: worst eigenvalue |z| = {magnitude:.12} \
         at {freq_hz:.4e} Hz, in the {group} loops"
    )]
    Unstable {
        /// |z| of the worst eigenvalue.
        magnitude: f64,
        /// Its frequency, |arg z| / (2 pi dt).
        freq_hz: f64,
        /// The loop group whose controller states dominate its eigenvector.
        group: String,
        /// The scheme.
        scheme: &'static str,
        /// The worst eigenvalue itself (`magnitude` is its modulus).
        eigenvalue: nalgebra::Complex<f64>,
    },
    /// A numerical method failed (an eigenvalue iteration that does not
    /// converge, a state matrix that is not finite).
    #[error("{0}")]
    Numerical(String),
    /// A noise generator could not be built from the scenario.
    #[error("noise: {0}")]
    Noise(String),
    /// A scheme the controller cannot be built from.
    #[error("scheme: {0}")]
    Scheme(String),
    /// A non-finite value appeared while stepping.
    #[error("non-finite value in output `{output}` at step {step}")]
    NonFinite {
        /// The step index.
        step: u64,
        /// The output that went non-finite.
        output: String,
    },
    /// An output sink stopped the run (a log that cannot be written, ...).
    #[error("step {step}: {message}")]
    Sink {
        /// The step whose outputs the sink refused.
        step: u64,
        /// The sink's message.
        message: String,
    },
    /// A run stopped because the token its thread watches was set
    /// ([`Cancel::watch`]); the stepper holds the state of `step`.
    #[error("cancelled at step {step}")]
    Cancelled {
        /// The first step not run.
        step: u64,
    },
    /// Loops asked to step together ([`Stepper::for_loops`]) whose
    /// structures differ.
    #[error("realisation {realization}'s loop cannot step beside realisation 0's: {why}")]
    Structure {
        /// The first realisation whose loop differs from realisation 0's.
        realization: usize,
        /// What differs.
        why: String,
    },
    /// A signal name that does not exist.
    #[error("unknown {kind} `{name}`")]
    UnknownSignal {
        /// "input" or "output".
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
}
