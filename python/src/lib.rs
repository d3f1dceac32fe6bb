//! squeal's Python binding (`squeal._squeal`): scenes, runs with numpy results, Table 1 and
//! the analyses, each through the library's own code path so results equal the CLI's bit
//! for bit. The Python package `squeal` (python/squeal/) re-exports it with the exceptions.

mod analyses;
mod convert;
mod errors;
mod run;
mod scene;

use pyo3::prelude::*;

/// The extension module: the classes and functions `squeal` re-exports.
#[pymodule]
fn _squeal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<run::RunResult>()?;
    m.add_class::<analyses::StabilityResult>()?;
    m.add_class::<analyses::Analysis>()?;
    m.add_function(wrap_pyfunction!(analyses::table_rows, m)?)?;
    Ok(())
}
