//! Scenario edits, the one way to change a [`Scenario`]: an [`Override`]
//! sets one key of the scenario file (any TOML value: a float, an integer,
//! a bool, a string, an array or a table), the file's value tree is
//! edited, parsed and validated again. Command-line flags, a campaign's
//! dispersions and the experiments' variants of a scenario all take this
//! path. The edited scenario's text is the file a re-run needs: logs attach
//! it, its hash differs from the original's, and
//! [`Scenario::overrides`] lists the edits.

use std::fmt;

use serde::Serialize;

use crate::keys;
use crate::locate::{base_key, parse_path};
use crate::{ErrorKind, Scenario, ScenarioError};

/// One edit: the key at `path` (dotted, with array indices, as in the
/// file: `geometry.opening_angle_deg`, `noise.grs.corner_hz`,
/// `spacecraft.inertia_kg_m2[0][1]`) set to `value`.
///
/// ```
/// use dfacs_scenario::Override;
///
/// let angle = Override::new("geometry.opening_angle_deg", 62.0).by("--opening-angle-deg");
/// let on = Override::new("crosstalk.enabled", true);
/// let inertia = Override::serialized(
///     "spacecraft.inertia_kg_m2",
///     &[[2000.0, 0.0, 0.0], [0.0, 1800.0, 0.0], [0.0, 0.0, 2500.0]],
/// )
/// .unwrap();
/// assert_eq!(angle.to_string(), "geometry.opening_angle_deg = 62.0");
/// assert_eq!(angle.origin.as_deref(), Some("--opening-angle-deg"));
/// # let _ = (on, inertia);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted key path, as in the scenario file.
    pub path: String,
    /// The new value.
    pub value: toml::Value,
    /// Who asked for it (a command-line flag, a study), named in the error
    /// if the value is refused.
    pub origin: Option<String>,
}

impl Override {
    /// `path = value`.
    pub fn new(path: impl Into<String>, value: impl Into<toml::Value>) -> Override {
        Override {
            path: path.into(),
            value: value.into(),
            origin: None,
        }
    }

    /// `path = value` for any serialisable value (arrays of arrays, tables);
    /// an error if it has no TOML form (a `None`, a `u64` above 2^63 - 1).
    pub fn serialized(
        path: impl Into<String>,
        value: &impl Serialize,
    ) -> Result<Override, ScenarioError> {
        let path = path.into();
        let value = toml::Value::try_from(value).map_err(|e| {
            ScenarioError::at(
                ErrorKind::WrongType,
                "edit",
                Some(&path),
                format!("no TOML value: {e}"),
            )
        })?;
        Ok(Override::new(path, value))
    }

    /// `path = value` (an integer): an error above 2^63 - 1, which TOML
    /// cannot hold.
    pub fn integer(path: impl Into<String>, value: u64) -> Result<Override, ScenarioError> {
        let path = path.into();
        match i64::try_from(value) {
            Ok(v) => Ok(Override::new(path, v)),
            Err(_) => Err(ScenarioError {
                value: Some(value.to_string()),
                ..ScenarioError::at(
                    ErrorKind::OutOfRange,
                    "edit",
                    Some(&path),
                    "expected an integer below 2^63".to_string(),
                )
            }),
        }
    }

    /// The same edit, asked for by `origin` (named in errors).
    pub fn by(mut self, origin: impl Into<String>) -> Override {
        self.origin = Some(origin.into());
        self
    }

    /// The value's type against the key registry: a known key takes only
    /// values of its type (a float key also an integer); unknown keys are
    /// left to the validation, which names the keys their table has.
    fn check_type(&self, file: &str) -> Result<(), ScenarioError> {
        let fail = |kind: ErrorKind, message: String| {
            Err(ScenarioError {
                value: Some(self.value.to_string()),
                origin: self.origin.clone(),
                ..ScenarioError::at(kind, file, Some(&self.path), message)
            })
        };
        let Some(parsed) = parse_path(&self.path) else {
            return fail(
                ErrorKind::InvalidPath,
                "not a key path: expected dotted keys with array indices, e.g. \
                 `geometry.opening_angle_deg` or `noise.grs.position_floor_m_per_sqrt_hz[2]`"
                    .to_string(),
            );
        };
        let (last, parents) = parsed.split_last().expect("a parsed path is not empty");
        if parents.iter().any(|(_, indices)| !indices.is_empty()) {
            return fail(
                ErrorKind::InvalidPath,
                "an indexed table is not a key path".to_string(),
            );
        }
        let Some(key) = keys::key(&self.path) else {
            return Ok(());
        };
        let depth = last.1.len();
        if depth > key.ty.depth() {
            return fail(
                ErrorKind::InvalidPath,
                format!("`{}` is a {}: too many indices", key.path, key.ty.name()),
            );
        }
        if !key.ty.accepts(&self.value, depth) {
            let what = match (key.ty, depth) {
                (keys::KeyType::FloatMatrix(_, c), 1) => format!("a row of {c} floats"),
                (keys::KeyType::FloatArray(_) | keys::KeyType::FloatList, 1)
                | (keys::KeyType::FloatMatrix(..), 2) => "a float".to_string(),
                (keys::KeyType::Integer, _) => "an integer".to_string(),
                (ty, _) => format!("a {}", ty.name()),
            };
            let unit = if key.unit == "1" {
                String::new()
            } else {
                format!(" in {}", key.unit)
            };
            return fail(ErrorKind::WrongType, format!("expected {what}{unit}"));
        }
        Ok(())
    }
}

