//! Floquet multipliers of a periodic orbit: the eigenvalues of its monodromy matrix. One of
//! them is 1 exactly (the direction along the orbit, the "trivial" multiplier); the orbit is
//! stable when every other multiplier lies inside the unit circle.

use crate::analysis::stability::eigenvalues_general;
use nalgebra::{Complex, DMatrix};

/// The multipliers of an orbit and what they say.
#[derive(Clone, Debug, PartialEq)]
pub struct Floquet {
    /// All eigenvalues of the monodromy, sorted by decreasing modulus.
    pub multipliers: Vec<Complex<f64>>,
    /// Index in `multipliers` of the trivial one (the nearest to 1).
    pub trivial: usize,
    /// |trivial - 1|: an accuracy check of the orbit and its monodromy.
    pub trivial_error: f64,
    /// Largest modulus among the others (0 for a 1-dimensional flow).
    pub max_nontrivial: f64,
    /// The verdict is [`Verdict::Stable`]: every non-trivial multiplier inside the unit
    /// circle by more than `tolerance` (a multiplier of 1 + 5e-9 at a tolerance of 1e-6 is
    /// not "stable").
    pub stable: bool,
    /// The largest non-trivial modulus is 1 to within `tolerance`: an orbit of a
    /// conservative-like system, neither attracting nor repelling at this accuracy.
    pub neutral: bool,
    /// The one verdict of the orbit at the accuracy `tolerance` ([`Verdict`]).
    pub verdict: Verdict,
    /// The error bound of the moduli: NEUTRAL_FACTOR x the trivial multiplier's error, at
    /// least the monodromy's own error bound (1e-6 for central differences of whole runs).
    pub tolerance: f64,
}

/// What the multipliers say, at their error bound `tol`: exactly one of these.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Every nontrivial modulus below 1 - tol: perturbations die out.
    Stable,
    /// Some nontrivial modulus above 1 + tol: perturbations grow.
    Unstable,
    /// None above 1 + tol, and those within tol of the unit circle are complex pairs
    /// (undamped modes riding on the orbit, e.g. the belt's vertical contact mode).
    Neutral,
    /// None above 1 + tol, and a real multiplier within tol of +1 or -1 besides the trivial
    /// one: the accuracy cannot tell attracting from repelling (near a fold, a flip, or a
    /// Hopf point of the equilibrium).
    Unresolved,
}

impl Verdict {
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Stable => "stable",
            Verdict::Unstable => "unstable",
            Verdict::Neutral => "neutral",
            Verdict::Unresolved => "unresolved",
        }
    }
}

/// See [`Floquet::neutral`].
pub const NEUTRAL_FACTOR: f64 = 10.0;

/// The accuracy of a monodromy by central differences of whole runs (step 1e-5 of the
/// scale): the least tolerance [`floquet`] gives its moduli.
pub const DIFFERENCES_FLOOR: f64 = 1e-6;

/// The Floquet multipliers of a monodromy `m` by central differences of whole runs
/// ([`DIFFERENCES_FLOOR`]); the error says why the eigenvalues failed.
pub fn floquet(m: &DMatrix<f64>) -> Result<Floquet, String> {
    floquet_bounded(m, DIFFERENCES_FLOOR)
}

/// [`floquet`] with a known error bound `floor` of the moduli (for a variational
/// monodromy: [`super::ModelFlow::moduli_error`]); the tolerance is the larger of it and
/// NEUTRAL_FACTOR x |trivial - 1|.
pub fn floquet_bounded(m: &DMatrix<f64>, floor: f64) -> Result<Floquet, String> {
    let mut mu = eigenvalues_general(m).map_err(|e| e.to_string())?;
    mu.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.re.total_cmp(&a.re)));
    let one = Complex::new(1.0, 0.0);
    let trivial = (0..mu.len())
        .min_by(|&a, &b| (mu[a] - one).norm().total_cmp(&(mu[b] - one).norm()))
        .ok_or("an empty monodromy")?;
    let max_nontrivial = (0..mu.len())
        .filter(|&i| i != trivial)
        .map(|i| mu[i].norm())
        .fold(0.0, f64::max);
    let trivial_error = (mu[trivial] - one).norm();
    let tolerance = (NEUTRAL_FACTOR * trivial_error).max(floor);
    let neutral = (max_nontrivial - 1.0).abs() <= tolerance;
    let others = || (0..mu.len()).filter(|&i| i != trivial).map(|i| mu[i]);
    let verdict = if max_nontrivial > 1.0 + tolerance {
        Verdict::Unstable
    } else if others().any(|z| (z.norm() - 1.0).abs() <= tolerance && z.im.abs() <= tolerance) {
        Verdict::Unresolved
    } else if max_nontrivial >= 1.0 - tolerance {
        Verdict::Neutral
    } else {
        Verdict::Stable
    };
    Ok(Floquet {
        verdict,
        tolerance,
        neutral,
        trivial_error,
        trivial,
        max_nontrivial,
        stable: verdict == Verdict::Stable,
        multipliers: mu,
    })
}
