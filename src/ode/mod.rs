//! The direct ODE backend: the paper's equations of motion (eq. 4) integrated to high
//! accuracy by Dormand-Prince 5(4) with dense output, or by fixed-step RK4 for comparisons.
//! With the hard contact switch (eq. 5), contact changes are located as events on the dense
//! output and the integration restarts there, so no step straddles a jump in the forces.

mod dop853;
mod integrator;

use crate::mechanics::System;
pub use dop853::Dop853;
pub use integrator::{Dopri5, Options, Rk4, Stats, StepError, Stepper};

use crate::model::{BODY_DOF, MAX_BODIES, MAX_CONTACTS};
use crate::run::{Backend, Observer, RunError, RunStats, Sampler};
use crate::scene::Scene;
use crate::settings::Method;
use nalgebra::SVector;

/// Run `scene` on the ODE backend, feeding every output sample to `obs`.
pub fn run(scene: &Scene, obs: &mut dyn Observer) -> Result<RunStats, RunError> {
    let y0 = crate::mechanics::statics::initial_state(&scene.model)
        .map_err(|e| RunError::Setup(e.to_string()))?;
    match scene.model.bodies.len() {
        1 => run_n::<{ BODY_DOF }>(scene, &y0, obs),
        2 => run_n::<{ 2 * BODY_DOF }>(scene, &y0, obs),
        3 => run_n::<{ 3 * BODY_DOF }>(scene, &y0, obs),
        n => Err(RunError::Setup(format!(
            "{n} bodies: the ODE backend handles 1 to {MAX_BODIES}"
        ))),
    }
}

/// Hard-switch contact state: which contacts are engaged, decided by the sign of their gap.
fn engaged_at(sys: &System, y: &[f64], engaged: &mut [bool; MAX_CONTACTS]) {
    let mut l = [0.0; MAX_CONTACTS];
    sys.contact_lengths(y, &mut l);
    for (j, c) in sys.model().contacts.iter().enumerate() {
        engaged[j] = c.spring.gap(l[j]) < 0.0;
    }
}

