//! Validity warnings: where a run leaves the range the minimal-order model was made for.
//!
//! The paper's pad model is a small-motion model of a pad pressed on a disc: its springs are
//! linear, its contacts a compliant spring, its friction a law of the slip speed. A run that
//! rotates a pad by tens of degrees, lifts it by centimetres, hammers it onto the disc at
//! metres per second or loads a contact with many times its preload still integrates, but its
//! numbers no longer describe a brake. [`Validity`] watches the samples and reports, once per
//! kind and element, the first time a limit is passed and the extreme reached:
//!
//! | kind | limit | measured from |
//! |---|---|---|
//! | `rotation` | [`MAX_ROTATION_DEG`] degrees | the body's angle at the first sample |
//! | `displacement` | [`MAX_DISPLACEMENT_FRACTION`] of the body's larger side | the centre at the first sample |
//! | `impact_speed` | [`MAX_IMPACT_SPEED`] m/s | approach speed -dl/dt of the contact point at the first sample back in contact |
//! | `contact_force` | [`MAX_CONTACT_FORCE_P0`] P0 | the contact's normal force N/P0 |

use super::IN_CONTACT_THRESHOLD;
use crate::model::{Model, BODY_DOF};
use crate::run::{Observer, Samples, Stopped};
use crate::text::num;
use serde::Serialize;

/// A body rotated further than this from its start, degrees (sin x = x within 0.5 % there).
pub const MAX_ROTATION_DEG: f64 = 10.0;
/// A body's centre moved further than this fraction of its larger side from its start.
pub const MAX_DISPLACEMENT_FRACTION: f64 = 0.1;
/// A contact re-engaged approaching faster than this, m/s (on the paper's pad, 1 m/s
/// compresses a contact spring by about 0.3 mm, three times the preload's 0.1 mm).
pub const MAX_IMPACT_SPEED: f64 = 1.0;
/// A contact force above this multiple of the preload P0.
pub const MAX_CONTACT_FORCE_P0: f64 = 10.0;

/// One validity warning (summary.json `warnings`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Warning {
    /// `rotation`, `displacement`, `impact_speed` or `contact_force`.
    pub kind: &'static str,
    /// What happened, the extreme reached and the limit, in one sentence.
    pub message: String,
    /// When the limit was first passed, s.
    pub at_s: f64,
}

/// The extreme of one watched quantity and when it first passed its limit.
#[derive(Clone, Copy, Debug, Default)]
struct Watch {
    extreme: f64,
    first: Option<f64>,
}

impl Watch {
    #[inline]
    fn take(&mut self, t: f64, v: f64, limit: f64) {
        if v > self.extreme {
            self.extreme = v;
        }
        if v > limit && self.first.is_none() {
            self.first = Some(t);
        }
    }

    /// [`Watch::take`] of the values `f(raw)` at times `t`, `f` non-decreasing and `top` the
    /// largest raw value (NaN left out, as `take` does): the batch's largest value is
    /// `f(top)`, and the first time past the limit is looked for only when that is past it.
    #[inline]
    fn take_top(
        &mut self,
        t: &[f64],
        raw: impl Iterator<Item = f64>,
        top: f64,
        f: impl Fn(f64) -> f64,
        limit: f64,
    ) {
        let top = f(top);
        if top > self.extreme {
            self.extreme = top;
        }
        if top > limit && self.first.is_none() {
            self.first = raw.zip(t).find(|&(v, _)| f(v) > limit).map(|(_, &t)| t);
        }
    }
}

/// The larger of `m` and `v`, `m` when `v` is NaN (one instruction, `maxsd`).
#[inline(always)]
fn max(m: f64, v: f64) -> f64 {
    if v > m {
        v
    } else {
        m
    }
}

/// Streaming validity watch over a run's samples (an [`Observer`]).
#[derive(Clone, Debug)]
pub struct Validity {
    bodies: Vec<(String, f64)>,
    contacts: Vec<(String, usize, [f64; 2], f64)>,
    start: Option<Vec<f64>>,
    rotation: Vec<Watch>,
    displacement: Vec<Watch>,
    speed: Vec<Watch>,
    force: Vec<Watch>,
    touching: Vec<bool>,
}

