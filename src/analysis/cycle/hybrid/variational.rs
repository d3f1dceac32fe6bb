//! A segment's sensitivity by its variational equations: the state and the matrix
//! Phi = d y(t) / d y(0) integrated together, dPhi/dt = J(y) Phi, with J the mode's exact
//! Jacobian (dual numbers over the element laws, [`crate::mechanics::System::jacobian`]). A stick-slip law's
//! field has no dual form: its J is central differences of the field itself (not of flows).
//!
//! Phi is carried scaled, W = l S^-1 Phi S (S the components' scales, l the length scale),
//! so its entries are O(l) like the positions and one scalar tolerance controls both.

use super::{Hybrid, Mode, FD_STEP};
use crate::model::BODY_DOF;
use crate::ode::{Dop853, Stepper};
use nalgebra::{DMatrix, SVector};
use std::time::Instant;

impl Hybrid<'_> {
    /// Sensitivity of the frozen-`mode` flow over `t` from the full state `y` (reduced
    /// coordinates), by the variational equations (module docs).
    pub fn segment_variational(
        &self,
        y: &[f64],
        mode: &Mode,
        t: f64,
    ) -> Result<DMatrix<f64>, String> {
        let n = self.flow.dim_red();
        if t <= 0.0 {
            return Ok(DMatrix::identity(n, n));
        }
        // The augmented dimension N + N^2 as a second constant (no const expressions).
        match y.len() / BODY_DOF {
            1 => self.variational_n::<{ BODY_DOF }, { BODY_DOF * (1 + BODY_DOF) }>(y, mode, t),
            2 => self.variational_n::<{ 2 * BODY_DOF }, { 2 * BODY_DOF * (1 + 2 * BODY_DOF) }>(
                y, mode, t,
            ),
            3 => self.variational_n::<{ 3 * BODY_DOF }, { 3 * BODY_DOF * (1 + 3 * BODY_DOF) }>(
                y, mode, t,
            ),
            4 => self.variational_n::<{ 4 * BODY_DOF }, { 4 * BODY_DOF * (1 + 4 * BODY_DOF) }>(
                y, mode, t,
            ),
            b => Err(format!(
                "{b} bodies: the hybrid flow handles 1 to {}",
                super::MAX_HYBRID_BODIES
            )),
        }
    }

    /// Scale of each full-state component: the reduced scales, 1 for locked components
    /// (whose rows of J are zero, so their scale does not enter).
    fn full_scale(&self, len: usize) -> Vec<f64> {
        let s = self.flow.scale_red();
        let nc = self.flow.coords.len();
        let mut full = vec![1.0; len];
        for (i, &(b, k)) in self.flow.coords.iter().enumerate() {
            full[BODY_DOF * b + k] = s[i];
            full[BODY_DOF * b + 3 + k] = s[nc + i];
        }
        full
    }

    /// The full Jacobian of the field in `mode` at `y`: exact without a stick-slip law, else
    /// central differences of the field (steps FD_STEP x scale).
    pub fn mode_jacobian(&self, y: &[f64], mode: &Mode) -> DMatrix<f64> {
        if self.law.is_none() {
            return self.sys.jacobian(y, &mode.engaged);
        }
        let n = y.len();
        let s = self.full_scale(n);
        let mut j = DMatrix::zeros(n, n);
        let (mut p, mut q) = (y.to_vec(), y.to_vec());
        let (mut fp, mut fq) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..n {
            let h = FD_STEP * s[c];
            p[c] = y[c] + h;
            q[c] = y[c] - h;
            self.rhs(&p, mode, &mut fp);
            self.rhs(&q, mode, &mut fq);
            for r in 0..n {
                j[(r, c)] = (fp[r] - fq[r]) / (p[c] - q[c]);
            }
            p[c] = y[c];
            q[c] = y[c];
        }
        j
    }

    fn variational_n<const N: usize, const A: usize>(
        &self,
        y: &[f64],
        mode: &Mode,
        t_end: f64,
    ) -> Result<DMatrix<f64>, String> {
        let s = self.full_scale(N);
        let l = super::super::model_flow::length_scale(&self.flow.model);
        let mut z0 = SVector::<f64, A>::zeros();
        z0.as_mut_slice()[..N].copy_from_slice(y);
        for i in 0..N {
            z0[N + i * N + i] = l;
        }
        let mut f = |_t: f64, z: &SVector<f64, A>| {
            let (yy, w) = z.as_slice().split_at(N);
            let mut dz = SVector::<f64, A>::zeros();
            let (dy, dw) = dz.as_mut_slice().split_at_mut(N);
            self.rhs(yy, mode, dy);
            let j = self.mode_jacobian(yy, mode);
            // dW/dt = (S^-1 J S) W, W column-major (column c at w[c N .. c N + N]).
            for r in 0..N {
                for k in 0..N {
                    let a = j[(r, k)] * s[k] / s[r];
                    if a == 0.0 {
                        continue;
                    }
                    for c in 0..N {
                        dw[c * N + r] += a * w[c * N + k];
                    }
                }
            }
            dz
        };
        let mut st = Dop853::new(0.0, z0, self.opts.clone());
        let mut steps = 0u64;
        while st.t() < t_end {
            st.step(&mut f, t_end).map_err(|e| {
                format!(
                    "the variational equations failed at t = {:.6e} s: {e:?}",
                    st.t()
                )
            })?;
            steps += 1;
            if steps % 256 == 0 && self.deadline.is_some_and(|d| Instant::now() > d) {
                return Err("the wall-time budget ran out inside a flow".into());
            }
        }
        // Reduced rows and columns of Phi = S W S^-1 / l.
        let w = &st.y().as_slice()[N..];
        let nc = self.flow.coords.len();
        let idx: Vec<usize> = (0..2 * nc)
            .map(|i| {
                let (b, k) = self.flow.coords[i % nc];
                BODY_DOF * b + k + if i < nc { 0 } else { 3 }
            })
            .collect();
        let sr = self.flow.scale_red();
        let mut m = DMatrix::zeros(2 * nc, 2 * nc);
        for (i, &r) in idx.iter().enumerate() {
            for (j, &c) in idx.iter().enumerate() {
                // Phi_rc = s_r W_rc / (s_c l); reduced scales equal the full ones here.
                m[(i, j)] = sr[i] * w[c * N + r] / (sr[j] * l);
            }
        }
        Ok(m)
    }

    /// Error bound of a segment sensitivity's entries (scaled) by the variational
    /// equations: the integration's tolerance per unit entry, plus the central differences'
    /// truncation (FD_STEP^2) where J is not exact.
    pub fn variational_error(&self) -> f64 {
        let l = super::super::model_flow::length_scale(&self.flow.model);
        let fd = if self.law.is_some() { FD_STEP * FD_STEP } else { 0.0 };
        self.opts.rtol + self.opts.atol / l + fd
    }
}

