//! The command line's grammar: the commands, their arguments and their help texts (clap
//! derive). [`super::dispatch`] maps each to its module.

use crate::run::Backend;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "squeal",
    version,
    about = "Minimal-order brake-squeal models: Sen & Singh's 3-DOF pad and its prior 2-DOF model"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Also write a PNG beside every SVG figure the command writes (resvg), for e-mail and slides
    #[arg(long, global = true)]
    pub png: bool,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run one scene: writes DIR/timeseries.csv and DIR/summary.json and prints a summary.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        #[arg(long, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory [default: out/<scene file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Skip the time-series CSV (summary only).
        #[arg(long)]
        no_csv: bool,
        /// Also write DIR/forces.svg (time histories, paper figs. 2-5) and DIR/spectrum.svg.
        #[arg(long)]
        plot: bool,
        /// Transient cut of the force spectra, s (samples before it are left out).
        #[arg(long, default_value_t = 0.0)]
        transient: f64,
        /// Set a numeric scene key for this run: KEY=VALUE (repeatable, the sweep's key
        /// syntax), e.g. --set friction.mu=0.3 --set contact.k=1.5e7 (both contacts).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Write DIR/report.html, one self-contained page: the scene, the run's statistics,
    /// force histories and spectra, the eigenvalues and an animation of the pad on the disc.
    Report {
        /// Scene file (TOML).
        scene: PathBuf,
        #[arg(long, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory [default: out/<scene file stem>-report].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Transient cut of the force spectra, s.
        #[arg(long, default_value_t = 0.0)]
        transient: f64,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Complex eigenvalue analysis about the static equilibrium with friction; writes
    /// DIR/stability.json (DIR/loci.svg with --mu, DIR/modes.svg with --plot).
    Stability {
        scene: PathBuf,
        /// Output directory [default: out/<scene file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Eigenvalue loci over mu, FROM:TO:STEP (Coulomb friction of that coefficient).
        #[arg(long)]
        mu: Option<String>,
        /// Draw every mode shape (eight phases of a cycle) to DIR/modes.svg.
        #[arg(long)]
        plot: bool,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Eigenvalue sensitivities: each mode's growth rate, frequency and damping ratio
    /// differentiated with respect to numeric scene keys (exact derivatives); writes
    /// DIR/sensitivity.json and DIR/sensitivity.svg.
    Sensitivity {
        scene: PathBuf,
        /// Keys to differentiate by, comma-separated (e.g. friction.mu,contact.k)
        /// [default: every numeric key of the scene that enters the model].
        #[arg(long, value_name = "KEY,...")]
        keys: Option<String>,
        /// Output directory [default: out/<scene file stem>-sensitivity].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Identify parameters: free scene keys adjusted within bounds to match targets
    /// (bounded least squares); writes DIR/fit.json and DIR/fitted.toml.
    Fit {
        scene: PathBuf,
        /// A free key and its bounds, KEY=LO:HI (repeatable); the scene's value is the start.
        #[arg(long = "free", value_name = "KEY=LO:HI", required = true)]
        free: Vec<String>,
        /// A target, NAME=VALUE[+-SD] (repeatable): growth_rate, frequency_hz,
        /// mode[K].growth_rate, mode[K].frequency_hz, CONTACT.mean, CONTACT.pp,
        /// dominant_hz.CONTACT, critical_mu.
        #[arg(long = "target", value_name = "NAME=VALUE[+-SD]", required = true)]
        target: Vec<String>,
        /// Output directory [default: out/<scene file stem>-fit].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Run a scene over a grid of parameters; writes DIR/sweep.csv, DIR/sweep.json and
    /// heat maps DIR/map-*.svg over the two varying keys.
    Sweep {
        scene: PathBuf,
        /// support.a1_deg values: FROM:TO:STEP, A,B,C or one value.
        #[arg(long)]
        a1: Option<String>,
        /// support.a2_deg values.
        #[arg(long)]
        a2: Option<String>,
        /// friction.mu values.
        #[arg(long)]
        mu: Option<String>,
        /// Any numeric scene key: KEY=FROM:TO:STEP or KEY=A,B,C (repeatable), e.g.
        /// contact.k=1e7:2e7:5e6 (both contacts: a paper pad's pretensioned contact lengths
        /// must stay equal, so k[0] alone needs its free_length[0] to follow).
        #[arg(long = "set", value_name = "KEY=VALUES")]
        set: Vec<String>,
        /// Worker threads [default: all cores].
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        jobs: Option<u16>,
        /// Run only slice K of N of the grid (1-based), for job arrays; join with `merge`.
        #[arg(long)]
        shard: Option<String>,
        #[arg(long, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory [default: out/<scene file stem>-sweep].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Transient cut of the force spectra, s.
        #[arg(long, default_value_t = 0.0)]
        transient: f64,
        /// Extra heat-map metric (a sweep.csv column, or CONTACT.loss), repeatable.
        #[arg(long = "map")]
        maps: Vec<String>,
        /// Step budget per point (ODE backend; 0: the scene's own solver.max_steps).
        #[arg(long, default_value_t = crate::analysis::sweep::DEFAULT_MAX_STEPS)]
        max_steps: u64,
    },
    /// Squeal propensity by Monte Carlo: keys drawn from distributions, the eigenvalue
    /// analysis at each draw; writes DIR/propensity.json (p_unstable with its 95% Wilson
    /// interval), DIR/propensity.csv (one row per draw) and figures DIR/propensity-*.svg.
    Propensity {
        /// Scene file (TOML).
        scene: PathBuf,
        /// A key and its distribution (repeatable): KEY=uniform:A:B, KEY=normal:MEAN:SD,
        /// KEY=lognormal:MEAN:SD (MEAN and SD of the variable itself, not of its log) or
        /// KEY=triangular:A:MODE:B, e.g. friction.mu=uniform:0.1:0.2.
        #[arg(long = "dist", value_name = "KEY=DIST", required = true)]
        dist: Vec<String>,
        /// Number of draws.
        #[arg(long)]
        samples: usize,
        /// Seed: draw i comes from ChaCha8(seed, stream i), the same whatever --jobs or --shard.
        #[arg(long)]
        seed: u64,
        /// Worker threads [default: all cores].
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        jobs: Option<u16>,
        /// Run only draws i with i % N == K - 1 (1-based K of N), for job arrays; join with `merge`.
        #[arg(long)]
        shard: Option<String>,
        /// Output directory [default: out/<scene file stem>-propensity].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Set a numeric scene key for every draw: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Write only propensity.csv and propensity.json (no figures).
        #[arg(long)]
        no_figures: bool,
    },
    /// Join sweep shards (directories written by `sweep --shard K/N`) into one sweep, or
    /// propensity shards into one propensity study.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        /// Extra heat-map metric, repeatable.
        #[arg(long = "map")]
        maps: Vec<String>,
    },
    /// Reproduce the paper's Table 1 from the bundled paper scenes; writes DIR/table1.csv.
    Table {
        #[arg(long, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Validate a scene and print what it describes.
    Check {
        scene: PathBuf,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Run one scene on both backends and compare the normalised contact forces; writes
    /// DIR/compare.json.
    Compare {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output directory [default: out/<scene file stem>-compare].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Agreement tolerance on N/P0.
        #[arg(long, default_value_t = crate::analysis::compare::DEFAULT_TOLERANCE)]
        tolerance: f64,
        /// Override the scene's engine.springs ("force" or "joint").
        #[arg(long)]
        springs: Option<String>,
        /// Override the scene's engine.dt, s.
        #[arg(long)]
        engine_dt: Option<f64>,
        /// Override the scene's engine.substeps.
        #[arg(long)]
        substeps: Option<usize>,
        /// Also write DIR/compare.svg: both backends' contact forces overlaid.
        #[arg(long)]
        plot: bool,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Fit the dominant mode's growth rate and frequency from the transient and compare them
    /// with the eigenvalue analysis; writes DIR/correlate.json.
    Correlate {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Run length, s [default: the scene's t_end].
        #[arg(long)]
        t_end: Option<f64>,
        /// Output directory [default: out/<scene file stem>-correlate].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Find the limit cycle the scene settles into (shooting after a transient, Floquet
    /// multipliers); writes DIR/cycle.json and DIR/cycle.csv (one period).
    Cycle {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Transient before the shooting, s [default: 2].
        #[arg(long)]
        from: Option<f64>,
        /// Output directory [default: out/<scene file stem>-cycle].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also write DIR/cycle.svg: phase portraits and the forces over one period.
        #[arg(long)]
        plot: bool,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Bifurcation diagram over one numeric scene key: the static equilibrium and its
    /// stability, Hopf points, the limit-cycle branches born there; writes
    /// DIR/bifurcation.csv, DIR/bifurcation.json and DIR/bifurcation.svg.
    Bifurcation {
        /// Scene file (TOML).
        scene: PathBuf,
        /// The parameter: KEY=FROM:TO:STEP (the sweep's key syntax), e.g. friction.mu=0.1:0.5:0.01.
        #[arg(long, value_name = "KEY=FROM:TO:STEP")]
        param: String,
        /// Output directory [default: out/<scene file stem>-bifurcation].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads [default: all cores].
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        jobs: Option<u16>,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Hopf curve in two parameters: the Hopf point (or undamped coupling onset) in the free
    /// key followed as --param steps; writes DIR/hopf_curve.csv, .json and .svg.
    HopfCurve {
        /// Scene file (TOML).
        scene: PathBuf,
        /// The stepped key: KEY=FROM:TO:STEP, e.g. contact.c=0:60:5.
        #[arg(long, value_name = "KEY=FROM:TO:STEP")]
        param: String,
        /// The free key the Hopf point is located in, e.g. friction.mu.
        #[arg(long, value_name = "KEY2")]
        free: String,
        /// Output directory [default: out/<scene file stem>-hopf-curve].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Set a numeric scene key: KEY=VALUE (repeatable), as `run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

