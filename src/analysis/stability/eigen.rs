//! Eigenvalues of a real non-symmetric matrix for the stability analysis: Parlett-Reinsch
//! balancing, then a bounded Schur decomposition (a stack 6x6 path for the paper's pad).

use super::{StabilityError, MAX_SCHUR_ITERATIONS};
use nalgebra::{Complex, DMatrix, SMatrix, Schur};

/// Parlett-Reinsch balancing by powers of two (exact in floating point): a diagonal
/// similarity D^-1 A D that evens out row and column norms, so that the Schur rounding
/// (relative to the matrix norm) does not swamp the small growth rates of a badly scaled
/// mechanical system (unit entries beside stiffness/mass entries of 1e10).
pub fn balance(a: &DMatrix<f64>) -> DMatrix<f64> {
    balance_with_scaling(a).0
}

macro_rules! eig_sizes {
    ($a:expr, $($n:literal),*) => {
        match $a.nrows() {
            $($n => {
                let m = SMatrix::<f64, $n, $n>::from_iterator($a.iter().cloned());
                Schur::try_new(m, f64::EPSILON, MAX_SCHUR_ITERATIONS)
                    .map(|s| s.complex_eigenvalues().iter().cloned().collect::<Vec<_>>())
                    .ok_or(StabilityError::NoConvergence)
            })*
            _ => Schur::try_new($a.clone(), f64::EPSILON, MAX_SCHUR_ITERATIONS)
                .map(|s| s.complex_eigenvalues().iter().cloned().collect::<Vec<_>>())
                .ok_or(StabilityError::NoConvergence),
        }
    };
}

/// Complex eigenvalues of a square real matrix (on the stack up to size 18, three bodies;
/// heap-allocated beyond).
///
/// An undamped second-order system's matrix `[[0, I], [K, 0]]` (exact zeros and identity,
/// as [`super::linearise`] builds it for Coulomb friction) is solved in half size: s^2 = mu_k, the
/// eigenvalues of K, so s = +-sqrt(mu_k). This keeps the spectrum's symmetry exact (a real
/// negative mu_k gives a purely imaginary pair; a complex one the quadruple +-s, +-conj(s)
/// of mode coupling) and halves the work. Any other matrix goes to
/// [`eigenvalues_general`]. Sorted by imaginary part, then real part.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, StabilityError> {
    assert!(a.is_square());
    let n2 = a.nrows();
    if n2 % 2 == 0 && n2 > 0 {
        let n = n2 / 2;
        let structured = (0..n).all(|i| {
            (0..n).all(|j| {
                a[(i, j)] == 0.0
                    && a[(i, n + j)] == if i == j { 1.0 } else { 0.0 }
                    && a[(n + i, n + j)] == 0.0
            })
        });
        if structured {
            let k = a.view((n, 0), (n, n)).clone_owned();
            let mut v = Vec::with_capacity(n2);
            for m in schur_eigenvalues(&balance(&k))? {
                let s = m.sqrt();
                v.push(s);
                v.push(-s);
            }
            sort(&mut v);
            return Ok(v);
        }
    }
    eigenvalues_general(a)
}

