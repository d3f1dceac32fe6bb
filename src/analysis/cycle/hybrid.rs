//! The model's flow as a hybrid system, for the monodromy of non-smooth cycles: smooth
//! segments in a fixed mode (each body's stick/slip phase, each hard contact engaged or
//! not) joined at events, the same events as the ODE driver's (`ode::stick`, `ode`).
//!
//! The monodromy is the product of each segment's sensitivity and the saltation matrix of
//! each event in order (Leine & Nijmeijer 2004): at an event h(y) = 0 where the field jumps
//! from f- to f+, S = I + (f+ - f-) grad(h)^T / (grad(h)^T f-). A stick phase holds the slip
//! speed, so S at slip -> stick forgets the velocity perturbation: the belt's stick-slip
//! cycle has the nontrivial multiplier 0. The segments' sensitivities come from the
//! frozen-mode flow's variational equations (`variational`); central differences of that
//! smooth flow ([`Hybrid::segment_fd`]) are kept as their check.

use super::model_flow::ModelFlow;
use crate::mechanics::stick::{Phase, StickSlip};
use crate::mechanics::System;
use crate::model::BODY_DOF;
use crate::ode::{first_positive, Dop853, Options, Stepper};
use nalgebra::{DMatrix, SVector};
use std::time::Instant;

mod variational;

/// The discrete state of the hybrid flow.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// Per body (bodies without a paper-law contact: `Slip(1)`, unused).
    pub phases: Vec<Phase>,
    /// Per contact: engaged (always true for a contact without a jump).
    pub engaged: Vec<bool>,
}

/// One event of a hybrid trajectory.
#[derive(Clone, Debug)]
pub struct Event {
    pub t: f64,
    /// The full state reached at the event, before any reset.
    pub before: Vec<f64>,
    /// The full state the next segment starts from (a sticking body's x-velocity set to V).
    pub after: Vec<f64>,
    pub mode_before: Mode,
    pub mode_after: Mode,
    /// Which event function triggered it (the index into the event functions).
    pub trigger: usize,
}

/// A hybrid trajectory: where it ends, its events, and its smooth segments' starts.
#[derive(Clone, Debug)]
pub struct Trajectory {
    pub start_mode: Mode,
    pub end: Vec<f64>,
    pub end_mode: Mode,
    pub events: Vec<Event>,
    /// Time spent stuck, per body (s).
    pub stuck_s: Vec<f64>,
    /// Time in which any body was stuck (s).
    pub any_stuck_s: f64,
}

/// The hybrid flow of a [`ModelFlow`]'s model.
pub struct Hybrid<'a> {
    flow: &'a ModelFlow,
    sys: System<'a>,
    law: Option<StickSlip<'a>>,
    /// Contacts with a jump (hard switch): each has an event function.
    jumps: Vec<usize>,
    opts: Options,
    deadline: Option<Instant>,
}

/// Central-difference step of the segment sensitivities and the event gradients, relative
/// to each component's scale.
pub const FD_STEP: f64 = 1e-5;
/// Most bodies of the hybrid flow (a larger model's monodromy is central differences of
/// whole runs of the ODE driver).
pub const MAX_HYBRID_BODIES: usize = 4;

impl<'a> Hybrid<'a> {
    /// The hybrid flow of `flow` (its model and tolerances); runs fail past `deadline`.
    pub fn new(flow: &'a ModelFlow, deadline: Option<Instant>) -> Self {
        let m = &flow.model;
        let s = &flow.settings().solver;
        Hybrid {
            flow,
            sys: System::new(m),
            law: StickSlip::new(m),
            jumps: (0..m.contacts.len())
                .filter(|&j| {
                    m.contacts[j]
                        .gap(m.contacts[j].spring.free_length)
                        .is_some()
                })
                .collect(),
            opts: Options {
                rtol: s.rtol,
                atol: crate::mechanics::tolerance::scalar(m, s.atol),
                max_steps: s.max_steps,
                ..Options::default()
            },
            deadline,
        }
    }

