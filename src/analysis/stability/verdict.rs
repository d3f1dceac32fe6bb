//! The verdict of a linearisation: eigenvalues with error bounds, what they allow one to
//! claim, and the mechanism of an instability (with the friction slope at the operating
//! slip speed).

use super::{
    eigen, eigenvalues_general, has_dashpots, linearise, Linearisation, Mechanism,
    StabilityError,
};
use crate::laws::{richardson_partials, ContactKinematics, Friction};
use crate::mechanics::{Exactness, System};
use crate::model::{Law, Model};
use nalgebra::Complex;
use serde::Serialize;

/// What the linearisation says about the equilibrium, each claim within its error bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Every growth rate is below minus its error bound: perturbations decay.
    Stable,
    /// Undamped: every mode is a simple, isolated oscillation on the imaginary axis (exactly,
    /// by the structure s^2 = eig(K) with K real), none grows or decays (linearly).
    Neutral,
    /// Some growth rate exceeds its error bound.
    Unstable,
    /// The largest growth rate is within its error bound of zero, or eigenvalues merge
    /// within their bounds (a defective pair at a mode-coupling point): no linear verdict.
    Unresolved,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Stable => "stable",
            Verdict::Neutral => "neutral",
            Verdict::Unstable => "unstable",
            Verdict::Unresolved => "unresolved",
        })
    }
}

/// One eigenvalue with the error bound of its real part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eigen {
    pub value: Complex<f64>,
    /// |Re(s_computed) - Re(s_true)| within this, 1/s (0 where the structure puts s on the
    /// imaginary axis exactly; infinite where the first-order bound does not hold).
    pub growth_bound: f64,
    /// Its disc of uncertainty meets another eigenvalue's: a (near-)defective cluster.
    pub merging: bool,
}

/// The spectrum of a linearisation with bounds and the verdict they allow.
#[derive(Clone, Debug)]
pub struct Spectrum {
    /// Sorted by imaginary part, then real part (as [`super::eigenvalues`]).
    pub eigs: Vec<Eigen>,
    pub verdict: Verdict,
    /// Why the verdict is unresolved.
    pub reason: Option<String>,
    /// Largest real part and its bound, 1/s.
    pub max_growth: f64,
    pub max_growth_bound: f64,
}

impl Spectrum {
    /// The eigenvalues alone.
    pub fn values(&self) -> Vec<Complex<f64>> {
        self.eigs.iter().map(|e| e.value).collect()
    }
}

/// The eigenvalues of `lin` with their error bounds (the Schur decomposition's backward error
/// times each eigenvalue's condition number, plus the Jacobian's own error) and the verdict.
pub fn spectrum(lin: &Linearisation) -> Result<Spectrum, StabilityError> {
    let a = &lin.matrix;
    let n = a.nrows() / 2;
    let err = (lin.exactness == Exactness::Estimated).then_some(&lin.matrix_error);
    let mut eigs = Vec::with_capacity(2 * n);
    if lin.undamped && err.is_none() {
        // s^2 = mu, mu the eigenvalues of K: bound mu, then map to s with the structure.
        let k = a.view((n, 0), (n, n)).clone_owned();
        let mus = eigen::schur_eigenvalues(&eigen::balance(&k))?;
        let b = eigen::error_bounds(&k, None, &mus);
        for (i, (&mu, bi)) in mus.iter().zip(&b).enumerate() {
            let isolated = mus.iter().zip(&b).enumerate().all(|(j, (&m, bj))| {
                j == i || (mu - m).norm() > bi.bound + bj.bound
            });
            let s = mu.sqrt();
            let bs = bi.bound / (2.0 * s.norm()) * (1.0 + bi.bound / mu.norm());
            let (growth_bound, merging) = if !isolated || !bi.bound.is_finite() {
                (f64::INFINITY, true)
            } else if mu.im == 0.0 && mu.re + bi.bound < 0.0 {
                // A real isolated eigenvalue of a real matrix stays real: s is imaginary.
                (0.0, false)
            } else if mu.norm() > bi.bound {
                (bs, false)
            } else {
                (f64::INFINITY, false)
            };
            for v in [s, -s] {
                let value = if growth_bound == 0.0 {
                    Complex::new(0.0, v.im)
                } else {
                    v
                };
                eigs.push(Eigen {
                    value,
                    growth_bound,
                    merging,
                });
            }
        }
    } else {
        let values = eigenvalues_general(a)?;
        let b = eigen::error_bounds(a, err, &values);
        for (i, (&v, bi)) in values.iter().zip(&b).enumerate() {
            let merging = !bi.bound.is_finite()
                || values
                    .iter()
                    .zip(&b)
                    .enumerate()
                    .any(|(j, (&w, bj))| j != i && (v - w).norm() <= bi.bound + bj.bound);
            eigs.push(Eigen {
                value: v,
                growth_bound: if merging { f64::INFINITY } else { bi.bound },
                merging,
            });
        }
    }
    eigs.sort_by(|x, y| {
        x.value
            .im
            .total_cmp(&y.value.im)
            .then(x.value.re.total_cmp(&y.value.re))
    });
    let mut spec = judge(eigs);
    if spec.verdict == Verdict::Neutral {
        // Growth 0 exactly by the structure; the bound stated is what an unstructured
        // backward-stable solver of the full matrix may give (its largest first-order bound).
        let values = spec.values();
        spec.max_growth_bound = eigen::error_bounds(a, None, &values)
            .iter()
            .map(|b| b.bound)
            .fold(0.0, f64::max);
    }
    Ok(spec)
}

