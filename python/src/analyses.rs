//! Table 1, stability, limit cycles, bifurcation diagrams and sweeps: each through the
//! library function the CLI command calls, its report read from the JSON the command
//! writes, so a result in Python equals the command's file.

use crate::scene::Scene;
use crate::{convert, errors};
use numpy::{Complex64, PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyString};
use squeal::analysis::{bifurcation, cycle, stability, sweep, table};
use squeal::output::Overrides;
use squeal::report::cycle::csv_step;
use squeal::run::Backend;

/// Grid values: a sequence of numbers, one number, or text as the CLI reads it
/// ("FROM:TO:STEP", "A,B,C"); `arg` names it in errors.
pub fn values(v: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<f64>> {
    let vals = if let Ok(s) = v.cast::<PyString>() {
        sweep::parse_values(&s.to_cow()?).map_err(|e| errors::argument(arg, e))?
    } else if let Ok(x) = v.extract::<f64>() {
        vec![x]
    } else {
        v.extract::<Vec<f64>>()
            .map_err(|_| errors::argument(arg, "expected numbers, a number or \"FROM:TO:STEP\""))?
    };
    if vals.is_empty() {
        return Err(errors::argument(arg, "no values"));
    }
    Ok(vals)
}

/// The rows of table1.csv (`squeal table`) as dicts keyed by its columns; the eight bundled
/// runs in parallel with the GIL released.
#[pyfunction]
#[pyo3(name = "table", signature = (backend = "ode"))]
pub fn table_rows<'py>(py: Python<'py>, backend: &str) -> PyResult<Bound<'py, PyList>> {
    let b = crate::scene::backend(backend)?;
    let rows = py.detach(|| table::reproduce(b)).map_err(|e| match e {
        table::TableError::Scene(s) => errors::scene(s),
        e => errors::analysis(std::path::Path::new("table"), e),
    })?;
    convert::csv_rows(py, &table::csv(&rows))
}

/// A stability analysis: the modes at the scene's friction as numpy arrays, and the whole
/// of stability.json.
#[pyclass(module = "squeal", frozen, get_all)]
pub struct StabilityResult {
    /// One eigenvalue per mode (Im >= 0: the other of each pair is its conjugate), 1/s.
    pub eigenvalues: Py<PyAny>,
    /// Re(s), 1/s (positive grows), and its error bound (NaN where none holds).
    pub growth_rates: Py<PyAny>,
    pub growth_bounds: Py<PyAny>,
    /// Im(s) / 2 pi, Hz.
    pub frequencies_hz: Py<PyAny>,
    /// -Re(s) / |s| (negative: the mode grows).
    pub damping_ratios: Py<PyAny>,
    /// Mode shapes, one row per mode, one complex entry per free coordinate (largest 1).
    pub mode_shapes: Py<PyAny>,
    /// The free coordinates (columns of `mode_shapes`).
    pub coordinates: Vec<String>,
    /// "stable", "unstable" or "unresolved" (within the error bounds), and how it goes
    /// unstable ("mode-coupling", "divergence", ...; None when stable).
    pub verdict: Option<String>,
    pub mechanism: Option<String>,
    /// The friction coefficient at the operating slip speed.
    pub mu: Option<f64>,
    /// stability.json's fields (with `loci` when `mu` values were given).
    pub report: Py<PyAny>,
    /// The loci over mu (stability.json's `loci`), or None.
    pub loci: Py<PyAny>,
}

#[pymethods]
impl StabilityResult {
    fn __repr__(&self) -> String {
        format!(
            "StabilityResult(verdict={}, mechanism={}, mu={})",
            self.verdict.as_deref().unwrap_or("None"),
            self.mechanism.as_deref().unwrap_or("None"),
            self.mu.map_or("None".into(), |m| m.to_string())
        )
    }
}

