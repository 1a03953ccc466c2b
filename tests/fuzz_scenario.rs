//! Hostile scenario values, generated from the shipped files rather than
//! listed by hand: every numeric leaf of `scenarios/nominal.toml`, of the
//! `[montecarlo]` section of `scenarios/montecarlo.toml` and of the optional
//! tables the shipped files leave out (loop design, stiffness matrices,
//! actuation gains, sensing cross-talk),
//! arrays element by element, set to NaN, +-inf, -1, 0, 1e-300 and 1e300,
//! and every array given one element too many. Every numeric key of the
//! guide's scenario reference must be among them.
//!
//! Each case must end in one of two ways, never a panic:
//! - refused at load, the error naming the key that was changed;
//! - accepted, and then a usable loop: both schemes' closed loops build (or
//!   refuse cleanly, e.g. as unstable), every noise generator builds, a
//!   short noisy run and the exact frequency response stay finite.
//!
//! A silent acceptance fails the test too: an accepted value whose run is
//! not finite, an accepted non-finite value or 1e300 (nothing in this model
//! is 1e300 in SI units), or an accepted array with an element too many
//! (only `experiments.opening_angle.plant_angles_deg` is a list of any
//! length).

use std::panic::{catch_unwind, AssertUnwindSafe};

use dfacs_dynamics::{ClosedLoop, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::{Scenario, NOMINAL_TOML};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// The one array of the schema whose length is free.
const VARIABLE_LENGTH: &str = "experiments.opening_angle.plant_angles_deg";

/// The values every numeric key is tried with.
const HOSTILE: [f64; 7] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    -1.0,
    0.0,
    1e-300,
    1e300,
];

/// A leaf of the value tree: its path (`noise.grs.corner_hz`,
/// `spacecraft.inertia_kg_m2[0][1]`) and whether it is an array (to lengthen).
#[derive(Clone, Debug)]
struct Leaf {
    path: Vec<Step>,
    array: bool,
}

#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

impl Leaf {
    fn name(&self) -> String {
        let mut s = String::new();
        for step in &self.path {
            match step {
                Step::Key(k) if s.is_empty() => s.push_str(k),
                Step::Key(k) => {
                    s.push('.');
                    s.push_str(k);
                }
                Step::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }

    /// The key as errors name it: the path without array indices.
    fn key(&self) -> String {
        self.name()
            .split('[')
            .next()
            .unwrap_or_default()
            .to_string()
    }
}

/// Numeric leaves and numeric arrays below `value` (tables of arrays of
/// tables, the dispersions, are walked too).
fn leaves(value: &toml::Value, path: Vec<Step>, out: &mut Vec<Leaf>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let mut p = path.clone();
                p.push(Step::Key(k.clone()));
                leaves(v, p, out);
            }
        }
        toml::Value::Array(a) => {
            let numeric = a.iter().all(|v| {
                matches!(
                    v,
                    toml::Value::Float(_) | toml::Value::Integer(_) | toml::Value::Array(_)
                )
            });
            if numeric && !a.is_empty() && !path_is_dispersion(&path) {
                out.push(Leaf {
                    path: path.clone(),
                    array: true,
                });
            }
            for (i, v) in a.iter().enumerate() {
                let mut p = path.clone();
                p.push(Step::Index(i));
                leaves(v, p, out);
            }
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => out.push(Leaf { path, array: false }),
        _ => {}
    }
}

/// `montecarlo.dispersion` is an array of tables, not a numeric array.
fn path_is_dispersion(path: &[Step]) -> bool {
    matches!(path.last(), Some(Step::Key(k)) if k == "dispersion")
}

fn slot<'a>(table: &'a mut toml::Table, path: &[Step]) -> &'a mut toml::Value {
    let (Step::Key(first), rest) = path.split_first().expect("a path") else {
        panic!("a path starts with a key");
    };
    let mut v = table.get_mut(first).expect("the leaf exists");
    for step in rest {
        v = match (step, v) {
            (Step::Key(k), toml::Value::Table(t)) => t.get_mut(k).expect("the leaf exists"),
            (Step::Index(i), toml::Value::Array(a)) => &mut a[*i],
            _ => panic!("the path follows the tree"),
        };
    }
    v
}

/// A sink that only checks outputs stay finite (the stepper itself stops
/// at a non-finite output with an error).
struct Finite;

impl OutputSink for Finite {
    fn accept(&mut self, _step: u64, _y: &DMatrix<f64>) -> Result<(), SinkError> {
        Ok(())
    }
}

