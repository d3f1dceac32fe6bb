//! Dormand-Prince 8(5,3) (DOP853) of Hairer, Norsett & Wanner, as in Hairer's `dop853.f`:
//! 12 stages (FSAL), the combined 5th/3rd-order error estimate, step-size control with
//! fac1 = 0.333, fac2 = 6, safety 0.9, beta = 0, Hairer's HINIT, and the 7th-order dense
//! output (CONTD8), which costs 3 extra stages per accepted step.
//!
//! Cost per step: 11 RHS evaluations per attempt, plus 1 (the next step's first stage) and
//! 3 (dense output) per accepted step. The dense stages are computed eagerly because the ODE
//! backend samples or checks events in (almost) every step.

// Hairer's digits are kept as published, beyond f64 precision.
#![allow(clippy::excessive_precision)]

use super::integrator::{Options, Stats, StepError, Stepper};
use nalgebra::SVector;

// ---------------------------------------------------------------------------
// Coefficients, digits as in Hairer's dop853.f (and scipy's dop853_coefficients.py).
// Stage s (0-based) is evaluated at t + C[s] h from y + h sum_j A[s][j] k_j; stages 0..=11
// form the step, A[12] are the 8th-order weights b (stage 12 = f(t + h, y1) is the next
// step's first stage) and stages 13..=15 serve the dense output only.
// ---------------------------------------------------------------------------

