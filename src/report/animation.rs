//! The [`Frames`] observer: a bounded, decimated record of a run's body poses and contact
//! forces for the report's animation of the pad on the disc, and its JSON for the page.

use crate::analysis::IN_CONTACT_THRESHOLD;
use crate::model::{Anchor, Model, BODY_DOF};
use crate::run::Observer;
use serde_json::{json, Value};

/// Most frames an animation keeps (case 1's 0.3 s at 1 us: every 38th sample; about
/// 0.5 MB of JSON for one pad).
pub const MAX_FRAMES: u64 = 8000;
/// The largest exaggerated displacement is drawn as about this fraction of the largest
/// body's width.
const SHOWN_FRACTION: f64 = 0.15;

/// Every `stride`-th sample's time, pose displacements (x, y, theta of each body from the
/// first sample) and contact forces N/P0, at most [`MAX_FRAMES`] + 1 frames.
#[derive(Clone, Debug)]
pub struct Frames {
    stride: u64,
    k: u64,
    rest: Vec<f64>,
    t: Vec<f64>,
    dq: Vec<f64>,
    n: Vec<f64>,
}

impl Frames {
    /// For a run of `samples` output samples.
    pub fn new(samples: u64) -> Frames {
        Frames {
            stride: samples.div_ceil(MAX_FRAMES).max(1),
            k: 0,
            rest: Vec::new(),
            t: Vec::new(),
            dq: Vec::new(),
            n: Vec::new(),
        }
    }

    /// Frames kept.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether no frame was kept.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Output samples between two frames.
    pub fn stride(&self) -> u64 {
        self.stride
    }

    /// The largest displacement of any body point over the frames, m (translation plus
    /// rotation times the half diagonal).
    fn max_displacement(&self, model: &Model) -> f64 {
        let nb = model.bodies.len();
        let mut m: f64 = 0.0;
        for f in self.dq.chunks(3 * nb) {
            for (b, d) in model.bodies.iter().zip(f.chunks(3)) {
                let r = b.half_width.hypot(b.half_height);
                m = m.max(d[0].abs() + d[1].abs() + d[2].abs() * r);
            }
        }
        m
    }

    /// The displacement scale of the drawing: a 1-2-5 number making the largest
    /// displacement about `SHOWN_FRACTION` of the widest body, never below 1.
    pub fn exaggeration(&self, model: &Model) -> f64 {
        let d = self.max_displacement(model);
        let w = model
            .bodies
            .iter()
            .map(|b| 2.0 * b.half_width)
            .fold(0.0, f64::max);
        if d <= 0.0 || w <= 0.0 {
            return 1.0;
        }
        nice_floor(SHOWN_FRACTION * w / d).max(1.0)
    }

    /// The page's data: geometry, rest poses, exaggeration and the frames. Numbers keep
    /// five significant digits (displacements are relative to the rest pose, so the
    /// exaggerated drawing stays exact to that precision).
    pub fn to_json(&self, model: &Model) -> Value {
        let v2 = |p: nalgebra::Vector2<f64>| json!([p.x, p.y]);
        let bodies: Vec<Value> = model
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| {
                json!({"name": b.name, "hw": b.half_width, "hh": b.half_height,
                       "rest": self.rest.get(BODY_DOF * i..BODY_DOF * i + 3).unwrap_or(&[0.0; 3])})
            })
            .collect();
        let springs: Vec<Value> = model
            .springs
            .iter()
            .map(|s| {
                let anchor = match &s.anchor {
                    Anchor::Ground(p) => json!({"ground": v2(*p)}),
                    Anchor::Body { body, point } => json!({"body": body, "point": v2(*point)}),
                };
                json!({"name": s.name, "body": s.body, "point": v2(s.point), "anchor": anchor})
            })
            .collect();
        let contacts: Vec<Value> = model
            .contacts
            .iter()
            .map(|c| {
                json!({"name": c.name, "body": c.body, "point": v2(c.point),
                       "level": c.face.level, "normal": c.face.normal})
            })
            .collect();
        json!({
            "bodies": bodies,
            "springs": springs,
            "contacts": contacts,
            "disc_speed": model.disc_speed,
            "threshold": IN_CONTACT_THRESHOLD,
            "exaggeration": self.exaggeration(model),
            "stride": self.stride,
            "t": round(&self.t),
            "dq": round(&self.dq),
            "n": round(&self.n),
        })
    }
}

