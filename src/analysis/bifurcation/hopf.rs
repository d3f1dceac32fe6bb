//! Criticality of a Hopf point from the first Lyapunov coefficient (Kuznetsov, Elements of
//! Applied Bifurcation Theory, 3rd ed., eq. 3.20):
//!
//! ```text
//!   l1 = Re[ <p, C(q,q,qb)> - 2 <p, B(q, A^-1 B(q,qb))> + <p, B(qb, (2 i w I - A)^-1 B(q,q))> ] / (2 w)
//! ```
//!
//! with A q = i w q, A^T p = -i w p, <q, q> = 1, <p, q> = 1 (<x, y> = conj(x)^T y), and B, C
//! the second and third derivatives of the vector field at the equilibrium. l1 < 0: the
//! cycle is born stable on the unstable side (supercritical); l1 > 0: born unstable on the
//! stable side (subcritical).
//!
//! The field is the reduced state (free coordinates and their velocities) scaled as the
//! shooting scales it (positions by P0/k, angles by that over the body's half-extent,
//! velocities by those times w), so l1 is in 1/s per squared scale unit. For a model, B and
//! C are exact: the hyper-dual right-hand side ([`System::derivative_dual`], `HyperDual64`
//! for B(u, v), `HyperHyperDual64` for C(u, v, w)), so the stated error is a rounding bound
//! plus l1's change when the critical eigenvalue moves by its error (the eigenvectors of a
//! pair near coupling are ill-conditioned: about 1e-6 of l1 on case4-c30).
//! For any other [`Field`] ([`first_lyapunov_with`]) they are directional derivatives by
//! central differences along unit directions (the mixed terms by polarisation), at steps h
//! and 2h whose difference is the stated error.

use crate::analysis::cycle::model_flow::length_scale;
use crate::analysis::stability::{onset::eigenvector, Linearisation};
use crate::mechanics::System;
use crate::model::{Model, BODY_DOF};
use nalgebra::{Complex, DMatrix, DVector};
use num_dual::{HyperDual64, HyperHyperDual64};
use serde::Serialize;

type C64 = Complex<f64>;

/// A vector field about an equilibrium: `eval(x, out)` sets out = f(x0 + x) (x an offset).
pub trait Field {
    fn dim(&self) -> usize;
    fn eval(&self, x: &[f64], out: &mut [f64]);
}

impl<F: Fn(&[f64], &mut [f64])> Field for (usize, F) {
    fn dim(&self) -> usize {
        self.0
    }
    fn eval(&self, x: &[f64], out: &mut [f64]) {
        (self.1)(x, out)
    }
}

/// The first Lyapunov coefficient and its error estimate.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Lyapunov {
    pub value: f64,
    /// Exact forms: a rounding bound (1e3 eps times the terms' magnitudes) plus l1's change
    /// when the critical eigenvalue moves by its error; differences: |l1(h) - l1(2h)|.
    pub error: f64,
}

impl Lyapunov {
    /// `subcritical` (l1 > 0), `supercritical` (l1 < 0), or `undetermined` when |l1| is
    /// within its error.
    pub fn criticality(&self) -> &'static str {
        if self.value.abs() <= self.error {
            "undetermined"
        } else if self.value > 0.0 {
            "subcritical"
        } else {
            "supercritical"
        }
    }
}

/// The second and third derivatives of a field at the equilibrium, as real forms.
trait Forms {
    fn dim(&self) -> usize;
    /// B(u, v).
    fn b_real(&self, u: &[f64], v: &[f64]) -> Vec<f64>;
    /// [C(a,a,a), C(a,b,b), C(a,a,b), C(b,b,b)].
    fn c_parts(&self, a: &[f64], b: &[f64]) -> [Vec<f64>; 4];

    /// B(x, y) for complex x, y (bilinear, no conjugation).
    fn b(&self, x: &DVector<C64>, y: &DVector<C64>) -> DVector<C64> {
        let (xr, xi) = split(x);
        let (yr, yi) = split(y);
        let rr = self.b_real(&xr, &yr);
        let ii = self.b_real(&xi, &yi);
        let ri = self.b_real(&xr, &yi);
        let ir = self.b_real(&xi, &yr);
        DVector::from_fn(x.len(), |k, _| C64::new(rr[k] - ii[k], ri[k] + ir[k]))
    }

    /// C(q, q, conj(q)) = C(a,a,a) + C(a,b,b) + i (C(a,a,b) + C(b,b,b)) for q = a + i b.
    fn c_qqqb(&self, q: &DVector<C64>) -> DVector<C64> {
        let (a, b) = split(q);
        let [caaa, cabb, caab, cbbb] = self.c_parts(&a, &b);
        DVector::from_fn(q.len(), |k, _| C64::new(caaa[k] + cabb[k], caab[k] + cbbb[k]))
    }
}

