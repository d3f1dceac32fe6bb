//! Bifurcation diagrams over one numeric scene key: the static equilibrium followed over
//! the parameter grid with its stability (complex eigenvalues, [`super::stability`]), Hopf
//! points located as roots between the grid values where the stability changes
//! ([`stability::onset`]: Re(s) of the tracked critical pair, or the discriminant of an
//! undamped pair that couples) with their first Lyapunov coefficient ([`hopf`]), and the limit-cycle
//! branch born at each Hopf point continued by pseudo-arclength ([`continuation`]) with its
//! Floquet stability.
//!
//! The parameter is any numeric scene key, set by re-parsing the scene with
//! [`Scene::parse_with`] (the sweep's overrides), so every point is the scene a run with
//! `--set KEY=VALUE` would see.

pub mod continuation;
pub mod hopf;
pub mod hopf_curve;

pub use continuation::{CycleBranch, CyclePoint, Fold};

use super::stability::onset::{self, OnsetKind};
use super::stability::{self, Analysis};
use crate::model::{Model, BODY_DOF};
use crate::scene::{Scene, SceneError};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// The scene and the swept key.
#[derive(Clone, Debug)]
pub struct Problem {
    pub src: String,
    pub path: PathBuf,
    pub key: String,
    /// The grid (as given, FROM to TO).
    pub values: Vec<f64>,
}

impl Problem {
    /// The scene with the key set to `p`.
    pub fn scene(&self, p: f64) -> Result<Scene, SceneError> {
        Scene::parse_with(&self.src, &self.path, &[(self.key.clone(), p)])
    }

    /// The model with the key set to `p` (the error as text, for branch ends).
    pub fn model(&self, p: f64) -> Result<Model, String> {
        self.scene(p).map(|s| s.model).map_err(|e| e.to_string())
    }

    /// Lowest and highest grid values.
    pub fn bounds(&self) -> (f64, f64) {
        let lo = self.values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = self
            .values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    }
}

/// The value of the dotted `key` in the scene text (`a.b`, `a.b[1]`; a number given for both
/// entries of an array counts for each), if it is there.
pub fn scene_value(src: &str, key: &str) -> Option<f64> {
    let table: toml::Table = toml::from_str(src).ok()?;
    let mut cur = toml::Value::Table(table);
    for part in key.split('.') {
        let (name, idx) = match part.find('[') {
            Some(o) => (
                &part[..o],
                part[o + 1..].trim_end_matches(']').parse::<usize>().ok(),
            ),
            None => (part, None),
        };
        cur = cur.get(name)?.clone();
        if let Some(i) = idx {
            if let Some(a) = cur.as_array() {
                cur = a.get(i)?.clone();
            }
        }
    }
    cur.as_float().or(cur.as_integer().map(|i| i as f64))
}

/// The equilibrium at one parameter value.
#[derive(Clone, Debug)]
pub struct EquilibriumPoint {
    pub param: f64,
    /// The analysis, or why there is none (no equilibrium, a bad scene value).
    pub analysis: Result<Analysis, String>,
}

impl EquilibriumPoint {
    /// Whether the equilibrium exists and is stable.
    pub fn stable(&self) -> Option<bool> {
        self.analysis.as_ref().ok().map(|a| !a.unstable)
    }
}

/// The stability analysis of the equilibrium at `p` (at the scene's own friction law).
pub fn equilibrium_at(problem: &Problem, p: f64) -> EquilibriumPoint {
    let analysis = problem
        .model(p)
        .and_then(|m| stability::analyse(&m).map_err(|e| e.to_string()));
    EquilibriumPoint { param: p, analysis }
}

