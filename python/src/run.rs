//! `Scene.run`: one run through the library (the observers of `squeal run`), its samples
//! collected column by column and handed to numpy without a copy per sample; its summary
//! computed on first access of `result.summary` (the spectra are most of its cost).

use crate::{convert, errors};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyDict;
use squeal::output::{Overrides, SummaryObserver};
use squeal::run::{Backend, Observer, RunStats, Sampler, Samples, Stopped};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How often a run looks for Ctrl-C (Python's pending signals), at most.
const SIGNAL_POLL: Duration = Duration::from_millis(20);
/// Largest arrays a run may return, bytes (all columns): past it, a coarser output_dt.
pub const MAX_ARRAY_BYTES: f64 = 16.0 * (1u64 << 30) as f64;
/// Observer calls (samples or blocks) between looks at the clock: a clock read per block of
/// ~4 samples was a tenth of the collector's cost; Ctrl-C waits at most this many calls more.
const POLL_EVERY: u32 = 8;

/// One run's samples, a column each (as timeseries.csv), and a pending Python error.
pub struct Collector {
    pub cols: Vec<Vec<f64>>,
    last_poll: Instant,
    since_poll: u32,
    pub interrupted: Option<PyErr>,
}

impl Collector {
    /// Room for `samples` samples of `width` columns (t, states, forces).
    pub fn new(width: usize, samples: u64) -> Collector {
        // The whole grid at once (callers keep it within MAX_ARRAY_BYTES): the columns never
        // move while the run grows them, and are not zeroed first.
        let n = usize::try_from(samples).unwrap_or(0);
        Collector {
            cols: (0..width).map(|_| Vec::with_capacity(n)).collect(),
            last_poll: Instant::now(),
            since_poll: 0,
            interrupted: None,
        }
    }

    /// Every [`SIGNAL_POLL`] (the clock read once per [`POLL_EVERY`] calls): take the GIL
    /// for a moment and run Python's signal handlers; their error (KeyboardInterrupt) stops
    /// the run.
    fn poll(&mut self) -> std::io::Result<()> {
        self.since_poll += 1;
        if self.since_poll < POLL_EVERY {
            return Ok(());
        }
        self.since_poll = 0;
        if self.last_poll.elapsed() < SIGNAL_POLL {
            return Ok(());
        }
        self.last_poll = Instant::now();
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => Ok(()),
            Err(e) => {
                self.interrupted = Some(e);
                Err(std::io::Error::other("interrupted"))
            }
        }
    }
}

impl Observer for Collector {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        let vals = std::iter::once(t).chain(state.iter().copied()).chain(forces.iter().copied());
        for (c, v) in self.cols.iter_mut().zip(vals) {
            c.push(v);
        }
        self.poll()
    }

    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        self.poll().map_err(|error| Stopped { at: 0, error })?;
        // Column by column, each from an exact-length iterator: one reservation per column
        // and block, no capacity check per value (a strided `step_by` had one).
        let (dim, nc) = (s.dim, s.nc);
        let (t, rest) = self.cols.split_at_mut(1);
        t[0].extend_from_slice(s.t);
        let (states, forces) = rest.split_at_mut(dim);
        for (j, c) in states.iter_mut().enumerate() {
            c.extend(s.states.chunks_exact(dim).map(|row| row[j]));
        }
        for (j, c) in forces.iter_mut().enumerate() {
            c.extend(s.forces.chunks_exact(nc).map(|row| row[j]));
        }
        Ok(())
    }
}

/// What a finished run's summary is made from: the watch that saw its samples, the scene
/// (name, path, times), the run's counters and the keys set.
struct Pending {
    watch: SummaryObserver,
    scene: squeal::Scene,
    stats: RunStats,
    overrides: Vec<(String, f64)>,
}

impl Pending {
    /// summary.json's text, as `squeal run` writes it.
    fn text(&self) -> String {
        let summary = self.watch.summary(&self.scene, &self.stats);
        Overrides::new(self.overrides.clone()).finish(summary.to_json())
    }
}

/// A finished run: every sample as numpy arrays and the fields of summary.json.
#[pyclass(module = "squeal", frozen)]
pub struct RunResult {
    /// Sample times, s.
    #[pyo3(get)]
    pub t: Py<PyArray1<f64>>,
    /// Each body's state columns by timeseries.csv's name (`pad.x`, `pad.vx`, ...).
    #[pyo3(get)]
    pub states: Py<PyDict>,
    /// Each contact's N/P0 by contact name.
    #[pyo3(get)]
    pub forces: Py<PyDict>,
    /// The backend that ran ("ode" or "engine").
    #[pyo3(get)]
    pub backend: String,
    /// The summary's inputs until it is made (then dropped).
    pending: Mutex<Option<Pending>>,
    summary: PyOnceLock<Py<PyAny>>,
}

