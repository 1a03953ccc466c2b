//! The files of a reproduce folder read by people and programs:
//! `report.md` and `report.html` rendered from the typed claims by the
//! templates in `templates/`, and `summary.json` serialised from them.

use std::path::{Path, PathBuf};

use crate::error::{ClaimsError, InStep, Result};
use dfacs_montecarlo::records::{CampaignSummary, MetricQuantiles};
use dfacs_output::write_whole;
use dfacs_scenario::Scenario;
use minijinja::value::Serde;
use minijinja::{AutoEscape, Environment, UndefinedBehavior};
use serde::Serialize;

use crate::check::Check;
use crate::claim::{Claim, Premise, Verdict};

/// The campaigns' quantiles as report lines: `s` the report's campaign,
/// `e7` E7's over independent noise.
pub(crate) fn campaign_lines(s: &CampaignSummary, e7: &CampaignSummary) -> Vec<String> {
    let q = |m: &MetricQuantiles, pick: fn(&MetricQuantiles) -> Option<f64>| {
        pick(m).unwrap_or(f64::NAN)
    };
    let mut lines = vec![format!(
        "{} realisations ({} failed): opening angle U(59, 61) deg; C_xy, C_xz ~ N(1e-3, 3e-4), C_xphi ~ N(5e-3, 1.5e-3) m/rad, truncated at 0; simple scheme for the cross-talk.",
        s.n_realizations,
        s.failed
    )];
    for (name, m) in &s.metrics {
        let scale = if name.starts_with("crosstalk") || name == "isolation_residual" {
            100.0
        } else {
            1.0
        };
        lines.push(format!(
            "`{name}` (%): 5 % {:.3}, 25 % {:.3}, median {:.3}, 75 % {:.3}, 95 % {:.3}",
            scale * q(m, |m| m.p5),
            scale * q(m, |m| m.p25),
            scale * q(m, |m| m.p50),
            scale * q(m, |m| m.p75),
            scale * q(m, |m| m.p95),
        ));
    }
    lines.push(format!(
        "E7 campaign (`campaign-e7/`): {} noise realisations ({} failed) of `dfacs estimator-run`, optimal scheme.",
        e7.n_realizations,
        e7.failed
    ));
    for (name, m) in &e7.metrics {
        let (scale, unit) = if name.ends_with("_hz") {
            (1e3, " (mHz)")
        } else {
            (1.0, "")
        };
        lines.push(format!(
            "`{name}`{unit}: 5 % {:.3}, median {:.3}, 95 % {:.3}",
            scale * q(m, |m| m.p5),
            scale * q(m, |m| m.p50),
            scale * q(m, |m| m.p95),
        ));
    }
    lines
}

/// A claim as `summary.json` lists it: label, verdict, the figures as
/// stdout prints them, every check and premise.
#[derive(Serialize)]
struct ClaimRecord<'a> {
    label: &'a str,
    verdict: Verdict,
    measured: String,
    checks: &'a [Check],
    premises: &'a [Premise],
}

impl<'a> ClaimRecord<'a> {
    fn of(c: &'a Claim) -> ClaimRecord<'a> {
        ClaimRecord {
            label: c.label,
            verdict: c.verdict(),
            measured: c.measured_and_premises(),
            checks: &c.checks,
            premises: &c.premises,
        }
    }
}

/// A claim as the report templates read it: its record, the paper's side,
/// each check with its own verdict, the figures one per item.
#[derive(Serialize)]
struct ClaimRow<'a> {
    #[serde(flatten)]
    record: ClaimRecord<'a>,
    experiment: &'a str,
    paper: &'a str,
    /// `4 hold, 1 premise not met`.
    tally: String,
    rows: Vec<CheckRow<'a>>,
    /// The measured figures, split at `; `.
    figures: Vec<&'a str>,
    /// The premises with the (1-based) numbers of the checks resting on them.
    premise_rows: Vec<PremiseRow<'a>>,
}

/// One premise as the report prints it.
#[derive(Serialize)]
struct PremiseRow<'a> {
    met: bool,
    /// `4, 5`.
    checks: String,
    text: &'a str,
}

