//! E8 `dfacs opening-angle`: the optimal scheme built for the scenario's
//! `scheme_angle_deg` (60 deg) on plants at the `plant_angles_deg`, against
//! the simple scheme on the same plant. The isolation residual of each
//! suspension output is the largest, over the S/C force and torque sines of
//! E1 and E2, of `|H_optimal| / |H_simple|` from the closed-loop frequency
//! response (exact); with the scheme rebuilt for the true angle it is zero
//! to rounding. The on-board attitude determination assumes the scheme's
//! angle too. Paper: about 2 % at +/-1 deg.

use crate::error::Result;
use dfacs_dynamics::ClosedLoop;
use dfacs_geometry::SchemeKind;
use serde::Serialize;

use dfacs_output::write_whole;
use dfacs_scenario::{Override, Scenario};

use crate::injection::{RunStatus, SUSPENSION_OUTPUTS};
use crate::record::{summary_json, ScenarioRecord};
use crate::run::RunConfig;
use crate::Output;

/// One suspension output's isolation residual on one plant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResidualRow {
    /// The angle the scheme was built for, deg (absent for the rebuilt scheme).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scheme_angle_deg: Option<f64>,
    /// The plant's opening angle, deg.
    pub plant_angle_deg: f64,
    /// The suspension output (`F_y1`).
    pub output: Output,
    /// Worst `|H(scheme)| / |H(simple)|` over the injections.
    pub residual: f64,
}

/// One injected line of the residual.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InjectionRecord {
    /// The closed-loop input (`inj_F_X`).
    pub input: String,
    /// Its frequency, Hz.
    pub freq_hz: f64,
}

/// E8's report: `summary.json` is its serialisation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OpeningAngleReport {
    /// `opening-angle`.
    pub experiment: String,
    /// Always complete (no time domain).
    pub status: RunStatus,
    /// The scenario run.
    pub scenario: ScenarioRecord,
    /// The lines the residual is the worst over.
    pub injections: Vec<InjectionRecord>,
    /// The scheme built for `scheme_angle_deg` on every plant angle.
    pub residuals: Vec<ResidualRow>,
    /// The scheme rebuilt for each plant's own angle (zero to rounding).
    pub rebuilt_for_plant_angle: Vec<ResidualRow>,
    /// The paper's figure.
    pub paper: String,
}

impl OpeningAngleReport {
    /// The row of largest residual among `rows` at `angles` (deg) whose
    /// output is one of `outputs`; `None` if no row matches. A NaN residual
    /// counts as the largest (it sorts last).
    pub fn worst<'a>(
        rows: &'a [ResidualRow],
        angles: &[f64],
        outputs: &[Output],
    ) -> Option<&'a ResidualRow> {
        rows.iter()
            .filter(|r| {
                angles.iter().any(|a| (r.plant_angle_deg - a).abs() < 1e-9)
                    && outputs.contains(&r.output)
            })
            .max_by(|a, b| a.residual.total_cmp(&b.residual))
    }
}

/// The lines the residual is the worst over: the S/C force and torque
/// sines of E1 and E2, as (closed-loop input, Hz).
pub fn residual_injections(scenario: &Scenario) -> Vec<(String, f64)> {
    let ex = scenario.experiments();
    let forces = ["X", "Y", "Z"]
        .iter()
        .zip(ex.force_injection.freq_hz)
        .map(|(axis, f)| (format!("inj_F_{axis}"), f));
    let torques = ["X", "Y", "Z"]
        .iter()
        .zip(ex.torque_injection.freq_hz)
        .map(|(axis, f)| (format!("inj_N_{axis}"), f));
    forces.chain(torques).collect()
}

/// Worst `|H(scheme)| / |H(simple)|` of `output` over the injections.
pub fn residual(
    scheme: &ClosedLoop,
    simple: &ClosedLoop,
    output: &str,
    injections: &[(String, f64)],
) -> Result<f64> {
    let mut worst: f64 = 0.0;
    for (input, freq_hz) in injections {
        let h = |cl: &ClosedLoop| -> Result<f64> {
            Ok(
                cl.frequency_response(&[cl.input(input)?], &[cl.output(output)?], *freq_hz)[(0, 0)]
                    .norm(),
            )
        };
        let (num, den) = (h(scheme)?, h(simple)?);
        if den > 0.0 {
            worst = worst.max(num / den);
        }
    }
    Ok(worst)
}

/// Runs the experiment.
pub fn run(scenario: &Scenario, config: &RunConfig) -> Result<OpeningAngleReport> {
    let c = config;
    let ex = scenario.experiments();
    if ex.plant_angles_deg.is_empty() {
        return Err(scenario
            .refuse(
                "experiments.opening_angle.plant_angles_deg",
                "[]",
                "empty: expected at least one plant angle",
            )
            .into());
    }
    // The folder's old files go at the first write, after every check.
    let _out = c.open_out("opening-angle")?;
    let injections = residual_injections(scenario);
    // The model the schemes are built from, and each true plant: the
    // scenario at the scheme's and at the plant's opening angle (edits of
    // one key, housings kept).
    let at_angle = |angle: f64, origin: &str| {
        scenario.with_overrides(&[Override::new("geometry.opening_angle_deg", angle).by(origin)])
    };
    let model = at_angle(
        ex.scheme_angle_deg,
        "experiments.opening_angle.scheme_angle_deg",
    )?;
    let mut residuals = Vec::new();
    let mut exact = Vec::new();
    let mut csv = String::from("plant_angle_deg,output,residual,residual_rebuilt\n");
    for &angle in &ex.plant_angles_deg {
        let plant = at_angle(angle, "experiments.opening_angle.plant_angles_deg")?;
        let cl_opt = ClosedLoop::with_model(&plant, &model, SchemeKind::Optimal)?;
        let cl_sim = ClosedLoop::with_model(&plant, &model, SchemeKind::Simple)?;
        // Rebuilt for the true angle: the plant is its own model.
        let cl_exact = ClosedLoop::new(&plant, SchemeKind::Optimal)?;
        let cl_sim_exact = ClosedLoop::new(&plant, SchemeKind::Simple)?;
        for output in SUSPENSION_OUTPUTS {
            let label = output.label();
            let r = residual(&cl_opt, &cl_sim, label, &injections)?;
            let r_exact = residual(&cl_exact, &cl_sim_exact, label, &injections)?;
            residuals.push(ResidualRow {
                scheme_angle_deg: Some(ex.scheme_angle_deg),
                plant_angle_deg: angle,
                output,
                residual: r,
            });
            exact.push(ResidualRow {
                scheme_angle_deg: None,
                plant_angle_deg: angle,
                output,
                residual: r_exact,
            });
            csv.push_str(&format!("{angle},{label},{r:e},{r_exact:e}\n"));
        }
    }
    if let Some(out) = c.out.as_deref() {
        write_whole(&out.join("residuals.csv"), csv.as_bytes())?;
    }
    let report = OpeningAngleReport {
        experiment: "opening-angle".to_string(),
        status: RunStatus::Complete,
        scenario: ScenarioRecord::of(scenario),
        injections: injections
            .iter()
            .map(|(input, freq_hz)| InjectionRecord {
                input: input.clone(),
                freq_hz: *freq_hz,
            })
            .collect(),
        residuals,
        rebuilt_for_plant_angle: exact,
        paper: "about 2 % at +/-1 deg".to_string(),
    };
    if let Some(out) = c.out.as_deref() {
        write_whole(&out.join("summary.json"), &summary_json(&report)?)?;
    }
    Ok(report)
}
