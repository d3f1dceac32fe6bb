//! Dormand-Prince 5(4): the adaptive stepper the paper scenes have always used.

use super::integrator::{all_finite, Options, Stats, StepError, Stepper};
use nalgebra::SVector;

// ---------------------------------------------------------------------------
// Dormand-Prince 5(4) coefficients (Hairer, Norsett & Wanner; dopri5.f).
// ---------------------------------------------------------------------------

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;

// Error coefficients: 5th-order weights minus 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

// Dense output (continuous extension) coefficients, dopri5.f.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size control (Hairer's PI controller as in dopri5.f).
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - 0.75 * BETA;
const SAFE: f64 = 0.9;
/// Smallest allowed step-size ratio h_new/h (FAC1 in dopri5.f).
const FAC_MIN: f64 = 0.2;
/// Largest allowed step-size ratio h_new/h (FAC2 in dopri5.f).
const FAC_MAX: f64 = 10.0;
/// Initial / floor value of the previous error used by the PI controller.
const FACOLD_MIN: f64 = 1e-4;
/// Relative floor on |h| with respect to |t|.
const H_REL_FLOOR: f64 = 1e-14;

/// Dormand-Prince 5(4), FSAL, Hairer's PI step-size control (beta = 0.04, alpha = 0.2 - 0.75*beta, safety 0.9, fac bounds 0.2..10, no growth right after a rejection), error norm RMS of err_i / (atol + rtol*max(|y0_i|,|y1_i|)), 4th-order continuous extension (Hairer's dense output coefficients d1..d7 as in DOPRI5/dopri5.f CONTD5) costing no extra RHS evaluations.
pub struct Dopri5<const N: usize> {
    opts: Options,
    t: f64,
    y: SVector<f64, N>,
    /// Derivative at (t, y) (FSAL stage); valid only if `k1_valid`.
    k1: SVector<f64, N>,
    k1_valid: bool,
    t_prev: f64,
    /// Magnitude of the next step to try; `None` until chosen.
    h: Option<f64>,
    /// Previous accepted error norm (PI controller memory).
    facold: f64,
    /// Dense output coefficients of the last accepted step (CONTD5 layout).
    cont: [SVector<f64, N>; 5],
    /// Signed size of the last accepted step (0 when there is no dense data).
    h_dense: f64,
    stats: Stats,
}

impl<const N: usize> Dopri5<N> {
    /// Create a stepper at (t0, y0); no RHS evaluation happens until the first `step`.
    /// `opts.h_init` (if set) is the magnitude of the first trial step.
    pub fn new(t0: f64, y0: SVector<f64, N>, opts: Options) -> Self {
        let h = opts.h_init.map(|h| h.abs());
        let zero = SVector::<f64, N>::zeros();
        Dopri5 {
            opts,
            t: t0,
            y: y0,
            k1: zero,
            k1_valid: false,
            t_prev: t0,
            h,
            facold: FACOLD_MIN,
            cont: [y0, zero, zero, zero, zero],
            h_dense: 0.0,
            stats: Stats::default(),
        }
    }

    /// Hairer's HINIT: guess a first step magnitude from f0 = k1 and one extra f evaluation.
    fn initial_step<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        dir: f64,
    ) -> f64 {
        let (rtol, atol, h_max) = (self.opts.rtol, self.opts.atol, self.opts.h_max);
        let y0 = &self.y;
        let f0 = &self.k1;
        let mut dnf = 0.0;
        let mut dny = 0.0;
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
        // Explicit Euler step, then estimate the second derivative.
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
            (0.01 / der12).powf(1.0 / 5.0)
        };
        let h = (100.0 * h).min(h1).min(h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(h_max)
        }
    }
}

