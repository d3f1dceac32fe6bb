//! Force laws of the model's elements, each in one place: both backends call these.
//!
//! A backend finds where the ends of an element are (its own kinematics); the law turns
//! that geometry into a force. Keeping the laws here is what lets the ODE and engine
//! backends be independent in kinematics and integration yet solve the same physics.

use crate::text::readable;
use nalgebra::Vector2;
use std::fmt;

/// Hooke force on the free end `p` of a spring anchored at `a` (paper eq. 2).
///
/// Kinematically exact: the force acts along the current spring axis, so its direction
/// turns as the body moves (the paper's kinematic nonlinearity).
#[inline(always)]
pub fn spring_force(p: Vector2<f64>, a: Vector2<f64>, k: f64, free_length: f64) -> Vector2<f64> {
    let d = p - a;
    let l = d.norm();
    d * (-k * (l - free_length) / l)
}

/// Kelvin-Voigt spring-dashpot force on the free end `p` of a spring anchored at `a`, with
/// `v` the velocity of `p` relative to `a`: `-(k (l - L) + c dl/dt) e`, `dl/dt = e . v`.
///
/// With `c = 0` or at rest (`v = 0`) the result is bit-for-bit [`spring_force`]: the
/// dashpot term `c (d . v) / l^2` is subtracted from Hooke's `-k (l - L) / l`.
#[inline(always)]
pub fn spring_damper_force(
    p: Vector2<f64>,
    a: Vector2<f64>,
    v: Vector2<f64>,
    k: f64,
    c: f64,
    free_length: f64,
) -> Vector2<f64> {
    let d = p - a;
    let ll = d.norm_squared();
    let l = ll.sqrt();
    d * (-k * (l - free_length) / l - c * d.dot(&v) / ll)
}

/// `tanh(x)`, with the saturated range answered without the libm call: for `|x| >= 22`,
/// `tanh(x)` is within 2e-19 of +-1, so a libm tanh within half an ulp (glibc's returns
/// `1 - tiny` there) gives exactly +-1.0, and so does this (unit test against the platform's
/// libm). A smooth contact switch deep in contact or far from the disc is always there; the
/// call (and the registers the compiler saves around it) is paid only in the switch's
/// transition layer.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    if x.abs() >= 22.0 {
        1.0_f64.copysign(x)
    } else {
        x.tanh()
    }
}

/// Elastic potential energy of a spring of length `l` (for energy checks).
#[inline]
pub fn spring_energy(l: f64, k: f64, free_length: f64) -> f64 {
    0.5 * k * (l - free_length) * (l - free_length)
}

/// How a contact spring lets go of the disc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Switch {
    /// Paper eq. 5: full spring force while compressed, nothing once extended.
    Hard,
    /// Paper eq. 6: `(1 - tanh(sigma (l - L))) / 2`, sigma in 1/m.
    Smooth { sigma: f64 },
}

/// A compliant contact spring of stiffness `k` and free length `free_length` (paper eqs. 2, 5, 6)
/// with a parallel dashpot `c` (N s/m; 0 for the paper's contact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSpring {
    pub k: f64,
    pub free_length: f64,
    pub switch: Switch,
    /// Dashpot coefficient, N s/m: `N = h(l - L) (k (L - l) - c dl/dt)`.
    pub c: f64,
}

impl ContactSpring {
    /// Normal force (N, pushing the pad off the disc) at spring length `l`, at rest
    /// (`dl/dt = 0`, e.g. for statics): the dashpot does not enter.
    #[inline(always)]
    pub fn normal_force(&self, l: f64) -> f64 {
        self.switched(l, self.k * (self.free_length - l))
    }

    /// Normal force at length `l` and rate `dl_dt`: `h(l - L) (k (L - l) - c dl/dt)`. With the
    /// smooth switch a fast-separating dashpot can make it briefly negative (a pull), as the
    /// smooth spring's tail already can.
    #[inline(always)]
    pub fn normal_force_at(&self, l: f64, dl_dt: f64) -> f64 {
        self.switched(l, self.k * (self.free_length - l) - self.c * dl_dt)
    }

    /// The switch (eq. 5 or 6) at length `l` applied to the spring-dashpot force `elastic`.
    #[inline(always)]
    fn switched(&self, l: f64, elastic: f64) -> f64 {
        match self.switch {
            Switch::Hard => {
                if l < self.free_length {
                    elastic
                } else {
                    0.0
                }
            }
            Switch::Smooth { sigma } => {
                elastic * 0.5 * (1.0 - tanh(sigma * (l - self.free_length)))
            }
        }
    }