/// Exact forms of a model's reduced, scaled field: `at(y, out)` evaluates the full
/// right-hand side over a dual scalar at the offset `y` (reduced, scaled).
struct Exact<F2, F3> {
    n: usize,
    second: F2,
    third: F3,
}

impl<F2, F3> Forms for Exact<F2, F3>
where
    F2: Fn(&[HyperDual64]) -> Vec<HyperDual64>,
    F3: Fn(&[HyperHyperDual64]) -> Vec<HyperHyperDual64>,
{
    fn dim(&self) -> usize {
        self.n
    }
    fn b_real(&self, u: &[f64], v: &[f64]) -> Vec<f64> {
        let x: Vec<HyperDual64> = (0..self.n)
            .map(|i| HyperDual64::new(0.0, u[i], v[i], 0.0))
            .collect();
        (self.second)(&x).iter().map(|d| d.eps1eps2).collect()
    }
    fn c_parts(&self, a: &[f64], b: &[f64]) -> [Vec<f64>; 4] {
        let c = |u: &[f64], v: &[f64], w: &[f64]| -> Vec<f64> {
            let x: Vec<HyperHyperDual64> = (0..self.n)
                .map(|i| HyperHyperDual64::new(0.0, u[i], v[i], w[i], 0.0, 0.0, 0.0, 0.0))
                .collect();
            (self.third)(&x).iter().map(|d| d.eps1eps2eps3).collect()
        };
        [c(a, a, a), c(a, b, b), c(a, a, b), c(b, b, b)]
    }
}

/// Directional derivatives of a field by central differences of step `h`.
struct Derivs<'a, F: Field> {
    f: &'a F,
    h: f64,
    f0: Vec<f64>,
}

impl<F: Field> Derivs<'_, F> {
    fn at(&self, w: &[f64], t: f64) -> Vec<f64> {
        let x: Vec<f64> = w.iter().map(|v| v * t).collect();
        let mut out = vec![0.0; self.f.dim()];
        self.f.eval(&x, &mut out);
        out
    }

    /// d^2/dt^2 f(t w) at 0: central differences along the unit direction, scaled back
    /// (the form is quadratic, so the stencil never leaves a ball of radius h).
    fn second(&self, w: &[f64]) -> Vec<f64> {
        let r = w.iter().map(|v| v * v).sum::<f64>().sqrt();
        if r == 0.0 {
            return vec![0.0; w.len()];
        }
        let u: Vec<f64> = w.iter().map(|v| v / r).collect();
        let h = self.h;
        let (p, m) = (self.at(&u, h), self.at(&u, -h));
        (0..p.len())
            .map(|i| r * r * (p[i] - 2.0 * self.f0[i] + m[i]) / (h * h))
            .collect()
    }

    /// d^3/dt^3 f(t w) at 0, likewise (stencil within radius 2h).
    fn third(&self, w: &[f64]) -> Vec<f64> {
        let r = w.iter().map(|v| v * v).sum::<f64>().sqrt();
        if r == 0.0 {
            return vec![0.0; w.len()];
        }
        let u: Vec<f64> = w.iter().map(|v| v / r).collect();
        let h = self.h;
        let (p1, p2, m1, m2) = (
            self.at(&u, h),
            self.at(&u, 2.0 * h),
            self.at(&u, -h),
            self.at(&u, -2.0 * h),
        );
        (0..p1.len())
            .map(|i| r * r * r * (p2[i] - 2.0 * p1[i] + 2.0 * m1[i] - m2[i]) / (2.0 * h * h * h))
            .collect()
    }
}