const C: [f64; 16] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
    1.0,
    0.1,
    0.2,
    0.777777777777777777777777777778,
];
const A: [&[(usize, f64)]; 16] = [
    &[],
    &[(0, 5.26001519587677318785587544488e-2)],
    &[
        (0, 1.97250569845378994544595329183e-2),
        (1, 5.91751709536136983633785987549e-2),
    ],
    &[
        (0, 2.95875854768068491816892993775e-2),
        (2, 8.87627564304205475450678981324e-2),
    ],
    &[
        (0, 2.41365134159266685502369798665e-1),
        (2, -8.84549479328286085344864962717e-1),
        (3, 9.24834003261792003115737966543e-1),
    ],
    &[
        (0, 3.7037037037037037037037037037e-2),
        (3, 1.70828608729473871279604482173e-1),
        (4, 1.25467687566822425016691814123e-1),
    ],
    &[
        (0, 3.7109375e-2),
        (3, 1.70252211019544039314978060272e-1),
        (4, 6.02165389804559606850219397283e-2),
        (5, -1.7578125e-2),
    ],
    &[
        (0, 3.70920001185047927108779319836e-2),
        (3, 1.70383925712239993810214054705e-1),
        (4, 1.07262030446373284651809199168e-1),
        (5, -1.53194377486244017527936158236e-2),
        (6, 8.27378916381402288758473766002e-3),
    ],
    &[
        (0, 6.24110958716075717114429577812e-1),
        (3, -3.36089262944694129406857109825),
        (4, -8.68219346841726006818189891453e-1),
        (5, 2.75920996994467083049415600797e1),
        (6, 2.01540675504778934086186788979e1),
        (7, -4.34898841810699588477366255144e1),
    ],
    &[
        (0, 4.77662536438264365890433908527e-1),
        (3, -2.48811461997166764192642586468),
        (4, -5.90290826836842996371446475743e-1),
        (5, 2.12300514481811942347288949897e1),
        (6, 1.52792336328824235832596922938e1),
        (7, -3.32882109689848629194453265587e1),
        (8, -2.03312017085086261358222928593e-2),
    ],
    &[
        (0, -9.3714243008598732571704021658e-1),
        (3, 5.18637242884406370830023853209),
        (4, 1.09143734899672957818500254654),
        (5, -8.14978701074692612513997267357),
        (6, -1.85200656599969598641566180701e1),
        (7, 2.27394870993505042818970056734e1),
        (8, 2.49360555267965238987089396762),
        (9, -3.0467644718982195003823669022),
    ],
    &[
        (0, 2.27331014751653820792359768449),
        (3, -1.05344954667372501984066689879e1),
        (4, -2.00087205822486249909675718444),
        (5, -1.79589318631187989172765950534e1),
        (6, 2.79488845294199600508499808837e1),
        (7, -2.85899827713502369474065508674),
        (8, -8.87285693353062954433549289258),
        (9, 1.23605671757943030647266201528e1),
        (10, 6.43392746015763530355970484046e-1),
    ],
    &[
        (0, 5.42937341165687622380535766363e-2),
        (5, 4.45031289275240888144113950566),
        (6, 1.89151789931450038304281599044),
        (7, -5.8012039600105847814672114227),
        (8, 3.1116436695781989440891606237e-1),
        (9, -1.52160949662516078556178806805e-1),
        (10, 2.01365400804030348374776537501e-1),
        (11, 4.47106157277725905176885569043e-2),
    ],
    &[
        (0, 5.61675022830479523392909219681e-2),
        (6, 2.53500210216624811088794765333e-1),
        (7, -2.46239037470802489917441475441e-1),
        (8, -1.24191423263816360469010140626e-1),
        (9, 1.5329179827876569731206322685e-1),
        (10, 8.20105229563468988491666602057e-3),
        (11, 7.56789766054569976138603589584e-3),
        (12, -8.298e-3),
    ],
    &[
        (0, 3.18346481635021405060768473261e-2),
        (5, 2.83009096723667755288322961402e-2),
        (6, 5.35419883074385676223797384372e-2),
        (7, -5.49237485713909884646569340306e-2),
        (10, -1.08347328697249322858509316994e-4),
        (11, 3.82571090835658412954920192323e-4),
        (12, -3.40465008687404560802977114492e-4),
        (13, 1.41312443674632500278074618366e-1),
    ],
    &[
        (0, -4.28896301583791923408573538692e-1),
        (5, -4.69762141536116384314449447206),
        (6, 7.68342119606259904184240953878),
        (7, 4.06898981839711007970213554331),
        (8, 3.56727187455281109270669543021e-1),
        (12, -1.39902416515901462129418009734e-3),
        (13, 2.9475147891527723389556272149),
        (14, -9.15095847217987001081870187138),
    ],
];
const E5: [(usize, f64); 8] = [
    (0, 0.1312004499419488073250102996e-1),
    (5, -0.1225156446376204440720569753e+1),
    (6, -0.4957589496572501915214079952),
    (7, 0.1664377182454986536961530415e+1),
    (8, -0.3503288487499736816886487290),
    (9, 0.3341791187130174790297318841),
    (10, 0.8192320648511571246570742613e-1),
    (11, -0.2235530786388629525884427845e-1),
];
const D: [[(usize, f64); 12]; 4] = [
    [
        (0, -0.84289382761090128651353491142e+1),
        (5, 0.56671495351937776962531783590),
        (6, -0.30689499459498916912797304727e+1),
        (7, 0.23846676565120698287728149680e+1),
        (8, 0.21170345824450282767155149946e+1),
        (9, -0.87139158377797299206789907490),
        (10, 0.22404374302607882758541771650e+1),
        (11, 0.63157877876946881815570249290),
        (12, -0.88990336451333310820698117400e-1),
        (13, 0.18148505520854727256656404962e+2),
        (14, -0.91946323924783554000451984436e+1),
        (15, -0.44360363875948939664310572000e+1),
    ],
    [
        (0, 0.10427508642579134603413151009e+2),
        (5, 0.24228349177525818288430175319e+3),
        (6, 0.16520045171727028198505394887e+3),
        (7, -0.37454675472269020279518312152e+3),
        (8, -0.22113666853125306036270938578e+2),
        (9, 0.77334326684722638389603898808e+1),
        (10, -0.30674084731089398182061213626e+2),
        (11, -0.93321305264302278729567221706e+1),
        (12, 0.15697238121770843886131091075e+2),
        (13, -0.31139403219565177677282850411e+2),
        (14, -0.93529243588444783865713862664e+1),
        (15, 0.35816841486394083752465898540e+2),
    ],
    [
        (0, 0.19985053242002433820987653617e+2),
        (5, -0.38703730874935176555105901742e+3),
        (6, -0.18917813819516756882830838328e+3),
        (7, 0.52780815920542364900561016686e+3),
        (8, -0.11573902539959630126141871134e+2),
        (9, 0.68812326946963000169666922661e+1),
        (10, -0.10006050966910838403183860980e+1),
        (11, 0.77771377980534432092869265740),
        (12, -0.27782057523535084065932004339e+1),
        (13, -0.60196695231264120758267380846e+2),
        (14, 0.84320405506677161018159903784e+2),
        (15, 0.11992291136182789328035130030e+2),
    ],
    [
        (0, -0.25693933462703749003312586129e+2),
        (5, -0.15418974869023643374053993627e+3),
        (6, -0.23152937917604549567536039109e+3),
        (7, 0.35763911791061412378285349910e+3),
        (8, 0.93405324183624310003907691704e+2),
        (9, -0.37458323136451633156875139351e+2),
        (10, 0.10409964950896230045147246184e+3),
        (11, 0.29840293426660503123344363579e+2),
        (12, -0.43533456590011143754432175058e+2),
        (13, 0.96324553959188282948394950600e+2),
        (14, -0.39177261675615439165231486172e+2),
        (15, -0.14972683625798562581422125276e+3),
    ],
];

