//! A progress bar on stderr for long runs: shown once a run has taken about a second, and
//! only when stderr is a terminal (silent in pipes, files and tests).

use crate::run::Observer;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How long a run goes before its bar appears.
const SHOW_AFTER: Duration = Duration::from_secs(1);
/// Samples between two looks at the clock.
const CHECK_EVERY: u64 = 512;
/// Bar positions over the run (simulated time in per-mille of t_end).
const STEPS: u64 = 1000;

/// An observer advancing a bar over the simulated time of a run.
pub(super) struct Progress {
    bar: Option<ProgressBar>,
    t_end: f64,
    start: Instant,
    shown: bool,
    k: u64,
}

impl Progress {
    /// A bar for a run to `t_end`; inert unless stderr is a terminal.
    pub(super) fn new(t_end: f64) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::with_draw_target(Some(STEPS), ProgressDrawTarget::hidden());
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:40} {percent:>3}% of simulated time, {elapsed} elapsed, eta {eta}",
                )
                .expect("valid template"),
            );
            b
        });
        Progress {
            bar,
            t_end,
            start: Instant::now(),
            shown: false,
            k: 0,
        }
    }

    /// Removes the bar (before the run's results are printed).
    pub(super) fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

impl Observer for Progress {
    fn sample(&mut self, t: f64, _state: &[f64], _forces: &[f64]) -> std::io::Result<()> {
        self.k += 1;
        let Some(b) = &self.bar else { return Ok(()) };
        if !self.k.is_multiple_of(CHECK_EVERY) {
            return Ok(());
        }
        if !self.shown && self.start.elapsed() >= SHOW_AFTER {
            b.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        if self.t_end > 0.0 {
            b.set_position(((t / self.t_end) * STEPS as f64).clamp(0.0, STEPS as f64) as u64);
        }
        Ok(())
    }
}
