//! Tests of the analyses: complex eigenvalues, spectra, sweeps, plots.

use nalgebra::{Complex, DMatrix};
use squeal::analysis::stability;
use squeal::Scene;
use std::path::Path;

/// The normalised 2-DOF mode-coupling model of Hoffmann et al. (2002): x'' + K x = 0 with
/// K = [[2, 1], [1 - D, 2]] (unit masses and stiffnesses, a symmetric coupling 1 and a
/// friction-induced non-symmetric term -D). Eigenvalues: s^2 = -2 -+ sqrt(1 - D).
fn hoffmann(d: f64) -> DMatrix<f64> {
    let k = [[2.0, 1.0], [1.0 - d, 2.0]];
    let mut a = DMatrix::zeros(4, 4);
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i, j)] = -k[i][j];
        }
    }
    a
}

fn hoffmann_closed_form(d: f64) -> Vec<Complex<f64>> {
    let root = Complex::new(1.0 - d, 0.0).sqrt();
    let mut v = Vec::new();
    for s2 in [Complex::new(-2.0, 0.0) + root, Complex::new(-2.0, 0.0) - root] {
        let s = s2.sqrt();
        v.push(s);
        v.push(-s);
    }
    v
}

#[test]
fn hoffmann_eigenvalues_match_the_closed_form() {
    for &d in &[0.0, 0.3, 0.9, 0.99, 1.0, 1.01, 1.5, 3.0, 10.0] {
        let got = stability::eigenvalues(&hoffmann(d)).unwrap();
        let want = hoffmann_closed_form(d);
        for w in &want {
            let err = got.iter().map(|g| (g - w).norm()).fold(f64::INFINITY, f64::min);
            eprintln!("D = {d}: closed form {w}, error {err:e}");
            assert!(err < 1e-9, "D = {d}: eigenvalue {w} missed by {err:e} (got {got:?})");
        }
    }
}

/// The general (unstructured) Schur route on the same matrices: simple eigenvalues to
/// 1e-9; at the defective double eigenvalue D = 1 a general eigensolver can only reach
/// ~sqrt(eps) (measured 8.0e-9), so there it is checked against that bound, 2e-8. This is
/// why [`stability::eigenvalues`] solves undamped systems in half size.
#[test]
fn hoffmann_general_schur_route() {
    for &d in &[0.0, 0.3, 0.9, 0.99, 1.0, 1.01, 1.5, 3.0, 10.0] {
        let got = stability::eigenvalues_general(&hoffmann(d)).unwrap();
        let tol = if d == 1.0 { 2e-8 } else { 1e-9 };
        for w in &hoffmann_closed_form(d) {
            let err = got.iter().map(|g| (g - w).norm()).fold(f64::INFINITY, f64::min);
            assert!(err < tol, "D = {d}: eigenvalue {w} missed by {err:e}");
        }
    }
}

#[test]
fn hoffmann_flutters_beyond_d_1() {
    for &(d, unstable) in &[(0.5, false), (1.0, false), (1.2, true), (4.0, true)] {
        let e = stability::eigenvalues(&hoffmann(d)).unwrap();
        let (g, _, u, mech, _) = stability::classify(&e);
        assert_eq!(u, unstable, "D = {d}: growth {g}");
        if unstable {
            assert_eq!(mech, Some(stability::Mechanism::ModeCoupling));
            // s^2 = -2 - i sqrt(D - 1): growth rate Re sqrt(-2 + i sqrt(D - 1)).
            let want = Complex::new(-2.0, (d - 1.0f64).sqrt()).sqrt().re.abs();
            assert!((g - want).abs() < 1e-12, "D = {d}: growth {g} vs {want}");
        }
    }
}
