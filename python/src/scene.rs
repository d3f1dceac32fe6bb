//! `squeal.Scene`: a scene read from a file, from text or from Python dicts, with `set`
//! overrides applied by the scene file's own rules (as `--set` does).

use crate::{analyses, convert, errors, run};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use squeal::run::Backend;
use std::path::PathBuf;

/// A validated scene: the model, its time span and solver settings, plus the overrides set.
#[pyclass(module = "squeal")]
pub struct Scene {
    /// The scene with the overrides applied.
    pub scene: squeal::Scene,
    /// The text as read (without the overrides).
    pub src: String,
    pub path: PathBuf,
    /// `set` overrides in the order first given (a key set again keeps its place).
    pub overrides: Vec<(String, f64)>,
}

impl Scene {
    fn read(src: String, path: PathBuf) -> PyResult<Scene> {
        let scene = squeal::Scene::parse(&src, &path).map_err(errors::scene)?;
        Ok(Scene { scene, src, path, overrides: Vec::new() })
    }

    /// The overrides plus `extra` (replacing a key of the same name), in order.
    pub fn overrides_with(&self, extra: &[(String, f64)]) -> Vec<(String, f64)> {
        let mut all = self.overrides.clone();
        for (k, v) in extra {
            match all.iter_mut().find(|(q, _)| q == k) {
                Some(e) => e.1 = *v,
                None => all.push((k.clone(), *v)),
            }
        }
        all
    }

    /// The scene with the overrides and `extra` applied, and that list of overrides.
    pub fn with(&self, extra: &[(String, f64)]) -> PyResult<(squeal::Scene, Vec<(String, f64)>)> {
        if extra.is_empty() {
            return Ok((self.scene.clone(), self.overrides.clone()));
        }
        for (k, _) in extra {
            squeal::scene::check_key(k).map_err(|m| errors::argument(k, m))?;
        }
        let all = self.overrides_with(extra);
        let scene = squeal::Scene::parse_with(&self.src, &self.path, &all).map_err(errors::scene)?;
        Ok((scene, all))
    }

    /// The scene text with the overrides written in (for analyses that re-parse it).
    pub fn text(&self) -> PyResult<String> {
        if self.overrides.is_empty() {
            return Ok(self.src.clone());
        }
        squeal::scene::apply_overrides(&self.src, &self.path, &self.overrides)
            .map_err(errors::scene)
    }
}

/// `backend` as the CLI's --backend reads it.
pub fn backend(name: &str) -> PyResult<Backend> {
    name.parse().map_err(|e| errors::argument("backend", e))
}

