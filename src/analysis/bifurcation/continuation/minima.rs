//! The per-period minima that define the non-smooth bifurcations of a cycle branch: each
//! contact's smallest normal force (grazing: it reaches the contact-loss threshold) and
//! smallest slip speed (stick onset: it reaches zero), each refined inside the output step
//! where it falls by a finer run from the sample before it and a parabola through the
//! three finest samples about the minimum.

use crate::analysis::cycle::ModelFlow;
use crate::run::Observer;

/// Samples per period of the coarse search.
pub const SAMPLES: usize = 1000;
/// Finer samples per coarse step in the refinement.
const REFINE: usize = 200;

/// The smallest value of one quantity over a period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Minimum {
    pub value: f64,
    /// Time from the section, s.
    pub t: f64,
    /// Bound on the error of `value`: the parabola's correction of the finest sample.
    pub error: f64,
}

/// Per contact (model order): the minimum normal force N/P0 and the minimum slip speed
/// (m/s, signed along the disc's motion: positive while the disc slides past the contact).
#[derive(Clone, Debug, PartialEq)]
pub struct Minima {
    pub force: Vec<Minimum>,
    pub slip: Vec<Minimum>,
}

/// Keeps every sample (time, full state, forces).
#[derive(Default)]
struct Keep(Vec<(f64, Vec<f64>, Vec<f64>)>);

impl Observer for Keep {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.0.push((t, state.to_vec(), forces.to_vec()));
        Ok(())
    }
}

/// The quantity `q` of contact `j`: 0 the normal force, 1 the slip speed.
fn value(flow: &ModelFlow, q: usize, j: usize, state: &[f64], forces: &[f64]) -> f64 {
    if q == 0 {
        forces[j]
    } else {
        flow.slip(j, state) * flow.model.disc_speed.signum()
    }
}

/// Index of the smallest value among `v` (the first of equal ones).
fn argmin(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |b, i| if v[i] < v[b] { i } else { b })
}

/// Vertex of the parabola through (-h, a), (0, b), (h, c): the value there and its offset.
fn vertex(a: f64, b: f64, c: f64, h: f64) -> (f64, f64) {
    let curv = a - 2.0 * b + c;
    if !(curv > 0.0) {
        return (b, 0.0);
    }
    let off = 0.5 * h * (a - c) / curv;
    (b - (a - c) * (a - c) / (8.0 * curv), off)
}

/// The minima over one period of the orbit through the reduced state `y0` with period `t`.
pub fn period_minima(flow: &ModelFlow, y0: &[f64], t: f64) -> Result<Minima, String> {
    let dt = t / SAMPLES as f64;
    let mut keep = Keep::default();
    flow.observe(y0, t - 0.5 * dt, dt, &mut keep)
        .map_err(|e| e.to_string())?;
    let coarse = keep.0;
    if coarse.len() < 3 {
        return Err("too few samples over the period".into());
    }
    let nc = flow.model.contacts.len();
    let mut out = Minima {
        force: Vec::with_capacity(nc),
        slip: Vec::with_capacity(nc),
    };
    for q in 0..2 {
        for j in 0..nc {
            let v: Vec<f64> = coarse
                .iter()
                .map(|(_, s, f)| value(flow, q, j, s, f))
                .collect();
            let k = argmin(&v);
            // The finer run starts one coarse step before the minimum (periodically).
            let before = (k + coarse.len() - 1) % coarse.len();
            let (t0, s0, _) = &coarse[before];
            let t0 = if before > k { t0 - t } else { *t0 };
            let y = flow.reduce(s0);
            let h = dt / REFINE as f64;
            let mut fine = Keep::default();
            flow.observe(&y, 2.0 * dt + 0.5 * h, h, &mut fine)
                .map_err(|e| e.to_string())?;
            let w: Vec<f64> = fine
                .0
                .iter()
                .map(|(_, s, f)| value(flow, q, j, s, f))
                .collect();
            let i = argmin(&w).clamp(1, w.len().saturating_sub(2).max(1));
            let (m, off) = if w.len() >= 3 {
                vertex(w[i - 1], w[i], w[i + 1], h)
            } else {
                (w[i], 0.0)
            };
            let best = w[i].min(v[k]);
            let at = (t0 + fine.0[i].0 + off).rem_euclid(t);
            let min = Minimum {
                value: m.min(best),
                t: at,
                error: (best - m).abs(),
            };
            if q == 0 {
                out.force.push(min);
            } else {
                out.slip.push(min);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::vertex;

    #[test]
    fn the_vertex_of_a_parabola_is_exact() {
        // y = 2 (x - 0.3)^2 + 1 sampled at -1, 0, 1.
        let f = |x: f64| 2.0 * (x - 0.3) * (x - 0.3) + 1.0;
        let (m, off) = vertex(f(-1.0), f(0.0), f(1.0), 1.0);
        assert!((m - 1.0).abs() < 1e-14 && (off - 0.3).abs() < 1e-14, "{m} {off}");
        // A flat or concave triple keeps the middle sample.
        assert_eq!(vertex(1.0, 1.0, 1.0, 1.0), (1.0, 0.0));
    }
}