    /// The mode at the full state `y` (a body at zero slip exactly: stick if friction holds
    /// it; `y`'s x-velocity set to V then), as the ODE driver decides it.
    pub fn initial_mode(&self, y: &mut [f64]) -> Mode {
        let m = &self.flow.model;
        let engaged: Vec<bool> = self.sys.engaged(y);
        let phases = match &self.law {
            Some(l) => l.initial_phases(y, &engaged),
            None => vec![Phase::Slip(1.0); m.bodies.len()],
        };
        Mode { phases, engaged }
    }

    /// dy/dt at the full state `y` in `mode`.
    pub fn rhs(&self, y: &[f64], mode: &Mode, dy: &mut [f64]) {
        match &self.law {
            Some(l) => l.derivative(y, &mode.engaged, &mode.phases, dy),
            None => self.sys.derivative(y, &mode.engaged, dy),
        }
    }

    /// Number of event functions: one per sticking body, then one per hard contact.
    fn n_events(&self) -> usize {
        self.law.as_ref().map_or(0, |l| l.bodies().len()) + self.jumps.len()
    }

    /// Event function `k` at `y` in `mode`: it turns positive where the mode changes.
    pub fn event_value(&self, y: &[f64], mode: &Mode, k: usize) -> f64 {
        let nb = self.law.as_ref().map_or(0, |l| l.bodies().len());
        if k < nb {
            let l = self.law.as_ref().expect("bodies imply a law");
            let b = l.bodies()[k];
            return match mode.phases[b] {
                Phase::Slip(dir) => -dir * l.slip_speed(y, b),
                Phase::Stick => l.margin(y, &mode.engaged, b),
            };
        }
        let j = self.jumps[k - nb];
        let mut gaps = vec![None; self.flow.model.contacts.len()];
        self.sys.contact_gaps(y, &mut gaps);
        let g = gaps[j].unwrap_or(0.0);
        if mode.engaged[j] {
            g
        } else {
            -g
        }
    }

    /// At the event point `y`: the new mode (every event function that is positive flips),
    /// with `y` reset where a body sticks.
    fn switch(&self, y: &mut [f64], mode: &Mode) -> Mode {
        let mut new = mode.clone();
        if !self.jumps.is_empty() {
            let mut gaps = vec![None; self.flow.model.contacts.len()];
            self.sys.contact_gaps(y, &mut gaps);
            for (e, g) in new.engaged.iter_mut().zip(&gaps) {
                *e = g.is_none_or(|g| g < 0.0);
            }
        }
        if let Some(l) = &self.law {
            for (k, &b) in l.bodies().iter().enumerate() {
                if self.event_value(y, mode, k) <= 0.0 {
                    continue;
                }
                new.phases[b] = match mode.phases[b] {
                    Phase::Slip(_) => l.at_zero_slip(y, &new.engaged, b),
                    Phase::Stick => l.broken_loose(y, &new.engaged, b),
                };
            }
        }
        new
    }

    /// Integrate from the full state `y0` in `mode` for `t` s; with `events`, switching modes
    /// at events (else the mode stays frozen: a smooth flow).
    pub fn propagate(
        &self,
        y0: &[f64],
        mode: &Mode,
        t: f64,
        events: bool,
    ) -> Result<Trajectory, String> {
        macro_rules! by_len {
            ($($n:literal),*) => {
                match y0.len() / BODY_DOF {
                    $($n => self.propagate_n::<{ $n * BODY_DOF }>(y0, mode, t, events),)*
                    n => Err(format!("{n} bodies: the hybrid flow handles 1 to {MAX_HYBRID_BODIES}")),
                }
            };
        }
        by_len!(1, 2, 3, 4)
    }

