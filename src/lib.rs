//! squeal: minimal-order brake-squeal models (the 3-DOF pad of Sen & Singh and its prior
//! 2-DOF particle model) on two independent backends that must agree: a direct ODE
//! integration of the paper's equations and a rapier2d-f64 rigid-body world.
//!
//! Data flow: [`scene`] (TOML) -> [`model`] (resolved physics as data) -> [`simulation`]
//! (a model plus [`settings`]) -> a backend ([`ode`] on [`mechanics`], or [`engine`]) ->
//! samples to [`run::Observer`]s -> [`analysis`] and [`output`]. Each element's force law
//! lives in [`laws`] (a contact's law is part of the model), and every consumer calls it.

pub mod analysis;
mod cli;
pub mod engine;
pub mod laws;
pub mod mechanics;
pub mod model;
pub mod ode;
pub mod output;
pub mod report;
pub mod run;
pub mod scene;
pub mod settings;
pub mod simulation;
pub mod text;

/// The SVG primitives, also at their former path `squeal::plot`.
pub use report::plot;

pub use model::Model;
pub use run::{Backend, Observer, RunError, RunStats};
pub use scene::{Scene, SceneError};
pub use settings::Settings;
pub use simulation::{simulate, Simulation};

/// The `squeal` command line (`src/main.rs` calls it): parses `std::env::args`, runs the
/// command and returns its exit code (0 ok, 1 I/O, 2 bad input, 3 simulation or analysis
/// failure, 4 backends disagree). The command-line modules themselves are not public API.
pub fn cli_main() -> std::process::ExitCode {
    cli::main()
}
