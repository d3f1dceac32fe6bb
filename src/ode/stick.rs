//! The ODE driver for stick-slip friction: the stick phase as a non-smooth state located by
//! events, beside the hard contacts' events of the plain driver (`ode/mod.rs`).
//!
//! Each body that sticks or slips (`mechanics::stick`) has one event function for its phase:
//! - slipping in direction `dir`: `-dir (V - v_x)`, which turns positive where the slip speed
//!   crosses zero; there the x-velocity is set to V exactly and the body sticks if
//!   `|needed| <= mu_s N`, else slips on the other way;
//! - stuck: `|needed| - mu_s N`, which turns positive where the friction can no longer hold it.
//!
//! Each event is found on the dense output like a contact change (a sign check at
//! `EVENT_CHECKS` points, then Illinois regula falsi) and the integration restarts there, so
//! no step straddles a switch, and the kinetic friction's sign is frozen within a step.

use super::{engaged_at, first_positive, locate, step_failure, Events};
use super::{options, Dop853, Dopri5, Rk4, Stepper};
use crate::mechanics::stick::{Phase, StickSlip};
use crate::mechanics::System;
use crate::model::{Model, BODY_DOF, MAX_BODIES};
use crate::run::{Backend, Observer, RunError, RunStats, Sampler};
use crate::settings::{Method, Settings};
use nalgebra::SVector;

/// One switch of a body between slip and stick, at time `t` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    pub t: f64,
    pub body: usize,
    /// True: slip -> stick; false: stick -> slip.
    pub stick: bool,
}

/// Run a stick-slip `model` (friction `StickSlip`) from `y0` on the ODE backend, feeding every
/// sample to `obs` and, if given, recording every slip/stick switch in `log`.
pub fn run(
    model: &Model,
    settings: &Settings,
    y0: &[f64],
    obs: &mut dyn Observer,
    log: Option<&mut Vec<Transition>>,
) -> Result<RunStats, RunError> {
    let Some(law) = StickSlip::new(model) else {
        return Err(RunError::Settings(
            "the stick-slip driver needs friction law = \"stick-slip\"".into(),
        ));
    };
    if y0.len() != model.state_len() {
        return Err(RunError::Settings(format!(
            "initial state of {} components for {} bodies (6 each)",
            y0.len(),
            model.bodies.len()
        )));
    }
    let mut none = Vec::new();
    let log = log.unwrap_or(&mut none);
    macro_rules! by_bodies {
        ($($n:literal),*) => {
            match model.bodies.len() {
                $($n => run_n::<{ $n * BODY_DOF }>(&law, settings, y0, obs, log),)*
                n => Err(RunError::Settings(format!(
                    "{n} bodies: the ODE backend handles 1 to {MAX_BODIES}"
                ))),
            }
        };
    }
    by_bodies!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16)
}

