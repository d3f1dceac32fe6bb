//! The onset of an instability between two parameter values, located as the root of a
//! smooth function of the parameter (not by bisection on a stability flag, which flickers
//! where the growth rate is within its own error of zero).
//!
//! - **Crossing** (any damped system): the critical pair s = sigma + i omega crosses the
//!   imaginary axis, a simple root of sigma(p). The pair is tracked by continuity (the
//!   eigenvalue nearest the one predicted from the evaluations nearest in p, ties broken by
//!   the overlap of the mode shapes), not as "the largest real part", and the root is found
//!   by Brent's method on the exact eigenvalues of the linearisation.
//! - **Coupling** (undamped, Coulomb friction: A = [[0, I], [K, 0]], s^2 = kappa, the
//!   eigenvalues of K): sigma grows like sqrt(p - p_c) and has no simple root; the onset is
//!   where two kappa collide, the root of the pair's discriminant D = (kappa_1 - kappa_2)^2,
//!   real and smooth, positive while the two frequencies are apart and negative once they
//!   have merged into a complex pair.
//!
//! The error bound is the final bracket plus the root's sensitivity to the eigenvalue's own
//! error: (error of sigma or D) / |slope|, the error being the Richardson difference of the
//! Jacobians of steps h and 2h (zero for an exact Jacobian) plus the rounding of the
//! eigenvalue (its condition number times eps times the balanced matrix' norm).

mod jacobian;

pub use jacobian::richardson;

use super::{balance, eigenvalues_general, Linearisation, StabilityError};
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

/// How an equilibrium loses (or regains) stability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum OnsetKind {
    /// A complex pair crosses the imaginary axis: a simple root of Re(s) (a Hopf point).
    Crossing,
    /// Two frequencies of an undamped system merge (a double eigenvalue): the root of the
    /// pair's discriminant.
    Coupling,
}

impl std::fmt::Display for OnsetKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            OnsetKind::Crossing => "crossing",
            OnsetKind::Coupling => "coupling",
        })
    }
}

/// A located onset.
#[derive(Clone, Debug, Serialize)]
pub struct Root {
    pub param: f64,
    /// Bound on |param - true root|: `bracket` + `eigen_part`.
    pub bound: f64,
    /// Width of the final bracket of the root finder.
    pub bracket: f64,
    /// The eigenvalue's (or discriminant's) error bound divided by the slope.
    pub eigen_part: f64,
    pub kind: OnsetKind,
    /// Frequency of the critical pair at the root, Hz.
    pub frequency_hz: f64,
    /// `increasing` or `decreasing`: the side where the tracked pair is unstable.
    pub unstable_for: &'static str,
    /// Evaluations of the linearisation used.
    pub evaluations: usize,
}

/// Root-finder tolerance on the parameter: this times max(|p|, bracket scale).
const XTOL: f64 = 4.0 * f64::EPSILON;
/// Bound on Brent iterations (each is one linearisation).
const MAX_ITER: usize = 200;

/// One evaluation of the tracked quantity.
#[derive(Clone, Debug)]
struct Eval {
    p: f64,
    /// The tracked eigenvalue (crossing) or the pair's centre kappa (coupling, im 0).
    s: Complex<f64>,
    /// Displacement shape of the tracked mode (crossing).
    shape: Vec<Complex<f64>>,
    /// sigma (crossing) or D / centre^2 (coupling).
    g: f64,
}

/// The reduced stiffness block K of an undamped linearisation, if it is one.
fn stiffness(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows() / 2;
    let structured = a.nrows() == 2 * n
        && n > 0
        && (0..n).all(|i| {
            (0..n).all(|j| {
                a[(i, j)] == 0.0
                    && a[(i, n + j)] == if i == j { 1.0 } else { 0.0 }
                    && a[(n + i, n + j)] == 0.0
            })
        });
    structured.then(|| a.view((n, 0), (n, n)).clone_owned())
}

/// Eigenvector of `a` for the eigenvalue `s` by inverse iteration (unit 2-norm).
pub fn eigenvector(a: &DMatrix<f64>, s: Complex<f64>) -> Option<DVector<Complex<f64>>> {
    let n = a.nrows();
    let scale = s.norm().max(a.amax()).max(f64::MIN_POSITIVE);
    let shift = s + Complex::new(1e-12 * scale, 1e-12 * scale);
    let mut b = a.map(|x| Complex::new(x, 0.0));
    for i in 0..n {
        b[(i, i)] -= shift;
    }
    let lu = b.lu();
    let mut x = DVector::from_fn(n, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.05 * i as f64));
    for _ in 0..3 {
        x = lu.solve(&x)?;
        let m = x.norm();
        if !(m.is_finite() && m > 0.0) {
            return None;
        }
        x /= Complex::new(m, 0.0);
    }
    Some(x)
}