/// The 3rd-order weights subtracted from b in the 3rd-order error estimate (BHH1..3 of
/// dop853.f), on stages 0, 8 and 11.
const BHH: [(usize, f64); 3] = [
    (0, 0.244094488188976377952755905512),
    (8, 0.733846688281611857341361741547),
    (11, 0.220588235294117647058823529412e-1),
];

/// Index of the row of A holding the 8th-order weights b (and of the FSAL stage).
const B_ROW: usize = 12;

// Step-size control of dop853.f with its default parameters.
/// Safety factor.
const SAFE: f64 = 0.9;
/// Smallest step-size ratio h_new/h.
const FAC1: f64 = 0.333;
/// Largest step-size ratio h_new/h.
const FAC2: f64 = 6.0;
/// Exponent of the error in the controller: 1/8 (beta = 0, no PI term).
const EXPO1: f64 = 1.0 / 8.0;
/// Relative floor on |h| with respect to |t|, as for `Dopri5`.
const H_REL_FLOOR: f64 = 1e-14;

#[inline]
fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// sum_j w_j k_j over a sparse coefficient row.
#[inline(always)]
fn combine<const N: usize>(k: &[SVector<f64, N>; 16], row: &[(usize, f64)]) -> SVector<f64, N> {
    let mut acc = SVector::<f64, N>::zeros();
    for &(j, w) in row {
        acc += k[j] * w;
    }
    acc
}

/// Dormand-Prince 8(5,3) with Hairer's step-size control and 7th-order dense output; the
/// higher-order alternative to `Dopri5` for tight tolerances. Error norm: RMS of
/// err_i / (atol + rtol max(|y0_i|, |y1_i|)), combined from the 5th- and 3rd-order estimates
/// as in dop853.f.
pub struct Dop853<const N: usize> {
    opts: Options,
    t: f64,
    y: SVector<f64, N>,
    /// Derivative at (t, y) (FSAL stage); valid only if `k1_valid`.
    k1: SVector<f64, N>,
    k1_valid: bool,
    t_prev: f64,
    /// Magnitude of the next step to try; `None` until chosen.
    h: Option<f64>,
    /// Dense output coefficients of the last accepted step (CONTD8 layout).
    cont: [SVector<f64, N>; 8],
    /// Signed size of the last accepted step (0 when there is no dense data).
    h_dense: f64,
    stats: Stats,
}

