//! The engine backend: the model as a rapier2d-f64 rigid-body world, with the paper's
//! elements applied as force hooks.
//!
//! Each model body is a dynamic rigid body (exact mass and inertia from the model, no
//! collider, no gravity, never asleep; the prior model's particle has its rotation locked).
//! The ground is a fixed body holding the spring anchors; the disc is a kinematic
//! velocity-based body moving at V. Each disc face is a plain parry cuboid with its pose on
//! the disc body, its surface at the face level; it is not a rapier collider.
//!
//! Every step the force hook
//! - computes the support springs' Hooke force with [`crate::laws::spring_force`] from rapier's world
//!   points (`springs = "force"`), or leaves them to rapier `SpringJoint`s (`springs = "joint"`);
//! - finds each contact point's gap to the disc surface with a parry2d point projection on
//!   the face's shape at the disc body's pose, and turns it into normal and friction forces through a
//!   [`ContactLaw`] (by default [`crate::laws::CompliantContact`], the paper's law; any other law plugs in
//!   through [`EngineWorld::with_laws`]);
//! - resets the bodies' user forces (they persist in rapier) and applies the new resultant and
//!   moment about the centre (the same as `add_force_at_point` at each point, but without
//!   depending on rapier's cached world centre of mass).
//!
//! The world holds no collider, so rapier's broad and narrow phases have nothing to do and no
//! rapier contact impulse ever acts (`enable_rapier_contacts` adds colliders, for tests).
//!
//! Integration: in force mode one solver iteration per step, so the step is symplectic Euler
//! (kick with the start-of-step forces, then drift). With `half_step_start` the initial
//! velocity is set to `v0 - dt/2 a(x0)` (a from this hook), which makes the scheme
//! Stormer-Verlet (leapfrog): positions second order; the velocity reported at a sample is
//! then the synchronised one, `v + dt/2 a(x)` with `a` from the forces at the sample's pose
//! (the forces the next step uses anyway). Without it the stored (half-step) velocity is
//! reported and the scheme is first order. In joint mode the springs are integrated
//! implicitly by rapier (backward Euler at the substep, numerically damped);
//! `half_step_start` is ignored there (the joint forces are not available to the hook) and
//! the stored velocity is reported.
//!
//! Higher-order schemes (`engine.scheme`, force mode with the half-step start): each engine
//! step is a kick-drift splitting of several rapier steps (`engine::scheme`: Yoshida's
//! composition, Ruth's third order, McLachlan-Atela's fourth, Blanes-Moan's sixth). Their
//! drifts correct rapier's linearised turn (atan(w h) per rapier step, whose O(h^3) error per
//! drift would cap them at second order); Verlet keeps rapier's own turn (the same order as
//! its own error) and its output stays byte for byte what it was.
//!
//! The hard contact switch is applied as is at each step (no event location): the step that
//! straddles a switch uses the start-of-step contact state for the whole step. Since the
//! normal force k (L - l) is continuous at l = L (only its slope jumps), the local error of
//! that step is O(dt^2), not O(dt); measured on case 3 released from reference (contact
//! loss), the difference to the event-locating ODE still falls 4.3x per halving of dt.
//!
//! Speed-dependent friction uses the stored half-step velocity, a first-order error for a
//! friction law whose value depends on the speed (Stribeck); the paper's Coulomb law only
//! uses the sign of the sliding speed.
//!
//! The engine's own step code does not allocate. rapier 0.36 allocates two small blocks per
//! step through its public API (its staged solver builds a `StageSync` each step, and the
//! mutable body access needed to set user forces pushes onto a modified-bodies list that the
//! pipeline drops each step); a test with a counting allocator pins that count.

mod batch;
mod hook;
mod rayleigh;
mod scheme;
mod step;
mod stick;
pub use scheme::{Splitting, YOSHIDA4};
pub use stick::StickSwitch;

use crate::laws::{ContactKinematics, ContactLaw};
use crate::model::{Anchor, Model, Slip, BODY_DOF};
use crate::run::{Backend, Diverged, Observer, RunError, RunStats, Sampler};
use crate::settings::{EngineSettings, Scheme, Settings, SpringMode};
use rapier2d_f64::parry::query::PointQuery;
use rapier2d_f64::parry::shape::Cuboid;
use rapier2d_f64::prelude::*;
use std::sync::Arc;