/// Condition number of the simple eigenvalue `s` of `a`: 1 / |w^H v| for unit right and
/// left eigenvectors (infinite when either cannot be found).
pub fn condition(a: &DMatrix<f64>, s: Complex<f64>) -> f64 {
    let (Some(v), Some(u)) = (eigenvector(a, s), eigenvector(&a.transpose(), s)) else {
        return f64::INFINITY;
    };
    // Left eigenvector w = conj(u): w^H v = u^T v.
    let d: Complex<f64> = u.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
    1.0 / d.norm()
}

/// The onset between `a` and `b`, where `lin_at(p)` gives the linearisation at parameter p
/// and the equilibrium is stable at one end and unstable at the other. Coupling when both
/// ends are undamped, crossing otherwise. The error names why no root was found (the
/// tracked pair does not change sign, an evaluation fails).
pub fn locate<F>(mut lin_at: F, a: f64, b: f64) -> Result<(Root, Linearisation), String>
where
    F: FnMut(f64) -> Result<Linearisation, String>,
{
    let la = lin_at(a)?;
    let lb = lin_at(b)?;
    let coupling = la.undamped
        && lb.undamped
        && stiffness(&la.matrix).is_some()
        && stiffness(&lb.matrix).is_some();
    let mut t = Tracker {
        coupling,
        known: Vec::new(),
    };
    let (ea, eb) = (t.start(&la)?, t.start(&lb)?);
    // Start the tracking from the unstable end (its pair is the one that crosses).
    let unstable_a = if coupling { ea.1 < eb.1 } else { ea.1 > eb.1 };
    let (first, pfirst, second, lfirst, lsecond) = if unstable_a {
        (ea, a, b, &la, &lb)
    } else {
        (eb, b, a, &lb, &la)
    };
    let e0 = t.seed(pfirst, lfirst, first.0)?;
    t.known.push(e0);
    let e1 = t.eval(second, lsecond)?;
    t.known.push(e1);
    let mut evals = 2;
    let mut f = |t: &mut Tracker, p: f64| -> Result<f64, String> {
        evals += 1;
        let lin = lin_at(p)?;
        let e = t.eval(p, &lin)?;
        let g = e.g;
        t.known.push(e);
        Ok(g)
    };
    let (ga, gb) = (t.g_at(a), t.g_at(b));
    if ga == 0.0 || gb == 0.0 || ga.signum() == gb.signum() {
        return Err(format!(
            "the critical pair's {} does not change sign between {a} and {b} ({ga:.3e}, {gb:.3e})",
            if coupling { "discriminant" } else { "growth rate" }
        ));
    }
    let (root, bracket) = brent(&mut t, &mut f, a, b, ga, gb)?;
    // Slope: central differences well above the root finder's resolution, and the secant
    // over the whole bracket; the smaller (the larger bound) is used.
    let d = 1e-3 * (b - a).abs();
    let gp = f(&mut t, root + d)?;
    let gm = f(&mut t, root - d)?;
    let slope = ((gp - gm) / (2.0 * d)).abs().min(((gb - ga) / (b - a)).abs());
    let lin = lin_at(root)?;
    let e = t.eval(root, &lin)?;
    let err = t.error(&lin, &e)?;
    let eigen_part = if slope > 0.0 { err / slope } else { f64::INFINITY };
    // The unstable side is where the tracked pair's end is unstable.
    let unstable_end = if unstable_a { a } else { b };
    let other_end = if unstable_a { b } else { a };
    let increasing = unstable_end > other_end;
    let omega = if coupling {
        (-e.s.re).max(0.0).sqrt()
    } else {
        e.s.im.abs()
    };
    let root_out = Root {
        param: root,
        bound: bracket + eigen_part,
        bracket,
        eigen_part,
        kind: if coupling {
            OnsetKind::Coupling
        } else {
            OnsetKind::Crossing
        },
        frequency_hz: omega / (2.0 * std::f64::consts::PI),
        unstable_for: if increasing { "increasing" } else { "decreasing" },
        evaluations: evals + 1,
    };
    Ok((root_out, lin))
}

