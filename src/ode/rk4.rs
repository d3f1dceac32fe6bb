//! Classical fixed-step RK4, kept as a reference for comparisons.

use super::integrator::{all_finite, Core, Options, Stats, StepError, Stepper};
use nalgebra::SVector;

// ---------------------------------------------------------------------------
// Classical RK4
// ---------------------------------------------------------------------------

/// Classical fixed-step RK4 (step h = opts.h_init, required) for comparisons; dense output by cubic Hermite interpolation from the end-point derivatives (RHS at the new point is computed once and reused as the next step's first stage, so cost stays 4 evals/step plus one at start).
pub struct Rk4<const N: usize> {
    opts: Options,
    /// Fixed step magnitude.
    h: f64,
    core: Core<N>,
    /// State and derivative at `t_prev`, for the Hermite dense output.
    y_prev: SVector<f64, N>,
    f_prev: SVector<f64, N>,
    /// Step grid origin: grid points are `t_base + dir * n * h` (avoids drift in t).
    t_base: f64,
    n: u64,
    dir: f64,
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
            core: Core::new(t0, y0),
            y_prev: y0,
            f_prev: zero,
            t_base: t0,
            n: 0,
            dir: 1.0,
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
        if self.core.t == t_stop {
            return Ok(());
        }
        let t0 = self.core.t;
        if self.core.stats.steps >= self.opts.max_steps {
            return Err(StepError::TooManySteps {
                t: t0,
                steps: self.core.stats.steps,
            });
        }
        let dir = if t_stop > t0 { 1.0 } else { -1.0 };
        if dir != self.dir {
            self.dir = dir;
            self.t_base = t0;
            self.n = 0;
        }
        self.core.start(f)?;

        let t_grid = self.t_base + dir * (self.n + 1) as f64 * self.h;
        // Land on t_stop if the next grid point passes it or is within rounding of it.
        let last = dir * (t_stop - t_grid) <= 1e-9 * self.h;
        let t_new = if last { t_stop } else { t_grid };
        let hd = t_new - t0;
        let half = 0.5 * hd;

        let y0 = &self.core.y;
        let k1 = &self.core.k1;
        let k2 = f(t0 + half, &(y0 + k1 * half));
        let k3 = f(t0 + half, &(y0 + k2 * half));
        let k4 = f(t_new, &(y0 + k3 * hd));
        let y1 = y0 + (k1 + (k2 + k3) * 2.0 + k4) * (hd / 6.0);
        let k_new = f(t_new, &y1);
        self.core.stats.rhs_evals += 4;
        if !all_finite(&y1) || !all_finite(&k_new) {
            return Err(StepError::NonFinite { t: t0 });
        }

        self.y_prev = *y0;
        self.f_prev = *k1;
        self.core.advance(t_new, y1, k_new);
        if last {
            self.t_base = t_stop;
            self.n = 0;
        } else {
            self.n += 1;
        }
        Ok(())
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

    #[inline]
    fn dense(&self, t: f64) -> SVector<f64, N> {
        let hh = self.core.t - self.core.t_prev;
        if hh == 0.0 {
            return self.core.y;
        }
        // Cubic Hermite: (1-θ)y0 + θy1 + θ(θ-1)[(1-2θ)(y1-y0) + (θ-1)h f0 + θ h f1].
        let th = (t - self.core.t_prev) / hh;
        let y0 = &self.y_prev;
        let y1 = &self.core.y;
        let corr =
            (y1 - y0) * (1.0 - 2.0 * th) + self.f_prev * ((th - 1.0) * hh) + self.core.k1 * (th * hh);
        y0 * (1.0 - th) + y1 * th + corr * (th * (th - 1.0))
    }

    fn restart(&mut self, t: f64, y: SVector<f64, N>) {
        self.core.restart(t, y);
        self.y_prev = y;
        self.t_base = t;
        self.n = 0;
    }

    fn stats(&self) -> Stats {
        self.core.stats
    }
}

// ---------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------
