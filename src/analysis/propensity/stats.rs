//! The statistics of a propensity study, from its draws alone (so a merge of shards, which
//! reads the draws back, computes the same numbers): the probability of instability with a
//! Wilson score interval, what was left out of it, per-mode statistics and each parameter's
//! point-biserial correlation with instability.

use super::{Draw, Outcome};
use crate::analysis::stability::Verdict;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The 0.975 quantile of the standard normal distribution (two-sided 95 %).
const Z95: f64 = 1.959963984540054;

/// Wilson score interval (95 %) of a binomial proportion `k` of `n` (`[0, 1]` when n = 0).
pub fn wilson(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    // The exact ends at k = 0 and k = n (the formula gives them up to rounding).
    let lo = if k == 0.0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if k == n { 1.0 } else { (centre + half).min(1.0) };
    [lo, hi]
}

/// Mean, standard deviation (n - 1), min and max of a sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    pub max: f64,
}

/// [`Summary`] of `x` in the order given (None when empty).
pub fn summary(x: &[f64]) -> Option<Summary> {
    if x.is_empty() {
        return None;
    }
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let ss = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
    Some(Summary {
        n,
        mean,
        sd: if n > 1 { (ss / (n - 1) as f64).sqrt() } else { 0.0 },
        min: x.iter().copied().fold(f64::INFINITY, f64::min),
        max: x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    })
}

/// Pearson's correlation of `x` and `y` (None when either is constant or n < 2): with y
/// a 0/1 indicator, the point-biserial correlation.
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len();
    if n < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    (sxx > 0.0 && syy > 0.0).then(|| (sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// One mode's statistics over the draws whose spectrum has the model's full set of
/// oscillatory modes (modes numbered by frequency, as in stability.json).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeStats {
    /// 1-based, in increasing frequency.
    pub mode: usize,
    /// Draws counted (those with all modes oscillatory).
    pub draws: usize,
    /// Draws in which this mode's growth rate exceeds its error bound.
    pub unstable: usize,
    /// unstable / draws.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_unstable: Option<f64>,
    pub p_unstable_ci95: [f64; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<Summary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub growth_rate: Option<Summary>,
}

/// One parameter's association with instability.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Correlation {
    pub key: String,
    /// Point-biserial correlation of the key's value with the 0/1 unstable indicator over
    /// the resolved draws (null when the key or the outcome does not vary).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_biserial: Option<f64>,
    /// The key's values in the unstable and in the other resolved draws.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unstable: Option<Summary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_unstable: Option<Summary>,
}

/// Everything propensity.json reports about the draws.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// How p is defined and its interval computed (stated in the file itself).
    pub definition: String,
    pub draws: usize,
    /// Draws with a linear verdict (stable + neutral + unstable): p's denominator.
    pub resolved: usize,
    pub unstable: usize,
    pub stable: usize,
    pub neutral: usize,
    /// Verdict unresolved (a growth rate within its error bound of zero, merging modes).
    pub unresolved: usize,
    /// No static equilibrium with friction at the drawn values.
    pub no_equilibrium: usize,
    /// The scene rejected the drawn values (e.g. a negative stiffness from a normal).
    pub invalid: usize,
    /// The eigenvalue analysis failed otherwise (zero slip, no Schur convergence).
    pub failed: usize,
    /// unstable / resolved (null when nothing resolved).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_unstable: Option<f64>,
    /// Wilson score 95 % interval of p_unstable.
    pub p_unstable_ci95: [f64; 2],
    /// [unstable, unstable + left out] / draws: p over all draws if every left-out draw
    /// were stable, and if every one were unstable.
    pub p_unstable_if_left_out: [f64; 2],
    /// Unstable draws by mechanism.
    pub mechanisms: BTreeMap<String, usize>,
    /// Largest growth rate (1/s) over the draws with a spectrum.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_growth_rate: Option<Summary>,
    /// Frequency (Hz) of the fastest-growing mode over the unstable draws.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unstable_frequency_hz: Option<Summary>,
    pub modes: Vec<ModeStats>,
    pub correlations: Vec<Correlation>,
}

/// The definition written into every propensity.json.
pub const DEFINITION: &str = "p_unstable = unstable / resolved, resolved = stable + neutral + \
     unstable (verdicts of the eigenvalue analysis within its error bounds); unresolved, \
     no_equilibrium, invalid and failed draws are left out of p and counted separately; \
     p_unstable_ci95 is the Wilson score interval; correlations are point-biserial over the \
     resolved draws";

