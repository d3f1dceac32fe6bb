//! A command's failure: what went wrong, with the data to say so, and its exit code.

use crate::analysis::stability::StabilityError;
use crate::analysis::table::TableError;
use crate::report::maps::MapError;
use crate::report::plot::PlotError;
use crate::run::RunError;
use crate::scene::SceneError;
use crate::text::num;
use std::path::{Path, PathBuf};

/// A failure of a command, with the data to say what went wrong; [`Failure::code`] maps it
/// to the exit code.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// The scene file is unreadable or invalid (exit 2).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A command-line value is invalid (exit 2).
    #[error("{arg}: {message}")]
    Argument { arg: String, message: String },
    /// A sweep without any swept key (exit 2).
    #[error("nothing to sweep: give --a1, --a2, --mu or --set KEY=VALUES")]
    NothingToSweep,
    /// A key given to the sweep twice (exit 2).
    #[error("key `{0}` swept twice")]
    SweptTwice(String),
    /// A sweep grid past the library's limit (exit 2).
    #[error("a grid of {} points is too large (at most {max})", join_sizes(.sizes))]
    GridTooLarge { sizes: Vec<usize>, max: usize },
    /// The scene asks the engine for an output step it cannot sample on (exit 2).
    #[error("{}: {error}", .path.display())]
    #[allow(dead_code)] // not constructed at present; kept for the exit-code table
    Sampling { path: PathBuf, error: RunError },
    /// The simulation of the scene at `path` failed (exit 3).
    #[error("{}: {error}", .path.display())]
    Run { path: PathBuf, error: RunError },
    /// No stability analysis at the scene's friction (exit 3).
    #[error("{}: {error}", .path.display())]
    Stability {
        path: PathBuf,
        error: StabilityError,
    },
    /// Table 1 could not be reproduced: a bundled scene is invalid (exit 2) or failed (3).
    #[error(transparent)]
    Table(#[from] TableError),
    /// Sweep shards that cannot be read or joined (exit 2).
    #[error("{0}")]
    Shards(String),
    /// A heat map of an unknown metric (exit 2) or one that could not be written (exit 1).
    #[error(transparent)]
    Map(#[from] MapError),
    /// An output directory could not be locked, staged or committed (exit 1).
    #[error(transparent)]
    OutputDir(#[from] crate::output::OutputError),
    /// An output directory could not be created (exit 1).
    #[error("cannot create {}: {source}", .path.display())]
    #[allow(dead_code)] // not constructed at present; kept for the exit-code table
    CreateDir {
        path: PathBuf,
        source: std::io::Error,
    },
    /// An output file could not be written (exit 1).
    #[error("cannot write {}: {source}", .path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Writing a run's samples failed during the run (exit 1).
    #[error("{0}")]
    Output(std::io::Error),
    /// A plot could not be drawn or written (exit 1).
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// `cycle`: no bounded cycle was found, and why (exit 3).
    #[error("{}: {reason}", .path.display())]
    NoCycle { path: PathBuf, reason: String },
    /// An analysis (sensitivity, fit) could not give its result, and why (exit 3).
    #[error("{}: {reason}", .path.display())]
    Analysis { path: PathBuf, reason: String },
    /// `compare`: the backends disagree beyond the tolerance (exit 4).
    #[error(
        "{}: the backends disagree beyond the tolerance {} (N/P0) after t = {} s: max |engine - ode| = {}",
        .path.display(),
        num(*.tolerance, 3),
        num(*.agree_until, 6),
        num(*.max_abs, 3)
    )]
    Disagree {
        path: PathBuf,
        tolerance: f64,
        agree_until: f64,
        max_abs: f64,
    },
}

fn join_sizes(sizes: &[usize]) -> String {
    sizes
        .iter()
        .map(|n| n.to_string())
        .collect::<Vec<_>>()
        .join(" x ")
}

impl Failure {
    /// The exit code: 1 output, 2 bad input, 3 simulation failure, 4 backends disagree.
    pub fn code(&self) -> u8 {
        match self {
            Failure::Disagree { .. } => 4,
            Failure::CreateDir { .. }
            | Failure::OutputDir(_)
            | Failure::Write { .. }
            | Failure::Output(_)
            | Failure::Plot(_)
            | Failure::Map(MapError::Plot(_)) => 1,
            Failure::Scene(_)
            | Failure::Argument { .. }
            | Failure::NothingToSweep
            | Failure::SweptTwice(_)
            | Failure::GridTooLarge { .. }
            | Failure::Sampling { .. }
            | Failure::Shards(_)
            | Failure::Table(TableError::Scene(_))
            | Failure::Map(MapError::UnknownMetric(_)) => 2,
            Failure::Run { .. }
            | Failure::Stability { .. }
            | Failure::NoCycle { .. }
            | Failure::Analysis { .. }
            | Failure::Table(_) => 3,
        }
    }

    /// An invalid value of the command-line argument `arg`.
    pub(super) fn argument(arg: impl Into<String>, message: impl Into<String>) -> Failure {
        Failure::Argument {
            arg: arg.into(),
            message: message.into(),
        }
    }

    /// A failed run of the scene at `path`: output errors are I/O (exit 1), the rest
    /// simulation failures (exit 3).
    pub(super) fn run(path: &Path) -> impl Fn(RunError) -> Failure + '_ {
        move |error| match error {
            RunError::Output(m) => Failure::Output(m),
            error => Failure::Run {
                path: path.to_path_buf(),
                error,
            },
        }
    }

    /// A file at `path` that could not be written.
    pub(super) fn write(path: &Path) -> impl Fn(std::io::Error) -> Failure + '_ {
        move |source| Failure::Write {
            path: path.to_path_buf(),
            source,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failures_map_to_the_documented_exit_codes() {
        let io = || std::io::Error::other("disk full");
        let p = PathBuf::from("scene.toml");
        let setup = || RunError::Settings("no equilibrium".into());
        let scene_error = || SceneError {
            file: p.clone(),
            line: Some((3, 1)),
            key: Some("pad.mass".into()),
            message: "must be positive".into(),
        };
        for (f, code) in [
            (
                Failure::Write {
                    path: p.clone(),
                    source: io(),
                },
                1,
            ),
            (Failure::Output(io()), 1),
            (Failure::Scene(scene_error()), 2),
            (Failure::argument("--mu", "bad"), 2),
            (Failure::NothingToSweep, 2),
            (
                Failure::Sampling {
                    path: p.clone(),
                    error: setup(),
                },
                2,
            ),
            (Failure::Table(TableError::Scene(scene_error())), 2),
            (Failure::Map(MapError::UnknownMetric("x".into())), 2),
            (
                Failure::Run {
                    path: p.clone(),
                    error: setup(),
                },
                3,
            ),
            (
                Failure::Table(TableError::Run {
                    scene: "case 1".into(),
                    error: setup(),
                }),
                3,
            ),
        ] {
            assert_eq!(f.code(), code, "{f}");
        }
    }

    #[test]
    fn messages_carry_their_data() {
        let f = Failure::GridTooLarge {
            sizes: vec![1000, 100000],
            max: 10,
        };
        assert_eq!(
            f.to_string(),
            "a grid of 1000 x 100000 points is too large (at most 10)"
        );
        let f = Failure::Run {
            path: "a/b.toml".into(),
            error: RunError::Settings("no equilibrium".into()),
        };
        assert_eq!(f.to_string(), "a/b.toml: no equilibrium");
    }
}
