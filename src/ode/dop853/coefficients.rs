//! Butcher tableau, error weights and dense-output weights of DOP853, digits as in Hairer's
//! dop853.f (and scipy's dop853_coefficients.py), with tests of their order conditions.

// Hairer's digits are kept as published, beyond f64 precision.
#![allow(clippy::excessive_precision)]

// ---------------------------------------------------------------------------
// Coefficients, digits as in Hairer's dop853.f (and scipy's dop853_coefficients.py).
// Stage s (0-based) is evaluated at t + C[s] h from y + h sum_j A[s][j] k_j; stages 0..=11
// form the step, A[12] are the 8th-order weights b (stage 12 = f(t + h, y1) is the next
// step's first stage) and stages 13..=15 serve the dense output only.
// ---------------------------------------------------------------------------

pub(super) const C: [f64; 16] = [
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
pub(super) const A: [&[(usize, f64)]; 16] = [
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
pub(super) const E5: [(usize, f64); 8] = [
    (0, 0.1312004499419488073250102996e-1),
    (5, -0.1225156446376204440720569753e+1),
    (6, -0.4957589496572501915214079952),
    (7, 0.1664377182454986536961530415e+1),
    (8, -0.3503288487499736816886487290),
    (9, 0.3341791187130174790297318841),
    (10, 0.8192320648511571246570742613e-1),
    (11, -0.2235530786388629525884427845e-1),
];
pub(super) const D: [[(usize, f64); 12]; 4] = [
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
pub(super) const BHH: [(usize, f64); 3] = [
    (0, 0.244094488188976377952755905512),
    (8, 0.733846688281611857341361741547),
    (11, 0.220588235294117647058823529412e-1),
];

/// Index of the row of A holding the 8th-order weights b (and of the FSAL stage).
pub(super) const B_ROW: usize = 12;

#[cfg(test)]
mod tests {
    use super::*;

    /// Rooted trees up to a given order, each a sorted list of its children's indices in the
    /// returned list (children precede parents), with their orders.
    fn rooted_trees(max_order: usize) -> (Vec<Vec<usize>>, Vec<usize>) {
        let mut trees: Vec<Vec<usize>> = vec![vec![]];
        let mut order = vec![1];
        for n in 2..=max_order {
            let known = trees.len();
            // Multisets of known trees (non-decreasing indices) whose orders sum to n - 1.
            let mut stack: Vec<(Vec<usize>, usize)> = vec![(vec![], 0)];
            while let Some((children, sum)) = stack.pop() {
                if sum == n - 1 {
                    trees.push(children);
                    order.push(n);
                    continue;
                }
                let start = children.last().copied().unwrap_or(0);
                for (c, &oc) in order.iter().enumerate().take(known).skip(start) {
                    if sum + oc < n {
                        let mut next = children.clone();
                        next.push(c);
                        stack.push((next, sum + oc));
                    }
                }
            }
        }
        (trees, order)
    }

    /// Dense lower-triangular A of the 16 stages.
    fn a_dense() -> [[f64; 16]; 16] {
        let mut a = [[0.0; 16]; 16];
        for (s, row) in A.iter().enumerate() {
            for &(j, w) in row.iter() {
                assert!(j < s, "stage {s} uses stage {j}: not explicit");
                a[s][j] = w;
            }
        }
        a
    }

    /// Per tree t: the stage values Phi_s(t) = prod over children u of sum_j a_sj Phi_j(u),
    /// and the density gamma(t) = |t| prod gamma(u).
    fn elementary(trees: &[Vec<usize>], order: &[usize]) -> (Vec<[f64; 16]>, Vec<f64>) {
        let a = a_dense();
        let mut phi: Vec<[f64; 16]> = Vec::new();
        let mut gamma = Vec::new();
        for (t, children) in trees.iter().enumerate() {
            let mut p = [1.0; 16];
            let mut g = order[t] as f64;
            for &u in children {
                for s in 0..16 {
                    p[s] *= (0..16).map(|j| a[s][j] * phi[u][j]).sum::<f64>();
                }
                g *= gamma[u];
            }
            phi.push(p);
            gamma.push(g);
        }
        (phi, gamma)
    }

    fn weights(row: &[(usize, f64)]) -> [f64; 16] {
        let mut w = [0.0; 16];
        for &(j, v) in row {
            w[j] += v;
        }
        w
    }

    #[test]
    fn stage_times_are_row_sums() {
        for s in 0..16 {
            let sum: f64 = A[s].iter().map(|&(_, w)| w).sum();
            assert!(
                (sum - C[s]).abs() < 1e-14,
                "stage {s}: sum a = {sum}, c = {}",
                C[s]
            );
        }
        let b: f64 = A[B_ROW].iter().map(|&(_, w)| w).sum();
        assert!((b - 1.0).abs() < 1e-14, "sum b = {b}");
        // Both error estimates are differences of consistent weights, so they sum to zero.
        let e5: f64 = E5.iter().map(|&(_, w)| w).sum();
        let bhh: f64 = BHH.iter().map(|&(_, w)| w).sum();
        assert!(e5.abs() < 1e-14, "sum e5 = {e5}");
        assert!((bhh - 1.0).abs() < 1e-14, "sum bhh = {bhh}");
    }

    #[test]
    fn weights_satisfy_all_order_conditions_to_eight() {
        let (trees, order) = rooted_trees(9);
        let counts: Vec<usize> = (1..=9)
            .map(|n| order.iter().filter(|&&o| o == n).count())
            .collect();
        // Number of rooted trees per order (OEIS A000081).
        assert_eq!(counts, [1, 1, 2, 4, 9, 20, 48, 115, 286]);
        let (phi, gamma) = elementary(&trees, &order);
        let b = weights(A[B_ROW]);
        let mut worst_9: f64 = 0.0;
        for t in 0..trees.len() {
            let bphi: f64 = (0..16).map(|s| b[s] * phi[t][s]).sum();
            let defect = (bphi - 1.0 / gamma[t]).abs() * gamma[t];
            if order[t] <= 8 {
                assert!(
                    defect < 1e-11,
                    "tree {t} of order {}: defect {defect:e}",
                    order[t]
                );
            } else {
                worst_9 = worst_9.max(defect);
            }
        }
        // Order exactly 8: some 9th-order condition fails.
        assert!(worst_9 > 1e-4, "all order-9 conditions hold ({worst_9:e})");

        // The 5th-order estimate's weights b - e5 are of order 5, the 3rd-order ones (bhh) 3.
        let e5 = weights(&E5);
        let bhh = weights(&BHH);
        for t in 0..trees.len() {
            let w5: f64 = (0..16).map(|s| (b[s] - e5[s]) * phi[t][s]).sum();
            let w3: f64 = (0..16).map(|s| bhh[s] * phi[t][s]).sum();
            if order[t] <= 5 {
                assert!((w5 * gamma[t] - 1.0).abs() < 1e-11, "e5 tree {t}");
            }
            if order[t] <= 3 {
                assert!((w3 * gamma[t] - 1.0).abs() < 1e-11, "bhh tree {t}");
            }
        }
    }

    /// Dense-output weights b_s(theta), so that y(t0 + theta h) = y0 + h sum_s b_s(theta) k_s.
    fn dense_weights(theta: f64) -> [f64; 16] {
        let b = weights(A[B_ROW]);
        let d: Vec<[f64; 16]> = D.iter().map(|r| weights(r)).collect();
        let (s, s1) = (theta, 1.0 - theta);
        let mut w = [0.0; 16];
        for j in 0..16 {
            let e0 = if j == 0 { 1.0 } else { 0.0 };
            let e12 = if j == B_ROW { 1.0 } else { 0.0 };
            let (c1, c2, c3) = (b[j], e0 - b[j], 2.0 * b[j] - e0 - e12);
            let par = d[0][j] + s * (d[1][j] + s1 * (d[2][j] + s * d[3][j]));
            w[j] = s * (c1 + s1 * (c2 + s * (c3 + s1 * par)));
        }
        w
    }

    #[test]
    fn dense_output_satisfies_order_conditions_to_seven() {
        let (trees, order) = rooted_trees(8);
        let (phi, gamma) = elementary(&trees, &order);
        let mut worst_8: f64 = 0.0;
        for theta in [0.1, 0.3, 0.5, 0.77, 1.0] {
            let w = dense_weights(theta);
            for t in 0..trees.len() {
                let wphi: f64 = (0..16).map(|s| w[s] * phi[t][s]).sum();
                let want = theta.powi(order[t] as i32) / gamma[t];
                let defect = (wphi - want).abs() * gamma[t];
                if order[t] <= 7 {
                    assert!(
                        defect < 1e-10,
                        "theta {theta}, tree {t} of order {}: defect {defect:e}",
                        order[t]
                    );
                } else if theta < 1.0 {
                    worst_8 = worst_8.max(defect);
                }
            }
        }
        // Exactly 7 inside the step (at theta = 1 it reproduces the 8th-order step).
        assert!(
            worst_8 > 1e-6,
            "all order-8 conditions hold inside ({worst_8:e})"
        );
    }
}