/// A Hopf point of the equilibrium branch.
#[derive(Clone, Debug, Serialize)]
pub struct Hopf {
    pub param: f64,
    /// Bound on |param - the true Hopf point|: the root finder's bracket plus the effect of
    /// the critical eigenvalue's own error (see [`stability::onset`]).
    pub param_tolerance: f64,
    /// The root finder's final bracket (part of `param_tolerance`).
    pub param_bracket: f64,
    /// `crossing` (a simple root of Re(s): a Hopf point proper) or `coupling` (two
    /// frequencies of an undamped system merge: Re(s) grows like sqrt(|p - p_c|)).
    pub kind: OnsetKind,
    pub frequency_hz: f64,
    /// The side where the equilibrium is unstable: `increasing` or `decreasing` param.
    pub unstable_for: &'static str,
    /// `mode coupling`, `negative damping`, ... as the eigenvalue analysis names it.
    pub mechanism: Option<String>,
    /// The first Lyapunov coefficient (1/s per squared scale unit, see [`hopf`]); absent
    /// at a coupling (a double eigenvalue, where it is not defined) or when it failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_lyapunov: Option<f64>,
    /// Its error estimate (the difference of two difference steps).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_lyapunov_error: Option<f64>,
    /// From the first Lyapunov coefficient: `subcritical` (l1 > 0: the cycle is born
    /// unstable, on the stable side), `supercritical` (l1 < 0: born stable, on the unstable
    /// side), `undetermined` (|l1| within its error, or not computed), `not defined
    /// (undamped coupling)`.
    pub criticality: String,
    /// The same read from the cycle branch's direction (the continuation's), or `undetermined`.
    pub branch_criticality: String,
    /// Whether the two agree, when both are determined.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub criticality_agrees: Option<bool>,
    /// Why the first Lyapunov coefficient is missing, when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lyapunov_note: Option<String>,
}

/// The linearisation at `p` (the model's own friction law).
fn linearisation_at(problem: &Problem, p: f64) -> Result<stability::Linearisation, String> {
    let m = problem.model(p)?;
    stability::linearise(&m, m.friction)
        .map_err(|e| e.to_string())
}

/// The Hopf point between two grid points where the stability changes: the root of the
/// critical pair's growth rate (or the coupling's discriminant) with its error bound, its
/// first Lyapunov coefficient, and the analysis at the root (its modes start the cycle
/// branch). The error says why there is none (divergence: a real eigenvalue; the tracked
/// pair does not change sign; an evaluation failed).
pub fn locate_hopf(
    problem: &Problem,
    a: &EquilibriumPoint,
    b: &EquilibriumPoint,
) -> Result<(Hopf, Analysis), String> {
    let (sa, sb) = match (a.stable(), b.stable()) {
        (Some(x), Some(y)) if x != y => (x, y),
        _ => return Err("no change of stability".into()),
    };
    let unstable = if sa { b } else { a };
    let un = unstable.analysis.as_ref().map_err(|e| e.clone())?;
    if un.mechanism == Some(stability::Mechanism::Divergence) {
        return Err(
            "stability changes without an oscillating critical mode (divergence)".into(),
        );
    }
    let _ = sb;
    let (root, lin) = onset::locate(|p| linearisation_at(problem, p), a.param, b.param)?;
    let at = equilibrium_at(problem, root.param).analysis?;
    let mut h = Hopf {
        param: root.param,
        param_tolerance: root.bound,
        param_bracket: root.bracket,
        kind: root.kind,
        frequency_hz: root.frequency_hz,
        unstable_for: root.unstable_for,
        mechanism: un.mechanism.map(|m| format!("{m}")),
        first_lyapunov: None,
        first_lyapunov_error: None,
        criticality: "undetermined".into(),
        branch_criticality: "undetermined".into(),
        criticality_agrees: None,
        lyapunov_note: None,
    };
    match root.kind {
        OnsetKind::Coupling => {
            h.criticality = "not defined (undamped coupling)".into();
            h.lyapunov_note = Some(
                "an undamped coupling is a double eigenvalue (a Krein collision), not a simple \
                 crossing: the first Lyapunov coefficient is not defined there"
                    .into(),
            );
        }
        OnsetKind::Crossing => match problem
            .model(root.param)
            .and_then(|m| hopf::lyapunov_at(&m, &lin, root.frequency_hz))
        {
            Ok(l) => {
                h.first_lyapunov = Some(l.value);
                h.first_lyapunov_error = Some(l.error);
                h.criticality = l.criticality().into();
            }
            Err(e) => h.lyapunov_note = Some(e),
        },
    }
    Ok((h, at))
}

