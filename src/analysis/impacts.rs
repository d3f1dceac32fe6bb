//! Hammering diagnostics: the impacts of each contact, counted from the streamed samples.
//!
//! A contact is **separated** while its normal force N/P0 is at or below
//! [`IN_CONTACT_THRESHOLD`] (the threshold of the in-contact fraction) and in contact above
//! it. An **impact** is a re-contact after a separation of at least [`MIN_SEPARATION`]
//! seconds (separation and re-contact instants interpolated linearly in N between samples);
//! a shorter separation is chatter and continues the contact episode. A contact separated at
//! the first counted sample is separated since then, so a mass dropped onto the disc impacts.
//!
//! - **Impact speed**: the approach speed `-dl/dt` of the contact point along the face normal
//!   at the instant the contact spring reaches its free length (l = L), where the contact
//!   force starts (N/P0 crosses the threshold a little later, at compression 1e-3 P0/k). It
//!   is taken from the state at the last samples on the free side, not from the sample
//!   resolution: with `l_p`, `v_p` the spring length and its rate at the last sample before
//!   l < L and `a_p` the rate's backward difference from the sample before that, the
//!   crossing is `l_p + v_p s + a_p s^2 / 2 = L`, and the speed `-(v_p + a_p s)`
//!   (a quadratic extrapolation from the free side: exact for a free flight at constant
//!   acceleration, O(dt^2) otherwise).
//! - **Peak force** per impact: the largest N/P0 of the contact episode the impact starts
//!   (until the next separation), refined by a parabola through the largest sample and its
//!   two neighbours.
//! - **Time between impacts**: mean and standard deviation of the intervals between
//!   successive impact instants (the l = L crossings).
//! - **Rate**: impacts per second of the counted time span (first to last counted sample).

use super::IN_CONTACT_THRESHOLD;
use crate::model::{Model, BODY_DOF};
use crate::run::Samples;
use nalgebra::Vector2;
use serde::Serialize;

/// Shortest separation (s) whose re-contact counts as an impact: 10 us, a hundredth of the
/// paper pad's contact period (about 1.8 ms) and ten default output steps, so that a
/// smooth switch's chatter about the threshold is not counted.
pub const MIN_SEPARATION: f64 = 1.0e-5;

/// The impacts of one contact over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ImpactStats {
    pub count: u64,
    /// Impacts per second of the counted time.
    pub rate_per_s: f64,
    /// Approach speed at re-contact, m/s (left out of the JSON without impacts).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_mean: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_max: Option<f64>,
    /// Peak N/P0 of each impact's contact episode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_force_mean: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_force_max: Option<f64>,
    /// Time between successive impacts, s: mean and standard deviation (left out below two).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval_mean_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval_std_s: Option<f64>,
}

/// One contact's geometry, as the kinematics of the spring length need it.
#[derive(Clone, Copy, Debug)]
struct Geometry {
    body: usize,
    point: Vector2<f64>,
    level: f64,
    normal: f64,
    free_length: f64,
}

impl Geometry {
    /// Spring length l and its rate dl/dt at `state` (the face-normal distance of the contact
    /// point and its velocity, as the mechanics compute them).
    fn kinematics(&self, state: &[f64]) -> (f64, f64) {
        let o = BODY_DOF * self.body;
        let (s, c) = state[o + 2].sin_cos();
        let rx = c * self.point.x - s * self.point.y;
        let py = state[o + 1] + s * self.point.x + c * self.point.y;
        (
            self.normal * (py - self.level),
            self.normal * (state[o + 4] + state[o + 5] * rx),
        )
    }
}

