//! Linear stability of a static equilibrium: complex eigenvalue analysis (CEA), the brake
//! engineer's standard squeal-propensity check.
//!
//! The first-order system dy/dt = f(y) is linearised about the static equilibrium with
//! friction acting (`statics::equilibrium(model, friction)`, slip speed V, at rest). Only the
//! free coordinates enter: a locked rotation (the prior model's particle) has a zero row and
//! column and is dropped, so the reduced state is z = (q, dq/dt) with q the free
//! coordinates. Its Jacobian
//!
//! ```text
//!     A = [ 0   I ]      K-block: d(acceleration)/dq,  C-block: d(acceleration)/d(dq/dt)
//!         [ K   C ]
//! ```
//!
//! is the exact Jacobian of the right-hand side (`System::jacobian`: dual numbers over the
//! element laws, the same code the simulations run), hard switches frozen at their
//! equilibrium state. With Coulomb friction the C-block is exactly zero (mu does not depend
//! on the sliding speed away from zero slip); at zero slip Coulomb's derivative is undefined
//! and the analysis refuses ([`StabilityError::ZeroSlip`]).
//!
//! Each eigenvalue s = sigma + i omega is a mode: frequency omega / 2 pi (Hz), growth rate
//! sigma (1/s), each with an error bound (see [`spectrum`]): the backward error of the Schur
//! decomposition (the residual of the eigenpair plus a rounding allowance) times the
//! eigenvalue's condition number from its left and right eigenvectors, plus the Jacobian's
//! own error where it is not exact (a custom law without partials). The [`Verdict`] is
//! `unstable` when some growth rate exceeds its bound, `stable` when every one is below minus
//! its bound, `neutral` for an undamped spectrum that the structure s^2 = eig(K) puts on the
//! imaginary axis exactly, and `unresolved` otherwise (with the reason). The mechanism is
//! named from the spectrum's structure and the friction law's slope at the operating slip
//! speed: **mode coupling** (flutter) when the unstable eigenvalue has a partner at the same
//! frequency with the opposite growth rate (two modes merged), **divergence** when it is
//! real, **negative damping** only where dmu/dv < 0 at the operating slip, and otherwise the
//! mechanism of the same model with the friction slope removed (a velocity-strengthening law
//! is never negative damping).

use crate::laws::Friction;
use crate::mechanics::statics;
use crate::mechanics::{Exactness, System};
use crate::model::{Law, Model, BODY_DOF};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

mod eigen;
mod loci;
mod shapes;
mod verdict;
pub mod onset;
pub use onset::OnsetKind;

pub use eigen::{balance, balance_with_scaling, eigenvalues, eigenvalues_general, EigenBound};
pub use loci::{loci, Change, EquilibriumLost, Loci, LocusPoint, Onset, Unresolved};
pub use verdict::{spectrum, Eigen, FrictionAtSlip, Spectrum, Verdict};

/// [`classify`]'s threshold, kept for callers of that function: an eigenvalue's real part
/// counts as growth there when above this fraction of the spectral radius. [`analyse`]
/// decides with per-eigenvalue error bounds instead ([`spectrum`]).
pub const GROWTH_TOLERANCE: f64 = 1e-8;
/// Slip speeds (m/s) at or below this are zero slip for a friction law with a jump or kink
/// there (Coulomb, Stribeck, stick-slip): its derivative is undefined, and the linearisation
/// would hold only for velocity perturbations below the slip speed itself.
pub const MIN_SLIP_SPEED: f64 = 1e-6;
/// Bound on the Francis QR iterations of the Schur decomposition.
pub const MAX_SCHUR_ITERATIONS: usize = 10_000;

/// Why a stability analysis failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum StabilityError {
    #[error("{0}")]
    Equilibrium(#[from] statics::EquilibriumError),
    #[error("Schur decomposition did not converge in {MAX_SCHUR_ITERATIONS} iterations")]
    NoConvergence,
    #[error("non-finite Jacobian entry (row {row}, column {column})")]
    NonFinite { row: usize, column: usize },
    #[error(
        "the slip speed at contact '{contact}' is {slip:e} m/s at the equilibrium, within \
         {MIN_SLIP_SPEED:e} m/s of zero: the friction law ({law}) has no derivative at zero \
         slip, so the linearisation gives no verdict (move the disc)"
    )]
    ZeroSlip {
        contact: String,
        slip: f64,
        law: String,
    },
}

