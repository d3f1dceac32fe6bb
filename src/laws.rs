//! Force laws of the model's elements, each in one place: both backends call these.
//!
//! A backend finds where the ends of an element are (its own kinematics); the law turns
//! that geometry into a force. Keeping the laws here is what lets the ODE and engine
//! backends be independent in kinematics and integration yet solve the same physics.
//!
//! Each law is written once over a [`Scalar`]: f64 for the simulations (the same bits as
//! the f64-only code it replaced), or a dual number (`num_dual`) for exact derivatives of
//! the right-hand side (`mechanics::System::jacobian`). Jumps (the hard switch, Coulomb's
//! sign) are decided on the real part: a derivative is the one-sided one of the side taken.

mod friction;

pub use friction::{holds, stick_share, Friction, FrictionNumber};

use crate::text::readable;
use nalgebra::Vector2;
use num_dual::DualNum;
use std::fmt;

/// A number the laws are written over: f64, or a (hyper-)dual number over f64 for exact
/// first, second and third derivatives (`num_dual::Dual64`, `HyperDual64`, `HyperHyperDual64`).
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Hooke force (x, y) on the free end of a spring whose axis (end minus anchor) is `d`:
/// [`spring_force`] over any [`Scalar`].
#[inline(always)]
pub fn spring_force_of<D: Scalar>(d: [D; 2], k: D, free_length: D) -> [D; 2] {
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let s = -k * (l - free_length) / l;
    [d[0] * s, d[1] * s]
}

/// Kelvin-Voigt force (x, y) for axis `d` and relative velocity `v`: [`spring_damper_force`]
/// over any [`Scalar`].
#[inline(always)]
pub fn spring_damper_force_of<D: Scalar>(
    d: [D; 2],
    v: [D; 2],
    k: D,
    c: D,
    free_length: D,
) -> [D; 2] {
    let ll = d[0] * d[0] + d[1] * d[1];
    let l = ll.sqrt();
    let s = -k * (l - free_length) / l - c * (d[0] * v[0] + d[1] * v[1]) / ll;
    [d[0] * s, d[1] * s]
}

/// Hooke force on the free end `p` of a spring anchored at `a` (paper eq. 2).
///
/// Kinematically exact: the force acts along the current spring axis, so its direction
/// turns as the body moves (the paper's kinematic nonlinearity).
#[inline(always)]
pub fn spring_force(p: Vector2<f64>, a: Vector2<f64>, k: f64, free_length: f64) -> Vector2<f64> {
    let d = p - a;
    let [x, y] = spring_force_of([d.x, d.y], k, free_length);
    Vector2::new(x, y)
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
    let [x, y] = spring_damper_force_of([d.x, d.y], [v.x, v.y], k, c, free_length);
    Vector2::new(x, y)
}

/// `tanh(x)`, with the saturated range answered without the libm call: for `|x| >= 22`,
/// `tanh(x)` is within 2e-19 of +-1, so a libm tanh within half an ulp (glibc's returns
/// `1 - tiny` there) gives exactly +-1.0, and so does this (unit test against the platform's
/// libm). A smooth contact switch deep in contact or far from the disc is always there; the
/// call (and the registers the compiler saves around it) is paid only in the switch's
/// transition layer.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    tanh_of(x)
}

/// [`tanh`] over any [`Scalar`]: the saturated shortcut only for f64 (a dual number keeps
/// its derivative `1 - tanh^2`, however small).
#[inline(always)]
pub fn tanh_of<D: Scalar>(x: D) -> D {
    if D::NDERIV == 0 && x.re().abs() >= 22.0 {
        D::from(1.0_f64.copysign(x.re()))
    } else {
        x.tanh()
    }
}

/// The sign of the real part of `x` (0 at 0): how the laws decide Coulomb's jump.
#[inline(always)]
fn sign_re<D: Scalar>(x: D) -> f64 {
    let r = x.re();
    // Branch-free (a friction law takes it on every RHS call): 1, -1, or 0 at 0 and NaN.
    f64::from(u8::from(r > 0.0)) - f64::from(u8::from(r < 0.0))
}

