//! Conversions at the boundary: the library's JSON reports and CSV text into Python values,
//! and a model given as Python dicts into scene text (TOML) for the scene reader.

use numpy::PyArray1;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A JSON report's text (as its file holds it) as Python values, read by Python's own
/// `json` (every number round-trips: the library writes the shortest exact text).
pub fn json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// One CSV cell as Python reads it: empty as None, an integer, a float, else the text.
fn cell<'py>(py: Python<'py>, s: &str) -> PyResult<Bound<'py, PyAny>> {
    if s.is_empty() {
        return Ok(py.None().into_bound(py));
    }
    if let Ok(i) = s.parse::<i64>() {
        return Ok(i.into_pyobject(py)?.into_any());
    }
    match s.parse::<f64>() {
        Ok(f) => Ok(PyFloat::new(py, f).into_any()),
        Err(_) => Ok(PyString::new(py, s).into_any()),
    }
}

/// The header and rows of CSV text written by the library (no quoted cells).
fn split(text: &str) -> (Vec<&str>, Vec<Vec<&str>>) {
    let mut lines = text.lines();
    let header = lines.next().map(|h| h.split(',').collect()).unwrap_or_default();
    (header, lines.map(|l| l.split(',').collect()).collect())
}

/// CSV text as a list of dicts, one per row, keyed by the column names.
pub fn csv_rows<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyList>> {
    let (header, rows) = split(text);
    let out = PyList::empty(py);
    for r in rows {
        let d = PyDict::new(py);
        for (k, v) in header.iter().zip(r) {
            d.set_item(*k, cell(py, v)?)?;
        }
        out.append(d)?;
    }
    Ok(out)
}

/// CSV text as a dict from column name to its values: a float array where every cell is a
/// number (an empty cell as NaN), else a list of the cells' text.
pub fn csv_columns<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyDict>> {
    let (header, rows) = split(text);
    let out = PyDict::new(py);
    for (j, k) in header.iter().enumerate() {
        let cells: Vec<&str> = rows.iter().map(|r| r.get(j).copied().unwrap_or("")).collect();
        let nums: Option<Vec<f64>> = cells
            .iter()
            .map(|c| if c.is_empty() { Some(f64::NAN) } else { c.parse().ok() })
            .collect();
        match nums {
            Some(v) => out.set_item(*k, PyArray1::from_vec(py, v))?,
            None => out.set_item(*k, PyList::new(py, cells)?)?,
        }
    }
    Ok(out)
}

/// A Python value (dict, list or tuple, str, bool, int, float) as a TOML value; `at` names
/// it in the error.
pub fn toml_value(v: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(toml_table(d, at)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, x) in v.try_iter()?.enumerate() {
            out.push(toml_value(&x?, &format!("{at}[{i}]"))?);
        }
        return Ok(toml::Value::Array(out));
    }
    // numpy scalars and other numbers: as float.
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    Err(PyTypeError::new_err(format!(
        "{at}: a {} is not a scene value (dict, list, str, bool, int or float)",
        v.get_type().name()?
    )))
}

/// A Python dict with string keys as a TOML table; `at` names it in errors.
pub fn toml_table(d: &Bound<'_, PyDict>, at: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let k: String = k
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("{at}: keys must be strings")))?;
        let here = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
        t.insert(k, toml_value(&v, &here)?);
    }
    Ok(t)
}
