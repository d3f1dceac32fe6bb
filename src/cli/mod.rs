//! The `squeal` command line: argument parsing (clap derive), dispatch to one module per
//! command, and the mapping of failures to exit codes (0 success, 1 I/O, 2 bad input,
//! 3 simulation failure, 4 `compare`: the backends disagree beyond the tolerance). Each command checks its arguments, calls the library and hands
//! the results to [`crate::report`] for presentation.

mod args;
mod bifurcation;
mod hopf_curve;
mod check;
mod compare;
mod correlate;
mod cycle;
mod failure;
mod fit;
pub use failure::Failure;
mod merge;
mod progress;
mod propensity;
mod report;
mod run;
mod sensitivity;
mod stability;
mod sweep;
mod table;

use crate::run::Backend;
use args::{Cli, Command};
use clap::Parser;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Entry point of the binary: every failure is printed once, on stderr.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.png {
        crate::output::png::enable();
    }
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("squeal: error: {}", crate::output::unstage(&f.to_string()));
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
            plot,
            transient,
            set,
        } => run::run(&scene, backend, out, no_csv, plot, transient, &set),
        Command::Report {
            scene,
            backend,
            out,
            transient,
            set,
        } => report::report(&scene, backend, out, transient, &set),
        Command::Stability {
            scene,
            out,
            mu,
            plot,
            set,
        } => stability::stability(&scene, out, mu.as_deref(), plot, &set),
        Command::Sensitivity {
            scene,
            keys,
            out,
            set,
        } => sensitivity::sensitivity(&scene, keys.as_deref(), out, &set),
        Command::Fit {
            scene,
            free,
            target,
            out,
            set,
        } => fit::fit(&scene, &free, &target, out, &set),
        Command::Sweep {
            scene,
            a1,
            a2,
            mu,
            set,
            jobs,
            shard,
            backend,
            out,
            transient,
            maps,
            max_steps,
        } => {
            let mut axes = Vec::new();
            for (key, v) in [
                ("support.a1_deg", a1),
                ("support.a2_deg", a2),
                ("friction.mu", mu),
            ] {
                if let Some(v) = v {
                    axes.push((key.to_string(), v));
                }
            }
            for kv in set {
                let (k, v) = kv.split_once('=').ok_or_else(|| {
                    Failure::argument(format!("--set `{kv}`"), "expected KEY=VALUES")
                })?;
                axes.push((k.trim().to_string(), v.to_string()));
            }
            sweep::sweep(sweep::Args {
                path: &scene,
                axes,
                jobs: jobs.map(usize::from),
                shard: shard.as_deref(),
                backend,
                out,
                transient,
                maps: &maps,
                max_steps: (max_steps > 0).then_some(max_steps),
            })
        }
        Command::Propensity {
            scene,
            dist,
            samples,
            seed,
            jobs,
            shard,
            out,
            set,
            no_figures,
        } => propensity::propensity(propensity::Args {
            path: &scene,
            dists: &dist,
            samples,
            seed,
            jobs: jobs.map(usize::from),
            shard: shard.as_deref(),
            out,
            set: &set,
            figures: !no_figures,
        }),
        Command::Merge { shards, out, maps } => merge::merge(&shards, &out, &maps),
        Command::Table { backend, out } => table::table(backend, &out),
        Command::Compare {
            scene,
            out,
            tolerance,
            springs,
            engine_dt,
            substeps,
            plot,
            set,
        } => compare::compare(
            &scene,
            out,
            tolerance,
            compare::Overrides {
                springs,
                engine_dt,
                substeps,
            },
            plot,
            &set,
        ),
        Command::Check { scene, set } => check::check(&scene, &set),
        Command::Correlate {
            scene,
            t_end,
            out,
            set,
        } => correlate::correlate(&scene, out, t_end, &set),
        Command::Cycle {
            scene,
            from,
            out,
            plot,
            set,
        } => cycle::cycle(&scene, from, out, plot, &set),
        Command::Bifurcation {
            scene,
            param,
            out,
            jobs,
            set,
        } => bifurcation::bifurcation(&scene, &param, out, jobs.map(usize::from), &set),
        Command::HopfCurve {
            scene,
            param,
            free,
            out,
            set,
        } => hopf_curve::hopf_curve(&scene, &param, &free, out, &set),
    }
}

pub(crate) use crate::output::RunDir as OutDir;

/// The default output directory of a scene: `out/<file stem><suffix>`.
fn default_out(scene: &Path, suffix: &str) -> PathBuf {
    let mut name = scene.file_stem().unwrap_or_default().to_os_string();
    name.push(suffix);
    Path::new("out").join(name)
}

/// Both backends' settings checks (the engine's output grid and step, the ODE's
/// tolerances and RK4 step) as bad input (exit 2), before any run starts.
fn check_engine_sampling(scene: &crate::Scene, _path: &Path) -> Result<(), Failure> {
    crate::simulation::check_scene(scene, &[Backend::Ode, Backend::Engine])?;
    Ok(())
}

/// `--param KEY=FROM:TO:STEP` (`bifurcation`, `hopf-curve`): the key, checked as a scene key
/// path, and its grid (the sweep's syntax), non-empty; bad input names the argument.
fn param_grid(param: &str) -> Result<(&str, Vec<f64>), Failure> {
    let arg = || format!("--param `{param}`");
    let (key, range) = param
        .split_once('=')
        .ok_or_else(|| Failure::argument(arg(), "expected KEY=FROM:TO:STEP"))?;
    let key = key.trim();
    crate::scene::check_key(key).map_err(|m| Failure::argument(arg(), m))?;
    let values =
        crate::analysis::sweep::parse_values(range).map_err(|e| Failure::argument(key, e))?;
    if values.is_empty() {
        return Err(Failure::argument(key, format!("`{range}`: an empty range")));
    }
    Ok((key, values))
}

