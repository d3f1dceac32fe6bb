//! Fixed-size explicit Runge-Kutta integrators on `SVector<f64, N>`.
//!
//! Two steppers share the [`Stepper`] trait:
//!
//! * [`Dopri5`]: Dormand-Prince 5(4) with FSAL, Hairer's PI step-size control
//!   and the 4th-order continuous extension of `dopri5.f` (CONTD5).
//! * [`Rk4`]: the classical fixed-step 4th-order method with cubic Hermite
//!   dense output, kept as a reference for comparisons.
//!
//! Everything lives on the stack: the step loop performs no heap allocation.
//! Both steppers integrate forwards or backwards, the direction being taken
//! from the sign of `t_stop - t` at each call of [`Stepper::step`].

use nalgebra::SVector;

/// Options shared by the steppers.
/// `Rk4` only uses `max_steps`; the tolerances and step bounds drive `Dopri5`.
#[derive(Clone, Debug)]
pub struct Options {
    /// Relative tolerance of the local error estimate.
    pub rtol: f64,
    /// Absolute tolerance of the local error estimate.
    pub atol: f64,
    /// First step size; `None` picks it automatically (Hairer's HINIT algorithm).
    pub h_init: Option<f64>,
    /// Largest step size magnitude allowed.
    pub h_max: f64,
    /// Absolute step-size floor; integration also fails when `h < 1e-14 * |t|`.
    pub h_min: f64,
    /// Maximum number of attempted steps (accepted plus rejected) over the stepper's life.
    pub max_steps: u64,
}

impl Default for Options {
    /// rtol 1e-9, atol 1e-12, automatic first step, unbounded h, h_min 1e-15, 5e7 steps.
    fn default() -> Self {
        Options {
            rtol: 1e-9,
            atol: 1e-12,
            h_init: None,
            h_max: f64::INFINITY,
            h_min: 1e-15,
            max_steps: 50_000_000,
        }
    }
}

/// Why integration stopped.
/// The stepper state is left at the last accepted point, so the caller can inspect it.
#[derive(Debug, Clone, thiserror::Error)]
pub enum StepError {
    /// The controller asked for a step below `h_min` or below `1e-14 * |t|`.
    #[error("step size underflow at t = {t:e} s (h = {h:e} s)")]
    StepSizeUnderflow { t: f64, h: f64 },
    /// `max_steps` attempted steps were used up; `steps` is the number attempted.
    #[error("too many steps ({steps}) before t = {t:e} s")]
    TooManySteps { t: f64, steps: u64 },
    /// The right-hand side or the new state became NaN/infinite; `t` is the step's start.
    #[error("non-finite state at t = {t:e} s")]
    NonFinite { t: f64 },
}

/// A one-step integrator with dense output between its last two accepted points.
/// Generic over the state dimension so that everything stays on the stack.
pub trait Stepper<const N: usize> {
    /// Advance by one accepted step, not beyond `t_stop`, (landing exactly on t_stop when the step would pass it). `f(t, y) -> y'`.
    /// A call with `t() == t_stop` is a no-op returning `Ok(())`.
    fn step<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        t_stop: f64,
    ) -> Result<(), StepError>;
    /// Time of the current (last accepted) point.
    fn t(&self) -> f64;
    /// State at the current (last accepted) point.
    fn y(&self) -> &SVector<f64, N>;
    /// Start of the last accepted step (equal to `t()` before the first step and after a restart).
    fn t_prev(&self) -> f64;
    /// Dense output on [t_prev, t]; accurate to the method's interpolant order.
    /// Returns `y()` when no step has been taken since construction or restart.
    fn dense(&self, t: f64) -> SVector<f64, N>;
    /// Restart from (t, y), e.g. after an event changed the right-hand side; forgets FSAL and dense data (keeps the step size guess, clipped).
    fn restart(&mut self, t: f64, y: SVector<f64, N>);
    /// Counters accumulated since construction (restarts do not reset them).
    fn stats(&self) -> Stats;
}