    /// Normal force with the hard switch's state frozen (`engaged`), used by an integrator
    /// that locates contact changes as events and must not see the jump inside a step.
    /// For the smooth switch `engaged` is ignored. At rest: the dashpot does not enter.
    #[inline(always)]
    pub fn normal_force_frozen(&self, l: f64, engaged: bool) -> f64 {
        match self.switch {
            Switch::Hard => {
                if engaged {
                    self.k * (self.free_length - l)
                } else {
                    0.0
                }
            }
            Switch::Smooth { .. } => self.normal_force(l),
        }
    }

    /// [`ContactSpring::normal_force_frozen`] at rate `dl_dt` (the dashpot term included).
    #[inline(always)]
    pub fn normal_force_frozen_at(&self, l: f64, dl_dt: f64, engaged: bool) -> f64 {
        match self.switch {
            Switch::Hard => {
                if engaged {
                    self.k * (self.free_length - l) - self.c * dl_dt
                } else {
                    0.0
                }
            }
            Switch::Smooth { .. } => self.normal_force_at(l, dl_dt),
        }
    }

    /// Power dissipated by the dashpot (W, >= 0 where the switch is engaged) at rate `dl_dt`.
    #[inline]
    pub fn dashpot_power(&self, l: f64, dl_dt: f64) -> f64 {
        let h = match self.switch {
            Switch::Hard => f64::from(u8::from(l < self.free_length)),
            Switch::Smooth { sigma } => 0.5 * (1.0 - tanh(sigma * (l - self.free_length))),
        };
        h * self.c * dl_dt * dl_dt
    }

    /// Gap function whose sign change is a hard-switch contact event (`l - L`; < 0 engaged).
    #[inline]
    pub fn gap(&self, l: f64) -> f64 {
        l - self.free_length
    }

    /// Potential energy stored at length `l` (exact for the hard switch while compressed).
    #[inline]
    pub fn energy(&self, l: f64) -> f64 {
        if l < self.free_length {
            spring_energy(l, self.k, self.free_length)
        } else {
            0.0
        }
    }
}

/// Friction coefficient as a function of the sliding speed (paper eq. 3 and extensions).
///
/// The friction force on the pad is `mu(v_rel) * N` along +x, with `v_rel = V - v_x` the
/// disc's speed relative to the pad's sliding point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Friction {
    /// Paper eq. 3: `mu sign(v_rel)` (sign(0) = 0).
    Coulomb { mu: f64 },
    /// Stribeck curve: `sign(v) (mu_k + (mu_s - mu_k) exp(-|v| / v_s))`.
    Stribeck {
        mu_static: f64,
        mu_kinetic: f64,
        v_stribeck: f64,
    },
    /// Coulomb friction smoothed near zero slip, `mu tanh(v / v_reg)`: a pad that reaches
    /// the disc speed then sticks (approximately) instead of chattering on sign(0).
    Regularised { mu: f64, v_reg: f64 },
    /// Stick-slip: `mu_k sign(v)` while slipping; at zero slip the body sticks while the
    /// friction needed to hold it is within `mu_s N` ([`holds`], [`stick_share`]). The
    /// backends carry the stick phase as a state (`mechanics::stick`, `engine::stick`).
    StickSlip { mu_static: f64, mu_kinetic: f64 },
}

impl Friction {
    /// Signed friction coefficient at sliding speed `v_rel`.
    #[inline(always)]
    pub fn mu(&self, v_rel: f64) -> f64 {
        let s = if v_rel > 0.0 {
            1.0
        } else if v_rel < 0.0 {
            -1.0
        } else {
            0.0
        };
        match *self {
            Friction::Coulomb { mu } => mu * s,
            Friction::Stribeck {
                mu_static,
                mu_kinetic,
                v_stribeck,
            } => s * (mu_kinetic + (mu_static - mu_kinetic) * (-v_rel.abs() / v_stribeck).exp()),
            Friction::Regularised { mu, v_reg } => mu * tanh(v_rel / v_reg),
            Friction::StickSlip { mu_kinetic, .. } => mu_kinetic * s,
        }
    }

    /// `(mu_static, mu_kinetic)` of the stick-slip law, `None` for the other laws.
    #[inline]
    pub fn stick_slip(&self) -> Option<(f64, f64)> {
        match *self {
            Friction::StickSlip {
                mu_static,
                mu_kinetic,
            } => Some((mu_static, mu_kinetic)),
            _ => None,
        }
    }

    /// The same law with friction switched off (for the frictionless equilibrium).
    pub fn off(&self) -> Friction {
        Friction::Coulomb { mu: 0.0 }
    }

    /// Whether this law has no friction at all (mu = 0 Coulomb, e.g. from [`Friction::off`]).
    pub fn is_off(&self) -> bool {
        *self == Friction::Coulomb { mu: 0.0 }
    }

