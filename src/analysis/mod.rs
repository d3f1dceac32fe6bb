//! Analyses of runs: streaming statistics of the contact forces (the paper's mean and
//! peak-to-peak, contact-loss fractions, the four contact states) and Table 1.

pub mod bifurcation;
pub mod compare;
pub mod correlate;
pub mod cycle;
pub mod fit;
pub mod impacts;
pub mod propensity;
pub mod scene_key;
pub mod sensitivity;
pub mod spectrum;
pub mod stability;
pub mod sweep;
pub mod table;
pub mod validity;

use crate::model::Model;
use crate::run::{Observer, Samples, Stopped};
use serde::Serialize;
use std::collections::BTreeMap;

/// A contact counts as "in contact" while its normal force exceeds this fraction of P0.
/// (With the smooth switch the force is positive whenever the spring is compressed at all;
/// 1e-3 P0 = 1 N in the paper scenes, i.e. 0.1 um of compression.)
pub const IN_CONTACT_THRESHOLD: f64 = 1e-3;

/// Statistics of one contact's normalised force N/P0 over the output samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ContactStats {
    pub mean: f64,
    /// Peak to peak: max - min.
    pub pp: f64,
    pub min: f64,
    pub max: f64,
    /// Fraction of samples with N/P0 > IN_CONTACT_THRESHOLD.
    pub in_contact: f64,
}

/// Fractions of time a pad spends in the paper's four contact states (a-d).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StateFractions {
    pub both: f64,
    pub leading_only: f64,
    pub trailing_only: f64,
    pub none: f64,
}

/// Streaming statistics: an observer that keeps sums and extremes, never the history.
#[derive(Clone, Debug)]
pub struct Statistics {
    names: Vec<String>,
    /// Pads (bodies with two or more contacts): name and their first two contacts.
    pads: Vec<(String, usize, usize)>,
    n: u64,
    sum: Vec<f64>,
    min: Vec<f64>,
    max: Vec<f64>,
    touching: Vec<u64>,
    /// Per pad: counts of both, leading only, trailing only, none.
    states: Vec<[u64; 4]>,
    /// The first sample time after which samples count (transient cut).
    t_from: f64,
    /// Impacts of each contact (hammering).
    impacts: impacts::Impacts,
}

impl Statistics {
    /// Statistics of `model`'s contacts, counting samples at t >= `t_from`.
    pub fn new(model: &Model, t_from: f64) -> Statistics {
        let nc = model.contacts.len();
        let pads = (0..model.bodies.len())
            .filter_map(|b| {
                let c = model.contacts_of(b);
                (c.len() >= 2).then(|| (model.bodies[b].name.clone(), c[0], c[1]))
            })
            .collect::<Vec<_>>();
        Statistics {
            names: model.contacts.iter().map(|c| c.name.clone()).collect(),
            states: vec![[0; 4]; pads.len()],
            pads,
            n: 0,
            sum: vec![0.0; nc],
            min: vec![f64::INFINITY; nc],
            max: vec![f64::NEG_INFINITY; nc],
            touching: vec![0; nc],
            t_from,
            impacts: impacts::Impacts::new(model),
        }
    }

    /// Number of samples counted.
    pub fn samples(&self) -> u64 {
        self.n
    }

    /// Per-contact statistics, by contact name (in model order).
    pub fn contacts(&self) -> Vec<(String, ContactStats)> {
        let n = self.n.max(1) as f64;
        self.names
            .iter()
            .enumerate()
            .map(|(j, name)| {
                (
                    name.clone(),
                    ContactStats {
                        mean: self.sum[j] / n,
                        pp: self.max[j] - self.min[j],
                        min: self.min[j],
                        max: self.max[j],
                        in_contact: self.touching[j] as f64 / n,
                    },
                )
            })
            .collect()
    }

    /// Statistics of the contact called `name`.
    pub fn contact(&self, name: &str) -> Option<ContactStats> {
        self.contacts()
            .into_iter()
            .find(|(n, _)| n == name)
            .map(|(_, s)| s)
    }

    /// Impact statistics of each contact, by contact name (in model order); see
    /// [`impacts`] for what counts as an impact.
    pub fn impacts(&self) -> Vec<(String, impacts::ImpactStats)> {
        self.names
            .iter()
            .cloned()
            .zip(self.impacts.stats())
            .collect()
    }

    /// Contact-state fractions of each pad, by body name.
    pub fn states(&self) -> BTreeMap<String, StateFractions> {
        let n = self.n.max(1) as f64;
        self.pads
            .iter()
            .zip(&self.states)
            .map(|((name, _, _), c)| {
                (
                    name.clone(),
                    StateFractions {
                        both: c[0] as f64 / n,
                        leading_only: c[1] as f64 / n,
                        trailing_only: c[2] as f64 / n,
                        none: c[3] as f64 / n,
                    },
                )
            })
            .collect()
    }
}