impl fmt::Display for Override {
    /// `path = value`, as [`Scenario::overrides`] records it in summaries.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}", self.path, self.value)
    }
}

/// Writes `value` at `path` into `table`, creating missing tables and keys
/// (an indexed element must exist); what is in the way, if anything.
pub(crate) fn set(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let path = parse_path(path).ok_or_else(|| format!("`{path}` is not a key path"))?;
    let mut slot: &mut toml::Table = table;
    let (last, parents) = path.split_last().expect("a parsed path is not empty");
    for (name, indices) in parents {
        if !indices.is_empty() {
            return Err("an indexed table is not a key path".into());
        }
        let entry = slot
            .entry(name.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        slot = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(format!("`{name}` is not a table")),
        };
    }
    let (name, indices) = last;
    if indices.is_empty() {
        slot.insert(name.clone(), value);
        return Ok(());
    }
    let mut v = slot
        .get_mut(name)
        .ok_or_else(|| format!("no array `{name}` to index"))?;
    for &i in indices {
        v = match v {
            toml::Value::Array(a) if i < a.len() => &mut a[i],
            _ => return Err(format!("index {i} is outside `{name}`")),
        };
    }
    *v = value;
    Ok(())
}

/// `table` as a scenario file's text.
pub(crate) fn write(table: &toml::Table, file: &str) -> Result<String, ScenarioError> {
    toml::to_string(table).map_err(|e| {
        ScenarioError::at(
            ErrorKind::Syntax,
            file,
            None,
            format!("cannot write the edited scenario: {e}"),
        )
    })
}

/// The scenario of the file value tree `table` (read from `source`) with
/// `edits` written into it, validated: the one path of every edit (the
/// result records no overrides; [`Scenario::with_overrides`] adds them).
pub(crate) fn edited(
    source: &str,
    mut table: toml::Table,
    edits: &[Override],
) -> Result<Scenario, ScenarioError> {
    for o in edits {
        o.check_type(source)?;
        set(&mut table, &o.path, o.value.clone()).map_err(|message| ScenarioError {
            value: Some(o.value.to_string()),
            origin: o.origin.clone(),
            ..ScenarioError::at(ErrorKind::InvalidPath, source, Some(&o.path), message)
        })?;
    }
    let text = write(&table, source)?;
    Scenario::from_toml(source, &text).map_err(|mut e| {
        // Lines of the regenerated text mean nothing in the user's file;
        // name who set a refused key.
        e.line = None;
        let key = e.key.as_deref().map(base_key);
        let under = |k: &str, p: &str| k == p || k.starts_with(&format!("{p}."));
        if let Some(o) = edits
            .iter()
            .rev()
            .find(|o| key.is_some_and(|k| under(k, base_key(&o.path))))
        {
            e.origin = o.origin.clone();
        }
        e
    })
}

impl Scenario {
    /// The scenario with `overrides` written into its file's value tree (in
    /// order; a missing table or key is created), parsed and validated
    /// again. The result's text is the edited file, its source the
    /// original's, and its [`overrides`](Self::overrides) every edit so
    /// far. No overrides: the scenario unchanged, text and all.
    ///
    /// A value of the wrong type for its key, or one the validation
    /// refuses, is an error naming the key, the value and the override's
    /// origin; nothing of `self` changes.
    pub fn with_overrides(&self, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        if overrides.is_empty() {
            return Ok(self.clone());
        }
        let table: toml::Table = self.text.parse().map_err(|e| {
            ScenarioError::at(
                ErrorKind::Syntax,
                &self.source,
                None,
                format!("cannot re-read the scenario text: {e}"),
            )
        })?;
        let mut edited = edited(&self.source, table, overrides)?;
        edited.overrides = self.overrides.iter().chain(overrides).cloned().collect();
        Ok(edited)
    }
}