fn run_n<const N: usize>(
    law: &StickSlip,
    settings: &Settings,
    y0: &[f64],
    obs: &mut dyn Observer,
    log: &mut Vec<Transition>,
) -> Result<RunStats, RunError> {
    let model = law.model();
    let solver = &settings.solver;
    let sys = System::new(model);
    let nc = model.contacts.len();
    let mut ev = Events {
        engaged: vec![true; nc],
        gaps: vec![None; nc],
        hard: model.has_hard_contacts(),
    };
    engaged_at(&sys, y0, &mut ev.gaps, &mut ev.engaged);
    let mut y0 = SVector::<f64, N>::from_column_slice(y0);
    let phases = law.initial_phases(y0.as_mut_slice(), &ev.engaged);
    let opts = options(model, solver, y0.as_slice());
    let started = std::time::Instant::now();
    let mut d = Driver {
        sys: &sys,
        law,
        ev,
        phases,
        log,
    };
    let mut sampler = Sampler::new(settings.t_end, solver.output_dt);
    let t_end = settings.t_end;
    let stats = match solver.method {
        Method::Dopri5 => d.drive(Dopri5::new(0.0, y0, opts), &mut sampler, t_end, obs)?,
        Method::Dop853 => d.drive(Dop853::new(0.0, y0, opts), &mut sampler, t_end, obs)?,
        Method::Rk4 => d.drive(Rk4::new(0.0, y0, solver.dt, opts), &mut sampler, t_end, obs)?,
    };
    Ok(RunStats {
        backend: Backend::Ode,
        steps: stats.steps,
        rejected: stats.rejected,
        rhs_evals: stats.rhs_evals,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The event state of a stick-slip run.
struct Driver<'a, 'm> {
    sys: &'a System<'m>,
    law: &'a StickSlip<'m>,
    ev: Events,
    /// Phase of every body (frozen for the RHS within a step).
    phases: Vec<Phase>,
    log: &'a mut Vec<Transition>,
}

impl Driver<'_, '_> {
    /// Event function of body `b` in its current phase at state `y` (> 0: switch).
    fn switch_fn(&self, y: &[f64], b: usize) -> f64 {
        match self.phases[b] {
            Phase::Slip(dir) => -dir * self.law.slip_speed(y, b),
            Phase::Stick => self.law.margin(y, &self.ev.engaged, b),
        }
    }

    /// At the event point `y` (time `t`): flip every body whose event function is positive.
    fn switch(&mut self, t: f64, y: &mut [f64]) {
        for &b in self.law.bodies() {
            if self.switch_fn(y, b) <= 0.0 {
                continue;
            }
            let new = match self.phases[b] {
                Phase::Slip(_) => self.law.at_zero_slip(y, &self.ev.engaged, b),
                Phase::Stick => self.law.broken_loose(y, &self.ev.engaged, b),
            };
            if (new == Phase::Stick) != (self.phases[b] == Phase::Stick) {
                self.log.push(Transition {
                    t,
                    body: b,
                    stick: new == Phase::Stick,
                });
            }
            self.phases[b] = new;
        }
    }

    fn drive<const N: usize, S: Stepper<N>>(
        &mut self,
        mut st: S,
        sampler: &mut Sampler,
        t_end: f64,
        obs: &mut dyn Observer,
    ) -> Result<super::Stats, RunError> {
        let model = self.sys.model();
        let nc = model.contacts.len();
        let mut forces = vec![0.0; nc];
        let p0 = model.pretension;
        let sys = self.sys;
        let mut emit = |t: f64, y: &SVector<f64, N>, engaged: &[bool], obs: &mut dyn Observer| {
            sys.contact_forces(y.as_slice(), engaged, &mut forces);
            for f in forces.iter_mut() {
                *f /= p0;
            }
            obs.sample(t, y.as_slice(), &forces)
        };
        if sampler.next_time().is_some_and(|t| t <= 0.0) {
            let y = *st.y();
            emit(0.0, &y, &self.ev.engaged, obs)?;
            sampler.advance();
        }
        let mut frozen = vec![true; nc];
        while st.t() < t_end {
            frozen.copy_from_slice(&self.ev.engaged);
            let (law, phases, frozen) = (self.law, &self.phases[..], &frozen[..]);
            let mut f = |_t: f64, y: &SVector<f64, N>| {
                let mut dy = SVector::<f64, N>::zeros();
                law.derivative(y.as_slice(), frozen, phases, dy.as_mut_slice());
                dy
            };
            st.step(&mut f, t_end)
                .map_err(|e| step_failure(model, e, st.y().as_slice()))?;
            // The earliest hard-contact or stick-slip event in the step.
            let mut event: Option<f64> = None;
            let mut earliest = |te: Option<f64>| {
                if let Some(te) = te {
                    if event.is_none_or(|t0| te < t0) {
                        event = Some(te);
                    }
                }
            };
            if self.ev.hard {
                for (j, c) in model.contacts.iter().enumerate() {
                    if c.gap(c.spring.free_length).is_some() {
                        earliest(locate(sys, &st, j, self.ev.engaged[j], &mut self.ev.gaps));
                    }
                }
            }
            for &b in self.law.bodies() {
                earliest(first_positive(st.t_prev(), st.t(), |t| {
                    self.switch_fn(st.dense(t).as_slice(), b)
                }));
            }
            let t_valid = event.unwrap_or(st.t());
            while let Some(ts) = sampler.next_time() {
                if ts > t_valid {
                    break;
                }
                let y = if ts == st.t() { *st.y() } else { st.dense(ts) };
                emit(ts, &y, &self.ev.engaged, obs)?;
                sampler.advance();
            }
            if let Some(te) = event {
                let mut y = st.dense(te);
                if self.ev.hard {
                    engaged_at(sys, y.as_slice(), &mut self.ev.gaps, &mut self.ev.engaged);
                }
                self.switch(te, y.as_mut_slice());
                st.restart(te, y);
            }
        }
        Ok(st.stats())
    }
}
