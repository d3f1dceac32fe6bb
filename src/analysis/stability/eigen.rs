//! Eigenvalues of a real non-symmetric matrix for the stability analysis: Parlett-Reinsch
//! balancing, then a bounded Schur decomposition (a stack 6x6 path for the paper's pad).

use super::{StabilityError, MAX_SCHUR_ITERATIONS};
use nalgebra::{Complex, DMatrix, SMatrix, Schur};

/// Parlett-Reinsch balancing by powers of two (exact in floating point): a diagonal
/// similarity D^-1 A D that evens out row and column norms, so that the Schur rounding
/// (relative to the matrix norm) does not swamp the small growth rates of a badly scaled
/// mechanical system (unit entries beside stiffness/mass entries of 1e10).
pub fn balance(a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = a.clone();
    let n = m.nrows();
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
    m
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
/// as [`linearise`] builds it for Coulomb friction) is solved in half size: s^2 = mu_k, the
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

fn schur_eigenvalues(b: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, StabilityError> {
    eig_sizes!(b, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18)
}

fn sort(v: &mut [Complex<f64>]) {
    v.sort_by(|x, y| x.im.total_cmp(&y.im).then(x.re.total_cmp(&y.re)));
}