/// Brent's method on `f` over [a, b] (f(a) = fa, f(b) = fb of opposite signs): the root and
/// the final bracket width.
fn brent<F>(
    t: &mut Tracker,
    f: &mut F,
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
) -> Result<(f64, f64), String>
where
    F: FnMut(&mut Tracker, f64) -> Result<f64, String>,
{
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    let (mut c, mut fc) = (a, fa);
    let (mut d, mut e) = (b - a, b - a);
    for _ in 0..MAX_ITER {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = XTOL * b.abs().max((b - c).abs()) + f64::MIN_POSITIVE;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return Ok((b, if fb == 0.0 { 0.0 } else { (c - b).abs() }));
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(t, b)?;
    }
    Err(format!(
        "the root finder did not converge in {MAX_ITER} iterations (bracket {:.3e})",
        (b - c).abs()
    ))
}

/// The tracked pair over the evaluations so far.
struct Tracker {
    coupling: bool,
    known: Vec<Eval>,
}

/// Candidates at one parameter value: (eigenvalue or pair centre, g).
fn candidates(coupling: bool, lin: &Linearisation) -> Result<Vec<(Complex<f64>, f64)>, String> {
    if coupling {
        let k = stiffness(&lin.matrix).ok_or("the linearisation is not undamped")?;
        let mut kap = eigenvalues_general(&k).map_err(|e| e.to_string())?;
        kap.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
        let tiny = 1e-14 * kap.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let mut out = Vec::new();
        // Complex pairs (once, by their member with Im > 0) and neighbouring real values.
        let real: Vec<f64> = kap.iter().filter(|z| z.im.abs() <= tiny).map(|z| z.re).collect();
        for z in kap.iter().filter(|z| z.im > tiny) {
            let c = z.re;
            out.push((Complex::new(c, 0.0), -4.0 * z.im * z.im / (c * c)));
        }
        for w in real.windows(2) {
            let c = 0.5 * (w[0] + w[1]);
            let d = w[1] - w[0];
            out.push((Complex::new(c, 0.0), d * d / (c * c)));
        }
        Ok(out)
    } else {
        let eigs = super::eigenvalues(&lin.matrix).map_err(|e: StabilityError| e.to_string())?;
        let radius = eigs.iter().map(|z| z.norm()).fold(0.0, f64::max);
        Ok(eigs
            .into_iter()
            .filter(|z| z.im > 1e-12 * radius)
            .map(|z| (z, z.re))
            .collect())
    }
}

impl Tracker {
    /// The most unstable candidate at an end: (index, g).
    fn start(&self, lin: &Linearisation) -> Result<(usize, f64), String> {
        let c = candidates(self.coupling, lin)?;
        let key = |g: f64| if self.coupling { -g } else { g };
        c.iter()
            .enumerate()
            .max_by(|x, y| key(x.1 .1).total_cmp(&key(y.1 .1)))
            .map(|(i, z)| (i, z.1))
            .ok_or_else(|| "no oscillating mode to track".to_string())
    }

    fn seed(&self, p: f64, lin: &Linearisation, i: usize) -> Result<Eval, String> {
        let c = candidates(self.coupling, lin)?;
        let (s, g) = c[i];
        Ok(Eval {
            p,
            s,
            shape: self.shape(lin, s),
            g,
        })
    }

    fn shape(&self, lin: &Linearisation, s: Complex<f64>) -> Vec<Complex<f64>> {
        if self.coupling {
            return Vec::new();
        }
        super::shapes::shape(&lin.matrix, s).unwrap_or_default()
    }

    /// The value predicted at `p` from the two known evaluations nearest to it.
    fn predict(&self, p: f64) -> (Complex<f64>, &Eval) {
        let mut near: Vec<&Eval> = self.known.iter().collect();
        near.sort_by(|x, y| (x.p - p).abs().total_cmp(&(y.p - p).abs()));
        let e0 = near[0];
        match near.get(1) {
            Some(e1) if e1.p != e0.p => {
                let w = (p - e0.p) / (e1.p - e0.p);
                (e0.s + (e1.s - e0.s) * w, e0)
            }
            _ => (e0.s, e0),
        }
    }

