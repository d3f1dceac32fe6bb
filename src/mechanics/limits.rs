//! Step limits of the explicit schemes from the model's highest natural frequency, so that a
//! step that cannot be stable (hence cannot be accurate) is refused before a run starts.
//!
//! The frequency is the largest eigenfrequency of the linearised undamped system at a state:
//! `omega_max = sqrt(max |mu|)` over the eigenvalues `mu` of `M^-1 K`, with `K = -dQ/dq` the
//! tangent stiffness of the loads (support springs, contact springs engaged as they are at
//! that state, friction included), by central differences. With velocity terms (dashpots and
//! Rayleigh damping, `C = -dQ/dv` with friction off, also by central differences: a friction
//! law's jump at zero slip is not a rate; a custom law's normal dashpot counts) it
//! is the largest `|lambda|` of the first-order system `[[0, I], [-M^-1 K, -M^-1 C]]`
//! instead: a heavily damped element has a fast real rate of about `c / m` that limits an
//! explicit step as a stiff spring does (for C = 0 the two definitions agree).

use super::System;
use crate::model::{Model, BODY_DOF};
use nalgebra::DMatrix;

/// RK4's stability limit on the imaginary axis: `h omega <= 2 sqrt(2)`.
pub const RK4_LIMIT: f64 = 2.0 * std::f64::consts::SQRT_2;
/// Leapfrog's (Stormer-Verlet, symplectic Euler) stability limit: `h omega < 2`.
pub const LEAPFROG_LIMIT: f64 = 2.0;
/// Farthest reach `|h lambda|` of Dormand-Prince 5(4)'s stability region (about 3.3 on the
/// negative real axis, less along the imaginary axis), rounded up: no stable step of the
/// adaptive method is longer than `DOPRI5_REACH / |lambda|`, so `t_end |lambda| /
/// DOPRI5_REACH` is a lower bound on its steps (the bound of the up-front budget check).
pub const DOPRI5_REACH: f64 = 4.0;
/// The same for DOP853 (about 6 on the real axis), rounded up.
pub const DOP853_REACH: f64 = 7.0;

/// Fraction of a scheme's limit a step may use. The frequency is taken at the start state,
/// where every contact is engaged (the stiffest state: contact loss only removes stiffness);
/// during a run the tangent stiffness can still grow a little (a smooth switch's slope, a
/// stretched support spring's lateral stiffness), and a step near the limit is stable but
/// off by O(1) in phase. Half the limit (a quarter of the stiffness) leaves room for both.
pub const SAFETY: f64 = 0.5;

/// Largest natural angular frequency (rad/s) of `model` linearised at state `y` (6 per
/// body), hard contacts engaged where their gap is negative; `springs: false` leaves the
/// support springs out (the engine's joint mode integrates them implicitly).
pub fn highest_frequency(model: &Model, y: &[f64], springs: bool) -> f64 {
    let reduced;
    let m = if springs {
        model
    } else {
        reduced = Model {
            springs: Vec::new(),
            rayleigh: None, // velocity terms: see `damping` below
            ..model.clone()
        };
        &reduced
    };
    let sys = System::new(m);
    let coords = super::statics::free_coords(m);
    let n = coords.len();
    let engaged: Vec<bool> = sys.engaged(y);
    // Steps: a thousandth of the smallest length in play (contact compression, body size).
    let mut len = m.contact_compression();
    for b in &m.bodies {
        len = len.min(b.half_width.min(b.half_height));
    }
    let step = 1e-3 * len;
    let mut kmat = DMatrix::<f64>::zeros(n, n);
    let mut qp = vec![0.0; 3 * m.bodies.len()];
    let mut qm = qp.clone();
    for (j, &(b, k)) in coords.iter().enumerate() {
        let body = &m.bodies[b];
        let h = if k == 2 {
            step / body.half_width.hypot(body.half_height)
        } else {
            step
        };
        let idx = BODY_DOF * b + k;
        let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
        yp[idx] += h;
        ym[idx] -= h;
        let h2 = yp[idx] - ym[idx];
        sys.loads(&yp, &engaged, &mut qp);
        sys.loads(&ym, &engaged, &mut qm);
        for (i, &(bi, ki)) in coords.iter().enumerate() {
            let inertia = if ki == 2 {
                m.bodies[bi].inertia
            } else {
                m.bodies[bi].mass
            };
            // Row i of M^-1 K: -(dQ_i/dq_j) / m_i.
            kmat[(i, j)] = -(qp[3 * bi + ki] - qm[3 * bi + ki]) / h2 / inertia;
        }
    }
    // Velocity terms: C = -dQ/dv, row i of M^-1 C, friction off. They are the whole model's
    // (Rayleigh's K has the supports in it whether or not rapier holds them as joints), but
    // without the support dashpots where the joints take them (implicitly).
    let damping;
    let d = if springs {
        model
    } else {
        damping = Model {
            springs: model
                .springs
                .iter()
                .map(|s| crate::model::Spring {
                    c: 0.0,
                    ..s.clone()
                })
                .collect(),
            ..model.clone()
        };
        &damping
    };
    let sys = System::with_friction(d, d.friction.off());
    let mut cmat = DMatrix::<f64>::zeros(n, n);
    for (j, &(b, k)) in coords.iter().enumerate() {
        let idx = BODY_DOF * b + 3 + k;
        let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
        yp[idx] += VELOCITY_STEP;
        ym[idx] -= VELOCITY_STEP;
        let h2 = yp[idx] - ym[idx];
        sys.loads(&yp, &engaged, &mut qp);
        sys.loads(&ym, &engaged, &mut qm);
        for (i, &(bi, ki)) in coords.iter().enumerate() {
            let inertia = if ki == 2 {
                m.bodies[bi].inertia
            } else {
                m.bodies[bi].mass
            };
            cmat[(i, j)] = -(qp[3 * bi + ki] - qm[3 * bi + ki]) / h2 / inertia;
        }
    }
    if cmat.iter().all(|&c| c == 0.0) {
        return spectral_radius(kmat).sqrt();
    }
    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        for j in 0..n {
            a[(n + i, j)] = -kmat[(i, j)];
            a[(n + i, n + j)] = -cmat[(i, j)];
        }
    }
    spectral_radius(a)
}

