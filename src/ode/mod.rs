//! The direct ODE backend: the paper's equations of motion (eq. 4) integrated to high
//! accuracy by Dormand-Prince 5(4) with dense output, or by fixed-step RK4 for comparisons.
//! With the hard contact switch (eq. 5), contact changes are located as events on the dense
//! output and the integration restarts there, so no step straddles a jump in the forces.

mod chatter;
pub use chatter::{MAX_CRAWL, MAX_FLIPS};
mod dop853;
mod dopri5;
mod embedded;
mod integrator;
mod rk4;
pub mod stick;

use crate::mechanics::System;
pub use dop853::Dop853;
pub use dopri5::Dopri5;
pub use integrator::{Options, Stats, StepError, Stepper};
pub use rk4::Rk4;

use crate::model::{Model, BODY_DOF, MAX_BODIES};
use crate::run::{Backend, Diverged, Observer, RunError, RunStats, Sampler, Samples};
use crate::mechanics::tolerance;
use crate::settings::{Method, Settings, SolverSettings};
use nalgebra::SVector;

/// Run `model` from the state `y0` (6 per body) on the ODE backend with `settings`, feeding
/// every output sample to `obs`.
///
/// The state is a fixed-size vector, one instantiation per body count from 1 to
/// [`MAX_BODIES`], so every model integrates on the stack with no allocation per step.
pub fn run(
    model: &Model,
    settings: &Settings,
    y0: &[f64],
    obs: &mut dyn Observer,
) -> Result<RunStats, RunError> {
    if model.friction.stick_slip().is_some() {
        return stick::run(model, settings, y0, obs, None); // the stick phase's own events
    }
    if y0.len() != model.state_len() {
        return Err(RunError::Settings(format!(
            "initial state of {} components for {} bodies (6 each)",
            y0.len(),
            model.bodies.len()
        )));
    }
    macro_rules! by_bodies {
        ($($n:literal),*) => {
            match model.bodies.len() {
                $($n => run_n::<{ $n * BODY_DOF }>(model, settings, y0, obs),)*
                n => Err(RunError::Settings(format!(
                    "{n} bodies: the ODE backend handles 1 to {MAX_BODIES}"
                ))),
            }
        };
    }
    by_bodies!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16)
}

/// The stepper options of a run from `y0`: the scene's tolerances, the absolute one per
/// component ([`crate::mechanics::tolerance`]).
pub(crate) fn options(model: &Model, solver: &SolverSettings, y0: &[f64]) -> Options {
    let atol_each = tolerance::absolute_tolerances(model, y0, solver.atol, solver.rtol, solver.method);
    Options {
        rtol: solver.rtol,
        atol: atol_each.iter().copied().fold(f64::INFINITY, f64::min),
        atol_each,
        max_steps: solver.max_steps,
        ..Options::default()
    }
}

/// Hard-switch contact state: which contacts are engaged, decided by the sign of their gap
/// (a contact whose law has no jump counts as engaged; its `engaged` flag is unused).
fn engaged_at(sys: &System, y: &[f64], gaps: &mut [Option<f64>], engaged: &mut [bool]) {
    sys.contact_gaps(y, gaps);
    for (e, g) in engaged.iter_mut().zip(gaps.iter()) {
        *e = g.is_none_or(|g| g < 0.0);
    }
}