    /// The tracked pair at `p`.
    fn eval(&self, p: f64, lin: &Linearisation) -> Result<Eval, String> {
        let c = candidates(self.coupling, lin)?;
        let (pred, nearest) = self.predict(p);
        let mut order: Vec<usize> = (0..c.len()).collect();
        order.sort_by(|&i, &j| (c[i].0 - pred).norm().total_cmp(&(c[j].0 - pred).norm()));
        let mut pick = *order.first().ok_or("the tracked pair disappeared")?;
        // Two candidates about as near: the one whose mode shape continues the nearest's.
        if !self.coupling && order.len() > 1 {
            let (d0, d1) = ((c[order[0]].0 - pred).norm(), (c[order[1]].0 - pred).norm());
            if d1 < 2.0 * d0 && !nearest.shape.is_empty() {
                let ov = |i: usize| overlap(&self.shape(lin, c[i].0), &nearest.shape);
                if ov(order[1]) > ov(order[0]) {
                    pick = order[1];
                }
            }
        }
        let (s, g) = c[pick];
        Ok(Eval {
            p,
            s,
            shape: self.shape(lin, s),
            g,
        })
    }

    fn g_at(&self, p: f64) -> f64 {
        self.known
            .iter()
            .find(|e| e.p == p)
            .map_or(f64::NAN, |e| e.g)
    }

    /// Error bound of g at the root: the first-order effect of a Jacobian error bounded
    /// componentwise by `matrix_error` (zero for the exact Jacobian, a Richardson estimate
    /// for a custom law without partials) plus the exact Jacobian's own rounding (4 eps of
    /// each entry, componentwise), plus the eigenvalue's rounding in the Schur decomposition.
    fn error(&self, lin: &Linearisation, e: &Eval) -> Result<f64, String> {
        let eps = f64::EPSILON;
        let ea = &lin.matrix_error + lin.matrix.abs() * (4.0 * eps);
        if self.coupling {
            let k = stiffness(&lin.matrix).ok_or("not undamped")?;
            let n = k.nrows();
            let ek = ea.view((n, 0), (n, n)).clone_owned();
            let c = e.s.re;
            let mut kap = eigenvalues_general(&k).map_err(|e| e.to_string())?;
            // The pair: the two nearest the centre; the others are simple and well separated.
            kap.sort_by(|x, y| (x - e.s).norm().total_cmp(&(y - e.s).norm()));
            let others = &kap[2.min(kap.len())..];
            let sum: Complex<f64> = kap.iter().take(2).sum();
            let prod: Complex<f64> = kap.iter().take(2).product();
            let mut ds = (0..n).map(|i| ek[(i, i)]).sum::<f64>();
            let kinv = k.clone().try_inverse().ok_or("singular stiffness block")?;
            let mut dp_rel: f64 = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| kinv[(j, i)].abs() * ek[(i, j)])
                .sum();
            for &z in others {
                let dz = first_order(&k, &ek, z);
                ds += dz;
                dp_rel += dz / z.norm();
            }
            let dd = 2.0 * sum.norm() * ds + 4.0 * prod.norm() * dp_rel;
            let norm = balance(&k).norm();
            let round = 16.0 * n as f64 * eps * norm * c.abs();
            Ok((dd + round) / (c * c))
        } else {
            let b = balance(&lin.matrix);
            let cond = condition(&b, e.s);
            let n = b.nrows() as f64;
            Ok(first_order(&lin.matrix, &ea, e.s) + cond * n * eps * b.norm())
        }
    }
}

/// Bound on the first-order change of the simple eigenvalue `s` of `a` under a perturbation
/// bounded componentwise by `e`: |w|^T e |v| / |w^H v| (infinite without eigenvectors).
fn first_order(a: &DMatrix<f64>, e: &DMatrix<f64>, s: Complex<f64>) -> f64 {
    let (Some(v), Some(u)) = (eigenvector(a, s), eigenvector(&a.transpose(), s)) else {
        return f64::INFINITY;
    };
    let d: Complex<f64> = u.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
    let n = a.nrows();
    let mut num = 0.0;
    for i in 0..n {
        for j in 0..n {
            num += u[i].norm() * e[(i, j)] * v[j].norm();
        }
    }
    num / d.norm()
}

/// |<u, v>| / (|u| |v|) of two mode shapes (0 when either is missing).
fn overlap(u: &[Complex<f64>], v: &[Complex<f64>]) -> f64 {
    if u.len() != v.len() || u.is_empty() {
        return 0.0;
    }
    let d: Complex<f64> = u.iter().zip(v).map(|(a, b)| a.conj() * b).sum();
    let nu: f64 = u.iter().map(|a| a.norm_sqr()).sum::<f64>().sqrt();
    let nv: f64 = v.iter().map(|a| a.norm_sqr()).sum::<f64>().sqrt();
    d.norm() / (nu * nv)
}
