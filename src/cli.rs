//! The `squeal` command line: argument parsing (clap derive), the commands, and the mapping
//! of failures to exit codes (0 success, 1 I/O, 2 bad input, 3 simulation failure).

use crate::analysis::{table, Statistics};
use crate::output::{write_atomic, CsvWriter, Summary};
use crate::run::Backend;
use crate::scene::Scene;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "squeal",
    version,
    about = "Minimal-order brake-squeal models: Sen & Singh's 3-DOF pad and its prior 2-DOF model"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scene: writes DIR/timeseries.csv and DIR/summary.json and prints a summary.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        #[arg(long, value_enum, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory [default: out/<scene file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Skip the time-series CSV (summary only).
        #[arg(long)]
        no_csv: bool,
    },
    /// Reproduce the paper's Table 1 from the bundled paper scenes; writes DIR/table1.csv.
    Table {
        #[arg(long, value_enum, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Validate a scene and print what it describes.
    Check { scene: PathBuf },
    /// Run one scene on both backends and compare the normalised contact forces; writes
    /// DIR/compare.json.
    Compare {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output directory [default: out/<scene file stem>-compare].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Agreement tolerance on N/P0.
        #[arg(long, default_value_t = crate::engine::compare::DEFAULT_TOLERANCE)]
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
    },
}

/// A failure, with the exit code it maps to.
#[derive(Debug)]
pub enum Failure {
    /// Bad input (scene or arguments): exit code 2.
    Input(String),
    /// The simulation failed (diverged, no equilibrium): exit code 3.
    Simulation(String),
    /// Output could not be written: exit code 1.
    Io(String),
}

impl Failure {
    pub fn code(&self) -> u8 {
        match self {
            Failure::Io(_) => 1,
            Failure::Input(_) => 2,
            Failure::Simulation(_) => 3,
        }
    }
    fn message(&self) -> &str {
        match self {
            Failure::Io(m) | Failure::Input(m) | Failure::Simulation(m) => m,
        }
    }
}

impl From<crate::SceneError> for Failure {
    fn from(e: crate::SceneError) -> Self {
        Failure::Input(e.to_string())
    }
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("squeal: error: {}", f.message());
            ExitCode::from(f.code())
        }
    }
}

fn dispatch(cmd: Command) -> Result<(), Failure> {
    match cmd {
        Command::Run {
            scene,
            backend,
            out,
            no_csv,
        } => cmd_run(&scene, backend, out, no_csv),
        Command::Table { backend, out } => cmd_table(backend, &out),
        Command::Compare {
            scene,
            out,
            tolerance,
            springs,
            engine_dt,
            substeps,
        } => cmd_compare(&scene, out, tolerance, springs, engine_dt, substeps),
        Command::Check { scene } => {
            let s = Scene::load(&scene)?;
            print!("{}", s.describe());
            Ok(())
        }
    }
}

/// An output directory that is removed again on failure if this run created it (and it is
/// still empty), so a failed run leaves nothing behind.
pub struct OutDir {
    pub path: PathBuf,
    created: bool,
    keep: bool,
}

impl OutDir {
    pub fn create(path: &Path) -> Result<OutDir, Failure> {
        let created = !path.exists();
        std::fs::create_dir_all(path)
            .map_err(|e| Failure::Io(format!("cannot create {}: {e}", path.display())))?;
        Ok(OutDir {
            path: path.to_path_buf(),
            created,
            keep: false,
        })
    }
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }
    pub fn keep(mut self) {
        self.keep = true;
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if self.created && !self.keep {
            let _ = std::fs::remove_dir(&self.path);
        }
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Failure + '_ {
    move |e| Failure::Io(format!("cannot write {}: {e}", path.display()))
}

fn cmd_run(
    path: &Path,
    backend: Backend,
    out: Option<PathBuf>,
    no_csv: bool,
) -> Result<(), Failure> {
    let scene = Scene::load(path)?;
    if backend == Backend::Engine {
        // An output step that the engine cannot sample on is bad input (exit 2).
        crate::engine::steps_per_sample(scene.engine.dt, scene.solver.output_dt)
            .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?;
    }
    let dir = out.unwrap_or_else(|| Path::new("out").join(path.file_stem().unwrap_or_default()));
    let dir = OutDir::create(&dir)?;
    let mut stats = Statistics::new(&scene.model, 0.0);
    let csv_path = dir.file("timeseries.csv");
    let run = if no_csv {
        crate::simulate(&scene, backend, &mut stats)
    } else {
        let mut csv = CsvWriter::create(&csv_path, &scene.model).map_err(io(&csv_path))?;
        let r = crate::simulate(&scene, backend, &mut (&mut csv, &mut stats));
        if r.is_ok() {
            csv.commit().map_err(io(&csv_path))?;
        }
        r
    };
    let run = run.map_err(|e| match e {
        crate::RunError::Output(m) => Failure::Io(m),
        e => Failure::Simulation(format!("{}: {e}", path.display())),
    })?;
    let summary = Summary::new(&scene, &stats, &run);
    let sum_path = dir.file("summary.json");
    write_atomic(&sum_path, summary.to_json().as_bytes()).map_err(io(&sum_path))?;
    print!("{}", summary_table(&summary));
    println!("wrote {}", dir.path.display());
    dir.keep();
    Ok(())
}