    fn propagate_n<const N: usize>(
        &self,
        y0: &[f64],
        mode0: &Mode,
        t_end: f64,
        events: bool,
    ) -> Result<Trajectory, String> {
        let nb = self.flow.model.bodies.len();
        let mut mode = mode0.clone();
        let mut st = Dop853::new(
            0.0,
            SVector::<f64, N>::from_column_slice(y0),
            self.opts.clone(),
        );
        let mut log = Vec::new();
        let mut stuck = vec![0.0; nb];
        let mut any = 0.0;
        let ne = if events { self.n_events() } else { 0 };
        let mut steps = 0u64;
        while st.t() < t_end {
            let t_prev = st.t();
            {
                let m = &mode;
                let mut f = |_t: f64, y: &SVector<f64, N>| {
                    let mut dy = SVector::<f64, N>::zeros();
                    self.rhs(y.as_slice(), m, dy.as_mut_slice());
                    dy
                };
                st.step(&mut f, t_end).map_err(|e| {
                    format!("the integration failed at t = {:.6e} s: {e:?}", st.t())
                })?;
            }
            steps += 1;
            if steps % 1024 == 0 && self.deadline.is_some_and(|d| Instant::now() > d) {
                return Err("the wall-time budget ran out inside a flow".into());
            }
            let mut event: Option<(f64, usize)> = None;
            for k in 0..ne {
                if let Some(te) = first_positive(st.t_prev(), st.t(), |t| {
                    self.event_value(st.dense(t).as_slice(), &mode, k)
                }) {
                    if event.is_none_or(|(t0, _)| te < t0) {
                        event = Some((te, k));
                    }
                }
            }
            let t_now = event.map_or(st.t(), |e| e.0);
            let stuck_now: Vec<bool> = (0..nb).map(|b| mode.phases[b] == Phase::Stick).collect();
            for b in 0..nb {
                if stuck_now[b] && self.law.as_ref().is_some_and(|l| l.bodies().contains(&b)) {
                    stuck[b] += t_now - t_prev;
                }
            }
            if stuck_now.iter().any(|&s| s) {
                any += t_now - t_prev;
            }
            if let Some((te, k)) = event {
                if log.len() >= 8 && log[log.len() - 8..].iter().all(|e: &Event| e.t == te) {
                    return Err(format!(
                        "the mode chatters at t = {te:.6e} s (8 events at one time)"
                    ));
                }
                let before = st.dense(te);
                let mut after = before;
                let new = self.switch(after.as_mut_slice(), &mode);
                log.push(Event {
                    t: te,
                    before: before.as_slice().to_vec(),
                    after: after.as_slice().to_vec(),
                    mode_before: mode.clone(),
                    mode_after: new.clone(),
                    trigger: k,
                });
                mode = new;
                st.restart(te, after);
            }
        }
        Ok(Trajectory {
            start_mode: mode0.clone(),
            end: st.y().as_slice().to_vec(),
            end_mode: mode,
            events: log,
            stuck_s: stuck,
            any_stuck_s: any,
        })
    }

    /// The reduced field at the full state `y` in `mode`.
    fn field_red(&self, y: &[f64], mode: &Mode) -> Vec<f64> {
        let mut dy = vec![0.0; y.len()];
        self.rhs(y, mode, &mut dy);
        self.flow.reduce(&dy)
    }

    /// Gradient of event function `k` (in `mode`) at the full state `y`, in reduced
    /// coordinates: exact for a slip speed, central differences otherwise.
    fn event_gradient(&self, y: &[f64], mode: &Mode, k: usize) -> Vec<f64> {
        let n = self.flow.dim_red();
        let nb = self.law.as_ref().map_or(0, |l| l.bodies().len());
        let mut g = vec![0.0; n];
        if k < nb {
            let b = self.law.as_ref().expect("a law").bodies()[k];
            if let Phase::Slip(dir) = mode.phases[b] {
                // h = -dir (V - v_x): dh/dv_x = dir.
                let nc = self.flow.coords.len();
                if let Some(i) = self.flow.coords.iter().position(|&c| c == (b, 0)) {
                    g[nc + i] = dir;
                }
                return g;
            }
        }
        let s = self.flow.scale_red();
        let yr = self.flow.reduce(y);
        for i in 0..n {
            let h = FD_STEP * s[i];
            let mut p = yr.clone();
            let mut q = yr.clone();
            p[i] += h;
            q[i] -= h;
            let hp = self.event_value(&self.flow.full_from(y, &p), mode, k);
            let hq = self.event_value(&self.flow.full_from(y, &q), mode, k);
            g[i] = (hp - hq) / (p[i] - q[i]);
        }
        g
    }