impl<F: Field> Forms for Derivs<'_, F> {
    fn dim(&self) -> usize {
        self.f.dim()
    }

    /// B(u, v) for real u, v by polarisation.
    fn b_real(&self, u: &[f64], v: &[f64]) -> Vec<f64> {
        let s: Vec<f64> = u.iter().zip(v).map(|(a, b)| a + b).collect();
        let d: Vec<f64> = u.iter().zip(v).map(|(a, b)| a - b).collect();
        let (bs, bd) = (self.second(&s), self.second(&d));
        bs.iter().zip(&bd).map(|(a, b)| (a - b) / 4.0).collect()
    }

    /// The mixed terms by polarisation of the cubic form c(x) = C(x, x, x).
    fn c_parts(&self, a: &[f64], b: &[f64]) -> [Vec<f64>; 4] {
        let comb = |s: f64, t: f64| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| s * x + t * y).collect()
        };
        let caaa = self.third(a);
        let cbbb = self.third(b);
        // C(a,b,b) = [c(a+2b) + c(a-2b) - 2 c(a)] / 24; C(a,a,b) = [c(2a+b) - c(2a-b) - 2 c(b)] / 24.
        let (c1, c2) = (self.third(&comb(1.0, 2.0)), self.third(&comb(1.0, -2.0)));
        let (c3, c4) = (self.third(&comb(2.0, 1.0)), self.third(&comb(2.0, -1.0)));
        let cabb = (0..a.len()).map(|k| (c1[k] + c2[k] - 2.0 * caaa[k]) / 24.0).collect();
        let caab = (0..a.len()).map(|k| (c3[k] - c4[k] - 2.0 * cbbb[k]) / 24.0).collect();
        [caaa, cabb, caab, cbbb]
    }
}

fn split(x: &DVector<C64>) -> (Vec<f64>, Vec<f64>) {
    (
        x.iter().map(|z| z.re).collect(),
        x.iter().map(|z| z.im).collect(),
    )
}

fn dot(p: &DVector<C64>, x: &DVector<C64>) -> C64 {
    p.iter().zip(x.iter()).map(|(a, b)| a.conj() * b).sum()
}

/// l1 of `f` (dimension n, equilibrium at offset 0) whose Jacobian `a` has the critical
/// eigenvalue `s` (nearly i w), with difference step `h`.
pub fn first_lyapunov_with(f: &impl Field, a: &DMatrix<f64>, s: C64, h: f64) -> Result<f64, String> {
    let mut f0 = vec![0.0; f.dim()];
    f.eval(&vec![0.0; f.dim()], &mut f0);
    l1_of(&Derivs { f, h, f0 }, a, s).map(|(l1, _)| l1)
}

/// l1 from the forms `d` and the Jacobian `a` at the critical eigenvalue `s`, and the sum
/// of its terms' magnitudes (for a rounding bound).
fn l1_of(d: &impl Forms, a: &DMatrix<f64>, s: C64) -> Result<(f64, f64), String> {
    let n = d.dim();
    let omega = s.im;
    if !(omega > 0.0) {
        return Err("the critical eigenvalue is not oscillating".into());
    }
    let q = eigenvector(a, s).ok_or("no eigenvector at the Hopf point")?;
    let mut p = eigenvector(&a.transpose(), s.conj()).ok_or("no adjoint eigenvector")?;
    let pq = dot(&p, &q);
    if pq.norm() < 1e-14 {
        return Err("the adjoint and direct eigenvectors are orthogonal (a double eigenvalue)".into());
    }
    p /= pq.conj();
    let qb = q.map(|z| z.conj());
    let ac = a.map(|x| C64::new(x, 0.0));
    let lu = ac.clone().lu();
    let b_qqb = d.b(&q, &qb);
    let r = lu.solve(&b_qqb).ok_or("the Jacobian is singular at the Hopf point")?;
    let mut m2 = -ac;
    for i in 0..n {
        m2[(i, i)] += C64::new(0.0, 2.0 * omega);
    }
    let b_qq = d.b(&q, &q);
    let r2 = m2.lu().solve(&b_qq).ok_or("2 i w is an eigenvalue (a 1:2 resonance)")?;
    let t1 = dot(&p, &d.c_qqqb(&q));
    let t2 = dot(&p, &d.b(&q, &r));
    let t3 = dot(&p, &d.b(&qb, &r2));
    let l1 = (t1 - t2 * 2.0 + t3).re / (2.0 * omega);
    let size = (t1.norm() + 2.0 * t2.norm() + t3.norm()) / (2.0 * omega);
    if l1.is_finite() {
        Ok((l1, size))
    } else {
        Err("non-finite first Lyapunov coefficient".into())
    }
}

/// [`first_lyapunov_with`] at steps h and 2h: the value at h and their difference.
pub fn first_lyapunov_of(f: &impl Field, a: &DMatrix<f64>, s: C64, h: f64) -> Result<Lyapunov, String> {
    let v1 = first_lyapunov_with(f, a, s, h)?;
    let v2 = first_lyapunov_with(f, a, s, 2.0 * h)?;
    Ok(Lyapunov {
        value: v1,
        error: (v1 - v2).abs(),
    })
}

