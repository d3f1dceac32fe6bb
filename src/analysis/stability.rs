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
//! is found by central differences of [`System::derivative`] (the kinematic rows are exact);
//! its error is estimated by Richardson's comparison of steps h and 2h (truncation O(h^2),
//! so `|J_h - J_2h| / 3`), and the eigenvalues of both are compared as a second, direct
//! estimate of what the finite differences cost in the eigenvalues. With Coulomb friction
//! the C-block is exactly zero (mu does not depend on the sliding speed near V).
//!
//! Each eigenvalue s = sigma + i omega is a mode: frequency omega / 2 pi (Hz), growth rate
//! sigma (1/s). The equilibrium is unstable when some sigma exceeds [`GROWTH_TOLERANCE`] x
//! the spectral radius (the Schur rounding level). The mechanism is named from the
//! spectrum's structure: **mode coupling** (flutter) when the unstable eigenvalue has a
//! partner at the same frequency with the opposite growth rate (two modes merged, the
//! signature of a non-symmetric friction stiffness with C = 0), **divergence** when the
//! unstable eigenvalue is real, **negative damping** otherwise (a falling mu(v) curve).

use crate::laws::Friction;
use crate::mechanics::statics;
use crate::mechanics::System;
use crate::model::{Model, BODY_DOF};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

mod eigen;
mod loci;
mod shapes;
pub mod onset;
pub use onset::OnsetKind;

pub use eigen::{balance, eigenvalues, eigenvalues_general};
pub use loci::{loci, Change, EquilibriumLost, Loci, LocusPoint, Onset, Unresolved};

/// An eigenvalue's real part counts as growth when above this fraction of the spectral
/// radius (the rounding level of the Schur decomposition on the balanced matrix is ~1e-15).
pub const GROWTH_TOLERANCE: f64 = 1e-8;
/// Bound on the Francis QR iterations of the Schur decomposition.
pub const MAX_SCHUR_ITERATIONS: usize = 10_000;
/// Finite-difference steps: positions (m), angles (rad), velocities (m/s, rad/s). The
/// smooth contact switch varies over 1/sigma = 1 um, far above these.
pub const FD_STEP_POSITION: f64 = 1e-9;
pub const FD_STEP_ANGLE: f64 = 1e-8;
pub const FD_STEP_VELOCITY: f64 = 1e-6;

/// Why a stability analysis failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum StabilityError {
    #[error("{0}")]
    Equilibrium(#[from] statics::EquilibriumError),
    #[error("Schur decomposition did not converge in {MAX_SCHUR_ITERATIONS} iterations")]
    NoConvergence,
    #[error("non-finite Jacobian entry (row {row}, column {column})")]
    NonFinite { row: usize, column: usize },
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
    /// Reduced first-order Jacobian (2n x 2n, positions then velocities), step h.
    pub matrix: DMatrix<f64>,
    /// The same with steps 2h (for error estimates).
    pub matrix_2h: DMatrix<f64>,
    /// Richardson estimate of the relative Jacobian error: per row max |J_h - J_2h| / 3
    /// over max |J_h|, the largest over rows.
    pub jacobian_rel_error: f64,
    /// Whether the velocity (damping) block is exactly zero.
    pub undamped: bool,
    /// Whether the equilibrium needed continuation in mu (direct Newton failed).
    pub continued: bool,
}

pub use crate::mechanics::statics::free_coords;