/// Coulomb's friction coefficient `mu sign(v_rel)` (paper eq. 3): [`Friction::mu_of`]'s
/// Coulomb law, on its own for a right-hand side that has decided its law once.
#[inline(always)]
pub fn coulomb<D: Scalar>(mu: D, v_rel: D) -> D {
    mu * sign_re(v_rel)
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

/// A contact spring's numbers over a [`Scalar`] (to differentiate with respect to them): the
/// one implementation of the contact's normal law, which [`ContactSpring`] evaluates at f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactNumbers<D> {
    pub k: D,
    pub c: D,
    pub free_length: D,
    /// `sigma` of the smooth switch (1/m), `None` for the hard switch.
    pub sigma: Option<D>,
}

impl<D: Scalar> ContactNumbers<D> {
    /// Normal force at length `l` without the dashpot (at rest, or a model without one),
    /// a hard switch frozen at `engaged`.
    #[inline(always)]
    pub fn normal_frozen(&self, l: D, engaged: bool) -> D {
        self.frozen(l, self.k * (self.free_length - l), engaged)
    }

    /// Normal force at length `l` and rate `dl_dt`, a hard switch frozen at `engaged`.
    #[inline(always)]
    pub fn normal_frozen_at(&self, l: D, dl_dt: D, engaged: bool) -> D {
        self.frozen(l, self.k * (self.free_length - l) - self.c * dl_dt, engaged)
    }

    /// [`ContactNumbers::normal_frozen`] of a smooth switch of factor `sigma` (this one's),
    /// for a right-hand side that has decided the switch once: no match on it per call.
    #[inline(always)]
    pub fn normal_smooth(&self, l: D, sigma: D) -> D {
        self.smooth(l, self.k * (self.free_length - l), sigma)
    }

    /// [`ContactNumbers::normal_frozen_at`] of a smooth switch of factor `sigma` (this one's).
    #[inline(always)]
    pub fn normal_smooth_at(&self, l: D, dl_dt: D, sigma: D) -> D {
        self.smooth(l, self.k * (self.free_length - l) - self.c * dl_dt, sigma)
    }

    #[inline(always)]
    fn frozen(&self, l: D, elastic: D, engaged: bool) -> D {
        match self.sigma {
            None => {
                if engaged {
                    elastic
                } else {
                    D::from(0.0)
                }
            }
            Some(sigma) => self.smooth(l, elastic, sigma),
        }
    }

    /// The switch at length `l` decided by the length itself (not frozen).
    #[inline(always)]
    fn switched(&self, l: D, elastic: D) -> D {
        match self.sigma {
            None => {
                if l.re() < self.free_length.re() {
                    elastic
                } else {
                    D::from(0.0)
                }
            }
            Some(sigma) => self.smooth(l, elastic, sigma),
        }
    }

    #[inline(always)]
    fn smooth(&self, l: D, elastic: D, sigma: D) -> D {
        elastic * 0.5 * (D::from(1.0) - tanh_of(sigma * (l - self.free_length)))
    }
}

impl ContactSpring {
    /// This spring's numbers at f64 (see [`ContactNumbers`]).
    #[inline(always)]
    pub fn numbers(&self) -> ContactNumbers<f64> {
        ContactNumbers {
            k: self.k,
            c: self.c,
            free_length: self.free_length,
            sigma: match self.switch {
                Switch::Hard => None,
                Switch::Smooth { sigma } => Some(sigma),
            },
        }
    }

    /// Normal force (N, pushing the pad off the disc) at spring length `l`, at rest
    /// (`dl/dt = 0`, e.g. for statics): the dashpot does not enter.
    #[inline(always)]
    pub fn normal_force(&self, l: f64) -> f64 {
        let n = self.numbers();
        n.switched(l, n.k * (n.free_length - l))
    }