/// One check as the report's tables print it.
#[derive(Serialize)]
struct CheckRow<'a> {
    /// 1-based, as the premises cite them.
    number: usize,
    text: &'a str,
    /// The figure with four significant digits (`-` for a categorical check).
    figure: String,
    needed: String,
    verdict: Verdict,
}

impl<'a> ClaimRow<'a> {
    fn of(c: &'a Claim) -> ClaimRow<'a> {
        let rows = c
            .checks
            .iter()
            .enumerate()
            .map(|(i, k)| CheckRow {
                number: i + 1,
                text: k.text(),
                figure: k.figure().map_or("-".to_string(), |f| {
                    if f.is_finite() && f != 0.0 && (f.abs() < 1e-3 || f.abs() >= 1e4) {
                        format!("{f:.3e}")
                    } else {
                        format!("{f:.4}")
                    }
                }),
                needed: k.threshold().describe(),
                verdict: c.check_verdict(i),
            })
            .collect();
        ClaimRow {
            record: ClaimRecord::of(c),
            experiment: c.experiment,
            paper: c.paper,
            tally: c.tally(),
            rows,
            figures: split_figures(c),
            premise_rows: c
                .premises
                .iter()
                .map(|p| PremiseRow {
                    met: p.met,
                    checks: p
                        .checks
                        .iter()
                        .map(|i| (i + 1).to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                    text: &p.text,
                })
                .collect(),
        }
    }
}

/// The measured figures of a claim, one item per `; `-separated part
/// outside parentheses (its premises are listed on their own).
fn split_figures(c: &Claim) -> Vec<&str> {
    let text = c.measured.as_str();
    let mut parts = Vec::new();
    let (mut depth, mut start) = (0i32, 0);
    for (i, ch) in text.char_indices() {
        match ch {
            '(' => depth += 1,
            ')' => depth -= 1,
            ';' if depth == 0 && text[i + 1..].starts_with(' ') => {
                parts.push(&text[start..i]);
                start = i + 2;
            }
            _ => {}
        }
    }
    parts.push(&text[start..]);
    parts
        .into_iter()
        .map(str::trim)
        .filter(|f| !f.is_empty())
        .collect()
}

/// The scenario a reproduce folder ran.
#[derive(Serialize)]
struct ScenarioId<'a> {
    name: &'a str,
    hash: String,
    source: &'a str,
}

/// `summary.json` of a reproduce folder.
#[derive(Serialize)]
struct Summary<'a> {
    /// `reproduce`: another run into the folder is refused unless `overwrite`.
    experiment: &'static str,
    /// `incomplete` until the run ends, then `complete`.
    status: &'a str,
    quick: bool,
    scenario: ScenarioId<'a>,
    claims: Vec<ClaimRecord<'a>>,
}

/// Writes `out/summary.json`: the experiment (`reproduce`), the scenario,
/// whether the run is `complete`, and each claim's label, verdict, figures,
/// checks and premises.
pub(crate) fn write_summary(
    out: &Path,
    scenario: &Scenario,
    quick: bool,
    status: &str,
    claims: &[Claim],
) -> Result<()> {
    let summary = Summary {
        experiment: "reproduce",
        status,
        quick,
        scenario: ScenarioId {
            name: scenario.name(),
            hash: scenario.hash(),
            source: scenario.source(),
        },
        claims: claims.iter().map(ClaimRecord::of).collect(),
    };
    Ok(write_whole(
        &out.join("summary.json"),
        &dfacs_experiments::summary_json(&summary)?,
    )?)
}

/// One SVG figure of the report.
#[derive(Serialize)]
struct Figure {
    /// Relative to the report (`force-injection/asd_F_y1.svg`).
    path: String,
    /// The SVG element itself, without any XML prologue (inlined in the HTML).
    svg: String,
}

/// The figures of one experiment or campaign folder.
#[derive(Serialize)]
struct Section {
    heading: String,
    figures: Vec<Figure>,
}

