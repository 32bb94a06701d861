//! `swimfsi.Case`: a validated case, read and changed by dotted key (`case["actuation.feedback.delay"]`).
//!
//! A change is merged into the case's TOML table and the whole table goes through
//! [`Case::from_toml_str`], as a case file does: unknown keys, wrong types and values out of range are
//! refused with the command line's messages (`key = value: rule (unit)`), and a refused change leaves the
//! case as it was.

use pyo3::exceptions::{PyKeyError, PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyString};
use std::path::PathBuf;
use swimfsi::Case;
use swimfsi::config::{ConfigError, default_table, merge_into};

/// Origin named in the messages of a change made from Python.
const ORIGIN: &str = "Case";

/// A simulation case: the embedded default (the paper's Fig. 2 swimmer) with changes, always valid.
///
/// Case() is the default; Case({"numerics.duration": 1.0, "actuation": {"feedback": {"gain": 0.3}}})
/// applies dotted or nested keys together; Case.from_toml(text) and Case.from_file(path) read a case file
/// (merged over the default). case["key"] reads a value, case["key"] = value changes one and validates the
/// case (ValueError naming key, value, rule and unit, the case unchanged); update(dict) changes several at
/// once, for values that are only valid together (numerics.dt with actuation.feedback.delay). Units are
/// SI, as in the case file (`swimfsi init` documents every key).
#[pyclass(name = "Case", module = "swimfsi", eq, from_py_object)]
#[derive(Clone, PartialEq)]
pub struct PyCase {
    pub(crate) inner: Case,
}

impl PyCase {
    pub(crate) fn wrap(inner: Case) -> Self {
        PyCase { inner }
    }

    /// The case as a full TOML table (every key).
    fn table(&self) -> toml::Table {
        self.inner.to_toml_string().parse().expect("a case's own TOML parses")
    }

    /// Applies `changes` (a table of the keys to change) and validates; nothing changes on an error.
    fn apply(&mut self, changes: toml::Table) -> PyResult<()> {
        let mut table = self.table();
        merge_into(&mut table, changes);
        let text = toml::to_string(&table).map_err(|e| PyValueError::new_err(format!("{ORIGIN}: {e}")))?;
        self.inner = Case::from_toml_str(&text, ORIGIN).map_err(config_error)?;
        Ok(())
    }
}

#[pymethods]
impl PyCase {
    /// The default case, with `values` (a dict of dotted or nested keys) applied and validated together.
    #[new]
    #[pyo3(signature = (values = None))]
    fn new(values: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut case = PyCase::wrap(Case::default());
        if let Some(values) = values {
            case.update(values)?;
        }
        Ok(case)
    }

    /// A case from TOML text, merged over the default like a case file.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Case::from_toml_str(text, "TOML text")
            .map(PyCase::wrap)
            .map_err(config_error)
    }

    /// A case from a TOML case file, merged over the default.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        Case::from_file(&path).map(PyCase::wrap).map_err(config_error)
    }

    /// The case as TOML text, every key (what a run writes as case.toml); Case.from_toml reads it back.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// The value at a dotted key (a section gives a dict); KeyError for a key the case does not have.
    fn __getitem__(&self, py: Python<'_>, key: &str) -> PyResult<Py<PyAny>> {
        let table = self.table();
        match lookup(&table, key) {
            Some(v) => to_python(py, v),
            None => Err(PyKeyError::new_err(format!("no case key `{key}`"))),
        }
    }

    /// Sets the value at a dotted key and validates the case (ValueError with the command line's message).
    fn __setitem__(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut changes = toml::Table::new();
        insert(&mut changes, key, from_python(value, key)?);
        self.apply(changes)
    }

    /// Sets several dotted (or nested) keys at once and validates the case once.
    fn update(&mut self, values: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut changes = toml::Table::new();
        for (k, v) in values.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("case keys are strings, not {k}")))?;
            insert(&mut changes, &key, from_python(&v, &key)?);
        }
        self.apply(changes)
    }

    fn __contains__(&self, key: &str) -> bool {
        lookup(&self.table(), key).is_some()
    }

    /// Every dotted key of the case (sections expanded), sorted.
    fn keys(&self) -> Vec<String> {
        let mut keys = Vec::new();
        leaves(&self.table(), "", &mut |k, _| keys.push(k.to_string()));
        keys
    }

    /// The case as nested dicts, one per section.
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_python(py, &toml::Value::Table(self.table()))
    }

    /// A copy (changing it leaves this case alone).
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// `Case({...})` with the keys that differ from the default.
    fn __repr__(&self) -> String {
        let mut default = std::collections::BTreeMap::new();
        leaves(&PyCase::wrap(Case::default()).table(), "", &mut |k, v| {
            default.insert(k.to_string(), v.clone());
        });
        let mut changed = Vec::new();
        leaves(&self.table(), "", &mut |k, v| {
            if default.get(k) != Some(v) {
                changed.push(format!("{k:?}: {}", python_literal(v)));
            }
        });
        format!("Case({{{}}})", changed.join(", "))
    }
}