impl Validity {
    /// A watch over `model`'s bodies and contacts.
    pub fn new(model: &Model) -> Validity {
        let nb = model.bodies.len();
        let nc = model.contacts.len();
        Validity {
            bodies: model
                .bodies
                .iter()
                .map(|b| (b.name.clone(), 2.0 * b.half_width.max(b.half_height)))
                .collect(),
            contacts: model
                .contacts
                .iter()
                .map(|c| (c.name.clone(), c.body, [c.point.x, c.point.y], c.face.normal))
                .collect(),
            start: None,
            rotation: vec![Watch::default(); nb],
            displacement: vec![Watch::default(); nb],
            speed: vec![Watch::default(); nc],
            force: vec![Watch::default(); nc],
            touching: vec![true; nc],
        }
    }

    /// One sample (as a batch of one).
    fn take(&mut self, t: f64, state: &[f64], forces: &[f64]) {
        self.take_all(&Samples {
            t: std::slice::from_ref(&t),
            states: state,
            forces,
            dim: state.len(),
            nc: forces.len(),
        });
    }

    /// Consecutive samples, one body and one contact at a time, each watch from the batch's
    /// largest value (as sample by sample: the same extremes and first times).
    fn take_all(&mut self, s: &Samples<'_>) {
        if s.is_empty() {
            return;
        }
        let start = self.start.get_or_insert_with(|| s.state(0).to_vec());
        let states = || s.states.chunks_exact(s.dim);
        for (b, &(_, size)) in self.bodies.iter().enumerate() {
            let o = BODY_DOF * b;
            let (x0, y0, a0) = (start[o], start[o + 1], start[o + 2]);
            let turn = |y: &[f64]| (y[o + 2] - a0).abs();
            let delta = |y: &[f64]| (y[o] - x0, y[o + 1] - y0);
            // One pass: the largest turn, the largest squared distance, any NaN square.
            let (mut turned, mut top, mut nan) = (f64::NEG_INFINITY, f64::NEG_INFINITY, false);
            for y in states() {
                turned = max(turned, turn(y));
                let (dx, dy) = delta(y);
                let q = dx * dx + dy * dy;
                top = max(top, q);
                nan |= q != q;
            }
            let turns = states().map(turn);
            self.rotation[b].take_top(s.t, turns, turned, f64::to_degrees, MAX_ROTATION_DEG);
            moved(&mut self.displacement[b], s, delta, (top, nan), size);
        }
        let nc = s.nc;
        for (j, &(_, b, p, normal)) in self.contacts.iter().enumerate() {
            let column = || s.forces.chunks_exact(nc).map(|f| f[j]);
            // One pass: the largest force and whether the contact re-engages (rare).
            let was = self.touching[j];
            let (mut top, mut prev, mut engages) = (f64::NEG_INFINITY, was, false);
            for f in column() {
                top = max(top, f);
                let touching = f > IN_CONTACT_THRESHOLD;
                engages |= touching & !prev;
                prev = touching;
            }
            self.touching[j] = prev;
            self.force[j].take_top(s.t, column(), top, |f| f, MAX_CONTACT_FORCE_P0);
            if engages {
                // The approach speed at the re-engagements only.
                let mut prev = was;
                for ((f, &t), y) in column().zip(s.t).zip(states()) {
                    let touching = f > IN_CONTACT_THRESHOLD;
                    if touching && !prev {
                        let st = &y[BODY_DOF * b..BODY_DOF * (b + 1)];
                        let (sin, cos) = st[2].sin_cos();
                        let rx = cos * p[0] - sin * p[1];
                        let vy = st[4] + st[5] * rx;
                        self.speed[j].take(t, -normal * vy, MAX_IMPACT_SPEED);
                    }
                    prev = touching;
                }
            }
        }
    }