    /// Friction coefficient magnitude at large sliding speed (for reports).
    pub fn nominal_mu(&self) -> f64 {
        match *self {
            Friction::Coulomb { mu } => mu,
            Friction::Stribeck { mu_kinetic, .. } => mu_kinetic,
            Friction::Regularised { mu, .. } => mu,
            Friction::StickSlip { mu_kinetic, .. } => mu_kinetic,
        }
    }
}

/// The stick test of the stick-slip law: a body at zero slip stays stuck while the friction
/// `needed` to hold it (N, along +x) is within `mu_s` times its total normal force `normal`.
#[inline]
pub fn holds(needed: f64, normal: f64, mu_static: f64) -> bool {
    needed.abs() <= mu_static * normal
}

/// One contact's share of the holding friction `needed` of a stuck body: in proportion to its
/// normal force `n` among the body's total `normal` (none when the body carries no load).
#[inline]
pub fn stick_share(needed: f64, n: f64, normal: f64) -> f64 {
    if normal > 0.0 {
        needed * (n / normal)
    } else {
        0.0
    }
}

/// What a contact law sees of its contact: the contact spring's length `l` (m) and rate
/// `dl_dt` (m/s, the contact point's velocity along the face normal), and the slip speed
/// `v_slip = V - v_x` (m/s) of the disc relative to the pad's sliding point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactKinematics {
    pub l: f64,
    pub dl_dt: f64,
    pub v_slip: f64,
}

/// A contact law: normal and tangential force at one contact from its [`ContactKinematics`].
///
/// Every consumer evaluates contacts through this interface (the ODE's load assembly, the
/// statics, the stability analysis and the engine's force hook), so a custom law (a
/// stiffening contact, a rate-dependent friction, a dashpot) keeps the backends in agreement.
/// A law with a jump in its forces (the hard switch) reports a [`ContactLaw::gap`]; the ODE
/// then locates its sign changes as events and evaluates [`ContactLaw::forces_frozen`] on
/// the side it was on at the start of the step.
pub trait ContactLaw: Send + Sync + fmt::Debug {
    /// `(normal, tangential)` force on the pad: normal along the face normal (pushing the pad
    /// off the disc when positive), tangential along +x.
    fn forces(&self, k: &ContactKinematics) -> (f64, f64);

    /// Event function of a jump in the forces (`< 0` engaged), or `None` for a law without one.
    fn gap(&self, _l: f64) -> Option<f64> {
        None
    }

    /// Forces with a jump frozen at `engaged` (see [`ContactLaw::gap`]); by default [`ContactLaw::forces`].
    fn forces_frozen(&self, k: &ContactKinematics, _engaged: bool) -> (f64, f64) {
        self.forces(k)
    }
}

/// The paper's contact: compliant spring (eq. 5/6) plus the friction law (eq. 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompliantContact {
    pub spring: ContactSpring,
    pub friction: Friction,
}

impl ContactLaw for CompliantContact {
    #[inline]
    fn forces(&self, k: &ContactKinematics) -> (f64, f64) {
        let n = self.spring.normal_force_at(k.l, k.dl_dt);
        (n, self.friction.mu(k.v_slip) * n)
    }

    #[inline]
    fn gap(&self, l: f64) -> Option<f64> {
        (self.spring.switch == Switch::Hard).then(|| self.spring.gap(l))
    }

    #[inline]
    fn forces_frozen(&self, k: &ContactKinematics, engaged: bool) -> (f64, f64) {
        let n = self.spring.normal_force_frozen_at(k.l, k.dl_dt, engaged);
        (n, self.friction.mu(k.v_slip) * n)
    }
}

impl fmt::Display for Switch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Switch::Hard => f.write_str("hard"),
            Switch::Smooth { sigma } => write!(f, "smooth (sigma = {} 1/m)", readable(*sigma)),
        }
    }
}

