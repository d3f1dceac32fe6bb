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
    /// Every non-trivial multiplier strictly inside the unit circle.
    pub stable: bool,
    /// The largest non-trivial modulus is 1 to within the accuracy of the monodromy
    /// (NEUTRAL_FACTOR x the trivial multiplier's error, at least 1e-6): an orbit of a
    /// conservative-like system, neither attracting nor repelling at this accuracy.
    pub neutral: bool,
}

/// See [`Floquet::neutral`].
pub const NEUTRAL_FACTOR: f64 = 10.0;

/// The Floquet multipliers of the monodromy `m`; the error says why the eigenvalues failed.
pub fn floquet(m: &DMatrix<f64>) -> Result<Floquet, String> {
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
    let neutral = (max_nontrivial - 1.0).abs() <= (NEUTRAL_FACTOR * trivial_error).max(1e-6);
    Ok(Floquet {
        neutral,
        trivial_error,
        trivial,
        max_nontrivial,
        stable: max_nontrivial < 1.0,
        multipliers: mu,
    })
}
