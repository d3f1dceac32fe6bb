//! The one driver of the embedded Runge-Kutta pairs ([`Dopri5`](super::Dopri5),
//! [`Dop853`](super::Dop853)): step-size control, landing on `t_stop`, the retry of a
//! non-finite trial, FSAL, restarts, Hairer's HINIT and the dense-output plumbing. A pair
//! ([`Pair`]) brings only its stages, its error norm, its dense polynomial and its
//! controller constants.

use super::integrator::{Core, Options, Stats, StepError, Stepper};
use nalgebra::SVector;

/// Relative floor on |h| with respect to |t|: a step below `1e-14 |t|` is an underflow.
const H_REL_FLOOR: f64 = 1e-14;
/// Initial and smallest value of the previous error kept by the PI controller.
const FACOLD_MIN: f64 = 1e-4;

/// A pair's step-size controller, in the notation of Hairer's codes:
/// h_new = h / clamp(err^expo1 / facold^beta / safe, 1/fac_max, 1/fac_min).
pub struct Control {
    /// Safety factor (SAFE).
    pub safe: f64,
    /// Smallest step-size ratio h_new/h (FAC1); also the shrink after a non-finite trial.
    pub fac_min: f64,
    /// Largest step-size ratio h_new/h (FAC2).
    pub fac_max: f64,
    /// Weight of the previous error (PI term); 0 for a plain controller.
    pub beta: f64,
    /// Exponent of the error (EXPO1).
    pub expo1: f64,
}

/// One attempted step, as the driver hands it to the pair: signed size `hd` from `(t0, y0)`,
/// whose first stage is `k1`, landing at `t_new`, with the tolerances of the error norm.
pub struct Attempt<'a, const N: usize> {
    pub t0: f64,
    pub y0: &'a SVector<f64, N>,
    pub k1: &'a SVector<f64, N>,
    pub hd: f64,
    pub t_new: f64,
    rtol: f64,
    atol: &'a SVector<f64, N>,
}

impl<const N: usize> Attempt<'_, N> {
    /// The error norm's scale of component `i`: atol + rtol max(|y0_i|, |y1_i|).
    #[inline(always)]
    pub fn scale(&self, i: usize, y1: &SVector<f64, N>) -> f64 {
        self.atol[i] + self.rtol * self.y0[i].abs().max(y1[i].abs())
    }
}

/// What distinguishes one embedded pair: stages, error norm, dense output, controller.
/// The driver accepts a trial exactly when it is finite with an error norm <= 1.
pub trait Pair<const N: usize> {
    /// Order that sets HINIT's exponent 1/ORDER.
    const ORDER: f64;
    /// The controller's constants.
    const CONTROL: Control;
    /// A pair with zeroed stages and dense coefficients `[y0, 0, ...]`.
    fn new(y0: &SVector<f64, N>) -> Self;
    /// One attempt: the new state, the scaled error norm and the derivative at the new point
    /// (the next step's first stage), or `None` when a stage, the state or the error is not
    /// finite. When the error is <= 1 the pair also computes the step's dense output
    /// (replacing the last step's) and the new point's derivative; otherwise that third
    /// value may be stale. Counts its RHS evaluations in `evals`.
    fn trial<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        a: &Attempt<'_, N>,
        evals: &mut u64,
    ) -> Option<(SVector<f64, N>, f64, SVector<f64, N>)>;
    /// The dense polynomial of the last accepted step at `theta` in [0, 1].
    fn dense(&self, theta: f64) -> SVector<f64, N>;
}

/// An embedded Runge-Kutta pair `M` on `SVector<f64, N>` with adaptive steps and dense
/// output; `Dopri5<N>` and `Dop853<N>` are its two instances.
pub struct Embedded<const N: usize, M> {
    opts: Options,
    /// Absolute tolerance of each component (`opts.atol` or `opts.atol_each`).
    atol: SVector<f64, N>,
    core: Core<N>,
    /// Magnitude of the next step to try; `None` until chosen.
    h: Option<f64>,
    /// Previous accepted error norm (PI controller memory).
    facold: f64,
    /// Signed size of the last accepted step (0 when there is no dense data).
    h_dense: f64,
    pair: M,
}

impl<const N: usize, M: Pair<N>> Embedded<N, M> {
    /// Create a stepper at (t0, y0); no RHS evaluation happens until the first `step`.
    /// `opts.h_init` (if set) is the magnitude of the first trial step.
    pub fn new(t0: f64, y0: SVector<f64, N>, opts: Options) -> Self {
        let h = opts.h_init.map(|h| h.abs());
        Embedded {
            atol: opts.atol_vector(),
            opts,
            core: Core::new(t0, y0),
            h,
            facold: FACOLD_MIN,
            h_dense: 0.0,
            pair: M::new(&y0),
        }
    }

