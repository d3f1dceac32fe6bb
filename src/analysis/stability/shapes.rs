//! Mode shapes: the displacement part of each mode's complex eigenvector, by inverse
//! iteration on the linearised system matrix (one complex LU per mode).

use nalgebra::{Complex, DMatrix, DVector};

/// Inverse-iteration sweeps (the shift sits within ~1e-12 |s| of the eigenvalue, so each
/// sweep gains about 12 digits; two are plenty, three cost nothing).
const SWEEPS: usize = 3;

/// The eigenvector of the real matrix `a` (2n x 2n, state order: n displacements then n
/// velocities) for eigenvalue `s`, its first n (displacement) components scaled so that the
/// entry of largest modulus is exactly 1 + 0i. `None` if the solve breaks down.
pub fn shape(a: &DMatrix<f64>, s: Complex<f64>) -> Option<Vec<Complex<f64>>> {
    let n2 = a.nrows();
    let n = n2 / 2;
    if n == 0 {
        return None;
    }
    // Shift slightly off the eigenvalue so the LU is not exactly singular.
    let scale = s.norm().max(a.amax()).max(f64::MIN_POSITIVE);
    let shift = s + Complex::new(1e-12 * scale, 1e-12 * scale);
    let mut b = a.map(|x| Complex::new(x, 0.0));
    for i in 0..n2 {
        b[(i, i)] -= shift;
    }
    let lu = b.lu();
    let mut x = DVector::from_fn(n2, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.0));
    for _ in 0..SWEEPS {
        x = lu.solve(&x)?;
        let m = x.iter().map(|v| v.norm()).fold(0.0, f64::max);
        if !(m.is_finite() && m > 0.0) {
            return None;
        }
        x /= Complex::new(m, 0.0);
    }
    let big = (0..n).max_by(|&i, &j| x[i].norm().total_cmp(&x[j].norm()))?;
    let pivot = x[big];
    if pivot.norm() == 0.0 {
        return None;
    }
    let mut out: Vec<Complex<f64>> = (0..n).map(|i| x[i] / pivot).collect();
    out[big] = Complex::new(1.0, 0.0);
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two uncoupled damped oscillators: each mode moves one coordinate only.
    #[test]
    fn uncoupled_modes_move_one_coordinate() {
        // x1'' = -4 x1 - 0.2 x1', x2'' = -9 x2.
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 0.0, 1.0, 0.0, //
                0.0, 0.0, 0.0, 1.0, //
                -4.0, 0.0, -0.2, 0.0, //
                0.0, -9.0, 0.0, 0.0,
            ],
        );
        let s1 = Complex::new(-0.1, (4.0f64 - 0.01).sqrt());
        let v = shape(&a, s1).unwrap();
        assert_eq!(v[0], Complex::new(1.0, 0.0));
        assert!(v[1].norm() < 1e-9, "{v:?}");
        let v = shape(&a, Complex::new(0.0, 3.0)).unwrap();
        assert_eq!(v[1], Complex::new(1.0, 0.0));
        assert!(v[0].norm() < 1e-9, "{v:?}");
    }
}
