//! The automatic transient: run the model until the envelope of its largest swing has
//! settled, or the swing has decayed, or the budget ran out. The swing is measured per
//! cycle of the trajectory's own returns: each observable (every contact force in P0, every
//! free coordinate in units of its scale P0/k) is cut into cycles at its upward crossings
//! of the previous cycle's mid level (with a hysteresis of a tenth of its swing), so the
//! cycle durations are the period guess, whatever the linearisation says.

use super::model_flow::ModelFlow;
use crate::run::Observer;
use std::time::Instant;

/// Consecutive cycles whose extremes and durations must agree for the envelope to count as
/// settled.
pub const SETTLE_CYCLES: usize = 6;
/// Agreement of consecutive cycles' maxima and minima, relative to the swing.
pub const SETTLE_TOL: f64 = 1e-3;
/// Below this swing (in P0, or in scale units P0/k for a coordinate) of every observable the
/// transient has decayed to the equilibrium.
pub const DECAY_SWING: f64 = 1e-4;

/// One cycle of one observable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lap {
    pub start: f64,
    pub duration: f64,
    pub hi: f64,
    pub lo: f64,
}

impl Lap {
    pub fn swing(&self) -> f64 {
        self.hi - self.lo
    }
}

/// The cycles of one observable.
#[derive(Clone, Debug, Default)]
struct Track {
    /// Current cycle's extremes and the time it started.
    hi: f64,
    lo: f64,
    start: Option<f64>,
    below: bool,
    prev: Option<(f64, f64)>,
    laps: Vec<Lap>,
    /// A lap ended at the last sample.
    ended: bool,
}

const KEEP: usize = 4 * SETTLE_CYCLES;

impl Track {
    fn new() -> Track {
        Track {
            hi: f64::NEG_INFINITY,
            lo: f64::INFINITY,
            ..Track::default()
        }
    }

    /// The level and hysteresis of the crossings: from the last complete lap, else from the
    /// extremes seen so far.
    fn level(&self) -> (f64, f64) {
        match self.laps.last() {
            Some(l) => (0.5 * (l.hi + l.lo), 0.1 * l.swing()),
            None => (0.5 * (self.hi + self.lo), 0.1 * (self.hi - self.lo)),
        }
    }

    fn sample(&mut self, t: f64, v: f64) {
        self.ended = false;
        let (level, hyst) = self.level();
        if v < level - hyst {
            self.below = true;
        }
        if self.below && v > level + hyst && hyst > 0.0 {
            // Upward crossing of `level`, interpolated between the samples.
            let tc = match self.prev {
                Some((tp, vp)) if v > vp && vp <= level => tp + (t - tp) * (level - vp) / (v - vp),
                _ => t,
            };
            if let Some(s) = self.start {
                self.laps.push(Lap {
                    start: s,
                    duration: tc - s,
                    hi: self.hi,
                    lo: self.lo,
                });
                if self.laps.len() > KEEP {
                    self.laps.remove(0);
                }
                self.ended = true;
            }
            self.start = Some(tc);
            self.hi = v;
            self.lo = v;
            self.below = false;
        } else {
            self.hi = self.hi.max(v);
            self.lo = self.lo.min(v);
        }
        self.prev = Some((t, v));
    }
}

/// How a transient ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Settled {
    /// The envelope settled: the last laps of the observable with the largest swing.
    Cycle {
        t: f64,
        state: Vec<f64>,
        observable: String,
        laps: Vec<Lap>,
        /// The largest relative change of consecutive laps' extremes over the last laps.
        change: f64,
    },
    /// Every observable's swing fell below [`DECAY_SWING`].
    Decayed { t: f64, state: Vec<f64>, swing: f64 },
    /// The simulated-time or wall-time budget ran out first.
    Budget {
        t: f64,
        state: Vec<f64>,
        why: String,
        /// The largest observable's last laps (may be empty) and its name.
        observable: String,
        laps: Vec<Lap>,
    },
}

