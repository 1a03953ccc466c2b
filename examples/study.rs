//! A study built on dfacs as a library, in memory (it writes no file):
//! what does a lighter spacecraft (600 kg instead of 2000 kg) do to the
//! case for the isolating scheme?
//!
//! 1. the nominal scenario, the S/C mass set through the validated edit;
//! 2. the exact F_y1 noise budgets of the simple and optimal schemes
//!    (degraded thrust noise), their 10-100 mHz RMS ratio;
//! 3. E1 (force injection) on both schemes, read off its report by
//!    scheme, output and axis (typed keys: a misspelt one does not compile);
//! 4. a 16-realisation campaign on the edited scenario value (the opening
//!    angle and the thrust floor dispersed), its metrics read by name;
//! 5. a misspelt key refused with an error a program can match.
//!
//! `cargo run --release --example study`; `cargo test` runs it too.

use anyhow::{bail, ensure, Result};
use dfacs::experiments::budget::{self, BudgetConfig};
use dfacs::experiments::{force_injection, Axis, Output, RunConfig, Silent};
use dfacs::geometry::SchemeKind;
use dfacs::montecarlo::{self, CampaignConfig, Metric};
use dfacs::scenario::{ErrorKind, Override, Scenario, ScenarioError};

/// The files of the working directory (where a run's default `out` would
/// go), to show that the study wrote none.
fn listing() -> Vec<std::path::PathBuf> {
    let mut all: Vec<_> = std::fs::read_dir(".")
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    all.sort();
    all
}

fn main() -> Result<()> {
    let before = listing();

    // 1. A 600 kg spacecraft: an edit, validated like a file.
    let nominal = Scenario::nominal();
    let light =
        nominal.with_overrides(&[Override::new("spacecraft.mass_kg", 600.0).by("study")])?;
    println!(
        "scenario `{}` with {}: {} kg ({})",
        light.name(),
        light.overrides()[0],
        light.spacecraft().mass_kg,
        light.hash()
    );

    // 2. The exact F_y1 budgets, 10-100 mHz.
    let band_rms = |scheme: SchemeKind| -> Result<f64> {
        let config = BudgetConfig {
            degraded: true,
            ..BudgetConfig::of(Output::F_y1, scheme)
        };
        Ok(budget::compute(&light, &config)?.band_rms(0.01, 0.1))
    };
    let (simple, optimal) = (
        band_rms(SchemeKind::Simple)?,
        band_rms(SchemeKind::Optimal)?,
    );
    let ratio = optimal / simple;
    println!(
        "F_y1 10-100 mHz RMS, degraded thrust: simple {simple:.3e} N, optimal {optimal:.3e} N, \
         optimal/simple {ratio:.3}"
    );
    ensure!(
        ratio.is_finite() && ratio < 1.0,
        "at 600 kg S/C jitter sets F_y1: the isolating scheme must lower it (ratio {ratio})"
    );

    // 3. E1 on both schemes, 2000 s analysed, in memory.
    let e1_scenario = light.with_overrides(&[Override::new(
        "experiments.force_injection.duration_s",
        2000.0,
    )])?;
    let config = RunConfig {
        schemes: Some(vec![SchemeKind::Simple, SchemeKind::Optimal]),
        ..RunConfig::default()
    };
    let e1 = force_injection::EXPERIMENT.run(&e1_scenario, &config, &Silent)?;
    for scheme in [SchemeKind::Simple, SchemeKind::Optimal] {
        let Some(line) = e1
            .output(scheme, Output::F_y1)
            .and_then(|o| o.line(Axis::Y))
        else {
            bail!("E1 analysed no F_y1 line for {scheme}");
        };
        println!(
            "E1 {scheme}: F_y1 at the {} mHz Y line {:.2}x its floor (exact response {:.2e} N)",
            1e3 * line.freq_hz,
            line.peak_to_floor,
            line.analytic_amplitude
        );
    }
    let exact = |scheme: SchemeKind| {
        e1.output(scheme, Output::F_y1)
            .and_then(|o| o.line(Axis::Y))
            .map_or(f64::NAN, |l| l.analytic_amplitude)
    };
    ensure!(
        exact(SchemeKind::Optimal) < 1e-9 * exact(SchemeKind::Simple),
        "the optimal scheme isolates F_y1 from the S/C force"
    );

    // 4. A campaign on the edited scenario value: one more edit adds it.
    let campaign = toml::toml! {
        seed = 2026
        work = ["budget_rms", "isolation_residual"]
        outputs = ["F_y1"]
        band_hz = [0.01, 0.1]
        degraded = true
        frequency_points = 60
        [[dispersion]]
        path = "geometry.opening_angle_deg"
        distribution = "uniform"
        low = 59.0
        high = 61.0
        [[dispersion]]
        path = "noise.thrust.force_floor_n_per_sqrt_hz[1]"
        distribution = "log_uniform"
        low = 1.0e-7
        high = 4.0e-7
    };
    let with_campaign = light.with_overrides(&[Override::serialized("montecarlo", &campaign)?])?;
    let outcome = montecarlo::run(&CampaignConfig::of(with_campaign, 16), &Silent)?;
    ensure!(outcome.failures().count() == 0, "every realisation runs");
    for name in [
        Metric::BudgetRms(Output::F_y1.into()),
        Metric::IsolationResidual,
    ] {
        let Some(values) = outcome.metric(name) else {
            bail!("the campaign has no metric {name}");
        };
        let mut values: Vec<f64> = values.into_iter().flatten().collect();
        values.sort_by(f64::total_cmp);
        println!(
            "campaign: {name} over {} realisations, median {:.3e} {} (min {:.3e}, max {:.3e})",
            values.len(),
            values[values.len() / 2],
            outcome.metric_unit(name).unwrap_or(""),
            values[0],
            values[values.len() - 1]
        );
    }
    let angles = outcome
        .param("geometry.opening_angle_deg")
        .unwrap_or_default();
    ensure!(
        angles.len() == 16
            && angles
                .iter()
                .all(|a| a.is_some_and(|a| (59.0..61.0).contains(&a))),
        "the applied angles are the drawn ones: {angles:?}"
    );

    // 5. A misspelt key: refused, and the error says what and where.
    match light.with_overrides(&[Override::new("spacecraft.mas_kg", 600.0).by("study")]) {
        Err(ScenarioError {
            kind: ErrorKind::UnknownKey,
            key: Some(key),
            message,
            ..
        }) => println!("refused as expected: `{key}`: {message}"),
        Err(other) => bail!("a misspelt key is an unknown key, not: {other}"),
        Ok(_) => bail!("a misspelt key must be refused"),
    }

    ensure!(listing() == before, "the study wrote no file");
    println!("no file written");
    Ok(())
}