    /// Hairer's HINIT: guess a first step magnitude from f0 = k1 and one extra f evaluation
    /// (an explicit Euler step estimating the second derivative).
    fn initial_step<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        dir: f64,
    ) -> f64 {
        let (rtol, atol, h_max) = (self.opts.rtol, &self.atol, self.opts.h_max);
        let (y0, f0) = (&self.core.y, &self.core.k1);
        let (mut dnf, mut dny) = (0.0, 0.0);
        for i in 0..N {
            let sk = atol[i] + rtol * y0[i].abs();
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
        let f1 = f(self.core.t + dir * h, &y1);
        self.core.stats.rhs_evals += 1;
        let mut der2 = 0.0;
        for i in 0..N {
            let sk = atol[i] + rtol * y0[i].abs();
            der2 += ((f1[i] - f0[i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        // f64::max ignores a NaN operand, so a non-finite f1 falls back to dnf.
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 || !der12.is_finite() {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(1.0 / M::ORDER)
        };
        let h = (100.0 * h).min(h1).min(h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(h_max)
        }
    }
}

impl<const N: usize, M: Pair<N>> Stepper<N> for Embedded<N, M> {
    #[inline]
    fn step<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        t_stop: f64,
    ) -> Result<(), StepError> {
        debug_assert!(!t_stop.is_nan(), "t_stop is NaN");
        if self.core.t == t_stop {
            return Ok(());
        }
        let t0 = self.core.t;
        let dir = if t_stop > t0 { 1.0 } else { -1.0 };
        self.core.start(f)?;
        let h_floor = self.opts.h_min.max(H_REL_FLOOR * t0.abs());
        let mut h = match self.h {
            Some(h) => h,
            // HINIT scales components that start at zero by atol alone, which can put its
            // guess below the floor; only the controller's own shrinking is an underflow.
            None => self.initial_step(f, dir).max(100.0 * h_floor),
        };
        let ctl = M::CONTROL;
        let mut rejected_last = false;
        let mut nonfinite_last = false;
        loop {
            let attempts = self.core.stats.steps + self.core.stats.rejected;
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
            let attempt = Attempt {
                t0,
                y0: &self.core.y,
                k1: &self.core.k1,
                hd,
                t_new,
                rtol: self.opts.rtol,
                atol: &self.atol,
            };
            let evals = &mut self.core.stats.rhs_evals;
            let hs = hd.abs();
            let Some((y1, err, k_new)) = self.pair.trial(f, &attempt, evals) else {
                // Treat a non-finite trial like a large error: shrink maximally and retry.
                self.core.stats.rejected += 1;
                h = hs * ctl.fac_min;
                rejected_last = true;
                nonfinite_last = true;
                continue;
            };
            nonfinite_last = false;
            let fac11 = err.powf(ctl.expo1);
            if err > 1.0 {
                // Rejected: shrink (by at most fac_min) and retry.
                self.core.stats.rejected += 1;
                h = hs / (fac11 / ctl.safe).min(1.0 / ctl.fac_min);
                rejected_last = true;
                continue;
            }
            // Accepted: the (PI) controller proposes the next step.
            let pi = if ctl.beta == 0.0 {
                fac11
            } else {
                fac11 / self.facold.powf(ctl.beta)
            };
            let fac = (pi / ctl.safe).clamp(1.0 / ctl.fac_max, 1.0 / ctl.fac_min);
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
            self.h_dense = hd;
            self.core.advance(t_new, y1, k_new);
            self.h = Some(h_new.min(self.opts.h_max));
            return Ok(());
        }
    }

    fn t(&self) -> f64 {
        self.core.t
    }

    fn y(&self) -> &SVector<f64, N> {
        &self.core.y
    }

    fn t_prev(&self) -> f64 {
        self.core.t_prev
    }

    #[inline(always)]
    fn dense(&self, t: f64) -> SVector<f64, N> {
        if self.h_dense == 0.0 {
            return self.core.y;
        }
        self.pair.dense((t - self.core.t_prev) / self.h_dense)
    }

    fn restart(&mut self, t: f64, y: SVector<f64, N>) {
        self.core.restart(t, y);
        self.facold = FACOLD_MIN;
        self.h_dense = 0.0;
        let (h_min, h_max) = (self.opts.h_min, self.opts.h_max);
        self.h = self.h.map(|h| h.min(h_max).max(h_min));
    }

    fn stats(&self) -> Stats {
        self.core.stats
    }
}
