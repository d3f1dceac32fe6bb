//! The engine run's output samples, gathered and handed to the observer a batch at a time
//! (one dispatch per batch, and the observers' batched paths), in time order.

use super::EngineWorld;
use crate::run::{Observer, RunError, Samples};

/// Samples per batch.
const BATCH: usize = 16;

/// Up to [`BATCH`] samples: times, states and N/P0 of every contact.
pub(super) struct Batch {
    t: Vec<f64>,
    states: Vec<f64>,
    forces: Vec<f64>,
    dim: usize,
    nc: usize,
}

impl Batch {
    pub(super) fn new(dim: usize, nc: usize) -> Batch {
        Batch {
            t: Vec::with_capacity(BATCH),
            states: vec![0.0; BATCH * dim],
            forces: vec![0.0; BATCH * nc],
            dim,
            nc,
        }
    }

    /// The world's sample at time `t` (as [`EngineWorld::state`] and the normalised forces
    /// give it); a full batch goes to `obs`.
    pub(super) fn push(
        &mut self,
        w: &EngineWorld,
        t: f64,
        obs: &mut dyn Observer,
    ) -> Result<(), RunError> {
        let (i, dim, nc) = (self.t.len(), self.dim, self.nc);
        w.state(&mut self.states[i * dim..(i + 1) * dim]);
        w.normalised_contact_forces(&mut self.forces[i * nc..(i + 1) * nc]);
        self.t.push(t);
        if self.t.len() == BATCH {
            self.flush(obs)?;
        }
        Ok(())
    }

    /// The gathered samples to `obs` (its failure as the run's); empties the batch.
    pub(super) fn flush(&mut self, obs: &mut dyn Observer) -> Result<(), RunError> {
        let n = self.t.len();
        if n == 0 {
            return Ok(());
        }
        let s = Samples {
            t: &self.t,
            states: &self.states[..n * self.dim],
            forces: &self.forces[..n * self.nc],
            dim: self.dim,
            nc: self.nc,
        };
        let r = obs.samples(&s).map_err(|s| RunError::Output(s.error));
        self.t.clear();
        r
    }
}