fn run_n<const N: usize>(
    scene: &Scene,
    y0: &[f64],
    obs: &mut dyn Observer,
) -> Result<RunStats, RunError> {
    let model = &scene.model;
    let sys = System::new(model);
    let y0 = SVector::<f64, N>::from_column_slice(y0);
    let opts = Options {
        rtol: scene.solver.rtol,
        atol: scene.solver.atol,
        max_steps: scene.solver.max_steps,
        ..Options::default()
    };
    let started = std::time::Instant::now();
    let mut engaged = [true; MAX_CONTACTS];
    engaged_at(&sys, y0.as_slice(), &mut engaged);
    let hard = model.has_hard_contacts();
    let mut sampler = Sampler::new(scene.t_end, scene.solver.output_dt);
    let stats = match scene.solver.method {
        Method::Dopri5 => drive(
            &sys,
            Dopri5::new(0.0, y0, opts),
            &mut engaged,
            hard,
            &mut sampler,
            scene.t_end,
            obs,
        )?,
        Method::Dop853 => drive(
            &sys,
            Dop853::new(0.0, y0, opts),
            &mut engaged,
            hard,
            &mut sampler,
            scene.t_end,
            obs,
        )?,
        Method::Rk4 => drive(
            &sys,
            Rk4::new(0.0, y0, scene.solver.dt, opts),
            &mut engaged,
            hard,
            &mut sampler,
            scene.t_end,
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

/// Gap of contact `j` (l - L) on the stepper's dense output at time `t`.
fn gap_at<const N: usize, S: Stepper<N>>(sys: &System, st: &S, j: usize, t: f64) -> f64 {
    let y = st.dense(t);
    let c = &sys.model().contacts[j];
    let mut l = [0.0; MAX_CONTACTS];
    sys.contact_lengths(y.as_slice(), &mut l);
    c.spring.gap(l[j])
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
) -> Option<f64> {
    // Normalise so that "after" the event g > 0.
    let sgn = if engaged { 1.0 } else { -1.0 };
    let g = |t: f64| sgn * gap_at(sys, st, j, t);
    let (t0, t1) = (st.t_prev(), st.t());
    let mut a = t0;
    let mut ga = g(a);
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
            b = t;
            gb = gt;
            if side == 1 {
                ga *= 0.5;
            }
            side = 1;
        } else {
            a = t;
            ga = gt;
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
    engaged: &mut [bool; MAX_CONTACTS],
    hard: bool,
    sampler: &mut Sampler,
    t_end: f64,
    obs: &mut dyn Observer,
) -> Result<Stats, RunError> {
    let model = sys.model();
    let nc = model.contacts.len();
    let mut forces = [0.0; MAX_CONTACTS];
    let p0 = model.pretension;
    let mut emit = |t: f64,
                    y: &SVector<f64, N>,
                    engaged: &[bool; MAX_CONTACTS],
                    obs: &mut dyn Observer|
     -> Result<(), RunError> {
        sys.contact_forces(y.as_slice(), engaged, &mut forces);
        for f in forces.iter_mut().take(nc) {
            *f /= p0;
        }
        obs.sample(t, y.as_slice(), &forces[..nc])
            .map_err(RunError::Output)
    };
    // The first sample is the initial state.
    if sampler.next_time().is_some_and(|t| t <= 0.0) {
        let y = *st.y();
        emit(0.0, &y, engaged, obs)?;
        sampler.advance();
    }
    while st.t() < t_end {
        let frozen = *engaged;
        let mut f = |_t: f64, y: &SVector<f64, N>| {
            let mut dy = SVector::<f64, N>::zeros();
            sys.derivative(y.as_slice(), &frozen, dy.as_mut_slice());
            dy
        };
        st.step(&mut f, t_end).map_err(|e| {
            let t = match &e {
                StepError::StepSizeUnderflow { t, .. }
                | StepError::TooManySteps { t, .. }
                | StepError::NonFinite { t } => *t,
            };
            let mut reason = e.to_string();
            if let Some(hint) = sticking_hint(model, st.y().as_slice()) {
                reason = format!("{reason} ({hint})");
            }
            RunError::Diverged {
                t,
                reason,
                state: describe_state(model, st.y().as_slice()),
            }
        })?;
        // A hard contact whose gap crossed to the other side: stop the step at the crossing.
        let mut event: Option<(f64, usize)> = None;
        if hard {
            for (j, c) in model.contacts.iter().enumerate() {
                if c.spring.switch == crate::laws::Switch::Hard {
                    if let Some(te) = locate(sys, &st, j, engaged[j]) {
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
            emit(ts, &y, engaged, obs)?;
            sampler.advance();
        }
        if let Some((te, _)) = event {
            let y = st.dense(te);
            // Re-decide every hard contact at the event point (simultaneous events included).
            engaged_at(sys, y.as_slice(), engaged);
            st.restart(te, y);
        }
    }
    Ok(st.stats())
}

/// Why a run may have stalled: a body sliding at the disc speed, where Coulomb's sign(Vrel)
/// switches at every step (the paper's model has no stick phase).
fn sticking_hint(model: &crate::model::Model, y: &[f64]) -> Option<String> {
    let v = model.disc_speed;
    let stuck = model
        .contacts
        .iter()
        .find(|c| (v - y[BODY_DOF * c.body + 3]).abs() <= 1e-6 * v.abs().max(1e-3))?;
    matches!(model.friction, crate::laws::Friction::Coulomb { .. }).then(|| {
        format!(
            "body `{}` slides at the disc speed: it sticks, and Coulomb friction's sign(Vrel) chatters; \
             friction law = \"regularised\" with v_regularise models sticking",
            model.bodies[stuck.body].name
        )
    })
}

/// A readable dump of a state, for divergence messages.
pub(crate) fn describe_state(model: &crate::model::Model, y: &[f64]) -> String {
    let mut s = String::new();
    for (b, body) in model.bodies.iter().enumerate() {
        let o = BODY_DOF * b;
        s.push_str(&format!(
            "{}: x = {:e} m, y = {:e} m, theta = {:e} rad, vx = {:e} m/s, vy = {:e} m/s, omega = {:e} rad/s; ",
            body.name, y[o], y[o + 1], y[o + 2], y[o + 3], y[o + 4], y[o + 5]
        ));
    }
    s.trim_end_matches("; ").to_string()
}