fn run_n<const N: usize>(
    model: &Model,
    settings: &Settings,
    y0: &[f64],
    obs: &mut dyn Observer,
) -> Result<RunStats, RunError> {
    let solver = &settings.solver;
    let sys = System::new(model);
    let y0 = SVector::<f64, N>::from_column_slice(y0);
    let opts = options(model, solver, y0.as_slice());
    let started = std::time::Instant::now();
    let nc = model.contacts.len();
    let mut ev = Events {
        engaged: vec![true; nc],
        gaps: vec![None; nc],
        hard: model.has_hard_contacts(),
    };
    engaged_at(&sys, y0.as_slice(), &mut ev.gaps, &mut ev.engaged);
    let mut sampler = Sampler::new(settings.t_end, solver.output_dt);
    let stats = match solver.method {
        Method::Dopri5 => drive(
            &sys,
            Dopri5::new(0.0, y0, opts),
            &mut ev,
            &mut sampler,
            settings.t_end,
            obs,
        )?,
        Method::Dop853 => drive(
            &sys,
            Dop853::new(0.0, y0, opts),
            &mut ev,
            &mut sampler,
            settings.t_end,
            obs,
        )?,
        Method::Rk4 => drive(
            &sys,
            Rk4::new(0.0, y0, solver.dt, opts),
            &mut ev,
            &mut sampler,
            settings.t_end,
            obs,
        )?,
    };
    Ok(RunStats {
        backend: Backend::Ode,
        steps: stats.steps,
        rejected: stats.rejected,
        rhs_evals: stats.rhs_evals,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The hard contacts' event state during a run.
struct Events {
    /// Which contacts are engaged (frozen for the RHS within a step).
    engaged: Vec<bool>,
    /// Scratch for the contacts' gaps.
    gaps: Vec<Option<f64>>,
    /// Whether any contact has a jump to locate.
    hard: bool,
}

/// Gap of contact `j` (l - L) on the stepper's dense output at time `t`.
fn gap_at<const N: usize, S: Stepper<N>>(
    sys: &System,
    st: &S,
    j: usize,
    t: f64,
    gaps: &mut [Option<f64>],
) -> f64 {
    let y = st.dense(t);
    sys.contact_gaps(y.as_slice(), gaps);
    gaps[j].expect("events only for contacts with a gap")
}

/// Points per step at which a hard contact's gap is checked on the dense output (the end
/// point and this many minus one interior points), so that a lift-off and re-contact within
/// one step is seen too.
const EVENT_CHECKS: usize = 4;

/// Earliest time in the last step where contact `j`'s gap reaches the side opposite to
/// `engaged`, if it does: the first of `EVENT_CHECKS` evenly spaced points on the new side
/// brackets the crossing, which Illinois regula falsi then refines on the dense output. Returns
/// the end of the bracket that lies on the new side, so the restarted state is consistent with
/// the flipped contact state.
fn locate<const N: usize, S: Stepper<N>>(
    sys: &System,
    st: &S,
    j: usize,
    engaged: bool,
    gaps: &mut [Option<f64>],
) -> Option<f64> {
    // Normalise so that "after" the event g > 0.
    let sgn = if engaged { 1.0 } else { -1.0 };
    first_positive(st.t_prev(), st.t(), |t| sgn * gap_at(sys, st, j, t, gaps))
}

/// Earliest time in `[t0, t1]` where `g` turns positive, if it does (the end of the final
/// bracket on the positive side): `EVENT_CHECKS` evenly spaced points, then Illinois. The
/// driver's event location, also used by the cycle analysis' hybrid flow.
pub(crate) fn first_positive(t0: f64, t1: f64, mut g: impl FnMut(f64) -> f64) -> Option<f64> {
    let (mut a, mut ga) = (t0, g(t0));
    if ga > 0.0 {
        return Some(a);
    }
    let mut bracket = None;
    for i in 1..=EVENT_CHECKS {
        let b = if i == EVENT_CHECKS {
            t1
        } else {
            t0 + (t1 - t0) * i as f64 / EVENT_CHECKS as f64
        };
        let gb = g(b);
        if gb > 0.0 {
            bracket = Some((b, gb));
            break;
        }
        (a, ga) = (b, gb);
    }
    let (mut b, mut gb) = bracket?;
    let mut side = 0;
    for _ in 0..200 {
        if b - a <= 4.0 * f64::EPSILON * b.abs().max(1e-300) {
            break;
        }
        let mut t = (a * gb - b * ga) / (gb - ga);
        if !(t > a && t < b) {
            t = 0.5 * (a + b);
        }
        let gt = g(t);
        if gt > 0.0 {
            (b, gb) = (t, gt);
            if side == 1 {
                ga *= 0.5;
            }
            side = 1;
        } else {
            (a, ga) = (t, gt);
            if side == -1 {
                gb *= 0.5;
            }
            side = -1;
        }
    }
    Some(b)
}

fn drive<const N: usize, S: Stepper<N>>(
    sys: &System,
    mut st: S,
    ev: &mut Events,
    sampler: &mut Sampler,
    t_end: f64,
    obs: &mut dyn Observer,
) -> Result<Stats, RunError> {
    let model = sys.model();
    let nc = model.contacts.len();
    let mut frozen = vec![true; nc];
    let mut batch = Batch::<N>::new(nc, model.pretension);
    let mut chatter = chatter::Chatter::new(sys);
    // The first sample is the initial state.
    if sampler.next_time().is_some_and(|t| t <= 0.0) {
        batch.push(0.0, *st.y());
        sampler.advance();
        batch.emit(sys, &ev.engaged, obs)?;
    }
    while st.t() < t_end {
        frozen.copy_from_slice(&ev.engaged);
        let frozen = &frozen[..];
        let mut f = |_t: f64, y: &SVector<f64, N>| {
            let mut dy = SVector::<f64, N>::zeros();
            sys.derivative(y.as_slice(), frozen, dy.as_mut_slice());
            dy
        };
        st.step(&mut f, t_end)
            .map_err(|e| step_failure(model, e, st.y().as_slice()))?;
        if let Some(reason) = chatter.step(sys, st.t(), st.y().as_slice()) {
            return Err(RunError::diverged(model, st.t(), reason, st.y().as_slice()));
        }
        // A hard contact whose gap crossed to the other side: stop the step at the crossing.
        let mut event: Option<(f64, usize)> = None;
        if ev.hard {
            for (j, c) in model.contacts.iter().enumerate() {
                if c.gap(c.spring.free_length).is_some() {
                    if let Some(te) = locate(sys, &st, j, ev.engaged[j], &mut ev.gaps) {
                        if event.is_none_or(|(t0, _)| te < t0) {
                            event = Some((te, j));
                        }
                    }
                }
            }
        }
        let t_valid = event.map_or(st.t(), |(te, _)| te);
        while let Some(ts) = sampler.next_time() {
            if ts > t_valid {
                break;
            }
            let y = if ts == st.t() { *st.y() } else { st.dense(ts) };
            batch.push(ts, y);
            sampler.advance();
            if batch.full() {
                batch.emit(sys, &ev.engaged, obs)?;
            }
        }
        batch.emit(sys, &ev.engaged, obs)?;
        if let Some((te, _)) = event {
            let y = st.dense(te);
            // Re-decide every hard contact at the event point (simultaneous events included).
            engaged_at(sys, y.as_slice(), &mut ev.gaps, &mut ev.engaged);
            st.restart(te, y);
        }
    }
    Ok(st.stats())
}

/// Output samples of one step, gathered before their contact forces are evaluated in one
/// loop (independent evaluations overlap; one at a time each waits for its sin_cos) and
/// handed to the observer in one call, in time order.
struct Batch<const N: usize> {
    t: [f64; BATCH],
    y: [[f64; N]; BATCH],
    /// N/P0 of every contact, `nc` per sample.
    forces: Vec<f64>,
    len: usize,
    nc: usize,
    p0: f64,
}

/// Samples per batch: a step's samples in one or two batches where steps are long against
/// the output step (case 3 with DOP853 at rtol 1e-9: 69 a step), so that the observers'
/// work per batch is spread over many samples (16 gave 723 batches there, 64 gives 290).
const BATCH: usize = 64;

impl<const N: usize> Batch<N> {
    fn new(nc: usize, p0: f64) -> Self {
        Batch {
            t: [0.0; BATCH],
            y: [[0.0; N]; BATCH],
            forces: vec![0.0; nc * BATCH],
            len: 0,
            nc,
            p0,
        }
    }

    fn push(&mut self, t: f64, y: SVector<f64, N>) {
        self.t[self.len] = t;
        self.y[self.len] = y.data.0[0];
        self.len += 1;
    }

    fn full(&self) -> bool {
        self.len == BATCH
    }

    /// Contact forces of the gathered samples (hard switches at `engaged`), then the samples
    /// to `obs`; empties the batch.
    fn emit(
        &mut self,
        sys: &System,
        engaged: &[bool],
        obs: &mut dyn Observer,
    ) -> Result<(), RunError> {
        let (n, nc) = (std::mem::take(&mut self.len), self.nc);
        if n == 0 {
            return Ok(());
        }
        let states = self.y[..n].as_flattened();
        sys.contact_forces_each(states, N, engaged, &mut self.forces[..n * nc]);
        // In N/P0, in a loop of its own (off the forces' latency).
        for f in &mut self.forces[..n * nc] {
            *f /= self.p0;
        }
        let s = Samples {
            t: &self.t[..n],
            states,
            forces: &self.forces[..n * nc],
            dim: N,
            nc,
        };
        obs.samples(&s).map_err(|s| RunError::Output(s.error))
    }
}

/// The run error of a failed step at state `y`, with a stall explained by [`sticking`].
fn step_failure(model: &Model, e: StepError, y: &[f64]) -> RunError {
    let (t, reason) = match e {
        StepError::StepSizeUnderflow { t, h } => (t, Diverged::StepSizeUnderflow { h }),
        StepError::TooManySteps { t, steps } => (t, Diverged::TooManySteps { max_steps: steps }),
        StepError::NonFinite { t } => (t, Diverged::NonFinite),
    };
    RunError::diverged(model, t, sticking(model, y, reason), y)
}

/// A stalled run's reason, explained when a body slides at the disc speed under Coulomb
/// friction, where sign(Vrel) switches at every step (the paper's model has no stick phase).
fn sticking(model: &Model, y: &[f64], cause: Diverged) -> Diverged {
    let v = model.disc_speed;
    let stuck = model
        .contacts
        .iter()
        .find(|c| (v - y[BODY_DOF * c.body + 3]).abs() <= 1e-6 * v.abs().max(1e-3));
    match stuck {
        Some(c) if matches!(model.friction, crate::laws::Friction::Coulomb { .. }) => {
            Diverged::Sticking {
                body: model.bodies[c.body].name.clone(),
                cause: Box::new(cause),
            }
        }
        _ => cause,
    }
}