fn fd_jacobian(
    sys: &System,
    coords: &[(usize, usize)],
    y0: &[f64],
    engaged: &[bool],
    scale: f64,
) -> DMatrix<f64> {
    let n = coords.len();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
    }
    let mut dyp = vec![0.0; y0.len()];
    let mut dym = vec![0.0; y0.len()];
    for j in 0..2 * n {
        let (b, k) = coords[j % n];
        let vel = j >= n;
        let idx = BODY_DOF * b + k + if vel { 3 } else { 0 };
        let h = scale
            * if vel {
                FD_STEP_VELOCITY
            } else if k == 2 {
                FD_STEP_ANGLE
            } else {
                FD_STEP_POSITION
            };
        let mut yp = y0.to_vec();
        let mut ym = y0.to_vec();
        yp[idx] += h;
        ym[idx] -= h;
        let h2 = yp[idx] - ym[idx];
        sys.derivative(&yp, engaged, &mut dyp);
        sys.derivative(&ym, engaged, &mut dym);
        for (i, &(bi, ki)) in coords.iter().enumerate() {
            let r = BODY_DOF * bi + 3 + ki;
            a[(n + i, j)] = (dyp[r] - dym[r]) / h2;
        }
    }
    a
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
    let a = fd_jacobian(&sys, &coords, &eq.state, &engaged, 1.0);
    let a2 = fd_jacobian(&sys, &coords, &eq.state, &engaged, 2.0);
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
        let d = (0..2 * n)
            .map(|j| (a[(i, j)] - a2[(i, j)]).abs() / 3.0)
            .fold(0.0, f64::max);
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
        matrix_2h: a2,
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
    /// The growth threshold used: GROWTH_TOLERANCE x spectral radius, 1/s.
    pub growth_threshold: f64,
    pub unstable: bool,
    pub mechanism: Option<Mechanism>,
    /// Frequency of the fastest-growing mode, Hz (when unstable).
    pub unstable_frequency_hz: Option<f64>,
    /// Richardson estimate of the Jacobian's relative error.
    pub jacobian_rel_error: f64,
    /// Largest eigenvalue difference (1/s, as |ds|) between the Jacobians of steps h and 2h.
    pub eigenvalue_fd_change: f64,
    /// Whether the damping (velocity) block of the Jacobian is exactly zero.
    pub undamped: bool,
    /// Whether the equilibrium was reached by continuation in mu (direct Newton failed).
    pub equilibrium_by_continuation: bool,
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

/// Largest distance from each eigenvalue of `a` to the nearest of `b`.
fn spectrum_distance(a: &[Complex<f64>], b: &[Complex<f64>]) -> f64 {
    a.iter()
        .map(|x| {
            b.iter()
                .map(|y| (x - y).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Complex eigenvalue analysis of `model` about its equilibrium with `friction`.
pub fn analyse(model: &Model, friction: Friction) -> Result<Analysis, StabilityError> {
    let lin = linearise(model, friction)?;
    let eigs = eigenvalues(&lin.matrix)?;
    let eigs2 = eigenvalues(&lin.matrix_2h)?;
    let (max_growth, thr, unstable, mut mechanism, f) = classify(&eigs);
    if unstable && has_dashpots(model) {
        mechanism = damped_mechanism(model, friction)?;
    }
    Ok(Analysis {
        mu: friction.nominal_mu(),
        coordinates: lin.names.clone(),
        equilibrium: lin
            .coords
            .iter()
            .map(|&(b, k)| lin.state[BODY_DOF * b + k])
            .collect(),
        equilibrium_residual: lin.residual,
        contact_forces: lin.contact_forces.clone(),
        modes: modes_with_shapes(&lin.matrix, &eigs),
        max_growth_rate: max_growth,
        growth_threshold: thr,
        unstable,
        mechanism,
        unstable_frequency_hz: f,
        jacobian_rel_error: lin.jacobian_rel_error,
        eigenvalue_fd_change: spectrum_distance(&eigs, &eigs2)
            .max(spectrum_distance(&eigs2, &eigs)),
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

/// The mechanism of an unstable damped model: [`Mechanism::DampingInduced`] if the model
/// without its dashpots is stable at `friction`, else the undamped model's mechanism (the
/// dashpots break the spectrum's mirror symmetry, so mode coupling is judged without them).
fn damped_mechanism(
    model: &Model,
    friction: Friction,
) -> Result<Option<Mechanism>, StabilityError> {
    let mut bare = model.clone();
    bare.springs.iter_mut().for_each(|s| s.c = 0.0);
    bare.contacts.iter_mut().for_each(|c| c.spring.c = 0.0);
    bare.rayleigh = None;
    let lin = linearise(&bare, friction)?;
    let (_, _, unstable, mechanism, _) = classify(&eigenvalues(&lin.matrix)?);
    Ok(if unstable {
        mechanism
    } else {
        Some(Mechanism::DampingInduced)
    })
}

/// Largest linear growth rate (1/s) of `model` at its own friction (for sweeps).
pub fn max_growth_rate(model: &Model) -> Result<f64, StabilityError> {
    let lin = linearise(model, model.friction)?;
    let eigs = eigenvalues(&lin.matrix)?;
    Ok(classify(&eigs).0)
}