/// A whole diagram.
#[derive(Clone, Debug)]
pub struct Diagram {
    pub equilibria: Vec<EquilibriumPoint>,
    pub hopf: Vec<Hopf>,
    /// One branch per Hopf point, in the same order.
    pub cycles: Vec<CycleBranch>,
    /// Where stability changed without a Hopf point (a real eigenvalue, or an equilibrium
    /// lost between the grid points), as (from, to, why).
    pub other_changes: Vec<(f64, f64, String)>,
}

/// The diagram of `problem` on a pool of `jobs` threads (the result does not depend on it).
pub fn diagram(problem: &Problem, jobs: usize) -> Result<Diagram, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        let mut grid = problem.values.clone();
        grid.sort_by(f64::total_cmp);
        let equilibria: Vec<EquilibriumPoint> = grid
            .par_iter()
            .map(|&p| equilibrium_at(problem, p))
            .collect();
        let pairs: Vec<usize> = (1..equilibria.len())
            .filter(
                |&i| match (equilibria[i - 1].stable(), equilibria[i].stable()) {
                    (Some(a), Some(b)) => a != b,
                    _ => false,
                },
            )
            .collect();
        let located: Vec<(usize, Result<(Hopf, Analysis), String>)> = pairs
            .par_iter()
            .map(|&i| (i, locate_hopf(problem, &equilibria[i - 1], &equilibria[i])))
            .collect();
        let mut hopf = Vec::new();
        let mut starts = Vec::new();
        let mut other_changes = Vec::new();
        for (i, h) in located {
            match h {
                Ok((h, an)) => {
                    starts.push(an);
                    hopf.push(h);
                }
                Err(why) => other_changes.push((equilibria[i - 1].param, equilibria[i].param, why)),
            }
        }
        for i in 1..equilibria.len() {
            if equilibria[i - 1].analysis.is_ok() != equilibria[i].analysis.is_ok() {
                let why = equilibria[i - 1]
                    .analysis
                    .as_ref()
                    .err()
                    .or(equilibria[i].analysis.as_ref().err())
                    .cloned()
                    .unwrap_or_default();
                other_changes.push((
                    equilibria[i - 1].param,
                    equilibria[i].param,
                    format!("the equilibrium is lost: {why}"),
                ));
            }
        }
        let mut cycles: Vec<CycleBranch> = hopf
            .par_iter()
            .zip(starts.par_iter())
            .map(|(h, an)| continuation::from_hopf(problem, h, an))
            .collect();
        for (h, c) in hopf.iter_mut().zip(&mut cycles) {
            h.branch_criticality = c.criticality(h).to_string();
            let det = |s: &str| s == "subcritical" || s == "supercritical";
            if det(&h.criticality) && det(&h.branch_criticality) {
                h.criticality_agrees = Some(h.criticality == h.branch_criticality);
            } else if h.criticality == "undetermined" {
                // No resolved coefficient: the branch's direction is the only evidence.
                h.criticality = h.branch_criticality.clone();
            }
        }
        Ok(Diagram {
            equilibria,
            hopf,
            cycles,
            other_changes,
        })
    })
}

/// The full state (6 per body, at rest) of an analysis' equilibrium.
pub fn equilibrium_state(model: &Model, an: &Analysis) -> Vec<f64> {
    let mut y = model.reference_state();
    for (&(b, k), v) in stability::free_coords(model).iter().zip(&an.equilibrium) {
        y[BODY_DOF * b + k] = *v;
    }
    y
}