/// The linearisation of a model about its static equilibrium with friction.
#[derive(Clone, Debug)]
pub struct Linearisation {
    /// Free coordinates (body, component 0 = x, 1 = y, 2 = theta).
    pub coords: Vec<(usize, usize)>,
    /// Their names, e.g. `pad.theta`.
    pub names: Vec<String>,
    /// The full equilibrium state (6 per body, at rest).
    pub state: Vec<f64>,
    /// Equilibrium residual relative to P0 (from the Newton solve).
    pub residual: f64,
    /// Contact forces N/P0 at the equilibrium, in model order.
    pub contact_forces: Vec<f64>,
    /// Reduced first-order Jacobian (2n x 2n, positions then velocities), exact to rounding
    /// (see `exactness`).
    pub matrix: DMatrix<f64>,
    /// Entrywise error estimate of `matrix`: zero when exact (rounding aside), else from the
    /// custom laws' Richardson partials.
    pub matrix_error: DMatrix<f64>,
    /// How exact `matrix` is.
    pub exactness: Exactness,
    /// Relative Jacobian error: per row max of `matrix_error` over max |matrix|, the
    /// largest over rows (0 for an exact Jacobian).
    pub jacobian_rel_error: f64,
    /// Whether the velocity (damping) block is exactly zero.
    pub undamped: bool,
    /// Whether the equilibrium needed continuation in mu (direct Newton failed).
    pub continued: bool,
}

pub use crate::mechanics::statics::free_coords;

/// The reduced matrix (free coordinates, positions then velocities) of a full state matrix.
fn reduce(full: &DMatrix<f64>, coords: &[(usize, usize)]) -> DMatrix<f64> {
    let n = coords.len();
    let idx = |j: usize| {
        let (b, k) = coords[j % n];
        BODY_DOF * b + k + if j >= n { 3 } else { 0 }
    };
    DMatrix::from_fn(2 * n, 2 * n, |i, j| full[(idx(i), idx(j))])
}

/// Refuse a zero slip speed where the friction law has no derivative there.
fn check_slip(sys: &System, model: &Model, friction: Friction, y: &[f64]) -> Result<(), StabilityError> {
    if friction.is_off() || !friction.kinked_at_zero() {
        return Ok(());
    }
    for (j, ct) in model.contacts.iter().enumerate() {
        if ct.law != Law::Paper {
            continue;
        }
        let v = sys.slip_speed(j, y);
        if v.abs() <= MIN_SLIP_SPEED {
            return Err(StabilityError::ZeroSlip {
                contact: ct.name.clone(),
                slip: v,
                law: friction.to_string(),
            });
        }
    }
    Ok(())
}

/// Bisections locating the end of the continued equilibrium branch when it fails.
const FOLD_BISECTIONS: usize = 30;

/// Steps of the fallback continuation in mu (see [`friction_equilibrium`]).
pub const CONTINUATION_STEPS: usize = 64;

/// The static equilibrium with `friction`: Newton from the reference configuration
/// (`statics::equilibrium`), or, when that fails for Coulomb friction, by continuation in
/// mu from the frictionless equilibrium (CONTINUATION_STEPS equal steps, each Newton
/// started from the previous solution). Returns the equilibrium and whether continuation
/// was needed; the error names the last mu reached.
pub fn friction_equilibrium(
    model: &Model,
    friction: Friction,
) -> Result<(statics::Equilibrium, bool), StabilityError> {
    let direct = match statics::equilibrium(model, friction) {
        Ok(e) => return Ok((e, false)),
        Err(e) => e,
    };
    let Friction::Coulomb { mu } = friction else {
        return Err(direct.into());
    };
    let mut eq = statics::equilibrium(model, friction.off())?;
    for k in 1..=CONTINUATION_STEPS {
        let m = mu * k as f64 / CONTINUATION_STEPS as f64;
        match statics::equilibrium_from(model, Friction::Coulomb { mu: m }, &eq.state) {
            Ok(e) => eq = e,
            Err(e) => {
                // Bisect between the last mu reached and the failing step, so the message
                // names where the equilibrium branch ends (a fold) rather than a grid step.
                let (mut lo, mut hi, mut at) = (
                    mu * (k - 1) as f64 / CONTINUATION_STEPS as f64,
                    m,
                    eq.state.clone(),
                );
                for _ in 0..FOLD_BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    match statics::equilibrium_from(model, Friction::Coulomb { mu: mid }, &at) {
                        Ok(e) => {
                            lo = mid;
                            at = e.state;
                        }
                        Err(_) => hi = mid,
                    }
                }
                return Err(statics::EquilibriumError::Continuation {
                    direct: Box::new(direct),
                    reached: lo,
                    failed_at: hi,
                    target: mu,
                    cause: Box::new(e),
                }
                .into());
            }
        }
    }
    Ok((eq, true))
}