/// A short human-readable table of a run's summary.
pub fn summary_table(s: &Summary) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{} [{}]: t_end = {} s, {} steps, {} RHS evaluations, {:.3} s wall",
        s.scene, s.backend, s.t_end, s.steps, s.rhs_evals, s.wall_s
    );
    let _ = writeln!(
        o,
        "{:<16} {:>8} {:>8} {:>8} {:>8} {:>10}",
        "contact", "mean", "pp", "min", "max", "in_contact"
    );
    for (name, c) in &s.contacts {
        let _ = writeln!(
            o,
            "{:<16} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>10.4}",
            name, c.mean, c.pp, c.min, c.max, c.in_contact
        );
    }
    for (body, f) in &s.body_states {
        let _ = writeln!(
            o,
            "{body} states: both {:.4}, leading only {:.4}, trailing only {:.4}, none {:.4}",
            f.both, f.leading_only, f.trailing_only, f.none
        );
    }
    o
}

fn cmd_compare(
    path: &Path,
    out: Option<PathBuf>,
    tolerance: f64,
    springs: Option<String>,
    engine_dt: Option<f64>,
    substeps: Option<usize>,
) -> Result<(), Failure> {
    use crate::scene::SpringMode;
    let mut scene = Scene::load(path)?;
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        return Err(Failure::Input(format!(
            "--tolerance must be positive (got {tolerance})"
        )));
    }
    if let Some(s) = springs {
        scene.engine.springs = match s.as_str() {
            "force" => SpringMode::Force,
            "joint" => SpringMode::Joint,
            _ => {
                return Err(Failure::Input(format!(
                    "--springs must be \"force\" or \"joint\" (got {s:?})"
                )))
            }
        };
    }
    if let Some(dt) = engine_dt {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Failure::Input(format!("--engine-dt must be positive (got {dt})")));
        }
        scene.engine.dt = dt;
    }
    if let Some(n) = substeps {
        if !(1..=64).contains(&n) {
            return Err(Failure::Input(format!(
                "--substeps must be between 1 and 64 (got {n})"
            )));
        }
        scene.engine.substeps = n;
    }
    // An output step that the engine cannot sample on is bad input (exit 2).
    crate::engine::steps_per_sample(scene.engine.dt, scene.solver.output_dt)
        .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?;
    let cmp = crate::engine::compare::compare(&scene, tolerance).map_err(|e| match e {
        crate::RunError::Output(m) => Failure::Io(m),
        e => Failure::Simulation(format!("{}: {e}", path.display())),
    })?;
    let dir = out.unwrap_or_else(|| {
        Path::new("out").join(format!(
            "{}-compare",
            path.file_stem().unwrap_or_default().to_string_lossy()
        ))
    });
    let dir = OutDir::create(&dir)?;
    let p = dir.file("compare.json");
    write_atomic(&p, cmp.to_json().as_bytes()).map_err(io(&p))?;
    print!("{}", cmp.table());
    println!("wrote {}", p.display());
    dir.keep();
    Ok(())
}

fn cmd_table(backend: Backend, out: &Path) -> Result<(), Failure> {
    let t0 = std::time::Instant::now();
    let rows = table::reproduce(backend).map_err(|e| match e {
        table::TableError::Scene(s) => Failure::Input(s.to_string()),
        e => Failure::Simulation(e.to_string()),
    })?;
    let dir = OutDir::create(out)?;
    let p = dir.file("table1.csv");
    write_atomic(&p, table::csv(&rows).as_bytes()).map_err(io(&p))?;
    println!(
        "Table 1 reproduced on the {backend} backend ({:.2} s wall):\n",
        t0.elapsed().as_secs_f64()
    );
    print!("{}", table::markdown(&rows));
    println!("wrote {}", p.display());
    dir.keep();
    Ok(())
}