/// The observer of the transient (stops the run with [`STOP`] when it has decided).
pub struct Settle<'a> {
    flow: &'a ModelFlow,
    names: Vec<String>,
    tracks: Vec<Track>,
    /// Samples before this time are only followed (the user's minimum transient).
    from: f64,
    /// Jitter of a sampled extreme, relative to the swing: (pi dt / period)^2.
    dt: f64,
    deadline: Instant,
    pub outcome: Option<Settled>,
    last: Vec<f64>,
    last_t: f64,
    count: u64,
}

/// The message of the observer's error that ends a decided run.
pub const STOP: &str = "settle: decided";

impl<'a> Settle<'a> {
    /// Follow `flow`'s model sampled every `dt` s; decide only after `from`.
    pub fn new(flow: &'a ModelFlow, from: f64, dt: f64, deadline: Instant) -> Settle<'a> {
        let m = &flow.model;
        let mut names: Vec<String> = m
            .contacts
            .iter()
            .map(|c| format!("{} N/P0", c.name))
            .collect();
        for &(b, k) in &flow.coords {
            names.push(format!("{}.{}", m.bodies[b].name, ["x", "y", "theta"][k]));
        }
        Settle {
            flow,
            tracks: vec![Track::new(); names.len()],
            names,
            from,
            dt,
            deadline,
            outcome: None,
            last: Vec::new(),
            last_t: 0.0,
            count: 0,
        }
    }

    /// The observable with the largest swing, in its last complete lap or the current one
    /// (so a slow observable still in its first lap is not passed over for a fast one).
    fn largest(&self) -> Option<usize> {
        let s = |i: usize| {
            let t = &self.tracks[i];
            let cur = if t.hi >= t.lo { t.hi - t.lo } else { 0.0 };
            t.laps.last().map_or(0.0, Lap::swing).max(cur)
        };
        (0..self.tracks.len()).max_by(|&a, &b| s(a).total_cmp(&s(b)))
    }

    /// Whether the envelope of track `i` has settled: over the last SETTLE_CYCLES laps
    /// (merged `stride` at a time, for a cycle that crosses the level more than once per
    /// period), the change of the laps' maxima, minima and durations, extrapolated over the
    /// laps still to come at the rate it shrinks by, is below SETTLE_TOL of the swing (of
    /// the duration), the rate taken over the whole window and over its recent half,
    /// whichever is slower. A change that does not shrink settles only at the sampling's noise.
    /// Returns the stride and the largest change per lap.
    fn agrees(&self, i: usize) -> Option<(usize, f64)> {
        let all = &self.tracks[i].laps;
        (1..=3).find_map(|stride| {
            let need = SETTLE_CYCLES * stride;
            if all.len() < need {
                return None;
            }
            let w: Vec<Lap> = all[all.len() - need..]
                .chunks(stride)
                .map(|c| Lap {
                    start: c[0].start,
                    duration: c.iter().map(|l| l.duration).sum(),
                    hi: c.iter().map(|l| l.hi).fold(f64::NEG_INFINITY, f64::max),
                    lo: c.iter().map(|l| l.lo).fold(f64::INFINITY, f64::min),
                })
                .collect();
            let swing = w.iter().map(Lap::swing).fold(0.0, f64::max);
            let dur = w.iter().map(|l| l.duration).sum::<f64>() / w.len() as f64;
            if !(swing > 0.0 && dur > 0.0) {
                return None;
            }
            // Sampled extremes jitter by about (pi dt / T)^2 of the swing, a crossing's
            // time by a small fraction of dt.
            let floor = 10.0 * (std::f64::consts::PI * self.dt / dur).powi(2);
            let dfloor = 0.1 * self.dt / dur;
            let mut worst: f64 = 0.0;
            let series: [(Box<dyn Fn(&Lap) -> f64>, f64, f64); 3] = [
                (Box::new(|l: &Lap| l.hi), swing, floor),
                (Box::new(|l: &Lap| l.lo), swing, floor),
                (Box::new(|l: &Lap| l.duration), dur, dfloor),
            ];
            for (get, unit, noise) in series.iter() {
                let d: Vec<f64> = w
                    .windows(2)
                    .map(|p| (get(&p[1]) - get(&p[0])).abs() / unit)
                    .collect();
                let (first, last) = (d[0], *d.last()?);
                worst = worst.max(d.iter().copied().fold(0.0, f64::max));
                if d.iter().all(|&x| x <= *noise) {
                    continue;
                }
                let mut r = if first > 0.0 {
                    (last / first).powf(1.0 / (d.len() - 1) as f64)
                } else {
                    1.0
                };
                // Changes that shrink towards a steady drift (a slowly growing envelope
                // under a decaying beat) shrink in the first laps only: the rate must hold
                // over the recent half too, the changes floored at the noise.
                let mid = d.len() / 2;
                if last > *noise && mid + 1 < d.len() {
                    let recent = (last / d[mid].max(*noise)).powf(1.0 / (d.len() - 1 - mid) as f64);
                    r = r.max(recent);
                }
                if !(r < 0.999) {
                    return None;
                }
                let remaining = last * r / (1.0 - r) + last;
                if remaining > SETTLE_TOL.max(*noise) {
                    return None;
                }
            }
            Some((stride, worst))
        })
    }

    fn decide(&mut self, t: f64) -> Option<Settled> {
        let i = self.largest()?;
        let swing = self.tracks[i].laps.last().map_or(f64::INFINITY, Lap::swing);
        if swing < DECAY_SWING {
            let cur = (0..self.tracks.len())
                .map(|k| {
                    let tr = &self.tracks[k];
                    tr.laps.last().map_or(0.0, Lap::swing).max(tr.hi - tr.lo)
                })
                .fold(0.0, f64::max);
            if cur < DECAY_SWING {
                return Some(Settled::Decayed {
                    t,
                    state: self.last.clone(),
                    swing: cur,
                });
            }
        }
        let (stride, change) = self.agrees(i)?;
        let all = {
            let l = &self.tracks[i].laps;
            l[l.len() - SETTLE_CYCLES * stride..].to_vec()
        };
        let merged = all
            .chunks(stride)
            .map(|c| Lap {
                start: c[0].start,
                duration: c.iter().map(|l| l.duration).sum(),
                hi: c.iter().map(|l| l.hi).fold(f64::NEG_INFINITY, f64::max),
                lo: c.iter().map(|l| l.lo).fold(f64::INFINITY, f64::min),
            })
            .collect();
        Some(Settled::Cycle {
            t,
            state: self.last.clone(),
            observable: self.names[i].clone(),
            laps: merged,
            change,
        })
    }

    /// The budget's outcome at the last sample.
    pub fn budget(&self, why: String) -> Settled {
        let i = self.largest();
        Settled::Budget {
            t: self.last_t,
            state: self.last.clone(),
            why,
            observable: i.map(|i| self.names[i].clone()).unwrap_or_default(),
            laps: i
                .map(|i| {
                    let l = &self.tracks[i].laps;
                    l[l.len().saturating_sub(SETTLE_CYCLES)..].to_vec()
                })
                .unwrap_or_default(),
        }
    }
}

impl Observer for Settle<'_> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.last.clear();
        self.last.extend_from_slice(state);
        self.last_t = t;
        let nc = forces.len();
        for (j, f) in forces.iter().enumerate() {
            self.tracks[j].sample(t, *f);
        }
        let s = self.flow.scale_red();
        for (i, &(b, k)) in self.flow.coords.iter().enumerate() {
            let v = state[crate::model::BODY_DOF * b + k] / s[i];
            self.tracks[nc + i].sample(t, v);
        }
        self.count += 1;
        if self.count % 4096 == 0 && Instant::now() > self.deadline {
            self.outcome =
                Some(self.budget("the wall-time budget ran out in the transient".into()));
            return Err(std::io::Error::other(STOP));
        }
        let ended = self.tracks.iter().any(|t| t.ended);
        if t >= self.from && (ended || self.count % 4096 == 0) {
            if let Some(o) = self.decide(t) {
                self.outcome = Some(o);
                return Err(std::io::Error::other(STOP));
            }
        }
        Ok(())
    }
}