/// Linearise `model` about its static equilibrium with `friction` acting.
pub fn linearise(model: &Model, friction: Friction) -> Result<Linearisation, StabilityError> {
    let (eq, continued) = friction_equilibrium(model, friction)?;
    // Rayleigh damping needs the start state: report its failure rather than run without.
    crate::mechanics::rayleigh::Damping::of(model)?;
    let sys = System::with_friction(model, friction);
    let coords = free_coords(model);
    // Hard switches frozen at their equilibrium state (as the statics decide them).
    let mut gaps = vec![None; model.contacts.len()];
    sys.contact_gaps(&eq.state, &mut gaps);
    let engaged: Vec<bool> = gaps.iter().map(|g| g.is_none_or(|g| g < 0.0)).collect();
    let mut f = vec![0.0; model.contacts.len()];
    sys.contact_forces(&eq.state, &engaged, &mut f);
    f.iter_mut().for_each(|v| *v /= model.pretension);
    check_slip(&sys, model, friction, &eq.state)?;
    let exactness = sys.exactness();
    let a = reduce(&sys.jacobian(&eq.state, &engaged), &coords);
    let a_err = reduce(&sys.jacobian_error(&eq.state, &engaged), &coords);
    let n = coords.len();
    for i in 0..2 * n {
        for j in 0..2 * n {
            if !a[(i, j)].is_finite() {
                return Err(StabilityError::NonFinite { row: i, column: j });
            }
        }
    }
    let mut rel: f64 = 0.0;
    for i in n..2 * n {
        let big = (0..2 * n).map(|j| a[(i, j)].abs()).fold(0.0, f64::max);
        let d = (0..2 * n).map(|j| a_err[(i, j)]).fold(0.0, f64::max);
        if big > 0.0 {
            rel = rel.max(d / big);
        }
    }
    let undamped = (n..2 * n).all(|i| (n..2 * n).all(|j| a[(i, j)] == 0.0));
    let names = coords
        .iter()
        .map(|&(b, k)| format!("{}.{}", model.bodies[b].name, ["x", "y", "theta"][k]))
        .collect();
    Ok(Linearisation {
        coords,
        names,
        state: eq.state,
        residual: eq.residual,
        contact_forces: f,
        matrix: a,
        matrix_error: a_err,
        exactness,
        jacobian_rel_error: rel,
        undamped,
        continued,
    })
}

/// One mode: an eigenvalue with non-negative imaginary part.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mode {
    /// Im(s) / 2 pi, Hz.
    pub frequency_hz: f64,
    /// Re(s), 1/s: positive grows.
    pub growth_rate: f64,
    /// -Re(s) / |s| (negative: the mode grows).
    pub damping_ratio: f64,
    /// Displacement components of the eigenvector, `[re, im]` per free coordinate, scaled so
    /// the entry of largest modulus is exactly `[1, 0]` (empty where not computed, e.g. loci).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub shape: Vec<[f64; 2]>,
    /// Error bound of `growth_rate`, 1/s (see [`spectrum`]; absent where not computed, and
    /// where the first-order bound does not hold: then the verdict says why).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub growth_bound: Option<f64>,
}

/// [`modes`] with each mode's shape from the system matrix `a` (see [`Mode::shape`]).
pub fn modes_with_shapes(a: &DMatrix<f64>, eigs: &[Complex<f64>]) -> Vec<Mode> {
    let mut out = modes(eigs);
    for m in &mut out {
        let s = Complex::new(m.growth_rate, m.frequency_hz * 2.0 * std::f64::consts::PI);
        if let Some(v) = shapes::shape(a, s) {
            m.shape = v.iter().map(|c| [c.re, c.im]).collect();
        }
    }
    out
}

