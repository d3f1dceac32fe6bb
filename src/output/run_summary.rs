//! The observers behind a run's `summary.json` (contact statistics, force spectra, validity
//! warnings), shared by `squeal run` and the Python binding so both give the same summary.

use super::Summary;
use crate::analysis::spectrum::ForceBuffer;
use crate::analysis::validity::Validity;
use crate::analysis::Statistics;
use crate::run::{Observer, RunStats, Samples, Stopped};
use crate::Scene;

/// Watches one run of a scene and gives its [`Summary`] (statistics from t = 0, spectra
/// after the transient cut, the run's validity warnings).
pub struct SummaryObserver {
    stats: Statistics,
    spectra: ForceBuffer,
    valid: Validity,
}

impl SummaryObserver {
    /// A watch over a run of `scene`, its force spectra counted from `transient` s.
    pub fn new(scene: &Scene, transient: f64) -> SummaryObserver {
        let m = &scene.model;
        SummaryObserver {
            stats: Statistics::new(m, 0.0),
            spectra: ForceBuffer::for_scene(scene, transient),
            valid: Validity::new(m),
        }
    }

    /// The buffered contact forces (for the spectrum figure).
    pub fn spectra(&self) -> &ForceBuffer {
        &self.spectra
    }

    /// The summary of the finished run `run` of `scene` (the fields of summary.json).
    pub fn summary(&self, scene: &Scene, run: &RunStats) -> Summary {
        let mut s = Summary::new(scene, &self.stats, run);
        s.spectrum = self.spectra.dominant().into_iter().collect();
        s.warnings = self.valid.warnings();
        s
    }
}

impl Observer for SummaryObserver {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        (&mut self.stats, (&mut self.spectra, &mut self.valid)).sample(t, state, forces)
    }
    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        (&mut self.stats, (&mut self.spectra, &mut self.valid)).samples(s)
    }
}