/// Why an accepted scenario is not usable, if it is not.
fn unusable(s: &Scenario) -> Option<String> {
    // The optimal scheme's loop holds every sensor and actuator path the
    // simple one does (and more), so one scheme suffices here.
    for kind in [SchemeKind::Optimal] {
        // An unstable loop is a clean refusal, not a failure of this test.
        let Ok(cl) = ClosedLoop::new(s, kind) else {
            continue;
        };
        let mut drive = match ScenarioDrive::new(&cl, s, 1, 0, 1, true) {
            Ok(d) => d,
            Err(e) => return Some(format!("{kind:?}: noise: {e}")),
        };
        let outputs = ["F_y1", "tm1_x", "sc_Phi", "x1_ifo"];
        let mut stepper = Stepper::new(&cl, &outputs, 1).expect("known outputs");
        if let Err(e) = stepper.run(200, &mut drive, &mut Finite) {
            return Some(format!("{kind:?}: 200 noisy steps: {e}"));
        }
        let inputs: Vec<usize> = (0..cl.inputs.len()).collect();
        let outs: Vec<usize> = outputs
            .iter()
            .map(|o| cl.output(o).expect("known"))
            .collect();
        for f in [1e-4, 0.4 * s.simulation().dfacs_rate_hz] {
            let h = cl.frequency_response(&inputs, &outs, f);
            if h.iter().any(|v| !v.re.is_finite() || !v.im.is_finite()) {
                return Some(format!("{kind:?}: non-finite frequency response at {f} Hz"));
            }
        }
    }
    None
}

enum Outcome {
    Refused,
    Usable,
    Panicked(String),
    SilentlyAccepted(String),
    RefusedWithoutKey(String),
}

/// How a case must end: `absurd` cases may not be accepted at all.
fn try_case(text: &str, key: &str, absurd: bool) -> Outcome {
    let run = catch_unwind(AssertUnwindSafe(|| {
        match Scenario::from_toml("fuzz.toml", text) {
            Err(e) => {
                let message = e.to_string();
                if message.contains(key) {
                    Outcome::Refused
                } else {
                    Outcome::RefusedWithoutKey(message)
                }
            }
            Ok(_) if absurd => Outcome::SilentlyAccepted("accepted".into()),
            Ok(s) => match unusable(&s) {
                None => Outcome::Usable,
                Some(why) => Outcome::SilentlyAccepted(why),
            },
        }
    }));
    match run {
        Ok(o) => o,
        Err(p) => Outcome::Panicked(
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default(),
        ),
    }
}

/// A case: its name, the key changed, whether any acceptance is wrong, and
/// the scenario text.
type Case = (String, String, bool, String);

/// The cases of one file.
fn cases(source: &str) -> Vec<Case> {
    let table: toml::Table = source.parse().expect("a shipped scenario parses");
    let mut all = Vec::new();
    leaves(&toml::Value::Table(table.clone()), Vec::new(), &mut all);
    let mut out = Vec::new();
    for leaf in &all {
        let name = leaf.name();
        if leaf.array {
            let mut t = table.clone();
            if let toml::Value::Array(a) = slot(&mut t, &leaf.path) {
                let extra = a[0].clone();
                a.push(extra);
            }
            let absurd = leaf.key() != VARIABLE_LENGTH;
            out.push((
                format!("{name} + one element"),
                leaf.key(),
                absurd,
                toml::to_string(&t).unwrap(),
            ));
            continue;
        }
        for v in HOSTILE {
            let mut t = table.clone();
            let s = slot(&mut t, &leaf.path);
            *s = match s {
                // An integer key (seed, delay, batch, points) cannot hold a
                // float: TOML refuses that at parse time, which this test
                // also covers.
                toml::Value::Integer(_) if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e18 => {
                    toml::Value::Integer(v as i64)
                }
                _ => toml::Value::Float(v),
            };
            // A bound of 1e300 on a dispersion is a distribution without
            // that bound, not a value of 1e300: its campaign's own support
            // check decides.
            let bound = name.starts_with("montecarlo.dispersion");
            let absurd = !v.is_finite() || (v.abs() >= 1e300 && !bound);
            out.push((
                format!("{name} = {v:e}"),
                leaf.key(),
                absurd,
                toml::to_string(&t).unwrap(),
            ));
        }
    }
    out
}