/// What the report templates read.
#[derive(Serialize)]
struct ReportData<'a> {
    /// What the claims ran on (`the embedded scenario`, ``scenario `lpf` ``).
    on: String,
    /// The scenario's name, source and hash, as a sentence.
    identity: String,
    quick: bool,
    claims: Vec<ClaimRow<'a>>,
    /// [`campaign_lines`].
    campaign: &'a [String],
    /// (what, seconds) of each step, the campaigns and the total.
    timings: &'a [(String, f64)],
    /// The folders that hold SVGs, in report order.
    sections: Vec<Section>,
}

/// The SVG files of one experiment directory, sorted.
fn svg_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|source| ClaimsError::Io {
            what: "listing",
            path: dir.to_path_buf(),
            source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    v.sort();
    Ok(v)
}

/// The figures of `out/<sub>` for each (heading, sub), folders without
/// SVGs left out.
fn sections(out: &Path, folders: &[(String, &str)]) -> Result<Vec<Section>> {
    let mut sections = Vec::new();
    for (heading, sub) in folders {
        let mut figures = Vec::new();
        for svg in svg_files(&out.join(sub))? {
            let path = format!(
                "{sub}/{}",
                svg.file_name().unwrap_or_default().to_string_lossy()
            );
            let text = std::fs::read_to_string(&svg).map_err(|source| ClaimsError::Io {
                what: "reading",
                path: svg.clone(),
                source,
            })?;
            let svg = text.find("<svg").map_or(text.as_str(), |i| &text[i..]);
            figures.push(Figure {
                path,
                svg: svg.to_string(),
            });
        }
        if !figures.is_empty() {
            sections.push(Section {
                heading: heading.clone(),
                figures,
            });
        }
    }
    Ok(sections)
}

/// `&`, `<` and `>` escaped (quotes are kept: the reports put text in
/// elements, never in attributes).
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The template environment: no auto-escaping (the HTML template escapes
/// with `html`), an undefined name is an error, a block tag alone on its
/// line leaves no line, and the filters `html` and `fixed(digits)`.
fn environment() -> Result<Environment<'static>> {
    let mut env = Environment::new();
    env.set_syntax(
        minijinja::syntax::SyntaxConfig::builder()
            .trim_blocks(true)
            .lstrip_blocks(true)
            .keep_trailing_newline(true)
            .build()?,
    );
    env.set_auto_escape_callback(|_| AutoEscape::None);
    env.set_undefined_behavior(UndefinedBehavior::Strict);
    env.add_filter("html", |s: &str| escape(s));
    env.add_filter("fixed", |x: f64, digits: usize| format!("{x:.digits$}"));
    env.add_template("report.md", include_str!("../templates/report.md.jinja"))?;
    env.add_template(
        "report.html",
        include_str!("../templates/report.html.jinja"),
    )?;
    Ok(env)
}

