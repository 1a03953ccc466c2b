//! Keeps GUIDE.md honest about the scenario format and the subcommands.
//!
//! The scenario reference in GUIDE.md is every Markdown table row between
//! `<!-- scenario-reference:begin -->` and `<!-- scenario-reference:end -->`,
//! each of the form
//!
//! ```text
//! | `full.key.path` | unit | type | default | allowed | meaning |
//! ```
//!
//! with the full dotted key path (arrays of tables flattened as
//! `section.key`, like tables) and a type written `string`, `integer`,
//! `float`, `bool`, optionally with array dimensions: `float[3]`,
//! `float[3][3]`, `float[]` (any length). Header and `---` rows are skipped.
//! The tests check, against the real parser (`dfacs_scenario::ScenarioFile`,
//! serde with `deny_unknown_fields`, so an unknown key is an error):
//!
//! 1. every key path of `scenarios/nominal.toml` and `scenarios/lpf.toml` has
//!    a row;
//! 2. every row's key is accepted by the parser: the nominal file with every
//!    listed key added that it lacks (its value copied from a shipped
//!    scenario that has it, else made up from the row's type) must
//!    deserialise; a row naming a key the parser does not know, or with a
//!    type it does not take, fails;
//! 3. the type column matches every shipped value, and "required" in the
//!    default column is right: removing a required key from the nominal file
//!    makes it fail to deserialise, removing any other one does not;
//! 4. every subcommand listed by `dfacs --help` has a GUIDE.md heading that
//!    names it as `` `dfacs <subcommand>` ``;
//! 5. every in-page link of GUIDE.md (`](#anchor)`) names one of its headings.
//!
//! Those run in well under a second. The figures the guide quotes from runs
//! are recomputed and must appear in it as printed: loop margins, the regime
//! map's lines, and the full `dfacs reproduce` of the nominal and lpf
//! scenarios (about a minute). Its Python snippets run too, in a virtual
//! environment under the target directory.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use dfacs_scenario::ScenarioFile;
use toml::{Table, Value};

mod common;
use common::{subcommands, Cleanup};

const BEGIN: &str = "<!-- scenario-reference:begin -->";
const END: &str = "<!-- scenario-reference:end -->";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn guide() -> String {
    std::fs::read_to_string(root().join("GUIDE.md")).expect("GUIDE.md at the repository root")
}

/// One row of the scenario reference.
#[derive(Debug)]
struct Row {
    key: String,
    unit: String,
    ty: String,
    default: String,
    line: usize,
}

/// The rows between the markers, in order.
fn reference_rows(guide: &str) -> Vec<Row> {
    let begin = guide.find(BEGIN).expect("GUIDE.md has the begin marker");
    let end = guide.find(END).expect("GUIDE.md has the end marker");
    assert!(begin < end, "the begin marker comes before the end marker");
    let first_line = guide[..begin].lines().count();
    let mut rows = Vec::new();
    for (i, line) in guide[begin..end].lines().enumerate() {
        let line = line.trim();
        if !line.starts_with('|') {
            continue;
        }
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let at = first_line + i;
        assert_eq!(
            cells.len(),
            6,
            "GUIDE.md line {at}: a reference row has 6 cells (key, unit, type, default, allowed, meaning): {line}"
        );
        if cells[0] == "key" || cells[0].starts_with("---") {
            continue;
        }
        let key = cells[0]
            .strip_prefix('`')
            .and_then(|k| k.strip_suffix('`'))
            .unwrap_or_else(|| panic!("GUIDE.md line {at}: the key is not in backticks: {line}"));
        rows.push(Row {
            key: key.to_string(),
            unit: cells[1].to_string(),
            ty: cells[2].to_string(),
            default: cells[3].to_string(),
            line: at,
        });
    }
    assert!(!rows.is_empty(), "no reference rows between the markers");
    rows
}

fn load(name: &str) -> Table {
    let path = root().join("scenarios").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    text.parse::<Table>()
        .unwrap_or_else(|e| panic!("{path:?}: not TOML: {e}"))
}

/// Every `scenarios/*.toml`, by file name.
fn shipped() -> BTreeMap<String, Table> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir(root().join("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            out.insert(name.clone(), load(&name));
        }
    }
    out
}

/// Is `v` an array of tables (a `[[section]]`)?
fn is_table_array(v: &Value) -> bool {
    matches!(v, Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_table))
}

/// Every leaf key path with its values (one per array-of-tables element).
fn flatten(prefix: &str, table: &Table, out: &mut BTreeMap<String, Vec<Value>>) {
    for (k, v) in table {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(t) => flatten(&path, t, out),
            Value::Array(a) if is_table_array(v) => {
                for t in a {
                    flatten(&path, t.as_table().unwrap(), out);
                }
            }
            _ => out.entry(path).or_default().push(v.clone()),
        }
    }
}

fn keys_of(table: &Table) -> BTreeMap<String, Vec<Value>> {
    let mut out = BTreeMap::new();
    flatten("", table, &mut out);
    out
}

