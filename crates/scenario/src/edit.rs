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
use crate::{echoed, ErrorKind, Scenario, ScenarioError};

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
    fn check_type(&self, file: &str) -> Result<toml::Value, ScenarioError> {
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
            return Ok(self.value.clone());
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
        // A float key keeps floats: `600` is written `600.0`.
        fn floats(v: &toml::Value) -> toml::Value {
            match v {
                toml::Value::Integer(i) => toml::Value::Float(*i as f64),
                toml::Value::Array(a) => toml::Value::Array(a.iter().map(floats).collect()),
                other => other.clone(),
            }
        }
        Ok(match (key.ty, &self.value) {
            (keys::KeyType::Integer, toml::Value::Float(f)) => toml::Value::Integer(*f as i64),
            (keys::KeyType::Integer | keys::KeyType::Bool | keys::KeyType::String, v) => v.clone(),
            _ => floats(&self.value),
        })
    }
}

impl std::str::FromStr for Override {
    type Err = ScenarioError;

    /// `key=value` (as `--set` takes it): the value is read as a TOML value
    /// (`600`, `true`, `[0.01, 0.02, 0.03]`, `"text"`), a bare word that is
    /// none as a string (`force_per_torque`); its origin is the assignment.
    ///
    /// ```
    /// use dfacs_scenario::Override;
    ///
    /// let o: Override = "spacecraft.mass_kg=600".parse().unwrap();
    /// assert_eq!(o.value, toml::Value::Integer(600));
    /// let o: Override = "crosstalk.angular_convention = force_per_torque".parse().unwrap();
    /// assert_eq!(o.value.as_str(), Some("force_per_torque"));
    /// assert!("no equals sign".parse::<Override>().is_err());
    /// ```
    fn from_str(assignment: &str) -> Result<Override, ScenarioError> {
        let Some((path, text)) = assignment.split_once('=') else {
            return Err(ScenarioError::at(
                ErrorKind::InvalidPath,
                "command line",
                None,
                format!(
                    "`{}`: expected key=value, e.g. spacecraft.mass_kg=600",
                    echoed(assignment)
                ),
            ));
        };
        let (path, text) = (path.trim(), text.trim());
        let value = format!("v = {text}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(text.to_string()));
        Ok(Override::new(path, value).by(assignment.trim()))
    }
}

impl fmt::Display for Override {
    /// `path = value`, as [`Scenario::overrides`] records it in summaries.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}", self.path, self.value)
    }
}

/// `v` as a TOML float spelt as Rust's shortest round-trip form (`2e-9`,
/// `600.0`, `0.1`): the file keeps exactly the value set, in a form a
/// reader recognises.
fn float(v: f64) -> toml_edit::Value {
    let text = if v.is_nan() {
        "nan".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_string()
    } else {
        format!("{v:?}")
    };
    text.parse().unwrap_or_else(|_| v.into())
}

/// `value` as a `toml_edit` value (tables inline).
fn edit_value(value: &toml::Value) -> toml_edit::Value {
    match value {
        toml::Value::String(v) => v.as_str().into(),
        toml::Value::Integer(v) => (*v).into(),
        toml::Value::Float(v) => float(*v),
        toml::Value::Boolean(v) => (*v).into(),
        toml::Value::Datetime(v) => v
            .to_string()
            .parse()
            .unwrap_or_else(|_| v.to_string().into()),
        toml::Value::Array(a) => toml_edit::Value::Array(a.iter().map(edit_value).collect()),
        toml::Value::Table(t) => toml_edit::Value::InlineTable(
            t.iter().map(|(k, v)| (k.as_str(), edit_value(v))).collect(),
        ),
    }
}

/// `value` as a document item: a table as a `[table]` section.
fn edit_item(value: &toml::Value) -> toml_edit::Item {
    match value {
        toml::Value::Table(t) => {
            let mut table = toml_edit::Table::new();
            for (k, v) in t {
                table.insert(k, edit_item(v));
            }
            toml_edit::Item::Table(table)
        }
        v => toml_edit::Item::Value(edit_value(v)),
    }
}

/// `new` in the place of `old`, keeping `old`'s decoration (its trailing
/// comment, its spacing).
fn replace_value(old: &mut toml_edit::Value, value: &toml::Value) {
    let decor = old.decor().clone();
    *old = edit_value(value);
    *old.decor_mut() = decor;
}

