//! The [`History`] observer: a bounded min/max envelope of every contact force, kept
//! during a run for the force plots.

use crate::model::Model;
use crate::run::Observer;

/// The (time, value) of the lowest and the highest sample of the current bucket.
type Extremes = ((f64, f64), (f64, f64));

/// An observer keeping a bounded min/max envelope of every contact force for plotting:
/// at most `2 * buckets` points per contact whatever the run length.
#[derive(Clone, Debug)]
pub struct History {
    names: Vec<String>,
    bucket: u64,
    k: u64,
    cur: Vec<Option<Extremes>>,
    pts: Vec<Vec<(f64, f64)>>,
}

impl History {
    /// For `model`'s contacts over a run of `samples` output samples.
    pub fn new(model: &Model, samples: u64, buckets: usize) -> History {
        let nc = model.contacts.len();
        History {
            names: model.contacts.iter().map(|c| c.name.clone()).collect(),
            bucket: samples.div_ceil(buckets.max(1) as u64).max(1),
            k: 0,
            cur: vec![None; nc],
            pts: vec![Vec::new(); nc],
        }
    }

    fn flush(&mut self) {
        for (c, p) in self.cur.iter_mut().zip(&mut self.pts) {
            if let Some((lo, hi)) = c.take() {
                let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
                p.push(a);
                if b.0 != a.0 {
                    p.push(b);
                }
            }
        }
    }

    /// The envelope of each contact: (name, times, values).
    pub fn series(mut self) -> Vec<(String, Vec<f64>, Vec<f64>)> {
        self.flush();
        self.names
            .into_iter()
            .zip(self.pts)
            .map(|(n, p)| {
                (
                    n,
                    p.iter().map(|x| x.0).collect(),
                    p.iter().map(|x| x.1).collect(),
                )
            })
            .collect()
    }
}

impl Observer for History {
    fn sample(&mut self, t: f64, _state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        for (c, &f) in self.cur.iter_mut().zip(forces) {
            *c = Some(match *c {
                None => ((t, f), (t, f)),
                Some((lo, hi)) => (
                    if f < lo.1 { (t, f) } else { lo },
                    if f > hi.1 { (t, f) } else { hi },
                ),
            });
        }
        self.k += 1;
        if self.k.is_multiple_of(self.bucket) {
            self.flush();
        }
        Ok(())
    }
}
