//! What the continuation gives: the cycle branch from a Hopf point, its points with their
//! Floquet verdicts and error bounds, and the readings of it (criticality, normal form).

use super::*;

/// A cycle's stability as bifurcation.csv's `stable` column gives it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Stable,
    Unstable,
    /// The largest non-trivial multiplier is 1 within the monodromy's error.
    Unresolved,
}

impl Verdict {
    /// `true`, `false` or `unresolved`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Stable => "true",
            Verdict::Unstable => "false",
            Verdict::Unresolved => "unresolved",
        }
    }
}

/// One converged cycle of a branch.
#[derive(Clone, Debug)]
pub struct CyclePoint {
    pub param: f64,
    pub period: f64,
    pub stable: bool,
    /// The largest non-trivial multiplier modulus is 1 within the monodromy's error
    /// ([`crate::analysis::cycle::Floquet::neutral`]).
    pub neutral: bool,
    /// Largest non-trivial multiplier modulus, and |trivial - 1|.
    pub max_multiplier: f64,
    /// The moduli's error bound ([`crate::analysis::cycle::Floquet::tolerance`]): the
    /// variational monodromy's change at looser tolerances, or 1e-6 for differences.
    pub multiplier_tolerance: f64,
    pub trivial_error: f64,
    /// Bound on the error of `param`: the integration error (against a run at 10 times the
    /// tolerances) and the last Newton update, carried through the bordered Jacobian.
    pub param_error: f64,
    /// Statistics over one period (None when the run for them failed).
    pub stats: Option<PeriodStats>,
    /// Per-contact minima over one period (None when the run for them failed).
    pub minima: Option<Minima>,
}

impl CyclePoint {
    /// Stable, unstable, or unresolved when the multiplier is 1 within its error.
    pub fn verdict(&self) -> Verdict {
        if self.neutral {
            Verdict::Unresolved
        } else if self.stable {
            Verdict::Stable
        } else {
            Verdict::Unstable
        }
    }

    /// The largest contact-force peak to peak (N/P0): the diagram's amplitude.
    pub fn amplitude(&self) -> Option<f64> {
        self.stats
            .as_ref()
            .map(|s| s.contacts.iter().map(|(_, c)| c.pp).fold(0.0, f64::max))
    }
}

/// A cycle branch and why it ends.
#[derive(Clone, Debug)]
pub struct CycleBranch {
    pub hopf_param: f64,
    /// Parameter differences below this are not resolved by the continuation
    /// ([`RESOLUTION`] times the parameter scale): the branch direction is read only from
    /// larger excursions (and ones larger than the points' own error bounds).
    pub param_resolution: f64,
    pub points: Vec<CyclePoint>,
    pub folds: Vec<Fold>,
    pub grazing: Vec<Crossing>,
    pub stick_onset: Vec<Crossing>,
    pub end: String,
    /// Why the branch is not resolved (its folds and direction are then not claimed).
    pub unresolved: Option<String>,
}

impl CycleBranch {
    /// From the branch direction: the first point off the Hopf parameter (by more than the
    /// resolution and both error bounds) on the equilibrium's unstable side makes it
    /// supercritical, on the stable side subcritical; `unresolved` for an unresolved branch.
    pub fn criticality(&self, h: &Hopf) -> &'static str {
        if self.unresolved.is_some() {
            return "unresolved";
        }
        match self.first_side(h) {
            Some(up) if up == (h.unstable_for == "increasing") => "supercritical",
            Some(_) => "subcritical",
            None => "undetermined",
        }
    }

    /// Whether the first resolved point lies above the Hopf parameter.
    fn first_side(&self, h: &Hopf) -> Option<bool> {
        let tol = self.param_resolution.max(1e3 * h.param_tolerance);
        self.points
            .iter()
            .find(|p| (p.param - h.param).abs() > tol.max(p.param_error + h.param_tolerance))
            .map(|p| p.param > h.param)
    }

    /// The normal form's Hopf parameter from the first small cycles: p = p0 + c A^2 + d A^4
    /// fitted to the points before the first fold (at most four, at least three; A the
    /// amplitude), as (p0, c, the largest residual of the fit).
    pub fn normal_form(&self) -> Option<(f64, f64, f64)> {
        let end = self.folds.first().map_or(self.points.len(), |f| f.index);
        let pts: Vec<(f64, f64)> = self.points[..end.min(self.points.len())]
            .iter()
            .take(4)
            .filter_map(|p| p.amplitude().map(|a| (a * a, p.param)))
            .collect();
        if pts.len() < 3 {
            return None;
        }
        let cols = if pts.len() >= 4 { 3 } else { 2 };
        // In u = A^2 / max A^2, so the columns are of one size.
        let u_max = pts.iter().map(|p| p.0).fold(0.0, f64::max);
        if !(u_max > 0.0) {
            return None;
        }
        let a = DMatrix::from_fn(pts.len(), cols, |r, c| (pts[r].0 / u_max).powi(c as i32));
        let b = DVector::from_iterator(pts.len(), pts.iter().map(|p| p.1));
        let x = a.clone().svd(true, true).solve(&b, 1e-12).ok()?;
        let res = (a * &x - b).amax();
        let x1 = x[1] / u_max;
        let x = [x[0], x1];
        Some((x[0], x[1], res))
    }
}