/// Complex eigenvalues of any square real matrix by a bounded real Schur decomposition
/// (Francis QR, at most MAX_SCHUR_ITERATIONS) of a balanced stack copy. Accurate to
/// ~eps |A| for simple eigenvalues, but only ~sqrt(eps |A|) at a defective (Jordan)
/// eigenvalue such as the exact merging point of mode coupling.
pub fn eigenvalues_general(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, StabilityError> {
    let mut v = schur_eigenvalues(&balance(a))?;
    sort(&mut v);
    Ok(v)
}

pub(super) fn schur_eigenvalues(b: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, StabilityError> {
    eig_sizes!(b, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18)
}

fn sort(v: &mut [Complex<f64>]) {
    v.sort_by(|x, y| x.im.total_cmp(&y.im).then(x.re.total_cmp(&y.re)));
}

/// [`balance`] with its scaling: `(D^-1 A D, d)`, `d` the diagonal of D (powers of two).
pub fn balance_with_scaling(a: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let mut m = a.clone();
    let n = m.nrows();
    let mut d = vec![1.0; n];
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let c: f64 = (0..n).filter(|&k| k != i).map(|k| m[(k, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&k| k != i).map(|k| m[(i, k)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let mut f = 1.0;
            let s = c + r;
            let (mut c2, mut r2) = (c, r);
            while c2 < r2 / 2.0 {
                c2 *= 2.0;
                r2 /= 2.0;
                f *= 2.0;
            }
            while c2 > r2 * 2.0 {
                c2 /= 2.0;
                r2 *= 2.0;
                f /= 2.0;
            }
            if (c2 + r2) < 0.95 * s {
                done = false;
                d[i] *= f;
                for k in 0..n {
                    m[(i, k)] /= f;
                    m[(k, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
    (m, d)
}

/// Rounding allowed per unit of `n eps |B|_F` for the Schur decomposition's backward error
/// and the exact Jacobian's own rounding (a few operations per entry).
pub const BACKWARD_FACTOR: f64 = 32.0;

/// A first-order error bound of one computed eigenvalue.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EigenBound {
    /// Condition number `|x| |y| / |y^H x|` (right and left eigenvectors, balanced matrix).
    pub condition: f64,
    /// Backward error: residual `|B x - s x| / |x|` plus the rounding allowance and the
    /// Jacobian's own error, in the balanced matrix's norm.
    pub backward: f64,
    /// `condition x backward`: |s_computed - s_true| within this (first order).
    pub bound: f64,
}

/// Error bounds of the eigenvalues `eigs` of `a`, with `a_error` an entrywise bound of
/// `a`'s own error (zero for an exact Jacobian, rounding aside): each eigenvalue's
/// condition number from its right and left eigenvectors (inverse iteration on the
/// balanced matrix) times its backward error. A defective eigenvalue has an infinite
/// condition number (and so an infinite bound).
pub fn error_bounds(
    a: &DMatrix<f64>,
    a_error: Option<&DMatrix<f64>>,
    eigs: &[Complex<f64>],
) -> Vec<EigenBound> {
    let n = a.nrows();
    let (b, d) = balance_with_scaling(a);
    let norm = b.norm();
    let mut extra = BACKWARD_FACTOR * n as f64 * f64::EPSILON * norm;
    if let Some(e) = a_error {
        // D^-1 |E| D in the balanced frame.
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                let x = e[(i, j)] * d[j] / d[i];
                s += x * x;
            }
        }
        extra += s.sqrt();
    }
    let bc: DMatrix<Complex<f64>> = b.map(|x| Complex::new(x, 0.0));
    eigs.iter()
        .map(|&s| {
            let (x, y) = (vector(&bc, s, norm, false), vector(&bc, s, norm, true));
            let (Some(x), Some(y)) = (x, y) else {
                return EigenBound {
                    condition: f64::INFINITY,
                    backward: extra,
                    bound: f64::INFINITY,
                };
            };
            let r = (&bc * &x - &x * s).norm() / x.norm();
            let yx = y.dotc(&x).norm();
            let condition = if yx > 0.0 {
                x.norm() * y.norm() / yx
            } else {
                f64::INFINITY
            };
            let backward = r + extra;
            EigenBound {
                condition,
                backward,
                bound: condition * backward,
            }
        })
        .collect()
}

/// A right (or, with `left`, left) eigenvector of `b` for eigenvalue `s` by two steps of
/// inverse iteration, the shift moved off `s` by a rounding-level amount when singular.
fn vector(
    b: &DMatrix<Complex<f64>>,
    s: Complex<f64>,
    norm: f64,
    left: bool,
) -> Option<nalgebra::DVector<Complex<f64>>> {
    let n = b.nrows();
    let m = if left { b.adjoint() } else { b.clone() };
    let shift = if left { s.conj() } else { s };
    for tweak in [0.0, 1e-14, 1e-12] {
        let sh = shift + Complex::new(tweak * norm, tweak * norm);
        let mut mm = m.clone();
        for i in 0..n {
            mm[(i, i)] -= sh;
        }
        let lu = mm.lu();
        let mut v = nalgebra::DVector::from_fn(n, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.3));
        let mut ok = true;
        for _ in 0..3 {
            match lu.solve(&v) {
                Some(w) if w.iter().all(|c| c.re.is_finite() && c.im.is_finite()) => {
                    let nw = w.norm();
                    if nw == 0.0 {
                        ok = false;
                        break;
                    }
                    v = w / Complex::new(nw, 0.0);
                }
                _ => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            return Some(v);
        }
    }
    None
}