/// The modes of a spectrum: one eigenvalue of each conjugate pair (Im >= 0), real
/// eigenvalues as modes of zero frequency; sorted by frequency, then growth rate.
pub fn modes(eigs: &[Complex<f64>]) -> Vec<Mode> {
    let radius = eigs.iter().map(|e| e.norm()).fold(0.0, f64::max);
    let tiny = 1e-12 * radius;
    let mut out: Vec<Mode> = eigs
        .iter()
        .filter(|e| e.im > tiny || e.im.abs() <= tiny)
        .map(|e| Mode {
            frequency_hz: e.im.max(0.0) / (2.0 * std::f64::consts::PI),
            growth_rate: e.re,
            damping_ratio: if e.norm() > 0.0 {
                -e.re / e.norm()
            } else {
                0.0
            },
            shape: Vec::new(),
            growth_bound: None,
        })
        .collect();
    out.sort_by(|a, b| {
        a.frequency_hz
            .total_cmp(&b.frequency_hz)
            .then(a.growth_rate.total_cmp(&b.growth_rate))
    });
    out
}

/// How an unstable equilibrium goes unstable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mechanism {
    /// Two modes merged in frequency: eigenvalues s and -conj(s) (flutter).
    ModeCoupling,
    /// A real positive eigenvalue (static instability).
    Divergence,
    /// A complex eigenvalue without a mirrored partner (negative damping, e.g. Stribeck).
    NegativeDamping,
    /// Unstable only because of the dashpots: the same model without them is stable at this
    /// friction (the destabilisation paradox).
    DampingInduced,
}

impl std::fmt::Display for Mechanism {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mechanism::ModeCoupling => "mode coupling",
            Mechanism::Divergence => "divergence",
            Mechanism::NegativeDamping => "negative damping",
            Mechanism::DampingInduced => "damping-induced",
        })
    }
}

/// The stability of one equilibrium.
#[derive(Clone, Debug, Serialize)]
pub struct Analysis {
    /// The friction coefficient at the operating slip speed (Coulomb: its mu; Stribeck and
    /// regularised: mu(V), not mu_kinetic).
    pub mu: f64,
    /// Free coordinates of the reduced system.
    pub coordinates: Vec<String>,
    /// Equilibrium positions of the free coordinates (m, rad).
    pub equilibrium: Vec<f64>,
    pub equilibrium_residual: f64,
    /// Contact forces N/P0 at the equilibrium, by contact in model order.
    pub contact_forces: Vec<f64>,
    pub modes: Vec<Mode>,
    /// Largest real part over all eigenvalues, 1/s.
    pub max_growth_rate: f64,
    /// Error bound of `max_growth_rate`, 1/s (the name is kept for callers; it was a
    /// threshold); omitted from JSON when infinite (the first-order bound does not hold).
    #[serde(skip_serializing_if = "not_finite")]
    pub growth_threshold: f64,
    /// What the spectrum says within its error bounds.
    pub verdict: Verdict,
    /// Why the verdict is unresolved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verdict_reason: Option<String>,
    /// `verdict == Unstable` (kept for callers).
    pub unstable: bool,
    pub mechanism: Option<Mechanism>,
    /// Frequency of the fastest-growing mode, Hz (when unstable).
    pub unstable_frequency_hz: Option<f64>,
    /// Friction coefficient and slope at each contact's operating slip speed.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub friction: Vec<FrictionAtSlip>,
    /// How exact the Jacobian is (`exact`: dual numbers over every law).
    pub jacobian: Exactness,
    /// Relative Jacobian error (0 when exact, rounding aside).
    pub jacobian_rel_error: f64,
    /// Whether the damping (velocity) block of the Jacobian is exactly zero.
    pub undamped: bool,
    /// Whether the equilibrium was reached by continuation in mu (direct Newton failed).
    pub equilibrium_by_continuation: bool,
}

fn not_finite(x: &f64) -> bool {
    !x.is_finite()
}