/// The statistics of `draws` (in index order) of parameters `keys`, `n_modes` modes each.
pub fn results(draws: &[Draw], keys: &[String], n_modes: usize) -> Results {
    let count = |f: &dyn Fn(&Outcome) -> bool| draws.iter().filter(|d| f(&d.outcome)).count();
    let verdict = |v: Verdict| count(&|o| *o == Outcome::Verdict(v));
    let unstable = verdict(Verdict::Unstable);
    let stable = verdict(Verdict::Stable);
    let neutral = verdict(Verdict::Neutral);
    let resolved = unstable + stable + neutral;
    let mut mechanisms = BTreeMap::new();
    for d in draws.iter().filter(|d| d.is_unstable()) {
        let m = d.mechanism.clone().unwrap_or_else(|| "unknown".into());
        *mechanisms.entry(m).or_insert(0) += 1;
    }
    let growth: Vec<f64> = draws.iter().filter_map(|d| d.max_growth_rate).collect();
    let freq: Vec<f64> = draws
        .iter()
        .filter(|d| d.is_unstable())
        .filter_map(|d| d.frequency_hz)
        .collect();
    let modes = (0..n_modes)
        .map(|k| {
            let with: Vec<&Draw> = draws.iter().filter(|d| d.modes.len() == n_modes).collect();
            let u = with
                .iter()
                .filter(|d| {
                    let m = &d.modes[k];
                    m.growth_bound.is_some_and(|b| m.growth_rate > b)
                })
                .count();
            let f: Vec<f64> = with.iter().map(|d| d.modes[k].frequency_hz).collect();
            let g: Vec<f64> = with.iter().map(|d| d.modes[k].growth_rate).collect();
            ModeStats {
                mode: k + 1,
                draws: with.len(),
                unstable: u,
                p_unstable: (!with.is_empty()).then(|| u as f64 / with.len() as f64),
                p_unstable_ci95: wilson(u, with.len()),
                frequency_hz: summary(&f),
                growth_rate: summary(&g),
            }
        })
        .collect();
    let res: Vec<&Draw> = draws.iter().filter(|d| d.is_resolved()).collect();
    let ind: Vec<f64> = res.iter().map(|d| f64::from(u8::from(d.is_unstable()))).collect();
    let correlations = keys
        .iter()
        .enumerate()
        .map(|(j, key)| {
            let x: Vec<f64> = res.iter().map(|d| d.values[j]).collect();
            let part = |u: bool| -> Vec<f64> {
                res.iter()
                    .filter(|d| d.is_unstable() == u)
                    .map(|d| d.values[j])
                    .collect()
            };
            Correlation {
                key: key.clone(),
                point_biserial: pearson(&x, &ind),
                unstable: summary(&part(true)),
                not_unstable: summary(&part(false)),
            }
        })
        .collect();
    let n = draws.len();
    let left_out = n - resolved;
    Results {
        definition: DEFINITION.into(),
        draws: n,
        resolved,
        unstable,
        stable,
        neutral,
        unresolved: verdict(Verdict::Unresolved),
        no_equilibrium: count(&|o| *o == Outcome::NoEquilibrium),
        invalid: count(&|o| *o == Outcome::Invalid),
        failed: count(&|o| *o == Outcome::Failed),
        p_unstable: (resolved > 0).then(|| unstable as f64 / resolved as f64),
        p_unstable_ci95: wilson(unstable, resolved),
        p_unstable_if_left_out: if n == 0 {
            [0.0, 1.0]
        } else {
            [unstable as f64 / n as f64, (unstable + left_out) as f64 / n as f64]
        },
        mechanisms,
        max_growth_rate: summary(&growth),
        unstable_frequency_hz: summary(&freq),
        modes,
        correlations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wilson's interval against values computed by hand from its formula (and the
    /// textbook example 0 of 10: [0, 0.2775]).
    #[test]
    fn wilson_interval() {
        let [lo, hi] = wilson(0, 10);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.277_532).abs() < 1e-6, "{hi}");
        let [lo, hi] = wilson(50, 100);
        assert!((lo - 0.403_831).abs() < 1e-6 && (hi - 0.596_169).abs() < 1e-6, "{lo} {hi}");
        assert_eq!(wilson(3, 0), [0.0, 1.0]);
    }

    #[test]
    fn point_biserial_is_pearson_with_an_indicator() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert!((pearson(&x, &[0.0, 0.0, 1.0, 1.0]).unwrap() - 0.894_427_190_999_916).abs() < 1e-12);
        assert_eq!(pearson(&x, &[1.0; 4]), None);
    }
}