/// Per-contact tracking state.
#[derive(Clone, Copy, Debug, Default)]
struct Track {
    /// Whether the last sample was in contact (N/P0 above the threshold).
    touching: bool,
    /// When the current separation began (interpolated), if separated.
    lost_at: Option<f64>,
    /// The last l = L crossing (time, approach speed) since the separation began.
    touch: Option<(f64, f64)>,
    /// The current episode is an impact's: its peak sample and neighbours.
    in_impact: bool,
    peak: f64,
    peak_left: f64,
    peak_right: Option<f64>,
    /// Previous samples: time, force, spring length and rate (two back for the rate's slope).
    prev: Option<(f64, f64, f64, f64)>,
    prev2: Option<(f64, f64)>,
    /// Sums over impacts.
    count: u64,
    speed_sum: f64,
    speed_max: f64,
    /// Closed impact episodes, the sum and largest of their peaks.
    peaks: u64,
    peak_sum: f64,
    peak_max: f64,
    last_impact: Option<f64>,
    intervals: u64,
    interval_sum: f64,
    interval_sq: f64,
}

/// Streaming impact tracker of every contact of a model (fed by `Statistics`).
#[derive(Clone, Debug)]
pub struct Impacts {
    geometry: Vec<Geometry>,
    tracks: Vec<Track>,
    first: Option<f64>,
    last: f64,
}

impl Impacts {
    /// A tracker of `model`'s contacts.
    pub fn new(model: &Model) -> Impacts {
        Impacts {
            geometry: model
                .contacts
                .iter()
                .map(|c| Geometry {
                    body: c.body,
                    point: c.point,
                    level: c.face.level,
                    normal: c.face.normal,
                    free_length: c.spring.free_length,
                })
                .collect(),
            tracks: vec![Track::default(); model.contacts.len()],
            first: None,
            last: 0.0,
        }
    }

    /// Take one sample: time, state (6 per body) and contact forces N/P0.
    pub fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) {
        let first = self.first.is_none();
        if first {
            self.first = Some(t);
        }
        self.last = t;
        for ((g, tr), &f) in self.geometry.iter().zip(&mut self.tracks).zip(forces) {
            tr.take(g, t, f, state, first);
        }
    }

    /// Take consecutive samples, one contact at a time (each contact's track is its own).
    pub fn samples(&mut self, s: &Samples<'_>) {
        let Some(&last) = s.t.last() else { return };
        let first = self.first.is_none();
        if first {
            self.first = Some(s.t[0]);
        }
        self.last = last;
        let (n, nc) = (s.len(), s.nc);
        for (j, (g, tr)) in self.geometry.iter().zip(&mut self.tracks).enumerate() {
            let force = |i: usize| s.forces[i * nc + j];
            let mut i = 0;
            while i < n {
                let first = first && i == 0;
                if !(tr.touching && force(i) > IN_CONTACT_THRESHOLD && !first) {
                    tr.take(g, s.t[i], force(i), s.state(i), first);
                    i += 1;
                    continue;
                }
                // A run of samples in contact after one in contact.
                let mut k = i + 1;
                while k < n && force(k) > IN_CONTACT_THRESHOLD {
                    k += 1;
                }
                tr.stay(&s.t[i..k], |m| force(i + m));
                i = k;
            }
        }
    }

    /// Forget the impacts counted so far but keep every contact's state (in contact or since
    /// when separated, the last samples): the statistics of a window that starts at `t`,
    /// primed by what came before it (one period of a cycle, after a period of priming).
    pub fn restart_counts(&mut self, t: f64) {
        for tr in &mut self.tracks {
            *tr = Track {
                touching: tr.touching,
                lost_at: tr.lost_at,
                touch: tr.touch,
                in_impact: tr.in_impact,
                peak: tr.peak,
                peak_left: tr.peak_left,
                peak_right: tr.peak_right,
                prev: tr.prev,
                prev2: tr.prev2,
                ..Track::default()
            };
        }
        // Before any sample there is nothing to keep: the next sample starts the window.
        if self.first.is_some() {
            self.first = Some(t);
            self.last = t;
        }
    }

    /// Impact statistics of each contact, in model order.
    pub fn stats(&self) -> Vec<ImpactStats> {
        let span = self.first.map_or(0.0, |f| self.last - f);
        self.tracks.iter().map(|tr| tr.stats(span)).collect()
    }
}