impl fmt::Display for Friction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Friction::Coulomb { mu } => write!(f, "Coulomb, mu = {}", readable(mu)),
            Friction::Stribeck {
                mu_static,
                mu_kinetic,
                v_stribeck,
            } => write!(
                f,
                "Stribeck, mu_static = {}, mu_kinetic = {}, v_stribeck = {} m/s",
                readable(mu_static),
                readable(mu_kinetic),
                readable(v_stribeck)
            ),
            Friction::Regularised { mu, v_reg } => write!(
                f,
                "regularised Coulomb, mu = {}, v_regularise = {} m/s",
                readable(mu),
                readable(v_reg)
            ),
            Friction::StickSlip {
                mu_static,
                mu_kinetic,
            } => write!(
                f,
                "stick-slip, mu_static = {}, mu_kinetic = {}",
                readable(mu_static),
                readable(mu_kinetic)
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_saturated_tanh_is_the_libm_tanh_bit_for_bit() {
        let mut xs = vec![
            0.0, -0.0, 1e-300, 0.5, 18.0, 19.5, 21.999_999, 22.0, 22.5, 100.0,
        ];
        xs.extend([1e300, f64::MAX, f64::INFINITY, f64::NAN]);
        for x in xs.clone().into_iter().chain(xs.into_iter().map(|x| -x)) {
            assert_eq!(tanh(x).to_bits(), x.tanh().to_bits(), "tanh({x})");
        }
        // The guard answers exactly where the call would have saturated too.
        assert_eq!(22.0_f64.tanh(), 1.0);
        assert_ne!(1.0_f64.tanh(), 1.0);
    }

    #[test]
    fn spring_force_points_back_to_free_length() {
        let f = spring_force(Vector2::new(0.0, 2.0), Vector2::zeros(), 10.0, 1.0);
        assert_eq!(f, Vector2::new(0.0, -10.0));
        let f = spring_force(Vector2::new(3.0, 4.0), Vector2::zeros(), 2.0, 5.0);
        assert!(f.norm() < 1e-15);
    }

    #[test]
    fn switches_agree_away_from_the_free_length() {
        let hard = ContactSpring {
            k: 1e7,
            free_length: 5e-3,
            switch: Switch::Hard,
            c: 0.0,
        };
        let smooth = ContactSpring {
            switch: Switch::Smooth { sigma: 1e6 },
            ..hard
        };
        let l = 5e-3 - 1e-4;
        assert!((hard.normal_force(l) - 1e7 * 1e-4).abs() < 1e-9);
        assert!(
            (smooth.normal_force(l) - hard.normal_force(l)).abs() < 1e-9 * hard.normal_force(l)
        );
        assert_eq!(hard.normal_force(5e-3 + 1e-6), 0.0);
        assert!((hard.normal_force_frozen(5e-3 + 1e-6, true) + 10.0).abs() < 1e-9);
    }

    #[test]
    fn dashpots_oppose_the_rate_and_vanish_at_zero_c() {
        let (p, a) = (Vector2::new(0.3, 0.4), Vector2::zeros());
        let v = Vector2::new(3.0, 4.0); // dl/dt = 5 along e = (0.6, 0.8)
        let f0 = spring_force(p, a, 10.0, 0.4);
        assert_eq!(spring_damper_force(p, a, v, 10.0, 0.0, 0.4), f0);
        let f = spring_damper_force(p, a, v, 10.0, 2.0, 0.4);
        assert!((f - f0 - Vector2::new(-6.0, -8.0)).norm() < 1e-12);
        let s = ContactSpring {
            k: 1e7,
            free_length: 5e-3,
            switch: Switch::Hard,
            c: 40.0,
        };
        let l = 5e-3 - 1e-4;
        assert!((s.normal_force_at(l, 0.5) - (1e3 - 20.0)).abs() < 1e-9);
        assert_eq!(s.normal_force_at(5e-3 + 1e-6, -1.0), 0.0);
        assert!((s.dashpot_power(l, 0.5) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn coulomb_sign() {
        let f = Friction::Coulomb { mu: 0.4 };
        assert_eq!(f.mu(3.0), 0.4);
        assert_eq!(f.mu(-3.0), -0.4);
        assert_eq!(f.mu(0.0), 0.0);
    }

    #[test]
    fn stick_slip_slides_kinetic_and_holds_up_to_static() {
        let f = Friction::StickSlip {
            mu_static: 0.6,
            mu_kinetic: 0.4,
        };
        assert_eq!(f.mu(2.0), 0.4);
        assert_eq!(f.mu(-1e-9), -0.4);
        assert_eq!(f.stick_slip(), Some((0.6, 0.4)));
        assert_eq!(Friction::Coulomb { mu: 0.4 }.stick_slip(), None);
        assert!(holds(-59.9, 100.0, 0.6) && holds(60.0, 100.0, 0.6));
        assert!(!holds(60.1, 100.0, 0.6) && !holds(1e-9, 0.0, 0.6));
        // Shares follow the normal forces and add up to the holding force.
        let (a, b) = (
            stick_share(30.0, 250.0, 1000.0),
            stick_share(30.0, 750.0, 1000.0),
        );
        assert!((a - 7.5).abs() < 1e-12 && (b - 22.5).abs() < 1e-12);
        assert_eq!(stick_share(30.0, 0.0, 0.0), 0.0);
    }
}