/// Frames of the dominant mode's animation over one cycle.
pub const MODE_FRAMES: usize = 48;

/// The dominant mode of `an` (the fastest-growing; the slowest-decaying when stable) for the
/// animation: its shape about the equilibrium over one cycle ([`MODE_FRAMES`] phases; one
/// frame, the static displacement, for a real mode), scaled as the mode-shape figure is
/// (`crate::report::modes::amplitude`). `None` without a mode or a shape.
pub fn mode_json(model: &Model, an: &crate::analysis::stability::Analysis) -> Option<Value> {
    let (i, m) = an
        .modes
        .iter()
        .enumerate()
        .filter(|(_, m)| !m.shape.is_empty())
        .fold(None, |b: Option<(usize, &crate::analysis::stability::Mode)>, (i, m)| match b {
            Some((_, bm)) if bm.growth_rate >= m.growth_rate => b,
            _ => Some((i, m)),
        })?;
    let a = crate::report::modes::amplitude(model, &m.shape);
    let rest = crate::report::modes::equilibrium_poses(model, an);
    let phases = if m.frequency_hz > 0.0 { MODE_FRAMES } else { 1 };
    let mut dq = Vec::with_capacity(phases * rest.len());
    for p in 0..phases {
        let phi = std::f64::consts::TAU * p as f64 / phases as f64;
        dq.extend(
            crate::report::modes::displacement(model, &m.shape, phi)
                .iter()
                .map(|d| a * d),
        );
    }
    Some(json!({
        "index": i,
        "frequency_hz": m.frequency_hz,
        "growth_rate": m.growth_rate,
        "unstable": an.unstable && m.growth_rate > 0.0,
        "amplitude": a,
        "rest": round(&rest),
        "dq": round(&dq),
        "n": round(&an.contact_forces),
    }))
}

/// `x` to five significant digits (shorter JSON, same drawing).
fn round(xs: &[f64]) -> Vec<f64> {
    xs.iter()
        .map(|&x| {
            if x == 0.0 || !x.is_finite() {
                0.0
            } else {
                format!("{x:.4e}").parse().unwrap_or(x)
            }
        })
        .collect()
}

/// The largest of 1, 2, 5 times a power of ten not above `x` (> 0).
fn nice_floor(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|v| *v <= x * (1.0 + 1e-12))
        .unwrap_or(p)
}

impl Observer for Frames {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        if self.k == 0 {
            self.rest = state.to_vec();
        }
        if self.k.is_multiple_of(self.stride) {
            self.t.push(t);
            for (b, r) in state.chunks(BODY_DOF).zip(self.rest.chunks(BODY_DOF)) {
                self.dq.extend([b[0] - r[0], b[1] - r[1], b[2] - r[2]]);
            }
            self.n.extend_from_slice(forces);
        }
        self.k += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_numbers_round_down_to_1_2_5() {
        assert_eq!(nice_floor(7.3), 5.0);
        assert_eq!(nice_floor(19.0), 10.0);
        assert_eq!(nice_floor(2.0), 2.0);
        assert_eq!(nice_floor(0.031), 0.02);
        assert_eq!(nice_floor(4400.0), 2000.0);
    }

    #[test]
    fn frames_are_bounded_and_start_at_rest() {
        let mut f = Frames::new(300_001);
        let state = [0.0; BODY_DOF];
        for k in 0..300_001u64 {
            let mut s = state;
            s[0] = k as f64 * 1e-9;
            f.sample(k as f64 * 1e-6, &s, &[1.0, 0.5]).unwrap();
        }
        assert!(f.len() as u64 <= MAX_FRAMES + 1, "{} frames", f.len());
        assert!(f.len() as u64 >= MAX_FRAMES / 2);
        assert_eq!(f.dq[0], 0.0);
        assert_eq!(f.n.len(), 2 * f.len());
    }
}
