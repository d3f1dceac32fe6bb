//! The library's errors as the Python exceptions of `squeal._errors` (SceneError: bad input,
//! exit class 2; SimulationError: a failed run or analysis, 3; OutputError: I/O, 1), with
//! the CLI's message text.

use pyo3::prelude::*;
use squeal::{RunError, SceneError};
use std::path::Path;

/// An exception of class `name` (in `squeal._errors`) with message `msg`.
pub fn raise(py: Python<'_>, name: &str, msg: String) -> PyErr {
    match py
        .import("squeal._errors")
        .and_then(|m| m.getattr(name))
        .and_then(|cls| cls.call1((msg.clone(),)))
    {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// Bad input that is not a scene file's: an argument, named as the CLI names it.
pub fn argument(arg: &str, message: impl std::fmt::Display) -> PyErr {
    Python::attach(|py| raise(py, "SceneError", format!("{arg}: {message}")))
}

/// A scene error, its file, line, column and key also as attributes.
pub fn scene(e: SceneError) -> PyErr {
    Python::attach(|py| {
        let err = raise(py, "SceneError", e.to_string());
        let v = err.value(py);
        let (line, col) = e.line.map_or((None, None), |(l, c)| (Some(l), Some(c)));
        let _ = v.setattr("file", e.file.display().to_string());
        let _ = v.setattr("line", line);
        let _ = v.setattr("column", col);
        let _ = v.setattr("key", e.key.clone());
        err
    })
}

/// A failed run of the scene at `path`: an observer's I/O error is an OutputError, the rest
/// SimulationError, with the CLI's text (`path: error`).
pub fn run(path: &Path, e: RunError) -> PyErr {
    Python::attach(|py| match e {
        RunError::Output(io) => raise(py, "OutputError", io.to_string()),
        e => raise(py, "SimulationError", format!("{}: {e}", path.display())),
    })
}

/// A failed analysis of the scene at `path` (exit class 3).
pub fn analysis(path: &Path, e: impl std::fmt::Display) -> PyErr {
    Python::attach(|py| raise(py, "SimulationError", format!("{}: {e}", path.display())))
}
