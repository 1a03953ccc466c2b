//! A Foxglove layout for dfacs logs: `foxglove-layout.json`, written next to
//! every run's MCAP logs.
//!
//! Load it in Foxglove with *Layouts -> Import from file*, then open any of
//! the run's `.mcap` files (one per scheme, all with the same topics). Four
//! tabs of plots, each series labelled with its unit:
//!
//! 1. **Suspension**: both test masses' suspension forces and torques
//!    (`/dfacs/commands`);
//! 2. **TM jitter**: both test masses' position and attitude in their
//!    housings (`/dfacs/tm1`, `/dfacs/tm2`);
//! 3. **S/C**: the spacecraft attitude against the target frame, the
//!    micro-thrust forces and torques, and the run's events
//!    (`/dfacs/events`, a Log panel);
//! 4. **Injections**: the injected forces, torques and guidance attitude.
//!
//! Every message path is `<topic>.<field>` with a field of [`crate::mcap`]'s
//! label lists, which a test checks.

use serde_json::{json, Value};

use crate::mcap::{
    COMMAND_LABELS, EVENTS_TOPIC, INJECTION_LABELS, SPACECRAFT_LABELS, TEST_MASS_LABELS,
};

/// File name of the layout in a run's folder.
pub const LAYOUT_FILE: &str = "foxglove-layout.json";

