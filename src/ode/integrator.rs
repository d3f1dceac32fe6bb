//! What the fixed-size explicit Runge-Kutta integrators on `SVector<f64, N>` share: the
//! [`Stepper`] trait, options, errors and work counters. The steppers:
//!
//! * [`Dopri5`](super::Dopri5) (`dopri5.rs`): Dormand-Prince 5(4) with FSAL, Hairer's PI
//!   step-size control and the 4th-order continuous extension of `dopri5.f` (CONTD5).
//! * [`Dop853`](super::Dop853) (`dop853.rs`): Hairer's 8(5,3) with 7th-order dense output.
//! * [`Rk4`](super::Rk4) (`rk4.rs`): the classical fixed-step 4th-order method with cubic
//!   Hermite dense output, kept as a reference for comparisons.
//!
//! The two embedded pairs share one driver (`embedded.rs`: step-size control, FSAL, dense
//! plumbing); all three share `Core`, the current point and the counters.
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
    /// Absolute tolerance of the local error estimate, for every component...
    pub atol: f64,
    /// ...unless given per component here (length N; empty: `atol` for all).
    pub atol_each: Vec<f64>,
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
    /// rtol 1e-9, atol 1e-12 for every component, automatic first step, unbounded h, h_min 1e-15, 5e7 steps.
    fn default() -> Self {
        Options {
            rtol: 1e-9,
            atol: 1e-12,
            atol_each: Vec::new(),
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

/// What every stepper keeps: the current point, its derivative (the FSAL stage), the start
/// of the last step and the counters.
pub(super) struct Core<const N: usize> {
    pub t: f64,
    pub y: SVector<f64, N>,
    /// Derivative at (t, y); valid only if `k1_valid`.
    pub k1: SVector<f64, N>,
    pub k1_valid: bool,
    pub t_prev: f64,
    pub stats: Stats,
}

impl Options {
    /// The absolute tolerance of each of `N` components.
    pub(super) fn atol_vector<const N: usize>(&self) -> SVector<f64, N> {
        match self.atol_each.len() {
            0 => SVector::repeat(self.atol),
            n => {
                assert_eq!(n, N, "Options::atol_each has {n} entries for {N} states");
                SVector::from_column_slice(&self.atol_each)
            }
        }
    }
}

impl<const N: usize> Core<N> {
    pub fn new(t0: f64, y0: SVector<f64, N>) -> Self {
        Core {
            t: t0,
            y: y0,
            k1: SVector::zeros(),
            k1_valid: false,
            t_prev: t0,
            stats: Stats::default(),
        }
    }

    /// Evaluate the first stage at (t, y) unless the last step left it (FSAL).
    #[inline]
    pub fn start<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
    ) -> Result<(), StepError> {
        if !self.k1_valid {
            self.k1 = f(self.t, &self.y);
            self.stats.rhs_evals += 1;
            if !all_finite(&self.k1) {
                return Err(StepError::NonFinite { t: self.t });
            }
            self.k1_valid = true;
        }
        Ok(())
    }

    /// Move to the end of an accepted step, with the derivative there.
    #[inline]
    pub fn advance(&mut self, t_new: f64, y1: SVector<f64, N>, k_new: SVector<f64, N>) {
        self.t_prev = self.t;
        self.t = t_new;
        self.y = y1;
        self.k1 = k_new;
        self.stats.steps += 1;
    }

    /// Continue from (t, y) with no step behind it.
    pub fn restart(&mut self, t: f64, y: SVector<f64, N>) {
        self.t = t;
        self.y = y;
        self.t_prev = t;
        self.k1_valid = false;
    }
}

#[inline]
pub(super) fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::{Dopri5, Rk4};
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
