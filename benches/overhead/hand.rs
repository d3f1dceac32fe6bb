//! A hand-specialised right-hand side of case 3's pad (scenes/paper/case3.toml): the paper's
//! equations with every constant inlined, no model data, as one would write them in C.

/// Half-width w and half-height h of the pad, m.
const W: f64 = 0.05;
const H: f64 = 0.0307;
/// Ground anchors of the support springs k1 (at corner (-w, h)) and k2 (at (w, h)), m:
/// the corner in the reference pose plus L e_i (a1 = a2 = 135 degrees).
const A1: [f64; 2] = [-0.08535533905932738, 0.10165533905932739];
const A2: [f64; 2] = [0.08535533905932738, 0.10165533905932739];
/// Support stiffness (N/m) and free length (m).
const KS: f64 = 2.0e7;
const LS: f64 = 0.05;
/// Contact stiffness (N/m), free length (m), switch sigma (1/m); the disc at y = 0.
const KC: f64 = 1.0e7;
const LC: f64 = 0.005;
const SIGMA: f64 = 1.0e6;
/// Coulomb mu and the disc speed (m/s).
const MU: f64 = 0.39;
const V: f64 = 5.0;
const INV_M: f64 = 1.0 / 0.8;
const INV_I: f64 = 1.0 / 7.5276e-4;

/// tanh, saturated to +-1 for |x| >= 22 without the libm call (as `squeal::laws::tanh`).
#[inline(always)]
fn tanh(x: f64) -> f64 {
    if x.abs() >= 22.0 {
        1.0f64.copysign(x)
    } else {
        x.tanh()
    }
}

/// Hooke force on a corner with lever arm (rx, ry), spring anchored at `a`: (fx, fy, moment).
#[inline(always)]
fn support(x: f64, y: f64, rx: f64, ry: f64, a: [f64; 2]) -> (f64, f64, f64) {
    let (dx, dy) = (x + rx - a[0], y + ry - a[1]);
    let l = (dx * dx + dy * dy).sqrt();
    let s = -KS * (l - LS) / l;
    let (fx, fy) = (dx * s, dy * s);
    (fx, fy, rx * fy - ry * fx)
}

/// Contact spring at a corner with lever arm (rx, ry), with Coulomb friction `mu_s`.
#[inline(always)]
fn contact(y: f64, rx: f64, ry: f64, mu_s: f64) -> (f64, f64, f64) {
    let l = y + ry;
    let n = KC * (LC - l) * 0.5 * (1.0 - tanh(SIGMA * (l - LC)));
    let (fx, fy) = (mu_s * n, n);
    (fx, fy, rx * fy - ry * fx)
}

/// dy/dt of case 3's pad at state `q` (x, y, theta, vx, vy, omega).
#[inline(always)]
pub fn rhs(q: &[f64; 6], dq: &mut [f64; 6]) {
    let (x, y) = (q[0], q[1]);
    let (s, c) = q[2].sin_cos();
    // Lever arms of the corners (u, v): (c u - s v, s u + c v).
    let r1 = (c * -W - s * H, s * -W + c * H);
    let r2 = (c * W - s * H, s * W + c * H);
    let r3 = (c * -W - s * -H, s * -W + c * -H);
    let r4 = (c * W - s * -H, s * W + c * -H);
    let vr = V - q[3];
    let mu_s = MU * (((vr > 0.0) as i32 - (vr < 0.0) as i32) as f64);
    let f1 = support(x, y, r1.0, r1.1, A1);
    let f2 = support(x, y, r2.0, r2.1, A2);
    let f3 = contact(y, r3.0, r3.1, mu_s);
    let f4 = contact(y, r4.0, r4.1, mu_s);
    dq[0] = q[3];
    dq[1] = q[4];
    dq[2] = q[5];
    dq[3] = (f1.0 + f2.0 + f3.0 + f4.0) * INV_M;
    dq[4] = (f1.1 + f2.1 + f3.1 + f4.1) * INV_M;
    dq[5] = (f1.2 + f2.2 + f3.2 + f4.2) * INV_I;
}

/// The timed state: case 3's frictionless equilibrium, moving (as `benches/squeal.rs`).
pub fn bench_state() -> [f64; 6] {
    [0.0, 0.03565002656347203, 0.0, 0.0, 0.01, 0.3]
}

/// States of the equality check: in contact, tilted both ways, in the switch's transition
/// layer, one edge and both edges off the disc, slipping forwards and backwards (vx > V).
pub fn states() -> Vec<[f64; 6]> {
    let y0 = 0.03565002656347203;
    vec![
        bench_state(),
        [2e-5, y0 - 1e-4, 1e-3, -0.2, 0.01, 0.3],
        [-3e-5, y0 + 2e-5, -2e-3, 1.0, -0.4, -2.0],
        // Leading edge 5 um past its free length (tanh not saturated), the trailing one
        // 1 um short of it: both switches in their transition layer.
        layer(1e-3, LC + 5e-6),
        layer(-1e-4, LC - 1e-6),
        // Both edges lifted off, then one: separated contact.
        [0.0, y0 + 1e-3, 0.0, 2.0, 0.1, 0.0],
        [0.0, y0 + 1e-4, 4e-3, 0.5, 0.0, 1.0],
        // Sliding faster than the disc: friction reversed.
        [1e-5, y0 - 2e-5, -5e-4, 7.5, 0.3, -1.0],
        [1e-5, y0 - 2e-5, 5e-4, 5.0, 0.3, -1.0],
    ]
}

/// A moving state tilted by `theta` with the leading edge's spring at length `l3`.
fn layer(theta: f64, l3: f64) -> [f64; 6] {
    let (s, c) = theta.sin_cos();
    [1e-5, l3 - (s * -W + c * -H), theta, 0.3, 0.2, 5.0]
}