/// `squeal stability` on `scene` (loci over `mus` when given) with the GIL released.
pub fn stability(
    py: Python<'_>,
    scene: &squeal::Scene,
    overrides: &[(String, f64)],
    mus: Option<Vec<f64>>,
) -> PyResult<StabilityResult> {
    if let Some(m) = &mus {
        if m.iter().any(|x| *x < 0.0) || m.windows(2).any(|w| w[1] <= w[0]) {
            return Err(errors::argument("mu", "values must be increasing and non-negative"));
        }
    }
    let model = &scene.model;
    let (an, loci) = py.detach(|| {
        let an = stability::analyse(model);
        let loci = match (&an, &mus) {
            (Err(_), None) => None,
            (_, Some(m)) => Some(stability::loci(model, m)),
            _ => None,
        };
        (an, loci)
    });
    if let (Err(e), None) = (&an, &mus) {
        return Err(errors::analysis(&scene.path, e));
    }
    let report = squeal::report::stability::StabilityReport::new(scene, &an, loci.as_ref());
    let text = Overrides::new(overrides.to_vec()).finish(report.to_json());
    let report = convert::json(py, &text)?;
    let loci = report.get_item("loci").unwrap_or_else(|_| py.None().into_bound(py));
    let none = || py.None();
    let (mut r, an) = (
        StabilityResult {
            eigenvalues: none(),
            growth_rates: none(),
            growth_bounds: none(),
            frequencies_hz: none(),
            damping_ratios: none(),
            mode_shapes: none(),
            coordinates: Vec::new(),
            verdict: None,
            mechanism: None,
            mu: None,
            report: report.unbind(),
            loci: loci.unbind(),
        },
        an,
    );
    let Ok(an) = an else { return Ok(r) };
    let modes = &an.modes;
    let tau = 2.0 * std::f64::consts::PI;
    let col = |f: &dyn Fn(&stability::Mode) -> f64| {
        PyArray1::from_vec(py, modes.iter().map(f).collect()).into_any().unbind()
    };
    r.eigenvalues = PyArray1::from_vec(
        py,
        modes.iter().map(|m| Complex64::new(m.growth_rate, tau * m.frequency_hz)).collect(),
    )
    .into_any()
    .unbind();
    r.growth_rates = col(&|m| m.growth_rate);
    r.growth_bounds = col(&|m| m.growth_bound.unwrap_or(f64::NAN));
    r.frequencies_hz = col(&|m| m.frequency_hz);
    r.damping_ratios = col(&|m| m.damping_ratio);
    let nc = an.coordinates.len();
    let mut shapes = vec![Complex64::new(f64::NAN, f64::NAN); modes.len() * nc];
    for (i, m) in modes.iter().enumerate() {
        for (j, c) in m.shape.iter().enumerate().take(nc) {
            shapes[i * nc + j] = Complex64::new(c[0], c[1]);
        }
    }
    let shapes: Bound<'_, PyArray2<Complex64>> =
        PyArray1::from_vec(py, shapes).reshape([modes.len(), nc])?;
    r.mode_shapes = shapes.into_any().unbind();
    r.coordinates = an.coordinates.clone();
    // As stability.json says them.
    let fields = r.report.bind(py).get_item("analysis")?;
    r.verdict = fields.call_method1("get", ("verdict",))?.extract()?;
    r.mechanism = fields.call_method1("get", ("mechanism",))?.extract()?;
    r.mu = Some(an.mu);
    Ok(r)
}

/// An analysis' result: its JSON report's fields and its CSV's columns (numpy arrays).
#[pyclass(module = "squeal", frozen, get_all)]
pub struct Analysis {
    /// "cycle", "decays", "bifurcation" or "sweep".
    pub kind: String,
    /// The fields of the command's JSON file (cycle.json, bifurcation.json, sweep.json).
    pub report: Py<PyAny>,
    /// The command's CSV as a dict from column to its values (cycle: one period, as cycle.csv;
    /// None when the transient decays).
    pub table: Py<PyAny>,
}

#[pymethods]
impl Analysis {
    fn __repr__(&self) -> String {
        format!("Analysis(kind={:?})", self.kind)
    }
}

