//! Helpers shared by the integration tests: bundled scenes, models built in code, a recording
//! observer and settings with one field changed.
#![allow(dead_code)]

pub mod cli;

use nalgebra::Vector2;
use squeal::laws::Friction;
use squeal::model::{Anchor, Body, Initial, Model, Slip, Spring, Start};
use squeal::settings::{EngineSettings, Settings, SolverSettings};
use squeal::{Backend, Observer, RunStats, Scene, Simulation};
use std::path::{Path, PathBuf};

/// Records every sample (tests only: a run normally streams).
#[derive(Default)]
pub struct Recorder {
    pub t: Vec<f64>,
    pub y: Vec<Vec<f64>>,
    pub f: Vec<Vec<f64>>,
}

impl Observer for Recorder {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.t.push(t);
        self.y.push(state.to_vec());
        self.f.push(forces.to_vec());
        Ok(())
    }
}

/// Path of a bundled scene, relative to `scenes/` (e.g. `paper/case3.toml`).
pub fn scene_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(rel)
}

/// A bundled scene of the paper (`scenes/paper/NAME.toml`) with key overrides.
pub fn paper(name: &str, overrides: &[(&str, f64)]) -> Scene {
    let path = scene_path(&format!("paper/{name}.toml"));
    let src = std::fs::read_to_string(&path).unwrap();
    let ov: Vec<(String, f64)> = overrides.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    Scene::parse_with(&src, &path, &ov).unwrap()
}

/// The settings of a scene file (t_end, solver, engine).
pub fn settings_of(scene: &Scene) -> Settings {
    squeal::simulation::scene_settings(scene)
}

/// Settings for `t_end` seconds sampled every `output_dt`, defaults otherwise.
pub fn settings(t_end: f64, output_dt: f64) -> Settings {
    Settings {
        t_end,
        solver: SolverSettings {
            output_dt,
            ..SolverSettings::default()
        },
        engine: EngineSettings::default(),
    }
}

/// Run `model` on `backend` and record every sample.
pub fn record(model: &Model, settings: &Settings, backend: Backend) -> (Recorder, RunStats) {
    let mut r = Recorder::default();
    let stats = Simulation::new(model)
        .settings(settings.clone())
        .run(backend, &mut r)
        .unwrap();
    (r, stats)
}

/// Record a scene's run on the ODE backend.
pub fn record_scene(scene: &Scene) -> Recorder {
    record(&scene.model, &settings_of(scene), Backend::Ode).0
}

/// One body of mass `m` on one linear spring of stiffness `k` along the unit vector `axis`
/// (anchor at `axis * 0.05`, unstretched at the origin), no contacts, no friction, released at
/// rest from a displacement `a` along the axis: x(t) = a cos(sqrt(k/m) t) along it.
pub fn oscillator(k: f64, m: f64, axis: Vector2<f64>, a: f64, locked: bool, inertia: f64) -> Model {
    let l = 0.05;
    let mut perturbation = [0.0; 6];
    perturbation[0] = a * axis.x;
    perturbation[1] = a * axis.y;
    Model {
        name: "oscillator".into(),
        bodies: vec![Body {
            name: "mass".into(),
            mass: m,
            inertia,
            half_width: 0.01,
            half_height: 0.01,
            locked_rotation: locked,
            reference: [0.0, 0.0, 0.0],
        }],
        springs: vec![Spring {
            name: "k".into(),
            body: 0,
            point: Vector2::zeros(),
            anchor: Anchor::Ground(axis * l),
            k,
            free_length: l,
            c: 0.0,
        }],
        contacts: vec![],
        disc_speed: 0.0,
        friction: Friction::Coulomb { mu: 0.0 },
        slip: Slip::Centre,
        pretension: 1.0,
        initial: Initial {
            start: Start::Reference,
            perturbation,
        },
        rayleigh: None,
    }
}

/// Largest |a - b| over all samples and contacts of two recordings on the same grid.
pub fn max_force_difference(a: &Recorder, b: &Recorder) -> f64 {
    assert_eq!(a.t.len(), b.t.len(), "different sample counts");
    a.f.iter()
        .zip(&b.f)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

/// `n` copies of `model`'s bodies and elements side by side, copy i shifted by `i * dx` along
/// x (ground anchors with it), all on the same disc: independent pads in one model.
pub fn replicate(model: &Model, n: usize, dx: f64) -> Model {
    let mut m = model.clone();
    m.name = format!("{} x{n}", model.name);
    m.bodies.clear();
    m.springs.clear();
    m.contacts.clear();
    let nb = model.bodies.len();
    for i in 0..n {
        let shift = i as f64 * dx;
        for b in &model.bodies {
            let mut b = b.clone();
            b.name = format!("{}{i}", b.name);
            b.reference[0] += shift;
            m.bodies.push(b);
        }
        for s in &model.springs {
            let mut s = s.clone();
            s.name = format!("{}.{i}", s.name);
            s.body += i * nb;
            s.anchor = match s.anchor {
                Anchor::Ground(a) => Anchor::Ground(a + Vector2::new(shift, 0.0)),
                Anchor::Body { body, point } => Anchor::Body {
                    body: body + i * nb,
                    point,
                },
            };
            m.springs.push(s);
        }
        for c in &model.contacts {
            let mut c = c.clone();
            c.name = format!("{}.{i}", c.name);
            c.body += i * nb;
            m.contacts.push(c);
        }
    }
    m
}

/// The point where `below` turns false between `lo` (true) and `hi` (false), by bisection to
/// an interval of `tol`: the tests' independent root of a sign or a flag.
pub fn bisect(below: impl Fn(f64) -> bool, mut lo: f64, mut hi: f64, tol: f64) -> f64 {
    assert!(below(lo) && !below(hi), "no change of sign in [{lo}, {hi}]");
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        if below(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
