//! What every summary says of the scenario it ran: enough to find the file
//! and to tell whether a re-run used the same one.

use dfacs_scenario::Scenario;
use serde::{Deserialize, Serialize};

use crate::error::Result;

/// The scenario block of a `summary.json`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScenarioRecord {
    /// The scenario's name.
    pub name: String,
    /// Where it was read from (a path, or `embedded nominal scenario`).
    pub source: String,
    /// [`Scenario::hash`] of the text the run used (edits included).
    pub hash: String,
    /// The edits applied to the file (`geometry.opening_angle_deg = 62.0`);
    /// absent when there are none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<String>,
}

impl ScenarioRecord {
    /// The record of `scenario`.
    pub fn of(scenario: &Scenario) -> ScenarioRecord {
        ScenarioRecord {
            name: scenario.name().to_string(),
            source: scenario.source().to_string(),
            hash: scenario.hash(),
            overrides: scenario
                .overrides()
                .iter()
                .map(ToString::to_string)
                .collect(),
        }
    }
}

/// `report` as a `summary.json` file's bytes: pretty-printed with the keys
/// of every object in sorted order (the same file for the same report,
/// whatever the struct's field order), then a newline.
pub fn summary_json<T: Serialize>(report: &T) -> Result<Vec<u8>> {
    let value = serde_json::to_value(report)?;
    Ok((serde_json::to_string_pretty(&value)? + "\n").into_bytes())
}
