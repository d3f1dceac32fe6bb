//! Friction laws: the coefficient as a function of the slip speed (Coulomb, Stribeck,
//! regularised, stick-slip), over a [`Scalar`] like every law, and the stick test.

use super::*;

/// Friction coefficient as a function of the sliding speed (paper eq. 3 and extensions).
///
/// The friction force on the pad is `mu(v_rel) * N` along +x, with `v_rel = V - v_x` the
/// disc's speed relative to the pad's sliding point. The numbers are f64 in a model; a
/// `Friction<D>` over a dual [`Scalar`] (from [`Friction::map`]) differentiates with respect
/// to them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Friction<T = f64> {
    /// Paper eq. 3: `mu sign(v_rel)` (sign(0) = 0).
    Coulomb { mu: T },
    /// Stribeck curve: `sign(v) (mu_k + (mu_s - mu_k) exp(-|v| / v_s))`.
    Stribeck {
        mu_static: T,
        mu_kinetic: T,
        v_stribeck: T,
    },
    /// Coulomb friction smoothed near zero slip, `mu tanh(v / v_reg)`: a pad that reaches
    /// the disc speed then sticks (approximately) instead of chattering on sign(0).
    Regularised { mu: T, v_reg: T },
    /// Stick-slip: `mu_k sign(v)` while slipping; at zero slip the body sticks while the
    /// friction needed to hold it is within `mu_s N` ([`holds`], [`stick_share`]). The
    /// backends carry the stick phase as a state (`mechanics::stick`, `engine::stick`).
    StickSlip { mu_static: T, mu_kinetic: T },
}

/// Which number of a friction law (for [`Friction::map`] and parameter derivatives).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrictionNumber {
    /// `mu` of the Coulomb and regularised laws.
    Mu,
    MuStatic,
    MuKinetic,
    VStribeck,
    VReg,
}

impl<D: Scalar> Friction<D> {
    /// Signed friction coefficient at sliding speed `v_rel`: the one implementation of every
    /// friction law. Coulomb's sign (and Stribeck's |v|) is taken on the real part: at a
    /// nonzero slip its derivative is exact (zero for Coulomb), at zero slip undefined.
    #[inline(always)]
    pub fn mu_of(&self, v_rel: D) -> D {
        let s = sign_re(v_rel);
        match *self {
            Friction::Coulomb { mu } => coulomb(mu, v_rel),
            Friction::Stribeck {
                mu_static,
                mu_kinetic,
                v_stribeck,
            } => (mu_kinetic + (mu_static - mu_kinetic) * (-v_rel.abs() / v_stribeck).exp()) * s,
            Friction::Regularised { mu, v_reg } => mu * tanh_of(v_rel / v_reg),
            Friction::StickSlip { mu_kinetic, .. } => mu_kinetic * s,
        }
    }

    /// Whether `mu(v)` has a jump or a kink at zero slip (Coulomb, Stribeck, stick-slip): its
    /// derivative there is undefined. The regularised law is smooth through zero.
    pub fn kinked_at_zero(&self) -> bool {
        !matches!(self, Friction::Regularised { .. })
    }
}

impl<T: Copy> Friction<T> {
    /// The same law with each number `x` replaced by `f(which, x)` (e.g. lifted to a dual
    /// number, one of them seeded).
    pub fn map<U>(&self, mut f: impl FnMut(FrictionNumber, T) -> U) -> Friction<U> {
        use FrictionNumber as N;
        match *self {
            Friction::Coulomb { mu } => Friction::Coulomb { mu: f(N::Mu, mu) },
            Friction::Stribeck {
                mu_static,
                mu_kinetic,
                v_stribeck,
            } => Friction::Stribeck {
                mu_static: f(N::MuStatic, mu_static),
                mu_kinetic: f(N::MuKinetic, mu_kinetic),
                v_stribeck: f(N::VStribeck, v_stribeck),
            },
            Friction::Regularised { mu, v_reg } => Friction::Regularised {
                mu: f(N::Mu, mu),
                v_reg: f(N::VReg, v_reg),
            },
            Friction::StickSlip {
                mu_static,
                mu_kinetic,
            } => Friction::StickSlip {
                mu_static: f(N::MuStatic, mu_static),
                mu_kinetic: f(N::MuKinetic, mu_kinetic),
            },
        }
    }
}

impl Friction {
    /// Signed friction coefficient at sliding speed `v_rel`.
    #[inline(always)]
    pub fn mu(&self, v_rel: f64) -> f64 {
        self.mu_of(v_rel)
    }

    /// `(mu, dmu/dv)` at sliding speed `v_rel`, exact (one dual evaluation of [`Friction::mu`]):
    /// the friction slope that makes negative damping. `None` at zero slip for a law with a
    /// jump or kink there.
    pub fn slope(&self, v_rel: f64) -> Option<(f64, f64)> {
        if v_rel == 0.0 && self.kinked_at_zero() {
            return None;
        }
        let law = self.map(|_, x| num_dual::Dual64::from(x));
        let m = law.mu_of(num_dual::Dual64::new(v_rel, 1.0));
        Some((m.re, m.eps))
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