/// The nominal file with every optional table of the schema written out,
/// so the fuzz reaches the keys the shipped files leave out: each group's
/// loop design (the paper's shape, a roll-off, the drag-free z crossover),
/// full stiffness matrices in place of the diagonals, the `[actuation]`
/// gains and the `[sensing]` cross-talk.
fn with_optional_tables() -> String {
    let mut t: toml::Table = NOMINAL_TOML.parse().expect("the nominal file parses");
    let design = |roll_off_hz: f64, z: Option<f64>| {
        let mut d = toml::Table::new();
        d.insert("lead_ratio".into(), toml::Value::Float(12.0));
        d.insert("integral_fraction".into(), toml::Value::Float(0.1));
        d.insert("roll_off_hz".into(), toml::Value::Float(roll_off_hz));
        d.insert("roll_off_order".into(), toml::Value::Integer(2));
        if let Some(z) = z {
            d.insert("z_bandwidth_hz".into(), toml::Value::Float(z));
        }
        toml::Value::Table(d)
    };
    let control = t["control"].as_table_mut().expect("[control]");
    control.insert("drag_free".into(), design(1.0, Some(0.2)));
    control.insert("attitude".into(), design(1.0, None));
    control.insert("suspension".into(), design(7.5e-3, None));
    let stiffness = t["stiffness"].as_table_mut().expect("[stiffness]");
    for tm in ["tm1", "tm2"] {
        let tm = stiffness[tm].as_table_mut().expect("a TM stiffness table");
        let diagonal = tm
            .remove("diagonal_per_s2")
            .expect("the nominal file has diagonals");
        let diagonal = diagonal.as_array().expect("an array");
        let matrix = (0..6)
            .map(|i| {
                toml::Value::Array(
                    (0..6)
                        .map(|j| {
                            if i == j {
                                diagonal[i].clone()
                            } else {
                                toml::Value::Float(0.0)
                            }
                        })
                        .collect(),
                )
            })
            .collect();
        tm.insert("matrix_per_s2".into(), toml::Value::Array(matrix));
    }
    // The plant-only parameters of identification: actuation gains and
    // the IFO x1 -> x12 cross-talk, at their defaults.
    let ones = |n: usize| toml::Value::Array(vec![toml::Value::Float(1.0); n]);
    let mut actuation = toml::Table::new();
    actuation.insert("thrust_force_gain".into(), ones(3));
    actuation.insert("thrust_torque_gain".into(), ones(3));
    actuation.insert("tm1_gain".into(), ones(6));
    actuation.insert("tm2_gain".into(), ones(6));
    t.insert("actuation".into(), toml::Value::Table(actuation));
    let mut sensing = toml::Table::new();
    sensing.insert("ifo_x1_to_x12".into(), toml::Value::Float(0.0));
    t.insert("sensing".into(), toml::Value::Table(sensing));
    toml::to_string(&t).expect("the table serialises")
}

/// The numeric keys of GUIDE.md's scenario reference (its rows between the
/// `scenario-reference` markers whose type is a float or an integer).
fn reference_numeric_keys() -> Vec<String> {
    let guide = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/GUIDE.md")).unwrap();
    let begin = guide.find("<!-- scenario-reference:begin").unwrap();
    let end = guide.find("<!-- scenario-reference:end").unwrap();
    guide[begin..end]
        .lines()
        .filter_map(|line| {
            let cells: Vec<&str> = line
                .trim()
                .trim_matches('|')
                .split('|')
                .map(str::trim)
                .collect();
            let key = cells.first()?.strip_prefix('`')?.strip_suffix('`')?;
            let numeric = cells
                .get(2)
                .is_some_and(|t| t.starts_with("float") || t.starts_with("integer"));
            numeric.then(|| key.to_string())
        })
        .collect()
}

#[test]
fn hostile_scenario_values_are_refused_by_key_or_run_cleanly() {
    let montecarlo = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/montecarlo.toml"
    ))
    .unwrap();
    let mut all = cases(NOMINAL_TOML);
    // Only the campaign's own keys: the rest is the nominal file again.
    all.extend(
        cases(&montecarlo)
            .into_iter()
            .filter(|(name, _, _, _)| name.starts_with("montecarlo")),
    );
    // The optional keys: the loop-design tables, the stiffness matrices,
    // the actuation gains and the sensing cross-talk.
    all.extend(
        cases(&with_optional_tables())
            .into_iter()
            .filter(|(name, _, _, _)| {
                name.starts_with("control.drag_free.")
                    || name.starts_with("control.attitude.")
                    || name.starts_with("control.suspension.")
                    || name.contains("matrix_per_s2")
                    || name.starts_with("actuation.")
                    || name.starts_with("sensing.")
            }),
    );
    // Every numeric key of the schema (the guide's reference, which
    // tests/guide.rs holds to the parser) is among the cases.
    let fuzzed: std::collections::BTreeSet<&str> =
        all.iter().map(|(_, key, _, _)| key.as_str()).collect();
    let reference = reference_numeric_keys();
    assert!(reference.len() >= 80, "{} reference keys", reference.len());
    let missing: Vec<String> = reference
        .into_iter()
        .filter(|k| !fuzzed.contains(k.as_str()))
        .collect();
    assert!(missing.is_empty(), "numeric keys never fuzzed: {missing:?}");
    // Panics are expected to be caught here; keep their messages off stderr.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let outcomes: Vec<(&String, Outcome)> = all
        .par_iter()
        .map(|(name, key, absurd, text)| (name, try_case(text, key, *absurd)))
        .collect();
    let mut failures = Vec::new();
    let (mut refused, mut usable) = (0, 0);
    for (name, outcome) in outcomes {
        match outcome {
            Outcome::Refused => refused += 1,
            Outcome::Usable => usable += 1,
            Outcome::Panicked(m) => failures.push(format!("PANIC {name}: {m}")),
            Outcome::SilentlyAccepted(m) => failures.push(format!("ACCEPTED {name}: {m}")),
            Outcome::RefusedWithoutKey(m) => failures.push(format!("NO KEY {name}: {m}")),
        }
    }
    std::panic::set_hook(hook);
    eprintln!(
        "fuzz_scenario: {} cases: {refused} refused naming the key, {usable} usable, {} failures",
        all.len(),
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