/// Half-length of the disc face shapes along x, m (the disc body is moved back by half of this
/// whenever it has travelled that far, so the pads always stay over the face shapes).
pub const DISC_HALF_LENGTH: f64 = 1.0e4;
/// Half-thickness of the disc face shapes, m (a power of two, so that the face level is exact
/// for a face at y = 0).
pub const DISC_HALF_THICKNESS: f64 = 0.0625;

/// Run `model` from the state `y0` (6 per body) for `settings.t_end` seconds with the engine
/// settings, sampling every `settings.solver.output_dt` (a whole multiple of the engine step:
/// the engine samples at its own steps, no interpolation).
pub fn run(
    model: &Model,
    settings: &Settings,
    y0: &[f64],
    obs: &mut dyn Observer,
) -> Result<RunStats, RunError> {
    let engine = &settings.engine;
    let per_sample = steps_per_sample(engine.dt, settings.solver.output_dt)?;
    if y0.len() != model.state_len() {
        return Err(RunError::Settings(format!(
            "initial state of {} components for {} bodies (6 each)",
            y0.len(),
            model.bodies.len()
        )));
    }
    let mut w = EngineWorld::new(model, engine)?;
    w.start(y0)?;
    let mut batch = batch::Batch::new(BODY_DOF * model.bodies.len(), model.contacts.len());
    let mut sampler = Sampler::new(settings.t_end, settings.solver.output_dt);
    let started = std::time::Instant::now();
    while let Some(t) = sampler.next_time() {
        if t > 0.0 {
            for _ in 0..per_sample {
                if let Err(e) = w.step() {
                    // The samples before the failure first, as one at a time would have.
                    batch.flush(obs)?;
                    return Err(e);
                }
            }
        }
        batch.push(&w, t, obs)?;
        sampler.advance();
    }
    batch.flush(obs)?;
    Ok(RunStats {
        backend: Backend::Engine,
        steps: w.steps(),
        rejected: 0,
        rhs_evals: w.evaluations(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Engine steps per output sample: `output_dt / dt`, which must be a whole number.
pub fn steps_per_sample(dt: f64, output_dt: f64) -> Result<u64, RunError> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(RunError::Settings(format!(
            "engine.dt must be positive and finite (got {dt})"
        )));
    }
    let r = output_dt / dt;
    let n = r.round();
    if n < 1.0 || (r - n).abs() > 1e-9 * n {
        return Err(RunError::Settings(format!(
            "solver.output_dt = {output_dt:e} s is not a whole multiple of engine.dt = {dt:e} s \
             (ratio {r}): the engine backend samples at its own steps; choose an output step \
             that is a multiple of the engine step"
        )));
    }
    Ok(n as u64)
}

#[inline]
fn v2(p: nalgebra::Vector2<f64>) -> Vector {
    Vector::new(p.x, p.y)
}

/// A support spring realised by the force hook.
#[derive(Clone, Copy, Debug)]
struct HookSpring {
    body: usize,
    point: Vector,
    /// Anchor: ground point (world) or a point of another body.
    anchor_body: Option<usize>,
    anchor_point: Vector,
    k: f64,
    free_length: f64,
    /// Parallel dashpot, N s/m.
    c: f64,
}

/// A compliant contact realised by the force hook.
#[derive(Clone, Copy, Debug)]
struct HookContact {
    body: usize,
    point: Vector,
    /// Index into the disc faces.
    face: usize,
    /// +1: the face looks to +y.
    normal: f64,
}

/// The model as a rapier world plus its force hook. It is public so
/// that tests and tools can set a state, evaluate the hook and step by hand.
pub struct EngineWorld {
    world: PhysicsWorld,
    mode: SpringMode,
    splitting: Splitting,
    /// Correct rapier's linearised turn (atan(w h) per drift) in the higher-order schemes,
    /// whose order it would cap at two; `turn` holds each body's angular velocity over it.
    exact_turn: bool,
    turn: Vec<f64>,
    dt: f64,
    half_step: bool,
    ground: RigidBodyHandle,
    disc: RigidBodyHandle,
    bodies: Vec<RigidBodyHandle>,
    /// Each disc face as a parry shape and its pose relative to the disc body: the hook
    /// queries these directly, so no collider takes part in rapier's pipeline.
    disc_faces: Vec<(Pose, Cuboid)>,
    inv_mass: Vec<f64>,
    inv_inertia: Vec<f64>,
    locked: Vec<bool>,
    springs: Vec<HookSpring>,
    contacts: Vec<HookContact>,
    laws: Vec<Arc<dyn ContactLaw>>,
    slip: Slip,
    pretension: f64,
    /// Resultant force and moment about the centre on each body from the hook, at the current
    /// pose (valid when `fresh`).
    loads: Vec<[f64; 3]>,
    /// Normal force (N) and contact spring length (m) of each contact at the current pose.
    normal: Vec<f64>,
    length: Vec<f64>,
    fresh: bool,
    /// Unwrapped angle of each body (rapier keeps the angle in (-pi, pi]).
    theta: Vec<f64>,
    last_angle: Vec<f64>,
    steps: u64,
    evals: u64,
    /// For divergence messages.
    model: Model,
    /// Stick-slip friction's phases (`stick.rs`), when the model has that law.
    stick: Option<stick::Stick>,
    /// Rayleigh damping (`engine::rayleigh`), set by [`EngineWorld::start`].
    rayleigh: Option<rayleigh::Damping>,
}

impl EngineWorld {
    /// The world of `model`, each contact with its own law (`Contact::law`; the paper's law
    /// takes the model's friction).
    pub fn new(model: &Model, settings: &EngineSettings) -> Result<EngineWorld, RunError> {
        let laws = model
            .contacts
            .iter()
            .map(|c| c.law_with(model.friction))
            .collect();
        Self::with_laws(model, settings, laws)
    }

    /// The world of `model` with these contact laws instead, one per contact (in model order).
    pub fn with_laws(
        model: &Model,
        settings: &EngineSettings,
        laws: Vec<Arc<dyn ContactLaw>>,
    ) -> Result<EngineWorld, RunError> {
        if laws.len() != model.contacts.len() {
            return Err(RunError::Settings(format!(
                "{} contact laws for {} contacts",
                laws.len(),
                model.contacts.len()
            )));
        }
        if !(settings.dt > 0.0 && settings.dt.is_finite()) {
            return Err(RunError::Settings(format!(
                "engine.dt must be positive and finite (got {})",
                settings.dt
            )));
        }
        if settings.springs == SpringMode::Force && settings.substeps != 1 {
            return Err(RunError::Settings(format!(
                "engine.substeps = {} with springs = \"force\": hand-applied forces are held \
                 over the substeps, which is not symplectic and gains energy; substeps apply \
                 to springs = \"joint\" only (use 1 and a smaller engine.dt instead)",
                settings.substeps
            )));
        }
        if settings.scheme != Scheme::Verlet
            && !(settings.springs == SpringMode::Force && settings.half_step_start)
        {
            return Err(RunError::Settings(format!(
                "engine.scheme = \"{}\" splits each step into kicks and rapier drifts: it needs \
                 springs = \"force\" and half_step_start = true",
                settings.scheme.name()
            )));
        }
        let stick = stick::Stick::new(model, settings)?;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        let ip = &mut world.integration_parameters;
        ip.dt = settings.dt;
        ip.num_solver_iterations = match settings.springs {
            SpringMode::Force => 1,
            SpringMode::Joint => settings.substeps.max(1),
        };
        ip.max_ccd_substeps = 0;
        // No speed cap: a blow-up must show as a blow-up.
        ip.normalized_max_linear_velocity = Real::MAX;

        let ground = world.insert_body(RigidBodyBuilder::fixed());
        let disc = world.insert_body(
            RigidBodyBuilder::kinematic_velocity_based()
                .linvel(Vector::new(model.disc_speed, 0.0))
                .can_sleep(false),
        );
        // One shape per distinct disc face, its surface (top for normal +1) at the level.
        let mut faces: Vec<(f64, f64)> = Vec::new();
        let mut disc_faces = Vec::new();
        let mut contacts = Vec::new();
        for c in &model.contacts {
            let key = (c.face.level, c.face.normal);
            let face = match faces.iter().position(|f| *f == key) {
                Some(i) => i,
                None => {
                    let centre_y = c.face.level - c.face.normal.signum() * DISC_HALF_THICKNESS;
                    let shape = Cuboid::new(Vector::new(DISC_HALF_LENGTH, DISC_HALF_THICKNESS));
                    faces.push(key);
                    disc_faces.push((Pose::from_translation(Vector::new(0.0, centre_y)), shape));
                    faces.len() - 1
                }
            };
            contacts.push(HookContact {
                body: c.body,
                point: v2(c.point),
                face,
                normal: c.face.normal.signum(),
            });
        }

        let mut bodies = Vec::new();
        for b in &model.bodies {
            let mut rb = RigidBodyBuilder::dynamic()
                .pose(Pose::new(
                    Vector::new(b.reference[0], b.reference[1]),
                    b.reference[2],
                ))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, b.mass, b.inertia))
                .can_sleep(false);
            if b.locked_rotation {
                rb = rb.lock_rotations();
            }
            bodies.push(world.insert_body(rb));
        }

        let mut springs = Vec::new();
        for s in &model.springs {
            let (anchor_body, anchor_point) = match &s.anchor {
                Anchor::Ground(a) => (None, v2(*a)),
                Anchor::Body { body, point } => (Some(*body), v2(*point)),
            };
            match settings.springs {
                SpringMode::Force => springs.push(HookSpring {
                    body: s.body,
                    point: v2(s.point),
                    anchor_body,
                    anchor_point,
                    k: s.k,
                    free_length: s.free_length,
                    c: s.c,
                }),
                SpringMode::Joint => {
                    let holder = anchor_body.map_or(ground, |b| bodies[b]);
                    let joint = SpringJointBuilder::new(s.free_length, s.k, s.c)
                        .spring_model(MotorModel::ForceBased)
                        .local_anchor1(anchor_point)
                        .local_anchor2(v2(s.point))
                        .contacts_enabled(false);
                    world.insert_impulse_joint(holder, bodies[s.body], joint);
                }
            }
        }

        let nb = model.bodies.len();
        Ok(EngineWorld {
            world,
            mode: settings.springs,
            splitting: settings.scheme.splitting(),
            exact_turn: settings.scheme != Scheme::Verlet,
            turn: vec![0.0; nb],
            dt: settings.dt,
            half_step: settings.half_step_start && settings.springs == SpringMode::Force,
            ground,
            disc,
            bodies,
            disc_faces,
            inv_mass: model.bodies.iter().map(|b| 1.0 / b.mass).collect(),
            inv_inertia: model
                .bodies
                .iter()
                .map(|b| {
                    if b.locked_rotation {
                        0.0
                    } else {
                        1.0 / b.inertia
                    }
                })
                .collect(),
            locked: model.bodies.iter().map(|b| b.locked_rotation).collect(),
            springs,
            contacts,
            laws,
            slip: model.slip,
            pretension: model.pretension,
            loads: vec![[0.0; 3]; nb],
            normal: vec![0.0; model.contacts.len()],
            length: vec![0.0; model.contacts.len()],
            fresh: false,
            theta: model.bodies.iter().map(|b| b.reference[2]).collect(),
            last_angle: model
                .bodies
                .iter()
                .map(|b| Rotation::new(b.reference[2]).angle())
                .collect(),
            steps: 0,
            evals: 0,
            model: model.clone(),
            stick,
            rayleigh: None,
        })
    }

    /// Put every body at the state `y` (6 per body: x, y, theta, vx, vy, omega of the centre).
    /// The velocity is set as given (no half-step shift: see [`EngineWorld::start`]).
    pub fn set_state(&mut self, y: &[f64]) {
        for (b, &h) in self.bodies.iter().enumerate() {
            let o = BODY_DOF * b;
            let rb = &mut self.world.bodies[h];
            rb.set_position(Pose::new(Vector::new(y[o], y[o + 1]), y[o + 2]), true);
            rb.set_linvel(Vector::new(y[o + 3], y[o + 4]), true);
            if !self.locked[b] {
                rb.set_angvel(y[o + 5], true);
            }
            self.theta[b] = y[o + 2];
            self.last_angle[b] = rb.rotation().angle();
        }
        if let Some(s) = self.stick.as_mut() {
            s.reset();
        }
        self.fresh = false;
    }

    /// Start a run from `y0`: Rayleigh damping's matrix at `y0` (if any), set the state,
    /// evaluate the hook at x0 and, with the half-step start, shift the velocities to
    /// `v0 - dt/2 a(x0)`.
    pub fn start(&mut self, y0: &[f64]) -> Result<(), RunError> {
        self.rayleigh = rayleigh::Damping::of(&self.model, y0)?;
        self.set_state(y0);
        self.evaluate()?;
        if self.half_step {
            let hdt = self.half_kick();
            for (b, &h) in self.bodies.iter().enumerate() {
                let [fx, fy, m] = self.loads[b];
                let rb = &mut self.world.bodies[h];
                let v = rb.linvel();
                let im = self.inv_mass[b];
                rb.set_linvel(Vector::new(v.x - hdt * fx * im, v.y - hdt * fy * im), true);
                if !self.locked[b] {
                    let w = rb.angvel();
                    rb.set_angvel(w - hdt * m * self.inv_inertia[b], true);
                }
            }
        }
        Ok(())
    }

    fn diverged(&self, reason: Diverged) -> RunError {
        let mut y = vec![0.0; BODY_DOF * self.bodies.len()];
        self.raw_state(&mut y);
        RunError::diverged(&self.model, self.time(), reason, &y)
    }

    /// Engine time: steps times dt.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Force-hook evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evals
    }

    /// The state as rapier stores it (velocity: the last half-step velocity).
    pub fn raw_state(&self, out: &mut [f64]) {
        for (b, &h) in self.bodies.iter().enumerate() {
            let rb = &self.world.bodies[h];
            let o = BODY_DOF * b;
            let p = rb.translation();
            let v = rb.linvel();
            out[o] = p.x;
            out[o + 1] = p.y;
            out[o + 2] = self.theta[b];
            out[o + 3] = v.x;
            out[o + 4] = v.y;
            out[o + 5] = rb.angvel();
        }
    }

    /// The state reported at a sample: pose, and the synchronised velocity `v + dt/2 a(x)`
    /// with the half-step start (the stored velocity otherwise). Needs the hook evaluated at
    /// the current pose (true after [`EngineWorld::start`] and [`EngineWorld::step`]).
    pub fn state(&self, out: &mut [f64]) {
        self.raw_state(out);
        if self.half_step {
            debug_assert!(self.fresh);
            let hdt = self.half_kick();
            for b in 0..self.bodies.len() {
                let o = BODY_DOF * b;
                let [fx, fy, m] = self.loads[b];
                out[o + 3] += hdt * fx * self.inv_mass[b];
                out[o + 4] += hdt * fy * self.inv_mass[b];
                out[o + 5] += hdt * m * self.inv_inertia[b];
            }
        }
    }

    /// Normal force of each contact at the last evaluation, N.
    pub fn contact_forces(&self) -> &[f64] {
        &self.normal
    }

    /// Contact spring length of each contact at the last evaluation (from the parry query), m.
    pub fn contact_lengths(&self) -> &[f64] {
        &self.length
    }

    /// Normal forces divided by the pretension P0.
    pub fn normalised_contact_forces(&self, out: &mut [f64]) {
        for (o, n) in out.iter_mut().zip(&self.normal) {
            *o = n / self.pretension;
        }
    }

    /// Resultant force (x, y) and moment about the centre of the hook on each body, at the
    /// last evaluation.
    pub fn loads(&self) -> &[[f64; 3]] {
        &self.loads
    }

    /// Sum of the magnitudes of all rapier contact impulses of the last step (zero when rapier's
    /// own contacts are filtered off, as they are).
    pub fn rapier_contact_impulse(&self) -> f64 {
        self.world
            .narrow_phase
            .contact_pairs()
            .map(|p| p.total_impulse_magnitude())
            .sum()
    }

    /// Number of collider pairs with an active rapier contact.
    pub fn rapier_active_contacts(&self) -> usize {
        self.world
            .narrow_phase
            .contact_pairs()
            .filter(|p| p.has_any_active_contact())
            .count()
    }

    /// Let rapier's own collision detection and contact solver act between the bodies and the
    /// disc (wrong for the paper's model: for tests and measurements only): inserts a
    /// zero-density cuboid collider on each body (half-extents w, h) and on the disc for
    /// each face. Without this call the world holds no collider at all.
    #[doc(hidden)]
    pub fn enable_rapier_contacts(&mut self) {
        let w = &mut self.world;
        for (b, &h) in self.bodies.iter().enumerate() {
            let body = &self.model.bodies[b];
            let col = ColliderBuilder::cuboid(body.half_width, body.half_height).density(0.0);
            w.insert_collider(col, Some(h));
        }
        for (local, shape) in &self.disc_faces {
            let col = ColliderBuilder::cuboid(shape.half_extents.x, shape.half_extents.y)
                .position(*local)
                .density(0.0);
            w.insert_collider(col, Some(self.disc));
        }
    }

    /// How the support springs are realised.
    pub fn spring_mode(&self) -> SpringMode {
        self.mode
    }

    /// The underlying rapier world (read only).
    pub fn physics(&self) -> &PhysicsWorld {
        &self.world
    }
}
impl EngineWorld {
    /// One bare rapier step with whatever user forces are set (no hook): for measurements.
    #[doc(hidden)]
    pub fn step_rapier_only(&mut self) {
        self.world.step();
    }
}