    /// Normal force at length `l` and rate `dl_dt`: `h(l - L) (k (L - l) - c dl/dt)`. With the
    /// smooth switch a fast-separating dashpot can make it briefly negative (a pull), as the
    /// smooth spring's tail already can.
    #[inline(always)]
    pub fn normal_force_at(&self, l: f64, dl_dt: f64) -> f64 {
        let n = self.numbers();
        n.switched(l, n.k * (n.free_length - l) - n.c * dl_dt)
    }

    /// Normal force with the hard switch's state frozen (`engaged`), used by an integrator
    /// that locates contact changes as events and must not see the jump inside a step.
    /// For the smooth switch `engaged` is ignored. At rest: the dashpot does not enter.
    #[inline(always)]
    pub fn normal_force_frozen(&self, l: f64, engaged: bool) -> f64 {
        self.numbers().normal_frozen(l, engaged)
    }

    /// [`ContactSpring::normal_force_frozen`] at rate `dl_dt` (the dashpot term included).
    #[inline(always)]
    pub fn normal_force_frozen_at(&self, l: f64, dl_dt: f64, engaged: bool) -> f64 {
        self.numbers().normal_frozen_at(l, dl_dt, engaged)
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

    /// Exact partial derivatives of [`ContactLaw::forces_frozen`]: rows (normal, tangential),
    /// columns (l, dl_dt, v_slip). `None` (the default) when the law cannot give them: the
    /// mechanics then uses [`richardson_partials`] and reports the Jacobian as not exact.
    fn partials(&self, _k: &ContactKinematics, _engaged: bool) -> Option<[[f64; 3]; 2]> {
        None
    }
}

/// Steps of [`richardson_partials`] in (l, dl_dt, v_slip): 10 nm, 1 um/s, 1 um/s. The
/// smooth switch varies over 1/sigma = 1 um; rounding then costs ~1e-12 relative.
pub const PARTIAL_STEPS: [f64; 3] = [1e-8, 1e-6, 1e-6];

/// Partial derivatives of a law's frozen forces (as [`ContactLaw::partials`]) by
/// Richardson-extrapolated central differences (steps h and h/2, O(h^4)), with an error
/// estimate per entry: the difference between the extrapolated and the h/2 value (the
/// truncation) plus the h/2 difference's rounding (4 eps max|f| / (h/2)).
pub fn richardson_partials(
    law: &dyn ContactLaw,
    k: &ContactKinematics,
    engaged: bool,
) -> ([[f64; 3]; 2], [[f64; 3]; 2]) {
    let mut d = [[0.0; 3]; 2];
    let mut err = [[0.0; 3]; 2];
    for (i, h) in PARTIAL_STEPS.iter().enumerate() {
        let central = |h: f64| {
            let (mut p, mut m) = (*k, *k);
            let at = |kin: &mut ContactKinematics, dx: f64| match i {
                0 => kin.l += dx,
                1 => kin.dl_dt += dx,
                _ => kin.v_slip += dx,
            };
            at(&mut p, h);
            at(&mut m, -h);
            let (fp, fm) = (law.forces_frozen(&p, engaged), law.forces_frozen(&m, engaged));
            let big = [fp.0.abs().max(fm.0.abs()), fp.1.abs().max(fm.1.abs())];
            (
                [(fp.0 - fm.0) / (2.0 * h), (fp.1 - fm.1) / (2.0 * h)],
                big,
            )
        };
        let ((a, _), (b, big)) = (central(*h), central(0.5 * h));
        for r in 0..2 {
            let x = (4.0 * b[r] - a[r]) / 3.0;
            d[r][i] = x;
            // Truncation (extrapolated against h/2) plus the rounding of the h/2 difference.
            err[r][i] = (x - b[r]).abs() + 4.0 * f64::EPSILON * big[r] / (0.5 * h);
        }
    }
    (d, err)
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
