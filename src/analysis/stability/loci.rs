//! Eigenvalue loci over the friction coefficient: the modes at each mu, where the
//! equilibrium turns unstable (the critical mu) and where it is lost (a fold).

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
    /// Critical mu, refined by bisection between the last stable and first unstable grid
    /// points (to `mu_tolerance`).
    pub critical_mu: f64,
    pub mu_tolerance: f64,
    pub mechanism: Option<Mechanism>,
    /// Frequency at which the modes merge (of the unstable mode just past the onset), Hz.
    pub frequency_hz: f64,
    /// The two modes (frequencies at the last stable grid mu, Hz) nearest the merge
    /// frequency: the pair that couples.
    pub merging_modes_hz: Option<[f64; 2]>,
}

/// Eigenvalue loci over mu (Coulomb friction of coefficient mu replacing the model's law).
#[derive(Clone, Debug, Serialize)]
pub struct Loci {
    pub points: Vec<LocusPoint>,
    /// None when no grid point is unstable (or the first one already is: then `unstable_from_start`).
    pub onset: Option<Onset>,
    pub unstable_from_start: bool,
    /// Where the static equilibrium with friction stops existing as mu grows (a fold: the
    /// lowest mode softens to zero frequency, a divergence instability), if it does.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub equilibrium_lost: Option<EquilibriumLost>,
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

/// Eigenvalue loci of `model` at each mu of `mus` (increasing), and the critical mu.
pub fn loci(model: &Model, mus: &[f64]) -> Loci {
    let runs: Vec<Result<Analysis, StabilityError>> =
        mus.iter().map(|&mu| analyse(model, coulomb(mu))).collect();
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
    let mut onset = None;
    let mut unstable_from_start = false;
    let first = runs.iter().position(|r| matches!(r, Ok(a) if a.unstable));
    if let Some(i) = first {
        let prev = (0..i)
            .rev()
            .find(|&k| matches!(&runs[k], Ok(a) if !a.unstable));
        match prev {
            None => unstable_from_start = true,
            Some(k) => {
                let (mut lo, mut hi) = (mus[k], mus[i]);
                let tol = 1e-9 * hi.abs().max(1e-3);
                let mut hi_an = runs[i].as_ref().unwrap().clone();
                while hi - lo > tol {
                    let mid = 0.5 * (lo + hi);
                    match analyse(model, coulomb(mid)) {
                        Ok(a) if a.unstable => {
                            hi = mid;
                            hi_an = a;
                        }
                        Ok(_) => lo = mid,
                        Err(_) => break,
                    }
                }
                let f = hi_an.unstable_frequency_hz.unwrap_or(0.0);
                let stable = runs[k].as_ref().unwrap();
                let mut near: Vec<f64> = stable
                    .modes
                    .iter()
                    .map(|m| m.frequency_hz)
                    .filter(|&x| x > 0.0)
                    .collect();
                near.sort_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()));
                let merging = (near.len() >= 2).then(|| {
                    let (a, b) = (near[0].min(near[1]), near[0].max(near[1]));
                    [a, b]
                });
                onset = Some(Onset {
                    critical_mu: 0.5 * (lo + hi),
                    mu_tolerance: hi - lo,
                    mechanism: hi_an.mechanism,
                    frequency_hz: f,
                    merging_modes_hz: merging,
                });
            }
        }
    }
    let mut equilibrium_lost = None;
    if let Some(f) = runs.iter().position(|r| r.is_err()) {
        if let Some(k) = (0..f).rev().find(|&k| runs[k].is_ok()) {
            let (mut lo, mut hi) = (mus[k], mus[f]);
            let mut lo_an = runs[k].as_ref().unwrap().clone();
            let tol = 1e-7 * hi.abs().max(1e-3);
            while hi - lo > tol {
                let mid = 0.5 * (lo + hi);
                match analyse(model, coulomb(mid)) {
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
    Loci {
        points,
        onset,
        unstable_from_start,
        equilibrium_lost,
    }
}