impl Observer for Statistics {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.take(t, state, forces);
        Ok(())
    }

    /// One contact at a time over the batch (the same sums, in the same order), when every
    /// sample counts; sample by sample otherwise.
    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        if s.is_empty() {
            return Ok(());
        }
        if s.t.iter().any(|&t| t < self.t_from) {
            for i in 0..s.len() {
                self.take(s.t[i], s.state(i), s.forces(i));
            }
            return Ok(());
        }
        self.n += s.len() as u64;
        self.impacts.samples(s);
        for j in 0..s.nc {
            let (mut sum, mut min, mut max) = (self.sum[j], self.min[j], self.max[j]);
            let mut touching = 0;
            for f in s.forces.iter().skip(j).step_by(s.nc).copied() {
                sum += f;
                min = min.min(f);
                max = max.max(f);
                touching += (f > IN_CONTACT_THRESHOLD) as u64;
            }
            (self.sum[j], self.min[j], self.max[j]) = (sum, min, max);
            self.touching[j] += touching;
        }
        for (p, &(_, lead, trail)) in self.pads.iter().enumerate() {
            for f in s.forces.chunks_exact(s.nc) {
                self.states[p][pad_state(f[lead], f[trail])] += 1;
            }
        }
        Ok(())
    }
}

/// The contact state (a-d) of a pad from its two forces: 0 both, 1 leading only, 2 trailing
/// only, 3 none.
#[inline(always)]
fn pad_state(lead: f64, trail: f64) -> usize {
    match (lead > IN_CONTACT_THRESHOLD, trail > IN_CONTACT_THRESHOLD) {
        (true, true) => 0,
        (true, false) => 1,
        (false, true) => 2,
        (false, false) => 3,
    }
}

impl Statistics {
    /// Count one sample.
    #[inline(always)]
    fn take(&mut self, t: f64, state: &[f64], forces: &[f64]) {
        if t < self.t_from {
            return;
        }
        self.n += 1;
        self.impacts.sample(t, state, forces);
        for (j, &f) in forces.iter().enumerate() {
            self.sum[j] += f;
            self.min[j] = self.min[j].min(f);
            self.max[j] = self.max[j].max(f);
            self.touching[j] += (f > IN_CONTACT_THRESHOLD) as u64;
        }
        for (p, &(_, lead, trail)) in self.pads.iter().enumerate() {
            self.states[p][pad_state(forces[lead], forces[trail])] += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::spectrum::ForceBuffer;
    use super::*;
    use crate::run::Samples;

    /// Every sample of a run, kept (tests only).
    #[derive(Default)]
    struct Record {
        t: Vec<f64>,
        y: Vec<f64>,
        f: Vec<f64>,
    }

    impl Observer for Record {
        fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
            self.t.push(t);
            self.y.extend_from_slice(state);
            self.f.extend_from_slice(forces);
            Ok(())
        }
    }

    /// Case 1 to 0.15 s: the pad loses contact at 5 ms and lands again at 0.135 s.
    fn case1() -> (crate::Scene, Record) {
        let p = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper/case1.toml");
        let scene = crate::Scene::load(std::path::Path::new(p)).unwrap();
        let settings = crate::settings::Settings {
            t_end: 0.15,
            ..crate::simulation::scene_settings(&scene)
        };
        let mut rec = Record::default();
        crate::Simulation::new(&scene.model)
            .settings(settings)
            .run(crate::Backend::Ode, &mut rec)
            .unwrap();
        (scene, rec)
    }

    /// Everything the observers report, as text (bit for bit: Debug prints the shortest
    /// round-tripping digits).
    fn report(s: &Statistics, b: &ForceBuffer) -> String {
        format!(
            "{:?} {:?} {:?} {} {:?} {}",
            s.contacts(),
            s.impacts(),
            s.states(),
            s.samples(),
            b.series()
                .iter()
                .map(|(n, s)| (n, s.t0, s.dt, &s.values))
                .collect::<Vec<_>>(),
            b.stride()
        )
    }

    #[test]
    fn batches_give_the_statistics_and_buffer_of_single_samples() {
        let (scene, r) = case1();
        let m = &scene.model;
        let (dim, nc, n) = (m.state_len(), m.contacts.len(), r.t.len());
        let impacts: u64 = {
            let mut s = Statistics::new(m, 0.0);
            for i in 0..n {
                s.sample(r.t[i], &r.y[i * dim..][..dim], &r.f[i * nc..][..nc])
                    .unwrap();
            }
            s.impacts().iter().map(|(_, i)| i.count).sum()
        };
        assert!(impacts >= 1, "case 1 lands by 0.15 s: {impacts} impacts");
        // Transient cuts at 0 and mid-batch; a cap that halves the buffer several times.
        for (t_from, cap) in [(0.0, 1 << 16), (0.1352345, 4096), (0.0, 1000)] {
            let mut one = (
                Statistics::new(m, t_from),
                ForceBuffer::new(m, 1e-6, t_from, cap),
            );
            for i in 0..n {
                let (y, f) = (&r.y[i * dim..][..dim], &r.f[i * nc..][..nc]);
                one.sample(r.t[i], y, f).unwrap();
            }
            let mut many = (
                Statistics::new(m, t_from),
                ForceBuffer::new(m, 1e-6, t_from, cap),
            );
            let (mut i, mut k) = (0, 0);
            while i < n {
                let len = [1, 16, 7, 3, 16, 0, 13][k % 7].min(n - i);
                let s = Samples {
                    t: &r.t[i..i + len],
                    states: &r.y[i * dim..(i + len) * dim],
                    forces: &r.f[i * nc..(i + len) * nc],
                    dim,
                    nc,
                };
                many.samples(&s).unwrap();
                (i, k) = (i + len, k + 1);
            }
            assert!(many.1.stride() > 1 || cap > n, "the buffer halved");
            assert_eq!(
                report(&one.0, &one.1),
                report(&many.0, &many.1),
                "t_from {t_from}"
            );
        }
    }
}