impl<const N: usize> Stepper<N> for Dopri5<N> {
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
            // HINIT scales components that start at zero by atol alone, which can put its
            // guess below the floor; only the controller's own shrinking is an underflow.
            None => self.initial_step(f, dir).max(100.0 * h_floor),
        };

        let (rtol, atol) = (self.opts.rtol, self.opts.atol);
        let mut rejected_last = false;
        let mut nonfinite_last = false;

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
            let remaining = (t_stop - t0).abs();
            let last = 1.01 * h >= remaining;
            let hd = if last { t_stop - t0 } else { dir * h };
            let t_new = if last { t_stop } else { t0 + hd };

            let y0 = &self.y;
            let k1 = &self.k1;
            let k2 = f(t0 + C2 * hd, &(y0 + k1 * (hd * A21)));
            let k3 = f(t0 + C3 * hd, &(y0 + (k1 * A31 + k2 * A32) * hd));
            let k4 = f(t0 + C4 * hd, &(y0 + (k1 * A41 + k2 * A42 + k3 * A43) * hd));
            let k5 = f(
                t0 + C5 * hd,
                &(y0 + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * hd),
            );
            let k6 = f(
                t0 + hd,
                &(y0 + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * hd),
            );
            let y1 = y0 + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * hd;
            let k7 = f(t_new, &y1);
            self.stats.rhs_evals += 6;

            // Local error estimate, RMS-scaled.
            let errv = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * hd;
            let mut sum = 0.0;
            for i in 0..N {
                let sk = atol + rtol * y0[i].abs().max(y1[i].abs());
                sum += (errv[i] / sk).powi(2);
            }
            let err = (sum / N.max(1) as f64).sqrt();

            let hs = hd.abs();
            if !err.is_finite() || !all_finite(&y1) || !all_finite(&k7) {
                // Treat a non-finite trial like a large error: shrink maximally and retry.
                self.stats.rejected += 1;
                h = hs * FAC_MIN;
                rejected_last = true;
                nonfinite_last = true;
                continue;
            }
            nonfinite_last = false;

            let fac11 = err.powf(EXPO1);
            if err <= 1.0 {
                // Accepted: PI controller for the next step.
                let fac =
                    (fac11 / self.facold.powf(BETA) / SAFE).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
                let mut h_new = hs / fac;
                self.facold = err.max(FACOLD_MIN);
                if rejected_last {
                    h_new = h_new.min(hs);
                }
                if last {
                    // A step clipped to t_stop says little about the right size:
                    // keep at least the controller's unclipped proposal.
                    h_new = h_new.max(h);
                }

                // Dense output coefficients (CONTD5 layout).
                let ydiff = y1 - y0;
                let bspl = k1 * hd - ydiff;
                let c4 = ydiff - k7 * hd - bspl;
                let c5 = (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * hd;
                self.cont = [*y0, ydiff, bspl, c4, c5];
                self.h_dense = hd;

                self.t_prev = t0;
                self.t = t_new;
                self.y = y1;
                self.k1 = k7;
                self.h = Some(h_new.min(self.opts.h_max));
                self.stats.steps += 1;
                return Ok(());
            } else {
                // Rejected: shrink (by at most FAC_MIN) and retry.
                self.stats.rejected += 1;
                h = hs / (fac11 / SAFE).min(1.0 / FAC_MIN);
                rejected_last = true;
            }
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

    #[inline]
    fn dense(&self, t: f64) -> SVector<f64, N> {
        if self.h_dense == 0.0 {
            return self.cont[0];
        }
        let theta = (t - self.t_prev) / self.h_dense;
        let theta1 = 1.0 - theta;
        let [c1, c2, c3, c4, c5] = &self.cont;
        c1 + (c2 + (c3 + (c4 + c5 * theta1) * theta) * theta1) * theta
    }

    fn restart(&mut self, t: f64, y: SVector<f64, N>) {
        self.t = t;
        self.y = y;
        self.t_prev = t;
        self.k1_valid = false;
        self.facold = FACOLD_MIN;
        self.cont[0] = y;
        self.h_dense = 0.0;
        let (h_min, h_max) = (self.opts.h_min, self.opts.h_max);
        self.h = self.h.map(|h| h.min(h_max).max(h_min));
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}