#[pymethods]
impl Scene {
    /// Read and validate the scene file at `path` (errors: SceneError with file, line, key).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Scene> {
        let src = squeal::scene::read_source(&path).map_err(errors::scene)?;
        Scene::read(src, path)
    }

    /// Parse and validate scene text; `path` names it in messages and gives its default name.
    #[staticmethod]
    #[pyo3(signature = (text, path = "<string>"))]
    fn parse(text: String, path: &str) -> PyResult<Scene> {
        Scene::read(text, PathBuf::from(path))
    }

    /// A scene from keyword arguments, one per table of a scene file (`model`, `pad`,
    /// `bodies`, `springs`, `contacts`, `disc`, `friction`, `solver`, ...): written as scene
    /// text and validated as a file is (errors name the key; `source` shows the text).
    #[staticmethod]
    #[pyo3(signature = (path = "<python>", **tables))]
    fn build(path: &str, tables: Option<&Bound<'_, PyDict>>) -> PyResult<Scene> {
        let table = match tables {
            Some(d) => convert::toml_table(d, "")?,
            None => toml::Table::new(),
        };
        let text = toml::to_string(&table).map_err(|e| errors::argument("Scene.build", e))?;
        Scene::read(text, PathBuf::from(path))
    }

    /// Set a numeric key (the `--set` key syntax: `friction.mu`, `contact.k[1]`,
    /// `springs.NAME.k`), validated by the scene's rules; returns the scene itself.
    fn set<'py>(mut slf: PyRefMut<'py, Self>, key: &str, value: f64) -> PyResult<PyRefMut<'py, Self>> {
        let (scene, all) = slf.with(&[(key.trim().to_string(), value)])?;
        slf.scene = scene;
        slf.overrides = all;
        Ok(slf)
    }

    /// What the scene describes, as `squeal check` prints it.
    fn describe(&self) -> String {
        self.scene.describe()
    }

    /// The scene's name.
    #[getter]
    fn name(&self) -> &str {
        &self.scene.name
    }
    /// The file the scene was read from (or the name given to `parse`/`build`).
    #[getter(path)]
    fn path_str(&self) -> String {
        self.path.display().to_string()
    }
    /// The scene text with the overrides written in.
    #[getter]
    fn source(&self) -> PyResult<String> {
        self.text()
    }
    /// The overrides set so far, in order.
    #[getter(overrides)]
    fn overrides_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.overrides {
            d.set_item(k, v)?;
        }
        Ok(d)
    }
    /// Simulated time, s.
    #[getter]
    fn t_end(&self) -> f64 {
        self.scene.t_end
    }
    /// Output step, s.
    #[getter]
    fn output_dt(&self) -> f64 {
        self.scene.solver.output_dt
    }
    /// The time-series columns (as timeseries.csv's header).
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.scene.model.columns()
    }
    /// The contacts' names, in model order.
    #[getter]
    fn contacts(&self) -> Vec<String> {
        self.scene.model.contacts.iter().map(|c| c.name.clone()).collect()
    }
    /// The bodies' names, in model order.
    #[getter]
    fn bodies(&self) -> Vec<String> {
        self.scene.model.bodies.iter().map(|b| b.name.clone()).collect()
    }

    /// Run the scene (as `squeal run`; `t_end`, `output_dt` override the scene's for this run):
    /// numpy arrays of every sample and the fields of summary.json. Releases the GIL; Ctrl-C
    /// stops it with KeyboardInterrupt.
    #[pyo3(signature = (backend = "ode", t_end = None, output_dt = None, transient = 0.0))]
    fn run(
        &self,
        py: Python<'_>,
        backend: &str,
        t_end: Option<f64>,
        output_dt: Option<f64>,
        transient: f64,
    ) -> PyResult<run::RunResult> {
        let b = self::backend(backend)?;
        let mut extra = Vec::new();
        if let Some(t) = t_end {
            extra.push(("t_end".to_string(), t));
        }
        if let Some(dt) = output_dt {
            extra.push(("solver.output_dt".to_string(), dt));
        }
        let (scene, overrides) = self.with(&extra)?;
        run::run(py, scene, b, transient, &overrides)
    }

    /// Complex eigenvalue analysis about the static equilibrium with friction (as `squeal
    /// stability`); `mu`: also the eigenvalue loci over these friction coefficients.
    #[pyo3(signature = (mu = None))]
    fn stability(&self, py: Python<'_>, mu: Option<&Bound<'_, PyAny>>) -> PyResult<analyses::StabilityResult> {
        let mus = mu.map(|m| analyses::values(m, "mu")).transpose()?;
        analyses::stability(py, &self.scene, &self.overrides, mus)
    }

    /// The limit cycle the scene settles into after `t_from` s (as `squeal cycle --from`):
    /// cycle.json's fields, and one period's time series (cycle.csv's rows).
    #[pyo3(signature = (t_from = None))]
    fn cycle(&self, py: Python<'_>, t_from: Option<f64>) -> PyResult<analyses::Analysis> {
        analyses::cycle(py, &self.scene, &self.overrides, t_from)
    }

    /// The bifurcation diagram over `key` at `values` (as `squeal bifurcation --param`):
    /// bifurcation.json's fields and bifurcation.csv's columns.
    #[pyo3(signature = (key, values, jobs = None))]
    fn bifurcation(
        &self,
        py: Python<'_>,
        key: &str,
        values: &Bound<'_, PyAny>,
        jobs: Option<usize>,
    ) -> PyResult<analyses::Analysis> {
        let v = analyses::values(values, key)?;
        analyses::bifurcation(py, self, key.trim(), v, jobs)
    }

    /// The scene run over a grid (as `squeal sweep`): `axes` maps each key to its values
    /// (a sequence or "FROM:TO:STEP"); sweep.json's fields and sweep.csv's columns.
    #[pyo3(signature = (axes, jobs = None, backend = "ode", transient = 0.0, max_steps = squeal::analysis::sweep::DEFAULT_MAX_STEPS))]
    fn sweep(
        &self,
        py: Python<'_>,
        axes: &Bound<'_, PyDict>,
        jobs: Option<usize>,
        backend: &str,
        transient: f64,
        max_steps: u64,
    ) -> PyResult<analyses::Analysis> {
        let mut grid = Vec::new();
        for (k, v) in axes.iter() {
            let k: String = k.extract()?;
            let vals = analyses::values(&v, &k)?;
            grid.push((k.trim().to_string(), vals));
        }
        analyses::sweep(py, self, grid, jobs, self::backend(backend)?, transient, max_steps)
    }

    fn __repr__(&self) -> String {
        format!("Scene({:?}, path={:?})", self.scene.name, self.path.display().to_string())
    }
}

