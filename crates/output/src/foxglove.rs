//! A Foxglove layout for dfacs logs: `foxglove-layout.json`, written next to
//! every run's MCAP logs.
//!
//! Load it in Foxglove with *Layouts -> Import from file*, then open any of
//! the run's `.mcap` files (one per scheme, all with the same topics). Tabs
//! of plots, each series labelled with its unit ([`crate::mcap::field_unit`]):
//!
//! 1. **Suspension**: both test masses' suspension forces and torques
//!    (`/dfacs/commands`);
//! 2. **TM jitter**: both test masses' position and attitude in their
//!    housings (`/dfacs/tm1`, `/dfacs/tm2`);
//! 3. **S/C**: the spacecraft attitude against the target frame, the
//!    micro-thrust forces and torques, and the run's events
//!    (`/dfacs/events`, a Log panel);
//! 4. **Sensors**: the IFO, GRS and LDWS readings (`/dfacs/sensors`);
//! 5. **Control errors**: the controllers' inputs (`/dfacs/control_errors`);
//! 6. **Injections**: the inputs the run injects a sine on, and only
//!    those (the others are zero by construction); no tab when it injects
//!    none.
//!
//! Every message path is `<topic>.<field>` with a field of [`crate::mcap`]'s
//! label lists, which a test checks.

use serde_json::{json, Value};

use crate::mcap::{
    field_unit, COMMAND_LABELS, CONTROL_ERROR_LABELS, EVENTS_TOPIC, INJECTION_LABELS,
    SENSOR_LABELS, SPACECRAFT_LABELS, TEST_MASS_LABELS,
};

/// File name of the layout in a run's folder.
pub const LAYOUT_FILE: &str = "foxglove-layout.json";

