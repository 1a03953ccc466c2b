//! E8 `dfacs opening-angle`: the optimal scheme built for the scenario's
//! `scheme_angle_deg` (60 deg) on plants at the `plant_angles_deg`, against
//! the simple scheme on the same plant. The isolation residual of each
//! suspension output is the largest, over the S/C force and torque sines of
//! E1 and E2, of `|H_optimal| / |H_simple|` from the closed-loop frequency
//! response (exact); with the scheme rebuilt for the true angle it is zero
//! to rounding. The on-board attitude determination assumes the scheme's
//! angle too. Paper: about 2 % at +/-1 deg.

use anyhow::{bail, Result};
use dfacs_dynamics::ClosedLoop;
use dfacs_geometry::{Scheme, SchemeKind};
use serde_json::json;

use dfacs_output::{prepare_out_dir, write_whole};
use dfacs_scenario::Scenario;

use crate::injection::SUSPENSION_OUTPUTS;
use crate::run::RunConfig;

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
pub fn run(scenario: &Scenario, config: &RunConfig) -> Result<()> {
    let c = config;
    prepare_out_dir(&c.out)?;
    let ex = &scenario.experiments;
    let design = scenario
        .geometry
        .with_opening_angle_deg(ex.scheme_angle_deg)?;
    if ex.plant_angles_deg.is_empty() {
        bail!(
            "{}: experiments.opening_angle.plant_angles_deg is empty",
            scenario.source
        );
    }
    let mut injections: Vec<(String, f64)> = Vec::new();
    for (axis, f) in ["X", "Y", "Z"].iter().zip(ex.force_injection.freq_hz) {
        injections.push((format!("inj_F_{axis}"), f));
    }
    for (axis, f) in ["X", "Y", "Z"].iter().zip(ex.torque_injection.freq_hz) {
        injections.push((format!("inj_N_{axis}"), f));
    }
    let optimal = Scheme::build(SchemeKind::Optimal, &design);
    let simple = Scheme::build(SchemeKind::Simple, &design);
    let mut residuals = Vec::new();
    let mut exact = Vec::new();
    let mut csv = String::from("plant_angle_deg,output,residual,residual_rebuilt\n");
    for &angle in &ex.plant_angles_deg {
        let plant = design.with_opening_angle_deg(angle)?;
        let cl_opt = ClosedLoop::with_scheme(scenario, &optimal, &plant)?;
        let cl_sim = ClosedLoop::with_scheme(scenario, &simple, &plant)?;
        let rebuilt = Scheme::build(SchemeKind::Optimal, &plant);
        let cl_exact = ClosedLoop::with_scheme(scenario, &rebuilt, &plant)?;
        let cl_sim_exact =
            ClosedLoop::with_scheme(scenario, &Scheme::build(SchemeKind::Simple, &plant), &plant)?;
        for (label, output, _) in SUSPENSION_OUTPUTS {
            let r = residual(&cl_opt, &cl_sim, output, &injections)?;
            let r_exact = residual(&cl_exact, &cl_sim_exact, output, &injections)?;
            residuals.push(json!({
                "scheme_angle_deg": ex.scheme_angle_deg,
                "plant_angle_deg": angle,
                "output": label,
                "residual": r,
            }));
            exact.push(json!({
                "plant_angle_deg": angle,
                "output": label,
                "residual": r_exact,
            }));
            csv.push_str(&format!("{angle},{label},{r:e},{r_exact:e}\n"));
        }
    }
    write_whole(&c.out.join("residuals.csv"), csv.as_bytes())?;
    let summary = json!({
        "experiment": "opening-angle",
        "status": "complete",
        "scenario": crate::record::ScenarioRecord::of(scenario),
        "injections": injections.iter().map(|(i, f)| json!({ "input": i, "freq_hz": f })).collect::<Vec<_>>(),
        "residuals": residuals,
        "rebuilt_for_plant_angle": exact,
        "paper": "about 2 % at +/-1 deg",
    });
    write_whole(
        &c.out.join("summary.json"),
        (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
    )
}
