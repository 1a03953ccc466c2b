//! End-to-end runs of the `dfacs` binary: the scheme and estimator tools on
//! the embedded scenario, and clear, non-zero-exit errors for bad input.

use std::path::PathBuf;
use std::process::{Command, Output};

use dfacs_geometry::{Command as Cmd, Scheme, SchemeKind, SensorChannel};

use dfacs_scenario::{Scenario, NOMINAL_TOML};

mod common;

fn dfacs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args(args)
        .output()
        .expect("the dfacs binary runs")
}

fn stdout(out: &Output) -> String {
    assert!(
        out.status.success(),
        "dfacs failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// Writes `text` to a fresh temporary scenario file and returns its path.
fn scenario_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dfacs-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn scheme_json_has_the_documented_shape_and_values() {
    let out = stdout(&dfacs(&["scheme", "optimal", "--format", "json"]));
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let keys: Vec<&str> = {
        // Key order is part of the contract: check it on the raw text.
        let order = [
            "scheme",
            "opening_angle_deg",
            "housing1_m",
            "housing2_m",
            "lever_m",
            "rows",
            "cols",
            "matrix",
        ];
        let positions: Vec<usize> = order
            .iter()
            .map(|k| out.find(&format!("\"{k}\":")).unwrap())
            .collect();
        assert!(positions.windows(2).all(|w| w[0] < w[1]), "{positions:?}");
        order.to_vec()
    };
    assert_eq!(doc.as_object().unwrap().len(), keys.len());
    assert_eq!(doc["scheme"], "optimal");
    assert_eq!(doc["opening_angle_deg"], 60.0);
    assert_eq!(doc["rows"].as_array().unwrap().len(), 18);
    assert_eq!(doc["cols"][0], "Theta_ldws");
    assert_eq!(doc["cols"][20], "phi2_grs");
    let scenario = Scenario::nominal();
    let lever = scenario.geometry().lever_m();
    for i in 0..3 {
        assert_eq!(doc["lever_m"][i].as_f64().unwrap(), lever[i]);
    }
    let scheme = Scheme::build(SchemeKind::Optimal, scenario.geometry());
    for cmd in Cmd::ALL {
        for ch in SensorChannel::ALL {
            let v = doc["matrix"][cmd.index()][ch.index()].as_f64().unwrap();
            assert_eq!(v, scheme.coefficient(cmd, ch), "{cmd} {ch}");
        }
    }
}

#[test]
fn scheme_table_and_csv_cover_every_row() {
    let table = stdout(&dfacs(&["scheme", "simple"]));
    for label in Cmd::labels() {
        assert!(
            table.lines().any(|l| l.starts_with(label)),
            "{label} missing:\n{table}"
        );
    }
    let csv = stdout(&dfacs(&["scheme", "optimal-no-lever", "--format", "csv"]));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 19);
    assert_eq!(lines[0].split(',').count(), 22);
    assert!(lines[0].starts_with("command,Theta_ldws,H_ldws"));
}

#[test]
fn opening_angle_override_changes_the_scheme() {
    let out = stdout(&dfacs(&[
        "scheme",
        "optimal",
        "--format",
        "json",
        "--opening-angle-deg",
        "61",
    ]));
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["opening_angle_deg"], 61.0);
    // F_Y row: 1 / (2 sin(30.5 deg)) on x1.
    let expected = 0.5 / 30.5f64.to_radians().sin();
    let got = doc["matrix"][Cmd::FY.index()][SensorChannel::X1Ifo.index()]
        .as_f64()
        .unwrap();
    assert!((got - expected).abs() < 1e-14);
    let bad = dfacs(&["scheme", "optimal", "--opening-angle-deg", "80"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("expected 50..70 deg"));
}

#[test]
fn estimator_json_gives_the_paper_weights() {
    let out = stdout(&dfacs(&["estimator", "--format", "json"]));
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let w = |tm: &str, ch: SensorChannel| doc[tm]["channel_weights"][ch.index()].as_f64().unwrap();
    assert!((w("tm1", SensorChannel::X2Ifo) + 0.8).abs() < 1e-12);
    assert!((w("tm2", SensorChannel::Y1Grs) - 2.0 * 3f64.sqrt() / 5.0).abs() < 1e-12);
    let table = stdout(&dfacs(&["estimator"]));
    assert!(table.contains("F_y1/m1"), "{table}");
}

fn expect_failure(args: &[&str], needles: &[&str]) {
    let out = dfacs(args);
    assert!(!out.status.success(), "expected a failure for {args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    for needle in needles {
        assert!(err.contains(needle), "`{needle}` missing from: {err}");
    }
    assert!(out.stdout.is_empty(), "nothing is printed on failure");
}

#[test]
fn bad_scenarios_are_reported_with_file_key_and_expectation() {
    let cases = [
        (
            "range.toml",
            NOMINAL_TOML.replacen("opening_angle_deg = 60.0", "opening_angle_deg = 45.0", 1),
            vec![
                "range.toml",
                "geometry.opening_angle_deg = 45",
                "expected 50..70 deg",
            ],
        ),
        (
            "unknown.toml",
            NOMINAL_TOML.replacen("[control]\n", "[control]\ngain = 3.0\n", 1),
            vec!["unknown.toml", "control.gain", "unknown key"],
        ),
        (
            "type.toml",
            NOMINAL_TOML.replacen("mass_kg = 2000.0", "mass_kg = \"heavy\"", 1),
            vec!["type.toml", "spacecraft.mass_kg", "(line ", "invalid type"],
        ),
        (
            "syntax.toml",
            NOMINAL_TOML.replacen("[geometry]", "[geometry", 1),
            vec!["syntax.toml", "line ", "invalid TOML"],
        ),
    ];
    for (name, text, needles) in cases {
        assert_ne!(text, NOMINAL_TOML, "test setup for {name}");
        let path = scenario_file(name, &text);
        let path = path.to_str().unwrap();
        expect_failure(&["scheme", "optimal", "--scenario", path], &needles);
        expect_failure(&["estimator", "--scenario", path], &needles);
    }
    expect_failure(
        &["scheme", "optimal", "--scenario", "/no/such/scenario.toml"],
        &["/no/such/scenario.toml", "cannot read"],
    );
    expect_failure(&["scheme", "best"], &["unknown scheme `best`"]);
}

#[test]
fn shipped_scenarios_load_through_the_cli() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let out = stdout(&dfacs(&[
        "scheme",
        "optimal",
        "--format",
        "json",
        "--scenario",
        dir.join("lpf.toml").to_str().unwrap(),
    ]));
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["housing1_m"][1], 0.188);
}