/// One plot: its title and `(topic, field, unit)` series.
struct Plot {
    id: String,
    title: String,
    series: Vec<(&'static str, &'static str, &'static str)>,
}

/// The plot panel `title` over `fields` of `topic`, each labelled with
/// its unit.
fn plot(id: &str, title: &str, topic: &'static str, fields: &[&'static str]) -> Plot {
    Plot {
        id: format!("Plot!{id}"),
        title: title.to_string(),
        series: fields
            .iter()
            .map(|f| (topic, *f, field_unit(topic, f).unwrap_or("?")))
            .collect(),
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

/// The panels of the layout, in tab order, for a run that injects sines
/// on the inputs `injected` (labels of [`INJECTION_LABELS`]).
fn plots(injected: &[&str]) -> Vec<(&'static str, Vec<Plot>)> {
    let c = &COMMAND_LABELS;
    let tm = &TEST_MASS_LABELS;
    let inj = &INJECTION_LABELS;
    let se = &SENSOR_LABELS;
    let ce = &CONTROL_ERROR_LABELS;
    let mut tabs = vec![
        (
            "Suspension",
            vec![
                plot("tm1f", "TM1 suspension force", "/dfacs/commands", &c[6..9]),
                plot(
                    "tm1n",
                    "TM1 suspension torque",
                    "/dfacs/commands",
                    &c[9..12],
                ),
                plot(
                    "tm2f",
                    "TM2 suspension force",
                    "/dfacs/commands",
                    &c[12..15],
                ),
                plot(
                    "tm2n",
                    "TM2 suspension torque",
                    "/dfacs/commands",
                    &c[15..18],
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
                ),
                plot(
                    "tm1a",
                    "TM1 attitude in its housing",
                    "/dfacs/tm1",
                    &tm[3..],
                ),
                plot(
                    "tm2x",
                    "TM2 position in its housing",
                    "/dfacs/tm2",
                    &tm[..3],
                ),
                plot(
                    "tm2a",
                    "TM2 attitude in its housing",
                    "/dfacs/tm2",
                    &tm[3..],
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
                ),
                plot("scf", "Micro-thrust force", "/dfacs/commands", &c[3..6]),
                plot("scn", "Micro-thrust torque", "/dfacs/commands", &c[..3]),
            ],
        ),
        (
            "Sensors",
            vec![
                plot(
                    "ifox",
                    "IFO: TM1 and TM2 along x",
                    "/dfacs/sensors",
                    &[se[3], se[6]],
                ),
                plot(
                    "ifoa",
                    "IFO: TM angles",
                    "/dfacs/sensors",
                    &[se[4], se[5], se[7], se[8]],
                ),
                plot(
                    "grsx",
                    "GRS: TM positions",
                    "/dfacs/sensors",
                    &[&se[9..12], &se[15..18]].concat(),
                ),
                plot(
                    "grsa",
                    "GRS: TM angles; LDWS: S/C attitude",
                    "/dfacs/sensors",
                    &[&se[12..15], &se[18..21], &se[..3]].concat(),
                ),
            ],
        ),
        (
            "Control errors",
            vec![
                plot(
                    "cea",
                    "S/C attitude errors",
                    "/dfacs/control_errors",
                    &ce[..3],
                ),
                plot(
                    "cex",
                    "S/C drag-free errors",
                    "/dfacs/control_errors",
                    &ce[3..6],
                ),
                plot(
                    "cet",
                    "TM translation errors",
                    "/dfacs/control_errors",
                    &ce[6..9],
                ),
                plot(
                    "cer",
                    "TM rotation errors",
                    "/dfacs/control_errors",
                    &ce[9..],
                ),
            ],
        ),
    ];
    // Injections: only the inputs the run drives.
    let driven = |fields: &[&'static str]| -> Vec<&'static str> {
        fields
            .iter()
            .copied()
            .filter(|f| injected.contains(f))
            .collect()
    };
    let injections: Vec<Plot> = [
        (
            "injf",
            "Injected forces",
            driven(&[&inj[3..9], &inj[12..15]].concat()),
        ),
        (
            "injn",
            "Injected torques",
            driven(&[&inj[..3], &inj[9..12], &inj[15..18]].concat()),
        ),
        ("injg", "Guidance attitude", driven(&inj[18..])),
    ]
    .into_iter()
    .filter(|(_, _, fields)| !fields.is_empty())
    .map(|(id, title, fields)| plot(id, title, "/dfacs/injections", &fields))
    .collect();
    if !injections.is_empty() {
        tabs.push(("Injections", injections));
    }
    tabs
}

/// The layout of a run injecting sines on `injected`, as Foxglove's
/// layout JSON (`configById`, `layout`, ...).
pub fn layout(injected: &[&str]) -> Value {
    let mut config = serde_json::Map::new();
    let mut tabs = Vec::new();
    let log_id = "RosOut!events";
    for (title, panels) in plots(injected) {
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

/// Every `(topic, field)` a plot of the layout of a run injecting on
/// `injected` reads.
pub fn layout_paths(injected: &[&str]) -> Vec<(&'static str, &'static str)> {
    plots(injected)
        .iter()
        .flat_map(|(_, panels)| panels.iter().flat_map(|p| p.series.iter()))
        .map(|(topic, field, _)| (*topic, *field))
        .collect()
}

/// The layout's file text (pretty JSON, a final newline).
pub fn layout_text(injected: &[&str]) -> String {
    let mut text =
        serde_json::to_string_pretty(&layout(injected)).expect("a JSON value serialises");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mcap::TOPICS;

    #[test]
    fn every_plotted_path_is_a_logged_field_and_every_panel_is_placed() {
        for injected in [&[][..], &["inj_F_X", "guidance_Phi"], &INJECTION_LABELS] {
            let paths = layout_paths(injected);
            // 12 suspension, 12 TM, 9 S/C, 21 sensor and 15 control-error series.
            assert!(paths.len() >= 69, "{}", paths.len());
            for (topic, field) in &paths {
                let (_, _, labels) = TOPICS
                    .iter()
                    .find(|(t, _, _)| t == topic)
                    .unwrap_or_else(|| panic!("{topic} is not a logged topic"));
                assert!(labels.contains(field), "{topic}.{field}");
            }
            // Every panel of configById appears once in the tab tree, and the
            // tree names no panel without a config.
            let l = layout(injected);
            let config = l["configById"].as_object().unwrap();
            let tree = serde_json::to_string(&l["configById"]["Tab!dfacs"]["tabs"]).unwrap();
            for id in config.keys().filter(|k| !k.starts_with("Tab!")) {
                assert_eq!(tree.matches(&format!("\"{id}\"")).count(), 1, "{id}");
            }
            assert_eq!(l["layout"], "Tab!dfacs");
        }
    }

    #[test]
    fn sensors_and_control_errors_are_plotted_whole_and_injections_only_where_driven() {
        let paths = layout_paths(&["inj_F_X", "guidance_Phi"]);
        let of = |topic: &str| -> Vec<&str> {
            let mut f: Vec<&str> = paths
                .iter()
                .filter(|(t, _)| *t == topic)
                .map(|(_, f)| *f)
                .collect();
            f.sort_unstable();
            f
        };
        let sorted = |labels: &[&'static str]| {
            let mut v = labels.to_vec();
            v.sort_unstable();
            v
        };
        assert_eq!(of("/dfacs/sensors"), sorted(&SENSOR_LABELS));
        assert_eq!(of("/dfacs/control_errors"), sorted(&CONTROL_ERROR_LABELS));
        assert_eq!(of("/dfacs/injections"), ["guidance_Phi", "inj_F_X"]);
        // No injection: no Injections tab.
        let l = layout(&[]);
        let titles: Vec<&str> = l["configById"]["Tab!dfacs"]["tabs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["title"].as_str().unwrap())
            .collect();
        assert_eq!(
            titles,
            [
                "Suspension",
                "TM jitter",
                "S/C",
                "Sensors",
                "Control errors"
            ]
        );
        // Each series says its unit: the IFO's x in m, the LDWS in rad.
        let text = layout_text(&[]);
        assert!(text.contains("\"x1_ifo (m)\"") && text.contains("\"Phi_ldws (rad)\""));
        assert!(text.contains("\"ctrl_F_y1 (m)\"") && text.contains("\"ctrl_N_x1 (rad)\""));
    }
}
