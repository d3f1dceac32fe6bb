//! Squeal propensity by Monte Carlo: scene keys drawn from distributions, the complex
//! eigenvalue analysis ([`stability::analyse`]) at each draw, and the share of draws that
//! are unstable with its confidence interval ([`stats`]).
//!
//! Draw `i`'s values come from its own generator, ChaCha8 seeded with the study's seed and
//! set to stream `i`, the keys drawn in the order given: the same seed gives the same draws
//! whatever the thread count or shard. Shards take the draws with `i % N == K - 1`, as a
//! sweep's shards take grid points, and [`merge`] joins them into the single run's draws.

use super::stability::{self, StabilityError, Verdict};
use super::sweep::{fingerprint, Shard, VERSION};
use crate::scene::{Scene, SceneError};
use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

mod dist;
pub mod stats;
mod table;
pub use dist::Dist;
pub use stats::Results;
pub use table::{csv_text, merge, read_dir, write_shard};

/// Most draws one study takes (1e5 draws keep about 50 MB of rows in memory).
pub const MAX_SAMPLES: usize = 10_000_000;

/// A scene key and the distribution it is drawn from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub key: String,
    pub dist: Dist,
}

/// What a propensity study runs.
#[derive(Clone, Debug)]
pub struct Spec {
    /// Scene text (with any `--set` overrides written in) and its path.
    pub scene_src: String,
    pub scene_path: PathBuf,
    pub params: Vec<Param>,
    pub samples: usize,
    pub seed: u64,
    /// The `--set` overrides already in `scene_src`, recorded in the manifest.
    pub overrides: Vec<(String, f64)>,
}

/// What the analysis said at one draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// A spectrum with its verdict.
    Verdict(Verdict),
    /// No static equilibrium with friction.
    NoEquilibrium,
    /// The scene rejects the drawn values.
    Invalid,
    /// The analysis failed otherwise.
    Failed,
}

impl Outcome {
    /// The word in propensity.csv's `verdict` column.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Verdict(Verdict::Stable) => "stable",
            Outcome::Verdict(Verdict::Neutral) => "neutral",
            Outcome::Verdict(Verdict::Unstable) => "unstable",
            Outcome::Verdict(Verdict::Unresolved) => "unresolved",
            Outcome::NoEquilibrium => "no-equilibrium",
            Outcome::Invalid => "invalid",
            Outcome::Failed => "failed",
        }
    }

    /// The outcome of a `verdict` cell.
    pub fn parse(s: &str) -> Option<Outcome> {
        [
            Outcome::Verdict(Verdict::Stable),
            Outcome::Verdict(Verdict::Neutral),
            Outcome::Verdict(Verdict::Unstable),
            Outcome::Verdict(Verdict::Unresolved),
            Outcome::NoEquilibrium,
            Outcome::Invalid,
            Outcome::Failed,
        ]
        .into_iter()
        .find(|o| o.as_str() == s)
    }
}

/// One mode of a draw's spectrum (1-based by frequency in propensity.csv).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeCells {
    pub frequency_hz: f64,
    pub growth_rate: f64,
    /// Error bound of the growth rate (None: the first-order bound does not hold).
    pub growth_bound: Option<f64>,
}

/// One draw: its parameter values and what the eigenvalue analysis found.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    pub index: usize,
    /// The drawn values, in the order of the study's parameters.
    pub values: Vec<f64>,
    pub outcome: Outcome,
    /// Largest growth rate (1/s), its error bound, and its mode's frequency (Hz).
    pub max_growth_rate: Option<f64>,
    pub growth_bound: Option<f64>,
    pub frequency_hz: Option<f64>,
    /// The mechanism of an unstable draw (`mode-coupling`, ...).
    pub mechanism: Option<String>,
    /// Every mode by frequency when the spectrum has the model's full set of oscillatory
    /// modes, else empty (real eigenvalues: the modes cannot be numbered alike).
    pub modes: Vec<ModeCells>,
    /// Why a draw has no verdict (one line).
    pub error: String,
}

impl Draw {
    pub fn is_unstable(&self) -> bool {
        self.outcome == Outcome::Verdict(Verdict::Unstable)
    }

    /// A linear verdict: stable, neutral or unstable.
    pub fn is_resolved(&self) -> bool {
        matches!(
            self.outcome,
            Outcome::Verdict(Verdict::Stable | Verdict::Neutral | Verdict::Unstable)
        )
    }
}

impl Spec {
    /// Draw `i`'s parameter values: from ChaCha8 seeded with `seed`, stream `i`.
    pub fn values(&self, i: usize) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(i as u64);
        self.params.iter().map(|p| p.dist.sample(&mut rng)).collect()
    }

    /// The keys, in order.
    pub fn keys(&self) -> Vec<String> {
        self.params.iter().map(|p| p.key.clone()).collect()
    }
}

