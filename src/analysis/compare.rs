//! Cross-validation of the engine backend against the ODE backend: both run one scene, the
//! normalised contact forces are recorded in memory on the common output grid and compared
//! sample by sample.

use crate::model::Model;
use crate::run::{Backend, Observer, RunError, RunStats};
use crate::scene::Scene;
use crate::settings::Settings;
use crate::simulation::{scene_settings, Simulation};
use serde::Serialize;

/// Default agreement tolerance on N/P0.
pub const DEFAULT_TOLERANCE: f64 = 5e-3;

/// An observer that keeps the time and every contact's N/P0 series in memory.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    pub t: Vec<f64>,
    /// One series per contact.
    pub forces: Vec<Vec<f64>>,
}

impl Recorder {
    pub fn new(model: &Model) -> Recorder {
        Recorder {
            t: Vec::new(),
            forces: vec![Vec::new(); model.contacts.len()],
        }
    }
}

impl Observer for Recorder {
    fn sample(&mut self, t: f64, _state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.t.push(t);
        for (s, f) in self.forces.iter_mut().zip(forces) {
            s.push(*f);
        }
        Ok(())
    }
}

/// How one contact's normalised force differs between the backends.
#[derive(Clone, Debug, Serialize)]
pub struct ContactDiff {
    pub contact: String,
    /// max over samples of |engine - ode|.
    pub max_abs: f64,
    /// Time of the largest difference, s.
    pub t_max_abs: f64,
    /// RMS of engine - ode over the samples.
    pub rms: f64,
    pub mean_ode: f64,
    pub mean_engine: f64,
    /// mean(engine) - mean(ode).
    pub mean_diff: f64,
    pub pp_ode: f64,
    pub pp_engine: f64,
    /// pp(engine) - pp(ode).
    pub pp_diff: f64,
    /// Last sample time up to which |engine - ode| <= tolerance at every sample, s.
    pub agree_until: f64,
}

/// The comparison of one scene (written as `compare.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub scene: String,
    pub scene_file: String,
    pub t_end: f64,
    pub output_dt: f64,
    pub samples: usize,
    pub tolerance: f64,
    pub engine_dt: f64,
    pub engine_springs: String,
    pub engine_substeps: usize,
    pub engine_half_step_start: bool,
    pub ode: RunStats,
    pub engine: RunStats,
    pub contacts: Vec<ContactDiff>,
    /// Largest of the contacts' max_abs.
    pub max_abs: f64,
    /// Earliest of the contacts' agree_until: the backends agree within the tolerance on
    /// every contact up to this time.
    pub agree_until: f64,
    /// Whether the backends agree within the tolerance over the whole span.
    pub agree: bool,
}

impl Comparison {
    /// compare.json: the comparison as pretty JSON with a trailing newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("comparison serialises");
        s.push('\n');
        s
    }
}

fn mean_pp(s: &[f64]) -> (f64, f64) {
    let n = s.len().max(1) as f64;
    let mean = s.iter().sum::<f64>() / n;
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    (mean, hi - lo)
}

/// Compare two recordings of `model` on the same grid.
pub fn diffs(
    model: &Model,
    ode: &Recorder,
    engine: &Recorder,
    tol: f64,
) -> Result<Vec<ContactDiff>, RunError> {
    if ode.t.len() != engine.t.len() {
        return Err(RunError::Settings(format!(
            "the backends produced {} and {} samples",
            ode.t.len(),
            engine.t.len()
        )));
    }
    let t = &ode.t;
    Ok(model
        .contacts
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let (a, b) = (&ode.forces[j], &engine.forces[j]);
            let mut max_abs = 0.0;
            let mut t_max = 0.0;
            let mut sq = 0.0;
            let mut agree_until = None;
            let mut last_ok = 0.0;
            for k in 0..a.len() {
                let d = (b[k] - a[k]).abs();
                if !(d <= max_abs) {
                    max_abs = d;
                    t_max = t[k];
                }
                sq += d * d;
                if agree_until.is_none() {
                    if d <= tol {
                        last_ok = t[k];
                    } else {
                        agree_until = Some(last_ok);
                    }
                }
            }
            let (mo, po) = mean_pp(a);
            let (me, pe) = mean_pp(b);
            ContactDiff {
                contact: c.name.clone(),
                max_abs,
                t_max_abs: t_max,
                rms: (sq / a.len().max(1) as f64).sqrt(),
                mean_ode: mo,
                mean_engine: me,
                mean_diff: me - mo,
                pp_ode: po,
                pp_engine: pe,
                pp_diff: pe - po,
                agree_until: agree_until.unwrap_or(last_ok),
            }
        })
        .collect())
}

/// Run `scene` on both backends and compare the normalised contact forces.
pub fn compare(scene: &Scene, tol: f64) -> Result<Comparison, RunError> {
    compare_recorded(scene, tol).map(|(c, _, _)| c)
}

/// As [`compare`], also returning the two recorded series (ODE, engine), e.g. for a plot.
pub fn compare_recorded(
    scene: &Scene,
    tol: f64,
) -> Result<(Comparison, Recorder, Recorder), RunError> {
    let (mut cmp, ode, eng) = compare_model(&scene.model, &scene_settings(scene), tol)?;
    cmp.scene_file = scene.path.display().to_string();
    Ok((cmp, ode, eng))
}

/// Run `model` with `settings` on both backends and compare the normalised contact forces;
/// also returns the two recorded series (ODE, engine). `scene_file` is left empty.
pub fn compare_model(
    model: &Model,
    settings: &Settings,
    tol: f64,
) -> Result<(Comparison, Recorder, Recorder), RunError> {
    let sim = Simulation::new(model).settings(settings.clone());
    let mut ode = Recorder::new(model);
    let ode_stats = sim.run(Backend::Ode, &mut ode)?;
    let mut eng = Recorder::new(model);
    let eng_stats = sim.run(Backend::Engine, &mut eng)?;
    let contacts = diffs(model, &ode, &eng, tol)?;
    let max_abs = contacts.iter().map(|c| c.max_abs).fold(0.0, f64::max);
    let agree_until = contacts
        .iter()
        .map(|c| c.agree_until)
        .fold(f64::INFINITY, f64::min);
    let agree = contacts.iter().all(|c| c.max_abs <= tol);
    let en = &settings.engine;
    let cmp = Comparison {
        scene: model.name.clone(),
        scene_file: String::new(),
        t_end: settings.t_end,
        output_dt: settings.solver.output_dt,
        samples: ode.t.len(),
        tolerance: tol,
        engine_dt: en.dt,
        engine_springs: en.springs.to_string(),
        engine_substeps: en.substeps,
        engine_half_step_start: en.half_step_start,
        ode: ode_stats,
        engine: eng_stats,
        contacts,
        max_abs,
        agree_until: if agree_until.is_finite() {
            agree_until
        } else {
            settings.t_end
        },
        agree,
    };
    Ok((cmp, ode, eng))
}
