//! The model's flow map for shooting: a run of the ODE backend from a given state for a
//! given time ([`Simulation::run_from`]), so contact events, the physics rule and the
//! integrator are the driver's own. Only the free coordinates and their velocities are
//! unknowns (a locked rotation would add a multiplier 1 and make Newton singular).

use super::shooting::Flow;
use crate::mechanics::statics::free_coords;
use crate::mechanics::System;
use crate::model::{Model, Slip, BODY_DOF};
use crate::run::{Backend, Observer};
use crate::settings::{Atol, Method, Settings};
use crate::Simulation;
use nalgebra::DMatrix;

/// Relative tolerance of the shooting's integrations (DOP853).
pub const SHOOT_RTOL: f64 = 1e-12;
/// Absolute tolerance of the shooting's integrations, as a fraction of the smallest contact
/// compression P0/k.
pub const SHOOT_ATOL_FRACTION: f64 = 1e-10;
/// A contact sticks while its slip speed is within this fraction of the disc speed (the
/// stick phase of a stick-slip law has exactly zero slip; the ODE driver's own stall check
/// uses the same 1e-6).
pub const STICK_TOLERANCE: f64 = 1e-6;
/// How much looser the tolerances of the check run of [`ModelFlow::moduli_error`] are.
pub const LOOSE: f64 = 10.0;

/// The flow of `model` in reduced coordinates: free positions then their velocities.
#[derive(Clone, Debug)]
pub struct ModelFlow {
    pub model: Model,
    settings: Settings,
    /// Free coordinates (body, 0 = x, 1 = y, 2 = theta).
    pub coords: Vec<(usize, usize)>,
    /// The full state the locked components are taken from.
    base: Vec<f64>,
    scale: Vec<f64>,
    /// Monodromies from the hybrid flow's segments and saltation matrices
    /// ([`super::hybrid`]) instead of central differences of whole runs.
    saltation: bool,
    /// Runs of the hybrid flow fail past this instant.
    deadline: Option<std::time::Instant>,
    /// Flows run so far (whole runs and segment runs of the monodromies).
    pub flows: std::cell::Cell<u64>,
}

/// Keeps the last sample of a run.
struct Last(Vec<f64>);

impl Observer for Last {
    fn sample(&mut self, _t: f64, state: &[f64], _forces: &[f64]) -> std::io::Result<()> {
        self.0.clear();
        self.0.extend_from_slice(state);
        Ok(())
    }
}

/// Settings of the shooting's integrations: DOP853 at [`SHOOT_RTOL`], the scene's step budget.
pub fn shooting_settings(model: &Model, scene: &Settings) -> Settings {
    let mut s = scene.clone();
    s.solver.method = Method::Dop853;
    s.solver.rtol = SHOOT_RTOL;
    s.solver.atol = Atol::Scalar(SHOOT_ATOL_FRACTION * length_scale(model));
    s
}

/// The length that sets the contact forces: the smallest contact compression P0/k (1 mm
/// for a model without contacts).
pub fn length_scale(model: &Model) -> f64 {
    let l = model.contact_compression();
    if l.is_finite() && l > 0.0 {
        l
    } else {
        1e-3
    }
}

impl ModelFlow {
    /// The flow of `model` with `settings` (already tightened, see [`shooting_settings`]);
    /// `base` supplies the locked components; `omega` (rad/s) scales the velocities.
    pub fn new(model: Model, settings: Settings, base: &[f64], omega: f64) -> ModelFlow {
        let coords = free_coords(&model);
        let l = length_scale(&model);
        let n = coords.len();
        let mut scale = vec![0.0; 2 * n];
        for (i, &(b, k)) in coords.iter().enumerate() {
            let size = if k == 2 {
                l / model.bodies[b]
                    .half_width
                    .max(model.bodies[b].half_height)
                    .max(1e-3)
            } else {
                l
            };
            scale[i] = size;
            scale[n + i] = size * omega.max(1.0);
        }
        ModelFlow {
            model,
            settings,
            coords,
            base: base.to_vec(),
            scale,
            saltation: false,
            deadline: None,
            flows: std::cell::Cell::new(0),
        }
    }