    /// The warnings of the run so far, ordered by time (then kind and element).
    pub fn warnings(&self) -> Vec<Warning> {
        let mut w = Vec::new();
        for (b, (name, size)) in self.bodies.iter().enumerate() {
            if let Some(at) = self.rotation[b].first {
                w.push(Warning {
                    kind: "rotation",
                    message: format!(
                        "body `{name}` rotates by up to {} degrees from its start (limit {}): outside the small-rotation range of the model",
                        num(self.rotation[b].extreme, 3),
                        num(MAX_ROTATION_DEG, 3)
                    ),
                    at_s: at,
                });
            }
            if let Some(at) = self.displacement[b].first {
                let e = self.displacement[b].extreme;
                w.push(Warning {
                    kind: "displacement",
                    message: format!(
                        "body `{name}` moves by up to {} m from its start, {} % of its size {} m (limit {} %): outside the small-motion range of the model",
                        num(e * size, 3),
                        num(100.0 * e, 3),
                        num(*size, 3),
                        num(100.0 * MAX_DISPLACEMENT_FRACTION, 3)
                    ),
                    at_s: at,
                });
            }
        }
        for (j, (name, ..)) in self.contacts.iter().enumerate() {
            if let Some(at) = self.speed[j].first {
                w.push(Warning {
                    kind: "impact_speed",
                    message: format!(
                        "contact `{name}` re-engages at up to {} m/s (limit {} m/s): the compliant contact spring is not an impact model",
                        num(self.speed[j].extreme, 3),
                        num(MAX_IMPACT_SPEED, 3)
                    ),
                    at_s: at,
                });
            }
            if let Some(at) = self.force[j].first {
                w.push(Warning {
                    kind: "contact_force",
                    message: format!(
                        "contact `{name}` carries up to {} P0 (limit {} P0): far beyond the preload the contact stiffness describes",
                        num(self.force[j].extreme, 3),
                        num(MAX_CONTACT_FORCE_P0, 3)
                    ),
                    at_s: at,
                });
            }
        }
        w.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        w
    }
}

/// The displacement watch `w` of a body of size `size` over the batch `s`, `delta` its
/// centre's (dx, dy) from the start in a state and `(top, nan)` the batch's largest squared
/// distance and whether one is NaN: the hypot only for the samples that can be the batch's
/// farthest (within 1e-9 of its largest square: the squares' root and the hypot differ by a
/// few ulps) or pass the limit first, and for every sample of a batch with a NaN square or
/// squares below 1e-280 (their rounding).
fn moved(
    w: &mut Watch,
    s: &Samples<'_>,
    delta: impl Fn(&[f64]) -> (f64, f64),
    (top, nan): (f64, bool),
    size: f64,
) {
    let reach = w.extreme * size;
    if !nan && reach >= 1e-140 && top <= reach * reach * (1.0 - 1e-9) {
        return; // no sample moves past the extreme (nor, then, past the limit)
    }
    let mut near = top * (1.0 - 1e-9);
    if nan || top < 1e-280 {
        near = f64::NEG_INFINITY;
    }
    let limit = MAX_DISPLACEMENT_FRACTION * size;
    if w.first.is_none() {
        near = near.min(limit * limit * (1.0 - 1e-9));
    }
    for (y, &t) in s.states.chunks_exact(s.dim).zip(s.t) {
        let (dx, dy) = delta(y);
        if !(dx * dx + dy * dy < near) {
            w.take(t, dx.hypot(dy) / size, MAX_DISPLACEMENT_FRACTION);
        }
    }
}