/// Linear interpolation of the time where `f` crosses the threshold between two samples.
fn crossing(t0: f64, f0: f64, t1: f64, f1: f64) -> f64 {
    if f1 == f0 {
        return t1;
    }
    t0 + (t1 - t0) * ((IN_CONTACT_THRESHOLD - f0) / (f1 - f0)).clamp(0.0, 1.0)
}

impl Track {
    /// Take one sample of this contact: time, force, the state; `first` for the first
    /// counted sample.
    #[inline(always)]
    fn take(&mut self, g: &Geometry, t: f64, f: f64, state: &[f64], first: bool) {
        let touching = f > IN_CONTACT_THRESHOLD;
        // The spring's kinematics matter only around a separation: a contact that stays
        // in contact costs two comparisons a sample.
        let (l, dl) = if touching && self.touching && !first {
            (f64::NAN, f64::NAN)
        } else {
            g.kinematics(state)
        };
        if first {
            self.touching = touching;
            self.lost_at = (!touching).then_some(t);
        } else {
            self.step(t, f, l, dl, g.free_length, touching);
        }
        self.prev2 = self.prev_rate();
        self.prev = Some((t, f, l, dl));
    }

    /// [`Track::take`] of samples (times `t`, forces `f(0..)`) in contact after one in
    /// contact: what `step` does then (the peak of an impact's episode followed; no
    /// kinematics, no transition), with the last samples kept.
    #[inline(always)]
    fn stay(&mut self, t: &[f64], f: impl Fn(usize) -> f64) {
        let (_, mut fp, _, _) = self.prev.expect("a previous sample");
        if self.in_impact {
            for m in 0..t.len() {
                let f = f(m);
                if self.peak_right.is_none() {
                    self.peak_right = Some(f);
                }
                if f > self.peak {
                    self.peak = f;
                    self.peak_left = fp;
                    self.peak_right = None;
                }
                fp = f;
            }
        }
        // Two samples back is one of these (with no rate) unless there is only one.
        let last = t.len() - 1;
        self.prev2 = match last {
            0 => self.prev_rate(),
            _ => None,
        };
        self.prev = Some((t[last], f(last), f64::NAN, f64::NAN));
    }

    /// Time and rate of the previous sample, where it had a rate (what becomes `prev2`).
    #[inline(always)]
    fn prev_rate(&self) -> Option<(f64, f64)> {
        self.prev
            .filter(|p| p.3.is_finite())
            .map(|(tp, _, _, vp)| (tp, vp))
    }

    fn step(&mut self, t: f64, f: f64, l: f64, dl: f64, free: f64, touching: bool) {
        let (tp, fp, lp, vp) = self.prev.expect("a previous sample");
        // The spring reaches its free length between the samples: the impact instant and speed.
        if self.lost_at.is_some() && lp >= free && l < free {
            let ap = self
                .prev2
                .filter(|&(t2, _)| t2 < tp)
                .map_or(0.0, |(t2, v2)| (vp - v2) / (tp - t2));
            let s = free_side_crossing(lp - free, vp, ap).unwrap_or_else(|| {
                // No root of the extrapolation within the step: interpolate linearly.
                (t - tp) * (lp - free) / (lp - l)
            });
            self.touch = Some((tp + s, -(vp + ap * s)));
        }
        if self.in_impact && self.peak_right.is_none() {
            self.peak_right = Some(f);
        }
        match (self.touching, touching) {
            (true, false) => {
                self.lost_at = Some(crossing(tp, fp, t, f));
                self.touch = None;
            }
            (false, true) => {
                let back = crossing(tp, fp, t, f);
                let lost = self.lost_at.take().unwrap_or(back);
                if back - lost >= MIN_SEPARATION {
                    self.close_episode();
                    let (at, speed) = self.touch.take().unwrap_or((back, -dl));
                    self.impact(at, speed);
                    self.in_impact = true;
                    self.peak = f;
                    self.peak_left = fp;
                    self.peak_right = None;
                }
            }
            _ => {}
        }
        if touching && self.in_impact && f > self.peak {
            self.peak = f;
            self.peak_left = fp;
            self.peak_right = None;
        }
        self.touching = touching;
    }

