//! Values across the boundary: TOML values to and from Python objects,
//! Python array-likes to checked `f64` vectors, matrices to numpy arrays.

use nalgebra::{Complex, DMatrix};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::errors::Failure;

/// A Python value as a TOML value (for a scenario edit of `key`): a bool,
/// an int, a float, a str, a list or tuple (nested for matrices), a dict
/// (a table), or a numpy array or scalar (through its `tolist()`).
pub fn to_toml(key: &str, value: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(
            value.extract::<bool>().map_err(|e| e.to_string())?,
        ));
    }
    if value.is_instance_of::<PyInt>() {
        return value
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| "expected an integer of at most 64 bits (or a float)".to_string());
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(
            value.extract::<f64>().map_err(|e| e.to_string())?,
        ));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_string()));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items = value
            .try_iter()
            .map_err(|e| e.to_string())?
            .map(|item| to_toml(key, &item.map_err(|e| e.to_string())?))
            .collect::<Result<Vec<_>, _>>()?;
        return Ok(toml::Value::Array(items));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let name = k
                .cast::<PyString>()
                .map_err(|_| format!("a table's key {k}: expected a str"))?
                .to_string();
            let inner = to_toml(&format!("{key}.{name}"), &v)?;
            table.insert(name, inner);
        }
        return Ok(toml::Value::Table(table));
    }
    // numpy arrays and scalars (np.float64 is a float already; np.int64,
    // np.bool_ and arrays are not): their plain Python value.
    if let Ok(plain) = value.call_method0("tolist") {
        if !plain.is(value) {
            return to_toml(key, &plain);
        }
    }
    let type_name = value
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into());
    Err(format!(
        "a {type_name} has no TOML value: expected a float, an int, a bool, a str, \
         a list (nested for a matrix) or a dict"
    ))
}

/// A TOML value as a Python object (a float, int, bool, str, list, dict;
/// a date as its TOML text).
pub fn from_toml<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(from_toml(py, item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, from_toml(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// `value` (a number or a 1-D array-like) as finite floats, for the
/// argument `field`: a clear error naming it otherwise.
pub fn finite_vector(field: &str, value: &Bound<'_, PyAny>) -> Result<Vec<f64>, Failure> {
    let py = value.py();
    let array = py
        .import("numpy")
        .and_then(|np| np.call_method1("asarray", (value, "float64")))
        .map_err(|e| {
            Failure::setting(
                field,
                short(value),
                format!("expected a number or a 1-D array of numbers ({e})"),
            )
        })?;
    let array = array
        .call_method0("ravel")
        .ok()
        .filter(|_| {
            array
                .getattr("ndim")
                .and_then(|n| n.extract::<usize>())
                .is_ok_and(|n| n <= 1)
        })
        .ok_or_else(|| {
            let shape = array
                .getattr("shape")
                .map(|s| s.to_string())
                .unwrap_or_default();
            Failure::setting(
                field,
                short(value),
                format!("expected a number or a 1-D array of numbers, got shape {shape}"),
            )
        })?;
    let array = array
        .cast_into::<numpy::PyArray1<f64>>()
        .map_err(|e| Failure::setting(field, short(value), e.to_string()))?;
    let values = array
        .to_vec()
        .map_err(|e| Failure::setting(field, short(value), format!("not a float64 array: {e}")))?;
    if values.is_empty() {
        return Err(Failure::setting(field, "[]", "expected at least one value"));
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(Failure::setting(
            field,
            short(value),
            format!("element {k} is {}: expected finite numbers", values[k]),
        ));
    }
    Ok(values)
}

/// `value` (an array-like) as finite float64 values, row-major, with its
/// shape, for the argument `field`.
pub fn finite_array(
    field: &str,
    value: &Bound<'_, PyAny>,
) -> Result<(Vec<f64>, Vec<usize>), Failure> {
    let py = value.py();
    let array = py
        .import("numpy")
        .and_then(|np| np.call_method1("ascontiguousarray", (value, "float64")))
        .map_err(|e| {
            Failure::setting(
                field,
                short(value),
                format!("expected an array of numbers ({e})"),
            )
        })?;
    let shape: Vec<usize> = array
        .getattr("shape")
        .and_then(|s| s.extract())
        .map_err(|e| Failure::setting(field, short(value), e.to_string()))?;
    let flat = array
        .call_method0("ravel")
        .and_then(|a| a.cast_into::<numpy::PyArray1<f64>>().map_err(PyErr::from))
        .map_err(|e| Failure::setting(field, short(value), e.to_string()))?;
    let values = flat
        .to_vec()
        .map_err(|e| Failure::setting(field, short(value), e.to_string()))?;
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(Failure::setting(
            field,
            short(value),
            format!(
                "element {k} (row-major) is {}: expected finite numbers",
                values[k]
            ),
        ));
    }
    Ok((values, shape))
}

/// A short rendering of a refused value (the first 60 characters of its repr).
fn short(value: &Bound<'_, PyAny>) -> String {
    let text = value
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into());
    if text.chars().count() > 60 {
        format!("{}...", text.chars().take(60).collect::<String>())
    } else {
        text
    }
}

/// `names`: one str or a sequence of str, for the argument `field`.
pub fn names(field: &str, value: &Bound<'_, PyAny>) -> Result<Vec<String>, Failure> {
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(vec![s.to_string()]);
    }
    value
        .extract::<Vec<String>>()
        .map_err(|_| Failure::setting(field, short(value), "expected a str or a list of str"))
}

/// A real matrix as a C-contiguous float64 array.
pub fn matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// Complex matrices, one per frequency, as a C-contiguous complex128
/// array of shape (frequencies, rows, columns).
pub fn complex_stack<'py>(
    py: Python<'py>,
    stack: &[DMatrix<Complex<f64>>],
    rows: usize,
    cols: usize,
) -> Bound<'py, PyArray3<Complex<f64>>> {
    Array3::from_shape_fn((stack.len(), rows, cols), |(k, i, j)| stack[k][(i, j)]).into_pyarray(py)
}