/// Difference step of [`first_lyapunov_by_differences`] in scale units (P0/k, 100 um in the paper's set): the third
/// derivative's stencil reaches 2h = 4 um (8 um at the check step 2h), inside the contact
/// compressions of the bundled scenes at their Hopf points (~30 um) by more than 20 times the
/// smooth switch's width 1/sigma = 1 um, and its rounding (eps |f| / h^3) stays near 1e-9
/// of l1's scale there.
pub const LYAPUNOV_STEP: f64 = 2e-2;
/// The first Lyapunov coefficient of `model` at the Hopf equilibrium `lin`, critical
/// eigenvalue `s` (1/s, of `lin.matrix`), from the exact forms.
pub fn first_lyapunov(model: &Model, lin: &Linearisation, s: C64) -> Result<Lyapunov, String> {
    lyapunov_of_model(model, lin, s, true)
}

/// [`first_lyapunov`] by central differences at [`LYAPUNOV_STEP`] and twice it (the check
/// of the exact forms in the tests).
pub fn first_lyapunov_by_differences(model: &Model, lin: &Linearisation, s: C64) -> Result<Lyapunov, String> {
    lyapunov_of_model(model, lin, s, false)
}

fn lyapunov_of_model(model: &Model, lin: &Linearisation, s: C64, exact: bool) -> Result<Lyapunov, String> {
    let sys = System::with_friction(model, model.friction);
    let engaged: Vec<bool> = sys.engaged(&lin.state);
    let coords = &lin.coords;
    let n = coords.len();
    let l = length_scale(model);
    let mut scale = vec![0.0; 2 * n];
    for (i, &(b, k)) in coords.iter().enumerate() {
        let size = if k == 2 {
            l / model.bodies[b]
                .half_width
                .max(model.bodies[b].half_height)
                .max(1e-3)
        } else {
            l
        };
        scale[i] = size;
        scale[n + i] = size * s.im.abs().max(1.0);
    }
    let idx = |i: usize| {
        let (b, k) = coords[i % n];
        BODY_DOF * b + k + if i >= n { 3 } else { 0 }
    };
    // The reduced, scaled field over a dual scalar at the offset x.
    fn field<D: crate::laws::Scalar>(
        sys: &System,
        state: &[f64],
        engaged: &[bool],
        scale: &[f64],
        idx: &dyn Fn(usize) -> usize,
        x: &[D],
    ) -> Vec<D> {
        let mut y: Vec<D> = state.iter().map(|&v| D::from(v)).collect();
        for (i, xi) in x.iter().enumerate() {
            y[idx(i)] += *xi * scale[i];
        }
        let mut dy = vec![D::zero(); y.len()];
        sys.derivative_dual(&y, engaged, &mut dy);
        (0..x.len()).map(|i| dy[idx(i)] / scale[i]).collect()
    }
    let a = DMatrix::from_fn(2 * n, 2 * n, |i, j| lin.matrix[(i, j)] * scale[j] / scale[i]);
    if !exact {
        let plain = (2 * n, |x: &[f64], out: &mut [f64]| {
            out.copy_from_slice(&field(&sys, &lin.state, &engaged, &scale, &idx, x))
        });
        return first_lyapunov_of(&plain, &a, s, LYAPUNOV_STEP);
    }
    let forms = Exact {
        n: 2 * n,
        second: |x: &[HyperDual64]| field(&sys, &lin.state, &engaged, &scale, &idx, x),
        third: |x: &[HyperHyperDual64]| field(&sys, &lin.state, &engaged, &scale, &idx, x),
    };
    let (value, size) = l1_of(&forms, &a, s)?;
    // The eigenvectors near a coupling are ill-conditioned: l1 moved by an eigenvalue error
    // of |Re s| (the root's residual), at least 1e-10 |s|, is part of the bound.
    let shift = s.re.abs().max(1e-10 * s.norm());
    let (moved, _) = l1_of(&forms, &a, s + C64::new(shift, 0.0))?;
    Ok(Lyapunov {
        value,
        error: 1e3 * f64::EPSILON * size + (moved - value).abs(),
    })
}

/// [`first_lyapunov`] at the eigenvalue of `lin` nearest i 2 pi `frequency_hz`.
pub fn lyapunov_at(model: &Model, lin: &Linearisation, frequency_hz: f64) -> Result<Lyapunov, String> {
    let target = C64::new(0.0, 2.0 * std::f64::consts::PI * frequency_hz);
    let s = crate::analysis::stability::eigenvalues(&lin.matrix)
        .map_err(|e| e.to_string())?
        .into_iter()
        .min_by(|a, b| (a - target).norm().total_cmp(&(b - target).norm()))
        .ok_or("no eigenvalues")?;
    first_lyapunov(model, lin, s)
}