    /// Count an impact at time `at` with approach speed `speed`.
    fn impact(&mut self, at: f64, speed: f64) {
        self.count += 1;
        self.speed_sum += speed;
        self.speed_max = if self.count == 1 {
            speed
        } else {
            self.speed_max.max(speed)
        };
        if let Some(last) = self.last_impact {
            let d = at - last;
            self.intervals += 1;
            self.interval_sum += d;
            self.interval_sq += d * d;
        }
        self.last_impact = Some(at);
    }

    /// The peak of the finished impact episode, parabola-refined, into the sums.
    fn close_episode(&mut self) {
        if !self.in_impact {
            return;
        }
        let (a, b) = (self.peak_left, self.peak);
        let p = match self.peak_right {
            Some(c) if a - 2.0 * b + c < 0.0 && a <= b && c <= b => {
                b - 0.125 * (a - c) * (a - c) / (a - 2.0 * b + c)
            }
            _ => b,
        };
        self.peak_max = if self.peaks == 0 {
            p
        } else {
            self.peak_max.max(p)
        };
        self.peaks += 1;
        self.peak_sum += p;
        self.in_impact = false;
    }

    fn stats(&self, span: f64) -> ImpactStats {
        let mut tr = *self;
        tr.close_episode();
        let n = tr.count as f64;
        let some = |x: f64| (tr.count > 0).then_some(x);
        let m = tr.intervals as f64;
        let mean = tr.interval_sum / m.max(1.0);
        ImpactStats {
            count: tr.count,
            rate_per_s: if span > 0.0 { n / span } else { 0.0 },
            speed_mean: some(tr.speed_sum / n),
            speed_max: some(tr.speed_max),
            peak_force_mean: some(tr.peak_sum / n),
            peak_force_max: some(tr.peak_max),
            interval_mean_s: (tr.intervals > 0).then_some(mean),
            interval_std_s: (tr.intervals > 0)
                .then(|| (tr.interval_sq / m - mean * mean).max(0.0).sqrt()),
        }
    }
}

/// Smallest s >= 0 with `g + v s + a s^2 / 2 = 0` (g >= 0 the gap above the free length, v
/// its rate, a its slope), if the extrapolated free flight reaches the spring.
fn free_side_crossing(g: f64, v: f64, a: f64) -> Option<f64> {
    if a.abs() < 1e-300 || (a * g).abs() < 1e-12 * v * v {
        return (v < 0.0).then(|| -g / v);
    }
    let disc = v * v - 2.0 * a * g;
    if disc < 0.0 {
        return None;
    }
    // The root of smaller s, in the cancellation-free form.
    let q = -(v - disc.sqrt().copysign(-v)) / 2.0;
    let roots = [q / (0.5 * a), g / q];
    roots
        .into_iter()
        .filter(|s| s.is_finite() && *s >= 0.0)
        .fold(None, |best: Option<f64>, s| {
            Some(best.map_or(s, |b| b.min(s)))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_free_side_crossing_solves_the_quadratic() {
        // Constant velocity: g / |v|.
        assert_eq!(free_side_crossing(2.0, -4.0, 0.0), Some(0.5));
        // 1 - 2 s + s^2 / 2 = 0: s = 2 - sqrt 2.
        let s = free_side_crossing(1.0, -2.0, 1.0).unwrap();
        assert!((s - (2.0 - 2f64.sqrt())).abs() < 1e-15, "{s}");
        // Moving away and decelerating too little: no crossing.
        assert_eq!(free_side_crossing(1.0, 1.0, 0.0), None);
    }
}