#[test]
fn model_export_is_the_library_closed_loop() {
    let path = scenario_file("model.json", "");
    let out = dfacs(&[
        "model",
        "--scheme",
        "simple",
        "--out",
        path.to_str().unwrap(),
    ]);
    stdout(&out);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let cl = dfacs_dynamics::ClosedLoop::new(&Scenario::nominal(), SchemeKind::Simple).unwrap();
    assert_eq!(doc["dt_s"], 0.1);
    let keys = [
        "dt_s", "a", "b", "c", "d", "states", "inputs", "outputs", "loops",
    ];
    assert_eq!(doc.as_object().unwrap().len(), keys.len());
    let loops = doc["loops"].as_array().unwrap();
    assert_eq!(loops.len(), 15);
    assert_eq!(loops[0]["loop"], "N_X");
    assert_eq!(loops[0]["design_crossover_hz"], 0.2);
    assert_eq!(loops[0]["lead_ratio"], 12.0);
    assert!(loops[0]["roll_off_hz"].is_null());
    for (name, m) in [("a", &cl.a), ("b", &cl.b), ("c", &cl.c), ("d", &cl.d)] {
        let rows = doc[name].as_array().unwrap();
        assert_eq!(rows.len(), m.nrows(), "{name}");
        for (i, row) in rows.iter().enumerate() {
            let row = row.as_array().unwrap();
            assert_eq!(row.len(), m.ncols(), "{name}");
            for (j, v) in row.iter().enumerate() {
                assert_eq!(v.as_f64().unwrap(), m[(i, j)], "{name}[{i}][{j}]");
            }
        }
    }
    assert_eq!(doc["inputs"][0], "noise_x1_ifo");
    assert!(doc["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .any(|o| o == "N_z2"));
    assert!(!path.with_extension("json.partial").exists());
}

#[test]
fn noise_series_are_reproducible_and_model_asd_is_written() {
    let a = scenario_file("a.csv", "");
    let b = scenario_file("b.csv", "");
    let c = scenario_file("c.csv", "");
    let run = |out: &PathBuf, realization: &str| {
        stdout(&dfacs(&[
            "noise",
            "--channel",
            "thrust_F_Z",
            "--duration-s",
            "50",
            "--seed",
            "3",
            "--realization",
            realization,
            "--out",
            out.to_str().unwrap(),
        ]));
        std::fs::read(out).unwrap()
    };
    let (first, again, other) = (run(&a, "0"), run(&b, "0"), run(&c, "1"));
    assert_eq!(first, again, "same seed, same bytes");
    assert_ne!(first, other, "another realisation differs");
    let text = String::from_utf8(first).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t_s,value");
    assert_eq!(lines.len(), 501);
    // The closing summary gives the series' RMS with its unit; --quiet drops it.
    let told = dfacs(&[
        "noise",
        "--channel",
        "y1_grs",
        "--duration-s",
        "100",
        "--out",
        a.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&told.stderr);
    let rms: f64 = stderr
        .split("RMS ")
        .nth(1)
        .and_then(|r| r.strip_suffix(" m\n").or_else(|| r.split(" m\n").next()))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no RMS in: {stderr}"));
    // White 1.8 nm/sqrt(Hz) above the 1 mHz corner, over a 5 Hz band.
    assert!((rms / (1.8e-9 * 5f64.sqrt()) - 1.0).abs() < 0.1, "{stderr}");
    let quiet = dfacs(&[
        "noise",
        "--channel",
        "y1_grs",
        "--duration-s",
        "1",
        "--quiet",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert!(quiet.status.success() && quiet.stderr.is_empty());
    let asd = scenario_file("asd.csv", "");
    stdout(&dfacs(&[
        "noise",
        "--channel",
        "x1_ifo",
        "--model-asd",
        "--out",
        asd.to_str().unwrap(),
    ]));
    let text = std::fs::read_to_string(&asd).unwrap();
    assert!(text.starts_with("freq_hz,target_asd,exact_asd\n"));
    // A decade above the corner the exact ASD sits on the 1 pm/sqrt(Hz) floor.
    let row = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .find(|r| r[0] > 0.01)
        .unwrap();
    assert!((row[2] / 1e-12 - 1.0).abs() < 0.02, "{row:?}");
}

#[test]
fn noise_errors_are_clear() {
    let never = std::env::temp_dir().join("dfacs-never-written.csv");
    expect_failure(
        &[
            "noise",
            "--channel",
            "x9_ifo",
            "--out",
            never.to_str().unwrap(),
        ],
        &["unknown noise channel `x9_ifo`", "x1_ifo"],
    );
    expect_failure(
        &[
            "noise",
            "--channel",
            "x1_ifo",
            "--duration-s",
            "1",
            "--out",
            "/no/such/dir/n.csv",
        ],
        &["cannot create /no/such/dir/n.csv.partial"],
    );
    // --degraded scales the thrust channels only: elsewhere it would do nothing.
    expect_failure(
        &[
            "noise",
            "--channel",
            "x1_ifo",
            "--degraded",
            "--out",
            never.to_str().unwrap(),
        ],
        &["--degraded", "thrust channels only", "`x1_ifo`"],
    );
    assert!(!never.exists());
}

#[test]
fn budget_sums_its_sources_and_names_the_dominant_one() {
    let dir = std::env::temp_dir().join(format!("dfacs-budget-{}", std::process::id()));
    let run = dfacs(&[
        "budget",
        "--output",
        "F_y1",
        "--scheme",
        "simple",
        "--points",
        "120",
        "--out",
        dir.to_str().unwrap(),
    ]);
    stdout(&run);
    // The closing summary: the RMS with its unit, then one line per decade
    // with its dominant source.
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("budget of F_y1 (simple scheme): RMS ") && stderr.contains(" N\n"),
        "{stderr}"
    );
    assert!(
        stderr
            .lines()
            .any(|l| l.starts_with("  0.1-1 Hz: RMS ") && l.ends_with(" y1_grs")),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(dir.join("budget.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..2], &["freq_hz", "total"]);
    assert!(header.contains(&"y1_grs") && header.contains(&"thrust_F_X"));
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let sum: f64 = v[2..].iter().map(|a| a * a).sum();
        assert!(
            (sum.sqrt() / v[1] - 1.0).abs() < 1e-12,
            "total^2 = sum of squares at {} Hz",
            v[0]
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    // Above the suspension bandwidth the simple scheme's F_y1 is GRS y1 sensing noise.
    let decade = summary["decades"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["freq_min_hz"] == 0.1)
        .unwrap();
    assert_eq!(decade["dominant"], "y1_grs", "{decade}");
    assert_eq!(summary["unit"], "N");
    assert_eq!(summary["asd_unit"], "N/sqrt(Hz)");
    let svg = std::fs::read_to_string(dir.join("budget.svg")).unwrap();
    assert!(svg.contains("ASD of F_y1 [N/sqrt(Hz)]"));
    expect_failure(
        &["budget", "--output", "F_q9", "--out", dir.to_str().unwrap()],
        &["unknown output `F_q9`"],
    );
}

/// A scenario with its own campaign is refused before anything runs (the
/// verdict logic is unit-tested in `dfacs-claims`).
#[test]
fn reproduce_refuses_a_scenario_with_its_own_campaign() {
    let campaign = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/montecarlo.toml");
    let out = std::env::temp_dir().join(format!("dfacs-reproduce-mc-{}", std::process::id()));
    expect_failure(
        &[
            "reproduce",
            "--scenario",
            campaign,
            "--out",
            out.to_str().unwrap(),
        ],
        &["montecarlo.toml:", "a [montecarlo] section"],
    );
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn reproduce_quick_writes_both_reports_with_every_claim() {
    let dir = std::env::temp_dir().join(format!("dfacs-reproduce-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args([
            "reproduce",
            "--quick",
            "--quiet",
            "--logs",
            "none",
            "--out",
            dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // --quiet silences the progress notes and the closing summary (the flag
    // walk of tests/flags.rs counts on this check).
    assert!(
        out.stderr.is_empty(),
        "--quiet: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    // The claims' table: `| [E1](#e1) | experiment | **verdict** | tally |`.
    let row = |label: &str| -> &str {
        md.lines()
            .find(|l| l.starts_with(&format!("| [{label}](#{}) |", label.to_lowercase())))
            .unwrap_or_else(|| panic!("no {label} row in report.md"))
    };
    // A claim's own section, from its heading to the next one.
    let section = |label: &str| -> &str {
        let start = md
            .find(&format!("\n## {label}\n"))
            .unwrap_or_else(|| panic!("no {label} section in report.md"));
        let rest = &md[start + 1..];
        let end = rest[3..].find("\n## ").map_or(rest.len(), |e| e + 3);
        &rest[..end]
    };
    for label in ["E1", "E2", "E3", "E4", "E5", "E6", "E7", "E8"] {
        let row = row(label);
        assert!(
            [
                "**holds**",
                "**partly**",
                "**does not hold**",
                "**inconclusive**",
                "**premise not met**"
            ]
            .iter()
            .any(|v| row.contains(&format!("| {v} |"))),
            "{row}"
        );
        let lower = label.to_lowercase();
        assert!(html.contains(&format!("<td><a href=\"#{lower}\">{label}</a></td>")));
        assert!(html.contains(&format!("<h2 id=\"{lower}\">{label}: ")));
    }
    // summary.json: each claim's verdict as the table gives it, and every
    // check as the claim's section prints it, with its figure, threshold,
    // state and the check's own verdict.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "complete");
    let claims = summary["claims"].as_array().unwrap();
    assert_eq!(claims.len(), 8);
    for claim in claims {
        let label = claim["label"].as_str().unwrap();
        let verdict = claim["verdict"].as_str().unwrap();
        assert!(
            row(label).contains(&format!("| **{verdict}** |")),
            "{label}: {verdict}"
        );
        let section = section(label);
        assert!(
            section.contains(&format!("**{verdict}**")),
            "{label}: {section}"
        );
        let checks = claim["checks"].as_array().unwrap();
        assert!(!checks.is_empty(), "{label}");
        let premises = claim["premises"].as_array().unwrap();
        for (i, check) in checks.iter().enumerate() {
            let text = check["text"].as_str().unwrap();
            let line = section
                .lines()
                .find(|l| l.starts_with(&format!("| {} | {} |", i + 1, text.replace('|', "/"))))
                .unwrap_or_else(|| panic!("{label}: no row for check {}: {text}", i + 1));
            let excused = premises.iter().any(|p| {
                p["met"] == false && p["checks"].as_array().unwrap().iter().any(|c| c == i)
            });
            let own = match check["state"].as_str().unwrap() {
                "pass" => "holds",
                "undecided" => "inconclusive",
                "fail" if excused => "premise not met",
                "fail" => "does not hold",
                other => panic!("{label}: state {other}"),
            };
            assert!(line.ends_with(&format!("| {own} |")), "{label}: {line}");
            assert!(check["threshold"].is_object(), "{label}: {check}");
            assert!(check["figure"].is_number() || check["figure"].is_null());
        }
        for premise in premises {
            let text = premise["text"].as_str().unwrap();
            let met = if premise["met"] == true {
                "met"
            } else {
                "**not met**"
            };
            // The checks it excuses when not met, numbered from 1; none: no
            // parenthesis.
            let checks: Vec<String> = premise["checks"]
                .as_array()
                .unwrap()
                .iter()
                .map(|i| (i.as_u64().unwrap() + 1).to_string())
                .collect();
            let which = if checks.is_empty() {
                String::new()
            } else {
                format!(" (check {})", checks.join(", "))
            };
            assert!(
                section.contains(&format!("- {met}{which}: {text}")),
                "{label}: {text}"
            );
            assert!(premise["met"].is_boolean() && premise["checks"].is_array());
        }
    }
    // E4 (both schemes see the same noise) and E8 (frequency domain) do not
    // depend on the run length. E8 is `partly`: the force rows show the
    // paper's 2 %, N_x1 3.2 % (above its "about 2 % at most").
    for (label, verdict) in [("E4", "holds"), ("E8", "partly")] {
        assert!(
            row(label).contains(&format!("| **{verdict}** |")),
            "{}",
            row(label)
        );
    }
    // Figures inline, one per SVG written.
    let svgs: usize = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|d| {
            std::fs::read_dir(d.path())
                .unwrap()
                .filter(|f| {
                    f.as_ref()
                        .unwrap()
                        .path()
                        .extension()
                        .is_some_and(|x| x == "svg")
                })
                .count()
        })
        .sum();
    assert!(svgs > 20);
    assert_eq!(html.matches("<figure><svg").count(), svgs);
    assert!(!html.contains("<?xml"));
    // --logs none: every experiment's files but no MCAP log and no layout
    // (the flag walk of tests/flags.rs counts on this check).
    let mut names = Vec::new();
    let mut stack = vec![dir.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            if e.path().is_dir() {
                stack.push(e.path());
            } else {
                names.push(e.file_name().to_string_lossy().into_owned());
            }
        }
    }
    assert!(names.iter().filter(|n| *n == "summary.json").count() >= 9);
    assert!(
        !names
            .iter()
            .any(|n| n.ends_with(".mcap") || n == "foxglove-layout.json"),
        "{names:?}"
    );
}

/// A flag that changes the physics is a scenario edit: the log's attached
/// scenario, its hash in the metadata and `summary.json` all describe the
/// run that happened, so re-running from the log gives the same run.
#[test]
fn overrides_are_recorded_in_the_attached_scenario_the_hash_and_the_summary() {
    let dir = std::env::temp_dir().join(format!("dfacs-cli-override-{}", std::process::id()));
    let out = dfacs(&[
        "force-injection",
        "--opening-angle-deg",
        "62",
        "--duration-s",
        "1000",
        "--schemes",
        "optimal",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    stdout(&out);
    let log = dir.join("optimal.mcap");
    let bytes = std::fs::read(&log).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let attachment = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).unwrap();
    // The edited scenario, not the file: named so, its comments kept.
    assert_eq!(attachment.name, "nominal.effective.toml");
    let text = String::from_utf8(attachment.data.to_vec()).unwrap();
    let comments = |t: &str| {
        t.lines()
            .filter(|l| l.trim_start().starts_with('#'))
            .count()
    };
    assert_eq!(comments(&text), comments(dfacs_scenario::NOMINAL_TOML));
    let attached = Scenario::from_toml("attached.toml", &text).unwrap();
    assert!((attached.geometry().opening_angle_deg() - 62.0).abs() < 1e-12);
    assert_eq!(attached.experiments().force_injection.duration_s, 1000.0);
    // Everything else is the nominal scenario's.
    let nominal = Scenario::nominal();
    assert_eq!(attached.noise(), nominal.noise());
    assert_eq!(attached.control(), nominal.control());

    let meta = dfacs::output::mcap::read_metadata(&log).unwrap();
    // The hash is the scenario's, not the text's: the attached text read
    // back has it.
    let hash = attached.hash();
    assert_eq!(meta["scenario_hash"], hash);
    assert_ne!(hash, nominal.hash());
    assert_eq!(
        meta["scenario_overrides"],
        "geometry.opening_angle_deg = 62.0; experiments.force_injection.duration_s = 1000.0"
    );

    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["scenario"]["hash"], hash.as_str());
    assert_eq!(
        s["scenario"]["overrides"][0],
        "geometry.opening_angle_deg = 62.0"
    );
    assert_eq!(s["duration_s"], 1000.0);
    std::fs::remove_dir_all(&dir).ok();
}

/// `--set KEY=VALUE` is the scenario's edit path on the command line: a
/// value it takes is the run's (recorded like any edit), a bad one is
/// refused naming the key, the value and the flag, before anything runs.
#[test]
fn set_edits_any_key_and_refuses_bad_ones_naming_the_key() {
    let out = dfacs(&[
        "scheme",
        "optimal",
        "--format",
        "json",
        "--set",
        "geometry.opening_angle_deg=58",
    ]);
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(json["opening_angle_deg"], 58.0);
    for (set, says) in [
        ("spacecraft.mas_kg=600", "spacecraft.mas_kg (set by --set spacecraft.mas_kg=600): unknown key"),
        ("spacecraft.mass_kg=heavy", "spacecraft.mass_kg = \"heavy\" (set by --set spacecraft.mass_kg=heavy): expected a float in kg"),
        ("spacecraft.mass_kg=1", "spacecraft.mass_kg = 1 (set by --set spacecraft.mass_kg=1): expected a spacecraft mass between 10"),
        ("crosstalk.enabled=1", "crosstalk.enabled = 1 (set by --set crosstalk.enabled=1): expected a bool"),
    ] {
        expect_failure(&["margins", "--set", set], &[says]);
    }
    expect_failure(&["margins", "--set", "no-equals"], &["expected key=value"]);
    // `scenario show --set` prints the effective scenario a run would use.
    let shown = stdout(&dfacs(&[
        "scenario",
        "show",
        "--set",
        "spacecraft.mass_kg=600",
    ]));
    let edited = Scenario::from_toml("shown.toml", &shown).unwrap();
    assert_eq!(edited.spacecraft().mass_kg, 600.0);
    assert!(
        shown.contains("mass_kg = 600.0                  # [assumed]"),
        "the comment stays"
    );
}

/// Run options that cannot give a faithful folder are refused before
/// anything is written: the same scheme twice (two runs into one log), a
/// log rate above the loop's or one that does not divide it, a run whose
/// series would not fit in memory.
#[test]
fn impossible_run_options_are_refused_before_writing() {
    let dir = std::env::temp_dir().join(format!("dfacs-cli-refused-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["--schemes", "simple,simple"], "`simple` is listed twice"),
        (&["--log-rate-hz", "20"], "at most the loop rate, 10 Hz"),
        (&["--log-rate-hz", "3"], "divides the loop rate 10 Hz"),
        (&["--log-rate-hz", "1e-300"], "at least 1e-6 Hz"),
        (&["--duration-s", "1e9"], "GB are available"),
        (&["--log-compression", "lz4"], "expected one of zstd, none"),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["force-injection", "--quiet", "--out", d];
        args.extend_from_slice(extra);
        let out = dfacs(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains(expected),
            "{extra:?}: {stderr}"
        );
        assert!(!dir.exists(), "{extra:?}: the folder was created");
    }
}

/// A folder is one run's: a second run into it while the first is writing
/// is refused, naming the process; a folder of another experiment's
/// results is refused unless `--overwrite`; re-running the same
/// experiment replaces its own results.
#[test]
fn run_folders_are_locked_and_keep_their_owner() {
    let dir = std::env::temp_dir().join(format!("dfacs-cli-owner-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    stdout(&dfacs(&["opening-angle", "--out", d]));
    stdout(&dfacs(&["opening-angle", "--out", d]));
    let refused = dfacs(&["crosstalk", "--points", "20", "--out", d]);
    let e = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success()
            && e.contains("results of `opening-angle`")
            && e.contains("--overwrite"),
        "{e}"
    );
    stdout(&dfacs(&[
        "crosstalk",
        "--points",
        "20",
        "--overwrite",
        "--out",
        d,
    ]));

    // A long run holds the folder; a second one is refused while it lives.
    let mut first = Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args(["force-injection", "--quiet", "--overwrite", "--out", d])
        .spawn()
        .unwrap();
    let lock = dir.join(".dfacs.lock");
    for _ in 0..500 {
        if lock.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(lock.exists(), "the first run took no lock");
    let second = dfacs(&["force-injection", "--quiet", "--out", d]);
    let e = String::from_utf8_lossy(&second.stderr);
    assert!(
        !second.status.success()
            && e.contains("another dfacs run")
            && e.contains(&first.id().to_string()),
        "{e}"
    );
    first.kill().unwrap();
    first.wait().unwrap();
    // Killed, its lock is stale and taken over.
    stdout(&dfacs(&[
        "crosstalk",
        "--points",
        "20",
        "--overwrite",
        "--out",
        d,
    ]));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn scenario_show_prints_what_runs_and_check_names_the_bad_key() {
    // The embedded scenario, byte for byte, with its hash on stderr.
    let out = dfacs(&["scenario", "show"]);
    assert!(out.status.success());
    assert_eq!(String::from_utf8(out.stdout).unwrap(), NOMINAL_TOML);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&Scenario::nominal().hash()), "{err}");
    // A shown file reads back as the same scenario.
    let copy = scenario_file("shown.toml", NOMINAL_TOML);
    let shown = dfacs(&["scenario", "show", copy.to_str().unwrap()]);
    assert_eq!(String::from_utf8(shown.stdout).unwrap(), NOMINAL_TOML);
    let ok = stdout(&dfacs(&["scenario", "check", copy.to_str().unwrap()]));
    assert!(
        ok.contains("is valid") && ok.contains(&Scenario::nominal().hash()),
        "{ok}"
    );
    // A bad value is refused, naming the file and the key.
    let bad = scenario_file(
        "bad-mass.toml",
        &NOMINAL_TOML.replace("mass_kg = 2000.0", "mass_kg = -2000.0"),
    );
    assert_ne!(std::fs::read_to_string(&bad).unwrap(), NOMINAL_TOML);
    let out = dfacs(&["scenario", "check", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("bad-mass.toml") && err.contains("mass_kg"),
        "{err}"
    );
    // A campaign is checked as `dfacs montecarlo` would: its works and
    // outputs too, which the scenario's own validation leaves to it.
    let campaign = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/montecarlo.toml");
    let ok = stdout(&dfacs(&["scenario", "check", campaign]));
    assert!(
        ok.contains("its campaign is valid: works budget_rms, isolation_residual"),
        "{ok}"
    );
    for (section, says) in [
        (
            "work = [\"bogus\"]",
            "montecarlo.work[0] = \"bogus\": expected one of budget_rms",
        ),
        (
            "work = [\"budget_rms\"]\noutputs = [\"nope\"]",
            "montecarlo.outputs[0] = \"nope\": unknown output",
        ),
        ("work = [\"budget_rms\"]", "montecarlo.outputs: empty"),
    ] {
        let bad = scenario_file(
            "bad-campaign.toml",
            &format!("{NOMINAL_TOML}\n[montecarlo]\n{section}\n"),
        );
        expect_failure(
            &["scenario", "check", bad.to_str().unwrap()],
            &["bad-campaign.toml", says],
        );
    }
}

/// One run of the flag fuzz: its arguments, exit code (`None`: ended by a
/// signal), whether the deadline killed it, and stderr.
struct FuzzRun {
    args: Vec<String>,
    code: Option<i32>,
    killed: bool,
    stderr: String,
}

/// Runs `dfacs args` with the start-of-simulation cancel hook, stdout and
/// stderr to files in `dir` (no pipe to fill), killed after 60 s.
fn fuzz_run(dir: &std::path::Path, args: Vec<String>) -> FuzzRun {
    std::fs::create_dir_all(dir).unwrap();
    let err_path = dir.join("stderr.txt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args(&args)
        .env("DFACS_TEST_CANCEL_AT_START", "1")
        .stdout(std::fs::File::create(dir.join("stdout.txt")).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let (code, killed) = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break (status.code(), false);
        }
        if start.elapsed().as_secs() > 60 {
            child.kill().unwrap();
            child.wait().unwrap();
            break (None, true);
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    let stderr = std::fs::read_to_string(&err_path).unwrap();
    FuzzRun {
        args,
        code,
        killed,
        stderr,
    }
}

/// Every numeric flag of every subcommand (found from `--help`, so a new
/// flag is fuzzed as soon as it exists) times NaN, +-inf, -1, 0, 1e-300,
/// +-1e300, 1e12 and 2^64-1 (lists: an element of each, and one element too
/// many or too few): no value panics, aborts or hangs; NaN, infinities, +-1e300 and lists of the wrong
/// length are refused; every refusal names the flag (or the scenario key
/// it edits). Runs that pass every check are cancelled as they start to
/// step, so the suite costs validation, not simulation.
#[test]
fn every_numeric_flag_refuses_non_physical_values_without_panicking() {
    const NUMERIC: [&str; 14] = [
        "K[/M]",
        "S",
        "SEED",
        "THREADS",
        "HZ",
        "DEG",
        "AMPLITUDE",
        "POINTS",
        "REALIZATION",
        "N",
        "I",
        "HZ,HZ,HZ",
        "K/M",
        "LIST",
    ];
    const OTHER: [&str; 17] = [
        "LINE",
        "PARAMETER",
        "FILE",
        "DIR",
        "FORMAT",
        "SCHEMES",
        "SCHEME",
        "CHANNEL",
        "TOPIC",
        "FIELD",
        "METHOD",
        "FILE.csv",
        "OUTPUT",
        "zstd|none",
        "full|light|none",
        "KIND",
        "KEY=VALUE",
    ];
    let root = std::env::temp_dir().join(format!("dfacs-cli-flag-fuzz-{}", std::process::id()));
    let campaign = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/montecarlo.toml");
    let subcommands = common::subcommands();
    assert!(subcommands.len() >= 15, "{subcommands:?}");

    let mut cases: Vec<Vec<String>> = Vec::new();
    let mut flags = 0;
    for sub in &subcommands {
        let text = stdout(&dfacs(&[sub, "--help"]));
        for line in text.lines() {
            let words: Vec<&str> = line.split_whitespace().collect();
            let Some(at) = words.iter().position(|w| w.starts_with("--")) else {
                continue;
            };
            let (flag, value) = (words[at], words.get(at + 1).copied().unwrap_or(""));
            let Some(name) = value.strip_prefix('<').and_then(|v| v.strip_suffix('>')) else {
                continue;
            };
            if !NUMERIC.contains(&name) {
                assert!(OTHER.contains(&name), "{sub} {flag} <{name}>: classify it");
                continue;
            }
            flags += 1;
            // `@OUT` becomes a folder of the case's own (cases run in parallel).
            let out = "@OUT";
            let mut base: Vec<String> = match sub.as_str() {
                "reproduce" => vec!["--quick", "--out", &out],
                "scheme" => vec!["optimal"],
                "noise" => vec!["--channel", "x1_ifo", "--out", "@OUT.csv"],
                "budget" => vec!["--output", "F_y1", "--out", &out],
                "montecarlo" => vec!["--scenario", campaign, "--realizations", "2", "--out", &out],
                "crosstalk" => vec!["--out", &out, "--points", "3"],
                "regime" => vec!["--out", &out, "--points", "2"],
                "estimator" | "model" | "margins" => vec![],
                "jitter-requirement" | "estimator-run" => {
                    vec!["--out", &out, "--scheme", "simple"]
                }
                "opening-angle" => vec!["--out", &out],
                "identify" => vec![
                    "--design",
                    "--lines",
                    "setpoint_x1:1e-9:0.005",
                    "--parameters",
                    "g=actuation.thrust_force_gain[0]:1e-4",
                ],
                _ => vec!["--out", &out, "--schemes", "simple"],
            }
            .into_iter()
            .map(str::to_owned)
            .collect();
            if let Some(i) = base.iter().position(|a| a == flag) {
                base.drain(i..i + 2);
            }
            let values: Vec<String> = match name {
                "HZ,HZ,HZ" => ["nan", "inf", "-1", "0", "1e-300", "1e300"]
                    .iter()
                    .map(|v| format!("0.01,{v},0.03"))
                    .chain(["0.01,0.02".into(), "0.01,0.02,0.03,0.04".into()])
                    .collect(),
                "K/M" | "K[/M]" => ["nan/2", "inf/2", "-1/2", "0/0", "2/2", "1e300/2", "0/1e300"]
                    .map(str::to_owned)
                    .to_vec(),
                // 1e12 and u64::MAX as integers: counts (threads, points,
                // realisations) that parse but no machine holds.
                _ => [
                    "nan",
                    "inf",
                    "-inf",
                    "-1",
                    "0",
                    "1e-300",
                    "1e300",
                    "-1e300",
                    "1000000000000",
                    "18446744073709551615",
                ]
                .map(str::to_owned)
                .to_vec(),
            };
            for v in values {
                let mut args = vec![sub.clone()];
                args.extend(base.iter().cloned());
                // `--flag=-1`: with a space, clap reads `-1` as a flag of its own.
                args.push(format!("{flag}={v}"));
                cases.push(args);
            }
        }
    }
    // 57 since each subcommand lists only the flags it uses.
    assert!(flags >= 55, "{flags} numeric flags");

    let next = std::sync::atomic::AtomicUsize::new(0);
    let runs = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(args) = cases.get(i) else { break };
                let dir = root.join(format!("case-{i}"));
                let out = dir.join("out").to_str().unwrap().to_owned();
                let args = args.iter().map(|a| a.replace("@OUT", &out)).collect();
                let run = fuzz_run(&dir, args);
                std::fs::remove_dir_all(&dir).ok();
                runs.lock().unwrap().push(run);
            });
        }
    });
    let runs = runs.into_inner().unwrap();
    std::fs::remove_dir_all(&root).ok();

    let mut problems = Vec::new();
    let mut accepted = Vec::new();
    let mut refused = 0;
    for run in &runs {
        let (flag, value) = run.args[run.args.len() - 1].split_once('=').unwrap();
        let key = flag.trim_start_matches('-').replace('-', "_");
        let must_refuse = value.contains("nan")
            || value.contains("inf")
            || value.contains("1e300")
            || (flag == "--freq-hz" && value.split(',').count() != 3);
        let ran = run.code == Some(0) || run.stderr.contains("interrupted");
        let what = format!(
            "{}: {:?} {}",
            run.args.join(" "),
            run.code,
            run.stderr.trim()
        );
        if run.code == Some(101) || run.stderr.contains("panicked") {
            problems.push(format!("panic: {what}"));
        } else if run.killed {
            problems.push(format!("still running after 60 s: {what}"));
        } else if run.code.is_none() {
            problems.push(format!("ended by a signal (an abort): {what}"));
        } else if ran && must_refuse {
            problems.push(format!("accepted: {what}"));
        } else if ran {
            accepted.push(format!("{flag} {value} ({})", run.args[0]));
        } else if !(run.stderr.contains(flag) || run.stderr.contains(&key)) {
            problems.push(format!("refused without naming {flag}: {what}"));
        } else {
            refused += 1;
        }
    }
    eprintln!(
        "flag fuzz: {flags} numeric flags of {} subcommands, {} runs: {refused} refused \
         naming the flag, {} accepted, {} problems",
        subcommands.len(),
        runs.len(),
        accepted.len(),
        problems.len()
    );
    eprintln!("accepted: {}", accepted.join("; "));
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The figures `dfacs reproduce` does not write (the budget's, the regime
/// maps with their contours, a campaign's histograms): no two legend
/// entries of one figure drawn alike (the reproduce figures are checked
/// in tests/guide.rs).
#[test]
fn budget_regime_and_campaign_figures_draw_no_two_entries_alike() {
    let base = std::env::temp_dir().join(format!("dfacs-legends-{}", std::process::id()));
    let _cleanup = common::Cleanup(base.clone());
    let campaign = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/montecarlo.toml");
    for args in [
        vec!["budget", "--output", "F_y1", "--degraded", "--points", "80"],
        vec![
            "budget",
            "--output",
            "tm1_acc_x",
            "--scheme",
            "simple",
            "--points",
            "80",
        ],
        vec!["regime", "--points", "3"],
        vec![
            "montecarlo",
            "--realizations",
            "3",
            "--scenario",
            campaign.to_str().unwrap(),
        ],
    ] {
        let out = base.join(format!("{}-{}", args[0], args.len()));
        let mut all = args.clone();
        all.extend(["--out", out.to_str().unwrap(), "--quiet"]);
        stdout(&dfacs(&all));
        assert!(
            common::assert_distinct_legends(&out) >= 1,
            "{args:?}: no figure"
        );
    }
}

/// `dfacs reproduce` into a folder holding another scenario's report is
/// refused before anything runs, naming the scenario; the report stays.
#[test]
fn reproduce_keeps_another_scenarios_report() {
    let dir = std::env::temp_dir().join(format!("dfacs-reproduce-other-{}", std::process::id()));
    let _cleanup = common::Cleanup(dir.clone());
    std::fs::create_dir_all(&dir).unwrap();
    let summary = r#"{"experiment": "reproduce", "status": "complete", "scenario": {"name": "lpf", "hash": "fnv1a64:0123456789abcdef", "source": "scenarios/lpf.toml"}}"#;
    std::fs::write(dir.join("summary.json"), summary).unwrap();
    let run = dfacs(&[
        "reproduce",
        "--quick",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("--out") && err.contains("scenario `lpf`") && err.contains("--overwrite"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(left.len(), 1, "nothing written beside the other report");
    assert_eq!(
        std::fs::read_to_string(dir.join("summary.json")).unwrap(),
        summary
    );
}

#[test]
fn identify_design_prints_the_library_bounds_and_refuses_bad_lines() {
    let lines = "setpoint_x1:1e-8:0.005,setpoint_x12:1e-8:0.007,inj_F_x1:1e-9:0.003";
    let params = "g=actuation.thrust_force_gain[0]:1e-4,c=sensing.ifo_x1_to_x12:1e-3";
    let args = [
        "identify",
        "--design",
        "--lines",
        lines,
        "--outputs",
        "x1_ifo,x2_ifo,F_X",
        "--parameters",
        params,
        "--duration-s",
        "7200",
    ];
    let json = stdout(&dfacs(&[&args[..], &["--format", "json"]].concat()));
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    let config = dfacs::experiments::identify::DesignConfig {
        lines: vec![
            dfacs::experiments::identify::Line::new("setpoint_x1", 1e-8, 0.005),
            dfacs::experiments::identify::Line::new("setpoint_x12", 1e-8, 0.007),
            dfacs::experiments::identify::Line::new("inj_F_x1", 1e-9, 0.003),
        ],
        outputs: vec!["x1_ifo".into(), "x2_ifo".into(), "F_X".into()],
        parameters: vec![
            dfacs::experiments::identify::Parameter::new(
                "g",
                "actuation.thrust_force_gain[0]",
                1e-4,
            ),
            dfacs::experiments::identify::Parameter::new("c", "sensing.ifo_x1_to_x12", 1e-3),
        ],
        ..dfacs::experiments::identify::DesignConfig::new(7200.0)
    };
    let nominal = Scenario::nominal();
    let report = dfacs::experiments::identify::design(&nominal, &nominal, &config).unwrap();
    for (i, p) in report.parameters.iter().enumerate() {
        assert_eq!(doc["parameters"][i]["name"], p.name.as_str());
        assert_eq!(doc["parameters"][i]["crb_sigma"].as_f64(), p.crb_sigma);
    }
    let table = stdout(&dfacs(&args));
    assert!(
        table.contains("CRB sigma") && table.contains("sensing.ifo_x1_to_x12"),
        "{table}"
    );
    expect_failure(
        &["identify", "--design", "--lines", "F_X:1e-9:0.01"],
        &["--lines F_X", "lines[0].input", "setpoint_x1"],
    );
    expect_failure(&["identify", "--lines", lines], &["expected --design"]);
}