    /// The same flow with monodromies by saltation matrices ([`super::hybrid`]), its hybrid
    /// runs failing past `deadline`.
    pub fn with_saltation(mut self, deadline: Option<std::time::Instant>) -> ModelFlow {
        self.saltation = self.model.bodies.len() <= super::hybrid::MAX_HYBRID_BODIES;
        self.deadline = deadline;
        self
    }

    /// Error bound of the moduli of the multipliers of `m`, the variational monodromy of
    /// (`y0`, `t`): their largest change when it is recomputed at tolerances LOOSE times
    /// looser (the error at the tight ones is smaller), at least NEUTRAL_FACTOR x the
    /// variational equations' own bound. None for a monodromy by differences.
    pub fn moduli_error(&self, y0: &[f64], t: f64, m: &DMatrix<f64>) -> Option<Result<f64, String>> {
        if !self.saltation {
            return None;
        }
        let mut loose = self.clone();
        loose.settings.solver.rtol *= LOOSE;
        loose.settings.solver.atol = loose.settings.solver.atol.scaled(LOOSE);
        let own = super::floquet::NEUTRAL_FACTOR
            * super::hybrid::Hybrid::new(self, None).variational_error();
        let moduli = |m: &DMatrix<f64>| -> Result<Vec<f64>, String> {
            let mut v: Vec<f64> = crate::analysis::stability::eigenvalues_general(m)
                .map_err(|e| e.to_string())?
                .iter()
                .map(|z| z.norm())
                .collect();
            v.sort_by(|a, b| b.total_cmp(a));
            Ok(v)
        };
        Some((|| {
            let (_, ml) = loose
                .flow_with_jacobian(y0, t)
                .unwrap_or_else(|| Err("no variational flow".into()))?;
            let (a, b) = (moduli(m)?, moduli(&ml)?);
            Ok(a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(own, f64::max))
        })())
    }

    /// The integration settings of the flow.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The deadline of the hybrid runs, if any.
    pub fn deadline(&self) -> Option<std::time::Instant> {
        self.deadline
    }

    /// Reduced dimension (free coordinates and their velocities).
    pub fn dim_red(&self) -> usize {
        2 * self.coords.len()
    }

    /// The scale of each reduced component.
    pub fn scale_red(&self) -> &[f64] {
        &self.scale
    }

    /// The full state with `full`'s locked components and the reduced state `y`.
    pub fn full_from(&self, full: &[f64], y: &[f64]) -> Vec<f64> {
        let n = self.coords.len();
        let mut f = full.to_vec();
        for (i, &(b, k)) in self.coords.iter().enumerate() {
            f[BODY_DOF * b + k] = y[i];
            f[BODY_DOF * b + 3 + k] = y[n + i];
        }
        f
    }

    /// The reduced state of a full state.
    pub fn reduce(&self, full: &[f64]) -> Vec<f64> {
        let n = self.coords.len();
        let mut y = vec![0.0; 2 * n];
        for (i, &(b, k)) in self.coords.iter().enumerate() {
            y[i] = full[BODY_DOF * b + k];
            y[n + i] = full[BODY_DOF * b + 3 + k];
        }
        y
    }

    /// The full state (6 per body) of a reduced one.
    pub fn full(&self, y: &[f64]) -> Vec<f64> {
        let n = self.coords.len();
        let mut f = self.base.clone();
        for (i, &(b, k)) in self.coords.iter().enumerate() {
            f[BODY_DOF * b + k] = y[i];
            f[BODY_DOF * b + 3 + k] = y[n + i];
        }
        f
    }

    /// Run from the reduced state `y0` for `t` with output step `dt`, feeding `obs`.
    pub fn observe(
        &self,
        y0: &[f64],
        t: f64,
        dt: f64,
        obs: &mut dyn Observer,
    ) -> Result<(), crate::RunError> {
        let mut s = self.settings.clone();
        s.t_end = t;
        s.solver.output_dt = dt;
        Simulation::new(&self.model)
            .settings(s)
            .run_from(Backend::Ode, &self.full(y0), obs)
            .map(|_| ())
    }

