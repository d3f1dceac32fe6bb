//! The engine's force hook: at rapier's current poses (parry queries for the contact gaps)
//! and stored velocities, every support spring (force mode), contact spring, friction,
//! dashpot and Rayleigh force, through the element laws of `crate::laws`.

use super::*;

impl EngineWorld {
    /// Evaluate the force hook at the current pose and stored velocity: support springs (force
    /// mode) and contacts, into per-body loads and per-contact normal forces.
    pub fn evaluate(&mut self) -> Result<(), RunError> {
        for l in self.loads.iter_mut() {
            *l = [0.0; 3];
        }
        let bodies = &self.world.bodies;
        let centre = |b: usize| bodies[self.bodies[b]].translation();
        let pose = |b: usize| *bodies[self.bodies[b]].position();
        // Velocity of world point `p` of body `b` from rapier's stored (half-step) velocities.
        let point_velocity = |b: usize, p: Vector| {
            let rb = &bodies[self.bodies[b]];
            let (v, w, r) = (rb.linvel(), rb.angvel(), p - rb.translation());
            nalgebra::Vector2::new(v.x - w * r.y, v.y + w * r.x)
        };
        for s in &self.springs {
            let p = pose(s.body).transform_point(s.point);
            let (a, va) = match s.anchor_body {
                None => (
                    bodies[self.ground]
                        .position()
                        .transform_point(s.anchor_point),
                    nalgebra::Vector2::zeros(),
                ),
                Some(ab) => {
                    let a = pose(ab).transform_point(s.anchor_point);
                    (a, point_velocity(ab, a))
                }
            };
            let f = crate::laws::spring_damper_force(
                nalgebra::Vector2::new(p.x, p.y),
                nalgebra::Vector2::new(a.x, a.y),
                point_velocity(s.body, p) - va,
                s.k,
                s.c,
                s.free_length,
            );
            let f = Vector::new(f.x, f.y);
            let r = p - centre(s.body);
            let l = &mut self.loads[s.body];
            l[0] += f.x;
            l[1] += f.y;
            l[2] += r.perp_dot(f);
            if let Some(ab) = s.anchor_body {
                let ra = a - centre(ab);
                let l = &mut self.loads[ab];
                l[0] -= f.x;
                l[1] -= f.y;
                l[2] -= ra.perp_dot(f);
            }
        }
        let disc = &bodies[self.disc];
        let v_disc = disc.linvel();
        for (j, c) in self.contacts.iter().enumerate() {
            let rb = &bodies[self.bodies[c.body]];
            let p = rb.position().transform_point(c.point);
            let (local, shape) = &self.disc_faces[c.face];
            let proj = shape.project_point(&(disc.position() * local), p, false);
            let d = (p - proj.point).length();
            let l = if proj.is_inside { -d } else { d };
            let r = p - rb.translation();
            let v = rb.linvel();
            let vx = match self.slip {
                Slip::Centre => v.x,
                Slip::ContactPoint => v.x - rb.angvel() * r.y,
            };
            // The contact point's velocity along the face normal (the disc moves along x).
            let dl_dt = c.normal * (v.y + rb.angvel() * r.x);
            let kin = ContactKinematics {
                l,
                dl_dt,
                v_slip: v_disc.x - vx,
            };
            let (n, t) = self.laws[j].forces(&kin);
            let t = stick::own_friction(&mut self.stick, j, r.y, t);
            let f = Vector::new(t, c.normal * n);
            let ld = &mut self.loads[c.body];
            ld[0] += f.x;
            ld[1] += f.y;
            ld[2] += r.perp_dot(f);
            self.normal[j] = n;
            self.length[j] = l;
        }
        if let Some(d) = &self.rayleigh {
            d.add_force(bodies, &self.bodies, &mut self.loads);
        }
        // Last: a stuck body's holding friction balances every other force, damping included.
        self.apply_stick();
        self.evals += 1;
        self.fresh = true;
        let finite = self.loads.iter().flatten().all(|x| x.is_finite());
        if !finite {
            return Err(self.diverged(Diverged::NonFinite));
        }
        Ok(())
    }
}
