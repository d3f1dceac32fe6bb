//! The engine's time-stepping schemes as kick-drift splittings built from rapier steps:
//! kick b1 dt, drift a1 dt, kick b2 dt, ..., drift a_s dt, then a closing kick. A drift is one
//! rapier step, a kick the hook's force held over it, so a step costs s rapier steps and s
//! force evaluations. In the symmetric splittings (Verlet, Yoshida, Blanes-Moan) the closing
//! kick is b1 and merges with the next step's first; Ruth's and McLachlan-Atela's end on a
//! drift (no closing kick: positions and velocities in step, no half-step shift).
//!
//! A symmetric composition of Verlet steps of weights w_i is the splitting with drifts w_i
//! and kicks (w_(i-1) + w_i) / 2 (w_0 = w_s at the step boundary). The Runge-Kutta-Nystrom
//! splittings (Ruth, McLachlan-Atela, Blanes-Moan) assume a kick that depends on the
//! positions only, as the paper's model's does while it slides (Coulomb friction uses only
//! the sign of the slip speed); a velocity-dependent force (dashpots, Rayleigh, Stribeck
//! friction) is kicked with the stored stage velocity, which lowers every scheme's order for
//! that force.
//!
//! Measured orders on case 3 (`tests/engine.rs::each_scheme_converges_at_its_order`):
//! Verlet 2.00, Ruth3 2.97, Yoshida4 4.01, McLachlan4 3.99, Blanes-Moan6 6.01.

use crate::settings::Scheme;

/// Drift and kick coefficients of one engine step, in units of dt: `kicks[i]` precedes
/// `drifts[i]`, and `closing` follows the last drift (`kicks[0]` for the symmetric splittings,
/// whose closing kick merges with the next step's first; zero for a splitting that ends on a
/// drift, whose positions and velocities are then in step).
#[derive(Clone, Copy, Debug)]
pub struct Splitting {
    pub drifts: &'static [f64],
    pub kicks: &'static [f64],
    pub closing: f64,
}

impl Splitting {
    /// Rapier steps (and force evaluations) per engine step.
    pub fn stages(&self) -> usize {
        self.drifts.len()
    }
}

/// Verlet (leapfrog): one drift, half kicks at both ends.
const VERLET: Splitting = Splitting {
    drifts: &[1.0],
    kicks: &[0.5],
    closing: 0.5,
};

/// Yoshida's fourth-order weights (w1, w0 = 1 - 2 w1): Verlet substeps of w1 dt, w0 dt
/// (negative) and w1 dt (H. Yoshida, Phys. Lett. A 150, 1990).
pub const YOSHIDA4: [f64; 2] = {
    // 2^(1/3) to the last bit (a const fn has no cbrt).
    let c = 1.259_921_049_894_873_2;
    [1.0 / (2.0 - c), -c / (2.0 - c)]
};

const YOSHIDA4_SPLIT: Splitting = {
    let [w1, w0] = YOSHIDA4;
    Splitting {
        drifts: &[w1, w0, w1],
        kicks: &[0.5 * w1, 0.5 * (w1 + w0), 0.5 * (w0 + w1)],
        closing: 0.5 * w1,
    }
};

/// Blanes and Moan's SRKN_11^b: sixth order, eleven stages (S. Blanes, P. C. Moan,
/// J. Comput. Appl. Math. 142, 2002, table 3).
const BLANES_MOAN6: Splitting = {
    let (a1, a2, a3, a4, a5) = (
        0.123_229_775_946_271,
        0.290_553_797_799_558,
        -0.127_049_212_625_417,
        -0.246_331_761_062_075,
        0.357_208_872_795_928,
    );
    let a6 = 1.0 - 2.0 * (a1 + a2 + a3 + a4 + a5);
    let (b1, b2, b3, b4, b5) = (
        0.041_464_998_518_262_4,
        0.198_128_671_918_067,
        -0.040_006_192_104_153_3,
        0.075_253_984_301_580_7,
        -0.011_511_387_420_687_9,
    );
    let b6 = 0.5 - (b1 + b2 + b3 + b4 + b5);
    Splitting {
        drifts: &[a1, a2, a3, a4, a5, a6, a5, a4, a3, a2, a1],
        kicks: &[b1, b2, b3, b4, b5, b6, b6, b5, b4, b3, b2],
        closing: b1,
    }
};

/// McLachlan's non-symmetric fourth-order Runge-Kutta-Nystrom splitting with four stages and
/// no closing kick, the optimal one of R. I. McLachlan and P. Atela (Nonlinearity 5, 1992).
const MCLACHLAN4: Splitting = {
    let (a1, a2, a3) = (
        0.515_352_837_431_122_9,
        -0.085_782_019_412_973_64,
        0.441_583_023_616_466_5,
    );
    let (b1, b2, b3) = (
        0.134_496_199_277_431_1,
        -0.224_819_803_079_420_82,
        0.756_320_000_515_668_3,
    );
    Splitting {
        drifts: &[a1, a2, a3, 1.0 - (a1 + a2 + a3)],
        kicks: &[b1, b2, b3, 1.0 - (b1 + b2 + b3)],
        closing: 0.0,
    }
};