/// Writes `out/report.md` and `out/report.html`: the claims on `scenario`,
/// the campaigns' lines, the run times and the SVGs of `folders` (heading,
/// sub-directory of `out`).
pub(crate) fn write_reports(
    out: &Path,
    scenario: &Scenario,
    claims: &[Claim],
    campaign: &[String],
    timings: &[(String, f64)],
    quick: bool,
    folders: &[(String, &str)],
) -> Result<()> {
    let on = if scenario.source() == dfacs_scenario::NOMINAL_SOURCE {
        "the embedded scenario".to_string()
    } else {
        format!("scenario `{}`", scenario.name())
    };
    let identity = format!(
        "Scenario: `{}` from {} ({}).",
        scenario.name(),
        scenario.source(),
        scenario.hash()
    );
    let data = ReportData {
        on,
        identity,
        quick,
        claims: claims.iter().map(ClaimRow::of).collect(),
        campaign,
        timings,
        sections: sections(out, folders)?,
    };
    let env = environment()?;
    for name in ["report.md", "report.html"] {
        let text = env
            .get_template(name)?
            .render(Serde(&data))
            .in_step(|| format!("rendering {name}"))?;
        write_whole(&out.join(name), text.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::Threshold;

    /// A claim labelled `label` with `checks` and `premises`.
    fn claim(label: &'static str, checks: Vec<Check>, premises: Vec<Premise>) -> Claim {
        Claim {
            label,
            experiment: "x & y",
            paper: "p",
            measured: "a | b".into(),
            checks,
            premises,
        }
    }

    #[test]
    fn figures_split_at_top_level_semicolons_only() {
        let mut c = claim("E1", vec![], vec![]);
        c.measured =
            "peak 5.5; floor 3.5e-13 -> 3.3e-13 N (simple -> optimal; no-lever 3.3e-13 N); x"
                .into();
        assert_eq!(
            split_figures(&c),
            [
                "peak 5.5",
                "floor 3.5e-13 -> 3.3e-13 N (simple -> optimal; no-lever 3.3e-13 N)",
                "x"
            ]
        );
    }

    #[test]
    fn reports_render_every_claim_check_premise_and_figure() {
        let out = std::env::temp_dir().join(format!("dfacs-claims-report-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(out.join("x")).unwrap();
        std::fs::create_dir_all(out.join("campaign")).unwrap();
        std::fs::write(
            out.join("x/a.svg"),
            "<?xml version=\"1.0\"?>\n<svg>a</svg>\n",
        )
        .unwrap();
        let positive = Threshold::Above(0.0);
        let premise = |met| Premise {
            text: "r".into(),
            met,
            checks: vec![1],
        };
        let claims = [
            claim(
                "E1",
                vec![
                    Check::new("c0", 1.0, positive),
                    Check::new("c1", 0.0, positive),
                ],
                vec![premise(true)],
            ),
            claim("E2", vec![Check::undecided("u <1>", 1.0, positive)], vec![]),
            // A premise that excuses no check: no "(check ...)".
            claim(
                "E3",
                vec![],
                vec![Premise {
                    checks: vec![],
                    ..premise(false)
                }],
            ),
        ];
        let timings = [("E1 x".to_string(), 1.26), ("total".to_string(), 2.0)];
        let folders = [
            ("E1 x".to_string(), "x"),
            ("campaign".to_string(), "campaign"),
        ];
        let scenario = Scenario::nominal();
        let campaign = ["`m`: 1".to_string()];
        write_reports(
            &out, &scenario, &claims, &campaign, &timings, true, &folders,
        )
        .unwrap();
        let read = |name: &str| std::fs::read_to_string(out.join(name)).unwrap();
        let hash = scenario.hash();
        let md = format!(
            "# dfacs reproduce: the paper's claims on the embedded scenario\n\n\
             Scenario: `nominal` from <embedded scenarios/nominal.toml> ({hash}).\n\n\
             **Quick mode**: short runs; figures are noisier and verdicts indicative.\n\n\
             | | experiment | verdict | its checks |\n| --- | --- | --- | --- |\n\
             | [E1](#e1) | x & y | **partly** | 1 holds, 1 does not hold |\n\
             | [E2](#e2) | x & y | **inconclusive** | 1 undecided |\n\
             | [E3](#e3) | x & y | **inconclusive** | no checks |\n\n\
             A claim's verdict is `premise not met` when every check that fails rests on\n\
             a premise of the paper this scenario does not meet (a regime the paper\n\
             assumed, not a disagreement); each check has its own verdict below.\n\n\
             ## E1\n\nx & y: **partly** (1 holds, 1 does not hold).\n\nPaper: p\n\n\
             | # | check | measured | needed | verdict |\n| --- | --- | --- | --- | --- |\n\
             | 1 | c0 | 1.0000 | > 0 | holds |\n| 2 | c1 | 0.0000 | > 0 | does not hold |\n\n\
             Premises:\n\n- met (check 2): r\n\nMeasured here:\n\n- a | b\n\n\
             ## E2\n\nx & y: **inconclusive** (1 undecided).\n\nPaper: p\n\n\
             | # | check | measured | needed | verdict |\n| --- | --- | --- | --- | --- |\n\
             | 1 | u <1> | 1.0000 | > 0 | inconclusive |\n\nMeasured here:\n\n- a | b\n\n\
             ## E3\n\nx & y: **inconclusive** (no checks).\n\nPaper: p\n\n\
             | # | check | measured | needed | verdict |\n| --- | --- | --- | --- | --- |\n\n\
             Premises:\n\n- **not met**: r\n\nMeasured here:\n\n- a | b\n\n\
             ## Campaigns (`campaign/`, `campaign-e7/`, scenarios `campaign.toml`, `campaign-e7.toml`)\n\n\
             - `m`: 1\n\n\
             ## Run times\n\n- E1 x: 1.3 s\n- total: 2.0 s\n\n\
             ## Figures\n\n### E1 x\n\n![x/a.svg](x/a.svg)\n\n"
        );
        assert_eq!(read("report.md"), md);
        let html = read("report.html");
        let body = html.split_once("</head><body>\n").unwrap().1;
        let row = |label: &str, lower: &str, verdict: &str, tally: &str| {
            format!(
                "<tr><td><a href=\"#{lower}\">{label}</a></td><td>x &amp; y</td><td><b>{verdict}</b></td><td>{tally}</td></tr>\n"
            )
        };
        let table = "<table><tr><th>#</th><th>check</th><th>measured</th><th>needed</th><th>verdict</th></tr>\n";
        let expected = format!(
            "<h1>dfacs reproduce: the paper's claims on the embedded scenario</h1>\n\
             <p>Scenario: nominal from &lt;embedded scenarios/nominal.toml&gt; ({hash}).</p>\n\
             <p><b>Quick mode</b>: short runs; figures are noisier and verdicts indicative.</p>\n\
             <table><tr><th></th><th>experiment</th><th>verdict</th><th>its checks</th></tr>\n\
             {}{}{}</table>\n\
             <p>A claim's verdict is <i>premise not met</i> when every check that fails rests on a premise of the paper this scenario does not meet (a regime the paper assumed, not a disagreement); each check has its own verdict below.</p>\n\
             <h2 id=\"e1\">E1: partly</h2>\n<p>x &amp; y (1 holds, 1 does not hold).</p>\n<p>Paper: p</p>\n{table}\
             <tr><td>1</td><td>&#10003; c0</td><td>1.0000</td><td>&gt; 0</td><td>holds</td></tr>\n\
             <tr><td>2</td><td>&#10007; c1</td><td>0.0000</td><td>&gt; 0</td><td>does not hold</td></tr>\n\
             </table>\n<p>Premises:</p>\n<ul>\n<li>met (check 2): r</li>\n</ul>\n\
             <p>Measured here:</p>\n<ul>\n<li>a | b</li>\n</ul>\n\
             <h2 id=\"e2\">E2: inconclusive</h2>\n<p>x &amp; y (1 undecided).</p>\n<p>Paper: p</p>\n{table}\
             <tr><td>1</td><td>? u &lt;1&gt;</td><td>1.0000</td><td>&gt; 0</td><td>inconclusive</td></tr>\n\
             </table>\n<p>Measured here:</p>\n<ul>\n<li>a | b</li>\n</ul>\n\
             <h2 id=\"e3\">E3: inconclusive</h2>\n<p>x &amp; y (no checks).</p>\n<p>Paper: p</p>\n{table}\
             </table>\n<p>Premises:</p>\n<ul>\n<li><b>not met</b>: r</li>\n</ul>\n\
             <p>Measured here:</p>\n<ul>\n<li>a | b</li>\n</ul>\n\
             <h2>Campaigns</h2>\n<ul>\n<li>m: 1</li>\n</ul>\n\
             <h2>Figures</h2>\n<h3>E1 x</h3>\n\
             <figure><svg>a</svg>\n<figcaption>x/a.svg</figcaption></figure>\n</body></html>\n",
            row("E1", "e1", "partly", "1 holds, 1 does not hold"),
            row("E2", "e2", "inconclusive", "1 undecided"),
            row("E3", "e3", "inconclusive", "no checks"),
        );
        assert_eq!(body, expected);
        std::fs::remove_dir_all(&out).ok();
    }
}