/// The verdict from bounded eigenvalues.
fn judge(eigs: Vec<Eigen>) -> Spectrum {
    let top = eigs
        .iter()
        .copied()
        .max_by(|a, b| {
            a.value
                .re
                .total_cmp(&b.value.re)
                .then(b.growth_bound.total_cmp(&a.growth_bound))
        })
        .unwrap_or(Eigen {
            value: Complex::new(0.0, 0.0),
            growth_bound: 0.0,
            merging: false,
        });
    let grows = eigs.iter().any(|e| e.value.re - e.growth_bound > 0.0);
    let decays = eigs.iter().all(|e| e.value.re + e.growth_bound < 0.0);
    let neutral = eigs
        .iter()
        .all(|e| e.growth_bound == 0.0 && e.value.re == 0.0 || e.value.re + e.growth_bound < 0.0);
    let hz = |e: &Eigen| e.value.im.abs() / (2.0 * std::f64::consts::PI);
    let (verdict, reason) = if grows {
        (Verdict::Unstable, None)
    } else if decays {
        (Verdict::Stable, None)
    } else if neutral && !eigs.is_empty() {
        (Verdict::Neutral, None)
    } else if let Some(m) = eigs.iter().find(|e| e.merging) {
        (
            Verdict::Unresolved,
            Some(format!(
                "two eigenvalues near {} Hz lie within each other's error bounds (a defective \
                 or nearly defective pair, e.g. at a mode-coupling point): their growth rates \
                 cannot be told apart from zero",
                crate::text::readable(hz(m))
            )),
        )
    } else {
        (
            Verdict::Unresolved,
            Some(format!(
                "the largest growth rate {} 1/s is within its error bound {} 1/s of zero",
                crate::text::readable(top.value.re),
                crate::text::readable(top.growth_bound)
            )),
        )
    };
    Spectrum {
        max_growth: top.value.re,
        max_growth_bound: top.growth_bound,
        eigs,
        verdict,
        reason,
    }
}

impl Spectrum {
    /// The eigenvalue of largest real part (ties: the larger frequency).
    pub fn top(&self) -> Eigen {
        self.eigs
            .iter()
            .copied()
            .max_by(|a, b| {
                a.value
                    .re
                    .total_cmp(&b.value.re)
                    .then(a.value.im.abs().total_cmp(&b.value.im.abs()))
            })
            .unwrap_or(Eigen {
                value: Complex::new(0.0, 0.0),
                growth_bound: 0.0,
                merging: false,
            })
    }
}