#[pymethods]
impl RunResult {
    /// The fields of summary.json (as `squeal run --set ...` writes it), computed on first
    /// access (with the GIL released) and the same dict after.
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let d = self.summary.get_or_try_init(py, || {
            let mut pending = self.pending.lock().unwrap_or_else(|e| e.into_inner());
            // Dropped only once the cell is set, so present whenever this runs.
            let Some(p) = pending.as_ref() else {
                return Err(errors::raise(py, "OutputError", "summary: inputs dropped".into()));
            };
            let text = py.detach(|| p.text());
            let d = convert::json(py, &text)?.unbind();
            *pending = None;
            Ok(d)
        })?;
        Ok(d.clone_ref(py))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!("RunResult(backend={:?}, samples={})", self.backend, self.t.bind(py).len().unwrap_or(0))
    }
}

/// Columns `names` (t, states, forces, as timeseries.csv) as a dict of numpy arrays.
pub fn columns<'py>(
    py: Python<'py>,
    names: &[String],
    cols: Vec<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, col) in names.iter().zip(cols) {
        d.set_item(name, PyArray1::from_vec(py, col))?;
    }
    Ok(d)
}

/// `transient` (the spectra's cut) must be a time within the run, as `--transient`.
pub fn check_transient(transient: f64, t_end: f64) -> PyResult<()> {
    if transient.is_finite() && transient >= 0.0 && transient < t_end {
        return Ok(());
    }
    Err(errors::argument(
        "transient",
        format!("must be a time from 0 to before t_end = {t_end} s (got {transient})"),
    ))
}

/// Run `scene` on `backend` with the GIL released; `overrides` are the keys set (recorded in
/// the summary as summary.json records `--set`).
pub fn run(
    py: Python<'_>,
    scene: squeal::Scene,
    backend: Backend,
    transient: f64,
    overrides: &[(String, f64)],
) -> PyResult<RunResult> {
    check_transient(transient, scene.t_end)?;
    // `squeal run`'s settings checks (a SceneError naming the key and line) are made only
    // when the run fails or is refused: the run makes the same checks at the same start
    // state first, so a run that went through passes them (and the statics are solved once).
    let check = |scene: &squeal::Scene| {
        squeal::simulation::check_scene(scene, &[backend]).map_err(errors::scene)
    };
    let columns = scene.model.columns();
    let samples = Sampler::new(scene.t_end, scene.solver.output_dt).count();
    let bytes = samples as f64 * columns.len() as f64 * 8.0;
    if bytes > MAX_ARRAY_BYTES {
        check(&scene)?;
        return Err(errors::argument(
            "output_dt",
            format!(
                "{samples} samples of {} columns are {:.1} GB of arrays (at most {:.1} GB): \
                 give a coarser output_dt or a shorter t_end",
                columns.len(),
                bytes / 1e9,
                MAX_ARRAY_BYTES / 1e9
            ),
        ));
    }
    let (mut collector, watch, result) = py.detach(|| {
        let mut collector = Collector::new(columns.len(), samples);
        let mut watch = SummaryObserver::new(&scene, transient);
        let r = squeal::simulate(&scene, backend, &mut (&mut watch, &mut collector));
        (collector, watch, r)
    });
    if let Some(e) = collector.interrupted.take() {
        return Err(e);
    }
    let stats = match result {
        Ok(stats) => stats,
        Err(e) => return Err(check(&scene).err().unwrap_or_else(|| errors::run(&scene.path, e))),
    };
    let mut cols = collector.cols.into_iter();
    let t = PyArray1::from_vec(py, cols.next().unwrap_or_default());
    let states = PyDict::new(py);
    let forces = PyDict::new(py);
    let nstate = scene.model.state_len();
    for (i, (name, col)) in columns.iter().skip(1).zip(cols).enumerate() {
        let target = if i < nstate { &states } else { &forces };
        target.set_item(name, PyArray1::from_vec(py, col))?;
    }
    let backend = stats.backend.to_string();
    let overrides = overrides.to_vec();
    Ok(RunResult {
        t: t.unbind(),
        states: states.unbind(),
        forces: forces.unbind(),
        backend,
        pending: Mutex::new(Some(Pending { watch, scene, stats, overrides })),
        summary: PyOnceLock::new(),
    })
}