    /// The saltation matrix of `e` (reduced coordinates).
    pub fn saltation(&self, e: &Event) -> Result<DMatrix<f64>, String> {
        let n = self.flow.dim_red();
        let fm = self.field_red(&e.before, &e.mode_before);
        let fp = self.field_red(&e.after, &e.mode_after);
        let g = self.event_gradient(&e.before, &e.mode_before, e.trigger);
        let gf: f64 = g.iter().zip(&fm).map(|(a, b)| a * b).sum();
        let s = self.flow.scale_red();
        let size = g
            .iter()
            .zip(s)
            .map(|(a, s)| (a * s).powi(2))
            .sum::<f64>()
            .sqrt()
            * fm.iter()
                .zip(s)
                .map(|(a, s)| (a / s).powi(2))
                .sum::<f64>()
                .sqrt();
        if !(gf.abs() > 1e-9 * size) {
            return Err(format!(
                "an event at t = {:.6e} s is tangential (grazing: grad h . f = {gf:.3e}): its \
                 saltation matrix is undefined",
                e.t
            ));
        }
        let mut m = DMatrix::identity(n, n);
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] += (fp[i] - fm[i]) * g[j] / gf;
            }
        }
        Ok(m)
    }

    /// Sensitivity of the frozen-`mode` flow over `t` from the full state `y` (reduced
    /// coordinates), by its variational equations ([`Hybrid::segment_variational`]).
    pub fn segment(&self, y: &[f64], mode: &Mode, t: f64) -> Result<DMatrix<f64>, String> {
        self.segment_variational(y, mode, t)
    }

    /// The check of [`Hybrid::segment`]: central differences of the frozen-mode flow (steps
    /// FD_STEP x scale).
    pub fn segment_fd(&self, y: &[f64], mode: &Mode, t: f64) -> Result<DMatrix<f64>, String> {
        let n = self.flow.dim_red();
        if t <= 0.0 {
            return Ok(DMatrix::identity(n, n));
        }
        let s = self.flow.scale_red();
        let yr = self.flow.reduce(y);
        let mut m = DMatrix::zeros(n, n);
        for j in 0..n {
            let h = FD_STEP * s[j];
            let mut p = yr.clone();
            let mut q = yr.clone();
            p[j] += h;
            q[j] -= h;
            let ep = self.propagate(&self.flow.full_from(y, &p), mode, t, false)?;
            let eq = self.propagate(&self.flow.full_from(y, &q), mode, t, false)?;
            let (ep, eq) = (self.flow.reduce(&ep.end), self.flow.reduce(&eq.end));
            for i in 0..n {
                m[(i, j)] = (ep[i] - eq[i]) / (p[j] - q[j]);
            }
        }
        Ok(m)
    }

    /// The trajectory from the reduced state `y0` over `t` and its monodromy: segment
    /// sensitivities and saltation matrices multiplied in order.
    pub fn monodromy(&self, y0: &[f64], t: f64) -> Result<(Trajectory, DMatrix<f64>), String> {
        let mut full = self.flow.full(y0);
        let mode = self.initial_mode(&mut full);
        let tr = self.propagate(&full, &mode, t, true)?;
        let n = self.flow.dim_red();
        let mut m = DMatrix::identity(n, n);
        let (mut t0, mut y, mut md) = (0.0, full, mode);
        for e in &tr.events {
            m = self.saltation(e)? * self.segment(&y, &md, e.t - t0)? * m;
            (t0, y, md) = (e.t, e.after.clone(), e.mode_after.clone());
        }
        m = self.segment(&y, &md, t - t0)? * m;
        Ok((tr, m))
    }
}
