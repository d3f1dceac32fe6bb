//! Dormand-Prince 8(5,3) (DOP853) of Hairer, Norsett & Wanner, as in Hairer's `dop853.f`:
//! 12 stages (FSAL), the combined 5th/3rd-order error estimate, step-size control with
//! fac1 = 0.333, fac2 = 6, safety 0.9, beta = 0, Hairer's HINIT, and the 7th-order dense
//! output (CONTD8), which costs 3 extra stages per accepted step.
//!
//! Cost per step: 11 RHS evaluations per attempt, plus 1 (the next step's first stage) and
//! 3 (dense output) per accepted step. The dense stages are computed eagerly because the ODE
//! backend samples or checks events in (almost) every step.

mod coefficients;

use super::integrator::{Options, Stats, StepError, Stepper};
use coefficients::{A, BHH, B_ROW, C, D, E5};
use nalgebra::SVector;

// Step-size control of dop853.f with its default parameters.
/// Safety factor.
const SAFE: f64 = 0.9;
/// Smallest step-size ratio h_new/h.
const FAC1: f64 = 0.333;
/// Largest step-size ratio h_new/h.
const FAC2: f64 = 6.0;
/// Exponent of the error in the controller: 1/8 (beta = 0, no PI term).
const EXPO1: f64 = 1.0 / 8.0;
/// Relative floor on |h| with respect to |t|, as for `Dopri5`.
const H_REL_FLOOR: f64 = 1e-14;

#[inline]
fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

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
pub struct Dop853<const N: usize> {
    opts: Options,
    t: f64,
    y: SVector<f64, N>,
    /// Derivative at (t, y) (FSAL stage); valid only if `k1_valid`.
    k1: SVector<f64, N>,
    k1_valid: bool,
    t_prev: f64,
    /// Magnitude of the next step to try; `None` until chosen.
    h: Option<f64>,
    /// Dense output coefficients of the last accepted step (CONTD8 layout).
    cont: [SVector<f64, N>; 8],
    /// Signed size of the last accepted step (0 when there is no dense data).
    h_dense: f64,
    stats: Stats,
}

impl<const N: usize> Dop853<N> {
    /// Create a stepper at (t0, y0); no RHS evaluation happens until the first `step`.
    /// `opts.h_init` (if set) is the magnitude of the first trial step.
    pub fn new(t0: f64, y0: SVector<f64, N>, opts: Options) -> Self {
        let h = opts.h_init.map(|h| h.abs());
        let zero = SVector::<f64, N>::zeros();
        let mut cont = [zero; 8];
        cont[0] = y0;
        Dop853 {
            opts,
            t: t0,
            y: y0,
            k1: zero,
            k1_valid: false,
            t_prev: t0,
            h,
            cont,
            h_dense: 0.0,
            stats: Stats::default(),
        }
    }

