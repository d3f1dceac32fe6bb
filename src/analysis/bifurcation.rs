//! Bifurcation diagrams over one numeric scene key: the static equilibrium followed over
//! the parameter grid with its stability (complex eigenvalues, [`super::stability`]), Hopf
//! points located by bisection on the stability of the equilibrium, and the limit-cycle
//! branch born at each Hopf point continued by pseudo-arclength ([`continuation`]) with its
//! Floquet stability.
//!
//! The parameter is any numeric scene key, set by re-parsing the scene with
//! [`Scene::parse_with`] (the sweep's overrides), so every point is the scene a run with
//! `--set KEY=VALUE` would see.

pub mod continuation;

pub use continuation::{CycleBranch, CyclePoint, Fold};

use super::stability::{self, Analysis};
use crate::model::{Model, BODY_DOF};
use crate::scene::{Scene, SceneError};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// Bisection tolerance of a Hopf point: this times max(1, |param|).
pub const HOPF_TOLERANCE: f64 = 1e-9;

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
        .and_then(|m| stability::analyse(&m, m.friction).map_err(|e| e.to_string()));
    EquilibriumPoint { param: p, analysis }
}

/// A Hopf point of the equilibrium branch.
#[derive(Clone, Debug, Serialize)]
pub struct Hopf {
    pub param: f64,
    /// Width of the final bisection bracket.
    pub param_tolerance: f64,
    pub frequency_hz: f64,
    /// The side where the equilibrium is unstable: `increasing` or `decreasing` param.
    pub unstable_for: &'static str,
    /// `mode coupling`, `negative damping`, ... as the eigenvalue analysis names it.
    pub mechanism: Option<String>,
    /// `supercritical` (the cycle is born stable, on the unstable side), `subcritical`
    /// (born unstable, on the stable side), or `undetermined` (no cycle branch left it).
    pub criticality: String,
}

/// Where stability changes between two grid points and how: a Hopf point, located by
/// bisection to [`HOPF_TOLERANCE`]; `None` when the change is not oscillatory (a real
/// eigenvalue: divergence) or the bisection loses the equilibrium.
pub fn locate_hopf(
    problem: &Problem,
    a: &EquilibriumPoint,
    b: &EquilibriumPoint,
) -> Option<(Hopf, Analysis)> {
    let (sa, sb) = (a.stable()?, b.stable()?);
    if sa == sb {
        return None;
    }
    // lo: stable end, hi: unstable end.
    let (mut lo, mut hi) = if sa {
        (a.param, b.param)
    } else {
        (b.param, a.param)
    };
    let mut hi_an = if sa { b } else { a }.analysis.clone().ok()?;
    let tol = HOPF_TOLERANCE * lo.abs().max(hi.abs()).max(1.0);
    while (hi - lo).abs() > tol {
        let mid = 0.5 * (lo + hi);
        match equilibrium_at(problem, mid).analysis {
            Ok(an) if an.unstable => {
                hi = mid;
                hi_an = an;
            }
            Ok(_) => lo = mid,
            Err(_) => return None,
        }
    }
    let f = hi_an.unstable_frequency_hz?;
    if !(f > 0.0) {
        return None;
    }
    let hopf = Hopf {
        param: 0.5 * (lo + hi),
        param_tolerance: (hi - lo).abs(),
        frequency_hz: f,
        unstable_for: if hi > lo { "increasing" } else { "decreasing" },
        mechanism: hi_an.mechanism.map(|m| format!("{m}")),
        criticality: "undetermined".into(),
    };
    Some((hopf, hi_an))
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
        let located: Vec<(usize, Option<(Hopf, Analysis)>)> = pairs
            .par_iter()
            .map(|&i| (i, locate_hopf(problem, &equilibria[i - 1], &equilibria[i])))
            .collect();
        let mut hopf = Vec::new();
        let mut starts = Vec::new();
        let mut other_changes = Vec::new();
        for (i, h) in located {
            match h {
                Some((h, an)) => {
                    starts.push(an);
                    hopf.push(h);
                }
                None => other_changes.push((
                    equilibria[i - 1].param,
                    equilibria[i].param,
                    "stability changes without an oscillating critical mode (divergence)".into(),
                )),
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
            h.criticality = c.criticality(h).to_string();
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