/// The number of modes of `scene`'s model: one per free coordinate.
pub fn mode_count(scene: &Scene) -> usize {
    stability::free_coords(&scene.model).len()
}

/// The scene text with each drawn key written as a sentinel number, so that a draw costs
/// one substitution and one parse instead of [`Scene::parse_with`]'s three (the parses
/// were two thirds of a draw's instructions).
#[derive(Clone, Debug)]
pub struct Template {
    text: String,
    /// Each key's sentinel as written in `text`, in the order of the parameters.
    sentinels: Vec<String>,
}

impl Template {
    /// The template of `spec`, if every key's sentinel can be written and found (else
    /// draws go through [`Scene::parse_with`]).
    pub fn new(spec: &Spec) -> Option<Template> {
        let set: Vec<(String, f64)> = spec
            .params
            .iter()
            .enumerate()
            .map(|(j, p)| (p.key.clone(), -(1.0 + j as f64 / 64.0) * 1.234_567_890_123_456_7e-291))
            .collect();
        let text = crate::scene::apply_overrides(&spec.scene_src, &spec.scene_path, &set).ok()?;
        let sentinels: Vec<String> = set.iter().map(|(_, v)| crate::text::exact(*v)).collect();
        sentinels
            .iter()
            .all(|s| text.contains(s.as_str()) && !spec.scene_src.contains(s.as_str()))
            .then_some(Template { text, sentinels })
    }

    /// The scene at `values` (`{:e}`: a TOML float that reads back to the same number).
    pub fn scene(&self, path: &std::path::Path, values: &[f64]) -> Result<Scene, SceneError> {
        let mut text = self.text.clone();
        for (s, v) in self.sentinels.iter().zip(values) {
            text = text.replace(s.as_str(), &format!("{v:e}"));
        }
        Scene::parse(&text, path)
    }
}

/// Run draw `i` of `spec` for a model of `n_modes` modes (through `template` when given).
pub fn run_draw(spec: &Spec, template: Option<&Template>, i: usize, n_modes: usize) -> Draw {
    let values = spec.values(i);
    let mut d = Draw {
        index: i,
        values,
        outcome: Outcome::Invalid,
        max_growth_rate: None,
        growth_bound: None,
        frequency_hz: None,
        mechanism: None,
        modes: Vec::new(),
        error: String::new(),
    };
    let set: Vec<(String, f64)> = spec.keys().into_iter().zip(d.values.iter().copied()).collect();
    let scene = match template {
        Some(t) => t.scene(&spec.scene_path, &d.values),
        None => Scene::parse_with(&spec.scene_src, &spec.scene_path, &set),
    };
    let scene = match scene {
        Ok(s) => s,
        Err(e) => {
            d.error = one_line(&format!("scene: {}", e.message));
            return d;
        }
    };
    match stability::analyse(&scene.model) {
        Err(e) => {
            d.outcome = match e {
                StabilityError::Equilibrium(_) => Outcome::NoEquilibrium,
                _ => Outcome::Failed,
            };
            d.error = one_line(&e.to_string());
        }
        Ok(an) => {
            d.outcome = Outcome::Verdict(an.verdict);
            d.max_growth_rate = Some(an.max_growth_rate);
            d.growth_bound = an.growth_threshold.is_finite().then_some(an.growth_threshold);
            // The fastest-growing mode (ties: the higher frequency), as the spectrum's top.
            d.frequency_hz = an
                .modes
                .iter()
                .max_by(|a, b| {
                    a.growth_rate
                        .total_cmp(&b.growth_rate)
                        .then(a.frequency_hz.total_cmp(&b.frequency_hz))
                })
                .map(|m| m.frequency_hz);
            d.mechanism = an.mechanism.map(|m| kebab(&m.to_string()));
            if an.modes.len() == n_modes && an.modes.iter().all(|m| m.frequency_hz > 0.0) {
                d.modes = an
                    .modes
                    .iter()
                    .map(|m| ModeCells {
                        frequency_hz: m.frequency_hz,
                        growth_rate: m.growth_rate,
                        growth_bound: m.growth_bound,
                    })
                    .collect();
            }
            if an.verdict == Verdict::Unresolved {
                d.error = one_line(an.verdict_reason.as_deref().unwrap_or_default());
            }
        }
    }
    d
}

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

fn kebab(s: &str) -> String {
    s.replace(' ', "-")
}

/// The manifest and results written as propensity.json: what was drawn (so shards can be
/// checked and merged) and the statistics of the draws it holds. Nothing run-dependent
/// (no wall time), so a merged study's file equals a single run's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub squeal_version: String,
    pub scene_name: String,
    pub scene_file: String,
    /// [`fingerprint`] of the scene text with its `--set` overrides.
    pub scene_fingerprint: String,
    pub seed: u64,
    pub samples: usize,
    pub params: Vec<Param>,
    /// The `--set` overrides in the scene text (covered by its fingerprint too).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<(String, f64)>,
    /// Modes per draw (one per free coordinate).
    pub modes: usize,
    pub shard: Shard,
    pub columns: Vec<String>,
}