    /// Hairer's HINIT for an order-8 method: a first step magnitude from f0 = k1 and one
    /// extra f evaluation (an explicit Euler step estimating the second derivative).
    fn initial_step<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        dir: f64,
    ) -> f64 {
        let (rtol, atol, h_max) = (self.opts.rtol, self.opts.atol, self.opts.h_max);
        let y0 = &self.y;
        let f0 = &self.k1;
        let (mut dnf, mut dny) = (0.0, 0.0);
        for i in 0..N {
            let sk = atol + rtol * y0[i].abs();
            dnf += (f0[i] / sk).powi(2);
            dny += (y0[i] / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(h_max);
        let y1 = y0 + f0 * (dir * h);
        let f1 = f(self.t + dir * h, &y1);
        self.stats.rhs_evals += 1;
        let mut der2 = 0.0;
        for i in 0..N {
            let sk = atol + rtol * y0[i].abs();
            der2 += ((f1[i] - f0[i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        // f64::max ignores a NaN operand, so a non-finite f1 falls back to dnf.
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 || !der12.is_finite() {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(1.0 / 8.0)
        };
        let h = (100.0 * h).min(h1).min(h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(h_max)
        }
    }
}

impl<const N: usize> Stepper<N> for Dop853<N> {
    #[inline]
    fn step<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        t_stop: f64,
    ) -> Result<(), StepError> {
        debug_assert!(!t_stop.is_nan(), "t_stop is NaN");
        if self.t == t_stop {
            return Ok(());
        }
        let t0 = self.t;
        let dir = if t_stop > t0 { 1.0 } else { -1.0 };
        if !self.k1_valid {
            self.k1 = f(t0, &self.y);
            self.stats.rhs_evals += 1;
            if !all_finite(&self.k1) {
                return Err(StepError::NonFinite { t: t0 });
            }
            self.k1_valid = true;
        }
        let h_floor = self.opts.h_min.max(H_REL_FLOOR * t0.abs());
        let mut h = match self.h {
            Some(h) => h,
            // As for Dopri5: only the controller's own shrinking counts as an underflow.
            None => self.initial_step(f, dir).max(100.0 * h_floor),
        };
        let (rtol, atol) = (self.opts.rtol, self.opts.atol);
        let mut rejected_last = false;
        let mut nonfinite_last = false;
        let mut k = [SVector::<f64, N>::zeros(); 16];
        k[0] = self.k1;

        loop {
            let attempts = self.stats.steps + self.stats.rejected;
            if attempts >= self.opts.max_steps {
                return Err(StepError::TooManySteps {
                    t: t0,
                    steps: attempts,
                });
            }
            h = h.min(self.opts.h_max);
            if h < h_floor || h.is_nan() {
                self.h = Some(h);
                return Err(if nonfinite_last {
                    StepError::NonFinite { t: t0 }
                } else {
                    StepError::StepSizeUnderflow { t: t0, h }
                });
            }
            // Land exactly on t_stop when the step would reach (or nearly reach) it.
            let last = 1.01 * h >= (t_stop - t0).abs();
            let hd = if last { t_stop - t0 } else { dir * h };
            let t_new = if last { t_stop } else { t0 + hd };
            let y0 = self.y;

            for s in 1..B_ROW {
                let ys = y0 + combine(&k, A[s]) * hd;
                let ts = if C[s] == 1.0 { t_new } else { t0 + C[s] * hd };
                k[s] = f(ts, &ys);
            }
            self.stats.rhs_evals += (B_ROW - 1) as u64;
            let incr = combine(&k, A[B_ROW]);
            let y1 = y0 + incr * hd;

            // Error as in dop853.f: |h| e5^2 / sqrt(N (e5^2 + 0.01 e3^2)), the 5th-order estimate
            // scaled down where the 3rd-order one is larger, so that it behaves as O(h^8).
            let e5 = combine(&k, &E5);
            let e3 = incr - combine(&k, &BHH);
            let (mut s5, mut s3) = (0.0, 0.0);
            for i in 0..N {
                let sk = atol + rtol * y0[i].abs().max(y1[i].abs());
                s5 += (e5[i] / sk).powi(2);
                s3 += (e3[i] / sk).powi(2);
            }
            let deno = s5 + 0.01 * s3;
            let deno = if deno > 0.0 { deno } else { 1.0 };
            let err = hd.abs() * s5 * (1.0 / (N.max(1) as f64 * deno)).sqrt();

            let hs = hd.abs();
            let mut finite = err.is_finite() && all_finite(&y1);
            if finite && err <= 1.0 {
                k[B_ROW] = f(t_new, &y1);
                self.stats.rhs_evals += 1;
                finite = all_finite(&k[B_ROW]);
            }
            if !finite {
                // Treat a non-finite trial like a large error: shrink maximally and retry.
                self.stats.rejected += 1;
                h = hs * FAC1;
                rejected_last = true;
                nonfinite_last = true;
                continue;
            }
            nonfinite_last = false;

            let fac11 = err.powf(EXPO1);
            if err > 1.0 {
                self.stats.rejected += 1;
                h = hs / (fac11 / SAFE).min(1.0 / FAC1);
                rejected_last = true;
                continue;
            }

            // Accepted.
            let fac = (fac11 / SAFE).clamp(1.0 / FAC2, 1.0 / FAC1);
            let mut h_new = hs / fac;
            if rejected_last {
                h_new = h_new.min(hs);
            }
            if last {
                // A step clipped to t_stop says little about the right size (as in Dopri5).
                h_new = h_new.max(h);
            }

            // Dense output (CONTD8): three more stages, then the polynomial's coefficients.
            for s in B_ROW + 1..16 {
                let ys = y0 + combine(&k, A[s]) * hd;
                k[s] = f(t0 + C[s] * hd, &ys);
            }
            self.stats.rhs_evals += 3;
            let ydiff = y1 - y0;
            let bspl = k[0] * hd - ydiff;
            self.cont = [
                y0,
                ydiff,
                bspl,
                ydiff - k[B_ROW] * hd - bspl,
                combine(&k, &D[0]) * hd,
                combine(&k, &D[1]) * hd,
                combine(&k, &D[2]) * hd,
                combine(&k, &D[3]) * hd,
            ];
            self.h_dense = hd;

            self.t_prev = t0;
            self.t = t_new;
            self.y = y1;
            self.k1 = k[B_ROW];
            self.h = Some(h_new.min(self.opts.h_max));
            self.stats.steps += 1;
            return Ok(());
        }
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &SVector<f64, N> {
        &self.y
    }

    fn t_prev(&self) -> f64 {
        self.t_prev
    }

    #[inline(always)]
    fn dense(&self, t: f64) -> SVector<f64, N> {
        if self.h_dense == 0.0 {
            return self.cont[0];
        }
        let s = (t - self.t_prev) / self.h_dense;
        let s1 = 1.0 - s;
        let c = &self.cont;
        let par = c[4] + (c[5] + (c[6] + c[7] * s) * s1) * s;
        c[0] + (c[1] + (c[2] + (c[3] + par * s1) * s) * s1) * s
    }

    fn restart(&mut self, t: f64, y: SVector<f64, N>) {
        self.t = t;
        self.y = y;
        self.t_prev = t;
        self.k1_valid = false;
        self.cont[0] = y;
        self.h_dense = 0.0;
        let (h_min, h_max) = (self.opts.h_min, self.opts.h_max);
        self.h = self.h.map(|h| h.min(h_max).max(h_min));
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}