/// Writes `value` at `path` into the document `doc`, creating missing
/// tables and keys (an indexed element must exist) and keeping every
/// comment; what is in the way, if anything.
pub(crate) fn set(
    doc: &mut toml_edit::DocumentMut,
    path: &str,
    value: &toml::Value,
) -> Result<(), String> {
    let path = parse_path(path).ok_or_else(|| format!("`{}` is not a key path", echoed(path)))?;
    let (last, parents) = path.split_last().expect("a parsed path is not empty");
    let mut table: &mut dyn toml_edit::TableLike = doc.as_table_mut();
    for (name, indices) in parents {
        if !indices.is_empty() {
            return Err("an indexed table is not a key path".into());
        }
        if !table.contains_key(name) {
            let mut new = toml_edit::Table::new();
            new.set_implicit(true);
            table.insert(name, toml_edit::Item::Table(new));
        }
        table = table
            .get_mut(name)
            .and_then(toml_edit::Item::as_table_like_mut)
            .ok_or_else(|| format!("`{}` is not a table", echoed(name)))?;
    }
    let (name, indices) = last;
    if indices.is_empty() {
        match table.get_mut(name) {
            Some(toml_edit::Item::Value(old)) if !value.is_table() => replace_value(old, value),
            Some(item) => *item = edit_item(value),
            None => {
                table.insert(name, edit_item(value));
            }
        }
        return Ok(());
    }
    let mut v = table
        .get_mut(name)
        .and_then(toml_edit::Item::as_value_mut)
        .ok_or_else(|| format!("no array `{}` to index", echoed(name)))?;
    for &i in indices {
        v = match v {
            toml_edit::Value::Array(a) if i < a.len() => a.get_mut(i).expect("index checked"),
            _ => return Err(format!("index {i} is outside `{}`", echoed(name))),
        };
    }
    replace_value(v, value);
    Ok(())
}

/// The document of a scenario text.
pub(crate) fn document(file: &str, text: &str) -> Result<toml_edit::DocumentMut, ScenarioError> {
    text.parse().map_err(|e| {
        ScenarioError::at(
            ErrorKind::Syntax,
            file,
            None,
            format!("cannot re-read the scenario text: {e}"),
        )
    })
}

/// The scenario of the file document `doc` (read from `source`) with
/// `edits` written into it, validated: the one path of every edit (the
/// result records no overrides; [`Scenario::with_overrides`] adds them).
pub(crate) fn edited(
    source: &str,
    mut doc: toml_edit::DocumentMut,
    edits: &[Override],
) -> Result<Scenario, ScenarioError> {
    for o in edits {
        let value = o.check_type(source)?;
        set(&mut doc, &o.path, &value).map_err(|message| ScenarioError {
            value: Some(o.value.to_string()),
            origin: o.origin.clone(),
            ..ScenarioError::at(ErrorKind::InvalidPath, source, Some(&o.path), message)
        })?;
    }
    let text = doc.to_string();
    Scenario::from_toml(source, &text).map_err(|mut e| {
        // Lines of the regenerated text mean nothing in the user's file;
        // name who set a refused key.
        e.line = None;
        let key = e.key.as_deref().map(base_key);
        // The key refused is the edit's, inside it, or a table holding it.
        let under = |k: &str, p: &str| {
            k == p || k.starts_with(&format!("{p}.")) || p.starts_with(&format!("{k}."))
        };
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
    /// An element edit (`actuation.tm1_gain[0]`) of an array key the file
    /// leaves at its default: the whole array is first written with its
    /// validated values, so the element can be set.
    fn write_absent_array(&self, doc: &mut toml_edit::DocumentMut, path: &str) {
        let Some(parsed) = parse_path(path) else {
            return;
        };
        let Some((last, parents)) = parsed.split_last() else {
            return;
        };
        if last.1.is_empty() {
            return;
        }
        let mut table: Option<&dyn toml_edit::TableLike> = Some(doc.as_table());
        for (name, _) in parents {
            table = table
                .and_then(|t| t.get(name))
                .and_then(toml_edit::Item::as_table_like);
        }
        if table.is_some_and(|t| t.contains_key(&last.0)) {
            return;
        }
        let base = base_key(path);
        if let Some(value) = keys::key(base).and_then(|k| k.read(self)) {
            // A registered key's own value: it has the key's type.
            let _ = set(doc, base, &value);
        }
    }

    /// The scenario with `overrides` written into its file (in order; a
    /// missing table or key is created), parsed and validated again. The
    /// result's text is the edited file, its comments and layout kept
    /// (a replaced value keeps its trailing comment), its source the
    /// original's, and its [`overrides`](Self::overrides) every edit so
    /// far. No overrides: the scenario unchanged, text and all; an edit
    /// that changes no value keeps the [`hash`](Self::hash).
    ///
    /// A value of the wrong type for its key, or one the validation
    /// refuses, is an error naming the key, the value and the override's
    /// origin; nothing of `self` changes.
    pub fn with_overrides(&self, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        if overrides.is_empty() {
            return Ok(self.clone());
        }
        let mut doc = document(&self.source, &self.text)?;
        for o in overrides {
            self.write_absent_array(&mut doc, &o.path);
        }
        let mut edited = edited(&self.source, doc, overrides)?;
        edited.overrides = self.overrides.iter().chain(overrides).cloned().collect();
        Ok(edited)
    }
}