/// Work counters of a stepper.
/// `steps` counts accepted steps only; `rhs_evals` includes start-up evaluations.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts (error too large or non-finite trial state).
    pub rejected: u64,
    /// Right-hand-side evaluations, including FSAL start-up and the initial-step guess.
    pub rhs_evals: u64,
}

#[inline]
fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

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

// ---------------------------------------------------------------------------
// Classical RK4
// ---------------------------------------------------------------------------

/// Classical fixed-step RK4 (step h = opts.h_init, required) for comparisons; dense output by cubic Hermite interpolation from the end-point derivatives (RHS at the new point is computed once and reused as the next step's first stage, so cost stays 4 evals/step plus one at start).
pub struct Rk4<const N: usize> {
    opts: Options,
    /// Fixed step magnitude.
    h: f64,
    t: f64,
    y: SVector<f64, N>,
    /// Derivative at (t, y); valid only if `k1_valid`.
    k1: SVector<f64, N>,
    k1_valid: bool,
    t_prev: f64,
    y_prev: SVector<f64, N>,
    f_prev: SVector<f64, N>,
    /// Step grid origin: grid points are `t_base + dir * n * h` (avoids drift in t).
    t_base: f64,
    n: u64,
    dir: f64,
    stats: Stats,
}

impl<const N: usize> Rk4<N> {
    /// Create a fixed-step RK4 stepper at (t0, y0) with step magnitude `h` (> 0, finite).
    /// Panics if `h` is not positive and finite; only `opts.max_steps` is used.
    pub fn new(t0: f64, y0: SVector<f64, N>, h: f64, opts: Options) -> Self {
        assert!(
            h.is_finite() && h > 0.0,
            "Rk4 step size must be positive and finite, got {h}"
        );
        let zero = SVector::<f64, N>::zeros();
        Rk4 {
            opts,
            h,
            t: t0,
            y: y0,
            k1: zero,
            k1_valid: false,
            t_prev: t0,
            y_prev: y0,
            f_prev: zero,
            t_base: t0,
            n: 0,
            dir: 1.0,
            stats: Stats::default(),
        }
    }
}

impl<const N: usize> Stepper<N> for Rk4<N> {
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
        if self.stats.steps >= self.opts.max_steps {
            return Err(StepError::TooManySteps {
                t: t0,
                steps: self.stats.steps,
            });
        }
        let dir = if t_stop > t0 { 1.0 } else { -1.0 };
        if dir != self.dir {
            self.dir = dir;
            self.t_base = t0;
            self.n = 0;
        }
        if !self.k1_valid {
            self.k1 = f(t0, &self.y);
            self.stats.rhs_evals += 1;
            if !all_finite(&self.k1) {
                return Err(StepError::NonFinite { t: t0 });
            }
            self.k1_valid = true;
        }

        let t_grid = self.t_base + dir * (self.n + 1) as f64 * self.h;
        // Land on t_stop if the next grid point passes it or is within rounding of it.
        let last = dir * (t_stop - t_grid) <= 1e-9 * self.h;
        let t_new = if last { t_stop } else { t_grid };
        let hd = t_new - t0;
        let half = 0.5 * hd;

        let y0 = &self.y;
        let k1 = &self.k1;
        let k2 = f(t0 + half, &(y0 + k1 * half));
        let k3 = f(t0 + half, &(y0 + k2 * half));
        let k4 = f(t_new, &(y0 + k3 * hd));
        let y1 = y0 + (k1 + (k2 + k3) * 2.0 + k4) * (hd / 6.0);
        let k_new = f(t_new, &y1);
        self.stats.rhs_evals += 4;
        if !all_finite(&y1) || !all_finite(&k_new) {
            return Err(StepError::NonFinite { t: t0 });
        }