/// A finished study (or shard of one): its manifest, its draws in index order and their
/// statistics.
#[derive(Clone, Debug)]
pub struct Output {
    pub manifest: Manifest,
    pub draws: Vec<Draw>,
    pub results: Results,
}

impl Output {
    /// propensity.json: the manifest's fields, then `results`.
    pub fn to_json(&self) -> String {
        #[derive(Serialize)]
        struct File<'a> {
            #[serde(flatten)]
            manifest: &'a Manifest,
            results: &'a Results,
        }
        let mut s = serde_json::to_string_pretty(&File {
            manifest: &self.manifest,
            results: &self.results,
        })
        .expect("propensity.json serialises");
        s.push('\n');
        s
    }

    /// Assemble an output from draws (statistics computed here, from the draws alone).
    pub fn new(manifest: Manifest, draws: Vec<Draw>) -> Output {
        let keys: Vec<String> = manifest.params.iter().map(|p| p.key.clone()).collect();
        let results = stats::results(&draws, &keys, manifest.modes);
        Output {
            manifest,
            draws,
            results,
        }
    }
}

/// Columns of propensity.csv for `keys` and `n_modes` modes.
pub fn header(keys: &[String], n_modes: usize) -> Vec<String> {
    let mut h = vec!["index".to_string()];
    h.extend(keys.iter().cloned());
    for c in ["verdict", "max_growth_rate", "growth_bound", "frequency_hz", "mechanism"] {
        h.push(c.into());
    }
    for k in 1..=n_modes {
        for c in ["frequency_hz", "growth_rate", "growth_bound"] {
            h.push(format!("mode{k}.{c}"));
        }
    }
    h.push("error".into());
    h
}

/// Check the study before any draw: the scene parses, each key is set at its
/// distribution's mean without error (the key exists and is numeric). The error names the
/// key; the scene's name and mode count come back.
pub fn prepare(spec: &Spec) -> Result<(String, usize), (Option<String>, SceneError)> {
    let base = Scene::parse(&spec.scene_src, &spec.scene_path).map_err(|e| (None, e))?;
    for p in &spec.params {
        Scene::parse_with(&spec.scene_src, &spec.scene_path, &[(p.key.clone(), p.dist.mean())])
            .map_err(|e| (Some(p.key.clone()), e))?;
    }
    Ok((base.name.clone(), mode_count(&base)))
}

/// Run `shard` of the study on a pool of `jobs` threads; `progress` is called once per
/// finished draw (from worker threads). Draws come back in index order.
pub fn run(
    spec: &Spec,
    shard: Shard,
    jobs: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<Output, (Option<String>, SceneError)> {
    let (scene_name, n_modes) = prepare(spec)?;
    let idx = shard.indices(spec.samples);
    let template = Template::new(spec);
    let draws = super::sweep::par_map(jobs, &idx, |i| {
        let d = run_draw(spec, template.as_ref(), i, n_modes);
        progress();
        d
    });
    let manifest = Manifest {
        squeal_version: VERSION.to_string(),
        scene_name,
        scene_file: spec.scene_path.display().to_string(),
        scene_fingerprint: fingerprint(&spec.scene_src),
        seed: spec.seed,
        samples: spec.samples,
        params: spec.params.clone(),
        overrides: spec.overrides.clone(),
        modes: n_modes,
        shard,
        columns: header(&spec.keys(), n_modes),
    };
    Ok(Output::new(manifest, draws))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A draw through the template builds the model `Scene::parse_with` builds, for keys
    /// that set one number, both contacts, and an angle.
    #[test]
    fn the_template_builds_the_scene_parse_with_builds() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper/case4.toml"));
        let src = std::fs::read_to_string(path).unwrap();
        let params = ["friction.mu", "contact.k", "support.a1_deg", "pad.mass"]
            .map(|k| Param { key: k.into(), dist: Dist::Uniform { a: 0.0, b: 1.0 } })
            .to_vec();
        let spec = Spec { scene_src: src.clone(), scene_path: path.into(), params, samples: 1, seed: 1, overrides: Vec::new() };
        let t = Template::new(&spec).expect("a template");
        for values in [[0.39, 1e7, 150.0, 0.8], [0.1234567890123, 1.7e7, 97.5, 1e-3]] {
            let set: Vec<(String, f64)> = spec.keys().into_iter().zip(values).collect();
            let a = t.scene(path, &values).unwrap();
            let b = Scene::parse_with(&src, path, &set).unwrap();
            assert_eq!(a.model, b.model, "{values:?}");
        }
        // A value the scene rejects is rejected through the template too.
        assert!(t.scene(path, &[0.39, 1e7, 150.0, -1.0]).is_err());
    }
}