/// Ruth's third-order splitting: three stages, no closing kick (R. D. Ruth, IEEE Trans.
/// Nucl. Sci. 30, 1983).
const RUTH3: Splitting = Splitting {
    drifts: &[2.0 / 3.0, -2.0 / 3.0, 1.0],
    kicks: &[7.0 / 24.0, 0.75, -1.0 / 24.0],
    closing: 0.0,
};

impl Scheme {
    /// The scheme's splitting coefficients.
    pub fn splitting(self) -> Splitting {
        match self {
            Scheme::Verlet => VERLET,
            Scheme::Yoshida4 => YOSHIDA4_SPLIT,
            Scheme::Ruth3 => RUTH3,
            Scheme::McLachlan4 => MCLACHLAN4,
            Scheme::BlanesMoan6 => BLANES_MOAN6,
        }
    }

    /// The name a scene file uses for the scheme.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Verlet => "verlet",
            Scheme::Yoshida4 => "yoshida4",
            Scheme::Ruth3 => "ruth3",
            Scheme::McLachlan4 => "mclachlan4",
            Scheme::BlanesMoan6 => "blanes-moan6",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Consistency: drifts and kicks (with the closing kick) each sum to one step, and the
    /// splittings with a closing kick are symmetric.
    #[test]
    fn every_splitting_is_consistent_and_symmetric() {
        for s in Scheme::ALL {
            let sp = s.splitting();
            assert_eq!(sp.drifts.len(), sp.kicks.len(), "{s:?}");
            let a: f64 = sp.drifts.iter().sum();
            let b: f64 = sp.kicks.iter().sum::<f64>() + sp.closing;
            assert!((a - 1.0).abs() < 1e-14, "{s:?} drifts sum {a}");
            assert!((b - 1.0).abs() < 1e-14, "{s:?} kicks sum {b}");
            if sp.closing == 0.0 {
                continue;
            }
            assert_eq!(sp.closing, sp.kicks[0], "{s:?}");
            let n = sp.drifts.len();
            for i in 0..n {
                assert_eq!(sp.drifts[i], sp.drifts[n - 1 - i], "{s:?} drift {i}");
            }
            // Kicks b1..b_s plus the closing b1 read the same backwards.
            for i in 1..n {
                assert_eq!(sp.kicks[i], sp.kicks[n - i], "{s:?} kick {i}");
            }
        }
    }

    /// The engine's step check (`Simulation::check_at`) applies the leapfrog limit, h omega
    /// <= SAFETY * 2, to every scheme: each splitting must be stable on the harmonic
    /// oscillator up to there (|trace| / 2 <= 1 of its step matrix; Yoshida's limit is 1.57,
    /// Ruth's 2.5, McLachlan-Atela's 3.0, Blanes-Moan's 3.1 in units of h omega).
    #[test]
    fn every_splitting_is_stable_where_the_step_check_lets_it_run() {
        use crate::mechanics::limits::{LEAPFROG_LIMIT, SAFETY};
        let half_trace = |sp: Splitting, z: f64| {
            // (x, v / omega) through kick b (v -= b z x) and drift a (x += a z v).
            let mut m = [[1.0, 0.0], [0.0, 1.0]];
            let kick = |m: &mut [[f64; 2]; 2], b: f64| {
                let [x, v] = *m;
                m[1] = [v[0] - b * z * x[0], v[1] - b * z * x[1]];
            };
            for (&a, &b) in sp.drifts.iter().zip(sp.kicks) {
                kick(&mut m, b);
                let [x, v] = m;
                m[0] = [x[0] + a * z * v[0], x[1] + a * z * v[1]];
            }
            kick(&mut m, sp.closing);
            0.5 * (m[0][0] + m[1][1])
        };
        for s in Scheme::ALL {
            let n = 1000;
            let zmax = SAFETY * LEAPFROG_LIMIT;
            for i in 1..=n {
                let z = zmax * f64::from(i) / f64::from(n);
                let t = half_trace(s.splitting(), z);
                assert!(t.abs() <= 1.0, "{s:?} unstable at h omega = {z}: {t}");
            }
            // And each is unstable somewhere beyond (the test sees instability).
            let beyond = (1..=10_000)
                .any(|i| half_trace(s.splitting(), 1e-3 * f64::from(i)).abs() > 1.0 + 1e-9);
            assert!(beyond, "{s:?} never unstable below h omega = 10");
        }
    }
}