/// Deserialises `table` as the raw scenario file (no range checks).
fn parse(table: &Table) -> Result<(), String> {
    let text = toml::to_string(table).map_err(|e| e.to_string())?;
    toml::from_str::<ScenarioFile>(&text)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// Does `v` have type `ty` (`float[3][3]`, `string`, ...)?
fn has_type(v: &Value, ty: &str) -> bool {
    if let Some(inner) = ty.strip_suffix(']') {
        let (element, len) = inner
            .rsplit_once('[')
            .expect("a type `base[n]` or `base[]`");
        let Value::Array(a) = v else { return false };
        let len_ok = len.is_empty() || len.parse::<usize>().ok() == Some(a.len());
        return len_ok && a.iter().all(|x| has_type(x, element));
    }
    match ty {
        "float" => v.is_float() || v.is_integer(),
        "integer" => v.is_integer(),
        "bool" => v.is_bool(),
        "string" => v.is_str(),
        other => panic!("unknown type `{other}` in the reference"),
    }
}

/// A value of type `ty`.
fn example(ty: &str) -> Value {
    if let Some(inner) = ty.strip_suffix(']') {
        let (element, len) = inner
            .rsplit_once('[')
            .expect("a type `base[n]` or `base[]`");
        let n = if len.is_empty() {
            1
        } else {
            len.parse().unwrap()
        };
        return Value::Array(vec![example(element); n]);
    }
    match ty {
        "float" => Value::Float(1.0),
        "integer" => Value::Integer(0),
        "bool" => Value::Boolean(false),
        "string" => Value::String("x".into()),
        other => panic!("unknown type `{other}` in the reference"),
    }
}

/// Does a `[[...]]` array of tables sit at `path` in any shipped scenario?
fn table_array_somewhere(path: &[&str], scenarios: &BTreeMap<String, Table>) -> bool {
    fn find(table: &Table, path: &[&str]) -> bool {
        let Some(v) = table.get(path[0]) else {
            return false;
        };
        if path.len() == 1 {
            return is_table_array(v);
        }
        match v {
            Value::Table(t) => find(t, &path[1..]),
            Value::Array(a) => a
                .iter()
                .filter_map(Value::as_table)
                .any(|t| find(t, &path[1..])),
            _ => false,
        }
    }
    scenarios.values().any(|t| find(t, path))
}

/// Sets `key` (dotted) to `value` in `table` unless it is there, creating
/// the tables (or, where a shipped scenario has one, arrays of tables) on
/// the way.
fn insert(table: &mut Table, key: &str, value: Value, scenarios: &BTreeMap<String, Table>) {
    let parts: Vec<&str> = key.split('.').collect();
    let mut current = table;
    for i in 0..parts.len() - 1 {
        let part = parts[i];
        if !current.contains_key(part) {
            let fresh = if table_array_somewhere(&parts[..=i], scenarios) {
                Value::Array(vec![Value::Table(Table::new())])
            } else {
                Value::Table(Table::new())
            };
            current.insert(part.to_string(), fresh);
        }
        current = match current.get_mut(part).unwrap() {
            Value::Table(t) => t,
            Value::Array(a) => match a.first_mut() {
                Some(Value::Table(t)) => t,
                _ => panic!("`{key}`: `{part}` is an array but not of tables"),
            },
            _ => panic!("`{key}`: `{part}` is a value, not a table"),
        };
    }
    current
        .entry(parts[parts.len() - 1].to_string())
        .or_insert(value);
}

/// Removes `key` (dotted) from `table`, from every element of an array of
/// tables on the way; whether anything was removed.
fn remove(table: &mut Table, parts: &[&str]) -> bool {
    if parts.len() == 1 {
        return table.remove(parts[0]).is_some();
    }
    match table.get_mut(parts[0]) {
        Some(Value::Table(t)) => remove(t, &parts[1..]),
        Some(Value::Array(a)) => a
            .iter_mut()
            .filter_map(Value::as_table_mut)
            .fold(false, |any, t| remove(t, &parts[1..]) | any),
        _ => false,
    }
}

#[test]
fn every_shipped_key_is_in_the_reference() {
    let rows = reference_rows(&guide());
    let listed: Vec<&str> = rows.iter().map(|r| r.key.as_str()).collect();
    let mut missing = Vec::new();
    for file in ["nominal.toml", "lpf.toml"] {
        for key in keys_of(&load(file)).keys() {
            if !listed.contains(&key.as_str()) {
                missing.push(format!("{file}: {key}"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "keys of the shipped scenarios missing from GUIDE.md's scenario reference:\n  {}",
        missing.join("\n  ")
    );
    let mut seen = std::collections::BTreeSet::new();
    for r in &rows {
        assert!(
            seen.insert(&r.key),
            "GUIDE.md line {}: `{}` is listed twice",
            r.line,
            r.key
        );
    }
}

#[test]
fn every_reference_key_is_accepted_by_the_parser() {
    let rows = reference_rows(&guide());
    let scenarios = shipped();
    let nominal = load("nominal.toml");
    parse(&nominal).expect("the nominal scenario parses");
    let mut known: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    for t in scenarios.values() {
        for (k, v) in keys_of(t) {
            known.entry(k).or_default().extend(v);
        }
    }
    let mut doc = nominal.clone();
    let mut added = Vec::new();
    for r in &rows {
        let value = match known.get(&r.key) {
            Some(values) => values[0].clone(),
            None => {
                added.push(r.key.as_str());
                example(&r.ty)
            }
        };
        insert(&mut doc, &r.key, value, &scenarios);
    }
    if let Err(e) = parse(&doc) {
        panic!(
            "the nominal scenario with every key of GUIDE.md's reference does not parse \
             (keys in no shipped scenario, set from their type: {added:?}):\n{e}"
        );
    }
    // The check above can fail: a made-up key is rejected.
    let mut bogus = nominal.clone();
    insert(
        &mut bogus,
        "geometry.not_a_key_m",
        Value::Float(1.0),
        &scenarios,
    );
    assert!(parse(&bogus).is_err(), "unknown keys must be rejected");
}

#[test]
fn the_reference_is_the_key_registry() {
    // `dfacs_scenario::keys` declares every key once (type, unit, whether a
    // file must give it); the reference must list the same keys with the
    // same columns (`-` for dimensionless).
    use dfacs_scenario::keys::{key, KEYS};
    let rows = reference_rows(&guide());
    let mut wrong = Vec::new();
    for r in &rows {
        let Some(k) = key(&r.key) else {
            wrong.push(format!(
                "line {}: `{}` is not a registered key",
                r.line, r.key
            ));
            continue;
        };
        let documented = if r.unit == "-" { "1" } else { r.unit.as_str() };
        if k.unit != documented {
            wrong.push(format!(
                "line {}: `{}` is in `{documented}` in GUIDE.md, `{}` in the registry",
                r.line, r.key, k.unit
            ));
        }
        if k.ty.name() != r.ty {
            wrong.push(format!(
                "line {}: `{}` is `{}` in GUIDE.md, `{}` in the registry",
                r.line,
                r.key,
                r.ty,
                k.ty.name()
            ));
        }
        if k.required != r.default.starts_with("required") {
            wrong.push(format!(
                "line {}: `{}` has default `{}` in GUIDE.md, required {} in the registry",
                r.line, r.key, r.default, k.required
            ));
        }
    }
    for k in KEYS {
        if !rows.iter().any(|r| r.key == k.path) {
            wrong.push(format!(
                "`{}` is registered but not in GUIDE.md's reference",
                k.path
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn reference_types_and_required_marks_are_right() {
    let rows = reference_rows(&guide());
    let scenarios = shipped();
    let nominal = load("nominal.toml");
    let mut wrong = Vec::new();
    for r in &rows {
        for (file, t) in &scenarios {
            for v in keys_of(t).get(&r.key).into_iter().flatten() {
                if !has_type(v, &r.ty) {
                    wrong.push(format!(
                        "line {}: `{}` is `{}` in GUIDE.md but {file} has {v}",
                        r.line, r.key, r.ty
                    ));
                }
            }
        }
        let mut without = nominal.clone();
        let parts: Vec<&str> = r.key.split('.').collect();
        if !remove(&mut without, &parts) {
            continue; // not in the nominal file: nothing to remove
        }
        let required = r.default.starts_with("required");
        match (required, parse(&without)) {
            (true, Ok(())) => wrong.push(format!(
                "line {}: `{}` is marked required but the file parses without it",
                r.line, r.key
            )),
            (false, Err(e)) => wrong.push(format!(
                "line {}: `{}` has default `{}` but the file fails without it: {e}",
                r.line, r.key, r.default
            )),
            _ => {}
        }
    }
    assert!(
        wrong.is_empty(),
        "GUIDE.md's scenario reference:\n  {}",
        wrong.join("\n  ")
    );
}

#[test]
fn every_subcommand_has_a_section() {
    let guide = guide();
    let headings: Vec<&str> = guide.lines().filter(|l| l.starts_with('#')).collect();
    let missing: Vec<String> = subcommands()
        .into_iter()
        .filter(|name| {
            let tag = format!("`dfacs {name}");
            !headings.iter().any(|h| {
                h.match_indices(&tag).any(|(i, _)| {
                    matches!(h[i + tag.len()..].chars().next(), Some('`') | Some(' '))
                })
            })
        })
        .collect();
    assert!(
        missing.is_empty(),
        "subcommands of `dfacs --help` without a GUIDE.md heading naming `dfacs <name>`: {missing:?}"
    );
}

#[test]
fn guide_links_resolve_to_headings() {
    // In-page links `](#anchor)` must name a heading (GitHub's anchor rule:
    // lower case, spaces to dashes, punctuation other than - and _ dropped).
    let guide = guide();
    let anchors: Vec<String> = guide
        .lines()
        .filter(|l| l.starts_with('#'))
        .map(|h| {
            h.trim_start_matches('#')
                .trim()
                .to_lowercase()
                .chars()
                .filter_map(|c| match c {
                    ' ' => Some('-'),
                    c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
                    _ => None,
                })
                .collect()
        })
        .collect();
    let mut broken = Vec::new();
    for (i, _) in guide.match_indices("](#") {
        let rest = &guide[i + 3..];
        let anchor = &rest[..rest.find(')').unwrap()];
        if !anchors.iter().any(|a| a == anchor) {
            broken.push(anchor.to_string());
        }
    }
    assert!(broken.is_empty(), "broken in-page links: {broken:?}");
}

#[test]
fn arrays_of_tables_flatten_as_section_key() {
    let table: Table = "[a]\nx = 1\n[[a.b]]\ny = [1, 2]\n[[a.b]]\ny = [3]\nz = true\n"
        .parse()
        .unwrap();
    let keys: Vec<String> = keys_of(&table).into_keys().collect();
    assert_eq!(keys, ["a.b.y", "a.b.z", "a.x"]);
    let mut without = table.clone();
    assert!(remove(&mut without, &["a", "b", "y"]));
    assert_eq!(
        keys_of(&without).into_keys().collect::<Vec<_>>(),
        ["a.b.z", "a.x"]
    );
    let shipped = BTreeMap::from([("t.toml".to_string(), table)]);
    let mut fresh = Table::new();
    insert(&mut fresh, "a.b.w", Value::Float(1.0), &shipped);
    assert!(is_table_array(&fresh["a"]["b"]), "{fresh}");
}

// Figures the guide quotes from runs, recomputed here so they cannot go
// stale: each is formatted as the guide prints it and must appear there.

/// Asserts `guide` quotes every one of `figures`, naming what each is.
fn assert_quoted(guide: &str, figures: &[(String, &str)]) {
    let stale: Vec<String> = figures
        .iter()
        .filter(|(text, _)| !guide.contains(text.as_str()))
        .map(|(text, what)| format!("{what}: `{text}`"))
        .collect();
    assert!(
        stale.is_empty(),
        "GUIDE.md does not quote the measured figures:\n  {}",
        stale.join("\n  ")
    );
}

#[test]
fn quoted_margins_are_the_measured_ones() {
    use dfacs::dynamics::{loop_margins, ClosedLoop, LoopGroup};
    use dfacs::geometry::SchemeKind;
    use dfacs::scenario::Scenario;
    let margins = |s: &Scenario, group: LoopGroup| {
        let cl = ClosedLoop::new(s, SchemeKind::Optimal).unwrap();
        let m = loop_margins(&cl, 1e-5, 200).unwrap();
        m.into_iter().find(|m| m.group == group).unwrap()
    };
    let nominal = Scenario::nominal();
    let drag_free = margins(&nominal, LoopGroup::DragFree);
    let suspension = margins(&nominal, LoopGroup::Suspension);
    let mut figures = vec![
        (
            format!("{:.4} Hz with", drag_free.crossover_hz),
            "drag-free crossover",
        ),
        (
            format!("{:.1} deg of phase margin", drag_free.phase_margin_deg),
            "drag-free phase margin",
        ),
        (
            format!("{:.0} dB of\ngain margin", drag_free.gain_margin_db),
            "drag-free gain margin",
        ),
        (
            format!("1.5 mHz with {:.1} deg", suspension.phase_margin_deg),
            "suspension phase margin",
        ),
    ];
    // The roll-off example: corners at 5 x the crossover, orders 1 and 2.
    for order in [1, 2] {
        let text = dfacs::scenario::NOMINAL_TOML.replacen(
            "computation_delay_samples = 0",
            &format!(
                "computation_delay_samples = 0\n[control.drag_free]\nroll_off_hz = 1.0\n\
                 roll_off_order = {order}\n[control.suspension]\nroll_off_hz = 7.5e-3\n\
                 roll_off_order = {order}\n"
            ),
            1,
        );
        let s = Scenario::from_toml("roll-off.toml", &text).unwrap();
        let (df, sus) = (
            margins(&s, LoopGroup::DragFree).phase_margin_deg,
            margins(&s, LoopGroup::Suspension).phase_margin_deg,
        );
        figures.push(match order {
            1 => (
                format!(
                    "leaves {df:.1} deg on the drag-free loops\nand {sus:.1} deg on suspension"
                ),
                "order-1 roll-off phase margins",
            ),
            _ => (
                format!("order 2 {df:.1} and {sus:.1} deg"),
                "order-2 roll-off phase margins",
            ),
        });
    }
    assert_quoted(&guide(), &figures);
}

#[test]
fn quoted_regime_figures_are_the_measured_ones() {
    // The marked scenarios' closing lines (independent of the grid).
    let out = std::env::temp_dir().join(format!("dfacs-guide-regime-{}", std::process::id()));
    let lpf = root().join("scenarios/lpf.toml");
    let run = Command::new(env!("CARGO_BIN_EXE_dfacs"))
        .args(["regime", "--points", "2", "--mark"])
        .arg(&lpf)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let mut figures: Vec<(String, &str)> = stderr
        .lines()
        .filter(|l| l.starts_with("  nominal (") || l.starts_with("  lpf ("))
        .map(|l| (l.to_string(), "a marked scenario's regime line"))
        .collect();
    assert_eq!(figures.len(), 2, "{stderr}");
    std::fs::remove_dir_all(&out).ok();
    // The simple scheme's closed-loop cross-talk over the default grid runs
    // from the light fast corner to the light slow one (it falls with mass
    // and with crossover); the optimal scheme's is the same everywhere.
    use dfacs::experiments::regime::{point, variant, RegimeConfig};
    let nominal = dfacs::scenario::Scenario::nominal();
    let grid = RegimeConfig::new(PathBuf::new());
    let corner = |mass_kg: f64, crossover_hz: f64| {
        point(&variant(&nominal, mass_kg, crossover_hz).unwrap()).crosstalk_over_requirement
    };
    let fast = corner(grid.mass_kg[0], grid.crossover_hz[1]);
    let slow = corner(grid.mass_kg[0], grid.crossover_hz[0]);
    figures.push((
        format!(
            "spans {:.2} to {:.0} over the default grid",
            fast[0], slow[0]
        ),
        "the simple scheme's cross-talk range",
    ));
    figures.push((
        format!("the optimal scheme's is {:.3} everywhere", fast[1]),
        "the optimal scheme's cross-talk",
    ));
    assert!((slow[1] / fast[1] - 1.0).abs() < 1e-6, "{slow:?} {fast:?}");
    assert_quoted(&guide(), &figures);
}

/// `text` with every run of whitespace one space, so a figure the guide
/// wraps over two lines still matches.
fn flat(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The token of `line` after the first `marker` (up to a space, comma,
/// semicolon or bracket), e.g. `after(line, "F_y1 jitter ")` -> `0.10`.
fn after<'a>(line: &'a str, marker: &str) -> &'a str {
    let at = line
        .find(marker)
        .unwrap_or_else(|| panic!("`{marker}` not in `{line}`"))
        + marker.len();
    let rest = &line[at..];
    let end = rest
        .find([' ', ',', ';', '(', ')', '/'])
        .unwrap_or(rest.len());
    &rest[..end]
}

/// The token after the `n`-th (0-based) `marker` of `line`.
fn after_nth<'a>(line: &'a str, marker: &str, n: usize) -> &'a str {
    let (at, _) = line
        .match_indices(marker)
        .nth(n)
        .unwrap_or_else(|| panic!("no {n}-th `{marker}` in `{line}`"));
    after(&line[at..], marker)
}

fn value(token: &str) -> f64 {
    token
        .parse()
        .unwrap_or_else(|_| panic!("`{token}` is not a number"))
}

/// A fall `1 - b/a` in percent, as the guide rounds it.
fn fall_pct(a: &str, b: &str) -> String {
    format!("{:.0}", 100.0 * (1.0 - value(b) / value(a)))
}

/// A full `dfacs reproduce` of `scenario` (None: the embedded one): its
/// claim lines by label (`E1` -> `premise not met  ...`, spaces collapsed)
/// and its folder.
struct Reproduced {
    lines: BTreeMap<String, String>,
    dir: PathBuf,
}

impl Reproduced {
    fn verdict(&self, label: &str) -> &str {
        let line = &self.lines[label];
        [
            "premise not met",
            "does not hold",
            "holds",
            "partly",
            "inconclusive",
        ]
        .into_iter()
        .find(|v| line.starts_with(v))
        .unwrap_or_else(|| panic!("{label}: no verdict in `{line}`"))
    }

    fn summary(&self, experiment: &str) -> serde_json::Value {
        let path = self.dir.join(experiment).join("summary.json");
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
    }
}

/// The nominal and lpf reproduce runs, side by side (each keeps about one
/// core busy), as the guide quotes them.
fn reproduce_both() -> ([Reproduced; 2], Cleanup) {
    let base = std::env::temp_dir().join(format!("dfacs-guide-reproduce-{}", std::process::id()));
    let cleanup = Cleanup(base.clone());
    let spawn = |name: &str, scenario: Option<PathBuf>| {
        let dir = base.join(name);
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_dfacs"));
        cmd.args(["reproduce", "--quiet", "--out"]).arg(&dir);
        if let Some(s) = scenario {
            cmd.arg("--scenario").arg(s);
        }
        cmd.stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped());
        (cmd.spawn().unwrap(), dir)
    };
    let runs = [
        spawn("nominal", None),
        spawn("lpf", Some(root().join("scenarios/lpf.toml"))),
    ];
    let runs = runs.map(|(child, dir)| {
        let out = child.wait_with_output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "{stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let lines = stdout
            .lines()
            .filter_map(|l| {
                let (label, rest) = l.split_once(' ')?;
                (label.len() == 2 && label.starts_with('E'))
                    .then(|| (label.to_string(), flat(rest)))
            })
            .collect::<BTreeMap<_, _>>();
        assert_eq!(lines.len(), 8, "{stdout}");
        Reproduced { lines, dir }
    });
    (runs, cleanup)
}

/// The figures the guide quotes from full `dfacs reproduce` runs, on the
/// nominal scenario and on `scenarios/lpf.toml` (the experiment sections,
/// the `reproduce` section and its premise table): verdicts, line and floor
/// figures, the E7 medians, recomputed and formatted as the guide prints
/// them. About a minute: the two runs go side by side.
/// FNV-1a, 64 bits: the gallery manifest's fingerprint of a figure.
fn fnv1a64(data: &[u8]) -> u64 {
    data.iter().fold(0xCBF2_9CE4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01B3)
    })
}

/// The guide's figure gallery is the figures of this code: each source SVG
/// of `docs/gallery/manifest.tsv` in the reproduce folder `dir` hashes to
/// its recorded value, each PNG exists, and the guide shows each one.
fn assert_gallery_current(dir: &Path) {
    let manifest = std::fs::read_to_string(root().join("docs/gallery/manifest.tsv")).unwrap();
    let guide = guide();
    let mut stale = Vec::new();
    let mut entries = 0;
    for line in manifest.lines().filter(|l| !l.starts_with('#')) {
        let fields: Vec<&str> = line.split('\t').collect();
        let [png, source, hash] = fields[..] else {
            panic!("manifest.tsv: {line:?}");
        };
        entries += 1;
        assert!(root().join("docs/gallery").join(png).is_file(), "{png}");
        assert!(
            guide.contains(&format!("](docs/gallery/{png})")),
            "GUIDE.md's gallery lacks {png}"
        );
        let svg = std::fs::read(dir.join(source)).unwrap_or_else(|e| panic!("{source}: {e}"));
        if format!("{:016x}", fnv1a64(&svg)) != hash {
            stale.push(source);
        }
    }
    assert!(entries >= 10, "{entries} gallery figures");
    assert!(
        stale.is_empty(),
        "the gallery is stale for {stale:?}: run `python3 scripts/gallery.py DIR` on a full \
         `dfacs reproduce --out DIR`"
    );
}

#[test]
fn quoted_reproduce_figures_are_the_measured_ones() {
    let ([nominal, lpf], _cleanup) = reproduce_both();
    assert_gallery_current(&nominal.dir);
    // Every figure of both runs: no two legend entries drawn alike.
    for run in [&nominal, &lpf] {
        assert!(
            common::assert_distinct_legends(&run.dir) >= 20,
            "{}",
            run.dir.display()
        );
    }
    let (n, l) = (&nominal.lines, &lpf.lines);
    // --scenario reaches every step (the flag walk counts on it): each
    // claim line differs, except E7's, whose TM1 estimate barely depends on
    // the S/C and may print the same digits on both; there the estimator's
    // results at full precision (single run and campaign medians) differ.
    for label in n.keys().filter(|l| *l != "E7") {
        assert_ne!(n[label], l[label], "{label}: the same on both scenarios");
    }
    if n["E7"] == l["E7"] {
        let single = |run: &Reproduced| {
            let s = run.summary("estimator-run");
            (s["tm1"].clone(), s["tm2"].clone())
        };
        let campaign = |run: &Reproduced| run.summary("campaign-e7")["metrics"].clone();
        assert_ne!(single(&nominal), single(&lpf), "E7: the same single run");
        assert_ne!(campaign(&nominal), campaign(&lpf), "E7: the same campaign");
    }
    let mut figures: Vec<(String, &str)> = Vec::new();
    let mut quote = |text: String, what: &'static str| figures.push((flat(&text), what));

    // E1: the floors of F_y1 and F_z2 and their premises.
    for (run, what) in [(n, "nominal E1"), (l, "lpf E1")] {
        let e1 = &run["E1"];
        assert!(e1.contains("F_y1 ") && e1.contains("-> "), "{what}: {e1}");
    }
    let e1 = &n["E1"];
    let (fy_s, fy_o) = (
        after(e1, "F_y1 "),
        after(e1, &format!("F_y1 {} -> ", after(e1, "F_y1 "))),
    );
    let (fz_s, fz_o) = (
        after(e1, "F_z2 "),
        after(e1, &format!("F_z2 {} -> ", after(e1, "F_z2 "))),
    );
    let (p_y, p_z) = (fall_pct(fy_s, fy_o), fall_pct(fz_s, fz_o));
    quote(
        format!("falls only {p_y} % ({fy_s} to {fy_o} N), F_z2's by {p_z} % ({fz_s} to {fz_o} N)"),
        "E1 section: nominal floor falls",
    );
    let own_y = format!("{:.0}", 100.0 * value(after(e1, "(y1_grs ")));
    quote(
        format!(
            "E1 {} (F_y1's floor falls only {p_y} %, {fy_s} to {fy_o} N, because its own GRS y \
             sensing sets {own_y} % of it; F_z2's falls {p_z} %)",
            nominal.verdict("E1")
        ),
        "reproduce section: nominal E1",
    );
    quote(
        format!(
            "| E1 | {} | jitter share F_y1 {} (y1_grs {}), F_z2 {}; floors fall {p_y} %, {p_z} % | {} | F_y1 {}, F_z2 {} (thrust {}, {}); floors fall {} %, {} % |",
            nominal.verdict("E1"),
            after(e1, "F_y1 jitter "),
            after(e1, "(y1_grs "),
            after(e1, "F_z2 jitter "),
            lpf.verdict("E1"),
            after(&l["E1"], "F_y1 jitter "),
            after(&l["E1"], "F_z2 jitter "),
            after_nth(&l["E1"], "thrust ", 0),
            after_nth(&l["E1"], "thrust ", 1),
            fall_pct(after(&l["E1"], "F_y1 "), after(&l["E1"], &format!("F_y1 {} -> ", after(&l["E1"], "F_y1 ")))),
            fall_pct(after(&l["E1"], "F_z2 "), after(&l["E1"], &format!("F_z2 {} -> ", after(&l["E1"], "F_z2 ")))),
        ),
        "premise table: E1",
    );
    // E1's lines and band RMS, from its summary.json.
    let fi = nominal.summary("force-injection");
    let injections = |scheme: &str, output: &str| -> Vec<serde_json::Value> {
        fi["schemes"][scheme]["outputs"][output]["injections"]
            .as_array()
            .unwrap()
            .clone()
    };
    let peak = |scheme: &str, output: &str, axis: &str| {
        injections(scheme, output)
            .iter()
            .find(|i| i["axis"] == axis)
            .unwrap()["peak_to_floor"]
            .as_f64()
            .unwrap()
    };
    quote(
        format!(
            "(peak-to-floor {:.1} and {:.0}) and the Z line in F_z2 ({:.1})",
            peak("simple", "F_y1", "X"),
            peak("simple", "F_y1", "Y"),
            peak("simple", "F_z2", "Z")
        ),
        "E1 section: simple peak-to-floor",
    );
    let optimal_max = ["optimal", "optimal-no-lever"]
        .iter()
        .flat_map(|s| fi["schemes"][s]["outputs"].as_object().unwrap().values())
        .flat_map(|o| o["injections"].as_array().unwrap())
        .map(|i| i["peak_to_floor"].as_f64().unwrap())
        .fold(0.0, f64::max);
    quote(
        format!("peak-to-floor near 1 ({optimal_max:.1} at most over the ten commands)"),
        "E1 section: optimal peak-to-floor",
    );
    let band = |scheme: &str| {
        fi["schemes"][scheme]["outputs"]["F_y1"]["band_rms_1_100_mhz"]
            .as_f64()
            .unwrap()
    };
    quote(
        format!(
            "falls from {:.1e} N to {:.1e} N",
            band("simple"),
            band("optimal")
        ),
        "E1 section: F_y1 band RMS",
    );

    // E2: the angular floors.
    let e2 = &n["E2"];
    let worst_fall = [
        after(e2, "left out) optimal/simple "),
        after(e2, "(N_y2), "),
    ]
    .iter()
    .map(|r| 100.0 * (1.0 - value(r)))
    .fold(0.0, f64::max);
    let own_ifo = after(e2, "(eta2_ifo ");
    assert_eq!(own_ifo, after(e2, "(phi1_ifo "), "{e2}");
    quote(
        format!(
            "| E2 | {} | N_y2 {}, N_z1 {} (their own IFO angles {own_ifo}); floors fall {worst_fall:.0} % | {} | N_y2 {}, N_z1 {} (premise not met for N_y2, yet its floor falls {} %",
            nominal.verdict("E2"),
            after(e2, "N_y2 jitter "),
            after(e2, "N_z1 jitter "),
            lpf.verdict("E2"),
            after(&l["E2"], "N_y2 jitter "),
            after(&l["E2"], "N_z1 jitter "),
            fall_pct("1", after(&l["E2"], "left out) optimal/simple ")),
        ),
        "premise table: E2",
    );
    quote(
        format!(
            "E2 {} (N_y2, N_z1 floors at 15-25 mHz fall {worst_fall:.0} % or less",
            nominal.verdict("E2")
        ),
        "reproduce section: nominal E2",
    );

    // E3: the fitted line and the undecided one.
    let e3 = &n["E3"];
    quote(
        format!(
            "E3 {} (exact responses equal in both schemes; F_y1 fitted within 3 sigma at SNR {:.0}; N_z2 undecided)",
            nominal.verdict("E3"),
            value(after(e3, "SNR "))
        ),
        "reproduce section: E3",
    );
    quote(
        format!("SNR {} in 100 000 s", after_nth(e3, "SNR ", 2)),
        "reproduce section: E3's undecided line",
    );

    // E4: the worst band and the jitter RMS.
    let e4 = &n["E4"];
    let first = e4[nominal.verdict("E4").len()..]
        .split(';')
        .next()
        .unwrap()
        .trim();
    quote(
        format!("E4 {}  {first}", nominal.verdict("E4")),
        "reproduce section: E4 line",
    );
    let cp = nominal.summary("control-performance");
    let rms = |output: &str| {
        let of = |s: &str| {
            cp["schemes"][s]["outputs"][output]["band_rms_1_100_mhz"]
                .as_f64()
                .unwrap()
        };
        assert!(
            (of("optimal") / of("simple") - 1.0).abs() < 0.01,
            "E4 {output}"
        );
        of("simple")
    };
    quote(
        format!(
            "({:.1e} m, {:.2e} rad, {:.2e} rad: `band_rms_1_100_mhz`",
            rms("y1"),
            rms("theta2"),
            rms("phi1")
        ),
        "E4 section: jitter RMS",
    );

    // E5: the factors and their premises.
    let (e5, e5_lpf) = (&n["E5"], &l["E5"]);
    assert_eq!(
        after(e5, "non-thrust Z jitter at 20 mHz "),
        after(e5_lpf, "non-thrust Z jitter at 20 mHz "),
        "the same Z figure"
    );
    quote(
        format!(
            "| E5 | {} | force: non-thrust Z jitter {} x the curve (not met); torque: {} x (met), factor {:.0} against 2.5 | {} | the same Z figure; torque factor {} |",
            nominal.verdict("E5"),
            after(e5, "non-thrust Z jitter at 20 mHz "),
            after(e5, "non-thrust Phi jitter at 20 mHz "),
            value(after(e5, "torques ")),
            lpf.verdict("E5"),
            after(e5_lpf, "torques "),
        ),
        "premise table: E5",
    );
    quote(
        format!("(torque factor {:.0})", value(after(e5, "torques "))),
        "E5 section: torque factor",
    );
    quote(
        format!(
            "puts {:.1e} m/sqrt(Hz) of jitter above the 2e-9 stand-in curve",
            value(after(e5, "nominal Z jitter at 20 mHz "))
        ),
        "premise section: the Z jitter",
    );

    // E6: the open-loop ratios.
    let e6 = &n["E6"];
    let tm2 = &e6[e6.find("tm2:").unwrap()..];
    quote(
        format!(
            "{} % at {} mHz (TM1, {}; TM2 {} %, {}), {} % at 30 mHz",
            after(e6, "max "),
            after(e6, "(at "),
            after(e6, "coefficient "),
            after(
                tm2,
                &format!("coefficient {}, ", after(tm2, "coefficient "))
            ),
            after(tm2, "coefficient "),
            after(
                e6,
                &format!(
                    "{} %), ",
                    after(e6, &format!("coefficient {}, ", after(e6, "coefficient ")))
                )
            ),
        ),
        "E6 section: the ratios",
    );
    quote(
        format!(
            "{} % (TM1) and {} % (TM2) at {} mHz",
            after(e6, "peak over 1-100 mHz "),
            after(tm2, "peak over 1-100 mHz "),
            after(
                e6,
                &format!(
                    "peak over 1-100 mHz {} % at ",
                    after(e6, "peak over 1-100 mHz ")
                )
            ),
        ),
        "E6 summary table: the peaks",
    );

    // E7: one seed and the medians over the campaign.
    let e7 = &n["E7"];
    quote(
        format!(
            "amplitude ratio {}, tracking limit {} mHz, estimate / requirement {} (TM1)",
            after(e7, "amplitude ratio "),
            after(e7, "tracking limit "),
            after(e7, "noise / requirement ")
        ),
        "E7 section: seed 1",
    );
    let medians = &e7[e7.find("realisations: ").unwrap() + "realisations: ".len()..];
    let parts: Vec<&str> = medians.split(", ").collect();
    let (m_amp, m_lim, m_noise) = (parts[0], parts[1].trim_end_matches(" mHz"), parts[2]);
    let split = |p: &str| {
        let (m, range) = p.split_once(" (").unwrap();
        (m.to_string(), range.trim_end_matches(')').to_string())
    };
    let lim = m_lim.replace(") mHz", ")");
    let ((a, ar), (t, tr), (q, qr)) = (split(m_amp), split(&lim), split(m_noise));
    let tr = tr.trim_end_matches(" mHz");
    quote(
        format!(
            "amplitude ratio {a} ({ar}), tracking limit {t} mHz ({tr}) and noise over requirement {q} ({qr})"
        ),
        "E7 section: medians",
    );

    // E8: the worst residual.
    let (e8, e8_lpf) = (&n["E8"], &l["E8"]);
    let worst = value(after(e8, "worst residual "));
    let at = &e8[e8.find("(").unwrap() + 1..e8.find(")").unwrap()];
    quote(
        format!("Nominally the worst residual is {worst:.1} % ({at})"),
        "E8 section",
    );
    quote(
        format!(
            "E8 {} ({} {worst:.1} % against \"about 2 % at most\"; the force rows 2.0-{} %)",
            nominal.verdict("E8"),
            at.split(' ').next().unwrap(),
            after(e8, "forces ")
        ),
        "reproduce section: E8",
    );
    quote(
        format!(
            "E8 {} on lpf (its worst residual is {} %, against {}'s {worst:.1} % nominally)",
            lpf.verdict("E8"),
            after(e8_lpf, "worst residual "),
            at.split(' ').next().unwrap()
        ),
        "premise section: E8 on lpf",
    );

    // The verdicts the reproduce section lists and the premise table's rows.
    quote(
        format!(
            "E4 {}, E5 {}, E6 {}, E7 {}, E8 {}",
            nominal.verdict("E4"),
            nominal.verdict("E5"),
            nominal.verdict("E6"),
            nominal.verdict("E7"),
            nominal.verdict("E8")
        ),
        "reproduce section: verdicts",
    );
    quote(
        format!(
            "| E6 | {} | (the open loop imposes the jitter: no regime premise) | {} |",
            nominal.verdict("E6"),
            lpf.verdict("E6")
        ),
        "premise table: E6",
    );
    quote(
        format!(
            "| E8 | {} | | {} |",
            nominal.verdict("E8"),
            lpf.verdict("E8")
        ),
        "premise table: E8",
    );
    for label in ["E3", "E4"] {
        assert_eq!(
            (nominal.verdict(label), lpf.verdict(label)),
            ("holds", "holds"),
            "{label}: the guide says it holds on both"
        );
    }
    assert_eq!(
        (nominal.verdict("E7"), lpf.verdict("E7")),
        ("partly", "partly"),
        "E7: the guide says partly on both"
    );

    assert_quoted(&flat(&guide()), &figures);
}

/// The guide's Python snippets (numpy, csv, the MCAP reader) run on the
/// files the guide's commands make, by `scripts/guide_snippets.py`, in a
/// virtual environment under the target directory with the packages of
/// `scripts/guide_snippets_requirements.txt` (installed from the Python
/// package index on first use, a few seconds). Skipped, saying so, where
/// python3 >= 3.9 or the index is missing; never under CI=true.
#[test]
fn python_snippets_of_the_guide_run() {
    let requirements = root().join("scripts/guide_snippets_requirements.txt");
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("guide-venv");
    let Some(python) =
        common::python_venv("python_snippets_of_the_guide_run", &venv, &requirements)
    else {
        return;
    };
    let work = std::env::temp_dir().join(format!("dfacs-guide-snippets-{}", std::process::id()));
    std::fs::remove_dir_all(&work).ok();
    let run = Command::new(&python)
        .arg(root().join("scripts/guide_snippets.py"))
        .arg(env!("CARGO_BIN_EXE_dfacs"))
        .arg(&work)
        .output()
        .unwrap();
    std::fs::remove_dir_all(&work).ok();
    assert!(
        run.status.success(),
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
}

/// The closing summaries the guide prints as examples: E1's per-scheme
/// headline and file list (`dfacs force-injection --duration-s 3000
/// --schemes simple,optimal --out out/fi`) and the budget's total and
/// decade lines (`dfacs budget --output F_y1`, nominal, optimal).
#[test]
fn quoted_run_summaries_are_the_printed_ones() {
    let dir = std::env::temp_dir().join(format!("dfacs-guide-summaries-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let stderr = |args: &[&str], out: &str| {
        let out = dir.join(out);
        let run = Command::new(env!("CARGO_BIN_EXE_dfacs"))
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&run.stderr).into_owned();
        assert!(run.status.success(), "{text}");
        text.replace(out.to_str().unwrap(), "out/fi")
    };
    let e1 = stderr(
        &[
            "force-injection",
            "--duration-s",
            "3000",
            "--schemes",
            "simple,optimal",
        ],
        "fi",
    );
    let budget = stderr(&["budget", "--output", "F_y1"], "budget");
    std::fs::remove_dir_all(&dir).ok();
    let mut figures: Vec<(String, &str)> = e1
        .lines()
        .take(3)
        .map(|l| (l.to_string(), "E1 summary line"))
        .collect();
    let files = e1
        .lines()
        .find(|l| l.starts_with("out/fi: "))
        .expect("a file list");
    let (count, _) = files.split_once(" MB: ").unwrap();
    figures.push((count.to_string(), "E1 summary file count and size"));
    let lines: Vec<&str> = budget.lines().collect();
    figures.push((lines[0].to_string(), "budget total"));
    for decade in ["  0.001-0.01 Hz: ", "  0.01-0.1 Hz: "] {
        let line = lines
            .iter()
            .find(|l| l.starts_with(decade))
            .expect("a decade line");
        figures.push((line.to_string(), "budget decade"));
    }
    assert_quoted(&guide(), &figures);
}