/// A configuration error as a Python exception: OSError for an unreadable file, ValueError otherwise.
pub(crate) fn config_error(e: ConfigError) -> PyErr {
    match e {
        ConfigError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The value at a dotted key of a table.
fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let first = table.get(parts.next()?)?;
    parts.try_fold(first, |v, part| v.as_table()?.get(part))
}

/// Puts `value` at the dotted `key` of `table`, creating the sections on the way; a section given as a
/// dict is merged with what `table` has there.
fn insert(table: &mut toml::Table, key: &str, value: toml::Value) {
    let nested = key.rsplit('.').fold(value, |inner, part| {
        toml::Value::Table(toml::Table::from_iter([(part.to_string(), inner)]))
    });
    if let toml::Value::Table(t) = nested {
        merge_into(table, t);
    }
}

/// Calls `f` with every non-table value of `table` and its dotted key.
fn leaves(table: &toml::Table, prefix: &str, f: &mut dyn FnMut(&str, &toml::Value)) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => leaves(t, &key, f),
            other => f(&key, other),
        }
    }
}

/// A Python value as TOML, for the case key `key`. A whole number given for a key whose default is a
/// float becomes that float (`case["numerics.duration"] = 2`), as a person means it.
fn from_python(value: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    let default = lookup(default_table(), key);
    let wants_float = |d: Option<&toml::Value>| matches!(d, Some(toml::Value::Float(_)));
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            let part: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("{key}: case keys are strings, not {k}")))?;
            let sub = format!("{key}.{part}");
            insert(&mut table, &part, from_python(&v, &sub)?);
        }
        return Ok(toml::Value::Table(table));
    }
    // Whole numbers, NumPy's included (through __index__).
    if let Ok(i) = value.extract::<i64>() {
        return Ok(match wants_float(default) {
            true => toml::Value::Float(i as f64),
            false => toml::Value::Integer(i),
        });
    }
    // NumPy floats other than float64 (float64 is a Python float).
    if let Ok(x) = value.extract::<f64>()
        && !value.hasattr("__len__")?
    {
        return Ok(toml::Value::Float(x));
    }
    // Lists, tuples and NumPy arrays: element by element, against the default's element type.
    if let Ok(items) = value.try_iter() {
        let element_default = match default {
            Some(toml::Value::Array(a)) => a.first().cloned(),
            _ => None,
        };
        let mut array = Vec::new();
        for item in items {
            let item = item?;
            array.push(match (wants_float(element_default.as_ref()), item.extract::<i64>()) {
                (true, Ok(i)) if !item.is_instance_of::<PyBool>() => toml::Value::Float(i as f64),
                _ => from_python(&item, &format!("{key}[]"))?,
            });
        }
        return Ok(toml::Value::Array(array));
    }
    Err(PyTypeError::new_err(format!(
        "{key} = {}: not a TOML value (a number, string, bool, list or dict)",
        value.repr()?
    )))
}

/// A TOML value as the Python value it reads as.
fn to_python(py: Python<'_>, value: &toml::Value) -> PyResult<Py<PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Float(x) => x.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any().unbind(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any().unbind(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any().unbind()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, to_python(py, v)?)?;
            }
            dict.into_any().unbind()
        }
    })
}

/// A TOML value written as a Python literal, for `repr`.
fn python_literal(value: &toml::Value) -> String {
    match value {
        toml::Value::String(s) => format!("{s:?}"),
        toml::Value::Boolean(b) => if *b { "True" } else { "False" }.to_string(),
        toml::Value::Float(x) if x.is_finite() => format!("{x:?}"),
        toml::Value::Float(x) => format!("float('{x}')"),
        toml::Value::Array(items) => format!("[{}]", items.iter().map(python_literal).collect::<Vec<_>>().join(", ")),
        other => other.to_string(),
    }
}