        self.t_prev = t0;
        self.y_prev = *y0;
        self.f_prev = *k1;
        self.t = t_new;
        self.y = y1;
        self.k1 = k_new;
        self.stats.steps += 1;
        if last {
            self.t_base = t_stop;
            self.n = 0;
        } else {
            self.n += 1;
        }
        Ok(())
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
        let hh = self.t - self.t_prev;
        if hh == 0.0 {
            return self.y;
        }
        // Cubic Hermite: (1-θ)y0 + θy1 + θ(θ-1)[(1-2θ)(y1-y0) + (θ-1)h f0 + θ h f1].
        let th = (t - self.t_prev) / hh;
        let y0 = &self.y_prev;
        let y1 = &self.y;
        let corr =
            (y1 - y0) * (1.0 - 2.0 * th) + self.f_prev * ((th - 1.0) * hh) + self.k1 * (th * hh);
        y0 * (1.0 - th) + y1 * th + corr * (th * (th - 1.0))
    }

    fn restart(&mut self, t: f64, y: SVector<f64, N>) {
        self.t = t;
        self.y = y;
        self.t_prev = t;
        self.y_prev = y;
        self.k1_valid = false;
        self.t_base = t;
        self.n = 0;
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}

// ---------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use std::f64::consts::PI;

    const W: f64 = 3.0;

    fn osc(_t: f64, y: &SVector<f64, 2>) -> SVector<f64, 2> {
        Vector2::new(y[1], -W * W * y[0])
    }

    /// Exact oscillator solution with x(t0) = x0, v(t0) = v0.
    fn osc_exact(t: f64, t0: f64, x0: f64, v0: f64, w: f64) -> SVector<f64, 2> {
        let (s, c) = (w * (t - t0)).sin_cos();
        Vector2::new(x0 * c + v0 / w * s, -x0 * w * s + v0 * c)
    }

    fn osc_exact0(t: f64) -> SVector<f64, 2> {
        osc_exact(t, 0.0, 1.0, 0.0, W)
    }

    /// Relative error scaled by the oscillator's natural norm (x, v/w).
    fn rel_err(y: &SVector<f64, 2>, exact: &SVector<f64, 2>) -> f64 {
        let dx = y[0] - exact[0];
        let dv = (y[1] - exact[1]) / W;
        (dx * dx + dv * dv).sqrt() / (exact[0].powi(2) + (exact[1] / W).powi(2)).sqrt()
    }

    fn run_to<const N: usize, S: Stepper<N>, F>(
        s: &mut S,
        f: &mut F,
        t_end: f64,
    ) -> Result<(), StepError>
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    {
        while s.t() != t_end {
            s.step(f, t_end)?;
        }
        Ok(())
    }

    fn t_end() -> f64 {
        5.0 * 2.0 * PI / W // five periods
    }

    fn dopri_opts(rtol: f64) -> Options {
        Options {
            rtol,
            atol: rtol * 1e-3,
            ..Options::default()
        }
    }

    #[test]
    fn rk4_oscillator_order_four() {
        let te = t_end();
        let ns = [200u64, 400, 800];
        let mut errs = [0.0; 3];
        for (k, &n) in ns.iter().enumerate() {
            let mut s = Rk4::new(
                0.0,
                Vector2::new(1.0, 0.0),
                te / n as f64,
                Options::default(),
            );
            run_to(&mut s, &mut osc, te).unwrap();
            assert_eq!(s.t(), te);
            assert_eq!(s.stats().steps, n, "grid should land exactly on t_end");
            assert_eq!(s.stats().rhs_evals, 4 * n + 1);
            errs[k] = rel_err(s.y(), &osc_exact0(te));
        }
        let p1 = (errs[0] / errs[1]).log2();
        let p2 = (errs[1] / errs[2]).log2();
        eprintln!("RK4 errors {errs:?}, observed orders {p1:.3} {p2:.3}");
        assert!((3.7..4.3).contains(&p1), "order {p1}");
        assert!((3.7..4.3).contains(&p2), "order {p2}");
    }

    #[test]
    fn dopri5_oscillator_error_tracks_rtol() {
        let te = t_end();
        let rtols = [1e-6, 1e-8, 1e-10, 1e-12];
        let mut errs = [0.0; 4];
        for (k, &rtol) in rtols.iter().enumerate() {
            let mut s = Dopri5::new(0.0, Vector2::new(1.0, 0.0), dopri_opts(rtol));
            run_to(&mut s, &mut osc, te).unwrap();
            assert_eq!(s.t(), te);
            let st = s.stats();
            // 1 FSAL start + 1 HINIT + 6 per attempt.
            assert_eq!(st.rhs_evals, 2 + 6 * (st.steps + st.rejected));
            errs[k] = rel_err(s.y(), &osc_exact0(te));
            eprintln!(
                "Dopri5 rtol {rtol:e}: rel err {:.3e}, stats {st:?}",
                errs[k]
            );
        }
        for k in 1..rtols.len() {
            assert!(
                errs[k] < errs[k - 1],
                "error must decrease with rtol: {errs:?}"
            );
        }
        assert!(errs[2] < 1e-7, "rtol 1e-10 error {}", errs[2]);
        assert!(
            errs[0] / errs[2] >= 1e2,
            "tightening rtol by 1e4 gave only {}",
            errs[0] / errs[2]
        );
    }

    #[test]
    fn dopri5_dense_midpoints() {
        let te = t_end();
        let mut s = Dopri5::new(0.0, Vector2::new(1.0, 0.0), dopri_opts(1e-10));
        let mut max_dense: f64 = 0.0;
        let mut max_node: f64 = 0.0;
        while s.t() != te {
            s.step(&mut osc, te).unwrap();
            let (a, b) = (s.t_prev(), s.t());
            // End points reproduce the nodes.
            assert!((s.dense(b) - s.y()).norm() <= 1e-14 * (1.0 + s.y().norm()));
            for frac in [0.25, 0.5, 0.75] {
                let tm = a + frac * (b - a);
                max_dense = max_dense.max(rel_err(&s.dense(tm), &osc_exact0(tm)));
            }
            max_node = max_node.max(rel_err(s.y(), &osc_exact0(b)));
        }
        eprintln!("Dopri5 dense max rel err {max_dense:.3e} (node max {max_node:.3e})");
        assert!(max_dense < 1e-7, "dense error {max_dense}");
    }

    #[test]
    fn dopri5_dense_local_error_scales_as_h5() {
        // The 4th-order continuous extension has local interpolation error O(h^5).
        let mut errs = Vec::new();
        for &h in &[0.2, 0.1, 0.05] {
            let opts = Options {
                h_init: Some(h),
                rtol: 1.0,
                atol: 1.0,
                ..Options::default()
            };
            let mut s = Dopri5::new(0.0, Vector2::new(1.0, 0.0), opts);
            s.step(&mut osc, 10.0).unwrap();
            assert_eq!(s.t(), h);
            let tm = 0.5 * h;
            errs.push(rel_err(&s.dense(tm), &osc_exact0(tm)));
        }
        let p1 = (errs[0] / errs[1]).log2();
        let p2 = (errs[1] / errs[2]).log2();
        eprintln!("Dopri5 dense local errors {errs:?}, local orders {p1:.2} {p2:.2}");
        assert!(p1 > 4.5 && p2 > 4.5, "local dense order {p1} {p2}");
    }

    #[test]
    fn rk4_dense_midpoints() {
        let te = t_end();
        let n = 800;
        let mut s = Rk4::new(
            0.0,
            Vector2::new(1.0, 0.0),
            te / n as f64,
            Options::default(),
        );
        let mut max_dense: f64 = 0.0;
        let mut max_node: f64 = 0.0;
        while s.t() != te {
            s.step(&mut osc, te).unwrap();
            let (a, b) = (s.t_prev(), s.t());
            assert!((s.dense(a) - osc_exact0(a)).norm() < 1e-5);
            let tm = 0.5 * (a + b);
            max_dense = max_dense.max(rel_err(&s.dense(tm), &osc_exact0(tm)));
            max_node = max_node.max(rel_err(s.y(), &osc_exact0(b)));
        }
        eprintln!("RK4 dense max rel err {max_dense:.3e} (node max {max_node:.3e})");
        // Hermite local error h^4/384 * |y''''| ~ w^4 h^4 / 384, plus the global error.
        let h = te / n as f64;
        let bound = max_node + 2.0 * (W * h).powi(4) / 384.0;
        assert!(max_dense < bound, "dense {max_dense} vs bound {bound}");
    }

    #[test]
    fn exponential_decay_lands_on_t_stop() {
        let mut f = |_t: f64, y: &SVector<f64, 1>| -y;
        let t_stop = 1.2345;
        let y0 = SVector::<f64, 1>::new(1.0);

        let mut d = Dopri5::new(0.0, y0, Options::default());
        run_to(&mut d, &mut f, t_stop).unwrap();
        assert_eq!(d.t(), t_stop);
        assert!(((d.y()[0] - (-t_stop).exp()) / (-t_stop).exp()).abs() < 1e-8);
        let before = d.stats();
        d.step(&mut f, t_stop).unwrap(); // no-op
        assert_eq!(d.stats(), before);
        assert_eq!(d.t(), t_stop);

        // Intermediate output times: each one is hit exactly.
        let mut d = Dopri5::new(0.0, y0, Options::default());
        for k in 1..=10 {
            let tk = 0.1 * k as f64;
            run_to(&mut d, &mut f, tk).unwrap();
            assert_eq!(d.t(), tk);
            assert!((d.y()[0] - (-tk).exp()).abs() < 1e-8);
        }

        // Backward integration.
        run_to(&mut d, &mut f, 0.0).unwrap();
        assert_eq!(d.t(), 0.0);
        assert!((d.y()[0] - 1.0).abs() < 1e-8);

        // RK4 with a step that does not divide t_stop: last step clipped.
        let mut r = Rk4::new(0.0, y0, 0.01, Options::default());
        run_to(&mut r, &mut f, t_stop).unwrap();
        assert_eq!(r.t(), t_stop);
        assert_eq!(r.stats().steps, 124);
        assert!(((r.y()[0] - (-t_stop).exp()) / (-t_stop).exp()).abs() < 1e-9);
        let before = r.stats();
        r.step(&mut f, t_stop).unwrap();
        assert_eq!(r.stats(), before);
    }

    #[test]
    fn blow_up_is_reported() {
        let mut f = |_t: f64, y: &SVector<f64, 1>| SVector::<f64, 1>::new(y[0] * y[0]);
        let y0 = SVector::<f64, 1>::new(1.0);
        let mut d = Dopri5::new(0.0, y0, Options::default());
        let res = run_to(&mut d, &mut f, 2.0);
        eprintln!("Dopri5 blow-up: {res:?}, stats {:?}", d.stats());
        let t_err = match res {
            Err(StepError::NonFinite { t }) => t,
            Err(StepError::StepSizeUnderflow { t, .. }) => t,
            other => panic!("expected NonFinite or StepSizeUnderflow, got {other:?}"),
        };
        assert!(t_err < 1.0 + 1e-3, "reported t = {t_err}");
        assert!(t_err > 0.99, "reported t = {t_err}");
        assert_eq!(d.t(), t_err, "stepper stays at the last accepted point");
        assert!(d.y()[0].is_finite());

        let mut r = Rk4::new(0.0, y0, 1e-3, Options::default());
        let res = run_to(&mut r, &mut f, 2.0);
        eprintln!("RK4 blow-up: {res:?} after {} steps", r.stats().steps);
        match res {
            Err(StepError::NonFinite { t }) => assert!(t < 1.1, "reported t = {t}"),
            other => panic!("expected NonFinite, got {other:?}"),
        }
    }

    #[test]
    fn too_many_steps() {
        let opts = Options {
            max_steps: 10,
            ..Options::default()
        };
        let mut d = Dopri5::new(0.0, Vector2::new(1.0, 0.0), opts.clone());
        match run_to(&mut d, &mut osc, 100.0) {
            Err(StepError::TooManySteps { steps, .. }) => assert_eq!(steps, 10),
            other => panic!("{other:?}"),
        }
        let mut r = Rk4::new(0.0, Vector2::new(1.0, 0.0), 0.01, opts);
        match run_to(&mut r, &mut osc, 100.0) {
            Err(StepError::TooManySteps { steps, t }) => {
                assert_eq!(steps, 10);
                assert!((t - 0.1).abs() < 1e-12);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn restart_continues_correctly() {
        let te = t_end();
        let t_mid = 0.5;

        // Dopri5: restart from the exact state, continue, compare with exact.
        let mut d = Dopri5::new(0.0, Vector2::new(1.0, 0.0), dopri_opts(1e-10));
        run_to(&mut d, &mut osc, t_mid).unwrap();
        assert!(rel_err(d.y(), &osc_exact0(t_mid)) < 1e-8);
        let st0 = d.stats();
        d.restart(t_mid, osc_exact0(t_mid));
        assert_eq!(d.t(), t_mid);
        assert_eq!(d.t_prev(), t_mid);
        assert_eq!(d.dense(t_mid), osc_exact0(t_mid));
        d.step(&mut osc, te).unwrap();
        // FSAL forgotten: one fresh k1 plus six stages, no new HINIT.
        let st1 = d.stats();
        let attempts = (st1.steps + st1.rejected) - (st0.steps + st0.rejected);
        assert_eq!(st1.rhs_evals, st0.rhs_evals + 1 + 6 * attempts);
        run_to(&mut d, &mut osc, te).unwrap();
        let e = rel_err(d.y(), &osc_exact0(te));
        eprintln!("Dopri5 after restart: rel err {e:.3e}");
        assert!(e < 1e-7);

        // Restart with a different right-hand side (frequency change, as after an event).
        let w2 = 5.0;
        let mut osc2 = |_t: f64, y: &SVector<f64, 2>| Vector2::new(y[1], -w2 * w2 * y[0]);
        let mut d = Dopri5::new(0.0, Vector2::new(1.0, 0.0), dopri_opts(1e-10));
        run_to(&mut d, &mut osc, t_mid).unwrap();
        let ym = *d.y();
        d.restart(t_mid, ym);
        run_to(&mut d, &mut osc2, te).unwrap();
        let exact = osc_exact(te, t_mid, ym[0], ym[1], w2);
        let e2 = (d.y() - exact).norm() / exact.norm();
        eprintln!("Dopri5 after restart with new RHS: rel err {e2:.3e}");
        assert!(e2 < 1e-7);

        // RK4: same check.
        let mut r = Rk4::new(0.0, Vector2::new(1.0, 0.0), 1e-3, Options::default());
        run_to(&mut r, &mut osc, t_mid).unwrap();
        r.restart(t_mid, osc_exact0(t_mid));
        assert_eq!(r.dense(t_mid), osc_exact0(t_mid));
        let evals = r.stats().rhs_evals;
        r.step(&mut osc, te).unwrap();
        assert_eq!(r.stats().rhs_evals, evals + 5);
        run_to(&mut r, &mut osc, te).unwrap();
        let e = rel_err(r.y(), &osc_exact0(te));
        eprintln!("RK4 after restart: rel err {e:.3e}");
        assert!(e < 1e-8);
    }
}