impl Observer for Validity {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.take(t, state, forces);
        Ok(())
    }

    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        self.take_all(s);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pad() -> Model {
        crate::scene::Scene::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenes/paper/case3.toml"
        )))
        .unwrap()
        .model
    }

    #[test]
    fn each_limit_warns_once_with_its_first_time_and_extreme() {
        let model = pad();
        let mut v = Validity::new(&model);
        let mut s = vec![0.0; BODY_DOF];
        let f = [1.0, 1.0];
        v.take(0.0, &s, &f);
        assert!(v.warnings().is_empty());
        // 5 degrees, 1 cm (10 % of 0.1 m is the limit): no warning.
        s[2] = 5f64.to_radians();
        s[1] = 0.009;
        v.take(1.0, &s, &f);
        assert!(v.warnings().is_empty());
        s[2] = 12f64.to_radians();
        v.take(2.0, &s, &f);
        s[2] = 20f64.to_radians();
        s[1] = 0.02;
        v.take(3.0, &s, &[0.0, 11.0]);
        // Back in contact approaching at 2 m/s (pad moving down onto the top face).
        s[4] = -2.0;
        s[5] = 0.0;
        v.take(4.0, &s, &[0.5, 1.0]);
        let w = v.warnings();
        let kinds: Vec<_> = w.iter().map(|w| (w.kind, w.at_s)).collect();
        assert_eq!(
            kinds,
            [
                ("rotation", 2.0),
                ("displacement", 3.0),
                ("contact_force", 3.0),
                ("impact_speed", 4.0)
            ]
        );
        assert!(w[0].message.contains("20 degrees"), "{}", w[0].message);
        assert!(w[3].message.contains("2 m/s"), "{}", w[3].message);
    }

    /// The watches of `v` as bits: (extreme, first) of each kind and element.
    fn watches(v: &Validity) -> Vec<(u64, Option<u64>)> {
        [&v.rotation, &v.displacement, &v.speed, &v.force]
            .iter()
            .flat_map(|w| w.iter())
            .map(|w| (w.extreme.to_bits(), w.first.map(f64::to_bits)))
            .collect()
    }

    #[test]
    fn batches_give_the_extremes_and_first_times_of_one_sample_at_a_time() {
        let model = pad();
        // A growing oscillation that drifts, tilts past 10 degrees, moves past 1 cm, loads a
        // contact past 10 P0 and lifts both off and back, re-engaging faster than 1 m/s.
        let n = 4000;
        let (mut t, mut states, mut forces) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let x = i as f64 * 1e-3;
            let a = 1e-4 * (1.0 + x) * (1.0 + x);
            t.push(x * 1e-2);
            states.extend([
                a * (7.0 * x).sin() + 1e-3 * x,
                0.03565 + 10.0 * a * (5.0 * x).cos(),
                0.1 * a * (11.0 * x).sin() * 1e3,
                a * (7.0 * x).cos(),
                -1e3 * a * (5.0 * x).sin(),
                a * (11.0 * x).cos(),
            ]);
            forces.extend([
                0.5 + 2.0 * (1.0 + x) * (13.0 * x).sin(),
                0.5 - 0.6 * (17.0 * x).cos(),
            ]);
        }
        let mut one = Validity::new(&model);
        for i in 0..n {
            one.take(t[i], &states[6 * i..6 * i + 6], &forces[2 * i..2 * i + 2]);
        }
        let mut kinds: Vec<_> = one.warnings().iter().map(|w| w.kind).collect();
        kinds.sort();
        kinds.dedup();
        assert_eq!(
            kinds,
            ["contact_force", "displacement", "impact_speed", "rotation"],
            "{:?}",
            one.warnings()
        );
        for size in [2, 7, 16, 64, 333] {
            let mut batched = Validity::new(&model);
            for from in (0..n).step_by(size) {
                let to = (from + size).min(n);
                batched.take_all(&Samples {
                    t: &t[from..to],
                    states: &states[6 * from..6 * to],
                    forces: &forces[2 * from..2 * to],
                    dim: 6,
                    nc: 2,
                });
            }
            assert_eq!(watches(&batched), watches(&one), "batches of {size}");
        }
        // One at a time as before this batched path: hypot of each sample, to_degrees of each.
        let (mut rot, mut disp) = (Watch::default(), Watch::default());
        let size = 2.0 * model.bodies[0].half_width.max(model.bodies[0].half_height);
        for i in 0..n {
            let (y, y0) = (&states[6 * i..6 * i + 6], &states[..6]);
            rot.take(t[i], (y[2] - y0[2]).abs().to_degrees(), MAX_ROTATION_DEG);
            let d = (y[0] - y0[0]).hypot(y[1] - y0[1]) / size;
            disp.take(t[i], d, MAX_DISPLACEMENT_FRACTION);
        }
        let bits = |w: &Watch| (w.extreme.to_bits(), w.first.map(f64::to_bits));
        assert_eq!(bits(&one.rotation[0]), bits(&rot));
        assert_eq!(bits(&one.displacement[0]), bits(&disp));
    }
}