/// Velocity step of the damping matrix's central differences, m/s (rad/s): dashpot forces
/// are linear in it, so the difference is exact up to rounding.
const VELOCITY_STEP: f64 = 1e-6;

/// Largest eigenvalue modulus of `a`, from a bounded real Schur decomposition; if that does
/// not converge, the infinity norm (an upper bound of it).
fn spectral_radius(a: DMatrix<f64>) -> f64 {
    let bound = a.row_iter().map(|r| r.abs().sum()).fold(0.0, f64::max);
    if !bound.is_finite() {
        return bound;
    }
    match a.try_schur(1e-14, 10_000) {
        Some(s) => s
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max),
        None => bound,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Anchor, Body, Initial, Slip, Spring, Start};
    use nalgebra::Vector2;

    /// A particle on two collinear springs k1, k2 along x: omega = sqrt((k1 + k2) / m) in x;
    /// along y the springs (unstretched) give no stiffness.
    #[test]
    fn particle_between_two_springs_has_the_closed_form_frequency() {
        let (k1, k2, mass) = (3.0e6, 1.0e6, 0.25);
        let spring = |name: &str, a: f64, k: f64| Spring {
            name: name.into(),
            body: 0,
            point: Vector2::zeros(),
            anchor: Anchor::Ground(Vector2::new(a, 0.0)),
            k,
            c: 0.0,
            free_length: a.abs(),
        };
        let model = Model {
            name: "oscillator".into(),
            bodies: vec![Body {
                name: "mass".into(),
                mass,
                inertia: 1.0,
                half_width: 0.01,
                half_height: 0.01,
                locked_rotation: true,
                reference: [0.0, 0.0, 0.0],
            }],
            springs: vec![spring("a", 0.1, k1), spring("b", -0.1, k2)],
            contacts: Vec::new(),
            disc_speed: 1.0,
            friction: crate::laws::Friction::Coulomb { mu: 0.0 },
            slip: Slip::Centre,
            pretension: 1.0,
            initial: Initial {
                start: Start::Reference,
                perturbation: [0.0; BODY_DOF],
            },
            rayleigh: None,
        };
        let w = highest_frequency(&model, &model.reference_state(), true);
        let exact = ((k1 + k2) / mass).sqrt();
        assert!((w / exact - 1.0).abs() < 1e-6, "{w} vs {exact}");
        assert_eq!(
            highest_frequency(&model, &model.reference_state(), false),
            0.0
        );
    }

    /// An overdamped particle (k = 1e4 N/m, c = 1e4 N s/m, m = 1 kg): its fast rate
    /// (c + sqrt(c^2 - 4 k m)) / 2m = 9999 1/s, not sqrt(k/m) = 100, limits the step.
    #[test]
    fn an_overdamped_particle_is_limited_by_its_dashpot_rate() {
        use crate::model::builder::{BodySpec, Corner, ModelBuilder, SpringSpec};
        let (k, c, m) = (1e4, 1e4, 1.0);
        let build = |c: f64| {
            ModelBuilder::new("overdamped")
                .pretension(1.0)
                .body(
                    BodySpec::new("mass", m, 0.01, 0.01)
                        .y(0.0)
                        .locked_rotation(),
                )
                .spring(
                    SpringSpec::new("k", "mass", Corner::Centre, k, 0.05)
                        .to_ground(0.0)
                        .damping(c),
                )
                .build()
                .unwrap()
        };
        let model = build(c);
        let w = highest_frequency(&model, &model.reference_state(), true);
        let exact = (c + (c * c - 4.0 * k * m).sqrt()) / (2.0 * m);
        assert!((w / exact - 1.0).abs() < 1e-6, "{w} vs {exact}");
        let undamped = build(0.0);
        let w0 = highest_frequency(&undamped, &undamped.reference_state(), true);
        assert!((w0 / (k / m).sqrt() - 1.0).abs() < 1e-6, "{w0}");
    }
}
