//! Scenario edits: a command-line override (`--opening-angle-deg 62`,
//! `--duration-s 1000`, ...) is a change of one key of the scenario file,
//! applied to the file's value tree and validated again, the same path a
//! Monte Carlo dispersion takes. The edited scenario's text is the file a
//! re-run needs: logs attach it, its hash differs from the original's, and
//! [`Scenario::overrides`] lists the edits.

use crate::montecarlo::parse_path;
use crate::{Scenario, ScenarioError};

/// One edit: the key at `path` (dotted, as in the file: `geometry.opening_angle_deg`,
/// `experiments.force_injection.freq_hz`) set to `value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted key path, as in the scenario file.
    pub path: String,
    /// The new value (a float, an integer or an array of them).
    pub value: toml::Value,
    /// Who asked for it (a flag, `--opening-angle-deg`), for error messages.
    pub origin: String,
}

impl Override {
    /// `path = value` (a float), asked for by `origin`.
    pub fn float(path: &str, value: f64, origin: &str) -> Override {
        Override {
            path: path.to_string(),
            value: toml::Value::Float(value),
            origin: origin.to_string(),
        }
    }

    /// `path = [values]` (floats), asked for by `origin`.
    pub fn floats(path: &str, values: &[f64], origin: &str) -> Override {
        Override {
            path: path.to_string(),
            value: toml::Value::Array(values.iter().map(|v| toml::Value::Float(*v)).collect()),
            origin: origin.to_string(),
        }
    }

    /// `path = value` (an integer), asked for by `origin`.
    pub fn integer(path: &str, value: u64, origin: &str) -> Result<Override, ScenarioError> {
        let value = i64::try_from(value).map_err(|_| ScenarioError {
            file: "command line".to_string(),
            key: Some(path.to_string()),
            line: None,
            message: format!("{origin} {value}: expected an integer below 2^63"),
        })?;
        Ok(Override {
            path: path.to_string(),
            value: toml::Value::Integer(value),
            origin: origin.to_string(),
        })
    }

    /// `path = value` as it is recorded in [`Scenario::overrides`].
    pub fn describe(&self) -> String {
        format!("{} = {}", self.path, self.value)
    }
}

impl Scenario {
    /// The scenario with `overrides` written into its file's value tree (in
    /// order; a missing table or key is created), parsed and validated
    /// again. The result's `text` is the edited file, `source` stays the
    /// original's, and `overrides` records every edit. No overrides: the
    /// scenario unchanged, text and all.
    ///
    /// An edit the validation refuses is an error naming the origin (the
    /// flag), the key and what was expected.
    pub fn with_overrides(&self, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        if overrides.is_empty() {
            return Ok(self.clone());
        }
        let fail = |o: &Override, message: String| ScenarioError {
            file: self.source.clone(),
            key: Some(o.path.clone()),
            line: None,
            message: format!("{} {}: {message}", o.origin, o.value),
        };
        let mut table: toml::Table = self.text.parse().map_err(|e| ScenarioError {
            file: self.source.clone(),
            key: None,
            line: None,
            message: format!("cannot re-read the scenario text: {e}"),
        })?;
        for o in overrides {
            let path = parse_path(&o.path)
                .ok_or_else(|| fail(o, format!("`{}` is not a key path", o.path)))?;
            let mut slot: &mut toml::Table = &mut table;
            let (last, parents) = path.split_last().expect("a parsed path is not empty");
            for (name, indices) in parents {
                if !indices.is_empty() {
                    return Err(fail(o, "an indexed table is not a key path".into()));
                }
                let entry = slot
                    .entry(name.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                slot = match entry {
                    toml::Value::Table(t) => t,
                    _ => return Err(fail(o, format!("`{name}` is not a table"))),
                };
            }
            let (name, indices) = last;
            if indices.is_empty() {
                slot.insert(name.clone(), o.value.clone());
            } else {
                let mut v = slot
                    .get_mut(name)
                    .ok_or_else(|| fail(o, format!("no array `{name}` to index")))?;
                for &i in indices {
                    v = match v {
                        toml::Value::Array(a) if i < a.len() => &mut a[i],
                        _ => return Err(fail(o, format!("index {i} is outside `{name}`"))),
                    };
                }
                *v = o.value.clone();
            }
        }
        let text = toml::to_string(&table).map_err(|e| ScenarioError {
            file: self.source.clone(),
            key: None,
            line: None,
            message: format!("cannot write the edited scenario: {e}"),
        })?;
        let mut edited = Scenario::from_toml(&self.source, &text).map_err(|mut e| {
            // Name the flag behind a refused key; lines of the regenerated
            // text mean nothing in the user's file.
            e.line = None;
            let key = e.key.as_deref().unwrap_or("");
            // Keys read `path`, `path[i]` or `path = value`.
            let base = |k: &str| k.split(['[', ' ']).next().unwrap_or(k).to_string();
            if let Some(o) = overrides.iter().find(|o| base(key) == base(&o.path)) {
                e.message = format!("{} {}: {}", o.origin, o.value, e.message);
            }
            e
        })?;
        edited.overrides = self
            .overrides
            .iter()
            .cloned()
            .chain(overrides.iter().map(Override::describe))
            .collect();
        Ok(edited)
    }
}