    /// One period of the cycle `c` (found by [`super::analyse`]) sampled every `dt` from its
    /// start, its end left out (it is the start again): what cycle.csv holds. The flow is
    /// returned for its coordinates.
    pub fn period(
        model: &Model,
        settings: &Settings,
        c: &super::Cycle,
        dt: f64,
        obs: &mut dyn Observer,
    ) -> Result<ModelFlow, crate::RunError> {
        let period = c.orbit.period;
        let flow = ModelFlow::new(
            model.clone(),
            shooting_settings(model, settings),
            &c.start,
            2.0 * std::f64::consts::PI / period,
        );
        flow.observe(&flow.reduce(&c.start), period, dt, &mut Before(period, obs))?;
        Ok(flow)
    }

    /// Slip speed of contact `j` at the full state `y` (the model's [`Slip`] choice).
    pub fn slip(&self, j: usize, y: &[f64]) -> f64 {
        let c = &self.model.contacts[j];
        let o = BODY_DOF * c.body;
        let vx = match self.model.slip {
            Slip::Centre => y[o + 3],
            Slip::ContactPoint => {
                let (s, co) = y[o + 2].sin_cos();
                y[o + 3] - y[o + 5] * (s * c.point.x + co * c.point.y)
            }
        };
        self.model.disc_speed - vx
    }
}

impl Flow for ModelFlow {
    fn dim(&self) -> usize {
        2 * self.coords.len()
    }

    fn field(&mut self, y: &[f64]) -> Result<Vec<f64>, String> {
        let mut full = self.full(y);
        if self.model.friction.stick_slip().is_some()
            && self.model.bodies.len() <= super::hybrid::MAX_HYBRID_BODIES
        {
            // The field in the phase the driver would start in from this state.
            let h = super::hybrid::Hybrid::new(self, None);
            let mode = h.initial_mode(&mut full);
            let mut dy = vec![0.0; full.len()];
            h.rhs(&full, &mode, &mut dy);
            return Ok(self.reduce(&dy));
        }
        let sys = System::new(&self.model);
        let mut gaps = vec![None; self.model.contacts.len()];
        sys.contact_gaps(&full, &mut gaps);
        let engaged: Vec<bool> = gaps.iter().map(|g| g.is_none_or(|g| g < 0.0)).collect();
        let mut dy = vec![0.0; full.len()];
        sys.derivative(&full, &engaged, &mut dy);
        Ok(self.reduce(&dy))
    }

    fn flow(&mut self, y0: &[f64], t: f64) -> Result<Vec<f64>, String> {
        self.flows.set(self.flows.get() + 1);
        if self.deadline.is_some_and(|d| std::time::Instant::now() > d) {
            return Err("the wall-time budget ran out".into());
        }
        let mut last = Last(Vec::new());
        self.observe(y0, t, t, &mut last)
            .map_err(|e| e.to_string())?;
        Ok(self.reduce(&last.0))
    }

    fn flow_with_jacobian(
        &mut self,
        y0: &[f64],
        t: f64,
    ) -> Option<Result<(Vec<f64>, nalgebra::DMatrix<f64>), String>> {
        if !self.saltation {
            return None;
        }
        let h = super::hybrid::Hybrid::new(self, self.deadline);
        let r = h.monodromy(y0, t).map(|(tr, m)| {
            let segments = tr.events.len() as u64 + 1;
            (self.reduce(&tr.end), m, segments)
        });
        // One run for the trajectory, one variational run per segment.
        Some(r.map(|(end, m, segments)| {
            self.flows.set(self.flows.get() + 1 + segments);
            (end, m)
        }))
    }

    fn scale(&self) -> Vec<f64> {
        self.scale.clone()
    }
}

/// Forwards the samples before `t_stop` (one period, its end left out: it is the start).
struct Before<'a>(f64, &'a mut dyn Observer);

impl Observer for Before<'_> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        if t < self.0 {
            self.1.sample(t, state, forces)
        } else {
            Ok(())
        }
    }
}