/// `squeal cycle --from t_from` on `scene`, the GIL released.
pub fn cycle(
    py: Python<'_>,
    scene: &squeal::Scene,
    overrides: &[(String, f64)],
    t_from: Option<f64>,
) -> PyResult<Analysis> {
    let from = t_from.unwrap_or(cycle::DEFAULT_FROM);
    let dt = scene.solver.output_dt;
    if !(from.is_finite() && from >= 0.0 && from / dt <= squeal::scene::MAX_SAMPLES) {
        return Err(errors::argument(
            "t_from",
            format!(
                "{from} s: the transient must be a finite time >= 0 of at most {:e} output steps",
                squeal::scene::MAX_SAMPLES
            ),
        ));
    }
    squeal::simulation::check_scene(scene, &[Backend::Ode]).map_err(errors::scene)?;
    let settings = squeal::simulation::scene_settings(scene);
    let model = &scene.model;
    let names = model.columns();
    // The search, then one period at cycle.csv's step (its rows), the GIL released.
    let found = py.detach(|| {
        let outcome = cycle::analyse(model, &settings, from, &cycle::Budget::default())?;
        let cycle::Outcome::Cycle(c) = &outcome else {
            return Ok((outcome, None));
        };
        let csv_dt = csv_step(dt, c.orbit.period);
        let n = (c.orbit.period / csv_dt) as u64 + 1;
        let mut rows = crate::run::Collector::new(names.len(), n);
        let r = cycle::ModelFlow::period(model, &settings, c, csv_dt, &mut rows).map(|_| ());
        Ok::<_, cycle::CycleError>((outcome, Some((csv_dt, rows, r))))
    });
    let (outcome, period) = found.map_err(|e| errors::analysis(&scene.path, e))?;
    let o = Overrides::new(overrides.to_vec());
    let (kind, text, table) = match (outcome, period) {
        (cycle::Outcome::Cycle(c), Some((csv_dt, mut rows, r))) => {
            if let Some(e) = rows.interrupted.take() {
                return Err(e);
            }
            r.map_err(|e| errors::run(&scene.path, e))?;
            let table = crate::run::columns(py, &names, rows.cols)?.into_any().unbind();
            let text = squeal::report::cycle::CycleReport::new(scene, &c, csv_dt).to_json();
            ("cycle", text, table)
        }
        (outcome, _) => {
            let cycle::Outcome::Decays(d) = outcome else {
                return Err(errors::analysis(&scene.path, "the cycle's period was not sampled"));
            };
            let text = squeal::report::cycle::DecayReport::new(scene, &d).to_json();
            ("decays", text, py.None())
        }
    };
    Ok(Analysis {
        kind: kind.into(),
        report: convert::json(py, &o.finish(text))?.unbind(),
        table,
    })
}

/// `squeal bifurcation --param key=values` on the scene, the GIL released.
pub fn bifurcation(
    py: Python<'_>,
    s: &Scene,
    key: &str,
    values: Vec<f64>,
    jobs: Option<usize>,
) -> PyResult<Analysis> {
    squeal::scene::check_key(key).map_err(|m| errors::argument(key, m))?;
    if s.overrides.iter().any(|(k, _)| k == key) {
        return Err(errors::argument(key, format!("`{key}` is both the parameter and a set key")));
    }
    let src = s.text()?;
    squeal::Scene::parse_with(&src, &s.path, &[(key.to_string(), values[0])])
        .map_err(errors::scene)?;
    let problem = bifurcation::Problem { src, path: s.path.clone(), key: key.to_string(), values };
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let d = py
        .detach(|| bifurcation::diagram(&problem, jobs))
        .map_err(|e| errors::argument("jobs", e))?;
    let report = squeal::report::bifurcation::BifurcationReport::new(&s.scene.name, &problem, &d);
    let text = Overrides::new(s.overrides.clone()).finish(report.to_json());
    let csv = squeal::report::bifurcation::csv(&s.scene.model, &d);
    Ok(Analysis {
        kind: "bifurcation".into(),
        report: convert::json(py, &text)?.unbind(),
        table: convert::csv_columns(py, &csv)?.into_any().unbind(),
    })
}

/// `squeal sweep` of the scene over `axes` (key, values) in grid order, the GIL released.
pub fn sweep(
    py: Python<'_>,
    s: &Scene,
    axes: Vec<(String, Vec<f64>)>,
    jobs: Option<usize>,
    backend: Backend,
    transient: f64,
    max_steps: u64,
) -> PyResult<Analysis> {
    if axes.is_empty() {
        return Err(errors::argument("axes", "nothing to sweep: give {KEY: values, ...}"));
    }
    crate::run::check_transient(transient, s.scene.t_end)?;
    let mut grid = sweep::Grid { axes: Vec::new() };
    for (key, values) in axes {
        squeal::scene::check_key(&key).map_err(|m| errors::argument(&key, m))?;
        if s.overrides.iter().any(|(k, _)| *k == key) {
            return Err(errors::argument(&key, format!("`{key}` is both swept and a set key")));
        }
        grid.axes.push(sweep::Axis { key, values });
    }
    if grid.checked_len().is_none_or(|n| n > sweep::MAX_GRID_POINTS) {
        return Err(errors::argument(
            "axes",
            format!("the grid is too large (at most {} points)", sweep::MAX_GRID_POINTS),
        ));
    }
    let spec = sweep::Spec {
        scene_src: s.text()?,
        scene_path: s.path.clone(),
        grid,
        backend,
        transient,
        max_steps: (max_steps > 0).then_some(max_steps),
    };
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let out = py
        .detach(|| sweep::run(&spec, sweep::Shard::ALL, jobs, &|| ()))
        .map_err(errors::scene)?;
    let csv = sweep::csv_text(&out.manifest.columns, &out.rows);
    Ok(Analysis {
        kind: "sweep".into(),
        report: convert::json(py, &out.manifest.to_json())?.unbind(),
        table: convert::csv_columns(py, &csv)?.into_any().unbind(),
    })
}
