//! Dormand-Prince 8(5,3) (DOP853) of Hairer, Norsett & Wanner, as in Hairer's `dop853.f`:
//! 12 stages (FSAL), the combined 5th/3rd-order error estimate, step-size control with
//! fac1 = 0.333, fac2 = 6, safety 0.9, beta = 0, Hairer's HINIT, and the 7th-order dense
//! output (CONTD8), which costs 3 extra stages per accepted step.
//!
//! Cost per step: 11 RHS evaluations per attempt, plus 1 (the next step's first stage) and
//! 3 (dense output) per accepted step. The dense stages are computed eagerly because the ODE
//! backend samples or checks events in (almost) every step.

mod coefficients;

use super::embedded::{Attempt, Control, Embedded, Pair};
use super::integrator::all_finite;
use coefficients::{A, BHH, B_ROW, C, D, E5};
use nalgebra::SVector;

/// sum_j w_j k_j over a sparse coefficient row.
#[inline(always)]
fn combine<const N: usize>(k: &[SVector<f64, N>; 16], row: &[(usize, f64)]) -> SVector<f64, N> {
    let mut acc = SVector::<f64, N>::zeros();
    for &(j, w) in row {
        acc += k[j] * w;
    }
    acc
}

/// Dormand-Prince 8(5,3) with Hairer's step-size control and 7th-order dense output; on
/// case 3 it needs fewer RHS evaluations than `Dopri5` from a force accuracy of about
/// 1e-4 P0 down (benches/dop853.rs). Error norm: RMS of
/// err_i / (atol + rtol max(|y0_i|, |y1_i|)), combined from the 5th- and 3rd-order estimates
/// as in dop853.f.
pub type Dop853<const N: usize> = Embedded<N, Dp853<N>>;

/// The stages and dense coefficients of DOP853's last trial and accepted step.
pub struct Dp853<const N: usize> {
    /// Stages of the last trial: 0..=11 the step, 12 the FSAL stage, 13..=15 dense only.
    k: [SVector<f64, N>; 16],
    /// Dense output coefficients of the last accepted step (CONTD8 layout).
    cont: [SVector<f64, N>; 8],
}

impl<const N: usize> Pair<N> for Dp853<N> {
    const ORDER: f64 = 8.0;
    // dop853.f with its default parameters: beta = 0 (no PI term), error exponent 1/8.
    const CONTROL: Control = Control {
        safe: 0.9,
        fac_min: 0.333,
        fac_max: 6.0,
        beta: 0.0,
        expo1: 1.0 / 8.0,
    };

    fn new(y0: &SVector<f64, N>) -> Self {
        let zero = SVector::<f64, N>::zeros();
        let mut cont = [zero; 8];
        cont[0] = *y0;
        Dp853 {
            k: [zero; 16],
            cont,
        }
    }

    #[inline(always)]
    fn trial<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        a: &Attempt<'_, N>,
        evals: &mut u64,
    ) -> Option<(SVector<f64, N>, f64, SVector<f64, N>)> {
        let (t0, y0, k1, hd, t_new) = (a.t0, a.y0, a.k1, a.hd, a.t_new);
        let k = &mut self.k;
        k[0] = *k1;
        for s in 1..B_ROW {
            let ys = y0 + combine(k, A[s]) * hd;
            let ts = if C[s] == 1.0 { t_new } else { t0 + C[s] * hd };
            k[s] = f(ts, &ys);
        }
        *evals += (B_ROW - 1) as u64;
        let incr = combine(k, A[B_ROW]);
        let y1 = y0 + incr * hd;

        // Error as in dop853.f: |h| e5^2 / sqrt(N (e5^2 + 0.01 e3^2)), the 5th-order estimate
        // scaled down where the 3rd-order one is larger, so that it behaves as O(h^8).
        let e5 = combine(k, &E5);
        let e3 = incr - combine(k, &BHH);
        let (mut s5, mut s3) = (0.0, 0.0);
        for i in 0..N {
            let sk = a.scale(i, &y1);
            s5 += (e5[i] / sk).powi(2);
            s3 += (e3[i] / sk).powi(2);
        }
        let deno = s5 + 0.01 * s3;
        let deno = if deno > 0.0 { deno } else { 1.0 };
        let err = hd.abs() * s5 * (1.0 / (N.max(1) as f64 * deno)).sqrt();
        if !err.is_finite() || !all_finite(&y1) {
            return None;
        }
        if err > 1.0 {
            return Some((y1, err, k[B_ROW]));
        }
        k[B_ROW] = f(t_new, &y1);
        *evals += 1;
        if !all_finite(&k[B_ROW]) {
            return None;
        }
        // Dense output (CONTD8): three more stages, then the polynomial's coefficients.
        for s in B_ROW + 1..16 {
            let ys = y0 + combine(k, A[s]) * hd;
            k[s] = f(t0 + C[s] * hd, &ys);
        }
        *evals += 3;
        let ydiff = y1 - y0;
        let bspl = k[0] * hd - ydiff;
        self.cont = [
            *y0,
            ydiff,
            bspl,
            ydiff - k[B_ROW] * hd - bspl,
            combine(k, &D[0]) * hd,
            combine(k, &D[1]) * hd,
            combine(k, &D[2]) * hd,
            combine(k, &D[3]) * hd,
        ];
        Some((y1, err, k[B_ROW]))
    }

    #[inline(always)]
    fn dense(&self, s: f64) -> SVector<f64, N> {
        let s1 = 1.0 - s;
        let c = &self.cont;
        let par = c[4] + (c[5] + (c[6] + c[7] * s) * s1) * s;
        c[0] + (c[1] + (c[2] + (c[3] + par * s1) * s) * s1) * s
    }
}