impl<const N: usize> Dop853<N> {
    /// Create a stepper at (t0, y0); no RHS evaluation happens until the first `step`.
    /// `opts.h_init` (if set) is the magnitude of the first trial step.
    pub fn new(t0: f64, y0: SVector<f64, N>, opts: Options) -> Self {
        let h = opts.h_init.map(|h| h.abs());
        let zero = SVector::<f64, N>::zeros();
        let mut cont = [zero; 8];
        cont[0] = y0;
        Dop853 {
            opts,
            t: t0,
            y: y0,
            k1: zero,
            k1_valid: false,
            t_prev: t0,
            h,
            cont,
            h_dense: 0.0,
            stats: Stats::default(),
        }
    }

    /// Hairer's HINIT for an order-8 method: a first step magnitude from f0 = k1 and one
    /// extra f evaluation (an explicit Euler step estimating the second derivative).
    fn initial_step<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        dir: f64,
    ) -> f64 {
        let (rtol, atol, h_max) = (self.opts.rtol, self.opts.atol, self.opts.h_max);
        let y0 = &self.y;
        let f0 = &self.k1;
        let (mut dnf, mut dny) = (0.0, 0.0);
        for i in 0..N {
            let sk = atol + rtol * y0[i].abs();
            dnf += (f0[i] / sk).powi(2);
            dny += (y0[i] / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(h_max);
        let y1 = y0 + f0 * (dir * h);
        let f1 = f(self.t + dir * h, &y1);
        self.stats.rhs_evals += 1;
        let mut der2 = 0.0;
        for i in 0..N {
            let sk = atol + rtol * y0[i].abs();
            der2 += ((f1[i] - f0[i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        // f64::max ignores a NaN operand, so a non-finite f1 falls back to dnf.
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 || !der12.is_finite() {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(1.0 / 8.0)
        };
        let h = (100.0 * h).min(h1).min(h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(h_max)
        }
    }
}

impl<const N: usize> Stepper<N> for Dop853<N> {
    fn step<F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>>(
        &mut self,
        f: &mut F,
        t_stop: f64,
    ) -> Result<(), StepError> {
        debug_assert!(!t_stop.is_nan(), "t_stop is NaN");
        if self.t == t_stop {
            return Ok(());
        }
        let t0 = self.t;
        let dir = if t_stop > t0 { 1.0 } else { -1.0 };
        if !self.k1_valid {
            self.k1 = f(t0, &self.y);
            self.stats.rhs_evals += 1;
            if !all_finite(&self.k1) {
                return Err(StepError::NonFinite { t: t0 });
            }
            self.k1_valid = true;
        }
        let h_floor = self.opts.h_min.max(H_REL_FLOOR * t0.abs());
        let mut h = match self.h {
            Some(h) => h,
            // As for Dopri5: only the controller's own shrinking counts as an underflow.
            None => self.initial_step(f, dir).max(100.0 * h_floor),
        };
        let (rtol, atol) = (self.opts.rtol, self.opts.atol);
        let mut rejected_last = false;
        let mut nonfinite_last = false;
        let mut k = [SVector::<f64, N>::zeros(); 16];
        k[0] = self.k1;

        loop {
            let attempts = self.stats.steps + self.stats.rejected;
            if attempts >= self.opts.max_steps {
                return Err(StepError::TooManySteps {
                    t: t0,
                    steps: attempts,
                });
            }
            h = h.min(self.opts.h_max);
            if h < h_floor || h.is_nan() {
                self.h = Some(h);
                return Err(if nonfinite_last {
                    StepError::NonFinite { t: t0 }
                } else {
                    StepError::StepSizeUnderflow { t: t0, h }
                });
            }
            // Land exactly on t_stop when the step would reach (or nearly reach) it.
            let last = 1.01 * h >= (t_stop - t0).abs();
            let hd = if last { t_stop - t0 } else { dir * h };
            let t_new = if last { t_stop } else { t0 + hd };
            let y0 = self.y;

            for s in 1..B_ROW {
                let ys = y0 + combine(&k, A[s]) * hd;
                let ts = if C[s] == 1.0 { t_new } else { t0 + C[s] * hd };
                k[s] = f(ts, &ys);
            }
            self.stats.rhs_evals += (B_ROW - 1) as u64;
            let incr = combine(&k, A[B_ROW]);
            let y1 = y0 + incr * hd;

            // Error: the 5th-order estimate, damped where the 3rd-order one is smaller (dop853.f).
            let e5 = combine(&k, &E5);
            let e3 = incr - combine(&k, &BHH);
            let (mut s5, mut s3) = (0.0, 0.0);
            for i in 0..N {
                let sk = atol + rtol * y0[i].abs().max(y1[i].abs());
                s5 += (e5[i] / sk).powi(2);
                s3 += (e3[i] / sk).powi(2);
            }
            let deno = s5 + 0.01 * s3;
            let deno = if deno > 0.0 { deno } else { 1.0 };
            let err = hd.abs() * s5 * (1.0 / (N.max(1) as f64 * deno)).sqrt();

            let hs = hd.abs();
            let mut finite = err.is_finite() && all_finite(&y1);
            if finite && err <= 1.0 {
                k[B_ROW] = f(t_new, &y1);
                self.stats.rhs_evals += 1;
                finite = all_finite(&k[B_ROW]);
            }
            if !finite {
                // Treat a non-finite trial like a large error: shrink maximally and retry.
                self.stats.rejected += 1;
                h = hs * FAC1;
                rejected_last = true;
                nonfinite_last = true;
                continue;
            }
            nonfinite_last = false;

            let fac11 = err.powf(EXPO1);
            if err > 1.0 {
                self.stats.rejected += 1;
                h = hs / (fac11 / SAFE).min(1.0 / FAC1);
                rejected_last = true;
                continue;
            }

            // Accepted.
            let fac = (fac11 / SAFE).clamp(1.0 / FAC2, 1.0 / FAC1);
            let mut h_new = hs / fac;
            if rejected_last {
                h_new = h_new.min(hs);
            }
            if last {
                // A step clipped to t_stop says little about the right size (as in Dopri5).
                h_new = h_new.max(h);
            }

            // Dense output (CONTD8): three more stages, then the polynomial's coefficients.
            for s in B_ROW + 1..16 {
                let ys = y0 + combine(&k, A[s]) * hd;
                k[s] = f(t0 + C[s] * hd, &ys);
            }
            self.stats.rhs_evals += 3;
            let ydiff = y1 - y0;
            let bspl = k[0] * hd - ydiff;
            self.cont = [
                y0,
                ydiff,
                bspl,
                ydiff - k[B_ROW] * hd - bspl,
                combine(&k, &D[0]) * hd,
                combine(&k, &D[1]) * hd,
                combine(&k, &D[2]) * hd,
                combine(&k, &D[3]) * hd,
            ];
            self.h_dense = hd;

            self.t_prev = t0;
            self.t = t_new;
            self.y = y1;
            self.k1 = k[B_ROW];
            self.h = Some(h_new.min(self.opts.h_max));
            self.stats.steps += 1;
            return Ok(());
        }
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &SVector<f64, N> {
        &self.y
    }

    fn t_prev(&self) -> f64 {
        self.t_prev
    }

    fn dense(&self, t: f64) -> SVector<f64, N> {
        if self.h_dense == 0.0 {
            return self.cont[0];
        }
        let s = (t - self.t_prev) / self.h_dense;
        let s1 = 1.0 - s;
        let c = &self.cont;
        let par = c[4] + (c[5] + (c[6] + c[7] * s) * s1) * s;
        c[0] + (c[1] + (c[2] + (c[3] + par * s1) * s) * s1) * s
    }

    fn restart(&mut self, t: f64, y: SVector<f64, N>) {
        self.t = t;
        self.y = y;
        self.t_prev = t;
        self.k1_valid = false;
        self.cont[0] = y;
        self.h_dense = 0.0;
        let (h_min, h_max) = (self.opts.h_min, self.opts.h_max);
        self.h = self.h.map(|h| h.min(h_max).max(h_min));
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}
