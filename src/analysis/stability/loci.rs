//! Eigenvalue loci over the friction coefficient: the modes at each mu, where the
//! equilibrium turns unstable (the critical mu) and where it is lost (a fold).

use super::onset::OnsetKind;
use super::*;

/// One point of a mu sweep.
#[derive(Clone, Debug, Serialize)]
pub struct LocusPoint {
    pub mu: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modes: Option<Vec<Mode>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_growth_rate: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unstable: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Where the first mode goes unstable as mu grows.
#[derive(Clone, Debug, Serialize)]
pub struct Onset {
    /// Critical mu: the root of the critical pair's growth rate, or of an undamped pair's
    /// discriminant ([`super::onset`]), bracketed on the grid or between grid points.
    pub critical_mu: f64,
    /// Bound on |critical_mu - the true onset| (bracket plus the eigenvalue error's effect).
    pub mu_tolerance: f64,
    /// `crossing` or `coupling` (see [`OnsetKind`]).
    pub kind: OnsetKind,
    pub mechanism: Option<Mechanism>,
    /// Frequency of the critical pair at the onset, Hz.
    pub frequency_hz: f64,
    /// The two modes (frequencies at the stable end of the bracket, Hz) nearest the merge
    /// frequency: the pair that couples.
    pub merging_modes_hz: Option<[f64; 2]>,
    /// Whether the grid stepped over it (both neighbouring grid values on the same side:
    /// found by refining between them).
    pub between_grid_points: bool,
}

/// A change of stability over mu, in increasing mu.
#[derive(Clone, Debug, Serialize)]
pub struct Change {
    pub mu: f64,
    pub mu_tolerance: f64,
    pub kind: OnsetKind,
    /// `unstable` (the equilibrium loses stability as mu grows) or `stable` (regains it).
    pub becomes: &'static str,
    pub frequency_hz: f64,
    pub between_grid_points: bool,
}

/// Eigenvalue loci over mu (Coulomb friction of coefficient mu replacing the model's law).
#[derive(Clone, Debug, Serialize)]
pub struct Loci {
    pub points: Vec<LocusPoint>,
    /// The first change to unstable (None when there is none; see also `unstable_from_start`).
    pub onset: Option<Onset>,
    /// Whether the first mu with an equilibrium is already unstable.
    pub unstable_from_start: bool,
    /// Every change of stability found, in increasing mu (onsets and restabilisations).
    pub changes: Vec<Change>,
    /// Intervals between grid values where the refinement could not rule out a coupling
    /// (the modes kept approaching down to its smallest interval or budget), or where a
    /// change was bracketed but not located (with the reason).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unresolved: Vec<Unresolved>,
    /// Where the static equilibrium with friction stops existing as mu grows (a fold: the
    /// lowest mode softens to zero frequency, a divergence instability), if it does.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub equilibrium_lost: Option<EquilibriumLost>,
}

/// An interval of mu the analysis could not resolve.
#[derive(Clone, Debug, Serialize)]
pub struct Unresolved {
    pub from_mu: f64,
    pub to_mu: f64,
    pub why: String,
}

/// The end of the equilibrium branch, refined by bisection.
#[derive(Clone, Debug, Serialize)]
pub struct EquilibriumLost {
    /// Largest mu found with an equilibrium, and smallest without (bisection bracket).
    pub last_mu_with: f64,
    pub first_mu_without: f64,
    /// Lowest modal frequency at `last_mu_with`, Hz (tends to 0 at a fold).
    pub lowest_frequency_hz: f64,
    pub growth_rate_there: f64,
}

fn coulomb(mu: f64) -> Friction {
    Friction::Coulomb { mu }
}

/// Smallest refinement interval between grid values, relative to max(mu, 1e-3).
const MIN_WIDTH: f64 = 1e-9;
/// Evaluations allowed for the refinement of one grid interval.
const REFINE_BUDGET: usize = 400;

/// What the refinement compares: the distinct modal frequencies (a coupled pair counts
/// once) and the largest growth rate.
fn features(a: &Analysis) -> (Vec<f64>, f64) {
    let mut f: Vec<f64> = a
        .modes
        .iter()
        .map(|m| m.frequency_hz)
        .filter(|&x| x > 0.0)
        .collect();
    f.sort_by(f64::total_cmp);
    f.dedup_by(|x, y| (*x - *y).abs() <= 1e-9 * x.abs().max(y.abs()));
    (f, a.max_growth_rate)
}

/// Whether the midpoint `m` of [a, b] is what a straight line between them predicts,
/// closely enough that no gap between neighbouring frequencies and no growth rate can reach
/// zero in between: each deviates from the line by less than a quarter of its distance
/// from zero.
fn resolved(a: &Analysis, m: &Analysis, b: &Analysis) -> bool {
    let (fa, ga) = features(a);
    let (fm, gm) = features(m);
    let (fb, gb) = features(b);
    if fa.len() != fm.len() || fm.len() != fb.len() {
        return false;
    }
    let gaps = |f: &[f64]| f.windows(2).map(|w| w[1] - w[0]).collect::<Vec<_>>();
    let (da, dm, db) = (gaps(&fa), gaps(&fm), gaps(&fb));
    let near = |x: f64, y: f64, z: f64| {
        (y - 0.5 * (x + z)).abs() <= 0.25 * x.abs().min(y.abs()).min(z.abs())
    };
    let thr = a.growth_threshold.max(m.growth_threshold).max(b.growth_threshold);
    let growth_ok = (ga.abs() <= thr && gm.abs() <= thr && gb.abs() <= thr) || near(ga, gm, gb);
    growth_ok && (0..dm.len()).all(|k| near(da[k], dm[k], db[k]))
}

/// Brackets of stability changes in [p0, p1], refining where the modes approach.
#[allow(clippy::too_many_arguments)]
fn refine(
    model: &Model,
    p0: f64,
    a0: &Analysis,
    p1: f64,
    a1: &Analysis,
    span: f64,
    budget: &mut usize,
    inside: bool,
    out: &mut Vec<(f64, f64, bool)>,
    unresolved: &mut Vec<Unresolved>,
) {
    let mid = 0.5 * (p0 + p1);
    let differ = a0.unstable != a1.unstable;
    // A change between the ends is bracketed once the interval is small against the grid
    // step (`span`); until then both halves are searched, so two changes are not one.
    if differ && (p1 - p0 <= span / 64.0 || *budget == 0) {
        out.push((p0, p1, inside));
        return;
    }
    if p1 - p0 <= MIN_WIDTH * mid.abs().max(1e-3) || *budget == 0 {
        unresolved.push(Unresolved {
            from_mu: p0,
            to_mu: p1,
            why: "the modes keep approaching down to the smallest refinement interval or budget"
                .into(),
        });
        return;
    }
    *budget -= 1;
    let Ok(am) = analyse_with(model, coulomb(mid)) else {
        unresolved.push(Unresolved {
            from_mu: p0,
            to_mu: p1,
            why: format!("no equilibrium at mu = {mid} inside the interval"),
        });
        return;
    };
    if !differ && am.unstable == a0.unstable && resolved(a0, &am, a1) {
        return;
    }
    // Sub-brackets of an interval whose ends already differ were seen by the grid.
    let hidden = inside || !differ;
    refine(model, p0, a0, mid, &am, span, budget, hidden, out, unresolved);
    refine(model, mid, &am, p1, a1, span, budget, hidden, out, unresolved);
}

/// Eigenvalue loci of `model` at each mu of `mus` (increasing), and the critical mu.
pub fn loci(model: &Model, mus: &[f64]) -> Loci {
    let runs: Vec<Result<Analysis, StabilityError>> =
        mus.iter().map(|&mu| analyse_with(model, coulomb(mu))).collect();
    let points = mus
        .iter()
        .zip(&runs)
        .map(|(&mu, r)| match r {
            Ok(a) => LocusPoint {
                mu,
                modes: Some(a.modes.clone()),
                max_growth_rate: Some(a.max_growth_rate),
                unstable: Some(a.unstable),
                error: None,
            },
            Err(e) => LocusPoint {
                mu,
                modes: None,
                max_growth_rate: None,
                unstable: None,
                error: Some(e.to_string()),
            },
        })
        .collect();
    let mut equilibrium_lost = None;
    if let Some(f) = runs.iter().position(|r| r.is_err()) {
        if let Some(k) = (0..f).rev().find(|&k| runs[k].is_ok()) {
            let (mut lo, mut hi) = (mus[k], mus[f]);
            let mut lo_an = runs[k].as_ref().unwrap().clone();
            let tol = 1e-7 * hi.abs().max(1e-3);
            while hi - lo > tol {
                let mid = 0.5 * (lo + hi);
                match analyse_with(model, coulomb(mid)) {
                    Ok(a) => {
                        lo = mid;
                        lo_an = a;
                    }
                    Err(_) => hi = mid,
                }
            }
            equilibrium_lost = Some(EquilibriumLost {
                last_mu_with: lo,
                first_mu_without: hi,
                lowest_frequency_hz: lo_an.modes.first().map_or(f64::NAN, |m| m.frequency_hz),
                growth_rate_there: lo_an.max_growth_rate,
            });
        }
    }
    // The grid values with an equilibrium, and the end of the branch where it is lost.
    let mut valid: Vec<(f64, Analysis, bool)> = mus
        .iter()
        .zip(&runs)
        .filter_map(|(&mu, r)| r.as_ref().ok().map(|a| (mu, a.clone(), true)))
        .collect();
    if let Some(e) = &equilibrium_lost {
        if let Ok(a) = analyse_with(model, coulomb(e.last_mu_with)) {
            valid.push((e.last_mu_with, a, false));
            valid.sort_by(|x, y| x.0.total_cmp(&y.0));
        }
    }
    let mut brackets = Vec::new();
    let mut unresolved = Vec::new();
    for w in valid.windows(2) {
        let ((p0, a0, _), (p1, a1, _)) = (&w[0], &w[1]);
        // Skip intervals across grid values without an equilibrium (the branch is broken).
        let broken = mus
            .iter()
            .zip(&runs)
            .any(|(&m, r)| m > *p0 && m < *p1 && r.is_err());
        if broken {
            continue;
        }
        let mut budget = REFINE_BUDGET;
        let span = p1 - p0;
        refine(model, *p0, a0, *p1, a1, span, &mut budget, false, &mut brackets, &mut unresolved);
    }
    let mut changes = Vec::new();
    let mut onset = None;
    for &(lo, hi, inside) in &brackets {
        let located = super::onset::locate(
            |mu| {
                linearise(model, coulomb(mu))
                    .map_err(|e| e.to_string())
            },
            lo,
            hi,
        );
        let (root, _) = match located {
            Ok(r) => r,
            Err(why) => {
                unresolved.push(Unresolved {
                    from_mu: lo,
                    to_mu: hi,
                    why,
                });
                continue;
            }
        };
        let becomes = if root.unstable_for == "increasing" {
            "unstable"
        } else {
            "stable"
        };
        changes.push(Change {
            mu: root.param,
            mu_tolerance: root.bound,
            kind: root.kind,
            becomes,
            frequency_hz: root.frequency_hz,
            between_grid_points: inside,
        });
        if onset.is_none() && becomes == "unstable" {
            let stable = analyse_with(model, coulomb(lo)).ok();
            let un = analyse_with(model, coulomb(hi)).ok();
            let f = root.frequency_hz;
            let merging = stable.and_then(|st| {
                let mut near: Vec<f64> = st
                    .modes
                    .iter()
                    .map(|m| m.frequency_hz)
                    .filter(|&x| x > 0.0)
                    .collect();
                near.sort_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()));
                (near.len() >= 2).then(|| [near[0].min(near[1]), near[0].max(near[1])])
            });
            onset = Some(Onset {
                critical_mu: root.param,
                mu_tolerance: root.bound,
                kind: root.kind,
                mechanism: un.and_then(|a| a.mechanism),
                frequency_hz: f,
                merging_modes_hz: merging,
                between_grid_points: inside,
            });
        }
    }
    let unstable_from_start = valid.first().is_some_and(|v| v.1.unstable);
    Loci {
        points,
        onset,
        unstable_from_start,
        changes,
        unresolved,
        equilibrium_lost,
    }
}