/// Classify the spectrum `eigs` (all 2n eigenvalues).
pub fn classify(eigs: &[Complex<f64>]) -> (f64, f64, bool, Option<Mechanism>, Option<f64>) {
    let radius = eigs.iter().map(|e| e.norm()).fold(0.0, f64::max);
    let thr = GROWTH_TOLERANCE * radius;
    let top = eigs
        .iter()
        .copied()
        .max_by(|a, b| {
            a.re.total_cmp(&b.re)
                .then(a.im.abs().total_cmp(&b.im.abs()))
        })
        .unwrap_or_default();
    let unstable = top.re > thr;
    let mechanism = unstable.then(|| {
        if top.im.abs() <= thr {
            Mechanism::Divergence
        } else {
            let partner = eigs.iter().any(|e| {
                (e.im.abs() - top.im.abs()).abs() <= 1e-6 * top.im.abs() + thr
                    && (e.re + top.re).abs() <= 1e-3 * top.re + thr
            });
            if partner {
                Mechanism::ModeCoupling
            } else {
                Mechanism::NegativeDamping
            }
        }
    });
    let f = unstable.then(|| top.im.abs() / (2.0 * std::f64::consts::PI));
    (top.re, thr, unstable, mechanism, f)
}

/// Complex eigenvalue analysis of `model` about its equilibrium, with the friction it carries.
pub fn analyse(model: &Model) -> Result<Analysis, StabilityError> {
    analyse_with(model, model.friction)
}

/// [`analyse`] with another `friction` law in place of the model's (loci and sweeps over mu).
pub fn analyse_with(model: &Model, friction: Friction) -> Result<Analysis, StabilityError> {
    let lin = linearise(model, friction)?;
    let spec = spectrum(&lin)?;
    let eigs = spec.values();
    let unstable = spec.verdict == Verdict::Unstable;
    let friction_at = verdict::friction_at_slip(model, friction, &lin.state);
    let mechanism = if unstable {
        verdict::mechanism(model, friction, &spec, &friction_at)?
    } else {
        None
    };
    let top = spec.top();
    let mut modes = modes_with_shapes(&lin.matrix, &eigs);
    for m in &mut modes {
        let s = Complex::new(m.growth_rate, m.frequency_hz * 2.0 * std::f64::consts::PI);
        m.growth_bound = spec
            .eigs
            .iter()
            .filter(|e| e.value.im >= 0.0 || e.value.im.abs() <= 1e-12 * e.value.norm())
            .min_by(|a, b| (a.value - s).norm().total_cmp(&(b.value - s).norm()))
            .map(|e| e.growth_bound)
            .filter(|b| b.is_finite());
    }
    Ok(Analysis {
        mu: friction_at
            .first()
            .map(|f| f.mu.abs())
            .unwrap_or(friction.nominal_mu()),
        coordinates: lin.names.clone(),
        equilibrium: lin
            .coords
            .iter()
            .map(|&(b, k)| lin.state[BODY_DOF * b + k])
            .collect(),
        equilibrium_residual: lin.residual,
        contact_forces: lin.contact_forces.clone(),
        modes,
        max_growth_rate: spec.max_growth,
        growth_threshold: spec.max_growth_bound,
        verdict: spec.verdict,
        verdict_reason: spec.reason.clone(),
        unstable,
        mechanism,
        unstable_frequency_hz: unstable.then(|| top.value.im.abs() / (2.0 * std::f64::consts::PI)),
        friction: friction_at,
        jacobian: lin.exactness,
        jacobian_rel_error: lin.jacobian_rel_error,
        undamped: lin.undamped,
        equilibrium_by_continuation: lin.continued,
    })
}

/// Whether any spring or contact of `model` has a dashpot, or the model Rayleigh damping.
pub fn has_dashpots(model: &Model) -> bool {
    model.springs.iter().any(|s| s.c > 0.0)
        || model.contacts.iter().any(|c| c.spring.c > 0.0)
        || model
            .rayleigh
            .is_some_and(|r| r.alpha > 0.0 || r.beta > 0.0)
}

/// Largest linear growth rate (1/s) of `model` at its own friction (for sweeps).
pub fn max_growth_rate(model: &Model) -> Result<f64, StabilityError> {
    let lin = linearise(model, model.friction)?;
    Ok(spectrum(&lin)?.max_growth)
}
