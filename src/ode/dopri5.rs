//! Dormand-Prince 5(4): the adaptive stepper the paper scenes have always used.

use super::embedded::{Attempt, Control, Embedded, Pair};
use super::integrator::all_finite;
use nalgebra::SVector;

// ---------------------------------------------------------------------------
// Dormand-Prince 5(4) coefficients (Hairer, Norsett & Wanner; dopri5.f).
// ---------------------------------------------------------------------------

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;

// Error coefficients: 5th-order weights minus 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

// Dense output (continuous extension) coefficients, dopri5.f.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Dormand-Prince 5(4), FSAL, Hairer's PI step-size control (beta = 0.04, alpha = 0.2 - 0.75*beta, safety 0.9, fac bounds 0.2..10, no growth right after a rejection), error norm RMS of err_i / (atol + rtol*max(|y0_i|,|y1_i|)), 4th-order continuous extension (Hairer's dense output coefficients d1..d7 as in DOPRI5/dopri5.f CONTD5) costing no extra RHS evaluations.
pub type Dopri5<const N: usize> = Embedded<N, Dp5<N>>;

/// The dense coefficients of Dormand-Prince 5(4)'s last accepted step.
pub struct Dp5<const N: usize> {
    /// CONTD5 layout.
    cont: [SVector<f64, N>; 5],
}

impl<const N: usize> Pair<N> for Dp5<N> {
    const ORDER: f64 = 5.0;
    // Hairer's PI controller as in dopri5.f.
    const CONTROL: Control = Control {
        safe: 0.9,
        fac_min: 0.2,
        fac_max: 10.0,
        beta: 0.04,
        expo1: 0.2 - 0.75 * 0.04,
    };

    fn new(y0: &SVector<f64, N>) -> Self {
        let zero = SVector::<f64, N>::zeros();
        Dp5 {
            cont: [*y0, zero, zero, zero, zero],
        }
    }

    #[inline(always)]
    fn trial<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        a: &Attempt<'_, N>,
        evals: &mut u64,
    ) -> Option<(SVector<f64, N>, f64, SVector<f64, N>)> {
        let (t0, y0, k1, hd, t_new) = (a.t0, a.y0, a.k1, a.hd, a.t_new);
        let k2 = f(t0 + C2 * hd, &(y0 + k1 * (hd * A21)));
        let k3 = f(t0 + C3 * hd, &(y0 + (k1 * A31 + k2 * A32) * hd));
        let k4 = f(t0 + C4 * hd, &(y0 + (k1 * A41 + k2 * A42 + k3 * A43) * hd));
        let k5 = f(
            t0 + C5 * hd,
            &(y0 + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * hd),
        );
        let k6 = f(
            t0 + hd,
            &(y0 + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * hd),
        );
        let y1 = y0 + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * hd;
        let k7 = f(t_new, &y1);
        *evals += 6;
        // Local error estimate, RMS-scaled.
        let errv = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * hd;
        let mut sum = 0.0;
        for i in 0..N {
            let sk = a.scale(i, &y1);
            sum += (errv[i] / sk).powi(2);
        }
        let err = (sum / N.max(1) as f64).sqrt();
        if !err.is_finite() || !all_finite(&y1) || !all_finite(&k7) {
            return None;
        }
        if err <= 1.0 {
            // Dense output coefficients (CONTD5 layout), at no extra RHS evaluation.
            let ydiff = y1 - y0;
            let bspl = k1 * hd - ydiff;
            let c4 = ydiff - k7 * hd - bspl;
            let c5 = (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * hd;
            self.cont = [*y0, ydiff, bspl, c4, c5];
        }
        Some((y1, err, k7))
    }

    #[inline(always)]
    fn dense(&self, theta: f64) -> SVector<f64, N> {
        let theta1 = 1.0 - theta;
        let [c1, c2, c3, c4, c5] = &self.cont;
        c1 + (c2 + (c3 + (c4 + c5 * theta1) * theta) * theta1) * theta
    }
}