/// The friction law at one contact's operating slip speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrictionAtSlip {
    pub contact: String,
    /// V - v_x at the equilibrium, m/s.
    pub slip_speed: f64,
    /// Friction coefficient there (signed: along the slip).
    pub mu: f64,
    /// d mu / d v_slip there, s/m: exact for the built-in laws (dual numbers), from the
    /// law's partials or Richardson differences for a custom law. Negative: a falling
    /// friction curve (negative damping); positive: velocity strengthening.
    pub dmu_dv: f64,
}

/// Each contact's friction coefficient and slope at the equilibrium state `y`.
pub(super) fn friction_at_slip(model: &Model, friction: Friction, y: &[f64]) -> Vec<FrictionAtSlip> {
    let sys = System::with_friction(model, friction);
    let mut lengths = vec![0.0; model.contacts.len()];
    sys.contact_lengths(y, &mut lengths);
    let mut out = Vec::new();
    for (j, ct) in model.contacts.iter().enumerate() {
        let v = sys.slip_speed(j, y);
        let got = match &ct.law {
            Law::Paper => friction.slope(v),
            Law::Custom(law) => {
                let kin = ContactKinematics {
                    l: lengths[j],
                    dl_dt: 0.0,
                    v_slip: v,
                };
                let engaged = law.0.gap(kin.l).is_none_or(|g| g < 0.0);
                let (n, t) = law.0.forces_frozen(&kin, engaged);
                let g = law
                    .0
                    .partials(&kin, engaged)
                    .unwrap_or_else(|| richardson_partials(law.0.as_ref(), &kin, engaged).0);
                (n != 0.0).then(|| (t / n, g[1][2] / n))
            }
        };
        if let Some((mu, dmu_dv)) = got {
            out.push(FrictionAtSlip {
                contact: ct.name.clone(),
                slip_speed: v,
                mu,
                dmu_dv,
            });
        }
    }
    out
}

/// The mechanism of an unstable spectrum `spec` of `model` at `friction`.
pub(super) fn mechanism(
    model: &Model,
    friction: Friction,
    spec: &Spectrum,
    slopes: &[FrictionAtSlip],
) -> Result<Option<Mechanism>, StabilityError> {
    if has_dashpots(model) {
        // The dashpots break the spectrum's mirror symmetry: judge without them, and call it
        // damping-induced when the model without them is not unstable.
        let mut bare = model.clone();
        bare.springs.iter_mut().for_each(|s| s.c = 0.0);
        bare.contacts.iter_mut().for_each(|c| c.spring.c = 0.0);
        bare.rayleigh = None;
        let lin = linearise(&bare, friction)?;
        let sb = spectrum(&lin)?;
        return if sb.verdict == Verdict::Unstable {
            mechanism(&bare, friction, &sb, slopes)
        } else {
            Ok(Some(Mechanism::DampingInduced))
        };
    }
    let top = spec.top();
    let tb = top.growth_bound;
    if top.value.im.abs() <= tb.max(1e-12 * top.value.norm()) {
        return Ok(Some(Mechanism::Divergence));
    }
    let partner = spec.eigs.iter().any(|e| {
        let b = tb + e.growth_bound;
        (e.value.im.abs() - top.value.im.abs()).abs() <= 1e-6 * top.value.im.abs() + b
            && (e.value.re + top.value.re).abs() <= 1e-3 * top.value.re + b
    });
    if partner {
        return Ok(Some(Mechanism::ModeCoupling));
    }
    if slopes.iter().any(|f| f.dmu_dv < 0.0) {
        return Ok(Some(Mechanism::NegativeDamping));
    }
    // No falling friction curve: the same model with the slope removed (Coulomb at the
    // operating mu) tells coupling from destabilisation by the friction's own damping.
    let Some(f0) = slopes.first() else {
        return Ok(None);
    };
    if matches!(friction, Friction::Coulomb { .. }) {
        return Ok(None);
    }
    let flat = Friction::Coulomb { mu: f0.mu.abs() };
    let sf = spectrum(&linearise(model, flat)?)?;
    Ok(if sf.verdict == Verdict::Unstable {
        mechanism(model, flat, &sf, &[])?
    } else {
        Some(Mechanism::DampingInduced)
    })
}