/// `--transient` must be a time within the run: finite, at least 0 and before t_end (`run`,
/// `report` and `sweep` share this check).
fn check_transient(transient: f64, t_end: f64) -> Result<(), Failure> {
    if transient.is_finite() && transient >= 0.0 && transient < t_end {
        return Ok(());
    }
    Err(Failure::argument(
        "--transient",
        format!(
            "must be a time from 0 to before t_end = {} s (got {})",
            crate::text::exact(t_end),
            crate::text::exact(transient)
        ),
    ))
}

pub(crate) use crate::output::Overrides;

// How a command reads its scene, takes `--set` and locks its output directory: the same
// three steps for every command, so every command accepts, rejects and fails alike.
//
// A command that reads a scene and writes files starts with [`start`]:
//
// ```ignore
// let s = super::start(&path, &set, out, "-hopf-curve")?; // read, --set, lock: exit 1 or 2 at once
// // ... the work, from s.scene (or Scene::parse_with(&s.src, &path, &[(key, v)]) at other
// //     values of a key: s.src already holds the --set overrides) ...
// write_atomic(&s.dir.file("hopf.json"), s.overrides.finish(report.to_json()).as_bytes())
//     .map_err(Failure::write(&s.dir.dest("hopf.json")))?;
// s.dir.commit()?; // then print
// ```
//
// and declares `--set` as the others do:
// `#[arg(long = "set", value_name = "KEY=VALUE")] set: Vec<String>`.

/// A scene read for a command, with its `--set` overrides applied.
pub(crate) struct Loaded {
    /// The validated scene, overrides applied.
    pub scene: crate::Scene,
    /// The scene's text with the overrides written in (re-parse it with
    /// [`crate::Scene::parse_with`] to vary one more key).
    pub src: String,
    /// The overrides as given, for the output JSON ([`Overrides::finish`]).
    pub overrides: Overrides,
}

/// A command's start: its scene loaded ([`load`]) and its output directory locked.
pub(crate) struct Started {
    pub scene: crate::Scene,
    pub src: String,
    pub overrides: Overrides,
    /// The locked output directory: write at `dir.file(NAME)`, name `dir.dest(NAME)`.
    pub dir: OutDir,
}

/// Read the scene at `path` with the one reader (a regular file of at most 1 MiB, UTF-8,
/// errors by line and column) and apply `--set KEY=VALUE` arguments `set` by the scene
/// file's own rules (exit 2 on any error, naming file, line or key).
pub(crate) fn load(path: &Path, set: &[String]) -> Result<Loaded, Failure> {
    let src = crate::scene::read_source(path)?;
    // The file alone first, so that its own errors keep their line numbers.
    let scene = crate::Scene::parse(&src, path)?;
    let overrides = parse_set(set)?;
    if overrides.is_empty() {
        return Ok(Loaded {
            scene,
            src,
            overrides,
        });
    }
    let list = overrides.list();
    Ok(Loaded {
        scene: crate::Scene::parse_with(&src, path, list)?,
        src: crate::scene::apply_overrides(&src, path, list)?,
        overrides,
    })
}

/// [`load`], then lock and check the output directory `out` (default
/// `out/<scene stem><suffix>`) before any work: another run's lock or a directory that
/// cannot be written fails at once (exit 1), leaving nothing behind.
pub(crate) fn start(
    path: &Path,
    set: &[String],
    out: Option<PathBuf>,
    suffix: &str,
) -> Result<Started, Failure> {
    let l = load(path, set)?;
    let dir = OutDir::create(&out.unwrap_or_else(|| default_out(path, suffix)))?;
    Ok(Started {
        scene: l.scene,
        src: l.src,
        overrides: l.overrides,
        dir,
    })
}

/// The `--set KEY=VALUE` arguments: each key a scene key path (checked here, found in the
/// scene later), set once, with one number as `f64` reads it (`1e308`, `nan`: the scene's
/// checks then accept or reject it as they would in the file).
fn parse_set(set: &[String]) -> Result<Overrides, Failure> {
    let mut keys: Vec<(String, f64)> = Vec::new();
    for kv in set {
        let arg = || format!("--set `{}`", crate::scene::shorten(kv));
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| Failure::argument(arg(), "expected KEY=VALUE"))?;
        let k = k.trim();
        crate::scene::check_key(k).map_err(|m| Failure::argument(arg(), m))?;
        let v: f64 = v.trim().parse().map_err(|_| {
            Failure::argument(
                arg(),
                format!(
                    "`{}` is not a number (one value per key; a range is for `sweep --set`)",
                    crate::scene::shorten(v.trim())
                ),
            )
        })?;
        if keys.iter().any(|(q, _)| q == k) {
            return Err(Failure::argument(arg(), format!("key `{k}` set twice")));
        }
        keys.push((k.to_string(), v));
    }
    Ok(Overrides::new(keys))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_output_directory_is_named_after_the_scene() {
        assert_eq!(
            default_out(Path::new("scenes/paper/case3.toml"), "-sweep"),
            Path::new("out/case3-sweep")
        );
    }
}