/// One plot: its title and `(topic, field, unit)` series.
struct Plot {
    id: String,
    title: String,
    series: Vec<(&'static str, &'static str, &'static str)>,
}

/// The plot panels of `title` over `fields` of `topic`, all of `unit`.
fn plot(
    id: &str,
    title: &str,
    topic: &'static str,
    fields: &[&'static str],
    unit: &'static str,
) -> Plot {
    Plot {
        id: format!("Plot!{id}"),
        title: title.to_string(),
        series: fields.iter().map(|f| (topic, *f, unit)).collect(),
    }
}

impl Plot {
    fn config(&self) -> Value {
        let paths: Vec<Value> = self
            .series
            .iter()
            .map(|(topic, field, unit)| {
                json!({
                    "value": format!("{topic}.{field}"),
                    "enabled": true,
                    "timestampMethod": "receiveTime",
                    "label": format!("{field} ({unit})"),
                })
            })
            .collect();
        json!({
            "title": self.title,
            "paths": paths,
            "showXAxisLabels": true,
            "showYAxisLabels": true,
            "showLegend": true,
            "legendDisplay": "floating",
            "showPlotValuesInLegend": true,
            "isSynced": true,
            "xAxisVal": "timestamp",
            "sidebarDimension": 240,
        })
    }
}

/// A mosaic of `ids` split evenly, `direction` `row` or `column`.
fn split(ids: &[Value], direction: &str) -> Value {
    match ids {
        [] => Value::Null,
        [one] => one.clone(),
        _ => {
            let (a, b) = ids.split_at(ids.len() / 2);
            json!({
                "first": split(a, direction),
                "second": split(b, direction),
                "direction": direction,
                "splitPercentage": 100.0 * a.len() as f64 / ids.len() as f64,
            })
        }
    }
}

/// A 2 x 2 grid of four panel ids (two rows of two).
fn grid(ids: [&str; 4]) -> Value {
    let ids: Vec<Value> = ids.iter().map(|i| json!(i)).collect();
    split(
        &[split(&ids[..2], "row"), split(&ids[2..], "row")],
        "column",
    )
}

/// The panels of the layout, in tab order.
fn plots() -> Vec<(&'static str, Vec<Plot>)> {
    let c = &COMMAND_LABELS;
    let tm = &TEST_MASS_LABELS;
    let inj = &INJECTION_LABELS;
    vec![
        (
            "Suspension",
            vec![
                plot(
                    "tm1f",
                    "TM1 suspension force",
                    "/dfacs/commands",
                    &c[6..9],
                    "N",
                ),
                plot(
                    "tm1n",
                    "TM1 suspension torque",
                    "/dfacs/commands",
                    &c[9..12],
                    "N m",
                ),
                plot(
                    "tm2f",
                    "TM2 suspension force",
                    "/dfacs/commands",
                    &c[12..15],
                    "N",
                ),
                plot(
                    "tm2n",
                    "TM2 suspension torque",
                    "/dfacs/commands",
                    &c[15..18],
                    "N m",
                ),
            ],
        ),
        (
            "TM jitter",
            vec![
                plot(
                    "tm1x",
                    "TM1 position in its housing",
                    "/dfacs/tm1",
                    &tm[..3],
                    "m",
                ),
                plot(
                    "tm1a",
                    "TM1 attitude in its housing",
                    "/dfacs/tm1",
                    &tm[3..],
                    "rad",
                ),
                plot(
                    "tm2x",
                    "TM2 position in its housing",
                    "/dfacs/tm2",
                    &tm[..3],
                    "m",
                ),
                plot(
                    "tm2a",
                    "TM2 attitude in its housing",
                    "/dfacs/tm2",
                    &tm[3..],
                    "rad",
                ),
            ],
        ),
        (
            "S/C",
            vec![
                plot(
                    "sca",
                    "S/C attitude against the target frame",
                    "/dfacs/spacecraft",
                    &SPACECRAFT_LABELS,
                    "rad",
                ),
                plot(
                    "scf",
                    "Micro-thrust force",
                    "/dfacs/commands",
                    &c[3..6],
                    "N",
                ),
                plot(
                    "scn",
                    "Micro-thrust torque",
                    "/dfacs/commands",
                    &c[..3],
                    "N m",
                ),
            ],
        ),
        (
            "Injections",
            vec![
                plot(
                    "injf",
                    "Injected forces",
                    "/dfacs/injections",
                    &[&inj[3..9], &inj[12..15]].concat(),
                    "N",
                ),
                plot(
                    "injn",
                    "Injected torques",
                    "/dfacs/injections",
                    &[&inj[..3], &inj[9..12], &inj[15..18]].concat(),
                    "N m",
                ),
                plot(
                    "injg",
                    "Guidance attitude",
                    "/dfacs/injections",
                    &inj[18..],
                    "rad",
                ),
            ],
        ),
    ]
}

/// The layout, as Foxglove's layout JSON (`configById`, `layout`, ...).
pub fn layout() -> Value {
    let mut config = serde_json::Map::new();
    let mut tabs = Vec::new();
    let log_id = "RosOut!events";
    for (title, panels) in plots() {
        for p in &panels {
            config.insert(p.id.clone(), p.config());
        }
        let ids: Vec<&str> = panels.iter().map(|p| p.id.as_str()).collect();
        let layout = match ids.as_slice() {
            [a, b, c, d] => grid([a, b, c, d]),
            // The S/C tab: three plots and the events' Log panel.
            [a, b, c] if title == "S/C" => grid([a, b, c, log_id]),
            other => split(
                &other.iter().map(|i| json!(i)).collect::<Vec<_>>(),
                "column",
            ),
        };
        tabs.push(json!({ "title": title, "layout": layout }));
    }
    config.insert(
        log_id.to_string(),
        json!({
            "searchTerms": [],
            "minLogLevel": 1,
            "topicToRender": EVENTS_TOPIC,
        }),
    );
    let tab_id = "Tab!dfacs";
    config.insert(
        tab_id.to_string(),
        json!({ "activeTabIdx": 0, "tabs": tabs }),
    );
    json!({
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "linkedGlobalVariables": [],
        "playbackConfig": { "speed": 1.0 },
        "layout": tab_id,
    })
}

/// Every `(topic, field)` a plot of the layout reads.
pub fn layout_paths() -> Vec<(&'static str, &'static str)> {
    plots()
        .iter()
        .flat_map(|(_, panels)| panels.iter().flat_map(|p| p.series.iter()))
        .map(|(topic, field, _)| (*topic, *field))
        .collect()
}

/// The layout's file text (pretty JSON, a final newline).
pub fn layout_text() -> String {
    let mut text = serde_json::to_string_pretty(&layout()).expect("a JSON value serialises");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mcap::TOPICS;

    #[test]
    fn every_plotted_path_is_a_logged_field_and_every_panel_is_placed() {
        let paths = layout_paths();
        assert!(paths.len() >= 40, "{}", paths.len());
        for (topic, field) in &paths {
            let (_, _, labels) = TOPICS
                .iter()
                .find(|(t, _, _)| t == topic)
                .unwrap_or_else(|| panic!("{topic} is not a logged topic"));
            assert!(labels.contains(field), "{topic}.{field}");
        }
        // Every panel of configById appears once in the tab tree, and the
        // tree names no panel without a config.
        let l = layout();
        let config = l["configById"].as_object().unwrap();
        let tree = serde_json::to_string(&l["configById"]["Tab!dfacs"]["tabs"]).unwrap();
        for id in config.keys().filter(|k| !k.starts_with("Tab!")) {
            assert_eq!(tree.matches(&format!("\"{id}\"")).count(), 1, "{id}");
        }
        assert_eq!(l["layout"], "Tab!dfacs");
    }
}
